"""Output safety (issue 19, items 4-5): ``--out`` checked before any work, file names made from case names
stay inside ``--out``, atomic files, and a folder that is a complete result or marked incomplete, also when
the command is killed. Kept quick: a two-move duty of a few minutes, the rules only."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import CASES, ROOT

from ems.outputs import (
    COMPLETE,
    INCOMPLETE,
    OutputError,
    Result,
    atomic_path,
    check_out,
    safe_name,
    state,
    write_text,
)

TINY = """
[track]
grade = [[0.0, 0.0]]
speed_limit = [[0.0, 20.0]]
[start]
dwell_s = 30
[[move]]
to_m = 300.0
hauled_t = 100
wagons = 2
wagon_type = "P4"
dwell_s = 60
[[move]]
to_m = 0.0
hauled_t = 0
wagons = 0
wagon_type = "P4"
dwell_s = 30
"""


def tiny_duty(folder: Path, name="tiny") -> Path:
    """A duty of two short moves (about 3 minutes), named ``name`` (any text: a name is not a path)."""
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / "tiny.toml"
    p.write_text(f"name = {name!r}\n" + TINY)
    return p


def renamed_vehicle(folder: Path, name: str) -> Path:
    """The hybrid 744 under another ``name``, its engine named by absolute path."""
    text = (CASES / "vehicles" / "hybrid744.toml").read_text()
    text = text.replace('name = "hybrid744"', f"name = {name!r}", 1)
    text = text.replace('file = "../engines/cat_c15.toml"', f'file = "{CASES / "engines" / "cat_c15.toml"}"', 1)
    p = folder / "vehicle.toml"
    p.write_text(text)
    return p


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "ems.cli", *args], capture_output=True, text=True, cwd=ROOT, **kw)


def files_under(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.is_file()}


# ---- names -----------------------------------------------------------------------------------------

def test_a_name_from_a_case_file_is_one_safe_file_name():
    assert safe_name("duty5") == "duty5" and safe_name("hybrid744") == "hybrid744"   # safe names unchanged
    for hostile in ("../../x", "/etc/passwd", "a/../../b", "..", ".", "", "a\0b", "C:\\x", "~/.ssh/y", "x" * 300,
                    "\u0161koda / 744"):
        name = safe_name(hostile)
        assert name and "/" not in name and "\\" not in name and "\0" not in name and ".." not in name, hostile
        assert not name.startswith(".") and len(name) <= 64, hostile
        assert Path(name).name == name and not Path(name).is_absolute()
    assert safe_name("x" * 300) != safe_name("x" * 299 + "y")          # a cut name keeps a hash of the whole


# ---- --out checked first -----------------------------------------------------------------------------

def test_an_out_that_cannot_be_written_is_one_line(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for bad, words in ((a_file, "is a file, not a folder"), (a_file / "below", "is a file, not a folder"),
                       ("a\0b", "NUL"), (tmp_path / ("n" * 300), "at most 255"),
                       (str(tmp_path) + "/abc" * 1100, "leaves no room")):
        with pytest.raises(OutputError, match=words) as exc:
            check_out(bad)
        assert "\n" not in str(exc.value)
    target = tmp_path / "new" / "deeper"
    assert check_out(target) == target and not (tmp_path / "new").exists()   # probed, nothing left behind
    assert os.listdir(tmp_path) == ["a_file"]


@pytest.mark.parametrize("command", [
    ["simulate", "--duty", "DUTY"], ["optimize", "--duty", "DUTY"], ["compare", "--duty", "DUTY"],
    ["sweep", "--duty", "DUTY"], ["reproduce"]])
def test_every_command_refuses_an_out_that_is_a_file_before_computing(tmp_path, command):
    """compare and reproduce used to fail only after computing everything: now at once (well below the
    time of a run), one line, exit 2."""
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    duty = tiny_duty(tmp_path)
    t0 = time.perf_counter()
    p = run(*[str(duty) if a == "DUTY" else a for a in command], "--out", str(a_file))
    assert p.returncode == 2, p.stderr
    assert p.stderr == f"ems: error: --out {a_file}: is a file, not a folder\n", p.stderr
    assert time.perf_counter() - t0 < 20


# ---- names inside --out ----------------------------------------------------------------------------

def test_case_names_with_dotdot_and_absolute_paths_write_inside_out(tmp_path):
    """A vehicle named ``../../escape`` and a duty named with an absolute path: simulate's CSV and figures
    and compare's report and figures are all inside --out, under names made safe."""
    cases = tmp_path / "cases"
    cases.mkdir()
    outside = tmp_path / "outside"
    vehicle = renamed_vehicle(cases, "../../escape")
    duty = tiny_duty(cases, name=str(outside / "abs"))
    before = files_under(tmp_path)
    out = tmp_path / "o" / "sim"
    p = run("simulate", "--vehicle", str(vehicle), "--duty", str(duty), "--strategy", "battery-preferred",
            "--dt", "0.5", "--out", str(out))
    assert p.returncode == 0, p.stderr
    new = files_under(tmp_path) - before
    assert new and all(out in f.parents for f in new), new
    assert {f.name for f in new} == {f"escape_{safe_name(str(outside / 'abs'))}_battery-preferred{s}"
                                     for s in (".csv", "_duty.png", "_run.png")}
    out = tmp_path / "o" / "cmp"
    p = run("compare", "--vehicle", str(vehicle), "--duty", str(duty), "--strategies", "battery-preferred",
            "--dt", "0.5", "--workers", "1", "--out", str(out))
    assert p.returncode == 0, p.stderr
    new = files_under(tmp_path) - before
    assert all(f.is_relative_to(tmp_path / "o") for f in new), new
    assert not outside.exists() and not (tmp_path.parent / "escape").exists()
    assert (out / "figures" / f"soc_{safe_name(str(outside / 'abs'))}.png").is_file()
    assert state(out) == "complete"


