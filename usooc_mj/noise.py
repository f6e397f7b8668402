"""Motor noise: the diffusion G(x, u) of Eq. 1, built per actuator as in Eq. 29."""

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class MotorNoise:
    """Independent Wiener processes per actuator j (Eq. 29 for the wrist):

    - `act_additive` σa: dW added to the activation a_j (actuators with an activation state);
    - `ctrl_multiplicative` σm and `ctrl_additive` σc: the control becomes u_j + (σm·u_j + σc)·ẇ_j,
      which enters the state through B = ∂f/∂u, giving the column B[:, j]·(σm·u_j + σc).

    For a filter activation a' = (u − a)/ρ, B[:, j] = e_{a_j}/ρ and the columns are Eq. 29's
    σa and σm·u_j/ρ. Columns are ordered per actuator: (activation, control).
    """

    act_additive: float = 0.0
    ctrl_multiplicative: float = 0.0
    ctrl_additive: float = 0.0

    def __post_init__(self):
        for name in ("act_additive", "ctrl_multiplicative", "ctrl_additive"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"MotorNoise.{name} must be a finite number ≥ 0, got {value!r}")

    def control_gains(self, u):
        """σm·u + σc per actuator: the factor of B's column in G (NumPy arrays or CasADi symbols)."""
        return self.ctrl_multiplicative * u + self.ctrl_additive

    def activation_columns(self, nx, act_index):
        """The constant part of G, (nx, 2·nu): σa in each actuator's activation column, at its state."""
        nu = len(act_index)
        G = np.zeros((nx, 2 * nu))
        for j in np.flatnonzero(np.asarray(act_index) >= 0):
            G[act_index[j], 2 * j] = self.act_additive
        return G

    def diffusion(self, B, u, act_index):
        """G for each row: B (rows, nx, nu), u (rows, nu), act_index (nu,) state index or −1.

        Returns (rows, nx, 2·nu): per actuator an activation column (zero for an actuator with no
        activation state) and a control column B[:, j]·(σm·u_j + σc).
        """
        rows, nx, nu = B.shape
        G = np.repeat(self.activation_columns(nx, act_index)[None], rows, axis=0)
        G[:, :, 1::2] = B * self.control_gains(u)[:, None, :]
        return G

    def node_diffusion(self, B, u, act_index):
        """`diffusion` of one node in CasADi symbols: B (nx, nu), u (nu) → G (nx, 2·nu)."""
        nx, nu = B.shape
        to_control_columns = np.zeros((nu, 2 * nu))
        to_control_columns[np.arange(nu), 2 * np.arange(nu) + 1] = 1.0
        return (ca.DM(self.activation_columns(nx, act_index))
                + B @ ca.diag(self.control_gains(u)) @ ca.DM(to_control_columns))
