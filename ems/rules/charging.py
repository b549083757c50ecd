"""What the hybrid rules (and the MPC's trims) ask of the generator set while charging the battery.

Pure compiled functions of powers [W] and the stored energy; the strategies compose them.
"""
from sim.numba_cache import cached_njit

jit = cached_njit()


@jit
def charge_cap_W(soc, soc_stop, capacity_J, dt):
    """Charge power [W] that brings the stored energy to ``soc_stop`` within this step (0 above it)."""
    return max((soc_stop - soc) * capacity_J / dt, 0.0)


@jit
def bus_takes_W(p_request, p_need, cap):
    """A generator request [W] no larger than the loads ``p_need`` plus what the battery may still take
    (``cap``): nothing the generator delivers goes to the braking resistor."""
    return min(p_request, max(p_need + cap, 0.0))


@jit
def charging_request_W(p_charge, p_max, p_need, cap, p_dis_max):
    """Generator request while charging: the charging power, no more than the loads plus what the battery
    may still take, no less than what the loads need beyond the battery's discharge limit."""
    p = bus_takes_W(p_charge, p_need, cap)
    p = max(p, p_need - p_dis_max)
    return min(max(p, 0.0), p_max)
