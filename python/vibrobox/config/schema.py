"""The config file's schema: one frozen, strict pydantic model per TOML table, and
:class:`Config`, which remembers the keys it was given and writes itself out in full.

Each table forbids unknown keys and coercion, so an unknown key or a value of the wrong type is
an error, never silently ignored. Validation ends by resolving the config
(:func:`vibrobox.config.resolve.resolve`), so a :class:`Config` that exists is valid."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, model_validator

from vibrobox._compat import tomllib
from vibrobox._version import __version__
from vibrobox.config.limits import (
    CONFIG_VERSION,
    DEFAULT_LAYERS,
    DEFAULT_LID_GAP,
    DEFAULT_MEASURE_PERIODS,
    DEFAULT_SAMPLES_PER_PERIOD,
    DEFAULT_WARMUP_PERIODS,
    ENGINE_LIMITS,
    BoundaryKind,
    LawName,
    SideKind,
    Waveform,
    engine_bound,
)
from vibrobox.config.messages import allowed_text, config_error, fmt_num
from vibrobox.config.overrides import plain, set_dotted
from vibrobox.config.resolve import Resolved, resolve
from vibrobox.errors import ConfigError

__all__ = [
    "BoundaryConfig",
    "CollisionsConfig",
    "Config",
    "InitialConfig",
    "LawOverride",
    "OutputConfig",
    "PistonConfig",
    "RunConfig",
    "SpeciesConfig",
    "SystemConfig",
    "TABLES",
]


def _num(default: Any, description: str, *, gt: float | None = None, ge: float | None = None,
         lt: float | None = None, le: float | None = None) -> Any:
    """A numeric field whose allowed range is also kept as text for error messages."""
    return Field(default, description=description, gt=gt, ge=ge, lt=lt, le=le,
                 json_schema_extra={"allowed": allowed_text(gt, ge, lt, le)})


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class SystemConfig(_Table):
    """``[system]``: the particles (disks in 2D, spheres in 3D) and the box across."""

    layers: float | None = _num(None, "number of layers n = N d / L (2D), N d^2 / (L_x L_y) "
                                      "(3D) (default 2.0)", gt=0)
    particles: int | None = _num(None, "number of disks N (exclusive with layers)",
                                  **engine_bound("particles", integer=True))
    diameter: float = _num(0.002, "disk diameter d [m]", **engine_bound("diameter"))
    mass: float = _num(3e-5, "disk mass m [kg]", **engine_bound("mass"))
    width: float = _num(0.20, "box width L, periodic in x [m]", **engine_bound("width"))
    gravity: float = _num(9.8, "gravitational acceleration along -z [m/s^2]",
                          **engine_bound("gravity"))
    # The allowed dimensions are the engine's (`_core.limits()["dimensions"]`), defined once.
    dimensions: int = _num(2, "2 (disks in the x-z plane) or 3 (spheres)",
                           **engine_bound("dimensions", integer=True))
    # The engine's lower bound of depth is 0, its value in 2D; a depth given here is > 0.
    depth: float | None = _num(None, "box depth L_y, periodic in y, 3D only (default: width) [m]",
                               gt=0, **(engine_bound("depth", lower=False)
                                        if "depth" in ENGINE_LIMITS else {}))


class SpeciesConfig(_Table):
    """``[[species]]``: one species of a mixture (a list of tables, one per species). With
    species, ``system.particles``, ``layers``, ``diameter`` and ``mass`` are not given: each
    species gives its own. The species are numbered and placed (from the bottom up) in the
    order listed."""

    name: str | None = Field(None, description="what the summary and profiles call it "
                                                "(default species1, species2, ...)")
    particles: int = _num(..., "number of particles of this species",
                          **engine_bound("particles", integer=True))
    diameter: float = _num(..., "diameter [m]", **engine_bound("diameter"))
    mass: float = _num(..., "mass [kg]", **engine_bound("mass"))


class BoundaryConfig(_Table):
    """``[boundary]``: what closes the box in z, and along x (and y in 3D)."""

    z: BoundaryKind = Field("piston-lid", description="piston-lid, walls, periodic, or piston "
                                                     "(the piston and an open top, no lid)")
    x: SideKind = Field("periodic", description="periodic, or walls: side walls at x = 0 and "
                                                "x = L_x, with the law of collisions.walls")
    y: SideKind = Field("periodic", description="3D only: periodic, or walls at y = 0 and "
                                                "y = L_y")
    lid_gap: float | None = Field(None, description="h - h0 [m] (default 0.015)")
    height: float | None = _num(None, "lid height h, or box height; with boundary.z = piston "
                                      "the top of the region the particles start in and of the "
                                      "cell grid [m]", **engine_bound("height"))


class PistonConfig(_Table):
    """``[piston]``: the vibrating floor (boundary.z = piston-lid or piston only)."""

    amplitude: float = _num(0.025, "peak-to-peak amplitude A [m]", **engine_bound("amplitude"))
    frequency: float = _num(20.0, "frequency f [Hz]", **engine_bound("frequency"))
    waveform: Waveform = Field("two-parabola", description="piston motion: two-parabola or sine")


class LawOverride(_Table):
    """``[collisions.piston]`` / ``[collisions.lid]`` / ``[collisions.walls]`` (the side walls):
    any key given replaces the pair value."""

    law: LawName | None = Field(None, description="restitution law")
    r0: float | None = _num(None, "r(v0) of the McNamara-Falcon law", **engine_bound("r0"))
    v0: float | None = _num(None, "crossover speed v0 of the McNamara-Falcon law [m/s]",
                            **engine_bound("v0"))
    restitution: float | None = _num(None, "constant restitution", **engine_bound("restitution"))
    tangential_restitution: float | None = _num(
        None, "tangential restitution", **engine_bound("pair_tangential_restitution"))


class CollisionsConfig(_Table):
    """``[collisions]``: the restitution laws and the TC model."""

    law: LawName = Field("mcnamara-falcon", description="mcnamara-falcon or constant")
    r0: float = _num(0.95, "r(v0) of the McNamara-Falcon law", **engine_bound("r0"))
    v0: float = _num(0.3, "crossover speed v0 of the McNamara-Falcon law [m/s]",
                     **engine_bound("v0"))
    restitution: float = _num(0.95, "restitution when law = constant",
                              **engine_bound("restitution"))
    tangential_restitution: float = _num(-1.0, "tangential restitution r_t (-1: smooth)",
                                         **engine_bound("pair_tangential_restitution"))
    contact_time: float = _num(1e-5, "TC model contact time t_c [s] (0 disables)",
                               **engine_bound("contact_time"))
    piston: LawOverride = Field(default_factory=LawOverride)
    lid: LawOverride = Field(default_factory=LawOverride)
    walls: LawOverride = Field(default_factory=LawOverride)


class InitialConfig(_Table):
    """``[initial]``: the starting state."""

    # ``from`` is a Python keyword: the field is ``from_``, the key ``from``.
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True,
                              populate_by_name=True)

    speed: float = _num(0.5, "initial speed of every disk, random directions [m/s]",
                        **engine_bound("initial_speed"))
    from_: str | None = Field(None, alias="from", description=(
        "start from the last state of a finished run: its directory, its final_state.parquet "
        "or a checkpoint (.vbx); the same particles, this config's drive"))
    from_sha256: str | None = Field(None, description=(
        "SHA-256 of that state file; the resolved config records it, and a file that changed "
        "since is refused"))


class RunConfig(_Table):
    """``[run]``: how long to run and how often to sample."""

    # A length in periods has the bounds of the same length in seconds.
    warmup_periods: float | None = _num(None, "warm-up length in piston periods (default 50)",
                                        **engine_bound("warmup_seconds"))
    warmup_seconds: float | None = _num(None, "warm-up length [s]",
                                        **engine_bound("warmup_seconds"))
    measure_periods: float | None = _num(None, "measurement length in periods (default 200)",
                                         **engine_bound("measure_seconds"))
    measure_seconds: float | None = _num(None, "measurement length [s]",
                                         **engine_bound("measure_seconds"))
    # The samples per period are the engine's phase bins (0 there means none; here at least 1).
    samples_per_period: int | None = _num(None, "samples per piston period (default 32)", ge=1,
                                           **engine_bound("phase_bins", lower=False,
                                                          integer=True))
    sample_interval: float | None = _num(None, "time between samples [s]",
                                         **engine_bound("sample_interval"))
    blocks: int = _num(20, "blocks for the standard errors",
                       **engine_bound("blocks", integer=True))
    watchdog_events: int = _num(1_000_000, "watchdog: max events within watchdog_seconds",
                                **engine_bound("watchdog_events", integer=True))
    watchdog_seconds: float = _num(1e-9, "watchdog: simulated time window [s]",
                                   **engine_bound("watchdog_seconds"))


class OutputConfig(_Table):
    """``[output]``: what is recorded besides the summary and time series."""

    snapshots: int = _num(0, "number of snapshots at the piston's lowest points", ge=0)
    snapshot_interval: float | None = _num(None, "time between snapshots [s]", gt=0)
    frames_per_period: int | None = _num(None, "snapshots per piston period", ge=1)
    snapshot_warmup: bool = Field(False, description="take snapshots during the warm-up too")
    movie: bool = Field(False, description="render movie.mp4 from the snapshots after the run")
    snapshot_format: Literal["binary", "ascii"] = Field(
        "binary", description="VTK encoding of the snapshots: binary or ascii")
    profile_bins: int = _num(50, "height bins of the profiles",
                             **engine_bound("profile_bins", integer=True))
    profile_height: float | None = _num(
        None, "top z of the profiles' height range, shared by the velocity bands and the fields "
              "[m] (default: the lid, or the box's top; with boundary.z = piston the highest "
              "centre of the warm-up)")
    velocity_histograms: bool = Field(
        False, description="record velocities.parquet (velocity distributions) and the "
                           "kurtosis and Sonine a2 in the summary")
    velocity_bands: int = _num(4, "equal height bands of the velocity histograms",
                               **engine_bound("velocity_bands", integer=True))
    velocity_bins: int = _num(160, "bins of each velocity histogram",
                              **engine_bound("velocity_bins", integer=True))
    fields: list[int] | None = Field(
        None, description="cells [nx, nz] of the coarse-grained fields (fields.parquet; 3D: "
                          "averaged over y)")


#: The model of each table, by its dotted path, for error messages and overrides.
TABLES: dict[tuple[str, ...], type[BaseModel]] = {}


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
    species: list[SpeciesConfig] | None = Field(
        None, description="a mixture: one table per species (particles, diameter, mass, name)")
    boundary: BoundaryConfig = Field(default_factory=BoundaryConfig)
    piston: PistonConfig = Field(default_factory=PistonConfig)
    collisions: CollisionsConfig = Field(default_factory=CollisionsConfig)
    initial: InitialConfig = Field(default_factory=InitialConfig)
    run: RunConfig = Field(default_factory=RunConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)

    _resolved: Resolved = PrivateAttr()

    @model_validator(mode="after")
    def _check_and_resolve(self) -> Config:
        self._resolved = resolve(self)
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
            return cls.model_validate(plain(data))
        except ValidationError as exc:
            raise config_error(exc, TABLES) from None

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
            set_dotted(data, dotted, plain(value), TABLES)
        return Config.from_dict(data)

    # ----- output ---------------------------------------------------------------------------

    @property
    def resolved(self) -> Resolved:
        """The derived numbers (number of disks, lid height, run lengths, ...)."""
        return self._resolved

    def input_dict(self) -> dict[str, Any]:
        """The keys this config was given, as a nested dict (without ``vibrobox_version``)."""
        return self.model_dump(exclude_unset=True, exclude_none=True, by_alias=True,
                               exclude={"vibrobox_version"})

    def to_dict(self) -> dict[str, Any]:
        """The complete resolved config as a nested dict: every default filled in, one key of
        each exclusive pair (the one in use), the effective piston amplitude, and
        ``vibrobox_version``. Feeding it back to :meth:`from_dict` gives the same config."""
        r = self._resolved
        s, b, p, c, run = self.system, self.boundary, self.piston, self.collisions, self.run
        system: dict[str, Any]
        if r.species:
            # A mixture: the particles are the species'.
            system = {"width": s.width, "gravity": s.gravity}
        else:
            system = ({"particles": s.particles} if s.particles is not None
                      else {"layers": float(s.layers if s.layers is not None
                                            else DEFAULT_LAYERS)})
            system.update(diameter=s.diameter, mass=s.mass, width=s.width, gravity=s.gravity)
        if s.dimensions == 3:
            # Written in 3D only, so a 2D resolved config (and a sweep point's id) stays what it
            # was before 3D existed.
            system = {"dimensions": 3, **system, "depth": r.depth}
        boundary: dict[str, Any] = {"z": b.z}
        # Side walls are written only when there are some, so a periodic box's resolved config
        # (and a sweep point's id) stays what it was before they existed.
        for axis in ("x", "y"):
            if getattr(b, axis) != "periodic":
                boundary[axis] = getattr(b, axis)
        if b.height is not None:
            boundary["height"] = b.height
        else:
            boundary["lid_gap"] = b.lid_gap if b.lid_gap is not None else DEFAULT_LID_GAP
        collisions: dict[str, Any] = {
            "law": c.law, "r0": c.r0, "v0": c.v0, "restitution": c.restitution,
            "tangential_restitution": c.tangential_restitution, "contact_time": c.contact_time,
        }
        for name in ("piston", "lid", "walls"):
            given = getattr(c, name).model_dump(exclude_none=True)
            if given:
                collisions[name] = given
        run_table: dict[str, Any] = {}
        run_table.update(_pick(run, "warmup_periods", "warmup_seconds", r.has_piston,
                               DEFAULT_WARMUP_PERIODS))
        run_table.update(_pick(run, "measure_periods", "measure_seconds", r.has_piston,
                               DEFAULT_MEASURE_PERIODS))
        if run.sample_interval is not None:
            run_table["sample_interval"] = run.sample_interval
        else:
            run_table["samples_per_period"] = (run.samples_per_period
                                               or DEFAULT_SAMPLES_PER_PERIOD)
        run_table.update(blocks=run.blocks, watchdog_events=run.watchdog_events,
                         watchdog_seconds=run.watchdog_seconds)
        return {
            "vibrobox_version": __version__,
            "version": self.version,
            "seed": self.seed,
            "system": system,
            **({"species": [dict(sp) for sp in r.species]} if r.species else {}),
            "boundary": boundary,
            "piston": {"amplitude": r.amplitude, "frequency": p.frequency,
                       "waveform": p.waveform},
            "collisions": collisions,
            "initial": {"speed": self.initial.speed,
                        **({"from": r.initial_from, "from_sha256": r.initial_from_sha256}
                           if r.initial_from is not None else {})},
            "run": run_table,
            "output": _output_table(self.output),
        }

    def to_toml(self) -> str:
        """The complete resolved config as TOML text (see :meth:`to_dict`), headed by comments
        that list the derived numbers."""
        r = self._resolved
        lines = [
            "# vibrobox configuration, fully resolved: every default is written out.",
            f"# derived: N = {r.particles} disks, n = {fmt_num(r.layers)} layers, "
            f"h0 = {fmt_num(r.rest_height)} m, h = {fmt_num(r.height)} m, "
            f"area fraction {r.area_fraction:.3f}" if r.dimensions == 2 else
            f"# derived: 3D, N = {r.particles} spheres in {fmt_num(self.system.width)} m x "
            f"{fmt_num(r.depth or 0.0)} m, n = N d^2 / (L_x L_y) = {fmt_num(r.layers)} layers, "
            f"h0 = N d^3 / (L_x L_y) = {fmt_num(r.rest_height)} m, h = {fmt_num(r.height)} m, "
            f"volume fraction {r.area_fraction:.3f}",
            f"# derived: warm-up {fmt_num(r.warmup_seconds)} s, measurement "
            f"{fmt_num(r.measure_seconds)} s, sample interval {fmt_num(r.sample_interval)} s"
            + (f", period T = {fmt_num(r.period)} s" if r.period is not None else ""),
        ]
        if r.has_piston and (r.dimensions == 3 or self.piston.waveform != "two-parabola"):
            g = self.system.gravity
            lines.append(f"# derived: {self.piston.waveform} piston: peak speed V = "
                         f"{fmt_num(r.piston_speed)} m/s, peak acceleration "
                         f"{fmt_num(r.piston_acceleration)} m/s^2"
                         + (f", Gamma = {r.piston_acceleration / g:.4g}" if g else ""))
        if self.boundary.z == "piston" and self.output.profile_height is None:
            lines.append("# derived: open top: the profiles reach up to the highest centre of the "
                         "warm-up, reported as profile_height in summary.json")
        lines += _snapshot_comments(r)
        return "\n".join(lines) + "\n\n" + tomli_w.dumps(self.to_dict())

    def engine_config(self) -> dict[str, Any]:
        """The dict the engine takes (pass it as ``json.dumps(cfg.engine_config())``).

        The fields of engine v2 are sent only when they ask for something today's 2D engine
        does not do: ``dimensions`` (3) and ``depth`` in 3D, ``waveform`` for the sine. So the
        engine JSON of a 2D two-parabola config is byte for byte what it was before they
        existed (the recorded 2D traces' configs), and an engine without a feature refuses the
        config that needs it (it rejects unknown fields) instead of running something else;
        :func:`vibrobox.config.features.require_features` says so first, naming the key. The
        observers likewise: ``velocity_histograms``, ``velocity_bands`` and ``velocity_bins``
        only with ``output.velocity_histograms``, ``fields`` only with ``output.fields``."""
        r = self._resolved
        s, c = self.system, self.collisions
        extra: dict[str, Any] = {}
        if s.dimensions == 3:
            extra.update(dimensions=3, depth=r.depth)
        if self.piston.waveform != "two-parabola":
            extra["waveform"] = self.piston.waveform
        if r.side_law is not None:
            for axis in ("x", "y"):
                if getattr(self.boundary, axis) == "walls":
                    extra[f"boundary_{axis}"] = "walls"
            extra.update(side_law=dict(r.side_law), side_tangential_restitution=r.side_tangential)
        o = self.output
        if o.velocity_histograms:
            extra.update(velocity_histograms=True, velocity_bands=o.velocity_bands,
                         velocity_bins=o.velocity_bins)
        if o.fields is not None:
            extra["fields"] = list(o.fields)
        if o.profile_height is not None:
            extra["profile_height"] = o.profile_height
        # A mixture sends its species instead of one diameter and mass.
        particles: dict[str, Any] = (
            {"particles": r.particles, "species": [dict(sp) for sp in r.species]} if r.species
            else {"particles": r.particles, "diameter": s.diameter, "mass": s.mass})
        return {
            "seed": self.seed,
            **particles,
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
            **extra,
        }

    def engine_json(self) -> str:
        """:meth:`engine_config` as the JSON text the engine's constructor takes."""
        return json.dumps(self.engine_config())


_MODELS: dict[tuple[str, ...], type[BaseModel]] = {
    (): Config,
    ("system",): SystemConfig,
    ("species",): SpeciesConfig,
    ("boundary",): BoundaryConfig,
    ("piston",): PistonConfig,
    ("collisions",): CollisionsConfig,
    ("collisions", "piston"): LawOverride,
    ("collisions", "lid"): LawOverride,
    ("collisions", "walls"): LawOverride,
    ("initial",): InitialConfig,
    ("run",): RunConfig,
    ("output",): OutputConfig,
}
TABLES.update(_MODELS)


def _pick(run: RunConfig, periods_key: str, seconds_key: str, has_piston: bool,
          default_periods: float) -> dict[str, float]:
    if getattr(run, seconds_key) is not None:
        return {seconds_key: getattr(run, seconds_key)}
    value = getattr(run, periods_key)
    return {periods_key: float(value if value is not None else default_periods)}


def _output_table(o: OutputConfig) -> dict[str, Any]:
    """``[output]`` in full. The keys of snapshots at any time (``snapshot_interval``,
    ``frames_per_period``, ``snapshot_warmup``), ``movie``, the velocity histograms' and
    ``fields`` are written only when in use, so the resolved config (and the id of a sweep
    point) of a run that uses none of them stays what it was before they existed."""
    table: dict[str, Any] = {"snapshots": o.snapshots}
    if o.snapshot_interval is not None:
        table["snapshot_interval"] = o.snapshot_interval
    if o.frames_per_period is not None:
        table["frames_per_period"] = o.frames_per_period
    if o.snapshot_warmup:
        table["snapshot_warmup"] = True
    table.update(snapshot_format=o.snapshot_format, profile_bins=o.profile_bins)
    if o.profile_height is not None:
        table["profile_height"] = o.profile_height
    if o.movie:
        table["movie"] = True
    if o.velocity_histograms:
        table.update(velocity_histograms=True, velocity_bands=o.velocity_bands,
                     velocity_bins=o.velocity_bins)
    if o.fields is not None:
        table["fields"] = list(o.fields)
    return table


#: Up to this many snapshot times are listed one by one in the resolved config's comments.
_LISTED_TIMES = 12


def _snapshot_comments(r: Resolved) -> list[str]:
    """The resolved config's comment lines on the snapshot times: every time, or for many the
    count, the first and last times and the spacing."""
    times = r.snapshot_times
    if not times:
        return []
    if len(times) <= _LISTED_TIMES:
        return ["# derived: snapshot times [s] = " + ", ".join(fmt_num(t) for t in times)]
    step = (times[-1] - times[0]) / (len(times) - 1)
    return [f"# derived: {len(times)} snapshots from t = {fmt_num(times[0])} s to "
            f"{fmt_num(times[-1])} s, every {fmt_num(step)} s"]
