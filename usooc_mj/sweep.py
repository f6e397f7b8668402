"""A study: one USOOC problem per disturbance probability α, each solved, replayed and summarised.

Outputs in the study's folder (`out`):

    summary.json                one record per α, the inputs, seed and package versions
    alpha_<α>.solution.npz      the solution (usooc_mj.solution.Solution.load)
    alpha_<α>.montecarlo.npz    its Monte Carlo replay (usooc_mj.montecarlo.MonteCarlo.load)
    alpha_<α>.ipopt.log         the full Ipopt output of its solves (starting and fallback solves too)
    alpha_<α>.json              the α's record, written once that α is finished (atomically, last)
    figure.png                  the study's figure
    model.xml                   the MJCF of an edited model (usooc_mj.model_edits), which the
                                inputs' "model" names and validate, render and report replay

A sweep that is interrupted keeps every finished α, and its summary.json lists them (with
"interrupted": true and the unfinished α): run again with the same inputs and it picks up
where it stopped (a record is reused only if it converged and its inputs match; its solution and
replay are reused and its measures recomputed from them). The inputs hold, besides the options
of the run, the digests of the problem without α and of the plant (usooc_mj.fingerprint), so a
changed cost weight, target, initial state, profile, noise or model is solved again.
"""

import json
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional, Sequence

import casadi
import mujoco
import numpy as np

from . import __version__
from .agreement import check as check_agreement
from .condensed import check_condensable
from .distributed import run_chains
from .dynamics import check_hessian
from .fingerprint import described_fields, file_sha256, plant_fingerprint, problem_fingerprint
from .interrupt import Interrupted
from .model_edits import is_edited
from .montecarlo import MonteCarlo
from .progress import Reporter
from .solution import Solution, save_text
from .solver import WARM_START_OPTIONS, mixture_copies
from .solve_alpha import TRANSCRIPTIONS, AlphaResult, RunSettings, alpha_seed, solve_alpha
from .study import Study, check_values


EDITED_MODEL = "model.xml"  # an edited model's MJCF in the results folder (usooc_mj.model_edits)


def versions():
    return {"usooc_mj": __version__, "mujoco": mujoco.__version__, "casadi": casadi.__version__,
            "numpy": np.__version__, "python": platform.python_version()}


def alpha_tag(alpha: float) -> str:
    return f"alpha_{alpha:.4f}"


def _record(study, alpha, sol: Solution, mc: Optional[MonteCarlo], plant, seed, files):
    i = sol.state_names.index(study.outcome.state)
    key = study.outcome.key
    rec = {"alpha": alpha, "cost": sol.cost, "converged": sol.converged, "solver_status": sol.solver_status,
           "iterations": sol.iterations, "solve_time_s": sol.solve_time_s, "backend": sol.backend,
           "seed": seed, "files": files}
    if sol.info.get("noise_steps"):  # the steps in the noise that started it, counted in its iterations
        rec["noise_steps"] = sol.info["noise_steps"]
    if not sol.converged:
        return rec
    rec.update(plant.metrics(sol))
    rec["predicted"] = {f"{key}_T_mean": float(sol.m[-1, i]), f"{key}_T_sd": float(sol.sd(i)[-1])}
    final = mc.final[:, i]
    rec["montecarlo"] = {"n": int(mc.n), f"{key}_T_mean": float(final.mean()), f"{key}_T_sd": float(final.std(ddof=1)),
                         **plant.replay_checks(mc)}
    if study.replay_check is not None:
        rec["montecarlo"].update(study.replay_check(plant, sol, mc))
    if study.outcome.halfwidth is not None:
        rec["montecarlo"]["success_rate"] = float(np.mean(np.abs(final - study.outcome.target) <= study.outcome.halfwidth))
    # the self-check: this replay against the prediction, in sd, with sampling intervals (a warning, not a failure)
    rec["agreement"] = check_agreement(final, rec["predicted"][f"{key}_T_mean"], rec["predicted"][f"{key}_T_sd"])
    return rec


