"""Monte Carlo replay in MuJoCo against the predicted moments and against closed forms."""

import dataclasses

import numpy as np
import pytest

from usooc_mj.errors import SimulationError
from usooc_mj.mjsystem import MjSystem
from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.problem import Bernoulli
from usooc_mj.solution import Solution
from usooc_mj.solver import solve
from usooc_mj.studies import wrist


@pytest.fixture(scope="module")
def system():
    return wrist.system()


def constant_command(u, T=wrist.T, N=wrist.N):
    t = np.linspace(0, T, N + 1)
    K = len(t)
    return Solution(t=t, m=np.zeros((K, 4)), P=np.zeros((K, 4, 4)), D=np.zeros((K, 4, 1)),
                    u=np.tile(u, (K, 1)), cost=0.0, converged=True, solver_status="test", iterations=0,
                    solve_time_s=0.0, backend="test", state_names=[], control_names=[])


def check_moments(sol, mc):
    """θ(T) replayed against predicted, to four standard errors of the sample: the mean within
    4 sd/√n plus 1e-3 rad, twice the grid's bias on it (5.1e-4 rad: the noise-free replay at α = 1
    against the collocated mean); the sd within 4·√(1/(2(n − 1))) relative (measured: within 0.8 %
    at α = 0.5, n = 1000, and 3.4 % at n = 2000 over the five α; issue 2's bar is 10 %)."""
    theta = mc.final[:, 0]
    pred_mean, pred_sd = sol.m[-1, 0], np.sqrt(sol.P[-1, 0, 0])
    n = len(theta)
    assert abs(theta.mean() - pred_mean) <= 4 * pred_sd / np.sqrt(n) + 1e-3
    assert abs(theta.std(ddof=1) / pred_sd - 1) <= 4 * np.sqrt(1 / (2 * (n - 1)))


def test_predicted_moments_match_monte_carlo(system):
    """Issue 2's bar on a fast configuration: α = 0.5, 1000 trials."""
    sol = solve(wrist.problem(0.5, "symbolic"))
    mc = replay_mujoco(system, wrist.NOISE, sol, Bernoulli(0.5), wrist.M0, wrist.P0, 1000, seed=1)
    check_moments(sol, mc)


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0])
def test_predicted_moments_match_monte_carlo_2000_trials(system, alpha):
    sol = solve(wrist.problem(alpha, "mujoco"))
    mc = replay_mujoco(system, wrist.NOISE, sol, Bernoulli(alpha), wrist.M0, wrist.P0, 2000, seed=0)
    check_moments(sol, mc)


def test_deterministic_replay_lands_where_the_nlp_predicts(system):
    """No noise, ξ ≡ 1, x0 = m0: the replayed mean equals the collocated mean up to discretisation."""
    sol = solve(wrist.problem(1.0, "symbolic"))
    mc = replay_mujoco(system, MotorNoise(), sol, Bernoulli(1.0), wrist.M0, 1e-16 * np.eye(4), 2, seed=0)
    np.testing.assert_allclose(mc.mean[:, 0], sol.m[:, 0], atol=2e-3)


def test_activation_noise_has_the_closed_form_variance(system):
    """a' = (u − a)/ρ + σa ẇ1 + (σm u/ρ) ẇ2 at constant u: Var a(t) = (σa² + σm²u²/ρ²)·ρ/2·(1 − e^{−2t/ρ}).

    u = 0.02 sits near the lower bound, so the noisy control often dips below 0: the variance is only
    right if the replay does not clamp it.
    """
    u, noise = 0.02, MotorNoise(act_additive=2e-3, ctrl_multiplicative=0.2)
    sol = constant_command([u, u])
    m0 = np.array([0.0, 0.0, u, u])
    mc = replay_mujoco(system, noise, sol, Bernoulli(0.0), m0, 1e-16 * np.eye(4), 4000, seed=3)
    rho, T = wrist.RHO, wrist.T
    var = (noise.act_additive**2 + (noise.ctrl_multiplicative * u / rho) ** 2) * rho / 2 * (1 - np.exp(-2 * T / rho))
    sample = mc.final[:, 2:].var(axis=0, ddof=1)
    se = var * np.sqrt(2 / (mc.n - 1))  # standard error of a Gaussian sample variance
    assert np.all(np.abs(sample - var) < 4 * se), (sample, var)
    np.testing.assert_allclose(mc.final[:, 2:].mean(axis=0), u, atol=4 * np.sqrt(var / mc.n))


