"""The mixture transcription: one mean m_j and covariance P_j per value ξ_j of ξ, with the motor noise
(Remark after Problem 3 of paper 000, with internal noise).

Where the dynamics are affine in (x, ξ) and the noise does not depend on the state (the slider, the
toy), Problem 1's moments are exact, so the mixture's whole, m = Σ p_j m_j and P = Σ p_j (P_j +
(m_j − m)(m_j − m)ᵀ), must be Problem 1's m and P, and its cost Problem 1's, to the solver's
tolerance: an independent solve of a different NLP (different variables and defects). On the
slider both are solved to a tight tolerance (`TIGHT`): at Ipopt's default bound on complementarity
the commands at their bound 0 sit off it by the barrier's gap, which moves the slider's activations by 1e-3 of their
size in the one NLP and not the same way in the other (measured: cost 7e-8 apart, m 2e-3; with
TIGHT, 1e-12 and 1.5e-8). Per copy, the Monte Carlo trials that drew ξ_j are the independent check
of m_j and P_j."""

import dataclasses
import json

import numpy as np
import pytest

from usooc_mj import mjmodels
from usooc_mj.cli import main
from usooc_mj.problem import Bernoulli, Discrete, Gaussian
from usooc_mj.solution import Solution
from usooc_mj.solver import solve, solve_mixture
from usooc_mj.studies import toy
from usooc_mj.studyfile import read

SLIDER = """\
model = "slider.xml"
duration = 0.5
nodes = 25
{sweep}
rollouts = 400

[initial]
act = {{ push = 0.1, pull = 0.1 }}
sd = 1e-3

[target]
qpos = {{ slide = 0.05 }}
qvel = {{ slide = 0.0 }}

[disturbance]
{disturbance}
joint_force = {{ joint = "slide", amplitude = 1.0, onset = 0.2 }}

[noise]
act_additive = 0.2

[cost]
effort = 1.0
terminal = {{ qpos = {{ slide = 100.0 }}, qvel = {{ slide = 1.0 }} }}
{solver}
"""


@pytest.fixture
def slider(tmp_path):
    (tmp_path / "slider.xml").write_text(mjmodels.path("slider").read_text())

    def write(disturbance="", solver="", sweep="alphas = [0.3]"):
        path = tmp_path / "study.toml"
        path.write_text(SLIDER.format(disturbance=disturbance, solver=solver, sweep=sweep))
        return path

    return write


TIGHT = {"tol": 1e-10, "compl_inf_tol": 1e-12}  # Ipopt's options for both solves of a comparison


def _same(a: Solution, b: Solution, rel=1e-6):
    """a and b agree in cost to `rel` and in m, P, D to `rel` of each one's largest entry."""
    assert a.converged and b.converged
    assert a.cost == pytest.approx(b.cost, rel=rel)
    for x, y in ((a.m, b.m), (a.P, b.P), (a.D, b.D)):
        np.testing.assert_allclose(x, y, rtol=0, atol=rel * np.abs(y).max())


@pytest.mark.parametrize("xi", [Bernoulli(0.3), Discrete(1.0, [[0.0], [1.0], [-2.0]], [0.5, 0.3, 0.2]),
                                Gaussian(1.0, mu=(0.5,))], ids=["bernoulli", "discrete", "gaussian"])
def test_on_the_linear_slider_the_mixture_is_problem_1(slider, xi):
    """The slider is linear with constant noise: Problem 1 is exact, and so is the mixture, whose
    copies are the support of a discrete ξ or 3 Gauss–Hermite nodes of a Gaussian one (exact for
    E[g(ξ)] of degree ≤ 5, and the moments here are of degree ≤ 2 in ξ)."""
    problem = dataclasses.replace(read(slider()).problem(0.3), xi=xi)
    mixture = solve_mixture(problem, ipopt=TIGHT)
    _same(mixture, solve(problem, ipopt=TIGHT))
    assert len(mixture.copies.xi) == {"Bernoulli": 2, "Discrete": 3, "Gaussian": 3}[type(xi).__name__]
    np.testing.assert_allclose(mixture.copies.weights @ mixture.copies.xi, xi.mean, atol=1e-12)


@pytest.mark.parametrize("study", [toy.STUDY, toy.NOISY], ids=["toy", "toy_noisy"])
def test_on_the_bilinear_toy_the_mixture_is_problem_1(study):
    """Eq. 9's toy is affine in x for a fixed command (Problem 2 is exact), with and without its
    command noise: the two transcriptions reach the same optimum (at Ipopt's default tolerances: no
    command of the toy sits at a bound)."""
    p = study.problem(0.3)
    _same(solve_mixture(p), solve(p))


