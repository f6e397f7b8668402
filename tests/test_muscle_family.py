"""The family of drawn MuJoCo muscle models (benchmarks/muscle_family.py, issue 36 point 2): the
generator is deterministic, covers its ranges over seeds 0-29, and every model compiles, has
MuJoCo's muscles as written, a study file that validates, a start at rest and a disturbance within
its muscles' strength. No solve here: `python benchmarks/muscle_family.py --seeds 0-29` runs them."""

import contextlib
import dataclasses
import importlib.util
import io
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from usooc_mj.cli import main
from usooc_mj.mjsystem import MjSystem
from usooc_mj.studyfile import load, read

_PATH = Path(__file__).parents[1] / "benchmarks" / "muscle_family.py"
_spec = importlib.util.spec_from_file_location("muscle_family", _PATH)
muscle_family = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("muscle_family", muscle_family)  # dataclasses and process pools look it up
_spec.loader.exec_module(muscle_family)

SEEDS = range(30)


@pytest.fixture(scope="module")
def models():
    return {seed: muscle_family.generate(seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def written(models, tmp_path_factory):
    root = tmp_path_factory.mktemp("muscle_family")
    return {seed: muscle_family.write(model, root / f"seed_{seed:02d}") for seed, model in models.items()}


def seed_of_kind(kind: str) -> int:
    """The seed in 0-29 of the smallest model of `kind` ("fixed", "spatial", "gravity", "no_gravity"),
    for solve-and-replay tests of one model of each kind."""
    return muscle_family.seed_of_kind(kind, SEEDS)


def within_the_bar(row) -> bool:
    """Issue 36's bar on one α of a model: converged, the sd at T within 10 % of the replay's and the
    replay's mean within half a predicted sd of the plan's."""
    return row["converged"] and abs(row["ratio"] - 1) <= 0.1 and abs(row["offset"]) <= 0.5


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["fixed"])
def test_a_generated_model_of_each_kind_solves_cold_and_replays_as_predicted(kind, tmp_path):
    """The smallest generated model of a kind, its study file as written (no [solver] table) at α = 0,
    cold, N = 50, replayed 2000 times on the model as written (the runner's path, `usooc study
    --no-warm-start`): converged and within the bar, against the Monte Carlo. The spatial and the
    gravity kinds' smallest (seeds 21 and 23) are not within it yet, nor is α = 0.5 on any of them
    (docs/solver.md, "Pulsed muscles on generated models"): add each kind here as it holds."""
    result = muscle_family.run_model(seed_of_kind(kind), str(tmp_path), [0.0], 2000, 50, None)
    assert result["error"] is None, result["error"]
    (row,) = result["rows"]
    assert within_the_bar(row), row


@pytest.mark.slow
@pytest.mark.parametrize("margin, weight", [(0.5, 1.0), (1.0, 5.0)])
def test_the_reduced_elbows_prediction_does_not_rest_on_the_pulses_constants(margin, weight, tmp_path):
    """The smallest fixed-tendon model (one hinge, a flexor and an extensor: a reduced elbow) at α = 0,
    cold, N = 50, with `PulsedMuscles`' side margin and duty weight scaled from their defaults: the
    stationary point the solver returns replays within the bar (2000 trials), whatever its cost.
    Not yet at 5× the margin (15 sd: it converges and its sd is 45 % above the prediction) nor with
    no duty weight (Solved_To_Acceptable_Level): docs/solver.md, "Pulsed muscles on generated
    models"; add each as it holds."""
    from usooc_mj import solver
    from usooc_mj.dynamics.pulsed import DUTY_WEIGHT, SIDE_MARGIN, PulsedMuscles

    path = muscle_family.write(muscle_family.generate(seed_of_kind("fixed")), tmp_path / "reduced_elbow")
    spec = read(path)
    problem = spec.problem(0.0, nodes=50)
    dyn = problem.dynamics
    problem = dataclasses.replace(problem, dynamics=PulsedMuscles(dyn.inner, dyn.spread, margin * SIDE_MARGIN,
                                                                  weight * DUTY_WEIGHT))
    plan = solver.solve(problem)
    assert plan.converged, plan.solver_status
    i = plan.state_names.index(spec.outcome.state)
    final = spec.plant().replay(plan, problem, 2000, 0).final[:, i]
    sd = plan.sd(i)[-1]
    row = {"converged": True, "ratio": final.std(ddof=1) / sd, "offset": (final.mean() - plan.m[-1, i]) / sd}
    assert within_the_bar(row), row


def test_the_same_seed_gives_the_same_model(models):
    again = muscle_family.generate(7)
    assert again.mjcf == models[7].mjcf and again.study == models[7].study
    assert models[7].mjcf != models[8].mjcf


def test_seeds_0_to_29_cover_the_ranges(models):
    d = [m.description for m in models.values()]
    assert {x["hinges"] for x in d} == {1, 2, 3}
    muscles = {x["n_muscles"] for x in d}
    assert min(muscles) == 2 and max(muscles) == 8 and muscles <= set(range(2, 9))
    assert {x["tendon"] for x in d} == {"fixed", "spatial"}
    assert {x["gravity"] for x in d} == {True, False}
    assert any(x["two_joint"] for x in d)
    for x in d:
        assert all(0.3 <= abs(r) <= 0.6 for r in x["reach"]) and len(x["reach"]) == x["hinges"]
        assert all(0.2 <= link["length"] <= 0.35 and 1.0 <= link["mass"] <= 2.0 for link in x["links"])
        assert all(0.01 <= r <= 0.04 for m in x["muscles"] for r in m["arms"])
        # one antagonist pair (at least) per hinge
        for j in range(x["hinges"]):
            signs = {m["sign"] for m in x["muscles"] if j in m["joints"]}
            assert signs == {1.0, -1.0}


def test_seed_of_kind_finds_each_kind(models):
    for kind in muscle_family.KINDS:
        assert muscle_family.is_kind(models[seed_of_kind(kind)], kind)


def test_every_model_compiles_with_mujocos_muscles_as_written(models, written):
    for seed, path in written.items():
        m = MjSystem(path.parent / "model.xml").model
        assert m.nu == models[seed].description["n_muscles"] and m.nv == models[seed].description["hinges"]
        assert np.all(m.actuator_dyntype == int(mujoco.mjtDyn.mjDYN_MUSCLE)), seed
        assert np.all(m.actuator_dynprm[:, 2] == 0.0), seed          # tausmooth 0
        assert np.all(m.actuator_ctrllimited == 1) and np.all(m.actuator_ctrlrange == [0.0, 1.0]), seed
        assert np.all(m.actuator_lengthrange[:, 1] > m.actuator_lengthrange[:, 0]), seed
        assert m.opt.timestep == muscle_family.TIMESTEP
        assert "tausmooth" not in (path.parent / "model.xml").read_text()


def test_every_study_file_validates_and_its_model_passes_usooc_check(written):
    for seed, path in written.items():
        study = load(str(path))
        assert list(study.alphas) == list(muscle_family.ALPHAS), seed
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["check", str(path.parent / "model.xml"), "--duration", "0.5", "--nodes", "50"]) == 0, seed
        assert "[solver]" not in path.read_text()


