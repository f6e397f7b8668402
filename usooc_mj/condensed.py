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
node. The cost couples every node to the ones before it, so its Hessian is dense; Ipopt gets
none and builds its limited-memory quasi-Newton one ("lbfgs", the only Hessian of this
transcription).

It takes what Problem 1's moments at the mean take: no feedback, no chance constraints or sd
bounds, and no backend whose moments are taken over the spread or bounded by it
(`dynamics.pulsed.PulsedMuscles`): each would put P back into the constraints. ValueError names
which.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import moments
from .dynamics import check_hessian
from .dynamics.callbacks import CollocationNLP
from .problem import Problem
from .transcription import _Collocated, _bounds, _node_cost, _node_size, _slices, node_slices, quadrature_weights

HESSIANS = ("lbfgs",)  # what Ipopt can be given on this transcription (module docstring)


class CondensedNLP(CollocationNLP):
    """A `CollocationNLP` over nodes z_k = (m_k, u_k) whose defects and terminal rows are its own and
    whose cost is `cost(Z, P)`, an MX function of every node's z (n, K) and parameters (npar, K), with
    its gradient `gradient(Z, P)` (n, K); `moments(Z, P)` gives the moments the cost is taken over
    ((nx² + nx·p, K): vec P_k, then vec D_k, at every node), nx the number of states."""

    def __init__(self, interval, terminal, parameters, weights, cost, gradient, moments_of, nx):
        z, p = ca.SX.sym("z", interval.size1_in(0)), ca.SX.sym("p", interval.size1_in(2))
        q, e = ca.SX.sym("q"), ca.SX.sym("e")
        no_cost = ca.Function("no_node_cost", [z, p, q, e], [ca.SX(0)])
        super().__init__(interval, no_cost, terminal, parameters, weights)
        self._cost, self._grad, self.moments_of, self.nx = cost, gradient, moments_of, nx

    def objective(self, w):
        return self._memo("f", w, False, lambda Z, P: float(self._cost(Z, P)))

    def gradient(self, w):
        return self._memo("grad_f", w, True, lambda Z, P: np.array(self._grad(Z, P)).ravel(order="F"))

    def lagrangian_hessian(self, w, sigma, lam, scale=None, weights=(1.0, 0.0)):
        raise NotImplementedError("the condensed transcription's cost has no Hessian here: solve with hessian='lbfgs'")

    def node_moments(self, w):
        """(P (K, nx, nx), D (K, nx, p)) at w, from the parameters Ipopt's last evaluation there used."""
        Z, P, _ = self._point(np.asarray(w, float), False)
        S = np.array(self.moments_of(Z, P))
        nx = self.nx
        P = S[:nx * nx].T.reshape(-1, nx, nx, order="F")
        return P, S[nx * nx:].T.reshape(len(P), nx, -1, order="F")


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


def _refuse(problem: Problem, node_model):
    """ValueError for what the condensed NLP cannot hold (module docstring)."""
    dyn = problem.dynamics
    if problem.feedback is not None:
        raise ValueError("the condensed covariance takes no feedback (the gains' closed loop needs P in the "
                         "constraints); use covariance 'direct'")
    if problem.constraints:
        raise ValueError("the condensed covariance takes no chance constraints or sd bounds (they bound P at "
                         "every node); use covariance 'direct'")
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
    """The condensed NLP of `problem` (module docstring). hessian: "lbfgs" (the default and only
    mode); probe: a path (m (K, nx), u (K, nu)) near which the backend's model is detected."""
    dyn = problem.dynamics
    hessian = "lbfgs" if hessian is None else hessian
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

    Z, Par = ca.MX.sym("Z", n, K), ca.MX.sym("P", node_model.size, K)
    start = ca.DM(np.concatenate([np.asarray(problem.P0, float).ravel(order="F"), np.zeros(nx * p)]))
    S = ca.horzcat(start, step.mapaccum("covariance_recursion", N)(start, Z[:, :-1], Z[:, 1:], Par[:, :-1], Par[:, 1:]))
    moments_of = ca.Function("node_moments", [Z, Par], [S])

    full = node_slices(nx, p, nu)  # the direct transcription's node, for its cost
    node_cost, _ = _node_cost(problem, full, [(1.0, node_model, full["m"], full["Pv"], full["Dv"])], "direct", p)
    lower = [i + j * nx for j in range(nx) for i in range(j, nx)]  # vech's rows of vec P
    Zfull = ca.vertcat(Z[s["m"], :], S[lower, :], S[nx * nx:, :], Z[s["u"], :])
    weights = quadrature_weights(problem)
    ends = np.zeros(K)
    ends[-1] = 1.0
    total = ca.sum2(node_cost.map(K)(Zfull, Par, ca.DM(weights).T, ca.DM(ends).T))
    cost = ca.Function("condensed_cost", [Z, Par], [total])
    gradient = ca.Function("condensed_gradient", [Z, Par], [ca.reshape(ca.gradient(total, Z), n, K)])

    def parameters(Zn, second_order):
        return node_model.parameters(Zn[s["m"]].T, Zn[s["u"]].T, second_order)

    nlp = CondensedNLP(interval, None, parameters, weights, cost, gradient, moments_of, nx)
    lo, hi = _bounds(problem, s, K, [s["m"]])
    for i, value in problem.terminal_mean.items():
        lo[-1, i] = hi[-1, i] = value
    g = np.zeros(nlp.nd * N)
    return CondensedTranscription(nlp, lo.ravel(), hi.ravel(), g, g, s, problem, p=p)
