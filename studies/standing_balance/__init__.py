"""Standing balance under noise and platform translations (Van Wouwe, Ting & De Groote 2022, "paper
001", Methods "Standing balance", Fig 1B; Tables 1-2, Eq. 9-17).

An inverted pendulum (70 kg, 1 m) on the ankle, two antagonistic muscles (soleus, tibialis anterior:
MuJoCo's muscle with Table 1's parameters, paper 001's 150 ms activation), held upright with constant
feedforward excitations and constant feedback gains on noisy proprioceptive and vestibular cues:
the marginal-stability problem of paper 001 (mean upright and at rest, Ṗ = 0), minimising the
expected effort E[e_SOL² + e_TA²] (Eq. 9-10), solved by `usooc_mj.solver.solve_stationary`; and the
predicted sway checked against a Monte Carlo replay of the control law in MuJoCo. Model:
mjmodels/standing.xml. Every parameter and its source is listed in README.md beside this file.

What is represented (README): motor noise on the activations (Table 2), the four sensory noises
(Table 2), the platform translations of Table 2 (the fictitious torque m l cos q · ẍ_SS of Eq. 14
as additive joint-torque noise), and the short-range stiffness of Eq. 11 to first order (MODELS,
`add_short_range_stiffness`). The platform rotations are not (no platform dof; README, "What is not
represented"). Beyond paper 001, `activation_gamma` keeps the activations non-negative by chance
constraints.

    from usooc_mj.studies import standing_balance
    rows = standing_balance.run()          # the README's first table (about 4 minutes on two cores)
    python -m usooc_mj.studies.standing_balance --help
"""

import sys
from pathlib import Path
from typing import Callable, Optional, Sequence

import mujoco
import numpy as np
from scipy.linalg import solve_continuous_are

from usooc_mj import mjmodels
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.feedback import ChanceConstraint, Feedback
from usooc_mj.mjsystem import MjSystem
from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.problem import Bernoulli, StationaryProblem
from usooc_mj.progress import Estimate
from usooc_mj.registry import Program, register_program
from usooc_mj.solution import Solution
from usooc_mj.solver import solve_stationary

DEG = np.pi / 180.0
MASS, LENGTH, GRAVITY = 70.0, 1.0, 9.81   # kg, m, m/s²: paper 001 ("mass: 70kg, length: 1m"), Eq. 14
MUSCLES = ("soleus", "tibialis_anterior")  # the MJCF's actuators, in this order
# state x = (q, q', a_SOL, a_TA) (mjsystem: qpos, qvel, act)
ANGLE, VELOCITY, ACT_SOL, ACT_TA = 0, 1, 2, 3

# Table 2, motor noise: σ²_SOL = σ²_TA = 0.01² (−)²/Hz added to the activations ("a standard deviation
# of 1% of the maximal signal")
SIGMA_ACTIVATION = 0.01
# Table 2, sensory noise, (°)²/Hz and (°/s)²/Hz, here in rad²·s and (rad/s)²·s
PROPRIOCEPTIVE_NOISE = ((0.1 * DEG) ** 2, (0.2 * DEG) ** 2)   # σ²_p,q, σ²_p,q'
VESTIBULAR_NOISE = ((0.3 * DEG) ** 2, (0.6 * DEG) ** 2)       # σ²_v,q, σ²_v,q'
# Table 2, platform translations: σ_SS,trans of the platform's horizontal acceleration, m/s²/√Hz
TRANSLATION_LEVELS = (0.001, 0.0175, 0.035, 0.07, 0.14, 0.28, 0.56)
# Table 2, platform rotations (°/√Hz, °/s/√Hz): listed for the record, not represented (README)
ROTATION_LEVELS = ((0.001, 0.001), (0.125, 0.3), (0.25, 0.6), (0.5, 1.2), (1.0, 2.4), (2.0, 4.8), (4.0, 9.6))
# Eq. 11: k_SRS = 1 ("the short-range-stiffness scaling factor, which was set to 1 [34]")
K_SRS = 1.0
L_OPT = (0.0528, 0.1028)  # Table 1, l_M^o of the soleus and the tibialis anterior, m
# The muscle models of the table, as k_SRS per muscle (0: paper 001's Hill-type muscle): "hill"; "srs",
# Eq. 11 as written (k_SRS = 1, the stretch normalised by l_M^o once); "srs_per_metre", the reading of
# Eq. 11 with the already normalised stretch divided by l_M^o in metres once more (k_SRS = 1/l_M^o
# per metre: 18.9 and 9.7), which matches the S1 text's five-fold muscle-tendon stiffness (README)
MODELS = {"hill": (0.0, 0.0), "srs": (K_SRS, K_SRS), "srs_per_metre": tuple(K_SRS / l for l in L_OPT)}
# Monte Carlo: trials, horizon (s) and grid step (s) of the replayed stationary plan
ROLLOUTS, HORIZON, GRID_STEP = 1000, 4.0, 0.02