def test_every_model_starts_at_rest(models):
    """From the study's initial state with every ctrl at its smallest, 50 ms of MuJoCo moves no
    joint by 1e-3 rad."""
    for seed, model in models.items():
        m = mujoco.MjModel.from_xml_string(model.mjcf)
        data = mujoco.MjData(m)
        data.qpos[:] = model.description["rest"]
        data.act[:] = muscle_family.INITIAL_ACT
        data.ctrl[:] = m.actuator_ctrlrange[:, 0]
        for _ in range(int(round(0.05 / m.opt.timestep))):
            mujoco.mj_step(m, data)
        assert np.max(np.abs(data.qpos - model.description["rest"])) < 1e-3, seed


def test_the_disturbance_is_within_the_muscles_strength(models):
    """The disturbed hinge's muscles at full activation at the target posture, less gravity's
    torque there, exceed the disturbance each way (by far: it is 2-8 % of the weakest muscle)."""
    for seed, model in models.items():
        d = model.description
        m = mujoco.MjModel.from_xml_string(model.mjcf)
        target = np.add(d["rest"], d["reach"])
        torques = muscle_family.isometric_torques(m, target)[:, d["disturbed"]]
        gravity = muscle_family.gravity_torques(m, target)[d["disturbed"]]
        assert 0 < abs(d["disturbance"]) <= 0.08 * d["weakest_torque"][d["disturbed"]] + 1e-12, seed
        for direction in (1.0, -1.0):
            strength = np.sum(np.clip(direction * torques, 0.0, None))
            assert strength > 2 * abs(d["disturbance"]) + abs(gravity), (seed, direction)
