"""Read a study's output folder back (see usooc_mj.sweep for what it holds)."""

import json
from pathlib import Path

from .montecarlo import MonteCarlo
from .solution import Solution


class StudyResults:
    """A finished (or partly finished) study folder: its summary, solutions and replays."""

    def __init__(self, folder):
        self.folder = Path(folder)
        summary = self.folder / "summary.json"
        if not summary.is_file():
            raise FileNotFoundError(f"{self.folder} holds no study results (no summary.json); "
                                    "run `usooc study NAME --out FOLDER` first")
        self.summary = json.loads(summary.read_text())
        if not (isinstance(self.summary, dict) and isinstance(self.summary.get("records"), list)):
            raise ValueError(f"{self.folder} holds the results of a study that is not a sweep over α (reaching, "
                             f"standing_balance): `usooc report {self.folder}` shows them; for a reaching task, "
                             f"`usooc render {self.folder} --task NAME` draws it and `usooc validate {self.folder} "
                             "--task NAME` replays it")
        self.records = self.summary["records"]

    @property
    def study(self) -> str:
        return self.summary["study"]

    def built_study(self):
        """The usooc_mj.study.Study these results are of, built again from the recorded source (a
        study file or module) or shipped name (usooc_mj.resolve); raises what resolve raises where it
        cannot be built here (a study file moved away)."""
        from .resolve import resolve  # the studies import this module: resolved at call time

        return resolve(self.summary.get("source") or self.summary["study"])

    @property
    def model_path(self) -> Path:
        """The MJCF file the study ran on, as recorded (absolute since the sweep resolves it)."""
        return Path(self.summary["inputs"]["model"])

    @property
    def model_sha256(self):
        """The SHA-256 (hex) of the MJCF file's bytes when the study ran; None if not recorded."""
        return self.summary["inputs"].get("model_sha256")

    @property
    def alphas(self):
        return [r["alpha"] for r in self.records]

    def record(self, alpha: float) -> dict:
        """The summary record of α, matched to the 4 decimals of its file names (so 0.2061 finds
        0.20610737…); KeyError naming the α values present."""
        for r in self.records:
            if abs(r["alpha"] - alpha) <= 5e-5:
                return r
        raise KeyError(f"{self.folder} has no results for α = {alpha}; it has α = {self.alphas}")

    def solution(self, alpha: float) -> Solution:
        return Solution.load(self.folder / self.record(alpha)["files"]["solution"])

    def montecarlo(self, alpha: float) -> MonteCarlo:
        rec = self.record(alpha)
        if "montecarlo" not in rec["files"]:
            raise KeyError(f"α = {alpha} did not converge ({rec['solver_status']}); it has no Monte Carlo replay")
        return MonteCarlo.load(self.folder / rec["files"]["montecarlo"])


def compare_sweeps(folder_a, folder_b, names=("a", "b"), measures=("mean_stiffness", "mean_cocontraction")):
    """Rows per α that both sweeps solved (a's order; ValueError when they share none), sweep a
    against sweep b, read from their output folders: for each
    name, `<name>_converged`, `<name>_status`, `<name>_cost` and `<name>_<measure>` for each of
    `measures` (record keys, e.g. mean stiffness in N·m/rad; None where not converged), and
    relative_cost_difference = (J_a − J_b)/J_b and `<measure>_difference` = a − b (None unless both
    converged); and `<name>_predicted_sd`, `<name>_sampled_sd`, the outcome's sd at T as predicted
    and as replayed (None where not converged). ValueError, naming the measures there are, for a
    measure a sweep does not record.

    Used for the exact ensemble against noise-free Problem 1 (names ("usooc", "ensemble")), for the
    mixture against Problem 1 (("usooc", "mixture")) and for the sweep order (hysteresis: names
    ("ascending", "descending")).
    """
    a, b = StudyResults(folder_a), StudyResults(folder_b)
    for results in (a, b):
        done = [r for r in results.records if r["converged"]]
        known = {k for r in done for k, v in r.items() if isinstance(v, float)} - {"alpha", "cost", "solve_time_s",
                                                                                   "wall_time_s"}
        missing = [key for key in measures if done and key not in known]
        if missing:
            raise ValueError(f"{results.folder} records no measure {missing}; its measures are {sorted(known)}")
    common = [alpha for alpha in a.alphas if any(abs(alpha - other) <= 5e-5 for other in b.alphas)]
    if not common:
        raise ValueError(f"{a.folder} and {b.folder} share no α: they have {a.alphas} and {b.alphas}")
    rows = []
    for alpha in common:
        ra, rb = a.record(alpha), b.record(alpha)
        row = {"alpha": alpha}
        for name, r in zip(names, (ra, rb)):
            row.update({f"{name}_converged": r["converged"], f"{name}_status": r["solver_status"],
                        f"{name}_cost": r["cost"]})
            row.update({f"{name}_{key}": r[key] if r["converged"] else None for key in measures})
            sd = {part: next((v for k, v in r.get(part, {}).items() if k.endswith("_T_sd")), None)
                  for part in ("predicted", "montecarlo")}
            row.update({f"{name}_predicted_sd": sd["predicted"], f"{name}_sampled_sd": sd["montecarlo"]})
        both = ra["converged"] and rb["converged"]
        row["relative_cost_difference"] = (ra["cost"] - rb["cost"]) / rb["cost"] if both and rb["cost"] else None
        row.update({f"{key}_difference": ra[key] - rb[key] if both else None for key in measures})
        rows.append(row)
    return rows
