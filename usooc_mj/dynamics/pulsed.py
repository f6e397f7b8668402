"""MuJoCo's switching muscles commanded by fast pulses: the relaxed command of `muscle_pulses`.

MuJoCo's <muscle> with tausmooth 0 makes a fast switch between two commands cheaper than a steady
one, so that the effort-optimal command of a model written that way chatters and no collocation solve
of it converges (docs/solver.md, "Why no solve converges on MuJoCo's muscles as written").
`PulsedMuscles(inner)` wraps the `FiniteDifferenceDynamics` of such a model and commands each such
muscle j by the switch itself: a high command for a share duty_j of the time and a low one for the
rest, the limit of a fast train. Its activation follows the mean of MuJoCo's own rates at the two,

    ȧ_j = duty_j ȧ(high_j, a_j) + (1 − duty_j) ȧ(low_j, a_j),

its effort is duty_j high_j² + (1 − duty_j) low_j² (`effort`), and its ctrl noise the mean of the two
phases' variance rates. Each command stays on its own side of u = a by the bounds of its variable
(`commands`), where MuJoCo's rate is smooth, so this problem has the smooth optimum that the written
model lacks. The mechanics do not feel a muscle's ctrl (no actearly), so every row of f but the
pulsed activations' is the inner model's at either command.

The commands sit close to the mean activation (the high one on its bound, within an sd of it, in the
elbow's plans), so a share of the trials lies across the switch, relaxing slowly where the mean
activates or activating fast where it relaxes: their mean activation is not the one that f(m)
carries (the elbow ended 0.52-0.73 predicted sd past its target that way). The mean's defects
therefore take each pulsed activation's rate in expectation over the node's a ~ N(m_a, P_aa) at the
fixed high command (`PulsedNodeModel.mean_drift`, `expected_rate`: statistical linearisation of the
switch, in the mean only; the low phase at the mean, why in MEAN_RATES' comment; A, B, G stay the
Jacobians at the mean). The plan is played on the model as written (`MujocoPlant.replay`) by
`PulsedMuscles.step_commands`: at each MuJoCo step the command of the two whose next expected
activation lies nearer the plan's mean.

A study file's problems are built this way by default where its model has such a muscle
(`[solver] muscle_commands`, usooc_mj.studyfile; `pulsed_problem` from Python).
"""

import dataclasses

import casadi as ca
import mujoco
import numpy as np

from ..problem import Problem
from ..solution import Solution, resample
from . import Linearization

