"""``ems optimize``: the fuel-optimal split of a duty (``ems.optimal.nlp``), replayed in the simulator and set
against the rule strategies on the same vehicle and duty (each ends at its start SOC, as the plan does).

The report's keys are read by users' scripts: they are kept (``fuel_relaxed_kg`` is None since the NLP has
no relaxed stage), and new ones are added beside them.
"""
from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

from ems.optimal.demand import reference_demand
from ems.optimal.nlp import NlpOptions, optimize
from ems.optimal.plan_follower import PlanFollower, replay_report
from ems.registry import hybrid_rules, make_controller
from sim.simulator import simulate

RULES = hybrid_rules()


def plan_and_replay(vehicle, duty, *, dt_s=1.0, sim_dt_s=0.1, opts: NlpOptions | None = None, log_every=1):
    """Solve the NLP for ``duty`` and replay the plan; returns (plan, replay result, report dict)."""
    t0 = time.perf_counter()
    demand = reference_demand(vehicle, duty, dt_s, sim_dt_s=sim_dt_s)
    plan = optimize(vehicle, demand, opts)
    follower = PlanFollower.from_plan(plan, vehicle, depot_charge=float(opts is not None and opts.depot is not None))
    result = simulate(vehicle, duty, follower, dt_s=sim_dt_s, log_every=log_every)
    report = {
        "fuel_kg": plan.fuel_kg, "fuel_relaxed_kg": plan.fuel_relaxed_kg, "status": plan.status,
        "iterations": plan.iterations, "solve_s": plan.solve_s, "build_s": plan.build_s, "steps": plan.steps,
        "dt_s": plan.dt_s, "soc_end": float(plan.soc[-1]), "engine_starts": plan.starts,
        "engine_on_s": float(np.sum(plan.on) * plan.dt_s),
        "stages": plan.stages, "wall_s": time.perf_counter() - t0,
        "dp_fuel_kg": plan.dp_fuel_kg, "start_cost_kg": plan.start_cost_kg, "fallback": plan.fallback,
        "dp_s": plan.stages["dp"]["solve_s"], "ipopt_s": plan.stages["ipopt"]["solve_s"],
    }
    report.update(replay_report(plan, result))
    return plan, result, report


def compare_with_rules(vehicle, duty, fuel_kg, sim_dt_s=0.1) -> dict:
    """Fuel of each rule strategy and the plan's saving against it."""
    out = {}
    for name in RULES:
        s = simulate(vehicle, duty, make_controller(name, vehicle), dt_s=sim_dt_s).summary()
        out[name] = {"fuel_kg": s["fuel_kg"], "soc_end": s["soc_end"], "completed": s["completed"],
                     "saving_pct": 100.0 * (1.0 - fuel_kg / s["fuel_kg"]) if s["fuel_kg"] > 0 else None}
    return out


def write_plan_csv(plan, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = plan.demand
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "engine_on", "P_gen_W", "P_batt_W", "P_res_W", "P_aux_W", "P_trac_W", "soc_start",
                    "fuel_rate_kgps", "v_mps"])
        for k in range(plan.steps):
            w.writerow([plan.t_s[k], int(plan.on[k]), plan.p_gen_W[k], plan.p_batt_W[k], plan.p_res_W[k],
                        plan.p_aux_W[k], d.p_trac_W[k], plan.soc[k], plan.fuel_kgps[k], d.v_mps[k]])
    return path


def plot_plan_vs_rule(plan, replay, rule, path, rule_name="battery-preferred") -> Path:
    """SOC, generator power and cumulative fuel of the plan, its replay and a rule run, over time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ems.studies.plots import save_figure
    fig = Figure(figsize=(11.0, 8.0), dpi=110)
    FigureCanvasAgg(fig)
    ax_soc, ax_p, ax_f = fig.subplots(3, 1, sharex=True)
    tp = np.arange(len(plan.soc)) * plan.dt_s / 60
    for res, label, colour in ((replay, "plan replayed", "tab:blue"), (rule, rule_name, "tab:green")):
        s = res.series
        t = s["t_s"] / 60
        ax_soc.plot(t, 100 * s["soc"], color=colour, lw=1, label=label)
        ax_p.plot(t, s["P_gen_dc_W"] / 1e3, color=colour, lw=0.8, label=label)
        ax_f.plot(t, s["fuel_kg"], color=colour, lw=1.2, label=f"{label}: {s['fuel_kg'][-1]:.2f} kg")
    ax_soc.plot(tp, 100 * plan.soc, "k--", lw=1, label="plan (NLP)")
    ax_f.plot(tp[1:], np.cumsum(plan.fuel_kgps) * plan.dt_s, "k--", lw=1, label=f"plan: {plan.fuel_kg:.2f} kg")
    ax_soc.set_ylabel("SOC [%]")
    ax_p.set_ylabel("generator set DC power [kW]")
    ax_f.set_ylabel("fuel [kg]")
    ax_f.set_xlabel("time [min]")
    ax_soc.set_title("fuel-optimal plan against the battery-preferred rule")
    for ax in (ax_soc, ax_p, ax_f):
        ax.grid(True, alpha=0.4)
        ax.legend(fontsize=8, loc="best")
    return save_figure(fig, path)
