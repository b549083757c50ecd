"""Run many independent simulations on the machine's cores, with a progress bar.

A job names its case files (not objects), so that a worker process loads them itself; the worker returns
the run's summary and, when asked, its logged series. Workers are started with ``spawn`` (a fresh
interpreter that loads the compiled kernels from numba's disk cache), which is safe with numba's
threading layer; with one core or one job everything runs in this process.
"""
from __future__ import annotations

import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

from tqdm import tqdm


@dataclass(frozen=True)
class Job:
    vehicle: str                  # vehicle case file
    duty: str                     # duty case file
    strategy: str
    dt_s: float = 0.1
    options: dict = field(default_factory=dict)   # strategy options
    keep_series: bool = False


def run_job(job: Job) -> dict:
    """Simulate one job; returns {"job", "summary", "series" (or None)}."""
    from ems.rules import make_controller
    from sim.cases import load_vehicle
    from sim.duty import load_duty
    from sim.simulator import simulate

    vehicle = load_vehicle(job.vehicle)
    duty = load_duty(job.duty)
    result = simulate(vehicle, duty, make_controller(job.strategy, vehicle, **job.options), dt_s=job.dt_s)
    return {"job": job, "summary": result.summary(), "series": dict(result.series) if job.keep_series else None}


def workers_for(n_jobs: int) -> int:
    return max(1, min(n_jobs, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()))


def run_jobs(jobs: list[Job], *, workers: int | None = None, desc: str = "runs", progress: bool = True) -> list[dict]:
    """Run ``jobs`` in parallel; results in the order of ``jobs``."""
    workers = workers or workers_for(len(jobs))
    bar = tqdm(total=len(jobs), desc=desc, unit="run", file=sys.stderr, disable=not progress)
    out: list = [None] * len(jobs)
    try:
        if workers == 1:
            for i, job in enumerate(jobs):
                out[i] = run_job(job)
                bar.update()
            return out
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(run_job, job): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.update()
        return out
    finally:
        bar.close()
