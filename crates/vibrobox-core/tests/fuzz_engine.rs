//! Fuzz tests of the engine as a whole (issue 4): random small configurations with the
//! invariant checker after every event, and arbitrary (also invalid) configuration values.
//!
//! Properties:
//! - `random_small_configs_keep_every_invariant`: any valid small box (piston-lid with a static
//!   floor or a moving one on either waveform, two walls, periodic), N = 1 … 60, any gravity, restitution laws,
//!   roughness and TC contact time; a few thousand `step()`s with `Engine::check()` (overlaps,
//!   containment, calendar, cells) after each one. The only acceptable failure is the
//!   watchdog's `Error::Stall`, and only where the physics allows a stall: without the TC model
//!   (inelastic collapse) or in a box with no room above the disks (h = d).
//! - `single_disk_configs_keep_every_invariant`: the same with one disk (walls, piston, lid,
//!   cells, samples and snapshots without any pair).
//! - `elastic_boxes_conserve_energy`: elastic collisions (r = 1, smooth or perfectly rough)
//!   without a moving floor: the total energy stays constant to rounding, which catches a wrong
//!   trajectory or collision rule that keeps every geometric invariant.
//! - `denser_small_configs_are_placed`: area fractions 0.3 … 0.5, below the bound
//!   (`MAX_AREA_FRACTION`, 0.8) that `validate()` enforces: `Engine::new` must place the disks.
//! - `arbitrary_values_are_accepted_or_refused_by_name`: a valid config with one to four of its
//!   fields replaced by hostile values (NaN, ±inf, 0, −0, negative, huge, subnormal, the
//!   extremes of the integers): `Engine::new` succeeds, or returns the same `Error::Config` as
//!   `validate()`, naming a documented dotted key; an engine it builds passes `check()` and runs
//!   (up to 2000 events) without panicking, and a run that reaches its end took every sample.
//!   Valid configs that hit bugs E, F or G are left to their reproductions.
//!
//! Failing cases are reproducible: proptest prints the minimal failing input, and the failure
//! message carries the config (as Rust, and as JSON, which `EngineConfig::from_json` reads
//! back; a panic is caught and reported with it). More cases:
//! `VIBROBOX_FUZZ_CASES=5000 cargo test --release --test fuzz_engine`.
//!
//! Engine bugs found by these properties, each kept as a minimal reproduction below (all
//! fixed; the tests now guard against their return):
//! - A: pair predictions choose the periodic image of the partner at the later of the two
//!   disks' local times, which may lie long before now; disks that have since moved so that
//!   the other image is the near one are predicted never to meet, and pass through each other
//!   (`two_disks_in_a_narrow_ring_do_not_overlap`).
//! - B: above an area fraction of 0.3 the initial placement only tries a triangular lattice of
//!   spacing ≥ d, and refuses configs that `validate()` accepts and that have ample room
//!   (`thin_bed_of_two_rows_is_placed`).
//! - C: a lattice bed with `initial_speed = 0` under gravity starts exactly at rest on the floor,
//!   and the engine repeats a no-impact floor "collision" at t = 0 until the watchdog reports a
//!   stall, TC model or not (`bed_at_rest_on_a_static_floor_runs`).
//! - D: `step()` when nothing is left to happen (every disk at rest, samples done) indexes the
//!   disks with the no-partner marker and panics (`step_with_nothing_left_to_happen_returns`).
//! - E: the initial placement's bucket grid has (L/d) × ((h + A)/d) buckets, uncapped: a tall
//!   box or a tiny diameter overflows it (panic) or asks for terabytes (abort)
//!   (`tall_box_with_one_disk_is_built`).
//! - F: the largest allowed `phase_bins` and `profile_bins` together take 16 GB
//!   (`finest_phase_profiles_fit_in_memory`).
//! - G: a snapshot time of −0.0 passes validation and corrupts the calendar: `step()` panics,
//!   `advance()` skips every event (`snapshot_at_negative_zero_is_taken`).

use proptest::prelude::*;
use proptest::test_runner::Config as PtConfig;
use vibrobox_core::{BoundarySide, BoundaryZ, Engine, EngineConfig, Error, Neighbours, Restitution, Waveform};

/// Events per case in the invariant properties (each followed by `check()`).
const EVENTS: u64 = 3000;
/// The watchdog's event budget: the smallest allowed, so that an inelastic collapse ends a case
/// well within its `EVENTS`.
const WATCHDOG_EVENTS: u64 = 1000;
/// Inertia factor of the engine's uniform disks, I = q m (d/2)².
const Q: f64 = 0.5;

/// Proptest settings: `cases` unless `VIBROBOX_FUZZ_CASES` asks for more (or fewer); no
/// failure files (the failing input is printed instead).
fn config(cases: u32) -> PtConfig {
    let cases = std::env::var("VIBROBOX_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(cases);
    PtConfig { cases, failure_persistence: None, ..PtConfig::default() }
}

// ----- generators of valid configurations ---------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    StaticFloor,
    Piston,
    /// A piston on the sine waveform.
    SinePiston,
    Walls,
    Periodic,
    /// A piston (either waveform, drawn from the seed) and an open top (`BoundaryZ::Piston`).
    OpenTop,
}

