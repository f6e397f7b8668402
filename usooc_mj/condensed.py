"""Problem 1 with its covariance condensed out of the NLP: the means and commands are Ipopt's
variables, P and D are computed from them.

`transcription.transcribe` holds vech P and vec D at every node, n(n+1)/2 + n·p variables for n
states, whose defects' Jacobian is dense in them: Ipopt's factorisation grows like n⁶. Here a node
holds z_k = (m_k, u_k) only, and the moments follow from the trajectory by the same Gillis–Diehl
trapezoid, solved for the end of each interval (`moments.covariance_step`):

    S_{k+1} = E_{k+1}⁻¹ (F_k S_k F_kᵀ + h/2 (Ḡ_kḠ_kᵀ + Ḡ_{k+1}Ḡ_{k+1}ᵀ)) E_{k+1}⁻ᵀ,   S_0 = [[P0, 0], [0, Σ]],

which is the direct transcription's covariance defect set to 0 (so both NLPs have the same
feasible set and the same optimum), O((n + p)³) per interval. The cost (Eq. 7, `_node_cost` at each
node's (m_k, P_k, D_k, u_k)) is one CasADi MX function of all nodes' z and parameters, and its
gradient comes by reverse-mode differentiation through the recursion: the adjoint Lyapunov
recursion, O((n + p)³) per interval too. The constraints are the means' trapezoidal defects and
the terminal means alone, sparse as the mean's, so Ipopt's linear algebra grows like (n + nu)³ per
node. The cost couples every node to the ones before it, so its exact Hessian is dense. Ipopt gets
either ("taylor", the default) the Lagrangian's Hessian in the means and commands that the direct
transcription would have with the adjoint in its covariance defects' multipliers' place — block
banded like the mean's, exact but for the curvature that reaches the cost through P
(`FrozenCurvature`) — or ("lbfgs") none, building its limited-memory quasi-Newton one. Either way
the gradient is exact, so a converged solve is a KKT point of Problem 1; the Hessian only steers.
Measured (docs/solver.md, "Condensed covariance"): the arm at α = 0.2061 in 52 iterations to the
direct transcription's 93, the same cost to 10 digits; the tendon reach in 40 to its 281.

It takes what Problem 1's moments at the mean take: no feedback, no chance constraints or sd
bounds (each would put all of P back into the constraints), and no backend whose moments are taken
over the spread or bounded by it (`dynamics.pulsed.PulsedMuscles`): ValueError names which.
"""

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import moments
from .dynamics import check_hessian
from .dynamics.callbacks import CollocationNLP, _Scatter, _sx_nonzeros
from .problem import Problem
from .transcription import _Collocated, _bounds, _node_cost, _node_size, _slices, node_slices, quadrature_weights

HESSIANS = ("taylor", "lbfgs")  # what Ipopt can be given on this transcription (module docstring)


