"""``ems sweep``: a component sizing study, battery and engine size against fuel, rules and the bound.

The grid is the product of the ``--set`` axes (``ems.studies.scenario``: any numeric vehicle field, the installed
battery energy, the engine file); every scenario is written as a vehicle case file into
``OUT/scenarios/<id>.toml`` and every (scenario, duty, strategy) is one task: ``ems.studies.compare.run_task``
on those files, so the local pool and a Dask worker run exactly the same code on the same files (a
Dask cluster's workers must see ``OUT`` and the case folder under the same paths: a shared file system).

Results are streamed: each finished task is one line appended to ``OUT/results.csv`` (written and
flushed as one write), so an interrupted sweep, run again with the same ``--out``, skips every task
whose line is there and runs the rest; a line cut short by a kill is dropped (it is not a complete
row) and its task runs again. A task is known by (scenario id, duty file, strategy, dt_s, step_s,
inputs_sha): the scenario id is a hash of the scenario's file, and ``inputs_sha`` a hash of the contents
of every file the task reads (the scenario's vehicle file, its engine file and fuel map, the duty file or
trace), so an edited duty, engine or map is a new task, never an old row resumed. Every row ends with a
checksum of its cells (``row_sha``); a row that does not match (edited by hand, damaged, not UTF-8, not
CSV) is dropped, with a note, and its task runs again. When every task is in, ``OUT/results.parquet``
holds the sweep's rows (this grid's only) with the gap of each strategy to the bound of its scenario and
duty (``gap_bound_pct``), and the figures are written (``ems.studies.sweep_figures``). With
``objective="cost"`` every row is priced as a shift and every scenario and strategy gets its cost of
ownership per year, the cost-optimal scenario per strategy and the Pareto front of capital against running
cost (``ems.studies.sweep_cost``).

One sweep at a time per folder: ``OUT/sweep.lock`` (``ems.outputs.FolderLock``) refuses a second sweep
(one line, exit 2); the lock of a process that no longer runs is taken over with a note. While a sweep
runs, ``OUT/INCOMPLETE`` marks the folder, and the previous sweep's summaries (results.parquet, the
figures) are removed when it starts, so that an interrupted grid never leaves another grid's summaries
looking like its own; ``OUT/complete.json`` (the files, their sizes and SHA-256) is written when it
finishes (``ems.outputs.Result``). The grid's size is checked (``scenario.MAX_SCENARIOS``) before any
scenario file is written. A Dask scheduler that cannot be reached or goes away is one line.

Choices made here:

* the strategies are the paper's rules by default (``ecms`` and ``a-ecms`` on request: ``ecms`` searches its
  factor for every scenario and duty, some 15-25 runs), the lower bound is added unless ``bound=False``;
  ``conventional`` is refused (it runs on the baseline vehicle, the same in every scenario: ``ems compare``);
* the runs are not measured against the bound of their own trajectories (``Setup.own_bounds``: a
  sizing study compares scenarios, and that bound doubles a rule run's time); the bound row is there;
* the MPC, if asked for, previews with its own plan (``ems.mpc.controller.mpc_for``), not an NLP's;
* a failed task (a solver's status, a duty not completed) is a row with its status, as in ``ems compare``;
  an exception in a task stops the sweep (the rows done stay in the file);
* a resumed sweep must have the same swept paths (the file's columns); another grid over the same paths
  reuses the scenarios it shares.
"""
from __future__ import annotations

import contextlib
import csv
import io
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ems.outputs import (
    COMPLETE,
    INCOMPLETE,
    FolderLock,
    Result,
    make_folder,
    read_manifest,
    write_text,
)
from ems.studies.compare import PAPER_RULES, STRATEGIES, Setup, Task, gap_pct, run_task
from ems.studies.scenario import (
    ENGINE,
    SweepError,
    contents_hash,
    engine_scenario,
    label,
    make_scenario,
    parse_sets,
    scenario_id,
    vehicle_files,
    write_toml,
)

DEFAULT_STRATEGIES = PAPER_RULES
KEY = ("scenario_id", "duty", "strategy", "dt_s", "step_s", "inputs_sha")
CHECKSUM = "row_sha"       # the journal's last column: a hash of the row's other cells
INFO = ("scenario", "engine_model", "engine_kW", "generator_kW", "installed_kWh", "strings_in_parallel", "battery_mass_t",
        "mass_t", "adhesion_mass_t", "mass_derived", "over_mass_limit")
