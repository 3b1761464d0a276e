"""The user's configuration: a versioned TOML file, validated, resolved, and turned into the
engine's JSON.

How it works:

- Each TOML table is a pydantic model with ``extra="forbid"`` and strict types, so an unknown key
  or a value of the wrong type is an error, never silently ignored or coerced. ``version``,
  ``seed`` and the tables ``[system]``, ``[boundary]``, ``[piston]``, ``[collisions]`` (with
  optional ``[collisions.piston]`` and ``[collisions.lid]``), ``[initial]``, ``[run]`` and
  ``[output]`` make up a file; see ``docs/config.md`` for every key.
- Some quantities may be given in one of two ways (``system.layers`` or ``system.particles``,
  ``boundary.lid_gap`` or ``boundary.height``, ``run.*_periods`` or ``run.*_seconds``,
  ``run.samples_per_period`` or ``run.sample_interval``). At most one of each pair may be given;
  when neither is, the first one takes its default.
- After the per-key checks, :func:`_resolve` derives the numbers the engine needs (number of
  disks, lid height, run lengths in seconds, snapshot times) and performs the cross-checks that
  involve several keys (the disks fit in the box, the lid clears the piston, ...). The result is
  a frozen :class:`Resolved` record kept with the config.
- Every problem is reported as a :class:`~vibrobox.errors.ConfigError` whose message names the
  dotted key, the value and what is allowed; a raw pydantic error never escapes.

A :class:`Config` remembers exactly which keys the user gave. :meth:`Config.with_overrides`
applies dotted-key overrides to that input (so overriding ``collisions.r0`` also changes the
piston's and lid's laws unless they override it), while :meth:`Config.to_toml` writes the
complete resolved configuration, every default filled in, for the record.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, model_validator

from vibrobox._compat import tomllib
from vibrobox._version import __version__
from vibrobox.errors import ConfigError

__all__ = [
    "Config",
    "Resolved",
    "MAX_AREA_FRACTION",
    "CONFIG_VERSION",
]

#: The only configuration format version this vibrobox reads.
CONFIG_VERSION = 1

#: Upper bound on the area fraction of the disks in the box at rest (between the piston's lowest
#: position and the lid). Random close packing of disks is about 0.82 and the hexagonal crystal
#: 0.907; beyond this bound the initial placement could not find room for the disks.
MAX_AREA_FRACTION = 0.8

#: Upper bound on the number of samples over a run (the engine keeps every one in memory).
MAX_SAMPLES = 5e8

BoundaryKind = Literal["piston-lid", "walls", "periodic"]
LawName = Literal["mcnamara-falcon", "constant"]

# The pairs of keys that give one quantity two ways; the first of each pair is the default one.
_EXCLUSIVE: tuple[tuple[str, str, str], ...] = (
    ("system", "layers", "particles"),
    ("boundary", "lid_gap", "height"),
    ("run", "warmup_periods", "warmup_seconds"),
    ("run", "measure_periods", "measure_seconds"),
    ("run", "samples_per_period", "sample_interval"),
)

_DEFAULT_LAYERS = 2.0
_DEFAULT_LID_GAP = 0.015
_DEFAULT_WARMUP_PERIODS = 50.0
_DEFAULT_MEASURE_PERIODS = 200.0
_DEFAULT_SAMPLES_PER_PERIOD = 32


def _fmt_num(x: float) -> str:
    """Shortest readable form of a number for messages (``0.002``, ``1e-05``, ``200``)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return f"{x:.6g}"


def _allowed(gt: float | None = None, ge: float | None = None, lt: float | None = None,
             le: float | None = None) -> str:
    lo = "(" + _fmt_num(gt) if gt is not None else ("[" + _fmt_num(ge) if ge is not None else None)
    hi = _fmt_num(lt) + ")" if lt is not None else (_fmt_num(le) + "]" if le is not None else None)
    if lo and hi:
        return f"in {lo}, {hi}"
    if gt is not None:
        return f"> {_fmt_num(gt)}"
    if ge is not None:
        return f">= {_fmt_num(ge)}"
    if lt is not None:
        return f"< {_fmt_num(lt)}"
    if le is not None:
        return f"<= {_fmt_num(le)}"
    return ""


