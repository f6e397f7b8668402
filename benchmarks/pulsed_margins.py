"""Whether a pulsed plan rests on the relaxed command's constants: a study file's problem solved cold at
one α with `side_margin` and `duty_weight` of `PulsedMuscles` each at 0 (removed), 0.5×, 1× and 5× the
defaults (SIDE_MARGIN, DUTY_WEIGHT), each optimum replayed on the model as written.

    python benchmarks/pulsed_margins.py [--study studies/myo_elbow.toml] [--alpha 0.5] [--nodes 25]
                                        [--rollouts 1000] [--seed 0]

Prints one row per setting: the Ipopt status, iterations, seconds, cost, and the outcome at T: the
predicted sd, the sampled one, their ratio, and the sampled mean's offset from the predicted in
predicted sd (each with its 95 % interval, usooc_mj.agreement where present). The bar (issue 36):
every converged row within 10 % in sd and ½ predicted sd in the mean.

SIDE_MARGIN is in the activation's sd since issue 36 (3: commands 1.5, 3 and 15 sd off the mean at
0.5×, 1× and 5×). Measured with the margin as a share of the range (0.01) before that (MyoSuite's
elbow, α = 0.5, N = 25, 1000 trials, 2 cores shared with other jobs, moments in both phases over
the spread): every setting converges; within the bar at the defaults (cost
0.153245, 357 iterations, sd ratio 0.952, offset −0.056 ± 0.059), margin × 0.5 (0.144239, 0.964,
−0.138), × 5 (0.117579, 0.925, −0.116) and duty weight × 0 (0.152924, 0.963, −0.042), × 0.5
(0.153086, 0.962, −0.030); outside it in sd with the margin removed (0.139175, 720 iterations,
0.868, −0.304 ± 0.054).
"""

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from usooc_mj import solver
from usooc_mj.dynamics.pulsed import DUTY_WEIGHT, SIDE_MARGIN, PulsedMuscles
from usooc_mj.studyfile import read

ROOT = Path(__file__).parents[1]
FACTORS = (0.0, 0.5, 1.0, 5.0)


def settings():
    """(name, side_margin, duty_weight): each constant scaled by FACTORS with the other at its default."""
    rows = [("defaults", SIDE_MARGIN, DUTY_WEIGHT)]
    rows += [(f"margin × {f:g}", f * SIDE_MARGIN, DUTY_WEIGHT) for f in FACTORS if f != 1.0]
    rows += [(f"duty weight × {f:g}", SIDE_MARGIN, f * DUTY_WEIGHT) for f in FACTORS if f != 1.0]
    return rows


def measure(spec, alpha, nodes, rollouts, seed, side_margin, duty_weight):
    """One setting solved cold and replayed: a dict of the row's figures."""
    problem = spec.problem(alpha, nodes=nodes)
    dyn = problem.dynamics
    problem = dataclasses.replace(problem, dynamics=PulsedMuscles(dyn.inner, dyn.spread, side_margin, duty_weight))
    begin = time.perf_counter()
    plan = solver.solve(problem)
    row = {"status": plan.solver_status, "iterations": plan.iterations, "seconds": time.perf_counter() - begin,
           "cost": plan.cost}
    if not plan.converged:
        return row
    i = plan.state_names.index(spec.outcome.state)
    mc = spec.plant().replay(plan, problem, rollouts, seed)
    final = mc.final[:, i]
    pred_mean, pred_sd = plan.m[-1, i], plan.sd(i)[-1]
    row.update(pred_sd=pred_sd, mc_sd=final.std(ddof=1), ratio=final.std(ddof=1) / pred_sd,
               offset=(final.mean() - pred_mean) / pred_sd,
               offset_half=1.96 * final.std(ddof=1) / np.sqrt(len(final)) / pred_sd)
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default=str(ROOT / "studies" / "myo_elbow.toml"))
    parser.add_argument("--alpha", type=float, default=0.5)
    parser.add_argument("--nodes", type=int, default=25)
    parser.add_argument("--rollouts", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    spec = read(args.study)
    print(f"{Path(args.study).name}, α = {args.alpha:g}, N = {args.nodes}, {args.rollouts} trials, cold")
    head = (f"{'setting':<20} {'status':<22} {'iter':>5} {'s':>6} {'cost':>10} {'pred sd':>9} {'MC sd':>9} "
            f"{'sd ratio':>8} {'offset/sd':>14}")
    print(head)
    print("-" * len(head))
    for name, margin, weight in settings():
        r = measure(spec, args.alpha, args.nodes, args.rollouts, args.seed, margin, weight)
        line = f"{name:<20} {r['status']:<22} {r['iterations']:5d} {r['seconds']:6.1f} {r['cost']:10.6g}"
        if "ratio" in r:
            line += (f" {r['pred_sd']:9.3e} {r['mc_sd']:9.3e} {r['ratio']:8.3f} "
                     f"{r['offset']:+7.3f} ± {r['offset_half']:.3f}")
        print(line, flush=True)


if __name__ == "__main__":
    main()
