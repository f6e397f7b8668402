"""`usooc study`: outputs, resumption, and clear errors for bad input (reduced configurations)."""

import json
from pathlib import Path

import numpy as np
import pytest

from usooc_mj.cli import main
from usooc_mj.results import StudyResults
from usooc_mj.solution import Solution

FAST = ["--nodes", "25", "--rollouts", "100"]


def run(capsys, *args):
    code = main(["study", "wrist", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_study_writes_summary_trajectories_and_figure(tmp_path, capsys):
    out = tmp_path / "wrist"
    code, stdout, _ = run(capsys, "--alpha", "0,0.5", "--seed", "4", "--out", str(out), *FAST)
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["seed"] == 4 and summary["inputs"]["rollouts"] == 100
    assert set(summary["versions"]) >= {"mujoco", "casadi", "numpy", "usooc_mj"}
    for rec in summary["records"]:
        assert rec["converged"] is True and rec["solver_status"] == "Solve_Succeeded"
        for key in ("cost", "iterations", "solve_time_s", "mean_stiffness", "mean_cocontraction"):
            assert np.isfinite(rec[key])
        assert set(rec["predicted"]) == {"theta_T_mean", "theta_T_sd"}
        assert set(rec["montecarlo"]) == {"n", "theta_T_mean", "theta_T_sd", "success_rate", "trials_beyond_joint_limits"}
        assert rec["montecarlo"]["n"] == 100
    results = StudyResults(out)
    sol, mc = results.solution(0.5), results.montecarlo(0.5)
    assert sol.m.shape == (26, 4) and mc.qpos.shape == (100, 26, 1)
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = stdout.splitlines()
    assert lines[0].startswith("[1/2] α = 0.0000: solving")  # progress first, then the table
    assert any(line.split()[:2] == ["0.500", "True"] for line in lines)
    # the success column is explained with the numbers of the wrist's target window (θ_T ± its halfwidth)
    from usooc_mj.studies.wrist import TARGET_HALFWIDTH, THETA_T

    assert f"success: the share of trials whose theta at T lies within the study's target window, " \
           f"{THETA_T:.4g} ± {TARGET_HALFWIDTH:.4g}." in stdout


def test_rerun_reuses_finished_alphas(tmp_path, capsys):
    out = tmp_path / "wrist"
    assert run(capsys, "--alpha", "0,1", "--out", str(out), *FAST)[0] == 0
    stamp = (out / "alpha_0.0000.solution.npz").stat().st_mtime_ns
    # a reused α's measures are recomputed from its saved solution, not copied from its record
    record = out / "alpha_1.0000.json"
    measured = json.loads(record.read_text())
    record.write_text(json.dumps(measured | {"mean_stiffness": -1.0}))
    code, stdout, _ = run(capsys, "--alpha", "0,0.5,1", "--out", str(out), *FAST)
    assert code == 0
    assert stdout.count("already done") == 2
    assert (out / "alpha_0.0000.solution.npz").stat().st_mtime_ns == stamp
    assert json.loads(record.read_text())["mean_stiffness"] == pytest.approx(measured["mean_stiffness"], rel=1e-12)
    assert [r["alpha"] for r in StudyResults(out).records] == [0.0, 0.5, 1.0]
    # other inputs (here the seed) mean other results: nothing is reused
    _, stdout, _ = run(capsys, "--alpha", "0", "--seed", "9", "--out", str(out), *FAST)
    assert "already done" not in stdout


def test_warm_start_flag_overrides_the_study_and_is_part_of_the_inputs(tmp_path, capsys, monkeypatch):
    """The wrist solves each α cold; --warm-start hands each solve the previous α's solution, is
    recorded, and results solved otherwise are not reused for it."""
    from usooc_mj import solve_alpha, solver

    starts = []

    def spy(problem, warm_start=None, **kwargs):
        starts.append(warm_start)
        return solver.solve(problem, warm_start=warm_start, **kwargs)

    monkeypatch.setitem(solve_alpha.TRANSCRIPTIONS, "usooc", spy)
    out = tmp_path / "wrist"
    assert run(capsys, "--alpha", "0,1", "--out", str(out), *FAST)[0] == 0
    assert starts == [None, None]
    starts.clear()
    code, stdout, _ = run(capsys, "--alpha", "0,1", "--warm-start", "--out", str(out), *FAST)
    assert code == 0 and "already done" not in stdout
    assert starts[0] is None  # α = 1 starts from the α = 0 solution this run saved
    np.testing.assert_array_equal(starts[1].u, Solution.load(out / "alpha_0.0000.solution.npz").u)
    assert json.loads((out / "alpha_1.0000.json").read_text())["inputs"]["warm_start"] is True


def test_failed_solve_is_recorded_as_failed_and_retried(tmp_path, capsys):
    out = tmp_path / "wrist"
    code, _, err = run(capsys, "--alpha", "0.5", "--max-iter", "2", "--out", str(out), *FAST)
    assert code == 1 and "did not converge" in err
    rec = json.loads((out / "summary.json").read_text())["records"][0]
    assert rec["converged"] is False and rec["solver_status"] == "Maximum_Iterations_Exceeded"
    assert "montecarlo" not in rec["files"] and not (out / "alpha_0.5000.montecarlo.npz").exists()
    code, stdout, _ = run(capsys, "--alpha", "0.5", "--out", str(out), *FAST)  # max-iter back to default
    assert code == 0 and "already done" not in stdout


def test_an_unknown_study_lists_every_shipped_study_and_program_and_the_nearest(capsys):
    from usooc_mj import registry

    assert main(["study", "wirst"]) == 2
    err = capsys.readouterr().err
    assert "no study named 'wirst' (did you mean 'wrist'?)" in err
    for name in ["reaching", "standing_balance", *registry.registered(), *registry.programs()]:
        assert name in err, name


def test_a_grid_the_timestep_does_not_divide_fails_before_the_solve(tmp_path, capsys):
    """T = 0.5 s in 15 intervals of 33.3 ms is not a whole number of 0.5 ms MuJoCo steps: the replay
    could not follow the commands, and the sweep says so before solving or writing anything."""
    code, _, err = run(capsys, "--alpha", "0.5", "--nodes", "15", "--out", str(tmp_path / "x"))
    assert code == 2 and "nodes = 15: the grid step 0.5/15" in err and "not a whole number" in err
    assert not (tmp_path / "x").exists()
    # it names the nearest counts that work: 0.5 s is 1000 steps of 0.5 ms, whose divisors nearest 15 are 10 and 20
    fits = [n for n in range(1, 40) if abs(0.5 / n / 0.0005 - round(0.5 / n / 0.0005)) < 1e-9]
    below, above = max(n for n in fits if n < 15), min(n for n in fits if n > 15)
    assert f"the nearest nodes that fit are {below} and {above}" in err and (below, above) == (10, 20)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc, where no folder can be made")
def test_an_output_folder_that_cannot_be_made_says_so_in_words(tmp_path, capsys):
    """Even for root, who passes os.access, /proc takes no new folder: the message says so, with no
    errno, before anything is solved; a file in the way says that."""
    code, _, err = run(capsys, "--alpha", "0.5", "--out", "/proc/usooc_no_such/x", *FAST)
    assert code == 2 and "cannot create the output folder /proc/usooc_no_such/x: /proc does not take new folders" in err
    assert "Errno" not in err and "Traceback" not in err
    (tmp_path / "file").write_text("")
    code, _, err = run(capsys, "--alpha", "0.5", "--out", str(tmp_path / "file" / "x"), *FAST)
    assert code == 2 and "is not a writable folder" in err and "Errno" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.parametrize("alpha", ["1.5", "-0.2", "nan"])
def test_alpha_outside_unit_interval(tmp_path, capsys, alpha):
    code, _, err = run(capsys, "--alpha", alpha, "--out", str(tmp_path / "x"), *FAST)
    assert code == 2 and "α must be finite numbers in [0, 1]" in err
    assert not (tmp_path / "x").exists()


BAD_INPUTS = {  # issue 14 §4: each refused with exit 2 before anything is solved or written
    "negative rollouts": (["--rollouts", "-5"], "rollouts must be an integer ≥ 2"),
    "one rollout": (["--rollouts", "1"], "rollouts must be an integer ≥ 2"),
    "empty alpha list": (["--alpha", ""], "no α to sweep"),
    "repeated alpha": (["--alpha", "0.5,0.5"], "repeat [0.5]"),
    "no intervals": (["--nodes", "0"], "nodes must be an integer ≥ 1"),
    "no iterations": (["--max-iter", "0"], "max_iter must be an integer ≥ 1"),
    "negative seed": (["--seed", "-1"], "seed must be an integer ≥ 0"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_inputs_exit_2_and_write_nothing(tmp_path, capsys, case):
    args, message = BAD_INPUTS[case]
    out = tmp_path / "x"
    code, stdout, err = run(capsys, *args, "--out", str(out))
    assert code == 2 and message in err, err
    assert not out.exists() and "solving" not in stdout


@pytest.mark.parametrize("where", ["a file", "below a file"])
def test_an_output_folder_that_cannot_be_written_is_refused_first(tmp_path, capsys, where):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    out = blocker if where == "a file" else blocker / "results"
    code, stdout, err = run(capsys, "--alpha", "0.5", "--out", str(out), *FAST)
    assert code == 2 and "output folder" in err and "solving" not in stdout
    assert blocker.read_text() == "not a folder"


def test_missing_model_file(tmp_path, capsys):
    code, _, err = run(capsys, "--model", str(tmp_path / "nope.xml"), "--out", str(tmp_path / "x"), *FAST)
    assert code == 2 and "MJCF file not found" in err and "nope.xml" in err


def test_missing_element_name(wrist_xml, tmp_path, capsys):
    wrist_xml.write_text(wrist_xml.read_text().replace('name="wrist" type="hinge"', 'name="carpus" type="hinge"')
                         .replace('joint="wrist"', 'joint="carpus"'))
    code, _, err = run(capsys, "--model", str(wrist_xml), "--out", str(tmp_path / "x"), *FAST)
    assert code == 2 and "no joint named 'wrist'" in err and "carpus" in err


def test_unsupported_state_layout(wrist_xml, tmp_path, capsys):
    wrist_xml.write_text(wrist_xml.read_text().replace(
        "</worldbody>", '<body name="ball" pos="0 0 0.3"><freejoint/><inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/></body></worldbody>'))
    code, _, err = run(capsys, "--model", str(wrist_xml), "--out", str(tmp_path / "x"), *FAST)
    assert code == 2 and "mjJNT_FREE" in err and "hinge and slide joints only" in err


def test_edited_model_is_used(wrist_xml, tmp_path, capsys):
    """Doubling ks in the MJCF doubles the stiffness per unit activation that the summary reports."""
    wrist_xml.write_text(wrist_xml.read_text().replace('gainprm="15 -15 -1.5"', 'gainprm="15 -30 -1.5"'))
    out = tmp_path / "edited"
    assert run(capsys, "--alpha", "0.5", "--model", str(wrist_xml), "--out", str(out), *FAST)[0] == 0
    results = StudyResults(out)
    assert results.model_path == wrist_xml
    rec, sol = results.record(0.5), results.solution(0.5)
    activation = np.trapezoid(sol.m[:, 2] + sol.m[:, 3], sol.t) / sol.t[-1]
    assert rec["mean_stiffness"] == pytest.approx(30 * activation, rel=1e-6)


def test_symbolic_backend_refuses_an_edited_model(wrist_xml, tmp_path, capsys):
    code, _, err = run(capsys, "--backend", "symbolic", "--model", str(wrist_xml), "--out", str(tmp_path / "x"), *FAST)
    assert code == 2 and "--backend mujoco" in err  # the CLI option, not Python syntax (issue 14 §4)


def test_compare_prints_the_exact_agreement_of_the_toy_sweeps(tmp_path, capsys):
    """`usooc compare` on the toy solved both ways: Problem 1 is exact there (bilinear drift, issue 3
    §4), so the printed relative cost difference is at solver tolerance, and the printed costs are
    the two sweeps' own."""
    for transcription in ("usooc", "ensemble"):
        assert main(["study", "toy", "--alpha", "0.3", "--rollouts", "100", "--transcription", transcription,
                     "--out", str(tmp_path / transcription)]) == 0
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "usooc"), str(tmp_path / "ensemble"), "--names", "usooc,ensemble",
                 "--measure", "mean_k"]) == 0
    header, _, row = capsys.readouterr().out.splitlines()
    assert "usooc cost" in header and "ensemble cost" in header
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[0]) == 0.3
    for cell, name in zip(cells[1:3], ("usooc", "ensemble")):
        assert float(cell) == pytest.approx(StudyResults(tmp_path / name).record(0.3)["cost"], rel=1e-5)
    assert abs(float(cells[3])) < 1e-6
    k_usooc, k_ensemble = (float(c) for c in cells[4:6])
    assert k_usooc == pytest.approx(k_ensemble, rel=1e-3) and k_usooc > 0  # the toy's mean k at α = 0.3


