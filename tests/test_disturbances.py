"""ξ's actions and distributions beyond a Bernoulli joint torque (issue 13, section 2): each action
against a second implementation (an equivalent action, or the model recompiled with the changed
parameter), and Gaussian, correlated and discrete ξ on a linear model against Monte Carlo and the
exact ensemble."""

import json
import textwrap

import mujoco
import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj.cli import main
from usooc_mj.disturbances import JointTorque, ModelParameter, SiteForce
from usooc_mj.errors import ModelError
from usooc_mj.mjsystem import MjSystem
from usooc_mj.problem import Discrete, Gaussian
from usooc_mj.profiles import Step
from usooc_mj.solver import solve, solve_ensemble
from usooc_mj.studyfile import StudyFileError, read

ARM = """<mujoco><option timestep="0.001" gravity="0 0 -9.81"/>
  <worldbody><body name="link" pos="0 0 0">
    <joint name="hinge" type="hinge" axis="0 1 0" stiffness="3" damping="0.2"/>
    <inertial pos="0.2 0 0" mass="1.5" diaginertia="0.01 0.02 0.03"/>
    <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" contype="0" conaffinity="0"/>
    <site name="tip" pos="0.4 0 0"/></body></worldbody>
  <actuator><general name="motor" joint="hinge" dyntype="filter" dynprm="0.05" gainprm="4" ctrlrange="-1 1"/>
  </actuator></mujoco>"""


def _points(system, n=7, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(0, 0.5, n), rng.normal(size=(n, system.nx)) * 0.5, rng.uniform(-1, 1, (n, system.nu)))


def _drift(system, xi_value):
    t, x, u = _points(system)
    return system.drift(t, x, u, np.full((len(t), system.nxi), xi_value))


