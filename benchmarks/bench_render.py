"""How fast `usooc render` draws: frames per second for each shipped model and MyoSuite's elbow.

    python benchmarks/bench_render.py [--frames 40] [--trials 20] [--width 640] [--height 480]
                                      [--models wrist,arm,myo_elbow] [--encode] [--breakdown]

Each model is drawn as `usooc render` draws it by default (the camera, multisampling and coarse
ghost meshes it chooses) with the mean motion, `--trials` ghosts and traces, from a synthetic replay
(usooc_mj.render.demo_panel: the drawing cost does not depend on where the trajectories come
from), and again with 4× multisampling (`usooc render --samples 4`). `myo_elbow` is MyoSuite's
1-dof elbow (myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml; left out when myo-sim is not
installed). With --encode the frames are also encoded to H.264 (what `usooc render --out` does),
timed apart. With --breakdown, where the time of one frame of the elbow goes: the same frame
without ghosts, with the ghosts' meshes as written, without traces, without the still skeleton.
The OpenGL backend is MUJOCO_GL's (EGL by default); the table's head names the GL renderer, the
cores and LP_NUM_THREADS (Mesa llvmpipe's rasteriser threads, the cores by default).
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from usooc_mj import mjmodels
from usooc_mj import render as R
from usooc_mj.modelpath import resolve_model
from usooc_mj.render.gl import gl_renderer

MYO_ELBOW = "myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml"


def model_path(name):
    """The MJCF of a shipped model's name, or of `myo_elbow`; None when myo-sim is not installed."""
    if name != "myo_elbow":
        return mjmodels.path(name)
    try:
        return resolve_model(MYO_ELBOW)
    except (FileNotFoundError, ValueError):
        return None


def bench(path, frames, trials, width, height, encode=False, **renderer_options):
    """(multisamples used, frames/s drawn, frames/s encoded or None) over `frames` frames of a
    synthetic replay, after one warm-up frame (scene, trace cache, GL state)."""
    keys = ("reach_start", "reach_end") if path.stem == "arm" else None
    try:
        panel = R.demo_panel(path, n=trials, T=0.5, K=101, keyframes=keys)
    except (KeyError, ValueError):
        panel = R.demo_panel(path, n=trials, T=0.5, K=101)
    r = R.Renderer(path, width, height, **renderer_options)
    msaa = int(r.model.vis.quality.offsamples)
    times = np.linspace(0.0, 0.5, frames)
    next(R.iter_frames(path, panel, times[:1], renderer=r))
    start = time.perf_counter()
    images = list(R.iter_frames(path, panel, times, renderer=r))
    render_fps = frames / (time.perf_counter() - start)
    r.close()
    encode_fps = None
    if encode:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            R.write_video(Path(tmp) / "bench.mp4", images, fps=60)
            encode_fps = frames / (time.perf_counter() - start)
    return msaa, render_fps, encode_fps


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--models", help="comma-separated shipped models and myo_elbow (default: all of them)")
    p.add_argument("--encode", action="store_true", help="also time H.264 encoding")
    p.add_argument("--breakdown", action="store_true", help="where the elbow's frame time goes")
    args = p.parse_args()
    shipped = sorted(q.stem for q in mjmodels.path("wrist").parent.glob("*.xml"))
    models = args.models.split(",") if args.models else shipped + ["myo_elbow"]
    R.gl_context(args.width, args.height)
    print(f"OpenGL: MUJOCO_GL={os.environ.get('MUJOCO_GL', '') or 'egl (default)'}, {gl_renderer() or 'unknown'}; "
          f"{os.cpu_count()} cores, LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}; "
          f"{args.trials} ghosts + traces; effects off (shadow, reflection, skybox, haze, fog)")
    head = f"{'model':<16} {'resolution':>10} {'setting':>10} {'MSAA':>5} {'frames':>7} {'frames/s':>9}"
    if args.encode:
        head += f" {'encode f/s':>11}"
    print(head)
    print("-" * len(head))
    size = f"{args.width}x{args.height}"
    for model in models:
        path = model_path(model)
        if path is None:
            print(f"{model:<16} (not installed: pip install --no-deps myo-sim==0.2.4)")
            continue
        for setting, options in (("default", {}), ("--samples 4", {"samples": 4})):
            msaa, fps, enc = bench(path, args.frames, args.trials, args.width, args.height, args.encode, **options)
            line = f"{model:<16} {size:>10} {setting:>10} {msaa:>5} {args.frames:>7} {fps:>9.1f}"
            if args.encode:
                line += f" {enc:>11.1f}"
            print(line, flush=True)
    if args.breakdown and model_path("myo_elbow") is not None:
        path = model_path("myo_elbow")
        print(f"\nwhere the time goes: MyoSuite's elbow, {size}, default multisampling")
        variants = (("as drawn by default", {}, args.trials),
                    ("no ghosts", {}, 0),
                    ("ghosts with the meshes as written", {"ghost_faces": 10 ** 9}, args.trials),
                    ("no traces", {"traces": False}, args.trials),
                    ("--hide-static", {"hide_static": True}, args.trials))
        for label, options, trials in variants:
            _, fps, _ = bench(path, args.frames, trials, args.width, args.height, **options)
            print(f"  {label:<36} {fps:6.1f} frames/s ({1000 / fps:5.0f} ms a frame)", flush=True)


if __name__ == "__main__":
    main()
