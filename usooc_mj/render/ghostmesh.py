"""One coarse mesh per moving body, drawn for the trial ghosts.

In software OpenGL a frame's cost grows with its triangles and with its draw calls (one per
geom). MyoSuite's elbow moves a forearm of 29 meshes and 118 000 triangles; 20 see-through ghosts
of it are 580 draws and 2.4 million triangles a frame, where the solid mean motion and the whole
skeleton are 212 000. A ghost at 30 % opacity does not show that detail, so each body that can move
gets one mesh: its mesh geoms merged in the body's frame and simplified (quadric edge collapse,
fast-simplification), added to the render model only. The mean motion keeps the meshes as written,
and no solved result is touched. `Renderer` draws a ghost's body with that mesh in place of its
first mesh geom and leaves out the body's other mesh geoms.

MuJoCo compiles every mesh into its own inertial frame, so the merged mesh comes out shifted and
turned by its (mesh_pos, mesh_quat): world = X_b (R c + p) for its compiled vertices c and the
body's pose X_b, which `GhostBody.pose` gives.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Tuple

import mujoco
import numpy as np

GHOST_FACES = 2000        # triangles of one ghost's meshes together, after simplification
MIN_BODY_FACES = 64       # no body's mesh is simplified below this


@dataclass(frozen=True)
class GhostBody:
    """A moving body's coarse mesh: `carrier`, the geom whose scene entry draws it; `others`, the
    body's other mesh geoms (left out of a ghost); `dataid`, the mesh's scene dataid (2 × mesh id);
    and the mesh's frame in the body's: rotation (3, 3) and offset (3,) m."""

    carrier: int
    others: Tuple[int, ...]
    dataid: int
    rotation: np.ndarray
    offset: np.ndarray

    def pose(self, xpos: np.ndarray, xmat: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(pos (3,) m, mat (3, 3)) of the coarse mesh on a body at world pose xpos (3,), xmat (3, 3)."""
        return xpos + xmat @ self.offset, xmat @ self.rotation


def _body_meshes(model: mujoco.MjModel) -> Dict[int, list]:
    """body id → its mesh geoms, for the bodies that can move (not welded to the world)."""
    mesh = int(mujoco.mjtGeom.mjGEOM_MESH)
    out: Dict[int, list] = {}
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if int(model.geom_type[g]) == mesh and model.body_weldid[b] != 0:
            out.setdefault(b, []).append(g)
    return out


def _merged(model: mujoco.MjModel, geoms) -> Tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) m in the body's frame, faces (F, 3)) of these mesh geoms of one body."""
    verts, faces, base = [], [], 0
    for g in geoms:
        mid = model.geom_dataid[g]
        v0, f0 = model.mesh_vertadr[mid], model.mesh_faceadr[mid]
        v = np.asarray(model.mesh_vert[v0:v0 + model.mesh_vertnum[mid]], float)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        verts.append(v @ rot.reshape(3, 3).T + model.geom_pos[g])
        faces.append(np.asarray(model.mesh_face[f0:f0 + model.mesh_facenum[mid]], np.int64) + base)
        base += len(v)
    return np.concatenate(verts), np.concatenate(faces)


def with_ghost_meshes(path: Path, model: mujoco.MjModel,
                      budget: int = GHOST_FACES) -> Tuple[mujoco.MjModel, Dict[int, GhostBody]]:
    """(the model to render, body id → GhostBody). When the meshes of the bodies that can move have
    more than `budget` triangles together, the model is compiled again from `path` with one coarse
    mesh per such body, each simplified by the same ratio (none below MIN_BODY_FACES); otherwise
    `model` itself and {}. `model` is `path` compiled as written: changes made to it are not kept."""
    bodies = _body_meshes(model)
    total = sum(int(model.mesh_facenum[model.geom_dataid[g]]) for gs in bodies.values() for g in gs)
    if total <= budget:
        return model, {}
    import fast_simplification

    spec = mujoco.MjSpec.from_file(str(path))
    names = {}
    for b, geoms in bodies.items():
        verts, faces = _merged(model, geoms)
        target = max(MIN_BODY_FACES, int(len(faces) * budget / total))
        if target < len(faces):
            verts, faces = fast_simplification.simplify(verts, faces, target_reduction=1 - target / len(faces))
        names[b] = f"usooc_ghost_body_{b}"
        spec.add_mesh(name=names[b], uservert=verts.astype(np.float32).ravel().tolist(),
                      userface=faces.astype(np.int32).ravel().tolist())
    coarse = spec.compile()
    ghosts = {}
    for b, name in names.items():
        cid = mujoco.mj_name2id(coarse, mujoco.mjtObj.mjOBJ_MESH, name)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, coarse.mesh_quat[cid])
        geoms = bodies[b]
        ghosts[b] = GhostBody(geoms[0], tuple(geoms[1:]), 2 * cid, rot.reshape(3, 3),
                              np.array(coarse.mesh_pos[cid], float))
    return coarse, ghosts