RESULT = ("completed", "status", "fuel_kg", "fuel_soc_corrected_kg", "soc_end", "duration_min", "engine_starts",
          "engine_on_min", "idle_min", "time_lost_s", "compute_s")
# what a run's cost needs beside RESULT (``ems.economics.row_use``: the recharge's engine time, the battery's wear):
# journalled for every objective, so that a fuel sweep's folder is costed later without a run; in the rows
# of ``--objective cost`` only
USE = ("recharge_kg", "recharge_s", "battery_throughput_kWh", "battery_equivalent_full_cycles",
       "battery_cycle_wear_share", "battery_max_dod", "battery_rainflow_cycles")
JOURNAL = "results.csv"
TABLE = "results.parquet"
FIGURES = ("fuel_vs_battery.png", "pareto.png", "gap_vs_battery.png",   # ems.studies.sweep_figures
           "cost_of_ownership.png", "cost_pareto.png")                  # the last two: --objective cost


@dataclass(frozen=True)
class Scenario:
    id: str
    file: str                  # the written vehicle case
    assignments: dict          # path -> value (engine: the file's absolute path)
    info: dict                 # ems.studies.scenario.make_scenario's report
    files_sha: str = ""        # contents of the vehicle, engine and map files (scenario.contents_hash)


def build_scenarios(vehicle: str, sets, out: Path) -> tuple[list[tuple[str, list]], list[Scenario]]:
    """Write every scenario's case file of the axes (``parse_sets``' output, or the ``--set`` texts), check
    each with the loader. Returns (axes, scenarios); a bad ``--set`` is a SweepError, a scenario the loader
    refuses a CaseError."""
    import itertools

    from sim.cases.schema import read_toml
    from sim.cases.vehicles import load_vehicle
    axes = parse_sets(sets) if all(isinstance(t, str) for t in sets) else list(sets)
    base = read_toml(Path(vehicle))
    load_vehicle(vehicle)                       # the base file itself: its own errors first
    folder = out.resolve() / "scenarios"      # absolute: a Dask worker's working folder may be another
    folder.mkdir(parents=True, exist_ok=True)
    scenarios = []
    for values in itertools.product(*(v for _, v in axes)):
        assignments = dict(zip((p for p, _ in axes), values))
        data, info = make_scenario(vehicle, base, assignments)
        data["name"] = f"{base['name']} [{label(assignments)}]" if assignments else base["name"]
        engine = engine_scenario(data["engine"]["file"], assignments)
        if engine is not None:  # an engine file with changed fields, beside the vehicle file naming it
            engine_text = write_toml(engine)
            engine_path = folder / f"engine_{scenario_id(engine_text)}.toml"
            _write_once(engine_path, engine_text)
            data["engine"]["file"] = str(engine_path)
        text = write_toml(data)
        sid = scenario_id(text)
        path = folder / f"{sid}.toml"
        _write_once(path, text)
        load_vehicle(path)                      # every check of the one loader (a CaseError names the file)
        scenarios.append(Scenario(sid, str(path), assignments, {"scenario": label(assignments), **info},
                                  contents_hash(vehicle_files(path))))
    return axes, scenarios


def _write_once(path: Path, text: str):
    """Write ``text`` to ``path`` unless it holds it already (atomically: a resumed sweep never reads half)."""
    if not path.exists() or path.read_bytes() != text.encode():
        write_text(path, text)


def columns(axes) -> list[str]:
    return list(KEY) + [p for p, _ in axes] + list(INFO) + list(RESULT) + list(USE) + [CHECKSUM]


def task_key(sc: Scenario, duty: str, duty_sha: str, strategy: str, dt_s: float, step_s: float) -> tuple:
    """A task as the journal knows it: the scenario, the duty file as given, the strategy, the steps, and a
    hash of the contents of every file the task reads (the scenario's vehicle, engine and map, the duty):
    an edited file is a new task, never a resumed old one."""
    return (sc.id, duty, strategy, float(dt_s), float(step_s), _combine(sc.files_sha, duty_sha))


def _combine(*hashes) -> str:
    import hashlib
    return hashlib.sha256("/".join(hashes).encode()).hexdigest()[:16]


def run_scenario_task(task: Task) -> dict:
    """One task in a worker: the row of ``ems.studies.compare.run_task`` without the series."""
    return run_task(task)["row"]


