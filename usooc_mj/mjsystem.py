"""An MJCF model as a controlled system: state x = (qpos, qvel, act), control u = ctrl.

MuJoCo plumbing only: loading and checking the model, resolving named elements, and evaluating
the drift f(x, u, t; ξ) = (qvel, qacc, act_dot) for many rows at once with `mujoco.batch`.
What ξ does to the model (usooc_mj.disturbances) and how the muscles' rest point moves in time
(`AffineGainReference`) are declared by the study and referred to by MJCF name. A gain that is
affine in the actuator's own activation as well (`ACTIVATION_GAIN`) is declared in the MJCF.
"""

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from .disturbances import element_id
from .errors import ModelError, SimulationError


@dataclass(frozen=True)
class SiteOutput:
    """An output y(x, u) for costs, constraints and feedback: a site's world position, linear velocity
    or linear acceleration (MuJoCo's framepos / framelinvel / framelinacc, the last including −g)
    along the given world axes."""

    site: str
    quantity: str  # "position", "velocity" or "acceleration"
    axes: Sequence[int] = (0, 1, 2)


@dataclass(frozen=True)
class AffineGainReference:
    """A moving rest point for actuators with affine gain on fixed tendons (Hogan's Eq. 28).

    With gain = g0 + g1·L + g2·L' written in the MJCF for a rest point at q = 0, the engine sets
    g0(t) = g0 − g1·Lr(t) − g2·Lr'(t), where Lr is the tendon length at the reference joint
    position qr(t) of `joint`, so that the gain becomes g0 + g1·(L − Lr) + g2·(L' − Lr').
    `reference(t)` returns (qr, qr_dot) in the joint's units.
    """

    joint: str
    actuators: Sequence[str]
    reference: Callable[[np.ndarray], tuple]


# Threads of each mujoco.batch call (0: all CPUs). A Dask worker, one of several processes sharing
# the machine's cores, sets it to 1 (usooc_mj.distributed), so that the workers do not oversubscribe.
BATCH_THREADS = 0


def use_threads(n: int) -> None:
    """Run every mujoco.batch made from now on on n threads (0: all CPUs)."""
    global BATCH_THREADS
    BATCH_THREADS = int(n)


# The MJCF's <custom><text name=ACTIVATION_GAIN data="NAME NAME …"/> lists the <general> actuators
# with gaintype="affine" whose gain is also affine in their own activation a:
#     gain = gainprm[0] + gainprm[3]·a + gainprm[1]·L + gainprm[2]·L',  force = gain·a + bias,
# so that the force has a term gainprm[3]·a² (Katayama & Kawato's muscle, mjmodels/kawato_arm.xml:
# a stiffness affine in the command times a rest length shifted by it). MuJoCo itself ignores
# gainprm[3] for an affine gain: MjSystem writes gainprm[0] + gainprm[3]·a into gainprm[0] of each
# simulation before every evaluation and step, at the activation the step starts from.
ACTIVATION_GAIN = "usooc_activation_gain"


def activation_gain_actuators(model: mujoco.MjModel) -> np.ndarray:
    """Indices of the actuators that the model's ACTIVATION_GAIN text names (none without it);
    raises ModelError for a name that is not an actuator, or one that is not affine in its gain, has
    no activation of its own or has gainprm[3] = 0 (nothing to apply)."""
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, ACTIVATION_GAIN)
    if key < 0:
        return np.zeros(0, int)
    adr, size = model.text_adr[key], model.text_size[key]
    names = bytes(model.text_data[adr:adr + size - 1]).decode().split()
    ids = []
    for name in names:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if i < 0:
            raise ModelError(f"<custom><text name={ACTIVATION_GAIN!r}> names {name!r}, which is not an actuator")
        if (model.actuator_gaintype[i] != int(mujoco.mjtGain.mjGAIN_AFFINE) or model.actuator_actnum[i] != 1
                or model.actuator_gainprm[i, 3] == 0):
            raise ModelError(f"actuator {name!r} is named in {ACTIVATION_GAIN!r} but needs gaintype='affine', an "
                             "activation (a dyntype) and a non-zero gainprm[3], the gain per unit activation")
        ids.append(i)
    return np.array(ids, int)


def unsmoothed_muscles(model: mujoco.MjModel) -> list:
    """Indices of the actuators with MuJoCo's muscle activation whose tausmooth (dynprm[2]) is 0:
    their activation time constant switches at ctrl = act."""
    return [i for i in range(model.nu) if model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_MUSCLE
            and model.actuator_dynprm[i, 2] == 0]


