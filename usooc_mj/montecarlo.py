"""Monte Carlo replay of an open-loop command, with sampled x0, ξ and motor noise.

`replay_mujoco` runs the MJCF model; `replay_symbolic` runs a SymbolicDynamics model (one that is
not mechanical, such as the toy of Eq. 9) by Euler–Maruyama, x += f dt + G ΔW. Trials are
vectorised (one `mujoco.batch.Batch`, or one mapped CasADi call, per step); Python loops over
time steps only.

In MuJoCo the diffusion of `MotorNoise` is integrated by Euler–Maruyama with the model's timestep,
ΔW ~ N(0, dt) per Wiener process and step:

- control noise on an actuator whose activation dynamics are affine in its control (no activation
  state, or dyntype filter, filterexact, integrator): over each step the control is
  u(t) + (σm·u(t) + σc)·ΔW/dt, so that the step adds B·(σm·u + σc)·ΔW, the G column of Eq. 29.
  Control clamping is disabled in the replay model so that this noise is never cut at ctrlrange;
- control noise on a muscle (dyntype muscle): MuJoCo clamps a muscle's ctrl to [0, 1] inside its
  activation dynamics whatever the clamping flag, and those dynamics are nonlinear in ctrl (the
  time constant depends on ctrl − act), so noise in the ctrl would be cut near 0 and would not be
  G·ΔW. The actuator's ctrl enters f only through its own activation ODE (force is gain·act), so
  its G column B[:, j]·(σm·u_j + σc) is non-zero in the activation row only, and the replay adds
  (∂ȧ_j/∂u_j)·(σm·u_j + σc)·ΔW_j to a_j after each step, with ∂ȧ_j/∂u_j differenced per trial at
  its state at the start of the step (centred, with the step and the inward shift at a ctrlrange
  bound of the finite-difference backend) while the ctrl itself stays at the mean command u(t);
- activation noise: σa·ΔW is added to each activation after the step;
- on a muscle both are scaled by `euler_held_share`, √(1 − λ dt/2) with λ = ∂ȧ/∂u, the trial's
  own rate on its side of the switch: MuJoCo steps the activation by explicit Euler, whose
  contraction 1 − λ dt is stronger than the flow's e^(−λ dt), so that the full σ² dt of a step would
  hold σ²/(λ(2 − λ dt)), not the continuous process's σ²/(2λ) that the plan predicts (+25 % at a
  5 ms time constant and MuJoCo's 2 ms step). The other actuators' noise is stepped in full;
- joint-torque noise: over each step στ·ΔW_d/dt (N·m on a hinge) is added to qfrc_applied at every
  dof d, beside ξ's torques, so that the step adds M(q)⁻¹ στ ΔW to qvel, the G columns of
  `MotorNoise.joint_additive`. Its ΔW are drawn after every other draw of the step, and only when
  στ > 0, so that a replay without it draws the same numbers as before it existed.

Why not the activation-state path for every actuator with an activation state: for the affine
dynamics the control path is the same Euler–Maruyama step, costs no extra mj_forward (the muscle
path costs one forward of 2n rows a step) and replays the shipped filter-activation models draw for
draw as before. A muscle with actearly (its force uses the next activation, so its ctrl enters
the acceleration too) has no activation-only column and is refused under control noise.

With integrator="Euler" (as in mjmodels/wrist.xml) this is the Euler–Maruyama scheme itself.

A plan with feedback (`Solution.K`, `feedback.Feedback`) is replayed under its control law at every
step: u = u_ff(t) + K(t) (s(x) − s(m(t))) + K(t) L_s ΔW_s/dt, K and m linear between nodes, s read
from each trial's own state (and, for sensed outputs, from a forward pass at that state), and the
sensory noise an Euler–Maruyama increment of intensity Σ_s = L_s L_sᵀ that takes the control noise's
path (through the ctrl, or a muscle's activation). Signal-dependent motor noise keeps its gain at the
feedforward command u_ff(t), where the linearised G is evaluated.
"""

import copy
import json
from dataclasses import dataclass, field
from typing import Sequence, Tuple

