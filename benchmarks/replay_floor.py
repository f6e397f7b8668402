"""The floor that the arm's Monte Carlo replay puts under its sweep (issue 38), measured.

    python benchmarks/replay_floor.py [--trials 1000] [--repeat 100]

The arm study replays each α's plan on `--trials` trials of 1500 MuJoCo steps (T = 0.75 s at the
MJCF's 0.5 ms). The lateral field F = 1.5 ξ ẏ at the hand reads the hand's velocity at the state each
step starts from, so the replay (`montecarlo.replay_mujoco`) runs a position-velocity pass
(`forward(stage=mjSTAGE_VEL)`) before every `step`. This prints the time of one step of `--trials`
simulations of the arm, at rest in its start posture with a mid-range command, for: `step` alone;
`step` and the velocity pass, as the replay runs; and a persistent batch stepped with
stage=mjSTAGE_VEL, which leaves the next step's pass done (`mujoco.batch.Batch.step`). Each at 1
thread and at every core. It then prints what the 31 α of `usooc study arm` cost in replay alone:
the CPU seconds of 31 × 1500 steps, and that divided by the cores, a floor for the sweep's wall time
that no choice of solver start moves.
"""

import argparse
import os
import time

import mujoco
from mujoco import batch as mjbatch

from usooc_mj.studies import arm

VEL = int(mujoco.mjtStage.mjSTAGE_VEL)
STEPS = 1500  # T / timestep = 0.75 s / 0.5 ms


def seconds_per_step(model, trials, nthread, repeat, how):
    """Mean wall seconds of one step of `trials` simulations, `how` one of "step", "step+vel",
    "persistent"."""
    b = mjbatch.Batch(model, trials, nthread=nthread, persistent=how == "persistent")
    b.bind("qpos")[:] = model.key_qpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "reach_start")]
    b.bind("ctrl")[:] = 0.3
    b.forward(stage=VEL)
    start = time.perf_counter()
    for _ in range(repeat):
        if how == "persistent":
            b.step(stage=VEL)
        else:
            if how == "step+vel":
                b.forward(stage=VEL)
            b.step()
    return (time.perf_counter() - start) / repeat


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=100)
    args = parser.parse_args()
    model = arm.system().model
    cores = os.cpu_count()
    print(f"one step of {args.trials} simulations of the arm ({cores} cores)")
    print("| pass | 1 thread (ms) | every core (ms) | µs per simulation-step, 1 thread |")
    print("|---|---|---|---|")
    one = {}
    for how in ("step", "step+vel", "persistent"):
        one[how] = seconds_per_step(model, args.trials, 1, args.repeat, how)
        every = seconds_per_step(model, args.trials, 0, args.repeat, how)
        print(f"| {how} | {1e3 * one[how]:.2f} | {1e3 * every:.2f} | {1e6 * one[how] / args.trials:.2f} |")
    alphas = len(arm.ALPHAS)
    for how in ("step+vel", "persistent"):
        cpu = alphas * STEPS * one[how]
        print(f"{alphas} α × {STEPS} steps ({how}): {cpu:.0f} CPU-s of replay; on {cores} cores at best "
              f"{cpu / cores:.0f} s of the sweep's wall time")


if __name__ == "__main__":
    main()
