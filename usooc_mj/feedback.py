"""Feedback on noisy senses and chance constraints: what a problem states about them, as plain data.

The control law (Van Wouwe et al. 2022, S1 text Eq. 3 and 26; Eq. 22 of the main text):

    u(t) = u_ff(t) + K(t) (s(x(t)) − s(m(t)) + w_s(t)),

s the sensed signals — entries of the state (joint angles and velocities, as the standing-balance
task senses) and outputs of the dynamics (a site's position or velocity, as the reaching tasks
sense the hand) — measured against their value on the mean trajectory (001: "the nominal end
effector kinematics … computed from the mean joint trajectories"), and w_s white sensory noise of
intensity Σ_s (a power spectral density per sensed signal, as 001's Tables 2 and 4 give it).
u_ff and K are the decision variables; K is one matrix per node, or one for the whole grid.

Chance constraints (001, Methods Eq. 8; S1 text Eq. 10), on the Gaussian approximation of the state:
a quantity q (a state, an output, or a total control) with mean q̄ and variance v keeps
q̄ + γ·sd ≤ upper and q̄ − γ·sd ≥ lower, which holds with probability about Φ(γ) per side; an
`SdBound` keeps sd ≤ sd_max (the reaching tasks' accuracy, 001: "constraining the standard
deviation of the end effector end-point … to be smaller than 0.4 cm"). Where they act is a time
window [t_from, t_to] on the grid.
"""

from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

QUANTITIES = ("state", "output", "control")


@dataclass(frozen=True)
class Feedback:
    """u = u_ff + K (s(x) − s(m) + w_s) with s = (x[states], y[outputs]) (module docstring).

    noise: Σ_s, the sensory noise intensity: a scalar for every sensed signal, one per signal (ns,),
    or a covariance intensity (ns, ns), in (signal unit)²·s. constant: K is one matrix over the grid
    (standing balance holds its gains constant, 001 Methods) instead of one per node. gain_limit:
    |K_ij| ≤ gain_limit (None: unbounded, as in 001; 0 holds K ≡ 0, the open-loop plan).
    """

    states: Sequence[int] = ()
    outputs: Sequence[int] = ()
    noise: Any = 0.0
    constant: bool = False
    gain_limit: Optional[float] = None

    @property
    def ns(self) -> int:
        """The number of sensed signals."""
        return len(self.states) + len(self.outputs)

    @property
    def Sigma_s(self) -> np.ndarray:
        """Σ_s (ns, ns)."""
        noise = np.asarray(self.noise, float)
        if noise.ndim == 0:
            return noise * np.eye(self.ns)
        return np.diag(noise) if noise.ndim == 1 else noise

    def check(self, nx: int, ny: int):
        """Raise ValueError, naming the problem, for sensed indices out of range, no sensed signal,
        or a sensory noise of the wrong shape or not a covariance."""
        if self.ns == 0:
            raise ValueError("Feedback senses nothing: give it states and/or outputs")
        for name, indices, n in (("states", self.states, nx), ("outputs", self.outputs, ny)):
            bad = [i for i in indices if not (isinstance(i, (int, np.integer)) and 0 <= i < n)]
            if bad:
                raise ValueError(f"Feedback.{name} {bad} are not indices of the dynamics' {n} {name}")
        noise = np.asarray(self.noise, float)
        if noise.ndim > 2 or (noise.ndim == 1 and noise.shape != (self.ns,)) or \
                (noise.ndim == 2 and noise.shape != (self.ns, self.ns)):
            raise ValueError(f"Feedback.noise must be a scalar, ({self.ns},) or ({self.ns}, {self.ns}) "
                             f"for its {self.ns} sensed signals, got shape {noise.shape}")
        if self.gain_limit is not None and not (np.isfinite(self.gain_limit) and self.gain_limit >= 0):
            raise ValueError(f"Feedback.gain_limit must be None or a number ≥ 0, got {self.gain_limit!r}")
        S = self.Sigma_s
        if not (np.all(np.isfinite(S)) and np.allclose(S, S.T) and np.linalg.eigvalsh(S).min() >= -1e-12):
            raise ValueError(f"Feedback.noise must be a symmetric positive semidefinite intensity, got {S.tolist()}")

    def gain_shape(self, nu: int):
        """(nu, ns): K's shape."""
        return (nu, self.ns)


def _check_window(owner, t_from, t_to):
    if not (np.isfinite(t_from) and (t_to is None or (np.isfinite(t_to) and t_to >= t_from))):
        raise ValueError(f"{owner}: the window [t_from, t_to] must be finite and ordered, got [{t_from}, {t_to}]")


def _check_quantity(owner, quantity, index, nx, ny, nu):
    if quantity not in QUANTITIES:
        raise ValueError(f"{owner}: unknown quantity {quantity!r}; use one of {list(QUANTITIES)}")
    n = {"state": nx, "output": ny, "control": nu}[quantity]
    if not (isinstance(index, (int, np.integer)) and 0 <= index < n):
        raise ValueError(f"{owner}: {quantity} index {index!r} is not one of the dynamics' {n} {quantity}s")


@dataclass(frozen=True)
class ChanceConstraint:
    """q̄ + γ·sd ≤ upper and/or q̄ − γ·sd ≥ lower on [t_from, t_to] (t_to None: to T), q the
    `index`-th state, output or (total) control (module docstring).

    Each side is imposed as two smooth rows, q̄ ≤ upper and γ²·v ≤ (upper − q̄)² (likewise below):
    the same set as with sd = √v, without the square root's infinite slope where v = 0 (a
    deterministic start, or a quantity that feedback holds exactly).
    """

    quantity: str
    index: int
    gamma: float
    upper: Optional[float] = None
    lower: Optional[float] = None
    t_from: float = 0.0
    t_to: Optional[float] = None

    def check(self, nx, ny, nu):
        owner = f"ChanceConstraint on {self.quantity} {self.index}"
        _check_quantity(owner, self.quantity, self.index, nx, ny, nu)
        if not (np.isfinite(self.gamma) and self.gamma >= 0):
            raise ValueError(f"{owner}: γ must be ≥ 0 (the number of standard deviations kept inside the bound), "
                             f"got {self.gamma!r}")
        if self.upper is None and self.lower is None:
            raise ValueError(f"{owner}: give an upper and/or a lower bound")
        _check_window(owner, self.t_from, self.t_to)


@dataclass(frozen=True)
class SdBound:
    """sd(q) ≤ sd_max on [t_from, t_to] (t_to None: to T), written v ≤ sd_max² (smooth everywhere)."""

    quantity: str
    index: int
    sd_max: float
    t_from: float = 0.0
    t_to: Optional[float] = None

    def check(self, nx, ny, nu):
        owner = f"SdBound on {self.quantity} {self.index}"
        _check_quantity(owner, self.quantity, self.index, nx, ny, nu)
        if not (np.isfinite(self.sd_max) and self.sd_max > 0):
            raise ValueError(f"{owner}: sd_max must be > 0, got {self.sd_max!r}")
        _check_window(owner, self.t_from, self.t_to)


def window_mask(t, t_from, t_to):
    """The grid nodes (boolean (K,)) in [t_from, t_to] (t_to None: to the end), to 1e-9 s."""
    t = np.asarray(t, float)
    end = t[-1] if t_to is None else t_to
    return (t >= t_from - 1e-9) & (t <= end + 1e-9)
