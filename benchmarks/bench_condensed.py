"""The direct transcription and the condensed covariance (usooc_mj.condensed) side by side in one run:
the MuJoCo wrist at α = 0.5 and the arm at α = 0.2061 (its study's guess, Ipopt options and coarse
start), each solved cold.

    python benchmarks/bench_condensed.py

Prints per problem and covariance: the Ipopt status, iterations, wall seconds and the cost (the two
costs agree: both NLPs have the same optimum, docs/solver.md "Condensed covariance").
"""

import time

from usooc_mj.solver import solve
from usooc_mj.studies import arm, wrist


def main():
    cases = [("wrist, α = 0.5", wrist.problem(0.5, "mujoco"), {})]
    problem = arm.problem(0.2061)
    cases.append(("arm, α = 0.2061", problem, dict(guess=arm.guess(problem), ipopt=dict(arm.STUDY.solver.solver_options),
                                                   coarse_nodes=arm.STUDY.solver.coarse_nodes)))
    print(f"{'problem':16} | {'covariance':10} | {'status':16} | {'it':>4} | {'s':>6} | cost")
    for name, problem, options in cases:
        for covariance in ("direct", "condensed"):
            start = time.perf_counter()
            sol = solve(problem, covariance=covariance, **options)
            print(f"{name:16} | {covariance:10} | {sol.solver_status:16} | {sol.iterations:4d} | "
                  f"{time.perf_counter() - start:6.2f} | {sol.cost:.10g}", flush=True)


if __name__ == "__main__":
    main()
