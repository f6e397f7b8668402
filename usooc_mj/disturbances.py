"""What each component ξ_i of the random parameter does to an MJCF model: one class per kind, each
owning its hooks, referred to by MJCF name.

- `JointTorque`: a torque (N·m; N on a slide) profile(t)·ξ_i on one joint's dof;
- `SiteForce`: a force profile(t)·ξ_i (N) along a world direction at a site;
- `SiteVelocityField`: a force gain·ξ_i·v_b along world axis a at a site (a velocity field);
- `SitePositionField`: a force stiffness·ξ_i·(p_b − origin) along world axis a at a site (a
  position field: divergent for stiffness > 0, as paper 001's Fig 3, restoring for < 0);
- `ModelParameter`: a model field changed by ξ_i·delta (a body's mass, a joint's stiffness or
  damping, an actuator's gain), so that ξ is an uncertain parameter of the model itself.

A kind tells the model what it needs (`sensors`, sensors added before compiling) and, once the model
is compiled, `bind(model, i)` resolves its names and returns an `Action` that writes ξ_i's effect
into the first rows of a `mujoco.batch.Batch` before each forward pass (`Action.apply`). C = ∂f/∂ξ
is then taken by differences in ξ like every other derivative (usooc_mj.dynamics.mujoco_fd), and
the Monte Carlo replay applies the same actions to each trial's sampled ξ.
"""

from dataclasses import dataclass
from typing import Callable, Sequence, Tuple

import mujoco
import numpy as np

from .errors import ModelError

TimeProfile = Callable[[np.ndarray], np.ndarray]


def element_id(model: mujoco.MjModel, kind: mujoco.mjtObj, kind_name: str, name: str) -> int:
    """The id of the element `name` of `kind`; ModelError naming the model's elements of that kind otherwise."""
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        count = {"joint": model.njnt, "actuator": model.nu, "site": model.nsite, "body": model.nbody,
                 "tendon": model.ntendon}[kind_name]
        names = [mujoco.mj_id2name(model, kind, i) for i in range(count)]
        raise ModelError(f"the model has no {kind_name} named {name!r}; its {kind_name}s are {names}")
    return idx


def field_sensor(i: int) -> str:
    """The name of the velocity sensor a velocity field of component i reads."""
    return f"usooc_field{i}"


@dataclass
class Action:
    """ξ_i's effect on a batch. apply(b, rows, t, xi_i, kinematics): write it for the first `rows`
    sims at times t (rows,) s with ξ_i (rows,). `kinematics` (sensordata, site_xpos, xipos of the
    rows after a velocity-stage pass) is given when `needs_kinematics`. `expanded`: the model fields
    it sets per sim (`Batch.expand`); `xfrc`: whether it writes xfrc_applied."""

    apply: Callable
    needs_kinematics: bool = False
    expanded: Tuple[str, ...] = ()
    xfrc: bool = False
    actuators: Tuple[int, ...] = ()  # actuators whose gains it sets (two setters of one gain are refused)