def _num(default: Any, description: str, *, gt: float | None = None, ge: float | None = None,
         lt: float | None = None, le: float | None = None) -> Any:
    """A numeric field whose allowed range is also kept as text for error messages."""
    return Field(default, description=description, gt=gt, ge=ge, lt=lt, le=le,
                 json_schema_extra={"allowed": _allowed(gt, ge, lt, le)})


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class SystemConfig(_Table):
    """``[system]``: the disks and the box width."""

    layers: float | None = _num(None, "number of layers n = N d / L (default 2.0)", gt=0)
    particles: int | None = _num(None, "number of disks N (exclusive with layers)", ge=1,
                                  le=200_000_000)  # = _MAX_PARTICLES
    diameter: float = _num(0.002, "disk diameter d [m]", gt=0)
    mass: float = _num(3e-5, "disk mass m [kg]", gt=0)
    width: float = _num(0.20, "box width L, periodic in x [m]", gt=0)
    gravity: float = Field(9.8, description="gravitational acceleration along -z [m/s^2]")


class BoundaryConfig(_Table):
    """``[boundary]``: what closes the box in z."""

    z: BoundaryKind = Field("piston-lid", description="piston-lid, walls or periodic")
    lid_gap: float | None = Field(None, description="h - h0 [m] (default 0.015)")
    height: float | None = _num(None, "lid height h, or box height [m]", gt=0)


class PistonConfig(_Table):
    """``[piston]``: the vibrating floor (piston-lid boundary only)."""

    amplitude: float = _num(0.025, "peak-to-peak amplitude A [m]", ge=0)
    frequency: float = _num(20.0, "frequency f [Hz]", ge=0)
    waveform: Literal["two-parabola"] = Field("two-parabola", description="piston motion")


class LawOverride(_Table):
    """``[collisions.piston]`` / ``[collisions.lid]``: any key given replaces the pair value."""

    law: LawName | None = Field(None, description="restitution law")
    r0: float | None = _num(None, "r(v0) of the McNamara-Falcon law", gt=0, le=1)
    v0: float | None = _num(None, "crossover speed v0 of the McNamara-Falcon law [m/s]", gt=0)
    restitution: float | None = _num(None, "constant restitution", gt=0, le=1)
    tangential_restitution: float | None = _num(None, "tangential restitution", ge=-1, le=1)


class CollisionsConfig(_Table):
    """``[collisions]``: the restitution laws and the TC model."""

    law: LawName = Field("mcnamara-falcon", description="mcnamara-falcon or constant")
    r0: float = _num(0.95, "r(v0) of the McNamara-Falcon law", gt=0, le=1)
    v0: float = _num(0.3, "crossover speed v0 of the McNamara-Falcon law [m/s]", gt=0)
    restitution: float = _num(0.95, "restitution when law = constant", gt=0, le=1)
    tangential_restitution: float = _num(-1.0, "tangential restitution r_t (-1: smooth)",
                                         ge=-1, le=1)
    contact_time: float = _num(1e-5, "TC model contact time t_c [s] (0 disables)", ge=0)
    piston: LawOverride = Field(default_factory=LawOverride)
    lid: LawOverride = Field(default_factory=LawOverride)


class InitialConfig(_Table):
    """``[initial]``: the starting state."""

    speed: float = _num(0.5, "initial speed of every disk, random directions [m/s]", ge=0)


class RunConfig(_Table):
    """``[run]``: how long to run and how often to sample."""

    warmup_periods: float | None = _num(None, "warm-up length in piston periods (default 50)",
                                        ge=0)
    warmup_seconds: float | None = _num(None, "warm-up length [s]", ge=0)
    measure_periods: float | None = _num(None, "measurement length in periods (default 200)",
                                         gt=0)
    measure_seconds: float | None = _num(None, "measurement length [s]", gt=0)
    samples_per_period: int | None = _num(None, "samples per piston period (default 32)", ge=1,
                                           le=10_000)
    sample_interval: float | None = _num(None, "time between samples [s]", gt=0)
    blocks: int = _num(20, "blocks for the standard errors", ge=2, le=10_000)
    watchdog_events: int = _num(1_000_000, "watchdog: max events within watchdog_seconds",
                                ge=1000)
    watchdog_seconds: float = _num(1e-9, "watchdog: simulated time window [s]", gt=0)


