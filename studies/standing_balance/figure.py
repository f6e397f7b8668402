"""Standing balance's figure (`sway_figure`): the README's table as a figure, the body's sway predicted
against the Monte Carlo replay and the muscles' co-contraction, against the platform's translation
noise, per muscle model. `usooc study standing_balance` writes it as figure.png in its folder."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from usooc_mj.figures import save_figure  # noqa: E402


def sway_figure(rows, path):
    """Write the figure of standing balance's `rows` (as `standing_balance.run` returns them and
    summary.json holds them) to `path` (PNG): against the translation noise σ_SS,trans (m/s²/√Hz, log
    scale), per muscle model, left the sway sd (°) predicted (line) against the Monte Carlo's (± its
    standard error, bars; where the rows were replayed), on a log scale; right the mean activations a_SOL, a_TA and
    their co-contraction min(a_SOL, a_TA). A row that did not converge is marked at the floor.
    Returns the Figure (figures.save_figure). ValueError when no row converged."""
    done = [r for r in rows if r.get("converged")]
    if not done:
        raise ValueError("no standing-balance row converged, so there is nothing to draw")
    fig, (ax_sway, ax_act) = plt.subplots(1, 2, figsize=(10.0, 4.2), layout="constrained")
    models = list(dict.fromkeys(r["model"] for r in rows))
    for c, model in enumerate(models):
        color = f"C{c}"
        mine = sorted((r for r in done if r["model"] == model), key=lambda r: r["translation_sd"])
        x = [r["translation_sd"] for r in mine]
        ax_sway.plot(x, [r["sway_sd_deg"] for r in mine], "o-", color=color, label=f"{model}: predicted")
        replayed = [r for r in mine if "mc_sway_sd_deg" in r]
        if replayed:
            ax_sway.errorbar([r["translation_sd"] for r in replayed], [r["mc_sway_sd_deg"] for r in replayed],
                             yerr=[r["mc_sway_sd_se_deg"] for r in replayed], fmt="s--", color=color, mfc="none",
                             capsize=3, label=f"{model}: Monte Carlo ({replayed[0]['rollouts']} trials) ± SE")
        levels = [r for r in mine if {"cocontraction", "a_sol", "a_ta"} <= set(r)]
        x = [r["translation_sd"] for r in levels]
        ax_act.plot(x, [r["cocontraction"] for r in levels], "o-", color=color, label=f"{model}: min(a_SOL, a_TA)")
        ax_act.plot(x, [r["a_sol"] for r in levels], "^:", color=color, ms=4, label=f"{model}: a_SOL")
        ax_act.plot(x, [r["a_ta"] for r in levels], "v:", color=color, ms=4, label=f"{model}: a_TA")
        failed = [r["translation_sd"] for r in rows if r["model"] == model and not r.get("converged")]
        if failed:
            ax_sway.plot(failed, [0.0] * len(failed), "x", color=color, ms=9, mew=2, clip_on=False,
                         transform=ax_sway.get_xaxis_transform(), label=f"{model}: not converged")
    for ax in (ax_sway, ax_act):
        ax.set_xscale("log")
        ax.set_xlabel("platform translation noise σ_SS,trans (m/s²/√Hz)")
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    ax_sway.set_yscale("log")  # the replay's sway grows by orders of magnitude where trials fall
    ax_sway.set_ylabel("body sway sd (°, log scale)")
    ax_act.set_ylabel("mean activation (dimensionless)")
    fig.suptitle("standing balance: sway predicted by the stationary plan against its Monte Carlo replay, "
                 "and the muscles' co-contraction", fontsize=10)
    return save_figure(fig, path, dpi=100)
