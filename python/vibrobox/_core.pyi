"""Typed stub of ``vibrobox._core``, the compiled engine (crates/vibrobox-py).

Everything the extension module exposes: the ``Engine`` class, the module functions and the
exception classes with their attributes. SI units throughout.
"""

from typing import Literal, TypedDict, final

import numpy as np
import numpy.typing as npt

__version__: str

FloatArray = npt.NDArray[np.float64]

# ----- exceptions --------------------------------------------------------------------------

class ConfigError(ValueError):
    """A configuration value is invalid; the message names the engine config field.

    The message is ``"{key} = {value}: {allowed}"``; the parts are attributes too.
    """

    key: str
    """The offending field of the engine config (``diameter``, ``pair_law.r0``; ``particles``
    for the area fraction); :func:`vibrobox.config.engine_keys.user_key` gives the user's
    dotted key."""
    value: str
    """The value as given."""
    allowed: str
    """What is allowed instead."""

class EngineError(RuntimeError):
    """The engine failed: stall (watchdog), invariant violation, refused checkpoint, or
    internal error. An invariant violation is raised as ``EngineError`` itself."""

class CheckpointError(EngineError):
    """A checkpoint was refused: not a checkpoint, another format or version, damaged
    (checksum mismatch), or an inconsistent state; the message says which."""

class StallError(EngineError):
    """Events kept happening without simulated time advancing (the watchdog fired)."""

    time: float
    """Simulated time at which the stall was detected [s]."""
    events: int
    """Events counted inside the window."""
    window: float
    """The window of simulated time [s]."""
    contact_time: float
    """The run's TC contact time t_c [s]; 0 when the TC model is off (the message then
    recommends it, and otherwise says what else to change)."""

class InternalError(EngineError):
    """A bug in vibrobox-core: a Rust panic caught at the boundary. The engine that raised it
    refuses further use (an ``EngineError``); start a new one."""

class PanicException(BaseException):
    """pyo3's exception for a Rust panic that was not caught by the shell (it derives from
    ``BaseException``, not ``Exception``)."""

# ----- data returned by the engine -----------------------------------------------------------

class Frame(TypedDict):
    """One state of every disk."""

    time: float
    """[s]"""
    piston_z: float
    """Piston (or floor) height [m]; NaN in a periodic box."""
    x: FloatArray
    """Positions x [m], wrapped into [0, L)."""
    z: FloatArray
    """Positions z [m]."""
    vx: FloatArray
    """[m/s]"""
    vz: FloatArray
    """[m/s]"""
    omega: FloatArray
    """Angular velocities, counter-clockwise [rad/s]."""

class TimeSeries(TypedDict):
    """Equal-length columns, one row per sample (warm-up included)."""

    time: FloatArray
    piston_phase: FloatArray
    piston_z: FloatArray
    kinetic_energy: FloatArray
    rotational_energy: FloatArray
    potential_energy: FloatArray
    pair_collisions: npt.NDArray[np.uint64]
    lid_momentum: FloatArray
    piston_momentum: FloatArray
    measuring: npt.NDArray[np.bool_]

class Profiles(TypedDict):
    """Height profiles: time-averaged (1-D, per bin) and phase-resolved (2-D, [phase, bin])."""

    z: FloatArray
    density: FloatArray
    kinetic_energy: FloatArray
    phase: FloatArray
    phase_density: FloatArray
    phase_kinetic_energy: FloatArray
    species_density: FloatArray
    species_kinetic_energy: FloatArray

class VelocityHistograms(TypedDict):
    """The velocity histograms in long form, one row per (band, component, bin): the groups
    in order band -1 (the whole box), 0, 1, ... (from the bottom), and within each the
    components (``vx``, ``vy`` in 3D, ``vz``, then ``speed``), each with its bins in order."""

    band: npt.NDArray[np.int64]
    z_min: FloatArray
    """Bottom of the group's height range [m]."""
    z_max: FloatArray
    """Top of the group's height range [m]."""
    component: list[str]
    v_lo: FloatArray
    """Lower bin edge [m/s] (NaN while nothing moved)."""
    v_hi: FloatArray
    """Upper bin edge [m/s]."""
    v: FloatArray
    """Bin centre [m/s]."""
    density: FloatArray
    """count / (samples x bin width) [s/m]."""
    count: npt.NDArray[np.uint64]
    """Particle-samples in the bin."""
    samples: npt.NDArray[np.uint64]
    """Particle-samples of the group."""
    outside: npt.NDArray[np.uint64]
    """Particle-samples of the group outside its bins."""
    mean: FloatArray
    """The group's mean of the variable [m/s]."""
    variance: FloatArray
    """About the mean [m^2/s^2]."""
    kurtosis: FloatArray
    """<(x - mean)^4> / variance^2."""

class Observable(TypedDict):
    """One entry of ``observables()``."""

    name: str
    kind: Literal["mean", "count", "value"]
    """A ``mean`` has an ``{name}_err`` twin (float) in the summary; a ``count`` is an int."""
    unit: str
    """SI unit, "" if dimensionless."""
    description: str
    table: Literal["summary", "counters"]

