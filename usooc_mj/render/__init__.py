"""Videos and stills of a study's Monte Carlo replay (`usooc render`).

Nothing is simulated here: the frames are drawn from trajectories already computed, the solution's
mean motion m(t) (drawn solid, in the model's own colours) and the joint positions of N sampled
Monte Carlo trials (semi-transparent ghosts, orange where ξ struck in that trial, blue where it did
not, drawn over the mean, which shows through them), interpolated linearly from the grid to the
frame times. Traced sites leave a line behind each trajectory; a caption names the study, α, the
time and the deviations' magnification, over a time bar that marks the disturbance onset, and a
legend counts the trials; both sit in corners clear of the bodies that move (captions).

Modules, one job each:

    settings    the per-model settings below, colours and drawing constants, cameras and sites
    gl          the offscreen OpenGL context (EGL or OSMesa) and what to install without one
    framing     the bodies a replay moves, and the free camera that frames them (FreeCamera)
    captions    the caption and the legend: their text, their boxes in pixels, and the corners (or
                the zoom-out) that keep them off the moving bodies over the whole replay
    ghostmesh   one simplified mesh per moving body, drawn for the ghosts
    scene       Panel (one trajectory set: mean, trials, ξ, title, onset, spread); Renderer, a
                context manager that draws one frame of a Panel at time t into an RGB array
                (ghosts, traces, captions; `project` maps world points to pixels with the same
                camera, `caption_boxes` gives the captions' boxes); iter_frames / render_frames (one
                or several Panels in sync); default_slowmo, auto_spread, frame_and_place (what
                `usooc render` draws); demo_panel (made-up motion)
    encoding    write_video / write_still: H.264 MP4 through mediapy (its ffmpeg from
                imageio-ffmpeg, set on import), PNG
    cli         panel_from_results, cmd_render: `usooc render` on a study folder (usooc_mj.results);
                a video's poster frame (poster_path) and renders.json

Per-model settings live in the MJCF as a custom text element (all keys optional):

    <custom><text name="usooc_render" data="camera=top site=fingertip fps=60"/></custom>

    camera=NAME      the MJCF camera to film with (default: a free camera framing the bodies the
                     replay moves, `framing`; `usooc render --camera NAME` picks any of the model's)
    site=A,B         sites whose paths are traced (default: one site, on the deepest body of the tree
                     and farthest from its origin: the hand or fingertip of a limb)
    fps=F            frame rate of the video (default 60)
    ghost_alpha=A    opacity of the trial ghosts (default 0.3)
    headlight=H      diffuse and specular intensity of MuJoCo's headlight, 0-1 (default: the model's
                     <visual><headlight>)

`usooc render --camera/--fps` override them; `--azimuth --elevation --distance --lookat` set a free
camera (the values not given are framed), `--hide-static` leaves out the bodies that never move.
Ghosts are drawn of the moving bodies only. Offscreen OpenGL comes from EGL (MUJOCO_GL=egl, the
default, also Mesa's software EGL on a machine with no GPU), or from OSMesa with MUJOCO_GL=osmesa.

Speed (software GL has no GPU to hide costs): shadows, reflections, skybox, haze and fog are off;
capsules and spheres use 16×8 facets where the MJCF keeps MuJoCo's default 28×16 (no visible
difference at 640×480, 2-3× faster); a ghost's moving body is one mesh of at most GHOST_FACES
triangles for all of them (ghostmesh: one draw instead of one per mesh); multisampling is off on a
software renderer (Mesa's llvmpipe: 4× costs 2-2.5× the frame) and follows <visual><quality
offsamples> on a GPU (`--samples` chooses); each trace segment is a line geom, so ghost traces share
a budget of GHOST_TRACE_BUDGET points. benchmarks/bench_render.py measures it.
"""

from .cli import cmd_render, panel_from_results, poster_path, resolve_model
from .encoding import write_still, write_video
from .framing import FreeCamera, camera_axes, moving_bodies
from .gl import APT_EGL, APT_OSMESA, gl_backend, gl_context
from .captions import Layout
from .scene import (MIN_CLIP_S, MIN_SPREAD_PX, NICE_FACTORS, Panel, Renderer, auto_spread, default_slowmo, demo_panel,
                    frame_and_place, frame_times, grid_columns, interpolate, iter_frames, render_frames)
from .settings import DEFAULT_FPS, RENDER_TEXT, RenderError, RenderSettings, load_model, model_settings

__all__ = ["APT_EGL", "APT_OSMESA", "DEFAULT_FPS", "FreeCamera", "Layout", "MIN_CLIP_S", "MIN_SPREAD_PX", "NICE_FACTORS",
           "RENDER_TEXT", "Panel", "RenderError", "RenderSettings", "Renderer", "auto_spread", "camera_axes", "cmd_render",
           "default_slowmo", "demo_panel", "frame_and_place", "frame_times", "gl_backend", "gl_context", "grid_columns",
           "interpolate", "iter_frames", "load_model", "model_settings", "moving_bodies", "panel_from_results",
           "poster_path", "render_frames", "resolve_model", "write_still", "write_video"]
