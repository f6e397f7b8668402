"""The named studies that `usooc study NAME` knows.

A study registers itself where it is defined, as dm_control's suite tasks do:

    STUDY = register(Study(name="wrist", ...))

`usooc_mj.studies` imports every study module beside it, so each shipped study is registered once
that package is imported (`usooc_mj.studies.get`); `usooc_mj.resolve` finds a study by name, file
or module.
"""

from typing import Dict

from .study import Study

_REGISTRY: Dict[str, Study] = {}


def register(study: Study) -> Study:
    """Add `study` to the studies `usooc study NAME` knows, under study.name; returns it. Raises
    ValueError for a second, different study of the same name."""
    known = _REGISTRY.get(study.name)
    if known is not None and known is not study:
        raise ValueError(f"two studies are named {study.name!r}")
    _REGISTRY[study.name] = study
    return study


def registered() -> Dict[str, Study]:
    """name → Study, of every study registered so far (usooc_mj.studies registers the shipped ones)."""
    return dict(_REGISTRY)
