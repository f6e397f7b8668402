"""Inverted forearm study (Fig 2) on a reduced configuration; the full 11-α sweeps are `slow`.

Reduced: 5 of the 11 Chebyshev α (both ends, the first interior node at each end, 0.5), N = 50
(h = 100 ms), solved on the symbolic backend (the MJCF's equations with exact Hessians: seconds
instead of minutes), replayed in MuJoCo; the MuJoCo backend is checked against it at two α.
"""

import json

import numpy as np
import pytest

from usooc_mj.results import compare_sweeps
from usooc_mj.solver import solve, solve_ensemble
from usooc_mj.studies import pendulum as pd
from usooc_mj.studies.toy import chebyshev_extrema
from usooc_mj.sweep import run

ALPHAS = chebyshev_extrema(10)
REDUCED = (ALPHAS[10], ALPHAS[9], ALPHAS[5], ALPHAS[1], ALPHAS[0])  # 1, 0.976, 0.5, 0.024, 0 (the sweep order)
REDUCED_N = 50


def by_alpha(records):
    return {r["alpha"]: r for r in sorted(records, key=lambda r: r["alpha"])}


def check_fig2_must_hold(records):
    """Fig 2's qualitative results: nominal co-contraction at α = 0 (internal noise alone), impedance
    higher at every 0 < α < 1 than at both ends, net torque monotone in α."""
    rec = by_alpha(records)
    assert all(r["converged"] for r in rec.values()), [(a, r["solver_status"]) for a, r in rec.items()]
    alphas = sorted(rec)
    ends, interior = (alphas[0], alphas[-1]), alphas[1:-1]
    assert ends == (0.0, pytest.approx(1.0))
    assert rec[0.0]["mean_cocontraction"] > 0.1
    for key in ("mean_stiffness", "mean_cocontraction", "mean_joint_stiffness"):
        for a in interior:
            assert rec[a][key] > max(rec[e][key] for e in ends), (key, a)
    net = [rec[a]["mean_net_torque"] for a in alphas]
    assert np.all(np.diff(net) < 0), net  # the extensor balances the mean torque α·1 N·m
    assert rec[alphas[-1]]["mean_net_torque"] == pytest.approx(-1.0, abs=0.01)


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("pendulum")
    records = run(pd.STUDY, out, alphas=REDUCED, rollouts=300, seed=3, backend="symbolic", nodes=REDUCED_N,
                  progress=lambda msg: None)
    return out, records


def test_reduced_sweep_has_fig2_properties(reduced):
    check_fig2_must_hold(reduced[1])


def test_reduced_sweep_writes_the_study_outputs(reduced):
    from usooc_mj.figures import study_figure
    from usooc_mj.results import StudyResults

    out, records = reduced
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["seed"] == 3 and summary["inputs"]["noise"]["ctrl_multiplicative"] == 0.02
    assert [r["alpha"] for r in summary["records"]] == list(REDUCED)
    results = StudyResults(out)
    study_figure(results, out / "figure.png", pd.STUDY.panels, pd.STUDY.outcome.state, pd.STUDY.outcome.label)
    for name, draw in pd.STUDY.figures.items():
        draw(results, out / f"{name}.png")
        assert (out / f"{name}.png").stat().st_size > 10_000
    assert results.montecarlo(0.5).n == 300


def test_monte_carlo_matches_the_predicted_spread(reduced):
    """300 MuJoCo trials per α against Problem 1's prediction of θ(T) (sd of a sample sd ≈ 4 %)."""
    for r in reduced[1]:
        p, mc = r["predicted"], r["montecarlo"]
        assert abs(mc["theta_T_sd"] / p["theta_T_sd"] - 1) < 0.15, r["alpha"]
        assert abs(mc["theta_T_mean"] - p["theta_T_mean"]) < 4 * p["theta_T_sd"] / np.sqrt(mc["n"]) + 1e-3


def test_fig2_quantities_follow_from_the_activations(reduced):
    """The model's −∂τ/∂θ is ks(a1 + a2), ks times the paper's index, and the net torque kn(a1 − a2)
    near the upright."""
    for r in reduced[1]:
        assert r["mean_joint_stiffness"] == pytest.approx(pd.KS * r["mean_stiffness"], rel=1e-4)
        assert r["mean_net_torque"] == pytest.approx(pd.KN * r["mean_u_diff"], abs=0.02)


@pytest.mark.parametrize("alpha", [1.0, 0.5])
def test_mujoco_backend_agrees_with_the_symbolic_equations(alpha):
    """The MJCF (finite differences, L-BFGS) and its equations written out (exact Hessian) have the
    same optimum: solved from the symbolic optimum, the MuJoCo problem stays there."""
    sym = solve(pd.problem(alpha, backend="symbolic", nodes=REDUCED_N))
    assert sym.converged
    mj = solve(pd.problem(alpha, backend="mujoco", nodes=REDUCED_N), warm_start=sym)
    assert mj.converged, mj.solver_status
    assert mj.cost == pytest.approx(sym.cost, rel=1e-5)
    plant = pd.plant()
    assert plant.metrics(mj)["mean_stiffness"] == pytest.approx(plant.metrics(sym)["mean_stiffness"], rel=1e-3)


