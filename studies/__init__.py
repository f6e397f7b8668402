"""The shipped studies: one per paper figure or experiment, each registering itself with
`usooc_mj.registry.register` in the module beside this file. `usooc study NAME` runs get(NAME).

Not a sweep over α, so registered as programs (`usooc_mj.registry.register_program`), which
`usooc study NAME` runs as their module commands do: standing_balance (a stationary problem,
`python -m usooc_mj.studies.standing_balance`) and reaching (paper 001's reaching tasks,
`python -m usooc_mj.studies.reaching`, registered by its `command` module, imported here too).
"""

import pkgutil
from importlib import import_module

from usooc_mj.registry import programs, registered
from usooc_mj.study import Study

for _module in pkgutil.iter_modules(__path__):
    if _module.ispkg:
        _package = import_module(f"{__name__}.{_module.name}")
        if any(m.name == "command" for m in pkgutil.iter_modules(_package.__path__)):
            import_module(f"{__name__}.{_module.name}.command")  # a study's command that registers itself

NAMES = tuple(registered())
PROGRAMS = tuple(programs())


def get(name: str) -> Study:
    """The registered usooc_mj.study.Study named `name`; KeyError naming the known ones otherwise."""
    studies = registered()
    if name not in studies:
        raise KeyError(f"no study named {name!r}; the studies are {list(studies)}")
    return studies[name]