def _k_srs(model) -> tuple:
    """k_SRS per muscle from a MODELS name, a number (both muscles) or a pair."""
    if isinstance(model, str):
        if model not in MODELS:
            raise ValueError(f"unknown muscle model {model!r}; the models are {list(MODELS)}")
        return MODELS[model]
    k = np.broadcast_to(np.asarray(model, float), (len(MUSCLES),))
    return tuple(float(v) for v in k)


def system(model="hill", model_path: Optional[Path] = None) -> MjSystem:
    """mjmodels/standing.xml as an MjSystem, its muscles given Eq. 11's short-range stiffness k_SRS
    (`model`: a MODELS name, a number, or one per muscle; 0: none) to first order about the upright
    (`add_short_range_stiffness`)."""
    sys_ = MjSystem(model_path or mjmodels.path("standing"))
    k = _k_srs(model)
    if any(k):
        add_short_range_stiffness(sys_, k)
    return sys_


def _fl_slope(model: mujoco.MjModel, i: int, length: float, h: float = 1e-7):
    """(L̃, FL(L̃), dFL/dL̃) of actuator i's MuJoCo muscle at actuator length `length`."""
    prm, lr = model.actuator_gainprm[i, :9], model.actuator_lengthrange[i]
    L0 = (lr[1] - lr[0]) / (prm[1] - prm[0])
    norm = prm[0] + (length - lr[0]) / L0
    fl = lambda L: -mujoco.mju_muscleGain(L, 0.0, lr, 0.0, prm) / prm[2]  # noqa: E731 (FL·FV at rest, FV = 1)
    return norm, fl(length), (fl(length + h) - fl(length - h)) / (2 * h) * L0


def add_short_range_stiffness(sys_: MjSystem, k_srs):
    """Eq. 11's short-range stiffness, F_SRS = k_SRS·F_ISO·a·(l_M − l_M,mean)/l_M^o, to first order
    about the upright, on each muscle of `sys_` (its compiled model, edited in place before any use);
    k_srs: one number, or one per actuator.

    MuJoCo's muscle has no spring in parallel with its fibre. Its stiffness per unit activation at the
    upright length is F0·FL'(L̃₀)/L0 (L0 = l_M^o cos α, F0 = F_ISO cos α); Eq. 11 adds
    F0·k_SRS/L0 (along a rigid tendon with the pennation held at α, cos α cancels). Shrinking the
    normalising length about the upright, L0 → L0/c with c = (FL'(L̃₀) + k_SRS)/FL'(L̃₀) (the
    lengthrange's span divided by c about the upright length, which keeps L̃₀), gives exactly that
    stiffness; vmax → c·vmax keeps the force-velocity curve in m/s, so the force, its damping and its
    response to activation at the upright are the Hill muscle's. The linearisation at the upright is
    then Hill + Eq. 11 exactly; away from it the FL curve is the Hill curve compressed by c (it
    reaches its plateau c times sooner), where Eq. 11's spring would stay linear.
    """
    m = sys_.model
    k_srs = np.broadcast_to(np.asarray(k_srs, float), (m.nu,))
    if not np.all(np.isfinite(k_srs) & (k_srs >= 0)):
        raise ValueError(f"k_SRS must be numbers ≥ 0 (one, or one per muscle), got {k_srs.tolist()}")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)  # the keyframe-free default state: q = 0, upright
    for i in range(m.nu):
        length = d.actuator_length[i]
        norm, _, slope = _fl_slope(m, i, length)
        if slope <= 0:
            raise ValueError(f"actuator {sys_.control_names[i]}: the FL curve's slope at the upright is {slope:.3g}; "
                             "this first-order short-range stiffness needs the ascending limb")
        c = (slope + k_srs[i]) / slope
        r0, r1 = m.actuator_gainprm[i, :2]
        lr = m.actuator_lengthrange[i]
        L0 = (lr[1] - lr[0]) / (r1 - r0) / c
        m.actuator_lengthrange[i] = [length - (norm - r0) * L0, length + (r1 - norm) * L0]
        m.actuator_gainprm[i, 6] *= c
        m.actuator_biasprm[i, 6] *= c