import mujoco
import numpy as np

from . import interrupt
from .errors import ModelError, SimulationError
from .mjsystem import MjSystem
from .moments import lower_factor
from .noise import MotorNoise
from .solution import Solution, resample, save_npz


@dataclass
class MonteCarlo:
    """Sampled outcomes on the solution's grid.

    t (K,) s · mean (K, nx) and cov (K, nx, nx): sample moments of x · qpos (n, K, nq) float32: every
    trial's joint positions (for figures and renders; the whole state for a model that is not
    mechanical) · xi (n, nxi): each trial's ξ · final (n, nx): each trial's state at T · seed, dt ·
    power_sums (4, K, nx): Σ over trials of (x − m)^p, p = 1…4, m the plan's predicted mean on the
    grid: what replays of one plan in chunks add up to (usooc_mj.validate), None in older files.
    """

    t: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    qpos: np.ndarray
    xi: np.ndarray
    seed: int
    dt: float
    final: np.ndarray = field(repr=False, default=None)  # (n, nx) float64 state of each trial at T
    power_sums: np.ndarray = field(repr=False, default=None)

    @property
    def n(self):
        """The number of trials (all of them: `qpos` may hold only the first `kept` of a chunked replay)."""
        return self.xi.shape[0]

    @property
    def kept(self):
        """The number of trials whose joint positions over time are kept (`qpos`)."""
        return self.qpos.shape[0]

    @classmethod
    def combine(cls, parts: Sequence["MonteCarlo"], seed: int, keep: int = 1000) -> "MonteCarlo":
        """One replay from replays of the same plan on the same grid (chunks): the sample mean and
        covariance of all trials (pooled exactly, Chan et al.'s parallel formula), power sums added,
        every trial's ξ and state at T, the joint positions of the first `keep` trials only; `seed`
        the replay's (the chunks' seeds are spawned from it)."""
        n = np.array([p.n for p in parts], float)
        total = n.sum()
        mean = np.einsum("c,cki->ki", n, np.stack([p.mean for p in parts])) / total
        spread = sum((p.n - 1) * p.cov + p.n * np.einsum("ki,kj->kij", p.mean - mean, p.mean - mean) for p in parts)
        sums = None if any(p.power_sums is None for p in parts) else sum(p.power_sums for p in parts)
        return cls(t=parts[0].t, mean=mean, cov=spread / (total - 1), qpos=np.concatenate([p.qpos for p in parts])[:keep],
                   xi=np.concatenate([p.xi for p in parts]), seed=seed, dt=parts[0].dt,
                   final=np.concatenate([p.final for p in parts]), power_sums=sums)

    def save(self, path):
        """Write the replay to `path` (.npz), atomically (solution.save_npz)."""
        extra = {} if self.power_sums is None else {"power_sums": self.power_sums}
        save_npz(path, t=self.t, mean=self.mean, cov=self.cov, qpos=self.qpos, xi=self.xi, final=self.final,
                 meta=json.dumps({"seed": self.seed, "dt": self.dt}), **extra)

    @classmethod
    def load(cls, path):
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            return cls(t=z["t"], mean=z["mean"], cov=z["cov"], qpos=z["qpos"], xi=z["xi"], final=z["final"],
                       power_sums=z["power_sums"] if "power_sums" in z else None, **meta)


def nodes_that_fit(duration: float, dt: float, nodes: int) -> Tuple[int, ...]:
    """The interval counts N nearest to `nodes` (the largest below it and the smallest above) whose
    grid step duration/N s is a whole number of MuJoCo timesteps dt s: the divisors of the
    movement's duration/dt steps; () when duration is not a whole number of timesteps itself."""
    steps = duration / dt
    total = int(round(steps))
    if total < 1 or abs(steps - total) > 1e-6 * max(1.0, steps):
        return ()
    divisors = [n for n in range(1, total + 1) if total % n == 0]
    below = [n for n in divisors if n < nodes]
    above = [n for n in divisors if n > nodes]
    return tuple(([below[-1]] if below else []) + ([above[0]] if above else []))


