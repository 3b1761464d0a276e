"""The points folder: one directory per point, named by its id, like a signac workspace.

The client writes each point's directory atomically (a temporary name in ``points/``, renamed
into place when complete), so a directory named by an id is always whole. A finished point holds
the run's files (:mod:`vibrobox.io.writers`), ``signac_statepoint.json`` and ``point.json``
(status, timings, error); a failed one its config, its statepoint and the error."""

from __future__ import annotations

import json
import platform
import shutil
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vibrobox._version import __version__
from vibrobox.io.atomic import replace_dir, temp_dir, write_text
from vibrobox.io.writers import json_text, write_result
from vibrobox.sweep.spec import SweepPoint

__all__ = ["POINTS", "POINT_FILE", "STATEPOINT_FILE", "SWEEP_FILE", "point_status", "read_json",
           "write_point"]

POINTS = "points"
STATEPOINT_FILE = "signac_statepoint.json"
POINT_FILE = "point.json"
SWEEP_FILE = "sweep.toml"


def read_json(path: Path) -> Any:
    """The JSON in ``path``, or None when it cannot be read."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def point_status(points_dir: str | Path, pid: str) -> str:
    """``"done"``, ``"failed"`` or ``"missing"`` for the point ``pid`` under ``points_dir``."""
    d = Path(points_dir) / pid
    info = read_json(d / POINT_FILE)
    if not isinstance(info, dict):
        return "missing"
    if info.get("status") == "done" and (d / "summary.json").is_file():
        return "done"
    if info.get("status") == "failed":
        return "failed"
    return "missing"


def write_point(points_dir: Path, point: SweepPoint, payload: Mapping[str, Any]) -> str:
    """Write a finished task's point directory atomically; returns its status."""
    tmp = temp_dir(points_dir / point.id)
    try:
        result = payload.get("result")
        error = payload.get("error")
        if result is not None and result.partial:
            error = {"type": "Interrupted", "message": "the run stopped before its end",
                     "traceback": ""}
        if error is None and result is not None:
            write_result(result, tmp)
            status = "done"
        else:
            write_text(tmp / "config.toml", point.config.to_toml())
            status = "failed"
        write_text(tmp / STATEPOINT_FILE, json_text(point.statepoint))
        info = {
            "id": point.id, "status": status, "error": error,
            "cpu_seconds": payload.get("cpu_seconds"),
            "task_seconds": payload.get("task_seconds"), "worker": payload.get("worker"),
            "attempts": payload.get("attempts", 1),
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "vibrobox_version": __version__, "client_host": platform.node(),
        }
        write_text(tmp / POINT_FILE, json_text(info))
        replace_dir(tmp, points_dir / point.id)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return status
