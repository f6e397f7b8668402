"""Drift and linearisation of an MJCF model by finite differences around mj_forward.

`FiniteDifferenceDynamics` gives f, A = ∂f/∂x, B = ∂f/∂u, C = ∂f/∂ξ, G and the outputs y, Cy for
many nodes at once, and the second derivatives of f and y that the Hessian of the NLP needs
(`taylor`): every perturbed evaluation of every node goes to MuJoCo in one `mujoco.batch` call.

First derivatives are centred differences with step eps·max(1, |z|) (eps = 1e-5 ≈ ∛(machine ε), the
step that balances truncation and round-off); second derivatives use eps2 (by default 1e-4 ≈ ∜ε,
the step that balances them for a smooth g) on the stencil (g(+a) − 2 g(c) + g(−a))/h_a² for a
diagonal entry and, for a mixed one, the seven-point
(g(+a+b) − g(+a) − g(+b) + 2 g(c) − g(−a) − g(−b) + g(−a−b))/(2 h_a h_b), which reuses the axis
points and costs two evaluations per pair. Only the pairs that are non-zero for the model are
differenced: they are detected once per problem by differencing every pair at probe points.

A model may need another eps2, and which one is measured, not derived (docs/solver.md, "Steps,
scaling, tolerance and starts").

The "exact" Hessian adds what the "taylor" one drops, the third derivatives of g weighted by the
Lagrangian's derivative in J (`jacobian_curvature`): differences of the second differences along each
column of J that carries weight, at eps3 = 1e-3 (one-sided, the smaller of the two: a junction
between the points would give a centred difference of the jump).

A control at or near its ctrlrange bound, and a state at or near the edge of the model's smooth
range (a joint limit, a muscle activation at 0 or 1: `MjSystem.smooth_state_range`), is differenced
on a stencil shifted inward, so that no evaluation crosses the point where MuJoCo clamps or switches
on a constraint (which would return a zero, halved or spurious slope). Likewise a `<muscle>` whose
tausmooth is 0 switches its time constant where its ctrl u equals its activation a (activating for
u > a, deactivating otherwise: `mju_muscleDynamics`); near that line the stencil's centre is moved
apart along (u, a) (`_apart_from_kinks`) so that every point lies on the node's own side, and the
derivatives there are the one-sided ones of that side, not an average of the two.

Joint-torque noise (`MotorNoise.joint_additive` > 0) adds nv input channels τ to z: generalised
forces added to qfrc_applied at each dof, held at τ = 0 and differenced like ξ, so that J's columns
∂f/∂τ = (0; M(q)⁻¹; 0) give G's joint-torque columns, and the (x or u, τ) second differences give
their derivatives ∂M⁻¹/∂q, which the covariance defects' Jacobian holds. The problem's ξ does not
see them: C = ∂f/∂ξ and Ey keep their nxi columns.
"""

import copy
import warnings

import numpy as np

from . import Dynamics, Linearization
from .taylor import CurvaturePattern, TaylorLayout, TaylorNodeModel, full_pattern
from ..fingerprint import canonical, describe_system
from ..mjsystem import MjSystem, SwitchingMuscleWarning, unsmoothed_muscles
from ..noise import MotorNoise


EPS2 = 1e-4  # the default second-difference step (module docstring)


def _apart_from_kinks(z, c, h, kinks, lo, hi, gap=1.0):
    """c (K, d), a stencil's centre inside [lo + gap·h, hi − gap·h], with, for each kink (u index,
    a index) of `kinks` (n, 2) where the ctrl u and the activation a of a switching muscle lie closer
    than gap·(h_u + h_a), the two moved symmetrically apart to that distance on the side of z's own
    u − a (u > a: activating; otherwise deactivating, MuJoCo's side at u = a), and then both shifted
    together back inside the box where the move took one out, so that no stencil point of steps
    ≤ h crosses u = a or a bound."""
    if len(kinks) == 0:
        return c
    iu, ia = kinks[:, 0], kinks[:, 1]
    side = np.where(z[:, iu] > z[:, ia], 1.0, -1.0)
    need = gap * (h[:, iu] + h[:, ia])
    short = side * (c[:, iu] - c[:, ia]) < need
    mid = 0.5 * (c[:, iu] + c[:, ia])
    cu = np.where(short, mid + 0.5 * side * need, c[:, iu])
    ca = np.where(short, mid - 0.5 * side * need, c[:, ia])
    low = np.maximum.reduce([lo[iu] + gap * h[:, iu] - cu, lo[ia] + gap * h[:, ia] - ca, np.zeros_like(cu)])
    high = np.maximum.reduce([cu - hi[iu] + gap * h[:, iu], ca - hi[ia] + gap * h[:, ia], np.zeros_like(cu)])
    c = c.copy()
    c[:, iu], c[:, ia] = cu + low - high, ca + low - high
    return c


