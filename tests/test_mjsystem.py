"""MJCF plumbing: a state-dependent ξ (velocity field at a site) and site outputs, against
MuJoCo's own Jacobians computed independently with mj_jacSite."""

import mujoco
import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.errors import ModelError
from usooc_mj.disturbances import SitePositionField, SiteVelocityField
from usooc_mj.mjsystem import MjSystem, SiteOutput

GAIN = 1.5  # N·s/m, the field F_x = 1.5·ξ·ẏ of Fig 3A


@pytest.fixture(scope="module")
def arm():
    return MjSystem(mjmodels.path("arm"), [SiteVelocityField("hand", GAIN, force_axis=0, velocity_axis=1)],
                    outputs=[SiteOutput("hand", "acceleration", (0, 1)), SiteOutput("hand", "position", (0, 1))])


def random_states(rng, m, n):
    q = rng.uniform(m.jnt_range[:, 0] + 0.2, m.jnt_range[:, 1] - 0.2, (n, m.nq))
    return np.concatenate([q, rng.uniform(-2, 2, (n, m.nv)), rng.uniform(0, 1, (n, m.na))], axis=1)


def _forward_with_hand_force(m, x, u, force):
    """(MjData after mj_forward with force(d, jac) (3,) N at the hand written through mj_jacSite by
    hand, jac): the hand's force from the state, applied as the joint torque Jᵀ F."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:] = x[:m.nq], x[m.nq:m.nq + m.nv], x[m.nq + m.nv:], u
    mujoco.mj_forward(m, d)
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jac, None, m.site("hand").id)
    d.qfrc_applied[:] = jac.T @ force(d, jac)
    mujoco.mj_forward(m, d)
    return d, jac


def reference(m, x, u, xi):
    """qacc by plain mj_forward with the field's force written through mj_jacSite by hand."""
    d, jac = _forward_with_hand_force(m, x, u, lambda d, jac: np.array([GAIN * xi * (jac @ d.qvel)[1], 0, 0]))
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return d.qacc.copy(), np.linalg.solve(M, jac.T @ np.array([GAIN * (jac @ d.qvel)[1], 0, 0])), d, jac


def test_velocity_field_force_and_its_C(arm, rng):
    m = arm.model
    x = random_states(rng, m, 8)
    u = rng.uniform(0, 1, (8, m.nu))
    xi = rng.uniform(0, 1, (8, 1))
    f, _ = arm.evaluate(np.zeros(8), x, u, xi)
    lin = FiniteDifferenceDynamics(arm).derivatives(np.zeros(8), x, u, xi)
    for k in range(8):
        qacc, C, _, _ = reference(m, x[k], u[k], xi[k, 0])
        np.testing.assert_allclose(f[k, m.nq:m.nq + m.nv], qacc, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(lin.C[k, m.nq:m.nq + m.nv, 0], C, rtol=1e-6, atol=1e-8)


def test_site_outputs_are_position_and_acceleration(arm, rng):
    m = arm.model
    x = random_states(rng, m, 5)
    u = rng.uniform(0, 1, (5, m.nu))
    f, y = arm.evaluate(np.zeros(5), x, u, np.zeros((5, 1)))
    for k in range(5):
        _, _, d, jac = reference(m, x[k], u[k], 0.0)
        np.testing.assert_allclose(y[k, 2:], d.site_xpos[m.site("hand").id][:2], atol=1e-12)
        # acceleration = d/dt (J q̇) along the motion, by a small step of the state
        dt = 1e-6
        d2 = mujoco.MjData(m)
        d2.qpos[:] = x[k, :m.nq] + dt * x[k, m.nq:m.nq + m.nv]
        d2.qvel[:] = x[k, m.nq:m.nq + m.nv] + dt * f[k, m.nq:m.nq + m.nv]
        mujoco.mj_forward(m, d2)
        jac2 = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d2, jac2, None, m.site("hand").id)
        acc = (jac2 @ d2.qvel - jac @ x[k, m.nq:m.nq + m.nv]) / dt
        np.testing.assert_allclose(y[k, :2], acc[:2], rtol=1e-4, atol=1e-4)


