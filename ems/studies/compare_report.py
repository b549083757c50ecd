"""The output of ``ems compare``: ``report.md``, the same as a self-contained ``report.html`` (figures
embedded), ``results.csv`` (one row per duty and strategy), ``results.json`` (the whole results object,
what ``--json`` prints) and the figures (``figures/``, ``ems.studies.compare_figures``).

The HTML is rendered from the Markdown by Python-Markdown (tables extension); every figure link is then
replaced by the figure's bytes as a ``data:`` URI, so the one file can be mailed or archived.
"""
from __future__ import annotations

import base64
import csv
import re
from pathlib import Path

import numpy as np

from ems import registry
from ems.outputs import Result, atomic_path, safe_name, write_text
from ems.studies import compare_figures as figs
from ems.studies.compare import ON_BASELINE
from ems.studies.reproduce import dumps

CSV_COLUMNS = ("duty", "strategy", "vehicle", "completed", "status", "fuel_kg", "fuel_l", "fuel_soc_corrected_kg",
               "optimiser_kg", "gap_bound_pct", "gap_dp_pct", "duration_min", "after_duty_min", "soc_end",
               "engine_starts", "engine_on_min", "idle_min", "time_lost_s", "energy_balance_rel",
               "replay_error_pct", "replay_error_start_soc_pct", "mpc_fallbacks", "qp_median_ms", "qp_p99_ms", "solve_s", "compute_s",
               "recharge_kg", "recharge_s", "own_bound_kg", "gap_own_bound_pct",
               "grid_tolerance_kg") + (
               # what the battery did and what the shift costs (ems.economics)
               "battery_throughput_kWh", "battery_equivalent_full_cycles", "battery_cycle_wear_share",
               "battery_max_dod", "battery_rainflow_cycles", "battery_calendar_wear_share", "battery_wear_share",
               "battery_life_years", "fuel_cost_eur", "electricity_kWh", "electricity_cost_eur", "engine_h",
               "maintenance_cost_eur", "battery_wear_cost_eur", "co2_kg", "co2_cost_eur", "cost_per_shift_eur",
               "cost_per_year_eur", "co2_per_year_kg", "fuel_per_year_kg", "shifts_per_year", "saving_per_year_eur",
               "saving_before_wear_per_year_eur", "capital_cost_eur", "simple_payback_years",
               "discounted_payback_years", "npv_eur")
FIGURES = "figures"
CSS = ("body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}"
       "table{border-collapse:collapse;margin:1em 0;font-size:0.9em}th,td{border:1px solid #bbb;padding:3px 7px}"
       "th{background:#eee}td{text-align:right}td:first-child{text-align:left}img{max-width:100%}"
       "code{background:#f4f4f4;padding:1px 3px}")


def results_object(table: dict) -> dict:
    """The JSON object: setup, every duty's rows and references, the summary (no time series)."""
    return {k: table[k] for k in ("setup", "duties", "summary", "summary_perturbed", "tuning") if k in table}


def write_outputs(table: dict, out) -> list[Path]:
    """Every file of the report into ``out`` as one result (``ems.outputs.Result``): ``INCOMPLETE`` while
    they are written, each file atomically, then ``complete.json`` listing them; the files of an earlier
    report that this one does not write (figures of other duties) are removed."""
    out = Path(out)
    result = Result(out, "ems compare").begin()
    figures = write_figures(table, out)
    write_text(out / "results.json", dumps(results_object(table), indent=1))
    write_csv(table, out / "results.csv")
    md = report_md(table, [p.relative_to(out).as_posix() for p in figures])
    write_text(out / "report.md", md)
    write_text(out / "report.html", report_html(md, out))
    written = [out / n for n in ("report.md", "report.html", "results.csv", "results.json")] + figures
    result.add(*written)
    result.finish()
    return written


def write_csv(table, path):
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        perturbed = any("perturbation" in d for d in table["duties"])   # a column only where there are such rows
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS + (("perturbation",) if perturbed else ()), extrasaction="ignore")
        w.writeheader()
        for d in table["duties"]:
            for r in d["rows"]:
                w.writerow({"duty": d["duty"], **{k: _csv_value(v) for k, v in r.items()}})
    return path


def _csv_value(v):
    if hasattr(v, "item"):
        v = v.item()
    return "" if v is None else v


