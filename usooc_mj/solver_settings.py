"""How a study's problems are solved, apart from what they are: one `SolverSettings` value that a
Study carries whole (`Study.solver`), as a mujoco.MjModel carries its mujoco.MjOption.

None of these settings enters a problem's digest (usooc_mj.fingerprint); the sweep records them
among each α's inputs, so that an α solved otherwise is solved again (usooc_mj.sweep).
"""

from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence

from .solver import GAIN_STARTS, MAX_COPIES, TRANSCRIPTIONS


@dataclass(frozen=True)
class SolverSettings:
    """The settings of every solve of a study's α (usooc_mj.solve_alpha passes them to solver.solve).
    Raises ValueError for a gain_start that solver.solve does not know."""

    # Ipopt options this study's problems need (solver.solve's `ipopt`); recorded as the inputs'
    # "solver_options"
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    # a solve that is not warm-started first solves on this many intervals and starts from that
    # (solver.solve's `coarse_nodes`); None: straight from the study's guess
    coarse_nodes: Optional[int] = None
    # an α that is not warm-started is first solved under the motor noise scaled by each of these
    # factors in turn, each from the one before and with the fallback, and then from the last
    # (`solve_alpha.noise_continuation`); empty: straight from the cold start
    noise_steps: Sequence[float] = ()
    # the variable P is held by in a solve that is not warm-started (solver.solve's `covariance`):
    # "direct", "cholesky", "joint" or "condensed" (no variable: usooc_mj.condensed); a warm-started
    # solve holds P directly, except under "joint" and "condensed", which every solve of the study
    # keeps (`solve_alpha.warm_options`)
    cold_covariance: str = "direct"
    # what to do when an α's solve fails: steps of solver.solve keyword overrides (tol, ipopt,
    # max_iter, hessian, covariance), each started from the step before it (the first from the
    # failed solve's start); the α counts as converged when the last step converges
    # (`solve_alpha.solve_with_fallback`). Empty: a failed solve stays failed.
    fallback: Sequence[Mapping[str, Any]] = ()
    # Ipopt's iteration limit for this study's solves (`sweep.run`'s `max_iter` overrides it);
    # None: 3000
    max_iter: Optional[int] = None
    # where a feedback problem's gains start (solver.solve's `gain_start`): "regulated", "zero", or
    # None, the solver's rule (regulated where the problem bounds a spread)
    gain_start: Optional[str] = None
    # the transcription a run uses unless it names one (`sweep.run`'s transcription): "usooc"
    # (Problem 1's moments), "mixture" (one mean and covariance per value of ξ, solver.solve_mixture)
    # or "ensemble" (the mixture without noise)
    transcription: str = "usooc"
    # the mixture's Gauss–Hermite points per dimension of a Gaussian ξ (1-5), and the most copies it
    # may have (solver.mixture_copies); a discrete ξ has one copy per value of positive probability
    mixture_points: int = 3
    max_copies: int = MAX_COPIES

    def __post_init__(self):
        if self.transcription not in TRANSCRIPTIONS:
            raise ValueError(f"SolverSettings.transcription must be one of {list(TRANSCRIPTIONS)}, "
                             f"got {self.transcription!r}")
        if self.gain_start not in (None, *GAIN_STARTS):
            raise ValueError(f"SolverSettings.gain_start must be one of {list(GAIN_STARTS)} or None, "
                             f"got {self.gain_start!r}")
