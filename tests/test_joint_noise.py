"""Additive joint-torque noise (MotorNoise.joint_additive, the w_M of Van Wouwe et al. 2022): its G
columns against M(q)⁻¹ from MuJoCo's mass matrix, their derivative in q inside the NLP, and the
predicted velocity variance of a damped hinge against its closed form and a Monte Carlo replay."""

from dataclasses import replace

import casadi as ca
import mujoco
import numpy as np
import pytest

from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.disturbances import JointTorque
from usooc_mj.mjsystem import MjSystem
from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.solver import solve
from usooc_mj.studies import arm

SIGMA = 0.05  # N·m/√Hz: Table 4 of Van Wouwe et al. 2022, σ² = 0.05² (N·m)²/Hz at shoulder and elbow


@pytest.fixture(scope="module")
def arm_system():
    return arm.system()


@pytest.fixture(scope="module")
def arm_states():
    """Four nodes of the arm inside its joint ranges: t (4,), x (4, nx), u (4, nu), ξ (4, 1)."""
    x = np.zeros((4, 10))
    x[:, 0], x[:, 1] = [-0.2, 0.4, 0.9, 1.4], [0.2, 0.9, 1.6, 2.3]
    x[:, 2:4] = [[0.5, -1.0], [1.5, 0.3], [-0.7, 2.0], [0.0, 0.0]]
    x[:, 4:] = np.linspace(0.05, 0.4, 6)
    return np.linspace(0, 0.5, 4), x, np.full((4, 6), 0.1), np.full((4, 1), 0.5)


def inverse_mass_matrix(system, q):
    """M(q)⁻¹ (nv, nv) in 1/(kg·m²) from MuJoCo's dense mass matrix at qpos q."""
    data = mujoco.MjData(system.model)
    data.qpos[:] = q
    mujoco.mj_forward(system.model, data)
    M = np.zeros((system.nv, system.nv))
    mujoco.mj_fullM(system.model, data, M)
    return np.linalg.inv(M)


def test_joint_noise_must_be_finite_and_not_negative():
    for bad in (-1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="joint_additive"):
            MotorNoise(joint_additive=bad)


def test_torque_columns_are_sigma_times_the_inverse_mass_matrix(arm_system, arm_states):
    """G's last nv columns are σ·M(q)⁻¹ in the qvel rows and zero elsewhere; everything else,
    the first 2·nu columns of G included, is bit for bit what it is without joint noise."""
    t, x, u, xi = arm_states
    base = MotorNoise(act_additive=2e-4, ctrl_multiplicative=2e-2)
    dyn = FiniteDifferenceDynamics(arm_system, replace(base, joint_additive=SIGMA))
    without = FiniteDifferenceDynamics(arm_system, base)
    nq, nv, nu = arm_system.nq, arm_system.nv, arm_system.nu
    assert (dyn.nw, without.nw, dyn.nxi) == (2 * nu + nv, 2 * nu, 1)
    lin, lin0 = dyn.derivatives(t, x, u, xi), without.derivatives(t, x, u, xi)
    assert lin.G.shape == (4, arm_system.nx, 2 * nu + nv) and lin.C.shape == lin0.C.shape
    for name in lin._fields:
        expected = getattr(lin0, name)
        got = getattr(lin, name)[..., :2 * nu] if name == "G" else getattr(lin, name)
        np.testing.assert_array_equal(got, expected, err_msg=name)
    for k in range(4):
        torque = lin.G[k][:, 2 * nu:]
        reference = SIGMA * inverse_mass_matrix(arm_system, x[k, :nq])
        np.testing.assert_allclose(torque[nq:nq + nv], reference, rtol=1e-6, atol=1e-6 * np.abs(reference).max())
        assert np.all(torque[:nq] == 0) and np.all(torque[nq + nv:] == 0)