def _stencil(z, lo, hi, eps, kinks=np.zeros((0, 2), int)):
    """Centred-difference points around z (K, d) along every coordinate, shifted inside [lo, hi]
    and apart from the `kinks` (`_apart_from_kinks`).

    Returns (points (K, 1 + 2d, d), steps (K, d)): point 0 is z itself, points 1 + 2j and 2 + 2j are
    z with coordinate j set to c_j ± h_j, c = clip(z, lo + h, hi − h) moved off the kinks; along a
    kink's u or a the other coordinate of the pair is c's too.
    """
    K, d = z.shape
    h = eps * np.maximum(1.0, np.abs(z))
    c = _apart_from_kinks(z, np.clip(z, lo + h, hi - h), h, kinks, lo, hi)
    pts = np.repeat(z[:, None, :], 1 + 2 * d, axis=1)
    j = np.arange(d)
    pts[:, 1 + 2 * j, j] = c
    pts[:, 2 + 2 * j, j] = c
    for iu, ia in kinks:  # the partner coordinate at the moved centre too, on the same side
        pts[:, [1 + 2 * iu, 2 + 2 * iu], ia] = c[:, [ia]]
        pts[:, [1 + 2 * ia, 2 + 2 * ia], iu] = c[:, [iu]]
    pts[:, 1 + 2 * j, j] += h
    pts[:, 2 + 2 * j, j] -= h
    return pts, h


def _second_stencil(z, lo, hi, eps, pairs, kinks=np.zeros((0, 2), int), gap=1.0):
    """Points for the second differences of `pairs` (n, 2) around c = z shifted inside [lo, hi] and
    apart from the `kinks` by gap·(h_u + h_a) (`_apart_from_kinks`).

    Returns (points (K, S, d), steps (K, d), axis coordinates, mixed pairs): point 0 is c, then
    c ± h_a e_a for each axis coordinate a, then c + h_a e_a + h_b e_b and c − h_a e_a − h_b e_b for
    each mixed pair a < b.
    """
    h = eps * np.maximum(1.0, np.abs(z))
    c = _apart_from_kinks(z, np.clip(z, lo + h, hi - h), h, kinks, lo, hi, gap)
    axis = np.unique(pairs)
    mixed = pairs[pairs[:, 0] != pairs[:, 1]]
    K, d = z.shape
    pts = np.repeat(c[:, None, :], 1 + 2 * len(axis) + 2 * len(mixed), axis=1)
    i = np.arange(len(axis))
    pts[:, 1 + 2 * i, axis] += h[:, axis]
    pts[:, 2 + 2 * i, axis] -= h[:, axis]
    base = 1 + 2 * len(axis)
    for s, sign in ((0, 1.0), (1, -1.0)):
        rows = base + 2 * np.arange(len(mixed)) + s
        for col in (0, 1):
            pts[:, rows, mixed[:, col]] += sign * h[:, mixed[:, col]]
    return pts, h, axis, mixed


