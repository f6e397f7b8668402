"""The plant a study's commands are replayed on, and the impedance measures taken on it.

`MujocoPlant`: the MJCF model (Monte Carlo in MuJoCo; stiffness −∂τ/∂q and co-contraction from the
model). `SymbolicPlant`: a SymbolicDynamics model that is not mechanical (Monte Carlo by
Euler–Maruyama on its own equations; measures supplied by the study).
"""

import dataclasses
from typing import Callable, Dict, Optional, Sequence

import numpy as np

from . import metrics
from .mjsystem import MjSystem, use_threads
from .montecarlo import MonteCarlo, check_replayable, replay_mujoco, replay_symbolic
from .problem import Problem
from .solution import Solution


# what `mean_stiffness` is: the model's −∂τ/∂q, or the paper's index u_f + u_e (metrics.activation_sum)
STIFFNESS_INDICES = ("joint", "activation_sum")


class MujocoPlant:
    """`extra(system, solution) -> dict` adds study-specific measures to the impedance ones.

    stiffness: what `mean_stiffness` reports, one of STIFFNESS_INDICES: "joint", the model's
    −∂τ/∂q (for the wrist's Eq. 28 that is ks·(a1 + a2), the paper's), or "activation_sum", the
    paper's index a_f + a_e averaged over the antagonist pairs (the pendulum's Fig 2, the arm's
    Fig 4), whose −∂τ/∂q has more in it than the muscles' levels (moment arms that change with q).
    """

    def __init__(self, system: MjSystem, antagonists: Sequence, stiffness: str = "joint",
                 extra: Optional[Callable[[MjSystem, Solution], Dict[str, float]]] = None):
        if stiffness not in STIFFNESS_INDICES:
            raise ValueError(f"stiffness must be one of {STIFFNESS_INDICES}, got {stiffness!r}")
        if stiffness == "activation_sum" and not antagonists:
            raise ValueError("the stiffness index a_f + a_e needs antagonist pairs; without them use stiffness='joint'")
        self.system, self.antagonists, self.stiffness, self.extra = system, tuple(antagonists), stiffness, extra
        self.model_path = system.model_path
        self.state_names = system.state_names

    def check_replay(self, problem: Problem):
        """Raise ModelError, before any solve, if `problem`'s commands cannot be replayed here."""
        check_replayable(self.system, problem.dynamics.noise, problem.t)

    def replay(self, solution: Solution, problem: Problem, n: int, seed: int, noise_scale: float = 1.0,
               progress=None) -> MonteCarlo:
        """n trials of `solution` on this plant under `problem`'s ξ, x0 and motor noise, every noise
        intensity σ scaled by noise_scale (a replay under other noise than the plan assumed);
        progress(step, steps) after each MuJoCo step. A plan whose controls are not the model's
        (dynamics.pulsed.PulsedMuscles: a high and a low command and a duty) is played as the
        commands its dynamics give at every MuJoCo step (`Dynamics.step_commands`)."""
        noise = problem.dynamics.noise
        if noise_scale != 1.0:
            noise = dataclasses.replace(noise, **{k: noise_scale * v for k, v in vars(noise).items()})
        return replay_mujoco(self.system, noise, solution, problem.xi, problem.m0, problem.P0,
                             n, seed, feedback=problem.feedback, progress=progress,
                             commands=problem.dynamics.step_commands(solution))

    def metrics(self, solution: Solution) -> Dict[str, float]:
        """Time means over [0, T] at the mean state: mean_joint_stiffness (−∂τ/∂q, N·m/rad) and its
        mean_intrinsic_stiffness part, mean_activation_sum (a_f + a_e) and mean_cocontraction
        (min(a_f, a_e)) over the antagonist pairs (absent without pairs), mean_stiffness (the one `stiffness` names), and
        the `extra` measures."""
        mean = lambda y: float(metrics.time_mean(solution.t, y))  # noqa: E731
        out = {"mean_joint_stiffness": mean(metrics.joint_stiffness(self.system, solution)),
               "mean_intrinsic_stiffness": mean(metrics.intrinsic_stiffness(self.system, solution))}
        if self.antagonists:  # a model without antagonist pairs has no co-contraction to report
            out["mean_activation_sum"] = mean(metrics.activation_sum(self.system, solution, self.antagonists))
            out["mean_cocontraction"] = mean(metrics.cocontraction(self.system, solution, self.antagonists))
        out["mean_stiffness"] = out["mean_joint_stiffness" if self.stiffness == "joint" else "mean_activation_sum"]
        if self.extra is not None:
            out.update(self.extra(self.system, solution))
        return out

    def replay_checks(self, montecarlo: MonteCarlo) -> Dict[str, float]:
        """trials_beyond_joint_limits: the fraction of trials with a limited joint beyond its range
        at some node of the grid, where MuJoCo's limit constraint acts and the linearised moments,
        which never see it (MjSystem.smooth_state_range), no longer describe the replay."""
        nq = self.system.nq
        lo, hi = self.system.state_lo[:nq], self.system.state_hi[:nq]
        beyond = ((montecarlo.qpos < lo) | (montecarlo.qpos > hi)).any(axis=(1, 2))
        return {"trials_beyond_joint_limits": float(beyond.mean())}


