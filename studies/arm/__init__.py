"""Six-muscle planar arm reaching in a random force field (Berret et al. 2024, Fig 3-4).

Reach 25 cm forward in T = 750 ms from the posture "reach_start" to "reach_end" (keyframes of
mjmodels/arm.xml) while a lateral velocity-dependent force F_x = 1.5·ξ·ẏ acts at the hand, ξ ~
Bernoulli(α) (Fig 3A caption). Cost: effort + Cartesian hand acceleration + endpoint variance, with
additive motor noise on the activations. MuJoCo backend only (finite differences of the MJCF). Every
parameter and its source is listed in README.md beside this file.
"""

from pathlib import Path
from typing import Optional

import mujoco
import numpy as np

from usooc_mj import metrics, mjmodels, profiles
from usooc_mj.dynamics.mujoco_fd import EPS2, FiniteDifferenceDynamics
from usooc_mj.disturbances import SiteVelocityField
from usooc_mj.mjsystem import MjSystem, SiteOutput
from usooc_mj.noise import MotorNoise
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.registry import register
from usooc_mj.solver_settings import SolverSettings
from usooc_mj.studies.toy import chebyshev_extrema
from usooc_mj.study import Outcome, Panel, Study

T = 0.75                 # s, "reach forward to a target (at a distance of 25 cm in 750 ms)" (Fig 3-4 text)
N = 75                   # trapezoidal intervals: h = 10 ms, 20 MuJoCo steps of 0.5 ms (README, "Grid")
COARSE_N = 25            # a cold solve starts from the optimum on this grid (README, "Start of the solver")
SECOND_DIFFERENCE_STEP = 3e-5  # at the default 1e-4 the solve at α = 0.97552826 cycles (README, "α = 0.97552826")
# Ipopt's barrier for every arm solve: monotone from μ = 0.01, lowered with power 1.2 (STUDY, below)
BARRIER_OPTIONS = {"mu_strategy": "monotone", "mu_init": 1e-2, "mu_superlinear_decrease_power": 1.2}
# Ipopt's bound on each bound's complementarity x·z (its compl_inf_tol, 1e-4 by default): at the
# default Ipopt stops with the barrier μ at its floor tol/11 ≈ 1e-9, and the cost sits above the
# optimum by the barrier's gap, 1.7e-6 to 2.5e-5 relative over the sweep, with 130-190 of the
# arm's 456 commands at their bound; a warm and a cold solve of α = 0.0109 stopped 1.3e-5 apart
# (0.0221944962, 0.0221947850). At 1e-10 Ipopt stops at μ ≈ 4e-11 and both reach 0.0221943207.
# A tighter tol (1e-9) lowers μ too but meets the finite differences' floor of the dual
# infeasibility, ~2e-9: 3 of the first 9 α stopped at Solved_To_Acceptable_Level (README,
# "Warm against cold")
COMPLEMENTARITY = 1e-10
FIELD_GAIN = 1.5         # N·s/m: F_ξ = 1.5 ξ ẏ, pushing to the right (+x) (Fig 3A caption)
HAND = "hand"
PAIRS = (("shoulder_flexor", "shoulder_extensor"), ("elbow_flexor", "elbow_extensor"),
         ("biarticular_flexor", "biarticular_extensor"))
# Motor noise of Eq. 29 for the paper's first-order activation (a' = (u − a)/ρ, as the MJCF's):
# σa = 0.02 % additive on each activation, σm = 2 % multiplicative on each command
NOISE = MotorNoise(act_additive=2e-4, ctrl_multiplicative=2e-2)
ACT0 = 1e-4              # initial activations, as the paper's m0 for the wrist (Methods, after Eq. 29)
P0_SCALE = 1e-6          # P0 = 1e-6·I: a small initial covariance (sd 1 mrad, 1 mrad/s, 0.001 activation)
# Cost weights (ours; the paper gives none for this task; README, "Cost weights"): effort Σu² with
# R = I; endpoint variance of the hand position (m²) with W_ENDPOINT, the weight at which it equals
# the effort at α = 0; hand acceleration (m/s²)² with W_ACCELERATION, the smallest power of ten at
# which the mean hand path goes no more than 5 mm backwards at any α (Fig 3A's forward reach).
W_ACCELERATION = 1e-2
W_ENDPOINT = 5.6
# 31 values (issue 3: the Chebyshev extrema of order 30), each solved from `guess` (README)
ALPHAS = chebyshev_extrema(30)


