"""A run's last state, and where ``initial.from`` reads a starting state.

Every run directory holds ``final_state.parquet``: one row per particle with its position,
velocity and angular velocity at the end of the run (``x``, ``z``, ``vx``, ``vz``, ``omega`` in
2D; ``x``, ``y``, ``z``, ``vx``, ``vy``, ``vz``, ``omega_x``, ``omega_y``, ``omega_z`` in 3D),
float64, bit for bit the engine's, and the simulated time in the file's metadata. A new run
with ``initial.from`` starts from it (or from a checkpoint ``.vbx``, whose state the engine
verifies by its checksum) under its own config: a frequency ramp, a hysteresis loop.

Nothing read here is trusted: the file's columns, types and lengths are checked, its SHA-256 is
compared with ``initial.from_sha256`` when the config gives one (the resolved config of a run
always does), and the engine then verifies every value (finite, inside the box, no overlaps).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vibrobox.errors import ConfigError

__all__ = ["STATE_FILE", "read_state", "state_file", "write_state"]

STATE_FILE = "final_state.parquet"
_KEY = "initial.from"
_META = b"vibrobox_state"


def _columns(dimensions: int) -> tuple[str, ...]:
    if dimensions == 3:
        return ("x", "y", "z", "vx", "vy", "vz", "omega_x", "omega_y", "omega_z")
    return ("x", "z", "vx", "vz", "omega")


def write_state(path: Path, snapshot: Mapping[str, Any]) -> None:
    """Write a snapshot dict (``x``, ``z``, ``vx``, ``vz``, ``omega``; 3D ``y``, ``vy`` and
    ``omega`` of shape (N, 3); ``time``) as ``final_state.parquet`` at ``path``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    three_d = snapshot.get("y") is not None
    arrays = {k: np.asarray(snapshot[k], dtype=np.float64) for k in ("x", "z", "vx", "vz")}
    omega = np.asarray(snapshot["omega"], dtype=np.float64)
    if three_d:
        arrays.update(y=np.asarray(snapshot["y"], np.float64),
                      vy=np.asarray(snapshot["vy"], np.float64))
        arrays.update(omega_x=omega[:, 0], omega_y=omega[:, 1], omega_z=omega[:, 2])
    else:
        arrays["omega"] = omega
    names = _columns(3 if three_d else 2)
    meta = {"time": float(snapshot.get("time", float("nan"))),
            "dimensions": 3 if three_d else 2, "particles": len(arrays["x"])}
    table = pa.table({k: arrays[k] for k in names},
                     metadata={_META: json.dumps(meta).encode()})
    pq.write_table(table, path)


def state_file(source: str | Path) -> Path:
    """The file ``initial.from`` names: a run directory's ``final_state.parquet``, a
    checkpoint (``.vbx``) or a state file itself.

    Raises:
        ConfigError: naming ``initial.from``, when there is no such file.
    """
    path = Path(source).expanduser()
    if path.is_dir():
        found = path / STATE_FILE
        if not found.is_file():
            raise ConfigError(f"{_KEY} = {str(source)!r}: the directory holds no {STATE_FILE} "
                              "(is it a finished vibrobox run?)",
                              [(_KEY, f"no {STATE_FILE} in {source}")])
        return found.absolute()
    if not path.is_file():
        raise ConfigError(f"{_KEY} = {str(source)!r}: no such run directory or file",
                          [(_KEY, f"{source} does not exist")])
    if path.suffix not in (".parquet", ".vbx"):
        raise ConfigError(f"{_KEY} = {str(source)!r}: allowed: a run directory, its "
                          f"{STATE_FILE}, or a checkpoint (.vbx)",
                          [(_KEY, f"{source} is neither a run directory, a state file nor a "
                                  "checkpoint")])
    return path.absolute()


