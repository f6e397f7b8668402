"""Issue 10 §5: every α of a warm-started sweep solved again cold, and the two costs side by side.

    python benchmarks/warm_against_cold.py STUDY RESULTS

RESULTS is the folder of a finished USOOC sweep of STUDY (`usooc study STUDY --out RESULTS`,
warm-started by the study's default). Each α in it is solved again on the sweep's model, grid,
noise setting, Hessian and iteration limit (its recorded inputs), from the study's own cold start —
its guess, through its coarse grid and its steps in the noise (each with its fallback) when it has
them, with its Ipopt options and covariance variable, without its fallback — and printed with its
iterations (the steps' included), its cost, the sweep's cost and their relative difference
(warm − cold) / cold. Not a test: a full arm sweep re-solved takes about 25 min on two cores.
"""

import argparse
import json
import time
from pathlib import Path

from usooc_mj import solve_alpha, solver, studies


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("study")
    parser.add_argument("results", type=Path)
    args = parser.parse_args()
    study = studies.get(args.study)
    summary = json.loads((args.results / "summary.json").read_text())
    inputs = summary["inputs"]
    if inputs["transcription"] != "usooc":
        raise SystemExit(f"{args.results} is a {inputs['transcription']} sweep; this compares USOOC solves")
    model = None if inputs["model"] is None else Path(inputs["model"])
    settings = study.solver
    max_iter = inputs["max_iter"] or settings.max_iter or 3000
    print(f"{'α':>8} {'conv':>5} {'it':>5} {'cold cost':>14} {'warm cost':>14} {'warm − cold':>12} {'s':>6}")
    for record in summary["records"]:
        alpha = record["alpha"]
        problem = study.problem(alpha, inputs["backend"], model, inputs["nodes"], inputs["noise_free"])
        start = time.perf_counter()
        options = dict(max_iter=max_iter, hessian=inputs["hessian"], ipopt=dict(settings.solver_options),
                       coarse_nodes=settings.coarse_nodes)
        from_guess = dict(guess=study.guess(problem) if study.guess else None, covariance=settings.cold_covariance)
        begin, steps = solve_alpha.noise_continuation(solver.solve, problem, settings.noise_steps, settings.fallback,
                                                      **options, **from_guess)
        cold = solver.solve(problem, **options, **(from_guess if begin is None else {"warm_start": begin}))
        iterations = cold.iterations + sum(step["iterations"] for step in steps)
        rel = (record["cost"] - cold.cost) / cold.cost if record["converged"] else float("nan")
        print(f"{alpha:8.4f} {str(cold.converged):>5} {iterations:5d} {cold.cost:14.10f} {record['cost']:14.10f} "
              f"{rel:+12.1e} {time.perf_counter() - start:6.1f}", flush=True)


if __name__ == "__main__":
    main()
