//! Equation of state of the elastic hard-disk gas: a physics check of the collision bookkeeping
//! behind `virial_pressure` (SPEC §3's "statistical error for every mean"; DynamO's
//! `hardsphere_test` in spirit).
//!
//! For hard disks in 2D the virial theorem gives P A = N k T + (1/(2τ)) Σ σ Δp over collisions,
//! with k T = ⟨E_kin⟩/N (two degrees of freedom). The reference is Henderson's equation of state
//! (D. Henderson, Mol. Phys. 30, 971 (1975)), Z = P A/(N k T) = (1 + φ²/8)/(1 − φ)², which
//! reproduces the virial series (Z = 1 + 2φ + 3.128φ² + 4.258φ³ + …) and simulation data to
//! better than 0.3 % for area fractions φ ≤ 0.4. Tolerance: that 0.3 % plus three standard
//! errors of the run (≈ 0.1 % each). A virial summed with the wrong sign, a missing factor ½, or
//! a temperature counting rotation would be off by tens of percent.

use vibrobox_core::{Engine, EngineConfig};

/// 1000 elastic disks, periodic box, φ = 0.1 and 0.3, 0.5 s of measurement (≈ 10⁵ collisions at
/// φ = 0.1, 2 × 10⁵ at φ = 0.3).
#[test]
fn virial_pressure_follows_henderson() {
    for phi in [0.1, 0.3] {
        let mut cfg = EngineConfig::elastic_periodic(1000, phi);
        cfg.warmup_seconds = 0.05;
        cfg.measure_seconds = 0.5;
        let mut e = Engine::new(cfg.clone()).unwrap();
        e.run().unwrap();
        let s = e.summary();
        let norm = cfg.width * cfg.height / (cfg.particles as f64 * s["temperature"]);
        let (z, err) = (s["virial_pressure"] * norm, s["virial_pressure_err"] * norm);
        let henderson = (1.0 + phi * phi / 8.0) / (1.0 - phi).powi(2);
        assert!(err > 0.0 && err < 0.002 * z, "φ = {phi}: error {err} too large to test");
        assert!((z - henderson).abs() <= 3.0 * err + 0.003 * henderson, "φ = {phi}: Z = {z} ± {err}, Henderson {henderson}");
        // Energy is conserved, so the temperature is the initial one: ½ m v0² with v0 = 1 m/s.
        let t0 = 0.5 * cfg.mass * cfg.initial_speed.powi(2);
        assert!((s["temperature"] - t0).abs() < 1e-9 * t0, "T = {}", s["temperature"]);
    }
}
