"""A study declared in a TOML file, every element named as in its MJCF (README, "Your own study").

`load(path)` reads and checks the whole file against its model before anything is solved, and
returns the usooc_mj.study.Study that `usooc study path.toml` sweeps. Unknown keys, names the model
does not have, wrong types or shapes and values out of range raise StudyFileError naming the file
and the key.

The file is read into a `StudySpec` (plain, checked data); `StudySpec.problem` builds each α's
Problem from it on the MuJoCo backend. States are named by group: `qpos` and `qvel` by joint,
`act` by actuator (the state names are then joint, joint_dot and act_actuator).
"""

import difflib
import re
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Tuple

import mujoco
import numpy as np

from . import build, model_edits, profiles
from .dynamics import HESSIANS
from .dynamics.pulsed import pulsed_problem
from .errors import ModelError
from .disturbances import PARAMETERS, JointTorque, ModelParameter, SiteForce, SitePositionField, SiteVelocityField
from .feedback import ChanceConstraint, Feedback, SdBound
from .mjsystem import AffineGainReference, MjSystem, SiteOutput, unsmoothed_muscles
from .modelpath import is_model_name, resolve_model
from .montecarlo import check_replayable
from .noise import MotorNoise
from .plant import MujocoPlant
from .problem import DISTRIBUTIONS, Problem, QuadraticCost
from .solver import COVARIANCES, TRANSCRIPTIONS
from .solver_settings import SolverSettings
from .study import Outcome, Panel, Study, check_values

GROUPS = ("qpos", "qvel", "act")  # how a study file names the parts of x = (qpos, qvel, act)
AXES = {"x": 0, "y": 1, "z": 2}
PROFILES = ("step", "ramp", "sigmoid", "minimum_jerk", "samples")
ACTIONS = ("joint_force", "site_force", "velocity_field", "position_field", "parameter")
# the key of the swept values for each distribution of ξ, and the Study.variable it is
SWEEPS = {"bernoulli": ("alphas", "alpha"), "gaussian": ("sds", "sd"), "discrete": ("scales", "scale")}
GUESSES = ("constant", "minimum_jerk")  # [solver] guess: where a solve that is not warm-started starts
# [solver] keys that are fields of the study's SolverSettings, by the field they set; warm_start and guess
# set the Study's, tol and ipopt its solver_options (StudySpec.study). A key left out keeps the field's default
SETTINGS = {"coarse_nodes": "coarse_nodes", "noise_steps": "noise_steps", "covariance": "cold_covariance",
            "fallback": "fallback", "max_iter": "max_iter", "transcription": "transcription",
            "mixture_points": "mixture_points", "max_copies": "max_copies"}
# [solver] muscle_commands: how the solver commands a <muscle> whose tausmooth is 0. "pulsed": by a fast
# switch between a high and a low command (usooc_mj.dynamics.pulsed), the default for such muscles,
# whose steady command as written chatters at the optimum and converges at no α (docs/solver.md);
# "written": by the model's own ctrl, as every other actuator
MUSCLE_COMMANDS = ("pulsed", "written")
_REQUIRED = object()


class StudyFileError(ValueError):
    """A study file that cannot be run: the message names the file and the key."""


