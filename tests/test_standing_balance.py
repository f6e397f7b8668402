"""The standing-balance study of paper 001 (studies/standing_balance): the MJCF holds Table 1's muscles
as compiled by MuJoCo, the short-range stiffness adds Eq. 11's stiffness and nothing else, the
stationary problem at the lowest noise level converges to a stable closed loop with co-contraction
and the optimal split of the two cues, and a Monte Carlo replay of the control law in MuJoCo finds
the predicted sway."""

import dataclasses

import mujoco
import numpy as np
import pytest

from usooc_mj.feedback import Feedback
from usooc_mj.studies import standing_balance as sb

# Table 1 of paper 001: F_ISO (N), l_T^s (m), l_M^o (m), α (rad), β; soleus then tibialis anterior
TABLE_1 = {"soleus": (5137.0, 0.2514, 0.0528, 0.4364, 0.01),
           "tibialis_anterior": (3000.0, 0.2228, 0.1028, 0.0873, 0.01)}
MOMENT_ARM = {"soleus": 0.05, "tibialis_anterior": -0.04}  # m: dL/dq, + plantarflexor (header)
LOWEST = sb.TRANSLATION_LEVELS[0]


def _state(system, q, act=(0.0, 0.0), qdot=0.0):
    model = system.model
    data = mujoco.MjData(model)
    data.qpos[0], data.qvel[0], data.act[:] = q, qdot, act
    mujoco.mj_forward(model, data)
    return data


def test_model_compiles_table_1():
    """Every Table 1 number where the header says it went, as MuJoCo compiled it: F0 = F_ISO cos α,
    lengthrange = l_T^s + (0.75, 1.05)·l_M^o cos α (so L0 = l_M^o cos α), the tendons' damping
    F_ISO β/(10 l_M^o); the 150 ms filter activation, vmax 10, the 70 kg point at 1 m, gravity on."""
    system = sb.system()
    m = system.model
    assert system.control_names == list(sb.MUSCLES)
    for i, name in enumerate(sb.MUSCLES):
        F_iso, l_ts, l_opt, alpha, beta = TABLE_1[name]
        L0 = l_opt * np.cos(alpha)
        assert m.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_MUSCLE
        assert m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_MUSCLE
        assert m.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_FILTER and m.actuator_dynprm[i, 0] == 0.15
        assert m.actuator_gainprm[i, 2] == pytest.approx(F_iso * np.cos(alpha), abs=1e-3)
        np.testing.assert_allclose(m.actuator_lengthrange[i], l_ts + np.array([0.75, 1.05]) * L0, atol=1e-7)
        np.testing.assert_array_equal(m.actuator_gainprm[i, :9], m.actuator_biasprm[i, :9])
        assert m.actuator_gainprm[i, 6] == 10.0  # vmax, in L0/s
        tendon = m.actuator_trnid[i, 0]
        assert m.tendon_damping[tendon] == pytest.approx(F_iso * beta / (10 * l_opt), rel=1e-6)
    assert m.body_mass[1] == 70.0 and m.body_ipos[1] == pytest.approx([0, 0, 1.0])
    assert m.opt.gravity == pytest.approx([0, 0, -9.81])
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "upright")
    assert key >= 0 and m.key_qpos[key, 0] == 0.0


def test_paths_give_the_stated_moment_arms_and_upright_fibre_length():
    """Constant moment arms 5 cm (soleus) and 4 cm (tibialis) over ±15°, and both fibres at 0.9 of
    their optimal length at the upright (L̃ = (L − l_T^s)/(l_M^o cos α))."""
    system = sb.system()
    h = 1e-6
    for q in np.radians([-15.0, 0.0, 15.0]):
        arm = (_state(system, q + h).actuator_length - _state(system, q - h).actuator_length) / (2 * h)
        np.testing.assert_allclose(arm, [MOMENT_ARM[n] for n in sb.MUSCLES], atol=1e-7)
    length = _state(system, 0.0).actuator_length
    for i, name in enumerate(sb.MUSCLES):
        F_iso, l_ts, l_opt, alpha, _ = TABLE_1[name]
        assert (length[i] - l_ts) / (l_opt * np.cos(alpha)) == pytest.approx(0.9, abs=1e-6)