@dataclass(frozen=True)
class JointTorque:
    """ξ_i acts as the torque profile(t)·ξ_i (N·m, or N on a slide joint) on one joint's dof."""

    joint: str
    profile: TimeProfile

    def torque(self, t, xi):
        """profile(t)·ξ_i: the torque at times t (s) for ξ_i, as NumPy arrays or as CasADi symbols when
        the profile takes them, so that a symbolic model (usooc_mj.dynamics.symbolic) adds the same
        disturbance to its equations as the MJCF model gets."""
        return self.profile(t) * xi

    def sensors(self, i: int) -> Sequence:
        return ()

    def bind(self, model: mujoco.MjModel, i: int) -> Action:
        dof = model.jnt_dofadr[element_id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", self.joint)]

        def apply(b, rows, t, xi, kinematics):
            b.bind("qfrc_applied")[:rows, dof] += self.torque(t, xi)

        return Action(apply)


def _site_force(b, rows, kinematics, body, site, force):
    """Add the force (rows, 3) N at `site` of `body` to xfrc_applied, with its torque about the body's
    centre of mass."""
    _, site_pos, com = kinematics
    xfrc = b.bind("xfrc_applied")[:rows]
    xfrc[:, body, :3] += force
    xfrc[:, body, 3:] += np.cross(site_pos[:, site] - com[:, body], force)


@dataclass(frozen=True)
class SiteForce:
    """ξ_i acts as the force profile(t)·ξ_i·direction (N; direction a world vector, normalised) at a
    site, applied to the site's body with the torque it has about the body's centre of mass."""

    site: str
    direction: Sequence[float]
    profile: TimeProfile

    def sensors(self, i: int) -> Sequence:
        return ()

    def bind(self, model: mujoco.MjModel, i: int) -> Action:
        site = element_id(model, mujoco.mjtObj.mjOBJ_SITE, "site", self.site)
        d = np.asarray(self.direction, float)
        if d.shape != (3,) or not np.linalg.norm(d) > 0:
            raise ValueError(f"SiteForce.direction must be a non-zero 3-vector, got {self.direction!r}")
        d = d / np.linalg.norm(d)
        body = model.site_bodyid[site]

        def apply(b, rows, t, xi, kinematics):
            _site_force(b, rows, kinematics, body, site, np.outer(self.profile(t) * xi, d))

        return Action(apply, needs_kinematics=True, xfrc=True)


@dataclass(frozen=True)
class SiteVelocityField:
    """ξ_i acts as the force F = gain·ξ_i·v_b along world axis a at a site, v_b the site's world
    linear velocity along axis b (axes 0, 1, 2 = x, y, z; gain in N·s/m). A state-dependent
    disturbance: ∂f/∂ξ and ∂f/∂x are taken through it. Example: the lateral field F_x = 1.5·ξ·ẏ of
    Fig 3 is SiteVelocityField("hand", 1.5, force_axis=0, velocity_axis=1)."""

    site: str
    gain: float
    force_axis: int
    velocity_axis: int

    def sensors(self, i: int) -> Sequence:
        return ((field_sensor(i), mujoco.mjtSensor.mjSENS_FRAMELINVEL, self.site),)

    def bind(self, model: mujoco.MjModel, i: int) -> Action:
        """The force is taken at the sims' current (qpos, qvel), from the velocity-stage pass that
        precedes the forward pass. MuJoCo's hook for it (mjcb_passive, applying the force inside the
        one pass) is refused by `mujoco.batch` when it is a Python function ("a batch accepts only
        C callbacks", MuJoCo 4.0.1), and no actuator gives a force along one axis from the velocity
        along another, so the pass stays."""
        site = element_id(model, mujoco.mjtObj.mjOBJ_SITE, "site", self.site)
        adr = model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, field_sensor(i))]
        body = model.site_bodyid[site]

        def apply(b, rows, t, xi, kinematics):
            force = np.zeros((rows, 3))
            force[:, self.force_axis] = self.gain * xi * kinematics[0][:, adr + self.velocity_axis]
            _site_force(b, rows, kinematics, body, site, force)

        return Action(apply, needs_kinematics=True, xfrc=True)


@dataclass(frozen=True)
class SitePositionField:
    """ξ_i acts as the force F = stiffness·ξ_i·(p_b − origin) along world axis a at a site, p_b the
    site's world position along axis b (axes 0, 1, 2 = x, y, z; stiffness in N/m, origin in m). A
    state-dependent disturbance like `SiteVelocityField`: ∂f/∂ξ and ∂f/∂x are taken through it.
    Example: paper 001's divergent field of 200 N/m across a forward reach along x = 0 (Methods,
    "Goal-directed reaching", task 4) is SitePositionField("hand", 200, force_axis=0,
    position_axis=0) with ξ = 1."""

    site: str
    stiffness: float
    force_axis: int
    position_axis: int
    origin: float = 0.0

    def sensors(self, i: int) -> Sequence:
        return ()

    def bind(self, model: mujoco.MjModel, i: int) -> Action:
        """The force is taken at the sims' current qpos, from the velocity-stage pass that precedes
        the forward pass (see `SiteVelocityField.bind`)."""
        site = element_id(model, mujoco.mjtObj.mjOBJ_SITE, "site", self.site)
        for name in ("force_axis", "position_axis"):
            if getattr(self, name) not in (0, 1, 2):
                raise ValueError(f"SitePositionField.{name} must be 0, 1 or 2 (x, y, z), got {getattr(self, name)!r}")
        body = model.site_bodyid[site]

        def apply(b, rows, t, xi, kinematics):
            force = np.zeros((rows, 3))
            force[:, self.force_axis] = self.stiffness * xi * (kinematics[1][:, site, self.position_axis] - self.origin)
            _site_force(b, rows, kinematics, body, site, force)

        return Action(apply, needs_kinematics=True, xfrc=True)