class OutputConfig(_Table):
    """``[output]``: what is recorded besides the summary and time series."""

    snapshots: int = _num(0, "number of snapshots over the measurement", ge=0)
    profile_bins: int = _num(50, "height bins of the profiles", ge=1, le=100_000)


# The model of each table, by its dotted path, for error messages.
_TABLES: dict[tuple[str, ...], type[BaseModel]] = {}


@dataclass(frozen=True)
class Resolved:
    """The numbers derived from a config (all SI).

    Attributes:
        particles: number of disks N.
        layers: n = N d / L.
        rest_height: h0 = n d [m].
        height: lid height h above the piston's highest position (piston-lid), or box height
            (walls, periodic) [m].
        has_piston: whether the floor moves (piston-lid boundary with amplitude > 0).
        amplitude: effective peak-to-peak amplitude (0 without a piston) [m].
        period: piston period T = 1/f, or None without a piston [s].
        area_fraction: area fraction of the disks between the piston's lowest position and the
            lid.
        warmup_seconds, measure_seconds, sample_interval: run lengths and sampling [s].
        phase_bins: phase bins for phase-resolved averages (0: none).
        snapshot_times: the simulated times at which snapshots are taken [s].
        pair_law, piston_law, lid_law: the restitution laws, in the engine's form.
        pair_tangential, piston_tangential, lid_tangential: tangential restitutions.
    """

    particles: int
    layers: float
    rest_height: float
    height: float
    has_piston: bool
    amplitude: float
    period: float | None
    area_fraction: float
    warmup_seconds: float
    measure_seconds: float
    sample_interval: float
    phase_bins: int
    snapshot_times: tuple[float, ...]
    pair_law: dict[str, Any]
    piston_law: dict[str, Any]
    lid_law: dict[str, Any]
    pair_tangential: float
    piston_tangential: float
    lid_tangential: float

    @property
    def end_time(self) -> float:
        """Warm-up plus measurement [s]."""
        return self.warmup_seconds + self.measure_seconds


