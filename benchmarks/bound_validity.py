"""The lower bound against a search over strategies' options: every run must burn at least the bound of
its own trajectory and end SOC (``ems.optimal.bound.run_bound``).

Runs the two hybrid rules with random options (start/stop SOCs, charging power, minimum on-time, idle
shutdown, end SOC) on every shipped duty, and the MPC with a few option sets (block, horizon, tracking) on
some of them; prints each run's fuel, its bound and the margin, then the least margin and how many runs
fell below their bound (must be 0). The MPC's terminal reference is the NLP plan of the duty.
Last line: runs=<n> below=<count> least_margin_pct=<value> median_margin_pct=<value>.
Usage: python benchmarks/bound_validity.py [--rule-runs N] [--mpc-duties duty1,duty5] [--seed S]
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ems.optimal.bound import run_bound  # noqa: E402
from ems.registry import make_controller  # noqa: E402
from sim.cases.duties import load_duty  # noqa: E402
from sim.cases.vehicles import load_vehicle  # noqa: E402
from sim.simulator import simulate  # noqa: E402

MPC_OPTIONS = ({"block_s": 10.0}, {"block_s": 30.0}, {"block_s": 60.0, "horizon_s": 240.0},
               {"block_s": 20.0, "tracking_pp": 3.0})


def rule_options(rng, name, vehicle):
    """Random but sensible options of a hybrid rule."""
    o = {"soc_end": float(rng.choice([0.7, 0.8, 0.9, 0.95])), "min_on_s": float(rng.choice([0.0, 60.0, 300.0])),
         "p_charge_W": float(rng.uniform(0.3, 1.0) * 350e3)}
    o["soc_stop"] = float(max(o["soc_end"], rng.choice([0.9, 0.95, 0.98])))
    if name == "battery-preferred":
        o["soc_start"] = float(rng.uniform(0.5, o["soc_stop"] - 0.02))
    else:
        o["idle_shutdown_s"] = float(rng.choice([60.0, 300.0, 900.0]))
    return o


def check(vehicle, duty, controller, label, margins):
    r = simulate(vehicle, duty, controller)
    if not r.completed:
        print(f"{label}: did not complete ({r.summary()['status']}), skipped", flush=True)
        return
    b = run_bound(r)
    fuel = r.summary()["fuel_kg"]
    margin = 100.0 * (fuel - b.lower_bound_kg) / max(b.lower_bound_kg, 1e-9) if b.lower_bound_kg > 0 else None
    margins.append((label, fuel, b.lower_bound_kg, margin))
    print(f"{label}: fuel {fuel:.3f} kg, bound {b.lower_bound_kg:.3f} kg"
          f"{'' if margin is None else f', margin {margin:+.2f} %'}{'  BELOW' if fuel < b.lower_bound_kg else ''}",
          flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rule-runs", type=int, default=12, help="random option sets per rule and duty")
    ap.add_argument("--mpc-duties", default="duty1,duty5,duty8")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    vehicle = load_vehicle(ROOT / "cases/vehicles/hybrid744.toml")
    margins = []
    t0 = time.perf_counter()
    for path in sorted((ROOT / "cases/duties").glob("duty*.toml")):
        duty = load_duty(path)
        for name in ("battery-preferred", "diesel-preferred"):
            for _ in range(args.rule_runs // 2):
                o = rule_options(rng, name, vehicle)
                check(vehicle, duty, make_controller(name, vehicle, **o), f"{duty.name} {name} {o}", margins)
    from ems.mpc.controller import MpcOptions, mpc_for
    for stem in filter(None, args.mpc_duties.split(",")):
        duty = load_duty(ROOT / "cases/duties" / f"{stem}.toml")
        for o in MPC_OPTIONS:
            check(vehicle, duty, mpc_for(vehicle, duty, MpcOptions(**o)), f"{duty.name} mpc {o}", margins)
    below = sum(1 for _, f, b, _ in margins if f < b)
    pct = [m for *_, m in margins if m is not None]
    print(f"{len(margins)} runs in {time.perf_counter() - t0:.0f} s; below their bound: {below}")
    print(f"runs={len(margins)} below={below} least_margin_pct={min(pct):.2f} "
          f"median_margin_pct={statistics.median(pct):.2f}")


if __name__ == "__main__":
    main()
