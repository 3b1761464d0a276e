//! The engine's resolved configuration: every quantity in SI units, every choice made.
//!
//! The user-facing config (TOML with `layers`, `lid_gap`, periods, …) lives in the Python
//! package, which resolves it into this struct (as JSON). The engine validates it again so that
//! no input, from any caller, can make it misbehave; its errors name the fields of this struct
//! (`diameter`, `pair_law.r0`), which the Python package maps to the user's dotted keys.

use crate::error::{Error, Result};
use crate::restitution::Restitution;
use serde::{Deserialize, Serialize};

/// What closes the box in z.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryZ {
    /// The paper's cell: the two-parabola piston below (surface in [−A, 0]), a fixed lid at
    /// z = `height` above the piston's highest position. Amplitude 0 gives a static floor at 0.
    PistonLid,
    /// Two fixed walls at z = 0 and z = `height`.
    Walls,
    /// Periodic in z with period `height`.
    Periodic,
    /// A piston below (either waveform, surface in [−A, 0]; amplitude 0 gives a static floor)
    /// and an open top: no lid, the particles fly as high as they are thrown. `height` is the
    /// top of the initial placement region and of the cell grid above the piston's highest
    /// position; particles above it are in the grid's top row, which is open upwards. Needs
    /// gravity > 0, which brings every particle back.
    Piston,
}

/// How the piston moves (SPEC §1 and §6): the waveform of its drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Waveform {
    /// Two joined parabolas (the paper's, SPEC §1): peak speed 4 A f, acceleration ±16 A f².
    #[default]
    TwoParabola,
    /// z_p(t) = −(A/2)(1 + cos 2πft) (SPEC §6): peak speed π A f, acceleration (A/2)(2πf)².
    Sine,
}

impl Waveform {
    /// The names a config may give, as its JSON spells them.
    pub const NAMES: [&'static str; 2] = ["two-parabola", "sine"];
}

/// What closes the box along a horizontal axis (x, or y in 3D).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BoundarySide {
    /// Periodic (the paper's box, and the default).
    #[default]
    Periodic,
    /// Two fixed side walls, at 0 and at the box's extent along the axis, with the law
    /// `side_law`.
    Walls,
}

fn is_periodic(b: &BoundarySide) -> bool {
    *b == BoundarySide::Periodic
}

/// How pair predictions find their candidates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Neighbours {
    /// Cell grid with cell-crossing events (cost per event independent of N).
    #[default]
    Cells,
    /// Every other disk: the O(N²) reference twin for differential tests.
    AllPairs,
}

/// One species of a mixture: `particles` particles of one diameter and mass (SPEC §6,
/// `[[species]]`). A config without species is one species given by `particles`, `diameter`
/// and `mass`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Species {
    /// What the user calls it (in the summary's and the profiles' species columns).
    #[serde(default)]
    pub name: String,
    /// Number of particles of this species.
    pub particles: usize,
    /// Diameter [m].
    pub diameter: f64,
    /// Mass [kg].
    pub mass: f64,
}

/// The most species a mixture may have (a particle's species is one byte).
pub const MAX_SPECIES: usize = 256;
/// The largest ratio of the largest to the smallest diameter of a mixture: a large intruder
/// looks for partners in a block of small cells as wide as its reach, whose size grows with
/// the ratio's cube in 3D.
pub const MAX_SIZE_RATIO: f64 = 20.0;

