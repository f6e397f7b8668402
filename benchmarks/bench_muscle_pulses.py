"""How much MuJoCo's muscle activation rewards pulsed commands: the floor under issue 27's MyoSuite
elbow, where no solve on the model as written converges.

    python benchmarks/bench_muscle_pulses.py [--tau-act 0.01] [--tau-deact 0.04] [--timestep 0.002]

Table 1: `muscle_pulses.relaxed_hold`'s effort ratio (the least mean u² of a fast switch between two
commands that holds activation a, over a², the steady command's) for tausmooth 0 (MuJoCo's default and
MyoSuite's) up to 1, at a = 0.02 … 0.3. Table 2: the same hold at the model's timestep, as the Monte
Carlo replay integrates it (Euler steps of mju_muscleDynamics): a train of one step at a high command
in every k at the low bound 0.001, the high command set by bisection so that the mean activation over
the last half of 1 s is a; its mean u² over a². Table 3: the trapezoid's own zig-zag, the command
alternating node by node between a high and a low value whose ȧ cancel, so that a stays constant at
every node (a_{k+1} − a_k = h/2 (ȧ_k + ȧ_{k+1}) = 0) while the effort is the mean of the two squares:
its least effort over a² (a search over the low command), beside the closed form for tausmooth 0,
(1 + ρ)² / (2 (1 + ρ²)) with ρ = τ_act(a)/τ_deact(a), from minimising (high² + low²)/2 subject to
high − a = ρ (a − low). Below 1 the steady command is not the cheapest: in continuous time an
effort-optimal open-loop command chatters, and the collocation rewards a zig-zag the replay does not
follow (docs/solver.md, "MuJoCo's muscle switch").
"""

import argparse

import mujoco
import numpy as np
from scipy.optimize import brentq

from usooc_mj.muscle_pulses import relaxed_hold

ACTIVATIONS = (0.02, 0.05, 0.1, 0.3)
TAUSMOOTHS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
PERIODS = (2, 3, 5, 10, 20)  # timesteps per pulse
LOW = 0.001  # MyoSuite's smallest ctrl


def train_ratio(prm, a, period, dt, duration=1.0):
    """Mean u² over a² of a train of one step at a high command in every `period` at LOW whose mean
    activation over the second half of `duration` is a (bisection on the high command), or None
    when even ctrl 1 does not reach a."""
    steps = int(round(duration / dt))
    def run(high):
        u = np.where(np.arange(steps) % period == 0, high, LOW)
        act, acts = a, np.empty(steps)
        for k in range(steps):
            act += dt * mujoco.mju_muscleDynamics(u[k], act, prm)
            acts[k] = act
        return acts[steps // 2:].mean(), u
    if run(1.0)[0] < a:
        return None
    lo, hi = a, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if run(mid)[0] < a else (lo, mid)
    return float(np.mean(run(hi)[1][steps // 2:] ** 2) / a ** 2)


def zigzag_ratio(prm, a, points=400):
    """The least (high² + low²)/2 over a² with ȧ(high) = −ȧ(low) at activation a, low in [LOW, a)."""
    rate = lambda u: mujoco.mju_muscleDynamics(u, a, prm)
    best = 1.0
    for low in np.linspace(LOW, a, points)[:-1]:
        if rate(1.0) + rate(low) < 0:
            continue
        high = brentq(lambda u: rate(u) + rate(low), a, 1.0, xtol=1e-12)
        best = min(best, (high ** 2 + low ** 2) / 2 / a ** 2)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tau-act", type=float, default=0.01, help="s (MyoSuite's and MuJoCo's default)")
    parser.add_argument("--tau-deact", type=float, default=0.04, help="s (MyoSuite's and MuJoCo's default)")
    parser.add_argument("--timestep", type=float, default=0.002, help="s (MyoSuite's elbow)")
    args = parser.parse_args()
    print(f"τ_act {args.tau_act:g} s, τ_deact {args.tau_deact:g} s\n")
    print("Fast switch (relaxed_hold): effort ratio, and the two commands")
    print("| tausmooth | " + " | ".join(f"a = {a:g}" for a in ACTIVATIONS) + " |")
    print("|---|" + "---|" * len(ACTIVATIONS))
    for w in TAUSMOOTHS:
        holds = [relaxed_hold([args.tau_act, args.tau_deact, w], a, ctrl_min=LOW) for a in ACTIVATIONS]
        print(f"| {w:g} | " + " | ".join(f"{h.effort_ratio:.3f} ({h.low:.3f} / {h.high:.3f})" for h in holds) + " |")
    print(f"\nTrains at the timestep {args.timestep:g} s, tausmooth 0: effort ratio")
    print("| steps per pulse | " + " | ".join(f"a = {a:g}" for a in ACTIVATIONS) + " |")
    print("|---|" + "---|" * len(ACTIVATIONS))
    prm = np.array([args.tau_act, args.tau_deact, 0.0])
    for period in PERIODS:
        ratios = [train_ratio(prm, a, period, args.timestep) for a in ACTIVATIONS]
        print(f"| {period} | " + " | ".join("—" if r is None else f"{r:.3f}" for r in ratios) + " |")
    print("\nThe trapezoid's node-to-node zig-zag at constant activation: effort ratio")
    print("| tausmooth | " + " | ".join(f"a = {a:g}" for a in ACTIVATIONS) + " |")
    print("|---|" + "---|" * len(ACTIVATIONS))
    rho = [args.tau_act / args.tau_deact * (0.5 + 1.5 * a) ** 2 for a in ACTIVATIONS]
    print("| 0, closed form | " + " | ".join(f"{(1 + r) ** 2 / (2 * (1 + r ** 2)):.3f}" for r in rho) + " |")
    for w in TAUSMOOTHS:
        prm = np.array([args.tau_act, args.tau_deact, w])
        print(f"| {w:g} | " + " | ".join(f"{zigzag_ratio(prm, a):.3f}" for a in ACTIVATIONS) + " |")


if __name__ == "__main__":
    main()
