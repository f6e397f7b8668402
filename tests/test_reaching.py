"""Paper 001's reaching tasks (usooc_mj.studies.reaching): the problem as the paper states it, the
divergent field against Jᵀ F written by hand, and, behind the `slow` marker, the circle reach solved
and replayed, unperturbed and perturbed."""

import json

import mujoco
import numpy as np
import pytest

from usooc_mj.feedback import SdBound
from usooc_mj.solution import Solution
from usooc_mj.studies import reaching


def test_the_problem_is_paper_001s():
    """150 ms activation on every muscle (the MJCF has 40 ms), Table 4's noises, 25 cm in 0.8 s on a
    10 ms mesh, the hand's position and velocity sensed, each task's bounds."""
    sys_ = reaching.system()
    assert np.all(sys_.model.actuator_dynprm[:, 0] == 0.15)
    prob = reaching.problem("obstacle", sys_=sys_)
    assert prob.T == 0.8 and prob.T / prob.N == pytest.approx(0.01)
    assert prob.dynamics.noise.joint_additive == 0.05
    np.testing.assert_allclose(np.diag(prob.feedback.Sigma_s), [3.6e-7, 3.6e-7, 2.304e-5, 2.304e-5])
    p0, _ = reaching.hand_kinematics(sys_, prob.m0[:2])
    pT, _ = reaching.hand_kinematics(sys_, [prob.terminal_mean[0], prob.terminal_mean[1]])
    assert np.linalg.norm(pT - p0) == pytest.approx(0.25, abs=1e-3)
    assert prob.constraints == (SdBound("output", 0, 0.004, t_from=0.25), SdBound("output", 1, 0.004, t_from=0.8))
    with pytest.raises(ValueError, match="unknown reaching task 'spiral'"):
        reaching.problem("spiral")
    # the continuations' steps run on the coarse grid and end at the task (the lateral bound from
    # 0.25 s, the field at 200 N/m), which is then solved on its own 10 ms grid
    for task, last in (("obstacle", lambda p: p.constraints == prob.constraints),
                       ("divergent", lambda p: p.dynamics.system.disturbances[0].stiffness == 200.0)):
        _, steps = reaching.continuation(task)
        assert [p.N for _, p in steps] == [reaching.CONTINUATION_NODES] * (len(steps) - 1) + [reaching.N]
        assert last(steps[-2][1]) and last(steps[-1][1]) and steps[-1][0] == steps[-2][0]
    assert reaching.continuation("circle") == (None, [])


def test_the_divergent_field_is_certain_and_pushes_the_hand_away():
    """Task 4: the circle's bounds in a 200 N/m field across the reach, ξ = 1 with certainty; at the
    start (hand on the line x = 0) the field is zero, and a hand 1 cm off the line is pushed 2 N
    further off: the qacc the model gets equals M⁻¹ Jᵀ F with F = (2 N, 0)."""
    sys_ = reaching.system("divergent")
    prob = reaching.problem("divergent", sys_=sys_)
    assert prob.xi.mean == pytest.approx([1.0]) and np.all(prob.xi.cov == 0)
    assert prob.constraints == reaching.TASKS["circle"]
    m = sys_.model
    x = prob.m0.copy()
    f0, _ = sys_.evaluate(np.zeros(2), np.stack([x, x]), np.zeros((2, sys_.nu)), np.array([[0.0], [1.0]]))
    np.testing.assert_allclose(f0[1], f0[0], atol=1e-6)  # on the line (x = −5e-10 m): no force
    # move the hand 1 cm to +x (a small joint step along the Jacobian's pseudo-inverse)
    _, (J,) = reaching.hand_kinematics(sys_, x[:sys_.nq])
    x[:sys_.nq] += np.linalg.pinv(J) @ np.array([0.01, 0.0])
    p, (J,) = reaching.hand_kinematics(sys_, x[:sys_.nq])
    f, _ = sys_.evaluate(np.zeros(2), np.stack([x, x]), np.zeros((2, sys_.nu)), np.array([[0.0], [1.0]]))
    d = mujoco.MjData(m)
    d.qpos[:] = x[:sys_.nq]
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    expected = np.linalg.solve(M, J.T @ np.array([200.0 * p[0, 0], 0.0]))
    assert p[0, 0] == pytest.approx(0.01, rel=1e-2)
    np.testing.assert_allclose((f[1] - f[0])[sys_.nq:2 * sys_.nq], expected, rtol=1e-6)


