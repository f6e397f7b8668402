"""Dynamics backends: what the transcription and the solver may rely on, declared once.

Two backends satisfy `Dynamics`: `mujoco_fd.FiniteDifferenceDynamics` (an MJCF model, derivatives
by finite differences around mj_forward) and `symbolic.SymbolicDynamics` (CasADi expressions, exact
derivatives); `pulsed.PulsedMuscles` wraps the first, its tausmooth-0 muscles commanded by
pulses. The NLP sees a backend through a `NodeModel`: per node, numbers computed outside
CasADi (the parameters) and the CasADi expressions they define (the linearisation, by name).
"""

from types import MappingProxyType
from typing import Any, Mapping, NamedTuple, Optional, Protocol, Sequence, runtime_checkable

import casadi as ca
import numpy as np

# Hessians of the Lagrangian a backend can give Ipopt (solver.solve's `hessian`):
#   "exact"        every second derivative, third derivatives of f included (symbolic backend: the
#                  expressions' own; MuJoCo: the Taylor one plus third differences);
#   "taylor"       the exact Hessian of each node's second-order Taylor model of (f, y): their
#                  curvature exact, that of A, C, G, Cy dropped (taylor.py); indefinite in general;
#   "gauss-newton" positive semidefinite by construction: the cost's curvature as a sum of squares,
#                  its variances through the factors of the covariance (transcription, covariance
#                  "joint"), no constraint curvature (`CollocationNLP`'s residual);
#   "adaptive"     Gauss–Newton from the start, the backend's Newton Hessian (its first of "taylor"
#                  and "exact") once the iterates settle, switched within one solve
#                  (`solver.HessianWeights`);
#   "lbfgs"        none: Ipopt's limited-memory quasi-Newton update.
HESSIANS = ("exact", "taylor", "gauss-newton", "adaptive", "lbfgs")
GAUSS_NEWTON = ("gauss-newton", "adaptive")  # the modes that give Ipopt the Gauss–Newton Hessian


class Linearization(NamedTuple):
    """The linearisation of Eq. 4 at some nodes, by name: NumPy arrays with a leading node axis
    (`Dynamics.derivatives`), or CasADi expressions of one node (`NodeModel.expressions`).

    f (nx) drift · A = ∂f/∂x (nx, nx) · B = ∂f/∂u (nx, nu) · C = ∂f/∂ξ (nx, nxi) · G (nx, nw)
    diffusion · y (ny) outputs · Cy = ∂y/∂x (ny, nx) · Ey = ∂y/∂ξ (ny, nxi), the outputs' direct
    dependence on ξ (a hand's acceleration in a force field) · Dy = ∂y/∂u (ny, nu), their direct
    dependence on the control (what feedback adds to an output's variance: `moments.closed_loop`).
    """

    f: Any
    A: Any
    B: Any
    C: Any
    G: Any
    y: Any
    Cy: Any
    Ey: Any
    Dy: Any


@runtime_checkable
class NodeModel(Protocol):
    """One backend's view of the nodes of a grid, at a fixed ξ.

    `parameters(x, u, second_order)` computes (K, size) numbers at the K nodes' x (K, nx), u (K, nu)
    — with second derivatives only if `second_order`, which every derivative of the NLP needs (its
    covariance defects hold A) and its values do not — and
    `expressions(x, u, p)` gives the Linearization of one node as CasADi SX expressions of its
    symbols x, u and its parameters p (size): exact where the NLP evaluates, and with the first and
    second derivatives in (x, u) that the Hessian mode promises. Where the expressions' second
    derivatives leave out the curvature of the parameters themselves (`third_order`: a Taylor
    model's J = ∂g/∂z is linear in δ, so its third derivatives are missing),
    `third_order_curvature(x, u, W)` gives it for weights W (K, size) on the parameters (the
    Lagrangian's derivative in them): Σ_j W_j ∂²p_j/∂(x, u)², (K, nx + nu, nx + nu).
    `over_spread(x, u, P, lin)` gives the Linearization that the moments of a node whose state is
    N(x, P) take (P CasADi (nx, nx)): `lin` itself where Problem 1's linearisation at the mean is the
    model (Taylor, symbolic), or with rows taken in expectation over P where the mean's value is far
    from it (MuJoCo's muscle switch: `pulsed.PulsedNodeModel`).
    """

    size: int
    third_order: bool

    def parameters(self, x: np.ndarray, u: np.ndarray, second_order: bool) -> np.ndarray: ...

    def expressions(self, x, u, p) -> Linearization: ...

    def third_order_curvature(self, x: np.ndarray, u: np.ndarray, W: np.ndarray) -> np.ndarray: ...

    def over_spread(self, x, u, P, lin: Linearization) -> Linearization: ...