def write_figures(table, out) -> list[Path]:
    from sim.cases.vehicles import load_vehicle
    folder = out / FIGURES
    paths = [figs.fuel_bars(folder / "fuel.png", table), figs.gap_bars(folder / "gap_to_bound.png", table),
             figs.ladder_figure(folder / "gap_ladder.png", table)]
    setup = table["setup"]
    hybrid, baseline = load_vehicle(setup["vehicle"]), load_vehicle(setup["baseline"])
    for d in table["duties"]:
        name = d["duty"]
        series = table["series"][name]
        file = safe_name(name)      # a duty's name is the case file's: never a path out of the folder
        if not series:
            continue
        engines = {}
        for s in series:
            eng_vehicle = baseline if s in ON_BASELINE else hybrid
            engines.setdefault(f"{eng_vehicle.name} engine", (eng_vehicle, []))[1].append(s)
        paths.append(figs.soc_overlay(folder / f"soc_{file}.png", name, series, table["plans"][name]))
        paths.append(figs.engine_points(folder / f"engine_{file}.png", name, series, engines))
        paths.append(figs.battery_points(folder / f"battery_{file}.png", name, series, hybrid.battery,
                                         setup["dt_s"]))
        if d["best_split"]:
            paths.append(figs.power_split(folder / f"split_{file}.png", name, series, d["best_split"], d["worst_split"]))
    return paths


# ---- Markdown --------------------------------------------------------------------------------------
def _f(x, digits=2, pct=False):
    if x is None:
        return "-"
    return f"{100 * x:.1f}" if pct else f"{x:.{digits}f}"


def _gap(x):
    return "-" if x is None else f"{x:+.1f}"


DUTY_HEADER = ("| strategy | vehicle | fuel kg | at start SOC kg | optimiser kg | gap to bound % | gap to DP % | "
               "gap to own bound % | duration min | end SOC % | starts | engine on min | idle min | status |")


def duty_table(d) -> list[str]:
    lines = [DUTY_HEADER, "|---|---|" + "---:|" * 11 + "---|"]
    for r in d["rows"]:
        if r["strategy"] == "bound":
            lines.append(f"| **lower bound** | {r['vehicle']} | - | **{_f(r['fuel_soc_corrected_kg'])}** | "
                         f"{_f(r['optimiser_kg'])} | 0.0 | {_gap(r['gap_dp_pct'])} | - | - | - | - | - | - | {r['status']} |")
            continue
        name = f"**{r['strategy']}**" if r["strategy"] == d["best"] else r["strategy"]
        status = "completed" if r.get("completed") else f"**{r['status']}**"
        if r.get("mpc_fallbacks"):
            status += f", {r['mpc_fallbacks']} QP fallbacks"
        if r.get("replay_error_start_soc_pct") is not None:
            status += f", replay {r['replay_error_start_soc_pct']:+.1f} % of its plan at the start SOC"
        lines.append(
            f"| {name} | {r['vehicle']} | {_f(r.get('fuel_kg'))} | {_f(r.get('fuel_soc_corrected_kg'))} | "
            f"{_f(r.get('optimiser_kg'))} | {_gap(r.get('gap_bound_pct'))} | {_gap(r.get('gap_dp_pct'))} | "
            f"{_gap(r.get('gap_own_bound_pct'))} | {_f(r.get('duration_min'), 1)} | {_f(r.get('soc_end'), pct=True)} | {r.get('engine_starts', '-')} | "
            f"{_f(r.get('engine_on_min'), 1)} | {_f(r.get('idle_min'), 1)} | {status} |")
    return lines


COST_HEADER = ("| strategy | fuel EUR | battery wear EUR | maintenance EUR | electricity EUR | CO2 EUR | "
               "cost per shift EUR | cost per year kEUR | CO2 per year t | full cycles | battery life years | "
               "saving per year kEUR | payback years | discounted payback years |")


def _k(x):
    return "-" if x is None else f"{x / 1e3:.1f}"


def cost_table(d) -> list[str]:
    """The duty's cost per shift and per year, battery life and the rebuild's payback (``ems.economics``)."""
    lines = [COST_HEADER, "|---|" + "---:|" * 13]
    for r in d["rows"]:
        if r["strategy"] == "bound" or "cost_per_shift_eur" not in r:
            continue
        payback = [("not within the service life" if r.get("capital_cost_eur") is not None else "-")
                   if r.get(k) is None else f"{r[k]:.1f}" for k in ("simple_payback_years", "discounted_payback_years")]
        lines.append(
            f"| {r['strategy']} | {_f(r['fuel_cost_eur'])} | {_f(r['battery_wear_cost_eur'])} | "
            f"{_f(r['maintenance_cost_eur'])} | {_f(r['electricity_cost_eur'])} | {_f(r['co2_cost_eur'])} | "
            f"{_f(r['cost_per_shift_eur'])} | {_k(r['cost_per_year_eur'])} | {_k(r['co2_per_year_kg'])} | "
            f"{_f(r.get('battery_equivalent_full_cycles'), 3)} | {_f(r['battery_life_years'], 1)} | "
            f"{_k(r.get('saving_per_year_eur'))} | {payback[0]} | {payback[1]} |")
    return lines


