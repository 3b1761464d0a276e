//! Momentum and energy balances of the vibrated bed (SPEC §3): n = 2 layers (200 disks),
//! f = 20 Hz, A = 25 mm, r(v), the paper's box (`EngineConfig::paper_bed(2.0)`).
//!
//! Over a measurement window of length τ, Newton's second law for all disks together gives,
//! exactly,
//!     (momentum given by the piston) − (momentum given to the lid) − N m g τ = ΔP_z,
//! where ΔP_z is the change of the total vertical momentum over the window, and the work-energy
//! theorem gives
//!     (work of the piston) − (energy dissipated in collisions) = ΔE,
//! with E = Σ ½ m v² + m g z. In the steady state ΔP_z and ΔE are bounded fluctuations, so
//!     P_piston − P_lid = N m g / L + ΔP_z / (τ L),   power_injected = power_dissipated + ΔE/τ.
//! The bound |ΔP_z| ≤ N m × 2 V = 200 × 3e-5 kg × 2 m/s = 0.012 kg m/s gives, for τ = 10 s
//! (200 periods), |ΔP_z|/(τ L) ≤ 0.006 N/m, i.e. 2 % of N m g/L = 0.294 N/m even in the worst
//! case: that is why τ = 10 s, which makes the 2 % criterion a real test of the bookkeeping.
//! Similarly |ΔE|/τ ≲ (N ½ m v² + N m g × 2 cm)/τ ≈ 4e-4 W, 0.2 % of the ≈ 0.21 W injected.
//!
//! The exact identities themselves are checked too, with the ΔP_z and ΔE measured from frames at
//! the window's ends, to 1e-9 relative (rounding in sums of ~10⁵ impulses is ~1e-13).

use std::collections::BTreeMap;
use std::sync::OnceLock;
use vibrobox_core::{Engine, EngineConfig, Frame};

struct Run {
    summary: BTreeMap<String, f64>,
    cfg: EngineConfig,
    start: Frame,
    end: Frame,
}

/// One 10 s measurement after 10 periods of warm-up, shared by the tests in this file.
fn run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let mut cfg = EngineConfig::paper_bed(2.0);
        cfg.warmup_seconds = 10.0 / cfg.frequency;
        cfg.measure_seconds = 10.0;
        let mut e = Engine::new(cfg.clone()).unwrap();
        assert!(e.advance(cfg.warmup_seconds, u64::MAX).unwrap());
        let start = e.frame();
        assert!(e.advance(e.end_time(), u64::MAX).unwrap());
        let end = e.frame();
        let summary = e.summary();
        assert_eq!(summary["measured_seconds"], cfg.measure_seconds, "every block completed");
        Run { summary, cfg, start, end }
    })
}

fn momentum_z(f: &Frame, m: f64) -> f64 {
    m * f.vz.iter().sum::<f64>()
}

fn energy(f: &Frame, m: f64, g: f64) -> f64 {
    (0..f.x.len()).map(|k| 0.5 * m * (f.vx[k] * f.vx[k] + f.vz[k] * f.vz[k]) + m * g * f.z[k]).sum()
}

/// Momentum balance: P_piston − P_lid = N m g / L within 3 standard errors and within 2 %
/// (module doc for why τ = 10 s makes 2 % meaningful). The standard errors are the engine's
/// jackknife errors of the two pressures, combined in quadrature.
#[test]
fn piston_minus_lid_pressure_is_the_weight() {
    let Run { summary: s, cfg, .. } = run();
    let weight = cfg.particles as f64 * cfg.mass * cfg.gravity / cfg.width;
    let diff = s["piston_pressure"] - s["lid_pressure"];
    let err = s["piston_pressure_err"].hypot(s["lid_pressure_err"]);
    assert!(err > 0.0 && err.is_finite());
    assert!((diff - weight).abs() <= 3.0 * err, "P_piston − P_lid = {diff}, N m g / L = {weight}, σ = {err}");
    assert!((diff - weight).abs() <= 0.02 * weight, "P_piston − P_lid = {diff}, N m g / L = {weight}");
    // Both walls were actually pushed: the lid carries a sizeable share.
    assert!(s["lid_pressure"] > 0.2 * weight, "{}", s["lid_pressure"]);
}

/// Energy balance: power injected by the piston = power dissipated in collisions, within 2 %
/// and within 3 standard errors (combined in quadrature).
#[test]
fn power_injected_is_power_dissipated() {
    let s = &run().summary;
    let (pin, pout) = (s["power_injected"], s["power_dissipated"]);
    let err = s["power_injected_err"].hypot(s["power_dissipated_err"]);
    assert!(pin > 0.0 && err > 0.0 && err.is_finite());
    assert!((pin - pout).abs() <= 3.0 * err, "injected {pin} W, dissipated {pout} W, σ = {err}");
    assert!((pin - pout).abs() <= 0.02 * pout, "injected {pin} W, dissipated {pout} W");
}

/// The exact momentum identity behind the balance: (P_piston − P_lid − N m g / L) τ L equals the
/// change of the total vertical momentum over the window, to 1e-9 of the piston's impulse.
#[test]
fn momentum_balance_is_exact_over_the_window() {
    let Run { summary: s, cfg, start, end } = run();
    let (tau, l) = (cfg.measure_seconds, cfg.width);
    let impulse_in = s["piston_pressure"] * tau * l;
    let lhs = (s["piston_pressure"] - s["lid_pressure"]) * tau * l - cfg.particles as f64 * cfg.mass * cfg.gravity * tau;
    let dp = momentum_z(end, cfg.mass) - momentum_z(start, cfg.mass);
    eprintln!("momentum: impulses − weight × τ = {lhs:e}, ΔP_z = {dp:e}, piston impulse {impulse_in:e}");
    assert!((lhs - dp).abs() <= 1e-9 * impulse_in, "impulses − weight × τ = {lhs:e}, ΔP_z = {dp:e}");
}

/// The exact energy identity: (power_injected − power_dissipated) τ equals the change of the
/// total energy (kinetic + potential) over the window, to 1e-9 of the energy injected.
#[test]
fn energy_balance_is_exact_over_the_window() {
    let Run { summary: s, cfg, start, end } = run();
    let tau = cfg.measure_seconds;
    let injected = s["power_injected"] * tau;
    let lhs = (s["power_injected"] - s["power_dissipated"]) * tau;
    let de = energy(end, cfg.mass, cfg.gravity) - energy(start, cfg.mass, cfg.gravity);
    eprintln!("energy: work − dissipation = {lhs:e} J, ΔE = {de:e} J, injected {injected:e} J");
    assert!((lhs - de).abs() <= 1e-9 * injected, "work − dissipation = {lhs:e} J, ΔE = {de:e} J");
}
