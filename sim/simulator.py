"""simulate(vehicle, duty, controller, dt_s=0.1) -> Result.

The time loop runs compiled (``run_segment``) in segments that fill a preallocated log buffer; it is
compiled (and cached) once per type of controller parameters (``sim.control.decide``). The Python side
only grows the buffer and, for a set-point controller (``sim.control.SetPointController``: an MPC solving a QP, say),
calls its ``update(state, cs)`` every ``control_dt_s`` between segments; ``update`` reads the plant's
state vector (``sim.state``) and writes the controller's state ``cs``, which its ``decide`` reads.
Memory grows with the logged steps only (``log_every`` logs every N-th step).
"""
from __future__ import annotations

import math
import time

import numpy as np

from sim.cases.duties import KIND_DISTANCE
from sim.channels import N_CHANNELS
from sim.control import check_parameters, has_python_side
from sim.driver import STALL_S, ideal_arrivals
from sim.limits import MAX_DUTY_S, MAX_STEPS, SizeError, check_steps, hours
from sim.numba_cache import cached_njit
from sim.plant import plant_of, plant_step
from sim.results import Result
from sim.state import (
    N_ENERGY,
    N_STATE,
    RUNNING,
    S_AIR_BAR,
    S_DWELL,
    S_ENGINE_ON,
    S_MOVE,
    S_OMEGA,
    S_SOC,
    S_STATUS,
    S_T,
    S_U_DC,
    TIME_LIMIT,
)
from sim.units import S_PER_H

jit = cached_njit()


@jit
def run_segment(st, acc, cs, log, log_every, max_steps, t_limit, arrivals, plant, duty, cp, dt):
    """Run up to ``max_steps`` steps or until the log is full or the run ends.
    Returns (steps done, rows logged)."""
    row = np.zeros(log.shape[1])
    n_rows = 0
    k = 0
    while k < max_steps:
        alive = plant_step(st, acc, cs, row, arrivals, plant, duty, cp, dt)
        k += 1
        step_no = int(round(st[S_T] / dt))
        if step_no % log_every == 0 or not alive:
            log[n_rows, :] = row
            n_rows += 1
        if not alive:
            break
        if st[S_T] >= t_limit:
            st[S_STATUS] = TIME_LIMIT
            break
        if n_rows >= log.shape[0]:
            break
    return k, n_rows


def _initial_state(vehicle, controller):
    st = np.zeros(N_STATE)
    st[S_MOVE] = -1.0  # standing before the first movement
    on = controller.engine_on_at_start()
    st[S_ENGINE_ON] = 1.0 if on else 0.0
    st[S_OMEGA] = vehicle.engine.idle_speed_radps if on else 0.0
    bat = vehicle.battery
    if bat.present:
        from sim.components import battery as bat_eq
        st[S_SOC] = bat.soc_initial
        st[S_U_DC] = bat_eq.open_circuit_V(bat.soc_initial, bat)
    else:
        st[S_SOC] = math.nan
        st[S_U_DC] = vehicle.dc_nominal_V
    st[S_AIR_BAR] = vehicle.aux.p_off_bar
    return st


def _ideal_schedule(duty, vehicle, dt_s):
    """The train control's own arrival times (``sim.driver.ideal_arrivals``) within the limits of
    ``sim.limits``; a SizeError saying where the schedule stopped if it does not fit in them."""
    ideal, m, t, s = ideal_arrivals(duty.arrays, vehicle.loco, dt_s, MAX_STEPS, MAX_DUTY_S)
    if m >= 0:
        raise SizeError(f"{duty.name}: the ideal schedule stopped at move {m}, {s:.0f} m along the path at "
                        f"t = {hours(t)}: the duty takes more than {hours(MAX_DUTY_S)} or {MAX_STEPS:.0e} steps "
                        f"of {dt_s:g} s (sim.limits)")
    return ideal


