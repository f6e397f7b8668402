"""The joint covariance of (x, ξ) held by its factors (covariance="joint"): P = L Lᵀ + M Mᵀ and
D = M Σ½ᵀ, so that S = [[P, D], [Dᵀ, Σ]] is positive semidefinite at every point, feasible or
not, and no variance in the cost can be negative.

The same variable values that drive the direct form's cost below zero (a non-diagonal terminal
weight meets an indefinite P; the hand's acceleration variance is linear in D) are checked in the
joint form, so the comparison is not vacuous.
"""

import casadi as ca
import numpy as np
import pytest

from usooc_mj import moments
from usooc_mj.solver import initial_guess, solve
from usooc_mj.studyfile import load
from usooc_mj.transcription import transcribe


@pytest.mark.parametrize("p", [1, 2])
def test_joint_moments_are_the_covariance_of_x_and_xi_for_any_factors(p, rng):
    nx = 5
    L, M = rng.standard_normal((nx, nx)), 10 * rng.standard_normal((nx, p))
    X = rng.standard_normal((p, p))
    Sigma = X @ X.T + 0.1 * np.eye(p)
    P, D = (np.array(a) for a in moments.joint_moments(ca.DM(np.tril(L)), ca.DM(M), ca.DM(Sigma)))
    S = np.block([[P, D], [D.T, Sigma]])
    assert np.linalg.eigvalsh(S).min() >= -1e-10 * np.abs(S).max()
    # and the factors of a given joint covariance reproduce it
    L2, M2 = moments.joint_factors(P, D, Sigma)
    P2, D2 = (np.array(a) for a in moments.joint_moments(ca.DM(L2), ca.DM(M2), ca.DM(Sigma)))
    np.testing.assert_allclose(P2, P, atol=1e-9 * np.abs(P).max())
    np.testing.assert_allclose(D2, D, atol=1e-9 * np.abs(D).max())
    np.testing.assert_array_equal(L2, np.tril(L2))


@pytest.fixture(scope="module")
def tendon_reach():
    """The tendon reach at N = 5, α = 0.5: its non-diagonal terminal weight w·JᵀJ on the hand and its
    output variance (the hand's acceleration, which depends on ξ directly: Cy D Eyᵀ is linear in D),
    with the start (m, P, D, u) of its cold solve."""
    study = load("studies/tendon_reach.toml")
    problem = study.problem(0.5, "mujoco", None, 5, False)
    m, P, D, u = initial_guess(problem, path=study.guess(problem))
    return problem, (m, P, D, u)


def _cost(problem, start, covariance, edit):
    """The NLP's cost at the start with its variables changed by edit(Z, slices) in place."""
    m, P, D, u = start
    tr = transcribe(problem, probe=(m, u), covariance=covariance)
    Z = tr.pack(m, P, D, u).reshape(tr.nlp.K, tr.nlp.n)
    edit(Z, tr.slices)
    lo, hi = tr.lbw.reshape(Z.shape), tr.ubw.reshape(Z.shape)
    assert np.all((Z[1:] >= lo[1:]) & (Z[1:] <= hi[1:]))  # inside every bound after the start node
    return tr.nlp.objective(Z.ravel())


def _terminal_off_diagonal(Z, s):
    Z[-1, s["Pv"].start + 1] = -1.0  # vech row 1: the (elbow, shoulder) entry of P_T, or of L_T


def _xi_column(Z, s):
    Z[1:, s["Dv"].start + 6] = 100.0  # D (or M) of the elbow flexor's activation with ξ, after node 0


@pytest.mark.parametrize("edit", [_terminal_off_diagonal, _xi_column], ids=["P_T off-diagonal", "D"])
def test_no_variable_value_gives_the_joint_form_a_negative_cost(tendon_reach, edit):
    problem, start = tendon_reach
    assert _cost(problem, start, "direct", edit) < 0  # the direct form: a negative expected cost
    assert _cost(problem, start, "joint", edit) >= 0