# ModelParameter.attribute → (element kind, the model fields it sets)
PARAMETERS = {"mass": ("body", ("body_mass", "body_inertia")), "stiffness": ("joint", ("jnt_stiffness",)),
              "damping": ("joint", ("dof_damping",)), "gain": ("actuator", ("actuator_gainprm", "actuator_biasprm"))}


@dataclass(frozen=True)
class ModelParameter:
    """ξ_i changes a parameter of the compiled model to nominal + ξ_i·delta:

    - "mass" of a body (kg), its inertia scaled with it (the same shape, denser or lighter);
    - "stiffness" (N·m/rad; N/m on a slide) or "damping" (N·m·s/rad) of a joint;
    - "gain" of an actuator: gainprm[0] (e.g. a motor's or a filter actuator's force per unit
      activation), or for a muscle its peak force F0 (gainprm[2] and biasprm[2] together).

    Derived constants that mj_setConst computes from the nominal model (subtree masses, the
    constraint solver's inverse weights) are not recomputed: they do not enter the smooth,
    contact-free dynamics the engine linearises.
    """

    element: str
    attribute: str
    delta: float

    def sensors(self, i: int) -> Sequence:
        return ()

    def bind(self, model: mujoco.MjModel, i: int) -> Action:
        if self.attribute not in PARAMETERS:
            raise ValueError(f"ModelParameter.attribute must be one of {list(PARAMETERS)}, got {self.attribute!r}")
        kind, fields = PARAMETERS[self.attribute]
        obj = {"body": mujoco.mjtObj.mjOBJ_BODY, "joint": mujoco.mjtObj.mjOBJ_JOINT,
               "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR}[kind]
        idx = element_id(model, obj, kind, self.element)
        delta = float(self.delta)
        if self.attribute == "mass":
            mass, inertia = float(model.body_mass[idx]), model.body_inertia[idx].copy()
            if mass <= 0:
                raise ModelError(f"body {self.element!r} has no mass to make uncertain")

            def apply(b, rows, t, xi, kinematics):
                scale = 1.0 + delta * xi / mass
                b.expand("body_mass")[:rows, idx] = mass * scale
                b.expand("body_inertia")[:rows, idx] = np.outer(scale, inertia)
        elif self.attribute == "stiffness":
            nominal = float(model.jnt_stiffness[idx])

            def apply(b, rows, t, xi, kinematics):
                b.expand("jnt_stiffness")[:rows, idx] = nominal + delta * xi
        elif self.attribute == "damping":
            dof = model.jnt_dofadr[idx]
            nominal = float(model.dof_damping[dof])

            def apply(b, rows, t, xi, kinematics):
                b.expand("dof_damping")[:rows, dof] = nominal + delta * xi
        else:
            muscle = model.actuator_gaintype[idx] == int(mujoco.mjtGain.mjGAIN_MUSCLE)
            column = 2 if muscle else 0
            gain, bias = float(model.actuator_gainprm[idx, column]), float(model.actuator_biasprm[idx, column])

            def apply(b, rows, t, xi, kinematics):
                b.expand("actuator_gainprm")[:rows, idx, column] = gain + delta * xi
                if muscle:
                    b.expand("actuator_biasprm")[:rows, idx, column] = bias + delta * xi

            return Action(apply, expanded=fields, actuators=(idx,))
        return Action(apply, expanded=fields)
