"""Motor noise: the diffusion G(x, u) of Eq. 1, built per actuator as in Eq. 29, and per joint as the
additive joint-torque noise of Van Wouwe et al. (2022)."""

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class MotorNoise:
    """Independent Wiener processes per actuator j (Eq. 29 for the wrist) and per dof d:

    - `act_additive` σa: dW added to the activation a_j (actuators with an activation state);
    - `ctrl_multiplicative` σm and `ctrl_additive` σc: the control becomes u_j + (σm·u_j + σc)·ẇ_j,
      which enters the state through B = ∂f/∂u, giving the column B[:, j]·(σm·u_j + σc);
    - `joint_additive` στ (N·m/√Hz on a hinge, N/√Hz on a slide: the noise's intensity στ² is in
      (N·m)²·s): the torque στ·ẇ_d added to the generalised force of every dof d (Van Wouwe et al.
      2022, "motor noise … Gaussian additive noise added to each joint torque", Table 4: στ² =
      0.05² (N·m)²/Hz), which enters the state through ∂f/∂τ_d, giving the column ∂f/∂τ_d·στ
      = (0; M(q)⁻¹ e_d; 0)·στ in x = (qpos, qvel, act).

    For a filter activation a' = (u − a)/ρ, B[:, j] = e_{a_j}/ρ and the columns are Eq. 29's
    σa and σm·u_j/ρ. Columns are ordered per actuator: (activation, control), then, only when
    στ > 0, one per dof.
    """

    act_additive: float = 0.0
    ctrl_multiplicative: float = 0.0
    ctrl_additive: float = 0.0
    joint_additive: float = 0.0

    def __post_init__(self):
        for name in ("act_additive", "ctrl_multiplicative", "ctrl_additive", "joint_additive"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"MotorNoise.{name} must be a finite number ≥ 0, got {value!r}")

    def scaled(self, factor: float) -> "MotorNoise":
        """This noise with every intensity multiplied by `factor` ≥ 0: G becomes factor·G."""
        return MotorNoise(factor * self.act_additive, factor * self.ctrl_multiplicative,
                          factor * self.ctrl_additive, factor * self.joint_additive)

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

    def joint_dofs(self, nv):
        """How many joint-torque columns G has for a model with nv dofs: nv when στ > 0, else 0."""
        return nv if self.joint_additive > 0 else 0

    def diffusion(self, B, u, act_index, Btau):
        """G for each row: B (rows, nx, nu), u (rows, nu), act_index (nu,) state index or −1, Btau =
        ∂f/∂τ (rows, nx, joint_dofs) the drift's response to a generalised force at each dof (per
        N·m on a hinge).

        Returns (rows, nx, 2·nu + joint_dofs): per actuator an activation column (zero for an
        actuator with no activation state) and a control column B[:, j]·(σm·u_j + σc), then per dof
        Btau[:, d]·στ.
        """
        rows, nx, nu = B.shape
        G = np.repeat(self.activation_columns(nx, act_index)[None], rows, axis=0)
        G[:, :, 1::2] = B * self.control_gains(u)[:, None, :]
        return np.concatenate([G, self.joint_additive * Btau], axis=2)

    def node_diffusion(self, B, u, act_index, Btau):
        """`diffusion` of one node in CasADi symbols: B (nx, nu), u (nu), Btau (nx, joint_dofs) →
        G (nx, 2·nu + joint_dofs)."""
        nx, nu = B.shape
        to_control_columns = np.zeros((nu, 2 * nu))
        to_control_columns[np.arange(nu), 2 * np.arange(nu) + 1] = 1.0
        return ca.horzcat(ca.DM(self.activation_columns(nx, act_index))
                          + B @ ca.diag(self.control_gains(u)) @ ca.DM(to_control_columns),
                          self.joint_additive * Btau)


@dataclass(frozen=True)
class ScaledNoise:
    """The description of a noise whose diffusion G is `factor` times that of `noise` (a symbolic
    backend's noise is any description of its G: `SymbolicDynamics.with_noise_scaled`)."""

    noise: Any
    factor: float
