"""Paper 001's reaching tasks (usooc_mj.studies.reaching): the problem as the paper states it, and,
behind the `slow` marker, the circle reach solved and replayed."""

import numpy as np
import pytest

from usooc_mj.feedback import SdBound
from usooc_mj.studies import reaching


def test_the_problem_is_paper_001s():
    """150 ms activation on every muscle (the MJCF has 40 ms), Table 4's noises, 25 cm in 0.8 s on a
    10 ms mesh, the hand's position and velocity sensed, each task's bounds."""
    sys_ = reaching.system()
    assert np.all(sys_.model.actuator_dynprm[:, 0] == 0.15)
    prob = reaching.problem("obstacle", sys_=sys_)
    assert prob.T == 0.8 and prob.T / prob.N == pytest.approx(0.01)
    assert prob.dynamics.noise.joint_additive == 0.05
    np.testing.assert_allclose(np.diag(prob.feedback.Sigma_s), [3.6e-7, 3.6e-7, 2.304e-5, 2.304e-5])
    p0, _ = reaching.hand_kinematics(sys_, prob.m0[:2])
    pT, _ = reaching.hand_kinematics(sys_, [prob.terminal_mean[0], prob.terminal_mean[1]])
    assert np.linalg.norm(pT - p0) == pytest.approx(0.25, abs=1e-3)
    assert prob.constraints == (SdBound("output", 0, 0.004, t_from=0.25), SdBound("output", 1, 0.004, t_from=0.8))
    with pytest.raises(ValueError, match="unknown reaching task 'spiral'"):
        reaching.problem("spiral")


@pytest.mark.slow
def test_circle_reach_holds_its_bound_and_the_replay_agrees():
    """The circle: converged; the bound is active (predicted hand sd at T = 0.4 cm on both axes, to
    Ipopt's tolerance); 1000 trials find each sd within 10 % (issue 12's bar); feedback carries part
    of the effort."""
    record, _ = reaching.run("circle", rollouts=1000, seed=0)
    assert record["converged"], record["status"]
    np.testing.assert_allclose(record["predicted"]["hand_T_sd_mm"], [4.0, 4.0], rtol=1e-3)
    np.testing.assert_allclose(record["montecarlo"]["hand_T_sd_mm"], record["predicted"]["hand_T_sd_mm"], rtol=0.10)
    assert record["J_fb"] > 0
