"""Solve a Problem with Ipopt and return a Solution that knows whether it converged."""

import contextlib
import dataclasses
import itertools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import casadi as ca
import numpy as np

from . import gains, interrupt, moments
from .dynamics import GAUSS_NEWTON, check_hessian
from .problem import Gaussian, Problem, StationaryProblem
from .solution import Copies, Solution, resample
from .condensed import check_condensable, transcribe_condensed
from .transcription import COVARIANCES as TRANSCRIBED_COVARIANCES
from .transcription import MIXTURE_REFUSES, noise_free, transcribe, transcribe_mixture, transcribe_stationary

CONVERGED = ("Solve_Succeeded",)
LBFGS_HISTORY = 30  # L-BFGS memory (Ipopt's default is 6): docs/solver.md, "Solver settings"


def initial_guess(problem: Problem, substeps: int = 10, xi=None, path=None, control=None):
    """A start for Ipopt: (m, P, D, u) on the grid, P and D (and m) from the continuous moment
    equations (Eq. 3) integrated by explicit Euler, `substeps` per interval, at ξ = μ (or `xi`).

    Without `path`, m is integrated too, under a constant control 5 % into each bounded ctrlrange (0
    where unbounded): dynamically consistent, only the terminal constraints are violated, which
    Ipopt handles far better than a straight-line guess (docs/solver.md, "Steps, scaling, tolerance
    and starts"). With `path` = (m (K, nx), u (K, nu)) on the grid, the mean and the control are
    that path (linear between nodes) and P, D are integrated along it: for a movement whose
    constant-command guess stays put (the arm), a path that moves gives Ipopt the scale of the
    velocities and of the covariance it will meet. With `control` (K, nu) instead, m is integrated
    under that control (linear between nodes): the system's response to a known plan, such as a
    mixture's copy for a value of ξ its plan had none for.
    """
    dyn, t = problem.dynamics, problem.t
    if control is not None:
        U, M_path = np.asarray(control, float), None
    elif path is None:
        lo, hi = dyn.ctrl_lo, dyn.ctrl_hi
        u = np.zeros(dyn.nu)
        bounded, lower = np.isfinite(lo) & np.isfinite(hi), np.isfinite(lo) & ~np.isfinite(hi)
        u[bounded] = lo[bounded] + 0.05 * (hi[bounded] - lo[bounded])
        u[lower] = lo[lower]
        U, M_path = np.tile(u, (len(t), 1)), None
    else:
        M_path, U = (np.asarray(a, float) for a in path)
        if M_path.shape != (len(t), dyn.nx) or U.shape != (len(t), dyn.nu):
            raise ValueError(f"a guessed path must be m {(len(t), dyn.nx)} and u {(len(t), dyn.nu)} on the grid, "
                             f"got {M_path.shape} and {U.shape}")
    mu, Sigma = (problem.xi.mean if xi is None else np.asarray(xi, float)), problem.xi.cov
    m, P, D = np.array(problem.m0, float), np.array(problem.P0, float), np.zeros((dyn.nx, dyn.nxi))
    out = [(m, P, D)]
    for k in range(len(t) - 1):
        dt = (t[k + 1] - t[k]) / substeps
        for s in range(substeps):
            w = s / substeps
            u = (1 - w) * U[k] + w * U[k + 1]
            if M_path is not None:
                m = (1 - w) * M_path[k] + w * M_path[k + 1]
            lin = dyn.derivatives([t[k] + s * dt], m[None], u[None], mu[None])
            P_dot, D_dot = moments.moment_rates(P, D, lin.A[0], lin.C[0], lin.G[0], Sigma)
            m, P, D = m + dt * lin.f[0], P + dt * np.asarray(P_dot), D + dt * np.asarray(D_dot)
        out.append((m if M_path is None else M_path[k + 1], P, D))
    M, Ps, Ds = (np.array(a) for a in zip(*out))
    return M, Ps, Ds, U


def _variable_scale(tr, w0):
    """Ipopt's variable scales (per row of z, the same at every node) from the magnitude of the start
    w0 — the variables span 1e-5 (covariances) to 1 (angles) — floored at 1e-3 of their group's
    largest, and 1 where a row is all zero. Constraints are not scaled: scaling each defect by its
    variable's scale converged worse (docs/solver.md, "Steps, scaling, tolerance and starts")."""
    n = tr.nlp.n
    Z = w0.reshape(-1, n)
    s = np.ones(n)
    for sl in tr.slices.values():
        mag = np.abs(Z[:, sl]).max(axis=0)
        if mag.any():
            s[sl] = np.where(mag > 0, np.maximum(mag, 1e-3 * mag.max()), 1.0)
    return np.tile(s, tr.nlp.K)