/// The resolved configuration of one simulation.
///
/// The JSON fields of engine v2 (SPEC §6), each with a default so that every older config
/// parses and runs unchanged:
/// - `dimensions`: 2 (disks in the (x, z) plane, the default) or 3 (spheres in a box
///   `width` × `depth` across, periodic in x and y, z up). Omitted from the JSON when 2.
/// - `depth`: L_y [m], the box's extent along y in 3D (required, > 0 and at least 3 diameters);
///   in 2D it must be absent or 0 (the default; omitted from the JSON when 0).
/// - `waveform`: the piston's drive, `"two-parabola"` (the default, omitted from the JSON) or
///   `"sine"`. It shapes a moving piston only: a static floor (amplitude 0) and the boxes
///   without a piston take either and ignore it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineConfig {
    /// Seed of the portable random generator (initial positions and velocities).
    pub seed: u64,
    /// Number of dimensions: 2 (disks) or 3 (spheres).
    #[serde(default = "two", skip_serializing_if = "is_two")]
    pub dimensions: u8,
    /// Box depth L_y [m] in 3D (periodic in y); 0 in 2D.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub depth: f64,
    /// Number of particles N (with `species`, their total).
    pub particles: usize,
    /// Particle diameter d [m] (absent, 0, with `species`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub diameter: f64,
    /// Particle mass m [kg] (absent, 0, with `species`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub mass: f64,
    /// The species of a mixture, in the order their particles are numbered (and placed, from
    /// the bottom up); empty (the default, omitted from the JSON) for one species given by
    /// `particles`, `diameter` and `mass`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub species: Vec<Species>,
    /// Box width L [m]; periodic in x.
    pub width: f64,
    /// Gravity g [m/s²], acting along −z.
    pub gravity: f64,
    /// What closes the box in z.
    pub boundary: BoundaryZ,
    /// What closes it along x (periodic by default; omitted from the JSON when periodic).
    #[serde(default, skip_serializing_if = "is_periodic")]
    pub boundary_x: BoundarySide,
    /// What closes it along y in 3D (periodic by default; omitted from the JSON when periodic).
    #[serde(default, skip_serializing_if = "is_periodic")]
    pub boundary_y: BoundarySide,
    /// Restitution law of the side walls (required when there are side walls; omitted from
    /// the JSON when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side_law: Option<Restitution>,
    /// Tangential restitution of disk–side wall collisions (−1 = smooth, the default).
    #[serde(default = "smooth", skip_serializing_if = "is_smooth")]
    pub side_tangential_restitution: f64,
    /// Lid height above the piston's highest position (piston-lid), or box height [m]; with the
    /// open top (piston), the top of the initial placement region and of the cell grid.
    pub height: f64,
    /// Piston peak-to-peak amplitude A [m] (piston-lid and piston only; 0 = static floor).
    #[serde(default)]
    pub amplitude: f64,
    /// Piston frequency f [Hz].
    #[serde(default)]
    pub frequency: f64,
    /// The piston's waveform.
    #[serde(default, skip_serializing_if = "is_two_parabola")]
    pub waveform: Waveform,
    /// Restitution law of disk–disk collisions.
    pub pair_law: Restitution,
    /// Restitution law of disk–piston (or bottom wall) collisions.
    pub piston_law: Restitution,
    /// Restitution law of disk–lid (or top wall) collisions.
    pub lid_law: Restitution,
    /// Tangential restitution r_t of disk–disk collisions, in [−1, 1] (−1 = smooth).
    #[serde(default = "smooth")]
    pub pair_tangential_restitution: f64,
    /// Tangential restitution of disk–piston collisions.
    #[serde(default = "smooth")]
    pub piston_tangential_restitution: f64,
    /// Tangential restitution of disk–lid collisions.
    #[serde(default = "smooth")]
    pub lid_tangential_restitution: f64,
    /// TC model contact time t_c [s]: a collision within t_c of either partner's previous one
    /// is elastic (Luding & McNamara 1998). 0 disables it.
    pub contact_time: f64,
    /// Initial speed of every disk [m/s], in random directions.
    pub initial_speed: f64,
    /// Warm-up duration before the measurement [s].
    pub warmup_seconds: f64,
    /// Measurement duration τ [s].
    pub measure_seconds: f64,
    /// Interval between samples (energies, profiles, time series) [s].
    pub sample_interval: f64,
    /// Number of piston-phase bins for phase-resolved profiles (0 = none).
    #[serde(default)]
    pub phase_bins: usize,
    /// Absolute times of snapshots [s].
    #[serde(default)]
    pub snapshot_times: Vec<f64>,
    /// Number of height bins of the profiles.
    #[serde(default = "default_profile_bins")]
    pub profile_bins: usize,
    /// Top of the profiles' height range z [m] (the same z as `height`: above the piston's
    /// highest position); the range starts at the bottom of the box (the piston's lowest
    /// position −A, or 0), and the velocity histograms' bands and the coarse-grained fields
    /// share it. Absent (the default, omitted from the JSON): the lid, or the box's top; with
    /// the open top (piston), the highest point any particle centre reached during the warm-up,
    /// fixed at the first sample of the measurement. Given with another boundary, it must lie
    /// in the box: above its bottom and at most `height`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile_height: Option<f64>,
    /// Number of blocks for standard errors.
    #[serde(default = "default_blocks")]
    pub blocks: usize,
    /// Watchdog: this many events within `watchdog_seconds` of simulated time is a stall.
    #[serde(default = "default_watchdog_events")]
    pub watchdog_events: u64,
    /// Watchdog window of simulated time [s].
    #[serde(default = "default_watchdog_seconds")]
    pub watchdog_seconds: f64,
    /// Candidate search for pair predictions (the O(N²) twin exists for tests).
    #[serde(default)]
    pub neighbours: Neighbours,
    /// Whether to record the velocity distributions ([`crate::velocities`]) and their moments
    /// in the summary. Omitted from the JSON when false, like the next two.
    #[serde(default, skip_serializing_if = "is_false")]
    pub velocity_histograms: bool,
    /// Equal height bands of the velocity histograms, over the profiles' height range.
    #[serde(default = "default_velocity_bands", skip_serializing_if = "is_default_velocity_bands")]
    pub velocity_bands: usize,
    /// Bins of each velocity histogram.
    #[serde(default = "default_velocity_bins", skip_serializing_if = "is_default_velocity_bins")]
    pub velocity_bins: usize,
    /// Cells [nx, nz] of the coarse-grained fields ([`crate::fields`]; in 3D averaged over y);
    /// empty (the default, omitted from the JSON) for none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fields: Vec<usize>,
}

/// The largest area fraction of the disks in the box at rest (between the piston's lowest
/// position and the lid), exclusive: the initial placement needs room (random close packing of
/// disks is about 0.82). The Python config checks the same bound.
pub const MAX_AREA_FRACTION: f64 = 0.8;
/// The same bound for the spheres of a 3D box, N (π/6) d³ / (L_x L_y (h + A)): below the simple
/// cubic lattice's π/6 ≈ 0.524 and far below random close packing (about 0.64), so the initial
/// placement always finds room.
pub const MAX_VOLUME_FRACTION: f64 = 0.5;
/// The largest |g| [m/s²]: 10⁴ times Earth's, beyond any shaker or centrifuge. A far larger g
/// (the value is a user's) pins a bed to a wall in bounces of ever shorter period, which the TC
/// model keeps finite but which no run could get through.
pub const MAX_GRAVITY: f64 = 1e5;

