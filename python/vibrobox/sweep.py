"""Parameter sweeps: a grid of configs run on dask.distributed, one directory per point.

How it works:

- A sweep file (TOML, see ``docs/sweeps.md``) names a base config (a path or an inline table),
  fixed overrides (``[set]``), a cartesian product (``[grid]``) and zipped lists (``[[zip]]``)
  over dotted config keys. :meth:`SweepSpec.points` expands it into validated configs.
- A point is identified by its *statepoint*: the complete resolved config as a nested dict
  (every default filled in, ``vibrobox_version`` left out). Its id is the md5 of the statepoint's
  JSON with sorted keys (the rule signac uses for its job ids), so ``points/`` is laid out like a
  signac workspace, and two sweeps that contain the same config share its directory.
- :func:`run_points` submits the points that are not finished to a dask cluster (a
  LocalCluster of one worker process per core by default, or an existing scheduler). Workers
  only compute: each task builds the config, runs it, and sends the :class:`Result` back. The
  client writes each point's directory atomically (a temporary name in ``points/``, renamed into
  place when complete), so the workers need no shared file system and a directory named by an id
  is always whole.
- A point that raises (or whose worker dies) gets a directory with its config, its statepoint and
  ``point.json`` holding the error; the sweep goes on. A rerun skips finished points and runs the
  failed and missing ones again.
- :func:`collect` turns the point directories into one table (one row per point: parameters,
  every summary value with its error, timings), written as ``results.parquet`` and
  ``results.csv``; :func:`load_sweep` reads it back.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import itertools
import json
import math
import os
import platform
import shutil
import socket
import tempfile
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from vibrobox._compat import tomllib
from vibrobox._version import __version__
from vibrobox.config import Config
from vibrobox.errors import ConfigError

__all__ = [
    "PARAMETER_COLUMNS",
    "SUMMARY_COLUMNS",
    "SweepPoint",
    "SweepProgress",
    "SweepReport",
    "SweepSpec",
    "collect",
    "load_sweep",
    "open_client",
    "parameters",
    "point_id",
    "point_status",
    "run_points",
    "run_sweep",
    "statepoint",
    "write_table",
]

SWEEP_VERSION = 1
POINTS = "points"
STATEPOINT_FILE = "signac_statepoint.json"
POINT_FILE = "point.json"
RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
SWEEP_FILE = "sweep.toml"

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

#: Summary columns of ``results.parquet``, in order (the engine's summary, see docs/config.md).
#: Keys the engine adds later are appended after these, sorted.
SUMMARY_COLUMNS: tuple[str, ...] = tuple(
    name
    for base in (
        "lid_pressure", "lid_collision_rate", "lid_impulse",
        "piston_pressure", "piston_collision_rate", "piston_impulse",
        "pair_collision_rate", "temperature", "rotational_temperature",
        "power_injected", "power_dissipated", "virial_pressure",
    )
    for name in (base, f"{base}_err")
) + (
    "particles", "collisions", "pair_collisions", "lid_collisions", "piston_collisions",
    "tc_elastic_collisions", "cell_crossings", "stale_events", "events",
    "simulated_seconds", "measured_seconds", "wall_seconds", "collisions_per_second",
    "events_per_second", "partial", "vibrobox_version",
)

#: Bookkeeping columns, first in the table.
POINT_COLUMNS: tuple[str, ...] = ("point_id", "status", "error")
#: Timing columns, last in the table: the task's CPU and wall time on its worker, and where.
TIMING_COLUMNS: tuple[str, ...] = ("cpu_seconds", "task_seconds", "worker")

_TOP_KEYS = {"version", "name", "base", "set", "grid", "zip", "description"}


# ----- the sweep file -------------------------------------------------------------------------


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"system": {"layers": [1, 2]}}`` and ``{"system.layers": [1, 2]}`` alike become
    ``{"system.layers": [1, 2]}``."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, dotted + "."))
        else:
            flat[dotted] = value
    return flat


def _sweep_error(source: str, message: str) -> ConfigError:
    text = f"{source}: {message}"
    return ConfigError(text, [("", text)])


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep.

    Attributes:
        index: position in the sweep (file order: the grid's first key varies slowest).
        overrides: the dotted keys this point sets on the base config (``[set]``, grid, zips).
        config: the validated config.
        statepoint: the resolved config as a nested dict (what identifies the point).
        id: md5 of the statepoint's sorted-key JSON; the name of the point's directory.
    """

    index: int
    overrides: dict[str, Any]
    config: Config
    statepoint: dict[str, Any]
    id: str


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: a base config and the overrides that make its points.

    Build one with :meth:`from_toml` or :meth:`from_dict`, or directly (the reproduction builds
    its sweeps in code). ``grid`` is a cartesian product over its keys, in order; each mapping in
    ``zips`` holds lists of one length stepped together, and multiplies the grid.
    """

    name: str
    base: Config
    fixed: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    zips: tuple[dict[str, list[Any]], ...] = ()
    description: str = ""

    @classmethod
    def from_toml(cls, path: str | Path) -> SweepSpec:
        """Read a sweep file; a relative ``base`` path is taken from the file's folder."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"cannot read sweep file '{path}': {exc.strerror or exc}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise _sweep_error(str(path), f"not valid TOML: {exc}") from None
        data.setdefault("name", path.stem)
        return cls.from_dict(data, base_dir=path.parent, source=str(path))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, base_dir: str | Path = ".",
                  source: str = "<sweep>") -> SweepSpec:
        """Validate a sweep given as a nested mapping shaped like the file.

        Raises:
            ConfigError: an unknown key, a grid value that is not a non-empty list, zipped lists
                of different lengths, a key given twice, or an invalid base config.
        """
        unknown = sorted(set(data) - _TOP_KEYS)
        if unknown:
            raise _sweep_error(source, f"unknown key(s) {', '.join(unknown)} "
                                       f"(allowed: {', '.join(sorted(_TOP_KEYS))})")
        version = data.get("version", SWEEP_VERSION)
        if version != SWEEP_VERSION:
            raise _sweep_error(source, f"version = {version!r}: must be {SWEEP_VERSION}")
        base_value = data.get("base")
        if base_value is None:
            base = Config.default()
        elif isinstance(base_value, str):
            base_path = Path(base_value)
            if not base_path.is_absolute():
                base_path = Path(base_dir) / base_path
            base = Config.from_toml(base_path)
        elif isinstance(base_value, Mapping):
            try:
                base = Config.from_dict(base_value)
            except ConfigError as exc:
                raise _sweep_error(source, f"[base]: {exc}") from None
        else:
            raise _sweep_error(source, "base must be a path to a config file or an inline table")

        def table(key: str) -> dict[str, Any]:
            value = data.get(key, {})
            if not isinstance(value, Mapping):
                raise _sweep_error(source, f"[{key}] must be a table of dotted config keys")
            return _flatten(value)

        fixed = table("set")
        grid = table("grid")
        zips_value = data.get("zip", [])
        if isinstance(zips_value, Mapping):
            zips_value = [zips_value]
        if not isinstance(zips_value, list):
            raise _sweep_error(source, "[[zip]] must be an array of tables")
        zips = []
        for z in zips_value:
            if not isinstance(z, Mapping):
                raise _sweep_error(source, "[[zip]] must be an array of tables")
            zips.append(_flatten(z))
        name = str(data.get("name", "sweep"))
        spec = cls(name=name, base=base, fixed=fixed, grid=grid, zips=tuple(zips),
                   description=str(data.get("description", "")))
        spec.check(source)
        return spec

    def check(self, source: str = "<sweep>") -> None:
        """Check the shape of the sweep (lists, lengths, no key given twice)."""
        seen: dict[str, str] = {}
        for key in self.fixed:
            seen[key] = "[set]"
        for key, values in self.grid.items():
            if key in seen:
                raise _sweep_error(source, f"'{key}' is given in both {seen[key]} and [grid]")
            if not isinstance(values, list) or not values:
                raise _sweep_error(source, f"[grid] '{key}' must be a non-empty list")
            seen[key] = "[grid]"
        for k, group in enumerate(self.zips):
            lengths = set()
            for key, values in group.items():
                if key in seen:
                    raise _sweep_error(source, f"'{key}' is given in both {seen[key]} and "
                                               f"[[zip]] #{k + 1}")
                if not isinstance(values, list) or not values:
                    raise _sweep_error(source, f"[[zip]] #{k + 1} '{key}' must be a non-empty "
                                               f"list")
                lengths.add(len(values))
                seen[key] = f"[[zip]] #{k + 1}"
            if len(lengths) > 1:
                raise _sweep_error(source, f"[[zip]] #{k + 1}: the lists have different "
                                           f"lengths {sorted(lengths)}")

    @property
    def swept_keys(self) -> list[str]:
        """The keys that vary over the sweep, in order."""
        return list(self.grid) + [key for group in self.zips for key in group]

    def overrides(self) -> list[dict[str, Any]]:
        """The overrides of every point, in order."""
        axes: list[list[dict[str, Any]]] = [
            [{key: value} for value in values] for key, values in self.grid.items()
        ]
        for group in self.zips:
            keys = list(group)
            length = len(group[keys[0]])
            axes.append([{key: group[key][i] for key in keys} for i in range(length)])
        result = []
        for combo in itertools.product(*axes):
            point = dict(self.fixed)
            for part in combo:
                point.update(part)
            result.append(point)
        return result

    def points(self) -> list[SweepPoint]:
        """Every point, validated. Points with the same statepoint appear once (the first).

        Raises:
            ConfigError: a point's config is invalid (the message names the point's overrides).
        """
        points: list[SweepPoint] = []
        seen: set[str] = set()
        for overrides in self.overrides():
            try:
                cfg = self.base.with_overrides(overrides)
            except ConfigError as exc:
                where = ", ".join(f"{k} = {v!r}" for k, v in overrides.items())
                raise ConfigError(f"sweep '{self.name}', point ({where}): {exc}",
                                  exc.problems) from None
            sp = statepoint(cfg)
            pid = point_id(sp)
            if pid in seen:
                continue
            seen.add(pid)
            points.append(SweepPoint(index=len(points), overrides=overrides, config=cfg,
                                     statepoint=sp, id=pid))
        return points

    def to_dict(self) -> dict[str, Any]:
        """The sweep as a nested mapping, the base config inlined as the keys it was given."""
        data: dict[str, Any] = {"version": SWEEP_VERSION, "name": self.name}
        if self.description:
            data["description"] = self.description
        data["base"] = self.base.input_dict()
        if self.fixed:
            data["set"] = dict(self.fixed)
        if self.grid:
            data["grid"] = {k: list(v) for k, v in self.grid.items()}
        if self.zips:
            data["zip"] = [{k: list(v) for k, v in z.items()} for z in self.zips]
        return data

    def to_toml(self) -> str:
        """The sweep as a sweep file that ``vibrobox sweep`` runs (base inlined)."""
        return tomli_w.dumps(self.to_dict())


