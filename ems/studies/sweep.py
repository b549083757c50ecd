"""``ems sweep``: a component sizing study, battery and engine size against fuel, rules and the bound.

The grid is the product of the ``--set`` axes (``ems.studies.scenario``: any numeric vehicle field, the installed
battery energy, the engine file); every scenario is written as a vehicle case file into
``OUT/scenarios/<id>.toml`` and every (scenario, duty, strategy) is one task: ``ems.studies.compare.run_task``
on those files, so the local pool and a Dask worker run exactly the same code on the same files (a
Dask cluster's workers must see ``OUT`` and the case folder under the same paths: a shared file system).

Results are streamed: each finished task is one line appended to ``OUT/results.csv`` (written and
flushed as one write), so an interrupted sweep, run again with the same ``--out``, skips every task
whose line is there and runs the rest; a line cut short by a kill is dropped (it is not a complete
row) and its task runs again. A task is known by (scenario id, duty file, strategy, dt_s, step_s): the
scenario id is a hash of the scenario's file, so a changed base vehicle or engine path is a new
scenario. When every task is in, ``OUT/results.parquet`` holds the sweep's rows (this grid's only) with
the gap of each strategy to the bound of its scenario and duty (``gap_bound_pct``), and the figures are
written (``ems.studies.sweep_figures``).

Choices made here:

* the strategies are the rules by default, the lower bound is added unless ``bound=False``;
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

import csv
import io
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ems.studies.compare import RULES, STRATEGIES, Setup, Task, gap_pct, run_task
from ems.studies.scenario import (
    ENGINE,
    SweepError,
    engine_scenario,
    label,
    make_scenario,
    parse_sets,
    scenario_id,
    write_toml,
)

DEFAULT_STRATEGIES = RULES
KEY = ("scenario_id", "duty", "strategy", "dt_s", "step_s")
INFO = ("scenario", "engine_model", "engine_kW", "generator_kW", "installed_kWh", "strings_in_parallel", "battery_mass_t",
        "mass_t", "adhesion_mass_t", "mass_derived", "over_mass_limit")
RESULT = ("completed", "status", "fuel_kg", "fuel_soc_corrected_kg", "soc_end", "duration_min", "engine_starts",
          "engine_on_min", "idle_min", "time_lost_s", "compute_s")
JOURNAL = "results.csv"
TABLE = "results.parquet"


@dataclass(frozen=True)
class Scenario:
    id: str
    file: str                  # the written vehicle case
    assignments: dict          # path -> value (engine: the file's absolute path)
    info: dict                 # ems.studies.scenario.make_scenario's report


def build_scenarios(vehicle: str, sets: list[str], out: Path) -> tuple[list[tuple[str, list]], list[Scenario]]:
    """Parse the ``--set`` texts, write every scenario's case file, check each with the loader.
    Returns (axes, scenarios); a bad ``--set`` is a SweepError, a scenario the loader refuses a CaseError."""
    import itertools

    from sim.cases.schema import read_toml
    from sim.cases.vehicles import load_vehicle
    axes = parse_sets(sets)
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
        scenarios.append(Scenario(sid, str(path), assignments, {"scenario": label(assignments), **info}))
    return axes, scenarios


def _write_once(path: Path, text: str):
    """Write ``text`` to ``path`` unless it holds it already (atomically: a resumed sweep never reads half)."""
    if not path.exists() or path.read_text() != text:
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        os.replace(tmp, path)


def columns(axes) -> list[str]:
    return list(KEY) + [p for p, _ in axes] + list(INFO) + list(RESULT)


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


TEXT = {"scenario_id", "duty", "strategy", "scenario", "engine_model", "status", ENGINE}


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


def read_journal(path: Path, cols: list[str] | None = None) -> list[dict]:
    """The complete rows of a journal (a line cut short by a kill is dropped). With ``cols``, a journal
    with other columns is a SweepError (another sweep's folder)."""
    if not path.exists():
        return []
    text = path.read_text()
    lines = text.split("\n")
    if not lines or not lines[0]:
        return []
    header = next(csv.reader([lines[0]]))
    if cols is not None and header != cols:
        raise SweepError(f"--out {path.parent}: {path.name} holds a sweep with other columns "
                         f"({', '.join(h for h in header if h not in KEY + INFO + RESULT) or 'no --set'}); "
                         f"use another --out")
    rows = []
    complete = lines[1:-1] if not text.endswith("\n") else lines[1:]  # the last line without "\n" is cut short
    for fields in csv.reader(line for line in complete if line):
        if len(fields) == len(header):
            rows.append({h: _parse(f, h) for h, f in zip(header, fields)})
    return rows


class Journal:
    """Append-only CSV of finished tasks; on opening, a cut-short tail is removed."""

    def __init__(self, path: Path, cols: list[str]):
        self.path, self.cols = path, cols
        self.rows = read_journal(path, cols)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in self.rows:
            w.writerow([_cell(r.get(c)) for c in cols])
        tmp = path.with_suffix(".tmp")
        tmp.write_text(buf.getvalue())
        os.replace(tmp, path)                       # the clean file: complete rows only
        self.fd = os.open(path, os.O_WRONLY | os.O_APPEND)

    def done(self) -> set:
        return {tuple(r[k] for k in KEY) for r in self.rows}

    def append(self, row: dict):
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow([_cell(row.get(c)) for c in self.cols])
        os.write(self.fd, buf.getvalue().encode())  # one write per row
        self.rows.append({c: _parse(_cell(row.get(c)), c) for c in self.cols})

    def close(self):
        os.close(self.fd)


# ---- executors ------------------------------------------------------------------------------------

def _run_local(calls, record, workers, progress):
    from ems.studies.parallel import run_calls

    def follow_up(key, result):
        record(key, result)
        return {}
    run_calls(calls, workers=workers, desc="ems sweep", progress=progress, follow_up=follow_up)


def _run_dask(calls, record, workers, progress, scheduler):
    from tqdm import tqdm
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise SweepError("--executor dask: the dask.distributed package is not installed "
                         "(pip install 'dask[distributed]')") from None
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout="20s")
        else:
            from ems.studies.parallel import workers_for
            cluster = LocalCluster(n_workers=workers or workers_for(len(calls)), threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"--scheduler {scheduler}: cannot reach the scheduler ({exc})") from None
    bar = tqdm(total=len(calls), desc="ems sweep (dask)", unit="run", file=sys.stderr, disable=not progress)
    try:
        futures = {client.submit(fn, arg, pure=False): key for key, (fn, arg) in calls.items()}
        for fut in as_completed(futures):
            record(futures[fut], fut.result())
            bar.update()
    finally:
        bar.close()
        client.close()
        if cluster is not None:
            cluster.close()