class Config(_Table):
    """A validated vibrobox configuration.

    Build one with :meth:`from_toml`, :meth:`from_toml_str`, :meth:`from_dict` or
    :meth:`default`; derive variants with :meth:`with_overrides`. Configs are immutable.
    """

    version: int = Field(CONFIG_VERSION, description="config format version (must be 1)")
    seed: int = _num(1, "random seed", ge=0, le=2**64 - 1)
    vibrobox_version: str | None = Field(
        None, description="informational: the vibrobox that wrote a resolved config")
    system: SystemConfig = Field(default_factory=SystemConfig)
    boundary: BoundaryConfig = Field(default_factory=BoundaryConfig)
    piston: PistonConfig = Field(default_factory=PistonConfig)
    collisions: CollisionsConfig = Field(default_factory=CollisionsConfig)
    initial: InitialConfig = Field(default_factory=InitialConfig)
    run: RunConfig = Field(default_factory=RunConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)

    _resolved: Resolved = PrivateAttr()

    @model_validator(mode="after")
    def _check_and_resolve(self) -> Config:
        self._resolved = _resolve(self)
        return self

    # ----- construction -------------------------------------------------------------------

    @classmethod
    def default(cls) -> Config:
        """The paper's bed: n = 2 layers of 2 mm disks, L = 20 cm, A = 25 mm, f = 20 Hz, r(v)."""
        return cls.from_dict({})

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Config:
        """Validate a nested mapping shaped like the TOML file.

        Raises:
            ConfigError: naming the dotted key of every problem.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"a config must be a table, not {type(data).__name__}")
        try:
            return cls.model_validate(_plain(data))
        except ValidationError as exc:
            raise _config_error(exc) from None

    @classmethod
    def from_toml_str(cls, text: str, source: str = "<string>") -> Config:
        """Parse and validate TOML text (``source`` names it in error messages)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{source}: not valid TOML: {exc}") from None
        except RecursionError:
            raise ConfigError(f"{source}: not a usable config: nested too deeply") from None
        try:
            return cls.from_dict(data)
        except RecursionError:
            raise ConfigError(f"{source}: not a usable config: nested too deeply") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> Config:
        """Read, parse and validate a TOML config file."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"cannot read config file '{path}': {exc.strerror or exc}") from None
        except UnicodeDecodeError as exc:
            raise ConfigError(f"{path}: not UTF-8 text: {exc}") from None
        return cls.from_toml_str(text, source=str(path))

    def with_overrides(self, overrides: Mapping[str, Any]) -> Config:
        """A new config with dotted keys replaced, e.g. ``{"system.layers": 3}``.

        The overrides apply to the keys this config was given, not to its resolved form: setting
        one key of an exclusive pair (``system.particles``) drops the other (``system.layers``),
        and setting ``collisions.law`` also changes the piston's and lid's laws unless
        ``[collisions.piston]`` or ``[collisions.lid]`` give their own.

        Raises:
            ConfigError: for an unknown key or an invalid value.
        """
        data = self.input_dict()
        for dotted, value in overrides.items():
            _set_dotted(data, dotted, _plain(value))
        return Config.from_dict(data)

    # ----- output ---------------------------------------------------------------------------

    @property
    def resolved(self) -> Resolved:
        """The derived numbers (number of disks, lid height, run lengths, ...)."""
        return self._resolved

    def input_dict(self) -> dict[str, Any]:
        """The keys this config was given, as a nested dict (without ``vibrobox_version``)."""
        return self.model_dump(exclude_unset=True, exclude_none=True,
                               exclude={"vibrobox_version"})

    def to_dict(self) -> dict[str, Any]:
        """The complete resolved config as a nested dict: every default filled in, one key of
        each exclusive pair (the one in use), the effective piston amplitude, and
        ``vibrobox_version``. Feeding it back to :meth:`from_dict` gives the same config."""
        r = self._resolved
        s, b, p, c, run = self.system, self.boundary, self.piston, self.collisions, self.run
        system: dict[str, Any] = (
            {"particles": s.particles} if s.particles is not None
            else {"layers": float(s.layers if s.layers is not None else _DEFAULT_LAYERS)}
        )
        system.update(diameter=s.diameter, mass=s.mass, width=s.width, gravity=s.gravity)
        boundary: dict[str, Any] = {"z": b.z}
        if b.height is not None:
            boundary["height"] = b.height
        else:
            boundary["lid_gap"] = b.lid_gap if b.lid_gap is not None else _DEFAULT_LID_GAP
        collisions: dict[str, Any] = {
            "law": c.law, "r0": c.r0, "v0": c.v0, "restitution": c.restitution,
            "tangential_restitution": c.tangential_restitution, "contact_time": c.contact_time,
        }
        for name in ("piston", "lid"):
            given = getattr(c, name).model_dump(exclude_none=True)
            if given:
                collisions[name] = given
        run_table: dict[str, Any] = {}
        run_table.update(_pick(run, "warmup_periods", "warmup_seconds", r.has_piston,
                               _DEFAULT_WARMUP_PERIODS))
        run_table.update(_pick(run, "measure_periods", "measure_seconds", r.has_piston,
                               _DEFAULT_MEASURE_PERIODS))
        if run.sample_interval is not None:
            run_table["sample_interval"] = run.sample_interval
        else:
            run_table["samples_per_period"] = (run.samples_per_period
                                               or _DEFAULT_SAMPLES_PER_PERIOD)
        run_table.update(blocks=run.blocks, watchdog_events=run.watchdog_events,
                         watchdog_seconds=run.watchdog_seconds)
        return {
            "vibrobox_version": __version__,
            "version": self.version,
            "seed": self.seed,
            "system": system,
            "boundary": boundary,
            "piston": {"amplitude": r.amplitude, "frequency": p.frequency,
                       "waveform": p.waveform},
            "collisions": collisions,
            "initial": {"speed": self.initial.speed},
            "run": run_table,
            "output": {"snapshots": self.output.snapshots,
                       "profile_bins": self.output.profile_bins},
        }

    def to_toml(self) -> str:
        """The complete resolved config as TOML text (see :meth:`to_dict`), headed by comments
        that list the derived numbers."""
        r = self._resolved
        lines = [
            "# vibrobox configuration, fully resolved: every default is written out.",
            f"# derived: N = {r.particles} disks, n = {_fmt_num(r.layers)} layers, "
            f"h0 = {_fmt_num(r.rest_height)} m, h = {_fmt_num(r.height)} m, "
            f"area fraction {r.area_fraction:.3f}",
            f"# derived: warm-up {_fmt_num(r.warmup_seconds)} s, measurement "
            f"{_fmt_num(r.measure_seconds)} s, sample interval {_fmt_num(r.sample_interval)} s"
            + (f", period T = {_fmt_num(r.period)} s" if r.period is not None else ""),
        ]
        if r.snapshot_times:
            lines.append("# derived: snapshot times [s] = "
                         + ", ".join(_fmt_num(t) for t in r.snapshot_times))
        return "\n".join(lines) + "\n\n" + tomli_w.dumps(self.to_dict())

    def engine_config(self) -> dict[str, Any]:
        """The dict the engine takes (pass it as ``json.dumps(cfg.engine_config())``)."""
        r = self._resolved
        s, c = self.system, self.collisions
        return {
            "seed": self.seed,
            "particles": r.particles,
            "diameter": s.diameter,
            "mass": s.mass,
            "width": s.width,
            "gravity": s.gravity,
            "boundary": self.boundary.z,
            "height": r.height,
            "amplitude": r.amplitude,
            "frequency": self.piston.frequency,
            "pair_law": dict(r.pair_law),
            "piston_law": dict(r.piston_law),
            "lid_law": dict(r.lid_law),
            "pair_tangential_restitution": r.pair_tangential,
            "piston_tangential_restitution": r.piston_tangential,
            "lid_tangential_restitution": r.lid_tangential,
            "contact_time": c.contact_time,
            "initial_speed": self.initial.speed,
            "warmup_seconds": r.warmup_seconds,
            "measure_seconds": r.measure_seconds,
            "sample_interval": r.sample_interval,
            "phase_bins": r.phase_bins,
            "snapshot_times": list(r.snapshot_times),
            "profile_bins": self.output.profile_bins,
            "blocks": self.run.blocks,
            "watchdog_events": self.run.watchdog_events,
            "watchdog_seconds": self.run.watchdog_seconds,
        }

    def engine_json(self) -> str:
        """:meth:`engine_config` as the JSON text the engine's constructor takes."""
        return json.dumps(self.engine_config())


