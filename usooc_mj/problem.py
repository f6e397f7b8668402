"""A USOOC problem as plain data: dynamics, random parameter ξ, noise (in the dynamics), cost,
boundary conditions and the time grid."""

from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Optional, Sequence

import numpy as np

from .feedback import Feedback


@dataclass(frozen=True)
class Bernoulli:
    """ξ ~ Bernoulli(α): ξ = 1 with probability α, else 0. μ = α, Σ = α(1 − α) (Eq. 9 text)."""

    alpha: float
    swept: ClassVar[str] = "alpha"  # the field a sweep varies (left out of a problem's fingerprint)

    def __post_init__(self):
        a = self.alpha
        if not (isinstance(a, (int, float, np.floating)) and np.isfinite(a) and 0.0 <= a <= 1.0):
            raise ValueError(f"the disturbance probability α must lie in [0, 1], got {a!r}")

    @property
    def mean(self):
        """μ, shape (1,)."""
        return np.array([float(self.alpha)])

    @property
    def cov(self):
        """Σ, shape (1, 1)."""
        return np.array([[self.alpha * (1.0 - self.alpha)]])

    @property
    def support(self):
        """The values ξ takes, (2, 1), and their probabilities `weights`, (2,)."""
        return np.array([[0.0], [1.0]])

    @property
    def weights(self):
        return np.array([1.0 - self.alpha, float(self.alpha)])

    def sample(self, rng: np.random.Generator, n: int):
        """n draws of ξ, shape (n, 1)."""
        return (rng.random((n, 1)) < self.alpha).astype(float)

    def quadrature(self, points: int = 3):
        """(values (s, 1), weights (s,)): the mixture's copies (`transcription.transcribe_mixture`),
        the values of positive probability; `points` is for a Gaussian ξ and is not used."""
        return _positive(self.support, self.weights)


def _finite_array(name, value, ndim):
    a = np.asarray(value, float)
    if a.ndim != ndim or a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a non-empty finite {ndim}-D array, got {value!r}")
    return a


@dataclass(frozen=True)
class Gaussian:
    """ξ ~ N(μ, Σ) with Σ = sd²·shape: μ = `mu` (n,), `shape` (n, n) symmetric positive
    semidefinite (the identity by default), `sd` ≥ 0 the scale a sweep varies. On a model linear in
    (x, ξ) with state-independent noise, Problem 1's moments are exact for it as for a Bernoulli ξ.
    It has no finite support, so the exact ensemble does not take it."""

    sd: float
    mu: Any = (0.0,)
    shape: Any = None
    swept: ClassVar[str] = "sd"

    def __post_init__(self):
        if not (isinstance(self.sd, (int, float, np.floating)) and np.isfinite(self.sd) and self.sd >= 0):
            raise ValueError(f"the sd of a Gaussian ξ must be a finite number ≥ 0, got {self.sd!r}")
        n = len(_finite_array("Gaussian.mu", self.mu, 1))
        if self.shape is not None:
            S = _finite_array("Gaussian.shape", self.shape, 2)
            if S.shape != (n, n) or not np.allclose(S, S.T) or np.linalg.eigvalsh(S).min() < -1e-12 * max(1.0, abs(S).max()):
                raise ValueError(f"Gaussian.shape must be a symmetric positive semidefinite {n}×{n} matrix, got {self.shape!r}")

    @property
    def mean(self):
        """μ, shape (n,)."""
        return np.asarray(self.mu, float)

    @property
    def cov(self):
        """Σ = sd²·shape, (n, n)."""
        n = len(self.mean)
        return self.sd ** 2 * (np.eye(n) if self.shape is None else np.asarray(self.shape, float))

    @property
    def support(self):
        raise ValueError("a Gaussian ξ has no finite support: the exact ensemble needs a discrete ξ "
                         "(Bernoulli or Discrete)")

    weights = support

    def sample(self, rng: np.random.Generator, n: int):
        """n draws of ξ, shape (n, len(μ)): μ + sd·L z with L Lᵀ = shape, z standard normal."""
        return self.mean + rng.standard_normal((n, len(self.mean))) @ self._root().T

    def _root(self):
        """R (n, n) with R Rᵀ = Σ: sd·V √Λ from shape = V Λ Vᵀ."""
        w, V = np.linalg.eigh(np.eye(len(self.mean)) if self.shape is None else np.asarray(self.shape, float))
        return self.sd * V * np.sqrt(np.clip(w, 0, None))

    def quadrature(self, points: int = 3):
        """(values (s, n), weights (s,)): the Gauss–Hermite rule of `points` nodes per dimension, its
        tensor product over ξ's n dimensions mapped through μ + L z (L Lᵀ = Σ), exact for E[g(ξ)] with
        g a polynomial of degree ≤ 2·points − 1 in each component. Nodes that coincide (Σ singular,
        sd = 0) are merged, their weights added."""
        if not (isinstance(points, (int, np.integer)) and points >= 1):
            raise ValueError(f"the Gauss–Hermite rule needs a whole number of points ≥ 1, got {points!r}")
        z, w = np.polynomial.hermite_e.hermegauss(points)  # probabilists' rule: weight exp(−z²/2)
        w = w / w.sum()
        n = len(self.mean)
        grid = np.stack(np.meshgrid(*[z] * n, indexing="ij"), axis=-1).reshape(-1, n)
        weights = np.prod(np.stack(np.meshgrid(*[w] * n, indexing="ij"), axis=-1).reshape(-1, n), axis=1)
        return _positive(self.mean + grid @ self._root().T, weights)


