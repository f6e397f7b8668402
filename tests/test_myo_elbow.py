"""studies/myo_elbow.toml: MyoSuite's one-joint, six-muscle elbow from the installed myo-sim package,
its start MyoSuite's passive rest, its antagonists and its disturbance, each against MuJoCo itself."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from usooc_mj.check import passive_rest
from usooc_mj.cli import main
from usooc_mj.studyfile import read

myo_sim = pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install --no-deps myo-sim==0.2.4 (.ci/run does)")

FILE = Path(__file__).parents[1] / "studies" / "myo_elbow.toml"
PACKAGE_PATH = "myo_sim:models/legacy/elbow/myoelbow_1dof6muscles.xml"
MODEL = Path(myo_sim.__file__).parent / "models" / "legacy" / "elbow" / "myoelbow_1dof6muscles.xml"
FLEXORS, EXTENSORS = ("BIClong", "BICshort", "BRA"), ("TRIlong", "TRIlat", "TRImed")


def _mujoco_rest(m: mujoco.MjModel) -> float:
    """The elbow angle (rad) where qacc = 0 at qvel = 0 with every muscle at its smallest ctrl and
    the activation it settles to (both 0.001): a root of MuJoCo's forward dynamics by bisection."""
    d = mujoco.MjData(m)

    def qacc(q):
        d.qpos[0], d.qvel[0], d.act[:], d.ctrl[:] = q, 0.0, 0.001, 0.001
        mujoco.mj_forward(m, d)
        return d.qacc[0]

    return brentq(qacc, 0.05, 1.5, xtol=1e-12)  # inside the range [0, 2.26893], off its limits


def test_the_study_names_the_installed_packages_elbow_and_that_file_is_recorded():
    spec = read(FILE)
    assert spec.model == MODEL.resolve()
    assert spec.plant().model_path == MODEL.resolve()  # what the sweep records beside the compiled model's digest
    assert spec.solver == {} and spec.tausmooth is None  # the engine's defaults, no [solver] table


def test_the_problem_has_the_six_muscles_and_each_pair_is_a_flexor_against_an_extensor():
    """The pairs' first muscles flex and their second extend: MuJoCo's moment arms (∂L/∂q, negative
    for a muscle that shortens as the elbow flexes) over the movement, start to target."""
    spec = read(FILE)
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    names = [m.actuator(i).name for i in range(m.nu)]
    system = spec.problem(0.5, nodes=10).dynamics.system
    assert system.control_names == names and len(names) == 6
    assert all(m.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_MUSCLE for i in range(m.nu))
    assert spec.antagonists == tuple(zip(("BIClong", "BICshort", "BRA"), ("TRIlong", "TRIlat", "TRImed")))
    d = mujoco.MjData(m)
    for q in np.linspace(0.5372, 1.1372, 7):
        d.qpos[0] = q
        mujoco.mj_forward(m, d)
        moment = np.zeros((m.nu, m.nv))
        mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
        arm = dict(zip(names, moment[:, 0]))
        assert all(arm[f] < 0 < arm[e] for f, e in spec.antagonists)


def test_the_start_is_myosuites_passive_rest_and_usooc_check_finds_it(capsys):
    """The file's start, 0.5372 rad, is the root of MuJoCo's qacc at the smallest ctrl (to 1e-4 rad),
    and `usooc check`'s simulated rest lands on it."""
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    root = _mujoco_rest(m)
    spec = read(FILE)
    assert spec.m0[0] == pytest.approx(root, abs=1e-4)
    assert spec.m0[1] == 0.0 and np.all(spec.m0[2:] == m.actuator_ctrlrange[:, 0])  # at rest, activations 0.001
    rest = passive_rest(m)
    assert rest.settled and rest.qpos[0] == pytest.approx(root, abs=1e-4)
    assert main(["check", PACKAGE_PATH, "--duration", "0.5", "--nodes", "50"]) == 0
    text = capsys.readouterr().out
    assert f"model: {MODEL.resolve()}\n" in text
    assert "qpos0: r_elbow_flex 0 (on its lower limit)\n" in text
    line = next(s for s in text.splitlines() if s.startswith("passive rest"))
    assert float(line.split("r_elbow_flex ")[1].split(",")[0]) == pytest.approx(root, abs=1e-4)


