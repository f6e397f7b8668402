"""The wrist study with feedback: co-contraction and proprioceptive feedback planned together.

The uncertain wrist pointing of studies/wrist (Berret et al. 2024, Eq. 24, 27-30, Fig 6C-D: the same
model, disturbance, motor noise and cost) with the command u = u_ff + K(t) (s(x) − s(m) + w_s) of
Van Wouwe et al. (2022), s the wrist's angle and angular velocity and w_s their proprioceptive
noise (paper 001, Table 2). Berret et al. expect that "sensory feedback would help … so that a
lower co-contraction would probably be required"; this study measures it. Every parameter and its
source is listed in README.md beside this file.
"""

import dataclasses
from pathlib import Path
from typing import Optional

import numpy as np

from usooc_mj import metrics
from usooc_mj.feedback import Feedback
from usooc_mj.mjsystem import MjSystem
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Problem
from usooc_mj.registry import register
from usooc_mj.studies import wrist
from usooc_mj.study import Panel

DEG = np.pi / 180
# Proprioceptive noise of the joint angle and velocity: paper 001, Table 2 (σ²_p,q = 0.1² (°)²/Hz,
# σ²_p,q̇ = 0.2² (°/s)²/Hz, for the ankle in standing; the paper gives none for the wrist), in rad²·s
SENSORY_NOISE = ((0.1 * DEG) ** 2, (0.2 * DEG) ** 2)
FEEDBACK = Feedback(states=(0, 1), noise=SENSORY_NOISE)
# Each α starts from its own open-loop optimum (solver.solve; from the neighbouring α's closed-loop
# optimum α = 0.25 did not converge). A failed solve is retried holding P by its Cholesky factor,
# then with a monotone barrier: they rescue the interior α (README, "Start of the solver")
FALLBACK = ({"covariance": "cholesky"}, {"ipopt": {"mu_strategy": "monotone"}})


def problem(alpha: float, backend: str = "mujoco", model_path: Optional[Path] = None, nodes: int = wrist.N,
            noise_free: bool = False) -> Problem:
    """The wrist study's Problem 1 at α with FEEDBACK; the expected cost gains the feedback's effort."""
    if noise_free:
        raise ValueError("the wrist feedback study has sensory noise by construction; the exact ensemble "
                         "(noise-free, open loop) is the wrist study's")
    return dataclasses.replace(wrist.problem(alpha, backend, model_path, nodes), feedback=FEEDBACK)


def feedback_measures(system: MjSystem, solution):
    """J_ff and J_fb (`metrics.feedback_efforts`, R = I as Eq. 30), and the time means of the gains'
    size per sensed signal over the two actuators: gain_angle (per rad) and gain_velocity (per rad/s),
    ‖K[:, j]‖, also at the EMG window (wrist.EMG_WINDOW) around the disturbance's onset. An open-loop
    plan (K None, for comparison) has J_fb and gains 0."""
    S = np.tile(np.eye(system.nx)[list(FEEDBACK.states)], (len(solution.t), 1, 1))
    J_ff, J_fb = metrics.feedback_efforts(solution, FEEDBACK, S, np.eye(system.nu))
    gains = np.zeros((len(solution.t), system.nu, FEEDBACK.ns)) if solution.K is None else solution.K
    norms = np.linalg.norm(gains, axis=1)  # (K, ns)
    out = {"J_ff": J_ff, "J_fb": J_fb}
    for j, name in enumerate(("angle", "velocity")):
        out[f"gain_{name}"] = float(metrics.time_mean(solution.t, norms[:, j]))
        out[f"window_gain_{name}"] = float(metrics.window_mean(solution.t, norms[:, j], *wrist.EMG_WINDOW))
    return out


def plant(model_path: Optional[Path] = None) -> MujocoPlant:
    system = wrist.system(model_path)
    return MujocoPlant(system, antagonists=(("flexor", "extensor"),),
                       extra=lambda s, sol: {**wrist.emg_window_measures(s, sol), **feedback_measures(s, sol)})


STUDY = register(dataclasses.replace(
    wrist.STUDY,
    name="wrist_feedback",
    problem=problem,
    plant=plant,
    backends=("mujoco", "symbolic"),
    warm_start=False,
    solver=dataclasses.replace(wrist.STUDY.solver, fallback=FALLBACK, max_iter=600),
    panels=(Panel("mean_stiffness", "mean stiffness (N·m/rad)"), Panel("mean_cocontraction", "mean co-contraction"),
            Panel("J_fb", "feedback effort J_fb")),
))
