"""The DC bus (section IV.J): the battery, directly on the bus, takes what the loads and the generator set
leave.

``battery_power_W`` is the balance every model of the plant uses: the simulator's bus stage
(``sim.sources.bus_balance``, which then clips it to the battery's limits, sends a surplus to the braking
resistor and leaves a deficit to the aux), the NLP, the DP, the seeded plan, the MPC's QP and the bound.
"""
from sim.backend import equation


@equation
def battery_power_W(p_trac_W, p_aux_W, p_gen_W, p_dissipated_W):
    """Battery terminal power [W] (> 0 discharging): the traction converters' DC power ``p_trac_W`` (< 0 when
    braking electrically) and the aux ``p_aux_W``, less the generator set's DC output ``p_gen_W``, plus what
    the braking resistor or the mechanical brakes take off the bus, ``p_dissipated_W`` (>= 0)."""
    return p_trac_W + p_aux_W - p_gen_W + p_dissipated_W
