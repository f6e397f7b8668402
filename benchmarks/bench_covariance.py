"""The variable that holds the covariance, side by side in one run: P and D held directly against
the factors of the joint covariance of (x, ξ) (covariance "joint": P = L Lᵀ + M Mᵀ, D = M Σ½ᵀ,
positive semidefinite at every iterate), on shipped studies.

    python benchmarks/bench_covariance.py [STUDY …] [--alpha 0,0.5] [--nodes N] [--max-iter M]

Every α is solved cold, through the study's own cold path (its guess, coarse grid, steps in the
noise and fallback: `solve_alpha`), once with each variable as the study's cold covariance (a
fallback step or a step in the noise that starts warm holds P directly), and replayed only twice. Prints a Markdown table (converged, Ipopt status, iterations, seconds, cost, and
the cost's relative difference where both converged) and a line per study and variable.
STUDY: a shipped study's name or a study file; default wrist, toy, toy_noisy, studies/slider.toml.
"""

import argparse
import dataclasses
import tempfile

from usooc_mj import sweep
from usooc_mj.resolve import resolve
from usooc_mj.solve_alpha import solve_alpha

VARIABLES = ("direct", "joint")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("studies", nargs="*", default=["wrist", "toy", "toy_noisy", "studies/slider.toml"])
    parser.add_argument("--alpha", help="comma-separated α (default: the study's)")
    parser.add_argument("--nodes", type=int, help="collocation intervals (default: the study's)")
    parser.add_argument("--max-iter", type=int, help="Ipopt's iteration limit (default: the study's)")
    args = parser.parse_args()
    print("| study | α | variable | converged | status | iterations | s | cost | Δcost/cost |")
    print("|---|---|---|---|---|---|---|---|---|")
    totals = []
    for spec in args.studies:
        study = resolve(spec)
        alphas = [float(a) for a in args.alpha.split(",")] if args.alpha else list(study.alphas)
        costs = {}
        for variable in VARIABLES:
            variant = dataclasses.replace(study, solver=dataclasses.replace(study.solver, cold_covariance=variable))
            with tempfile.TemporaryDirectory() as out:
                _, _, plant, settings, _ = sweep._prepare(variant, out, alphas=alphas, rollouts=2, nodes=args.nodes,
                                                          max_iter=args.max_iter, warm_start=False)
            done = iterations = 0
            seconds = 0.0
            for alpha in alphas:
                sol = solve_alpha(variant, alpha, settings, 0, None, plant=plant).solution
                costs[variable, alpha] = sol.cost if sol.converged else None
                other = costs.get(("direct", alpha)) if variable != "direct" else None
                apart = f"{abs(sol.cost - other) / abs(other):.1e}" if sol.converged and other else ""
                print(f"| {spec} | {alpha:g} | {variable} | {sol.converged} | {sol.solver_status} | {sol.iterations} "
                      f"| {sol.solve_time_s:.1f} | {sol.cost:.9g} | {apart} |", flush=True)
                done += sol.converged
                iterations += sol.iterations
                seconds += sol.solve_time_s
            totals.append(f"{spec}, {variable}: {done}/{len(alphas)} converged, {iterations} iterations, {seconds:.1f} s")
    print()
    print("\n".join(totals))


if __name__ == "__main__":
    main()
