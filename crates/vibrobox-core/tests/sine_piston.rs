//! The sine piston in the engine (SPEC §6, "Sine drive"; `drive.rs`, `sine.rs`): a bed resting
//! on it, its balances, its dimensional analysis, its fast structures against their twins.
//!
//! - **A bed resting on the sine** at Γ = (A/2)(2πf)²/g = 0.95 (the piston never accelerates
//!   downwards faster than g: the bed stays on it) and 1.05 (it lifts off briefly every
//!   period), in 2D and 3D, runs 300 periods: no stall (the watchdog), no overlap, no disk
//!   below the piston by more than 1.5 times the predictor's skin (`check()` every 2000 events,
//!   and the frames read independently); and the piston carries the bed's weight (momentum
//!   balance).
//!   This is the predictor's hardest case: disks at contact with the surface, carried by it,
//!   for hundreds of periods.
//! - **At contact and separating is not a new collision**: a disk the sine piston bounced is
//!   bounced where it is (raised only if deeper than one skin) and is not met by it again at
//!   the same time.
//! - **The depth stays bounded** without the TC model: a disk carried by the sine, and a
//!   stack collapsing onto it (regressions).
//! - **Momentum and energy balances** of the paper's bed on the sine, 2D and 3D (as
//!   `balances.rs` and `spheres.rs` for the two parabolas).
//! - **Dimensional analysis** at g = 0 with constant r (paper Fig. 4(a)): the sine's peak speed
//!   V = π A f is the only velocity scale, and an exact rescaling of time gives P ∝ V² exactly
//!   (as `scaling.rs` for the two parabolas), 2D and 3D.
//! - **Differential**: tree vs heap and cell grid vs all pairs, bit for bit, on sine beds in
//!   2D and 3D (as `differential.rs` and `spheres.rs`).
//! - The waveform reaches the outputs (piston height and phase at every sample), checkpoints
//!   continue bit for bit, and the two-parabola default is what an old config gets.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::sync::OnceLock;
use vibrobox_core::engine::WallId;
use vibrobox_core::sine::SKIN;
use vibrobox_core::{
    Calendar, Disk, Engine, EngineConfig, EventKind, Frame, Neighbours, ReferenceHeap, Restitution, TournamentTree, Vec3, Vector, Waveform,
};

/// Whether this is a debug build (long runs and the O(N²) twin are then cut short).
fn scaled(n: u64) -> u64 {
    if cfg!(debug_assertions) {
        (n / 20).max(1000)
    } else {
        n
    }
}

fn sine(cfg: EngineConfig) -> EngineConfig {
    EngineConfig { waveform: Waveform::Sine, ..cfg }
}

// ----- a bed resting on the sine -------------------------------------------------------------

/// Drive frequency of the resting beds [Hz]: high, so that 300 periods are 1.5 s of
/// simulated time; the amplitude follows from Γ (A = 2 Γ g/(2πf)², 12 µm at Γ = 0.95).
const REST_F: f64 = 200.0;
const REST_PERIODS: f64 = 300.0;

/// n = 2 layers of 2 mm disks (spheres) in a box 2 cm (1 cm × 1 cm) across: 20 disks (50
/// spheres), started at rest in a lattice on the piston (the lid 3 mm above them makes the box
/// dense enough for the lattice, filled from the bottom), r = 0.5 on every contact, on a sine
/// piston at f = 200 Hz. The bed then stays on the piston: r = 0.5 leaves no periodic bouncing
/// orbit below Γ ≈ π (1 − r)/(1 + r) ≈ 1.05, and at Γ = 0.95 a disk on the surface is pressed
/// against it all the time (−g − Γ g cos 2πft < 0). It is carried by the piston through
/// contacts the TC model makes elastic; t_c = 0.1 ms (T/50) rather than the default 10 µs keeps
/// the chains of such contacts between piston and disks, which cost more events the shorter
/// t_c is (4 × 10⁶ per simulated second at 10 µs), within a test's budget.
fn resting_bed(gamma: f64, dims: u8) -> EngineConfig {
    let base = if dims == 3 {
        EngineConfig::paper_bed_3d(2.0, 0.01)
    } else {
        EngineConfig { particles: 20, width: 0.02, ..EngineConfig::paper_bed(2.0) }
    };
    let w = 2.0 * PI * REST_F;
    let r = Restitution::Constant { restitution: 0.5 };
    EngineConfig {
        height: 2.0 * base.diameter + 0.003,
        amplitude: 2.0 * gamma * base.gravity / (w * w),
        frequency: REST_F,
        pair_law: r,
        piston_law: r,
        lid_law: r,
        contact_time: 1e-4,
        initial_speed: 0.0,
        warmup_seconds: 0.0,
        measure_seconds: REST_PERIODS / REST_F,
        sample_interval: 1.0 / (32.0 * REST_F),
        ..sine(base)
    }
}

