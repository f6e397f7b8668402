"""Study files (issue 13): the README's slider example as written, reuse only of unchanged
problems, bad files refused before solving, `module.py:NAME`, and `usooc check` on every model."""

import json
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj.cli import main
from usooc_mj.resolve import resolve
from usooc_mj.studyfile import StudyFileError, read
from usooc_mj.sweep import run

# The example of issue 13, word for word (its model file beside it).
SLIDER_TOML = textwrap.dedent('''\
    # slider.toml
    model = "slider.xml"        # relative to this file
    duration = 0.5              # s
    nodes = 50
    alphas = [0.2, 0.5]
    rollouts = 4000
    seed = 0

    [initial]                   # mean initial state; unnamed entries are 0 (activations: their minimum)
    qpos = { slide = 0.0 }
    act = { push = 0.1, pull = 0.1 }
    sd = 1e-3                   # initial standard deviation of every state (P0 = sd² I)

    [target]                    # terminal constraints on the mean
    qpos = { slide = 0.05 }
    qvel = { slide = 0.0 }

    [disturbance]               # ξ ~ Bernoulli(α) scales this action
    joint_force = { joint = "slide", amplitude = 1.0, onset = 0.2 }   # a step at t = 0.2 s

    [noise]
    act_additive = 0.2          # σa on every activation

    [cost]                      # expected cost: effort + weighted terminal variances (and means)
    effort = 1.0
    terminal = { qpos = { slide = 100.0 } }
    ''')


# ... and its MJCF, word for word (mjmodels/slider.xml is this model with a camera, a light, a floor
# and a site for videos added).
SLIDER_XML = textwrap.dedent('''\
    <mujoco model="slider">
      <option timestep="0.001" integrator="Euler" gravity="0 0 0"/>
      <worldbody><body name="cart">
        <joint name="slide" type="slide" axis="1 0 0" stiffness="20" damping="2"/>
        <geom type="box" size="0.05 0.05 0.05" mass="0.5"/></body></worldbody>
      <tendon><fixed name="t_push"><joint joint="slide" coef="1"/></fixed>
              <fixed name="t_pull"><joint joint="slide" coef="-1"/></fixed></tendon>
      <actuator>
        <general name="push" tendon="t_push" ctrlrange="0 1" dyntype="filter" dynprm="0.05" gainprm="10"/>
        <general name="pull" tendon="t_pull" ctrlrange="0 1" dyntype="filter" dynprm="0.05" gainprm="10"/>
      </actuator>
    </mujoco>
    ''')


@pytest.fixture
def slider(tmp_path):
    """The example's two files in a fresh folder; returns the study file's path."""
    (tmp_path / "slider.xml").write_text(SLIDER_XML)
    path = tmp_path / "slider.toml"
    path.write_text(SLIDER_TOML)
    return path


def test_the_shipped_example_is_the_issue_example():
    shipped = (Path(__file__).parents[1] / "studies" / "slider.toml").read_text().splitlines()
    example = SLIDER_TOML.splitlines()
    assert len(shipped) == len(example)
    differ = [(a, b) for a, b in zip(shipped, example) if a != b]
    assert [b for _, b in differ] == ["# slider.toml", 'model = "slider.xml"        # relative to this file']


