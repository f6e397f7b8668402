"""The `usooc` command line.

    usooc study NAME|FILE.toml|MODULE.py:NAME [--alpha 0,0.5,1] [--rollouts N] [--seed S] [--model FILE.xml] [--out DIR]
                     [--backend mujoco|symbolic] [--transcription usooc|mixture|ensemble] [--noise-free]
                     [--nodes N] [--max-iter N] [--workers N | --scheduler ADDRESS] [--quiet] [--report]
    usooc study reaching [--task NAME ...] [--rollouts N] [--seed S] [--out DIR] [--quiet] [--report]
    usooc study standing_balance [--rollouts N] [--seed S] [--out DIR] [--quiet] [--report]
    usooc render RESULTS --alpha A|--task NAME [--trials N] [--layout single|grid] [--out FILE.mp4 | --still FILE.png]
                 [--camera NAME | --azimuth DEG --elevation DEG --distance M --lookat X,Y,Z] [--hide-static]
    usooc validate RESULTS [--alpha A | --task NAME] [--rollouts 100000] [--seed S] [--model FILE.xml] [--noise-scale K]
                   [--out FOLDER] [--overwrite]
    usooc report RESULTS [--out FILE.html] [--no-stills]
    usooc check MODEL.xml|PACKAGE:PATH [--duration T --nodes N]
    usooc compare RESULTS_A RESULTS_B [--names usooc,ensemble] [--measure mean_stiffness]
"""

import argparse
import sys
from pathlib import Path

from . import studies
from .dynamics import HESSIANS
from .errors import ModelError, SimulationError
from .interrupt import Interrupted, catching_stops
from .modelpath import resolve_model
from .progress import reporter_for
from .registry import default_out, programs
from .solver import TRANSCRIPTIONS


