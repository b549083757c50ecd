"""What an optimal plan minimises: the fuel, or the running cost of the shift, in kilograms of fuel.

``fuel`` (the default) is the fuel of the shift at its start SOC. ``cost`` is what the split changes in the
running cost of a shift at an economics file's prices (``sim.cases.economics``, ``ems.economics``):

    J = fuel + (maintenance of the engine's running time + w x the battery's cycle wear) / price of fuel,

all in kilograms of fuel, the price of a kilogram being its own price plus that of its CO2
(``fuel_EUR_per_m3 + fuel_co2_kg_per_m3 co2_EUR_per_kg`` over the density). Dividing by that price keeps the
optimisers' figures in their own unit (their tolerances, scaling and infeasibility marker stay as they
are); the plan's cost in euros is that figure times the price. Each term:

* the maintenance per second of engine running (``maintenance_EUR_per_s_per_W`` times the rated power), what
  ``ems.economics.shift_costs`` charges for the engine's hours;
* the battery's cycle wear through ``sim.components.wear.wear_rate_proxy_per_s`` at the stored power
  ``C_J (soc_{k+1} - soc_k) / dt`` (the SOC's own rate, the one the rainflow count of the replay sees),
  priced at the installed battery's price (``ems.economics.battery_price_eur``: a whole life used is a new
  battery) and weighted by the wear weight ``w`` (1: at the economics file's prices; 0: the wear is free,
  and the cost optimum is the fuel optimum with the maintenance; larger: the battery's life valued above its
  price, which traces the trade-off between fuel and battery life). The proxy is convex and smooth, which is
  what the NLP needs; it counts every kWh moved as part of a full cycle, so it overstates the wear of the
  shallow cycles a shunting duty is made of (by about two on the shipped duties). It is therefore scaled by
  ``wear_scale``: the rainflow figure of a replayed plan over the proxy's figure of that plan
  (``ems.api.optimize`` takes it from the fuel optimum of the same duty), so that the optimiser prices the
  wear the replay's count will find; a constant factor keeps the proxy convex;
* what the split does not change is left out: the calendar wear (time, not use), the electricity (the plans end
  at their start SOC, so no depot charge) and the fuel's own CO2 beyond its price (it is in the price).

The cost objective needs the battery's ageing data (``battery_ageing`` of the vehicle file); without it, and
without a battery, it is refused.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.backend import on
from sim.components import wear as wear_eq

OBJECTIVES = ("fuel", "cost")
# The NLP's smoothing of the proxy's |C| [1/h]: 0.05 C (10 kW on the 207 kWh battery). The proxy's curvature at
# rest is 1 / smoothing; at the DP's 0.001 C IPOPT's steps stall on it (on duty 6 at wear weight 1 it stopped
# with the demand not served). The smoothed |C| is below |C| by at most the smoothing, so it under-prices
# only rates below about 0.1 C.
NLP_SMOOTH_PER_H = 0.05


@dataclass(frozen=True)
class Objective:
    """The optimisers' objective (module docstring) as prices in kilograms of fuel; the default is the fuel."""
    name: str = "fuel"
    wear_weight: float = 0.0
    eur_per_kg: float | None = None        # a kilogram of fuel with its CO2 [EUR/kg] (None: the fuel objective)
    engine_kg_per_s: float = 0.0           # the engine's maintenance per second of running [kg/s]
    wear_kg_per_share: float = 0.0         # the battery's cycle wear per share of its life, times the weight [kg]
    capacity_J: float = 0.0                # the battery's capacity [J]
    ageing: object = None                  # ``sim.cases.params.BatteryAgeingParams``
    wear_scale: float = 1.0                # the rainflow figure over the proxy's (module docstring), in the price

    @property
    def prices_split(self) -> bool:
        """Whether anything beyond the fuel is priced (the fuel objective prices nothing else)."""
        return self.engine_kg_per_s > 0.0 or self.wear_kg_per_share > 0.0

    def wear_kg(self, soc, soc_next, dt_s, xp, smooth_per_h=wear_eq.SMOOTH_PER_H):
        """The weighted cycle wear of intervals from ``soc`` to ``soc_next`` [-] of ``dt_s`` [s], in kg of fuel,
        on the backend ``xp`` (``sim.xp_numpy`` for the DP, ``sim.xp_casadi`` for the NLP, which smooths the
        proxy over ``NLP_SMOOTH_PER_H``)."""
        if self.wear_kg_per_share <= 0.0:
            return 0.0 * soc_next
        rate = on(wear_eq.wear_rate_proxy_per_s, xp)
        p_stored_W = self.capacity_J * (soc_next - soc) / dt_s
        return self.wear_kg_per_share * dt_s * rate(p_stored_W, self.capacity_J, self.ageing, smooth_per_h)

    def interval_kg(self, soc, soc_next, engine_on, dt_s, xp):
        """What the objective prices beyond the fuel over intervals from ``soc`` to ``soc_next`` with the engine
        ``engine_on`` (0/1; arrays that broadcast) of ``dt_s`` [s]: the weighted wear and the maintenance [kg]."""
        return self.wear_kg(soc, soc_next, dt_s, xp) + self.engine_kg_per_s * dt_s * engine_on

    def to_dict(self) -> dict:
        return {"objective": self.name, "wear_weight": self.wear_weight, "fuel_eur_per_kg": self.eur_per_kg,
                "engine_kg_per_h": 3600.0 * self.engine_kg_per_s, "wear_kg_per_life": self.wear_kg_per_share,
                "wear_proxy_scale": self.wear_scale}


FUEL = Objective()


