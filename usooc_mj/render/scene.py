"""What is drawn: Panels (a mean motion and sampled trials on a time grid), the frame times, the
Renderer that draws one frame of a Panel (ghosts, traces, captions, the time bar) and the frames
of one or several Panels in sync; made-up Panels for previews and tests (`demo_panel`)."""

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, List, Optional, Sequence, Tuple

import mujoco
import numpy as np

from ..profiles import minimum_jerk
from . import captions as cap
from .framing import FreeCamera, _geom_corners, drawn_geoms, fit, moving_bodies, swept_points, view_direction
from .ghostmesh import GHOST_FACES, with_ghost_meshes
from .gl import gl_context, software_gl
from .settings import (CALM_RGB, FAST_SLICES, GHOST_GAP, GHOST_TRACE_BUDGET, MAX_TRACE_POINTS, MEAN_OVERLAY_ALPHA,
                       MIN_TRACE_POINTS, NEARER_STEP, NOMINAL_TRACE_ON_DARK, NOMINAL_TRACE_RGBA, STRUCK_RGB,
                       _RENDER_FLAGS_OFF, RenderError, _camera_id, _site_ids, load_model, model_settings)

CAPTION_SAMPLES = 24  # grid times per trajectory at which the moving bodies are projected to place the captions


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


@dataclass(frozen=True)
class _Nearer:
    """Moves world points towards the eye along their lines of sight, so that they are drawn in
    front of what they were behind with their picture unchanged: scaled by `scale` about the eye
    (a perspective camera), or shifted `shift` m along the view (an orthographic one)."""

    eye: np.ndarray
    forward: np.ndarray
    scale: float = 1.0
    shift: float = 0.0
    depth: float = 0.0  # m, the depth the moved points end up in front of
    orthographic: bool = False

    @staticmethod
    def over(eye, forward, mean_near: float, ghost_far: float, near_plane: float, orthographic: bool) -> "_Nearer":
        """What puts points at depths up to `ghost_far` (m along the view) GHOST_GAP of the depth in
        front of `mean_near`, the nearest depth of the mean's moving bodies (and no nearer than
        twice the near clipping plane); nothing where they are in front already."""
        target = (1 - GHOST_GAP) * mean_near
        none = _Nearer(eye, forward, depth=mean_near, orthographic=orthographic)
        if ghost_far <= target or ghost_far <= 0:
            return none
        if orthographic:
            return dataclasses.replace(none, shift=ghost_far - target)
        return dataclasses.replace(none, scale=max(target / ghost_far, 2 * near_plane / ghost_far, 1e-3))

    def ahead(self, share: float) -> "_Nearer":
        """The same move and then `share` of the depth nearer still."""
        if self.orthographic:
            return dataclasses.replace(self, shift=self.shift + share * self.depth)
        return dataclasses.replace(self, scale=self.scale * (1 - share))

    def points(self, p: np.ndarray) -> np.ndarray:
        """World points (…, 3) m, moved."""
        return self.eye + self.scale * (np.asarray(p, float) - self.eye) - self.shift * self.forward

    def move(self, g) -> None:
        """Move a scene geom (mjvGeom), its size with it (through its frame's scale)."""
        g.pos[:] = self.points(np.asarray(g.pos, float))
        if self.scale != 1.0:
            g.mat[:] = self.scale * np.asarray(g.mat)


def frame_and_place(renderer: "Renderer", panels: Sequence[Panel], spread: Optional[float] = None,
                    slowmo: float = 1.0) -> Tuple[List[Panel], float]:
    """(the Panels as they are to be drawn, the factor K of their deviations): frames `renderer`'s
    camera on the checked `panels` (Renderer.frame), places their captions (Renderer.place_captions),
    enlarges every trial's deviation from the mean K times (`spread`, or the largest `auto_spread`
    of the panels on that view) and places the captions again for the enlarged trials (which may
    zoom the view out further: K is the one chosen before). What `usooc render` draws, and what a
    caller that draws several Panels to compare calls once for all of them; the caption says
    "deviations xK" where K != 1."""
    panels = [p.checked(renderer.model.nq, str(renderer.model_path)) for p in panels]
    renderer.frame(panels)
    renderer.place_captions(panels, slowmo)
    k = spread if spread is not None else max(auto_spread(renderer, p) for p in panels)
    shown = [p.enlarged(k) for p in panels]
    renderer.place_captions(shown, slowmo)
    return shown, float(k)


