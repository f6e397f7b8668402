"""How much MuJoCo's muscle activation rewards a pulsed command over a steady one.

MuJoCo's <muscle> activates with the time constant τ_act (0.5 + 1.5 a) and relaxes with
τ_deact / (0.5 + 1.5 a) (`mujoco.mju_muscleDynamics`; with tausmooth w > 0 the two blend over
|u − a| < w/2). Because activating is faster than relaxing, a command that switches fast between a
high value (a brief strong pulse raises a quickly) and a low one (a falls slowly) holds an activation
a at a fraction of the effort ∫u² dt of the steady command u = a. `relaxed_hold` finds the cheapest
such pair for any muscle: the least mean u² over two commands, and the share of time at each, whose
mean ȧ is zero at a.

For tausmooth 0 the answer has a closed form (the lower convex envelope of u² as a function of
ȧ, at ȧ = 0): with ρ = τ_act(a) / τ_deact(a), the commands 2aρ/(1 + ρ) and 2a/(1 + ρ) at
4ρ/(1 + ρ)² of the steady effort (tests/test_muscle_pulses.py checks the numbers against it). For
MyoSuite's muscles (τ_act 10 ms, τ_deact 40 ms) that is 28 % at a = 0.05 and 35 % at a = 0.1.

Where the fraction is below 1, a cost on the command's effort has no smooth optimal open-loop
command: it chatters, switching as fast as the grid allows, and a collocation solve of the model as
written cycles between nodes on either side of u = a instead of converging (docs/solver.md, "MuJoCo's
muscle switch"). `usooc check` states the fraction for a model's muscles.
"""

from dataclasses import dataclass

import mujoco
import numpy as np

REFERENCE_ACTIVATION = 0.1  # the activation `usooc check` states the fraction at


@dataclass(frozen=True)
class PulsedHold:
    """The cheapest fast switch between two commands that holds an activation: ctrl `low` for a
    share 1 − `duty` of the time and `high` for `duty`, whose mean ȧ is zero at `activation`, and its
    mean u² over a² (`effort_ratio`; 1 with low = high = a when no pulse is cheaper)."""

    activation: float
    low: float
    high: float
    duty: float
    effort_ratio: float


def relaxed_hold(dynprm, activation: float, ctrl_min: float = 0.0, points: int = 201) -> PulsedHold:
    """The `PulsedHold` of MuJoCo's muscle activation with parameters `dynprm` (τ_act s, τ_deact s,
    tausmooth; an actuator's `actuator_dynprm`) at `activation` in (0, 1), the commands in
    [ctrl_min, 1]: the least mean u² over pairs (low ≤ a ≤ high), each pair's duty the one that makes
    the mean ȧ (mju_muscleDynamics) zero, searched on grids of `points` lows and highs and then again
    on grids as fine between the best pair's neighbours. The limit of a fast train: a's ripple, of
    order the train's period over τ_act, is left out."""
    a = float(activation)
    if not 0.0 < a < 1.0:
        raise ValueError(f"activation must be in (0, 1), got {activation!r}")
    if not 0.0 <= ctrl_min <= a:
        raise ValueError(f"ctrl_min must be in [0, activation = {a:g}], got {ctrl_min!r}")
    prm = np.asarray(dynprm, float)[:3]
    rate = np.vectorize(lambda u: mujoco.mju_muscleDynamics(float(u), a, prm))
    lows, highs = np.linspace(ctrl_min, a, points), np.linspace(a, 1.0, points)
    for _ in range(2):
        effort, duty = _pair_efforts(lows, highs, rate)
        i, j = np.unravel_index(np.argmin(effort), effort.shape)
        best = PulsedHold(a, float(lows[i]), float(highs[j]), float(duty[i, j]), float(effort[i, j] / a ** 2))
        lows = np.linspace(lows[max(i - 1, 0)], lows[min(i + 1, points - 1)], points)
        highs = np.linspace(highs[max(j - 1, 0)], highs[min(j + 1, points - 1)], points)
    return best if best.effort_ratio < 1.0 else PulsedHold(a, a, a, 0.0, 1.0)


def _pair_efforts(lows, highs, rate):
    """(mean u², duty) of every pair (lows[i], highs[j]) whose duty at the high command makes the
    mean ȧ = rate(u) zero; inf where the high command does not raise a faster than the low lowers it."""
    falling, rising = rate(lows)[:, None], rate(highs)[None, :]  # ȧ ≤ 0 at each low, ≥ 0 at each high
    gap = rising - falling
    usable = gap > 0
    duty = np.where(usable, -falling / np.where(usable, gap, 1.0), 0.0)
    effort = np.where(usable, duty * highs[None, :] ** 2 + (1 - duty) * lows[:, None] ** 2, np.inf)
    return effort, duty
