"""The sizes a run may have, checked before anything is allocated or simulated.

Each limit is a practical one: what a study of shunting duties needs, with a wide margin, and what the two
cores and few GB of a workstation hold. Beyond them a number is a slip (a dwell in ms, a position in mm,
``--repeat 1000000000``) and the run would exhaust memory or never end; the error says which limit.

* ``MAX_DUTY_S``: 48 h of simulated time for a duty or trace (a shift is 8-12 h; two days of shifts in a row,
  ``--repeat``, with margin). The ideal schedule and the simulator stop there too.
* ``MAX_STEPS``: 20 million plant steps for one run (48 h at 0.01 s; about a minute of compiled stepping).
* ``MAX_LOG_BYTES``: 2 GB of logged time series (``N_CHANNELS`` floats per logged row); ``--log-every``
  thins it.
* ``MAX_TRACE_ROWS``: 2 million samples of a measured trace (48 h at 10 Hz).
"""
from __future__ import annotations

MAX_DUTY_S = 48 * 3600.0
MAX_STEPS = 20_000_000
MAX_LOG_BYTES = 2 * 2**30
MAX_TRACE_ROWS = 2_000_000


class SizeError(ValueError):
    """A run would be larger than a limit of this module: the message names the limit."""


def hours(seconds: float) -> str:
    """A duration as the messages give it: ``'12.5 h'``."""
    return f"{seconds / 3600.0:.3g} h"


def check_steps(duration_s: float, dt_s: float, log_every: int, n_channels: int, what: str) -> None:
    """A SizeError unless a run of ``duration_s`` [s] at the step ``dt_s`` [s], logging every
    ``log_every``-th step of ``n_channels`` channels, stays within ``MAX_STEPS`` and ``MAX_LOG_BYTES``;
    ``what`` names the run in the message."""
    steps = duration_s / dt_s
    if steps > MAX_STEPS:
        raise SizeError(f"{what}: {hours(duration_s)} at a step of {dt_s:g} s is {steps:.3g} steps, more than the "
                        f"{MAX_STEPS:.0e} a run may take (a larger step, or a shorter duty)")
    log_bytes = steps / log_every * n_channels * 8.0
    if log_bytes > MAX_LOG_BYTES:
        raise SizeError(f"{what}: {hours(duration_s)} at a step of {dt_s:g} s logs {log_bytes / 2**30:.1f} GB, more "
                        f"than the {MAX_LOG_BYTES / 2**30:.0f} GB a run may keep (log every N-th step: "
                        f"--log-every {int(log_every * log_bytes / MAX_LOG_BYTES) + 1})")
