"""`usooc report`: one HTML page of a study's results folder, read as the sweep saved it.

The page (report.html.j2, through Jinja2; docs/report.md says how to read it) shows first whether
the plan holds: per α the outcome's mean and sd at T predicted against sampled, the self-check's sd
ratio and mean offset with their 95 % intervals and a mark where they disagree beyond sampling
(usooc_mj.agreement), then cost, iterations and solve time (an α that failed with its status, never
left out). Below: the other measures in words with their units, those equal to each other folded
into one row and those equal at every α into one line (`measure_columns`); every figure in the
folder (the study's, `usooc validate`'s); the time courses of every converged α (usooc_mj.time_courses:
the folder's time_courses.png and, for the α it leaves out, one drawn here); a still per converged
α with the ghosts' magnification; the videos `usooc render` wrote (renders.json in the folder), with
their poster frames; the inputs (model and its SHA-256, backend, transcription, grid, noise,
disturbance, cost weights, solver options, versions). Figures and stills are embedded as base64
PNG, so the page opens offline and can be moved alone; a video is linked relatively to where the
page is written. A program's folder (reaching, standing balance) gets program.html.j2: its
records predicted against sampled, its figures, stills where it saved trajectories, its records
and their inputs.

Keys are read defensively: a folder from another version or transcription may lack some or have
more, and the page shows what it finds.
"""

import base64
import dataclasses
import io
import json
import os
from pathlib import Path
from typing import Callable, List, Optional

import jinja2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import __version__  # noqa: E402
from . import agreement as A  # noqa: E402
from . import render as R  # noqa: E402
from . import time_courses as TC  # noqa: E402
from .figures import axis_label  # noqa: E402
from .render.cli import RENDERS, panel_from_task  # noqa: E402
from .results import StudyResults  # noqa: E402
from .study import VARIABLES  # noqa: E402

STILL_SIZE = (480, 360)           # px of a still per α in the page
STILL_TRIALS = 20
TIME_COURSES = "time_courses.png"  # the time-course figure `usooc study` writes (usooc_mj.time_courses)
_NOT_MEASURES = {"alpha", "cost", "converged", "solver_status", "iterations", "solve_time_s", "backend", "seed",
                 "files", "predicted", "montecarlo", "wall_time_s", "inputs", "fallback", "fallback_steps",
                 "warm_start_from", "transcription", "agreement"}


def _png_data(path: Path) -> str:
    """A data: URL of the PNG file at `path`."""
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def _array_png_data(image: np.ndarray) -> str:
    """A data: URL of an RGB image (H, W, 3) uint8 as PNG."""
    buf = io.BytesIO()
    plt.imsave(buf, image, format="png")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def _fmt(value, spec=".4g") -> str:
    """A number formatted by `spec`, a list of numbers as theirs joined by ", ", text as it is, '—'
    for None or NaN."""
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
        return ", ".join(_fmt(v, spec) for v in value)
    if value is None or (isinstance(value, float) and value != value):
        return "—"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    return format(value, spec)


def measures_of(records) -> List[str]:
    """The numeric per-α measures the converged records hold (mean_stiffness, …), in record order."""
    keys = {}
    for r in records:
        if r.get("converged"):
            for k, v in r.items():
                if k not in _NOT_MEASURES and isinstance(v, (int, float)) and not isinstance(v, bool):
                    keys[k] = None
    return list(keys)


