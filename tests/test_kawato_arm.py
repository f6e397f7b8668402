"""mjmodels/kawato_arm.xml against Katayama & Kawato's (1993) equations, typed here from the
parameters (../shared/notes/kawato-arm.md; issue 39), never read back from MuJoCo."""

import math

import mujoco
import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj.errors import ModelError
from usooc_mj.mjsystem import MjSystem

# moment arms (m; rows: shoulder flexor, extensor, elbow flexor, extensor, two-joint flexor, extensor)
A = 0.01 * np.array([[4.0, 0], [-4.0, 0], [0, 2.5], [0, -2.5], [2.8, 3.5], [-2.8, -3.5]])
R = 0.01 * np.array([3.491, 3.491, 2.182, 2.182, 5.498, 5.498])  # rest-length shift per unit command (m)
K0, K1 = 810.8, 1621.6        # N/m
B0, B1 = 54.1, 108.1          # N·s/m
Q0 = np.radians([45.0, 70.0])  # the standard posture, where the muscles are slack at a = 0 (the model's choice)
I1, I2, M2, L1, LC2 = 0.0477, 0.0588, 1.44, 0.30, 0.21


@pytest.fixture(scope="module")
def arm():
    return MjSystem(mjmodels.path("kawato_arm"))


def tension(q, q_dot, a):
    """T = k(a)(A q0 − A q + r a) − b(a) A q' per muscle (N)."""
    return (K0 + K1 * a) * (A @ Q0 - A @ q + R * a) - (B0 + B1 * a) * (A @ q_dot)


def test_mass_matrix_is_the_published_one():
    """M11 = I1 + I2 + m2 l1² + 2 m2 l1 lc2 cos q2, M12 = I2 + m2 l1 lc2 cos q2, M22 = I2."""
    m = mujoco.MjModel.from_xml_path(str(mjmodels.path("kawato_arm")))
    d = mujoco.MjData(m)
    for q in (Q0, np.radians([10.0, 130.0])):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        M = np.zeros((2, 2))
        mujoco.mj_fullM(m, d, M)
        c = M2 * L1 * LC2 * math.cos(q[1])
        np.testing.assert_allclose(M, [[I1 + I2 + M2 * L1 ** 2 + 2 * c, I2 + c], [I2 + c, I2]], rtol=1e-6)


@pytest.mark.parametrize("a, K_issue, B_issue", [
    (0.0, [[3.866, 1.589], [1.589, 3.000]], None),
    (0.5, None, [[0.516, 0.212], [0.212, 0.400]]),
    (1.0, None, None)])
def test_joint_stiffness_and_viscosity_are_the_muscles_through_their_moment_arms(arm, a, K_issue, B_issue):
    """K = Aᵀ diag(k(a)) A and B = Aᵀ diag(b(a)) A at equal activations, by finite differences of
    MuJoCo's actuator torque in q and q' (issue 39's figures where it gives them)."""
    x = np.concatenate([Q0, [0.0, 0.0], np.full(6, a)])
    K = arm.joint_stiffness(np.zeros(1), x[None])[0]
    np.testing.assert_allclose(K, A.T @ np.diag(np.full(6, K0 + K1 * a)) @ A, rtol=1e-5)
    eps = 1e-6
    plus, minus = np.tile(x, (2, 1)), np.tile(x, (2, 1))
    plus[[0, 1], [2, 3]] += eps
    minus[[0, 1], [2, 3]] -= eps
    Bm = -(arm.actuator_torque(np.zeros(2), plus) - arm.actuator_torque(np.zeros(2), minus)).T / (2 * eps)
    np.testing.assert_allclose(Bm, A.T @ np.diag(np.full(6, B0 + B1 * a)) @ A, rtol=1e-5)
    if K_issue is not None:
        np.testing.assert_allclose(K, K_issue, atol=1e-3)
    if B_issue is not None:
        np.testing.assert_allclose(Bm, B_issue, atol=1e-3)