class _Table:
    """One TOML table of a study file, read key by key: `take` checks each value's type and range,
    `done` refuses the keys nothing took."""

    def __init__(self, data: Mapping, file: Path, where: str = "", names: Optional[list] = None):
        self.data, self.file, self.where, self.taken = data, file, where, set()
        self.names = [] if names is None else names  # (key path, kind, name): shared by a file's tables

    def sub(self, data: Mapping, where: str) -> "_Table":
        """A table of `data` at key path `where` in the same file, sharing its element names."""
        return _Table(data, self.file, where, self.names)

    def name(self, key: str, kind: str) -> str:
        """The value of `key`, the name of a model element of `kind` (joint, site, body, actuator),
        recorded with its key path for `check_names`."""
        value = self.take(key, str)
        self.names.append((self.key(key), kind, value))
        return value

    def key(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def error(self, key: str, message: str) -> StudyFileError:
        return StudyFileError(f"{self.file}: {self.key(key)}: {message}")

    def __contains__(self, key):
        return key in self.data

    def take(self, key: str, kinds, default=_REQUIRED, check=None, what: str = ""):
        """The value of `key` (or `default`), which must be an instance of `kinds` and pass `check`
        (a predicate; `what` says what it asks, for the message)."""
        self.taken.add(key)
        if key not in self.data:
            if default is _REQUIRED:
                raise self.error(key, "missing (required)" + self.misspelling((key,)))
            return default
        value = self.data[key]
        kinds = kinds if isinstance(kinds, tuple) else (kinds,)
        if isinstance(value, bool) and bool not in kinds:
            raise self.error(key, f"must be {' or '.join(k.__name__ for k in kinds)}, got {value!r}")
        if float in kinds and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kinds):
            raise self.error(key, f"must be {' or '.join(k.__name__ for k in kinds)}, got {value!r}")
        if check is not None and not check(value):
            raise self.error(key, f"must be {what}, got {value!r}")
        return value

    def number(self, key: str, default=_REQUIRED, low: float = -np.inf, high: float = np.inf,
               strict_low: bool = False):
        """A finite number in [low, high] ((low, high] when strict_low)."""
        ok = (lambda v: np.isfinite(v) and (v > low if strict_low else v >= low) and v <= high)
        return self.take(key, float, default, ok, _finite(low, high, strict_low))

    def table(self, key: str) -> "_Table":
        """The sub-table `key` (empty when absent)."""
        value = self.take(key, dict, {})
        return self.sub(value, self.key(key))

    def known(self, *keys: str):
        """Mark `keys` as keys of this table that a parser reads only when present, so that `done`
        and `misspelling` count them as valid."""
        self.taken.update(keys)

    def misspelling(self, keys) -> str:
        """The text `; 'KEY' is not a key of a study file: did you mean 'NEAR'?` for the first key of
        this table that nothing has read and that is close (difflib) to one of `keys`, else ""."""
        for unknown in sorted(set(self.data) - self.taken - set(keys)):
            near = difflib.get_close_matches(unknown, list(keys), n=1)
            if near:
                return f"; {self.key(unknown)!r} is not a key of a study file: did you mean {near[0]!r}?"
        return ""

    def done(self):
        """Raise StudyFileError for the first key of this table that nothing read, with the nearest
        valid key (difflib) and the keys the table has."""
        unknown = sorted(set(self.data) - self.taken)
        if unknown:
            near = difflib.get_close_matches(unknown[0], sorted(self.taken), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise self.error(unknown[0], f"unknown key{hint} (the keys here are {sorted(self.taken)})")


def _finite(low: float, high: float, strict_low: bool) -> str:
    """What `_Table.number` asks, in words: "a finite number", with its bounds where they are finite
    ("≥ 0", "> 0", "≤ 1", "in (0, 1]")."""
    if np.isfinite(low) and np.isfinite(high):
        return f"a finite number in {'(' if strict_low else '['}{low:g}, {high:g}]"
    if np.isfinite(low):
        return f"a finite number {'>' if strict_low else '≥'} {low:g}"
    return f"a finite number ≤ {high:g}" if np.isfinite(high) else "a finite number"


@dataclass(frozen=True)
class StudySpec:
    """A study file's contents, checked. State weights and values are by state index."""

    file: Path
    name: str
    model: Path
    duration: float
    nodes: int
    alphas: Tuple[float, ...]     # the swept values: α, the sd or the scale of ξ (`distribution`)
    rollouts: int
    seed: int
    disturbances: Tuple[Any, ...]  # one usooc_mj.disturbances kind per component of ξ
    distribution: str              # a key of problem.DISTRIBUTIONS
    distribution_params: Mapping[str, Any]  # its fields other than the swept one
    onset: float                   # s, the earliest onset of ξ's actions
    noise: MotorNoise
    m0: np.ndarray
    initial_sd: float
    target: Mapping[int, float]
    effort: np.ndarray            # diagonal of R, per actuator
    terminal: np.ndarray          # Qf (nx, nx): state weights on its diagonal, sites' endpoint variances
    running: np.ndarray           # diagonal of Q, per state
    outputs: Tuple[SiteOutput, ...] = ()
    output_weights: Tuple[float, ...] = ()   # per output axis (0 for the outputs only sensed or constrained)
    antagonists: Tuple[Tuple[str, str], ...] = ()
    outcome: Optional[Outcome] = None
    solver: Mapping[str, Any] = field(default_factory=dict)  # the [solver] table as read, tausmooth apart
    reference: Optional[AffineGainReference] = None
    feedback: Optional[Feedback] = None
    constraints: Tuple[Any, ...] = ()
    tausmooth: Optional[float] = None  # [solver] tausmooth: the solver's muscles only (MjSystem)
    muscle_commands: str = "written"   # [solver] muscle_commands after its default (MUSCLE_COMMANDS)

    def system(self, model_path=None, solver: bool = False) -> MjSystem:
        """The MJCF model (`model_path` instead of the file's, e.g. `usooc study --model`) with ξ's
        actions, the moving rest point and the outputs of the cost, the feedback and the constraints;
        solver: as the solver sees it, its muscles smoothed by the file's `tausmooth` (the replay
        keeps the model as written)."""
        return MjSystem(model_path or self.model, disturbances=self.disturbances, reference=self.reference,
                        outputs=self.outputs, tausmooth=self.tausmooth if solver else None)

    def problem(self, alpha: float, backend: str = "mujoco", model_path=None, nodes: Optional[int] = None,
                noise_free: bool = False) -> Problem:
        """Problem 1 at the swept value α (ξ ~ Bernoulli(α), or the sd of a Gaussian ξ, or the scale of
        a discrete one), ξ acting as the file's actions,
        J = E[(x_T − r)ᵀ Qf (x_T − r) + ∫ uᵀ R u + xᵀ Q x + yᵀ Wy y dt] with the file's weights (R, Q,
        Wy diagonal; Qf the state weights plus the sites' endpoint variances; r the target where the
        file gives one, else 0), E[x_T] = target, and the file's feedback and constraints. noise_free:
        no motor noise and x0 = m0 exactly, as the exact ensemble needs. With muscle_commands
        "pulsed" the muscles whose tausmooth is 0 are commanded by pulses (dynamics.pulsed.pulsed_problem):
        the problem's controls are then each such muscle's high and low commands and duty."""
        nx = len(self.m0)
        r = np.zeros(nx)
        for i, value in self.target.items():
            r[i] = value
        dyn = build.dynamics(backend, self.noise, noise_free, system=partial(self.system, solver=True),
                             model_path=model_path, warn_switching=self.muscle_commands != "pulsed")
        cost = QuadraticCost(R=np.diag(self.effort), Qf=self.terminal, r=r,
                             Q=np.diag(self.running) if self.running.any() else None,
                             Wy=np.diag(self.output_weights) if any(self.output_weights) else None)
        problem = build.problem(dyn, self.xi(alpha), self.m0, self.initial_sd ** 2 * np.eye(nx), self.duration,
                                self.nodes if nodes is None else nodes, cost, self.target, noise_free=noise_free,
                                feedback=self.feedback, constraints=self.constraints)
        return pulsed_problem(problem) if self.muscle_commands == "pulsed" else problem

    def xi(self, value: float):
        """ξ's distribution at the swept value."""
        cls = DISTRIBUTIONS[self.distribution]
        return cls(value, **self.distribution_params)

    def plant(self, model_path=None) -> MujocoPlant:
        """The model the commands are replayed on; the paper's index a_f + a_e as mean_stiffness when
        antagonist pairs are named, else the model's −∂τ/∂q."""
        return MujocoPlant(self.system(model_path), antagonists=self.antagonists,
                           stiffness="activation_sum" if self.antagonists else "joint")

    def study(self) -> Study:
        """The usooc_mj.study.Study of this file: of its [solver] table, warm_start and guess in the
        Study and the rest in its SolverSettings (tausmooth is the solver's model, `system`); a key
        the file leaves out leaves its field at the Study's or SolverSettings' default."""
        table = self.solver
        panels = ((Panel("mean_stiffness", "mean activation sum a_f + a_e (stiffness index)"),
                   Panel("mean_cocontraction", "mean co-contraction min(a_f, a_e)")) if self.antagonists
                  else (Panel("mean_joint_stiffness", "mean joint stiffness −∂τ/∂q (N·m/rad)"),
                        Panel("cost", "expected cost")))
        options = table.get("ipopt", {}) | ({"tol": table["tol"]} if "tol" in table else {})
        settings = {SETTINGS[k]: tuple(v) if isinstance(v, list) else v for k, v in table.items() if k in SETTINGS}
        solver = SolverSettings(solver_options=options, **settings)
        return Study(name=self.name, alphas=self.alphas, rollouts=self.rollouts, problem=self.problem,
                     plant=self.plant, outcome=self.outcome, nodes=self.nodes,
                     disturbance_onset=self.onset, backends=("mujoco",), variable=SWEEPS[self.distribution][1],
                     panels=panels, guess=minimum_jerk_guess if table.get("guess") == "minimum_jerk" else None,
                     solver=solver, seed=self.seed,
                     **({"warm_start": table["warm_start"]} if "warm_start" in table else {}))


def minimum_jerk_guess(problem: Problem):
    """A start (m (K, nx), u (K, nu)) on the grid: each joint with a position target on a minimum-jerk
    path from m0 to it (Flash & Hogan 1985), its velocity that path's; other states with a target
    on a minimum-jerk curve to it, the rest held at m0; every command and every activation without
    a target 5 % into its actuator's ctrlrange (0 where unbounded), as the arm study's guess (a
    muscle at its initial 1e-4 gives the solver an arm without stiffness to start from)."""
    dyn, t, nq = problem.dynamics, problem.t, problem.dynamics.system.nq
    m = np.tile(np.asarray(problem.m0, float), (len(t), 1))
    for i, value in problem.terminal_mean.items():
        if nq <= i < 2 * nq and i - nq in problem.terminal_mean:
            continue  # the velocity of a joint moved below
        q, q_dot = profiles.minimum_jerk(t, problem.T, problem.m0[i], value)
        m[:, i] = q
        if i < nq:
            m[:, nq + i] = q_dot
    lo, hi = dyn.ctrl_lo, dyn.ctrl_hi
    u = np.where(np.isfinite(lo) & np.isfinite(hi), lo + 0.05 * (hi - lo), np.where(np.isfinite(lo), lo, 0.0))
    for j, a in enumerate(dyn.system.act_index):
        if a >= 0 and a not in problem.terminal_mean:
            m[:, a] = u[j]
    return m, np.tile(u, (len(t), 1))


def _names(system: MjSystem, group: str):
    """The element names a group is keyed by, and the state index of each."""
    nq = system.nq
    joints = system.state_names[:nq]
    if group == "qpos":
        return {n: i for i, n in enumerate(joints)}
    if group == "qvel":
        return {n: nq + i for i, n in enumerate(joints)}
    return {n: int(a) for n, a in zip(system.control_names, system.act_index) if a >= 0}


def _state_values(table: _Table, system: MjSystem, low: float = -np.inf, in_range: bool = False) -> Dict[int, float]:
    """{state index: number} from a table of groups (qpos, qvel, act), each a table of element names;
    in_range: a qpos outside its joint's range is an error (a posture, not a weight)."""
    out = {}
    for group in GROUPS:
        sub = table.table(group)
        names = _names(system, group)
        for name in list(sub.data):
            if name not in names:
                kind = "actuator with an activation" if group == "act" else "joint"
                raise sub.error(name, f"the model has no {kind} named {name!r}; {group} names are {sorted(names)}")
            out[names[name]] = sub.number(name, low=low)
            outside = _outside_range(system, names[name], out[names[name]]) if in_range and group == "qpos" else None
            if outside:
                raise sub.error(name, "{} is outside the joint's range {}".format(*outside))
        sub.done()
    return out


def _outside_range(system: MjSystem, joint: int, value: float) -> Optional[Tuple[str, str]]:
    """None when `value` (rad or m) lies in joint `joint`'s range (or the joint is not limited), else
    (the value with its unit, the range) as text for a message."""
    lo, hi = system.state_lo[joint], system.state_hi[joint]
    if lo <= value <= hi:
        return None
    unit = "m" if system.model.jnt_type[joint] == int(mujoco.mjtJoint.mjJNT_SLIDE) else "rad"
    return f"{value:g} {unit}", f"[{lo:g}, {hi:g}]"


def _site_target(table: _Table, system: MjSystem, m0: np.ndarray, target: Mapping[int, float]) -> Dict[int, float]:
    """Joint targets {qpos index: value} from one site's target position, { hand = [x, y] } on the
    world axes `axes` (default x, y for two values, x, y, z for three): the inverse kinematics,
    solved by Gauss–Newton from m0's posture, of as many joints (those without a qpos target) as
    the target has coordinates, so that the posture is unique near m0. StudyFileError when the
    counts differ or the target is out of reach."""
    if not table.data:
        return {}
    if len(table.data) != 1:
        raise table.error(sorted(table.data)[1], "give one site target")
    name = next(iter(table.data))
    m = system.model
    sites = [m.site(i).name for i in range(m.nsite)]
    if name not in sites:
        raise table.error(name, f"the model has no site named {name!r}; its sites are {sites}")
    value = table.take(name, (list, dict))
    sub = table.sub(value if isinstance(value, dict) else {"position": value}, table.key(name))
    position = sub.take("position", list, check=lambda v: len(v) in (1, 2, 3) and all(
        isinstance(c, (int, float)) and not isinstance(c, bool) for c in v), what="1 to 3 coordinates")
    axes = sub.take("axes", list, ["x", "y", "z"][:len(position)], lambda v: len(v) == len(position) and all(
        a in AXES for a in v), f"{len(position)} of x, y, z")
    sub.done()
    free = [i for i in range(system.nq) if i not in target]
    if len(free) != len(position):
        raise table.error(name, f"a site target of {len(position)} coordinates fixes as many joints; "
                                f"{len(free)} joints have no qpos target ({[system.state_names[i] for i in free]})")
    rows, goal = [AXES[a] for a in axes], np.asarray(position, float)
    data = mujoco.MjData(m)
    q = np.array(m0[:system.nq], float)
    for i, v in target.items():
        if i < system.nq:
            q[i] = v
    J = np.zeros((3, m.nv))
    for _ in range(100):
        data.qpos[:] = q
        mujoco.mj_kinematics(m, data)
        mujoco.mj_comPos(m, data)  # what mj_jacSite reads
        error = goal - data.site_xpos[sites.index(name)][rows]
        if np.max(np.abs(error)) < 1e-12:
            break
        mujoco.mj_jacSite(m, data, J, None, sites.index(name))
        q[free] += np.linalg.lstsq(J[np.ix_(rows, free)], error, rcond=None)[0]
    if np.max(np.abs(error)) > 1e-9:
        raise table.error(name, f"the target {goal.tolist()} m is out of the site's reach from the initial posture "
                                f"(closest {np.max(np.abs(error)):.3g} m away)")
    for i in free:
        outside = _outside_range(system, i, q[i])
        if outside:
            raise table.error(name, "the inverse kinematics from the initial posture puts {} at {}, outside the "
                                    "joint's range {}".format(system.state_names[i], *outside))
    return {i: float(q[i]) for i in free}


def _site_variance_weights(table: _Table, system: MjSystem, target: Mapping[int, float]) -> np.ndarray:
    """Qf (nx, nx) from {site: weight} (1/m²): w·Jᵀ J on the joint positions, J the site's position
    Jacobian at the target posture, so that with the mean held at the target the terminal cost is
    the site's endpoint variance w·tr(J P_qq Jᵀ) to first order (as the arm study's). Needs a
    target for every joint."""
    Qf = np.zeros((system.nx, system.nx))
    if not table.data:
        return Qf
    missing = [system.state_names[i] for i in range(system.nq) if i not in target]
    if missing:
        raise table.error(next(iter(table.data)), f"a site's endpoint variance needs a [target] qpos for every "
                                                  f"joint; missing {missing}")
    m = system.model
    data = mujoco.MjData(m)
    data.qpos[:] = [target[i] for i in range(system.nq)]
    mujoco.mj_forward(m, data)
    sites = [m.site(i).name for i in range(m.nsite)]
    for name in list(table.data):
        if name not in sites:
            raise table.error(name, f"the model has no site named {name!r}; its sites are {sites}")
        w = table.number(name, low=0.0)
        J = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, data, J, None, sites.index(name))
        Qf[:system.nq, :system.nq] += w * J.T @ J
    table.done()
    return Qf


