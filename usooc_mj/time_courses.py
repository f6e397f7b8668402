"""The time courses of a sweep: per α, what the plan commands and what its replay does over [0, T].

`time_course_figure(results, path)` draws, for up to MAX_COLUMNS converged α spread over the sweep
(`shown_alphas`), one column per α with these rows:

    commands        each actuator's command u(t) (the feedforward part for a plan with feedback); a
                    muscle commanded by pulses (usooc_mj.dynamics.pulsed) as its duty-averaged command
                    duty·high + (1 − duty)·low, with its high and low commands (PulsedMuscles.commands)
    activations     each activation's predicted mean ± sd (the solution's m and √P) against the Monte
                    Carlo's mean ± sd
    outcome         the outcome's predicted mean ± sd against the Monte Carlo's
    co-contraction  min(a_f, a_e) of each antagonist pair (usooc_mj.metrics.cocontraction) at the
                    plan's mean and at the replay's mean activations

with the disturbance's onset marked on every row. What a study cannot show (a symbolic model has no
activations or antagonists; a study that cannot be built here gives no pulsed commands) is said on
the row itself. `usooc study` writes it as time_courses.png; `usooc report` shows it.
"""

import dataclasses
import textwrap
from pathlib import Path
from typing import List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import metrics  # noqa: E402
from .figures import save_figure  # noqa: E402
from .results import StudyResults  # noqa: E402
from .study import VARIABLES  # noqa: E402

MAX_COLUMNS = 6
ROWS = ("commands", "activations", "outcome", "co-contraction")


def shown_alphas(results: StudyResults, max_columns: int = MAX_COLUMNS) -> List[float]:
    """The converged α the figure shows, in α order: all of them when there are at most
    `max_columns`, else `max_columns` spread evenly over them, the first and the last included."""
    done = sorted(r["alpha"] for r in results.records if r.get("converged"))
    if not done:
        return []
    picks = np.linspace(0, len(done) - 1, min(max_columns, len(done))).round().astype(int)
    return [done[i] for i in sorted(set(picks))]


@dataclasses.dataclass
class _Context:
    """What the figure needs of the study beyond its results folder: the MJCF system (None for a
    symbolic model), its antagonist pairs, the problem's dynamics where the plan's controls are pulsed
    commands, what the sweep varies (a key of usooc_mj.study.VARIABLES), and why any of these is
    missing (shown on the figure)."""

    system: object = None
    antagonists: Sequence = ()
    pulsed: object = None
    variable: str = "alpha"
    note: str = ""


def _context(results: StudyResults, pulsed: bool) -> _Context:
    """The study built again from what its results recorded (its source or name, model, backend,
    grid); a _Context with only a note when it cannot be."""
    inputs = results.summary.get("inputs", {})
    try:
        study = results.built_study()
        model = Path(inputs["model"]) if inputs.get("model") else None
        plant = study.plant(model)
        dynamics = None
        if pulsed:
            dynamics = study.problem(results.records[0]["alpha"], inputs.get("backend", study.backends[0]), model,
                                     inputs.get("nodes", study.nodes), inputs.get("noise_free", False)).dynamics
        return _Context(getattr(plant, "system", None), tuple(getattr(plant, "antagonists", ())), dynamics,
                        study.variable)
    except Exception as err:  # the figure shows what the folder alone holds, and says why
        return _Context(note=f"the study could not be built here ({type(err).__name__}: {err})")


def _is_pulsed(solution) -> bool:
    return any(name.endswith(":duty") for name in solution.control_names)


def command_courses(solution, pulsed=None) -> List[dict]:
    """Each actuator's command over the solution's grid, as {"name", "command" (K,), "high", "low"
    (K,) or None}: the plan's controls u as they are, or for a plan of pulsed muscles (controls
    "name:above/below/duty") with `pulsed` its PulsedMuscles dynamics, each muscle's duty-averaged
    command duty·high + (1 − duty)·low and its high and low commands (PulsedMuscles.commands at the
    mean state), the other actuators' controls as they are. Units: the actuators' ctrl."""
    if not _is_pulsed(solution):
        return [{"name": n, "command": solution.u[:, j], "high": None, "low": None}
                for j, n in enumerate(solution.control_names)]
    high, low, duty = pulsed.commands(solution.m, solution.u)
    which = {int(j): k for k, j in enumerate(pulsed.pulsed)}
    out = []
    for j, name in enumerate(pulsed.inner.control_names):
        if j in which:
            d = duty[:, which[j]]
            out.append({"name": name, "command": d * high[:, j] + (1 - d) * low[:, j], "high": high[:, j],
                        "low": low[:, j]})
        else:
            out.append({"name": name, "command": high[:, j], "high": None, "low": None})
    return out


