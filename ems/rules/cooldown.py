"""The engine's cool-down: one rule for every engine and every rule strategy.

An engine that has worked idles unloaded for ``cooldown_s`` before it stops: after the duty's end, and
after a hybrid's charge, alike for the diesel 744's 3508 and the hybrid's C15 (``ems.rules.conventional``,
``ems.rules.hybrid``). During the duty the 744 and the diesel-preferred hybrid also keep their start-stop
rule (``idle_shutdown_s``: stop after standing 15 minutes).

Two readings, both sourced, computed side by side by ``ems reproduce``:

* ``COOLDOWN_S`` = 900 s, the default: the paper's 15 minutes. The paper gives them for the diesel 744
  ("The diesel engine runs 15 minutes at idle after the end of the drive cycle and every time the vehicle
  stops during shunting. ... The 15 minutes delay represents time to stop engine in order to prevent
  engine damage", section V.B) and ends the hybrids' runs when the battery is charged. Its reason, engine
  protection, holds for every engine, so the default applies it to every engine alike; the paper's literal
  reading (hybrids stop at once when charged) is a row of the reproduction's sensitivity table.
* ``COOLDOWN_SOURCED_S`` = 300 s: the engine makers' guidance for a diesel stopped after load. Caterpillar's
  operation and maintenance manuals (section "Stopping the Engine") ask for at least three minutes at low
  idle after high load to stabilise the internal temperatures; Detroit Diesel's operator manuals give
  four to five minutes. 300 s is the upper end, for every engine including the 744's.

While it cools down the generator set serves the locomotive's own loads (the aux, as an idling alternator
does), no traction and no charging (``cooling_request_W``), so that the battery's SOC holds and the
cool-down does not itself call for a charge.

The optimisers (NLP, DP, bound) and the MPC are not bound by the rule: they say what a split of the
physics can do; the rows of ``ems compare`` include each rule's cool-down in its fuel.
"""

from sim.numba_cache import cached_njit

COOLDOWN_S = 900.0           # [s] the paper's 15 minutes (section V.B), every engine alike
COOLDOWN_SOURCED_S = 300.0   # [s] Caterpillar O&M manuals (>= 3 min), Detroit Diesel (4-5 min): the upper end
COOLDOWN_RANGE = (0.0, 3600.0, "s", "idling before a stop: an hour at most")


@cached_njit()
def cooling_request_W(p_need, p_trac, p_max):
    """Generator request [W] while the engine cools down: the aux (``p_need - p_trac``), within [0, p_max]."""
    return min(max(p_need - p_trac, 0.0), p_max)
