"""Set-up of the LocalCluster worker processes that :func:`vibrobox.sweep.open_client` starts
(a dask preload module): they ignore SIGINT, so that Ctrl-C in a terminal, which reaches every
process of the job, stops the sweep (which then closes its workers) instead of killing each
worker with a traceback."""

from __future__ import annotations

import signal
import threading
from typing import Any

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:
    """Called by dask in each worker process as it starts."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
