"""How far the arm's Fig 4 indices depend on the cost weights: each weight × and ÷ 3 (issue 11).

    python -m usooc_mj.studies.arm.sensitivity [--alphas 0,0.2,0.5]

Solves the study's problem at the default grid for each weight setting and α, each from the
study's guess through its coarse start, and prints the stiffness index (mean a_f + a_e), the
co-contraction and the mean hand path's backward and lateral excursions (mm). About 15 minutes on
two cores.
"""

import argparse
import time
from functools import partial

from usooc_mj.solver import solve
from usooc_mj.studies import arm

SETTINGS = (("as chosen", 1.0, 1.0), ("w_a × 3", 3.0, 1.0), ("w_a ÷ 3", 1 / 3, 1.0),
            ("w_e × 3", 1.0, 3.0), ("w_e ÷ 3", 1.0, 1 / 3))  # (label, factor on w_a, factor on w_e)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alphas", default="0,0.2,0.5", help="comma-separated α (default 0,0.2,0.5)")
    args = parser.parse_args(argv)
    alphas = [float(a) for a in args.alphas.split(",")]
    plant = arm.plant()
    print("| weights | α | converged | iterations | s | index a_f + a_e | co-contraction | backward, lateral (mm) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, fa, fe in SETTINGS:
        problem = partial(arm.problem, w_acceleration=fa * arm.W_ACCELERATION, w_endpoint=fe * arm.W_ENDPOINT)
        for alpha in alphas:
            p = problem(alpha)
            start = time.perf_counter()
            sol = solve(p, guess=arm.guess(p), ipopt=dict(arm.STUDY.solver.solver_options), coarse_nodes=arm.COARSE_N,
                        max_iter=1000)
            seconds = time.perf_counter() - start
            if not sol.converged:
                print(f"| {label} | {alpha:g} | no ({sol.solver_status}) | {sol.iterations} | {seconds:.0f} | | | |")
                continue
            m = plant.metrics(sol)
            print(f"| {label} | {alpha:g} | yes | {sol.iterations} | {seconds:.0f} | {m['mean_stiffness']:.4f} | "
                  f"{m['mean_cocontraction']:.4f} | {m['hand_backward_mm']:.1f}, {m['hand_lateral_mm']:.1f} |",
                  flush=True)


if __name__ == "__main__":
    main()