# Ipopt's options for a start that is already near the optimum (a neighbouring α's solution, or the
# same problem on a coarser grid, `_coarse_start`): the barrier from 1e-9, near where the start's own
# solve ended, and a small bound push, so that the first iterates stay where the start is; from 1e-6
# the barrier first pushes the commands at their bounds off them and back, with Ipopt's inertia
# correction at most iterations (docs/solver.md, "Steps, scaling, tolerance and starts")
WARM_START_OPTIONS = {"mu_init": 1e-9, "bound_push": 1e-8, "bound_frac": 1e-8}


class HessianWeights:
    """The weights (a, b) of the Lagrangian's Hessian and of the Gauss–Newton one that Ipopt gets
    (`CollocationNLP.lagrangian_hessian`), by Hessian mode: Newton (1, 0) for "exact" and "taylor",
    Gauss–Newton (0, 1) for "gauss-newton", and for "adaptive" Gauss–Newton until the iterates are
    settled, then Newton for the rest of the solve. Settled: `settle` accepted iterates in a row whose
    constraint violation is at most `violation` (in the constraints' units), or `patience` iterates
    spent under Gauss–Newton. Gauss–Newton, positive semidefinite, steps towards feasibility from
    far away where the Newton Hessian is indefinite; it lacks the constraints' curvature, which
    carries the cost's dependence on the covariance through the moment equations, so it does not
    converge by itself (docs/solver.md, "Solver settings"), and Newton finishes. `switched`: the
    iteration of the switch, or None."""

    def __init__(self, hessian, violation=1e-4, settle=3, patience=100):
        self.adaptive = hessian == "adaptive"
        self.newton = hessian not in GAUSS_NEWTON
        self.violation, self.settle, self.patience = violation, settle, patience
        self.switched, self._calm = None, 0

    def __call__(self):
        return (1.0, 0.0) if self.newton else (0.0, 1.0)

    def observe(self, iteration, violation):
        """Take one accepted iterate's constraint violation into account."""
        if self.adaptive and not self.newton:
            self._calm = self._calm + 1 if violation <= self.violation else 0
            if self._calm >= self.settle or iteration >= self.patience:
                self.newton, self.switched = True, iteration


class BestIterate:
    """The best iterate of a solve: the least infeasible, and of those feasible to within
    `feasible` (in the constraints' units, beside Ipopt's tolerance) the lowest in cost. A solve
    that fails keeps it rather than its last iterate (an iterate of a restoration phase, or of a
    cycle, is often worse than one before it)."""

    def __init__(self, feasible=1e-6):
        self.feasible = feasible
        self.w, self.f, self.violation, self.iteration = None, np.inf, np.inf, None

    def observe(self, iteration, w, f, violation):
        key, best = (max(violation, self.feasible), f), (max(self.violation, self.feasible), self.f)
        if np.isfinite(f) and key < best:
            self.w, self.f, self.violation, self.iteration = np.array(w), f, violation, iteration


def _violation(tr, g):
    """The largest bound of the constraints that g breaks, in their own units (0 when none)."""
    return float(max(np.max(tr.lbg - g, initial=0.0), np.max(g - tr.ubg, initial=0.0)))


@dataclass(frozen=True)
class Monitor:
    """What a solve reports while it runs: `log`, a file that the full Ipopt output of every solve
    (starting solves included) is appended to; on_iteration(iteration, objective, constraint
    violation), called at every iteration Ipopt accepts (the violation: the largest bound of the
    constraints that is broken, in their own units)."""

    log: Optional[Path] = None
    on_iteration: Optional[Callable[[int, float, float], None]] = None


def ipopt_options(dyn, hessian, max_iter, tol, start, verbose, ipopt) -> dict:
    """Ipopt's options for a solve: the engine's (the backend's tolerance, the adaptive barrier, the
    Hessian mode's approximation), updated in turn by the dynamics' own (`Dynamics.ipopt_defaults`:
    none but dynamics.pulsed's), by `ipopt` (a study's own, e.g. the arm's monotone barrier),
    by an explicit `tol` (a fallback step's) and by `start`, the options of the solve's start
    (WARM_START_OPTIONS; None from a cold start: `_start_options`)."""
    options = {"max_iter": max_iter, "tol": dyn.tolerance, "print_level": 5 if verbose else 0, "sb": "yes",
               "mu_strategy": "adaptive",
               "hessian_approximation": "limited-memory" if hessian == "lbfgs" else "exact"}
    if hessian == "lbfgs":
        options["limited_memory_max_history"] = LBFGS_HISTORY
    options.update(dyn.ipopt_defaults)
    options.update(ipopt or {})
    if tol is not None:  # an explicit tolerance (a fallback step's) wins over a study's Ipopt "tol"
        options["tol"] = tol
    options.update(start or {})
    return options


