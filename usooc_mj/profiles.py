"""Time profiles used by the studies: reference trajectories and disturbance torques.

Each function takes `t` in seconds, as a NumPy array (returns arrays of its shape) or as a CasADi
symbol (returns an expression), so that the MuJoCo and the symbolic backends share the same inputs.
"""

import casadi as ca
import numpy as np


def _is_symbolic(t):
    return isinstance(t, (ca.SX, ca.MX))


def _clip(x, lo, hi):
    return ca.fmin(ca.fmax(x, lo), hi) if _is_symbolic(x) else np.clip(x, lo, hi)


def _exp(x):
    return ca.exp(x) if _is_symbolic(x) else np.exp(x)


def minimum_jerk(t, T, q0, q1):
    """Minimum-jerk path from q0 to q1 over [0, T] (Flash & Hogan 1985).

    Returns (q, q_dot): position (the units of q0, q1) and velocity (those units per second),
    held at q0 before 0 and at q1 after T.
    """
    t = t if _is_symbolic(t) else np.asarray(t, dtype=float)
    s = _clip(t / T, 0.0, 1.0)
    q = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    q_dot = (q1 - q0) / T * (30 * s**2 - 60 * s**3 + 30 * s**4)
    return q, q_dot


# the onset is a grid node when |t − onset| is below this (s): grid times are sums of floating steps
_AT_ONSET = 1e-9


def _where(condition, a, b):
    return ca.if_else(condition, a, b) if _is_symbolic(condition) else np.where(condition, a, b)


def sigmoid_torque(t, onset, tau_max=0.75, gamma=9.9903, sigma=0.0652):
    """The curve of Eq. 24 delayed to `onset`, for all t: τ_max / (1 + 2 exp(−γ(t − onset − σ)))².

    Returns N·m. Defaults are the paper's: τ_max = 0.75 N·m, γ = 9.9903 s⁻¹, σ = 0.0652 s (Eq. 24),
    chosen there for 500 ms between 5 % and 95 % of the plateau. Before the onset this is a tail
    (0.032 N·m at the onset, carrying about a fifth of the impulse over the wrist's movement) that
    the paper's disturbance does not have: `triggered_sigmoid_torque` is the paper's. This one is
    kept for a user who asks for the smooth shape by name.
    """
    t = t if _is_symbolic(t) else np.asarray(t, dtype=float)
    return tau_max / (1.0 + 2.0 * _exp(-gamma * (t - onset - sigma))) ** 2


def triggered_sigmoid_torque(t, onset, tau_max=0.75, gamma=9.9903, sigma=0.0652):
    """The disturbance of Eq. 24 as the Methods apply it: zero before `onset` (s), then
    τe(t − onset) = τ_max / (1 + 2 exp(−γ(t − onset − σ)))² ("when the 90 % threshold was crossed,
    the disturbance torque was generated as follows", Eq. 24; τp(t) = τe(t − 0.8 T)). Returns N·m.

    At the onset the torque jumps from 0 to τe(0) ≈ 0.032 N·m. At t = onset itself (within 1 ns)
    it takes the mean of the two one-sided limits, τe(0)/2: with the onset on a grid node, the
    trapezoid of the interval that ends there then adds h·τe(0)/4 and the one that starts there
    h·(τe(0)/2 + τe(h))/2, which sum to the trapezoid of the smooth piece after the onset,
    h·(τe(0) + τe(h))/2: the jump's impulse is integrated as if each interval saw its own one-sided
    limit. An onset between grid nodes would smear the jump over an interval instead.
    """
    after = sigmoid_torque(t, onset, tau_max, gamma, sigma)
    t = t if _is_symbolic(t) else np.asarray(t, dtype=float)
    return _where(t < onset - _AT_ONSET, 0.0 * after, _where(t > onset + _AT_ONSET, after, 0.5 * after))


def _triggered(t, onset, after):
    """`after` (the profile's values at t) from the onset on and 0 before it, taking the mean of the
    one-sided limits at the onset itself when that is a grid node (`triggered_sigmoid_torque`); an
    onset ≤ 0 acts from the start."""
    if onset <= 0:
        return after
    return np.where(t < onset - _AT_ONSET, 0.0, np.where(t > onset + _AT_ONSET, after, 0.5 * after))


class Step:
    """amplitude for t > onset, 0 before (s; the action's units per unit ξ). NumPy t only."""

    def __init__(self, amplitude: float, onset: float = 0.0):
        self.amplitude, self.onset = float(amplitude), float(onset)

    def __call__(self, t):
        t = np.asarray(t, float)
        return _triggered(t, self.onset, np.full(t.shape, self.amplitude))


class Ramp:
    """0 before onset, rising linearly to amplitude over `rise` s, then held. NumPy t only."""

    def __init__(self, amplitude: float, onset: float = 0.0, rise: float = 0.1):
        self.amplitude, self.onset, self.rise = float(amplitude), float(onset), float(rise)

    def __call__(self, t):
        t = np.asarray(t, float)
        return self.amplitude * np.clip((t - self.onset) / self.rise, 0.0, 1.0)


class MinimumJerkRise:
    """0 before onset, rising from 0 to amplitude over `rise` s on a minimum-jerk curve, then held."""

    def __init__(self, amplitude: float, onset: float = 0.0, rise: float = 0.1):
        self.amplitude, self.onset, self.rise = float(amplitude), float(onset), float(rise)

    def __call__(self, t):
        return minimum_jerk(np.asarray(t, float) - self.onset, self.rise, 0.0, self.amplitude)[0]


class Sigmoid:
    """The paper's triggered disturbance (Eq. 24) scaled to `amplitude` as its plateau τ_max:
    `triggered_sigmoid_torque` with the paper's γ and σ unless given."""

    def __init__(self, amplitude: float, onset: float = 0.0, gamma: float = 9.9903, sigma: float = 0.0652):
        self.amplitude, self.onset, self.gamma, self.sigma = float(amplitude), float(onset), float(gamma), float(sigma)

    def __call__(self, t):
        return triggered_sigmoid_torque(np.asarray(t, float), self.onset, self.amplitude, self.gamma, self.sigma)


class Samples:
    """A profile given by samples (times `t` s, increasing, and `values`), linear between them and
    held beyond the ends; scaled by `amplitude`."""

    def __init__(self, t, values, amplitude: float = 1.0):
        self.t, self.values, self.amplitude = np.asarray(t, float), np.asarray(values, float), float(amplitude)
        if self.t.ndim != 1 or self.t.shape != self.values.shape or len(self.t) < 2:
            raise ValueError(f"samples need matching 1-D times and values, at least two; got shapes "
                             f"{self.t.shape} and {self.values.shape}")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("the samples' times must increase")

    def __call__(self, t):
        return self.amplitude * np.interp(np.asarray(t, float), self.t, self.values)


class MinimumJerkPath:
    """(q, q̇) at t on the minimum-jerk path from q0 to q1 over [0, T] (`minimum_jerk`): a moving
    rest point for usooc_mj.mjsystem.AffineGainReference."""

    def __init__(self, T: float, q0: float, q1: float):
        self.T, self.q0, self.q1 = float(T), float(q0), float(q1)

    def __call__(self, t):
        return minimum_jerk(t, self.T, self.q0, self.q1)
