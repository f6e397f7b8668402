"""How a solve's cost grows with the number of states n: today's transcription (P as NLP variables)
and the condensed one (usooc_mj.condensed) side by side in one run (issue 40, item 5).

    python benchmarks/scaling.py [--copies 1,2,4,9,19] [--direct-max 8] [--direct-iter 20]
                                 [--direct-limit 40] [--condensed-max 40] [--condensed-iter 5]
                                 [--max-iter 3000] [--timeout 900]

The family: the tendon arm's reach (studies/tendon_reach.toml: two hinges, four MuJoCo <muscle>
actuators on spatial tendons, tausmooth 0.2, a hand reach of 20 cm in 0.5 s, a joint torque with
probability α = 0.5) with each muscle split into `copies` muscles on its tendon (each 1/copies of
its force, activation time constants spread ±20 % about MuJoCo's default): the same arm and task,
n = 4 + 4·copies states and 4·copies muscles. The study's [solver] settings are kept (its guess,
tolerance 1e-6 and Ipopt options) but for the covariance: today's ("cholesky", the study's own,
as many variables as P) or "condensed".

Each case is a cold solve in a process of its own, whose peak resident memory is read from the
operating system. Today's transcription is solved to the end up to --direct-max states and above
that for --direct-iter iterations only, the condensed one likewise (--condensed-max,
--condensed-iter): there the seconds per iteration are measured, the iterations to converge not. Prints per case: n, nu, covariance, status, iterations, seconds, seconds per
iteration (of which finite differences), peak memory, cost; then the log-log slope of seconds per
iteration against n for each, fitted over the sizes it ran.
"""

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from usooc_mj import mjmodels

STUDY = Path(__file__).parents[1] / "studies" / "tendon_reach.toml"
ALPHA = 0.5
TODAY = "cholesky"  # the study's own covariance variable: P's factor, as many variables as P
MUSCLES = ("shoulder_flexor", "shoulder_extensor", "elbow_flexor", "elbow_extensor")


def tendon_arm(copies: int) -> str:
    """mjmodels/tendon_arm.xml with each of its four muscles split into `copies` muscles on the same
    tendon, each with 1/copies of its force and its activation time constants spread ±20 % about
    MuJoCo's default (0.01, 0.04 s): the same arm, n = 4 + 4·copies states."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(mjmodels.path("tendon_arm")))
    for name in MUSCLES:
        muscle = spec.actuator(name)
        force, tendon = muscle.gainprm[2], muscle.target
        for c in range(copies):
            scale = 1.0 + 0.4 * (c / max(copies - 1, 1) - 0.5) if copies > 1 else 1.0
            target = muscle if c == 0 else spec.add_actuator()
            if c:
                target.name, target.target = f"{name}_{c}", tendon
                target.trntype, target.dyntype, target.gaintype, target.biastype = (
                    muscle.trntype, muscle.dyntype, muscle.gaintype, muscle.biastype)
                target.gainprm, target.biasprm = muscle.gainprm, muscle.biasprm
                target.ctrlrange, target.ctrllimited = muscle.ctrlrange, muscle.ctrllimited
                target.lengthrange = muscle.lengthrange
            target.dynprm[:3] = [0.01 * scale, 0.04 * scale, muscle.dynprm[2]]
            target.gainprm[2] = force / copies
            target.biasprm[2] = force / copies
    spec.compile()
    return spec.to_xml()


def write_case(copies: int, covariance: str, folder: Path) -> Path:
    """tendon_arm(copies) as model.xml and studies/tendon_reach.toml on it at α = 0.5 as study.toml,
    its [solver] table's covariance replaced by `covariance` (its other settings kept), in folder."""
    (folder / "model.xml").write_text(tendon_arm(copies))
    names = [f"{m}_{c}" if c else m for m in MUSCLES for c in range(copies)]
    text = STUDY.read_text().replace('"../mjmodels/tendon_arm.xml"', '"model.xml"')
    text = text.replace("alphas = [0.0, 0.25, 0.5, 0.75, 1.0]", f"alphas = [{ALPHA}]")
    lines = [("act = { " + ", ".join(f"{n} = 1e-4" for n in names) + " }") if line.startswith("act = ")
             else f'covariance = "{covariance}"' if line.startswith("covariance = ") else line
             for line in text.splitlines()]
    file = folder / "study.toml"
    file.write_text("\n".join(lines) + "\n")
    return file


