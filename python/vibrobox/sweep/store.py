"""The points folder: one directory per point, named by its id, like a signac workspace.

The client writes each point's directory atomically (a temporary name in ``points/``, renamed
into place when complete), so a directory named by an id is always whole. A finished point holds
the run's files (:mod:`vibrobox.io.writers`), ``signac_statepoint.json`` and ``point.json``
(status, timings, error); a failed one its config, its statepoint and the error.

Every point directory ends with ``manifest.json``, written last: the name, size and sha256 of
every other file in it. A point counts as done (or failed) only when its files match its
manifest, the files its status needs are all listed, and its JSON files parse; any other point
directory is *damaged* (a truncated or changed file, a file or the manifest deleted) and is run
again, like a missing one."""

from __future__ import annotations

import hashlib
import json
import platform
import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from vibrobox._version import __version__
from vibrobox.io.atomic import replace_dir, temp_dir, write_text
from vibrobox.io.writers import OUTPUT_FILES, json_text, observer_files, write_result
from vibrobox.sweep.spec import SweepPoint

__all__ = ["MANIFEST_FILE", "POINTS", "POINT_FILE", "STATEPOINT_FILE", "SWEEP_FILE",
           "PointState", "point_state", "point_status", "read_json", "verify_point",
           "write_manifest", "write_point"]

POINTS = "points"
STATEPOINT_FILE = "signac_statepoint.json"
POINT_FILE = "point.json"
SWEEP_FILE = "sweep.toml"
MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = 1

#: The files a point of each status must have (all listed in its manifest).
REQUIRED_FILES: dict[str, tuple[str, ...]] = {
    "done": (*OUTPUT_FILES, STATEPOINT_FILE, POINT_FILE),
    "failed": ("config.toml", STATEPOINT_FILE, POINT_FILE),
}


def read_json(path: Path) -> Any:
    """The JSON in ``path``, or None when it cannot be read."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def write_manifest(point_dir: str | Path) -> dict[str, Any]:
    """Write ``manifest.json`` in ``point_dir`` (atomically): the size and sha256 of every
    other file under it, by relative path. Call it last, once every other file is written."""
    point_dir = Path(point_dir)
    files: dict[str, dict[str, Any]] = {}
    for path in sorted(p for p in point_dir.rglob("*") if p.is_file()):
        name = path.relative_to(point_dir).as_posix()
        if name == MANIFEST_FILE:
            continue
        files[name] = {"size": path.stat().st_size, "sha256": _sha256(path)}
    manifest = {"format": MANIFEST_FORMAT, "files": files}
    write_text(point_dir / MANIFEST_FILE, json_text(manifest))
    return manifest


@dataclass(frozen=True)
class PointState:
    """What a point's directory holds.

    Attributes:
        status: ``"done"``, ``"failed"``, ``"damaged"`` (a directory whose files do not verify)
            or ``"missing"`` (no directory).
        reason: for a damaged point, what is wrong (e.g. ``summary.json has 12 bytes, the
            manifest says 1480``); else empty.
        info: the point's ``point.json`` (done and failed points), else None.
    """

    status: str
    reason: str = ""
    info: dict[str, Any] | None = None


def _damaged(reason: str) -> PointState:
    return PointState("damaged", reason)


def _safe_name(name: str) -> bool:
    p = PurePosixPath(name)
    return bool(name) and not p.is_absolute() and ".." not in p.parts


def verify_point(point_dir: str | Path) -> PointState:
    """Check a point directory against its manifest: every listed file present with its size
    and sha256, the files its status needs all listed, every JSON file parsing.

    Returns:
        the :class:`PointState`: done or failed when everything verifies, else damaged with the
        first problem found.
    """
    d = Path(point_dir)
    if not d.is_dir():
        return _damaged("not a directory")
    manifest_path = d / MANIFEST_FILE
    if not manifest_path.is_file():
        return _damaged(f"no {MANIFEST_FILE} (the point was not written completely)")
    manifest = read_json(manifest_path)
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, dict) or manifest.get("format") != MANIFEST_FORMAT or not all(
            isinstance(v, dict) and isinstance(v.get("size"), int)
            and isinstance(v.get("sha256"), str) and _safe_name(k) for k, v in files.items()):
        return _damaged(f"{MANIFEST_FILE} is not a valid manifest")
    for name, entry in files.items():
        path = d / name
        if not path.is_file():
            return _damaged(f"{name} is missing")
        size = path.stat().st_size
        if size != entry["size"]:
            return _damaged(f"{name} has {size} bytes, the manifest says {entry['size']}")
        if _sha256(path) != entry["sha256"]:
            return _damaged(f"{name} does not match its sha256 in the manifest")
    parsed: dict[str, Any] = {}
    for name in files:
        if name.endswith(".json"):
            value = read_json(d / name)
            if value is None:
                return _damaged(f"{name} is not valid JSON")
            parsed[name] = value
    info = parsed.get(POINT_FILE)
    if not isinstance(info, dict):
        return _damaged(f"{POINT_FILE} is missing from the manifest")
    status = info.get("status")
    if status not in REQUIRED_FILES:
        return _damaged(f"{POINT_FILE} has an unknown status {status!r}")
    required = REQUIRED_FILES[status]
    statepoint = parsed.get(STATEPOINT_FILE)
    if status == "done" and isinstance(statepoint, dict):
        # The tables of the observers its config asked for.
        output = statepoint.get("output")
        required += observer_files(output if isinstance(output, dict) else {})
    for name in required:
        if name not in files:
            return _damaged(f"{name} is missing from the manifest")
    if status == "done" and not isinstance(parsed.get("summary.json"), dict):
        return _damaged("summary.json does not hold a table of values")
    return PointState(status, "", info)


def point_state(points_dir: str | Path, pid: str) -> PointState:
    """The :class:`PointState` of the point ``pid`` under ``points_dir``."""
    d = Path(points_dir) / pid
    if not (d.exists() or d.is_symlink()):
        return PointState("missing")
    return verify_point(d)


def point_status(points_dir: str | Path, pid: str) -> str:
    """``"done"``, ``"failed"``, ``"damaged"`` or ``"missing"`` for the point ``pid`` under
    ``points_dir`` (see :func:`verify_point`)."""
    return point_state(points_dir, pid).status


def write_point(points_dir: Path, point: SweepPoint, payload: Mapping[str, Any]) -> str:
    """Write a finished task's point directory atomically, its manifest last; returns its
    status."""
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
        write_manifest(tmp)
        replace_dir(tmp, points_dir / point.id)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return status
