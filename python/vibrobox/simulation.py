"""The Simulation facade: one engine, one config, one run.

The engine (``vibrobox._core.Engine``) does all the physics and all the bookkeeping (sampling,
profiles, block averages, snapshots) in Rust; Python only builds it from a validated
:class:`~vibrobox.config.Config`, drives it in chunks of events so that Ctrl-C and progress
reports work, and turns what it recorded into numpy arrays and pandas DataFrames.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import threading
import time as _time
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from vibrobox._version import __version__
from vibrobox.config import Config
from vibrobox.config.engine_keys import engine_config_error
from vibrobox.errors import CheckpointError, EngineError, StallError
from vibrobox.io.atomic import write_bytes
from vibrobox.observables import derived_fractions
from vibrobox.result import (
    Result,
    field_frame,
    profile_frames,
    py_scalar,
    snapshot_dict,
    timeseries_frame,
    velocity_frame,
)

__all__ = ["CheckpointWarning", "ProgressCallback", "Result", "Simulation"]

#: ``progress(time, end_time, events_per_second)``, called between chunks of events.
ProgressCallback = Callable[[float, float, float], None]

# Chunks aim at this much wall time: short enough for Ctrl-C and a live progress bar to feel
# immediate, long enough that the Python round trip costs nothing measurable.
_CHUNK_WALL_SECONDS = 0.2
_FIRST_CHUNK_EVENTS = 20_000
_MIN_CHUNK_EVENTS = 1_000
_MAX_CHUNK_EVENTS = 50_000_000

_CHECKPOINT_MAGIC = b"vibrobox checkpoint\n"
_CHECKPOINT_FORMAT = 1


def _load_core() -> ModuleType:
    """Import the compiled engine, with a clear message when it has not been built."""
    try:
        from vibrobox import _core
    except ImportError as exc:
        raise ImportError(
            "the compiled engine vibrobox._core is not available; build it with "
            "`pip install -e .` (maturin) from the repository root"
        ) from exc
    return _core


@contextlib.contextmanager
def _engine_errors(core: ModuleType) -> Iterator[None]:
    """Turn the engine's exceptions into vibrobox's own, by their type and from their attributes:
    a ConfigError names the user's key (the engine names its own fields), a StallError keeps its
    time, events and window, a panic (caught by the shell as InternalError, or an uncaught one,
    pyo3's PanicException, which derives from BaseException) is an internal engine error."""
    try:
        yield
    except core.ConfigError as exc:
        raise engine_config_error(exc) from exc
    except core.CheckpointError as exc:
        raise CheckpointError(str(exc)) from exc
    except core.StallError as exc:
        raise StallError(str(exc), time=exc.time, events=exc.events, window=exc.window,
                         contact_time=exc.contact_time) from exc
    except core.InternalError as exc:
        raise EngineError(f"internal engine error: {exc}") from exc
    except core.EngineError as exc:
        raise EngineError(str(exc)) from exc
    except core.PanicException as exc:
        raise EngineError(f"internal engine error: {exc}") from exc


def _as_config(config: Config | str | Path | Mapping[str, Any] | None) -> Config:
    if config is None:
        return Config.default()
    if isinstance(config, Config):
        return config
    if isinstance(config, (str, Path)):
        return Config.from_toml(config)
    if isinstance(config, Mapping):
        return Config.from_dict(config)
    raise TypeError(f"expected a Config, a TOML path or a dict, not {type(config).__name__}")


class Simulation:
    """A vibrated bed, ready to run.

    Args:
        config: a :class:`~vibrobox.config.Config`, a path to a TOML file, a dict shaped like
            one, or None for the default (the paper's bed).

    Raises:
        ConfigError: the config is invalid (whether Python or the engine finds out).
        ImportError: the compiled engine has not been built.

    Times are simulated seconds with t = 0 when the piston is at its lowest point; the engine
    starts there, with the disks placed at random (no overlaps) and moving at
    ``initial.speed`` in random directions.
    """

    def __init__(self, config: Config | str | Path | Mapping[str, Any] | None = None) -> None:
        self.config: Config = _as_config(config)
        self._core = _load_core()
        r = self.config.resolved
        with _engine_errors(self._core):
            if r.initial_from is None:
                self._engine = self._core.Engine(self.config.engine_json())
            else:
                from vibrobox.io.state import read_state

                state = read_state(Path(r.initial_from), sha256=r.initial_from_sha256,
                                   dimensions=r.dimensions,
                                   checkpoint=lambda p: Simulation.from_checkpoint(p).snapshot())
                self._engine = self._core.Engine.from_state(self.config.engine_json(), state)
        self._wall_seconds = 0.0
        self._chunk_events = _FIRST_CHUNK_EVENTS

    # ----- state -------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """The simulated time [s]."""
        return float(self._engine.time)

    @property
    def end_time(self) -> float:
        """When the run ends: warm-up plus measurement [s]."""
        return float(self._engine.end_time)

    @property
    def warmup_end(self) -> float:
        """When the measurement starts [s]."""
        return self.config.resolved.warmup_seconds

    def counters(self) -> dict[str, int]:
        """Event counters: events, collisions of each kind, cell crossings, stale events."""
        with _engine_errors(self._core):
            return {k: int(v) for k, v in self._engine.counters().items()}

    def memory_bytes(self) -> int:
        """Memory held by the engine [bytes]."""
        with _engine_errors(self._core):
            return int(self._engine.memory_bytes())

    def heap_bytes(self) -> dict[str, int]:
        """Memory held by the engine, by part (``particles``, ``stamps``, ``slots``, ``grid``,
        ``calendar``, ``measurement``, ``observers``, ``frames``) [bytes]."""
        with _engine_errors(self._core):
            return {k: int(v) for k, v in self._engine.heap_bytes().items()}

    def snapshot(self) -> dict[str, Any]:
        """The current state: ``x``, ``z``, ``vx``, ``vz``, ``omega`` (numpy float64 arrays of
        length N, SI units, z measured from the piston's highest position) and ``time``,
        ``piston_z``."""
        with _engine_errors(self._core):
            return snapshot_dict(self._engine.snapshot())

    def check(self) -> None:
        """Verify the engine's invariants (no overlaps, every disk in the box, calendar
        consistent).

        Raises:
            EngineError: naming the violated invariant.
        """
        with _engine_errors(self._core):
            self._engine.check()

    # ----- checkpoints -------------------------------------------------------------------

    def save_checkpoint(self, path: str | Path) -> Path:
        """Write the whole state to ``path`` so that :meth:`from_checkpoint` continues exactly.

        The file holds a short text header (format, vibrobox version, the resolved config) and
        the engine's own versioned state. It is written to a temporary name in the same
        directory, flushed to disk and then renamed, so ``path`` is always either the previous
        checkpoint or the new one, never a half-written file.
        """
        path = Path(path)
        with _engine_errors(self._core):
            state = bytes(self._engine.save_checkpoint())
        header = json.dumps({
            "format": _CHECKPOINT_FORMAT,
            "vibrobox_version": __version__,
            "wall_seconds": self._wall_seconds,
            "config": self.config.to_toml(),
        }).encode("utf-8")
        blob = _CHECKPOINT_MAGIC + len(header).to_bytes(8, "little") + header + state
        return write_bytes(path, blob)

    @classmethod
    def from_checkpoint(cls, path: str | Path) -> Simulation:
        """A simulation continuing exactly where :meth:`save_checkpoint` left it: running it
        to the end gives results bit-identical to a run that never stopped.

        Raises:
            CheckpointError: the file cannot be continued, with its name and what is wrong: not
                a vibrobox checkpoint, another version or format (it is refused, never misread),
                damaged (the engine's checksum) or inconsistent (the engine's structural
                validation, or a header whose config is not the engine's).
        """
        try:
            blob = Path(path).read_bytes()
        except OSError as exc:
            raise CheckpointError(f"cannot read the checkpoint '{path}': "
                                  f"{exc.strerror or exc}") from exc
        if not blob.startswith(_CHECKPOINT_MAGIC):
            raise CheckpointError(f"'{path}' is not a vibrobox checkpoint")
        at = len(_CHECKPOINT_MAGIC)
        size = int.from_bytes(blob[at:at + 8], "little")
        try:
            header = json.loads(blob[at + 8:at + 8 + size].decode("utf-8"))
            if not isinstance(header, dict):
                raise ValueError("not a JSON object")
        except (UnicodeDecodeError, ValueError) as exc:
            raise CheckpointError(f"'{path}': damaged checkpoint header ({exc})") from exc
        if header.get("format") != _CHECKPOINT_FORMAT:
            raise CheckpointError(f"'{path}': checkpoint format {header.get('format')!r}, this "
                                  f"vibrobox reads format {_CHECKPOINT_FORMAT} only")
        if header.get("vibrobox_version") != __version__:
            raise CheckpointError(f"'{path}' was written by vibrobox "
                                  f"{header.get('vibrobox_version')}, this is {__version__}; "
                                  f"continue it with the version that wrote it")
        sim = cls.__new__(cls)
        sim._core = _load_core()
        try:
            with _engine_errors(sim._core):
                sim._engine = sim._core.Engine.load_checkpoint(blob[at + 8 + size:])
        except CheckpointError as exc:
            raise CheckpointError(f"'{path}': {exc}") from exc
        try:
            sim.config = Config.from_toml_str(str(header["config"]), source=str(path))
            wall_seconds = float(header.get("wall_seconds", 0.0))
        except (KeyError, ValueError, TypeError) as exc:  # ConfigError is a ValueError
            raise CheckpointError(f"'{path}': damaged checkpoint header: the config "
                                  f"({exc})") from exc
        # The header is outside the engine's checksum: its config must be the engine's.
        ours, engine = json.loads(sim.config.engine_json()), json.loads(sim._engine.config_json())
        if any(engine.get(key) != value for key, value in ours.items()):
            raise CheckpointError(f"'{path}': damaged checkpoint header: its config is not the "
                                  f"one the engine state was run with")
        sim._wall_seconds = wall_seconds
        sim._chunk_events = _FIRST_CHUNK_EVENTS
        return sim

    # ----- running -----------------------------------------------------------------------

    @property
    def wall_seconds(self) -> float:
        """Wall time spent advancing this run so far [s], summed over every session: a
        simulation continued from a checkpoint starts from the total the checkpoint carries."""
        return self._wall_seconds

    def advance(self, until: float | None = None, max_events: int | None = None) -> bool:
        """Process the events up to simulated time ``until`` (default: the end of the run).

        This is the low-level step :meth:`run` is built on; warm-up, measurement, sampling and
        snapshots happen inside the engine by simulated time, exactly as in :meth:`run`.

        The contract:

        - ``until`` must not be past :attr:`end_time`: a run has a fixed end (warm-up plus
          measurement), after which nothing is measured, sampled or recorded, so time beyond it
          would describe nothing; asking for it raises ValueError (make the run longer with
          ``run.measure_periods`` or ``run.measure_seconds`` instead). An ``until`` at or before
          the current :attr:`time` processes nothing and returns True.
        - ``max_events=None`` means no limit: the clock reaches ``until``. The engine is driven
          in chunks of about 0.2 s of wall time, so Ctrl-C (KeyboardInterrupt) is honoured
          between chunks, leaving the simulation consistent and able to continue.
        - ``max_events=N`` processes at most N events (also in chunks).
        - The engine's watchdog (``run.watchdog_events``) still raises EngineError on a stall.

        Returns:
            True when the clock reached ``until``; False when ``max_events`` ran out first
            (never with ``max_events=None``).

        Raises:
            ValueError: ``until`` is NaN or past :attr:`end_time`, or ``max_events`` < 0.
            EngineError: the watchdog fired or the engine failed.
        """
        end = self.end_time
        target = end if until is None else float(until)
        if math.isnan(target):
            raise ValueError("advance(until=nan): until must be a time in seconds")
        if target > end:
            raise ValueError(
                f"advance(until={target!r}) is past the end of the run (end_time = {end!r} s: "
                f"warm-up plus measurement); nothing is measured or recorded after it. Make "
                f"the run longer (run.measure_periods or run.measure_seconds) to simulate more")
        remaining: int | None = None
        if max_events is not None:
            remaining = int(max_events)
            if remaining < 0:
                raise ValueError(f"advance(max_events={max_events!r}): must be >= 0 or None")
        mark = _time.perf_counter()
        try:
            while True:
                limit = self._chunk_events if remaining is None else min(self._chunk_events,
                                                                         remaining)
                if self._chunk(target, limit):
                    return True
                if remaining is not None:
                    remaining -= limit
                    if remaining <= 0:
                        return False
        finally:
            self._wall_seconds += _time.perf_counter() - mark

    def run(self, progress: ProgressCallback | None = None,
            check_every: int | None = None, *,
            checkpoint: str | Path | None = None,
            checkpoint_every: float | None = None,
            handle_signals: bool = True) -> Result:
        """Run to the end time and return what was measured.

        What happens, in simulated time t (t = 0: piston at its lowest point):

        1. Samples: every ``sample_interval`` seconds, at t = k * sample_interval from t = 0,
           the engine records a time-series row (energies, piston position and phase,
           cumulative collision counts and momenta). Samples are taken at their exact times,
           independently of how the run is chunked.
        2. Warm-up, 0 <= t < ``warmup_seconds``: the bed evolves; samples are recorded with
           ``measuring = False`` and enter no average.
        3. Measurement, ``warmup_seconds`` <= t <= ``end_time`` (= warm-up + measurement):
           collisions with the lid and the piston, their impulses, the energy injected and
           dissipated are accumulated; each sample (``measuring = True``) also adds the disks to
           the height profiles (and to the phase-resolved profiles, by piston phase, when there
           are phase bins). The window is cut into ``run.blocks`` equal blocks for the standard
           errors.
        4. Snapshots are taken at ``config.resolved.snapshot_times`` (the piston's lowest points
           spread over the measurement, or every ``output.snapshot_interval`` or
           T / ``output.frames_per_period``; see docs/config.md).
        5. The run ends when the clock reaches ``end_time``; events at exactly ``end_time`` are
           processed.

        The engine is driven in chunks of events, each about 0.2 s of wall time, with the GIL
        released. Between chunks, in this order: ``progress(time, end_time,
        events_per_second)`` is called (if given); the checkpoint is written if
        ``checkpoint_every`` seconds of wall time have passed since the last one; and the run
        stops if it was asked to.

        Stopping early. With ``handle_signals`` (the default) and when called from the main
        thread, :meth:`run` installs its own handlers for SIGTERM (a cluster's walltime kill)
        and, if Python's default Ctrl-C handler is in place, for SIGINT, for the duration of
        the run only (the previous handlers are restored before it returns). A signal only sets
        a flag; the run stops at the next chunk boundary (within about 0.2 s), never in the
        middle of anything. A KeyboardInterrupt raised by other means (a handler of your own,
        ``handle_signals=False``) is caught and stops the run the same way. A run stopped early
        returns a Result marked ``partial=True`` (``Result.stopped_by`` names the signal): its
        averages cover the measurement so far (``summary["measured_seconds"]`` says how long),
        their errors the blocks completed so far (NaN until two are); its time series, profiles
        and snapshots hold what was recorded up to the stop. Calling :meth:`run` again continues
        from where it stopped; calling it after the end returns the same results without
        running anything.

        Checkpoints. With ``checkpoint = PATH``, :meth:`save_checkpoint` writes PATH
        atomically (the file is always the previous checkpoint or the new one) every
        ``checkpoint_every`` seconds of wall time (if given) and once more when the run returns,
        stopped early or complete, so PATH then holds exactly the state the Result describes;
        :meth:`from_checkpoint` continues it bit-identically. A checkpoint that cannot be
        written gives a :class:`CheckpointWarning` and the run goes on (``Result.checkpoint``
        is None when the last one failed).

        ``summary["wall_seconds"]`` is the wall time of the whole run, summed over every
        session (see :attr:`wall_seconds`); ``collisions_per_second`` and
        ``events_per_second`` are the run's totals divided by it.

        With ``check_every = N``, chunks are at most N events long and :meth:`check` runs after
        each one (so at least every N events): overlaps, containment and the calendar.

        Raises:
            EngineError: the watchdog fired (too many events without time advancing) or an
                invariant broke.
            ValueError: ``checkpoint_every`` without ``checkpoint``, or not > 0.
        """
        if checkpoint_every is not None:
            if checkpoint is None:
                raise ValueError("checkpoint_every needs checkpoint=PATH to write to")
            if not checkpoint_every > 0:
                raise ValueError(f"checkpoint_every = {checkpoint_every!r}: must be > 0 seconds")
        path = None if checkpoint is None else Path(checkpoint)
        end = self.end_time
        stop = _Stop()
        reported: set[str] = set()
        mark = last_checkpoint = _time.perf_counter()
        with _stop_on_signals(stop, enabled=handle_signals):
            try:
                done = self.time >= end
                while not done and stop.signal is None:
                    chunk_start = _time.perf_counter()
                    events_before = self._engine_events()
                    limit = self._chunk_events if check_every is None else min(
                        self._chunk_events, int(check_every))
                    done = self._chunk(end, limit)
                    if check_every is not None:
                        self.check()
                    now = _time.perf_counter()
                    self._wall_seconds += now - mark
                    mark = now
                    if progress is not None:
                        chunk_wall = now - chunk_start
                        chunk_events = self._engine_events() - events_before
                        rate = chunk_events / chunk_wall if chunk_wall > 0 else 0.0
                        progress(self.time, end, rate)
                    if (path is not None and checkpoint_every is not None and not done
                            and _time.perf_counter() - last_checkpoint >= checkpoint_every):
                        self._try_checkpoint(path, reported)
                        last_checkpoint = _time.perf_counter()
            except KeyboardInterrupt:
                stop.signal = stop.signal or "SIGINT"
            self._wall_seconds += _time.perf_counter() - mark
            result = self._result(partial=self.time < end)
            result.stopped_by = stop.signal if result.partial else None
            if path is not None:
                result.checkpoint = self._try_checkpoint(path, reported, last=True)
        return result

    # ----- internals ---------------------------------------------------------------------

    def _chunk(self, until: float, limit: int) -> bool:
        """One call into the engine (at most ``limit`` events), then retune the chunk size."""
        start = _time.perf_counter()
        before = self._engine_events()
        with _engine_errors(self._core):
            done = bool(self._engine.advance(until, limit))
        self._retune_chunk(self._engine_events() - before, _time.perf_counter() - start)
        return done

    def _try_checkpoint(self, path: Path, reported: set[str], *,
                        last: bool = False) -> Path | None:
        """Write the checkpoint; on failure warn (once per distinct error) and go on."""
        try:
            return self.save_checkpoint(path)
        except OSError as exc:
            if str(exc) not in reported:
                reported.add(str(exc))
                warnings.warn(f"could not write the checkpoint '{path}': {exc}"
                              + ("" if last else "; the run goes on"),
                              CheckpointWarning, stacklevel=3)
            return None

    def _engine_events(self) -> int:
        return int(self._engine.counters()["events"])

    def _retune_chunk(self, events: int, wall: float) -> None:
        if events <= 0 or wall <= 0:
            return
        target = events * _CHUNK_WALL_SECONDS / wall
        # Change by at most a factor 4 per chunk, so one odd chunk cannot derail the size.
        target = min(max(target, self._chunk_events / 4), self._chunk_events * 4)
        self._chunk_events = int(min(max(target, _MIN_CHUNK_EVENTS), _MAX_CHUNK_EVENTS))

    def _result(self, *, partial: bool) -> Result:
        with _engine_errors(self._core):
            summary = {k: py_scalar(v) for k, v in self._engine.summary().items()}
            timeseries = timeseries_frame(self._engine.timeseries())
            names = [sp["name"] for sp in self.config.resolved.species]
            profiles, profiles_phase = profile_frames(self._engine.profiles(), names)
            snapshots = [snapshot_dict(s) for s in self._engine.snapshots()]
            velocities = self._engine.velocities()
            fields, fields_phase = self._engine.fields(), self._engine.fields_phase()
            counters = {k: int(v) for k, v in self._engine.counters().items()}
            final_state = snapshot_dict(self._engine.snapshot())
        wall = self._wall_seconds
        summary.update(derived_fractions(summary))
        summary.update(
            wall_seconds=wall,
            collisions_per_second=counters.get("collisions", 0) / wall if wall > 0 else 0.0,
            events_per_second=counters.get("events", 0) / wall if wall > 0 else 0.0,
            partial=bool(partial),
            seed=self.config.seed,
            vibrobox_version=__version__,
        )
        return Result(config=self.config, summary=summary, timeseries=timeseries,
                      profiles=profiles, profiles_phase=profiles_phase, snapshots=snapshots,
                      velocities=None if velocities is None else velocity_frame(velocities),
                      fields=None if fields is None else field_frame(fields),
                      fields_phase=None if fields_phase is None else field_frame(fields_phase),
                      counters=counters, final_state=final_state)


class CheckpointWarning(RuntimeWarning):
    """A checkpoint could not be written; the run went on without it."""


class _Stop:
    """Why a run should stop (set by the signal handlers), checked between chunks."""

    def __init__(self) -> None:
        self.signal: str | None = None


@contextlib.contextmanager
def _stop_on_signals(stop: _Stop, *, enabled: bool) -> Iterator[None]:
    """For the duration of the block: SIGTERM, and SIGINT if Python's default Ctrl-C handler
    is installed, set ``stop.signal`` instead of killing the process or raising at an
    arbitrary point. Only in the main thread (where Python runs signal handlers); the previous
    handlers are restored on exit."""
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        stop.signal = stop.signal or signal.Signals(signum).name

    previous: dict[signal.Signals, Any] = {}
    wanted = [signal.SIGTERM]
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        wanted.append(signal.SIGINT)
    try:
        for signum in wanted:
            previous[signum] = signal.signal(signum, handler)
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)
