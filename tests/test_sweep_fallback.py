"""SolverSettings.fallback: an α whose solve fails is solved again in steps, each from the step before it,
and counts as converged only when the last step converges; what it spent and did is recorded."""

from dataclasses import replace

import pytest

from usooc_mj import solve_alpha, solver, sweep
from usooc_mj.solution import Solution
from usooc_mj.solver_settings import SolverSettings
from usooc_mj.studies import toy

TOY = replace(toy.STUDY, alphas=(0.3, 0.5), rollouts=10, nodes=10, warm_start=True)
FALLBACK = ({"tol": 1e-6}, {"ipopt": {"mu_strategy": "monotone"}})


def _failing_first(calls, fail_alpha=0.5, fail_last=False):
    """A solve that stops after 2 iterations (Maximum_Iterations_Exceeded) at fail_alpha unless a
    fallback step's options are given (and, with fail_last, at its last step too)."""

    def solve(problem, **kwargs):
        alpha = float(problem.xi.alpha)
        step = 1 if "tol" in kwargs else 2 if (kwargs.get("ipopt") or {}).get("mu_strategy") == "monotone" else 0
        calls.append((alpha, step, kwargs.get("warm_start")))
        fail = alpha == fail_alpha and (step == 0 or (fail_last and step == 2))
        return solver.solve(problem, **{**kwargs, "max_iter": 2 if fail else kwargs.get("max_iter", 3000)})

    return solve