def test_short_range_stiffness_adds_eq_11_and_nothing_else():
    """At the upright, for each muscle at full activation: the Hill muscle's torque, damping and the
    torque's response to activation unchanged, and its stiffness raised by Eq. 11's r²·k_SRS·F_ISO/l_M^o
    (along a rigid tendon with fixed pennation cos α cancels), for k_SRS = 1 and the per-metre reading."""
    hill = sb.system("hill")
    h = 1e-6
    for model in ("srs", "srs_per_metre"):
        srs = sb.system(model)
        for i, name in enumerate(sb.MUSCLES):
            F_iso, _, l_opt, _, _ = TABLE_1[name]
            act = np.eye(2)[i]
            torque = {}
            for label, s in (("hill", hill), ("srs", srs)):
                T = lambda q=0.0, v=0.0, a=act: _state(s, q, a, v).qfrc_actuator[0]  # noqa: E731
                torque[label] = (T(), -(T(q=h) - T(q=-h)) / (2 * h), -(T(v=h) - T(v=-h)) / (2 * h),
                                 (T(a=act * (1 + h)) - T(a=act * (1 - h))) / (2 * h))
            k = sb.MODELS[model][i]
            extra = MOMENT_ARM[name] ** 2 * k * F_iso / l_opt
            assert torque["srs"][0] == pytest.approx(torque["hill"][0], rel=1e-9)
            assert torque["srs"][1] == pytest.approx(torque["hill"][1] + extra, rel=1e-5)
            assert torque["srs"][2] == pytest.approx(torque["hill"][2], rel=1e-5)
            assert torque["srs"][3] == pytest.approx(torque["hill"][3], rel=1e-6)


def test_platform_translation_is_the_fictitious_torque():
    """σ_SS,trans → joint-torque noise m·l·σ (N·m/√Hz), beside Table 2's activation noise."""
    noise = sb.noise(0.07)
    assert noise.joint_additive == pytest.approx(70.0 * 1.0 * 0.07)
    assert noise.act_additive == 0.01 and noise.ctrl_additive == noise.ctrl_multiplicative == 0.0


@pytest.fixture(scope="module")
def lowest():
    """The healthy model with short-range stiffness (k_SRS = 1) at the lowest translation level."""
    problem = sb.problem(LOWEST, "srs")
    sol = sb.solve(problem)
    return problem, sol


def test_lowest_level_converges_to_a_stable_closed_loop(lowest):
    """Converged, the mean upright and at rest, Ā = A + BKS stable (what the Cholesky-held P
    certifies), and P solves the Lyapunov equation there (stationary_covariance)."""
    from usooc_mj.solver import stationary_covariance

    problem, sol = lowest
    assert sol.converged, sol.solver_status
    assert sol.m[0, sb.ANGLE] == 0.0 and sol.m[0, sb.VELOCITY] == 0.0
    A_cl, _, _ = sb.closed_loop(problem, sol)
    assert np.max(np.linalg.eigvals(A_cl).real) < -0.5
    P = stationary_covariance(problem, sol.m[0], sol.u[0], sol.K[0])
    np.testing.assert_allclose(sol.P[0], P, rtol=1e-4, atol=1e-10)
    r = sb.measures(problem, sol)
    assert 0.2 < r["sway_sd_deg"] < 0.5  # 001: noise chosen for "~0.3°" unperturbed sway


