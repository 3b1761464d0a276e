"""Running sweep points: :func:`run_points` and :func:`run_sweep`.

:func:`run_points` gives the points that are not finished to an executor
(:mod:`vibrobox.sweep.executor`: in this process, a pool of worker processes, or dask),
longest first. Each worker runs its point, writes the point's directory and sends back only
its small state (:mod:`vibrobox.sweep.task`), which the client checks against the directory
and keeps for the table; so the client's memory grows with the table, not with the runs. A
point that raises (or whose worker dies) is tried once more, then recorded as failed (the
client writes its directory: config, statepoint, error); the sweep goes on. A rerun skips
finished points (those whose files verify, :mod:`vibrobox.sweep.store`) and runs the failed,
damaged and missing ones again.

Ctrl-C (SIGINT) and SIGTERM do not raise inside a worker or inside a half-written point: while
a sweep runs they only set a flag, which the sweep checks between events (every
``poll_seconds`` at most); the sweep then cancels the points not finished, stops the workers it
started, writes the table, and returns with ``interrupted = True``."""

from __future__ import annotations

import contextlib
import logging
import platform
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vibrobox.config import Config
from vibrobox.io.atomic import write_text
from vibrobox.sweep.cluster import open_client
from vibrobox.sweep.executor import WRITE_POINTS, Executor, choose, open_executor
from vibrobox.sweep.outdir import check_sweep_dir
from vibrobox.sweep.spec import SweepPoint, SweepSpec
from vibrobox.sweep.store import (
    POINTS,
    SWEEP_FILE,
    PointState,
    check_written,
    point_state,
    remove_temporaries,
    write_point_files,
)
from vibrobox.sweep.table import collect, write_table
from vibrobox.sweep.task import Outcome, PointTask

__all__ = ["MAX_ATTEMPTS", "LogHook", "ProgressHook", "SweepProgress", "SweepReport",
           "estimated_cost", "open_client", "run_points", "run_sweep"]

_log = logging.getLogger("vibrobox.sweep")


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
        interrupted: True when Ctrl-C (SIGINT) or SIGTERM stopped the call.
        executor: the executor the points ran on (``auto`` resolved), or empty when nothing
            needed to run.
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
    executor: str = ""
    states: dict[str, PointState] = field(default_factory=dict, repr=False)

    @property
    def finished(self) -> int:
        """Points done: skipped (done before) and done by this call."""
        return self.skipped + self.done


ProgressHook = Callable[[SweepProgress], None]
#: Receives one line for each thing the user should know (a damaged point run again, ...).
LogHook = Callable[[str], None]


class _Interrupt:
    """Ctrl-C and SIGTERM as a flag while a sweep runs (see the module docstring)."""

    def __init__(self) -> None:
        self.requested = False

    def __call__(self, signum: int, frame: Any) -> None:
        self.requested = True