def _axis(table: _Table, key: str, default=_REQUIRED) -> int:
    value = table.take(key, (str, int), default, lambda v: v in AXES or v in (0, 1, 2), "x, y, z or 0, 1, 2")
    return AXES.get(value, value)


def _profile(table: _Table, duration: float):
    kind = table.take("profile", str, "step", lambda v: v in PROFILES, f"one of {list(PROFILES)}")
    amplitude = table.number("amplitude")
    onset = table.number("onset", 0.0, low=0.0, high=duration)
    if kind == "step":
        return profiles.Step(amplitude, onset), onset
    if kind == "sigmoid":
        return profiles.Sigmoid(amplitude, onset, table.number("gamma", 9.9903, low=0, strict_low=True),
                                table.number("sigma", 0.0652)), onset
    if kind == "samples":
        path = table.take("file", str)
        path = (table.file.parent / path).resolve()
        try:
            data = np.loadtxt(path, delimiter=",", ndmin=2)
        except (OSError, ValueError) as err:
            raise table.error("file", f"cannot read samples from {path}: {err}") from err
        if data.shape[1] != 2:
            raise table.error("file", f"{path} must have two columns (t in s, value), has {data.shape[1]}")
        try:
            return profiles.Samples(data[:, 0], data[:, 1], amplitude), onset
        except ValueError as err:
            raise table.error("file", str(err)) from err
    rise = table.number("rise", low=0.0, strict_low=True)
    cls = profiles.Ramp if kind == "ramp" else profiles.MinimumJerkRise
    return cls(amplitude, onset, rise), onset


