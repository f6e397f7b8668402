"""The Hessian modes besides the Newton ones (README, "Solver settings"): "adaptive" switches from
the Gauss–Newton Hessian to the Newton one inside a solve, and reaches the Newton solve's optimum; a
solve that fails keeps its best iterate, not its last."""

import dataclasses

import numpy as np
import pytest

from usooc_mj.solver import BestIterate, HessianWeights, Monitor, solve
from usooc_mj.studyfile import load, read


def test_adaptive_weights_switch_once_the_iterates_are_feasible():
    weights = HessianWeights("adaptive", violation=1e-4, settle=3, patience=100)
    seen = []
    for k, violation in enumerate([1.0, 1e-5, 1e-5, 1e-2, 1e-5, 1e-5, 1e-5, 1.0]):
        weights.observe(k, violation)
        seen.append(weights())
    # Gauss–Newton (0, 1) until three feasible iterates in a row (k = 4, 5, 6), Newton after
    assert seen == [(0.0, 1.0)] * 6 + [(1.0, 0.0)] * 2 and weights.switched == 6
    patient = HessianWeights("adaptive", patience=5)
    for k in range(7):
        patient.observe(k, 1.0)
    assert patient.switched == 5 and patient() == (1.0, 0.0)
    assert HessianWeights("gauss-newton")() == (0.0, 1.0) and HessianWeights("taylor")() == (1.0, 0.0)


def test_best_iterate_is_the_least_infeasible_then_the_cheapest():
    best = BestIterate(feasible=1e-6)
    for k, (f, violation) in enumerate([(5.0, 1e-1), (9.0, 1e-3), (3.0, 1e-2), (7.0, 1e-8), (6.0, 1e-7), (1.0, 1e-5)]):
        best.observe(k, np.array([float(k)]), f, violation)
    assert best.iteration == 4 and best.f == 6.0  # feasible to 1e-6: 7.0 and 6.0; the cheaper of them


def test_a_failed_solve_returns_its_best_iterate():
    """MyoSuite's elbow at N = 10, its muscles commanded by their own ctrl, stopped after 40
    iterations: its last iterate is more infeasible than one before it (the solve wanders across the
    muscles' switch), and that earlier one comes back."""
    pytest.importorskip("myo_sim")
    spec = dataclasses.replace(read("studies/myo_elbow.toml"), muscle_commands="written")
    problem = spec.problem(0.0, "mujoco", None, 10, False)
    seen, commands = [], []
    sol = solve(problem, max_iter=40, monitor=Monitor(on_iteration=lambda k, f, v: seen.append((max(v, 1e-6), f))),
                on_iterate=lambda m, P, D, u: commands.append(u))
    assert not sol.converged
    kept = sol.stats["iterate"]
    assert kept["best"] and kept["last_violation"] > kept["violation"]  # the case this is about
    best = min(range(len(seen)), key=seen.__getitem__)
    assert (max(kept["violation"], 1e-6), sol.cost) == seen[best]
    np.testing.assert_array_equal(sol.u, commands[best])


def test_adaptive_reaches_the_newton_optimum_after_switching():
    study = load("studies/slider.toml")
    problem = study.problem(0.5, "mujoco", None, study.nodes, False)
    newton = solve(problem)
    adaptive = solve(problem, hessian="adaptive", covariance="joint")
    assert newton.converged and adaptive.converged
    assert adaptive.stats["newton_from_iteration"] is not None
    assert adaptive.cost == pytest.approx(newton.cost, rel=1e-6)
