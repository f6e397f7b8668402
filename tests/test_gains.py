"""The start for feedback gains (usooc_mj.gains): the regulator's gains against the steady-state
discrete LQR of scipy, and the closed-loop moments against the transcription's own defects and an
independent fine integration of the closed loop's variance."""

import dataclasses

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm, solve_discrete_are

from usooc_mj import gains
from usooc_mj.dynamics.symbolic import SymbolicDynamics
from usooc_mj.feedback import ChanceConstraint, Feedback, SdBound
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.solver import initial_guess, solve
from usooc_mj.solution import Solution
from usooc_mj.transcription import transcribe

# a double integrator, x = (position, velocity), u a force: x' = (v, u + ξ) + σ ẇ on the velocity
SIGMA, SENSORY, T, N = 0.1, (1e-4, 1e-3), 4.0, 80


def double_integrator():
    return SymbolicDynamics(2, 1, 1, 1, lambda x, u, t, xi: ca.vertcat(x[1], u[0] + xi[0]),
                            lambda x, u, t: ca.vertcat(0, SIGMA), ctrl_lo=[-np.inf], ctrl_hi=[np.inf],
                            state_names=["position", "velocity"], control_names=["force"])


def problem(constraints=(), alpha=0.0, N=N):
    return Problem(double_integrator(), Bernoulli(alpha), m0=np.zeros(2), P0=1e-4 * np.eye(2), T=T, N=N,
                   cost=QuadraticCost(R=[[1.0]], Qf=np.zeros((2, 2)), r=np.zeros(2)),
                   feedback=Feedback(states=(0, 1), noise=SENSORY), constraints=constraints)


def plan(problem):
    """The problem's resting plan as a Solution: x = 0, the force u = −E[ξ] holding it there, and the
    open loop's P, D; the linearisation is the same at every node."""
    m, P, D, u = initial_guess(problem)
    return Solution(t=problem.t, m=np.zeros_like(m), P=P, D=D, u=np.full_like(u, -problem.xi.mean[0]), cost=0.0,
                    converged=True,
                    solver_status="Solve_Succeeded", iterations=0, solve_time_s=0.0, backend="symbolic",
                    state_names=["position", "velocity"], control_names=["force"])


def test_gains_far_from_the_end_are_the_steady_state_lqr():
    """With an sd bound spread over the whole movement (a running weight Q = cᵀc / (sd² T), Bryson's
    rule), the finite-horizon gains at the start equal the infinite-horizon discrete LQR of the
    zero-order-hold system (scipy's Riccati solver) to 1e-6 relative; sensing both states, K = K_x."""
    sd = 0.05
    p = problem(constraints=(SdBound("state", 0, sd, t_from=0.0),))
    K = gains.regulator_gains(p, plan(p))
    h = T / N
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    E = expm(np.block([[A, B], [np.zeros((1, 3))]]) * h)
    Ad, Bd = E[:2, :2], E[:2, 2:]
    Q = np.diag([1 / (sd ** 2 * T), 0.0]) * h
    S = solve_discrete_are(Ad, Bd, Q, h * np.eye(1))
    Kx = -np.linalg.solve(h + Bd.T @ S @ Bd, Bd.T @ S @ Ad)
    np.testing.assert_allclose(K[0], Kx, rtol=1e-6)
    assert np.all(K[0] < 0)  # they push back on both the position and the velocity


def test_a_chance_constraint_weighs_by_its_margin_over_gamma_and_a_control_bound_not_at_all():
    """A ChanceConstraint at T with margin b − q̄ = 0.1 and γ = 2 weighs as an SdBound of sd 0.05;
    one on the control gives no weight (K = 0: nothing else in the cost asks for feedback)."""
    as_sd = problem(constraints=(SdBound("state", 0, 0.05, t_from=T),))
    as_chance = problem(constraints=(ChanceConstraint("state", 0, gamma=2.0, upper=0.1, t_from=T),))
    np.testing.assert_allclose(gains.regulator_gains(as_chance, plan(as_chance)),
                               gains.regulator_gains(as_sd, plan(as_sd)), rtol=1e-12)
    on_control = problem(constraints=(ChanceConstraint("control", 0, gamma=2.0, upper=1.0),))
    assert not gains.bounds_spread(on_control.constraints) and gains.bounds_spread(as_sd.constraints)
    assert np.all(gains.regulator_gains(on_control, plan(on_control)) == 0)


