"""`usooc validate` (issue 14, section 2): on a linear model with state-independent noise the
prediction is exact, so 20000 chunked trials find every terminal moment within 4 standard errors;
with every noise intensity 10 % too large (a negative control) the terminal sd is far outside."""

import json
from pathlib import Path

import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj.cli import main
from usooc_mj.plant import chunk_seeds
from usooc_mj.validate import Moments, compare

STUDY = '''
model = "slider.xml"
duration = 0.5
nodes = 50
alphas = [0.5]
rollouts = 100

[initial]
act = { push = 0.1, pull = 0.1 }
sd = 1e-3

[target]
qpos = { slide = 0.05 }
qvel = { slide = 0.0 }

[disturbance]
joint_force = { joint = "slide", amplitude = 1.0, onset = 0.2 }

[noise]
act_additive = 0.2

[cost]
effort = 1.0
terminal = { qpos = { slide = 100.0 } }
'''


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """The slider (its MuJoCo step 2 ms instead of 1 ms, to halve the replay's time; still linear)
    solved at α = 0.5."""
    folder = tmp_path_factory.mktemp("validate")
    (folder / "slider.xml").write_text(mjmodels.path("slider").read_text().replace('timestep="0.001"',
                                                                                   'timestep="0.002"'))
    (folder / "study.toml").write_text(STUDY)
    assert main(["study", str(folder / "study.toml"), "--out", str(folder / "out")]) == 0
    return folder / "out"


def _terminal(folder):
    return json.loads((folder / "validation.json").read_text())["alphas"]["alpha_0.5000"]


def test_every_terminal_moment_of_a_linear_model_is_within_4_standard_errors(solved, capsys):
    assert main(["validate", str(solved), "--rollouts", "20000", "--overwrite"]) == 0
    entry = _terminal(solved)
    assert entry["n"] == 20000
    worst = entry["max_abs_z"]
    assert worst["terminal_mean"] <= 4 and worst["terminal_sd"] <= 4 and worst["terminal_cov"] <= 4, worst
    assert (solved / "validation.png").is_file()
    assert "largest |z| at T" in capsys.readouterr().out


@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
def test_too_much_noise_is_found(solved):
    assert main(["validate", str(solved), "--rollouts", "20000", "--noise-scale", "1.1", "--overwrite"]) == 0
    z_sd = [entry["z_sd"] for name, entry in _terminal(solved)["terminal"].items() if name.startswith("act_")]
    assert min(z_sd) > 4, z_sd  # the activations' sd at T is σa-driven: 10 % larger, dozens of SE


def test_validate_model_takes_a_file_of_an_installed_package(solved, model_package, capsys):
    """--model PACKAGE:PATH replays on that file (the shipped slider's 1 ms step) and records it."""
    assert main(["validate", str(solved), "--rollouts", "200", "--model", "fake_models:models/slider.xml",
                 "--overwrite"]) == 0
    report = json.loads((solved / "validation.json").read_text())
    assert report["inputs"]["model"] == str(model_package.resolve())
    assert main(["validate", str(solved), "--model", "fake_models:models/none.xml"]) == 2
    assert "no file 'models/none.xml'" in capsys.readouterr().err


def test_bad_validate_inputs_exit_2(solved, capsys):
    assert main(["validate", str(solved), "--rollouts", "1"]) == 2
    assert main(["validate", str(solved), "--alpha", "0.3"]) == 2
    assert "no converged plan for α = [0.3]" in capsys.readouterr().err


def test_validate_prints_the_trials_done_and_the_time_left_as_each_chunk_ends(solved, tmp_path):
    """25 trials in chunks of 10 are chunks of 10, 10 and 5: a line after each says the trials done of
    25 (10, 20, then 25, 100 %) and, with the replay not finished, about how long is left."""
    from usooc_mj.validate import validate

    lines = []
    validate(solved, rollouts=25, chunk=10, progress=lines.append, out=tmp_path / "v")
    done = [line for line in lines if " of 25 trials" in line]
    assert [line.split(": ", 1)[1].split(" of ")[0] for line in done] == ["10", "20", "25"], lines
    assert all(line.startswith("α = 0.5000: ") for line in done)
    assert "25 of 25 trials (100 %)" in done[-1]
    assert all(" so far, about " in line and line.endswith(" left") for line in done[:-1])


def test_the_estimate_is_the_rate_so_far_times_what_is_left():
    """1 unit of 4 done in 10 s leaves 3 units at 10 s each: about 30 s; 3 of 4 after 180 s leave 60 s."""
    from usooc_mj.progress import Estimate, duration

    now = [100.0]
    estimate = Estimate(4, clock=lambda: now[0])
    assert estimate.text(0) == "0 s so far"
    now[0] = 110.0
    assert estimate.left(1) == pytest.approx(30.0) and estimate.text(1) == "10 s so far, about 30 s left"
    now[0] = 280.0
    assert estimate.text(3) == "3 min 0 s so far, about 1 min 0 s left"
    assert estimate.text(4, " for the 2 α") == "3 min 0 s so far"  # done: nothing left to estimate
    assert estimate.text(3, " for the 2 α") == "3 min 0 s so far, about 1 min 0 s left for the 2 α"
    assert (duration(59.4), duration(185), duration(7500)) == ("59 s", "3 min 5 s", "2 h 5 min")