def test_node_model_gives_the_torque_columns_their_derivative_in_q(arm_system, arm_states):
    """Inside the NLP, ∂G/∂q_elbow of the torque columns (the node model's expression of x,
    differentiated by CasADi) is a centred difference of σ·M(q)⁻¹ in the elbow angle."""
    t, x, u, xi = arm_states
    dyn = FiniteDifferenceDynamics(arm_system, MotorNoise(joint_additive=SIGMA))
    model = dyn.node_model(t, xi[0], "taylor", (x, u))
    p = model.parameters(x, u, True)
    xs, us, ps = ca.SX.sym("x", dyn.nx), ca.SX.sym("u", dyn.nu), ca.SX.sym("p", model.size)
    lin = model.expressions(xs, us, ps)
    assert lin.G.shape == (dyn.nx, dyn.nw) and lin.C.shape == (dyn.nx, dyn.nxi) and lin.Ey.shape == (dyn.ny, dyn.nxi)
    torque = lin.G[:, 2 * dyn.nu:]
    columns = ca.Function("columns", [xs, us, ps], [torque, ca.jacobian(ca.vec(torque), xs[1])])
    nq, nv, h = arm_system.nq, arm_system.nv, 1e-5
    for k in range(4):
        value, slope = (np.array(v) for v in columns(x[k], u[k], p[k]))
        slope = slope.reshape(dyn.nx, nv, order="F")
        at_node = dyn.derivatives(t[k:k + 1], x[k:k + 1], u[k:k + 1], xi[k:k + 1]).G[0, :, 2 * dyn.nu:]
        np.testing.assert_allclose(value, at_node, rtol=0, atol=1e-12)
        up, down = x[k, :nq].copy(), x[k, :nq].copy()
        up[1] += h
        down[1] -= h
        reference = SIGMA * (inverse_mass_matrix(arm_system, up) - inverse_mass_matrix(arm_system, down)) / (2 * h)
        assert np.abs(reference).max() > 0.1  # M depends on the elbow angle: the check has something to see
        np.testing.assert_allclose(slope[nq:nq + nv], reference, rtol=0, atol=1e-4 * np.abs(reference).max())
        assert np.all(slope[:nq] == 0) and np.all(slope[nq + nv:] == 0)


INERTIA, DAMPING = 0.01, 0.05  # kg·m², N·m·s/rad: b/I = 5/s
HINGE = f"""
<mujoco model="damped hinge">
  <option timestep="1e-3" integrator="Euler" gravity="0 0 0"/>
  <worldbody>
    <body name="link">
      <joint name="hinge" type="hinge" axis="0 0 1" damping="{DAMPING}"/>
      <inertial pos="0 0 0" mass="1" diaginertia="{INERTIA} {INERTIA} {INERTIA}"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor" joint="hinge" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""


def hinge_variances(t):
    """The closed form of I ω' = u − b ω + σ ẇ from rest at t = 0: (Var q (rad²), Var ω (rad²/s²)).

    Var ω solves P_vv' = −2(b/I) P_vv + σ²/I²; q = ∫ω."""
    lam = DAMPING / INERTIA
    var_v = SIGMA**2 / (2 * DAMPING * INERTIA) * (1 - np.exp(-2 * lam * t))
    var_q = (SIGMA / DAMPING) ** 2 * (t - 2 / lam * (1 - np.exp(-lam * t)) + (1 - np.exp(-2 * lam * t)) / (2 * lam))
    return var_q, var_v


def test_hinge_variance_solved_and_replayed(tmp_path):
    """The USOOC solution's P on a damped hinge (reach ω = 1 rad/s at T = 0.5 s with least effort)
    follows the closed form, and 4000 MuJoCo trials of its command have that variance at T.

    Tolerances: the solve's trapezoidal P (h·b/I = 0.125) within 0.5 % of the closed form for Var ω
    (measured: 0.11 % at worst over the nodes) and within 0.5 % of Var q(T) for Var q (measured:
    0.07 %, at the first nodes, where Var q ~ t³ is small); the sample variance of n Gaussian draws
    has standard error var·√(2/(n − 1)) (2.2 % at n = 4000), and the replay is held to 4 of them,
    its Euler step (dt·b/I = 0.5 %) well inside (measured at seed 11: Var ω −0.2 %, Var q −3.0 %)."""
    path = tmp_path / "hinge.xml"
    path.write_text(HINGE)
    system = MjSystem(path, disturbances=[JointTorque("hinge", np.ones_like)])
    noise = MotorNoise(joint_additive=SIGMA)
    dyn = FiniteDifferenceDynamics(system, noise)
    problem = Problem(dynamics=dyn, xi=Bernoulli(0.0), m0=np.zeros(2), P0=np.zeros((2, 2)), T=0.5, N=20,
                      cost=QuadraticCost(R=[[1.0]], Qf=np.zeros((2, 2)), r=np.zeros(2)), terminal_mean={1: 1.0})
    sol = solve(problem)
    assert sol.converged
    var_q, var_v = hinge_variances(sol.t)
    np.testing.assert_allclose(sol.P[1:, 1, 1], var_v[1:], rtol=5e-3)
    np.testing.assert_allclose(sol.P[1:, 0, 0], var_q[1:], rtol=0, atol=5e-3 * var_q[-1])
    mc = replay_mujoco(system, noise, sol, problem.xi, problem.m0, problem.P0, 4000, seed=11)
    sample = mc.final.var(axis=0, ddof=1)
    se = np.sqrt(2 / (mc.n - 1))
    assert abs(sample[1] / var_v[-1] - 1) < 4 * se, (sample[1], var_v[-1])
    assert abs(sample[0] / var_q[-1] - 1) < 4 * se, (sample[0], var_q[-1])
    assert abs(mc.final[:, 1].mean() - 1.0) < 4 * np.sqrt(var_v[-1] / mc.n)
