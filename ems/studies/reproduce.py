"""``ems reproduce``: the paper's study, three locomotive variants on its eight duties (section V).

Variants (Table IV): the diesel 744 with the ``conventional`` rule, the hybrid 744 with
``diesel-preferred`` and with ``battery-preferred`` (``ems.rules.hybrid``). The 24 runs go in parallel
(``ems.studies.parallel``); the report puts every run in one table, draws the paper's Figs. 29-32 and the duty-5
detail (Figs. 24, 26-28), and sets our figures beside the paper's own with a computed reason where they
differ. No parameter is calibrated to the paper's results; the report says so.
"""
from __future__ import annotations

import csv
import json
import math
import tempfile
from dataclasses import replace
from pathlib import Path

from ems.studies.parallel import Job, run_jobs
from ems.studies.study_figures import grouped_bars

VARIANTS = (("conventional", "loco744"), ("diesel-preferred", "hybrid744"), ("battery-preferred", "hybrid744"))
HYBRIDS = ("diesel-preferred", "battery-preferred")
DETAIL_DUTY = "duty5"

# The paper's own results (section V.C-D), what the study is compared with.
PAPER = {
    "duty5_duration_min": {"conventional": 85.9, "diesel-preferred": 86.1},
    "duty5_saving_pct": {"diesel-preferred": 31.0},
    "mean_saving_pct": {"diesel-preferred": 27.0, "battery-preferred": 70.0},
}
AIM_PP = 5.0  # the aim: within 5 percentage points of the paper on the two means and on duty 5

COLUMNS = ("duty", "variant", "vehicle", "completed", "fuel_l", "fuel_kg", "duration_min", "after_duty_min",
           "moving_share", "engine_on_min", "idle_min", "engine_starts", "soc_end", "saving_pct",
           "recuperated_kWh", "aux_kWh", "time_lost_s", "energy_balance_rel", "problem")


def jobs_for(cases: Path, dt_s: float, options: dict | None = None, *, variants=None, edit: str = "",
             keep_series: bool = True) -> list[Job]:
    """The study's runs: every duty with each variant (``variants``: a subset), each with its ``options``
    (variant -> strategy options) and case ``edit``; the detail duty keeps its series (``keep_series``)."""
    duties = sorted((cases / "duties").glob("duty[0-9]*.toml"), key=lambda p: int(p.stem[4:]))
    options = options or {}
    return [Job(str(cases / "vehicles" / f"{vehicle}.toml"), str(duty), variant, dt_s,
                options=dict(options.get(variant, {})), keep_series=keep_series and duty.stem == DETAIL_DUTY,
                edit=edit)
            for duty in duties for variant, vehicle in VARIANTS if variants is None or variant in variants]


def _row(summary: dict, variant: str, base_kg: float) -> dict:
    """A run's row; a run whose energy balance does not close (``ems.checks``) is not completed, with why."""
    from ems.checks import balance_problem
    s = summary
    problem = balance_problem(s)
    return {
        "duty": s["duty"], "variant": variant, "vehicle": s["vehicle"], "completed": s["completed"] and not problem,
        "problem": problem,
        "fuel_l": s["fuel_l"], "fuel_kg": s["fuel_kg"], "duration_min": s["duration_s"] / 60,
        "after_duty_min": s["after_duty_s"] / 60, "moving_share": s["moving_share"],
        "engine_on_min": s["engine_on_s"] / 60, "idle_min": s["idle_s"] / 60,
        "engine_starts": s["engine_starts"], "soc_end": s["soc_end"],
        "saving_pct": 100.0 * (1.0 - s["fuel_kg"] / base_kg) if base_kg > 0 else None,
        "recuperated_kWh": s["recuperated_kWh"], "aux_kWh": s["aux_kWh"], "time_lost_s": s["time_lost_s"],
        "energy_balance_rel": s["energy_balance_rel"],
    }