@runtime_checkable
class Dynamics(Protocol):
    """What a backend provides: sizes, names, bounds, f and its derivatives, and node models; and,
    with defaults that a backend class inherits by subclassing this protocol, its effort, Ipopt
    options, replayed commands and fingerprint record (the last four members)."""

    name: str
    tolerance: float          # Ipopt's default tolerance for this backend's derivatives
    hessians: Sequence[str]   # the HESSIANS it supports, the default first
    nx: int
    nu: int
    nxi: int
    nw: int
    ny: int
    ctrl_lo: np.ndarray
    ctrl_hi: np.ndarray
    state_lo: np.ndarray
    state_hi: np.ndarray
    state_names: Sequence[str]
    control_names: Sequence[str]
    noise: Any
    # Ipopt options under which this backend's problems solve better than under the engine's; the
    # solver applies them before a study's own (solver.ipopt_options); none by default
    ipopt_defaults: Mapping[str, Any] = MappingProxyType({})

    def derivatives(self, t, x, u, xi) -> Linearization: ...

    def node_model(self, t_grid, xi, hessian: str, probe) -> NodeModel: ...

    def with_noise_scaled(self, factor: float) -> "Dynamics": ...  # the same model, G → factor·G

    def effort(self, x, u, R):
        """The effort of a node of mean x and controls u, as CasADi: the running cost's control term.
        uᵀRu by default; a backend whose controls are not the commands they cost has its own
        (`pulsed.PulsedMuscles`: the switch between two commands)."""
        return u.T @ R @ u

    def spread_rows(self, x, u, P):
        """Rows (CasADi column) that must be ≥ 0 at a node of mean x, controls u and state covariance P
        for this backend's moments to hold there; none by default (`pulsed.PulsedMuscles`: each
        command kept off the trials' spread of its muscle's activation)."""
        return ca.SX(0, 1)

    def step_commands(self, solution) -> Optional[np.ndarray]:
        """The model's ctrl at every MuJoCo step (steps, nu) that replays the plan `solution`
        (montecarlo.replay_mujoco's `commands`), or None, the default: the plan's own controls,
        linear between nodes (Solution.control), and its feedback if it has any."""
        return None

    def describe(self, t) -> dict:
        """This backend as JSON data on the grid t (s), every number that defines its results (what
        usooc_mj.fingerprint digests). TypeError by default, as for anything the fingerprint
        cannot describe."""
        raise TypeError(f"cannot fingerprint the dynamics {type(self).__name__}")


def check_hessian(dynamics, hessian):
    """The Hessian mode to use: `hessian`, or the backend's default when None. Raises ValueError
    for a mode that is unknown or that this backend cannot give."""
    if hessian is None:
        return dynamics.hessians[0]
    if hessian not in HESSIANS:
        raise ValueError(f"unknown Hessian {hessian!r}; use one of {list(HESSIANS)}")
    if hessian not in dynamics.hessians:
        raise ValueError(f"the {dynamics.name} backend cannot give the {hessian!r} Hessian "
                         f"(it has {list(dynamics.hessians)})")
    return hessian