@dataclass(frozen=True)
class Discrete:
    """ξ = scale·values[j] with probability probabilities[j]: `values` (k, n), `probabilities` (k,)
    ≥ 0 summing to 1, `scale` ≥ 0 the factor a sweep varies. The exact ensemble takes it (one copy of
    the system per value)."""

    scale: float
    values: Any
    probabilities: Any
    swept: ClassVar[str] = "scale"

    def __post_init__(self):
        if not (isinstance(self.scale, (int, float, np.floating)) and np.isfinite(self.scale) and self.scale >= 0):
            raise ValueError(f"the scale of a discrete ξ must be a finite number ≥ 0, got {self.scale!r}")
        v = _finite_array("Discrete.values", self.values, 2)
        p = _finite_array("Discrete.probabilities", self.probabilities, 1)
        if len(p) != len(v) or np.any(p < 0) or abs(p.sum() - 1) > 1e-9:
            raise ValueError(f"Discrete.probabilities must be {len(v)} numbers ≥ 0 summing to 1, got {self.probabilities!r}")

    @property
    def support(self):
        """The values ξ takes, (k, n)."""
        return self.scale * np.asarray(self.values, float)

    @property
    def weights(self):
        """Their probabilities, (k,)."""
        return np.asarray(self.probabilities, float)

    @property
    def mean(self):
        return self.weights @ self.support

    @property
    def cov(self):
        d = self.support - self.mean
        return np.einsum("j,ja,jb->ab", self.weights, d, d)

    def sample(self, rng: np.random.Generator, n: int):
        """n draws of ξ, shape (n, n_ξ)."""
        return self.support[rng.choice(len(self.weights), size=n, p=self.weights)]

    def quadrature(self, points: int = 3):
        """(values (s, n), weights (s,)): the values of positive probability, equal ones merged
        (`Bernoulli.quadrature`)."""
        return _positive(self.support, self.weights)


def _positive(values, weights):
    """(values (s, n), weights (s,)) without the values of weight 0, equal values merged into one
    whose weight is their sum, in the order of their first appearance."""
    values, weights = np.asarray(values, float), np.asarray(weights, float)
    out_v, out_w = [], []
    for v, w in zip(values, weights):
        if w <= 0:
            continue
        same = [i for i, u in enumerate(out_v) if np.array_equal(u, v)]
        if same:
            out_w[same[0]] += w
        else:
            out_v.append(v)
            out_w.append(w)
    return np.array(out_v).reshape(len(out_v), values.shape[1]), np.array(out_w)


# the distributions of ξ, by the name a study file gives them
DISTRIBUTIONS = {"bernoulli": Bernoulli, "gaussian": Gaussian, "discrete": Discrete}


@dataclass(frozen=True)
class QuadraticCost:
    """J = E[(x_T − r)ᵀ Qf (x_T − r) + ∫ uᵀ R u + xᵀ Q x + (y − ry)ᵀ Wy (y − ry) dt] (Eq. 6 with a
    target r, and outputs y(x, u) of the dynamics such as a hand's acceleration), written in m and P
    as in Eq. 7; for the outputs, to first order: (y(m, μ) − ry)ᵀ Wy (y(m, μ) − ry) + tr(Wy V),
    V = [Cy Ey] [[P, D], [Dᵀ, Σ]] [Cy Ey]ᵀ the outputs' covariance over (x, ξ), Cy = ∂y/∂x,
    Ey = ∂y/∂ξ. Matrices as nested lists or arrays; Q and Wy default to zero."""

    R: Any
    Qf: Any
    r: Any
    Q: Any = None
    Wy: Any = None
    ry: Any = None


