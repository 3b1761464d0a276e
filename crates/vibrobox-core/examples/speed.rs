//! Collisions per second on the two benchmark scenarios, setup and warm-up excluded.
//! Usage: cargo run --release --example speed -- [gas|bed] [N or layers] [collisions]
use std::time::Instant;
use vibrobox_core::{Engine, EngineConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("gas");
    let size: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(if which == "gas" { 10_000.0 } else { 4.0 });
    let target: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3_000_000);
    let mut cfg = if which == "gas" { EngineConfig::elastic_periodic(size as usize, 0.5) } else { EngineConfig::paper_bed(size) };
    cfg.warmup_seconds = 0.0;
    cfg.measure_seconds = 1e6;
    cfg.sample_interval = 1e5;
    let mut e = Engine::new(cfg).unwrap();
    // Warm up: one collision per disk and then some.
    let n = e.config().particles as u64;
    while e.counters().collisions() < 20 * n {
        e.step().unwrap();
    }
    let (c0, ev0, t0) = (e.counters().collisions(), e.counters().events, e.time());
    let w = Instant::now();
    while e.counters().collisions() - c0 < target {
        e.advance(f64::INFINITY, 100_000).unwrap();
    }
    let wall = w.elapsed().as_secs_f64();
    let c = e.counters();
    println!("{which} N={n} collisions/s {:.3e} events/s {:.3e} sim-s/wall-s {:.3e} bytes/particle {} crossings/collision {:.2} stale/collision {:.2}",
        (c.collisions() - c0) as f64 / wall, (c.events - ev0) as f64 / wall, (e.time() - t0) / wall, e.memory_bytes() as u64 / n,
        c.cell_crossings as f64 / c.collisions() as f64, c.stale_events as f64 / c.collisions() as f64);
}
