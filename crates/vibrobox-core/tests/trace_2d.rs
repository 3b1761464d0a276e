//! No 2D regression (issue 8): the engine reproduces, bit for bit, the event traces of the 2D
//! engine as it was at commit 635e879, before the engine was generalised over the dimension.
//!
//! What it guards: for every file in examples/ and every system of tests/differential.rs
//! (run lengths shortened to 10⁴–2.6 × 10⁴ events each), the same events in the same order,
//! each of the same kind (which counters moved) at the same clock bits (a 16-bit fingerprint per
//! event); every 1000 events and at the end the same clock, the same stored state of every disk
//! and the same `frame()` (64-bit hashes of the exact bits); at the end the same `summary()`
//! values, bit for bit. The data are tests/data/traces/NAME.json (the engine config) and
//! NAME.trace (format in tests/trace_2d/format.rs); the recorder is examples/record_trace.rs.
//!
//! A failure names each system that differs and its first differing event (index, time, kind),
//! or, if every event agrees, the first checkpoint that does not. Refactors must keep this
//! passing; a deliberate change of behaviour (e.g. the zero-momentum start) re-records the
//! traces in its own commit, as tests/data/traces/README.md describes.

#[path = "trace_2d/format.rs"]
mod format;

use std::path::PathBuf;
use vibrobox_core::EngineConfig;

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
        match format::first_difference(&cfg, &trace) {
            Ok(None) => {}
            Ok(Some(diff)) => failures.push(format!("{name} ({} events recorded): {diff}", trace.events.len())),
            Err(e) => failures.push(format!("{name}: the engine failed: {e}")),
        }
    }
    assert!(failures.is_empty(), "the engine no longer reproduces the recorded 2D traces:\n  {}", failures.join("\n  "));
}

/// The comparison is not vacuous: a trace with one event's kind, one clock fingerprint or one
/// checkpoint altered is caught, at that event.
#[test]
fn altered_traces_are_caught() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/traces");
    let name = "example_fig3_rv";
    let cfg = EngineConfig::from_json(&std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap()).unwrap();
    let trace = format::Trace::decode(&std::fs::read(dir.join(format!("{name}.trace"))).unwrap()).unwrap();

    let mut kind = trace.clone();
    kind.events[1234].0 ^= 1;
    let d = format::first_difference(&cfg, &kind).unwrap().expect("altered kind caught");
    assert!(d.contains("index 1234 "), "{d}");

    let mut clock = trace.clone();
    clock.events[4321].1 ^= 1;
    let d = format::first_difference(&cfg, &clock).unwrap().expect("altered clock caught");
    assert!(d.contains("index 4321 ") && d.contains("other clock bits"), "{d}");

    let mut state = trace.clone();
    state.checkpoints[3].disks ^= 1;
    let d = format::first_difference(&cfg, &state).unwrap().expect("altered state caught");
    assert!(d.contains("up to event 3000 ") && d.contains("stored states"), "{d}");

    let mut summary = trace;
    summary.summary[0].1 ^= 1;
    assert!(format::first_difference(&cfg, &summary).unwrap().is_some(), "altered summary caught");
}
