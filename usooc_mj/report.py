"""`usooc report`: one HTML page of a study's results folder, read as the sweep saved it.

The page (report.html.j2, through Jinja2) shows the inputs (model and its SHA-256, backend,
transcription, grid, noise, disturbance, cost weights, solver options, versions), a table of every
α (an α that failed with its status, never left out; an α whose replay disagrees with its
prediction beyond sampling marked, usooc_mj.agreement), every figure in the folder (the study's,
`usooc validate`'s), a still of the replay per converged α and the videos `usooc render` wrote
(renders.json in the folder). Figures and stills are embedded as base64 PNG, so the page opens
offline and can be moved alone; a video is linked relatively to where the page is written.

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
from .render.cli import RENDERS  # noqa: E402
from .resolve import resolve  # noqa: E402
from .results import StudyResults  # noqa: E402

STILL_SIZE = (480, 360)           # px of a still per α in the page
STILL_TRIALS = 20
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
    """A number formatted by `spec`, text as it is, '—' for None or NaN."""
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
    `measures` (key → value), the outcome at T predicted against sampled (mean, sd) where the
    record holds them, and the self-check (`record_agreement`; from `results`' replay of
    `outcome_state` for an older record): `sd_ratio` and `mean_offset_sd` as text with their 95 %
    intervals ('—' where there are none) and `disagrees` (usooc_mj.agreement.disagrees)."""
    rows = []
    for r in sorted(records, key=lambda r: r.get("alpha", float("inf"))):
        p, mc = r.get("predicted") or {}, r.get("montecarlo") or {}
        key = outcome_key or next((k[:-7] for k in p if k.endswith("_T_mean")), None)
        check = record_agreement(r, results, outcome_state) or {}
        rows.append({"alpha": r.get("alpha"), "converged": bool(r.get("converged")),
                     "status": r.get("solver_status", "—"), "iterations": r.get("iterations"),
                     "solve_time_s": r.get("solve_time_s"), "cost": r.get("cost"),
                     "measures": {k: r.get(k) for k in measures_of(records)},
                     "predicted_mean": p.get(f"{key}_T_mean"), "predicted_sd": p.get(f"{key}_T_sd"),
                     "sampled_mean": mc.get(f"{key}_T_mean"), "sampled_sd": mc.get(f"{key}_T_sd"),
                     "trials": mc.get("n"), "warm_start_from": r.get("warm_start_from"),
                     "sd_ratio": _interval_text(check.get("sd_ratio"), check.get("sd_ratio_interval"), ".3f"),
                     "mean_offset_sd": _interval_text(check.get("mean_offset_sd"),
                                                      check.get("mean_offset_sd_interval"), "+.3f"),
                     "disagrees": A.disagrees(check)})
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


def problem_inputs(results: StudyResults) -> dict:
    """What the recorded inputs leave out, from the study's problem built again for the first α:
    ξ's distribution, what ξ does (the disturbances), T and the cost weights by state and control
    name; {"unavailable": reason} when the study cannot be built here."""
    summary, inputs = results.summary, results.summary.get("inputs", {})
    records = results.records
    try:
        study = resolve(summary.get("source") or summary["study"])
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


def _stills(results: StudyResults, rows, log: Callable[[str], None]):
    """(α → data URL of a still at T, a note) for the converged α, drawn by usooc_mj.render; no
    stills and a note saying why when the model cannot be drawn here (no OpenGL, no model file)."""
    if not results.summary.get("inputs", {}).get("model"):
        return {}, "no stills: the study's model is its own equations (symbolic backend), not an MJCF to draw"
    try:
        path = R.resolve_model(results)
        stills = {}
        with R.Renderer(path, *STILL_SIZE) as renderer:
            done = [row["alpha"] for row in rows if row["converged"]]
            panels = [R.panel_from_results(results, a, min(STILL_TRIALS, results.montecarlo(a).n)) for a in done]
            if panels:
                renderer.frame(panels)
            for alpha, panel in zip(done, panels):
                log(f"still: α = {alpha:g}")
                stills[alpha] = _array_png_data(next(R.iter_frames(path, panel, [float(panel.t[-1])],
                                                                   renderer=renderer)))
        return stills, ""
    except Exception as err:  # no GL, no model, a symbolic study: the page says so instead
        return {}, f"no stills: {type(err).__name__}: {err}"


def _figures(folder: Path) -> List[dict]:
    """Every PNG figure in the folder: the study's figure first, `usooc validate`'s last."""
    order = lambda p: (p.name != "figure.png", p.name.startswith("validation"), p.name)  # noqa: E731
    return [{"name": p.name, "src": _png_data(p)} for p in sorted(folder.glob("*.png"), key=order)]


def _videos(folder: Path, page: Path) -> List[dict]:
    """The videos `usooc render` recorded in renders.json that still exist, linked relatively to `page`."""
    record = folder / RENDERS
    try:
        entries = json.loads(record.read_text()) if record.is_file() else []
    except json.JSONDecodeError:
        entries = []
    out = []
    for entry in entries:
        path = Path(entry.get("path", ""))
        if entry.get("kind") == "video" and path.is_file():
            out.append({"href": os.path.relpath(path.resolve(), page.resolve().parent),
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
    {task: record}, standing balance's a list of rows; each as {"name", "converged", "values"}."""
    items = summary.items() if isinstance(summary, dict) else (
        (f"{r.get('model', '')} {r.get('translation_sd', '')}".strip(), r) for r in summary)
    return [{"name": name, "converged": bool(r.get("converged")), "values": _flat(r)}
            for name, r in items if isinstance(r, dict)]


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
        text = _environment().get_template("program.html.j2").render(
            study=folder.name, folder=str(folder.resolve()), rows=rows, keys=keys, figures=_figures(folder),
            failed=[r for r in rows if not r["converged"]], version=__version__)
        return _write(page, text)
    results = StudyResults(folder)
    folder = results.folder
    inputs = summary.get("inputs", {})
    outcome = inputs.get("outcome") or {}
    rows = alpha_rows(results.records, outcome.get("key"), results, outcome.get("state"))
    log("rebuilding the problem for its inputs…")
    problem = problem_inputs(results)
    pictures, still_note = _stills(results, rows, log) if stills else ({}, "stills not drawn (--no-stills)")
    text = _environment().get_template("report.html.j2").render(
        study=summary.get("study", folder.name), folder=str(folder.resolve()), inputs=inputs, problem=problem,
        versions=summary.get("versions", {}), wall_time_s=summary.get("wall_time_s"), rows=rows,
        measures=measures_of(results.records), outcome=outcome, figures=_figures(folder), stills=pictures,
        still_note=still_note, videos=_videos(folder, page), failed=[r for r in rows if not r["converged"]],
        disagreeing=[r for r in rows if r["disagrees"]], agreement_rule=A.RULE,
        unfinished=summary.get("unfinished", []), version=__version__)
    return _write(page, text)
