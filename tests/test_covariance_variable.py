"""P held by its Cholesky factor: a covariance at every Ipopt iterate, not only at a solution.

The "direct" transcription (P's lower triangle as the variable) is positive semidefinite wherever
the Gillis–Diehl defects hold, but not at the infeasible iterates on the way; covariance="cholesky"
(P = L Lᵀ) is one at every iterate. Checked with Ipopt's iteration callback on the MuJoCo pendulum
and on the arm at a reduced size; the same check on the direct variable finds indefinite iterates,
so it is not vacuous.
"""

import numpy as np
import pytest

from usooc_mj import moments
from usooc_mj.solver import solve
from usooc_mj.studies import arm
from usooc_mj.studies import pendulum as pd


def smallest_eigenvalues(problem, covariance, **options):
    """(solution, the smallest eigenvalue of P over the nodes, at every iterate Ipopt accepted)."""
    worst = []
    sol = solve(problem, covariance=covariance, **options,
                on_iterate=lambda m, P, D, u: worst.append(min(np.linalg.eigvalsh(Pk).min() for Pk in P)))
    return sol, np.array(worst)


CASES = {
    "pendulum": lambda: (pd.problem(1.0, backend="mujoco", nodes=20), {}),
    # Ipopt's adaptive barrier: with the study's monotone one the factor stalled (3000 iterations). The
    # default second-difference step, not the study's 3e-5: there the factor's solve at N = 10 runs out
    # of iterations (measured: 57 iterations at 1e-4, 644 at 5e-5; studies/arm/README.md)
    "arm": lambda: (lambda p: (p, {"guess": arm.guess(p)}))(arm.reach_problem(
        arm.system(), 0.2, arm.T, 10, arm.NOISE, False, arm.W_ACCELERATION, arm.W_ENDPOINT)),
}


# the arm's case is `slow` (80 s on two cores): the default run keeps the pendulum's (17 s), and the
# default suite stays under CI's 15 minutes
@pytest.mark.parametrize("case", ["pendulum", pytest.param("arm", marks=pytest.mark.slow)])
def test_no_iterate_has_an_indefinite_covariance_with_the_cholesky_factor(case):
    """Measured: the direct variable had an indefinite P at 21 of 47 iterates (pendulum) and at
    some of the arm's (N = 10), down to −3.8; the factor at none. On the arm both reach the same optimum; on
    the pendulum the factor takes 1042 iterations and stops in another local optimum (cost 1.86
    against 1.55), which is why it is not the default (README, "Covariance variable")."""
    problem, options = CASES[case]()
    direct, worst_direct = smallest_eigenvalues(problem, "direct", **options)
    factor, worst_factor = smallest_eigenvalues(problem, "cholesky", **options)
    assert direct.converged and factor.converged, (direct.solver_status, factor.solver_status)
    assert len(worst_factor) >= factor.iterations + 1  # every iterate (and restoration phases), the start included
    assert worst_factor.min() >= -1e-12 * max(np.abs(P).max() for P in factor.P)
    assert worst_direct.min() < 0  # the check bites: without the factor, iterates leave the cone
    if case == "arm":
        assert factor.cost == pytest.approx(direct.cost, rel=1e-6)


@pytest.mark.parametrize("rank", [4, 2, 0])
def test_lower_factor_reproduces_a_semidefinite_matrix(rank, rng):
    X = rng.standard_normal((4, rank))
    P = X @ X.T
    L = moments.lower_factor(P)
    np.testing.assert_allclose(L @ L.T, P, atol=1e-12)
    np.testing.assert_array_equal(L, np.tril(L))
    assert np.all(np.diag(L) >= 0)


def test_output_variance_is_that_of_the_joint_state_and_xi():
    """The running cost's output term is E‖y‖²_Wy with y ≈ y(m, μ) + Cy (x − m) + Ey (ξ − μ): its
    variance part, from `cost_terms`, against Monte Carlo of that affine y over a joint Gaussian
    (x, ξ) with covariance [[P, D], [Dᵀ, Σ]] (200 000 draws: sampling error ≈ 0.5 % here)."""
    import casadi as ca

    from usooc_mj import moments
    from usooc_mj.studies import arm
    from usooc_mj.transcription import cost_terms

    problem = arm.problem(0.5, nodes=5)
    dyn, rng = problem.dynamics, np.random.default_rng(3)
    nx, ny = dyn.nx, dyn.ny
    running, _ = cost_terms(problem, p=1)
    L = rng.standard_normal((nx + 1, nx + 1)) * 0.1
    S = L @ L.T
    S[nx, nx] = problem.xi.cov[0, 0]  # Σ = α(1 − α) = 0.25
    S[:nx, nx] *= 0.5 / np.sqrt(np.diag(S)[:nx] * S[nx, nx] / 0.25).max()  # keep S positive definite
    S[nx, :nx] = S[:nx, nx]
    assert np.linalg.eigvalsh(S).min() > 0
    P, D = S[:nx, :nx], S[:nx, nx:]
    Cy, Ey = rng.standard_normal((ny, nx)), rng.standard_normal((ny, 1))
    m, u, y = np.zeros(nx), np.zeros(dyn.nu), np.zeros(ny)
    value = float(running(m, moments.vech(ca.DM(P)), D.ravel(order="F"), u, y, Cy.ravel(order="F"),
                          Ey.ravel(order="F")))
    draws = rng.multivariate_normal(np.zeros(nx + 1), S, 200_000)
    samples = draws[:, :nx] @ Cy.T + draws[:, nx:] @ Ey.T
    Wy = np.asarray(problem.cost.Wy)
    expected = np.mean(np.einsum("ni,ij,nj->n", samples, Wy, samples))
    assert value == pytest.approx(expected, rel=0.02)
    without_xi = float(np.trace(Wy @ Cy @ P @ Cy.T))
    assert abs(value - without_xi) > 0.05 * value  # the ξ terms matter at these numbers