def sha256_of(path: Path) -> str:
    """The SHA-256 of a file's bytes, as hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_state(path: Path, *, sha256: str | None, dimensions: int,
               checkpoint: Callable[[Path], Mapping[str, Any]] | None = None
               ) -> dict[str, np.ndarray]:
    """The starting state in a state file or checkpoint, as the engine's ``from_state`` takes
    it (1-D float arrays; 3D ``omega`` flattened). ``checkpoint`` reads a checkpoint's current
    snapshot (the simulation's own reader, which verifies it); without it a checkpoint is
    refused.

    Raises:
        ConfigError: naming ``initial.from`` (or ``initial.from_sha256``): the file changed
            since its digest was taken, is not a state file, or holds another dimension.
    """
    data = path.read_bytes()
    if sha256 is not None and hashlib.sha256(data).hexdigest() != sha256:
        raise ConfigError(f"initial.from_sha256: {path} is not the file it was "
                          "(its SHA-256 differs); the starting state would not be the one "
                          "recorded", [("initial.from_sha256", f"{path} changed")])
    if path.suffix == ".vbx":
        if checkpoint is None:
            raise ConfigError(f"{_KEY}: {path} is a checkpoint, not a state file",
                              [(_KEY, f"{path}: not a state file")])
        return _from_checkpoint(checkpoint, path, dimensions)
    return _from_parquet(path, dimensions)


def state_time(path: Path) -> float:
    """The simulated time a state file was written at (NaN if it does not say)."""
    import pyarrow.parquet as pq

    meta = (pq.read_schema(path).metadata or {}).get(_META, b"{}")
    return float(json.loads(meta or b"{}").get("time", float("nan")))


def _from_checkpoint(read: Callable[[Path], Mapping[str, Any]], path: Path,
                     dimensions: int) -> dict[str, np.ndarray]:
    from vibrobox.errors import EngineError

    try:
        snap = read(path)
    except EngineError as exc:  # CheckpointError among them: damaged, another version
        raise ConfigError(f"{_KEY}: the checkpoint {path} cannot start a run: {exc}",
                          [(_KEY, str(exc))]) from exc
    three_d = snap.get("y") is not None
    if (3 if three_d else 2) != dimensions:
        raise _wrong_dimension(path, 3 if three_d else 2, dimensions)
    out = {k: np.asarray(snap[k], np.float64).ravel()
           for k in ("x", "z", "vx", "vz", "omega", *(("y", "vy") if three_d else ()))}
    return out


def _from_parquet(path: Path, dimensions: int) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises several kinds for a file that is not Parquet
        raise ConfigError(f"{_KEY}: {path} is not a Parquet file: {exc}",
                          [(_KEY, f"{path} does not parse")]) from exc
    meta = json.loads((table.schema.metadata or {}).get(_META, b"{}") or b"{}")
    found = 3 if "y" in table.column_names else 2
    if found != dimensions or meta.get("dimensions", found) != found:
        raise _wrong_dimension(path, found, dimensions)
    names = _columns(found)
    if sorted(table.column_names) != sorted(names):
        raise ConfigError(f"{_KEY}: {path} has columns {table.column_names}; a {found}D "
                          f"state has {list(names)}", [(_KEY, f"{path}: wrong columns")])
    cols = {}
    for name in names:
        column = table.column(name)
        if column.type != "double" or column.null_count:
            raise ConfigError(f"{_KEY}: column {name} of {path} is not float64 without nulls",
                              [(_KEY, f"{path}: column {name}")])
        cols[name] = column.to_numpy().astype(np.float64, copy=False)
    out = {k: cols[k] for k in ("x", "z", "vx", "vz")}
    if found == 3:
        out.update(y=cols["y"], vy=cols["vy"])
        out["omega"] = np.column_stack([cols["omega_x"], cols["omega_y"],
                                        cols["omega_z"]]).ravel()
    else:
        out["omega"] = cols["omega"]
    return out


def _wrong_dimension(path: Path, found: int, wanted: int) -> ConfigError:
    return ConfigError(f"{_KEY}: {path} holds a {found}D state; this config is "
                       f"{wanted}D (system.dimensions)",
                       [(_KEY, f"a {found}D state for a {wanted}D config")])
