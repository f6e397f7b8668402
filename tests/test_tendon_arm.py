"""The tendon arm (mjmodels/tendon_arm.xml): MuJoCo's <muscle> actuators, their curvature in u, a USOOC
reach that converges, and the replay of control noise through the muscles' activations."""

import dataclasses
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
from usooc_mj.mjsystem import MjSystem
from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.problem import Bernoulli
from usooc_mj.solver import initial_guess, solve
from usooc_mj.studies import tendon_arm


@pytest.fixture(scope="module")
def xml():
    return ET.parse(mjmodels.path("tendon_arm")).getroot()


def test_the_model_has_one_activation_per_muscle_element_of_its_xml(xml):
    """Sizes from the MJCF text itself: one ctrl and one activation per <muscle>, one qpos and qvel per
    <joint>; each muscle has MuJoCo's muscle dynamics with the default time constants (0.01, 0.04) s
    (MuJoCo's documentation of <muscle> timeconst), none written in the file."""
    muscles, joints = xml.findall("./actuator/muscle"), xml.findall(".//body/joint")
    assert len(muscles) == 4 and not xml.findall("./actuator/general")
    assert all("timeconst" not in m.attrib for m in muscles)
    system = MjSystem(mjmodels.path("tendon_arm"))
    assert (system.nq, system.nv, system.na, system.nu) == (len(joints), len(joints), len(muscles), len(muscles))
    assert system.nx == 2 * len(joints) + len(muscles)
    assert system.control_names == [m.get("name") for m in muscles]
    m = system.model
    assert np.all(m.actuator_dyntype == int(mujoco.mjtDyn.mjDYN_MUSCLE))
    np.testing.assert_array_equal(m.actuator_dynprm[:, :2], np.tile([0.01, 0.04], (4, 1)))
    np.testing.assert_array_equal(system.ctrl_lo, 0.0)
    np.testing.assert_array_equal(system.ctrl_hi, 1.0)


def test_every_muscle_tendon_wraps_a_cylinder_on_the_side_of_a_sidesite(xml):
    geoms = {g.get("name"): g for g in xml.iter("geom")}
    for tendon in xml.findall("./tendon/spatial"):
        wraps = tendon.findall("geom")
        assert len(wraps) == 1, tendon.get("name")
        assert geoms[wraps[0].get("geom")].get("class") == "wrap"  # type="cylinder" in that class
        assert wraps[0].get("sidesite")
    m = mujoco.MjModel.from_xml_path(str(mjmodels.path("tendon_arm")))
    wrap_geoms = [m.wrap_objid[w] for w in range(m.nwrap) if m.wrap_type[w] == int(mujoco.mjtWrap.mjWRAP_CYLINDER)]
    assert len(wrap_geoms) == 4
    assert all(m.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_CYLINDER) for g in wrap_geoms)


