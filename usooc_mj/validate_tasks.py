"""`usooc validate RESULTS --task NAME`: the saved plans of a study of named tasks (usooc study
reaching) replayed again, in chunks, and their predicted moments set against the sampled ones, as
usooc_mj.validate does for a sweep's α (the same statistics, files and figure)."""

import time
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from .plant import CHUNK, chunk_seeds, replay_chunked
from .program_results import ProgramResults
from .progress import Estimate, TrialsProgress
from .registry import program_of_tasks
from .sweep import versions
from .validate import Moments, check_replay_options, compare, output_folder, write_report


def task_seed(seed: int, index: int) -> int:
    """The replay seed of the task at `index` of its program's tasks under the validation's `seed`."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def validate_tasks(folder, tasks: Optional[Sequence[str]] = None, rollouts: int = 100_000, seed: int = 0,
                   noise_scale: float = 1.0, chunk: int = CHUNK, client=None,
                   progress: Callable[[str], None] = print, out=None, overwrite: bool = False) -> dict:
    """Replay the converged plans of `tasks` (default every converged one) in the folder of a program
    of named tasks, with every noise intensity scaled by noise_scale, and compare
    (usooc_mj.validate.compare); writes validation.json and validation.png to `out` (default
    `folder`; a validation there already is replaced only with `overwrite`) and returns the report,
    one entry per task with its ξ's probability as "alpha". progress gets a line as each task starts and
    as each chunk of its replay ends (usooc_mj.progress.TrialsProgress). ValueError for bad input,
    before any replay."""
    check_replay_options(rollouts, noise_scale, seed)
    results = ProgramResults(folder)
    program = program_of_tasks(results.records)
    if program is None or program.replay is None:
        raise ValueError(f"no study registered here replays the tasks {sorted(results.records)} of {folder}")
    done = [name for name, r in results.records.items() if r.get("converged")]
    chosen = done if tasks is None else list(tasks)
    for task in chosen:
        results.record(task)  # raises, naming the tasks there are
    missing = [t for t in chosen if t not in done]
    if not done:
        raise ValueError(f"no task in {folder} converged, so there is no plan to replay: "
                         + ", ".join(f"{n} ({r.get('status')})" for n, r in results.records.items()))
    if missing:
        raise ValueError(f"{folder} has no converged plan for the tasks {missing}; it has {done}")
    out = output_folder(folder, out, overwrite)
    report = {"study": program.name, "folder": str(Path(folder).resolve()),
              "inputs": {"rollouts": rollouts, "seed": seed, "chunk": chunk, "noise_scale": noise_scale,
                         "model": str(results.model_path)},
              "versions": versions(), "alphas": {}}
    start = time.perf_counter()
    estimate = Estimate(rollouts * len(chosen))
    scope = f" for the {len(chosen)} tasks" if len(chosen) > 1 else ""
    for number, task in enumerate(chosen):
        problem, plant = program.replay(task)
        solution = results.solution(task)
        replay_seed = task_seed(seed, program.tasks.index(task))
        progress(f"{task}: {rollouts} trials in chunks of {chunk}…")
        trials = TrialsProgress(task, [size for size, _ in chunk_seeds(replay_seed, rollouts, chunk)], estimate,
                                before=number * rollouts, scope=scope, write=progress)
        mc = replay_chunked(plant, solution, problem, rollouts, replay_seed, noise_scale, chunk, keep=0, client=client,
                            progress=trials.step)
        trials.finish()
        alpha = float(getattr(problem.xi, "alpha", float("nan")))
        report["alphas"][task] = {"alpha": alpha, "title": f"{task} (α = {alpha:g})", "seed": replay_seed,
                                  **compare(solution, Moments.of(mc, solution))}
    report["wall_time_s"] = time.perf_counter() - start
    write_report(report, program.state, out)
    return report
