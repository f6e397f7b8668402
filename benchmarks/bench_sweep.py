"""A sweep's wall time and iterations with a neighbour's warm start under the barrier it had before
issue 38 (μ from 1e-6) and under today's (μ from 1e-9, `solver.WARM_START_OPTIONS`), side by side in
one run, per study.

    python benchmarks/bench_sweep.py [--studies arm,pendulum,tendon_arm] [--rollouts N] [--alphas A,B,…]
                                     [--transcription usooc|mixture] [--order new-first|old-first]

Each study is swept into a fresh temporary folder by `sweep.run` twice: as it runs today, and with
every solve that starts from a given solution (a neighbour's α, a step in the noise, a fallback
step) under the earlier barrier, the start from the coarse grid left at 1e-9 as it was before. The
table gives each path's converged α, iterations, seconds of solving and the sweep's wall time, and
the largest relative cost difference of the new optima against the earlier ones (negative: the new
one is lower). Studies without warm starts (the wrist, the feedback studies) are unchanged by
construction. Run on a quiet machine: the two paths run one after the other, so a load that changes
between them moves the ratio.
"""

import argparse
import tempfile
import time
from pathlib import Path

import usooc_mj.solve_alpha as solve_alpha
import usooc_mj.solver as solver
from usooc_mj import sweep
from usooc_mj.resolve import resolve

BEFORE = {**solver.WARM_START_OPTIONS, "mu_init": 1e-6}  # a neighbour's start before issue 38


def _before(solve):
    """`solve` with a given start (warm_start) under BEFORE, as solver.solve was before issue 38."""
    def solve_as_before(problem, *, warm_start=None, **options):
        if warm_start is None:
            return solve(problem, **options)
        kept, solver.WARM_START_OPTIONS = solver.WARM_START_OPTIONS, BEFORE
        try:
            return solve(problem, warm_start=warm_start, **options)
        finally:
            solver.WARM_START_OPTIONS = kept
    return solve_as_before


def run(name, before, rollouts, alphas, transcription):
    """(records, wall s) of study `name` swept as today, or with its given starts as `before` them."""
    kept = dict(solve_alpha.TRANSCRIPTIONS)
    if before:
        solve_alpha.TRANSCRIPTIONS.update({k: _before(v) for k, v in kept.items()})
    try:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            records = sweep.run(resolve(name), Path(out) / name, alphas=alphas, rollouts=rollouts,
                                transcription=transcription, progress=lambda msg: None)
            return records, time.perf_counter() - start
    finally:
        solve_alpha.TRANSCRIPTIONS.update(kept)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--studies", default="arm,pendulum,tendon_arm")
    parser.add_argument("--rollouts", type=int, default=None, help="trials per α (default: the study's)")
    parser.add_argument("--alphas", default=None, help="a subset of α (default: the study's)")
    parser.add_argument("--transcription", default=None)
    parser.add_argument("--order", choices=("new-first", "old-first"), default="new-first")
    args = parser.parse_args()
    alphas = None if args.alphas is None else [float(a) for a in args.alphas.split(",")]
    paths = [("μ0 1e-9 (new)", False), ("μ0 1e-6 (before)", True)]
    if args.order == "old-first":
        paths.reverse()
    print("| study | path | converged | iterations | solving (s) | wall (s) | new against before, max relative cost |")
    print("|---|---|---|---|---|---|---|")
    for name in args.studies.split(","):
        results = {label: run(name, before, args.rollouts, alphas, args.transcription) for label, before in paths}
        new, old = results["μ0 1e-9 (new)"][0], results["μ0 1e-6 (before)"][0]
        both = [(a, b) for a, b in zip(new, old) if a["converged"] and b["converged"]]
        worst = max(((a["cost"] - b["cost"]) / abs(b["cost"]) for a, b in both), default=float("nan"))
        for label, (records, wall) in results.items():
            done = sum(r["converged"] for r in records)
            print(f"| {name} | {label} | {done}/{len(records)} | {sum(r['iterations'] for r in records)} | "
                  f"{sum(r['solve_time_s'] for r in records):.1f} | {wall:.1f} | "
                  f"{format(worst, '+.1e') if label.endswith('(new)') else ''} |", flush=True)


if __name__ == "__main__":
    main()
