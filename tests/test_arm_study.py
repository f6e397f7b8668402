"""Arm reaching study (Fig 3-4) on a reduced configuration; the full 31-α sweep is `slow`.

Reduced: α = 0 and α = 0.2 (the two α of Fig 3) on a coarse grid (N = REDUCED_N), each replayed 300
times in MuJoCo; they check Fig 3's claim (more impedance at α = 0.2 than at α = 0), the replay
against the prediction and the outputs. Independent references: the hand position by the arm's
own forward kinematics (paper 001's segment lengths, not MuJoCo), and the Monte Carlo replay.
"""

import json
import math

import numpy as np
import pytest

from usooc_mj.studies import arm
from usooc_mj.sweep import run

REDUCED = (0.0, 0.2)
REDUCED_N = 15
L1, L2 = 0.30, 0.33  # paper 001 Table 3


def by_alpha(records):
    return {r["alpha"]: r for r in records}


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("arm")
    records = run(arm.STUDY, out, alphas=REDUCED, rollouts=300, seed=5, nodes=REDUCED_N, progress=lambda msg: None)
    return out, records


def test_reduced_sweep_converges_and_reaches_the_target(reduced):
    rec = by_alpha(reduced[1])
    assert all(r["converged"] for r in rec.values()), [(a, r["solver_status"]) for a, r in rec.items()]
    for r in rec.values():
        x, y = r["montecarlo"]["hand_T_predicted_mm"]
        q = arm.keyframe(arm.system(), "reach_end")
        # the predicted hand is the target, by the arm's own kinematics
        assert x == pytest.approx(1e3 * (L1 * math.cos(q[0]) + L2 * math.cos(q[0] + q[1])), abs=1e-3)
        assert y == pytest.approx(1e3 * (L1 * math.sin(q[0]) + L2 * math.sin(q[0] + q[1])), abs=1e-3)


def test_uncertainty_raises_stiffness_and_cocontraction(reduced):
    """Fig 3: at α = 0.2 the paper's stiffness index a_f + a_e, the co-contraction and the intrinsic
    part of the model's joint stiffness exceed those at α = 0."""
    rec = by_alpha(reduced[1])
    for key in ("mean_stiffness", "mean_intrinsic_stiffness", "mean_cocontraction"):
        assert rec[0.2][key] > rec[0.0][key], key


def test_summary_measures_are_the_means_of_the_per_joint_and_per_pair_ones(reduced):
    """The plant's mean_joint_stiffness (metrics.joint_stiffness) is the mean of the two joints'
    stiffness in the study's time courses, and so is the intrinsic part; mean_stiffness and
    mean_cocontraction are the means of the three pairs'; a pair's index a_f + a_e is at least
    twice its co-contraction min(a_f, a_e), with equality only for equal activations."""
    pairs = ("shoulder", "elbow", "biarticular")
    for r in reduced[1]:
        for key in ("mean_joint_stiffness", "mean_intrinsic_stiffness"):
            joints = (r[f"{key}_shoulder"], r[f"{key}_elbow"])
            assert r[key] == pytest.approx(np.mean(joints), rel=1e-9)
        for key in ("mean_stiffness", "mean_cocontraction"):
            assert r[key] == pytest.approx(np.mean([r[f"{key}_{p}"] for p in pairs]), rel=1e-9)
        for p in pairs:
            assert r[f"mean_stiffness_{p}"] >= 2 * r[f"mean_cocontraction_{p}"] - 1e-12


def test_activations_stand_for_the_normalised_torques(reduced):
    """The paper's index is u_f + u_e of torques normalised by each muscle's maximal torque at the
    current posture; with activations in their place the index is within 5 % (measured 2.6 % at
    N = 25, α = 0.2: the force-velocity factor FV(L') averages near 1 over the reach)."""
    for r in reduced[1]:
        assert r["mean_stiffness_from_torques"] == pytest.approx(r["mean_stiffness"], rel=0.05), r["alpha"]


def test_monte_carlo_spread_of_the_hand_matches_the_prediction_without_the_field(reduced):
    """α = 0, 300 trials: the sampled sd of the hand at T against √(J P Jᵀ), both axes, within four
    standard errors of a sample sd (4·√(1/(2·299)) = 16 %; measured 3 % and 0 % at N = 75), and the
    mean hand within 5 mm of the prediction (the grid's discretisation error; measured 1.1 mm at
    N = 75). Where the field acts Problem 1's spread misses: that is a figure of
    `python -m usooc_mj.studies.arm.transcriptions`, not a test (studies/arm/README.md, Results)."""
    r = by_alpha(reduced[1])[0.0]
    mc = r["montecarlo"]
    for pred, sampled in zip(mc["hand_T_sd_predicted_mm"], mc["hand_T_sd_mm"]):
        assert sampled == pytest.approx(pred, rel=4 * np.sqrt(1 / (2 * (mc["n"] - 1))))
    assert mc["hand_T_error_mm"] < 5


