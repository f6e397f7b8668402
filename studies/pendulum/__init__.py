"""Hogan's inverted forearm under a random torque (Berret et al. 2024, Fig 2).

Keep the forearm (with a 1 kg load in the hand) upright for T = 5 s against gravity, with motor
noise (Eq. 29), a small initial covariance and an external torque of 1 N·m·ξ on the elbow, ξ ~
Bernoulli(α), over the whole horizon. Model: mjmodels/pendulum.xml (backend "mujoco", the default);
backend "symbolic" is the same equations written in CasADi (exact Hessians; a cross-check). Every
parameter and its source is listed in README.md beside this file.
"""

from pathlib import Path
from typing import Optional

import casadi as ca
import numpy as np

from usooc_mj import build, metrics, mjmodels
from usooc_mj.dynamics.symbolic import SymbolicDynamics
from usooc_mj.disturbances import JointTorque
from usooc_mj.mjsystem import MjSystem
from usooc_mj.noise import MotorNoise
from usooc_mj.plant import MujocoPlant
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.registry import register
from usooc_mj.studies.toy import chebyshev_extrema
from usooc_mj.study import Outcome, Panel, Study

T = 5.0                  # s, hold the forearm upright for 5 s (Fig 2 text)
N = 125                  # trapezoidal intervals: h = 40 ms = ρ, 80 MuJoCo steps of 0.5 ms (grid study: README)
TAU_XI = 1.0             # N·m per unit ξ, applied in each trial with probability α (Fig 2 text)
KN, KS, KD = 15.0, 15.0, 1.5   # N·m, N·m/rad, N·m·s/rad: Hogan's torques (Eq. 28), as in the MJCF
RHO, B_VISC, GRAVITY = 0.04, 0.05, 9.81  # s, N·m·s/rad (Eq. 27), m/s²
# Cost: the paper's own stabilisation cost, Eq. 10 with its weights q = q_f = 1e4 (Fig 1 caption),
# with θ (rad) as the state and the controls in the units Fig 2 states for this task: u_i are the
# muscle torques (N·m), here kn·u_i. Divided by kn² it is R = I, q = q_f = 1e4 / kn².
Q_THETA = 1e4 / KN**2    # ≈ 44.4 per rad² (running and terminal)
# Motor noise of Eq. 29 (the paper's Hogan-muscle model with these kn, ks, kd, ρ): σa = 0.02 % additive on
# each activation, σm = 2 % multiplicative on each command. README: why not the additive part alone.
NOISE = MotorNoise(act_additive=2e-4, ctrl_multiplicative=2e-2)
M0 = np.array([0.0, 0.0, 1e-4, 1e-4])   # upright at rest; activations as the paper's m0 (Methods, after Eq. 29)
P0 = 1e-5 * np.eye(4)                    # the paper's "small initial state covariance" (Methods, after Eq. 29)
# 11 values (Fig 2 caption), solved from α = 1 down, each warm-started from the previous one (see README)
ALPHAS = tuple(reversed(chebyshev_extrema(10)))


def _segments():
    """(mass kg, CoM height above the elbow m, inertia about the flexion axis through the CoM kg·m²)
    of forearm, hand and load, from de Leva (1996) (male, 73 kg; Table 4) and a 1 kg steel ball held
    at the hand's CoM: the numbers mjmodels/pendulum.xml documents, recomputed here from the source
    so that the symbolic backend is an independent check of the MJCF."""
    body, l_forearm, l_hand = 73.0, 0.2689, 0.0862
    m_f, m_h = 0.0162 * body, 0.0061 * body
    hand_com = l_forearm + 0.7900 * l_hand
    r_ball = (3 * 1.0 / (4 * np.pi * 7850.0)) ** (1 / 3)
    return ((m_f, 0.4574 * l_forearm, m_f * (0.276 * l_forearm) ** 2),
            (m_h, hand_com, m_h * (0.628 * l_hand) ** 2),
            (1.0, hand_com, 0.4 * r_ball**2))


