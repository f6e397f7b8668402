"""Sweeps on Dask (issue 14, section 1): a LocalCluster of two workers and a real `dask scheduler`
with two `dask worker` processes on localhost give the records of a one-worker sweep: the wrist's
α are solved cold, so the costs are the same bits, and the Monte Carlo samples are too."""

import json
import shutil
import subprocess
import sys
import time

import pytest

from usooc_mj.cli import main
from usooc_mj.distributed import chains

SWEEP = ["study", "wrist", "--alpha", "0,0.5,1", "--nodes", "25", "--rollouts", "200", "--quiet"]


def test_chains_are_contiguous_and_near_equal():
    assert chains([1, 2, 3, 4, 5], 2) == [[1, 2, 3], [4, 5]]
    assert chains([1, 2], 4) == [[1], [2]]
    assert chains([1, 2, 3], 1) == [[1, 2, 3]]


def _records(folder):
    return {r["alpha"]: r for r in json.loads((folder / "summary.json").read_text())["records"]}


def _same_records(a, b):
    assert set(a) == set(b)
    for alpha in a:
        x, y = a[alpha], b[alpha]
        assert x["converged"] and y["converged"]
        assert y["cost"] == pytest.approx(x["cost"], rel=1e-8, abs=0)
        assert y["montecarlo"] == x["montecarlo"]  # the same samples: identical sample moments
        assert y["seed"] == x["seed"]


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    out = tmp_path_factory.mktemp("one") / "wrist"
    assert main(SWEEP + ["--out", str(out)]) == 0
    return _records(out)


@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
def test_two_local_workers_give_the_records_of_one(one_worker, tmp_path):
    out = tmp_path / "wrist"
    assert main(SWEEP + ["--workers", "2", "--out", str(out)]) == 0
    _same_records(one_worker, _records(out))
    assert (out / "alpha_0.5000.ipopt.log").read_text().count("EXIT: Optimal Solution Found") == 1


@pytest.mark.skipif(shutil.which("dask") is None, reason="the dask command line is not installed")
@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
def test_a_scheduler_and_two_workers_on_localhost_give_the_records_of_one(one_worker, tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    processes = [subprocess.Popen(["dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        for _ in range(2):
            processes.append(subprocess.Popen(
                ["dask", "worker", address, "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from dask.distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        out = tmp_path / "wrist"
        result = subprocess.run([sys.executable, "-m", "usooc_mj.cli", *SWEEP, "--scheduler", address,
                                 "--out", str(out)], capture_output=True, text=True, timeout=600)
        assert result.returncode == 0, result.stdout + result.stderr
        _same_records(one_worker, _records(out))
    finally:
        for p in reversed(processes):
            p.terminate()
        for p in processes:
            p.wait(timeout=30)
