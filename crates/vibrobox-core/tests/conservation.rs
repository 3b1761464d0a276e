//! Elastic runs conserve energy (SPEC §5: particles move on exact parabolas between events,
//! no time step; SPEC §2 at r = 1).
//!
//! With r = 1 on every contact (and contact_time 0, so the TC model never acts), the total
//! energy E = Σ ½ m |v|² + m g z is an invariant of the exact dynamics. The engine evaluates
//! each disk's parabola from its own stored state, so the only error is rounding: about one ulp
//! per event per disk touched, adding up like a random walk, ~1e-16 × √(10⁶) ≈ 1e-13 relative
//! over 10⁶ collisions. The tolerance 1e-9 leaves room for an unlucky systematic drift of
//! 1e-15 per collision; a wrong parabola (a missing ½, gravity applied twice), an energy
//! leak at a wall, or a collision at the wrong time (overlap) is far above it.
//!
//! E is computed from `engine.frame()`, which brings every disk to one common time.
//! 10⁶ collisions in release builds; 10⁵ in debug builds, where the run is ~30× slower.

use vibrobox_core::{BoundaryZ, Engine, EngineConfig, Restitution};

fn collisions() -> u64 {
    if cfg!(debug_assertions) {
        100_000
    } else {
        1_000_000
    }
}

fn elastic(mut cfg: EngineConfig) -> EngineConfig {
    let r = Restitution::Constant { restitution: 1.0 };
    (cfg.pair_law, cfg.piston_law, cfg.lid_law) = (r, r, r);
    cfg.contact_time = 0.0;
    // The measurement window is irrelevant here; keep the sampling sparse.
    cfg.warmup_seconds = 0.0;
    cfg.measure_seconds = 1e6;
    cfg.sample_interval = 10.0;
    cfg
}

/// Total energy per unit mass at the engine's current time, and the total momentum per unit mass.
fn energy_and_momentum<C: vibrobox_core::Calendar>(e: &Engine<C>) -> (f64, f64, f64) {
    let f = e.frame();
    let g = e.config().gravity;
    let mut energy = 0.0;
    let (mut px, mut pz) = (0.0, 0.0);
    for k in 0..f.x.len() {
        energy += 0.5 * (f.vx[k] * f.vx[k] + f.vz[k] * f.vz[k]) + g * f.z[k];
        px += f.vx[k];
        pz += f.vz[k];
    }
    (energy, px, pz)
}

/// Runs to `collisions()` collisions, checking E against its initial value every 10⁵ events;
/// returns the largest relative deviation seen.
fn max_energy_drift(cfg: EngineConfig) -> (f64, Engine) {
    let mut e = Engine::new(cfg).unwrap();
    let (e0, _, _) = energy_and_momentum(&e);
    let mut worst: f64 = 0.0;
    while e.counters().collisions() < collisions() {
        e.advance(f64::INFINITY, 100_000).unwrap();
        let (en, _, _) = energy_and_momentum(&e);
        worst = worst.max(((en - e0) / e0).abs());
    }
    (worst, e)
}

/// (a) g = 9.8 on a static floor (piston-lid with amplitude 0) and a lid 5 cm up: 200 disks
/// bouncing at 1 m/s, high enough to hit the lid. Every kind of collision happens, and E is
/// conserved to 1e-9 relative.
#[test]
fn elastic_energy_is_conserved_with_gravity_and_static_floor() {
    let mut cfg = elastic(EngineConfig::paper_bed(1.0));
    cfg.particles = 200;
    cfg.amplitude = 0.0;
    cfg.height = 0.05;
    cfg.initial_speed = 1.5;
    let (drift, e) = max_energy_drift(cfg);
    eprintln!("relative energy drift {drift:e} after {} collisions", e.counters().collisions());
    let c = e.counters();
    assert!(c.pair_collisions > 0 && c.piston_collisions > 0 && c.lid_collisions > 0, "{c:?}");
    assert!(drift < 1e-9, "relative energy drift {drift:e} over {} collisions", c.collisions());
}

/// (a') The same with plain walls (`BoundaryZ::Walls`): floor at z = 0, lid at z = height.
#[test]
fn elastic_energy_is_conserved_with_gravity_between_walls() {
    let mut cfg = elastic(EngineConfig::paper_bed(1.0));
    cfg.boundary = BoundaryZ::Walls;
    cfg.particles = 150;
    cfg.amplitude = 0.0;
    cfg.height = 0.04;
    cfg.initial_speed = 1.5;
    let (drift, e) = max_energy_drift(cfg);
    eprintln!("relative energy drift {drift:e} after {} collisions", e.counters().collisions());
    let c = e.counters();
    assert!(c.pair_collisions > 0 && c.piston_collisions > 0 && c.lid_collisions > 0, "{c:?}");
    assert!(drift < 1e-9, "relative energy drift {drift:e} over {} collisions", c.collisions());
}

