"""Models by name and model edits (issue 40, item 1): joints kept and locked at a posture, the
actuators and tendons left acting on nothing removed, equalities followed, the edited MJCF written,
bad names refused naming them, and MyoArm's shoulder and elbow kept from myo_sim."""

import textwrap
import time
import warnings

import mujoco
import numpy as np
import pytest

from usooc_mj.cli import main
from usooc_mj.errors import ModelError
from usooc_mj.model_edits import ModelEdits, build, is_edited, write
from usooc_mj.modelpath import resolve_model
from usooc_mj.studyfile import read

# Two hinges in the upper arm's body (shoulder, then twist), a girdle hinge that follows the
# shoulder by a joint equality, an elbow (its ref not 0), a hand on a hinge and a slide; a muscle
# across the elbow (force="-1": from the mass matrix), one across the hand, a fixed tendon on the
# wrist, joint motors, a ligament of the hand and a keyframe.
SMALL_XML = textwrap.dedent('''\
    <mujoco model="small">
      <compiler angle="radian"/>
      <option timestep="0.001"/>
      <worldbody>
        <site name="s0" pos="0 0 0"/>
        <body name="upper" pos="0 0 0">
          <joint name="shoulder" type="hinge" axis="0 1 0" range="-1 1"/>
          <joint name="twist" type="hinge" axis="1 0 0" pos="0 0 -0.05" range="-1 1"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03" mass="1"/>
          <site name="s1" pos="0.03 0 -0.1"/>
          <body name="girdle" pos="0 0.1 0">
            <joint name="follow" type="hinge" axis="0 0 1" range="-1 1"/>
            <geom type="sphere" size="0.02" mass="0.1"/>
          </body>
          <body name="fore" pos="0 0 -0.3">
            <joint name="elbow" type="hinge" axis="0 1 0" ref="0.1" range="0 2"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02" mass="0.5"/>
            <site name="s3" pos="0.02 0 -0.05"/>
            <site name="s4" pos="0.02 0 -0.2"/>
            <body name="hand" pos="0 0 -0.3">
              <joint name="wrist" type="hinge" axis="0 1 0" range="-1 1"/>
              <joint name="slide" type="slide" axis="0 0 1" range="-0.02 0.02"/>
              <geom type="box" size="0.02 0.02 0.05" mass="0.2"/>
              <site name="s5" pos="0.02 0 -0.03"/>
            </body>
          </body>
        </body>
      </worldbody>
      <equality><joint joint1="follow" joint2="shoulder" polycoef="0 0.5 0 0 0"/></equality>
      <tendon>
        <spatial name="t_shoulder"><site site="s0"/><site site="s1"/></spatial>
        <spatial name="t_biarticular"><site site="s1"/><site site="s3"/></spatial>
        <spatial name="t_wrist"><site site="s4"/><site site="s5"/></spatial>
        <fixed name="t_fixed"><joint joint="wrist" coef="1"/></fixed>
        <spatial name="t_ligament" stiffness="10"><site site="s4"/><site site="s5"/></spatial>
      </tendon>
      <actuator>
        <motor name="m_shoulder" joint="shoulder"/>
        <motor name="m_twist" joint="twist"/>
        <muscle name="bi" tendon="t_biarticular"/>
        <muscle name="wrist_muscle" tendon="t_wrist"/>
        <general name="wrist_fixed" tendon="t_fixed"/>
        <motor name="m_slide" joint="slide"/>
      </actuator>
      <sensor><jointpos joint="wrist"/><actuatorfrc actuator="bi"/></sensor>
      <keyframe><key name="bent" qpos="0.3 0.2 0.15 1.0 -0.4 0.01"/></keyframe>
    </mujoco>
    ''')

# the keyframe "bent": shoulder, twist, follow, elbow, wrist, slide
BENT = np.array([0.3, 0.2, 0.15, 1.0, -0.4, 0.01])


@pytest.fixture
def small(tmp_path, monkeypatch):
    """SMALL_XML in a fresh folder, edited models cached in its cache/ folder; the model's path."""
    monkeypatch.setenv("USOOC_MODEL_CACHE", str(tmp_path / "cache"))
    path = tmp_path / "small.xml"
    path.write_text(SMALL_XML)
    return path


def names(model, kind, count):
    return [mujoco.mj_id2name(model, kind, i) for i in range(count)]