def costs_note(table) -> list[str]:
    """What the cost tables assume, from the economics file (``ems.economics``)."""
    e = table["setup"].get("economics")
    if not e:
        return []
    return [("*What it costs* (`ems/economics.py`, prices of "
             f"`{e['file']}`): a run is a shift and a year is {e['shifts_per_year']} of them. Fuel is the fuel at "
             "the start SOC; battery wear is the share of the cells' life the shift uses (cycle ageing from the "
             "rainflow count of its SOC trace, plus the calendar ageing of its share of the year; "
             "`sim/components/wear.py`) at the battery's price; maintenance is per engine hour and kW of rating; "
             "CO2 is well to wheel, priced. The saving per year is against the diesel's row, battery wear "
             f"included. The rebuild's capital, {e['rebuild_capital_eur'] / 1e3:.1f} kEUR, is the hybrid's battery, "
             f"engine and generator ({e['hybrid_components_eur'] / 1e3:.1f} kEUR) less the diesel's engine and "
             f"generator ({e['baseline_components_eur'] / 1e3:.1f} kEUR) at the file's `removed_parts_credit`; the "
             "paybacks repay it from the running saving without battery wear, buying a new battery whenever the "
             f"old one is worn out, undiscounted and at {100 * e['discount_rate']:g} % a year, within a service life "
             f"of {e['service_life_years']:g} years.")]


def ladder_table(d) -> list[str]:
    """The duty's gap ladder (``ems.studies.ladder``)."""
    lines = ["| rung | what | fuel at start SOC kg | step kg | step % | gap to bound % |", "|---|---|---:|---:|---:|---:|"]
    for r in d.get("ladder", []):
        lines.append(f"| {r['rung']} | {r['what']} | {_f(r['kg'], 3)} | {_f(r['step_kg'], 3)} | "
                     f"{_gap(r['step_pct'])} | {_gap(r['gap_bound_pct'])} |")
    return lines


def summary_table(table) -> list[str]:
    """Per strategy over the duties as planned; with perturbed duties, then per strategy over those, each
    row labelled with the perturbation (``summary_perturbed``)."""
    lines = ["| strategy | duties completed | total fuel at start SOC kg | mean gap to bound % | worst gap to bound % "
             "| mean gap to DP % | least fuel on |", "|---|---:|---:|---:|---:|---:|---|"]
    label = _perturbed_label(table)
    for key, suffix in (("summary", ""), ("summary_perturbed", f", run {label}")):
        for s, v in table.get(key, {}).items():
            lines.append(f"| {s}{suffix} | {v['duties_completed']} of {v['duties']} | "
                         f"{_f(v['total_fuel_soc_corrected_kg'])} | {_gap(v['mean_gap_bound_pct'])} | "
                         f"{_gap(v['max_gap_bound_pct'])} | {_gap(v['mean_gap_dp_pct'])} | {', '.join(v['best_on']) or '-'} |")
    return lines


def _perturbed_label(table) -> str:
    """The perturbations of the comparison's duties as run (``heavier+extra-stop``), or ""."""
    return "+".join(table.get("setup", {}).get("perturb", ()))


PERTURBED_NOTE = ("every strategy ran the duty as it really happens; the MPC at each level previewed it as "
                  "planned (the rules, `ecms` and `a-ecms` know nothing of the duty ahead anyway; `ecms`'s factor "
                  "is the planned duty's); the plans (`nlp`, `dp`) and the bound are solved on the duty as run, "
                  "the hindsight yardstick, so the gaps say what the surprise cost against a locomotive that had "
                  "known it")