/// Every particle of `f` above the piston: its centre at least a radius above the surface, less
/// the predictor's depth bound 1.5 ε (`sine` module doc) and check()'s tolerance of 1e-9 d.
/// Returns the lowest gap found [m].
fn lowest_gap(f: &Frame, radius: f64, diameter: f64) -> f64 {
    let gap = f.z.iter().map(|z| z - radius - f.piston_z).fold(f64::INFINITY, f64::min);
    assert!(gap >= -1.5 * SKIN - 1e-9 * diameter, "at t = {}: a particle {:.3e} m below the piston surface", f.time, -gap);
    gap
}

/// Runs a resting bed to its end with check() and the frame test every 2000 events; returns
/// the summary and the number of events.
fn run_resting<V: Vector>(cfg: &EngineConfig) -> (BTreeMap<String, f64>, u64) {
    let mut e = Engine::<TournamentTree, V>::with_calendar(cfg.clone()).unwrap();
    let end = if cfg!(debug_assertions) { 10.0 / cfg.frequency } else { e.end_time() };
    let (radius, d) = (0.5 * cfg.diameter, cfg.diameter);
    loop {
        let done = e.advance(end, 2000).unwrap_or_else(|err| panic!("Γ-bed ({}D) at t = {}: {err}", V::DIM, e.time()));
        e.check().unwrap_or_else(|err| panic!("{}D: {err}", V::DIM));
        lowest_gap(&e.frame(), radius, d);
        if done {
            break;
        }
    }
    (e.summary(), e.counters().events)
}

/// The resting beds: 300 periods at Γ = 0.95 and 1.05, 2D and 3D, checked all along (module
/// doc), and the piston carries the weight: with the lid never reached, P_piston = N m g / A
/// up to the change of the bed's momentum over the run, |ΔP_z| ≤ N m 2V (V = π A f ≈ 8 mm/s),
/// a part in 10³ of the weight's impulse over 1.5 s; the tolerance is 1 %. A disk that sank
/// through the piston would take its weight off it.
#[test]
fn a_bed_resting_on_the_sine_runs_300_periods() {
    for dims in [2, 3] {
        for gamma in [0.95, 1.05] {
            let cfg = resting_bed(gamma, dims);
            let clock = std::time::Instant::now();
            let (s, events) = if dims == 3 { run_resting::<Vec3>(&cfg) } else { run_resting::<vibrobox_core::vec2::Vec2>(&cfg) };
            let area = if dims == 3 { cfg.width * cfg.depth } else { cfg.width };
            let weight = cfg.particles as f64 * cfg.mass * cfg.gravity / area;
            eprintln!(
                "{dims}D, Γ = {gamma}: {events} events in {:.1} s, P_piston = {:.5e}, P_lid = {:.3e}, N m g / A = {weight:.5e}, {} piston collisions",
                clock.elapsed().as_secs_f64(),
                s["piston_pressure"],
                s["lid_pressure"],
                s["piston_collisions"]
            );
            if cfg!(debug_assertions) {
                continue;
            }
            assert_eq!(s["lid_collisions"], 0.0, "{dims}D, Γ = {gamma}: the bed reached the lid");
            let p = s["piston_pressure"];
            assert!((p - weight).abs() <= 0.01 * weight, "{dims}D, Γ = {gamma}: P_piston = {p}, N m g / A = {weight}");
        }
    }
}

// ----- at contact and separating is not a new collision --------------------------------------

