"""What a sweep tells while it runs: plain lines (the default, and whenever the output is not a
terminal), progress bars on a terminal (tqdm), or nothing but errors (`--quiet`).

A `Reporter` hears of the sweep's messages, of each α started and finished, of every Ipopt
iteration (objective and constraint violation) and of the Monte Carlo's steps. The full Ipopt log
of each α goes to a file in the results folder (usooc_mj.sweep), not here.

For the other waits (`usooc validate`'s replay in chunks, the steps of a study that is not a sweep):
`Estimate`, the time left from the rate so far, and `TrialsProgress`, a line per finished chunk.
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


def duration(seconds: float) -> str:
    """`seconds` (s) in words a reader takes in at a glance: "8 s", "3 min 5 s", "2 h 4 min"."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {s % 3600 // 60} min"


class Estimate:
    """The time left of a run of `total` units (trials, steps) of like cost, from the rate so far:
    a run that did `done` units in t seconds has (total − done)·t/done seconds left."""

    def __init__(self, total: int, clock: Callable[[], float] = time.perf_counter):
        self.total, self.clock, self.start = total, clock, clock()

    def left(self, done: int) -> float:
        """Seconds left after `done` of the `total` units (nan before the first unit is done)."""
        return (self.total - done) * self.elapsed() / done if done > 0 else float("nan")

    def elapsed(self) -> float:
        """Seconds since the run started."""
        return self.clock() - self.start

    def text(self, done: int, scope: str = "") -> str:
        """The text `{elapsed} so far, about {left} left{scope}` after `done` units (`{elapsed} so far`
        before the first and after the last); scope says of what, e.g. " for the 3 α"."""
        so_far = f"{duration(self.elapsed())} so far"
        if done <= 0 or done >= self.total:
            return so_far
        return f"{so_far}, about {duration(self.left(done))} left{scope}"


class TrialsProgress:
    """A line per finished chunk of a chunked replay (usooc_mj.plant.replay_chunked), `{label}: {done}
    of {n} trials ({%}), ` and the estimate's text (`Estimate.text`, with `scope`), the estimate taken
    over the whole run (`estimate`, of which `before` trials were done before this replay). `step` is the
    replay's progress(step, steps), which ends each chunk with step == steps; `finish` reports the
    whole replay once it returned (chunks on Dask workers report nothing while they run)."""

    def __init__(self, label: str, sizes, estimate: Estimate, before: int = 0, scope: str = "",
                 write: Callable[[str], None] = print):
        self.label, self.sizes, self.estimate, self.before, self.scope = label, list(sizes), estimate, before, scope
        self.write, self.n, self.chunks, self.done = write, sum(self.sizes), 0, 0

    def step(self, step: int, steps: int):
        """A replay's progress: the end of a chunk (step == steps) reports its trials done."""
        if step == steps and self.chunks < len(self.sizes):
            self.done += self.sizes[self.chunks]
            self.chunks += 1
            self._report()

    def finish(self):
        """The replay returned: every trial is done (reported unless the last chunk was)."""
        if self.done < self.n:
            self.done, self.chunks = self.n, len(self.sizes)
            self._report()

    def _report(self):
        self.write(f"{self.label}: {self.done} of {self.n} trials ({100 * self.done / self.n:.0f} %), "
                   f"{self.estimate.text(self.before + self.done, self.scope)}")


def reporter_for(quiet: bool) -> Reporter:
    """Quiet with `quiet`, bars when standard output is a terminal, else plain lines on it."""
    if quiet:
        return Quiet()
    if sys.stdout.isatty():
        return Bars()
    return Reporter(lambda text: print(text, flush=True))
