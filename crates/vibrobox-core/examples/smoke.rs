//! Runs the two benchmark scenarios briefly and prints counters: a quick look, not a test.
use vibrobox_core::{Engine, EngineConfig};

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "bed".into());
    let cfg = if which == "gas" { EngineConfig::elastic_periodic(10_000, 0.5) } else { EngineConfig::paper_bed(4.0) };
    let mut e = Engine::new(cfg).unwrap();
    let t0 = std::time::Instant::now();
    let end = e.end_time();
    let mut checks = 0;
    while !e.advance(end, 2_000_000).unwrap() {
        e.check().unwrap();
        checks += 1;
    }
    e.check().unwrap();
    let w = t0.elapsed().as_secs_f64();
    let c = e.counters();
    println!("{:?}", c);
    println!("wall {w:.2}s, collisions/s {:.3e}, events/s {:.3e}, checks {checks}, mem/particle {}", c.collisions() as f64 / w, c.events as f64 / w, e.memory_bytes() / e.config().particles);
    for (k, v) in e.summary() { println!("{k} = {v}"); }
}
