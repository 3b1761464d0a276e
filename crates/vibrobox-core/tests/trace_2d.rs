//! No 2D regression (issue 8): the engine reproduces, bit for bit, the physical events of the
//! traces of the 2D engine as it was at commit 635e879, before the engine was generalised over
//! the dimension (re-recorded once since, for the deliberate zero-momentum start:
//! tests/data/traces/README.md).
//!
//! What it guards: for every file in examples/ and every system of tests/differential.rs
//! (run lengths shortened to 10⁴–2.6 × 10⁴ events each), the same physical events —
//! collisions (pair, piston, lid, TC-elastic or not), samples and snapshots — in the same
//! order, each of the same kind at the same clock bits (a 16-bit fingerprint per event); at
//! every recorded checkpoint (every 1000 events) the same stored state of every disk (64-bit
//! hash of the exact bits; only collisions change it), and where the event before the
//! checkpoint was physical the same clock and `frame()` too; at the end the same clock, disks,
//! frame and `summary()` values, bit for bit, except the counts of bookkeeping events.
//!
//! Bookkeeping events — cell crossings, stale pair events, piston searches — are not compared
//! in general: which of them happen depends on the neighbour structure, not on the dynamics
//! (since issue 9 a dilute box has cells taller than a diameter, so its crossings differ from
//! 635e879's while every trajectory is the same). The periodic gases, whose grid is still
//! 635e879's, are also replayed event for event, bookkeeping included (`FULL`).
//!
//! The data are tests/data/traces/NAME.json (the engine config) and NAME.trace (format in
//! tests/trace_2d/format.rs); the recorder is examples/record_trace.rs. A failure names each
//! system that differs and its first differing physical event (number, index in the trace,
//! time, kind), or, if every event agrees, the first checkpoint that does not. Refactors must
//! keep this passing; a deliberate change of behaviour (e.g. the zero-momentum start)
//! re-records the traces in its own commit, as tests/data/traces/README.md describes.

#[path = "trace_2d/format.rs"]
mod format;

use std::path::PathBuf;
use vibrobox_core::EngineConfig;

/// Systems whose grid is 635e879's, replayed event for event (bookkeeping included).
const FULL: [&str; 3] = ["example_elastic_periodic", "differential_elastic_gas", "differential_dense_gas"];

/// Systems that must be present: the four examples and the six differential systems.
const SYSTEMS: [&str; 10] = [
    "example_elastic_periodic",
    "example_fig3_r07",
    "example_fig3_rv",
    "example_paper_bed",
    "differential_dense_gas",
    "differential_elastic_gas",
    "differential_paper_bed",
    "differential_rough",
    "differential_walls",
    "differential_weightless",
];

#[test]
fn engine_reproduces_recorded_2d_traces() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/traces");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("tests/data/traces")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    for s in SYSTEMS {
        assert!(names.iter().any(|n| n == s), "trace {s} is missing from {}", dir.display());
    }
    let mut failures = Vec::new();
    for name in &names {
        let cfg = EngineConfig::from_json(&std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap())
            .unwrap_or_else(|e| panic!("{name}.json: {e}"));
        let bytes = std::fs::read(dir.join(format!("{name}.trace"))).unwrap_or_else(|e| panic!("{name}.trace: {e}"));
        let trace = format::Trace::decode(&bytes).unwrap_or_else(|e| panic!("{name}.trace: {e}"));
        assert!(trace.events.len() >= 10_000, "{name}: only {} events recorded", trace.events.len());
        match format::first_physical_difference(&cfg, &trace) {
            Ok(None) => {}
            Ok(Some(diff)) => failures.push(format!("{name} ({} events recorded): {diff}", trace.events.len())),
            Err(e) => failures.push(format!("{name}: the engine failed: {e}")),
        }
        if FULL.contains(&name.as_str()) {
            match format::first_difference(&cfg, &trace) {
                Ok(None) => {}
                Ok(Some(diff)) => failures.push(format!("{name}, event for event: {diff}")),
                Err(e) => failures.push(format!("{name}: the engine failed: {e}")),
            }
        }
    }
    assert!(failures.is_empty(), "the engine no longer reproduces the recorded 2D traces:\n  {}", failures.join("\n  "));
}

/// The comparison is not vacuous: a trace with one physical event's kind or clock
/// fingerprint, one checkpoint's disks or one physical summary value altered is caught, at that
/// event; an altered bookkeeping event is caught by the event-for-event comparison only.
#[test]
fn altered_traces_are_caught() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/traces");
    let name = "example_fig3_rv";
    let cfg = EngineConfig::from_json(&std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap()).unwrap();
    let trace = format::Trace::decode(&std::fs::read(dir.join(format!("{name}.trace"))).unwrap()).unwrap();
    assert_eq!(format::first_physical_difference(&cfg, &trace).unwrap(), None);
    let collision_at = |from: usize| (from..).find(|&k| trace.events[k].0 & 0b111 != 0).unwrap();

    let k = collision_at(1234);
    let mut kind = trace.clone();
    kind.events[k].0 ^= 0b110; // a pair collision becomes a wall one, or the other way round
    let d = format::first_physical_difference(&cfg, &kind).unwrap().expect("altered kind caught");
    assert!(d.contains(&format!("index {k} ")) && d.contains("kind "), "{d}");

    let k = collision_at(4321);
    let mut clock = trace.clone();
    clock.events[k].1 ^= 1;
    let d = format::first_physical_difference(&cfg, &clock).unwrap().expect("altered clock caught");
    assert!(d.contains(&format!("index {k} ")) && d.contains("other clock bits"), "{d}");

    let mut state = trace.clone();
    state.checkpoints[3].disks ^= 1;
    let d = format::first_physical_difference(&cfg, &state).unwrap().expect("altered state caught");
    assert!(d.contains("checkpoint at event 3000 ") && d.contains("stored states"), "{d}");

    let mut summary = trace.clone();
    let s = summary.summary.iter().position(|(key, _)| key == "pair_collisions").unwrap();
    summary.summary[s].1 ^= 1;
    let d = format::first_physical_difference(&cfg, &summary).unwrap().expect("altered summary caught");
    assert!(d.contains("summary pair_collisions"), "{d}");

    // Bookkeeping is not physics: an altered cell crossing passes the physical comparison and
    // is caught event for event (in a gas, whose grid is still the recorded one).
    let name = FULL[0];
    let cfg = EngineConfig::from_json(&std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap()).unwrap();
    let trace = format::Trace::decode(&std::fs::read(dir.join(format!("{name}.trace"))).unwrap()).unwrap();
    let k = (2000..).find(|&k| trace.events[k].0 == 1 << 4).unwrap();
    let mut crossing = trace;
    crossing.events[k].1 ^= 1;
    assert_eq!(format::first_physical_difference(&cfg, &crossing).unwrap(), None);
    let d = format::first_difference(&cfg, &crossing).unwrap().expect("altered crossing caught event for event");
    assert!(d.contains(&format!("index {k} ")), "{d}");
}
