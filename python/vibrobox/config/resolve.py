"""Resolution: the numbers the engine needs, derived from a config (number of disks, lid
height, run lengths in seconds, snapshot times, the restitution laws), and the checks that
involve several keys (the disks fit in the box, the lid clears the piston, ...).

:func:`resolve` runs the steps in order, each a function named after what it derives; the first
problem found raises a :class:`~vibrobox.errors.ConfigError` naming its key, except for a box
without a piston, whose problems (a piston amplitude, run lengths or sampling given in periods,
the lengths in seconds missing) are all reported together in one ConfigError. The result is a
frozen :class:`Resolved` record kept with the config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from vibrobox.config.limits import (
    CONFIG_VERSION,
    DEFAULT_LAYERS,
    DEFAULT_LID_GAP,
    DEFAULT_MEASURE_PERIODS,
    DEFAULT_SAMPLES_PER_PERIOD,
    DEFAULT_WARMUP_PERIODS,
    ENGINE_LIMITS,
    EXCLUSIVE,
    MAX_AREA_FRACTION,
    MAX_PARTICLES,
    MAX_SAMPLES,
    MAX_VOLUME_FRACTION,
    PISTON_BOXES,
)
from vibrobox.config.messages import fmt_num, missing, problem
from vibrobox.errors import ConfigError

if TYPE_CHECKING:
    from pydantic import BaseModel

    from vibrobox.config.schema import CollisionsConfig, Config, LawOverride

__all__ = ["MAX_FRAME_DISKS", "MAX_FRAMES", "Resolved", "frame_times", "resolve",
           "snapshot_times"]

#: At most this many snapshots over a run (the engine keeps every one in memory until the end,
#: and each is one file).
MAX_FRAMES = 100_000
#: At most this many disk states over all snapshots together (snapshots x N): about 2 GB in
#: the engine's memory and 5 GB of VTK files.
MAX_FRAME_DISKS = 50_000_000


@dataclass(frozen=True)
class Resolved:
    """The numbers derived from a config (all SI).

    Attributes:
        particles: number of disks N (spheres in 3D).
        layers: n = N d / L (2D), n = N d^2 / (L_x L_y) (3D).
        rest_height: h0 = n d [m] (N d^2 / L in 2D, N d^3 / (L_x L_y) in 3D).
        height: lid height h above the piston's highest position (piston-lid), or box height
            (walls, periodic); with the open top (piston) the top of the region the particles
            start in and of the cell grid [m].
        has_piston: whether the floor moves (piston-lid or piston boundary, amplitude > 0).
        amplitude: effective peak-to-peak amplitude (0 without a piston) [m].
        period: piston period T = 1/f, or None without a piston [s].
        area_fraction: area fraction of the disks between the piston's lowest position and the
            lid; in 3D the volume fraction of the spheres there (also :attr:`volume_fraction`).
        warmup_seconds, measure_seconds, sample_interval: run lengths and sampling [s].
        phase_bins: phase bins for phase-resolved averages (0: none).
        snapshot_times: the simulated times at which snapshots are taken [s].
        pair_law, piston_law, lid_law: the restitution laws, in the engine's form.
        pair_tangential, piston_tangential, lid_tangential: tangential restitutions.
        dimensions: 2 or 3.
        depth: the box depth L_y in 3D [m], None in 2D.
        waveform: the piston's waveform, ``two-parabola`` or ``sine``.
        species: a mixture's species, each ``{name, particles, diameter, mass}`` in the order
            listed (names filled in); empty for one species.
        smallest_diameter, largest_diameter: of all particles [m] (the one diameter unless a
            mixture).
        piston_speed: the piston's peak speed V (4 A f two-parabola, pi A f sine; 0 without a
            piston) [m/s].
        piston_acceleration: its peak acceleration (16 A f^2 two-parabola, (A/2)(2 pi f)^2
            sine; Gamma = this / g) [m/s^2].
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
    dimensions: int = 2
    depth: float | None = None
    waveform: str = "two-parabola"
    side_law: dict[str, Any] | None = None
    side_tangential: float = -1.0
    initial_from: str | None = None
    initial_from_sha256: str | None = None
    piston_speed: float = 0.0
    piston_acceleration: float = 0.0
    species: tuple[dict[str, Any], ...] = ()
    smallest_diameter: float = 0.0
    largest_diameter: float = 0.0

    def particle_diameters(self, diameter: float) -> list[float]:
        """Every particle's diameter, in the engine's numbering (species by species);
        ``diameter`` is system.diameter, the one diameter unless a mixture."""
        if not self.species:
            return [diameter] * self.particles
        return [sp["diameter"] for sp in self.species for _ in range(sp["particles"])]

    def particle_species(self) -> list[int]:
        """Every particle's species index (0 for one species), in the engine's numbering."""
        if not self.species:
            return [0] * self.particles
        return [k for k, sp in enumerate(self.species) for _ in range(sp["particles"])]

    @property
    def volume_fraction(self) -> float | None:
        """The spheres' volume fraction at rest (3D), None in 2D."""
        return self.area_fraction if self.dimensions == 3 else None

    @property
    def end_time(self) -> float:
        """Warm-up plus measurement [s]."""
        return self.warmup_seconds + self.measure_seconds


