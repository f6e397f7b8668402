"""Goal-directed reaching with feedforward and feedback (Van Wouwe, Ting & De Groote 2022, "paper
001", Methods "Goal-directed reaching", Fig 2; Tables 3-4, Eq. 18 and 26).

The six-muscle arm of mjmodels/arm.xml (paper 001's Table 3) reaches 25 cm forward in 0.8 s. Each
excitation is a feedforward command plus time-varying feedback of the hand's position and velocity
(against the mean path), both noisy (Table 4); additive noise on each joint torque (Table 4); the
expected effort E[∫ Σ e² dt] (Eq. 18) is minimised subject to the task's bound on the hand's spread:

- circle: sd of the hand's lateral (x) and forward (y) position at T ≤ 0.4 cm;
- bar: sd of the forward position at T ≤ 0.4 cm (a bar across the reach);
- obstacle: as the circle, and the lateral sd ≤ 0.4 cm from 0.25 s on.

The obstacle's solve does not converge (README, "The obstacle"); paper 001's fourth task (a
divergent field) is not here (README, "Not done"). The mean hand ends on the target at rest. Every parameter and its source is in README.md beside this file.

    python -m usooc_mj.studies.reaching                 # circle and bar, 1000 trials each
    python -m usooc_mj.studies.reaching --task circle   # one of them
"""

import dataclasses
import time
from typing import Dict, Tuple

import numpy as np

from usooc_mj import gains, metrics, mjmodels
from usooc_mj.disturbances import SiteVelocityField
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.feedback import Feedback, SdBound
from usooc_mj.mjsystem import MjSystem, SiteOutput
from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.solution import Solution
from usooc_mj.solver import solve
from usooc_mj.studies.arm import FIELD_GAIN, HAND, PAIRS, guess, hand_kinematics, keyframe

T = 0.8                  # s, "a point-to-point reaching movement over a distance of 25cm in 0.8s" (001, Methods)
N = 80                   # intervals: "a 10 ms mesh" (issue 12; 001 S1 text), 20 MuJoCo steps of 0.5 ms
ACTIVATION_TIME = 0.15   # s, "first-order dynamics with a time constant (τ) of 150ms" (001, Methods); the MJCF has 40 ms
JOINT_NOISE = 0.05       # N·m/√Hz per joint: σ² = 0.05² (N·m)²/Hz (001, Table 4)
# Sensory noise on the hand's position (x, y) and velocity (x, y), 001 Table 4: σ² = 0.6² mm²/Hz and
# 4.8² (mm/s)²/Hz, in m²·s and (m/s)²·s
SENSORY_NOISE = (0.6e-3 ** 2, 0.6e-3 ** 2, 4.8e-3 ** 2, 4.8e-3 ** 2)
SD_MAX = 0.004           # m, "standard deviation … smaller than 0.4cm" (001, Methods, tasks 1-3)
OBSTACLE_FROM = 0.25     # s, "during the second part (>0.25s) of the reaching trajectory" (001, Methods, task 3)
ACT0 = 1e-4              # initial activations, as the arm study's
P0_SCALE = 1e-6          # P0 = 1e-6·I, as the arm study's (001 starts from a deterministic state; from P0 = 0
#                          the solve did not converge, README "Start of the solver")
ROLLOUTS = 1000
X, Y = 0, 1              # the outputs: hand position x (lateral), y (forward); then velocity x, y

TASKS = {
    "circle": (SdBound("output", X, SD_MAX, t_from=T), SdBound("output", Y, SD_MAX, t_from=T)),
    "bar": (SdBound("output", Y, SD_MAX, t_from=T),),
    "obstacle": (SdBound("output", X, SD_MAX, t_from=OBSTACLE_FROM), SdBound("output", Y, SD_MAX, t_from=T)),
}


# The tasks that `python -m usooc_mj.studies.reaching` runs by default: the obstacle's solve does not
# converge (README, "The obstacle"), so it runs only when asked for (--task obstacle)
DEFAULT_TASKS = ("circle", "bar")


def system() -> MjSystem:
    """The MJCF arm with paper 001's 150 ms activation, the hand's position and velocity (x, y) as
    outputs, and ξ as the arm study's lateral field, which these tasks set to probability 0 (a
    problem of the engine carries a ξ; `problem`'s α = 0 leaves it out of every moment)."""
    sys_ = MjSystem(mjmodels.path("arm"), disturbances=[SiteVelocityField(HAND, FIELD_GAIN, force_axis=0, velocity_axis=1)],
                    outputs=[SiteOutput(HAND, "position", axes=(0, 1)), SiteOutput(HAND, "velocity", axes=(0, 1))])
    sys_.model.actuator_dynprm[:, 0] = ACTIVATION_TIME
    return sys_