def _second_differences(g2, h, pairs, axis):
    """∂²g/∂z_a∂z_b (K, npairs, ng) for `pairs` from g at the points of `_second_stencil` (K, S, ng)
    with steps h (K, d) and axis coordinates `axis`."""
    K, n_axis = len(g2), len(axis)
    gc = g2[:, 0]
    plus, minus = g2[:, 1:1 + 2 * n_axis:2], g2[:, 2:2 + 2 * n_axis:2]  # (K, n_axis, ng)
    at = {a: i for i, a in enumerate(axis)}
    Hpair = np.empty((K, len(pairs), g2.shape[2]))
    diag = pairs[:, 0] == pairs[:, 1]
    ia = np.array([at[a] for a in pairs[:, 0]])
    ib = np.array([at[b] for b in pairs[:, 1]])
    ha, hb = h[:, pairs[:, 0]], h[:, pairs[:, 1]]
    Hpair[:, diag] = (plus[:, ia[diag]] - 2 * gc[:, None] + minus[:, ia[diag]]) / ha[:, diag, None] ** 2
    base = 1 + 2 * n_axis
    pp, mm = g2[:, base::2], g2[:, base + 1::2]  # (K, n_mixed, ng), in the order of the mixed pairs
    off = ~diag
    Hpair[:, off] = (pp - plus[:, ia[off]] - plus[:, ib[off]] + 2 * gc[:, None] - minus[:, ia[off]]
                     - minus[:, ib[off]] + mm) / (2 * ha[:, off, None] * hb[:, off, None])
    return Hpair


def _minmod(a, b):
    """The one of a, b smaller in magnitude where they share a sign, else 0 (elementwise)."""
    return np.where(a * b > 0, np.where(np.abs(a) < np.abs(b), a, b), 0.0)


