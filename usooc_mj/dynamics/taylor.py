"""Second-order Taylor models of a node's drift and outputs, as numbers and as CasADi expressions.

At a node (x̄, ū, ξ̄) the engine needs g = (f, y) — the drift and the outputs — and their
derivatives in z = (x, u, ξ). A Taylor model holds, per node,

    g0 = g(z̄),   J = ∂g/∂z (z̄)   (ng × nz, dense),   H_iab = ∂²g_i/∂z_a∂z_b (z̄)   on a sparse pattern,

and writes, for CasADi symbols x, u of one node and δ = (x − x̄, u − ū, ξ − ξ̄),

    g(δ) = g0 + J δ + ½ δᵀ H δ,     A = ∂g/∂x, B = ∂g/∂u, C = ∂g/∂ξ (rows of f), Cy, Dy, Ey (rows of y)

at ξ = ξ̄. Where the NLP evaluates, δ = 0 and every value is the model's own (f = g0, A = J_x …); its
first derivatives are J's, and its second derivatives are H's: the exact curvature of f and y. The
derivatives of A, B, C, Cy are H's entries too (∂A_ij/∂z_l = H_ijl), but their own curvature (third
derivatives of g) is absent: that is the one approximation of the "taylor" Hessian. A backend
that can compute it (MuJoCo, by differences of H) gives it beside the expressions, for the NLP to
add to the Lagrangian's Hessian (`TaylorNodeModel.third_order_curvature`): the "exact" mode.

`CurvaturePattern` says which H_iab a model carries: the second derivatives that are non-zero for
this model (found once per problem by the backend, from `full_pattern`), so that the stencils that
compute H evaluate only what is non-zero.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import Linearization


@dataclass(frozen=True)
class CurvaturePattern:
    """The second derivatives ∂²g_i/∂z_a∂z_b (a ≤ b) a Taylor model carries: arrays out, a, b (n,)."""

    out: np.ndarray
    a: np.ndarray
    b: np.ndarray

    @property
    def size(self):
        return len(self.out)

    def pairs(self):
        """The distinct (a, b) of the pattern, (npairs, 2), and for each entry its pair's row (n,)."""
        ab = np.stack([self.a, self.b], axis=1)
        pairs, which = np.unique(ab, axis=0, return_inverse=True)
        return pairs.reshape(-1, 2), which.ravel()

    def select(self, keep):
        """The entries where the boolean array `keep` (n,) holds."""
        return CurvaturePattern(self.out[keep], self.a[keep], self.b[keep])


@dataclass(frozen=True)
class TaylorLayout:
    """Layout of one node's parameter vector and the CasADi expressions it defines.

    Parameters: x̄ (nx), ū (nu), ξ̄ (nxi), g0 (ng), vec J (ng·nz, column-major), H on `pattern`;
    ng = nx + ny outputs (the drift, then the outputs y), nz = nx + nu + nxi.
    """

    nx: int
    nu: int
    nxi: int
    ny: int
    pattern: CurvaturePattern

    @property
    def ng(self):
        return self.nx + self.ny

    @property
    def nz(self):
        return self.nx + self.nu + self.nxi

    @property
    def size(self):
        return self.nz + self.ng + self.ng * self.nz + self.pattern.size

    def pack(self, x, u, xi, g0, J, H):
        """Parameter vectors (K, size) from the nodes' x (K, nx), u (K, nu), xi (K, nxi), g0 (K, ng),
        J (K, ng, nz) and H (K, pattern.size)."""
        K = len(g0)
        return np.concatenate([x, u, xi, g0, np.swapaxes(J, 1, 2).reshape(K, -1), H], axis=1)

    def expansion(self, x, u, p):
        """The model at one node: g(δ) for CasADi symbols x (nx), u (nu) and parameters p (size), with
        its Jacobian in (x, u, ξ) at ξ = ξ̄. Returns (g (ng, 1), ∂g/∂z (ng, nz))."""
        nx, nu, nxi, ng, nz = self.nx, self.nu, self.nxi, self.ng, self.nz
        zbar, g0 = p[:nz], p[nz:nz + ng]
        J = ca.reshape(p[nz + ng:nz + ng + ng * nz], ng, nz)
        H = p[nz + ng + ng * nz:]
        delta = ca.SX.sym("delta", nz)  # δ = z − z̄ as a symbol of its own, replaced below
        pat = self.pattern
        quadratic = [ca.SX(0)] * ng
        for e in range(pat.size):  # ½ δᵀ H δ: each off-diagonal pair appears twice
            i, a, b = int(pat.out[e]), int(pat.a[e]), int(pat.b[e])
            weight = 0.5 if a == b else 1.0
            quadratic[i] = quadratic[i] + weight * H[e] * delta[a] * delta[b]
        g = g0 + J @ delta + ca.vertcat(*quadratic)
        dg = ca.jacobian(g, delta)
        at = ca.vertcat(x - zbar[:nx], u - zbar[nx:nx + nu], ca.DM.zeros(nxi))  # ξ at ξ̄
        g, dg = (ca.substitute(v, delta, at) for v in (g, dg))
        return g, dg


