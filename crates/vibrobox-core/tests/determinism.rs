//! Determinism (SPEC §5: "the same config and seed give bit-identical results on the same
//! build"; STYLE: a test that two runs with one seed are bit-identical). Comparisons are exact:
//! f64 bit patterns, no tolerance.

use std::collections::BTreeMap;
use vibrobox_core::{Disk, Engine, EngineConfig};

fn bits(d: &Disk) -> [u64; 6] {
    [d.pos.x, d.pos.z, d.vel.x, d.vel.z, d.t, d.omega].map(f64::to_bits)
}

fn summary_bits(s: &BTreeMap<String, f64>) -> Vec<(String, u64)> {
    s.iter().map(|(k, v)| (k.clone(), v.to_bits())).collect()
}

fn finished(cfg: EngineConfig) -> Engine {
    let mut e = Engine::new(cfg).unwrap();
    e.run().unwrap();
    e
}

/// The paper's bed (n = 2, r(v), 2.5 s): one seed, two runs, the same summary (every key, every
/// bit, NaNs included), the same final disk states, counters and time series.
#[test]
fn one_seed_gives_bit_identical_runs() {
    let cfg = EngineConfig::paper_bed(2.0);
    let (a, b) = (finished(cfg.clone()), finished(cfg));
    assert_eq!(summary_bits(&a.summary()), summary_bits(&b.summary()));
    assert!(a.disks().iter().map(bits).eq(b.disks().iter().map(bits)), "final states differ");
    assert_eq!(a.counters(), b.counters());
    let (sa, sb) = (a.timeseries(), b.timeseries());
    assert!(sa.kinetic_energy.iter().map(|x| x.to_bits()).eq(sb.kinetic_energy.iter().map(|x| x.to_bits())));
    assert!(sa.lid_momentum.iter().map(|x| x.to_bits()).eq(sb.lid_momentum.iter().map(|x| x.to_bits())));
    assert!(a.counters().collisions() > 10_000);
}

/// Another seed gives another run: different initial and final states and different averages.
#[test]
fn another_seed_gives_another_run() {
    let cfg = EngineConfig::paper_bed(2.0);
    let other = EngineConfig { seed: 2, ..cfg.clone() };
    assert_ne!(
        Engine::new(cfg.clone()).unwrap().disks().iter().map(bits).collect::<Vec<_>>(),
        Engine::new(other.clone()).unwrap().disks().iter().map(bits).collect::<Vec<_>>(),
        "the seed does not reach the initial state"
    );
    let (a, b) = (finished(cfg), finished(other));
    let (sa, sb) = (a.summary(), b.summary());
    for key in ["lid_pressure", "piston_pressure", "temperature", "collisions"] {
        assert_ne!(sa[key].to_bits(), sb[key].to_bits(), "{key} is the same for two seeds");
    }
    let same = a.disks().iter().zip(b.disks()).filter(|(x, y)| bits(x) == bits(y)).count();
    assert_eq!(same, 0, "{same} disks end in the same state");
}

/// The config's JSON form (what the Python package sends) gives the very same run, and so does
/// running in many `advance` chunks that stop at arbitrary times instead of one `run()`: where
/// the caller stops the clock does not change the physics.
#[test]
fn json_round_trip_and_chunked_advance_change_nothing() {
    let cfg = EngineConfig::paper_bed(2.0);
    let reference = finished(cfg.clone());
    let json = serde_json::to_string(&cfg).unwrap();
    let from_json = finished(EngineConfig::from_json(&json).unwrap());
    assert_eq!(summary_bits(&reference.summary()), summary_bits(&from_json.summary()));
    assert!(reference.disks().iter().map(bits).eq(from_json.disks().iter().map(bits)));

    let mut chunked = Engine::new(cfg).unwrap();
    let end = chunked.end_time();
    let mut t = 0.0;
    while t < end {
        t = (t + 0.012_345_678_9).min(end);
        // Alternate the two ways of stopping: by time and by event count.
        assert!(chunked.advance(t, 777).is_ok());
        while !chunked.advance(t, 10_000).unwrap() {}
        let _ = chunked.frame();
    }
    assert_eq!(summary_bits(&reference.summary()), summary_bits(&chunked.summary()));
    assert!(reference.disks().iter().map(bits).eq(chunked.disks().iter().map(bits)));
}

/// Snapshots requested in the config are the states a twin run shows when stopped at those
/// times: recording them does not perturb the run, and they are taken at the requested times.
#[test]
fn snapshots_are_the_states_at_the_requested_times() {
    let times = [0.1, 0.25, 0.6];
    let cfg = EngineConfig { snapshot_times: times.to_vec(), ..EngineConfig::paper_bed(2.0) };
    let recorded = finished(cfg.clone());
    assert_eq!(recorded.frames().len(), times.len());
    let plain = finished(EngineConfig { snapshot_times: vec![], ..cfg.clone() });
    assert!(recorded.disks().iter().map(bits).eq(plain.disks().iter().map(bits)), "snapshots changed the run");
    let mut twin = Engine::new(EngineConfig { snapshot_times: vec![], ..cfg }).unwrap();
    for (frame, &t) in recorded.frames().iter().zip(&times) {
        assert!(twin.advance(t, u64::MAX).unwrap());
        let f = twin.frame();
        assert_eq!(frame.time, t);
        for (a, b) in [(&frame.x, &f.x), (&frame.z, &f.z), (&frame.vx, &f.vx), (&frame.vz, &f.vz)] {
            assert!(a.iter().map(|v| v.to_bits()).eq(b.iter().map(|v| v.to_bits())), "snapshot at {t} s");
        }
    }
}

/// Stamps are 25 bits and renumbered from zero before one would overflow (engine/mod.rs,
/// `STAMP_LIMIT`). With the limit lowered to 2 the renumbering runs every few collisions, and
/// the run must be the same bit for bit as with the real limit: the paper's bed (TC model,
/// r(v)), with a checkpoint taken after renumberings (its slots hold out-of-date predictions
/// marked stale) and the run continued from it.
#[test]
fn renumbering_the_stamps_changes_nothing() {
    let cfg = EngineConfig { measure_seconds: 0.5, ..EngineConfig::paper_bed(2.0) };
    let reference = finished(cfg.clone());
    let mut e = Engine::new(cfg).unwrap();
    e.set_stamp_limit(2);
    let half = 0.5 * e.end_time();
    while !e.advance(half, 1_000_000).unwrap() {}
    assert!(e.stamps().iter().all(|&k| k <= 2), "a stamp passed the lowered limit");
    e.check().unwrap();
    let mut e: Engine = Engine::load_checkpoint(&e.save_checkpoint().unwrap()).unwrap();
    e.set_stamp_limit(2);
    e.run().unwrap();
    assert!(e.stamps().iter().all(|&k| k <= 2));
    assert_eq!(summary_bits(&reference.summary()), summary_bits(&e.summary()));
    assert!(reference.disks().iter().map(bits).eq(e.disks().iter().map(bits)), "final states differ");
    assert_eq!(reference.counters(), e.counters());
    assert!(e.counters().collisions() > 10_000);
}
