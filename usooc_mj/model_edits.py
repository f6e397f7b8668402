"""A model edited before it is compiled: joints kept, the others locked, and what then acts on nothing
removed (issue 40, item 1).

`build(source, edits)` takes an MJCF file, a `myo_sim` registry name (`myo_sim.load_spec`) or an
`mujoco.MjSpec`, applies `ModelEdits` with MuJoCo's MjSpec and returns the edited spec, compiled
once and checked. `write(spec)` writes its MJCF to a content-addressed cache file (`cache_folder`),
which is the file every later step (the solver, the replay, `usooc check`, the videos) reads; a
sweep copies it into its results folder as `model.xml`.

The edits, in order:

- **Locked joints are deleted**, and each body they moved is welded at the lock posture: the
  constant transform of a locked joint is folded into its body's frame (and, where a kept joint
  of the same body comes before it, that joint's anchor and axis are carried through it), so the
  bodies of the edited model, at the kept joints' values of the posture, lie exactly where the
  source's lie at the whole posture (checked on every build). Deleting makes the state small:
  x = (qpos, qvel, act) has only the kept joints. A locked hinge or slide may sit anywhere in its
  body; a locked ball or free joint, only before the body's kept joints.
- **Equality-coupled joints** (`<equality><joint joint1=… joint2=…>`, MyoArm's girdle following its
  shoulder): with `coupled = "follow"` (the default) a joint whose active joint equality makes it
  follow a kept joint is kept too, with its equality, so the coupled motion stays as the model
  writes it (each such joint adds a qpos and a qvel to the state, and no actuator needs to act on
  it); with `coupled = "lock"` it is locked at the posture like any other. An equality that names
  a deleted joint or tendon is deleted.
- **Actuators** whose transmission can move no kept joint are deleted (a joint actuator on a locked
  joint; a tendon actuator whose tendon spans only locked joints; a site or body actuator whose
  body hangs only from locked joints), or, with `keep_actuators`, exactly the listed ones are
  kept. A spatial tendon spans the joints between the bodies of its path points (on the tree
  below their common ancestor); a fixed tendon, its joints.
- **Tendons** then used by nothing (no actuator, equality or sensor) are deleted where they span
  no kept joint, or where their actuators were deleted and they are passive-free (no stiffness,
  damping, friction or limit); sensors of deleted
  elements are deleted; keyframes are kept, on the kept joints and actuators.
- **Contacts** are disabled (`<option><flag contact="disable"/>`) unless `contacts` is true.
- The muscles are kept as MuJoCo compiled them in the source: their length range and their
  force (a force computed from the source's mass matrix, `force="-1"`) are written into the edited
  spec, and so is a tendon's spring length computed at the source's qpos0, so a kept muscle has
  the same force-length curve as in the full model.

ModelError (ModelEditError, with the `field` at fault) names the bad name for: an unknown
`myo_sim` name (with the known ones), a joint to keep or lock that the model lacks (with the
nearest), a lock posture the model lacks (with those it has), an actuator to keep that the model
lacks or that would act on no kept joint, and a kept joint on which no actuator acts.
"""

import difflib
import hashlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Tuple, Union

import mujoco
import numpy as np

from .errors import ModelError

MARKER = "<!-- usooc_mj edited model: "  # the first line of every file `write` writes
COUPLED = ("follow", "lock")
QPOS0 = "qpos0"  # the lock posture that is the model's own reference configuration
_CACHE_VARIABLE = "USOOC_MODEL_CACHE"
MYO_SIM_INSTALL = ("pip install --no-deps myo-sim (MyoSuite's models; myo-sim pins mujoco < 4, which --no-deps "
                   "leaves aside: its models compile on the MuJoCo usooc_mj pins)")


def is_model_name(inner: str) -> bool:
    """Whether the PATH of `myo_sim:PATH` is a name of myo_sim's registry (no folder, no .xml), not a file."""
    return "/" not in inner and "\\" not in inner and not inner.lower().endswith(".xml")


