"""Trapezoidal collocation of Problem 1 as a CasADi Opti NLP.

Decision variables at the K = N + 1 nodes t_k = k·h, h = T/N:
    m_k (nx), vech(P_k) (nx(nx+1)/2), vec(D_k) (nx·nxi), u_k (nu).
Constraints: the trapezoidal defects of m (Eq. 3, first line) and the Gillis–Diehl defects of
(P, D) (`moments.covariance_defect`) on every interval, m_0 = m0, P_0 = P0, D_0 = 0, the terminal
means, the ctrlrange bounds on u, the dynamics' state range on m (`state_lo`, `state_hi`: joint
limits, muscle activations in [0, 1]), and diag P_k ≥ 0 when P0 is positive definite. Cost: Eq. 7,
its integral by the same trapezoidal rule.

The last two keep Ipopt's iterates where the model is smooth (a mean across a joint limit breaks
the finite differences) and where P is a covariance: at an infeasible iterate the defects do not
tie P to the dynamics, and a negative variance lowers the cost without bound (seen on the arm and
the inverted pendulum). From a positive definite P0, P stays positive definite along any path, so
the bound on its diagonal is inactive at every solution. From a singular P0 (a deterministic start,
as the comparison with the exact ensemble needs) P can be singular at the solution — P ≡ 0 without
motor noise at α ∈ {0, 1} — and the bound, active and degenerate there, stops Ipopt away from the
optimum (measured on the arm without noise at α = 0: cost 0.0088 with it, 0.0024 without, the
exact ensemble's 0.0024); it is left out.

The dynamics enter through one function of all nodes, (X, U) ↦ (F, A, C, G) at ξ = μ, supplied by
the backend (MuJoCo finite differences in a callback, or CasADi expressions). The per-interval
algebra is one SX function mapped over the N intervals, so the NLP evaluates fast.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import moments
from .problem import Problem


@dataclass
class Transcription:
    """The NLP and handles to its variables: M (nx, K), Pv (nP, K), Dv (nx·p, K), U (nu, K).

    p = nxi, or 0 when Σ = 0 (α ∈ {0, 1}): ξ is then a constant, D ≡ 0 (D(0) = 0, D' = A D) and C
    drops out of Eq. 3, so D is not a variable.
    """

    opti: ca.Opti
    M: ca.MX
    Pv: ca.MX
    Dv: ca.MX
    U: ca.MX
    cost: ca.MX
    p: int


def _node_symbols(nx, p, nw, tag):
    """SX symbols for one node's variables and linearisation (vec layouts as in the NLP)."""
    return {"m": ca.SX.sym(f"m{tag}", nx), "Pv": ca.SX.sym(f"Pv{tag}", nx * (nx + 1) // 2),
            "Dv": ca.SX.sym(f"Dv{tag}", nx * p),
            "f": ca.SX.sym(f"f{tag}", nx), "A": ca.SX.sym(f"A{tag}", nx * nx),
            "C": ca.SX.sym(f"C{tag}", nx * p), "G": ca.SX.sym(f"G{tag}", nx * nw)}


def interval_defects(nx, p, nw, Sigma, h) -> ca.Function:
    """One interval's collocation defects (mean, vech P block, vec D block) as an SX function."""
    s0, s1 = _node_symbols(nx, p, nw, 0), _node_symbols(nx, p, nw, 1)
    mats = []
    for s in (s0, s1):
        mats.append((moments.unvech(s["Pv"], nx), ca.reshape(s["Dv"], nx, p), ca.reshape(s["A"], nx, nx),
                     ca.reshape(s["C"], nx, p), ca.reshape(s["G"], nx, nw)))
    (P0, D0, A0, C0, G0), (P1, D1, A1, C1, G1) = mats
    dm = moments.mean_defect(s0["m"], s1["m"], s0["f"], s1["f"], h)
    dP, dD = moments.covariance_defect(P0, D0, A0, C0, G0, P1, D1, A1, C1, G1, ca.DM(Sigma), h)
    keys = ("m", "Pv", "Dv", "f", "A", "C", "G")
    return ca.Function("interval_defects", [s0[k] for k in keys] + [s1[k] for k in keys],
                       [ca.vertcat(dm, moments.vech(dP), ca.vec(dD))])


def transcribe(problem: Problem) -> Transcription:
    dyn = problem.dynamics
    nx, nu, nw = dyn.nx, dyn.nu, dyn.nw
    N, h, t = problem.N, problem.T / problem.N, problem.t
    K = N + 1
    mu, Sigma = problem.xi.mean, np.asarray(problem.xi.cov, float)
    if mu.shape != (dyn.nxi,):
        raise ValueError(f"ξ has {mu.shape[0]} components but the dynamics expect {dyn.nxi}")
    p = dyn.nxi if np.any(Sigma) else 0

    opti = ca.Opti()
    M = opti.variable(nx, K)
    Pv = opti.variable(nx * (nx + 1) // 2, K)
    Dv = opti.variable(nx * p, K)
    U = opti.variable(nu, K)

    F, A, C, G, Y, Cy = dyn.linearization(t, mu)(M, U)
    node = (M, Pv, Dv, F, A, C[:nx * p, :], G)
    defects = interval_defects(nx, p, nw, Sigma[:p, :p], h).map(N)
    opti.subject_to(ca.vec(defects(*[v[:, :-1] for v in node], *[v[:, 1:] for v in node])) == 0)

    opti.subject_to(M[:, 0] == problem.m0)
    opti.subject_to(Pv[:, 0] == moments.vech(ca.DM(problem.P0)))
    if p:
        opti.subject_to(Dv[:, 0] == 0)
    for i, value in problem.terminal_mean.items():
        opti.subject_to(M[i, K - 1] == value)
    _control_bounds(opti, U, dyn)
    _state_bounds(opti, M, dyn)
    if np.all(np.linalg.eigvalsh(problem.P0) > 0):  # only for a positive definite P0 (module docstring)
        opti.subject_to(ca.vec(Pv[_vech_diagonal(nx), 1:]) >= 0)

    running, terminal = cost_functions(problem)
    cost = terminal(M[:, -1], Pv[:, -1]) + running.map(K)(M, Pv, U, Y, Cy) @ quadrature_weights(problem)
    opti.minimize(cost)
    return Transcription(opti, M, Pv, Dv, U, cost, p)


def _control_bounds(opti, U, dyn):
    lo, hi = dyn.ctrl_lo, dyn.ctrl_hi
    for j in range(dyn.nu):
        if np.isfinite(lo[j]):
            opti.subject_to(U[j, :] >= lo[j])
        if np.isfinite(hi[j]):
            opti.subject_to(U[j, :] <= hi[j])


def _state_bounds(opti, X, dyn):
    """state_lo ≤ X ≤ state_hi row by row, where the bound is finite."""
    for i in range(dyn.nx):
        if np.isfinite(dyn.state_lo[i]):
            opti.subject_to(X[i, :] >= dyn.state_lo[i])
        if np.isfinite(dyn.state_hi[i]):
            opti.subject_to(X[i, :] <= dyn.state_hi[i])


def _vech_diagonal(n):
    """Rows of vech(P) (column-major lower triangle) that hold the diagonal P_ii."""
    return [int(i * n - i * (i - 1) // 2) for i in range(n)]


def quadrature_weights(problem: Problem):
    """Trapezoidal weights of the K nodes: h/2, h, …, h, h/2."""
    h = problem.T / problem.N
    w = np.full(problem.N + 1, h)
    w[[0, -1]] = h / 2
    return w


def cost_functions(problem: Problem):
    """SX functions of one node: running cost ℓ(m, vech P, u, y, vec Cy) and terminal cost
    φ(m, vech P) (Eq. 7, with the outputs' first-order term of QuadraticCost)."""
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
    y, Cyv = ca.SX.sym("y", ny), ca.SX.sym("Cy", ny * nx)
    P, Cy = moments.unvech(Pv, nx), ca.reshape(Cyv, ny, nx)
    ell = (u.T @ R @ u + moments.expected_quadratic(m, P, Q, ca.DM.zeros(nx))
           + moments.expected_quadratic(y, Cy @ P @ Cy.T, Wy, ry))
    running = ca.Function("running_cost", [m, Pv, u, y, Cyv], [ell])
    terminal = ca.Function("terminal_cost", [m, Pv], [moments.expected_quadratic(m, P, Qf, r)])
    return running, terminal


@dataclass
class EnsembleTranscription:
    """The exact ensemble NLP: X[j] (nx, K) is the copy of the system for ξ = xi[j], weight w[j]."""

    opti: ca.Opti
    X: list
    U: ca.MX
    cost: ca.MX
    xi: np.ndarray
    w: np.ndarray


def transcribe_ensemble(problem: Problem) -> EnsembleTranscription:
    """The Remark after Problem 3: for G ≡ 0, a deterministic x0 and a discrete ξ, the expected cost
    is exactly Σ_j w_j J(x_j), x_j the system driven by the common u(t) with ξ = ξ_j.

    Each copy is collocated by the same trapezoidal rule; the terminal constraints act on the mean
    Σ_j w_j x_j(T). Copies of probability 0 are left out.
    """
    dyn = problem.dynamics
    noise = getattr(dyn, "noise", None)
    if noise is not None and any(vars(noise).values()):
        raise ValueError(f"the exact ensemble needs G ≡ 0, but the dynamics have noise {noise}")
    if np.any(np.asarray(problem.P0) != 0):
        raise ValueError("the exact ensemble needs a deterministic initial state (P0 = 0)")
    keep = problem.xi.weights > 0
    xi, w = problem.xi.support[keep], problem.xi.weights[keep]
    nx, nu, N, K = dyn.nx, dyn.nu, problem.N, problem.N + 1
    h, t = problem.T / N, problem.t

    opti = ca.Opti()
    U = opti.variable(nu, K)
    X = [opti.variable(nx, K) for _ in xi]
    m, f, m1, f1 = (ca.SX.sym(n, nx) for n in ("m0", "f0", "m1", "f1"))
    defect = ca.Function("mean_defect", [m, f, m1, f1], [moments.mean_defect(m, m1, f, f1, h)]).map(N)
    Ys = []
    for Xj, xj in zip(X, xi):
        F, Y = dyn.drift_function(t, xj)(Xj, U)
        Ys.append(Y)
        opti.subject_to(ca.vec(defect(Xj[:, :-1], F[:, :-1], Xj[:, 1:], F[:, 1:])) == 0)
        opti.subject_to(Xj[:, 0] == problem.m0)
        _state_bounds(opti, Xj, dyn)
    for i, value in problem.terminal_mean.items():
        opti.subject_to(sum(wj * Xj[i, K - 1] for wj, Xj in zip(w, X)) == value)
    _control_bounds(opti, U, dyn)

    running, terminal = cost_functions(problem)
    zero, zero_Cy = ca.DM.zeros(nx * (nx + 1) // 2, K), ca.DM.zeros(dyn.ny * nx, K)
    q = quadrature_weights(problem)
    cost = sum(wj * (terminal(Xj[:, -1], zero[:, 0]) + running.map(K)(Xj, zero, U, Yj, zero_Cy) @ q)
               for wj, Xj, Yj in zip(w, X, Ys))
    opti.minimize(cost)
    return EnsembleTranscription(opti, X, U, cost, xi, w)