class SymbolicPlant:
    def __init__(self, dynamics, measures: Callable[[Solution], Dict[str, float]]):
        self.dynamics, self.measures = dynamics, measures
        self.model_path = None
        self.state_names = dynamics.state_names

    def check_replay(self, problem: Problem):
        """Euler–Maruyama replays any grid: nothing to check."""

    def replay(self, solution: Solution, problem: Problem, n: int, seed: int, noise_scale: float = 1.0,
               progress=None) -> MonteCarlo:
        if noise_scale != 1.0:
            raise ValueError("a symbolic model's noise is part of its equations: scaling it needs --backend mujoco")
        return replay_symbolic(self.dynamics, solution, problem.xi, problem.m0, problem.P0, n, seed,
                               feedback=problem.feedback, progress=progress)

    def metrics(self, solution: Solution) -> Dict[str, float]:
        return self.measures(solution)

    def replay_checks(self, montecarlo: MonteCarlo) -> Dict[str, float]:
        return {}  # no joints


CHUNK = 5000  # trials per replay call: a chunk's states are held in memory (K·chunk·nx floats)
KEEP = 1000   # trials of a chunked replay whose joint positions over time are kept (figures, videos)


def chunk_seeds(seed: int, n: int, chunk: int = CHUNK):
    """[(trials, seed)] of the chunks of an n-trial replay with seed `seed`: one chunk with `seed`
    itself when n ≤ chunk (an unchunked replay), else chunks of `chunk` trials drawing from
    numpy.random.SeedSequence(seed).spawn(chunks), so that the samples depend on (seed, n, chunk)
    alone, not on where the chunks run."""
    if n <= chunk:
        return [(n, seed)]
    sizes = [min(chunk, n - start) for start in range(0, n, chunk)]
    return [(size, int(child.generate_state(1)[0]))
            for size, child in zip(sizes, np.random.SeedSequence(seed).spawn(len(sizes)))]


def replay_chunked(plant, solution: Solution, problem: Problem, n: int, seed: int, noise_scale: float = 1.0,
                   chunk: int = CHUNK, keep: int = KEEP, client=None, progress=None) -> MonteCarlo:
    """plant.replay of n trials in chunks (`chunk_seeds`) pooled into one MonteCarlo
    (MonteCarlo.combine, the joint positions of the first `keep` trials kept), in bounded memory:
    each chunk's trajectories are dropped once summed. The chunks run on the Dask `client`'s workers
    when one is given, else here (progress(step, steps) of each chunk's replay)."""
    seeds = chunk_seeds(seed, n, chunk)
    if len(seeds) == 1:
        return plant.replay(solution, problem, n, seed, noise_scale=noise_scale, progress=progress)
    if client is None:
        parts = [plant.replay(solution, problem, size, s, noise_scale=noise_scale, progress=progress)
                 for size, s in seeds]
    else:
        futures = [client.submit(_replay_part, plant, solution, problem, size, s, noise_scale, keep, pure=False)
                   for size, s in seeds]
        parts = client.gather(futures)
    return MonteCarlo.combine([_trimmed(p, keep) for p in parts], seed, keep)


def _trimmed(mc: MonteCarlo, keep: int) -> MonteCarlo:
    return dataclasses.replace(mc, qpos=mc.qpos[:keep])


def _replay_part(plant, solution, problem, n, seed, noise_scale, keep):
    """One chunk on a worker (one MuJoCo thread there), its trajectories trimmed to `keep` before
    they travel back."""
    use_threads(1)
    return _trimmed(plant.replay(solution, problem, n, seed, noise_scale=noise_scale), keep)