def _run_ipopt(tr, w0, dyn, hessian, max_iter, tol, start, verbose, ipopt, on_iterate=None, monitor=None):
    """Solve the transcription from w0 with `ipopt_options`; returns (w, cost, Ipopt status, iterations, success, seconds,
    stats). A failed solve is not an exception: its last iterate and status come back. Only
    Solve_Succeeded counts as converged (not Solved_To_Acceptable_Level). Raises
    usooc_mj.interrupt.Interrupted when Ctrl-C or SIGTERM stopped it (inside interrupt.catching_stops)."""
    nlp = tr.nlp
    nlp.var_scale = _variable_scale(tr, w0)
    options = ipopt_options(dyn, hessian, max_iter, tol, start, verbose, ipopt)
    interrupt.check()
    monitor = monitor or Monitor()
    weights, best, count = HessianWeights(hessian), BestIterate(), itertools.count()

    def accepted(w, f, g):
        k, violation = next(count), _violation(tr, g)
        weights.observe(k, violation)
        best.observe(k, w, f, violation)
        if on_iterate is not None:
            on_iterate(*tr.unpack(w))
        if monitor.on_iteration is not None:
            monitor.on_iteration(k, f, violation)

    if monitor.log is not None and not verbose:
        options["print_level"] = 5
    solver = nlp.ipopt(options, accepted, weights)
    s = nlp.var_scale
    start = time.perf_counter()
    with (open(monitor.log, "a") if monitor.log is not None and not verbose else contextlib.nullcontext()) as log, \
            (contextlib.redirect_stdout(log) if log is not None else contextlib.nullcontext()):
        result = solver(x0=w0 / s, lbx=tr.lbw / s, ubx=tr.ubw / s, lbg=tr.lbg, ubg=tr.ubg)
    elapsed = time.perf_counter() - start
    interrupt.check()  # a solve stopped by a signal is no answer, converged or not
    stats = solver.stats()
    status = stats.get("return_status", "unknown")
    w, cost = np.array(result["x"]).ravel() * s, float(result["f"])
    converged = status in CONVERGED and bool(stats.get("success"))
    last_violation = _violation(tr, np.array(result["g"]).ravel())
    kept = {"iteration": stats.get("iter_count", -1), "violation": last_violation, "best": False}
    if not converged and best.w is not None and (max(best.violation, best.feasible), best.f) < (
            max(last_violation, best.feasible), cost):
        w, cost = best.w, best.f
        kept = {"iteration": best.iteration, "violation": best.violation, "best": True,
                "last_violation": last_violation}
    callbacks = sum(stats.get(f"t_wall_nlp_{k}", 0.0) for k in ("f", "g", "grad_f", "jac_g", "hess_l"))
    fd, assembly = nlp.timings.parameters, nlp.timings.assembly
    timing = {"finite_differences_s": fd, "assembly_s": assembly,
              "callback_overhead_s": max(callbacks - fd - assembly, 0.0),  # Python, conversions, scaling
              "ipopt_s": max(elapsed - callbacks, 0.0),  # its linear algebra and the rest of Ipopt
              "calls": dict(nlp.timings.calls), "hessian": hessian, "iterate": kept}
    if weights.adaptive:
        timing["newton_from_iteration"] = weights.switched
    return w, cost, status, int(stats.get("iter_count", -1)), converged, elapsed, timing


def _coarse_start(solver, problem, coarse_nodes, warm_start, guess, **options):
    """(coarse solution or None, warm start): without a warm start and with coarse_nodes < N, the
    problem solved by `solver` on coarse_nodes intervals from `guess` resampled onto them, and that
    solution resampled onto the problem's grid as the start (none if the coarse solve failed)."""
    if coarse_nodes is None or warm_start is not None or coarse_nodes >= problem.N:
        return None, warm_start
    coarse_problem = dataclasses.replace(problem, N=int(coarse_nodes))
    coarse_guess = None if guess is None else tuple(resample(problem.t, a, coarse_problem.t) for a in guess)
    coarse = solver(coarse_problem, guess=coarse_guess, **options)
    return coarse, coarse.resampled(problem.t) if coarse.converged else None


