"""The arm's deterministic reach in implicit form: a measurement prototype, not a product path.

Van Wouwe et al. (2022, S1 text, "Combination with implicit formulation of system dynamics", Eq.
17-19) make the state derivatives variables ("slack controls") and impose the dynamics as
f_imp(x, u, ẋ) = 0. For the arm, node k holds

    z_k = (q (nq), v (nv), act (na), a (nv), u (nu)),      a = q̈ a variable,

and the constraints are the trapezoidal defects of q (with v), of v (with a) and of act (with the
filter act' = (u − act)/ρ, ρ read from the model's dynprm), and at every node the inverse-dynamics
residual

    r(q, v, act, a) = qfrc_inverse(q, v, a) − qfrc_actuator(q, v, act) − qfrc_field(q, v; ξ) = 0,

qfrc_inverse = M(q) a + qfrc_bias − qfrc_passive − qfrc_constraint (`mujoco.mj_inverse`),
qfrc_actuator from `mj_fwdActuation` at the same state, qfrc_field = J_handᵀ F with the field of
`MjSystem` (F_x = gain·ξ·ẏ_hand, zero at ξ = 0). The cost's output y = p̈_hand is MuJoCo's
framelinacc sensor with qacc = a, which `mj_inverse` computes. Where the residual holds at the
nodes, a_k is the forward dynamics' q̈ there, and the defects are the explicit transcription's.

r and y enter as a second-order Taylor model per node (as the package's node models do:
`usooc_mj/dynamics/taylor.py`), by centred differences of rows of `mj_inverse` over
w = (q, v, act, a) on the pairs that are non-zero (detected once, at the start and at a 1 %
perturbation of it), so Ipopt gets the exact Jacobian and the exact curvature of r and y ("gauss-
newton" in the package's words; nothing is dropped here, the problem having no covariance), or
L-BFGS. The NLP is the package's `CollocationNLP`, and it is solved by the same Ipopt driver
(`solver._run_ipopt`: the same variable scaling, tolerance and options) as the explicit path.

The residual of node 0 is not a row: the state at node 0 is fixed (m0), so a_0 is too, and it is
bounded to the forward dynamics' q̈ at m0 (the same feasible set as the row r(z_0) = 0). Every
other node's residual is a row of the interval that ends there. Only α ∈ {0, 1} without noise
(P ≡ 0): the covariance in implicit form (S1 Eq. 20-25) is not built.
"""

from dataclasses import dataclass

import casadi as ca
import mujoco
import numpy as np

from usooc_mj import mjsystem, profiles
from usooc_mj.dynamics.mujoco_fd import _second_stencil, _stencil
from usooc_mj.dynamics.taylor import CurvaturePattern
from usooc_mj.solver import _run_ipopt, initial_guess
from usooc_mj.transcription import quadrature_weights
from usooc_mj.dynamics.callbacks import CollocationNLP


