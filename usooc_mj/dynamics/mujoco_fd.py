"""Drift and linearisation of an MJCF model by finite differences around mj_forward.

`FiniteDifferenceDynamics` gives f, A = ∂f/∂x, B = ∂f/∂u, C = ∂f/∂ξ and G for many nodes at once:
every perturbed evaluation of every node goes to MuJoCo in one `mujoco.batch` call. For the NLP it
wraps this in CasADi callbacks whose Jacobians are finite differences of the linearisation, with
block-diagonal sparsity declared (each node's outputs depend on that node's x and u only).

Differences are centred, with step eps·max(1, |z|) (eps = 1e-5 ≈ ∛(machine ε), the step that balances
truncation and round-off for centred differences, for first derivatives; 1e-4 for
the derivatives of A, C, G). A control at or near its ctrlrange bound, and a state at or near the
edge of the model's smooth range (a joint limit, a muscle activation at 0 or 1:
`MjSystem.smooth_state_range`), is differenced on a stencil shifted inward, so that no evaluation
crosses the point where MuJoCo clamps or switches on a constraint (which would return a zero,
halved or spurious slope).
"""

import casadi as ca
import numpy as np

from ..mjsystem import MjSystem
from ..noise import MotorNoise


def _stencil(z, lo, hi, eps, directions=None):
    """Centred-difference points around z (K, d) along the coordinates `directions` (default all),
    shifted inside [lo, hi] per coordinate.

    Returns (points (K, 1 + 2r, d), steps (K, r)) for r directions: point 0 is z itself, points
    1 + 2i and 2 + 2i are z with coordinate j = directions[i] set to c_j ± h_j,
    c_j = clip(z_j, lo_j + h_j, hi_j − h_j).
    """
    K, d = z.shape
    j = np.arange(d) if directions is None else np.asarray(directions)
    h = eps * np.maximum(1.0, np.abs(z[:, j]))
    c = np.clip(z[:, j], lo[j] + h, hi[j] - h)
    pts = np.repeat(z[:, None, :], 1 + 2 * len(j), axis=1)
    i = np.arange(len(j))
    pts[:, 1 + 2 * i, j] = c + h
    pts[:, 2 + 2 * i, j] = c - h
    return pts, h


