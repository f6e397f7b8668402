"""The study a command line names (`usooc study SPEC`, and `usooc validate` building a results
folder's study again): a study file, a Study in a user's Python module, or a registered study."""

import dataclasses
import difflib
import importlib.util
import sys
from pathlib import Path

from .studies import NAMES, PROGRAMS, get
from .study import Study
from .studyfile import load


def resolve(spec: str) -> Study:
    """The study `spec` names, as `usooc study SPEC` takes it: a path ending in .toml (a study file,
    usooc_mj.studyfile), `path/to/module.py:NAME` (the Study named NAME in a user's module), or the
    name of a registered study. The Study's `source` records the file or module it came from.
    Raises ValueError naming what is missing (no such study, a bad file, a module without NAME)."""
    if spec.endswith(".toml"):
        return dataclasses.replace(load(spec), source=str(Path(spec).resolve()))
    if ":" in spec and spec.split(":", 1)[0].endswith(".py"):
        path, name = spec.rsplit(":", 1)
        return dataclasses.replace(_from_module(path, name), source=f"{Path(path).resolve()}:{name}")
    if spec not in NAMES:
        if spec in PROGRAMS:
            raise ValueError(f"{spec} is a shipped program, not a sweep over α: `usooc study {spec}` runs it")
        near = difflib.get_close_matches(spec, NAMES + PROGRAMS, n=1)
        raise ValueError(f"no study named {spec!r}{f' (did you mean {near[0]!r}?)' if near else ''}: give a shipped "
                         f"study ({', '.join(NAMES)}), a shipped program ({', '.join(PROGRAMS)}: not sweeps over α, "
                         "`usooc study NAME` runs them), a study file (path.toml) or path/to/module.py:NAME")
    return get(spec)


def _from_module(path: str, name: str) -> Study:
    """The Study `name` defined in the Python file `path`, which is run as a module of its own."""
    file = Path(path).resolve()
    if not file.is_file():
        raise ValueError(f"study module not found: {file}")
    module_spec = importlib.util.spec_from_file_location(f"usooc_user_study_{file.stem}", file)
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[module_spec.name] = module  # as an import would: its dataclasses and pickling look it up
    module_spec.loader.exec_module(module)
    import cloudpickle  # Dask's serialiser: workers cannot import this module by name, so send it by value

    cloudpickle.register_pickle_by_value(module)
    study = getattr(module, name, None)
    if not isinstance(study, Study):
        found = [k for k, v in vars(module).items() if isinstance(v, Study)]
        raise ValueError(f"{file} has no Study named {name!r}; its Study objects are {found}")
    return study