class InverseDynamics:
    """g(w) = (r (nv), y (ny)) of an `MjSystem` at w = (q, v, act, a), row by row with mj_inverse,
    and its Taylor model (g0, J, H on a pattern) by centred differences (steps as mujoco_fd's)."""

    def __init__(self, system: mjsystem.MjSystem, xi: float, eps=1e-5, eps2=1e-4):
        self.system, self.xi, self.eps, self.eps2 = system, float(xi), eps, eps2
        m = system.model
        self.model, self.data = m, mujoco.MjData(m)
        self.nq, self.nv, self.na = m.nq, m.nv, m.na
        self.nw = m.nq + 2 * m.nv + m.na
        self.ng = m.nv + system.ny
        self.lo = np.concatenate([system.state_lo, np.full(m.nv, -np.inf)])
        self.hi = np.concatenate([system.state_hi, np.full(m.nv, np.inf)])
        self._fields = system._fields  # (ξ index, SiteVelocityField, sensor adr, site, body)
        self._outputs = system._output_adr
        self._jac = np.zeros((3, m.nv))
        self.rows_evaluated = 0

    def evaluate(self, W):
        """g at the rows W (n, nw): (n, ng)."""
        m, d, nq, nv = self.model, self.data, self.nq, self.nv
        out = np.empty((len(W), self.ng))
        for i, w in enumerate(W):
            d.qpos[:], d.qvel[:] = w[:nq], w[nq:nq + nv]
            d.act[:], d.qacc[:] = w[nq + nv:nq + nv + self.na], w[nq + nv + self.na:]
            mujoco.mj_inverse(m, d)
            mujoco.mj_fwdActuation(m, d)
            r = d.qfrc_inverse - d.qfrc_actuator
            for _, field, _, site, _ in self._fields:
                if self.xi:
                    mujoco.mj_jacSite(m, d, self._jac, None, site)
                    force = field.gain * self.xi * (self._jac[field.velocity_axis] @ d.qvel)
                    r = r - self._jac[field.force_axis] * force
            out[i, :nv] = r
            out[i, nv:] = np.concatenate([d.sensordata[adr + np.asarray(axes)] for adr, axes in self._outputs])
        self.rows_evaluated += len(W)
        if not np.all(np.isfinite(out)):
            raise FloatingPointError("mj_inverse returned NaN/Inf")
        return out

    def taylor(self, W, pattern=None):
        """g0 (K, ng), J (K, ng, nw) and, on `pattern`, H (K, pattern.size) at the rows W (K, nw)."""
        K, nw = W.shape
        pts1, h1 = _stencil(W, self.lo, self.hi, self.eps)
        parts = [pts1]
        if pattern is not None and pattern.size:
            pairs, which = pattern.pairs()
            pts2, h2, axis, mixed = _second_stencil(W, self.lo, self.hi, self.eps2, pairs)
            parts.append(pts2)
        pts = np.concatenate(parts, axis=1)
        g = self.evaluate(pts.reshape(-1, nw)).reshape(K, pts.shape[1], self.ng)
        S1 = pts1.shape[1]
        g0 = g[:, 0]
        J = np.swapaxes((g[:, 1:S1:2] - g[:, 2:S1:2]) / (2 * h1[:, :, None]), 1, 2)
        if pattern is None or not pattern.size:
            return g0, J, np.zeros((K, 0 if pattern is None else pattern.size))
        g2 = g[:, S1:]
        gc, n_axis = g2[:, 0], len(axis)
        plus, minus = g2[:, 1:1 + 2 * n_axis:2], g2[:, 2:2 + 2 * n_axis:2]
        at = {a: i for i, a in enumerate(axis)}
        Hpair = np.empty((K, len(pairs), self.ng))
        diag = pairs[:, 0] == pairs[:, 1]
        ia, ib = np.array([at[a] for a in pairs[:, 0]]), np.array([at[b] for b in pairs[:, 1]])
        ha, hb = h2[:, pairs[:, 0]], h2[:, pairs[:, 1]]
        Hpair[:, diag] = (plus[:, ia[diag]] - 2 * gc[:, None] + minus[:, ia[diag]]) / ha[:, diag, None] ** 2
        base = 1 + 2 * n_axis
        pp, mm = g2[:, base::2], g2[:, base + 1::2]
        off = ~diag
        Hpair[:, off] = (pp - plus[:, ia[off]] - plus[:, ib[off]] + 2 * gc[:, None] - minus[:, ia[off]]
                         - minus[:, ib[off]] + mm) / (2 * ha[:, off, None] * hb[:, off, None])
        return g0, J, Hpair[:, which, pattern.out]

    def curvature_pattern(self, W, noise_factor=100.0):
        """The second derivatives of g over w that are non-zero at any row of W (as mujoco_fd's)."""
        a, b = np.triu_indices(self.nw)
        full = CurvaturePattern(np.repeat(np.arange(self.ng), len(a)), np.tile(a, self.ng), np.tile(b, self.ng))
        g0, _, H = self.taylor(W, full)
        h = self.eps2 * np.maximum(1.0, np.abs(W))
        floor = noise_factor * np.finfo(float).eps * np.abs(g0).max(axis=0)[full.out] / (h[:, full.a] * h[:, full.b])
        return full.select(np.any(np.abs(H) > np.maximum(floor, 1e-300), axis=0))


def _expansion(w, p, nw, ng, pattern):
    """g(w) = g0 + J δ + ½ δᵀ H δ, δ = w − w̄, for a CasADi symbol w (nw) and a node's parameters p."""
    wbar, g0 = p[:nw], p[nw:nw + ng]
    J = ca.reshape(p[nw + ng:nw + ng + ng * nw], ng, nw)
    H = p[nw + ng + ng * nw:]
    delta = w - wbar
    quadratic = [ca.SX(0)] * ng
    for e in range(pattern.size):
        i, a, b = int(pattern.out[e]), int(pattern.a[e]), int(pattern.b[e])
        quadratic[i] = quadratic[i] + (0.5 if a == b else 1.0) * H[e] * delta[a] * delta[b]
    return g0 + J @ delta + ca.vertcat(*quadratic)