HESSIANS = ("taylor", "lbfgs")
# The effort and the rate are linear in a duty, so on the trapezoid a duty that alternates node by node
# costs and moves what its mean does: a flat direction, along which Ipopt wandered without converging
# (MyoSuite's elbow, N = 20, without noise: 300 iterations at 1e-6, converged in 164 at 1e-3). This
# weight on duty² and on r² (per unit of the muscle's effort weight) makes the steady choice the
# cheaper one; it adds at most 1e-3 per muscle-second to the cost.
DUTY_WEIGHT = 1e-3
# Each command is kept this share of its range off u = a (r ≥ SIDE_MARGIN, s ≤ 1 − SIDE_MARGIN), so that
# no finite-difference stencil around it meets MuJoCo's switch. Without it the commands of the noisy
# elbow sat on the switch, where the ctrl noise has MuJoCo's slower, deactivating gain, and the solve
# did not converge (500 iterations at N = 20).
SIDE_MARGIN = 0.01
# Ipopt's barrier for a problem with pulsed muscles: monotone from μ = 1e-3 (the engine's default is
# the adaptive one; a study's own Ipopt options still override this). Measured on MyoSuite's elbow
# (studies/myo_elbow.toml, N = 50, α = 0, 0.25, 0.5, 0.75, 1, each cold, 2 cores): 133/114/132/232/122
# iterations, 20-39 s, where the adaptive barrier took 244/267/436/232/210 (34-80 s) and the monotone
# one from μ = 1e-2, 139/566/292/126/126; the optima agree to 7e-6 in cost.
# Ipopt's acceptable stop waits 40 iterations at its acceptable level (1e-6), not its default 15: the
# engine counts only Solve_Succeeded, and under the "taylor" Hessian (the curvature of A and G
# dropped) the last approach to tol is linear, the error falling about 0.7× an iteration. At 15 the
# elbow at α = 0.5, N = 25 stopped Solved_To_Acceptable_Level at iteration 216, one short of tol
# (and met tol at 191 on an earlier tree: round-off decides the race). At 40 a tail as slow as 0.89×
# an iteration still goes from 1e-6 to 1e-8, and a solve stuck above tol still stops.
IPOPT_DEFAULTS = {"mu_strategy": "monotone", "mu_init": 1e-3, "acceptable_iter": 40}
# The form of the mean's activation rates where `PulsedMuscles.spread` is on (`expected_rate`), as the
# fingerprint records it: a plan solved under another form is another problem. The low phase keeps
# MuJoCo's rate at the mean: its command sits at the activation's floor (the smallest ctrl) at most
# nodes, where a trial below it is the Gaussian's tail rather than a trial (nothing but the activation
# noise takes one there, and the fast activating rate returns it at once, which the covariance at the
# mean does not see), and there the expectation is a free activation the optimum takes. With both
# phases in expectation the six-muscle reach at α = 0 (studies/six_muscle_reach.toml without
# tausmooth, its noise steps and fallback, 800 iterations) lowered its cost to 0.080 and on, 35 %
# below the plan at the mean, without converging; with the high phase alone it converged in 277
# iterations at cost 0.1275 (0.1238 at the mean), and MyoSuite's elbow in 168-203 at every α, both
# means within 0.25 predicted sd of the replay (docs/solver.md).
MEAN_RATES = "high phase expected over N(m_a, P_aa), time constants to second order; low phase at the mean"


def expected_rate(u, m, var, tau_act, tau_deact):
    """E[ȧ] in 1/s of MuJoCo's muscle with tausmooth 0 at the fixed command u, over its activation
    a ~ N(m, var): ȧ = (u − a) c₊(a) where u > a (activating, c₊ = 1 / (τ_act (0.5 + 1.5 a))) and
    (u − a) c₋(a) where u < a (relaxing, c₋ = (0.5 + 1.5 a) / τ_deact), as mju_muscleDynamics. With
    each c to second order about m and δ = a − m, each side is a cubic in δ, and the Gaussian's
    truncated moments at the switch δ = u − m give its share in closed form: a smooth function of
    (u, m, var) that is MuJoCo's rate itself at var = 0 and carries, for var > 0, the kink of the
    switch (a trial across it moves at the other side's rate) and the curvature of the time
    constants. CasADi expressions or floats (then a CasADi DM); m and u in (0, 1)."""
    s = ca.sqrt(ca.fmax(var, 0.0) + 1e-12)  # an iterate's var < 0 (P held directly) counts as 0
    s2 = s ** 2
    e = u - m
    k = e / s
    below = 0.5 * (1 + ca.erf(k / np.sqrt(2)))  # P(δ < u − m): the share of trials activating
    density = ca.exp(-0.5 * k ** 2) / np.sqrt(2 * np.pi)
    third = s ** 3 * (k ** 2 + 2) * density
    moments = {1: (below, -s * density, s2 * (below - k * density), -third),  # E[δ⁰…δ³; δ < u − m]
               -1: (1 - below, s * density, s2 * (1 - below + k * density), third)}  # E[…; δ > u − m]
    speed = 0.5 + 1.5 * m
    slopes = {1: (1 / (tau_act * speed), -1.5 / (tau_act * speed ** 2), 4.5 / (tau_act * speed ** 3)),
              -1: (speed / tau_deact, 1.5 / tau_deact, 0.0)}  # (c, c', c'') of each side at m
    total = 0
    for side, (c, dc, ddc) in slopes.items():  # ȧ = (e − δ)(c + c' δ + c'' δ²/2)
        M0, M1, M2, M3 = moments[side]
        total = total + e * c * M0 + (e * dc - c) * M1 + (e * ddc / 2 - dc) * M2 - ddc / 2 * M3
    return total


