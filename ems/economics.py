"""What a run costs and emits, and what the hybrid rebuild is worth against the diesel it replaces.

A run is a shift: ``ems simulate`` runs one (``--repeat N`` makes it N rounds of the duty), ``ems compare``
runs one per duty and strategy; a year is ``shifts_per_year`` of them (the economics file,
``sim.cases.economics``). Every figure is computed from what the run used (``RunUse``) and the economics
file's prices, by pure functions:

* **fuel**: the fuel at the start SOC (``fuel_soc_corrected_kg``, ``ems.optimal.recharge``: the run's fuel with
  its SOC difference to the start made good), in litres by the engine file's density, at the fuel price;
* **electricity**: what a depot charger drew from the grid (0 when the battery is not charged at the depot);
* **battery wear**: the share of the cells' life the shift uses, cycle ageing from the rainflow count of its
  SOC trace plus the calendar ageing of its share of the year (``sim.components.wear``), times the battery's
  price (installed kWh at the economics file's price): the battery's replacement, paid as it wears;
* **engine maintenance**: the engine's running hours (the run's and its recharge's) at a price per hour and
  kW of rating;
* **CO2**: the litres at the fuel's factor plus the grid kWh at the grid's (both well to wheel), at the
  CO2 price.

Against the diesel (``against_baseline``, the ``conventional`` row of the same duty): the saving per year is
the difference of the costs per year, battery wear included. The capital of the rebuild is the hybrid's
battery, engine and generator at the economics file's prices (per kWh and per kW of rating) less the diesel's
engine and generator at ``removed_parts_credit`` of theirs (0, the shipped file's choice: a rebuild whose old
parts fetch nothing; 1: the difference of two locomotives built from their components, a smaller engine a
credit), plus the file's ``other_EUR``; the body, traction motors and converters are common and cancel. In
cash, the rebuild then saves each year the running costs without the battery's wear, and buys a new battery
each time the old one reaches its end of life within the service life. The simple payback is the time until
those cash flows have repaid the capital, the discounted payback the same with each year's flow discounted at
the file's rate, and the NPV their discounted sum over the service life (a battery left with life at the end
counts nothing). A payback that does not come within the service life is None.

For sizing (``ems sweep --objective cost``), ``ownership_cost`` turns the same cash flows of one vehicle
(capital, operating cost, new batteries) into its cost of ownership per year: their present value times the
annuity factor, the constant yearly payment that is worth as much.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.components import wear as wear_eq
from sim.units import J_PER_KWH, S_PER_H, S_PER_YEAR


# ---- what a run did to the battery (no prices) ---------------------------------------------------------
def battery_wear_keys(vehicle, t_s, soc, close_s: float = 0.0) -> dict:
    """The run's battery figures from its SOC trace ``soc`` [-] at the times ``t_s`` [s] (the run's logged
    rows): ``battery_throughput_kWh`` (stored energy moved in and out), ``battery_equivalent_full_cycles``,
    ``battery_cycle_wear_share`` (the share of the cycle life used, ``sim.components.wear``),
    ``battery_max_dod`` (the deepest rainflow cycle) and ``battery_rainflow_cycles``. The trace starts at
    the battery's start SOC at t = 0 and, for a run that does not end there, is closed by its recharge back
    to it (``ems.optimal.recharge``, or a depot charge, ``ems.depot``, lasting ``|close_s|``), so that a run
    ending emptier is not counted gentler. Every key None without a battery; the wear None without ageing data."""
    keys = ("battery_throughput_kWh", "battery_equivalent_full_cycles", "battery_cycle_wear_share",
            "battery_max_dod", "battery_rainflow_cycles")
    bat = vehicle.battery
    if not bat.present:
        return dict.fromkeys(keys)
    t = np.concatenate(([0.0], np.asarray(t_s, dtype=float)))
    s = np.concatenate(([bat.soc_initial], np.asarray(soc, dtype=float)))
    if s[-1] != bat.soc_initial:
        t = np.append(t, t[-1] + max(abs(close_s), 1.0))
        s = np.append(s, bat.soc_initial)
    ageing = vehicle.battery_ageing
    if ageing is None:
        efc = float(np.sum(np.abs(np.diff(s)))) / 2.0
        w = wear_eq.CycleWear(None, efc, None, None)
    else:
        w = wear_eq.cycle_wear(t, s, ageing)
    return dict(zip(keys, (2.0 * w.equivalent_full_cycles * bat.capacity_J / J_PER_KWH, w.equivalent_full_cycles,
                           w.wear_share, w.max_depth, w.cycles), strict=True))


def result_wear_keys(result, close_s: float = 0.0) -> dict:
    """``battery_wear_keys`` of a simulated run (``sim.results.Result``)."""
    s = result.series
    return battery_wear_keys(result.vehicle, s["t_s"], s["soc"], close_s)


# ---- what a shift costs ------------------------------------------------------------------------------
class RunUse(NamedTuple):
    """What a run (a shift) used, SI units."""
    fuel_kg: float                  # fuel at the start SOC
    engine_s: float                 # engine running time, the recharge's included
    grid_J: float = 0.0             # electricity drawn from the grid (depot charging), at the meter
    cycle_wear_share: float | None = 0.0   # share of the battery's cycle life (None: not known)


def generator_rated_W(gen) -> float:
    """The generator's rated electric output [W]: its rated shaft power less the rated losses (eq. 26's
    no-load and eq. 27's Joule parts, however they are split)."""
    losses = gen.noload_loss_W + gen.joule_loss_W + gen.iron_loss_W + gen.excitation_loss_W
    return gen.rated_torque_Nm * gen.rated_speed_radps - losses


