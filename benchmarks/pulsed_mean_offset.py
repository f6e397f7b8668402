"""Where the pulsed elbow's mean offset came from, and what the mean over the trials' spread does to it:
MyoSuite's elbow (studies/myo_elbow.toml, its muscles commanded by pulses) solved cold at one α twice,
the plan's mean at f(m) of Problem 1 (`PulsedMuscles(spread=False)`) and with its high commands'
rates in expectation over the trials' spread (the default), each replayed on the model as written
under each part of the noise alone, its muscles' activations beside one-muscle simulations of the
same train.

    python benchmarks/pulsed_mean_offset.py [--alpha 1] [--rollouts 1000] [--seed 7]

Prints, for each of the two plans, three tables:

1. the elbow's mean at T minus the plan's (mrad, and in predicted sd) and its sampled sd, with all the
   noise, the ctrl noise alone, the activation noise alone, the initial spread alone and none;
2. per muscle, at every fifth node: the plan's mean activation, the nominal activation of its train
   (noise-free), the full replay's mean and that of a one-muscle Euler–Maruyama simulation of the
   same train under the replay's ctrl noise (`mju_muscleDynamics` at MuJoCo's step): the
   activation's ODE feels only its ctrl and itself, so where the two means agree the bias is the
   activation rows' own;
3. per muscle: the share of active nodes (a > 0.01) whose high command sits on its lower bound
   a + SIDE_MARGIN (1 − a), and the mean there of the margin in predicted sd of the activation.

Measured (2 cores, α = 1). At f(m): the ctrl noise alone gives the whole offset, +17.7 mrad (+0.75
sd; +1.5 mrad without noise, the train's own); the replay's flexor activations run 2-3 % above the
nominal in the rise, the one-muscle simulation the same; the flexors' high command is on its bound
at 94-100 % of their active nodes, 0.6-1.1 sd of the activation above it (the triceps': 0-9 %,
3.2-3.7 sd): trials above the high command relax at MuJoCo's slow rate. Over the spread (cost
0.096285 against 0.0919578, 171 iterations against 122): −5.0 mrad (−0.20 sd) with all the noise
and with the ctrl noise alone; without the ctrl noise −16.3 mrad (−0.66 sd), the train being built
for the noisy trials' activation, which a noise-free one undershoots; the high commands ride their
bound as before, the plan's mean now following the trials'.
"""

import argparse
import dataclasses
import time
from pathlib import Path

import mujoco
import numpy as np

from usooc_mj import solver
from usooc_mj.dynamics.pulsed import SIDE_MARGIN, PulsedMuscles
from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.solution import resample
from usooc_mj.studyfile import read

STUDY = Path(__file__).parents[1] / "studies" / "myo_elbow.toml"


def one_muscle_means(model, j, a0, train, sigma_m, n, seed):
    """(nominal, mean) activation of muscle j on the step grid (steps + 1,): its train's noise-free
    Euler steps of mju_muscleDynamics from a0, and the mean of n trials with the replay's ctrl noise
    (∂ȧ/∂u centred at each trial's activation, times σm·u·ΔW)."""
    prm, dt = model.actuator_dynprm[j, :3], model.opt.timestep
    rate = np.vectorize(lambda u, a: mujoco.mju_muscleDynamics(u, a, prm))
    rng = np.random.default_rng(seed)
    a, nominal = np.full(n, a0), a0
    means, nominals = [a0], [a0]
    for c in train:
        slope = (rate(c + 1e-5, a) - rate(c - 1e-5, a)) / 2e-5
        a = a + dt * rate(c, a) + slope * sigma_m * c * rng.standard_normal(n) * np.sqrt(dt)
        nominal = nominal + dt * mujoco.mju_muscleDynamics(c, nominal, prm)
        means.append(a.mean())
        nominals.append(nominal)
    return np.array(nominals), np.array(means)


def report(spec, problem, args):
    """Solve `problem` cold, replay it under each part of the noise and print the three tables."""
    dyn = problem.dynamics
    begin = time.perf_counter()
    sol = solver.solve(problem)
    print(f"α = {args.alpha:g}: {sol.solver_status} in {sol.iterations} iterations, "
          f"{time.perf_counter() - begin:.1f} s, cost {sol.cost:.6g}\n")
    if not sol.converged:
        print("the solve did not converge: nothing to replay\n")
        return
    system, commands = spec.plant().system, dyn.step_commands(sol)
    noise, sd = dyn.noise, np.sqrt(sol.P[-1, 0, 0])
    print("| noise | mean − plan at T, mrad | in predicted sd | sampled sd, mrad |\n|---|---|---|---|")
    for label, part, P0 in (("all", noise, problem.P0),
                            ("ctrl only", MotorNoise(ctrl_multiplicative=noise.ctrl_multiplicative,
                                                     ctrl_additive=noise.ctrl_additive), 0 * problem.P0),
                            ("activation only", MotorNoise(act_additive=noise.act_additive), 0 * problem.P0),
                            ("initial spread only", MotorNoise(), problem.P0),
                            ("none", MotorNoise(), 0 * problem.P0)):
        mc = replay_mujoco(system, part, sol, problem.xi, problem.m0, P0, args.rollouts, args.seed,
                           commands=commands)
        offset = mc.mean[-1, 0] - sol.m[-1, 0]
        print(f"| {label} | {1e3 * offset:+.2f} | {offset / sd:+.2f} | {1e3 * np.sqrt(mc.cov[-1, 0, 0]):.2f} |")
        if label == "all":
            full = mc
    steps = np.arange(len(commands) + 1) * system.model.opt.timestep
    every = slice(None, None, 5)
    print(f"\nactivations at nodes {list(range(len(sol.t)))[every]}")
    high, _, _ = dyn.commands(sol.m, sol.u)
    rows = []
    for k, (j, i) in enumerate(zip(dyn.pulsed, dyn.act_rows)):
        nominal, one = one_muscle_means(system.model, j, problem.m0[i], commands[:, j], noise.ctrl_multiplicative,
                                        args.rollouts, args.seed + 1 + k)
        nominal, one = (resample(steps, v[:, None], sol.t)[:, 0] for v in (nominal, one))
        name = system.control_names[j]
        for label, values in (("plan", sol.m[:, i]), ("nominal train", nominal), ("replay", full.mean[:, i]),
                              ("one muscle", one)):
            print(f"{name:9s} {label:14s}", " ".join(f"{v:.4f}" for v in values[every]))
        a, sd_a = sol.m[:, i], np.sqrt(sol.P[:, i, i])
        active = a > 0.01
        on_bound = np.isclose(high[:, j], a + SIDE_MARGIN * (1 - a), rtol=0, atol=1e-4)
        rows.append((name, on_bound[active].mean(), np.mean(((high[:, j] - a) / sd_a)[active])))
    print("\n| muscle | active nodes with the high command on its bound | its margin in sd of a |\n|---|---|---|")
    for name, share, margin in rows:
        print(f"| {name} | {share:.2f} | {margin:.2f} |")
    print()


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--alpha", type=float, default=1.0)
    parser.add_argument("--rollouts", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    spec = read(STUDY)
    problem = spec.problem(args.alpha)
    for spread in (False, True):
        print(f"## the mean's activation rates {'over the spread (the default)' if spread else 'at the mean, f(m)'}\n")
        report(spec, dataclasses.replace(problem, dynamics=PulsedMuscles(problem.dynamics.inner, spread)), args)


if __name__ == "__main__":
    main()