MGL = GRAVITY * sum(m * h for m, h, _ in _segments())     # ≈ 6.205 N·m, gravity torque per sin θ
INERTIA = sum(i + m * h**2 for m, h, i in _segments())     # ≈ 0.1902 kg·m² about the elbow


def disturbance_torque(t):
    """1 N·m per unit ξ at every t (the torque acts over the whole 5 s when it occurs); t as a NumPy
    array or a CasADi symbol."""
    return TAU_XI + 0.0 * (t if isinstance(t, (ca.SX, ca.MX)) else np.asarray(t, dtype=float))


# ξ's action, shared by the MJCF model and the symbolic one
DISTURBANCE = JointTorque("elbow", disturbance_torque)


def system(model_path: Optional[Path] = None) -> MjSystem:
    return MjSystem(model_path or mjmodels.path("pendulum"), disturbances=[DISTURBANCE])


def symbolic_dynamics(noise: MotorNoise = NOISE) -> SymbolicDynamics:
    """The MJCF's equations written directly (pendulum.xml header): I θ'' = m g lc sin θ + τ1 − τ2 − b θ' + ξ,
    τ1 = a1 (kn − ks θ − kd θ'), τ2 = a2 (kn + ks θ + kd θ'), a_i' = (u_i − a_i)/ρ."""

    def drift(x, u, t, xi):
        theta, omega, a1, a2 = x[0], x[1], x[2], x[3]
        tau1 = a1 * (KN - KS * theta - KD * omega)
        tau2 = a2 * (KN + KS * theta + KD * omega)
        return ca.vertcat(omega, (MGL * ca.sin(theta) + tau1 - tau2 - B_VISC * omega + DISTURBANCE.torque(t, xi[0])) / INERTIA,
                          (u[0] - a1) / RHO, (u[1] - a2) / RHO)

    def diffusion(x, u, t):
        sa, sm, sc = noise.act_additive, noise.ctrl_multiplicative, noise.ctrl_additive
        G = ca.SX.zeros(4, 4)  # columns per actuator (activation, control), as usooc_mj.noise.MotorNoise
        G[2, 0], G[2, 1] = sa, (sm * u[0] + sc) / RHO
        G[3, 2], G[3, 3] = sa, (sm * u[1] + sc) / RHO
        return G

    return SymbolicDynamics(4, 2, 1, 4, drift, diffusion, ctrl_lo=[0, 0], ctrl_hi=[1, 1],
                            state_names=["elbow", "elbow_dot", "act_flexor", "act_extensor"],
                            control_names=["flexor", "extensor"], noise=noise)


def problem(alpha: float, backend: str = "mujoco", model_path: Optional[Path] = None, nodes: int = N,
            noise_free: bool = False) -> Problem:
    """Problem 1 for the upright forearm at disturbance probability α.

    J = E[q θ(T)² + ∫ u1² + u2² + q θ² dt], q = 1e4/kn², with E[θ(T)] = 0 (Eq. 10's form).
    noise_free: no motor noise and x0 = m0 exactly (P0 = 0), for the exact-ensemble comparison.
    """
    dyn = build.dynamics(backend, NOISE, noise_free, system=system, symbolic=symbolic_dynamics, model_path=model_path)
    Q = np.diag([Q_THETA, 0.0, 0.0, 0.0])
    cost = QuadraticCost(R=np.eye(2), Qf=Q, r=np.zeros(4), Q=Q)
    return build.problem(dyn, Bernoulli(alpha), M0, P0, T, nodes, cost, terminal_mean={0: 0.0}, noise_free=noise_free)


def timecourses(system: MjSystem, solution):
    """The paper's Fig 2A-C quantities on the grid, from the mean activations (the muscle torques
    normalised by kn at the upright, τ_i/kn = a_i): stiffness a1 + a2, co-contraction min(a1, a2),
    net torque a1 − a2; and the net muscle torque in N·m (MuJoCo's qfrc_actuator at the mean state)."""
    i1, i2 = (system.act_index[system.control_names.index(n)] for n in ("flexor", "extensor"))
    a1, a2 = solution.m[:, i1], solution.m[:, i2]
    torque = system.actuator_torque(solution.t, solution.m)[:, 0]
    return {"stiffness": a1 + a2, "cocontraction": np.minimum(a1, a2), "net": a1 - a2, "net_torque": torque}


