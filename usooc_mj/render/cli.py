"""`usooc render` on a study's results folder, and `python -m usooc_mj.render` (a preview of a model
with made-up motion)."""

import sys
import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .. import modelpath
from ..program_results import ProgramResults
from ..sweep import alpha_tag
from .encoding import write_still, write_video
from .framing import FreeCamera
from .scene import MIN_SPREAD_PX, Panel, Renderer, default_slowmo, demo_panel, frame_and_place, frame_times, iter_frames
from .settings import RenderError, load_model


def resolve_model(results) -> Path:
    """The study's MJCF: the recorded path, else the shipped model of the same file name. Warns on
    stderr, naming both hashes, when that file's SHA-256 is not the one the study recorded."""
    from .. import mjmodels
    from ..fingerprint import file_sha256

    recorded = results.model_path
    if recorded.is_file():
        path = recorded
    else:
        try:
            path = mjmodels.path(recorded.stem)
        except FileNotFoundError:
            path = None
        if path is None or not path.is_file():
            raise RenderError(f"the study's model {recorded} does not exist (moved?) and no shipped model has "
                              "that name")
        print(f"note: {recorded} is gone; rendering with the shipped {path}", file=sys.stderr)
    sha = file_sha256(path)
    if results.model_sha256 is not None and sha != results.model_sha256:
        print(f"warning: {path} has changed since the study ran (SHA-256 {sha}, recorded {results.model_sha256}); "
              "the replay is drawn on the model as it is now", file=sys.stderr)
    return path


def panel_from_results(results, alpha: float, trials: int, title: Optional[str] = None) -> Panel:
    """The mean motion and the first `trials` Monte Carlo trials of α from a StudyResults folder."""
    try:
        sol = results.solution(alpha)
        mc = results.montecarlo(alpha)
    except KeyError as err:
        raise RenderError(str(err.args[0]) if err.args else str(err)) from None
    if trials < 0:
        raise RenderError(f"--trials must be ≥ 0, got {trials}")
    if trials > mc.n:
        raise RenderError(f"α = {alpha:g} has {mc.n} simulated trials in {results.folder}; --trials {trials} "
                          f"asks for more (use --trials ≤ {mc.n}, or rerun the study with --rollouts {trials})")
    nq = mc.qpos.shape[2]
    if not np.allclose(sol.t, mc.t):
        raise RenderError(f"α = {alpha:g}: the solution and its Monte Carlo replay are on different grids")
    struck = np.any(np.asarray(mc.xi[:trials]) != 0, axis=1)
    onset = results.summary.get("inputs", {}).get("disturbance_onset_s")
    return Panel(mc.t, sol.m[:, :nq], mc.qpos[:trials], struck,
                 title or f"{results.study}   alpha = {alpha:g}", onset)


RENDERS = "renders.json"  # in a results folder: what `usooc render` wrote of it, read by `usooc report`


def poster_path(video: Path) -> Path:
    """The poster frame written beside a video: FILE.mp4 → FILE.poster.png."""
    return Path(video).with_suffix(".poster.png")


def record_render(folder: Path, kind: str, path: Path, alphas, poster: Optional[Path] = None) -> None:
    """Add {kind: "video" | "still", path (absolute), alphas} to the folder's renders.json (one
    entry per path, the latest kept), with "poster" (absolute), the video's poster frame, where
    given; atomically; a folder that cannot be written is left as it is."""
    import json

    from ..solution import save_text

    record = Path(folder) / RENDERS
    try:
        entries = json.loads(record.read_text()) if record.is_file() else []
    except (OSError, ValueError):
        entries = []
    path = str(Path(path).resolve())
    entry = {"kind": kind, "path": path, "alphas": list(alphas)}
    if poster is not None:
        entry["poster"] = str(Path(poster).resolve())
    entries = [e for e in entries if e.get("path") != path] + [entry]
    try:
        save_text(record, json.dumps(entries, indent=1))
    except OSError:
        print(f"note: could not record the render in {record}; `usooc report` will not link it", file=sys.stderr)


