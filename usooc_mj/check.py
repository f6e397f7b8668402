"""`usooc check MODEL.xml`: what a study would see of an MJCF model, and what it needs to know.

`inspect(path, duration, nodes)` returns a `ModelReport`: the state vector x = (qpos, qvel, act) in
order with names, the controls with their dynamics and ranges, tendons, sites, keyframes, the
timestep, gravity, joint ranges, qpos0 (and whether it lies on a joint limit) and the passive rest
posture (`passive_rest`); `errors` (what makes the model unusable for the engine) and `warnings`
(what a user should know before a study: MuJoCo's muscle clamp, fast activations, a grid the
timestep does not divide, contacts, qpos0 on a limit) and `notes` (how the engine reads what the
model leaves open: the bounds of a ctrl without a usable ctrlrange, `mjsystem.control_bounds`).
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional

import mujoco
import numpy as np

from .errors import ModelError
from .mjsystem import ACTIVATION_GAIN, MjSystem, activation_gain_actuators, unsmoothed_muscles
from .montecarlo import grid_message
from .modelpath import resolve_model
from .muscle_pulses import REFERENCE_ACTIVATION, relaxed_hold

TYPICAL_INTERVAL = 0.010  # s: the collocation interval of the shipped studies (h = 10 ms)
LIMIT_TOLERANCE = 1e-6    # rad or m: a joint this close to an end of its range (or past it) is on its limit
REST_DURATION = 5.0       # s of model time simulated to find the passive rest
REST_QVEL = 1e-4          # rad/s or m/s: the largest |qvel| of a posture at rest
REST_QACC = 1e-3          # rad/s² or m/s²: the largest |qacc| of a posture at rest
LENGTHRANGE_FIX = ("MuJoCo's lengthrange computation did not converge. The usual fix: give the actuator its "
                   "lengthrange explicitly (lengthrange=\"Lmin Lmax\", the tendon's lengths over the joint ranges), "
                   "or <compiler><lengthrange useexisting=\"true\" inttotal=\"50\" tolrange=\"0.1\"/></compiler>")


@dataclass
class ModelReport:
    """What `usooc check` prints; `lines` the description, `notes`, `warnings` and `errors` the findings
    (notes and warnings leave a model usable)."""

    path: Path
    lines: List[str] = field(default_factory=list)
    notes: List[str] = field(default_factory=list)
    warnings: List[str] = field(default_factory=list)
    errors: List[str] = field(default_factory=list)

    @property
    def usable(self) -> bool:
        return not self.errors

    def text(self) -> str:
        out = [f"model: {self.path}", *self.lines]
        out += [f"note: {n}" for n in self.notes]
        out += [f"warning: {w}" for w in self.warnings]
        out += [f"error: {e}" for e in self.errors]
        out.append("usable by usooc_mj: " + ("yes" if self.usable else "no"))
        return "\n".join(out)


def _name(m, kind, i):
    return mujoco.mj_id2name(m, kind, i) or f"#{i}"


def _range(lo, hi, unit=""):
    return f"[{lo:g}, {hi:g}]{unit}"


def inspect(path, duration: Optional[float] = None, nodes: Optional[int] = None) -> ModelReport:
    """The report on the MJCF at `path`; with `duration` (s) and `nodes`, also whether the model's
    timestep divides the grid step h = duration/nodes."""
    report = ModelReport(resolve_model(path))
    try:
        spec = mujoco.MjSpec.from_file(str(report.path))
        m = spec.compile()
    except (ValueError, FileNotFoundError) as err:
        message = str(err)
        report.errors.append(f"MuJoCo could not load the model: {message}")
        if "lengthrange" in message.lower():
            report.errors.append(LENGTHRANGE_FIX)
        return report
    _describe(report, m)
    try:
        system = MjSystem(report.path)
    except ModelError as err:
        report.errors.append(str(err))
        return report
    report.notes += system.ctrl_notes
    for i in range(m.nu):
        if not (np.isfinite(system.ctrl_lo[i]) or np.isfinite(system.ctrl_hi[i])):
            report.notes.append(f"actuator {system.control_names[i] or f'#{i}'!r} is not ctrllimited: the solver "
                                "commands its ctrl without bounds, held only by the effort cost (MuJoCo applies any "
                                "ctrl to it)")
    report.lines.append(_rest_line(passive_rest(m), m))
    _warn(report, m, system, duration, nodes)
    return report


@dataclass(frozen=True)
class PassiveRest:
    """Where a model comes to rest with every ctrl at its smallest (`passive_rest`): `qpos` (nq),
    `qvel` and `qacc` (nv; rad or m, per s, per s²) at the end, after `time` s of model time;
    `settled` when it ends with |qvel| ≤ REST_QVEL and |qacc| ≤ REST_QACC; `unstable` when MuJoCo
    reported a bad qacc on the way."""

    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    time: float
    settled: bool
    unstable: bool = False


def smallest_ctrl(m: mujoco.MjModel) -> np.ndarray:
    """Each actuator's smallest command (nu,): the low end of its ctrlrange where ctrllimited, else 0
    (a muscle's own clamp, or no command)."""
    return np.where(m.actuator_ctrllimited.astype(bool), m.actuator_ctrlrange[:, 0], 0.0)


def passive_rest(m: mujoco.MjModel, duration: float = REST_DURATION) -> PassiveRest:
    """Simulate `m` as written (its integrator, timestep, damping, gravity) from qpos0 at rest with
    every ctrl at `smallest_ctrl` for up to `duration` s of model time, stopping at the first step
    where it is at rest (|qvel| ≤ REST_QVEL and |qacc| ≤ REST_QACC, in rad or m per s and s²)."""
    data = mujoco.MjData(m)
    data.ctrl[:] = smallest_ctrl(m)
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
    settled = unstable = False
    for _ in range(int(np.ceil(duration / m.opt.timestep))):
        mujoco.mj_step(m, data)  # leaves qacc of the step's start, qvel of its end
        unstable = bool(data.warning[bad].number)
        settled = bool(np.all(np.abs(data.qvel) <= REST_QVEL) and np.all(np.abs(data.qacc) <= REST_QACC))
        if settled or unstable:
            break
    return PassiveRest(data.qpos.copy(), data.qvel.copy(), data.qacc.copy(), data.time, settled and not unstable,
                       unstable)


def joint_limit(m: mujoco.MjModel, joint: int, value: float) -> Optional[str]:
    """"lower" or "upper" when a hinge or slide joint's position `value` (rad or m) lies on that
    end of its range (within LIMIT_TOLERANCE, or past it), None when inside or not limited."""
    if not m.jnt_limited[joint] or m.jnt_type[joint] not in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                                             int(mujoco.mjtJoint.mjJNT_SLIDE)):
        return None
    lo, hi = m.jnt_range[joint]
    return "lower" if value <= lo + LIMIT_TOLERANCE else "upper" if value >= hi - LIMIT_TOLERANCE else None


