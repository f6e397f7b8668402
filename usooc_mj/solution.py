"""The result of a solve: trajectories on the grid, and whether the solver converged.

Saved as one `.npz` (NumPy arrays, loadable without usooc_mj) holding:

    t (K,) s · m (K, nx) · P (K, nx, nx) · D (K, nx, nxi) · u (K, nu)
    meta: a JSON string with cost, converged, solver_status, iterations, solve_time_s, backend,
          state_names, control_names, any study inputs passed as `info`, and the solver's `stats`.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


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

    def control(self, t):
        """u(t) (len(t), nu): linear between nodes, as the trapezoidal transcription assumes."""
        t = np.atleast_1d(t)
        return np.stack([np.interp(t, self.t, self.u[:, j]) for j in range(self.u.shape[1])], axis=1)

    def sd(self, i):
        """Predicted standard deviation of state i on the grid: sqrt(P_ii) (K,)."""
        return np.sqrt(np.clip(self.P[:, i, i], 0.0, None))

    def meta(self):
        return {"cost": self.cost, "converged": self.converged, "solver_status": self.solver_status,
                "iterations": self.iterations, "solve_time_s": self.solve_time_s, "backend": self.backend,
                "state_names": list(self.state_names), "control_names": list(self.control_names),
                "info": self.info}

    def save(self, path):
        """Write the solution to `path` (.npz), atomically: a crash leaves no half-written file."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, t=self.t, m=self.m, P=self.P, D=self.D, u=self.u, meta=json.dumps(self.meta()))
        tmp.replace(path)

    @classmethod
    def load(cls, path):
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            return cls(t=z["t"], m=z["m"], P=z["P"], D=z["D"], u=z["u"], **meta)