class CondensedNLP(CollocationNLP):
    """A `CollocationNLP` over nodes z_k = (m_k, u_k) whose defects and terminal rows are its own and
    whose cost is `cost(Z, P)`, an MX function of every node's z (n, K) and parameters (npar, K), with
    its gradient `gradient(Z, P)` (n, K); `moments(Z, P)` gives the moments the cost is taken over
    ((nx² + nx·p, K): vec P_k, then vec D_k, at every node), nx the number of states."""

    def __init__(self, interval, terminal, parameters, weights, cost, gradient, moments_of, nx, frozen=None):
        z, p = ca.SX.sym("z", interval.size1_in(0)), ca.SX.sym("p", interval.size1_in(2))
        q, e = ca.SX.sym("q"), ca.SX.sym("e")
        no_cost = ca.Function("no_node_cost", [z, p, q, e], [ca.SX(0)])
        super().__init__(interval, no_cost, terminal, parameters, weights)
        self._cost, self._grad, self.moments_of, self.nx, self.frozen = cost, gradient, moments_of, nx, frozen
        if frozen is not None:  # Ipopt's Hessian: the mean defects' (the base's) and the frozen curvature's
            self._frozen_scatter = _Scatter((self.n_var, self.n_var), frozen.rows, frozen.cols)
            self.hessian = _Scatter((self.n_var, self.n_var), [self.hessian.rows, self._frozen_scatter.rows],
                                    [self.hessian.cols, self._frozen_scatter.cols])

    def objective(self, w):
        return self._memo("f", w, False, lambda Z, P: float(self._cost(Z, P)))

    def gradient(self, w):
        return self._memo("grad_f", w, True, lambda Z, P: self._grad(Z, P).full().ravel(order="F"))

    def lagrangian_hessian(self, w, sigma, lam, scale=None, weights=(1.0, 0.0)):
        """The mean defects' part of the Lagrangian's Hessian (`CollocationNLP`'s, its node cost 0) plus
        σ times the cost's frozen curvature (`FrozenCurvature`): upper triangle, scaled as the base's."""
        if self.frozen is None:
            raise ValueError("the condensed NLP was transcribed for L-BFGS: it has no Hessian")
        scale = np.ones(self.n_var) if scale is None else scale
        base = super().lagrangian_hessian(w, sigma, lam, scale, weights)
        Z, P, _ = self._point(w, True)
        start = time.perf_counter()
        local = self.frozen.local(Z, P, sigma)
        frozen = self._frozen_scatter.assemble(local, scale, scale)
        self.timings.assembly += time.perf_counter() - start
        return ca.project(base + frozen, self.hessian.sparsity)

    def node_moments(self, w):
        """(P (K, nx, nx), D (K, nx, p)) at w, from the parameters Ipopt's last evaluation there used."""
        Z, P, _ = self._point(np.asarray(w, float), False)
        S = self.moments_of(Z, P).full()
        nx = self.nx
        P = S[:nx * nx].T.reshape(-1, nx, nx, order="F")
        return P, S[nx * nx:].T.reshape(len(P), nx, -1, order="F")