# The measures a sweep records, in words with their units: the plant's (usooc_mj.plant.MujocoPlant.metrics)
# and the shipped studies' own; a key that extends one ("mean_joint_stiffness_elbow") takes its words.
# STIFFNESS stands for the model's joints' unit (N·m/rad on hinges, N/m on slides).
STIFFNESS = "stiffness"
MEASURE_WORDS = {
    "mean_joint_stiffness": ("mean joint stiffness −∂τ/∂q", STIFFNESS),
    "mean_intrinsic_stiffness": ("mean intrinsic stiffness (the actuators' own part)", STIFFNESS),
    "mean_activation_sum": ("mean activation sum a_f + a_e", "dimensionless"),
    "mean_cocontraction": ("mean co-contraction min(a_f, a_e)", "dimensionless"),
    "window_stiffness": ("joint stiffness −∂τ/∂q in the EMG window", STIFFNESS),
    "window_cocontraction": ("co-contraction min(a_f, a_e) in the EMG window", "dimensionless"),
    "J_ff": ("feedforward effort J_ff", "ctrl²·s"),
    "J_fb": ("feedback effort J_fb", "ctrl²·s"),
    "montecarlo.success_rate": ("share of trials within the target window at T", "0–1"),
    "montecarlo.trials_beyond_joint_limits": ("share of trials beyond a joint limit", "0–1"),
}
_OUTCOME_PARTS = ("n",)  # a record's "montecarlo" entries that are not measures (besides the outcome's)


def stiffness_unit(model) -> Optional[str]:
    """The unit of −∂τ/∂q on the MJCF `model`'s joints: N·m/rad (hinges, balls), N/m (slides), both
    where it has both; None where the model cannot be read (none recorded, a symbolic study)."""
    import mujoco

    try:
        types = set(mujoco.MjModel.from_xml_path(str(model)).jnt_type.tolist())
    except Exception:  # no model file here: the unit is not recorded
        return None
    slide = int(mujoco.mjtJoint.mjJNT_SLIDE)
    return " or ".join((["N·m/rad"] if types - {slide} else []) + (["N/m"] if slide in types else [])) or None


def measure_values(record: dict) -> dict:
    """A converged record's measures by key: its numeric top-level entries (`measures_of`) and its
    replay's own figures ("montecarlo.success_rate", …) other than the outcome's moments."""
    out = {k: record[k] for k in measures_of([record])}
    mc = record.get("montecarlo") or {}
    out.update({f"montecarlo.{k}": v for k, v in mc.items() if k not in _OUTCOME_PARTS
                and not k.endswith(("_T_mean", "_T_sd")) and isinstance(v, (int, float)) and not isinstance(v, bool)})
    return out


def _stiffness_index(records) -> bool:
    """Whether the records' mean_stiffness is the antagonists' activation sum (the plant's stiffness
    "activation_sum", usooc_mj.plant), not the joints' −∂τ/∂q."""
    done = [r for r in records if r.get("converged")]
    return bool(done) and all(r.get("mean_stiffness") == r.get("mean_activation_sum") for r in done)


def measure_words(key: str, records, unit_of_stiffness: Optional[str], panels: Optional[dict] = None) -> tuple:
    """(words, unit) of the measure `key`: MEASURE_WORDS (a key that extends one by "_name" as
    "…, name"; mean_stiffness as whichever of the plant's indices the records show it is), else the
    study's own panel label (`panels`: key → label, usooc_mj.study.Panel through figures.axis_label;
    its unit in its words, unit None), else the key's words and "unit not recorded"."""
    known = dict(MEASURE_WORDS, mean_stiffness=("mean stiffness, the study's index: here a_f + a_e", "dimensionless")
                 if _stiffness_index(records) else ("mean stiffness, the study's index: here −∂τ/∂q", STIFFNESS))
    base = next((k for k in sorted(known, key=len, reverse=True) if key == k or key.startswith(k + "_")), None)
    if base is None and panels and key in panels:
        return panels[key], None
    if base is None:
        return key.split(".")[-1].replace("_", " "), "unit not recorded"
    words, unit = known[base]
    unit = (unit_of_stiffness or "unit not recorded") if unit == STIFFNESS else unit
    suffix = key[len(base) + 1:].replace("_", " ")
    return f"{words}{', ' + suffix if suffix else ''}", unit


def _label(words_units) -> str:
    """Measures that are equal, in words joined by " = ", with their unit once where they share one:
    [("mean joint stiffness", "N·m/rad"), ("mean intrinsic stiffness", "N·m/rad")] →
    "mean joint stiffness = mean intrinsic stiffness (N·m/rad)"."""
    units = {unit for _, unit in words_units}
    if len(units) == 1 and None not in units:
        return " = ".join(words for words, _ in words_units) + f" ({units.pop()})"
    return " = ".join(words + (f" ({unit})" if unit else "") for words, unit in words_units)