def system(model_path: Optional[Path] = None, sensed: bool = False, field_gain: Optional[float] = None) -> MjSystem:
    """The MJCF arm with ξ as the lateral field F_x = field_gain·ξ·ẏ at the hand (N·s/m; None:
    FIELD_GAIN as it is when called) and the hand's (x, y) acceleration as outputs 0-1; sensed: also
    the hand's (x, y) position and velocity as outputs 2-5 (for feedback, studies/arm_feedback)."""
    sensed_outputs = [SiteOutput(HAND, "position", axes=(0, 1)), SiteOutput(HAND, "velocity", axes=(0, 1))]
    return MjSystem(model_path or mjmodels.path("arm"),
                    disturbances=[SiteVelocityField(HAND, FIELD_GAIN if field_gain is None else field_gain, force_axis=0,
                                                    velocity_axis=1)],
                    outputs=[SiteOutput(HAND, "acceleration", axes=(0, 1)), *(sensed_outputs if sensed else [])])


def keyframe(system: MjSystem, name: str) -> np.ndarray:
    """qpos of the MJCF keyframe `name` (rad)."""
    key = mujoco.mj_name2id(system.model, mujoco.mjtObj.mjOBJ_KEY, name)
    if key < 0:
        raise ValueError(f"{system.model_path.name} has no keyframe {name!r}; the arm study needs "
                         "'reach_start' and 'reach_end'")
    return system.model.key_qpos[key].copy()


def hand_kinematics(system: MjSystem, qpos):
    """Hand (site) position in the horizontal plane (n, 2) m and its Jacobian ∂p/∂q (n, 2, nq) at each
    row of qpos (n, nq), by MuJoCo's kinematics (mj_kinematics, mj_jacSite)."""
    qpos = np.atleast_2d(qpos)
    m, d = system.model, mujoco.MjData(system.model)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, HAND)
    p, J = np.empty((len(qpos), 2)), np.empty((len(qpos), 2, m.nv))
    jacp = np.empty((3, m.nv))
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jacp, None, site)
        p[i], J[i] = d.site_xpos[site, :2], jacp[:2]
    return p, J


def reach_problem(sys_: MjSystem, alpha: float, T: float, nodes: int, noise: MotorNoise, noise_free: bool,
                  w_acceleration: float, w_endpoint: float, eps2: float = EPS2) -> Problem:
    """Problem 1 for a reach of `sys_` from its keyframe "reach_start" to "reach_end" in T s on
    `nodes` intervals, at disturbance probability α:

    J = E[w_e ‖J_h (q(T) − q_T)‖² + ∫ uᵀu + w_a ‖p̈_hand‖² dt] with E[q(T)] = q_T, E[q̇(T)] = 0:
    with the mean pinned to the target, the terminal term is the endpoint variance tr(J_h P_qq J_hᵀ)
    of the hand (m²) to first order, J_h the hand Jacobian at the target; w_a weighs ∫‖p̈‖² dt
    ((m/s²)²·s), outputs 0-1 of `sys_` (any further outputs are not in the cost). noise_free:
    x0 = m0 exactly (P0 = 0) and `noise` should be MotorNoise(), for the exact-ensemble comparison.
    eps2: the finite differences' second-difference step (`FiniteDifferenceDynamics`).
    """
    dyn = FiniteDifferenceDynamics(sys_, noise, eps2=eps2)
    nq, nx = sys_.nq, sys_.nx
    q0, qT = keyframe(sys_, "reach_start"), keyframe(sys_, "reach_end")
    _, (J,) = hand_kinematics(sys_, qT)
    Qf = np.zeros((nx, nx))
    Qf[:nq, :nq] = w_endpoint * J.T @ J
    r = np.concatenate([qT, np.zeros(nx - nq)])
    Wy = np.zeros((sys_.ny, sys_.ny))
    Wy[:2, :2] = w_acceleration * np.eye(2)
    cost = QuadraticCost(R=np.eye(sys_.nu), Qf=Qf, r=r, Wy=Wy)
    m0 = np.concatenate([q0, np.zeros(sys_.nv), np.full(sys_.na, ACT0)])
    P0 = np.zeros((nx, nx)) if noise_free else P0_SCALE * np.eye(nx)
    terminal = {i: float(qT[i]) for i in range(nq)} | {nq + i: 0.0 for i in range(sys_.nv)}
    return Problem(dynamics=dyn, xi=Bernoulli(alpha), m0=m0, P0=P0, T=T, N=nodes, cost=cost,
                   terminal_mean=terminal)


