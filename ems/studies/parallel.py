"""Run many independent computations on the machine's cores, with a progress bar.

``run_calls`` runs named calls ``key -> (function, argument)`` in worker processes; a finished call may
ask for more (``follow_up``), so that a computation that needs another's result (the MPC needs the NLP
plan of its duty) starts as soon as that result is in, while the rest keep the cores busy. Functions and
arguments must be picklable: a job names its case files (not objects), so that a worker loads them
itself. Workers are started with ``spawn`` (a fresh interpreter that loads the compiled kernels from
numba's disk cache), which is safe with numba's threading layer; with one worker everything runs in this
process, in submission order. A worker dies with the process that started it (``die_with_parent``), so a
killed command leaves no workers behind.

``run_jobs`` is the simple case: one simulation per ``Job``, returning the run's summary and, when asked,
its logged series.
"""
from __future__ import annotations

import multiprocessing
import os
import sys
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Callable

from tqdm import tqdm


@dataclass(frozen=True)
class Job:
    vehicle: str                  # vehicle case file
    duty: str                     # duty case file
    strategy: str
    dt_s: float = 0.1
    options: dict = field(default_factory=dict)   # strategy options
    keep_series: bool = False
    edit: str = ""                # a case edit applied to the loaded vehicle and duty (``ems.studies.choices``)


def run_job(job: Job) -> dict:
    """Simulate one job; returns {"job", "summary", "series" (or None)}."""
    from ems.registry import make_controller
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    from sim.simulator import simulate

    vehicle = load_vehicle(job.vehicle)
    duty = load_duty(job.duty)
    if job.edit:
        from ems.studies.choices import edit_cases
        vehicle, duty = edit_cases(job.edit, vehicle, duty)
    result = simulate(vehicle, duty, make_controller(job.strategy, vehicle, **job.options), dt_s=job.dt_s)
    return {"job": job, "summary": result.summary(), "series": dict(result.series) if job.keep_series else None}


PR_SET_PDEATHSIG = 1      # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """A pool worker's initializer: the worker ends when the process that started it does, even by SIGKILL
    (no ``finally`` of the parent runs then, and a worker in the middle of a task would otherwise finish it
    and idle on, holding its memory).

    On Linux the kernel is asked to send the worker SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``
    through ctypes): nothing polls, and it acts while the worker is in compiled code that holds the GIL,
    where a watching thread could not run. The parent may have died before the call: then the worker
    ends at once (its parent PID is no longer ``parent_pid``). Elsewhere a daemon thread checks the parent
    PID every second. A worker holds no output of its own (results go back to the parent, which alone
    writes), so a kill loses nothing but the task under way."""
    import signal
    import threading
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
                if os.getppid() != parent_pid:
                    os._exit(1)
                return
        except (OSError, AttributeError):
            pass

    def watch():
        import time
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)
    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def workers_for(n_jobs: int) -> int:
    return max(1, min(n_jobs, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()))


Calls = dict  # key -> (function, argument)


def run_calls(calls: Calls, *, workers: int | None = None, desc: str = "runs", progress: bool = True,
              follow_up: Callable[[object, object], Calls] | None = None) -> dict:
    """Run every call and every follow-up call; returns ``{key: function(argument)}``.

    ``follow_up(key, result)`` (optional) returns further calls, started before the remaining ones. Calls
    are started in the order given (put the long ones first). An exception in a call is raised here."""
    pending = deque(calls.items())
    workers = workers or workers_for(len(calls))
    out: dict = {}
    bar = tqdm(total=len(calls), desc=desc, unit="run", file=sys.stderr, disable=not progress)

    def done(key, result):
        out[key] = result
        bar.update()
        more = follow_up(key, result) if follow_up else {}
        bar.total += len(more)
        bar.refresh()
        pending.extendleft(reversed(list(more.items())))  # a follow-up goes first: it waited already

    try:
        if workers == 1:
            while pending:
                key, (fn, arg) = pending.popleft()
                done(key, fn(arg))
            return out
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=die_with_parent, initargs=(os.getpid(),)) as pool:
            running = {}
            while pending or running:
                while pending and len(running) < workers:
                    key, (fn, arg) = pending.popleft()
                    running[pool.submit(fn, arg)] = key
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    done(running.pop(fut), fut.result())
        return out
    finally:
        bar.close()


def run_jobs(jobs: list[Job], *, workers: int | None = None, desc: str = "runs", progress: bool = True) -> list[dict]:
    """Run ``jobs`` in parallel; results in the order of ``jobs``."""
    out = run_calls({i: (run_job, job) for i, job in enumerate(jobs)}, workers=workers, desc=desc, progress=progress)
    return [out[i] for i in range(len(jobs))]
