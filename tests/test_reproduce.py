"""The paper's study (``ems reproduce``): 24 runs in parallel, every one complete and balanced."""
import json

import numpy as np
import pytest

from ems.cli import main
from ems.registry import make_controller
from sim.cases.duties import load_duty
from sim.cases.vehicles import load_vehicle
from sim.simulator import simulate
from tests.conftest import CASES


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["reproduce", "--out", str(out), "--json", "--no-sensitivity"])
    return code, json.loads(buf.getvalue()), out


def test_all_24_runs_complete_and_close_their_energy_balance(study):
    """3 variants x 8 duties; each finishes its duty and its energy balance closes to 1e-9 (rounding)."""
    code, table, _ = study
    assert code == 0
    runs = table["runs"]
    assert sorted((r["duty"], r["variant"]) for r in runs) == sorted(
        (f"duty{k}", v) for k in range(1, 9) for v in ("conventional", "diesel-preferred", "battery-preferred"))
    for r in runs:
        assert r["completed"], (r["duty"], r["variant"])
        assert r["energy_balance_rel"] < 1e-9, (r["duty"], r["variant"])
        if r["variant"] != "conventional":
            assert r["soc_end"] == pytest.approx(0.95, abs=0.005)  # both hybrids end at 95 % (paper)


def test_json_means_are_the_means_of_the_runs(study):
    """mean_saving_pct is the plain mean of the eight per-duty savings, each 1 - fuel / diesel fuel."""
    _, table, _ = study
    runs = table["runs"]
    diesel = {r["duty"]: r["fuel_kg"] for r in runs if r["variant"] == "conventional"}
    for v in ("diesel-preferred", "battery-preferred"):
        mine = [r for r in runs if r["variant"] == v]
        for r in mine:
            assert r["saving_pct"] == pytest.approx(100 * (1 - r["fuel_kg"] / diesel[r["duty"]]), rel=1e-12)
        assert table["mean_saving_pct"][v] == pytest.approx(sum(r["saving_pct"] for r in mine) / 8, rel=1e-12)
    for r in runs:
        for key in ("fuel_l", "fuel_kg", "duration_min", "moving_share", "saving_pct", "soc_end"):
            assert key in r


def test_parallel_runs_equal_a_run_in_this_process(study, hybrid744):
    """Savings are reproducible: the worker processes' duty-5 fuel equals, bit for bit, a fresh run here with
    the study's options (``table["options"]``: the paper's readings)."""
    _, table, _ = study
    d5 = {r["variant"]: r for r in table["runs"] if r["duty"] == "duty5"}
    duty = load_duty(CASES / "duties" / "duty5.toml")
    for v in ("diesel-preferred", "battery-preferred"):
        s = simulate(hybrid744, duty, make_controller(v, hybrid744, **table["options"][v])).summary()
        assert s["fuel_kg"] == d5[v]["fuel_kg"]
    loco = load_vehicle(CASES / "vehicles" / "loco744.toml")
    assert simulate(loco, duty, make_controller("conventional", loco)).summary()["fuel_kg"] == \
        d5["conventional"]["fuel_kg"]


def test_ordering_of_the_variants_is_the_papers(study):
    """Paper, Fig. 29: on every duty the diesel burns most and battery-preferred least."""
    _, table, _ = study
    by = {(r["duty"], r["variant"]): r["fuel_kg"] for r in table["runs"]}
    for k in range(1, 9):
        d = f"duty{k}"
        assert by[(d, "battery-preferred")] < by[(d, "diesel-preferred")] < by[(d, "conventional")]


def test_report_files_are_written(study):
    _, table, out = study
    for name in ("report.md", "runs.csv", "results.json", "fig29_fuel.png", "fig30_duration.png",
                 "fig31_moving.png", "fig32_saving.png", "fig24_duty5.png", "fig26-28_duty5_diesel-preferred.png"):
        assert (out / name).stat().st_size > 500, name
    assert json.loads((out / "results.json").read_text())["mean_saving_pct"] == table["mean_saving_pct"]
    report = (out / "report.md").read_text()
    assert "Calibrated parameters: none" in report
    assert len([c for c in table["paper"] if c["why"]]) == 5


def test_reproduce_with_a_missing_case_folder_is_one_line(tmp_path, capsys):
    assert main(["reproduce", "--cases", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--cases" in err


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    """The study with its sensitivity rows on the shipped cases with duty 6 alone (the shortest duty: the
    rows run the study again per choice, 23 runs here instead of 184)."""
    import shutil

    from ems.studies.reproduce import reproduce
    cases = tmp_path_factory.mktemp("small") / "cases"
    shutil.copytree(CASES, cases, ignore=shutil.ignore_patterns("duties"))
    (cases / "duties").mkdir()
    shutil.copy(CASES / "duties" / "duty6.toml", cases / "duties" / "duty6.toml")
    return reproduce(cases, None, progress=False)


def test_sensitivity_rows_are_the_study_run_again_with_one_choice_replaced(small_study):
    """Each modelling choice has a computed row (``ems.studies.choices``), every run of it completed; its
    change is its mean minus the study's. Charging at the largest power burns more than at the best point
    (a kWh there costs more fuel), so undoing it raises the saving; the paper's literal ending gives the
    hybrids the cool-down for free, so it raises both savings."""
    table = small_study
    rows = {r["choice"]: r for r in table["sensitivity"]}
    assert set(rows) >= {"cooldown_alike", "cooldown_sourced", "charge_max_power", "curve_resistance",
                         "starting_resistance", "full_load_cap", "willans_low_load", "alternator_excitation"}
    for r in rows.values():
        assert r["completed"]
        for v in ("diesel-preferred", "battery-preferred"):
            assert r["change_pp"][v] == pytest.approx(r["mean_saving_pct"][v] - table["mean_saving_pct"][v], abs=1e-9)
    assert rows["charge_max_power"]["change_pp"]["battery-preferred"] > 0.0
    # the paper's literal ending (hybrids stop when charged) gives the hybrids the 744's cool-down for free
    assert rows["cooldown_alike"]["change_pp"]["diesel-preferred"] > 0.0
    assert rows["cooldown_alike"]["change_pp"]["battery-preferred"] > 0.0
    # the alternator's idle loss is the diesel's: undoing its excitation model burns more in the 744 only
    assert rows["alternator_excitation"]["change_pp"]["diesel-preferred"] > 0.0


def test_a_variant_file_is_the_case_with_the_edit(tmp_path, hybrid744):
    """``variant_files`` copies a vehicle and its engine with one value set; loaded, the copy equals the
    original but for that value (the engine's full-load cap, here)."""
    import math

    from ems.studies.choices import variant_files
    copy = variant_files(CASES / "vehicles" / "hybrid744.toml", tmp_path, {"engine": {"full_load": "map"}}, "t")
    v = load_vehicle(copy)
    assert math.isinf(v.engine.full_load_power_cap_W) and hybrid744.engine.full_load_power_cap_W > 0
    for a, b in ((v.battery, hybrid744.battery), (v.loco, hybrid744.loco)):
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
