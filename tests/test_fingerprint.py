"""A rerun reuses an α only for the same problem: the fingerprint of the problem and the plant is
stable across processes, changes with every number that defines them, and decides reuse."""

import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from usooc_mj import solve_alpha, solver, sweep
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.feedback import Feedback, SdBound
from usooc_mj.fingerprint import describe_problem, described_fields, file_sha256, plant_fingerprint, problem_fingerprint
from usooc_mj.disturbances import JointTorque
from usooc_mj.mjsystem import AffineGainReference, MjSystem, SiteOutput
from usooc_mj.noise import MotorNoise
from usooc_mj.plant import SymbolicPlant
from usooc_mj.render import resolve_model
from usooc_mj.results import StudyResults
from usooc_mj.solver_settings import SolverSettings
from usooc_mj.studies import toy, wrist

DIGESTS = """
from usooc_mj.fingerprint import plant_fingerprint, problem_fingerprint
from usooc_mj.studies import toy, wrist
for backend in ("symbolic", "mujoco"):
    p = wrist.problem(0.5, backend, nodes=10)
    print(backend, problem_fingerprint(p), plant_fingerprint(wrist.plant(), p.t))
p = toy.STUDY.problem(0.3, nodes=10)
print("toy", problem_fingerprint(p), plant_fingerprint(toy.STUDY.plant(), p.t))
"""