def battery_price_eur(vehicle, econ) -> float:
    """The installed battery at the economics file's price per kWh [EUR] (0 without a battery)."""
    return vehicle.battery.capacity_J * econ.battery_EUR_per_J if vehicle.battery.present else 0.0


def genset_eur(vehicle, econ) -> float:
    """Engine and generator of ``vehicle`` at the economics file's prices per kW of rating [EUR]."""
    return (vehicle.engine.rated_power_W * econ.engine_EUR_per_W
            + generator_rated_W(vehicle.generator) * econ.generator_EUR_per_W)


def components_eur(vehicle, econ) -> float:
    """Battery, engine and generator of ``vehicle`` at the economics file's prices [EUR]."""
    return battery_price_eur(vehicle, econ) + genset_eur(vehicle, econ)


def rebuild_capital_eur(vehicle, baseline, econ) -> float:
    """The capital of rebuilding ``baseline`` into ``vehicle`` [EUR]: the new battery, engine and generator, less
    the removed engine and generator at ``removed_parts_credit`` of their new price (1: the two locomotives'
    difference; 0: they fetch nothing), plus ``other_EUR``."""
    return (components_eur(vehicle, econ) - econ.removed_parts_credit * genset_eur(baseline, econ)
            - battery_price_eur(baseline, econ) + econ.other_EUR)


def shift_costs(use: RunUse, vehicle, econ) -> dict:
    """The cost and CO2 keys of one shift and of a year of them (module docstring); the battery's keys None
    without a battery, and the total None if its wear is not known."""
    fuel_m3 = use.fuel_kg / vehicle.engine.fuel_density_kgpm3
    engine_s = max(use.engine_s, 0.0)
    co2 = fuel_m3 * econ.fuel_co2_kg_per_m3 + use.grid_J * econ.grid_co2_kg_per_J
    out = {"fuel_cost_eur": fuel_m3 * econ.fuel_EUR_per_m3,
           "electricity_kWh": use.grid_J / J_PER_KWH, "electricity_cost_eur": use.grid_J * econ.electricity_EUR_per_J,
           "engine_h": engine_s / S_PER_H,
           "maintenance_cost_eur": engine_s * econ.maintenance_EUR_per_s_per_W * vehicle.engine.rated_power_W,
           "co2_kg": co2, "co2_cost_eur": co2 * econ.co2_EUR_per_kg}
    out.update(_battery_costs(use, vehicle, econ))
    parts = ("fuel_cost_eur", "electricity_cost_eur", "maintenance_cost_eur", "co2_cost_eur", "battery_wear_cost_eur")
    wear_cost = out["battery_wear_cost_eur"]
    total = None if vehicle.battery.present and wear_cost is None else sum(out[k] or 0.0 for k in parts)
    n = econ.shifts_per_year
    out.update({"cost_per_shift_eur": total, "cost_per_year_eur": None if total is None else n * total,
                "co2_per_year_kg": n * co2, "fuel_per_year_kg": n * use.fuel_kg, "shifts_per_year": n})
    return out


