"""ems sweep (issue 9): scenarios from --set, the same results locally and on a Dask cluster, resuming
after a killed run, one-line errors. Kept quick: the rules and the bound on duty 7 at a coarse step."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
from conftest import CASES, ROOT

from ems.studies.scenario import (
    MASS_LIMIT_T,
    SweepError,
    label,
    make_scenario,
    parse_set,
    write_toml,
)
from ems.studies.sweep import JOURNAL, KEY, read_journal, run_scenario_task, sweep

VEHICLE = str(CASES / "vehicles" / "hybrid744.toml")
DUTY = str(CASES / "duties" / "duty7.toml")
ENGINES = f"{CASES / 'engines' / 'cat_c15.toml'},{CASES / 'engines' / 'tedom_td242.toml'}"
SETS = ["battery.capacity_kWh=100,300", f"engine={ENGINES}"]          # 2 x 2
FAST = dict(dt_s=0.5, step_s=5.0, progress=False, figures=False)
BASE = tomllib.loads((CASES / "vehicles" / "hybrid744.toml").read_text())


def _results(rows):
    return [{k: v for k, v in r.items() if k != "compute_s"} for r in rows]


# ---- scenarios ------------------------------------------------------------------------------------

def test_capacity_is_met_by_whole_strings_and_the_mass_follows_the_components():
    _, info0 = make_scenario(VEHICLE, BASE, {})
    info = info0
    assert info["strings_in_parallel"] == 12 and info["mass_t"] == 74 and not info["over_mass_limit"]
    string_kWh = 326 * 23 * 2.3 / 1e3
    data, info = make_scenario(VEHICLE, BASE, {"battery.capacity_kWh": 100.0})
    assert data["battery"]["strings_in_parallel"] == 6 and info["installed_kWh"] == pytest.approx(6 * string_kWh)
    six_strings_t = 326 * 6 * 0.55 * 1.5 / 1e3      # hybrid744.toml: cell_mass_kg, pack_mass_factor
    assert info["mass_t"] == pytest.approx(74 - six_strings_t)        # 12 strings -> 6
    assert data["locomotive"]["adhesion_mass_t"] == data["locomotive"]["mass_t"]   # all axles powered
    td242 = str(CASES / "engines" / "tedom_td242.toml")
    _, small = make_scenario(VEHICLE, BASE, {"engine": td242})
    assert small["mass_t"] == pytest.approx(74 - (2178 - 1026.5) / 1e3) and small["engine_kW"] == 242
    assert small["generator_kW"] == pytest.approx(info0["generator_kW"] * 242 / 403, rel=1e-5)  # matched to the engine
    _, big = make_scenario(VEHICLE, BASE, {"battery.capacity_kWh": 400.0})
    assert big["mass_t"] > MASS_LIMIT_T and big["over_mass_limit"]
    data, info = make_scenario(VEHICLE, BASE, {"battery.capacity_kWh": 400.0, "locomotive.mass_t": 70.0})
    assert info["mass_t"] == 70.0                    # a mass set by --set is taken as given


def test_a_field_of_the_engine_file_is_swept_through_an_engine_file_of_the_scenario(tmp_path):
    """``engine_file.idle_fuel_lph=1,4``: each scenario's vehicle names its own engine file, the base engine's
    with that one field changed; the loaded engines' idle fuel (the zero-torque column at idle speed)
    differs by the factor of 4, everything else of the vehicle the same."""
    from ems.studies.sweep import build_scenarios
    from sim.cases.vehicles import load_vehicle
    axes, scenarios = build_scenarios(VEHICLE, ["engine_file.idle_fuel_lph=1,4"], tmp_path)
    assert [s.assignments for s in scenarios] == [{"engine_file.idle_fuel_lph": 1.0}, {"engine_file.idle_fuel_lph": 4.0}]
    engines = [tomllib.loads(Path(tomllib.loads(Path(s.file).read_text())["engine"]["file"]).read_text())
               for s in scenarios]
    assert [e["idle_fuel_lph"] for e in engines] == [1.0, 4.0] and engines[0]["name"] == "CAT C15 403 kW"
    a, b = (load_vehicle(s.file) for s in scenarios)
    assert b.engine.fuel_rate_kgps[0, 0] == pytest.approx(4.0 * a.engine.fuel_rate_kgps[0, 0], rel=1e-12)
    assert a.loco.mass_kg == b.loco.mass_kg and a.battery.capacity_J == b.battery.capacity_J
    with pytest.raises(SweepError, match="did you mean 'engine_file.idle_fuel_lph'"):
        parse_set("engine_file.idle_fuel_lp=1")


def test_values_and_the_writer():
    assert parse_set("battery.capacity_kWh=100:400:50")[1] == [100, 150, 200, 250, 300, 350, 400]
    assert parse_set("battery.cell_resistance_mohm=1.0, 1.5")[1] == [1.0, 1.5]
    assert parse_set("traction_motor.count=2:4:1")[1] == [2, 3, 4]
    assert len(parse_set(f"engine={CASES / 'engines'}/*.toml")[1]) == 4     # the paper's Table I
    for bad in ("traction_motor.count=2.5", "battery.capacity_kWh=400:100:50", "battery.capacity_kWh=a,b",
                "name=1", "engine=/nowhere/*.toml", "battery.capacity_kWh"):
        with pytest.raises(SweepError):
            parse_set(bad)
    assert tomllib.loads(write_toml(BASE)) == BASE
    assert label({}) == "base"          # a sweep without --set: the base vehicle, one scenario


# ---- the sweep: local and Dask, resume --------------------------------------------------------------

def test_a_2x2_sweep_gives_the_same_results_locally_and_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = sweep(VEHICLE, [DUTY], SETS, tmp_path / "local", workers=2, **FAST)
    assert local["scenarios"] == 4 and local["ran"] == 12 and len(local["rows"]) == 12
    assert all(r["completed"] for r in local["rows"])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = sweep(VEHICLE, [DUTY], SETS, tmp_path / "dask", executor="dask",
                     scheduler=cluster.scheduler_address, **FAST)
    assert _results(dask["rows"]) == _results(local["rows"])
    by = {(r["scenario"], r["strategy"]): r for r in local["rows"]}
    for r in local["rows"]:                          # no rule beats the bound of its scenario
        assert r["fuel_soc_corrected_kg"] >= by[(r["scenario"], "bound")]["fuel_soc_corrected_kg"] - 1e-9
    pq = pytest.importorskip("pyarrow.parquet")
    assert pq.read_table(tmp_path / "local" / "results.parquet").num_rows == 12


def test_resuming_repeats_no_finished_task(tmp_path):
    out = tmp_path / "sweep"
    calls = []

    class Killed(Exception):
        pass

    def dies_after_five(task):
        if len(calls) == 5:
            raise Killed
        calls.append((task.setup.vehicle, task.strategy))
        return run_scenario_task(task)
    with pytest.raises(Killed):
        sweep(VEHICLE, [DUTY], SETS, out, workers=1, task_fn=dies_after_five, **FAST)
    first = {tuple(r[k] for k in KEY) for r in read_journal(out / JOURNAL)}
    assert len(first) == 5
    with open(out / JOURNAL, "a") as f:              # a row cut short by the kill: dropped, its task runs again
        f.write("0123abcd,cases/du")
    again = []

    def counting(task):
        again.append((task.setup.vehicle, task.strategy))
        return run_scenario_task(task)
    res = sweep(VEHICLE, [DUTY], SETS, out, workers=1, task_fn=counting, **FAST)
    assert res["ran"] == 7 and res["resumed"] == 5 and len(again) == 7
    assert not set(again) & set(calls)
    keys = [tuple(r[k] for k in KEY) for r in read_journal(out / JOURNAL)]
    assert len(keys) == len(set(keys)) == 12


def test_a_killed_cli_sweep_resumes_where_it_stopped(tmp_path):
    """SIGKILL of a running ``ems sweep`` (one worker): the rerun runs exactly the tasks not in the file."""
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "ems.cli", "sweep", "--vehicle", VEHICLE, "--duty", DUTY, *sum((["--set", s] for s in SETS), []),
           "--dt", "0.5", "--step", "5", "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    try:
        while time.time() - t0 < 60:
            if (out / JOURNAL).exists() and len(read_journal(out / JOURNAL)) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    done = {tuple(r[k] for k in KEY) for r in read_journal(out / JOURNAL)}
    assert 2 <= len(done) < 12
    ran = []

    def counting(task):
        ran.append(task)
        # absolute files: a Dask worker may run in another working folder
        assert os.path.isabs(task.duty) and os.path.isabs(task.setup.vehicle)
        return run_scenario_task(task)
    res = sweep(VEHICLE, [DUTY], SETS, out, workers=1, task_fn=counting, **FAST)
    assert len(ran) == res["ran"] == 12 - len(done)
    keys = [tuple(r[k] for k in KEY) for r in read_journal(out / JOURNAL)]
    assert len(keys) == len(set(keys)) == 12


# ---- the command line -------------------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["--set", "battery.capacty_kWh=100:300:100"], "did you mean 'battery.capacity_kWh'"),
    (["--set", "locomotive.mass=70,72"], "did you mean 'locomotive.mass_t'"),
    (["--set", "battery.capacity_kWh=300:100:100"], "stop >= start"),
    (["--set", "engine=cases/engines/nothing*.toml"], "no file matches"),
    (["--set", "battery.cell_min_V=3.0"], "battery.cell_min_V"),   # a scenario the loader refuses
    (["--strategies", "conventional"], "baseline"),
])
def test_a_bad_set_is_a_one_line_error(tmp_path, capsys, args, words):
    from ems.cli import main
    rc = main(["sweep", "--duty", DUTY, "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("ems: error: ") and err.count("\n") == 1 and words in err, err


def test_the_cli_sweep_writes_results_and_figures(tmp_path, capsys):
    from ems.cli import main
    out = tmp_path / "o"
    rc = main(["sweep", "--duty", DUTY, "--set", "battery.capacity_kWh=100,400", "--strategies", "battery-preferred",
               "--dt", "0.5", "--step", "5", "--workers", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "ABOVE 74 t" in text and "1 scenarios above the 74 t limit" in text
    for name in ("results.csv", "results.parquet", "fuel_vs_battery.png", "pareto.png", "gap_vs_battery.png"):
        assert (out / name).exists(), name