def _start_options(warm_start):
    """The Ipopt options of a solve's start: None from a cold start (no `warm_start`), else
    WARM_START_OPTIONS (a neighbour's solution, or the coarse grid's optimum, `_coarse_start`'s)."""
    return None if warm_start is None else WARM_START_OPTIONS


GAIN_STARTS = ("regulated", "zero")  # solve's gain_start: where a feedback problem's gains start


def _open_loop_start(solver, problem, warm_start, gain_start=None, **options):
    """(open-loop solution or None, warm start): for a problem with feedback and no warm start, the
    open-loop problem (no feedback, no chance constraints) solved first by `solver` (`solve`, or
    `solve_mixture`, whose copies then start the feedback problem's) and, if it converged, its
    plan as the start. From the open-loop optimum the closed loop's moments and the gains' gradient
    are those of a plan that works; from a constant-command guess they are not (docs/feedback.md).
    Gains start at K = 0 (the open loop), except for a problem with bounds on standard deviations
    of a state or an output (`gains.bounds_spread`) and gains per node: there K = 0 breaks the bounds,
    and the start has the gains of the least regulation along the plan that keeps them and the
    closed-loop P, D those gains give (`gains.regulated_start`): the six-muscle arm's circle reach
    converges from that start and not from K = 0, the wrist sensing its fingertip, without bounds,
    from K = 0 and not from regulator gains (docs/feedback.md). Gains held at 0 (gain_limit 0) make
    the problem the open-loop one: solved as such. gain_start "regulated" or "zero" overrides the
    rule (the six-muscle arm's study with feedback, which bounds no spread, converges from the
    regulator of its own cost's weights: studies/arm_feedback)."""
    if gain_start not in (None, *GAIN_STARTS):
        raise ValueError(f"gain_start must be one of {list(GAIN_STARTS)} or None, got {gain_start!r}")
    if problem.feedback is None or warm_start is not None or problem.feedback.gain_limit == 0:
        return None, warm_start
    if gain_start == "regulated" and problem.feedback.constant:
        raise ValueError("gain_start='regulated' needs gains per node; this problem's gains are constant")
    open_loop = solver(dataclasses.replace(problem, feedback=None, constraints=()), **options)
    if not open_loop.converged:
        return open_loop, None
    regulate = (gain_start == "regulated" if gain_start is not None
                else not problem.feedback.constant and gains.bounds_spread(problem.constraints))
    if not regulate:
        return open_loop, open_loop
    K, P, D, _ = gains.regulated_start(problem, open_loop)
    return open_loop, dataclasses.replace(open_loop, P=P, D=D, K=K)


def _count_start(name, start, timing, iterations, elapsed):
    """Iterations and seconds with those of `start` (a solve whose solution started this one, or
    None) added; its summary in timing[name]."""
    if start is None:
        return iterations, elapsed
    timing[name] = {"nodes": start.t.size - 1, "iterations": start.iterations,
                    "solve_time_s": start.solve_time_s, "status": start.solver_status}
    return iterations + start.iterations, elapsed + start.solve_time_s


