"""`usooc report`: one HTML page of a results folder, opened in a real browser (headless Chromium) at
1280 × 800; the time-course figure (usooc_mj.time_courses) against the solution and replay files it
draws; the pages of the programs (reaching, standing balance).

The browser tests skip, saying why, where no Chromium can start (.ci/run installs Debian's)."""

import base64
import io
import json
import re
import shutil
import subprocess
from html import unescape
from html.parser import HTMLParser

import matplotlib.figure
import numpy as np
import pytest
from test_figure_text import clipped_text  # every shipped figure's text inside its canvas

from usooc_mj.cli import main
from usooc_mj.montecarlo import MonteCarlo
from usooc_mj.results import StudyResults
from usooc_mj.solution import Solution

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")
# Put into a copy of the page: records every error (scripts, resources that fail to load) and, once
# the page has loaded, each <img> whose picture did not decode (naturalWidth 0), the viewport and
# the page's width, the ids of its headings, and where the first table's (#alphas) predicted and
# sampled columns are: the header cells named so and the first row's cells below them, as
# [left, top, right, bottom] in CSS px of the viewport, before any scrolling; in a <pre> that
# --dump-dom shows.
PROBE = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(e.message || ("failed to load " + (e.target.src || e.target.href || e.target.tagName)).slice(0, 200)), true);
window.addEventListener("load", () => {
  const imgs = Array.from(document.images);
  const bad = imgs.filter(i => !i.complete || i.naturalWidth === 0).map(i => i.alt);
  const box = e => { const r = e.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; };
  const table = document.getElementById("alphas");
  let heads = [], cells = [];
  if (table) {
    const named = Array.from(table.querySelectorAll("th")).filter(c => /^(predicted|sampled) (mean|sd)/.test(c.textContent.trim()));
    heads = named.map(c => [c.textContent.trim(), box(c)]);
    const first = table.querySelector("tr.converged");
    if (first) cells = Array.from(first.cells).slice(1, 1 + named.length).map(box);
  }
  const out = document.createElement("pre");
  out.id = "probe";
  out.textContent = JSON.stringify({images: imgs.length, unresolved: bad, errors: window.__errors,
    viewport: [window.innerWidth, window.innerHeight], scroll_width: document.documentElement.scrollWidth,
    headings: Array.from(document.querySelectorAll("h2")).map(h => h.id), heads: heads, cells: cells,
    alts: imgs.map(i => i.alt)});
  document.body.appendChild(out);
});
</script>"""
VIEWPORT = (1280, 800)


def _browser():
    return next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)


def _probe(page, tmp_path):
    """What PROBE records of `page` opened from disk in headless Chromium at VIEWPORT; skips where
    no browser starts."""
    browser = _browser()
    if browser is None:
        pytest.skip(f"no browser to open the page ({', '.join(BROWSERS)} not on PATH); .ci/run installs chromium")
    probed = tmp_path / f"probed_{page.stem}.html"
    probed.write_text(page.read_text().replace("</head>", PROBE + "</head>", 1))
    try:
        dom = subprocess.run(_flags(browser, tmp_path) + ["--dump-dom", probed.as_uri()], capture_output=True,
                             text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        pytest.skip(f"{browser} did not start: {err}")
    found = re.search(r'<pre id="probe">(.*?)</pre>', dom.stdout, re.S)
    if dom.returncode != 0 and found is None:
        pytest.skip(f"{browser} could not start headless (exit {dom.returncode}): {dom.stderr[-500:]}")
    assert found, f"the page did not finish loading: {dom.stderr[-500:]}"
    return json.loads(unescape(found.group(1)))


def _flags(browser, tmp_path):
    return [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
            f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000",
            f"--window-size={VIEWPORT[0]},{VIEWPORT[1]}", "--hide-scrollbars"]


def _embedded_images(html: str) -> list:
    """Every image embedded in the page as a data: URL, decoded: [(alt, (height, width))]."""
    import mediapy

    found = re.findall(r'<img src="data:image/png;base64,([^"]+)" alt="([^"]*)"', html)
    return [(unescape(alt), np.asarray(mediapy.decompress_image(base64.b64decode(data))).shape[:2])
            for data, alt in found]


@pytest.fixture(scope="module")
def wrist_folder(tmp_path_factory):
    """A real (small) wrist study, α = 0 and 0.5, 24 trials each, with its figure."""
    out = tmp_path_factory.mktemp("wrist") / "results"
    assert main(["study", "wrist", "--alpha", "0,0.5", "--rollouts", "24", "--out", str(out), "--quiet"]) == 0
    return out


class _Cells(HTMLParser):
    """The text of every <td class="cost"> and the rows of the per-α table."""

    def __init__(self):
        super().__init__()
        self.costs, self.rows, self._in = [], [], None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tr" and attrs.get("class") in ("converged", "failed"):
            self.rows.append([attrs["class"]])
        if tag == "td":
            self._in = attrs.get("class") or "td"

    def handle_endtag(self, tag):
        if tag == "td":
            self._in = None

    def handle_data(self, data):
        if self._in == "cost":
            self.costs.append(data.strip())
        if self._in and self.rows:
            self.rows[-1].append(data.strip())


def test_the_page_shows_every_alphas_cost_and_the_inputs(wrist_folder, tmp_path, capsys):
    page = tmp_path / "page.html"
    assert main(["report", str(wrist_folder), "--out", str(page), "--no-stills"]) == 0
    assert f"report: {page}" in capsys.readouterr().out
    text = page.read_text()
    summary = json.loads((wrist_folder / "summary.json").read_text())
    cells = _Cells()
    cells.feed(text)
    assert cells.costs == [format(r["cost"], ".6g") for r in summary["records"]]
    for needle in (summary["inputs"]["model_sha256"], "mujoco", "usooc", "N = 50 intervals over T = 0.5 s",
                   "act_additive = 0.0002", "Bernoulli", "JointTorque(joint='wrist'", "effort R: flexor: 1, extensor: 1",
                   "terminal Qf: wrist: 1, wrist_dot: 0.1", "casadi 3.8.2", "Hessian taylor"):
        assert needle in unescape(text), needle
    images = _embedded_images(text)  # figure.png and time_courses.png, embedded, each decoding
    assert [alt for alt, _ in images] == ["figure.png", "time courses at α = 0, 0.5"]
    assert all(h > 100 and w > 100 for _, (h, w) in images)


def test_a_failed_alpha_is_listed_with_its_status(tmp_path, capsys):
    """Three Ipopt iterations converge nothing: both α are on the page, marked, with their status."""
    out = tmp_path / "failed"
    assert main(["study", "wrist", "--alpha", "0,0.5", "--rollouts", "2", "--max-iter", "3", "--out", str(out),
                 "--quiet"]) == 1
    text = capsys.readouterr().out
    assert "no figure: no α converged" in text and "figure.png" not in text and not (out / "figure.png").exists()
    page = tmp_path / "failed.html"
    assert main(["report", str(out), "--out", str(page), "--no-stills"]) == 0
    cells = _Cells()
    cells.feed(page.read_text())
    assert [row[0] for row in cells.rows] == ["failed", "failed"]
    assert all("Maximum_Iterations_Exceeded" in row for row in cells.rows)
    assert "2 of 2 values did not converge" in page.read_text()


def test_report_bad_input_exits_2_and_writes_nothing(wrist_folder, tmp_path, capsys):
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert "no summary.json" in capsys.readouterr().err
    assert main(["report", str(wrist_folder), "--out", str(tmp_path / "page.txt"), "--no-stills"]) == 2
    assert "must end in .html" in capsys.readouterr().err
    assert not (tmp_path / "page.txt").exists()


def test_the_page_loads_in_a_browser_with_every_image_and_the_plans_columns_on_the_first_screen(wrist_folder,
                                                                                                 tmp_path):
    """Headless Chromium opens the page from disk in a 1280 × 800 window: no error, every image
    decoded (the figure, the time courses and a still per α where OpenGL draws them); the first
    table's predicted and sampled columns, their headers and the first α's cells, lie inside the
    viewport before any scrolling, and the page is no wider than it (no sideways scroll); a
    screenshot that is not one colour."""
    page = tmp_path / "report.html"
    assert main(["report", str(wrist_folder), "--out", str(page)]) == 0
    html = page.read_text()
    probe = _probe(page, tmp_path)
    assert probe["errors"] == [] and probe["unresolved"] == []
    assert probe["images"] == html.count("<img ") >= 2
    width, height = probe["viewport"]  # the window's 1280 × 800 less the browser's own bars
    assert width == VIEWPORT[0] and 500 < height <= VIEWPORT[1], probe["viewport"]
    assert probe["scroll_width"] <= width
    assert sorted(name for name, _ in probe["heads"]) == ["predicted mean", "predicted sd", "sampled mean",
                                                          "sampled sd"]
    assert len(probe["cells"]) == 4
    for left, top, right, bottom in [b for _, b in probe["heads"]] + probe["cells"]:
        assert 0 <= left < right <= width and 0 <= top < bottom <= height, (left, top, right, bottom)
    shot = tmp_path / "shot.png"
    subprocess.run(_flags(_browser(), tmp_path)[:-2] + [f"--screenshot={shot}", "--window-size=1200,1600",
                                                        page.as_uri()], capture_output=True, timeout=120)
    import mediapy

    image = np.asarray(mediapy.read_image(str(shot)))[..., :3].astype(float)
    assert image.std(axis=(0, 1)).max() > 10, "the screenshot is one colour"


def _words_and_cells(html: str, table: str):
    """The rows of the table with id `table`, each a list of its cells' text."""
    body = html[html.index(f'id="{table}"'):]
    body = body[:body.index("</table>")]
    cells = lambda row: re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", row, re.S)  # noqa: E731
    return [[unescape(re.sub(r"<[^>]+>", "", cell)).strip() for cell in cells(row)]
            for row in re.findall(r"<tr[^>]*>(.*?)</tr>", body, re.S)]


