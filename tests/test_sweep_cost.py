"""``ems sweep --objective cost``: the cost of ownership by hand, a tiny costed sweep (2 battery sizes on the
short example duty, one rule, no bound, coarse step: a few seconds once compiled), and its bad input."""
from __future__ import annotations

import csv
import io
import json

import pytest
from conftest import CASES, ROOT

from ems import economics as eco
from sim.cases.economics import load_economics
from sim.units import J_PER_KWH

VEHICLE = str(CASES / "vehicles" / "hybrid744.toml")
DUTY = str(ROOT / "examples" / "short_duty.toml")
ECON = str(CASES / "economics" / "cz_2024.toml")
SIZES = "battery.capacity_kWh=100,200"        # both within 74 t: both eligible for the optimum
ARGS = ["sweep", "--vehicle", VEHICLE, "--duty", DUTY, "--set", SIZES, "--strategies", "battery-preferred",
        "--no-bound", "--dt", "0.5", "--workers", "1"]
# the row keys of the fuel objective: the contract before the cost objective (ems.studies.sweep, gap added)
FUEL_ROW = ("scenario_id", "duty", "strategy", "dt_s", "step_s", "inputs_sha", "battery.capacity_kWh", "scenario",
            "engine_model", "engine_kW", "generator_kW", "installed_kWh", "strings_in_parallel", "battery_mass_t",
            "mass_t", "adhesion_mass_t", "mass_derived", "over_mass_limit", "completed", "status", "fuel_kg",
            "fuel_soc_corrected_kg", "soc_end", "duration_min", "engine_starts", "engine_on_min", "idle_min",
            "time_lost_s", "compute_s", "gap_bound_pct")
FUEL_TOP = ("out", "scenarios", "duties", "strategies", "tasks", "ran", "resumed", "wall_s", "over_mass_limit",
            "rows", "axes", "rerun_damaged_rows", "figures")


def test_the_annuity_and_the_cost_of_ownership_by_hand(hybrid744):
    """At 10 % over 20 years the annuity factor is 0.1 / (1 - 1.1^-20) = 0.117460. The hybrid 744's battery
    (206.9 kWh at 1000 EUR/kWh: B = 206 945 EUR), engine (403 kW at 200) and generator (400 x 722 x sqrt 3 x 0.8
    W at 100) are the capital C; a battery lasting 8 years is bought again in years 8 and 16 (the one due in
    year 24 is not); 50 000 EUR a year to run: a (C + B (1.1^-8 + 1.1^-16)) + 50 000."""
    import math
    econ = load_economics(CASES / "economics" / "cz_2024.toml")._replace(
        battery_EUR_per_J=1000.0 / J_PER_KWH, engine_EUR_per_W=0.2, generator_EUR_per_W=0.1, discount_rate=0.1,
        service_life_years=20.0)
    a = 0.1 / (1.0 - 1.1 ** -20)
    assert eco.annuity_factor(0.1, 20) == pytest.approx(a, rel=1e-12) and round(a, 6) == 0.11746
    assert eco.annuity_factor(0.0, 20) == 1.0 / 20                                   # no interest: C / N
    B = hybrid744.battery.capacity_J / J_PER_KWH * 1000.0
    C = B + 403e3 * 0.2 + 400 * 722 * math.sqrt(3) * 0.8 * 0.1
    own = eco.ownership_cost(hybrid744, 5e4, 8.0, econ)
    assert own.capital_eur == pytest.approx(C, rel=1e-9) and own.battery_replacements == 2
    assert own.capital_per_year_eur == pytest.approx(a * C, rel=1e-9)
    assert own.battery_replacement_per_year_eur == pytest.approx(a * B * (1.1 ** -8 + 1.1 ** -16), rel=1e-9)
    assert own.running_per_year_eur == pytest.approx(5e4 + a * B * (1.1 ** -8 + 1.1 ** -16), rel=1e-9)
    assert own.per_year_eur == pytest.approx(a * (C + B * (1.1 ** -8 + 1.1 ** -16)) + 5e4, rel=1e-9)
    # no interest, a battery outliving the service life: C / 20 + the operating cost, nothing replaced
    flat = eco.ownership_cost(hybrid744, 5e4, 25.0, econ._replace(discount_rate=0.0))
    assert flat.battery_replacements == 0 and flat.per_year_eur == pytest.approx(C / 20 + 5e4, rel=1e-9)


def _vehicle():
    from sim.cases.vehicles import load_vehicle
    return load_vehicle(VEHICLE)


def _json(capsys, argv):
    from ems.cli import main
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    return json.loads(captured.out)