def test_chunk_seeds_are_fixed_by_the_seed_and_the_chunk_size():
    a, b = chunk_seeds(7, 12000, 5000), chunk_seeds(7, 12000, 5000)
    assert a == b and [n for n, _ in a] == [5000, 5000, 2000] and len({s for _, s in a}) == 3
    assert chunk_seeds(7, 4000, 5000) == [(4000, 7)]  # one chunk: the unchunked replay, its own seed


def test_standard_errors_of_a_known_mixture_match_repeated_experiments():
    """The SE of a sample sd from the power sums against the spread of sample sds over 400
    independent experiments of a Bernoulli mixture (a heavy fourth moment): within 10 %."""
    rng = np.random.default_rng(0)
    n, experiments = 2000, 400
    draws = rng.normal(size=(experiments, n)) * 0.1 + (rng.random((experiments, n)) < 0.1) * 1.0
    sds, ses = [], []
    for x in draws:
        sums = np.stack([np.sum(x ** p) for p in range(1, 5)]).reshape(4, 1, 1)
        moments = Moments(n=n, center=np.zeros((1, 1)), sums=sums, final=x[:, None])

        class Plan:  # the predicted moments do not enter the standard errors
            m, P, t, state_names = np.zeros((1, 1)), np.ones((1, 1, 1)), np.zeros(1), ["x"]

        entry = compare(Plan, moments)["terminal"]["x"]
        sds.append(entry["sampled_sd"])
        ses.append(entry["se_sd"])
    assert np.mean(ses) == pytest.approx(np.std(sds, ddof=1), rel=0.1)


@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
def test_a_chunked_replay_pools_to_the_moments_of_its_chunks(solved):
    """12 000 trials in chunks of 5000: the pooled sample mean and covariance equal those of all
    the trials' states at T computed directly, and only the first KEEP trajectories are kept."""
    from usooc_mj.plant import KEEP, replay_chunked
    from usooc_mj.results import StudyResults
    from usooc_mj.resolve import resolve

    summary = json.loads((solved / "summary.json").read_text())
    study = resolve(summary["source"])
    problem = study.problem(0.5, "mujoco", None, 50, False)
    sol = StudyResults(solved).solution(0.5)
    mc = replay_chunked(study.plant(None), sol, problem, 12000, 3)
    assert mc.n == 12000 and mc.kept == KEEP and mc.final.shape == (12000, 4)
    assert np.allclose(mc.mean[-1], mc.final.mean(axis=0), rtol=0, atol=1e-12)
    assert np.allclose(mc.cov[-1], np.cov(mc.final.T), rtol=1e-10, atol=1e-14)


def test_validate_on_a_folder_where_nothing_converged_says_so_and_writes_nothing(solved, tmp_path, capsys):
    """A sweep whose every α failed (here the slider stopped after 2 iterations) has nothing to replay."""
    failed = tmp_path / "failed"
    assert main(["study", str(solved.parent / "study.toml"), "--out", str(failed), "--max-iter", "2"]) == 1
    assert main(["validate", str(failed)]) == 2
    err = capsys.readouterr().err
    assert "no α in" in err and "converged, so there is no plan to replay: 0.5 (Maximum_Iterations_Exceeded)" in err
    assert not (failed / "validation.json").exists()


def test_a_validation_is_kept_unless_asked_and_its_figure_names_the_model_and_noise(solved, tmp_path, capsys,
                                                                                     monkeypatch):
    """A second validation into a folder that holds one exits 2 and leaves it as it was; --out puts
    it elsewhere, and its figure's title names the replayed model and the noise scale."""
    import matplotlib.figure

    first = tmp_path / "first"
    assert main(["validate", str(solved), "--rollouts", "200", "--out", str(first)]) == 0
    kept = (first / "validation.json").read_bytes()
    capsys.readouterr()
    assert main(["validate", str(solved), "--rollouts", "300", "--out", str(first)]) == 2
    assert "holds a validation already" in capsys.readouterr().err
    assert (first / "validation.json").read_bytes() == kept
    titles = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, *a, **k: titles.append(fig.get_suptitle()))
    second = tmp_path / "second"
    assert main(["validate", str(solved), "--rollouts", "200", "--noise-scale", "1.1", "--out", str(second)]) == 0
    assert (second / "validation.json").is_file() and (first / "validation.json").read_bytes() == kept
    titles = [" ".join(t.split()) for t in titles]  # as written: save_figure wraps a title wider than the figure
    assert titles == ["study replayed on slider.xml: 200 trials per α, motor noise × 1.1"]
    assert main(["validate", str(solved), "--rollouts", "200", "--out", str(second), "--overwrite"]) == 0


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc, where no folder can be made")
def test_a_validation_into_a_folder_that_cannot_be_made_exits_before_any_replay(solved, capsys, monkeypatch):
    """--out where no folder can be made exits 2 saying so in words, before a trial is replayed
    (the replay of 100 000 trials is not lost at the end for want of a folder)."""
    import usooc_mj.validate as validate_module

    replayed = []
    monkeypatch.setattr(validate_module, "replay_chunked", lambda *a, **k: replayed.append(1))
    assert main(["validate", str(solved), "--rollouts", "200", "--out", "/proc/usooc_no_such/v"]) == 2
    assert "cannot create the output folder /proc/usooc_no_such/v" in capsys.readouterr().err
    assert replayed == []
