"""Helpers shared by the test modules."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _have_core() -> bool:
    try:
        return importlib.util.find_spec("vibrobox._core") is not None
    except ImportError:
        return False


HAVE_CORE = _have_core()

requires_core = pytest.mark.skipif(
    not HAVE_CORE, reason="the compiled engine vibrobox._core is not built")


def run_cli(*args: str, cwd: Path | None = None,
            timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``python -m vibrobox ARGS`` in a subprocess, capturing its output."""
    return subprocess.run([sys.executable, "-m", "vibrobox", *args], capture_output=True,
                          text=True, cwd=cwd, env=cli_env(), timeout=timeout)


def cli_env() -> dict[str, str]:
    """The environment for a ``python -m vibrobox`` subprocess: finds this checkout's package
    and gives rich a wide terminal, so messages are not wrapped."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT / "python"), env.get("PYTHONPATH", "")) if p)
    env.setdefault("COLUMNS", "200")
    return env


def free_port() -> int:
    """A TCP port on loopback that nothing listens on (now)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def dask_cluster(logs: Path, workers: int = 2) -> Iterator[str]:
    """A real ``dask scheduler`` and ``dask worker --nworkers WORKERS`` on loopback, as
    processes of their own (logs in ``logs``); yields the scheduler's address, and stops them
    on exit."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    env = cli_env()
    logs.mkdir(parents=True, exist_ok=True)
    procs = []
    with open(logs / "scheduler.log", "w") as scheduler_log, \
            open(logs / "worker.log", "w") as worker_log:
        try:
            procs.append(subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                 "--no-dashboard"], env=env, stdout=scheduler_log, stderr=subprocess.STDOUT))
            deadline = time.monotonic() + 60
            while True:
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=1).close()
                    break
                except OSError:
                    assert time.monotonic() < deadline, (logs / "scheduler.log").read_text()
                    time.sleep(0.2)
            procs.append(subprocess.Popen(
                [dask, "worker", address, "--nworkers", str(workers), "--nthreads", "1",
                 "--no-dashboard", "--host", "127.0.0.1"],
                env=env, stdout=worker_log, stderr=subprocess.STDOUT))
            with Client(address, timeout=120) as client:
                client.wait_for_workers(workers, timeout=120)
            yield address
        finally:
            for p in reversed(procs):
                p.terminate()
            for p in reversed(procs):
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
