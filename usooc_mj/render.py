"""Videos and stills of a study's Monte Carlo replay (`usooc render`).

Nothing is simulated here: the frames are drawn from trajectories already computed, the solution's
mean motion m(t) (drawn solid, in the model's own colours) and the joint positions of N sampled
Monte Carlo trials (semi-transparent ghosts, orange where ξ struck in that trial, blue where it did
not), interpolated linearly from the grid to the frame times. Traced sites leave a line behind each
trajectory; a caption names the study, α and the time, and a time bar marks the disturbance onset.

Layers:

    Panel                    one trajectory set (mean, trials, ξ) with its title and onset
    Renderer                 draws one frame of a Panel at time t into an RGB array; `project` maps
                             world points to pixels with the same camera (for tests)
    iter_frames / render_frames
                             frames of one or several Panels (a grid, in sync), from any MJCF model
    write_video / write_still
                             H.264 MP4 through mediapy (ffmpeg from imageio-ffmpeg), PNG
    panel_from_results, cmd_render
                             the `usooc render` front end on a study folder (usooc_mj.results)

Per-model settings live in the MJCF as a custom text element (all keys optional):

    <custom><text name="usooc_render" data="camera=top site=fingertip fps=60"/></custom>

    camera=NAME      the MJCF camera to film with (default: the model's first camera, else a free
                     camera framing the whole model)
    site=A,B         sites whose paths are traced (default: one site, on the deepest body of the tree
                     and farthest from its origin: the hand or fingertip of a limb)
    fps=F            frame rate of the video (default 60)
    ghost_alpha=A    opacity of the trial ghosts (default 0.3)
    headlight=H      diffuse and specular intensity of MuJoCo's headlight, 0-1 (default: the model's
                     <visual><headlight>)

`usooc render --camera/--fps` override them. Offscreen OpenGL comes from EGL (MUJOCO_GL=egl, the
default, also Mesa's software EGL on a machine with no GPU), or from OSMesa with MUJOCO_GL=osmesa.

Speed (software GL has no GPU to hide costs): shadows, reflections, skybox, haze and fog are off;
capsules and spheres use 16×8 facets where the MJCF keeps MuJoCo's default 28×16 (no visible
difference at 640×480, 2-3× faster); multisampling follows <visual><quality offsamples> (4 by
default: about 2.5× the time of `--samples 0`, for smooth edges); each trace segment is a line geom,
so ghost traces share a budget of GHOST_TRACE_BUDGET points. benchmarks/bench_render.py measures it.
"""

import dataclasses
import math
import os
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Optional, Sequence

import imageio_ffmpeg
import mediapy
import mujoco
import numpy as np

from .errors import ModelError
from .sweep import alpha_tag

# mediapy finds its ffmpeg on PATH; point it at imageio-ffmpeg's binary (a dependency), so that
# mediapy.read_video and write_video work on the clips with no ffmpeg installed by hand
mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())

RENDER_TEXT = "usooc_render"
DEFAULT_FPS = 60.0
STRUCK_RGB = (0.95, 0.38, 0.08)       # ghosts and traces of trials in which ξ struck
CALM_RGB = (0.12, 0.42, 0.95)         # ... and of those in which it did not
NOMINAL_TRACE_RGBA = (0.05, 0.05, 0.05, 1.0)   # on a light background; NOMINAL_TRACE_ON_DARK on a dark one
NOMINAL_TRACE_ON_DARK = (0.95, 0.95, 0.95, 1.0)
GHOST_SHRINK = 0.97                   # ghosts' geoms are drawn 3 % smaller: see Renderer.render
NOMINAL_TRACE_LIFT = 0.002            # m towards the camera, so ghost traces do not cover the mean's
MAX_TRACE_POINTS = 160                # points of the mean's trace (per site): caps its line geoms
GHOST_TRACE_BUDGET = 600              # points of all ghost traces together (each line geom costs time)
MIN_TRACE_POINTS = 16
FAST_SLICES = (16, 8)                 # capsule/sphere tessellation used where the MJCF keeps MuJoCo's (28, 16)
APT_EGL = "apt-get install -y --no-install-recommends libegl1 libgl1-mesa-dri"
APT_OSMESA = "apt-get install -y --no-install-recommends libosmesa6"
_G = mujoco.mjtGeom
_SHRINK = {int(g) for g in (_G.mjGEOM_SPHERE, _G.mjGEOM_CAPSULE, _G.mjGEOM_ELLIPSOID, _G.mjGEOM_CYLINDER,
                            _G.mjGEOM_BOX, _G.mjGEOM_MESH)}
_RENDER_FLAGS_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                     mujoco.mjtRndFlag.mjRND_SKYBOX, mujoco.mjtRndFlag.mjRND_HAZE, mujoco.mjtRndFlag.mjRND_FOG)


class RenderError(ValueError):
    """Bad input to the renderer (a missing α, too many trials, an unwritable path, no OpenGL)."""


# --------------------------------------------------------------------------------------------
# OpenGL context
# --------------------------------------------------------------------------------------------

_GL = {"backend": None, "context": None, "size": (0, 0)}