for _path, _model in {
    (): Config,
    ("system",): SystemConfig,
    ("boundary",): BoundaryConfig,
    ("piston",): PistonConfig,
    ("collisions",): CollisionsConfig,
    ("collisions", "piston"): LawOverride,
    ("collisions", "lid"): LawOverride,
    ("initial",): InitialConfig,
    ("run",): RunConfig,
    ("output",): OutputConfig,
}.items():
    _TABLES[_path] = _model


# ----- resolution and cross-checks ----------------------------------------------------------


def _problem(key: str, value: Any, what: str) -> ConfigError:
    message = f"{key} = {_fmt_value(value)}: {what}"
    return ConfigError(message, [(key, message)])


def _missing(key: str, what: str) -> ConfigError:
    message = f"{key} is required: {what}"
    return ConfigError(message, [(key, message)])


def _exclusive(table: BaseModel, section: str, first: str, second: str) -> None:
    if getattr(table, first) is not None and getattr(table, second) is not None:
        raise _problem(f"{section}.{second}", getattr(table, second),
                       f"give either {section}.{first} or {section}.{second}, not both")


def _pick(run: RunConfig, periods_key: str, seconds_key: str, has_piston: bool,
          default_periods: float) -> dict[str, float]:
    if getattr(run, seconds_key) is not None:
        return {seconds_key: getattr(run, seconds_key)}
    value = getattr(run, periods_key)
    return {periods_key: float(value if value is not None else default_periods)}


def _law(table: CollisionsConfig, override: LawOverride | None) -> tuple[dict[str, Any], float]:
    def get(name: str) -> Any:
        if override is not None and getattr(override, name) is not None:
            return getattr(override, name)
        return getattr(table, name)

    law = get("law")
    if law == "mcnamara-falcon":
        form: dict[str, Any] = {"law": law, "r0": get("r0"), "v0": get("v0")}
    else:
        form = {"law": law, "restitution": get("restitution")}
    return form, get("tangential_restitution")


_MAX_PARTICLES = 200_000_000


def _round_half_up(x: float) -> int:
    return int(math.floor(x + 0.5))