# ---- the journal (results.csv) ----------------------------------------------------------------------

def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


TEXT = {"scenario_id", "duty", "strategy", "scenario", "engine_model", "status", "inputs_sha", ENGINE}


def _parse(text, col=""):
    if text == "":
        return None
    if col in TEXT:
        return text
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def row_checksum(cells) -> str:
    """SHA-256 (16 hex digits) of a row's cells as written (every column but the checksum)."""
    import hashlib
    return hashlib.sha256("\x1f".join(cells).encode("utf-8", "surrogateescape")).hexdigest()[:16]


def _journal_lines(path: Path):
    """(line number, text) of every line of the journal ended by a newline (a last line without one was cut
    short by a kill), and the numbers of lines that are not UTF-8 (damaged rows)."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SweepError(f"--out {path.parent}: {path.name} cannot be read ({exc.strerror or exc})") from None
    lines, bad = [], []
    for n, line in enumerate(raw.split(b"\n")[:-1], start=1):
        try:
            lines.append((n, line.decode("utf-8")))
        except UnicodeDecodeError:
            bad.append(n)
    return lines, bad


def read_journal(path: Path, cols: list[str] | None = None, damaged: list | None = None,
                 without_use: list | None = None) -> list[dict]:
    """The complete, intact rows of a journal. A line cut short by a kill, a line that is not UTF-8 or not
    CSV, a row of the wrong length and a row whose checksum does not match its cells (edited or damaged)
    are left out (their line numbers appended to ``damaged``): their tasks run again. With ``cols``, a
    journal with other columns is a SweepError (another sweep's folder, or one written before the
    checksums), except one of this sweep written without the ``USE`` columns (an earlier version): none of
    its rows is read (their line numbers appended to ``without_use``), so their tasks run again."""
    damaged = [] if damaged is None else damaged
    without_use = [] if without_use is None else without_use
    if not path.exists():
        return []
    lines, bad = _journal_lines(path)
    if bad and bad[0] == 1:
        raise SweepError(f"--out {path.parent}: {path.name} is not a journal of ems sweep (its first line is "
                         f"not UTF-8 text); move it away or use another --out")
    if not lines or lines[0][0] != 1 or not lines[0][1]:
        return []
    damaged.extend(bad)
    try:
        header = next(csv.reader([lines[0][1]]))
    except csv.Error:
        header = []
    if cols is not None and header != cols and header == [c for c in cols if c not in USE]:
        without_use.extend(n for n, line in lines[1:] if line)
        return []
    if cols is not None and header != cols:
        if header[-1:] != [CHECKSUM] or "inputs_sha" not in header:
            raise SweepError(f"--out {path.parent}: {path.name} is not a journal of this ems sweep (no row "
                             f"checksums or input hashes: an earlier version, or another file); its rows cannot "
                             f"be verified: move it away or use another --out")
        raise SweepError(f"--out {path.parent}: {path.name} holds a sweep with other columns "
                         f"({', '.join(h for h in header if h not in KEY + INFO + RESULT) or 'no --set'}); "
                         f"use another --out")
    rows = []
    for n, line in lines[1:]:
        if not line:
            continue
        try:
            fields = next(csv.reader([line]))
        except (csv.Error, StopIteration):
            damaged.append(n)
            continue
        if len(fields) != len(header) or (header[-1] == CHECKSUM and row_checksum(fields[:-1]) != fields[-1]):
            damaged.append(n)
            continue
        rows.append({h: _parse(f, h) for h, f in zip(header, fields) if h != CHECKSUM})
    return rows


def _row_line(row: dict, cols: list[str]) -> str:
    cells = [_cell(row.get(c)) for c in cols[:-1]]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(cells + [row_checksum(cells)])
    return buf.getvalue()


class Journal:
    """Append-only CSV of finished tasks, each row ending with its checksum; on opening, the rows that are
    not intact (``read_journal``) are removed (``damaged``: their line numbers)."""

    def __init__(self, path: Path, cols: list[str]):
        self.path, self.cols = path, cols
        self.damaged: list[int] = []
        self.without_use: list[int] = []      # rows of an earlier version, without the USE columns
        self.rows = read_journal(path, cols, self.damaged, self.without_use)
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(cols)
        text = buf.getvalue() + "".join(_row_line(r, cols) for r in self.rows)
        write_text(path, text)                          # the clean file: intact rows only (atomically)
        self.fd = os.open(path, os.O_WRONLY | os.O_APPEND)

    def done(self) -> set:
        return {tuple(r[k] for k in KEY) for r in self.rows}

    def append(self, row: dict):
        os.write(self.fd, _row_line(row, self.cols).encode())  # one write per row
        self.rows.append({c: _parse(_cell(row.get(c)), c) for c in self.cols[:-1]})

    def close(self):
        os.close(self.fd)


# ---- executors ------------------------------------------------------------------------------------

def _run_local(calls, record, workers, progress):
    from ems.studies.parallel import run_calls

    def follow_up(key, result):
        record(key, result)
        return {}
    run_calls(calls, workers=workers, desc="ems sweep", progress=progress, follow_up=follow_up)


SCHEDULER_TIMEOUT_S = 20.0      # how long a Dask scheduler may take to answer before the sweep gives up


@contextlib.contextmanager
def _quiet_distributed():
    """Dask's own logging off for the duration (a lost scheduler logs tracebacks at ERROR; the sweep reports
    it in one line instead); the loggers' levels restored after."""
    import logging
    loggers = [logging.getLogger(n) for n in ("distributed", "distributed.client", "distributed.worker")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


def _run_dask(calls, record, workers, progress, scheduler):
    """The tasks on a Dask cluster (``scheduler``'s, or a local one of ``workers``). A scheduler that cannot
    be reached, or that goes away or loses its workers during the sweep, is a SweepError of one line (the
    rows done stay in the journal: run again to resume)."""
    from tqdm import tqdm
    try:
        from distributed import Client, KilledWorker, LocalCluster, as_completed
    except ImportError:
        raise SweepError("--executor dask: the dask.distributed package is not installed "
                         "(pip install 'dask[distributed]')") from None
    import concurrent.futures
    where = f"--scheduler {scheduler}" if scheduler else "--executor dask (a local cluster)"
    cluster = None
    with _quiet_distributed():
        try:
            if scheduler:
                client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S:g}s")
            else:
                from ems.studies.parallel import workers_for
                cluster = LocalCluster(n_workers=workers or workers_for(len(calls)), threads_per_worker=1,
                                       processes=True, dashboard_address=None)
                client = Client(cluster)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"{where}: cannot reach the scheduler ({' '.join(str(exc).split())})") from None
        bar = tqdm(total=len(calls), desc="ems sweep (dask)", unit="run", file=sys.stderr, disable=not progress)
        n_done = 0
        try:
            futures = {client.submit(fn, arg, pure=False): key for key, (fn, arg) in calls.items()}
            for fut in as_completed(futures):
                record(futures[fut], fut.result())
                n_done += 1
                bar.update()
        except (OSError, TimeoutError, concurrent.futures.CancelledError, KilledWorker) as exc:
            why = " ".join(str(exc).split())[:200]
            raise SweepError(f"{where}: the cluster failed after {n_done} of {len(calls)} tasks "
                             f"({type(exc).__name__}: {why}); the finished rows are in {JOURNAL}: run again "
                             f"to resume") from None
        finally:
            bar.close()
            with contextlib.suppress(Exception):
                client.close(timeout=5)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()


