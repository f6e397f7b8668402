"""The named studies that `usooc study NAME` knows.

A study registers itself where it is defined, as dm_control's suite tasks do:

    STUDY = register(Study(name="wrist", ...))

`usooc_mj.studies` imports every study module beside it, so each shipped study is registered once
that package is imported (`usooc_mj.studies.get`); `usooc_mj.resolve` finds a study by name, file
or module.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Optional, Tuple

from .study import Study

_REGISTRY: Dict[str, Study] = {}
_PROGRAMS: Dict[str, "Program"] = {}


@dataclass(frozen=True)
class Program:
    """A shipped study that is not a sweep over α (paper 001's reaching tasks, standing balance):
    `usooc study NAME` runs `run(out, **options)`, its module command's work with the same records
    written to the folder `out`, and gets the records back (each with "converged"). `options`: the
    `usooc study` options that apply besides --out and --report ("task", "rollouts", "seed", "quiet": a
    program prints its table on standard output and, unless quiet, a line as each step starts on
    standard error).
    A program of named tasks whose plans `usooc validate --task` can replay gives `tasks` and
    `replay(task) -> (problem, plant)` (a usooc_mj.problem.Problem and the plant it is replayed on),
    with `state` the state whose spread the validation figure shows."""

    name: str
    run: Callable[..., list]
    options: Tuple[str, ...]
    about: str
    tasks: Tuple[str, ...] = ()
    replay: Optional[Callable[[str], tuple]] = None
    state: str = ""


def register_program(program: Program) -> Program:
    """Add `program` to the names `usooc study NAME` knows; returns it. ValueError for a name taken."""
    return _add(_PROGRAMS, program)


def programs() -> Dict[str, Program]:
    """name → Program, of every program registered so far (usooc_mj.studies registers the shipped ones)."""
    return dict(_PROGRAMS)


def program_of_tasks(tasks) -> Optional[Program]:
    """The registered program whose tasks include every one of `tasks` (e.g. a folder's records), or None."""
    return next((p for p in _PROGRAMS.values() if p.tasks and set(tasks) <= set(p.tasks)), None)


def default_out(name: str) -> Path:
    """Where `usooc study NAME` writes without --out: results/NAME under the working folder."""
    return Path("results") / name


def register(study: Study) -> Study:
    """Add `study` to the studies `usooc study NAME` knows, under study.name; returns it. Raises
    ValueError for a second, different study or program of the same name."""
    return _add(_REGISTRY, study)


def _add(table: dict, entry):
    """entry into `table` (_REGISTRY or _PROGRAMS) under entry.name, which neither table may hold for
    another entry: `usooc study NAME` names one of either; returns entry."""
    known = _REGISTRY.get(entry.name) or _PROGRAMS.get(entry.name)
    if known is not None and known is not entry:
        raise ValueError(f"two studies are named {entry.name!r}")
    table[entry.name] = entry
    return entry


def registered() -> Dict[str, Study]:
    """name → Study, of every study registered so far (usooc_mj.studies registers the shipped ones)."""
    return dict(_REGISTRY)
