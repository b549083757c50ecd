"""What the public API (``ems.api``) returns: results as data.

Each result keeps the dict that the matching ``ems`` command prints with ``--json`` (``to_dict()``: the same
keys and figures, so a script and the command line agree), gives its main figures as attributes with
units in their names (``fuel_kg``, ``fuel_soc_corrected_kg``), and its tables or time series as pandas
DataFrames (``to_pandas()``; pandas is the optional ``pandas`` extra, ``sim.frames``):

* ``Run``: one simulated run (``ems.simulate``, ``ems.run_mpc``): the simulator's ``sim.results.Result``,
  its typed summary (``sim.results.RunSummary``) and its fuel at the start SOC (``ems.optimal.recharge``);
* ``Optimum``: an optimal plan (``ems.optimize``, NLP or DP) with its replay in the simulator (a ``Run``);
* ``LowerBound``: the lower bound (``ems.lower_bound``, ``ems.own_bound``);
* ``Comparison``, ``Reproduction``, ``Sweep``: the tables of ``ems compare``, ``ems reproduce`` and
  ``ems sweep``.
"""
from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np

from sim.frames import frame, require_pandas


class Run:
    """One simulated run: a strategy driving a vehicle through a duty.

    Attributes
    ----------
    result : sim.results.Result
        The simulator's result: the logged channels (``result.series``), the end state, the energy accounts.
    summary : sim.results.RunSummary
        The run's summary as a typed record (fuel [kg], duration [s], end SOC [1], ...).
    fuel_kg : float
        Fuel burnt in the run [kg].
    fuel_soc_corrected_kg : float
        The fuel once the simulator's recharge has brought the battery back to its start SOC [kg]
        (``ems.optimal.recharge``; ``fuel_kg`` for a vehicle without a battery). Every comparison of
        strategies uses it, since they end at different SOCs.
    recharge_kg, recharge_s : float or None
        That recharge's fuel [kg] and duration [s] (< 0: the credit of a surplus); None without a battery.
    mpc : dict or None
        The MPC's figures (QPs solved, fallbacks, QP times [ms]); None for another strategy.
    plan : dict or None
        For a replayed plan (``simulate(..., "nlp")``): the plan's report (``ems optimize --json``'s keys).
    warnings : list of str
        Figures the run's reader must know about (an optimiser more than 1 % from its replay).
    """

    def __init__(self, result, *, mpc: dict | None = None, plan: dict | None = None, warnings=(), economics=None):
        self.result = result
        self.mpc = mpc
        self.plan = plan
        self.warnings = list(warnings)
        self.economics = economics

    @property
    def controller_keys(self) -> dict:
        """What the strategy reports of its own (``ems.registry.controller_keys``: ``ecms``'s equivalence factor)."""
        from ems.registry import controller_keys
        return controller_keys(self.controller)

    def with_economics(self, economics) -> "Run":
        """The same run priced at ``economics`` (``sim.cases.economics.load_economics``): its ``costs`` and, for
        a depot-charged hybrid rule (``depot_charge=1``), the depot's charge in place of the recharge."""
        return Run(self.result, mpc=self.mpc, plan=self.plan, warnings=self.warnings, economics=economics)

    @property
    def depot_charged(self) -> bool:
        """The depot charges the battery from the grid after the shift (the rule's ``depot_charge``)."""
        return bool(getattr(self.controller, "depot_charge", 0))

    def __repr__(self):
        s = self.summary
        return (f"<Run {s.strategy} of {s.vehicle} on {s.duty}: {'completed' if s.completed else 'NOT completed'}, "
                f"{s.fuel_kg:.3f} kg>")

    @property
    def vehicle(self):
        """The vehicle (``sim.cases.params.Vehicle``)."""
        return self.result.vehicle

    @property
    def duty(self):
        """The duty as run (``sim.cases.duties.Duty``)."""
        return self.result.duty

    @property
    def controller(self):
        """The strategy's controller."""
        return self.result.controller

    @property
    def completed(self) -> bool:
        """The duty was done (and a trace followed)."""
        return self.result.completed

    @cached_property
    def summary(self):
        return self.result.run_summary()

    @property
    def fuel_kg(self) -> float:
        return self.summary.fuel_kg

    @cached_property
    def recharge(self):
        """The recharge to the start SOC (``ems.optimal.recharge.Recharge``), None without a battery."""
        from ems.optimal.recharge import after_run
        return after_run(self.result) if self.vehicle.battery.present else None

    @cached_property
    def depot(self):
        """The depot's grid charge after a depot-charged shift (``ems.depot.DepotCharge``), else None; needs
        ``economics`` (the charger's power and efficiency)."""
        return self._depot_keys[1] if self._depot_keys else None

    @cached_property
    def _depot_keys(self):
        if not (self.depot_charged and self.economics is not None):
            return None
        from ems.depot import run_keys as depot_keys
        return depot_keys(self.result, self.economics)

    @cached_property
    def _at_start(self) -> dict | None:
        if self._depot_keys:
            return self._depot_keys[0]
        return self.recharge.keys(self.fuel_kg) if self.recharge is not None else None

    @cached_property
    def costs(self) -> dict | None:
        """The run's battery wear (``ems.economics.result_wear_keys``, its SOC trace closed by its recharge or
        its depot charge) and its cost keys as one shift at ``economics``' prices (``ems.economics.shift_costs``:
        EUR, kg of CO2, years of battery life); None without ``economics``."""
        if self.economics is None:
            return None
        from ems.economics import result_wear_keys, row_use, shift_costs
        close_s = self.depot.s if self.depot else (self.recharge_s or 0.0)
        keys = result_wear_keys(self.result, close_s)
        row = {**self.result.summary(), **(self._at_start or {}), **keys}
        keys.update(shift_costs(row_use(row), self.vehicle, self.economics))
        return keys

    @property
    def fuel_soc_corrected_kg(self) -> float:
        return self._at_start["fuel_soc_corrected_kg"] if self._at_start else self.fuel_kg

    @property
    def recharge_kg(self) -> float | None:
        return self._at_start["recharge_kg"] if self._at_start else None

    @property
    def recharge_s(self) -> float | None:
        return self._at_start["recharge_s"] if self._at_start else None

    @property
    def problem(self) -> str | None:
        """Why the run's figures cannot be reported (its energy balance does not close, ``ems.checks``), or
        None."""
        from ems.checks import balance_problem
        return balance_problem(self.result.summary())

    def energy_balance(self) -> dict:
        """Every energy account [kWh], the residual [kWh] and the relative residual [1]."""
        return self.result.energy_balance()

    def to_dict(self) -> dict:
        """The object ``ems simulate --json`` prints: the summary's keys, the fuel at the start SOC (with a
        battery), the plan's report under ``plan`` (a replayed plan), the MPC's figures, the keys a
        controller reports of its own (its ``report_keys()``, if it has one) and ``warnings``."""
        out = self.result.summary()
        if self._at_start:
            out.update(self._at_start)
        if self.plan is not None:
            out["plan"] = {k: v for k, v in self.plan.items() if k != "stages"}
        if self.mpc is not None:
            out.update(self.mpc)
            out.update(self._at_start or {})
        out.update(self.controller_keys)
        if self.costs is not None:
            out.update(self.costs)
        out["warnings"] = list(self.warnings)
        return out

    def to_pandas(self):
        """The time series as a DataFrame, a column per channel with its unit in its name (``t_s``, ``v_mps``,
        ``P_gen_dc_W``, ``soc``, ...; ``DataFrame.attrs["units"]``). Needs pandas."""
        return self.result.to_pandas()

    def to_csv(self, path) -> Path:
        """The time series as CSV (what ``ems simulate --out`` writes)."""
        return self.result.to_csv(path)

    def write_figures(self, out, stem: str | None = None) -> list:
        """The run's figures (``ems.studies.plots``: the duty over distance, the run over time) into the
        folder ``out`` as ``<stem>_duty.png`` and ``<stem>_run.png``."""
        from ems.outputs import stem as safe_stem
        from ems.studies.plots import write_figures
        s = self.summary
        return write_figures(self.result.series, Path(out), stem or safe_stem(s.vehicle, s.duty, s.strategy))


