"""The one problem builder of the engine: a study's Problem from its parts, on either backend.

Every study builds its problems the same way (the shipped studies' `problem()` and the study files'
alike): the dynamics of the chosen backend with the study's motor noise, or none for the exact
ensemble's noise-free setting, in which x0 = m0 exactly (P0 = 0).
"""

from typing import Callable, Mapping, Optional

import numpy as np

from .dynamics.mujoco_fd import FiniteDifferenceDynamics
from .noise import MotorNoise
from .problem import Problem, QuadraticCost

BACKENDS = ("mujoco", "symbolic")


def dynamics(backend: str, noise: MotorNoise, noise_free: bool, system: Optional[Callable] = None,
             symbolic: Optional[Callable] = None, model_path=None, warn_switching: bool = True):
    """The dynamics on `backend`: "mujoco", FiniteDifferenceDynamics(system(model_path), noise), or
    "symbolic", symbolic(noise) (a study's CasADi equations, which an edited MJCF cannot change);
    with noise_free, MotorNoise() instead of `noise`. Raises ValueError for a backend the study
    does not offer (None for `system` or `symbolic`) or an MJCF given to the symbolic backend.
    warn_switching: FiniteDifferenceDynamics' (its warning on <muscle> actuators with tausmooth 0
    commanded by their own ctrl); False where the problem will command them by pulses
    (dynamics.pulsed.pulsed_problem, a study file's default)."""
    noise = MotorNoise() if noise_free else noise
    offered = [name for name, maker in zip(BACKENDS, (system, symbolic)) if maker is not None]
    if backend not in offered:
        raise ValueError(f"unknown backend {backend!r} for this study; use one of {offered}")
    if backend == "mujoco":
        return FiniteDifferenceDynamics(system(model_path), noise, warn_switching=warn_switching)
    if model_path is not None:
        raise ValueError("the symbolic backend is the study's own equations: an edited MJCF needs --backend mujoco")
    return symbolic(noise)


def problem(dynamics, xi, m0, P0, T: float, N: int, cost: QuadraticCost, terminal_mean: Mapping[int, float],
            noise_free: bool = False, **fields) -> Problem:
    """Problem 1 with these parts; with noise_free, x0 = m0 exactly (P0 = 0). `fields`: more Problem
    fields (feedback, constraints)."""
    P0 = np.zeros(np.shape(P0)) if noise_free else np.asarray(P0, float)
    return Problem(dynamics=dynamics, xi=xi, m0=np.asarray(m0, float), P0=P0, T=T, N=N, cost=cost,
                   terminal_mean=dict(terminal_mean), **fields)