def test_cocontraction_is_part_of_the_optimum(lowest):
    """Both mean activations > 0 at the optimum (torque balance: a_TA/a_SOL = the ratio of their
    isometric torques), and holding them at 0 (no co-contraction, `fixed`) costs more effort: 001's
    "co-contraction as minimal effort strategy that complements sensorimotor feedback control"."""
    problem, sol = lowest
    r = sb.measures(problem, sol)
    assert r["cocontraction"] > 1e-4
    relaxed = dataclasses.replace(problem, fixed={**problem.fixed, sb.ACT_SOL: 0.0, sb.ACT_TA: 0.0})
    no_cocontraction = sb.solve(relaxed)
    assert no_cocontraction.converged
    assert no_cocontraction.cost > sol.cost * (1 + 1e-5)


def test_cues_share_the_load_as_the_inverse_of_their_noises(lowest):
    """The two cues sense the same states (the platform does not rotate), so the optimal split is the
    fusion of two measurements: K_prop = K Σ_v (Σ_p + Σ_v)⁻¹, a proprioceptive share of 0.9 for Table
    2's noises; and sensing (q, q') once with the fused noise (Σ_p⁻¹ + Σ_v⁻¹)⁻¹, solved from scratch,
    reaches the same optimum (cost, and the gain K_prop + K_vest)."""
    problem, sol = lowest
    K = sol.K[0]
    prop, vest = np.array(sb.PROPRIOCEPTIVE_NOISE), np.array(sb.VESTIBULAR_NOISE)
    total = K[:, :2] + K[:, 2:]
    np.testing.assert_allclose(K[:, :2], total * vest / (prop + vest), rtol=1e-4, atol=1e-6)
    assert sb.measures(problem, sol)["proprioceptive_share"] == pytest.approx(0.9, abs=1e-5)
    fused = Feedback(states=(sb.ANGLE, sb.VELOCITY), noise=prop * vest / (prop + vest), constant=True)
    once = sb.solve(dataclasses.replace(problem, feedback=fused))  # cold, from the study's own start
    assert once.converged
    assert once.cost == pytest.approx(sol.cost, rel=1e-5)
    np.testing.assert_allclose(once.K[0], total, rtol=1e-3, atol=1e-4)


def test_monte_carlo_finds_the_predicted_sway(lowest):
    """400 trials of the control law in MuJoCo (1 ms steps, the nonlinear muscles) over 3 s from x ~
    N(x̄, P): the sway sd pooled over the grid within 10 % of the predicted one. Its standard error here
    is about 2 % (1.4 % at the README's 1000 trials over 4 s), so 10 % is more than 4 SE; no trial falls."""
    problem, sol = lowest
    mc = sb.montecarlo(problem, sol, rollouts=400, seed=3, horizon=3.0)
    predicted = np.sqrt(sol.P[0, sb.ANGLE, sb.ANGLE]) / sb.DEG
    assert mc["mc_sway_sd_se_deg"] < 0.025 * predicted
    assert mc["mc_sway_sd_deg"] == pytest.approx(predicted, rel=0.10)
    assert abs(mc["mc_mean_deg"]) < 0.1 * predicted
    assert mc["mc_fallen"] == 0.0


def test_nonnegative_activations_force_cocontraction(lowest):
    """Beyond paper 001: with chance constraints ā − 2 sd(a) ≥ 0 on both activations (a muscle pulls,
    never pushes, with probability ≈ 97.7 %) the optimum co-contracts over fifty times more, the
    constraints bind, the loop stays stable and the effort rises."""
    free_problem, free = lowest
    problem = sb.problem(LOWEST, "srs", activation_gamma=2.0)
    sol = sb.solve(problem)
    assert sol.converged, sol.solver_status
    r = sb.measures(problem, sol)
    for a, sd in ((r["a_sol"], r["sd_a_sol"]), (r["a_ta"], r["sd_a_ta"])):
        assert a - 2 * sd == pytest.approx(0.0, abs=1e-6)
    assert r["cocontraction"] > 50 * sb.measures(free_problem, free)["cocontraction"]
    assert r["max_real_eig"] < -0.5
    assert sol.cost > free.cost