def test_noise_free_ensemble_beats_the_linearised_moments_at_an_interior_alpha():
    """Without noise the exact ensemble can balance the disturbed copy where gravity cancels the
    1 N·m torque (sin θ = −1/mgl), an unstable equilibrium that Problem 1, which linearises gravity
    about the mean, cannot see: much lower cost and stiffness than Problem 1's answer (README).
    Problem 1 starts from the noisy optimum (from the engine's falling guess it diverges).

    Which of the ensemble's optima the engine's guess leads to depends on the grid: measured with
    the exact Hessian, N = 20 → 2.54 (this one), N = 30, 40, 50 → 3.03, 3.05, 3.15, where Problem 1
    is at 3.14-3.15; so the check runs at N = 20."""
    noisy = solve(pd.problem(0.5, backend="symbolic", nodes=20))
    p = pd.problem(0.5, backend="symbolic", nodes=20, noise_free=True)
    usooc, ensemble = solve(p, warm_start=noisy), solve_ensemble(p)
    assert usooc.converged and ensemble.converged
    plant = pd.plant()
    assert ensemble.cost < usooc.cost
    assert plant.metrics(ensemble)["mean_stiffness"] < 0.5 * plant.metrics(usooc)["mean_stiffness"]


def test_problem_rejects_unknown_backends():
    with pytest.raises(ValueError, match="unknown backend"):
        pd.problem(0.5, backend="pinocchio")
    with pytest.raises(ValueError, match="edited MJCF"):
        pd.problem(0.5, backend="symbolic", model_path=pd.mjmodels.path("pendulum"))


def test_symbolic_constants_match_the_mjcf():
    """The symbolic backend's gravity torque and inertia (recomputed from de Leva) are the MJCF's."""
    sysm = pd.system()
    x = np.array([[0.3, 0.0, 0.0, 0.0]])
    f = sysm.drift([0.0], x, np.zeros((1, 2)), np.zeros((1, 1)))
    expected = (pd.MGL * np.sin(0.3)) / pd.INERTIA
    assert f[0, 1] == pytest.approx(expected, rel=1e-4)


@pytest.mark.slow
def test_full_sweep_has_fig2_properties_and_matches_monte_carlo(tmp_path):
    """The default study: 11 α, N = 125, MuJoCo backend, 1000 trials per α (about 5 min on 2 cores)."""
    records = run(pd.STUDY, tmp_path, progress=lambda msg: None)
    check_fig2_must_hold(records)
    for r in records:
        p, mc = r["predicted"], r["montecarlo"]
        assert mc["n"] >= 1000
        assert abs(mc["theta_T_sd"] / p["theta_T_sd"] - 1) < 0.1, r["alpha"]


@pytest.mark.slow
def test_noise_free_against_the_exact_ensemble_over_the_sweep(tmp_path):
    """All 11 α, through the sweep as `usooc study pendulum --noise-free` and `--transcription ensemble`
    run it (symbolic backend). Solved from the engine's guess, the ensemble converges everywhere and,
    at every interior α, its cost is below Problem 1's (see the test above); at α ∈ {0, 1} (a certain
    disturbance) it needs no co-contraction. Warm-started along the sweep (the study's default) it
    converges everywhere to the other, co-contracting optimum: within 1.5 % of Problem 1's cost and
    stiffness (measured 0.05-1.0 %), and above the cold optimum's cost."""
    quiet = lambda msg: None  # noqa: E731
    run(pd.STUDY, tmp_path / "usooc", rollouts=100, backend="symbolic", noise_free=True, max_iter=1000,
        progress=quiet)
    for start in ("cold", "warm"):
        run(pd.STUDY, tmp_path / start, rollouts=100, backend="symbolic", transcription="ensemble", max_iter=1000,
            warm_start=start == "warm", progress=quiet)
    cold = compare_sweeps(tmp_path / "usooc", tmp_path / "cold", ("usooc", "ensemble"))
    warm = compare_sweeps(tmp_path / "usooc", tmp_path / "warm", ("usooc", "ensemble"))
    assert len(cold) == len(warm) == 11
    for row, row_warm in zip(cold, warm):
        assert row["ensemble_converged"] and row_warm["ensemble_converged"], row["alpha"]
        if 0 < row["alpha"] < 1:
            assert row["usooc_converged"], row["alpha"]
            assert row["relative_cost_difference"] > 0
            assert 0 < row_warm["relative_cost_difference"] < 0.015, row["alpha"]
            assert row_warm["ensemble_mean_stiffness"] == pytest.approx(row["usooc_mean_stiffness"], rel=0.015)
            assert row_warm["ensemble_cost"] > row["ensemble_cost"]
        else:
            assert row["ensemble_mean_cocontraction"] < 1e-3


def test_the_study_is_registered_for_the_command_line():
    from usooc_mj import studies

    assert studies.get("pendulum") is pd.STUDY
    assert sorted(pd.STUDY.alphas) == list(ALPHAS) and pd.STUDY.rollouts >= 1000