def noise(level: float) -> MotorNoise:
    """Table 2's motor noise on the activations and, for a platform translation σ_SS,trans = level
    (m/s²/√Hz), the fictitious torque of Eq. 14 as joint-torque noise: στ = m·l·σ_SS,trans N·m/√Hz
    (cos q = 1 at the upright; README)."""
    return MotorNoise(act_additive=SIGMA_ACTIVATION, joint_additive=MASS * LENGTH * level)


def feedback(vestibular: bool = True) -> Feedback:
    """The proprioceptive cue (ankle angle and velocity relative to the platform) and, unless
    vestibular loss, the vestibular cue (the body's absolute angle and velocity), each with its
    Table 2 noise. With a platform that does not rotate both cues are the states (q, q'): they are
    sensed twice, with the two noises, and their gains K = [K_prop, K_vest] share the load."""
    if vestibular:
        return Feedback(states=(ANGLE, VELOCITY, ANGLE, VELOCITY), noise=PROPRIOCEPTIVE_NOISE + VESTIBULAR_NOISE,
                        constant=True)
    return Feedback(states=(ANGLE, VELOCITY), noise=PROPRIOCEPTIVE_NOISE, constant=True)


def problem(level: float = TRANSLATION_LEVELS[0], model="hill", vestibular: bool = True,
            activation_gamma: Optional[float] = None, model_path: Optional[Path] = None) -> StationaryProblem:
    """Paper 001's marginal stability at platform-translation level σ_SS,trans = level: mean upright
    and at rest (q̄ = q̄' = 0 fixed, activations free, f(x̄, e_ff) = 0), Ṗ = 0, constant gains,
    minimising E[e_SOL² + e_TA²] = e_ff,SOL² + e_ff,TA² + Var e_fb,SOL + Var e_fb,TA (Eq. 9-10: R = I).

    activation_gamma: None (paper 001), or γ of the chance constraints ā − γ·sd(a) ≥ 0 on both
    activations (Eq. 8's form; ours, not paper 001's): each muscle's activation stays ≥ 0 with
    probability about Φ(γ), where paper 001's Gaussian activations may be negative (a muscle that
    pushes) as often as they like."""
    dyn = FiniteDifferenceDynamics(system(model, model_path), noise(level))
    constraints = () if activation_gamma is None else tuple(
        ChanceConstraint("state", i, activation_gamma, lower=0.0) for i in (ACT_SOL, ACT_TA))
    return StationaryProblem(dyn, R=np.eye(2), fixed={ANGLE: 0.0, VELOCITY: 0.0}, feedback=feedback(vestibular),
                             constraints=constraints)


def _guess(problem_: StationaryProblem, activation: float = 0.02):
    """A start for the solver: activations in torque balance at the upright (a_SOL = `activation`,
    a_TA/a_SOL the ratio of the muscles' isometric torques, so that the net torque is 0) and the
    minimum-energy stabilising gains there (LQR with Q → 0: the pendulum's unstable pole mirrored,
    the activations' part of the full-state gain dropped as they are not sensed), split between the
    two cues inversely to their noises (the optimal fusion of two cues of the same signal)."""
    dyn = problem_.dynamics
    sys_ = dyn.system
    x = np.zeros(dyn.nx)
    unit = np.eye(dyn.nx)
    tau_sol = -sys_.actuator_torque([0.0], (activation * unit[ACT_SOL])[None])[0, 0]
    tau_ta = sys_.actuator_torque([0.0], (activation * unit[ACT_TA])[None])[0, 0]
    x[ACT_SOL:] = [activation, activation * tau_sol / tau_ta]
    u = x[ACT_SOL:].copy()
    lin = dyn.derivatives(np.zeros(1), x[None], u[None], np.zeros((1, dyn.nxi)))
    A, B = lin.A[0], lin.B[0]
    X = solve_continuous_are(A, B, 1e-6 * np.eye(dyn.nx), np.eye(dyn.nu))
    K_q = (-B.T @ X)[:, :2]  # u = u_ff + K (x − x̄) on (q, q')
    if problem_.feedback.ns == 4:
        prop, vest = np.array(PROPRIOCEPTIVE_NOISE), np.array(VESTIBULAR_NOISE)
        K0 = np.concatenate([K_q * vest / (prop + vest), K_q * prop / (prop + vest)], axis=1)
    else:
        K0 = K_q
    return (x, u), K0


