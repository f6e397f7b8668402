"""Impedance measures of a solution, computed from the MJCF model at the mean state."""

import numpy as np

from .mjsystem import MjSystem
from .solution import Solution


def time_mean(t, y):
    """(1/T)∫ y dt by the trapezoidal rule, over the first axis of y."""
    t = np.asarray(t, float)
    return np.trapezoid(y, t, axis=0) / (t[-1] - t[0])


def window_mean(t, y, start, stop):
    """(1/(stop − start))∫_start^stop y dt of y (K, ...) on the grid t (K,) s, y linear between
    nodes (the window's ends need not be nodes). Raises ValueError for a window outside [t0, tK]."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if not (t[0] <= start < stop <= t[-1]):
        raise ValueError(f"the window [{start}, {stop}] s must lie inside the grid [{t[0]}, {t[-1]}] s")
    inside = t[(t > start) & (t < stop)]
    ts = np.concatenate([[start], inside, [stop]])
    ys = np.stack([np.interp(ts, t, column) for column in y.reshape(len(t), -1).T], axis=1)
    return time_mean(ts, ys).reshape(y.shape[1:])


def joint_stiffness(system: MjSystem, solution: Solution):
    """Mean joint stiffness on the grid (K,): mean of the diagonal of −∂τ/∂q at m(t), N·m/rad.

    τ is MuJoCo's actuator joint torque (qfrc_actuator) at the mean activations; for the wrist's
    Eq. 28 this is ks·(a1 + a2).
    """
    K = system.joint_stiffness(solution.t, solution.m)
    return np.einsum("kii->k", K) / system.nq


def intrinsic_stiffness(system: MjSystem, solution: Solution):
    """The actuators' own part of `joint_stiffness` on the grid (K,): mean of the diagonal of
    −Rᵀ diag(∂F/∂L) R at m(t) (MjSystem.intrinsic_stiffness), N·m/rad."""
    K = system.intrinsic_stiffness(solution.t, solution.m)
    return np.einsum("kii->k", K) / system.nv


def _pair_levels(system: MjSystem, solution: Solution, antagonists):
    """[(level of a, level of b)] per antagonist pair on the grid: each actuator's mean activation
    where it has one (state m), else its control u."""
    names = system.control_names
    level = [solution.m[:, a] if a >= 0 else solution.u[:, j] for j, a in enumerate(system.act_index)]
    for a, b in antagonists:
        for name in (a, b):
            if name not in names:
                raise KeyError(f"antagonist {name!r} is not an actuator of the model; actuators are {names}")
    return [(level[names.index(a)], level[names.index(b)]) for a, b in antagonists]


def cocontraction(system: MjSystem, solution: Solution, antagonists):
    """min(a_i, a_j) on the grid (K,), averaged over the antagonist pairs (names of actuators), the
    paper's co-contraction index ("min(u1, u2)", Fig 2 and 4 text).

    Uses each actuator's mean activation where it has one (state m), else its control u.
    """
    return np.mean([np.minimum(a, b) for a, b in _pair_levels(system, solution, antagonists)], axis=0)


def activation_sum(system: MjSystem, solution: Solution, antagonists):
    """a_i + a_j on the grid (K,), averaged over the antagonist pairs: the paper's stiffness index
    "u1 + u2, where u1 and u2 are the normalized flexor and extensor torques" (Fig 2 and 4 text;
    Fig 4A: "the mean stiffness from the 3 pairs of muscles"), with each muscle's activation as its
    torque normalised by the maximal torque it can give at the current posture (see the studies'
    READMEs for how far the two differ). Levels as in `cocontraction`."""
    return np.mean([a + b for a, b in _pair_levels(system, solution, antagonists)], axis=0)


def feedback_efforts(solution: Solution, feedback, S, R):
    """(J_ff, J_fb): the feedforward and feedback parts of the expected effort, ∫ u_ffᵀ R u_ff dt and
    ∫ tr(R K (S P Sᵀ + Σ_s) Kᵀ) dt by the trapezoidal rule (S1 text Eq. 27), for a plan with gains
    solution.K (K, nu, ns) (J_fb = 0 for an open-loop plan, K None); S (K, ns, nx) the sensed
    signals' Jacobian along the mean path (rows of I for sensed states), R (nu, nu). Units: those
    of u² · s."""
    R = np.asarray(R, float)
    K, P, t = solution.K, solution.P, solution.t
    ff = np.einsum("ki,ij,kj->k", solution.u, R, solution.u)
    if K is None:
        fb = np.zeros(len(t))
    else:
        Vs = np.einsum("kai,kij,kbj->kab", S, P, S) + np.asarray(feedback.Sigma_s)[None]
        fb = np.einsum("ij,kjs,kst,kit->k", R, K, Vs, K)
    T = t[-1] - t[0]
    return float(T * time_mean(t, ff)), float(T * time_mean(t, fb))