class FiniteDifferenceDynamics:
    """f, A, B, C, G of an `MjSystem` with `MotorNoise`, evaluated by batched finite differences.

    Shapes for K nodes: f (K, nx), A (K, nx, nx), B (K, nx, nu), C (K, nx, nxi), G (K, nx, nw).
    """

    name = "mujoco"
    # Ipopt's default tolerance for this backend: its derivatives are accurate to ~1e-7 relative
    # (second differences), below which the dual infeasibility stalls (seen on the wrist at α = 0)
    tolerance = 1e-6

    def __init__(self, system: MjSystem, noise: MotorNoise = MotorNoise(), eps=1e-5, eps2=1e-4,
                 second_differences: str = "central"):
        if second_differences not in ("central", "forward"):
            raise ValueError(f"second_differences must be 'central' or 'forward', got {second_differences!r}")
        self.system, self.noise, self.eps, self.eps2 = system, noise, eps, eps2
        self.second_differences = second_differences
        self.nx, self.nu, self.nxi, self.ny = system.nx, system.nu, system.nxi, system.ny
        self.nw = 2 * system.nu
        self.ctrl_lo, self.ctrl_hi = system.ctrl_lo, system.ctrl_hi
        self.state_lo, self.state_hi = system.state_lo, system.state_hi
        self.state_names = system.state_names
        self.control_names = system.control_names
        self._callbacks = []

    def _bounds(self, with_xi):
        lo = np.concatenate([self.state_lo, self.ctrl_lo, np.full(self.nxi if with_xi else 0, -np.inf)])
        hi = np.concatenate([self.state_hi, self.ctrl_hi, np.full(self.nxi if with_xi else 0, np.inf)])
        return lo, hi

    def linear_model(self, t, x, u, xi, control_derivatives=True):
        """f, A, B, C, G and the outputs y, Cy = ∂y/∂x, Dy = ∂y/∂u at K nodes, as a dict.

        t (K,), x (K, nx), u (K, nu), xi (K, nxi); f and y are stacked into one evaluation per
        stencil point, so the outputs cost no extra mj_forward. control_derivatives=False skips the
        u directions (B and Dy are then absent), for callers that need neither.
        """
        t, x, u, xi = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (t, x, u, xi))
        K, nx, nu, p = len(t), self.nx, self.nu, self.nxi
        z = np.concatenate([x, u, xi.reshape(K, p)], axis=1)
        lo, hi = self._bounds(with_xi=True)
        directions = None if control_derivatives else np.r_[0:nx, nx + nu:nx + nu + p]
        pts, h = _stencil(z, lo, hi, self.eps, directions)
        S = pts.shape[1]
        flat = pts.reshape(K * S, -1)
        f, y = self.system.evaluate(np.repeat(t, S), flat[:, :nx], flat[:, nx:nx + nu], flat[:, nx + nu:])
        g = np.concatenate([f, y], axis=1).reshape(K, S, nx + self.ny)
        J = np.swapaxes((g[:, 1::2, :] - g[:, 2::2, :]) / (2 * h[:, :, None]), 1, 2)  # (K, nx+ny, r): ∂g_i/∂z_j
        r = J.shape[2]  # ξ directions come last in either stencil
        out = {"f": g[:, 0, :nx], "A": J[:, :nx, :nx], "C": J[:, :nx, r - p:], "y": g[:, 0, nx:], "Cy": J[:, nx:, :nx]}
        if control_derivatives:
            out["B"], out["Dy"] = J[:, :nx, nx:nx + nu], J[:, nx:, nx:nx + nu]
            out["G"] = self.noise.diffusion(out["B"], u, self.system.act_index)
        else:
            out["G"] = self.noise.diffusion(np.zeros((K, nx, nu)), u, self.system.act_index)
        return out

    def derivatives(self, t, x, u, xi):
        """(f, A, B, C, G) at K nodes: t (K,), x (K, nx), u (K, nu), xi (K, nxi)."""
        lm = self.linear_model(t, x, u, xi)
        return lm["f"], lm["A"], lm["B"], lm["C"], lm["G"]

    def flat_outputs(self, t, x, u, xi, control_derivatives=True):
        """The callback's outputs per node, (K, r) each: f, vec A, vec C, vec G, y, vec Cy (column-major
        vecs); and the linear model (for the Jacobians of f and y)."""
        lm = self.linear_model(t, x, u, xi, control_derivatives)
        K = len(lm["f"])
        vec = lambda M: np.swapaxes(M, 1, 2).reshape(K, -1)  # column-major vec of each node's matrix
        return [lm["f"], vec(lm["A"]), vec(lm["C"]), vec(lm["G"]), lm["y"], vec(lm["Cy"])], lm

    def output_jacobians(self, t, x, u, xi):
        """∂(vec A, vec C, vec G, vec Cy)/∂(x, u) per node by differences of `flat_outputs`: centred,
        or one-sided if `second_differences` is "forward" (half the mj_forward rows, error O(eps2)).

        Returns four arrays (K, r, nx + nu), r the length of each vec.
        """
        t, x, u = np.atleast_1d(t), np.atleast_2d(x), np.atleast_2d(u)
        K, nx = len(t), self.nx
        z = np.concatenate([x, u], axis=1)
        lo, hi = self._bounds(with_xi=False)
        if self.second_differences == "forward":
            h = self.eps2 * np.maximum(1.0, np.abs(z))
            h = np.where(z + h > hi, -h, h)  # step inward at an upper bound
            d = z.shape[1]
            pts = np.repeat(z[:, None, :], 1 + d, axis=1)
            pts[:, 1 + np.arange(d), np.arange(d)] += h
        else:
            pts, h = _stencil(z, lo, hi, self.eps2)
            pts = pts[:, 1:, :]  # the centre is not needed
        S = pts.shape[1]
        flat = pts.reshape(K * S, -1)
        # G depends on B only through control noise: without it the u directions are not needed here
        needs_B = bool(self.noise.ctrl_multiplicative or self.noise.ctrl_additive)
        outs, _ = self.flat_outputs(np.repeat(t, S), flat[:, :nx], flat[:, nx:], np.repeat(xi, S, axis=0), needs_B)
        result = []
        for v in (outs[1], outs[2], outs[3], outs[5]):
            v = v.reshape(K, S, v.shape[-1])
            if self.second_differences == "forward":
                diff = (v[:, 1:, :] - v[:, :1, :]) / h[:, :, None]
            else:
                diff = (v[:, 0::2, :] - v[:, 1::2, :]) / (2 * h[:, :, None])
            result.append(np.swapaxes(diff, 1, 2))
        return result

    def linearization(self, t_grid, mu):
        """CasADi function (X, U) ↦ (F, A, C, G, Y, Cy) over the nodes t_grid, at ξ = mu.

        X is (nx, K), U (nu, K); outputs hold one column per node: F (nx, K), A (nx², K),
        C (nx·nxi, K), G (nx·nw, K), Y (ny, K), Cy (ny·nx, K), each column a column-major vec of
        that node's matrix. Jacobians: F's from A and B, Y's from Cy and Dy; those of A, C, G, Cy by
        differences of the linearisation.
        """
        cache = _Evaluation(self, np.asarray(t_grid, dtype=float), np.asarray(mu, dtype=float))
        nx, ny = self.nx, self.ny
        rows = [nx, nx * nx, nx * self.nxi, nx * self.nw, ny, ny * nx]

        def jacobian_blocks(X, U):
            lm, (dA, dC, dG, dCy) = cache.jacobians(X, U)
            blocks = []
            for d in ([lm["A"], lm["B"]], dA, dC, dG, [lm["Cy"], lm["Dy"]], dCy):
                blocks += list(d) if isinstance(d, list) else [d[:, :, :nx], d[:, :, nx:]]
            return blocks

        return self._keep(_NodeCallback("mujoco_linearization", self, len(t_grid), ["F", "A", "C", "G", "Y", "Cy"],
                                        rows, cache.outputs, jacobian_blocks))

    def drift_function(self, t_grid, xi):
        """CasADi function (X, U) ↦ (F (nx, K), Y (ny, K)) at the nodes t_grid with ξ fixed to xi;
        Jacobians (A, B) and (Cy, Dy)."""
        cache = _Evaluation(self, np.asarray(t_grid, dtype=float), np.asarray(xi, dtype=float))

        def outputs(X, U):
            out = cache.outputs(X, U)
            return [out[0], out[4]]

        def jacobian_blocks(X, U):
            cache.outputs(X, U)
            lm = cache.lm
            return [lm["A"], lm["B"], lm["Cy"], lm["Dy"]]

        return self._keep(_NodeCallback("mujoco_drift", self, len(t_grid), ["F", "Y"], [self.nx, self.ny],
                                        outputs, jacobian_blocks))

    def _keep(self, callback):
        """CasADi holds no reference to Python callbacks: this object keeps them alive."""
        self._callbacks.append(callback)
        return callback