def test_kept_joints_stay_free_and_the_others_are_welded_at_the_posture(small):
    source = mujoco.MjModel.from_xml_path(str(small))
    edited = build(small, ModelEdits(keep_joints=("shoulder", "elbow"), lock="bent")).compile()
    # the girdle follows the shoulder: kept, with its equality
    assert names(edited, mujoco.mjtObj.mjOBJ_JOINT, edited.njnt) == ["shoulder", "follow", "elbow"]
    assert edited.neq == 1 and edited.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert edited.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT  # contacts off by default
    # every body, at the kept joints' values, where the source's lies with the locked ones at the
    # posture: the twist (after the kept shoulder in the same body) and the hand's two joints folded in
    full, data = mujoco.MjData(source), mujoco.MjData(edited)
    full.qpos[:] = BENT
    for q in (BENT[[0, 2, 3]], BENT[[0, 2, 3]] + [0.2, 0.1, -0.3]):
        data.qpos[:] = q
        full.qpos[[0, 2, 3]] = q
        mujoco.mj_kinematics(source, full)
        mujoco.mj_kinematics(edited, data)
        np.testing.assert_allclose(data.xpos, full.xpos, atol=1e-12)
        np.testing.assert_allclose(data.xmat, full.xmat, atol=1e-12)
    np.testing.assert_allclose(edited.key_qpos[0], BENT[[0, 2, 3]])  # the keyframe, on the kept joints


def test_exactly_the_actuators_and_tendons_on_locked_joints_only_are_removed(small):
    source = mujoco.MjModel.from_xml_path(str(small))
    edited = build(small, ModelEdits(keep_joints=("shoulder", "elbow"), lock={"wrist": 0.5, "twist": -0.2})).compile()
    # m_twist, wrist_muscle, wrist_fixed and m_slide act only on locked joints
    assert names(edited, mujoco.mjtObj.mjOBJ_ACTUATOR, edited.nu) == ["m_shoulder", "bi"]
    # t_wrist and t_fixed went with their muscles, the ligament spans locked joints; t_shoulder, which
    # nothing uses, spans a kept one
    assert names(edited, mujoco.mjtObj.mjOBJ_TENDON, edited.ntendon) == ["t_shoulder", "t_biarticular"]
    # the kept muscle as the source compiled it: its length range, and its force from the source's acc0
    bi = source.actuator("bi").id
    np.testing.assert_allclose(edited.actuator_lengthrange[1], source.actuator_lengthrange[bi])
    assert edited.actuator_gainprm[1, 2] == pytest.approx(source.actuator_gainprm[bi, 3] / source.actuator_acc0[bi])
    assert edited.nsensor == 1  # the wrist's jointpos went with the wrist


def test_coupled_lock_locks_the_follower_and_drops_its_equality(small):
    edited = build(small, ModelEdits(keep_joints=("shoulder", "elbow"), coupled="lock", contacts=True)).compile()
    assert names(edited, mujoco.mjtObj.mjOBJ_JOINT, edited.njnt) == ["shoulder", "elbow"]
    assert edited.neq == 0 and not edited.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_an_equality_between_kept_joints_is_kept_and_no_keep_list_keeps_everything(small):
    assert build(small, ModelEdits(keep_joints=("shoulder", "follow", "elbow"), coupled="lock")).compile().neq == 1
    everything = build(small, ModelEdits()).compile()
    assert everything.njnt == 6 and everything.nu == 6 and everything.ntendon == 5


def test_the_written_mjcf_is_content_addressed_and_compiles_from_anywhere(small, tmp_path):
    spec = build(small, ModelEdits(keep_joints=("elbow",)))
    path = write(spec, "small with the elbow")
    assert path.parent == tmp_path / "cache" and is_edited(path) and not is_edited(small)
    assert write(spec, "small with the elbow") == path
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.njnt == 1 and names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu) == ["bi"]