def test_moment_arms_have_the_muscles_signs_over_the_joint_ranges():
    """Flexors flex (moment arm −∂L/∂q > 0) and extensors extend, each on its own joint only, at every
    posture of a 10° grid over the joint ranges; a wrap that MuJoCo dropped would show as a sign flip."""
    m = mujoco.MjModel.from_xml_path(str(mjmodels.path("tendon_arm")))
    d = mujoco.MjData(m)
    R = np.zeros((m.nu, m.nv))
    joint = {"shoulder": 0, "elbow": 1}
    for qs in np.deg2rad(np.arange(-20, 151, 10)):
        for qe in np.deg2rad(np.arange(0, 151, 10)):
            d.qpos[:] = qs, qe
            mujoco.mj_fwdPosition(m, d)
            mujoco.mju_sparse2dense(R, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
            for i in range(m.nu):
                name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
                j = joint[name.split("_")[0]]
                arm = -R[i, j] if "flexor" in name else R[i, j]
                assert arm > 0.015, (name, np.rad2deg([qs, qe]), R[i])  # ≥ the smallest cylinder, 1.9 cm
                assert abs(R[i, 1 - j]) < 1e-12  # mono-articular


def test_muscle_activation_is_curved_in_u_and_the_fd_hessian_has_that_curvature(rng):
    """MuJoCo's muscle activation ȧ = (u − a)/τ(u − a, a) is nonlinear in u (tausmooth blends its two
    time constants over |u − a| < 0.1): the symmetric second difference of ȧ_j in u_j is non-zero, and
    the u_j–u_j entry of `FiniteDifferenceDynamics.taylor`'s Hessian of ȧ_j equals a direct second
    difference of MuJoCo's own mju_muscleDynamics (a second, independent path to the same number)."""
    system = MjSystem(mjmodels.path("tendon_arm"))
    dyn = FiniteDifferenceDynamics(system)
    n = 8
    q0 = system.model.key_qpos[0]
    x = np.column_stack([q0 + rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(-1, 1, (n, 2)), rng.uniform(0.05, 0.5, (n, 4))])
    u = np.clip(x[:, 4:] + rng.uniform(-0.08, 0.08, (n, 4)), 0.01, 0.99)  # inside the blend
    t, xi = np.zeros(n), np.zeros((n, 0))
    pattern = dyn.curvature_pattern(t, x, u, xi)
    _, _, H = dyn.taylor(t, x, u, xi, pattern)
    prm = system.model.actuator_dynprm[:, :3]
    h = 1e-3
    for j in range(4):
        act, ctrl = 4 + j, 8 + j  # z = (q (2), q̇ (2), act (4), u (4))
        entry = np.flatnonzero((pattern.out == act) & (pattern.a == ctrl) & (pattern.b == ctrl))
        assert entry.size == 1
        dyn_ = [[mujoco.mju_muscleDynamics(ui + s, ai, prm[j]) for s in (h, 0.0, -h)] for ui, ai in zip(u[:, j], x[:, act])]
        direct = np.array([(p - 2 * c + m) / h**2 for p, c, m in dyn_])
        # 1/s: of order 1/(τ·0.1), τ = 5-40 ms, through zero where the blend has its inflection
        assert np.count_nonzero(np.abs(direct) > 10.0) >= n // 2
        # measured: ≤ 6e-4 relative (the O(h²) truncation of the direct difference at h = 1e-3)
        np.testing.assert_allclose(H[:, entry[0]], direct, rtol=2e-3, atol=0.5)


COARSE = 20  # intervals of the reduced grid (h = 30 ms): the study's coarse start


@pytest.fixture(scope="module")
def reach():
    """The study's reach at α = 0 on the reduced grid, solved cold from the study's guess with P held
    by its Cholesky factor (as the study's first α is: README, "Start of the solver")."""
    problem = tendon_arm.problem(0.0, nodes=COARSE)
    solution = solve(problem, guess=tendon_arm.guess(problem), ipopt=dict(tendon_arm.STUDY.solver.solver_options),
                     covariance="cholesky", max_iter=500)
    return problem, solution


def test_a_usooc_reach_with_control_noise_on_the_muscles_converges(reach):
    problem, solution = reach
    assert solution.converged, (solution.solver_status, solution.iterations)
    q_T = [problem.terminal_mean[i] for i in range(2)]
    np.testing.assert_allclose(solution.m[-1, :2], q_T, atol=1e-6)
    assert np.all(solution.u >= -1e-8) and np.all(solution.u <= 1 + 1e-8)


def test_control_noise_replayed_through_the_activations_has_the_linearised_variance(reach):
    """Control noise only (σm = 2 %, no activation noise, ξ ≡ 0, P0 = 0) along the reach's mean and
    command: the Monte Carlo variance of q(T) over n = 1000 trials against P(T) of Eq. 3 integrated
    along the same path at the model's 0.5 ms (`solver.initial_guess` with the path), whose G is
    B·σm·u with B from MuJoCo's muscle activation. The sampling error of a variance from n Gaussian
    trials is var·√(2/(n − 1)) (4.5 % here); the tolerance is 4 of those. Measured: ratios 1.03,
    1.02 at N = 60. Without the noise on the activations the replayed variance would be zero."""
    problem, solution = reach
    noise = MotorNoise(ctrl_multiplicative=0.02)
    quiet = dataclasses.replace(tendon_arm.problem(0.0, nodes=COARSE, noise=noise), P0=np.zeros((8, 8)))
    steps = int(round((solution.t[1] - solution.t[0]) / tendon_arm.system().model.opt.timestep))
    _, P, _, _ = initial_guess(quiet, substeps=steps, path=(solution.m, solution.u))
    mc = replay_mujoco(tendon_arm.system(), noise, solution, Bernoulli(0.0), quiet.m0, quiet.P0, 1000, seed=0)
    predicted, sampled = P[-1].diagonal()[:2], mc.final[:, :2].var(axis=0, ddof=1)
    se = predicted * np.sqrt(2 / (mc.n - 1))
    assert np.all(np.abs(sampled - predicted) < 4 * se), (sampled, predicted)