def test_replay_is_reproducible_from_its_seed(system):
    sol = constant_command([0.1, 0.05])
    runs = [replay_mujoco(system, wrist.NOISE, sol, Bernoulli(0.5), wrist.M0, wrist.P0, 50, seed=s) for s in (7, 7, 8)]
    np.testing.assert_array_equal(runs[0].final, runs[1].final)
    np.testing.assert_array_equal(runs[0].xi, runs[1].xi)
    assert not np.array_equal(runs[0].final, runs[2].final)


def test_disturbed_trials_are_those_with_xi_one(system):
    sol = solve(wrist.problem(0.5, "symbolic"))
    mc = replay_mujoco(system, MotorNoise(), sol, Bernoulli(0.5), wrist.M0, 1e-16 * np.eye(4), 200, seed=0)
    struck = mc.xi[:, 0] == 1
    assert 0.35 < struck.mean() < 0.65
    # τp pushes towards flexion (Eq. 27): struck trials end further along than the others
    assert mc.final[struck, 0].min() > mc.final[~struck, 0].max()


def test_nan_from_the_simulation_is_an_error(tmp_path):
    """A wrist whose hinge has a huge negative damping blows up; the replay must say so."""
    xml = (wrist.mjmodels.path("wrist").read_text()).replace('damping="0.05"', 'damping="-1e12"')
    path = tmp_path / "unstable.xml"
    path.write_text(xml)
    with pytest.raises(SimulationError, match="unstable .NaN, Inf or huge qacc. in 10 of 10 trials"):
        replay_mujoco(wrist.system(path), wrist.NOISE, constant_command([0.1, 0.1]), Bernoulli(0.5), wrist.M0, wrist.P0,
               10, seed=0)


def test_symbolic_replay_has_the_closed_form_ornstein_uhlenbeck_covariance():
    """dx = −a x dt + g dW per component (a = 1, 2; g = 0.3, 0.1): Var x_i(T) = g_i²(1 − e^{−2 a_i T})/(2 a_i),
    and the components stay uncorrelated: Euler–Maruyama on the symbolic model's own equations."""
    import casadi as ca

    from usooc_mj.dynamics.symbolic import SymbolicDynamics
    from usooc_mj.montecarlo import replay_symbolic

    a, g, T = np.array([1.0, 2.0]), np.array([0.3, 0.1]), 1.0
    dyn = SymbolicDynamics(2, 1, 1, 2, drift=lambda x, u, t, xi: -ca.DM(a) * x,
                           diffusion=lambda x, u, t: ca.diag(ca.DM(g)), ctrl_lo=[-1], ctrl_hi=[1],
                           state_names=["x1", "x2"], control_names=["u"])
    sol = Solution(t=np.linspace(0, T, 21), m=np.zeros((21, 2)), P=np.zeros((21, 2, 2)), D=np.zeros((21, 2, 1)),
                   u=np.zeros((21, 1)), cost=0.0, converged=True, solver_status="test", iterations=0,
                   solve_time_s=0.0, backend="test", state_names=[], control_names=[])
    mc = replay_symbolic(dyn, sol, Bernoulli(0.0), np.zeros(2), np.zeros((2, 2)), 4000, seed=5, steps_per_interval=50)
    var = g**2 * (1 - np.exp(-2 * a * T)) / (2 * a)
    sample = mc.final.var(axis=0, ddof=1)
    assert np.all(np.abs(sample / var - 1) < 4 * np.sqrt(2 / 4000) + 0.01), (sample, var)  # + EM bias O(dt)
    assert abs(np.corrcoef(mc.final.T)[0, 1]) < 4 / np.sqrt(4000)


