"""`usooc study reaching` and `usooc study standing_balance`: the studies that are not sweeps over α
run from any folder with the options that apply, and write the records their module commands write.
The solves are replaced by stand-ins here (their science is tested in test_reaching.py and
test_standing_balance.py): what is checked is the command, its options and its records."""

import json

import numpy as np
import pytest

from usooc_mj.cli import main
from usooc_mj.solution import Solution
from usooc_mj.studies import reaching
from usooc_mj.studies import standing_balance as sb


def _plan(converged=True):
    t = np.linspace(0.0, 0.8, 3)
    return Solution(t=t, m=np.zeros((3, 2)), P=np.zeros((3, 2, 2)), D=np.zeros((3, 2, 1)), u=np.zeros((3, 1)),
                    cost=1.0, converged=converged, solver_status="Solve_Succeeded" if converged else "Failed",
                    iterations=1, solve_time_s=0.0, backend="mujoco", state_names=["a", "b"], control_names=["u"])


@pytest.fixture
def fake_reaching(monkeypatch):
    """reaching.run replaced by a stand-in that records what it was asked: (task, rollouts, seed)."""
    calls = []

    def run(task, rollouts, seed, perturbed):
        calls.append((task, rollouts, seed))
        record = {"task": task, "converged": True, "status": "Solve_Succeeded", "iterations": 7, "solve_time_s": 1.5,
                  "J_ff": 0.1, "J_fb": 0.2, "predicted": {"hand_T_sd_mm": [4.0, 4.0], "hand_x_sd_after_obstacle_mm": 4.0},
                  "montecarlo": {"hand_T_sd_mm": [4.1, 3.9], "hand_x_sd_after_obstacle_mm": 4.2},
                  "mean_cocontraction": {"shoulder": 0.01, "elbow": 0.02, "biarticular": 0.0}, "gain_norm": [1.0],
                  "rollouts": rollouts, "seed": seed}
        return record, _plan(), None, None

    monkeypatch.setattr(reaching, "run", run)
    return calls


def _without_versions(path):
    summary = json.loads(path.read_text())
    for record in summary.values():
        record.pop("versions")
    return summary


def test_usooc_study_reaching_runs_from_any_folder_and_writes_the_module_commands_records(
        fake_reaching, tmp_path, monkeypatch, capsys):
    from usooc_mj.studies.reaching.__main__ import main as module_main

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["study", "reaching", "--task", "circle", "--rollouts", "30", "--seed", "4", "--report"]) == 0
    out = elsewhere / "results" / "reaching"  # the default folder, under the working folder
    module_main(["--task", "circle", "--rollouts", "30", "--seed", "4", "--out", str(tmp_path / "module")])
    assert fake_reaching == [("circle", 30, 4), ("circle", 30, 4)]
    assert _without_versions(out / "summary.json") == _without_versions(tmp_path / "module" / "summary.json")
    assert (out / "circle.solution.npz").is_file()
    page = (out / "report.html").read_text()
    assert "circle" in page and "J_fb" in page and "Solve_Succeeded" in page
    assert "report: results/reaching/report.html" in capsys.readouterr().out


def test_options_that_do_not_apply_to_a_program_exit_2_naming_them(fake_reaching, tmp_path, capsys):
    for argv, word in ((["reaching", "--alpha", "0.5"], "--alpha"), (["reaching", "--nodes", "10"], "--nodes"),
                       (["standing_balance", "--task", "circle"], "--task"),
                       (["wrist", "--task", "circle"], "--task is an option of the reaching study")):
        assert main(["study", *argv, "--out", str(tmp_path / "x")]) == 2
        assert word in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and fake_reaching == []


def test_usooc_study_standing_balance_writes_the_module_commands_rows(monkeypatch, tmp_path, capsys):
    asked = []

    def run(**options):
        asked.append((options["rollouts"], options["seed"]))
        return [{"model": "hill", "translation_sd": 0.01, "converged": True, "sway_sd_deg": 0.37, "rollouts": 5}]

    monkeypatch.setattr(sb, "run", run)
    monkeypatch.setattr(sb, "format_row", lambda row: "| row |")
    out = tmp_path / "sb"
    assert main(["study", "standing_balance", "--rollouts", "5", "--seed", "2", "--out", str(out)]) == 0
    sb.main(["--rollouts", "5", "--seed", "2", "--json", str(tmp_path / "module.json")])
    assert asked == [(5, 2), (5, 2)]
    assert json.loads((out / "summary.json").read_text()) == json.loads((tmp_path / "module.json").read_text())