def test_torque_and_acceleration_follow_the_muscle_equation_with_its_squared_term(arm):
    """At random states and unequal activations, τ = Aᵀ T with T's k1 r a² term (which MuJoCo's
    affine gain cannot write and MjSystem applies), and the drift's q'' = M⁻¹ τ."""
    rng = np.random.default_rng(3)
    m = arm.model
    d = mujoco.MjData(m)
    for _ in range(5):
        q, q_dot, a = rng.uniform(0, 2, 2), rng.normal(size=2), rng.uniform(0, 1, 6)
        x = np.concatenate([q, q_dot, a])
        tau = A.T @ tension(q, q_dot, a)
        np.testing.assert_allclose(arm.actuator_torque(np.zeros(1), x[None])[0], tau, rtol=1e-6, atol=1e-6)
        d.qpos[:], d.qvel[:] = q, q_dot
        mujoco.mj_forward(m, d)
        M = np.zeros((2, 2))
        mujoco.mj_fullM(m, d, M)
        qacc = arm.drift(np.zeros(1), x[None], np.zeros((1, 6)), np.zeros((1, 0)))[0, 2:4]
        np.testing.assert_allclose(qacc, np.linalg.solve(M, tau - d.qfrc_bias), rtol=1e-6, atol=1e-6)
    # the squared term is not small: at the standard posture, at rest, with the flexors at 0.8 and
    # the extensors at 0.2, leaving it out changes the torque by more than 1 N·m
    a = np.array([0.8, 0.2, 0.8, 0.2, 0.8, 0.2])
    x = np.concatenate([Q0, [0, 0], a])
    without_square = A.T @ (K0 * R * a)
    assert np.abs(arm.actuator_torque(np.zeros(1), x[None])[0] - without_square).max() > 1.0


def _edited(tmp_path, text, gainprm3="-56.610056"):
    xml = mjmodels.path("kawato_arm").read_text()
    xml = xml.replace('data="shoulder_flexor shoulder_extensor elbow_flexor elbow_extensor biarticular_flexor '
                      'biarticular_extensor"', f'data="{text}"')
    xml = xml.replace('gainprm="-79.249094 -1621.6 -108.1 -56.610056"', f'gainprm="-79.249094 -1621.6 -108.1 {gainprm3}"')
    path = tmp_path / "edited.xml"
    path.write_text(xml)
    return path


@pytest.mark.parametrize("text, gainprm3, named", [
    ("shoulder_flexor no_such_muscle", "-56.610056", "no_such_muscle"),
    ("shoulder_flexor", "0", "shoulder_flexor")])
def test_a_bad_activation_gain_list_is_refused_by_name(tmp_path, text, gainprm3, named):
    with pytest.raises(ModelError, match=named):
        MjSystem(_edited(tmp_path, text, gainprm3))


@pytest.fixture(scope="module")
def full_sweep(tmp_path_factory):
    """The default study under Problem 1: 31 α, N = 75, warm along α, 1000 trials each (4 min 19 s
    on two cores)."""
    from usooc_mj.studies import kawato_arm
    from usooc_mj.sweep import run

    return run(kawato_arm.STUDY, tmp_path_factory.mktemp("kawato_full"), progress=lambda msg: None)


@pytest.mark.slow
def test_full_sweep_converges_reaches_forward_and_co_contracts_under_uncertainty(full_sweep):
    """Issue 39: every α converges and is replayed 1000 times, the mean hand path goes no more than
    5 mm backwards, and the index a_f + a_e and the co-contraction at the α nearest 0.2 and at 0.5
    exceed their values at α = 0 and α = 1 (Fig 3)."""
    for r in full_sweep:
        assert r["converged"], (r["alpha"], r["solver_status"])
        assert r["montecarlo"]["n"] >= 1000
        assert r["hand_backward_mm"] <= 5.0, r["alpha"]
    rec = {r["alpha"]: r for r in full_sweep}
    for key in ("mean_stiffness", "mean_cocontraction"):
        for alpha in (min(rec, key=lambda a: abs(a - target)) for target in (0.2, 0.5)):  # Chebyshev α
            assert rec[alpha][key] > max(rec[0.0][key], rec[1.0][key]), (key, alpha)
