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
    # measured: costs 1.4e-12-1.2e-8 apart (1.2e-8 at α = 1, with the disturbance zero before its
    # onset), u up to 2.2e-7 (the MuJoCo path's Hessian is exact here). A control at its bound 0 sits
    # where Ipopt's barrier leaves it, which differs between machines (on one, 5.6e-6 against 3.9e-6
    # at α = 0.5): there both must be within 1e-5 of the bound, elsewhere within 1e-6 of each other
    assert abs(mj.cost - sym.cost) / sym.cost <= 3e-8
    on_bound = np.maximum(mj.u, sym.u) < 1e-5
    np.testing.assert_allclose(mj.u[~on_bound], sym.u[~on_bound], atol=1e-6)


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
    assert r.stats == s.stats and r.stats["hessian"] == "taylor"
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


def test_a_warm_started_sweep_reaches_the_cold_optimum(solutions):
    """α = 0.5 warm-started from α = 0 converges to the optimum solved from the guess, to the
    issue's 1e-5 (measured: 6.8e-6 relative, the optimum being flat along co-contraction; through
    α = 0.25, 2.4e-8 in 11 iterations against 50)."""
    warm = solve(wrist.problem(0.5, "mujoco"), warm_start=solutions[0.0, "mujoco"])
    cold = solutions[0.5, "mujoco"]
    assert warm.converged, warm.solver_status
    assert abs(warm.cost - cold.cost) / cold.cost <= 1e-5
    assert warm.iterations < cold.iterations


def test_a_coarse_start_reaches_the_same_optimum_and_counts_its_work(solutions):
    """Solving first on N = 10 and starting the N = 50 solve there lands on the optimum solved
    directly (measured: 2.5e-8 relative); the iterations reported include the coarse solve's."""
    s = solve(wrist.problem(0.5, "mujoco"), coarse_nodes=10)
    coarse = s.stats["coarse"]
    assert s.converged and coarse["status"] == "Solve_Succeeded" and coarse["nodes"] == 10
    assert s.iterations > coarse["iterations"]
    assert abs(s.cost - solutions[0.5, "mujoco"].cost) / solutions[0.5, "mujoco"].cost <= 1e-6


def test_a_resampled_solution_interpolates_between_nodes_and_keeps_P_a_covariance(solutions):
    s = solutions[0.5, "mujoco"]
    t = np.linspace(0, s.t[-1], 17)
    r = s.resampled(t)
    k = 3  # t[3] lies between grid nodes; linear interpolation by hand
    i = np.searchsorted(s.t, t[k]) - 1
    w = (t[k] - s.t[i]) / (s.t[i + 1] - s.t[i])
    np.testing.assert_allclose(r.m[k], (1 - w) * s.m[i] + w * s.m[i + 1], rtol=1e-12)
    np.testing.assert_allclose(r.P[k], (1 - w) * s.P[i] + w * s.P[i + 1], rtol=1e-12)
    assert not r.converged and np.isnan(r.cost)
    assert min(np.linalg.eigvalsh(P).min() for P in r.P) >= -1e-12


