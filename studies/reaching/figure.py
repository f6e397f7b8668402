"""The reaching tasks' figure (`hand_figure`): per task, the hand's mean path and spread as the plan
predicts them against the Monte Carlo replay, and, where the task was replayed perturbed, the
perturbed reach's lateral deviation predicted against sampled. `usooc study reaching` writes it
as figure.png in its folder."""

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from usooc_mj.figures import save_figure  # noqa: E402
from usooc_mj.program_results import ProgramResults  # noqa: E402
from usooc_mj.studies import reaching  # noqa: E402
from usooc_mj.studies.arm import hand_kinematics, keyframe  # noqa: E402

PATHS_DRAWN = 30  # sampled hand paths drawn per task (thin grey)


def _predicted_sd(sys_, solution) -> np.ndarray:
    """The plan's predicted sd (mm) of the hand's (x, y) at every node, (K, 2)."""
    return 1e3 * np.array([reaching.hand_sd(sys_, solution, k) for k in range(len(solution.t))])


def hand_figure(folder, path):
    """Write the figure of the reaching results `folder` (as `usooc study reaching` writes it) to
    `path` (PNG): a column per converged task; top, the hand's mean path (mm: x lateral, y forward)
    predicted by the plan (line, with its sd at T as bars) against the sampled trials (grey, the
    first PATHS_DRAWN), their mean path (dashed) and sd at T (bars), and the target; middle, the
    hand's sd over time (mm), predicted against sampled, with the task's bound (SD_MAX); bottom,
    where the task was replayed perturbed, the mean lateral deviation of the perturbed reach from
    the unperturbed one (mm), sampled against its first-order prediction. ValueError when no task
    converged. Returns the Figure (figures.save_figure)."""
    results = ProgramResults(folder)
    tasks = [task for task, record in results.records.items() if record.get("converged") and "." not in task]
    if not tasks:
        raise ValueError(f"{folder}: no reaching task converged, so there is nothing to draw")
    perturbed = {task: Path(folder) / f"{task}.perturbed.npz" for task in tasks}
    rows = 3 if any(p.is_file() for p in perturbed.values()) else 2
    fig, axes = plt.subplots(rows, len(tasks), figsize=(max(3.6 * len(tasks), 5.0), 3.2 * rows), squeeze=False,
                             layout="constrained")
    for column, task in enumerate(tasks):
        sys_ = reaching.system(task)
        sol, mc = results.solution(task), results.montecarlo(task)
        nq = sys_.nq
        mean = 1e3 * hand_kinematics(sys_, sol.m[:, :nq])[0]
        sd = _predicted_sd(sys_, sol)
        target = 1e3 * hand_kinematics(sys_, keyframe(sys_, "reach_end"))[0][0]
        ax, ax_sd = axes[0, column], axes[1, column]
        if mc is not None:
            hands = 1e3 * reaching._hand_paths(sys_, mc)
            for trial in hands[:PATHS_DRAWN]:
                ax.plot(trial[:, 0], trial[:, 1], color="0.6", lw=0.5, alpha=0.6)
            sampled_mean, sampled_sd = hands.mean(axis=0), hands.std(axis=0, ddof=1)
            ax.plot(sampled_mean[:, 0], sampled_mean[:, 1], "--", color="C3", label=f"sampled mean ({mc.n} trials)")
            ax.errorbar(*sampled_mean[-1], xerr=sampled_sd[-1, 0], yerr=sampled_sd[-1, 1], color="C3", capsize=3,
                        label="sampled sd at T")
            for axis, style in ((0, "x"), (1, "y")):
                ax_sd.plot(mc.t, sampled_sd[:, axis], "--", color=f"C{axis}", label=f"sampled, {style}")
        ax.plot(mean[:, 0], mean[:, 1], "-", color="C0", label="predicted mean")
        ax.errorbar(*mean[-1], xerr=sd[-1, 0], yerr=sd[-1, 1], color="C0", capsize=3, label="predicted sd at T")
        ax.plot(*target, "k+", ms=10, label="target")
        ax.set_title(task)
        ax.set_xlabel("hand x, lateral (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        for axis, style in ((0, "x"), (1, "y")):
            ax_sd.plot(sol.t, sd[:, axis], "-", color=f"C{axis}", label=f"predicted, {style}")
        ax_sd.axhline(1e3 * reaching.SD_MAX, color="0.3", ls=":", lw=1, label="bound 0.4 cm")
        ax_sd.set_xlabel("t (s)")
        for a in (ax, ax_sd):
            a.grid(alpha=0.3)
        if rows == 3:
            ax_p = axes[2, column]
            if perturbed[task].is_file():
                with np.load(perturbed[task]) as z:
                    t, deviation = z["t"], 1e3 * (z["hand_mean"] - z["hand_unperturbed_mean"])[:, 0]
                    predicted = 1e3 * z["hand_predicted_deviation"][:, 0]
                ax_p.plot(t, predicted, "-", color="C0", label="predicted (first order)")
                ax_p.plot(t, deviation, "--", color="C3", label="sampled")
                ax_p.axvspan(reaching.PERTURBATION_ONSET, reaching.PERTURBATION_ONSET + reaching.PERTURBATION_LENGTH
                             + 2 * reaching.PERTURBATION_RAMP, color="0.85", label="perturbation")
            else:
                ax_p.text(0.5, 0.5, "not replayed perturbed", transform=ax_p.transAxes, ha="center", va="center")
            ax_p.set_xlabel("t (s)")
            ax_p.grid(alpha=0.3)
    axes[0, 0].set_ylabel("hand y, forward (mm)")
    axes[1, 0].set_ylabel("hand sd (mm)")
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    if rows == 3:
        axes[2, 0].set_ylabel("perturbed − unperturbed\nmean hand x (mm)")
        axes[2, 0].legend(fontsize=7)
    title = f"reaching ({Path(sys_.model_path).name}): the hand, predicted by the plan against its Monte Carlo replay"
    fig.suptitle("\n".join(textwrap.wrap(title, int(fig.get_figwidth() * 12))), fontsize=10)
    return save_figure(fig, path, dpi=100)