def _battery_costs(use, vehicle, econ) -> dict:
    ageing = vehicle.battery_ageing
    if not vehicle.battery.present:
        return {"battery_calendar_wear_share": None, "battery_wear_share": None, "battery_life_years": None,
                "battery_wear_cost_eur": 0.0}
    if ageing is None or use.cycle_wear_share is None:
        return {"battery_calendar_wear_share": None, "battery_wear_share": None, "battery_life_years": None,
                "battery_wear_cost_eur": None}
    calendar = wear_eq.calendar_wear_share(S_PER_YEAR / econ.shifts_per_year, ageing)   # the shift's share of the year
    share = use.cycle_wear_share + calendar
    return {"battery_calendar_wear_share": calendar, "battery_wear_share": share,
            "battery_life_years": wear_eq.life_years(use.cycle_wear_share, econ.shifts_per_year, ageing),
            "battery_wear_cost_eur": share * battery_price_eur(vehicle, econ)}


# ---- against the diesel ------------------------------------------------------------------------------
def cash_flows(capital_eur, saving_per_year_eur, battery_eur, battery_life_years, years) -> np.ndarray:
    """The rebuild's cash flow at the end of each year 1..``years`` [EUR]: the running saving less a new battery
    in each year in which one reaches its end of life (at whole multiples of ``battery_life_years``, before
    the end of the service life); year 0, the capital, is ``-capital_eur``. ``years`` is rounded up."""
    n = int(math.ceil(years - 1e-9))
    flows = np.full(n + 1, float(saving_per_year_eur))
    flows[0] = -float(capital_eur)
    if battery_eur > 0.0 and battery_life_years is not None and battery_life_years > 0.0:
        k = 1
        while k * battery_life_years < years - 1e-9:
            flows[int(math.ceil(k * battery_life_years - 1e-9))] -= battery_eur
            k += 1
    return flows


def payback_years(flows, rate=0.0) -> float | None:
    """When the cumulative cash flows ``flows`` (year 0 first, ``cash_flows``), each discounted at ``rate`` a
    year, first reach 0 [years], linearly within the year they do; None if they never do."""
    disc = np.asarray(flows, dtype=float) / (1.0 + rate) ** np.arange(len(flows))
    cum = np.cumsum(disc)
    if cum[0] >= 0.0:
        return 0.0
    for y in range(1, len(cum)):
        if cum[y] >= 0.0:
            return (y - 1) + (-cum[y - 1]) / disc[y]
    return None


def npv_eur(flows, rate) -> float:
    """The discounted sum of ``flows`` (year 0 first) at ``rate`` a year [EUR]."""
    return float(np.sum(np.asarray(flows, dtype=float) / (1.0 + rate) ** np.arange(len(flows))))


def against_baseline(costs: dict, base: dict, vehicle, baseline, econ) -> dict:
    """The rebuild's keys of a hybrid row's ``costs`` against the diesel's ``base`` (both ``shift_costs``):
    ``saving_per_year_eur`` (battery wear included), ``saving_before_wear_per_year_eur``, ``capital_cost_eur``,
    ``simple_payback_years``, ``discounted_payback_years`` and ``npv_eur`` over the service life (module
    docstring); None where a cost is not known."""
    keys = ("saving_per_year_eur", "saving_before_wear_per_year_eur", "capital_cost_eur", "simple_payback_years",
            "discounted_payback_years", "npv_eur")
    if costs.get("cost_per_year_eur") is None or base.get("cost_per_year_eur") is None:
        return dict.fromkeys(keys)
    n = econ.shifts_per_year
    saving = base["cost_per_year_eur"] - costs["cost_per_year_eur"]
    cash = saving + n * (costs["battery_wear_cost_eur"] - base["battery_wear_cost_eur"])
    capital = rebuild_capital_eur(vehicle, baseline, econ)
    flows = cash_flows(capital, cash, battery_price_eur(vehicle, econ), costs["battery_life_years"],
                       econ.service_life_years)
    return dict(zip(keys, (saving, cash, capital, payback_years(flows), payback_years(flows, econ.discount_rate),
                           npv_eur(flows, econ.discount_rate)), strict=True))


# ---- cost of ownership (ems sweep --objective cost) -------------------------------------------------------
def annuity_factor(rate, years) -> float:
    """The capital recovery factor [1/year]: the constant payment at the end of each of ``years`` years whose
    sum discounted at ``rate`` a year is 1, ``r / (1 - (1 + r)^-N)`` (``1 / N`` at ``r`` = 0).

    >>> round(annuity_factor(0.05, 20), 6), annuity_factor(0.0, 20)
    (0.080243, 0.05)
    """
    if rate == 0.0:
        return 1.0 / years
    return rate / (1.0 - (1.0 + rate) ** -years)