@pytest.mark.slow
def test_circle_reach_holds_its_bound_and_the_replay_agrees():
    """The circle: converged; the bound is active (predicted hand sd at T = 0.4 cm on both axes, to
    Ipopt's tolerance); 1000 trials find each sd within 10 % (issue 12's bar); feedback carries part
    of the effort."""
    record, _, _ = reaching.run("circle", rollouts=1000, seed=0)
    assert record["converged"], record["status"]
    np.testing.assert_allclose(record["predicted"]["hand_T_sd_mm"], [4.0, 4.0], rtol=1e-3)
    np.testing.assert_allclose(record["montecarlo"]["hand_T_sd_mm"], record["predicted"]["hand_T_sd_mm"], rtol=0.10)
    assert record["J_fb"] > 0
    # the perturbed reach (100 trials): the mean hand's lateral excursion against its first-order
    # prediction from the plan's closed-loop D (14 % apart, measured), and the corrections oppose the
    # extension: the shoulder and elbow flexors (anterior deltoid, brachialis: 001 Fig 2D) rise,
    # their extensors fall
    perturbed = record["perturbed"]
    assert perturbed["max_lateral_deviation_mm"] == pytest.approx(perturbed["predicted_max_lateral_deviation_mm"],
                                                                  rel=0.2)
    assert perturbed["max_lateral_deviation_mm"] > 10
    peak = perturbed["peak_correction"]
    assert peak["shoulder_flexor"] > 0 and peak["elbow_flexor"] > 0
    assert peak["shoulder_extensor"] < 0 and peak["elbow_extensor"] < 0


@pytest.mark.slow
def test_the_divergent_field_raises_feedback_not_cocontraction():
    """Task 4 through its coarse continuation: converged on the 10 ms grid, the bound active and the
    replay's sd within 10 % (issue 12's bar); against the circle, paper 001's finding: feedback
    effort up (×10.3 measured; at least ×5 asserted) and no joint's co-contraction up by more than a
    quarter (+9 % shoulder, +20 % elbow measured: 001 "without increasing co-contraction", with "a
    small increase … around the elbow")."""
    record, sol, _ = reaching.run("divergent", rollouts=1000, seed=0, perturbed_trials=0)
    assert record["converged"], record["status"]
    assert sol.t.size - 1 == reaching.N
    assert [s["nodes"] for s in record["continuation"]["steps"]][-2:] == [reaching.CONTINUATION_NODES, reaching.N]
    np.testing.assert_allclose(record["predicted"]["hand_T_sd_mm"], [4.0, 4.0], rtol=1e-3)
    np.testing.assert_allclose(record["montecarlo"]["hand_T_sd_mm"], record["predicted"]["hand_T_sd_mm"], rtol=0.10)
    circle_problem = reaching.problem("circle")
    circle = reaching.measures(circle_problem.dynamics.system, circle_problem, reaching.solve_task("circle")[0])
    assert circle["converged"]
    assert record["J_fb"] > 5 * circle["J_fb"]
    for pair in ("shoulder", "elbow"):
        assert record["mean_cocontraction"][pair] < 1.25 * circle["mean_cocontraction"][pair]


def test_a_failed_solve_does_not_replace_a_converged_one(tmp_path, monkeypatch):
    """`python -m usooc_mj.studies.reaching`: a task whose solve fails now, where a converged plan
    is already saved, keeps that plan and its record and writes the failure beside them."""
    from usooc_mj.studies.reaching.__main__ import main

    def plan(converged):
        t = np.linspace(0.0, 0.8, 3)
        return Solution(t=t, m=np.zeros((3, 2)), P=np.zeros((3, 2, 2)), D=np.zeros((3, 2, 1)), u=np.zeros((3, 1)),
                        cost=1.0, converged=converged, solver_status="Solve_Succeeded" if converged else "Failed",
                        iterations=1, solve_time_s=0.0, backend="mujoco", state_names=["a", "b"], control_names=["u"])

    def record(converged):
        return {"task": "circle", "converged": converged, "status": "x", "iterations": 1, "solve_time_s": 0.0,
                "J_ff": 0.0, "J_fb": 0.0, "predicted": {"hand_T_sd_mm": [4.0, 4.0], "hand_x_sd_after_obstacle_mm": 4.0},
                "mean_cocontraction": {"shoulder": 0.0, "elbow": 0.0, "biarticular": 0.0}, "gain_norm": [0.0]}

    outcomes = iter([True, False])  # the first run converges, the second fails

    def run(task, *args):
        converged = next(outcomes)
        return record(converged), plan(converged), None, None

    monkeypatch.setattr(reaching, "run", run)
    for _ in range(2):
        main(["--task", "circle", "--out", str(tmp_path)])
    assert Solution.load(tmp_path / "circle.solution.npz").converged
    assert not Solution.load(tmp_path / "circle.failed.solution.npz").converged
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["circle"]["converged"] and not summary["circle.failed"]["converged"]
