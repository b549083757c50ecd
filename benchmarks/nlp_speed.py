"""NLP speed: the fuel-optimal split of duty 5 at 1 s, cold (the DP that gives the engine sequence solved, the
NLP built, compiled and solved from scratch each time), median over repeated runs. Goal: under 10 s in
total on the 2-core machine with MUMPS.

The C compiler runs in a child process while the DP solves (``ems.optimal.jit``), so the total is less
than the sum of its parts. Prints per run: the DP, the build (formulation and code generation), the wait
for the compiler after the DP, the IPOPT solve, the wall time of the whole, iterations and fuel; then the
medians. Last line: nlp_cold_s=<median wall> iterations=<median> dp_s=<median> ipopt_s=<median>.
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
    walls, iters, dps, ipopts = [], [], [], []
    for i in range(args.repeats):
        t0 = time.perf_counter()
        plan = optimize(vehicle, demand, opts)
        wall = time.perf_counter() - t0
        dp_s, ipopt = plan.stages["dp"]["solve_s"], plan.stages["ipopt"]
        walls.append(wall)
        iters.append(plan.iterations)
        dps.append(dp_s)
        ipopts.append(ipopt["solve_s"])
        print(f"run {i + 1}: DP {dp_s:.1f} s, build {plan.build_s:.1f} s, compiler wait "
              f"{ipopt.get('compile_wait_s', 0.0):.1f} s, IPOPT {ipopt['solve_s']:.1f} s, total {wall:.1f} s; "
              f"{plan.iterations} iterations, {plan.status}, fuel {plan.fuel_kg:.3f} kg (DP {plan.dp_fuel_kg:.3f} kg, "
              f"{plan.steps} intervals)", flush=True)
    print(f"medians: DP {statistics.median(dps):.1f} s, IPOPT {statistics.median(ipopts):.1f} s, "
          f"total {statistics.median(walls):.1f} s")
    print(f"nlp_cold_s={statistics.median(walls):.1f} iterations={int(statistics.median(iters))} "
          f"dp_s={statistics.median(dps):.1f} ipopt_s={statistics.median(ipopts):.1f}")


if __name__ == "__main__":
    main()
