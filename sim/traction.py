"""The wheel side of a plant step: the duty's phase and the forces the train control asks for (stages
1-2 of ``sim.plant``), and the backward path that lowers the tractive force to what the bus can feed or
absorb (stage 6).

Section III and Fig. 4 of the paper: the forward path turns the acceleration the train control asks for
into the force asked for (eq. 34 solved for F), limited by the tractive-effort curve and adhesion;
braking is split into electric braking (not below ``regen_min_speed_mps``, not beyond the motors' curve)
and mechanical braking. The DC power of that force follows from the motor and converter chain
(``sim.components.motor``) at the step's mean speed.

The stages are pure functions of numbers and of array-free parameters (``stage``: inlined into the
step); what reads the duty's and the components' tables is called from the step itself, so that the
compiled step passes no array-holding parameters into its stages (numba reference-counts every array a
function receives, which here would cost more than the physics).
"""
from typing import NamedTuple

from sim.components import motor as mot_eq
from sim.components import vehicle as veh_eq
from sim.numba_cache import cached_njit

jit = cached_njit()
stage = cached_njit(inline="always")  # a stage of the step, inlined into it


class Phase(NamedTuple):
    """Where the duty stands at the start of a step."""
    standing: bool     # the train stands (dwelling, or the duty is over)
    duty_done: bool
    move: int          # present movement (-1 before the first departure)
    dwell_s: float     # dwell left [s]
    ended: bool        # the duty ended in this step


class Train(NamedTuple):
    """The train control's answer and the train's resistance in a step (``sim.driver``)."""
    standing: bool     # the train stands this step (a trace's control may stop it)
    mode: int          # train control mode
    a_des: float       # acceleration asked for [m/s^2]
    coast: bool
    v_lim: float       # speed limit at the train [m/s]
    vehicles: float    # vehicles in the train (air brakes)
    grade: float       # effective grade [per mille]
    mass: float        # locomotive + hauled wagons [kg]
    m_eff: float       # with rotating masses [kg]
    f_run: float       # running resistance, with the starting resistance [N]
    f_grade: float     # grade force [N]
    radius: float      # curve radius at the train [m] (0: straight)
    f_curve: float     # curve resistance [N]


class Forces(NamedTuple):
    """The forces the train control asks for in a step (forward path) [N]."""
    f_res: float       # running resistance + grade force
    f_max: float       # tractive-effort limit (motor curve, adhesion)
    f_req: float       # asked by the train control
    f_dem: float       # electric share: motoring or electric braking
    f_mech: float      # mechanical braking


@stage
def duty_phase(standing, v0, duty_done, m, dwell_s, t0, distance_based, n_moves, trace_end_s, dt):
    """Count down a dwell and start the next movement, or end the duty (a distance-based duty after its
    last dwell, a trace at its last time; a trace stands only once it has ended)."""
    ended = False
    if standing and not duty_done:
        dwell_s -= dt
        if dwell_s <= 1e-9:
            if m + 1 < n_moves or (not distance_based and t0 < trace_end_s):
                if distance_based:
                    m += 1
                standing = False
            elif distance_based:
                duty_done = True
                ended = True
    if not distance_based:
        if t0 >= trace_end_s and not duty_done:
            duty_done = True
            ended = True
        standing = duty_done and v0 == 0.0
    return Phase(standing, duty_done, m, dwell_s, ended)


@stage
def forces(standing, coast, a_des, v0, f_res, m_eff, f_adh, mot, brk):
    """Stage 1: the force asked for (eq. 34 solved for F), limited by the motors' curve and adhesion, and
    its split into electric and mechanical braking (no electric braking below the regeneration speed)."""
    f_max = min(mot_eq.max_force_N(v0, mot), f_adh)
    f_req = 0.0 if (standing or coast) else m_eff * a_des + f_res
    if f_req >= 0.0:
        f_dem = min(f_req, f_max)
        f_mech = 0.0
    else:
        f_ed_max = f_max if v0 >= brk.regen_min_speed_mps else 0.0
        f_dem = max(f_req, -f_ed_max)
        f_mech = f_req - f_dem
    return Forces(f_res, f_max, f_req, f_dem, f_mech)


@jit
def mean_speed(v0, force_total, resistance, m_eff, dt):
    """Mean speed over the step [m/s] (distance / dt) for a total wheel force."""
    a = veh_eq.acceleration_mps2(force_total, resistance, m_eff)
    v1, dist, stops = veh_eq.step_kinematics(v0, a, dt)
    return dist / dt


@stage
def traction_request_W(standing, fr, v0, m_eff, u_dc, mot, dt):
    """Stage 2: the DC power the traction converter needs for the electric force at the step's mean speed;
    returns (power [W], mean speed [m/s])."""
    active = 1.0 if fr.f_dem != 0.0 else 0.0
    vm = mean_speed(v0, fr.f_dem + fr.f_mech, fr.f_res, m_eff, dt) if not standing else 0.0
    return mot_eq.traction_dc_power_W(fr.f_dem, vm, u_dc, active, mot), vm


@jit
def force_for_bus_power(p_target, f_hi, f_mech, v0, resistance, m_eff, u_dc, mot, dt):
    """Backward path of the traction chain: the largest force in [0, f_hi] whose DC power does not
    exceed ``p_target`` (mean speed depends on the force, hence a short fixed-point iteration on the
    analytic inverse, then a guard so that the result never overdraws the bus)."""
    if p_target <= 0.0:
        return 0.0
    f = f_hi
    for _ in range(30):
        vm = mean_speed(v0, f + f_mech, resistance, m_eff, dt)
        f_new = min(max(mot_eq.force_for_dc_power_N(p_target, vm, u_dc, mot), 0.0), f_hi)
        if abs(f_new - f) <= 1e-10 * (abs(f) + 1.0):
            f = f_new
            break
        f = f_new
    for _ in range(60):
        vm = mean_speed(v0, f + f_mech, resistance, m_eff, dt)
        if mot_eq.traction_dc_power_W(f, vm, u_dc, 1.0, mot) <= p_target or f <= 0.0:
            break
        f *= 1.0 - 1e-9 - 1e-6 * (1.0 if f < 1.0 else 0.0)
        if f < 1e-6:
            f = 0.0
    return f


@stage
def traction_within_bus(fr, p_trac_req, p_trac_max, p_trac_min, v0, vm, m_eff, u_dc, mot, dt):
    """Stage 6, the wheel side: the electric force lowered until the sources can feed it (motoring) or the
    bus absorb it (braking; the mechanical brakes take the rest). Returns (electric force [N], mechanical
    force [N], whether motoring was power-limited)."""
    f_trac = fr.f_dem
    f_mech = fr.f_mech
    limited = False
    if fr.f_dem > 0.0 and p_trac_req > p_trac_max:
        f_trac = force_for_bus_power(p_trac_max, fr.f_dem, 0.0, v0, fr.f_res, m_eff, u_dc, mot, dt)
        limited = True
    elif fr.f_dem < 0.0 and p_trac_req < p_trac_min:
        # electric braking beyond what the bus absorbs: the total braking force stays, mechanical takes over
        f_trac = min(max(mot_eq.force_for_dc_power_N(p_trac_min, vm, u_dc, mot), fr.f_dem), 0.0)
        if mot_eq.traction_dc_power_W(f_trac, vm, u_dc, 1.0, mot) < p_trac_min:
            f_trac = 0.0
        f_mech = fr.f_req - f_trac
    return f_trac, f_mech, limited