def test_the_first_table_names_its_columns_and_folds_equal_measures(wrist_folder, tmp_path):
    """The first table is the plan's check at T, every column named in words; the measures that are
    equal to each other at every α (the wrist's −∂τ/∂q, its actuators' own part, and the study's
    mean stiffness, which is −∂τ/∂q) are one row of the second table, with its unit, and the value
    of each row is the records' own; measures that do not change with α are one line."""
    page = tmp_path / "page.html"
    assert main(["report", str(wrist_folder), "--out", str(page), "--no-stills"]) == 0
    html = page.read_text()
    summary = json.loads((wrist_folder / "summary.json").read_text())
    records = summary["records"]
    first = _words_and_cells(html, "alphas")
    assert first[0][:2] == ["α", "θ (rad) at T = 0.5 s: predicted by the plan, sampled by its replay"]
    assert first[1][:4] == ["predicted mean", "sampled mean", "predicted sd", "sampled sd"]
    for row, r in zip(first[2:], records):
        assert row[1:5] == [format(v, ".4g") for v in (r["predicted"]["theta_T_mean"], r["montecarlo"]["theta_T_mean"],
                                                       r["predicted"]["theta_T_sd"], r["montecarlo"]["theta_T_sd"])]
    measures = {row[0]: row[1:] for row in _words_and_cells(html, "measures")}
    joint = [k for k in measures if k.startswith("mean joint stiffness")]
    assert joint == ["mean joint stiffness −∂τ/∂q = mean intrinsic stiffness (the actuators' own part) = "
                     "mean stiffness, the study's index: here −∂τ/∂q (N·m/rad)"]
    assert all(abs(r["mean_joint_stiffness"] - r["mean_intrinsic_stiffness"]) <= 1e-9 * r["mean_joint_stiffness"]
               for r in records)  # the fold holds for these records
    assert measures[joint[0]] == [format(r["mean_joint_stiffness"], ".4g") for r in records]
    assert measures["mean co-contraction min(a_f, a_e) (dimensionless)"] == [
        format(r["mean_cocontraction"], ".4g") for r in records]
    assert not any("_" in k.replace("a_f", "").replace("a_e", "") for k in measures), "a raw key name"
    # the wrist's trials all stay inside their joint range and within the target: equal across α
    assert all(r["montecarlo"]["trials_beyond_joint_limits"] == 0 for r in records)
    assert "<b>share of trials beyond a joint limit (0–1)</b> = 0" in html