def solve(problem: Problem, *, warm_start: Optional[Solution] = None, guess=None, max_iter: int = 3000,
          tol: Optional[float] = None, hessian: Optional[str] = None, verbose: bool = False, info=None,
          ipopt: Optional[dict] = None, coarse_nodes: Optional[int] = None, covariance: str = "direct",
          on_iterate=None, monitor: Optional[Monitor] = None, gain_start: Optional[str] = None) -> Solution:
    """Transcribe Problem 1 (USOOC moments) and solve it.

    The start is `warm_start` (a Solution of the same grid) if given, else `initial_guess` along
    `guess` = (m (K, nx), u (K, nu)) if given, else `initial_guess` under a constant command.

    tol: Ipopt's tolerance; by default an Ipopt option "tol" in `ipopt` (a study's own,
    `SolverSettings.solver_options`), else the backend's `tolerance` (1e-8 on both).
    hessian: one of `dynamics.HESSIANS`; by default the backend's first ("exact" for the symbolic
    backend, "taylor" for MuJoCo's). A solve that fails or stops at max_iter returns a
    Solution with converged=False and the Ipopt status; it never raises for that. ipopt: Ipopt
    options that override the defaults (WARM_START_OPTIONS override them in turn for a warm start).
    coarse_nodes: without a warm start, first solve the problem on this coarser grid (from `guess`
    resampled onto it) and start from that solution resampled onto the problem's grid; if the
    coarse solve fails, the problem is solved from `guess` as without it. With feedback and without
    a warm start, the open-loop problem is solved first (`_open_loop_start`) and the feedback
    problem from its optimum, its gains from zero or from a regulator (gain_start "regulated" or
    "zero" chooses; None leaves it to the problem's bounds). The returned iterations and solve time
    include those of these starting solves, and stats["coarse"], stats["open_loop"] describe them.
    covariance: the variable that holds P and D, "direct" (vech P, vec D; a covariance wherever
    the defects hold), "cholesky" (P's lower-triangular factor; P a covariance at every iterate) or
    "joint" (the factors of the joint covariance of (x, ξ), positive semidefinite at every
    iterate), `transcription.Transcription`; or "condensed", none: P and D are computed from the means
    and commands, the NLP holds those alone (usooc_mj.condensed: its Hessians are "taylor", the
    default there, and "lbfgs"; no feedback, chance constraints or pulsed muscles).
    on_iterate(m, P, D, u): called with every iterate Ipopt accepts on the problem's grid. monitor:
    where the Ipopt log goes and who hears of each iteration (`Monitor`; the starting solves too).
    """
    dyn = problem.dynamics
    hessian = check_hessian(dyn, "taylor" if hessian is None and covariance == "condensed" else hessian)
    if covariance == "condensed":
        check_condensable(problem)
    open_loop, warm_start = _open_loop_start(solve, problem, warm_start, gain_start, guess=guess, max_iter=max_iter,
                                             tol=tol, hessian=hessian, verbose=verbose, info=info, ipopt=ipopt,
                                             coarse_nodes=coarse_nodes, covariance=covariance, monitor=monitor)
    coarse, warm_start = _coarse_start(solve, problem, coarse_nodes, warm_start, guess, max_iter=max_iter, tol=tol,
                                       hessian=hessian, verbose=verbose, info=info, ipopt=ipopt,
                                       covariance=covariance, monitor=monitor)
    m, P, D, u = ((warm_start.m, warm_start.P, warm_start.D, warm_start.u) if warm_start is not None
                  else initial_guess(problem, path=guess))
    K = _start_gains(problem, warm_start)
    tr = (transcribe_condensed(problem, hessian, probe=(m, u)) if covariance == "condensed"
          else transcribe(problem, hessian, probe=(m, u), covariance=covariance))
    w, cost, status, iterations, converged, elapsed, timing = _run_ipopt(
        tr, tr.pack(m, P, D, u, K, lift=warm_start is None), dyn, hessian, max_iter, tol,
        _start_options(warm_start), verbose, ipopt, on_iterate, monitor)
    iterations, elapsed = _count_start("coarse", coarse, timing, iterations, elapsed)
    iterations, elapsed = _count_start("open_loop", open_loop, timing, iterations, elapsed)
    m, P, D, u = tr.unpack(w)
    return Solution(
        t=problem.t, m=m, P=P, D=D, u=u, cost=cost, converged=converged, solver_status=status,
        iterations=iterations, solve_time_s=elapsed, backend=dyn.name, state_names=list(dyn.state_names),
        control_names=list(dyn.control_names), info=dict(info or {}, transcription="usooc"), stats=timing,
        K=tr.gains(w))


def _start_gains(problem, warm_start):
    """The feedback gains to start from: the warm start's when it has gains of the problem's shape,
    else zero (the open-loop plan, where the closed loop's moments start); None without feedback."""
    fb = problem.feedback
    if fb is None:
        return None
    shape = (problem.N + 1,) + fb.gain_shape(problem.dynamics.nu)
    if warm_start is not None and warm_start.K is not None and np.shape(warm_start.K) == shape:
        return warm_start.K
    return np.zeros(shape)


# What a solve of Problem 1 holds P and D by (solve's `covariance`): a node variable of the direct NLP
# (`transcription.COVARIANCES`), or none, the moments computed from the means and commands
# (usooc_mj.condensed)
COVARIANCES = (*TRANSCRIBED_COVARIANCES, "condensed")

# The transcriptions of Problem 1 a study can be solved by (solve_alpha.TRANSCRIPTIONS: their solvers)
TRANSCRIPTIONS = ("usooc", "mixture", "ensemble")

# The most copies a mixture may have (solve_mixture's max_copies): each copy costs a Problem 1's
# finite differences, so 27 (3 Gauss–Hermite points in 3 dimensions) is already a slow solve
MAX_COPIES = 27


