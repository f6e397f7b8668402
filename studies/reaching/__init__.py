"""Goal-directed reaching with feedforward and feedback (Van Wouwe, Ting & De Groote 2022, "paper
001", Methods "Goal-directed reaching", Fig 2; Tables 3-4, Eq. 18 and 26).

The six-muscle arm of mjmodels/arm.xml (paper 001's Table 3) reaches 25 cm forward in 0.8 s. Each
excitation is a feedforward command plus time-varying feedback of the hand's position and velocity
(against the mean path), both noisy (Table 4); additive noise on each joint torque (Table 4); the
expected effort E[∫ Σ e² dt] (Eq. 18) is minimised subject to the task's bound on the hand's spread:

- circle: sd of the hand's lateral (x) and forward (y) position at T ≤ 0.4 cm;
- bar: sd of the forward position at T ≤ 0.4 cm (a bar across the reach);
- obstacle: as the circle, and the lateral sd ≤ 0.4 cm from 0.25 s on;
- divergent: as the circle, in a divergent field F_x = 200 N/m · x at the hand (x = 0 the straight
  line from start to target), ξ = 1 (`SitePositionField`).

The obstacle and the divergent field are solved from the circle's optimum on a coarse grid, the
field by continuation in its stiffness, and then on their own grid (`solve_task`). The mean hand ends on the target at rest. Every parameter and its source is in
README.md beside this file.

    python -m usooc_mj.studies.reaching                 # the four tasks: 1000 trials each, 100 perturbed
    python -m usooc_mj.studies.reaching --task circle   # one of them
"""

import dataclasses
import time
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from usooc_mj import gains, metrics, mjmodels
from usooc_mj.disturbances import JointTorque, SitePositionField, SiteVelocityField
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.feedback import Feedback, SdBound
from usooc_mj.mjsystem import MjSystem, SiteOutput
from usooc_mj.montecarlo import MonteCarlo, replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.problem import Bernoulli, Discrete, Gaussian, Problem, QuadraticCost
from usooc_mj.profiles import Samples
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
DIVERGENT_STIFFNESS = 200.0  # N/m, "a divergent force field of 200N/m" (001, Methods, task 4), across the reach (x)
ACT0 = 1e-4              # initial activations, as the arm study's
P0_SCALE = 1e-6          # P0 = 1e-6·I, as the arm study's (001 starts from a deterministic state; from P0 = 0
#                          the solve did not converge, README "Start of the solver")
ROLLOUTS = 1000
PERTURBED_TRIALS = 100   # "100 forward simulations of unperturbed and perturbed reaching" (001, Methods)
# The perturbation of a perturbed reach: extension torques at the shoulder and the elbow (001, Fig 2C,
# "external torques inducing shoulder and elbow extension"). 001 gives their size and timing only in
# that figure, not in its text, so these are this study's choice: a 100 ms pulse of 0.5 N·m on each
# joint from 0.1 s into the reach, ramped on and off over 5 ms; the plan is solved without it (the
# perturbation is unexpected) and replayed with it in every trial
PERTURBATION_TORQUE = -0.5   # N·m on each joint (the MJCF's hinges flex for q > 0: negative extends)
PERTURBATION_ONSET = 0.1     # s
PERTURBATION_LENGTH = 0.1    # s at full torque
PERTURBATION_RAMP = 0.005    # s
X, Y = 0, 1              # the outputs: hand position x (lateral), y (forward); then velocity x, y


def _obstacle_bounds(t_from: float) -> Tuple[SdBound, SdBound]:
    """The obstacle's bounds with its lateral one from `t_from` s on."""
    return SdBound("output", X, SD_MAX, t_from=t_from), SdBound("output", Y, SD_MAX, t_from=T)


TASKS = {
    "circle": (SdBound("output", X, SD_MAX, t_from=T), SdBound("output", Y, SD_MAX, t_from=T)),
    "bar": (SdBound("output", Y, SD_MAX, t_from=T),),
    "obstacle": _obstacle_bounds(OBSTACLE_FROM),
    "divergent": (SdBound("output", X, SD_MAX, t_from=T), SdBound("output", Y, SD_MAX, t_from=T)),
}

