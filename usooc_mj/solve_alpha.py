"""One α of a sweep: its problem solved (from the study's cold start or a warm one, through its steps
in the noise and its fallback) and its plan replayed by Monte Carlo, touching no results folder.

`solve_alpha` is what the serial sweep (usooc_mj.sweep) runs for each α and what a Dask worker runs
for each α of its chain (usooc_mj.distributed); both hand the `AlphaResult` to the sweep, which
writes it. `RunSettings` are the run's choices after their defaults, the same for every α.
"""

import contextlib
import dataclasses
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from .montecarlo import MonteCarlo
from .plant import replay_chunked
from .progress import Reporter
from .solution import Solution
from .solver import Monitor, solve, solve_ensemble, solve_mixture
from .study import Study

TRANSCRIPTIONS = {"usooc": solve, "mixture": solve_mixture, "ensemble": solve_ensemble}


def alpha_seed(seed: int, alpha: float) -> int:
    """Each α's replay seed, from the study seed and α alone (independent of sweep order)."""
    return int(np.random.SeedSequence([seed, int(round(alpha * 1e6))]).generate_state(1)[0])


def warm_options(options):
    """The options of a solve that starts warm, from those of a cold one: no guess, and P held directly
    (the Cholesky factor converged worse from a warm start: docs/solver.md, "Covariance variable")
    unless the study holds the joint covariance's factors, which keep it positive semidefinite at
    every iterate of every solve, or condenses it out (usooc_mj.condensed: a model too large for P
    as a variable stays too large warm)."""
    kept = ("joint", "condensed")
    return {k: v for k, v in options.items() if k != "guess" and not (k == "covariance" and v not in kept)}


def solve_with_fallback(solve, problem, fallback, warm_start=None, **options):
    """solve(problem, warm_start=…, **options), and, if it does not converge, the `fallback` steps
    (SolverSettings.fallback): step i is solve(problem, warm_start=S_{i−1}, **options updated by step i),
    S_0 the failed solve's own start (`warm_start`, or its cold start) and S_i step i's solution
    when it converged (else S_{i−1} again). Returns (the last solution, the steps' record: status,
    iterations, seconds of the first solve and of each step); the solution's iterations and
    solve_time_s add up every solve's, so that nothing spent is hidden."""
    sol = solve(problem, warm_start=warm_start, **options)
    steps = [{"status": sol.solver_status, "iterations": sol.iterations, "solve_time_s": sol.solve_time_s}]
    if sol.converged or not fallback:
        return sol, None
    start, spent_iterations, spent_time = warm_start, sol.iterations, sol.solve_time_s
    for step in fallback:
        merged = {**options, **step}
        if "ipopt" in step:
            merged["ipopt"] = {**(options.get("ipopt") or {}), **step["ipopt"]}
        if start is not None:
            merged = warm_options(merged)
        sol = solve(problem, warm_start=start, **merged)
        steps.append({"options": dict(step), "status": sol.solver_status,
                      "iterations": sol.iterations, "solve_time_s": sol.solve_time_s})
        spent_iterations += sol.iterations
        spent_time += sol.solve_time_s
        if sol.converged:
            start = sol
    sol.iterations, sol.solve_time_s = spent_iterations, spent_time
    sol.info = dict(sol.info, fallback=steps)
    return sol, steps


def noise_continuation(solve, problem, noise_steps, fallback, **options):
    """(start, steps): `problem` solved under its motor noise scaled by each factor of `noise_steps`
    in turn (G → factor·G, `Dynamics.with_noise_scaled`), each as an α is solved, with `fallback`
    (`solve_with_fallback`): the first from the cold start that `options` describe, each next from
    the one before. start: the last step's solution, or None when a step failed (the problem is
    then solved from its cold start as without the steps); steps: each step's factor, Ipopt status,
    iterations and seconds (its fallback's included)."""
    start, steps = None, []
    for factor in noise_steps:
        scaled = dataclasses.replace(problem, dynamics=problem.dynamics.with_noise_scaled(factor))
        step_options = options if start is None else warm_options(options)
        sol, _ = solve_with_fallback(solve, scaled, fallback, warm_start=start, **step_options)
        steps.append({"noise_scale": factor, "status": sol.solver_status, "iterations": sol.iterations,
                      "solve_time_s": sol.solve_time_s})
        if not sol.converged:
            return None, steps
        start = sol
    return start, steps