def mixture_copies(problem: Problem, points: int = 3, max_copies: int = MAX_COPIES):
    """(values (s, nxi), weights (s,)): the copies of the mixture of `problem` (`transcribe_mixture`).
    Raises ValueError, naming the cause, for a problem with chance constraints or sd bounds, a ξ
    without a quadrature, a Gauss–Hermite rule of fewer than 1 or more than 5 points, or more copies
    than max_copies."""
    if problem.constraints:
        raise ValueError(MIXTURE_REFUSES)
    if not hasattr(problem.xi, "quadrature"):
        raise ValueError(f"the mixture takes a Bernoulli, discrete or Gaussian ξ, not {type(problem.xi).__name__}")
    if not (isinstance(points, (int, np.integer)) and 1 <= points <= 5):
        raise ValueError(f"the mixture's Gauss–Hermite rule takes 1 to 5 points per dimension of ξ, got {points!r}")
    xi, w = problem.xi.quadrature(points)
    if len(xi) > max_copies:
        raise ValueError(f"this ξ needs {len(xi)} copies in the mixture, more than max_copies = {max_copies}"
                         + (f" ({points} Gauss–Hermite points in each of its {xi.shape[1]} dimensions)"
                            if isinstance(problem.xi, Gaussian) else ""))
    return xi, w


def solve_mixture(problem: Problem, *, warm_start: Optional[Solution] = None, guess=None, max_iter: int = 3000,
                  tol: Optional[float] = None, hessian: Optional[str] = None, verbose: bool = False, info=None,
                  ipopt: Optional[dict] = None, coarse_nodes: Optional[int] = None, covariance: str = "direct",
                  monitor: Optional[Monitor] = None, points: int = 3, max_copies: int = MAX_COPIES,
                  transcription: str = "mixture", gain_start: Optional[str] = None) -> Solution:
    """Solve the mixture transcription (`transcription.transcribe_mixture`): one mean and covariance
    per value ξ_j of ξ (`mixture_copies`: its support, or `points` Gauss–Hermite nodes per dimension).

    The Solution's m, P, D are the mixture's (`moments.mixture_moments`) and `copies` holds each
    copy's ξ_j, weight, m_j and P_j. The start is `warm_start` (a Solution of the same grid) if
    given (`_copies_from`): a mixture's copies, or the conditional moments of Problem 1's solution,
    m + D Σ⁺ (ξ_j − μ) and P − D Σ⁺ Dᵀ under this problem's ξ (`moments.conditional_means`,
    `conditional_covariance`). Else each copy starts from `initial_guess` at ξ_j
    along `guess` = (m, u), as in `solve`, with P_j its conditional covariance. tol, hessian, ipopt,
    coarse_nodes, covariance, monitor: as in `solve`. transcription: the name the Solution records.
    With the problem's feedback the copies share its gains (`transcription.copies_closed_loop`).
    Without a warm start, the open-loop mixture is solved first and the gains start from zero along
    it (`_open_loop_start`: at K = 0 its copies are the closed loop's); with gain_start "regulated"
    Problem 1 with feedback is solved first instead (`solve`, which starts its gains from the
    regulator with moments that hold its defects), and the copies start from its conditional
    moments and its gains: the regulator's gains on the open-loop mixture's copies, whose moments
    are not the closed loop's, start far from the defects (docs/mixture.md, "Feedback"). A warm
    start's gains are kept where they have the problem's shape. Raises ValueError for what
    `mixture_copies` refuses, before anything is solved.
    """
    dyn = problem.dynamics
    hessian = check_hessian(dyn, hessian)
    xi, _ = mixture_copies(problem, points, max_copies)
    options = dict(max_iter=max_iter, tol=tol, hessian=hessian, verbose=verbose, info=info, ipopt=ipopt,
                   covariance=covariance, monitor=monitor, points=points, max_copies=max_copies,
                   transcription=transcription)
    if problem.feedback is not None and warm_start is None and gain_start == "regulated":
        first_name = "problem_1"
        first = solve(problem, guess=guess, coarse_nodes=coarse_nodes, gain_start=gain_start,
                      **{k: v for k, v in options.items() if k not in ("points", "max_copies", "transcription")})
        warm_start = first if first.converged else None
    else:
        first_name = "open_loop"
        first, warm_start = _open_loop_start(solve_mixture, problem, warm_start, gain_start, guess=guess,
                                             coarse_nodes=coarse_nodes, **options)
    coarse, warm_start = _coarse_start(solve_mixture, problem, coarse_nodes, warm_start, guess,
                                       gain_start=gain_start, **options)
    Sigma, mu = problem.xi.cov, problem.xi.mean
    if warm_start is not None:
        M, P = _copies_from(warm_start, problem, xi)
        u = warm_start.u
    else:
        starts = [initial_guess(problem, xi=xj, path=guess) for xj in xi]
        M, u = np.stack([s[0] for s in starts]), starts[0][3]
        P = np.stack([moments.conditional_covariance(s[1], s[2], Sigma) for s in starts])
    tr = transcribe_mixture(problem, hessian, probe=(M, u), covariance=covariance, points=points)
    w, cost, status, iterations, converged, elapsed, timing = _run_ipopt(
        tr, tr.pack(M, P, u, _start_gains(problem, warm_start), lift=warm_start is None), dyn, hessian, max_iter, tol,
        _start_options(warm_start), verbose, ipopt, monitor=monitor)
    iterations, elapsed = _count_start("coarse", coarse, timing, iterations, elapsed)
    iterations, elapsed = _count_start(first_name, first, timing, iterations, elapsed)
    M, P_j, u = tr.unpack(w)
    m, P, D = moments.mixture_moments(tr.w, tr.xi, mu, M, P_j)
    return Solution(
        t=problem.t, m=m, P=P, D=D, u=u, cost=cost, converged=converged, solver_status=status,
        iterations=iterations, solve_time_s=elapsed, backend=dyn.name, state_names=list(dyn.state_names),
        control_names=list(dyn.control_names), info=dict(info or {}, transcription=transcription), stats=timing,
        copies=Copies(xi=tr.xi, weights=tr.w, m=M, P=P_j), K=tr.gains(w))