class SwitchingMuscleWarning(UserWarning):
    """Dynamics built on a <muscle> whose tausmooth is 0 and commanded by its own ctrl: the effort-optimal
    command chatters and no collocation solve of it converges (FiniteDifferenceDynamics warns of it)."""


def _actuator_label(model: mujoco.MjModel, i: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
    return repr(name) if name else f"#{i} (unnamed)"


def control_bounds(model: mujoco.MjModel):
    """(lo, hi, notes): the bounds (nu,) the solver commands each ctrl within, and notes (lines of text,
    `usooc check` prints them) naming the actuators whose bounds are not their written ctrlrange.
    Raises ModelError, naming the actuator, for a ctrlrange the engine cannot command.

    MuJoCo's own rule: a ctrl is clamped to its ctrlrange where the actuator is ctrllimited (with
    MuJoCo's default ctrllimited="auto", limited iff a range lo < hi is written), else not at all. An
    actuator with MuJoCo's muscle activation (dyntype muscle: <muscle>, or <general dyntype="muscle">)
    then clamps its ctrl to [0, 1] inside its dynamics (mju_muscleDynamics), whatever its ctrlrange,
    and its force feels the ctrl only through that activation. So such an actuator's bounds are
    [0, 1] where it has no usable ctrlrange (none written, ctrllimited="false", or an empty range
    such as "0 0"), what MuJoCo's muscle does with any ctrl, and its ctrlrange intersected with
    [0, 1] where that range reaches outside it (a ctrl beyond [0, 1] acts as the end of it, a flat
    stretch the solver would only wander on); a ctrlrange that leaves no room inside [0, 1] (e.g.
    "1 2": the muscle is always fully on) is refused. Any other actuator keeps MuJoCo's treatment:
    its ctrlrange where ctrllimited, unbounded where not (a motor, a filter: the effort cost bounds
    the optimum; the guesses start such a ctrl at 0), except a range written with its low end above
    its high one, which MuJoCo drops without a word and is refused here."""
    lo, hi, notes, unlimited = np.full(model.nu, -np.inf), np.full(model.nu, np.inf), [], []
    for i in range(model.nu):
        limited = bool(model.actuator_ctrllimited[i])
        a, b = (float(v) for v in model.actuator_ctrlrange[i])
        label = _actuator_label(model, i)
        if model.actuator_dyntype[i] == int(mujoco.mjtDyn.mjDYN_MUSCLE):
            if not limited:
                lo[i], hi[i] = 0.0, 1.0
                unlimited.append(label)
                continue
            lo[i], hi[i] = max(a, 0.0), min(b, 1.0)
            if not hi[i] > lo[i]:
                raise ModelError(f"actuator {label} is a muscle with ctrlrange [{a:g}, {b:g}], which leaves no room "
                                 "inside [0, 1], where MuJoCo's muscle clamps its ctrl: its activation cannot be "
                                 "commanded; give it a ctrlrange inside [0, 1] (e.g. ctrlrange=\"0 1\")")
            if (lo[i], hi[i]) != (a, b):
                notes.append(f"actuator {label} is a muscle with ctrlrange [{a:g}, {b:g}], partly outside [0, 1], "
                             f"where MuJoCo's muscle clamps its ctrl: its ctrl is bounded to [{lo[i]:g}, {hi[i]:g}]")
        elif limited:
            lo[i], hi[i] = a, b
        elif a > b:
            raise ModelError(f"actuator {label} has ctrlrange [{a:g}, {b:g}], low above high, which MuJoCo drops "
                             "(it leaves the ctrl unlimited): write it as \"low high\" with low < high, or remove it")
    if unlimited:
        notes.insert(0, f"{'muscle' if len(unlimited) == 1 else 'muscles'} {', '.join(unlimited)} without a usable "
                        "ctrlrange (none, ctrllimited=\"false\" or an empty range): ctrl bounded to [0, 1], the range "
                        "MuJoCo's muscle clamps any ctrl to inside its activation dynamics")
    return lo, hi, notes


class MjSystem:
    """A loaded, checked MJCF model with its ξ actions and time-varying parameters.

    Attributes: nx, nu, nxi (sizes of x, u, ξ), state_names, control_names, ctrl_lo, ctrl_hi
    (`control_bounds`: a muscle without a usable ctrlrange gets [0, 1]), ctrl_notes (why any bound
    differs from the written ctrlrange), state_lo, state_hi (`smooth_state_range`).
    """

    def __init__(self, model_path, disturbances: Sequence = (), reference: Optional[AffineGainReference] = None,
                 outputs: Sequence[SiteOutput] = (), tausmooth: Optional[float] = None):
        """disturbances: one usooc_mj.disturbances kind per component of ξ; outputs: the
        SiteOutputs y(x, u) that costs may use (evaluated with the drift). tausmooth: MuJoCo's
        `tausmooth` (in ctrl units) given to every <muscle> whose own is 0, which blends its
        activation and deactivation time constants smoothly over |u − a| < tausmooth/2 instead of
        switching at u = a, a kink in u that Newton-type solves stall on; None: the model as written."""
        self.model_path = Path(model_path)
        if not self.model_path.is_file():
            raise ModelError(f"MJCF file not found: {self.model_path}")
        self.disturbances, self.outputs = tuple(disturbances), tuple(outputs)
        self.model = self._compile()
        m = self.model
        if tausmooth is not None:
            switching = unsmoothed_muscles(m)
            if not switching:
                raise ModelError(f"tausmooth: {self.model_path} has no <muscle> actuator whose tausmooth is 0")
            m.actuator_dynprm[switching, 2] = tausmooth
        self._check_layout()
        self.nq, self.nv, self.na, self.nu = m.nq, m.nv, m.na, m.nu
        self.nx = m.nq + m.nv + m.na
        self.nxi = len(disturbances)
        self.ny = sum(len(o.axes) for o in self.outputs)
        self._resolve_disturbances()
        self.reference = reference
        if reference is not None:
            self._setup_reference(reference)
            both = sorted(set(self._ref_actuators) & {j for a in self._actions for j in a.actuators})
            if both:
                raise ModelError(f"actuators {[self.model.actuator(j).name for j in both]} have a moving rest point "
                                 "and an uncertain gain: the two would set the same gain parameters")
        self._act_gain = activation_gain_actuators(m)
        others = (set(self._ref_actuators) if reference is not None else set()) | {
            j for a in self._actions for j in a.actuators}
        both = sorted(set(self._act_gain) & others)
        if both:
            raise ModelError(f"actuators {[m.actuator(j).name for j in both]} have a gain affine in their activation "
                             f"({ACTIVATION_GAIN!r}) and a moving rest point or an uncertain gain: the two would set "
                             "the same gain parameters")
        self._act_gain_col = m.actuator_actadr[self._act_gain]  # each one's column in act
        self._act_gain_prm = m.actuator_gainprm[self._act_gain][:, [0, 3]].copy()
        joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        self.control_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
        act_names = [self.control_names[i] for i in range(m.nu) if m.actuator_actnum[i] > 0]
        self.state_names = ([f"{n}" for n in joint_names] + [f"{n}_dot" for n in joint_names]
                            + [f"act_{n}" for n in act_names])
        self.ctrl_lo, self.ctrl_hi, self.ctrl_notes = control_bounds(m)
        # state index of each actuator's activation, −1 for an actuator without one
        self.act_index = np.where(m.actuator_actnum > 0, m.nq + m.nv + m.actuator_actadr, -1)
        self.state_lo, self.state_hi = self.smooth_state_range()
        self._batch = None

    # -- loading ------------------------------------------------------------------------------
    def _compile(self) -> mujoco.MjModel:
        """Compile the MJCF with the sensors that the velocity fields and outputs read added to it."""
        try:
            spec = mujoco.MjSpec.from_file(str(self.model_path))
        except ValueError as err:
            raise ModelError(f"MuJoCo could not read {self.model_path}: {err}") from err
        kinds = {"position": mujoco.mjtSensor.mjSENS_FRAMEPOS, "velocity": mujoco.mjtSensor.mjSENS_FRAMELINVEL,
                 "acceleration": mujoco.mjtSensor.mjSENS_FRAMELINACC}
        sites = {s.name for s in spec.sites}
        wanted = [sensor for i, d in enumerate(self.disturbances) for sensor in d.sensors(i)]
        for i, o in enumerate(self.outputs):
            if o.quantity not in kinds:
                raise ValueError(f"SiteOutput.quantity must be one of {list(kinds)}, got {o.quantity!r}")
            wanted.append((f"usooc_output{i}", kinds[o.quantity], o.site))
        for name, kind, site in wanted:
            if site not in sites:
                raise ModelError(f"the model has no site named {site!r}; its sites are {sorted(n for n in sites if n)}")
            sensor = spec.add_sensor()
            sensor.name, sensor.type, sensor.objtype, sensor.objname = name, kind, mujoco.mjtObj.mjOBJ_SITE, site
        try:
            return spec.compile()
        except ValueError as err:
            raise ModelError(f"MuJoCo could not compile {self.model_path}: {err}") from err

    def _resolve_disturbances(self):
        m = self.model
        self._actions = [d.bind(m, i) for i, d in enumerate(self.disturbances)]
        self._kinematics = any(a.needs_kinematics for a in self._actions)
        self._xfrc = any(a.xfrc for a in self._actions)
        self._output_adr = [(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"usooc_output{i}")], o.axes)
                            for i, o in enumerate(self.outputs)]

    # -- checks -------------------------------------------------------------------------------
    def _check_layout(self):
        m = self.model
        for j in range(m.njnt):
            if m.jnt_type[j] not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
                label = repr(name) if name else f"#{j} (unnamed)"
                kind = mujoco.mjtJoint(m.jnt_type[j]).name
                raise ModelError(
                    f"joint {label} is {kind}: the engine supports hinge and slide joints only "
                    f"(x = (qpos, qvel, act) with qpos' = qvel)")
        if m.nu == 0:
            raise ModelError(f"{self.model_path.name} has no actuators: there is nothing to control")
        if m.nplugin or getattr(m, "nhistory", 0):
            raise ModelError(f"{self.model_path.name} has plugin or history state, outside x = (qpos, qvel, act)")
        if np.any(m.actuator_actnum > 1):
            raise ModelError("actuators with more than one activation variable are not supported")

    @property
    def output_columns(self):
        """The columns of sensordata that hold the outputs y, in their order (ny,)."""
        return np.concatenate([adr + np.asarray(axes, int) for adr, axes in self._output_adr]) \
            if self.ny else np.zeros(0, int)

    def smooth_state_range(self):
        """(lo, hi), each (nx,): the box of states in which MuJoCo's drift is smooth.

        qpos of a limited joint: its range (outside it the limit constraint switches on); the
        activation of a muscle: [0, 1] (MuJoCo clamps act there in the muscle's time constants), or
        actrange where the actuator is actlimited. Unbounded (±inf) elsewhere.
        """
        m = self.model
        lo, hi = np.full(self.nx, -np.inf), np.full(self.nx, np.inf)
        for j in range(m.njnt):
            if m.jnt_limited[j]:
                lo[m.jnt_qposadr[j]], hi[m.jnt_qposadr[j]] = m.jnt_range[j]
        for i in range(m.nu):
            a = self.act_index[i]
            if a < 0:
                continue
            if m.actuator_actlimited[i]:
                lo[a], hi[a] = m.actuator_actrange[i]
            elif m.actuator_dyntype[i] == int(mujoco.mjtDyn.mjDYN_MUSCLE):
                lo[a], hi[a] = 0.0, 1.0
        return lo, hi

    def _setup_reference(self, ref: AffineGainReference):
        m = self.model
        jid = element_id(m, mujoco.mjtObj.mjOBJ_JOINT, "joint", ref.joint)
        self._ref_dof = m.jnt_dofadr[jid]
        ids, coefs = [], []
        for name in ref.actuators:
            a = element_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "actuator", name)
            if m.actuator_gaintype[a] != int(mujoco.mjtGain.mjGAIN_AFFINE):
                raise ModelError(f"actuator {name!r} needs gaintype='affine' for a moving rest point")
            if m.actuator_trntype[a] != int(mujoco.mjtTrn.mjTRN_TENDON):
                raise ModelError(f"actuator {name!r} must act through a tendon for a moving rest point")
            tendon = m.actuator_trnid[a, 0]
            adr, num = m.tendon_adr[tendon], m.tendon_num[tendon]
            coef = 0.0
            for w in range(adr, adr + num):
                if m.wrap_type[w] != int(mujoco.mjtWrap.mjWRAP_JOINT):
                    raise ModelError(f"actuator {name!r}: a moving rest point needs a fixed tendon")
                if m.wrap_objid[w] == jid:
                    coef += m.wrap_prm[w]
            ids.append(a)
            coefs.append(coef)
        self._ref_actuators = np.array(ids, dtype=int)
        self._ref_coef = np.array(coefs)
        self._ref_gain0 = m.actuator_gainprm[self._ref_actuators, :3].copy()

    # -- time-varying parameters --------------------------------------------------------------
    def gain_offsets(self, t):
        """gainprm[0] of the reference actuators at times t: array (len(t), n_ref_actuators)."""
        qr, qr_dot = self.reference.reference(np.asarray(t, dtype=float))
        Lr = np.multiply.outer(np.atleast_1d(qr), self._ref_coef)
        Lr_dot = np.multiply.outer(np.atleast_1d(qr_dot), self._ref_coef)
        g = self._ref_gain0
        return g[:, 0] - g[:, 1] * Lr - g[:, 2] * Lr_dot

    def activation_gain_offsets(self, act):
        """gainprm[0] of the ACTIVATION_GAIN actuators at activations act (rows, na):
        gainprm[0] + gainprm[3]·a, array (rows, number of them)."""
        act = np.atleast_2d(act)[:, self._act_gain_col]
        return self._act_gain_prm[:, 0] + self._act_gain_prm[:, 1] * act

    def _write_gains(self, gainprm, t, act):
        """Write the time- and activation-dependent gainprm[0] of one model (gainprm (nu, 10)) at time t
        and activations act (na,)."""
        if self.reference is not None:
            gainprm[self._ref_actuators, 0] = self.gain_offsets(t)
        if len(self._act_gain):
            gainprm[self._act_gain, 0] = self.activation_gain_offsets(act)[0]

    # -- batched evaluation -------------------------------------------------------------------
    def batch(self, nsim: int, model: Optional[mujoco.MjModel] = None) -> mjbatch.Batch:
        """A new `mujoco.batch.Batch` of nsim simulations of `model` (default: this model)."""
        b = mjbatch.Batch(self.model if model is None else model, nsim, nthread=BATCH_THREADS)
        for output in ("qacc", "act_dot", "qfrc_actuator", "sensordata", "site_xpos", "xipos"):
            b.bind(output)  # outputs are copied out only for fields bound before a call
        for name in {name for a in self._actions for name in a.expanded}:
            b.expand(name)
        if self.reference is not None or len(self._act_gain):
            b.expand("actuator_gainprm")
        return b

    def set_inputs(self, b: mjbatch.Batch, rows, t, qpos, qvel, act, ctrl, xi):
        """Write the state, controls, ξ forces and time-varying parameters of the first `rows` sims."""
        b.bind("time")[:rows] = t
        b.bind("qpos")[:rows] = qpos
        b.bind("qvel")[:rows] = qvel
        if self.na:
            b.bind("act")[:rows] = act
        self.set_controls(b, rows, t, ctrl, xi)

    def set_controls(self, b: mjbatch.Batch, rows, t, ctrl, xi):
        """Write controls, ξ forces (at the sims' current state) and time-varying parameters."""
        b.bind("ctrl")[:rows] = ctrl
        b.bind("qfrc_applied")[:rows] = 0.0
        kinematics = None
        if self._kinematics:  # site positions and velocities at the sims' current (qpos, qvel)
            b.forward(ids=np.arange(rows), stage=mujoco.mjtStage.mjSTAGE_VEL)
            kinematics = (b.bind("sensordata")[:rows], b.bind("site_xpos")[:rows], b.bind("xipos")[:rows])
        if self._xfrc:
            b.bind("xfrc_applied")[:rows] = 0.0
        for i, action in enumerate(self._actions):
            action.apply(b, rows, t, xi[:, i], kinematics)
        if self.reference is not None:
            b.expand("actuator_gainprm")[:rows, self._ref_actuators, 0] = self.gain_offsets(t)
        if len(self._act_gain):  # at the activations the sims hold now (set_inputs writes them first)
            b.expand("actuator_gainprm")[:rows, self._act_gain, 0] = self.activation_gain_offsets(b.bind("act")[:rows])

    def drift(self, t, x, u, xi):
        """f(x, u, t; ξ) = (qvel, qacc, act_dot) for each row, by mj_forward: (rows, nx)."""
        return self.evaluate(t, x, u, xi)[0]

    def evaluate(self, t, x, u, xi, qfrc=None):
        """(f, y) for each row by mj_forward: the drift (qvel, qacc, act_dot) (rows, nx) and the
        outputs (rows, ny).

        t: (rows,) s; x: (rows, nx); u: (rows, nu); xi: (rows, nxi); qfrc: None, or (rows, nv)
        generalised forces (N·m on a hinge, N on a slide) added to qfrc_applied beside ξ's torques.
        Raises SimulationError, naming what is wrong, for a non-finite input (before MuJoCo sees it:
        it would zero a NaN ctrl and answer for another command) or a non-finite value from MuJoCo.
        """
        t, x, u, xi = (np.asarray(a, dtype=float) for a in (t, x, u, xi))
        rows = len(t)
        finite = (np.isfinite(t) & np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(u), axis=1)
                  & np.all(np.isfinite(xi.reshape(rows, -1)), axis=1))
        if not finite.all():  # MuJoCo would zero a NaN ctrl (mjWARN_BADCTRL) and answer for another command
            raise SimulationError(self._nonfinite_message(t, x, u, xi, np.flatnonzero(~finite)))
        if self._batch is None or self._batch.nsim < rows:
            self._batch = self.batch(max(rows, 64))
        b = self._batch
        nq, nv = self.nq, self.nv
        self.set_inputs(b, rows, t, x[:, :nq], x[:, nq:nq + nv], x[:, nq + nv:], u, xi)
        if qfrc is not None:
            b.bind("qfrc_applied")[:rows] += qfrc
        b.forward(ids=np.arange(rows))
        f = np.empty((rows, self.nx))
        f[:, :nq] = x[:, nq:nq + nv]
        f[:, nq:nq + nv] = b.bind("qacc")[:rows]
        if self.na:
            f[:, nq + nv:] = b.bind("act_dot")[:rows]
        sensors = b.bind("sensordata")[:rows]
        y = np.concatenate([sensors[:, adr + np.asarray(axes)] for adr, axes in self._output_adr], axis=1) \
            if self.ny else np.zeros((rows, 0))
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(y))):
            bad = np.flatnonzero(~(np.all(np.isfinite(f), axis=1) & np.all(np.isfinite(y), axis=1)))
            raise SimulationError(self._nonfinite_message(t, x, u, xi, bad))
        return f, y

    def _nonfinite_message(self, t, x, u, xi, bad) -> str:
        """Why mj_forward's output was not finite at the rows `bad`: the non-finite inputs it was given,
        by name (the caller's problem, not MuJoCo's), or else the row at which MuJoCo itself diverged."""
        k = bad[0]
        where = f"mj_forward {{}} NaN/Inf for {len(bad)} of {len(t)} rows, first at t = {t[k]:.4g} s"
        given = [f"state {n}" for n, v in zip(self.state_names, x[k]) if not np.isfinite(v)]
        given += [f"ctrl {n}" for n, v in zip(self.control_names, u[k]) if not np.isfinite(v)]
        given += [f"ξ[{i}]" for i, v in enumerate(np.atleast_1d(xi[k])) if not np.isfinite(v)]
        if not np.isfinite(t[k]):
            given.insert(0, "time")
        if given:
            return (f"{where.format('was given')}: non-finite inputs ({', '.join(given)}), so the fault lies "
                    f"before MuJoCo (a bound or a command computed from ±inf or 0/0); x = {x[k]}, u = {u[k]}")
        return (f"{where.format('returned')} from finite inputs: the model diverges there (MuJoCo's simulation "
                f"is unstable: check its timestep, masses and gains); x = {x[k]}, u = {u[k]}")

    def actuator_torque(self, t, x):
        """Generalised actuator force qfrc_actuator (rows, nv) at states x (rows, nx), controls irrelevant."""
        t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
        rows = len(t)
        if self._batch is None or self._batch.nsim < rows:
            self._batch = self.batch(max(rows, 64))
        b = self._batch
        nq, nv = self.nq, self.nv
        self.set_inputs(b, rows, t, x[:, :nq], x[:, nq:nq + nv], x[:, nq + nv:],
                        np.zeros((rows, self.nu)), np.zeros((rows, self.nxi)))  # ξ = 0: muscle torques only
        b.forward(ids=np.arange(rows))
        return np.array(b.bind("qfrc_actuator")[:rows])

    def joint_stiffness(self, t, x, eps=1e-6):
        """Joint stiffness K = −∂(qfrc_actuator)/∂qpos at fixed activations, by centred differences.

        Returns (rows, nv, nq) in N·m/rad for hinges. For the wrist (Eq. 28) K = ks·(a1 + a2).
        """
        t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
        rows, nq = len(t), self.nq
        plus, minus = np.repeat(x[:, None, :], nq, 1), np.repeat(x[:, None, :], nq, 1)
        idx = np.arange(nq)
        plus[:, idx, idx] += eps
        minus[:, idx, idx] -= eps
        tt = np.repeat(t, nq)
        tp = self.actuator_torque(tt, plus.reshape(-1, self.nx)).reshape(rows, nq, self.nv)
        tm = self.actuator_torque(tt, minus.reshape(-1, self.nx)).reshape(rows, nq, self.nv)
        return -np.swapaxes((tp - tm) / (2 * eps), 1, 2)

    def normalised_active_force(self, t, x):
        """Each actuator's active force over the largest active force it could give isometrically at
        the same length: (F(a, L, L') − F(0, L, L')) / (F(1, L, 0) − F(0, L, 0)) at the states x
        (rows, nx), times t (rows,); returns (rows, nu), dimensionless. The passive force F(0, ·)
        is left out of both. For a MuJoCo muscle this is a·FV(L'), the activation times the
        force-velocity factor; for an affine gain g0 + g1 L + g2 L' it is a·(1 + g2 L'/(g0 + g1 L)).
        The paper's "normalized torques" are this, each muscle's torque over its maximal torque at
        the current posture (the moment arm cancels)."""
        t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
        nq, nv = self.nq, self.nv
        model = copy.deepcopy(self.model)  # the time- and activation-dependent gains are written into it per row
        d = mujoco.MjData(model)
        out = np.empty((len(t), self.nu))
        for row, (time, state) in enumerate(zip(t, x)):
            forces = {}
            for name, qvel, act in (("active", state[nq:nq + nv], state[nq + nv:]), ("passive", state[nq:nq + nv], 0.0),
                                    ("max", 0.0, 1.0), ("rest", 0.0, 0.0)):
                self._write_gains(model.actuator_gainprm, time, np.broadcast_to(act, (self.na,)))
                d.time, d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:] = time, state[:nq], qvel, act, 0
                mujoco.mj_fwdPosition(model, d)
                mujoco.mj_fwdVelocity(model, d)
                mujoco.mj_fwdActuation(model, d)
                forces[name] = d.actuator_force.copy()
            out[row] = (forces["active"] - forces["passive"]) / (forces["max"] - forces["rest"])
        return out

    def intrinsic_stiffness(self, t, x, eps=1e-7):
        """The actuators' own part of `joint_stiffness`: K_m = −Rᵀ diag(∂F/∂L) R (rows, nv, nv), N·m/rad.

        F is each actuator's force (MuJoCo's actuator_force), L its length, R = ∂L/∂q its moment
        arms (actuator_moment), all at the state x with ∂F/∂L taken at fixed activation and actuator
        velocity, by centred differences of L through mj_fwdActuation. For a muscle ∂F/∂L is the
        slope of its force-length curve scaled by its activation, plus the passive curve's slope.
        `joint_stiffness` − K_m is the part that exists only because R changes with q: the force
        times ∂R/∂q and the force-velocity response to ∂(R q̇)/∂q. With constant moment arms (fixed
        tendons, as in the wrist and pendulum) K_m is the whole stiffness.
        """
        t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
        nq, nv = self.nq, self.nv
        model = copy.deepcopy(self.model)  # the time- and activation-dependent gains are written into it per row
        d = mujoco.MjData(model)
        R = np.zeros((self.nu, nv))
        K = np.empty((len(t), nv, nv))
        for row, (time, state) in enumerate(zip(t, x)):
            self._write_gains(model.actuator_gainprm, time, state[nq + nv:])
            d.time, d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:] = time, state[:nq], state[nq:nq + nv], state[nq + nv:], 0
            mujoco.mj_fwdPosition(model, d)
            mujoco.mj_fwdVelocity(model, d)
            mujoco.mju_sparse2dense(R, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
            length = d.actuator_length.copy()
            dF_dL = np.empty(self.nu)
            for i in range(self.nu):
                force = []
                for step in (eps, -eps):
                    d.actuator_length[:] = length
                    d.actuator_length[i] += step
                    mujoco.mj_fwdActuation(model, d)
                    force.append(d.actuator_force[i])
                dF_dL[i] = (force[0] - force[1]) / (2 * eps)
            K[row] = -R.T @ (dF_dL[:, None] * R)
        return K