def test_symbolic_replay_gives_each_trial_its_own_diffusion():
    """dx = ξ dt + x dW₁ + 0 dW₂ from x(0) = 0: a trial with ξ = 0 never moves, one with ξ = 1
    does; any mix-up of the trials' G entries would move the first kind."""
    import casadi as ca

    from usooc_mj.dynamics.symbolic import SymbolicDynamics
    from usooc_mj.montecarlo import replay_symbolic

    dyn = SymbolicDynamics(1, 1, 1, 2, drift=lambda x, u, t, xi: xi, diffusion=lambda x, u, t: ca.horzcat(x, 0),
                           ctrl_lo=[-1], ctrl_hi=[1], state_names=["x"], control_names=["u"])
    sol = Solution(t=np.linspace(0, 1, 11), m=np.zeros((11, 1)), P=np.zeros((11, 1, 1)), D=np.zeros((11, 1, 1)),
                   u=np.zeros((11, 1)), cost=0.0, converged=True, solver_status="test", iterations=0,
                   solve_time_s=0.0, backend="test", state_names=[], control_names=[])
    mc = replay_symbolic(dyn, sol, Bernoulli(0.5), np.zeros(1), np.zeros((1, 1)), 200, seed=1)
    calm = mc.xi[:, 0] == 0
    assert 50 < calm.sum() < 150
    assert np.all(mc.final[calm] == 0)
    assert np.all(mc.final[~calm] != 0)


MUSCLE = """<mujoco><option timestep="{dt}"/>
  <worldbody><body><joint name="hinge" type="hinge" axis="0 1 0" damping="5" range="-60 60"/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/></body></worldbody>
  <tendon><fixed name="t"><joint joint="hinge" coef="0.02"/></fixed></tendon>
  <actuator><muscle name="m" tendon="t" ctrlrange="0 1" timeconst="{tau} {tau}"/></actuator></mujoco>"""


@pytest.mark.parametrize("dt", [0.002, 0.0005])
def test_a_muscles_activation_noise_holds_the_continuous_variance_at_mujocos_euler_step(tmp_path, dt):
    """A <muscle> with equal time constants τ at a = 1/3, where MuJoCo's rate is (u − a)/τ on both
    sides of its switch (τ_act (0.5 + 1.5 a) = τ_deact / (0.5 + 1.5 a) = τ), held at u = 1/3 under
    activation noise σa: the SDE's variance σa² τ/2 (1 − e^(−2t/τ)), not the σa² τ/(2 − dt/τ) that the
    explicit Euler step holds with each step's full σa² dt (+25 % at τ = 5 ms, dt = 2 ms; +6 % at
    0.5 ms). The mechanics are irrelevant: a muscle's activation ODE does not feel them."""
    tau, u, sigma = 0.005, 1 / 3, 0.02
    path = tmp_path / "muscle.xml"
    path.write_text(MUSCLE.format(dt=dt, tau=tau))
    system = MjSystem(path)
    T, N = 0.05, 5  # 10 time constants: the variance at 1 − e^-20 of its stationary value
    sol = constant_command([u], T=T, N=N)
    sol = dataclasses.replace(sol, m=np.tile([0.0, 0.0, u], (N + 1, 1)), P=np.zeros((N + 1, 3, 3)),
                              D=np.zeros((N + 1, 3, 1)))
    m0 = np.array([0.0, 0.0, u])
    mc = replay_mujoco(system, MotorNoise(act_additive=sigma), sol, Bernoulli(0.0), m0, np.zeros((3, 3)), 4000, seed=5)
    var = sigma ** 2 * tau / 2 * (1 - np.exp(-2 * T / tau))
    sample = mc.final[:, 2].var(ddof=1)
    se = var * np.sqrt(2 / (mc.n - 1))
    assert abs(sample - var) < 4 * se, (sample, var, sigma ** 2 * tau / (2 - dt / tau))