class FrozenCurvature:
    """The condensed cost's curvature with the covariance's adjoint held fixed: per interval the Hessian
    in (z_k, z_{k+1}) of ℓ = ⟨μ_{k+1}, S_{k+1}(S_k, z_k, z_{k+1})⟩ (`moments.covariance_step`, S_k held),
    μ_{k+1} = ∂cost/∂S_{k+1} the adjoint, and per node the Hessian in z_k of its cost at S_k held
    — the direct transcription's Lagrangian Hessian in the means and commands, the adjoint in the
    covariance defects' multipliers' place. What it leaves out is the curvature that reaches the cost
    through P (the cross terms (∂S/∂z)ᵀ ∂²L/∂S∂z, dense over the nodes).

    ℓ is taken in closed form, in the augmented matrices of `moments.covariance_step` (c = h/2,
    F = I + c Ā₀, M = (I − c Ā₁)⁻¹, R = F S Fᵀ + c (Ḡ₀Ḡ₀ᵀ + Ḡ₁Ḡ₁ᵀ), X = M R Mᵀ = S₁, W the adjoint
    as a symmetric matrix, Λ = Mᵀ W M): ℓ = ⟨W, X⟩ = ⟨Λ, R⟩, and for directions a, b of (z_k, z_{k+1})
    with K_a = c M ∂Ā₁/∂a (0 for a in z_k: those move no M) and R_a = ∂R/∂a,

        ∂²ℓ/∂a∂b = 2(⟨K_aᵀ W X, K_b⟩ + ⟨K_bᵀ W X, K_a⟩ + ⟨W K_a X, K_b⟩
                   + ⟨Mᵀ W K_a M, R_b⟩ + ⟨Mᵀ W K_b M, R_a⟩) + ⟨Λ, ∂²R/∂a∂b⟩ + ⟨∂ℓ/∂θ, ∂²θ/∂a∂b⟩,

    θ = (A, C, G) of each node (the last term: what the model's own curvature adds, by CasADi). Every
    term is a Frobenius product of stacks over the directions, so an interval costs
    O(n_z (n + p)³ + n_z² (n + p)²) in dense products (n_z a node's variables), 2.6× faster than
    CasADi's per-direction graph of the same ℓ on the 20-state tendon arm, and equal to it to 1e-14
    (measured when written; tests/test_condensed.py checks it against differences of the gradient
    where it is the whole Hessian).

    rows, cols: each block's upper-triangle entries in the NLP's variables (lists per block);
    local(Z, P, σ): their values at the nodes' variables Z (n, K) and parameters P, one column."""

    def __init__(self, linearisation, node_cost, full_nodes, moments_of, adjoint, n, nx, Sigma, K, Q, E, h):
        npar = linearisation.size1_in(1)
        z, q = ca.SX.sym("z", n), ca.SX.sym("p", npar)
        A, C, G = linearisation(z, q)
        self.nx, self.p, self.nw = nx, C.shape[1], G.shape[1]
        theta = ca.vertcat(ca.vec(A), ca.vec(C), ca.vec(G))
        self._theta = ca.Function("theta", [z, q], [theta, ca.jacobian(theta, z)]).map(K)
        weights = ca.SX.sym("w", theta.shape[0])  # ∂ℓ/∂θ: the model's own curvature, weighted
        self._curve = ca.Function("theta_curvature", [z, q, weights], [ca.hessian(ca.dot(weights, theta), z)[0]]).map(K)
        Sn = ca.SX.sym("S", moments_of.size1_out(0))
        qq, e = ca.SX.sym("q"), ca.SX.sym("e")
        hn, nr, nc = _sx_nonzeros(ca.triu(ca.hessian(node_cost(full_nodes(z, Sn), q, qq, e), z)[0]))
        self._node = ca.Function("frozen_node_hessian", [z, Sn, q, qq, e], [hn]).map(K)
        self._tri = np.triu_indices(2 * n)
        self.rows = [self._tri[0] + k * n for k in range(K - 1)] + [nr + k * n for k in range(K)]
        self.cols = [self._tri[1] + k * n for k in range(K - 1)] + [nc + k * n for k in range(K)]
        self._moments, self._adjoint, self._Q, self._E = moments_of, adjoint, Q, E
        self.n, self.K, self.c, self.Sigma = n, K, h / 2, np.asarray(Sigma, float)

    def _augmented(self, Z, P):
        """(Ā (K, n', n'), Ḡ (K, n', nw), ∂Ā (K, n, n', n'), ∂Ḡ (K, n, n', nw)) at the nodes, n' = nx + p,
        the derivatives' first axis the node's variables."""
        nx, p, nw, n, K = self.nx, self.p, self.nw, self.n, self.K
        theta, J = (a.full() for a in self._theta(Z, P))
        J = J.reshape(-1, K, n).transpose(1, 2, 0)  # (K, n, nθ): node, variable, θ
        cut = np.cumsum([nx * nx, nx * p])

        def blocks(v, lead):  # A, C, G from θ-shaped rows (…, nθ), each vec column-major
            A, C, G = np.split(v, cut, axis=-1)
            return (A.reshape(*lead, nx, nx).swapaxes(-1, -2), C.reshape(*lead, p, nx).swapaxes(-1, -2),
                    G.reshape(*lead, nw, nx).swapaxes(-1, -2))

        out = []
        for lead, v in (((K,), theta.T), ((K, n), J)):
            A, C, G = blocks(v.reshape(*lead, -1), lead)
            Ab = np.zeros(lead + (nx + p, nx + p))
            Ab[..., :nx, :nx], Ab[..., :nx, nx:] = A, C
            Gb = np.zeros(lead + (nx + p, nw))
            Gb[..., :nx, :] = G
            out += [Ab, Gb]
        return out[0], out[1], out[2], out[3]

    def local(self, Z, P, sigma):
        nx, p, n, K, c = self.nx, self.p, self.n, self.K, self.c
        S, mu = self._moments(Z, P).full(), self._adjoint(Z, P).full()
        Ab, Gb, dAb, dGb = self._augmented(Z, P)
        I = np.eye(nx + p)
        blocks, weights = [], np.zeros((K, nx * nx + nx * p + nx * self.nw))

        def ip(U, V):  # ⟨U_a, V_b⟩ for stacks U, V (d, …): (d, d)
            return U.reshape(len(U), -1) @ V.reshape(len(V), -1).T

        for k in range(K - 1):
            Sk = np.zeros((nx + p, nx + p))
            Sk[:nx, :nx] = S[:nx * nx, k].reshape(nx, nx, order="F")
            Sk[:nx, nx:] = S[nx * nx:, k].reshape(nx, p, order="F")
            Sk[nx:, :nx], Sk[nx:, nx:] = Sk[:nx, nx:].T, self.Sigma
            F, M = I + c * Ab[k], np.linalg.inv(I - c * Ab[k + 1])
            R = F @ Sk @ F.T + c * (Gb[k] @ Gb[k].T + Gb[k + 1] @ Gb[k + 1].T)
            X = M @ R @ M.T
            W = np.zeros_like(X)
            WP = mu[:nx * nx, k].reshape(nx, nx, order="F")
            W[:nx, :nx], W[:nx, nx:] = (WP + WP.T) / 2, mu[nx * nx:, k].reshape(nx, p, order="F")
            W = (W + W.T) / 2
            Lam = M.T @ W @ M
            K1 = c * M @ dAb[k + 1]  # K_a for the directions of z_{k+1}; those of z_k move no M
            T0 = dAb[k] @ Sk @ F.T
            G0, G1 = dGb[k] @ Gb[k].T, dGb[k + 1] @ Gb[k + 1].T
            Rst = np.concatenate([c * (T0 + T0.transpose(0, 2, 1)) + c * (G0 + G0.transpose(0, 2, 1)),
                                  c * (G1 + G1.transpose(0, 2, 1))])
            PK = ip(K1.transpose(0, 2, 1) @ (W @ X), K1)
            TR = ip(M.T @ W @ K1 @ M, Rst)  # (z_{k+1}, both nodes)
            H = np.zeros((2 * n, 2 * n))
            H[n:, n:] = 2 * (PK + PK.T + ip(W @ K1 @ X, K1))
            H[n:, :] += 2 * TR
            H[:, n:] += 2 * TR.T
            H[:n, :n] += 2 * c * c * ip(Lam @ dAb[k] @ Sk, dAb[k]) + 2 * c * ip(Lam @ dGb[k], dGb[k])
            H[n:, n:] += 2 * c * ip(Lam @ dGb[k + 1], dGb[k + 1])
            # ∂ℓ/∂θ of both nodes, for their own curvature: ∂ℓ/∂Ā₀ = 2c Λ F S, ∂ℓ/∂Ā₁ = 2c Mᵀ W X, ∂ℓ/∂Ḡ = 2c Λ Ḡ
            for j, dA, dG in ((k, 2 * c * Lam @ F @ Sk, 2 * c * Lam @ Gb[k]),
                              (k + 1, 2 * c * M.T @ W @ X, 2 * c * Lam @ Gb[k + 1])):
                weights[j] += np.concatenate([dA[:nx, :nx].ravel(order="F"), dA[:nx, nx:].ravel(order="F"),
                                              dG[:nx].ravel(order="F")])
            blocks.append(H)
        # the model's own curvature: node j's weighted Hessian, once, in the first interval that holds it
        curve = self._curve(Z, P, ca.DM(weights.T)).full()
        for j in range(K):
            node = curve[:, j * n:(j + 1) * n]
            if j < K - 1:
                blocks[j][:n, :n] += node
            else:
                blocks[j - 1][n:, n:] += node
        local = np.concatenate([H[self._tri] for H in blocks]) if blocks else np.zeros(0)
        node = self._node(Z, ca.DM(S), P, self._Q, self._E).full().ravel(order="F")
        return ca.DM(sigma * np.concatenate([local, node]))


