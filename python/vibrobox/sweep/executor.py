"""Where the points of a sweep run: the executors.

Every executor takes :class:`~vibrobox.sweep.task.PointTask`\\ s and hands back
:class:`~vibrobox.sweep.task.Outcome`\\ s; :func:`vibrobox.sweep.run_points` drives them all
the same way (longest points first, one retry, the table at the end).

- ``inline``: in the sweep's own process, one point after another. Nothing to start, so a
  small sweep (or a test) costs its runs and no more; Ctrl-C and SIGTERM stop the point being
  run at its next chunk of events (about 0.2 s).
- ``processes``: a :class:`concurrent.futures.ProcessPoolExecutor` of one worker process per
  core (``forkserver`` where the platform has it, else ``spawn``), kept for the whole sweep, so
  a point costs its run and the writing of its directory. The pool is given one point per idle
  worker at a time (so the longest-first order and the retries' priority hold, and stopping
  cancels everything not started); each worker says when it starts a point, so the progress
  bar counts as running only the points being run. Workers ignore SIGINT (a terminal sends it
  to every process of the job); to stop, the sweep sets an event that the workers' runs check
  between chunks, then ends the workers.
- ``dask``: a dask.distributed client, to a LocalCluster started for the sweep or to any
  scheduler (:func:`vibrobox.sweep.open_client`); dask is imported only for it.
- ``auto`` (:func:`choose`): ``dask`` when a scheduler or a client is given, else ``inline``
  for a single point or a sweep estimated to cost less than starting a pool, else
  ``processes``.

Workers write their points' directories themselves (:mod:`vibrobox.sweep.task`) and send back
only the small state; the client checks each directory as it is reported. Dask workers that do
not see the client's file system (a cluster without a shared one) send the Result back
instead, and the client writes the directory: ``write_points = "client"``, which ``auto``
chooses when a probe file the client writes is not seen by every worker.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import logging
import multiprocessing
import os
import secrets
import signal
import time
from collections.abc import Callable, Iterator
from concurrent import futures as cf
from pathlib import Path
from typing import Any

from vibrobox.sweep.cluster import _main_not_reimported, _sigint_ignored, open_client, quiet_dask
from vibrobox.sweep.task import Outcome, PointTask, run_task

__all__ = ["EXECUTORS", "INLINE_COST", "WRITE_POINTS", "DaskExecutor", "Executor",
           "InlineExecutor", "ProcessExecutor", "choose", "open_executor"]

#: The executors a sweep can use.
EXECUTORS = ("auto", "inline", "processes", "dask")
#: Who writes a point's directory: the worker that ran it, the client (the Result travels
#: back), or ``auto`` (the worker where it shares the client's file system).
WRITE_POINTS = ("auto", "worker", "client")
#: ``auto`` runs a sweep inline when its estimated cost (the sum of
#: :func:`vibrobox.sweep.estimated_cost`, disks times simulated seconds plus one per point) is
#: below this: about half a second of engine time on one core (the paper's bed runs some 3000
#: to 5000 disk-seconds a second), less than starting a pool of worker processes costs.
INLINE_COST = 2000.0

_log = logging.getLogger("vibrobox.sweep")


def _error_outcome(task: PointTask, exc: BaseException, worker: str = "") -> Outcome:
    import traceback

    return Outcome(id=task.id, status="error", worker=worker, error={
        "type": type(exc).__name__, "message": str(exc),
        "traceback": "".join(traceback.format_exception(exc))})


class Executor:
    """What :func:`vibrobox.sweep.run_points` needs of an executor; points wait here (highest
    priority first) until a worker is free.

    Use as a context manager; :meth:`submit` points, :meth:`wait` for outcomes while
    :attr:`busy`, :meth:`stop` on an interrupt.
    """

    name = ""
    #: Whether the tasks carry the points folder (the workers write the points).
    writes_on_worker = True
    #: Whether, after :meth:`stop`, no worker can still be writing a point (so the temporary
    #: directories of the points that were running may be removed).
    stops_workers = True

    def __init__(self) -> None:
        self._queue: list[tuple[int, int, PointTask]] = []
        self._order = itertools.count()
        #: Called when the number of points running changes inside :meth:`wait`.
        self.on_change: Callable[[], None] | None = None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def submit(self, task: PointTask, priority: int) -> None:
        heapq.heappush(self._queue, (-priority, next(self._order), task))

    def _next(self) -> PointTask | None:
        return heapq.heappop(self._queue)[2] if self._queue else None

    @property
    def busy(self) -> bool:
        """Whether a point is waiting or running."""
        return bool(self._queue) or bool(self.in_flight())

    def in_flight(self) -> list[str]:
        """Ids of the points given to workers and not yet back."""
        return []

    def wait(self, timeout: float) -> list[Outcome]:
        """The outcomes that came back within ``timeout`` seconds (at least one if any point
        is waiting or running, unless the time ran out)."""
        raise NotImplementedError

    def running(self) -> int:
        """How many points are being run now."""
        return 0

    def stop(self) -> None:
        """Cancel every point not finished and stop the workers (after an interrupt)."""
        self._queue.clear()

    def close(self) -> None:
        """Release the workers."""


class InlineExecutor(Executor):
    """Points run in this process, one after another (see the module docstring)."""

    name = "inline"

    def __init__(self, stop: Callable[[], bool] | None = None) -> None:
        super().__init__()
        self._stop = stop
        self._running = 0

    def wait(self, timeout: float) -> list[Outcome]:
        task = self._next()
        if task is None:
            return []
        self._running = 1
        if self.on_change:
            self.on_change()
        try:
            return [run_task(task, stop=self._stop)]
        finally:
            self._running = 0

    def running(self) -> int:
        return self._running


# ----- processes --------------------------------------------------------------------------------

_started: Any = None
_stopping: Any = None


def _pool_init(started: Any, stopping: Any) -> None:
    """Set-up of each pool worker: SIGINT ignored (the sweep stops the workers itself), the
    queue it announces started points on, the event that asks it to stop, the engine and the
    writers imported before the first point."""
    global _started, _stopping
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _started, _stopping = started, stopping
    import vibrobox.io.writers  # noqa: F401
    import vibrobox.simulation  # noqa: F401


def _pool_task(task: PointTask) -> Outcome:
    if _stopping.is_set():
        return Outcome(id=task.id, status="interrupted")
    _started.put((task.id, task.attempt))
    return run_task(task, stop=_stopping.is_set)


def _context() -> Any:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


class ProcessExecutor(Executor):
    """A pool of worker processes kept for the sweep (see the module docstring)."""

    name = "processes"

    def __init__(self, workers: int | None = None,
                 stop: Callable[[], bool] | None = None) -> None:
        super().__init__()
        self.workers = max(1, workers or os.cpu_count() or 1)
        self._stop = stop or (lambda: False)
        self._lost: list[Outcome] = []  # points that could not be handed to a pool
        self._ctx = _context()
        self._started: Any = None
        self._stopping: Any = None
        self._pool: cf.ProcessPoolExecutor | None = None
        self._spawned = 0
        self._futures: dict[cf.Future, PointTask] = {}
        self._running: set[tuple[str, int]] = set()
        self._pool_ran = False  # whether a worker of the current pool has started a point
        self._main = contextlib.ExitStack()

    def __enter__(self) -> ProcessExecutor:
        # The workers must not import the user's script again (see vibrobox.sweep.cluster).
        self._main.enter_context(_main_not_reimported())
        return self

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        self._spawned = 0
        # A queue and an event of its own: a worker killed while it held their lock (the
        # reason a pool is replaced) would leave them locked for the next pool's workers.
        self._started, self._stopping = self._ctx.SimpleQueue(), self._ctx.Event()
        self._pool_ran = False
        return cf.ProcessPoolExecutor(self.workers, mp_context=self._ctx,
                                      initializer=_pool_init,
                                      initargs=(self._started, self._stopping))

    def _feed(self) -> None:
        """Give waiting points to the pool, one per idle worker (none once the sweep is being
        stopped: no new pool is started then)."""
        while self._queue and len(self._futures) < self.workers and not self._stop():
            task = self._next()
            assert task is not None
            if self._pool is None:
                self._pool = self._new_pool()
            try:
                if self._spawned < self.workers:
                    # A submit may start a worker process (and the forkserver); started with
                    # SIGINT ignored, they inherit the ignored signal from the first instant.
                    self._spawned += 1
                    with _sigint_ignored():
                        fut = self._pool.submit(_pool_task, task)
                else:
                    fut = self._pool.submit(_pool_task, task)
            except cf.BrokenExecutor:
                self._replace_pool()
                self.submit(task, priority=1 << 30)
                continue
            except OSError as exc:
                # No worker process could be started (the forkserver gone, no more processes):
                # an attempt.
                self._replace_pool()
                self._lost.append(_error_outcome(task, exc))
                continue
            self._futures[fut] = task

    def _replace_pool(self) -> None:
        self._drain_started()  # the points the old pool started are still told apart
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None

    def in_flight(self) -> list[str]:
        return [t.id for t in self._futures.values()]

    def _drain_started(self) -> None:
        while self._started is not None and not self._started.empty():
            self._running.add(self._started.get())
            self._pool_ran = True

    @property
    def busy(self) -> bool:
        return bool(self._queue) or bool(self._futures) or bool(self._lost)

    def wait(self, timeout: float) -> list[Outcome]:
        self._feed()
        outcomes, self._lost = self._lost, []
        if not self._futures:
            return outcomes
        done, _ = cf.wait(list(self._futures), timeout=timeout,
                          return_when=cf.FIRST_COMPLETED)
        self._drain_started()
        broken = False
        for fut in done:
            task = self._futures.pop(fut)
            key = (task.id, task.attempt)
            ran = key in self._running
            self._running.discard(key)
            try:
                outcomes.append(fut.result())
            except cf.BrokenExecutor as exc:
                broken = True
                if ran or not self._pool_ran:
                    # Its worker died under it (killed, out of memory), or the pool's workers
                    # could not start at all: an attempt.
                    outcomes.append(_error_outcome(task, exc))
                else:
                    # It never started: not its fault; it waits for the next pool.
                    self.submit(task, priority=1 << 30)
            except BaseException as exc:  # noqa: BLE001 - a task that could not be sent
                outcomes.append(_error_outcome(task, exc))
        if broken:
            self._replace_pool()
        self._feed()
        return outcomes

    def running(self) -> int:
        self._drain_started()
        return len(self._running)

    def stop(self) -> None:
        super().stop()
        pool, self._pool = self._pool, None
        if pool is None:
            return
        self._stopping.set()
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        # The runs stop at their next chunk (about 0.2 s) and write nothing; a worker that
        # does not answer within a few seconds is ended.
        deadline = time.monotonic() + 5.0
        # A cancelled future does not wake cf.wait: wait only for those already running.
        running = [f for f in self._futures if not f.cancel()]
        cf.wait(running, timeout=5.0)
        for proc in processes:
            proc.join(timeout=max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5.0)

    def close(self) -> None:
        try:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
        finally:
            self._main.close()


# ----- dask -------------------------------------------------------------------------------------


def _sees(path: str, token: str) -> bool:
    """On a dask worker: whether it reads ``token`` in the file ``path``."""
    try:
        return Path(path).read_text(encoding="utf-8") == token
    except OSError:
        return False


def _dask_task(task: PointTask) -> Outcome:
    return run_task(task)


class DaskExecutor(Executor):
    """Points as dask.distributed tasks (see the module docstring); ``client`` or, without
    one, a client opened with :func:`open_client` (``scheduler``, ``workers``)."""

    name = "dask"

    def __init__(self, client: Any = None, scheduler: str | None = None,
                 workers: int | None = None, *, points_dir: Path | None = None,
                 write_points: str = "auto", log: Callable[[str], None] | None = None) -> None:
        super().__init__()
        self._given = client
        self._scheduler, self._workers = scheduler, workers
        self._points_dir, self._write_points = points_dir, write_points
        self._log = log or _log.info
        self.client: Any = client
        self._stack = contextlib.ExitStack()
        self._quiet = quiet_dask()
        self._futures: dict[Any, PointTask] = {}
        self._local = client is None and not scheduler
        self.stops_workers = self._local

    def __enter__(self) -> DaskExecutor:
        self._stack.enter_context(self._quiet)
        if self.client is None:
            self.client = self._stack.enter_context(open_client(self._scheduler, self._workers))
        self.writes_on_worker = self._decide_writer()
        return self

    def _decide_writer(self) -> bool:
        if self._write_points != "auto":
            return self._write_points == "worker"
        if self._local or self._points_dir is None:
            return True  # the LocalCluster's workers share this machine's file system
        probe = self._points_dir / f".probe-{secrets.token_hex(8)}"
        token = secrets.token_hex(16)
        try:
            probe.write_text(token, encoding="utf-8")
            seen = self.client.run(_sees, str(probe.absolute()), token)
        except Exception:  # noqa: BLE001 - no answer: the safe choice
            seen = {}
        finally:
            with contextlib.suppress(OSError):
                probe.unlink()
        if seen and all(seen.values()):
            return True
        self._log("the dask workers do not all see the sweep's directory (no shared file "
                  "system?): their results travel back to this process, which writes the "
                  "points")
        return False

    def submit(self, task: PointTask, priority: int) -> None:
        suffix = "" if task.attempt == 1 else f"-attempt{task.attempt}"
        fut = self.client.submit(_dask_task, task, key=f"vibrobox-{task.id}{suffix}",
                                 pure=False, priority=priority, retries=0)
        self._futures[fut] = task

    @property
    def busy(self) -> bool:
        return bool(self._futures)

    def in_flight(self) -> list[str]:
        return [t.id for t in self._futures.values()]

    def wait(self, timeout: float) -> list[Outcome]:
        import asyncio

        from distributed import wait

        if not self._futures:
            return []
        try:
            done, _ = wait(list(self._futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except (TimeoutError, asyncio.TimeoutError):
            return []
        outcomes = []
        for fut in done:
            task = self._futures.pop(fut)
            if fut.status == "finished":
                outcomes.append(fut.result())
            else:
                try:
                    exc = fut.exception()
                except BaseException as err:  # noqa: BLE001 - cancelled, lost, ...
                    exc = err
                outcomes.append(_error_outcome(task, exc))
            fut.release()
        return outcomes

    def running(self) -> int:
        keys = {f.key for f in self._futures}
        if not keys:
            return 0
        try:
            processing = self.client.processing()
            threads = self.client.nthreads()
        except Exception:  # noqa: BLE001 - only for the progress display
            return 0
        # A worker's "processing" tasks include those queued behind the ones it runs: it runs
        # at most one per thread. (Asked of the scheduler: a broadcast to every worker would
        # log errors while workers are stopping.)
        return sum(min(sum(1 for key in tasks if key in keys), threads.get(worker, 1))
                   for worker, tasks in processing.items())

    def stop(self) -> None:
        super().stop()
        self._quiet.activate()  # for the cancelling and the closing of the cluster
        with contextlib.suppress(Exception):
            self.client.cancel(list(self._futures))

    def close(self) -> None:
        self._stack.close()


def choose(executor: str, *, points: int, cost: float, scheduler: str | None = None,
           client: Any = None) -> str:
    """The executor ``auto`` stands for (others are returned as they are): ``dask`` with a
    scheduler or a client, ``inline`` for one point or a total estimated cost below
    :data:`INLINE_COST`, else ``processes``.

    Raises:
        ValueError: an unknown executor, or a scheduler or client with one that is not dask.
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor = {executor!r}: must be one of {', '.join(EXECUTORS)}")
    if executor not in ("auto", "dask") and (client is not None or scheduler):
        raise ValueError(f"executor = {executor!r} runs on this machine: a dask scheduler or "
                         f"client needs executor = 'dask' (or 'auto')")
    if executor != "auto":
        return executor
    if client is not None or scheduler:
        return "dask"
    if points <= 1 or cost < INLINE_COST:
        return "inline"
    return "processes"