def full_pattern(ng, nx, nu, nxi):
    """Every output and every pair over (x, u), and every (x or u, ξ) pair (for ∂C/∂z; ∂²/∂ξ² is
    never needed, Σ being fixed): the pattern that detection starts from."""
    nxu = nx + nu
    a, b = np.triu_indices(nxu)
    a = np.concatenate([a, np.repeat(np.arange(nxu), nxi)])
    b = np.concatenate([b, np.tile(nxu + np.arange(nxi), nxu)])
    return CurvaturePattern(np.repeat(np.arange(ng), len(a)), np.tile(a, ng), np.tile(b, ng))


class TaylorNodeModel:
    """A `NodeModel` whose expressions are a Taylor model's (`TaylorLayout.expansion`).

    compute(x, u, second_order, first) returns (g0 (K, ng), J (K, ng, nz), H (K, pattern.size)) at
    the nodes t_grid (H may be zeros when not second_order: the NLP's values do not depend on it);
    first, when not None, is (g0, J) already computed at these x, u, which compute may reuse. xi
    (nxi,) is the ξ of every node. The last `channels` components of the layout's ξ are inputs that
    the problem's ξ does not see (the generalised forces of joint-torque noise, `mujoco_fd`), held
    at 0: C and Ey leave them out, and diffusion(x, u, B, Btau, t) gives G of one node in CasADi
    symbols from B and their columns Btau = ∂f/∂(channels) (nx, channels), whose derivatives in
    (x, u) are the pattern's (x or u, channel) entries. Parameters: the layout's, then the node's time.

    third, when given, is third(x, u, WJ) → (K, nx + nu, nx + nu): Σ_ic WJ_ic ∂²J_ic/∂(x, u)² at the
    nodes for weights WJ (K, ng, nz) on J's entries — the third derivatives the expansion lacks
    (`third_order_curvature`, the backend's "exact" Hessian).
    """

    def __init__(self, layout: TaylorLayout, t_grid, xi, compute, diffusion, channels=0, third=None):
        self.layout, self.compute, self.diffusion, self.channels = layout, compute, diffusion, channels
        self.t, self.xi = np.asarray(t_grid, float), np.asarray(xi, float)
        self.size = layout.size + 1
        self.third = third
        self._first = (None, None)  # (key of x, u; (g0, J)) of the last first-order evaluation

    def parameters(self, x, u, second_order):
        # Ipopt evaluates a trial point's values first and, once it accepts it, its derivatives: the
        # second-order numbers there reuse the first-order ones
        key = (x.tobytes(), u.tobytes())
        first = self._first[1] if second_order and self._first[0] == key else None
        g0, J, H = self.compute(x, u, second_order, first)
        if not second_order:
            self._first = (key, (g0, J))
        xi = np.concatenate([self.xi, np.zeros(self.channels)])
        packed = self.layout.pack(x, u, np.tile(xi, (len(x), 1)), g0, J, H)
        return np.concatenate([packed, self.t[:, None]], axis=1)

    @property
    def third_order(self):
        return self.third is not None

    def third_order_curvature(self, x, u, W):
        nz, ng = self.layout.nz, self.layout.ng
        start = nz + ng  # vec J in the parameters, column-major (`TaylorLayout.pack`)
        WJ = np.asarray(W, float)[:, start:start + ng * nz].reshape(len(x), nz, ng).swapaxes(1, 2)
        return self.third(x, u, WJ)

    def over_spread(self, x, u, P, lin):
        return lin  # Problem 1: the moments take the linearisation at the mean

    def expressions(self, x, u, p):
        nx, nxu, nz = self.layout.nx, self.layout.nx + self.layout.nu, self.layout.nz
        g, dg = self.layout.expansion(x, u, p[:self.layout.size])
        B, xi = dg[:nx, nx:nxu], slice(nxu, nz - self.channels)
        G = self.diffusion(x, u, B, dg[:nx, nz - self.channels:], p[self.layout.size])
        return Linearization(f=g[:nx, :], A=dg[:nx, :nx], B=B, C=dg[:nx, xi], G=G, y=g[nx:, :], Cy=dg[nx:, :nx],
                             Ey=dg[nx:, xi], Dy=dg[nx:, nx:nxu])