def grid_message(duration: float, dt: float, nodes: int) -> str:
    """Why the grid of `nodes` intervals over `duration` s cannot be replayed with timestep dt s,
    and the nearest `nodes` that can be (nodes_that_fit), or the timestep to change."""
    fit = nodes_that_fit(duration, dt, nodes)
    text = (f"nodes = {nodes}: the grid step {duration:g}/{nodes} = {duration / nodes:.4g} s is not a whole number "
            f"of the model's timesteps ({dt:g} s)")
    if fit:
        return text + f"; the nearest nodes that fit are {' and '.join(map(str, fit))} (or change <option timestep>)"
    return text + (f"; the duration {duration:g} s is no whole number of timesteps either: change the duration or "
                   "<option timestep> in the MJCF")


def _steps_per_interval(t, dt):
    h = t[1] - t[0]
    spi = int(round(h / dt))
    if spi < 1 or not np.allclose(np.diff(t), spi * dt, rtol=0, atol=1e-9):
        raise ModelError(grid_message(float(t[-1] - t[0]), dt, len(t) - 1))
    return spi


def muscles_of(system: MjSystem) -> np.ndarray:
    """Indices of the actuators with MuJoCo's muscle activation dynamics (dyntype muscle)."""
    return np.flatnonzero(system.model.actuator_dyntype == int(mujoco.mjtDyn.mjDYN_MUSCLE))


# How a muscle's activation noise is stepped, as the fingerprint records it for a model with muscles
MUSCLE_NOISE = "Euler-Maruyama, each step's variance scaled by 1 - lambda dt / 2 (euler_held_share)"


def euler_held_share(rate, dt):
    """√(1 − λ dt / 2) (same shape as rate λ, 1/s; λ dt capped at 1): the share of a step's noise that
    MuJoCo's explicit Euler step of an activation relaxing at rate λ must be given so that it holds the
    continuous process's stationary variance σ²/(2λ). Euler contracts by 1 − λ dt where the exact flow
    contracts by e^(−λ dt), so the full σ²dt a step holds σ²/(λ(2 − λ dt)): +25 % at λ dt = 0.4,
    a 5 ms time constant at MuJoCo's 2 ms step."""
    return np.sqrt(1.0 - 0.5 * np.clip(np.asarray(rate, float) * dt, 0.0, 1.0))


def check_replayable(system: MjSystem, noise: MotorNoise, t):
    """Raise ModelError if commands on the grid t (s) with this noise cannot be replayed in MuJoCo:
    the model's timestep must divide the grid step, and control noise cannot act on a muscle with
    actearly (module docstring). Cheap; the sweep calls it before solving, so a bad setting fails
    before the solve, not after."""
    m = system.model
    _steps_per_interval(np.asarray(t, float), m.opt.timestep)
    if noise.ctrl_multiplicative or noise.ctrl_additive:
        early = [system.control_names[i] for i in muscles_of(system) if m.actuator_actearly[i]]
        if early:
            raise ModelError(f"control noise cannot be replayed on muscles with actearly {early}: their ctrl "
                             "enters the acceleration as well as the activation, and MuJoCo clamps it to [0, 1]")


def _activation_slopes(system: MjSystem, probe, b, n, u, muscles, act_cols, eps=1e-5):
    """∂ȧ_j/∂u_j (n, len(muscles)) in 1/s for each trial of batch b at its current (qpos, qvel, act),
    by centred differences of MuJoCo's act_dot in the ctrl around each trial's command u (n, nu).

    probe: a batch of ≥ 2n sims of the same model. The step is eps·max(1, |u_j|) and its centre is
    shifted inside ctrlrange, as in dynamics.mujoco_fd, so that no evaluation crosses a bound where
    MuJoCo clamps. Every muscle is perturbed at once: ȧ_j depends on ctrl only through u_j.
    """
    h = eps * np.maximum(1.0, np.abs(u[:, muscles]))
    c = np.clip(u[:, muscles], system.ctrl_lo[muscles] + h, system.ctrl_hi[muscles] - h)
    rows = np.arange(2 * n)
    for name in ("qpos", "qvel", "act"):
        probe.bind(name)[:2 * n] = np.tile(b.bind(name), (2, 1))
    ctrl = np.tile(u, (2, 1))
    ctrl[:n, muscles], ctrl[n:, muscles] = c + h, c - h
    probe.bind("ctrl")[:2 * n] = ctrl
    probe.forward(ids=rows)
    act_dot = probe.bind("act_dot")[:2 * n, act_cols]
    return (act_dot[:n] - act_dot[n:]) / (2 * h)