@pytest.fixture
def arm_xml(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text(ARM)
    return path


def test_a_site_force_is_the_joint_torque_its_moment_arm_gives(arm_xml):
    """A force F along −z at the tip of a 0.4 m link lying along x turns the hinge about +y by
    0.4·F (r × F = (0.4, 0, 0) × (0, 0, −F) = (0, 0.4 F, 0))."""
    profile = Step(2.0, onset=0.1)
    by_force = MjSystem(arm_xml, disturbances=[SiteForce("tip", (0, 0, -5.0), profile)])
    by_torque = MjSystem(arm_xml, disturbances=[JointTorque("hinge", lambda t: 0.4 * profile(t))])
    t, _, u = _points(by_force)
    x = np.zeros((len(t), by_force.nx))  # the link along x, at rest
    xi = np.ones((len(t), 1))
    assert np.allclose(by_force.drift(t, x, u, xi), by_torque.drift(t, x, u, xi), atol=1e-10)
    assert not np.allclose(by_force.drift(t, x, u, xi), by_force.drift(t, x, u, 0 * xi))


def _recompiled(path, edit):
    spec = mujoco.MjSpec.from_file(str(path))
    edit(spec)
    out = path.parent / "edited.xml"
    out.write_text(spec.to_xml())
    return MjSystem(out)


@pytest.mark.parametrize("parameter, edit", [
    (ModelParameter("hinge", "stiffness", 1.5), lambda s: setattr(s.joint("hinge"), "stiffness", [4.5, 0, 0])),
    (ModelParameter("hinge", "damping", 0.3), lambda s: setattr(s.joint("hinge"), "damping", [0.5, 0, 0])),
    (ModelParameter("motor", "gain", -1.0), lambda s: setattr(s.actuator("motor"), "gainprm",
                                                               [3.0] + [0.0] * 9)),
    (ModelParameter("link", "mass", 0.75), lambda s: (setattr(s.body("link"), "mass", 2.25),
                                                      setattr(s.body("link"), "inertia", [0.015, 0.03, 0.045]))),
])
def test_an_uncertain_parameter_at_xi_1_is_the_recompiled_model(arm_xml, parameter, edit):
    """ξ = 1 gives the drift of the MJCF compiled with the parameter changed by delta (for a mass,
    its inertia scaled with it); ξ = 0 the nominal model's."""
    uncertain = MjSystem(arm_xml, disturbances=[parameter])
    edited = _recompiled(arm_xml, edit)
    nominal = MjSystem(arm_xml)
    t, x, u = _points(uncertain)
    one, zero = np.ones((len(t), 1)), np.zeros((len(t), 1))
    assert np.allclose(uncertain.drift(t, x, u, one), edited.drift(t, x, u, zero[:, :0]), rtol=1e-9, atol=1e-9)
    assert np.allclose(uncertain.drift(t, x, u, zero), nominal.drift(t, x, u, zero[:, :0]), rtol=1e-12, atol=1e-12)
    assert not np.allclose(uncertain.drift(t, x, u, one), nominal.drift(t, x, u, zero[:, :0]))


def test_an_uncertain_muscle_force_is_the_recompiled_muscle():
    path = mjmodels.path("tendon_arm")
    nominal = MjSystem(path).model
    name = nominal.actuator(0).name
    f0 = float(nominal.actuator_gainprm[0, 2])

    def edit(spec):
        gain, bias = list(spec.actuator(name).gainprm), list(spec.actuator(name).biasprm)
        gain[2], bias[2] = f0 + 10.0, f0 + 10.0
        spec.actuator(name).gainprm, spec.actuator(name).biasprm = gain, bias

    spec = mujoco.MjSpec.from_file(str(path))
    edit(spec)
    edited = spec.compile()
    uncertain = MjSystem(path, disturbances=[ModelParameter(name, "gain", 10.0)])
    t, x, u = _points(uncertain)
    x[:, uncertain.nq + uncertain.nv:] = np.abs(x[:, uncertain.nq + uncertain.nv:]) % 1  # activations in [0, 1]
    x[:, :uncertain.nq] = 0.5
    data = mujoco.MjData(edited)
    expected = []
    for k in range(len(t)):
        data.qpos, data.qvel, data.act, data.ctrl = x[k, :2], x[k, 2:4], x[k, 4:], np.clip(u[k], 0, 1)
        mujoco.mj_forward(edited, data)
        expected.append(np.concatenate([data.qvel, data.qacc, data.act_dot]))
    got = uncertain.drift(t, x, np.clip(u, 0, 1), np.ones((len(t), 1)))
    assert np.allclose(got, expected, rtol=1e-9, atol=1e-9)


def test_a_moving_rest_point_and_an_uncertain_gain_on_one_actuator_are_refused():
    from usooc_mj.studies import wrist
    from usooc_mj.mjsystem import AffineGainReference

    with pytest.raises(ModelError, match="moving rest point and an uncertain gain"):
        MjSystem(mjmodels.path("wrist"), disturbances=[ModelParameter("flexor", "gain", 1.0)],
                 reference=AffineGainReference("wrist", ("flexor", "extensor"), wrist.reference))


def test_distributions_have_their_moments_and_sample_them():
    rng = np.random.default_rng(1)
    g = Gaussian(0.5, mu=(1.0, -1.0), shape=((1.0, 0.6), (0.6, 2.0)))
    assert np.allclose(g.cov, 0.25 * np.array([[1.0, 0.6], [0.6, 2.0]]))
    draws = g.sample(rng, 200_000)
    assert np.allclose(draws.mean(axis=0), g.mean, atol=0.01) and np.allclose(np.cov(draws.T), g.cov, atol=0.01)
    d = Discrete(2.0, values=((0.0,), (1.0,), (3.0,)), probabilities=(0.5, 0.3, 0.2))
    assert d.mean == pytest.approx([2.0 * (0.3 + 0.6)])
    assert d.cov[0, 0] == pytest.approx(4.0 * (0.3 + 1.8 - 0.9 ** 2))
    draws = d.sample(rng, 100_000)[:, 0]
    assert np.allclose([np.mean(draws == v) for v in (0, 2, 6)], (0.5, 0.3, 0.2), atol=0.01)
    with pytest.raises(ValueError, match="summing to 1"):
        Discrete(1.0, values=((0.0,), (1.0,)), probabilities=(0.5, 0.6))
    with pytest.raises(ValueError, match="positive semidefinite"):
        Gaussian(1.0, mu=(0.0, 0.0), shape=((1.0, 2.0), (2.0, 1.0)))
    with pytest.raises(ValueError, match="no finite support"):
        g.support


SLIDER = textwrap.dedent('''\
    model = "slider.xml"
    duration = 0.5
    nodes = 50
    rollouts = 4000
    {sweep}

    [initial]
    act = {{ push = 0.1, pull = 0.1 }}
    sd = 1e-3

    [target]
    qpos = {{ slide = 0.05 }}
    qvel = {{ slide = 0.0 }}

    [disturbance]
    {disturbance}

    [noise]
    act_additive = 0.2

    [cost]
    effort = 1.0
    terminal = {{ qpos = {{ slide = 100.0 }} }}
    ''')


@pytest.fixture
def slider_file(tmp_path):
    (tmp_path / "slider.xml").write_text(mjmodels.path("slider").read_text())

    def write(sweep, disturbance):
        path = tmp_path / "study.toml"
        path.write_text(SLIDER.format(sweep=sweep, disturbance=disturbance))
        return path

    return write


def _check_against_monte_carlo(path, tmp_path, values):
    """The predicted sd of the slide at T against 4000 trials: the model is linear with state-
    independent noise, so the prediction is exact up to sampling (a sample sd's error ≈ sd/√(2n)
    = 1.1 % for a Gaussian outcome; 5 % allows for the mixtures' heavier tails)."""
    out = tmp_path / "out"
    assert main(["study", str(path), "--out", str(out)]) == 0
    records = json.loads((out / "summary.json").read_text())["records"]
    assert [r["alpha"] for r in records] == values
    for r in records:
        assert r["converged"]
        assert r["montecarlo"]["slide_T_sd"] == pytest.approx(r["predicted"]["slide_T_sd"], rel=0.05)
    return records


def test_a_gaussian_xi_on_a_linear_model_is_exact(slider_file, tmp_path):
    path = slider_file("sds = [0.0, 1.0]", "distribution = \"gaussian\"\nmean = [0.5]\n"
                                           "joint_force = { joint = \"slide\", amplitude = 1.0, onset = 0.2 }")
    records = _check_against_monte_carlo(path, tmp_path, [0.0, 1.0])
    assert records[1]["predicted"]["slide_T_sd"] > 1.5 * records[0]["predicted"]["slide_T_sd"]  # ξ's spread shows


@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
def test_two_correlated_components_each_with_its_action(slider_file, tmp_path):
    """ξ = (ξ1, ξ2) Gaussian with correlation 0.8: a step on the joint at 0.1 s and a site-free
    ramp at 0.3 s, Σ a full matrix."""
    path = slider_file("sds = [1.0]", textwrap.dedent('''\
        distribution = "gaussian"
        mean = [0.0, 0.0]
        shape = [[1.0, 0.8], [0.8, 1.0]]
        [[disturbance.component]]
        joint_force = { joint = "slide", amplitude = 0.5, onset = 0.1 }
        [[disturbance.component]]
        joint_force = { joint = "slide", amplitude = -0.5, onset = 0.3, profile = "ramp", rise = 0.1 }'''))
    spec = read(path)
    assert spec.study().disturbance_onset == pytest.approx(0.1)
    assert np.allclose(spec.problem(1.0).xi.cov, [[1.0, 0.8], [0.8, 1.0]])
    _check_against_monte_carlo(path, tmp_path, [1.0])


def test_a_discrete_xi_is_solved_exactly_by_the_ensemble(slider_file):
    """Noise-free and linear, Problem 1's moments are the ensemble's exactly: the two transcriptions
    reach the same cost for a ξ with three values (to the solver's tolerance)."""
    path = slider_file("scales = [1.0]", "distribution = \"discrete\"\nvalues = [0.0, 1.0, -2.0]\n"
                                         "probabilities = [0.5, 0.3, 0.2]\n"
                                         "joint_force = { joint = \"slide\", amplitude = 1.0, onset = 0.2 }")
    problem = read(path).problem(1.0, noise_free=True)
    assert np.allclose(problem.xi.support[:, 0], [0.0, 1.0, -2.0])
    moments, ensemble = solve(problem), solve_ensemble(problem)
    assert moments.converged and ensemble.converged
    assert ensemble.cost == pytest.approx(moments.cost, rel=1e-6)
    assert np.allclose(ensemble.P[-1], moments.P[-1], atol=1e-8)


def test_a_restoring_position_field_is_a_stiffer_joint(slider_file):
    """A study file's position_field F_x = −20·ξ·x at the cart's site (on the slide's axis, x = q)
    is the slide joint's stiffness raised by 20 N/m at ξ = 1 (ModelParameter, a second way to the
    same dynamics); a divergent one (+20) lowers it."""
    for stiffness in (-20.0, 20.0):
        path = slider_file("alphas = [1.0]", f'position_field = {{ site = "cart", stiffness = {stiffness}, '
                                             'force = "x", position = "x" }')
        system = read(path).problem(1.0).dynamics.system
        stiffer = MjSystem(mjmodels.path("slider"), [ModelParameter("slide", "stiffness", -stiffness)])
        t, x, u = _points(system)
        xi = np.ones((len(t), 1))
        assert np.allclose(system.drift(t, x, u, xi), stiffer.drift(t, x, u, xi), atol=1e-10)
        assert not np.allclose(system.drift(t, x, u, xi), system.drift(t, x, u, 0 * xi))


@pytest.mark.parametrize("sweep, disturbance, word", [
    ("alphas = [0.5]", 'distribution = "gaussian"\njoint_force = { joint = "slide", amplitude = 1.0 }', "sds"),
    ("sds = [-1.0]", 'distribution = "gaussian"\njoint_force = { joint = "slide", amplitude = 1.0 }', "sds"),
    ("alphas = [0.5]", 'distribution = "poisson"\njoint_force = { joint = "slide", amplitude = 1.0 }',
     "disturbance.distribution"),
    ("scales = [1.0]", 'distribution = "discrete"\nvalues = [0.0, 1.0]\nprobabilities = [0.5, 0.6]\n'
                       'joint_force = { joint = "slide", amplitude = 1.0 }', "disturbance.probabilities"),
    ("alphas = [0.5]", 'parameter = { joint = "slide", attribute = "mass", delta = 1.0 }', "disturbance.parameter.body"),
    ("alphas = [0.5]", 'parameter = { body = "nobody", attribute = "mass", delta = 1.0 }', "nobody"),
    ("alphas = [0.5]", 'site_force = { site = "tip", direction = [0, 0, 0], amplitude = 1.0 }',
     "disturbance.site_force.direction"),
    ("alphas = [0.5]", 'joint_force = { joint = "slide", amplitude = 1.0 }\n'
                       'velocity_field = { site = "s", gain = 1.0, force = "x", velocity = "y" }', "disturbance"),
    ("alphas = [0.5]", 'position_field = { site = "cart", stiffness = 1.0, force = "x", position = "w" }',
     "disturbance.position_field.position"),
])
def test_bad_disturbances_are_refused_naming_the_key(slider_file, sweep, disturbance, word):
    with pytest.raises(StudyFileError, match=word):
        read(slider_file(sweep, disturbance))