def _cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_the_reaching_table_has_a_header_and_each_task_says_when_it_starts(fake_reaching, tmp_path, capsys):
    """The table on standard output starts with a header whose columns are the rows' (task first,
    then the solve and the hand's sd); on standard error a line as each task starts, [k/n], none with
    --quiet."""
    assert main(["study", "reaching", "--task", "circle", "--task", "bar", "--out", str(tmp_path / "r")]) == 0
    captured = capsys.readouterr()
    table = [line for line in captured.out.splitlines() if line.startswith("|")]
    header, rule, rows = table[0], table[1], table[2:]
    assert [_cells(r)[0] for r in rows] == ["circle", "bar"]
    assert _cells(header)[:3] == ["task", "converged, iterations", "solve s"]
    assert all(len(_cells(r)) == len(_cells(header)) == len(_cells(rule)) for r in rows)
    assert set("".join(_cells(rule))) == {"-"}
    starts = [line for line in captured.err.splitlines() if line.startswith("[")]
    assert [line.split(":")[0] for line in starts] == ["[1/2] circle", "[2/2] bar"]
    assert "about" not in starts[0] and " left)" in starts[1]  # an estimate once a task is done
    assert main(["study", "reaching", "--task", "circle", "--quiet", "--out", str(tmp_path / "q")]) == 0
    captured = capsys.readouterr()
    assert "[1/1]" not in captured.err and _cells(captured.out.splitlines()[0])[0] == "task"


def test_standing_balance_prints_each_step_as_it_goes(monkeypatch, capsys):
    """Two rows of the smallest configuration (one muscle model, two levels, no replay): when the
    second solve starts, the first row is printed and the second step's line, with an estimate of
    the time left, is on standard error; --quiet keeps the rows and drops those lines."""
    seen = []
    real_solve = sb.solve

    def solve(problem, **options):
        seen.append(capsys.readouterr())
        return real_solve(problem, **options)

    monkeypatch.setattr(sb, "solve", solve)
    rows = sb.main(["--models", "hill", "--levels", "0.001,0.0175", "--rollouts", "0"])
    last = capsys.readouterr()
    assert len(rows) == 2 and len(seen) == 2
    assert seen[0].out.splitlines()[0] == sb.TABLE_HEADER.splitlines()[0]
    assert seen[0].err.startswith("[1/2] hill, σ_SS,trans = 0.001 m/s²/√Hz: solving (")
    assert _cells(seen[1].out.strip())[:2] == ["hill", "0.001"]  # the first row, printed before the second solve
    assert seen[1].err.startswith("[2/2] hill, σ_SS,trans = 0.0175 m/s²/√Hz: solving (") and " left)" in seen[1].err
    assert _cells(last.out.strip())[:2] == ["hill", "0.0175"] and last.err == ""
    seen.clear()
    sb.main(["--models", "hill", "--levels", "0.001", "--rollouts", "0", "--quiet"])
    assert seen[0].err == "" and _cells(capsys.readouterr().out.strip())[:2] == ["hill", "0.001"]


def test_usooc_study_quiet_reaches_standing_balance(monkeypatch, tmp_path, capsys):
    given = []
    monkeypatch.setattr(sb, "run", lambda **options: given.append(options["progress"]) or [])
    for quiet in ([], ["--quiet"]):
        assert main(["study", "standing_balance", *quiet, "--out", str(tmp_path / "sb")]) == 0
    assert callable(given[0]) and given[1] is None


def test_render_and_validate_say_what_a_programs_folder_is(fake_reaching, tmp_path, capsys):
    out = tmp_path / "reach"
    assert main(["study", "reaching", "--task", "circle", "--out", str(out)]) == 0
    capsys.readouterr()
    for argv in (["render", str(out), "--alpha", "0"], ["validate", str(out)]):
        assert main(argv) == 2
        assert "not a sweep over α" in capsys.readouterr().err