/// After every collision with the sine piston the disk is where its flight brought it (it is
/// bounced, not moved, unless found deeper than one skin), within one skin of the surface,
/// moving away from it, and the piston does not meet it again at the same time: 2 × 10⁵ events of the paper's
/// bed on the sine.
#[test]
fn a_disk_bounced_by_the_sine_separates_and_is_not_hit_again_at_once() {
    let cfg = sine(EngineConfig::paper_bed(2.0));
    let radius = 0.5 * cfg.diameter;
    let mut e = Engine::new(cfg.clone()).unwrap();
    let mut last_hit = vec![f64::NEG_INFINITY; cfg.particles];
    let mut hits = 0;
    let w = 2.0 * PI * cfg.frequency;
    for k in 0..scaled(200_000) {
        let before = e.disks().to_vec();
        let ev = e.step().unwrap_or_else(|err| panic!("event {k}: {err}"));
        if let EventKind::WallCollision { i, wall: WallId::Piston } = ev {
            let t = e.time();
            let d = e.disks()[i];
            let (flown, _) = before[i].at(t, cfg.gravity);
            let surface = e.piston_height(t);
            if flown.z - surface - radius >= -SKIN {
                assert_eq!(d.pos.z.to_bits(), flown.z.to_bits(), "event {k}: disk {i} was moved");
            }
            let gap = d.pos.z - surface - radius;
            assert!((-SKIN * (1.0 + 1e-6)..=SKIN).contains(&gap), "event {k}: disk {i} collided {gap:e} m from its contact height");
            let piston_speed = 0.5 * cfg.amplitude * w * (w * t).sin();
            assert!(d.vel.z > piston_speed - 1e-9, "event {k}: disk {i} not separating: {} vs piston {piston_speed}", d.vel.z);
            assert!(t > last_hit[i], "event {k}: disk {i} hit twice at t = {t}");
            last_hit[i] = t;
            hits += 1;
        }
    }
    assert!(hits > scaled(200_000) / 50, "only {hits} piston collisions");
}

/// A disk carried by the sine without the TC model (regression: the depths of the skin must
/// not add up). One disk at rest on a piston at Γ = 0.5 (f = 50 Hz, A = 50 µm), r = 0.5,
/// t_c = 0: its bounces shrink until they no longer open the gap beyond the predictor's skin,
/// and from then on each contact is reported once the disk has sunk half the skin below where
/// its search started (`sine` module doc, resting mode). Measured with the sinking not stopped
/// at −ε (h_b = min(h(s), 0) instead of max(min(h(s), 0), −ε/2)) the disk sinks by ε/2 =
/// 5e-13 m per contact, 4e-10 m after the first thousand events, where check() and the frames
/// find it below the piston. As it is, the disk collapses onto the surface at −ε (an inelastic
/// collapse: without the TC model nothing stops it) and is carried there, its depth held at ε
/// by the wall handler against rounding; measured: 2e-10 s of simulated time per contact, so
/// time advances (no stall: more than 10⁻⁶ s over the last 5 × 10⁴ events asserted), and the
/// disk stays within 1.5 ε of the surface for all 10⁵ contacts.
#[test]
fn a_disk_carried_by_the_sine_without_the_tc_model_does_not_sink() {
    let w = 2.0 * PI * 50.0;
    let r = Restitution::Constant { restitution: 0.5 };
    let cfg = EngineConfig {
        particles: 1,
        width: 0.006,
        amplitude: 2.0 * 0.5 * 9.8 / (w * w),
        frequency: 50.0,
        pair_law: r,
        piston_law: r,
        lid_law: r,
        contact_time: 0.0,
        initial_speed: 0.0,
        ..sine(EngineConfig::paper_bed(1.0))
    };
    let (radius, d) = (0.5 * cfg.diameter, cfg.diameter);
    let mut e = Engine::new(cfg).unwrap();
    let events = scaled(100_000);
    let mut t_half = 0.0;
    for k in 0..events {
        if k == events / 2 {
            t_half = e.time();
        }
        e.step().unwrap_or_else(|err| panic!("event {k}: {err}"));
        if k % 1000 == 0 {
            e.check().unwrap_or_else(|err| panic!("event {k}: {err}"));
            lowest_gap(&e.frame(), radius, d);
        }
    }
    let c = e.counters();
    eprintln!("t = {}, {c:?}", e.time());
    assert!(c.piston_collisions > events / 3, "{c:?}");
    assert!(
        e.time() - t_half > 1e-6,
        "time stands still: t = {} after {} piston collisions, {t_half} half-way",
        e.time(),
        c.piston_collisions
    );
}

