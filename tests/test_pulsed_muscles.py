"""`dynamics.pulsed.PulsedMuscles`, MuJoCo's switching muscles commanded by a fast switch between two
commands, against MuJoCo's own activation rate (`mju_muscleDynamics`, and its average over a Gaussian
activation for the mean's drift), its CasADi node model against its NumPy linearisation, the train
that plays a plan (`step_commands`) against the closed form of the cheapest hold and against a plan
on MuJoCo's step grid, and a study file's `[solver] muscle_commands`: its default, what it refuses,
its barrier."""

import dataclasses
from pathlib import Path

import casadi as ca
import mujoco
import numpy as np
import pytest

from usooc_mj import solver
from usooc_mj.build import problem as build_problem
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.dynamics.pulsed import DUTY_WEIGHT, IPOPT_DEFAULTS, PulsedMuscles, expected_rate
from usooc_mj.fingerprint import problem_fingerprint
from usooc_mj.mjmodels import path
from usooc_mj.mjsystem import MjSystem
from usooc_mj.noise import MotorNoise
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Bernoulli, QuadraticCost
from usooc_mj.solution import Solution
from usooc_mj.solver import WARM_START_OPTIONS, ipopt_options
from usooc_mj.studyfile import StudyFileError, read

SIGMA_M = 0.02
STUDIES = Path(__file__).parents[1] / "studies"
SIX_MUSCLE_REACH = STUDIES / "six_muscle_reach.toml"


@pytest.fixture(scope="module")
def arm():
    """The six-muscle arm: six default <muscle> actuators, tausmooth 0, ctrl noise."""
    return PulsedMuscles(FiniteDifferenceDynamics(MjSystem(path("six_muscle_arm")),
                                                  MotorNoise(act_additive=1e-3, ctrl_multiplicative=SIGMA_M),
                                                  warn_switching=False))


