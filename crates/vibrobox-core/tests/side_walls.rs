//! Side walls (`boundary_x`, `boundary_y` = walls): fixed walls at x = 0 and x = L_x (and y = 0,
//! y = L_y in 3D) with their own restitution law, instances of the one wall type.
//!
//! - Differential (exact): tree vs heap calendar, and cell grid vs all pairs, bit for bit, in a
//!   2D bed closed in x and a 3D bed closed in x and y (the grid is closed there: no wraps, the
//!   neighbour blocks cut at the ends).
//! - Invariants: `check()` every 2000 events (every centre at least a radius inside the side
//!   walls, no overlaps, every particle in its cell).
//! - Conservation: an elastic gas in a box closed on every side (walls in z, side walls in x
//!   and y) keeps its kinetic energy to rounding.
//! - Momentum and energy balances with smooth side walls: these take horizontal momentum only
//!   and do no work, so P_piston − P_lid = N m g / L (per area in 3D) and power injected =
//!   dissipated still hold, statistically (3σ and 2 %) and exactly over the window (10⁻⁹).
//! - Bad configs are refused by key.

mod twins;

use vibrobox_core::engine::WallId;
use vibrobox_core::{BoundarySide, BoundaryZ, Engine, Engine3d, EngineConfig, Error, EventKind, Frame, Restitution, Vector};

/// The paper's bed (r(v), 20 Hz) in a box 40 mm wide closed by side walls with r(v), n = 4.
fn walled_bed_2d() -> EngineConfig {
    let mut cfg = EngineConfig::paper_bed(4.0);
    cfg.width = 0.04;
    cfg.particles = 80;
    cfg.boundary_x = BoundarySide::Walls;
    cfg.side_law = Some(Restitution::PAPER);
    cfg.side_tangential_restitution = 0.5;
    cfg.pair_tangential_restitution = 0.5;
    cfg
}

/// The 3D bed, n = 2, 20 mm × 20 mm, closed by side walls in x and y.
fn walled_bed_3d() -> EngineConfig {
    let mut cfg = EngineConfig::paper_bed_3d(2.0, 0.02);
    cfg.boundary_x = BoundarySide::Walls;
    cfg.boundary_y = BoundarySide::Walls;
    cfg.side_law = Some(Restitution::PAPER);
    cfg
}

fn side_hits(trace: &[(f64, EventKind)]) -> usize {
    trace.iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { wall, .. } if wall.is_side())).count()
}

fn compare<V: Vector>(name: &str, cfg: EngineConfig, events: u64, collisions: usize) {
    let t = twins::agree::<V>(name, &cfg, events, collisions);
    assert!(t.tree_counters.side_collisions > 100, "{name}: {:?}", t.tree_counters);
    assert!(side_hits(t.cells.trace()) > 50, "{name}: {} side wall collisions", side_hits(t.cells.trace()));
}

#[test]
fn walled_beds_match_their_twins_bit_for_bit() {
    compare::<vibrobox_core::vec2::Vec2>("2D bed with side walls", walled_bed_2d(), 100_000, 50_000);
    compare::<vibrobox_core::Vec3>("3D bed with side walls", walled_bed_3d(), 50_000, 20_000);
}

#[test]
fn walled_beds_keep_every_particle_inside() {
    let mut e = Engine::new(walled_bed_2d()).unwrap();
    for k in 0..300_000u64 {
        e.step().unwrap();
        if k % 2000 == 0 {
            e.check().unwrap_or_else(|err| panic!("2D, event {k}: {err}"));
        }
    }
    let mut e = Engine3d::new_3d(walled_bed_3d()).unwrap();
    for k in 0..300_000u64 {
        e.step().unwrap();
        if k % 2000 == 0 {
            e.check().unwrap_or_else(|err| panic!("3D, event {k}: {err}"));
        }
    }
    let c = e.counters();
    assert!(c.side_collisions > 1000 && c.collisions() == c.pair_collisions + c.piston_collisions + c.lid_collisions + c.side_collisions);
}

/// 300 elastic disks in a closed 2D box (walls in z and x) and 300 spheres in a closed 3D box
/// (walls in z, x and y), no gravity, r = 1 everywhere: the kinetic energy stays ½ N m v0² to
/// 10⁻⁹ relative over 2 × 10⁵ events.
#[test]
fn an_elastic_gas_in_a_closed_box_conserves_energy() {
    let elastic = Restitution::Constant { restitution: 1.0 };
    for dims in [2, 3] {
        let mut cfg = if dims == 2 { EngineConfig::elastic_periodic(300, 0.3) } else { EngineConfig::elastic_periodic_3d(300, 0.2) };
        cfg.boundary = BoundaryZ::Walls;
        cfg.boundary_x = BoundarySide::Walls;
        cfg.boundary_y = if dims == 3 { BoundarySide::Walls } else { BoundarySide::Periodic };
        cfg.side_law = Some(elastic);
        let energy = |f: &Frame| -> f64 {
            (0..f.x.len()).map(|k| f.vx[k].powi(2) + f.vz[k].powi(2) + f.vy.get(k).map_or(0.0, |v| v * v)).sum::<f64>() * 0.5 * cfg.mass
        };
        let e0 = 0.5 * cfg.mass * cfg.initial_speed.powi(2) * 300.0;
        let (frame, c) = if dims == 2 {
            let mut e = Engine::new(cfg.clone()).unwrap();
            assert!((energy(&e.frame()) - e0).abs() < 1e-12 * e0);
            e.advance(f64::INFINITY, 200_000).unwrap();
            e.check().unwrap();
            (e.frame(), e.counters())
        } else {
            let mut e = Engine3d::new_3d(cfg.clone()).unwrap();
            e.advance(f64::INFINITY, 200_000).unwrap();
            e.check().unwrap();
            (e.frame(), e.counters())
        };
        let e1 = energy(&frame);
        assert!((e1 - e0).abs() <= 1e-9 * e0, "{dims}D: energy {e1} vs {e0}");
        assert!(c.side_collisions > 1000 && c.lid_collisions > 100, "{dims}D: {c:?}");
    }
}

