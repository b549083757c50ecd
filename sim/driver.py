"""Simple automatic train control (section IV.J-K): accelerate to the allowed speed, coast, brake to
stop at the stop's position with the set deceleration.

For a distance-based duty the control reads the static speed limits of the current movement and the
position of its stop. It brakes when the deceleration needed to meet the stop or a lower limit ahead
reaches the service deceleration ``b``; that deceleration is recomputed every step as
``v^2 / (2 d)``, which for the constant deceleration of a step lands the train on the stop exactly
(``sim.components.vehicle.step_kinematics``). Between accelerating and braking the train coasts until its speed
has fallen by the coasting band (at most a quarter of the limit), then accelerates again (a band of
0 holds the speed: cruising).
For a speed trace the control asks for the trace's speed at the end of the step, never more than the
locomotive's maximum; a trace speed below ``STAND_MPS`` is a stand: the control brakes the train to exactly
0 within the step (through the brakes, so that the energy balance books it) and then stands. A measured
trace's stop logged at 1e-16 km/h, or a braking step ending at a round-off speed such as 1e-19 m/s, would
otherwise have the motors hold the train on the grade.

Modes: 0 standing, 1 accelerating, 2 coasting, 3 braking, 4 cruising.
"""
import numpy as np

from sim.cases.duties import KIND_TRACE
from sim.numba_cache import cached_njit

STANDING, ACCEL, COAST, BRAKE, CRUISE = 0, 1, 2, 3, 4
TRACE_WAGON_KG = 40000.0  # estimate: mean mass of a hauled wagon, to count vehicles of a traced train
STALL_S = 600.0  # a train standing this long where the control wants it to move is stalled (10 min: longer
                 # than any start of a heavy train, shorter than a shift's patience)

STAND_MPS = 0.01  # [m/s] below this a trace's speed is a stand (0.036 km/h: below a speedometer's resolution;
                  # a train creeping at it for a 0.1-s step moves 1 mm)

jit = cached_njit()
inline = cached_njit(inline="always")  # called once per step with the whole duty: inlined, no call


@jit
def segment_value(s, offs, seg_s, seg_v, m):
    """Value of the piecewise-constant segment of movement ``m`` that contains path position ``s``."""
    val = seg_v[offs[m]]
    for j in range(offs[m] + 1, offs[m + 1]):
        if seg_s[j] <= s:
            val = seg_v[j]
        else:
            break
    return val


@jit
def speed_limit_mps(s, m, lim_offset, lim_s_m, lim_v_mps, cap, vmax):
    """Static speed limit [m/s] at path position ``s`` of movement ``m``: the track's, the movement's cap
    ``cap`` and the locomotive's ``vmax``, whichever is lowest."""
    return min(segment_value(s, lim_offset, lim_s_m, lim_v_mps, m), cap, vmax)


@jit
def braking_need_mps2(s, v, m, s_end, cap, lim_offset, lim_s_m, lim_v_mps):
    """Deceleration needed now to stop at the stop of move ``m`` or to meet every lower limit ahead, and
    whether the binding target is a stand (the stop, or a limit of zero: a closed stretch, which the train
    must not enter by a step's overshoot either). ``s_end``: the stop [m]; ``cap``: the movement's cap."""
    d_stop = s_end - s
    need = v * v / (2.0 * max(d_stop, 1e-9))
    to_stand = True
    for j in range(lim_offset[m], lim_offset[m + 1]):
        d = lim_s_m[j] - s
        vj = min(lim_v_mps[j], cap)
        if d > 0.0 and v > vj:
            nj = (v * v - vj * vj) / (2.0 * d)
            if nj > need:
                need, to_stand = nj, vj <= 0.0
    return need, to_stand