def problem(alpha: float, backend: str = "mujoco", model_path: Optional[Path] = None, nodes: int = N,
            noise_free: bool = False, w_acceleration: float = W_ACCELERATION, w_endpoint: float = W_ENDPOINT) -> Problem:
    """Problem 1 for the arm's reach at disturbance probability α (`reach_problem`, T = 0.75 s).

    noise_free: no motor noise and x0 = m0 exactly (P0 = 0), for the exact-ensemble comparison.
    w_acceleration, w_endpoint: the cost weights w_a, w_e (the study's by default).
    """
    if backend != "mujoco":
        raise ValueError(f"the arm study runs on the MuJoCo backend only (its muscles are MuJoCo's), not {backend!r}")
    return reach_problem(system(model_path), alpha, T, nodes, MotorNoise() if noise_free else NOISE, noise_free,
                         w_acceleration, w_endpoint, eps2=SECOND_DIFFERENCE_STEP)


def guess(problem: Problem):
    """Every solve's start: the mean on the minimum-jerk joint path from m0's posture to the
    terminal one (Flash & Hogan 1985), activations and commands at 5 % (see solver.initial_guess)."""
    nq, nx = problem.dynamics.system.nq, problem.dynamics.nx
    q0 = np.asarray(problem.m0[:nq])
    qT = np.array([problem.terminal_mean[i] for i in range(nq)])
    q, q_dot = (np.stack(v, axis=1) for v in zip(*(profiles.minimum_jerk(problem.t, problem.T, a, b)
                                                   for a, b in zip(q0, qT))))
    act = np.full((len(problem.t), nx - 2 * nq), 0.05)
    return np.concatenate([q, q_dot, act], axis=1), np.full((len(problem.t), problem.dynamics.nu), 0.05)


def hand_path(system: MjSystem, solution):
    """The mean hand path p(m_q(t)) (K, 2) m, and its excursions from the straight reach: backward_mm,
    the largest distance behind the start along the start-to-end direction, and lateral_mm, the
    largest distance from that line (both ≥ 0, mm)."""
    p, _ = hand_kinematics(system, solution.m[:, :system.nq])
    d = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    along, across = (p - p[0]) @ d, (p - p[0]) @ np.array([-d[1], d[0]])
    return p, 1e3 * max(0.0, -along.min()), 1e3 * float(np.abs(across).max())