def _say(ax, text: str) -> None:
    """Write `text` across an empty axis, its lines wrapped to the axis (what this row cannot show,
    and why), and take its y ticks off."""
    ax.text(0.5, 0.5, "\n".join(textwrap.wrap(text, 34)), transform=ax.transAxes, ha="center", va="center",
            fontsize=8, color="0.3")
    ax.tick_params(axis="y", left=False, labelleft=False)


def _band(ax, t, mean, sd, color, label=None, sampled=False):
    """A mean ± sd: predicted as a line and a shaded band; sampled as a dashed line and dotted edges."""
    if sampled:
        ax.plot(t, mean, "--", color=color, lw=1.2, label=label)
        ax.plot(t, mean + sd, ":", color=color, lw=1.0)
        ax.plot(t, mean - sd, ":", color=color, lw=1.0)
    else:
        ax.fill_between(t, mean - sd, mean + sd, color=color, alpha=0.25, lw=0)
        ax.plot(t, mean, "-", color=color, lw=1.4, label=label)


def _commands(ax, courses, feedback: bool):
    for c, course in enumerate(courses):
        color = f"C{c % 10}"
        ax.plot(course["t"], course["command"], "-", color=color, lw=1.4, label=course["name"])
        if course["high"] is not None:
            ax.plot(course["t"], course["high"], "--", color=color, lw=0.8)
            ax.plot(course["t"], course["low"], ":", color=color, lw=0.8)
    if feedback:
        ax.set_title("feedforward part u_ff: the replay adds K(s − s̄)", fontsize=7, loc="left")


def _activations(ax, sol, mc, system):
    rows = [int(i) for i in system.act_index if i >= 0] if system is not None else []
    if not rows:
        _say(ax, "no activation states in the model" if system is not None else
             "no activations: the model is its own equations (symbolic backend), not an MJCF")
        return
    for c, i in enumerate(rows):
        color = f"C{c % 10}"
        _band(ax, sol.t, sol.m[:, i], sol.sd(i), color, sol.state_names[i])
        _band(ax, mc.t, mc.mean[:, i], np.sqrt(np.clip(mc.cov[:, i, i], 0, None)), color, sampled=True)


def _cocontraction(ax, sol, mc, context: _Context):
    if context.system is None or not context.antagonists:
        _say(ax, "no antagonist pairs" + (": the model is its own equations (symbolic backend)"
                                          if context.system is None and not context.note else " in the study"))
        return
    replayed = dataclasses.replace(sol, m=mc.mean) if mc.mean.shape == sol.m.shape else None
    for c, pair in enumerate(context.antagonists):
        color = f"C{c % 10}"
        ax.plot(sol.t, metrics.cocontraction(context.system, sol, [pair]), "-", color=color, lw=1.4,
                label=f"min({pair[0]}, {pair[1]})")
        if replayed is not None:
            ax.plot(mc.t, metrics.cocontraction(context.system, replayed, [pair]), "--", color=color, lw=1.2)


