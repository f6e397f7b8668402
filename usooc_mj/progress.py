"""What a sweep tells while it runs: plain lines (the default, and whenever the output is not a
terminal), progress bars on a terminal (tqdm), or nothing but errors (`--quiet`).

A `Reporter` hears of the sweep's messages, of each α started and finished, of every Ipopt
iteration (objective and constraint violation) and of the Monte Carlo's steps. The full Ipopt log
of each α goes to a file in the results folder (usooc_mj.sweep), not here.
"""

import sys
import time
from typing import Callable


class Reporter:
    """Plain lines through `write`: the sweep's messages only (iterations and replay steps are not
    printed, so that a log file stays readable)."""

    def __init__(self, write: Callable[[str], None] = print):
        self.write = write

    def message(self, text: str):
        self.write(text)

    def start(self, total: int):
        """The sweep has `total` α to do (reused ones included)."""

    def alpha_done(self):
        """One α finished (solved and replayed, or reused)."""

    def iteration(self, iteration: int, objective: float, violation: float):
        """Ipopt accepted an iterate of the solve in flight."""

    def replay(self, step: int, steps: int):
        """The Monte Carlo in flight finished `step` of its `steps` MuJoCo steps."""

    def close(self):
        """The sweep ended (or stopped)."""


class Quiet(Reporter):
    """Nothing (errors still reach standard error)."""

    def __init__(self):
        super().__init__(lambda text: None)


class Bars(Reporter):
    """Two bars on a terminal: the sweep (α done of all, elapsed, estimate of the rest) and, below
    it, one updating line for the solve in flight (iteration, objective, constraint violation) or
    the Monte Carlo (steps done). Messages are printed above the bars."""

    def __init__(self, stream=None):
        from tqdm import tqdm

        stream = stream or sys.stderr

        self._tqdm, self.stream = tqdm, stream
        self.sweep = self.line = None
        super().__init__(lambda text: tqdm.write(text, file=stream))

    def start(self, total: int):
        self.sweep = self._tqdm(total=total, desc="sweep", unit="α", file=self.stream, position=0, leave=True)
        self.line = self._tqdm(total=0, bar_format="{desc}", file=self.stream, position=1, leave=False)
        self._last = 0.0

    def alpha_done(self):
        if self.sweep is not None:
            self.sweep.update(1)

    def iteration(self, iteration, objective, violation):
        self._show(f"  Ipopt iteration {iteration:5d}   objective {objective: .6e}   constraint violation {violation:.1e}")

    def replay(self, step, steps):
        self._show(f"  Monte Carlo: step {step} of {steps} ({100 * step / steps:.0f} %)", final=step == steps)

    def _show(self, text, final=False):
        now = time.perf_counter()
        if self.line is not None and (final or now - self._last > 0.1):  # at most 10 redraws a second
            self.line.set_description_str(text)
            self._last = now

    def close(self):
        for bar in (self.line, self.sweep):
            if bar is not None:
                bar.close()
        self.sweep = self.line = None


def reporter_for(quiet: bool) -> Reporter:
    """Quiet with `quiet`, bars when standard output is a terminal, else plain lines on it."""
    if quiet:
        return Quiet()
    if sys.stdout.isatty():
        return Bars()
    return Reporter(lambda text: print(text, flush=True))