def _initial_draws(rng, m0, P0, n, xi_dist):
    """x0 ~ N(m0, P0) (n, nx) and ξ (n, nxi), in that order from rng. P0 may be singular (0 allowed)."""
    m0, P0 = np.asarray(m0, float), np.asarray(P0, float)
    w, V = np.linalg.eigh(P0)
    x0 = m0 + (rng.standard_normal((n, len(m0))) * np.sqrt(np.clip(w, 0, None))) @ V.T
    return x0, xi_dist.sample(rng, n)


def _summarise(t, states, nq, xi, seed, dt, center):
    """MonteCarlo from the recorded states (K, n, nx); power sums about `center` (K, nx)."""
    n = states.shape[1]
    mean = states.mean(axis=1)
    dev = states - mean[:, None, :]
    cov = np.einsum("kni,knj->kij", dev, dev) / (n - 1)
    about = states - center[:, None, :]
    power_sums = np.stack([np.sum(about ** p, axis=1) for p in range(1, 5)])
    return MonteCarlo(t=t, mean=mean, cov=cov, qpos=np.swapaxes(states[:, :, :nq], 0, 1).astype(np.float32),
                      xi=xi, seed=seed, dt=dt, final=states[-1], power_sums=power_sums)


def _check_finite(states_k, t, n):
    if not np.all(np.isfinite(states_k)):
        bad = np.flatnonzero(~np.all(np.isfinite(states_k), axis=1))
        raise SimulationError(f"NaN/Inf in {len(bad)} of {n} trials at t = {t:.4g} s (first: trial {bad[0]})")


def _sensory_factor(feedback, solution):
    """L_s (ns, ns) with L_s L_sᵀ = Σ_s, or None for an open-loop plan. Raises ValueError when the
    plan's gains and the feedback do not match."""
    if solution.K is None and feedback is None:
        return None
    if solution.K is None or feedback is None or solution.K.shape[2] != feedback.ns:
        raise ValueError("the plan's feedback gains and the problem's Feedback do not match: "
                         f"gains {None if solution.K is None else solution.K.shape}, "
                         f"{None if feedback is None else feedback.ns} sensed signals")
    return lower_factor(feedback.Sigma_s)


def _feedback_part(solution, feedback, Ls, ti, x, y, rng, dt):
    """(K(t) (s(x) − s(m(t))), K(t) L_s ΔW_s) for each trial, both (n, nu): the feedback command and
    the sensory noise's increment over the step. x (n, nx): the trials' states; y: None, or for
    sensed outputs (the trials' outputs (n, ny), the outputs on the mean path at t (ny,))."""
    K = solution.gains(ti)[0]
    m = solution.mean(ti)[0]
    s = x[:, list(feedback.states)] - m[list(feedback.states)]
    if feedback.outputs:
        s = np.concatenate([s, y[0][:, list(feedback.outputs)] - y[1][list(feedback.outputs)]], axis=1)
    dWs = rng.standard_normal((len(x), feedback.ns)) * np.sqrt(dt)
    return s @ K.T, (dWs @ Ls.T) @ K.T