def _plan_rows(plan):
    d = plan.demand
    return {"t_s": plan.t_s, "engine_on": plan.on.astype(int), "P_gen_W": plan.p_gen_W, "P_batt_W": plan.p_batt_W,
            "P_res_W": plan.p_res_W, "P_aux_W": plan.p_aux_W, "P_trac_W": d.p_trac_W, "soc_start": plan.soc[:-1],
            "fuel_rate_kgps": plan.fuel_kgps, "v_mps": d.v_mps}


class Optimum:
    """The fuel-optimal split of a duty known in advance, and its replay in the simulator.

    Attributes
    ----------
    method : str
        ``"nlp"`` (the DP-seeded NLP, ``ems.optimal.nlp``) or ``"dp"`` (dynamic programming, ``ems.optimal.dp``).
    plan : ems.optimal.nlp.Plan or ems.optimal.dp.DpPlan
        The plan, interval by interval: engine on/off, generator set and battery powers [W], SOC [1].
    replay : Run
        The plan run by the plan follower in the simulator at the plant step.
    fuel_kg : float
        The optimiser's own figure [kg] (the NLP ends at its start SOC; the DP within a grid step of it).
    fuel_soc_corrected_kg : float
        The optimiser's figure at the start SOC [kg] (the ``optimiser_kg`` of ``ems compare``).
    replay_fuel_kg : float
        What the replay burns [kg]; ``replay.fuel_soc_corrected_kg`` at the start SOC.
    replay_error_pct : float
        The replay's fuel against the plan's [%].
    warnings : list of str
        A replay more than 1 % from its plan (the replayed figure is what the locomotive burns).
    """

    def __init__(self, method: str, plan, replay: Run, report: dict, fuel_soc_corrected_kg: float):
        self.method = method
        self.plan = plan
        self.replay = replay
        self._report = report
        self.fuel_soc_corrected_kg = float(fuel_soc_corrected_kg)

    def __repr__(self):
        return (f"<Optimum {self.method}: plan {self.fuel_kg:.3f} kg, replayed {self.replay_fuel_kg:.3f} kg "
                f"({self._report['replay_error_pct']:+.2f} %)>")

    @property
    def fuel_kg(self) -> float:
        return float(self.plan.fuel_kg)

    @property
    def replay_fuel_kg(self) -> float:
        return float(self._report["replay_fuel_kg"])

    @property
    def replay_error_pct(self) -> float:
        """The replay's fuel against the plan's [%] (the plan follower's tracking)."""
        return float(self._report["replay_error_pct"])

    @property
    def warnings(self) -> list:
        return list(self._report.get("warnings", []))

    def to_dict(self) -> dict:
        """The object ``ems optimize --method nlp|dp --json`` prints."""
        return dict(self._report)

    def with_economics(self, economics) -> "Optimum":
        """The same optimum with its replay priced at ``economics`` (``Run.with_economics``): the replay's cost
        keys (EUR per shift and year, battery wear by the rainflow count, CO2) added to ``to_dict()``."""
        replay = self.replay.with_economics(economics)
        report = dict(self._report)
        report.update(replay.costs or {})
        if replay.depot is not None:   # the replay's depot charge and its shift balance (``ems.depot``)
            report.update({k: v for k, v in replay.to_dict().items()
                           if k.startswith("depot_") or k == "shift_energy_balance_rel"})
            planned = report.get("plan_depot_grid_kWh")
            if planned:   # the replay's grid energy against the plan's: the part of the shift the grid pays
                report["replay_depot_grid_error_pct"] = 100.0 * (report["depot_grid_kWh"] / planned - 1.0)
        return Optimum(self.method, self.plan, replay, report, self.fuel_soc_corrected_kg)

    def calibrated_wear_scale(self) -> float:
        """The wear proxy's scale that this optimum's replay gives (``ems.optimal.objective``): its rainflow
        cycle wear over the proxy's figure of its plan (needs ``with_economics``' keys)."""
        from ems.optimal.objective import calibrated_wear_scale
        return calibrated_wear_scale(self.plan.soc, self.plan.dt_s, self._report.get("battery_cycle_wear_share"),
                                     self.replay.vehicle)

    def against(self, fuel_optimum: "Optimum") -> "Optimum":
        """This (cost) optimum with the fuel optimum of the same duty beside it: ``fuel_optimum`` (its fuel,
        replay and cost keys) and ``cost_saving_per_shift_eur`` (its replayed cost per shift less this one's)."""
        other = fuel_optimum.to_dict()
        keys = ("fuel_kg", "replay_fuel_kg", "cost_per_shift_eur", "cost_per_year_eur", "battery_cycle_wear_share",
                "battery_life_years", "battery_throughput_kWh", "engine_h", "objective_kg", "plan_wear_share_proxy")
        report = dict(self._report)
        report["fuel_optimum"] = {k: other.get(k) for k in keys}
        report["fuel_optimum"]["replay_fuel_soc_corrected_kg"] = fuel_optimum.replay.fuel_soc_corrected_kg
        mine, theirs = report.get("cost_per_shift_eur"), other.get("cost_per_shift_eur")
        report["cost_saving_per_shift_eur"] = None if mine is None or theirs is None else theirs - mine
        return Optimum(self.method, self.plan, self.replay, report, self.fuel_soc_corrected_kg)

    def write(self, out, stem: str | None = None) -> list:
        """The plan and its figures into the folder ``out`` (what ``ems optimize --out`` writes):
        ``<stem>_plan.csv`` (a row per interval), ``<stem>_vs_battery-preferred.png`` (SOC, generator set
        power and fuel of the plan, its replay and the battery-preferred rule, which is run for it) and the
        replay's figures (``<stem>_replay_duty.png``, ``<stem>_replay_run.png``)."""
        from ems.optimal.optimize import plot_plan_vs_rule, write_plan_csv
        from ems.outputs import atomic_path
        from ems.outputs import stem as safe_stem
        from ems.registry import make_controller
        from sim.simulator import simulate
        out = Path(out)
        vehicle, duty = self.replay.vehicle, self.replay.duty
        name = stem or safe_stem(vehicle.name, duty.name, self.method)   # the case files' names, made safe
        with atomic_path(out / f"{name}_plan.csv") as tmp:
            write_plan_csv(self.plan, tmp)
        rule = simulate(vehicle, duty, make_controller("battery-preferred", vehicle), dt_s=self.replay.result.dt_s)
        written = [out / f"{name}_plan.csv",
                   plot_plan_vs_rule(self.plan, self.replay.result, rule, out / f"{name}_vs_battery-preferred.png")]
        return written + list(self.replay.write_figures(out, f"{name}_replay"))

    def to_pandas(self):
        """The plan as a DataFrame, one row per decision interval (the columns of ``ems optimize --out``'s
        plan CSV: ``t_s``, ``engine_on``, ``P_gen_W``, ``P_batt_W``, ``soc_start``, ``fuel_rate_kgps``, ...)."""
        cols = _plan_rows(self.plan)
        pd = require_pandas("Optimum.to_pandas()")
        df = pd.DataFrame({k: np.asarray(v) for k, v in cols.items()})
        from sim.units import unit_of
        df.attrs["units"] = {c: unit_of(c) for c in df.columns}
        return df


