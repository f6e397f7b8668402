"""A collocation NLP whose model enters as numbers per node, given to Ipopt through CasADi callbacks.

The NLP has K nodes of n variables each, w = (z_0, …, z_N), and per node parameters p_k that are
computed outside CasADi from z_k (a backend's `NodeModel.parameters`: MuJoCo finite differences, or
exact numbers):

    min  Σ_k c(z_k, p_k, q_k, e_k)
    s.t. d(z_k, z_{k+1}, p_k, p_{k+1}) = 0   (k = 0 … N−1),   lbr_k ≤ r(z_k, p_k) ≤ ubr_k   (k = 0 … N),
         lbt ≤ t(z_N) ≤ ubt,   lbw ≤ w ≤ ubw

c, d, r, t are CasADi SX functions of one node or one interval, written by the transcription in terms
of the node model's expressions, so that at the point where p was computed they have the model's
values and its first and second derivatives in z. Their Jacobians and Hessians are taken once,
symbolically, per interval and per node; at each iterate they are evaluated for all intervals at
once (a mapped CasADi function), and their nonzeros are scattered into the global sparse matrices
by a constant summing matrix, inside one compiled function per matrix. No derivative is taken through a callback: CasADi's chain rule around
the MuJoCo evaluations is gone, and Ipopt gets ∇f, ∂g/∂w and, unless the mode is L-BFGS, the Hessian
of the Lagrangian σ∇²f + Σ λ_i ∇²g_i.

Where p carries derivatives whose own curvature the expressions lack (a Taylor model's J, linear in
δ: `NodeModel.third_order`), the Hessian also gets, per node, Σ_j W_j ∂²p_j/∂z² with W = ∂L/∂p the
Lagrangian's derivative in that node's parameters (taken symbolically, like the rest), computed by
the caller's `curvature` (MuJoCo: third differences): the exact Hessian, not the Taylor model's.

Where the cost is written as a sum of squares, c = ‖ρ(z, p, q, e)‖² plus terms without curvature of
their own (`residual`), the NLP also has the Gauss–Newton Hessian σ Σ_k 2 J_ρkᵀ J_ρk, J_ρ = ∂ρ/∂z:
positive semidefinite by construction, with no constraint curvature. What Ipopt gets is
a·(the Lagrangian's Hessian) + b·(the Gauss–Newton one), (a, b) chosen per evaluation by the
solver's `HessianWeights` (Newton (1, 0), Gauss–Newton (0, 1), or a switch between them within
one solve), from one compiled function on the union of both sparsities.

Variables are scaled: Ipopt sees w̃ = w / s.
"""

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import interrupt


@dataclass
class Timings:
    """Seconds spent per kind of work during a solve, and how often each oracle was called."""

    parameters: float = 0.0   # the node model's numbers (MuJoCo rows)
    assembly: float = 0.0     # mapped CasADi functions and the scatter into sparse matrices
    calls: dict = field(default_factory=dict)

    def count(self, name):
        self.calls[name] = self.calls.get(name, 0) + 1


def _sx_nonzeros(expr):
    """(nonzeros as a dense column, rows, cols) of a sparse SX (or MX) matrix."""
    rows, cols = expr.sparsity().get_triplet()
    return ca.vec(expr.nz[:]) if expr.nnz() else type(expr)(0, 1), np.array(rows, int), np.array(cols, int)


class _Scatter:
    """Where blocks of local nonzeros (placed at row/column offsets) go in one global sparse matrix:
    its sparsity, the rows and columns of its nonzeros (CasADi's column-major order), and the
    constant 0/1 matrix that sums the local nonzeros into the global ones (positions that repeat,
    such as a node shared by two intervals, are added)."""

    def __init__(self, shape, rows, cols):
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        keys = cols.astype(np.int64) * shape[0] + rows
        unique, index = np.unique(keys, return_inverse=True)
        self.rows, self.cols = unique % shape[0], unique // shape[0]
        self.sparsity = ca.Sparsity.triplet(shape[0], shape[1], self.rows.tolist(), self.cols.tolist())
        self.nnz = len(unique)
        gather = ca.Sparsity.triplet(self.nnz, len(index), index.ravel().tolist(), list(range(len(index))))
        self._sum = ca.DM(gather, 1.0)

    def assemble(self, local, row_scale, col_scale):
        """The global matrix (MX) from the local nonzeros (MX column), each entry (i, j) scaled by
        row_scale[i]·col_scale[j]."""
        nz = ca.mtimes(self._sum, local) * row_scale[self.rows.tolist()] * col_scale[self.cols.tolist()]
        return ca.sparsity_cast(nz, self.sparsity)


