"""What a run measured: the :class:`Result` record and its conversion from the engine's raw
output (numpy arrays and pandas DataFrames)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibrobox.config import Config
from vibrobox.io.writers import write_result

__all__ = ["Result", "RunDirectoryError", "field_frame", "load_run", "profile_frames",
           "profile_range",
           "py_scalar", "snapshot_dict", "timeseries_frame", "velocity_frame"]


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
        profiles: time-averaged height profiles: ``species`` (``"all"``; a mixture adds the
            rows of each species, by name), ``z`` (bin centres [m]), ``density`` (number per
            unit area [1/m^2]; per volume [1/m^3] in 3D), ``kinetic_energy`` (per particle [J]).
        profiles_phase: phase-resolved profiles in long form: ``phase``, ``z``, ``density``,
            ``kinetic_energy`` (empty when the run has no phase bins).
        snapshots: the snapshots taken at ``config.resolved.snapshot_times``, each a dict with
            ``x``, ``z``, ``vx``, ``vz``, ``omega`` (numpy arrays) and ``time``, ``piston_z``; in
            3D also ``y`` and ``vy``, and ``omega`` is the angular velocity vector, shape (N, 3).
        velocities: with ``output.velocity_histograms``, the velocity distributions in long
            form, one row per bin (see :func:`velocity_frame`): ``band`` (-1 for the whole box,
            else the height band from 0 at the bottom), ``z_min``, ``z_max`` [m], ``component``
            (``vx``, ``vy`` in 3D, ``vz``, ``speed``), ``v_lo``, ``v_hi``, ``v`` [m/s],
            ``density`` (probability density [s/m]), ``count``, ``samples``, ``outside``
            (particle-samples in the bin, in the group, outside its bins), ``mean`` [m/s],
            ``variance`` [m^2/s^2], ``kurtosis``; else None.
        fields: with ``output.fields``, the time-averaged coarse-grained fields, one row per
            cell (x fastest): ``x``, ``z`` (cell centre [m]), ``density`` [1/m^2; 1/m^3 in 3D],
            ``vx``, (``vy``), ``vz`` [m/s], ``temperature``, ``temperature_xx``, (``_yy``),
            ``temperature_zz`` [J], each with its ``_err``; else None.
        fields_phase: the same by piston phase, with a ``phase`` column and no errors (no
            rows without phase bins); None without ``output.fields``.
        counters: the engine's event counters at the end of the run.
        stopped_by: ``"SIGINT"`` or ``"SIGTERM"`` when a signal stopped the run early, else
            None.
        checkpoint: the checkpoint :meth:`Simulation.run` wrote when it returned (with
            ``checkpoint=PATH``), else None.
        final_state: every particle's state at the end (a snapshot dict), written as
            ``final_state.parquet``: what ``initial.from`` starts a new run from. None for a
            run directory written before it existed.
    """

    config: Config
    summary: dict[str, Any]
    timeseries: pd.DataFrame
    profiles: pd.DataFrame
    profiles_phase: pd.DataFrame
    snapshots: list[dict[str, Any]] = field(default_factory=list)
    velocities: pd.DataFrame | None = None
    fields: pd.DataFrame | None = None
    fields_phase: pd.DataFrame | None = None
    counters: dict[str, int] = field(default_factory=dict)
    stopped_by: str | None = None
    checkpoint: Path | None = None
    final_state: dict[str, Any] | None = None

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


#: The ``species`` of the profiles' rows over all particles.
ALL_SPECIES = "all"


