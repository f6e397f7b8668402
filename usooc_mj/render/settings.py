"""How `usooc render` films a model: the per-model settings (an MJCF custom text element, see
usooc_mj.render), the colours and drawing constants, and the named cameras and sites."""

import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import mujoco
import numpy as np

from ..errors import ModelError


RENDER_TEXT = "usooc_render"
DEFAULT_FPS = 60.0
STRUCK_RGB = (0.95, 0.38, 0.08)       # ghosts and traces of trials in which ξ struck
CALM_RGB = (0.12, 0.42, 0.95)         # ... and of those in which it did not
NOMINAL_TRACE_RGBA = (0.05, 0.05, 0.05, 1.0)   # on a light background; NOMINAL_TRACE_ON_DARK on a dark one
NOMINAL_TRACE_ON_DARK = (0.95, 0.95, 0.95, 1.0)
GHOST_GAP = 0.01                      # ghosts are drawn this share of the depth nearer than the mean's nearest point,
NEARER_STEP = 0.01                    # the mean's see-through copy this share nearer still, the mean's trace twice that
MEAN_OVERLAY_ALPHA = 0.45             # opacity of the mean's moving bodies drawn again over the ghosts
MAX_TRACE_POINTS = 160                # points of the mean's trace (per site): caps its line geoms
GHOST_TRACE_BUDGET = 600              # points of all ghost traces together (each line geom costs time)
MIN_TRACE_POINTS = 16
FAST_SLICES = (16, 8)                 # capsule/sphere tessellation used where the MJCF keeps MuJoCo's (28, 16)
_RENDER_FLAGS_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                     mujoco.mjtRndFlag.mjRND_SKYBOX, mujoco.mjtRndFlag.mjRND_HAZE, mujoco.mjtRndFlag.mjRND_FOG)


class RenderError(ValueError):
    """Bad input to the renderer (a missing α, too many trials, an unwritable path, no OpenGL)."""


@dataclass
class RenderSettings:
    """How a model is filmed; read from its MJCF by `model_settings` (see the module docstring)."""

    camera: Optional[str] = None
    sites: Sequence[str] = ()
    fps: float = DEFAULT_FPS
    ghost_alpha: float = 0.3
    headlight: Optional[float] = None


_KEYS = ("camera", "site", "fps", "ghost_alpha", "headlight")


def _names(model, kind, count):
    return [mujoco.mj_id2name(model, kind, i) for i in range(count)]


def model_settings(model: mujoco.MjModel, source: str = "the model") -> RenderSettings:
    """The model's render settings: its `usooc_render` custom text, else defaults drawn from it."""
    s = RenderSettings()
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, RENDER_TEXT)
    given = {}
    if i >= 0:
        adr, size = model.text_adr[i], model.text_size[i]
        text = bytes(model.text_data[adr:adr + size]).split(b"\0")[0].decode()
        for item in shlex.split(text):
            key, sep, value = item.partition("=")
            if not sep or key not in _KEYS:
                raise ModelError(f"{source}: <text name=\"{RENDER_TEXT}\"> has {item!r}; it takes key=value "
                                 f"items with keys {list(_KEYS)}")
            given[key] = value
    try:
        if "fps" in given:
            s.fps = float(given["fps"])
        if "ghost_alpha" in given:
            s.ghost_alpha = float(given["ghost_alpha"])
        if "headlight" in given:
            s.headlight = float(given["headlight"])
    except ValueError as err:
        raise ModelError(f"{source}: <text name=\"{RENDER_TEXT}\">: {err}") from err
    if not s.fps > 0 or not 0 <= s.ghost_alpha <= 1:
        raise ModelError(f"{source}: <text name=\"{RENDER_TEXT}\"> needs fps > 0 and 0 ≤ ghost_alpha ≤ 1")
    if "camera" in given:
        s.camera = given["camera"] or None
    if "site" in given:
        s.sites = tuple(n for n in given["site"].split(",") if n)
    elif model.nsite:
        s.sites = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, _tip_site(model)),)
    return s


def _tip_site(model) -> int:
    """The site most likely to be the end effector: on the deepest body of the tree, farthest from
    that body's origin (a hand or fingertip rather than a muscle's insertion near the joint)."""
    depth = np.zeros(model.nbody, int)
    for b in range(1, model.nbody):
        depth[b] = depth[model.body_parentid[b]] + 1
    key = [(depth[model.site_bodyid[i]], float(np.linalg.norm(model.site_pos[i])), i) for i in range(model.nsite)]
    return max(key)[2]


def _camera_id(model, name, source):
    if name is None:
        return -1
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if cid < 0:
        raise ModelError(f"{source} has no camera named {name!r}; its cameras are "
                         f"{_names(model, mujoco.mjtObj.mjOBJ_CAMERA, model.ncam)}")
    return cid


def _site_ids(model, names, source):
    ids = []
    for name in names:
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ModelError(f"{source} has no site named {name!r} to trace; its sites are "
                             f"{_names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)}")
        ids.append(sid)
    return ids


def load_model(model_path) -> mujoco.MjModel:
    path = Path(model_path)
    if not path.is_file():
        raise ModelError(f"MJCF file not found: {path}")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        raise ModelError(f"MuJoCo could not compile {path}: {err}") from err
