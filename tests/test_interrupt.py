"""Ctrl-C during a sweep (issue 14, section 3): exit 130 at once with no record of the α in flight
and no traceback, the finished α kept, and a rerun of the same command that completes."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

# The wrist on a fine grid, so that its solve lasts a few seconds: long enough to be interrupted.
COMMAND = [sys.executable, "-m", "usooc_mj.cli", "study", "wrist", "--alpha", "0,0.5", "--nodes", "250",
           "--rollouts", "20"]


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process")
@pytest.mark.slow  # part of the must-holds; slow: `pytest -m slow`
def test_ctrl_c_during_a_solve_exits_130_at_once_and_the_rerun_resumes(tmp_path):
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
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=30)
    elapsed = time.perf_counter() - sent
    assert child.returncode == 130, stdout + stderr
    assert elapsed < 2.0, f"took {elapsed:.1f} s to stop"
    assert "Traceback" not in stderr and "Run the same command again to resume" in stderr
    assert (out / "alpha_0.0000.json").is_file() and not (out / "alpha_0.5000.json").exists()

    rerun = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "α = 0.0000: already done" in rerun.stdout
    record = json.loads((out / "alpha_0.5000.json").read_text())
    assert record["converged"] and record["solver_status"] == "Solve_Succeeded"
