"""A start for the feedback gains of a plan: the linear-quadratic regulator along it, and the
closed-loop moments that those gains give on the transcription's grid.

A feedback problem (usooc_mj.feedback) is solved from its open-loop optimum (`solver.solve`). With
K = 0 there, the closed loop is the open loop: its covariance breaks every accuracy bound the task
sets (paper 001's hand sd ≤ 0.4 cm at T), and Ipopt has to find gains from zero through a
bilinear, badly conditioned NLP (on the six-muscle arm it did not, in any way tried). Started instead
from gains that already regulate the plan, and from the P those gains give, the same NLP starts
feasible in its defects and near its bounds (benchmarks/bench_reaching.py).

The gains are those of the finite-horizon discrete-time LQR of the problem's linearisation about
the plan (A, B at each node, held over its interval), with weights by Bryson's rule: each bound on
a standard deviation (an `SdBound`, or a `ChanceConstraint`'s distance to its bound over γ) weighs
its quantity by 1 / sd², at T or spread over its window, beside the problem's own quadratic cost
(Qf, Q, and Wy on the outputs) and its effort weight R. State-feedback gains K_x (nu, nx) are
mapped onto the sensed signals s = S x by least squares, K = K_x S⁺ (exact where the sensed
signals determine the states that the gains act on, as the hand's position and velocity determine
the arm's joint angles and velocities).

Which node: the regulator's gain for interval k (from node k to k + 1, its command held) is put on
node k + 1, the node that ends it, and node 0 takes interval 0's. The trapezoid weighs both nodes'
closed loops over each interval; with the gain on the node that ends it, the start's closed loop
keeps the bounds (the arm's circle reach: hand sd at T 3.6 and 4.0 mm against the bound of 4 mm,
at 2⁻⁸ of Bryson's weights), with it on the node that starts it no weight did (4.9-5.7 mm).
"""

import numpy as np
from scipy.linalg import expm

from . import moments
from .feedback import ChanceConstraint, SdBound, window_mask

BOUNDS = (SdBound, ChanceConstraint)  # the constraints that weigh the regulator (Bryson's rule)


def bounds_spread(constraints) -> bool:
    """Whether `constraints` bound the spread of a state or an output (an SdBound, or a
    ChanceConstraint with γ > 0): the bounds that K = 0 may break and that weigh the regulator."""
    return any(isinstance(c, BOUNDS) and c.quantity != "control" and getattr(c, "gamma", 1.0) > 0
               for c in constraints)


def sensed_jacobians(lin, feedback):
    """(S (K, ns, nx), Es (K, ns, nxi)): ∂s/∂x and ∂s/∂ξ of the sensed signals at each node (rows of
    I for sensed states, of Cy and Ey for sensed outputs), from a NumPy Linearization."""
    K, nx = lin.A.shape[:2]
    nxi = lin.C.shape[2]
    eye = np.broadcast_to(np.eye(nx), (K, nx, nx))
    S = np.concatenate([eye[:, list(feedback.states)], lin.Cy[:, list(feedback.outputs)]], axis=1)
    Es = np.concatenate([np.zeros((K, len(feedback.states), nxi)), lin.Ey[:, list(feedback.outputs)]], axis=1)
    return S, Es


def _row(bound, lin, k):
    """The Jacobian row (nx,) of a bound's quantity at node k; None for a bound on a control."""
    if bound.quantity == "state":
        return np.eye(lin.A.shape[1])[bound.index]
    if bound.quantity == "output":
        return lin.Cy[k, bound.index]
    return None


def _allowed_sd(bound, lin, m, k):
    """The sd a bound allows its quantity at node k: sd_max for an SdBound; for a ChanceConstraint
    the distance of the plan's mean to the nearer bound over γ (None where γ = 0, the mean is outside,
    or the quantity is a control)."""
    if isinstance(bound, SdBound):
        return bound.sd_max
    if bound.gamma == 0 or bound.quantity == "control":
        return None
    mean = m[k, bound.index] if bound.quantity == "state" else lin.y[k, bound.index]
    gaps = [g for g in ((bound.upper - mean) if bound.upper is not None else None,
                        (mean - bound.lower) if bound.lower is not None else None) if g is not None]
    gap = min(gaps)
    return gap / bound.gamma if gap > 0 else None


