"""The sweep executors (inline, processes, dask, auto) on the real engine: the same table from
each, bit for bit (the engine is deterministic); the workers write their point directories and
the client checks them; a point that fails twice is recorded by each; a process-pool worker
killed under its point does not lose the point; the progress counts as running only points
being run; ``auto`` chooses as documented."""

from __future__ import annotations

import json
import os
import shutil
import signal
from pathlib import Path

import pandas as pd
import pytest
from support import requires_core

import vibrobox as vb
from vibrobox import sweep as sw
from vibrobox.sweep.executor import INLINE_COST, choose
from vibrobox.sweep.store import check_written, write_point_files

SHORT = {"run.warmup_periods": 2.0, "run.measure_periods": 10.0, "run.blocks": 4}
# Columns that depend on the machine or on where the point ran, not on the physics.
TIMING = {"wall_seconds", "collisions_per_second", "events_per_second", "cpu_seconds",
          "task_seconds", "worker"}


def small_spec() -> sw.SweepSpec:
    return sw.SweepSpec(name="small", base=vb.Config.default().with_overrides(SHORT),
                        grid={"system.layers": [0.5, 1.0], "piston.frequency": [15.0, 25.0]},
                        zips=({"collisions.law": ["mcnamara-falcon", "constant"],
                               "collisions.restitution": [0.95, 0.7]},))


def physics(table: pd.DataFrame) -> pd.DataFrame:
    return table[[c for c in table.columns if c not in TIMING]]


# ----- choosing (no engine needed) ------------------------------------------------------------


def test_auto_chooses_inline_processes_or_dask() -> None:
    assert choose("auto", points=1, cost=1e9) == "inline"
    assert choose("auto", points=50, cost=INLINE_COST / 2) == "inline"
    assert choose("auto", points=50, cost=INLINE_COST * 2) == "processes"
    assert choose("auto", points=1, cost=1.0, scheduler="tcp://127.0.0.1:1") == "dask"
    assert choose("auto", points=1, cost=1.0, client=object()) == "dask"
    for name in ("inline", "processes", "dask"):
        assert choose(name, points=5, cost=1e9) == name


def test_unknown_executor_and_scheduler_without_dask_are_refused(tmp_path: Path) -> None:
    spec = small_spec()
    with pytest.raises(ValueError, match="executor = 'threads': must be one of auto, inline"):
        sw.run_points(spec.points(), tmp_path / "p", executor="threads")
    with pytest.raises(ValueError, match="a dask scheduler or client needs executor = 'dask'"):
        sw.run_points(spec.points(), tmp_path / "p", executor="processes",
                      scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="write_points = 'nobody'"):
        sw.run_points(spec.points(), tmp_path / "p", write_points="nobody")
    assert not (tmp_path / "p").exists(), "nothing is written before the arguments are checked"


# ----- running (compiled engine) ---------------------------------------------------------------


@requires_core
def test_every_executor_gives_the_same_table(tmp_path: Path) -> None:
    spec = small_spec()
    tables = {}
    for executor, write in [("inline", "auto"), ("processes", "auto"), ("dask", "auto"),
                            ("processes", "client")]:
        seen: list[tuple[int, int]] = []
        out = tmp_path / f"{executor}-{write}"
        report, table = sw.run_sweep(spec, out, executor=executor, workers=2,
                                     write_points=write,
                                     progress=lambda s, seen=seen: seen.append(
                                         (s.running, s.finished)))
        assert report.executor == executor
        assert (report.done, report.failed) == (8, 0), report.errors
        assert seen[-1] == (0, 8)
        limit = 1 if executor == "inline" else 2
        assert max(r for r, _ in seen) <= limit, seen
        assert any(r >= 1 for r, _ in seen), "a point was never shown running"
        workers = set(table["worker"])
        if executor == "inline":
            assert workers == {f"{os.uname().nodename}:{os.getpid()}"}
        else:
            assert all(not w.endswith(f":{os.getpid()}") for w in workers), workers
        for point in spec.points():
            # Written whole, by whichever process, and verified with every sha256.
            state = sw.verify_point(out / "points" / point.id)
            assert state.status == "done", state.reason
            assert state.info is not None and state.info["attempts"] == 1
            assert state.info["worker"] == table.set_index("point_id").loc[point.id, "worker"]
        assert not [x for x in (out / "points").iterdir() if x.name.startswith(".")]
        # The table built from the workers' states is the one rebuilt from the directories.
        pd.testing.assert_frame_equal(table, sw.collect(spec.points(), out / "points"))
        tables[(executor, write)] = physics(table)
    first = tables[("inline", "auto")]
    for key, table in tables.items():
        pd.testing.assert_frame_equal(table, first, obj=str(key))


