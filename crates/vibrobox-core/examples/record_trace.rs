//! Records the event traces that `tests/trace_2d.rs` replays (the trace format is in
//! `tests/trace_2d/format.rs`). Re-recording changes what the test accepts: do it only for a
//! deliberate change of behaviour, in its own commit, and say so.
//!
//! Usage (from crates/vibrobox-core):
//!   cargo run --release --example record_trace -- config NAME WARMUP MEASURE [< engine.json]
//!       writes tests/data/traces/NAME.json: the engine config read from stdin (the resolved
//!       JSON of an examples/ file) or, for a NAME of `differential_*`, built as in
//!       tests/differential.rs; with its run shortened to WARMUP + MEASURE seconds and its
//!       snapshots, if any, spread evenly from WARMUP to the end.
//!   cargo run --release --example record_trace -- record [NAME ...]
//!       records NAME.trace beside every NAME.json (all of them if none is named), replays it
//!       once to check it, and prints its events and size.
//! tests/data/traces/README.md lists the commands that made the committed set.

#[path = "../tests/trace_2d/format.rs"]
mod format;

use std::io::Read;
use std::path::PathBuf;
use vibrobox_core::{BoundaryZ, EngineConfig, Restitution};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/traces")
}

/// The systems of tests/differential.rs, as built there.
fn differential(name: &str) -> EngineConfig {
    match name {
        "differential_paper_bed" => EngineConfig::paper_bed(2.0),
        "differential_walls" => {
            let mut walls = EngineConfig::paper_bed(1.0);
            walls.boundary = BoundaryZ::Walls;
            walls.amplitude = 0.0;
            walls.height = 0.03;
            walls.initial_speed = 1.0;
            walls
        }
        "differential_elastic_gas" => EngineConfig::elastic_periodic(200, 0.3),
        "differential_dense_gas" => {
            let mut dense = EngineConfig::elastic_periodic(300, 0.7);
            dense.pair_law = Restitution::Constant { restitution: 0.97 };
            dense.contact_time = 1e-5;
            dense
        }
        "differential_rough" => {
            let mut rough = EngineConfig::paper_bed(3.0);
            rough.pair_tangential_restitution = 0.5;
            rough.piston_tangential_restitution = 0.0;
            rough.lid_tangential_restitution = 0.9;
            rough
        }
        "differential_weightless" => {
            let mut weightless = EngineConfig::paper_bed(1.0);
            weightless.gravity = 0.0;
            let r = Restitution::Constant { restitution: 0.95 };
            (weightless.pair_law, weightless.piston_law, weightless.lid_law) = (r, r, r);
            weightless
        }
        _ => panic!("no differential system {name}"),
    }
}

fn config(name: &str, warmup: f64, measure: f64) {
    let mut cfg = if name.starts_with("differential_") {
        differential(name)
    } else {
        let mut text = String::new();
        std::io::stdin().read_to_string(&mut text).expect("engine JSON on stdin");
        EngineConfig::from_json(&text).expect("valid engine config")
    };
    cfg.warmup_seconds = warmup;
    cfg.measure_seconds = measure;
    let n = cfg.snapshot_times.len();
    if n > 0 {
        let end = warmup + measure;
        cfg.snapshot_times = (0..n).map(|k| if n == 1 { end } else { warmup + measure * k as f64 / (n - 1) as f64 }).collect();
    }
    cfg.validate().expect("valid shortened config");
    let path = dir().join(format!("{name}.json"));
    std::fs::create_dir_all(dir()).unwrap();
    std::fs::write(&path, serde_json::to_string_pretty(&cfg).unwrap() + "\n").unwrap();
    println!("wrote {}", path.display());
}

fn record(names: &[String]) {
    let mut names = names.to_vec();
    if names.is_empty() {
        for entry in std::fs::read_dir(dir()).expect("tests/data/traces") {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|x| x == "json") {
                names.push(p.file_stem().unwrap().to_string_lossy().into_owned());
            }
        }
        names.sort();
    }
    for name in names {
        let text = std::fs::read_to_string(dir().join(format!("{name}.json"))).expect("config");
        let cfg = EngineConfig::from_json(&text).expect("valid config");
        let trace = format::record(&cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
        let bytes = trace.encode();
        assert_eq!(format::Trace::decode(&bytes).as_ref(), Ok(&trace), "{name}: encoding round trip");
        let again = format::first_difference(&cfg, &trace).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(again.is_none(), "{name}: a second run differs from the first: {again:?}");
        std::fs::write(dir().join(format!("{name}.trace")), &bytes).unwrap();
        let mut kinds = [0usize; 9];
        for &(m, _) in &trace.events {
            for (b, count) in kinds.iter_mut().take(8).enumerate() {
                *count += usize::from(m & (1 << b) != 0);
            }
            kinds[8] += usize::from(m == 0);
        }
        println!(
            "{name}: {} events to t = {} s, {} bytes (pair {}, piston {}, lid {}, tc {}, cell {}, stale {}, search {}, sample {}, snapshot {})",
            trace.events.len(),
            cfg.warmup_seconds + cfg.measure_seconds,
            bytes.len(),
            kinds[0], kinds[1], kinds[2], kinds[3], kinds[4], kinds[5], kinds[6], kinds[7], kinds[8]
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("config") if args.len() == 4 => config(&args[1], args[2].parse().expect("WARMUP [s]"), args[3].parse().expect("MEASURE [s]")),
        Some("record") => record(&args[1..]),
        _ => {
            eprintln!("usage: record_trace config NAME WARMUP MEASURE [< engine.json] | record [NAME ...]");
            std::process::exit(2);
        }
    }
}
