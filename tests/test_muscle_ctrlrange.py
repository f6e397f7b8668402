"""Clear refusals, never NaN (issue 36, point 4): a <muscle> without a usable ctrlrange, the results
folder of a study that fails before any α is written, and the warning of FiniteDifferenceDynamics on
MuJoCo's switching muscles.

The model is the arm a user wrote from MuJoCo's documentation: one hinge, two <muscle> actuators on
fixed tendons of coefficient ±0.02, MuJoCo's defaults (tausmooth 0), and no ctrlrange. Its study
used to stop at t = 0 with "mj_forward returned NaN" (u = [nan nan]) after `usooc check` had said
"usable: yes", and left an empty results folder: the bounds ±inf of the unlimited muscles made the
pulsed commands c + (a − c)·s of 0/0 (mjsystem.control_bounds now gives them [0, 1])."""

import warnings

import numpy as np
import pytest

from usooc_mj.cli import main
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.errors import ModelError, SimulationError
from usooc_mj.mjsystem import MjSystem, SwitchingMuscleWarning
from usooc_mj.resolve import resolve

ARM = """<mujoco model="two_muscle_arm">
  <worldbody>
    <body name="forearm">
      <joint name="elbow" type="hinge" axis="0 1 0" damping="0.1" range="-60 120"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
      <site name="hand" pos="0.3 0 0"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="t_flex"><joint joint="elbow" coef="0.02"/></fixed>
    <fixed name="t_ext"><joint joint="elbow" coef="-0.02"/></fixed>
  </tendon>
  <actuator>
    <muscle name="flexor" tendon="t_flex" {flexor}/>
    <muscle name="extensor" tendon="t_ext" {extensor}/>
  </actuator>
</mujoco>
"""

STUDY = """model = "arm.xml"
duration = 0.4
nodes = 20
alphas = [0.0]
rollouts = 50

[initial]
qpos = { elbow = 0.0 }
sd = 1e-3

[target]
qpos = { elbow = 0.5 }
qvel = { elbow = 0.0 }

[disturbance]
joint_force = { joint = "elbow", amplitude = -0.05, onset = 0.2 }

[noise]
act_additive = 2e-4
ctrl_multiplicative = 2e-2

[cost]
effort = 1.0
terminal = { qpos = { elbow = 100.0 } }
"""

MOTOR = """<mujoco><worldbody><body><joint name="hinge" type="hinge" axis="0 1 0" damping="1"/>
  <geom type="sphere" size="0.1" mass="1"/></body></worldbody>
  <actuator><motor name="m" joint="hinge" {attrs}/></actuator></mujoco>"""