/// The most disks a config may ask for.
pub const MAX_PARTICLES: usize = 200_000_000;
/// The most samples a run may take (the engine keeps every one).
pub const MAX_SAMPLES: f64 = 5e8;
/// The most numbers the coarse-grained fields may sum: cells × (blocks + phase bins + 1) (each
/// of them 1 + 2 d sums, so at most about 110 MB in 3D).
pub const MAX_FIELD_SUMS: usize = 2_000_000;

/// A numeric bound the engine enforces on one field (or derived quantity) of the config.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    /// The engine config field (or derived quantity, e.g. `area_fraction`).
    pub field: &'static str,
    /// Lower bound (−∞ if none).
    pub min: f64,
    /// Whether `min` itself is allowed.
    pub min_inclusive: bool,
    /// Upper bound (+∞ if none; values must be finite unless stated).
    pub max: f64,
    /// Whether `max` itself is allowed.
    pub max_inclusive: bool,
    /// SI unit ("" if dimensionless or a count).
    pub unit: &'static str,
}

const fn limit(field: &'static str, min: f64, min_inclusive: bool, max: f64, max_inclusive: bool, unit: &'static str) -> Limit {
    Limit { field, min, min_inclusive, max, max_inclusive, unit }
}

const INF: f64 = f64::INFINITY;

/// Every numeric bound [`EngineConfig::validate`] enforces field by field (cross-checks such as
/// "width ≥ 3 diameters" are not bounds and are not listed). Restitution bounds apply to each
/// law's `restitution` / `r0` (in (0, 1]) and `v0`; `snapshot_times` to each time.
pub const LIMITS: &[Limit] = &[
    limit("particles", 1.0, true, MAX_PARTICLES as f64, true, ""),
    limit("dimensions", 2.0, true, 3.0, true, ""),
    limit("diameter", 0.0, false, INF, false, "m"),
    limit("mass", 0.0, false, INF, false, "kg"),
    limit("width", 0.0, false, INF, false, "m"),
    limit("gravity", -MAX_GRAVITY, true, MAX_GRAVITY, true, "m/s^2"),
    limit("height", 0.0, false, INF, false, "m"),
    limit("amplitude", 0.0, true, INF, false, "m"),
    limit("frequency", 0.0, true, INF, false, "Hz"),
    limit("restitution", 0.0, false, 1.0, true, ""),
    limit("r0", 0.0, false, 1.0, true, ""),
    limit("v0", 0.0, false, INF, false, "m/s"),
    limit("pair_tangential_restitution", -1.0, true, 1.0, true, ""),
    limit("piston_tangential_restitution", -1.0, true, 1.0, true, ""),
    limit("lid_tangential_restitution", -1.0, true, 1.0, true, ""),
    limit("contact_time", 0.0, true, INF, false, "s"),
    limit("initial_speed", 0.0, true, INF, false, "m/s"),
    limit("warmup_seconds", 0.0, true, INF, false, "s"),
    limit("measure_seconds", 0.0, false, INF, false, "s"),
    limit("sample_interval", 0.0, false, INF, false, "s"),
    limit("samples", 0.0, true, MAX_SAMPLES, true, ""),
    limit("phase_bins", 0.0, true, 10_000.0, true, ""),
    limit("profile_bins", 1.0, true, 100_000.0, true, ""),
    limit("blocks", 2.0, true, 10_000.0, true, ""),
    limit("watchdog_events", 1000.0, true, INF, false, ""),
    limit("watchdog_seconds", 0.0, false, INF, false, "s"),
    limit("snapshot_times", 0.0, true, INF, false, "s"),
    limit("velocity_bands", 1.0, true, 1000.0, true, ""),
    limit("velocity_bins", 2.0, true, 100_000.0, true, ""),
    limit("fields", 1.0, true, 100_000.0, true, ""),
    limit("field_sums", 0.0, true, MAX_FIELD_SUMS as f64, true, ""),
    limit("area_fraction", 0.0, false, MAX_AREA_FRACTION, false, ""),
    limit("volume_fraction", 0.0, false, MAX_VOLUME_FRACTION, false, ""),
    limit("size_ratio", 1.0, true, MAX_SIZE_RATIO, true, ""),
];

fn two() -> u8 {
    2
}
fn is_two(d: &u8) -> bool {
    *d == 2
}
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
fn is_two_parabola(w: &Waveform) -> bool {
    *w == Waveform::TwoParabola
}
fn is_false(b: &bool) -> bool {
    !*b
}
fn default_velocity_bands() -> usize {
    4
}
fn is_default_velocity_bands(n: &usize) -> bool {
    *n == default_velocity_bands()
}
fn default_velocity_bins() -> usize {
    160
}
fn is_default_velocity_bins(n: &usize) -> bool {
    *n == default_velocity_bins()
}
fn smooth() -> f64 {
    -1.0
}
fn is_smooth(b: &f64) -> bool {
    *b == -1.0
}
fn default_profile_bins() -> usize {
    50
}
fn default_blocks() -> usize {
    20
}
fn default_watchdog_events() -> u64 {
    1_000_000
}
fn default_watchdog_seconds() -> f64 {
    1e-9
}

