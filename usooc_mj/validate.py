"""`usooc validate`: a study's saved plans replayed again, in chunks, and the predicted moments set
against the sampled ones with standard errors taken from the samples themselves.

A sample sd's error depends on the fourth moment (the outcome under a Bernoulli ξ is a mixture,
not a Gaussian), so each chunk's replay returns the power sums Σ(x − m)^p, p = 1…4, about the
plan's mean m (MonteCarlo.power_sums), which add up across chunks in bounded memory; only the
trials' states at T are kept (n × nx), for the terminal covariance. The chunks' seeds are spawned
from the α's (plant.chunk_seeds), so a result does not depend on how chunks are spread over
processes.

For n trials with central moments μ2, μ4 (per state and time) and sample variance s²:
SE(mean) = s/√n, SE(s²) = √((μ4 − μ2²(n − 3)/(n − 1))/n), SE(s) = SE(s²)/(2s); a terminal
covariance entry's error is the sd of d_i d_j over √n (d the deviations from the sample mean).
z = (sampled − predicted)/SE; None where the sample has no spread. (The standard errors are
usooc_mj.agreement.standard_errors, which the sweep's own self-check uses too.)
"""

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from .agreement import standard_errors
from .modelpath import resolve_model
from .plant import CHUNK, chunk_seeds, replay_chunked
from .progress import Estimate, TrialsProgress
from .results import StudyResults
from .solution import Solution
from .solve_alpha import alpha_seed
from .sweep import alpha_tag, check_writable, versions

@dataclass
class Moments:
    """Sums over trials of a plan's replays: n, the centre m (K, nx) they are taken about, the power
    sums (4, K, nx) of x − m, and every trial's state at T (n, nx)."""

    n: int
    center: np.ndarray
    sums: np.ndarray
    final: np.ndarray

    @classmethod
    def of(cls, mc, solution: Solution) -> "Moments":
        """The moments of a replay of `solution` (MonteCarlo.power_sums are about its mean)."""
        return cls(n=mc.n, center=np.asarray(solution.m, float), sums=mc.power_sums, final=mc.final)

    def central(self):
        """(mean (K, nx), μ2, μ4): the sample mean and the central second and fourth moments."""
        a1, a2, a3, a4 = self.sums / self.n
        mu2 = a2 - a1 ** 2
        mu4 = a4 - 4 * a1 * a3 + 6 * a1 ** 2 * a2 - 3 * a1 ** 4
        return self.center + a1, np.maximum(mu2, 0.0), np.maximum(mu4, 0.0)


def _z(sampled, predicted, se):
    se = np.asarray(se, float)
    ok = se > 1e-12 * np.maximum(1.0, np.abs(predicted))
    return np.where(ok, (np.asarray(sampled) - predicted) / np.where(ok, se, 1.0), np.nan)


def compare(solution: Solution, moments: Moments) -> dict:
    """Per state and time, predicted against sampled mean and sd with standard errors and z-scores;
    and the terminal covariance entries with theirs. Arrays as nested lists, NaN for "no spread"."""
    return _compare(solution.t, solution.m, solution.P, solution.state_names, moments)


def compare_copies(solution: Solution, final, xi) -> list:
    """Per copy j of a mixture (`Solution.copies`), the trials that drew its ξ_j (trials split by ξ:
    `final` (n, nx) their states at T, `xi` (n, nxi) their ξ): their sample mean and sd of every
    state at T against the copy's m_j(T) and √P_j,ii(T), with standard errors and z-scores
    (`compare` at T alone). A copy that no trial drew (a Gauss–Hermite node of a Gaussian ξ) has
    n = 0 and no comparison; [] for a solution without copies."""
    if solution.copies is None:
        return []
    out, final, xi = [], np.asarray(final, float), np.asarray(xi, float)
    c = solution.copies
    for value, weight, m, P in zip(c.xi, c.weights, c.m, c.P):
        drew = np.all(xi == value, axis=1)
        entry = {"xi": value.tolist(), "weight": float(weight), "n": int(drew.sum())}
        if entry["n"] >= 2:
            d = final[drew] - m[-1]
            sums = np.stack([np.sum(d ** p, axis=0) for p in range(1, 5)])[:, None, :]
            report = _compare(solution.t[-1:], m[-1:], P[-1:], solution.state_names,
                              Moments(n=entry["n"], center=m[-1:], sums=sums, final=final[drew]))
            entry.update(terminal=report["terminal"], max_abs_z={k: report["max_abs_z"][k]
                                                                 for k in ("terminal_mean", "terminal_sd")})
        out.append(entry)
    return out


