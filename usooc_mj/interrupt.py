"""Ctrl-C that stops a sweep at once, cleanly.

CasADi runs Ipopt's callbacks in Python, so a KeyboardInterrupt raised inside one becomes a failed
evaluation that Ipopt steps around: the solve goes on, or ends as a convergence failure that a
sweep would record (measured: SIGINT 12 s into an arm solve at N = 25, and the solve returned
Solve_Succeeded 40 s later). Inside `catching_sigint()` a SIGINT only sets a flag instead; the
solver's iteration callback asks Ipopt to stop when it is set, and the engine's loops (`check`)
raise `Interrupted`, which the command line turns into exit status 130 without recording the α in
flight.
"""

import signal
from contextlib import contextmanager

_requested = False


class Interrupted(Exception):
    """The user pressed Ctrl-C (SIGINT) inside `catching_sigint()`."""


def requested() -> bool:
    """Whether a SIGINT arrived inside `catching_sigint()`."""
    return _requested


def check() -> None:
    """Raise Interrupted if a SIGINT arrived inside `catching_sigint()`."""
    if _requested:
        raise Interrupted("interrupted by Ctrl-C")


@contextmanager
def catching_sigint():
    """Within the block, SIGINT sets the flag that `requested` and `check` read (in the main thread;
    elsewhere the block does nothing). The previous handler is restored on leaving."""
    global _requested
    try:
        previous = signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread: signals cannot be caught here
        yield
        return
    _requested = False
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _requested = False


def _on_sigint(signum, frame):
    global _requested
    _requested = True
