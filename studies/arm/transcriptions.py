"""Fig 4 both ways: the stiffness index and the co-contraction against α under Problem 1 and under
the mixture (one mean and covariance per value of ξ), side by side, with the R² of Fig 4C's log fit
and of a straight line in α(1 − α) for each.

    python -m usooc_mj.studies.arm.transcriptions PROBLEM1_FOLDER MIXTURE_FOLDER [--out FILE.png]

PROBLEM1_FOLDER from `usooc study arm`, MIXTURE_FOLDER from `usooc study arm --transcription
mixture`. Writes fig4_transcriptions.png in MIXTURE_FOLDER by default, and prints per transcription
and measure the converged α, the log fit a + b ln α(1 − α) and both R² over the interior α; per
transcription how its replays hold against its predictions over the converged α (`replay_summary`:
the hand's sd ratio at T on each axis, how many α lie within 10 %, the largest distance of the
sampled mean hand from the predicted one, the largest backward excursion of the mean path); then per
α both sweeps' iterations, solve time, cost, the two measures, and the hand's sd at T predicted
against replayed (x lateral, y forward; `arm.replay_check`). These are the figures that
tests/test_arm_study.py once asserted as strict expected failures (issue 39).
Whether Fig 4C's log shape appears is a result to read, not a target (README, "Mixture").
"""

import argparse
from pathlib import Path

import numpy as np

from usooc_mj.results import StudyResults
from usooc_mj.studies import arm

MEASURES = (("mean_stiffness", "stiffness index: mean a_f + a_e"),
            ("mean_cocontraction", "co-contraction: mean min(a_f, a_e)"))


# the per-α table's columns: each a record's key and its format, "A / B" for the two sweeps
COLUMNS = (("iterations", "d"), ("solve_time_s", ".0f"), ("cost", ".6g"), ("mean_stiffness", ".4f"),
           ("mean_cocontraction", ".4f"))


def _cell(record, column):
    """A record's value of `column` (key, format), or — where the α did not converge."""
    key, spec = column
    return format(record[key], spec) if record["converged"] else "—"


def _hand_sd(record, axis):
    """The hand's sd at T on `axis` (0: x, 1: y) as "predicted / replayed" in mm, or —."""
    if not record["converged"]:
        return "—"
    mc = record["montecarlo"]
    return f"{mc['hand_T_sd_predicted_mm'][axis]:.1f} / {mc['hand_T_sd_mm'][axis]:.1f}"


def fits(results: StudyResults, key: str):
    """(α (n,), values (n,), log fit (a, b, R²), line fit (a, b, R²)) of the record key over the
    converged α, the fits over the interior ones (`arm.log_fit`, `arm.line_fit`)."""
    done = sorted((r for r in results.records if r["converged"]), key=lambda r: r["alpha"])
    alphas, y = np.array([r["alpha"] for r in done]), np.array([r[key] for r in done])
    inner = (alphas > 0) & (alphas < 1)
    var = alphas[inner] * (1 - alphas[inner])
    return alphas, y, arm.log_fit(var, y[inner]), arm.line_fit(var, y[inner])


def shape(records, key: str, slack: float = 0.1):
    """Fig 4C's shape of the record key over the converged `records`: rises, whether on each branch
    (α from 0 up to 0.5, and from 1 down to 0.5) the measure, in order of rising α(1 − α), ends above
    where it starts and never falls below its running maximum by more than `slack` of the branch's
    rise (the solves are local and the paper reports some hysteresis); b, r2_log, the log fit
    a + b ln α(1 − α) over the interior α and its R²; r2_line, the R² of a line in α(1 − α)."""
    rec = {r["alpha"]: r[key] for r in records if r.get("converged", True)}
    rises = True
    for branch in (sorted(a for a in rec if a <= 0.5), sorted((a for a in rec if a >= 0.5), reverse=True)):
        y = np.array([rec[a] for a in branch])
        rise = y.max() - y[0]
        rises &= bool(rise > 0 and np.max(np.maximum.accumulate(y) - y) <= slack * rise)
    inner = sorted(a for a in rec if 0 < a < 1)
    var, y = np.array([a * (1 - a) for a in inner]), np.array([rec[a] for a in inner])
    _, b, r2_log = arm.log_fit(var, y)
    return {"rises": rises, "b": b, "r2_log": r2_log, "r2_line": arm.line_fit(var, y)[2]}


def replay_summary(results: StudyResults):
    """Over the converged α of `results`: (number converged, per axis (x, y) the (min, max) of the
    sampled/predicted hand sd at T and how many α lie within 10 %, the largest hand_T_error_mm, the
    largest hand_backward_mm)."""
    done = [r for r in results.records if r["converged"]]
    ratios = np.array([np.divide(r["montecarlo"]["hand_T_sd_mm"], r["montecarlo"]["hand_T_sd_predicted_mm"])
                       for r in done])
    axes = [(ratios[:, i].min(), ratios[:, i].max(), int(np.sum(np.abs(ratios[:, i] - 1) <= 0.1))) for i in (0, 1)]
    return (len(done), axes, max(r["montecarlo"]["hand_T_error_mm"] for r in done),
            max(r["hand_backward_mm"] for r in done))