/// The balances with side walls, 10 s measured after 10 periods (module doc).
#[test]
fn side_walls_leave_the_momentum_and_energy_balances_exact() {
    for dims in [2, 3] {
        let mut cfg = if dims == 2 { walled_bed_2d() } else { walled_bed_3d() };
        // Smooth side walls: a rough one gives a tangential, here vertical, impulse too, so it
        // carries part of the weight (Janssen's effect) and the balance needs its share.
        cfg.side_tangential_restitution = -1.0;
        cfg.measure_seconds = 10.0;
        let (s, start, end) = if dims == 2 {
            let mut e = Engine::new(cfg.clone()).unwrap();
            e.advance(cfg.warmup_seconds, u64::MAX).unwrap();
            let start = e.frame();
            e.run().unwrap();
            (e.summary(), start, e.frame())
        } else {
            let mut e = Engine3d::new_3d(cfg.clone()).unwrap();
            e.advance(cfg.warmup_seconds, u64::MAX).unwrap();
            let start = e.frame();
            e.run().unwrap();
            (e.summary(), start, e.frame())
        };
        let area = if dims == 2 { cfg.width } else { cfg.width * cfg.depth };
        let (n, m, g, tau) = (cfg.particles as f64, cfg.mass, cfg.gravity, cfg.measure_seconds);
        let weight = n * m * g / area;
        let diff = s["piston_pressure"] - s["lid_pressure"];
        let err = s["piston_pressure_err"].hypot(s["lid_pressure_err"]);
        eprintln!("{dims}D with side walls: P_piston − P_lid = {diff:.5} ± {err:.5}, N m g / A = {weight:.5}");
        let momentum = |f: &Frame| m * f.vz.iter().sum::<f64>();
        let lhs = diff * tau * area - n * m * g * tau;
        let dp = momentum(&end) - momentum(&start);
        assert!((lhs - dp).abs() <= 1e-9 * s["piston_pressure"] * tau * area, "{dims}D: {lhs:e} vs ΔP_z {dp:e}");
        assert!((diff - weight).abs() <= 3.0 * err && (diff - weight).abs() <= 0.02 * weight, "{dims}D: {diff} ± {err} vs {weight}");
        let (pin, pout) = (s["power_injected"], s["power_dissipated"]);
        let perr = s["power_injected_err"].hypot(s["power_dissipated_err"]);
        eprintln!("{dims}D with side walls: power injected {pin:.5e} W, dissipated {pout:.5e} ± {perr:.1e} W");
        assert!((pin - pout).abs() <= 3.0 * perr && (pin - pout).abs() <= 0.02 * pout, "{dims}D: {pin} vs {pout}");
        assert!(s["side_wall_collisions"] > 1000.0, "{dims}D: {}", s["side_wall_collisions"]);
    }
}

#[test]
fn side_walls_are_hit_on_both_sides() {
    let mut e = Engine3d::new_3d(walled_bed_3d()).unwrap();
    e.enable_trace();
    e.advance(0.5, u64::MAX).unwrap();
    for id in [WallId::Left, WallId::Right, WallId::Front, WallId::Back] {
        let hits = e.trace().iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { wall, .. } if *wall == id)).count();
        assert!(hits > 20, "{id:?}: {hits}");
    }
    // A checkpoint of a walled box continues bit for bit.
    let bytes = e.save_checkpoint().unwrap();
    let mut b: Engine3d = Engine3d::load_checkpoint(&bytes).unwrap();
    e.advance(1.0, u64::MAX).unwrap();
    b.advance(1.0, u64::MAX).unwrap();
    assert_eq!(e.disks(), b.disks());
}

#[test]
fn bad_side_wall_configs_are_refused_by_key() {
    let key = |c: EngineConfig| match c.validate() {
        Err(Error::Config { key, .. }) => key,
        other => panic!("expected a config error, got {other:?}"),
    };
    let mut c = walled_bed_2d();
    c.side_law = None;
    assert_eq!(key(c), "side_law");
    let mut c = EngineConfig::paper_bed(1.0);
    c.side_law = Some(Restitution::PAPER);
    assert_eq!(key(c), "side_law");
    let mut c = walled_bed_2d();
    c.boundary_y = BoundarySide::Walls;
    assert_eq!(key(c), "boundary_y");
    let mut c = walled_bed_2d();
    c.side_tangential_restitution = 2.0;
    assert_eq!(key(c), "side_tangential_restitution");
    // The default box is periodic in x and says nothing about it in its JSON.
    let json = serde_json::to_string(&EngineConfig::paper_bed(1.0)).unwrap();
    assert!(!json.contains("boundary_x") && !json.contains("side_"), "{json}");
}