def test_a_failed_alpha_is_solved_again_from_each_step_before(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", _failing_first(calls))
    records = sweep.run(replace(TOY, solver=SolverSettings(fallback=FALLBACK)), tmp_path, progress=lambda msg: None)
    assert [(a, s) for a, s, _ in calls] == [(0.3, 0), (0.5, 0), (0.5, 1), (0.5, 2)]
    first, failed, step1, step2 = (c[2] for c in calls)
    assert failed is not None and step1 is failed  # the first step starts where the failed solve did
    assert step2 is not failed and step2.converged  # the next from the first step's solution
    rec = records[1]
    assert rec["converged"] and rec["fallback"][0]["status"] == "Maximum_Iterations_Exceeded"
    assert [s["status"] for s in rec["fallback"][1:]] == ["Solve_Succeeded", "Solve_Succeeded"]
    assert rec["iterations"] == sum(s["iterations"] for s in rec["fallback"])
    assert "fallback" not in records[0]


def test_the_alpha_fails_when_the_last_step_fails(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", _failing_first(calls, fail_last=True))
    records = sweep.run(replace(TOY, solver=SolverSettings(fallback=FALLBACK)), tmp_path, progress=lambda msg: None)
    assert not records[1]["converged"] and records[1]["fallback"][-1]["status"] == "Maximum_Iterations_Exceeded"


def test_a_record_made_by_the_fallback_is_reused_only_under_the_same_steps(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", _failing_first(calls))
    sweep.run(replace(TOY, solver=SolverSettings(fallback=FALLBACK)), tmp_path, progress=lambda msg: None)
    calls.clear()
    sweep.run(replace(TOY, solver=SolverSettings(fallback=FALLBACK)), tmp_path, progress=lambda msg: None)
    assert calls == []  # both reused
    changed = SolverSettings(fallback=({"tol": 1e-7},) + FALLBACK[1:])
    sweep.run(replace(TOY, solver=changed), tmp_path, progress=lambda msg: None)
    assert [(a, s) for a, s, _ in calls] == [(0.5, 0), (0.5, 1), (0.5, 2)]  # α = 0.3 needed no fallback


@pytest.mark.parametrize("fallback", [(), FALLBACK])
def test_without_a_failure_the_fallback_does_nothing(fallback, tmp_path):
    records = sweep.run(replace(TOY, solver=SolverSettings(fallback=fallback)), tmp_path, progress=lambda msg: None)
    assert all(r["converged"] and "fallback" not in r for r in records)


def test_a_converged_record_is_reused_under_any_limit_it_converged_within(tmp_path, monkeypatch):
    calls = []

    def recording(problem, **kwargs):
        calls.append(kwargs["max_iter"])
        return solver.solve(problem, **kwargs)

    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", recording)
    first = sweep.run(TOY, tmp_path, progress=lambda msg: None)
    most = max(r["iterations"] for r in first)
    calls.clear()
    sweep.run(TOY, tmp_path, max_iter=most, progress=lambda msg: None)
    assert calls == []
    sweep.run(TOY, tmp_path, max_iter=most - 1, progress=lambda msg: None)
    assert calls and set(calls) == {most - 1}


def test_noise_steps_start_the_cold_alpha_and_land_on_its_optimum(tmp_path):
    """SolverSettings.noise_steps: the cold α is first solved at 0.3 of the motor noise (recorded in its
    solution, its iterations counted), the warm one is not, and both reach the costs of the sweep
    without steps (to 1e-7); steps that differ are another sweep (nothing reused)."""
    plain = sweep.run(TOY, tmp_path / "plain", progress=lambda msg: None)
    stepped = sweep.run(replace(TOY, solver=SolverSettings(noise_steps=(0.3,))), tmp_path / "stepped",
                        progress=lambda msg: None)
    for a, b in zip(plain, stepped):
        assert b["converged"] and abs(a["cost"] - b["cost"]) <= 1e-7 * a["cost"]
    cold = Solution.load(tmp_path / "stepped" / stepped[0]["files"]["solution"])
    warm = Solution.load(tmp_path / "stepped" / stepped[1]["files"]["solution"])
    [step] = cold.info["noise_steps"]
    assert step["noise_scale"] == 0.3 and step["status"] == "Solve_Succeeded"
    assert stepped[0]["iterations"] > step["iterations"] > 0
    assert "noise_steps" not in warm.info
    messages = []
    sweep.run(replace(TOY, solver=SolverSettings(noise_steps=(0.3,))), tmp_path / "stepped", progress=messages.append)
    assert sum("reusing" in m for m in messages) == 2
    messages.clear()
    sweep.run(replace(TOY, solver=SolverSettings(noise_steps=(0.5,))), tmp_path / "stepped", progress=messages.append)
    assert not any("reusing" in m for m in messages) and any("× 0.5 Solve_Succeeded" in m for m in messages)


def test_a_noise_stepped_record_is_reused_under_a_limit_that_bounds_each_of_its_solves(tmp_path, monkeypatch):
    """The limit bounds each solve, not their sum: a cold α solved through a step in the noise is
    reused under any limit that its step and its last solve each stayed within, though their total
    exceeds it (before, such a record was solved again: the six-muscle reach's α = 0, 16 minutes),
    and solved again under one its last solve did not stay within."""
    stepped = replace(TOY, solver=SolverSettings(noise_steps=(0.3,)))
    [first, warm] = sweep.run(stepped, tmp_path, progress=lambda msg: None)
    [step] = first["noise_steps"]
    last = first["iterations"] - step["iterations"]
    within = max(step["iterations"], last, warm["iterations"])  # the warm α = 0.5 within it too
    assert within < first["iterations"]  # the case this is about: the total exceeds the limit
    calls = []

    def recording(problem, **kwargs):
        calls.append(kwargs["max_iter"])
        return solver.solve(problem, **kwargs)

    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", recording)
    sweep.run(stepped, tmp_path, max_iter=within, progress=lambda msg: None)
    assert calls == []
    sweep.run(stepped, tmp_path, max_iter=last - 1, progress=lambda msg: None)
    assert calls and set(calls) == {last - 1}


def _failing_cold(calls, fail):
    """A solve that stops after 2 iterations at the α in `fail` when it starts cold, and solves as
    usual from a warm start."""

    def solve(problem, **kwargs):
        alpha = float(problem.xi.alpha)
        calls.append((alpha, kwargs.get("warm_start")))
        cold = kwargs.get("warm_start") is None
        return solver.solve(problem, **{**kwargs, "max_iter": 2 if cold and alpha in fail else kwargs.get("max_iter", 3000)})

    return solve


def test_a_failed_alpha_is_solved_again_from_its_nearest_converged_neighbour_either_side(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", _failing_cold(calls, fail=(0.3, 0.5)))
    study = replace(TOY, alphas=(0.3, 0.5, 0.7), warm_start=False)
    records = sweep.run(study, tmp_path, progress=lambda msg: None)
    assert all(r["converged"] for r in records)
    # 0.3 from the only converged α, 0.7, after it; then 0.5 from 0.3, the nearer one before it
    assert [r.get("warm_start_from") for r in records] == [0.7, 0.3, None]
    assert [(a, w is not None) for a, w in calls] == [(0.3, False), (0.5, False), (0.7, False), (0.3, True),
                                                      (0.5, True)]
    assert calls[3][1].cost == pytest.approx(records[2]["cost"])  # the start was 0.7's solution
    reference = sweep.run(replace(study, alphas=(0.3,)), tmp_path / "cold", progress=lambda msg: None)
    monkeypatch.undo()
    cold = sweep.run(replace(study, alphas=(0.3,)), tmp_path / "plain", progress=lambda msg: None)
    assert records[0]["cost"] == pytest.approx(cold[0]["cost"], rel=1e-6)  # the same optimum as a plain cold solve
    assert not reference[0]["converged"]  # alone, with no neighbour to start from, the failing solve stays failed
    info = Solution.load(tmp_path / records[0]["files"]["solution"]).info
    assert info["failed_before"] == {"status": "Maximum_Iterations_Exceeded", "iterations": 2}
    assert records[0]["iterations"] > 2  # the failed attempt's 2 and the retry's
