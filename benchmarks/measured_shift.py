"""The optimum and the bound on a measured shift the tool has not seen: a noisy speed trace made from duties
(``ems.studies.measured_trace``: noise, pauses, mass changes while standing), then the lower bound, the DP,
the NLP, the MPC and the rules on it, each run in the simulator.

Prints every figure at the start SOC (``fuel_soc_corrected_kg``: the simulator's recharge) and checks the
order bound <= DP replayed <= NLP replayed <= best rule (strictly, and with the DP's grid tolerance between
the DP and the NLP, which may beat it by that much), and that no run is below the bound of its own
trajectory. Last line: bound_kg=... dp_kg=... nlp_kg=... mpc_kg=... best_rule_kg=... order_ok=<bool> ...
Usage: python benchmarks/measured_shift.py [--duties 1,3,5,7] [--seed S] [--out DIR]
"""
import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ems.optimal.bound import reference_bound, run_bound  # noqa: E402
from ems.optimal.demand import demand_from_run, reference_run  # noqa: E402
from ems.optimal.recharge import run_keys  # noqa: E402
from ems.registry import hybrid_rules, make_controller  # noqa: E402
from ems.studies.measured_trace import shift_trace  # noqa: E402
from sim.cases.duties import load_duty  # noqa: E402
from sim.cases.vehicles import load_vehicle  # noqa: E402
from sim.simulator import simulate  # noqa: E402


def report(name, result, t0):
    s = result.summary()
    at_start = run_keys(result)["fuel_soc_corrected_kg"]
    own = run_bound(result).lower_bound_kg
    print(f"{name:18s} fuel {s['fuel_kg']:8.3f} kg, at the start SOC {at_start:8.3f} kg, own bound {own:8.3f} kg"
          f" ({'BELOW' if s['fuel_kg'] < own else 'ok'}), completed {s['completed']}, {time.perf_counter() - t0:.0f} s",
          flush=True)
    return at_start, s["fuel_kg"] >= own and s["completed"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duties", default="1,3,5,7")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default=None, help="folder for the trace (default: a temporary one)")
    args = ap.parse_args()
    from ems.mpc.controller import MpcOptions, mpc_for
    from ems.optimal.dp import solve
    from ems.optimal.nlp import optimize
    from ems.optimal.plan_follower import PlanFollower
    vehicle = load_vehicle(ROOT / "cases/vehicles/hybrid744.toml")
    duties = [load_duty(ROOT / "cases/duties" / f"duty{k}.toml") for k in args.duties.split(",")]
    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp())
    trace = load_duty(shift_trace(vehicle, duties, folder / "shift.csv", seed=args.seed))
    print(f"trace {folder / 'shift.csv'}: {trace.arrays.trace_t_s[-1] / 3600:.2f} h from duties {args.duties}")
    fig, ok = {}, True
    t0 = time.perf_counter()
    ref = reference_run(vehicle, trace)
    fig["bound"] = reference_bound(ref).lower_bound_kg
    print(f"{'bound':18s} {fig['bound']:8.3f} kg (reference trajectory, start SOC), {time.perf_counter() - t0:.0f} s")
    demand = demand_from_run(ref, 1.0)
    t0 = time.perf_counter()
    dp_plan = solve(vehicle, demand)
    replay = simulate(vehicle, trace, PlanFollower.from_plan(dp_plan, vehicle, name="dp"))
    fig["dp"], good = report("dp replayed", replay, t0)
    ok &= good
    t0 = time.perf_counter()
    plan = optimize(vehicle, demand)
    replay = simulate(vehicle, trace, PlanFollower.from_plan(plan, vehicle, name="nlp"))
    fig["nlp"], good = report("nlp replayed", replay, t0)
    ok &= good
    t0 = time.perf_counter()
    mpc = mpc_for(vehicle, trace, MpcOptions(), plan=plan)
    fig["mpc"], good = report("mpc", simulate(vehicle, trace, mpc), t0)
    ok &= good
    rules = {}
    for name in hybrid_rules():
        t0 = time.perf_counter()
        rules[name], good = report(name, simulate(vehicle, trace, make_controller(name, vehicle)), t0)
        ok &= good
    fig["best_rule"] = min(rules.values())
    tol = dp_plan.grid_tolerance_kg or 0.0
    order = fig["bound"] <= fig["dp"] <= fig["nlp"] <= fig["best_rule"]
    within = fig["bound"] <= min(fig["dp"], fig["nlp"]) and fig["dp"] <= fig["nlp"] + tol \
        and max(fig["dp"], fig["nlp"]) <= fig["best_rule"]
    print(f"order bound <= DP <= NLP <= best rule: {order}; with the DP's grid tolerance ({tol:.3f} kg): {within}; "
          f"every run at or above its own bound: {ok}")
    print(" ".join(f"{k}_kg={v:.3f}" for k, v in fig.items()) + f" dp_tolerance_kg={tol:.3f} order_ok={order and ok} "
          f"order_within_tolerance_ok={within and ok}")


if __name__ == "__main__":
    main()