/// A stack collapsing on the sine without the TC model (regression, found by
/// `fuzz_engine.rs`): 9 disks in a box 3 diameters wide on a nearly still sine piston (A = 1 µm,
/// 5 Hz), r = 0.33 between disks, t_c = 0, dropped from rest. The columns collapse inelastically
/// onto the piston. When the engine put a disk the piston bounced back onto its surface, that
/// disk pressed, each time by as much as it had sunk (up to half the skin), into the disk
/// resting on it: check() found them overlapping by 2.09e-12 m after 376 events, and the
/// overlap grew to 1.5e-9 m over 2 × 10⁵ events. Bounced where it is, the disk presses into
/// nothing: no overlap beyond 1e-9 d (check() allows no more on the sine than elsewhere), and
/// every disk within 1.5 ε of the surface. Every event is checked; the watchdog may stop the
/// collapse (without the TC model that is physics).
#[test]
fn a_stack_collapsing_on_the_sine_without_the_tc_model_keeps_the_invariants() {
    let json = r#"{"seed":12730025981106,"particles":9,"diameter":0.002,"mass":0.00003,"width":0.006,"gravity":9.8,
        "boundary":"piston-lid","height":0.04096724047718027,"amplitude":1e-6,"frequency":5.0,"waveform":"sine",
        "pair_law":{"law":"constant","restitution":0.32931839746591574},"piston_law":{"law":"constant","restitution":1.0},
        "lid_law":{"law":"constant","restitution":1.0},"pair_tangential_restitution":-1.0,"piston_tangential_restitution":-1.0,
        "lid_tangential_restitution":-1.0,"contact_time":0.0,"initial_speed":0.0,"warmup_seconds":0.0,
        "measure_seconds":0.11991095576821206,"sample_interval":0.029977738942053016,"phase_bins":0,
        "snapshot_times":[0.23982191153642413],"profile_bins":1,"blocks":2,"watchdog_events":1000,"watchdog_seconds":1e-9,
        "neighbours":"cells","velocity_bands":1,"velocity_bins":2}"#;
    let cfg = EngineConfig::from_json(json).unwrap();
    let mut e = Engine::new(cfg).unwrap();
    for k in 0..3000 {
        match e.step() {
            Ok(_) => e.check().unwrap_or_else(|err| panic!("event {k}: {err}")),
            Err(vibrobox_core::Error::Stall { .. }) => break,
            Err(err) => panic!("event {k}: {err}"),
        }
    }
    assert!(e.counters().piston_collisions > 0);
}

// ----- momentum and energy balances -----------------------------------------------------------

/// A bed run for the balances: 10 s measured (200 periods at 20 Hz) after 10 periods of
/// warm-up, with frames at the window's ends.
struct BedRun {
    summary: BTreeMap<String, f64>,
    cfg: EngineConfig,
    start: Frame,
    end: Frame,
}

fn bed_run<V: Vector>(cfg: EngineConfig) -> BedRun {
    let mut e = Engine::<TournamentTree, V>::with_calendar(cfg.clone()).unwrap();
    assert!(e.advance(cfg.warmup_seconds, u64::MAX).unwrap());
    let start = e.frame();
    assert!(e.advance(e.end_time(), u64::MAX).unwrap());
    let end = e.frame();
    let summary = e.summary();
    assert_eq!(summary["measured_seconds"], cfg.measure_seconds, "every block completed");
    BedRun { summary, cfg, start, end }
}

/// The paper's bed (n = 2, 200 disks in 20 cm, A = 25 mm, f = 20 Hz, r(v)) on the sine, and
/// its 3D twin (200 spheres in 2 cm × 2 cm), shared by the balance tests.
fn sine_beds() -> &'static [BedRun; 2] {
    static RUNS: OnceLock<[BedRun; 2]> = OnceLock::new();
    RUNS.get_or_init(|| {
        let measure = if cfg!(debug_assertions) { 1.0 } else { 10.0 };
        let two = EngineConfig { measure_seconds: measure, ..sine(EngineConfig::paper_bed(2.0)) };
        let three = EngineConfig { measure_seconds: measure, ..sine(EngineConfig::paper_bed_3d(2.0, 0.02)) };
        [bed_run::<vibrobox_core::vec2::Vec2>(two), bed_run::<Vec3>(three)]
    })
}

fn cross_section(cfg: &EngineConfig) -> f64 {
    if cfg.dimensions == 3 {
        cfg.width * cfg.depth
    } else {
        cfg.width
    }
}

fn momentum_z(f: &Frame, m: f64) -> f64 {
    m * f.vz.iter().sum::<f64>()
}