def spread_bias(u, m, var, tau_act, tau_deact):
    """E[ȧ] − ȧ(u, m) in 1/s: what the spread var of the activation adds to MuJoCo's mean rate at the
    command u (`expected_rate` at var less its value at var = 0, which is MuJoCo's rate)."""
    bias = expected_rate(u, m, var, tau_act, tau_deact) - expected_rate(u, m, 0.0, tau_act, tau_deact)
    return float(bias) if isinstance(bias, ca.DM) else bias


class PulsedMuscles:
    """The dynamics of `inner` (a FiniteDifferenceDynamics) with its tausmooth-0 muscles commanded by
    pulses (module docstring). Its controls u' (nu + 2·ns): the inner model's, where a pulsed muscle's
    entry is r; then s for each pulsed muscle; then its duty. spread: the mean's activation rates in
    expectation over the node's spread (the default), or False for f(m) of Problem 1 (what the plans
    were before; `benchmarks/pulsed_mean_offset.py` sets the two side by side). ValueError for a
    model without such a muscle, or with one whose force feels its ctrl (actearly)."""

    def __init__(self, inner, spread: bool = True):
        self.inner, self.spread = inner, spread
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
        self.ctrl_lo[self.pulsed], self.ctrl_hi[self.pulsed] = SIDE_MARGIN, 1.0
        self.ctrl_hi[n:n + ns] = 1.0 - SIDE_MARGIN
        self.act_rows = inner.system.act_index[self.pulsed]
        self.smallest = inner.ctrl_lo[self.pulsed]
        self.hessians = HESSIANS
        self.ipopt_defaults = IPOPT_DEFAULTS

    def __getattr__(self, name):  # the rest (sizes, names, system, noise, tolerance): the inner model's
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def with_noise_scaled(self, factor: float) -> "PulsedMuscles":
        return PulsedMuscles(self.inner.with_noise_scaled(factor), self.spread)

    def commands(self, x, u):
        """(high, low, duty): the inner model's controls at the high and at the low commands (…, nu)
        and the duties (…, ns) of u' at the mean state x. A pulsed muscle's high command is
        a + (1 − a) r and its low one c + (a − c) s, c its smallest ctrl, a its mean activation: the
        bounds on r and s keep each on its side of u = a. NumPy arrays (…, nx), (…, nu') or CasADi
        vectors."""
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
        """uᵀRu of the switch: Σ_j R_jj (duty_j high_j² + (1 − duty_j) low_j² + DUTY_WEIGHT (duty_j² + r_j²))
        over the pulsed muscles and R_ii u_i² over the others, R diagonal (nu', nu') of which the first
        nu entries count."""
        high, low, duty = self.commands(x, u)
        which = {j: k for k, j in enumerate(self.pulsed)}
        return sum(R[i, i] * (duty[which[i]] * high[i] ** 2 + (1 - duty[which[i]]) * low[i] ** 2
                              + DUTY_WEIGHT * (duty[which[i]] ** 2 + u[i] ** 2))
                   if i in which else R[i, i] * low[i] ** 2 for i in range(self.n_plain))

    def mix(self, lo: Linearization, hi: Linearization, duty, cat=np) -> Linearization:
        """The Linearization of the switch from the inner model's at the low and at the high commands
        (NumPy arrays with a leading node axis, cat=np, or one node's CasADi expressions, cat=ca): a
        pulsed muscle's activation row of f and A the duty's mean of the two, its ctrl-noise column
        (non-zero in that row alone) √(duty β_high² + (1 − duty) β_low²), the root of the phases' mean
        variance rate; every other entry the low command's. B is left to the caller."""
        rows, columns = self.act_rows, 2 * self.pulsed + 1
        if cat is np:
            f, A, G, d = lo.f.copy(), lo.A.copy(), lo.G.copy(), np.asarray(duty, float)
            f[..., rows] = d * hi.f[..., rows] + (1 - d) * lo.f[..., rows]
            A[..., rows, :] = d[..., None] * hi.A[..., rows, :] + (1 - d[..., None]) * lo.A[..., rows, :]
            G[..., rows, columns] = np.sqrt(d * hi.G[..., rows, columns] ** 2 + (1 - d) * lo.G[..., rows, columns] ** 2)
            return lo._replace(f=f, A=A, G=G)
        f_rows = [lo.f[i] for i in range(lo.f.shape[0])]
        A_rows = [lo.A[i, :] for i in range(lo.A.shape[0])]
        G_rows = [[lo.G[i, c] for c in range(lo.G.shape[1])] for i in range(lo.G.shape[0])]
        for k, (i, c) in enumerate(zip(rows, columns)):
            f_rows[i] = duty[k] * hi.f[i] + (1 - duty[k]) * lo.f[i]
            A_rows[i] = duty[k] * hi.A[i, :] + (1 - duty[k]) * lo.A[i, :]
            G_rows[i][c] = ca.sqrt(duty[k] * hi.G[i, c] ** 2 + (1 - duty[k]) * lo.G[i, c] ** 2)
        return lo._replace(f=ca.vertcat(*f_rows), A=ca.vertcat(*A_rows),
                           G=ca.vertcat(*[ca.horzcat(*row) for row in G_rows]))

    def derivatives(self, t, x, u, xi) -> Linearization:
        """The linearisation at K nodes (as FiniteDifferenceDynamics.derivatives), B = ∂f/∂u' from the
        inner model's B at the two commands: for a pulsed muscle, ∂ȧ/∂r = duty B_high (1 − a),
        ∂ȧ/∂s = (1 − duty) B_low (a − c), ∂ȧ/∂duty = ȧ(high) − ȧ(low)."""
        high, low, duty = self.commands(x, np.asarray(u, float))
        lo, hi = self.inner.derivatives(t, x, low, xi), self.inner.derivatives(t, x, high, xi)
        lin = self.mix(lo, hi, duty)
        n, ns, rows = self.n_plain, len(self.pulsed), self.act_rows
        B = np.zeros(lin.f.shape + (self.nu,))
        B[..., :n] = lo.B
        for k, (j, i) in enumerate(zip(self.pulsed, rows)):
            a, d = np.asarray(x, float)[..., i], duty[..., k]
            B[..., i, j] = d * hi.B[..., i, j] * (1 - a)
            B[..., i, n + k] = (1 - d) * lo.B[..., i, j] * (a - self.smallest[k])
            B[..., i, n + ns + k] = hi.f[..., i] - lo.f[..., i]
        return lin._replace(B=B)

    def node_model(self, t_grid, xi, hessian, probe):
        """`PulsedNodeModel`: the inner model's node models at the probe's low and high commands."""
        X, U = (np.asarray(a, float) for a in probe)
        high, low, _ = self.commands(X, U)
        return PulsedNodeModel(self, self.inner.node_model(t_grid, xi, hessian, (X, low)),
                               self.inner.node_model(t_grid, xi, hessian, (X, high)))

    def step_commands(self, solution: Solution) -> np.ndarray:
        """The plan `solution` of a problem on this model as the inner model's ctrl at every MuJoCo step,
        (steps, nu) on the step grid t_i = i·dt, i < steps = T/dt: for each pulsed muscle the high or
        the low command of the plan (linear between nodes), whichever brings the expected activation
        (from m0, Euler steps of MuJoCo's rate, mju_muscleDynamics, plus in the high phase the
        `spread_bias` of the plan's variance P_aa where the plan's mean defects take it, `spread`)
        nearer the plan's mean activation at the next step; the other controls the plan's, linear
        between nodes. What `MujocoPlant.replay` plays on the model as written
        (montecarlo.replay_mujoco's `commands`)."""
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
        for i in range(steps):
            for k, j in enumerate(self.pulsed):
                prm = model.actuator_dynprm[j, :3]
                up = a[k] + dt * (mujoco.mju_muscleDynamics(high[i, j], a[k], prm)
                                  + spread_bias(high[i, j], a[k], var[i, k], *prm[:2]))
                down = a[k] + dt * mujoco.mju_muscleDynamics(low[i, j], a[k], prm)
                target = m[i + 1, rows[k]]
                train[i, j] = high[i, j] if abs(up - target) < abs(down - target) else low[i, j]
                a[k] = up if train[i, j] == high[i, j] else down
        return train