class Bound(TypedDict):
    """The numeric bounds of one engine config field (see ``limits()``)."""

    min: float
    min_inclusive: bool
    max: float
    max_inclusive: bool
    unit: str

# ----- the engine --------------------------------------------------------------------------

@final
class Engine:
    """The event-driven engine. Construct it from the resolved engine config as JSON."""

    def __init__(self, config_json: str) -> None:
        """A new simulation at t = 0 (piston at its lowest point).

        Raises ``ConfigError`` for an invalid config (validation, then the memory pre-flight).
        """

    def advance(self, until: float, max_events: int) -> bool:
        """Processes events with time <= ``until`` [s], at most ``max_events`` of them; True
        when the clock reached ``until``. The GIL is released meanwhile.

        Raises ``StallError`` (watchdog), ``InternalError`` (a panic), ``EngineError``."""

    @property
    def time(self) -> float:
        """Simulated time [s]; t = 0 is the piston's lowest point."""

    @property
    def end_time(self) -> float:
        """End of the measurement, warm-up + measurement [s]."""

    def counters(self) -> dict[str, int]:
        """Event counts since t = 0, named as in ``observables()``, table "counters"."""

    def summary(self) -> dict[str, float | int]:
        """Time averages with standard errors (``_err`` twins) and the run's counters, named as
        in ``observables()``, table "summary": counts are ints, everything else float."""

    def timeseries(self) -> TimeSeries:
        """Equal-length numpy columns, one row per sample (warm-up included)."""

    def profiles(self) -> Profiles:
        """Height profiles: time-averaged (1-D) and phase-resolved (2-D, [phase, bin])."""

    def snapshot(self) -> Frame:
        """The current state: x, z, vx, vz, omega (numpy) and time, piston_z."""

    def snapshots(self) -> list[Frame]:
        """The snapshots recorded at the requested times."""

    def velocities(self) -> VelocityHistograms | None:
        """The velocity histograms over the measurement so far, or None when the config does
        not ask for them (``velocity_histograms``)."""

    def fields(self) -> dict[str, FloatArray] | None:
        """The time-averaged coarse-grained fields, columns in order: ``x``, ``z`` (cell
        centres [m], one row per cell, x fastest), then ``density``, ``vx``, (``vy``),
        ``vz``, ``temperature``, ``temperature_xx``, (``temperature_yy``), ``temperature_zz``,
        each followed by its ``_err`` (jackknife over the completed blocks); None when the
        config does not ask for them (``fields``)."""

    def fields_phase(self) -> dict[str, FloatArray] | None:
        """The coarse-grained fields by piston phase: ``phase``, ``x``, ``z`` and the same
        quantities without errors, one row per phase bin and cell (none without phase bins);
        None when the config does not ask for them."""

    def check(self) -> None:
        """Verifies the invariants (overlaps, containment, calendar); raises ``EngineError`` if
        broken."""

    def memory_bytes(self) -> int:
        """Bytes of memory held by the engine."""

    def heap_bytes(self) -> dict[str, int]:
        """Heap memory held by the engine, by part: ``particles``, ``stamps``, ``slots``,
        ``grid``, ``calendar``, ``measurement``, ``observers``, ``frames`` [bytes]."""

    def save_checkpoint(self) -> bytes:
        """The engine's persistent state as checkpoint bytes (versioned, with a SHA-256)."""

    @staticmethod
    def load_checkpoint(data: bytes) -> Engine:
        """An engine continuing exactly from checkpoint bytes, after its checksum and a
        structural validation of the whole state; anything else is refused with
        ``CheckpointError`` saying what is wrong. No memory pre-flight."""

    def config_json(self) -> str:
        """The resolved engine config, as JSON."""

# ----- functions ---------------------------------------------------------------------------

def restitution(law_json: str, speeds: FloatArray) -> FloatArray:
    """The engine's own restitution coefficient r(v) at each impact speed [m/s] (>= 0), given
    as a 1-D float64 array.

    ``law_json`` is one of ``{"law": "constant", "restitution": r}`` (r in (0, 1]) or
    ``{"law": "mcnamara-falcon", "r0": r0, "v0": v0}`` (r0 in (0, 1], v0 > 0 [m/s]).
    Raises ``ConfigError`` for a malformed or out-of-range law.
    """

def observables() -> list[Observable]:
    """Every summary value and counter the engine reports: name, kind, unit, description,
    table."""

def memory_estimate(config_json: str) -> int:
    """The rough upper bound of the memory a run of this engine config (JSON) will hold
    [bytes]: what ``Engine(config_json)`` compares with the host's available memory.
    Raises ``ConfigError`` for an invalid config."""

def limits() -> dict[str, Bound]:
    """The numeric bounds the engine enforces, per engine config field (and ``samples``,
    ``area_fraction``): min/max with their inclusivity (``inf`` where unbounded; values must
    be finite) and the SI unit. Restitution bounds apply to each law's ``restitution``,
    ``r0`` and ``v0``."""
