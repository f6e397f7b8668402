"""MuJoCo's switching muscles commanded by fast pulses: the relaxed command of `muscle_pulses`.

MuJoCo's <muscle> with tausmooth 0 makes a fast switch between two commands cheaper than a steady
one, so that the effort-optimal command of a model written that way chatters and no collocation solve
of it converges (docs/solver.md, "Why no solve converges on MuJoCo's muscles as written").
`PulsedMuscles(inner)` wraps the `FiniteDifferenceDynamics` of such a model and commands each such
muscle j by the switch itself: a high command for a share duty_j of the time and a low one for the
rest, the limit of a fast train. Its effort is duty_j high_j² + (1 − duty_j) low_j² (`effort`).

The moments see the switch (statistical linearisation). Trials spread about the mean activation,
and a share of them lies across MuJoCo's switch u = a from the mean in either phase: a trial below
a command activates at the fast rate, one above it relaxes at the slow one. So a pulsed activation's
row of the drift f, of A and of the ctrl noise's gain G are the expectations over the node's
a ~ N(m_a, P_aa) of MuJoCo's own rate (mju_muscleDynamics), in both phases, mixed by the duty:

    f_a = Σ_phase w E[ȧ(u_phase, a)],   A_aa = Σ w ∂E[ȧ]/∂m_a  (= E[∂ȧ/∂a], Stein's lemma),
    G_a² = Σ w σ(u_phase)² E[(∂ȧ/∂u)²],   w = duty, 1 − duty,

each in closed form (`phase_moments`: the Gaussian's truncated moments at the switch, the time
constants to second order about m_a), so that these rows need no finite differences: the inner
model is differenced for the mechanics alone, at one command (the mechanics do not feel a muscle's
ctrl without actearly). `PulsedNodeModel.expressions` gives them at P_aa = 0 (MuJoCo's rate at the
mean) and `over_spread` at the node's P_aa, which the transcription's mean and covariance defects
both take. The Gaussian holds only while few trials straddle a command: a command inside the spread
pulls every trial onto it from both sides, at rates 10× apart, which no Gaussian follows, and the NLP
finds cheap optima there whose replay misses (docs/solver.md, "Pulsed muscles: commands off the
spread"). So each command is kept `side_margin` sd of the activation off the mean on its own side, or
at the ctrl's edge where the range leaves no such room (`spread_rows`, path constraints).

The plan is played on the model as written (`MujocoPlant.replay`) by `PulsedMuscles.step_commands`:
at each MuJoCo step the command of the two that keeps the activation nearest the plan's mean, now and
summed over the steps before.
A study file's problems are built this way by default where its model has such a muscle
(`[solver] muscle_commands`, usooc_mj.studyfile; `pulsed_problem` from Python).
"""

import dataclasses

import casadi as ca
import mujoco
import numpy as np

from ..fingerprint import canonical
from ..problem import Problem
from ..solution import Solution, resample
from . import Dynamics, Linearization

HESSIANS = ("taylor", "lbfgs")
# A weight on duty² and r² (per unit of the muscle's effort weight) that makes the steady choice the
# cheaper one along the trapezoid's flat direction of an alternating duty (docs/solver.md, "Pulsed
# muscles"); it adds at most 1e-3 per muscle-second to the cost.
DUTY_WEIGHT = 1e-3
# Each command is kept this many sd of its muscle's activation off the mean on its own side, where the
# ctrlrange leaves room (`PulsedMuscles.spread_rows`), so that few trials straddle MuJoCo's switch and
# the Gaussian over the switch holds (docs/solver.md, "Pulsed muscles: commands off the spread").
SIDE_MARGIN = 3.0
# Ipopt's barrier and acceptable stop for a problem with pulsed muscles (docs/solver.md, "Pulsed
# muscles", for the measurements); a study's own Ipopt options still override these.
IPOPT_DEFAULTS = {"mu_strategy": "monotone", "mu_init": 1e-5, "acceptable_iter": 40}
# The form of the pulsed activations' moments where `PulsedMuscles.spread` is on, as the fingerprint
# records it: a plan solved under another form is another problem.
MEAN_RATES = ("f, A and the ctrl noise's G of each pulsed activation expected over N(m_a, P_aa) in both phases, "
              "time constants to second order; commands side_margin activation sd off the mean")
# How `step_commands` picks the train, as the fingerprint records it: a replay under another rule is
# another replay.
TRAIN = ("the command whose step makes the least (summed offset from the plan's mean activation)² "
         "+ TRAIN_NOW_WEIGHT (its offset now)²")