/// MemAvailable from /proc/meminfo (Linux); None where it cannot be read.
fn available_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn positive(key: &str, v: f64, unit: &str) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(Error::config(key, v, &format!("must be a finite number > 0 {unit}")))
    }
}

fn non_negative(key: &str, v: f64, unit: &str) -> Result<()> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(Error::config(key, v, &format!("must be a finite number >= 0 {unit}")))
    }
}

fn tangential(key: &str, v: f64) -> Result<()> {
    if (-1.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(Error::config(key, v, "must be in [-1, 1] (-1 = smooth disks)"))
    }
}

impl EngineConfig {
    /// Whether a piston (or static floor, at amplitude 0) closes the box below: piston-lid or
    /// the open top.
    pub fn has_piston_boundary(&self) -> bool {
        matches!(self.boundary, BoundaryZ::PistonLid | BoundaryZ::Piston)
    }

    /// The bottom of the profiles' height range z [m]: the piston's lowest position, or 0.
    pub fn profile_bottom(&self) -> f64 {
        if self.has_piston_boundary() {
            -self.amplitude
        } else {
            0.0
        }
    }

    /// Whether the box has side walls along x or y.
    pub fn has_side_walls(&self) -> bool {
        self.boundary_x == BoundarySide::Walls || self.boundary_y == BoundarySide::Walls
    }

    /// The species of the particles, in the order they are numbered: `species` when given,
    /// else the one species of `particles` particles of `diameter` and `mass`.
    pub fn species_list(&self) -> Vec<Species> {
        if self.species.is_empty() {
            vec![Species { name: String::new(), particles: self.particles, diameter: self.diameter, mass: self.mass }]
        } else {
            self.species.clone()
        }
    }

    /// Whether the particles are a mixture of more than one species.
    pub fn is_mixture(&self) -> bool {
        self.species.len() > 1
    }

    /// The smallest diameter of any species [m].
    pub fn smallest_diameter(&self) -> f64 {
        self.species_list().iter().map(|s| s.diameter).fold(f64::INFINITY, f64::min)
    }

    /// The largest diameter of any species [m].
    pub fn largest_diameter(&self) -> f64 {
        self.species_list().iter().map(|s| s.diameter).fold(0.0, f64::max)
    }

    /// Σ N_s d_s^k over the species: the particles' total "size" in k dimensions (k = 2: area
    /// over π/4, k = 3: volume over π/6).
    pub fn size_sum(&self, k: i32) -> f64 {
        self.species_list().iter().map(|s| s.particles as f64 * s.diameter.powi(k)).sum()
    }