def _alphas(text):
    try:
        return [float(a) for a in text.split(",") if a.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--alpha takes comma-separated numbers in [0, 1], got {text!r}")


def _point(text):
    try:
        point = [float(v) for v in text.split(",")]
    except ValueError:
        point = []
    if len(point) != 3:
        raise argparse.ArgumentTypeError(f"takes a point x,y,z in m, got {text!r}")
    return point


def _print_table(records, key, measures, window=None):
    """One line per α record under a header row; `measures` are the record keys of the study's figure
    panels.

    The self-check (usooc_mj.agreement) follows the replay's columns: `sd ratio` (sampled/predicted
    sd of the outcome at T) and `offset/sd` ((sampled − predicted mean)/predicted sd), each ± the
    half-width of its 95 % sampling interval, and a `!` on an α whose replay disagrees with its
    prediction beyond sampling; footnotes after the table say which α and what that means (a
    warning: the exit status does not change). The `success` column is shown, and explained, only
    when a record has a success rate; `window` (target, halfwidth) of the outcome puts the numbers of
    the study's target window in that explanation."""
    from .agreement import RULE, disagrees, short

    done = [r for r in records if r["converged"]]
    success = any("success_rate" in r["montecarlo"] for r in done)
    head = (f"{'α':>6} {'conv':>5} {'iter':>5} {'solve s':>8} {'cost':>10}"
            + "".join(f" {k.replace('mean_', '')[:9]:>9}" for k in measures)
            + f" {'pred mean':>9} {'pred sd':>8} {'MC mean':>8} {'MC sd':>7}" + (f" {'success':>7}" if success else "")
            + f" {'sd ratio':>10} {'offset/sd':>11}")
    print(head)
    print("-" * len(head))
    for r in records:
        line = (f"{r['alpha']:6.3f} {str(r['converged']):>5} {r['iterations']:5d} {r['solve_time_s']:8.2f} "
                f"{r['cost']:10.4g}")
        if r["converged"]:
            p, mc = r["predicted"], r["montecarlo"]
            line += "".join(f" {r[k]:9.4g}" for k in measures)
            line += (f" {p[key + '_T_mean']:9.4f} {p[key + '_T_sd']:8.4f} {mc[key + '_T_mean']:8.4f} "
                     f"{mc[key + '_T_sd']:7.4f}")
            if success:
                line += f" {100 * mc['success_rate']:6.1f}%" if "success_rate" in mc else f" {'—':>7}"
            ratio, offset = short(r.get("agreement"))
            line += f" {ratio:>10} {offset:>11}" + (" !" if disagrees(r.get("agreement")) else "")
        else:
            line += f"  {r['solver_status']}"
        print(line)
    if not done:
        return
    print(f"\nsd ratio: sampled/predicted sd of {key} at T; offset/sd: (sampled − predicted mean)/predicted sd; "
          "each ± the half-width of its 95 % sampling interval.")
    print(f"{RULE[0].upper() + RULE[1:]}; ! marks one that does not.")
    if success:
        inside = f", {window[0]:.4g} ± {window[1]:.4g}" if window else ""
        print(f"success: the share of trials whose {key} at T lies within the study's target window{inside}.")
    marked = [r for r in done if disagrees(r.get("agreement"))]
    if marked:
        which = ", ".join(f"{r['alpha']:.3f}" for r in marked)
        print(f"! warning: at α = {which} the replay disagrees with the prediction beyond sampling: an interval "
              "lies wholly outside its band, so the predicted moments do not describe the outcome there "
              "(the solves themselves succeeded).")


SWEEP_ONLY = ("alpha", "model", "backend", "transcription", "noise_free", "nodes", "max_iter", "warm_start",
              "hessian", "scheduler", "reverse")  # `usooc study` options that only a sweep over α takes (and --workers)


def cmd_program(args, program):
    """`usooc study NAME` for a study that is not a sweep (usooc_mj.registry.Program): its module
    command's run into --out (default results/NAME), the records' table printed by it; 1 if any
    record did not converge."""
    from .sweep import check_writable

    given = [f"--{k.replace('_', '-')}" for k in SWEEP_ONLY if getattr(args, k) not in (None, False)]
    given += ["--workers"] if args.workers != 1 else []
    given += [f"--{k}" for k in ("task", "rollouts", "seed") if getattr(args, k) is not None and k not in program.options]
    if given:
        takes = ", ".join(f"--{k}" for k in program.options)
        raise ValueError(f"{program.name} is not a sweep over α ({program.about}): {', '.join(given)} does not "
                         f"apply; it takes {takes}, --out and --report")
    if args.rollouts is not None and args.rollouts < 0 or args.seed is not None and args.seed < 0:
        raise ValueError("--rollouts and --seed must be ≥ 0")
    out = Path(args.out) if args.out else default_out(program.name)
    check_writable(out)
    options = {k: getattr(args, k) for k in program.options if getattr(args, k) is not None}
    with catching_stops():
        try:
            records = program.run(out, **options)
        except Interrupted as stop:
            print(f"\n{stop}: every finished record is kept in {out}", file=sys.stderr)
            return stop.exit_status
    print(f"\nresults: {out}/summary.json")
    if args.report:
        from .report import write_report

        print(f"report: {write_report(out)}")
    failed = [r.get("task") or r.get("model") or "?" for r in records if not r.get("converged")]
    if failed:
        print(f"error: the solve did not converge for {failed}", file=sys.stderr)
        return 1
    return 0


def cmd_study(args):
    from .figures import study_figure
    from .results import StudyResults
    from .resolve import resolve
    from .sweep import check, run
    from .time_courses import time_course_figure

    program = programs().get(args.name)
    if program is not None:
        return cmd_program(args, program)
    if args.task is not None:
        raise ValueError(f"--task is an option of the reaching study, not of {args.name}")
    study = resolve(args.name)
    out = Path(args.out) if args.out else default_out(study.name)
    model = resolve_model(args.model) if args.model else None
    alphas = list(study.alphas if args.alpha is None else args.alpha)
    if args.reverse:
        alphas.reverse()
    seed = study.seed if args.seed is None else args.seed
    if args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    options = dict(alphas=alphas, rollouts=args.rollouts, seed=seed, model_path=model, backend=args.backend,
                   nodes=args.nodes, max_iter=args.max_iter, transcription=args.transcription,
                   noise_free=args.noise_free, warm_start=args.warm_start, hessian=args.hessian,
                   reporter=reporter_for(args.quiet))
    try:
        with catching_stops():
            if args.scheduler is None and args.workers == 1:
                records = run(study, out, **options)
            else:
                from .distributed import client_for

                check(study, out, **{k: v for k, v in options.items() if k != "reporter"})  # before a cluster starts
                with client_for(args.workers, args.scheduler) as client:
                    records = run(study, out, distributed=client, **options)
    except Interrupted as stop:
        print(f"\n{stop}: the α in flight was not recorded; every finished α is kept in {out} and listed "
              f"in {out}/summary.json (usooc validate and usooc report read it). Run the same command again "
              "to resume.", file=sys.stderr)
        return stop.exit_status
    print()
    outcome = study.outcome
    _print_table(records, outcome.key, list(dict.fromkeys(p.key for p in study.panels)),
                 window=None if outcome.halfwidth is None else (outcome.target, outcome.halfwidth))
    written = []
    if any(r["converged"] for r in records):  # a figure of nothing converged would be empty
        results = StudyResults(out)
        drawn = [(out / "figure.png", lambda path: study_figure(results, path, study.panels, study.outcome.state,
                                                                study.outcome.label, variable=study.variable)),
                 (out / "time_courses.png", lambda path: time_course_figure(results, path))]
        drawn += [(out / f"{name}.png", lambda path, draw=draw: draw(results, path)) for name, draw in study.figures.items()]
        for path, draw in drawn:
            before = path.stat().st_mtime_ns if path.is_file() else None
            draw(path)
            if path.is_file() and path.stat().st_mtime_ns != before:
                written.append(str(path))
    converged = any(r["converged"] for r in records)
    figures = f", figure: {', '.join(written)}" if written else "" if converged else ", no figure: no α converged"
    print(f"\nresults: {out}/summary.json{figures}")
    if args.report:
        from .report import write_report

        print(f"report: {write_report(out)}")
    failed = [r["alpha"] for r in records if not r["converged"]]
    if failed:
        print(f"error: the solve did not converge for α = {failed}", file=sys.stderr)
        return 1
    return 0


def cmd_validate(args):
    """Replay a study's saved plans again and print predicted against sampled moments at T, with z."""
    if args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    options = dict(rollouts=args.rollouts, seed=args.seed, noise_scale=args.noise_scale,
                   progress=lambda msg: print(msg, flush=True), out=args.out, overwrite=args.overwrite)
    if args.task is None:
        from .validate import validate

        options.update(alphas=args.alpha, model_path=args.model)
    else:  # a study of named tasks (usooc study reaching)
        from .validate_tasks import validate_tasks as validate

        if args.alpha is not None or args.model is not None:
            raise ValueError("--task replays a reaching task's plan on its own model: give no --alpha or --model")
        options.update(tasks=args.task)
    with catching_stops():
        try:
            if args.scheduler is None and args.workers == 1:
                report = validate(args.results, **options)
            else:
                from .distributed import client_for

                with client_for(args.workers, args.scheduler) as client:
                    report = validate(args.results, client=client, **options)
        except Interrupted as stop:
            print(f"\n{stop}: nothing was written", file=sys.stderr)
            return stop.exit_status
    print(f"\n{'α':>6} {'state':>22} {'pred sd':>10} {'MC sd':>10} {'z sd':>7} {'z mean':>7}")
    for entry in report["alphas"].values():
        if "title" in entry:
            print(entry["title"])
        for name, term in entry["terminal"].items():
            z = lambda v: "—" if v is None or v != v else f"{v:7.2f}"  # noqa: E731
            print(f"{entry['alpha']:6.3f} {name:>22} {term['predicted_sd']:10.4g} {term['sampled_sd']:10.4g} "
                  f"{z(term['z_sd']):>7} {z(term['z_mean']):>7}")
        worst = entry["max_abs_z"]
        print(f"{'':6} largest |z| at T: mean {worst['terminal_mean']:.2f}, sd {worst['terminal_sd']:.2f}, "
              f"covariance {worst['terminal_cov']:.2f}; over time: mean {worst['mean_over_time']:.2f}, "
              f"sd {worst['sd_over_time']:.2f}")
        for copy in entry.get("copies", []):
            xi = ", ".join(f"{v:g}" for v in copy["xi"])
            if "max_abs_z" not in copy:
                print(f"{'':6} copy ξ = {xi} (weight {copy['weight']:.3g}): {copy['n']} trials drew it, none compared")
                continue
            cz = {k: "—" if v is None else f"{v:.2f}" for k, v in copy["max_abs_z"].items()}
            print(f"{'':6} copy ξ = {xi} (weight {copy['weight']:.3g}), its {copy['n']} trials: largest |z| at T "
                  f"mean {cz['terminal_mean']}, sd {cz['terminal_sd']}")
    out = args.out or args.results
    print(f"\nreport: {out}/validation.json, figure: {out}/validation.png")
    return 0


def cmd_report(args):
    """Write the HTML page of a results folder (usooc_mj.report) and print its path."""
    from .report import write_report

    page = write_report(args.results, args.out, stills=not args.no_stills, log=lambda msg: print(msg, flush=True))
    print(f"report: {page}")
    return 0


def cmd_check(args):
    """Print what a study would see of a model; 0 when usable (warnings or not), 2 when not."""
    from .check import inspect

    if (args.duration is None) != (args.nodes is None):
        raise ValueError("give --duration and --nodes together (the grid h = duration/nodes to check)")
    report = inspect(args.model, args.duration, args.nodes)
    print(report.text())
    return 0 if report.usable else 2


def cmd_compare(args):
    """Print, as a Markdown table, sweep A against sweep B per α that both solved (results.compare_sweeps)."""
    from .results import compare_sweeps

    names = tuple(n.strip() for n in args.names.split(","))
    if len(names) != 2 or not all(names):
        raise ValueError(f"--names takes two comma-separated names, got {args.names!r}")
    a, b, key = *names, args.measure
    fmt = lambda v, spec: "—" if v is None else format(v, spec)  # noqa: E731
    rows = compare_sweeps(args.a, args.b, names, measures=(key,))  # read both before printing anything
    print(f"| α | {a} cost | {b} cost | relative cost difference | {a} {key} | {b} {key} | {key} difference "
          f"| {a} sd at T, predicted / replayed | {b} sd at T, predicted / replayed |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        costs = [fmt(row[f"{n}_cost"], ".6g") + ("" if row[f"{n}_converged"] else f" ({row[f'{n}_status']})")
                 for n in names]
        print(f"| {row['alpha']:.4f} | {costs[0]} | {costs[1]} | {fmt(row['relative_cost_difference'], '.2e')} "
              f"| {fmt(row[f'{a}_{key}'], '.4g')} | {fmt(row[f'{b}_{key}'], '.4g')} "
              f"| {fmt(row[f'{key}_difference'], '+.3g')} | "
              + " | ".join(f"{fmt(row[f'{n}_predicted_sd'], '.4g')} / {fmt(row[f'{n}_sampled_sd'], '.4g')}" for n in names)
              + " |")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="usooc", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("study", help="solve, replay and plot a study over disturbance probabilities α")
    p.add_argument("name", help=f"a shipped study ({', '.join(studies.NAMES + studies.PROGRAMS)}), a study file "
                                "(path.toml) or path/to/module.py:NAME")
    p.add_argument("--task", action="append", help="reaching only: a task to run (repeat for several; default: all)")
    p.add_argument("--alpha", type=_alphas, help="comma-separated α values (default: the study's)")
    p.add_argument("--rollouts", type=int, help="Monte Carlo trials per α (default: the study's)")
    p.add_argument("--seed", type=int, help="seed of the Monte Carlo replay (default: the study's, else 0)")
    p.add_argument("--model", help="an MJCF file (or PACKAGE:PATH, a file of an installed package) to use instead "
                                   "of the study's model")
    p.add_argument("--out", help="output folder (default results/NAME)")
    p.add_argument("--backend", choices=("mujoco", "symbolic"),
                   help="dynamics from MuJoCo finite differences or CasADi expressions (default: the study's)")
    p.add_argument("--transcription", choices=TRANSCRIPTIONS,
                   help="Problem 1's moment equations ('usooc'), the mixture (one mean and covariance per value of "
                        "ξ, Gauss–Hermite values for a Gaussian ξ) or the exact ensemble (the mixture without "
                        "noise; implies --noise-free); default: the study's, else 'usooc'")
    p.add_argument("--noise-free", action="store_true",
                   help="switch motor noise off and start from x0 = m0 exactly (the ensemble's setting)")
    p.add_argument("--nodes", type=int, help="collocation intervals N (default: the study's)")
    p.add_argument("--max-iter", type=int, help="Ipopt iteration limit (default: the study's, else 3000)")
    p.add_argument("--warm-start", action=argparse.BooleanOptionalAction,
                   help="start each α from the solution of the α solved before it (default: the study's choice)")
    p.add_argument("--hessian", choices=HESSIANS,
                   help="what Ipopt gets as the Lagrangian's Hessian: 'exact' (every second derivative: the symbolic "
                        "backend's default; on MuJoCo's, third differences added, several times the time an "
                        "iteration), 'taylor' (the MuJoCo backend's default: the Hessian of each node's "
                        "second-order Taylor model, the curvature of f and y, not of A, C, G), 'gauss-newton' "
                        "(positive semidefinite: the cost as a sum of squares, no constraint curvature), "
                        "'adaptive' (Gauss–Newton until the iterates are feasible, then Newton, in one solve) or "
                        "'lbfgs' (quasi-Newton); default: the backend's first")
    p.add_argument("--workers", type=int, default=1,
                   help="solve on a local Dask cluster of this many worker processes, the α in contiguous chains "
                        "(default 1: here, one α after another)")
    p.add_argument("--scheduler", help="solve on the Dask cluster at this address (tcp://host:8786) instead")
    p.add_argument("--quiet", action="store_true", help="print no progress (the table and errors only)")
    p.add_argument("--reverse", action="store_true",
                   help="solve the α in reverse order (with warm starts, a check for hysteresis)")
    p.add_argument("--report", action="store_true", help="also write the results' HTML page, OUT/report.html "
                                                         "(`usooc report`)")
    p.set_defaults(func=cmd_study)

    r = sub.add_parser("render", help="render a study's Monte Carlo replay as a video or a still")
    r.add_argument("results", help="a study's output folder (from `usooc study`)")
    r.add_argument("--alpha", type=_alphas, help="α value(s) to show; several with --layout grid")
    r.add_argument("--task", action="append", help="instead of --alpha, for a folder of `usooc study reaching`: a task "
                                                   "to show (repeat with --layout grid)")
    r.add_argument("--trials", type=int, default=20, help="sampled trials drawn as ghosts (default 20)")
    r.add_argument("--layout", choices=("single", "grid"), default="single", help="one panel, or one per α")
    r.add_argument("--out", help="output video (.mp4)")
    r.add_argument("--still", help="output still image (.png) instead of a video")
    r.add_argument("--time", type=float, help="time of the still, s (default: the end)")
    r.add_argument("--width", type=int, default=640, help="pixels per panel, across (default 640)")
    r.add_argument("--height", type=int, default=480, help="pixels per panel, down (default 480)")
    r.add_argument("--fps", type=float, help="frame rate (default: the model's or the study's)")
    r.add_argument("--slowmo", type=float,
                   help="slow-motion factor (default: the smallest that makes the clip last 3 s; 1: real time)")
    r.add_argument("--spread", type=float,
                   help="draw each trial's deviation from the mean K times larger (default: the factor that makes "
                        "the spread at T at least 10 px, 1 if it is already; stated in the caption)")
    r.add_argument("--camera", help="an MJCF camera of the model to film with (default: the camera the model's "
                                    "usooc_render settings name, else a free camera framing the bodies that move)")
    r.add_argument("--azimuth", type=float, help="free camera: azimuth in degrees (default: framed, looking across "
                                                 "the plane in which the moving bodies move)")
    r.add_argument("--elevation", type=float, help="free camera: elevation in degrees, < 0 looking down (default: framed)")
    r.add_argument("--distance", type=float, help="free camera: distance in m from the point looked at (default: "
                                                  "the nearest that holds every moving body over the whole replay)")
    r.add_argument("--lookat", type=_point, help="free camera: the point looked at, x,y,z in m (default: the centre "
                                                 "of the moving bodies over the whole replay)")
    r.add_argument("--hide-static", action="store_true",
                   help="leave out the geoms of the bodies that never move (a skeleton around one moving limb)")
    r.add_argument("--samples", type=int,
                   help="multisamples per pixel (default: 0 on a software renderer such as Mesa's llvmpipe, where 4 "
                        "costs 2-2.5x the time; else the MJCF's <visual><quality offsamples>, 4 if unset)")
    r.set_defaults(func=lambda args: __import__("usooc_mj.render", fromlist=["cmd_render"]).cmd_render(args))

    v = sub.add_parser("validate", help="replay a study's saved plans again (chunked) and compare the moments, with z-scores")
    v.add_argument("results", help="a study's output folder (from `usooc study`)")
    v.add_argument("--alpha", type=_alphas, help="the α to replay (default: every converged one)")
    v.add_argument("--rollouts", type=int, default=100_000, help="trials per α (default 100000)")
    v.add_argument("--seed", type=int, default=0, help="seed of the replay (default 0)")
    v.add_argument("--model", help="replay the plans on this MJCF (or PACKAGE:PATH) instead (a model error the plan "
                                   "did not know)")
    v.add_argument("--noise-scale", type=float, default=1.0,
                   help="scale every motor-noise intensity σ by this factor (1.1: a negative control)")
    v.add_argument("--task", action="append", help="instead of --alpha, for a folder of `usooc study reaching`: a task "
                                                   "to replay (repeat for several; default every converged one)")
    v.add_argument("--out", help="folder for validation.json and validation.png (default: RESULTS)")
    v.add_argument("--overwrite", action="store_true", help="replace a validation already in that folder")
    v.add_argument("--workers", type=int, default=1, help="replay the chunks on a local Dask cluster of this many workers")
    v.add_argument("--scheduler", help="replay the chunks on the Dask cluster at this address instead")
    v.set_defaults(func=cmd_validate)

    h = sub.add_parser("report", help="one HTML page of a study's results: inputs, every α, figures, stills, videos")
    h.add_argument("results", help="a study's output folder (from `usooc study`)")
    h.add_argument("--out", help="the page to write (default RESULTS/report.html); figures and stills are embedded, "
                                 "videos linked relatively")
    h.add_argument("--no-stills", action="store_true", help="draw no still of the replay (no OpenGL needed)")
    h.set_defaults(func=cmd_report)

    k = sub.add_parser("check", help="what a study would see of an MJCF model: states, controls, warnings")
    k.add_argument("model", help="the MJCF file, or PACKAGE:PATH for a file of an installed package "
                                 "(myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml)")
    k.add_argument("--duration", type=float, help="movement duration T (s), to check the grid with --nodes")
    k.add_argument("--nodes", type=int, help="collocation intervals N, to check that the timestep divides T/N")
    k.set_defaults(func=cmd_check)

    c = sub.add_parser("compare", help="two sweeps of one study side by side (cost and a measure per α)")
    c.add_argument("a", help="the first sweep's output folder")
    c.add_argument("b", help="the second sweep's output folder, with the same α")
    c.add_argument("--names", default="a,b", help="names of the two sweeps in the table (default a,b)")
    c.add_argument("--measure", default="mean_stiffness", help="the record key compared (default mean_stiffness)")
    c.set_defaults(func=cmd_compare)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ModelError, SimulationError, ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