def _one_action(table: _Table, duration: float):
    """The usooc_mj.disturbances kind a table with one action key declares, and its onset (s)."""
    kinds = [k for k in ACTIONS if k in table]
    if len(kinds) != 1:
        raise table.error(kinds[1] if kinds else ACTIONS[0], f"give exactly one action of ξ here, one of {list(ACTIONS)}"
                          + ("" if kinds else table.misspelling(ACTIONS)))
    sub = table.table(kinds[0])
    onset = 0.0
    if kinds[0] == "joint_force":
        joint = sub.name("joint", "joint")
        profile, onset = _profile(sub, duration)
        action = JointTorque(joint, profile)
    elif kinds[0] == "site_force":
        site = sub.name("site", "site")
        direction = sub.take("direction", list, check=lambda v: len(v) == 3 and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) for c in v) and any(v), what="a non-zero [x, y, z]")
        profile, onset = _profile(sub, duration)
        action = SiteForce(site, tuple(float(c) for c in direction), profile)
    elif kinds[0] == "velocity_field":
        action = SiteVelocityField(sub.name("site", "site"), sub.number("gain"), _axis(sub, "force"), _axis(sub, "velocity"))
    elif kinds[0] == "position_field":
        action = SitePositionField(sub.name("site", "site"), sub.number("stiffness"), _axis(sub, "force"),
                                   _axis(sub, "position"), sub.number("origin", 0.0))
    else:
        attribute = sub.take("attribute", str, check=lambda v: v in PARAMETERS, what=f"one of {list(PARAMETERS)}")
        kind = PARAMETERS[attribute][0]
        element = sub.name(kind, kind)
        action = ModelParameter(element, attribute, sub.number("delta"))
    sub.done()
    return action, onset


def _disturbance(table: _Table, duration: float):
    """(the disturbances, one per component of ξ; the distribution's name and fixed fields; the
    earliest onset)."""
    name = table.take("distribution", str, "bernoulli", lambda v: v in DISTRIBUTIONS, f"one of {list(DISTRIBUTIONS)}")
    table.known("component", *ACTIONS)
    if "component" in table:
        items = table.take("component", list, check=lambda v: len(v) > 0 and all(isinstance(e, dict) for e in v),
                           what="a non-empty list of tables, one per component of ξ")
        found = [_one_action(table.sub(item, table.key(f"component[{n}]")), duration)
                 for n, item in enumerate(items)]
        extra = [k for k in ACTIONS if k in table]
        if extra:
            raise table.error(extra[0], "give the actions either here (one component) or in [[disturbance.component]]")
    else:
        found = [_one_action(table, duration)]
    n = len(found)
    params = {}
    if name == "bernoulli":
        if n != 1:
            raise table.error("distribution", f"a Bernoulli ξ has one component, not {n}: use 'discrete' for several")
    elif name == "gaussian":
        mean = table.take("mean", list, [0.0] * n, lambda v: len(v) == n and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) for c in v), f"{n} numbers")
        params["mu"] = tuple(float(c) for c in mean)
        if "shape" in table:
            params["shape"] = _matrix(table, "shape", n, n)
    else:
        values = table.take("values", list)
        values = [[v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in values]
        params["values"] = _matrix(table.sub({"values": values}, table.where), "values", None, n)
        k = len(params["values"])
        probabilities = table.take("probabilities", list, check=lambda v: len(v) == k and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and c >= 0 for c in v) and abs(sum(v) - 1) < 1e-9,
            what=f"{k} numbers ≥ 0 that sum to 1")
        params["probabilities"] = tuple(float(c) for c in probabilities)
    try:
        DISTRIBUTIONS[name](1.0 if name != "bernoulli" else 0.5, **params)
    except ValueError as err:
        raise table.error("distribution", str(err)) from err
    table.done()
    return tuple(a for a, _ in found), name, params, min(o for _, o in found)


