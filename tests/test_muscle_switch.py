"""MuJoCo's <muscle> with tausmooth 0 switches its time constant where ctrl u equals activation a
(`mju_muscleDynamics`): the finite differences of the MuJoCo backend take the slopes of the node's own
side there, never an average across the switch.

Checked on the six-muscle arm (six default muscles, tausmooth 0) against one-sided differences of
`mujoco.mju_muscleDynamics` itself, at nodes a hair's breadth either side of u = a, and away from it
against centred ones.
"""

import casadi as ca
import mujoco
import numpy as np
import pytest

from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.mjsystem import MjSystem
from usooc_mj.mjmodels import path


@pytest.fixture(scope="module")
def arm():
    """The six-muscle arm's written ctrl, differenced on purpose: its switch is what these tests check."""
    return FiniteDifferenceDynamics(MjSystem(path("six_muscle_arm")), warn_switching=False)


def _slopes(prm, u, a, side, h=1e-7):
    """(∂ȧ/∂u, ∂ȧ/∂a) of mju_muscleDynamics at (u, a), one-sided on `side` of u = a (+1: u > a,
    activating) or centred (side 0), by differences of MuJoCo's own function."""
    g = lambda uu, aa: mujoco.mju_muscleDynamics(uu, aa, prm[:3])
    if side == 0:
        return (g(u + h, a) - g(u - h, a)) / (2 * h), (g(u, a + h) - g(u, a - h)) / (2 * h)
    # a point on the side, far enough that a stencil of 2h stays there: the function is smooth on it
    du = side * 4 * h
    return ((g(u + du + h, a) - g(u + du - h, a)) / (2 * h),
            (g(u + du, a + h) - g(u + du, a - h)) / (2 * h))


@pytest.mark.parametrize("offset", [1e-9, -1e-9, 0.0, 0.05, -0.05])
def test_activation_slopes_are_those_of_the_nodes_side_of_the_switch(arm, offset):
    m = arm.system.model
    assert len(arm.kinks) == m.nu  # every muscle of this arm switches: tausmooth 0
    x = np.zeros(arm.nx)
    x[0], x[1] = 0.5, 1.2  # shoulder, elbow (rad)
    act = np.linspace(0.2, 0.45, m.nu)
    x[arm.system.act_index] = act
    u = act + offset
    lin = arm.derivatives(np.zeros(1), x[None], u[None], np.zeros((1, arm.nxi)))
    side = 0 if abs(offset) > 1e-3 else (1 if offset > 0 else -1)  # u = a exactly: MuJoCo deactivates
    for i in range(m.nu):
        ia = arm.system.act_index[i]
        dudot, dadot = _slopes(m.actuator_dynprm[i], u[i], act[i], side)
        # to 1e-4: the backend's stencil is centred up to a step (1e-5) from the node, on its side;
        # across the switch the slopes differ by a factor of 2-6
        assert lin.B[0, ia, i] == pytest.approx(dudot, rel=1e-4)
        assert lin.A[0, ia, ia] == pytest.approx(dadot, rel=1e-4)
    if side != 0:  # the two sides differ (by the ratio of the time constants), so the check can fail
        other = _slopes(m.actuator_dynprm[0], u[0], act[0], -side)
        assert abs(other[0] - lin.B[0, arm.system.act_index[0], 0]) > 0.5 * abs(other[0])


def test_second_differences_of_the_activation_stay_on_one_side(arm):
    """∂²ȧ/∂u∂a at u − a = 1e-9 (inside the second-difference step) is the activating side's, which a
    stencil straddling the switch would replace by a jump over h² (orders of magnitude larger)."""
    m = arm.system.model
    x = np.zeros(arm.nx)
    x[0], x[1] = 0.5, 1.2
    act = np.full(m.nu, 0.3)
    x[arm.system.act_index] = act
    u = act + 1e-9
    node = arm.node_model(np.zeros(1), np.zeros(arm.nxi), "taylor", (x[None], u[None]))
    params = node.parameters(x[None], u[None], True)
    i, ia = 0, arm.system.act_index[0]
    g = lambda uu, aa: mujoco.mju_muscleDynamics(uu, aa, m.actuator_dynprm[i, :3])
    h, uc = 1e-4, 0.3 + 1e-3  # on the activating side, away from the switch
    expected = (g(uc + h, 0.3 + h) - g(uc + h, 0.3 - h) - g(uc - h, 0.3 + h) + g(uc - h, 0.3 - h)) / (4 * h * h)
    xs, us = ca.SX.sym("x", arm.nx), ca.SX.sym("u", arm.nu)
    expr = node.expressions(xs, us, ca.DM(params[0]))
    d2 = ca.Function("d2", [xs, us], [ca.jacobian(ca.jacobian(expr.f[ia], us[i]), xs[ia])])(x, u)
    assert float(d2) == pytest.approx(expected, rel=1e-2, abs=1e-3 * abs(expected))
