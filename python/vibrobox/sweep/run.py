"""Running sweep points on dask.distributed.

:func:`run_points` submits the points that are not finished to a dask cluster (a LocalCluster
of one worker process per core by default, or an existing scheduler), longest first. Workers
only compute: each task builds the config, runs it, and sends the :class:`~vibrobox.result.Result`
back (or the error, as data); the client writes the point directories
(:mod:`vibrobox.sweep.store`), so the workers need no shared file system. A point that raises
(or whose worker dies) is tried once more, then recorded as failed; the sweep goes on. A rerun
skips finished points (those whose files verify, :mod:`vibrobox.sweep.store`) and runs the
failed, damaged and missing ones again.

Ctrl-C (SIGINT) does not raise inside dask or inside a half-written point: while a sweep runs
it only sets a flag, which the sweep checks between events (every ``poll_seconds`` at most);
the sweep then cancels the points not finished, closes the cluster it started (dask's loggers
silenced), writes the table, and returns with ``interrupted = True``."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vibrobox.config import Config
from vibrobox.io.atomic import write_text
from vibrobox.sweep.cluster import open_client, quiet_dask
from vibrobox.sweep.outdir import check_sweep_dir
from vibrobox.sweep.spec import SweepPoint, SweepSpec
from vibrobox.sweep.store import POINTS, SWEEP_FILE, PointState, point_state, write_point
from vibrobox.sweep.table import collect, write_table

__all__ = ["MAX_ATTEMPTS", "LogHook", "ProgressHook", "SweepProgress", "SweepReport",
           "estimated_cost", "open_client", "run_points", "run_sweep"]

_log = logging.getLogger("vibrobox.sweep")


def _run_point(config: dict[str, Any]) -> dict[str, Any]:
    """The task a worker runs: build the config, run it, send back the Result (or the error).

    Errors are caught here and returned as data so that they reach the client whatever their
    class (an exception that cannot be unpickled would be lost).
    """
    from vibrobox.simulation import Simulation

    wall0, cpu0 = time.perf_counter(), time.process_time()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        result = Simulation(Config.from_dict(config)).run()
        error = None
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            raise
        result = None
        error = {"type": type(exc).__name__, "message": str(exc),
                 "traceback": traceback.format_exc()}
    return {"result": result, "error": error, "worker": worker,
            "cpu_seconds": time.process_time() - cpu0,
            "task_seconds": time.perf_counter() - wall0}


def estimated_cost(cfg: Config) -> float:
    """A rough relative cost of a run: disks times simulated seconds (for ordering the points
    longest first, and for the time left)."""
    r = cfg.resolved
    return r.particles * (r.warmup_seconds + r.measure_seconds) + 1.0


@dataclass
class SweepProgress:
    """What a sweep has done so far; handed to the progress callback after every change."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    running: int = 0
    damaged: int = 0
    cost_total: float = 0.0
    cost_done: float = 0.0
    started: float = field(default_factory=time.perf_counter)

    @property
    def finished(self) -> int:
        """Points that need nothing more: skipped, done, or failed."""
        return self.skipped + self.done + self.failed

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    @property
    def seconds_left(self) -> float | None:
        """Estimated wall time left (from the cost run so far), or None before the first point."""
        if self.cost_done <= 0:
            return None
        remaining = max(self.cost_total - self.cost_done, 0.0)
        return self.elapsed * remaining / self.cost_done


@dataclass
class SweepReport:
    """What :func:`run_points` did.

    Attributes:
        total: distinct points.
        skipped: points already finished before this call (not run again).
        done: points run to completion by this call.
        failed: points that failed in this call (their errors are in ``errors``).
        damaged: points found damaged (files that do not verify) and so run again; their ids
            and what was wrong are in ``damaged_points``.
        wall_seconds: wall time of the call.
        cpu_seconds: CPU time of the tasks run by this call, summed over workers.
        errors: point id -> error message, for the points that failed in this call.
        interrupted: True when Ctrl-C stopped the call.
        states: point id -> :class:`~vibrobox.sweep.store.PointState` at the end of the call,
            for the points it checked or wrote.
    """

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    damaged: int = 0
    wall_seconds: float = 0.0
    cpu_seconds: float = 0.0
    errors: dict[str, str] = field(default_factory=dict)
    damaged_points: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False
    states: dict[str, PointState] = field(default_factory=dict, repr=False)

    @property
    def finished(self) -> int:
        """Points done: skipped (done before) and done by this call."""
        return self.skipped + self.done


