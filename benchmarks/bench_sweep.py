"""A sweep's wall time and iterations with every start from a given solution under the barrier it had
before issue 38 (μ from 1e-6) and under today's (μ from 1e-9, `solver.WARM_START_OPTIONS`), side by
side in one run, per study.

    python benchmarks/bench_sweep.py [--studies arm,pendulum,tendon_arm] [--rollouts N] [--alphas A,B,…]
                                     [--transcription usooc|mixture] [--order new-first|old-first]

Each study is swept into a fresh temporary folder by `sweep.run` twice: as it runs today, and with
the earlier rule for a solve's start (`solver._start_options` patched): the start from the coarse
grid's optimum at 1e-9, every other given start (a neighbour's α, the open-loop optimum a feedback
solve starts from, a step in the noise, a fallback step) at 1e-6. The table gives each path's
converged α, iterations, seconds of solving and the sweep's wall time, and the largest relative cost
difference of the new optima against the earlier ones (negative: the new one is lower). Run on a
quiet machine: the two paths run one after the other, so a load that changes between them moves the
ratio.
"""

import argparse
import contextlib
import tempfile
import time
from pathlib import Path
from unittest import mock

import usooc_mj.solver as solver
from usooc_mj import sweep
from usooc_mj.resolve import resolve

BEFORE = {**solver.WARM_START_OPTIONS, "mu_init": 1e-6}  # a start other than the coarse one, before issue 38


@contextlib.contextmanager
def _earlier_starts():
    """solver.solve and solve_mixture under the earlier start rule (module docstring): the coarse
    grid's start is marked as it is made, and every unmarked given start gets BEFORE."""
    coarse_start, from_coarse = solver._coarse_start, set()

    def marking(*args, **kwargs):
        coarse, start = coarse_start(*args, **kwargs)
        if coarse is not None and start is not None:
            from_coarse.add(id(start))
        return coarse, start

    def options(warm_start):
        if warm_start is None:
            return None
        return solver.WARM_START_OPTIONS if id(warm_start) in from_coarse else BEFORE

    with mock.patch.object(solver, "_coarse_start", marking), mock.patch.object(solver, "_start_options", options):
        yield


def run(name, before, rollouts, alphas, transcription):
    """(records, wall s) of study `name` swept as today, or under the earlier start rule (`before`)."""
    with _earlier_starts() if before else contextlib.nullcontext(), tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        records = sweep.run(resolve(name), Path(out) / name, alphas=alphas, rollouts=rollouts,
                            transcription=transcription, progress=lambda msg: None)
        return records, time.perf_counter() - start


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