    /// Parses the JSON form (what the Python package sends).
    pub fn from_json(text: &str) -> Result<Self> {
        let cfg: EngineConfig = serde_json::from_str(text).map_err(|e| Self::json_error(text, e))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The error for JSON that does not parse: a waveform that is not one of [`Waveform::NAMES`]
    /// is named as such (the field, the value, what is allowed); anything else keeps serde's
    /// message.
    fn json_error(text: &str, e: serde_json::Error) -> Error {
        let value: Option<serde_json::Value> = serde_json::from_str(text).ok();
        if let Some(w) = value.as_ref().and_then(|v| v.get("waveform")) {
            if !w.as_str().is_some_and(|name| Waveform::NAMES.contains(&name)) {
                return Error::config("waveform", w, "must be \"two-parabola\" or \"sine\"");
            }
        }
        Error::config("engine config", "(JSON)", &e.to_string())
    }

    /// The paper's bed (n = 2 layers at L = 20 cm, f = 20 Hz, r(v), lid 15 mm above the bed),
    /// with short run lengths: a convenient starting point for tests and benchmarks.
    pub fn paper_bed(layers: f64) -> Self {
        let d = 0.002;
        let width = 0.2;
        let particles = (layers * width / d).round() as usize;
        let f = 20.0;
        EngineConfig {
            seed: 1,
            dimensions: 2,
            depth: 0.0,
            particles,
            diameter: d,
            mass: 3e-5,
            width,
            gravity: 9.8,
            boundary: BoundaryZ::PistonLid,
            boundary_x: BoundarySide::Periodic,
            boundary_y: BoundarySide::Periodic,
            side_law: None,
            side_tangential_restitution: -1.0,
            height: layers * d + 0.015,
            amplitude: 0.025,
            frequency: f,
            waveform: Waveform::TwoParabola,
            pair_law: Restitution::PAPER,
            piston_law: Restitution::PAPER,
            lid_law: Restitution::PAPER,
            pair_tangential_restitution: -1.0,
            piston_tangential_restitution: -1.0,
            lid_tangential_restitution: -1.0,
            contact_time: 1e-5,
            initial_speed: 0.5,
            warmup_seconds: 10.0 / f,
            measure_seconds: 40.0 / f,
            sample_interval: 1.0 / (32.0 * f),
            phase_bins: 32,
            snapshot_times: vec![],
            profile_bins: 50,
            profile_height: None,
            blocks: 20,
            watchdog_events: default_watchdog_events(),
            watchdog_seconds: default_watchdog_seconds(),
            neighbours: Neighbours::Cells,
            velocity_histograms: false,
            velocity_bands: default_velocity_bands(),
            velocity_bins: default_velocity_bins(),
            fields: vec![],
            species: vec![],
        }
    }

    /// An elastic gas of `particles` disks (d = 2 mm) at area fraction `phi` in a square box
    /// periodic in x and z, without gravity: the benchmark and equation-of-state case.
    pub fn elastic_periodic(particles: usize, phi: f64) -> Self {
        let d: f64 = 0.002;
        let side = (particles as f64 * std::f64::consts::PI * 0.25 * d * d / phi).sqrt();
        let elastic = Restitution::Constant { restitution: 1.0 };
        EngineConfig {
            gravity: 0.0,
            boundary: BoundaryZ::Periodic,
            width: side,
            height: side,
            particles,
            amplitude: 0.0,
            frequency: 0.0,
            pair_law: elastic,
            piston_law: elastic,
            lid_law: elastic,
            contact_time: 0.0,
            initial_speed: 1.0,
            warmup_seconds: 0.01,
            measure_seconds: 0.05,
            sample_interval: 0.001,
            phase_bins: 0,
            ..Self::paper_bed(2.0)
        }
    }

    /// The paper's bed in 3D: spheres (d = 2 mm, m = 3e-5 kg) in a box `side` × `side` across,
    /// periodic in x and y, with n = `layers` = N d² / side² layers, the paper's piston (A = 25
    /// mm, 20 Hz), its lid 15 mm above the bed at rest and r(v) everywhere.
    pub fn paper_bed_3d(layers: f64, side: f64) -> Self {
        let d = 0.002;
        EngineConfig {
            dimensions: 3,
            depth: side,
            width: side,
            particles: (layers * side * side / (d * d)).round() as usize,
            ..Self::paper_bed(layers)
        }
    }

    /// An elastic gas of `particles` spheres (d = 2 mm) at volume fraction `eta` in a periodic
    /// cube, no gravity, speeds 1 m/s.
    pub fn elastic_periodic_3d(particles: usize, eta: f64) -> Self {
        let d: f64 = 0.002;
        let side = (particles as f64 * std::f64::consts::PI / 6.0 * d * d * d / eta).cbrt();
        EngineConfig { dimensions: 3, depth: side, width: side, height: side, ..Self::elastic_periodic(particles, 0.1) }
    }

    /// Rough upper bounds of the memory a run will hold [bytes]: (disks and their bookkeeping,
    /// the time series, the snapshots).
    pub fn memory_estimate(&self) -> (f64, f64, f64) {
        let n = self.particles as f64;
        let samples = (self.warmup_seconds + self.measure_seconds) / self.sample_interval + 1.0;
        let profiles = 16.0 * (self.profile_bins * (self.phase_bins + 1)) as f64;
        (400.0 * n + 1e6 + profiles + self.observer_bytes(), 81.0 * samples, 40.0 * n * self.snapshot_times.len() as f64)
    }

    /// The memory of the velocity histograms and the coarse-grained fields [bytes].
    fn observer_bytes(&self) -> f64 {
        let d = self.dimensions as f64;
        let histograms = if self.velocity_histograms {
            8.0 * ((self.velocity_bands + 1) as f64 * (d + 1.0) * (self.velocity_bins as f64 + 5.0) + 20.0 * self.blocks as f64)
        } else {
            0.0
        };
        let cells: f64 = if self.fields.is_empty() { 0.0 } else { self.fields.iter().map(|&n| n as f64).product() };
        histograms + 8.0 * (1.0 + 2.0 * d) * cells * (self.blocks + self.phase_bins + 1) as f64
    }

    /// The rough upper bound of the memory a run will hold, all parts together [bytes].
    pub fn memory_estimate_bytes(&self) -> f64 {
        let (disks, samples, frames) = self.memory_estimate();
        disks + samples + frames
    }

    /// Pre-flight for a new run: refuses, before anything is allocated, a run whose memory
    /// estimate exceeds `available` bytes. The error names the field that costs the most.
    pub fn preflight_memory_with(&self, available: f64) -> Result<()> {
        let (disks, samples, frames) = self.memory_estimate();
        let total = disks + samples + frames;
        if total <= available {
            return Ok(());
        }
        let gb = |b: f64| format!("{:.1} GB", b / 1e9);
        let (key, value) = if disks >= samples && disks >= frames {
            ("particles", self.particles.to_string())
        } else if samples >= frames {
            ("sample_interval", self.sample_interval.to_string())
        } else {
            ("snapshot_times", self.snapshot_times.len().to_string())
        };
        Err(Error::config(
            key,
            value,
            &format!("the run needs about {} of memory, more than the {} available here", gb(total), gb(available)),
        ))
    }

    /// [`Self::preflight_memory_with`] the host's available memory (MemAvailable of
    /// /proc/meminfo); passes where that cannot be read. Not part of [`Self::validate`]: a
    /// checkpoint being continued has its memory already.
    pub fn preflight_memory(&self) -> Result<()> {
        match available_memory_bytes() {
            Some(available) => self.preflight_memory_with(available),
            None => Ok(()),
        }
    }

    /// The particles: one species (`particles`, `diameter`, `mass`) or a list of them, whose
    /// particle counts add up to `particles` and which leave `diameter` and `mass` absent.
    fn validate_species(&self) -> Result<()> {
        if self.species.is_empty() {
            positive("diameter", self.diameter, "m")?;
            return positive("mass", self.mass, "kg");
        }
        if self.diameter != 0.0 {
            return Err(Error::config("diameter", self.diameter, "must be absent with species: each species gives its own"));
        }
        if self.mass != 0.0 {
            return Err(Error::config("mass", self.mass, "must be absent with species: each species gives its own"));
        }
        if self.species.len() > MAX_SPECIES {
            return Err(Error::config("species", self.species.len(), &format!("at most {MAX_SPECIES} species")));
        }
        let mut total = 0usize;
        for (k, s) in self.species.iter().enumerate() {
            if s.particles == 0 {
                return Err(Error::config(&format!("species.{k}.particles"), 0, "must be at least 1"));
            }
            positive(&format!("species.{k}.diameter"), s.diameter, "m")?;
            positive(&format!("species.{k}.mass"), s.mass, "kg")?;
            if self.species[..k].iter().any(|o| o.name == s.name) {
                return Err(Error::config(&format!("species.{k}.name"), &s.name, "each species needs a name of its own"));
            }
            total = total.saturating_add(s.particles);
        }
        if total != self.particles {
            return Err(Error::config("particles", self.particles, &format!("must be the species' total, {total}")));
        }
        let (lo, hi) = (self.smallest_diameter(), self.largest_diameter());
        if hi > MAX_SIZE_RATIO * lo {
            return Err(Error::config(
                "species",
                format!("diameters {lo} to {hi} m"),
                &format!("the largest diameter may be at most {MAX_SIZE_RATIO} times the smallest"),
            ));
        }
        Ok(())
    }

    /// Checks every value and cross-check; errors name the engine config field (the Python
    /// package translates it to the user's dotted key). A pure function of the config: the
    /// host's memory is checked separately, by [`Self::preflight_memory`].
    pub fn validate(&self) -> Result<()> {
        if self.particles == 0 {
            return Err(Error::config("particles", 0, "must be at least 1"));
        }
        // Refuse what cannot fit in memory before anything is allocated (≈ 400 B per disk).
        if self.particles > MAX_PARTICLES {
            return Err(Error::config("particles", self.particles, "must be at most 2e8"));
        }
        self.validate_species()?;
        let d_max = self.largest_diameter();
        positive("width", self.width, "m")?;
        match self.dimensions {
            2 => {
                if self.depth != 0.0 {
                    return Err(Error::config("depth", self.depth, "must be absent or 0 in 2D (dimensions = 2)"));
                }
            }
            3 => {
                positive("depth", self.depth, "m")?;
                if self.depth < 3.0 * d_max {
                    return Err(Error::config("depth", self.depth, "must be at least 3 (largest) diameters"));
                }
            }
            d => return Err(Error::config("dimensions", d, "must be 2 or 3")),
        }
        if self.gravity.is_nan() || self.gravity.abs() > MAX_GRAVITY {
            return Err(Error::config(
                "gravity",
                self.gravity,
                &format!("must be a number between -{MAX_GRAVITY:e} and {MAX_GRAVITY:e} m/s^2"),
            ));
        }
        positive("height", self.height, "m")?;
        if self.width < 3.0 * d_max {
            return Err(Error::config("width", self.width, "must be at least 3 (largest) diameters"));
        }
        non_negative("amplitude", self.amplitude, "m")?;
        non_negative("frequency", self.frequency, "Hz")?;
        if !self.has_piston_boundary() && self.amplitude != 0.0 {
            return Err(Error::config("amplitude", self.amplitude, "must be 0 unless boundary is piston-lid or piston"));
        }
        if self.amplitude > 0.0 && self.frequency <= 0.0 {
            return Err(Error::config("frequency", self.frequency, "must be > 0 Hz when amplitude > 0"));
        }
        match self.boundary {
            BoundaryZ::PistonLid | BoundaryZ::Walls => {
                if self.height < d_max {
                    return Err(Error::config(
                        "height",
                        self.height,
                        &format!("the lid must be at least one (largest) diameter ({d_max} m) above the piston's highest point"),
                    ));
                }
            }
            BoundaryZ::Periodic => {
                if self.height < 3.0 * d_max {
                    return Err(Error::config("height", self.height, "must be at least 3 (largest) diameters when periodic in z"));
                }
            }
            BoundaryZ::Piston => {
                if self.height < d_max {
                    return Err(Error::config(
                        "height",
                        self.height,
                        &format!(
                            "the top of the initial placement region must be at least one (largest) diameter ({d_max} m) above the piston's highest point"
                        ),
                    ));
                }
                // Without gravity nothing brings a particle back through the open top (NaN was
                // refused above).
                if self.gravity <= 0.0 {
                    return Err(Error::config("gravity", self.gravity, "must be > 0 m/s^2 when boundary is piston (an open top)"));
                }
            }
        }
        if let Some(top) = self.profile_height {
            let bottom = self.profile_bottom();
            let highest = if self.boundary == BoundaryZ::Piston { f64::INFINITY } else { self.height };
            if !(top.is_finite() && top > bottom && top <= highest) {
                let allowed = if self.boundary == BoundaryZ::Piston {
                    format!("must be a finite height above the bottom of the box, z = {bottom} m")
                } else {
                    format!("must lie in the box: above its bottom, z = {bottom} m, and at most its height {} m", self.height)
                };
                return Err(Error::config("profile_height", top, &allowed));
            }
        }
        self.pair_law.validate("pair_law")?;
        self.piston_law.validate("piston_law")?;
        self.lid_law.validate("lid_law")?;
        tangential("pair_tangential_restitution", self.pair_tangential_restitution)?;
        tangential("piston_tangential_restitution", self.piston_tangential_restitution)?;
        tangential("lid_tangential_restitution", self.lid_tangential_restitution)?;
        tangential("side_tangential_restitution", self.side_tangential_restitution)?;
        if self.dimensions == 2 && self.boundary_y != BoundarySide::Periodic {
            return Err(Error::config("boundary_y", "walls", "must be periodic (absent) in 2D: a 2D box has no y axis"));
        }
        match (self.has_side_walls(), &self.side_law) {
            (true, None) => return Err(Error::config("side_law", "(none)", "a box with side walls needs their restitution law")),
            (true, Some(law)) => law.validate("side_law")?,
            (false, Some(_)) => {
                return Err(Error::config("side_law", "(given)", "only for a box with side walls (boundary_x or boundary_y = walls)"))
            }
            (false, None) => {}
        }
        non_negative("contact_time", self.contact_time, "s")?;
        non_negative("initial_speed", self.initial_speed, "m/s")?;
        non_negative("warmup_seconds", self.warmup_seconds, "s")?;
        positive("measure_seconds", self.measure_seconds, "s")?;
        positive("sample_interval", self.sample_interval, "s")?;
        if (self.warmup_seconds + self.measure_seconds) / self.sample_interval > MAX_SAMPLES {
            return Err(Error::config("sample_interval", self.sample_interval, "gives more than 5e8 samples; sample less often"));
        }
        if self.profile_bins == 0 || self.profile_bins > 100_000 {
            return Err(Error::config("profile_bins", self.profile_bins, "must be in 1..=100000"));
        }
        if self.phase_bins > 10_000 {
            return Err(Error::config("phase_bins", self.phase_bins, "must be at most 10000"));
        }
        if self.phase_bins * self.profile_bins > 10_000_000 {
            return Err(Error::config(
                "profile_bins",
                self.profile_bins,
                &format!("times the {} phase bins (phase_bins) must be at most 1e7", self.phase_bins),
            ));
        }
        if self.blocks < 2 || self.blocks > 10_000 {
            return Err(Error::config("blocks", self.blocks, "must be in 2..=10000"));
        }
        if self.watchdog_events < 1000 {
            return Err(Error::config("watchdog_events", self.watchdog_events, "must be at least 1000"));
        }
        positive("watchdog_seconds", self.watchdog_seconds, "s")?;
        if !(1..=1000).contains(&self.velocity_bands) {
            return Err(Error::config("velocity_bands", self.velocity_bands, "must be in 1..=1000"));
        }
        if !(2..=100_000).contains(&self.velocity_bins) {
            return Err(Error::config("velocity_bins", self.velocity_bins, "must be in 2..=100000"));
        }
        if !self.fields.is_empty() {
            let text = format!("{:?}", self.fields);
            if self.fields.len() != 2 {
                return Err(Error::config("fields", &text, "must be two numbers of cells, [nx, nz] (in 3D averaged over y)"));
            }
            if self.fields.iter().any(|n| !(1..=100_000).contains(n)) {
                return Err(Error::config("fields", &text, "each number of cells must be in 1..=100000"));
            }
            let cells = self.fields[0] * self.fields[1];
            if cells.saturating_mul(self.blocks + self.phase_bins + 1) > MAX_FIELD_SUMS {
                return Err(Error::config(
                    "fields",
                    &text,
                    &format!(
                        "{cells} cells times (blocks {} + phase bins {} + 1) must be at most {MAX_FIELD_SUMS}: use fewer cells",
                        self.blocks, self.phase_bins
                    ),
                ));
            }
        }
        if let Some(t) = self.snapshot_times.iter().find(|t| !t.is_finite() || **t < 0.0) {
            return Err(Error::config("snapshot_times", t, "snapshot times must be finite and >= 0 s"));
        }
        // Do the disks fit? Area (volume) fraction in the region they may occupy at t = 0.
        let span = self.height + if self.has_piston_boundary() { self.amplitude } else { 0.0 };
        if self.dimensions == 3 {
            // One species: N d d d, as before mixtures existed (the same bits).
            let d = self.largest_diameter();
            let d3 = if self.is_mixture() { self.size_sum(3) } else { self.particles as f64 * (d * d * d) };
            let phi = d3 * std::f64::consts::PI / 6.0 / (self.width * self.depth * span);
            if phi.is_nan() || phi >= MAX_VOLUME_FRACTION {
                return Err(Error::config(
                    "particles",
                    self.particles,
                    &format!("the spheres do not fit: volume fraction {phi:.3} in the box at rest, below {MAX_VOLUME_FRACTION} allowed"),
                ));
            }
            return Ok(());
        }
        let d = self.largest_diameter();
        let d2 = if self.is_mixture() {
            self.size_sum(2) * std::f64::consts::PI * 0.25
        } else {
            self.particles as f64 * std::f64::consts::PI * 0.25 * d * d
        };
        let phi = d2 / (self.width * span);
        if phi.is_nan() || phi >= MAX_AREA_FRACTION {
            return Err(Error::config(
                "particles",
                self.particles,
                &format!("the disks do not fit: area fraction {phi:.3} in the box at rest, below {MAX_AREA_FRACTION} allowed"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid() {
        EngineConfig::paper_bed(2.0).validate().unwrap();
        EngineConfig::elastic_periodic(1000, 0.5).validate().unwrap();
    }

    #[test]
    fn dimensions_and_depth_default_to_2d_and_are_checked() {
        // An old config (no dimensions, no depth) is 2D and serialises without the new fields.
        let c = EngineConfig::paper_bed(2.0);
        assert_eq!((c.dimensions, c.depth), (2, 0.0));
        let json = serde_json::to_string(&c).unwrap();
        assert!(!json.contains("dimensions") && !json.contains("depth"), "{json}");
        let key = |c: EngineConfig| match c.validate() {
            Err(Error::Config { key, .. }) => key,
            other => panic!("expected a config error, got {other:?}"),
        };
        assert_eq!(key(EngineConfig { depth: 0.1, ..c.clone() }), "depth");
        assert_eq!(key(EngineConfig { dimensions: 4, ..c.clone() }), "dimensions");
        assert_eq!(key(EngineConfig { dimensions: 3, ..c.clone() }), "depth");
        assert_eq!(key(EngineConfig { dimensions: 3, depth: 2.0 * c.diameter, ..c.clone() }), "depth");
        EngineConfig { dimensions: 3, depth: c.width, ..c.clone() }.validate().unwrap();
        let explicit = json.replacen('{', r#"{"dimensions":2,"depth":0.0,"#, 1);
        assert_eq!(EngineConfig::from_json(&explicit).unwrap(), c);
    }

    #[test]
    fn json_round_trip() {
        let c = EngineConfig::paper_bed(3.0);
        let back = EngineConfig::from_json(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(c, back);
    }

    #[test]
    fn a_run_larger_than_memory_is_refused_before_allocating() {
        let mut c = EngineConfig::elastic_periodic(1000, 0.5);
        c.particles = 150_000_000; // 60 GB of disks, in a box where they fit
        c.width = 1000.0;
        c.height = 1000.0;
        c.validate().unwrap();
        let e = c.preflight_memory_with(50e9).unwrap_err().to_string();
        assert_eq!(e, "particles = 150000000: the run needs about 60.0 GB of memory, more than the 50.0 GB available here");
        c.preflight_memory_with(61e9).unwrap();
        // The time series, when it is the largest part, is named instead.
        let mut s = EngineConfig::paper_bed(1.0);
        s.sample_interval = 1e-7;
        let e = s.preflight_memory_with(1e9).unwrap_err().to_string();
        assert!(e.starts_with("sample_interval = 0.0000001: the run needs about"), "{e}");
        // A small run passes on this host.
        EngineConfig::paper_bed(1.0).preflight_memory().unwrap();
    }

    #[test]
    fn validate_enforces_every_listed_bound_of_a_top_level_field() {
        let base = serde_json::to_value(EngineConfig::paper_bed(1.0)).unwrap();
        let mut checked = 0;
        for l in LIMITS {
            let Some(v) = base.get(l.field) else { continue };
            let int = v.is_u64();
            let step = |b: f64| if int { 1.0 } else { (b.abs() * 1e-6).max(1e-12) };
            let mut bad = vec![];
            if l.min.is_finite() {
                bad.push(if l.min_inclusive { l.min - step(l.min) } else { l.min });
            }
            if l.max.is_finite() {
                bad.push(if l.max_inclusive { l.max + step(l.max) } else { l.max });
            }
            for b in bad {
                let mut j = base.clone();
                j[l.field] = if int { serde_json::json!(b as i64) } else { serde_json::json!(b) };
                let c: std::result::Result<EngineConfig, _> = serde_json::from_value(j);
                if let Ok(c) = c {
                    assert!(c.validate().is_err(), "{} = {b} was accepted", l.field);
                }
                checked += 1;
            }
        }
        assert!(checked >= 20, "{checked}");
    }

    #[test]
    fn the_area_fraction_bound_is_exclusive() {
        let mut c = EngineConfig::elastic_periodic(100, 0.5);
        // phi = N π d²/4 / (L h) = 0.8 exactly up to rounding: refused, like the Python config.
        let area = 100.0 * std::f64::consts::PI * 0.25 * c.diameter * c.diameter / MAX_AREA_FRACTION;
        c.width = area.sqrt();
        c.height = area / c.width;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("do not fit"), "{e}");
        c.height *= 1.0 + 1e-9;
        c.validate().unwrap();
    }

    #[test]
    fn lid_below_one_diameter_is_refused_by_field() {
        let mut c = EngineConfig::paper_bed(1.0);
        c.height = 0.001;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.starts_with("height = 0.001"), "{e}");
    }
}
