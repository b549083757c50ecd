"""Traction generator (PMSG GSV 280 in the hybrid; the 744's synchronous alternator uses the same
form with its own rating) and rectifier (eqs. 26-32).

* nominal loss, eq. 28: ``dP_n = M_n omega_n - sqrt(3) U1n I1n cos(phi_n)``, from the rated efficiency
  (the three-phase power is ``sim.components.motor.three_phase_power_W``, one form for both machines);
* split 0.5 no-load / 0.5 Joule, eqs. 26-27 (computed in ``sim.cases.vehicles``);
* loss at any point, eq. 29: ``dP = P0n (omega / omega_n) + Pjn (M / M_n)^2``;
* electric output, eqs. 30-31: ``P_el = M omega - dP`` in both quadrants (M < 0: motoring);
* efficiency, eq. 32;
* the inverted map M = f(omega, P_el): eq. 31 is quadratic in M, so the inverse is exact and
  closed-form here (the paper inverts a tabulated map numerically).

The rectifier between the generator and the DC bus has a constant efficiency.
"""
from sim import xp_numba as xp
from sim.backend import equation


@equation
def loss_W(omega_radps, torque_Nm, p):
    """Eq. 29: total generator loss [W]."""
    r = torque_Nm / p.rated_torque_Nm
    return p.noload_loss_W * omega_radps / p.rated_speed_radps + p.joule_loss_W * r * r


@equation
def electric_power_W(omega_radps, torque_Nm, p):
    """Eqs. 30-31: electric output [W] for the shaft torque and speed (negative when motoring)."""
    return torque_Nm * omega_radps - loss_W(omega_radps, torque_Nm, p)


@equation
def efficiency(omega_radps, torque_Nm, p):
    """Eq. 32: P_el / P_mech when generating, P_mech / P_el when motoring."""
    p_mech = torque_Nm * omega_radps
    p_el = electric_power_W(omega_radps, torque_Nm, p)
    return xp.if_else(p_mech >= 0.0, p_el / xp.fmax(p_mech, 1e-12), p_mech / xp.fmin(p_el, -1e-12))


@equation
def torque_for_power_Nm(omega_radps, p_el_W, p):
    """The inverted map M = f(omega, P_el) [N m]: root of a M^2 - omega M + (P_el + P0) = 0 near
    (P_el + P0) / omega. An output above the largest the machine gives at this speed returns the
    torque of that largest output."""
    a = p.joule_loss_W / (p.rated_torque_Nm * p.rated_torque_Nm)
    q = p_el_W + p.noload_loss_W * omega_radps / p.rated_speed_radps
    disc = omega_radps * omega_radps - 4.0 * a * q
    root = xp.sqrt(xp.fmax(disc, 0.0))
    return xp.if_else(disc > 0.0, 2.0 * q / xp.fmax(omega_radps + root, 1e-300), omega_radps / (2.0 * a))


@equation
def rectifier_dc_power_W(p_ac_W, p):
    """DC power from the generator's electric output (constant rectifier efficiency)."""
    return xp.if_else(p_ac_W >= 0.0, p_ac_W * p.rectifier_efficiency, p_ac_W / p.rectifier_efficiency)


@equation
def rectifier_ac_power_W(p_dc_W, p):
    """Generator electric output needed for a DC power (inverse of ``rectifier_dc_power_W``)."""
    return xp.if_else(p_dc_W >= 0.0, p_dc_W / p.rectifier_efficiency, p_dc_W * p.rectifier_efficiency)