@dataclass(frozen=True)
class Problem:
    """Problem 1 of Berret et al. (2024) on a fixed grid of N trapezoidal intervals over [0, T] s.

    `terminal_mean` maps state indices to the value their mean must take at T. The dynamics object
    (a backend from usooc_mj.dynamics) carries f, its derivatives and the noise G. `feedback`: the
    control law u = u_ff + K (s(x) − s(m) + w_s) whose gains are solved for beside u_ff (None: open
    loop, Problem 1 itself); `constraints`: chance constraints and sd bounds (usooc_mj.feedback).
    """

    dynamics: Any
    xi: Any  # Bernoulli, Gaussian or Discrete, with ξ's size the dynamics' nxi
    m0: Any
    P0: Any
    T: float
    N: int
    cost: QuadraticCost
    terminal_mean: Mapping[int, float] = field(default_factory=dict)
    feedback: Optional[Feedback] = None
    constraints: Sequence = ()

    def __post_init__(self):
        nx = self.dynamics.nx
        if np.shape(self.m0) != (nx,):
            raise ValueError(f"m0 must have the state's size {nx}, got shape {np.shape(self.m0)}")
        if np.shape(self.P0) != (nx, nx):
            raise ValueError(f"P0 must be {nx}×{nx}, got shape {np.shape(self.P0)}")
        if not (self.T > 0 and int(self.N) == self.N and self.N >= 1):
            raise ValueError(f"need T > 0 and an integer N ≥ 1, got T={self.T!r}, N={self.N!r}")
        dyn = self.dynamics
        if dyn.nxi and len(self.xi.mean) != dyn.nxi:  # dynamics without ξ (nxi = 0) take none of it
            raise ValueError(f"ξ has {len(self.xi.mean)} components but the dynamics take {dyn.nxi}")
        if self.feedback is not None:
            if not isinstance(self.feedback, Feedback):
                raise ValueError(f"Problem.feedback must be a usooc_mj.feedback.Feedback, got {type(self.feedback).__name__}")
            self.feedback.check(nx, dyn.ny)
        for c in self.constraints:
            c.check(nx, dyn.ny, dyn.nu)

    @property
    def t(self):
        """The N + 1 grid times, s."""
        return np.linspace(0.0, self.T, self.N + 1)


@dataclass(frozen=True)
class StationaryProblem:
    """An operating point held under noise, with no time grid (Van Wouwe et al. 2022, standing
    balance: "the mean state derivatives to be zero … and the state covariance derivatives to be
    zero: Ṗ = 0"): find x̄, u_ff and constant gains K with

        f(x̄, u_ff) = 0,   Ā P + P Āᵀ + Ḡ Ḡᵀ = 0   (Ā, Ḡ of the closed loop, `moments.closed_loop`),

    P a covariance (which, with Ḡ Ḡᵀ ≻ 0, makes Ā stable), minimising the expected effort per unit
    time u_ffᵀ R u_ff + tr(R K (S P Sᵀ + Σ_s) Kᵀ) (+ tr(Q P) + x̄ᵀ Q x̄ when Q is given), subject to
    `constraints` (chance constraints at the point). `fixed` maps state indices to the value x̄
    takes there (an upright posture); the others are free. `time`: the t at which a time-varying
    model is evaluated. There is no random parameter ξ (the model's disturbances act at ξ = 0).
    """

    dynamics: Any
    R: Any
    fixed: Mapping[int, float] = field(default_factory=dict)
    feedback: Optional[Feedback] = None
    Q: Any = None
    constraints: Sequence = ()
    time: float = 0.0

    def __post_init__(self):
        dyn = self.dynamics
        if np.shape(self.R) != (dyn.nu, dyn.nu):
            raise ValueError(f"R must be {dyn.nu}×{dyn.nu}, got shape {np.shape(self.R)}")
        bad = [i for i in self.fixed if not (isinstance(i, (int, np.integer)) and 0 <= i < dyn.nx)]
        if bad:
            raise ValueError(f"StationaryProblem.fixed names states {bad} the dynamics' {dyn.nx} states do not have")
        if self.feedback is not None:
            if not self.feedback.constant:
                raise ValueError("a stationary problem has one gain matrix: give Feedback(constant=True)")
            self.feedback.check(dyn.nx, dyn.ny)
        for c in self.constraints:
            c.check(dyn.nx, dyn.ny, dyn.nu)

    def as_problem(self) -> Problem:
        """The same costs and constraints as a Problem on two coincident nodes (T = 1 s, N = 1), the
        form in which the transcription's cost and constraint terms are written: its running cost
        integrates to the effort per unit time."""
        nx = self.dynamics.nx
        cost = QuadraticCost(R=self.R, Qf=np.zeros((nx, nx)), r=np.zeros(nx), Q=self.Q)
        return Problem(self.dynamics, Bernoulli(0.0), m0=np.zeros(nx), P0=np.zeros((nx, nx)), T=1.0, N=1,
                       cost=cost, feedback=self.feedback, constraints=self.constraints)