def _posture(m: mujoco.MjModel, qpos) -> str:
    """Each joint's position in `qpos`, by name, with the limit it lies on."""
    parts = []
    for j in range(m.njnt):
        adr = m.jnt_qposadr[j]
        width = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(int(m.jnt_type[j]), 1)
        value = " ".join(f"{v:.6g}" for v in qpos[adr:adr + width])
        limit = joint_limit(m, j, qpos[adr]) if width == 1 else None
        parts.append(f"{_name(m, mujoco.mjtObj.mjOBJ_JOINT, j)} {value}" + (f" (on its {limit} limit)" if limit else ""))
    return ", ".join(parts) or "no joints"


def _rest_line(rest: PassiveRest, m: mujoco.MjModel) -> str:
    head = "passive rest (from qpos0, every ctrl at its smallest): "
    if rest.settled:
        return head + f"{_posture(m, rest.qpos)}, at rest after {rest.time:.3g} s"
    why = ("MuJoCo reported a bad qacc" if rest.unstable else
           f"still moving after {rest.time:.3g} s: |qvel| up to {np.max(np.abs(rest.qvel)):.2g} (at rest ≤ {REST_QVEL:g}), "
           f"|qacc| up to {np.max(np.abs(rest.qacc)):.2g} (≤ {REST_QACC:g})")
    return head + f"did not settle ({why}; last posture {_posture(m, rest.qpos)})"


