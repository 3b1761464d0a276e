//! Criterion benchmarks, named by scenario. Setup (placement, first predictions, a warm-up of
//! 20 collisions per disk) is outside the timed part; each iteration runs a fixed number of
//! collisions, so the reported throughput is collisions per second.
//!
//!     cargo bench -p vibrobox-core --bench engine
//!     cargo bench -p vibrobox-core --bench engine -- elastic-periodic/10000

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use vibrobox_core::{Engine, EngineConfig};

const COLLISIONS_PER_ITER: u64 = 200_000;

fn warmed(mut cfg: EngineConfig) -> Engine {
    cfg.warmup_seconds = 0.0;
    cfg.measure_seconds = 1e6;
    cfg.sample_interval = 1e5;
    let mut e = Engine::new(cfg).expect("valid benchmark config");
    let target = 20 * e.config().particles as u64;
    while e.counters().collisions() < target {
        e.step().expect("no stall in the benchmark scenarios");
    }
    e
}

fn run_collisions(e: &mut Engine, n: u64) {
    let start = e.counters().collisions();
    while e.counters().collisions() - start < n {
        e.step().expect("no stall in the benchmark scenarios");
    }
}

fn scenarios(c: &mut Criterion) {
    let mut g = c.benchmark_group("elastic-periodic");
    g.sample_size(10).throughput(Throughput::Elements(COLLISIONS_PER_ITER));
    // Case (a) at N = 10^4, and the cost per collision from 10^3 to 10^5.
    for n in [1_000usize, 10_000, 100_000] {
        let base = warmed(EngineConfig::elastic_periodic(n, 0.5));
        g.bench_function(format!("{n}"), |b| {
            b.iter_batched_ref(|| base_clone(&base), |e| run_collisions(e, COLLISIONS_PER_ITER), BatchSize::LargeInput)
        });
    }
    g.finish();
    let mut g = c.benchmark_group("paper-bed");
    g.sample_size(10).throughput(Throughput::Elements(COLLISIONS_PER_ITER));
    // Case (b): n = 4 layers, f = 20 Hz, r(v), g = 9.8.
    let base = warmed(EngineConfig::paper_bed(4.0));
    g.bench_function("n4-f20", |b| {
        b.iter_batched_ref(|| base_clone(&base), |e| run_collisions(e, COLLISIONS_PER_ITER), BatchSize::LargeInput)
    });
    g.finish();
}

fn base_clone(e: &Engine) -> Engine {
    e.clone()
}

criterion_group!(benches, scenarios);
criterion_main!(benches);