def tabulate(results: list[dict]) -> dict:
    """The study's JSON object: every run, the mean savings, the paper comparison."""
    by = {(r["summary"]["duty"], r["job"].strategy): r for r in results}
    duties = list(dict.fromkeys(r["summary"]["duty"] for r in results))
    runs = []
    for duty in duties:
        base = by[(duty, "conventional")]["summary"]["fuel_kg"]
        runs.extend(_row(by[(duty, v)]["summary"], v, base) for v, _ in VARIANTS if (duty, v) in by)
    mean = {v: sum(r["saving_pct"] for r in runs if r["variant"] == v) / max(1, sum(r["variant"] == v for r in runs))
            for v in HYBRIDS}
    return {"runs": runs, "mean_saving_pct": mean, "paper": compare_with_paper(runs, mean, by)}


def _standing_fuel_kg(series) -> float:
    import numpy as np
    dt = np.diff(series["t_s"], prepend=0.0)
    return float(np.sum(series["fuel_rate_kgps"] * dt * (series["v_mps"] == 0.0)))


def compare_with_paper(runs: list[dict], mean: dict, by: dict) -> list[dict]:
    """Our figure beside the paper's, with the difference and a sentence computed from the runs on why."""
    get = {(r["duty"], r["variant"]): r for r in runs}
    rows = []
    d5 = {v: get.get((DETAIL_DUTY, v)) for v, _ in VARIANTS}
    if not all(d5.values()):
        return rows
    series = {v: by[(DETAIL_DUTY, v)]["series"] for v, _ in VARIANTS}
    conv, dp, bp = d5["conventional"], d5["diesel-preferred"], d5["battery-preferred"]
    rows.append(_cmp("duty 5 duration, diesel 744 [min]", conv["duration_min"],
                     PAPER["duty5_duration_min"]["conventional"], None,
                     f"Our duty 5 is rebuilt from the paper's description (its Fig. 24 is not in the text): stops, "
                     f"limits and dwells are estimates (cases/duties/README.md); the diesel loses "
                     f"{conv['time_lost_s']:.0f} s to its power limits against the train control's own schedule."))
    rows.append(_cmp("duty 5 duration, diesel-preferred [min]", dp["duration_min"],
                     PAPER["duty5_duration_min"]["diesel-preferred"], None,
                     f"Our hybrid is {abs(conv['duration_min'] - dp['duration_min']):.1f} min "
                     f"{'faster' if dp['duration_min'] <= conv['duration_min'] else 'slower'} than our diesel "
                     f"(its battery adds power in the accelerations, as the paper says of the battery-preferred "
                     f"variant); the paper's is 0.2 min slower than its diesel, a difference of the same size as "
                     f"the duty's reconstruction."))
    fs_conv = _standing_fuel_kg(series["conventional"]) if series["conventional"] else math.nan
    fs_dp = _standing_fuel_kg(series["diesel-preferred"]) if series["diesel-preferred"] else math.nan
    rows.append(_cmp("duty 5 fuel saving, diesel-preferred [%]", dp["saving_pct"],
                     PAPER["duty5_saving_pct"]["diesel-preferred"], AIM_PP,
                     f"The diesel 744 burns {fs_conv:.1f} kg of its {conv['fuel_kg']:.1f} kg standing (4.5 l/h idle "
                     f"of the 970 kW engine plus {conv['aux_kWh']:.0f} kWh of aux from it at low load), the hybrid "
                     f"{fs_dp:.1f} kg of {dp['fuel_kg']:.1f} kg with the C15's estimated 2.0 l/h idle, and it "
                     f"recuperates {dp['recuperated_kWh']:.0f} kWh; the paper publishes neither the C15's idle "
                     f"consumption nor its aux loads, and these set the saving."))
    per_duty = _savings_per_duty(runs, "diesel-preferred")
    rows.append(_cmp("mean fuel saving, diesel-preferred [%]", mean["diesel-preferred"],
                     PAPER["mean_saving_pct"]["diesel-preferred"], AIM_PP,
                     f"Per duty: {per_duty}. The same reasons as for duty 5 hold on every duty: idle and aux fuel "
                     f"of the big engine is most of what the hybrid saves, and our estimates of both are lower "
                     f"for the C15 than the paper's model implies."))
    bp_energy = _savings_per_duty(runs, "battery-preferred")
    rows.append(_cmp("mean fuel saving, battery-preferred [%]", mean["battery-preferred"],
                     PAPER["mean_saving_pct"]["battery-preferred"], AIM_PP,
                     f"Per duty: {bp_energy}. Battery-preferred fuel is the recharge at maximum power and the "
                     f"cool-down after it; on duty 5 the battery gives {bp['aux_kWh']:.0f} kWh of aux (24 V grid, "
                     f"blowers, compressor; estimates) besides the traction, which the recharge must replace: our "
                     f"aux while the engine is off, not published in the paper, is the largest uncertain term. "
                     f"The rows below show what each reading and model moves."))
    return rows