@requires_core
@pytest.mark.parametrize("executor", ["inline", "processes", "dask"])
def test_a_point_failing_twice_is_recorded_by_every_executor(tmp_path: Path,
                                                            executor: str) -> None:
    # watchdog_events = 1000 within 10 s: the bed makes far more events than that, so the
    # engine stops the second point with a watchdog error at once, on both attempts.
    spec = sw.SweepSpec(name="f", base=vb.Config.default().with_overrides(SHORT),
                        zips=({"run.watchdog_seconds": [1e-9, 10.0],
                               "run.watchdog_events": [1_000_000, 1000]},))
    out = tmp_path / "out"
    report, table = sw.run_sweep(spec, out, executor=executor, workers=2)
    assert (report.done, report.failed) == (1, 1)
    good, bad = (p.id for p in spec.points())
    info = json.loads((out / "points" / bad / "point.json").read_text())
    assert info["status"] == "failed" and info["attempts"] == sw.MAX_ATTEMPTS
    assert info["error"]["type"] in ("EngineError", "StallError")
    assert sw.verify_point(out / "points" / bad).status == "failed"
    assert json.loads((out / "points" / good / "point.json").read_text())["attempts"] == 1
    assert list(table["status"]) == ["done", "failed"]
    # A rerun skips the done point and tries the failed one again.
    report2, _ = sw.run_sweep(spec, out, executor=executor, workers=2)
    assert (report2.skipped, report2.done, report2.failed) == (1, 0, 1)


@requires_core
def test_the_client_checks_a_directory_a_worker_wrote(tmp_path: Path) -> None:
    point = small_spec().points()[0]
    result = vb.Simulation(point.config).run()
    points = tmp_path / "points"
    info, manifest = write_point_files(points, point, {"result": result, "worker": "w:1"})
    assert info["status"] == "done"
    state = check_written(points, point.id, manifest)
    assert state.status == "done" and state.summary == json.loads(
        (points / point.id / "summary.json").read_text())
    # Another manifest than the one the worker sent.
    other = json.loads(json.dumps(manifest))
    other["files"]["summary.json"]["sha256"] = "0" * 64
    assert check_written(points, point.id, other).status == "damaged"
    # A file cut short after the worker wrote it.
    with open(points / point.id / "timeseries.parquet", "r+b") as f:
        f.truncate(10)
    state = check_written(points, point.id, manifest)
    assert state.status == "damaged" and "timeseries.parquet has 10 bytes" in state.reason
    # A directory the client does not see (a worker without the shared file system).
    shutil.rmtree(points / point.id)
    state = check_written(points, point.id, manifest)
    assert state.status == "missing" and "no shared file system" in state.reason


def _pool_workers() -> list[int]:
    """The process pool's workers: children of this process's forkserver (or, with spawn, of
    this process) that run multiprocessing's code."""
    def parent(pid: int) -> int:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[1])

    def cmdline(pid: int) -> str:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode(errors="replace")

    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        pid = int(entry)
        try:
            ppid = parent(pid)
            if ppid == os.getpid() and "multiprocessing.spawn" in cmdline(pid):
                pids.append(pid)
            elif ppid != os.getpid() and parent(ppid) == os.getpid() and \
                    "forkserver" in cmdline(ppid):
                pids.append(pid)
        except (OSError, ValueError, IndexError):
            continue
    return pids


