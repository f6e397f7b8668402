"""The arm at one α, solved cold as the study does (from its guess, through its coarse start): where
the time of the MuJoCo path goes.

    python benchmarks/bench_arm.py [--alpha 0.2061] [--nodes N] [--hessian taylor] [--no-coarse]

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
    parser.add_argument("--hessian", default="taylor")
    parser.add_argument("--no-coarse", action="store_true", help="solve from the guess on the grid itself, "
                        "without the study's coarse start")
    args = parser.parse_args()
    problem = arm.problem(args.alpha, nodes=args.nodes)
    dyn = problem.dynamics
    before = dyn.rows_evaluated
    sol = solve(problem, guess=arm.guess(problem), hessian=args.hessian, ipopt=dict(arm.STUDY.solver.solver_options),
                coarse_nodes=None if args.no_coarse else arm.STUDY.solver.coarse_nodes)
    rows = dyn.rows_evaluated - before
    st = sol.stats
    it = max(sol.iterations, 1)
    print(f"arm, α = {args.alpha}, N = {args.nodes} (h = {1e3 * arm.T / args.nodes:.1f} ms), Hessian {args.hessian}")
    print(f"{sol.solver_status}: {sol.iterations} iterations, cost {sol.cost:.6g}, solve {sol.solve_time_s:.1f} s, "
          f"{1e3 * sol.solve_time_s / it:.0f} ms per iteration")
    if "coarse" in st:
        c = st["coarse"]
        print(f"of which the coarse start: N = {c['nodes']}, {c['iterations']} iterations, {c['solve_time_s']:.1f} s "
              f"({c['status']}); the time split below is the fine solve's")
        it = max(sol.iterations - c["iterations"], 1)
    print(f"per iteration: finite differences {1e3 * st['finite_differences_s'] / it:.0f} ms, assembly "
          f"{1e3 * st['assembly_s'] / it:.0f} ms, callback overhead {1e3 * st['callback_overhead_s'] / it:.0f} ms, "
          f"Ipopt {1e3 * st['ipopt_s'] / it:.0f} ms; oracle calls {st['calls']}")
    full = full_pattern(dyn.nx + dyn.ny, dyn.nx, dyn.nu, dyn.nxi)
    full_pairs = len({(a, b) for a, b in zip(full.a.tolist(), full.b.tolist())})
    every_pair = stencil_rows(dyn, full_pairs, dyn.nx + dyn.nu + dyn.nxi)
    if "coarse" in st:
        print(f"mj_forward rows: {rows} over both grids; with --no-coarse the rows per node and iteration are "
              f"printed (one second-order evaluation with every pair differenced: {every_pair} rows per node)")
    else:
        K = args.nodes + 1
        print(f"mj_forward rows: {rows / it:.0f} per iteration ({rows / it / K:.0f} per node); one second-order "
              f"evaluation with every pair differenced would take {every_pair} rows per node")

if __name__ == "__main__":
    main()
