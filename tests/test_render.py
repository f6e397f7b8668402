"""`usooc render`: headless videos and stills of the Monte Carlo replay, checked on the decoded pixels.

Rendering needs an offscreen OpenGL library: EGL (the default; Mesa's software EGL on a machine with
no GPU) or OSMesa (MUJOCO_GL=osmesa). These tests skip only when neither library can be loaded.
"""

import ctypes
import ctypes.util
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj import render as R
from usooc_mj.cli import main
from usooc_mj.errors import ModelError

# A small picture is enough to check what is drawn where; clips stay short (10-11 frames).
W, H = 320, 240
DEFAULT_SIZE = (640, 480)    # `usooc render`'s default picture
NOT_BLANK_VAR = 100.0        # pixel variance of a frame (grey levels², over all channels); a blank frame is ~0
PATCH_DIFF = 25.0            # mean |Δ| (grey levels) in a 7×7 patch where the model should have moved
SHIPPED = sorted(p.stem for p in mjmodels.path("wrist").parent.glob("*.xml"))


def _loadable(*names):
    for name in names:
        if not name:
            continue
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


def _gl_backend():
    """The backend these tests render with; None when no EGL or OSMesa library loads at all."""
    egl = _loadable("libEGL.so.1", ctypes.util.find_library("EGL"))
    osmesa = _loadable("libOSMesa.so.8", "libOSMesa.so.6", ctypes.util.find_library("OSMesa"))
    want = os.environ.get("MUJOCO_GL", "").lower()
    if want == "osmesa":
        return "osmesa" if osmesa else None
    if egl:
        return "egl"
    return "osmesa" if osmesa else None


GL = _gl_backend()
if GL is not None:
    os.environ["MUJOCO_GL"] = GL   # OSMesa only where EGL cannot even be loaded
needs_gl = pytest.mark.skipif(GL is None, reason="no offscreen OpenGL library can be loaded (neither libEGL "
                              f"nor libOSMesa); install Mesa's EGL: {R.APT_EGL}")


def read_video(path):
    import mediapy  # its ffmpeg is set by importing usooc_mj.render

    return np.asarray(mediapy.read_video(str(path)))


def read_image(path):
    import mediapy

    return np.asarray(mediapy.read_image(str(path)))[..., :3]


def patch(img, xy, r=3):
    c, row = int(round(xy[0])), int(round(xy[1]))
    return img[max(row - r, 0):row + r + 1, max(c - r, 0):c + r + 1].astype(float)


def patch_diff(a, b, xy):
    return float(np.abs(patch(a, xy) - patch(b, xy)).mean())


@pytest.fixture(scope="module")
def wrist_results(tmp_path_factory):
    """A real (small) wrist study: α = 0 and 0.5, 24 Monte Carlo trials each."""
    from usooc_mj.studies import wrist
    from usooc_mj.sweep import run

    out = tmp_path_factory.mktemp("wrist_results")
    run(wrist.STUDY, out, alphas=[0.0, 0.5], rollouts=24, progress=lambda msg: None)
    return out


SLIDER = textwrap.dedent("""\
    <mujoco model="slider">
      <asset><material name="glow" rgba="1 0 0 1" emission="1" specular="0"/></asset>
      <worldbody>
        <light pos="0 0 2" dir="0 0 -1" directional="true"/>
        <camera name="oblique" pos="0.6 -0.8 0.7" xyaxes="0.8 0.6 0 -0.3 0.4 0.866" fovy="50"/>
        <body name="cart">
          <joint name="slide" type="slide" axis="1 0 0" range="-0.3 0.3"/>
          <geom type="box" size="0.05 0.05 0.02" rgba="0.2 0.2 0.2 1"/>
          <body name="pole">
            <joint name="hinge" type="hinge" axis="0 1 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.01" rgba="0.3 0.3 0.3 1"/>
            <site name="tip" pos="0 0 0.3" size="0.02" material="glow"/>
          </body>
        </body>
      </worldbody>
    </mujoco>
    """)


# ---------------------------------------------------------------------------------------------
# No OpenGL needed
# ---------------------------------------------------------------------------------------------

def test_frame_times_are_real_time_by_default_and_slow_motion_on_request():
    assert len(R.frame_times(0.0, 0.5, 20)) == 11
    assert np.allclose(np.diff(R.frame_times(0.0, 0.5, 20)), 0.05)
    slow = R.frame_times(0.0, 0.5, 20, slowmo=4)
    assert len(slow) == 41 and np.isclose(slow[-1], 0.5)
    with pytest.raises(R.RenderError):
        R.frame_times(0, 1, 0)


def test_interpolation_to_frame_times():
    t = np.array([0.0, 0.1, 0.2])
    q = np.array([[[0.0], [1.0], [3.0]]])  # (1, K, 1)
    got = R.interpolate(t, q, [0.0, 0.05, 0.1, 0.15, 0.2, 0.3])
    assert got.shape == (1, 6, 1) and np.allclose(got[0, :, 0], [0, 0.5, 1, 2, 3, 3])  # clamped past the end


def test_render_settings_come_from_the_mjcf():
    import mujoco

    s = R.model_settings(mujoco.MjModel.from_xml_path(str(mjmodels.path("wrist"))))
    assert (s.camera, tuple(s.sites), s.fps) == ("top", ("fingertip",), 60.0)
    bad = mujoco.MjModel.from_xml_string(
        '<mujoco><custom><text name="usooc_render" data="camera=top speed=2"/></custom><worldbody/></mujoco>')
    with pytest.raises(ModelError, match="speed"):
        R.model_settings(bad)
    plain = R.model_settings(mujoco.MjModel.from_xml_string(SLIDER))  # no custom block: framed view, first site
    assert (plain.camera, tuple(plain.sites), plain.fps) == (None, ("tip",), R.DEFAULT_FPS)