@requires_core
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds the workers through /proc")
def test_a_point_whose_pool_worker_is_killed_is_run_again(tmp_path: Path) -> None:
    spec = sw.SweepSpec.from_dict(
        {"name": "w", "set": {"run.warmup_periods": 5.0, "run.measure_periods": 3000.0,
                              "system.layers": 1.0},
         "grid": {"piston.frequency": [15.0, 25.0]}})
    killed: list[int] = []

    def kill_a_worker(state: sw.SweepProgress) -> None:
        if killed or state.running < 2:
            return
        workers = _pool_workers()
        if workers:
            os.kill(workers[0], signal.SIGKILL)
            killed.append(workers[0])

    report = sw.run_points(spec.points(), tmp_path / "points", executor="processes",
                           workers=2, progress=kill_a_worker, poll_seconds=0.2)
    assert killed, "no worker was killed: the points finished too fast"
    assert (report.done, report.failed) == (2, 0), report.errors
    for point in spec.points():
        assert sw.verify_point(tmp_path / "points" / point.id).status == "done"
    assert not [x for x in (tmp_path / "points").iterdir() if x.name.startswith(".")]



@requires_core
def test_inline_and_processes_do_not_import_dask_or_matplotlib(tmp_path: Path) -> None:
    # Start-up: dask's and matplotlib's imports cost seconds; a sweep that does not use them
    # must not load them (a real `vibrobox sweep`, run in this interpreter's image).
    import subprocess
    import sys

    from support import cli_env

    (tmp_path / "s.toml").write_text(
        'name = "s"\n[set]\n"system.particles" = 5\n"run.warmup_periods" = 0.1\n'
        '"run.measure_periods" = 0.5\n"run.blocks" = 2\n[grid]\nseed = [1, 2]\n')
    code = ("import runpy, sys\n"
            "sys.argv = ['vibrobox', *sys.argv[1:]]\n"
            "try:\n"
            "    runpy.run_module('vibrobox', run_name='__main__')\n"
            "finally:\n"
            "    print('loaded', sorted(m for m in ('distributed', 'dask', 'matplotlib')"
            " if m in sys.modules))\n")
    for executor in ("inline", "processes"):
        proc = subprocess.run([sys.executable, "-c", code, "sweep", "s.toml", "--out",
                               f"out-{executor}", "--executor", executor, "--quiet"],
                              cwd=tmp_path, env=cli_env(), capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert "loaded []" in proc.stdout, proc.stdout


def test_only_the_temporaries_of_the_given_points_are_removed(tmp_path: Path) -> None:
    from vibrobox.sweep.store import remove_temporaries

    a, b = "a" * 32, "b" * 32
    for name in (f".{a}.tmp-1234abcd", f".{b}.tmp-5678ef01", a, f".{a}.old-9abc"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text("{}")
    remove_temporaries(tmp_path, [a])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f".{b}.tmp-5678ef01", a, f".{a}.old-9abc"])


@requires_core
def test_a_pool_whose_workers_cannot_start_fails_the_points_and_ends(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Workers that die as they start (here: the initializer exits the process) break every
    # pool: the points count an attempt each time and end failed, instead of waiting forever
    # for a pool that works.
    from concurrent import futures as cf

    from vibrobox.sweep import executor

    def dying_pool(self: executor.ProcessExecutor) -> cf.ProcessPoolExecutor:
        self._spawned = 0
        self._started, self._stopping = self._ctx.SimpleQueue(), self._ctx.Event()
        self._pool_ran = False
        return cf.ProcessPoolExecutor(self.workers, mp_context=self._ctx,
                                      initializer=os._exit, initargs=(3,))

    monkeypatch.setattr(executor.ProcessExecutor, "_new_pool", dying_pool)
    spec = small_spec()
    points = spec.points()[:2]
    report = sw.run_points(points, tmp_path / "points", executor="processes", workers=2)
    assert (report.done, report.failed) == (0, 2)
    for point in points:
        info = json.loads((tmp_path / "points" / point.id / "point.json").read_text())
        assert info["attempts"] == sw.MAX_ATTEMPTS
        assert info["error"]["type"] == "BrokenProcessPool"