impl Kind {
    /// Whether the floor is a moving piston.
    fn moves(self) -> bool {
        matches!(self, Kind::Piston | Kind::SinePiston | Kind::OpenTop)
    }
}

fn kind() -> impl Strategy<Value = Kind> {
    prop_oneof![
        Just(Kind::StaticFloor),
        Just(Kind::Piston),
        Just(Kind::SinePiston),
        Just(Kind::Walls),
        Just(Kind::Periodic),
        Just(Kind::OpenTop)
    ]
}

fn law() -> impl Strategy<Value = Restitution> {
    prop_oneof![
        Just(Restitution::Constant { restitution: 1.0 }),
        (0.3f64..=1.0).prop_filter("r in (0.3, 1]", |r| *r > 0.3).prop_map(|restitution| Restitution::Constant { restitution }),
        ((0.5f64..=1.0).prop_filter("r0 in (0.5, 1]", |r| *r > 0.5), 0.05f64..1.0)
            .prop_filter("v0 in (0.05, 1)", |(_, v0)| *v0 > 0.05)
            .prop_map(|(r0, v0)| Restitution::McNamaraFalcon { r0, v0 }),
    ]
}

fn tangential() -> impl Strategy<Value = f64> {
    prop_oneof![Just(-1.0), Just(1.0), -1.0f64..=1.0]
}

fn gravity() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(9.8), -20.0f64..20.0]
}

fn contact_time() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), Just(1e-6), Just(1e-5), Just(1e-4)]
}

/// The box and its disks.
#[derive(Clone, Debug)]
struct Geometry {
    kind: Kind,
    particles: usize,
    diameter: f64,
    width: f64,
    height: f64,
    amplitude: f64,
    frequency: f64,
}

/// A box that holds `particles` disks at an area fraction in `phi` (at most, where the smallest
/// box the engine allows is larger: L ≥ 3 d, h ≥ d, h ≥ 3 d when periodic). One box in five has
/// no room to spare above the disks' lowest row (h at its minimum).
fn geometry(particles: impl Strategy<Value = usize>, phi: std::ops::RangeInclusive<f64>) -> impl Strategy<Value = Geometry> {
    (
        kind(),
        particles,
        prop_oneof![Just(0.002), 5e-4f64..5e-3],
        prop_oneof![Just(3.0), 3.0f64..40.0],
        phi,
        prop_oneof![1 => Just(0.0), 4 => 0.0f64..1.0],
        prop_oneof![1e-6f64..1e-3, 1e-3f64..=0.03],
        5.0f64..=60.0,
    )
        .prop_map(|(kind, particles, d, width_d, phi, slack, amplitude, frequency)| {
            let width = width_d * d;
            let amplitude = if kind.moves() { amplitude } else { 0.0 };
            let span = particles as f64 * std::f64::consts::PI * 0.25 * d * d / (width * phi);
            let min_height = if kind == Kind::Periodic { 3.0 * d } else { d };
            let height = (span - amplitude).max(min_height) * (1.0 + slack);
            Geometry { kind, particles, diameter: d, width, height, amplitude, frequency }
        })
}