STIFFNESS = 200.0  # N/m, paper 001's divergent field (Methods, "Goal-directed reaching", task 4)


def divergent_reference(m, x, u, xi):
    """qacc by plain mj_forward with F_x = 200·ξ·p_x at the hand written through mj_jacSite by hand."""
    site = m.site("hand").id
    d, _ = _forward_with_hand_force(m, x, u, lambda d, jac: np.array([STIFFNESS * xi * d.site_xpos[site][0], 0, 0]))
    return d.qacc.copy()


def test_position_field_force_and_its_derivatives(rng):
    """The divergent field's qacc against Jᵀ F written by hand, and its A and C against central
    differences of that hand-written reference (a second implementation of the same dynamics)."""
    arm = MjSystem(mjmodels.path("arm"), [SitePositionField("hand", STIFFNESS, force_axis=0, position_axis=0)])
    m = arm.model
    x = random_states(rng, m, 6)
    u = rng.uniform(0, 1, (6, m.nu))
    xi = np.ones((6, 1))
    f, _ = arm.evaluate(np.zeros(6), x, u, xi)
    lin = FiniteDifferenceDynamics(arm).derivatives(np.zeros(6), x, u, xi)
    h = 1e-6
    for k in range(6):
        np.testing.assert_allclose(f[k, m.nq:m.nq + m.nv], divergent_reference(m, x[k], u[k], 1.0), rtol=1e-9, atol=1e-9)
        dq = np.column_stack([(divergent_reference(m, x[k] + h * e, u[k], 1.0)
                               - divergent_reference(m, x[k] - h * e, u[k], 1.0)) / (2 * h)
                              for e in np.eye(m.nq + m.nv + m.na)[:m.nq]])
        np.testing.assert_allclose(lin.A[k, m.nq:m.nq + m.nv, :m.nq], dq, rtol=1e-4, atol=1e-4)
        C = (divergent_reference(m, x[k], u[k], 1.0) - divergent_reference(m, x[k], u[k], 0.0))
        np.testing.assert_allclose(lin.C[k, m.nq:m.nq + m.nv, 0], C, rtol=1e-6, atol=1e-8)
    # the field is felt: at these states it moves qacc by rad/s² per unit ξ
    assert np.abs(lin.C[:, m.nq:m.nq + m.nv, 0]).max() > 1.0


def test_position_field_axis_is_checked():
    with pytest.raises(ValueError, match="position_axis must be 0, 1 or 2"):
        MjSystem(mjmodels.path("arm"), [SitePositionField("hand", STIFFNESS, force_axis=0, position_axis=3)])


def test_unknown_site_is_named(rng):
    with pytest.raises(ModelError, match="no site named 'fingertip'"):
        MjSystem(mjmodels.path("arm"), [SiteVelocityField("fingertip", GAIN, 0, 1)])


def test_output_sensitivity_to_xi_is_the_fields_acceleration(arm, rng):
    """Ey = ∂y/∂ξ: the field F_x = 1.5 ξ ẏ is linear in ξ, so the hand's acceleration moves by
    exactly y(ξ = 1) − y(ξ = 0) per unit ξ, and the position not at all. Independent of the
    differencing: two plain evaluations."""
    m = arm.model
    x = random_states(rng, m, 6)
    u = rng.uniform(0, 1, (6, m.nu))
    lin = FiniteDifferenceDynamics(arm).derivatives(np.zeros(6), x, u, np.full((6, 1), 0.3))
    _, y1 = arm.evaluate(np.zeros(6), x, u, np.ones((6, 1)))
    _, y0 = arm.evaluate(np.zeros(6), x, u, np.zeros((6, 1)))
    np.testing.assert_allclose(lin.Ey[:, :2, 0], (y1 - y0)[:, :2], rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(lin.Ey[:, 2:, 0], 0.0, atol=1e-9)
    assert np.abs(lin.Ey[:, :2, 0]).max() > 0.1  # m/s² per unit ξ: the field is felt at the hand
