"""The paper's own arm: Fig 3-4's reach on Katayama & Kawato's six-muscle arm (issue 39).

The task of studies/arm (25 cm forward in T = 0.75 s from "reach_start" to "reach_end", the
lateral field F_x = 1.5 ξ ẏ at the hand with ξ ~ Bernoulli(α), the motor noise, the initial state,
the cost and the 31 Chebyshev α) on mjmodels/kawato_arm.xml, the musculoskeletal model of Berret
et al. 2024's Fig 3-4 (its reference [42]): Kelvin–Voigt muscles whose stiffness, viscosity and rest
length are affine in the activation, constant moment arms. Every parameter, and which are ours, is
listed in README.md beside this file.
"""

import dataclasses
from pathlib import Path
from typing import Optional

from usooc_mj import mjmodels
from usooc_mj.noise import MotorNoise
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Problem
from usooc_mj.registry import register
from usooc_mj.studies import arm

# Cost weights (ours; README, "Cost weights"). The shipped arm's rule for w_e, the weight at which the
# endpoint variance (m²) equals the effort ∫Σu² dt at α = 0, gives 6.9e3 (one step of it from the
# shipped arm's 5.6: effort 0.0814, variance 1.18e-5 m²); there the finite differences' floor in the
# dual infeasibility reaches 1e-4 and α = 0.0955 cycled for 450 iterations at a cost fixed to 7
# digits. w_e is a tenth of it, 690, with which α = 0, 0.0955, 0.5 and 0.9045 converged in 47-214
# iterations. w_a the shipped arm's 1e-2 (its rule, the smallest power of ten with the mean hand path
# at most 5 mm backwards at any α, was not re-run: at 1e-2 the path goes 0 mm backwards)
W_ACCELERATION = 1e-2
W_ENDPOINT = 690.0


def mjcf(given: Optional[Path] = None) -> Path:
    """The MJCF the study runs on: `given`, else mjmodels/kawato_arm.xml."""
    return given or mjmodels.path("kawato_arm")


def problem(alpha: float, backend: str = "mujoco", model_path: Optional[Path] = None, nodes: int = arm.N,
            noise_free: bool = False, w_acceleration: float = W_ACCELERATION, w_endpoint: float = W_ENDPOINT) -> Problem:
    """Problem 1 for the reach on Kawato's arm at disturbance probability α (`arm.reach_problem`:
    T = 0.75 s, the field, the arm study's noise and its cost with this study's weights)."""
    if backend != "mujoco":
        raise ValueError(f"the Kawato arm study runs on the MuJoCo backend only, not {backend!r}")
    return arm.reach_problem(arm.system(mjcf(model_path)), alpha, arm.T, nodes,
                             MotorNoise() if noise_free else arm.NOISE, noise_free, w_acceleration, w_endpoint,
                             eps2=arm.SECOND_DIFFERENCE_STEP)


def plant(model_path: Optional[Path] = None) -> MujocoPlant:
    """The arm study's plant (its measures: the paper's index a_flexor + a_extensor over the three
    pairs, co-contraction, the joint stiffness, the hand's path) on Kawato's arm."""
    return arm.plant(mjcf(model_path))


# Ipopt's tolerances (README, "Solver"), chosen at the equal-terms weight w_e = 6.9e3 (above), kept
# at 690. The finite differences leave a floor in the dual infeasibility that grows with the endpoint
# term: at 6.9e3, ~3e-8 at α = 0.0027 and 1.3-1.7e-7 at α = 0.0432 (the shipped arm's, at w_e = 5.6:
# ~2e-9), where a solve stops at Solved_To_Acceptable_Level. tol 1e-6 (the arm's: Ipopt's 1e-8; at
# 1e-7 α = 0.0432 failed through both fallback steps). Complementarity 1e-8 (the arm's 1e-10): under
# the monotone barrier μ falls only once a barrier problem is solved to 10 μ, so above the floor μ
# stays at 1e-9 and a bound of 1e-10 on x·z is never met; at 1e-10 α = 0.0027 and 0.0109 converged
# only through the adaptive fallback (260 and 301 iterations, 110-121 s, against 16 and 30 at 1e-8).
# At μ = 1e-9 the cost sits above the optimum by about μ per active bound, ~5e-7 of a cost of ~0.25
# over the ~450 commands: 2e-6 relative.
TOLERANCE = 1e-6
COMPLEMENTARITY = 1e-8

STUDY = register(dataclasses.replace(
    arm.STUDY,
    name="kawato_arm",
    problem=problem,
    plant=plant,
    solver=dataclasses.replace(arm.STUDY.solver, solver_options={**arm.STUDY.solver.solver_options, "tol": TOLERANCE,
                                                                 "compl_inf_tol": COMPLEMENTARITY}),
    outcome=dataclasses.replace(arm.STUDY.outcome,
                                target=float(arm.keyframe(arm.system(mjcf()), "reach_end")[1])),
))
