"""Sweeps on a Dask cluster: `usooc study … --workers N` (a LocalCluster of N worker processes) or
`--scheduler ADDRESS` (an existing cluster, `dask scheduler` / `dask worker`), with Dask's own
futures and `as_completed`.

The α of a sweep are split into contiguous chains, one per worker; each chain is warm-started along
itself (every α a task that takes the solution of the α before it in its chain, as a future), so
that a chain runs as the serial sweep would and the chains run side by side. Each worker runs
`solve_alpha.solve_alpha` and returns its solution and Monte Carlo arrays (`AlphaResult`); the
client writes the results folder as each α arrives (`sweep.run`), so workers need no shared disk.
Every α's replay seed depends on the study seed and α alone, so the samples do not depend on the
number of workers or on the order of arrival; with warm starts, the first α of each chain starts
cold instead, which changes a cost only within the solver's tolerance.
"""

import time
from contextlib import contextmanager
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

from . import interrupt
from .mjsystem import use_threads
from .solve_alpha import alpha_seed, solve_alpha


def chains(alphas: Sequence[float], n: int) -> List[List[float]]:
    """`alphas` in order, cut into min(n, len(alphas)) contiguous chains of near-equal length."""
    n = max(1, min(n, len(alphas)))
    size, extra = divmod(len(alphas), n)
    out, start = [], 0
    for i in range(n):
        stop = start + size + (1 if i < extra else 0)
        out.append(list(alphas[start:stop]))
        start = stop
    return out


@contextmanager
def client_for(workers: Optional[int] = None, scheduler: Optional[str] = None):
    """A dask.distributed Client: of the cluster at `scheduler`, or of a new LocalCluster of
    `workers` single-threaded worker processes (closed on leaving)."""
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        yield client


def _solve(study, alpha, settings, seed, warm):
    """One α on a worker, with one MuJoCo thread: the workers share the machine's cores."""
    use_threads(1)
    return solve_alpha(study, alpha, settings, seed, warm)


def _next_start(result):
    return result.next_start(result.start)


def run_chains(client, study, alphas: Sequence[float], todo: Sequence[float], reused: Dict, settings, seed: int,
               reporter) -> Iterator[Tuple[float, object]]:
    """Solve the α in `todo` on the client's workers in chains (`chains`, one per worker) and yield
    (α, solve_alpha.AlphaResult) as each arrives. `reused`: α → the Solution of an α already done, which
    starts the α after it in its chain. Raises interrupt.Interrupted on Ctrl-C or SIGTERM (the tasks in flight
    are cancelled), and whatever a task raised."""
    from dask.distributed import as_completed

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    pending = {}
    for chain in chains(list(alphas), workers):
        previous = None
        for alpha in chain:
            if alpha in reused:
                previous = reused[alpha]
                continue
            if alpha not in todo:
                continue
            future = client.submit(_solve, study, alpha, settings, alpha_seed(seed, alpha),
                                   previous if settings.warm_start else None, pure=False)
            pending[future] = alpha
            previous = client.submit(_next_start, future, pure=False)
    lengths = [len(chain) for chain in chains(list(alphas), workers)]
    reporter.message(f"    {len(pending)} α to solve on {workers} worker(s), the sweep in chains of {lengths}")
    arrived = as_completed(list(pending))
    try:
        while not arrived.is_empty():
            for future in arrived.next_batch(block=False):
                yield pending[future], future.result()
            interrupt.check()
            time.sleep(0.05)
    finally:
        client.cancel(list(pending))
