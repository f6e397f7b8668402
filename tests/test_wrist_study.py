"""The qualitative result of Fig 6C-D: impedance is higher under uncertainty (0 < α < 1); the
disturbance acts only after its onset (Eq. 24), and the trapezoid integrates its jump."""

import casadi as ca
import numpy as np
import pytest

from usooc_mj import metrics, profiles
from usooc_mj.solver import solve
from usooc_mj.studies import wrist


@pytest.fixture(scope="module")
def impedance():
    plant = wrist.plant()
    out = {}
    for alpha in wrist.STUDY.alphas:
        sol = solve(wrist.problem(alpha, "mujoco"))
        assert sol.converged, (alpha, sol.solver_status)
        measured = plant.metrics(sol)
        out[alpha] = (measured["mean_stiffness"], measured["mean_cocontraction"],
                      measured["window_stiffness"], measured["window_cocontraction"])
    return out


@pytest.mark.parametrize("which", [0, 1, 2, 3], ids=["stiffness", "cocontraction", "window stiffness",
                                                    "window cocontraction"])
def test_impedance_is_higher_under_uncertainty(impedance, which):
    value = {a: v[which] for a, v in impedance.items()}
    for alpha in (0.25, 0.5, 0.75):
        assert value[alpha] > value[0.0]
    assert value[0.5] > value[1.0]


def test_stiffness_is_ks_times_mean_activation(impedance):
    """The summary's stiffness is the model's −∂τ/∂θ; for Eq. 28 that is ks·(a1 + a2) at the mean state."""
    sol = solve(wrist.problem(0.25, "symbolic"))
    expected = np.trapezoid(wrist.KS * (sol.m[:, 2] + sol.m[:, 3]), sol.t) / wrist.T
    assert metrics.time_mean(sol.t, metrics.joint_stiffness(wrist.system(), sol)) == pytest.approx(expected, rel=1e-7)
    # and the MuJoCo path agrees: measured 5.6e-6 relative (its optimum is within 6e-9 in cost,
    # and the optimum is flat along co-contraction)
    assert impedance[0.25][0] == pytest.approx(expected, rel=3e-5)


def test_disturbance_is_zero_before_its_onset_and_eq24_after():
    t = np.array([0.0, 0.2, 0.4 - 1e-6, 0.4, 0.4 + 1e-6, 0.45, 0.5])
    tau = wrist.disturbance_torque(t)
    tau_e = lambda s: 0.75 / (1 + 2 * np.exp(-9.9903 * (s - 0.0652))) ** 2  # noqa: E731  Eq. 24
    np.testing.assert_array_equal(tau[:3], 0.0)
    assert tau[3] == pytest.approx(tau_e(0.0) / 2, rel=1e-12)  # the mean of the two limits
    np.testing.assert_allclose(tau[4:], tau_e(t[4:] - 0.4), rtol=1e-12)
    assert tau_e(0.0) == pytest.approx(0.032, abs=5e-4)  # the jump the issue names
    # the CasADi expression (symbolic backend) is the same function
    s = ca.SX.sym("t")
    f = ca.Function("tau", [s], [wrist.disturbance_torque(s)])
    np.testing.assert_allclose([float(f(v)) for v in t], tau, rtol=1e-14, atol=0)


def _eq24_antiderivative(s, tau_max=0.75, gamma=9.9903, sigma=0.0652):
    """∫ τmax / (1 + 2v)² ds with v = exp(−γ(s − σ)) (Eq. 24): −(τmax/γ)(ln v − ln(1 + 2v) + 1/(1 + 2v)),
    by partial fractions of 1 / (v (1 + 2v)²)."""
    v = np.exp(-gamma * (s - sigma))
    return -tau_max / gamma * (np.log(v) - np.log1p(2 * v) + 1 / (1 + 2 * v))


@pytest.mark.parametrize("N", [50, 100])
def test_trapezoid_on_the_grid_integrates_the_jump_as_its_one_sided_limits(N):
    """With the onset on a node and τ(onset) = τe(0)/2, the grid's trapezoid of τ equals the
    trapezoid of the smooth piece after the onset alone: the jump adds no impulse before it.
    Independent reference: the exact integral of Eq. 24 from the onset to T, which the trapezoid
    matches to its own O(h²) error (measured 1.16e-3 relative at N = 50, 2.9e-4 at N = 100)."""
    t = np.linspace(0.0, wrist.T, N + 1)
    after = t[t >= wrist.ONSET - 1e-12]
    piecewise = np.trapezoid(profiles.sigmoid_torque(after, wrist.ONSET), after)
    assert np.trapezoid(wrist.disturbance_torque(t), t) == pytest.approx(piecewise, rel=1e-14)
    exact = np.diff(_eq24_antiderivative(np.array([0.0, wrist.T - wrist.ONSET])))[0]
    assert piecewise == pytest.approx(exact, rel=1.5 * (50 / N) ** 2 * 1.16e-3)


def test_an_onset_between_grid_nodes_is_refused():
    with pytest.raises(ValueError, match="grid node"):
        wrist.problem(0.5, "symbolic", nodes=8)


def test_window_mean_is_the_integral_over_the_window():
    """Linear y between nodes: the mean over a window whose ends are not nodes is exact."""
    t = np.linspace(0.0, 1.0, 11)
    y = np.stack([3 * t + 1, -t], axis=1)
    np.testing.assert_allclose(metrics.window_mean(t, y, 0.25, 0.62), [3 * (0.25 + 0.62) / 2 + 1, -(0.25 + 0.62) / 2],
                               rtol=1e-12)
    with pytest.raises(ValueError, match="inside the grid"):
        metrics.window_mean(t, y, -0.1, 0.5)
