//! Replays a config (JSON file) event by event under the invariant checker; prints the last
//! events before the first violation. Usage: cargo run --release --example replay -- cfg.json [events]
use vibrobox_core::{Engine, EngineConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cfg = EngineConfig::from_json(&std::fs::read_to_string(&args[1]).expect("config file")).expect("valid config");
    let events: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let mut e = Engine::new(cfg).expect("engine");
    let mut last = std::collections::VecDeque::new();
    for k in 0..events {
        let kind = e.step().expect("step");
        last.push_back((k, e.time(), kind));
        if last.len() > 12 {
            last.pop_front();
        }
        if let Err(err) = e.check() {
            println!("{err}");
            for (k, t, kind) in &last {
                println!("  event {k} t = {t:.17e} {kind:?}");
            }
            for (i, d) in e.disks().iter().enumerate() {
                println!("  disk {i}: {d:?}");
            }
            return;
        }
    }
    println!("{events} events, no violation");
}
