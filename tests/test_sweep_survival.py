"""Sweeps that survive: killing the sweep, or one of its workers, loses no finished point; a
rerun completes only what is missing; a point that fails twice is recorded with its error while
the rest go on. Real processes throughout (a `vibrobox sweep` process killed with SIGKILL; a
`dask worker` process killed under a running point)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from support import cli_env, dask_cluster, requires_core

import vibrobox as vb
from vibrobox import sweep as sw

# Points of about a second each on one core here (a fifth of that let a fast machine finish
# them faster than the test looks).
SLOW = """
name = "slow"
[set]
"run.warmup_periods" = 5.0
"run.measure_periods" = 2000.0
"run.blocks" = 4
"system.layers" = 1.0
[grid]
piston.frequency = [12.0, 14.0, 16.0, 18.0, 20.0, 22.0]
"""


def _done(points: Path) -> set[str]:
    found = set()
    for info in points.glob("*/point.json"):
        # A point directory is assembled under a hidden temporary name (".ID.tmp-…") and
        # renamed into place; only the renamed ones are finished points.
        if info.parent.name.startswith("."):
            continue
        if json.loads(info.read_text())["status"] == "done":
            found.add(info.parent.name)
    return found


@requires_core
def test_a_point_failing_twice_is_recorded_and_the_rest_go_on(tmp_path: Path) -> None:
    spec = sw.SweepSpec(name="f", base=vb.Config.default().with_overrides(
        {"run.warmup_periods": 2.0, "run.measure_periods": 10.0, "run.blocks": 4}),
        zips=({"run.watchdog_seconds": [1e-9, 10.0], "run.watchdog_events": [1_000_000, 1000]},))
    report, _ = sw.run_sweep(spec, tmp_path / "out", workers=2)
    assert (report.done, report.failed) == (1, 1)
    bad = spec.points()[1].id
    info = json.loads((tmp_path / "out" / "points" / bad / "point.json").read_text())
    assert info["status"] == "failed" and info["attempts"] == sw.MAX_ATTEMPTS == 2
    # EngineError, or its subclass StallError where the engine names the watchdog's error.
    assert info["error"]["type"] in ("EngineError", "StallError")
    assert "stalled" in info["error"]["message"]
    good = spec.points()[0].id
    good_info = json.loads((tmp_path / "out" / "points" / good / "point.json").read_text())
    assert good_info["attempts"] == 1


@requires_core
def test_killing_the_sweep_loses_no_finished_point(tmp_path: Path) -> None:
    path = tmp_path / "slow.toml"
    path.write_text(SLOW)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "vibrobox", "sweep", str(path),
                             "--out", str(out),
                             "--workers", "1", "--quiet"], env=cli_env(), start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while len(_done(out / "points")) < 2:
        assert proc.poll() is None, "the sweep ended before it could be killed"
        assert time.monotonic() < deadline, "no two points finished within 240 s"
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)  # the client and its LocalCluster workers, at once
    proc.wait(timeout=60)
    finished = _done(out / "points")
    spec = sw.SweepSpec.from_toml(path)
    assert 2 <= len(finished) < len(spec.points())
    # Every finished point is whole (written under a temporary name, then renamed).
    for pid in finished:
        assert (out / "points" / pid / "summary.json").is_file()
    report, table = sw.run_sweep(spec, out, workers=2)
    assert report.skipped == len(finished)
    assert report.done == len(spec.points()) - len(finished) and report.failed == 0
    assert list(table["status"]) == ["done"] * len(spec.points())


@requires_core
def test_a_point_whose_worker_dies_is_rerun(tmp_path: Path) -> None:
    from distributed import Client

    with dask_cluster(tmp_path / "dask-logs", workers=2) as address:
        spec = sw.SweepSpec.from_dict(
            {"name": "w", "set": {"run.warmup_periods": 5.0, "run.measure_periods": 3000.0,
                                  "system.layers": 1.0},
             "grid": {"piston.frequency": [15.0, 25.0]}})
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            killed = []

            def kill_a_busy_worker(state) -> None:
                # Once both points run, kill the process of one busy worker (its nanny
                # restarts it; the scheduler gives the point to a worker again).
                if killed or state.running < 2:
                    return
                busy = [addr for addr, keys in client.processing().items() if keys]
                if not busy:
                    return
                pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

            report = sw.run_points(spec.points(), tmp_path / "points", client=client,
                                   progress=kill_a_busy_worker, poll_seconds=0.2)
        assert killed, "no worker was killed: the points finished too fast"
        assert (report.done, report.failed) == (2, 0), report.errors
        for point in spec.points():
            info = json.loads((tmp_path / "points" / point.id / "point.json").read_text())
            assert info["status"] == "done"
