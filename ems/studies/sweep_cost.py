"""``ems sweep --objective cost``: the sizes of a sweep ranked by their cost of ownership.

Every simulator row of the sweep (not the bound's: it is no run, as in ``ems compare``) is priced as one
shift at the economics file's prices (``ems.economics.shift_costs``, the keys ``ems compare --economics``
gives its rows: fuel, electricity, maintenance, CO2 and battery wear per shift and per year). Then, per
scenario and strategy, the **cost of ownership per year** (``ems.economics.ownership_cost``): the annuity of
the scenario's battery, engine and generator at the file's prices over its service life at its discount rate,
plus the running cost per year, which is the operating cost (fuel, electricity, maintenance, CO2) and the
annuity of the new batteries the service life needs at the battery's life:

    cost_of_ownership_per_year = a C + O + a sum_k B (1 + r)^-t_k,    a = r / (1 - (1 + r)^-N)

Choices made here, and why:

* **per strategy**: a size is bought for the strategy that runs it, and the strategies differ in what the
  battery is worth (battery-preferred cycles it harder and burns less), so each strategy has its own cost
  optimum (``cost_optimal``); the one of least cost among them is marked ``best``. Taking every scenario's
  best strategy instead would hide which strategy that size assumes;
* **several duties**: a year is made of equal shares of the swept duties, each duty taken as the shift
  every one of its share is (``shifts_per_year`` shifts in all). The operating cost per year is then the mean
  over the duties of each duty's cost per year, and the battery's life is that of the mean cycle wear per
  shift (``sim.components.wear.life_years``; the harmonic mean of the duties' lives, not their mean, since
  the wear adds up). Every duty must have completed for the scenario to be costed;
* the battery's wear is counted once, as the batteries it makes the owner buy (``ems.economics.cash_flows``,
  as the rebuild's payback counts it): a first battery in the capital and its wear also as a running cost
  would pay for the first battery twice. The rows keep the wear's cost per shift (``battery_wear_cost_eur``)
  as ``ems compare`` gives it. A battery whose life ends a little before the end of the service life is
  replaced in full (the convention of ``cash_flows``), so the cost steps where the life crosses a whole
  fraction of the service life;
* the cost optimum and the Pareto front are taken among the scenarios within the 74 t limit when there are
  any (one above it cannot run on the 744's axles), else among all;
* ``pareto``: per strategy, the scenarios no other one beats on both capital cost and running cost per year
  (``pareto_front``): what more capital buys in running cost.
"""
from __future__ import annotations

import math

from ems.economics import ownership_cost, row_use, shift_costs
from ems.studies.scenario import ENGINE

OBJECTIVES = ("fuel", "cost")


def add_row_costs(rows: list[dict], vehicles: dict, econ) -> list[dict]:
    """Every completed simulator row with its ``shift_costs`` (in place); ``vehicles``: scenario id -> the
    scenario's vehicle."""
    for r in rows:
        if r["strategy"] == "bound" or not r.get("completed") or r.get("fuel_kg") is None:
            continue
        r.update(shift_costs(row_use(r), vehicles[r["scenario_id"]], econ))
    return rows


def _swept(r, axes):
    return {p: r.get(p) for p in axes}


def ownership(rows: list[dict], vehicles: dict, axes: list[str], duties: list[str], econ) -> list[dict]:
    """The cost of ownership of every scenario and strategy (not the bound) over the sweep's duties (the rows
    already priced by ``add_row_costs``), in the rows' order [EUR, EUR/year]; None where a duty did not
    complete or the battery's wear is not known (``status`` says which)."""
    from sim.components import wear as wear_eq
    groups: dict = {}
    for r in rows:
        if r["strategy"] != "bound":
            groups.setdefault((r["scenario_id"], r["strategy"]), []).append(r)
    out = []
    n = econ.shifts_per_year
    for (sid, strategy), rs in groups.items():
        v, first = vehicles[sid], rs[0]
        row = {"scenario_id": sid, "scenario": first["scenario"], **_swept(first, axes), "strategy": strategy,
               **{k: first.get(k) for k in ("engine_model", "engine_kW", "generator_kW", "installed_kWh",
                                            "mass_t", "over_mass_limit")}, "duties": len(rs)}
        priced = [r for r in rs if r.get("cost_per_shift_eur") is not None]
        if len(priced) < len(duties):
            missing = [r["duty"] for r in rs if r.get("cost_per_shift_eur") is None]
            why = ("not completed on " + ", ".join(missing)) if any(not r.get("completed") for r in rs) \
                else "battery wear not known (no ageing data)"
            out.append({**row, **dict.fromkeys(OWNERSHIP_KEYS), "status": why})
            continue
        operating = n * sum(r["cost_per_shift_eur"] - r["battery_wear_cost_eur"] for r in priced) / len(priced)
        life = None
        if v.battery.present and v.battery_ageing is not None:
            wear = sum(r["battery_cycle_wear_share"] for r in priced) / len(priced)
            life = wear_eq.life_years(wear, n, v.battery_ageing)
        own = ownership_cost(v, operating, life, econ)
        out.append({**row, "capital_cost_eur": own.capital_eur, "capital_per_year_eur": own.capital_per_year_eur,
                    "operating_cost_per_year_eur": own.operating_per_year_eur,
                    "battery_replacement_per_year_eur": own.battery_replacement_per_year_eur,
                    "battery_replacements": own.battery_replacements,
                    "running_cost_per_year_eur": own.running_per_year_eur,
                    "cost_of_ownership_per_year_eur": own.per_year_eur, "battery_life_years": life,
                    "fuel_per_year_kg": sum(r["fuel_per_year_kg"] for r in priced) / len(priced),
                    "co2_per_year_kg": sum(r["co2_per_year_kg"] for r in priced) / len(priced),
                    "status": "ok"})
    return out