def extra_measures(system: MjSystem, solution):
    """Time means over [0, T] of Fig 2F's net torque a1 − a2 and of the net muscle torque (N·m); Fig
    2D-E's a1 + a2 and min(a1, a2) are the plant's mean_stiffness and mean_cocontraction."""
    tc = timecourses(system, solution)
    mean = lambda y: float(metrics.time_mean(solution.t, y))  # noqa: E731
    return {"mean_net_torque": mean(tc["net_torque"]), "mean_u_diff": mean(tc["net"])}


def plant(model_path: Optional[Path] = None) -> MujocoPlant:
    """mean_stiffness is the paper's index a1 + a2 (Fig 2 text), mean_joint_stiffness ks(a1 + a2)."""
    return MujocoPlant(system(model_path), antagonists=(("flexor", "extensor"),), stiffness="activation_sum",
                       extra=extra_measures)


def draw(results, path):
    """Fig 2A-F: time courses of a1 + a2, min(a1, a2), a1 − a2 for every converged α (colour = α),
    and their time means against α, in α order, each α that did not converge marked. Returns the
    Figure (figures.save_figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from usooc_mj.figures import mark_failed, save_figure

    records = sorted(results.records, key=lambda r: r["alpha"])
    done = [r for r in records if r["converged"]]
    sys_ = system(results.model_path if results.model_path.is_file() else None)
    cmap = plt.get_cmap("viridis")
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), layout="constrained")
    keys = (("stiffness", "mean_stiffness", "stiffness a₁ + a₂"),
            ("cocontraction", "mean_cocontraction", "co-contraction min(a₁, a₂)"),
            ("net", "mean_u_diff", "net torque a₁ − a₂"))
    for r in done:
        sol = results.solution(r["alpha"])
        tc = timecourses(sys_, sol)
        for ax, (key, _, _) in zip(axes[0], keys):
            ax.plot(sol.t, tc[key], color=cmap(r["alpha"]), lw=1.3)
    alphas = [r["alpha"] for r in done]
    for n, (ax_t, ax_a, (_, mean_key, label)) in enumerate(zip(axes[0], axes[1], keys)):
        ax_t.set_xlabel("t (s)")
        ax_t.set_ylabel(label)
        ax_t.set_title("ABC"[n], loc="left", fontweight="bold")
        ax_t.grid(alpha=0.3)
        ax_a.plot(alphas, [r[mean_key] for r in done], "-", color="0.5", zorder=1)
        ax_a.scatter(alphas, [r[mean_key] for r in done], c=alphas, cmap=cmap, vmin=0, vmax=1, zorder=2,
                     edgecolors="k")
        mark_failed(ax_a, [r for r in records if not r["converged"]])
        ax_a.set_xlabel("disturbance probability α")
        ax_a.set_ylabel(f"mean {label}")
        ax_a.set_title("DEF"[n], loc="left", fontweight="bold")
        ax_a.grid(alpha=0.3)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, 1))
    fig.colorbar(sm, ax=axes[0].tolist(), label="α", shrink=0.9)
    fig.suptitle("Inverted forearm (Fig 2): mean activations a = τ/kn of flexor (1) and extensor (2); "
                 "1 N·m torque with probability α")
    return save_figure(fig, path)


STUDY = register(Study(
    name="pendulum",
    alphas=ALPHAS,
    rollouts=1000,
    problem=problem,
    plant=plant,
    # No success criterion: the task is to stay upright, not to reach a target.
    outcome=Outcome(state="elbow", target=0.0, halfwidth=None, key="theta", label="θ (rad)"),
    nodes=N,
    disturbance_onset=0.0,  # ξ acts over the whole horizon
    backends=("mujoco", "symbolic"),
    warm_start=True,
    panels=(Panel("mean_stiffness", "mean stiffness a₁ + a₂"),
            Panel("mean_cocontraction", "mean co-contraction min(a₁, a₂)"),
            Panel("mean_net_torque", "mean net muscle torque (N·m)")),
    figures={"timecourses": draw},
))