@dataclass(frozen=True)
class _Disks:
    particles: int
    layers: float
    key: str  # the key that set N, for messages
    value: Any
    rest_height: float = 0.0
    species: tuple[dict[str, Any], ...] = ()
    # Σ N π d² / 4 (2D) or Σ N π d³ / 6 (3D): the particles' area or volume.
    size: float = 0.0
    smallest: float = 0.0
    largest: float = 0.0


@dataclass(frozen=True)
class _Height:
    height: float
    key: str
    value: Any


@dataclass(frozen=True)
class _Piston:
    amplitude: float
    has_piston: bool
    period: float | None
    no_piston: str  # why there is no piston, for messages


def resolve(cfg: Config) -> Resolved:
    """Derive the engine's numbers from a config and check what involves several keys."""
    _check_version_and_pairs(cfg)
    depth = _depth(cfg, _largest_diameter(cfg))
    disks = _disks(cfg, depth)
    height = _height(cfg, disks.rest_height, disks.largest)
    piston = _piston(cfg)
    _check_without_piston(cfg, piston)
    _check_open_top(cfg, height.height, piston.amplitude)
    area_fraction = _area_fraction(cfg, disks, height.height, piston.amplitude, depth)
    warmup_seconds = _run_seconds(cfg, piston, "warmup_periods", "warmup_seconds",
                                  DEFAULT_WARMUP_PERIODS)
    measure_seconds = _run_seconds(cfg, piston, "measure_periods", "measure_seconds",
                                   DEFAULT_MEASURE_PERIODS)
    sample_interval, phase_bins = _sampling(cfg, piston, warmup_seconds + measure_seconds)
    _check_blocks(cfg, measure_seconds, sample_interval)
    _check_observers(cfg, phase_bins)
    snapshots = _snapshots(cfg, piston, disks.particles, warmup_seconds, measure_seconds)
    c = cfg.collisions
    pair_law, pair_t = _law(c, None)
    piston_law, piston_t = _law(c, c.piston)
    lid_law, lid_t = _law(c, c.lid)
    side_law, side_t = _side_walls(cfg)
    start = _initial_from(cfg)
    return Resolved(
        particles=disks.particles, layers=disks.layers,
        rest_height=disks.rest_height, height=height.height,
        species=disks.species, smallest_diameter=disks.smallest,
        largest_diameter=disks.largest,
        has_piston=piston.has_piston, amplitude=float(piston.amplitude), period=piston.period,
        area_fraction=area_fraction, warmup_seconds=warmup_seconds,
        measure_seconds=measure_seconds, sample_interval=sample_interval, phase_bins=phase_bins,
        snapshot_times=snapshots, pair_law=pair_law, piston_law=piston_law,
        lid_law=lid_law, pair_tangential=pair_t, piston_tangential=piston_t,
        lid_tangential=lid_t, dimensions=cfg.system.dimensions, depth=depth,
        waveform=cfg.piston.waveform, side_law=side_law, side_tangential=side_t,
        initial_from=start[0], initial_from_sha256=start[1],
        **_piston_peaks(cfg, piston),
    )