@dataclass
class CondensedTranscription(_Collocated):
    """The condensed NLP of Problem 1 (module docstring); a node's z has the slices m and u.

    p = nxi, or 0 when Σ = 0 (α ∈ {0, 1}), as in `transcription.Transcription`."""

    p: int
    covariance: str = "condensed"

    def pack(self, m, P, D, u, K=None, lift=False):
        """w from trajectories m (K, nx) and u (K, nu); P, D, K and lift are those of
        `Transcription.pack`, which the condensed NLP computes or does not have."""
        return np.concatenate([np.asarray(m, float), np.asarray(u, float)], axis=1).ravel()

    def gains(self, w):
        return None

    def unpack(self, w):
        """(m (K, nx), P (K, nx, nx), D (K, nx, nxi), u (K, nu)) at w, P and D by the recursion."""
        dyn, s = self.problem.dynamics, self.slices
        Z = np.asarray(w, float).reshape(self.problem.N + 1, -1)
        P, Dp = self.nlp.node_moments(w)
        D = np.zeros((len(Z), dyn.nx, dyn.nxi))
        D[:, :, :self.p] = Dp
        return Z[:, s["m"]], P, D, Z[:, s["u"]]


def check_condensable(problem: Problem):
    """ValueError for a problem whose feedback or chance constraints the condensed NLP cannot hold
    (module docstring): before any solve (solver.solve would solve the open loop first)."""
    if problem.feedback is not None:
        raise ValueError("the condensed covariance takes no feedback (the gains' closed loop needs P in the "
                         "constraints); use covariance 'direct'")
    if problem.constraints:
        raise ValueError("the condensed covariance takes no chance constraints or sd bounds (they bound P at "
                         "every node); use covariance 'direct'")