class CollocationNLP:
    """The NLP of the module docstring; `ipopt` gives Ipopt on it.

    interval: SX Function (z0, z1, p0, p1) → d (nd); node_cost: SX Function (z, p, q, e) → c (scalar),
    q_k the quadrature weight and e_k 1 at the last node (0 elsewhere); terminal: SX Function
    (z) → t (nt) or None; path: SX Function (z, p) → r (nr) or None, constrained at every node (its
    bounds, per node, are the caller's: ±inf where a row does not apply). parameters(Z (n, K),
    second_order) → (K, npar); second_order=False where only values are needed (Ipopt's trial
    points), True for every derivative (the derivatives of d involve those of A, i.e. second
    derivatives of f). weights: q (K,). The constraint vector is (d_0, …, d_{N−1}, r_0, …, r_N, t).
    curvature: None, or (curve, index) with curve(Z (n, K), W (K, npar)) → (K, m, m) the curvature of
    the parameters themselves weighted by W (module docstring) in the node variables `index` (m,
    ascending). residual: None, or an SX Function (z, p, q, e) → ρ whose squared norm is the part of
    node_cost that has curvature (module docstring): the Gauss–Newton Hessian.
    """

    def __init__(self, interval, node_cost, terminal, parameters, weights, path=None, curvature=None,
                 residual=None):
        self.terminal, self.parameters, self.path, self.curvature = terminal, parameters, path, curvature
        self.q = np.asarray(weights, float)
        self.K = K = len(self.q)
        self.N = N = K - 1
        self.e = np.zeros(K)
        self.e[-1] = 1.0
        self.n = n = interval.size1_in(0)
        self.nd = nd = interval.size1_out(0)
        self.nt = nt = terminal.size1_out(0) if terminal is not None else 0
        self.nr = nr = path.size1_out(0) if path is not None else 0
        self.timings = Timings()
        self._cache = {}

        z0, z1, p0, p1 = (ca.SX.sym(s, interval.size1_in(i)) for i, s in enumerate(("z0", "z1", "p0", "p1")))
        zz = ca.vertcat(z0, z1)
        d = interval(z0, z1, p0, p1)
        jd, jr, jc = _sx_nonzeros(ca.jacobian(d, zz))
        lam = ca.SX.sym("lam", nd)
        hd, hr, hc = _sx_nonzeros(ca.triu(ca.hessian(ca.dot(lam, d), zz)[0]))
        ins = [z0, z1, p0, p1]
        self._d = interval.map(N)
        self._jd = ca.Function("interval_jacobian", ins, [jd]).map(N)
        self._hd = ca.Function("interval_hessian", ins + [lam], [hd]).map(N)

        z, p = ca.SX.sym("z", n), ca.SX.sym("p", node_cost.size1_in(1))
        q, e, sigma = ca.SX.sym("q"), ca.SX.sym("e"), ca.SX.sym("sigma")
        c = node_cost(z, p, q, e)
        hc_nz, hcr, hcc = _sx_nonzeros(ca.triu(ca.hessian(sigma * c, z)[0]))
        self._c = node_cost.map(K)
        self._gc = ca.Function("node_gradient", [z, p, q, e], [ca.gradient(c, z)]).map(K)
        self._hc = ca.Function("node_hessian", [z, p, q, e, sigma], [hc_nz]).map(K)

        jac_rows, jac_cols = [jr + k * nd for k in range(N)], [jc + k * n for k in range(N)]
        hess_rows = [hr + k * n for k in range(N)] + [hcr + k * n for k in range(K)]
        hess_cols = [hc + k * n for k in range(N)] + [hcc + k * n for k in range(K)]
        self.residual = residual
        if residual is not None:
            J_rho = ca.jacobian(residual(z, p, q, e), z)
            hg_nz, hgr, hgc = _sx_nonzeros(ca.triu(2 * sigma * (J_rho.T @ J_rho)))
            self._hg = ca.Function("node_gauss_newton", [z, p, q, e, sigma], [hg_nz]).map(K)
            hess_rows += [hgr + k * n for k in range(K)]
            hess_cols += [hgc + k * n for k in range(K)]
        if path is not None:
            r = path(z, p)
            jr_nz, jrr, jrc = _sx_nonzeros(ca.jacobian(r, z))
            lr = ca.SX.sym("lr", nr)
            hr_nz, hrr, hrc = _sx_nonzeros(ca.triu(ca.hessian(ca.dot(lr, r), z)[0]))
            self._r = path.map(K)
            self._jr = ca.Function("path_jacobian", [z, p], [jr_nz]).map(K)
            self._hr = ca.Function("path_hessian", [z, p, lr], [hr_nz]).map(K)
            jac_rows += [jrr + N * nd + k * nr for k in range(K)]
            jac_cols += [jrc + k * n for k in range(K)]
            hess_rows += [hrr + k * n for k in range(K)]
            hess_cols += [hrc + k * n for k in range(K)]
        if curvature is not None:  # ∂L/∂p of each node: its intervals', its cost's and its path rows' parts
            index = np.asarray(curvature[1], int)
            if np.any(np.diff(index) <= 0):
                raise ValueError("the curvature's node variables must be ascending")
            self._tri = np.triu_indices(len(index))
            self._wd = ca.Function("interval_parameter_weights", ins + [lam],
                                   [ca.gradient(ca.dot(lam, d), ca.vertcat(p0, p1))]).map(N)
            self._wc = ca.Function("node_parameter_weights", [z, p, q, e, sigma], [ca.gradient(sigma * c, p)]).map(K)
            if path is not None:
                self._wr = ca.Function("path_parameter_weights", [z, p, lr], [ca.gradient(ca.dot(lr, r), p)]).map(K)
            hess_rows += [index[self._tri[0]] + k * n for k in range(K)]
            hess_cols += [index[self._tri[1]] + k * n for k in range(K)]
        if terminal is not None:
            t = terminal(z)
            jt, jtr, jtc = _sx_nonzeros(ca.jacobian(t, z))
            lt = ca.SX.sym("lt", nt)
            ht, htr, htc = _sx_nonzeros(ca.triu(ca.hessian(ca.dot(lt, t), z)[0]))
            self._jt = ca.Function("terminal_jacobian", [z], [jt])
            self._ht = ca.Function("terminal_hessian", [z, lt], [ht])
            jac_rows.append(jtr + N * nd + K * nr)
            jac_cols.append(jtc + N * n)
            hess_rows.append(htr + N * n)
            hess_cols.append(htc + N * n)
        self.n_var, self.n_con = n * K, nd * N + nr * K + nt
        self.jacobian = _Scatter((self.n_con, self.n_var), jac_rows, jac_cols)
        self.hessian = _Scatter((self.n_var, self.n_var), hess_rows, hess_cols)
        self.var_scale = np.ones(self.n_var)

        # the global sparse ∂g/∂w and triu ∇²L as one compiled function each of (Z, P, …, scale)
        Z, P = ca.MX.sym("Z", n, K), ca.MX.sym("P", p.shape[0], K)
        L, LT, sig, S = ca.MX.sym("lam", nd, N), ca.MX.sym("lam_t", nt), ca.MX.sym("sigma"), ca.MX.sym("s", self.n_var)
        LR = ca.MX.sym("lam_r", nr, K)
        CV = ca.MX.sym("curvature", len(self._tri[0]) if curvature is not None else 0, K)
        newton, gauss_newton = ca.MX.sym("newton"), ca.MX.sym("gauss_newton")  # the weights a, b
        args = (Z[:, :-1], Z[:, 1:], P[:, :-1], P[:, 1:])
        Q, E = ca.DM(self.q).T, ca.DM(self.e).T
        jac_local = [ca.vec(self._jd(*args))]
        hess_local = [newton * ca.vec(self._hd(*args, L)), newton * ca.vec(self._hc(Z, P, Q, E, sig))]
        if residual is not None:
            hess_local.append(gauss_newton * ca.vec(self._hg(Z, P, Q, E, sig)))
        if path is not None:
            jac_local.append(ca.vec(self._jr(Z, P)))
            hess_local.append(newton * ca.vec(self._hr(Z, P, LR)))
        if curvature is not None:
            hess_local.append(newton * ca.vec(CV))
        if terminal is not None:
            jac_local.append(self._jt(Z[:, -1]))
            hess_local.append(newton * self._ht(Z[:, -1], LT))
        ones = ca.DM.ones(self.n_con)
        self._jacobian = ca.Function("constraint_jacobian", [Z, P, S],
                                     [self.jacobian.assemble(ca.vertcat(*jac_local), ones, S)])
        self._hessian = ca.Function("lagrangian_hessian", [Z, P, L, LR, LT, sig, CV, S, newton, gauss_newton],
                                    [self.hessian.assemble(ca.vertcat(*hess_local), S, S)])

    # -- evaluation at a point (unscaled w) ------------------------------------------------------------
    def _point(self, w, second_order):
        """(Z (n, K), P (npar, K), memo) at w; P computed once per point and order, and each oracle's
        result kept in memo (Ipopt asks for f, g and their derivatives at a point more than once)."""
        key = (w.tobytes(), second_order)
        if key not in self._cache:
            if len(self._cache) > 4:
                self._cache.clear()
            Z = w.reshape(self.K, self.n).T
            start = time.perf_counter()
            P = ca.DM(np.asarray(self.parameters(Z, second_order), float).T)  # converted once per point
            self.timings.parameters += time.perf_counter() - start
            self._cache[key] = (Z, P, {})
            if second_order:  # the second-order numbers also serve every first-order request there
                self._cache[(w.tobytes(), False)] = self._cache[key]
        return self._cache[key]

    def _memo(self, name, w, second_order, compute):
        Z, P, memo = self._point(w, second_order)
        if name not in memo:
            start = time.perf_counter()
            memo[name] = compute(Z, P)
            self.timings.assembly += time.perf_counter() - start
        return memo[name]

    def _interval_args(self, Z, P):
        return Z[:, :-1], Z[:, 1:], P[:, :-1], P[:, 1:]

    def objective(self, w):
        return self._memo("f", w, False, lambda Z, P: float(ca.sum2(self._c(Z, P, self.q[None], self.e[None]))))

    def constraints(self, w):
        def compute(Z, P):
            parts = [np.array(self._d(*self._interval_args(Z, P))).ravel(order="F")]
            if self.path is not None:
                parts.append(np.array(self._r(Z, P)).ravel(order="F"))
            if self.terminal is not None:
                parts.append(np.array(self.terminal(Z[:, -1])).ravel())
            return np.concatenate(parts)
        return self._memo("g", w, False, compute)

    def gradient(self, w):
        return self._memo("grad_f", w, True,
                          lambda Z, P: np.array(self._gc(Z, P, self.q[None], self.e[None])).ravel(order="F"))

    def constraint_jacobian(self, w, scale=None):
        """∂g/∂w (sparse DM, `self.jacobian.sparsity`), its columns multiplied by `scale` (n_var,)
        if given (∂g/∂w̃ for w = scale ⊙ w̃)."""
        scale = np.ones(self.n_var) if scale is None else scale
        return self._memo(("jac_g", scale.tobytes()), w, True, lambda Z, P: self._jacobian(Z, P, scale))

    def lagrangian_hessian(self, w, sigma, lam, scale=None, weights=(1.0, 0.0)):
        """The upper triangle of a (σ∇²f + Σ λ_i ∇²g_i) + b σ Σ_k 2 J_ρkᵀ J_ρk (sparse DM,
        `self.hessian.sparsity`) for weights = (a, b), the second term the Gauss–Newton Hessian (needs
        `residual`), entry (i, j) multiplied by scale_i·scale_j if `scale` is given."""
        newton, gauss_newton = (float(v) for v in weights)
        if gauss_newton and self.residual is None:
            raise ValueError("a Gauss–Newton Hessian needs the cost as a sum of squares (residual)")
        Z, P, _ = self._point(w, True)
        scale = np.ones(self.n_var) if scale is None else scale
        n_defects, n_path = self.nd * self.N, self.nr * self.K
        L = lam[:n_defects].reshape(self.N, self.nd).T
        LR = lam[n_defects:n_defects + n_path].reshape(self.K, self.nr).T
        curvature = ca.DM(0, self.K)
        if self.curvature is not None and not newton:
            curvature = ca.DM(len(self._tri[0]), self.K)
        elif self.curvature is not None:
            start = time.perf_counter()
            W = self._parameter_weights(Z, P, L, LR, sigma)
            blocks = self.curvature[0](Z, W)
            self.timings.parameters += time.perf_counter() - start
            curvature = ca.DM(blocks[:, self._tri[0], self._tri[1]].T)
        start = time.perf_counter()
        H = self._hessian(Z, P, L, LR, lam[n_defects + n_path:], sigma, curvature, scale, newton, gauss_newton)
        self.timings.assembly += time.perf_counter() - start
        return H

    def _parameter_weights(self, Z, P, L, LR, sigma):
        """∂L/∂p_k of every node (K, npar): the Lagrangian's derivative in the node's parameters, for
        multipliers L (nd, N) of the defects, LR (nr, K) of the path rows and σ of the cost."""
        npar = P.shape[0]
        wd = np.array(self._wd(*self._interval_args(Z, P), L))
        W = np.array(self._wc(Z, P, self.q[None], self.e[None], sigma))
        W[:, :-1] += wd[:npar]
        W[:, 1:] += wd[npar:]
        if self.path is not None:
            W += np.array(self._wr(Z, P, LR))
        return W.T

    # -- Ipopt -----------------------------------------------------------------------------------------
    def ipopt(self, options, on_iterate=None, hessian_weights=None):
        """A CasADi nlpsol of this NLP in the scaled variables, with every derivative from here.
        options: Ipopt's options (without the "ipopt." prefix); on_iterate(w, f, g): called with every
        iterate w (unscaled) that Ipopt accepts, its objective f and constraints g.
        hessian_weights: a function () → (a, b) asked at every Hessian evaluation
        (`lagrangian_hessian`'s weights); None: the Lagrangian's own, (1, 0)."""
        callbacks = [_Oracle(self, kind) for kind in ("nlp", "grad_f", "jac_g")]
        opts = {"grad_f": callbacks[1], "jac_g": callbacks[2], "print_time": False,
                "ipopt": dict(options)}
        callbacks.append(_Iterate(self, on_iterate))  # also stops Ipopt on Ctrl-C (usooc_mj.interrupt)
        opts["iteration_callback"] = callbacks[-1]
        if options.get("hessian_approximation", "exact") == "exact":
            callbacks.append(_Oracle(self, "hess_l", hessian_weights))
            opts["hess_lag"] = callbacks[-1]
        solver = ca.nlpsol("usooc", "ipopt", callbacks[0], opts)
        solver._usooc_callbacks = callbacks  # CasADi keeps no reference to Python callbacks
        return solver


