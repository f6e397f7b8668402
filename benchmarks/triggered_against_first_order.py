"""Where the first-order moments part from MuJoCo in the arm's field, as the field grows; and the mixture.

    python benchmarks/triggered_against_first_order.py [--alpha 0.2] [--nodes 15] [--factors 0.1,0.25,0.5,1]

For each factor the arm study's lateral field (1.5 N·s/m, Fig 3A) is scaled by it, the reach at α is
solved from the study's guess on `--nodes` intervals with the study's Ipopt options, and the hand at
T of a trial in which the field acts minus that of one in which it does not is printed two ways:
replayed in MuJoCo without noise from m(0) with ξ = 1 and ξ = 0
(`usooc_mj.studies.arm.triggered.triggered_hands`), Problem 1's first-order one,
J_h D(T) / (α(1 − α)) (`first_order_displacement`), and the mixture's, the hand at its ξ = 1
copy's mean minus that at its ξ = 0 copy's (`solver.solve_mixture`, `predicted_hands`); then how far
each is from MuJoCo's replay of its own plan, ‖predicted − MuJoCo‖ / ‖MuJoCo‖ (the MuJoCo column is
Problem 1's plan's). The moments move a triggered trial linearly in ξ, so they agree where the
field barely moves the hand and part as it moves it further: the reason the arm's replayed hand
spread leaves the predicted one (studies/arm/README.md, Results); the mixture carries each copy's
own mean and does not. Not a test: tests/test_arm_study.py asserts the agreement in a weak field
only. About 30 s per factor on two cores at the defaults.
"""

import argparse
import time
from unittest import mock

import numpy as np

from usooc_mj.solver import solve, solve_mixture
from usooc_mj.studies import arm
from usooc_mj.studies.arm import triggered


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--alpha", type=float, default=0.2)
    parser.add_argument("--nodes", type=int, default=15)
    parser.add_argument("--factors", default="0.1,0.25,0.5,1", help="the field's scale, 1 = the paper's")
    args = parser.parse_args()
    factors = [float(f) for f in args.factors.split(",")]
    print(f"α = {args.alpha}, N = {args.nodes}; hand at T, ξ = 1 minus ξ = 0 (x, y, mm)")
    print(f"{'field × paper':>13} | {'MuJoCo':>14} | {'first order':>14} | {'apart':>6} | {'mixture':>14} "
          f"| {'apart':>6} | {'s':>5}")
    for factor in factors:
        start = time.perf_counter()
        with mock.patch.object(arm, "FIELD_GAIN", factor * arm.FIELD_GAIN):
            problem = arm.problem(args.alpha, nodes=args.nodes)
            options = dict(guess=arm.guess(problem), ipopt=dict(arm.STUDY.solver.solver_options))
            sols = solve(problem, **options), solve_mixture(problem, **options)
            system = arm.system()
            failed = [f"{s.info['transcription']}: {s.solver_status} after {s.iterations} iterations"
                      for s in sols if not s.converged]
            if failed:
                print(f"{factor:13g} | not converged: " + "; ".join(failed))
                continue
            # each plan's prediction against its own replay (the two plans differ)
            shifts = [np.subtract(*triggered.predicted_hands(system, s, args.alpha)) for s in sols]
            replays = [np.subtract(*triggered.triggered_hands(system, s)) for s in sols]
        cells = [f"{1e3 * d[0]:6.1f}, {1e3 * d[1]:6.1f} | {100 * np.linalg.norm(d - r) / np.linalg.norm(r):5.1f}%"
                 for d, r in zip(shifts, replays)]
        print(f"{factor:13g} | {1e3 * replays[0][0]:6.1f}, {1e3 * replays[0][1]:6.1f} | {cells[0]} | {cells[1]} "
              f"| {time.perf_counter() - start:5.1f}", flush=True)


if __name__ == "__main__":
    main()