def write_arm(folder, flexor="", extensor="", study=True):
    """The arm in `folder` (arm.xml), with these attributes on each muscle, and its study.toml."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "arm.xml").write_text(ARM.format(flexor=flexor, extensor=extensor))
    if study:
        (folder / "study.toml").write_text(STUDY)
    return folder / "arm.xml"


@pytest.mark.parametrize("attrs", ['', 'ctrllimited="false"', 'ctrllimited="false" ctrlrange="0 1"',
                                   'ctrlrange="0 0"', 'ctrlrange="0.5 0.2"'])
def test_a_muscle_without_a_usable_ctrlrange_is_bounded_to_mujocos_clamp(tmp_path, attrs):
    """Unset, not ctrllimited, or empty (MuJoCo's ctrllimited="auto": limited iff low < high is
    written): the bounds are [0, 1], where mju_muscleDynamics clamps any ctrl, and a note names it."""
    system = MjSystem(write_arm(tmp_path, flexor=attrs, study=False))
    assert not system.model.actuator_ctrllimited[0]
    np.testing.assert_array_equal(system.ctrl_lo, [0.0, 0.0])
    np.testing.assert_array_equal(system.ctrl_hi, [1.0, 1.0])
    assert len(system.ctrl_notes) == 1
    assert "'flexor', 'extensor'" in system.ctrl_notes[0] and "[0, 1]" in system.ctrl_notes[0]


def test_a_muscle_ctrlrange_outside_zero_one_is_intersected_with_it_or_refused(tmp_path):
    system = MjSystem(write_arm(tmp_path / "a", flexor='ctrlrange="-1 2"', extensor='ctrlrange="0.2 3"', study=False))
    np.testing.assert_array_equal(system.ctrl_lo, [0.0, 0.2])
    np.testing.assert_array_equal(system.ctrl_hi, [1.0, 1.0])
    assert [("'flexor'" in n, "'extensor'" in n) for n in system.ctrl_notes] == [(True, False), (False, True)]
    assert "bounded to [0.2, 1]" in system.ctrl_notes[1]
    inside = MjSystem(write_arm(tmp_path / "b", flexor='ctrlrange="0.001 1"', extensor='ctrlrange="0 1"',
                                study=False))  # MyoSuite's: as written, no note
    np.testing.assert_array_equal(inside.ctrl_lo, [0.001, 0.0])
    assert inside.ctrl_notes == []
    with pytest.raises(ModelError, match="'flexor' is a muscle with ctrlrange \\[1, 2\\]"):
        MjSystem(write_arm(tmp_path / "c", flexor='ctrlrange="1 2"', extensor='ctrlrange="0 1"', study=False))


def test_other_actuators_keep_mujocos_reading_and_an_inverted_range_is_refused(tmp_path, capsys):
    """A motor without a ctrlrange stays unbounded (the engine takes unbounded controls), said in a
    note; a range written low above high, which MuJoCo drops silently, exits 2 naming the actuator."""
    path = tmp_path / "motor.xml"
    path.write_text(MOTOR.format(attrs=""))
    system = MjSystem(path)
    assert system.ctrl_lo[0] == -np.inf and system.ctrl_hi[0] == np.inf and system.ctrl_notes == []
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "note: actuator 'm' is not ctrllimited" in out and "usable by usooc_mj: yes" in out
    path.write_text(MOTOR.format(attrs='ctrlrange="1 -1"'))
    assert main(["check", str(path)]) == 2
    out = capsys.readouterr().out
    assert "error: actuator 'm' has ctrlrange [1, -1], low above high" in out and "usable by usooc_mj: no" in out


def test_check_notes_the_bounds_and_the_model_is_usable(tmp_path, capsys):
    write_arm(tmp_path)
    assert main(["check", str(tmp_path / "arm.xml")]) == 0
    out = capsys.readouterr().out
    notes = [line for line in out.splitlines() if line.startswith("note: ")]
    assert len(notes) == 1 and "'flexor', 'extensor'" in notes[0] and "ctrl bounded to [0, 1]" in notes[0]
    assert "usable by usooc_mj: yes" in out


def test_check_and_study_refuse_a_muscle_without_room_in_zero_one_naming_it(tmp_path, capsys):
    write_arm(tmp_path, flexor='ctrlrange="1 2"')
    assert main(["check", str(tmp_path / "arm.xml")]) == 2
    out = capsys.readouterr().out
    assert "error: actuator 'flexor' is a muscle with ctrlrange [1, 2]" in out and "usable by usooc_mj: no" in out
    results = tmp_path / "results" / "arm"
    assert main(["study", str(tmp_path / "study.toml"), "--out", str(results)]) == 2
    err = capsys.readouterr().err
    assert "actuator 'flexor'" in err and "[1, 2]" in err
    assert not (tmp_path / "results").exists()


def test_the_users_study_no_longer_stops_on_nan(tmp_path, capsys):
    """The study file's problem of the arm without ctrlrange: finite bounds and pulsed commands, finite
    derivatives at the guess's point, and `usooc study --alpha 0 --rollouts 50` solving (five
    iterations here: not converged, exit 1) where it used to stop at t = 0 with NaN."""
    write_arm(tmp_path)
    problem = resolve(str(tmp_path / "study.toml")).problem(0.0)
    dyn = problem.dynamics
    assert np.all(np.isfinite(dyn.ctrl_lo)) and np.all(np.isfinite(dyn.ctrl_hi))
    u = 0.5 * (dyn.ctrl_lo + dyn.ctrl_hi)
    high, low, duty = dyn.commands(problem.m0[None], u[None])
    assert np.all(np.isfinite(high)) and np.all(np.isfinite(low)) and np.all(np.isfinite(duty))
    lin = dyn.derivatives(np.zeros(1), problem.m0[None], u[None], np.zeros((1, dyn.nxi)))
    assert all(np.all(np.isfinite(a)) for a in (lin.f, lin.A, lin.B, lin.G))
    out = tmp_path / "results"
    code = main(["study", str(tmp_path / "study.toml"), "--alpha", "0", "--rollouts", "50", "--max-iter", "5",
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "NaN" not in err and "did not converge" in err
    assert (out / "alpha_0.0000.json").is_file()


def _failing_solve(message="mj_forward returned NaN/Inf for 8 of 8 rows, first at t = 0 s"):
    def solve(study, alpha, settings, seed, start, plant, reporter, log):
        log.write_text("Ipopt's output so far\n")  # what a solve that fails inside Ipopt leaves
        raise SimulationError(message)
    return solve


def test_a_study_failing_before_any_alpha_leaves_no_folder_it_made(tmp_path, capsys, monkeypatch):
    write_arm(tmp_path)
    monkeypatch.setattr("usooc_mj.sweep.solve_alpha", _failing_solve())
    out = tmp_path / "new" / "results" / "arm"
    assert main(["study", str(tmp_path / "study.toml"), "--out", str(out)]) == 2
    assert "error: mj_forward returned NaN/Inf" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()  # the folders above it that it made too


@pytest.mark.parametrize("user_file", [None, "notes.txt"])
def test_a_failing_study_keeps_a_folder_that_existed_and_its_files(tmp_path, capsys, monkeypatch, user_file):
    write_arm(tmp_path)
    monkeypatch.setattr("usooc_mj.sweep.solve_alpha", _failing_solve())
    out = tmp_path / "results"
    out.mkdir()
    if user_file:
        (out / user_file).write_text("mine")
    assert main(["study", str(tmp_path / "study.toml"), "--out", str(out)]) == 2
    capsys.readouterr()
    assert out.is_dir()
    if user_file:
        assert (out / user_file).read_text() == "mine"


def test_a_made_folder_that_gained_another_file_is_kept(tmp_path, capsys, monkeypatch):
    """Only the failed solve's own log is removed: any other file in the folder keeps it."""
    write_arm(tmp_path)
    out = tmp_path / "results"

    def solve(study, alpha, settings, seed, start, plant, reporter, log):
        (out / "written meanwhile.txt").write_text("mine")
        return _failing_solve()(study, alpha, settings, seed, start, plant, reporter, log)

    monkeypatch.setattr("usooc_mj.sweep.solve_alpha", solve)
    assert main(["study", str(tmp_path / "study.toml"), "--out", str(out)]) == 2
    capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["written meanwhile.txt"]


