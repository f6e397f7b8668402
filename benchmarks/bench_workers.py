"""Wall time of a sweep on 1 and 2 Dask workers, side by side in one run (issue 14 §1).

    python benchmarks/bench_workers.py [--studies wrist,pendulum] [--rollouts N]

Each study is swept into a fresh folder by `usooc study NAME --workers K` for K = 1 (the serial
loop) and K = 2 (a LocalCluster of two processes, the α in two contiguous chains, each
warm-started along itself where the study warm-starts); the table gives the wall times, the
speed-up and whether the two sweeps' costs agree (to 1e-6 relative: a chain's first α is solved
cold instead of warm).
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def sweep(name, workers, rollouts, folder):
    out = Path(folder) / f"{name}_{workers}"
    command = [sys.executable, "-m", "usooc_mj.cli", "study", name, "--workers", str(workers), "--quiet",
               "--out", str(out)] + (["--rollouts", str(rollouts)] if rollouts else [])
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    wall = time.perf_counter() - start
    records = json.loads((out / "summary.json").read_text())["records"]
    return wall, {r["alpha"]: r["cost"] for r in records if r["converged"]}, len(records)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--studies", default="wrist,pendulum")
    parser.add_argument("--rollouts", type=int, help="Monte Carlo trials per α (default: each study's)")
    args = parser.parse_args()
    print("| study | α | 1 worker (s) | 2 workers (s) | speed-up | costs agree |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for name in args.studies.split(","):
            one, costs_one, n = sweep(name, 1, args.rollouts, folder)
            two, costs_two, _ = sweep(name, 2, args.rollouts, folder)
            agree = costs_one.keys() == costs_two.keys() and all(
                abs(costs_two[a] - c) <= 1e-6 * abs(c) for a, c in costs_one.items())
            print(f"| {name} | {n} | {one:.1f} | {two:.1f} | {one / two:.2f} | {agree} |", flush=True)


if __name__ == "__main__":
    main()