# The obstacle and the divergent field are solved from the circle's optimum, under a monotone
# barrier (README, "Continuation"): the obstacle in one step, the field by continuation in its
# stiffness (N/m), each step from the optimum of the step before. From the circle's optimum with
# Ipopt's adaptive barrier the obstacle ran 170 iterations at a dual infeasibility of 1e14, the field
# at 50 N/m 400 without converging (cost 4.6 against 0.0018), and the field's step from 100 to 115
# N/m failed (μ raised from the warm start's 1e-6 to 40, the dual infeasibility at 1e15); with a
# monotone one they converged. The obstacle through six steps of its window's start (0.7 … 0.25 s)
# reached a worse optimum (cost 0.0023685 against 0.0023485) in 323 iterations against one step's 97
OBSTACLE_STEPS = (OBSTACLE_FROM,)
FIELD_STEPS = (10.0, 20.0, 35.0, 50.0, 75.0, 100.0, 115.0, 150.0, DIVERGENT_STIFFNESS)
CONTINUATION_IPOPT = {"mu_strategy": "monotone"}
# The circle and the steps are solved on a coarse grid (h = 32 ms, the arm study's coarse start),
# and only the task itself on its own, from the last step's optimum resampled (README,
# "Continuation"): at N = 80 throughout the field took 1769 iterations (25 min, its 35 N/m step
# 1011); through N = 25 it took 404 (107 s) to the same optimum (cost to 3e-9), its last solve 21
CONTINUATION_NODES = 25


def environment(task: str, stiffness: float = DIVERGENT_STIFFNESS) -> Tuple[object, float]:
    """The task's ξ: (what it does, its probability). The divergent field (`stiffness` N/m) is
    certain, ξ = 1; the other tasks carry the arm study's lateral field at probability 0, which leaves
    it out of every moment (a problem of the engine carries a ξ)."""
    if _known(task) == "divergent":
        return SitePositionField(HAND, stiffness, force_axis=0, position_axis=0), 1.0
    return SiteVelocityField(HAND, FIELD_GAIN, force_axis=0, velocity_axis=1), 0.0


# The tasks that `python -m usooc_mj.studies.reaching` runs by default: all four
DEFAULT_TASKS = ("circle", "bar", "obstacle", "divergent")


def system(task: str = "circle", extra: Sequence = (), stiffness: float = DIVERGENT_STIFFNESS) -> MjSystem:
    """The MJCF arm with paper 001's 150 ms activation, the hand's position and velocity (x, y) as
    outputs, and ξ as the task's `environment` (the divergent field of `stiffness` N/m) followed by
    the `extra` disturbances (the perturbations of a perturbed replay)."""
    sys_ = MjSystem(mjmodels.path("arm"), disturbances=[environment(task, stiffness)[0], *extra],
                    outputs=[SiteOutput(HAND, "position", axes=(0, 1)), SiteOutput(HAND, "velocity", axes=(0, 1))])
    sys_.model.actuator_dynprm[:, 0] = ACTIVATION_TIME
    return sys_


def problem(task: str, nodes: int = N, sys_: MjSystem = None) -> Problem:
    """The reach of `task` (a TASKS name): minimal expected effort (Eq. 18, R = I) with feedback of
    the hand (Feedback on the four outputs, SENSORY_NOISE), joint-torque noise, the task's sd bounds,
    and the mean hand on the target at rest at T."""
    sys_ = sys_ or system(task)
    dyn = FiniteDifferenceDynamics(sys_, MotorNoise(joint_additive=JOINT_NOISE))
    nq, nx, nu = sys_.nq, sys_.nx, sys_.nu
    q0, qT = keyframe(sys_, "reach_start"), keyframe(sys_, "reach_end")
    m0 = np.concatenate([q0, np.zeros(sys_.nv), np.full(sys_.na, ACT0)])
    terminal = {i: float(qT[i]) for i in range(nq)} | {nq + i: 0.0 for i in range(sys_.nv)}
    return Problem(dynamics=dyn, xi=Bernoulli(environment(task)[1]), m0=m0, P0=P0_SCALE * np.eye(nx), T=T, N=nodes,
                   cost=QuadraticCost(R=np.eye(nu), Qf=np.zeros((nx, nx)), r=np.zeros(nx)),
                   terminal_mean=terminal, feedback=Feedback(outputs=(0, 1, 2, 3), noise=SENSORY_NOISE),
                   constraints=TASKS[task])


