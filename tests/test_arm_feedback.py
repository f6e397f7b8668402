"""The arm study with hand feedback (usooc_mj.studies.arm_feedback): the problem is the arm study's
with the hand sensed, and, behind the `slow` marker, the trade Berret et al. expect at one α:
feedback lowers co-contraction under the random field."""

import numpy as np
import pytest

from usooc_mj import metrics
from usooc_mj.resolve import resolve
from usooc_mj.solver import solve
from usooc_mj.studies import arm, arm_feedback, reaching


def test_the_problem_is_the_arm_study_with_the_hand_sensed():
    """Outputs 2-5 are the hand's position (against MuJoCo's kinematics, independently) and velocity
    (J q̇); only the acceleration (outputs 0-1) is in the cost, as in the arm study; the sensory
    noise is paper 001's Table 4; the study starts its gains from the regulator."""
    prob = arm_feedback.problem(0.5, nodes=25)
    open_loop = arm.problem(0.5, nodes=25)
    sys_ = prob.dynamics.system
    assert prob.feedback.outputs == (2, 3, 4, 5) and prob.feedback.noise == reaching.SENSORY_NOISE
    np.testing.assert_allclose(prob.cost.Wy[:2, :2], open_loop.cost.Wy)
    assert np.all(prob.cost.Wy[2:] == 0) and np.all(prob.cost.Wy[:, 2:] == 0)
    rng = np.random.default_rng(0)
    x = np.concatenate([prob.m0[:2] + rng.uniform(-0.2, 0.2, (4, 2)), rng.uniform(-1, 1, (4, 2)),
                        np.full((4, sys_.na), 0.1)], axis=1)
    _, y = sys_.evaluate(np.zeros(4), x, np.zeros((4, sys_.nu)), np.zeros((4, 1)))
    p, J = arm.hand_kinematics(sys_, x[:, :2])
    np.testing.assert_allclose(y[:, 2:4], p, atol=1e-12)
    np.testing.assert_allclose(y[:, 4:6], np.einsum("kij,kj->ki", J, x[:, 2:4]), atol=1e-10)
    assert resolve("arm_feedback").solver.gain_start == "regulated"


@pytest.mark.slow
def test_feedback_lowers_the_arms_cocontraction():
    """α = 0.5 on the study's grid (N = 75, from the N = 25 optimum, as the study solves it): the
    plan with feedback converges and co-contracts less than half as much as the open-loop plan
    (31× less measured, README), at a lower expected cost. (On the coarse grid alone, N = 25, the
    feedback solve did not converge.)"""
    alpha = 0.5
    options = {"ipopt": dict(arm_feedback.STUDY.solver.solver_options), "max_iter": 600, "coarse_nodes": arm.COARSE_N}
    prob = arm_feedback.problem(alpha)
    with_feedback = solve(prob, guess=arm.guess(prob), gain_start="regulated", **options)
    open_loop = solve(arm.problem(alpha), guess=arm.guess(prob), **options)
    assert with_feedback.converged and open_loop.converged
    cocontraction = [metrics.time_mean(s.t, metrics.cocontraction(prob.dynamics.system, s, arm.PAIRS))
                     for s in (with_feedback, open_loop)]
    assert cocontraction[0] < 0.5 * cocontraction[1]
    assert with_feedback.cost < open_loop.cost