def test_each_copy_holds_the_trials_that_drew_its_value(tmp_path):
    """Through the command line: the toy with noise at α = 0.3 solved by the mixture and replayed; the
    trials split by ξ against each copy's m_j(T), √P_j(T) (`usooc validate`'s copies), |z| < 4 with
    4000 trials; and the record's prediction is the whole's (the two copies' spread included)."""
    out = tmp_path / "mixture"
    assert main(["study", "toy_noisy", "--transcription", "mixture", "--alpha", "0.3", "--rollouts", "100",
                 "--out", str(out), "--quiet"]) == 0
    assert main(["validate", str(out), "--rollouts", "4000"]) == 0
    entry = next(iter(json.loads((out / "validation.json").read_text())["alphas"].values()))
    copies = entry["copies"]
    assert [c["xi"] for c in copies] == [[0.0], [1.0]] and sum(c["n"] for c in copies) == 4000
    assert abs(copies[1]["n"] / 4000 - 0.3) < 0.03
    for c in copies:
        assert c["max_abs_z"]["terminal_mean"] < 4 and c["max_abs_z"]["terminal_sd"] < 4, c
    sol = Solution.load(out / "alpha_0.3000.solution.npz")  # saved and loaded with its copies
    c = sol.copies
    spread = np.einsum("j,j->", c.weights, (c.m[:, -1, 0] - sol.m[-1, 0]) ** 2)
    assert sol.P[-1, 0, 0] == pytest.approx(c.weights @ c.P[:, -1, 0, 0] + spread, rel=1e-12)
    assert spread > 0.1 * sol.P[-1, 0, 0]  # the copies part: ξ moves x
    record = json.loads((out / "summary.json").read_text())["records"][0]
    assert record["predicted"]["x_T_sd"] == pytest.approx(np.sqrt(sol.P[-1, 0, 0]))


def test_with_regulated_gains_the_mixture_starts_from_problem_1_and_reaches_its_optimum(slider):
    """gain_start "regulated": Problem 1 with feedback is solved first (its stats say so) and the mixture
    goes on from its conditional copies to the same optimum (the linear slider: exact both ways)."""
    problem = read(slider(solver=FEEDBACK)).problem(0.3)
    usooc = solve(problem, ipopt=TIGHT, gain_start="regulated")
    mixture = solve_mixture(problem, ipopt=TIGHT, gain_start="regulated")
    assert mixture.stats["problem_1"]["iterations"] == usooc.iterations
    assert mixture.iterations > usooc.iterations  # the mixture's own solve came after it
    _same(mixture, usooc)


def test_with_feedback_each_copy_holds_the_trials_that_drew_its_value(slider, tmp_path):
    """The slider with feedback solved by the mixture and replayed under the law u = u_ff + K (s(x) −
    s(m) + w_s), m the whole's mean: the trials split by ξ against each copy's m_j(T), √P_j(T), which
    follow their own mean command u_ff + K S (m_j − m); |z| < 4 with 2000 trials. (With 4000 the
    activations' sampled sd is 4 % above the prediction, |z| 3.5-3.8, for Problem 1 with feedback as
    for the mixture: the replay's, not the copies'.)"""
    out = tmp_path / "mixture"
    study = slider(solver=FEEDBACK + "[solver]\ntranscription = \"mixture\"\n")
    assert main(["study", str(study), "--rollouts", "100", "--out", str(out), "--quiet"]) == 0
    assert main(["validate", str(out), "--rollouts", "2000"]) == 0
    copies = next(iter(json.loads((out / "validation.json").read_text())["alphas"].values()))["copies"]
    assert [c["xi"] for c in copies] == [[0.0], [1.0]]
    for c in copies:
        assert c["max_abs_z"]["terminal_mean"] < 4 and c["max_abs_z"]["terminal_sd"] < 4, c
    sol = Solution.load(out / "alpha_0.3000.solution.npz")
    assert sol.K is not None and np.abs(sol.K).max() > 1e-2
    apart = sol.copies.m[1, -1, 0] - sol.copies.m[0, -1, 0]
    assert abs(apart) > np.sqrt(sol.copies.P[0, -1, 0, 0])  # the copies are apart: ξ moves the slide


def test_compare_sets_problem_1_beside_the_mixture(tmp_path, capsys):
    """`usooc compare` of the toy solved both ways: costs and predicted sd at T equal (Problem 1 is
    exact there), each replayed sd the one its record holds."""
    folders = {name: tmp_path / name for name in ("usooc", "mixture")}
    for name, out in folders.items():
        assert main(["study", "toy_noisy", "--transcription", name, "--alpha", "0.3", "--rollouts", "200",
                     "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["compare", str(folders["usooc"]), str(folders["mixture"]), "--names", "usooc,mixture",
                 "--measure", "mean_k"]) == 0
    header, _, row = capsys.readouterr().out.strip().splitlines()
    assert "mixture sd at T, predicted / replayed" in header
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[1]) == pytest.approx(float(cells[2]), rel=1e-6)
    (p1, r1), (p2, r2) = (map(float, cell.split(" / ")) for cell in cells[-2:])
    assert p1 == pytest.approx(p2, rel=1e-4)
    for (predicted, replayed), out in zip(((p1, r1), (p2, r2)), folders.values()):
        record = json.loads((out / "summary.json").read_text())["records"][0]
        assert replayed == pytest.approx(record["montecarlo"]["x_T_sd"], rel=1e-3)