fn energy(f: &Frame, m: f64, g: f64) -> f64 {
    let vy = |k: usize| f.vy.get(k).copied().unwrap_or(0.0);
    (0..f.x.len()).map(|k| 0.5 * m * (f.vx[k] * f.vx[k] + vy(k) * vy(k) + f.vz[k] * f.vz[k]) + m * g * f.z[k]).sum()
}

/// Momentum balance on the sine: P_piston − P_lid = N m g / A (A = L in 2D, L_x L_y in 3D)
/// within 3 standard errors and within 2 %. Over τ = 10 s the change of the bed's momentum
/// contributes at most N m 2V/(τ A), V = π A f = 1.57 m/s, i.e. 1.6 % of the weight: 2 % is a
/// real test of the bookkeeping, as in `balances.rs`. The errors are the engine's jackknife
/// errors of the two pressures in quadrature. And the exact identity behind it:
/// (P_piston − P_lid − N m g / A) τ A = ΔP_z over the window, to 1e-9 of the piston's impulse.
#[test]
fn piston_minus_lid_pressure_is_the_weight_on_the_sine() {
    for BedRun { summary: s, cfg, start, end } in sine_beds() {
        let (tau, area, n) = (cfg.measure_seconds, cross_section(cfg), cfg.particles as f64);
        let weight = n * cfg.mass * cfg.gravity / area;
        let diff = s["piston_pressure"] - s["lid_pressure"];
        let err = s["piston_pressure_err"].hypot(s["lid_pressure_err"]);
        let dims = cfg.dimensions;
        eprintln!("{dims}D sine bed: P_piston − P_lid = {diff:.5} ± {err:.5}, N m g / A = {weight:.5}");
        let lhs = diff * tau * area - n * cfg.mass * cfg.gravity * tau;
        let dp = momentum_z(end, cfg.mass) - momentum_z(start, cfg.mass);
        let impulse = s["piston_pressure"] * tau * area;
        assert!((lhs - dp).abs() <= 1e-9 * impulse, "{dims}D: impulses − weight × τ = {lhs:e}, ΔP_z = {dp:e}");
        if cfg!(debug_assertions) {
            continue;
        }
        assert!(err > 0.0 && err.is_finite());
        assert!((diff - weight).abs() <= 3.0 * err, "{dims}D: P_piston − P_lid = {diff}, N m g / A = {weight}, σ = {err}");
        assert!((diff - weight).abs() <= 0.02 * weight, "{dims}D: P_piston − P_lid = {diff}, N m g / A = {weight}");
        assert!(s["lid_pressure"] > 0.1 * weight, "{dims}D: the lid is pushed: {}", s["lid_pressure"]);
    }
}

/// Energy balance on the sine: power injected by the piston = power dissipated in collisions
/// within 3 standard errors and 2 % (the change of the energy over 10 s is a few 1e-4 W, 0.2 %
/// of what is injected), and the exact identity (injected − dissipated) τ = ΔE (kinetic +
/// potential) over the window, to 1e-9 of the energy injected.
#[test]
fn power_injected_is_power_dissipated_on_the_sine() {
    for BedRun { summary: s, cfg, start, end } in sine_beds() {
        let (tau, dims) = (cfg.measure_seconds, cfg.dimensions);
        let (pin, pout) = (s["power_injected"], s["power_dissipated"]);
        let de = energy(end, cfg.mass, cfg.gravity) - energy(start, cfg.mass, cfg.gravity);
        assert!(
            ((pin - pout) * tau - de).abs() <= 1e-9 * pin * tau,
            "{dims}D: work − dissipation = {:e} J, ΔE = {de:e} J",
            (pin - pout) * tau
        );
        let err = s["power_injected_err"].hypot(s["power_dissipated_err"]);
        eprintln!("{dims}D sine bed: injected {pin:.5e} W, dissipated {pout:.5e} W, σ = {err:.2e}");
        if cfg!(debug_assertions) {
            continue;
        }
        assert!(pin > 0.0 && err > 0.0 && err.is_finite());
        assert!((pin - pout).abs() <= 3.0 * err, "{dims}D: injected {pin} W, dissipated {pout} W, σ = {err}");
        assert!((pin - pout).abs() <= 0.02 * pout, "{dims}D: injected {pin} W, dissipated {pout} W");
    }
}

// ----- dimensional analysis -------------------------------------------------------------------

