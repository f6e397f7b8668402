"""Four-muscle planar arm with MuJoCo's own muscle activation, reaching in a random force field.

The reach of studies/arm on a model written as MuJoCo users write one (mjmodels/tendon_arm.xml):
`<muscle>` actuators with MuJoCo's activation dynamics (time constants 10 / 40 ms scaled by the
activation) pulling spatial tendons that wrap cylinders at the joints. 20 cm forward in T = 0.6 s
from "reach_start" to "reach_end" while an extending torque of 0.02·ξ N·m acts at the elbow over
the whole reach, ξ ~ Bernoulli(α). Cost, noise and initial state are the arm study's; the control noise reaches the
muscles through their activations in the replay (usooc_mj.montecarlo). MuJoCo backend only. Every
parameter and its source is listed in README.md beside this file.
"""

from pathlib import Path
from typing import Optional

import numpy as np

from usooc_mj import mjmodels
from usooc_mj.disturbances import JointTorque
from usooc_mj.mjsystem import MjSystem, SiteOutput
from usooc_mj.noise import MotorNoise
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Problem
from usooc_mj.registry import register
from usooc_mj.solver_settings import SolverSettings
from usooc_mj.studies.arm import HAND, NOISE, guess, keyframe, reach_problem, replay_check
from usooc_mj.study import Outcome, Study

T = 0.6                  # s: 20 cm at the arm study's mean speed (25 cm in 0.75 s, Fig 3-4 text)
N = 60                   # trapezoidal intervals: h = 10 ms, 20 MuJoCo steps of 0.5 ms (README, "Grid")
COARSE_N = 20            # a cold solve starts from the optimum on this grid (README, "Start of the solver")
PAIRS = (("shoulder_flexor", "shoulder_extensor"), ("elbow_flexor", "elbow_extensor"))
ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
# N·m on the elbow, negative = extending, when ξ = 1 (ours: the arm study's field 1.5·ξ·ẏ, about
# 1 N at the hand, and an elbow torque of 0.05 N·m did not converge; README, "Disturbance")
ELBOW_TORQUE = -0.02
# Cost weights: the arm study's until issue 11, with which this study was designed and measured
# (hand acceleration (m/s²)² 1e-3, endpoint variance m² 1e3; README). Not the arm's Fig 4 choice.
W_ACCELERATION = 1e-3
W_ENDPOINT = 1e3


def _elbow_torque(t):
    """The disturbance's time profile (N·m per unit ξ) at times t (s): constant over the reach."""
    return np.full(np.shape(t), ELBOW_TORQUE)


def system(model_path: Optional[Path] = None) -> MjSystem:
    """The MJCF arm with ξ as a constant torque at the elbow and the hand's (x, y) acceleration as output."""
    return MjSystem(model_path or mjmodels.path("tendon_arm"),
                    disturbances=[JointTorque("elbow", _elbow_torque)],
                    outputs=[SiteOutput(HAND, "acceleration", axes=(0, 1))])


def problem(alpha: float, backend: str = "mujoco", model_path: Optional[Path] = None, nodes: int = N,
            noise_free: bool = False, noise: MotorNoise = NOISE) -> Problem:
    """Problem 1 for the reach at disturbance probability α: the arm study's cost (effort, hand
    acceleration, endpoint variance of the hand in m² with the mean pinned to the target).

    noise_free: no motor noise and x0 = m0 exactly (P0 = 0), for the exact-ensemble comparison;
    noise: the motor noise otherwise (the study's Eq. 29 noise by default).
    """
    if backend != "mujoco":
        raise ValueError(f"the tendon arm study runs on the MuJoCo backend only, not {backend!r}")
    return reach_problem(system(model_path), alpha, T, nodes, MotorNoise() if noise_free else noise, noise_free,
                         W_ACCELERATION, W_ENDPOINT)


def plant(model_path: Optional[Path] = None) -> MujocoPlant:
    return MujocoPlant(system(model_path), antagonists=PAIRS)


STUDY = register(Study(
    name="tendon_arm",
    alphas=ALPHAS,
    rollouts=1000,
    problem=problem,
    plant=plant,
    # The elbow at T against its target; the hand at T is checked by `replay_check`.
    outcome=Outcome(state="elbow", target=float(keyframe(system(), "reach_end")[1]), halfwidth=None, key="elbow",
                    label="elbow (rad)"),
    nodes=N,
    disturbance_onset=0.0,  # the torque acts over the whole reach
    backends=("mujoco",),
    warm_start=True,  # each α from its neighbour's optimum; the first from the coarse optimum: README
    solver=SolverSettings(
        coarse_nodes=COARSE_N,
        # a cold solve holds P by its Cholesky factor: held directly, P turned indefinite and the
        # cost negative after 400-500 iterations at α = 0 (README, "Start of the solver")
        cold_covariance="cholesky",
        # the arm study's barrier settings (monotone from μ = 0.01, μ ← μ^1.2), and a tolerance of
        # 1e-6, the floor of the dual infeasibility that the finite differences reach here: README,
        # "Start of the solver"
        solver_options={"mu_strategy": "monotone", "mu_init": 1e-2, "mu_superlinear_decrease_power": 1.2,
                        "tol": 1e-6}),
    guess=guess,
    replay_check=replay_check,
))