def test_slider_example_as_written_matches_monte_carlo(slider, capsys):
    """The slider is linear with state-independent noise: Problem 1's moments are exact, so the
    predicted sd of the slide at T must match 4000 trials to sampling error (the sd of a sample sd
    is about sd/√(2n) = 1.1 % here; the issue's bar is 5 %)."""
    out = slider.parent / "out"
    assert main(["study", str(slider), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [r["alpha"] for r in summary["records"]] == [0.2, 0.5]
    assert summary["inputs"]["seed"] == 0 and summary["inputs"]["rollouts"] == 4000
    for r in summary["records"]:
        assert r["converged"] and r["montecarlo"]["n"] == 4000
        assert r["predicted"]["slide_T_mean"] == pytest.approx(0.05, abs=1e-8)  # the target, a constraint
        assert r["montecarlo"]["slide_T_sd"] == pytest.approx(r["predicted"]["slide_T_sd"], rel=0.05)
        assert "mean_cocontraction" not in r  # no antagonist pairs named: no co-contraction, no crash
    assert (out / "figure.png").is_file()


def _quiet_run(study, out, **options):
    messages = []
    records = run(study, out, rollouts=50, progress=messages.append, **options)
    return records, sum("solving" in m for m in messages)


CHANGES = {  # one value of the example changed at a time, each defining another problem or replay
    "duration": ("duration = 0.5", "duration = 0.6"),
    "nodes": ("nodes = 50", "nodes = 25"),
    "initial qpos": ("qpos = { slide = 0.0 }", "qpos = { slide = 0.01 }"),
    "initial act": ("act = { push = 0.1, pull = 0.1 }", "act = { push = 0.1, pull = 0.2 }"),
    "initial sd": ("sd = 1e-3", "sd = 2e-3"),
    "target": ("qpos = { slide = 0.05 }", "qpos = { slide = 0.04 }"),
    "amplitude": ("amplitude = 1.0", "amplitude = 1.5"),
    "onset": ("onset = 0.2", "onset = 0.3"),
    "profile": ("onset = 0.2 }", "onset = 0.2, profile = \"ramp\", rise = 0.1 }"),
    "noise": ("act_additive = 0.2", "act_additive = 0.3"),
    "effort": ("effort = 1.0", "effort = 2.0"),
    "terminal weight": ("slide = 100.0", "slide = 50.0"),
    "seed": ("seed = 0", "seed = 1"),
}


@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
def test_changed_values_resolve_and_an_unchanged_rerun_reuses(slider):
    out = slider.parent / "out"
    text = SLIDER_TOML.replace("alphas = [0.2, 0.5]", "alphas = [0.5]")
    slider.write_text(text)
    first, solved = _quiet_run(read(slider).study(), out, seed=read(slider).seed)
    assert solved == 1
    again, solved = _quiet_run(read(slider).study(), out, seed=read(slider).seed)
    assert solved == 0 and again[0]["cost"] == first[0]["cost"]
    for name, (old, new) in CHANGES.items():
        assert old in text, name
        slider.write_text(text.replace(old, new, 1))
        spec = read(slider)
        _, solved = _quiet_run(spec.study(), out, seed=spec.seed)
        assert solved == 1, f"changing the {name} reused the old answer"
        slider.write_text(text)
        spec = read(slider)
        _, solved = _quiet_run(spec.study(), out, seed=spec.seed)  # back to the first problem: solved anew
        assert solved == 1, name


BAD = {  # a change of the example → a word the message must contain (the key it names)
    "unknown key": (("seed = 0", "seed = 0\nsead = 1"), "sead: unknown key; did you mean 'seed'?"),
    "unknown key in a table": (("effort = 1.0", "effort = 1.0\nefort = 2.0"), "cost.efort: unknown key; did you mean 'effort'?"),
    "misspelt required key": (("duration = 0.5", "duraton = 0.5"),
                              "duration: missing (required); 'duraton' is not a key of a study file: did you mean 'duration'?"),
    "misspelt action": (("joint_force = {", "joint_forc = {"), "'disturbance.joint_forc' is not a key of a study file: "
                                                              "did you mean 'joint_force'?"),
    "misspelt solver key": (("terminal = { qpos = { slide = 100.0 } }", "terminal = { qpos = { slide = 100.0 } }"
                             "\n[solver]\nmax_iters = 5"), "solver.max_iters: unknown key; did you mean 'max_iter'?"),
    "not a number": (("duration = 0.5", "duration = nan"), "duration: must be a finite number > 0, got nan"),
    "infinite noise": (("act_additive = 0.2", "act_additive = inf"), "noise.act_additive: must be a finite number ≥ 0, got inf"),
    "joint missing from the model": (("qpos = { slide = 0.05 }", "qpos = { slider = 0.05 }"), "target.qpos.slider"),
    "actuator missing from the model": (("act = { push = 0.1, pull = 0.1 }", "act = { push = 0.1, pul = 0.1 }"),
                                        "initial.act.pul"),
    "disturbance joint missing": (('joint = "slide"', 'joint = "hinge"'),
                                  "disturbance.joint_force.joint: the model has no joint named 'hinge'; its joints are"),
    "output site missing": (("effort = 1.0", 'effort = 1.0\noutput = [{ site = "hand", axes = ["x"], weight = 1.0 }]'),
                            "cost.output[0].site: the model has no site named 'hand'"),
    "wrong type": (("nodes = 50", 'nodes = "50"'), "nodes"),
    "α out of range": (("alphas = [0.2, 0.5]", "alphas = [0.2, 1.5]"), "alphas"),
    "duplicate α": (("alphas = [0.2, 0.5]", "alphas = [0.5, 0.5]"), "alphas"),
    "negative noise": (("act_additive = 0.2", "act_additive = -0.2"), "noise.act_additive"),
    "missing required key": (("duration = 0.5              # s\n", ""), "duration"),
    "unknown profile": (("onset = 0.2 }", 'onset = 0.2, profile = "square" }'), "disturbance.joint_force.profile"),
    "onset after the end": (("onset = 0.2", "onset = 0.9"), "disturbance.joint_force.onset"),
    "wrong shape": (("seed = 0", 'seed = 0\nantagonists = [["push"]]'), "antagonists"),
    "model file missing": (('model = "slider.xml"', 'model = "nothere.xml"'), "nothere.xml"),
    "not TOML": (("nodes = 50", "nodes = = 50"), "TOML"),
    "unknown fallback option": (("terminal = { qpos = { slide = 100.0 } }", 'terminal = { qpos = { slide = 100.0 } }'
                                 '\n[solver]\nfallback = [{ hesian = "lbfgs" }]'), "solver.fallback"),
    "noise steps not increasing": (("terminal = { qpos = { slide = 100.0 } }", 'terminal = { qpos = { slide = 100.0 } }'
                                    '\n[solver]\nnoise_steps = [0.5, 0.2]'), "solver.noise_steps"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_study_files_exit_2_naming_the_key_before_solving(slider, capsys, case):
    (old, new), word = BAD[case]
    assert old in SLIDER_TOML
    slider.write_text(SLIDER_TOML.replace(old, new, 1))
    out = slider.parent / "out"
    assert main(["study", str(slider), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert word in err and str(slider) in err, err
    assert "inf]" not in err and "[-inf" not in err  # bounds in words ("≥ 0"), not as an interval to infinity
    assert not out.exists()  # nothing solved, nothing written


def test_nodes_the_timestep_does_not_divide_exit_2_naming_the_nearest_that_do(slider, capsys):
    """The slider's 0.5 s are 500 steps of 1 ms: 37 intervals are not whole steps; 25 and 50 are
    the divisors of 500 nearest to 37 (counted here), and the message names them."""
    slider.write_text(SLIDER_TOML.replace("nodes = 50", "nodes = 37", 1))
    out = slider.parent / "out"
    assert main(["study", str(slider), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    divisors = [n for n in range(1, 501) if 500 % n == 0]
    nearest = (max(n for n in divisors if n < 37), min(n for n in divisors if n > 37))
    assert "nodes = 37" in err and f"the nearest nodes that fit are {nearest[0]} and {nearest[1]}" in err
    assert f"{slider}: nodes = 37" in err  # the file it is in
    assert not out.exists()


def test_read_refuses_a_file_that_is_not_there(tmp_path):
    with pytest.raises(StudyFileError, match="not found"):
        read(tmp_path / "missing.toml")


def test_a_study_from_a_users_module(slider, tmp_path):
    module = tmp_path / "my_study.py"
    module.write_text("from pathlib import Path\nfrom usooc_mj.studyfile import load\n"
                      "SLIDER = load(Path(__file__).parent / 'slider.toml')\n")
    study = resolve(f"{module}:SLIDER")
    assert study.name == "slider" and study.alphas == (0.2, 0.5)
    with pytest.raises(ValueError, match="no Study named 'OTHER'.*SLIDER"):
        resolve(f"{module}:OTHER")
    with pytest.raises(ValueError, match="no study named 'nosuch'"):
        resolve("nosuch")


def _names_in_model(path):
    """Joint and actuator names read with MuJoCo alone (the check's own code is not the reference)."""
    m = mujoco.MjModel.from_xml_path(str(path))
    joints = [m.joint(j).name for j in range(m.njnt)]
    return joints, [m.actuator(i).name for i in range(m.nu)], [m.actuator(i).name for i in range(m.nu)
                                                                if m.actuator_actnum[i] > 0]


@pytest.mark.parametrize("name", sorted(p.stem for p in mjmodels.path("wrist").parent.glob("*.xml")))
def test_check_lists_every_state_and_control_of_every_shipped_model(name, capsys):
    path = mjmodels.path(name)
    assert main(["check", str(path)]) == 0
    text = capsys.readouterr().out
    joints, actuators, with_act = _names_in_model(path)
    states = joints + [f"{j}_dot" for j in joints] + [f"act_{a}" for a in with_act]
    for i, state in enumerate(states):
        assert f"x[{i}] {state}\n" in text
    for i, actuator in enumerate(actuators):
        assert f"u[{i}] {actuator}:" in text
    assert "usable by usooc_mj: yes" in text


def test_check_warns_of_the_muscle_clamp_and_a_grid_the_timestep_does_not_divide(capsys):
    assert main(["check", str(mjmodels.path("tendon_arm")), "--duration", "0.5", "--nodes", "33"]) == 0
    text = capsys.readouterr().out
    assert "clamps a muscle's ctrl" in text and "whole number" in text
    assert main(["check", str(mjmodels.path("tendon_arm")), "--duration", "0.5", "--nodes", "50"]) == 0
    assert "whole number" not in capsys.readouterr().out


def test_check_warns_of_a_replay_timestep_near_the_activation_time_constants(capsys):
    """MuJoCo's muscle activates with 0.5 τ_act = 5 ms at rest (mju_muscleDynamics): a 2 ms Euler
    step is 0.4 of it, a 0.5 ms step 0.1."""
    assert main(["check", str(mjmodels.path("six_muscle_arm"))]) == 0
    text = capsys.readouterr().out
    assert "warning: timestep 0.002 s" in text
    # the floor with each arm capsule; the capsules with each other are child and parent, which MuJoCo filters
    assert "contacts: 2 pairs" in text
    assert main(["check", str(mjmodels.path("tendon_arm"))]) == 0
    assert "warning: timestep" not in capsys.readouterr().out


def test_check_exits_2_on_an_unusable_model(tmp_path, capsys):
    path = tmp_path / "free.xml"
    path.write_text('<mujoco><worldbody><body><freejoint name="f"/><geom size="0.1"/></body></worldbody>'
                    '<actuator><motor name="m" joint="f" gear="1 0 0 0 0 0"/></actuator></mujoco>')
    assert main(["check", str(path)]) == 2
    assert "hinge and slide joints only" in capsys.readouterr().out
    assert main(["check", str(tmp_path / "none.xml")]) == 2


def test_the_problem_carries_the_files_numbers_at_their_state_indices(slider):
    """The Problem carries the file's numbers at their state indices (qpos, qvel, act order)."""
    problem = read(slider).problem(0.2)
    assert np.allclose(problem.m0, [0.0, 0.0, 0.1, 0.1])
    assert np.allclose(problem.P0, 1e-6 * np.eye(4))
    assert problem.terminal_mean == {0: 0.05, 1: 0.0}
    assert np.allclose(np.diag(problem.cost.Qf), [100, 0, 0, 0]) and np.allclose(problem.cost.r, [0.05, 0, 0, 0])
    assert problem.xi.alpha == 0.2 and problem.T == 0.5 and problem.N == 50


def test_the_readmes_python_study_is_the_study_files_problem(monkeypatch):
    """The Python example of docs/python.md, run as written from the repository root, declares the
    same problem as studies/slider.toml: the two problems' digests (every number and profile) agree."""
    from usooc_mj.fingerprint import problem_fingerprint

    root = Path(__file__).parents[1]
    readme = (root / "docs" / "python.md").read_text()
    code = readme.split("**In Python.**", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(root)
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)
    study = namespace["SLIDER"]
    from_file = read(root / "studies" / "slider.toml")
    for alpha in (0.2, 0.5):
        a, b = study.problem(alpha), from_file.problem(alpha)
        assert problem_fingerprint(a) == problem_fingerprint(b)
        assert a.xi == b.xi


def test_the_shipped_slider_has_the_examples_dynamics():
    """mjmodels/slider.xml adds only what a video needs: its drift equals the example MJCF's."""
    import mujoco as mj

    def drift(model):
        data = mj.MjData(model)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(5):
            data.qpos[:], data.qvel[:], data.act[:], data.ctrl[:] = (rng.normal(size=1), rng.normal(size=1),
                                                                      rng.random(2), rng.random(2))
            mj.mj_forward(model, data)
            out.append(np.concatenate([data.qacc, data.act_dot]))
        return np.array(out)

    shipped = mj.MjModel.from_xml_path(str(mjmodels.path("slider")))
    assert np.array_equal(drift(shipped), drift(mj.MjModel.from_xml_string(SLIDER_XML)))



# The shipped wrist study (Eq. 24, 27-30; studies/wrist) written as a study file: a second
# implementation of its problem, from the file format alone.
WRIST_TOML = textwrap.dedent(f'''\
    model = "{mjmodels.path("wrist")}"
    duration = 0.5
    nodes = 50
    alphas = [0.0, 0.25, 0.5, 0.75, 1.0]

    [initial]
    qpos = {{ wrist = -0.5235987755982988 }}
    act = {{ flexor = 1e-4, extensor = 1e-4 }}
    sd = 0.0031622776601683794           # P0 = 1e-5 I

    [target]
    qpos = {{ wrist = 0.5235987755982988 }}
    qvel = {{ wrist = 0.0 }}

    [rest_point]
    joint = "wrist"
    actuators = ["flexor", "extensor"]
    from = -0.5235987755982988
    to = 0.5235987755982988

    [disturbance]
    joint_force = {{ joint = "wrist", amplitude = 0.75, onset = 0.4, profile = "sigmoid" }}

    [noise]
    act_additive = 2e-4
    ctrl_multiplicative = 2e-2

    [cost]
    effort = 1.0
    terminal = {{ qpos = {{ wrist = 1.0 }}, qvel = {{ wrist = 0.1 }} }}
    ''')

WRIST_FEEDBACK = textwrap.dedent('''
    [feedback]
    states = ["wrist", "wrist_dot"]
    noise = [3.046174197867086e-06, 1.2184696791468344e-05]   # (0.1°)², (0.2°)² rad²·s
    ''')


@pytest.mark.parametrize("study_name, extra", [("wrist", ""), ("wrist_feedback", WRIST_FEEDBACK)])
def test_the_wrist_as_a_study_file_is_the_shipped_wrists_problem(tmp_path, study_name, extra):
    """A moving rest point, the paper's triggered sigmoid and (for wrist_feedback) proprioceptive
    feedback, written in the format: the problems' digests equal the shipped studies' at each α."""
    from usooc_mj.fingerprint import problem_fingerprint
    from usooc_mj.studies import get

    path = tmp_path / "wrist.toml"
    path.write_text(WRIST_TOML + extra)
    spec, shipped = read(path), get(study_name)
    for alpha in (0.0, 0.5):
        ours, theirs = spec.problem(alpha), shipped.problem(alpha, "mujoco", None, shipped.nodes, False)
        assert problem_fingerprint(ours) == problem_fingerprint(theirs)


@pytest.mark.parametrize("addition, word", [
    ('\n[feedback]\nstates = ["elbow"]\n', "feedback.states"),
    ('\n[feedback]\nstates = ["wrist"]\nnoise = [1.0, 2.0]\n', "feedback.noise"),
    ('\n[[constraint]]\nstate = "wrist"\ngamma = 2.0\n', "constraint[0].upper"),
    ('\n[[constraint]]\nstate = "wrist"\ncontrol = "flexor"\nupper = 1.0\ngamma = 2.0\n', "constraint[0]"),
    ('\n[rest_point]\njoint = "wrist"\nactuators = ["flexor", "nosuch"]\nfrom = 0\nto = 1\n', "nosuch"),
])
def test_bad_feedback_constraints_and_rest_points_name_their_key(tmp_path, addition, word):
    path = tmp_path / "wrist.toml"
    path.write_text(WRIST_TOML.replace("\n[rest_point]", "\n[unused_rest_point]", 0) + addition
                    if "rest_point" not in addition else WRIST_TOML.split("[rest_point]")[0] + addition
                    + "[disturbance]" + WRIST_TOML.split("[disturbance]")[1])
    with pytest.raises(StudyFileError, match=word.replace("[", r"\[").replace("]", r"\]")):
        read(path)


def test_a_chance_constraint_in_a_study_file_holds_at_the_solution(tmp_path):
    """The slider's slide kept 5 mm below where the unconstrained plan's mean + 2 sd reaches over
    [0.25, 0.4] s: the solved plan meets the bound (mean + 2 sd ≤ it) by moving its mean."""
    from usooc_mj.solver import solve

    (tmp_path / "slider.xml").write_text(SLIDER_XML)
    path = tmp_path / "slider.toml"
    path.write_text(SLIDER_TOML)
    free = solve(read(path).problem(0.5))
    window = (free.t >= 0.25 - 1e-9) & (free.t <= 0.4 + 1e-9)
    reach = float(np.max(free.m[window, 0] + 2 * free.sd(0)[window]))
    bound = reach - 0.005
    path.write_text(SLIDER_TOML + f"\n[[constraint]]\nstate = \"slide\"\ngamma = 2.0\nupper = {bound!r}\n"
                    "from = 0.25\nto = 0.4\n")
    held = solve(read(path).problem(0.5))
    assert free.converged and held.converged
    assert np.max(held.m[window, 0] + 2 * held.sd(0)[window]) <= bound + 1e-6
    assert held.cost > free.cost


def test_a_site_target_is_met_by_the_inverse_kinematics_of_the_joints():
    """studies/tendon_reach.toml asks for the hand 20 cm in front of its start: the joint targets
    the file resolves are the posture that mjmodels/tendon_arm.xml documents for that point (its
    "reach_end" keyframe, from the closed-form inverse kinematics of the two links)."""
    import mujoco as mj

    spec = read(Path(__file__).parents[1] / "studies" / "tendon_reach.toml")
    model = mj.MjModel.from_xml_path(str(mjmodels.path("tendon_arm")))
    assert np.allclose([spec.target[0], spec.target[1]], model.key("reach_end").qpos, atol=1e-7)
    assert spec.target[2] == 0.0 and spec.target[3] == 0.0


# A hinge in [0.1, 2.5] rad carrying a site 1 m out (at x = cos q), and a slide in [-0.1, 0.1] m.
LIMITED_XML = textwrap.dedent('''\
    <mujoco><compiler angle="radian"/><option gravity="0 0 0"/>
      <worldbody>
        <body><joint name="hinge" type="hinge" axis="0 0 1" range="0.1 2.5" damping="1"/>
          <geom type="capsule" fromto="0 0 0 1 0 0" size="0.05" mass="1"/><site name="tip" pos="1 0 0"/></body>
        <body pos="0 2 0"><joint name="slide" type="slide" axis="1 0 0" range="-0.1 0.1" damping="1"/>
          <geom type="sphere" size="0.1" mass="1"/></body>
      </worldbody>
      <actuator><motor name="turn" joint="hinge" ctrlrange="-1 1"/><motor name="push" joint="slide" ctrlrange="-1 1"/>
      </actuator>
    </mujoco>
    ''')
LIMITED_TOML = textwrap.dedent('''\
    model = "limited.xml"
    duration = 0.5
    nodes = 10
    alphas = [0.5]
    [initial]
    qpos = { hinge = 1.0, slide = 0.0 }
    [target]
    qpos = { slide = 0.05 }
    site = { tip = { position = [-0.5], axes = ["x"] } }
    [disturbance]
    joint_force = { joint = "hinge", amplitude = 0.1 }
    ''')
OUT_OF_RANGE = {  # a change of the file → the message, naming the key, that `usooc study` must exit 2 with
    "initial": ("hinge = 1.0", "hinge = 2.6", "initial.qpos.hinge: 2.6 rad is outside the joint's range [0.1, 2.5]"),
    "initial default": ("hinge = 1.0, slide = 0.0", "slide = 0.0",
                        "initial.qpos.hinge: missing, and its default 0 rad is outside the joint's range [0.1, 2.5]"),
    "target": ("slide = 0.05", "slide = -0.2", "target.qpos.slide: -0.2 m is outside the joint's range [-0.1, 0.1]"),
    # cos q = −0.95 has its root in (0, π) at arccos(−0.95) = 2.82403 rad, beyond the range
    "site target": ("[-0.5]", "[-0.95]", f"target.site.tip: the inverse kinematics from the initial posture puts "
                                         f"hinge at {np.arccos(-0.95):g} rad, outside the joint's range [0.1, 2.5]"),
}


@pytest.mark.parametrize("case", list(OUT_OF_RANGE))
def test_a_start_or_target_outside_a_joints_range_exits_2_naming_the_key(tmp_path, capsys, case):
    (tmp_path / "limited.xml").write_text(LIMITED_XML)
    file = tmp_path / "limited.toml"
    file.write_text(LIMITED_TOML)
    assert read(file).target[0] == pytest.approx(np.arccos(-0.5), abs=1e-9)  # as written, inside the ranges
    old, new, message = OUT_OF_RANGE[case]
    assert old in LIMITED_TOML
    file.write_text(LIMITED_TOML.replace(old, new, 1))
    out = tmp_path / "out"
    assert main(["study", str(file), "--out", str(out)]) == 2
    assert f"{file}: {message}" in capsys.readouterr().err
    assert not out.exists()


def test_the_solvers_tausmooth_smooths_the_solvers_muscles_and_the_replay_keeps_the_model(tmp_path):
    """[solver] tausmooth = 0.2 (studies/six_muscle_reach.toml with that line added, as the file had it
    before its muscles were pulsed): the problem's drift ȧ is MuJoCo's muscle activation with dynprm
    (0.01, 0.04, 0.2), compared with mju_muscleDynamics (an independent path); the replay's model
    keeps the file's tausmooth 0, whose ȧ is the switched one."""
    text = (Path(__file__).parents[1] / "studies" / "six_muscle_reach.toml").read_text()
    file = tmp_path / "reach.toml"
    file.write_text(text.replace('"../mjmodels/six_muscle_arm.xml"', f'"{mjmodels.path("six_muscle_arm")}"')
                    + "\n[solver]\ntausmooth = 0.2\n")
    spec = read(file)
    assert spec.tausmooth == 0.2
    solver_system, replay_system = spec.problem(0.5).dynamics.system, spec.plant().system
    n = replay_system.nu
    x = np.concatenate([spec.m0[:4], np.full(n, 0.3)])[None]
    u = np.full((1, n), 0.33)  # inside the blend |u − a| < 0.1, activating
    for system, tausmooth in ((solver_system, 0.2), (replay_system, 0.0)):
        f, _ = system.evaluate(np.zeros(1), x, u, np.zeros((1, system.nxi)))
        expected = mujoco.mju_muscleDynamics(0.33, 0.3, np.array([0.01, 0.04, tausmooth]))
        np.testing.assert_allclose(f[0, 4:], expected, rtol=1e-12)
    smooth = mujoco.mju_muscleDynamics(0.33, 0.3, np.array([0.01, 0.04, 0.2]))
    assert abs(smooth / mujoco.mju_muscleDynamics(0.33, 0.3, np.array([0.01, 0.04, 0.0])) - 1) > 0.1


def test_the_solver_table_builds_the_studys_solver_settings(slider):
    """Each key of [solver] lands where the README's [solver] row says: tol joins the Ipopt options,
    covariance is the cold solves' variable, warm_start and guess stay with the study; the keys a
    file leaves out keep SolverSettings' defaults (the shipped slider has no [solver] table)."""
    from usooc_mj.solver_settings import SolverSettings
    from usooc_mj.studyfile import load, minimum_jerk_guess

    assert load(slider).solver == SolverSettings()
    slider.write_text(slider.read_text() + textwrap.dedent('''
        [solver]
        tol = 1e-7
        max_iter = 40
        warm_start = true
        coarse_nodes = 10
        noise_steps = [0.2, 0.6]
        covariance = "cholesky"
        guess = "minimum_jerk"
        ipopt = { mu_strategy = "monotone" }
        fallback = [{ hessian = "lbfgs" }, { tol = 1e-5, max_iter = 100 }]
        '''))
    study = load(slider)
    assert study.solver == SolverSettings(solver_options={"mu_strategy": "monotone", "tol": 1e-7}, coarse_nodes=10,
                                          noise_steps=(0.2, 0.6), cold_covariance="cholesky",
                                          fallback=({"hessian": "lbfgs"}, {"tol": 1e-5, "max_iter": 100}), max_iter=40)
    assert study.warm_start is True and study.guess is minimum_jerk_guess


def test_tausmooth_on_a_model_without_a_switching_muscle_is_an_error(slider):
    text = slider.read_text() + '\n[solver]\ntausmooth = 0.2\n'
    slider.write_text(text)
    with pytest.raises(StudyFileError, match=r"solver\.tausmooth.*no <muscle>"):
        read(slider)


def test_sensed_sites_become_the_feedbacks_outputs(slider):
    """[feedback] sites = [{ site = "cart", quantity = "position", axes = ["x"] }]: the model's one
    output, the cart site's world x, which is the slide's qpos (the site sits on the cart's origin
    axis; the joint's axis is x), and the feedback senses it as output 0. The shipped slider.xml:
    the issue's MJCF with a site."""
    (slider.parent / "slider.xml").write_text(mjmodels.path("slider").read_text())
    slider.write_text(slider.read_text() + '\n[feedback]\nsites = [{ site = "cart", quantity = "position", '
                      'axes = ["x"] }]\nnoise = 1e-6\n')
    spec = read(slider)
    assert spec.feedback.outputs == (0,) and spec.feedback.states == ()
    system = spec.problem(0.2).dynamics.system
    x = np.array([[0.03, 0.0, 0.1, 0.1]])
    _, y = system.evaluate(np.zeros(1), x, np.zeros((1, 2)), np.zeros((1, 1)))
    np.testing.assert_allclose(y, [[0.03]], atol=1e-12)


def test_effort_defaults_to_one_on_every_actuator(slider):
    """The README's [cost] row: `effort` is R's diagonal, 1 when the file leaves it out."""
    slider.write_text(slider.read_text().replace("effort = 1.0\n", "").replace("effort = 1.0", ""))
    assert "effort =" not in slider.read_text()
    np.testing.assert_array_equal(read(slider).problem(0.2).cost.R, np.eye(2))


@pytest.mark.slow  # about 3 min on 2 cores
def test_the_six_muscle_reach_converges_from_cold_and_its_moments_hold_on_the_model_as_written(tmp_path):
    """studies/six_muscle_reach.toml at α = 0 (issue 13 §4, issue 27): with no [solver] table its
    muscles (tausmooth 0) are pulsed and the solve converges from the engine's cold start; the
    elbow's sd at T is within 10 % of 2000 trials replayed on the model as written, its mean within
    half a predicted sd (measured 0.932 and −0.12 at 1000 trials, 882 iterations)."""
    from usooc_mj.plant import replay_chunked
    from usooc_mj.solution import Solution

    file = Path(__file__).parents[1] / "studies" / "six_muscle_reach.toml"
    spec = read(file)
    assert spec.solver == {} and spec.muscle_commands == "pulsed"
    [record] = run(resolve(str(file)), tmp_path, alphas=[0.0], rollouts=2, progress=lambda msg: None)  # replayed below
    assert record["converged"], record["solver_status"]
    solution = Solution.load(tmp_path / record["files"]["solution"])
    elbow = solution.state_names.index("elbow")
    predicted = solution.sd(elbow)[-1]
    mc = replay_chunked(spec.plant(), solution, spec.problem(0.0), 2000, seed=1)
    assert abs(mc.final[:, elbow].std(ddof=1) / predicted - 1) < 0.1
    assert abs(mc.final[:, elbow].mean() - solution.m[-1, elbow]) < 0.5 * predicted
