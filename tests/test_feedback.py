"""Feedback gains on noisy senses and chance constraints (usooc_mj.feedback), checked against an
independent integration of the closed loop's variance, Monte Carlo of the control law, the
Gaussian tail a chance constraint promises, and the open-loop plan they must reduce to."""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from usooc_mj.dynamics.symbolic import SymbolicDynamics
from usooc_mj.feedback import ChanceConstraint, Feedback, SdBound
from usooc_mj.montecarlo import replay_symbolic
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.solution import Solution
from usooc_mj.solver import solve

# x' = a x + b u + ξ + σ ẇ: unstable (a > 0), so feedback pays
A_, B_, SIGMA = 0.5, 1.0, 0.2
SENSORY = 0.01  # Σ_s of the sensed x, (unit)²·s
T, N = 2.0, 40


def linear_dynamics():
    return SymbolicDynamics(1, 1, 1, 1, lambda x, u, t, xi: A_ * x[0] + B_ * u[0] + xi[0],
                            lambda x, u, t: ca.SX(SIGMA), ctrl_lo=[-np.inf], ctrl_hi=[np.inf],
                            state_names=["x"], control_names=["u"])


def linear_problem(alpha=0.3, feedback=Feedback(states=(0,), noise=SENSORY), constraints=(), Qf=100.0, target=0.0):
    return Problem(linear_dynamics(), Bernoulli(alpha), m0=np.zeros(1), P0=0.01 * np.eye(1), T=T, N=N,
                   cost=QuadraticCost(R=[[1.0]], Qf=[[Qf]], r=[target]), terminal_mean={0: target},
                   feedback=feedback, constraints=constraints)


@pytest.fixture(scope="module")
def closed_loop():
    problem = linear_problem()
    sol = solve(problem)
    assert sol.converged, sol.solver_status
    return problem, sol


def test_closed_loop_variance_matches_an_independent_integration(closed_loop):
    """P and D of the NLP against P' = 2(a + bK)P + σ² + (bK)²Σ_s + 2D, D' = (a + bK)D + Σ, integrated
    by explicit Euler at 1/1000 of the grid step along the solved K(t) (linear between nodes)."""
    problem, sol = closed_loop
    Sigma = problem.xi.cov[0, 0]
    t = np.linspace(0.0, T, 40001)
    dt = t[1] - t[0]
    P, D = 0.01, 0.0
    for ti in t[:-1]:
        k = np.interp(ti, sol.t, sol.K[:, 0, 0])
        a_cl = A_ + B_ * k
        P, D = P + dt * (2 * a_cl * P + SIGMA ** 2 + (B_ * k) ** 2 * SENSORY + 2 * D), D + dt * (a_cl * D + Sigma)
    assert sol.P[-1, 0, 0] == pytest.approx(P, rel=2e-3)
    assert sol.D[-1, 0, 0] == pytest.approx(D, rel=2e-3)
    assert np.all(sol.K[1:, 0, 0] < -0.1)  # the gains oppose the unstable drift


def test_feedback_lowers_the_expected_cost_and_the_spread(closed_loop):
    problem, sol = closed_loop
    open_loop = solve(dataclasses.replace(problem, feedback=None))
    assert open_loop.converged
    assert sol.cost < 0.1 * open_loop.cost
    assert sol.sd(0)[-1] < 0.2 * open_loop.sd(0)[-1]


def test_monte_carlo_of_the_control_law_matches_the_prediction(closed_loop):
    """The model is linear: under the solved law the replay's sd at T is the predicted one up to
    sampling (20000 trials: SE of a sd ≈ 0.5 %) and the Euler–Maruyama step."""
    problem, sol = closed_loop
    mc = replay_symbolic(problem.dynamics, sol, problem.xi, problem.m0, problem.P0, 20000, seed=1,
                         steps_per_interval=50, feedback=problem.feedback)
    final = mc.final[:, 0]
    assert final.std(ddof=1) == pytest.approx(sol.sd(0)[-1], rel=0.02)
    assert abs(final.mean() - sol.m[-1, 0]) < 4 * final.std(ddof=1) / np.sqrt(len(final))


def test_zero_gains_are_the_open_loop_plan():
    """Feedback held at K ≡ 0 without sensory noise solves Problem 1 itself: the same cost."""
    held = solve(linear_problem(feedback=Feedback(states=(0,), gain_limit=0.0)))
    open_loop = solve(linear_problem(feedback=None))
    assert held.converged and open_loop.converged
    assert held.cost == pytest.approx(open_loop.cost, rel=1e-8)
    np.testing.assert_array_equal(held.K, 0.0)


