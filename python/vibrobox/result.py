"""What a run measured: the :class:`Result` record and its conversion from the engine's raw
output (numpy arrays and pandas DataFrames)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibrobox.config import Config
from vibrobox.io.writers import write_result

__all__ = ["Result", "profile_frames", "py_scalar", "snapshot_dict", "timeseries_frame"]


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
            ``x``, ``z``, ``vx``, ``vz``, ``omega`` (numpy arrays) and ``time``, ``piston_z``.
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


def snapshot_dict(raw: Mapping[str, Any]) -> dict[str, Any]:
    snap: dict[str, Any] = {k: np.asarray(raw[k], dtype=np.float64) for k in _SNAPSHOT_ARRAYS}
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