# ---- the sweep ------------------------------------------------------------------------------------

def sweep(vehicle: str, duties: list[str], sets: list[str], out, *, strategies=DEFAULT_STRATEGIES,
          bound: bool = True, dt_s: float = 0.1, step_s: float = 1.0, executor: str = "local",
          scheduler: str | None = None, workers: int | None = None, progress: bool = True,
          figures: bool = True, task_fn=run_scenario_task) -> dict:
    """Run (or resume) the sweep; returns {"rows", "ran", "resumed", "scenarios", "out", "wall_s", ...}."""
    t0 = time.perf_counter()
    out = Path(out)
    if "conventional" in strategies:
        raise SweepError("--strategies: conventional runs on the baseline vehicle, the same in every scenario "
                         "(ems compare gives it)")
    strategies = tuple(s for s in STRATEGIES if s in strategies or (bound and s == "bound"))
    if executor not in ("local", "dask"):
        raise SweepError(f"--executor: local or dask, got {executor!r}")
    axes, scenarios = build_scenarios(vehicle, sets, out)
    cols = columns(axes)
    journal = Journal(out / JOURNAL, cols)
    done = journal.done()
    duties = [str(d) for d in dict.fromkeys(duties)]
    meta = {}
    calls = {}
    for sc in scenarios:
        setup = Setup(vehicle=sc.file, baseline=sc.file, dt_s=dt_s, step_s=step_s, own_bounds=False)
        for duty in duties:
            for s in sorted(strategies, key=lambda s: s != "bound"):     # the long ones first
                key = (sc.id, duty, s, float(dt_s), float(step_s))
                meta[key] = sc
                if key not in done:
                    calls[key] = (task_fn, Task(setup, str(Path(duty).resolve()), s))
    resumed = len(meta) - len(calls)

    def record(key, row):
        sc = meta[key]
        params = {p: (Path(v).stem if p == ENGINE else v) for p, v in sc.assignments.items()}
        journal.append({**dict(zip(KEY, key)), **params, **sc.info, **{c: row.get(c) for c in RESULT}})

    try:
        if calls:
            if executor == "dask":
                _run_dask(calls, record, workers, progress, scheduler)
            else:
                _run_local(calls, record, workers, progress)
    finally:
        journal.close()
    rows = table(journal.rows, scenarios, duties, strategies, dt_s, step_s)
    write_table(rows, out / TABLE)
    result = {"out": str(out), "scenarios": len(scenarios), "duties": duties, "strategies": list(strategies),
              "tasks": len(meta), "ran": len(calls), "resumed": resumed, "wall_s": time.perf_counter() - t0,
              "over_mass_limit": sorted({sc.info["scenario"] for sc in scenarios if sc.info["over_mass_limit"]}),
              "rows": rows, "axes": [p for p, _ in axes]}
    if figures:
        from ems.studies.sweep_figures import write_figures
        result["figures"] = write_figures(totals(rows), strategies, out)
    return result


def table(journal_rows, scenarios, duties, strategies, dt_s, step_s) -> list[dict]:
    """This grid's rows in grid order (scenario, duty, strategy), with the gap to the bound."""
    by = {tuple(r[k] for k in KEY): r for r in journal_rows}
    rows = []
    for sc in scenarios:
        for duty in duties:
            group = [dict(by[k]) for s in strategies if (k := (sc.id, duty, s, float(dt_s), float(step_s))) in by]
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
    tmp = path.with_suffix(".tmp")
    pq.write_table(pa.table(data), tmp)
    os.replace(tmp, path)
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