def answers(table) -> list[str]:
    """The questions the tool answers, in words, from the numbers."""
    out = []
    onboard = registry.hybrid_rules() + registry.names("mpc")
    for d in table["duties"]:
        by = {r["strategy"]: r for r in d["rows"]}
        failed = [s for s, r in by.items() if not r.get("completed")]
        runs = [by[s] for s in onboard if s in by and by[s].get("completed")]
        best = min(runs, key=lambda r: r["fuel_soc_corrected_kg"]) if runs else None
        parts = [f"**{d['duty']}**:"]
        parts.append("every strategy completed the duty" if not failed else f"NOT completed by {', '.join(failed)}")
        conv = by.get("conventional")
        if conv and conv.get("completed"):
            parts.append(f"the diesel burns {conv['fuel_kg']:.2f} kg")
        if best:
            parts.append(f"the best on-board strategy is {best['strategy']} with {best['fuel_soc_corrected_kg']:.2f} kg"
                         + (f" ({best['gap_dp_pct']:+.1f} % against the DP optimum)" if best.get("gap_dp_pct") is not None else ""))
        if d["dp_kg"] is not None:
            parts.append(f"at best (DP) {d['dp_kg']:.2f} kg")
        if d["bound_kg"] is not None:
            parts.append(f"and no split of the reference run's trajectory can burn less than {d['bound_kg']:.2f} kg")
        cheapest = min((r for r in runs if r.get("cost_per_year_eur") is not None),
                       key=lambda r: r["cost_per_year_eur"], default=None)
        if cheapest and conv and conv.get("cost_per_year_eur") is not None:
            pb = cheapest.get("discounted_payback_years")
            parts.append(f"of the on-board strategies {cheapest['strategy']} costs least, "
                         f"{cheapest['cost_per_year_eur'] / 1e3:.1f} kEUR a year against the diesel's "
                         f"{conv['cost_per_year_eur'] / 1e3:.1f} kEUR (battery wear included; its battery lasts "
                         f"{_f(cheapest['battery_life_years'], 1)} years), and the rebuild pays back "
                         + ("not within the service life" if pb is None else f"in {pb:.1f} years discounted"))
        out.append("* " + parts[0] + " " + "; ".join(parts[1:]) + ".")
    return out


# the strategies in the order of what they know of the duty, with what each knows (the report's table)
INFORMATION_LEVELS = (
    ("best paper rule", ("diesel-preferred", "battery-preferred"), "its SOC and the train's state"),
    ("a-ecms", ("a-ecms",), "its SOC; its factor adapts to the SOC's deviation"),
    ("ecms", ("ecms",), "its SOC, with the duty's own equivalence factor (found offline)"),
    ("mpc-none", ("mpc-none",), "what it has seen in the last minutes"),
    ("mpc-schedule", ("mpc-schedule",), "the list of moves: distances, trains, stops, dwells"),
    ("mpc", ("mpc",), "the duty as planned, with the optimal SOC trajectory"),
    ("dp replayed", ("dp",), "the whole duty exactly, offline"),
)


def information_table(table) -> list[str]:
    """Mean and worst gap to the bound over the duties, strategy by strategy in the order of what it knows of
    the duty (``INFORMATION_LEVELS``; a paper rule's row is the better of the two on each duty); only the
    strategies that ran. With perturbed duties, the same rows over those follow, labelled with the
    perturbation."""
    lines = ["| information level | knows | duties | mean gap to bound % | worst gap to bound % |",
             "|---|---|---:|---:|---:|"]
    label = _perturbed_label(table)
    planned = [d for d in table["duties"] if not d.get("perturbation")]
    perturbed = [d for d in table["duties"] if d.get("perturbation")]
    for duties, suffix in ((planned, ""), (perturbed, f", run {label}")):
        for level, names, knows in INFORMATION_LEVELS:
            gaps = []
            for d in duties:
                by = {r["strategy"]: r for r in d["rows"]}
                g = [by[n]["gap_bound_pct"] for n in names if n in by and by[n].get("gap_bound_pct") is not None]
                if g:
                    gaps.append(min(g))
            if gaps:
                what = "the whole duty as run, offline" if suffix and level == "dp replayed" else knows
                lines.append(f"| {level}{suffix} | {what} | {len(gaps)} | {_gap(float(np.mean(gaps)))} | "
                             f"{_gap(max(gaps))} |")
        if any(d.get("bound_kg") is not None for d in duties):
            lines.append(f"| lower bound{suffix} | no split of the reference trajectory{' as run' if suffix else ''} "
                         "can burn less | - | 0.0 | 0.0 |")
    return lines