# ---- atomic files and markers ---------------------------------------------------------------------

def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "results.json"
    write_text(target, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half of the new")
            raise RuntimeError("killed")
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["results.json"]


def test_a_result_is_complete_only_when_finished_and_intact(tmp_path):
    out = tmp_path / "out"
    r = Result(out, "test").begin()
    write_text(out / "a.txt", "a")
    write_text(out / "figures" / "b.png", "b")
    assert state(out) == "incomplete"
    r.add(out / "a.txt", out / "figures" / "b.png")
    r.finish()
    assert state(out) == "complete" and not (out / INCOMPLETE).exists()
    r = Result(out, "test").begin()                      # a second result that writes a.txt only
    assert state(out) == "incomplete" and not (out / COMPLETE).exists()
    write_text(out / "a.txt", "a2")
    r.add(out / "a.txt")
    r.finish()
    assert state(out) == "complete" and not (out / "figures" / "b.png").exists()   # the stale figure removed
    (out / "a.txt").write_text("edited")
    assert state(out) == "incomplete"                    # a file changed after the marker: not that result


KILLED_WRITER = """
import os, sys
from pathlib import Path
import ems.outputs as o
import ems.studies.compare_report as report
table = {{"duties": [], "setup": {{}}, "summary": {{}}}}
def dies_after_one(path, text):
    real(path, text)                # results.json of the new report written, then killed (as SIGKILL:
    os._exit(9)                     # no finally, no atexit)
real = o.write_text
report.write_text = dies_after_one
report.write_figures = lambda table, out: []
report.write_outputs(table, Path(sys.argv[1]))
"""


def test_a_compare_report_killed_while_written_is_marked_incomplete(tmp_path):
    out = tmp_path / "report"
    r = Result(out, "ems compare").begin()
    for name in ("report.md", "results.json"):
        write_text(out / name, "an earlier, complete report")
        r.add(out / name)
    r.finish()
    assert state(out) == "complete"
    p = subprocess.run([sys.executable, "-c", KILLED_WRITER.format(), str(out)], cwd=ROOT, capture_output=True,
                       text=True)
    assert p.returncode == 9, p.stderr
    assert state(out) == "incomplete" and (out / INCOMPLETE).is_file()
    assert not [f for f in os.listdir(out) if f.endswith(".tmp")]


def test_a_compare_killed_mid_run_leaves_a_complete_or_a_marked_folder(tmp_path):
    """SIGKILL of ``ems compare`` at the moment it marks the folder (it begins writing): the folder holds
    a complete result or one marked incomplete, never the earlier report looking complete."""
    duty = tiny_duty(tmp_path)
    out = tmp_path / "report"
    cmd = ["compare", "--duty", str(duty), "--strategies", "diesel-preferred,battery-preferred", "--dt", "0.5",
           "--workers", "1", "--out", str(out)]
    assert run(*cmd).returncode == 0 and state(out) == "complete"
    first = (out / COMPLETE).read_text()
    proc = subprocess.Popen([sys.executable, "-m", "ems.cli", *cmd], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        while time.time() - t0 < 60 and proc.poll() is None and not (out / INCOMPLETE).exists():
            time.sleep(0.005)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    seen = state(out)
    assert seen in ("complete", "incomplete")
    if seen == "complete":                              # finished before the kill: then it is the new result
        assert (out / COMPLETE).read_text() != first
    else:
        assert (out / INCOMPLETE).is_file() and not (out / COMPLETE).exists()


def test_a_result_in_a_relative_folder_is_complete(tmp_path, monkeypatch):
    """``--out`` given relative to the working folder (compare's default ``reports``): the files written as
    relative paths are listed in ``complete.json`` by their names inside the folder, and it reads back
    complete."""
    from ems.outputs import Result, state, write_text
    monkeypatch.chdir(tmp_path)
    result = Result("reports", "test").begin()
    write_text("reports/report.md", "x\n")
    result.add(Path("reports/report.md"))
    result.finish()
    assert state("reports") == "complete"
    assert "report.md" in (tmp_path / "reports" / "complete.json").read_text()