# The starts tried in turn, (a_SOL of `_guess`, Hessian mode), until one converges. Measured on the
# README's first three tables (42 problems): L-BFGS from a_SOL = 0.02 converged in 40, the Taylor Hessian
# from there in the other two; the per-metre short-range stiffness at the lowest level needed the start
# at 0.05 (from 0.02 both modes, and even a start at the neighbouring level's optimum, stopped at
# iterates whose Ā is unstable and whose effort is below the optimum's: README, "Solver notes").
# Every start that converged reached the same optimum.
ATTEMPTS = ((0.02, "lbfgs"), (0.02, "taylor"), (0.05, "lbfgs"), (0.05, "taylor"))


def solve(problem_: StationaryProblem, **options) -> Solution:
    """solve_stationary from `_guess`, from each start of ATTEMPTS in turn until one converges (the
    solution records the attempts in info["attempts"], the last one's Hessian mode in
    info["hessian"]); options go to solve_stationary (max_iter, verbose, ...)."""
    attempts = []
    for activation, hessian in ATTEMPTS:
        guess, K0 = _guess(problem_, activation)
        sol = solve_stationary(problem_, guess=guess, K0=K0, hessian=hessian, **options)
        attempts.append({"activation": activation, "hessian": hessian, "status": sol.solver_status,
                         "iterations": sol.iterations})
        if sol.converged:
            break
    sol.info.update(hessian=hessian, attempts=attempts)
    return sol


def closed_loop(problem_: StationaryProblem, sol: Solution):
    """(Ā, the muscles' intrinsic ankle stiffness and damping at the optimum): Ā = A + B K S of the
    solved operating point (nx, nx); stiffness −∂T/∂q and damping −∂T/∂q' of the muscle torque at
    fixed activations (N·m/rad, N·m·s/rad)."""
    dyn, fb = problem_.dynamics, problem_.feedback
    x, u = sol.m[0], sol.u[0]
    lin = dyn.derivatives(np.zeros(1), x[None], u[None], np.zeros((1, dyn.nxi)))
    S = np.eye(dyn.nx)[list(fb.states)]
    A_cl = lin.A[0] + lin.B[0] @ sol.K[0] @ S
    sys_, eps = dyn.system, 1e-6
    torque = lambda dx: sys_.actuator_torque([0.0], (x + dx)[None])[0, 0]  # noqa: E731
    e_q, e_v = np.eye(dyn.nx)[ANGLE] * eps, np.eye(dyn.nx)[VELOCITY] * eps
    stiffness = -(torque(e_q) - torque(-e_q)) / (2 * eps)
    damping = -(torque(e_v) - torque(-e_v)) / (2 * eps)
    return A_cl, stiffness, damping


