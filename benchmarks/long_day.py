"""A whole shunting day: duty 5 repeated for 24 hours (the train returning light to its siding between
rounds, ``sim.cases.duties.load_duty(..., repeat=N)``), about 870 000 steps at 0.1 s, with every strategy's time
and peak memory at several logging strides.

Memory must grow with the logged steps only: the peak traced allocation (``tracemalloc``, which numpy
reports to) is compared with the log's own size (rows x channels x 8 bytes). Each case runs once after
a warm-up run that compiles; times are medians over ``--repeats`` runs.
Last line: day_s=<median wall time, battery-preferred, log every 10th step> peak_MB=<its peak memory>
Usage: python benchmarks/long_day.py [--repeats N] [--hours H] [--strategy NAME]
"""
import argparse
import math
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main():
    from ems.registry import make_controller
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    from sim.channels import N_CHANNELS
    from sim.simulator import simulate

    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--strategy", default="battery-preferred")
    args = ap.parse_args()
    vehicle = load_vehicle(ROOT / "cases/vehicles/hybrid744.toml")
    path = ROOT / "cases/duties/duty5.toml"
    def duration_s(rounds):
        duty = load_duty(path, repeat=rounds)
        return simulate(vehicle, duty, make_controller(args.strategy, vehicle), log_every=100).summary()["duration_s"]
    first, per_round = duration_s(1), duration_s(2) - duration_s(1)  # a round after the first: with the return
    rounds = 1 + max(0, math.ceil((args.hours * 3600.0 - first) / per_round))
    day = load_duty(path, repeat=rounds)
    print(f"{day.name}: duty 5 ({first / 60:.1f} min, then {per_round / 60:.1f} min a round with the return to the "
          f"siding) x {rounds} rounds, {args.strategy}", flush=True)
    simulate(vehicle, day, make_controller(args.strategy, vehicle), log_every=100)  # warm-up (compiles)
    last = None
    for every in (1, 10, 100):
        walls, peaks = [], []
        for _ in range(args.repeats):
            tracemalloc.start()
            t0 = time.perf_counter()
            r = simulate(vehicle, day, make_controller(args.strategy, vehicle), log_every=every)
            walls.append(time.perf_counter() - t0)
            peaks.append(tracemalloc.get_traced_memory()[1] / 1e6)
            tracemalloc.stop()
            s = r.summary()
            del r
        log_mb = s["steps"] / every * N_CHANNELS * 8 / 1e6
        print(f"log every {every:>3d}: {s['steps']} steps ({s['duration_s'] / 3600:.1f} h), {statistics.median(walls):.2f} s "
              f"({1e6 * statistics.median(walls) / s['steps']:.2f} us/step), peak {statistics.median(peaks):.1f} MB "
              f"for a log of {log_mb:.1f} MB; completed {s['completed']}, fuel {s['fuel_kg']:.1f} kg, "
              f"energy balance {s['energy_balance_rel']:.1e}", flush=True)
        if every == 10:
            last = (statistics.median(walls), statistics.median(peaks))
    print(f"day_s={last[0]:.2f} peak_MB={last[1]:.1f}")


if __name__ == "__main__":
    main()