def _matrix(table: _Table, key: str, rows, columns):
    """A list of `rows` (any number when None) lists of `columns` numbers, as a tuple of tuples."""
    value = table.take(key, list, check=lambda v: len(v) > 0 and (rows is None or len(v) == rows) and all(
        isinstance(r, list) and len(r) == columns and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                          for c in r) for r in v),
        what=f"{'a list' if rows is None else rows} of rows of {columns} numbers")
    return tuple(tuple(float(c) for c in r) for r in value)


def _outputs(cost: _Table) -> Tuple[Tuple[SiteOutput, ...], Tuple[float, ...]]:
    items = cost.take("output", list, [], lambda v: all(isinstance(e, dict) for e in v), "a list of tables")
    outputs, weights = [], []
    for n, item in enumerate(items):
        sub = cost.sub(item, cost.key(f"output[{n}]"))
        axes = sub.take("axes", list, ["x", "y", "z"], lambda v: len(v) > 0 and all(a in AXES for a in v),
                        "a non-empty list of x, y, z")
        quantity = sub.take("quantity", str, "acceleration", lambda v: v in ("position", "velocity", "acceleration"),
                            "position, velocity or acceleration")
        outputs.append(SiteOutput(sub.name("site", "site"), quantity, tuple(AXES[a] for a in axes)))
        weights += [sub.number("weight", low=0.0)] * len(axes)
        sub.done()
    return tuple(outputs), tuple(weights)


def _site_signals(table: _Table, key: str, single: bool = False) -> Tuple[SiteOutput, ...]:
    """Site outputs named under `key`: a list of { site, quantity, axes } (or, single, one table
    { site, quantity, axis }), as outputs of the model."""
    table.known(key)
    if key not in table:
        return ()
    if single:
        sub = table.table(key)
        axis = sub.take("axis", str, check=lambda v: v in AXES, what="x, y or z")
        out = (SiteOutput(sub.name("site", "site"), _quantity(sub), (AXES[axis],)),)
        sub.done()
        return out
    items = table.take(key, list, check=lambda v: all(isinstance(e, dict) for e in v), what="a list of tables")
    out = []
    for n, item in enumerate(items):
        sub = table.sub(item, table.key(f"{key}[{n}]"))
        axes = sub.take("axes", list, ["x", "y", "z"], lambda v: len(v) > 0 and all(a in AXES for a in v),
                        "a non-empty list of x, y, z")
        out.append(SiteOutput(sub.name("site", "site"), _quantity(sub), tuple(AXES[a] for a in axes)))
        sub.done()
    return tuple(out)


def _quantity(table: _Table) -> str:
    return table.take("quantity", str, "position", lambda v: v in ("position", "velocity", "acceleration"),
                      "position, velocity or acceleration")


def _rest_point(table: _Table, duration: float) -> Optional[AffineGainReference]:
    """Hogan's moving rest point: `joint`'s rest position on a minimum-jerk path `from` → `to` over
    the movement, for the affine-gain `actuators` (usooc_mj.mjsystem.AffineGainReference)."""
    if not table.data:
        return None
    joint = table.name("joint", "joint")
    actuators = table.take("actuators", list, check=lambda v: len(v) > 0 and all(isinstance(a, str) for a in v),
                           what="a non-empty list of actuator names")
    table.names.extend((table.key(f"actuators[{i}]"), "actuator", a) for i, a in enumerate(actuators))
    path = profiles.MinimumJerkPath(duration, table.number("from"), table.number("to"))
    table.done()
    return AffineGainReference(joint, tuple(actuators), path)


def _feedback(table: _Table, system: MjSystem, first_output: int, n_outputs: int) -> Optional[Feedback]:
    """The control law u = u_ff + K (s(x) − s(m) + w_s) of [feedback]: sensed `states` by state
    name and `sites` (outputs first_output… of the model), sensory noise Σ_s, `constant`, `gain_limit`."""
    if not table.data:
        return None
    states = table.take("states", list, [], lambda v: all(n in system.state_names for n in v),
                        f"a list of state names, of {system.state_names}")
    ns = len(states) + n_outputs
    if ns == 0:
        raise table.error("states", "feedback needs sensed states or sites")
    noise = table.take("noise", (float, list), 0.0, lambda v: _numbers_at_least_0(v, None if np.ndim(v) == 0 else ns),
                       f"a number ≥ 0 or {ns} of them (one per sensed signal)")
    gain_limit = table.number("gain_limit", None, low=0.0)
    feedback = Feedback(states=tuple(system.state_names.index(n) for n in states),
                        outputs=tuple(range(first_output, first_output + n_outputs)),
                        noise=noise if np.ndim(noise) == 0 else tuple(float(v) for v in noise),
                        constant=table.take("constant", bool, False), gain_limit=gain_limit)
    table.done()
    return feedback


def _constraint(table: _Table, system: MjSystem, output: Optional[int], duration: float):
    """A ChanceConstraint (gamma, upper and/or lower) or an SdBound (sd_max) on a `state`, a
    `control` or a `site` signal (the model's output `output`), over [from, to] s."""
    kinds = [k for k in ("state", "control", "site") if k in table]
    if len(kinds) != 1:
        raise table.error(kinds[1] if kinds else "state", "constrain exactly one of state, control or site"
                          + ("" if kinds else table.misspelling(("state", "control", "site"))))
    if kinds[0] == "state":
        quantity, index = "state", _named(table, "state", system.state_names)
    elif kinds[0] == "control":
        quantity, index = "control", _named(table, "control", system.control_names)
    else:
        quantity, index = "output", output
    t_from = table.number("from", 0.0, low=0.0, high=duration)
    t_to = table.number("to", None, low=t_from, high=duration)
    if "sd_max" in table:
        out = SdBound(quantity, index, table.number("sd_max", low=0.0, strict_low=True), t_from, t_to)
    else:
        out = ChanceConstraint(quantity, index, table.number("gamma", low=0.0), table.number("upper", None),
                               table.number("lower", None), t_from, t_to)
        if out.upper is None and out.lower is None:
            raise table.error("upper", "a chance constraint needs an upper and/or a lower bound")
    table.done()
    return out