def _describe(report: ModelReport, m: mujoco.MjModel):
    O = mujoco.mjtObj
    add = report.lines.append
    add(f"timestep: {m.opt.timestep:g} s, integrator {mujoco.mjtIntegrator(m.opt.integrator).name.removeprefix('mjINT_')}")
    add(f"gravity: [{', '.join(f'{g:g}' for g in m.opt.gravity)}] m/s²")
    joints = [_name(m, O.mjOBJ_JOINT, j) for j in range(m.njnt)]
    acts = [_name(m, O.mjOBJ_ACTUATOR, i) for i in range(m.nu) if m.actuator_actnum[i] > 0]
    names = joints + [f"{j}_dot" for j in joints] + [f"act_{a}" for a in acts]
    add(f"state x ({len(names)}; qpos, qvel, act):")
    for i, n in enumerate(names):
        add(f"  x[{i}] {n}")
    add(f"joints ({m.njnt}):")
    for j in range(m.njnt):
        kind = mujoco.mjtJoint(m.jnt_type[j]).name.removeprefix("mjJNT_").lower()
        limits = _range(*m.jnt_range[j]) if m.jnt_limited[j] else "unlimited"
        add(f"  {joints[j]}: {kind}, range {limits}, stiffness {m.jnt_stiffness[j]:g}, "
            f"damping {m.dof_damping[m.jnt_dofadr[j]]:g}")
    add(f"qpos0: {_posture(m, m.qpos0)}")
    add(f"controls u ({m.nu}):")
    in_activation = set(activation_gain_actuators(m))
    for i in range(m.nu):
        dyn = mujoco.mjtDyn(m.actuator_dyntype[i]).name.removeprefix("mjDYN_").lower()
        gain = mujoco.mjtGain(m.actuator_gaintype[i]).name.removeprefix("mjGAIN_").lower()
        if i in in_activation:
            gain += f" and in its activation by gainprm[3] = {m.actuator_gainprm[i, 3]:g} ({ACTIVATION_GAIN}, applied by usooc_mj)"
        trn = mujoco.mjtTrn(m.actuator_trntype[i]).name.removeprefix("mjTRN_").lower()
        target = m.actuator_trnid[i, 0]
        target_name = _name(m, {"joint": O.mjOBJ_JOINT, "tendon": O.mjOBJ_TENDON, "site": O.mjOBJ_SITE,
                                "body": O.mjOBJ_BODY}.get(trn, O.mjOBJ_JOINT), target) if target >= 0 else "-"
        ctrl = _range(*m.actuator_ctrlrange[i]) if m.actuator_ctrllimited[i] else "unlimited"
        add(f"  u[{i}] {_name(m, O.mjOBJ_ACTUATOR, i)}: dyntype {dyn}, gain {gain}, on {trn} {target_name}, "
            f"ctrlrange {ctrl}")
    add(f"tendons ({m.ntendon}): " + (", ".join(_name(m, O.mjOBJ_TENDON, i) for i in range(m.ntendon)) or "none"))
    add(f"sites ({m.nsite}): " + (", ".join(_name(m, O.mjOBJ_SITE, i) for i in range(m.nsite)) or "none"))
    add(f"keyframes ({m.nkey}): " + (", ".join(_name(m, O.mjOBJ_KEY, i) for i in range(m.nkey)) or "none"))


def _activation_times(m, i):
    """The shortest and longest time constant (s) of actuator i's activation, or None without one."""
    dyn = m.actuator_dyntype[i]
    if dyn in (int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT)):
        return m.actuator_dynprm[i, 0], m.actuator_dynprm[i, 0]
    if dyn == int(mujoco.mjtDyn.mjDYN_MUSCLE):
        # MuJoCo's muscle: τ_act (0.5 + 1.5 a) while activating, τ_deact / (0.5 + 1.5 a) while relaxing
        act, deact = m.actuator_dynprm[i, :2]
        return min(0.5 * act, deact / 2.0), max(2.0 * act, 2.0 * deact)
    return None


def _warn_pulses(report: ModelReport, m, system: MjSystem, muscles):
    """A warning for each set of muscles whose activation (τ_act, τ_deact, tausmooth) holds
    REFERENCE_ACTIVATION more cheaply by fast pulses than by a steady command (muscle_pulses)."""
    groups = {}
    for i in muscles:
        groups.setdefault(tuple(m.actuator_dynprm[i, :3]), []).append(i)
    a = REFERENCE_ACTIVATION
    for prm, members in groups.items():
        hold = relaxed_hold(prm, a, ctrl_min=float(np.clip(system.ctrl_lo[members].min(), 0.0, a)))
        if hold.effort_ratio < 0.99:
            switching = prm[2] == 0
            report.warnings.append(
                f"pulsed commands are cheaper than steady ones on {', '.join(system.control_names[i] for i in members)}"
                f" (τ_act {prm[0]:g} s, τ_deact {prm[1]:g} s, tausmooth {prm[2]:g}): switching fast between ctrl "
                f"{hold.low:.3f} and {hold.high:.3f} ({100 * hold.duty:.0f} % of the time high) holds activation "
                f"{a:g} at {100 * hold.effort_ratio:.0f} % of the effort of the steady ctrl {a:g}, so under an effort "
                "cost on ctrl the optimal open-loop command chatters, and a plan on a grid is as smooth as the grid "
                "makes it" + ("; with tausmooth 0 no collocation solve of such muscles' own ctrl has converged "
                              "(MyoSuite's elbow, the six-muscle arm), so a study file commands them by these "
                              "pulses by default ([solver] muscle_commands = \"pulsed\")" if switching else "") +
                " (docs/solver.md, \"Why no solve converges on MuJoCo's muscles as written\")")


