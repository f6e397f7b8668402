"""Where an MJCF model named by a user lies: a file path, a file inside an installed Python
package written `PACKAGE:PATH` (e.g. `myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml`), or
a model that `myo_sim.load_spec` builds, written `myo_sim:NAME` (e.g. `myo_sim:myoarm`): that one is
no file of the package, so its MJCF is written once to usooc_mj.model_edits' cache folder and the
path of that file is returned.

Every place that takes a model from a user resolves it here: a study file's `model`, and the
`--model` / `MODEL` arguments of `usooc study`, `usooc validate`, `usooc check` and
`python -m usooc_mj.render`.
"""

import importlib.util
import re
from pathlib import Path
from typing import Optional

from .errors import ModelError
from .model_edits import MYO_SIM_INSTALL, edited_model, is_model_name

# PACKAGE:PATH, PACKAGE a dotted Python name of two characters or more (C:\… is a Windows drive)
_PACKAGE_FORM = re.compile(r"(?P<package>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*):(?P<path>.+)")

# How to install a package whose models a study may name, where the project knows it.
INSTALL = {"myo_sim": MYO_SIM_INSTALL}


def resolve_model(name, base: Optional[Path] = None) -> Path:
    """The absolute path of the MJCF `name`: `PACKAGE:PATH`, PATH inside the installed package's
    folder, or else a file path, relative to `base` (default: the working directory). A plain path
    is returned whether or not the file exists (its reader says so); for the package form,
    ModelError when the package is not installed (saying how to install it, where known) or has
    no such file (naming the package's folder). `myo_sim:NAME`, NAME a name `myo_sim.load_spec`
    knows and no file of the package: the file model_edits writes of that model (ModelError naming
    NAME and the known names when myo_sim does not know it)."""
    text = str(name)
    match = _PACKAGE_FORM.fullmatch(text)
    if match is None or len(match["package"]) < 2:
        path = Path(text).expanduser()
        return (path if base is None else Path(base) / path).resolve()
    package, inner = match["package"], match["path"]
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):  # a parent of a dotted name that is not installed
        spec = None
    if spec is None:
        how = INSTALL.get(package.split(".")[0], "install the distribution that provides it")
        raise ModelError(f"the model {text!r} is in the Python package {package!r}, which is not installed: {how}")
    folders = [Path(f) for f in (spec.submodule_search_locations or ())]
    if not folders:
        raise ModelError(f"the model {text!r}: {package!r} is a module ({spec.origin}), not a package with files")
    for folder in folders:
        candidate = (folder / inner).resolve()
        if candidate.is_file() and candidate.is_relative_to(folder.resolve()):
            return candidate
    if package == "myo_sim" and is_model_name(inner):
        return edited_model(f"myo_sim:{inner}")
    raise ModelError(f"the model {text!r}: the package {package!r} has no file {inner!r} "
                     f"(package folder: {', '.join(map(str, folders))})")