def fuel_eur_per_kg(vehicle, econ) -> float:
    """The price of a kilogram of fuel with its CO2 at ``econ``'s prices [EUR/kg]."""
    per_m3 = econ.fuel_EUR_per_m3 + econ.fuel_co2_kg_per_m3 * econ.co2_EUR_per_kg
    return per_m3 / vehicle.engine.fuel_density_kgpm3


def objective(name: str, vehicle, econ=None, wear_weight: float = 1.0, wear_scale: float = 1.0) -> Objective:
    """The objective ``name`` ("fuel" or "cost") for ``vehicle`` at ``econ``'s prices (``sim.cases.economics``;
    only for "cost") with the wear weight ``wear_weight`` [-] and the proxy's scale ``wear_scale`` [-]; a
    ValueError names what is missing."""
    from ems.economics import battery_price_eur
    if name not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {name!r}")
    if name == "fuel":
        return FUEL
    if econ is None:
        raise ValueError("the cost objective needs an economics file (its prices)")
    if not np.isfinite(wear_weight) or wear_weight < 0.0:
        raise ValueError(f"the wear weight must be a finite number >= 0, got {wear_weight!r}")
    if not np.isfinite(wear_scale) or wear_scale <= 0.0:
        raise ValueError(f"the wear proxy's scale must be a finite number > 0, got {wear_scale!r}")
    if not vehicle.battery.present or vehicle.battery_ageing is None:
        raise ValueError(f"vehicle {vehicle.name!r} has no battery ageing data ([battery_ageing]): its wear "
                         f"cannot be priced")
    price = fuel_eur_per_kg(vehicle, econ)
    return Objective(name="cost", wear_weight=float(wear_weight), eur_per_kg=price,
                     engine_kg_per_s=econ.maintenance_EUR_per_s_per_W * vehicle.engine.rated_power_W / price,
                     wear_kg_per_share=wear_weight * wear_scale * battery_price_eur(vehicle, econ) / price,
                     capacity_J=vehicle.battery.capacity_J, ageing=vehicle.battery_ageing, wear_scale=wear_scale)


def calibrated_wear_scale(plan_soc, dt_s, replay_wear_share, vehicle) -> float:
    """The proxy's scale (module docstring): the replay's rainflow cycle wear ``replay_wear_share`` [-] over the
    proxy's figure of the plan's SOC path ``plan_soc`` (intervals of ``dt_s`` [s]); 1 where either is not there
    or the plan does not cycle the battery."""
    proxy = proxy_wear_share(vehicle, plan_soc, dt_s)
    if proxy is None or replay_wear_share is None or not proxy > 0.0 or not replay_wear_share > 0.0:
        return 1.0
    return float(replay_wear_share) / proxy


def proxy_wear_share(vehicle, soc, dt_s) -> float | None:
    """The cycle wear [share of the life] of the SOC path ``soc`` (intervals of ``dt_s`` [s]) by the optimisers'
    proxy at the DP's smoothing (``sim.components.wear.wear_rate_proxy_per_s``); None without ageing data."""
    from sim import xp_numpy
    if not vehicle.battery.present or vehicle.battery_ageing is None:
        return None
    unit = Objective(wear_kg_per_share=1.0, capacity_J=vehicle.battery.capacity_J, ageing=vehicle.battery_ageing)
    soc = np.asarray(soc, dtype=float)
    return float(np.sum(unit.wear_kg(soc[:-1], soc[1:], dt_s, xp_numpy)))


def split_cost_kg(objective: Objective, soc, on, dt_s) -> float:
    """What ``objective`` prices beyond the fuel [kg of fuel] for a plan's SOC path ``soc`` (N + 1 points) and
    engine states ``on`` (N intervals of ``dt_s`` [s]): the sum of ``Objective.interval_kg``."""
    from sim import xp_numpy
    if not objective.prices_split:
        return 0.0
    soc = np.asarray(soc, dtype=float)
    return float(np.sum(objective.interval_kg(soc[:-1], soc[1:], np.asarray(on) > 0.5, dt_s, xp_numpy)))


@dataclass(frozen=True)
class DepotTerminal:
    """A depot charge after the shift as the plans' terminal cost: a plan may end anywhere between the battery's
    window bottom and its start SOC, and the depot's charger (``ems.depot``) brings it back from the grid; the
    grid's energy priced at ``kg_per_J`` [kg of fuel per J at the meter]: the electricity and its CO2 at the
    economics file's prices over a kilogram of fuel's for the cost objective, 0 for the fuel objective (the
    plan's fuel is then its fuel, the grid pays the rest, as a depot-charged rule's is)."""
    curve: object = None     # ``ems.depot.GridCurve``; None: the grid's energy not priced (``kg_per_J`` 0)
    kg_per_J: float = 0.0

    def kg(self, soc):
        """The terminal cost [kg of fuel] of ending at ``soc`` (an array; 0 at and above the start SOC)."""
        if self.curve is None:
            return 0.0 * np.asarray(soc, dtype=float)
        return self.kg_per_J * self.curve.at(soc)


def depot_terminal(vehicle, econ, priced: Objective) -> DepotTerminal:
    """The depot charge's terminal cost for ``vehicle`` at ``econ``'s charger and prices under ``priced``; a
    ValueError where the economics file has no ``[depot]``."""
    from ems.depot import grid_curve
    if econ is None or econ.charger_W is None or econ.charger_efficiency is None:
        raise ValueError("depot charging needs an economics file with a [depot] table (charger_kW, "
                         "charger_efficiency)")
    curve = grid_curve(vehicle.battery, econ.charger_W, econ.charger_efficiency)
    per_J = 0.0
    if priced.name == "cost":
        per_J = (econ.electricity_EUR_per_J + econ.grid_co2_kg_per_J * econ.co2_EUR_per_kg) / priced.eur_per_kg
    return DepotTerminal(curve, per_J)