def _resolve(cfg: Config) -> Resolved:
    """Derive the engine's numbers from a config and check what involves several keys."""
    if cfg.version != CONFIG_VERSION:
        raise _problem("version", cfg.version,
                       f"must be {CONFIG_VERSION} (the config format this vibrobox reads)")
    s, b, p, run = cfg.system, cfg.boundary, cfg.piston, cfg.run
    for section, first, second in _EXCLUSIVE:
        _exclusive(getattr(cfg, section), section, first, second)
    if run.watchdog_events > 2**63:
        # The engine counts events in 64 bits.
        raise _problem("run.watchdog_events", run.watchdog_events, "must be at most 2^63")

    # Disks.
    if s.particles is not None:
        n_key, n_value = "system.particles", s.particles
        particles = s.particles
        layers = particles * s.diameter / s.width
    else:
        layers = s.layers if s.layers is not None else _DEFAULT_LAYERS
        n_key, n_value = "system.layers", layers
        count = layers * s.width / s.diameter
        if not math.isfinite(count) or count > _MAX_PARTICLES:
            raise _problem(n_key, layers,
                           f"gives N = layers * width / diameter = {count:.3g} disks; "
                           f"at most {_MAX_PARTICLES:.0e} are allowed")
        particles = _round_half_up(count)
        if particles < 1:
            raise _problem(n_key, layers,
                           f"gives N = round(layers * width / diameter) = {particles} disks; "
                           f"must give at least 1")
    if s.width < 3 * s.diameter:
        raise _problem("system.width", s.width,
                       f"must be >= 3 diameters ({_fmt_num(3 * s.diameter)} m)")
    rest_height = layers * s.diameter

    # Lid / box height.
    if b.height is not None:
        h_key, h_value, height = "boundary.height", b.height, b.height
    else:
        gap = b.lid_gap if b.lid_gap is not None else _DEFAULT_LID_GAP
        h_key, h_value, height = "boundary.lid_gap", gap, rest_height + gap
    if b.z == "periodic" and not height >= 3 * s.diameter:
        raise _problem(h_key, h_value, f"gives a box height h = {_fmt_num(height)} m; must be at "
                                       f"least 3 diameters ({_fmt_num(3 * s.diameter)} m) when "
                                       f"periodic in z")
    if not height >= s.diameter:
        where = ("puts the lid at h = h0 + lid_gap" if h_key == "boundary.lid_gap"
                 else "puts the lid at h")
        where += f" = {_fmt_num(height)} m"
        above = ("above the piston's highest position" if b.z == "piston-lid"
                 else "above the bottom of the box")
        raise _problem(h_key, h_value, f"{where} {above}; must be at least one diameter "
                                       f"({_fmt_num(s.diameter)} m)")

    # Piston.
    if b.z == "piston-lid":
        amplitude = p.amplitude
    else:
        if "amplitude" in p.model_fields_set and p.amplitude != 0:
            raise _problem("piston.amplitude", p.amplitude,
                           f'must be 0 (or left out) when boundary.z = "{b.z}": '
                           f"that box has no piston")
        amplitude = 0.0
    if amplitude > 0 and not p.frequency > 0:
        raise _problem("piston.frequency", p.frequency, "must be > 0 when piston.amplitude > 0")
    has_piston = amplitude > 0
    period = 1.0 / p.frequency if has_piston else None

    # The disks must fit in the box at rest.
    region = s.width * (height + amplitude)
    area_fraction = particles * math.pi * s.diameter**2 / 4 / region
    if not area_fraction < MAX_AREA_FRACTION:
        raise _problem(n_key, n_value,
                       f"{particles} disks would cover an area fraction {area_fraction:.3g} of "
                       f"the box between the piston's lowest position and the lid "
                       f"({_fmt_num(s.width)} m x {_fmt_num(height + amplitude)} m); "
                       f"must be < {MAX_AREA_FRACTION}")

    # Run lengths and sampling.
    no_piston = (f'there is no piston (boundary.z = "{b.z}")' if b.z != "piston-lid"
                 else "there is no piston (piston.amplitude = 0)")

    def seconds(periods_key: str, seconds_key: str, default_periods: float) -> float:
        given_seconds = getattr(run, seconds_key)
        given_periods = getattr(run, periods_key)
        if given_seconds is not None:
            return float(given_seconds)
        if not has_piston:
            if given_periods is not None:
                raise _problem(f"run.{periods_key}", given_periods,
                               f"{no_piston}, so give the length in seconds: run.{seconds_key}")
            raise _missing(f"run.{seconds_key}", f"{no_piston}, so run lengths are given in "
                                                 f"seconds")
        periods = given_periods if given_periods is not None else default_periods
        return float(periods) / p.frequency

    warmup_seconds = seconds("warmup_periods", "warmup_seconds", _DEFAULT_WARMUP_PERIODS)
    measure_seconds = seconds("measure_periods", "measure_seconds", _DEFAULT_MEASURE_PERIODS)

    if run.sample_interval is not None:
        sample_interval, phase_bins = float(run.sample_interval), 0
    elif has_piston:
        spp = run.samples_per_period or _DEFAULT_SAMPLES_PER_PERIOD
        sample_interval, phase_bins = 1.0 / (p.frequency * spp), spp
    elif run.samples_per_period is not None:
        raise _problem("run.samples_per_period", run.samples_per_period,
                       f"{no_piston}, so give the sampling in seconds: run.sample_interval")
    else:
        raise _missing("run.sample_interval", f"{no_piston}, so sampling is given in seconds")
    if (warmup_seconds + measure_seconds) / sample_interval > MAX_SAMPLES:
        key = "run.sample_interval" if run.sample_interval is not None else "run.samples_per_period"
        raise _problem(key, run.sample_interval or run.samples_per_period or
                       _DEFAULT_SAMPLES_PER_PERIOD,
                       f"gives more than {MAX_SAMPLES:.0e} samples over the run; sample less often")
    samples = math.floor(measure_seconds / sample_interval * (1 + 1e-12))
    if run.blocks > samples:
        raise _problem("run.blocks", run.blocks,
                       f"the measurement holds only {samples} samples; must be <= {samples}")

    snapshot_times = _snapshot_times(cfg.output.snapshots, warmup_seconds, measure_seconds,
                                     p.frequency if has_piston else None)

    c = cfg.collisions
    pair_law, pair_t = _law(c, None)
    piston_law, piston_t = _law(c, c.piston)
    lid_law, lid_t = _law(c, c.lid)
    return Resolved(
        particles=particles, layers=layers, rest_height=rest_height, height=height,
        has_piston=has_piston, amplitude=float(amplitude), period=period,
        area_fraction=area_fraction, warmup_seconds=warmup_seconds,
        measure_seconds=measure_seconds, sample_interval=sample_interval, phase_bins=phase_bins,
        snapshot_times=snapshot_times, pair_law=pair_law, piston_law=piston_law,
        lid_law=lid_law, pair_tangential=pair_t, piston_tangential=piston_t,
        lid_tangential=lid_t,
    )


