"""Explicit against implicit dynamics on the arm's deterministic reach (noise-free, α = 0; α = 1 too).

    nice -n 15 python benchmarks/bench_implicit.py [--quick] [--max-iter 1000]

Explicit: what the package solves (`solver.solve`, no coarse start), Hessian "taylor" (the
exact curvature of f and y by second differences; nothing else is dropped here, P ≡ 0) or
"lbfgs". It carries P (55 variables a node, ≡ 0 here); "explicit, no P" is the same explicit
dynamics without them (`solver.solve_ensemble`: at α ∈ {0, 1} its one copy is the deterministic
problem), which separates the form of the dynamics from the cost of the covariance variables. Implicit: `implicit_arm.solve_implicit` (accelerations as variables, the inverse-dynamics
residual M a + c − τ = 0 at the nodes, by mj_inverse), with the exact curvature of r and y by
second differences ("taylor") or L-BFGS, through the same Ipopt driver and variable scaling.
Each case is solved in both forms one after the other (explicit first), so that the two see the
same load on a shared machine; compare the ratios, the absolute times are noisy.

Starts: "min-jerk" is the arm study's guess (`arm.guess`; the implicit form adds a = the minimum-
jerk q̈); "constant" the engine's default (`solver.initial_guess`: the state integrated under a
constant 5 % command; the implicit form adds a = the forward dynamics' q̈ along it). Ipopt options:
"study" is the arm's monotone barrier (`arm.STUDY.solver.solver_options`), "default" the package's.

Columns: wall s is Ipopt's solve (as `Solution.solve_time_s`), FD s/it the part of it spent in
the finite differences (MuJoCo rows: the explicit form's batched mj_forward, the implicit form's
mj_inverse in a Python loop), setup s the transcription and the detection of the curvature pattern.
Then, per N and α, the two forms' optimum checked against each other: the cost difference, and the
implicit optimum evaluated in the explicit NLP (its cost and its largest defect).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from implicit_arm import solve_implicit  # noqa: E402

from usooc_mj.solver import solve, solve_ensemble  # noqa: E402
from usooc_mj.studies import arm  # noqa: E402
from usooc_mj.transcription import transcribe  # noqa: E402

FULL = [  # (alpha, N, Hessian, start, options)
    (0.0, 25, "taylor", "min-jerk", "study"),
    (0.0, 25, "taylor", "min-jerk", "default"),
    (0.0, 25, "taylor", "constant", "study"),
    (0.0, 25, "taylor", "constant", "default"),
    (0.0, 25, "lbfgs", "min-jerk", "study"),
    (0.0, 25, "lbfgs", "min-jerk", "default"),
    (0.0, 25, "lbfgs", "constant", "study"),
    (0.0, 75, "taylor", "min-jerk", "study"),
    (0.0, 75, "taylor", "min-jerk", "default"),
    (0.0, 75, "taylor", "constant", "study"),
    (0.0, 75, "taylor", "constant", "default"),
    (0.0, 75, "lbfgs", "min-jerk", "study"),
    (1.0, 25, "taylor", "min-jerk", "study"),
    (1.0, 75, "taylor", "min-jerk", "study"),
]
QUICK = [c for c in FULL if c[1] == 25 and c[2] == "taylor"]


def run_case(alpha, N, hessian, start, options, max_iter):
    """The forms on one case: three dicts (form, …, cost, x, u): explicit, explicit without P, implicit."""
    problem = arm.problem(alpha, nodes=N, noise_free=True)
    guess = arm.guess(problem) if start == "min-jerk" else None
    ipopt = dict(arm.STUDY.solver.solver_options) if options == "study" else None
    rows = []
    t0 = time.perf_counter()
    sol = solve(problem, guess=guess, ipopt=ipopt, hessian=hessian, max_iter=max_iter, coarse_nodes=None)
    total = time.perf_counter() - t0
    rows.append(dict(form="explicit", converged=sol.converged, status=sol.solver_status, iterations=sol.iterations,
                     seconds=sol.solve_time_s, fd=sol.stats["finite_differences_s"], setup=total - sol.solve_time_s,
                     cost=sol.cost, x=sol.m, u=sol.u))
    t0 = time.perf_counter()
    ens = solve_ensemble(problem, guess=guess, ipopt=ipopt, hessian=hessian, max_iter=max_iter, coarse_nodes=None)
    total = time.perf_counter() - t0
    rows.append(dict(form="explicit, no P", converged=ens.converged, status=ens.solver_status,
                     iterations=ens.iterations, seconds=ens.solve_time_s, fd=ens.stats["finite_differences_s"],
                     setup=total - ens.solve_time_s, cost=ens.cost, x=ens.m, u=ens.u))
    t0 = time.perf_counter()
    imp = solve_implicit(problem, guess, hessian=hessian, ipopt=ipopt, max_iter=max_iter)
    total = time.perf_counter() - t0
    rows.append(dict(form="implicit", converged=imp["converged"], status=imp["status"], iterations=imp["iterations"],
                     seconds=imp["seconds"], fd=imp["timing"]["finite_differences_s"], setup=total - imp["seconds"],
                     cost=imp["cost"], x=imp["x"], u=imp["u"]))
    for r in rows:
        r.update(alpha=alpha, N=N, hessian=hessian, start=start, options=options)
    return problem, rows


def explicit_check(problem, x, u):
    """The explicit NLP at the state and command (x, u) with P, D ≡ 0: (cost, largest |defect|)."""
    tr = transcribe(problem, "taylor", probe=(x, u))
    K, nx = x.shape
    w = tr.pack(x, np.zeros((K, nx, nx)), np.zeros((K, nx, problem.dynamics.nxi)), u)
    return tr.nlp.objective(w), float(np.abs(tr.nlp.constraints(w)).max())


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="N = 25, Hessian taylor only")
    parser.add_argument("--max-iter", type=int, default=1000)
    args = parser.parse_args()
    rows, checks = [], []
    for case in (QUICK if args.quick else FULL):
        problem, pair = run_case(*case, args.max_iter)
        rows += pair
        for r in pair:
            it = max(r["iterations"], 1)
            print(f"  {r['form']:8s} α={r['alpha']:g} N={r['N']} {r['hessian']:12s} {r['start']:8s} {r['options']:7s} "
                  f"{r['status']}: {r['iterations']} it, {r['seconds']:.2f} s ({r['seconds'] / it:.3f} s/it), "
                  f"cost {r['cost']:.8g}", flush=True)
        exp, _, imp = pair
        if exp["converged"] and imp["converged"] and case[2:] == ("taylor", "min-jerk", "study"):
            cost, defect = explicit_check(problem, imp["x"], imp["u"])
            checks.append((case[0], case[1], exp["cost"], imp["cost"], cost, defect))

    print("\n| form | α | N | Hessian | start | Ipopt options | converged | iterations | wall s | s/iteration "
          "| FD s/iteration | setup s | cost |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        it = max(r["iterations"], 1)
        conv = "yes" if r["converged"] else f"no ({r['status']})"
        print(f"| {r['form']} | {r['alpha']:g} | {r['N']} | {r['hessian']} | {r['start']} | {r['options']} | {conv} "
              f"| {r['iterations']} | {r['seconds']:.2f} | {r['seconds'] / it:.3f} | {r['fd'] / it:.3f} "
              f"| {r['setup']:.2f} | {r['cost']:.8g} |")

    print("\nimplicit / explicit and implicit / explicit without P, per case (same load): iterations, wall s, "
          "s/iteration")
    for exp, ens, imp in zip(rows[::3], rows[1::3], rows[2::3]):
        label = f"  α={exp['alpha']:g} N={exp['N']} {exp['hessian']} {exp['start']} {exp['options']}:"
        for ref in (exp, ens):
            if ref["converged"] and imp["converged"]:
                label += (f"  {imp['iterations'] / ref['iterations']:.2f}, {imp['seconds'] / ref['seconds']:.2f}, "
                          f"{(imp['seconds'] / imp['iterations']) / (ref['seconds'] / ref['iterations']):.2f};")
            else:
                label += f"  ({ref['form']} converged {ref['converged']}, implicit {imp['converged']});"
        print(label)

    print("\nsame optimum (taylor, min-jerk, study options): explicit cost, implicit cost, relative "
          "difference; the implicit optimum in the explicit NLP: its cost, largest defect")
    for alpha, N, ce, ci, cx, defect in checks:
        print(f"  α={alpha:g} N={N}: {ce:.10g}, {ci:.10g}, {abs(ci - ce) / abs(ce):.1e}; {cx:.10g}, {defect:.1e}")
    costs = {}
    for r in rows:
        if r["converged"]:
            costs.setdefault((r["alpha"], r["N"]), []).append(r["cost"])
    print("spread of the converged costs over every case of the same α and N (max − min) / min:")
    for (alpha, N), c in costs.items():
        print(f"  α={alpha:g} N={N}: {(max(c) - min(c)) / min(c):.1e} over {len(c)} solves")


if __name__ == "__main__":
    main()