def test_the_digests_are_the_same_in_two_fresh_processes_and_this_one():
    """Two interpreters with different hash seeds (so set and dict orders, ids and addresses all
    differ) print the same problem and plant digests for each backend as this process computes."""
    runs = [subprocess.run([sys.executable, "-c", DIGESTS], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": seed}).stdout for seed in ("1", "2")]
    assert runs[0] == runs[1]
    lines = {line.split()[0]: line.split()[1:] for line in runs[0].splitlines()}
    assert set(lines) == {"symbolic", "mujoco", "toy"}
    p = wrist.problem(0.5, "mujoco", nodes=10)
    assert lines["mujoco"] == [problem_fingerprint(p), plant_fingerprint(wrist.plant(), p.t)]
    problems = [pair[0] for pair in lines.values()]
    assert len(set(problems)) == 3 and lines["symbolic"][1] == lines["mujoco"][1]  # one wrist plant


def _wrist_system(path=None, profile=wrist.disturbance_torque, reference=wrist.reference, outputs=()):
    return MjSystem(path or wrist.system().model_path, disturbances=[JointTorque("wrist", profile)],
                    reference=AffineGainReference("wrist", ("flexor", "extensor"), reference), outputs=outputs)


def _dynamics(p, **system):
    return replace(p, dynamics=FiniteDifferenceDynamics(_wrist_system(**system), p.dynamics.noise))


def _edited_model(tmp_path):
    path = tmp_path / "stiffer.xml"
    path.write_text(wrist.system().model_path.read_text().replace('damping="0.05"', 'damping="0.06"'))
    return path


def _patched_reference(monkeypatch):
    """The symbolic wrist built while its rest point ends 1 % further: its drift reads the profile."""
    monkeypatch.setattr(wrist, "reference", lambda t: tuple(1.01 * v for v in wrist.profiles.minimum_jerk(
        t, wrist.T, wrist.THETA_0, wrist.THETA_T)))
    return wrist.symbolic_dynamics()


CHANGES = {  # name → (backend, function (problem, tmp_path, monkeypatch) → a different problem)
    "cost weight R": ("mujoco", lambda p, *_: replace(p, cost=replace(p.cost, R=1.01 * np.eye(2)))),
    "cost weight Qf": ("mujoco", lambda p, *_: replace(p, cost=replace(p.cost, Qf=np.diag([1.0, 0.11, 0, 0])))),
    "target r": ("mujoco", lambda p, *_: replace(p, cost=replace(p.cost, r=[wrist.THETA_T + 1e-3, 0, 0, 0]))),
    "running weight Q": ("mujoco", lambda p, *_: replace(p, cost=replace(p.cost, Q=1e-3 * np.eye(4)))),
    "terminal mean": ("mujoco", lambda p, *_: replace(p, terminal_mean={0: wrist.THETA_T, 1: 1e-3})),
    "T": ("mujoco", lambda p, *_: replace(p, T=0.6)),
    "N": ("mujoco", lambda p, *_: replace(p, N=20)),
    "m0": ("mujoco", lambda p, *_: replace(p, m0=p.m0 + [1e-3, 0, 0, 0])),
    "P0": ("mujoco", lambda p, *_: replace(p, P0=2 * p.P0)),
    "motor noise": ("mujoco", lambda p, *_: replace(p, dynamics=FiniteDifferenceDynamics(
        p.dynamics.system, MotorNoise(act_additive=2e-4, ctrl_multiplicative=3e-2)))),
    "finite-difference step": ("mujoco", lambda p, *_: replace(p, dynamics=FiniteDifferenceDynamics(
        p.dynamics.system, p.dynamics.noise, eps=2e-5))),
    "second-difference step": ("mujoco", lambda p, *_: replace(p, dynamics=FiniteDifferenceDynamics(
        p.dynamics.system, p.dynamics.noise, eps2=5e-5))),
    "third-difference step": ("mujoco", lambda p, *_: replace(p, dynamics=FiniteDifferenceDynamics(
        p.dynamics.system, p.dynamics.noise, eps3=2e-3))),
    "disturbance profile": ("mujoco", lambda p, *_: _dynamics(p, profile=lambda t: 1.01 * wrist.disturbance_torque(t))),
    "reference profile": ("mujoco", lambda p, *_: _dynamics(p, reference=lambda t: (wrist.reference(t)[0] + 1e-3,
                                                                                    wrist.reference(t)[1]))),
    "outputs": ("mujoco", lambda p, *_: _dynamics(p, outputs=[SiteOutput("fingertip", "position")])),
    "model file": ("mujoco", lambda p, tmp_path, _: wrist.problem(0.5, "mujoco", _edited_model(tmp_path), nodes=10)),
    "feedback": ("mujoco", lambda p, *_: replace(p, feedback=Feedback(states=(0,), noise=1e-5))),
    "feedback's sensory noise": ("mujoco", lambda p, *_: replace(p, feedback=Feedback(states=(0,), noise=2e-5))),
    "chance constraint": ("mujoco", lambda p, *_: replace(p, constraints=(SdBound("state", 0, 0.05, t_from=0.4),))),
    "joint torque noise": ("mujoco", lambda p, *_: replace(p, dynamics=FiniteDifferenceDynamics(
        p.dynamics.system, replace(p.dynamics.noise, joint_additive=0.01)))),
    "symbolic noise": ("symbolic", lambda p, *_: replace(p, dynamics=wrist.symbolic_dynamics(
        MotorNoise(act_additive=2e-4, ctrl_multiplicative=3e-2)))),
    "symbolic reference profile": ("symbolic", lambda p, _, monkeypatch: replace(
        p, dynamics=_patched_reference(monkeypatch))),
}


@pytest.mark.parametrize("change", list(CHANGES))
def test_each_change_to_the_problem_changes_its_fingerprint(change, tmp_path, monkeypatch):
    backend, edit = CHANGES[change]
    base = wrist.problem(0.5, backend, nodes=10)
    assert problem_fingerprint(edit(base, tmp_path, monkeypatch)) != problem_fingerprint(base)


def test_a_field_added_later_at_the_value_that_adds_nothing_is_left_out():
    """Results saved before feedback, constraints and joint-torque noise existed keep their digests:
    at None, () and 0 those fields are not in the description (fingerprint.ADDED_FIELDS); the
    feedback's own fields are compared by CHANGES above."""
    base = wrist.problem(0.5, "mujoco", nodes=10)
    description = describe_problem(base)
    assert "feedback" not in description and "constraints" not in description
    assert "joint_additive" not in description["dynamics"]["noise"]
    assert described_fields(MotorNoise(act_additive=2e-4)) == {"act_additive": 2e-4, "ctrl_multiplicative": 0.0,
                                                               "ctrl_additive": 0.0}  # a sweep's recorded inputs
    with_feedback = describe_problem(replace(base, feedback=Feedback(states=(0,), noise=1e-5)))
    assert with_feedback["feedback"]["type"] == "Feedback"


def test_the_same_problem_has_the_same_fingerprint_whatever_its_alpha_path_or_array_types(wrist_xml):
    """α is recorded per α, a copy of the model elsewhere is the same model, and a matrix given as
    nested lists is the same matrix."""
    base = wrist.problem(0.5, "mujoco", nodes=10)
    assert problem_fingerprint(wrist.problem(0.25, "mujoco", nodes=10)) == problem_fingerprint(base)
    assert problem_fingerprint(wrist.problem(0.5, "mujoco", wrist_xml, nodes=10)) == problem_fingerprint(base)
    assert problem_fingerprint(replace(base, cost=replace(base.cost, R=[[1, 0], [0, 1]]))) == problem_fingerprint(base)
    assert describe_problem(base)["xi"] == {"type": "Bernoulli"}


def test_an_edit_of_an_included_file_changes_the_fingerprint(tmp_path):
    """The file a sweep hashes (model_sha256) includes the model; the compiled model covers both."""
    body = tmp_path / "body.xml"
    body.write_text(wrist.system().model_path.read_text())
    outer = tmp_path / "outer.xml"
    outer.write_text('<mujoco model="outer"><include file="body.xml"/></mujoco>')
    before, outer_sha = problem_fingerprint(wrist.problem(0.5, "mujoco", outer, nodes=10)), file_sha256(outer)
    body.write_text(body.read_text().replace('damping="0.05"', 'damping="0.06"'))
    assert file_sha256(outer) == outer_sha
    assert problem_fingerprint(wrist.problem(0.5, "mujoco", outer, nodes=10)) != before


def test_the_plant_fingerprint_follows_the_replay_model(tmp_path):
    t = wrist.problem(0.5, "mujoco", nodes=10).t
    assert plant_fingerprint(wrist.plant(_edited_model(tmp_path)), t) != plant_fingerprint(wrist.plant(), t)
    assert plant_fingerprint(wrist.plant(), t) != plant_fingerprint(wrist.plant(), np.linspace(0, 0.5, 21))


TOY = replace(toy.STUDY, alphas=(0.3,), rollouts=10, nodes=10)


def _scaled_R(problem_function):
    def problem(*args):
        p = problem_function(*args)
        return replace(p, cost=replace(p.cost, R=2 * np.eye(2)))
    return problem


STUDY_CHANGES = {
    "a cost weight": lambda s: replace(s, problem=_scaled_R(s.problem)),
    "the motor noise": lambda s: replace(s, problem=lambda *args: replace(s.problem(*args),
                                                                          dynamics=toy.dynamics(0.1))),
    "the solver options": lambda s: replace(s, solver=replace(s.solver, solver_options={"tol": 1e-9})),
    "the replay plant": lambda s: replace(s, plant=lambda model_path=None: SymbolicPlant(toy.dynamics(0.1),
                                                                                       toy.measures)),
}


@pytest.mark.parametrize("change", list(STUDY_CHANGES))
def test_a_sweep_reuses_an_unchanged_problem_and_solves_a_changed_one(change, tmp_path, monkeypatch):
    solves = []

    def counting(problem, **kwargs):
        solves.append(problem)
        return solver.solve(problem, **kwargs)

    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", counting)
    messages = []
    first = sweep.run(TOY, tmp_path, progress=messages.append)
    again = sweep.run(TOY, tmp_path, progress=messages.append)
    assert len(solves) == 1 and "already done, reusing" in messages[-1]
    assert again[0]["cost"] == first[0]["cost"]
    messages.clear()
    changed = sweep.run(STUDY_CHANGES[change](TOY), tmp_path, progress=messages.append)
    assert len(solves) == 2 and not any("already done" in m for m in messages)
    assert changed[0]["converged"]
    if change == "a cost weight":
        assert changed[0]["cost"] != pytest.approx(first[0]["cost"], rel=1e-3)


def test_the_summary_records_the_resolved_model_and_render_warns_when_it_changed(wrist_xml, tmp_path,
                                                                                 monkeypatch, capsys):
    """A relative --model is stored as an absolute path, so the folder renders from anywhere; an
    edit of the file since the study ran is named with both hashes."""
    monkeypatch.chdir(wrist_xml.parent)
    out = tmp_path / "results"
    sweep.run(wrist.STUDY, out, alphas=[0.5], rollouts=2, nodes=10, model_path=wrist_xml.name, progress=lambda m: None)
    monkeypatch.chdir(tmp_path.parent)
    results = StudyResults(out)
    assert results.model_path == wrist_xml.resolve() and results.model_sha256 == file_sha256(wrist_xml)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["problem_sha256"] == problem_fingerprint(wrist.problem(0.5, "mujoco", wrist_xml, nodes=10))
    capsys.readouterr()
    assert resolve_model(results) == wrist_xml.resolve()
    assert capsys.readouterr().err == ""
    recorded = results.model_sha256
    wrist_xml.write_text(wrist_xml.read_text().replace('damping="0.05"', 'damping="0.06"'))
    assert resolve_model(results) == wrist_xml.resolve()
    err = capsys.readouterr().err
    assert "warning" in err and recorded in err and file_sha256(wrist_xml) in err


def test_cold_solves_hold_the_covariance_the_study_names_and_warm_ones_hold_it_directly_but_the_joint_one(tmp_path, monkeypatch):
    """SolverSettings.cold_covariance reaches the solver on the α solved from the guess only; the α
    warm-started from it hold P directly (the tendon arm's setting), except under the joint factors,
    which every solve holds; and the choice is an input."""
    calls = []

    def recording(problem, **kwargs):
        calls.append((kwargs.get("warm_start") is None, kwargs.get("covariance", "direct")))
        return solver.solve(problem, **kwargs)

    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", recording)
    study = replace(TOY, alphas=(0.2, 0.4), warm_start=True, solver=SolverSettings(cold_covariance="cholesky"))
    records = sweep.run(study, tmp_path, progress=lambda msg: None)
    assert calls == [(True, "cholesky"), (False, "direct")]
    assert all(r["converged"] for r in records) and records[0]["inputs"]["cold_covariance"] == "cholesky"
    calls.clear()  # the joint covariance's factors keep P a covariance in every solve, warm ones too
    joint = replace(study, solver=SolverSettings(cold_covariance="joint"))
    sweep.run(joint, tmp_path / "joint", progress=lambda msg: None)
    assert calls[0] == (True, "joint") and len(calls) >= 2 and {c[1] for c in calls} == {"joint"}
    assert any(not cold for cold, _ in calls)  # a warm solve among them, holding the factors too


def test_a_comment_edited_in_the_model_keeps_its_results_and_a_value_edited_solves_again(wrist_xml, tmp_path):
    """Reuse follows the compiled model, not the file's bytes: a comment does not define a result."""
    messages = []

    def sweep_once():
        messages.clear()
        sweep.run(wrist.STUDY, tmp_path, alphas=[0.5], rollouts=2, nodes=10, model_path=wrist_xml,
                  progress=messages.append)
        return any("already done" in m for m in messages)

    assert not sweep_once()
    wrist_xml.write_text(wrist_xml.read_text().replace("<mujoco", "<!-- a note -->\n<mujoco", 1))
    assert sweep_once()
    wrist_xml.write_text(wrist_xml.read_text().replace('damping="0.05"', 'damping="0.06"'))
    assert not sweep_once()
