"""Ctrl-C (or a SIGTERM, as `timeout`, a batch scheduler or `kill` sends) that stops a sweep at once,
cleanly.

CasADi runs Ipopt's callbacks in Python, so a KeyboardInterrupt raised inside one becomes a failed
evaluation that Ipopt steps around: the solve goes on, or ends as a convergence failure that a sweep
would record (docs/running.md, "Options, progress, exit status and resuming"). Inside
`catching_stops()` a SIGINT or SIGTERM only records which signal came; the solver's iteration
callback asks Ipopt to stop when one has, and the engine's loops (`check`) raise `Interrupted`,
which the command line turns into exit status 128 + the signal's number (130 for Ctrl-C, 143 for
SIGTERM) without recording the α in flight; the sweep first writes the summary of the α it finished.
"""

import signal
from contextlib import ExitStack, contextmanager
from typing import Optional

STOPS = (signal.SIGINT, signal.SIGTERM)
_requested: Optional[int] = None  # the signal that asked for the stop, or None


class Interrupted(Exception):
    """A SIGINT (Ctrl-C) or SIGTERM arrived inside `catching_stops()`; `signum` says which."""

    def __init__(self, message: str, signum: int = signal.SIGINT):
        super().__init__(message)
        self.signum = int(signum)

    @property
    def exit_status(self) -> int:
        """128 + the signal's number, the shell's status for a process the signal stopped."""
        return 128 + self.signum


def requested() -> bool:
    """Whether a SIGINT or SIGTERM arrived inside `catching_stops()`."""
    return _requested is not None


def check() -> None:
    """Raise Interrupted if a SIGINT or SIGTERM arrived inside `catching_stops()`."""
    if _requested is not None:
        what = "Ctrl-C" if _requested == signal.SIGINT else signal.Signals(_requested).name
        raise Interrupted(f"interrupted by {what}", _requested)


@contextmanager
def catching_stops():
    """Within the block, SIGINT and SIGTERM record the signal that `requested` and `check` read (in
    the main thread; elsewhere the block does nothing). The previous handlers are restored on leaving."""
    global _requested
    with ExitStack() as restore:
        try:
            for signum in STOPS:
                restore.callback(signal.signal, signum, signal.signal(signum, _on_stop))
        except ValueError:  # not the main thread: signals cannot be caught here
            yield
            return
        _requested = None
        try:
            yield
        finally:
            _requested = None


def _on_stop(signum, frame):
    global _requested
    _requested = signum