def _initial_from(cfg: Config) -> tuple[str | None, str | None]:
    """Where ``initial.from`` takes the starting state: the file (absolute) and its SHA-256,
    which must match ``initial.from_sha256`` when that is given."""
    from vibrobox.io.state import sha256_of, state_file

    i = cfg.initial
    if i.from_ is None:
        if i.from_sha256 is not None:
            raise problem("initial.from_sha256", i.from_sha256, "only with initial.from")
        return None, None
    path = state_file(i.from_)
    digest = sha256_of(path)
    if i.from_sha256 is not None and i.from_sha256 != digest:
        raise problem("initial.from_sha256", i.from_sha256,
                      f"{path} has SHA-256 {digest}: the file changed since it was recorded")
    return str(path), digest


def _side_walls(cfg: Config) -> tuple[dict[str, Any] | None, float]:
    """The side walls' law and tangential restitution ([collisions.walls] over [collisions]),
    or (None, -1) for a box periodic across; boundary.y = "walls" needs a 3D box."""
    b = cfg.boundary
    if b.y != "periodic" and cfg.system.dimensions == 2:
        raise problem("boundary.y", b.y, 'a 2D box has no y axis; give it only with '
                                         'system.dimensions = 3 (or use boundary.x)')
    if b.x == "periodic" and b.y == "periodic":
        return None, -1.0
    return _law(cfg.collisions, cfg.collisions.walls)


def _exclusive(table: BaseModel, section: str, first: str, second: str) -> None:
    if getattr(table, first) is not None and getattr(table, second) is not None:
        raise problem(f"{section}.{second}", getattr(table, second),
                      f"give either {section}.{first} or {section}.{second}, not both")


def _check_version_and_pairs(cfg: Config) -> None:
    """The format version; at most one key of each exclusive pair; the engine's counter width."""
    if cfg.version != CONFIG_VERSION:
        raise problem("version", cfg.version,
                      f"must be {CONFIG_VERSION} (the config format this vibrobox reads)")
    for section, first, second in EXCLUSIVE:
        _exclusive(getattr(cfg, section), section, first, second)
    if cfg.run.watchdog_events > 2**63:
        # The engine counts events in 64 bits.
        raise problem("run.watchdog_events", cfg.run.watchdog_events, "must be at most 2^63")


def _largest_diameter(cfg: Config) -> float:
    """The largest particle diameter: system.diameter, or the largest species'."""
    if cfg.species:
        return max(sp.diameter for sp in cfg.species)
    return cfg.system.diameter


def _depth(cfg: Config, largest: float) -> float | None:
    """The box depth L_y: system.depth, or the width, in 3D; None in 2D (where giving it is an
    error). It must hold 3 of the largest particles across."""
    s = cfg.system
    if s.dimensions == 2:
        if s.depth is not None:
            raise problem("system.depth", s.depth, "a 2D box has no depth; give it only with "
                                                   "system.dimensions = 3")
        return None
    depth = float(s.depth if s.depth is not None else s.width)
    if depth < 3 * largest:
        key = "system.depth" if s.depth is not None else "system.width"
        raise problem(key, depth, f"gives a box depth L_y = {fmt_num(depth)} m; must be >= 3 "
                                  f"diameters ({fmt_num(3 * largest)} m)")
    return depth


