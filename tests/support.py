"""Helpers shared by the test modules."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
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
