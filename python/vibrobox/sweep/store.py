"""The points folder: one directory per point, named by its id, like a signac workspace.

Each point's directory is written atomically (a temporary name in ``points/``, renamed into
place when complete), so a directory named by an id is always whole: by the worker that ran the
point (:mod:`vibrobox.sweep.task`), or by the client when the Result travels back or the point
failed. A finished point holds the run's files (:mod:`vibrobox.io.writers`),
``signac_statepoint.json`` and ``point.json`` (status, timings, error); a failed one its config,
its statepoint and the error.

Every point directory ends with ``manifest.json``, written last: the name, size and sha256 of
every other file in it. A point counts as done (or failed) only when its files match its
manifest, the files its status needs are all listed, and its JSON files parse; any other point
directory is *damaged* (a truncated or changed file, a file or the manifest deleted) and is run
again, like a missing one. A directory a worker wrote is checked by the client as it is
reported (:func:`check_written`: its manifest is the one the worker sent, every file it lists
has its size, ``point.json`` says done); the full check with the sha256 of every file is the one
a rerun makes."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from vibrobox._version import __version__
from vibrobox.io.atomic import replace_dir, temp_dir, write_text
from vibrobox.io.writers import OUTPUT_FILES, json_text, observer_files, write_files
from vibrobox.sweep.spec import SweepPoint

__all__ = ["MANIFEST_FILE", "POINTS", "POINT_FILE", "STATEPOINT_FILE", "SWEEP_FILE",
           "PointState", "check_written", "point_state", "point_status", "read_json",
           "remove_temporaries", "verify_point", "write_manifest", "write_point",
           "write_point_files"]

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


def write_manifest(point_dir: str | Path, *, atomic: bool = True) -> dict[str, Any]:
    """Write ``manifest.json`` in ``point_dir`` (atomically, unless ``point_dir`` is a new
    directory to be renamed into place whole): the size and sha256 of every other file under
    it, by relative path. Call it last, once every other file is written."""
    point_dir = Path(point_dir)
    files: dict[str, dict[str, Any]] = {}
    for path in sorted(p for p in point_dir.rglob("*") if p.is_file()):
        name = path.relative_to(point_dir).as_posix()
        if name == MANIFEST_FILE:
            continue
        files[name] = {"size": path.stat().st_size, "sha256": _sha256(path)}
    manifest = {"format": MANIFEST_FORMAT, "files": files}
    if atomic:
        write_text(point_dir / MANIFEST_FILE, json_text(manifest))
    else:
        (point_dir / MANIFEST_FILE).write_text(json_text(manifest), encoding="utf-8")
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
        summary: the point's ``summary.json`` (done points), else None.
    """

    status: str
    reason: str = ""
    info: dict[str, Any] | None = None
    summary: dict[str, Any] | None = None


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
    summary = parsed.get("summary.json")
    if status == "done" and not isinstance(summary, dict):
        return _damaged("summary.json does not hold a table of values")
    return PointState(status, "", info, summary if status == "done" else None)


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
    status (see :func:`write_point_files`)."""
    info, _ = write_point_files(points_dir, point, payload)
    return str(info["status"])


def write_point_files(points_dir: Path, point: SweepPoint, payload: Mapping[str, Any]
                      ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Write a point's directory atomically, its manifest last: the run's files when
    ``payload["result"]`` holds a complete Result, else (an error, a partial Result) its config
    as a failed point. ``payload`` also gives ``error``, ``cpu_seconds``, ``task_seconds``,
    ``worker``, ``attempts`` and ``client_host`` for ``point.json``.

    Returns:
        the ``point.json`` and the ``manifest.json`` written.
    """
    tmp = temp_dir(points_dir / point.id)
    try:
        result = payload.get("result")
        error = payload.get("error")
        if result is not None and result.partial:
            error = {"type": "Interrupted", "message": "the run stopped before its end",
                     "traceback": ""}
        if error is None and result is not None:
            write_files(result, tmp)
            status = "done"
        else:
            (tmp / "config.toml").write_text(point.config.to_toml(), encoding="utf-8")
            status = "failed"
        # Plain writes: the directory is fsynced whole and renamed into place (replace_dir).
        (tmp / STATEPOINT_FILE).write_text(json_text(point.statepoint), encoding="utf-8")
        info = {
            "id": point.id, "status": status, "error": error,
            "cpu_seconds": payload.get("cpu_seconds"),
            "task_seconds": payload.get("task_seconds"), "worker": payload.get("worker"),
            "attempts": payload.get("attempts", 1),
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "vibrobox_version": __version__,
            "client_host": payload.get("client_host") or platform.node(),
        }
        (tmp / POINT_FILE).write_text(json_text(info), encoding="utf-8")
        manifest = write_manifest(tmp, atomic=False)
        replace_dir(tmp, points_dir / point.id)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    # As read back: JSON turns tuples into lists and non-finite numbers into null.
    return json.loads(json_text(info)), manifest


def check_written(points_dir: str | Path, pid: str, manifest: Mapping[str, Any],
                  summary: Mapping[str, Any] | None = None) -> PointState:
    """The state of a point directory a worker reports it wrote with ``manifest``: done when
    the ``manifest.json`` on disk is that one, every file it lists is there with its size, and
    ``point.json`` reads as done; else damaged (or missing: the client does not see the
    directory, e.g. no shared file system), with what is wrong. The sha256 of the files are not
    computed again (a rerun does that)."""
    d = Path(points_dir) / pid
    if not d.is_dir():
        return PointState("missing", f"the worker wrote {d}, which this process does not see "
                                     f"(no shared file system?)")
    on_disk = read_json(d / MANIFEST_FILE)
    if on_disk != json.loads(json_text(dict(manifest))):
        return _damaged(f"{MANIFEST_FILE} is not the one the worker wrote")
    for name, entry in manifest.get("files", {}).items():
        path = d / name
        try:
            size = path.stat().st_size
        except OSError:
            return _damaged(f"{name} is missing")
        if size != entry["size"]:
            return _damaged(f"{name} has {size} bytes, the manifest says {entry['size']}")
    info = read_json(d / POINT_FILE)
    if not isinstance(info, dict) or info.get("status") != "done":
        return _damaged(f"{POINT_FILE} does not say the point is done")
    if summary is None:
        summary = read_json(d / "summary.json")
    if not isinstance(summary, Mapping):
        return _damaged("summary.json does not hold a table of values")
    return PointState("done", "", info, dict(summary))


def remove_temporaries(points_dir: str | Path, pids: Iterable[str]) -> None:
    """Remove the temporary directories (``.ID.tmp-…``) of the points ``pids``: those a worker
    stopped in the middle of writing left behind. Only for workers known to be stopped."""
    wanted = set(pids)
    try:
        entries = list(os.scandir(points_dir))
    except OSError:
        return
    for entry in entries:
        name = entry.name
        if name.startswith(".") and ".tmp-" in name and name[1:].split(".tmp-")[0] in wanted:
            shutil.rmtree(entry.path, ignore_errors=True)
