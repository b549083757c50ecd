"""Asynchronous traction motors, traction converter and gearbox (eqs. 13-24).

Per motor, with the paper's simplifications (current linear in torque, mechanical losses neglected,
no-load losses linear in speed and quadratic in voltage, constant winding resistance):

* terminal voltage, eq. 20: ``U1 = U1n omega / omega_n`` (constant U/f), limited to U1n and to the
  largest voltage the converter can make from the DC bus (field weakening above that);
* no-load losses, eq. 16: ``P0 = P0n (omega / omega_n) (U1 / U1n)^2``;
* Joule losses: the current for a torque grows as the flux falls, so with the flux ratio
  ``phi = (U1 / U1n) (omega_n / omega)`` (1 below base speed) ``Pj = Pjn (M / (M_n phi))^2``. In
  power form this is eq. 14's ``Pjn (P / P_n)^2 (U1n / U1)^2``; the torque form stays finite at standstill;
* forward path, eqs. 13-14: ``P_el = M omega + P0 + Pj``, for motoring and recuperation alike;
* backward path, eqs. 15/17 and 18/19: the same relation solved for M (a quadratic), with the root
  that tends to ``(P_el - P0) / omega`` for small losses (the paper's "minus sign" root);
* nominal losses, eqs. 20-22: ``dP_n = sqrt(3) U1n I1n cos(phi_n) - P_n`` (``three_phase_power_W``, which
  the generator's eq. 28 uses too), split 0.6 Joule / 0.4 no-load (computed in ``sim.cases.vehicles``
  from the rating plate).

The traction converter and the gearbox have constant efficiencies (section IV.A).
"""
from sim import xp_numba as xp
from sim.backend import equation


@equation
def three_phase_power_W(voltage_V, current_A, power_factor):
    """Electric power of a three-phase machine [W], ``sqrt(3) U I cos(phi)`` from the line voltage [V],
    line current [A] and power factor: the motor's rated electric input (eq. 20, second form) and the
    generator's rated electric output (eq. 28), from their rating plates."""
    return xp.sqrt(3.0) * voltage_V * current_A * power_factor


@equation
def terminal_voltage_V(omega_radps, u_dc_V, p):
    """Eq. 20: U1 = U1n omega / omega_n, limited to U1n and to the DC-bus limit (field weakening)."""
    u_max = xp.fmin(p.rated_voltage_V, p.voltage_per_dc * u_dc_V)
    return xp.fmin(p.rated_voltage_V * omega_radps / p.rated_speed_radps, u_max)


@equation
def flux_ratio(omega_radps, u_dc_V, p):
    """Flux relative to nominal, (U1/U1n)(omega_n/omega): 1 at constant U/f, < 1 in field weakening."""
    u_max = xp.fmin(p.rated_voltage_V, p.voltage_per_dc * u_dc_V)
    u_ideal = p.rated_voltage_V * omega_radps / p.rated_speed_radps
    return xp.if_else(u_ideal > u_max, u_max / xp.fmax(u_ideal, 1e-9), 1.0)


@equation
def noload_loss_W(omega_radps, u_dc_V, p):
    """Eq. 16: P0 = P0n (omega / omega_n) (U1 / U1n)^2 [W], one motor."""
    u1 = terminal_voltage_V(omega_radps, u_dc_V, p)
    r = u1 / p.rated_voltage_V
    return p.noload_loss_W * (omega_radps / p.rated_speed_radps) * r * r


@equation
def joule_coeff_W_per_Nm2(omega_radps, u_dc_V, p):
    """a in Pj = a M^2 [W/(N m)^2]: Pjn / (M_n phi)^2, one motor."""
    rated_torque = p.rated_power_W / p.rated_speed_radps
    m_eff = rated_torque * flux_ratio(omega_radps, u_dc_V, p)
    return p.joule_loss_W / (m_eff * m_eff)


@equation
def electric_power_W(torque_Nm, omega_radps, u_dc_V, p):
    """Forward path, eqs. 13-14: electric input [W] of one motor for shaft torque and speed.

    Negative in recuperation (torque < 0); the losses are added in both directions.
    """
    a = joule_coeff_W_per_Nm2(omega_radps, u_dc_V, p)
    return torque_Nm * omega_radps + noload_loss_W(omega_radps, u_dc_V, p) + a * torque_Nm * torque_Nm


