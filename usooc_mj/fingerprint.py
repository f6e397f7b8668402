"""Canonical, stable digests of what defines a result: the problem, the plant it is replayed on, a file.

A sweep reuses a finished α only when these digests match (usooc_mj.sweep), so they cover every
number that changes the answer and nothing that differs between two identical runs (the
dynamics' part is each backend's own record, `Dynamics.describe`):

- the Problem: every field (m0, P0, T, N, the cost's matrices and targets, terminal_mean, the
  feedback and constraints, and any field added later) except the field of ξ a sweep varies (α of
  a Bernoulli ξ, the sd of a Gaussian one), which each record carries itself; ξ's type is in. A
  field added after results were saved is left out at the value that adds nothing
  (`ADDED_FIELDS`), so those results keep their digests;
- MuJoCo dynamics: the compiled model (`mujoco.mj_saveModel` bytes, so every included file and
  asset counts and the file's path does not), the finite-difference steps, the noise, the outputs,
  and the disturbances and reference with their time profiles sampled at the times the solve and
  the replay evaluate them (the grid nodes and every MuJoCo step);
- muscles commanded by pulses (dynamics.pulsed.PulsedMuscles): the relaxed command's constants,
  the form of its mean's activation rates, its Ipopt defaults and which muscles it pulses, beside
  the MuJoCo dynamics it wraps;
- symbolic dynamics: sizes, bounds, names, the noise it says it implements, and f, G, y evaluated at
  seeded states, controls and ξ at the grid nodes and every step of the symbolic replay. A
  black-box function is known only by its values: a change confined to states no sample visits is
  not seen;
- the plant: its replay model described in the same way. The impedance measures (e.g. the
  antagonist pairs) are not in: a sweep recomputes them on every reuse.

Numbers are rounded to 12 significant digits (and −0 made 0) before they are written as JSON with
sorted keys, then hashed with SHA-256. Two identical runs give identical bits on one machine; the
rounding keeps last-bit differences of libm across machines from showing, and where one still
straddles a rounding boundary the only effect is a solve that was not needed.
"""

import hashlib
import json
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any, Mapping

import mujoco
import numpy as np

from . import montecarlo
from .mjsystem import MjSystem
from .plant import MujocoPlant, SymbolicPlant
from .problem import Problem

DIGITS = 12                # significant digits kept of every number
# Fields added to a dataclass after results were saved, each with the value at which it adds
# nothing: at that value a field is left out of the description, so that the results of problems
# that do not use it keep their digests (and stay reusable); any other value is in.
ADDED_FIELDS = {"Problem": {"feedback": None, "constraints": ()},
                "MotorNoise": {"joint_additive": 0.0}}
SAMPLE_SEED = 0            # seed of the points a symbolic model is evaluated at
SYMBOLIC_STEPS = 20        # samples per grid interval of a symbolic model (replay_symbolic's default steps)