/// A valid engine configuration for the geometries of `geometry`: laws, roughness, TC model,
/// initial speed, run lengths, sampling, snapshots and neighbour search all random.
fn config_in(geometry: impl Strategy<Value = Geometry>) -> impl Strategy<Value = EngineConfig> {
    (
        geometry,
        gravity(),
        (law(), law(), law()),
        (tangential(), tangential(), tangential()),
        contact_time(),
        prop_oneof![Just(0.0), 0.0f64..2.0],
        (0.0f64..0.2, 0.05f64..0.5, 4u32..200, 0usize..=64),
        (1usize..=100, 2usize..=20, proptest::collection::vec(0.0f64..=1.0, 0..=3)),
        (any::<u64>(), prop_oneof![4 => Just(Neighbours::Cells), 1 => Just(Neighbours::AllPairs)]),
        (any::<bool>(), 1usize..=6, 2usize..=50, prop_oneof![Just(vec![]), proptest::collection::vec(1usize..=8, 2)]),
    )
        .prop_map(
            |(g, gravity, (pair, piston, lid), (rt_pair, rt_piston, rt_lid), tc, speed, run, out, (seed, neighbours), observers)| {
                let (velocity_histograms, velocity_bands, velocity_bins, fields) = observers;
                let (warmup, measure, samples, phase_bins) = run;
                let (profile_bins, blocks, snaps) = out;
                let end = warmup + measure;
                // One box in four is closed by side walls in x (with the pair law and the lid's
                // roughness), drawn from the seed's bits so the strategy keeps its shape.
                let side_walls = seed % 4 == 0;
                EngineConfig {
                    seed,
                    dimensions: 2,
                    depth: 0.0,
                    particles: g.particles,
                    diameter: g.diameter,
                    mass: 3e-5,
                    width: g.width,
                    // The open top needs gravity > 0 to bring the disks back.
                    gravity: if g.kind == Kind::OpenTop { gravity.abs().max(0.5) } else { gravity },
                    boundary_x: if side_walls { BoundarySide::Walls } else { BoundarySide::Periodic },
                    boundary_y: BoundarySide::Periodic,
                    side_law: side_walls.then_some(pair),
                    side_tangential_restitution: if side_walls { rt_lid } else { -1.0 },
                    boundary: match g.kind {
                        Kind::StaticFloor | Kind::Piston | Kind::SinePiston => BoundaryZ::PistonLid,
                        Kind::Walls => BoundaryZ::Walls,
                        Kind::Periodic => BoundaryZ::Periodic,
                        Kind::OpenTop => BoundaryZ::Piston,
                    },
                    height: g.height,
                    amplitude: g.amplitude,
                    frequency: g.frequency,
                    waveform: if g.kind == Kind::SinePiston || g.kind == Kind::OpenTop && seed % 8 >= 4 {
                        Waveform::Sine
                    } else {
                        Waveform::TwoParabola
                    },
                    pair_law: pair,
                    piston_law: piston,
                    lid_law: lid,
                    pair_tangential_restitution: rt_pair,
                    piston_tangential_restitution: rt_piston,
                    lid_tangential_restitution: rt_lid,
                    contact_time: tc,
                    initial_speed: speed,
                    warmup_seconds: warmup,
                    measure_seconds: measure,
                    sample_interval: end / samples as f64,
                    phase_bins: if g.kind.moves() { phase_bins } else { 0 },
                    // The last snapshot, after the end, keeps an event in the calendar for as long
                    // as the runs below step (bug D: `step()` with nothing left to happen panics).
                    snapshot_times: snaps.iter().map(|s| s * end).chain([2.0 * end]).collect(),
                    profile_bins,
                    // One open top in three cuts its profiles at the top of the grid; the others
                    // take the warm-up's highest centre.
                    profile_height: (g.kind == Kind::OpenTop && seed % 3 == 0).then_some(g.height),
                    blocks,
                    watchdog_events: WATCHDOG_EVENTS,
                    watchdog_seconds: 1e-9,
                    neighbours,
                    velocity_histograms,
                    velocity_bands,
                    velocity_bins,
                    fields,
                    species: vec![],
                }
            },
        )
}

/// N = 1 … 60 at area fractions up to 0.3 (where the placement works, bug B).
fn small_config() -> impl Strategy<Value = EngineConfig> {
    config_in(geometry(1usize..=60, 0.005..=0.3))
}

fn json(cfg: &EngineConfig) -> String {
    serde_json::to_string(cfg).expect("a config serialises")
}

/// Runs `f`, turning a panic into a test failure that carries the config (as Rust, which keeps
/// NaN and infinities, and as JSON), so that the failing case can be replayed exactly.
fn guarded<T>(cfg: &EngineConfig, f: impl FnOnce() -> Result<T, TestCaseError>) -> Result<T, TestCaseError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let what = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
        Err(TestCaseError::fail(format!("panic: {what}\nconfig: {cfg:?}\njson: {}", json(cfg))))
    })
}

/// Samples a complete run takes: one at every k × interval ≤ warm-up + measurement.
fn expected_samples(cfg: &EngineConfig) -> u64 {
    let end = cfg.warmup_seconds + cfg.measure_seconds;
    let mut k = (end / cfg.sample_interval).floor() as u64;
    while k > 0 && k as f64 * cfg.sample_interval > end {
        k -= 1;
    }
    while ((k + 1) as f64) * cfg.sample_interval <= end {
        k += 1;
    }
    k + 1
}

// ----- running under the invariant checker --------------------------------------------------

/// How a checked run ended.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// The event budget was used up, or the run reached its end.
    Ran,
    /// The watchdog fired where the physics allows it.
    Stalled,
}

/// Whether a stall is physics: inelastic collapse needs collisions that stay inelastic however
/// close together they come (no TC model), or a disk with no room between floor and lid.
fn stall_allowed(cfg: &EngineConfig) -> bool {
    cfg.contact_time == 0.0 || no_room(cfg)
}

/// A box whose lid (or top wall) leaves the disks no room to move in z.
fn no_room(cfg: &EngineConfig) -> bool {
    cfg.boundary != BoundaryZ::Periodic && cfg.height < cfg.diameter * (1.0 + 1e-3)
}

