"""What dropping the third derivatives costs: each Hessian mode on models whose expressions give
all of them exactly (the symbolic wrist and pendulum), side by side in one run.

    python benchmarks/bench_hessians.py [--alpha 0,0.5,1]

Prints per model and α the Ipopt iterations, solve seconds and cost of "exact", "gauss-newton"
(the MuJoCo backend's Hessian, with exact numbers) and "lbfgs".
"""

import argparse

from usooc_mj.solver import solve
from usooc_mj.studies import pendulum, wrist

MODES = ("exact", "gauss-newton", "lbfgs")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--alpha", default="0,0.5,1")
    args = parser.parse_args()
    alphas = [float(a) for a in args.alpha.split(",")]
    print(f"{'model':>9} {'α':>5} | " + " | ".join(f"{m:>12} it {'s':>6} {'cost':>12}" for m in MODES))
    for name, study in (("wrist", wrist), ("pendulum", pendulum)):
        for a in alphas:
            cells = []
            for mode in MODES:
                s = solve(study.problem(a, "symbolic"), hessian=mode)
                status = "" if s.converged else "*"
                cells.append(f"{s.iterations:>11}{status:1} {s.solve_time_s:6.2f} {s.cost:12.8g}")
            print(f"{name:>9} {a:5.2f} | " + " | ".join(cells))
    print("* did not converge")


if __name__ == "__main__":
    main()
