//! Long stress runs with the invariant checker: no overlap, no disk outside the box, no hang.
//! Usage: cargo run --release --example stress -- [dense-bed|zero-g-rv|r07] [events] [check_every]
use std::time::Instant;
use vibrobox_core::{BoundaryZ, Engine, EngineConfig, Restitution};

/// Peak resident memory of this process so far [bytes] (VmHWM, Linux).
fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| t.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok()))
        .map_or(0, |kb| kb * 1024)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).map(String::as_str).unwrap_or("dense-bed");
    let events: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000_000);
    let every: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let mut cfg = EngineConfig::paper_bed(8.0);
    cfg.initial_speed = 0.0; // at rest on the piston
    cfg.measure_seconds = 1e4;
    cfg.sample_interval = 1.0 / (32.0 * cfg.frequency);
    match case {
        "dense-bed" => {}
        "zero-g-rv" => cfg.gravity = 0.0,
        "r07" => {
            let r = Restitution::Constant { restitution: 0.7 };
            cfg.pair_law = r;
            cfg.piston_law = r;
            cfg.lid_law = r;
            cfg.particles = 300;
            cfg.height = 0.006 + 0.015;
            cfg.frequency = 30.0;
        }
        other => panic!("unknown case {other}"),
    }
    assert_eq!(cfg.boundary, BoundaryZ::PistonLid);
    let mut e = Engine::new(cfg).unwrap();
    let t0 = Instant::now();
    let mut checks = 0;
    let mut rss_at_million = None;
    while e.counters().events < events {
        e.advance(f64::INFINITY, every).unwrap();
        e.check().unwrap();
        checks += 1;
        if rss_at_million.is_none() && e.counters().events >= 1_000_000 {
            rss_at_million = Some(peak_rss());
        }
        if checks % 20 == 0 {
            let c = e.counters();
            eprintln!(
                "{case}: {} events, t = {:.3} s, tc-elastic {:.3}, memory {} B",
                c.events,
                e.time(),
                c.tc_elastic_collisions as f64 / c.collisions().max(1) as f64,
                e.memory_bytes()
            );
        }
    }
    let c = e.counters();
    println!("{case}: {} events in {:.1} s wall, simulated {:.3} s, {} checks passed, collisions {}, tc-elastic {}, engine memory {} B, peak RSS at 1e6 events {} B, at the end {} B",
        c.events, t0.elapsed().as_secs_f64(), e.time(), checks, c.collisions(), c.tc_elastic_collisions, e.memory_bytes(),
        rss_at_million.unwrap_or(0), peak_rss());
}
