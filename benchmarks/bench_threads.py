"""How MuJoCo's batched forward scales with threads, on one second-order evaluation's worth of rows.

    python benchmarks/bench_threads.py [--rows 9300] [--repeat 20]

`MjSystem.batch` asks `mujoco.batch.Batch` for nthread=0, which uses every core; this prints the
time of `forward` over --rows rows of the arm (the rows of one second-order evaluation of its 76
nodes at N = 75) with 1 thread, with every core, and their ratio.
"""

import argparse
import os
import time

import numpy as np
from mujoco import batch as mjbatch

from usooc_mj.studies import arm


def timed_forward(model, rows, nthread, repeat):
    b = mjbatch.Batch(model, rows, nthread=nthread)
    ids = np.arange(rows)
    b.forward(ids=ids)
    start = time.perf_counter()
    for _ in range(repeat):
        b.forward(ids=ids)
    return (time.perf_counter() - start) / repeat, b.nthread


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--rows", type=int, default=9300)
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    model = arm.system().model
    one, _ = timed_forward(model, args.rows, 1, args.repeat)
    every, n = timed_forward(model, args.rows, 0, args.repeat)
    print(f"{args.rows} mj_forward rows of the arm: 1 thread {1e3 * one:.1f} ms, {n} threads (nthread=0, "
          f"{os.cpu_count()} cores) {1e3 * every:.1f} ms: {one / every:.2f}× faster")


if __name__ == "__main__":
    main()