def test_random_joint_factors_give_a_nonnegative_cost(tendon_reach, rng):
    problem, start = tendon_reach

    def randomise(Z, s):
        for sl in (s["Pv"], s["Dv"]):
            Z[1:, sl] = rng.standard_normal((len(Z) - 1, sl.stop - sl.start)) * rng.choice([1e-2, 1.0, 1e2])
        diagonal = s["Pv"].start + np.array([i * 8 - i * (i - 1) // 2 for i in range(8)])
        Z[1:, diagonal] = np.abs(Z[1:, diagonal])  # the bound diag L ≥ 0

    for _ in range(20):
        assert _cost(problem, start, "joint", randomise) >= 0


def test_joint_and_direct_reach_the_same_optimum_and_every_joint_iterate_is_a_covariance():
    """The slider study (linear, exact moments) at α = 0.5 in both forms: the same cost, moments and
    command; every iterate of the joint form has a positive semidefinite S."""
    study = load("studies/slider.toml")
    problem = study.problem(0.5, "mujoco", None, study.nodes, False)
    Sigma = problem.xi.cov
    worst = []

    def smallest(m, P, D, u):
        worst.append(min(np.linalg.eigvalsh(np.block([[Pk, Dk], [Dk.T, Sigma]])).min() for Pk, Dk in zip(P, D)))

    direct = solve(problem, covariance="direct")
    joint = solve(problem, covariance="joint", on_iterate=smallest)
    assert direct.converged and joint.converged
    assert joint.cost == pytest.approx(direct.cost, rel=1e-6)
    np.testing.assert_allclose(joint.P, direct.P, atol=1e-6 * np.abs(direct.P).max())
    np.testing.assert_allclose(joint.D, direct.D, atol=1e-6 * np.abs(direct.D).max())
    # where one actuator hands over to the other both commands are near their bound 0, and there they
    # leave it by the barrier's slack at Ipopt's tolerance (3e-4 of 0.064 here)
    np.testing.assert_allclose(joint.u, direct.u, atol=1e-2 * np.abs(direct.u).max())
    assert len(worst) >= joint.iterations and min(worst) >= -1e-12


def test_a_start_without_noise_does_not_leave_the_joint_factor_at_zero():
    """toy_noisy's engine guess has u = 0, so G = 0 along it and the conditional covariance L Lᵀ = 0:
    a saddle of the factor (the defects' derivatives in L vanish there). The start's diagonal of L is
    lifted off zero, and the solve reaches the direct form's optimum."""
    from usooc_mj.resolve import resolve

    study = resolve("toy_noisy")
    problem = study.problem(0.5, "symbolic", None, study.nodes, False)
    m, P, D, u = initial_guess(problem)
    assert not np.any(u)  # the guess this is about
    direct, joint = solve(problem, covariance="direct"), solve(problem, covariance="joint", max_iter=500)
    assert direct.converged and joint.converged, joint.solver_status
    assert joint.cost == pytest.approx(direct.cost, rel=1e-6)


def test_with_the_joint_factors_the_cost_is_the_gauss_newton_residuals_squared_norm(tendon_reach, rng):
    """Every term of Eq. 7 (effort, means, tr(W P), the outputs' variance over (x, ξ)) is a squared
    norm once P and S have factors: the NLP's cost at random points equals Σ_k ‖ρ_k‖², and the
    Gauss–Newton Hessian built from ρ is positive semidefinite."""
    import scipy.sparse

    problem, (m, P, D, u) = tendon_reach
    tr = transcribe(problem, hessian="gauss-newton", probe=(m, u), covariance="joint")
    nlp = tr.nlp
    Z = tr.pack(m, P, D, u).reshape(nlp.K, nlp.n)
    for _ in range(3):
        W = Z + 0.1 * rng.standard_normal(Z.shape) * np.maximum(np.abs(Z), 1e-3)
        Zt, Pt, _ = nlp._point(W.ravel(), True)
        rho = [np.array(nlp.residual(Zt[:, k], Pt[:, k], nlp.q[k], nlp.e[k])).ravel() for k in range(nlp.K)]
        assert nlp.objective(W.ravel()) == pytest.approx(sum(r @ r for r in rho), rel=1e-10)
        H = nlp.lagrangian_hessian(W.ravel(), 1.0, rng.standard_normal(nlp.n_con), weights=(0.0, 1.0))
        upper = scipy.sparse.csc_matrix(np.array(ca.DM(H)))
        full = (upper + upper.T - scipy.sparse.diags(upper.diagonal())).toarray()
        assert np.linalg.eigvalsh(full).min() >= -1e-9 * np.abs(full).max()
        newton = nlp.lagrangian_hessian(W.ravel(), 1.0, rng.standard_normal(nlp.n_con), weights=(1.0, 0.0))
        upper = np.array(ca.DM(newton))
        assert np.linalg.eigvalsh(upper + upper.T - np.diag(np.diag(upper))).min() < 0  # the Newton one is not