def gl_backend() -> str:
    """The offscreen OpenGL backend MUJOCO_GL asks for: 'egl' (also when unset), 'osmesa' or 'glfw'."""
    name = os.environ.get("MUJOCO_GL", "").strip().lower()
    if name in ("", "egl"):
        return "egl"
    if name in ("osmesa", "glfw", "glx"):
        return "glfw" if name == "glx" else name
    raise RenderError(f"MUJOCO_GL={name!r} cannot render offscreen here; use MUJOCO_GL=egl (the default) "
                      "or MUJOCO_GL=osmesa")


def _gl_error(backend: str, err: Exception) -> RenderError:
    if backend == "egl":
        return RenderError(
            f"no EGL device for offscreen rendering (MUJOCO_GL=egl, the default): {type(err).__name__}: {err}. "
            f"A machine with no GPU needs Mesa's software EGL: `{APT_EGL}` (Debian/Ubuntu); an NVIDIA GPU "
            f"needs its driver's EGL (libEGL_nvidia). Or fall back to OSMesa: `{APT_OSMESA}` and set "
            "MUJOCO_GL=osmesa.")
    if backend == "osmesa":
        return RenderError(f"OSMesa offscreen rendering failed (MUJOCO_GL=osmesa): {type(err).__name__}: {err}. "
                           f"Install it with `{APT_OSMESA}`, or unset MUJOCO_GL to use EGL ({APT_EGL}).")
    return RenderError(f"GLFW could not open an OpenGL context (MUJOCO_GL={backend}; it needs a display): "
                       f"{type(err).__name__}: {err}. On a headless machine unset MUJOCO_GL to use EGL.")


def gl_context(width: int, height: int):
    """Make an OpenGL context current (created once per process) and return it; RenderError if none."""
    backend = gl_backend()
    ctx = _GL["context"]
    if ctx is not None and _GL["backend"] == backend and (backend != "osmesa" or (
            _GL["size"][0] >= width and _GL["size"][1] >= height)):
        ctx.make_current()
        return ctx
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.glfw import GLContext
        size = (max(width, 1280), max(height, 960))
        ctx = GLContext(*size)
        ctx.make_current()
    except Exception as err:  # ImportError, OSError, RuntimeError, GLError: all mean "no usable GL"
        raise _gl_error(backend, err) from err
    _GL.update(backend=backend, context=ctx, size=size)
    return ctx


# --------------------------------------------------------------------------------------------
# Per-model settings
# --------------------------------------------------------------------------------------------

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
    elif model.ncam:
        s.camera = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, 0)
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


# --------------------------------------------------------------------------------------------
# Trajectories
# --------------------------------------------------------------------------------------------

@dataclass
class Panel:
    """What one panel shows: the mean motion and sampled trials on a time grid.

    t (K,) s · nominal_qpos (K, nq) · trial_qpos (n, K, nq) or None · trial_struck (n,) bool (ξ struck in
    that trial) · title (caption) · onset (s, the disturbance onset, marked on the time bar) or None.
    """

    t: np.ndarray
    nominal_qpos: np.ndarray
    trial_qpos: Optional[np.ndarray] = None
    trial_struck: Optional[np.ndarray] = None
    title: str = ""
    onset: Optional[float] = None
    spread: float = 1.0  # the trials are drawn at nominal + spread·(trial − nominal) ("deviations ×K")

    def checked(self, nq: int, source: str) -> "Panel":
        t = np.asarray(self.t, float)
        q = np.asarray(self.nominal_qpos, float)
        if t.ndim != 1 or len(t) < 2 or not np.all(np.diff(t) > 0):
            raise RenderError("t must be an increasing time grid of at least 2 points")
        if q.shape != (len(t), nq):
            raise RenderError(f"nominal_qpos has shape {q.shape}; {source} needs ({len(t)}, {nq}) on this grid")
        trials = np.zeros((0, len(t), nq)) if self.trial_qpos is None else np.asarray(self.trial_qpos, float)
        if trials.ndim != 3 or trials.shape[1:] != (len(t), nq):
            raise RenderError(f"trial_qpos has shape {trials.shape}; {source} needs (n, {len(t)}, {nq})")
        struck = (np.zeros(len(trials), bool) if self.trial_struck is None
                  else np.asarray(self.trial_struck, bool).reshape(-1))
        if len(struck) != len(trials):
            raise RenderError(f"trial_struck has {len(struck)} entries for {len(trials)} trials")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(trials))):
            raise RenderError("the trajectories hold NaN or Inf")
        if not (np.isfinite(self.spread) and self.spread > 0):
            raise RenderError(f"the spread factor must be > 0, got {self.spread}")
        return Panel(t, q, trials, struck, self.title, self.onset, float(self.spread))

    def enlarged(self, spread: float) -> "Panel":
        """This panel with each trial's deviation from the mean drawn `spread` times larger."""
        trials = None if self.trial_qpos is None else self.nominal_qpos + spread * (self.trial_qpos - self.nominal_qpos)
        return dataclasses.replace(self, trial_qpos=trials, spread=spread)