@dataclass(frozen=True)
class RunSettings:
    """A run's settings after their defaults (`sweep.run`'s arguments): what every α's solve and replay
    need."""

    backend: str
    transcription: str
    noise_free: bool
    nodes: int
    rollouts: int
    max_iter: int
    hessian: str
    model_path: Optional[Path]
    warm_start: bool


@dataclass
class AlphaResult:
    """One α solved and replayed: its solution, the fallback's steps (None without one), its Monte
    Carlo (None when the solve failed), the replay's seed, the seconds it took, and the Ipopt log
    (its text, when it was not written to the results folder as it ran)."""

    solution: Solution
    fallback: Optional[list]
    montecarlo: Optional[MonteCarlo]
    seed: int
    wall_time_s: float
    start: Optional[Solution] = None   # the warm start it was given
    log_text: Optional[str] = None

    def next_start(self, previous: Optional[Solution]) -> Optional[Solution]:
        """The warm start of the α after it: this solution when it converged, else the one before."""
        return self.solution if self.solution.converged else previous


def solve_alpha(study: Study, alpha: float, settings: RunSettings, seed: int, warm: Optional[Solution] = None,
                plant=None, reporter: Optional[Reporter] = None, log: Optional[Path] = None) -> AlphaResult:
    """Solve α (from `warm` if given, else the study's cold start) by the study's SolverSettings
    (`Study.solver`: its Ipopt options, starts and fallback; the limit is `settings.max_iter`), and
    replay it `settings.rollouts` times with `seed` when it converged. Touches no results folder:
    the Ipopt log goes to `log` when given (appended to), else its text comes back in the result.
    Runs on a Dask worker as well as here (plant and reporter None there)."""
    begin = time.perf_counter()
    plant = plant or study.plant(settings.model_path)
    reporter = reporter or Reporter(lambda text: None)
    problem = study.problem(alpha, settings.backend, settings.model_path, settings.nodes, settings.noise_free)
    name, solver = settings.transcription, study.solver
    moments = name in ("usooc", "mixture")  # moments: P and D, or P_j, are variables
    with (contextlib.nullcontext(log) if log is not None else _temporary_log()) as log_path:
        Path(log_path).unlink(missing_ok=True)
        options = dict(max_iter=settings.max_iter, info={"study": study.name, "alpha": alpha}, hessian=settings.hessian,
                       ipopt=dict(solver.solver_options), coarse_nodes=solver.coarse_nodes,
                       monitor=Monitor(log=Path(log_path), on_iteration=reporter.iteration),
                       **({"gain_start": solver.gain_start} if moments and solver.gain_start is not None else {}),
                       **({"points": solver.mixture_points, "max_copies": solver.max_copies}
                          if name == "mixture" else {}))
        cold = {"guess": study.guess(problem) if study.guess and warm is None else None,
                **({"covariance": solver.cold_covariance} if moments else {})}
        start, steps = warm, []
        if moments and warm is None and solver.noise_steps:
            start, steps = noise_continuation(TRANSCRIPTIONS[name], problem, solver.noise_steps, solver.fallback,
                                              **options, **cold)
            reporter.message("    steps in the noise: " + ", ".join(
                f"× {step['noise_scale']:g} {step['status']} in {step['iterations']}" for step in steps))
        sol, fallback = solve_with_fallback(TRANSCRIPTIONS[name], problem,
                                            solver.fallback if moments else (), warm_start=start, **options,
                                            **(cold if start is None else warm_options(cold)))
        if steps:  # the steps' iterations and seconds count: nothing spent is hidden
            sol.iterations += sum(step["iterations"] for step in steps)
            sol.solve_time_s += sum(step["solve_time_s"] for step in steps)
            sol.info = dict(sol.info, noise_steps=steps)
        text = None if log is not None else Path(log_path).read_text()
    if fallback is not None:
        reporter.message(f"    the solve failed ({fallback[0]['status']}); fallback: "
                         + ", ".join(f"{step['status']} in {step['iterations']}" for step in fallback[1:]))
    mc = None
    if sol.converged:
        reporter.message(f"    {sol.solver_status} in {sol.iterations} iterations, {sol.solve_time_s:.1f} s; "
                         f"cost {sol.cost:.6g}. Monte Carlo: {settings.rollouts} trials…")
        mc = replay_chunked(plant, sol, problem, settings.rollouts, seed, progress=reporter.replay)
    return AlphaResult(sol, fallback, mc, seed, time.perf_counter() - begin, warm, text)


@contextlib.contextmanager
def _temporary_log():
    with tempfile.TemporaryDirectory() as folder:
        yield Path(folder) / "ipopt.log"
