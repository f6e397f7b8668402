"""Wrist study timings, measured side by side in one run.

    python benchmarks/bench_wrist.py [--alpha 0,0.25,0.5,0.75,1] [--repeat 3]

Prints per α the wall time of `solve` (start, transcription and Ipopt; best of --repeat) and the
Ipopt iterations of the MuJoCo path (finite differences, the "taylor" Hessian) and of the
symbolic path (CasADi expressions, "exact" Hessian), both to tol 1e-8; their ratios — of the wall
times and of the Ipopt runs alone (`Solution.solve_time_s`, what a study records) — and the costs'
relative difference; the MuJoCo path with L-BFGS beside them; where the MuJoCo path's time goes
(finite differences / assembly / the callbacks' own Python overhead / Ipopt); then the Monte Carlo
throughput.
"""

import argparse
import time

from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.problem import Bernoulli
from usooc_mj.solver import solve
from usooc_mj.studies import wrist


def best(fn, repeat):
    out, times = None, []
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return out, min(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--alpha", default="0,0.25,0.5,0.75,1")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rollouts", type=int, default=2000)
    args = parser.parse_args()
    alphas = [float(a) for a in args.alpha.split(",")]

    print(f"{'α':>5} | {'MuJoCo tay s':>11} {'it':>4} | {'sym exact s':>11} {'it':>4} | {'wall ratio':>10} "
          f"{'Ipopt ratio':>11} {'it ratio':>8} | {'|Δcost|/cost':>12} | {'MuJoCo L-BFGS s':>15} {'it':>4} | "
          f"MuJoCo taylor: FD / assembly / callbacks / Ipopt s")
    for a in alphas:
        mj, t_mj = best(lambda: solve(wrist.problem(a, "mujoco")), args.repeat)
        se, t_se = best(lambda: solve(wrist.problem(a, "symbolic")), args.repeat)
        ml, t_ml = best(lambda: solve(wrist.problem(a, "mujoco"), hessian="lbfgs"), args.repeat)
        assert mj.converged and se.converged and ml.converged, (mj.solver_status, se.solver_status, ml.solver_status)
        s = mj.stats
        print(f"{a:5.2f} | {t_mj:11.2f} {mj.iterations:4d} | {t_se:11.2f} {se.iterations:4d} | {t_mj / t_se:10.2f} "
              f"{mj.solve_time_s / se.solve_time_s:11.2f} {mj.iterations / se.iterations:8.2f} | "
              f"{abs(mj.cost - se.cost) / se.cost:12.2e} | {t_ml:15.2f} {ml.iterations:4d} | "
              f"{s['finite_differences_s']:.2f} / {s['assembly_s']:.2f} / {s['callback_overhead_s']:.2f} / "
              f"{s['ipopt_s']:.2f}")

    sol = solve(wrist.problem(0.5, "symbolic"))
    system = wrist.system()
    mc, t_mc = best(lambda: replay_mujoco(system, wrist.NOISE, sol, Bernoulli(0.5), wrist.M0, wrist.P0, args.rollouts, 0), 1)
    steps = args.rollouts * round(wrist.T / system.model.opt.timestep)
    print(f"Monte Carlo: {args.rollouts} trials × {steps // args.rollouts} steps in {t_mc:.2f} s = "
          f"{steps / t_mc / 1e6:.2f} M steps/s")


if __name__ == "__main__":
    main()