class Renderer:
    """Draws Panels of one MJCF model at width×height pixels through an offscreen OpenGL context.

    `render(panel, tf)` returns one frame (height, width, 3) uint8; `project(points)` gives the pixel
    (column, row) of world points with the camera of the last frame; `caption_boxes` the boxes the
    last frame's captions were drawn in (captions.Box: left, top, right, bottom px, row 0 at the top),
    by name: "caption" (the title, the time, the deviations' magnification, the time bar and the
    disturbance's onset) and "legend"; `layout` where they go (captions.Layout). With captions=False
    none are drawn. The ghosts are drawn over the mean motion, each trial's geoms scaled about the
    eye (which leaves their picture as it is) to lie nearer than the mean's moving bodies, and the
    mean's moving bodies once more over them, see-through, so that both show.
    """

    def __init__(self, model_path, width: int = 640, height: int = 480, camera: Optional[str] = None,
                 sites: Optional[Sequence[str]] = None, fps: Optional[float] = None, traces: bool = True,
                 samples: Optional[int] = None, free: Optional[FreeCamera] = None, hide_static: bool = False,
                 ghost_faces: int = GHOST_FACES, captions: bool = True):
        self.model_path = Path(model_path)
        model = load_model(self.model_path)
        model, self.ghost_meshes = with_ghost_meshes(self.model_path, model, ghost_faces)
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
        if samples is not None and samples < 0:
            raise RenderError(f"the multisample count must be ≥ 0, got {samples}")
        if self.settings.headlight is not None:
            model.vis.headlight.diffuse[:] = self.settings.headlight
            model.vis.headlight.specular[:] = self.settings.headlight
        self.model = model
        self._fovy = (float(model.vis.global_.fovy), np.array(model.cam_fovy, copy=True))  # as written
        self.zoom = 1.0           # the picture's scale about its centre, < 1 where captions need room
        self.captions = bool(captions)
        self.layout = cap.Layout()
        self.caption_boxes = {}   # name → box of the last frame's captions
        self._placed_for = set()  # "caller" once place_captions() is called, else the (panel id, slowmo, total) placed
        self._caption_sizes = None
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
        self.free = free if free is not None else FreeCamera()
        if self.free.given() and self.camera_id >= 0:
            raise RenderError(f"--camera {self.settings.camera} is a camera of the model; --azimuth, --elevation, "
                              "--distance and --lookat set a free camera instead: give one or the other")
        if self.camera_id >= 0:
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.cam.fixedcamid = self.camera_id
        else:
            mujoco.mj_forward(model, self.data)
            mujoco.mjv_defaultFreeCamera(model, self.cam)
        self.hide_static = bool(hide_static)
        self._static_rgba = np.array(model.geom_rgba, copy=True)  # the geoms' colours as written
        self.moving = None        # (nbody,) bool, the bodies the replay moves: set by frame()
        self._framed_on = None    # "caller" once frame() is called, else the Panel last framed
        self._still_geoms = self._ghostless_geoms = self._moving_drawn = np.zeros(0, int)
        self._carriers = {ghost.carrier: ghost for ghost in self.ghost_meshes.values()}
        self._scene = None
        self._scene_size = 0
        self.gl = gl_context(self.width, self.height)
        if samples is not None:
            model.vis.quality.offsamples = int(samples)
        elif software_gl():  # on the CPU, 4× multisampling costs 2-2.5× the frame (bench_render.py)
            model.vis.quality.offsamples = 0
        font = getattr(mujoco.mjtFontScale, f"mjFONTSCALE_{cap.font_scale(self.height)}")
        self.context = mujoco.MjrContext(model, font)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.viewport = mujoco.MjrRect(0, 0, self.width, self.height)
        self._pixels = np.empty((self.height, self.width, 3), np.uint8)
        self._trace_cache = {}
        self._nominal_trace_rgba = None  # chosen against the background at the first frame

    # -- camera and what moves ----------------------------------------------------------------------

    def frame(self, panels) -> None:
        """Find the bodies that the Panels' trajectories move (mean motion and every trial, over the
        whole replay) and, unless the model's camera is used, point the free camera at them: the
        FreeCamera's given values, the others framed (framing.view_direction, framing.fit). With
        hide_static the geoms of the bodies that never move are not drawn; ghosts are drawn of the
        moving bodies only. The view then holds for every frame drawn after; without a call, each
        new Panel that `render` gets is framed on its own."""
        self._frame(panels)
        self._framed_on = "caller"

    def _frame(self, panels) -> None:
        panels = [panels] if isinstance(panels, Panel) else list(panels)
        m = self.model
        self._set_zoom(1.0)
        self._placed_for = set()
        trajectories = [q for p in panels for q in [p.nominal_qpos] + list(p.trial_qpos if p.trial_qpos is not None
                                                                             else [])]
        self.moving = moving_bodies(m, trajectories)
        self._still_geoms = np.flatnonzero(~self.moving[m.geom_bodyid])
        self._moving_drawn = np.flatnonzero(self.moving[m.geom_bodyid] & drawn_geoms(m, self.opt))
        others = [g for ghost in self.ghost_meshes.values() for g in ghost.others]
        self._ghostless_geoms = np.union1d(self._still_geoms, np.asarray(others, int))
        self._show_still_geoms()
        if self.camera_id >= 0:
            return
        f = self.free
        azimuth, elevation = f.azimuth, f.elevation
        lookat, distance = f.lookat, f.distance
        if None in (azimuth, elevation, lookat, distance):
            bodies = self.moving if self.moving.any() else np.arange(m.nbody) > 0
            points = swept_points(m, trajectories, bodies)
            if points.shape[1] == 0:  # nothing to frame: MuJoCo's view of the whole model
                points = None
            if points is not None and (azimuth is None or elevation is None):
                still = swept_points(m, trajectories[:1], ~bodies, samples=1)
                still = still.reshape(-1, 3).mean(axis=0) if still.shape[1] else None
                az, el = view_direction(points, still)
                azimuth = az if azimuth is None else azimuth
                elevation = el if elevation is None else elevation
            if points is not None and (lookat is None or distance is None):
                centre, reach = fit(points, azimuth if azimuth is not None else self.cam.azimuth,
                                    elevation if elevation is not None else self.cam.elevation,
                                    float(m.vis.global_.fovy), self.width / self.height)
                lookat = centre if lookat is None else lookat
                distance = reach if distance is None else distance
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        for name, value in (("azimuth", azimuth), ("elevation", elevation), ("distance", distance)):
            if value is not None:
                setattr(self.cam, name, float(value))
        if lookat is not None:
            self.cam.lookat[:] = np.asarray(lookat, float)

    # -- captions -----------------------------------------------------------------------------------

    def place_captions(self, panels, slowmo: float = 1.0, total_time: Optional[float] = None) -> cap.Layout:
        """Choose where the captions of these Panels (as they will be drawn: checked, enlarged) go,
        off their moving bodies over the whole replay (captions.choose), with the camera as framed;
        zoom the view out (a wider field of view) where no arrangement is free at full size. The
        layout then holds for every frame drawn after; without a call, each new Panel that
        `render` gets is placed on its own. Returns the layout (its zoom included)."""
        panels = [panels] if isinstance(panels, Panel) else list(panels)
        self._place(panels, slowmo, total_time, zoom=True)
        self._placed_for = "caller"
        return self.layout

    def _place(self, panels, slowmo, total_time, zoom: bool):
        """Choose the layout for `panels`: the corners, and with `zoom` the zoom the view needs
        (else the corners at the current view, wherever the bodies leave them)."""
        if self._framed_on is None:
            self.frame(panels)
        total = max(p.t[-1] for p in panels) if total_time is None else total_time
        if self._placed_for != "caller":
            self._placed_for = {(id(p), slowmo, total) for p in panels}
        self._caption_sizes = cap.sizes(self.context, [self._title(p) for p in panels],
                                        [p.trial_struck for p in panels], [p.onset for p in panels], total, slowmo,
                                        max(p.spread for p in panels))
        if zoom:
            self._set_zoom(1.0)
        # a wider field of view scales the picture about its principal point: the outlines with it
        outlines = cap.Outlines(*self.moving_outlines(panels), edges=cap.BOX_EDGES)
        layout = cap.choose(outlines, self._caption_sizes, self.width, self.height, cap.ZOOMS if zoom else (1.0,))
        self._set_zoom(self.zoom * layout.zoom)
        self.layout = cap.Layout(layout.caption, layout.legend, self.zoom, layout.clear)

    def moving_outlines(self, panels) -> tuple:
        """(outlines (N, 8, 2) px, centre (2,) px): the projected corners (column, row; row 0 at the
        top) of the bounding box of each drawn geom of the moving bodies at CAPTION_SAMPLES times of
        every trajectory of `panels`, with the current camera (each geom's picture lies in the convex
        hull of its 8); and the picture's principal point. (0, 8, 2) when nothing moves."""
        m = self.model
        trajectories = [q for p in panels for q in [p.nominal_qpos] + list(p.trial_qpos if p.trial_qpos is not None
                                                                             else [])]
        self._camera_at(trajectories[0][0])
        cam = self._eye()
        centre = self.project(np.asarray(cam.pos) + np.asarray(cam.forward))
        moving = self.moving if self.moving is not None else np.zeros(m.nbody, bool)
        geoms = np.flatnonzero(moving[m.geom_bodyid])
        keep = drawn_geoms(m, self.opt)[geoms]
        if not keep.any():
            return np.zeros((0, 8, 2)), centre
        corners = swept_points(m, trajectories, moving, CAPTION_SAMPLES)
        corners = corners.reshape(len(corners), len(geoms), 8, 3)[:, keep]
        return self.project(corners).reshape(-1, 8, 2), centre

    def _camera_at(self, qpos):
        """The scene's camera as it is with the model at qpos (a fixed camera may ride on a body)."""
        m, d = self.model, self.data
        scn = self._scene_for(0, 0)
        self._kinematics(d, qpos)
        mujoco.mj_camlight(m, d)
        mujoco.mjv_updateCamera(m, d, self.cam, scn)

    def _eye(self):
        """The camera of the last scene: the mean of its two eyes (MuJoCo's stereo pair)."""
        return mujoco.mjv_averageCamera(self._scene.camera[0], self._scene.camera[1])

    def _set_zoom(self, zoom: float) -> None:
        """Widen the field of view as written (the model camera's, or the free camera's) so that the
        picture shrinks by `zoom` (≤ 1) about its centre."""
        m = self.model
        fovy, cam_fovy = self._fovy

        def wider(f, orthographic):  # a perspective view's degrees, or an orthographic view's extent
            return f / zoom if orthographic else float(np.degrees(2 * np.arctan(np.tan(np.radians(f) / 2) / zoom)))

        m.cam_fovy[:] = cam_fovy
        m.vis.global_.fovy = fovy
        if self.camera_id >= 0:
            m.cam_fovy[self.camera_id] = wider(cam_fovy[self.camera_id], int(m.cam_projection[self.camera_id]) != 0)
        else:
            m.vis.global_.fovy = wider(fovy, bool(m.vis.global_.orthographic))
        self.zoom = float(zoom)

    def _title(self, panel: Panel) -> str:
        return panel.title or self.model_path.stem

    def _show_still_geoms(self):
        """The geoms of the bodies that do not move drawn as written, or not at all with hide_static
        (MuJoCo's scene leaves out a geom whose alpha is 0)."""
        self.model.geom_rgba[self._ghostless_geoms, 3] = self._static_rgba[self._ghostless_geoms, 3]
        still = self._still_geoms
        if self.hide_static and self.moving is not None and self.moving.any():
            self.model.geom_rgba[still, 3] = 0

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

    def _add_ghost(self, scn, rgba) -> None:
        """Add the moving bodies' geoms at the pose in self.ghost to the scene, see-through: in the
        colour `rgba`, or (None) in their own at MEAN_OVERLAY_ALPHA; each body's meshes as its one
        coarse mesh (ghostmesh)."""
        m = self.model
        start = scn.ngeom
        mujoco.mjv_addGeoms(m, self.ghost, self.ghost_opt, self.pert, mujoco.mjtCatBit.mjCAT_DYNAMIC, scn)
        for j in range(start, scn.ngeom):
            g = scn.geoms[j]
            coarse = self._carriers.get(g.objid) if int(g.objtype) == int(mujoco.mjtObj.mjOBJ_GEOM) else None
            if coarse is not None:
                b = m.geom_bodyid[g.objid]
                pos, mat = coarse.pose(self.ghost.xpos[b], self.ghost.xmat[b].reshape(3, 3))
                g.pos[:], g.mat[:] = pos, mat
                g.dataid = coarse.dataid
            if rgba is None:
                g.rgba[3] = MEAN_OVERLAY_ALPHA
            else:
                g.rgba[:] = np.asarray(rgba, np.float32)
                g.specular = 0.2
                g.emission = 0.15
            g.transparent = 1
            g.texid = -1
            g.matid = -1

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
        if self._framed_on != "caller" and self._framed_on is not panel:
            self._frame(panel)
            self._framed_on = panel
        total = total_time if total_time is not None else panel.t[-1]
        if self.captions and self._placed_for != "caller" and (id(panel), slowmo, total) not in self._placed_for:
            self._place([panel], slowmo, total, zoom=False)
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
        # ghosts: the moving bodies' geoms at each trial's pose, recoloured and see-through, each
        # body's meshes as its one coarse mesh (ghostmesh); bodies the replay does not move left out
        m.geom_rgba[self._ghostless_geoms, 3] = 0
        cam = self._eye()
        eye, forward = np.array(cam.pos, float), np.array(cam.forward, float)
        depth = lambda data: (_geom_corners(m, data, self._moving_drawn) - eye) @ forward  # noqa: E731
        mean_depth = depth(d) if n and len(self._moving_drawn) else np.zeros(1)
        ghost_far, ghosts = 0.0, scn.ngeom
        for i in range(n):
            self._kinematics(self.ghost, q[1 + i])
            if len(self._moving_drawn):
                ghost_far = max(ghost_far, float(depth(self.ghost).max()))
            self._add_ghost(scn, (*(STRUCK_RGB if panel.trial_struck[i] else CALM_RGB), scn_alpha))
        # over the mean: every ghost nearer than the mean's nearest moving point, along its line of sight
        nearer = _Nearer.over(eye, forward, float(mean_depth.min()), ghost_far, float(cam.frustum_near),
                              bool(cam.orthographic))
        for j in range(ghosts, scn.ngeom):
            nearer.move(scn.geoms[j])
        if n:  # and the mean's moving bodies once more over the ghosts, see-through, so that both show
            start = scn.ngeom
            self._kinematics(self.ghost, q[0])
            self._add_ghost(scn, None)
            overlay = nearer.ahead(NEARER_STEP)
            for j in range(start, scn.ngeom):
                overlay.move(scn.geoms[j])
        self._show_still_geoms()
        # traces of the traced sites up to tf
        if self.traces and self.site_ids:
            if self._nominal_trace_rgba is None:
                self._nominal_trace_rgba = self._trace_colour()
            paths = self._trace_points(panel, panel_key if panel_key is not None else id(panel))
            mean_trace = nearer.ahead(2 * NEARER_STEP)  # the mean's trace in front of everything it passes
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
                    path = (mean_trace if j == 0 else nearer).points(path)
                    for a, b in zip(path[:-1], path[1:]):
                        self._add_line(scn, a, b, rgba, width)
        mujoco.mjr_render(self.viewport, scn, self.context)
        self._caption(panel, tf, total, slowmo)
        mujoco.mjr_readPixels(self._pixels, None, self.viewport, self.context)
        return np.flipud(self._pixels).copy()

    def _trace_colour(self):
        """Black for the mean's trace on a light picture, white on a dark one (e.g. no floor)."""
        mujoco.mjr_render(self.viewport, self._scene, self.context)
        mujoco.mjr_readPixels(self._pixels, None, self.viewport, self.context)
        return NOMINAL_TRACE_ON_DARK if self._pixels.mean() < 90 else NOMINAL_TRACE_RGBA

    def _caption(self, panel: Panel, tf, total, slowmo):
        """Draw the captions where the layout puts them; keeps the boxes drawn in caption_boxes."""
        if not self.captions:
            self.caption_boxes = {}
            return
        lines = cap.caption_lines(self._title(panel), tf, slowmo, panel.spread)
        self.caption_boxes = cap.draw(self.context, self.layout, self._caption_sizes, self.width, self.height, lines,
                                      panel.trial_struck, float(panel.t[0]), tf, total, panel.onset)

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
    framed_here = r._framed_on != "caller"
    if framed_here:
        r.frame(panels)
    r._trace_cache.clear()
    t0 = min(p.t[0] for p in panels)
    t1 = max(p.t[-1] for p in panels)
    if r.captions and r._placed_for != "caller":  # one layout for every panel of the grid; the view
        r._place(panels, slowmo, t1, zoom=framed_here)  # zoomed out for it only where framed here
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
    mj = minimum_jerk(t, T, 0.0, 1.0)[0]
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
        trials[:, :, a] += 0.05 * half * rng.standard_normal((n, 1)) * (t / T)  # a spread growing with time
        trials[:, :, a] += np.where(struck, 1, 0)[:, None] * 0.4 * half * push * rng.uniform(0.5, 1.0, (n, 1))
    return Panel(t, q, trials, struck, title or f"{Path(model_path).stem} (synthetic)", onset)