def timecourses(system: MjSystem, solution):
    """Fig 3B-D on the grid: the six mean activations, min(a_flexor, a_extensor) per pair, the joint
    stiffness −∂τ_j/∂q_j of the muscle torques at the mean state (N·m/rad) per joint and its
    intrinsic part −(Rᵀ diag(∂F/∂L) R)_jj (`MjSystem.intrinsic_stiffness`: the muscles' force-length
    slopes through moment arms held fixed), and the paper's stiffness index a_flexor + a_extensor
    per pair ("joint stiffness u1 + u2", Fig 3-4 text)."""
    names = system.control_names
    act = {n: solution.m[:, system.act_index[names.index(n)]] for n in names}
    K = system.joint_stiffness(solution.t, solution.m)
    K_m = system.intrinsic_stiffness(solution.t, solution.m)
    joints = system.state_names[:system.nq]
    return {"activation": act,
            "cocontraction": {a.split("_")[0]: np.minimum(act[a], act[b]) for a, b in PAIRS},
            "stiffness": {j: K[:, i, i] for i, j in enumerate(joints)},
            "intrinsic_stiffness": {j: K_m[:, i, i] for i, j in enumerate(joints)},
            "activation_sum": {a.split("_")[0]: act[a] + act[b] for a, b in PAIRS}}


def extra_measures(system: MjSystem, solution):
    """Time means over [0, T], per joint, of the model's stiffness −∂τ_j/∂q_j and its intrinsic
    part (N·m/rad), and per pair of the co-contraction and the paper's index a_flexor + a_extensor
    (the plant's mean_* are their means over the joints and the pairs); mean_stiffness_from_torques,
    the index with normalised torques in place of activations; hand_backward_mm and hand_lateral_mm,
    the mean hand path's excursions (`hand_path`)."""
    tc = timecourses(system, solution)
    mean = lambda y: float(metrics.time_mean(solution.t, y))  # noqa: E731
    out = {f"mean_joint_stiffness_{j}": mean(k) for j, k in tc["stiffness"].items()}
    out.update({f"mean_intrinsic_stiffness_{j}": mean(k) for j, k in tc["intrinsic_stiffness"].items()})
    out.update({f"mean_cocontraction_{p}": mean(c) for p, c in tc["cocontraction"].items()})
    out.update({f"mean_stiffness_{p}": mean(c) for p, c in tc["activation_sum"].items()})
    # the index from the muscles' torques normalised by their maximal isometric torque at the current
    # posture instead of their activations (MjSystem.normalised_active_force): a·FV(L')
    u = system.normalised_active_force(solution.t, solution.m)
    names = system.control_names
    out["mean_stiffness_from_torques"] = float(np.mean(
        [mean(u[:, names.index(f)] + u[:, names.index(e)]) for f, e in PAIRS]))
    _, out["hand_backward_mm"], out["hand_lateral_mm"] = hand_path(system, solution)
    return out


def plant(model_path: Optional[Path] = None) -> MujocoPlant:
    """mean_stiffness is the paper's index: a_flexor + a_extensor averaged over the three pairs
    ("the mean stiffness from the 3 pairs of muscles", Fig 4A caption; README, "Stiffness")."""
    return MujocoPlant(system(model_path), antagonists=PAIRS, stiffness="activation_sum", extra=extra_measures)


def predicted_hand(system: MjSystem, solution):
    """The predicted mean (2,) and covariance (2, 2) of the hand at T (m, m²): to first order about
    m(T), p(m_q(T)) and J P_qq Jᵀ; for a mixture (`solution.copies`), the mixture of each copy's,
    p̄ = Σ w_j p(m_j(T)) and Σ w_j (J_j P_j,qq J_jᵀ + (p(m_j(T)) − p̄)(p(m_j(T)) − p̄)ᵀ), each copy's
    hand taken through the kinematics at its own mean (the copies end centimetres apart, where the
    hand's arc bends: at the whole's mean J maps their spread onto the wrong axis)."""
    nq = system.nq
    if solution.copies is None:
        weights, means, P = np.ones(1), solution.m[-1:, :nq], solution.P[-1:, :nq, :nq]
    else:
        c = solution.copies
        weights, means, P = c.weights, c.m[:, -1, :nq], c.P[:, -1, :nq, :nq]
    p, J = hand_kinematics(system, means)
    mean = weights @ p
    cov = np.einsum("j,jab->ab", weights, J @ P @ np.swapaxes(J, 1, 2) + np.einsum("ja,jb->jab", p - mean, p - mean))
    return mean, cov


