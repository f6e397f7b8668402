"""Which bodies a replay moves, and a free camera that frames them.

A model written for a simulator rather than for `usooc render` (MyoSuite's elbow: a whole skeleton
around one moving forearm, no cameras) shows little through MuJoCo's default free camera, which
frames the whole model. Here the camera frames the moving bodies instead: the subtree of every
joint whose position changes over the replay (the mean motion and every trial), swept over the
whole movement, and by default it looks along the direction in which those bodies move least (the
normal of a hinge's plane of motion), from the side away from the bodies that stay still.
"""

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import mujoco
import numpy as np

MOVE_TOL = 1e-9          # rad or m: a joint whose qpos spans less over the replay does not move
FRAME_SAMPLES = 24       # grid times sampled per trajectory for the framing's bounding points
FRAME_MARGIN = 1.15      # the moving bodies' extent is fitted into the view with this margin
MAX_ELEVATION = -15.0    # degrees: the default view looks at least this much down (MuJoCo's sign)
TOP_VIEW = 0.9           # |vertical component| of the view beyond which its azimuth puts world +y up the image


@dataclass
class FreeCamera:
    """A MuJoCo free camera: azimuth and elevation in degrees (MuJoCo's conventions: elevation < 0
    looks down), distance in m from the point looked at, lookat (3,) world m. None: to be framed."""

    azimuth: Optional[float] = None
    elevation: Optional[float] = None
    distance: Optional[float] = None
    lookat: Optional[Sequence[float]] = None

    def given(self) -> bool:
        """Whether any value is set (a free camera was asked for)."""
        return any(v is not None for v in (self.azimuth, self.elevation, self.distance, self.lookat))


def moving_joints(model: mujoco.MjModel, trajectories: Sequence[np.ndarray]) -> np.ndarray:
    """(njnt,) bool: the joints whose qpos changes anywhere in `trajectories` (each (K, nq))."""
    q = np.concatenate([np.asarray(t, float).reshape(-1, model.nq) for t in trajectories], axis=0)
    span = q.max(axis=0) - q.min(axis=0)
    moving = np.zeros(model.njnt, bool)
    for j in range(model.njnt):
        adr = model.jnt_qposadr[j]
        width = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(int(model.jnt_type[j]), 1)
        moving[j] = bool(np.any(span[adr:adr + width] > MOVE_TOL))
    return moving


def moving_bodies(model: mujoco.MjModel, trajectories: Sequence[np.ndarray]) -> np.ndarray:
    """(nbody,) bool: the bodies the replay moves, the subtree of every joint that moves in
    `trajectories` (each (K, nq)); the world body never."""
    jmove = moving_joints(model, trajectories)
    moving = np.zeros(model.nbody, bool)
    for j in np.flatnonzero(jmove):
        moving[model.jnt_bodyid[j]] = True
    for b in range(1, model.nbody):  # parents come before children in MuJoCo's body order
        moving[b] |= moving[model.body_parentid[b]]
    moving[0] = False
    return moving


def drawn_geoms(model: mujoco.MjModel, opt: mujoco.MjvOption) -> np.ndarray:
    """(ngeom,) bool: the geoms MuJoCo's scene draws under `opt`: their group shown and their colour
    (the material's where the geom keeps the default rgba) not wholly transparent."""
    groups = np.asarray(opt.geomgroup)
    shown = groups[np.clip(model.geom_group, 0, len(groups) - 1)] != 0
    alpha = np.array(model.geom_rgba[:, 3], float)
    default = np.all(np.isclose(model.geom_rgba, (0.5, 0.5, 0.5, 1)), axis=1) & (model.geom_matid >= 0)
    alpha[default] = model.mat_rgba[model.geom_matid[default], 3]
    return shown & (alpha > 0)