class ModelEditError(ModelError):
    """A model edit that cannot be made; `field` is the ModelEdits field (or "source") at fault."""

    def __init__(self, message: str, field: str = "source"):
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class ModelEdits:
    """What to change in a model before compiling it (module docstring). keep_joints: the joints
    left free, by name (None: every joint, nothing locked); lock: the posture the others are
    locked at, a keyframe name (a myo_sim posture of a named model included) or "qpos0", or
    {joint: qpos} (radians or metres; unnamed locked joints at qpos0); coupled: "follow" or "lock",
    for joints that an equality couples to a kept joint; keep_actuators: exactly these actuators
    (None: every actuator that acts on a kept joint); contacts: keep the model's contacts."""

    keep_joints: Optional[Tuple[str, ...]] = None
    lock: Union[str, Mapping[str, float]] = QPOS0
    coupled: str = "follow"
    keep_actuators: Optional[Tuple[str, ...]] = None
    contacts: bool = False

    def __post_init__(self):
        if self.keep_joints is not None:
            object.__setattr__(self, "keep_joints", tuple(self.keep_joints))
        if self.keep_actuators is not None:
            object.__setattr__(self, "keep_actuators", tuple(self.keep_actuators))
        if not isinstance(self.lock, str):
            object.__setattr__(self, "lock", dict(self.lock))
        if self.coupled not in COUPLED:
            raise ModelEditError(f"coupled must be one of {list(COUPLED)}, got {self.coupled!r}", "coupled")


# ---------------------------------------------------------------- sources

def myo_sim_names() -> list:
    """Every name `myo_sim.load_spec` knows (its registry, composed models and aliases); [] without myo_sim."""
    try:
        import myo_sim
    except ImportError:
        return []
    names = set(myo_sim.REGISTRY)
    try:
        from myo_sim.build.compose import ALIASES, MODEL_REGISTRY
        names |= set(MODEL_REGISTRY) | set(ALIASES)
    except ImportError:  # a myo_sim without the compose pipeline: its registry only
        pass
    return sorted(names)


def load_myo_sim(name: str) -> mujoco.MjSpec:
    """`myo_sim.load_spec(name)`; ModelEditError naming `name` and the known names when myo_sim is
    not installed or does not know it."""
    try:
        import myo_sim
    except ImportError:
        raise ModelEditError(f"the model 'myo_sim:{name}' needs the Python package myo_sim, which is not "
                             f"installed: {MYO_SIM_INSTALL}") from None
    names = myo_sim_names()
    if name not in names:
        near = difflib.get_close_matches(name, names, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise ModelEditError(f"myo_sim has no model named {name!r}{hint} (its models are {names})")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "Attaching a spec with an empty prefix…", of its compose pipeline
        return myo_sim.load_spec(name)


def load_source(source) -> Tuple[mujoco.MjSpec, Optional[str]]:
    """(the spec, the myo_sim name or None) of `source`: an MjSpec (copied), `myo_sim:NAME` or NAME
    of myo_sim's registry written as such, or an MJCF file path (its asset folders made absolute, so
    that the written MJCF compiles from any folder)."""
    if isinstance(source, mujoco.MjSpec):
        return source.copy(), None
    text = str(source)
    if text.startswith("myo_sim:") and is_model_name(text.split(":", 1)[1]):
        name = text.split(":", 1)[1]
        return load_myo_sim(name), name
    path = Path(text).expanduser().resolve()
    if not path.is_file():
        raise ModelEditError(f"the model file {path} does not exist")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as err:
        raise ModelEditError(f"{path}: {err}") from err
    for attribute in ("meshdir", "texturedir"):
        value = getattr(spec, attribute) or ""
        setattr(spec, attribute, str((path.parent / value).resolve()))
    return spec, None


# ---------------------------------------------------------------- rigid transforms (pos, quat)

def _quat_rotate(q, v):
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), np.asarray(q, float))
    return out


def _quat_mul(a, b):
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _quat_inv(q):
    out = np.zeros(4)
    mujoco.mju_negQuat(out, np.asarray(q, float))
    return out


def _axis_angle(axis, angle):
    out = np.zeros(4)
    mujoco.mju_axisAngle2Quat(out, np.asarray(axis, float), float(angle))
    return out


def _compose(a, b):
    """The transform a ∘ b (b applied in a's frame)."""
    return a[0] + _quat_rotate(a[1], b[0]), _quat_mul(a[1], b[1])