def draw(sweeps, path):
    """Two panels per measure of `MEASURES`: against α, and against α(1 − α) with each sweep's log
    fit, each α a sweep did not converge marked on the axis; sweeps: (label, StudyResults) pairs.
    Returns the Figure (figures.save_figure)."""
    from usooc_mj.figures import mark_failed, save_figure

    plt = arm._pyplot()
    fig, axes = plt.subplots(2, len(MEASURES), figsize=(6.2 * len(MEASURES), 8), layout="constrained", squeeze=False)
    for col, (key, label) in enumerate(MEASURES):
        for (name, results), color in zip(sweeps, ("C0", "C3")):
            alphas, y, (a, b, r2_log), (_, _, r2_line) = fits(results, key)
            axes[0, col].plot(alphas, y, "o-", ms=4, color=color, label=name)
            var = alphas * (1 - alphas)
            axes[1, col].scatter(var, y, color=color, s=16, label=f"{name}: R² log {r2_log:.3f}, line {r2_line:.3f}")
            xs = np.linspace(var[var > 0].min(), 0.25, 200)
            axes[1, col].plot(xs, a + b * np.log(xs), color=color, lw=1)
            failed = [r for r in results.records if not r["converged"]]
            for row, x in enumerate((lambda a: a, lambda a: a * (1 - a))):
                mark_failed(axes[row, col], failed, x, name=name, color=color)
        for row, xlabel in enumerate(("disturbance probability α", "α(1 − α)")):
            ax = axes[row, col]
            ax.set_xlabel(xlabel)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        axes[0, col].set_title("AB"[col], loc="left", fontweight="bold")
        axes[1, col].set_title("CD"[col] + "  with the log fit a + b ln α(1 − α)", loc="left", fontweight="bold")
    fig.suptitle(f"{sweeps[0][1].study}: impedance against α under Problem 1 and under the mixture (Fig 4A-C both ways)")
    return save_figure(fig, path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem1", type=Path, help="the arm sweep's folder under Problem 1")
    parser.add_argument("mixture", type=Path, help="the arm sweep's folder under the mixture")
    parser.add_argument("--out", type=Path, help="the figure (default MIXTURE/fig4_transcriptions.png)")
    args = parser.parse_args(argv)
    sweeps = (("Problem 1", StudyResults(args.problem1)), ("mixture", StudyResults(args.mixture)))
    print("| transcription | measure | converged | log fit a, b | R² log | R² line | better fit | rises on both branches |")
    print("|---|---|---|---|---|---|---|---|")
    for name, results in sweeps:
        for key, _ in MEASURES:
            alphas, _, (a, b, r2_log), (_, _, r2_line) = fits(results, key)
            rises = shape(results.records, key)["rises"]
            print(f"| {name} | {key} | {len(alphas)}/{len(results.records)} | {a:.4g}, {b:.4g} | {r2_log:.3f} "
                  f"| {r2_line:.3f} | {'log' if r2_log > r2_line else 'line'} | {'yes' if rises else 'no'} |")
    print()
    print("| transcription | converged | hand sd x replayed/predicted, min-max (within 10 %) "
          "| hand sd y, min-max (within 10 %) | largest mean hand offset (mm) | largest backward excursion (mm) |")
    print("|---|---|---|---|---|---|")
    for name, results in sweeps:
        n, axes, offset, backward = replay_summary(results)
        cells = [f"{lo:.3f}-{hi:.3f} ({k}/{n})" for lo, hi, k in axes]
        print(f"| {name} | {n}/{len(results.records)} | {cells[0]} | {cells[1]} | {offset:.2f} | {backward:.2f} |")
    print()
    print("| α | iterations | solve s | cost | index a_f + a_e | co-contraction | hand sd x predicted / replayed (mm) "
          "| hand sd y predicted / replayed (mm) |")
    print("|---|---|---|---|---|---|---|---|")
    for alpha in sweeps[0][1].alphas:
        records = [results.record(alpha) for _, results in sweeps]
        cells = [" / ".join(_cell(r, column) for r in records) for column in COLUMNS]
        cells += ["; ".join(_hand_sd(r, axis) for r in records) for axis in (0, 1)]
        print(f"| {alpha:.4f} | " + " | ".join(cells) + " |")
    out = args.out or args.mixture / "fig4_transcriptions.png"
    draw(sweeps, out)
    print(f"figure: {out}")


if __name__ == "__main__":
    main()