def _equal(a, b) -> bool:
    """Whether two lists of numbers (None where a record lacks one) are equal to 1e-9 relative."""
    if [x is None for x in a] != [y is None for y in b]:
        return False
    x, y = (np.array([v for v in values if v is not None], float) for values in (a, b))
    return bool(np.allclose(x, y, rtol=1e-9, atol=1e-12))


def measure_columns(records, words: Callable[[str], tuple]) -> dict:
    """The converged records' measures (`measure_values`) folded: keys whose values are equal at
    every converged α share one column, named by their words joined by " = " (`words(key)`: (words,
    unit), e.g. "mean joint stiffness = mean intrinsic stiffness (N·m/rad)"); a column whose value is the same
    at every converged α (two or more) becomes a line instead. Returns {"columns": [{"keys", "label"}],
    "equal": [{"keys", "label", "value"}]}, in record order."""
    done = [measure_values(r) for r in sorted(records, key=lambda r: r.get("alpha", 0.0)) if r.get("converged")]
    keys = list(dict.fromkeys(k for values in done for k in values))
    series = {k: [values.get(k) for values in done] for k in keys}
    groups = []
    for k in keys:
        group = next((g for g in groups if _equal(series[g[0]], series[k])), None)
        if group is None:
            groups.append([k])
        else:
            group.append(k)
    columns, equal = [], []
    for group in groups:
        joined = _label([words(k) for k in group])
        values = [v for v in series[group[0]] if v is not None]
        if len(done) >= 2 and len(values) == len(done) and np.allclose(values, values[0], rtol=1e-9, atol=1e-12):
            equal.append({"keys": group, "label": joined, "value": values[0]})
        else:
            columns.append({"keys": group, "label": joined})
    return {"columns": columns, "equal": equal}


def _interval_text(value, interval, spec) -> str:
    """'1.02 [0.98, 1.06]': a figure of the self-check with its 95 % interval; '—' where there is none."""
    if value is None or interval is None:
        return "—"
    return f"{format(value, spec)} [{format(interval[0], spec)}, {format(interval[1], spec)}]"


def record_agreement(r: dict, results: Optional[StudyResults] = None, state: Optional[str] = None) -> Optional[dict]:
    """A converged record's self-check (usooc_mj.agreement): its own `agreement`, or, for a record
    written before the sweep kept one, computed now from its Monte Carlo file in `results` (the
    trials' `state` at T against the recorded prediction); None where neither can be had."""
    if not r.get("converged"):
        return None
    if r.get("agreement") is not None:
        return r["agreement"]
    p = r.get("predicted") or {}
    key = next((k[:-7] for k in p if k.endswith("_T_mean")), None)
    if results is None or state is None or key is None or f"{key}_T_sd" not in p:
        return None
    try:
        index = results.solution(r["alpha"]).state_names.index(state)
        final = results.montecarlo(r["alpha"]).final[:, index]
        return A.check(final, p[f"{key}_T_mean"], p[f"{key}_T_sd"])
    except Exception:  # an older or partial folder: the page shows "—"
        return None