# ----- identity of a point --------------------------------------------------------------------


def statepoint(cfg: Config) -> dict[str, Any]:
    """The parameters that identify a run: the complete resolved config without
    ``vibrobox_version``."""
    sp = cfg.to_dict()
    sp.pop("vibrobox_version", None)
    return sp


def point_id(sp: Mapping[str, Any]) -> str:
    """md5 of the statepoint's JSON with sorted keys (32 hex digits)."""
    blob = json.dumps(sp, sort_keys=True)
    return hashlib.md5(blob.encode()).hexdigest()


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def point_status(points_dir: str | Path, pid: str) -> str:
    """``"done"``, ``"failed"`` or ``"missing"`` for the point ``pid`` under ``points_dir``."""
    d = Path(points_dir) / pid
    info = _read_json(d / POINT_FILE)
    if not isinstance(info, dict):
        return "missing"
    if info.get("status") == "done" and (d / "summary.json").is_file():
        return "done"
    if info.get("status") == "failed":
        return "failed"
    return "missing"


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
        "system.diameter": s.diameter, "system.mass": s.mass, "system.width": s.width,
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
        "piston_speed": 4 * r.amplitude * p.frequency,
        "piston_acceleration": 16 * r.amplitude * p.frequency**2,
        "gamma": (16 * r.amplitude * p.frequency**2 / s.gravity) if s.gravity else math.nan,
    }
    for wall in ("piston", "lid"):
        for key in ("law", "r0", "v0", "restitution", "tangential_restitution"):
            row[f"collisions.{wall}.{key}"] = _get_override(cfg, wall, key)
    return {name: row[name] for name in PARAMETER_COLUMNS}


