"""Engine controller (section IV.D, Fig. 11): ramped power demand, optimal speed from the operating
line (and the speed it asks for: that speed within the engine's range), torque demand, on/off.

The operating line (Fig. 12) maps mechanical power to the engine speed of least fuel flow; it is
computed from the fuel map when the case is loaded (``sim.cases.engines.operating_line``).
"""
from sim import xp_numba as xp
from sim.backend import equation


@equation
def ramp_W(p_prev_W, p_target_W, dt_s, p):
    """Ramped power demand [W]: rises at most ``ramp_up_Wps``, falls at most ``ramp_down_Wps``."""
    return xp.clip(p_target_W, p_prev_W - p.ramp_down_Wps * dt_s, p_prev_W + p.ramp_up_Wps * dt_s)


@equation
def optimal_speed_radps(p_mech_W, p):
    """Engine speed for a mechanical power on the optimal operating line [rad/s]."""
    return xp.interp1(p_mech_W, p.oline_power_W, p.oline_speed_radps)


@equation
def operating_speed_radps(p_ac_W, p):
    """The speed the controller asks for at a generator output [rad/s]: the operating line's speed
    (Fig. 12, ``optimal_speed_radps``) within the engine's speed range [idle, max] (step 1 of eqs. 1-10)."""
    return xp.clip(optimal_speed_radps(p_ac_W, p), p.idle_speed_radps, p.max_speed_radps)