def interpolate(t: np.ndarray, q: np.ndarray, tf: np.ndarray) -> np.ndarray:
    """q (..., K, nq) on the grid t, linearly interpolated to the times tf (clamped to the grid)."""
    tf = np.clip(np.asarray(tf, float), t[0], t[-1])
    k = np.clip(np.searchsorted(t, tf, side="right") - 1, 0, len(t) - 2)
    w = ((tf - t[k]) / (t[k + 1] - t[k]))[:, None]
    return q[..., k, :] * (1 - w) + q[..., k + 1, :] * w


def frame_times(t0: float, t1: float, fps: float, slowmo: float = 1.0) -> np.ndarray:
    """Times of the frames of a clip from t0 to t1 s played at `fps`, `slowmo` times slower than real."""
    if not fps > 0 or not slowmo > 0:
        raise RenderError(f"the frame rate and the slow-motion factor must be > 0, got fps={fps}, slowmo={slowmo}")
    step = 1.0 / (fps * slowmo)
    return t0 + step * np.arange(int(math.floor((t1 - t0) / step + 1e-9)) + 1)


MIN_CLIP_S = 3.0     # s: a movement shorter than this plays slowed down by default (default_slowmo)
MIN_SPREAD_PX = 10   # px: the trials' spread at T below which their deviations are enlarged (auto_spread)
NICE_FACTORS = (1, 2, 3, 4, 5, 6, 8, 10, 15, 20, 30, 40, 50, 100, 200, 500, 1000)


def _nice_at_least(x: float) -> float:
    return next((f for f in NICE_FACTORS if f >= x - 1e-9), float(math.ceil(x)))


def default_slowmo(duration: float) -> float:
    """The slow-motion factor of a clip of a `duration` s movement: the smallest of NICE_FACTORS
    that makes it last at least MIN_CLIP_S (1 for a movement that long already)."""
    return _nice_at_least(MIN_CLIP_S / duration) if duration < MIN_CLIP_S else 1.0


def auto_spread(renderer: "Renderer", panel: Panel) -> float:
    """The factor, from NICE_FACTORS, by which the trials' deviations must be enlarged for the traced
    site's spread at T (the rms pixel distance of the trials from the mean, on `renderer`'s camera)
    to reach MIN_SPREAD_PX; 1 when it does already or when there are no trials or sites."""
    if panel.trial_qpos is None or not len(panel.trial_qpos) or not renderer.site_ids:
        return 1.0
    renderer.render(panel, float(panel.t[-1]))  # sets the camera of the last frame
    mean = renderer.project(renderer.site_positions(panel.nominal_qpos[-1]))
    trials = renderer.project(np.stack([renderer.site_positions(q[-1]) for q in panel.trial_qpos]))
    px = float(np.sqrt(np.mean(np.sum((trials - mean) ** 2, axis=-1))))
    return 1.0 if px >= MIN_SPREAD_PX else _nice_at_least(MIN_SPREAD_PX / max(px, 1e-6))


# --------------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------------