def test_compare_names_the_measures_a_sweep_records(tmp_path, capsys):
    out = tmp_path / "wrist"
    assert run(capsys, "--alpha", "0", "--out", str(out), *FAST)[0] == 0
    assert main(["compare", str(out), str(out), "--measure", "mean_stifness"]) == 2
    captured = capsys.readouterr()
    assert "no measure ['mean_stifness']" in captured.err and "'mean_stiffness'" in captured.err
    assert captured.out == ""


def test_compare_needs_two_names(tmp_path, capsys):
    code = main(["compare", str(tmp_path), str(tmp_path), "--names", "only"])
    assert code == 2 and "two comma-separated names" in capsys.readouterr().err


def test_compare_takes_the_alphas_both_sweeps_solved(tmp_path, capsys):
    """A sweep over a subset of the other's α (arm_feedback's against the arm's) compares on those;
    sweeps with no α in common are refused with both lists named."""
    one, two = tmp_path / "one", tmp_path / "two"
    assert run(capsys, "--alpha", "0,0.5", "--out", str(one), *FAST)[0] == 0
    assert run(capsys, "--alpha", "0.5", "--out", str(two), *FAST)[0] == 0
    capsys.readouterr()
    assert main(["compare", str(one), str(two)]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| 0.")]
    assert len(rows) == 1 and rows[0].startswith("| 0.5000 ")
    three = tmp_path / "three"
    assert run(capsys, "--alpha", "1", "--out", str(three), *FAST)[0] == 0
    capsys.readouterr()
    assert main(["compare", str(one), str(three)]) == 2
    assert "share no α" in capsys.readouterr().err
