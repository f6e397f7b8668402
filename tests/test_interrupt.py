"""Ctrl-C during a sweep (issue 14, section 3): exit 130 at once with no record of the α in flight
and no traceback, the finished α kept and listed in summary.json, and a rerun of the same command that
completes; a SIGTERM (`timeout`, a scheduler's limit) the same, with exit status 143."""

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace

import pytest

from usooc_mj import sweep
from usooc_mj.interrupt import Interrupted, catching_stops
from usooc_mj.report import write_report
from usooc_mj.results import StudyResults
from usooc_mj.studies import toy
from usooc_mj.validate import validate

# The wrist on a fine grid, so that its solve lasts a few seconds: long enough to be interrupted.
COMMAND = [sys.executable, "-m", "usooc_mj.cli", "study", "wrist", "--alpha", "0,0.5", "--nodes", "250",
           "--rollouts", "20"]


@pytest.mark.skipif(os.name != "posix", reason="signals to a child process")
@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_during_a_solve_exits_130_at_once_and_the_rerun_resumes(tmp_path, signum):
    out = tmp_path / "wrist"
    command = COMMAND + ["--out", str(out)]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in child.stdout:  # wait until the second α's solve has begun
        lines.append(line)
        if "α = 0.5000: solving" in line:
            break
    else:
        pytest.fail("the sweep never reached α = 0.5: " + "".join(lines) + child.stderr.read())
    time.sleep(1.0)
    sent = time.perf_counter()
    child.send_signal(signum)
    stdout, stderr = child.communicate(timeout=30)
    elapsed = time.perf_counter() - sent
    assert child.returncode == 128 + signum, stdout + stderr
    assert elapsed < 2.0, f"took {elapsed:.1f} s to stop"
    assert "Traceback" not in stderr and "Run the same command again to resume" in stderr
    assert (out / "alpha_0.0000.json").is_file() and not (out / "alpha_0.5000.json").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert [r["alpha"] for r in summary["records"]] == [0.0] and summary["unfinished"] == [0.5]

    rerun = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "α = 0.0000: already done" in rerun.stdout
    record = json.loads((out / "alpha_0.5000.json").read_text())
    assert record["converged"] and record["solver_status"] == "Solve_Succeeded"


def test_an_interrupted_sweep_writes_the_summary_of_the_alpha_it_finished(tmp_path):
    """Ctrl-C (Interrupted, as `catching_sigint` raises it) as the second α starts: summary.json holds the
    first α's record, says the sweep was interrupted and which α it did not finish, and StudyResults,
    `usooc report` and `usooc validate` read it; the rerun finishes the sweep and writes the whole summary."""
    study = replace(toy.STUDY, alphas=(0.3, 0.5), rollouts=10, nodes=10)

    def progress(message):
        if "α = 0.5000: solving" in message:
            raise Interrupted("interrupted by Ctrl-C")

    with pytest.raises(Interrupted):
        sweep.run(study, tmp_path, progress=progress)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["unfinished"] == [0.5]
    assert [r["alpha"] for r in summary["records"]] == [0.3] and summary["records"][0]["converged"]
    assert StudyResults(tmp_path).alphas == [0.3]
    page = write_report(tmp_path, stills=False).read_text()
    assert "The sweep was interrupted" in page and "α = 0.5" in page
    report = validate(tmp_path, rollouts=20, progress=lambda msg: None, out=tmp_path / "validation")
    assert list(report["alphas"]) == ["alpha_0.3000"]

    records = sweep.run(study, tmp_path, progress=lambda msg: None)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [r["alpha"] for r in records] == [0.3, 0.5] and "interrupted" not in summary and "unfinished" not in summary


@pytest.mark.skipif(os.name != "posix", reason="SIGTERM to this process")
def test_a_sigterm_stops_the_sweep_as_ctrl_c_does_and_its_summary_is_written(tmp_path):
    """A real SIGTERM to this process as the second α starts (as `timeout` sends one), inside
    catching_stops: the solve in flight stops with Interrupted, which names the signal and gives exit
    status 143, and summary.json holds the first α and lists the second as unfinished. Leaving the
    block restores the handler that was there before."""
    study = replace(toy.STUDY, alphas=(0.3, 0.5), rollouts=10, nodes=10)
    before = signal.getsignal(signal.SIGTERM)

    def progress(message):
        if "α = 0.5000: solving" in message:
            os.kill(os.getpid(), signal.SIGTERM)

    with catching_stops(), pytest.raises(Interrupted) as stop:
        sweep.run(study, tmp_path, progress=progress)
    assert stop.value.signum == signal.SIGTERM and stop.value.exit_status == 143 and "SIGTERM" in str(stop.value)
    assert signal.getsignal(signal.SIGTERM) is before
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["unfinished"] == [0.5]
    assert [r["alpha"] for r in summary["records"]] == [0.3]