def test_a_transcription_and_its_solver_outlive_the_problem():
    """The NLP evaluates through the dynamics' callbacks: a Transcription keeps its problem (and so
    its dynamics) alive, and an Ipopt solver made from it keeps its CasADi callbacks alive, so
    dropping the Problem, then the Transcription, leaves both usable (no "Callback object has been
    deleted"). Checked against the same evaluations on a problem kept alive throughout."""
    import gc

    from usooc_mj.solver import initial_guess
    from usooc_mj.transcription import transcribe

    def build():
        problem = wrist.problem(0.5, "mujoco", nodes=10)
        m, P, D, u = initial_guess(problem)
        tr = transcribe(problem, probe=(m, u))
        return problem, tr, tr.pack(m, P, D, u)

    kept_problem, kept, w0 = build()
    tr = build()[1]  # its Problem is dropped here
    gc.collect()
    assert float(tr.nlp.objective(w0)) == pytest.approx(float(kept.nlp.objective(w0)), rel=1e-12)
    s, bounds = tr.nlp.var_scale, (tr.lbw / tr.nlp.var_scale, tr.ubw / tr.nlp.var_scale, tr.lbg, tr.ubg)
    solver = tr.nlp.ipopt({"print_level": 0, "max_iter": 5, "sb": "yes"})
    del tr
    gc.collect()
    result = solver(x0=w0 / s, lbx=bounds[0], ubx=bounds[1], lbg=bounds[2], ubg=bounds[3])
    reference = kept.nlp.ipopt({"print_level": 0, "max_iter": 5, "sb": "yes"})(
        x0=w0 / s, lbx=bounds[0], ubx=bounds[1], lbg=bounds[2], ubg=bounds[3])
    np.testing.assert_allclose(np.array(result["x"]), np.array(reference["x"]), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("backend", ["mujoco", "symbolic"])
def test_scaling_the_noise_scales_G_and_nothing_else(backend):
    """Dynamics.with_noise_scaled(s): G is s·G at every node (the noise's intensities are linear in
    G, Eq. 29), f and A unchanged."""
    dyn = wrist.problem(0.5, backend).dynamics
    rng = np.random.default_rng(0)
    t, x, u, xi = np.linspace(0, 0.5, 4), rng.uniform(0, 0.5, (4, dyn.nx)), rng.uniform(0, 1, (4, dyn.nu)), np.ones((4, 1))
    base, scaled = dyn.derivatives(t, x, u, xi), dyn.with_noise_scaled(0.3).derivatives(t, x, u, xi)
    np.testing.assert_allclose(scaled.G, 0.3 * base.G, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(scaled.f, base.f, rtol=0, atol=0)
    np.testing.assert_allclose(scaled.A, base.A, rtol=0, atol=0)
    assert np.abs(base.G).max() > 0


def test_a_continuation_in_the_noise_reaches_the_direct_solves_optimum(solutions):
    """solve_alpha.noise_continuation: the problem solved at 0.2 and then 0.6 of its noise, and from
    there at its own, lands on the optimum of the direct solve (cost to 1e-7: measured 3.3e-8, both
    stopped at Ipopt's tolerance 1e-8 on a cost that flat); each step is recorded."""
    from usooc_mj.solve_alpha import noise_continuation

    direct = solutions[0.5, "symbolic"]
    problem = wrist.problem(0.5, "symbolic")
    start, steps = noise_continuation(solve, problem, (0.2, 0.6), fallback=())
    assert [(s["noise_scale"], s["status"]) for s in steps] == [(0.2, "Solve_Succeeded"), (0.6, "Solve_Succeeded")]
    continued = solve(problem, warm_start=start)
    assert continued.converged
    assert abs(continued.cost - direct.cost) / direct.cost <= 1e-7
    assert abs(start.cost - direct.cost) / direct.cost > 1e-3  # the last step's problem is another one


def test_an_explicit_tolerance_wins_over_an_ipopt_tol_option():
    """solve(tol=…) beats ipopt={"tol": …} (a fallback step's tol against a study's own): with an
    unreachable Ipopt tol alone the solve cannot succeed; with tol 1e-8 beside it, it does."""
    problem = wrist.problem(0.5, "symbolic")
    unreachable = {"tol": 1e-30}
    assert not solve(problem, ipopt=unreachable, max_iter=200).converged
    assert solve(problem, tol=1e-8, ipopt=unreachable, max_iter=200).converged


def test_a_start_from_the_coarse_grid_or_a_neighbour_restarts_the_barrier_near_where_its_solve_ended():
    """A fine solve from the coarse grid's optimum and one from a neighbour's solution both get
    WARM_START_OPTIONS (μ from 1e-9, near where the start's own solve ended: from 1e-6 the arm's warm
    α took 52-111 iterations instead of 13-21, docs/solver.md), a cold solve none; each overrides the
    study's own barrier start (the arm's μ0 = 1e-2)."""
    from types import SimpleNamespace

    from usooc_mj.solver import WARM_START_OPTIONS, _start_options, ipopt_options
    from usooc_mj.studies import arm

    assert _start_options(None) is None  # a cold start, or a coarse solve that failed
    assert _start_options(object()) is WARM_START_OPTIONS
    dyn = SimpleNamespace(tolerance=1e-8, ipopt_defaults={})  # a backend without Ipopt defaults of its own
    study_barrier = dict(arm.STUDY.solver.solver_options)
    cold = ipopt_options(dyn, "taylor", 10, None, _start_options(None), False, study_barrier)
    warm = ipopt_options(dyn, "taylor", 10, None, _start_options(object()), False, study_barrier)
    assert cold["mu_init"] == study_barrier["mu_init"] == 1e-2
    assert warm["mu_init"] == 1e-9 and warm["bound_push"] == 1e-8