def _disks(cfg: Config, depth: float | None) -> _Disks:
    """N and n from whichever of system.particles and system.layers is given: n = N d / L in
    2D, n = N d^2 / (L_x L_y) in 3D (``depth`` = L_y)."""
    s = cfg.system
    if cfg.species:
        return _mixture(cfg, depth)
    # The layer's cross-section in units of d: L / d in 2D, L_x L_y / d^2 in 3D.
    across = s.width / s.diameter
    if depth is not None:
        across *= depth / s.diameter
    formula = ("layers * width / diameter" if depth is None
               else "layers * width * depth / diameter^2")
    what = "disks" if depth is None else "spheres"
    if s.particles is not None:
        disks = _Disks(particles=s.particles, layers=s.particles / across,
                       key="system.particles", value=s.particles)
    else:
        layers = s.layers if s.layers is not None else DEFAULT_LAYERS
        count = layers * across
        if not math.isfinite(count) or count > MAX_PARTICLES:
            raise problem("system.layers", layers,
                          f"gives N = {formula} = {count:.3g} {what}; "
                          f"at most {MAX_PARTICLES:.0e} are allowed")
        particles = round_half_up(count)
        if particles < 1:
            raise problem("system.layers", layers,
                          f"gives N = round({formula}) = {particles} {what}; "
                          f"must give at least 1")
        disks = _Disks(particles=particles, layers=layers, key="system.layers", value=layers)
    if s.width < 3 * s.diameter:
        raise problem("system.width", s.width,
                      f"must be >= 3 diameters ({fmt_num(3 * s.diameter)} m)")
    if depth is None:
        size = disks.particles * math.pi * 0.25 * s.diameter * s.diameter
    else:
        size = disks.particles * (math.pi / 6) * s.diameter ** 3
    return _Disks(particles=disks.particles, layers=disks.layers, key=disks.key,
                  value=disks.value, rest_height=disks.layers * s.diameter, size=size,
                  smallest=s.diameter, largest=s.diameter)


#: The keys of [system] a mixture's species replace.
_SPECIES_KEYS = ("particles", "layers", "diameter", "mass")


def _mixture(cfg: Config, depth: float | None) -> _Disks:
    """N, n and h0 of a mixture ([[species]]): N = Σ N_s; h0 = Σ N_s d_s² / L (2D) or
    Σ N_s d_s³ / (L_x L_y) (3D), the height the species would fill as layers of their own;
    n = Σ N_s d_s / L (2D) or Σ N_s d_s² / (L_x L_y) (3D), their layers. Each species needs a
    name of its own (the default: species1, species2, ...)."""
    s = cfg.system
    assert cfg.species
    for key in _SPECIES_KEYS:
        if key in s.model_fields_set:
            raise problem(f"system.{key}", getattr(s, key),
                          "not with [[species]]: each species gives its own particles, "
                          "diameter and mass")
    cross = s.width if depth is None else s.width * depth
    dim = 2 if depth is None else 3
    species: list[dict[str, Any]] = []
    for k, sp in enumerate(cfg.species):
        name = sp.name if sp.name is not None else f"species{k + 1}"
        if not name or any(c in name for c in " .[]") or name.endswith("_err"):
            raise problem(f"species.{k}.name", name,
                          "must be a non-empty name without spaces, dots or brackets, not "
                          "ending in _err (the summary's mean_height.NAME_err is its error)")
        if any(other["name"] == name for other in species):
            raise problem(f"species.{k}.name", name, "each species needs a name of its own")
        species.append({"name": name, "particles": sp.particles, "diameter": sp.diameter,
                        "mass": sp.mass})
    particles = sum(sp["particles"] for sp in species)
    if particles > MAX_PARTICLES:
        raise problem("species", particles,
                      f"{particles} particles in all; at most {MAX_PARTICLES:.0e} are allowed")
    smallest = min(sp["diameter"] for sp in species)
    largest = max(sp["diameter"] for sp in species)
    if s.width < 3 * largest:
        raise problem("system.width", s.width,
                      f"must be >= 3 of the largest diameters ({fmt_num(3 * largest)} m)")
    ratio = ENGINE_LIMITS["size_ratio"]["max"]
    if largest > ratio * smallest:
        raise problem("species", f"diameters {fmt_num(smallest)} to {fmt_num(largest)} m",
                      f"the largest diameter may be at most {fmt_num(ratio)} times the smallest")
    layers = sum(sp["particles"] * sp["diameter"] ** (dim - 1) for sp in species) / cross
    rest = sum(sp["particles"] * sp["diameter"] ** dim for sp in species) / cross
    shape = math.pi * 0.25 if dim == 2 else math.pi / 6
    size = shape * sum(sp["particles"] * sp["diameter"] ** dim for sp in species)
    return _Disks(particles=particles, layers=layers, key="species", value=f"{len(species)} "
                  "species", rest_height=rest, species=tuple(species), size=size,
                  smallest=smallest, largest=largest)


