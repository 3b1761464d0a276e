"""What a worker does with one sweep point: build its config, run it, write its directory, and
send back only the point's small state.

:func:`run_task` is the same function in every executor (in the sweep's own process, in a
process pool, on a dask worker). Given a ``points_dir``, the worker writes the point's directory
itself (atomically, :func:`vibrobox.sweep.store.write_point`) and returns its
:class:`Outcome`: status, timings, the ``point.json`` it wrote, the summary (the point's row of
the results table) and the manifest, so that the client can check the directory it did not
write (:func:`vibrobox.sweep.store.check_written`) without reading the run's tables. Without a
``points_dir`` (workers that do not share the client's file system) the Result travels back in
the outcome and the client writes the directory.

A run that raises is not written: the error comes back as data (whatever its class: an
exception that cannot be unpickled would be lost), and the client decides whether the point is
tried again or recorded as failed. A run stopped by a signal (SIGTERM to a worker, the sweep's
own stop request) comes back ``interrupted`` and leaves nothing on disk."""

from __future__ import annotations

import os
import socket
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Outcome", "PointTask", "run_task"]


@dataclass(frozen=True)
class PointTask:
    """One attempt at one point, as sent to a worker (plain data, cheap to pickle).

    Attributes:
        id: the point's id (its directory's name).
        config: the point's resolved config, as :meth:`Config.to_dict` gives it.
        statepoint: the point's statepoint (written as ``signac_statepoint.json``).
        attempt: 1 for the first attempt, 2 for the retry.
        points_dir: where the worker writes the point's directory; None: the Result is sent
            back and the client writes it.
        client_host: the host of the sweep's process (recorded in ``point.json``).
    """

    id: str
    config: dict[str, Any]
    statepoint: dict[str, Any]
    attempt: int = 1
    points_dir: str | None = None
    client_host: str = ""


@dataclass
class Outcome:
    """What comes back from a worker for one :class:`PointTask`.

    Attributes:
        id: the point's id.
        status: ``"done"`` (a directory written, or a Result in ``result``), ``"error"`` (the
            run raised; nothing written) or ``"interrupted"`` (stopped by a signal; nothing
            written).
        error: type, message and traceback of the error.
        worker: ``host:pid`` of the process that ran it.
        cpu_seconds, task_seconds: CPU and wall time of the task on its worker.
        info: the ``point.json`` written (a done point written by the worker).
        summary: the run's summary (done points).
        manifest: the ``manifest.json`` written (a done point written by the worker).
        result: the Result, when the client writes the directory.
    """

    id: str
    status: str
    error: dict[str, str] | None = None
    worker: str = ""
    cpu_seconds: float | None = None
    task_seconds: float | None = None
    info: dict[str, Any] | None = None
    summary: dict[str, Any] | None = None
    manifest: dict[str, Any] | None = None
    result: Any = field(default=None, repr=False)


def _error(exc: BaseException) -> dict[str, str]:
    return {"type": type(exc).__name__, "message": str(exc),
            "traceback": "".join(traceback.format_exception(exc))}


def run_task(task: PointTask, stop: Callable[[], bool] | None = None) -> Outcome:
    """Run one attempt at a point (see the module docstring).

    Args:
        stop: asked between the engine's chunks (about every 0.2 s) whether to stop; for the
            executor that runs points in the sweep's own process, where the sweep owns the
            signal handlers. Elsewhere the run takes SIGTERM itself (in a worker's main thread).
    """
    from vibrobox.config import Config
    from vibrobox.simulation import Simulation
    from vibrobox.sweep.spec import SweepPoint
    from vibrobox.sweep.store import write_point_files

    wall0, cpu0 = time.perf_counter(), time.process_time()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    outcome = Outcome(id=task.id, status="error", worker=worker)
    try:
        config = Config.from_dict(task.config)
        if stop is None:
            result = Simulation(config).run()
        else:
            def check(t: float, end: float, rate: float) -> None:
                if stop():
                    raise KeyboardInterrupt  # the run stops at this chunk boundary

            result = Simulation(config).run(progress=check, handle_signals=False)
        if result.partial:
            outcome.status = "interrupted"
            return outcome
        outcome.summary = dict(result.summary)
        if task.points_dir is None:
            outcome.status, outcome.result = "done", result
            return outcome
        point = SweepPoint(index=0, overrides={}, config=config, statepoint=task.statepoint,
                           id=task.id)
        # point.json records the run's times (as when the client wrote the points).
        payload = {"result": result, "error": None, "worker": worker,
                   "cpu_seconds": time.process_time() - cpu0,
                   "task_seconds": time.perf_counter() - wall0, "attempts": task.attempt,
                   "client_host": task.client_host}
        outcome.info, outcome.manifest = write_point_files(Path(task.points_dir), point,
                                                           payload)
        outcome.status = "done"
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            outcome.status = "interrupted"
            return outcome
        outcome.status, outcome.error, outcome.summary = "error", _error(exc), None
    finally:
        outcome.cpu_seconds = time.process_time() - cpu0
        outcome.task_seconds = time.perf_counter() - wall0
    return outcome
