"""One quasi-static step of the whole locomotive: the forward path (demand from the wheels up to the
sources) and the backward path (what the sources give, down to the wheels), section III, Fig. 4.

Order within a step of length dt:
1. train control: the acceleration asked for (``sim.driver``); the vehicle's forward path turns it
   into the force asked for (eq. 34 solved for F), limited by the tractive-effort curve and adhesion;
   braking is split into electric braking (not below 10 km/h, not beyond the motors' curve) and
   mechanical braking;
2. traction chain forward: DC power the converter needs for that force at the step's mean speed;
3. auxiliaries (loads of the previous step), battery limits at the present SOC;
4. energy management (``ems.dispatch.decide``): engine on/off, the generator set's power request, a
   cap on battery charging and one on traction power (a plan follower keeps to its reference run's);
5. engine controller and engine (eqs. 1-10), generator (eqs. 29-31) and rectifier: the DC power the
   generator set actually delivers;
6. DC bus: if sources (generator + battery discharge limit) cannot feed the traction and aux, the
   traction force is lowered until they can (backward path); if the bus cannot absorb the electric
   braking (battery charge limit + resistor), electric braking is lowered and the mechanical brakes
   take over. Then the battery takes the difference, the resistor any surplus (braking priority:
   battery, resistor, mechanical; section IV.J);
7. vehicle backward: acceleration from the actual forces, speed (eq. 35) and position;
8. energy accounting of every block from the same numbers, so the balance closes to rounding.

Simplifications: the DC-bus voltage seen by the motors is the battery's terminal voltage of the
previous step (the 744 has a regulated bus at its nominal voltage); the aux demand uses the loads of
the previous step.
"""
import math

from ems.base import (OBS_DT, OBS_DUTY_DONE, OBS_ENGINE_ON, OBS_MODE, OBS_MOVE, OBS_OMEGA, OBS_P_CH_MAX,
                      OBS_P_DIS_MAX, OBS_P_GEN_MAX, OBS_P_NEED, OBS_P_TRAC, OBS_SOC, OBS_T, OBS_V)
from ems.dispatch import decide
from sim.components import aux as aux_eq
from sim.components import battery as bat_eq
from sim.components import engine as eng_eq
from sim.components import engine_control as ctl_eq
from sim.components import generator as gen_eq
from sim.components import motor as mot_eq
from sim.components import vehicle as veh_eq
from sim.channels import *  # noqa: F401,F403  (CH_* column constants)
from sim.driver import BRAKE, STALL_S, STANDING, grade_at, train_control, train_of_move
from sim.numba_cache import cached_njit
from sim.state import *  # noqa: F401,F403  (index constants only)

jit = cached_njit()


@jit
def mean_speed(v0, force_total, resistance, m_eff, dt):
    """Mean speed over the step [m/s] (distance / dt) for a total wheel force."""
    a = veh_eq.acceleration_mps2(force_total, resistance, m_eff)
    v1, dist, stops = veh_eq.step_kinematics(v0, a, dt)
    return dist / dt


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


