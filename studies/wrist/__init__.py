"""Uncertain wrist pointing (Berret et al. 2024, Eq. 24, 27-30, Fig 6C-D).

Flex the wrist from −π/6 to π/6 in T = 0.5 s while a torque τp(t)·ξ, ξ ~ Bernoulli(α), may strike
near the end (onset 0.8·T). Every parameter and its source is listed in README.md beside this file.
"""

from pathlib import Path
from typing import Optional

import casadi as ca
import numpy as np

from usooc_mj import build, metrics, mjmodels, profiles
from usooc_mj.dynamics.symbolic import SymbolicDynamics
from usooc_mj.disturbances import JointTorque
from usooc_mj.mjsystem import AffineGainReference, MjSystem
from usooc_mj.noise import MotorNoise
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.registry import register
from usooc_mj.study import Outcome, Study

T = 0.5                                  # s, movement duration (Methods: ~500 ms)
N = 50                                   # trapezoidal intervals (h = 10 ms, ≤ ρ/4)
THETA_0, THETA_T = -np.pi / 6, np.pi / 6  # rad, 60° flexion centred on 0 (Methods, Eq. 30)
ONSET = 0.8 * T                          # s, τp(t) = τe(t − 0.8 T) (text after Eq. 27)
I, B_VISC, RHO = 0.01, 0.05, 0.04        # kg·m², N·m·s/rad, s (Eq. 27)
KN, KS, KD = 15.0, 15.0, 1.5             # N·m, N·m/rad, N·m·s/rad (Eq. 28)
NOISE = MotorNoise(act_additive=2e-4, ctrl_multiplicative=2e-2)  # σa = 0.02 %, σm = 2 % (Eq. 29)
M0 = np.array([THETA_0, 0.0, 1e-4, 1e-4])  # Methods, after Eq. 29
P0 = 1e-5 * np.eye(4)
# Success: |θ(T) − π/6| ≤ half the angle a 3 cm target subtends at the fingertip of a 19.7 cm hand
# (target size and mean hand length from the Methods), assuming a 1:1 cursor.
TARGET_HALFWIDTH = 0.5 * 0.03 / 0.197    # rad ≈ 0.076
# The experiment's EMG window around the onset t0: [t0 − 150 ms, t0 + 20 ms] (Fig 6A-B)
EMG_WINDOW = (ONSET - 0.150, ONSET + 0.020)


def reference(t):
    """Hogan's rest point θr(t), θr'(t): minimum jerk from −π/6 to π/6 over T (Eq. 28 text)."""
    return profiles.minimum_jerk(t, T, THETA_0, THETA_T)


def disturbance_torque(t):
    """τp(t) = τe(t − 0.8 T), N·m per unit ξ: zero before the onset (Eq. 24 and the text before it)."""
    return profiles.triggered_sigmoid_torque(t, ONSET)


# ξ's action, shared by the MJCF model and the symbolic one
DISTURBANCE = JointTorque("wrist", disturbance_torque)


def system(model_path: Optional[Path] = None) -> MjSystem:
    """The MJCF wrist with ξ acting as τp(t) on the hinge and the moving rest point θr(t)."""
    return MjSystem(model_path or mjmodels.path("wrist"),
                    disturbances=[DISTURBANCE],
                    reference=AffineGainReference("wrist", ("flexor", "extensor"), reference))


def symbolic_dynamics(noise: MotorNoise = NOISE) -> SymbolicDynamics:
    """Eq. 27-29 written directly as CasADi expressions (independent of the MJCF)."""

    def drift(x, u, t, xi):
        theta, omega, a1, a2 = x[0], x[1], x[2], x[3]
        theta_r, omega_r = reference(t)
        tau1 = a1 * (KN - KS * (theta - theta_r) - KD * (omega - omega_r))  # Eq. 28
        tau2 = a2 * (KN + KS * (theta - theta_r) + KD * (omega - omega_r))
        return ca.vertcat(omega,
                          (tau1 - tau2 - B_VISC * omega + DISTURBANCE.torque(t, xi[0])) / I,  # Eq. 27
                          (u[0] - a1) / RHO,
                          (u[1] - a2) / RHO)

    def diffusion(x, u, t):
        sa, sm = noise.act_additive, noise.ctrl_multiplicative
        G = ca.SX.zeros(4, 4)  # Eq. 29
        G[2, 0], G[2, 1] = sa, sm * u[0] / RHO
        G[3, 2], G[3, 3] = sa, sm * u[1] / RHO
        return G

    return SymbolicDynamics(4, 2, 1, 4, drift, diffusion, ctrl_lo=[0, 0], ctrl_hi=[1, 1],
                            state_names=["wrist", "wrist_dot", "act_flexor", "act_extensor"],
                            control_names=["flexor", "extensor"], noise=noise)


def problem(alpha: float, backend: str = "mujoco", model_path: Optional[Path] = None, nodes: int = N,
            noise_free: bool = False) -> Problem:
    """Problem 1 for the wrist at disturbance probability α, on the MuJoCo or the symbolic backend.

    noise_free: no motor noise and x0 = m0 exactly (P0 = 0), for the exact-ensemble comparison.
    Raises ValueError unless the disturbance's onset 0.8 T is a grid node (`nodes` a multiple of
    5), where the trapezoid integrates its jump exactly (profiles.triggered_sigmoid_torque).
    """
    if abs(ONSET / T * nodes - round(ONSET / T * nodes)) > 1e-9:
        raise ValueError(f"the disturbance starts at 0.8 T = {ONSET} s, which must be a grid node: "
                         f"use a number of intervals that is a multiple of 5, not {nodes}")
    dyn = build.dynamics(backend, NOISE, noise_free, system=system, symbolic=symbolic_dynamics, model_path=model_path)
    cost = QuadraticCost(R=np.eye(2), Qf=np.diag([1.0, 0.1, 0.0, 0.0]), r=[THETA_T, 0.0, 0.0, 0.0])  # Eq. 30
    return build.problem(dyn, Bernoulli(alpha), M0, P0, T, nodes, cost, terminal_mean={0: THETA_T, 1: 0.0},
                         noise_free=noise_free)


def emg_window_measures(system: MjSystem, solution):
    """window_stiffness (N·m/rad) and window_cocontraction: the means of −∂τ/∂θ and min(a1, a2) at
    the mean state over the EMG window [t0 − 150 ms, t0 + 20 ms] around the onset t0, what the
    experiment of Fig 6A-B measured (the study's mean_* are over the whole movement)."""
    pairs = (("flexor", "extensor"),)
    return {"window_stiffness": float(metrics.window_mean(solution.t, metrics.joint_stiffness(system, solution),
                                                          *EMG_WINDOW)),
            "window_cocontraction": float(metrics.window_mean(
                solution.t, metrics.cocontraction(system, solution, pairs), *EMG_WINDOW))}


def plant(model_path: Optional[Path] = None) -> MujocoPlant:
    return MujocoPlant(system(model_path), antagonists=(("flexor", "extensor"),), extra=emg_window_measures)


STUDY = register(Study(
    name="wrist",
    alphas=(0.0, 0.25, 0.5, 0.75, 1.0),   # the experiment's blocks (Fig 6)
    rollouts=2000,
    problem=problem,
    plant=plant,
    outcome=Outcome(state="wrist", target=THETA_T, halfwidth=TARGET_HALFWIDTH, key="theta", label="θ (rad)"),
    nodes=N,
    disturbance_onset=ONSET,
))