def _fallback_step(step) -> bool:
    """Whether `step` is one step of SolverSettings.fallback: solver.solve overrides of these keys only."""
    checks = {"tol": lambda v: isinstance(v, float) and 0 < v < 1,
              "max_iter": lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1,
              "hessian": lambda v: v in HESSIANS, "ipopt": lambda v: isinstance(v, dict)}
    return isinstance(step, dict) and bool(step) and all(k in checks and checks[k](v) for k, v in step.items())


def _increasing_fractions(value) -> bool:
    """Whether `value` is a non-empty list of strictly increasing numbers in (0, 1)."""
    numbers = [v for v in value if isinstance(v, (int, float)) and not isinstance(v, bool)]
    return (bool(value) and len(numbers) == len(value) and all(0 < v < 1 for v in numbers)
            and all(a < b for a, b in zip(numbers, numbers[1:])))


def _numbers_at_least_0(value, count: Optional[int]) -> bool:
    """Whether `value` is a number ≥ 0 (count None) or a list of `count` of them."""
    items = [value] if count is None else value
    return (count is None or len(items) == count) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0 for v in items)


def _named(table: _Table, key: str, names) -> int:
    return list(names).index(table.take(key, str, check=lambda v: v in names, what=f"one of {list(names)}"))


_KINDS = {"joint": mujoco.mjtObj.mjOBJ_JOINT, "site": mujoco.mjtObj.mjOBJ_SITE, "body": mujoco.mjtObj.mjOBJ_BODY,
          "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR}


def check_names(top: _Table, model: Path) -> None:
    """Raise StudyFileError, naming the key path and the elements of that kind the model has, for
    the first element name the file's tables recorded (`_Table.name`) that the model lacks; a
    model that does not compile is left for MjSystem to report."""
    try:
        compiled = mujoco.MjModel.from_xml_path(str(model))
    except ValueError:
        return
    counts = {"joint": compiled.njnt, "site": compiled.nsite, "body": compiled.nbody, "actuator": compiled.nu}
    for key, kind, name in top.names:
        if mujoco.mj_name2id(compiled, _KINDS[kind], name) < 0:
            known = sorted(filter(None, (mujoco.mj_id2name(compiled, _KINDS[kind], i) for i in range(counts[kind]))))
            raise StudyFileError(f"{top.file}: {key}: the model has no {kind} named {name!r}; its {kind}s are {known}")


def load(path) -> Study:
    """The Study declared in the TOML file at `path`; StudyFileError, naming the file (and the key
    where one is at fault), for a file or model that cannot be run. The model is compiled and every
    name checked."""
    spec = read(path)
    with _naming(spec.file):
        return spec.study()


@contextmanager
def _naming(file: Path):
    """Any other ValueError (a ModelError of the model the file names, a value a class refuses) raised
    as a StudyFileError that names `file`."""
    try:
        yield
    except StudyFileError:
        raise
    except ValueError as err:
        raise StudyFileError(f"{file}: {err}") from err


def read(path) -> StudySpec:
    """The checked contents of the study file at `path` (`load`), each table read by its parser
    below: first what defines the model (its file, ξ's actions, the site signals of [cost],
    [feedback] and [[constraint]], the rest point), its names checked, the model compiled and the
    grid checked against its timestep, then the tables read against it. StudyFileError naming the
    file for any fault."""
    file = Path(path).resolve()
    with _naming(file):
        return _read(file)


def _read(file: Path) -> StudySpec:
    """`read` of the study file at the absolute path `file`."""
    top = _Table(_toml(file), file)
    model = _model(top)
    duration = top.number("duration", low=0.0, strict_low=True)
    nodes = top.take("nodes", int, check=lambda v: v >= 1, what="an integer ≥ 1")
    disturbances, distribution, distribution_params, onset = _disturbance(top.table("disturbance"), duration)
    alphas = _swept(top, distribution)
    rollouts = top.take("rollouts", int, 1000, lambda v: v >= 2, "an integer ≥ 2")
    seed = top.take("seed", int, 0, lambda v: v >= 0, "an integer ≥ 0")
    name = top.take("name", str, file.stem, lambda v: v.strip() != "", "a non-empty name")
    noise = _noise(top.table("noise"))
    cost_table = top.table("cost")
    outputs, output_weights = _outputs(cost_table)
    feedback_table = top.table("feedback")
    sensed = _site_signals(feedback_table, "sites")
    constraint_tables = [top.sub(c, f"constraint[{n}]") for n, c in enumerate(
        top.take("constraint", list, [], lambda v: all(isinstance(c, dict) for c in v), "a list of tables"))]
    constrained = [_site_signals(c, "site", single=True) for c in constraint_tables]
    first_sensed, n_sensed = len(output_weights), sum(len(o.axes) for o in sensed)
    outputs = outputs + sensed + sum(constrained, ())
    output_weights = output_weights + (0.0,) * (sum(len(o.axes) for o in outputs) - len(output_weights))
    reference = _rest_point(top.table("rest_point"), duration)
    check_names(top, model)
    system = MjSystem(model, disturbances=disturbances, reference=reference, outputs=outputs)
    # the file's grid against the model's timestep (montecarlo.grid_message), before a sweep takes it
    check_replayable(system, noise, np.linspace(0.0, duration, nodes + 1))

    m0, sd = _initial(top.table("initial"), system)
    target = _target(top.table("target"), system, m0)
    effort, terminal, running = _cost(cost_table, system, target)
    outcome = _outcome(top.table("outcome"), system, target, m0)
    pairs = _antagonists(top, system)
    feedback = _feedback(feedback_table, system, first_sensed, n_sensed)
    constraints, next_output = [], first_sensed + n_sensed
    for table, site in zip(constraint_tables, constrained):
        constraints.append(_constraint(table, system, next_output if site else None, duration))
        next_output += sum(len(o.axes) for o in site)
    solver, tausmooth, muscle_commands = _solver(top.table("solver"), system, model, nodes, feedback, bool(constraints))
    top.done()

    return StudySpec(file=file, name=name, model=model, duration=duration, nodes=nodes,
                     alphas=tuple(float(a) for a in alphas), rollouts=rollouts, seed=seed, disturbances=disturbances,
                     distribution=distribution, distribution_params=distribution_params, onset=onset, noise=noise,
                     m0=m0, initial_sd=sd, target=target, effort=effort, terminal=terminal, running=running,
                     outputs=outputs, output_weights=output_weights,
                     antagonists=tuple(tuple(p) for p in pairs), outcome=outcome, solver=solver,
                     reference=reference, feedback=feedback, constraints=tuple(constraints), tausmooth=tausmooth,
                     muscle_commands=muscle_commands)


def _toml(file: Path) -> dict:
    """The TOML data of `file`; StudyFileError when it is missing or not TOML."""
    try:
        return tomllib.loads(file.read_text())
    except FileNotFoundError:
        raise StudyFileError(f"study file not found: {file}") from None
    except tomllib.TOMLDecodeError as err:
        text = file.read_text()
        if re.search(r"^\s*model\s*=", text, re.M) and re.search(r"^\s*\[model\]", text, re.M):
            raise StudyFileError(f"{file}: model: given both as model = \"…\" and as a [model] table: give one "
                                 "(the file as [model] source = \"…\", beside its edits)") from err
        raise StudyFileError(f"{file}: not valid TOML: {err}") from err


def _model(top: _Table) -> Path:
    """`model`: the MJCF file, relative to the study file, PACKAGE:PATH or myo_sim:NAME
    (usooc_mj.modelpath); or the [model] table (`_model_table`)."""
    if isinstance(top.data.get("model"), dict):
        return _model_table(top.table("model"))
    try:
        return resolve_model(top.take("model", str), base=top.file.parent)
    except ModelError as err:
        raise top.error("model", str(err)) from err


# [model]'s edit keys, each the usooc_mj.model_edits.ModelEdits field of its name
MODEL_EDITS = ("keep_joints", "lock", "coupled", "keep_actuators", "contacts")


def _model_table(table: _Table) -> Path:
    """[model]: `source` (as `model`) and its edits (model_edits.ModelEdits), applied with MjSpec; the
    edited MJCF's file (model_edits.write). StudyFileError naming the key for a bad name."""
    names = lambda v: all(isinstance(n, str) for n in v)  # noqa: E731
    source = table.take("source", str)
    edits = {}
    for key, kinds, check, what in (
            ("keep_joints", list, names, "a list of joint names"),
            ("lock", (str, dict), lambda v: isinstance(v, str) or all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v.values()),
             "a keyframe name, \"qpos0\" or a table { joint = qpos }"),
            ("coupled", str, lambda v: v in model_edits.COUPLED, f"one of {list(model_edits.COUPLED)}"),
            ("keep_actuators", list, names, "a list of actuator names"),
            ("contacts", bool, None, "")):
        table.known(key)
        if key in table:
            edits[key] = table.take(key, kinds, check=check, what=what)
    table.done()
    try:
        inner = source.split(":", 1)[1] if source.startswith("myo_sim:") else None
        if inner is None or not is_model_name(inner):
            source = resolve_model(source, base=table.file.parent)
        spec = model_edits.build(source, model_edits.ModelEdits(**edits))
        return model_edits.write(spec, model_edits.describe(source, model_edits.ModelEdits(**edits)))
    except model_edits.ModelEditError as err:
        raise table.error(err.field if err.field in MODEL_EDITS else "source", str(err)) from err
    except ModelError as err:
        raise table.error("source", str(err)) from err