def measures(problem_: StationaryProblem, sol: Solution) -> dict:
    """Paper 001's outcome measures at a solved operating point: body sway sd(q) (deg), the mean
    activations, co-contraction min(a_SOL, a_TA) and its CCI min/max·(a_SOL + a_TA) (Rudolph et al.,
    001's [47]), the gains and the proprioceptive share ‖K_prop‖/(‖K_prop‖ + ‖K_vest‖) (Frobenius
    norms), the expected effort (per unit time) and its feedforward and feedback parts, the closed
    loop's slowest eigenvalue and the muscles' intrinsic stiffness and damping."""
    a_sol, a_ta = (float(sol.m[0, i]) for i in (ACT_SOL, ACT_TA))
    K = np.asarray(sol.K[0])
    effort_ff = float(np.sum(sol.u[0] ** 2))
    sd_act = np.sqrt(np.diag(sol.P[0]))[[ACT_SOL, ACT_TA]]
    record = {
        "converged": bool(sol.converged), "iterations": int(sol.iterations), "solve_time_s": float(sol.solve_time_s),
        "sway_sd_deg": float(np.sqrt(sol.P[0, ANGLE, ANGLE]) / DEG),
        "velocity_sd_deg_s": float(np.sqrt(sol.P[0, VELOCITY, VELOCITY]) / DEG),
        "a_sol": a_sol, "a_ta": a_ta, "sd_a_sol": float(sd_act[0]), "sd_a_ta": float(sd_act[1]),
        "e_ff_sol": float(sol.u[0, 0]), "e_ff_ta": float(sol.u[0, 1]),
        "cocontraction": min(a_sol, a_ta),
        "cci": (min(a_sol, a_ta) / max(a_sol, a_ta) * (a_sol + a_ta)) if max(a_sol, a_ta) > 0 else 0.0,
        "K": K.tolist(), "effort": float(sol.cost), "effort_ff": effort_ff, "effort_fb": float(sol.cost) - effort_ff,
    }
    if problem_.feedback.ns == 4:
        prop, vest = np.linalg.norm(K[:, :2]), np.linalg.norm(K[:, 2:])
        record["proprioceptive_share"] = float(prop / (prop + vest))
    else:
        record["proprioceptive_share"] = 1.0
    A_cl, stiffness, damping = closed_loop(problem_, sol)
    record.update(max_real_eig=float(np.max(np.linalg.eigvals(A_cl).real)), muscle_stiffness=float(stiffness),
                  muscle_damping=float(damping), gravity_stiffness=MASS * GRAVITY * LENGTH)
    return record


def stationary_plan(sol: Solution, horizon: float = HORIZON, step: float = GRID_STEP) -> Solution:
    """The stationary solution as a plan on the grid 0, step, …, horizon: constant m, P, u and K (the
    form `replay_mujoco` replays), as tests/test_feedback.py does for the symbolic case."""
    n = int(round(horizon / step)) + 1
    t = np.linspace(0.0, step * (n - 1), n)
    tile = lambda a: np.repeat(np.asarray(a)[:1], n, axis=0)  # noqa: E731
    return Solution(t=t, m=tile(sol.m), P=tile(sol.P), D=np.zeros((n, sol.m.shape[1], 0)), u=tile(sol.u),
                    cost=sol.cost, converged=sol.converged, solver_status=sol.solver_status, iterations=sol.iterations,
                    solve_time_s=sol.solve_time_s, backend=sol.backend, state_names=list(sol.state_names),
                    control_names=list(sol.control_names), info=dict(sol.info, plan="stationary"), K=tile(sol.K))


FALLEN_DEG = 20.0  # a trial whose |q| reaches 20° has fallen (the tibialis leaves its wrap at +19°: mjmodels header)


