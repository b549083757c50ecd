"""Simulator speed: duty 5 at 0.1 s with the whole plant, median microseconds per step over repeated runs.

The first call compiles (or loads the cached compilation); it is not timed. Last line: us_per_step=<value>.
Usage: python benchmarks/sim_speed.py [--repeats N] [--vehicle FILE] [--duty FILE]
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ems.rules.conventional import Conventional  # noqa: E402
from sim.cases.duties import load_duty  # noqa: E402
from sim.cases.vehicles import load_vehicle  # noqa: E402
from sim.simulator import simulate  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--vehicle", default=str(ROOT / "cases/vehicles/hybrid744.toml"))
    ap.add_argument("--duty", default=str(ROOT / "cases/duties/duty5.toml"))
    args = ap.parse_args()
    vehicle, duty = load_vehicle(args.vehicle), load_duty(args.duty)
    t0 = time.perf_counter()
    warm = simulate(vehicle, duty, Conventional())
    print(f"first call (compile or cache load): {time.perf_counter() - t0:.2f} s, {warm.steps} steps")
    per_step = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        r = simulate(vehicle, duty, Conventional())
        per_step.append((time.perf_counter() - t) / r.steps * 1e6)
    print(f"{vehicle.name} / {duty.name}: {r.steps} steps per run, {args.repeats} runs, "
          f"min {min(per_step):.3f} / median {statistics.median(per_step):.3f} / max {max(per_step):.3f} us per step "
          "(whole simulate() call incl. logging)")
    print(f"us_per_step={statistics.median(per_step):.3f}")


if __name__ == "__main__":
    main()