# ----- running ----------------------------------------------------------------------------------


def _run_point(config: dict[str, Any]) -> dict[str, Any]:
    """The task a worker runs: build the config, run it, send back the Result (or the error).

    Errors are caught here and returned as data so that they reach the client whatever their
    class (an exception that cannot be unpickled would be lost).
    """
    from vibrobox.simulation import Simulation

    wall0, cpu0 = time.perf_counter(), time.process_time()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        result = Simulation(Config.from_dict(config)).run()
        error = None
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            raise
        result = None
        error = {"type": type(exc).__name__, "message": str(exc),
                 "traceback": traceback.format_exc()}
    return {"result": result, "error": error, "worker": worker,
            "cpu_seconds": time.process_time() - cpu0,
            "task_seconds": time.perf_counter() - wall0}


def estimated_cost(cfg: Config) -> float:
    """A rough relative cost of a run: disks times simulated seconds (for ordering the points
    longest first, and for the time left)."""
    r = cfg.resolved
    return r.particles * (r.warmup_seconds + r.measure_seconds) + 1.0


@dataclass
class SweepProgress:
    """What a sweep has done so far; handed to the progress callback after every change."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    running: int = 0
    cost_total: float = 0.0
    cost_done: float = 0.0
    started: float = field(default_factory=time.perf_counter)

    @property
    def finished(self) -> int:
        """Points that need nothing more: skipped, done, or failed."""
        return self.skipped + self.done + self.failed

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    @property
    def seconds_left(self) -> float | None:
        """Estimated wall time left (from the cost run so far), or None before the first point."""
        if self.cost_done <= 0:
            return None
        remaining = max(self.cost_total - self.cost_done, 0.0)
        return self.elapsed * remaining / self.cost_done


@dataclass
class SweepReport:
    """What :func:`run_points` did.

    Attributes:
        total: distinct points.
        skipped: points already finished before this call (not run again).
        done: points run to completion by this call.
        failed: points that failed in this call (their errors are in ``errors``).
        wall_seconds: wall time of the call.
        cpu_seconds: CPU time of the tasks run by this call, summed over workers.
        errors: point id -> error message, for the points that failed in this call.
        interrupted: True when Ctrl-C stopped the call.
    """

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    wall_seconds: float = 0.0
    cpu_seconds: float = 0.0
    errors: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False


ProgressHook = Callable[[SweepProgress], None]


@contextlib.contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None):
    """A dask.distributed Client: to the scheduler at ``scheduler`` (an address such as
    ``tcp://host:8786``, or the path of a scheduler file written by ``dask scheduler
    --scheduler-file``), or else to a new LocalCluster of ``workers`` single-threaded worker
    processes (default: one per core). The cluster is closed on exit."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        if Path(scheduler).is_file():
            client = Client(scheduler_file=scheduler)
        else:
            client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _write_json(path: Path, value: Any) -> None:
    from vibrobox.writers import _jsonable

    path.write_text(json.dumps(_jsonable(value), indent=2, sort_keys=True, allow_nan=False)
                    + "\n", encoding="utf-8")