class _Oracle(ca.Callback):
    """One of the functions nlpsol calls, in the scaled variables w̃ = w / s."""

    def __init__(self, nlp: CollocationNLP, kind, hessian_weights=None):
        ca.Callback.__init__(self)
        self.nlp, self.kind = nlp, kind
        self.hessian_weights = hessian_weights or (lambda: (1.0, 0.0))
        self.construct(kind, {})

    def get_n_in(self):
        return 4 if self.kind == "hess_l" else 2

    def get_n_out(self):
        return 1 if self.kind == "hess_l" else 2

    def get_name_in(self, i):
        return ["x", "p", "lam_f", "lam_g"][i]

    def get_name_out(self, i):
        return {"nlp": ["f", "g"], "grad_f": ["f", "grad_f_x"], "jac_g": ["g", "jac_g_x"],
                "hess_l": ["hess_gamma_x_x"]}[self.kind][i]

    def get_sparsity_in(self, i):
        nlp = self.nlp
        return [ca.Sparsity.dense(nlp.n_var, 1), ca.Sparsity(0, 1), ca.Sparsity.dense(1, 1),
                ca.Sparsity.dense(nlp.n_con, 1)][i]

    def get_sparsity_out(self, i):
        nlp, dense = self.nlp, ca.Sparsity.dense
        return {"nlp": [dense(1, 1), dense(nlp.n_con, 1)],
                "grad_f": [dense(1, 1), dense(nlp.n_var, 1)],
                "jac_g": [dense(nlp.n_con, 1), nlp.jacobian.sparsity],
                "hess_l": [nlp.hessian.sparsity]}[self.kind][i]

    def eval(self, arg):
        nlp = self.nlp
        nlp.timings.count(self.kind)
        s = nlp.var_scale
        w = np.array(arg[0]).ravel() * s
        if self.kind == "nlp":
            return [nlp.objective(w), nlp.constraints(w)]
        if self.kind == "grad_f":
            return [nlp.objective(w), nlp.gradient(w) * s]
        if self.kind == "jac_g":
            return [nlp.constraints(w), nlp.constraint_jacobian(w, s)]
        return [nlp.lagrangian_hessian(w, float(arg[2]), np.array(arg[3]).ravel(), s, self.hessian_weights())]

    def has_jacobian(self):
        return self.kind == "nlp"  # nlpsol builds its gradient of the Lagrangian from it, once

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = _NlpJacobian(name, self.nlp, inames, onames)
        return self._jac


