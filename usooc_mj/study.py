"""A study as data: what a sweep over α solves, replays, measures and plots (`Study`), its task
variable (`Outcome`), what it sweeps (`Variable`) and its figure's panels (`Panel`); how its
problems are solved is one usooc_mj.solver_settings.SolverSettings beside them (`Study.solver`).

The studies `usooc study NAME` knows by name are in usooc_mj.registry; usooc_mj.resolve finds a
study by name, study file or module.
"""

from dataclasses import dataclass, field
from typing import Callable, Mapping, Optional, Sequence

from .solver_settings import SolverSettings


@dataclass(frozen=True)
class Outcome:
    """The task variable: state `state` at T; success when within `halfwidth` of `target` (no
    success rate when halfwidth is None). `key` names it in the summary (e.g. "theta" gives
    theta_T_mean, theta_T_sd) and `label` on the figure's axes."""

    state: str
    target: float
    halfwidth: Optional[float]
    key: str
    label: str


@dataclass(frozen=True)
class Variable:
    """What a sweep varies: the field of ξ's distribution that each swept value sets (`swept` of
    usooc_mj.problem.Bernoulli, Gaussian, Discrete), with its labels, the values it may take and
    ξ's variance as a function of it (for Panel(x="variance"))."""

    symbol: str
    label: str
    variance_label: str
    allowed: str
    ok: Callable[[float], bool]
    variance: Callable


VARIABLES = {
    "alpha": Variable("α", "disturbance probability α", "uncertainty α(1 − α)", "in [0, 1]",
                      lambda v: 0.0 <= v <= 1.0, lambda a: a * (1 - a)),
    "sd": Variable("σ", "sd σ of ξ", "variance σ² of ξ", "≥ 0", lambda v: v >= 0.0, lambda s: s ** 2),
    "scale": Variable("s", "scale s of ξ's values", "s² (ξ's variance in units of its values')", "≥ 0",
                      lambda v: v >= 0.0, lambda s: s ** 2),
}


def check_values(variable: str, values) -> None:
    """Raise ValueError unless the swept values are a non-empty list of distinct finite numbers that
    `variable` may take."""
    var = VARIABLES[variable]
    values = list(values)
    if not values:
        raise ValueError(f"no {var.symbol} to sweep: give at least one value")
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise ValueError(f"the swept {var.symbol} repeat {repeated}: each value is solved once")
    for v in values:
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) < float("inf") and var.ok(v)):
            raise ValueError(f"the swept {var.symbol} must be finite numbers {var.allowed}, got {v!r}")


@dataclass(frozen=True)
class Panel:
    """A panel of the study figure: record[`key`] against the swept value (x="alpha": α, or the sd
    or scale the study sweeps) or ξ's variance (x="variance": α(1 − α), σ², s²)."""

    key: str
    label: str
    x: str = "alpha"


IMPEDANCE_PANELS = (Panel("mean_stiffness", "mean stiffness (N·m/rad)"),
                    Panel("mean_cocontraction", "mean co-contraction"))


@dataclass(frozen=True)
class Study:
    """Everything a sweep needs.

    problem(alpha, backend, model_path, nodes, noise_free) builds each Problem (noise_free: no motor
    noise and a deterministic x0, as the exact ensemble needs); plant(model_path) gives the
    usooc_mj.plant object that replays commands and measures impedance; backends lists the
    dynamics backends the study offers, the first being the default.
    """

    name: str
    alphas: Sequence[float]
    rollouts: int
    problem: Callable
    plant: Callable
    outcome: Outcome
    nodes: int
    disturbance_onset: float  # s, when ξ starts to act (for captions and figures)
    backends: Sequence[str] = ("mujoco", "symbolic")
    warm_start: bool = False
    panels: Sequence[Panel] = IMPEDANCE_PANELS
    # more figures of the study's own: name (written as <name>.png in the output folder) → function
    # (StudyResults, path) that draws it from the converged α
    figures: Mapping[str, Callable] = field(default_factory=dict)
    # the start of every solve that is not warm-started: function (Problem) → (m (K, nx), u (K, nu)),
    # see solver.initial_guess; by default the engine's constant-command guess
    guess: Optional[Callable] = None
    # more checks of the replay against the prediction: function (plant, Solution, MonteCarlo) → dict,
    # merged into each record's "montecarlo" entry
    replay_check: Optional[Callable] = None
    # how its problems are solved: Ipopt options, coarse and noise-stepped starts, covariance
    # variable, fallback, iteration limit, feedback gains' start (usooc_mj.solver_settings)
    solver: SolverSettings = SolverSettings()
    # the Monte Carlo replay's seed when the command line gives none (`usooc study --seed`)
    seed: int = 0
    # what the sweep's values (`alphas`, records' "alpha") are: a key of VARIABLES, the field of ξ's
    # distribution that `problem` sets from them
    variable: str = "alpha"
    # where the study is declared when it is not a registered one: its study file, or module.py:NAME
    # (`usooc_mj.resolve` sets it; results record it so that `usooc validate` can build the study again)
    source: Optional[str] = None

    def __post_init__(self):
        if self.variable not in VARIABLES:
            raise ValueError(f"Study.variable must be one of {list(VARIABLES)}, got {self.variable!r}")
        if not isinstance(self.solver, SolverSettings):
            raise ValueError(f"Study.solver must be a usooc_mj.solver_settings.SolverSettings, got {self.solver!r}")
