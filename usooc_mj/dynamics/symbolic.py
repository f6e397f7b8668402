"""Dynamics written as CasADi expressions: exact derivatives, and exact Hessians for Ipopt.

A second, independent way to give the engine a model (or the only way, for a model that is not
mechanical). The user supplies f(x, u, t, ξ) and G(x, u, t) as functions of CasADi SX symbols;
A, B, C come from automatic differentiation.
"""

from typing import Callable, Optional, Sequence

import casadi as ca
import numpy as np


class SymbolicDynamics:
    """f, A, B, C, G from CasADi expressions; the same interface as FiniteDifferenceDynamics."""

    name = "symbolic"
    exact_hessian = True
    tolerance = 1e-8  # Ipopt's default tolerance with exact derivatives

    def __init__(self, nx: int, nu: int, nxi: int, nw: int,
                 drift: Callable, diffusion: Callable,
                 ctrl_lo: Sequence[float], ctrl_hi: Sequence[float],
                 state_names: Sequence[str], control_names: Sequence[str], noise=None,
                 output: Optional[Callable] = None, state_lo=None, state_hi=None):
        """`noise` describes what `diffusion` implements (recorded with results); `output(x, u, t)`
        gives the outputs y that costs may use (none by default); state_lo, state_hi the box the
        mean state must stay in (unbounded by default), as MjSystem.smooth_state_range."""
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
        self._node = ca.Function("node", [x, u, t, xi], [f, A, B, C, G])
        self._flat = ca.Function("node_flat", [x, u, t, xi], [f, ca.vec(A), ca.vec(C), ca.vec(G), y, ca.vec(Cy)])
        self._fG = ca.Function("drift_diffusion", [x, u, t, xi], [f, ca.vec(G)])
        self._f = ca.Function("drift", [x, u, t, xi], [f, y])
        self._maps = {}

    def derivatives(self, t, x, u, xi):
        """(f, A, B, C, G) at K nodes, as NumPy arrays shaped like FiniteDifferenceDynamics'."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        K = len(t)
        mapped = self._node.map(K)
        out = mapped(np.asarray(x, float).T, np.asarray(u, float).T, t.reshape(1, -1),
                     np.asarray(xi, float).reshape(K, self.nxi).T)
        shapes = [(self.nx, 1), (self.nx, self.nx), (self.nx, self.nu), (self.nx, self.nxi), (self.nx, self.nw)]
        result = []
        for value, (r, c) in zip(out, shapes):
            arr = np.array(value).reshape(r, c * K, order="F")
            result.append(np.stack([arr[:, k * c:(k + 1) * c] for k in range(K)]))
        result[0] = result[0][:, :, 0]
        return tuple(result)

    def drift_diffusion_map(self, n: int) -> ca.Function:
        """(X, U, T, XI) ↦ (F, vec G) for n columns (trials) at once: the Monte Carlo step."""
        if n not in self._maps:
            self._maps[n] = self._fG.map(n)
        return self._maps[n]

    def drift_function(self, t_grid, xi):
        """CasADi function (X, U) ↦ (F (nx, K), Y (ny, K)) at the nodes t_grid with ξ fixed to xi."""
        K = len(t_grid)
        X, U = ca.MX.sym("X", self.nx, K), ca.MX.sym("U", self.nu, K)
        T = ca.DM(np.asarray(t_grid, float)).T
        XI = ca.repmat(ca.DM(np.asarray(xi, float).reshape(self.nxi, 1)), 1, K)
        return ca.Function("symbolic_drift", [X, U], list(self._f.map(K)(X, U, T, XI)), ["X", "U"], ["F", "Y"])

    def linearization(self, t_grid, mu):
        """CasADi function (X, U) ↦ (F, A, C, G, Y, Cy) over the nodes t_grid at ξ = mu (layout as the MuJoCo backend)."""
        K = len(t_grid)
        X, U = ca.MX.sym("X", self.nx, K), ca.MX.sym("U", self.nu, K)
        T = ca.DM(np.asarray(t_grid, float)).T
        XI = ca.repmat(ca.DM(np.asarray(mu, float).reshape(self.nxi, 1)), 1, K)
        return ca.Function("symbolic_linearization", [X, U], list(self._flat.map(K)(X, U, T, XI)),
                           ["X", "U"], ["F", "A", "C", "G", "Y", "Cy"])