/// Runs up to `EVENTS` events with every invariant checked after each; Err describes a failure.
fn run_checked(cfg: &EngineConfig) -> Result<Outcome, String> {
    let mut e = Engine::new(cfg.clone()).map_err(|err| format!("Engine::new refused a valid config: {err}"))?;
    e.check().map_err(|err| format!("initial state: {err}"))?;
    let end = e.end_time();
    let mut last = e.time();
    for k in 0..EVENTS {
        if e.time() >= end {
            break;
        }
        let before = e.counters().events;
        match e.step() {
            Ok(_) => {}
            Err(Error::Stall { .. }) if stall_allowed(cfg) => return Ok(Outcome::Stalled),
            Err(err) => return Err(format!("event {k}: step failed: {err}")),
        }
        let t = e.time();
        if !(t.is_finite() && t >= last) {
            return Err(format!("event {k}: the clock went from {last} to {t}"));
        }
        if e.counters().events != before + 1 {
            return Err(format!("event {k}: the event counter did not advance by one"));
        }
        last = t;
        if let Err(err) = e.check() {
            return Err(format!("event {k} at t = {t}: {err}"));
        }
        let finite = |d: &vibrobox_core::Disk| [d.pos.x, d.pos.z, d.vel.x, d.vel.z, d.omega, d.t].iter().all(|v| v.is_finite());
        if let Some(i) = e.disks().iter().position(|d| !finite(d)) {
            return Err(format!("event {k} at t = {t}: disk {i} has a non-finite state {:?}", e.disks()[i]));
        }
    }
    if e.time() >= end && e.counters().samples != expected_samples(cfg) {
        return Err(format!("the run reached its end with {} samples, not {}", e.counters().samples, expected_samples(cfg)));
    }
    check_observers(&e)?;
    Ok(Outcome::Ran)
}

/// What the observers report, wherever the run stopped: each velocity histogram with samples
/// integrates to one less what fell outside its bins; the fields hold every disk of every
/// measured sample (Σ density × cell volume = N).
fn check_observers(e: &Engine) -> Result<(), String> {
    let cfg = e.config();
    if let Some(t) = e.velocity_table() {
        let bins = cfg.velocity_bins;
        for start in (0..t.band.len()).step_by(bins) {
            let (samples, outside) = (t.samples[start] as f64, t.outside[start] as f64);
            if samples == 0.0 || t.v_lo[start].is_nan() {
                continue;
            }
            // The bins' common width as the engine computes it, (hi − lo) / bins: an edge
            // difference v_hi − v_lo loses digits when the range sits far from zero (a single
            // disk flying fast with almost no spread), by ε |lo| / w, up to 1e-8 here.
            let w = (t.v_hi[start + bins - 1] - t.v_lo[start]) / bins as f64;
            let integral: f64 = (start..start + bins).map(|r| t.density[r] * w).sum();
            if (integral + outside / samples - 1.0).abs() > 1e-9 {
                return Err(format!(
                    "velocity histogram of band {} {}: integral {integral}, outside {outside} of {samples}",
                    t.band[start], t.component[start]
                ));
            }
        }
    }
    if let Some(f) = e.field_table() {
        // The fields cover the profiles' range, [bottom, profile_height]; above an open top's
        // range disks are counted nowhere.
        let span = e.summary()["profile_height"] - cfg.profile_bottom();
        let volume = cfg.width / cfg.fields[0] as f64 * span / cfg.fields[1] as f64;
        let density = f.column("density").expect("a density column");
        let total: f64 = density.iter().map(|d| d * volume).sum();
        let n = cfg.particles as f64;
        let open = cfg.boundary == BoundaryZ::Piston;
        if !total.is_nan() && ((total - n).abs() > 1e-9 * n && !open || open && total > n * (1.0 + 1e-9)) {
            return Err(format!("the fields hold {total} disks, not {}", cfg.particles));
        }
    }
    Ok(())
}

fn check_run(cfg: &EngineConfig) -> Result<Outcome, TestCaseError> {
    cfg.validate().map_err(|e| TestCaseError::fail(format!("the generator made an invalid config ({e}): {}", json(cfg))))?;
    guarded(cfg, || run_checked(cfg).map_err(|why| TestCaseError::fail(format!("{why}\nconfig: {}", json(cfg)))))
}

// ----- energy -----------------------------------------------------------------------------

/// Total energy (translation, rotation, gravity) of the disks now, and its scale (kinetic
/// energy plus m |g| times the box height, per disk), for a tolerance.
fn energy(e: &Engine) -> (f64, f64) {
    let cfg = e.config();
    let f = e.frame();
    let (m, g, r) = (cfg.mass, cfg.gravity, 0.5 * cfg.diameter);
    let (mut total, mut scale) = (0.0, 0.0);
    for k in 0..f.x.len() {
        let kin = 0.5 * m * (f.vx[k] * f.vx[k] + f.vz[k] * f.vz[k]) + 0.5 * Q * m * r * r * f.omega[k] * f.omega[k];
        total += kin + m * g * f.z[k];
        scale += kin + (m * g * cfg.height).abs();
    }
    (total, scale)
}

