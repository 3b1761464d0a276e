"""Whether a sweep may write into a directory.

A sweep writes ``DIR/sweep.toml``, ``DIR/results.parquet``, ``DIR/results.csv`` and
``DIR/points/``. It may do so when ``DIR`` is missing or empty, or when ``DIR`` holds *the same
sweep*:

- ``DIR/sweep.toml`` reads as a sweep (with this vibrobox),
- its base config, resolved, is the same as this sweep's (the same statepoint: the same
  complete config, whether given as a path, inline, or with other but equal numbers), and
- every point of it is a point of this sweep (point ids are config hashes).

So the same sweep run again, or a sweep that adds points to it (a grid grown by values or by
keys, more zips, a moved ``[set]`` key that leaves the old points as they were), may continue in
``DIR``; a sweep on another base, or one that drops points the directory holds, may not. Anything
else in ``DIR`` (the results of ``vibrobox run``, other files) stops the sweep too, unless it is
forced: then ``sweep.toml`` and the results tables are replaced and nothing else is touched, so
the finished points of the new sweep are kept (and not run again), and so are the old sweep's
other point directories and any other file.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from vibrobox.errors import ConfigError, OutputExistsError
from vibrobox.sweep.identity import statepoint
from vibrobox.sweep.spec import SweepPoint, SweepSpec
from vibrobox.sweep.store import SWEEP_FILE
from vibrobox.sweep.table import RESULTS_CSV, RESULTS_PARQUET

__all__ = ["check_sweep_dir"]

#: What ``vibrobox run`` leaves in its output directory.
_RUN_FILES = ("config.toml", "summary.json", "timeseries.parquet", "checkpoint.vbx")
#: Temporary files of an interrupted atomic write of a sweep's own files.
_OWN_TEMP = re.compile(r"^\.(" + "|".join(re.escape(n) for n in (SWEEP_FILE, RESULTS_PARQUET,
                                                                   RESULTS_CSV)) + r")\.tmp-")

_HINT = ("choose another --out, or pass --force to replace its sweep.toml and results tables "
         "(nothing else is removed: the finished points this sweep shares with it are kept and "
         "not run again)")


def _listing(names: list[str], limit: int = 5) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f", and {len(names) - limit} more" if len(names) > limit else "")


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(value, dict):
        return {prefix: value}
    flat: dict[str, Any] = {}
    for key, sub in value.items():
        flat.update(_flat(sub, f"{prefix}.{key}" if prefix else key))
    return flat


def _base_difference(old: SweepSpec, new: SweepSpec) -> str:
    a, b = _flat(statepoint(old.base)), _flat(statepoint(new.base))
    keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    shown = "; ".join(f"{k} = {a.get(k)!r} there, {b.get(k)!r} here" for k in keys[:3])
    return shown + ("; …" if len(keys) > 3 else "")


def _describe(spec: SweepSpec, point: SweepPoint) -> str:
    keys = spec.swept_keys
    return ", ".join(f"{k} = {point.overrides[k]!r}" for k in keys) or "its only point"


def check_sweep_dir(out_dir: str | Path, spec: SweepSpec, points: list[SweepPoint] | None = None,
                    *, force: bool = False) -> str | None:
    """Check that the sweep ``spec`` may write into ``out_dir`` (rules in the module docstring).

    Returns:
        None for a new or empty directory, or a note on the sweep found in it (e.g. that this
        sweep adds points to it).

    Raises:
        NotADirectoryError: ``out_dir`` exists and is not a directory.
        OutputExistsError: ``out_dir`` holds another sweep or something else, and ``force`` is
            false; the message names the directory and what is in it.
    """
    out = Path(out_dir)
    if not (out.exists() or out.is_symlink()):
        return None
    if not out.is_dir():
        raise NotADirectoryError(f"output path '{out}' exists and is not a directory")
    names = sorted(p.name for p in out.iterdir() if not _OWN_TEMP.match(p.name))
    if not names:
        return None
    points = spec.points() if points is None else points
    if not (out / SWEEP_FILE).is_file():
        if force:
            return f"'{out}' holds no sweep; --force: running this one beside what is there"
        if any(name in names for name in _RUN_FILES):
            raise OutputExistsError(
                f"'{out}' holds the results of `vibrobox run` ({_listing(names)}), not a "
                f"sweep; {_HINT}")
        raise OutputExistsError(
            f"'{out}' is not empty ({_listing(names)}) and holds no sweep (no {SWEEP_FILE}); "
            f"{_HINT}")
    try:
        old = SweepSpec.from_toml(out / SWEEP_FILE)
        old_points = old.points()
    except ConfigError as exc:
        if force:
            return f"'{out}/{SWEEP_FILE}' could not be read; --force: replacing it"
        raise OutputExistsError(
            f"'{out}' holds a sweep file that cannot be read ({exc}); {_HINT}") from None
    what = f"another sweep, '{old.name}' ({len(old_points)} points)"
    if statepoint(old.base) != statepoint(spec.base):
        if force:
            return f"'{out}' held {what}; --force: replacing its sweep.toml and tables"
        raise OutputExistsError(
            f"'{out}' holds {what} on another base config ({_base_difference(old, spec)}); "
            f"{_HINT}")
    ids = {p.id for p in points}
    dropped = [p for p in old_points if p.id not in ids]
    if dropped:
        if force:
            return f"'{out}' held {what}; --force: replacing its sweep.toml and tables"
        raise OutputExistsError(
            f"'{out}' holds {what}: {len(dropped)} of its points are not in this sweep (e.g. "
            f"{_describe(old, dropped[0])}); {_HINT}")
    added = len(points) - len(old_points)
    if added > 0:
        return (f"'{out}' holds sweep '{old.name}' ({len(old_points)} points); this sweep adds "
                f"{added} point{'s' if added != 1 else ''} to it")
    return None