def _warn(report: ModelReport, m, system: MjSystem, duration, nodes):
    O = mujoco.mjtObj
    warn = report.warnings.append
    muscles = [i for i in range(m.nu) if m.actuator_dyntype[i] == int(mujoco.mjtDyn.mjDYN_MUSCLE)]
    if muscles:
        warn(f"MuJoCo clamps a muscle's ctrl to [0, 1] inside its activation dynamics "
             f"({', '.join(system.control_names[i] for i in muscles)}): the replay adds control noise to the "
             "activation (G dW, Euler–Maruyama on the solver's SDE), never to the clamped ctrl")
    switching = unsmoothed_muscles(m)
    if switching:
        warn(f"tausmooth 0 on {', '.join(system.control_names[i] for i in switching)}: MuJoCo switches the "
             "activation time constant at ctrl = act, a kink in u on which Newton-type solves stall; a study file "
             "commands such muscles by fast pulses between a high and a low ctrl, each on its own side of the "
             "switch (the default, [solver] muscle_commands = \"pulsed\"; its plan replays on your model as "
             "written), or give the solver a smooth blend ([solver] tausmooth = 0.2: the solver's model only) "
             "or set tausmooth on each <muscle> (MuJoCo rejects it in <default>)")
    _warn_pulses(report, m, system, muscles)
    for j in range(m.njnt):
        limit = joint_limit(m, j, m.qpos0[m.jnt_qposadr[j]])
        if limit:
            warn(f"qpos0 puts {system.state_names[j]} on its {limit} limit ({m.qpos0[m.jnt_qposadr[j]]:g}): a study "
                 "starting there starts on the limit's constraint, where MuJoCo's dynamics are not smooth; start "
                 "inside the range (e.g. at the passive rest)")
    fast, fastest = {}, float("inf")
    for i in range(m.nu):
        times = _activation_times(m, i)
        if times is None:
            continue
        fastest = min(fastest, times[0])
        if times[0] < TYPICAL_INTERVAL:
            fast.setdefault(round(1e3 * times[0], 3), []).append(system.control_names[i])
    for ms, names in fast.items():
        warn(f"activation time constants down to {ms:g} ms ({', '.join(names)}), shorter than a typical "
             f"collocation interval ({1e3 * TYPICAL_INTERVAL:g} ms): the trapezoid smooths dynamics faster than its "
             "step; check the answer on a finer grid (--nodes)")
    if duration is not None and nodes is not None:
        steps = duration / nodes / m.opt.timestep
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            warn(grid_message(duration, m.opt.timestep, nodes) + " (the replay needs a whole number)")
    else:
        warn(f"the replay needs a grid step h = T/N that is a whole number of timesteps ({m.opt.timestep:g} s); "
             "give --duration and --nodes to check a grid")
    if m.opt.timestep > 0.002 or m.opt.timestep > 1.01 * fastest / 10:  # 1 %: a step of exactly a tenth passes
        warn(f"timestep {m.opt.timestep:g} s: the Monte Carlo replay integrates at this step, while the solver's "
             "moments are exact in time up to the grid; above ~2 ms, or above a tenth of the fastest activation "
             f"time constant ({1e3 * fastest:g} ms), the replay's own error can dominate the comparison of "
             "predicted and sampled moments (replay on a finer timestep to see: usooc validate --model)")
    data = mujoco.MjData(m)
    for key in [None, *range(m.nkey)]:
        if key is not None:
            mujoco.mj_resetDataKeyframe(m, data, key)
        mujoco.mj_forward(m, data)
        if data.ncon:
            where = "qpos0" if key is None else f"keyframe {_name(m, O.mjOBJ_KEY, key)!r}"
            warn(f"{data.ncon} contact(s) at {where}: a contact switching on or off between finite-difference "
                 "points makes the derivatives wrong there; the engine assumes smooth, contact-free dynamics")
            break
    ctype, caff, body, parent = m.geom_contype, m.geom_conaffinity, m.geom_bodyid, m.body_parentid
    filter_parent = not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT

    def collide(i, j):
        """MuJoCo's rule: other bodies, contype/conaffinity compatible, not a child with its parent
        (unless the parent is the world) while the parent filter is on."""
        a, b = body[i], body[j]
        family = (parent[a] == b and b != 0) or (parent[b] == a and a != 0)
        return a != b and bool((ctype[i] & caff[j]) or (ctype[j] & caff[i])) and not (filter_parent and family)

    pairs = sum(collide(i, j) for i in range(m.ngeom) for j in range(i + 1, m.ngeom))
    if pairs and not (m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT):
        report.lines.append(f"contacts: {pairs} pairs of geoms can collide (contype/conaffinity, parent filter); "
                            "the engine does not model contact: check that none touch during the movement")