def _height(cfg: Config, rest_height: float, diameter: float) -> _Height:
    """The lid (or box) height from boundary.height or h0 + boundary.lid_gap."""
    b = cfg.boundary
    if b.height is not None:
        h = _Height(height=b.height, key="boundary.height", value=b.height)
    else:
        gap = b.lid_gap if b.lid_gap is not None else DEFAULT_LID_GAP
        h = _Height(height=rest_height + gap, key="boundary.lid_gap", value=gap)
    if b.z == "periodic" and not h.height >= 3 * diameter:
        raise problem(h.key, h.value, f"gives a box height h = {fmt_num(h.height)} m; must be at "
                                      f"least 3 diameters ({fmt_num(3 * diameter)} m) when "
                                      f"periodic in z")
    if not h.height >= diameter:
        where = ("puts the lid at h = h0 + lid_gap" if h.key == "boundary.lid_gap"
                 else "puts the lid at h")
        where += f" = {fmt_num(h.height)} m"
        above = ("above the piston's highest position" if b.z in PISTON_BOXES
                 else "above the bottom of the box")
        raise problem(h.key, h.value, f"{where} {above}; must be at least one diameter "
                                      f"({fmt_num(diameter)} m)")
    return h


def _check_open_top(cfg: Config, height: float, amplitude: float) -> None:
    """The open top (boundary.z = piston) needs gravity to bring the particles back; a given
    ``output.profile_height`` lies above the bottom of the box (the piston's lowest position, or
    the floor) and, in a box with a top, no higher than the lid (the box's top)."""
    b, top = cfg.boundary, cfg.output.profile_height
    if b.z == "piston" and not cfg.system.gravity > 0:
        raise problem("system.gravity", cfg.system.gravity,
                      'must be > 0 when boundary.z = "piston": nothing else brings a particle '
                      "back through the open top")
    if top is None:
        return
    bottom = -amplitude if b.z in PISTON_BOXES else 0.0
    if b.z == "piston":
        if not top > bottom:
            raise problem("output.profile_height", top,
                          f"must be above the bottom of the box, z = {fmt_num(bottom)} m (the "
                          f"piston's lowest position)")
    elif not bottom < top <= height:
        raise problem("output.profile_height", top,
                      f"must lie in the box: above its bottom, z = {fmt_num(bottom)} m, and at "
                      f"most the {'lid' if b.z == 'piston-lid' else 'box'} height "
                      f"h = {fmt_num(height)} m")


def _piston(cfg: Config) -> _Piston:
    """The effective amplitude (0 for a box without a piston) and the period."""
    b, p = cfg.boundary, cfg.piston
    # A box of another kind with an amplitude is refused by _check_without_piston.
    amplitude = p.amplitude if b.z in PISTON_BOXES else 0.0
    if amplitude > 0 and not p.frequency > 0:
        raise problem("piston.frequency", p.frequency, "must be > 0 when piston.amplitude > 0")
    has_piston = amplitude > 0
    no_piston = (f'there is no piston (boundary.z = "{b.z}")' if b.z not in PISTON_BOXES
                 else "there is no piston (piston.amplitude = 0)")
    return _Piston(amplitude=amplitude, has_piston=has_piston,
                   period=1.0 / p.frequency if has_piston else None, no_piston=no_piston)