def _geom_corners(model, data, geoms) -> np.ndarray:
    """World positions (len(geoms)·8, 3) of the corners of each geom's bounding box (geom_aabb)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    aabb = model.geom_aabb[geoms]                       # (n, 6): centre, half-sizes in the geom's frame
    local = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]
    mats = data.geom_xmat[geoms].reshape(-1, 3, 3)
    return (np.einsum("nij,nkj->nki", mats, local) + data.geom_xpos[geoms][:, None]).reshape(-1, 3)


def swept_points(model: mujoco.MjModel, trajectories: Sequence[np.ndarray], bodies: np.ndarray,
                 samples: int = FRAME_SAMPLES) -> np.ndarray:
    """(T, P, 3) world m: the bounding-box corners of the geoms of `bodies` (a (nbody,) mask) at
    `samples` times of each trajectory (each (K, nq)), T = samples·len(trajectories); (T, 0, 3) when
    those bodies have no geoms."""
    geoms = np.flatnonzero(bodies[model.geom_bodyid])
    data = mujoco.MjData(model)
    frames = []
    for traj in trajectories:
        traj = np.asarray(traj, float)
        for k in np.unique(np.linspace(0, len(traj) - 1, samples).round().astype(int)):
            data.qpos[:] = traj[k]
            if model.nq != model.nv:
                mujoco.mj_normalizeQuat(model, data.qpos)
            mujoco.mj_kinematics(model, data)
            frames.append(_geom_corners(model, data, geoms) if len(geoms) else np.zeros((0, 3)))
    return np.stack(frames)


def camera_axes(azimuth: float, elevation: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up) unit vectors of a MuJoCo free camera at these angles (degrees)."""
    az, el = np.radians(azimuth), np.radians(elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-9 else np.array([np.sin(az), -np.cos(az), 0])
    return forward, right, np.cross(right, forward)


def view_direction(points: np.ndarray, still_centre: Optional[np.ndarray]) -> Tuple[float, float]:
    """(azimuth, elevation) in degrees looking along the direction in which the swept `points`
    (T, P, 3) move least about their own mean over time (the normal of a planar motion), from the
    side away from `still_centre` (the bodies that do not move; None: from above), at least
    |MAX_ELEVATION| degrees down; a view from (nearly) above has world +y up the image."""
    displacement = (points - points.mean(axis=0)).reshape(-1, 3)
    _, vectors = np.linalg.eigh(displacement.T @ displacement)
    forward = vectors[:, 0]
    centre = points.reshape(-1, 3).mean(axis=0)
    if still_centre is not None and np.linalg.norm(still_centre - centre) > 1e-9:
        if forward @ (still_centre - centre) < 0:  # the still bodies behind what moves, not in front
            forward = -forward
    elif forward[2] > 0:
        forward = -forward
    elevation = float(np.degrees(np.arcsin(np.clip(forward[2], -1, 1))))
    if abs(forward[2]) > TOP_VIEW:  # looking down on a motion in a horizontal plane: world +y up the image
        azimuth = 90.0
    else:
        azimuth = float(np.degrees(np.arctan2(forward[1], forward[0])))
    return azimuth, float(np.clip(elevation, -89.0, MAX_ELEVATION))


def fit(points: np.ndarray, azimuth: float, elevation: float, fovy: float, aspect: float,
        margin: float = FRAME_MARGIN) -> Tuple[np.ndarray, float]:
    """(lookat (3,) m, distance m) of a free camera at these angles (degrees), vertical field of
    view `fovy` (degrees) and width/height `aspect`, that holds every point (…, 3) in its picture,
    centred, with `margin` to spare."""
    pts = np.asarray(points, float).reshape(-1, 3)
    forward, right, up = camera_axes(azimuth, elevation)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    xs, ys = pts @ right, pts @ up
    lookat = 0.5 * (lo + hi)
    lookat = lookat + right * (0.5 * (xs.min() + xs.max()) - lookat @ right) \
        + up * (0.5 * (ys.min() + ys.max()) - lookat @ up)
    rel = pts - lookat
    tan_y = np.tan(np.radians(fovy) / 2) / margin
    tan_x = tan_y * aspect
    depth = rel @ forward  # along the view, from the point looked at
    need = np.maximum(np.abs(rel @ right) / tan_x, np.abs(rel @ up) / tan_y) - depth
    size = float(np.linalg.norm(hi - lo))
    return lookat, max(float(need.max()), 0.05 * size, 1e-3)
