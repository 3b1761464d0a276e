//! One benchmark case, straight on the engine: the engine config (JSON, as
//! `vibrobox.Config.engine_json()` writes it) is warmed up for `warmup` simulated seconds (not
//! timed), then run for `collisions` collisions (timed). Prints one JSON line of counts, wall
//! time and CPU time (from /proc/self/schedstat where there is one: on a shared machine the
//! time the engine spent on a core), so that two builds of the engine can be compared on the
//! same configs, run by run.
//!
//!     cargo run --release --example bench_case -- CONFIG.json WARMUP_SECONDS COLLISIONS
use std::time::Instant;
use vibrobox_core::{Engine, EngineConfig, TournamentTree, Vec3, Vector};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, path, warmup, budget] = &args[..] else {
        eprintln!("usage: bench_case CONFIG.json WARMUP_SECONDS COLLISIONS");
        std::process::exit(2);
    };
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let cfg = EngineConfig::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let warmup: f64 = warmup.parse().expect("WARMUP_SECONDS is a number");
    let budget: u64 = budget.parse().expect("COLLISIONS is a whole number");
    if cfg.dimensions == 3 {
        run::<Vec3>(cfg, warmup, budget);
    } else {
        run::<vibrobox_core::vec2::Vec2>(cfg, warmup, budget);
    }
}

/// The timed run, on the engine of the config's dimension.
fn run<V: Vector>(cfg: EngineConfig, warmup: f64, budget: u64) {
    let mut e = Engine::<TournamentTree, V>::with_calendar(cfg).expect("a valid config");
    while !e.advance(warmup, 1_000_000).expect("no stall while warming up") {}
    let (c0, t0) = (e.counters(), e.time());
    let (w, cpu0) = (Instant::now(), cpu_seconds());
    let end = e.end_time();
    while e.counters().collisions() - c0.collisions() < budget {
        if e.advance(end, 10_000).expect("no stall") {
            break;
        }
    }
    let wall = w.elapsed().as_secs_f64();
    let cpu = cpu_seconds().zip(cpu0).map_or(wall, |(b, a)| b - a);
    let c = e.counters();
    println!(
        "{{\"collisions\": {}, \"events\": {}, \"cell_crossings\": {}, \"stale_events\": {}, \"wall_seconds\": {wall}, \"cpu_seconds\": {cpu}, \
         \"simulated_seconds\": {}, \"memory_bytes\": {}, \"particles\": {}}}",
        c.collisions() - c0.collisions(),
        c.events - c0.events,
        c.cell_crossings - c0.cell_crossings,
        c.stale_events - c0.stale_events,
        e.time() - t0,
        e.memory_bytes(),
        e.config().particles
    );
}

/// CPU time of this process so far [s]: the first field of /proc/self/schedstat (ns on a core).
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/schedstat").ok()?;
    Some(s.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}
