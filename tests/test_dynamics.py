"""The MJCF wrist (MuJoCo + finite differences) against Eq. 27-29 written as CasADi expressions; for
the third derivatives the wrist does not have (its A is affine in x), the MJCF pendulum against its
own equations."""

import numpy as np
import pytest

from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.mjsystem import MjSystem
from usooc_mj.studies import wrist

N_POINTS = 120


@pytest.fixture(scope="module")
def backends():
    return wrist.problem(0.5, "mujoco").dynamics, wrist.symbolic_dynamics()


def random_points(rng, n):
    x = np.column_stack([rng.uniform(-1.2, 1.2, n), rng.uniform(-6, 6, n), rng.uniform(0, 1, n), rng.uniform(0, 1, n)])
    u = rng.uniform(0, 1, (n, 2))
    u[: n // 4, 0] = 0.0  # controls on their bounds: the stencil must step inward, not out of ctrlrange
    u[n // 4: n // 2, 1] = 1.0
    t = rng.uniform(0, wrist.T, n)
    xi = rng.uniform(0, 1, (n, 1))
    return t, x, u, xi


def rel_err(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-12)


def test_drift_and_derivatives_match_the_equations(backends, rng):
    mj, sym = backends
    t, x, u, xi = random_points(rng, N_POINTS)
    f_mj, A_mj, B_mj, C_mj, G_mj = mj.derivatives(t, x, u, xi)[:5]
    f_s, A_s, B_s, C_s, G_s = sym.derivatives(t, x, u, xi)[:5]
    for k in range(N_POINTS):  # per point, relative to that point's scale
        assert rel_err(f_mj[k], f_s[k]) <= 1e-9
        assert rel_err(A_mj[k], A_s[k]) <= 1e-5
        assert rel_err(B_mj[k], B_s[k]) <= 1e-5
        assert rel_err(C_mj[k], C_s[k]) <= 1e-5
        assert rel_err(G_mj[k], G_s[k]) <= 1e-5


def test_control_slope_at_the_bounds_is_the_full_slope(backends):
    mj, _ = backends
    x = np.array([[0.0, 0.0, 0.5, 0.5]] * 2)
    u = np.array([[0.0, 1.0], [1.0, 0.0]])
    B = mj.derivatives(np.array([0.1, 0.2]), x, u, np.zeros((2, 1))).B
    np.testing.assert_allclose(B[:, 2, 0], 1 / wrist.RHO, rtol=1e-7)  # not 0 (outward step) nor 1/(2ρ)
    np.testing.assert_allclose(B[:, 3, 1], 1 / wrist.RHO, rtol=1e-7)


def test_second_differences_match_the_symbolic_hessian(backends, rng):
    """The Taylor model's H = ∂²(f, y)/∂z² by the seven-point stencil, against CasADi's exact
    Hessian of Eq. 27-29, on the symbolic backend's structural pattern; controls on their bounds."""
    mj, sym = backends
    t, x, u, xi = random_points(rng, N_POINTS)
    _, _, H_sym = sym.node_model(t, xi[0], "taylor").compute(x, u, True)
    xi_s = np.tile(xi[0], (N_POINTS, 1))
    _, _, H_mj = mj.taylor(t, x, u, xi_s, sym.pattern)
    assert sym.pattern.size == 4  # θ̈'s ∂²/∂θ∂a and ∂²/∂θ'∂a, for each muscle (Eq. 28 · a)
    assert rel_err(H_mj, H_sym) <= 1e-6


def test_detected_curvature_pattern_is_the_structural_one(backends, rng):
    """Differencing every pair at probe points finds exactly the second derivatives that CasADi's
    sparsity says are non-zero: nothing missed (the Jacobian of the defects needs them all) and no
    round-off counted as curvature."""
    mj, sym = backends
    t, x, u, xi = random_points(rng, 20)
    found = mj.curvature_pattern(t, x, u, xi)
    as_set = lambda p: set(zip(p.out.tolist(), p.a.tolist(), p.b.tolist()))
    assert as_set(found) == as_set(sym.pattern)


def test_mujoco_nlp_derivatives_equal_the_symbolic_nlp():
    """The whole NLP — values, ∇f, ∂g/∂w and the Lagrangian's Hessian — assembled from MuJoCo finite
    differences against CasADi's exact derivatives of Eq. 27-29 (A is affine in x for the wrist,
    so the "taylor" Hessian drops nothing and must agree with "exact")."""
    from usooc_mj.solver import initial_guess
    from usooc_mj.transcription import transcribe

    out = {}
    for backend, hessian in (("mujoco", "taylor"), ("symbolic", "exact")):
        problem = wrist.problem(0.5, backend, nodes=10)
        m, P, D, u = initial_guess(problem)
        tr = transcribe(problem, hessian, probe=(m, u))
        nlp = tr.nlp
        w = tr.pack(m, P, D, u) + 1e-3 * np.random.default_rng(0).standard_normal(nlp.n_var)
        lam = np.random.default_rng(1).standard_normal(nlp.n_con)
        J = np.array(nlp.constraint_jacobian(w).full())
        H = np.array(nlp.lagrangian_hessian(w, 1.0, lam).full())
        out[backend] = (np.array([nlp.objective(w)]), nlp.constraints(w), nlp.gradient(w), J, H)
    # measured: 3e-13, 2e-12, 1e-16, 6e-12, 2e-10 (second differences at eps2 = 1e-4)
    for name, a, b, tol in zip(("f", "g", "∇f", "∂g/∂w", "∇²L"), out["mujoco"], out["symbolic"],
                               (1e-10, 1e-10, 1e-10, 1e-9, 1e-8)):
        assert rel_err(a, b) <= tol, name


def _nlp_hessians(study, modes, nodes=10):
    """The Lagrangian's Hessian of `study`'s NLP at α = 0.5 for each (backend, hessian) in modes,
    at one perturbed guess with one set of random multipliers (dense arrays, by mode)."""
    from usooc_mj.solver import initial_guess
    from usooc_mj.transcription import transcribe

    out = {}
    for backend, hessian in modes:
        problem = study.problem(0.5, backend, nodes=nodes)
        m, P, D, u = initial_guess(problem)
        tr = transcribe(problem, hessian, probe=(m, u))
        w = tr.pack(m, P, D, u) + 1e-2 * np.random.default_rng(0).standard_normal(tr.nlp.n_var)
        lam = np.random.default_rng(1).standard_normal(tr.nlp.n_con)
        out[backend, hessian] = np.array(tr.nlp.lagrangian_hessian(w, 1.0, lam).full())
    return out


def test_mujoco_exact_hessian_holds_the_third_derivatives_the_gauss_newton_one_drops():
    """The pendulum's A holds m g lc cos θ / I, so its covariance defects have third derivatives of f
    (times P and their multipliers): MuJoCo's "exact" Hessian, which adds them by differences of the
    second differences, is CasADi's exact Hessian of the same equations; the "taylor" one is
    not (the check could fail both ways)."""
    from usooc_mj.studies import pendulum

    H = _nlp_hessians(pendulum, (("mujoco", "exact"), ("mujoco", "taylor"), ("symbolic", "exact")))
    exact = H["symbolic", "exact"]
    # measured: 2.0e-5 (one-sided third differences at eps3 = 1e-3) and 0.10
    assert rel_err(H["mujoco", "exact"], exact) <= 1e-4
    assert rel_err(H["mujoco", "taylor"], exact) >= 1e-2


def test_joint_stiffness_is_ks_times_total_activation(rng):
    system = wrist.system()
    t = rng.uniform(0, wrist.T, 20)
    x = np.column_stack([rng.uniform(-1, 1, 20), rng.uniform(-3, 3, 20), rng.uniform(0, 1, 20), rng.uniform(0, 1, 20)])
    K = system.joint_stiffness(t, x)[:, 0, 0]
    np.testing.assert_allclose(K, wrist.KS * (x[:, 2] + x[:, 3]), rtol=1e-7)  # Eq. 28


def test_intrinsic_stiffness_is_the_whole_stiffness_on_fixed_tendons(rng):
    """The wrist's tendons have constant moment arms, so −Rᵀ diag(∂F/∂L) R is all of −∂τ/∂q: Eq. 28's
    ks·(a1 + a2), at times where the rest point moves (the reference's gain offsets are applied)."""
    system = wrist.system()
    t = rng.uniform(0, wrist.T, 20)
    x = np.column_stack([rng.uniform(-1, 1, 20), rng.uniform(-3, 3, 20), rng.uniform(0, 1, 20), rng.uniform(0, 1, 20)])
    K_m = system.intrinsic_stiffness(t, x)[:, 0, 0]
    np.testing.assert_allclose(K_m, wrist.KS * (x[:, 2] + x[:, 3]), rtol=1e-6)  # Eq. 28



MUSCLE = """
<mujoco>
  <worldbody>
    <body>
      <joint name="hinge" type="hinge" axis="0 0 1" range="-1 1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
    </body>
  </worldbody>
  <tendon><fixed name="t"><joint joint="hinge" coef="0.02"/></fixed></tendon>
  <actuator><muscle name="muscle" tendon="t" ctrlrange="0 1" tausmooth="0.2"/></actuator>
</mujoco>
"""


def test_curvature_in_u_of_a_mujoco_muscle_is_found_and_right(tmp_path, rng):
    """MuJoCo's muscle activation is nonlinear in u (its time constant blends between activation and
    deactivation, smoothed by tausmooth): ∂²ȧ/∂u² must be in the pattern and equal the centred
    difference in u of B = ∂f/∂u from `derivatives` (a second, independent way to get it)."""
    path = tmp_path / "muscle.xml"
    path.write_text(MUSCLE)
    dyn = FiniteDifferenceDynamics(MjSystem(path))
    n = 20
    x = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-1, 1, n), rng.uniform(0.1, 0.9, n)])
    u, t, xi = rng.uniform(0.1, 0.9, (n, 1)), np.zeros(n), np.zeros((n, 0))
    pattern = dyn.curvature_pattern(t, x, u, xi)
    act, ctrl = 2, 3  # z = (hinge, hinge_dot, act, ctrl)
    entry = np.flatnonzero((pattern.out == act) & (pattern.a == ctrl) & (pattern.b == ctrl))
    assert entry.size == 1
    _, _, H = dyn.taylor(t, x, u, xi, pattern)
    h = 1e-5
    dB = (dyn.derivatives(t, x, u + h, xi).B - dyn.derivatives(t, x, u - h, xi).B)[:, act, 0] / (2 * h)
    assert np.count_nonzero(np.abs(dB) > 1.0) >= 3  # the blend is active at some of the points
    # measured: 4e-4 absolute at |H| ≈ 1e2 (the difference of differences has ~1e-5 of round-off)
    np.testing.assert_allclose(H[:, entry[0]], dB, rtol=1e-5, atol=1e-3)