def _piston_peaks(cfg: Config, piston: _Piston) -> dict[str, float]:
    """The piston's peak speed V and peak acceleration for its waveform (0 without one)."""
    a, f = piston.amplitude, cfg.piston.frequency
    if not piston.has_piston:
        return {"piston_speed": 0.0, "piston_acceleration": 0.0}
    if cfg.piston.waveform == "sine":  # z = -(A/2)(1 + cos 2 pi f t)
        return {"piston_speed": math.pi * a * f,
                "piston_acceleration": 0.5 * a * (2 * math.pi * f) ** 2}
    return {"piston_speed": 4 * a * f, "piston_acceleration": 16 * a * f**2}


def _check_without_piston(cfg: Config, piston: _Piston) -> None:
    """A box without a piston has no period: its run lengths and sampling must be given in
    seconds, and a box other than piston-lid takes no amplitude. Every such problem at once."""
    if piston.has_piston:
        return
    b, p, run = cfg.boundary, cfg.piston, cfg.run
    found: list[ConfigError] = []
    if b.z not in PISTON_BOXES and "amplitude" in p.model_fields_set and p.amplitude != 0:
        found.append(problem("piston.amplitude", p.amplitude,
                             f'must be 0 (or left out) when boundary.z = "{b.z}": '
                             f"that box has no piston"))
    for periods_key, seconds_key in (("warmup_periods", "warmup_seconds"),
                                     ("measure_periods", "measure_seconds")):
        if getattr(run, seconds_key) is not None:
            continue
        if getattr(run, periods_key) is not None:
            found.append(problem(f"run.{periods_key}", getattr(run, periods_key),
                                 f"{piston.no_piston}, so give the length in seconds: "
                                 f"run.{seconds_key}"))
        else:
            found.append(missing(f"run.{seconds_key}",
                                 f"{piston.no_piston}, so run lengths are given in seconds"))
    if run.sample_interval is None:
        if run.samples_per_period is not None:
            found.append(problem("run.samples_per_period", run.samples_per_period,
                                 f"{piston.no_piston}, so give the sampling in seconds: "
                                 f"run.sample_interval"))
        else:
            found.append(missing("run.sample_interval",
                                 f"{piston.no_piston}, so sampling is given in seconds"))
    if found:
        problems = [item for error in found for item in error.problems]
        raise ConfigError("\n".join(message for _, message in problems), problems)


def _area_fraction(cfg: Config, disks: _Disks, height: float, amplitude: float,
                   depth: float | None) -> float:
    """The area fraction at rest, checked against :data:`MAX_AREA_FRACTION`; in 3D (``depth``
    given) the volume fraction, checked against :data:`MAX_VOLUME_FRACTION`."""
    s = cfg.system
    if depth is not None:
        volume = s.width * depth * (height + amplitude)
        fraction = disks.size / volume
        if not fraction < MAX_VOLUME_FRACTION:
            raise problem(disks.key, disks.value,
                          f"{disks.particles} spheres would fill a volume fraction "
                          f"{fraction:.3g} of the box between the piston's lowest position and "
                          f"the lid ({fmt_num(s.width)} m x {fmt_num(depth)} m x "
                          f"{fmt_num(height + amplitude)} m); must be < {MAX_VOLUME_FRACTION}")
        return fraction
    region = s.width * (height + amplitude)
    # The engine's expression, operation for operation, so the two agree at the bound itself.
    area_fraction = disks.size / region
    if not area_fraction < MAX_AREA_FRACTION:
        raise problem(disks.key, disks.value,
                      f"{disks.particles} disks would cover an area fraction "
                      f"{area_fraction:.3g} of the box between the piston's lowest position and "
                      f"the lid ({fmt_num(s.width)} m x {fmt_num(height + amplitude)} m); "
                      f"must be < {MAX_AREA_FRACTION}")
    return area_fraction