# The weight of the activation's offset now against its offset summed over the steps so far (which the
# angle integrates) when `step_commands` picks the train (docs/solver.md, "Pulsed muscles: the train").
TRAIN_NOW_WEIGHT = 3.0
# A floor under the activation sd of `spread_rows` (activation), so that each row keeps a gradient in its
# command where the activation sits at its floor with no spread (a squared form has none there).
SD_FLOOR = 1e-6
# A floor under the ctrl noise's variance rate (1/s² per unit ctrl noise), so that its root keeps a
# finite derivative where a muscle's duty and low command both reach 0.
GAIN_FLOOR = 1e-12


def _truncated(u, m, var):
    """(e, {side: (M0, M1, M2, M3)}) for a ~ N(m, var), δ = a − m and the switch at δ = e = u − m:
    E[δ^k; δ < e] (side +1, the activating trials) and E[δ^k; δ > e] (side −1, the relaxing ones)."""
    s = ca.sqrt(ca.fmax(var, 0.0) + 1e-12)  # an iterate's var < 0 (P held directly) counts as 0
    s2 = s ** 2
    e = u - m
    k = e / s
    below = 0.5 * (1 + ca.erf(k / np.sqrt(2)))  # P(δ < u − m): the share of trials activating
    density = ca.exp(-0.5 * k ** 2) / np.sqrt(2 * np.pi)
    third = s ** 3 * (k ** 2 + 2) * density
    return e, {1: (below, -s * density, s2 * (below - k * density), -third),
               -1: (1 - below, s * density, s2 * (1 - below + k * density), third)}


def _time_factors(m, tau_act, tau_deact):
    """{side: (c, c', c'')} at m of MuJoCo's rate factor c(a), ȧ = (u − a) c(a): activating
    c₊ = 1 / (τ_act (0.5 + 1.5 a)), relaxing c₋ = (0.5 + 1.5 a) / τ_deact (mju_muscleDynamics)."""
    speed = 0.5 + 1.5 * m
    return {1: (1 / (tau_act * speed), -1.5 / (tau_act * speed ** 2), 4.5 / (tau_act * speed ** 3)),
            -1: (speed / tau_deact, 1.5 / tau_deact, 0.0)}


def expected_rate(u, m, var, tau_act, tau_deact):
    """E[ȧ] in 1/s of MuJoCo's muscle with tausmooth 0 at the fixed command u, over its activation
    a ~ N(m, var): ȧ = (u − a) c₊(a) where u > a and (u − a) c₋(a) where u < a (`_time_factors`). With
    each c to second order about m each side is a cubic in δ = a − m, and the Gaussian's truncated
    moments at the switch give its share in closed form: a smooth function of (u, m, var) that is
    MuJoCo's rate itself at var = 0. CasADi expressions or floats (then a CasADi DM); m, u in (0, 1)."""
    e, moments = _truncated(u, m, var)
    total = 0
    for side, (c, dc, ddc) in _time_factors(m, tau_act, tau_deact).items():  # (e − δ)(c + c' δ + c'' δ²/2)
        M0, M1, M2, M3 = moments[side]
        total = total + e * c * M0 + (e * dc - c) * M1 + (e * ddc / 2 - dc) * M2 - ddc / 2 * M3
    return total


def expected_gain_squared(u, m, var, tau_act, tau_deact):
    """E[(∂ȧ/∂u)²] in 1/s² at the fixed command u over a ~ N(m, var): ∂ȧ/∂u = c(a) of the trial's side
    of the switch, c² to second order about m (c² + 2 c c' δ + (c'² + c c'') δ²) on each side."""
    _, moments = _truncated(u, m, var)
    total = 0
    for side, (c, dc, ddc) in _time_factors(m, tau_act, tau_deact).items():
        M0, M1, M2, _ = moments[side]
        total = total + c ** 2 * M0 + 2 * c * dc * M1 + (dc ** 2 + c * ddc) * M2
    return total