def replay_check(plant: MujocoPlant, solution, montecarlo):
    """The hand at T, predicted (`predicted_hand`) against replayed: hand_T_error_mm, the distance
    between the sampled mean hand position and the predicted one (mm); the predicted and sampled sd
    of the hand's x (lateral) and y (forward) position at T (mm)."""
    sys_ = plant.system
    p_pred, cov = predicted_hand(sys_, solution)
    p_mc = hand_kinematics(sys_, montecarlo.final[:, :sys_.nq])[0]
    return {"hand_T_error_mm": 1e3 * float(np.linalg.norm(p_mc.mean(axis=0) - p_pred)),
            "hand_T_predicted_mm": (1e3 * p_pred).tolist(), "hand_T_mean_mm": (1e3 * p_mc.mean(axis=0)).tolist(),
            "hand_T_sd_predicted_mm": (1e3 * np.sqrt(np.maximum(np.diag(cov), 0))).tolist(),  # P ≈ 0 noise-free
            "hand_T_sd_mm": (1e3 * p_mc.std(axis=0, ddof=1)).tolist()}


def log_fit(variance, stiffness):
    """Least-squares fit K = a + b·ln(α(1 − α)) over 0 < α < 1 (Fig 4C): (a, b, R²)."""
    return _line(np.log(np.asarray(variance, float)), stiffness)


def line_fit(variance, stiffness):
    """Least-squares fit K = a + b·α(1 − α), the alternative to Fig 4C's log: (a, b, R²)."""
    return _line(np.asarray(variance, float), stiffness)


def _line(x, y):
    """(a, b, R²) of the least-squares line y ≈ a + b x."""
    y = np.asarray(y, float)
    b, a = np.polyfit(x, y, 1)
    residual = y - (a + b * x)
    return float(a), float(b), float(1 - residual @ residual / np.sum((y - y.mean()) ** 2))


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_timecourses(results, path, alphas=(0.0, 0.2)):
    """Fig 3B-D: activations of the six muscles, co-contraction per pair and joint stiffness over time,
    for the converged α nearest to each of `alphas` (rows). Returns the Figure (figures.save_figure)."""
    from usooc_mj.figures import save_figure

    plt = _pyplot()
    done = [r for r in results.records if r["converged"]]
    sys_ = system(results.model_path if results.model_path.is_file() else None)
    picked = list(dict.fromkeys(min(done, key=lambda r: abs(r["alpha"] - a))["alpha"] for a in alphas))
    fig, axes = plt.subplots(len(picked), 3, figsize=(13, 3.6 * len(picked)), layout="constrained", squeeze=False)
    for row, alpha in zip(axes, picked):
        sol = results.solution(alpha)
        tc = timecourses(sys_, sol)
        for name, a in tc["activation"].items():
            row[0].plot(sol.t, a, label=name.replace("_", " "), ls="-" if "flexor" in name else "--")
        for name, c in tc["cocontraction"].items():
            row[1].plot(sol.t, c, label=name)
        for (name, k), color in zip(tc["stiffness"].items(), ("C0", "C1")):
            row[2].plot(sol.t, k, color=color, label=name)
            row[2].plot(sol.t, tc["intrinsic_stiffness"][name], color=color, ls="--", label=f"{name}, intrinsic")
        for ax, ylabel, letter in zip(row, ("mean activation", "co-contraction min(a_f, a_e)",
                                            "joint stiffness −∂τ/∂q (N·m/rad)"), "BCD"):
            ax.set_xlabel("t (s)")
            ax.set_ylabel(ylabel)
            ax.set_title(f"{letter}  α = {alpha:.3f}", loc="left", fontweight="bold")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("Planar arm reach in a random lateral force field F = 1.5 ξ ẏ (Fig 3B-D)")
    return save_figure(fig, path)