def _joint_transform(model: mujoco.MjModel, j: int, qpos: np.ndarray):
    """The constant transform (pos, quat) in its body's frame of joint `j` at `qpos`, as
    mj_kinematics applies it: a rotation about the anchor by qpos - qpos0 (hinge), a shift along the
    axis (slide), a rotation about the anchor (ball)."""
    kind, adr = model.jnt_type[j], model.jnt_qposadr[j]
    anchor, axis = model.jnt_pos[j], model.jnt_axis[j]
    if kind == mujoco.mjtJoint.mjJNT_SLIDE:
        return axis * (qpos[adr] - model.qpos0[adr]), np.array([1.0, 0, 0, 0])
    if kind == mujoco.mjtJoint.mjJNT_HINGE:
        rotation = _axis_angle(axis, qpos[adr] - model.qpos0[adr])
    else:  # ball
        rotation = qpos[adr:adr + 4] / np.linalg.norm(qpos[adr:adr + 4])
    return anchor - _quat_rotate(rotation, anchor), rotation


# ---------------------------------------------------------------- the model's structure

def _ancestors(model: mujoco.MjModel, body: int) -> list:
    chain = [body]
    while chain[-1] != 0:
        chain.append(int(model.body_parentid[chain[-1]]))
    return chain


def _joints_between(model: mujoco.MjModel, bodies) -> set:
    """The joints on the tree paths from each of `bodies` up to (not including) their common ancestor:
    those that can move them relative to one another."""
    chains = [_ancestors(model, b) for b in set(bodies)]
    if not chains:
        return set()
    common = set(chains[0]).intersection(*chains[1:])
    joints = set()
    for chain in chains:
        for b in chain:
            if b in common:
                break
            joints.update(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
    return joints


def _tendon_joints(model: mujoco.MjModel, t: int) -> set:
    """The joints whose motion can change tendon `t`'s length."""
    wraps = range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t])
    joints, bodies = set(), []
    for w in wraps:
        kind, obj = int(model.wrap_type[w]), model.wrap_objid[w]
        if kind == mujoco.mjtWrap.mjWRAP_JOINT:
            joints.add(int(obj))
        elif kind == mujoco.mjtWrap.mjWRAP_SITE:
            bodies.append(int(model.site_bodyid[obj]))
        elif kind in (int(mujoco.mjtWrap.mjWRAP_SPHERE), int(mujoco.mjtWrap.mjWRAP_CYLINDER)):
            bodies.append(int(model.geom_bodyid[obj]))
    return joints | _joints_between(model, bodies)


def _actuator_joints(model: mujoco.MjModel, a: int) -> set:
    """The joints actuator `a`'s transmission can move."""
    kind, (target, ref) = int(model.actuator_trntype[a]), model.actuator_trnid[a]
    trn = mujoco.mjtTrn
    if kind in (int(trn.mjTRN_JOINT), int(trn.mjTRN_JOINTINPARENT)):
        return {int(target)}
    if kind == trn.mjTRN_TENDON:
        return _tendon_joints(model, target)
    if kind == trn.mjTRN_SITE:
        bodies = [model.site_bodyid[target], model.site_bodyid[ref] if ref >= 0 else 0]
        return _joints_between(model, bodies)
    if kind == trn.mjTRN_SLIDERCRANK:
        return _joints_between(model, [model.site_bodyid[target], model.site_bodyid[ref]])
    if kind == trn.mjTRN_BODY:
        return _joints_between(model, [target, 0])
    return set(range(model.njnt))  # a transmission not known here: kept


def _nearest(name: str, names) -> str:
    near = difflib.get_close_matches(name, list(names), n=1)
    return f"; did you mean {near[0]!r}?" if near else ""


# ---------------------------------------------------------------- the edit

def _index(names, name: str, kind: str, field: str) -> int:
    """The index of `name` in the model's `names` of elements of `kind`; ModelEditError naming it,
    the nearest name and the edit `field` where there is none."""
    if name not in names:
        raise ModelEditError(f"the model has no {kind} named {name!r}{_nearest(name, filter(None, names))} ({field})",
                             field)
    return names.index(name)