def time_course_figure(results: StudyResults, path, alphas: Optional[Sequence[float]] = None):
    """Write the time-course figure of the results folder `results` (a StudyResults) to `path` (a PNG
    file, or a binary file object): one column per α of `alphas` (default `shown_alphas`: up to
    MAX_COLUMNS converged α spread over the sweep), rows ROWS as the module's docstring lists them,
    time in s on every x axis, the outcome in its label's unit, activations and commands in the
    actuators' own (dimensionless for a muscle); returns the Figure (figures.save_figure: labels
    wrapped to fit). ValueError when no α converged or `alphas` names one that did not."""
    alphas = shown_alphas(results) if alphas is None else [results.record(a)["alpha"] for a in alphas]
    if not alphas:
        raise ValueError(f"{results.folder}: no α converged, so there are no time courses to draw")
    for a in alphas:
        if not results.record(a).get("converged"):
            raise ValueError(f"{results.folder}: α = {a:g} did not converge; it has no time courses")
    inputs = results.summary.get("inputs", {})
    outcome = inputs.get("outcome") or {}
    solutions = {a: results.solution(a) for a in alphas}
    context = _context(results, any(_is_pulsed(s) for s in solutions.values()))
    var = VARIABLES[context.variable]
    onset = inputs.get("disturbance_onset_s")
    system = context.system
    has_activations = system is not None and bool(np.any(np.asarray(system.act_index) >= 0))
    has_pairs = system is not None and bool(context.antagonists)
    heights = [1.0, 1.0 if has_activations else 0.3, 1.0, 1.0 if has_pairs else 0.3]  # a row that says only
    fig, axes = plt.subplots(len(ROWS), len(alphas), figsize=(max(3.3 * len(alphas), 5.0), 0.4 + 2.35 * sum(heights)),
                             sharex=True, sharey="row", squeeze=False, layout="constrained",  # why it is empty
                             gridspec_kw={"height_ratios": heights})
    for column, alpha in enumerate(alphas):
        sol, mc = solutions[alpha], results.montecarlo(alpha)
        ax_u, ax_a, ax_y, ax_c = axes[:, column]
        ax_u.set_title(f"{var.symbol} = {alpha:g}")
        if _is_pulsed(sol) and context.pulsed is None:
            _say(ax_u, f"pulsed commands not shown: {context.note}")
        else:
            courses = [dict(c, t=sol.t) for c in command_courses(sol, context.pulsed)]
            _commands(ax_u, courses, sol.K is not None)
        _activations(ax_a, sol, mc, context.system)
        state = outcome.get("state")
        if state in sol.state_names:
            i = sol.state_names.index(state)
            _band(ax_y, sol.t, sol.m[:, i], sol.sd(i), "C0", "predicted ± sd")
            _band(ax_y, mc.t, mc.mean[:, i], np.sqrt(np.clip(mc.cov[:, i, i], 0, None)), "C3",
                  f"Monte Carlo ({mc.n}) ± sd", sampled=True)
        else:
            _say(ax_y, "the results record no outcome state")
        _cocontraction(ax_c, sol, mc, context)
        for ax in axes[:, column]:
            ax.grid(alpha=0.3)
            if onset:  # ξ acts from its onset on (one acting from t = 0 is said in the title)
                ax.axvline(onset, color="0.4", ls="--", lw=0.8)
        if onset:
            ax_u.text(onset, 1.0, " ξ onset", transform=ax_u.get_xaxis_transform(), va="top", fontsize=7,
                      color="0.3")
        ax_c.set_xlabel("t (s)")
    pulsed = any(_is_pulsed(s) for s in solutions.values())
    labels = ("command (ctrl)" + ("\n— duty-averaged, -- high, ·· low" if pulsed else ""),
              "activation\n— predicted ± sd, -- Monte Carlo ± sd" if has_activations else "activation",
              outcome.get("label") or outcome.get("state") or "outcome",
              "co-contraction min(a_f, a_e)\n— plan's mean, -- replay's mean" if has_pairs else "co-contraction")
    for ax, label in zip(axes[:, 0], labels):
        ax.set_ylabel(label, fontsize=8)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, ncol=2 if len(ax.get_legend_handles_labels()[0]) > 4 else 1, loc="best")
    model = f" ({Path(inputs['model']).name})" if inputs.get("model") else ""
    when = f"ξ from t = {onset:g} s" if onset else "ξ acts from t = 0"
    transcription = inputs.get("transcription", "usooc")
    mixture = "; predicted moments: the mixture's whole" if transcription == "mixture" else ""
    title = (f"{results.study}{model}: time courses per {var.symbol}, predicted (line, band) against Monte Carlo "
             f"(dashed, dotted); {when}; transcription {transcription}{mixture}")
    fig.suptitle("\n".join(textwrap.wrap(title, int(fig.get_figwidth() * 12))), fontsize=10)
    return save_figure(fig, path, dpi=100, format="png")
