"""Trapezoidal collocation of Problem 1, and of the mixture (one copy of the moments per value of ξ;
without noise, the exact ensemble), as a `CollocationNLP`; and the stationary problem in the same
machinery.

Node k (t_k = k·h, h = T/N) holds z_k = (m_k (nx), vech P_k (nx(nx+1)/2), vec D_k (nx·p), u_k (nu))
and, when the problem has feedback, vec K_k (nu·ns). On every interval: the trapezoidal defect of m
(Eq. 3, first line) and the Gillis–Diehl defects of (P, D) (`moments.covariance_defect`), of the
closed loop's A, C, G with feedback (`closed_loop_node`); chance constraints are path constraints
at the nodes (`path_constraints`). Bounds: m_0 = m0, P_0 = P0, D_0 = 0, the terminal means, the
ctrlrange bounds on u, the dynamics' state range on m (`state_lo`, `state_hi`: joint limits, muscle
activations in [0, 1]), and diag P_k ≥ 0 when P0 is positive definite. Cost: Eq. 7, its integral
by the same trapezoidal rule.

The last two bounds keep Ipopt's iterates where the model is smooth (a mean across a joint limit
breaks the finite differences) and where P is a covariance: at an infeasible iterate the defects do
not tie P to the dynamics, and a negative variance lowers the cost without bound (seen on the arm
and the inverted pendulum). From a positive definite P0, P stays positive definite along any path,
so the bound on its diagonal is inactive at every solution. From a singular P0 (a deterministic
start, as the comparison with the exact ensemble needs) P can be singular at the solution — P ≡ 0
without motor noise at α ∈ {0, 1} — and the bound, active and degenerate there, stops Ipopt away
from the optimum (docs/solver.md, "Covariance variable"); it is left out.

The dynamics enter through the backend's `NodeModel` at ξ = μ: numbers per node computed outside
CasADi, and the linearisation (f, A, C, G, y, Cy) as CasADi expressions of them
(`dynamics.Linearization`), so that every interval is one SX function of two nodes.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import moments
from .dynamics import GAUSS_NEWTON, check_hessian
from .dynamics.callbacks import CollocationNLP
from .feedback import ChanceConstraint, window_mask
from .problem import Problem, StationaryProblem


@dataclass
class _Collocated:
    """An NLP with its variable and constraint bounds, the named slices of a node's z, and the
    problem it transcribes (kept: the NLP evaluates through its dynamics)."""

    nlp: CollocationNLP
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    slices: dict
    problem: Problem


@dataclass
class Transcription(_Collocated):
    """The NLP of Problem 1; a node's z has the slices m, Pv, Dv, u.

    p = nxi, or 0 when Σ = 0 (α ∈ {0, 1}): ξ is then a constant, D ≡ 0 (D(0) = 0, D' = A D) and C
    drops out of Eq. 3, so D is not a variable. covariance, what Pv and Dv hold (`COVARIANCES`):
    "direct" (vech P, vec D), "cholesky" (vech L with P = L Lᵀ, vec D: P a covariance at every
    iterate, not only where the defects hold) or "joint" (vech L and vec M with P = L Lᵀ + M Mᵀ,
    D = M Σ½ᵀ: the joint covariance of (x, ξ) positive semidefinite at every iterate,
    `moments.joint_moments`). With the problem's `feedback`, a node's z also has the slice
    K = vec K (nu × ns, column by column).
    """

    p: int
    covariance: str = "direct"

    def pack(self, m, P, D, u, K=None, lift=False):
        """w from trajectories m (K, nx), P (K, nx, nx), D (K, nx, ≥p), u (K, nu) and, with feedback,
        the gains K (K, nu, ns) (zero when None). lift: for the joint factors, raise diag L off zero
        (`FACTOR_FLOOR`), for a cold start; a warm start (a solution) is packed as it is."""
        D = np.asarray(D, float)[:, :, :self.p]
        if self.covariance == "joint":
            L, D = (np.stack(a) for a in zip(*(moments.joint_factors(Pk, Dk, self.Sigma) for Pk, Dk in zip(P, D))))
            Pv = _factor_rows(L, P, lift)
        else:
            Pv = _covariance_rows(P, self.covariance)
        Dv = D.reshape(len(D), -1, order="F")
        return np.concatenate([m, Pv, Dv, u, _gain_rows(self.slices, K, len(m))], axis=1).ravel()

    def gains(self, w):
        """The feedback gains K (K, nu, ns) at w, or None without feedback."""
        fb = self.problem.feedback
        if fb is None:
            return None
        Z = np.asarray(w, float).reshape(self.problem.N + 1, -1)
        return Z[:, self.slices["K"]].reshape(len(Z), self.problem.dynamics.nu, fb.ns, order="F")

    def unpack(self, w):
        """(m (K, nx), P (K, nx, nx), D (K, nx, nxi), u (K, nu)) from w."""
        dyn, s = self.problem.dynamics, self.slices
        Z = np.asarray(w, float).reshape(self.problem.N + 1, -1)
        pairs = [node_moments(ca.DM(Pv), ca.DM(Dv), dyn.nx, self.p, self.Sigma, self.covariance)
                 for Pv, Dv in zip(Z[:, s["Pv"]], Z[:, s["Dv"]])]
        P = np.stack([np.array(Pk) for Pk, _ in pairs])
        D = np.zeros((len(Z), dyn.nx, dyn.nxi))
        D[:, :, :self.p] = np.stack([np.array(Dk).reshape(dyn.nx, self.p) for _, Dk in pairs])
        return Z[:, s["m"]], P, D, Z[:, s["u"]]

    @property
    def Sigma(self):
        """Σ (p, p): the covariance of the components of ξ that have one."""
        return np.asarray(self.problem.xi.cov, float)[:self.p, :self.p]


# A cold start's joint factor L has its diagonal at least this fraction of the largest sd of its state over
# the grid, √max_k P_k,ii (after node 0, which the bounds fix): at L = 0, where a start without noise
# leaves it, the defects' derivatives in L vanish (L Lᵀ is quadratic there) and Newton's steps cannot
# leave it (docs/solver.md, "Covariance variable")
FACTOR_FLOOR = 0.3


def _off_zero(L, floor):
    """The factors L (K, n, n) with |L_k,ii| raised to floor_i (n,) where it is smaller, at k ≥ 1."""
    L = np.array(L, float)
    i = np.arange(L.shape[1])
    L[1:, i, i] = np.where(np.abs(L[1:, i, i]) < floor, floor, L[1:, i, i])
    return L


def _slices(sizes):
    out, start = {}, 0
    for name, size in sizes:
        out[name] = slice(start, start + size)
        start += size
    return out


def _node_size(slices):
    """The number of variables of a node: the end of its last slice."""
    return max(sl.stop for sl in slices.values())


# Why transcribe_mixture (and solver.mixture_copies, before anything is solved) refuses a problem
MIXTURE_REFUSES = ("the mixture takes no chance constraints or sd bounds (they would bound the spread of the "
                   "whole, copies and all); use the USOOC transcription")

# What a node's Pv and Dv hold (`Transcription`): P and D themselves, P's Cholesky factor and D, or
# the factors of the joint covariance of (x, ξ)
COVARIANCES = ("direct", "cholesky", "joint")


def node_moments(Pv, Dv, n, p, Sigma, covariance):
    """(P (n, n), D (n, p)) from a node's variables Pv and Dv (`Transcription`): P = unvech Pv and
    D = Dv ("direct"); P = L Lᵀ, L = lower Pv, and D = Dv ("cholesky"); P = L Lᵀ + M Mᵀ and
    D = M Σ½ᵀ, M = Dv as (n, p) ("joint", `moments.joint_moments`). Σ (p, p): ξ's covariance."""
    if covariance not in COVARIANCES:
        raise ValueError(f"unknown covariance variable {covariance!r}; use one of {list(COVARIANCES)}")
    D = ca.reshape(Dv, n, p)
    if covariance == "direct":
        return moments.unvech(Pv, n), D
    L = moments.lower(Pv, n)
    if covariance == "cholesky":
        return L @ L.T, D
    return moments.joint_moments(L, D, ca.DM(Sigma))


def node_slices(nx, p, nu, feedback=None):
    """The named slices of a node's z: m, Pv, Dv, u and, with feedback, K."""
    nK = nu * feedback.ns if feedback is not None else 0
    return _slices([("m", nx), ("Pv", nx * (nx + 1) // 2), ("Dv", nx * p), ("u", nu), ("K", nK)])


def closed_loop_node(lin, z, slices, feedback):
    """(Linearization, K, S, Es) at one node: without feedback the node model's own Linearization
    and K = S = Es = None; with it, A, C, G of the closed loop (`moments.closed_loop`) and the
    outputs' Cy + Dy K S, Ey + Dy K Es, K (nu, ns) from z, and the sensed signals' Jacobians
    S = ∂s/∂x (ns, nx), Es = ∂s/∂ξ (ns, nxi) (rows of I for sensed states, of Cy, Ey for outputs)."""
    if feedback is None:
        return lin, None, None, None
    nx, nu, nxi = lin.A.shape[0], lin.B.shape[1], lin.C.shape[1]
    K = ca.reshape(z[slices["K"]], nu, feedback.ns)
    eye = ca.DM.eye(nx)
    rows_x = [eye[i, :] for i in feedback.states] + [lin.Cy[j, :] for j in feedback.outputs]
    rows_xi = [ca.DM.zeros(1, nxi) for _ in feedback.states] + [lin.Ey[j, :] for j in feedback.outputs]
    S, Es = ca.vertcat(*rows_x), ca.vertcat(*rows_xi)
    A, C, G = moments.closed_loop(lin.A, lin.B, lin.C, lin.G, S, Es, K, ca.DM(moments.lower_factor(feedback.Sigma_s)))
    return lin._replace(A=A, C=C, G=G, Cy=lin.Cy + lin.Dy @ K @ S, Ey=lin.Ey + lin.Dy @ K @ Es), K, S, Es


def copies_closed_loop(models, means, params, weights, z, slices, feedback):
    """[(Linearization, K, S, Es, ū_j)] of each copy j of a node (model, mean slice, parameters,
    weight): the copy's linearisation about its own mean m_j and its own mean command ū_j, closed by
    the feedback (`closed_loop_node`). Without feedback ū_j = u_ff. With it the law
    u = u_ff + K (s(x) − s(m) + w_s) measures the senses against the mean trajectory m = Σ w_j m_j,
    which copy j's mean is not: its mean command is ū_j = u_ff + K (s(m_j) − s(m)), with s(m) the
    sensed states of m and, for sensed outputs, Σ_i w_i (y_i + Cy_i (m − m_i)), each copy's first-order
    prediction at m (exact where y is affine; `usooc_mj.montecarlo` measures y at m itself). One copy
    (Problem 1) has ū = u_ff. Each model's parameters are those of its node at (m_j, u_ff)
    (`transcribe_mixture`), so that at ū_j the copy's f is exact where f is affine in u (filter
    activations, motors) and otherwise the backend's second-order model in u about u_ff."""
    u = z[slices["u"]]
    lins = [model.expressions(z[ms], u, q) for model, ms, q in zip(models, means, params)]
    if feedback is None or len(lins) == 1:
        return [(*closed_loop_node(lin, z, slices, feedback), u) for lin in lins]
    K = ca.reshape(z[slices["K"]], u.shape[0], feedback.ns)
    m = sum(w * z[ms] for w, ms in zip(weights, means))
    sensed = [closed_loop_node(lin, z, slices, feedback)[2] for lin in lins]  # S_j = ∂s/∂x at m_j
    values = [ca.vertcat(z[ms][list(feedback.states)], lin.y[list(feedback.outputs)])
              for lin, ms in zip(lins, means)]
    reference = sum(w * (s_j + S_j @ (m - z[ms])) for w, s_j, S_j, ms in zip(weights, values, sensed, means))
    out = []
    for model, ms, q, s_j in zip(models, means, params, values):
        command = u + K @ (s_j - reference)
        out.append((*closed_loop_node(model.expressions(z[ms], command, q), z, slices, feedback), command))
    return out


def interval_defects(node_model, nx, p, nu, Sigma, h, covariance="direct", feedback=None) -> ca.Function:
    """One interval's defects (mean, vech of the P block, vec of the D block and, for constant
    feedback gains, K₁ − K₀) as an SX function of the two nodes' z and node-model parameters."""
    s = node_slices(nx, p, nu, feedback)
    z0, z1 = ca.SX.sym("z0", _node_size(s)), ca.SX.sym("z1", _node_size(s))
    p0, p1 = ca.SX.sym("p0", node_model.size), ca.SX.sym("p1", node_model.size)
    (P0, D0), (P1, D1) = (node_moments(z[s["Pv"]], z[s["Dv"]], nx, p, Sigma, covariance) for z in (z0, z1))
    lin0, lin1 = (closed_loop_node(node_model.over_spread(z[s["m"]], z[s["u"]], P,
                                                          node_model.expressions(z[s["m"]], z[s["u"]], q)),
                                   z, s, feedback)[0]
                  for z, q, P in ((z0, p0, P0), (z1, p1, P1)))
    dm = moments.mean_defect(z0[s["m"]], z1[s["m"]], lin0.f, lin1.f, h)
    dP, dD = moments.covariance_defect(P0, D0, lin0.A, lin0.C[:, :p], lin0.G, P1, D1, lin1.A, lin1.C[:, :p],
                                       lin1.G, ca.DM(Sigma), h)
    defects = [dm, moments.vech(dP), ca.vec(dD)]
    if feedback is not None and feedback.constant:
        defects.append(z1[s["K"]] - z0[s["K"]])
    return ca.Function("interval_defects", [z0, z1, p0, p1], [ca.vertcat(*defects)])


def cost_terms(problem: Problem, p: int):
    """SX functions of one node: running cost ℓ(m, vech P, vec D, u, y, vec Cy, vec Ey) and terminal
    cost φ(m, vech P) (Eq. 7, with the outputs' first-order term of QuadraticCost). The effort term is
    the backend's `effort(m, u, R)` (Dynamics.effort: uᵀRu, except dynamics.pulsed.PulsedMuscles' switch
    between two commands). The outputs'
    variance is that of y ≈ y(m, μ) + Cy (x − m) + Ey (ξ − μ) over the joint covariance of (x, ξ):
    [Cy Ey] [[P, D], [Dᵀ, Σ]] [Cy Ey]ᵀ, with the first p components of ξ (those with Σ ≠ 0)."""
    dyn = problem.dynamics
    nx, nu, ny = dyn.nx, dyn.nu, dyn.ny
    spec = problem.cost
    R, Qf, r = ca.DM(spec.R), ca.DM(spec.Qf), ca.DM(spec.r)
    Q = ca.DM.zeros(nx, nx) if spec.Q is None else ca.DM(spec.Q)
    Wy = ca.DM.zeros(ny, ny) if spec.Wy is None else ca.DM(spec.Wy)
    ry = ca.DM.zeros(ny) if spec.ry is None else ca.DM(spec.ry)
    if Wy.shape != (ny, ny):
        raise ValueError(f"QuadraticCost.Wy must be {ny}×{ny} for the dynamics' {ny} outputs, got {Wy.shape}")
    m, Pv, u = ca.SX.sym("m", nx), ca.SX.sym("Pv", nx * (nx + 1) // 2), ca.SX.sym("u", nu)
    Dv, y = ca.SX.sym("Dv", nx * p), ca.SX.sym("y", ny)
    Cyv, Eyv = ca.SX.sym("Cy", ny * nx), ca.SX.sym("Ey", ny * dyn.nxi)
    P, D, Sigma = moments.unvech(Pv, nx), ca.reshape(Dv, nx, p), ca.DM(np.asarray(problem.xi.cov, float)[:p, :p])
    Cy, Ey = ca.reshape(Cyv, ny, nx), ca.reshape(Eyv, ny, dyn.nxi)[:, :p]
    V = Cy @ P @ Cy.T + Cy @ D @ Ey.T + Ey @ D.T @ Cy.T + Ey @ Sigma @ Ey.T
    effort = dyn.effort(m, u, R)  # uᵀRu but for PulsedMuscles' relaxed command (Dynamics.effort)
    ell = (effort + moments.expected_quadratic(m, P, Q, ca.DM.zeros(nx))
           + moments.expected_quadratic(y, V, Wy, ry))
    running = ca.Function("running_cost", [m, Pv, Dv, u, y, Cyv, Eyv], [ell])
    terminal = ca.Function("terminal_cost", [m, Pv], [moments.expected_quadratic(m, P, Qf, r)])
    return running, terminal


def quadrature_weights(problem: Problem):
    """Trapezoidal weights of the K nodes: h/2, h, …, h, h/2."""
    h = problem.T / problem.N
    w = np.full(problem.N + 1, h)
    w[[0, -1]] = h / 2
    return w


def _covariance_factors(z, Ps, Ds, nx, p, Sigma, covariance):
    """(Fx, Fs): factors of a node's covariances as SX, P ≈ Fx Fxᵀ (nx × ·) and the joint covariance
    of (x, ξ) S ≈ Fs Fsᵀ ((nx + p) × ·), for the Gauss–Newton Hessian's residuals. Exact for "joint"
    (Fx = [L, M], Fs = [[L, M], [0, Σ½]]); for "cholesky" Fx = L and D is left out of Fs; for
    "direct", and for a copy without a covariance (Ps None), P has no factor and only Σ½ is in Fs."""
    root = ca.DM(moments.lower_factor(Sigma)) if p else ca.DM.zeros(0, 0)
    if Ps is None or covariance == "direct":
        Fx = ca.SX.zeros(nx, 0)
    else:
        Fx = moments.lower(z[Ps], nx)
    if covariance == "joint" and Ps is not None:
        M = ca.reshape(z[Ds], nx, p) if Ds is not None else ca.SX.zeros(nx, p)
        Fx = ca.horzcat(Fx, M)
        Fs = ca.vertcat(Fx, ca.horzcat(ca.SX.zeros(p, nx), root))
    else:
        Fs = ca.diagcat(Fx, root)
    return Fx, Fs


def _node_cost(problem, slices, copies, covariance="direct", p=0):
    """(cost, residual): SX functions (z, p, q, e) of one node. cost ↦ Σ_j w_j (q ℓ_j + e φ_j) over the
    node's copies j, each copy (weight, node model, m slice, Pv slice or None, Dv slice or None); the
    copies' parameters follow each other in p. p: the number of ξ components with a covariance
    (`cost_terms`). Each copy's effort is at its own mean command (`copies_closed_loop`). With the
    problem's feedback, ℓ also holds the feedback's expected effort about each copy's mean,
    tr(R K (Vs + Σ_s) Kᵀ) (`moments.feedback_effort`), and the sensory noise's share of the outputs'
    variance, Dy K Σ_s Kᵀ Dyᵀ. residual ↦ ρ with ‖ρ‖² the same cost as a sum of squares
    where the covariance has factors (`_covariance_factors`), the rest of it left out: every term of
    Eq. 7 is a squared norm, (m − r)ᵀ W (m − r) = ‖W½ᵀ (m − r)‖² and tr(W Fx Fxᵀ) = ‖W½ᵀ Fx‖², so
    2 JρᵀJρ is the cost's Gauss–Newton Hessian (`CollocationNLP`)."""
    dyn, fb = problem.dynamics, problem.feedback
    running, terminal = cost_terms(problem, p)
    Sigma = np.asarray(problem.xi.cov, float)[:p, :p]
    spec = problem.cost
    roots = {name: ca.DM(moments.lower_factor(np.asarray(W, float))).T for name, W in (
        ("R", spec.R), ("Qf", spec.Qf), ("Q", np.zeros((dyn.nx, dyn.nx)) if spec.Q is None else spec.Q),
        ("Wy", np.zeros((dyn.ny, dyn.ny)) if spec.Wy is None else spec.Wy))}  # W½ᵀ: ‖W½ᵀ v‖² = vᵀ W v
    r, ry = ca.DM(spec.r), ca.DM.zeros(dyn.ny) if spec.ry is None else ca.DM(spec.ry)
    z, params = ca.SX.sym("z", _node_size(slices)), ca.SX.sym("p", sum(c[1].size for c in copies))
    q, e = ca.SX.sym("q"), ca.SX.sym("e")
    nP = dyn.nx * (dyn.nx + 1) // 2
    sizes = np.cumsum([0] + [c[1].size for c in copies])
    closed = copies_closed_loop([c[1] for c in copies], [c[2] for c in copies],
                                [params[a:b] for a, b in zip(sizes[:-1], sizes[1:])], [c[0] for c in copies],
                                z, slices, fb)
    total, rho = 0, []
    for (weight, model, ms, Ps, Ds), (lin, K, S, Es, command) in zip(copies, closed):
        Pv, Dv = ca.SX.zeros(nP), ca.SX.zeros(dyn.nx * p)
        if Ps is not None:
            P, D = node_moments(z[Ps], z[Ds] if Ds is not None else Dv, dyn.nx, p, Sigma, covariance)
            Pv, Dv = moments.vech(P), ca.vec(D)
        ell = running(z[ms], Pv, Dv, command, lin.y, ca.vec(lin.Cy), ca.vec(lin.Ey))
        Fx, Fs = _covariance_factors(z, Ps, Ds, dyn.nx, p, Sigma, covariance)
        Cs = ca.horzcat(lin.Cy, lin.Ey[:, :p])  # the outputs' Jacobian in (x, ξ)
        run = [roots["R"] @ command, roots["Q"] @ z[ms], ca.vec(roots["Q"] @ Fx),
               roots["Wy"] @ (lin.y - ry), ca.vec(roots["Wy"] @ Cs @ Fs)]
        if fb is not None:
            P, D = moments.unvech(Pv, dyn.nx), ca.reshape(Dv, dyn.nx, p)
            Vs = moments.joint_variance(S, Es[:, :p], P, D, ca.DM(Sigma))
            ell += moments.feedback_effort(ca.DM(problem.cost.R), K, Vs, ca.DM(fb.Sigma_s))
            Ls = ca.DM(moments.lower_factor(fb.Sigma_s))
            run += [ca.vec(roots["R"] @ K @ ca.horzcat(S, Es[:, :p]) @ Fs), ca.vec(roots["R"] @ K @ Ls)]
            if problem.cost.Wy is not None:
                DyK = lin.Dy @ K
                ell += ca.trace(ca.DM(problem.cost.Wy) @ DyK @ ca.DM(fb.Sigma_s) @ DyK.T)
                run.append(ca.vec(roots["Wy"] @ DyK @ Ls))
        total += weight * (q * ell + e * terminal(z[ms], Pv))
        end = [roots["Qf"] @ (z[ms] - r), ca.vec(roots["Qf"] @ Fx)]
        rho += [np.sqrt(weight) * ca.sqrt(q) * ca.vertcat(*run), np.sqrt(weight) * ca.sqrt(e) * ca.vertcat(*end)]
    return (ca.Function("node_cost", [z, params, q, e], [total]),
            ca.Function("node_residual", [z, params, q, e], [ca.vertcat(*rho)]))


def _quantity_moments(kind, index, z, slices, lin, K, S, Es, P, D, Sigma, Sigma_s):
    """(mean, variance) at one node of a constrained quantity (`feedback.QUANTITIES`): a state, an
    output (first order in (x, ξ), plus the sensory noise that feedback routes into it), or a total
    control u_ff + K (s − s(m) + w_s), whose mean is u_ff."""
    p = D.shape[1]
    if kind == "state":
        return z[slices["m"]][index], P[index, index]
    if kind == "output":
        v = moments.joint_variance(lin.Cy[index, :], lin.Ey[index, :p], P, D, Sigma)
        if K is not None:
            DyK = lin.Dy[index, :] @ K
            v += DyK @ Sigma_s @ DyK.T
        return lin.y[index], v
    mean = z[slices["u"]][index]
    if K is None:
        return mean, ca.SX(0)
    Vs = moments.joint_variance(S, Es[:, :p], P, D, Sigma)
    return mean, (K[index, :] @ (Vs + Sigma_s) @ K[index, :].T)


def path_constraints(problem, node_model, slices, covariance, p):
    """(SX function (z, p) ↦ r, lbr (K, nr), ubr (K, nr)): the problem's chance constraints and sd
    bounds at every node, ±inf outside each one's window (`feedback.ChanceConstraint`, `SdBound`),
    and the rows ≥ 0 where the dynamics' moments hold (`Dynamics.spread_rows`); None when there are
    none."""
    dyn, fb = problem.dynamics, problem.feedback
    z, params = ca.SX.sym("z", _node_size(slices)), ca.SX.sym("p", node_model.size)
    Sigma = np.asarray(problem.xi.cov, float)[:p, :p]
    P, D = node_moments(z[slices["Pv"]], z[slices["Dv"]], dyn.nx, p, Sigma, covariance)
    spread = dyn.spread_rows(z[slices["m"]], z[slices["u"]], P)
    if not problem.constraints and not spread.numel():
        return None
    lin, K, S, Es = closed_loop_node(node_model.expressions(z[slices["m"]], z[slices["u"]], params), z, slices, fb)
    Sigma = ca.DM(Sigma)
    Sigma_s = ca.DM(fb.Sigma_s) if fb is not None else None
    t = problem.t
    free = np.full(len(t), np.inf)
    rows = [spread[i] for i in range(spread.numel())]
    bounds = [(np.zeros(len(t)), free)] * len(rows)  # (lower, upper) per row, each (K,)
    for c in problem.constraints:
        mean, v = _quantity_moments(c.quantity, c.index, z, slices, lin, K, S, Es, P, D, Sigma, Sigma_s)
        off = np.where(window_mask(t, c.t_from, c.t_to), 0.0, np.inf)  # +inf where the row does not apply
        if isinstance(c, ChanceConstraint):
            # q̄ + γ sd ≤ upper as q̄ ≤ upper and γ² v ≤ (upper − q̄)²: the same set, polynomial in (q̄, v),
            # smooth where v = 0 (√v is not); likewise for the lower bound
            for bound, sign in ((c.upper, 1.0), (c.lower, -1.0)):
                if bound is not None:
                    margin = sign * (bound - mean)  # ≥ 0 on the allowed side
                    rows += [margin, c.gamma ** 2 * v - margin ** 2]
                    bounds += [(-off, free), (-free, off)]
        else:
            rows.append(v)
            bounds.append((-free, c.sd_max ** 2 + off))
    function = ca.Function("path_constraints", [z, params], [ca.vertcat(*rows)])
    lower, upper = (np.stack(b, axis=1) for b in zip(*bounds))
    return function, lower, upper


def _bounds(problem, slices, K, mean_slices):
    """lbw, ubw (K, n) with the control bounds and the state range on every mean slice."""
    dyn = problem.dynamics
    n = _node_size(slices)
    lo, hi = np.full((K, n), -np.inf), np.full((K, n), np.inf)
    lo[:, slices["u"]], hi[:, slices["u"]] = dyn.ctrl_lo, dyn.ctrl_hi
    for ms in mean_slices:
        lo[:, ms], hi[:, ms] = dyn.state_lo, dyn.state_hi
        lo[0, ms] = hi[0, ms] = problem.m0
    return lo, hi


def transcribe(problem: Problem, hessian=None, probe=None, covariance="direct") -> Transcription:
    """The USOOC NLP of `problem`. hessian: a mode of `dynamics.HESSIANS` (the backend's default when
    None); probe: a path (m (K, nx), u (K, nu)) near which the backend's model is detected (the
    solver's initial guess); covariance: the variable P is held by, "direct" or "cholesky"
    (`Transcription`). With the problem's feedback, every node also holds the gains K and the
    moments are those of the closed loop (`closed_loop_node`); its chance constraints and sd bounds
    are path constraints (`path_constraints`)."""
    dyn, fb = problem.dynamics, problem.feedback
    hessian = check_hessian(dyn, hessian)
    nx, nu = dyn.nx, dyn.nu
    N, h, t = problem.N, problem.T / problem.N, problem.t
    K = N + 1
    mu, Sigma = problem.xi.mean, np.asarray(problem.xi.cov, float)
    if mu.shape != (dyn.nxi,):
        raise ValueError(f"ξ has {mu.shape[0]} components but the dynamics expect {dyn.nxi}")
    p = dyn.nxi if np.any(Sigma) else 0
    node_model = dyn.node_model(t, mu, hessian, probe)
    if fb is not None and fb.outputs and probe is not None:
        _check_sensed_outputs(dyn, problem, probe)
    s = node_slices(nx, p, nu, fb)

    lo, hi = _bounds(problem, s, K, [s["m"]])
    if covariance not in COVARIANCES:
        raise ValueError(f"unknown covariance variable {covariance!r}; use one of {list(COVARIANCES)}")
    P0 = problem.P0 if covariance == "direct" else moments.lower_factor(problem.P0)  # D(0) = 0: M(0) = 0
    lo[0, s["Pv"]] = hi[0, s["Pv"]] = np.array(moments.vech(ca.DM(P0))).ravel()
    lo[0, s["Dv"]] = hi[0, s["Dv"]] = 0.0
    for i, value in problem.terminal_mean.items():
        lo[-1, i] = hi[-1, i] = value
    if fb is not None and fb.gain_limit is not None:
        lo[:, s["K"]], hi[:, s["K"]] = -fb.gain_limit, fb.gain_limit
    if covariance == "joint" and not np.any(problem.P0) and noise_free(dyn):
        # no noise and a deterministic start: x given ξ is deterministic, L ≡ 0 exactly (and a factor at
        # 0 has a singular Jacobian), so P = M Mᵀ
        lo[:, s["Pv"]] = hi[:, s["Pv"]] = 0.0
    elif np.all(np.linalg.eigvalsh(problem.P0) > 0):  # only for a positive definite P0 (module docstring);
        # for a factor L, diag L ≥ 0 picks one of its sign-flipped copies
        diagonal = s["Pv"].start + np.array(_vech_diagonal(nx))
        lo[1:, diagonal] = np.maximum(lo[1:, diagonal], 0.0)

    def parameters(Z, second_order):
        return node_model.parameters(Z[s["m"]].T, Z[s["u"]].T, second_order)

    path = path_constraints(problem, node_model, s, covariance, p)
    cost, residual = _node_cost(problem, s, [(1.0, node_model, s["m"], s["Pv"], s["Dv"])], covariance, p)
    nlp = CollocationNLP(interval_defects(node_model, nx, p, nu, Sigma[:p, :p], h, covariance, fb), cost,
                         None, parameters, quadrature_weights(problem), path=None if path is None else path[0],
                         curvature=_third_order([node_model], [s["m"]], s["u"]),
                         residual=_if_gauss_newton(hessian, residual))
    lbg, ubg = np.zeros(nlp.nd * N), np.zeros(nlp.nd * N)
    if path is not None:
        lbg, ubg = np.concatenate([lbg, path[1].ravel()]), np.concatenate([ubg, path[2].ravel()])
    return Transcription(nlp, lo.ravel(), hi.ravel(), lbg, ubg, s, problem, p=p, covariance=covariance)


def _if_gauss_newton(hessian, residual):
    """The cost's residual for the NLP where the Hessian mode uses the Gauss–Newton Hessian, else None
    (the Lagrangian's Hessian then has neither its blocks nor their work)."""
    return residual if hessian in GAUSS_NEWTON else None


def _check_sensed_outputs(dyn, problem, probe):
    """Raise ValueError if a sensed output depends on the control at the probe path (an acceleration
    does: feedback of it would be an algebraic loop, u in terms of itself)."""
    m, u = (np.asarray(a, float) for a in probe)
    idx = np.unique(np.linspace(0, len(m) - 1, 3).astype(int))
    lin = dyn.derivatives(problem.t[idx], m[idx], u[idx], np.tile(problem.xi.mean, (len(idx), 1)))
    outputs = list(problem.feedback.outputs)
    Dy = np.abs(lin.Dy[:, outputs, :]).max(axis=(0, 2))
    scale = 1e-6 * max(1.0, float(np.abs(lin.Cy[:, outputs, :]).max()))
    bad = [j for j, d in zip(outputs, Dy) if d > scale]
    if bad:
        raise ValueError(f"feedback senses outputs {bad} that depend on the control directly (∂y/∂u ≠ 0, such as an "
                         "acceleration): the command would be defined in terms of itself; sense positions or velocities")


def transcribe_stationary(problem: StationaryProblem, hessian=None, probe=None) -> Transcription:
    """The NLP of a StationaryProblem in the collocation machinery: two nodes that the defects make
    equal (z₁ = z₀), holding x̄ (slice m), the Cholesky factor of P (slice Pv: P = L Lᵀ is a
    covariance at every iterate, so a solution's Ā is stable), u_ff and K; defects f(x̄, u_ff) = 0
    and vech(Ā P + P Āᵀ + Ḡ Ḡᵀ) = 0 at node 0. The cost and constraints are those of
    `StationaryProblem.as_problem` (weights ½, ½ on equal nodes: the effort per unit time).
    probe: (m (2, nx), u (2, nu)) near which the backend's model is detected."""
    dyn, fb = problem.dynamics, problem.feedback
    hessian = check_hessian(dyn, hessian)
    as_problem = problem.as_problem()
    nx, nu = dyn.nx, dyn.nu
    node_model = dyn.node_model(np.full(2, problem.time), np.zeros(dyn.nxi), hessian, probe)
    s = node_slices(nx, 0, nu, fb)
    z0, z1 = ca.SX.sym("z0", _node_size(s)), ca.SX.sym("z1", _node_size(s))
    p0, p1 = ca.SX.sym("p0", node_model.size), ca.SX.sym("p1", node_model.size)
    lin = closed_loop_node(node_model.expressions(z0[s["m"]], z0[s["u"]], p0), z0, s, fb)[0]
    P, _ = node_moments(z0[s["Pv"]], z0[s["Dv"]], nx, 0, np.zeros((0, 0)), "cholesky")
    lyapunov = lin.A @ P + P @ lin.A.T + lin.G @ lin.G.T
    interval = ca.Function("stationary_defects", [z0, z1, p0, p1], [ca.vertcat(lin.f, moments.vech(lyapunov), z1 - z0)])

    lo, hi = _bounds(as_problem, s, 2, [])
    lo[:, s["m"]], hi[:, s["m"]] = dyn.state_lo, dyn.state_hi
    for i, value in problem.fixed.items():
        lo[:, i] = hi[:, i] = value
    diagonal = s["Pv"].start + np.array(_vech_diagonal(nx))
    lo[:, diagonal] = 0.0  # diag L ≥ 0: one of the factor's sign-flipped copies
    if fb is not None and fb.gain_limit is not None:
        lo[:, s["K"]], hi[:, s["K"]] = -fb.gain_limit, fb.gain_limit

    def parameters(Z, second_order):
        return node_model.parameters(Z[s["m"]].T, Z[s["u"]].T, second_order)

    path = path_constraints(as_problem, node_model, s, "cholesky", 0)
    cost, residual = _node_cost(as_problem, s, [(1.0, node_model, s["m"], s["Pv"], s["Dv"])], "cholesky", 0)
    nlp = CollocationNLP(interval, cost, None, parameters, quadrature_weights(as_problem),
                         path=None if path is None else path[0],
                         curvature=_third_order([node_model], [s["m"]], s["u"]), residual=_if_gauss_newton(hessian, residual))
    lbg, ubg = np.zeros(nlp.nd), np.zeros(nlp.nd)
    if path is not None:
        lbg, ubg = np.concatenate([lbg, path[1].ravel()]), np.concatenate([ubg, path[2].ravel()])
    return Transcription(nlp, lo.ravel(), hi.ravel(), lbg, ubg, s, as_problem, p=0, covariance="cholesky")


def noise_free(dyn):
    """Whether the dynamics have no motor noise (G ≡ 0): no noise model, or one whose every σ is 0."""
    return dyn.noise is None or not any(vars(dyn.noise).values())


def _vech_diagonal(n):
    """Rows of vech(P) (column-major lower triangle) that hold the diagonal P_ii."""
    return [int(i * n - i * (i - 1) // 2) for i in range(n)]


@dataclass
class MixtureTranscription(_Collocated):
    """The mixture NLP: node k holds z_k = (m_1k, Pv_1k, …, m_sk, Pv_sk, u_k, and with feedback the
    shared gains vec K_k), copy j the system for
    ξ = xi[j], of probability w[j], with its own mean m_j and covariance P_j; `means` and
    `covariances` hold each copy's slices in z (a covariance slice is None where P_j ≡ 0: the exact
    ensemble). Pv_j holds vech P_j under covariance "direct", else vech of its lower factor L_j,
    P_j = L_j L_jᵀ (given ξ, x has no cross-covariance with it: the joint factor is L_j alone)."""

    means: list
    covariances: list
    xi: np.ndarray
    w: np.ndarray
    covariance: str = "direct"

    def pack(self, M, P, u, K=None, lift=False):
        """w from the copies' means M (s, K, nx), covariances P (s, K, nx, nx), u (K, nu) and, with
        feedback, the shared gains K (K, nu, ns) (zero when None). lift: as `Transcription.pack`, for
        the joint factors of a cold start."""
        parts = []
        for Mj, Pj, Ps in zip(M, P, self.covariances):
            parts.append(Mj)
            if Ps is not None:
                parts.append(_covariance_rows(Pj, self.covariance, lift))
        return np.concatenate(parts + [u, _gain_rows(self.slices, K, len(u))], axis=1).ravel()

    gains = Transcription.gains

    def unpack(self, w):
        """(M (s, K, nx), P (s, K, nx, nx), u (K, nu)) from w; P_j = 0 where the copies hold none."""
        nx = self.problem.dynamics.nx
        Z = np.asarray(w, float).reshape(self.problem.N + 1, -1)
        P = np.zeros((len(self.means), len(Z), nx, nx))
        for j, Ps in enumerate(self.covariances):
            if Ps is not None:
                P[j] = [np.array(_copy_covariance(ca.DM(v), nx, self.covariance)) for v in Z[:, Ps]]
        return np.stack([Z[:, ms] for ms in self.means]), P, Z[:, self.slices["u"]]


def _gain_rows(slices, K, n):
    """(n, nu·ns): vec of each node's gains K (n, nu, ns), column by column (the node's slice K);
    zeros when K is None (the open loop, or a problem without feedback, whose slice K is empty)."""
    nK = slices["K"].stop - slices["K"].start
    Kv = np.zeros((n, nK)) if K is None else np.asarray(K, float).reshape(n, -1, order="F")
    if Kv.shape != (n, nK):
        raise ValueError(f"feedback gains must be {n} matrices of {nK} entries, got shape {np.shape(K)}")
    return Kv


def _covariance_rows(P, covariance, lift=False):
    """(K, nx(nx+1)/2): vech of each P_k (K, nx, nx) under covariance "direct", else of its lower
    factor (`_factor_rows`, lifted off zero for a "joint" cold start when `lift`)."""
    if covariance == "direct":
        return _vech_rows(P)
    return _factor_rows(np.stack([moments.lower_factor(Pk) for Pk in P]), P, lift and covariance == "joint")


def _factor_rows(L, P, lift):
    """(K, n(n+1)/2): vech of each factor L_k (K, n, n) of P_k, its diagonal raised to `FACTOR_FLOOR`
    of the state's largest sd over the grid where `lift` (`_off_zero`)."""
    if lift:
        sd = np.sqrt(np.clip(np.diagonal(np.asarray(P, float), axis1=1, axis2=2), 0.0, None)).max(axis=0)
        L = _off_zero(L, FACTOR_FLOOR * sd)
    return _vech_rows(L)


def _vech_rows(P):
    """(K, n(n+1)/2): vech of each matrix of P (K, n, n)."""
    return np.stack([np.array(moments.vech(ca.DM(Pk))).ravel() for Pk in P])


def _copy_covariance(Pv, n, covariance):
    """A copy's P (n, n) from its variables Pv: unvech Pv ("direct"), else L Lᵀ with L = lower Pv."""
    form = "direct" if covariance == "direct" else "cholesky"
    return node_moments(Pv, ca.DM.zeros(0), n, 0, np.zeros((0, 0)), form)[0]


def transcribe_mixture(problem: Problem, hessian=None, probe=None, covariance="direct",
                       points=3) -> MixtureTranscription:
    """The mixture NLP (Remark after Problem 3, with internal noise): for the values ξ_j of ξ and their
    probabilities w_j (`quadrature(points)` of ξ's distribution: its support for a discrete ξ, a
    Gauss–Hermite rule for a Gaussian one; values of probability 0 left out), one copy of Problem 1's
    moments per value, each linearised about its own mean with the noise G and ξ fixed at ξ_j:

        m_j' = f(m_j, u, t; ξ_j),   P_j' = A_j P_j + P_j A_jᵀ + G_j G_jᵀ,   m_j(0) = m0, P_j(0) = P0,

    A_j, G_j at (m_j, u, t; ξ_j), driven by the common u (collocated as Problem 1, `interval_defects`
    without D). The expected cost is Σ_j w_j E_j[·] of Eq. 7 exactly for a mixture: every running and
    terminal term, the outputs' variances and accelerations of each copy. The terminal constraints
    act on the mixture's mean Σ_j w_j m_j(T). Without noise and from a deterministic start, P_j ≡ 0
    and the copies hold no covariance: the exact ensemble (for which "taylor" is exact, as its defects
    hold no A). probe: the copies' start (M (s, K, nx), u (K, nu)), near which each copy's model is
    detected. covariance: as `transcribe`'s ("joint" holds P_j's factor, there being no D).
    With the problem's feedback the copies share its gains K (a slice K of every node, as in
    `transcribe`), each copy closed about its own mean and mean command (`copies_closed_loop`).
    Each copy's `Dynamics.spread_rows` at its own mean and covariance are path rows.
    Raises ValueError for chance constraints or sd bounds, which the mixture does not take."""
    dyn, fb = problem.dynamics, problem.feedback
    if problem.constraints:
        raise ValueError(MIXTURE_REFUSES)
    if covariance not in COVARIANCES:
        raise ValueError(f"unknown covariance variable {covariance!r}; use one of {list(COVARIANCES)}")
    hessian = check_hessian(dyn, hessian)
    xi, w = problem.xi.quadrature(points)
    nx, nu, N, K = dyn.nx, dyn.nu, problem.N, problem.N + 1
    h, t = problem.T / N, problem.t
    M0, u0 = probe
    models = [dyn.node_model(t, xj, hessian, (Mj, u0)) for xj, Mj in zip(xi, M0)]
    held = bool(np.any(problem.P0)) or not noise_free(dyn)  # else P_j ≡ 0
    nP = nx * (nx + 1) // 2 if held else 0
    if fb is not None and fb.outputs:
        _check_sensed_outputs(dyn, problem, (M0[0], u0))
    nK = nu * fb.ns if fb is not None else 0
    s = _slices([item for j in range(len(xi)) for item in ((f"m{j}", nx), (f"Pv{j}", nP))]
                + [("u", nu), ("K", nK)])
    means = [s[f"m{j}"] for j in range(len(xi))]
    covariances = [s[f"Pv{j}"] if held else None for j in range(len(xi))]
    copy_cov = "direct" if covariance == "direct" else "cholesky"

    n = _node_size(s)
    z0, z1 = ca.SX.sym("z0", n), ca.SX.sym("z1", n)
    sizes = np.cumsum([0] + [model.size for model in models])
    p0, p1 = ca.SX.sym("p0", sizes[-1]), ca.SX.sym("p1", sizes[-1])
    closed0, closed1 = (copies_closed_loop(models, means, [q[a:b] for a, b in zip(sizes[:-1], sizes[1:])], w, z, s, fb)
                        for z, q in ((z0, p0), (z1, p1)))
    none, empty = ca.DM.zeros(nx, 0), ca.DM.zeros(0, 0)
    defects = []
    for model, ms, Ps, (lin0, *_), (lin1, *_) in zip(models, means, covariances, closed0, closed1):
        if Ps is None:
            defects.append(moments.mean_defect(z0[ms], z1[ms], lin0.f, lin1.f, h))
        else:
            P0, P1 = (_copy_covariance(z[Ps], nx, covariance) for z in (z0, z1))
            lin0, lin1 = (model.over_spread(z[ms], z[s["u"]], P, lin) for z, P, lin in ((z0, P0, lin0), (z1, P1, lin1)))
            defects.append(moments.mean_defect(z0[ms], z1[ms], lin0.f, lin1.f, h))
            dP, _ = moments.covariance_defect(P0, none, lin0.A, lin0.C[:, :0], lin0.G, P1, none, lin1.A,
                                              lin1.C[:, :0], lin1.G, empty, h)
            defects.append(moments.vech(dP))
    if fb is not None and fb.constant:
        defects.append(z1[s["K"]] - z0[s["K"]])
    interval = ca.Function("mixture_defects", [z0, z1, p0, p1], [ca.vertcat(*defects)])

    zT = ca.SX.sym("z", n)
    targets = sorted(problem.terminal_mean)
    terminal = ca.Function("terminal_means", [zT], [ca.vertcat(*[sum(wj * zT[ms][i] for wj, ms in zip(w, means))
                                                                 for i in targets])])
    cost, residual = _node_cost(problem, s, [(wj, model, ms, Ps, None)
                                             for wj, model, ms, Ps in zip(w, models, means, covariances)], copy_cov)

    def parameters(Z, second_order):
        return np.concatenate([model.parameters(Z[ms].T, Z[s["u"]].T, second_order)
                               for model, ms in zip(models, means)], axis=1)

    curvature = _third_order(models, means, s["u"]) if held else None
    spread = ca.vertcat(*[dyn.spread_rows(zT[ms], zT[s["u"]], _copy_covariance(zT[Ps], nx, covariance))
                          for ms, Ps in zip(means, covariances) if Ps is not None])  # each copy's own spread
    path = ca.Function("spread_rows", [zT, ca.SX.sym("p", sizes[-1])], [spread]) if spread.numel() else None
    nlp = CollocationNLP(interval, cost, terminal if targets else None, parameters, quadrature_weights(problem),
                         path=path, curvature=curvature, residual=_if_gauss_newton(hessian, residual))
    lo, hi = _bounds(problem, s, K, means)
    if fb is not None and fb.gain_limit is not None:
        lo[:, s["K"]], hi[:, s["K"]] = -fb.gain_limit, fb.gain_limit
    if held:
        P0 = problem.P0 if covariance == "direct" else moments.lower_factor(problem.P0)
        positive = np.all(np.linalg.eigvalsh(problem.P0) > 0)
        for Ps in covariances:
            lo[0, Ps] = hi[0, Ps] = np.array(moments.vech(ca.DM(P0))).ravel()
            if positive:  # as in `transcribe`
                diagonal = Ps.start + np.array(_vech_diagonal(nx))
                lo[1:, diagonal] = np.maximum(lo[1:, diagonal], 0.0)
    g = np.concatenate([np.zeros(nlp.nd * N), [problem.terminal_mean[i] for i in targets]])
    lbg, ubg = g, g
    if path is not None:  # the path rows sit between the defects and the terminal means
        rows = K * spread.numel()
        lbg, ubg = (np.concatenate([g[:nlp.nd * N], bound, g[nlp.nd * N:]]) for bound in (np.zeros(rows), np.full(rows, np.inf)))
    return MixtureTranscription(nlp, lo.ravel(), hi.ravel(), lbg, ubg, s, problem, means=means,
                                covariances=covariances, xi=xi, w=w, covariance=covariance)


def _third_order(models, means, u):
    """The `CollocationNLP` curvature of node models whose parameters carry curvature of their own
    (`NodeModel.third_order`: MuJoCo's "exact" Hessian), each model in its own mean's slice of a
    node and the shared u, summed where they share it; None when no model carries any."""
    if not any(model.third_order for model in models):
        return None
    nx, nu = means[0].stop - means[0].start, u.stop - u.start
    index = np.concatenate([np.arange(ms.start, ms.stop) for ms in means] + [np.arange(u.start, u.stop)])
    sizes = np.cumsum([0] + [model.size for model in models])

    def curve(Z, W):
        out = np.zeros((Z.shape[1], len(index), len(index)))
        for j, (model, ms) in enumerate(zip(models, means)):
            rows = np.r_[np.arange(j * nx, (j + 1) * nx), len(means) * nx + np.arange(nu)]
            out[:, rows[:, None], rows[None, :]] += model.third_order_curvature(Z[ms].T, Z[u].T, W[:, sizes[j]:sizes[j + 1]])
        return out

    return curve, index
