//! No overlap, ever (hard disks, SPEC §2 and §5): long dense inelastic runs with the invariant
//! checker `Engine::check()` called every few thousand events.
//!
//! `check()` verifies: no two disks closer than d (1 − 1e-9) (the rounding left by exact
//! contact prediction is ~1e-16 d; 1e-9 d flags any missed or late collision while tolerating
//! rounding), every disk inside the box (above the piston surface + d/2 and below the lid
//! − d/2, within 1e-9 d), every disk in the cell its position says, and a calendar consistent
//! with the predictions and with no event in the past. A missed collision makes two disks
//! interpenetrate by ~ v × (time to the next check), orders of magnitude above 1e-9 d.
//!
//! Run lengths are cut by 10 in debug builds (same checks, fewer events).

use vibrobox_core::{Engine, EngineConfig, Restitution};

fn scaled(events: u64) -> u64 {
    if cfg!(debug_assertions) {
        events / 10
    } else {
        events
    }
}

/// Runs `events` events (or to the end of the run), calling `check()` every `every` events.
/// Returns the number of checks made.
fn run_checked(name: &str, cfg: EngineConfig, events: u64, every: u64) -> Engine {
    let mut e = Engine::new(cfg).unwrap();
    e.check().unwrap_or_else(|err| panic!("{name}: initial state: {err}"));
    let end = e.end_time();
    let mut checks = 0u64;
    while e.counters().events < events {
        let reached = e.advance(end, every).unwrap_or_else(|err| panic!("{name}: {err}"));
        e.check().unwrap_or_else(|err| panic!("{name}: after {} events: {err}", e.counters().events));
        checks += 1;
        if reached {
            break;
        }
    }
    eprintln!("{name}: {checks} checks, t = {} s, {:?}", e.time(), e.counters());
    assert!(checks >= 10, "{name}: only {checks} checks");
    e
}

/// The paper's deepest bed: n = 8 layers (800 disks), f = 20 Hz, r(v) (paper Eq. (1)) on every
/// contact, t_c = 10 µs; 1.5 × 10⁶ events.
#[test]
fn paper_bed_eight_layers_never_overlaps() {
    let cfg = EngineConfig::paper_bed(8.0);
    let e = run_checked("paper bed n = 8", cfg, scaled(1_500_000), 5_000);
    assert!(e.counters().pair_collisions > scaled(300_000), "{:?}", e.counters());
}

/// Fig. 3(b)'s regime: constant r = 0.7 at n = 3, f = 30 Hz, where the disks form a tight
/// cluster pressed against the lid (SPEC §4); the TC model keeps it from collapsing.
#[test]
fn clustered_bed_with_r_0_7_never_overlaps() {
    let mut cfg = EngineConfig::paper_bed(3.0);
    let r = Restitution::Constant { restitution: 0.7 };
    (cfg.pair_law, cfg.piston_law, cfg.lid_law) = (r, r, r);
    cfg.frequency = 30.0;
    cfg.warmup_seconds = 0.0;
    cfg.measure_seconds = 2.0;
    let e = run_checked("r = 0.7 cluster", cfg, scaled(1_500_000), 5_000);
    assert!(e.counters().tc_elastic_collisions > 0, "the dense cluster should engage the TC model");
}

/// A dense periodic gas (area fraction 0.7, 1000 disks, no gravity) with r = 0.9 and
/// t_c = 10 µs: it cools (Haff's law: its speeds fall by many decades, so simulated time runs
/// far ahead) and clusters; 1.5 × 10⁶ events, two thirds of them collisions.
#[test]
fn dense_inelastic_periodic_gas_never_overlaps() {
    let mut cfg = EngineConfig::elastic_periodic(1000, 0.7);
    cfg.pair_law = Restitution::Constant { restitution: 0.9 };
    cfg.contact_time = 1e-5;
    cfg.measure_seconds = 1e9;
    cfg.sample_interval = 1e6;
    let e = run_checked("dense gas", cfg, scaled(1_500_000), 5_000);
    assert!(e.counters().pair_collisions > scaled(500_000), "{:?}", e.counters());
}

/// Rough disks (r_t = 0.3 between disks, 0 at the walls) in a 4-layer bed with r(v): the
/// tangential impulses change the translational velocities too, and must not cause overlaps.
#[test]
fn rough_disk_bed_never_overlaps() {
    let mut cfg = EngineConfig::paper_bed(4.0);
    cfg.pair_tangential_restitution = 0.3;
    cfg.piston_tangential_restitution = 0.0;
    cfg.lid_tangential_restitution = 0.0;
    let e = run_checked("rough bed", cfg, scaled(1_000_000), 5_000);
    assert!(e.counters().pair_collisions > 0);
}