def file_sha256(path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def digest(description: Any) -> str:
    """SHA-256 (hex) of `description` (JSON data, e.g. from describe_problem) as canonical JSON."""
    text = json.dumps(description, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _number(x) -> float:
    return float(format(float(x), f".{DIGITS}g")) + 0.0  # + 0.0 turns −0 into 0


def canonical(value, times=None):
    """`value` as JSON data: numbers rounded to DIGITS significant digits, numeric sequences and
    arrays as {"shape", "values"}, mappings with string keys, dataclasses as their type name and
    fields, and a callable (a time profile such as JointTorque.profile) as its values at `times`
    (s). Raises TypeError for anything else, so that nothing defining a result is left out unseen."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float, np.integer, np.floating)):
        return _number(value)
    if isinstance(value, Mapping):
        return {str(k): canonical(v, times) for k, v in value.items()}
    if is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__,
                **{name: canonical(field_value, times) for name, field_value in _described_fields(value)}}
    if callable(value):
        if times is None:
            raise TypeError(f"cannot fingerprint the function {value!r} without the times to sample it at")
        return canonical(np.asarray(value(np.asarray(times, float)), float), times)
    if isinstance(value, (list, tuple, np.ndarray)):
        array = np.asarray(value)
        if array.dtype.kind in "biuf":
            return {"shape": list(array.shape), "values": [_number(x) for x in array.ravel()]}
        return [canonical(v, times) for v in value]
    raise TypeError(f"cannot fingerprint {type(value).__name__} {value!r}")


def described_fields(value) -> dict:
    """The dataclass `value`'s fields by name, without an ADDED_FIELDS field at its nothing value:
    what a result's inputs record of it (e.g. the motor noise in a sweep's inputs)."""
    return dict(_described_fields(value))


def _described_fields(value):
    """(name, value) of the dataclass `value`'s fields, without an ADDED_FIELDS field at its nothing value."""
    nothing = ADDED_FIELDS.get(type(value).__name__, {})
    for f in fields(value):
        field_value = getattr(value, f.name)
        if f.name in nothing and _is_nothing(field_value, nothing[f.name]):
            continue
        yield f.name, field_value


def _is_nothing(value, nothing):
    if isinstance(nothing, tuple):  # an empty sequence
        return isinstance(value, (tuple, list)) and len(value) == 0
    return value is None if nothing is None else value == nothing


def _compiled_model_sha256(model: mujoco.MjModel) -> str:
    buffer = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha256(buffer.tobytes()).hexdigest()


def replay_times(system: MjSystem, t) -> np.ndarray:
    """The grid t (s) with every MuJoCo step of the model in [0, T): where the solve and the replay
    evaluate the system's time profiles."""
    t = np.asarray(t, float)
    dt = system.model.opt.timestep
    return np.union1d(t, dt * np.arange(int(np.ceil(t[-1] / dt - 1e-9))))


def describe_system(system: MjSystem, t) -> dict:
    """An MjSystem as JSON data (module docstring), its time profiles sampled at replay_times(t)."""
    times = replay_times(system, t)
    return {"type": "MjSystem", "compiled_model_sha256": _compiled_model_sha256(system.model),
            "disturbances": canonical(system.disturbances, times), "reference": canonical(system.reference, times),
            "outputs": canonical(system.outputs)}


def _box_samples(rng, lo, hi, n):
    """n points (n, len(lo)) in the box [lo, hi]: uniform where both bounds are finite, a half-normal
    step from a single finite bound, standard normal where unbounded."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    both = np.isfinite(lo) & np.isfinite(hi)
    z = rng.standard_normal((n, len(lo)))
    a, b = np.where(both, lo, 0.0), np.where(both, hi, 1.0)
    return np.where(both, a + (b - a) * rng.random((n, len(lo))),
                    np.where(np.isfinite(lo), lo + np.abs(z), np.where(np.isfinite(hi), hi - np.abs(z), z)))


def sampled(dynamics, t) -> dict:
    """f, G and y of `dynamics` as JSON data at one seeded (x, u, ξ) per time of the grid t (s)
    refined SYMBOLIC_STEPS times: a model known only by its values (SymbolicDynamics.describe)."""
    t = np.asarray(t, float)
    times = np.concatenate([np.linspace(a, b, SYMBOLIC_STEPS, endpoint=False) for a, b in zip(t[:-1], t[1:])]
                           + [t[-1:]])
    rng = np.random.default_rng(SAMPLE_SEED)
    n = len(times)
    x = _box_samples(rng, dynamics.state_lo, dynamics.state_hi, n)
    u = _box_samples(rng, dynamics.ctrl_lo, dynamics.ctrl_hi, n)
    xi = rng.standard_normal((n, dynamics.nxi))
    lin = dynamics.derivatives(times, x, u, xi)
    return canonical({"f": lin.f, "G": lin.G, "y": lin.y})


def describe_problem(problem: Problem) -> dict:
    """Everything that defines `problem` except the field of ξ a sweep varies (α of a Bernoulli ξ,
    `swept`), as JSON data (module docstring); its dynamics as they describe themselves
    (Dynamics.describe)."""
    xi = {"type": type(problem.xi).__name__,
          **{f.name: canonical(getattr(problem.xi, f.name)) for f in fields(problem.xi) if f.name != problem.xi.swept}}
    rest = {name: canonical(value) for name, value in _described_fields(problem) if name not in ("dynamics", "xi")}
    return {"xi": xi, "dynamics": problem.dynamics.describe(problem.t), **rest}


def describe_plant(plant, t) -> dict:
    """The model a plant replays commands on, as JSON data, for the grid t (s); its measures are
    not in (module docstring). TypeError for a plant this module does not know."""
    if isinstance(plant, MujocoPlant):
        muscles = {"muscle_noise": montecarlo.MUSCLE_NOISE} if len(montecarlo.muscles_of(plant.system)) else {}
        return {"type": "MujocoPlant", "system": describe_system(plant.system, t), **muscles}
    if isinstance(plant, SymbolicPlant):
        return {"type": "SymbolicPlant", "dynamics": plant.dynamics.describe(t)}
    raise TypeError(f"cannot fingerprint the plant {type(plant).__name__}")


def problem_fingerprint(problem: Problem) -> str:
    """SHA-256 (hex) of describe_problem(problem): equal for two problems that differ at most in α."""
    return digest(describe_problem(problem))


def plant_fingerprint(plant, t) -> str:
    """SHA-256 (hex) of describe_plant(plant, t)."""
    return digest(describe_plant(plant, t))