def _posture(spec: mujoco.MjSpec, model: mujoco.MjModel, lock, myo_name: Optional[str], locked_names) -> np.ndarray:
    """The full qpos that locked joints are welded at."""
    if isinstance(lock, str):
        if lock == QPOS0:
            return model.qpos0.copy()
        keys = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_KEY, k) for k in range(model.nkey)]
        if lock in keys:
            return model.key_qpos[keys.index(lock)].copy()
        postures = []
        if myo_name is not None:
            import myo_sim
            postures = list(myo_sim.list_postures(myo_name))
        if lock in postures:
            import myo_sim
            probe = spec.copy()
            myo_sim.add_posture_keyframes(probe, myo_name, [lock])
            probe_model = probe.compile()
            return probe_model.key_qpos[probe_model.nkey - 1].copy()
        known = [QPOS0] + [k for k in keys if k] + [p for p in postures if p not in keys]
        raise ModelEditError(f"the model has no posture (keyframe) named {lock!r}{_nearest(lock, known)} "
                             f"(its postures are {known})", "lock")
    qpos = model.qpos0.copy()
    joints = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    for name, value in lock.items():
        if name not in joints:
            raise ModelEditError(f"the model has no joint named {name!r}{_nearest(name, joints)}", "lock")
        j = joints.index(name)
        if name not in locked_names:
            raise ModelEditError(f"the joint {name!r} is kept, not locked: it takes no lock value", "lock")
        if int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise ModelEditError(f"the joint {name!r} is a ball or free joint: lock it by a posture, not a number", "lock")
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not np.isfinite(value):
            raise ModelEditError(f"the lock value of {name!r} must be a finite number (its qpos), got {value!r}", "lock")
        qpos[model.jnt_qposadr[j]] = float(value)
    return qpos