def alpha_rows(records, outcome_key: Optional[str], results: Optional[StudyResults] = None,
               outcome_state: Optional[str] = None) -> List[dict]:
    """One row per record, in α order: α, converged, status, iterations, solve time (s), cost,
    `measures` (key → value, `measure_values`), the outcome at T predicted against sampled (mean,
    sd) where the record holds them, and the self-check (`record_agreement`; from `results`' replay
    of `outcome_state` for an older record): `sd_ratio` and `mean_offset_sd` as text with their 95 %
    intervals ('—' where there are none), `disagrees` (usooc_mj.agreement.disagrees) and `agrees`
    (True, False, or None where the prediction has no spread to judge by)."""
    rows = []
    for r in sorted(records, key=lambda r: r.get("alpha", float("inf"))):
        p, mc = r.get("predicted") or {}, r.get("montecarlo") or {}
        key = outcome_key or next((k[:-7] for k in p if k.endswith("_T_mean")), None)
        check = record_agreement(r, results, outcome_state) or {}
        rows.append({"alpha": r.get("alpha"), "converged": bool(r.get("converged")),
                     "status": r.get("solver_status", "—"), "iterations": r.get("iterations"),
                     "solve_time_s": r.get("solve_time_s"), "cost": r.get("cost"),
                     "measures": measure_values(r) if r.get("converged") else {},
                     "predicted_mean": p.get(f"{key}_T_mean"), "predicted_sd": p.get(f"{key}_T_sd"),
                     "sampled_mean": mc.get(f"{key}_T_mean"), "sampled_sd": mc.get(f"{key}_T_sd"),
                     "trials": mc.get("n"), "warm_start_from": r.get("warm_start_from"),
                     "sd_ratio": _interval_text(check.get("sd_ratio"), check.get("sd_ratio_interval"), ".3f"),
                     "mean_offset_sd": _interval_text(check.get("mean_offset_sd"),
                                                      check.get("mean_offset_sd_interval"), "+.3f"),
                     "disagrees": A.disagrees(check), "agrees": check.get("agrees")})
    return rows


def _weights(matrix, names) -> str:
    """The non-zero entries of a weight matrix (or vector) by the names of its rows: 'a: 1, b: 0.1'."""
    if matrix is None:
        return "—"
    a = np.asarray(matrix, float)
    diag = np.diag(a) if a.ndim == 2 else a
    off = a.ndim == 2 and np.any(a - np.diag(diag))
    items = [f"{n}: {v:g}" for n, v in zip(names, diag) if v]
    return (", ".join(items) or "0") + (" (and off-diagonal terms)" if off else "")