def test_reduced_sweep_writes_the_study_outputs(reduced):
    from usooc_mj.figures import study_figure
    from usooc_mj.results import StudyResults

    out, _ = reduced
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["seed"] == 5  # and the noise of Eq. 29, σa = 0.02 %, σm = 2 %
    assert summary["inputs"]["noise"] == {"act_additive": 2e-4, "ctrl_multiplicative": 2e-2, "ctrl_additive": 0.0}
    results = StudyResults(out)
    study_figure(results, out / "figure.png", arm.STUDY.panels, arm.STUDY.outcome.state, arm.STUDY.outcome.label)
    for name, draw in arm.STUDY.figures.items():
        draw(results, out / f"{name}.png")
        assert (out / f"{name}.png").stat().st_size > 10_000


def test_an_alpha_that_failed_is_marked_on_every_impedance_panel(reduced, tmp_path, monkeypatch):
    """α = 0.2 recorded as a failed solve (the record a sweep writes: no measures): each of Fig 4's
    six panels keeps α = 0 as its one point and marks 0.2 on its axis, at α against α and at
    α(1 − α) = 0.16 against α(1 − α)."""
    import shutil

    import matplotlib.figure

    from usooc_mj.results import StudyResults

    folder = tmp_path / "results"
    shutil.copytree(reduced[0], folder)
    summary = json.loads((folder / "summary.json").read_text())
    keep = ("alpha", "cost", "iterations", "solve_time_s", "backend", "seed", "files")
    summary["records"] = [r if r["alpha"] != 0.2 else {k: r[k] for k in keep} | {
        "converged": False, "solver_status": "Maximum_Iterations_Exceeded"} for r in summary["records"]]
    (folder / "summary.json").write_text(json.dumps(summary))
    kept = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda fig, *a, **k: kept.append(fig))
    arm.draw_impedance(StudyResults(folder), folder / "impedance.png")
    axes = kept[0].axes
    assert len(axes) == 6
    for ax in axes:
        marks = [line for line in ax.lines if line.get_label() == "not converged: 0.2"]
        assert len(marks) == 1, ax.get_title()
        assert list(marks[0].get_xdata()) in ([0.2], [pytest.approx(0.16)]), ax.get_title()


@pytest.fixture(scope="module")
def full_sweep(tmp_path_factory):
    """The default study: 31 α, N = 75, warm-started, 1000 trials each (about 18 min on two cores)."""
    return run(arm.STUDY, tmp_path_factory.mktemp("arm_full"), progress=lambda msg: None)


@pytest.mark.slow
def test_full_sweep_converges_at_every_alpha(full_sweep):
    """Every α converges at the study's tolerance and is replayed 1000 times."""
    for r in full_sweep:
        assert r["converged"], (r["alpha"], r["solver_status"])
        assert r["montecarlo"]["n"] >= 1000


@pytest.mark.slow
@pytest.mark.parametrize("key", ["mean_stiffness", "mean_intrinsic_stiffness", "mean_cocontraction"])
def test_full_sweep_impedance_at_alpha_02_exceeds_that_at_0(full_sweep, key):
    """Fig 3: at the Chebyshev α nearest 0.2 each measure exceeds its value at α = 0."""
    rec = by_alpha(full_sweep)
    assert rec[min(rec, key=lambda a: abs(a - 0.2))][key] > rec[0.0][key]


def test_without_noise_or_disturbance_problem_1_is_the_deterministic_problem():
    """At α = 0 with no motor noise and x0 = m0, P ≡ 0 and Problem 1 is the deterministic optimal
    control problem, which the exact ensemble (one copy) solves too: the two optima agree (measured
    1.7e-5 relative; with a bound diag P ≥ 0 at this singular P, 3e-3 after 580 iterations)."""
    from usooc_mj.solver import solve, solve_ensemble

    p = arm.problem(0.0, noise_free=True, nodes=REDUCED_N)
    usooc, ensemble = solve(p, guess=arm.guess(p)), solve_ensemble(p, guess=arm.guess(p))
    assert usooc.converged and ensemble.converged
    assert usooc.cost == pytest.approx(ensemble.cost, rel=1e-4)
    assert np.abs(usooc.P).max() < 1e-6


def test_log_fit_recovers_a_logarithm():
    x = np.linspace(0.01, 0.25, 9)
    a, b, r2 = arm.log_fit(x, 0.3 + 0.05 * np.log(x))
    assert (a, b, r2) == pytest.approx((0.3, 0.05, 1.0))
    assert arm.log_fit(x, x**2)[2] < 0.95