def montecarlo(problem_: StationaryProblem, sol: Solution, rollouts: int = ROLLOUTS, seed: int = 0,
               horizon: float = HORIZON, step: float = GRID_STEP) -> dict:
    """Replay the control law in MuJoCo (`replay_mujoco`, the model's 1 ms Euler–Maruyama steps) for
    `rollouts` trials from x ~ N(x̄, P) over [0, horizon]. Returns the sampled sway sd pooled over the
    grid (the mean of (q − q̄)² over every node after t = 0 and every trial: a stationary P stays) with
    its standard error (from the spread of the per-trial time averages, which are independent; the
    nodes of one trial are not), the sd at the end with its SE (normal theory), the sample mean, and
    the fraction of trials that fell (|q| ≥ FALLEN_DEG at some node) and the pooled sd of the others
    (conditioned on staying up: biased low where some fall)."""
    dyn = problem_.dynamics
    plan = stationary_plan(sol, horizon, step)
    mc = replay_mujoco(dyn.system, dyn.noise, plan, Bernoulli(0.0), sol.m[0], sol.P[0], rollouts, seed,
                       feedback=problem_.feedback)
    q = mc.qpos[:, 1:, ANGLE].astype(float) - sol.m[0, ANGLE]  # (n, K − 1): deviations from the upright
    per_trial = np.mean(q ** 2, axis=1)
    sd = float(np.sqrt(per_trial.mean()))
    se = float(per_trial.std(ddof=1) / np.sqrt(rollouts) / (2 * sd))
    final = mc.final[:, ANGLE] - sol.m[0, ANGLE]
    fallen = np.any(np.abs(mc.qpos[:, :, ANGLE]) >= FALLEN_DEG * DEG, axis=1)
    up = per_trial[~fallen]
    up_sd = float(np.sqrt(up.mean())) if len(up) > 1 else float("nan")
    return {"mc_sway_sd_deg": sd / DEG, "mc_sway_sd_se_deg": se / DEG, "mc_upright_sd_deg": up_sd / DEG,
            "mc_final_sd_deg": float(final.std(ddof=1) / DEG),
            "mc_final_sd_se_deg": float(final.std(ddof=1) / np.sqrt(2 * (rollouts - 1)) / DEG),
            "mc_mean_deg": float(q.mean() / DEG), "mc_fallen": float(fallen.mean()),
            "rollouts": int(rollouts), "seed": int(seed), "horizon_s": float(plan.t[-1])}


def run(levels: Sequence[float] = TRANSLATION_LEVELS, models: Sequence = ("hill", "srs"),
        vestibular: bool = True, activation_gamma: Optional[float] = None, rollouts: int = ROLLOUTS, seed: int = 0,
        horizon: float = HORIZON, verbose: bool = False, progress: Optional[Callable[[str], None]] = None) -> list:
    """The README's table: for each muscle model (a MODELS name, or k_SRS per muscle) and each
    platform-translation level σ_SS,trans (m/s²/√Hz), solve the stationary problem (`problem`, with
    `vestibular` and `activation_gamma`) and, when it
    converged and rollouts > 0, replay it (`montecarlo`, seed `seed` for every row). Returns one plain
    dict per (model, level): the inputs, `measures`, the mc_* keys of `montecarlo` and `mc_ratio` = MC
    over predicted sway sd. verbose: print each row as it is done (`format_row`). progress: gets a line
    as each row starts ("[k/n] model, level: solving and replaying …", with the time so far and an
    estimate of the time left, usooc_mj.progress.Estimate)."""
    rows, steps = [], [(model, level) for model in models for level in levels]
    estimate = Estimate(len(steps))
    for number, (model, level) in enumerate(steps):
        name = model if isinstance(model, str) else "custom"
        if progress is not None:
            replayed = f" and replaying {rollouts} trials" if rollouts else ""
            progress(f"[{number + 1}/{len(steps)}] {name}, σ_SS,trans = {level:g} m/s²/√Hz: solving{replayed} "
                     f"({estimate.text(number)})")
        prob = problem(level, model, vestibular, activation_gamma)
        sol = solve(prob)
        row = {"model": name, "k_srs": list(_k_srs(model)),
               "translation_sd": float(level), "vestibular": bool(vestibular),
               "activation_gamma": activation_gamma,
               "joint_noise_Nm": MASS * LENGTH * float(level), "hessian": sol.info["hessian"],
               "attempts": sol.info["attempts"],
               **measures(prob, sol)}
        if sol.converged and rollouts:
            row.update(montecarlo(prob, sol, rollouts, seed, horizon))
            row["mc_ratio"] = row["mc_sway_sd_deg"] / row["sway_sd_deg"]
        rows.append(row)
        if verbose:
            print(format_row(row), flush=True)
    return rows