# ---- the sweep ------------------------------------------------------------------------------------

def _note(text):
    sys.stderr.write(f"ems: note: {text}\n")


def stale_outputs(out: Path) -> list[str]:
    """The summary files a new sweep removes from ``out`` when it starts: ``results.parquet``, the figures
    and whatever else the previous sweep's ``complete.json`` lists, except the journal (the resume data)."""
    listed = (read_manifest(out) or {}).get("files", {})
    return sorted({TABLE, *FIGURES, *listed} - {JOURNAL, COMPLETE, INCOMPLETE})


def _damaged_note(path: Path, damaged: list[int]) -> str:
    lines = sorted(damaged)
    shown = ", ".join(map(str, lines[:10])) + (" ..." if len(lines) > 10 else "")
    return (f"{path}: {len(lines)} rows not intact (a checksum that does not match, bytes that are not UTF-8 or "
            f"not CSV; line {shown}): their tasks run again")


def plan_tasks(scenarios, duties, strategies, dt_s, step_s, done: set, task_fn):
    """The sweep's tasks: ``keys`` (scenario id, duty, strategy) -> journal key (``task_key``, with the hash
    of the duty file's contents), ``meta`` journal key -> scenario, and ``calls`` journal key -> (task_fn,
    Task) of the tasks not ``done`` (in the journal), the bound first of each scenario and duty."""
    duty_sha = {d: contents_hash([d]) for d in duties}
    keys, meta, calls = {}, {}, {}
    for sc in scenarios:
        setup = Setup(vehicle=sc.file, baseline=sc.file, dt_s=dt_s, step_s=step_s, own_bounds=False)
        for duty in duties:
            for s in sorted(strategies, key=lambda s: s != "bound"):     # the long ones first
                key = keys[(sc.id, duty, s)] = task_key(sc, duty, duty_sha[duty], s, dt_s, step_s)
                meta[key] = sc
                if key not in done:
                    calls[key] = (task_fn, Task(setup, str(Path(duty).resolve()), s))
    return keys, meta, calls


