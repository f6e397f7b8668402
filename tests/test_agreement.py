"""Every solve checks itself (issue 36, point 3): the sweep's replay against its prediction, as an sd
ratio and a mean offset in predicted sd with 95 % sampling intervals; an α whose interval lies wholly
outside the tolerance is marked (a warning, not a failure), and z alone is not the criterion."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from usooc_mj import agreement as A
from usooc_mj import mjmodels, studies
from usooc_mj.cli import _print_table, main
from usooc_mj.report import alpha_rows
from usooc_mj.results import StudyResults
from usooc_mj.solution import Solution
from usooc_mj.validate import Moments, _compare


def test_the_intervals_cover_the_truth_at_their_rate():
    """200 seeded draws of 1000 Gaussian samples, predicted exactly: each 95 % interval covers its
    exact value (1, 0) in 90-99 % of them (binomial sd 1.5 %), and a right prediction is never marked."""
    rng = np.random.default_rng(0)
    checks = [A.check(rng.normal(2.0, 0.3, 1000), 2.0, 0.3) for _ in range(200)]
    ratio = np.mean([c["sd_ratio_interval"][0] <= 1 <= c["sd_ratio_interval"][1] for c in checks])
    offset = np.mean([c["mean_offset_sd_interval"][0] <= 0 <= c["mean_offset_sd_interval"][1] for c in checks])
    assert 0.90 <= ratio <= 0.99 and 0.90 <= offset <= 0.99, (ratio, offset)
    assert all(c["agrees"] for c in checks)
    assert np.mean([c["beyond_sampling"] for c in checks]) < 0.15


def test_the_sd_interval_is_wide_enough_for_a_mixture():
    """A Bernoulli ξ makes the outcome a two-point mixture: heavier tails than a Gaussian's would
    make a Gaussian-only SE(sd) too narrow; the fourth-moment one still covers at its rate."""
    rng = np.random.default_rng(1)
    hits = []
    for _ in range(200):
        x = rng.normal(0, 0.1, 1000) + 1.0 * (rng.random(1000) < 0.05)
        truth = np.sqrt(0.1 ** 2 + 0.05 * 0.95)
        lo, hi = A.check(x, 0.05, truth)["sd_ratio_interval"]
        hits.append(lo <= 1 <= hi)
    assert 0.90 <= np.mean(hits) <= 0.99, np.mean(hits)


@pytest.mark.parametrize("predicted_mean, predicted_sd, why", [(0.0, 0.7, "sd 0.7× the true"),
                                                              (1.0, 1.0, "mean off by 1 sd")])
def test_a_wrong_prediction_is_marked(predicted_mean, predicted_sd, why):
    x = np.random.default_rng(2).normal(0.0, 1.0, 1000)
    wrong = A.check(x, predicted_mean, predicted_sd)
    assert wrong["agrees"] is False and wrong["beyond_sampling"] is True and A.disagrees(wrong), why
    right = A.check(x, 0.0, 1.0)
    assert right["agrees"] is True and not A.disagrees(right)


def test_z_alone_is_not_the_criterion():
    """100 000 trials, the mean 0.07 sd off (the wrist's case): far beyond sampling (z ≈ 22), yet it
    agrees, being within the tolerance of half a predicted sd; 0.6 sd off does not."""
    x = np.random.default_rng(3).normal(0.0, 1.0, 100_000)
    x = (x - x.mean()) / x.std(ddof=1) + 0.07  # exactly 0.07 sd off, exactly sd 1
    c = A.check(x, 0.0, 1.0)
    assert c["mean_offset_sd"] == pytest.approx(0.07) and c["sd_ratio"] == pytest.approx(1.0)
    lo, hi = c["mean_offset_sd_interval"]
    assert 0.06 < lo < hi < 0.08 and (c["mean_offset_sd"] / ((hi - lo) / 2 / A.Z95)) > 20
    assert c["beyond_sampling"] is True and c["agrees"] is True
    assert A.check(x + 0.53, 0.0, 1.0)["agrees"] is False


def test_a_small_sample_is_not_marked_for_what_sampling_explains():
    """With 20 trials a sample sd 30 % off the prediction is within sampling of the band: not marked."""
    x = np.random.default_rng(4).normal(0.0, 1.0, 20)
    x = (x - x.mean()) / x.std(ddof=1) * 1.3
    c = A.check(x, 0.0, 1.0)
    assert c["sd_ratio"] == pytest.approx(1.3) and c["sd_ratio_interval"][0] < 1.1 and c["agrees"] is True


def test_a_prediction_without_spread_is_not_judged():
    c = A.check(np.full(50, 0.25), 0.2, 0.0)
    assert c["sd_ratio"] is None and c["mean_offset_sd"] is None and c["agrees"] is None and not A.disagrees(c)
    assert c["mean_offset"] == pytest.approx(0.05) and c["mean_offset_interval"] == pytest.approx([0.05, 0.05])
    assert A.short(c) == ("—", "—")
    with pytest.raises(ValueError, match="at least 2"):
        A.check([1.0], 0.0, 1.0)


def test_validate_and_the_self_check_share_their_standard_errors():
    """`usooc validate`'s SE of the sd at T is the self-check's (one function), for the same trials."""
    rng = np.random.default_rng(5)
    final = rng.normal(0.0, 1.0, (500, 1)) + (rng.random((500, 1)) < 0.1)
    m, P = np.zeros((1, 1)), np.full((1, 1, 1), 1.2)
    d = final - m[-1]
    sums = np.stack([np.sum(d ** p, axis=0) for p in range(1, 5)])[:, None, :]
    report = _compare(np.zeros(1), m, P, ["x"], Moments(n=500, center=m, sums=sums, final=final))
    c = A.check(final[:, 0], 0.0, np.sqrt(1.2))
    se_ratio = (c["sd_ratio_interval"][1] - c["sd_ratio_interval"][0]) / 2 / A.Z95
    assert report["terminal"]["x"]["se_sd"] / np.sqrt(1.2) == pytest.approx(se_ratio, rel=1e-9)
    assert report["terminal"]["x"]["sampled_sd"] == pytest.approx(c["sampled_sd"], rel=1e-9)


def _record(alpha, check, predicted_sd=1.0, success=None):
    mc = {"n": check["n"], "x_T_mean": check["sampled_mean"], "x_T_sd": check["sampled_sd"]}
    if success is not None:
        mc["success_rate"] = success
    return {"alpha": alpha, "converged": True, "iterations": 10, "solve_time_s": 0.5, "cost": 1.0,
            "predicted": {"x_T_mean": 0.0, "x_T_sd": predicted_sd}, "montecarlo": mc, "agreement": check}


def test_the_table_marks_a_disagreeing_alpha_and_explains_its_columns(capsys):
    x = np.random.default_rng(6).normal(0.0, 1.0, 1000)
    right, wrong = A.check(x, 0.0, 1.0), A.check(x, 0.0, 0.7)
    _print_table([_record(0.0, right), _record(0.5, wrong, 0.7)], "x", [])
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert "sd ratio" in lines[0] and "offset/sd" in lines[0] and "success" not in lines[0]
    row = {line.split()[0]: line for line in lines if re.match(r"\s*0\.\d{3} ", line)}
    assert row["0.500"].rstrip().endswith("!") and not row["0.000"].rstrip().endswith("!")
    assert f"{wrong['sd_ratio']:.2f}±" in row["0.500"] and wrong["sd_ratio"] == pytest.approx(1.41, abs=0.01)
    assert "! warning: at α = 0.500 the replay disagrees" in out and "0.000 the replay" not in out
    assert "[0.9, 1.1]" in out and "success:" not in out
    _print_table([_record(0.0, right, success=0.8)], "x", [])
    out = capsys.readouterr().out
    assert "success" in out.splitlines()[0] and "80.0%" in out and "success: the share of trials" in out
    assert "warning" not in out


@pytest.fixture
def slider(tmp_path):
    """studies/slider.toml, the linear slider (exact prediction), copied beside a copy of its model
    whose step is 2 ms (as tests/test_validate.py); swept here at α = 0.5 with 400 trials."""
    (tmp_path / "mjmodels").mkdir()
    (tmp_path / "mjmodels" / "slider.xml").write_text(
        mjmodels.path("slider").read_text().replace('timestep="0.001"', 'timestep="0.002"'))
    (tmp_path / "studies").mkdir()
    path = tmp_path / "studies" / "slider.toml"  # its model = "../mjmodels/slider.xml" finds the copy
    path.write_text((Path(studies.__path__[0]) / "slider.toml").read_text())
    return path


def test_a_sweep_checks_itself_and_a_wrong_prediction_is_marked(slider, tmp_path, capsys, monkeypatch):
    """End to end: the slider's exact prediction agrees; with its predicted sd made 0.7× (after the
    solve, so the replay is of the same plan) the study still exits 0, its record says it disagrees,
    the table marks it, and `usooc report` marks it too, for a record that holds its check and for
    an older one without (checked again from its Monte Carlo file)."""
    from usooc_mj.resolve import resolve
    from usooc_mj.sweep import run

    right = run(resolve(str(slider)), tmp_path / "right", alphas=[0.5], rollouts=400,
                progress=lambda msg: None)[0]
    c = right["agreement"]
    assert c["n"] == 400 and c["agrees"] is True
    assert c["sd_ratio_interval"][0] <= 1 <= c["sd_ratio_interval"][1]
    assert c["sd_ratio"] == pytest.approx(right["montecarlo"]["slide_T_sd"] / right["predicted"]["slide_T_sd"])

    sd = Solution.sd
    monkeypatch.setattr(Solution, "sd", lambda self, i: 0.7 * sd(self, i))
    wrong_out = tmp_path / "wrong"
    assert main(["study", str(slider), "--alpha", "0.5", "--rollouts", "400", "--out", str(wrong_out),
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "! warning: at α = 0.500 the replay disagrees with the prediction beyond sampling" in out
    record = json.loads((wrong_out / "alpha_0.5000.json").read_text())
    assert record["agreement"]["agrees"] is False and record["agreement"]["sd_ratio_interval"][0] > 1.1
    monkeypatch.undo()

    page = tmp_path / "wrong.html"
    assert main(["report", str(wrong_out), "--out", str(page), "--no-stills"]) == 0
    text = page.read_text()
    assert 'class="disagrees"' in text and "1 of 1 values disagree with their prediction" in text
    right_page = tmp_path / "right.html"
    assert main(["report", str(tmp_path / "right"), "--out", str(right_page), "--no-stills"]) == 0
    assert 'class="disagrees"' not in right_page.read_text() and "sd ratio [95 %]" in right_page.read_text()

    # an older folder, its records without "agreement": the report checks them from the replay
    summary = json.loads((wrong_out / "summary.json").read_text())
    for r in summary["records"]:
        del r["agreement"]
    (wrong_out / "summary.json").write_text(json.dumps(summary))
    rows = alpha_rows(StudyResults(wrong_out).records, "slide", StudyResults(wrong_out), "slide")
    assert rows[0]["disagrees"] is True and rows[0]["sd_ratio"].startswith(f"{record['agreement']['sd_ratio']:.3f} [")
    assert alpha_rows(StudyResults(wrong_out).records, "slide")[0]["sd_ratio"] == "—"  # no folder: shown as —
    assert main(["report", str(wrong_out), "--out", str(page), "--no-stills"]) == 0
    assert 'class="disagrees"' in page.read_text()