def _savings_per_duty(runs, variant):
    return ", ".join(f"{r['duty']} {r['saving_pct']:.0f} %" for r in runs if r["variant"] == variant)


def _cmp(what, ours, paper, aim, why):
    diff = ours - paper
    within = None if aim is None else abs(diff) <= aim
    return {"what": what, "ours": ours, "paper": paper, "difference": diff, "within_aim": within,
            "why": why if within is not True else "Within the aim. " + why}


# ---- output ---------------------------------------------------------------------------------------
def write_outputs(table: dict, results: list[dict], out: Path, setup: str) -> list[Path]:
    """The report's files as one result (``ems.outputs.Result``: marked incomplete while written, each file
    atomically, ``complete.json`` last)."""
    from ems.outputs import Result, write_text
    result = Result(out, "ems reproduce").begin()
    written = [_write_csv(table["runs"], out / "runs.csv")]
    write_text(out / "results.json", dumps(table, indent=1))
    written.append(out / "results.json")
    written += _figures(table, results, out)
    write_text(out / "report.md", _report_md(table, setup, [p.name for p in written if p.suffix == ".png"]))
    written.append(out / "report.md")
    result.add(*written)
    result.finish()
    return written


def _write_csv(runs, path):
    from ems.outputs import atomic_path
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(runs)
    return path


def _figures(table, results, out):
    from ems.studies.plots import plot_duty, plot_run
    runs = table["runs"]
    duties = list(dict.fromkeys(r["duty"] for r in runs))

    def values(key, variants, scale=1.0):
        get = {(r["duty"], r["variant"]): r[key] for r in runs}
        return {v: [scale * get[(d, v)] for d in duties] for v in variants}

    allv = [v for v, _ in VARIANTS]
    paths = [
        grouped_bars(out / "fig29_fuel.png", duties, values("fuel_l", allv), ylabel="fuel [l]",
                     title="Fuel consumption at the end of duty (paper Fig. 29)", fmt="{:.1f}"),
        grouped_bars(out / "fig30_duration.png", duties, values("duration_min", allv), ylabel="duration [min]",
                     title="Duty duration (paper Fig. 30)"),
        grouped_bars(out / "fig31_moving.png", duties, values("moving_share", allv, 100.0),
                     ylabel="time moving [%]", title="Share of time the vehicle moves (paper Fig. 31)"),
        grouped_bars(out / "fig32_saving.png", duties, values("saving_pct", HYBRIDS), ylabel="fuel saving [%]",
                     title="Fuel saving against the diesel 744 (paper Fig. 32)",
                     reference=PAPER["mean_saving_pct"]),
    ]
    for r in results:
        if r["series"] is not None and r["job"].strategy == "diesel-preferred":
            paths.append(plot_duty(r["series"], out / f"fig24_{DETAIL_DUTY}.png",
                                   title="Duty 5, sorting coaches on a shunting yard (paper Fig. 24)"))
            paths.append(plot_run(r["series"], out / f"fig26-28_{DETAIL_DUTY}_diesel-preferred.png",
                                  title="Duty 5, hybrid diesel-preferred (paper Figs. 26-28)"))
    return paths