def phase_moments(tau_act, tau_deact) -> ca.Function:
    """The CasADi Function (u, m, var) → (E[ȧ], ∂E[ȧ]/∂m, E[(∂ȧ/∂u)²]) of one muscle in one phase at
    the fixed command u (`expected_rate`, `expected_gain_squared`); ∂E[ȧ]/∂m is E[∂ȧ/∂a] by Stein's
    lemma, the statistically linearised A. 1/s, 1/s, 1/s²."""
    u, m, var = ca.SX.sym("u"), ca.SX.sym("m"), ca.SX.sym("var")
    rate = expected_rate(u, m, var, tau_act, tau_deact)
    return ca.Function("phase_moments", [u, m, var],
                       [rate, ca.jacobian(rate, m), expected_gain_squared(u, m, var, tau_act, tau_deact)])


class PulsedMuscles(Dynamics):
    """The dynamics of `inner` (a FiniteDifferenceDynamics) with its tausmooth-0 muscles commanded by
    pulses (module docstring). Its controls u' (nu + 2·ns): the inner model's, where a pulsed muscle's
    entry is r; then s for each pulsed muscle; then its duty. spread: the pulsed activations' moments
    over the node's spread (the default), or False: at the mean, Problem 1's f(m), A(m), G(m) (what the
    plans were before; `benchmarks/pulsed_mean_offset.py` sets the two side by side). side_margin,
    duty_weight: SIDE_MARGIN and DUTY_WEIGHT by default. ValueError for a model without such a
    muscle, with one whose force feels its ctrl (actearly), or for a negative margin or weight."""

    def __init__(self, inner, spread: bool = True, side_margin: float = SIDE_MARGIN,
                 duty_weight: float = DUTY_WEIGHT):
        if not side_margin >= 0.0:
            raise ValueError(f"PulsedMuscles: side_margin must be ≥ 0 (activation sd), got {side_margin!r}")
        if not duty_weight >= 0.0:
            raise ValueError(f"PulsedMuscles: duty_weight must be ≥ 0, got {duty_weight!r}")
        self.inner, self.spread = inner, spread
        self.side_margin, self.duty_weight = float(side_margin), float(duty_weight)
        self.pulsed = np.array([j for j in range(inner.nu) if any(inner.kinks[:, 0] == inner.nx + j)], int)
        if not len(self.pulsed):
            raise ValueError("PulsedMuscles: the model has no <muscle> whose tausmooth is 0")
        if inner.system.model.actuator_actearly[self.pulsed].any():
            raise ValueError("PulsedMuscles: a muscle with actearly feels its ctrl in its force, not only its rate")
        n, ns = inner.nu, len(self.pulsed)
        self.n_plain, self.nu = n, n + 2 * ns
        names = [inner.control_names[j] for j in self.pulsed]
        self.control_names = ([f"{name}:above" if j in self.pulsed else name
                               for j, name in enumerate(inner.control_names)]
                              + [f"{name}:below" for name in names] + [f"{name}:duty" for name in names])
        self.ctrl_lo = np.concatenate([inner.ctrl_lo, np.zeros(2 * ns)])
        self.ctrl_hi = np.concatenate([inner.ctrl_hi, np.ones(2 * ns)])
        self.ctrl_lo[self.pulsed], self.ctrl_hi[self.pulsed] = 0.0, 1.0
        self.act_rows = inner.system.act_index[self.pulsed]
        self.smallest = inner.ctrl_lo[self.pulsed]
        self.hessians = HESSIANS
        self.ipopt_defaults = IPOPT_DEFAULTS
        # the mechanics alone are differenced: the pulsed activations' rows are the closed forms'
        self.mechanics = inner.without_switch(self.pulsed)
        self._phases = [phase_moments(*prm) for prm in inner.system.model.actuator_dynprm[self.pulsed, :2]]
        x, u, var = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("var", ns)
        rate, slope, gain = self._activation_moments(x, u, var)
        self._numeric = ca.Function("activation_moments", [x, u, var], [rate, slope, gain, ca.jacobian(rate, u)])

    def __getattr__(self, name):  # the rest (sizes, names, system, noise, tolerance): the inner model's
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def with_noise_scaled(self, factor: float) -> "PulsedMuscles":
        return PulsedMuscles(self.inner.with_noise_scaled(factor), self.spread, self.side_margin, self.duty_weight)

    def describe(self, t) -> dict:
        """The relaxed command's own constants, then the model it commands (usooc_mj.fingerprint)."""
        return {"type": "PulsedMuscles", "duty_weight": self.duty_weight, "side_margin": self.side_margin,
                "mean_rates": MEAN_RATES if self.spread else "at the mean", "train": TRAIN,
                "ipopt_defaults": canonical(self.ipopt_defaults), "pulsed": canonical(self.pulsed),
                "inner": self.inner.describe(t)}

    def commands(self, x, u):
        """(high, low, duty): the inner model's controls at the high and at the low commands (…, nu)
        and the duties (…, ns) of u' at the mean state x. A pulsed muscle's high command is
        a + (1 − a) r and its low one c + (a − c) s, c its smallest ctrl, a its mean activation: r, s
        in [0, 1] keep each on its side of u = a (`spread_rows` keeps them off the spread). NumPy
        arrays (…, nx), (…, nu') or CasADi vectors."""
        n, ns, rows, c = self.n_plain, len(self.pulsed), self.act_rows, self.smallest
        if isinstance(u, np.ndarray):
            a = np.asarray(x, float)[..., rows]
            high, low = u[..., :n].copy(), u[..., :n].copy()
            high[..., self.pulsed] = a + (1 - a) * u[..., self.pulsed]
            low[..., self.pulsed] = c + (a - c) * u[..., n:n + ns]
            return high, low, u[..., n + ns:]
        which = {j: k for k, j in enumerate(self.pulsed)}
        high = ca.vertcat(*[x[rows[which[j]]] + (1 - x[rows[which[j]]]) * u[j] if j in which else u[j]
                            for j in range(n)])
        low = ca.vertcat(*[c[which[j]] + (x[rows[which[j]]] - c[which[j]]) * u[n + which[j]] if j in which else u[j]
                           for j in range(n)])
        return high, low, u[n + ns:]

    def effort(self, x, u, R):
        """uᵀRu of the switch: Σ_j R_jj (duty_j high_j² + (1 − duty_j) low_j² + duty_weight (duty_j² + r_j²))
        over the pulsed muscles and R_ii u_i² over the others, R diagonal (nu', nu') of which the first
        nu entries count."""
        high, low, duty = self.commands(x, u)
        which = {j: k for k, j in enumerate(self.pulsed)}
        return sum(R[i, i] * (duty[which[i]] * high[i] ** 2 + (1 - duty[which[i]]) * low[i] ** 2
                              + self.duty_weight * (duty[which[i]] ** 2 + u[i] ** 2))
                   if i in which else R[i, i] * low[i] ** 2 for i in range(self.n_plain))

    def spread_rows(self, x, u, P):
        """Two rows ≥ 0 per pulsed muscle at a node of mean x, controls u' and covariance P: its high
        command h = a + (1 − a) r at least k = side_margin sd √P_aa above the mean activation a unless
        at the ctrl's top, (1 − a) r ≥ k √P_aa (1 − r), and its low one l = c + (a − c) s as far below
        unless at its bottom c, (a − c)(1 − s) ≥ k √P_aa s (√ of P_aa + SD_FLOOR²). Where the
        activation lies within k sd of the ctrl's top or bottom the command goes there, the train's
        edge. None where `spread` is off (P ≡ 0)."""
        if not self.spread:
            return ca.SX(0, 1)
        n, k, rows = self.n_plain, self.side_margin, []
        for q, (j, i) in enumerate(zip(self.pulsed, self.act_rows)):
            a, r, s, c = x[i], u[j], u[n + q], self.smallest[q]
            sd = ca.sqrt(ca.fmax(P[i, i], 0.0) + SD_FLOOR ** 2)
            rows += [(1 - a) * r - k * sd * (1 - r), (a - c) * (1 - s) - k * sd * s]
        return ca.vertcat(*rows)

    def _activation_moments(self, x, u, var):
        """(rate, slope, gain) (ns each, CasADi) of the pulsed activations at one node of mean x, controls
        u' and activation variances var: f_a = Σ_phase w E[ȧ], A_aa = Σ w ∂E[ȧ]/∂m_a and the ctrl
        noise's G_a = √(Σ w σ(u_phase)² E[(∂ȧ/∂u)²]), w = duty, 1 − duty (module docstring); G_a is 0
        without ctrl noise."""
        high, low, duty = self.commands(x, u)
        noisy = bool(self.noise.ctrl_multiplicative or self.noise.ctrl_additive)
        rate, slope, gain = [], [], []
        for k, (j, i) in enumerate(zip(self.pulsed, self.act_rows)):
            d = duty[k]
            (E_hi, S_hi, Q_hi), (E_lo, S_lo, Q_lo) = (self._phases[k](c[j], x[i], var[k]) for c in (high, low))
            rate.append(d * E_hi + (1 - d) * E_lo)
            slope.append(d * S_hi + (1 - d) * S_lo)
            sigma_hi, sigma_lo = self.noise.control_gains(high[j]), self.noise.control_gains(low[j])
            gain.append(ca.sqrt(d * sigma_hi ** 2 * Q_hi + (1 - d) * sigma_lo ** 2 * Q_lo + GAIN_FLOOR)
                        if noisy else ca.SX(0))
        return ca.vertcat(*rate), ca.vertcat(*slope), ca.vertcat(*gain)

    def switch_rows(self, lin: Linearization, x, u, var) -> Linearization:
        """`lin` (one node's CasADi Linearization of the mechanics, at the low command) with each pulsed
        activation's row of f and A and its ctrl noise's entry of G the moments over a ~ N(x_a, var)
        (`_activation_moments`; var a list, one entry per pulsed muscle), B = ∂f/∂u' and Dy = ∂y/∂u'
        by CasADi."""
        rate, slope, gain = self._activation_moments(x, u, ca.vertcat(*var))
        f_rows = [lin.f[i] for i in range(lin.f.shape[0])]
        A_rows = [lin.A[i, :] for i in range(lin.A.shape[0])]
        G_rows = [[lin.G[i, c] for c in range(lin.G.shape[1])] for i in range(lin.G.shape[0])]
        noisy = bool(self.noise.ctrl_multiplicative or self.noise.ctrl_additive)
        for k, (j, i) in enumerate(zip(self.pulsed, self.act_rows)):
            f_rows[i] = rate[k]
            A_rows[i] = ca.SX.zeros(1, lin.A.shape[1])
            A_rows[i][i] = slope[k]
            if noisy:
                G_rows[i][2 * j + 1] = gain[k]
        f = ca.vertcat(*f_rows)
        return lin._replace(f=f, A=ca.vertcat(*A_rows), B=ca.jacobian(f, u), Dy=ca.jacobian(lin.y, u),
                            G=ca.vertcat(*[ca.horzcat(*row) for row in G_rows]))

    def derivatives(self, t, x, u, xi) -> Linearization:
        """The linearisation at K nodes at the mean (P_aa = 0), as FiniteDifferenceDynamics.derivatives:
        the mechanics by differences at the low command, the pulsed activations' rows of f, A, B and G
        by the closed forms (`_activation_moments`)."""
        x, u = np.asarray(x, float), np.asarray(u, float)
        _, low, _ = self.commands(x, u)
        lin = self.mechanics.derivatives(t, x, low, xi)
        f, A, G = lin.f.copy(), lin.A.copy(), lin.G.copy()
        B = np.zeros(f.shape + (self.nu,))
        B[..., :self.n_plain] = lin.B
        noisy = bool(self.noise.ctrl_multiplicative or self.noise.ctrl_additive)
        for node in range(len(x)):
            rate, slope, gain, B_rows = (np.array(v) for v in self._numeric(x[node], u[node], np.zeros(len(self.pulsed))))
            for k, (j, i) in enumerate(zip(self.pulsed, self.act_rows)):
                f[node, i], A[node, i, :], A[node, i, i] = rate[k, 0], 0.0, slope[k, 0]
                B[node, i, :] = B_rows[k]
                if noisy:
                    G[node, i, 2 * j + 1] = gain[k, 0]
        return lin._replace(f=f, A=A, B=B, G=G)

    def node_model(self, t_grid, xi, hessian, probe):
        """`PulsedNodeModel`: the mechanics' node model at the probe's low commands."""
        X, U = (np.asarray(a, float) for a in probe)
        _, low, _ = self.commands(X, U)
        return PulsedNodeModel(self, self.mechanics.node_model(t_grid, xi, hessian, (X, low),
                                                               closed_form_rows=self.act_rows))

    def step_commands(self, solution: Solution) -> np.ndarray:
        """The plan `solution` of a problem on this model as the inner model's ctrl at every MuJoCo step,
        (steps, nu) on the step grid t_i = i·dt, i < steps = T/dt: for each pulsed muscle the high or
        the low command of the plan (linear between nodes), whichever step leaves the expected
        activation (from m0, Euler steps of MuJoCo's rate, mju_muscleDynamics, plus what the plan's
        variance P_aa adds to it in either phase, `expected_rate`, where its moments take it,
        `spread`) with the least (e + E)² + TRAIN_NOW_WEIGHT e², e its offset from the plan's mean at
        the next step and E the offsets of the steps before summed: a step of the high command moves
        a muscle near its floor by up to 40 % of the gap at MuJoCo's 2 ms, and the nearest step alone
        leaves a ripple whose mean is off the plan's (docs/solver.md, "Pulsed muscles: the train").
        The other controls are the plan's, linear between nodes. What `MujocoPlant.replay` plays on
        the model as written (montecarlo.replay_mujoco's `commands`)."""
        model = self.inner.system.model
        dt = model.opt.timestep
        steps = int(round(solution.t[-1] / dt))
        t = np.arange(steps + 1) * dt
        high, low, _ = self.commands(solution.m, solution.u)
        rows = self.act_rows
        var = solution.P[:, rows, rows] * self.spread
        high, low, m, var = (resample(solution.t, v, t) for v in (high, low, solution.m, var))
        train = low[:-1].copy()
        a = m[0, rows].copy()
        owed = np.zeros(len(rows))  # Σ (a − target) over the steps so far: the activation's impulse off the plan's

        def rate(k, j, c, act, v):
            bias = float(self._phases[k](c, act, v)[0] - self._phases[k](c, act, 0.0)[0]) if v > 0 else 0.0
            return mujoco.mju_muscleDynamics(c, act, model.actuator_dynprm[j, :3]) + bias

        for i in range(steps):
            for k, j in enumerate(self.pulsed):
                up = a[k] + dt * rate(k, j, high[i, j], a[k], var[i, k])
                down = a[k] + dt * rate(k, j, low[i, j], a[k], var[i, k])
                target = m[i + 1, rows[k]]
                miss = [(owed[k] + a_next - target) ** 2 + TRAIN_NOW_WEIGHT * (a_next - target) ** 2
                        for a_next in (up, down)]
                rise = miss[0] < miss[1]
                train[i, j] = high[i, j] if rise else low[i, j]
                a[k] = up if rise else down
                owed[k] += a[k] - target
        return train