/// The weightless bed of `scaling.rs` on the sine: n = 1 layer (100 disks in 20 cm; in 3D 100
/// spheres in 2 cm × 2 cm... n = N d²/(L_x L_y) = 1), A = 25 mm, lid 15 mm above the bed,
/// g = 0, r = 0.95 everywhere, t_c, the initial speed and the sampling scaled with the
/// frequency so that V = π A f is the only time scale left.
fn weightless_sine_bed(dims: u8, frequency: f64) -> EngineConfig {
    let base = if dims == 3 { EngineConfig::paper_bed_3d(1.0, 0.02) } else { EngineConfig::paper_bed(1.0) };
    let r = Restitution::Constant { restitution: 0.95 };
    let s = frequency / 20.0;
    EngineConfig {
        gravity: 0.0,
        seed: 3,
        pair_law: r,
        piston_law: r,
        lid_law: r,
        frequency,
        contact_time: 1e-5 / s,
        initial_speed: 0.5 * s,
        warmup_seconds: 50.0 / frequency,
        measure_seconds: 40.0 / frequency,
        sample_interval: 1.0 / (32.0 * frequency),
        ..sine(base)
    }
}

fn summary_of<V: Vector>(cfg: EngineConfig) -> BTreeMap<String, f64> {
    let mut e = Engine::<TournamentTree, V>::with_calendar(cfg).unwrap();
    e.run().unwrap();
    e.summary()
}

/// Dimensional analysis at g = 0 with constant r on the sine (paper Sec. III B, Fig. 4(a)):
/// doubling f at fixed A doubles V = π A f and halves every time, and with t_c, the initial
/// speed and the sampling scaled alike, every product v × t and every event time scales
/// exactly in binary floating point, the sine's phase t f included — and so does every step of
/// its contact predictor (its bound on the gap's curvature quadruples, its skin is a length).
/// So the run at 40 Hz is the run at 20 Hz with time halved, bit for bit: P exactly 4 P
/// (P ∝ V²), N_c exactly 2 N_c (N_c ∝ V), ΔI exactly 2 ΔI, T exactly 4 T, the power exactly
/// 8 times, the same collisions. In 2D and in 3D.
#[test]
fn power_of_two_rescaling_of_time_is_exact_on_the_sine() {
    for dims in [2, 3] {
        let (slow, fast) = (weightless_sine_bed(dims, 20.0), weightless_sine_bed(dims, 40.0));
        let (a, b) = if dims == 3 {
            (summary_of::<Vec3>(slow), summary_of::<Vec3>(fast))
        } else {
            (summary_of::<vibrobox_core::vec2::Vec2>(slow), summary_of::<vibrobox_core::vec2::Vec2>(fast))
        };
        for (key, factor) in [
            ("lid_pressure", 4.0),
            ("piston_pressure", 4.0),
            ("lid_collision_rate", 2.0),
            ("piston_collision_rate", 2.0),
            ("pair_collision_rate", 2.0),
            ("lid_impulse", 2.0),
            ("piston_impulse", 2.0),
            ("temperature", 4.0),
            ("power_injected", 8.0),
            ("collisions", 1.0),
            ("tc_elastic_collisions", 1.0),
            ("events", 1.0),
        ] {
            assert_eq!(b[key].to_bits(), (factor * a[key]).to_bits(), "{dims}D: {key}: {} at 2f vs {} × {}", b[key], factor, a[key]);
        }
        let want = if cfg!(debug_assertions) { 1e3 } else { 1e4 };
        assert!(a["collisions"] > want && a["lid_collisions"] > 0.0, "{dims}D: {} collisions", a["collisions"]);
    }
}

// ----- differential: the fast structures against their twins ---------------------------------

/// The sine systems compared: the paper's bed on the sine (2D), its 3D twin, and the resting
/// beds at Γ = 1.05 (disks at contact with the surface, the predictor's skin at work), which
/// barely move and so cross no cell boundary.
fn sine_systems() -> Vec<(&'static str, EngineConfig)> {
    vec![
        ("2D sine bed", sine(EngineConfig::paper_bed(2.0))),
        ("3D sine bed", sine(EngineConfig::paper_bed_3d(2.0, 0.02))),
        ("2D resting bed", resting_bed(1.05, 2)),
        ("3D resting bed", resting_bed(1.05, 3)),
    ]
}

fn resting(name: &str) -> bool {
    name.contains("resting")
}

fn bits<V: Vector>(d: &Disk<V>) -> Vec<u64> {
    let spin = V::spin_components(d.omega);
    (0..V::DIM).flat_map(|k| [d.pos.axis(k), d.vel.axis(k)]).chain([d.t]).chain(spin).map(f64::to_bits).collect()
}