OWNERSHIP_KEYS = ("capital_cost_eur", "capital_per_year_eur", "operating_cost_per_year_eur",
                  "battery_replacement_per_year_eur", "battery_replacements", "running_cost_per_year_eur",
                  "cost_of_ownership_per_year_eur", "battery_life_years", "fuel_per_year_kg", "co2_per_year_kg")


def _admissible(rows):
    """The costed rows, within the 74 t limit if any are."""
    costed = [r for r in rows if r.get("cost_of_ownership_per_year_eur") is not None]
    within = [r for r in costed if not r.get("over_mass_limit")]
    return within or costed


def _ends(axes_values: dict, chosen: dict) -> list[str]:
    """The swept numeric paths whose chosen value is the least or the greatest of its axis (of two or more)."""
    ends = []
    for path, values in axes_values.items():
        nums = [x for x in values if isinstance(x, (int, float)) and not isinstance(x, bool)]
        if path == ENGINE or len(nums) < 2 or chosen.get(path) is None:
            continue
        if math.isclose(chosen[path], min(nums)) or math.isclose(chosen[path], max(nums)):
            ends.append(path)
    return ends


def cost_optimal(own_rows: list[dict], axes_values: dict) -> list[dict]:
    """Per strategy, the scenario of least cost of ownership (``_admissible``) with its swept values
    (``values``), its cost keys, ``at_range_end`` (the swept paths whose optimum is an end of their range: the
    optimum may lie outside it) and ``best`` (the least cost of all the strategies)."""
    out = []
    for s in dict.fromkeys(r["strategy"] for r in own_rows):
        cand = _admissible([r for r in own_rows if r["strategy"] == s])
        if not cand:
            continue
        r = min(cand, key=lambda r: r["cost_of_ownership_per_year_eur"])
        values = {p: r.get(p) for p in axes_values}
        out.append({"strategy": s, "scenario_id": r["scenario_id"], "scenario": r["scenario"], "values": values,
                    **{k: r[k] for k in ("installed_kWh", "engine_model", "engine_kW", *OWNERSHIP_KEYS)},
                    "at_range_end": _ends(axes_values, values), "best": False})
    if out:
        min(out, key=lambda o: o["cost_of_ownership_per_year_eur"])["best"] = True
    return out


def pareto_front(points):
    """The non-dominated points of ``points`` (tuples, x and y first, anything after), by x: each has less y
    than every point of no greater x before it (least y for no more x)."""
    front, best = [], None
    for p in sorted(points):
        if best is None or p[1] < best - 1e-12:
            front.append(p)
            best = p[1]
    return front


def pareto(own_rows: list[dict]) -> list[dict]:
    """Per strategy, the scenarios (``_admissible``) on the front of capital cost against running cost per
    year: no other has less running cost for no more capital (``pareto_front``), by capital."""
    out = []
    for s in dict.fromkeys(r["strategy"] for r in own_rows):
        cand = _admissible([r for r in own_rows if r["strategy"] == s])
        pts = [(r["capital_cost_eur"], r["running_cost_per_year_eur"], i) for i, r in enumerate(cand)]
        out += [{k: cand[i][k] for k in ("scenario_id", "scenario", "strategy", "capital_cost_eur",
                                          "running_cost_per_year_eur", "cost_of_ownership_per_year_eur")}
                for _, _, i in pareto_front(pts)]
    return out


def cost_result(rows, vehicles, axes_values: dict, duties, econ) -> dict:
    """The keys ``--objective cost`` adds to the sweep's result (``rows`` priced in place)."""
    add_row_costs(rows, vehicles, econ)
    own = ownership(rows, vehicles, list(axes_values), duties, econ)
    return {"objective": "cost", "cost_of_ownership": own, "cost_optimal": cost_optimal(own, axes_values),
            "pareto": pareto(own),
            "economics": {"file": econ.path, "name": econ.name, "shifts_per_year": econ.shifts_per_year,
                          "discount_rate": econ.discount_rate, "service_life_years": econ.service_life_years,
                          "running_cost_over_duties": "mean of the duties' costs per year (equal shares of "
                                                      "the year); battery life from the mean wear per shift"}}