def test_constant_gains_are_one_matrix():
    sol = solve(linear_problem(feedback=Feedback(states=(0,), noise=SENSORY, constant=True)))
    assert sol.converged
    np.testing.assert_allclose(sol.K, np.broadcast_to(sol.K[0], sol.K.shape), atol=1e-9)
    assert sol.K[0, 0, 0] < -0.1


def test_sd_bound_holds_and_the_replay_agrees():
    """sd(x(T)) ≤ 0.2 is active (the open-loop and cheaper closed-loop plans spread more) and Monte
    Carlo of the plan finds that sd."""
    bound = SdBound("state", 0, 0.2, t_from=T)
    problem = linear_problem(alpha=0.0, constraints=(bound,), Qf=0.0, target=0.3)
    sol = solve(problem)
    assert sol.converged
    assert sol.sd(0)[-1] == pytest.approx(0.2, rel=1e-6)
    mc = replay_symbolic(problem.dynamics, sol, problem.xi, problem.m0, problem.P0, 20000, seed=2,
                         steps_per_interval=50, feedback=problem.feedback)
    assert mc.final[:, 0].std(ddof=1) == pytest.approx(0.2, rel=0.03)


def test_chance_constraint_keeps_the_gaussian_tail():
    """m + 2 sd ≤ 0.75 on t ≥ 1 s: at T it is active, and the replay exceeds 0.75 in 1 − Φ(2) = 2.3 %
    of the trials (20000 trials: ± 0.1 %)."""
    cc = ChanceConstraint("state", 0, gamma=2.0, upper=0.75, t_from=1.0)
    problem = linear_problem(alpha=0.0, constraints=(cc,), Qf=0.0, target=0.3)
    sol = solve(problem)
    assert sol.converged
    upper = sol.m[:, 0] + 2 * sol.sd(0)
    active = sol.t >= 1.0
    assert upper[active].max() == pytest.approx(0.75, abs=1e-6)
    mc = replay_symbolic(problem.dynamics, sol, problem.xi, problem.m0, problem.P0, 20000, seed=3,
                         steps_per_interval=50, feedback=problem.feedback)
    tail = 1 - 0.5 * (1 + math.erf(2 / math.sqrt(2)))
    beyond = float(np.mean(mc.final[:, 0] > 0.75))
    assert beyond == pytest.approx(tail, abs=4 * math.sqrt(tail * (1 - tail) / 20000))


def test_chance_constraint_on_the_total_command():
    """|u_ff + K (s − s̄ + w_s)| ≤ 0.6 with γ = 2, its variance K (P + Σ_s) Kᵀ for a sensed state:
    holds at every node and binds the gains the unconstrained plan uses. Where the margin to the
    bound vanishes, γ²v ≤ margin² at Ipopt's tolerance 1e-8 leaves sd ≤ 1e-4/γ."""
    free = solve(linear_problem())
    cc = ChanceConstraint("control", 0, gamma=2.0, upper=0.6, lower=-0.6)
    sol = solve(linear_problem(constraints=(cc,)))
    assert free.converged and sol.converged
    sd_u = np.abs(sol.K[:, 0, 0]) * np.sqrt(sol.P[:, 0, 0] + SENSORY)
    assert np.all(sol.u[:, 0] + 2 * sd_u <= 0.6 + 1.5e-4) and np.all(sol.u[:, 0] - 2 * sd_u >= -0.6 - 1.5e-4)
    assert np.max(np.abs(sol.u[:, 0]) + 2 * sd_u) == pytest.approx(0.6, abs=1.5e-4)  # active
    assert np.abs(sol.K).max() < 0.5 * np.abs(free.K).max()