def _snapshot_times(count: int, warmup: float, measure: float,
                    frequency: float | None) -> tuple[float, ...]:
    """``count`` times spread evenly over the measurement window [warmup, warmup + measure].

    With a piston the times are its lowest points, the multiples of T = 1/f (t = 0 is a lowest
    point), evenly spaced in the number of periods and including the first and last lowest
    points of the window; a single snapshot is taken at the last one. Without a piston the times
    are evenly spaced from the start to the end of the measurement (a single one: at the end).
    """
    if count == 0:
        return ()
    end = warmup + measure
    if frequency is None:
        if count == 1:
            return (end,)
        return tuple(warmup + measure * k / (count - 1) for k in range(count))
    eps = 1e-9
    first = math.ceil(warmup * frequency - eps)
    last = math.floor(end * frequency + eps)
    available = last - first + 1
    if count > available:
        raise _problem("output.snapshots", count,
                       f"the measurement contains only {max(available, 0)} lowest points of the "
                       f"piston (one per period); must be <= {max(available, 0)}")
    if count == 1:
        periods = [last]
    else:
        periods = [_round_half_up(first + (last - first) * k / (count - 1))
                   for k in range(count)]
    return tuple(min(max(m / frequency, warmup), end) for m in periods)


# ----- errors -------------------------------------------------------------------------------