def replay_mujoco(system: MjSystem, noise: MotorNoise, solution: Solution, xi_dist, m0, P0, n: int,
                  seed: int, feedback=None, progress=None, commands=None) -> MonteCarlo:
    """Simulate n trials of the plan on `system` and return their statistics on the grid: the
    open-loop command solution.u(t), or with `feedback` (the problem's Feedback; the plan holds its
    gains) the control law of the module docstring. commands: the open-loop command at every MuJoCo
    step instead, (steps, nu) on the step grid i·dt, i < steps = T/dt (a plan whose own controls are
    not the model's, as `dynamics.pulsed.PulsedMuscles.step_commands` plays one); the statistics stay
    on the plan's grid.

    x0 ~ N(m0, P0), ξ ~ xi_dist (one draw per trial), noise as in the module docstring; all from
    numpy.random.default_rng(seed). Raises SimulationError if a trial goes non-finite or MuJoCo
    warns (e.g. a bad qacc it would silently reset). progress(step, steps): after each step.
    """
    if n < 2:
        raise ValueError(f"a Monte Carlo replay needs at least 2 trials, got {n}")
    check_replayable(system, noise, solution.t)
    Ls = _sensory_factor(feedback, solution)
    m = system.model
    model = copy.deepcopy(m)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)
    dt = model.opt.timestep
    t = solution.t
    spi = _steps_per_interval(t, dt)
    nsteps = spi * (len(t) - 1)
    if commands is not None:
        commands = np.asarray(commands, float)
        if commands.shape != (nsteps, system.nu) or feedback is not None:
            raise ValueError(f"step commands must be ({nsteps}, {system.nu}) for an open-loop plan on this grid, "
                             f"got {commands.shape}{' with feedback' if feedback is not None else ''}")

    rng = np.random.default_rng(seed)
    x0, xi = _initial_draws(rng, m0, P0, n, xi_dist)

    b = system.batch(n, model=model)
    nq, nv = system.nq, system.nv
    b.bind("time")[:] = 0.0
    b.bind("qpos")[:] = x0[:, :nq]
    b.bind("qvel")[:] = x0[:, nq:nq + nv]
    if system.na:
        b.bind("act")[:] = x0[:, nq + nv:]
    act_of = system.act_index - nq - nv  # column of each actuator's activation in `act`, or < 0
    with_act = np.flatnonzero(system.act_index >= 0)
    # control noise reaches a muscle through its activation, the other actuators through their ctrl
    noisy_ctrl = noise.ctrl_multiplicative or noise.ctrl_additive or Ls is not None
    muscles = muscles_of(system) if noisy_ctrl or noise.act_additive else np.zeros(0, int)
    through_ctrl = np.ones(system.nu)
    through_ctrl[muscles] = 0.0
    plain = np.setdiff1d(with_act, muscles)  # activations whose noise is added in full (not a muscle's)
    probe = system.batch(2 * n, model=model) if len(muscles) else None
    # the mean path's outputs, which sensed outputs are measured against
    y_mean = system.evaluate(t, solution.m, solution.u, np.tile(xi_dist.mean, (len(t), 1)))[1] \
        if Ls is not None and feedback.outputs else None

    states = np.empty((len(t), n, system.nx))
    for i in range(nsteps + 1):
        interrupt.check()
        if progress is not None:
            progress(i, nsteps)
        if i % spi == 0:
            k = i // spi
            states[k, :, :nq] = b.bind("qpos")
            states[k, :, nq:nq + nv] = b.bind("qvel")
            states[k, :, nq + nv:] = b.bind("act")
            _check_finite(states[k], t[k], n)
        if i == nsteps:
            break
        ti = i * dt
        u = solution.control(ti)[0] if commands is None else commands[i]
        dW = rng.standard_normal((n, 2 * system.nu)) * np.sqrt(dt)
        increment = noise.control_gains(u) * dW[:, 1::2]  # (σm·u + σc)·ΔW per actuator
        command = np.tile(u, (n, 1))
        if Ls is not None:
            x = np.concatenate([b.bind("qpos"), b.bind("qvel"), b.bind("act")], axis=1)
            y = None
            if feedback.outputs:  # the sensors at this state, before the step's controls are set
                b.forward(ids=np.arange(n))
                y = (b.bind("sensordata")[:, system.output_columns], resample(t, y_mean, [ti])[0])
            sensed, sensory = _feedback_part(solution, feedback, Ls, ti, x, y, rng, dt)
            command += sensed
            increment += sensory
        ctrl = command + through_ctrl * increment / dt
        if len(muscles):  # G at the state the step starts from, its variance as MuJoCo's Euler step holds it
            slopes = _activation_slopes(system, probe, b, n, command, muscles, act_of[muscles])
            held = euler_held_share(slopes, dt)
            muscle_noise = (slopes * increment[:, muscles] + noise.act_additive * dW[:, 2 * muscles]) * held
        system.set_controls(b, n, np.full(n, ti), ctrl, xi)
        if noise.joint_additive:
            b.bind("qfrc_applied")[:] += noise.joint_additive * rng.standard_normal((n, nv)) * np.sqrt(dt) / dt
        b.step()
        # MuJoCo resets a simulation whose qacc went NaN/Inf/huge (time back to 0) and only prints a
        # warning: a clock that did not advance is that reset
        reset = np.flatnonzero(np.abs(b.bind("time") - (i + 1) * dt) > 0.5 * dt)
        if len(reset):
            raise SimulationError(f"the simulation went unstable (NaN, Inf or huge qacc) in {len(reset)} of {n} "
                                  f"trials at t = {ti:.4g} s (first: trial {reset[0]}); MuJoCo reset them")
        if len(plain) and noise.act_additive:
            b.bind("act")[:, act_of[plain]] += noise.act_additive * dW[:, 2 * plain]
        if len(muscles):
            b.bind("act")[:, act_of[muscles]] += muscle_noise
    return _summarise(t, states, nq, xi, seed, dt, solution.m)