def _block_diagonal(K, rows, cols):
    """Sparsity of d vec(O)/d vec(I) when column k of O (rows × K) depends on column k of I only."""
    return ca.diagcat(*[ca.Sparsity.dense(rows, cols)] * K)


def _block_values(blocks):
    """Nonzeros, in CasADi's column-major order, of the block-diagonal matrix of blocks (K, r, c)."""
    return np.swapaxes(blocks, 1, 2).ravel()


class _Evaluation:
    """The callbacks' shared cache: outputs and Jacobian blocks at the last (X, U) (CasADi often
    asks for the same point twice)."""

    def __init__(self, dyn: FiniteDifferenceDynamics, t_grid, xi):
        self.dyn, self.t = dyn, t_grid
        self.xi = np.tile(xi.reshape(1, -1), (len(t_grid), 1))
        self._key = self._jac_key = None

    def outputs(self, X, U):
        """The flat outputs per node, each (K, r); keeps the linear model in self.lm."""
        key = (X.tobytes(), U.tobytes())
        if key != self._key:
            self.out, self.lm = self.dyn.flat_outputs(self.t, X.T, U.T, self.xi)
            self._key = key
        return self.out

    def jacobians(self, X, U):
        """(linear model, [∂vec A, ∂vec C, ∂vec G, ∂vec Cy]/∂(x, u)) at (X, U)."""
        key = (X.tobytes(), U.tobytes())
        if key != self._jac_key:
            self.outputs(X, U)
            self.second = self.dyn.output_jacobians(self.t, X.T, U.T, self.xi)
            self._jac_key = key
        return self.lm, self.second


class _NodeCallback(ca.Callback):
    """(X, U) ↦ outputs, one column per node; Jacobian blocks per node from `jacobian_blocks`."""

    def __init__(self, name, dyn, K, out_names, out_rows, outputs, jacobian_blocks):
        ca.Callback.__init__(self)
        self.K, self.in_rows, self.out_rows, self.out_names = K, [dyn.nx, dyn.nu], out_rows, out_names
        self.outputs, self.jacobian_blocks = outputs, jacobian_blocks
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return len(self.out_rows)

    def get_name_in(self, i):
        return ["X", "U"][i]

    def get_name_out(self, i):
        return self.out_names[i]

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.in_rows[i], self.K)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.out_rows[i], self.K)

    def inputs(self, arg):
        return [np.array(a, dtype=float).reshape(r, self.K, order="F") for a, r in zip(arg, self.in_rows)]

    def eval(self, arg):
        return [o.T for o in self.outputs(*self.inputs(arg[:2]))]

    def has_jac_sparsity(self, oind, iind):
        return True

    def get_jac_sparsity(self, oind, iind, symmetric):
        return _block_diagonal(self.K, self.out_rows[oind], self.in_rows[iind])

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = _JacobianCallback(name, self, inames, onames)
        return self._jac


class _JacobianCallback(ca.Callback):
    """Inputs: X, U and the nominal outputs; outputs: every (output, input) block, row-major."""

    def __init__(self, name, parent: _NodeCallback, inames, onames):
        ca.Callback.__init__(self)
        self.p, self._inames, self._onames = parent, inames, onames
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 2 + len(self.p.out_rows)

    def get_n_out(self):
        return 2 * len(self.p.out_rows)

    def get_name_in(self, i):
        return self._inames[i]

    def get_name_out(self, i):
        return self._onames[i]

    def get_sparsity_in(self, i):
        p = self.p
        return ca.Sparsity.dense(p.in_rows[i] if i < 2 else p.out_rows[i - 2], p.K)

    def get_sparsity_out(self, i):
        p = self.p
        return _block_diagonal(p.K, p.out_rows[i // 2], p.in_rows[i % 2])

    def eval(self, arg):
        blocks = self.p.jacobian_blocks(*self.p.inputs(arg[:2]))
        return [ca.DM(self.get_sparsity_out(i), _block_values(b)) for i, b in enumerate(blocks)]