class FiniteDifferenceDynamics(Dynamics):
    """f, A, B, C, G of an `MjSystem` with `MotorNoise`, evaluated by batched finite differences.

    Shapes for K nodes: f (K, nx), A (K, nx, nx), B (K, nx, nu), C (K, nx, nxi), G (K, nx, nw),
    nw = 2·nu + ntau, ntau = nv joint-torque channels under joint-torque noise, else 0.
    """

    name = "mujoco"
    # Ipopt's default tolerance, as for exact derivatives: the NLP's values are MuJoCo's own and its
    # gradient is accurate to ~1e-10 relative (centred first differences; benchmarks/bench_wrist.py)
    tolerance = 1e-8
    hessians = ("taylor", "exact", "gauss-newton", "adaptive", "lbfgs")  # "exact": third derivatives by differences of H

    def __init__(self, system: MjSystem, noise: MotorNoise = MotorNoise(), eps=1e-5, eps2=EPS2, eps3=1e-3,
                 warn_switching: bool = True):
        """warn_switching: warn (mjsystem.SwitchingMuscleWarning) where the model has a <muscle> whose
        tausmooth is 0, whose own ctrl these dynamics command: the effort-optimal command of that ctrl
        chatters and no collocation solve of it converges; False where the caller commands those
        muscles by pulses (dynamics.pulsed.pulsed_problem, as a study file does: usooc_mj.build and
        usooc_mj.studyfile pass it) or differences the written ctrl on purpose. Kept by
        `with_noise_scaled`."""
        self.system, self.noise, self.eps, self.eps2, self.eps3 = system, noise, eps, eps2, eps3
        self.warn_switching = bool(warn_switching)
        self.nx, self.nu, self.nxi, self.ny = system.nx, system.nu, system.nxi, system.ny
        self.ntau = noise.joint_dofs(system.nv)
        self.nw = 2 * system.nu + self.ntau
        self.ctrl_lo, self.ctrl_hi = system.ctrl_lo, system.ctrl_hi
        self.state_lo, self.state_hi = system.state_lo, system.state_hi
        self.state_names = system.state_names
        self.control_names = system.control_names
        self.rows_evaluated = 0  # mj_forward rows so far (benchmarks read it)
        # (u, a) coordinates of z of every muscle that switches its time constant at u = a
        self.kinks = np.array([(self.nx + i, system.act_index[i]) for i in unsmoothed_muscles(system.model)],
                              int).reshape(-1, 2)
        if self.warn_switching and len(self.kinks):
            names = ", ".join(system.control_names[u - self.nx] for u in self.kinks[:, 0])
            warnings.warn(
                f"FiniteDifferenceDynamics on {system.model_path.name}: the <muscle> actuators {names} have "
                "tausmooth 0, and these dynamics command their ctrl as written, whose effort-optimal command "
                "chatters (fast pulses are cheaper than a steady command), so no collocation solve of it "
                "converges (docs/solver.md, \"Why no solve converges on MuJoCo's muscles as written\"). What a "
                "study file builds commands them by pulses: usooc_mj.dynamics.pulsed.pulsed_problem(problem) "
                "(docs/python.md); pass warn_switching=False where you wrap these dynamics so or want the "
                "written ctrl", SwitchingMuscleWarning, stacklevel=2)

    def with_noise_scaled(self, factor: float) -> "FiniteDifferenceDynamics":
        """The same model and steps under the motor noise scaled by `factor` (G → factor·G), and the same
        warn_switching (it warns again only where that is on)."""
        return FiniteDifferenceDynamics(self.system, self.noise.scaled(factor), self.eps, self.eps2, self.eps3,
                                        warn_switching=self.warn_switching)

    def describe(self, t) -> dict:
        """Its steps, noise and MjSystem (usooc_mj.fingerprint.describe_system), on the grid t (s)."""
        return {"type": "FiniteDifferenceDynamics", "eps": canonical(self.eps), "eps2": canonical(self.eps2),
                "eps3": canonical(self.eps3), "noise": canonical(self.noise), "system": describe_system(self.system, t)}

    def _bounds(self):
        """(lo, hi) of z = (x, u, ξ, τ), each (nz,): ξ and the torque channels τ are unbounded."""
        free = np.full(self.nxi + self.ntau, np.inf)
        lo = np.concatenate([self.state_lo, self.ctrl_lo, -free])
        hi = np.concatenate([self.state_hi, self.ctrl_hi, free])
        return lo, hi

    def _evaluate(self, t, pts):
        """g = (f, y) at the stencil points pts (K, S, nz) of nodes at times t (K,): (K, S, ng)."""
        K, S, _ = pts.shape
        nx, nxu = self.nx, self.nx + self.nu
        flat = pts.reshape(K * S, -1)
        self.rows_evaluated += K * S
        qfrc = flat[:, nxu + self.nxi:] if self.ntau else None
        f, y = self.system.evaluate(np.repeat(t, S), flat[:, :nx], flat[:, nx:nxu], flat[:, nxu:nxu + self.nxi], qfrc)
        return np.concatenate([f, y], axis=1).reshape(K, S, nx + self.ny)

    def taylor(self, t, x, u, xi, pattern: CurvaturePattern = None, first=None):
        """g0 = g(z) (K, ng), J = ∂g/∂z (K, ng, nz) and, on `pattern`, H = ∂²g/∂z² (K, pattern.size), for
        g = (f, y) and z = (x, u, ξ, τ) at K nodes: t (K,), x (K, nx), u (K, nu), xi (K, nxi), and
        the ntau torque channels τ = 0 (N·m on a hinge; module docstring), nz = nx + nu + nxi + ntau.

        Without a pattern H is (K, 0). first: (g0, J) already computed at these nodes, so that only
        the second differences are evaluated. Every evaluation is one mj_forward row of one batch.
        """
        t, x, u, xi = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (t, x, u, xi))
        K = len(t)
        z = self._point(x, u, xi.reshape(K, self.nxi))
        lo, hi = self._bounds()
        second = pattern is not None and pattern.size > 0
        parts = []
        if first is None:
            pts1, h1 = _stencil(z, lo, hi, self.eps, self.kinks)
            parts.append(pts1)
        if second:
            pairs, which = pattern.pairs()
            pts2, h2, axis, mixed = _second_stencil(z, lo, hi, self.eps2, pairs, self.kinks)
            parts.append(pts2)
        g = self._evaluate(t, np.concatenate(parts, axis=1)) if parts else None
        if first is None:
            S1 = pts1.shape[1]
            g0 = g[:, 0]
            J = np.swapaxes((g[:, 1:S1:2] - g[:, 2:S1:2]) / (2 * h1[:, :, None]), 1, 2)
        else:
            S1 = 0
            g0, J = first
        if not second:
            return g0, J, np.zeros((K, 0 if pattern is None else pattern.size))
        return g0, J, _second_differences(g[:, S1:], h2, pairs, axis)[:, which, pattern.out]

    def jacobian_curvature(self, t, x, u, xi, pattern: CurvaturePattern, W):
        """Σ_ic W_ic ∂²J_ic/∂z_a∂z_b for a, b over (x, u): (K, nx + nu, nx + nu), symmetric, at K nodes
        (t, x, u, xi as for `taylor`), J = ∂g/∂z and W (K, ng, nz) a weight on each of its entries.

        With W the Lagrangian's derivative in J this is what the "taylor" Hessian drops: the
        third derivatives of g, T_icab = ∂H_iab/∂z_c, by differences of H = ∂²g/∂z_a∂z_b (the
        pattern's (x, u) pairs, second stencil at step eps3) at the node and at the node moved by
        ±h_c along each column c of J that W weights. Of the two one-sided differences the smaller is
        taken where they agree in sign and 0 where they do not (minmod): across a kink of a MuJoCo
        curve between the points (the force–velocity curve at zero fibre velocity) the centred one
        would return the jump of H over 2h_c. Each row is one mj_forward of one batch: (1 + 2·columns)
        second stencils a node.
        """
        t, x, u, xi = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (t, x, u, xi))
        K, nxu = len(t), self.nx + self.nu
        pattern = pattern.select(pattern.b < nxu)  # a ≤ b: both in (x, u)
        block = np.zeros((K, nxu, nxu))
        columns = np.flatnonzero(np.abs(W).max(axis=(0, 1)) > 0)
        if pattern.size == 0 or len(columns) == 0:
            return block
        pairs, which = pattern.pairs()
        z = self._point(x, u, xi.reshape(K, self.nxi))
        lo, hi = self._bounds()
        h = self.eps3 * np.maximum(1.0, np.abs(z))
        # every point and its stencil inside the range and on the node's side of each kink
        centre = _apart_from_kinks(z, np.clip(z, lo + 2.5 * h, hi - 2.5 * h), h, self.kinks, lo, hi, gap=2.5)
        centres = np.repeat(centre[:, None, :], 1 + 2 * len(columns), axis=1)
        j = np.arange(len(columns))
        centres[:, 1 + 2 * j, columns] += h[:, columns]
        centres[:, 2 + 2 * j, columns] -= h[:, columns]
        C = centres.shape[1]
        pts, h2, axis, _ = _second_stencil(centres.reshape(K * C, -1), lo, hi, self.eps3, pairs)  # inside the gap
        g = self._evaluate(np.repeat(t, C), pts)
        H = _second_differences(g, h2, pairs, axis)[:, which, pattern.out].reshape(K, C, pattern.size)
        hc = h[:, columns, None]
        T = _minmod((H[:, 1::2] - H[:, :1]) / hc, (H[:, :1] - H[:, 2::2]) / hc)  # (K, columns, entries)
        weighted = np.einsum("kce,kec->ke", T, W[:, pattern.out][:, :, columns])
        np.add.at(block, (slice(None), pattern.a, pattern.b), weighted)
        off = pattern.a != pattern.b
        np.add.at(block, (slice(None), pattern.b[off], pattern.a[off]), weighted[:, off])
        return block

    def without_switch(self, actuators) -> "FiniteDifferenceDynamics":
        """The same dynamics whose stencils no longer keep off the switch of the muscles `actuators`
        (indices): for a caller that writes those muscles' activation rows itself and differences only
        the rest (dynamics.pulsed), so that no stencil centre of the mechanics is moved for them."""
        other = copy.copy(self)
        other.kinks = self.kinks[~np.isin(self.kinks[:, 0], self.nx + np.asarray(actuators, int))]
        return other

    def _point(self, x, u, xi):
        """z = (x, u, ξ, τ = 0) of K nodes (K, nz)."""
        return np.concatenate([x, u, xi, np.zeros((len(x), self.ntau))], axis=1)

    def derivatives(self, t, x, u, xi) -> Linearization:
        """The linearisation at K nodes: t (K,), x (K, nx), u (K, nu), xi (K, nxi)."""
        g0, J, _ = self.taylor(t, x, u, xi)
        nx, nxu, nxi = self.nx, self.nx + self.nu, self.nxi
        B = J[:, :nx, nx:nxu]
        G = self.noise.diffusion(B, u, self.system.act_index, J[:, :nx, nxu + nxi:])
        return Linearization(f=g0[:, :nx], A=J[:, :nx, :nx], B=B, C=J[:, :nx, nxu:nxu + nxi], G=G,
                             y=g0[:, nx:], Cy=J[:, nx:, :nx], Ey=J[:, nx:, nxu:nxu + nxi], Dy=J[:, nx:, nx:nxu])

    def curvature_pattern(self, t, x, u, xi, noise_factor=100.0):
        """The second derivatives of (f, y) that are non-zero at any of the probe rows (t, x, u, xi).

        Every pair of `taylor.full_pattern` is differenced, the torque channels τ counted as components
        of ξ (so the (x or u, τ) pairs are in); an entry counts as non-zero where it exceeds
        `noise_factor` times the round-off of its stencil, ε·max|g_i|/(h_a h_b) (about 1e-8 of the
        output's scale), at some probe.
        """
        full = full_pattern(self.nx + self.ny, self.nx, self.nu, self.nxi + self.ntau)
        g0, _, H = self.taylor(t, x, u, xi, full)
        z = self._point(x, u, np.reshape(xi, (len(t), self.nxi)))
        h = self.eps2 * np.maximum(1.0, np.abs(z))
        floor = noise_factor * np.finfo(float).eps * np.abs(g0).max(axis=0)[full.out] / (h[:, full.a] * h[:, full.b])
        return full.select(np.any(np.abs(H) > np.maximum(floor, 1e-300), axis=0))

    def node_model(self, t_grid, xi, hessian, probe, closed_form_rows=()):
        """The `NodeModel` of the nodes t_grid at ξ = xi: a Taylor model by finite differences, with the
        curvature pattern detected at the probe path (X (K, nx), U (K, nu)) and at that path
        perturbed by 1 % (seeded), so that a pair that vanishes on the probe path alone is not missed.
        Every Hessian mode needs the second derivatives: the Jacobian of the covariance defects holds
        ∂A/∂z; `hessian` only decides whether Ipopt is given the Lagrangian's Hessian. The layout's ξ
        is the problem's followed by the torque channels τ (`TaylorNodeModel`'s channels), whose
        columns of ∂f/∂z give G's joint-torque columns with their derivatives in x. closed_form_rows:
        rows of f that the caller replaces (dynamics.pulsed), whose second derivatives are not
        differenced."""
        t_grid, xi = np.asarray(t_grid, float), np.asarray(xi, float).reshape(self.nxi)
        K = len(t_grid)
        xis = np.tile(xi, (K, 1))
        X, U = (np.asarray(a, float) for a in probe)
        rng = np.random.default_rng(0)
        lo, hi = self._bounds()
        z = np.concatenate([X, U], axis=1)
        dz = 1e-2 * np.maximum(1.0, np.abs(z)) * rng.uniform(-1, 1, z.shape)
        zp = np.clip(z + dz, lo[:self.nx + self.nu] + 1e-3, hi[:self.nx + self.nu] - 1e-3)
        zs = np.concatenate([z, zp])
        pattern = self.curvature_pattern(np.tile(t_grid, 2), zs[:, :self.nx], zs[:, self.nx:], np.tile(xis, (2, 1)))
        pattern = pattern.select(~np.isin(pattern.out, np.asarray(closed_form_rows, int)))
        layout = TaylorLayout(self.nx, self.nu, self.nxi + self.ntau, self.ny, pattern)

        def compute(x, u, second_order, first=None):
            g0, J, H = self.taylor(t_grid, x, u, xis, pattern if second_order else None, first)
            return g0, J, H if second_order else np.zeros((K, pattern.size))

        def third(x, u, W):
            return self.jacobian_curvature(t_grid, x, u, xis, pattern, W)

        act_index = self.system.act_index
        return TaylorNodeModel(layout, t_grid, xi, compute,
                               lambda x, u, B, Btau, t: self.noise.node_diffusion(B, u, act_index, Btau),
                               channels=self.ntau, third=third if hessian == "exact" else None)