/// Elastic collisions everywhere (smooth or perfectly rough: both conserve energy), no moving
/// floor, and no gravity in a box periodic in z (where a wrap would change the potential
/// energy).
fn elastic_config() -> impl Strategy<Value = EngineConfig> {
    (small_config(), prop_oneof![Just(-1.0), Just(1.0)], prop_oneof![Just(-1.0), Just(1.0)], prop_oneof![Just(-1.0), Just(1.0)]).prop_map(
        |(mut c, a, b, d)| {
            let elastic = Restitution::Constant { restitution: 1.0 };
            c.pair_law = elastic;
            c.piston_law = elastic;
            c.lid_law = elastic;
            if c.side_law.is_some() {
                c.side_law = Some(elastic);
                c.side_tangential_restitution = d;
            }
            c.pair_tangential_restitution = a;
            c.piston_tangential_restitution = b;
            c.lid_tangential_restitution = d;
            if c.has_piston_boundary() {
                // The height was chosen for the piston's stroke: keep it as a static box.
                c.height += c.amplitude;
                c.amplitude = 0.0;
                c.phase_bins = 0;
            }
            if c.boundary == BoundaryZ::Periodic {
                c.gravity = 0.0;
            }
            c
        },
    )
}

// ----- hostile values ------------------------------------------------------------------------

/// Numbers that break naive validation: NaN, infinities, signed zeros, negatives, the extremes
/// of f64, subnormals, and ordinary values of either sign.
fn hostile_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(-1.0),
        Just(1.0),
        Just(1.0 + f64::EPSILON),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(1e300),
        Just(1e-300),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        -1e3f64..1e3,
        any::<f64>(),
    ]
}

fn hostile_usize(valid: &'static [usize]) -> impl Strategy<Value = usize> {
    prop_oneof![Just(0usize), Just(usize::MAX), Just(u32::MAX as usize), Just(u32::MAX as usize + 1), proptest::sample::select(valid)]
}

/// A field of the config to replace, with its hostile value.
#[derive(Clone, Debug)]
enum Mutation {
    F64(usize, f64),
    Particles(usize),
    PhaseBins(usize),
    ProfileBins(usize),
    Blocks(usize),
    WatchdogEvents(u64),
    Boundary(BoundaryZ),
    Law(usize, Restitution),
}

const F64_FIELDS: usize = 20;

fn set_f64(c: &mut EngineConfig, field: usize, v: f64) {
    match field {
        0 => c.diameter = v,
        1 => c.mass = v,
        2 => c.width = v,
        3 => c.gravity = v,
        4 => c.height = v,
        5 => c.amplitude = v,
        6 => c.frequency = v,
        7 => c.pair_tangential_restitution = v,
        8 => c.piston_tangential_restitution = v,
        9 => c.lid_tangential_restitution = v,
        10 => c.contact_time = v,
        11 => c.initial_speed = v,
        12 => c.warmup_seconds = v,
        13 => c.measure_seconds = v,
        14 => c.sample_interval = v,
        15 => c.watchdog_seconds = v,
        16 => c.snapshot_times.push(v),
        17 => {
            if let Some(t) = c.snapshot_times.first_mut() {
                *t = v;
            }
        }
        18 => c.profile_height = Some(v),
        _ => c.seed = v.to_bits(),
    }
}

fn hostile_law() -> impl Strategy<Value = Restitution> {
    prop_oneof![
        hostile_f64().prop_map(|restitution| Restitution::Constant { restitution }),
        (hostile_f64(), hostile_f64()).prop_map(|(r0, v0)| Restitution::McNamaraFalcon { r0, v0 }),
        (0.3f64..=1.0, hostile_f64()).prop_map(|(r0, v0)| Restitution::McNamaraFalcon { r0, v0 }),
        (hostile_f64(), 0.05f64..1.0).prop_map(|(r0, v0)| Restitution::McNamaraFalcon { r0, v0 }),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        8 => (0..F64_FIELDS, hostile_f64()).prop_map(|(f, v)| Mutation::F64(f, v)),
        1 => hostile_usize(&[1, 2, 60, 200, 200_000_001]).prop_map(Mutation::Particles),
        1 => hostile_usize(&[1, 32, 10_000, 10_001]).prop_map(Mutation::PhaseBins),
        1 => hostile_usize(&[1, 50, 100_000, 100_001]).prop_map(Mutation::ProfileBins),
        1 => hostile_usize(&[1, 2, 10_000, 10_001]).prop_map(Mutation::Blocks),
        1 => prop_oneof![Just(0u64), Just(999), Just(1000), Just(u64::MAX)].prop_map(Mutation::WatchdogEvents),
        1 => prop_oneof![Just(BoundaryZ::PistonLid), Just(BoundaryZ::Walls), Just(BoundaryZ::Periodic), Just(BoundaryZ::Piston)]
            .prop_map(Mutation::Boundary),
        2 => (0usize..3, hostile_law()).prop_map(|(k, l)| Mutation::Law(k, l)),
    ]
}

fn apply(c: &mut EngineConfig, m: &Mutation) {
    match *m {
        Mutation::F64(f, v) => set_f64(c, f, v),
        Mutation::Particles(n) => c.particles = n,
        Mutation::PhaseBins(n) => c.phase_bins = n,
        Mutation::ProfileBins(n) => c.profile_bins = n,
        Mutation::Blocks(n) => c.blocks = n,
        Mutation::WatchdogEvents(n) => c.watchdog_events = n,
        Mutation::Boundary(b) => c.boundary = b,
        Mutation::Law(0, l) => c.pair_law = l,
        Mutation::Law(1, l) => c.piston_law = l,
        Mutation::Law(_, l) => c.lid_law = l,
    }
}