def _write(study, out: Path, alpha: float, result: AlphaResult, plant, fingerprint, reporter, extra=None) -> dict:
    """Write α's solution, replay, Ipopt log (if it came as text) and record (with the entries of
    `extra`) to `out`, each file atomically and the record last (a killed sweep leaves no record of
    an α half written); returns the record."""
    tag = alpha_tag(alpha)
    sol = result.solution
    if result.log_text is not None:
        save_text(out / f"{tag}.ipopt.log", result.log_text)
    files = {"solution": f"{tag}.solution.npz"}
    sol.save(out / files["solution"])
    if result.montecarlo is not None:
        files["montecarlo"] = f"{tag}.montecarlo.npz"
        result.montecarlo.save(out / files["montecarlo"])
    else:
        reporter.message(f"    NOT CONVERGED: {sol.solver_status} after {sol.iterations} iterations; "
                         "saved with converged = false, no Monte Carlo")
    rec = _record(study, alpha, sol, result.montecarlo, plant, result.seed, files)
    if result.fallback is not None:
        rec["fallback"], rec["fallback_steps"] = result.fallback, list(map(dict, study.solver.fallback))
    rec["wall_time_s"] = result.wall_time_s  # solve, replay and measures
    rec["inputs"] = fingerprint
    rec.update(extra or {})
    save_text(out / f"{tag}.json", json.dumps(rec, indent=2))
    return rec


def _nearest_converged(alphas, alpha, solved, tried):
    """The α of `solved` nearest to `alpha` in the sweep's order on either side, the one before it
    first where both are as near, leaving out those in `tried`; None when there is none."""
    i = alphas.index(alpha)
    for step in range(1, len(alphas)):
        for j in (i - step, i + step):
            if 0 <= j < len(alphas) and alphas[j] in solved and alphas[j] not in tried:
                return alphas[j]
    return None


def _retry_from_neighbours(study, out, alphas, done, solved, settings, seed, plant, fingerprint, reporter):
    """Each α that failed, solved again from the nearest converged α on either side of it in the
    sweep's order (`_nearest_converged`; each neighbour at most once), as a warm-started sweep
    would, until no retry converges: a continuation along α from where the sweep succeeded, in
    either direction. A retry's iterations and seconds include the failed attempts', its record
    says which α it started from, and it replaces the failed record only when it converged."""
    tried = {alpha: set() for alpha in alphas}
    progress = True
    while progress:
        progress = False
        for alpha in alphas:
            if done[alpha]["converged"]:
                continue
            neighbour = _nearest_converged(alphas, alpha, solved, tried[alpha])
            if neighbour is None:
                continue
            tried[alpha].add(neighbour)
            reporter.message(f"α = {alpha:.4f} failed; solving it again from the converged α = {neighbour:.4f}…")
            result = solve_alpha(study, alpha, settings, alpha_seed(seed, alpha), solved[neighbour], plant=plant,
                                 reporter=reporter, log=out / f"{alpha_tag(alpha)}.ipopt.log")
            sol = result.solution
            if not sol.converged:
                reporter.message(f"    from α = {neighbour:.4f}: {sol.solver_status} after {sol.iterations} iterations")
                continue
            sol.iterations += done[alpha]["iterations"]
            sol.solve_time_s += done[alpha]["solve_time_s"]
            sol.info = dict(sol.info, warm_start_from=neighbour,
                            failed_before={"status": done[alpha]["solver_status"],
                                           "iterations": done[alpha]["iterations"]})
            done[alpha] = _write(study, out, alpha, result, plant, fingerprint, reporter,
                                 extra={"warm_start_from": neighbour})
            solved[alpha] = sol
            progress = True


def _reuse(study, out: Path, alpha: float, old: dict, plant, fingerprint):
    """(the record, the solution) of a finished α: its solve and replay reused, its measures taken
    anew from them (a measure added to the study since needs no new solve)."""
    sol = Solution.load(out / old["files"]["solution"])
    mc = MonteCarlo.load(out / old["files"]["montecarlo"])
    rec = _record(study, alpha, sol, mc, plant, old["seed"], old["files"])
    rec["wall_time_s"], rec["inputs"] = old.get("wall_time_s"), fingerprint
    if old.get("fallback") is not None:
        rec["fallback"], rec["fallback_steps"] = old["fallback"], old["fallback_steps"]
    save_text(out / f"{alpha_tag(alpha)}.json", json.dumps(rec, indent=2))
    return rec, sol