def describe(value) -> str:
    """A disturbance, profile or constraint in words: a dataclass as Name(field=value, …) with
    functions by their name and numbers to 4 significant digits."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = ", ".join(f"{f.name}={describe(getattr(value, f.name))}" for f in dataclasses.fields(value))
        return f"{type(value).__name__}({fields})"
    if callable(value):
        return getattr(value, "__name__", type(value).__name__)
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(describe(v) for v in value) + "]"
    return repr(value)


def resolved(results: StudyResults) -> tuple:
    """(the Study of the results folder, built again from its recorded source or name, "") or
    (None, why it cannot be built here)."""
    try:
        return results.built_study(), ""
    except Exception as err:  # a study file moved away, a module gone: the page shows less and says why
        return None, f"the study could not be built again here ({type(err).__name__}: {err})"


def problem_inputs(results: StudyResults) -> dict:
    """What the recorded inputs leave out, from the study's problem built again for the first α:
    ξ's distribution, what ξ does (the disturbances), T and the cost weights by state and control
    name; {"unavailable": reason} when the study cannot be built here."""
    inputs = results.summary.get("inputs", {})
    records = results.records
    study, why = resolved(results)
    if study is None:
        return {"unavailable": why}
    try:
        model = inputs.get("model")
        alpha = records[0]["alpha"]
        problem = study.problem(alpha, inputs.get("backend", study.backends[0]), Path(model) if model else None,
                                inputs.get("nodes", study.nodes), inputs.get("noise_free", False))
        sol = results.solution(alpha)
    except Exception as err:  # any failure only means the page shows less; say why
        return {"unavailable": f"the study could not be built again here ({type(err).__name__}: {err})"}
    cost = problem.cost
    system = getattr(problem.dynamics, "system", None)
    disturbances = [describe(d) for d in getattr(system, "disturbances", ())] or ["— (symbolic model: its own equations)"]
    return {"xi": f"{type(problem.xi).__name__} (the swept value: {getattr(problem.xi, 'swept', 'alpha')})",
            "disturbances": disturbances, "T": float(problem.T), "N": int(problem.N),
            "effort R": _weights(cost.R, sol.control_names), "terminal Qf": _weights(cost.Qf, sol.state_names),
            "running Q": _weights(cost.Q, sol.state_names), "target r": _weights(cost.r, sol.state_names),
            "outputs Wy": "—" if cost.Wy is None else _weights(cost.Wy, [f"y{i}" for i in range(len(cost.Wy))]),
            "feedback": "none (open loop)" if problem.feedback is None else "planned gains K (usooc_mj.feedback)",
            "constraints": [describe(c) for c in problem.constraints]}


def _drawn_stills(model: Path, panels: dict, log: Callable[[str], None]) -> dict:
    """{key: {"src": data URL of the still at T, "trials": ghosts drawn, "spread": the factor their
    deviations from the mean are drawn enlarged by}} of the Panels `panels` ({key: Panel}) of the
    MJCF `model`, framed together, their captions placed off the moving bodies and drawn with one
    spread (the largest `auto_spread` asks of any), as `usooc render` does (`render.frame_and_place`),
    so that the stills compare."""
    stills = {}
    with R.Renderer(model, *STILL_SIZE) as renderer:
        shown, _ = R.frame_and_place(renderer, list(panels.values()))
        for key, panel in zip(panels, shown):
            log(f"still: {key}")
            image = next(R.iter_frames(model, panel, [float(panel.t[-1])], renderer=renderer))
            stills[key] = {"src": _array_png_data(image), "spread": panel.spread,
                           "trials": 0 if panel.trial_qpos is None else len(panel.trial_qpos)}
    return stills


def _stills(results: StudyResults, rows, log: Callable[[str], None]):
    """(α → still, `_drawn_stills`, a note) for the converged α of a sweep, drawn by usooc_mj.render;
    no stills and a note saying why when the model cannot be drawn here (no OpenGL, no model file)."""
    if not results.summary.get("inputs", {}).get("model"):
        return {}, "no stills: the study's model is its own equations (symbolic backend), not an MJCF to draw"
    done = [row["alpha"] for row in rows if row["converged"]]
    if not done:
        return {}, "no stills: no value converged"
    try:
        panels = {a: R.panel_from_results(results, a, min(STILL_TRIALS, results.montecarlo(a).n)) for a in done}
        return _drawn_stills(R.resolve_model(results), panels, log), ""
    except Exception as err:  # no GL, no model: the page says so instead
        return {}, f"no stills: {type(err).__name__}: {err}"


def _task_stills(folder: Path, log: Callable[[str], None]):
    """(task → still, `_drawn_stills`, a note) for the converged tasks of a program's folder that saved
    their trajectories (reaching; usooc_mj.program_results); none and a note saying why elsewhere."""
    from .program_results import ProgramResults

    try:
        results = ProgramResults(folder)
        tasks = [t for t, r in results.records.items() if r.get("converged") and "." not in t]
        if not tasks:
            return {}, "no stills: no task converged"
        panels = {}
        for task in tasks:
            replay = results.montecarlo(task)
            panels[task] = panel_from_task(results, task, 0 if replay is None else min(STILL_TRIALS, replay.n))
        return _drawn_stills(R.resolve_model(results), panels, log), ""
    except Exception as err:  # standing balance saves no trajectories; no GL: the page says so
        return {}, f"no stills: {type(err).__name__}: {err}"


def _figures(folder: Path) -> List[dict]:
    """Every PNG figure in the folder but the time courses (`_time_courses` shows them): the study's
    figure first, `usooc validate`'s last."""
    order = lambda p: (p.name != "figure.png", p.name.startswith("validation"), p.name)  # noqa: E731
    return [{"name": p.name, "src": _png_data(p)} for p in sorted(folder.glob("*.png"), key=order)
            if p.name != TIME_COURSES]


