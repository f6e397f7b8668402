"""Toy stabilisation task (Berret et al. 2024, Eq. 9-10, Fig 1).

x' = f − k·x + ξ, u = (f, k), k ≥ 0, ξ ~ Bernoulli(α), x(0) = 0, E[x(T)] = 0,
J = E[q_f x(T)² + ∫ f² + k² + q x² dt]. Not a mechanical model: it runs on the symbolic backend and
is replayed by Euler–Maruyama on its own equations. Two studies: `toy` (ξ alone, Fig 1's black
curves) and `toy_noisy` (plus 10 % motor noise, its grey curves). Parameters: README.md beside this.
"""

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import casadi as ca
import numpy as np

from usooc_mj.dynamics.symbolic import SymbolicDynamics
from usooc_mj.metrics import time_mean
from usooc_mj.plant import SymbolicPlant
from usooc_mj.problem import Bernoulli, Problem, QuadraticCost
from usooc_mj.registry import register
from usooc_mj.study import Outcome, Panel, Study

T = 5.0               # s (Fig 1 caption)
Q_F = Q = 1e4         # terminal and running weights on x² (Fig 1 caption)
N = 100               # intervals (h = 50 ms); mean k changes by < 0.01 % from N = 100 to 500
SIGMA = 0.1           # 10 % motor noise (Fig 1 text)


def chebyshev_extrema(order: int):
    """The order + 1 extrema of the Chebyshev polynomial T_order mapped to [0, 1], ascending (Fig 1 caption)."""
    return tuple(float(a) for a in 0.5 * (1 - np.cos(np.pi * np.arange(order + 1) / order)))


@dataclass(frozen=True)
class ControlProportionalNoise:
    """dx = … + σ·f dW₁ + σ·k dW₂: noise of standard deviation σ·|u_i| per unit time on each command.

    Why this form: the text of Fig 1 says the noise is 10 % of the input u and that with it "a too
    large stiffness would increase uncertainty". Problem 1 evaluates G at the mean state, where
    m(t) ≈ 0 here, so noise routed through ∂f/∂k = −x (u_i(1 + σẇ_i) inside the drift) would not
    depend on k at all; noise proportional to each command, entering the state directly, is the
    form in which stiffness costs uncertainty.
    """

    sigma: float


def dynamics(sigma: float = 0.0) -> SymbolicDynamics:
    def drift(x, u, t, xi):
        return u[0] - u[1] * x[0] + xi[0]  # Eq. 9

    def diffusion(x, u, t):
        return ca.horzcat(sigma * u[0], sigma * u[1])

    return SymbolicDynamics(1, 2, 1, 2, drift, diffusion, ctrl_lo=[-np.inf, 0.0], ctrl_hi=[np.inf, np.inf],
                            state_names=["x"], control_names=["f", "k"], noise=ControlProportionalNoise(sigma))


def _problem(sigma):
    def problem(alpha: float, backend: str = "symbolic", model_path: Optional[Path] = None, nodes: int = N,
                noise_free: bool = False) -> Problem:
        if backend != "symbolic" or model_path is not None:
            raise ValueError("the toy task is Eq. 9 itself: it has no MJCF model and runs on the symbolic backend")
        cost = QuadraticCost(R=np.eye(2), Qf=[[Q_F]], r=[0.0], Q=[[Q]])  # Eq. 10
        return Problem(dynamics(0.0 if noise_free else sigma), Bernoulli(alpha), m0=np.zeros(1), P0=np.zeros((1, 1)),
                       T=T, N=nodes, cost=cost, terminal_mean={0: 0.0})
    return problem


def measures(solution):
    """mean_k and mean_f: time means of the stiffness k and the net force f (Fig 1A-B)."""
    return {"mean_k": float(time_mean(solution.t, solution.u[:, 1])),
            "mean_f": float(time_mean(solution.t, solution.u[:, 0]))}


def _study(name, sigma):
    return Study(
        name=name,
        alphas=chebyshev_extrema(50),  # 51 values (Fig 1 caption)
        rollouts=1000,
        problem=_problem(sigma),
        plant=lambda model_path=None: SymbolicPlant(dynamics(sigma), measures),
        outcome=Outcome(state="x", target=0.0, halfwidth=None, key="x", label="x"),
        nodes=N,
        disturbance_onset=0.0,  # ξ acts over the whole horizon
        backends=("symbolic",),
        panels=(Panel("mean_k", "mean stiffness k"), Panel("mean_f", "mean net force f"),
                Panel("mean_k", "mean stiffness k", x="variance")),
    )


STUDY = register(_study("toy", 0.0))
NOISY = register(_study("toy_noisy", SIGMA))