class WearFront:
    """The trade-off between fuel and battery life on one duty (``ems.api.wear_front``,
    ``ems.studies.wear_front``).

    Attributes
    ----------
    rows : list of dict
        The fuel optimum first, then a row per wear weight: ``replay_fuel_soc_corrected_kg`` [kg],
        ``battery_cycle_wear_share`` [1] (rainflow count of the replay), ``battery_life_years`` [years],
        ``cost_per_shift_eur`` [EUR], ``dominated`` (bool), ...
    """

    def __init__(self, front: dict):
        self._front = front

    def __repr__(self):
        return f"<WearFront {self._front['duty']}: {len(self.rows)} points ({self._front['method']})>"

    @property
    def rows(self) -> list:
        return self._front["rows"]

    def to_dict(self) -> dict:
        """The object ``ems optimize --wear-front ... --json`` prints."""
        return dict(self._front)

    def to_pandas(self):
        """A row per point, the units in the column names and in ``attrs["units"]``. Needs pandas."""
        pd = require_pandas("WearFront.to_pandas()")
        df = pd.DataFrame(self.rows)
        from sim.units import unit_of
        df.attrs["units"] = {c: unit_of(c) for c in df.columns}
        return df

    def write(self, out, stem: str | None = None) -> list:
        """The front's figure into the folder ``out``: ``<stem>_wear_front.png``."""
        from ems.outputs import stem as safe_stem
        from ems.studies.wear_front import plot
        name = stem or safe_stem(self._front["vehicle"], self._front["duty"], self._front["method"])
        return [plot(self._front, Path(out) / f"{name}_wear_front.png")]