_active: list[_Interrupt] = []
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _interrupt_flag() -> Iterator[_Interrupt]:
    """The flag SIGINT and SIGTERM set while the block runs (in the main thread; the same flag
    for nested blocks). Where Python cannot take the signals (another thread) or a signal is
    ignored, the flag is not set by it and the signal behaves as it did."""
    if _active:
        yield _active[-1]
        return
    flag = _Interrupt()
    previous: dict[signal.Signals, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for signum in _STOP_SIGNALS:
            if signal.getsignal(signum) is not signal.SIG_IGN:
                previous[signum] = signal.signal(signum, flag)
    _active.append(flag)
    try:
        yield flag
    finally:
        _active.pop()
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def run_points(points: Sequence[SweepPoint], points_dir: str | Path, *,
               executor: str = "auto", client: Any = None, scheduler: str | None = None,
               workers: int | None = None, progress: ProgressHook | None = None,
               poll_seconds: float = 0.5, log: LogHook | None = None,
               write_points: str = "auto") -> SweepReport:
    """Run the points that are not finished under ``points_dir``; skip the finished ones (those
    whose files verify against their manifest). A damaged point is run again, and ``log`` (or,
    without it, the ``vibrobox.sweep`` logger) is told which and why.

    Args:
        points: the points (ids must be distinct).
        points_dir: where the point directories live (``DIR/points`` for a sweep).
        executor: ``"inline"`` (in this process), ``"processes"`` (a pool of ``workers``
            processes, default one per core), ``"dask"`` (``client``, or one opened with
            :func:`open_client` from ``scheduler`` and ``workers`` and closed at the end), or
            ``"auto"`` (see :func:`vibrobox.sweep.executor.choose`).
        progress: called with a :class:`SweepProgress` whenever something changes, and every
            ``poll_seconds`` while points run.
        log: called with one line for each damaged point found (and for what the user should
            know about where the points are written).
        write_points: ``"worker"`` (each worker writes its point's directory), ``"client"``
            (the Result travels back and this process writes it: dask workers without a
            shared file system) or ``"auto"`` (the workers, unless a dask cluster's workers do
            not see ``points_dir``).

    Returns:
        a :class:`SweepReport`. Failed points do not raise; Ctrl-C and SIGTERM cancel the
        pending points and return with ``interrupted = True``.

    Raises:
        ValueError: an unknown ``executor`` or ``write_points``, or a scheduler or client with
            an executor other than dask.
    """
    say = log or _log.warning
    if write_points not in WRITE_POINTS:
        raise ValueError(f"write_points = {write_points!r}: must be one of "
                         f"{', '.join(WRITE_POINTS)}")
    choose(executor, points=len(points), cost=0.0, scheduler=scheduler, client=client)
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
        costs = {p.id: estimated_cost(p.config) for p in todo}
        state.cost_total = sum(costs.values())
        name = choose(executor, points=len(todo), cost=state.cost_total, scheduler=scheduler,
                      client=client)
        if progress:
            progress(state)
        if not todo:
            return report
        report.executor = name
        with open_executor(name, points_dir=points_dir, client=client, scheduler=scheduler,
                           workers=workers, stop=lambda: interrupt.requested,
                           write_points=write_points, log=log, points=len(todo)) as ex:
            sweep = _Sweep(ex, todo, costs, points_dir, state, report, progress)
            if not interrupt.requested:
                sweep.run(poll_seconds, interrupt)
            if interrupt.requested:
                report.interrupted = True
                ex.stop()
        if report.interrupted:
            given = list(sweep.attempts)  # every point this call gave to a worker
            if ex.stops_workers:
                # A worker ended in the middle of writing a point leaves its temporary
                # directory (the workers are stopped: none is writing now).
                remove_temporaries(points_dir, given)
            # A worker may have finished writing a point after the stop was asked for (or
            # before its outcome was read): it is whole, and it is done.
            for pid in given:
                if report.states[pid].status == "done":
                    continue
                found = point_state(points_dir, pid)
                if found.status == "done":
                    report.states[pid] = found
                    report.done += 1
        report.wall_seconds = time.perf_counter() - wall0
    return report


#: Attempts a point gets before it is recorded as failed.
MAX_ATTEMPTS = 2


class _Sweep:
    """One call's points through an executor: submit, collect outcomes, retry, record."""

    def __init__(self, ex: Executor, todo: Sequence[SweepPoint], costs: dict[str, float],
                 points_dir: Path, state: SweepProgress, report: SweepReport,
                 progress: ProgressHook | None) -> None:
        self.ex, self.points_dir = ex, points_dir
        self.state, self.report, self.progress = state, report, progress
        self.costs = costs
        self.by_id = {p.id: p for p in todo}
        # Longest first, so that one long point does not finish alone at the end.
        self.order = sorted(todo, key=lambda p: -costs[p.id])
        self.host = platform.node()
        self.attempts: dict[str, int] = {}
        ex.on_change = self._show

    def _task(self, point: SweepPoint, attempt: int) -> PointTask:
        self.attempts[point.id] = attempt
        return PointTask(id=point.id, config=point.config.to_dict(),
                         statepoint=point.statepoint, attempt=attempt,
                         # Absolute: a worker's working directory need not be this one's.
                         points_dir=str(self.points_dir.absolute())
                         if self.ex.writes_on_worker else None,
                         client_host=self.host)

    def _show(self) -> None:
        self.state.running = self.ex.running()
        if self.progress:
            self.progress(self.state)

    def run(self, poll_seconds: float, interrupt: _Interrupt) -> None:
        n = len(self.order)
        for rank, point in enumerate(self.order):
            self.ex.submit(self._task(point, 1), priority=n - rank)
        self.state.started = time.perf_counter()
        try:
            while self.ex.busy and not interrupt.requested:
                for outcome in self.ex.wait(poll_seconds):
                    self._record(outcome, interrupt)
                self._show()
        except KeyboardInterrupt:
            # SIGINT as an exception: the flag could not be installed (not the main thread).
            interrupt.requested = True
        finally:
            self.state.running = 0

    def _record(self, outcome: Outcome, interrupt: _Interrupt) -> None:
        point = self.by_id[outcome.id]
        attempt = self.attempts[outcome.id]
        if interrupt.requested and outcome.status != "done":
            # Not finished: stopped, or failed as the stop reached its worker (a SIGTERM sent
            # to the whole job ends the pool's workers); a rerun runs it.
            return
        if outcome.status == "interrupted":
            outcome.status = "error"
            outcome.error = {"type": "Interrupted", "message": "the worker was stopped (a "
                             "signal) before the point's end", "traceback": ""}
        found: PointState | None = None
        if outcome.status == "done":
            if outcome.result is not None:
                info, _ = write_point_files(self.points_dir, point, self._payload(outcome))
                found = PointState("done", "", info, outcome.summary)
            else:
                found = check_written(self.points_dir, point.id, outcome.manifest or {},
                                      outcome.summary)
                if found.status != "done":
                    outcome.status = "error"
                    outcome.error = {"type": "PointNotWritten", "message": found.reason,
                                     "traceback": ""}
        outcome.result = None
        if outcome.status != "done" and attempt < MAX_ATTEMPTS:
            # A point is recorded as failed only when it fails twice: the first failure may be
            # the machine's (a worker lost, memory), not the point's.
            self.ex.submit(self._task(point, attempt + 1), priority=len(self.order) + 1)
            return
        if outcome.status != "done":
            info, _ = write_point_files(self.points_dir, point, self._payload(outcome))
            found = PointState("failed", "", info)
            self.state.failed += 1
            self.report.failed += 1
            err = outcome.error or {}
            self.report.errors[point.id] = f"{err.get('type')}: {err.get('message')}"
        else:
            self.state.done += 1
            self.report.done += 1
        assert found is not None
        self.report.states[point.id] = found
        if outcome.cpu_seconds:
            self.report.cpu_seconds += float(outcome.cpu_seconds)
        self.state.cost_done += self.costs[point.id]

    def _payload(self, outcome: Outcome) -> dict[str, Any]:
        return {"result": outcome.result, "error": outcome.error, "worker": outcome.worker,
                "cpu_seconds": outcome.cpu_seconds, "task_seconds": outcome.task_seconds,
                "attempts": self.attempts[outcome.id], "client_host": self.host}


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, executor: str = "auto",
              client: Any = None, scheduler: str | None = None, workers: int | None = None,
              progress: ProgressHook | None = None, force: bool = False,
              log: LogHook | None = None, write_points: str = "auto",
              points: Sequence[SweepPoint] | None = None) -> tuple[SweepReport, Any]:
    """Run a whole sweep into ``out_dir``: ``sweep.toml`` (the sweep, base inlined),
    ``points/<id>/`` per point, ``results.parquet`` and ``results.csv``.

    ``out_dir`` must be missing or empty, or hold the same sweep (the same base config, and
    every point it holds is a point of ``spec``: a rerun, or a grown grid); see
    :mod:`vibrobox.sweep.outdir`. With ``force``, a directory holding anything else is taken
    over: its ``sweep.toml`` and results tables are replaced, nothing else is removed, and the
    finished points ``spec`` shares with it are not run again.

    ``executor``, ``client``, ``scheduler``, ``workers``, ``write_points``: where the points
    run and who writes them, as for :func:`run_points`. ``points``: ``spec.points()``, when
    the caller has them already (a sweep of 10^4 points holds 10^4 configs).

    Returns:
        the :class:`SweepReport` and the results DataFrame (as :func:`load_sweep` reads it).

    Raises:
        OutputExistsError: ``out_dir`` holds another sweep or other files, and ``force`` is
            false (nothing is written).
        NotADirectoryError: ``out_dir`` is a file.
    """
    say = log or _log.info
    out = Path(out_dir)
    points = spec.points() if points is None else list(points)
    note = check_sweep_dir(out, spec, points, force=force)
    if note:
        say(note)
    with _interrupt_flag():
        write_text(out / SWEEP_FILE, spec.to_toml())
        report = SweepReport(total=len(points))
        try:
            report = run_points(points, out / POINTS, executor=executor, client=client,
                                scheduler=scheduler, workers=workers, progress=progress,
                                log=log, write_points=write_points)
        finally:
            table = collect(points, out / POINTS, report.states)
            write_table(table, out)
    return report, table