def _weights(problem, lin, m, weight):
    """(Q (K, nx, nx), Qf (nx, nx)): the state weights of the regulator at each node (per second)
    and at T (module docstring), the bounds' multiplied by `weight`."""
    nx, t = problem.dynamics.nx, problem.t
    cost = problem.cost
    Q = np.zeros((len(t), nx, nx))
    if cost.Q is not None:
        Q += np.asarray(cost.Q, float)
    if cost.Wy is not None:
        Q += np.einsum("kji,jl,klm->kim", lin.Cy, np.asarray(cost.Wy, float), lin.Cy)
    Qf = np.asarray(cost.Qf, float).copy()
    for bound in problem.constraints:
        if not isinstance(bound, BOUNDS):
            continue
        nodes = np.flatnonzero(window_mask(t, bound.t_from, bound.t_to))
        if nodes.size == 0:
            continue
        duration = t[nodes[-1]] - t[nodes[0]]
        for k in nodes:
            row, sd = _row(bound, lin, k), _allowed_sd(bound, lin, m, k)
            if row is None or sd is None:
                continue
            if duration == 0:  # a bound at one instant (T, for the reaching tasks' end point)
                (Qf if k == len(t) - 1 else Q[k])[...] += weight * np.outer(row, row) / sd ** 2
            else:  # spread over its window, so that its integral weighs 1 / sd²
                Q[k] += weight * np.outer(row, row) / (sd ** 2 * duration)
    return Q, Qf


def linearisation(problem, plan):
    """The problem's Linearization (NumPy, per node) along `plan` at ξ = μ."""
    t = problem.t
    return problem.dynamics.derivatives(t, plan.m, plan.u, np.tile(problem.xi.mean, (len(t), 1)))


def regulator_gains(problem, plan, weight: float = 1.0, lin=None) -> np.ndarray:
    """K (K, nu, ns): feedback gains on the problem's sensed signals along `plan` (a Solution of the
    problem's grid, usually its open-loop optimum), from the finite-horizon discrete LQR of the
    linearisation about the plan (module docstring) with the bounds' weights multiplied by `weight`,
    clipped to the feedback's gain_limit. lin: the `linearisation` along the plan, if at hand."""
    dyn, fb, t = problem.dynamics, problem.feedback, problem.t
    lin = linearisation(problem, plan) if lin is None else lin
    Q, S_T = _weights(problem, lin, plan.m, weight)
    R = np.asarray(problem.cost.R, float)
    nx, nu = dyn.nx, dyn.nu
    Kx = np.zeros((len(t), nu, nx))
    S = S_T
    for k in range(len(t) - 2, -1, -1):  # interval k, from node k to k + 1, its command held (zero-order hold)
        h = t[k + 1] - t[k]
        E = expm(np.block([[lin.A[k], lin.B[k]], [np.zeros((nu, nx + nu))]]) * h)
        Ad, Bd = E[:nx, :nx], E[:nx, nx:]
        # the interval's gain, on the node that ends it (module docstring, "Which node")
        Kx[k + 1] = -np.linalg.solve(R * h + Bd.T @ S @ Bd, Bd.T @ S @ Ad)
        S = Q[k] * h + Ad.T @ S @ (Ad + Bd @ Kx[k + 1])
        S = 0.5 * (S + S.T)
    Kx[0] = Kx[1]
    Ss, _ = sensed_jacobians(lin, fb)
    K = np.einsum("kux,ksx->kus", Kx, np.linalg.pinv(Ss).transpose(0, 2, 1))
    if fb.gain_limit is not None:
        K = np.clip(K, -fb.gain_limit, fb.gain_limit)
    return K


