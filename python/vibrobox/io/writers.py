"""Writing a run's results into an output directory.

Layout of ``DIR``:

- ``config.toml``: the complete resolved config (every default filled in, the seed, the
  vibrobox version): running it again reproduces the run;
- ``summary.json``: the summary (non-finite numbers, e.g. an error bar with one block, as null);
- ``timeseries.parquet``: one row per sample;
- ``profiles.parquet``: time-averaged profiles (``z``, ``density``, ``kinetic_energy``);
- ``profiles_phase.parquet``: phase-resolved profiles, long form (``phase``, ``z``,
  ``density``, ``kinetic_energy``; no rows when the run had no phase bins);
- ``velocities.parquet``: the velocity histograms, long form, with ``output.velocity_histograms``;
- ``fields.parquet``, ``fields_phase.parquet``: the coarse-grained fields, time-averaged and by
  phase, with ``output.fields``;
- ``snapshots.pvd`` and ``snapshots/*.vtp``: the snapshots, when any were asked for (see
  :mod:`vibrobox.io.vtk`).

An existing non-empty directory is never overwritten unless ``force`` is given. Either way the
files are first written into a fresh temporary directory next to ``DIR`` and renamed into place
at the end, so an interrupted or failed write never leaves a half-written ``DIR`` behind, and
with ``force`` the old contents are removed only once the new ones are complete.

Before a long run, :func:`check_output_location` finds out whether ``DIR`` can be written at
all (a path under a file, a read-only file system, no permission); after it,
:func:`write_result_or_fallback` puts the results somewhere else, and says where, if ``DIR``
failed anyway.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import shutil
import tempfile
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vibrobox.errors import OutputExistsError
from vibrobox.io.atomic import replace_dir, temp_dir, write_text
from vibrobox.io.vtk import write_snapshots

if TYPE_CHECKING:
    from vibrobox.result import Result

__all__ = [
    "OUTPUT_FILES",
    "OutputNotWritableError",
    "check_output_dir",
    "check_output_location",
    "fallback_dirs",
    "json_text",
    "jsonable",
    "observer_files",
    "write_files",
    "write_json",
    "write_result",
    "write_result_or_fallback",
    "write_summary",
]

#: Files every run writes (snapshot files come in addition when snapshots were asked for, and
#: those of :func:`observer_files` when their observers were).
OUTPUT_FILES = (
    "config.toml",
    "summary.json",
    "timeseries.parquet",
    "profiles.parquet",
    "profiles_phase.parquet",
)


def observer_files(output: Mapping[str, Any]) -> tuple[str, ...]:
    """The tables a run writes besides :data:`OUTPUT_FILES` for the ``[output]`` table
    ``output`` (a config's, as a dict): ``velocities.parquet`` with ``velocity_histograms``,
    ``fields.parquet`` and ``fields_phase.parquet`` with ``fields``."""
    files: tuple[str, ...] = ()
    if output.get("velocity_histograms"):
        files += ("velocities.parquet",)
    if output.get("fields") is not None:
        files += ("fields.parquet", "fields_phase.parquet")
    return files


def check_output_dir(out_dir: str | Path, *, force: bool = False) -> Path:
    """Check that results may be written to ``out_dir``.

    Raises:
        OutputExistsError: ``out_dir`` exists, is not empty and ``force`` is false.
        NotADirectoryError: ``out_dir`` exists and is not a directory.
    """
    out = Path(out_dir)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise NotADirectoryError(f"output path '{out}' exists and is not a directory")
        if not force and any(out.iterdir()):
            raise OutputExistsError(
                f"output directory '{out}' exists and is not empty; choose another directory "
                f"or pass --force to replace it")
    return out


class OutputNotWritableError(OSError):
    """The output directory cannot be created or written (the message names the path)."""


def check_output_location(out_dir: str | Path, *, force: bool = False,
                          keep: bool = True) -> Path:
    """Check, before running, that the results can be written to ``out_dir``.

    First the rules of :func:`check_output_dir`; then every missing parent directory is
    created and a probe file is written to and removed from the parent, where the results are
    assembled and renamed into place (and from ``out_dir`` itself when it exists: checkpoints
    are written there). With ``keep=False`` (a dry run) the directories created for the probe
    are removed again, so nothing is left behind.

    Raises:
        OutputExistsError: ``out_dir`` exists, is not empty and ``force`` is false.
        NotADirectoryError: ``out_dir`` exists and is not a directory.
        OutputNotWritableError: a parent is a file, or a directory cannot be created or written
            to (read-only file system, permissions); the message names the path.
    """
    out = check_output_dir(out_dir, force=force)
    parent = out.absolute().parent
    created: list[Path] = []
    try:
        missing = [d for d in (parent, *parent.parents) if not d.exists()]
        for d in (parent, *parent.parents):
            if d.exists() or d.is_symlink():
                if not d.is_dir():
                    raise OutputNotWritableError(
                        f"cannot create the output directory '{out}': '{d}' is a file, not a "
                        f"directory")
                break
        for d in reversed(missing):
            try:
                d.mkdir()
            except FileExistsError:
                continue
            except OSError as exc:
                raise OutputNotWritableError(
                    f"cannot create the output directory '{out}': cannot create '{d}': "
                    f"{exc.strerror or exc}") from None
            created.append(d)
        for d in (parent, out) if out.is_dir() else (parent,):
            _probe(d, out)
    finally:
        if not keep:
            for d in reversed(created):
                with contextlib.suppress(OSError):
                    d.rmdir()
    return out


def _probe(directory: Path, out: Path) -> None:
    probe = directory / f".vibrobox-probe-{secrets.token_hex(4)}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        try:
            os.write(fd, b"vibrobox")
            os.fsync(fd)
        finally:
            os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(probe)
        raise OutputNotWritableError(
            f"cannot write the results to '{out}': '{directory}' is not writable: "
            f"{exc.strerror or exc}") from None


def jsonable(value: Any) -> Any:
    """``value`` with numpy arrays and scalars as Python lists and numbers, non-finite floats
    as None (JSON has no NaN)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(value: Any, *, sort_keys: bool = True) -> str:
    """``value`` as indented JSON text (see :func:`jsonable`)."""
    return json.dumps(jsonable(value), indent=2, sort_keys=sort_keys, allow_nan=False) + "\n"


def write_json(path: Path, value: Any, *, sort_keys: bool = True) -> None:
    """``value`` as JSON, atomically (non-finite numbers as null)."""
    write_text(path, json_text(value, sort_keys=sort_keys))


def write_summary(path: Path, summary: Mapping[str, Any]) -> None:
    """``summary`` as JSON, keys sorted, non-finite numbers as null."""
    write_json(path, summary)


def write_files(result: Result, out: Path) -> None:
    """Write the files of ``result`` into ``out``, a new directory that is renamed into place
    once complete (:func:`vibrobox.io.atomic.replace_dir`, which fsyncs every file first): so
    each file is written plainly, not atomically on its own, which would cost two more fsyncs
    a file."""
    cfg = result.config
    (out / "config.toml").write_text(cfg.to_toml(), encoding="utf-8")
    (out / "summary.json").write_text(json_text(result.summary), encoding="utf-8")
    result.timeseries.to_parquet(out / "timeseries.parquet", index=False)
    result.profiles.to_parquet(out / "profiles.parquet", index=False)
    result.profiles_phase.to_parquet(out / "profiles_phase.parquet", index=False)
    if result.velocities is not None:
        result.velocities.to_parquet(out / "velocities.parquet", index=False)
    if result.fields is not None:
        result.fields.to_parquet(out / "fields.parquet", index=False)
    if result.fields_phase is not None:
        result.fields_phase.to_parquet(out / "fields_phase.parquet", index=False)
    if result.final_state is not None:
        from vibrobox.io.state import STATE_FILE, write_state

        write_state(out / STATE_FILE, result.final_state)
    lid = None if cfg.boundary.z == "periodic" else cfg.resolved.height
    r = cfg.resolved
    mixture = bool(r.species)
    write_snapshots(out, result.snapshots,
                    diameter=r.particle_diameters(cfg.system.diameter) if mixture
                    else cfg.system.diameter,
                    width=cfg.system.width, lid_height=lid, fmt=cfg.output.snapshot_format,
                    depth=r.depth, species=r.particle_species() if mixture else None,
                    has_lid=cfg.boundary.z != "piston")


def write_result(result: Result, out_dir: str | Path, *, force: bool = False,
                 carry: Iterable[str | Path] = ()) -> Path:
    """Write all of ``result`` into ``out_dir`` (layout in the module docstring).

    ``carry``: further files (a checkpoint) to put into the new directory under their own
    names; they are linked (or copied) before the swap, so a file inside the ``out_dir`` being
    replaced survives the replacement.

    Raises:
        OutputExistsError: ``out_dir`` exists, is not empty and ``force`` is false.
    """
    out = check_output_dir(out_dir, force=force)
    tmp = temp_dir(out)
    try:
        write_files(result, tmp)
        for extra in carry:
            _carry(Path(extra), tmp)
        _move_into_place(tmp, out, force=force)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _carry(path: Path, into: Path) -> None:
    target = into / path.name
    try:
        os.link(path, target)
    except OSError:
        shutil.copy2(path, target)


def fallback_dirs(out_dir: str | Path) -> list[Path]:
    """Where :func:`write_result_or_fallback` tries to put results that ``out_dir`` refused, in
    order: beside it, in the working directory, in the system's temporary directory; each named
    ``<name>.fallback-<date>-<time>``."""
    out = Path(out_dir)
    name = f"{out.name or 'vibrobox-results'}.fallback-{time.strftime('%Y%m%d-%H%M%S')}"
    places = [out.absolute().parent, Path.cwd(), Path(tempfile.gettempdir())]
    unique: list[Path] = []
    for place in places:
        if place not in unique:
            unique.append(place)
    return [place / name for place in unique]


def write_result_or_fallback(result: Result, out_dir: str | Path, *, force: bool = False,
                             carry: Iterable[str | Path] = ()
                             ) -> tuple[Path, OSError | None]:
    """Write ``result`` into ``out_dir`` as :func:`write_result` does; if that fails (the
    directory was filled, removed or made read-only during the run, the disk is full), write it
    into the first of :func:`fallback_dirs` that works instead. Results are not lost unless
    every place fails.

    Returns:
        ``(where, None)`` when ``out_dir`` worked, ``(fallback, error)`` when it did not.

    Raises:
        OSError: the error of ``out_dir`` when no fallback worked either.
    """
    carried = list(carry)
    try:
        return write_result(result, out_dir, force=force, carry=carried), None
    except OSError as exc:
        error = exc
    for place in fallback_dirs(out_dir):
        candidate = place
        for k in range(2, 100):
            if not (candidate.exists() or candidate.is_symlink()):
                break
            candidate = place.with_name(f"{place.name}-{k}")
        try:
            return write_result(result, candidate, carry=carried), error
        except OSError:
            continue
    raise error


def _move_into_place(tmp: Path, out: Path, *, force: bool) -> None:
    if out.exists() or out.is_symlink():
        # Look again: the directory may have been filled while the run was going.
        check_output_dir(out, force=force)
        if not any(out.iterdir()):
            out.rmdir()
    replace_dir(tmp, out)
