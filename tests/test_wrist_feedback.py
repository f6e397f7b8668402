"""The wrist feedback study on a reduced grid (N = 25): planned with proprioceptive feedback, the
wrist co-contracts less than the open-loop plan of the same problem, its expected cost splits into
the measured effort parts and the terminal term, and the replay under the law matches the
prediction."""

import dataclasses

import numpy as np
import pytest

from usooc_mj.solver import solve
from usooc_mj.studies import wrist, wrist_feedback
from usooc_mj.solve_alpha import solve_with_fallback

N = 25


@pytest.fixture(scope="module")
def plans():
    problem = wrist_feedback.problem(0.5, nodes=N)
    closed, _ = solve_with_fallback(solve, problem, wrist_feedback.FALLBACK,
                                    max_iter=wrist_feedback.STUDY.solver.max_iter)
    open_loop = solve(dataclasses.replace(problem, feedback=None))
    assert closed.converged and open_loop.converged
    return problem, closed, open_loop


def test_feedback_lowers_cocontraction_and_cost(plans):
    _, closed, open_loop = plans
    plant = wrist_feedback.plant()
    with_fb, without = plant.metrics(closed), plant.metrics(open_loop)
    assert with_fb["mean_cocontraction"] < 0.5 * without["mean_cocontraction"]
    assert closed.cost < open_loop.cost
    assert with_fb["gain_angle"] > 0 and with_fb["J_fb"] > 0


def test_the_cost_is_the_two_efforts_and_the_terminal_term(plans):
    """J = J_ff + J_fb + E[(θ(T) − π/6)² + 0.1 θ'(T)²]; with the mean pinned at the target the last
    term is P_θθ(T) + 0.1 P_θ'θ'(T) (Eq. 30)."""
    _, closed, _ = plans
    m = wrist_feedback.feedback_measures(wrist.system(), closed)
    terminal = closed.P[-1, 0, 0] + 0.1 * closed.P[-1, 1, 1]
    assert m["J_ff"] + m["J_fb"] + terminal == pytest.approx(closed.cost, rel=1e-6)


def test_the_replay_under_the_law_matches_the_prediction(plans):
    problem, closed, _ = plans
    mc = wrist_feedback.plant().replay(closed, problem, 1000, seed=0)
    assert mc.final[:, 0].std(ddof=1) == pytest.approx(closed.sd(0)[-1], rel=0.10)
    assert abs(mc.final[:, 0].mean() - closed.m[-1, 0]) < 4 * closed.sd(0)[-1] / np.sqrt(1000) + 1e-3