def draw_paths(results, path, alphas=(0.0, 0.2, 0.5)):
    """Fig 3A: the mean hand path for the converged α nearest to each of `alphas`, with the target.
    Returns the Figure (figures.save_figure)."""
    from usooc_mj.figures import save_figure

    plt = _pyplot()
    done = [r for r in results.records if r["converged"]]
    sys_ = system(results.model_path if results.model_path.is_file() else None)
    picked = list(dict.fromkeys(min(done, key=lambda r: abs(r["alpha"] - a))["alpha"] for a in alphas))
    fig, ax = plt.subplots(figsize=(6, 6.5), layout="constrained")
    for alpha in picked:
        p, back, lateral = hand_path(sys_, results.solution(alpha))
        ax.plot(1e2 * p[:, 0], 1e2 * p[:, 1], "-", label=f"α = {alpha:.3f}: back {back:.1f} mm, lateral {lateral:.1f} mm")
    ax.plot(1e2 * p[[0, -1], 0], 1e2 * p[[0, -1], 1], "ko")
    reach = 1e2 * abs(p[-1, 1] - p[0, 1])
    ax.set_xlim(1e2 * p[0, 0] - 0.4 * reach, 1e2 * p[0, 0] + 0.4 * reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x, lateral (cm; the field pushes to +x)")
    ax.set_ylabel("y, forward (cm)")
    ax.set_title("A  mean hand paths", loc="left", fontweight="bold")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    return save_figure(fig, path, dpi=90)


def _log_fit_panel(ax, alphas, y, ylabel, letter, failed=()):
    """y against α(1 − α), coloured by α, with the logarithmic fit of `log_fit` over the interior α;
    each record of `failed` marked on the axis at its α(1 − α)."""
    from usooc_mj.figures import mark_failed

    var = alphas * (1 - alphas)
    ax.scatter(var, y, c=alphas, cmap="viridis", vmin=0, vmax=1, edgecolors="k", zorder=2)
    inner = var > 0
    if inner.sum() >= 3:
        a, b, r2 = log_fit(var[inner], y[inner])
        xs = np.linspace(var[inner].min(), 0.25, 200)
        ax.plot(xs, a + b * np.log(xs), "r-", label=f"{a:.4g} + {b:.4g} ln α(1−α), R² = {r2:.3f}")
        ax.legend(fontsize=8)
    mark_failed(ax, failed, lambda a: a * (1 - a))
    ax.set_xlabel("α(1 − α)")
    ax.set_ylabel(ylabel)
    ax.set_title(letter, loc="left", fontweight="bold")
    ax.grid(alpha=0.3)


def draw_impedance(results, path):
    """Fig 4A-C from the paper's indices, and the model's joint stiffness in panels of their own.
    A: the stiffness index (mean a_flexor + a_extensor of the three pairs) against α; B: the
    co-contraction min(a_f, a_e) against α; C, D: the two against α(1 − α) with the logarithmic fit
    of `log_fit` over the interior α; E: the model's −∂τ/∂q against α, with its intrinsic part
    (muscle force-length slopes through fixed moment arms) and the rest (what moment arms changing
    with q add); F: the intrinsic part against α(1 − α) with its log fit. An α that did not converge
    is marked on every panel's axis (`figures.mark_failed`). Returns the Figure (figures.save_figure)."""
    from usooc_mj.figures import mark_failed, save_figure

    plt = _pyplot()
    done = sorted((r for r in results.records if r["converged"]), key=lambda r: r["alpha"])
    failed = [r for r in results.records if not r["converged"]]
    alphas = np.array([r["alpha"] for r in done])
    S, C = (np.array([r[k] for r in done]) for k in ("mean_stiffness", "mean_cocontraction"))
    K, K_m = (np.array([r[k] for r in done]) for k in ("mean_joint_stiffness", "mean_intrinsic_stiffness"))
    fig, axes = plt.subplots(2, 3, figsize=(16, 7.6), layout="constrained")
    for ax, curves, label, letter in (
            (axes[0, 0], ((S, None),), "stiffness index: mean a_f + a_e", "A"),
            (axes[0, 1], ((C, None),), "co-contraction: mean min(a_f, a_e)", "B"),
            (axes[1, 1], ((K, "−∂τ/∂q"), (K_m, "intrinsic part"), (K - K_m, "moment-arm part")),
             "model's mean joint stiffness (N·m/rad)", "E")):
        for y, name in curves:
            ax.plot(alphas, y, "o-", ms=4, label=name)
        if len(curves) > 1:
            ax.legend(fontsize=8)
        mark_failed(ax, failed)
        ax.set_xlabel("disturbance probability α")
        ax.set_ylabel(label)
        ax.set_title(letter, loc="left", fontweight="bold")
        ax.grid(alpha=0.3)
    _log_fit_panel(axes[0, 2], alphas, S, "stiffness index: mean a_f + a_e", "C", failed)
    _log_fit_panel(axes[1, 0], alphas, C, "co-contraction: mean min(a_f, a_e)", "D", failed)
    _log_fit_panel(axes[1, 2], alphas, K_m, "intrinsic stiffness −Rᵀ(∂F/∂L)R (N·m/rad)", "F", failed)
    fig.suptitle("Planar arm: impedance against the disturbance probability (A-C: Fig 4A-C, the paper's "
                 "indices; E-F: the model's joint stiffness)")
    return save_figure(fig, path)


STUDY = register(Study(
    name="arm",
    alphas=ALPHAS,
    rollouts=1000,
    problem=problem,
    plant=plant,
    # The elbow at T against its target; the hand at T is checked by `replay_check`.
    outcome=Outcome(state="elbow", target=float(keyframe(system(), "reach_end")[1]), halfwidth=None, key="elbow",
                    label="elbow (rad)"),
    nodes=N,
    disturbance_onset=0.0,  # the field acts over the whole reach
    backends=("mujoco",),
    warm_start=True,  # each α from its neighbour's optimum; the first from the N = 25 optimum: README
    solver=SolverSettings(
        coarse_nodes=COARSE_N,
        # a monotone barrier from μ = 0.01, lowered less than superlinearly (μ ← μ^1.2 instead of μ^1.5):
        # from `guess` Ipopt's adaptive rule diverged (N = 15, α = 0.2; 500 iterations without
        # convergence at N = 25); at N = 25, α = 0.2061 monotone from 0.1 took 229 iterations, from
        # 0.01 274, with the power 1.2 146 (1.1: 145, 1.3: 158); README, "Start of the solver"
        solver_options={**BARRIER_OPTIONS, "compl_inf_tol": COMPLEMENTARITY},
        # a failed α (α = 0.9755: the Taylor-Hessian steps cycle near the optimum under the monotone
        # barrier) is solved at tol 1e-6 from the same start, then from there at the study's 1e-8
        # with Ipopt's adaptive barrier: README, "Results". Each step within the study's 600
        # iterations: the adaptive step converged in 296 and 327 where it converged at all, and ran
        # out its 3000 (20 min) in both sweeps where it did not
        fallback=({"tol": 1e-6}, {"ipopt": {"mu_strategy": "adaptive"}}),
        # every α converges within 500 iterations but α = 0.9755, whose first solve then fails in
        # 600 rather than 3000 (README, "Results")
        max_iter=600),
    panels=(Panel("mean_stiffness", "stiffness index: mean a_f + a_e (3 pairs)"),
            Panel("mean_cocontraction", "mean co-contraction (3 pairs)"),
            Panel("mean_stiffness", "stiffness index: mean a_f + a_e (3 pairs)", x="variance")),
    figures={"timecourses": draw_timecourses, "impedance": draw_impedance, "paths": draw_paths},
    guess=guess,
    replay_check=replay_check,
))