def test_a_costed_sweep_keys_optimum_and_front(tmp_path, capsys):
    out = str(tmp_path / "s")
    res = _json(capsys, [*ARGS, "--out", out, "--objective", "cost", "--json"])
    econ = load_economics(ECON)
    a = eco.annuity_factor(econ.discount_rate, econ.service_life_years)
    cost_keys = set(eco.shift_costs(eco.RunUse(1.0, 1.0), _vehicle(), econ))
    assert len(res["rows"]) == 2 and all(r["completed"] for r in res["rows"])
    assert set(FUEL_TOP) < set(res) and {"cost_of_ownership", "cost_optimal", "pareto", "economics"} < set(res)
    for r in res["rows"]:
        assert set(FUEL_ROW) | cost_keys <= set(r) and r["battery_wear_cost_eur"] > 0 and r["battery_life_years"] > 0
    own = res["cost_of_ownership"]
    assert len(own) == 2
    by_scenario = {r["scenario_id"]: r for r in res["rows"]}
    for o in own:
        r = by_scenario[o["scenario_id"]]
        # one duty: the operating cost is a year of the row's shifts without the wear (paid as new batteries)
        assert o["operating_cost_per_year_eur"] == pytest.approx(
            econ.shifts_per_year * (r["cost_per_shift_eur"] - r["battery_wear_cost_eur"]), rel=1e-12)
        assert o["battery_life_years"] == pytest.approx(r["battery_life_years"], rel=1e-12)
        assert o["capital_per_year_eur"] == pytest.approx(a * o["capital_cost_eur"], rel=1e-12)
        assert o["cost_of_ownership_per_year_eur"] == pytest.approx(
            o["capital_per_year_eur"] + o["running_cost_per_year_eur"], rel=1e-9)
        assert o["running_cost_per_year_eur"] == pytest.approx(
            o["operating_cost_per_year_eur"] + o["battery_replacement_per_year_eur"], rel=1e-9)
    # the bigger battery costs more capital (1000 EUR per kWh more than 100 kWh more of cells)
    small, big = sorted(own, key=lambda o: o["installed_kWh"])
    assert big["capital_cost_eur"] - small["capital_cost_eur"] == pytest.approx(
        1000.0 * (big["installed_kWh"] - small["installed_kWh"]), rel=1e-9)
    (opt,) = res["cost_optimal"]
    argmin = min(own, key=lambda o: o["cost_of_ownership_per_year_eur"])
    assert opt["scenario_id"] == argmin["scenario_id"] and opt["best"] and opt["at_range_end"] == ["battery.capacity_kWh"]
    assert opt["values"] == {"battery.capacity_kWh": argmin["battery.capacity_kWh"]}
    front = {p["scenario_id"] for p in res["pareto"]}

    def dominates(p, q):             # p no worse on both, better on one
        pc, qc = (p["capital_cost_eur"], p["running_cost_per_year_eur"]), (q["capital_cost_eur"],
                                                                           q["running_cost_per_year_eur"])
        return pc[0] <= qc[0] and pc[1] <= qc[1] and pc != qc
    for q in own:                       # the front: none dominated; every other scenario dominated by one on it
        assert (q["scenario_id"] in front) == (not any(dominates(p, q) for p in own))
    assert argmin["scenario_id"] in front      # the least cost of ownership is never dominated
    for name in ("cost_of_ownership.png", "cost_pareto.png"):
        assert name in {p.rsplit("/", 1)[-1] for p in res["figures"]}

    # the API on the same folder (no run): the same cost data, the cost of ownership as a DataFrame
    import ems
    api = ems.sweep(VEHICLE, [DUTY], {"battery.capacity_kWh": [100, 200]}, out, strategies=["battery-preferred"],
                    bound=False, dt_s=0.5, workers=1, progress=False, objective="cost", economics=ECON)
    assert api.to_dict()["ran"] == 0 and api.cost_optimal == res["cost_optimal"]
    assert api.ownership_to_pandas()["cost_of_ownership_per_year_eur"].tolist() == [
        o["cost_of_ownership_per_year_eur"] for o in own]
    # the fuel objective on the same folder: no run, the rows and the object with the keys they always had
    fuel = _json(capsys, [*ARGS, "--out", out, "--json"])
    assert fuel["ran"] == 0 and tuple(fuel) == FUEL_TOP
    assert all(tuple(r) == FUEL_ROW for r in fuel["rows"])
    # the text output names the cost-optimal size
    from ems.cli import main
    assert main([*ARGS, "--out", out, "--objective", "cost"]) == 0
    text = capsys.readouterr().out
    assert f"cost-optimal (best) for battery-preferred: {opt['scenario']}" in text


@pytest.mark.parametrize("extra, words", [
    (["--objective", "banana"], "invalid choice: 'banana'"),
    (["--objective", "cost", "--economics", "BAD"], "prices.fuel_EUR_per_l"),
    (["--economics", ECON], "--economics: only with --objective cost"),
])
def test_bad_cost_input_is_one_line(tmp_path, capsys, extra, words):
    from ems.cli import main
    if "BAD" in extra:
        bad = tmp_path / "bad.toml"
        bad.write_text((CASES / "economics" / "cz_2024.toml").read_text().replace(
            "fuel_EUR_per_l = 1.20", "fuel_EUR_per_l = 1200"))    # a price per m3 for one per litre
        extra = [str(bad) if e == "BAD" else e for e in extra]
    try:
        rc = main([*ARGS, "--out", str(tmp_path / "o"), *extra])
    except SystemExit as exc:          # argparse's choices: its error, one line (ems.cli._Parser)
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("ems: error: ") and err.count("\n") == 1 and words in err, err
    assert not (tmp_path / "o" / "results.csv").exists()          # refused before any run


def test_a_journal_of_an_earlier_sweep_without_the_cost_columns_runs_again(tmp_path):
    """A journal whose columns are this sweep's less ``USE`` (written before they were journalled) is read as
    no rows (their tasks run again), not refused."""
    from ems.studies.scenario import parse_sets
    from ems.studies.sweep import USE, columns, read_journal, row_checksum
    cols = [c for c in columns(parse_sets([SIZES])) if c not in USE]
    cells = ["x"] * (len(cols) - 1)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    w.writerow(cells + [row_checksum(cells)])
    path = tmp_path / "results.csv"
    path.write_text(buf.getvalue())
    assert len(read_journal(path)) == 1                               # an intact row of its own columns
    without = []
    assert read_journal(path, columns(parse_sets([SIZES])), [], without) == [] and without == [2]