def _run_seconds(cfg: Config, piston: _Piston, periods_key: str, seconds_key: str,
                 default_periods: float) -> float:
    """A run length in seconds, from run.*_seconds or run.*_periods (which need a piston)."""
    run = cfg.run
    given_seconds = getattr(run, seconds_key)
    given_periods = getattr(run, periods_key)
    if given_seconds is not None:
        return float(given_seconds)
    if not piston.has_piston:
        if given_periods is not None:
            raise problem(f"run.{periods_key}", given_periods,
                          f"{piston.no_piston}, so give the length in seconds: "
                          f"run.{seconds_key}")
        raise missing(f"run.{seconds_key}", f"{piston.no_piston}, so run lengths are given in "
                                            f"seconds")
    periods = given_periods if given_periods is not None else default_periods
    return float(periods) / cfg.piston.frequency


def _sampling(cfg: Config, piston: _Piston, end_time: float) -> tuple[float, int]:
    """The sample interval and the number of phase bins (0 when sampling is in seconds)."""
    run = cfg.run
    if run.sample_interval is not None:
        sample_interval, phase_bins = float(run.sample_interval), 0
    elif piston.has_piston:
        spp = run.samples_per_period or DEFAULT_SAMPLES_PER_PERIOD
        sample_interval, phase_bins = 1.0 / (cfg.piston.frequency * spp), spp
    elif run.samples_per_period is not None:
        raise problem("run.samples_per_period", run.samples_per_period,
                      f"{piston.no_piston}, so give the sampling in seconds: "
                      f"run.sample_interval")
    else:
        raise missing("run.sample_interval",
                      f"{piston.no_piston}, so sampling is given in seconds")
    if end_time / sample_interval > MAX_SAMPLES:
        key = "run.sample_interval" if run.sample_interval is not None else "run.samples_per_period"
        raise problem(key, run.sample_interval or run.samples_per_period or
                      DEFAULT_SAMPLES_PER_PERIOD,
                      f"gives more than {MAX_SAMPLES:.0e} samples over the run; sample less often")
    return sample_interval, phase_bins


def _check_blocks(cfg: Config, measure_seconds: float, sample_interval: float) -> None:
    """Every block of the measurement holds at least one sample."""
    samples = math.floor(measure_seconds / sample_interval * (1 + 1e-12))
    if cfg.run.blocks > samples:
        raise problem("run.blocks", cfg.run.blocks,
                      f"the measurement holds only {samples} samples; must be <= {samples}")


def _check_observers(cfg: Config, phase_bins: int) -> None:
    """The velocity histograms' keys only with ``output.velocity_histograms``; ``output.fields``
    two numbers of cells within the engine's bounds, and no more sums (cells times blocks and
    phase bins) than the engine allows."""
    o = cfg.output
    if not o.velocity_histograms:
        for name in ("velocity_bands", "velocity_bins"):
            if name in o.model_fields_set:
                raise problem(f"output.{name}", getattr(o, name),
                              "applies to the velocity histograms: give it with "
                              "output.velocity_histograms = true")
    if o.fields is None:
        return
    if len(o.fields) != 2:
        raise problem("output.fields", o.fields, "must be two numbers of cells, [nx, nz] (in "
                                                 "3D the fields are averaged over y)")
    bound = ENGINE_LIMITS["fields"]
    lo, hi = int(bound["min"]), int(bound["max"])
    if any(not lo <= n <= hi for n in o.fields):
        raise problem("output.fields", o.fields,
                      f"each number of cells must be in {lo} ... {hi}")
    cells = o.fields[0] * o.fields[1]
    most = int(ENGINE_LIMITS["field_sums"]["max"])
    if cells * (cfg.run.blocks + phase_bins + 1) > most:
        raise problem("output.fields", o.fields,
                      f"{cells} cells times (run.blocks = {cfg.run.blocks} + {phase_bins} phase "
                      f"bins + 1) must be at most {most}: use fewer cells")


def _law(table: CollisionsConfig, override: LawOverride | None) -> tuple[dict[str, Any], float]:
    """A wall's restitution law in the engine's form, and its tangential restitution."""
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


def round_half_up(x: float) -> int:
    """``x`` rounded to the nearest integer, halves up."""
    return int(math.floor(x + 0.5))


