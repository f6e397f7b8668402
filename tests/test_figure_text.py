"""No shipped figure's text runs off its canvas: every text drawn (tick labels, axis labels, titles,
legends, suptitles), its extent on the Agg canvas inside the figure's. Each figure is drawn by its
own function from a small real results folder (reduced sweeps, few trials); the functions return
the Figure they saved (usooc_mj.figures.save_figure), which is drawn again here and measured."""

import json
from pathlib import Path
from unittest import mock

import matplotlib
import pytest

matplotlib.use("Agg")
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from usooc_mj import mjmodels, studies  # noqa: E402
from usooc_mj.cli import main  # noqa: E402
from usooc_mj.figures import ACTIVATION_SUM_LABEL, study_figure  # noqa: E402
from usooc_mj.resolve import resolve  # noqa: E402
from usooc_mj.results import StudyResults  # noqa: E402

TOLERANCE_PX = 0.5   # a text may touch the canvas' edge by rounding
MYO_ELBOW_FILE = Path(studies.__path__[0]) / "myo_elbow.toml"


def clipped_text(fig, tolerance: float = TOLERANCE_PX):
    """[(text, extent)] of every text the figure draws (recorded as Text.draw runs on an Agg canvas)
    whose window extent, a Bbox in px, reaches outside the figure's by more than `tolerance`."""
    canvas = FigureCanvasAgg(fig)
    drawn, draw = [], Text.draw

    def recording(text, renderer):
        drawn.append(text)
        return draw(text, renderer)

    with mock.patch.object(Text, "draw", recording):
        canvas.draw()
    renderer, page = canvas.get_renderer(), fig.bbox
    out = []
    for text in dict.fromkeys(drawn):  # in drawing order, once each
        if not text.get_visible() or not text.get_text().strip():
            continue
        box = text.get_window_extent(renderer)
        if (box.x0 < page.x0 - tolerance or box.y0 < page.y0 - tolerance or box.x1 > page.x1 + tolerance
                or box.y1 > page.y1 + tolerance):
            out.append((text.get_text(), box))
    return out


def _study(folder, name, alphas, **options):
    """The sweep of the study `name` (a shipped name or a study file) at `alphas` into `folder`
    (usooc_mj.sweep.run, with `options`: rollouts, nodes, backend), every α converged; the folder."""
    from usooc_mj.sweep import run

    records = run(resolve(str(name)), folder, alphas=alphas, progress=lambda msg: None, **options)
    assert all(r["converged"] for r in records), [r["alpha"] for r in records if not r["converged"]]
    return folder


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Reduced sweeps of the shipped studies whose figures are checked, made on first use: name →
    results folder."""
    made = {}
    base = tmp_path_factory.mktemp("figure_text")

    def folder(name):
        if name not in made:
            made[name] = MAKERS[name](base / name)
        return made[name]

    return folder


def _own_model(folder):
    """The README's slider study file, its two actuators named as antagonists: an own model."""
    text = (Path(studies.__path__[0]) / "slider.toml").read_text()
    text = text.replace('model = "../mjmodels/slider.xml"',
                        f'model = "{mjmodels.path("slider")}"\nantagonists = [["push", "pull"]]')
    folder.mkdir(parents=True)
    (folder / "slider_pair.toml").write_text(text)
    return _study(folder / "results", folder / "slider_pair.toml", [0.5], rollouts=24)


def _myo_elbow(folder):
    pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install --no-deps myo-sim==0.2.4 (.ci/run does)")
    return _study(folder, MYO_ELBOW_FILE, [0.5], nodes=5, rollouts=8)


MAKERS = {
    "wrist": lambda f: _study(f, "wrist", [0.0, 0.5], rollouts=24),
    "toy": lambda f: _study(f, "toy", [0.0, 0.5], rollouts=24),
    "own model": _own_model,
    "myo_elbow": _myo_elbow,
    "arm": lambda f: _study(f, "arm", [0.2], nodes=6, rollouts=8),
    "pendulum": lambda f: _study(f, "pendulum", [0.5], nodes=20, backend="symbolic", rollouts=8),
}