def test_unknown_camera_or_site_names_what_the_model_has(tmp_path):
    xml = tmp_path / "slider.xml"
    xml.write_text(SLIDER)
    with pytest.raises(ModelError, match="oblique"):
        R.Renderer(xml, W, H, camera="front")
    with pytest.raises(ModelError, match="tip"):
        R.Renderer(xml, W, H, sites=["hand"])


def test_bad_mujoco_gl_is_a_clear_error(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "vulkan")
    with pytest.raises(R.RenderError, match="MUJOCO_GL"):
        R.gl_backend()


def test_no_egl_device_says_what_to_install(tmp_path):
    """With no EGL vendor library (libglvnd finds none), the error names the packages and OSMesa."""
    code = "from usooc_mj.render import gl_context\ngl_context(64, 64)\nprint('RENDERED')"
    env = dict(os.environ, MUJOCO_GL="egl", __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    env.pop("PYOPENGL_PLATFORM", None)
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    if "RENDERED" in p.stdout:
        # a libEGL that ignores libglvnd's vendor list: break EGL another way (PyOpenGL set to OSMesa)
        env["PYOPENGL_PLATFORM"] = "osmesa"
        p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode != 0 and "RENDERED" not in p.stdout
    assert "RenderError" in p.stderr and "apt-get install" in p.stderr and "MUJOCO_GL=osmesa" in p.stderr


# ---------------------------------------------------------------------------------------------
# Each shipped model: a clip and a still, decoded and looked at
# ---------------------------------------------------------------------------------------------

@needs_gl
@pytest.mark.parametrize("name", SHIPPED)
def test_clip_and_still_of_each_shipped_model(name, tmp_path):
    path = mjmodels.path(name)
    panel = R.demo_panel(path, n=6, T=0.5, K=51)
    r = R.Renderer(path, W, H)
    times = np.linspace(0.0, 0.5, 10)
    out = tmp_path / f"{name}.mp4"
    n = R.write_video(out, R.iter_frames(path, panel, times, renderer=r), fps=20)
    video = read_video(out)
    assert n == 10 and video.shape == (10, H, W, 3)
    for frame in video:
        assert frame.var() > NOT_BLANK_VAR
    # the traced site (hand, fingertip, …) of the mean motion moved on screen, and the picture with it
    if r.site_ids:
        start, end = (r.project(r.site_positions(panel.nominal_qpos[k])) for k in (0, -1))
        assert np.all((0 <= start) & (start < (W, H))) and np.all((0 <= end) & (end < (W, H))), \
            f"{name}: the traced site leaves the picture ({start}, {end}); fix the camera framing"
        assert np.linalg.norm(end - start) > 10
        assert patch_diff(video[0], video[-1], end) > PATCH_DIFF
        assert patch_diff(video[0], video[-1], start) > PATCH_DIFF
    else:
        mid = slice(H // 5, 4 * H // 5)
        assert np.abs(video[0, mid].astype(float) - video[-1, mid]).mean() > 1.0
    # a still at t = 0.45 s: a PNG of the requested size, not blank, and differs from the first frame
    still = tmp_path / f"{name}.png"
    R.write_still(still, next(R.iter_frames(path, panel, [0.45], renderer=r)))
    image = read_image(still)
    r.close()
    assert image.shape == (H, W, 3) and image.var() > NOT_BLANK_VAR
    assert np.abs(image.astype(float) - video[0]).mean() > 0.5


# ---------------------------------------------------------------------------------------------
# Geometry: ghosts sit where their trajectories say
# ---------------------------------------------------------------------------------------------

@needs_gl
def test_projection_matches_the_image(tmp_path):
    """A glowing site on a slide+hinge model lands on its projected pixel, with a named and a free camera."""
    xml = tmp_path / "slider.xml"
    xml.write_text(SLIDER)
    for camera in ("oblique", ""):
        r = R.Renderer(xml, W, H, camera=camera, traces=False)
        for q in ([0.0, 0.0], [0.05, 0.2], [-0.05, -0.2]):
            image = r.render(R.Panel([0, 1], [q, q]).checked(2, "slider"), 0.5)
            rows, cols = np.nonzero((image[..., 0] > 120) & (image[..., 1] < 60) & (image[..., 2] < 60))
            assert len(rows) > 20
            col, row = r.project(r.site_positions(q))
            assert abs(cols.mean() + 0.5 - col) < 1.5 and abs(rows.mean() + 0.5 - row) < 1.5, (camera, q)
        r.close()


@needs_gl
def test_a_disturbed_trials_ghost_sits_on_its_trajectory():
    """Mean motion held at θ = 0; one trial at θ = +0.8 rad. Its ghost covers its projected fingertip,
    in the colour of ξ (orange if struck, blue if not), and nothing is drawn at the mirror pose."""
    path = mjmodels.path("wrist")
    t = np.array([0.0, 0.5])
    nominal = np.zeros((2, 1))
    trial = np.full((1, 2, 1), 0.8)
    r = R.Renderer(path, W, H, traces=False)
    bare = r.render(R.Panel(t, nominal).checked(1, "wrist"), 0.5)
    struck = r.render(R.Panel(t, nominal, trial, [True]).checked(1, "wrist"), 0.5)
    calm = r.render(R.Panel(t, nominal, trial, [False]).checked(1, "wrist"), 0.5)
    tip = r.project(r.site_positions([0.8]))
    mid = r.project(0.6 * r.site_positions([0.8]))  # on the fingers (the hinge is at the origin)
    mirror = r.project(r.site_positions([-0.8]))
    mean_tip = r.project(r.site_positions([0.0]))
    r.close()
    for xy in (tip, mid):
        assert patch_diff(bare, struck, xy) > PATCH_DIFF, xy
        s, c = patch(struck, xy, 1).mean(axis=(0, 1)), patch(calm, xy, 1).mean(axis=(0, 1))
        assert s[0] > s[2] + 30, f"struck ghost not orange at {xy}: {s}"
        assert c[2] > c[0] + 30, f"unstruck ghost not blue at {xy}: {c}"
    assert patch_diff(bare, struck, mirror) < 2.0
    # the ghost is at +0.8 rad, not drawn over the mean pose: the mean's fingertip looks the same
    assert patch_diff(bare, struck, mean_tip) < 2.0


# ---------------------------------------------------------------------------------------------
# `usooc render` on a real study folder
# ---------------------------------------------------------------------------------------------

@needs_gl
def test_cli_video_single(wrist_results, tmp_path, capsys):
    out = tmp_path / "renders" / "wrist_a050.mp4"
    rc = main(["render", str(wrist_results), "--alpha", "0.5", "--trials", "8", "--out", str(out),
               "--fps", "20", "--slowmo", "1", "--width", str(W), "--height", str(H)])
    io = capsys.readouterr()
    assert rc == 0, io.err
    assert str(out) in io.out and "frame 11/11" in io.err          # progress, then the path
    video = read_video(out)
    assert video.shape == (11, H, W, 3)                            # 0.5 s at 20 fps, both ends
    assert all(f.var() > NOT_BLANK_VAR for f in video)
    # the poster frame beside it: the frame at T, the video's last as decoded (up to H.264's loss),
    # recorded in renders.json for `usooc report`'s <video poster>
    poster = out.with_suffix(".poster.png")
    still = read_image(poster)
    assert still.shape == (H, W, 3) and str(poster) in io.out
    assert np.abs(still.astype(float) - video[-1]).mean() < 4 < np.abs(still.astype(float) - video[0]).mean()
    entries = json.loads((wrist_results / "renders.json").read_text())
    entry = next(e for e in entries if e["path"] == str(out.resolve()))
    assert entry["kind"] == "video" and entry["poster"] == str(poster.resolve())


@needs_gl
def test_cli_grid_and_slow_motion(wrist_results, tmp_path, capsys):
    out = tmp_path / "grid.mp4"
    rc = main(["render", str(wrist_results), "--alpha", "0,0.5", "--layout", "grid", "--trials", "8",
               "--out", str(out), "--fps", "10", "--slowmo", "2", "--spread", "1", "--width", str(W), "--height", str(H)])
    assert rc == 0, capsys.readouterr().err
    video = read_video(out)
    assert video.shape == (11, H, 2 * W, 3)                        # 0.5 s × 10 fps × 2; two panels side by side
    left, right = video[:, :, :W], video[:, :, W:]
    assert left.var() > NOT_BLANK_VAR and right.var() > NOT_BLANK_VAR
    assert np.abs(left[0].astype(float) - right[0]).mean() < 3     # in sync: at t = 0 both show the start pose

    # α = 0: no trial was struck (blue ghosts); α = 0.5: some were (orange). Between the caption and
    # the time bar of the last frame, the right panel is much more orange (R − B) than the left in places,
    # and much less in a few times fewer (where its blue ghosts cover the skin-coloured hand).
    band = slice(int(0.25 * H), int(0.8 * H))
    redness = video[-1, band].astype(int)
    redness = redness[..., 0] - redness[..., 2]
    d = redness[:, W:] - redness[:, :W]
    assert (d > 60).sum() > max(50, 4 * (d < -60).sum())


@needs_gl
def test_cli_still(wrist_results, tmp_path, capsys):
    still = tmp_path / "wrist_a050.png"
    rc = main(["render", str(wrist_results), "--alpha", "0.5", "--still", str(still), "--time", "0.45",
               "--width", str(W), "--height", str(H)])
    io = capsys.readouterr()
    assert rc == 0, io.err
    assert str(still) in io.out
    image = read_image(still)
    assert image.shape == (H, W, 3) and image.var() > NOT_BLANK_VAR


def test_cli_ghosts_are_the_replays_trials(wrist_results):
    """The front end takes the sampled trajectories and ξ from the replay; nothing is simulated again."""
    from usooc_mj.results import StudyResults

    res = StudyResults(wrist_results)
    panel = R.panel_from_results(res, 0.5, 10)
    mc, sol = res.montecarlo(0.5), res.solution(0.5)
    assert np.array_equal(panel.trial_qpos, mc.qpos[:10])
    assert np.array_equal(panel.trial_struck, mc.xi[:10, 0] == 1.0)
    assert np.array_equal(panel.nominal_qpos, sol.m[:, :1]) and panel.onset == pytest.approx(0.4)


@pytest.mark.parametrize("argv, message", [
    (["--alpha", "0.25"], "no results for α = 0.25"),
    (["--alpha", "0.5", "--trials", "25"], "has 24 simulated trials"),
    (["--alpha", "0,0.5"], "--layout grid"),
    (["--alpha", "0.5", "--out", "clip.avi"], "must end in .mp4"),
    (["--alpha", "0.5", "--still", "s.png", "--time", "0.9"], "outside the movement"),
    (["--alpha", "0.5", "--trials", "-1"], "--trials must be"),
])
def test_cli_bad_input(wrist_results, tmp_path, capsys, argv, message):
    argv = [a if not a.endswith((".avi", ".png")) else str(tmp_path / a) for a in argv]
    assert main(["render", str(wrist_results)] + argv) == 2
    assert message in capsys.readouterr().err


def test_cli_missing_folder(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nowhere"), "--alpha", "0.5"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_cli_unwritable_output(wrist_results, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a folder")
    for flag, name in (("--out", "clip.mp4"), ("--still", "still.png")):
        assert main(["render", str(wrist_results), "--alpha", "0.5", flag, str(blocker / name)]) == 2
        assert "cannot write" in capsys.readouterr().err


@needs_gl
def test_the_preview_takes_a_model_of_an_installed_package(model_package, tmp_path):
    """`python -m usooc_mj.render PACKAGE:PATH OUT.png` draws the package's file: the same still as
    the same model named by its path."""
    from usooc_mj.render.cli import _demo_main

    stills = [tmp_path / "package.png", tmp_path / "path.png"]
    for model, out in zip(("fake_models:models/slider.xml", str(mjmodels.path("slider"))), stills):
        assert _demo_main([model, str(out), "--width", str(W), "--height", str(H)]) == 0
    a, b = (read_image(p) for p in stills)
    assert a.var() > NOT_BLANK_VAR and np.array_equal(a, b)


def test_a_short_movement_plays_slowed_to_last_3_s():
    assert R.default_slowmo(0.5) == 6 and R.default_slowmo(2.0) == 2 and R.default_slowmo(3.0) == 1
    assert R.default_slowmo(0.75) == 4 and R.default_slowmo(10.0) == 1
    assert len(R.frame_times(0.0, 0.5, 20, R.default_slowmo(0.5))) - 1 >= 3 * 20


@needs_gl
def test_the_default_spread_makes_the_trials_visible_and_no_larger(wrist_results):
    """The wrist's trials at T lie a few pixels from the mean at 320×240; auto_spread picks the
    smallest factor of NICE_FACTORS that puts their rms distance at ≥ 10 px, measured here by
    projecting the enlarged trials' fingertips independently of the factor's own computation."""
    from usooc_mj.results import StudyResults

    panel = R.panel_from_results(StudyResults(wrist_results), 0.5, 20)
    renderer = R.Renderer(mjmodels.path("wrist"), W, H)
    try:
        def spread_px(p):
            renderer.render(p, float(p.t[-1]))
            mean = renderer.project(renderer.site_positions(p.nominal_qpos[-1]))
            tips = renderer.project(np.stack([renderer.site_positions(q[-1]) for q in p.trial_qpos]))
            return float(np.sqrt(np.mean(np.sum((tips - mean) ** 2, axis=-1))))

        k = R.auto_spread(renderer, panel)
        assert spread_px(panel) < R.MIN_SPREAD_PX and k > 1
        enlarged = panel.enlarged(k)
        assert np.allclose(enlarged.trial_qpos - panel.nominal_qpos, k * (panel.trial_qpos - panel.nominal_qpos))
        assert spread_px(enlarged) >= R.MIN_SPREAD_PX
        smaller = R.NICE_FACTORS[R.NICE_FACTORS.index(k) - 1]
        assert spread_px(panel.enlarged(smaller)) < R.MIN_SPREAD_PX
    finally:
        renderer.close()


@needs_gl
def test_a_default_clip_is_slowed_and_enlarged_and_says_so(wrist_results, tmp_path, capsys):
    out = tmp_path / "wrist.mp4"
    assert main(["render", str(wrist_results), "--alpha", "0.5", "--trials", "8", "--out", str(out),
                 "--fps", "10", "--width", str(W), "--height", str(H)]) == 0
    text = capsys.readouterr().out
    assert "6x slow motion" in text and "drawn ×" in text
    assert len(read_video(out)) == 31  # 0.5 s × 6 at 10 fps, both ends


def test_mediapy_reads_a_clip_with_no_ffmpeg_set_up_by_hand(tmp_path):
    """In a fresh interpreter, importing the render module is all mediapy needs to read a clip back."""
    clip = tmp_path / "c.mp4"
    code = textwrap.dedent(f"""
        import numpy as np, mediapy
        import usooc_mj.render as R
        R.write_video({str(clip)!r}, [np.full((16, 16, 3), v, np.uint8) for v in (0, 128, 255)], 10)
        print(mediapy.read_video({str(clip)!r}).shape)
    """)
    env = {k: v for k, v in os.environ.items() if k != "PATH"} | {"PATH": "/nonexistent"}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(3, 16, 16, 3)"



# ---------------------------------------------------------------------------------------------
# Views that frame any model
# ---------------------------------------------------------------------------------------------

BACKDROP = textwrap.dedent("""\
    <mujoco model="backdrop">
      <worldbody>
        <light pos="0 0 2" dir="0 0 -1" directional="true"/>
        <geom name="wall" type="box" pos="0 0.6 0.5" size="2 0.02 1.5" rgba="0.9 0.9 0.2 1"/>
        <body name="arm" pos="0 0 0.5">
          <joint name="elbow" type="hinge" axis="0 1 0" range="-1 1"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" rgba="0.3 0.3 0.3 1"/>
          <site name="tip" pos="0.3 0 0" size="0.01"/>
        </body>
      </worldbody>
    </mujoco>
    """)


def _swing(path, n=4):
    return R.demo_panel(path, n=n, T=0.5, K=21)


def test_the_bodies_that_move_are_the_subtree_of_the_joints_that_move():
    import mujoco

    from usooc_mj.render.framing import moving_bodies

    model = mujoco.MjModel.from_xml_string(SLIDER)
    still = np.zeros((5, 2))
    hinge_only = np.column_stack([np.zeros(5), np.linspace(0, 1, 5)])
    slide = np.column_stack([np.linspace(0, 0.1, 5), np.zeros(5)])
    names = lambda mask: {model.body(i).name for i in np.flatnonzero(mask)}  # noqa: E731
    assert names(moving_bodies(model, [still])) == set()
    assert names(moving_bodies(model, [still, hinge_only])) == {"pole"}
    assert names(moving_bodies(model, [slide])) == {"cart", "pole"}


@needs_gl
def test_the_default_view_frames_myosuites_forearm(tmp_path):
    """MyoSuite's elbow has no camera and a whole skeleton around its one moving forearm. In the
    default still (640 × 480: a smaller picture is zoomed out to leave its captions room) the
    forearm, measured from its mesh vertices posed by MuJoCo and projected with the still's camera,
    spans at least a third of the frame's width or height, inside the frame."""
    import mujoco

    from usooc_mj.modelpath import resolve_model

    try:
        path = resolve_model("myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml")
    except (FileNotFoundError, ValueError) as err:
        pytest.skip(f"MyoSuite's models are not installed (pip install --no-deps myo-sim==0.2.4): {err}")
    panel = _swing(path, n=6)
    r = R.Renderer(path, *DEFAULT_SIZE)
    try:
        image = next(R.iter_frames(path, panel, [0.45], renderer=r))
        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        data.qpos[:] = R.interpolate(panel.t, panel.nominal_qpos[None], [0.45])[0, 0]
        mujoco.mj_kinematics(model, data)
        forearm = model.body("r_ulna_radius_hand").id
        points = []
        for g in np.flatnonzero(model.geom_bodyid == forearm):
            mid = model.geom_dataid[g]
            v = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
            points.append(v @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
        px = r.project(np.concatenate(points))
    finally:
        r.close()
    span = px.max(axis=0) - px.min(axis=0)
    w, h = DEFAULT_SIZE
    assert max(span[0] / w, span[1] / h) >= 1 / 3, f"the forearm spans {span} px of {w}×{h}"
    assert np.all(px.min(axis=0) >= -1) and np.all(px.max(axis=0) <= (w + 1, h + 1)), "the forearm leaves the frame"
    assert image.var() > NOT_BLANK_VAR


@needs_gl
def test_the_framed_view_of_the_shipped_arm_shows_its_forearm_large():
    """The shipped arm filmed through the framing free camera (its own camera set aside), at the
    default size (640 × 480; a smaller picture is zoomed out to leave its captions room): from the
    elbow (the forearm body's origin) to the hand site, posed by MuJoCo at the still's time and
    projected with the still's camera, the forearm spans at least a third of the width or height."""
    import mujoco

    path = mjmodels.path("arm")
    panel = R.demo_panel(path, n=6, T=0.5, K=21, keyframes=("reach_start", "reach_end"))
    with R.Renderer(path, *DEFAULT_SIZE, camera="") as r:
        next(R.iter_frames(path, panel, [0.45], renderer=r))
        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        data.qpos[:] = R.interpolate(panel.t, panel.nominal_qpos[None], [0.45])[0, 0]
        mujoco.mj_kinematics(model, data)
        px = r.project(np.stack([data.xpos[model.body("forearm").id], data.site_xpos[model.site("hand").id]]))
    span = np.abs(px[1] - px[0])
    w, h = DEFAULT_SIZE
    assert max(span[0] / w, span[1] / h) >= 1 / 3, f"the forearm spans {span} px of {w}×{h}"
    assert np.all((px >= 0) & (px <= (w, h)))


@needs_gl
def test_hide_static_leaves_out_the_bodies_that_never_move(tmp_path):
    """A yellow wall fixed to the world behind a swinging arm: drawn by default, gone with
    hide_static, while the arm's traced tip stays in the picture."""
    xml = tmp_path / "backdrop.xml"
    xml.write_text(BACKDROP)
    panel = _swing(xml)
    rgb = lambda img: img.astype(int).transpose(2, 0, 1)  # noqa: E731
    yellow = lambda img: (lambda r, g, b: (r > 80) & (abs(r - g) < 20) & (2 * b < r))(*rgb(img))  # noqa: E731
    frames = {}
    for hide in (False, True):
        with R.Renderer(xml, W, H, hide_static=hide, traces=False) as r:
            frames[hide] = next(R.iter_frames(xml, panel, [0.25], renderer=r))
            tip = r.project(r.site_positions(panel.nominal_qpos[5]))
            assert np.all((0 <= tip) & (tip < (W, H)))
    assert yellow(frames[False]).mean() > 0.2 and yellow(frames[True]).mean() == 0


@needs_gl
def test_a_free_camera_looks_where_it_is_told(tmp_path):
    """--lookat projects to the middle of the frame, and the camera sits --distance from it along the
    direction of --azimuth and --elevation (MuJoCo's free camera as OpenGL draws it)."""
    xml = tmp_path / "backdrop.xml"
    xml.write_text(BACKDROP)
    free = R.FreeCamera(azimuth=30.0, elevation=-20.0, distance=1.5, lookat=[0.1, 0.0, 0.5])
    with R.Renderer(xml, W, H, free=free) as r:
        next(R.iter_frames(xml, _swing(xml), [0.25], renderer=r))
        assert (r.cam.azimuth, r.cam.elevation, r.cam.distance) == (30.0, -20.0, 1.5)
        assert np.allclose(r.project(np.array([0.1, 0.0, 0.5])), (W / 2, H / 2), atol=1.0)
        forward, _, _ = R.camera_axes(30.0, -20.0)
        eye = np.array([0.1, 0.0, 0.5]) - 1.5 * forward
        import mujoco

        mean_eye = mujoco.mjv_averageCamera(r._scene.camera[0], r._scene.camera[1])  # the two eyes' mean
        assert np.allclose(mean_eye.pos, eye, atol=1e-3) and np.allclose(mean_eye.forward, forward, atol=1e-4)


def test_a_model_camera_and_a_free_camera_are_one_or_the_other(wrist_results, capsys):
    assert main(["render", str(wrist_results), "--alpha", "0.5", "--camera", "top", "--azimuth", "30",
                 "--still", "never.png"]) == 2
    assert "free camera" in capsys.readouterr().err


def test_the_ghosts_coarse_mesh_lies_on_the_body_as_written(tmp_path):
    """A body's ghost mesh (its meshes merged and simplified) posed by GhostBody.pose lies within a
    few mm of the mesh as written, posed by MuJoCo, on an off-centre, turned, elongated mesh."""
    import mujoco

    from usooc_mj.render.ghostmesh import with_ghost_meshes

    u, v = np.meshgrid(np.linspace(0, np.pi, 16), np.linspace(0, 2 * np.pi, 25, endpoint=False))
    sphere = np.stack([0.15 * np.sin(u) * np.cos(v), 0.04 * np.sin(u) * np.sin(v), 0.06 * np.cos(u)], -1).reshape(-1, 3)
    import scipy.spatial

    hull = scipy.spatial.ConvexHull(sphere)
    xml = tmp_path / "mesh.xml"
    xml.write_text(textwrap.dedent(f"""\
        <mujoco><asset><mesh name="blob" vertex="{' '.join(map(str, sphere.ravel()))}"
                             face="{' '.join(map(str, hull.simplices.ravel()))}"/></asset>
          <worldbody><body name="arm"><joint name="j" type="hinge" axis="0 0 1"/>
            <geom type="mesh" mesh="blob" pos="0.3 0.1 0" euler="20 40 10"/>
            <geom type="mesh" mesh="blob" pos="-0.2 0 0.1"/></body></worldbody></mujoco>"""))
    model = mujoco.MjModel.from_xml_path(str(xml))
    coarse, ghosts = with_ghost_meshes(xml, model, budget=120)
    ghost = ghosts[model.body("arm").id]
    cid = ghost.dataid // 2
    assert coarse.mesh_facenum[cid] <= 130 < 2 * model.mesh_facenum[0]
    data = mujoco.MjData(model)
    data.qpos[0] = 0.7
    mujoco.mj_kinematics(model, data)
    b = model.body("arm").id
    pos, mat = ghost.pose(data.xpos[b], data.xmat[b].reshape(3, 3))
    c = coarse.mesh_vert[coarse.mesh_vertadr[cid]:coarse.mesh_vertadr[cid] + coarse.mesh_vertnum[cid]]
    drawn = c @ mat.T + pos
    written = np.concatenate([model.mesh_vert[:model.mesh_vertnum[0]] @ data.geom_xmat[g].reshape(3, 3).T
                              + data.geom_xpos[g] for g in range(2)])
    near = scipy.spatial.cKDTree(written).query(drawn)[0]
    assert near.max() < 0.02, near.max()
    assert np.allclose(drawn.min(axis=0), written.min(axis=0), atol=0.02)
    assert np.allclose(drawn.max(axis=0), written.max(axis=0), atol=0.02)


def test_every_render_option_is_in_its_help_and_its_docs(capsys):
    """Each option `usooc render --help` lists is explained there and named in docs/rendering.md, which
    the README points to for them."""
    import re
    from pathlib import Path

    with pytest.raises(SystemExit):
        main(["render", "--help"])
    text = capsys.readouterr().out
    options = set(re.findall(r"(--[a-z][a-z-]+)", text)) - {"--help"}
    assert {"--azimuth", "--elevation", "--distance", "--lookat", "--hide-static", "--samples"} <= options
    blocks = re.split(r"\n  (?=-)", text.split("options:", 1)[1])  # one block per option, flag then its help
    unexplained = [b.split()[0] for b in blocks if b.strip() and len(re.sub(r"^-\S+( [A-Z_{},]+)?", "", b).split()) < 3]
    assert unexplained == []
    docs = (Path(__file__).parents[1] / "docs" / "rendering.md").read_text()
    assert [o for o in sorted(options) if o not in docs] == []


@needs_gl
def test_render_draws_a_reaching_task_from_its_folder(tmp_path, monkeypatch, capsys):
    """`usooc render RESULTS --task circle` on a folder of `usooc study reaching` (its solve and
    replay stood in for: a reach of the shipped arm between its keyframes, and trials about it)
    draws the task's mean and, over it, its replayed trials on the arm."""
    from usooc_mj.montecarlo import MonteCarlo
    from usooc_mj.solution import Solution
    from usooc_mj.studies import reaching

    arm = mjmodels.path("arm")
    demo = R.demo_panel(arm, n=5, T=0.8, K=21, keyframes=("reach_start", "reach_end"))
    t, nx = demo.t, 2 * demo.nominal_qpos.shape[1]
    m = np.concatenate([demo.nominal_qpos, np.zeros_like(demo.nominal_qpos)], axis=1)
    plan = Solution(t=t, m=m, P=np.zeros((len(t), nx, nx)), D=np.zeros((len(t), nx, 1)), u=np.zeros((len(t), 1)),
                    cost=1.0, converged=True, solver_status="Solve_Succeeded", iterations=1, solve_time_s=0.0,
                    backend="mujoco", state_names=[f"x{i}" for i in range(nx)], control_names=["u"])
    replay = MonteCarlo(t=t, mean=m, cov=np.zeros((len(t), nx, nx)), qpos=demo.trial_qpos.astype(np.float32),
                        xi=np.zeros((5, 1)), seed=0, dt=0.002, final=m[-1][None].repeat(5, axis=0))
    record = {"task": "circle", "converged": True, "status": "Solve_Succeeded", "iterations": 1, "solve_time_s": 0.0,
              "J_ff": 0.0, "J_fb": 0.0, "inputs": {"model": str(arm)},
              "predicted": {"hand_T_sd_mm": [4.0, 4.0], "hand_x_sd_after_obstacle_mm": 4.0},
              "mean_cocontraction": {"shoulder": 0.0, "elbow": 0.0, "biarticular": 0.0}, "gain_norm": [0.0]}
    monkeypatch.setattr(reaching, "run", lambda *a: (record, plan, None, replay))
    out = tmp_path / "reach"
    assert main(["study", "reaching", "--task", "circle", "--out", str(out)]) == 0
    assert (out / "circle.montecarlo.npz").is_file()
    still = tmp_path / "circle.png"
    assert main(["render", str(out), "--task", "circle", "--trials", "5", "--still", str(still), "--time", "0.8",
                 "--width", str(W), "--height", str(H)]) == 0
    image = read_image(still)
    assert image.shape == (H, W, 3) and image.var() > NOT_BLANK_VAR
    mean_only = tmp_path / "circle_mean.png"
    assert main(["render", str(out), "--task", "circle", "--trials", "0", "--still", str(mean_only), "--time", "0.8",
                 "--width", str(W), "--height", str(H)]) == 0
    bare = read_image(mean_only)
    assert bare.var() > NOT_BLANK_VAR and np.abs(bare.astype(float) - image).mean() > 0.5  # the trials are drawn
    capsys.readouterr()
    assert main(["render", str(out), "--task", "bar", "--still", str(still)]) == 2
    assert "no task 'bar'" in capsys.readouterr().err
    assert main(["render", str(out), "--still", str(still)]) == 2
    assert "give --alpha" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# Captions off the moving bodies; ghosts over the mean
# ---------------------------------------------------------------------------------------------

MYO_ELBOW = "myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml"


def _myo_elbow():
    from usooc_mj.modelpath import resolve_model

    try:
        return resolve_model(MYO_ELBOW)
    except (FileNotFoundError, ValueError) as err:
        pytest.skip(f"MyoSuite's models are not installed (pip install --no-deps myo-sim==0.2.4): {err}")


def _default_still(name, wrist_results):
    """(model, Panel) of a model's default still: the wrist's from its study folder (α = 0.5, the
    20 trials `usooc render` draws); the arm's reach between its keyframes in T = 0.75 s with ξ from
    t = 0, and MyoSuite's elbow as its preview moves it, each with 20 made-up trials (demo_panel),
    titled as a study's panel is."""
    from usooc_mj.results import StudyResults

    if name == "wrist":
        return mjmodels.path("wrist"), R.panel_from_results(StudyResults(wrist_results), 0.5, 20)
    if name == "arm":
        return mjmodels.path("arm"), R.demo_panel(mjmodels.path("arm"), n=20, T=0.75, K=76, onset=0.0,
                                                  keyframes=("reach_start", "reach_end"), title="arm   alpha = 0.2")
    path = _myo_elbow()
    return path, R.demo_panel(path, n=20, T=0.5, K=51, onset=0.25, title="myo_elbow   alpha = 0.5")


def _drawn(model, g):
    """Whether MuJoCo's default scene options draw geom g: groups 0-2, not wholly transparent."""
    alpha = model.geom_rgba[g, 3]
    if model.geom_matid[g] >= 0 and np.allclose(model.geom_rgba[g], (0.5, 0.5, 0.5, 1)):
        alpha = model.mat_rgba[model.geom_matid[g], 3]
    return model.geom_group[g] < 3 and alpha > 0


def _surface(model, data, g):
    """World points (…, 3) on geom g's surface as posed in `data`: a mesh's vertices; a primitive's
    surface sampled (sphere, ellipsoid, capsule and cylinder by direction and height, box by its faces)."""
    import mujoco

    G = mujoco.mjtGeom
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    k = np.arange(200) + 0.5
    polar, azimuth = np.arccos(1 - 2 * k / 200), np.pi * (1 + 5 ** 0.5) * k  # even directions
    u = np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], axis=-1)
    ring = np.stack([np.cos(azimuth[:24]), np.sin(azimuth[:24]), np.zeros(24)], axis=-1)
    heights = np.linspace(-1, 1, 11)[:, None, None] * np.array([0, 0, 1.0])
    if kind == G.mjGEOM_MESH:
        mid = model.geom_dataid[g]
        local = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
    elif kind in (G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID):
        local = u * (size[0] if kind == G.mjGEOM_SPHERE else size)
    elif kind == G.mjGEOM_CAPSULE:
        r, h = size[0], size[1]
        local = np.concatenate([r * u + np.sign(u[:, 2:]) * [0, 0, h], (r * ring + h * heights).reshape(-1, 3)])
    elif kind == G.mjGEOM_CYLINDER:
        r, h = size[0], size[1]
        disc = (np.linspace(0, 1, 5)[:, None, None] * r * ring).reshape(-1, 3)
        local = np.concatenate([(r * ring + h * heights).reshape(-1, 3), disc + [0, 0, h], disc - [0, 0, h]])
    elif kind == G.mjGEOM_BOX:
        local = size * u / np.abs(u).max(axis=1, keepdims=True)
    else:
        raise AssertionError(f"geom type {kind} not sampled here")
    return np.asarray(local) @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]


