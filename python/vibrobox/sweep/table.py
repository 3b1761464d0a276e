"""The results table of a sweep: one row per point (bookkeeping, parameters, every summary value
with its error, timings) with fixed column types, written as ``results.parquet`` and
``results.csv`` and read back by :func:`load_sweep`."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from vibrobox.config import Config
from vibrobox.io.atomic import make_dirs, write_with
from vibrobox.observables import SUMMARY, count_names, mean_names
from vibrobox.sweep.spec import SweepPoint
from vibrobox.sweep.store import POINTS, PointState, point_state, read_json

__all__ = ["PARAMETER_COLUMNS", "POINT_COLUMNS", "RESULTS_CSV", "RESULTS_PARQUET",
           "SUMMARY_COLUMNS", "TIMING_COLUMNS", "collect", "load_sweep", "parameters",
           "write_table"]

RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"

#: Parameter columns of ``results.parquet``, in order: the resolved config flattened to dotted
#: keys (both keys of each exclusive pair, from the resolved numbers), then derived quantities.
PARAMETER_COLUMNS: tuple[str, ...] = (
    "seed",
    "system.layers", "system.particles", "system.diameter", "system.mass", "system.width",
    "system.gravity",
    "boundary.z", "boundary.lid_gap", "boundary.height",
    "piston.amplitude", "piston.frequency", "piston.waveform",
    "collisions.law", "collisions.r0", "collisions.v0", "collisions.restitution",
    "collisions.tangential_restitution", "collisions.contact_time",
    "collisions.piston.law", "collisions.piston.r0", "collisions.piston.v0",
    "collisions.piston.restitution", "collisions.piston.tangential_restitution",
    "collisions.lid.law", "collisions.lid.r0", "collisions.lid.v0",
    "collisions.lid.restitution", "collisions.lid.tangential_restitution",
    "initial.speed",
    "run.warmup_periods", "run.warmup_seconds", "run.measure_periods", "run.measure_seconds",
    "run.samples_per_period", "run.sample_interval", "run.blocks", "run.watchdog_events",
    "run.watchdog_seconds",
    "output.snapshots", "output.profile_bins",
    # derived
    "rest_height", "area_fraction", "piston_speed", "piston_acceleration", "gamma",
)

#: Summary columns of ``results.parquet``, in order: each time average and its error, then the
#: counts and the other values, as :mod:`vibrobox.observables` lists them (the engine's table
#: and the summary values the facade adds). Keys the summary holds beyond these are appended
#: after them, sorted.
SUMMARY_COLUMNS: tuple[str, ...] = tuple(
    name for base in mean_names() for name in (base, f"{base}_err")
) + tuple(name for name in SUMMARY if name not in mean_names() and name != "seed")

#: The columns of each species of a mixture, ``species.K.KEY``, after the parameter columns.
SPECIES_KEYS: tuple[str, ...] = ("name", "particles", "diameter", "mass")

#: Bookkeeping columns, first in the table.
POINT_COLUMNS: tuple[str, ...] = ("point_id", "status", "error")
#: Timing columns, last in the table: the task's CPU and wall time on its worker, and where.
TIMING_COLUMNS: tuple[str, ...] = ("cpu_seconds", "task_seconds", "worker")


def _get_override(cfg: Config, wall: str, key: str) -> Any:
    value = getattr(getattr(cfg.collisions, wall), key)
    return value if value is not None else getattr(cfg.collisions, key)


def parameters(cfg: Config) -> dict[str, Any]:
    """The parameter columns of a point (see :data:`PARAMETER_COLUMNS`)."""
    r = cfg.resolved
    s, p, c, run = cfg.system, cfg.piston, cfg.collisions, cfg.run
    f = p.frequency if r.has_piston else math.nan
    row: dict[str, Any] = {
        "seed": cfg.seed,
        "system.layers": r.layers, "system.particles": r.particles,
        # A mixture has no one diameter or mass (its species' are in its config).
        "system.diameter": math.nan if r.species else s.diameter,
        "system.mass": math.nan if r.species else s.mass, "system.width": s.width,
        "system.gravity": s.gravity,
        "boundary.z": cfg.boundary.z,
        # The gap as the config gives it (h - h0 would carry rounding noise), else h - h0.
        "boundary.lid_gap": cfg.to_dict()["boundary"].get("lid_gap", r.height - r.rest_height),
        "boundary.height": r.height,
        "piston.amplitude": r.amplitude, "piston.frequency": p.frequency,
        "piston.waveform": p.waveform,
        "collisions.law": c.law, "collisions.r0": c.r0, "collisions.v0": c.v0,
        "collisions.restitution": c.restitution,
        "collisions.tangential_restitution": c.tangential_restitution,
        "collisions.contact_time": c.contact_time,
        "initial.speed": cfg.initial.speed,
        "run.warmup_periods": r.warmup_seconds * f, "run.warmup_seconds": r.warmup_seconds,
        "run.measure_periods": r.measure_seconds * f, "run.measure_seconds": r.measure_seconds,
        "run.samples_per_period": r.phase_bins, "run.sample_interval": r.sample_interval,
        "run.blocks": run.blocks, "run.watchdog_events": run.watchdog_events,
        "run.watchdog_seconds": run.watchdog_seconds,
        "output.snapshots": cfg.output.snapshots, "output.profile_bins": cfg.output.profile_bins,
        "rest_height": r.rest_height, "area_fraction": r.area_fraction,
        # Of the waveform in use: 4 A f and 16 A f^2 (two parabolas), pi A f and (A/2)(2 pi f)^2
        # (sine).
        "piston_speed": r.piston_speed,
        "piston_acceleration": r.piston_acceleration,
        "gamma": (r.piston_acceleration / s.gravity) if s.gravity else math.nan,
    }
    for wall in ("piston", "lid"):
        for key in ("law", "r0", "v0", "restitution", "tangential_restitution"):
            row[f"collisions.{wall}.{key}"] = _get_override(cfg, wall, key)
    return {name: row[name] for name in PARAMETER_COLUMNS}


def collect(points: Iterable[SweepPoint], points_dir: str | Path,
            states: Mapping[str, PointState] | None = None):
    """One row per point (in order) from the point directories: bookkeeping, parameters, summary
    values with their errors, timings. Points not yet run have status ``"missing"``; a point
    whose files do not verify has status ``"damaged"`` (what is wrong in ``error``) and no
    values.

    Args:
        states: the points' states when the caller has just verified them (by id); the others
            are verified here.

    Returns:
        a pandas DataFrame with the columns described in ``docs/sweeps.md``.
    """
    import pandas as pd

    points_dir = Path(points_dir)
    rows = []
    extra: set[str] = set()
    # A mixture's species, flattened (species.0.name, species.0.particles, ...), after the
    # parameters: the keys a sweep over them sets.
    species_columns: dict[str, None] = {}
    for point in points:
        d = points_dir / point.id
        state = (states or {}).get(point.id) or point_state(points_dir, point.id)
        status = state.status
        info = state.info or {}
        err = info.get("error") if status == "failed" else None
        if isinstance(err, dict):
            error = f"{err.get('type')}: {err.get('message')}"
        elif status == "damaged":
            error = f"damaged: {state.reason}"
        else:
            error = ""
        row: dict[str, Any] = {"point_id": point.id, "status": status, "error": error}
        row.update(parameters(point.config))
        for k, sp in enumerate(point.config.resolved.species):
            for key in SPECIES_KEYS:
                row[f"species.{k}.{key}"] = sp[key]
                species_columns[f"species.{k}.{key}"] = None
        summary = None
        if status == "done":
            summary = state.summary if state.summary is not None else \
                read_json(d / "summary.json")
        summary = summary if isinstance(summary, dict) else {}
        for key in SUMMARY_COLUMNS:
            row[key] = summary.get(key)
        for key, value in summary.items():
            if key not in SUMMARY_COLUMNS and key not in row and key != "seed":
                extra.add(key)
                row[key] = value
        for key in TIMING_COLUMNS:
            row[key] = info.get(key)
        rows.append(row)
    columns = (list(POINT_COLUMNS) + list(PARAMETER_COLUMNS) + list(species_columns)
               + list(SUMMARY_COLUMNS) + sorted(extra) + list(TIMING_COLUMNS))
    frame = pd.DataFrame(rows, columns=columns)
    return _typed(frame)


_STRING_COLUMNS = {"point_id", "status", "error", "boundary.z", "piston.waveform",
                   "collisions.law", "collisions.piston.law", "collisions.lid.law",
                   "vibrobox_version", "worker"}
_INT_COLUMNS = {"seed", "system.particles", "run.samples_per_period", "run.blocks",
                "run.watchdog_events", "output.snapshots", "output.profile_bins",
                *count_names()}


def _typed(frame):
    """Fixed dtypes, so that the schema does not depend on which points have finished."""
    import pandas as pd

    for col in frame.columns:
        if col in _STRING_COLUMNS or (col.startswith("species.") and col.endswith(".name")):
            frame[col] = frame[col].astype("string")
        elif col.startswith("species.") and col.endswith(".particles"):
            frame[col] = pd.array(frame[col], dtype="Int64")
        elif col == "partial":
            frame[col] = frame[col].astype("boolean")
        elif col in _INT_COLUMNS:
            frame[col] = pd.array(frame[col], dtype="Int64") if col != "seed" \
                else frame[col].astype("UInt64")
        else:
            frame[col] = pd.to_numeric(frame[col], errors="coerce").astype("float64")
    return frame


def write_table(frame, out_dir: str | Path, stem: str = "results") -> None:
    """Write ``frame`` as ``stem.parquet`` and ``stem.csv`` in ``out_dir`` (each atomically)."""
    out = make_dirs(out_dir)
    write_with(out / f"{stem}.parquet", lambda p: frame.to_parquet(p, index=False))
    write_with(out / f"{stem}.csv", lambda p: frame.to_csv(p, index=False))


def load_sweep(out_dir: str | Path, *, verify: bool = True):
    """The results table of the sweep in ``out_dir`` (``results.parquet``) as a pandas
    DataFrame, one row per point.

    Args:
        verify: check again that every point the table lists as done or failed still verifies
            against its manifest (this reads every file of the sweep); a point that does not is
            reported with status ``"damaged"``, what is wrong in ``error``, and no values.

    Raises:
        FileNotFoundError: ``out_dir`` holds no results table.
    """
    import pandas as pd

    path = Path(out_dir) / RESULTS_PARQUET
    if not path.is_file():
        raise FileNotFoundError(f"no sweep results in '{out_dir}' (expected {path})")
    frame = pd.read_parquet(path)
    if not verify or not {"point_id", "status", "error"} <= set(frame.columns):
        return frame
    points_dir = Path(out_dir) / POINTS
    values = [c for c in frame.columns if c not in POINT_COLUMNS and c not in PARAMETER_COLUMNS]
    for i in range(len(frame)):
        status = frame.at[i, "status"]
        if status not in ("done", "failed"):
            continue
        state = point_state(points_dir, str(frame.at[i, "point_id"]))
        if state.status == status:
            continue
        frame.at[i, "status"] = state.status
        frame.at[i, "error"] = f"damaged: {state.reason}" if state.status == "damaged" else ""
        for col in values:
            frame.at[i, col] = math.nan if frame[col].dtype == "float64" else pd.NA
    return frame
