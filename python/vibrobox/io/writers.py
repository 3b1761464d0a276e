"""Writing a run's results into an output directory.

Layout of ``DIR``:

- ``config.toml``: the complete resolved config (every default filled in, the seed, the
  vibrobox version): running it again reproduces the run;
- ``summary.json``: the summary (non-finite numbers, e.g. an error bar with one block, as null);
- ``timeseries.parquet``: one row per sample;
- ``profiles.parquet``: time-averaged profiles (``z``, ``density``, ``kinetic_energy``);
- ``profiles_phase.parquet``: phase-resolved profiles, long form (``phase``, ``z``,
  ``density``, ``kinetic_energy``; no rows when the run had no phase bins);
- ``snapshots.pvd`` and ``snapshots/*.vtp``: the snapshots, when any were asked for (see
  :mod:`vibrobox.io.vtk`).

An existing non-empty directory is never overwritten unless ``force`` is given. Either way the
files are first written into a fresh temporary directory next to ``DIR`` and renamed into place
at the end, so an interrupted or failed write never leaves a half-written ``DIR`` behind, and
with ``force`` the old contents are removed only once the new ones are complete.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Mapping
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
    "check_output_dir",
    "json_text",
    "jsonable",
    "write_json",
    "write_result",
    "write_summary",
]

#: Files every run writes (snapshot files come in addition when snapshots were asked for).
OUTPUT_FILES = (
    "config.toml",
    "summary.json",
    "timeseries.parquet",
    "profiles.parquet",
    "profiles_phase.parquet",
)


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


def _write_files(result: Result, out: Path) -> None:
    cfg = result.config
    write_text(out / "config.toml", cfg.to_toml())
    write_summary(out / "summary.json", result.summary)
    result.timeseries.to_parquet(out / "timeseries.parquet", index=False)
    result.profiles.to_parquet(out / "profiles.parquet", index=False)
    result.profiles_phase.to_parquet(out / "profiles_phase.parquet", index=False)
    lid = None if cfg.boundary.z == "periodic" else cfg.resolved.height
    write_snapshots(out, result.snapshots, diameter=cfg.system.diameter,
                    width=cfg.system.width, lid_height=lid, fmt=cfg.output.snapshot_format)


def write_result(result: Result, out_dir: str | Path, *, force: bool = False) -> Path:
    """Write all of ``result`` into ``out_dir`` (layout in the module docstring).

    Raises:
        OutputExistsError: ``out_dir`` exists, is not empty and ``force`` is false.
    """
    out = check_output_dir(out_dir, force=force)
    tmp = temp_dir(out)
    try:
        _write_files(result, tmp)
        _move_into_place(tmp, out, force=force)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _move_into_place(tmp: Path, out: Path, *, force: bool) -> None:
    if out.exists() or out.is_symlink():
        # Look again: the directory may have been filled while the run was going.
        check_output_dir(out, force=force)
        if not any(out.iterdir()):
            out.rmdir()
    replace_dir(tmp, out)
