"""``ems compare --perturb``: the duties also run as they really happen, and the MPC's options per run."""
import subprocess
import sys

import pytest

import ems
from ems.studies.compare import split_case, tabulate
from ems.studies.compare_report import report_md
from tests.conftest import ROOT

PERTURB = ("heavier", "extra-stop")
# a plant step of 0.5 s and decisions every 5 s keep the runs of the 4-minute duty to a second or two each
COARSE = {"dt_s": 0.5, "step_s": 5.0}


@pytest.fixture(scope="module")
def perturbed():
    return ems.compare("cases/vehicles/hybrid744.toml", ["examples/short_duty.toml"],
                       ["battery-preferred", "mpc-schedule", "dp", "bound"], workers=1, progress=False,
                       economics=None, perturb=PERTURB, options={"mpc-schedule": {"block_s": 20.0}}, **COARSE).table


def test_the_perturbed_duty_is_its_own_case_with_its_rows_labelled(perturbed):
    planned, run = perturbed["duties"]
    assert (planned["duty"], planned["perturbation"]) == ("short", "")
    assert (run["duty"], run["perturbation"]) == ("short+heavier+extra-stop", "heavier+extra-stop")
    assert planned["file"] == run["file"] == "examples/short_duty.toml"
    assert {r["perturbation"] for r in planned["rows"]} == {""}
    assert {r["perturbation"] for r in run["rows"]} == {"heavier+extra-stop"}
    assert perturbed["setup"]["perturb"] == list(PERTURB)
    # the summary stays over the duties as planned; the perturbed one is summarised apart
    for key, d in (("summary", planned), ("summary_perturbed", run)):
        assert perturbed[key]["battery-preferred"]["total_fuel_soc_corrected_kg"] == next(
            r["fuel_soc_corrected_kg"] for r in d["rows"] if r["strategy"] == "battery-preferred"), key


def test_every_perturbed_run_balances_and_costs_more_than_as_planned(perturbed):
    """+20 % hauled mass and a second start from standstill need more traction energy, so every run, the
    plan and the bound of the duty as run (solved on it: the hindsight yardstick) burn more than as
    planned; every run's energy balance closes to rounding (ems.checks)."""
    planned, run = ({r["strategy"]: r for r in d["rows"]} for d in perturbed["duties"])
    for s, r in run.items():
        assert r["completed"], (s, r["status"])
        assert r["fuel_soc_corrected_kg"] > planned[s]["fuel_soc_corrected_kg"], s
        if s != "bound":
            assert r["energy_balance_rel"] < 1e-9, s
            assert r["fuel_soc_corrected_kg"] > run["bound"]["fuel_soc_corrected_kg"], s  # the bound holds
    assert run["dp"]["duration_min"] > planned["dp"]["duration_min"] + 1.9  # the unplanned 120-s stop
    # the MPC's options reach its runs as planned and as run
    assert run["mpc-schedule"]["options"] == planned["mpc-schedule"]["options"] == {"block_s": 20.0}


def test_the_report_shows_the_perturbed_duty_in_every_table(perturbed):
    md = report_md(perturbed, [])
    assert "## short+heavier+extra-stop" in md
    assert "| battery-preferred, run heavier+extra-stop | 1 of 1 |" in md            # the summary
    assert "| best paper rule, run heavier+extra-stop |" in md                       # the information levels
    assert "| dp replayed, run heavier+extra-stop | the whole duty as run, offline |" in md


def test_without_perturbations_nothing_is_added():
    """A comparison without --perturb keeps its output as it was: no ``perturbation`` key, no second summary."""
    def done(strategy, kg):
        return {"duty": "d", "row": {"strategy": strategy, "vehicle": "v", "completed": True, "status": "finished",
                                     "fuel_soc_corrected_kg": kg, "optimiser_kg": kg},
                "series": None, "plan_soc": None}
    results = {("d.toml", "battery-preferred"): done("battery-preferred", 11.0), ("d.toml", "bound"): done("bound", 8.0)}
    table = tabulate(results, ["d.toml"], ("battery-preferred", "bound"))
    assert "summary_perturbed" not in table and "perturbation" not in table["duties"][0]
    assert all("perturbation" not in r for r in table["duties"][0]["rows"])
    assert split_case("d.toml") == ("d.toml", ()) and split_case(("d.toml", PERTURB)) == ("d.toml", PERTURB)


def test_a_bad_mpc_option_is_refused_before_any_run():
    with pytest.raises(ValueError, match="block_s must be in"):
        ems.compare("cases/vehicles/hybrid744.toml", ["examples/short_duty.toml"], ["mpc-none"], workers=1,
                    progress=False, options={"mpc-none": {"block_s": -1.0}})


@pytest.mark.parametrize("args, needle", [
    (["--perturb", "lighter"], "invalid choice: 'lighter'"),
    (["--duty", "cases/duties/trace_example.csv", "--perturb", "extra-stop"], "is a speed trace"),
])
def test_a_bad_perturbation_is_one_line_and_exit_2(tmp_path, args, needle):
    p = subprocess.run([sys.executable, "-m", "ems", "compare", *args, "--strategies", "battery-preferred",
                        "--out", str(tmp_path / "o")], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()
