"""Where sweep points run: a dask.distributed Client to an existing scheduler, or to a
LocalCluster of worker processes started for the sweep.

The LocalCluster's workers are started so that:

- they do not run the user's script again. dask starts worker processes with multiprocessing's
  ``spawn`` (or ``forkserver``) method, and multiprocessing imports the parent's main module in
  each of them to recreate it; a plain script that calls :func:`vibrobox.run_sweep` at its top
  level, without ``if __name__ == "__main__":``, would call it again in every worker, and each
  of those would try to start a cluster of its own ("Nanny failed to start"). While the cluster
  lives, the main module is marked as one that must not be re-imported (the mark
  multiprocessing itself gives the main module of ``python -m pkg``); the workers only run
  vibrobox's tasks, which need nothing from the script. The mark is removed when the cluster
  closes.
- Ctrl-C reaches the sweep, not the workers. A terminal sends SIGINT to every process of the
  foreground job, the workers included, and each would print a traceback as it dies. The
  workers ignore SIGINT: those started with the cluster inherit the ignored signal from the
  cluster's start, and every worker (a restarted one too) sets it once more when it starts (a
  dask preload, :mod:`vibrobox.sweep.worker`). The sweep closes them itself.
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import logging
import os
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["open_client", "quiet_dask"]

#: dask's loggers, silenced while a sweep shuts its cluster down after Ctrl-C.
_DASK_LOGGERS = ("distributed", "tornado", "asyncio", "bokeh")


@contextlib.contextmanager
def _main_not_reimported() -> Iterator[None]:
    """While active, child processes started by multiprocessing (spawn, forkserver) do not
    import ``__main__`` again."""
    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    spec = getattr(main, "__spec__", None)
    name = getattr(spec, "name", None)
    if name is not None and (name == "__main__" or name.endswith(".__main__")):
        yield  # already skipped by multiprocessing (python -m pkg)
        return
    mark = importlib.machinery.ModuleSpec("__main__", None)
    main.__spec__ = mark
    try:
        yield
    finally:
        if getattr(main, "__spec__", None) is mark:
            main.__spec__ = spec


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored (in the main thread only: elsewhere Python cannot set handlers), so that
    the processes started meanwhile inherit the ignored signal."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class quiet_dask:  # noqa: N801 - used like a function
    """While active (after :meth:`activate`), dask's loggers print nothing: for the shutdown a
    sweep starts itself after Ctrl-C, whose messages (workers lost, connections closed, tasks
    cancelled) say nothing the user needs."""

    def __init__(self) -> None:
        self._levels: dict[str, int] | None = None

    def activate(self) -> None:
        if self._levels is None:
            self._levels = {}
            for name in _DASK_LOGGERS:
                log = logging.getLogger(name)
                self._levels[name] = log.level
                log.setLevel(logging.CRITICAL + 1)

    def __enter__(self) -> quiet_dask:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._levels is not None:
            for name, level in self._levels.items():
                logging.getLogger(name).setLevel(level)
            self._levels = None


@contextlib.contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A dask.distributed Client: to the scheduler at ``scheduler`` (an address such as
    ``tcp://host:8786``, or the path of a scheduler file written by ``dask scheduler
    --scheduler-file``), or else to a new LocalCluster of ``workers`` single-threaded worker
    processes (default: one per core), started as the module docstring says. The cluster is
    closed on exit."""
    from distributed import Client, LocalCluster

    if scheduler:
        if Path(scheduler).is_file():
            client = Client(scheduler_file=scheduler)
        else:
            client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with _main_not_reimported():
        with _sigint_ignored():
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR,
                                   preload=["vibrobox.sweep.worker"])
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
