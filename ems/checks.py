"""What every run must pass before a command reports it (``ems simulate``, ``ems optimize``, ``ems compare``).

* **The energy balance** (``sim.results.Result.energy_balance``): a completed run whose relative residual
  exceeds ``BALANCE_TOL`` (1e-6; the shipped runs close to 1e-13) did not conserve energy: the model was
  driven outside what it resolves (a battery of 230 kV on a 750 V bus, a step too coarse), and its fuel
  means nothing. Choice: such a run *fails* (exit 1, or a failed row in ``ems compare``) rather than
  carrying a warning, since every figure of it is suspect and a warning is easily missed in a table.
* **An optimiser's figure against its replay**: the plan's fuel at the start SOC and the simulator's
  replay of it may differ by the plan follower's tracking (0.3 % on the shipped duties); beyond
  ``REPLAY_TOL_PCT`` the optimum is not what the locomotive burns, and the output says so beside the
  figures (a warning, not a failure: the replay is a valid run; the optimum is the suspect figure).
"""
from __future__ import annotations

BALANCE_TOL = 1e-6
REPLAY_TOL_PCT = 1.0   # the same 1 % as ``ems optimize``'s own replay check of the NLP


def balance_problem(summary: dict) -> str | None:
    """Why a run's figures cannot be reported (``summary``: ``Result.summary()``), or None. A run that did
    not complete is reported as such elsewhere; its balance is not checked here."""
    rel = summary.get("energy_balance_rel")
    if not summary.get("completed") or rel is None:
        return None
    if not rel <= BALANCE_TOL:
        return (f"{summary.get('vehicle')} on {summary.get('duty')} with {summary.get('strategy')}: the energy "
                f"balance does not close (relative residual {rel:.1e}, more than {BALANCE_TOL:.0e}): the model "
                f"was driven outside what it resolves, so its fuel is not reported")
    return None


def replay_warning(optimiser_kg, replay_error_pct) -> str | None:
    """A warning when an optimiser's figure ``optimiser_kg`` is more than ``REPLAY_TOL_PCT`` from its
    replay (``replay_error_pct``: the replay against the plan, per cent), or None."""
    if optimiser_kg is None or replay_error_pct is None:
        return None
    if not abs(replay_error_pct) <= REPLAY_TOL_PCT:
        return (f"the optimiser's {optimiser_kg:.3f} kg is {replay_error_pct:+.1f} % from its replay in the "
                f"simulator (more than {REPLAY_TOL_PCT:g} %): the replayed figure is what the locomotive burns")
    return None
