"""What is drawn: Panels (a mean motion and sampled trials on a time grid), the frame times, the
Renderer that draws one frame of a Panel (ghosts, traces, captions, the time bar) and the frames
of one or several Panels in sync; made-up Panels for previews and tests (`demo_panel`)."""

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional, Sequence

import mujoco
import numpy as np

from ..profiles import minimum_jerk
from .framing import FreeCamera, fit, moving_bodies, swept_points, view_direction
from .ghostmesh import GHOST_FACES, with_ghost_meshes
from .gl import gl_context, software_gl
from .settings import (CALM_RGB, FAST_SLICES, GHOST_SHRINK, GHOST_TRACE_BUDGET, MAX_TRACE_POINTS, MIN_TRACE_POINTS,
                       NOMINAL_TRACE_LIFT, NOMINAL_TRACE_ON_DARK, NOMINAL_TRACE_RGBA, STRUCK_RGB, _RENDER_FLAGS_OFF,
                       _SHRINK, RenderError, _camera_id, _site_ids, load_model, model_settings)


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


class Renderer:
    """Draws Panels of one MJCF model at width×height pixels through an offscreen OpenGL context.

    `render(panel, tf)` returns one frame (height, width, 3) uint8; `project(points)` gives the pixel
    (column, row) of world points with the camera of the last frame.
    """

    def __init__(self, model_path, width: int = 640, height: int = 480, camera: Optional[str] = None,
                 sites: Optional[Sequence[str]] = None, fps: Optional[float] = None, traces: bool = True,
                 samples: Optional[int] = None, free: Optional[FreeCamera] = None, hide_static: bool = False,
                 ghost_faces: int = GHOST_FACES):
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
        self._still_geoms = self._ghostless_geoms = np.zeros(0, int)
        self._carriers = {ghost.carrier: ghost for ghost in self.ghost_meshes.values()}
        self._scene = None
        self._scene_size = 0
        self.gl = gl_context(self.width, self.height)
        if samples is not None:
            model.vis.quality.offsamples = int(samples)
        elif software_gl():  # on the CPU, 4× multisampling costs 2-2.5× the frame (bench_render.py)
            model.vis.quality.offsamples = 0
        scale = (mujoco.mjtFontScale.mjFONTSCALE_100 if self.height < 400 else
                 mujoco.mjtFontScale.mjFONTSCALE_150 if self.height < 900 else mujoco.mjtFontScale.mjFONTSCALE_200)
        self.context = mujoco.MjrContext(model, scale)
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
        trajectories = [q for p in panels for q in [p.nominal_qpos] + list(p.trial_qpos if p.trial_qpos is not None
                                                                             else [])]
        self.moving = moving_bodies(m, trajectories)
        self._still_geoms = np.flatnonzero(~self.moving[m.geom_bodyid])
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
        for i in range(n):
            self._kinematics(self.ghost, q[1 + i])
            start = scn.ngeom
            mujoco.mjv_addGeoms(m, self.ghost, self.ghost_opt, self.pert, mujoco.mjtCatBit.mjCAT_DYNAMIC, scn)
            rgba = np.array((*(STRUCK_RGB if panel.trial_struck[i] else CALM_RGB), scn_alpha), np.float32)
            for j in range(start, scn.ngeom):
                g = scn.geoms[j]
                if int(g.type) in _SHRINK:  # just inside the mean's surface where they coincide
                    g.size[:] = np.asarray(g.size) * GHOST_SHRINK
                coarse = self._carriers.get(g.objid) if int(g.objtype) == int(mujoco.mjtObj.mjOBJ_GEOM) else None
                if coarse is not None:
                    b = m.geom_bodyid[g.objid]
                    pos, mat = coarse.pose(self.ghost.xpos[b], self.ghost.xmat[b].reshape(3, 3))
                    g.pos[:], g.mat[:] = pos, mat
                    g.dataid = coarse.dataid
                g.rgba[:] = rgba
                g.transparent = 1
                g.specular = 0.2
                g.emission = 0.15
                g.texid = -1
                g.matid = -1
        self._show_still_geoms()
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
    if r._framed_on != "caller":
        r.frame(panels)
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