def build(source, edits: ModelEdits = ModelEdits()) -> mujoco.MjSpec:
    """The spec of `source` (an MJCF path, `myo_sim:NAME`, or an MjSpec, left unchanged) with
    `edits` applied (module docstring), compiled once and checked; ModelEditError naming what is wrong."""
    spec, myo_name = load_source(source)
    try:
        model = spec.compile()
    except ValueError as err:
        raise ModelEditError(f"the model does not compile: {err}") from err
    obj = mujoco.mjtObj
    joint_names = [mujoco.mj_id2name(model, obj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    actuator_names = [mujoco.mj_id2name(model, obj.mjOBJ_ACTUATOR, a) for a in range(model.nu)]

    # the joints kept: those named, and (coupled = "follow") those an active joint equality ties to one
    if edits.keep_joints is None:
        kept = set(range(model.njnt))
    else:
        kept = set()
        for name in edits.keep_joints:
            kept.add(_index(joint_names, name, "joint", "keep_joints"))
    named = set(kept) if edits.keep_joints is not None else set()  # the joints that need an actuator
    couplings = [(int(model.eq_obj1id[e]), int(model.eq_obj2id[e])) for e in range(model.neq)
                 if model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT and model.eq_active0[e] and model.eq_obj2id[e] >= 0]
    if edits.coupled == "follow":
        grown = True
        while grown:
            grown = False
            for follower, leader in couplings:
                if leader in kept and follower not in kept:
                    kept.add(follower)
                    grown = True
    locked = set(range(model.njnt)) - kept
    qpos = _posture(spec, model, edits.lock, myo_name, {joint_names[j] for j in locked})

    # the actuators kept
    moves = [_actuator_joints(model, a) for a in range(model.nu)]
    if edits.keep_actuators is None:
        kept_actuators = {a for a in range(model.nu) if moves[a] & kept}
    else:
        kept_actuators = set()
        for name in edits.keep_actuators:
            a = _index(actuator_names, name, "actuator", "keep_actuators")
            if not moves[a] & kept:
                raise ModelEditError(f"the actuator {name!r} acts only on locked joints "
                                     f"{sorted(joint_names[j] for j in moves[a])}: it would move nothing", "keep_actuators")
            kept_actuators.add(a)
    driven = {follower for follower, leader in couplings if leader in kept}  # moved by their equality
    for j in sorted(named - driven):
        if not any(j in moves[a] for a in kept_actuators):
            raise ModelEditError(f"no actuator acts on the kept joint {joint_names[j]!r}: the edit leaves it unactuated",
                                 "keep_actuators" if edits.keep_actuators is not None else "keep_joints")

    # the compiled ids of the spec's elements, taken now: a deletion renumbers the elements after it
    elements = {kind: {e.id: e for e in getattr(spec, kind)} for kind in ("joints", "bodies", "actuators", "tendons")}
    _weld(spec, model, locked, qpos, elements)
    _prune(spec, model, kept, kept_actuators, elements)
    if not edits.contacts:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    try:
        edited = spec.compile()
    except ValueError as err:
        raise ModelEditError(f"the edited model does not compile: {err}") from err
    _check_bodies(model, edited, qpos)
    return spec


def _weld(spec: mujoco.MjSpec, model: mujoco.MjModel, locked: set, qpos: np.ndarray, elements) -> None:
    """Delete the `locked` joints, each body they moved welded at `qpos` (module docstring)."""
    by_id, bodies = elements["joints"], elements["bodies"]
    for b in range(1, model.nbody):
        joints = list(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
        if not set(joints) & locked:
            continue
        body = bodies[b]
        if body.frame is not None:
            raise ModelEditError(f"the body {body.name!r} is placed in a <frame>: its joints "
                                 f"{[model.joint(j).name for j in joints if j in locked]} cannot be locked here")
        if model.jnt_type[joints[0]] == mujoco.mjtJoint.mjJNT_FREE:  # the body's whole frame
            adr = model.jnt_qposadr[joints[0]]
            frame = (qpos[adr:adr + 3].copy(), qpos[adr + 3:adr + 7] / np.linalg.norm(qpos[adr + 3:adr + 7]))
            body.pos, body.quat = frame
            body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
            spec.delete(by_id[joints[0]])
            continue
        constant = (np.zeros(3), np.array([1.0, 0, 0, 0]))  # C: B ∘ T1 ∘ … = B ∘ C ∘ K1' ∘ …
        carried = []  # kept joints before the locked one: [j, anchor, axis] in the frame after C
        for j in joints:
            if j not in locked:
                carried.append([j, model.jnt_pos[j].copy(), model.jnt_axis[j].copy()])
                continue
            if (carried and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL) or any(
                    model.jnt_type[k] == mujoco.mjtJoint.mjJNT_BALL for k, _, _ in carried):
                raise ModelEditError(f"the joint {model.joint(j).name!r} of body {body.name!r}: a locked joint after "
                                     "a kept ball joint, or a locked ball joint after a kept joint, is not supported")
            pos, quat = _joint_transform(model, j, qpos)
            inverse = _quat_inv(quat)
            for entry in carried:  # K ∘ L = L ∘ (L⁻¹ K L): anchor and axis carried through L
                entry[1] = _quat_rotate(inverse, entry[1] - pos)
                entry[2] = _quat_rotate(inverse, entry[2])
            constant = _compose(constant, (pos, quat))
        frame = _compose((model.body_pos[b], model.body_quat[b]), constant)
        body.pos, body.quat = frame[0], frame[1] / np.linalg.norm(frame[1])
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        for j, anchor, axis in carried:
            joint = by_id[j]
            if joint.frame is not None:
                raise ModelEditError(f"the joint {joint.name!r} is placed in a <frame>: the locked joints of its "
                                     f"body {body.name!r} cannot be folded into it")
            joint.pos, joint.axis = anchor, axis
        for j in joints:
            if j in locked:
                spec.delete(by_id[j])


def _prune(spec: mujoco.MjSpec, model: mujoco.MjModel, kept: set, kept_actuators: set, elements) -> None:
    """Delete the actuators not kept, then the tendons, equalities and sensors left referring to
    nothing, keep the muscles as the source compiled them, and carry the keyframes over."""
    obj = mujoco.mjtObj
    gone_joints = {mujoco.mj_id2name(model, obj.mjOBJ_JOINT, j) for j in range(model.njnt) if j not in kept}
    keys = [(k.name, model.key_time[i], model.key_qpos[i].copy(), model.key_qvel[i].copy(), model.key_act[i].copy(),
             model.key_ctrl[i].copy()) for i, k in enumerate(spec.keys)]
    for k in list(spec.keys):
        spec.delete(k)
    kept_names = []
    for a, actuator in elements["actuators"].items():
        if a not in kept_actuators:
            spec.delete(actuator)
            continue
        kept_names.append(a)
        if model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_MUSCLE:
            # its force as the source has it: force="-1" means scale / acc0, and acc0 is the source's
            gain, bias = model.actuator_gainprm[a].copy(), model.actuator_biasprm[a].copy()
            if gain[2] < 0:
                gain[2] = gain[3] / model.actuator_acc0[a]
                if model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_MUSCLE:
                    bias[2] = gain[2]
            actuator.gainprm, actuator.biasprm = gain, bias
            actuator.lengthrange = model.actuator_lengthrange[a]
    used = {model.actuator_trnid[a][0] for a in kept_names
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON}
    freed = {model.actuator_trnid[a][0] for a in range(model.nu) if a not in kept_actuators
             and model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON} - used  # their actuators deleted
    for eq in spec.equalities:
        if eq.type == mujoco.mjtEq.mjEQ_TENDON:
            used |= {model.tendon(n).id for n in (eq.name1, eq.name2) if n}
    for sensor in spec.sensors:
        if sensor.objtype == obj.mjOBJ_TENDON and sensor.objname:
            used.add(model.tendon(sensor.objname).id)
    gone_tendons = set()
    for t, tendon in elements["tendons"].items():
        spans = _tendon_joints(model, t)
        passive = (model.tendon_stiffness[t] != 0 or model.tendon_damping[t] != 0 or model.tendon_frictionloss[t] != 0
                   or model.tendon_limited[t])
        fixed_gone = {int(model.wrap_objid[w]) for w in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t])
                      if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT} - kept
        if t not in used and (not spans & kept or (t in freed and not passive)):
            gone_tendons.add(tendon.name)
            spec.delete(tendon)
            continue
        if fixed_gone:
            raise ModelEditError(f"the fixed tendon {tendon.name!r} runs over the kept joints and the locked "
                                 f"{sorted(model.joint(j).name for j in fixed_gone)}: lock or keep them all")
        if tendon.springlength[0] == -1:
            tendon.springlength = model.tendon_lengthspring[t]
    for eq in list(spec.equalities):
        names = {eq.name1, eq.name2} - {""}
        if (eq.type == mujoco.mjtEq.mjEQ_JOINT and names & gone_joints) or \
                (eq.type == mujoco.mjtEq.mjEQ_TENDON and names & gone_tendons):
            spec.delete(eq)
    gone_actuators = {mujoco.mj_id2name(model, obj.mjOBJ_ACTUATOR, a) for a in range(model.nu)} - \
        {mujoco.mj_id2name(model, obj.mjOBJ_ACTUATOR, a) for a in kept_names}
    for sensor in list(spec.sensors):
        gone = {obj.mjOBJ_JOINT: gone_joints, obj.mjOBJ_TENDON: gone_tendons, obj.mjOBJ_ACTUATOR: gone_actuators}
        if sensor.objname in gone.get(sensor.objtype, ()) or sensor.refname in gone.get(sensor.reftype, ()):
            spec.delete(sensor)
    joints = sorted(kept)
    qadr = np.concatenate([np.arange(model.jnt_qposadr[j], model.jnt_qposadr[j] + _width(model, j, "q")) for j in joints]
                          or [np.zeros(0, int)]).astype(int)
    vadr = np.concatenate([np.arange(model.jnt_dofadr[j], model.jnt_dofadr[j] + _width(model, j, "v")) for j in joints]
                          or [np.zeros(0, int)]).astype(int)
    actuators = sorted(kept_names)
    aadr = np.concatenate([np.arange(model.actuator_actadr[a], model.actuator_actadr[a] + model.actuator_actnum[a])
                           for a in actuators if model.actuator_actnum[a]] or [np.zeros(0, int)]).astype(int)
    for name, time, kq, kv, ka, kc in keys:
        spec.add_key(name=name, time=time, qpos=kq[qadr], qvel=kv[vadr], act=ka[aadr], ctrl=kc[actuators])


def _width(model: mujoco.MjModel, j: int, what: str) -> int:
    kind = model.jnt_type[j]
    if kind == mujoco.mjtJoint.mjJNT_FREE:
        return 7 if what == "q" else 6
    if kind == mujoco.mjtJoint.mjJNT_BALL:
        return 4 if what == "q" else 3
    return 1


def _check_bodies(source: mujoco.MjModel, edited: mujoco.MjModel, qpos: np.ndarray) -> None:
    """Every body of `edited`, at the kept joints' values of `qpos`, where the source's lies at
    `qpos`: the welds are right (a failure here is a bug of this module, not of the input)."""
    full = mujoco.MjData(source)
    full.qpos[:] = qpos
    mujoco.mj_kinematics(source, full)
    data = mujoco.MjData(edited)
    for j in range(edited.njnt):
        name = mujoco.mj_id2name(edited, mujoco.mjtObj.mjOBJ_JOINT, j)
        js = source.joint(name).id
        n = _width(edited, j, "q")
        data.qpos[edited.jnt_qposadr[j]:edited.jnt_qposadr[j] + n] = qpos[source.jnt_qposadr[js]:source.jnt_qposadr[js] + n]
    mujoco.mj_kinematics(edited, data)
    for b in range(1, edited.nbody):
        s = source.body(edited.body(b).name).id if edited.body(b).name else b
        if not (np.allclose(data.xpos[b], full.xpos[s], atol=1e-9) and np.allclose(data.xmat[b], full.xmat[s], atol=1e-9)):
            raise ModelEditError(f"internal error: the body {edited.body(b).name!r} moved when its joints were locked")


# ---------------------------------------------------------------- the file

def cache_folder() -> Path:
    """Where `write` puts edited models: $USOOC_MODEL_CACHE, else $XDG_CACHE_HOME/usooc_mj/models
    (~/.cache/usooc_mj/models)."""
    if os.environ.get(_CACHE_VARIABLE):
        return Path(os.environ[_CACHE_VARIABLE]).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache").expanduser() / "usooc_mj" / "models"


def mjcf(spec: mujoco.MjSpec, description: str) -> str:
    """The MJCF text of `spec`, its first line the MARKER comment with `description` (what it was made from)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        text = spec.to_xml()
    return f"{MARKER}{description.replace('--', '- -')} -->\n{text}"


def write(spec: mujoco.MjSpec, description: str, folder: Optional[Path] = None) -> Path:
    """Write `spec`'s MJCF (`mjcf`) to `folder` (default `cache_folder()`) as <sha256>.xml, atomically;
    the file's path. The same model gives the same file."""
    text = mjcf(spec, description)
    digest = hashlib.sha256(text.encode()).hexdigest()
    folder = Path(folder) if folder is not None else cache_folder()
    path = folder / f"{digest[:24]}.xml"
    if not path.is_file() or path.read_text() != text:
        folder.mkdir(parents=True, exist_ok=True)
        temporary = folder / f".{digest[:24]}.{os.getpid()}.tmp"
        temporary.write_text(text)
        os.replace(temporary, path)
    return path


def is_edited(path) -> bool:
    """Whether the MJCF file at `path` was written by `write` (its first line is the MARKER)."""
    try:
        with open(path, "rb") as f:
            return f.read(len(MARKER.encode())) == MARKER.encode()
    except OSError:
        return False


def describe(source, edits: Optional[ModelEdits]) -> str:
    """One line saying what an edited model was made from, for the file's first line."""
    source = str(source)
    return source if edits is None else f"{source} with {edits}"


def edited_model(source, edits: Optional[ModelEdits] = None, folder: Optional[Path] = None) -> Path:
    """The MJCF file of `source` with `edits` (None: the source as it is, e.g. a myo_sim name), written
    by `write`."""
    spec = build(source, edits) if edits is not None else load_source(source)[0]
    if edits is None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "Attaching a spec with an empty prefix…", again
                spec.compile()
        except ValueError as err:
            raise ModelEditError(f"the model {source} does not compile: {err}") from err
    return write(spec, describe(source, edits), folder)