@pytest.fixture(scope="module")
def start():
    """The double integrator with ξ (α = 0.3) held to sd 0.05 at T: the regulator's gains and the
    closed-loop moments they give."""
    p = problem(constraints=(SdBound("state", 0, 0.05, t_from=T),), alpha=0.3, N=200)
    x = plan(p)
    K = gains.regulator_gains(p, x)
    P, D = gains.closed_loop_moments(p, x, K)
    return p, dataclasses.replace(x, P=P, D=D, K=K)


def test_closed_loop_moments_satisfy_the_transcriptions_defects(start):
    """Packed into the NLP, the start's P and D leave every covariance defect at round-off (≤ 1e-12)."""
    p, s = start
    tr = transcribe(p, probe=(s.m, s.u))
    g = tr.nlp.constraints(tr.pack(s.m, s.P, s.D, s.u, s.K))
    defects = g[:tr.nlp.nd * tr.nlp.N]
    assert np.max(np.abs(defects)) < 1e-12


def test_closed_loop_moments_match_a_fine_integration(start):
    """P and D at T against Ṗ = ĀP + PĀᵀ + ḠḠᵀ + C̄Dᵀ + DC̄ᵀ, Ḋ = ĀD + C̄Σ integrated by explicit Euler
    at 1/100 of the grid step (h = 20 ms), the gains linear between nodes: 1 % (the trapezoid's O(h²)
    error: 0.6 % measured here, 2.8 % at h = 50 ms)."""
    p, s = start
    A, B, C = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[0.0], [1.0]])
    G, Sigma_s, Sigma = np.array([[0.0], [SIGMA]]), np.diag(SENSORY), p.xi.cov
    P, D = p.P0.copy(), np.zeros((2, 1))
    t = np.linspace(0.0, T, p.N * 100 + 1)
    dt = t[1] - t[0]
    for ti in t[:-1]:
        K = np.array([[np.interp(ti, s.t, s.K[:, 0, j]) for j in range(2)]])
        Acl = A + B @ K
        P_dot = Acl @ P + P @ Acl.T + G @ G.T + B @ K @ Sigma_s @ K.T @ B.T + C @ D.T + D @ C.T
        P, D = P + dt * P_dot, D + dt * (Acl @ D + C @ Sigma)
    np.testing.assert_allclose(s.P[-1], P, rtol=1e-2, atol=1e-2 * np.abs(P).max())
    np.testing.assert_allclose(s.D[-1], D, rtol=1e-2, atol=1e-2 * np.abs(D).max())
    assert np.sqrt(s.P[-1, 0, 0]) < np.sqrt(plan(p).P[-1, 0, 0])  # the gains narrow the open loop's spread


def test_the_start_regulates_least_among_the_weights_that_keep_the_bound():
    """regulated_start's weight keeps sd(x(T)) ≤ 0.05 (read from its P) and half of it does not:
    the start sits just inside the bound, not deep inside as Bryson's weight itself puts it."""
    p = problem(constraints=(SdBound("state", 0, 0.05, t_from=T),))
    x = plan(p)
    K, P, D, weight = gains.regulated_start(p, x)
    assert np.sqrt(P[-1, 0, 0]) <= 0.05
    P_half, _ = gains.closed_loop_moments(p, x, gains.regulator_gains(p, x, weight / 2))
    assert np.sqrt(P_half[-1, 0, 0]) > 0.05
    P_bryson, _ = gains.closed_loop_moments(p, x, gains.regulator_gains(p, x, 1.0))
    assert weight < 1 and np.sqrt(P_bryson[-1, 0, 0]) < np.sqrt(P[-1, 0, 0])


def test_without_bounds_the_start_is_the_regulator_of_the_cost():
    """A problem that bounds no spread starts (gain_start="regulated") from the regulator of its
    cost's own weights: a terminal weight on the position gives gains, none gives K = 0. Bad
    gain_start values are refused before anything is solved."""
    weighted = dataclasses.replace(problem(), cost=QuadraticCost(R=[[1.0]], Qf=np.diag([1e3, 0.0]), r=np.zeros(2)))
    K, _, _, weight = gains.regulated_start(weighted, plan(weighted))
    assert weight == 1.0 and np.all(K[:, 0, 0] < 0)  # pushes the position back
    K0, _, _, _ = gains.regulated_start(problem(), plan(problem()))
    np.testing.assert_allclose(K0, 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="gain_start must be one of"):
        solve(weighted, gain_start="lqr")
    constant = dataclasses.replace(weighted, feedback=Feedback(states=(0, 1), noise=SENSORY, constant=True))
    with pytest.raises(ValueError, match="needs gains per node"):
        solve(constant, gain_start="regulated")
