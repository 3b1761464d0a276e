//! Dimensional analysis at g = 0 with constant r (paper Sec. III B, Fig. 4(a); SPEC §4): with
//! no gravity and a restitution that does not depend on speed, the maximum piston speed
//! V = 4 A f is the only velocity scale, and the lengths (d, A, the lid gap) are fixed, so
//! doubling f at fixed A (V → 2V) rescales time by ½ and must give
//!     P → 4 P  (P ∝ V²),   N_c → 2 N_c  (N_c ∝ V),   T → 4 T.
//! The TC model's contact time t_c is a second time scale; it is scaled with the period
//! (t_c f fixed) so that the similarity is exact, and so are the initial speed and the sampling
//! interval (the steady state forgets the former; the latter only sets when samples are taken).
//! The system: n = 1 layer (100 disks in the paper's 20 cm box), A = 25 mm, lid 15 mm above the
//! bed at rest, r = 0.95 on every contact, f = 20 and 40 Hz (V = 2 and 4 m/s); warm-up 50
//! periods and measurement 200 periods at both frequencies (the same number of periods is the
//! fair comparison).

use std::collections::BTreeMap;
use vibrobox_core::{Engine, EngineConfig, Restitution};

const F: f64 = 20.0;
const WARMUP_PERIODS: f64 = 50.0;
const MEASURE_PERIODS: f64 = 200.0;

fn weightless_bed(frequency: f64, seed: u64) -> EngineConfig {
    let mut cfg = EngineConfig::paper_bed(1.0);
    cfg.gravity = 0.0;
    cfg.seed = seed;
    let r = Restitution::Constant { restitution: 0.95 };
    (cfg.pair_law, cfg.piston_law, cfg.lid_law) = (r, r, r);
    let s = frequency / F;
    cfg.frequency = frequency;
    cfg.contact_time = 1e-5 / s;
    cfg.initial_speed = 0.5 * s;
    cfg.warmup_seconds = WARMUP_PERIODS / frequency;
    cfg.measure_seconds = MEASURE_PERIODS / frequency;
    cfg.sample_interval = 1.0 / (32.0 * frequency);
    cfg
}

fn summary(cfg: EngineConfig) -> BTreeMap<String, f64> {
    let mut e = Engine::new(cfg).unwrap();
    e.run().unwrap();
    e.summary()
}

/// Mean and standard error of the mean over independent runs (different seeds).
fn mean_and_error(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// The statistical test: six independent runs (seeds 1–6 at 20 Hz, 7–12 at 40 Hz). The error of
/// each mean is the scatter between runs over √6, an honest error for independent samples (the
/// engine's per-run jackknife errors over 20 blocks of 10 periods come out ≈ 25 % smaller than
/// the seed-to-seed scatter here: the blocks are slightly correlated). The ratios must be 4 and
/// 2 within 3 combined standard errors, and those errors must be small enough (< 2 %) that the
/// test separates θ_P = 2 from θ_P = 2 ± 0.1 (2^0.1 ≈ 1.07). About 5 s in release, 20 s in debug.
#[test]
fn doubling_f_quadruples_pressure_and_doubles_collision_rate() {
    let runs = |f: f64, seeds: std::ops::RangeInclusive<u64>| -> Vec<BTreeMap<String, f64>> {
        seeds.map(|s| summary(weightless_bed(f, s))).collect()
    };
    let slow = runs(F, 1..=6);
    let fast = runs(2.0 * F, 7..=12);
    for (key, want) in [("lid_pressure", 4.0), ("lid_collision_rate", 2.0), ("temperature", 4.0)] {
        let (a, ea) = mean_and_error(&slow.iter().map(|s| s[key]).collect::<Vec<_>>());
        let (b, eb) = mean_and_error(&fast.iter().map(|s| s[key]).collect::<Vec<_>>());
        let ratio = b / a;
        let err = ratio * ((ea / a).powi(2) + (eb / b).powi(2)).sqrt();
        eprintln!("{key}: ratio {ratio:.4} ± {err:.4}");
        assert!(err / ratio < 0.02, "{key}: ratio {ratio} ± {err} is not precise enough to test anything");
        assert!((ratio - want).abs() <= 3.0 * err, "{key}: {b} / {a} = {ratio} ± {err}, want {want}");
    }
}

/// The exact version: with the same seed and every time scale halved by a power of two (f → 2f,
/// t_c → t_c/2, initial speed → 2×, sample interval → ½), every product v × t and every event
/// time is scaled exactly in binary floating point, so the run at 40 Hz is the run at 20 Hz
/// with time halved, bit for bit: P is exactly 4 P, N_c exactly 2 N_c, T exactly 4 T, and the
/// collision counts are equal. Any hidden absolute time or speed in the engine (a fixed
/// tolerance in seconds, a threshold in m/s) would break this.
#[test]
fn power_of_two_rescaling_of_time_is_exact() {
    let mut slow = weightless_bed(F, 3);
    let mut fast = weightless_bed(2.0 * F, 3);
    // A shorter run is enough: exactness does not need statistics.
    slow.measure_seconds = 40.0 / F;
    fast.measure_seconds = 40.0 / (2.0 * F);
    let (a, b) = (summary(slow), summary(fast));
    for (key, factor) in [
        ("lid_pressure", 4.0),
        ("piston_pressure", 4.0),
        ("lid_collision_rate", 2.0),
        ("piston_collision_rate", 2.0),
        ("pair_collision_rate", 2.0),
        ("lid_impulse", 2.0),
        ("temperature", 4.0),
        ("power_injected", 8.0),
        ("collisions", 1.0),
        ("tc_elastic_collisions", 1.0),
        ("events", 1.0),
    ] {
        assert_eq!(b[key].to_bits(), (factor * a[key]).to_bits(), "{key}: {} at 2f vs {} × {}", b[key], factor, a[key]);
    }
    assert!(a["collisions"] > 5e4, "{}", a["collisions"]);
}