def closed_loop_moments(problem, plan, K, lin=None):
    """(P (K, nx, nx), D (K, nx, nxi)): the closed loop's covariances along `plan` under gains K
    (K, nu, ns), node after node by the transcription's Gillis–Diehl trapezoid
    (`moments.covariance_defect`) solved for the next node, E₁ S₁ E₁ᵀ = F₀ S₀ F₀ᵀ + h/2 (Ḡ₀Ḡ₀ᵀ + Ḡ₁Ḡ₁ᵀ)
    over the joint covariance S of (x, ξ), with the closed loop's Ā, C̄, Ḡ (`moments.closed_loop`):
    a start at which those defects hold. lin: the `linearisation` along the plan, if at hand."""
    dyn, fb, t = problem.dynamics, problem.feedback, problem.t
    lin = linearisation(problem, plan) if lin is None else lin
    Ss, Es = sensed_jacobians(lin, fb)
    Ls = moments.lower_factor(fb.Sigma_s)
    nx, nxi = dyn.nx, dyn.nxi
    Sigma = np.asarray(problem.xi.cov, float)[:nxi, :nxi]

    def augmented(k):
        A, C, G = (np.array(X, float) for X in
                   moments.closed_loop(lin.A[k], lin.B[k], lin.C[k], lin.G[k], Ss[k], Es[k], K[k], Ls))
        Ab = np.block([[A, C], [np.zeros((nxi, nx + nxi))]])
        Gb = np.vstack([G, np.zeros((nxi, G.shape[1]))])
        return Ab, Gb

    I = np.eye(nx + nxi)
    S = np.block([[np.asarray(problem.P0, float), np.zeros((nx, nxi))], [np.zeros((nxi, nx)), Sigma]])
    out = [S]
    (A0, G0) = augmented(0)
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        A1, G1 = augmented(k + 1)
        F0, E1 = I + h / 2 * A0, I - h / 2 * A1
        S = np.linalg.solve(E1, np.linalg.solve(E1, F0 @ S @ F0.T + h / 2 * (G0 @ G0.T + G1 @ G1.T)).T)
        S = 0.5 * (S + S.T)
        out.append(S)
        A0, G0 = A1, G1
    S = np.array(out)
    return S[:, :nx, :nx], S[:, :nx, nx:]


def bounds_hold(problem, plan, P, D, lin) -> bool:
    """Whether the spreads that the problem's bounds allow (`_allowed_sd`, on states and outputs)
    hold along `plan` with covariances P, D: the variance of each bounded quantity, with ξ's part
    through D and Ey for an output, at every node of its window."""
    Sigma = np.asarray(problem.xi.cov, float)
    for bound in problem.constraints:
        if not isinstance(bound, BOUNDS) or bound.quantity == "control":
            continue
        for k in np.flatnonzero(window_mask(problem.t, bound.t_from, bound.t_to)):
            sd = _allowed_sd(bound, lin, plan.m, k)
            if sd is None:
                continue
            if bound.quantity == "state":
                variance = P[k, bound.index, bound.index]
            else:
                c, e = lin.Cy[k, bound.index], lin.Ey[k, bound.index]
                variance = c @ P[k] @ c + 2 * c @ D[k] @ e + e @ Sigma @ e
            if variance > sd ** 2:
                return False
    return True


def regulated_start(problem, plan, weights=2.0 ** -np.arange(12)):
    """(K, P, D, weight): the start for a problem whose gains are solved along `plan`: the gains of
    the least regulation among `weights` (multiples of Bryson's weights, tried from the largest)
    whose closed loop still keeps every bound (`bounds_hold`), and the moments it gives
    (`closed_loop_moments`); the largest weight's where none does. Bryson's rule weighs each bound
    as if the whole spread were to be removed; the task only asks that it stay inside, and a start
    that regulates more than that begins at a higher effort, far from the optimum
    (studies/reaching/README.md, "Start of the solver"). A problem without such bounds gets the
    regulator of its cost's own weights (weight 1: the weight scales the bounds only)."""
    lin = linearisation(problem, plan)
    if not bounds_spread(problem.constraints):
        weights = (1.0,)
    found = None
    for weight in weights:
        K = regulator_gains(problem, plan, weight, lin)
        P, D = closed_loop_moments(problem, plan, K, lin)
        if found is not None and not bounds_hold(problem, plan, P, D, lin):
            break
        found = (K, P, D, float(weight))
    return found