def panel_from_task(results, task: str, trials: int) -> Panel:
    """The mean motion and the first `trials` replayed trials of a program's task
    (usooc_mj.program_results.ProgramResults); the mean alone where the task has no replay."""
    sol = results.solution(task)
    mc = results.montecarlo(task)
    nq = results_nq(results)
    if trials < 0:
        raise RenderError(f"--trials must be ≥ 0, got {trials}")
    if mc is None:
        if trials:
            print(f"note: {task} has no saved replay in {results.folder}; drawing its mean motion alone",
                  file=sys.stderr)
        return Panel(sol.t, sol.m[:, :nq], None, None, f"{results.study}   {task}")
    if trials > mc.n:
        raise RenderError(f"{task} has {mc.n} simulated trials in {results.folder}; --trials {trials} asks for more")
    struck = np.any(np.asarray(mc.xi[:trials]) != 0, axis=1)
    return Panel(mc.t, sol.m[:, :nq], mc.qpos[:trials], struck, f"{results.study}   {task}")


def results_nq(results) -> int:
    """The number of joint positions of the model a program's results ran on."""
    return load_model(resolve_model(results)).nq


def _check_writable(path: Path, kinds: Sequence[str], what: str):
    if path.suffix.lower() not in kinds:
        raise RenderError(f"{what} {path} must end in {' or '.join(kinds)}")
    if path.is_dir():
        raise RenderError(f"cannot write {what} {path}: it is a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        existed = path.exists()
        with open(path, "ab"):
            pass
        if not existed:
            path.unlink()
    except OSError as err:
        raise RenderError(f"cannot write {what} {path}: {err.strerror or err}") from None


class _Progress:
    """Progress on stderr: a rewritten line on a terminal, a line every 10 % otherwise."""

    def __init__(self, label, stream=None):
        self.label, self.stream, self.start, self.last = label, stream or sys.stderr, None, -1

    def __call__(self, done, total):
        now = time.perf_counter()
        if self.start is None:  # the rate leaves out the first frame (start-up of ffmpeg and the scene)
            self.start = now
        rate = f", {(done - 1) / (now - self.start):.1f} frames/s" if done > 1 else ""
        msg = f"{self.label}: frame {done}/{total}{rate}"
        if self.stream.isatty():
            print("\r" + msg, end="\n" if done == total else "", file=self.stream, flush=True)
        else:
            decile = int(10 * done / total)
            if decile != self.last or done == total:
                self.last = decile
                print(msg, file=self.stream, flush=True)


def cmd_render(args) -> int:
    """`usooc render RESULTS --alpha ... [--out X.mp4 | --still X.png --time T]`; returns an exit code."""
    from ..results import StudyResults

    folder = Path(args.results)
    if not folder.is_dir():
        raise RenderError(f"results folder {folder} does not exist; run `usooc study NAME --out {folder}` first")
    if (args.alpha is None) == (args.task is None):
        raise RenderError("give --alpha (the α of a sweep's folder) or --task (a task of reaching's folder)")
    if args.task is not None:  # a study that is not a sweep: its tasks by name
        results = ProgramResults(folder)
        alphas = list(args.task)
        for task in alphas:
            results.record(task)
    else:
        results = StudyResults(folder)
        alphas = list(args.alpha)
        if not alphas:
            raise RenderError("--alpha needs at least one value")
        for a in alphas:  # every α must be there before anything is drawn
            try:
                results.record(a)
            except KeyError as err:
                raise RenderError(err.args[0]) from None
    if args.layout == "single" and len(alphas) > 1:
        raise RenderError(f"--layout single shows one α or task; for {alphas} use --layout grid")
    panels = [panel_from_task(results, a, args.trials) if args.task is not None
              else panel_from_results(results, a, args.trials) for a in alphas]
    model_path = resolve_model(results)
    still = Path(args.still) if args.still else None
    out = Path(args.out) if args.out else None
    if still is None and out is None:
        tags = alphas if args.task is not None else [alpha_tag(a) for a in alphas]
        out = Path("renders") / f"{results.study}_{'_'.join(tags)}.mp4"
    if out is not None:
        _check_writable(out, (".mp4",), "the video")
    if still is not None:
        _check_writable(still, (".png", ".jpg", ".jpeg"), "the still")
    if args.time is not None and still is None:
        raise RenderError("--time sets the time of a still; give --still FILE.png")
    if args.slowmo is not None and not args.slowmo > 0:
        raise RenderError(f"--slowmo must be > 0, got {args.slowmo}")
    if args.spread is not None and not args.spread > 0:
        raise RenderError(f"--spread must be > 0, got {args.spread}")
    if args.fps is not None and not args.fps > 0:
        raise RenderError(f"--fps must be > 0, got {args.fps}")
    if out is not None and (args.width % 2 or args.height % 2):
        raise RenderError(f"H.264 needs an even --width and --height, got {args.width}×{args.height}")
    t0, t1 = min(p.t[0] for p in panels), max(p.t[-1] for p in panels)
    slowmo = default_slowmo(t1 - t0) if args.slowmo is None else args.slowmo
    ts = t1 if args.time is None else args.time
    if not t0 - 1e-9 <= ts <= t1 + 1e-9:
        raise RenderError(f"--time {ts} is outside the movement, [{t0:g}, {t1:g}] s")
    free = FreeCamera(args.azimuth, args.elevation, args.distance, args.lookat)
    if args.distance is not None and not args.distance > 0:
        raise RenderError(f"--distance must be > 0, got {args.distance}")
    with Renderer(model_path, args.width, args.height, camera=args.camera, fps=args.fps, samples=args.samples,
                  free=free, hide_static=args.hide_static) as renderer:
        # the camera, the moving bodies and the captions, over the whole replay of every panel
        panels, spread = frame_and_place(renderer, panels, args.spread, slowmo)
        fps = renderer.settings.fps
        if args.spread is None and spread != 1:
            print(f"the trials' spread at T is under {MIN_SPREAD_PX} px: their deviations from the mean are drawn "
                  f"×{spread:g} (--spread K to choose, --spread 1 for true size)")
        if still is not None:
            image = next(iter_frames(model_path, panels, [ts], slowmo=slowmo, renderer=renderer))
            write_still(still, image)
            record_render(folder, "still", still, alphas)
            print(f"still: {still} ({image.shape[1]}×{image.shape[0]}, t = {ts:.3f} s)")
        if out is not None:
            times = frame_times(t0, t1, fps, slowmo)
            frames = iter_frames(model_path, panels, times, slowmo=slowmo, renderer=renderer)
            n = write_video(out, frames, fps, _Progress(f"rendering {out.name}"), len(times))
            poster = poster_path(out)  # the frame at T, shown before the video plays
            write_still(poster, next(iter_frames(model_path, panels, [t1], slowmo=slowmo, renderer=renderer)))
            record_render(folder, "video", out, alphas, poster)
            print(f"video: {out} ({n} frames at {fps:g} fps, {n / fps:.2f} s"
                  + (f", {slowmo:g}x slow motion" if slowmo != 1 else "") + f"), poster frame: {poster}")
    return 0


def _demo_main(argv=None):
    """`python -m usooc_mj.render MODEL OUT.png|OUT.mp4 [--time T] [--keyframes A,B]`: a synthetic preview
    (demo_panel) of a model's framing, traces and ghosts, with no study needed."""
    import argparse

    from .. import mjmodels

    p = argparse.ArgumentParser(prog="python -m usooc_mj.render", description=_demo_main.__doc__.split(":")[0])
    p.add_argument("model", help="a shipped model name, an MJCF path or PACKAGE:PATH (a file of an installed package)")
    p.add_argument("out", help="OUT.png for a still, OUT.mp4 for a clip")
    p.add_argument("--time", type=float, default=0.45, help="time of the still (default 0.45 s)")
    p.add_argument("--keyframes", help="start,end keyframe names to move between")
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    args = p.parse_args(argv)
    path = modelpath.resolve_model(args.model) if args.model.endswith(".xml") else mjmodels.path(args.model)
    keys = args.keyframes.split(",") if args.keyframes else None
    panel = demo_panel(path, n=args.trials, keyframes=keys)
    out = Path(args.out)
    if out.suffix.lower() == ".mp4":
        _check_writable(out, (".mp4",), "the video")
        with Renderer(path, args.width, args.height) as r:
            write_video(out, iter_frames(path, panel, renderer=r), r.settings.fps)
    else:
        _check_writable(out, (".png", ".jpg", ".jpeg"), "the still")
        write_still(out, next(iter_frames(path, panel, [args.time], width=args.width, height=args.height)))
    print(out)
    return 0