@needs_gl
@pytest.mark.parametrize("name", ["wrist", "arm", "myo_elbow"])
def test_no_caption_covers_a_moving_body_in_the_default_still(name, wrist_results):
    """In the default still (640 × 480, at T, the trials' deviations as `usooc render` enlarges
    them), the boxes the renderer reports for its captions hold none of the moving bodies' points:
    each drawn geom of the subtree that moves, at the mean's and every trial's pose at T (posed by
    MuJoCo, mesh vertices or points on a primitive's surface), projected with the still's camera.
    And the boxes are where the captions are: the same still drawn without them differs only inside."""
    import mujoco

    path, panel = _default_still(name, wrist_results)
    with R.Renderer(path, *DEFAULT_SIZE) as r:
        shown, _ = R.frame_and_place(r, [panel])
        T = float(panel.t[-1])
        image = next(R.iter_frames(path, shown, [T], renderer=r))
        boxes = dict(r.caption_boxes)
        r.captions = False
        bare = next(R.iter_frames(path, shown, [T], renderer=r))
        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        drawn = shown[0]
        moving = R.moving_bodies(model, [drawn.nominal_qpos, *drawn.trial_qpos])
        geoms = [g for g in range(model.ngeom) if moving[model.geom_bodyid[g]] and _drawn(model, g)]
        points = []
        for q in R.interpolate(drawn.t, np.concatenate([drawn.nominal_qpos[None], drawn.trial_qpos]), [T])[:, 0]:
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            points += [_surface(model, data, g) for g in geoms]
        px = r.project(np.concatenate(points))
    assert geoms and set(boxes) == {"caption", "legend"}
    on_screen = (px >= 0).all(axis=1) & (px < DEFAULT_SIZE).all(axis=1)
    assert on_screen.mean() > 0.9, "the moving bodies should be in the picture"
    changed = np.any(image != bare, axis=-1)
    inside = np.zeros_like(changed)
    for label, (left, top, right, bottom) in boxes.items():
        covered = (px[:, 0] >= left) & (px[:, 0] < right) & (px[:, 1] >= top) & (px[:, 1] < bottom)
        assert not covered.any(), (f"{name}: the {label} box {(left, top, right, bottom)} covers {covered.sum()} "
                                   f"points of the moving bodies")
        assert changed[top:bottom, left:right].mean() > 0.2, f"{name}: nothing drawn in the {label} box"
        inside[top:bottom, left:right] = True
    assert not (changed & ~inside).any(), f"{name}: the captions draw outside the boxes reported"


