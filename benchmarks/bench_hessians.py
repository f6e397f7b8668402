"""What the third derivatives are worth: each Hessian mode side by side in one run, on both backends.

    python benchmarks/bench_hessians.py [--alpha 0,0.5,1] [--modes exact,taylor,lbfgs] [--covariance direct] [--arm]

Prints per model, backend and α the Ipopt iterations, solve seconds and cost of "exact" (symbolic:
the expressions' own second derivatives; MuJoCo: the Taylor Hessian plus third differences),
"taylor" (third derivatives dropped) and "lbfgs", and with --modes also "gauss-newton" (positive
semidefinite, no constraint curvature) and "adaptive" (Gauss–Newton, then Newton within the
solve); --covariance picks the variable that holds P ("joint": the one whose factors give the
Gauss–Newton Hessian every variance). The wrist's A is affine in x, so it has no
third derivatives to drop; the pendulum's (m g lc sin θ) does. --arm adds the arm at α = 0.2061
(issue 10's benchmark α) on the MuJoCo backend with the study's options and coarse start, exact
against "taylor" (L-BFGS takes hours there: README).
"""

import argparse

from usooc_mj.solver import solve
from usooc_mj.studies import arm, pendulum, wrist

MODES = ("exact", "taylor", "lbfgs")  # the default columns
ARM_ALPHA = 0.2061


def cell(solution):
    status = "" if solution.converged else "*"
    return f"{solution.iterations:>11}{status:1} {solution.solve_time_s:7.2f} {solution.cost:12.8g}"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--alpha", default="0,0.5,1")
    parser.add_argument("--modes", default=",".join(MODES), help="comma-separated Hessian modes")
    parser.add_argument("--covariance", default="direct", help="the variable that holds P: direct, cholesky, joint")
    parser.add_argument("--arm", action="store_true", help="also the arm at α = 0.2061 (a few minutes)")
    args = parser.parse_args()
    alphas = [float(a) for a in args.alpha.split(",")]
    modes = args.modes.split(",")
    print(f"{'model':>9} {'backend':>8} {'α':>6} | " + " | ".join(f"{m:>12} it {'s':>7} {'cost':>12}" for m in modes))
    for name, study in (("wrist", wrist), ("pendulum", pendulum)):
        for backend in ("symbolic", "mujoco"):
            for a in alphas:
                cells = [cell(solve(study.problem(a, backend), hessian=mode, covariance=args.covariance))
                         for mode in modes]
                print(f"{name:>9} {backend:>8} {a:6.4f} | " + " | ".join(cells))
    if args.arm:
        study = arm.STUDY
        problem = study.problem(ARM_ALPHA, "mujoco", None, arm.N, False)
        cells = [cell(solve(problem, guess=study.guess(problem), hessian=mode, ipopt=dict(study.solver.solver_options),
                            coarse_nodes=study.solver.coarse_nodes, max_iter=600, covariance=args.covariance))
                 for mode in modes if mode != "lbfgs"]
        print(f"{'arm':>9} {'mujoco':>8} {ARM_ALPHA:6.4f} | " + " | ".join(cells)
              + (" | " + f"{'—':>35}" if "lbfgs" in modes else ""))
    print("* did not converge")


if __name__ == "__main__":
    main()