ProgressHook = Callable[[SweepProgress], None]
#: Receives one line for each thing the user should know (a damaged point run again, ...).
LogHook = Callable[[str], None]


class _Interrupt:
    """Ctrl-C as a flag while a sweep runs (see the module docstring)."""

    def __init__(self) -> None:
        self.requested = False

    def __call__(self, signum: int, frame: Any) -> None:
        self.requested = True


_active: list[_Interrupt] = []


@contextlib.contextmanager
def _interrupt_flag() -> Iterator[_Interrupt]:
    """The flag SIGINT sets while the block runs (in the main thread; the same flag for nested
    blocks). Where Python cannot take the signal (another thread) or SIGINT is ignored, the flag
    is never set and Ctrl-C behaves as it did."""
    if _active:
        yield _active[-1]
        return
    flag = _Interrupt()
    previous = None
    if threading.current_thread() is threading.main_thread():
        current = signal.getsignal(signal.SIGINT)
        if current is not signal.SIG_IGN:
            previous = signal.signal(signal.SIGINT, flag)
    _active.append(flag)
    try:
        yield flag
    finally:
        _active.pop()
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _failure_payload(exc: BaseException) -> dict[str, Any]:
    return {"result": None, "worker": None, "cpu_seconds": None, "task_seconds": None,
            "error": {"type": type(exc).__name__, "message": str(exc),
                      "traceback": "".join(traceback.format_exception(exc))}}


def run_points(points: Sequence[SweepPoint], points_dir: str | Path, *, client: Any = None,
               scheduler: str | None = None, workers: int | None = None,
               progress: ProgressHook | None = None, poll_seconds: float = 0.5,
               log: LogHook | None = None) -> SweepReport:
    """Run the points that are not finished under ``points_dir``; skip the finished ones (those
    whose files verify against their manifest). A damaged point is run again, and ``log`` (or,
    without it, the ``vibrobox.sweep`` logger) is told which and why.

    Args:
        points: the points (ids must be distinct).
        points_dir: where the point directories live (``DIR/points`` for a sweep).
        client: a dask.distributed Client to use; if None one is opened with
            :func:`open_client` (``scheduler``, ``workers``) and closed at the end.
        progress: called with a :class:`SweepProgress` whenever something changes, and every
            ``poll_seconds`` while points run.
        log: called with one line for each damaged point found.

    Returns:
        a :class:`SweepReport`. Failed points do not raise; Ctrl-C cancels the pending tasks and
        returns with ``interrupted = True``.
    """
    say = log or _log.warning
    points_dir = Path(points_dir)
    points_dir.mkdir(parents=True, exist_ok=True)
    state = SweepProgress(total=len(points))
    report = SweepReport(total=len(points))
    wall0 = time.perf_counter()
    with _interrupt_flag() as interrupt:
        todo = []
        for point in points:
            if interrupt.requested:
                report.interrupted = True
                return report
            found = point_state(points_dir, point.id)
            report.states[point.id] = found
            if found.status == "done":
                state.skipped += 1
                continue
            if found.status == "damaged":
                report.damaged += 1
                report.damaged_points[point.id] = found.reason
                say(f"point {point.id} is damaged ({found.reason}); running it again")
            todo.append(point)
        report.skipped = state.skipped
        state.damaged = report.damaged
        state.cost_total = sum(estimated_cost(p.config) for p in todo)
        if progress:
            progress(state)
        if not todo:
            return report
        with quiet_dask() as quiet, contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(open_client(scheduler, workers))
            if not interrupt.requested:
                _execute(todo, points_dir, client, state, report, progress, poll_seconds,
                         interrupt)
            if interrupt.requested:
                report.interrupted = True
                quiet.activate()  # for the cancelling and the closing of the cluster
        report.wall_seconds = time.perf_counter() - wall0
    return report


#: Attempts a point gets before it is recorded as failed.
MAX_ATTEMPTS = 2