def snapshot_times(count: int, warmup: float, measure: float,
                    frequency: float | None, *,
                    window: str = "the measurement") -> tuple[float, ...]:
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
        raise problem("output.snapshots", count,
                       f"{window} contains only {max(available, 0)} lowest points of the "
                       f"piston (one per period); must be <= {max(available, 0)}")
    if count == 1:
        periods = [last]
    else:
        periods = [round_half_up(first + (last - first) * k / (count - 1))
                   for k in range(count)]
    return tuple(min(max(m / frequency, warmup), end) for m in periods)


def frame_times(interval: float, start: float, end: float) -> tuple[float, ...]:
    """The times k * ``interval`` (k = 0, 1, ...; on the grid from t = 0, like the samples)
    that lie in [``start``, ``end``], the ends included (within a relative 1e-9 of a step)."""
    eps = 1e-9
    first = math.ceil(start / interval - eps)
    last = math.floor(end / interval + eps)
    return tuple(min(max(k * interval, start), end) for k in range(first, last + 1))


def _snapshots(cfg: Config, piston: _Piston, particles: int, warmup: float,
               measure: float) -> tuple[float, ...]:
    """The snapshot times from whichever of output.snapshots, output.snapshot_interval and
    output.frames_per_period is given (at most one), over the measurement or, with
    output.snapshot_warmup, the whole run; checked against :data:`MAX_FRAMES` and
    :data:`MAX_FRAME_DISKS`."""
    o = cfg.output
    given = [(key, getattr(o, name)) for key, name in (
        ("output.snapshots", "snapshots"), ("output.snapshot_interval", "snapshot_interval"),
        ("output.frames_per_period", "frames_per_period"))
        if getattr(o, name) not in (None, 0)]
    if len(given) > 1:
        names = " and ".join(f"{key} = {fmt_num(value)}" for key, value in given)
        raise problem(given[1][0], given[1][1],
                      f"give at most one of output.snapshots, output.snapshot_interval and "
                      f"output.frames_per_period (given: {names})")
    start, end = (0.0 if o.snapshot_warmup else warmup), warmup + measure
    window = "the run" if o.snapshot_warmup else "the measurement"
    interval: float | None = None
    value: float
    if o.frames_per_period is not None:
        if not piston.has_piston:
            raise problem("output.frames_per_period", o.frames_per_period,
                          f"{piston.no_piston}, so there is no period: give "
                          f"output.snapshot_interval in seconds instead")
        assert piston.period is not None
        key, value = "output.frames_per_period", o.frames_per_period
        interval = piston.period / o.frames_per_period
    elif o.snapshot_interval is not None:
        key, value = "output.snapshot_interval", o.snapshot_interval
        interval = float(o.snapshot_interval)
    else:
        key, value = "output.snapshots", o.snapshots
    count = (end - start) / interval + 1 if interval is not None else float(o.snapshots)
    if not count <= MAX_FRAMES:
        raise problem(key, value, f"gives {count:.4g} snapshots over {window}; at most "
                                  f"{MAX_FRAMES} are allowed")
    if interval is not None:
        times = frame_times(interval, start, end)
    else:
        times = snapshot_times(o.snapshots, start, end - start,
                               cfg.piston.frequency if piston.has_piston else None,
                               window=window)
    if len(times) > MAX_FRAMES:
        raise problem(key, value, f"gives {len(times)} snapshots over {window}; at most "
                                  f"{MAX_FRAMES} are allowed")
    if o.movie and not times:
        raise problem("output.movie", True, "a movie is drawn from the snapshots, and this "
                                            "config takes none: give output.frames_per_period "
                                            "(or output.snapshot_interval, or output.snapshots)")
    if len(times) * particles > MAX_FRAME_DISKS:
        raise problem(key, value, f"gives {len(times)} snapshots of {particles} disks, "
                                  f"{len(times) * particles:.3g} disk states; at most "
                                  f"{MAX_FRAME_DISKS:.0e} are allowed (fewer snapshots, or "
                                  f"fewer disks)")
    return times