def tuning_lines(table) -> list[str]:
    """What ``--tune-on`` chose (``ems.studies.tuning``), or nothing."""
    tuned = table.get("tuning")
    if not tuned:
        return []
    duties = next(iter(tuned.values()))["tune_duties"]
    lines = ["## Tuned on other duties", "",
             (f"The strategies' free parameters were tuned on {', '.join(Path(d).stem for d in duties)} "
              "(least total fuel at the start SOC over those duties, the defaults among the candidates; "
              "`ems/studies/tuning.py`) and are judged above on the other duties only."), "",
             "| strategy | options chosen | candidates | tuning duties' fuel kg (defaults) |", "|---|---|---:|---:|"]
    for s, t in tuned.items():
        opts = ", ".join(f"{k}={v:g}" for k, v in t["options"].items()) or "the defaults"
        lines.append(f"| {s} | {opts} | {len(t['candidates'])} | {_f(t['tune_fuel_kg'], 3)} "
                     f"({_f(t['defaults_fuel_kg'], 3)}) |")
    return lines + [""]


def report_md(table, figures: list[str]) -> str:
    setup = table["setup"]
    duties = table["duties"]
    lines = ["# Every strategy against the optimum", "",
             (f"`ems compare`: the hybrid `{Path(setup['vehicle']).stem}` with the rule strategies, the MPC and the "
              f"offline optima (NLP, DP) run in the simulator, against the diesel `{Path(setup['baseline']).stem}` "
              f"(`conventional`) and the lower bound, on {len(duties)} dut{'y' if len(duties) == 1 else 'ies'}. "
              f"Plant step {setup['dt_s']:g} s, decision interval of the optimisers and control step of the MPC "
              f"{setup['step_s']:g} s; {setup['wall_s']:.0f} s of wall time."
              + (f" Every duty is also run as it really happens ({_perturbed_label(table)}, its own section and "
                 f"rows labelled so): {PERTURBED_NOTE}." if _perturbed_label(table) else "")), "",
             "## Answers", ""] + answers(table) + [
             "", "## Summary over the duties", ""] + summary_table(table) + ["",
             "Gap to the bound by information level (what the strategy knows of the duty ahead):", ""] + \
        information_table(table) + ["", *tuning_lines(table),
             *[f"![{Path(f).stem}]({f})" for f in figures[:3]], "",
             "## How to read the tables", "",
             ("Every row but the bound is a run of the simulator. *at start SOC* is the fuel with the run's SOC "
              "deficit made good by the simulator's own recharge after the run (standing, aux running, the engine "
              "at its best point until the start SOC; a surplus credited at that recharge's marginal fuel per "
              "stored kWh; `ems/optimal/recharge.py`); the gaps use it. "
              "*optimiser kg* is the NLP's or DP's own figure for its plan at the start SOC, and the gap to DP is "
              "against the DP's; the `dp` row's gap to DP is therefore its replay error. The optima and the MPC's "
              "preview are for the trajectory of the battery-preferred run; the lower bound holds for any split of "
              "it up to the duty's end at the start SOC (`ems/optimal/bound.py`; not certified: it assumes a "
              "quasi-static generator set), and every run is also measured against the bound of its own "
              "trajectory and end SOC (*gap to own bound*, its raw fuel against that bound; `own_bound_kg`, "
              "`gap_own_bound_pct` in the CSV and JSON). The gap ladder "
              "of each duty shows the fuel rung by rung, from the bound to the best rule (`ems/studies/ladder.py`). The least fuel of a duty is in bold. The method and the choices made are in "
              "`ems/studies/compare.py`."), ""] + costs_note(table)
    for d in duties:
        lines += ["", f"## {d['duty']}", ""]
        if d.get("perturbation"):
            lines += [f"Run as it really happens ({d['perturbation']}, `sim/cases/perturbations.py`): "
                      f"{PERTURBED_NOTE}.", ""]
        lines += duty_table(d) + ["", "Where the fuel goes, rung by rung:", ""]
        lines += ladder_table(d) + [""]
        costs = cost_table(d)
        if len(costs) > 2:
            lines += ["What each run costs as a shift, and the rebuild's payback against the diesel:", ""]
            lines += costs + [""]
        lines += [f"![{Path(f).stem}]({f})" for f in figures[3:] if Path(f).stem.endswith("_" + safe_name(d["duty"]))]
    return "\n".join(lines) + "\n"


def report_html(md: str, folder: Path) -> str:
    """``md`` as one self-contained HTML page: the figures embedded as data URIs."""
    import markdown
    body = markdown.markdown(md, extensions=["tables"])

    def embed(match):
        data = base64.b64encode((folder / match.group(1)).read_bytes()).decode("ascii")
        return f'src="data:image/png;base64,{data}"'
    body = re.sub(r'src="([^"]+\.png)"', embed, body)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>ems compare</title>"
            f"<style>{CSS}</style></head><body>\n{body}\n</body></html>\n")