def _execute(todo: Sequence[SweepPoint], points_dir: Path, client: Any, state: SweepProgress,
             report: SweepReport, progress: ProgressHook | None, poll_seconds: float,
             interrupt: _Interrupt) -> None:
    from distributed import wait

    # Longest first, so that one long point does not finish alone at the end.
    order = sorted(todo, key=lambda p: -estimated_cost(p.config))
    futures = {}
    attempts: dict[str, int] = {}

    def submit(point: SweepPoint, priority: int) -> None:
        attempts[point.id] = attempts.get(point.id, 0) + 1
        suffix = "" if attempts[point.id] == 1 else f"-attempt{attempts[point.id]}"
        fut = client.submit(_run_point, point.config.to_dict(), key=f"vibrobox-{point.id}{suffix}",
                            pure=False, priority=priority, retries=0)
        futures[fut] = point
        pending.add(fut)

    pending: set = set()
    for rank, point in enumerate(order):
        submit(point, len(order) - rank)
    state.started = time.perf_counter()
    try:
        while pending and not interrupt.requested:
            try:
                finished, pending = wait(pending, timeout=poll_seconds,
                                         return_when="FIRST_COMPLETED")
            except (TimeoutError, asyncio.TimeoutError):
                finished = set()
            for fut in finished:
                point = futures[fut]
                if fut.status == "finished":
                    payload = fut.result()
                else:
                    try:
                        payload = _failure_payload(fut.exception())
                    except BaseException as exc:  # noqa: BLE001 - cancelled, lost, ...
                        payload = _failure_payload(exc)
                if payload.get("error") and attempts[point.id] < MAX_ATTEMPTS:
                    # A point is recorded as failed only when it fails twice: the first failure
                    # may be the machine's (a worker lost, memory), not the point's.
                    fut.release()
                    submit(point, len(order))
                    continue
                payload = {**payload, "attempts": attempts[point.id]}
                status = write_point(points_dir, point, payload)
                report.states[point.id] = point_state(points_dir, point.id)
                if payload.get("cpu_seconds"):
                    report.cpu_seconds += float(payload["cpu_seconds"])
                state.cost_done += estimated_cost(point.config)
                if status == "done":
                    state.done += 1
                    report.done += 1
                else:
                    state.failed += 1
                    report.failed += 1
                    err = payload.get("error") or {}
                    report.errors[point.id] = f"{err.get('type')}: {err.get('message')}"
                fut.release()
            state.running = _running(client, {f.key for f in pending})
            if progress:
                progress(state)
    except KeyboardInterrupt:
        # SIGINT as an exception: the flag could not be installed (not the main thread).
        interrupt.requested = True
    finally:
        state.running = 0
    if interrupt.requested and pending:
        with contextlib.suppress(Exception):
            client.cancel(list(pending))


def _running(client: Any, keys: set[str]) -> int:
    """How many of ``keys`` the workers are processing now."""
    try:
        processing = client.processing()
    except Exception:  # noqa: BLE001 - only for the progress display
        return 0
    return sum(1 for tasks in processing.values() for key in tasks if key in keys)


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, client: Any = None,
              scheduler: str | None = None, workers: int | None = None,
              progress: ProgressHook | None = None, force: bool = False,
              log: LogHook | None = None) -> tuple[SweepReport, Any]:
    """Run a whole sweep into ``out_dir``: ``sweep.toml`` (the sweep, base inlined),
    ``points/<id>/`` per point, ``results.parquet`` and ``results.csv``.

    ``out_dir`` must be missing or empty, or hold the same sweep (the same base config, and
    every point it holds is a point of ``spec``: a rerun, or a grown grid); see
    :mod:`vibrobox.sweep.outdir`. With ``force``, a directory holding anything else is taken
    over: its ``sweep.toml`` and results tables are replaced, nothing else is removed, and the
    finished points ``spec`` shares with it are not run again.

    Returns:
        the :class:`SweepReport` and the results DataFrame (as :func:`load_sweep` reads it).

    Raises:
        OutputExistsError: ``out_dir`` holds another sweep or other files, and ``force`` is
            false (nothing is written).
        NotADirectoryError: ``out_dir`` is a file.
    """
    say = log or _log.info
    out = Path(out_dir)
    points = spec.points()
    note = check_sweep_dir(out, spec, points, force=force)
    if note:
        say(note)
    with _interrupt_flag():
        write_text(out / SWEEP_FILE, spec.to_toml())
        report = SweepReport(total=len(points))
        try:
            report = run_points(points, out / POINTS, client=client, scheduler=scheduler,
                                workers=workers, progress=progress, log=log)
        finally:
            table = collect(points, out / POINTS, report.states)
            write_table(table, out)
    return report, table