/// (b) g = 0, periodic in x and z (`EngineConfig::elastic_periodic`), 400 disks at area
/// fraction 0.5: kinetic energy conserved to 1e-9, and the total momentum, zero at the start
/// (drift removed), stays zero: each collision conserves it exactly up to rounding of order
/// 1e-16 × speed, i.e. |Σ v| ≤ 1e-9 × N × v_rms.
#[test]
fn elastic_energy_and_momentum_are_conserved_in_periodic_gas() {
    let cfg = elastic(EngineConfig::elastic_periodic(400, 0.5));
    let (drift, e) = max_energy_drift(cfg);
    eprintln!("relative energy drift {drift:e} after {} collisions", e.counters().collisions());
    assert!(drift < 1e-9, "relative energy drift {drift:e}");
    let (en, px, pz) = energy_and_momentum(&e);
    let n = e.config().particles as f64;
    let v_rms = (2.0 * en / n).sqrt();
    assert!(px.hypot(pz) < 1e-9 * n * v_rms, "momentum ({px:e}, {pz:e}) per unit mass");
}

/// (c) Perfectly rough elastic disks (r = 1, r_t = +1 on every contact, SPEC §2): the contact
/// velocity is reversed and no energy is lost, so E = Σ ½ m |v|² + ½ I ω² + m g z with
/// I = ½ m (d/2)² is conserved to 1e-9, and energy really flows into rotation (the disks start
/// without spin).
#[test]
fn elastic_rough_disks_conserve_energy_with_rotation() {
    let mut cfg = elastic(EngineConfig::paper_bed(1.0));
    cfg.particles = 200;
    cfg.amplitude = 0.0;
    cfg.height = 0.05;
    cfg.initial_speed = 1.5;
    cfg.pair_tangential_restitution = 1.0;
    cfg.piston_tangential_restitution = 1.0;
    cfg.lid_tangential_restitution = 1.0;
    let (radius, g) = (0.5 * cfg.diameter, cfg.gravity);
    let total = |e: &Engine| {
        let f = e.frame();
        let (mut translation, mut rotation) = (0.0, 0.0);
        for k in 0..f.x.len() {
            translation += 0.5 * (f.vx[k] * f.vx[k] + f.vz[k] * f.vz[k]) + g * f.z[k];
            rotation += 0.5 * 0.5 * radius * radius * f.omega[k] * f.omega[k];
        }
        (translation + rotation, rotation)
    };
    let mut e = Engine::new(cfg).unwrap();
    let (e0, r0) = total(&e);
    assert_eq!(r0, 0.0);
    let mut worst: f64 = 0.0;
    while e.counters().collisions() < collisions() / 2 {
        e.advance(f64::INFINITY, 100_000).unwrap();
        worst = worst.max(((total(&e).0 - e0) / e0).abs());
    }
    eprintln!("relative energy drift {worst:e} with rotation");
    assert!(worst < 1e-9, "relative energy drift {worst:e}");
    assert!(total(&e).1 > 0.01 * e0, "no energy went into rotation");
}

/// The zero-momentum start: the initial velocities have no mean along any axis where momentum
/// is conserved (x and y unless closed by side walls; z in a periodic box without gravity), to
/// rounding (10⁻¹² of N × the initial speed), and keep the mean kinetic energy ½ m v0²; a bed
/// thus does not drift sideways for ever, and its temperature holds no drift.
#[test]
fn the_initial_state_has_no_drift_along_periodic_axes() {
    use vibrobox_core::{BoundarySide, Engine3d, Restitution};
    let bed = EngineConfig::paper_bed(2.0);
    let e = Engine::new(bed.clone()).unwrap();
    let n = bed.particles as f64;
    let px: f64 = e.disks().iter().map(|d| d.vel.x).sum();
    let pz: f64 = e.disks().iter().map(|d| d.vel.z).sum();
    assert!(px.abs() < 1e-12 * n * bed.initial_speed, "Σ vx = {px}");
    assert!(pz.abs() > 1e-6, "z is not periodic in a bed: its mean is left alone ({pz})");
    let ke: f64 = e.disks().iter().map(|d| d.vel.norm2()).sum::<f64>() / n;
    assert!((ke - bed.initial_speed.powi(2)).abs() < 1e-12, "mean v² = {ke}");
    let bed3 = EngineConfig::paper_bed_3d(2.0, 0.02);
    let e = Engine3d::new_3d(bed3.clone()).unwrap();
    for k in 0..2 {
        let p: f64 = e.disks().iter().map(|d| [d.vel.x, d.vel.y][k]).sum();
        assert!(p.abs() < 1e-12 * bed3.particles as f64, "3D axis {k}: {p}");
    }
    let mut walled = bed;
    walled.boundary_x = BoundarySide::Walls;
    walled.side_law = Some(Restitution::PAPER);
    let e = Engine::new(walled).unwrap();
    let px: f64 = e.disks().iter().map(|d| d.vel.x).sum();
    assert!(px.abs() > 1e-6, "between side walls x momentum is not conserved, nothing removed ({px})");
}
