"""The result of a solve: trajectories on the grid, and whether the solver converged.

Saved as one `.npz` (NumPy arrays, loadable without usooc_mj) holding:

    t (K,) s · m (K, nx) · P (K, nx, nx) · D (K, nx, nxi) · u (K, nu) · with feedback, the gains
    K (K, nu, ns) of u = u + K (s(x) − s(m) + w_s) (usooc_mj.feedback) · for a mixture (solver.solve_mixture),
    its copies: copy_xi (s, nxi), copy_weights (s,), copy_m (s, K, nx), copy_P (s, K, nx, nx)
    meta: a JSON string with cost, converged, solver_status, iterations, solve_time_s, backend,
          state_names, control_names, any study inputs passed as `info`, and the solver's `stats`.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np


def resample(t_from, values, t_to):
    """values (len(t_from), …) linearly interpolated at the times t_to: (len(t_to), …)."""
    values = np.asarray(values, float)
    if values[0].size == 0:  # e.g. D of a problem whose ξ has no component
        return np.zeros((len(t_to),) + values.shape[1:])
    flat = values.reshape(len(t_from), -1)
    out = np.stack([np.interp(t_to, t_from, column) for column in flat.T], axis=1)
    return out.reshape((len(t_to),) + values.shape[1:])


def save_npz(path, **arrays):
    """np.savez of `arrays` to `path`, atomically: written beside it and renamed, so that a crash or
    a kill leaves the old file or the new one, never half of one."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)


def save_text(path, text: str):
    """Write `text` to `path` atomically, as `save_npz` does: beside it, then renamed."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


@dataclass
class Copies:
    """The copies of a mixture (solver.solve_mixture): copy j is the system for ξ = xi[j], of
    probability weights[j], with mean m[j] (K, nx) and covariance P[j] (K, nx, nx) on the grid."""

    xi: np.ndarray
    weights: np.ndarray
    m: np.ndarray
    P: np.ndarray

    def resampled(self, t_from, t_to):
        """The copies linearly interpolated from the grid t_from onto t_to."""
        return Copies(self.xi, self.weights, np.stack([resample(t_from, a, t_to) for a in self.m]),
                      np.stack([resample(t_from, a, t_to) for a in self.P]))


@dataclass
class Solution:
    t: np.ndarray
    m: np.ndarray
    P: np.ndarray
    D: np.ndarray
    u: np.ndarray
    cost: float
    converged: bool
    solver_status: str
    iterations: int
    solve_time_s: float
    backend: str
    state_names: list
    control_names: list
    info: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)  # how the solve went: Hessian mode, time split, oracle calls
    K: Optional[np.ndarray] = None  # feedback gains (K, nu, ns), None for an open-loop plan
    copies: Optional[Copies] = None  # a mixture's copies (m, P, D above are the whole's), else None

    def control(self, t):
        """u(t) (len(t), nu): linear between nodes, as the trapezoidal transcription assumes."""
        return resample(self.t, self.u, np.atleast_1d(t))

    def gains(self, t):
        """K(t) (len(t), nu, ns), linear between nodes; None for an open-loop plan."""
        return None if self.K is None else resample(self.t, self.K, np.atleast_1d(t))

    def mean(self, t):
        """m(t) (len(t), nx), linear between nodes: the reference the feedback senses against."""
        return resample(self.t, self.m, np.atleast_1d(t))

    def resampled(self, t):
        """This solution linearly interpolated onto the grid t (a start for a solve on that grid): m,
        P, D, u between nodes as the trapezoid assumes; an interpolated P is a convex combination of
        covariances, so it stays one. Not converged, and no cost: it solved nothing."""
        t = np.asarray(t, float)
        m, P, D, u = (resample(self.t, a, t) for a in (self.m, self.P, self.D, self.u))
        return Solution(t=t, m=m, P=P, D=D, u=u, cost=float("nan"), converged=False,
                        solver_status="resampled", iterations=0, solve_time_s=0.0, backend=self.backend,
                        state_names=list(self.state_names), control_names=list(self.control_names),
                        info=dict(self.info, resampled_from_nodes=len(self.t) - 1), K=self.gains(t),
                        copies=None if self.copies is None else self.copies.resampled(self.t, t))

    def sd(self, i):
        """Predicted standard deviation of state i on the grid: sqrt(P_ii) (K,)."""
        return np.sqrt(np.clip(self.P[:, i, i], 0.0, None))

    def meta(self):
        return {"cost": self.cost, "converged": self.converged, "solver_status": self.solver_status,
                "iterations": self.iterations, "solve_time_s": self.solve_time_s, "backend": self.backend,
                "state_names": list(self.state_names), "control_names": list(self.control_names),
                "info": self.info, "stats": self.stats}

    def save(self, path):
        """Write the solution to `path` (.npz), atomically (`save_npz`)."""
        gains = {} if self.K is None else {"K": self.K}
        copies = {} if self.copies is None else {f"copy_{k}": v for k, v in vars(self.copies).items()}
        save_npz(path, t=self.t, m=self.m, P=self.P, D=self.D, u=self.u, meta=json.dumps(self.meta()), **gains,
                 **copies)

    @classmethod
    def load(cls, path):
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            copies = Copies(*(z[f"copy_{k}"] for k in ("xi", "weights", "m", "P"))) if "copy_xi" in z else None
            return cls(t=z["t"], m=z["m"], P=z["P"], D=z["D"], u=z["u"], K=z["K"] if "K" in z else None,
                       copies=copies, **meta)