def test_the_fig4_shape_tells_a_logarithm_from_a_peak():
    """`transcriptions.shape` finds a measure that grows as ln(α(1 − α) + 1e-3) rising on both
    branches and better fitted by the log than by a line, and one that peaks at α(1 − α) = 0.05 and
    then falls (as the model stiffness does, on one branch) not rising."""
    from usooc_mj.studies.arm.transcriptions import shape
    from usooc_mj.studies.toy import chebyshev_extrema

    alphas = chebyshev_extrema(30)
    log_shaped = shape([{"alpha": a, "m": math.log(a * (1 - a) + 1e-3)} for a in alphas], "m")
    assert log_shaped["rises"] and log_shaped["b"] > 0 and log_shaped["r2_log"] > log_shaped["r2_line"]
    assert not shape([{"alpha": a, "m": a * (1 - a) * math.exp(-a * (1 - a) / 0.05)} for a in alphas], "m")["rises"]


def test_only_the_mujoco_backend_is_offered():
    with pytest.raises(ValueError, match="MuJoCo backend only"):
        arm.problem(0.0, backend="symbolic")


def test_the_study_is_registered_for_the_command_line():
    from usooc_mj import studies
    from usooc_mj.studies.toy import chebyshev_extrema

    assert studies.get("arm") is arm.STUDY
    assert arm.STUDY.alphas == chebyshev_extrema(30) and arm.STUDY.rollouts >= 1000


def test_the_first_order_moments_move_a_triggered_trial_as_mujoco_does_where_the_field_is_weak(monkeypatch):
    """Problem 1 moves a trial in which the field acts by D Σ⁻¹ (ξ − μ), linear in ξ; MuJoCo's own
    trial, replayed noise-free with ξ = 1 against ξ = 0 (`triggered.triggered_hands`), is an
    independent measure of the same displacement of the hand at T. With a tenth of the paper's field
    (19 mm) the dynamics are nearly linear in ξ and the two agree (measured 2.5 % of the
    displacement; allowed 5 %). How far they part as the field grows to the paper's, the reason the
    replayed spread leaves the predicted one, is a measured figure, not a property:
    benchmarks/triggered_against_first_order.py prints it (README, Results)."""
    from usooc_mj.solver import solve
    from usooc_mj.studies.arm import triggered

    alpha = 0.2
    monkeypatch.setattr(arm, "FIELD_GAIN", 0.1 * arm.FIELD_GAIN)
    p = arm.problem(alpha, nodes=REDUCED_N)
    sol = solve(p, guess=arm.guess(p), ipopt=dict(arm.STUDY.solver.solver_options))
    assert sol.converged
    sys_ = arm.system()
    first_order = triggered.first_order_displacement(sys_, sol, alpha)
    replayed = np.subtract(*triggered.triggered_hands(sys_, sol))
    assert np.linalg.norm(replayed) > 5e-3  # the field moves the hand by more than 5 mm
    apart = np.linalg.norm(first_order - replayed) / np.linalg.norm(replayed)
    assert apart < 0.05, apart


def test_the_stratified_sd_of_a_mixture_does_not_follow_how_many_trials_drew_each_value():
    """A two-valued mixture of known sd (ξ = 1 with probability 0.0027 moves a N(0, 1) sample by
    200: sd √(1 + 200² p(1 − p)) = 10.4): from 1000 trials of which 4 drew ξ = 1 (2.7 expected), the
    plain sd is 21 % up with the count, and the stratified one within 3 %; from 100 000 trials, where
    the count's own spread moves the plain sd by about 3 %, the stratified one is within 1 %."""
    from usooc_mj.studies.arm.triggered import stratified_sd

    p, shift = 0.0027, 200.0
    exact = np.sqrt(1 + shift**2 * p * (1 - p))
    rng = np.random.default_rng(1)
    xi = np.zeros(1000)
    xi[:4] = 1.0
    samples = rng.standard_normal((1000, 1)) + shift * xi[:, None]
    assert samples.std(ddof=1) > 1.15 * exact
    assert stratified_sd(samples, xi, (0.0, 1.0), (1 - p, p))[0] == pytest.approx(exact, rel=0.03)
    xi = (rng.random(100_000) < p).astype(float)
    samples = rng.standard_normal((100_000, 1)) + shift * xi[:, None]
    assert stratified_sd(samples, xi, (0.0, 1.0), (1 - p, p))[0] == pytest.approx(exact, rel=0.01)
    with pytest.raises(ValueError, match="no trial drew ξ = 1"):
        stratified_sd(samples[xi == 0], xi[xi == 0], (0.0, 1.0), (1 - p, p))
