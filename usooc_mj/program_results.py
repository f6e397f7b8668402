"""Read back the folder of a study that is not a sweep over α (usooc_mj.registry.Program): one
record per task in summary.json ({task: record}, as `usooc study reaching` writes it), with
<task>.solution.npz and, where the task was replayed, <task>.montecarlo.npz."""

import json
from pathlib import Path
from typing import Optional

from .montecarlo import MonteCarlo
from .solution import Solution


class ProgramResults:
    """A program's results folder, by task name: `record`, `solution`, `montecarlo`; `model_path`
    the MJCF its first record names. ValueError, naming what is there, for a folder without tasks
    (standing balance's rows save no trajectories) or a task it lacks."""

    def __init__(self, folder):
        self.folder = Path(folder)
        summary = self.folder / "summary.json"
        if not summary.is_file():
            raise FileNotFoundError(f"{self.folder} holds no study results (no summary.json)")
        data = json.loads(summary.read_text())
        if not isinstance(data, dict) or not all(isinstance(r, dict) and "task" in r for r in data.values()):
            raise ValueError(f"{self.folder} holds no tasks with trajectories (standing balance saves only its "
                             "table's rows); `usooc report` shows them")
        self.records = data
        self.summary = {"inputs": {}}  # no sweep inputs: no disturbance onset to mark
        self.study = self.folder.name

    @property
    def model_path(self) -> Path:
        """The MJCF the tasks ran on, as the first record's inputs name it."""
        return Path(next(iter(self.records.values()))["inputs"]["model"])

    @property
    def model_sha256(self) -> Optional[str]:
        return None  # a program records the model's path, not its digest

    def record(self, task: str) -> dict:
        if task not in self.records:
            raise ValueError(f"{self.folder} has no task {task!r}; it has {sorted(self.records)}")
        return self.records[task]

    def solution(self, task: str) -> Solution:
        self.record(task)
        return Solution.load(self.folder / f"{task}.solution.npz")

    def montecarlo(self, task: str) -> Optional[MonteCarlo]:
        """The task's saved replay, or None where it has none (not converged, or no rollouts)."""
        self.record(task)
        path = self.folder / f"{task}.montecarlo.npz"
        return MonteCarlo.load(path) if path.is_file() else None
