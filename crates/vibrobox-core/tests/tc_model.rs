//! The TC model against inelastic collapse (SPEC §2; Luding & McNamara, Granular Matter 1, 113
//! (1998)) and the watchdog that turns a collapse into an error instead of a hang (SPEC §5).
//!
//! The system: 400 disks (d = 2 mm) in a box 0.2 m wide (a two-layer bed at rest) on a static
//! floor (piston-lid with amplitude 0), lid 10 cm up, released as a dilute gas from random
//! positions at 0.5 m/s under g = 9.8, with constant r = 0.7 on every contact. Without the TC
//! model a disk bouncing on the floor with r < 1 makes infinitely many bounces in finite time
//! (flight times shrink by r each bounce), and dense clusters collapse the same way.
//!
//! Run length: with t_c = 10 µs the TC model carries the bed through its landing, but once it
//! rests the disks rattle at a few collisions per t_c each (measured: ≈ 1.5 × 10⁸ events per
//! simulated second for 400 disks, three quarters of them TC-elastic), so a few seconds of the
//! resting bed would cost ~5 × 10⁸ events, minutes of CPU. The test runs to t = 0.3 s, 2.5 times
//! the time at which the t_c = 0 twin stalls (≈ 0.12 s), by which the bed has landed.

use vibrobox_core::{Engine, EngineConfig, Error, Restitution};

const T_END: f64 = 0.3;

fn dropped_bed(contact_time: f64) -> EngineConfig {
    let mut cfg = EngineConfig::paper_bed(2.0);
    cfg.particles = 400;
    cfg.width = 0.2;
    cfg.amplitude = 0.0;
    cfg.height = 0.1;
    let r = Restitution::Constant { restitution: 0.7 };
    (cfg.pair_law, cfg.piston_law, cfg.lid_law) = (r, r, r);
    cfg.contact_time = contact_time;
    cfg.warmup_seconds = 0.0;
    cfg.measure_seconds = 3.0;
    cfg.watchdog_events = 100_000;
    cfg
}

/// With t_c = 10 µs the dropped bed lands without error: the run reaches t = 0.3 s within a
/// budget of 5 × 10⁶ events (it needs ≈ 7 × 10⁵), the invariants hold, and the bed has come
/// down from a mean height of ≈ 5 cm to a few diameters. The TC model was what made that
/// possible: some collisions were made elastic.
#[test]
fn tc_model_lets_the_dropped_bed_land() {
    let cfg = dropped_bed(1e-5);
    let mut e = Engine::new(cfg).unwrap();
    let mean_z = |e: &Engine| {
        let f = e.frame();
        f.z.iter().sum::<f64>() / f.z.len() as f64
    };
    let z0 = mean_z(&e);
    let reached = e.advance(T_END, 5_000_000).expect("no stall with the TC model");
    assert!(reached, "stopped at t = {} after {} events", e.time(), e.counters().events);
    e.check().unwrap();
    let z1 = mean_z(&e);
    assert!(z0 > 0.04 && z1 < 0.004, "mean height {z0} m → {z1} m");
    assert!(e.counters().tc_elastic_collisions > 1000, "{:?}", e.counters());
}

/// The defining property of the TC model: a collision is dissipative only if neither partner
/// collided within the last t_c, so each disk takes part in at most one dissipative collision
/// per t_c. Counting disk participations (2 per pair collision, 1 per wall collision) over a
/// stretch of the resting bed: dissipative participations ≤ N (Δt / t_c + 1). The stretch
/// starts after the landing (t = 0.3 s) where collisions are densest.
#[test]
fn tc_model_bounds_dissipative_collisions() {
    let cfg = dropped_bed(1e-5);
    let (n, tc) = (cfg.particles as f64, cfg.contact_time);
    let mut e = Engine::new(cfg).unwrap();
    assert!(e.advance(T_END, 5_000_000).unwrap());
    let (c0, t0) = (e.counters(), e.time());
    e.advance(f64::INFINITY, 1_000_000).unwrap();
    let (c1, t1) = (e.counters(), e.time());
    let pairs = (c1.pair_collisions - c0.pair_collisions) as f64;
    let walls = (c1.piston_collisions + c1.lid_collisions - c0.piston_collisions - c0.lid_collisions) as f64;
    let elastic = (c1.tc_elastic_collisions - c0.tc_elastic_collisions) as f64;
    // Elastic wall collisions count once, pairs twice; bound the dissipative participations
    // from above by assuming every elastic one was a wall collision.
    let dissipative_participations = 2.0 * pairs + walls - elastic;
    let bound = n * ((t1 - t0) / tc + 1.0);
    eprintln!("pairs {pairs}, walls {walls}, elastic {elastic}, in {:e} s: {dissipative_participations} ≤ {bound}", t1 - t0);
    assert!(
        dissipative_participations >= 0.0 && dissipative_participations <= bound,
        "{dissipative_participations} dissipative participations in {:e} s, bound {bound}",
        t1 - t0
    );
    assert!(pairs + walls > 0.5e6, "the stretch had collisions");
}

/// With t_c = 0 the same drop collapses: the watchdog (here 10⁵ events within 1 ns of simulated
/// time) returns `Error::Stall`, early in the fall (the first disks reach the floor after
/// ≈ 0.1 s). Bounded: if the run ever got through, `advance` stops at 5 × 10⁶ events and the
/// test fails instead of hanging.
#[test]
fn without_tc_the_dropped_bed_stalls() {
    let cfg = dropped_bed(0.0);
    let mut e = Engine::new(cfg).unwrap();
    let outcome = e.advance(3.0, 5_000_000);
    match outcome.clone() {
        Err(Error::Stall { time, events, window, contact_time }) => {
            // Without the TC model the message recommends it.
            assert_eq!(contact_time, 0.0);
            let message = outcome.unwrap_err().to_string();
            assert!(message.contains("a contact time t_c > 0 (collisions.contact_time) usually cures it"), "{message}");
            assert!(time > 0.0 && time < T_END, "stalled at t = {time}");
            assert!(events > 100_000, "{events}");
            assert_eq!(window, 1e-9);
            assert_eq!(e.counters().tc_elastic_collisions, 0);
        }
        Err(other) => panic!("expected a stall, got {other}"),
        Ok(reached) => panic!("no stall: reached = {reached} at t = {} after {} events", e.time(), e.counters().events),
    }
}

/// With t_c > 0 a stall cannot be cured by "t_c > 0": the message says what else to change.
/// Here a watchdog far stricter than the bed (10³ events within 1 s) fires on an ordinary run
/// with t_c = 10 µs.
#[test]
fn a_stall_with_the_tc_model_on_does_not_recommend_it() {
    let cfg = EngineConfig { watchdog_events: 1000, watchdog_seconds: 1.0, ..EngineConfig::paper_bed(1.0) };
    let mut e = Engine::new(cfg).unwrap();
    let outcome = e.advance(1.0, 1_000_000);
    let Err(err @ Error::Stall { contact_time, .. }) = outcome else { panic!("expected a stall, got {outcome:?}") };
    assert_eq!(contact_time, 1e-5);
    let message = err.to_string();
    assert!(!message.contains("t_c > 0"), "{message}");
    assert!(message.contains("although the TC model is on (collisions.contact_time = 0.00001 s)"), "{message}");
    assert!(message.contains("run.watchdog_events"), "{message}");
}