@dataclass
class ImplicitTranscription:
    """What `solver._run_ipopt` needs (nlp, bounds, named slices), and the unpacking of w."""

    nlp: CollocationNLP
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    slices: dict
    K: int
    a0: np.ndarray

    def pack(self, x, a, u):
        """w from x = (q, v, act) (K, nx), a (K, nv), u (K, nu); a_0 replaced by its fixed value."""
        a = np.array(a, float)
        a[0] = self.a0
        return np.concatenate([x, a, u], axis=1).ravel()

    def unpack(self, w):
        """(x (K, nx), a (K, nv), u (K, nu))."""
        Z = np.asarray(w).reshape(self.K, -1)
        s = self.slices
        return np.concatenate([Z[:, s["q"]], Z[:, s["v"]], Z[:, s["act"]]], axis=1), Z[:, s["a"]], Z[:, s["u"]]


def transcribe_implicit(problem, probe):
    """The implicit NLP of a deterministic arm problem (noise-free, α ∈ {0, 1}); probe = (x (K, nx),
    a (K, nv)) near which the curvature pattern is detected."""
    dyn = problem.dynamics
    alpha = float(problem.xi.alpha)
    if alpha not in (0.0, 1.0) or np.any(problem.P0) or any(vars(dyn.noise).values()):
        raise ValueError("the implicit prototype is deterministic only: noise-free, P0 = 0, α ∈ {0, 1}")
    sys_ = dyn.system
    m = sys_.model
    if not np.all(m.actuator_dyntype == int(mujoco.mjtDyn.mjDYN_FILTER)) or m.na != m.nu:
        raise ValueError("the prototype writes act' = (u − act)/ρ: every actuator needs dyntype 'filter'")
    rho = m.actuator_dynprm[:, 0].copy()
    nq, nv, na, nu = m.nq, m.nv, m.na, m.nu
    model = InverseDynamics(sys_, alpha)
    nw, ng = model.nw, model.ng
    K, h = problem.N + 1, problem.T / problem.N
    names = [("q", nq), ("v", nv), ("act", na), ("a", nv), ("u", nu)]
    s, start = {}, 0
    for name, size in names:
        s[name] = slice(start, start + size)
        start += size
    n = start

    X0, A0 = (np.asarray(v, float) for v in probe)
    W0 = np.concatenate([X0, A0], axis=1)
    rng = np.random.default_rng(0)
    dW = 1e-2 * np.maximum(1.0, np.abs(W0)) * rng.uniform(-1, 1, W0.shape)
    Wp = np.clip(W0 + dW, model.lo + 1e-3, model.hi - 1e-3)
    pattern = model.curvature_pattern(np.concatenate([W0, Wp]))
    npar = nw + ng + ng * nw + pattern.size

    def node_g(z, p):
        w = ca.vertcat(z[s["q"]], z[s["v"]], z[s["act"]], z[s["a"]])
        return _expansion(w, p, nw, ng, pattern)

    z0, z1 = ca.SX.sym("z0", n), ca.SX.sym("z1", n)
    p0, p1 = ca.SX.sym("p0", npar), ca.SX.sym("p1", npar)
    act_dot = lambda z: (z[s["u"]] - z[s["act"]]) / ca.DM(rho)  # noqa: E731
    defects = ca.vertcat(z1[s["q"]] - z0[s["q"]] - h / 2 * (z0[s["v"]] + z1[s["v"]]),
                         z1[s["v"]] - z0[s["v"]] - h / 2 * (z0[s["a"]] + z1[s["a"]]),
                         z1[s["act"]] - z0[s["act"]] - h / 2 * (act_dot(z0) + act_dot(z1)),
                         node_g(z1, p1)[:nv])
    interval = ca.Function("implicit_interval", [z0, z1, p0, p1], [defects])

    cost = problem.cost
    R, Wy = ca.DM(cost.R), ca.DM(cost.Wy)
    z, p, q, e = ca.SX.sym("z", n), ca.SX.sym("p", npar), ca.SX.sym("q"), ca.SX.sym("e")
    y = node_g(z, p)[nv:]
    u = z[s["u"]]
    node_cost = ca.Function("implicit_node_cost", [z, p, q, e], [q * (u.T @ R @ u + y.T @ Wy @ y)])
    # the terminal cost (x_T − r)ᵀ Qf (x_T − r) vanishes: Qf acts on q only, pinned to r's q at T
    qf = np.asarray(cost.Qf)
    if np.any(qf[nq:]) or np.any(qf[:, nq:]):
        raise ValueError("the prototype needs Qf on q only (pinned at T)")

    def parameters(Z, second_order):
        W = np.concatenate([Z[s["q"]], Z[s["v"]], Z[s["act"]], Z[s["a"]]], axis=0).T
        g0, J, H = model.taylor(W, pattern if second_order else None)
        if not second_order:
            H = np.zeros((len(W), pattern.size))
        return np.concatenate([W, g0, np.swapaxes(J, 1, 2).reshape(len(W), -1), H], axis=1)

    nlp = CollocationNLP(interval, node_cost, None, parameters, quadrature_weights(problem))

    lo, hi = np.full((K, n), -np.inf), np.full((K, n), np.inf)
    lo[:, s["u"]], hi[:, s["u"]] = dyn.ctrl_lo, dyn.ctrl_hi
    nx = nq + nv + na
    lo[:, :nx], hi[:, :nx] = dyn.state_lo, dyn.state_hi
    lo[0, :nx] = hi[0, :nx] = problem.m0
    f0, _ = sys_.evaluate(np.zeros(1), np.asarray(problem.m0)[None], np.zeros((1, nu)), np.full((1, 1), alpha))
    a0 = f0[0, nq:nq + nv]
    lo[0, s["a"]] = hi[0, s["a"]] = a0
    for i, value in problem.terminal_mean.items():
        lo[-1, i] = hi[-1, i] = value
    zero = np.zeros(nlp.n_con)
    tr = ImplicitTranscription(nlp, lo.ravel(), hi.ravel(), zero, zero, s, K, a0)
    tr.model, tr.pattern = model, pattern
    return tr