fn same_states<V: Vector>(a: &[Disk<V>], b: &[Disk<V>]) -> Result<(), String> {
    match a.iter().zip(b).position(|(x, y)| bits(x) != bits(y)) {
        None if a.len() == b.len() => Ok(()),
        None => Err(format!("{} vs {} particles", a.len(), b.len())),
        Some(i) => Err(format!("particle {i}: {:?} vs {:?}", a[i], b[i])),
    }
}

/// Tree calendar vs heap calendar: every event the same kind, participants and time to the
/// bit (10⁵ events in 2D, 5 × 10⁴ in 3D), the same states and counters at the end.
fn tree_vs_heap<V: Vector>(name: &str, cfg: EngineConfig, events: u64) {
    let mut tree = Engine::<TournamentTree, V>::with_calendar(cfg.clone()).unwrap();
    let mut heap = Engine::<ReferenceHeap, V>::with_calendar(cfg).unwrap();
    let mut pistons = 0;
    for k in 0..events {
        let a = tree.step().unwrap_or_else(|e| panic!("{name}: tree engine failed at event {k}: {e}"));
        let b = heap.step().unwrap_or_else(|e| panic!("{name}: heap engine failed at event {k}: {e}"));
        assert!(
            a == b && tree.time().to_bits() == heap.time().to_bits(),
            "{name}: event {k} differs: {a:?} at {:e} vs {b:?} at {:e}",
            tree.time(),
            heap.time()
        );
        pistons += matches!(a, EventKind::WallCollision { wall: WallId::Piston, .. }) as u64;
    }
    same_states(tree.disks(), heap.disks()).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(tree.counters(), heap.counters(), "{name}");
    assert!(
        pistons > events / 100 && tree.counters().pair_collisions > events / 20,
        "{name}: {pistons} piston collisions, {:?}",
        tree.counters()
    );
}

#[test]
fn tree_calendar_matches_reference_heap_on_the_sine() {
    for (name, cfg) in sine_systems() {
        if cfg.dimensions == 3 {
            tree_vs_heap::<Vec3>(name, cfg, scaled(50_000));
        } else {
            tree_vs_heap::<vibrobox_core::vec2::Vec2>(name, cfg, scaled(100_000));
        }
    }
}

fn run_to_collisions<C: Calendar, V: Vector>(e: &mut Engine<C, V>, n: usize, name: &str) {
    while e.trace().len() < n {
        e.step().unwrap_or_else(|err| panic!("{name}: {err}"));
    }
}

/// Cell grid vs all pairs: the first physical events (10⁵ in 2D, 2 × 10⁴ in 3D) are the same
/// events at the same times to the bit, and then every particle's stored state is the same to
/// the bit.
fn grid_vs_all_pairs<V: Vector>(name: &str, cfg: EngineConfig, collisions: usize) {
    let mut cells = Engine::<TournamentTree, V>::with_calendar(cfg.clone()).unwrap();
    let mut all = Engine::<TournamentTree, V>::with_calendar(EngineConfig { neighbours: Neighbours::AllPairs, ..cfg }).unwrap();
    cells.enable_trace();
    all.enable_trace();
    run_to_collisions(&mut cells, collisions, name);
    run_to_collisions(&mut all, collisions, name);
    let (a, b) = (cells.trace(), all.trace());
    assert_eq!(a.len(), b.len(), "{name}: one step adds at most one physical event");
    if let Some(k) = (0..a.len()).find(|&k| a[k].0.to_bits() != b[k].0.to_bits() || a[k].1 != b[k].1) {
        panic!("{name}: physical event {k} differs: {:?} (cells) vs {:?} (all pairs)", a[k], b[k]);
    }
    same_states(cells.disks(), all.disks()).unwrap_or_else(|e| panic!("{name}: {e}"));
    let (ca, cb) = (cells.counters().cell_crossings, all.counters().cell_crossings);
    assert!(ca > cb || resting(name) && ca >= cb, "{name}: the grid was not exercised ({ca} crossings, {cb} in the twin)");
    let pistons = a.iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { wall: WallId::Piston, .. })).count();
    assert!(pistons > collisions / 100, "{name}: {pistons} piston collisions");
}

