"""The arm at one α, solved from the study's guess: where the time of the MuJoCo path goes.

    python benchmarks/bench_arm.py [--alpha 0.2061] [--nodes N] [--hessian gauss-newton]

Prints the Ipopt status, iterations, solve time, time per iteration and its split into finite
differences (mj_forward rows and their stencils) / assembly (mapped CasADi functions and the scatter
into sparse matrices) / the callbacks' own overhead (Python, conversions) / Ipopt (its linear algebra
and the rest), and the mj_forward rows per
iteration against the rows the stencil would need without the detected curvature pattern.
"""

import argparse

from usooc_mj.dynamics.taylor import full_pattern
from usooc_mj.solver import solve
from usooc_mj.studies import arm


def stencil_rows(dyn, pattern_size_pairs, n_axis):
    """mj_forward rows per node of one second-order evaluation: centre, first differences, shifted
    centre, axis points and two per mixed pair."""
    nz = dyn.nx + dyn.nu + dyn.nxi
    return 1 + 2 * nz + 1 + 2 * n_axis + 2 * (pattern_size_pairs - n_axis)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--alpha", type=float, default=0.2061)
    parser.add_argument("--nodes", type=int, default=arm.N)
    parser.add_argument("--hessian", default="gauss-newton")
    args = parser.parse_args()
    problem = arm.problem(args.alpha, nodes=args.nodes)
    dyn = problem.dynamics
    before = dyn.rows_evaluated
    sol = solve(problem, guess=arm.guess(problem), hessian=args.hessian, ipopt=dict(arm.STUDY.solver_options))
    rows = dyn.rows_evaluated - before
    st = sol.stats
    it = max(sol.iterations, 1)
    print(f"arm, α = {args.alpha}, N = {args.nodes} (h = {1e3 * arm.T / args.nodes:.1f} ms), Hessian {args.hessian}")
    print(f"{sol.solver_status}: {sol.iterations} iterations, cost {sol.cost:.6g}, solve {sol.solve_time_s:.1f} s, "
          f"{1e3 * sol.solve_time_s / it:.0f} ms per iteration")
    print(f"per iteration: finite differences {1e3 * st['finite_differences_s'] / it:.0f} ms, assembly "
          f"{1e3 * st['assembly_s'] / it:.0f} ms, callback overhead {1e3 * st['callback_overhead_s'] / it:.0f} ms, "
          f"Ipopt {1e3 * st['ipopt_s'] / it:.0f} ms; oracle calls {st['calls']}")
    K = args.nodes + 1
    full = full_pattern(dyn.nx + dyn.ny, dyn.nx, dyn.nu, dyn.nxi)
    full_pairs = len({(a, b) for a, b in zip(full.a.tolist(), full.b.tolist())})
    print(f"mj_forward rows: {rows / it:.0f} per iteration ({rows / it / K:.0f} per node); one second-order "
          f"evaluation with every pair differenced would take {stencil_rows(dyn, full_pairs, dyn.nx + dyn.nu + dyn.nxi)} "
          f"rows per node")


if __name__ == "__main__":
    main()
