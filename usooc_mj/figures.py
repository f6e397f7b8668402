"""The study figure: impedance against α (Fig 6C-D of Berret et al. 2024) and predicted against
Monte Carlo spread of the task variable over time; and `save_figure`, which every figure of the
package and its studies is written through: it wraps a label, title or suptitle longer than the
room it has (`fit_text`), so that no text runs off the canvas."""

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.text  # noqa: E402
import numpy as np  # noqa: E402

from .results import StudyResults  # noqa: E402
from .study import VARIABLES  # noqa: E402


ACTIVATION_SUM_LABEL = "mean activation sum a_f + a_e (stiffness index)"
FIT_PASSES = 5   # draws of a figure by fit_text: each wrap changes the layout the next measures


def wrap_lines(text: str, lines: int) -> str:
    """`text` (its own line breaks as spaces) on word boundaries in `lines` lines as even as its words
    allow (more where one word is longer than an even share)."""
    words = " ".join(text.split())
    for width in range(max(1, len(words) // lines), len(words) + 1):
        wrapped = textwrap.wrap(words, width, break_long_words=False, break_on_hyphens=False)
        if len(wrapped) <= lines:
            return "\n".join(wrapped)
    return words


def _extent(text, renderer) -> float:
    """A Text artist's length in px along its reading direction."""
    box = text.get_window_extent(renderer)
    return box.height if round(text.get_rotation()) % 180 == 90 else box.width


def fit_text(fig) -> None:
    """Wrap, on word boundaries, every axis label longer than its axis, every axes title wider than
    its axes, and every text of a (sub)figure (suptitle, supxlabel, fig.text) wider (or, turned,
    taller) than that (sub)figure: each into one line more until it fits, measured on the drawn
    figure again after each change of layout (FIT_PASSES draws at most)."""
    written = {}  # Text → its text as written
    for _ in range(FIT_PASSES):
        fig.draw_without_rendering()
        renderer = fig.canvas.get_renderer()
        rooms = []
        for ax in fig.get_axes():
            box = ax.get_window_extent(renderer)
            titles = [c for c in ax.get_children() if isinstance(c, matplotlib.text.Text) and c not in ax.texts]
            rooms += [(ax.xaxis.label, box.width), (ax.yaxis.label, box.height)] + [(t, box.width) for t in titles]
        for sub in [fig, *fig.subfigs]:
            rooms += [(t, sub.bbox.height if round(t.get_rotation()) % 180 == 90 else sub.bbox.width)
                      for t in sub.texts]
        changed = False
        for text, room in rooms:
            if text.get_visible() and text.get_text().strip() and _extent(text, renderer) > room:
                original = written.setdefault(text, text.get_text())
                wrapped = wrap_lines(original, text.get_text().count("\n") + 2)
                if wrapped != text.get_text():
                    text.set_text(wrapped)
                    changed = True
        if not changed:
            return


def save_figure(fig, path, dpi: int = 110, **options):
    """Write `fig` to `path` (PNG, `dpi` dots per inch; `options` go to savefig) after `fit_text`,
    close it to pyplot, and return it (still drawable: e.g. `fig.canvas.draw()`)."""
    fit_text(fig)
    fig.savefig(path, dpi=dpi, **options)
    plt.close(fig)
    return fig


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
    and its model file (an edited model's own name). Returns the Figure (save_figure)."""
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
    return save_figure(fig, path)