def one(copies: int, covariance: str, max_iter: int) -> dict:
    """Solve one case here, cold, as the study's settings say (its guess, tolerance and Ipopt
    options); its record (what the table prints)."""
    from usooc_mj.solver import solve
    from usooc_mj.studyfile import read

    with tempfile.TemporaryDirectory() as folder:
        study = read(write_case(copies, covariance, Path(folder))).study()
        problem = study.problem(ALPHA)
        start = time.perf_counter()
        sol = solve(problem, covariance=covariance, max_iter=max_iter, ipopt=dict(study.solver.solver_options),
                    guess=study.guess(problem) if study.guess else None)
        wall = time.perf_counter() - start
    return {"n": problem.dynamics.nx, "nu": problem.dynamics.nu, "covariance": covariance,
            "status": sol.solver_status, "converged": sol.converged, "iterations": sol.iterations,
            "seconds": wall, "fd_s": sol.stats["finite_differences_s"], "cost": sol.cost,
            "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def run_case(copies, covariance, max_iter, timeout):
    """`one` in a fresh process (its own peak memory); a record saying why when it fails or times out."""
    command = [sys.executable, __file__, "--one", str(copies), "--covariance", covariance, "--max-iter", str(max_iter)]
    n = 4 + 4 * copies
    try:
        out = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"n": n, "covariance": covariance, "status": f"over {timeout:g} s"}
    lines = [line for line in out.stdout.splitlines() if line.startswith("{")]
    if out.returncode or not lines:
        why = (out.stderr.strip().splitlines() or [f"exit code {out.returncode} (−9: killed, out of memory)"])[-1]
        return {"n": n, "covariance": covariance, "status": "failed: " + why}
    return json.loads(lines[-1])


def slope(records):
    """The least-squares slope of log(seconds per iteration) against log n, and the sizes fitted."""
    rows = [r for r in records if r.get("iterations", 0) > 0]
    if len(rows) < 2:
        return None, len(rows)
    x = np.log([r["n"] for r in rows])
    y = np.log([r["seconds"] / r["iterations"] for r in rows])
    return float(np.polyfit(x, y, 1)[0]), len(rows)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--copies", default="1,2,4,9,19", help="muscles per tendon: n = 4 + 4·copies")
    parser.add_argument("--direct-max", type=int, default=8, help="solve today's transcription to the end up to "
                        "this many states, and for --direct-iter iterations above it")
    parser.add_argument("--direct-iter", type=int, default=20)
    parser.add_argument("--direct-limit", type=int, default=40, help="run today's transcription only up to this "
                        "many states (at 40 it was killed for memory on 23 GB)")
    parser.add_argument("--condensed-max", type=int, default=40, help="solve the condensed NLP to the end up to "
                        "this many states, and for --condensed-iter iterations above it")
    parser.add_argument("--condensed-iter", type=int, default=5)
    parser.add_argument("--max-iter", type=int, default=3000)
    parser.add_argument("--timeout", type=float, default=900, help="seconds a case may take")
    parser.add_argument("--one", help=argparse.SUPPRESS)
    parser.add_argument("--covariance", default="condensed", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(one(int(args.one), args.covariance, args.max_iter)))
        return 0

    print(f"{'n':>4} {'nu':>4} | {'covariance':>10} | {'status':>28} | {'it':>5} | {'s':>8} | {'s/it':>7} "
          f"({'FD':>6}) | {'peak MB':>8} | cost")
    records = {TODAY: [], "condensed": []}
    for copies in (int(c) for c in args.copies.split(",")):
        n = 4 + 4 * copies
        for covariance in (TODAY, "condensed"):
            if covariance == TODAY and n > args.direct_limit:
                print(f"{n:4d} {'':>4} | {covariance:>10} | not run (more than --direct-limit states)", flush=True)
                continue
            full, capped = ((args.condensed_max, args.condensed_iter) if covariance == "condensed"
                            else (args.direct_max, args.direct_iter))
            limit = args.max_iter if n <= full else capped
            r = run_case(copies, covariance, limit, args.timeout)
            if "iterations" in r:
                records[covariance].append(r)
                it = max(r["iterations"], 1)
                print(f"{r['n']:4d} {r['nu']:4d} | {covariance:>10} | {r['status']:>28} | {r['iterations']:5d} | "
                      f"{r['seconds']:8.1f} | {r['seconds'] / it:7.3f} ({r['fd_s'] / it:6.3f}) | "
                      f"{r['peak_mb']:8.0f} | {r['cost']:.8g}", flush=True)
            else:
                print(f"{n:4d} {'':>4} | {covariance:>10} | {r['status']}", flush=True)
    for covariance, rows in records.items():
        s, k = slope(rows)
        print(f"log-log slope of s/it against n, {covariance}: " + (f"{s:.2f} over {k} sizes" if s is not None
                                                                     else "fewer than 2 sizes ran"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