def write_point(points_dir: Path, point: SweepPoint, payload: Mapping[str, Any]) -> str:
    """Write a finished task's point directory atomically; returns its status."""
    from vibrobox.writers import replace_dir, write_result

    points_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{point.id}.tmp-", dir=points_dir))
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
            (tmp / "config.toml").write_text(point.config.to_toml(), encoding="utf-8")
            status = "failed"
        _write_json(tmp / STATEPOINT_FILE, point.statepoint)
        info = {
            "id": point.id, "status": status, "error": error,
            "cpu_seconds": payload.get("cpu_seconds"),
            "task_seconds": payload.get("task_seconds"), "worker": payload.get("worker"),
            "attempts": payload.get("attempts", 1),
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "vibrobox_version": __version__, "client_host": platform.node(),
        }
        _write_json(tmp / POINT_FILE, info)
        replace_dir(tmp, points_dir / point.id)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return status


def _failure_payload(exc: BaseException) -> dict[str, Any]:
    return {"result": None, "worker": None, "cpu_seconds": None, "task_seconds": None,
            "error": {"type": type(exc).__name__, "message": str(exc),
                      "traceback": "".join(traceback.format_exception(exc))}}


def run_points(points: Sequence[SweepPoint], points_dir: str | Path, *, client: Any = None,
               scheduler: str | None = None, workers: int | None = None,
               progress: ProgressHook | None = None, poll_seconds: float = 0.5) -> SweepReport:
    """Run the points that are not finished under ``points_dir``; skip the finished ones.

    Args:
        points: the points (ids must be distinct).
        points_dir: where the point directories live (``DIR/points`` for a sweep).
        client: a dask.distributed Client to use; if None one is opened with
            :func:`open_client` (``scheduler``, ``workers``) and closed at the end.
        progress: called with a :class:`SweepProgress` whenever something changes, and every
            ``poll_seconds`` while points run.

    Returns:
        a :class:`SweepReport`. Failed points do not raise; Ctrl-C cancels the pending tasks and
        returns with ``interrupted = True``.
    """
    points_dir = Path(points_dir)
    points_dir.mkdir(parents=True, exist_ok=True)
    state = SweepProgress(total=len(points))
    report = SweepReport(total=len(points))
    todo = []
    for point in points:
        if point_status(points_dir, point.id) == "done":
            state.skipped += 1
        else:
            todo.append(point)
    report.skipped = state.skipped
    state.cost_total = sum(estimated_cost(p.config) for p in todo)
    if progress:
        progress(state)
    if not todo:
        return report
    wall0 = time.perf_counter()
    if client is None:
        with open_client(scheduler, workers) as own:
            _execute(todo, points_dir, own, state, report, progress, poll_seconds)
    else:
        _execute(todo, points_dir, client, state, report, progress, poll_seconds)
    report.wall_seconds = time.perf_counter() - wall0
    return report