def _swept(top: _Table, distribution: str) -> list:
    """The swept values: `alphas`, `sds` or `scales`, whichever ξ's distribution sweeps (SWEEPS)."""
    sweep_key, variable = SWEEPS[distribution]
    for other, _ in SWEEPS.values():
        if other != sweep_key and other in top:
            raise top.error(other, f"a {distribution} ξ sweeps {sweep_key}, not {other}")
    values = top.take(sweep_key, list)
    try:
        check_values(variable, values)
    except ValueError as err:
        raise top.error(sweep_key, str(err)) from err
    return values


def _noise(table: _Table) -> MotorNoise:
    """[noise]: the motor noise's intensities, each 0 by default."""
    noise = MotorNoise(**{k: table.number(k, 0.0, low=0.0) for k in
                          ("act_additive", "ctrl_multiplicative", "ctrl_additive", "joint_additive")})
    table.done()
    return noise


def _initial(table: _Table, system: MjSystem) -> Tuple[np.ndarray, float]:
    """[initial]: (m0, sd): the named states (qpos inside their joints' ranges), the other joints at 0
    and activations at their minimum; sd, x0's standard deviation in every state."""
    act_lo = np.where(np.isfinite(system.state_lo), system.state_lo, 0.0)
    m0 = np.zeros(system.nx)
    m0[system.nq + system.nv:] = act_lo[system.nq + system.nv:]  # unnamed activations: their minimum
    sd = table.number("sd", 0.0, low=0.0)
    named = _state_values(table, system, in_range=True)
    for i, value in named.items():
        m0[i] = value
    for i in set(range(system.nq)) - set(named):
        outside = _outside_range(system, i, 0.0)
        if outside:
            raise table.table("qpos").error(system.state_names[i], "missing, and its default {} is outside the "
                                                                   "joint's range {}".format(*outside))
    table.done()
    return m0, sd


def _target(table: _Table, system: MjSystem, m0: np.ndarray) -> Dict[int, float]:
    """[target]: E[x_T] by state index, the named states and the joints a site's target fixes."""
    target = _state_values(table, system, in_range=True)
    target.update(_site_target(table.table("site"), system, m0, target))
    table.done()
    return target