class PulsedNodeModel:
    """The `NodeModel` of `PulsedMuscles`: the inner node model's parameters at the low and at the high
    commands side by side, and their mixed Linearization (B and Dy by CasADi from it)."""

    third_order = False

    def __init__(self, dyn: PulsedMuscles, lo, hi):
        self.dyn, self.lo, self.hi = dyn, lo, hi
        self.size = lo.size + hi.size

    def parameters(self, x, u, second_order):
        high, low, _ = self.dyn.commands(np.asarray(x, float), np.asarray(u, float))
        return np.concatenate([self.lo.parameters(x, low, second_order), self.hi.parameters(x, high, second_order)],
                              axis=1)

    def third_order_curvature(self, x, u, W):
        raise ValueError("PulsedMuscles gives no exact Hessian: use hessian 'taylor' or 'lbfgs'")

    def expressions(self, x, u, p):
        high, low, duty = self.dyn.commands(x, u)
        lin = self.dyn.mix(self.lo.expressions(x, low, p[:self.lo.size]),
                           self.hi.expressions(x, high, p[self.lo.size:]), duty, ca)
        return lin._replace(B=ca.jacobian(lin.f, u), Dy=ca.jacobian(lin.y, u))

    def mean_drift(self, x, u, P, lin):
        """The mean's drift at one node (CasADi): lin.f (this model's `expressions` at x, u) with each
        pulsed activation's rate in its high phase the expectation over the node's a ~ N(x_a, P_aa)
        at the fixed high command (`spread_bias`, times the duty): MuJoCo's rate at the mean plus
        what the trials above the command (relaxing at the slow rate) and the curvature of the time
        constants add to it. The low phase keeps MuJoCo's rate at the mean (why: MEAN_RATES'
        comment). lin.f itself where the dynamics' `spread` is off."""
        dyn = self.dyn
        if not dyn.spread:
            return lin.f
        high, _, duty = dyn.commands(x, u)
        rates = [lin.f[i] for i in range(lin.f.shape[0])]
        for k, (j, i) in enumerate(zip(dyn.pulsed, dyn.act_rows)):
            tau_act, tau_deact = dyn.inner.system.model.actuator_dynprm[j, :2]
            rates[i] = rates[i] + duty[k] * spread_bias(high[j], x[i], P[i, i], tau_act, tau_deact)
        return ca.vertcat(*rates)


def pulsed_problem(problem: Problem, spread: bool = True) -> Problem:
    """`problem` (on the MuJoCo backend) with its tausmooth-0 muscles commanded by pulses: its dynamics
    wrapped in `PulsedMuscles` and its effort weight R padded with zeros for the added controls
    (`PulsedMuscles.effort` reads the first nu entries). spread: as PulsedMuscles'; off where the
    problem has neither motor noise nor an initial spread, whose P ≡ 0 has none to take (and whose
    iterates' P, off 0, would meet the expectation's √P_aa where its slope is unbounded)."""
    noisy = np.any(problem.P0) or any(vars(problem.dynamics.noise).values())
    dyn = PulsedMuscles(problem.dynamics, spread and bool(noisy))
    R = np.zeros((dyn.nu, dyn.nu))
    R[:dyn.n_plain, :dyn.n_plain] = problem.cost.R
    return dataclasses.replace(problem, dynamics=dyn, cost=dataclasses.replace(problem.cost, R=R))