def test_a_non_finite_input_to_mujoco_is_named_before_mujoco_sees_it(tmp_path):
    system = MjSystem(write_arm(tmp_path, study=False))
    x = np.zeros((2, system.nx))
    u = np.array([[0.1, 0.1], [np.nan, 0.2]])
    with pytest.raises(SimulationError, match=r"mj_forward was given NaN/Inf for 1 of 2 rows, first at t = 0 s: "
                                              r"non-finite inputs \(ctrl flexor\)"):
        system.evaluate(np.zeros(2), x, u, np.zeros((2, 0)))  # MuJoCo itself would zero the ctrl and answer
    x[0, 2] = np.inf
    with pytest.raises(SimulationError, match=r"2 of 2 rows.*\(state act_flexor\)"):
        system.evaluate(np.zeros(2), x, u, np.zeros((2, 0)))
    f, _ = system.evaluate(np.zeros(2), np.zeros((2, system.nx)), np.full((2, 2), 0.3), np.zeros((2, 0)))
    assert np.all(np.isfinite(f))


def test_bare_finite_differences_on_switching_muscles_warn_and_the_study_path_does_not(tmp_path):
    path = write_arm(tmp_path / "bare", study=False)
    with pytest.warns(SwitchingMuscleWarning, match="pulsed_problem\\(problem\\)") as record:
        dyn = FiniteDifferenceDynamics(MjSystem(path))
    message = str(record[0].message)
    assert "flexor, extensor" in message and "tausmooth 0" in message and "docs/python.md" in message
    assert dyn.warn_switching
    write_arm(tmp_path / "study")
    with warnings.catch_warnings():
        warnings.simplefilter("error", SwitchingMuscleWarning)
        problem = resolve(str(tmp_path / "study" / "study.toml")).problem(0.0)  # pulsed: the study file's default
        problem.dynamics.with_noise_scaled(0.5)
        quiet = FiniteDifferenceDynamics(MjSystem(path), warn_switching=False).with_noise_scaled(0.5)
        smoothed = write_arm(tmp_path / "smooth", flexor='tausmooth="0.2"', extensor='tausmooth="0.2"', study=False)
        FiniteDifferenceDynamics(MjSystem(smoothed))
    assert type(problem.dynamics).__name__ == "PulsedMuscles" and not problem.dynamics.inner.warn_switching
    assert not quiet.warn_switching
    with pytest.warns(SwitchingMuscleWarning):
        assert dyn.with_noise_scaled(0.5).warn_switching