BAD = {
    "a joint to keep the model lacks": (dict(keep_joints=("shoulder", "elbw")), "'elbw'", "'elbow'"),
    "a posture the model lacks": (dict(keep_joints=("elbow",), lock="bend"), "'bend'", "'bent'"),
    "a lock value on a kept joint": (dict(keep_joints=("elbow",), lock={"elbow": 0.1}), "'elbow' is kept", ""),
    "a lock value of a joint the model lacks": (dict(keep_joints=("elbow",), lock={"wrst": 0.1}), "'wrst'", "'wrist'"),
    "a kept joint no actuator acts on": (dict(keep_joints=("elbow", "twist"), keep_actuators=("bi",)), "'twist'", ""),
    "an actuator to keep the model lacks": (dict(keep_joints=("elbow",), keep_actuators=("bii",)), "'bii'", "'bi'"),
    "an actuator to keep on locked joints": (dict(keep_joints=("elbow",), keep_actuators=("bi", "m_slide")),
                                            "'m_slide'", ""),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_edits_raise_naming_the_name(small, case):
    edits, name, near = BAD[case]
    with pytest.raises(ModelError) as err:
        build(small, ModelEdits(**edits))
    assert name in str(err.value) and near in str(err.value), str(err.value)


def test_an_unknown_myo_sim_name_is_refused_with_the_known_ones(tmp_path, monkeypatch):
    pytest.importorskip("myo_sim")
    monkeypatch.setenv("USOOC_MODEL_CACHE", str(tmp_path))
    with pytest.raises(ModelError, match="'myoarmm'.*'myoarm'"):
        resolve_model("myo_sim:myoarmm")


def study_file(folder, model_table):
    path = folder / "edited.toml"
    path.write_text(textwrap.dedent('''\
        duration = 0.5
        nodes = 50
        alphas = [0.5]
        [disturbance]
        joint_force = { joint = "elbow", amplitude = 0.1, onset = 0.2 }
        [noise]
        act_additive = 0.1
        [target]
        qpos = { elbow = 1.0 }
        ''') + model_table)
    return path


def test_a_model_table_is_read_into_the_edited_model(small):
    spec = read(study_file(small.parent, '[model]\nsource = "small.xml"\nkeep_joints = ["elbow"]\nlock = "bent"\n'))
    assert is_edited(spec.model) and spec.model.parent == small.parent / "cache"
    system = spec.system()
    assert system.nq == 1 and list(system.control_names) == ["bi"]


MODEL_TABLE_BAD = {
    "misspelt joint": ('[model]\nsource = "small.xml"\nkeep_joints = ["elbw"]\n', "model.keep_joints", "'elbw'"),
    "unknown posture": ('[model]\nsource = "small.xml"\nkeep_joints = ["elbow"]\nlock = "x"\n', "model.lock", "'x'"),
    "unknown key": ('[model]\nsource = "small.xml"\nkeep_joint = ["elbow"]\n', "model.keep_joint", "keep_joints"),
    "no actuator": ('[model]\nsource = "small.xml"\nkeep_joints = ["elbow", "twist"]\nkeep_actuators = ["bi"]\n',
                    "model.keep_actuators", "'twist'"),
    "model and [model]": ('[model]\nsource = "small.xml"\n', "model: given both", ""),
}


@pytest.mark.parametrize("case", list(MODEL_TABLE_BAD))
def test_a_bad_model_table_exits_2_naming_the_key_and_name(small, capsys, case):
    table, key, name = MODEL_TABLE_BAD[case]
    file = study_file(small.parent, table)
    if case == "model and [model]":
        file.write_text('model = "small.xml"\n' + file.read_text())
    out = small.parent / "out"
    assert main(["study", str(file), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert key in err and name in err and str(file) in err, err
    assert not out.exists()


def test_an_unknown_myo_sim_name_in_a_study_file_exits_2_naming_it(small, capsys):
    pytest.importorskip("myo_sim")
    file = study_file(small.parent, '[model]\nsource = "myo_sim:myoarmm"\n')
    assert main(["study", str(file), "--out", str(small.parent / "out")]) == 2
    err = capsys.readouterr().err
    assert "model.source" in err and "'myoarmm'" in err, err


MYOARM_SHOULDER_ELBOW = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r")


def test_myoarms_shoulder_and_elbow_kept_the_rest_locked():
    myo_sim = pytest.importorskip("myo_sim")
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        source = myo_sim.load_spec("myoarm")
    model = build(source, ModelEdits(keep_joints=MYOARM_SHOULDER_ELBOW, coupled="lock")).compile()
    assert names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt) == list(MYOARM_SHOULDER_ELBOW)
    assert model.nu >= 20 and model.neq == 0  # 37 of its 63 muscles cross the shoulder or the elbow
    assert (model.actuator_gaintype == mujoco.mjtGain.mjGAIN_MUSCLE).all()
    assert time.perf_counter() - start < 20


def test_a_sweep_records_the_edited_model_as_its_copy_in_the_results_folder(small):
    from usooc_mj.fingerprint import file_sha256
    from usooc_mj.sweep import EDITED_MODEL, _prepare
    spec = read(study_file(small.parent, '[model]\nsource = "small.xml"\nkeep_joints = ["elbow"]\nlock = "bent"\n'))
    out = small.parent / "out"
    inputs = _prepare(spec.study(), out, rollouts=2)[-1]
    assert inputs["model"] == str(out.resolve() / EDITED_MODEL)
    assert inputs["model_sha256"] == file_sha256(spec.model)  # the digest of the edited model
