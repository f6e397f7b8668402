"""Dynamics written as CasADi expressions: exact derivatives, and exact Hessians for Ipopt.

A second, independent way to give the engine a model (or the only way, for a model that is not
mechanical). The user supplies f(x, u, t, ξ) and G(x, u, t) as functions of CasADi SX symbols;
A, B, C come from automatic differentiation. Its node models are the expressions themselves
("exact": third derivatives of f included) or their exact second-order Taylor model
("taylor", the Hessian the MuJoCo backend gives, with exact numbers: what dropping the third
derivatives costs can be measured on the same model).
"""

from typing import Callable, Optional, Sequence

import casadi as ca
import numpy as np

from . import Dynamics, Linearization
from ..fingerprint import canonical, sampled
from ..noise import ScaledNoise
from .taylor import CurvaturePattern, TaylorLayout, TaylorNodeModel


class SymbolicDynamics(Dynamics):
    """f, A, B, C, G from CasADi expressions; the same interface as FiniteDifferenceDynamics."""

    name = "symbolic"
    tolerance = 1e-8  # Ipopt's default tolerance with exact derivatives
    hessians = ("exact", "taylor", "gauss-newton", "adaptive", "lbfgs")

    def __init__(self, nx: int, nu: int, nxi: int, nw: int,
                 drift: Callable, diffusion: Callable,
                 ctrl_lo: Sequence[float], ctrl_hi: Sequence[float],
                 state_names: Sequence[str], control_names: Sequence[str], noise=None,
                 output: Optional[Callable] = None, state_lo=None, state_hi=None):
        """`noise` describes what `diffusion` implements (recorded with results); `output(x, u, t)`
        gives the outputs y that costs may use (none by default); state_lo, state_hi the box the
        mean state must stay in (unbounded by default), as MjSystem.smooth_state_range."""
        self._arguments = dict(nx=nx, nu=nu, nxi=nxi, nw=nw, drift=drift, diffusion=diffusion, ctrl_lo=ctrl_lo,
                               ctrl_hi=ctrl_hi, state_names=state_names, control_names=control_names, noise=noise,
                               output=output, state_lo=state_lo, state_hi=state_hi)
        self.nx, self.nu, self.nxi, self.nw = nx, nu, nxi, nw
        self.noise = noise
        self.ctrl_lo, self.ctrl_hi = np.asarray(ctrl_lo, float), np.asarray(ctrl_hi, float)
        self.state_names, self.control_names = list(state_names), list(control_names)
        self.state_lo = np.full(nx, -np.inf) if state_lo is None else np.asarray(state_lo, float)
        self.state_hi = np.full(nx, np.inf) if state_hi is None else np.asarray(state_hi, float)
        x, u, xi, t = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("xi", nxi), ca.SX.sym("t")
        f = drift(x, u, t, xi)
        G = diffusion(x, u, t)
        if f.shape != (nx, 1) or G.shape != (nx, nw):
            raise ValueError(f"drift must be {nx}×1 and diffusion {nx}×{nw}; got {f.shape} and {G.shape}")
        y = output(x, u, t) if output is not None else ca.SX(0, 1)
        self.ny = y.shape[0]
        A, B, C, Cy = ca.jacobian(f, x), ca.jacobian(f, u), ca.jacobian(f, xi), ca.jacobian(y, x)
        Ey = ca.SX.zeros(y.shape[0], nxi)  # output(x, u, t) does not see ξ
        self._node = ca.Function("node", [x, u, t, xi], [f, A, B, C, G, y, Cy, Ey, ca.jacobian(y, u)])
        self._y = ca.Function("output", [x, u, t], [y])
        self._fG = ca.Function("drift_diffusion", [x, u, t, xi], [f, ca.vec(G)])
        self._G = ca.Function("diffusion", [x, u, t], [G])
        # the second-order Taylor model of g = (f, y) in z = (x, u, ξ), its curvature pattern structural
        z, g = ca.vertcat(x, u, xi), ca.vertcat(f, y)
        nxu = nx + nu
        H = [ca.hessian(g[i], z)[0] for i in range(g.shape[0])]
        entries = [(i, a, b) for i, Hi in enumerate(H) for b, a in zip(*Hi.sparsity().get_triplet()[::-1])
                   if a <= b and a < nxu]  # (ξ, ξ) never needed: Σ is fixed
        idx = np.array(entries, dtype=int).reshape(-1, 3)
        self.pattern = CurvaturePattern(idx[:, 0], idx[:, 1], idx[:, 2])
        self._taylor = ca.Function("taylor", [x, u, t, xi], [g, ca.jacobian(g, z),
                                   ca.vertcat(*[H[i][a, b] for i, a, b in entries])])
        self._maps = {}

    def with_noise_scaled(self, factor: float) -> "SymbolicDynamics":
        """The same expressions with the diffusion scaled by `factor` (G → factor·G), its noise
        described as ScaledNoise(noise, factor)."""
        diffusion = self._arguments["diffusion"]
        return SymbolicDynamics(**{**self._arguments, "diffusion": lambda x, u, t: factor * diffusion(x, u, t),
                                   "noise": ScaledNoise(self.noise, factor)})

    def derivatives(self, t, x, u, xi) -> Linearization:
        """The linearisation at K nodes, as NumPy arrays shaped like FiniteDifferenceDynamics'."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        K = len(t)
        out = self._node.map(K)(np.asarray(x, float).T, np.asarray(u, float).T, t.reshape(1, -1),
                                np.asarray(xi, float).reshape(K, self.nxi).T)
        result = []
        for value, template in zip(out, [self._node.sparsity_out(i) for i in range(self._node.n_out())]):
            r, c = template.shape
            arr = np.array(value).reshape(r, c * K, order="F")
            result.append(np.stack([arr[:, k * c:(k + 1) * c] for k in range(K)]))
        result[0], result[5] = result[0][:, :, 0], result[5][:, :, 0]
        return Linearization(*result)

    def node_model(self, t_grid, xi, hessian, probe=None):
        """The `NodeModel` of the nodes t_grid at ξ = xi: the expressions themselves, or for
        "taylor" their exact second-order Taylor model (`probe` is not needed: the pattern is
        structural)."""
        t_grid, xi = np.asarray(t_grid, float), np.asarray(xi, float).reshape(self.nxi)
        if hessian != "taylor":
            return _ExactNodeModel(self, t_grid, xi)
        K, pattern = len(t_grid), self.pattern
        mapped = self._taylor.map(K)
        XI = np.tile(xi.reshape(-1, 1), (1, K))

        def compute(x, u, second_order, first=None):
            g, J, H = mapped(x.T, u.T, t_grid.reshape(1, -1), XI)
            ng, nz = J.shape[0], J.shape[1] // K
            J = np.array(J).reshape(ng, nz, K, order="F").transpose(2, 0, 1)
            return np.array(g).T, J, np.array(H).T

        layout = TaylorLayout(self.nx, self.nu, self.nxi, self.ny, pattern)
        return TaylorNodeModel(layout, t_grid, xi, compute, lambda x, u, B, Btau, t: self._G(x, u, t))

    def describe(self, t) -> dict:
        """Its sizes, bounds, names and noise, and f, G, y at seeded points of the grid t (s)
        (usooc_mj.fingerprint: a black-box function is known only by its values)."""
        return {"type": "SymbolicDynamics", **canonical({k: getattr(self, k) for k in (
                    "nx", "nu", "nxi", "nw", "ny", "ctrl_lo", "ctrl_hi", "state_lo", "state_hi",
                    "state_names", "control_names", "noise")}),
                "samples": sampled(self, t)}

    def output_map(self, n: int) -> ca.Function:
        """(X, U, T) ↦ Y for n columns (trials) at once: the outputs a feedback senses."""
        key = ("output", n)
        if key not in self._maps:
            self._maps[key] = self._y.map(n)
        return self._maps[key]

    def drift_diffusion_map(self, n: int) -> ca.Function:
        """(X, U, T, XI) ↦ (F, vec G) for n columns (trials) at once: the Monte Carlo step."""
        if n not in self._maps:
            self._maps[n] = self._fG.map(n)
        return self._maps[n]



class _ExactNodeModel:
    """The symbolic expressions at each node; its one parameter is the node's time."""

    size = 1
    third_order = False  # the expressions' own derivatives are every derivative

    def __init__(self, dyn: SymbolicDynamics, t_grid, xi):
        self.dyn, self.t, self.xi = dyn, t_grid, ca.DM(xi)

    def parameters(self, x, u, second_order):
        return self.t.reshape(-1, 1)

    def third_order_curvature(self, x, u, W):
        n = self.dyn.nx + self.dyn.nu
        return np.zeros((len(x), n, n))

    def expressions(self, x, u, p):
        return Linearization(*self.dyn._node(x, u, p[0], self.xi))

    def over_spread(self, x, u, P, lin):
        return lin  # Problem 1: the moments take the linearisation at the mean
