"""Depot charging: the shift ends at a depot whose charger brings the battery back to its start SOC from the
grid, instead of the engine's after-duty charge (a rule's ``depot_charge`` option, ``ems.rules.hybrid``).

The run's SOC difference to the start is then made good by electricity, not fuel: its fuel at the start SOC is
its own fuel (``recharge_kg`` 0, where ``ems.optimal.recharge`` would run the engine), and the charge is computed
with the battery's own equations (``sim.components.battery``, numpy backend): the charger delivers a constant
power at the battery's terminals (``charger_kW`` of the economics file's ``[depot]``, within the battery's charge
limit at each SOC), the battery stores ``U_oc I dt`` of the ``(U_oc + R |I|) |I| dt`` its terminals take
(eqs. 11-12) and the rest is its Joule loss; the grid gives the terminal energy over the charger's efficiency.
The last step is cut short so that the charge ends at the start SOC exactly.

The shift's energy balance (``shift_balance``) is the run's with the charge added: fuel + starter + grid =
the run's losses and outputs + the charger's and the battery's losses of the charge, the stored energy back where
it began. A charge computed as above closes it to rounding, so the check says that the run did and that the
electricity is accounted for. A surplus (a run ending above its start SOC, which a rule with this option does not
do) is not discharged to the grid: nothing is charged and the surplus stays in the battery.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sim import xp_numpy
from sim.backend import on
from sim.components import battery as bat_eq
from sim.units import J_PER_KWH

DT_S = 1.0           # step of the charge [s]: the charge takes tens of minutes; the OCV varies slowly


class DepotCharge(NamedTuple):
    """The depot's charge of a run's SOC deficit."""
    grid_J: float           # drawn from the grid
    stored_J: float         # stored in the battery (its SOC back to the start)
    battery_loss_J: float   # the battery's Joule loss while charging
    charger_loss_J: float   # the charger's loss
    s: float                # how long the charge takes

    def keys(self) -> dict:
        return {"depot_grid_kWh": self.grid_J / J_PER_KWH, "depot_stored_kWh": self.stored_J / J_PER_KWH,
                "depot_battery_loss_kWh": self.battery_loss_J / J_PER_KWH,
                "depot_charger_loss_kWh": self.charger_loss_J / J_PER_KWH, "depot_charge_s": self.s}


NO_CHARGE = DepotCharge(0.0, 0.0, 0.0, 0.0, 0.0)


class ChargeStep(NamedTuple):
    """One step of a depot charge: the SOC after it and the step's energies [J] and length [s]."""
    soc: float
    stored_J: float
    loss_J: float
    terminal_J: float
    s: float


def charge_steps(battery, soc_from: float, power_W: float, dt_s: float = DT_S):
    """The steps of the charge of ``battery`` from ``soc_from`` to its start SOC at ``power_W`` [W] at its
    terminals, less where its charge limit is lower (``ChargeStep`` each; the last one cut short so that it
    ends at the start SOC): the battery stores ``U_oc I dt`` of the ``(U_oc + R |I|) |I| dt`` its terminals take
    (eqs. 11-12). Nothing if the battery is not below its start SOC."""
    target = float(battery.soc_initial)
    current = on(bat_eq.current_A, xp_numpy)
    limits = on(bat_eq.power_limits_W, xp_numpy)
    ocv = on(bat_eq.open_circuit_V, xp_numpy)
    r = float(on(bat_eq.resistance_ohm, xp_numpy)(battery))
    soc = float(soc_from)
    while soc < target:
        p = min(power_W, float(limits(soc, dt_s, battery)[1]))
        if not p > 0.0:
            raise ValueError(f"the battery cannot be charged at SOC {soc:.4f} (its charge limit is 0)")
        i = float(current(-p, soc, battery))                        # < 0: charging
        u_oc = float(ocv(soc, battery))
        step = min(dt_s, (target - soc) * battery.capacity_J / (u_oc * -i))   # the last step ends at the target
        soc = target if step < dt_s else float(on(bat_eq.soc_after, xp_numpy)(soc, i, dt_s, battery))
        yield ChargeStep(soc, u_oc * -i * step, r * i * i * step, (u_oc - r * i) * -i * step, step)


