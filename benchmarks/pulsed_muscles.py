"""A study file's MuJoCo muscles commanded by fast pulses (usooc_mj.dynamics.pulsed.PulsedMuscles),
every α solved cold and replayed on the model as written.

    python benchmarks/pulsed_muscles.py [STUDY.toml] [--alpha 0,0.25,0.5,0.75,1] [--nodes 50]
                                        [--max-iter 3000] [--noise-steps 0.1,0.5] [--rollouts 1000]
                                        [--seed 0]

STUDY defaults to studies/myo_elbow.toml (MyoSuite's elbow). As written (tausmooth 0) no solve of
such a model's own ctrl converges, because its optimal command chatters (docs/solver.md, "Why no
solve converges on MuJoCo's muscles as written"), so a study file commands each such muscle by the
switch itself (`[solver] muscle_commands = "pulsed"`, the default): a high and a low command and the
share of time at the high one. Here each α is solved from the engine's cold start with the file's
`[solver]` table set aside, its `tausmooth` too (the muscles are the model's as written), and the
plan is played on the model as written: at every MuJoCo step the command whose next expected
activation lies nearer the plan's (`PulsedMuscles.step_commands`). The table gives the solve (Ipopt status,
iterations, seconds), the cost, the study's outcome state at T predicted (mean, sd) and sampled over
--rollouts trials (seeded per α as a sweep seeds them), their ratio and the mean's offset in
predicted sd: issue 27's bars (each cold α ≤ 60 s on 2 cores, the sd within 10 %, the mean within
half an sd).
"""

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from usooc_mj import solver
from usooc_mj.solve_alpha import alpha_seed, noise_continuation
from usooc_mj.studyfile import read

STUDY = Path(__file__).parents[1] / "studies" / "myo_elbow.toml"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("study", nargs="?", default=str(STUDY), help="a study file (default: MyoSuite's elbow)")
    parser.add_argument("--alpha", help="comma-separated α (default: the study file's)")
    parser.add_argument("--nodes", type=int, help="collocation intervals (default: the study file's)")
    parser.add_argument("--max-iter", type=int, default=3000, help="Ipopt's iteration limit")
    parser.add_argument("--noise-steps", default="", help="comma-separated fractions of the motor noise solved "
                        "first, each from the one before (solve_alpha.noise_continuation); default: none")
    parser.add_argument("--rollouts", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    spec = dataclasses.replace(read(args.study), solver={}, tausmooth=None, muscle_commands="pulsed")
    alphas = [float(a) for a in args.alpha.split(",")] if args.alpha else list(spec.alphas)
    plant = spec.plant()
    outcome = spec.system().state_names.index(spec.outcome.state)
    print("| α | status | iterations | solve s | cost | predicted mean, sd (rad, mrad) | sampled mean, sd | "
          "sd ratio | mean offset / sd |")
    print("|---|---|---|---|---|---|---|---|---|")
    for alpha in alphas:
        problem = spec.problem(alpha, nodes=args.nodes)
        start = time.perf_counter()
        steps = [float(v) for v in args.noise_steps.split(",") if v]
        start_solve, done = noise_continuation(solver.solve, problem, steps, (), max_iter=args.max_iter)
        sol = solver.solve(problem, max_iter=args.max_iter, warm_start=start_solve)
        seconds = time.perf_counter() - start
        iterations = sol.iterations + sum(step["iterations"] for step in done)  # the steps' count
        row = f"| {alpha:g} | {sol.solver_status} | {iterations} | {seconds:.1f} | {sol.cost:.6g} |"
        if not sol.converged:
            print(row + " — | — | — | — |", flush=True)
            continue
        mc = plant.replay(sol, problem, args.rollouts, alpha_seed(args.seed, alpha))
        mean, sd = sol.m[-1, outcome], np.sqrt(sol.P[-1, outcome, outcome])
        sampled_mean, sampled_sd = mc.mean[-1, outcome], np.sqrt(mc.cov[-1, outcome, outcome])
        print(row + f" {mean:.4f}, {1e3 * sd:.2f} | {sampled_mean:.4f}, {1e3 * sampled_sd:.2f} | "
              f"{sampled_sd / sd:.3f} | {(sampled_mean - mean) / sd:+.2f} |", flush=True)


if __name__ == "__main__":
    main()
