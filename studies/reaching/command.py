"""The reaching tasks' command, `python -m usooc_mj.studies.reaching` and `usooc study reaching`:
[--task NAME ...] [--rollouts N] [--perturbed N] [--seed S]
[--out FOLDER] [--quiet]: solve and replay paper 001's reaching tasks, unperturbed and perturbed; writes
FOLDER/summary.json (a record per task, with its inputs and versions), FOLDER/<task>.solution.npz,
FOLDER/<task>.montecarlo.npz (the unperturbed replay, usooc_mj.montecarlo.MonteCarlo) and
FOLDER/<task>.perturbed.npz (the perturbed reach's corrective activations and mean hand paths),
FOLDER/figure.png (the hand predicted against sampled, studies/reaching/figure.py),
and prints a table on standard output, its header first and a row as each task is done (`row`), and
on standard error a line as each task starts, with an estimate of the time left (none with --quiet).
A failed solve does not replace a converged one already there: it goes to
<task>.failed.solution.npz and the record "<task>.failed"."""

import argparse
import json
import sys
from pathlib import Path

import casadi
import mujoco
import numpy as np

from usooc_mj.plant import MujocoPlant
from usooc_mj.progress import Estimate
from usooc_mj.registry import Program, register_program
from usooc_mj.solution import Solution, save_npz, save_text
from usooc_mj.studies import reaching


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m usooc_mj.studies.reaching", description=__doc__)
    parser.add_argument("--task", action="append", choices=sorted(reaching.TASKS),
                        help=f"a task to run (repeat for several; default: {', '.join(reaching.DEFAULT_TASKS)})")
    parser.add_argument("--rollouts", type=int, default=reaching.ROLLOUTS)
    parser.add_argument("--perturbed", type=int, default=reaching.PERTURBED_TRIALS,
                        help="perturbed trials per task (0: none)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results/reaching"))
    parser.add_argument("--quiet", action="store_true", help="print the table only (no line as each task starts)")
    args = parser.parse_args(argv)
    if min(args.rollouts, args.perturbed, args.seed) < 0:
        parser.error("--rollouts, --perturbed and --seed must be ≥ 0")
    args.out.mkdir(parents=True, exist_ok=True)
    summary = args.out / "summary.json"
    records = json.loads(summary.read_text()) if summary.is_file() else {}
    tasks = args.task or reaching.DEFAULT_TASKS
    estimate = Estimate(len(tasks))
    print(TABLE_HEADER, flush=True)
    for number, task in enumerate(tasks):
        if not args.quiet:
            print(f"[{number + 1}/{len(tasks)}] {task}: solving with hand feedback and replaying {args.rollouts} trials "
                  f"({estimate.text(number)})", file=sys.stderr, flush=True)
        record, solution, corrections, replay = reaching.run(task, args.rollouts, args.seed, args.perturbed)
        record["versions"] = {"mujoco": mujoco.__version__, "casadi": casadi.__version__, "numpy": np.__version__}
        name = task if solution.converged or not _converged(args.out / f"{task}.solution.npz") else f"{task}.failed"
        solution.save(args.out / f"{name}.solution.npz")
        if corrections is not None:
            save_npz(args.out / f"{name}.perturbed.npz", **corrections)
        if replay is not None:  # the trials `usooc render --task` draws
            replay.save(args.out / f"{name}.montecarlo.npz")
        records[name] = record
        save_text(summary, json.dumps(records, indent=2))
        print(row(record), flush=True)
    if any(r.get("converged") for name, r in records.items() if "." not in name):  # `usooc report` shows it
        from usooc_mj.studies.reaching.figure import hand_figure

        hand_figure(args.out, args.out / "figure.png")


def _converged(path: Path) -> bool:
    """Whether `path` holds a converged solution: a failed solve does not replace it (it is saved
    as <task>.failed.solution.npz, its record under "<task>.failed")."""
    return path.is_file() and Solution.load(path).converged


TABLE_HEADER = ("| task | converged, iterations | solve s | J_ff | J_fb | predicted hand sd at T x, y (mm) | "
                "Monte Carlo (mm) | lateral sd after 0.25 s, predicted / MC (mm) | "
                "co-contraction shoulder, elbow, bi-articular | max ‖K‖ |\n"
                "|---|---|---|---|---|---|---|---|---|---|")  # the columns of `row`


def row(r):
    """One Markdown row of the README's table, under TABLE_HEADER."""
    done = "✓" if r["converged"] else f"✗ {r['status']}"
    mc = r.get("montecarlo")
    sd = lambda v: f"{v[0]:.2f}, {v[1]:.2f}"  # noqa: E731
    cc = r["mean_cocontraction"]
    return (f"| {r['task']} | {done} {r['iterations']} | {r['solve_time_s']:.0f} | {r['J_ff']:.5f} | {r['J_fb']:.5f} | "
            f"{sd(r['predicted']['hand_T_sd_mm'])} | {sd(mc['hand_T_sd_mm']) if mc else '—'} | "
            f"{r['predicted']['hand_x_sd_after_obstacle_mm']:.2f} / "
            f"{mc['hand_x_sd_after_obstacle_mm'] if mc else float('nan'):.2f} | "
            f"{cc['shoulder']:.4f}, {cc['elbow']:.4f}, {cc['biarticular']:.4f} | {max(r['gain_norm']):.1f} |")


def run(out, task=None, rollouts=None, seed=None, quiet=False) -> list:
    """`usooc study reaching [--task NAME …] [--rollouts N] [--seed S] [--quiet] --out FOLDER`: what
    `python -m usooc_mj.studies.reaching` does with those options; returns the folder's records of
    those tasks."""
    argv = ["--out", str(out)] + [a for t in task or () for a in ("--task", t)]
    argv += ["--rollouts", str(rollouts)] if rollouts is not None else []
    argv += ["--seed", str(seed)] if seed is not None else []
    argv += ["--quiet"] if quiet else []
    main(argv)
    summary = json.loads((Path(out) / "summary.json").read_text())
    return [summary[t] for t in (task or reaching.DEFAULT_TASKS) if t in summary]


def replay(task: str):
    """(the task's Problem, the MujocoPlant its plan is replayed on): what `usooc validate --task` needs."""
    sys_ = reaching.system(task)
    return reaching.problem(task, sys_=sys_), MujocoPlant(sys_, antagonists=())


PROGRAM = register_program(Program("reaching", run, ("task", "rollouts", "seed", "quiet"),
                                   "paper 001's reaching tasks, each solved with hand feedback and replayed",
                                   tasks=tuple(reaching.TASKS), replay=replay, state="elbow"))
