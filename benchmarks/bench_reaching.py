"""Paper 001's reaching tasks on the six-muscle arm (usooc_mj.studies.reaching): solve time against
issue 12's bar of 5 minutes per reach on two cores, and the start of the gains, side by side.

    python benchmarks/bench_reaching.py [--task circle,bar,obstacle,divergent] [--zero-start-iter 300]

Prints per task solved directly (circle, bar): the open-loop solve (iterations, s), then the
feedback solve from the regulator's gains (the solver's start for a problem with sd bounds,
`usooc_mj.gains`: iterations, s, s per iteration, status) and, with --zero-start-iter > 0, the same
solve from K = 0 along the same open-loop plan (the start before the regulator), stopped after that
many iterations. Per task solved by continuation from the circle's optimum (obstacle, divergent:
`reaching.solve_task`): the whole solve (the circle's included) and each step's grid, iterations
and s. The default is every task (about 12 minutes on two cores).
"""

import argparse
import dataclasses

from usooc_mj.solver import solve
from usooc_mj.studies import reaching
from usooc_mj.studies.arm import guess


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default=",".join(reaching.DEFAULT_TASKS))
    parser.add_argument("--zero-start-iter", type=int, default=300)
    args = parser.parse_args()
    print(f"{'task':>9} | {'open loop it':>12} {'s':>6} | {'regulator start: it':>19} {'s':>6} {'s/it':>5} status"
          f" | {'K = 0 start: it':>15} {'s':>6} status")
    for task in args.task.split(","):
        if reaching.continuation(task)[1]:
            sol, continued = reaching.solve_task(task)
            steps = ", ".join(f"{s['value']:g} on N = {s['nodes']}: {s['iterations']} it {s['solve_time_s']:.0f} s"
                              for s in continued["steps"])
            print(f"{task:>9} | continuation in {continued['parameter']} from the circle: {sol.iterations} it "
                  f"{sol.solve_time_s:.1f} s {sol.solver_status} ({steps})", flush=True)
            continue
        prob = reaching.problem(task)
        open_problem = dataclasses.replace(prob, feedback=None, constraints=())
        plan = solve(open_problem, guess=guess(open_problem))
        sol = solve(prob, guess=guess(open_problem))
        own = sol.iterations - plan.iterations, sol.solve_time_s - plan.solve_time_s
        line = (f"{task:>9} | {plan.iterations:>12} {plan.solve_time_s:>6.1f} | {own[0]:>19} {own[1]:>6.1f} "
                f"{own[1] / max(own[0], 1):>5.2f} {sol.solver_status}")
        if args.zero_start_iter > 0:
            zero = solve(prob, warm_start=plan, max_iter=args.zero_start_iter)
            line += f" | {zero.iterations:>15} {zero.solve_time_s:>6.1f} {zero.solver_status}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
