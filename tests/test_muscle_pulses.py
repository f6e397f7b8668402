"""`muscle_pulses.relaxed_hold`, the cheapest fast switch between two commands that holds MuJoCo's
muscle activation, against the closed form for tausmooth 0 and against a pulse train simulated with
MuJoCo's own activation dynamics."""

import mujoco
import numpy as np
import pytest

from usooc_mj.cli import main
from usooc_mj.mjmodels import path
from usooc_mj.muscle_pulses import relaxed_hold


def _closed_form(tau_act, tau_deact, a):
    """(low, high, effort ratio) for tausmooth 0 and no lower bound on the command: the common tangent
    of u² on either side of ȧ = 0 as a function of ȧ, u = a + τ ȧ with τ = τ_act (0.5 + 1.5a) above
    and τ_deact / (0.5 + 1.5a) below (mju_muscleDynamics). Tangency on both sides gives
    τ_act·high = τ_deact·low and equal intercepts high + low = 2a, so with ρ = τ_act(a)/τ_deact(a):
    low = 2aρ/(1 + ρ), high = 2a/(1 + ρ), and the envelope at ȧ = 0 is low·high = 4a²ρ/(1 + ρ)²."""
    rho = tau_act * (0.5 + 1.5 * a) / (tau_deact / (0.5 + 1.5 * a))
    return 2 * a * rho / (1 + rho), 2 * a / (1 + rho), 4 * rho / (1 + rho) ** 2


@pytest.mark.parametrize("tau_act, tau_deact", [(0.01, 0.04), (0.02, 0.06)])
@pytest.mark.parametrize("a", [0.02, 0.05, 0.1, 0.3])
def test_the_cheapest_switch_is_the_closed_forms_for_tausmooth_0(tau_act, tau_deact, a):
    hold = relaxed_hold([tau_act, tau_deact, 0.0], a)
    low, high, ratio = _closed_form(tau_act, tau_deact, a)
    assert hold.effort_ratio == pytest.approx(ratio, rel=1e-5)
    assert hold.low == pytest.approx(low, abs=1e-3 * a) and hold.high == pytest.approx(high, abs=1e-3 * a)
    assert hold.effort_ratio < 0.75  # the two time constants differ: pulses are much cheaper


def test_time_constants_that_agree_at_the_activation_leave_the_steady_command_cheapest():
    """ρ = 1 at a (τ_act/τ_deact = 1/(0.5 + 1.5a)²): the closed form's ratio is 4/4 = 1."""
    a = 0.2
    hold = relaxed_hold([0.04 / (0.5 + 1.5 * a) ** 2, 0.04, 0.0], a)
    assert hold.effort_ratio == 1.0 and hold.low == hold.high == a


@pytest.mark.parametrize("tausmooth", [0.0, 0.2])
def test_a_simulated_pulse_train_holds_the_activation_at_the_predicted_effort(tausmooth):
    """Euler steps of 1 µs of mju_muscleDynamics under the hold's train (period 1 ms, the high command
    for its duty's share of each period), from a at the activation: the mean activation over the
    last half stays within 1 % of a and the mean u² over a² is the predicted ratio to 3 %. With
    tausmooth 0.2 there is no closed form: the simulation is the check."""
    prm, a = np.array([0.01, 0.04, tausmooth]), 0.1
    hold = relaxed_hold(prm, a)
    steps, dt = 1000, 1e-6
    train = np.where(np.arange(steps) < round(hold.duty * steps), hold.high, hold.low)
    act, acts = a, []
    for u in np.tile(train, 200):
        act += dt * mujoco.mju_muscleDynamics(u, act, prm)
        acts.append(act)
    assert np.mean(acts[len(acts) // 2:]) == pytest.approx(a, rel=1e-2)
    assert np.mean(train ** 2) / a ** 2 == pytest.approx(hold.effort_ratio, rel=3e-2)
    assert hold.effort_ratio < 0.9


def test_bad_activation_is_named():
    with pytest.raises(ValueError, match="activation must be in"):
        relaxed_hold([0.01, 0.04, 0.0], 1.0)


def test_usooc_check_states_the_pulses_saving_for_the_models_muscles(capsys):
    """The six-muscle arm's muscles are MuJoCo's defaults (τ_act 10 ms, τ_deact 40 ms, tausmooth 0):
    at a = 0.1 the closed form gives 35 %."""
    assert main(["check", str(path("six_muscle_arm"))]) == 0
    text = capsys.readouterr().out
    line = next(s for s in text.splitlines() if "pulsed commands are cheaper" in s)
    ratio = _closed_form(0.01, 0.04, 0.1)[2]
    assert f"at {100 * ratio:.0f} % of the effort" in line
    assert "SF, SE, EF, EE, BF, BE" in line