#[test]
fn cell_grid_matches_all_pairs_on_the_sine() {
    for (name, cfg) in sine_systems() {
        if cfg.dimensions == 3 {
            grid_vs_all_pairs::<Vec3>(name, cfg, scaled(20_000) as usize);
        } else {
            grid_vs_all_pairs::<vibrobox_core::vec2::Vec2>(name, cfg, scaled(100_000) as usize);
        }
    }
}

// ----- outputs, checkpoints, the default ------------------------------------------------------

/// The waveform reaches the outputs: at every sample the piston height is −(A/2)(1 + cos 2πft)
/// (to 1e-15 m; the engine takes the cosine of the reduced phase) and the phase t f mod 1.
#[test]
fn samples_follow_the_sine() {
    let cfg = EngineConfig { measure_seconds: 0.2, warmup_seconds: 0.0, ..sine(EngineConfig::paper_bed(1.0)) };
    let mut e = Engine::new(cfg.clone()).unwrap();
    e.run().unwrap();
    let s = e.timeseries();
    assert!(s.time.len() > 100);
    let (a, f) = (cfg.amplitude, cfg.frequency);
    for k in 0..s.time.len() {
        let t = s.time[k];
        let want = -0.5 * a * (1.0 + (2.0 * PI * f * t).cos());
        assert!((s.piston_z[k] - want).abs() < 1e-15, "t = {t}: piston at {}, want {want}", s.piston_z[k]);
        let phase = (t * f).fract();
        assert!((s.piston_phase[k] - phase).abs() < 1e-12, "t = {t}: phase {}", s.piston_phase[k]);
    }
}

/// A run on the sine continued from a checkpoint is bit-identical to one that never stopped
/// (the waveform comes back with the config), in 2D and 3D.
#[test]
fn checkpoints_on_the_sine_continue_bit_for_bit() {
    fn continues<V: Vector>(cfg: EngineConfig) {
        let mut a = Engine::<TournamentTree, V>::with_calendar(cfg).unwrap();
        a.advance(0.2, u64::MAX).unwrap();
        let bytes = a.save_checkpoint().unwrap();
        let mut b = Engine::<TournamentTree, V>::load_checkpoint(&bytes).unwrap();
        assert_eq!(b.config().waveform, Waveform::Sine);
        let end = a.end_time();
        a.advance(end, u64::MAX).unwrap();
        b.advance(end, u64::MAX).unwrap();
        same_states(a.disks(), b.disks()).unwrap();
        assert_eq!(a.counters(), b.counters());
        assert_eq!(format!("{:?}", a.summary()), format!("{:?}", b.summary()));
    }
    continues::<vibrobox_core::vec2::Vec2>(EngineConfig { measure_seconds: 0.5, ..sine(EngineConfig::paper_bed(2.0)) });
    continues::<Vec3>(EngineConfig { measure_seconds: 0.5, ..sine(EngineConfig::paper_bed_3d(2.0, 0.02)) });
}

/// An old config (no `waveform`) is the two-parabola piston, and writes no `waveform`; the sine
/// is written and read back; anything else is refused naming the field.
#[test]
fn waveform_defaults_to_two_parabolas() {
    let old = EngineConfig::paper_bed(1.0);
    assert_eq!(old.waveform, Waveform::TwoParabola);
    let json = serde_json::to_string(&old).unwrap();
    assert!(!json.contains("waveform"), "{json}");
    let s = serde_json::to_string(&sine(old.clone())).unwrap();
    assert!(s.contains(r#""waveform":"sine""#), "{s}");
    assert_eq!(EngineConfig::from_json(&s).unwrap(), sine(old.clone()));
    let bad = json.replacen('{', r#"{"waveform":"square","#, 1);
    match EngineConfig::from_json(&bad) {
        Err(vibrobox_core::Error::Config { key, value, allowed }) => {
            assert_eq!((key.as_str(), value.as_str()), ("waveform", "\"square\""));
            assert!(allowed.contains("two-parabola") && allowed.contains("sine"), "{allowed}");
        }
        other => panic!("a square wave was not refused by name: {other:?}"),
    }
    // The same bed on either waveform differs: the drive is used.
    let (mut a, mut b) = (Engine::new(old.clone()).unwrap(), Engine::new(sine(old)).unwrap());
    a.advance(0.1, u64::MAX).unwrap();
    b.advance(0.1, u64::MAX).unwrap();
    assert_ne!(a.piston_height(0.1 / 3.0), b.piston_height(0.1 / 3.0));
    assert_ne!(a.counters(), b.counters());
}