def _time_courses(results: StudyResults, log: Callable[[str], None]) -> tuple:
    """([{"name", "src" (data URL), "alphas"}], a note): the time courses of every converged α —
    the folder's time_courses.png (`usooc study` writes it: usooc_mj.time_courses.shown_alphas),
    and for each α it leaves out (more α than it has columns, or a folder written before it) the
    figure drawn here, MAX_COLUMNS α at a time; a note saying why where one cannot be drawn."""
    done = sorted(r["alpha"] for r in results.records if r.get("converged"))
    figures, shown = [], []
    if (results.folder / TIME_COURSES).is_file():
        shown = TC.shown_alphas(results)
        figures.append({"name": TIME_COURSES, "src": _png_data(results.folder / TIME_COURSES), "alphas": shown})
    missing = [a for a in done if a not in shown]
    try:
        for start in range(0, len(missing), TC.MAX_COLUMNS):
            alphas = missing[start:start + TC.MAX_COLUMNS]
            log(f"time courses: α = {', '.join(format(a, 'g') for a in alphas)}")
            buffer = io.BytesIO()
            TC.time_course_figure(results, buffer, alphas)
            figures.append({"name": "time courses (drawn for this page)", "alphas": alphas,
                            "src": "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()})
    except Exception as err:  # an older or partial folder: the page shows what it has and says why
        return figures, f"the time courses of α = {missing} could not be drawn: {type(err).__name__}: {err}"
    return figures, ""


def _videos(folder: Path, page: Path) -> List[dict]:
    """The videos `usooc render` recorded in renders.json that still exist, linked relatively to `page`,
    each with its poster frame ("poster", linked the same way) where the entry names one that exists."""
    record = folder / RENDERS
    try:
        entries = json.loads(record.read_text()) if record.is_file() else []
    except json.JSONDecodeError:
        entries = []
    out = []
    for entry in entries:
        path = Path(entry.get("path", ""))
        if entry.get("kind") == "video" and path.is_file():
            poster = Path(entry["poster"]) if entry.get("poster") else None
            out.append({"href": os.path.relpath(path.resolve(), page.resolve().parent),
                        "poster": os.path.relpath(poster.resolve(), page.resolve().parent)
                        if poster is not None and poster.is_file() else None,
                        "alphas": entry.get("alphas", []), "name": path.name})
    return out


def _flat(record: dict, prefix: str = "") -> dict:
    """A record's numbers, text and short lists of numbers by key path ("montecarlo.hand_T_sd_mm"),
    one level of nesting deep, the bulky entries (inputs, continuation steps, long lists) left out."""
    out = {}
    for key, value in record.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and not prefix and key not in ("inputs", "continuation"):
            out.update(_flat(value, f"{name}."))
        elif isinstance(value, (int, float, str, bool)) or value is None:
            out[name] = value
        elif isinstance(value, list) and len(value) <= 4 and all(isinstance(v, (int, float)) for v in value):
            out[name] = ", ".join(_fmt(v) for v in value)
    return out


def program_rows(summary) -> List[dict]:
    """The records of a study that is not a sweep (usooc_mj.registry.Program): reaching's summary is
    {task: record}, standing balance's a list of rows; each as {"name", "converged", "status",
    "values" (`_flat`), "checks" (`predicted_against_sampled`)}."""
    return [{"name": name, "converged": bool(r.get("converged")), "status": r.get("status") or r.get("solver_status"),
             "values": _flat(r), "checks": predicted_against_sampled(r)}
            for name, r in _program_items(summary) if isinstance(r, dict)]


UNIT_SUFFIXES = (("_deg_s", "°/s"), ("_mm", "mm"), ("_deg", "°"), ("_Nm", "N·m"), ("_s", "s"))  # of a key's name


def quantity_words(key: str) -> str:
    """A program's record key in words with the unit its name ends in: "hand_T_sd_mm" → "hand T sd
    (mm)", "sway_sd_deg" → "sway sd (°)"; a key without such an ending in words alone."""
    unit = next(((suffix, u) for suffix, u in UNIT_SUFFIXES if key.endswith(suffix)), None)
    stem = key[:-len(unit[0])] if unit else key
    return stem.replace("_", " ") + (f" ({unit[1]})" if unit else "")


def _ratio(predicted, sampled) -> str:
    """sampled/predicted, elementwise for lists, as text; '—' where a prediction is 0 or missing."""
    pairs = list(zip(predicted, sampled)) if isinstance(predicted, list) else [(predicted, sampled)]
    parts = [format(b / a, ".3f") if isinstance(a, (int, float)) and isinstance(b, (int, float)) and a else "—"
             for a, b in pairs]
    return ", ".join(parts)


def predicted_against_sampled(record: dict) -> List[dict]:
    """What a program's record holds both as predicted and as sampled, each as {"quantity" (words
    and unit, `quantity_words`), "predicted", "sampled" (numbers or lists of them), "ratio" (text,
    sampled/predicted)}: record["predicted"][k] against record["montecarlo"][k] (reaching), a part's
    "predicted_k" against its "k" (reaching's perturbed reach), and record[k] against record["mc_k"]
    (standing balance's sway), with "mc_k_se" as the sampled figure's standard error where recorded."""
    out = []
    for k, p in (record.get("predicted") or {}).items():
        if k in (record.get("montecarlo") or {}):
            out.append({"quantity": quantity_words(k), "predicted": p, "sampled": record["montecarlo"][k]})
    for part, values in record.items():
        if isinstance(values, dict):
            out += [{"quantity": f"{part}: {quantity_words(k[10:])}", "predicted": v, "sampled": values[k[10:]]}
                    for k, v in values.items() if k.startswith("predicted_") and k[10:] in values]
    for k, v in record.items():
        if f"mc_{k}" in record and isinstance(v, (int, float)):
            unit = _suffix(k)
            se = record.get(f"mc_{k[:len(k) - len(unit)]}_se{unit}")  # sway_sd_deg: mc_sway_sd_se_deg
            out.append({"quantity": quantity_words(k), "predicted": v, "sampled": record[f"mc_{k}"], "se": se})
    for row in out:
        row["ratio"] = _ratio(row["predicted"], row["sampled"])
    return out


def _suffix(key: str) -> str:
    """The unit ending of a key's name (UNIT_SUFFIXES), '' where it has none."""
    return next((suffix for suffix, _ in UNIT_SUFFIXES if key.endswith(suffix)), "")


def _nested(value, prefix: str) -> dict:
    """A dict's entries by key path ("environment.kind"), its lists of numbers as text."""
    if isinstance(value, dict):
        return {k: v for key, item in value.items()
                for k, v in _nested(item, f"{prefix}.{key}" if prefix else key).items()}
    if isinstance(value, list):
        return {prefix: ", ".join(_fmt(v) if isinstance(v, (int, float)) else json.dumps(v) for v in value)}
    return {prefix: value}


REPLAY_INPUTS = ("montecarlo.trials", "montecarlo.seed", "perturbed.trials", "perturbed.seed", "rollouts", "seed",
                 "horizon_s")  # the keys of a program's record that say how it was replayed


def program_inputs(summary) -> List[dict]:
    """The inputs a program's records hold, as rows {"key", "values": one per record, or "same":
    the value all records share}: each record's "inputs" (model, …), its replay's trials and seed
    (REPLAY_INPUTS) and its "versions" as one line."""
    records = [r for _, r in _program_items(summary) if isinstance(r, dict)]
    table = []
    for r in records:
        entry = _nested(r.get("inputs") or {}, "")
        flat = _nested({k: v for k, v in r.items() if k in ("montecarlo", "perturbed")}, "") | _nested(
            {k: r[k] for k in ("rollouts", "seed", "horizon_s") if k in r}, "")
        entry.update({k: flat[k] for k in REPLAY_INPUTS if k in flat})
        if r.get("versions"):
            entry["versions"] = ", ".join(f"{k} {v}" for k, v in r["versions"].items())
        table.append(entry)
    keys = list(dict.fromkeys(k for entry in table for k in entry))
    rows = []
    for k in keys:
        values = [entry.get(k) for entry in table]
        same = all(v == values[0] for v in values)
        rows.append({"key": k, "same": values[0] if same else None, "values": None if same else values})
    return rows


def _program_items(summary):
    """(name, record) of a program's summary: reaching's {task: record}, standing balance's rows by
    model and translation level."""
    if isinstance(summary, dict):
        return list(summary.items())
    return [(f"{r.get('model', '')} {r.get('translation_sd', '')}".strip(), r) for r in summary]


def _environment():
    """The Jinja2 environment of the page templates (usooc_mj/templates), values escaped."""
    env = jinja2.Environment(loader=jinja2.PackageLoader("usooc_mj", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]), undefined=jinja2.StrictUndefined)
    env.filters["num"] = _fmt
    return env


def _write(page: Path, text: str) -> Path:
    """`text` written to `page` (its folder made); returns the page. ValueError, in words, if it cannot be."""
    try:
        page.parent.mkdir(parents=True, exist_ok=True)
        page.write_text(text, encoding="utf-8")
    except OSError as err:
        raise ValueError(f"cannot write the report {page}: {err.strerror or err}") from None
    return page


def write_report(folder, out=None, stills: bool = True, log: Callable[[str], None] = lambda msg: None) -> Path:
    """Write the HTML page of the results folder `folder` to `out` (default FOLDER/report.html);
    returns its path. A folder of a study that is not a sweep (reaching, standing balance) gets a
    page of its records and figures. FileNotFoundError when the folder holds no summary.json;
    ValueError when `out` does not end in .html or cannot be written."""
    folder = Path(folder)
    page = Path(out) if out is not None else folder / "report.html"
    if page.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"the report {page} must end in .html")
    if not (folder / "summary.json").is_file():
        StudyResults(folder)  # raises, saying what is missing
    summary = json.loads((folder / "summary.json").read_text())
    if not (isinstance(summary, dict) and isinstance(summary.get("records"), list)):
        rows = program_rows(summary)
        keys = list(dict.fromkeys(k for r in rows for k in r["values"]))
        pictures, still_note = _task_stills(folder, log) if stills else ({}, "stills not drawn (--no-stills)")
        text = _environment().get_template("program.html.j2").render(
            study=folder.name, folder=str(folder.resolve()), rows=rows, keys=keys, figures=_figures(folder),
            inputs=program_inputs(summary), stills=pictures, still_note=still_note,
            failed=[r for r in rows if not r["converged"]], version=__version__)
        return _write(page, text)
    results = StudyResults(folder)
    folder = results.folder
    inputs = summary.get("inputs", {})
    outcome = inputs.get("outcome") or {}
    rows = alpha_rows(results.records, outcome.get("key"), results, outcome.get("state"))
    log("rebuilding the problem for its inputs…")
    problem = problem_inputs(results)
    study, _ = resolved(results)
    panels = {p.key: axis_label(p, results.records) for p in study.panels} if study is not None else {}
    unit = stiffness_unit(inputs["model"]) if inputs.get("model") else None
    measures = measure_columns(results.records, lambda key: measure_words(key, results.records, unit, panels))
    courses, course_note = _time_courses(results, log)
    pictures, still_note = _stills(results, rows, log) if stills else ({}, "stills not drawn (--no-stills)")
    text = _environment().get_template("report.html.j2").render(
        study=summary.get("study", folder.name), folder=str(folder.resolve()), inputs=inputs, problem=problem,
        versions=summary.get("versions", {}), wall_time_s=summary.get("wall_time_s"), rows=rows,
        symbol=VARIABLES[study.variable].symbol if study is not None else "α", measures=measures,
        outcome=outcome, figures=_figures(folder), courses=courses, course_note=course_note, stills=pictures,
        still_note=still_note, videos=_videos(folder, page), failed=[r for r in rows if not r["converged"]],
        disagreeing=[r for r in rows if r["disagrees"]], agreement_rule=A.RULE,
        unfinished=summary.get("unfinished", []), version=__version__)
    return _write(page, text)