def _node(dyn, seed=0):
    """A mean state (joint angles, velocities, activations 0.05-0.3) and controls u' inside their bounds."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([[0.5, 1.2], rng.uniform(-0.5, 0.5, 2), rng.uniform(0.05, 0.3, 6)])
    u = rng.uniform(dyn.ctrl_lo + 0.05, dyn.ctrl_hi - 0.05)
    return x, u


def test_the_activation_is_the_duty_mean_of_mujocos_rates_at_the_two_commands(arm):
    x, u = _node(arm)
    high, low, duty = arm.commands(x, u)
    lin = arm.derivatives(np.zeros(1), x[None], u[None], np.zeros((1, 0)))
    model = arm.system.model
    for k, j in enumerate(arm.pulsed):
        a, prm, row = x[arm.act_rows[k]], model.actuator_dynprm[j, :3], arm.act_rows[k]
        assert low[j] < a < high[j]  # each command on its own side of the switch
        rate = lambda c, act=a: mujoco.mju_muscleDynamics(c, act, prm)
        expected = duty[k] * rate(high[j]) + (1 - duty[k]) * rate(low[j])
        assert lin.f[0, row] == pytest.approx(expected, rel=1e-9)
        h = 1e-7  # ∂ȧ/∂a at fixed commands, by MuJoCo's function on either smooth side
        slope = lambda c: (rate(c, a + h) - rate(c, a - h)) / (2 * h)
        assert lin.A[0, row, row] == pytest.approx(duty[k] * slope(high[j]) + (1 - duty[k]) * slope(low[j]), rel=1e-5)
        gain = lambda c: (rate(c + h) - rate(c - h)) / (2 * h) * SIGMA_M * c  # the ctrl noise's column at c
        assert lin.G[0, row, 2 * j + 1] == pytest.approx(
            np.sqrt(duty[k] * gain(high[j]) ** 2 + (1 - duty[k]) * gain(low[j]) ** 2), rel=1e-5)
    mechanics = arm.inner.derivatives(np.zeros(1), x[None], low[None], np.zeros((1, 0)))
    np.testing.assert_allclose(lin.f[0, :4], mechanics.f[0, :4], rtol=1e-12)  # the ctrl does not reach the joints


def _gaussian_mean_of_mujocos_rate(u, m, sd, prm, points=200001):
    """E[mju_muscleDynamics(u, a)] over a ~ N(m, sd²), by the rectangle rule on ±8 sd."""
    a = np.linspace(m - 8 * sd, m + 8 * sd, points)
    w = np.exp(-0.5 * ((a - m) / sd) ** 2)
    return float(np.sum(w * np.array([mujoco.mju_muscleDynamics(u, x, prm) for x in a])) / np.sum(w))


@pytest.mark.parametrize("u, m, sd", [(0.109, 0.1, 0.016), (0.12, 0.1, 0.01), (0.5, 0.1, 0.01),
                                      (0.05, 0.1, 0.02), (0.03, 0.04, 0.008), (0.3, 0.25, 0.03)])
def test_the_expected_rate_is_mujocos_rate_averaged_over_the_activations_gaussian(u, m, sd):
    """Across MuJoCo's switch (the high command 0.6 sd above the mean, as the elbow's plans had it)
    and away from it, on the activating and the relaxing side: the closed form's bias E[ȧ] − ȧ(m)
    within 1 % of the quadrature's, and at var = 0 MuJoCo's rate itself."""
    prm = np.array([0.01, 0.04, 0.0])  # MyoSuite's τ_act, τ_deact, tausmooth 0
    at_mean = mujoco.mju_muscleDynamics(u, m, prm)
    assert float(expected_rate(u, m, 0.0, *prm[:2])) == pytest.approx(at_mean, rel=1e-9)
    bias = float(expected_rate(u, m, sd ** 2, *prm[:2])) - at_mean
    assert bias == pytest.approx(_gaussian_mean_of_mujocos_rate(u, m, sd, prm) - at_mean, rel=1e-2)


def _gaussian_mean(g, m, sd, points=20001):
    """E[g(a)] over a ~ N(m, sd²) by the rectangle rule on ±8 sd, g vectorised over a."""
    a = np.linspace(m - 8 * sd, m + 8 * sd, points)
    w = np.exp(-0.5 * ((a - m) / sd) ** 2)
    return float(np.sum(w * g(a)) / np.sum(w))


def test_the_moments_see_both_sides_of_the_switch_in_both_phases(arm):
    """`PulsedNodeModel.over_spread`, which the mean's and the covariance's defects use: for each pulsed
    activation, with its high command 0.6 sd above the mean and its low one 0.6 sd below (trials on both
    sides of MuJoCo's switch in each phase), f, A and the ctrl noise's G² are the duty's mean over the
    two phases of quadratures of MuJoCo's own rate (mju_muscleDynamics) over a ~ N(m_a, P_aa): E[ȧ],
    E[∂ȧ/∂a] and σ(u)² E[(∂ȧ/∂u)²]; every mechanics row is f(m) itself; at P = 0 MuJoCo's rate at the mean."""
    x, u = _node(arm, seed=3)
    sd = 0.02
    n, ns = arm.n_plain, len(arm.pulsed)
    a = x[arm.act_rows]
    u[arm.pulsed] = 0.6 * sd / (1 - a)                      # high = a + 0.6 sd
    u[n:n + ns] = (a - 0.6 * sd - arm.smallest) / (a - arm.smallest)   # low = a − 0.6 sd
    model = arm.node_model(np.zeros(1), np.zeros(0), "taylor", (x[None], u[None]))
    p = model.parameters(x[None], u[None], True)[0]
    xs, us, Ps = ca.SX.sym("x", arm.nx), ca.SX.sym("u", arm.nu), ca.SX.sym("P", arm.nx, arm.nx)
    lin = model.expressions(xs, us, ca.DM(p))
    spread = model.over_spread(xs, us, Ps, lin)
    at = ca.Function("at", [xs, us, Ps], [lin.f, spread.f, spread.A, spread.G])
    f, drift, A, G = (np.array(v) for v in at(x, u, np.diag(np.full(arm.nx, sd ** 2))))
    f, drift = f.ravel(), drift.ravel()
    np.testing.assert_allclose(np.array(at(x, u, np.zeros((arm.nx, arm.nx)))[1]).ravel(), f, rtol=1e-12)
    mechanics = np.setdiff1d(np.arange(arm.nx), arm.act_rows)
    np.testing.assert_allclose(drift[mechanics], f[mechanics], rtol=1e-12)
    high, low, duty = arm.commands(x, u)
    h = 1e-7
    for k, (j, i) in enumerate(zip(arm.pulsed, arm.act_rows)):
        prm = arm.system.model.actuator_dynprm[j, :3]
        rate = np.vectorize(lambda c, act: mujoco.mju_muscleDynamics(c, act, prm))
        d = duty[k]
        mix = lambda g: d * g(high[j]) + (1 - d) * g(low[j])  # noqa: E731
        expected = mix(lambda c: _gaussian_mean(lambda act: rate(c, act), x[i], sd))
        slope = mix(lambda c: _gaussian_mean(lambda act: (rate(c, act + h) - rate(c, act - h)) / (2 * h), x[i], sd))
        gain = mix(lambda c: (SIGMA_M * c) ** 2 * _gaussian_mean(
            lambda act: ((rate(c + h, act) - rate(c - h, act)) / (2 * h)) ** 2, x[i], sd))
        assert drift[i] == pytest.approx(expected, rel=1e-2, abs=1e-3)
        assert A[i, i] == pytest.approx(slope, rel=1e-2)
        assert np.count_nonzero(A[i]) == 1  # ȧ feels its own activation alone
        assert G[i, 2 * j + 1] ** 2 == pytest.approx(gain, rel=2e-2)


def test_the_node_models_expressions_are_the_linearisation(arm):
    """The CasADi path (two inner node models mixed symbolically, B by CasADi's derivative of the mixed
    f) against the NumPy path (derivatives, B from the chain rule by hand)."""
    x, u = _node(arm, seed=1)
    t = np.zeros(1)
    model = arm.node_model(t, np.zeros(0), "taylor", (x[None], u[None]))
    p = model.parameters(x[None], u[None], True)[0]
    xs, us = ca.SX.sym("x", arm.nx), ca.SX.sym("u", arm.nu)
    lin = model.expressions(xs, us, ca.DM(p))
    values = ca.Function("lin", [xs, us], [lin.f, lin.A, lin.B, lin.G])(x, u)
    reference = arm.derivatives(t, x[None], u[None], np.zeros((1, 0)))
    for value, expected in zip(values, (reference.f[0], reference.A[0], reference.B[0], reference.G[0])):
        expected = np.asarray(expected).reshape(np.array(value).shape)
        np.testing.assert_allclose(np.array(value), expected, rtol=1e-5, atol=1e-6 * np.abs(expected).max())


def test_the_effort_is_the_duty_mean_of_the_two_commands_squares(arm):
    x, u = _node(arm, seed=2)
    high, low, duty = arm.commands(x, u)
    R = np.diag(np.arange(1.0, arm.nu + 1))
    expected = sum(R[j, j] * (d * high[j] ** 2 + (1 - d) * low[j] ** 2 + DUTY_WEIGHT * (d ** 2 + u[j] ** 2))
                   for j, d in zip(arm.pulsed, duty))
    assert float(arm.effort(x, u, R)) == pytest.approx(expected, rel=1e-12)


def test_a_plan_that_holds_an_activation_becomes_a_train_that_holds_it_at_the_closed_forms_effort(arm):
    """A plan holding every activation at 0.1 by the cheapest switch (for tausmooth 0 the commands
    2aρ/(1 + ρ) and 2a/(1 + ρ) with ρ = τ_act(a)/τ_deact(a), and the duty that cancels the rates): its
    train at MuJoCo's 2 ms step keeps the nominal activation within 2 % of 0.1 on average, playing only
    the two commands, and its mean u² is no more than 4ρ/(1 + ρ)² a² (the closed form of muscle_pulses
    for the limit of a fast train; MuJoCo's Euler step at 2 ms makes the train cheaper still: 0.295
    against 0.346 measured, as bench_muscle_pulses' second table has it)."""
    a, n, ns = 0.1, arm.n_plain, len(arm.pulsed)
    rho = 0.01 * (0.5 + 1.5 * a) / (0.04 / (0.5 + 1.5 * a))
    high, low = 2 * a / (1 + rho), 2 * a * rho / (1 + rho)
    prm = arm.system.model.actuator_dynprm[0, :3]
    up, down = mujoco.mju_muscleDynamics(high, a, prm), mujoco.mju_muscleDynamics(low, a, prm)
    duty = -down / (up - down)
    x = np.concatenate([[0.5, 1.2, 0.0, 0.0], np.full(6, a)])
    u = np.concatenate([np.full(n, (high - a) / (1 - a)), np.full(ns, (low - arm.smallest[0]) / (a - arm.smallest[0])),
                        np.full(ns, duty)])
    t = np.array([0.0, 0.2])
    plan = Solution(t=t, m=np.tile(x, (2, 1)), P=np.zeros((2, 10, 10)), D=np.zeros((2, 10, 0)), u=np.tile(u, (2, 1)),
                    cost=0.0, converged=True, solver_status="Solve_Succeeded", iterations=0, solve_time_s=0.0,
                    backend="mujoco", state_names=list(arm.state_names), control_names=list(arm.control_names))
    train = arm.step_commands(plan)
    dt = arm.system.model.opt.timestep
    assert train.shape == (int(round(0.2 / dt)), n)
    act, acts = a, []
    for c in train[:, 0]:
        act += dt * mujoco.mju_muscleDynamics(c, act, prm)
        acts.append(act)
    assert np.mean(acts) == pytest.approx(a, rel=2e-2)
    assert set(np.round(train[:, 0], 12)) == {round(high, 12), round(low, 12)}
    assert 0.5 * 4 * rho / (1 + rho) ** 2 < np.mean(train[:, 0] ** 2) / a ** 2 <= 4 * rho / (1 + rho) ** 2


def test_myosuites_elbow_by_pulses_converges_cold_and_its_train_lands_on_the_plan():
    """MyoSuite's elbow (studies/myo_elbow.toml, whose muscles a study file commands by pulses by
    default) without noise at N = 25, α = 0: the solve converges from the engine's cold start, where
    the muscles' own ctrl converges at no N (docs/solver.md), and its replay on the model as written
    ends within 10 mrad of the planned elbow angle, the target (the muscles' own Euler steps and
    ripple; measured −2.5 mrad, 110 iterations)."""
    pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install --no-deps myo-sim==0.2.4 (.ci/run does)")
    spec = read(STUDIES / "myo_elbow.toml")
    problem = spec.problem(0.0, nodes=25, noise_free=True)
    assert isinstance(problem.dynamics, PulsedMuscles)
    plan = solver.solve(problem)
    assert plan.converged, plan.solver_status
    mc = spec.plant().replay(plan, problem, 2, 0)
    assert plan.m[-1, 0] == pytest.approx(spec.target[0], abs=1e-6)
    assert abs(mc.mean[-1, 0] - plan.m[-1, 0]) < 0.010


def _reach_file(tmp_path, solver_table: str, extra: str = ""):
    """studies/six_muscle_reach.toml (which has no [solver] table) with `extra` tables and the [solver]
    table `solver_table` added, its model named by absolute path, in tmp_path; returns the file's path."""
    text = SIX_MUSCLE_REACH.read_text() + extra + ("\n[solver]\n" + solver_table if solver_table else "")
    file = tmp_path / "reach.toml"
    file.write_text(text.replace('"../mjmodels/six_muscle_arm.xml"', f'"{path("six_muscle_arm")}"'))
    return file


def test_a_study_file_pulses_switching_muscles_by_default_and_as_written_on_request(tmp_path):
    """Without [solver] the six-muscle arm's muscles (tausmooth 0) are pulsed: three controls each, the
    effort weight on the first six; muscle_commands = "written" keeps the model's six ctrl; the file's
    tausmooth (the solver's smoothed copy) or a [feedback] table keeps them too. The two problems'
    digests differ, so a sweep never reuses one's result for the other; nor do those of a pulsed
    problem whose mean takes the rates over the spread (the default) and one that takes f(m)."""
    pulsed = read(_reach_file(tmp_path, "")).problem(0.0, nodes=10)
    assert isinstance(pulsed.dynamics, PulsedMuscles) and pulsed.dynamics.nu == 18 and pulsed.dynamics.spread
    at_mean = dataclasses.replace(pulsed, dynamics=PulsedMuscles(pulsed.dynamics.inner, spread=False))
    assert problem_fingerprint(pulsed) != problem_fingerprint(at_mean)
    np.testing.assert_array_equal(np.diag(pulsed.cost.R), [1.0] * 6 + [0.0] * 12)
    written = read(_reach_file(tmp_path, 'muscle_commands = "written"\n')).problem(0.0, nodes=10)
    assert isinstance(written.dynamics, FiniteDifferenceDynamics) and written.dynamics.nu == 6
    assert problem_fingerprint(pulsed) != problem_fingerprint(written)
    assert read(_reach_file(tmp_path, "tausmooth = 0.2\n")).muscle_commands == "written"
    feedback = '[feedback]\nstates = ["elbow"]\nnoise = 1e-6\n'
    assert read(_reach_file(tmp_path, "", extra=feedback)).muscle_commands == "written"


@pytest.mark.parametrize("solver_table, extra, match", [
    ('muscle_commands = "pulsed"\ntausmooth = 0.2\n', "", "tausmooth smooths the switch"),
    ('muscle_commands = "pulsed"\n', '[feedback]\nstates = ["elbow"]\nnoise = 1e-6\n', "no feedback gains"),
    ('muscle_commands = "steady"\n', "", r"one of \['pulsed', 'written'\]"),
])
def test_pulses_a_study_file_cannot_have_are_refused_naming_the_key(tmp_path, solver_table, extra, match):
    with pytest.raises(StudyFileError, match=r"solver\.muscle_commands.*" + match):
        read(_reach_file(tmp_path, solver_table, extra))


def test_pulses_on_a_model_without_a_switching_muscle_are_refused(tmp_path):
    """The tendon reach's muscles are written with tausmooth 0.2: nothing to pulse."""
    text = (STUDIES / "tendon_reach.toml").read_text()
    file = tmp_path / "tendon.toml"
    file.write_text(text.replace('"../mjmodels/tendon_arm.xml"', f'"{path("tendon_arm")}"')
                    .replace("[solver]\n", '[solver]\nmuscle_commands = "pulsed"\n'))
    with pytest.raises(StudyFileError, match=r"solver\.muscle_commands.*no <muscle>"):
        read(file)


def test_the_replay_plays_the_train_as_a_plan_on_the_step_grid_would(arm):
    """MujocoPlant.replay of a pulsed plan (its train passed step by step, the statistics on the plan's
    nodes) against the same train written as a plan of its own on MuJoCo's step grid, whose command
    interpolates to the train's at every step: the same draws, so the same trials to rounding."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 0.1, 6)
    x0 = np.concatenate([[0.5, 1.2, 0.0, 0.0], np.full(6, 0.1)])
    m = np.tile(x0, (len(t), 1))
    m[:, 4:] += 0.05 * rng.random((len(t), 6))
    u = np.column_stack([rng.uniform(0.1, 0.9, (len(t), 12)), rng.uniform(0.2, 0.8, (len(t), 6))])
    plan = Solution(t=t, m=m, P=np.zeros((len(t), 10, 10)), D=np.zeros((len(t), 10, 0)), u=u, cost=0.0,
                    converged=True, solver_status="Solve_Succeeded", iterations=0, solve_time_s=0.0, backend="mujoco",
                    state_names=list(arm.state_names), control_names=list(arm.control_names))
    cost = QuadraticCost(R=np.eye(arm.nu), Qf=np.zeros((10, 10)), r=np.zeros(10))
    problem = build_problem(arm, Bernoulli(0.0), x0, 1e-6 * np.eye(10), 0.1, 5, cost, {})
    plant = MujocoPlant(arm.system, antagonists=())
    pulsed = plant.replay(plan, problem, 8, 11)
    train = arm.step_commands(plan)
    steps = np.arange(len(train) + 1) * arm.system.model.opt.timestep
    on_steps = Solution(t=steps, m=np.zeros((len(steps), 10)), P=np.zeros((len(steps), 10, 10)),
                        D=np.zeros((len(steps), 10, 0)), u=np.vstack([train, train[-1:]]), cost=0.0, converged=True,
                        solver_status="Solve_Succeeded", iterations=0, solve_time_s=0.0, backend="mujoco",
                        state_names=list(arm.state_names), control_names=list(arm.inner.control_names))
    written = build_problem(arm.inner, Bernoulli(0.0), x0, 1e-6 * np.eye(10), 0.1, len(train), QuadraticCost(
        R=np.eye(6), Qf=np.zeros((10, 10)), r=np.zeros(10)), {})
    direct = plant.replay(on_steps, written, 8, 11)
    np.testing.assert_allclose(pulsed.final, direct.final, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pulsed.mean, direct.mean[::len(train) // 5], rtol=0, atol=1e-12)


def test_pulsed_problems_get_the_monotone_barrier_and_a_studys_own_options_still_win(arm):
    """The engine's Ipopt options for a pulsed problem take its monotone barrier (IPOPT_DEFAULTS, the
    measured default for these muscles); a study's own Ipopt options override it, and a warm start's
    μ overrides both; a backend without defaults keeps the engine's adaptive barrier."""
    pulsed = ipopt_options(arm, "taylor", 100, None, None, False, None)
    assert pulsed["mu_strategy"] == IPOPT_DEFAULTS["mu_strategy"] == "monotone"
    assert pulsed["mu_init"] == IPOPT_DEFAULTS["mu_init"]
    assert ipopt_options(arm, "taylor", 100, None, None, False, {"mu_strategy": "adaptive"})["mu_strategy"] == "adaptive"
    assert ipopt_options(arm, "taylor", 100, None, WARM_START_OPTIONS, False, None)["mu_init"] == WARM_START_OPTIONS["mu_init"]
    assert ipopt_options(arm.inner, "taylor", 100, None, None, False, None)["mu_strategy"] == "adaptive"