def simulate(vehicle, duty, controller, dt_s: float = 0.1, *, log_every: int = 1,
             t_limit_s: float | None = None) -> Result:
    """Simulate a duty with a vehicle under a controller, step by step.

    Parameters
    ----------
    vehicle : sim.cases.params.Vehicle
        From ``sim.cases.load_vehicle``.
    duty : sim.cases.duties.Duty
        From ``sim.cases.load_duty`` (a distance-based duty or a measured speed trace).
    controller : sim.control.Controller
        A strategy, e.g. ``ems.registry.make_controller("battery-preferred", vehicle)``.
    dt_s : float
        Plant step [s] (default 0.1 s).
    log_every : int
        Log every N-th step (the energy accounts and summaries use every step).
    t_limit_s : float, optional
        Simulated time after which the run stops with status "time limit" [s]; default four times the
        ideal schedule plus 4 h.

    Returns
    -------
    sim.results.Result
        The time series, the summary (``Result.summary()``) and the energy balance
        (``Result.energy_balance()``).

    Examples
    --------
    >>> from sim.cases import load_duty, load_vehicle
    >>> from ems.registry import make_controller
    >>> v = load_vehicle("cases/vehicles/hybrid744.toml")
    >>> r = simulate(v, load_duty("cases/duties/duty5.toml"), make_controller("battery-preferred", v))
    >>> r.completed
    True
    """
    if not (dt_s > 0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    if log_every < 1:
        raise ValueError(f"log_every must be >= 1, got {log_every!r}")
    check_parameters(controller)
    wall0 = time.perf_counter()
    d = duty.arrays
    ideal = _ideal_schedule(duty, vehicle, dt_s) if d.kind == KIND_DISTANCE else np.zeros(0)
    ideal_end = (ideal[-1] + d.move_dwell_s[-1]) if d.kind == KIND_DISTANCE else d.trace_t_s[-1]
    if not math.isfinite(ideal_end):  # a stop the train control cannot reach: the run will stall short of it
        reached = ideal[np.isfinite(ideal)]
        ideal_end = (reached[-1] if len(reached) else d.start_dwell_s) + 2.0 * STALL_S
    if t_limit_s is None:
        t_limit_s = 4.0 * ideal_end + 4.0 * S_PER_H
    st = _initial_state(vehicle, controller)
    st[S_DWELL] = d.start_dwell_s if d.kind == KIND_DISTANCE else 0.0
    acc = np.zeros(N_ENERGY)
    cs = np.array(controller.initial_state(), dtype=np.float64)
    cp = controller.parameters()
    arrivals = -np.ones(max(len(d.move_s_end_m), 1))
    check_steps(ideal_end, dt_s, log_every, N_CHANNELS, f"{duty.name}")
    expected_rows = int((ideal_end * 1.3 + 1800.0) / dt_s / log_every) + 16
    plant = plant_of(vehicle)
    # a set-point controller runs Python between segments of control_dt_s; others run in one segment
    python_side = has_python_side(controller)
    per_segment = max(1, int(round(controller.control_dt_s / dt_s))) if python_side else 2**62
    chunks = []
    log = np.empty((expected_rows, N_CHANNELS))
    used = 0
    steps = 0
    while True:
        if used >= log.shape[0]:
            chunks.append(log)
            log = np.empty((max(expected_rows // 4, 1024), N_CHANNELS))
            used = 0
        if python_side:
            controller.update(st, cs)  # writes the set-points its decide reads
        k, n = run_segment(st, acc, cs, log[used:], log_every, per_segment, t_limit_s, arrivals, plant, d, cp, dt_s)
        steps += k
        used += n
        if st[S_STATUS] != RUNNING:
            break
    chunks.append(log[:used])
    data = np.concatenate(chunks) if len(chunks) > 1 else chunks[0]
    return Result(vehicle=vehicle, duty=duty, controller=controller, dt_s=dt_s, log_every=log_every,
                  data=data, state=st, energy=acc, arrivals=arrivals, ideal_arrivals=ideal, steps=steps,
                  wall_s=time.perf_counter() - wall0)