def minimum_jerk_acceleration(t, T, q0, q1):
    """q̈ of `profiles.minimum_jerk` (units of q per s²)."""
    s = np.clip(np.asarray(t, float) / T, 0.0, 1.0)
    return (q1 - q0) / T ** 2 * (60 * s - 180 * s ** 2 + 120 * s ** 3)


def implicit_guess(problem, guess=None):
    """(x (K, nx), a (K, nv), u (K, nu)): with `guess` = (x, u) on the grid (the arm's minimum-jerk
    guess), x and u themselves and a the minimum-jerk q̈; without, the engine's constant-command
    start (`solver.initial_guess`: x integrated under u = 5 %) and a the forward dynamics' q̈ along it."""
    sys_ = problem.dynamics.system
    nq, nv = sys_.nq, sys_.nv
    if guess is not None:
        X, U = (np.asarray(v, float) for v in guess)
        q0, qT = X[0, :nq], np.array([problem.terminal_mean[i] for i in range(nq)])
        A = np.stack([minimum_jerk_acceleration(problem.t, problem.T, a, b) for a, b in zip(q0, qT)], axis=1)
        assert np.allclose(profiles.minimum_jerk(problem.t, problem.T, q0[0], qT[0])[0], X[:, 0])
        return X, A, U
    X, _, _, U = initial_guess(problem)
    xi = np.full((len(X), 1), float(problem.xi.alpha))
    f, _ = sys_.evaluate(problem.t, X, U, xi)
    return X, f[:, nq:nq + nv], U


def solve_implicit(problem, guess=None, hessian="taylor", ipopt=None, max_iter=3000, tol=None):
    """Solve the implicit NLP from `implicit_guess(problem, guess)` with the package's Ipopt driver.
    Returns a dict: status, converged, iterations, cost, seconds (Ipopt's solve, as Solution's
    solve_time_s), x, a, u, and the timing split."""
    X, A, U = implicit_guess(problem, guess)
    tr = transcribe_implicit(problem, (X, A))
    w, cost, status, iterations, converged, elapsed, timing = _run_ipopt(
        tr, tr.pack(X, A, U), problem.dynamics, hessian, max_iter, tol, None, False, ipopt)
    x, a, u = tr.unpack(w)
    return dict(status=status, converged=converged, iterations=iterations, cost=cost, seconds=elapsed,
                x=x, a=a, u=u, timing=timing, pattern_size=tr.pattern.size, rows=tr.model.rows_evaluated)