def test_the_disturbance_is_an_extending_quarter_newton_metre_from_a_quarter_second():
    """ξ = 1 adds −0.25 N·m at the elbow after 0.25 s: Δqacc = −0.25 / M(q), M from MuJoCo's mass matrix."""
    spec = read(FILE)
    system = spec.system()
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    d.qpos[0] = spec.m0[0]
    mujoco.mj_forward(m, d)
    M = np.zeros((1, 1))
    mujoco.mj_fullM(m, d, M)
    x, u = spec.m0[None], np.full((1, 6), 0.001)
    for t, expected in ((0.2, 0.0), (0.3, -0.25 / M[0, 0])):
        struck, _ = system.evaluate(np.array([t]), x, u, np.ones((1, 1)))
        calm, _ = system.evaluate(np.array([t]), x, u, np.zeros((1, 1)))
        assert struck[0, 1] - calm[0, 1] == pytest.approx(expected, rel=1e-9, abs=1e-12)



def _offsets(folder, record):
    """(sd ratio, mean offset): the elbow's Monte Carlo sd at T over its predicted sd, and its Monte
    Carlo mean at T less the predicted one in predicted sd, for one α of a sweep's output folder."""
    from usooc_mj.montecarlo import MonteCarlo
    from usooc_mj.solution import Solution

    solution = Solution.load(folder / record["files"]["solution"])
    mc = MonteCarlo.load(folder / record["files"]["montecarlo"])
    sd = np.sqrt(solution.P[-1, 0, 0])
    return float(np.sqrt(mc.cov[-1, 0, 0]) / sd), float((mc.mean[-1, 0] - solution.m[-1, 0]) / sd)


def test_the_study_as_written_solves_cold_and_its_moments_hold_on_the_model_as_written(tmp_path):
    """`usooc study studies/myo_elbow.toml` at reduced size (α = 0.5, N = 25, 400 trials): with no
    [solver] table its muscles are commanded by pulses (the default for tausmooth 0), the solve
    converges from the cold start, and the replay on the model as written has the elbow's predicted
    sd at T within 10 % and its mean within half a predicted sd (issue 27's bars; measured 0.962 and
    −0.23, 217 iterations; the mean's standard error at 400 trials is 0.05 sd)."""
    from usooc_mj.resolve import resolve
    from usooc_mj.sweep import run

    [record] = run(resolve(str(FILE)), tmp_path, alphas=[0.5], nodes=25, rollouts=400, progress=lambda msg: None)
    assert record["converged"], record["solver_status"]
    ratio, offset = _offsets(tmp_path, record)
    assert ratio == pytest.approx(1.0, abs=0.10)
    assert abs(offset) < 0.5


@pytest.mark.slow  # about 3 min on 2 cores
def test_every_alpha_of_the_study_converges_cold_and_its_moments_hold_on_the_model_as_written(tmp_path):
    """The task of issue 27 at full size, every α cold (the file does not warm-start), 1000 trials
    each: converged, and the elbow's sd at T within 10 % of the prediction and its mean within half a
    predicted sd on the model as written."""
    from usooc_mj.resolve import resolve
    from usooc_mj.sweep import run

    records = run(resolve(str(FILE)), tmp_path, progress=lambda msg: None)
    assert [r["alpha"] for r in records] == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert all(r["converged"] for r in records), [r["solver_status"] for r in records]
    for record in records:
        ratio, offset = _offsets(tmp_path, record)
        assert ratio == pytest.approx(1.0, abs=0.10), record["alpha"]
        assert abs(offset) < 0.5, record["alpha"]