@pytest.fixture(scope="module")
def toy_folder(tmp_path_factory):
    """The toy study (symbolic backend) at seven α, more than the time-course figure's columns."""
    out = tmp_path_factory.mktemp("toy") / "results"
    assert main(["study", "toy", "--alpha", "0,0.1,0.2,0.3,0.4,0.5,0.6", "--rollouts", "16", "--out", str(out),
                 "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def mixture_folder(tmp_path_factory):
    """The wrist under the mixture transcription, α = 0.5, 24 trials."""
    out = tmp_path_factory.mktemp("mixture") / "results"
    assert main(["study", "wrist", "--transcription", "mixture", "--alpha", "0.5", "--rollouts", "24", "--out",
                 str(out), "--quiet"]) == 0
    return out


def test_the_time_courses_cover_every_alpha(toy_folder, tmp_path, capsys):
    """`usooc study` wrote time_courses.png beside figure.png; the page shows the time courses of
    every α of the sweep (the folder's figure has six of the seven, the page draws the seventh),
    each figure an image that decodes."""
    assert (toy_folder / "time_courses.png").is_file()
    page = tmp_path / "toy.html"
    assert main(["report", str(toy_folder), "--out", str(page), "--no-stills"]) == 0
    html = page.read_text()
    shown = [float(a) for found in re.findall(r'class="time-courses" data-alphas="([^"]*)"', html)
             for a in found.split(",")]
    alphas = [r["alpha"] for r in json.loads((toy_folder / "summary.json").read_text())["records"]]
    assert sorted(shown) == sorted(alphas) and len(re.findall('class="time-courses"', html)) == 2
    courses = [(alt, shape) for alt, shape in _embedded_images(html) if alt.startswith("time courses")]
    assert len(courses) == 2 and all(h > 100 and w > 100 for _, (h, w) in courses)


def _captured(monkeypatch):
    """The figures matplotlib is asked to save from now on (not written)."""
    figures = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, *a, **k: figures.append(fig))
    return figures


def _has_line(ax, x, y) -> bool:
    return any(len(line.get_xdata()) == len(x) and np.allclose(line.get_xdata(), x) and np.allclose(line.get_ydata(), y)
               for line in ax.get_lines())


@pytest.mark.parametrize("case", ["wrist", "mixture", "toy"])
def test_the_time_course_figure_draws_each_alphas_plan_against_its_replay(case, request, monkeypatch):
    """Per α a column: the commands are the solution file's u, each activation and the outcome
    are its m against the Monte Carlo file's mean (and ±sd: √P against the sampled sd), the wrist's
    co-contraction is min(a_flexor, a_extensor) of m, the onset is marked on every row; what a
    symbolic model cannot show (activations, antagonists) is said on its row."""
    from usooc_mj.time_courses import time_course_figure

    folder = request.getfixturevalue({"wrist": "wrist_folder", "mixture": "mixture_folder", "toy": "toy_folder"}[case])
    results = StudyResults(folder)
    summary = json.loads((folder / "summary.json").read_text())
    alphas = [r["alpha"] for r in summary["records"]][:3]
    figures = _captured(monkeypatch)
    time_course_figure(results, io.BytesIO(), alphas)
    (fig,) = figures
    axes = np.array(fig.axes).reshape(4, len(alphas))
    onset = summary["inputs"]["disturbance_onset_s"]
    for column, alpha in enumerate(alphas):
        record = next(r for r in summary["records"] if r["alpha"] == alpha)
        sol = Solution.load(folder / record["files"]["solution"])
        mc = MonteCarlo.load(folder / record["files"]["montecarlo"])
        commands, activations, outcome, cocontraction = axes[:, column]
        assert commands.get_title() == f"α = {alpha:g}"
        assert all(_has_line(commands, sol.t, sol.u[:, j]) for j in range(sol.u.shape[1]))
        i = sol.state_names.index(summary["inputs"]["outcome"]["state"])
        sd, mc_sd = (np.sqrt(np.clip(v, 0, None)) for v in (sol.P[:, i, i], mc.cov[:, i, i]))  # √P, 0 below 0
        assert _has_line(outcome, sol.t, sol.m[:, i]) and _has_line(outcome, mc.t, mc.mean[:, i])
        assert _has_line(outcome, mc.t, mc.mean[:, i] + mc_sd) and _has_line(outcome, mc.t, mc.mean[:, i] - mc_sd)
        band = outcome.collections[0].get_paths()[0].vertices  # the predicted band: m ± √P
        assert np.isclose(band[:, 1].max(), (sol.m[:, i] + sd).max()) and np.isclose(band[:, 1].min(),
                                                                                     (sol.m[:, i] - sd).min())
        acts = [k for k, name in enumerate(sol.state_names) if name.startswith("act_")]
        if case == "toy":
            assert not acts
            texts = " ".join(t.get_text() for ax in (activations, cocontraction) for t in ax.texts)
            assert "symbolic" in texts and "no activations" in texts and "no antagonist pairs" in texts
        else:
            for k in acts:
                assert _has_line(activations, sol.t, sol.m[:, k]) and _has_line(activations, mc.t, mc.mean[:, k])
            f, e = sol.state_names.index("act_flexor"), sol.state_names.index("act_extensor")
            assert _has_line(cocontraction, sol.t, np.minimum(sol.m[:, f], sol.m[:, e]))
            assert _has_line(cocontraction, mc.t, np.minimum(mc.mean[:, f], mc.mean[:, e]))
            for ax in axes[:, column]:
                assert _has_line(ax, [onset, onset], [0, 1])  # the onset, across the axis
    assert fig.get_layout_engine() is not None  # laid out so that no label is cut


def test_pulsed_commands_are_drawn_as_their_duty_average_and_the_two_commands():
    """For a plan of pulsed muscles (controls "name:above/below/duty") each muscle's command is
    duty·high + (1 − duty)·low, high = a + (1 − a)·r and low = c + (a − c)·s (dynamics/pulsed.py's
    definition: a the mean activation, c the smallest ctrl, r, s the plan's "above" and "below"
    controls), computed here from the plan's columns by name."""
    from usooc_mj.dynamics.mujoco_fd import FiniteDifferenceDynamics
    from usooc_mj.dynamics.pulsed import PulsedMuscles
    from usooc_mj.mjmodels import path
    from usooc_mj.mjsystem import MjSystem
    from usooc_mj.noise import MotorNoise
    from usooc_mj.time_courses import command_courses

    dyn = PulsedMuscles(FiniteDifferenceDynamics(MjSystem(path("six_muscle_arm")), MotorNoise(act_additive=1e-3),
                                                 warn_switching=False))
    rng = np.random.default_rng(3)
    K = 7
    m = np.concatenate([rng.uniform(-0.5, 0.5, (K, 4)), rng.uniform(0.05, 0.3, (K, 6))], axis=1)
    u = rng.uniform(0.05, 0.95, (K, dyn.nu))
    plan = Solution(t=np.linspace(0, 0.5, K), m=m, P=np.zeros((K, 10, 10)), D=np.zeros((K, 10, 1)), u=u, cost=0.0,
                    converged=True, solver_status="Solve_Succeeded", iterations=1, solve_time_s=0.0,
                    backend="mujoco", state_names=list(dyn.state_names), control_names=list(dyn.control_names))
    courses = command_courses(plan, dyn)
    names = plan.control_names
    assert [c["name"] for c in courses] == [n.split(":")[0] for n in names if n.endswith(":above")]
    for course in courses:
        name = course["name"]
        a = m[:, plan.state_names.index(f"act_{name}")]
        r, s, duty = (u[:, names.index(f"{name}:{part}")] for part in ("above", "below", "duty"))
        high, low = a + (1 - a) * r, 0.0 + (a - 0.0) * s  # the six muscles' smallest ctrl is 0
        assert np.allclose(course["high"], high) and np.allclose(course["low"], low)
        assert np.allclose(course["command"], duty * high + (1 - duty) * low)


def test_a_video_gets_its_poster_and_each_still_states_its_magnification(wrist_folder, tmp_path):
    """A video that renders.json records with a poster (`usooc render` writes one beside it) is on
    the page with <video poster>, linked relatively to the page as the video is, reaching the file;
    each still's caption names the factor its ghosts' deviations are drawn enlarged by."""
    import os

    video, poster = tmp_path / "media" / "wrist.mp4", tmp_path / "media" / "wrist.poster.png"
    video.parent.mkdir()
    video.write_bytes(b"not played here")
    poster.write_bytes(b"a poster")
    renders = wrist_folder / "renders.json"
    renders.write_text(json.dumps([{"kind": "video", "path": str(video), "alphas": [0.0], "poster": str(poster)}]))
    try:
        page = tmp_path / "pages" / "report.html"
        assert main(["report", str(wrist_folder), "--out", str(page)]) == 0
    finally:
        renders.unlink()
    html = page.read_text()
    (tag,) = re.findall(r"<video [^>]*>", html)
    src, shown = re.search(r'src="([^"]+)"', tag).group(1), re.search(r'poster="([^"]+)"', tag).group(1)
    assert (page.parent / src).resolve() == video.resolve() and (page.parent / shown).resolve() == poster.resolve()
    assert not os.path.isabs(shown)
    captions = re.findall(r'<img src="data:image/png;base64,[^"]+" alt="still at α = [^"]+"><figcaption>(.*?)'
                          r'</figcaption>', html)
    assert len(captions) == 2
    from usooc_mj.render import NICE_FACTORS

    for caption in captions:
        found = re.search(r"deviations from the mean (?:drawn ×(\d+) \(magnified\)|at true size \(×1\))", caption)
        assert found, caption
        assert found.group(1) is None or int(found.group(1)) in NICE_FACTORS[1:]


def _held_reach(task, rollouts, seed, perturbed):
    """A stand-in for reaching.run that solves nothing: the arm held at its start on the task's own
    grid, the gains zero, replayed `rollouts` times in MuJoCo by the task's own Monte Carlo."""
    from usooc_mj.studies import reaching

    problem = reaching.problem(task)
    K, nx, nu = len(problem.t), problem.dynamics.nx, problem.dynamics.nu
    plan = Solution(t=problem.t, m=np.tile(problem.m0, (K, 1)), P=np.tile(problem.P0, (K, 1, 1)),
                    D=np.zeros((K, nx, 1)), u=np.tile(problem.m0[-nu:], (K, 1)), cost=1.0, converged=True,
                    solver_status="Solve_Succeeded", iterations=1, solve_time_s=0.0, backend="mujoco",
                    state_names=list(problem.dynamics.state_names), control_names=list(problem.dynamics.control_names),
                    K=np.zeros((K, nu, 4)))
    sys_ = problem.dynamics.system
    record = {"task": task, "inputs": {"model": str(sys_.model_path), "T_s": reaching.T},
              **reaching.measures(sys_, problem, plan)}
    record["montecarlo"], replay = reaching.montecarlo(sys_, problem, plan, rollouts, seed)
    return record, plan, None, replay


def _check_program_page(page, tmp_path, model: str):
    """A program's page in headless Chromium: no error, every image decoded, at least one figure
    embedded (the program's figure.png), Inputs naming the model, the trials and the versions, and
    its predicted-against-sampled table before its figures."""
    html = page.read_text()
    images = _embedded_images(html)
    assert "figure.png" in [alt for alt, _ in images] and all(h > 100 and w > 100 for _, (h, w) in images)
    inputs = {row[0]: row[1:] for row in _words_and_cells(html, "inputs-table")}
    assert model in " ".join(inputs["model"]) and any("mujoco" in " ".join(v) for k, v in inputs.items()
                                                       if k == "versions")
    assert {"montecarlo.trials", "rollouts"} & set(inputs)
    assert html.index('id="holds"') < html.index('id="figures"')
    probe = _probe(page, tmp_path)
    assert probe["errors"] == [] and probe["unresolved"] == [] and probe["images"] == len(images) >= 1
    assert {"holds", "figures", "inputs"} <= set(probe["headings"])
    return html


def test_a_reaching_page_has_inputs_a_figure_and_predicted_against_sampled(monkeypatch, tmp_path):
    """`usooc study reaching --report` (the solve replaced by `_held_reach`, the replay real): the
    page has the program's figure, its Inputs and the hand's sd at T predicted against the replay's,
    the sampled figure being the sd of the trials' hands computed here from the saved replay; the
    figure's text lies inside its canvas (`clipped_text`)."""
    from usooc_mj.studies import reaching
    from usooc_mj.studies.arm import hand_kinematics

    monkeypatch.setattr(reaching, "run", _held_reach)
    out = tmp_path / "reach"
    assert main(["study", "reaching", "--task", "circle", "--rollouts", "12", "--out", str(out), "--report"]) == 0
    html = _check_program_page(out / "report.html", tmp_path, "arm.xml")
    mc = MonteCarlo.load(out / "circle.montecarlo.npz")
    hands = hand_kinematics(reaching.system("circle"), mc.final[:, :2])[0]
    sampled = 1e3 * hands.std(axis=0, ddof=1)
    rows = {row[1]: row[2:] for row in _words_and_cells(html, "checks")[1:]}
    assert rows["hand T sd (mm)"][1] == ", ".join(format(v, ".4g") for v in sampled)
    from usooc_mj.studies.reaching.figure import hand_figure

    assert clipped_text(hand_figure(out, tmp_path / "again.png")) == []


@pytest.fixture(scope="module")
def standing_folder(tmp_path_factory):
    """`usooc study standing_balance --rollouts 20` over two of its translation levels (both muscle
    models): the program's own command, its table shortened."""
    from usooc_mj.studies import standing_balance as sb

    out = tmp_path_factory.mktemp("standing") / "results"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(sb, "TRANSLATION_LEVELS", (0.001, 0.07))
        assert main(["study", "standing_balance", "--rollouts", "20", "--out", str(out), "--quiet", "--report"]) == 0
    return out


def test_a_standing_balance_page_has_inputs_a_figure_and_predicted_against_sampled(standing_folder, tmp_path):
    """Standing balance's page: its figure (the table as a figure), its Inputs (the model file and the
    versions the program now records), and each row's sway sd predicted against the replay's, as the
    rows hold them; the figure's text lies inside its canvas (`clipped_text`)."""
    html = _check_program_page(standing_folder / "report.html", tmp_path, "standing.xml")
    rows = json.loads((standing_folder / "summary.json").read_text())
    assert len(rows) == 4
    checks = [row for row in _words_and_cells(html, "checks")[1:] if row[1] == "sway sd (°)"]
    assert [c[2] for c in checks] == [format(r["sway_sd_deg"], ".4g") for r in rows]
    assert [c[3].split(" ± ")[0] for c in checks] == [format(r["mc_sway_sd_deg"], ".4g") for r in rows]
    from usooc_mj.studies.standing_balance.figure import sway_figure

    assert clipped_text(sway_figure(rows, tmp_path / "again.png")) == []


@pytest.mark.slow
def test_the_circle_reachs_page_from_its_real_solve(tmp_path):
    """`usooc study reaching --task circle --rollouts 50 --report`, solved for real (about 1.5 min
    on two cores): the page has its figure, Inputs and the hand's spread predicted against sampled."""
    out = tmp_path / "reach"
    assert main(["study", "reaching", "--task", "circle", "--rollouts", "50", "--out", str(out), "--report"]) == 0
    _check_program_page(out / "report.html", tmp_path, "arm.xml")


@pytest.mark.slow
def test_a_pulsed_studys_time_courses_and_page(tmp_path):
    """A study file whose muscles are commanded by pulses (the six-muscle reach, α = 0, 100 trials;
    6.7 min on two loaded cores): `usooc study` writes the time courses and the page shows them, with
    every image decoding."""
    from pathlib import Path

    study = Path(__file__).parents[1] / "studies" / "six_muscle_reach.toml"
    out = tmp_path / "pulsed"
    assert main(["study", str(study), "--alpha", "0", "--rollouts", "100", "--out", str(out), "--quiet",
                 "--report"]) == 0
    html = (out / "report.html").read_text()
    assert (out / "time_courses.png").is_file() and 'data-alphas="0.0"' in html
    probe = _probe(out / "report.html", tmp_path)
    assert probe["errors"] == [] and probe["unresolved"] == []