/// The fields of `EngineConfig` (a law's as `pair_law.r0`): the only names an error may give
/// (the Python package maps them to the user's dotted keys).
const ENGINE_FIELDS: &[&str] = &[
    "seed",
    "particles",
    "diameter",
    "mass",
    "width",
    "gravity",
    "boundary",
    "height",
    "amplitude",
    "frequency",
    "pair_law.restitution",
    "pair_law.r0",
    "pair_law.v0",
    "piston_law.restitution",
    "piston_law.r0",
    "piston_law.v0",
    "lid_law.restitution",
    "lid_law.r0",
    "lid_law.v0",
    "pair_tangential_restitution",
    "piston_tangential_restitution",
    "lid_tangential_restitution",
    "contact_time",
    "initial_speed",
    "warmup_seconds",
    "measure_seconds",
    "sample_interval",
    "phase_bins",
    "snapshot_times",
    "profile_bins",
    "profile_height",
    "blocks",
    "watchdog_events",
    "watchdog_seconds",
    "velocity_bands",
    "velocity_bins",
    "fields",
];

/// Whether a valid config would hold more memory than a test should take: many disks, or
/// phase profiles of phase_bins × profile_bins cells (10⁴ × 10⁵ is allowed: 16 GB).
fn too_big_to_build(c: &EngineConfig) -> bool {
    c.particles > 10_000 || c.phase_bins.saturating_mul(c.profile_bins) > 10_000_000 || placement_grid_too_big(c)
}

/// Whether the initial placement's bucket grid, one bucket per d × d of the box and not capped
/// (bug E), would be too large: (L / d) × ((h + A) / d) buckets of 24 bytes.
fn placement_grid_too_big(c: &EngineConfig) -> bool {
    let buckets = (c.width / c.diameter) * ((c.height + c.amplitude) / c.diameter);
    buckets.is_nan() || buckets > 1e6
}

// ----- the properties ------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn random_small_configs_keep_every_invariant(cfg in small_config()) {
        check_run(&cfg)?;
    }

    #[test]
    fn single_disk_configs_keep_every_invariant(cfg in config_in(geometry(Just(1usize), 0.0005..=0.3))) {
        check_run(&cfg)?;
    }

    /// In a box at least four diameters across and four deep (room for a lattice), the disks
    /// must be placed. In narrower boxes, whether N disks fit is a packing problem the area
    /// fraction does not decide (three disks in a ring exactly 3 d round only touch): there the
    /// placement may refuse, but only by naming `particles`.
    #[test]
    fn denser_small_configs_are_placed(cfg in config_in(geometry(2usize..=60, 0.3..=0.5))) {
        cfg.validate().map_err(|e| TestCaseError::fail(format!("the generator made an invalid config ({e}): {}", json(&cfg))))?;
        let depth = cfg.height - if cfg.boundary == BoundaryZ::Periodic { 0.0 } else { cfg.diameter };
        let roomy = cfg.width >= 4.0 * cfg.diameter && depth >= 4.0 * cfg.diameter;
        guarded(&cfg, || {
            match Engine::new(cfg.clone()) {
                Ok(e) => e.check().map_err(|e| TestCaseError::fail(format!("initial state: {e}\nconfig: {}", json(&cfg)))),
                Err(Error::Config { key, .. }) if !roomy && key == "particles" => Ok(()),
                Err(e) => Err(TestCaseError::fail(format!("{e}\nconfig: {}", json(&cfg)))),
            }
        })?;
    }
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn elastic_boxes_conserve_energy(cfg in elastic_config()) {
        guarded(&cfg, || {
            let mut e = Engine::new(cfg.clone()).map_err(|e| TestCaseError::fail(format!("{e}\nconfig: {}", json(&cfg))))?;
            let (e0, scale) = energy(&e);
            let end = e.end_time();
            for k in 0..EVENTS {
                if e.time() >= end {
                    break;
                }
                match e.step() {
                    Ok(_) => {}
                    // h = d leaves a disk no room: an endless sequence of elastic bounces.
                    Err(Error::Stall { .. }) if no_room(&cfg) => break,
                    Err(err) => return Err(TestCaseError::fail(format!("event {k}: {err}\nconfig: {}", json(&cfg)))),
                }
                let (now, _) = energy(&e);
                prop_assert!(
                    (now - e0).abs() <= 1e-9 * scale.max(f64::MIN_POSITIVE),
                    "event {k} at t = {}: energy {now} J, initially {e0} J (scale {scale} J)\nconfig: {}",
                    e.time(), json(&cfg)
                );
            }
            Ok(())
        })?;
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn arbitrary_values_are_accepted_or_refused_by_name(
        base in small_config(),
        mutations in proptest::collection::vec(mutation(), 1..=4),
    ) {
        let mut cfg = base;
        for m in &mutations {
            apply(&mut cfg, m);
        }
        let valid = cfg.validate();
        if valid.is_ok() && (too_big_to_build(&cfg) || cfg.snapshot_times.iter().any(|t| *t == 0.0 && t.is_sign_negative())) {
            // Valid, but beyond what a test may allocate (bug E, and 16 GB of phase profiles:
            // bug F), or a snapshot at t = −0 (bug G): each has its own reproduction below.
            return Ok(());
        }
        guarded(&cfg, || {
            match Engine::new(cfg.clone()) {
                Ok(mut e) => {
                    prop_assert!(valid.is_ok(), "Engine::new accepted what validate() refuses ({:?})", valid);
                    e.check().map_err(|err| TestCaseError::fail(format!("initial state: {err}\nconfig: {cfg:?}")))?;
                    // Hostile but valid values (a huge gravity, a subnormal speed) may well make
                    // the run stall; they must not make it panic, or skip what it must do.
                    let end = e.end_time();
                    if let Ok(true) = e.advance(end, 2000) {
                        prop_assert_eq!(e.counters().samples, expected_samples(&cfg), "samples of a run that reached its end\nconfig: {:?}", cfg);
                    }
                }
                Err(Error::Config { key, value, allowed }) => {
                    prop_assert!(ENGINE_FIELDS.contains(&key.as_str()), "error names {key:?}, not an engine field: {key} = {value}: {allowed}\nconfig: {cfg:?}");
                    prop_assert!(!allowed.is_empty());
                    match valid {
                        Err(v) => prop_assert_eq!(v, Error::Config { key, value, allowed }),
                        // Only the placement may refuse what validate() accepts (bug B).
                        Ok(()) => prop_assert_eq!(key.as_str(), "particles", "config: {:?}", cfg),
                    }
                }
                Err(other) => prop_assert!(false, "Engine::new failed with a non-config error: {other}\nconfig: {cfg:?}"),
            }
            Ok(())
        })?;
    }
}