class LowerBound:
    """The least fuel any engine/battery split of a run's trajectory can burn and end at a given SOC
    (``ems.optimal.bound``; a Lagrangian dual over every plant step, not certified: see ``not_proved``).

    Attributes
    ----------
    fuel_kg : float
        The bound [kg].
    bound : ems.optimal.bound.Bound
        Its status, solve time [s], the price of stored energy [kg/kWh], the trajectory it bounds.
    """

    def __init__(self, bound, report: dict):
        self.bound = bound
        self._report = report

    def __repr__(self):
        return f"<LowerBound {self.fuel_kg:.3f} kg ({self.bound.status}): {self.bound.trajectory}>"

    @property
    def fuel_kg(self) -> float:
        return float(self.bound.lower_bound_kg)

    @property
    def certified(self) -> bool:
        return bool(self.bound.certified)

    @property
    def not_proved(self) -> list:
        return list(self.bound.not_proved)

    def to_dict(self) -> dict:
        """The object ``ems optimize --method bound --json`` prints."""
        return dict(self._report)


class Comparison:
    """Every strategy against the optimum, duty by duty (``ems compare``).

    Attributes
    ----------
    table : dict
        The whole comparison: per duty its rows (one per strategy: fuel [kg], fuel at the start SOC [kg],
        gaps to the bound and to the DP [%], duration [min], end SOC [1], ...), the bound and DP figures,
        the gap ladder; the series and plans the figures draw; the summary over duties.
    """

    def __init__(self, table: dict):
        self.table = table

    def __repr__(self):
        return f"<Comparison of {len(self.table['duties'])} duties x {len(self.table['setup']['strategies'])} strategies>"

    def to_dict(self) -> dict:
        """The object ``ems compare --json`` prints (``results.json``): setup, duties, summary."""
        from ems.studies.compare_report import results_object
        return results_object(self.table)

    @property
    def summary(self) -> dict:
        """Per strategy over the duties: total fuel at the start SOC [kg], mean and worst gap to the bound
        and to the DP [%]."""
        return self.table["summary"]

    @property
    def incomplete(self) -> list:
        """``duty/strategy`` of every run that did not complete."""
        return [f"{d['duty']}/{r['strategy']}" for d in self.table["duties"] for r in d["rows"] if not r.get("completed")]

    def rows(self) -> list:
        """Every row, duty by duty, each with its ``duty``."""
        return [{"duty": d["duty"], **r} for d in self.table["duties"] for r in d["rows"]]

    def fuel_soc_corrected_kg(self, strategy: str, duty: str | None = None) -> float | None:
        """The fuel at the start SOC [kg] of ``strategy`` on ``duty`` (a duty's name; default the first)."""
        d = self.table["duties"][0] if duty is None else next(x for x in self.table["duties"] if x["duty"] == duty)
        return next((r.get("fuel_soc_corrected_kg") for r in d["rows"] if r["strategy"] == strategy), None)

    def to_pandas(self):
        """One row per duty and strategy: the columns of ``results.csv`` first (``fuel_kg``,
        ``fuel_soc_corrected_kg``, ``gap_bound_pct``, ``duration_min``, ...), then any other key of a row."""
        from ems.studies.compare_report import CSV_COLUMNS
        rows = self.rows()
        columns = list(dict.fromkeys([*CSV_COLUMNS, *(k for r in rows for k in r)]))
        return frame(rows, columns, what="Comparison.to_pandas()")

    def write(self, out) -> list:
        """The report into ``out`` (what ``ems compare --out`` writes): ``report.md``, ``report.html``,
        ``results.csv``, ``results.json``, ``figures/``."""
        from ems.studies.compare_report import write_outputs
        return write_outputs(self.table, Path(out))