#: Attempts a point gets before it is recorded as failed.
MAX_ATTEMPTS = 2


def _execute(todo: Sequence[SweepPoint], points_dir: Path, client: Any, state: SweepProgress,
             report: SweepReport, progress: ProgressHook | None, poll_seconds: float) -> None:
    from distributed import wait

    # Longest first, so that one long point does not finish alone at the end.
    order = sorted(todo, key=lambda p: -estimated_cost(p.config))
    futures = {}
    attempts: dict[str, int] = {}

    def submit(point: SweepPoint, priority: int) -> None:
        attempts[point.id] = attempts.get(point.id, 0) + 1
        suffix = "" if attempts[point.id] == 1 else f"-attempt{attempts[point.id]}"
        fut = client.submit(_run_point, point.config.to_dict(), key=f"vibrobox-{point.id}{suffix}",
                            pure=False, priority=priority, retries=0)
        futures[fut] = point
        pending.add(fut)

    pending: set = set()
    for rank, point in enumerate(order):
        submit(point, len(order) - rank)
    state.started = time.perf_counter()
    try:
        while pending:
            try:
                finished, pending = wait(pending, timeout=poll_seconds,
                                         return_when="FIRST_COMPLETED")
            except (TimeoutError, asyncio.TimeoutError):
                finished = set()
            for fut in finished:
                point = futures[fut]
                if fut.status == "finished":
                    payload = fut.result()
                else:
                    try:
                        payload = _failure_payload(fut.exception())
                    except BaseException as exc:  # noqa: BLE001 - cancelled, lost, ...
                        payload = _failure_payload(exc)
                if payload.get("error") and attempts[point.id] < MAX_ATTEMPTS:
                    # A point is recorded as failed only when it fails twice: the first failure
                    # may be the machine's (a worker lost, memory), not the point's.
                    fut.release()
                    submit(point, len(order))
                    continue
                payload = {**payload, "attempts": attempts[point.id]}
                status = write_point(points_dir, point, payload)
                if payload.get("cpu_seconds"):
                    report.cpu_seconds += float(payload["cpu_seconds"])
                state.cost_done += estimated_cost(point.config)
                if status == "done":
                    state.done += 1
                    report.done += 1
                else:
                    state.failed += 1
                    report.failed += 1
                    err = payload.get("error") or {}
                    report.errors[point.id] = f"{err.get('type')}: {err.get('message')}"
                fut.release()
            state.running = _running(client, {f.key for f in pending})
            if progress:
                progress(state)
    except KeyboardInterrupt:
        report.interrupted = True
        client.cancel(list(pending))
    finally:
        state.running = 0


def _running(client: Any, keys: set[str]) -> int:
    """How many of ``keys`` the workers are processing now."""
    try:
        processing = client.processing()
    except Exception:  # noqa: BLE001 - only for the progress display
        return 0
    return sum(1 for tasks in processing.values() for key in tasks if key in keys)


# ----- the results table ----------------------------------------------------------------------


