"""A study file's plans replayed on its model as written and on the model its solver saw.

    python benchmarks/written_against_smoothed.py STUDY.toml [--results FOLDER] [--alpha 0,0.5]
                                                  [--rollouts 2000] [--seed 0]

A study file's `[solver] tausmooth` gives the solver's copy of the muscles MuJoCo's smooth blend of
their two activation time constants, while the sweep replays the model as written (README, "Your own
study"). For each α the plan is replayed --rollouts times on both models with the same seed
(`solve_alpha.alpha_seed`), and the predicted sd at T of the study's outcome state is printed beside
the two sampled ones and their relative errors, with each sampled mean minus the predicted one. The
plans come from a finished sweep of the file (`usooc study STUDY.toml --out FOLDER`) with --results;
otherwise the α of --alpha (default 0) are solved here as the study solves them, into a temporary
folder (the smoothed six-muscle reach's cold α = 0 takes about 8 min on two cores). The shipped
six-muscle reach pulses its muscles instead and has no `tausmooth`; the file it had before, at the
repository's root: `git show 9012f02:studies/six_muscle_reach.toml | sed 's#"\.\./mjmodels#"mjmodels#'
> smoothed.toml` (docs/study-files.md). Not a test: how far a smoothed plan misses the model as
written is a figure of that model's muscles.
"""

import argparse
import tempfile

from usooc_mj import sweep
from usooc_mj.plant import MujocoPlant, replay_chunked
from usooc_mj.resolve import resolve
from usooc_mj.results import StudyResults
from usooc_mj.solve_alpha import alpha_seed
from usooc_mj.studyfile import read


def plans(study, results_folder, alphas):
    """[(α, Solution)] of the converged α: read from `results_folder`, or solved here."""
    if results_folder is not None:
        results = StudyResults(results_folder)
        chosen = results.alphas if alphas is None else alphas
        return [(a, results.solution(a)) for a in chosen if results.record(a)["converged"]]
    with tempfile.TemporaryDirectory() as folder:
        records = sweep.run(study, folder, alphas=[0.0] if alphas is None else alphas, rollouts=2)
        results = StudyResults(folder)
        return [(r["alpha"], results.solution(r["alpha"])) for r in records if r["converged"]]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("study", help="a study file whose [solver] table sets tausmooth")
    parser.add_argument("--results", help="a finished sweep of it (usooc study STUDY.toml --out FOLDER)")
    parser.add_argument("--alpha", help="comma-separated α (default: every α of --results, else 0)")
    parser.add_argument("--rollouts", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    spec = read(args.study)
    if spec.tausmooth is None:
        raise SystemExit(f"{args.study} sets no [solver] tausmooth: its solver and its replay see the same model")
    study = resolve(args.study)
    alphas = None if args.alpha is None else [float(a) for a in args.alpha.split(",")]
    written, smoothed = spec.plant(), MujocoPlant(spec.system(solver=True), antagonists=())
    state = study.outcome.state
    print(f"{state} at T, {args.rollouts} trials per α and model; sd and mean in 10⁻³ of its unit "
          f"(mrad for an angle); the solver's model has tausmooth {spec.tausmooth:g}")
    print("| α | cost | predicted sd | as written: sd (error), mean − predicted "
          "| solver's model: sd (error), mean − predicted |")
    print("|---|---|---|---|---|")
    for alpha, sol in plans(study, args.results, alphas):
        i = sol.state_names.index(state)
        predicted_sd, predicted_mean = sol.sd(i)[-1], sol.m[-1, i]
        problem, cells = spec.problem(alpha, nodes=len(sol.t) - 1), []
        for plant in (written, smoothed):
            final = replay_chunked(plant, sol, problem, args.rollouts, alpha_seed(args.seed, alpha)).final[:, i]
            sd = final.std(ddof=1)
            cells.append(f"{1e3 * sd:.2f} ({100 * (sd / predicted_sd - 1):+.1f} %), "
                         f"{1e3 * (final.mean() - predicted_mean):+.1f}")
        print(f"| {alpha:g} | {sol.cost:.6g} | {1e3 * predicted_sd:.2f} | {cells[0]} | {cells[1]} |", flush=True)


if __name__ == "__main__":
    main()
