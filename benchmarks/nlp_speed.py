"""NLP speed: the fuel-optimal split of duty 5 at 1 s, cold (problem built, compiled and solved from scratch
each time), median over repeated runs. Goal: under 10 s on the 2-core machine with MUMPS.

Prints per run: build (incl. the C compilation of the NLP's functions), solve, IPOPT iterations, fuel; then
the medians. Last line: nlp_cold_s=<median build + solve> iterations=<median>.
Usage: python benchmarks/nlp_speed.py [--repeats N] [--duty FILE] [--dt S] [--no-jit]
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ems.optimal.demand import reference_demand  # noqa: E402
from ems.optimal.nlp import NlpOptions, optimize  # noqa: E402
from sim.cases.duties import load_duty  # noqa: E402
from sim.cases.vehicles import load_vehicle  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--vehicle", default=str(ROOT / "cases/vehicles/hybrid744.toml"))
    ap.add_argument("--duty", default=str(ROOT / "cases/duties/duty5.toml"))
    ap.add_argument("--dt", type=float, default=1.0)
    ap.add_argument("--no-jit", action="store_true")
    args = ap.parse_args()
    vehicle, duty = load_vehicle(args.vehicle), load_duty(args.duty)
    demand = reference_demand(vehicle, duty, args.dt)
    opts = NlpOptions(jit=False if args.no_jit else None)
    totals, iters = [], []
    for i in range(args.repeats):
        t0 = time.perf_counter()
        plan = optimize(vehicle, demand, opts)
        wall = time.perf_counter() - t0
        totals.append(wall)
        iters.append(plan.iterations)
        print(f"run {i + 1}: build {plan.build_s:.1f} s, solve {plan.solve_s:.1f} s, wall {wall:.1f} s, "
              f"{plan.iterations} iterations, fuel {plan.fuel_kg:.3f} kg ({plan.steps} intervals)", flush=True)
    print(f"nlp_cold_s={statistics.median(totals):.1f} iterations={int(statistics.median(iters))}")


if __name__ == "__main__":
    main()
