"""The condensed covariance (usooc_mj.condensed): its step against the Gillis–Diehl defect it solves,
its moments against the closed-form moments of a linear system, its gradient against finite
differences of its cost, its Hessian against finite differences of the gradient where it is exact,
its optimum against the direct transcription's, and what it refuses."""

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from usooc_mj import moments, sweep
from usooc_mj.condensed import transcribe_condensed
from usooc_mj.dynamics.symbolic import SymbolicDynamics
from usooc_mj.feedback import Feedback, SdBound
from usooc_mj.mjmodels import path
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.solver import initial_guess, solve
from usooc_mj.studies import wrist
from usooc_mj.studyfile import StudyFileError, read

SIX_MUSCLE_REACH = Path(__file__).parents[1] / "studies" / "six_muscle_reach.toml"

# x' = a x + b u + ξ + σ ẇ, ξ ~ Bernoulli(α): P and D have closed forms
A_, B_, SIGMA, ALPHA = -0.8, 1.0, 0.3, 0.3
T, N = 2.0, 40


def linear_problem(**changes):
    dyn = SymbolicDynamics(1, 1, 1, 1, lambda x, u, t, xi: A_ * x[0] + B_ * u[0] + xi[0],
                           lambda x, u, t: ca.SX(SIGMA), ctrl_lo=[-np.inf], ctrl_hi=[np.inf],
                           state_names=["x"], control_names=["u"])
    problem = Problem(dyn, Bernoulli(ALPHA), m0=np.zeros(1), P0=0.01 * np.eye(1), T=T, N=N,
                      cost=QuadraticCost(R=[[1.0]], Qf=[[100.0]], r=[1.0]), terminal_mean={0: 1.0})
    return dataclasses.replace(problem, **changes)


@pytest.mark.parametrize("seed", range(3))
def test_the_step_solves_the_gillis_diehl_defect_and_keeps_p_a_covariance(seed):
    """P₁, D₁ from `covariance_step` make `covariance_defect` vanish, for an unstable A and a long
    step, and P₁ is positive semidefinite."""
    rng = np.random.default_rng(seed)
    n, p, h = 6, 2, 0.3
    A0, A1 = (ca.DM(2 * rng.normal(size=(n, n))) for _ in range(2))
    C0, C1 = (ca.DM(rng.normal(size=(n, p))) for _ in range(2))
    G0, G1 = (ca.DM(rng.normal(size=(n, 3))) for _ in range(2))
    L = rng.normal(size=(n, n))
    Sigma = ca.DM(np.diag([0.21, 0.16]))
    P0, D0 = ca.DM(L @ L.T), ca.DM(0.1 * rng.normal(size=(n, p)))
    P1, D1 = moments.covariance_step(P0, D0, A0, C0, G0, A1, C1, G1, Sigma, h)
    dP, dD = moments.covariance_defect(P0, D0, A0, C0, G0, P1, D1, A1, C1, G1, Sigma, h)
    scale = float(np.abs(np.array(P1)).max())
    assert np.abs(np.array(dP)).max() < 1e-10 * scale and np.abs(np.array(dD)).max() < 1e-10 * scale
    assert np.linalg.eigvalsh(np.array(P1)).min() > -1e-10 * scale


def test_the_moments_follow_the_linear_systems_closed_form():
    """For x' = a x + b u + ξ + σ ẇ, whatever the plan, D' = a D + Σ and P' = 2a P + σ² + 2D:
    D(t) = Σ (e^{at} − 1)/a and P(t) = e^{2at} P0 + σ² (e^{2at} − 1)/(2a) + 2 ∫₀ᵗ e^{2a(t−s)} D(s) ds,
    which the recursion follows to the trapezoid's O(h²)."""
    problem = linear_problem()
    sol = solve(problem, covariance="condensed")
    assert sol.converged, sol.solver_status
    t, a, S = sol.t, A_, problem.xi.cov[0, 0]
    D = S * (np.exp(a * t) - 1) / a
    # ∫₀ᵗ e^{2a(t−s)} (e^{as} − 1)/a ds = [e^{2at}(e^{−at} − 1)/(−a) − (e^{2at} − 1)/(2a)] / a
    integral = (np.exp(2 * a * t) * (np.exp(-a * t) - 1) / (-a) - (np.exp(2 * a * t) - 1) / (2 * a)) / a
    P = np.exp(2 * a * t) * 0.01 + SIGMA ** 2 * (np.exp(2 * a * t) - 1) / (2 * a) + 2 * S * integral
    np.testing.assert_allclose(sol.D[:, 0, 0], D, rtol=2e-3, atol=1e-6)
    np.testing.assert_allclose(sol.P[:, 0, 0], P, rtol=2e-3)