def problem(task: str, nodes: int = N, sys_: MjSystem = None) -> Problem:
    """The reach of `task` (a TASKS name): minimal expected effort (Eq. 18, R = I) with feedback of
    the hand (Feedback on the four outputs, SENSORY_NOISE), joint-torque noise, the task's sd bounds,
    and the mean hand on the target at rest at T."""
    if task not in TASKS:
        raise ValueError(f"unknown reaching task {task!r}; the tasks are {sorted(TASKS)}")
    sys_ = sys_ or system()
    dyn = FiniteDifferenceDynamics(sys_, MotorNoise(joint_additive=JOINT_NOISE))
    nq, nx, nu = sys_.nq, sys_.nx, sys_.nu
    q0, qT = keyframe(sys_, "reach_start"), keyframe(sys_, "reach_end")
    m0 = np.concatenate([q0, np.zeros(sys_.nv), np.full(sys_.na, ACT0)])
    terminal = {i: float(qT[i]) for i in range(nq)} | {nq + i: 0.0 for i in range(sys_.nv)}
    return Problem(dynamics=dyn, xi=Bernoulli(0.0), m0=m0, P0=P0_SCALE * np.eye(nx), T=T, N=nodes,
                   cost=QuadraticCost(R=np.eye(nu), Qf=np.zeros((nx, nx)), r=np.zeros(nx)),
                   terminal_mean=terminal, feedback=Feedback(outputs=(0, 1, 2, 3), noise=SENSORY_NOISE),
                   constraints=TASKS[task])


def hand_sd(sys_: MjSystem, solution, k: int = -1) -> np.ndarray:
    """The predicted sd (m) of the hand's (x, y) at node k: √diag(J P Jᵀ), J = ∂p/∂q at the mean."""
    _, (J,) = hand_kinematics(sys_, solution.m[k, :sys_.nq])
    Pq = solution.P[k, :sys_.nq, :sys_.nq]
    return np.sqrt(np.diag(J @ Pq @ J.T))


def measures(sys_: MjSystem, prob: Problem, solution) -> Dict:
    """The record of one solved task: hand sd at T (mm, [x, y]) and the largest lateral sd after
    OBSTACLE_FROM; J_ff and J_fb (`metrics.feedback_efforts`); the time mean of the co-contraction
    min(a_f, a_e) per joint pair; the gains' Frobenius norm at each node."""
    t = solution.t
    S, _ = gains.sensed_jacobians(gains.linearisation(prob, solution), prob.feedback)
    J_ff, J_fb = metrics.feedback_efforts(solution, prob.feedback, S, np.eye(sys_.nu))
    late = np.flatnonzero(t >= OBSTACLE_FROM - 1e-9)
    names = ("shoulder", "elbow", "biarticular")
    return {
        "converged": solution.converged, "status": solution.solver_status, "iterations": solution.iterations,
        "solve_time_s": solution.solve_time_s, "cost": solution.cost, "J_ff": J_ff, "J_fb": J_fb,
        "predicted": {"hand_T_sd_mm": (1e3 * hand_sd(sys_, solution)).tolist(),
                      "hand_x_sd_after_obstacle_mm": float(1e3 * max(hand_sd(sys_, solution, k)[0] for k in late))},
        "mean_cocontraction": {n: float(metrics.time_mean(t, metrics.cocontraction(sys_, solution, [pair])))
                               for n, pair in zip(names, PAIRS)},
        "gain_norm": np.linalg.norm(solution.K, axis=(1, 2)).tolist(),
    }


def montecarlo(sys_: MjSystem, prob: Problem, solution, n: int, seed: int) -> Dict:
    """n trials of the control law in MuJoCo (joint-torque and sensory noise sampled, seed `seed`):
    the sampled sd (mm) of the hand's (x, y) at T and the largest lateral sd after OBSTACLE_FROM."""
    mc = replay_mujoco(sys_, prob.dynamics.noise, solution, prob.xi, prob.m0, prob.P0, n, seed,
                       feedback=prob.feedback)
    p_T, _ = hand_kinematics(sys_, mc.final[:, :sys_.nq])
    late = np.flatnonzero(mc.t >= OBSTACLE_FROM - 1e-9)
    x_late = [hand_kinematics(sys_, mc.qpos[:, k].astype(float))[0][:, 0].std(ddof=1) for k in late]
    return {"trials": mc.n, "seed": seed, "hand_T_sd_mm": (1e3 * p_T.std(axis=0, ddof=1)).tolist(),
            "hand_x_sd_after_obstacle_mm": float(1e3 * max(x_late))}


def run(task: str, rollouts: int = ROLLOUTS, seed: int = 0) -> Tuple[Dict, Solution]:
    """Solve `task` from the minimum-jerk guess (the solver solves the open-loop reach first and starts
    the gains from the regulator along it: `solver._open_loop_start`) and, if it converged, replay it
    `rollouts` times. Returns (record, solution): the record of `measures` with the problem's inputs,
    "montecarlo" and the wall time (s)."""
    start = time.perf_counter()
    sys_ = system()
    prob = problem(task, sys_=sys_)
    sol = solve(prob, guess=guess(prob))
    inputs = {"T_s": T, "nodes": N, "activation_time_s": ACTIVATION_TIME, "joint_noise_Nm_per_sqrt_Hz": JOINT_NOISE,
              "sensory_noise": list(SENSORY_NOISE), "P0": P0_SCALE, "act0": ACT0,
              "bounds": [dataclasses.asdict(b) for b in TASKS[task]], "model": str(sys_.model_path)}
    record = {"task": task, "inputs": inputs, **measures(sys_, prob, sol)}
    if sol.converged and rollouts:
        record["montecarlo"] = montecarlo(sys_, prob, sol, rollouts, seed)
    record["wall_time_s"] = time.perf_counter() - start
    return record, sol