def test_validate_replays_a_reaching_tasks_saved_plan(monkeypatch, tmp_path, capsys):
    """`usooc validate RESULTS --task circle` replays the task's saved plan (here the arm held at its
    start, the gains zero) on the task's own problem and plant, and writes the sweep's statistics
    under the task's name; the sampled mean of a state the plan does not move stays within its
    standard errors of where it started; bad requests exit 2 and write nothing."""
    import matplotlib.figure

    problem = reaching.problem("circle")
    K, nx = len(problem.t), problem.dynamics.nx
    nu = problem.dynamics.nu
    plan = Solution(t=problem.t, m=np.tile(problem.m0, (K, 1)), P=np.tile(problem.P0, (K, 1, 1)),
                    D=np.zeros((K, nx, 1)), u=np.tile(problem.m0[-nu:], (K, 1)), cost=1.0, converged=True,
                    solver_status="Solve_Succeeded", iterations=1, solve_time_s=0.0, backend="mujoco",
                    state_names=list(problem.dynamics.state_names), control_names=list(problem.dynamics.control_names),
                    K=np.zeros((K, nu, 4)))
    record = {"task": "circle", "converged": True, "status": "Solve_Succeeded", "iterations": 1, "solve_time_s": 0.0,
              "J_ff": 0.0, "J_fb": 0.0, "inputs": {"model": str(problem.dynamics.system.model_path)},
              "predicted": {"hand_T_sd_mm": [4.0, 4.0], "hand_x_sd_after_obstacle_mm": 4.0},
              "mean_cocontraction": {"shoulder": 0.0, "elbow": 0.0, "biarticular": 0.0}, "gain_norm": [0.0]}
    monkeypatch.setattr(reaching, "run", lambda *a: (record, plan, None, None))
    out = tmp_path / "reach"
    assert main(["study", "reaching", "--task", "circle", "--out", str(out)]) == 0
    titles = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, *a, **k: titles.append(fig.get_suptitle()))
    assert main(["validate", str(out), "--task", "circle", "--rollouts", "64", "--out", str(tmp_path / "v")]) == 0
    entry = json.loads((tmp_path / "v" / "validation.json").read_text())["alphas"]["circle"]
    assert entry["n"] == 64 and entry["alpha"] == 0.0 and entry["title"] == "circle (α = 0)"
    titles = [" ".join(t.split()) for t in titles]  # as written: save_figure wraps a title wider than the figure
    assert titles == ["reaching replayed on arm.xml: 64 trials per α, motor noise × 1"]
    printed = capsys.readouterr().out
    assert "circle (α = 0)" in printed and "circle: 64 of 64 trials (100 %)" in printed  # the replay's progress
    first = entry["states"]["act_shoulder_flexor"]  # at t = 0 every trial starts from the plan's mean ± sd
    assert abs(first["sampled_mean"][0] - first["predicted_mean"][0]) <= 4 * first["se_mean"][0] + 1e-12
    for argv, word in ((["--task", "bar"], "no task 'bar'"), (["--task", "circle", "--alpha", "0"], "give no --alpha"),
                       (["--task", "circle"], "holds a validation already")):
        assert main(["validate", str(out), *argv, "--rollouts", "8", "--out", str(tmp_path / "v")]) == 2
        assert word in capsys.readouterr().err


def test_a_study_and_a_program_cannot_share_a_name():
    """`usooc study NAME` names one of either: a sweep registered under a program's name, or a
    program under a sweep's, is refused, whichever comes second."""
    import dataclasses

    from usooc_mj import registry, studies

    studies.get("wrist")  # the shipped studies and programs registered
    sweep_named_like_a_program = dataclasses.replace(registry.registered()["wrist"], name="standing_balance")
    with pytest.raises(ValueError, match="two studies are named 'standing_balance'"):
        registry.register(sweep_named_like_a_program)
    program_named_like_a_sweep = dataclasses.replace(registry.programs()["standing_balance"], name="wrist")
    with pytest.raises(ValueError, match="two studies are named 'wrist'"):
        registry.register_program(program_named_like_a_sweep)
    assert "standing_balance" not in registry.registered() and "wrist" not in registry.programs()