@equation
def torque_from_electric_Nm(p_el_W, omega_radps, u_dc_V, p):
    """Backward path, eqs. 15/17 (motoring) and 18/19 (recuperation): shaft torque [N m] of one motor
    for an electric power. Solves a M^2 + omega M + (P0 - P_el) = 0 in its stable form; a recuperation
    demand beyond the largest the motor can return is clipped to that largest one."""
    a = joule_coeff_W_per_Nm2(omega_radps, u_dc_V, p)
    q = p_el_W - noload_loss_W(omega_radps, u_dc_V, p)
    disc = omega_radps * omega_radps + 4.0 * a * q
    root = xp.sqrt(xp.fmax(disc, 0.0))
    return xp.if_else(disc > 0.0, 2.0 * q / xp.fmax(omega_radps + root, 1e-300), -omega_radps / (2.0 * a))


@equation
def max_torque_Nm(omega_radps, p):
    """Torque curve of one motor (Fig. 17): constant starting torque, then constant power."""
    return xp.fmin(p.max_torque_Nm, p.max_power_W / xp.fmax(omega_radps, 1e-9))


@equation
def shaft_speed_radps(v_mps, p):
    """Motor speed for a train speed (gearbox and wheel)."""
    return v_mps * p.gear_ratio / p.wheel_radius_m


@equation
def motor_torque_for_force_Nm(force_N, p):
    """Torque of one motor for a wheel force of all motors; gear losses on the motor side when
    motoring, on the wheel side when braking."""
    m_ideal = force_N * p.wheel_radius_m / (p.gear_ratio * p.count)
    return xp.if_else(force_N >= 0.0, m_ideal / p.gear_efficiency, m_ideal * p.gear_efficiency)


@equation
def force_for_motor_torque_N(torque_Nm, p):
    """Inverse of ``motor_torque_for_force_Nm``: wheel force of all motors [N]."""
    f_ideal = torque_Nm * p.gear_ratio * p.count / p.wheel_radius_m
    return xp.if_else(torque_Nm >= 0.0, f_ideal * p.gear_efficiency, f_ideal / p.gear_efficiency)


@equation
def max_force_N(v_mps, p):
    """Tractive-effort curve at the wheels from the motors' torque curve [N]."""
    return force_for_motor_torque_N(max_torque_Nm(shaft_speed_radps(v_mps, p), p), p)


@equation
def converter_dc_power_W(p_ac_W, p):
    """Traction converter at constant efficiency: DC power for the motors' AC power [W]."""
    return xp.if_else(p_ac_W >= 0.0, p_ac_W / p.converter_efficiency, p_ac_W * p.converter_efficiency)


@equation
def converter_ac_power_W(p_dc_W, p):
    """Inverse of ``converter_dc_power_W``."""
    return xp.if_else(p_dc_W >= 0.0, p_dc_W * p.converter_efficiency, p_dc_W / p.converter_efficiency)


@equation
def traction_dc_power_W(force_N, v_mean_mps, u_dc_V, active, p):
    """Forward path of the whole traction chain: DC power [W] for a wheel force [N] at the step's
    mean speed. ``active`` = 0 switches the converter off (coasting, mechanical braking only)."""
    omega = shaft_speed_radps(v_mean_mps, p)
    m = motor_torque_for_force_Nm(force_N, p)
    p_ac = p.count * electric_power_W(m, omega, u_dc_V, p)
    return active * converter_dc_power_W(p_ac, p)


@equation
def force_for_dc_power_N(p_dc_W, v_mean_mps, u_dc_V, p):
    """Backward path of the traction chain: wheel force [N] for a DC power at a given mean speed."""
    omega = shaft_speed_radps(v_mean_mps, p)
    p_el = converter_ac_power_W(p_dc_W, p) / p.count
    return force_for_motor_torque_N(torque_from_electric_Nm(p_el, omega, u_dc_V, p), p)
