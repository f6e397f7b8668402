"""The study figure says what it shows: its axes name what is plotted, a failed α is marked on it,
its panels run in α order, and `usooc study` names only the figures it wrote."""

import json
import shutil
from pathlib import Path

import matplotlib.figure
import pytest

from usooc_mj import mjmodels, studies
from usooc_mj.cli import main
from usooc_mj.figures import ACTIVATION_SUM_LABEL, study_figure
from usooc_mj.results import StudyResults
from usooc_mj.resolve import resolve
from usooc_mj.study import Panel

@pytest.fixture(scope="module")
def slider_file(tmp_path_factory):
    """The README's slider study file with its two actuators named as antagonists."""
    text = (Path(studies.__path__[0]) / "slider.toml").read_text()
    model = mjmodels.path("slider")
    text = text.replace('model = "../mjmodels/slider.xml"', f'model = "{model}"\nantagonists = [["push", "pull"]]')
    path = tmp_path_factory.mktemp("slider_file") / "slider_pair.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def reversed_slider(slider_file, tmp_path_factory):
    """The slider study (antagonists push and pull) at α = 0.2, 0.35, 0.5, solved in reverse order."""
    out = tmp_path_factory.mktemp("slider") / "results"
    assert main(["study", slider_file, "--alpha", "0.2,0.35,0.5", "--reverse", "--rollouts", "20", "--out", str(out),
                 "--quiet"]) == 0
    return out


def _drawn(monkeypatch, results, path, study):
    """The matplotlib Figure study_figure saves, kept open to be read."""
    kept = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, *a, **k: kept.append(fig))
    study_figure(results, path, study.panels, study.outcome.state, study.outcome.label, variable=study.variable)
    return kept[0]


def _axes(fig):
    top, bottom = fig.subfigs
    return top.axes, bottom.axes


def test_a_study_with_antagonists_plots_their_activation_sum_and_says_so(reversed_slider, slider_file, monkeypatch,
                                                                        tmp_path):
    results = StudyResults(reversed_slider)
    assert [r["alpha"] for r in results.records] == [0.5, 0.35, 0.2]          # solved in reverse order
    record = results.records[0]
    assert record["mean_stiffness"] == record["mean_activation_sum"] != record["mean_joint_stiffness"]
    study = resolve(slider_file)
    top, bottom = _axes(_drawn(monkeypatch, results, tmp_path / "f.png", study))
    label = " ".join(top[0].get_ylabel().split())  # as written: save_figure may wrap it to its axis' height
    assert label == ACTIVATION_SUM_LABEL and "N·m/rad" not in label
    # the same records under the generic stiffness label (a Python study with the default panels)
    generic = [Panel("mean_stiffness", "mean stiffness (N·m/rad)")]
    kept = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, *a, **k: kept.append(fig))
    study_figure(results, tmp_path / "g.png", generic, study.outcome.state, study.outcome.label)
    assert " ".join(_axes(kept[0])[0][0].get_ylabel().split()) == ACTIVATION_SUM_LABEL
    # panels in α order whatever the solve order: the line runs left to right, the columns too
    xs = top[0].lines[0].get_xdata()
    assert list(xs) == sorted(xs) == [0.2, 0.35, 0.5]
    titles = [ax.get_title() for ax in bottom if ax.get_title()]
    assert titles == ["α = 0.2", "α = 0.35", "α = 0.5"]


def test_a_failed_alpha_is_marked_on_the_figure(reversed_slider, slider_file, monkeypatch, tmp_path):
    """α = 0.35 recorded as a solve that failed (its record as the sweep writes one: no measures, no
    replay) appears on each top panel as a marked point with its value, and in the title."""
    folder = tmp_path / "results"
    shutil.copytree(reversed_slider, folder)
    summary = json.loads((folder / "summary.json").read_text())
    failed = next(r for r in summary["records"] if r["alpha"] == 0.35)
    keep = ("alpha", "cost", "solver_status", "iterations", "solve_time_s", "backend", "seed", "files")
    replaced = {k: failed[k] for k in keep} | {"converged": False, "solver_status": "Maximum_Iterations_Exceeded"}
    summary["records"] = [replaced if r["alpha"] == 0.35 else r for r in summary["records"]]
    (folder / "summary.json").write_text(json.dumps(summary))
    study = resolve(slider_file)
    fig = _drawn(monkeypatch, StudyResults(folder), tmp_path / "f.png", study)
    top, bottom = _axes(fig)
    for ax in top:
        marks = [line for line in ax.lines if line.get_label().startswith("not converged")]
        assert len(marks) == 1 and list(marks[0].get_xdata()) == [0.35]
        assert list(ax.lines[0].get_xdata()) == [0.2, 0.5]
    assert "not converged at α = 0.35" in fig.subfigs[0].get_suptitle()
    assert "α = 0.35" not in [ax.get_title() for ax in bottom]  # no replay to show for it