class _NlpJacobian(ca.Callback):
    """∂(f, g)/∂(x, p) of the scaled NLP: what nlpsol differentiates the NLP callback with."""

    def __init__(self, name, nlp, inames, onames):
        ca.Callback.__init__(self)
        self.nlp, self._inames, self._onames = nlp, inames, onames
        self.construct(name, {})

    def get_n_in(self):
        return 4

    def get_n_out(self):
        return 4

    def get_name_in(self, i):
        return self._inames[i]

    def get_name_out(self, i):
        return self._onames[i]

    def get_sparsity_in(self, i):
        nlp = self.nlp
        return [ca.Sparsity.dense(nlp.n_var, 1), ca.Sparsity(0, 1), ca.Sparsity.dense(1, 1),
                ca.Sparsity.dense(nlp.n_con, 1)][i]

    def get_sparsity_out(self, i):
        nlp = self.nlp
        return [ca.Sparsity.dense(1, nlp.n_var), ca.Sparsity(1, 0), nlp.jacobian.sparsity,
                ca.Sparsity(nlp.n_con, 0)][i]

    def eval(self, arg):
        nlp = self.nlp
        s = nlp.var_scale
        w = np.array(arg[0]).ravel() * s
        return [ca.DM(nlp.gradient(w) * s).T, ca.DM(1, 0), nlp.constraint_jacobian(w, s), ca.DM(nlp.n_con, 0)]


class _Iterate(ca.Callback):
    """nlpsol's iteration callback: hands each accepted iterate, unscaled, with its objective and
    constraints to a function (if any), and asks Ipopt to stop (User_Requested_Stop) once a Ctrl-C
    was caught (usooc_mj.interrupt)."""

    def __init__(self, nlp: CollocationNLP, on_iterate):
        ca.Callback.__init__(self)
        self.nlp, self.on_iterate = nlp, on_iterate
        self.construct("on_iterate", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_sparsity_in(self, i):
        n = {"x": self.nlp.n_var, "f": 1, "g": self.nlp.n_con, "lam_x": self.nlp.n_var,
             "lam_g": self.nlp.n_con, "lam_p": 0}[ca.nlpsol_out(i)]
        return ca.Sparsity.dense(n, 1)

    def eval(self, arg):
        if interrupt.requested():
            return [1]
        if self.on_iterate is not None:
            self.on_iterate(np.array(arg[0]).ravel() * self.nlp.var_scale, float(arg[1]), np.array(arg[2]).ravel())
        return [0]