def test_the_gradient_is_the_derivative_of_the_cost():
    """The adjoint gradient against central differences of the condensed cost, at the wrist's
    start (not an optimum), in every variable that moves the cost."""
    problem = wrist.problem(0.5, "symbolic")
    m, P, D, u = initial_guess(problem)
    tr = transcribe_condensed(problem, probe=(m, u))
    w = tr.pack(m, P, D, u) + 1e-3 * np.random.default_rng(0).normal(size=len(tr.lbw))
    g = tr.nlp.gradient(w)
    rows = np.argsort(-np.abs(g))[:12]
    eps = 1e-6
    fd = [(tr.nlp.objective(w + eps * e) - tr.nlp.objective(w - eps * e)) / (2 * eps)
          for e in (np.eye(len(w))[i] for i in rows)]
    np.testing.assert_allclose(g[rows], fd, rtol=1e-5)


def pendulum_problem(N):
    """θ'' = −sin θ − 0.1 θ' + u + ξ, G on the velocity: A depends on the mean, so P on the plan."""
    dyn = SymbolicDynamics(2, 1, 1, 1, lambda x, u, t, xi: ca.vertcat(x[1], -ca.sin(x[0]) - 0.1 * x[1] + u[0] + xi[0]),
                           lambda x, u, t: ca.vertcat(0.0, 0.2), ctrl_lo=[-np.inf], ctrl_hi=[np.inf],
                           state_names=["q", "v"], control_names=["u"])
    return Problem(dyn, Bernoulli(ALPHA), m0=np.array([0.3, 0.0]), P0=1e-3 * np.eye(2), T=0.05 * N, N=N,
                   cost=QuadraticCost(R=[[1.0]], Qf=np.diag([30.0, 3.0]), r=[1.0, 0.0]))


@pytest.mark.parametrize("make", [lambda: pendulum_problem(1),
                                  lambda: dataclasses.replace(wrist.problem(0.5, "mujoco"), N=1)],
                         ids=["pendulum", "wrist"])
def test_the_frozen_curvature_is_the_hessian_where_p_reaches_the_cost_only_at_the_end(make):
    """On one interval, P₁ enters the cost linearly (tr(Qf P₁)) and no later interval: the cross terms
    that FrozenCurvature leaves out vanish, and it is the condensed cost's whole Hessian, against
    central differences of the (exact) gradient — on the pendulum (A nonlinear in the mean) and on
    the MuJoCo wrist (muscle filters, a ctrl-multiplicative noise whose G moves with u)."""
    problem = make()
    m, P, D, u = initial_guess(problem)
    tr = transcribe_condensed(problem, "taylor", probe=(m, u))
    w = tr.pack(m, P, D, u)
    w = w + 1e-2 * np.random.default_rng(1).normal(size=len(w)) * np.maximum(np.abs(w), 1e-2)
    H = np.array(ca.densify(tr.nlp.lagrangian_hessian(w, 1.0, np.zeros(tr.nlp.n_con))))
    H = H + np.triu(H, 1).T
    eps = 1e-6
    fd = np.stack([(tr.nlp.gradient(w + eps * e) - tr.nlp.gradient(w - eps * e)) / (2 * eps) for e in np.eye(len(w))])
    np.testing.assert_allclose(H, (fd + fd.T) / 2, atol=1e-4 * np.abs(fd).max())
    assert np.abs(fd).max() > 1.0  # the curvature is there to be missed