// ----- minimal reproductions of the bugs found -----------------------------------------------

/// Two disks, elastic, no gravity, between walls 1.5 d apart in a box 10 d wide: at
/// t ≈ 0.5454 s disk 0 crosses the periodic face (x: 0 → L) heading towards disk 1 from the
/// other side, and its partner prediction, made from the pair's positions at the later of their
/// local times (0.5407 s, when the direct image was the near one), finds no contact. At event
/// 1003 (t = 0.54567 s) they overlap by 0.3 d.
fn narrow_ring() -> EngineConfig {
    let elastic = Restitution::Constant { restitution: 1.0 };
    EngineConfig {
        seed: 3,
        particles: 2,
        width: 0.02,
        gravity: 0.0,
        boundary: BoundaryZ::Walls,
        height: 0.003,
        amplitude: 0.0,
        frequency: 0.0,
        pair_law: elastic,
        piston_law: elastic,
        lid_law: elastic,
        contact_time: 0.0,
        initial_speed: 1.0,
        warmup_seconds: 0.0,
        measure_seconds: 1.0,
        sample_interval: 0.1,
        phase_bins: 0,
        ..EngineConfig::paper_bed(1.0)
    }
}

#[test]
fn two_disks_in_a_narrow_ring_do_not_overlap() {
    for neighbours in [Neighbours::Cells, Neighbours::AllPairs] {
        let cfg = EngineConfig { neighbours, ..narrow_ring() };
        let mut e = Engine::new(cfg).unwrap();
        for k in 0..2000 {
            e.step().unwrap();
            if let Err(err) = e.check() {
                panic!("{neighbours:?}, event {k}: {err}");
            }
        }
    }
}

/// 29 disks (d = 2 mm) on a static floor, lid 3.4 mm above it, box 56.7 mm wide: area
/// fraction 0.47. Two staggered rows fit easily (a zigzag with 1.4 mm between the rows needs
/// 1.43 mm across per disk, 41 mm in all), but the lattice of spacing ≥ d needs rows 1.73 mm
/// apart, and random insertion is not tried above 0.3: "particles = 29: the disks do not
/// fit in the box at rest". From the TOML side: `system.particles = 29`, `system.width =
/// 0.0567`, `boundary.height = 0.0034`, `piston.amplitude = 0` and run lengths in seconds.
#[test]
fn thin_bed_of_two_rows_is_placed() {
    let cfg = EngineConfig { particles: 29, width: 0.0567, height: 0.0034, amplitude: 0.0, phase_bins: 0, ..EngineConfig::paper_bed(1.0) };
    cfg.validate().unwrap();
    let e = Engine::new(cfg).unwrap();
    e.check().unwrap();
}

