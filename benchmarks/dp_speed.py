"""DP and bound speed: duty 5 at 1 s with the default grid, median over repeated runs (goal: DP under 30 s,
the bound in a few seconds). The DP is timed without its grid tolerance (the second solve on the refined
grid, about twice the first's time), as the NLP's seed solves it. Last line: dp_s=<median> bound_s=<median>
dp_kg=<fuel> bound_kg=<bound>.
Usage: python benchmarks/dp_speed.py [--repeats N] [--duty FILE]
"""
import argparse
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ems.optimal.bound import reference_bound  # noqa: E402
from ems.optimal.demand import demand_from_run, reference_run  # noqa: E402
from ems.optimal.dp import DpOptions, solve  # noqa: E402
from sim.cases.duties import load_duty  # noqa: E402
from sim.cases.vehicles import load_vehicle  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--vehicle", default=str(ROOT / "cases/vehicles/hybrid744.toml"))
    ap.add_argument("--duty", default=str(ROOT / "cases/duties/duty5.toml"))
    args = ap.parse_args()
    vehicle = load_vehicle(args.vehicle)
    reference = reference_run(vehicle, load_duty(args.duty))
    demand = demand_from_run(reference, 1.0)
    dp_s, b_s = [], []
    for i in range(args.repeats):
        plan = solve(vehicle, demand, DpOptions(grid_tolerance=False))
        b = reference_bound(reference)
        dp_s.append(plan.solve_s)
        b_s.append(b.solve_s)
        print(f"run {i + 1}: DP {plan.solve_s:.1f} s ({plan.grid}, {plan.fuel_soc_corrected_kg:.3f} kg at the start SOC), "
              f"bound {b.solve_s:.2f} s ({b.lower_bound_kg:.3f} kg)", flush=True)
    print(f"dp_s={statistics.median(dp_s):.1f} bound_s={statistics.median(b_s):.2f} "
          f"dp_kg={plan.fuel_soc_corrected_kg:.3f} bound_kg={b.lower_bound_kg:.3f}")


if __name__ == "__main__":
    main()