@inline
def train_control(t, s, v, mode, m, duty, loco, dt):
    """Acceleration the control asks for and its mode.

    Returns (a_des [m/s^2], mode, coasting (traction off), v_limit [m/s]). ``m`` is the current movement.
    """
    if duty.kind == KIND_TRACE:
        v_next = min(np.interp(t + dt, duty.trace_t_s, duty.trace_v_mps), loco.max_speed_mps)
        if v_next <= STAND_MPS:
            if v <= 0.0:
                return 0.0, STANDING, True, 0.0   # exact standing: no holding force, the brakes hold the train
            return -(v / dt) * (1.0 + 1e-9), BRAKE, False, 0.0   # stop within this step (at exactly 0 m/s)
        a = (v_next - v) / dt
        return a, (ACCEL if a > 0.0 else (BRAKE if a < 0.0 else CRUISE)), False, v_next
    b = loco.service_decel_mps2
    cap = duty.move_cap_mps[m]
    v_lim = speed_limit_mps(s, m, duty.lim_offset, duty.lim_s_m, duty.lim_v_mps, cap, loco.max_speed_mps)
    need, to_stand = braking_need_mps2(s, v, m, duty.move_s_end_m[m], cap, duty.lim_offset, duty.lim_s_m,
                                       duty.lim_v_mps)
    if v > 0.0 and (need >= b or (mode == BRAKE and need > 0.02 * b)):
        if to_stand:
            return -need, BRAKE, False, v_lim  # a stand at a point: exact deceleration
        return -min(need, b), BRAKE, False, v_lim
    if v > v_lim:
        return max(-b, (v_lim - v) / dt), BRAKE, False, v_lim
    band = min(loco.coast_band_mps, 0.25 * v_lim)  # a slow move (3 km/h over a hopper) keeps a usable band
    if band <= 0.0:
        a = min(loco.max_accel_mps2, (v_lim - v) / dt)
        return a, (CRUISE if v >= v_lim * (1.0 - 1e-9) else ACCEL), False, v_lim
    if mode == COAST and v >= v_lim - band:
        return 0.0, COAST, True, v_lim
    if v >= v_lim * (1.0 - 1e-9):
        return 0.0, COAST, True, v_lim
    return min(loco.max_accel_mps2, (v_lim - v) / dt), ACCEL, False, v_lim


@inline
def train_of_move(t, m, duty):
    """(hauled wagon mass [kg], wagon type index, vehicles in the train, grade offset helper)."""
    if duty.kind == KIND_TRACE:
        w = np.interp(t, duty.trace_t_s, duty.trace_wagon_kg)
        return w, duty.trace_wagon_type, 1.0 + np.round(w / TRACE_WAGON_KG)
    if m < 0:
        return 0.0, 0, 1.0 + duty.start_wagons
    return duty.move_wagon_kg[m], duty.move_wagon_type[m], 1.0 + duty.move_wagons[m]


@inline
def grade_at(t, s, m, duty):
    """Effective grade [per mille] in the direction of travel."""
    if duty.kind == KIND_TRACE:
        return np.interp(t, duty.trace_t_s, duty.trace_grade_permille)
    if m < 0:
        return 0.0
    return segment_value(s, duty.grd_offset, duty.grd_s_m, duty.grd_permille, m)


@inline
def curve_radius_at(t, s, m, duty):
    """Curve radius [m] at the train (0: straight): the segment of movement ``m`` that holds path position ``s``;
    on a trace, the last sample at or before ``t`` (a radius holds until the next sample: interpolating
    between a straight and a curved sample would invent a radius)."""
    if duty.kind == KIND_TRACE:
        i = np.searchsorted(duty.trace_t_s, t, side="right") - 1
        return duty.trace_curve_radius_m[max(i, 0)]
    if m < 0:
        return 0.0
    return segment_value(s, duty.crv_offset, duty.crv_s_m, duty.crv_radius_m, m)


@jit
def ideal_arrivals(duty, loco, dt, max_steps, t_max):
    """Arrival time at every stop for the train control alone (no force or power limit): the schedule
    against which time lost is measured. Returns (arrival times [s], and where it stopped short: the
    movement, time [s] and path position [m], movement -1 if it did not). A stop the train control itself
    cannot reach (it stands short of it for ``STALL_S``: a speed limit of zero on the way) and every stop
    after it get ``inf``. The schedule stops after ``max_steps`` steps or at the time ``t_max`` [s]
    (``sim.limits``: a cap, so that a crawling speed, a stop far away or a tiny step cannot loop for
    ever); the stops it did not reach then get ``nan``."""
    n = duty.move_s_end_m.shape[0]
    out = np.full(n, np.inf)
    t = duty.start_dwell_s
    steps = 0
    for m in range(n):
        s = duty.move_s_end_m[m - 1] if m > 0 else 0.0
        v = 0.0
        mode = ACCEL
        standing_s = 0.0
        while True:
            a, mode, coast, vl = train_control(t, s, v, mode, m, duty, loco, dt)
            if coast:
                a = 0.0
            v1 = v + a * dt
            if v1 < 0.0 or (mode == BRAKE and v1 <= 0.0):
                s += v * v / (-2.0 * a) if a < 0.0 else 0.0
                v = 0.0
            else:
                s += 0.5 * (v + v1) * dt
                v = v1
            t += dt
            steps += 1
            if v <= 0.0 and duty.move_s_end_m[m] - s <= 1e-6:
                break
            if steps >= max_steps or t > t_max:
                out[m:] = np.nan
                return out, m, t, s
            standing_s = standing_s + dt if v <= 0.0 else 0.0
            if standing_s > STALL_S:
                return out, -1, t, s
        out[m] = t
        t += duty.move_dwell_s[m]
    return out, -1, t, 0.0