def _compare(t, m, P, state_names, moments: Moments) -> dict:
    """`compare` of the predicted mean m (K, nx) and covariance P (K, nx, nx) on the grid t."""
    n = moments.n
    mean, mu2, mu4 = moments.central()
    sd, se_mean, se_sd = standard_errors(n, mu2, mu4)
    pred_sd = np.sqrt(np.maximum(np.einsum("kii->ki", P), 0.0))
    z_mean, z_sd = _z(mean, m, se_mean), _z(sd, pred_sd, se_sd)
    d = moments.final - moments.final.mean(axis=0)
    products = np.einsum("ni,nj->nij", d, d)
    cov = products.sum(axis=0) / (n - 1)
    se_cov = products.std(axis=0, ddof=1) / np.sqrt(n)
    z_cov = _z(cov, P[-1], se_cov)
    states = {}
    for i, name in enumerate(state_names):
        states[name] = {
            "predicted_mean": m[:, i], "sampled_mean": mean[:, i], "se_mean": se_mean[:, i],
            "z_mean": z_mean[:, i], "predicted_sd": pred_sd[:, i], "sampled_sd": sd[:, i], "se_sd": se_sd[:, i],
            "z_sd": z_sd[:, i]}
    terminal = {name: {k: float(v[-1]) for k, v in entry.items()} for name, entry in states.items()}
    finite = lambda a: np.abs(a[np.isfinite(a)])  # noqa: E731
    worst = {"terminal_mean": _max(finite(z_mean[-1])), "terminal_sd": _max(finite(z_sd[-1])),
             "terminal_cov": _max(finite(z_cov[np.tril_indices(len(cov))])),
             "mean_over_time": _max(finite(z_mean)), "sd_over_time": _max(finite(z_sd))}
    return {"n": n, "t": t, "states": states, "terminal": terminal,
            "terminal_cov": {"predicted": P[-1], "sampled": cov, "se": se_cov, "z": z_cov},
            "max_abs_z": worst}


def _max(a):
    return float(a.max()) if a.size else None