class PulsedNodeModel:
    """The `NodeModel` of `PulsedMuscles`: the mechanics' node model (differenced at the low command),
    its pulsed activations' rows the closed forms' (`PulsedMuscles.switch_rows`)."""

    third_order = False

    def __init__(self, dyn: PulsedMuscles, mechanics):
        self.dyn, self.mechanics = dyn, mechanics
        self.size = mechanics.size

    def parameters(self, x, u, second_order):
        _, low, _ = self.dyn.commands(np.asarray(x, float), np.asarray(u, float))
        return self.mechanics.parameters(np.asarray(x, float), low, second_order)

    def third_order_curvature(self, x, u, W):
        raise ValueError("PulsedMuscles gives no exact Hessian: use hessian 'taylor' or 'lbfgs'")

    def expressions(self, x, u, p):
        """The Linearization at the mean (P_aa = 0: MuJoCo's rates at the two commands)."""
        _, low, _ = self.dyn.commands(x, u)
        return self.dyn.switch_rows(self.mechanics.expressions(x, low, p), x, u, [0.0] * len(self.dyn.pulsed))

    def over_spread(self, x, u, P, lin):
        """`lin` with the pulsed activations' rows of f, A, B, G the moments over the node's
        a ~ N(x_a, P_aa) (`PulsedMuscles.switch_rows`), or lin itself where `spread` is off."""
        if not self.dyn.spread:
            return lin
        return self.dyn.switch_rows(lin, x, u, [P[i, i] for i in self.dyn.act_rows])


def pulsed_problem(problem: Problem, spread: bool = True, side_margin: float = SIDE_MARGIN,
                   duty_weight: float = DUTY_WEIGHT) -> Problem:
    """`problem` (on the MuJoCo backend) with its tausmooth-0 muscles commanded by pulses: its dynamics
    wrapped in `PulsedMuscles` (spread, side_margin, duty_weight as its) and its effort weight R
    padded with zeros for the added controls (`PulsedMuscles.effort` reads the first nu entries).
    spread is off where the problem has neither motor noise nor an initial spread, whose P ≡ 0 has
    none to take."""
    noisy = np.any(problem.P0) or any(vars(problem.dynamics.noise).values())
    dyn = PulsedMuscles(problem.dynamics, spread and bool(noisy), side_margin, duty_weight)
    R = np.zeros((dyn.nu, dyn.nu))
    R[:dyn.n_plain, :dyn.n_plain] = problem.cost.R
    return dataclasses.replace(problem, dynamics=dyn, cost=dataclasses.replace(problem.cost, R=R))