class Reproduction:
    """The paper's study (``ems reproduce``): three variants on the eight duties beside the paper's figures.

    Attributes
    ----------
    table : dict
        The object ``ems reproduce --json`` prints: ``runs`` (fuel [kg], duration [s], saving [%] per duty and
        variant), ``mean_saving_pct``, ``paper`` (our figures against the paper's), ``sensitivity``.
    """

    def __init__(self, table: dict):
        self.table = table

    def __repr__(self):
        return f"<Reproduction: {len(self.table['runs'])} runs, {len(self.table['sensitivity'])} sensitivity rows>"

    def to_dict(self) -> dict:
        return self.table

    @property
    def incomplete(self) -> list:
        return [f"{r['duty']}/{r['variant']}" for r in self.table["runs"] if not r["completed"]]

    def to_pandas(self):
        """The runs, one row per duty and variant (``runs.csv``'s columns)."""
        return frame(self.table["runs"], what="Reproduction.to_pandas()")

    def paper_to_pandas(self):
        """Our figures beside the paper's, one row per figure (``what``, ``ours``, ``paper``, ``within_aim``)."""
        return frame(self.table["paper"], what="Reproduction.paper_to_pandas()")


class Sweep:
    """A sizing study (``ems sweep``): every scenario of the ``sets`` axes on every duty and strategy.

    Attributes
    ----------
    result : dict
        The object ``ems sweep --json`` prints: ``rows`` (one per scenario, duty and strategy: fuel [kg], fuel
        at the start SOC [kg], installed battery energy [kWh], mass [t], gap to the bound [%], ...), the
        counts of runs made and resumed, the figures written; with ``objective="cost"`` the rows' cost keys
        [EUR] and ``cost_of_ownership`` (per scenario and strategy: capital [EUR], its annuity, running cost
        and cost of ownership [EUR/year], battery life [years]), ``cost_optimal`` (per strategy) and ``pareto``.
    """

    def __init__(self, result: dict):
        self.result = result

    def __repr__(self):
        return f"<Sweep of {self.result['scenarios']} scenarios: {len(self.result['rows'])} rows in {self.result['out']}>"

    def to_dict(self) -> dict:
        return self.result

    @property
    def rows(self) -> list:
        return self.result["rows"]

    @property
    def failed(self) -> list:
        return [r for r in self.rows if not r.get("completed")]

    def totals(self) -> list:
        """Per scenario and strategy, over the duties: fuel [kg], gap to the bound [%], mass [t]."""
        from ems.studies.sweep import totals
        return totals(self.rows)

    def to_pandas(self):
        """The rows (``results.csv``'s columns; with the cost objective their cost keys too) as a DataFrame."""
        return frame(self.rows, what="Sweep.to_pandas()")

    @property
    def cost_optimal(self) -> list:
        """Per strategy, the scenario of least cost of ownership per year (``objective="cost"``; else empty)."""
        return self.result.get("cost_optimal", [])

    def ownership_to_pandas(self):
        """The cost of ownership per scenario and strategy [EUR, EUR/year] as a DataFrame (``objective="cost"``)."""
        if "cost_of_ownership" not in self.result:
            raise ValueError("Sweep.ownership_to_pandas(): the sweep was not run with objective='cost'")
        return frame(self.result["cost_of_ownership"], what="Sweep.ownership_to_pandas()")