def _copies_from(start: Solution, problem: Problem, xi):
    """(M (s, K, nx), P (s, K, nx, nx)): the copies for the values xi (s, nxi) from a solution of the
    same grid. A mixture's (`Solution.copies`): its copy of each value, and for a value it had none
    of (a neighbouring α = 0 has no copy for ξ = 1) the response to its plan, `initial_guess` under
    its u at that value. Problem 1's: the conditional moments of its m, P, D (`solve_mixture`)."""
    Sigma, mu = problem.xi.cov, problem.xi.mean
    if start.copies is None:
        M = moments.conditional_means(start.m, start.D, Sigma, mu, xi)
        return M, np.repeat(moments.conditional_covariance(start.P, start.D, Sigma)[None], len(xi), axis=0)
    M, P = [], []
    for value in xi:
        same = [i for i, v in enumerate(start.copies.xi) if np.allclose(v, value)]
        if same:
            M.append(start.copies.m[same[0]])
            P.append(start.copies.P[same[0]])
        else:
            m, P_xi, D_xi, _ = initial_guess(problem, xi=value, control=start.u)
            M.append(m)
            P.append(moments.conditional_covariance(P_xi, D_xi, Sigma))
    return np.stack(M), np.stack(P)


def solve_ensemble(problem: Problem, *, warm_start: Optional[Solution] = None, guess=None, max_iter: int = 3000,
                   tol: Optional[float] = None, hessian: Optional[str] = None, verbose: bool = False,
                   info=None, ipopt: Optional[dict] = None, coarse_nodes: Optional[int] = None,
                   monitor: Optional[Monitor] = None) -> Solution:
    """Solve the exact ensemble (the Remark after Problem 3): for G ≡ 0, a deterministic x0 and a
    discrete ξ the expected cost is exactly Σ_j w_j J(x_j), x_j the system driven by the common u(t)
    with ξ = ξ_j: the mixture (`solve_mixture`) whose copies have no covariance, P_j ≡ 0. The
    Solution's moments are the ensemble's exact ones, m = Σ w_j x_j, P = Σ w_j (x_j − m)(x_j − m)ᵀ,
    D = Σ w_j (x_j − m)(ξ_j − μ)ᵀ. Raises ValueError for noise, a random x0 or a Gaussian ξ."""
    if not noise_free(problem.dynamics):
        raise ValueError(f"the exact ensemble needs G ≡ 0, but the dynamics have noise {problem.dynamics.noise}")
    if np.any(np.asarray(problem.P0) != 0):
        raise ValueError("the exact ensemble needs a deterministic initial state (P0 = 0)")
    if isinstance(problem.xi, Gaussian):
        raise ValueError("a Gaussian ξ has no finite support: the exact ensemble needs a discrete ξ "
                         "(Bernoulli or Discrete); the mixture takes it by Gauss–Hermite copies")
    return solve_mixture(problem, warm_start=warm_start, guess=guess, max_iter=max_iter, tol=tol, hessian=hessian,
                         verbose=verbose, info=info, ipopt=ipopt, coarse_nodes=coarse_nodes, monitor=monitor,
                         transcription="ensemble")