def _json(value):
    if isinstance(value, dict):
        return {k: _json(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _json(value.tolist())
    if isinstance(value, list):
        return [_json(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def check_replay_options(rollouts, noise_scale, seed) -> None:
    """Raise ValueError, naming the option, unless rollouts is an integer ≥ 2, noise_scale a finite
    number ≥ 0 and seed an integer ≥ 0."""
    if not (isinstance(rollouts, int) and rollouts >= 2):
        raise ValueError(f"--rollouts must be an integer ≥ 2, got {rollouts!r}")
    if not (isinstance(noise_scale, (int, float)) and np.isfinite(noise_scale) and noise_scale >= 0):
        raise ValueError(f"--noise-scale must be a finite number ≥ 0, got {noise_scale!r}")
    if not (isinstance(seed, int) and seed >= 0):
        raise ValueError(f"--seed must be an integer ≥ 0, got {seed!r}")


def output_folder(folder, out, overwrite: bool) -> Path:
    """The folder validation.json and validation.png go to (`out`, default the results `folder`),
    checked before any replay: ValueError when it cannot be written or made (`sweep.check_writable`),
    or holds a validation already and `overwrite` is not set."""
    out = Path(folder if out is None else out)
    check_writable(out)
    if (out / "validation.json").exists() and not overwrite:
        raise ValueError(f"{out} holds a validation already ({out / 'validation.json'}); give --out FOLDER to "
                         "keep it beside this one, or --overwrite to replace it")
    return out


def validate(folder, alphas: Optional[Sequence[float]] = None, rollouts: int = 100_000, seed: int = 0,
             model_path=None, noise_scale: float = 1.0, chunk: int = CHUNK, client=None,
             progress: Callable[[str], None] = print, out=None, overwrite: bool = False) -> dict:
    """Replay the converged plans of the study in `folder` (those α, default all) and compare
    (`compare`; a mixture's copies too, each with the trials that drew its ξ: `compare_copies`); writes
    validation.json and validation.png to `out` (default `folder`; a validation there already is
    replaced only with `overwrite`) and returns the report. The plan is replayed on `model_path` when
    given (an edited MJCF: a plan's robustness to a model error), with every noise intensity scaled
    by noise_scale, in chunks (plant.replay_chunked) on the Dask `client`'s workers when one is
    given. progress gets a line as each α starts and as each chunk of its replay ends (its trials done
    of the α's, and the time the whole validation has left: usooc_mj.progress.TrialsProgress).
    ValueError for bad input, before any replay."""
    check_replay_options(rollouts, noise_scale, seed)
    results = StudyResults(folder)
    summary = json.loads((Path(folder) / "summary.json").read_text())
    study = results.built_study()
    inputs = summary["inputs"]
    done = {r["alpha"]: r for r in results.records if r["converged"]}
    chosen = sorted(done) if alphas is None else [float(a) for a in alphas]
    missing = [a for a in chosen if a not in done]
    if not results.records and summary.get("interrupted"):
        raise ValueError(f"{folder}'s sweep was interrupted before any α finished, so there is no plan to replay; "
                         "run the same usooc study command again to resume it")
    if not done:
        failed = ", ".join(f"{r['alpha']:g} ({r['solver_status']})" for r in results.records)
        raise ValueError(f"no α in {folder} converged, so there is no plan to replay: {failed}")
    if missing:
        raise ValueError(f"{folder} has no converged plan for α = {missing}; it has {sorted(done)}")
    recorded_model = inputs.get("model")
    model_path = resolve_model(model_path) if model_path else None
    out = output_folder(folder, out, overwrite)
    plant = study.plant(model_path or (Path(recorded_model) if recorded_model else None))
    report = {"study": summary["study"], "folder": str(Path(folder).resolve()),
              "inputs": {"rollouts": rollouts, "seed": seed, "chunk": chunk, "noise_scale": noise_scale,
                         "model": str(model_path) if model_path else recorded_model},
              "versions": versions(), "alphas": {}}
    start = time.perf_counter()
    estimate = Estimate(rollouts * len(chosen))
    scope = f" for the {len(chosen)} α" if len(chosen) > 1 else ""
    for number, alpha in enumerate(chosen):
        problem = study.problem(alpha, inputs["backend"], Path(recorded_model) if recorded_model else None,
                                inputs["nodes"], inputs["noise_free"])
        solution = results.solution(alpha)
        replay_seed = alpha_seed(seed, alpha)
        progress(f"α = {alpha:.4f}: {rollouts} trials in chunks of {chunk}…")
        trials = TrialsProgress(f"α = {alpha:.4f}", [size for size, _ in chunk_seeds(replay_seed, rollouts, chunk)],
                                estimate, before=number * rollouts, scope=scope, write=progress)
        mc = replay_chunked(plant, solution, problem, rollouts, replay_seed, noise_scale, chunk, keep=0, client=client,
                            progress=trials.step)
        trials.finish()
        moments = Moments.of(mc, solution)
        report["alphas"][alpha_tag(alpha)] = {"alpha": alpha, "seed": replay_seed, **compare(solution, moments),
                                              "copies": compare_copies(solution, mc.final, mc.xi)}
    report["wall_time_s"] = time.perf_counter() - start
    write_report(report, study.outcome.state, out)
    return report


def write_report(report: dict, state: str, out: Path) -> None:
    """validation.json (atomically) and validation.png, the figure of `state`, into the folder `out`
    (made if need be; checked by `output_folder` before the replay)."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"cannot make the output folder {out}: {err.strerror or err}") from None
    tmp = out / "validation.json.tmp"
    tmp.write_text(json.dumps(_json(report), indent=1))
    tmp.replace(out / "validation.json")
    _figure(report, state, out / "validation.png")


def _figure(report, state: str, path):
    """Predicted sd (line) against sampled sd ± 2 SE (band) of `state` over time, and the z-scores
    of its mean and sd over time, one column per α (or per entry, titled by its "title"), written to
    `path`; returns the Figure (figures.save_figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .figures import save_figure

    entries = list(report["alphas"].values())
    fig, axes = plt.subplots(2, len(entries), figsize=(3.4 * len(entries), 6), squeeze=False, sharex=True,
                             layout="constrained")
    for (ax_sd, ax_z), entry in zip(axes.T, entries):
        t, s = np.asarray(entry["t"]), entry["states"][state]
        sampled, se = np.asarray(s["sampled_sd"]), np.asarray(s["se_sd"])
        ax_sd.fill_between(t, sampled - 2 * se, sampled + 2 * se, color="C3", alpha=0.3, label="sampled ± 2 SE")
        ax_sd.plot(t, s["predicted_sd"], color="C0", label="predicted")
        ax_sd.set_title(entry.get("title") or f"α = {entry['alpha']:g}")
        ax_z.plot(t, s["z_mean"], label="z of the mean")
        ax_z.plot(t, s["z_sd"], label="z of the sd")
        ax_z.axhspan(-4, 4, color="0.9", zorder=0)
        ax_z.set_xlabel("t (s)")
        for ax in (ax_sd, ax_z):
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(f"sd of {state}")
    axes[1, 0].set_ylabel("z-score")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    inputs = report["inputs"]
    model = Path(inputs["model"]).name if inputs.get("model") else "its own equations (symbolic)"
    fig.suptitle(f"{report['study']} replayed on {model}: {inputs['rollouts']} trials per α, "
                 f"motor noise × {inputs['noise_scale']:g}")
    return save_figure(fig, path)