def _fmt_value(value: Any) -> str:
    """A value as it would be written in TOML (strings quoted, tables summarised)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_fmt_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt_value(v) for v in value) + "]"
    return repr(value)


def _field_allowed(loc: tuple[str, ...]) -> str:
    model = _TABLES.get(loc[:-1])
    if model is None or loc[-1] not in model.model_fields:
        return ""
    extra = model.model_fields[loc[-1]].json_schema_extra
    return extra.get("allowed", "") if isinstance(extra, dict) else ""


def _field_is_int(loc: tuple[str, ...]) -> bool:
    model = _TABLES.get(loc[:-1])
    if model is None or loc[-1] not in model.model_fields:
        return False
    annotation = model.model_fields[loc[-1]].annotation
    return annotation is int or annotation == (int | None)


_TYPE_WORDS = {
    "int_type": "an integer", "int_from_float": "an integer", "int_parsing": "an integer",
    "float_type": "a number", "float_parsing": "a number", "string_type": "a string",
    "bool_type": "true or false", "finite_number": "a finite number",
}
_RANGE_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def _config_error(exc: ValidationError) -> ConfigError:
    problems: list[tuple[str, str]] = []
    for err in exc.errors():
        loc = tuple(str(part) for part in err["loc"])
        key = ".".join(loc)
        kind = err["type"]
        value = err.get("input")
        ctx = err.get("ctx") or {}
        if kind == "value_error" and isinstance(ctx.get("error"), ConfigError):
            problems.extend(ctx["error"].problems)
            continue
        if kind == "extra_forbidden":
            model = _TABLES.get(loc[:-1])
            allowed = ", ".join(model.model_fields) if model is not None else ""
            message = f"unknown key '{key}' (allowed: {allowed})"
        elif kind in ("model_type", "model_attributes_type", "dict_type"):
            message = f"{key} = {_fmt_value(value)}: must be a table"
        elif kind == "literal_error":
            message = f"{key} = {_fmt_value(value)}: must be one of {ctx.get('expected', '?')}"
        elif kind in _TYPE_WORDS:
            allowed = _field_allowed(loc)
            message = (f"{key} = {_fmt_value(value)}: must be {_TYPE_WORDS[kind]}"
                       + (f" {allowed}" if allowed else ""))
        elif kind in _RANGE_ERRORS:
            allowed = _field_allowed(loc) or err["msg"]
            if _field_is_int(loc):
                allowed = f"an integer {allowed}"
            message = f"{key} = {_fmt_value(value)}: must be {allowed}"
        elif kind == "missing":
            message = f"{key} is required"
        else:
            message = f"{key} = {_fmt_value(value)}: {err['msg']}" if key else err["msg"]
        problems.append((key, message))
    return ConfigError("\n".join(m for _, m in problems), problems)


# ----- helpers for dotted keys ---------------------------------------------------------------


def _plain(value: Any) -> Any:
    """Deep copy with numpy scalars turned into Python numbers (strict validation wants those)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    item = getattr(value, "item", None)
    if callable(item) and type(value).__module__ == "numpy":
        return item()
    return copy.deepcopy(value)


def _check_dotted(dotted: str) -> list[str]:
    """Split a dotted override key, checking it names a key or table of the config."""
    parts = dotted.split(".")
    if not dotted or any(not part for part in parts):
        message = f"override key '{dotted}' is not a dotted key like 'system.layers'"
        raise ConfigError(message, [(dotted, message)])
    for depth in range(len(parts)):
        table = tuple(parts[:depth])
        if table not in _TABLES:
            parent = ".".join(table)
            message = f"unknown key '{dotted}' ({parent} is a value, not a table)"
            raise ConfigError(message, [(dotted, message)])
        fields = _TABLES[table].model_fields
        if parts[depth] not in fields:
            message = (f"unknown key '{'.'.join(parts[: depth + 1])}' "
                       f"(allowed: {', '.join(fields)})")
            raise ConfigError(message, [(dotted, message)])
    return parts


def _set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    parts = _check_dotted(dotted)
    node = data
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if not isinstance(child, dict):
            # The key names a table that an earlier override made a plain value.
            if part in node:
                where = ".".join(parts[:depth + 1])
                message = (f"{where} = {child!r}: is a table of the config; cannot also set "
                           f"{dotted}")
                raise ConfigError(message, [(where, message)])
            child = node[part] = {}
        node = child
    leaf = parts[-1]
    section = ".".join(parts[:-1])
    for table, first, second in _EXCLUSIVE:
        if section == table and leaf in (first, second):
            node.pop(second if leaf == first else first, None)
    node[leaf] = value