@needs_gl
def test_a_ghost_on_the_mean_is_drawn_over_it():
    """A trial that coincides with the mean (the wrist turning from 0 to 0.3 rad) tints the mean's
    hand in its colour, orange where ξ struck and blue where not, rather than hiding inside it; and
    the mean still shows through: the hand is nearer its own colour than the ghost's."""
    from usooc_mj.render.settings import CALM_RGB, STRUCK_RGB

    path = mjmodels.path("wrist")
    t = np.array([0.0, 0.5])
    mean = np.array([[0.0], [0.3]])
    frames = {}
    with R.Renderer(path, W, H, traces=False, captions=False) as r:
        for key, struck in (("bare", None), ("struck", True), ("calm", False)):
            trials = None if struck is None else mean[None]
            frames[key] = r.render(R.Panel(t, mean, trials, None if struck is None else [struck]).checked(1, "wrist"),
                                   0.5)
        xy = r.project(0.6 * r.site_positions([0.3]))  # on the fingers (the hinge is at the origin)
    colour = {k: patch(v, xy, 1).mean(axis=(0, 1)) for k, v in frames.items()}
    redness = {k: c[0] - c[2] for k, c in colour.items()}
    assert redness["struck"] > redness["bare"] + 10 > redness["calm"] + 20, colour
    for key, rgb in (("struck", STRUCK_RGB), ("calm", CALM_RGB)):
        own, ghost = (np.linalg.norm(colour[key] - c) for c in (colour["bare"], 255 * np.array(rgb)))
        assert own < ghost, (key, colour)


@needs_gl
def test_the_caption_states_the_magnification(wrist_results):
    """A panel drawn with its deviations enlarged K times has one caption line more ("deviations
    xK") than the same panel at true size: its caption box is one line taller."""
    from usooc_mj.results import StudyResults

    panel = R.panel_from_results(StudyResults(wrist_results), 0.5, 8).checked(1, "wrist")
    heights = []
    with R.Renderer(mjmodels.path("wrist"), W, H) as r:
        for p in (panel, panel.enlarged(3)):
            r.render(p, 0.5)
            left, top, right, bottom = r.caption_boxes["caption"]
            heights.append(bottom - top)
        line = r.context.charHeight + 4
    assert heights[1] - heights[0] == line