class Renderer:
    """Draws Panels of one MJCF model at width×height pixels through an offscreen OpenGL context.

    `render(panel, tf)` returns one frame (height, width, 3) uint8; `project(points)` gives the pixel
    (column, row) of world points with the camera of the last frame.
    """

    def __init__(self, model_path, width: int = 640, height: int = 480, camera: Optional[str] = None,
                 sites: Optional[Sequence[str]] = None, fps: Optional[float] = None, traces: bool = True,
                 samples: Optional[int] = None):
        self.model_path = Path(model_path)
        model = load_model(self.model_path)
        source = str(self.model_path)
        self.settings = model_settings(model, source)
        if camera is not None:
            self.settings.camera = camera or None
        if sites is not None:
            self.settings.sites = tuple(sites)
        if fps is not None:
            self.settings.fps = float(fps)
        if width < 16 or height < 16:
            raise RenderError(f"the image must be at least 16×16 pixels, got {width}×{height}")
        self.width, self.height = int(width), int(height)
        # Offscreen buffer large enough for the request (widths beyond <visual><global offwidth> raise).
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        # MuJoCo's default tessellation costs 2-3x the time in software GL and is not seen at this size
        q = model.vis.quality
        if (q.numslices, q.numstacks) == (28, 16):
            q.numslices, q.numstacks = FAST_SLICES
        if samples is not None:
            if samples < 0:
                raise RenderError(f"the multisample count must be ≥ 0, got {samples}")
            model.vis.quality.offsamples = int(samples)
        if self.settings.headlight is not None:
            model.vis.headlight.diffuse[:] = self.settings.headlight
            model.vis.headlight.specular[:] = self.settings.headlight
        self.model = model
        self.camera_id = _camera_id(model, self.settings.camera, source)
        self.site_ids = _site_ids(model, self.settings.sites, source)
        self.traces = bool(traces)
        self.data = mujoco.MjData(model)
        self.ghost = mujoco.MjData(model)
        self.opt = mujoco.MjvOption()
        self.ghost_opt = mujoco.MjvOption()  # ghosts: the moving bodies' geoms only, no sites
        self.ghost_opt.sitegroup[:] = 0
        self.pert = mujoco.MjvPerturb()
        self.cam = mujoco.MjvCamera()
        if self.camera_id >= 0:
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.cam.fixedcamid = self.camera_id
        else:
            mujoco.mj_forward(model, self.data)
            mujoco.mjv_defaultFreeCamera(model, self.cam)
        self._scene = None
        self._scene_size = 0
        self.gl = gl_context(self.width, self.height)
        scale = (mujoco.mjtFontScale.mjFONTSCALE_100 if self.height < 400 else
                 mujoco.mjtFontScale.mjFONTSCALE_150 if self.height < 900 else mujoco.mjtFontScale.mjFONTSCALE_200)
        self.context = mujoco.MjrContext(model, scale)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.viewport = mujoco.MjrRect(0, 0, self.width, self.height)
        self._pixels = np.empty((self.height, self.width, 3), np.uint8)
        self._trace_cache = {}
        self._nominal_trace_rgba = None  # chosen against the background at the first frame

    # -- scene ------------------------------------------------------------------------------------

    def _scene_for(self, ntraj: int, ntrace: int):
        m = self.model
        need = (ntraj + 1) * (m.ngeom + m.nsite + 2 * m.ntendon + 8) + ntrace + 64
        if self._scene is None or need > self._scene_size:
            self._scene = mujoco.MjvScene(m, maxgeom=need)
            self._scene_size = need
        return self._scene

    def _kinematics(self, d, q):
        d.qpos[:] = q
        if self.model.nq != self.model.nv:  # ball/free joints: interpolated quaternions need unit length
            mujoco.mj_normalizeQuat(self.model, d.qpos)
        mujoco.mj_kinematics(self.model, d)

    def _trace_points(self, panel: Panel, key):
        """Traced site positions on time grids (cached per panel): [(ts, P (T, nsite, 3)) per trajectory];
        the mean's on up to MAX_TRACE_POINTS times, the ghosts' on fewer (GHOST_TRACE_BUDGET in all)."""
        hit = self._trace_cache.get(key)
        if hit is not None:
            return hit
        t = panel.t
        n = len(panel.trial_qpos)
        out = []
        ghost_cap = max(MIN_TRACE_POINTS, min(MAX_TRACE_POINTS, GHOST_TRACE_BUDGET // max(n, 1)))
        for j, q in enumerate([panel.nominal_qpos] + list(panel.trial_qpos)):
            cap = MAX_TRACE_POINTS if j == 0 else ghost_cap
            ts = t if len(t) <= cap else np.linspace(t[0], t[-1], cap)
            qs = interpolate(t, q, ts)
            pts = np.empty((len(ts), len(self.site_ids), 3))
            for k in range(len(ts)):
                self._kinematics(self.ghost, qs[k])
                pts[k] = self.ghost.site_xpos[self.site_ids]
            out.append((ts, pts))
        self._trace_cache[key] = out
        return out

    def _add_line(self, scn, a, b, rgba, width):
        if scn.ngeom >= scn.maxgeom:
            return
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                            np.asarray(rgba, np.float32))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
        scn.ngeom += 1

    def render(self, panel: Panel, tf: float, total_time: Optional[float] = None, slowmo: float = 1.0,
               panel_key=None) -> np.ndarray:
        """One frame (height, width, 3) uint8 of `panel` (a checked Panel) at time tf s."""
        m, d, scn_alpha = self.model, self.data, self.settings.ghost_alpha
        n = len(panel.trial_qpos)
        ntrace = len(self.site_ids) * (MAX_TRACE_POINTS + GHOST_TRACE_BUDGET + (n + 1) * (MIN_TRACE_POINTS + 2)) \
            if self.traces else 0
        scn = self._scene_for(n, ntrace)
        q = interpolate(panel.t, np.concatenate([panel.nominal_qpos[None], panel.trial_qpos], axis=0), [tf])[:, 0]
        # the mean motion, solid, with everything else the model draws
        d.qpos[:] = q[0]
        if m.nq != m.nv:
            mujoco.mj_normalizeQuat(m, d.qpos)
        mujoco.mj_fwdPosition(m, d)
        mujoco.mjv_updateScene(m, d, self.opt, self.pert, self.cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
        for flag in _RENDER_FLAGS_OFF:
            scn.flags[flag] = 0
        # ghosts: the moving bodies' geoms at each trial's pose, recoloured and see-through
        for i in range(n):
            self._kinematics(self.ghost, q[1 + i])
            start = scn.ngeom
            mujoco.mjv_addGeoms(m, self.ghost, self.ghost_opt, self.pert, mujoco.mjtCatBit.mjCAT_DYNAMIC, scn)
            rgba = np.array((*(STRUCK_RGB if panel.trial_struck[i] else CALM_RGB), scn_alpha), np.float32)
            for j in range(start, scn.ngeom):
                g = scn.geoms[j]
                if int(g.type) in _SHRINK:  # just inside the mean's surface where they coincide
                    g.size[:] = np.asarray(g.size) * GHOST_SHRINK
                g.rgba[:] = rgba
                g.transparent = 1
                g.specular = 0.2
                g.emission = 0.15
                g.texid = -1
                g.matid = -1
        # traces of the traced sites up to tf
        if self.traces and self.site_ids:
            if self._nominal_trace_rgba is None:
                self._nominal_trace_rgba = self._trace_colour()
            paths = self._trace_points(panel, panel_key if panel_key is not None else id(panel))
            lift = -NOMINAL_TRACE_LIFT * np.array(scn.camera[0].forward)  # the mean's trace in front
            for j in range(n + 1):
                self._kinematics(self.ghost, q[j])
                now = self.ghost.site_xpos[self.site_ids]
                if j == 0:
                    rgba, width = self._nominal_trace_rgba, 3
                else:
                    rgba, width = (*(STRUCK_RGB if panel.trial_struck[j - 1] else CALM_RGB), 0.7), 2
                ts, pts = paths[j]
                upto = int(np.searchsorted(ts, tf, side="right"))
                for s in range(len(self.site_ids)):
                    path = np.concatenate([pts[:upto, s], now[s][None]], axis=0)
                    if j == 0:
                        path = path + lift
                    for a, b in zip(path[:-1], path[1:]):
                        self._add_line(scn, a, b, rgba, width)
        mujoco.mjr_render(self.viewport, scn, self.context)
        self._caption(panel, tf, total_time if total_time is not None else panel.t[-1], slowmo)
        mujoco.mjr_readPixels(self._pixels, None, self.viewport, self.context)
        return np.flipud(self._pixels).copy()

    def _trace_colour(self):
        """Black for the mean's trace on a light picture, white on a dark one (e.g. no floor)."""
        mujoco.mjr_render(self.viewport, self._scene, self.context)
        mujoco.mjr_readPixels(self._pixels, None, self.viewport, self.context)
        return NOMINAL_TRACE_ON_DARK if self._pixels.mean() < 90 else NOMINAL_TRACE_RGBA

    def _caption(self, panel: Panel, tf, total, slowmo):
        con, W, H = self.context, self.width, self.height
        font = mujoco.mjtFont.mjFONT_NORMAL
        lines = [panel.title or self.model_path.stem, f"t = {tf:.3f} s"]
        if slowmo != 1:
            lines[-1] += f"   ({slowmo:g}x slower)"
        if panel.spread != 1:
            lines.append(f"deviations x{panel.spread:g}")
        mujoco.mjr_overlay(font, mujoco.mjtGridPos.mjGRID_TOPLEFT, self.viewport, "\n".join(lines), "", con)
        struck = int(np.sum(panel.trial_struck))
        legend = ["mean: solid"]
        if len(panel.trial_struck):
            legend += [f"xi struck: {struck}", f"xi not struck: {len(panel.trial_struck) - struck}"]
        fh = max(12, int(con.charHeight * 1.25))
        lw = max(8 + con.charWidth[ord("x")] * max(len(s) for s in legend), W // 5)
        colours = [(0.1, 0.1, 0.1), STRUCK_RGB, CALM_RGB]
        for k, (text, rgb) in enumerate(zip(legend, colours)):
            rect = mujoco.MjrRect(W - lw - 4, H - 4 - (k + 1) * fh, lw, fh)
            mujoco.mjr_label(rect, font, text, 1, 1, 1, 0.75, *rgb, con)
        # time bar: elapsed part, onset tick, and a label that turns red once ξ may act
        x0, bw, bh, y0 = W // 20, W - 2 * (W // 20), max(4, H // 80), max(6, H // 40)
        span = max(total - panel.t[0], 1e-12)
        mujoco.mjr_rectangle(mujoco.MjrRect(x0, y0, bw, bh), 0.75, 0.75, 0.75, 0.9)
        done = int(round(bw * np.clip((tf - panel.t[0]) / span, 0, 1)))
        if done:
            mujoco.mjr_rectangle(mujoco.MjrRect(x0, y0, done, bh), 0.3, 0.3, 0.3, 1)
        if panel.onset is not None and panel.t[0] <= panel.onset <= total:
            xo = x0 + int(round(bw * (panel.onset - panel.t[0]) / span))
            mujoco.mjr_rectangle(mujoco.MjrRect(xo - 2, y0 - bh, 4, 3 * bh), 0.85, 0.1, 0.1, 1)
            on = tf >= panel.onset
            text = f"xi onset {panel.onset:.2f} s" + (" - acting" if on else "")
            tw = 8 + con.charWidth[ord("x")] * len(text)
            lx = int(np.clip(xo - tw // 2, 0, W - tw))
            mujoco.mjr_label(mujoco.MjrRect(lx, y0 + 2 * bh, tw, fh), font, text, 1, 1, 1, 0.75,
                             *((0.85, 0.05, 0.05) if on else (0.3, 0.3, 0.3)), con)

    # -- geometry for tests -----------------------------------------------------------------------

    def project(self, points) -> np.ndarray:
        """Pixel coordinates (column, row; row 0 at the top) of world points (…, 3), with the camera
        of the last rendered frame (MuJoCo's OpenGL camera: perspective frustum, aspect of the image)."""
        if self._scene is None:
            raise RuntimeError("render a frame first")
        cam = mujoco.mjv_averageCamera(self._scene.camera[0], self._scene.camera[1])  # the two eyes' mean
        pos, fwd, up = np.array(cam.pos), np.array(cam.forward), np.array(cam.up)
        right = np.cross(fwd, up)
        rel = np.asarray(points, float) - pos
        x, y, z = rel @ right, rel @ up, rel @ fwd
        near, bottom, top = cam.frustum_near, cam.frustum_bottom, cam.frustum_top
        half = 0.5 * (top - bottom) * self.width / self.height
        left = cam.frustum_center - half
        if cam.orthographic:
            xn, yn = x, y
        else:
            xn, yn = x * near / z, y * near / z
        col = (xn - left) / (2 * half) * self.width
        row = (1 - (yn - bottom) / (top - bottom)) * self.height
        return np.stack([col, row], axis=-1)

    def site_positions(self, qpos, site: Optional[str] = None) -> np.ndarray:
        """World position of `site` (default: the first traced site) at joint positions qpos (nq,)."""
        if site is None and not self.site_ids:
            raise RenderError(f"{self.model_path} has no site to locate; name one")
        sid = self.site_ids[0] if site is None else _site_ids(self.model, [site], str(self.model_path))[0]
        self._kinematics(self.ghost, np.asarray(qpos, float))
        return self.ghost.site_xpos[sid].copy()

    def close(self):
        """Free the OpenGL context (also on leaving a `with Renderer(...) as r:` block)."""
        if self.context is not None:
            self.context.free()
            self.context = None

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc):
        self.close()


# --------------------------------------------------------------------------------------------
# Clips
# --------------------------------------------------------------------------------------------

def _tile(images, cols):
    rows = -(-len(images) // cols)
    h, w = images[0].shape[:2]
    out = np.full((rows * h, cols * w, 3), 255, np.uint8)
    for i, im in enumerate(images):
        r, c = divmod(i, cols)
        out[r * h:(r + 1) * h, c * w:(c + 1) * w] = im
    return out


def grid_columns(npanels: int) -> int:
    return min(npanels, 3) if npanels != 4 else 2


def iter_frames(model_path, panels, times=None, *, fps=None, slowmo=1.0, width=640, height=480, camera=None,
                sites=None, traces=True, renderer: Optional[Renderer] = None) -> Iterator[np.ndarray]:
    """Frames of one Panel or of several side by side (a grid, ≤ 3 per row, all at the same times).

    `times` (s) default to real time at the model's frame rate (or `fps`), `slowmo` times slower,
    from the first to the last grid time. Each frame is (rows·height, cols·width, 3) uint8.
    """
    r = renderer or Renderer(model_path, width, height, camera=camera, sites=sites, fps=fps, traces=traces)
    panels = [panels] if isinstance(panels, Panel) else list(panels)
    if not panels:
        raise RenderError("nothing to render: no panel")
    panels = [p.checked(r.model.nq, str(r.model_path)) for p in panels]
    r._trace_cache.clear()
    t0 = min(p.t[0] for p in panels)
    t1 = max(p.t[-1] for p in panels)
    if times is None:
        times = frame_times(t0, t1, r.settings.fps, slowmo)
    cols = grid_columns(len(panels))
    try:
        for tf in np.atleast_1d(times):
            images = [r.render(p, float(tf), total_time=t1, slowmo=slowmo, panel_key=k) for k, p in enumerate(panels)]
            yield images[0] if len(images) == 1 else _tile(images, cols)
    finally:
        if renderer is None:
            r.close()


def render_frames(model_path, t, nominal_qpos, trial_qpos=None, trial_struck=None, *, times=None, fps=None,
                  slowmo=1.0, width=640, height=480, camera=None, sites=None, title="", onset=None,
                  traces=True) -> np.ndarray:
    """All frames (F, height, width, 3) uint8 of one trajectory set on any MJCF model.

    t (K,) · nominal_qpos (K, nq) drawn solid · trial_qpos (n, K, nq) ghosts · trial_struck (n,) bool.
    """
    panel = Panel(t, nominal_qpos, trial_qpos, trial_struck, title, onset)
    return np.stack(list(iter_frames(model_path, panel, times, fps=fps, slowmo=slowmo, width=width,
                                     height=height, camera=camera, sites=sites, traces=traces)))


def write_video(path, frames, fps: float, progress: Optional[Callable[[int, int], None]] = None,
                total: Optional[int] = None) -> int:
    """Encode frames (an iterable of equal RGB arrays) to H.264 MP4 with mediapy; returns the count."""
    count, writer = 0, None
    try:
        for frame in frames:
            if writer is None:
                h, w = frame.shape[:2]
                if h % 2 or w % 2:
                    raise RenderError(f"H.264 needs an even width and height; the frames are {w}×{h}")
                writer = mediapy.VideoWriter(path, shape=(h, w), fps=fps, codec="h264", crf=23)
                writer.__enter__()
            writer.add_image(frame)
            count += 1
            if progress:
                progress(count, total)
    finally:
        if writer is not None:
            writer.__exit__(None, None, None)
    return count


def write_still(path, image):
    mediapy.write_image(path, image)


# --------------------------------------------------------------------------------------------
# Synthetic trajectories (tests, the benchmark, a model without a solved study)
# --------------------------------------------------------------------------------------------

def demo_panel(model_path, n: int = 20, T: float = 0.5, K: int = 51, alpha: float = 0.5,
               onset: Optional[float] = None, seed: int = 0, title: str = "",
               keyframes: Optional[Sequence[str]] = None) -> Panel:
    """A made-up replay of `model_path`: every hinge/slide joint moves by minimum jerk across 60 % of
    its range (±0.6 rad or m when unlimited), or between two MJCF keyframes (`keyframes` = (start,
    end) names); trials scatter around it and, where ξ struck (with probability α), swerve after
    `onset` (default 0.8·T). Not a solution of anything: for tests, benchmarks and previews."""
    model = load_model(model_path)
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T, K)
    onset = 0.8 * T if onset is None else onset
    s = t / T
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    q = np.tile(model.qpos0, (K, 1))
    moved = []
    for j in range(model.njnt):
        if int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            continue
        a = model.jnt_qposadr[j]
        lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-1.0, 1.0)
        if keyframes is None:
            mid, half = 0.5 * (lo + hi), 0.3 * (hi - lo)
            q0, q1 = mid - half, mid + half
        else:
            q0, q1 = (model.key(k).qpos[a] for k in keyframes)
            half = max(0.5 * abs(q1 - q0), 0.1 * (hi - lo))
        q[:, a] = q0 + (q1 - q0) * mj
        moved.append((a, half))
    struck = rng.random(n) < alpha
    trials = np.repeat(q[None], n, axis=0)
    push = np.clip((t - onset) / max(T - onset, 1e-9), 0, None) ** 2
    for a, half in moved:
        trials[:, :, a] += 0.05 * half * rng.standard_normal((n, 1)) * s
        trials[:, :, a] += np.where(struck, 1, 0)[:, None] * 0.4 * half * push * rng.uniform(0.5, 1.0, (n, 1))
    return Panel(t, q, trials, struck, title or f"{Path(model_path).stem} (synthetic)", onset)


# --------------------------------------------------------------------------------------------
# `usooc render`
# --------------------------------------------------------------------------------------------

def resolve_model(results) -> Path:
    """The study's MJCF: the recorded path, else the shipped model of the same file name. Warns on
    stderr, naming both hashes, when that file's SHA-256 is not the one the study recorded."""
    from . import mjmodels
    from .fingerprint import file_sha256

    recorded = results.model_path
    if recorded.is_file():
        path = recorded
    else:
        try:
            path = mjmodels.path(recorded.stem)
        except FileNotFoundError:
            path = None
        if path is None or not path.is_file():
            raise RenderError(f"the study's model {recorded} does not exist (moved?) and no shipped model has "
                              "that name")
        print(f"note: {recorded} is gone; rendering with the shipped {path}", file=sys.stderr)
    sha = file_sha256(path)
    if results.model_sha256 is not None and sha != results.model_sha256:
        print(f"warning: {path} has changed since the study ran (SHA-256 {sha}, recorded {results.model_sha256}); "
              "the replay is drawn on the model as it is now", file=sys.stderr)
    return path


def panel_from_results(results, alpha: float, trials: int, title: Optional[str] = None) -> Panel:
    """The mean motion and the first `trials` Monte Carlo trials of α from a StudyResults folder."""
    try:
        sol = results.solution(alpha)
        mc = results.montecarlo(alpha)
    except KeyError as err:
        raise RenderError(str(err.args[0]) if err.args else str(err)) from None
    if trials < 0:
        raise RenderError(f"--trials must be ≥ 0, got {trials}")
    if trials > mc.n:
        raise RenderError(f"α = {alpha:g} has {mc.n} simulated trials in {results.folder}; --trials {trials} "
                          f"asks for more (use --trials ≤ {mc.n}, or rerun the study with --rollouts {trials})")
    nq = mc.qpos.shape[2]
    if not np.allclose(sol.t, mc.t):
        raise RenderError(f"α = {alpha:g}: the solution and its Monte Carlo replay are on different grids")
    struck = np.any(np.asarray(mc.xi[:trials]) != 0, axis=1)
    onset = results.summary.get("inputs", {}).get("disturbance_onset_s")
    return Panel(mc.t, sol.m[:, :nq], mc.qpos[:trials], struck,
                 title or f"{results.study}   alpha = {alpha:g}", onset)


def _check_writable(path: Path, kinds: Sequence[str], what: str):
    if path.suffix.lower() not in kinds:
        raise RenderError(f"{what} {path} must end in {' or '.join(kinds)}")
    if path.is_dir():
        raise RenderError(f"cannot write {what} {path}: it is a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        existed = path.exists()
        with open(path, "ab"):
            pass
        if not existed:
            path.unlink()
    except OSError as err:
        raise RenderError(f"cannot write {what} {path}: {err.strerror or err}") from None


class _Progress:
    """Progress on stderr: a rewritten line on a terminal, a line every 10 % otherwise."""

    def __init__(self, label, stream=None):
        self.label, self.stream, self.start, self.last = label, stream or sys.stderr, None, -1

    def __call__(self, done, total):
        now = time.perf_counter()
        if self.start is None:  # the rate leaves out the first frame (start-up of ffmpeg and the scene)
            self.start = now
        rate = f", {(done - 1) / (now - self.start):.1f} frames/s" if done > 1 else ""
        msg = f"{self.label}: frame {done}/{total}{rate}"
        if self.stream.isatty():
            print("\r" + msg, end="\n" if done == total else "", file=self.stream, flush=True)
        else:
            decile = int(10 * done / total)
            if decile != self.last or done == total:
                self.last = decile
                print(msg, file=self.stream, flush=True)


def cmd_render(args) -> int:
    """`usooc render RESULTS --alpha ... [--out X.mp4 | --still X.png --time T]`; returns an exit code."""
    from .results import StudyResults

    folder = Path(args.results)
    if not folder.is_dir():
        raise RenderError(f"results folder {folder} does not exist; run `usooc study NAME --out {folder}` first")
    results = StudyResults(folder)
    alphas = list(args.alpha)
    if not alphas:
        raise RenderError("--alpha needs at least one value")
    if args.layout == "single" and len(alphas) > 1:
        raise RenderError(f"--layout single shows one α; for {alphas} use --layout grid")
    for a in alphas:  # every α must be there before anything is drawn
        try:
            results.record(a)
        except KeyError as err:
            raise RenderError(err.args[0]) from None
    panels = [panel_from_results(results, a, args.trials) for a in alphas]
    model_path = resolve_model(results)
    still = Path(args.still) if args.still else None
    out = Path(args.out) if args.out else None
    if still is None and out is None:
        out = Path("renders") / f"{results.study}_{'_'.join(alpha_tag(a) for a in alphas)}.mp4"
    if out is not None:
        _check_writable(out, (".mp4",), "the video")
    if still is not None:
        _check_writable(still, (".png", ".jpg", ".jpeg"), "the still")
    if args.time is not None and still is None:
        raise RenderError("--time sets the time of a still; give --still FILE.png")
    if args.slowmo is not None and not args.slowmo > 0:
        raise RenderError(f"--slowmo must be > 0, got {args.slowmo}")
    if args.spread is not None and not args.spread > 0:
        raise RenderError(f"--spread must be > 0, got {args.spread}")
    if args.fps is not None and not args.fps > 0:
        raise RenderError(f"--fps must be > 0, got {args.fps}")
    if out is not None and (args.width % 2 or args.height % 2):
        raise RenderError(f"H.264 needs an even --width and --height, got {args.width}×{args.height}")
    t0, t1 = min(p.t[0] for p in panels), max(p.t[-1] for p in panels)
    slowmo = default_slowmo(t1 - t0) if args.slowmo is None else args.slowmo
    ts = t1 if args.time is None else args.time
    if not t0 - 1e-9 <= ts <= t1 + 1e-9:
        raise RenderError(f"--time {ts} is outside the movement, [{t0:g}, {t1:g}] s")
    with Renderer(model_path, args.width, args.height, camera=args.camera, fps=args.fps,
                  samples=getattr(args, "samples", None)) as renderer:
        fps = renderer.settings.fps
        spread = args.spread if args.spread is not None else max(auto_spread(renderer, p) for p in panels)
        panels = [p.enlarged(spread) for p in panels]
        if args.spread is None and spread != 1:
            print(f"the trials' spread at T is under {MIN_SPREAD_PX} px: their deviations from the mean are drawn "
                  f"×{spread:g} (--spread K to choose, --spread 1 for true size)")
        if still is not None:
            image = next(iter_frames(model_path, panels, [ts], slowmo=slowmo, renderer=renderer))
            write_still(still, image)
            print(f"still: {still} ({image.shape[1]}×{image.shape[0]}, t = {ts:.3f} s)")
        if out is not None:
            times = frame_times(t0, t1, fps, slowmo)
            frames = iter_frames(model_path, panels, times, slowmo=slowmo, renderer=renderer)
            n = write_video(out, frames, fps, _Progress(f"rendering {out.name}"), len(times))
            print(f"video: {out} ({n} frames at {fps:g} fps, {n / fps:.2f} s"
                  + (f", {slowmo:g}x slow motion" if slowmo != 1 else "") + ")")
    return 0


def _demo_main(argv=None):
    """`python -m usooc_mj.render MODEL OUT.png|OUT.mp4 [--time T] [--keyframes A,B]`: a synthetic preview
    (demo_panel) of a model's framing, traces and ghosts, with no study needed."""
    import argparse

    from . import mjmodels

    p = argparse.ArgumentParser(prog="python -m usooc_mj.render", description=_demo_main.__doc__.split(":")[0])
    p.add_argument("model", help="a shipped model name or an MJCF path")
    p.add_argument("out", help="OUT.png for a still, OUT.mp4 for a clip")
    p.add_argument("--time", type=float, default=0.45, help="time of the still (default 0.45 s)")
    p.add_argument("--keyframes", help="start,end keyframe names to move between")
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    args = p.parse_args(argv)
    path = Path(args.model) if args.model.endswith(".xml") else mjmodels.path(args.model)
    keys = args.keyframes.split(",") if args.keyframes else None
    panel = demo_panel(path, n=args.trials, keyframes=keys)
    out = Path(args.out)
    if out.suffix.lower() == ".mp4":
        _check_writable(out, (".mp4",), "the video")
        with Renderer(path, args.width, args.height) as r:
            write_video(out, iter_frames(path, panel, renderer=r), r.settings.fps)
    else:
        _check_writable(out, (".png", ".jpg", ".jpeg"), "the still")
        write_still(out, next(iter_frames(path, panel, [args.time], width=args.width, height=args.height)))
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(_demo_main())