def depot_charge(battery, soc_from: float, power_W: float, efficiency: float, dt_s: float = DT_S) -> DepotCharge:
    """The charge of ``battery`` (``sim.cases.params.BatteryParams``) from ``soc_from`` back to its start SOC at
    ``power_W`` [W] at its terminals (less where its charge limit is lower) through a charger of ``efficiency``
    [-] (module docstring, ``charge_steps``); ``NO_CHARGE`` if the battery is not below its start SOC."""
    steps = list(charge_steps(battery, soc_from, power_W, dt_s))
    if not steps:
        return NO_CHARGE
    stored, loss, terminal, t = (float(sum(x)) for x in list(zip(*steps, strict=True))[1:])
    grid = terminal / efficiency
    return DepotCharge(grid, stored, loss, grid - terminal, t)


def shift_balance(result, charge: DepotCharge) -> dict:
    """The energy balance of the run ``result`` (``sim.results.Result.energy_balance``) and its depot ``charge``
    together: the terms [kWh] with ``grid``, ``depot_charger_loss`` and ``depot_battery_loss`` added and the
    battery's internal energy net of what the charge stored, the residual [kWh] and its relative size."""
    eb = result.energy_balance()
    terms = dict(eb["terms_kWh"])
    grid, stored = charge.grid_J / J_PER_KWH, charge.stored_J / J_PER_KWH
    c_loss, b_loss = charge.charger_loss_J / J_PER_KWH, charge.battery_loss_J / J_PER_KWH
    terms.update({"grid": grid, "depot_charger_loss": c_loss, "depot_battery_loss": b_loss,
                  "battery_internal": terms["battery_internal"] - stored})
    residual = eb["residual_kWh"] + grid - c_loss - b_loss - stored
    scale = terms["fuel"] + terms["starter"] + grid + abs(terms["battery_internal"]) + terms["battery_loss"] + b_loss
    return {"terms_kWh": terms, "residual_kWh": residual,
            "relative_residual": abs(residual) / scale if scale > 0 else 0.0}


def run_keys(result, econ) -> tuple[dict, DepotCharge]:
    """A depot-charged run's keys in place of ``ems.optimal.recharge.run_keys`` (its fuel at the start SOC is its
    fuel, no recharge), with the charge's keys and the shift's relative balance residual, and the charge. The
    charger's power and efficiency are the economics file's ``[depot]`` (a ValueError if it has none)."""
    if econ.charger_W is None or econ.charger_efficiency is None:
        raise ValueError(f"depot_charge: the economics file {econ.path} has no [depot] table (charger_kW, "
                         f"charger_efficiency)")
    s = result.summary()
    charge = depot_charge(result.vehicle.battery, float(s["soc_end"]), econ.charger_W, econ.charger_efficiency)
    keys = {"fuel_soc_corrected_kg": s["fuel_kg"], "recharge_kg": 0.0, "recharge_s": 0.0, **charge.keys(),
            "shift_energy_balance_rel": shift_balance(result, charge)["relative_residual"]}
    return keys, charge


class GridCurve(NamedTuple):
    """The grid energy of a depot charge back to the start SOC from every SOC of the battery's window:
    ``grid_J[i]`` [J] from ``soc[i]`` (``grid_curve``)."""
    soc: np.ndarray
    grid_J: np.ndarray

    def at(self, soc):
        """The grid energy [J] of the charge from ``soc`` (an array; 0 at and above the start SOC)."""
        return np.interp(soc, self.soc, self.grid_J, right=0.0)


def grid_curve(battery, power_W: float, efficiency: float, dt_s: float = DT_S) -> GridCurve:
    """``depot_charge``'s grid energy from every SOC between the window's bottom and the start SOC, from one
    charge from the bottom: the charge from any SOC follows the same path (the charger's power and the
    battery's equations depend on the SOC only), so the grid energy from ``s`` is the whole charge's less what
    it drew below ``s`` (within one step of ``dt_s``: the charge from ``s`` starts at ``s``, not at a step's
    boundary)."""
    steps = list(charge_steps(battery, battery.soc_min, power_W, dt_s))
    socs = np.array([float(battery.soc_min)] + [x.soc for x in steps])
    drawn = np.concatenate([[0.0], np.cumsum([x.terminal_J for x in steps])]) / efficiency
    return GridCurve(socs, drawn[-1] - drawn)
