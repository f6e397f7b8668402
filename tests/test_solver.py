"""Solving the wrist's Problem 1 on both backends."""

import numpy as np
import pytest

from usooc_mj.solution import Solution
from usooc_mj.solver import solve
from usooc_mj.studies import wrist


@pytest.fixture(scope="module")
def solutions():
    return {(a, b): solve(wrist.problem(a, b)) for a in (0.0, 0.5, 1.0) for b in ("mujoco", "symbolic")}


@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0])
def test_mujoco_and_symbolic_paths_reach_the_same_optimum(solutions, alpha):
    mj, sym = solutions[alpha, "mujoco"], solutions[alpha, "symbolic"]
    assert mj.converged and sym.converged, (mj.solver_status, sym.solver_status)
    # measured: costs 1e-12-5e-9 apart, u up to 2.2e-7 (the MuJoCo path's Hessian is exact here)
    assert abs(mj.cost - sym.cost) / sym.cost <= 1e-8
    np.testing.assert_allclose(mj.u, sym.u, atol=1e-6)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0])
def test_solution_satisfies_the_boundary_conditions_and_keeps_P_psd(solutions, alpha):
    s = solutions[alpha, "mujoco"]
    np.testing.assert_allclose(s.m[0], wrist.M0, atol=1e-9)
    np.testing.assert_allclose(s.P[0], wrist.P0, atol=1e-12)
    np.testing.assert_allclose(s.m[-1, :2], [np.pi / 6, 0.0], atol=1e-7)
    assert np.all((s.u >= -1e-7) & (s.u <= 1 + 1e-7))
    for P in s.P:
        np.testing.assert_allclose(P, P.T, atol=0)
        assert np.linalg.eigvalsh(P).min() >= -1e-9 * np.abs(P).max()


def test_cost_is_eq30_recomputed_from_the_trajectories(solutions):
    """J = tr(Qf P(T)) + ∫ u1² + u2² dt with the terminal mean on target (Eq. 7 for Eq. 30)."""
    s = solutions[0.5, "mujoco"]
    effort = np.trapezoid((s.u**2).sum(axis=1), s.t)
    terminal = (s.m[-1, 0] - np.pi / 6) ** 2 + 0.1 * s.m[-1, 1] ** 2 + s.P[-1, 0, 0] + 0.1 * s.P[-1, 1, 1]
    assert s.cost == pytest.approx(effort + terminal, rel=1e-9)


def test_iteration_limit_is_reported_not_converged():
    s = solve(wrist.problem(0.5, "mujoco"), max_iter=3)
    assert not s.converged
    assert s.solver_status == "Maximum_Iterations_Exceeded"
    assert s.iterations == 3


def test_solution_saves_and_loads(solutions, tmp_path):
    s = solutions[0.5, "mujoco"]
    s.save(tmp_path / "s.npz")
    r = Solution.load(tmp_path / "s.npz")
    for field in ("t", "m", "P", "D", "u"):
        np.testing.assert_array_equal(getattr(r, field), getattr(s, field))
    assert (r.cost, r.converged, r.solver_status, r.backend) == (s.cost, s.converged, s.solver_status, s.backend)
    assert not list(tmp_path.glob("*.tmp*"))


def test_alpha_outside_unit_interval_is_rejected():
    with pytest.raises(ValueError, match="α must lie in \\[0, 1\\]"):
        wrist.problem(1.2)
    with pytest.raises(ValueError, match="α must lie in"):
        wrist.problem(-0.1)


def test_a_guessed_path_gives_the_covariance_of_the_integrated_guess():
    """P and D integrated along the default guess's own (m, u) match those integrated with m (to the
    Euler scheme's accuracy); a path of the wrong shape is refused."""
    from usooc_mj.solver import initial_guess

    p = wrist.problem(0.5, "symbolic")
    M, P, D, U = initial_guess(p)
    M2, P2, D2, U2 = initial_guess(p, path=(M, U))
    np.testing.assert_array_equal(M2, M)
    np.testing.assert_array_equal(U2, U)
    assert np.max(np.abs(P2 - P)) < 0.02 * np.max(np.abs(P))
    assert np.max(np.abs(D2 - D)) < 0.02 * np.max(np.abs(D))
    with pytest.raises(ValueError, match="guessed path"):
        initial_guess(p, path=(M[:-1], U))