def sweep(vehicle: str, duties: list[str], sets: list[str], out, *, strategies=DEFAULT_STRATEGIES,
          bound: bool = True, dt_s: float = 0.1, step_s: float = 1.0, executor: str = "local",
          scheduler: str | None = None, workers: int | None = None, progress: bool = True,
          figures: bool = True, task_fn=run_scenario_task, note=_note, objective: str = "fuel",
          economics=None) -> dict:
    """Run (or resume) the sweep; returns {"rows", "ran", "resumed", "scenarios", "out", "wall_s", ...}.

    With ``objective="cost"`` and ``economics`` (``sim.cases.economics.Economics``) the rows also carry their
    cost keys and the recharge's and the battery's figures, and the result the keys of
    ``ems.studies.sweep_cost.cost_result`` (``cost_of_ownership``, ``cost_optimal``, ``pareto``, ...); the
    runs are the same for both objectives (the journal holds what either needs), so a fuel sweep's folder is
    costed by running it again with the cost objective.

    In this order: the strategies, the executor and the ``--set`` axes are checked (the grid's size
    included: ``scenario.check_grid_size``) before anything is written; ``out`` is locked (``sweep.lock``,
    ``ems.outputs.FolderLock``: a second sweep on it is refused, a dead one's lock taken over with a
    ``note``); the scenario files are written and checked; the journal is opened (rows that are not intact
    are dropped with a ``note``: they run again); the folder is marked ``INCOMPLETE`` and the previous
    sweep's summaries are removed (``stale_outputs``); the tasks not in the journal run; the table and the
    figures are written and ``complete.json`` lists them; the lock is released."""
    t0 = time.perf_counter()
    out = Path(out)
    if "conventional" in strategies:
        raise SweepError("--strategies: conventional runs on the baseline vehicle, the same in every scenario "
                         "(ems compare gives it)")
    strategies = tuple(s for s in STRATEGIES if s in strategies or (bound and s == "bound"))
    if executor not in ("local", "dask"):
        raise SweepError(f"--executor: local or dask, got {executor!r}")
    from ems.studies.sweep_cost import OBJECTIVES, cost_result
    if objective not in OBJECTIVES:
        raise SweepError(f"--objective: {' or '.join(OBJECTIVES)}, got {objective!r}")
    if objective == "cost" and economics is None:
        raise SweepError("--objective cost: needs an economics file (--economics)")
    axes = parse_sets(sets)
    duties = [str(d) for d in dict.fromkeys(duties)]
    with FolderLock(make_folder(out), "ems sweep", note=note):
        axes, scenarios = build_scenarios(vehicle, axes, out)   # a scenario the loader refuses: nothing lost yet
        journal = Journal(out / JOURNAL, columns(axes))
        try:
            marker = Result(out, "ems sweep").begin(remove=stale_outputs(out))
            if journal.damaged:
                note(_damaged_note(out / JOURNAL, journal.damaged))
            if journal.without_use:
                note(f"{out / JOURNAL}: {len(journal.without_use)} rows written without the recharge and battery "
                     f"wear columns (an earlier ems sweep): their tasks run again")
            keys, meta, calls = plan_tasks(scenarios, duties, strategies, dt_s, step_s, journal.done(), task_fn)

            def record(key, row):
                sc = meta[key]
                params = {p: (Path(v).stem if p == ENGINE else v) for p, v in sc.assignments.items()}
                journal.append({**dict(zip(KEY, key)), **params, **sc.info,
                                **{c: row.get(c) for c in RESULT + USE}})

            if calls:
                if executor == "dask":
                    _run_dask(calls, record, workers, progress, scheduler)
                else:
                    _run_local(calls, record, workers, progress)
        finally:
            journal.close()
        resumed = len(meta) - len(calls)
        rows = table(journal.rows, scenarios, duties, strategies, keys)
        costs = {}
        if objective == "cost":
            from sim.cases.vehicles import load_vehicle
            costs = cost_result(rows, {sc.id: load_vehicle(sc.file) for sc in scenarios}, dict(axes), duties,
                                economics)
        else:   # the rows of the fuel objective as they were before the USE columns
            rows = [{k: v for k, v in r.items() if k not in USE} for r in rows]
        written = [out / JOURNAL]
        if write_table(rows, out / TABLE) is not None:
            written.append(out / TABLE)
        result = {"out": str(out), "scenarios": len(scenarios), "duties": duties, "strategies": list(strategies),
                  "tasks": len(meta), "ran": len(calls), "resumed": resumed, "wall_s": time.perf_counter() - t0,
                  "over_mass_limit": sorted({sc.info["scenario"] for sc in scenarios if sc.info["over_mass_limit"]}),
                  "rows": rows, "axes": [p for p, _ in axes], "rerun_damaged_rows": len(journal.damaged)}
        if figures:
            from ems.studies.sweep_figures import write_figures
            result["figures"] = write_figures(totals(rows), strategies, out)
            if costs:
                from ems.studies.sweep_figures import write_cost_figures
                result["figures"] += write_cost_figures(costs, [p for p, _ in axes], out)
            written += [Path(f) for f in result["figures"]]
        result.update(costs)
        marker.add(*written)
        marker.finish({"tasks": len(meta), "scenarios": len(scenarios), "duties": duties,
                       "strategies": list(strategies), "axes": [p for p, _ in axes],
                       **({"objective": objective} if costs else {})})
    return result