def replay_symbolic(dynamics, solution: Solution, xi_dist, m0, P0, n: int, seed: int,
                    steps_per_interval: int = 20, feedback=None, progress=None) -> MonteCarlo:
    """Simulate n trials of the plan on a SymbolicDynamics model by Euler–Maruyama: solution.u(t),
    or with `feedback` its control law (module docstring), the sensory noise's increment added to
    the command's effect as B K L_s ΔW_s.

    dt = grid step / steps_per_interval; x0 ~ N(m0, P0), ξ ~ xi_dist, ΔW ~ N(0, dt I), all from
    numpy.random.default_rng(seed). Raises SimulationError on NaN/Inf. progress(step, steps): after
    each step.
    """
    if n < 2:
        raise ValueError(f"a Monte Carlo replay needs at least 2 trials, got {n}")
    Ls = _sensory_factor(feedback, solution)
    t = solution.t
    dt = (t[1] - t[0]) / steps_per_interval
    rng = np.random.default_rng(seed)
    x, xi = _initial_draws(rng, m0, P0, n, xi_dist)
    step = dynamics.drift_diffusion_map(n)
    states = np.empty((len(t), n, dynamics.nx))
    nsteps = (len(t) - 1) * steps_per_interval
    for i in range(nsteps + 1):
        interrupt.check()
        if progress is not None:
            progress(i, nsteps)
        if i % steps_per_interval == 0:
            k = i // steps_per_interval
            states[k] = x
            _check_finite(x, t[k], n)
        if k == len(t) - 1:
            break
        ti = t[0] + i * dt
        u = np.tile(solution.control(ti)[0], (n, 1))
        if Ls is not None:
            y = None
            if feedback.outputs:
                y_map = dynamics.output_map(n)
                y_mean = np.array(dynamics.output_map(1)(solution.mean(ti).T, solution.control(ti).T, ti)).ravel()
                y = (np.array(y_map(x.T, u.T, np.full((1, n), ti))).T, y_mean)
            sensed, sensory = _feedback_part(solution, feedback, Ls, ti, x, y, rng, dt)
            u = u + sensed + sensory / dt  # over the step, the noise's increment enters as B K L_s ΔW_s
        f, G = step(x.T, u.T, np.full((1, n), ti), xi.T)
        f = np.array(f).T
        x = x + f * dt
        if dynamics.nw:
            G = np.array(G).reshape(dynamics.nx, dynamics.nw, n, order="F")  # column c is trial c's vec(G)
            dW = rng.standard_normal((n, dynamics.nw)) * np.sqrt(dt)
            x = x + np.einsum("iwn,nw->ni", G, dW)
    return _summarise(t, states, dynamics.nx, xi, seed, dt, solution.m)