def stationary_covariance(problem: StationaryProblem, x, u, K=None):
    """P (nx, nx) solving Ā P + P Āᵀ + Ḡ Ḡᵀ = 0 at (x, u) under gains K (nu, ns) (none: open loop),
    by the Kronecker form (I ⊗ Ā + Ā ⊗ I) vec P = −vec(Ḡ Ḡᵀ); None when Ā is not stable (then no
    covariance solves it)."""
    dyn, fb = problem.dynamics, problem.feedback
    lin = dyn.derivatives(np.array([problem.time]), np.asarray(x, float)[None], np.asarray(u, float)[None],
                          np.zeros((1, dyn.nxi)))
    A, G = lin.A[0], lin.G[0]
    if fb is not None and K is not None:
        S = np.vstack([np.eye(dyn.nx)[list(fb.states)], lin.Cy[0][list(fb.outputs)]])
        Es = np.zeros((fb.ns, dyn.nxi))
        A, _, G = (np.array(ca.DM(M)) for M in moments.closed_loop(A, lin.B[0], lin.C[0], G, S, Es, np.asarray(K),
                                                                     moments.lower_factor(fb.Sigma_s)))
    if np.max(np.linalg.eigvals(A).real) >= 0:
        return None
    n = dyn.nx
    vec_P = np.linalg.solve(np.kron(np.eye(n), A) + np.kron(A, np.eye(n)), -(G @ G.T).ravel(order="F"))
    P = vec_P.reshape(n, n, order="F")
    return 0.5 * (P + P.T)


def solve_stationary(problem: StationaryProblem, *, guess, K0=None, P0=None, max_iter: int = 3000,
                     tol: Optional[float] = None, hessian: Optional[str] = None, verbose: bool = False,
                     info=None, ipopt: Optional[dict] = None) -> Solution:
    """Solve a StationaryProblem (`transcription.transcribe_stationary`).

    guess: (x̄ (nx,), u_ff (nu,)) to start from (its `fixed` entries are replaced by their values);
    K0 (nu, ns): the gains to start from (zero by default); P0 (nx, nx): the covariance to start
    from (by default the Lyapunov equation's solution at the start, `stationary_covariance`, or
    1e-4·I where the start's closed loop is not stable). Returns a Solution on the one-point grid t = [problem.time]: m (1, nx),
    P (1, nx, nx), D (1, nx, 0), u (1, nu), K (1, nu, ns) or None, cost the expected effort per unit
    time; converged=False with Ipopt's status when it fails (never an exception for that).
    """
    dyn, fb = problem.dynamics, problem.feedback
    hessian = check_hessian(dyn, hessian)
    x, u = (np.array(a, float) for a in guess)
    if x.shape != (dyn.nx,) or u.shape != (dyn.nu,):
        raise ValueError(f"the guess must be x̄ ({dyn.nx},) and u_ff ({dyn.nu},), got {x.shape} and {u.shape}")
    for i, value in problem.fixed.items():
        x[i] = value
    m, U = np.tile(x, (2, 1)), np.tile(u, (2, 1))
    K = None
    if fb is not None:
        K = np.zeros(fb.gain_shape(dyn.nu)) if K0 is None else np.asarray(K0, float)
        if K.shape != fb.gain_shape(dyn.nu):
            raise ValueError(f"K0 must be {fb.gain_shape(dyn.nu)} for {dyn.nu} controls and {fb.ns} sensed signals, "
                             f"got {K.shape}")
    if P0 is None:
        P0 = stationary_covariance(problem, x, u, K)
        P0 = 1e-4 * np.eye(dyn.nx) if P0 is None else P0
    P = np.tile(np.asarray(P0, float), (2, 1, 1))
    K = None if K is None else np.tile(K, (2, 1, 1))
    tr = transcribe_stationary(problem, hessian, probe=(m, U))
    w, cost, status, iterations, converged, elapsed, timing = _run_ipopt(
        tr, tr.pack(m, P, np.zeros((2, dyn.nx, 0)), U, K), dyn, hessian, max_iter, tol, None, verbose, ipopt)
    m, P, D, U = tr.unpack(w)
    K = tr.gains(w)
    return Solution(
        t=np.array([problem.time]), m=m[:1], P=P[:1], D=np.zeros((1, dyn.nx, 0)), u=U[:1], cost=cost,
        converged=converged, solver_status=status, iterations=iterations, solve_time_s=elapsed, backend=dyn.name,
        state_names=list(dyn.state_names), control_names=list(dyn.control_names),
        info=dict(info or {}, transcription="stationary"), stats=timing, K=None if K is None else K[:1])