def _report_md(table, setup, figures) -> str:
    runs = table["runs"]
    lines = ["# The paper's study: three variants on eight duties", "",
             ("Reproduces section V of Mašek, Lenoch, Lelek (2016): the diesel 744 (`conventional`) and the hybrid "
              "744 (`diesel-preferred`, `battery-preferred`) on duties 1-8. Produced by `ems reproduce`."), "",
             setup, "",
             ("**Calibrated parameters: none.** Every parameter is the case files' value (paper, public source or "
              "estimate with its reasoning); nothing was tuned to the paper's results."), "",
             "## Every run", "",
             ("| duty | variant | fuel l | fuel kg | duration min | after duty min | moving % | engine on min | "
              "idle min | starts | end SOC % | saving % | completed |"),
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in runs:
        soc = "-" if r["soc_end"] is None else f"{100 * r['soc_end']:.1f}"
        lines.append(f"| {r['duty']} | {r['variant']} | {r['fuel_l']:.2f} | {r['fuel_kg']:.2f} | "
                     f"{r['duration_min']:.1f} | {r['after_duty_min']:.1f} | {100 * r['moving_share']:.0f} | "
                     f"{r['engine_on_min']:.1f} | {r['idle_min']:.1f} | {r['engine_starts']} | {soc} | "
                     f"{r['saving_pct']:.1f} | {'yes' if r['completed'] else 'NO'} |")
    lines += ["", "Mean fuel saving against the diesel 744: " + ", ".join(
        f"{v} **{x:.1f} %**" for v, x in table["mean_saving_pct"].items()) + ".", "",
        "## Beside the paper", "", "| quantity | ours | paper | difference | within 5 pp | why |",
        "|---|---:|---:|---:|---|---|"]
    for c in table["paper"]:
        w = "-" if c["within_aim"] is None else ("yes" if c["within_aim"] else "**no**")
        lines.append(f"| {c['what']} | {c['ours']:.1f} | {c['paper']:.1f} | {c['difference']:+.1f} | {w} | {c['why']} |")
    lines += sensitivity_md(table)
    lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    return "\n".join(lines)


FIELD = (("Toshiba HD300 hybrid shunter (JR Freight), reported fuel saving", 36.0),
         ("Alstom hybrid shunting locomotives (H3 / Prima H4), reported fuel saving", 40.0))


def sensitivity_md(table) -> list[str]:
    """The report's section on what sets the residual: a row per modelling choice (computed), our means
    beside the paper's, and field results of real hybrid shunters."""
    mean = table["mean_saving_pct"]
    lines = ["", "## What sets the savings: one row per modelling choice", "",
             ("Each row runs the study again with one choice replaced and shows how the mean savings move "
              "(`ems/studies/choices.py`; computed by this command, not typed in)."), "",
             "| choice | the study | the row instead | diesel-preferred % (change pp) | battery-preferred % (change pp) "
             "| duty 5 diesel-preferred % (change pp) |", "|---|---|---|---:|---:|---:|",
             (f"| (the study) | | | {mean['diesel-preferred']:.1f} | {mean['battery-preferred']:.1f} | "
              f"{next(r['saving_pct'] for r in table['runs'] if r['duty'] == DETAIL_DUTY and r['variant'] == 'diesel-preferred'):.1f} |")]
    for r in table.get("sensitivity", []):
        m, c = r["mean_saving_pct"], r["change_pp"]
        lines.append(f"| {r['choice']} | {r['study']} | {r['instead']}{'' if r['completed'] else ' (a run did not complete)'} | "
                     f"{m['diesel-preferred']:.1f} ({c['diesel-preferred']:+.1f}) | "
                     f"{m['battery-preferred']:.1f} ({c['battery-preferred']:+.1f}) | "
                     f"{r['duty5_diesel_preferred_saving_pct']:.1f} ({r['duty5_change_pp']:+.1f}) |")
    lines += ["", (f"The paper: diesel-preferred {PAPER['mean_saving_pct']['diesel-preferred']:.0f} %, battery-preferred "
                   f"{PAPER['mean_saving_pct']['battery-preferred']:.0f} %, duty 5 diesel-preferred "
                   f"{PAPER['duty5_saving_pct']['diesel-preferred']:.0f} %. Field results of real hybrid shunters (not the "
                   "paper's duties; for scale): " + "; ".join(f"{what} about {x:.0f} %" for what, x in FIELD) + ".")]
    return lines


def plain(x):
    """``x`` with numpy scalars as Python numbers and non-finite floats as None (valid JSON)."""
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def dumps(obj, **kw) -> str:
    return json.dumps(plain(obj), allow_nan=False, **kw)


def reproduce(cases: Path, out: Path | None, *, dt_s: float = 0.1, workers: int | None = None,
              progress: bool = True, sensitivity: bool = True) -> dict:
    """Run the study with the paper's readings (``ems.studies.choices.study_options``) and, with
    ``sensitivity``, once more per modelling choice with that choice replaced (``sensitivity_rows``); write
    the report to ``out`` (if given); return the JSON object."""
    from ems.studies.choices import (
        choices,
        physics_choices,
        study_options,
        variant_files,
    )
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    from sim.components.genset import max_dc_power_W
    cases = Path(cases)
    probe = jobs_for(cases, dt_s)
    vehicles = {}
    for job in probe:  # validate every case here, before any worker starts: a bad file is one clear line
        if job.vehicle not in vehicles:
            vehicles[job.vehicle] = load_vehicle(job.vehicle)
        load_duty(job.duty)
    hybrid = vehicles[next(j.vehicle for j in probe if j.strategy == "battery-preferred")]
    p_max = max_dc_power_W(hybrid.engine, hybrid.generator)
    options = study_options(p_max)
    jobs = jobs_for(cases, dt_s, options)
    rows = (choices(p_max) + physics_choices()) if sensitivity else []
    with tempfile.TemporaryDirectory(prefix="ems-reproduce-") as tmp:
        for i, c in enumerate(rows):
            row_jobs = jobs_for(cases, dt_s, c.options or options, variants=c.variants, edit=c.cases,
                                keep_series=False)
            if c.files:
                copies = {j.vehicle: str(variant_files(j.vehicle, tmp, c.files, f"row{i}")) for j in row_jobs}
                row_jobs = [replace(j, vehicle=copies[j.vehicle]) for j in row_jobs]
            jobs += row_jobs
        results = run_jobs(jobs, workers=workers, desc="ems reproduce", progress=progress)
    main, rest = results[:len(probe)], results[len(probe):]
    table = tabulate(main)
    table["options"] = options
    table["sensitivity"] = sensitivity_rows(table, rows, rest)
    if out is not None:
        bp = options["battery-preferred"]
        setup = (f"Step {dt_s:g} s. The paper's readings (`ems/studies/choices.py`): the hybrids charge at the "
                 f"generator set's largest power, {bp['p_charge_W'] / 1e3:.0f} kW DC (the paper's 'maximum power'); "
                 f"every engine idles {bp['cooldown_s'] / 60:.0f} min after its last load before it stops "
                 f"(`ems/rules/cooldown.py`); battery-preferred starts the engine below 50 %, charging stops at "
                 f"95 %, end SOC 95 %, no minimum on-time.")
        write_outputs(table, main, Path(out), setup)
    return table


def sensitivity_rows(table: dict, rows, results: list[dict]) -> list[dict]:
    """Per choice: both mean savings (and duty 5's diesel-preferred) with the choice replaced, and their
    change against the study [pp]. A variant the row does not run again keeps the study's fuel; savings are
    against the row's own diesel 744 where the row runs it again."""
    study = {(r["duty"], r["variant"]): r["fuel_kg"] for r in table["runs"]}
    out, k = [], 0
    for c in rows:
        n = len([1 for duty in {d for d, _ in study} for v, _ in VARIANTS if v in c.variants])
        fuel = dict(study)   # keyed by the duty file's stem: a case edit may rename the duty (``straightened``)
        fuel.update({(Path(r["job"].duty).stem, r["job"].strategy): r["summary"]["fuel_kg"] for r in results[k:k + n]})
        completed = all(r["summary"]["completed"] for r in results[k:k + n])
        k += n
        duties = sorted({d for d, _ in fuel}, key=lambda d: int(d[4:]))
        saving = {v: [100.0 * (1.0 - fuel[(d, v)] / fuel[(d, "conventional")]) for d in duties] for v in HYBRIDS}
        mean = {v: sum(x) / len(x) for v, x in saving.items()}
        d5 = saving["diesel-preferred"][duties.index(DETAIL_DUTY)] if DETAIL_DUTY in duties else math.nan
        base_d5 = next((r["saving_pct"] for r in table["runs"]
                        if r["duty"] == DETAIL_DUTY and r["variant"] == "diesel-preferred"), math.nan)
        out.append({"choice": c.name, "study": c.study, "instead": c.instead, "completed": completed,
                    "mean_saving_pct": mean,
                    "change_pp": {v: mean[v] - table["mean_saving_pct"][v] for v in HYBRIDS},
                    "duty5_diesel_preferred_saving_pct": d5,
                    "duty5_change_pp": d5 - base_d5})
    return out
