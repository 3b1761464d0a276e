"""What a run measured: the :class:`Result` record and its conversion from the engine's raw
output (numpy arrays and pandas DataFrames)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibrobox.config import Config
from vibrobox.io.writers import write_result

__all__ = ["Result", "RunDirectoryError", "load_run", "profile_frames", "py_scalar",
           "snapshot_dict", "timeseries_frame"]


@dataclass
class Result:
    """What a run measured.

    Attributes:
        config: the configuration that was run.
        summary: the engine's summary (time-averaged observables, each ``X`` with its standard
            error ``X_err`` from block averages; counts; ``simulated_seconds``,
            ``measured_seconds``) plus ``wall_seconds``, ``collisions_per_second``,
            ``events_per_second`` (over the whole run: every session, resumed ones included),
            ``partial``, ``seed`` and ``vibrobox_version``.
        timeseries: one row per sample, warm-up included: ``time``, ``piston_phase``,
            ``piston_z``, ``kinetic_energy``, ``rotational_energy``, ``potential_energy``,
            ``pair_collisions``, ``lid_momentum``, ``piston_momentum``, ``measuring`` (True
            for the samples of the measurement window).
        profiles: time-averaged height profiles: ``z`` (bin centres [m]), ``density`` (number
            per unit area [1/m^2]), ``kinetic_energy`` (per particle [J]).
        profiles_phase: phase-resolved profiles in long form: ``phase``, ``z``, ``density``,
            ``kinetic_energy`` (empty when the run has no phase bins).
        snapshots: the snapshots taken at ``config.resolved.snapshot_times``, each a dict with
            ``x``, ``z``, ``vx``, ``vz``, ``omega`` (numpy arrays) and ``time``, ``piston_z``; in
            3D also ``y`` and ``vy``, and ``omega`` is the angular velocity vector, shape (N, 3).
        counters: the engine's event counters at the end of the run.
        stopped_by: ``"SIGINT"`` or ``"SIGTERM"`` when a signal stopped the run early, else
            None.
        checkpoint: the checkpoint :meth:`Simulation.run` wrote when it returned (with
            ``checkpoint=PATH``), else None.
    """

    config: Config
    summary: dict[str, Any]
    timeseries: pd.DataFrame
    profiles: pd.DataFrame
    profiles_phase: pd.DataFrame
    snapshots: list[dict[str, Any]] = field(default_factory=list)
    counters: dict[str, int] = field(default_factory=dict)
    stopped_by: str | None = None
    checkpoint: Path | None = None

    @property
    def partial(self) -> bool:
        """True when the run stopped before its end time (Ctrl-C, SIGTERM)."""
        return bool(self.summary.get("partial", False))

    def write(self, out_dir: str | Path, *, force: bool = False) -> Path:
        """Write every output file into ``out_dir`` (see
        :func:`vibrobox.io.writers.write_result`)."""
        return write_result(self, out_dir, force=force)


def py_scalar(value: Any) -> Any:
    """numpy scalars to Python numbers, so summaries serialise plainly."""
    if isinstance(value, np.generic):
        return value.item()
    return value


_SNAPSHOT_ARRAYS = ("x", "z", "vx", "vz", "omega")
#: The arrays a 3D snapshot has besides those.
_SNAPSHOT_ARRAYS_3D = ("y", "vy")


def _snapshot_arrays(raw: Mapping[str, Any]) -> tuple[str, ...]:
    """The arrays of a snapshot: a 3D one (with ``y``) also has ``y`` and ``vy``."""
    return _SNAPSHOT_ARRAYS + (_SNAPSHOT_ARRAYS_3D if raw.get("y") is not None else ())


def snapshot_dict(raw: Mapping[str, Any]) -> dict[str, Any]:
    """An engine snapshot as float64 numpy arrays (in 3D ``omega`` of shape (N, 3)) and
    ``time``, ``piston_z``."""
    snap: dict[str, Any] = {k: np.asarray(raw[k], dtype=np.float64)
                            for k in _snapshot_arrays(raw)}
    if "y" in snap:
        snap["omega"] = snap["omega"].reshape(-1, 3)
    snap["time"] = float(raw["time"])
    snap["piston_z"] = float(raw["piston_z"])
    return snap


def timeseries_frame(raw: Mapping[str, Any]) -> pd.DataFrame:
    frame = pd.DataFrame({k: np.asarray(v) for k, v in raw.items()})
    if "measuring" in frame:
        frame["measuring"] = frame["measuring"].astype(bool)
    return frame


def profile_frames(raw: Mapping[str, Any]) -> tuple[pd.DataFrame, pd.DataFrame]:
    z = np.asarray(raw["z"], dtype=np.float64)
    profiles = pd.DataFrame({
        "z": z,
        "density": np.asarray(raw["density"], dtype=np.float64),
        "kinetic_energy": np.asarray(raw["kinetic_energy"], dtype=np.float64),
    })
    phase = np.asarray(raw.get("phase", []), dtype=np.float64).reshape(-1)
    bins = z.size
    density = np.asarray(raw.get("phase_density", []), dtype=np.float64)
    energy = np.asarray(raw.get("phase_kinetic_energy", []), dtype=np.float64)
    if phase.size == 0 or density.size == 0:
        return profiles, pd.DataFrame({c: pd.Series(dtype=np.float64)
                                       for c in ("phase", "z", "density", "kinetic_energy")})
    density = density.reshape(phase.size, bins)
    energy = energy.reshape(phase.size, bins)
    profiles_phase = pd.DataFrame({
        "phase": np.repeat(phase, bins),
        "z": np.tile(z, phase.size),
        "density": density.reshape(-1),
        "kinetic_energy": energy.reshape(-1),
    })
    return profiles, profiles_phase


class RunDirectoryError(ValueError):
    """A run directory cannot be read back: a file is missing or does not parse (the message
    names it), or its files disagree with each other."""


def _float_or_nan(value: Any) -> Any:
    return math.nan if value is None else value


def _read(path: Path, what: str, read: Any) -> Any:
    if not path.is_file():
        raise RunDirectoryError(f"'{path.parent}' is not a complete vibrobox run directory: "
                                f"{path.name} is missing")
    try:
        return read(path)
    except RunDirectoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure to parse is the file's
        raise RunDirectoryError(f"'{path}' does not parse as {what}: {exc}") from None


def load_run(run_dir: str | Path, *, snapshots: bool = True) -> Result:
    """A run directory read back as the :class:`Result` that wrote it.

    The config from ``config.toml``, the summary from ``summary.json`` (its nulls, the values
    that could not be computed, back as NaN), the tables from the Parquet files, the snapshots
    from the VTK files (``x``, ``z``, ``vx``, ``vz``, ``omega``, ``time``, ``piston_z``, NaN in
    a periodic box; bit for bit, in either encoding) and the counters the summary holds
    (``events``, ``collisions`` of each kind, ...; the engine's few others are not written to
    files). ``Result.write`` of what comes back writes the same files again.

    Args:
        snapshots: read the snapshots too (False leaves ``snapshots`` empty, quicker).

    Raises:
        RunDirectoryError: a file is missing or does not parse (naming it), or the snapshots
            are not the ones the config takes.
    """
    from vibrobox.config import Config
    from vibrobox.observables import SUMMARY, counter_names

    d = Path(run_dir)
    if not d.is_dir():
        raise RunDirectoryError(f"'{d}' is not a directory")
    cfg = _read(d / "config.toml", "a vibrobox config", Config.from_toml)

    def summary_json(path: Path) -> dict[str, Any]:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
        return data

    raw = _read(d / "summary.json", "a JSON summary", summary_json)
    floats = {name for name, o in SUMMARY.items() if o.kind in ("mean", "value")}
    summary = {k: (_float_or_nan(v) if k in floats or k.endswith("_err") else v)
               for k, v in raw.items()}
    timeseries = _read(d / "timeseries.parquet", "a Parquet table", pd.read_parquet)
    profiles = _read(d / "profiles.parquet", "a Parquet table", pd.read_parquet)
    profiles_phase = _read(d / "profiles_phase.parquet", "a Parquet table", pd.read_parquet)
    frames: list[dict[str, Any]] = []
    expected = list(cfg.resolved.snapshot_times)
    if snapshots and expected:
        frames = _read_snapshots(d)
        times = [f["time"] for f in frames]
        complete = not summary.get("partial", False)
        if (times != expected) if complete else (times != expected[:len(times)]):
            raise RunDirectoryError(
                f"'{d / 'snapshots.pvd'}' lists {len(times)} snapshots that are not the "
                f"{len(expected)} its config.toml takes")
    counters = {name: int(summary[name]) for name in counter_names()
                if isinstance(summary.get(name), int)}
    return Result(config=cfg, summary=summary, timeseries=timeseries, profiles=profiles,
                  profiles_phase=profiles_phase, snapshots=frames, counters=counters)


def _read_snapshots(d: Path) -> list[dict[str, Any]]:
    from vibrobox.io.vtk import Frames

    index = d / "snapshots.pvd"
    if not index.is_file():
        raise RunDirectoryError(f"'{d}' is not a complete vibrobox run directory: its config "
                                f"takes snapshots and snapshots.pvd is missing")
    try:
        frames = Frames(d)
        out = []
        for f in frames:
            snap: dict[str, Any] = {k: np.asarray(f[k], dtype=np.float64)
                                    for k in _snapshot_arrays(f)}
            snap["time"] = float(f["time"])
            snap["piston_z"] = math.nan if f["piston_z"] is None else float(f["piston_z"])
            out.append(snap)
    except (ValueError, OSError) as exc:
        raise RunDirectoryError(str(exc) if "'" in str(exc) else
                                f"'{index}': cannot read the snapshots: {exc}") from None
    return out