def test_gains_save_and_load(tmp_path, closed_loop):
    _, sol = closed_loop
    sol.save(tmp_path / "s.npz")
    back = Solution.load(tmp_path / "s.npz")
    np.testing.assert_array_equal(back.K, sol.K)
    midway = 0.5 * (sol.t[N // 2] + sol.t[N // 2 + 1])
    np.testing.assert_allclose(back.gains([midway])[0], 0.5 * (sol.K[N // 2] + sol.K[N // 2 + 1]), atol=1e-12)


@pytest.mark.parametrize("make, message", [
    (lambda: linear_problem(feedback=Feedback(states=(3,))), "not indices"),
    (lambda: linear_problem(feedback=Feedback(outputs=(0,))), "not indices"),
    (lambda: linear_problem(feedback=Feedback()), "senses nothing"),
    (lambda: linear_problem(feedback=Feedback(states=(0,), noise=[1.0, 2.0])), "noise must be"),
    (lambda: linear_problem(feedback=Feedback(states=(0,), noise=-1.0)), "positive semidefinite"),
    (lambda: linear_problem(constraints=(ChanceConstraint("force", 0, 2.0, upper=1.0),)), "unknown quantity"),
    (lambda: linear_problem(constraints=(ChanceConstraint("state", 0, -1.0, upper=1.0),)), "γ must be ≥ 0"),
    (lambda: linear_problem(constraints=(ChanceConstraint("state", 0, 2.0),)), "upper and/or a lower"),
    (lambda: linear_problem(constraints=(SdBound("state", 2, 0.1),)), "state index 2"),
    (lambda: linear_problem(constraints=(SdBound("state", 0, 0.0),)), "sd_max must be > 0"),
])
def test_bad_feedback_and_constraints_are_refused_before_solving(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_gains_that_do_not_match_the_feedback_are_refused(closed_loop):
    problem, sol = closed_loop
    wrong = Feedback(states=(0, 0), noise=SENSORY)
    with pytest.raises(ValueError, match="do not match"):
        replay_symbolic(problem.dynamics, sol, problem.xi, problem.m0, problem.P0, 10, seed=0, feedback=wrong)
    with pytest.raises(ValueError, match="do not match"):
        replay_symbolic(problem.dynamics, dataclasses.replace(sol, K=None), problem.xi, problem.m0, problem.P0, 10,
                        seed=0, feedback=problem.feedback)


@pytest.mark.parametrize("backend", ["symbolic", "mujoco"])
def test_zero_gains_reproduce_the_wrist_study(backend):
    """The wrist with feedback of its angle and velocity held at K ≡ 0 is today's USOOC wrist: the
    same cost to 1e-8 on both backends."""
    from usooc_mj.studies import wrist

    problem = wrist.problem(0.5, backend)
    held = solve(dataclasses.replace(problem, feedback=Feedback(states=(0, 1), gain_limit=0.0)))
    open_loop = solve(problem)
    assert held.converged and open_loop.converged
    assert held.cost == pytest.approx(open_loop.cost, rel=1e-8)


@pytest.mark.slow
def test_zero_gains_reproduce_the_arm_study():
    """The six-muscle arm at α = 0.2061 (the arm benchmark's α) on its coarse grid (N = 25) with
    feedback of its joint angles and velocities held at K ≡ 0 is today's USOOC arm: the same cost to
    1e-8."""
    from usooc_mj.studies import arm

    problem = arm.problem(0.2061, nodes=arm.COARSE_N)
    start = arm.guess(problem)
    held = solve(dataclasses.replace(problem, feedback=Feedback(states=(0, 1, 2, 3), gain_limit=0.0)), guess=start)
    open_loop = solve(problem, guess=start)
    assert held.converged and open_loop.converged
    assert held.cost == pytest.approx(open_loop.cost, rel=1e-8)


def test_wrist_feedback_in_mujoco_matches_its_prediction():
    """The MuJoCo wrist at α = 0.5 with feedback of θ, θ' (sensory noise 1e-5 rad²·s, 1e-3 (rad/s)²·s):
    the gains halve the sd at T, and 2000 replayed trials under the control law (MuJoCo steps of
    1 ms, the nonlinear model) find that sd within 10 %."""
    from usooc_mj.studies import wrist

    from usooc_mj.studies.wrist_feedback import FALLBACK
    from usooc_mj.solve_alpha import solve_with_fallback

    problem = dataclasses.replace(wrist.problem(0.5, "mujoco"), feedback=Feedback(states=(0, 1), noise=[1e-5, 1e-3]))
    sol, _ = solve_with_fallback(solve, problem, FALLBACK, max_iter=600)  # as the wrist feedback study solves
    open_loop = solve(dataclasses.replace(problem, feedback=None))
    assert sol.converged and open_loop.converged
    assert sol.sd(0)[-1] < 0.6 * open_loop.sd(0)[-1]
    mc = wrist.plant().replay(sol, problem, 2000, seed=0)
    assert mc.final[:, 0].std(ddof=1) == pytest.approx(sol.sd(0)[-1], rel=0.10)


def test_sensing_an_output_that_depends_on_the_control_is_refused():
    dyn = SymbolicDynamics(1, 1, 1, 1, lambda x, u, t, xi: -x[0] + u[0], lambda x, u, t: ca.SX(0.1),
                           ctrl_lo=[-np.inf], ctrl_hi=[np.inf], state_names=["x"], control_names=["u"],
                           output=lambda x, u, t: ca.vertcat(x[0], x[0] + u[0]))
    problem = Problem(dyn, Bernoulli(0.0), m0=np.zeros(1), P0=0.01 * np.eye(1), T=1.0, N=10,
                      cost=QuadraticCost(R=[[1.0]], Qf=[[1.0]], r=[0.0]), feedback=Feedback(outputs=(1,), noise=0.01))
    with pytest.raises(ValueError, match="depend on the control"):
        solve(problem)
    assert solve(dataclasses.replace(problem, feedback=Feedback(outputs=(0,), noise=0.01))).converged


def test_stationary_gain_is_the_analytic_optimum_and_holds_its_variance():
    """x' = a x + b u + σ ẇ held at x̄ = 0 by constant feedback of x (sensory noise Σ_s): the stationary
    variance is P(K) = (σ² + b²K²Σ_s) / (−2(a + bK)) and the effort K²(P + Σ_s); the solver's K, P and
    cost against that function's minimum over a fine grid of K, and a 20000-trial replay of the
    plan from x ~ N(0, P) over 3 s (a closed-loop time constant) against P: a stationary P stays."""
    from usooc_mj.problem import StationaryProblem
    from usooc_mj.solver import solve_stationary

    dyn = linear_dynamics()  # its ξ is 0 here: a stationary problem has none, the replay draws ξ ~ Bernoulli(0)
    fb = Feedback(states=(0,), noise=SENSORY, constant=True)
    sol = solve_stationary(StationaryProblem(dyn, R=[[1.0]], fixed={0: 0.0}, feedback=fb), guess=([0.0], [0.0]),
                           K0=[[-1.0]])
    assert sol.converged
    k = np.linspace(-20.0, -A_ / B_ - 1e-3, 400001)
    P = (SIGMA ** 2 + B_ ** 2 * k ** 2 * SENSORY) / (-2 * (A_ + B_ * k))
    best = np.argmin(k ** 2 * (P + SENSORY))
    assert sol.K[0, 0, 0] == pytest.approx(k[best], rel=1e-3)
    assert sol.P[0, 0, 0] == pytest.approx(P[best], rel=1e-4)
    assert sol.cost == pytest.approx(k[best] ** 2 * (P[best] + SENSORY), rel=1e-6)
    t = np.linspace(0.0, 3.0, 61)
    plan = dataclasses.replace(sol, t=t, m=np.zeros((61, 1)), P=np.zeros((61, 1, 1)), D=np.zeros((61, 1, 1)),
                               u=np.zeros((61, 1)), K=np.tile(sol.K[0], (61, 1, 1)))
    mc = replay_symbolic(dyn, plan, Bernoulli(0.0), np.zeros(1), sol.P[0], 20000, seed=4, steps_per_interval=20,
                         feedback=fb)
    assert mc.final[:, 0].var(ddof=1) == pytest.approx(sol.P[0, 0, 0], rel=0.04)  # SE of a variance: 1 %


def test_feedback_of_a_sensed_site_replays_in_mujoco_as_predicted():
    """The wrist at α = 0 sensing its fingertip's position and velocity (MuJoCo sensors, outputs of
    the dynamics; the replay reads them after a forward pass at each trial's state): 1000 trials
    find the predicted sd of θ(T) within 10 %."""
    from usooc_mj.disturbances import JointTorque
    from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
    from usooc_mj.mjsystem import AffineGainReference, MjSystem, SiteOutput
    from usooc_mj.plant import MujocoPlant
    from usooc_mj.studies import wrist

    system = MjSystem(wrist.system().model_path, disturbances=[JointTorque("wrist", wrist.disturbance_torque)],
                      reference=AffineGainReference("wrist", ("flexor", "extensor"), wrist.reference),
                      outputs=[SiteOutput("fingertip", "position"), SiteOutput("fingertip", "velocity")])
    base = wrist.problem(0.0)
    problem = dataclasses.replace(base, dynamics=FiniteDifferenceDynamics(system, base.dynamics.noise),
                                  cost=dataclasses.replace(base.cost, Wy=np.zeros((6, 6))),
                                  feedback=Feedback(outputs=(0, 1, 2, 3, 4, 5), noise=[1e-7] * 3 + [1e-5] * 3))
    sol = solve(problem)
    assert sol.converged
    assert sol.sd(0)[-1] < 0.5 * solve(base).sd(0)[-1]
    mc = MujocoPlant(system, (("flexor", "extensor"),)).replay(sol, problem, 1000, seed=0)
    assert mc.final[:, 0].std(ddof=1) == pytest.approx(sol.sd(0)[-1], rel=0.10)
