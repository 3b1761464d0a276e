"""Ctrl-C and SIGTERM on `vibrobox sweep`: a real process with its real worker processes (the
process pool's, a LocalCluster's, or none with the inline executor), sent a real SIGINT or
SIGTERM mid-sweep, both as a terminal or a batch system sends it (to every process of the
job, the workers included) and as `kill -INT PID` does (the sweep's process alone). No
traceback; the last line says the sweep was interrupted, how many points are done of how many,
and the command that continues it; exit code 130; no half-written point is left; that command
finishes the sweep."""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support import cli_env, requires_core

import vibrobox as vb
from vibrobox import sweep as sw

pytestmark = requires_core

# Points of about 1.5 s each on one core here (0.3 s at 600 periods was short enough for a fast
# machine to finish every point between the first one's manifest and the signal).
SLOW = """
name = "slow"
[set]
"run.warmup_periods" = 5.0
"run.measure_periods" = 3000.0
"run.blocks" = 4
"system.layers" = 1.0
[grid]
piston.frequency = [12.0, 14.0, 16.0, 18.0, 20.0, 22.0]
"""

LINE = re.compile(r"^interrupted: (\d+) of (\d+) points done; continue with: (vibrobox sweep .+)$")


def _done(points: Path, spec: sw.SweepSpec) -> int:
    return sum(sw.point_status(points, p.id) == "done" for p in spec.points())


@pytest.mark.parametrize(("executor", "sig", "target"), [
    ("auto", signal.SIGINT, "job"),
    ("auto", signal.SIGINT, "process"),
    ("processes", signal.SIGTERM, "job"),
    ("processes", signal.SIGTERM, "process"),
    ("inline", signal.SIGINT, "process"),
    ("inline", signal.SIGTERM, "process"),
    ("inline", signal.SIGINT, "job"),
    ("dask", signal.SIGINT, "job"),
    ("dask", signal.SIGTERM, "process"),
])
def test_ctrl_c_stops_the_sweep_with_one_line_and_the_command_that_continues_it(
        tmp_path: Path, executor: str, sig: signal.Signals, target: str) -> None:
    spec_path = tmp_path / "slow.toml"
    spec_path.write_text(SLOW)
    spec = sw.SweepSpec.from_toml(spec_path)
    out = tmp_path / "out"
    chosen = [] if executor == "auto" else ["--executor", executor]
    proc = subprocess.Popen(
        [sys.executable, "-m", "vibrobox", "sweep", "slow.toml", "--out", "out", "--workers",
         "2", *chosen], cwd=tmp_path, env=cli_env(), start_new_session=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        # As from a terminal: a test suite started in the background inherits SIGINT ignored.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 240
        # A finished point (not one still being assembled under its hidden temporary name).
        while len([m for m in (out / "points").glob(f"*/{sw.MANIFEST_FILE}")
                   if not m.parent.name.startswith(".")]) < 1:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no point finished within 240 s"
            time.sleep(0.05)
        if target == "job":
            os.killpg(proc.pid, sig)  # what Ctrl-C in a terminal (or a batch system) does
        else:
            os.kill(proc.pid, sig)
        signalled = time.monotonic()
        stdout, stderr = proc.communicate(timeout=120)
        stopped = time.monotonic() - signalled
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    output = stdout + stderr
    assert proc.returncode == 130, output
    # The points being run stop at their next chunk of events (about 0.2 s); the rest is
    # cancelling and the table (generous: the machine may be loaded).
    assert stopped < 30, f"the sweep took {stopped:.1f} s to stop"
    assert "Traceback" not in output and "Error" not in output, output
    last = stderr.strip().splitlines()[-1]
    match = LINE.match(last)
    assert match, f"last line: {last!r}\n{output}"
    done, total = int(match.group(1)), int(match.group(2))
    assert total == len(spec.points())
    assert done == _done(out / "points", spec), "the line must count the points done on disk"
    assert 1 <= done < total, "the sweep finished before it could be interrupted"
    assert not stdout.strip(), "nothing else after the interrupted line"
    # The table is written with the points done so far; nothing is left half-written.
    table = vb.load_sweep(out)
    assert list(table["status"]).count("done") == done
    assert "failed" not in set(table["status"]), "an interrupted point is not a failed one"
    assert not [x.name for x in (out / "points").iterdir() if x.name.startswith(".")]
    if executor != "auto":
        assert "--executor" in match.group(3)

    # The command it prints continues the sweep.
    command = shlex.split(match.group(3))
    assert command[:2] == ["vibrobox", "sweep"]
    rerun = subprocess.run([sys.executable, "-m", "vibrobox", *command[1:]], cwd=tmp_path,
                           env=cli_env(), capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{total} points: {done} already done, {total - done} run, 0 failed" in rerun.stdout
    assert (vb.load_sweep(out)["status"] == "done").all()