def collect(points: Iterable[SweepPoint], points_dir: str | Path):
    """One row per point (in order) from the point directories: bookkeeping, parameters, summary
    values with their errors, timings. Points not yet run have status ``"missing"``.

    Returns:
        a pandas DataFrame with the columns described in ``docs/sweeps.md``.
    """
    import pandas as pd

    points_dir = Path(points_dir)
    rows = []
    extra: set[str] = set()
    for point in points:
        d = points_dir / point.id
        info = _read_json(d / POINT_FILE) or {}
        status = point_status(points_dir, point.id)
        err = info.get("error") if status == "failed" else None
        row: dict[str, Any] = {
            "point_id": point.id, "status": status,
            "error": f"{err.get('type')}: {err.get('message')}" if isinstance(err, dict) else "",
        }
        row.update(parameters(point.config))
        summary = _read_json(d / "summary.json") if status == "done" else None
        summary = summary if isinstance(summary, dict) else {}
        for key in SUMMARY_COLUMNS:
            row[key] = summary.get(key)
        for key, value in summary.items():
            if key not in SUMMARY_COLUMNS and key not in row and key != "seed":
                extra.add(key)
                row[key] = value
        row["cpu_seconds"] = info.get("cpu_seconds") if status != "missing" else None
        row["task_seconds"] = info.get("task_seconds") if status != "missing" else None
        row["worker"] = info.get("worker") if status != "missing" else None
        rows.append(row)
    columns = (list(POINT_COLUMNS) + list(PARAMETER_COLUMNS) + list(SUMMARY_COLUMNS)
               + sorted(extra) + list(TIMING_COLUMNS))
    frame = pd.DataFrame(rows, columns=columns)
    return _typed(frame)


_STRING_COLUMNS = {"point_id", "status", "error", "boundary.z", "piston.waveform",
                   "collisions.law", "collisions.piston.law", "collisions.lid.law",
                   "vibrobox_version", "worker"}
_INT_COLUMNS = {"seed", "system.particles", "run.samples_per_period", "run.blocks",
                "run.watchdog_events", "output.snapshots", "output.profile_bins", "particles",
                "collisions", "pair_collisions", "lid_collisions", "piston_collisions",
                "tc_elastic_collisions", "cell_crossings", "stale_events", "events"}


def _typed(frame):
    """Fixed dtypes, so that the schema does not depend on which points have finished."""
    import pandas as pd

    for col in frame.columns:
        if col in _STRING_COLUMNS:
            frame[col] = frame[col].astype("string")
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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for suffix, write in ((".parquet", lambda p: frame.to_parquet(p, index=False)),
                          (".csv", lambda p: frame.to_csv(p, index=False))):
        final = out / f"{stem}{suffix}"
        fd, tmp_name = tempfile.mkstemp(prefix=f".{stem}.tmp-", suffix=suffix, dir=out)
        os.close(fd)
        try:
            write(tmp_name)
            os.replace(tmp_name, final)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp_name)
            raise


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, client: Any = None,
              scheduler: str | None = None, workers: int | None = None,
              progress: ProgressHook | None = None) -> tuple[SweepReport, Any]:
    """Run a whole sweep into ``out_dir``: ``sweep.toml`` (the sweep, base inlined),
    ``points/<id>/`` per point, ``results.parquet`` and ``results.csv``.

    Returns:
        the :class:`SweepReport` and the results DataFrame (as :func:`load_sweep` reads it).
    """
    out = Path(out_dir)
    points = spec.points()
    out.mkdir(parents=True, exist_ok=True)
    (out / SWEEP_FILE).write_text(spec.to_toml(), encoding="utf-8")
    try:
        report = run_points(points, out / POINTS, client=client, scheduler=scheduler,
                            workers=workers, progress=progress)
    finally:
        table = collect(points, out / POINTS)
        write_table(table, out)
    return report, table


def load_sweep(out_dir: str | Path):
    """The results table of the sweep in ``out_dir`` (``results.parquet``) as a pandas
    DataFrame, one row per point.

    Raises:
        FileNotFoundError: ``out_dir`` holds no results table.
    """
    import pandas as pd

    path = Path(out_dir) / RESULTS_PARQUET
    if not path.is_file():
        raise FileNotFoundError(f"no sweep results in '{out_dir}' (expected {path})")
    return pd.read_parquet(path)
