"""Per-study timings: solve time and Ipopt iterations per α, and the sweep's total wall time.

    python benchmarks/bench_studies.py [STUDY ...] [--results results] [--run] [--nodes N] [--alpha …]

For each study (default: every study) prints one row per α of its sweep in RESULTS/STUDY: the
solver status, iterations, solve seconds and the α's wall seconds (solve, Monte Carlo replay and
measures), then the sweep's total (the sum over α, so a sweep finished over several resumed runs
still counts every α once). --run first runs the sweep there with the study's defaults (or
--nodes/--alpha/--rollouts), reusing α that are already done, exactly as `usooc study STUDY --out
RESULTS/STUDY` does. Times are those of the machine that ran the sweep: compare studies only when
they ran on one machine, in one --run.
"""

import argparse
import json
import platform
from pathlib import Path

from usooc_mj import studies
from usooc_mj.sweep import run


def records(folder: Path):
    """The per-α records of a study folder (alpha_*.json), in the order of its summary when there is one."""
    summary = folder / "summary.json"
    if summary.exists():
        return json.loads(summary.read_text())["records"]
    return [json.loads(p.read_text()) for p in sorted(folder.glob("alpha_*.json"))]


def table(name: str, recs):
    print(f"\n## {name}: {len(recs)} α\n")
    print("| α | status | iterations | solve (s) | α total (s) |")
    print("|---|---|---|---|---|")
    for r in recs:
        wall = r.get("wall_time_s")
        print(f"| {r['alpha']:.4f} | {r['solver_status']} | {r['iterations']} | {r['solve_time_s']:.1f} | "
              f"{'—' if wall is None else f'{wall:.1f}'} |")
    solve = sum(r["solve_time_s"] for r in recs)
    walls = [r["wall_time_s"] for r in recs if r.get("wall_time_s") is not None]
    total = f"{sum(walls):.0f} s" if len(walls) == len(recs) else "— (records older than wall-time recording)"
    converged = sum(bool(r["converged"]) for r in recs)
    print(f"\nconverged {converged}/{len(recs)}; solve time {solve:.0f} s in all; sweep wall time {total}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("studies", nargs="*", default=list(studies.NAMES))
    parser.add_argument("--results", default="results", help="folder holding one folder per study")
    parser.add_argument("--run", action="store_true", help="run (or resume) each sweep before tabulating it")
    parser.add_argument("--nodes", type=int)
    parser.add_argument("--rollouts", type=int)
    parser.add_argument("--alpha", help="comma-separated α (default: each study's)")
    args = parser.parse_args()
    print(f"machine: {platform.node()}, {platform.processor() or platform.machine()}")
    for name in args.studies:
        folder = Path(args.results) / name
        if args.run:
            alphas = None if args.alpha is None else [float(a) for a in args.alpha.split(",")]
            run(studies.get(name), folder, alphas=alphas, nodes=args.nodes, rollouts=args.rollouts,
                progress=lambda msg: None)
        if not folder.is_dir():
            print(f"\n## {name}: no results in {folder} (run `usooc study {name} --out {folder}` or use --run)")
            continue
        table(name, records(folder))


if __name__ == "__main__":
    main()