def _known(task: str) -> str:
    if task not in TASKS:
        raise ValueError(f"unknown reaching task {task!r}; the tasks are {sorted(TASKS)}")
    return task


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


def montecarlo(sys_: MjSystem, prob: Problem, solution, n: int, seed: int) -> Tuple[Dict, MonteCarlo]:
    """n trials of the control law in MuJoCo (joint-torque and sensory noise sampled, seed `seed`):
    (the record: the sampled sd (mm) of the hand's (x, y) at T and the largest lateral sd after
    OBSTACLE_FROM; the replay)."""
    mc = replay_mujoco(sys_, prob.dynamics.noise, solution, prob.xi, prob.m0, prob.P0, n, seed,
                       feedback=prob.feedback)
    p_T, _ = hand_kinematics(sys_, mc.final[:, :sys_.nq])
    late = np.flatnonzero(mc.t >= OBSTACLE_FROM - 1e-9)
    x_late = [hand_kinematics(sys_, mc.qpos[:, k].astype(float))[0][:, 0].std(ddof=1) for k in late]
    return {"trials": mc.n, "seed": seed, "hand_T_sd_mm": (1e3 * p_T.std(axis=0, ddof=1)).tolist(),
            "hand_x_sd_after_obstacle_mm": float(1e3 * max(x_late))}, mc


def perturbations() -> Tuple[JointTorque, JointTorque]:
    """The perturbed reach's extension pulses at the shoulder and the elbow (N·m per unit ξ)."""
    on, ramp, length = PERTURBATION_ONSET, PERTURBATION_RAMP, PERTURBATION_LENGTH
    pulse = Samples([0.0, on, on + ramp, on + ramp + length, on + 2 * ramp + length, T], [0, 0, 1, 1, 0, 0],
                    PERTURBATION_TORQUE)
    return JointTorque("shoulder", pulse), JointTorque("elbow", pulse)


def _hand_paths(sys_: MjSystem, mc: MonteCarlo) -> np.ndarray:
    """Every trial's hand (x, y) at each node, (n, K, 2) m."""
    n, K, nq = mc.qpos.shape
    return hand_kinematics(sys_, mc.qpos.reshape(n * K, nq).astype(float))[0].reshape(n, K, 2)


def predicted_deviation(task: str, prob: Problem, solution, sys_: MjSystem = None) -> np.ndarray:
    """The perturbed reach's mean hand deviation from the unperturbed mean path, (K, 2) m, to first
    order: the pulses made a ξ of unit variance (`Gaussian`, mean 0) beside the task's environment,
    their cross-covariance D with the state under the plan's gains (`gains.closed_loop_moments`)
    is the response to one unit of each, and the hand moves by J (D₁ + D₂) (J = ∂p/∂q at the mean).
    A prediction from the linearisation, independent of the MuJoCo replay it is compared with.
    sys_: the perturbed system (`system(task, extra=perturbations())`), if at hand."""
    sys_ = sys_ or system(task, extra=perturbations())
    xi = Gaussian(1.0, mu=(environment(task)[1], 0.0, 0.0), shape=np.diag([0.0, 1.0, 1.0]))
    linear = dataclasses.replace(prob, dynamics=FiniteDifferenceDynamics(sys_, prob.dynamics.noise), xi=xi)
    _, D = gains.closed_loop_moments(linear, solution, solution.K)
    _, J = hand_kinematics(sys_, solution.m[:, :sys_.nq])
    return np.einsum("kij,kj->ki", J, D[:, :sys_.nq, 1] + D[:, :sys_.nq, 2])


