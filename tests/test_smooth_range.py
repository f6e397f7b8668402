"""The state range where MuJoCo's drift is smooth: read from the MJCF, kept by the finite
differences and by the transcription, with P's diagonal kept non-negative."""

import math

import casadi as ca
import numpy as np

from usooc_mj import moments, mjmodels
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.mjsystem import MjSystem
from usooc_mj.transcription import _vech_diagonal

MUSCLE_HINGE = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body>
      <joint name="hinge" type="hinge" axis="0 0 1" range="-1 1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
      <site name="tip" pos="0.3 0 0"/>
    </body>
  </worldbody>
  <tendon><fixed name="t"><joint joint="hinge" coef="0.02"/></fixed></tendon>
  <actuator>
    <muscle name="muscle" tendon="t" ctrlrange="0 1"/>
    <general name="filter" joint="hinge" dyntype="filter" dynprm="0.04" ctrlrange="0 1"/>
  </actuator>
</mujoco>
"""


def test_range_is_the_joint_limits_and_the_muscle_activation(tmp_path):
    path = tmp_path / "hinge.xml"
    path.write_text(MUSCLE_HINGE)
    s = MjSystem(path)
    # x = (hinge, hinge_dot, act_muscle, act_filter)
    np.testing.assert_array_equal(s.state_lo, [-1, -np.inf, 0, -np.inf])
    np.testing.assert_array_equal(s.state_hi, [1, np.inf, 1, np.inf])


def test_arm_range_is_its_anatomical_joint_ranges():
    s = MjSystem(mjmodels.path("arm"))
    np.testing.assert_allclose(s.state_lo[:2], [math.radians(-20), 0.0])
    np.testing.assert_allclose(s.state_hi[:2], [math.radians(150), math.radians(150)])
    assert np.all(np.isinf(s.state_lo[2:])) and np.all(np.isinf(s.state_hi[2:]))  # Eq. 27 filters


def test_derivative_at_a_joint_limit_is_taken_inside_it():
    """At the elbow's lower limit (0 rad), with the extensors pulling into it, a centred difference
    would reach q < 0, where MuJoCo's limit constraint pushes back (a slope of ~1e7 instead of ~1e2);
    the shifted stencil gives the slope of the free arm."""
    dyn = FiniteDifferenceDynamics(MjSystem(mjmodels.path("arm")))
    x = np.zeros((2, dyn.nx))
    x[:, 0], x[:, 4:] = 0.5, 0.01
    x[:, 4 + 3] = x[:, 4 + 5] = 0.5  # elbow and bi-articular extensors
    x[1, 1] = 1e-3  # inside the range, by more than the step
    u = np.full((2, dyn.nu), 0.2)
    A = dyn.derivatives(np.zeros(2), x, u, np.zeros((2, 0))).A
    np.testing.assert_allclose(A[0, :, 1], A[1, :, 1], rtol=0.05, atol=1e-2)


def test_vech_diagonal_rows():
    n = 5
    v = np.array(moments.vech(ca.DM(np.diag(np.arange(1.0, n + 1))))).ravel()
    np.testing.assert_array_equal(v[_vech_diagonal(n)], np.arange(1.0, n + 1))
    assert np.count_nonzero(v) == n


def test_replay_counts_the_trials_that_cross_a_joint_limit(tmp_path):
    """The hinge's MJCF range is [-1, 1] rad: of three trials, one stays inside, one passes 1.01 and
    one -1.02 at some node, so two thirds left the range the linearisation assumes."""
    from usooc_mj.montecarlo import MonteCarlo
    from usooc_mj.plant import MujocoPlant

    path = tmp_path / "hinge.xml"
    path.write_text(MUSCLE_HINGE)
    qpos = np.array([[[0.0], [0.99], [0.5]], [[0.0], [1.01], [0.9]], [[0.0], [-0.5], [-1.02]]], np.float32)
    mc = MonteCarlo(t=np.array([0.0, 0.1, 0.2]), mean=None, cov=None, qpos=qpos, xi=np.zeros((3, 1)), seed=0, dt=1e-3)
    plant = MujocoPlant(MjSystem(path), antagonists=())
    assert plant.replay_checks(mc) == {"trials_beyond_joint_limits": 2 / 3}