def table(journal_rows, scenarios, duties, strategies, keys) -> list[dict]:
    """This grid's rows in grid order (scenario, duty, strategy), with the gap to the bound; ``keys``:
    (scenario id, duty, strategy) -> the task's journal key (``task_key``)."""
    by = {tuple(r[k] for k in KEY): r for r in journal_rows}
    rows = []
    for sc in scenarios:
        for duty in duties:
            group = [dict(by[k]) for s in strategies if (k := keys[(sc.id, duty, s)]) in by]
            b = next((r.get("fuel_soc_corrected_kg") for r in group if r["strategy"] == "bound"), None)
            for r in group:
                r["gap_bound_pct"] = gap_pct(r.get("fuel_soc_corrected_kg"), b)
            rows.extend(group)
    return rows


def write_table(rows: list[dict], path: Path):
    """``results.parquet`` (pyarrow); without pyarrow the rows stay in results.csv only."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    cols = list(dict.fromkeys(c for r in rows for c in r))
    data = {c: [r.get(c) for r in rows] for c in cols}
    for c, v in data.items():   # a column of numbers with ints and floats mixed is float
        if any(isinstance(x, float) for x in v) and all(x is None or isinstance(x, (int, float)) and
                                                        not isinstance(x, bool) for x in v):
            data[c] = [None if x is None else float(x) for x in v]
    from ems.outputs import atomic_path
    with atomic_path(path) as tmp:
        pq.write_table(pa.table(data), tmp)
    return path


def totals(rows: list[dict]) -> list[dict]:
    """Per scenario and strategy: the fuel over all duties (None unless every duty completed)."""
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["scenario_id"], r["strategy"]), []).append(r)
    out = []
    for (_, strategy), rs in groups.items():
        ok = all(r.get("completed") and r.get("fuel_soc_corrected_kg") is not None for r in rs)
        first = rs[0]
        out.append({**{k: first.get(k) for k in ("scenario_id", "scenario", "engine_model", "engine_kW",
                                                 "installed_kWh", "mass_t", "over_mass_limit")},
                    "strategy": strategy, "fuel_kg": sum(r["fuel_soc_corrected_kg"] for r in rs) if ok else None})
    bound = {t["scenario_id"]: t["fuel_kg"] for t in out if t["strategy"] == "bound"}
    for t in out:
        t["gap_bound_pct"] = gap_pct(t["fuel_kg"], bound.get(t["scenario_id"]))
    return out