class Ownership(NamedTuple):
    """What a vehicle costs to own a year [EUR/year] (``ownership_cost``)."""
    capital_eur: float                        # battery, engine and generator at the file's prices
    capital_per_year_eur: float               # its annuity over the service life
    operating_per_year_eur: float             # fuel, electricity, maintenance, CO2 (no battery wear)
    battery_replacement_per_year_eur: float   # the annuity of the new batteries bought within the service life
    running_per_year_eur: float               # operating + battery replacement
    per_year_eur: float                       # capital + running: the equivalent annual cost
    battery_replacements: int


def ownership_cost(vehicle, operating_per_year_eur, battery_life_years, econ) -> Ownership:
    """The cost of owning ``vehicle`` a year over the economics file's service life [EUR/year]: the equivalent
    annual cost of the cash flows the rebuild's payback uses (``cash_flows``: the capital in year 0, the
    operating cost ``operating_per_year_eur`` every year, a new battery at the battery's price each time
    ``battery_life_years`` runs out before the end of the service life, a battery left with life at the end
    counting nothing), i.e. their present value at the file's discount rate times ``annuity_factor``:

        per_year = a (C + sum_k B / (1 + r)^t_k) + O,   a = annuity_factor(r, N)

    with C the battery, engine and generator at the file's prices (``components_eur``: what sizing changes;
    the body, motors, converters and ``other_EUR`` are the same in every size and left out), B the battery's
    price, t_k the replacement years and O the operating cost per year (fuel, electricity, maintenance, CO2:
    the battery's wear is its replacements here, not also a running cost). N is the service life rounded up
    to whole years, as ``cash_flows`` does. ``battery_life_years`` None (no ageing data): no replacement."""
    capital = components_eur(vehicle, econ)
    battery = battery_price_eur(vehicle, econ)
    flows = cash_flows(capital, -operating_per_year_eur, battery, battery_life_years, econ.service_life_years)
    years = len(flows) - 1
    a = annuity_factor(econ.discount_rate, years)
    per_year = -npv_eur(flows, econ.discount_rate) * a
    replaced = cash_flows(0.0, 0.0, battery, battery_life_years, econ.service_life_years)
    replacement = -npv_eur(replaced, econ.discount_rate) * a
    n_new = int(round(-replaced.sum() / battery)) if battery > 0.0 else 0
    return Ownership(capital, a * capital, float(operating_per_year_eur), replacement,
                     float(operating_per_year_eur) + replacement, per_year, n_new)


# ---- the rows of ems compare --------------------------------------------------------------------------
def row_use(row: dict) -> RunUse:
    """What a row of ``ems compare`` (or a run's ``--json``) used: its fuel at the start SOC, its engine time with
    its recharge's, its grid electricity (a depot charge, ``ems.depot``) and its cycle wear."""
    engine_s = (row["engine_on_s"] if "engine_on_s" in row else 60.0 * row["engine_on_min"]) + row.get("recharge_s", 0.0)
    return RunUse(fuel_kg=row["fuel_soc_corrected_kg"] if row.get("fuel_soc_corrected_kg") is not None
                  else row["fuel_kg"], engine_s=engine_s, grid_J=J_PER_KWH * (row.get("depot_grid_kWh") or 0.0),
                  cycle_wear_share=row.get("battery_cycle_wear_share") if row.get("battery_throughput_kWh") is not None
                  else 0.0)


def add_costs(table: dict, econ, hybrid, baseline, on_baseline=("conventional",)) -> dict:
    """Every completed run's row of an ``ems compare`` table (``ems.studies.compare.tabulate``) with its
    ``shift_costs``, and each hybrid row with its ``against_baseline`` keys against the duty's diesel row (when
    that ran); the economics file's values in ``table["setup"]["economics"]``. Changes ``table`` in place and
    returns it."""
    for d in table["duties"]:
        by = {}
        for r in d["rows"]:
            if r["strategy"] == "bound" or not r.get("completed") or r.get("fuel_kg") is None:
                continue
            vehicle = baseline if r["strategy"] in on_baseline else hybrid
            r.update(shift_costs(row_use(r), vehicle, econ))
            by[r["strategy"]] = r
        base = next((by[s] for s in on_baseline if s in by), None)
        for s, r in by.items():
            if base is not None and s not in on_baseline:
                r.update(against_baseline(r, base, hybrid, baseline, econ))
    table.setdefault("setup", {})["economics"] = {
        "file": econ.path, "name": econ.name, "shifts_per_year": econ.shifts_per_year,
        "discount_rate": econ.discount_rate, "service_life_years": econ.service_life_years,
        "hybrid_components_eur": components_eur(hybrid, econ), "baseline_components_eur": components_eur(baseline, econ),
        "rebuild_capital_eur": rebuild_capital_eur(hybrid, baseline, econ)}
    return table