def format_row(row: dict) -> str:
    """One Markdown row of the README's table (TABLE_HEADER)."""
    if "mc_sway_sd_deg" in row:
        mc = (f"{row['mc_sway_sd_deg']:.3f} ± {row['mc_sway_sd_se_deg']:.3f} | {row['mc_ratio']:.3f} | "
              f"{100 * row['mc_fallen']:.1f} | {row['mc_upright_sd_deg']:.3f}")
    else:
        mc = "— | — | — | —"
    K, nan = np.asarray(row["K"]), float("nan")
    ratio = row["effort_fb"] / row["effort_ff"] if row["effort_ff"] > 0 else float("inf")
    done = "✓" if row["converged"] else "✗"
    return (f"| {row['model']} | {row['translation_sd']:g} | {done} {row['iterations']} | "
            f"{row['sway_sd_deg']:.3f} | {mc} | {row['a_sol']:.4f} | {row['a_ta']:.4f} | "
            f"{row.get('sd_a_sol', nan):.4f} | "
            f"{row['cocontraction']:.4f} | {row['cci']:.4f} | {row['proprioceptive_share']:.3f} | "
            f"{K[0, 0]:.2f}, {K[0, 1]:.2f}; {K[1, 0]:.2f}, {K[1, 1]:.2f} | {row['effort']:.5f} | {ratio:.3g} | "
            f"{row['muscle_stiffness']:.1f} | {row['max_real_eig']:.3f} |")


TABLE_HEADER = ("| model | σ_SS,trans (m/s²/√Hz) | converged, iterations | sway sd (°) | MC sway sd (°) ± SE | "
                "MC / pred. | MC fallen (%) | MC sd, upright trials (°) | a_SOL | a_TA | sd(a_SOL) | "
                "min(a_SOL, a_TA) | CCI | prop. share | K_prop (SOL: q, q'; TA: q, q') | effort (1/s) | effort FB/FF | "
                "muscle stiffness (N·m/rad) | max Re λ(Ā) (1/s) |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def main(argv=None):
    """python -m usooc_mj.studies.standing_balance [--rollouts N] [--seed S] [--models a,b] [--levels x,y]
    [--vestibular-loss] [--activation-gamma γ] [--json FILE] [--quiet]: print the README's table on
    standard output, a row as each is done (and write the rows as JSON), and on standard error a line
    as each row starts, with an estimate of the time left (none with --quiet)."""
    import argparse
    import json

    from usooc_mj.sweep import versions

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--rollouts", type=int, default=ROLLOUTS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--models", default="hill,srs")
    parser.add_argument("--levels", default=",".join(f"{v:g}" for v in TRANSLATION_LEVELS))
    parser.add_argument("--vestibular-loss", action="store_true", help="proprioceptive feedback only")
    parser.add_argument("--activation-gamma", type=float, default=None,
                        help="chance constraints ā − γ·sd(a) ≥ 0 on both activations (ours, not paper 001's)")
    parser.add_argument("--json", default=None)
    parser.add_argument("--quiet", action="store_true", help="print the table only (no line as each row starts)")
    args = parser.parse_args(argv)
    print(TABLE_HEADER, flush=True)
    rows = run(levels=[float(v) for v in args.levels.split(",")], models=args.models.split(","),
               vestibular=not args.vestibular_loss, activation_gamma=args.activation_gamma, rollouts=args.rollouts,
               seed=args.seed, verbose=True,
               progress=None if args.quiet else lambda line: print(line, file=sys.stderr, flush=True))
    for row in rows:  # what every row ran on, for `usooc report`'s Inputs
        row["inputs"] = {"model": str(mjmodels.path("standing"))}
        row["versions"] = versions()
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows



def _command(out, rollouts=None, seed=None, quiet=False) -> list:
    """`usooc study standing_balance [--rollouts N] [--seed S] [--quiet] --out FOLDER`: what
    `python -m usooc_mj.studies.standing_balance --json FOLDER/summary.json` does (the README's
    table, printed, and its rows written), and the table as a figure in FOLDER/figure.png
    (studies/standing_balance/figure.py); returns the rows."""
    from pathlib import Path

    Path(out).mkdir(parents=True, exist_ok=True)
    argv = ["--json", str(Path(out) / "summary.json")]
    argv += ["--rollouts", str(rollouts)] if rollouts is not None else []
    argv += ["--seed", str(seed)] if seed is not None else []
    argv += ["--quiet"] if quiet else []
    rows = main(argv)
    if any(r.get("converged") for r in rows):  # the table as a figure, beside it (`usooc report` shows it)
        from usooc_mj.studies.standing_balance.figure import sway_figure

        sway_figure(rows, Path(out) / "figure.png")
    return rows


PROGRAM = register_program(Program("standing_balance", _command, ("rollouts", "seed", "quiet"),
                                   "paper 001's standing balance: constant commands and gains under noise"))
