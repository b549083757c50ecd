"""Cold start: the first `ems simulate` of a duty on a fresh install (empty compiled-code cache), then a second,
warm one on the cache the first filled; median wall-clock seconds of each over repeated pairs.

Each pair runs `python -m ems.cli simulate ... --json` twice as subprocesses of this interpreter, from an empty
temporary working folder, with ``HYBRID_SHUNTER_CACHE`` pointing at a new temporary folder (so numba compiles
everything the first time) and this checkout first on ``PYTHONPATH``. The two runs must print the same
results (their ``wall_s`` aside). Last line: cold_s=<median> warm_s=<median>.
Usage: python benchmarks/cold_start.py [--repeats N] [--vehicle FILE] [--duty FILE] [--strategy NAME]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed_run(cmd, cwd, env):
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    out = json.loads(p.stdout)
    out.pop("wall_s", None)
    return dt, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--vehicle", default=str(ROOT / "cases/vehicles/hybrid744.toml"))
    ap.add_argument("--duty", default=str(ROOT / "cases/duties/duty5.toml"))
    ap.add_argument("--strategy", default="battery-preferred")
    args = ap.parse_args()
    cmd = [sys.executable, "-m", "ems.cli", "simulate", "--vehicle", str(Path(args.vehicle).resolve()),
           "--duty", str(Path(args.duty).resolve()), "--strategy", args.strategy, "--json"]
    cold, warm = [], []
    for i in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="ems-cold-start-") as tmp:
            work = Path(tmp) / "work"
            work.mkdir()
            env = dict(os.environ, HYBRID_SHUNTER_CACHE=str(Path(tmp) / "cache"),
                       PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
            t_cold, r_cold = timed_run(cmd, work, env)
            t_warm, r_warm = timed_run(cmd, work, env)
            if r_cold != r_warm:
                sys.exit(f"cold and warm runs differ: {r_cold} against {r_warm}")
            leftovers = sorted(p.name for p in work.iterdir())
        cold.append(t_cold)
        warm.append(t_warm)
        print(f"pair {i + 1}: cold {t_cold:.2f} s, warm {t_warm:.2f} s, fuel {r_cold.get('fuel_kg')} kg"
              + (f", left in the working folder: {leftovers}" if leftovers else ""), flush=True)
    print(f"{Path(args.duty).stem}, {args.strategy}, {args.repeats} pairs: cold median {statistics.median(cold):.2f} s "
          f"(min {min(cold):.2f}), warm median {statistics.median(warm):.2f} s (min {min(warm):.2f})")
    print(f"cold_s={statistics.median(cold):.2f} warm_s={statistics.median(warm):.2f}")


if __name__ == "__main__":
    main()