def _refuse(problem: Problem, node_model):
    """ValueError for what the condensed NLP cannot hold (module docstring)."""
    check_condensable(problem)
    dyn = problem.dynamics
    x, u = ca.SX.sym("x", dyn.nx), ca.SX.sym("u", dyn.nu)
    P = ca.SX.sym("P", dyn.nx, dyn.nx)
    if dyn.spread_rows(x, u, P).numel():
        raise ValueError(f"the {dyn.name} backend bounds its commands by the states' spread, which the condensed "
                         "covariance cannot hold in its constraints; use covariance 'direct'")
    lin = node_model.expressions(x, u, ca.SX.sym("p", node_model.size))
    if node_model.over_spread(x, u, P, lin) is not lin:
        raise ValueError(f"the {dyn.name} backend takes its moments over the spread of the states, which the "
                         "condensed covariance cannot hold in its constraints; use covariance 'direct'")


def transcribe_condensed(problem: Problem, hessian=None, probe=None) -> CondensedTranscription:
    """The condensed NLP of `problem` (module docstring). hessian: "taylor" (the default) or
    "lbfgs"; probe: a path (m (K, nx), u (K, nu)) near which the backend's model is detected."""
    dyn = problem.dynamics
    hessian = "taylor" if hessian is None else hessian
    if hessian not in HESSIANS:
        raise ValueError(f"the condensed covariance takes the Hessians {list(HESSIANS)}, not {hessian!r}")
    check_hessian(dyn, hessian)
    nx, nu, N, K = dyn.nx, dyn.nu, problem.N, problem.N + 1
    h, mu, Sigma = problem.T / N, problem.xi.mean, np.asarray(problem.xi.cov, float)
    if mu.shape != (dyn.nxi,):
        raise ValueError(f"ξ has {mu.shape[0]} components but the dynamics expect {dyn.nxi}")
    p = dyn.nxi if np.any(Sigma) else 0
    Sigma = Sigma[:p, :p]
    node_model = dyn.node_model(problem.t, mu, hessian, probe)
    _refuse(problem, node_model)
    s = _slices([("m", nx), ("u", nu)])
    n = _node_size(s)

    z0, z1 = ca.SX.sym("z0", n), ca.SX.sym("z1", n)
    q0, q1 = ca.SX.sym("p0", node_model.size), ca.SX.sym("p1", node_model.size)
    lin0, lin1 = (node_model.expressions(z[s["m"]], z[s["u"]], q) for z, q in ((z0, q0), (z1, q1)))
    interval = ca.Function("mean_defects", [z0, z1, q0, q1],
                           [moments.mean_defect(z0[s["m"]], z1[s["m"]], lin0.f, lin1.f, h)])
    linearisation = ca.Function("linearisation", [z0, q0], [lin0.A, lin0.C[:, :p], lin0.G])

    # one interval of the recursion, on S as (vec P; vec D)
    S0 = ca.MX.sym("S", nx * nx + nx * p)
    y0, y1 = ca.MX.sym("z0", n), ca.MX.sym("z1", n)
    r0, r1 = ca.MX.sym("p0", node_model.size), ca.MX.sym("p1", node_model.size)
    (A0, C0, G0), (A1, C1, G1) = linearisation(y0, r0), linearisation(y1, r1)
    P1, D1 = moments.covariance_step(ca.reshape(S0[:nx * nx], nx, nx), ca.reshape(S0[nx * nx:], nx, p),
                                     A0, C0, G0, A1, C1, G1, ca.DM(Sigma), h)
    step = ca.Function("covariance_step", [S0, y0, y1, r0, r1], [ca.vertcat(ca.vec(P1), ca.vec(D1))])

    # S_k with an added E_k (0 where the NLP evaluates): ∂cost/∂E_k is the adjoint of S_k
    E = ca.MX.sym("E", S0.shape[0])
    shifted = ca.Function("shifted_step", [S0, E, y0, y1, r0, r1], [step(S0, y0, y1, r0, r1) + E])

    Z, Par, Es = ca.MX.sym("Z", n, K), ca.MX.sym("P", node_model.size, K), ca.MX.sym("E", S0.shape[0], N)
    start = ca.DM(np.concatenate([np.asarray(problem.P0, float).ravel(order="F"), np.zeros(nx * p)]))
    S = ca.horzcat(start, shifted.mapaccum("covariance_recursion", N)(start, Es, Z[:, :-1], Z[:, 1:], Par[:, :-1],
                                                                      Par[:, 1:]))

    full = node_slices(nx, p, nu)  # the direct transcription's node, for its cost
    node_cost, _ = _node_cost(problem, full, [(1.0, node_model, full["m"], full["Pv"], full["Dv"])], "direct", p)
    lower = [i + j * nx for j in range(nx) for i in range(j, nx)]  # vech's rows of vec P

    def full_nodes(Zn, Sn):
        return ca.vertcat(Zn[s["m"], :], Sn[lower, :], Sn[nx * nx:, :], Zn[s["u"], :])

    weights = quadrature_weights(problem)
    ends = np.zeros(K)
    ends[-1] = 1.0
    Q, Ee = ca.DM(weights).T, ca.DM(ends).T
    total = ca.sum2(node_cost.map(K)(full_nodes(Z, S), Par, Q, Ee))
    zero = ca.DM.zeros(*Es.shape)

    def at_zero(name, expr):  # a function of (Z, P) alone, E = 0
        return ca.Function(name, [Z, Par], [ca.Function(name + "_shifted", [Z, Par, Es], [expr])(Z, Par, zero)])

    moments_of = at_zero("node_moments", S)
    cost = at_zero("condensed_cost", total)
    gradient = at_zero("condensed_gradient", ca.reshape(ca.gradient(total, Z), n, K))
    curvature = None
    if hessian == "taylor":
        adjoint = at_zero("adjoint", ca.reshape(ca.gradient(total, Es), Es.shape[0], N))
        curvature = FrozenCurvature(linearisation, node_cost, full_nodes, moments_of, adjoint, n, nx, Sigma, K, Q, Ee, h)

    def parameters(Zn, second_order):
        return node_model.parameters(Zn[s["m"]].T, Zn[s["u"]].T, second_order)

    nlp = CondensedNLP(interval, None, parameters, weights, cost, gradient, moments_of, nx, curvature)
    lo, hi = _bounds(problem, s, K, [s["m"]])
    for i, value in problem.terminal_mean.items():
        lo[-1, i] = hi[-1, i] = value
    g = np.zeros(nlp.nd * N)
    return CondensedTranscription(nlp, lo.ravel(), hi.ravel(), g, g, s, problem, p=p)