@pytest.mark.parametrize("hessian", ["taylor", "lbfgs"])
@pytest.mark.parametrize("alpha", [0.0, 0.5])
def test_the_condensed_optimum_is_the_direct_transcriptions(alpha, hessian):
    """Both NLPs have the same feasible set (the defect solved, not approximated), so the same
    optimum: the wrist's cost, plan and final sd against the direct transcription's, under either
    Hessian (the gradient is exact; the Hessian only steers)."""
    problem = wrist.problem(alpha, "symbolic")
    direct, condensed = solve(problem), solve(problem, covariance="condensed", hessian=hessian)
    assert direct.converged and condensed.converged, (direct.solver_status, condensed.solver_status)
    assert abs(condensed.cost - direct.cost) <= 1e-6 * direct.cost
    np.testing.assert_allclose(condensed.u, direct.u, atol=1e-3 * np.abs(direct.u).max())  # flat: the plan to 1e-3
    for a, b in ((condensed.P[-1], direct.P[-1]), (condensed.D[-1], direct.D[-1])):  # to Ipopt's tolerance
        np.testing.assert_allclose(a, b, atol=1e-3 * np.abs(b).max() + 1e-12)


@pytest.mark.parametrize("changes, match", [
    ({"feedback": Feedback(states=(0,), noise=0.01)}, "feedback"),
    ({"constraints": (SdBound("state", 0, sd_max=1.0),)}, "chance constraints or sd bounds"),
])
def test_what_the_condensed_covariance_cannot_hold_is_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        solve(linear_problem(**changes), covariance="condensed")


def test_a_hessian_the_condensed_nlp_does_not_have_is_refused():
    with pytest.raises(ValueError, match="taylor"):
        solve(linear_problem(), covariance="condensed", hessian="exact")


@pytest.mark.parametrize("solver_table, extra, match", [
    ('covariance = "condensed"\n', "", "pulsed muscles"),
    ('covariance = "condensed"\nmuscle_commands = "written"\ntranscription = "mixture"\n', "", "mixture"),
    ('covariance = "condensed"\n', '[feedback]\nstates = ["elbow"]\nnoise = 1e-6\n', "feedback"),
])
def test_a_study_file_that_condenses_what_it_cannot_is_refused_naming_the_key(tmp_path, solver_table, extra, match):
    """The six-muscle reach's muscles are pulsed by default: each case is refused at read time, before
    any solve, naming [solver] covariance."""
    file = tmp_path / "reach.toml"
    text = SIX_MUSCLE_REACH.read_text() + extra + "\n[solver]\n" + solver_table
    file.write_text(text.replace('"../mjmodels/six_muscle_arm.xml"', f'"{path("six_muscle_arm")}"'))
    with pytest.raises(StudyFileError, match=r"solver\.covariance.*" + match):
        read(file)


def test_a_study_file_condenses_its_covariance_on_request(tmp_path):
    """With its muscles as written, the six-muscle reach takes covariance = "condensed", and a solve
    of its problem by those settings holds only the means and commands."""
    file = tmp_path / "reach.toml"
    text = SIX_MUSCLE_REACH.read_text() + '\n[solver]\ncovariance = "condensed"\nmuscle_commands = "written"\n'
    file.write_text(text.replace('"../mjmodels/six_muscle_arm.xml"', f'"{path("six_muscle_arm")}"'))
    study = read(file).study()
    assert study.solver.cold_covariance == "condensed"
    problem = study.problem(0.5, nodes=10)
    m, P, D, u = initial_guess(problem)
    tr = transcribe_condensed(problem, probe=(m, u))
    assert len(tr.lbw) == 11 * (problem.dynamics.nx + problem.dynamics.nu)


def test_a_sweep_that_would_condense_the_mixture_is_refused_before_any_solve(tmp_path):
    """A study file that condenses its covariance, run with --transcription mixture: ValueError naming
    both, and nothing written."""
    file = tmp_path / "reach.toml"
    text = SIX_MUSCLE_REACH.read_text() + '\n[solver]\ncovariance = "condensed"\nmuscle_commands = "written"\n'
    file.write_text(text.replace('"../mjmodels/six_muscle_arm.xml"', f'"{path("six_muscle_arm")}"'))
    out = tmp_path / "out"
    with pytest.raises(ValueError, match="condenses its covariance.*mixture"):
        sweep.run(read(file).study(), out, transcription="mixture", progress=lambda text: None)
    assert not out.exists()