def profile_frames(raw: Mapping[str, Any], species: Sequence[str] = ()
                   ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The engine's profiles as tables. ``species``: a mixture's species names, whose rows
    follow those of all particles (``species`` = ``"all"``)."""
    z = np.asarray(raw["z"], dtype=np.float64)
    bins = z.size
    names = [ALL_SPECIES]
    densities = [np.asarray(raw["density"], dtype=np.float64)]
    energies = [np.asarray(raw["kinetic_energy"], dtype=np.float64)]
    per_species = np.asarray(raw.get("species_density", []), dtype=np.float64)
    if len(species) > 1 and per_species.size == len(species) * bins:
        names += list(species)
        densities += list(per_species.reshape(len(species), bins))
        energies += list(np.asarray(raw["species_kinetic_energy"],
                                    dtype=np.float64).reshape(len(species), bins))
    profiles = pd.DataFrame({
        "species": np.repeat(names, bins),
        "z": np.tile(z, len(names)),
        "density": np.concatenate(densities),
        "kinetic_energy": np.concatenate(energies),
    })
    phase = np.asarray(raw.get("phase", []), dtype=np.float64).reshape(-1)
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


#: The columns of velocities.parquet, in order, and their dtypes (``component`` holds strings:
#: pandas' default string dtype, ``object`` before pandas 3).
VELOCITY_COLUMNS: dict[str, str] = {
    "band": "int64", "z_min": "float64", "z_max": "float64", "component": "string",
    "v_lo": "float64", "v_hi": "float64", "v": "float64", "density": "float64",
    "count": "int64", "samples": "int64", "outside": "int64", "mean": "float64",
    "variance": "float64", "kurtosis": "float64",
}


def velocity_frame(raw: Mapping[str, Any]) -> pd.DataFrame:
    """The engine's velocity histograms (``Engine.velocities()``) as a DataFrame with the
    columns and dtypes of :data:`VELOCITY_COLUMNS`."""
    return pd.DataFrame({
        name: (pd.Series([str(c) for c in raw[name]]) if dtype == "string"
               else np.asarray(raw[name]).astype(dtype))
        for name, dtype in VELOCITY_COLUMNS.items()
    })


def field_frame(raw: Mapping[str, Any]) -> pd.DataFrame:
    """The engine's coarse-grained fields (``Engine.fields()`` or ``fields_phase()``) as a
    DataFrame of float64 columns, in the engine's order."""
    return pd.DataFrame({name: np.asarray(v, dtype=np.float64) for name, v in raw.items()})


def field_quantities(dimensions: int) -> tuple[str, ...]:
    """The quantities of a cell, in the engine's order (each time-averaged one also has an
    ``_err`` column)."""
    axes = ("x", "y", "z") if dimensions == 3 else ("x", "z")
    return ("density", *(f"v{a}" for a in axes), "temperature",
            *(f"temperature_{a}{a}" for a in axes))


def velocity_components(dimensions: int) -> tuple[str, ...]:
    """The histogrammed variables, in the engine's order: the components (z last), the
    speed."""
    return ("vx", "vy", "vz", "speed") if dimensions == 3 else ("vx", "vz", "speed")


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
    a periodic box; bit for bit, in either encoding), the velocity histograms and the fields
    when the config takes them, and the counters the summary holds (``events``, ``collisions``
    of each kind, ...; the engine's few others are not written to files). ``Result.write`` of
    what comes back writes the same files again.

    Args:
        snapshots: read the snapshots too (False leaves ``snapshots`` empty, quicker).

    Raises:
        RunDirectoryError: a file is missing or does not parse (naming it), or the snapshots,
            velocity histograms or fields are not the ones the config takes (their columns,
            rows, groups and grid; counts that do not add up to their samples).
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
    velocities = fields = fields_phase = None
    if cfg.output.velocity_histograms:
        velocities = _read(d / "velocities.parquet", "a Parquet table", pd.read_parquet)
        _check_velocities(d / "velocities.parquet", velocities, cfg)
    if cfg.output.fields is not None:
        fields = _read(d / "fields.parquet", "a Parquet table", pd.read_parquet)
        fields_phase = _read(d / "fields_phase.parquet", "a Parquet table", pd.read_parquet)
        _check_fields(d, fields, fields_phase, cfg, profile_range(cfg, summary))
    counters = {name: int(summary[name]) for name in counter_names()
                if isinstance(summary.get(name), int)}
    final_state = None
    if (d / "final_state.parquet").is_file():  # absent in directories written before it
        final_state = _read(d / "final_state.parquet", "a vibrobox state file",
                            lambda p: _final_state(p, cfg))
    return Result(config=cfg, summary=summary, timeseries=timeseries, profiles=profiles,
                  profiles_phase=profiles_phase, snapshots=frames, velocities=velocities,
                  fields=fields, fields_phase=fields_phase, counters=counters,
                  final_state=final_state)


def _final_state(path: Path, cfg: Config) -> dict[str, Any]:
    """final_state.parquet as the snapshot dict it was written from (checked: columns, types,
    the config's dimension and number of particles)."""
    from vibrobox.io.state import read_state, state_time

    state: dict[str, Any] = dict(read_state(path, sha256=None, dimensions=cfg.resolved.dimensions))
    if len(state["x"]) != cfg.resolved.particles:
        raise ValueError(f"{len(state['x'])} particles, the config has "
                         f"{cfg.resolved.particles}")
    if cfg.resolved.dimensions == 3:
        state["omega"] = state["omega"].reshape(-1, 3)
    state["time"] = state_time(path)
    return state


def _check_velocities(path: Path, table: pd.DataFrame, cfg: Config) -> None:
    """velocities.parquet is the table its config takes: the columns and dtypes, the groups
    (every band and component, ``velocity_bins`` rows each, bins contiguous), counts that add
    up to the samples and densities that are the counts."""
    def refuse(why: str) -> RunDirectoryError:
        return RunDirectoryError(f"'{path}' is not the velocity histograms its config.toml "
                                 f"takes: {why}")

    columns = {c: "string" if pd.api.types.is_string_dtype(t) else str(t)
               for c, t in table.dtypes.items()}
    if columns != VELOCITY_COLUMNS:
        raise refuse(f"columns {columns}, expected {VELOCITY_COLUMNS}")
    o = cfg.output
    components = velocity_components(cfg.resolved.dimensions)
    bins = o.velocity_bins
    groups = [(b, c) for b in range(-1, o.velocity_bands) for c in components]
    if len(table) != len(groups) * bins:
        raise refuse(f"{len(table)} rows, expected {len(groups)} groups of {bins} bins")
    band = table["band"].to_numpy().reshape(len(groups), bins)
    comp = table["component"].to_numpy().reshape(len(groups), bins)
    for k, (b, c) in enumerate(groups):
        if not ((band[k] == b).all() and (comp[k] == c).all()):
            raise refuse(f"rows {k * bins} to {(k + 1) * bins - 1} are not band {b} {c}")
    count = table["count"].to_numpy().reshape(len(groups), bins)
    samples = table["samples"].to_numpy().reshape(len(groups), bins)
    outside = table["outside"].to_numpy().reshape(len(groups), bins)
    if ((samples != samples[:, :1]).any() or (outside != outside[:, :1]).any()
            or (count < 0).any() or (count.sum(axis=1) + outside[:, 0] != samples[:, 0]).any()):
        raise refuse("the counts in the bins and outside them do not add up to the samples")
    width = (table["v_hi"] - table["v_lo"]).to_numpy()
    with np.errstate(invalid="ignore", divide="ignore"):
        expected = table["count"].to_numpy() / (table["samples"].to_numpy() * width)
    density = table["density"].to_numpy()
    same = np.isclose(density, expected, rtol=1e-12, atol=0.0) | (
        np.isnan(density) & np.isnan(expected))
    if not same.all():
        raise refuse(f"row {int(np.argmin(same))}: the density is not count / (samples x width)")


def profile_range(cfg: Config, summary: Mapping[str, Any]) -> tuple[float, float]:
    """The height range [z_lo, z_hi] of a run's profiles, velocity bands and fields [m]: from
    the bottom of the box (the piston's lowest position, or the floor) to
    ``output.profile_height``, else the lid (the box's top). The open top's default is the
    highest centre of the warm-up, which the engine reports as ``profile_height`` in the
    summary; until the measurement begins (a run stopped in its warm-up) the grid's top,
    ``boundary.height``, stands in, as in the engine."""
    r = cfg.resolved
    z_lo = -r.amplitude if cfg.boundary.z in ("piston-lid", "piston") else 0.0
    top = cfg.output.profile_height
    if top is None and cfg.boundary.z == "piston":
        reported = summary.get("profile_height")
        if isinstance(reported, (int, float)) and math.isfinite(reported):
            top = float(reported)
    return z_lo, r.height if top is None else top


def _check_fields(d: Path, fields: pd.DataFrame, fields_phase: pd.DataFrame,
                  cfg: Config, z_range: tuple[float, float]) -> None:
    """fields.parquet and fields_phase.parquet are the tables their config takes: the
    columns, one row per cell (and phase bin), the cell centres of the config's grid over the
    profiles' range ``z_range``."""
    r = cfg.resolved
    quantities = field_quantities(r.dimensions)
    nx, nz = cfg.output.fields or (0, 0)
    z_lo, z_hi = z_range
    span = z_hi - z_lo
    cell = np.arange(nx * nz)
    x = (cell % nx + 0.5) * (cfg.system.width / nx)
    z = z_lo + (cell // nx + 0.5) * (span / nz)
    for path, table, columns, repeat in (
        (d / "fields.parquet", fields,
         ["x", "z", *(c for q in quantities for c in (q, f"{q}_err"))], 1),
        (d / "fields_phase.parquet", fields_phase, ["phase", "x", "z", *quantities],
         r.phase_bins),
    ):
        def refuse(why: str, path: Path = path) -> RunDirectoryError:
            return RunDirectoryError(f"'{path}' is not the fields its config.toml takes: {why}")

        if list(table.columns) != columns or any(str(t) != "float64" for t in table.dtypes):
            raise refuse(f"columns {list(table.columns)}, expected {columns} (float64)")
        if len(table) != repeat * nx * nz:
            raise refuse(f"{len(table)} rows, expected {repeat} x {nx} x {nz}")
        if repeat and not (np.allclose(table["x"], np.tile(x, repeat), rtol=1e-12, atol=0.0)
                           and np.allclose(table["z"], np.tile(z, repeat), rtol=1e-12,
                                           atol=1e-15)):
            raise refuse(f"its cells are not the {nx} x {nz} grid over the box")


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