/// 40 disks at area fraction 0.31 between walls, g = 9.8, initial_speed = 0: the lattice puts
/// the bottom row exactly on the floor at rest, and the engine processes
/// `PistonCollision { i: 0 }` at t = 0 with no impact, again and again, until the watchdog
/// reports "simulation stalled at t = 0 s" (with the TC model on: contact_time = 1e-5).
#[test]
fn bed_at_rest_on_a_static_floor_runs() {
    let cfg = EngineConfig {
        particles: 40,
        width: 0.04,
        boundary: BoundaryZ::Walls,
        height: 0.01,
        amplitude: 0.0,
        frequency: 0.0,
        initial_speed: 0.0,
        warmup_seconds: 0.0,
        measure_seconds: 0.05,
        sample_interval: 0.01,
        phase_bins: 0,
        contact_time: 1e-5,
        watchdog_events: 10_000,
        ..EngineConfig::paper_bed(1.0)
    };
    let mut e = Engine::new(cfg).unwrap();
    assert_eq!(e.advance(0.05, u64::MAX), Ok(true));
}

/// One disk at rest in a periodic box without gravity: once the last sample is taken the
/// calendar holds nothing but infinities, and `step()` takes disk 0's empty pair slot for a
/// collision with partner u32::MAX ("index out of bounds: the len is 1 but the index is
/// 4294967295", engine.rs `event_of`). `advance` guards against it, `step()` does not.
#[test]
fn step_with_nothing_left_to_happen_returns() {
    let cfg = EngineConfig { particles: 1, initial_speed: 0.0, ..EngineConfig::elastic_periodic(1, 0.05) };
    let mut e = Engine::new(cfg).unwrap();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        for _ in 0..200 {
            let _ = e.step();
        }
    }));
    assert!(result.is_ok(), "step() panicked");
}

/// One disk under a lid 10³⁰⁰ m high: valid (h ≥ d, the disks fit), but the initial
/// placement's bucket grid has one bucket per d × d of the box, uncapped (the cell grid caps
/// its count at max(8 N, 65536)): (L/d) × (h/d) buckets of 24 bytes. Here the count overflows
/// and `vec!` panics with "capacity overflow"; under a lid 10⁶ m high it asks for 1.2 TB and
/// the failed allocation aborts the process (from Python too: `boundary.height = 1e6`); at
/// 10³ m it quietly takes 1.2 GB. A tiny diameter (1e-300: "index out of bounds" in init.rs)
/// or a huge piston amplitude do the same.
#[test]
fn tall_box_with_one_disk_is_built() {
    for (height, diameter, amplitude) in [(1e300, 0.002, 0.0), (0.1, 1e-300, 0.0), (0.1, 0.002, 1e168)] {
        let cfg = EngineConfig { particles: 1, height, diameter, amplitude, ..EngineConfig::paper_bed(1.0) };
        cfg.validate().unwrap();
        let built = std::panic::catch_unwind(|| Engine::new(cfg.clone()).map(|_| ()));
        assert!(matches!(built, Ok(Ok(()))), "h = {height:e}, d = {diameter:e}, A = {amplitude:e}: {built:?}");
    }
}

/// Bug F (fixed): `run.samples_per_period` = 10⁴ and `output.profile_bins` = 10⁵ were each
/// allowed, and together made the phase-resolved profiles 2 × 10⁹ f64, 16 GB. Expected: the
/// product is refused by name, and the largest allowed product builds in modest memory.
#[test]
fn finest_phase_profiles_fit_in_memory() {
    let cfg = EngineConfig { phase_bins: 10_000, profile_bins: 100_000, ..EngineConfig::paper_bed(1.0) };
    match cfg.validate() {
        Err(Error::Config { key, .. }) => assert_eq!(key, "profile_bins"),
        other => panic!("expected a refusal naming profile_bins, got {other:?}"),
    }
    let cfg = EngineConfig { phase_bins: 10_000, profile_bins: 1_000, ..EngineConfig::paper_bed(1.0) };
    let e = Engine::new(cfg).unwrap();
    assert!(e.memory_bytes() < 1 << 30, "{} bytes", e.memory_bytes());
}

/// A snapshot at t = −0.0 passes validation (−0.0 ≥ 0), but its bit pattern has the sign bit,
/// and the calendar orders non-negative times by their bits: the first `step()` reads leaf 16
/// of a 2-leaf calendar and panics ("index out of bounds: the len is 1 but the index is 16",
/// engine.rs `event_of`), and `advance(end, n)` jumps straight to the end without processing a
/// single event (no samples, no collisions).
#[test]
fn snapshot_at_negative_zero_is_taken() {
    let cfg = EngineConfig { particles: 1, snapshot_times: vec![-0.0], ..EngineConfig::elastic_periodic(1, 0.05) };
    cfg.validate().unwrap();
    let mut e = Engine::new(cfg.clone()).unwrap();
    let end = e.end_time();
    assert_eq!(e.advance(end, 1_000_000), Ok(true));
    assert_eq!(e.counters().samples, expected_samples(&cfg));
    assert_eq!(e.frames().len(), 1);
    let mut e = Engine::new(cfg).unwrap();
    let stepped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| e.step().map(|_| ())));
    assert!(matches!(stepped, Ok(Ok(()))), "{stepped:?}");
}