@contextlib.contextmanager
def open_executor(name: str, *, points_dir: Path, client: Any = None,
                  scheduler: str | None = None, workers: int | None = None,
                  stop: Callable[[], bool] | None = None, write_points: str = "auto",
                  log: Callable[[str], None] | None = None, points: int = 0
                  ) -> Iterator[Executor]:
    """The executor ``name`` (not ``auto``: see :func:`choose`), open for the block.

    Raises:
        ValueError: an unknown executor or ``write_points``, or a scheduler or client given
            to an executor that is not ``dask``.
    """
    if write_points not in WRITE_POINTS:
        raise ValueError(f"write_points = {write_points!r}: must be one of "
                         f"{', '.join(WRITE_POINTS)}")
    choose(name, points=points, cost=0.0, scheduler=scheduler, client=client)
    ex: Executor
    if name == "inline":
        ex = InlineExecutor(stop)
    elif name == "processes":
        ex = ProcessExecutor(min(workers or os.cpu_count() or 1, max(points, 1)), stop)
    elif name == "dask":
        ex = DaskExecutor(client, scheduler, workers, points_dir=points_dir,
                          write_points=write_points, log=log)
    else:
        raise ValueError(f"executor = {name!r}: must be one of {', '.join(EXECUTORS[1:])}")
    if name != "dask" and write_points == "client":
        ex.writes_on_worker = False
    with ex:
        yield ex