def perturbed(task: str, prob: Problem, solution, unperturbed: MonteCarlo, n: int, seed: int) -> Tuple[Dict, Dict]:
    """n trials of the control law with the perturbation (`perturbations`) in each, the sensory and
    motor noise sampled (seed `seed`), and the corrections as 001 computes them: each muscle's mean
    activation over the perturbed trials minus its mean over the unperturbed ones (`unperturbed`).
    Returns (record, arrays): the record has the hand's mean offset from the target and its sd at T
    (mm, [x, y]), the largest lateral distance between the perturbed and unperturbed mean paths (mm)
    and its first-order prediction (`predicted_deviation`), and each muscle's peak mean correction
    (activation, signed) and its time (s); the arrays (for `<task>.perturbed.npz`) t (K,) s,
    correction and correction_sd (K, muscles), hand_mean, hand_unperturbed_mean and
    hand_predicted_deviation (K, 2) m."""
    sys_ = system(task, extra=perturbations())
    xi = Discrete(1.0, [[environment(task)[1], 1.0, 1.0]], [1.0])  # the task's environment, both pulses
    mc = replay_mujoco(sys_, prob.dynamics.noise, solution, xi, prob.m0, prob.P0, n, seed, feedback=prob.feedback)
    acts = slice(sys_.nq + sys_.nv, sys_.nx)
    correction = mc.mean[:, acts] - unperturbed.mean[:, acts]
    correction_sd = np.sqrt(np.diagonal(mc.cov, axis1=1, axis2=2)[:, acts])
    hand, hand_unperturbed = _hand_paths(sys_, mc).mean(axis=0), _hand_paths(sys_, unperturbed).mean(axis=0)
    predicted = predicted_deviation(task, prob, solution, sys_)
    target, _ = hand_kinematics(sys_, keyframe(sys_, "reach_end"))
    p_T = hand_kinematics(sys_, mc.final[:, :sys_.nq])[0]
    peak = np.argmax(np.abs(correction), axis=0)
    muscles = [sys_.model.actuator(j).name for j in range(sys_.nu)]
    record = {
        "trials": mc.n, "seed": seed,
        "hand_T_offset_mm": (1e3 * (p_T.mean(axis=0) - target[0])).tolist(),
        "hand_T_sd_mm": (1e3 * p_T.std(axis=0, ddof=1)).tolist(),
        "max_lateral_deviation_mm": float(1e3 * np.abs(hand[:, X] - hand_unperturbed[:, X]).max()),
        "predicted_max_lateral_deviation_mm": float(1e3 * np.abs(predicted[:, X]).max()),
        "peak_correction": {m: float(correction[k, j]) for j, (m, k) in enumerate(zip(muscles, peak))},
        "peak_correction_time_s": {m: float(mc.t[k]) for m, k in zip(muscles, peak)},
    }
    arrays = {"t": mc.t, "muscles": np.array(muscles), "correction": correction, "correction_sd": correction_sd,
              "hand_mean": hand, "hand_unperturbed_mean": hand_unperturbed, "hand_predicted_deviation": predicted}
    return record, arrays


def continuation(task: str):
    """(the parameter's name, [(its value, the step's Problem), …]) of the task's continuation from
    the circle's optimum: its steps on CONTINUATION_NODES intervals, the last of them the task, then
    the task itself on its own grid; (None, []) for a task solved directly."""
    if task == "obstacle":
        sys_ = system(task)
        name, steps = "lateral_bound_from_s", [
            (t_from, dataclasses.replace(problem(task, CONTINUATION_NODES, sys_), constraints=_obstacle_bounds(t_from)))
            for t_from in OBSTACLE_STEPS]
    elif task == "divergent":
        name, steps = "stiffness_N_per_m", [(k, problem(task, CONTINUATION_NODES, system(task, stiffness=k)))
                                            for k in FIELD_STEPS]
    else:
        return None, []
    return name, steps + [(steps[-1][0], problem(task, sys_=steps[-1][1].dynamics.system))]