def _the_study(name, folder):
    """The Study that MAKERS[name] swept into `folder`."""
    if name == "own model":
        return resolve(str(folder.parent / "slider_pair.toml"))
    return resolve(str(MYO_ELBOW_FILE) if name == "myo_elbow" else name)


def _study_figure(name):
    def draw(folders, path):
        folder = folders(name)
        study = _the_study(name, folder)
        return study_figure(StudyResults(folder), path, study.panels, study.outcome.state, study.outcome.label,
                            variable=study.variable)
    return draw


def _study_figures_of(name, figure):
    def draw(folders, path):
        return resolve(name).figures[figure](StudyResults(folders(name)), path)
    return draw


def _transcriptions(folders, path):
    from usooc_mj.studies.arm import transcriptions

    results = StudyResults(folders("arm"))
    return transcriptions.draw((("Problem 1", results), ("mixture", results)), path)


def _validation(*alphas):
    def draw(folders, path):
        """validate's figure of a replay of the wrist's `alphas` (one column each)."""
        from usooc_mj import validate

        out = path.parent / "validation"
        assert main(["validate", str(folders("wrist")), "--alpha", ",".join(map(str, alphas)), "--rollouts", "200",
                     "--out", str(out)]) == 0
        report = json.loads((out / "validation.json").read_text())
        return validate._figure(report, resolve("wrist").outcome.state, path)
    return draw


def _time_courses(name):
    def draw(folders, path):
        from usooc_mj.time_courses import time_course_figure

        return time_course_figure(StudyResults(folders(name)), path)
    return draw


# MyoSuite's elbow solves slowly even at 5 nodes (its pulsed muscles: 25 s here), so its figures run
# with `pytest -m slow`; the label that was clipped on them (ACTIVATION_SUM_LABEL) is checked by
# default on the own model, whose antagonists make its stiffness panel that same activation sum.
SLOW = {"myo_elbow"}
FIGURES = {f"study_figure: {name}": _study_figure(name) for name in MAKERS}
FIGURES.update({f"arm: {figure}": _study_figures_of("arm", figure) for figure in ("timecourses", "impedance", "paths")})
FIGURES["arm: transcriptions"] = _transcriptions
FIGURES["pendulum: timecourses"] = _study_figures_of("pendulum", "timecourses")
FIGURES["validate: one α"] = _validation(0.5)
FIGURES["validate: two α"] = _validation(0.0, 0.5)
FIGURES.update({f"time_course_figure: {name}": _time_courses(name) for name in ("wrist", "own model", "myo_elbow")})


def _cases():
    for name in FIGURES:
        marks = [pytest.mark.slow] if name.split(": ")[-1] in SLOW else []
        if name == "arm: transcriptions":  # its fits over the one α of the reduced sweep
            marks.append(pytest.mark.filterwarnings("ignore::RuntimeWarning", "ignore::numpy.exceptions.RankWarning"))
        yield pytest.param(name, marks=marks, id=name)


@pytest.mark.parametrize("figure", list(_cases()))
def test_no_text_of_a_shipped_figure_runs_off_its_canvas(figure, folders, tmp_path):
    fig = FIGURES[figure](folders, tmp_path / "figure.png")
    assert (tmp_path / "figure.png").stat().st_size > 10_000  # written, and what is measured is what was
    assert clipped_text(fig) == []


def test_the_check_finds_a_label_longer_than_its_figure():
    """The measure itself: a y label taller than its figure, and a title wider than it, are found,
    and nothing else is (an independent case: the canvas is 2 × 2 inches)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2), layout="constrained")
    ax.set_ylabel(ACTIVATION_SUM_LABEL + " " + ACTIVATION_SUM_LABEL)
    ax.set_title("a title that is much wider than a figure two inches wide")
    plt.close(fig)
    assert sorted(text for text, _ in clipped_text(fig)) == sorted([ax.get_title(), ax.get_ylabel()])