def test_a_mixture_starts_from_problem_1_and_from_a_neighbour():
    """With no iteration allowed, a mixture started from Problem 1's solution returns that solution's
    moments (m_j = m + D Σ⁻¹ (ξ_j − μ), P_j = P − D Σ⁻¹ Dᵀ recombine to m, P, D exactly for a
    Bernoulli ξ); from a neighbouring α's mixture it converges to this α's optimum."""
    p = toy.NOISY.problem(0.3)
    usooc, cold = solve(p), solve_mixture(p)
    start = solve_mixture(p, warm_start=usooc, max_iter=0)
    assert not start.converged
    for a, b in ((start.m, usooc.m), (start.P, usooc.P), (start.D, usooc.D)):
        np.testing.assert_allclose(a, b, atol=1e-9 * np.abs(b).max())
    neighbour = solve_mixture(p, warm_start=solve_mixture(toy.NOISY.problem(0.35)))
    assert neighbour.converged and neighbour.cost == pytest.approx(cold.cost, rel=1e-6)
    assert neighbour.iterations < cold.iterations


@pytest.mark.parametrize("disturbance, solver, sweep, message", [
    ("distribution = \"gaussian\"\nmean = [0.0, 0.0]\n"
     "[[disturbance.component]]\njoint_force = { joint = \"slide\", amplitude = 0.5, onset = 0.1 }\n"
     "[[disturbance.component]]", "[solver]\ntranscription = \"mixture\"\nmixture_points = 5\nmax_copies = 20",
     "sds = [1.0]", "needs 25 copies in the mixture, more than max_copies = 20"),
    ("", "[solver]\ntranscription = \"mixture\"\nmixture_points = 7", "alphas = [0.3]", "solver.mixture_points"),
    ("", "[solver]\ntranscription = \"mixtures\"", "alphas = [0.3]", "solver.transcription"),
], ids=["too many copies", "points", "unknown"])
def test_a_mixture_it_cannot_take_exits_2_before_anything_is_solved(slider, tmp_path, capsys, disturbance, solver,
                                                                    sweep, message):
    out = tmp_path / "out"
    assert main(["study", str(slider(disturbance, solver, sweep)), "--out", str(out), "--quiet"]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_mixture_with_a_chance_constraint_exits_2(slider, tmp_path, capsys):
    constraint = ("[solver]\ntranscription = \"mixture\"\n"
                  "[[constraint]]\nstate = \"slide\"\nsd_max = 0.05\nfrom = 0.4\nto = 0.5")
    out = tmp_path / "out"
    assert main(["study", str(slider(solver=constraint)), "--out", str(out), "--quiet"]) == 2
    assert "the mixture takes no chance constraints or sd bounds" in capsys.readouterr().err
    assert not out.exists()


FEEDBACK = "[feedback]\nstates = [\"slide\", \"slide_dot\"]\nnoise = [1e-4, 1e-3]\n"


@pytest.mark.parametrize("xi, warm", [(Bernoulli(0.3), False), (Gaussian(1.0, mu=(0.5,)), True)],
                         ids=["bernoulli", "gaussian"])
def test_with_feedback_on_the_linear_slider_the_mixture_is_problem_1(slider, xi, warm):
    """u = u_ff + K (s(x) − s(m) + w_s) sensing the slide's position and velocity: the closed loop is
    linear with constant noise, so Problem 1 is exact, and so is the mixture, whose copies share K and
    each follow their own mean command u_ff + K S (m_j − m). Cost, m, P, D and the gains agree: from
    the mixture's own cold start for the Bernoulli ξ (696 iterations against Problem 1's 257); for the
    Gaussian one, whose cold mixture stops at Solved_To_Acceptable_Level 1.2 % above the optimum
    (345 iterations), started from Problem 1's optimum, where it takes 46 iterations of its own NLP to
    converge to the same point."""
    problem = dataclasses.replace(read(slider(solver=FEEDBACK)).problem(0.3), xi=xi)
    assert problem.feedback is not None
    usooc = solve(problem, ipopt=TIGHT)
    mixture = solve_mixture(problem, ipopt=TIGHT, warm_start=usooc if warm else None)
    assert mixture.iterations > 5  # a solve of its own, not the start handed back
    _same(mixture, usooc)
    np.testing.assert_allclose(mixture.K, usooc.K, rtol=0, atol=1e-6 * np.abs(usooc.K).max())
    assert np.abs(usooc.K).max() > 1e-2  # the gains do something
    open_loop = solve_mixture(dataclasses.replace(problem, feedback=None), ipopt=TIGHT)
    assert mixture.cost < open_loop.cost * (1 - 1e-3)  # and the feedback lowers the cost