@jit
def plant_step(st, acc, cs, obs, row, arrivals, loco, eng, gen, mot, bat, aux, brk, w_abc, w_xi, duty, kind, cp,
               dc_nominal, dt):
    """Advance the state ``st`` by ``dt``; accumulate energies in ``acc``; write the channels in ``row``.
    Returns False when the run is over (finished or failed; see ``S_STATUS``)."""
    t0 = st[S_T]
    s0 = st[S_S]
    v0 = st[S_V]
    m = int(st[S_MOVE])
    mode0 = int(st[S_MODE])
    duty_done = st[S_DUTY_DONE] != 0.0

    # ---- 1. train control and vehicle forward path ----------------------------------------------
    standing = mode0 == STANDING and v0 == 0.0
    if standing and not duty_done:
        st[S_DWELL] -= dt
        if st[S_DWELL] <= 1e-9:
            if m + 1 < duty.move_s_end_m.shape[0] or (duty.kind == 1 and t0 < duty.trace_t_s[-1]):
                if duty.kind == 0:
                    m += 1
                standing = False
            elif duty.kind == 0:
                duty_done = True
                st[S_DUTY_DONE] = 1.0
                st[S_DUTY_END_T] = t0
    if duty.kind == 1:
        if t0 >= duty.trace_t_s[-1] and not duty_done:
            duty_done = True
            st[S_DUTY_DONE] = 1.0
            st[S_DUTY_END_T] = t0
        standing = duty_done and v0 == 0.0
    mv = max(m, 0)
    if standing:
        a_des, mode, coast, v_lim = 0.0, STANDING, True, 0.0
    else:
        a_des, mode, coast, v_lim = train_control(t0, s0, v0, mode0, mv, duty, loco, dt)
        if duty.kind == 1 and mode == STANDING:
            standing = True
    wagon_kg, wtype, vehicles = train_of_move(t0, m, duty)
    grade = grade_at(t0, s0, mv, duty) if not standing else 0.0
    mass = loco.mass_kg + wagon_kg
    m_eff = veh_eq.effective_mass_kg(loco.mass_kg, loco.rotating_mass_coeff, wagon_kg, w_xi[wtype])
    if standing:
        f_run = 0.0
        f_grade = 0.0
    else:
        f_run = veh_eq.running_resistance_N(v0, loco.mass_kg, loco.resistance_N_per_kN, wagon_kg, w_abc[wtype])
        f_grade = veh_eq.grade_force_N(mass, grade)
    f_res = f_run + f_grade
    f_adh = veh_eq.adhesion_limit_N(v0, loco.adhesion_mass_kg)
    f_max = min(mot_eq.max_force_N(v0, mot), f_adh)
    f_req = 0.0 if (standing or coast) else m_eff * a_des + f_res
    if f_req >= 0.0:
        f_dem = min(f_req, f_max)
        f_mech = 0.0
    else:
        f_ed_max = f_max if v0 >= brk.regen_min_speed_mps else 0.0
        f_dem = max(f_req, -f_ed_max)
        f_mech = f_req - f_dem
    active = 1.0 if f_dem != 0.0 else 0.0
    u_dc = st[S_U_DC]
    vm = mean_speed(v0, f_dem + f_mech, f_res, m_eff, dt) if not standing else 0.0
    p_trac_req = mot_eq.traction_dc_power_W(f_dem, vm, u_dc, active, mot)

    # ---- 3. aux and battery limits ----------------------------------------------------------------
    engine_on0 = st[S_ENGINE_ON] != 0.0
    awake = 1.0 if (bat.present or engine_on0 or not aux.shutdown_when_engine_off) else 0.0
    p_aux_req = aux_eq.aux_power_W(awake, 1.0 if engine_on0 else 0.0, st[S_P_ENG_PREV], eng.rated_power_W,
                                   st[S_P_TRAC_PREV], mot.count * mot.rated_power_W, st[S_COMPRESSOR], aux)
    soc = st[S_SOC]
    if bat.present:
        p_dis_max, p_ch_max = bat_eq.power_limits_W(soc, dt, bat)
    else:
        p_dis_max, p_ch_max = 0.0, 0.0
    p_need = p_trac_req + p_aux_req

    # ---- 4. energy management ---------------------------------------------------------------------
    obs[OBS_T] = t0
    obs[OBS_DT] = dt
    obs[OBS_MODE] = mode
    obs[OBS_P_NEED] = p_need
    obs[OBS_P_TRAC] = p_trac_req
    obs[OBS_SOC] = soc
    obs[OBS_P_DIS_MAX] = p_dis_max
    obs[OBS_P_CH_MAX] = p_ch_max
    obs[OBS_DUTY_DONE] = 1.0 if duty_done else 0.0
    obs[OBS_ENGINE_ON] = 1.0 if engine_on0 else 0.0
    obs[OBS_OMEGA] = st[S_OMEGA]
    obs[OBS_V] = v0
    obs[OBS_P_GEN_MAX] = eng.rated_power_W
    obs[OBS_MOVE] = m
    on, p_gen_req, p_ch_cap, p_trac_cap, finished = decide(kind, cp, cs, obs)
    p_gen_req = max(p_gen_req, 0.0) if on else 0.0
    p_ch_max = min(p_ch_max, max(p_ch_cap, 0.0))

    # ---- 5. engine controller, engine, generator ----------------------------------------------------
    omega_before = st[S_OMEGA]
    omega0 = omega_before
    if on and not engine_on0:
        st[S_STARTS] += 1.0
        if omega0 < eng.idle_speed_radps:  # "start is very fast with full torque available at idle"
            acc[E_STARTER] += 0.5 * eng.inertia_kgm2 * (eng.idle_speed_radps ** 2 - omega0 * omega0)
            omega0 = eng.idle_speed_radps
    on_f = 1.0 if on else 0.0
    p_ramp = ctl_eq.ramp_W(st[S_P_RAMP], p_gen_req, dt, eng) if on else 0.0
    p_ac_target = gen_eq.rectifier_ac_power_W(p_ramp, gen)
    w_req = ctl_eq.optimal_speed_radps(p_ac_target, eng)
    w_next = min(max(w_req, eng.idle_speed_radps), eng.max_speed_radps)
    m_req = gen_eq.torque_for_power_Nm(0.5 * (omega0 + w_next), p_ac_target, gen) if on else 0.0
    omega1, t_eng, m_dyn, m_load, w_mean = eng_eq.engine_step(omega0, on_f, w_req, m_req, dt, eng)
    if on and gen_eq.electric_power_W(w_mean, m_load, gen) < 0.0:
        # the limited load torque (eq. 8) would leave the generator motoring off the bus; it is not asked
        # to: its torque is its no-load drag at the step's mean speed, which slows the engine instead
        for _ in range(4):
            m_load = gen_eq.torque_for_power_Nm(w_mean, 0.0, gen)
            m_dyn = t_eng - m_load
            omega1 = omega0 + m_dyn * dt / eng.inertia_kgm2
            w_mean = 0.5 * (omega0 + omega1)
    p_gen_ac = on_f * gen_eq.electric_power_W(w_mean, m_load, gen)
    p_gen_dc = gen_eq.rectifier_dc_power_W(p_gen_ac, gen)
    mdot = eng_eq.fuel_rate_kgps(w_mean, t_eng, on_f, eng)

    # ---- 6. DC bus: backward path -------------------------------------------------------------------
    p_trac_max = min(p_gen_dc + p_dis_max - p_aux_req, p_trac_cap)
    p_trac_min = p_gen_dc - p_ch_max - brk.resistor_max_W - p_aux_req
    f_trac = f_dem
    if f_dem > 0.0 and p_trac_req > p_trac_max:
        f_trac = force_for_bus_power(p_trac_max, f_dem, 0.0, v0, f_res, m_eff, u_dc, mot, dt)
        st[S_LIMITED_T] += dt
    elif f_dem < 0.0 and p_trac_req < p_trac_min:
        # electric braking beyond what the bus absorbs: the total braking force stays, mechanical takes over
        f_trac = min(max(mot_eq.force_for_dc_power_N(p_trac_min, vm, u_dc, mot), f_dem), 0.0)
        if mot_eq.traction_dc_power_W(f_trac, vm, u_dc, 1.0, mot) < p_trac_min:
            f_trac = 0.0
        f_mech = f_req - f_trac
    active = 1.0 if f_trac != 0.0 else 0.0
    f_total = f_trac + f_mech
    a = veh_eq.acceleration_mps2(f_total, f_res, m_eff) if not standing else 0.0
    if standing:
        v1, dist, stops = 0.0, 0.0, False
    else:
        v1, dist, stops = veh_eq.step_kinematics(v0, a, dt)
    vm = dist / dt
    p_trac = mot_eq.traction_dc_power_W(f_trac, vm, u_dc, active, mot)
    residual = p_trac + p_aux_req - p_gen_dc
    p_batt = min(max(residual, -p_ch_max), p_dis_max)
    rest = residual - p_batt
    p_res = -rest if rest < 0.0 else 0.0       # surplus: braking resistor
    p_aux = p_aux_req - rest if rest > 0.0 else p_aux_req  # deficit: aux not served
    if p_aux < 0.0:
        p_aux = 0.0

    # ---- battery ----------------------------------------------------------------------------------
    if bat.present:
        i_b = bat_eq.current_A(p_batt, soc, bat)
        u_b = bat_eq.terminal_voltage_V(i_b, soc, bat)
        soc1 = bat_eq.soc_after(soc, i_b, dt, bat)
        acc[E_BATT_INTERNAL] += (soc - soc1) * bat.capacity_Wh * 3600.0
        acc[E_BATT_LOSS] += bat_eq.resistance_ohm(bat) * i_b * i_b * dt
        st[S_SOC] = soc1
        st[S_U_DC] = u_b
    else:
        i_b, u_b, soc1 = 0.0, math.nan, math.nan

    # ---- 7. vehicle backward, position, train control state --------------------------------------
    s1 = s0 + dist
    arrived = False
    if duty.kind == 0 and not standing and stops and mode == BRAKE:
        if abs(duty.move_s_end_m[mv] - s1) < 1e-6 * (1.0 + duty.move_s_end_m[mv]):
            s1 = duty.move_s_end_m[mv]
            arrived = True
    if duty.kind == 0 and not standing and v1 == 0.0 and duty.move_s_end_m[mv] - s1 <= 1e-6:
        arrived = True
    if arrived:
        mode = STANDING
        st[S_DWELL] = duty.move_dwell_s[mv]
        arrivals[mv] = t0 + dt
    # stall watch: not moving although the control wants to
    if not standing and not arrived and v1 == 0.0:
        st[S_STALL_T] += dt
    else:
        st[S_STALL_T] = 0.0

    # ---- 8. energy accounting ---------------------------------------------------------------------
    omega_m = mot_eq.shaft_speed_radps(vm, mot)
    m_mot = mot_eq.motor_torque_for_force_Nm(f_trac, mot)
    p_shaft = mot.count * m_mot * omega_m * active
    p_ac = mot.count * mot_eq.electric_power_W(m_mot, omega_m, u_dc, mot) * active
    p_wheel = f_trac * vm
    acc[E_WHEEL_TRACTION] += p_wheel * dt
    acc[E_GEAR_LOSS] += (p_shaft - p_wheel) * dt
    acc[E_MOTOR_LOSS] += (p_ac - p_shaft) * dt
    acc[E_CONV_LOSS] += (p_trac - p_ac) * dt
    if p_trac < 0.0:
        acc[E_RECUPERATED] -= p_trac * dt
    acc[E_AUX] += p_aux * dt
    acc[E_AUX_UNSERVED] += (p_aux_req - p_aux) * dt
    acc[E_RESISTOR] += p_res * dt
    acc[E_MECH_BRAKE] -= f_mech * dist
    acc[E_RUNNING] += f_run * dist
    acc[E_POTENTIAL] += f_grade * dist
    acc[E_KINETIC] += 0.5 * m_eff * (v1 * v1 - v0 * v0)
    p_fuel = mdot * eng.fuel_lhv_Jpkg
    p_eng = t_eng * w_mean
    acc[E_FUEL] += p_fuel * dt
    acc[E_ENGINE_LOSS] += (p_fuel - p_eng) * dt
    acc[E_ROTOR_KINETIC] += 0.5 * eng.inertia_kgm2 * (omega1 * omega1 - omega_before * omega_before)  # incl. a start
    acc[E_GEN_LOSS] += (m_load * w_mean - p_gen_ac) * dt
    acc[E_RECT_LOSS] += (p_gen_ac - p_gen_dc) * dt

    # ---- state update and summaries ---------------------------------------------------------------
    t1 = t0 + dt
    st[S_T] = t1
    st[S_S] = s1
    st[S_V] = v1
    st[S_MODE] = mode
    st[S_MOVE] = m
    st[S_OMEGA] = omega1
    st[S_ENGINE_ON] = on_f
    st[S_P_RAMP] = p_ramp
    st[S_P_ENG_PREV] = p_eng
    st[S_P_TRAC_PREV] = p_ac
    st[S_P_MECH_PREV] = -f_mech * vm
    st[S_FUEL_KG] += mdot * dt
    air = aux_eq.reservoir_pressure_bar(st[S_AIR_BAR], st[S_COMPRESSOR] * awake, vehicles, -f_mech * vm, dt, aux)
    st[S_AIR_BAR] = air
    st[S_COMPRESSOR] = aux_eq.compressor_state(air, st[S_COMPRESSOR], aux) * awake
    if on:
        st[S_ENGINE_ON_T] += dt
        if duty_done or (v1 == 0.0 and v0 == 0.0):  # idling: running while the train stands
            st[S_IDLE_T] += dt
    if not duty_done and (v1 > 0.0 or v0 > 0.0):
        st[S_MOVING_T] += dt
    st[S_PEAK_ENG] = max(st[S_PEAK_ENG], p_eng)
    st[S_PEAK_DIS] = max(st[S_PEAK_DIS], p_batt)
    st[S_PEAK_CH] = max(st[S_PEAK_CH], -p_batt)

    # ---- log ----------------------------------------------------------------------------------------
    row[CH_t_s] = t1
    row[CH_s_m] = s1
    row[CH_x_m] = (duty.move_x_start_m[mv] + duty.move_dir[mv] * (s1 - (duty.move_s_end_m[mv - 1] if mv > 0 else 0.0))
                     if duty.kind == 0 else s1)
    row[CH_v_mps] = v1
    row[CH_v_demand_mps] = 0.0 if standing else max(v0 + a_des * dt, 0.0) if not coast else v0
    row[CH_v_limit_mps] = v_lim
    row[CH_a_mps2] = a
    row[CH_F_req_N] = f_req
    row[CH_F_trac_N] = f_trac
    row[CH_F_mech_N] = f_mech
    row[CH_F_run_N] = f_run
    row[CH_F_grade_N] = f_grade
    row[CH_F_max_N] = f_max
    row[CH_mass_kg] = mass
    row[CH_grade_permille] = grade
    row[CH_P_wheel_W] = p_wheel
    row[CH_P_motor_el_W] = p_ac
    row[CH_P_trac_dc_req_W] = p_trac_req
    row[CH_P_trac_dc_W] = p_trac
    row[CH_P_aux_W] = p_aux
    row[CH_P_aux_req_W] = p_aux_req
    row[CH_P_gen_req_W] = p_gen_req
    row[CH_P_gen_dc_W] = p_gen_dc
    row[CH_P_batt_W] = p_batt
    row[CH_P_batt_dis_max_W] = p_dis_max
    row[CH_P_batt_ch_max_W] = p_ch_max
    row[CH_P_res_W] = p_res
    row[CH_P_eng_req_W] = p_ramp
    row[CH_P_eng_W] = p_eng
    row[CH_n_eng_rpm] = omega1 * 30.0 / math.pi
    row[CH_n_eng_req_rpm] = on_f * w_next * 30.0 / math.pi
    row[CH_M_eng_Nm] = t_eng
    row[CH_M_gen_Nm] = m_load
    row[CH_fuel_rate_kgps] = mdot
    row[CH_fuel_kg] = st[S_FUEL_KG]
    row[CH_U_batt_V] = u_b
    row[CH_I_batt_A] = i_b
    row[CH_soc] = soc1
    row[CH_engine_on] = on_f
    row[CH_mode] = mode
    row[CH_move] = m
    row[CH_U_dc_V] = u_dc

    # ---- guards and end ---------------------------------------------------------------------------
    first = -1
    for j in range(row.shape[0]):
        x = row[j]
        if not (math.isfinite(x) or (math.isnan(x) and not bat.present and (j == CH_U_batt_V or j == CH_soc))):
            if first < 0 or CHANNEL_BLOCK[j] < CHANNEL_BLOCK[first]:
                first = j
    if first < 0:  # the energy accounts, which no channel logs (a non-finite heating value, say)
        for k in range(acc.shape[0]):
            if not math.isfinite(acc[k]):
                first = row.shape[0] + k
                break
    if first >= 0:
        st[S_STATUS] = NOT_FINITE
        st[S_FAULT] = first
        return False
    if st[S_STALL_T] > STALL_S:
        st[S_STATUS] = STALLED
        return False
    if duty_done and finished:
        st[S_STATUS] = FINISHED
        return False
    return True
