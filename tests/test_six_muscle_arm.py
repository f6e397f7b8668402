"""mjmodels/six_muscle_arm.xml is what its header says: a gallery-style model (MuJoCo's default
<muscle>, no keyframes, a 2-5 ms timestep, a sphere among the wraps) whose moment arms have the
anatomical signs and no jumps over the joint ranges, and whose extensors are wrapped, with the
wrap's radius as moment arm, over the reach of studies/six_muscle_reach.toml."""

import mujoco
import numpy as np
import pytest

from usooc_mj import mjmodels

FLEXES = {"SF": {"shoulder"}, "SE": set(), "EF": {"elbow"}, "EE": set(), "BF": {"shoulder", "elbow"}, "BE": set()}
CROSSES = {"SF": {"shoulder"}, "SE": {"shoulder"}, "EF": {"elbow"}, "EE": {"elbow"},
           "BF": {"shoulder", "elbow"}, "BE": {"shoulder", "elbow"}}
F0 = {"SF": 700, "SE": 382, "EF": 572, "EE": 445, "BF": 159, "BE": 318}  # N, Van Wouwe et al. 2022, Table 3


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(mjmodels.path("six_muscle_arm")))


def moment_arms(model, q, dq=1e-7):
    """(2, nu) m: −∂(tendon length)/∂q at posture q, by forward differences of MuJoCo's lengths."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    length = data.actuator_length.copy()
    arms = np.empty((2, model.nu))
    for j in range(2):
        data.qpos[:] = q
        data.qpos[j] += dq
        mujoco.mj_forward(model, data)
        arms[j] = -(data.actuator_length - length) / dq
    return arms


def test_written_as_the_gallery_writes_models(model):
    assert model.nkey == 0 and 0.002 <= model.opt.timestep <= 0.005
    for i in range(model.nu):
        name = model.actuator(i).name
        assert model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_MUSCLE
        np.testing.assert_array_equal(model.actuator_dynprm[i, :3], [0.01, 0.04, 0.0])  # MuJoCo's defaults
        assert model.actuator_gainprm[i, 2] == F0[name]
    wrapped = {model.wrap_objid[w] for w in range(model.nwrap) if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SPHERE}
    assert wrapped and all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE for g in wrapped)


def test_moment_arms_have_their_signs_and_no_jumps_over_the_joint_ranges(model):
    joints = ["shoulder", "elbow"]
    names = [model.actuator(i).name for i in range(model.nu)]
    for j, joint in enumerate(joints):
        other = np.radians([33.0, 105.0])[1 - j]  # mid-reach
        grid = np.linspace(*model.jnt_range[j], 301)  # steps of 0.5°
        arms = np.array([moment_arms(model, [q, other] if j == 0 else [other, q])[j] for q in grid])
        for i, name in enumerate(names):
            if joint not in CROSSES[name]:
                assert np.all(np.abs(arms[:, i]) < 1e-6), (name, joint)
                continue
            sign = 1 if joint in FLEXES[name] else -1
            assert np.all(sign * arms[:, i] > 0.003), (name, joint)  # ≥ 3 mm of moment arm everywhere
            # a dropped or flipped wrap jumps by centimetres; smooth arms change < 1.5 mm per 0.5°
            assert np.max(np.abs(np.diff(arms[:, i]))) < 1.5e-3, (name, joint)


@pytest.mark.parametrize("muscle, joint, wrap", [("SE", "shoulder", "shoulder_wrap"), ("BE", "shoulder", "shoulder_wrap"),
                                                 ("EE", "elbow", "elbow_wrap"), ("BE", "elbow", "elbow_sphere")])
def test_the_extensors_stay_wrapped_over_the_reach(model, muscle, joint, wrap):
    """A string wrapped on a circle coaxial with the hinge has the circle's radius as moment arm."""
    radius = model.geom_size[model.geom(wrap).id, 0]
    i, j = model.actuator(muscle).id, ["shoulder", "elbow"].index(joint)
    for qs in np.radians([20.0, 33.0, 46.0]):
        for qe in np.radians([82.0, 105.0, 129.0]):
            assert -moment_arms(model, [qs, qe])[j, i] == pytest.approx(radius, abs=1e-6)
