"""Problem 1 against the mixture (one mean and covariance per value of ξ), side by side in one run,
on shipped studies: time, iterations and cost of a solve, and what each predicts at T.

    python benchmarks/bench_mixture.py [STUDY …] [--alpha 0.2061] [--nodes N] [--repeat R]

Each α is solved cold through the study's own cold path (its guess, coarse grid, steps in the noise
and fallback: `solve_alpha`) once by each transcription, alternating, `repeat` times (the fastest
time of each is printed: these machines are noisy), and replayed only twice. Prints a Markdown
table (converged, iterations, seconds, cost, the outcome's predicted mean and sd at T) and, per α,
the mixture's time over Problem 1's. STUDY: a shipped study's name or a study file; default arm.
"""

import argparse
import tempfile

from usooc_mj import sweep
from usooc_mj.resolve import resolve
from usooc_mj.solve_alpha import solve_alpha

TRANSCRIPTIONS = ("usooc", "mixture")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("studies", nargs="*", default=["arm"])
    parser.add_argument("--alpha", default="0.2061", help="comma-separated α (default 0.2061)")
    parser.add_argument("--nodes", type=int, help="collocation intervals (default: the study's)")
    parser.add_argument("--repeat", type=int, default=1, help="solves of each (default 1)")
    args = parser.parse_args()
    print("| study | α | transcription | converged | iterations | s (fastest) | cost | outcome mean at T | sd at T |")
    print("|---|---|---|---|---|---|---|---|---|")
    ratios = []
    for spec in args.studies:
        study = resolve(spec)
        i = None
        for alpha in (float(a) for a in args.alpha.split(",")):
            best = {}
            for _ in range(args.repeat):
                for name in TRANSCRIPTIONS:
                    with tempfile.TemporaryDirectory() as out:
                        _, _, plant, settings, _ = sweep._prepare(study, out, alphas=[alpha], rollouts=2,
                                                                  nodes=args.nodes, transcription=name,
                                                                  warm_start=False)
                    sol = solve_alpha(study, alpha, settings, 0, None, plant=plant).solution
                    if name not in best or sol.solve_time_s < best[name].solve_time_s:
                        best[name] = sol
            for name, sol in best.items():
                i = sol.state_names.index(study.outcome.state)
                print(f"| {spec} | {alpha:g} | {name} | {sol.converged} | {sol.iterations} | {sol.solve_time_s:.1f} "
                      f"| {sol.cost:.9g} | {sol.m[-1, i]:.6g} | {sol.sd(i)[-1]:.4g} |", flush=True)
            ratios.append(f"{spec}, α = {alpha:g}: mixture / Problem 1 = "
                          f"{best['mixture'].solve_time_s / best['usooc'].solve_time_s:.2f}× in time, "
                          f"{best['mixture'].iterations} / {best['usooc'].iterations} iterations")
    print()
    print("\n".join(ratios))


if __name__ == "__main__":
    main()
