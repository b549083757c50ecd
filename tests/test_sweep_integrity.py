"""A sweep's resume cannot lie (issue 19, item 6): the resume key holds the contents of every file a task
reads, journal rows carry checksums, one sweep per folder (a lock), the grid's size bounded before anything is
written, a killed sweep leaves a folder marked incomplete with no stale summaries and no orphaned workers,
and resumed equals uninterrupted. Kept quick: a two-move duty, the rules only, dt 0.5 s, one worker in-process
except where a subprocess is the point."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import CASES, ROOT
from test_outputs import tiny_duty

from ems.outputs import COMPLETE, INCOMPLETE, LOCK, FolderLock, OutputError, state
from ems.studies.sweep import (
    JOURNAL,
    KEY,
    TABLE,
    read_journal,
    run_scenario_task,
    sweep,
)

VEHICLE = str(CASES / "vehicles" / "hybrid744.toml")
RULES = ("diesel-preferred", "battery-preferred")
FAST = dict(strategies=RULES, bound=False, dt_s=0.5, step_s=5.0, progress=False, figures=False, workers=1)
SETS = ["battery.capacity_kWh=100,300"]


def _results(rows):
    return [{k: v for k, v in r.items() if k != "compute_s"} for r in rows]


def counting(ran):
    def task(t):
        ran.append((Path(t.setup.vehicle).stem, t.strategy))
        return run_scenario_task(t)
    return task


def cli_sweep(out, duty, sets, *extra):
    return [sys.executable, "-m", "ems.cli", "sweep", "--duty", str(duty), *sum((["--set", s] for s in sets), []),
            "--strategies", ",".join(RULES), "--no-bound", "--dt", "0.5", "--step", "5", "--out", str(out), *extra]


def test_an_edited_duty_file_is_run_again_not_resumed(tmp_path):
    """The resume key holds a hash of the duty file's contents (and the vehicle's, engine's and map's): the
    same path with more hauled mass is four new tasks with other fuel, not the old rows resumed."""
    duty = tiny_duty(tmp_path / "cases")
    out = tmp_path / "sweep"
    first = sweep(VEHICLE, [str(duty)], SETS, out, **FAST)
    assert first["ran"] == 4
    again = sweep(VEHICLE, [str(duty)], SETS, out, **FAST)
    assert again["ran"] == 0 and again["resumed"] == 4 and _results(again["rows"]) == _results(first["rows"])
    duty.write_text(duty.read_text().replace("hauled_t = 100", "hauled_t = 400"))
    ran = []
    heavier = sweep(VEHICLE, [str(duty)], SETS, out, task_fn=counting(ran), **FAST)
    assert heavier["ran"] == 4 and len(ran) == 4
    for old, new in zip(first["rows"], heavier["rows"]):
        assert new["fuel_kg"] > old["fuel_kg"] and new["inputs_sha"] != old["inputs_sha"]


def test_an_edited_or_damaged_journal_row_is_run_again(tmp_path, capsys):
    duty = tiny_duty(tmp_path / "cases")
    out = tmp_path / "sweep"
    first = sweep(VEHICLE, [str(duty)], SETS, out, **FAST)
    lines = (out / JOURNAL).read_bytes().split(b"\n")
    fuel = str(first["rows"][1]["fuel_kg"]).encode()
    assert fuel in lines[2]
    lines[2] = lines[2].replace(fuel, b"0.001")                         # a row edited by hand
    lines[3] = lines[3][:40] + b"\xff" + lines[3][41:]                  # a byte that is not UTF-8
    (out / JOURNAL).write_bytes(b"\n".join(lines))
    notes, ran = [], []
    res = sweep(VEHICLE, [str(duty)], SETS, out, task_fn=counting(ran), note=notes.append, **FAST)
    assert res["ran"] == 2 and res["rerun_damaged_rows"] == 2 and len(ran) == 2
    assert len(notes) == 1 and "2 rows not intact" in notes[0] and "line 3, 4" in notes[0]
    assert _results(res["rows"]) == _results(first["rows"])
    assert len(read_journal(out / JOURNAL)) == 4


def test_a_journal_that_is_not_one_is_a_one_line_error(tmp_path, capsys):
    from ems.cli import main
    duty = tiny_duty(tmp_path / "cases")
    for name, data, words in (("binary", b"\xff\xfe\x00garbage\n", "not UTF-8"),
                              ("old", b"scenario_id,duty,strategy,dt_s,step_s\n", "cannot be verified")):
        out = tmp_path / name
        out.mkdir()
        (out / JOURNAL).write_bytes(data)
        rc = main(["sweep", "--duty", str(duty), "--no-bound", "--dt", "0.5", "--step", "5", "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("ems: error: ") and err.count("\n") == 1 and words in err, err
        assert not (out / LOCK).exists()                                 # released


def test_a_second_sweep_on_a_locked_out_is_refused_and_a_dead_ones_lock_taken_over(tmp_path, capsys):
    from ems.cli import main
    duty = tiny_duty(tmp_path / "cases")
    out = tmp_path / "sweep"
    args = ["sweep", "--duty", str(duty), "--set", SETS[0], "--strategies", "battery-preferred", "--no-bound",
            "--dt", "0.5", "--step", "5", "--workers", "1", "--out", str(out)]
    out.mkdir()
    with FolderLock(out, "a running sweep"):                              # held by this (live) process
        with pytest.raises(OutputError):
            FolderLock(out, "another").acquire()
        rc = main(args)
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and "another sweep is running on this folder" in err, err
        assert not (out / JOURNAL).exists()                               # nothing run, nothing written
    assert not (out / LOCK).exists()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (out / LOCK).write_text(json.dumps({"pid": int(dead.stdout), "host": os.uname().nodename, "since": "then"}))
    rc = main(args)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert f"ems: note: took over the lock of process {int(dead.stdout)}" in captured.err
    assert not (out / LOCK).exists() and state(out) == "complete"


def test_the_grid_is_bounded_before_any_scenario_file_is_written(tmp_path):
    """Two 1000-value axes used to write 10^6 scenario files before running anything."""
    out = tmp_path / "sweep"
    p = subprocess.run(cli_sweep(out, CASES / "duties" / "duty7.toml",
                                 ["battery.capacity_kWh=1:1000:1", "battery.cell_resistance_mohm=1:1000:1"]),
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "1000000 scenarios" in p.stderr and "at most 10000" in p.stderr
    assert not out.exists()


def test_an_engine_axis_given_a_vehicle_file_is_one_line(tmp_path, capsys):
    from ems.cli import main
    rc = main(["sweep", "--duty", str(CASES / "duties" / "duty7.toml"), "--set", f"engine={VEHICLE}",
               "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "is not an engine case file" in err and "hybrid744.toml" in err, err


def test_an_unreachable_scheduler_is_one_line(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import ems.studies.sweep as sw
    from ems.studies.scenario import SweepError
    monkeypatch.setattr(sw, "SCHEDULER_TIMEOUT_S", 1.0)
    duty = tiny_duty(tmp_path / "cases")
    with pytest.raises(SweepError, match="cannot reach the scheduler") as exc:
        sweep(VEHICLE, [str(duty)], SETS, tmp_path / "o", executor="dask", scheduler="tcp://127.0.0.1:1",
              **{k: v for k, v in FAST.items() if k != "workers"})
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "o" / LOCK).exists() and state(tmp_path / "o") == "incomplete"


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        if int(text[text.rindex(")") + 2:].split()[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return text[text.rindex(")") + 2:].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
def test_a_killed_sweep_is_marked_incomplete_leaves_no_workers_and_resumes_to_the_uninterrupted_result(tmp_path):
    """A finished 2-scenario sweep, then a 12-scenario sweep in the same folder killed (SIGKILL) once two rows
    are in: the folder is marked INCOMPLETE, the first sweep's results.parquet and figures are gone (they
    would have looked like this grid's), the two pool workers die with the main process; resumed, the rows
    equal those of the same sweep run without interruption and the folder is complete."""
    duty = tiny_duty(tmp_path / "cases")
    out = tmp_path / "sweep"
    first = subprocess.run(cli_sweep(out, duty, SETS, "--workers", "1"), capture_output=True, text=True, cwd=ROOT)
    assert first.returncode == 0, first.stderr
    assert state(out) == "complete" and (out / TABLE).exists() and (out / "pareto.png").exists()
    grid = ["battery.capacity_kWh=100:650:50"]                          # 12 scenarios x 2 rules
    proc = subprocess.Popen(cli_sweep(out, duty, grid, "--workers", "2"), cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    workers = []
    try:
        t0 = time.time()
        while time.time() - t0 < 120 and proc.poll() is None:
            workers = [k for k in _children(proc.pid) if "spawn_main" in Path(f"/proc/{k}/cmdline").read_text()]
            if len(read_journal(out / JOURNAL)) >= 2 + 4:                # two rows of this grid beyond the first's
                break
            time.sleep(0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it was killed"
    assert state(out) == "incomplete" and (out / INCOMPLETE).exists() and not (out / COMPLETE).exists()
    assert not (out / TABLE).exists() and not (out / "pareto.png").exists()
    assert len(workers) == 2
    t0 = time.time()
    while time.time() - t0 < 10 and any(map(_alive, workers)):
        time.sleep(0.1)
    assert not any(map(_alive, workers)), "pool workers outlived the killed sweep"
    done = len(read_journal(out / JOURNAL))
    ran = []
    resumed = sweep(VEHICLE, [str(duty)], grid, out, task_fn=counting(ran), note=lambda text: None, **FAST)
    assert len(ran) == resumed["ran"] == 24 - done and resumed["resumed"] == done    # the first grid's 4 included
    whole = sweep(VEHICLE, [str(duty)], grid, tmp_path / "whole", **FAST)
    assert _results(resumed["rows"]) == _results(whole["rows"]) and len(whole["rows"]) == 24
    keys = [tuple(r[k] for k in KEY) for r in read_journal(out / JOURNAL)]
    assert len(keys) == len(set(keys)) == 24
    assert state(out) == "complete"


def test_a_sweep_refused_for_bad_input_leaves_the_previous_result_as_it_was(tmp_path):
    """A scenario the loader refuses is found before the folder is marked: the finished sweep's summaries and
    marker stay (only a sweep that starts running replaces them)."""
    from sim.cases.errors import CaseError
    duty = tiny_duty(tmp_path / "cases")
    out = tmp_path / "sweep"
    sweep(VEHICLE, [str(duty)], SETS, out, **{**FAST, "figures": True})
    assert state(out) == "complete" and (out / TABLE).exists()
    with pytest.raises(CaseError, match="battery.cell_min_V"):
        sweep(VEHICLE, [str(duty)], ["battery.cell_min_V=3.0"], out, **FAST)
    assert state(out) == "complete" and (out / TABLE).exists() and not (out / LOCK).exists()
