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
    "arm": lambda: (lambda p: (p, {"guess": arm.guess(p), "ipopt": dict(arm.STUDY.solver_options)}))(
        arm.problem(0.2, nodes=10)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_no_iterate_has_an_indefinite_covariance_with_the_cholesky_factor(case):
    """Measured: the direct variable had an indefinite P at 21 of 47 iterates (pendulum) and 25 of
    79 (arm, N = 10), down to −3.8; the factor at none. On the arm both reach the same optimum; on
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