def check_writable(out: Path):
    """Raise ValueError, in words, unless `out` is a folder that exists and is writable, or can be
    made in the nearest existing folder above it: a folder made and removed there at once shows it
    (os.access does not: a root user passes it where the file system refuses, as in /proc or /sys)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"the output folder {out} is a file")
    existing = out
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"cannot write the output folder {out}: {existing} is not a writable folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".usooc_check_", dir=existing))
    except OSError as err:
        why = (err.strerror or type(err).__name__).lower()
        raise ValueError(f"cannot create the output folder {out}: {existing} does not take new folders "
                         f"({why})") from None


def _make_folder(out: Path) -> list:
    """Make the folder `out` and any missing folders above it; returns those it made, the outermost
    first (none where `out` existed)."""
    missing = []
    folder = out
    while not folder.exists():
        missing.append(folder)
        folder = folder.parent
    out.mkdir(parents=True, exist_ok=True)
    return missing[::-1]


def _remove_made(made: list, own_files=()) -> None:
    """Undo `_make_folder` after a sweep that wrote no α: remove `own_files` (what the failed solve
    left, its Ipopt log) and then each folder of `made` from the innermost out, as long as it is
    empty. A folder that existed before the sweep is never in `made`, and a folder holding any other
    file is kept with it (os.rmdir removes only an empty one)."""
    if not made:
        return
    for path in own_files:
        if path.parent == made[-1] and path.is_file():
            path.unlink()
    for folder in reversed(made):
        try:
            folder.rmdir()
        except OSError:
            return


def _prepare(study: Study, out, alphas=None, rollouts=None, seed: int = 0, model_path=None, backend=None,
             nodes=None, max_iter=None, transcription: Optional[str] = None, noise_free: bool = False, warm_start=None,
             hessian=None):
    """Every input of `run` checked and given its default, nothing written: (alphas, out, plant,
    settings, inputs)."""
    alphas = list(study.alphas if alphas is None else alphas)
    check_values(study.variable, alphas)
    alphas = [float(a) for a in alphas]
    backend = backend or study.backends[0]
    if backend not in study.backends:
        raise ValueError(f"the {study.name} study offers the backends {list(study.backends)}, not {backend!r}")
    solver = study.solver
    transcription = transcription or solver.transcription
    if transcription not in TRANSCRIPTIONS:
        raise ValueError(f"unknown transcription {transcription!r}; use one of {list(TRANSCRIPTIONS)}")
    noise_free = noise_free or transcription == "ensemble"
    warm_start = study.warm_start if warm_start is None else bool(warm_start)
    rollouts = study.rollouts if rollouts is None else rollouts
    max_iter = max_iter if max_iter is not None else solver.max_iter if solver.max_iter is not None else 3000
    nodes = study.nodes if nodes is None else nodes
    for name, value, least in (("rollouts", rollouts, 2), ("nodes", nodes, 1), ("max_iter", max_iter, 1),
                               ("seed", seed, 0)):
        if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= least):
            raise ValueError(f"{name} must be an integer ≥ {least}, got {value!r}")
    out = Path(out)
    check_writable(out)
    plant = study.plant(model_path)
    first = study.problem(alphas[0], backend, model_path, nodes, noise_free)
    plant.check_replay(first)  # e.g. a grid the model's timestep does not divide: fail now, not after a solve
    if solver.cold_covariance == "condensed":  # what it cannot hold: fail now, not after a solve
        if transcription != "usooc":
            raise ValueError(f"the {study.name} study condenses its covariance, which the {transcription} "
                             "transcription cannot: its copies hold their own (use the usooc transcription)")
        check_condensable(first)
        hessian = "taylor" if hessian is None else hessian  # the condensed NLP's default (usooc_mj.condensed)
    hessian = check_hessian(first.dynamics, hessian)
    mixture = {}
    if transcription == "mixture":  # a ξ or a problem it cannot take: fail now, not after a solve (the
        # first and the last α: the copies are fewer only where a value's probability or scale is 0)
        mixture = {"mixture_points": solver.mixture_points, "max_copies": solver.max_copies}
        for problem in (first, study.problem(alphas[-1], backend, model_path, nodes, noise_free)):
            mixture_copies(problem, solver.mixture_points, solver.max_copies)
    noise = first.dynamics.noise
    model = None if plant.model_path is None else Path(plant.model_path).resolve()
    # an edited model (usooc_mj.model_edits) is recorded as the copy `run` writes into the folder
    recorded = out.resolve() / EDITED_MODEL if model is not None and is_edited(model) else model
    inputs = {"study": study.name, "model": None if model is None else str(recorded),
              "model_sha256": None if model is None else file_sha256(model), "backend": backend,
              "transcription": transcription, "noise_free": noise_free, "nodes": nodes, "rollouts": rollouts,
              "seed": seed, "max_iter": max_iter, "warm_start": warm_start, "alphas": alphas,
              "outcome": vars(study.outcome), "noise": described_fields(noise), "disturbance_onset_s": study.disturbance_onset,
              "solver_options": dict(solver.solver_options), "hessian": hessian, "coarse_nodes": solver.coarse_nodes,
              "cold_covariance": solver.cold_covariance,
              "start_options": dict(WARM_START_OPTIONS),  # Ipopt's barrier from a warm or coarse start
              **({"gain_start": solver.gain_start} if solver.gain_start is not None else {}),
              **({"noise_steps": list(solver.noise_steps)} if solver.noise_steps else {}), **mixture,
              "problem_sha256": problem_fingerprint(first), "plant_sha256": plant_fingerprint(plant, first.t)}
    settings = RunSettings(backend=backend, transcription=transcription, noise_free=noise_free, nodes=nodes,
                           rollouts=rollouts, max_iter=max_iter, hessian=hessian, model_path=model_path,
                           warm_start=warm_start)
    return alphas, out, plant, settings, inputs


def check(study: Study, out, **options) -> None:
    """Raise what `run` would raise for bad input, before anything is solved or written."""
    _prepare(study, out, **options)


def run(study: Study, out, alphas: Optional[Sequence[float]] = None, rollouts: Optional[int] = None,
        seed: int = 0, model_path=None, backend: Optional[str] = None, nodes: Optional[int] = None,
        max_iter: Optional[int] = None, transcription: Optional[str] = None, noise_free: bool = False,
        warm_start: Optional[bool] = None, hessian: Optional[str] = None,
        progress: Callable[[str], None] = print, reporter: Optional[Reporter] = None, distributed=None):
    """Run the sweep and write its outputs to `out`; returns the list of per-α records.

    transcription: "usooc" (Problem 1, moments), "mixture" (one mean and covariance per value of ξ,
    `solver.solve_mixture`) or "ensemble" (exact, one copy of the system per value of ξ; needs
    noise_free, which it implies); default: the study's (`SolverSettings.transcription`). max_iter: Ipopt's iteration limit (default: the
    study's `solver.max_iter`, else 3000); a converged record is reused under any limit it converged within, as Ipopt's
    iterates do not depend on it, unless the fallback made it (its first solve stopped at the
    limit). warm_start: start each α from the solution of
    the α solved before it (default: the study's `warm_start`). hessian: one of
    `dynamics.HESSIANS` (default: the backend's first). The α are the values of the study's
    `variable` (a disturbance probability, or the sd or scale of ξ). Raises ValueError for an empty
    or repeated list or a value the variable cannot take (an α outside [0, 1]), an unknown backend
    or transcription, a ξ or a problem the mixture cannot take (`solver.mixture_copies`), a count that is not a positive integer (rollouts ≥ 2, nodes, max_iter ≥ 1,
    seed ≥ 0), an output folder that cannot be written, and ModelError for a grid the plant cannot
    replay (`check_replay`), before anything is solved or written.

    progress: where the plain messages go, unless a `reporter` (usooc_mj.progress) is given.
    distributed: None to solve here, one α after another; or a dask.distributed Client, on whose
    workers contiguous chains of the α are solved, each warm-started along itself
    (usooc_mj.distributed.run_chains), while this process writes each α as it arrives.
    """
    alphas, out, plant, settings, inputs = _prepare(
        study, out, alphas, rollouts, seed, model_path, backend, nodes, max_iter, transcription, noise_free,
        warm_start, hessian)
    made = _make_folder(out)
    if plant.model_path is not None and inputs["model"] == str(out.resolve() / EDITED_MODEL):
        save_text(out / EDITED_MODEL, Path(plant.model_path).read_text())  # what validate, render and report read
    fingerprint = {k: v for k, v in inputs.items() if k != "alphas"}
    max_iter, warm_start, transcription, backend = settings.max_iter, settings.warm_start, settings.transcription, \
        settings.backend

    def reusable(old):
        """A converged record of the same inputs and fallback: max_iter aside (`max_iter` above), and
        the model file's bytes aside, since the compiled model in the problem's and the plant's digests
        defines the result (a comment edited in the MJCF does not void it)."""
        old_inputs = dict(old.get("inputs") or {})
        old_limit = old_inputs.pop("max_iter", None)
        old_inputs.pop("model_sha256", None)
        if not (old.get("converged") and old_inputs == {k: v for k, v in fingerprint.items()
                                                        if k not in ("max_iter", "model_sha256")}):
            return False
        if old.get("fallback") is not None:  # defined by its steps, and by the limit its first solve hit
            return old.get("fallback_steps") == list(map(dict, study.solver.fallback)) and old_limit == max_iter
        # the limit bounds each solve, so the steps in the noise before the last solve count one by one
        # (a record from before they were recorded counts them with the last); a step that stopped at
        # the limit, or needed its fallback, is defined by that limit
        steps = old.get("noise_steps") or ()
        for step in steps:
            at_limit = step["status"] != "Solve_Succeeded" or step["iterations"] > (old_limit or 0)
            if (old_limit != max_iter) if at_limit else step["iterations"] > max_iter:
                return False
        return old["iterations"] - sum(step["iterations"] for step in steps) <= max_iter

    reporter = reporter or Reporter(progress)
    start = time.perf_counter()
    reporter.start(len(alphas))
    done = {}  # α → record
    try:
        reused = {}  # α → its reused solution, the warm start of the α after it
        for n, alpha in enumerate(alphas, 1):
            record_path = out / f"{alpha_tag(alpha)}.json"
            old = json.loads(record_path.read_text()) if record_path.exists() else None
            if old is not None and reusable(old):
                reporter.message(f"[{n}/{len(alphas)}] α = {alpha:.4f}: already done, reusing {record_path.name}")
                done[alpha], reused[alpha] = _reuse(study, out, alpha, old, plant, fingerprint)
                reporter.alpha_done()
        todo = [a for a in alphas if a not in done]
        label = {a: f"[{alphas.index(a) + 1}/{len(alphas)}] α = {a:.4f}" for a in todo}
        solved = dict(reused)  # α → its converged solution, a start for a neighbour that failed
        if distributed is None:
            previous = None
            for alpha in alphas:
                if alpha in reused:
                    previous = reused[alpha]
                    continue
                reporter.message(f"{label[alpha]}: solving ({transcription}, {backend} backend, N = {settings.nodes})…")
                result = solve_alpha(study, alpha, settings, alpha_seed(seed, alpha), previous if warm_start else None,
                                     plant=plant, reporter=reporter, log=out / f"{alpha_tag(alpha)}.ipopt.log")
                done[alpha] = _write(study, out, alpha, result, plant, fingerprint, reporter)
                previous = result.next_start(previous)
                if result.solution.converged:
                    solved[alpha] = result.solution
                reporter.alpha_done()
        else:
            for alpha, result in run_chains(distributed, study, alphas, todo, reused, settings, seed, reporter):
                reporter.message(f"{label[alpha]}: arrived from a worker")
                done[alpha] = _write(study, out, alpha, result, plant, fingerprint, reporter)
                if result.solution.converged:
                    solved[alpha] = result.solution
                reporter.alpha_done()
        _retry_from_neighbours(study, out, alphas, done, solved, settings, seed, plant, fingerprint, reporter)
    except Interrupted:
        _write_summary(out, study, inputs, start, [done[a] for a in alphas if a in done],
                       unfinished=[a for a in alphas if a not in done])
        raise
    except BaseException:
        if not done:  # failed before any α was written (a simulation error at t = 0): no empty folder left
            _remove_made(made, [out / f"{alpha_tag(a)}.ipopt.log" for a in alphas] + [out / EDITED_MODEL])
        raise
    finally:
        reporter.close()
    records = [done[a] for a in alphas]
    _write_summary(out, study, inputs, start, records)
    return records


def _write_summary(out: Path, study: Study, inputs, start: float, records, unfinished=()) -> None:
    """summary.json: the study, its inputs, the package versions, the wall time and `records` (in
    the sweep's order). A sweep stopped by Ctrl-C or SIGTERM writes the records it finished, with
    "interrupted": true and its `unfinished` α, so that `usooc validate` and `usooc report` read what
    is done; a rerun that completes writes the whole summary over it."""
    summary = {"study": study.name, "source": study.source, "inputs": inputs, "versions": versions(),
               "wall_time_s": time.perf_counter() - start, "records": records}
    if unfinished:
        summary.update(interrupted=True, unfinished=list(unfinished))
    save_text(out / "summary.json", json.dumps(summary, indent=2))