def _cost(table: _Table, system: MjSystem, target: Mapping[int, float]):
    """[cost] (its `output` list read before the model was built, `_outputs`): (the diagonal of R per
    actuator, `effort`, 1 by default; Qf (nx, nx), `terminal` state weights and sites' endpoint
    variances; the diagonal of Q per state, `running`)."""
    effort_value = table.take("effort", (float, dict), 1.0)
    if isinstance(effort_value, dict):
        sub = table.table("effort")
        for name in sub.data:
            if name not in system.control_names:
                raise sub.error(name, f"the model has no actuator named {name!r}; actuators are {system.control_names}")
        effort = np.array([sub.number(n, 0.0, low=0.0) for n in system.control_names])
        sub.done()
    else:
        effort = np.full(system.nu, table.number("effort", 1.0, low=0.0))  # README: R = I by default
    if not effort.any():
        raise table.error("effort", "some actuator needs an effort weight > 0 (R ≠ 0)")
    terminal, running = np.zeros((system.nx, system.nx)), np.zeros(system.nx)
    for key, weights in (("terminal", terminal), ("running", running)):
        sub = table.table(key)
        for i, w in _state_values(sub, system, low=0.0).items():
            if key == "terminal":
                weights[i, i] = w
            else:
                weights[i] = w
        if key == "terminal":
            terminal += _site_variance_weights(sub.table("site"), system, target)
        sub.done()
    table.done()
    return effort, terminal, running


def _outcome(table: _Table, system: MjSystem, target: Mapping[int, float], m0: np.ndarray) -> Outcome:
    """[outcome]: the state the study reports (the first joint with a target, else the first state),
    its target (E[x_T], else m0), halfwidth and label."""
    joint_targets = [i for i in target if i < system.nq]
    default_state = system.state_names[joint_targets[0] if joint_targets else 0]
    state = table.take("state", str, default_state, lambda v: v in system.state_names,
                       f"a state name, one of {system.state_names}")
    index = system.state_names.index(state)
    outcome = Outcome(state=state, target=float(target.get(index, m0[index])),
                      halfwidth=table.number("halfwidth", None, low=0.0, strict_low=True),
                      key=state, label=table.take("label", str, state))
    table.done()
    return outcome


def _antagonists(top: _Table, system: MjSystem) -> list:
    """`antagonists`: [actuator, actuator] pairs of the model's actuators."""
    pairs = top.take("antagonists", list, [], lambda v: all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(n, str) for n in p) for p in v),
        "a list of [actuator, actuator] pairs")
    for pair in pairs:
        for n in pair:
            if n not in system.control_names:
                raise top.error("antagonists", f"the model has no actuator named {n!r}; actuators are {system.control_names}")
    return pairs


def _solver(table: _Table, system: MjSystem, model: Path, nodes: int, feedback, constrained: bool):
    """[solver]: (its keys as read, without tausmooth and muscle_commands, which StudySpec.study turns
    into the Study's settings; tausmooth, None when absent; muscle_commands after its default).
    constrained: whether the file has chance constraints or sd bounds (which covariance
    "condensed" refuses, as it does pulses, feedback and the mixture)."""
    solver = {}
    for key, kinds, check, what in (
            ("tol", float, lambda v: 0 < v < 1, "a number in (0, 1)"),
            ("max_iter", int, lambda v: v >= 1, "an integer ≥ 1"),
            ("warm_start", bool, None, ""),
            ("coarse_nodes", int, lambda v: 1 <= v < nodes, f"an integer in [1, nodes = {nodes})"),
            ("covariance", str, lambda v: v in COVARIANCES, f"one of {list(COVARIANCES)}"),
            ("transcription", str, lambda v: v in TRANSCRIPTIONS, f"one of {list(TRANSCRIPTIONS)}"),
            ("mixture_points", int, lambda v: 1 <= v <= 5, "an integer in [1, 5]: Gauss–Hermite points per dimension"),
            ("max_copies", int, lambda v: v >= 1, "an integer ≥ 1: the most copies of the mixture"),
            ("guess", str, lambda v: v in GUESSES, f"one of {list(GUESSES)}"),
            ("noise_steps", list, _increasing_fractions,
             "a list of increasing numbers in (0, 1): the motor noise's scale at each starting solve"),
            ("fallback", list, lambda v: all(_fallback_step(step) for step in v),
             f"a list of tables of tol, max_iter, hessian (one of {list(HESSIANS)}) and ipopt"),
            ("ipopt", dict, None, "")):
        table.known(key)
        if key in table:
            solver[key] = table.take(key, kinds, check=check, what=what)
    tausmooth = table.number("tausmooth", None, low=0.0, high=1.0, strict_low=True)
    if tausmooth is not None and not unsmoothed_muscles(system.model):
        raise table.error("tausmooth", f"{model.name} has no <muscle> actuator whose tausmooth is 0")
    muscle_commands = _muscle_commands(table, system, model, tausmooth, feedback)
    if solver.get("covariance") == "condensed":
        held = [what for what, there in (
            ("pulsed muscles (their moments are taken over the activations' spread)", muscle_commands == "pulsed"),
            ("[feedback] gains", feedback is not None), ("chance constraints or sd bounds", constrained),
            (f"the {solver.get('transcription')} transcription", solver.get("transcription", "usooc") != "usooc"))
            if there]
        if held:
            raise table.error("covariance", f"the condensed covariance cannot hold {held[0]}: each puts P in the "
                                            "constraints (usooc_mj.condensed); use \"direct\"")
    table.done()
    return solver, tausmooth, muscle_commands


def _muscle_commands(table: _Table, system: MjSystem, model: Path, tausmooth, feedback) -> str:
    """[solver] muscle_commands, or its default: "pulsed" where the model has a <muscle> whose
    tausmooth is 0 (none with actearly, whose force feels its ctrl), the file smooths none
    (`tausmooth`) and has no [feedback]; else "written". StudyFileError, naming the key, for pulses
    the file cannot have."""
    switching = unsmoothed_muscles(system.model)
    early = [system.control_names[i] for i in switching if system.model.actuator_actearly[i]]
    table.known("muscle_commands")
    if "muscle_commands" not in table.data:
        return "pulsed" if switching and not early and tausmooth is None and feedback is None else "written"
    value = table.take("muscle_commands", str, check=lambda v: v in MUSCLE_COMMANDS,
                       what=f"one of {list(MUSCLE_COMMANDS)}")
    if value == "written":
        return value
    if not switching:
        raise table.error("muscle_commands", f"{model.name} has no <muscle> actuator whose tausmooth is 0")
    if early:
        raise table.error("muscle_commands", f"the muscles {early} have actearly: their force feels the ctrl, "
                                             "not only their rate")
    if tausmooth is not None:
        raise table.error("muscle_commands", "tausmooth smooths the switch that the pulses take: give one or the other")
    if feedback is not None:
        raise table.error("muscle_commands", "pulses take no feedback gains: use muscle_commands = \"written\" "
                                             "with [feedback]")
    return value
