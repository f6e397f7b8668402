"""The study figure: impedance against α (Fig 6C-D of Berret et al. 2024) and predicted against
Monte Carlo spread of the task variable over time."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .results import StudyResults  # noqa: E402
from .study import VARIABLES  # noqa: E402


ACTIVATION_SUM_LABEL = "mean activation sum a_f + a_e (stiffness index)"


def axis_label(panel, records) -> str:
    """What a panel's axis plots: its label, unless it claims a joint stiffness in N·m/rad for
    `mean_stiffness` while the records' mean_stiffness is the antagonists' activation sum (a plant
    with stiffness="activation_sum" copies mean_activation_sum into it), then ACTIVATION_SUM_LABEL."""
    done = [r for r in records if r.get("converged")]
    if panel.key == "mean_stiffness" and "N·m/rad" in panel.label and done and all(
            r.get("mean_activation_sum") == r.get("mean_stiffness") != r.get("mean_joint_stiffness") for r in done):
        return ACTIVATION_SUM_LABEL
    return panel.label


def mark_failed(ax, failed, x=lambda a: a, name: str = "", color: str = "C3") -> None:
    """Mark each α of `failed` (records that did not converge) on an axis against α (or x(α)): a
    cross on the axis' floor with the α in the legend (after `name`, where a panel holds several
    sweeps), so that a failed α is seen."""
    if not failed:
        return
    xs = [x(r["alpha"]) for r in failed]
    ax.plot(xs, [0.0] * len(xs), "x", color=color, ms=9, mew=2, clip_on=False, transform=ax.get_xaxis_transform(),
            label=f"{name} not converged: ".lstrip() + ", ".join(f"{r['alpha']:g}" for r in failed))
    ax.legend(fontsize=7)


def study_figure(results: StudyResults, path, panels, outcome_state: str, label: str, max_columns: int = 6,
                 variable: str = "alpha"):
    """Write the figure to `path` (PNG): top row the `panels` (usooc_mj.study.Panel: a record key
    against the swept value or ξ's variance, `variable` a key of study.VARIABLES) over the converged
    α, each α that failed marked on the axis (`mark_failed`), each axis named by `axis_label`; below,
    for up to `max_columns` converged α spread over the sweep, in α order, predicted m ± sd (line,
    band) against Monte Carlo mean ± sd (dashed, dotted) of `outcome_state` over time, and the two
    standard deviations themselves, with the disturbance's onset marked; the title names the study
    and its model file (an edited model's own name)."""
    var = VARIABLES[variable]
    records = sorted(results.records, key=lambda r: r["alpha"])  # α order, whatever the solve order
    done = [r for r in records if r["converged"]]
    failed = [r for r in records if not r["converged"]]
    alphas = np.array([r["alpha"] for r in done])
    shown = [done[i] for i in sorted(set(np.linspace(0, len(done) - 1, min(max_columns, len(done))).round().astype(int)))]
    fig = plt.figure(figsize=(3.2 * max(len(panels), len(shown), 3), 9.0), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[1, 2])
    for ax, panel in zip(np.atleast_1d(top.subplots(1, len(panels))), panels):
        x = alphas if panel.x == "alpha" else var.variance(alphas)
        ax.plot(x, [r[panel.key] for r in done], "o-" if len(done) < 15 else ".-", color="k")
        mark_failed(ax, failed, (lambda a: a) if panel.x == "alpha" else var.variance)
        ax.set_xlabel(var.label if panel.x == "alpha" else var.variance_label)
        ax.set_ylabel(axis_label(panel, records))
        ax.grid(alpha=0.3)
    inputs = results.summary.get("inputs", {})
    model = f" ({Path(inputs['model']).name})" if inputs.get("model") else ""
    failed_values = ", ".join(format(r["alpha"], "g") for r in failed)
    failures = f"; not converged at {var.symbol} = {failed_values}" if failed else ""
    top.suptitle(f"{results.study}{model}: optimal feedforward strategy against {var.symbol}{failures}")
    onset = inputs.get("disturbance_onset_s")
    grid = bottom.subplots(2, max(1, len(shown)), sharey="row", sharex=True, squeeze=False)
    axes, sd_axes = grid[0], grid[1]
    for ax, ax_sd, r in zip(axes, sd_axes, shown):
        sol, mc = results.solution(r["alpha"]), results.montecarlo(r["alpha"])
        i = sol.state_names.index(outcome_state)
        m, sd = sol.m[:, i], sol.sd(i)
        ax.fill_between(sol.t, m - sd, m + sd, color="C0", alpha=0.3, label="predicted ± sd")
        ax.plot(sol.t, m, color="C0")
        mc_sd = np.sqrt(mc.cov[:, i, i])
        ax.plot(mc.t, mc.mean[:, i], "--", color="C3", label=f"Monte Carlo ({mc.n}) ± sd")
        ax.plot(mc.t, mc.mean[:, i] + mc_sd, ":", color="C3")
        ax.plot(mc.t, mc.mean[:, i] - mc_sd, ":", color="C3")
        ax.set_title(f"{var.symbol} = {r['alpha']:g}")
        ax.grid(alpha=0.3)
        ax_sd.plot(sol.t, sd, color="C0", label="predicted √P")
        ax_sd.plot(mc.t, mc_sd, "--", color="C3", label="Monte Carlo sd")
        ax_sd.set_xlabel("t (s)")
        ax_sd.grid(alpha=0.3)
        if onset:  # ξ acts from its onset on (a disturbance acting from t = 0 is not marked)
            for a in (ax, ax_sd):
                a.axvline(onset, color="0.4", ls="--", lw=0.8)
            ax.text(onset, 1.0, " ξ onset", transform=ax.get_xaxis_transform(), va="top", fontsize=8, color="0.3")
    axes[0].set_ylabel(label)
    sd_axes[0].set_ylabel(f"sd of {label}")
    axes[0].legend(loc="lower right", fontsize=8)
    sd_axes[0].legend(loc="upper left", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