def solve_task(task: str) -> Tuple[Solution, Optional[Dict]]:
    """The task's plan and its continuation. A task solves from the minimum-jerk guess (the solver
    solves the open-loop reach first and starts the gains from the regulator along it:
    `solver._open_loop_start`). The obstacle and the divergent field start from the circle's
    optimum on CONTINUATION_NODES intervals and go through their `continuation` (the obstacle's is
    one step before its own grid), each step's start the last optimum (resampled onto the step's
    grid) with the closed-loop P and D that its gains give in the step's problem
    (`gains.closed_loop_moments`), under CONTINUATION_IPOPT; it stops at the first step that fails.
    Returns (solution, continuation): {"parameter": its name, "ipopt": CONTINUATION_IPOPT, "steps":
    a record per step (value, nodes, converged, status, iterations, solve time, cost, J_ff, J_fb,
    co-contraction)}, or None;
    the solution's iterations and solve time count every step and the circle's solve."""
    parameter, steps = continuation(_known(task))
    first = problem("circle", CONTINUATION_NODES) if steps else problem(task)
    sol = solve(first, guess=guess(first))
    if not steps:
        return sol, None
    iterations, seconds, records = sol.iterations, sol.solve_time_s, []
    for value, prob in steps:
        if not sol.converged:
            break
        start = sol if prob.N == sol.t.size - 1 else sol.resampled(prob.t)
        P, D = gains.closed_loop_moments(prob, start, start.K)
        sol = solve(prob, warm_start=dataclasses.replace(start, P=P, D=D), ipopt=CONTINUATION_IPOPT)
        iterations, seconds = iterations + sol.iterations, seconds + sol.solve_time_s
        m = measures(prob.dynamics.system, prob, sol)
        records.append({"value": value, "nodes": prob.N, **{k: m[k] for k in (
            "converged", "status", "iterations", "solve_time_s", "cost", "J_ff", "J_fb", "mean_cocontraction")}})
    solution = dataclasses.replace(sol, iterations=iterations, solve_time_s=seconds)
    return solution, {"parameter": parameter, "ipopt": dict(CONTINUATION_IPOPT), "steps": records}


def run(task: str, rollouts: int = ROLLOUTS, seed: int = 0,
        perturbed_trials: int = PERTURBED_TRIALS) -> Tuple[Dict, Solution, Optional[Dict], Optional[MonteCarlo]]:
    """Solve `task` (`solve_task`) and, if it converged, replay it `rollouts` times, then
    `perturbed_trials` times perturbed (`perturbed`, seed + 1). Returns (record, solution, the
    perturbed reach's arrays or None, the unperturbed replay or None): the record of `measures` with
    the problem's inputs, the "continuation" of a task solved by one, "montecarlo", "perturbed" and
    the wall time (s)."""
    start = time.perf_counter()
    sys_ = system(task)
    prob = problem(task, sys_=sys_)
    sol, continued = solve_task(task)
    field, probability = environment(task)
    inputs = {"T_s": T, "nodes": N, "activation_time_s": ACTIVATION_TIME, "joint_noise_Nm_per_sqrt_Hz": JOINT_NOISE,
              "sensory_noise": list(SENSORY_NOISE), "P0": P0_SCALE, "act0": ACT0,
              "bounds": [dataclasses.asdict(b) for b in TASKS[task]], "model": str(sys_.model_path),
              "environment": {"kind": type(field).__name__, **dataclasses.asdict(field), "probability": probability},
              "perturbation": {"torque_Nm": PERTURBATION_TORQUE, "onset_s": PERTURBATION_ONSET,
                               "length_s": PERTURBATION_LENGTH, "ramp_s": PERTURBATION_RAMP}}
    record = {"task": task, "inputs": inputs, **measures(sys_, prob, sol)}
    if continued is not None:
        record["continuation"] = continued
    arrays = mc = None
    if sol.converged and rollouts >= 2:
        record["montecarlo"], mc = montecarlo(sys_, prob, sol, rollouts, seed)
        if perturbed_trials >= 2:
            record["perturbed"], arrays = perturbed(task, prob, sol, mc, perturbed_trials, seed + 1)
    record["wall_time_s"] = time.perf_counter() - start
    return record, sol, arrays, mc

