"""The arm study with feedback: co-contraction and feedback of the hand planned together under a
random lateral field.

The six-muscle forward reach of studies/arm (Berret et al. 2024, Fig 3-4: the same MJCF arm, the
lateral field F_x = 1.5 ξ ẏ with ξ ~ Bernoulli(α), the same motor noise and cost) with the command
u = u_ff + K(t) (s(x) − s(m) + w_s) of Van Wouwe et al. (2022), s the hand's position and
velocity (x, y) and w_s their sensory noise (paper 001, Table 4, as its reaching tasks). Berret et
al. expect that "sensory feedback would help … so that a lower co-contraction would probably be
required"; this study measures it against α, beside the open-loop study's curve. Every parameter and
its source is listed in README.md beside this file.
"""

import dataclasses
from pathlib import Path
from typing import Optional

import numpy as np

from usooc_mj import gains, metrics
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.feedback import Feedback
from usooc_mj.mjsystem import MjSystem
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Problem
from usooc_mj.registry import register
from usooc_mj.studies import arm, reaching
from usooc_mj.study import Panel

# The hand's position (x, y) and velocity (x, y): outputs 2-5 of arm.system(sensed=True), with paper
# 001's sensory noise on them (Table 4; reaching.SENSORY_NOISE)
FEEDBACK = Feedback(outputs=(2, 3, 4, 5), noise=reaching.SENSORY_NOISE)
# Every sixth of the arm study's 31 α (its Chebyshev extrema): 0, 0.067, 0.25, 0.5, 0.75, 0.933, 1
ALPHAS = tuple(arm.ALPHAS[::5])


def problem(alpha: float, backend: str = "mujoco", model_path: Optional[Path] = None, nodes: int = arm.N,
            noise_free: bool = False) -> Problem:
    """The arm study's Problem 1 at α (`arm.reach_problem`: its field, noise, cost and grid) with
    FEEDBACK; the expected cost gains the feedback's effort."""
    if backend != "mujoco":
        raise ValueError(f"the arm feedback study runs on the MuJoCo backend only, not {backend!r}")
    if noise_free:
        raise ValueError("the arm feedback study has sensory noise by construction; the exact ensemble "
                         "(noise-free, open loop) is the arm study's")
    prob = arm.reach_problem(arm.system(model_path, sensed=True), alpha, arm.T, nodes, arm.NOISE, False,
                             arm.W_ACCELERATION, arm.W_ENDPOINT)
    return dataclasses.replace(prob, feedback=FEEDBACK)


def feedback_measures(system: MjSystem, solution):
    """J_ff and J_fb (`metrics.feedback_efforts`, R = I as the arm's effort), and the time means of
    the gains' Frobenius norm on the hand's position (per m) and velocity (per m/s). The sensed
    signals' Jacobian is taken along the plan at ξ = 0: the hand's position and velocity do not
    depend on ξ (a force)."""
    t = solution.t
    lin = FiniteDifferenceDynamics(system).derivatives(t, solution.m, solution.u, np.zeros((len(t), system.nxi)))
    S, _ = gains.sensed_jacobians(lin, FEEDBACK)
    J_ff, J_fb = metrics.feedback_efforts(solution, FEEDBACK, S, np.eye(system.nu))
    K = np.zeros((len(t), system.nu, FEEDBACK.ns)) if solution.K is None else solution.K
    return {"J_ff": J_ff, "J_fb": J_fb,
            "gain_position": float(metrics.time_mean(t, np.linalg.norm(K[:, :, :2], axis=(1, 2)))),
            "gain_velocity": float(metrics.time_mean(t, np.linalg.norm(K[:, :, 2:], axis=(1, 2))))}


def plant(model_path: Optional[Path] = None) -> MujocoPlant:
    """The arm study's plant and measures on the sensed arm, and `feedback_measures`."""
    return MujocoPlant(arm.system(model_path, sensed=True), antagonists=arm.PAIRS, stiffness="activation_sum",
                       extra=lambda s, sol: {**arm.extra_measures(s, sol), **feedback_measures(s, sol)})


STUDY = register(dataclasses.replace(
    arm.STUDY,
    name="arm_feedback",
    alphas=ALPHAS,
    problem=problem,
    plant=plant,
    # each α from its own open-loop optimum (solver.solve), itself from the N = 25 optimum, and its
    # gains from the regulator of the cost's own weights along it: from K = 0 α = 0 climbed away
    # (cost 0.02 → 0.1 after 170 iterations), from the regulator it reached 0.019253 in 57 (README)
    warm_start=False,
    solver=dataclasses.replace(
        arm.STUDY.solver,
        gain_start="regulated",
        # the arm's barrier at the engine's tolerance 1e-8, at which this study was measured (README)
        solver_options=arm.BARRIER_OPTIONS),
    panels=(Panel("mean_stiffness", "stiffness index: mean a_f + a_e (3 pairs)"),
            Panel("mean_cocontraction", "mean co-contraction (3 pairs)"),
            Panel("J_fb", "feedback effort J_fb")),
    figures={},
))
