//! The open top (`boundary = "piston"`): the piston below, no lid, the particles flying as high
//! as they are thrown; the cell grid's top row is open upwards.
//!
//! - Momentum balance (SPEC §3 without the lid): over a window of length τ, Newton's second law
//!   for all particles gives exactly (momentum given by the piston) − N m g τ = ΔP_z, so
//!   P_piston = N m g / L (2D, per length; N m g / (L_x L_y) in 3D) + ΔP_z / (τ L). As in
//!   `balances.rs`, |ΔP_z| ≤ N m × 2 V bounds the last term, here by 2 % of the weight for the
//!   windows below (2D: 200 disks × 3e-5 kg × 2 × 2 m/s / (10 s × 0.2 m) = 0.0012 N/m against
//!   N m g / L = 0.294 N/m, 0.4 %; 3D: 200 spheres, 20 mm × 20 mm, 10 s: 6 N/m² against
//!   147 N/m², 4 % in the worst case, 0.4 % for a typical |ΔP_z| of a tenth of the bound; both
//!   waveforms in 2D, the two-parabola in 3D). Checked within 3 standard errors (the engine's
//!   jackknife) and 2 %, and exactly over the window from frames at its ends (1e-9 of the
//!   piston's impulse). No lid: no lid collisions, P_lid = 0.
//! - Energy balance: power injected = power dissipated within 3σ and 2 %, and exactly
//!   (1e-9 of the energy injected) with ΔE from the frames.
//! - Differential (exact): tree vs heap calendar and cell grid vs all pairs, bit for bit, on an
//!   open-top bed whose grid is lower than most flights (most disks spend time in the open top
//!   row), and on a mixture (an intruder among small disks), whose balance is checked too.
//! - The profiles' range: the default top is the highest point any centre reached during the
//!   warm-up, at least the highest centre seen in snapshots every 0.5 ms and above it by less
//!   than the way a disk flies in half that time (|v| ≤ 2 m/s: 0.5 mm); a given
//!   `profile_height` is used as it is; particles above it are counted nowhere and the
//!   histograms' bands and fields share it; a checkpoint continues bit for bit before and after
//!   the top is fixed.
//! - Bad configs are refused by key.

mod twins;

use std::collections::BTreeMap;
use vibrobox_core::engine::WallId;
use vibrobox_core::{BoundaryZ, Engine, Engine3d, EngineConfig, Error, EventKind, Frame, TournamentTree, Vector, Waveform};

/// The paper's bed at n = 2 (200 disks, r(v), 20 Hz, A = 25 mm) with the open top; `height` is
/// raised to 10 cm, the region where the disks start and the grid.
fn open_bed() -> EngineConfig {
    let mut cfg = EngineConfig::paper_bed(2.0);
    cfg.boundary = BoundaryZ::Piston;
    cfg.height = 0.1;
    cfg
}

/// The 3D bed at n = 2: 200 spheres in 20 mm × 20 mm, open top.
fn open_bed_3d() -> EngineConfig {
    let mut cfg = EngineConfig::paper_bed_3d(2.0, 0.02);
    cfg.boundary = BoundaryZ::Piston;
    cfg.height = 0.1;
    cfg
}

struct Run {
    summary: BTreeMap<String, f64>,
    cfg: EngineConfig,
    start: Frame,
    end: Frame,
}

fn run<V: Vector>(mut cfg: EngineConfig, measure: f64) -> Run {
    cfg.measure_seconds = measure;
    let mut e = Engine::<TournamentTree, V>::with_calendar(cfg.clone()).unwrap();
    assert!(e.advance(cfg.warmup_seconds, u64::MAX).unwrap());
    let start = e.frame();
    assert!(e.advance(e.end_time(), u64::MAX).unwrap());
    e.check().unwrap();
    let end = e.frame();
    let summary = e.summary();
    assert_eq!(summary["measured_seconds"], cfg.measure_seconds, "every block completed");
    assert_eq!(e.counters().lid_collisions, 0, "no lid");
    Run { summary, cfg, start, end }
}

fn cross_section(cfg: &EngineConfig) -> f64 {
    if cfg.dimensions == 3 {
        cfg.width * cfg.depth
    } else {
        cfg.width
    }
}

/// Σ m v_z and Σ (½ m v² + m g z) of a frame, in 2D or 3D.
fn momentum_and_energy(f: &Frame, cfg: &EngineConfig) -> (f64, f64) {
    let m = cfg.mass;
    let vy = |k: usize| f.vy.get(k).copied().unwrap_or(0.0);
    let p = m * f.vz.iter().sum::<f64>();
    let e = (0..f.z.len()).map(|k| 0.5 * m * (f.vx[k].powi(2) + vy(k).powi(2) + f.vz[k].powi(2)) + m * cfg.gravity * f.z[k]).sum();
    (p, e)
}

/// Both balances, statistically and exactly (module doc for the references and tolerances).
fn balances(name: &str, r: &Run) {
    let Run { summary: s, cfg, start, end } = r;
    let area = cross_section(cfg);
    let weight = cfg.particles as f64 * cfg.mass * cfg.gravity / area;
    let (pp, err) = (s["piston_pressure"], s["piston_pressure_err"]);
    eprintln!("{name}: P_piston = {pp:.6} ± {err:.6}, N m g / area = {weight:.6} ({:+.3} %)", 100.0 * (pp / weight - 1.0));
    assert!(err > 0.0 && err.is_finite(), "{name}: {err}");
    assert_eq!((s["lid_pressure"], s["lid_collision_rate"]), (0.0, 0.0), "{name}: no lid");
    assert!((pp - weight).abs() <= 3.0 * err, "{name}: P_piston = {pp}, N m g / area = {weight}, σ = {err}");
    assert!((pp - weight).abs() <= 0.02 * weight, "{name}: P_piston = {pp}, N m g / area = {weight}");
    let (pin, pout) = (s["power_injected"], s["power_dissipated"]);
    let perr = s["power_injected_err"].hypot(s["power_dissipated_err"]);
    eprintln!("{name}: P_in = {pin:.6e} W, P_diss = {pout:.6e} W, σ = {perr:.2e} ({:+.3} %)", 100.0 * (pin / pout - 1.0));
    assert!(pin > 0.0 && perr > 0.0 && perr.is_finite());
    assert!((pin - pout).abs() <= 3.0 * perr, "{name}: injected {pin} W, dissipated {pout} W, σ = {perr}");
    assert!((pin - pout).abs() <= 0.02 * pout, "{name}: injected {pin} W, dissipated {pout} W");
    // The exact identities over the window.
    let tau = cfg.measure_seconds;
    let impulse = pp * tau * area;
    let lhs = impulse - cfg.particles as f64 * cfg.mass * cfg.gravity * tau;
    let ((p0, e0), (p1, e1)) = (momentum_and_energy(start, cfg), momentum_and_energy(end, cfg));
    assert!((lhs - (p1 - p0)).abs() <= 1e-9 * impulse, "{name}: impulse − weight τ = {lhs:e}, ΔP_z = {:e}", p1 - p0);
    let injected = pin * tau;
    let de = (pin - pout) * tau;
    assert!((de - (e1 - e0)).abs() <= 1e-9 * injected, "{name}: work − dissipation = {de:e} J, ΔE = {:e} J", e1 - e0);
}

#[test]
fn piston_pressure_is_the_weight_2d_two_parabola() {
    balances("2D two-parabola", &run::<vibrobox_core::vec2::Vec2>(open_bed(), 10.0));
}

#[test]
fn piston_pressure_is_the_weight_2d_sine() {
    let cfg = EngineConfig { waveform: Waveform::Sine, ..open_bed() };
    balances("2D sine", &run::<vibrobox_core::vec2::Vec2>(cfg, 10.0));
}

#[test]
fn piston_pressure_is_the_weight_3d() {
    balances("3D two-parabola", &run::<vibrobox_core::Vec3>(open_bed_3d(), 10.0));
}

/// A bed whose grid (height 19 mm, the paper's lid position) is far below most flights: the
/// open top row holds most disks most of the time.
fn low_grid_bed() -> EngineConfig {
    EngineConfig { boundary: BoundaryZ::Piston, ..EngineConfig::paper_bed(2.0) }
}

fn compare<V: Vector>(name: &str, cfg: EngineConfig, events: u64, collisions: usize) {
    let t = twins::agree::<V>(name, &cfg, events, collisions);
    assert_eq!(t.tree_counters.lid_collisions, 0, "{name}: no lid, no lid collision");
    let cells = t.cells;
    let a = cells.trace();
    let pistons = a.iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { wall: WallId::Piston, .. })).count();
    let pairs = a.iter().filter(|(_, k)| matches!(k, EventKind::PairCollision { .. })).count();
    assert!(pistons > 1000 && pairs > 1000, "{name}: {pistons} piston and {pairs} pair collisions");
    assert!(!a.iter().any(|(_, k)| matches!(k, EventKind::WallCollision { wall: WallId::Lid, .. })), "{name}: a lid collision");
    // The grid's top was actually left behind: some centre is far above it.
    let top = cfg.height;
    let above = cells.frame().z.iter().filter(|&&z| z > top).count();
    assert!(above > 0 || cells.summary()["profile_height"] > top, "{name}: nothing flew above the grid");
}

#[test]
fn tree_and_heap_cells_and_all_pairs_agree_on_an_open_top() {
    let collisions = if cfg!(debug_assertions) { 5_000 } else { 100_000 };
    compare::<vibrobox_core::vec2::Vec2>("2D two-parabola", low_grid_bed(), 100_000, collisions);
    let sine = EngineConfig { waveform: Waveform::Sine, ..low_grid_bed() };
    compare::<vibrobox_core::vec2::Vec2>("2D sine", sine, 100_000, collisions);
    let mut bed3 = open_bed_3d();
    bed3.height = 0.019;
    compare::<vibrobox_core::Vec3>("3D two-parabola", bed3, 50_000, collisions / 2);
}

/// The default top of the profiles is the highest centre of the warm-up (module doc for the
/// tolerance), stated in the summary; the profiles cover [−A, top].
#[test]
fn default_profile_top_is_the_highest_centre_of_the_warm_up() {
    let mut cfg = low_grid_bed();
    cfg.warmup_seconds = 0.25;
    cfg.measure_seconds = 0.25;
    let dt = 5e-4;
    cfg.snapshot_times = (0..=500).map(|k| k as f64 * dt).collect();
    cfg.velocity_histograms = true;
    cfg.fields = vec![4, 10];
    let mut e = Engine::new(cfg.clone()).unwrap();
    assert!(e.advance(0.1, u64::MAX).unwrap());
    assert!(e.summary()["profile_height"].is_nan(), "not fixed during the warm-up");
    e.run().unwrap();
    e.check().unwrap();
    let top = e.summary()["profile_height"];
    let seen = e.frames().iter().filter(|f| f.time <= cfg.warmup_seconds).flat_map(|f| f.z.iter().copied()).fold(f64::MIN, f64::max);
    eprintln!("profile top {top} m, highest centre in the warm-up's snapshots {seen} m");
    assert!(top >= seen && top - seen < 2.0 * dt / 2.0 + 1e-12, "top {top} m, seen {seen} m");
    assert!(top > 5.0 * cfg.height, "the disks flew far above the grid: {top} m");
    let p = e.profiles();
    let bin_h = (top + cfg.amplitude) / cfg.profile_bins as f64;
    assert!((p.z[0] - (-cfg.amplitude + 0.5 * bin_h)).abs() < 1e-12 && (p.z[cfg.profile_bins - 1] - (top - 0.5 * bin_h)).abs() < 1e-12);
    // Density integrates to the disks inside the range (at most N).
    let inside: f64 = p.density.iter().map(|d| d * bin_h * cfg.width).sum();
    assert!(inside > 0.5 * cfg.particles as f64 && inside <= cfg.particles as f64 * (1.0 + 1e-12), "{inside}");
    let fields = e.field_table().unwrap();
    let fz = fields.column("z").unwrap();
    assert!(fz.iter().all(|&z| z > -cfg.amplitude && z < top), "{fz:?}");
    let v = e.velocity_table().unwrap();
    assert!(v.z_max.iter().all(|&z| z <= top + 1e-12), "the bands end at the top");
}

/// A given top is used; disks above it are counted nowhere (and break nothing).
#[test]
fn a_given_profile_top_cuts_the_profiles() {
    let mut cfg = low_grid_bed();
    (cfg.warmup_seconds, cfg.measure_seconds) = (0.2, 0.3);
    cfg.profile_height = Some(0.01);
    cfg.velocity_histograms = true;
    cfg.fields = vec![4, 5];
    let mut e = Engine::new(cfg.clone()).unwrap();
    e.run().unwrap();
    let s = e.summary();
    assert_eq!(s["profile_height"], 0.01);
    let p = e.profiles();
    let bin_h = (0.01 + cfg.amplitude) / cfg.profile_bins as f64;
    let inside: f64 = p.density.iter().map(|d| d * bin_h * cfg.width).sum();
    assert!(inside > 0.0 && inside < 0.99 * cfg.particles as f64, "{inside} of {} disks in the range", cfg.particles);
    assert!(e.field_table().unwrap().column("z").unwrap().iter().all(|&z| z < 0.01));
}

/// A checkpoint during the warm-up (the top still open, its running maximum saved) and one in
/// the measurement (the top fixed) both continue bit for bit.
#[test]
fn checkpoints_continue_bit_for_bit_before_and_after_the_top_is_fixed() {
    let mut cfg = low_grid_bed();
    (cfg.warmup_seconds, cfg.measure_seconds) = (0.2, 0.2);
    cfg.velocity_histograms = true;
    cfg.fields = vec![4, 5];
    let mut whole = Engine::new(cfg.clone()).unwrap();
    whole.run().unwrap();
    let want: Vec<(String, u64)> = whole.summary().into_iter().map(|(k, v)| (k, v.to_bits())).collect();
    for stop in [0.1, 0.3] {
        let mut first = Engine::new(cfg.clone()).unwrap();
        first.advance(stop, u64::MAX).unwrap();
        let mut second: Engine = Engine::load_checkpoint(&first.save_checkpoint().unwrap()).unwrap();
        second.run().unwrap();
        let got: Vec<(String, u64)> = second.summary().into_iter().map(|(k, v)| (k, v.to_bits())).collect();
        assert_eq!(got, want, "continued from t = {stop} s");
        assert_eq!(second.profiles().density, whole.profiles().density);
    }
}

fn refused_key(cfg: EngineConfig) -> String {
    match cfg.validate() {
        Err(Error::Config { key, .. }) => key,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn bad_open_top_configs_are_refused_by_key() {
    let cfg = low_grid_bed();
    cfg.validate().unwrap();
    assert!(serde_json::to_string(&cfg).unwrap().contains(r#""boundary":"piston""#));
    // No gravity: nothing would come back through the open top.
    assert_eq!(refused_key(EngineConfig { gravity: 0.0, ..cfg.clone() }), "gravity");
    assert_eq!(refused_key(EngineConfig { height: 0.001, ..cfg.clone() }), "height");
    assert_eq!(refused_key(EngineConfig { profile_height: Some(-0.03), ..cfg.clone() }), "profile_height");
    assert_eq!(refused_key(EngineConfig { profile_height: Some(f64::NAN), ..cfg.clone() }), "profile_height");
    EngineConfig { profile_height: Some(1.0), ..cfg.clone() }.validate().unwrap();
    // With a lid the range must lie in the box.
    let lid = EngineConfig::paper_bed(2.0);
    EngineConfig { profile_height: Some(lid.height), ..lid.clone() }.validate().unwrap();
    assert_eq!(refused_key(EngineConfig { profile_height: Some(lid.height * 1.01), ..lid.clone() }), "profile_height");
    let e = EngineConfig { profile_height: Some(-0.03), ..lid.clone() }.validate().unwrap_err().to_string();
    assert!(e.starts_with("profile_height = -0.03") && e.contains("must lie in the box"), "{e}");
    let gas = EngineConfig::elastic_periodic(100, 0.3);
    assert_eq!(refused_key(EngineConfig { profile_height: Some(2.0 * gas.height), ..gas.clone() }), "profile_height");
}

#[test]
fn a_3d_open_top_runs_with_check_every_2000_events() {
    let mut cfg = open_bed_3d();
    cfg.height = 0.019;
    let mut e = Engine3d::new_3d(cfg).unwrap();
    for _ in 0..50 {
        e.advance(f64::INFINITY, 2000).unwrap();
        e.check().unwrap();
    }
    assert_eq!(e.counters().lid_collisions, 0);
}

/// The paper's bed of 100 small disks (n = 2, L = 10 cm) with one intruder of 3 diameters and
/// 9 masses (a disk of the same density), on the open top.
fn open_intruder_bed() -> EngineConfig {
    use vibrobox_core::config::Species;
    let mut base = EngineConfig::paper_bed(2.0);
    (base.width, base.height, base.boundary) = (0.1, 0.1, BoundaryZ::Piston);
    let list = vec![
        Species { name: "intruder".into(), particles: 1, diameter: 0.006, mass: 9.0 * 3e-5 },
        Species { name: "bed".into(), particles: 100, diameter: 0.002, mass: 3e-5 },
    ];
    EngineConfig { particles: 101, diameter: 0.0, mass: 0.0, species: list, ..base }
}

/// A mixture on the open top: the twins agree bit for bit (the intruder, a large particle,
/// is every small one's candidate wherever it flies), and the weight of every species is
/// carried: P_piston = (Σ_s N_s m_s) g / L = 0.3205 N/m within 3σ and 2 %. Over τ = 20 s the
/// change of the momentum bounds the difference by M × 2 × 2V / (τ L) = 4 % at worst.
#[test]
fn a_mixture_on_the_open_top_is_exact_and_carried() {
    let cfg = open_intruder_bed();
    let collisions = if cfg!(debug_assertions) { 5_000 } else { 50_000 };
    compare::<vibrobox_core::vec2::Vec2>("open-top mixture", cfg.clone(), 50_000, collisions);
    let Run { summary: s, cfg, .. } = run::<vibrobox_core::vec2::Vec2>(cfg, 20.0);
    let weight = cfg.species.iter().map(|k| k.particles as f64 * k.mass).sum::<f64>() * cfg.gravity / cfg.width;
    let (pp, err) = (s["piston_pressure"], s["piston_pressure_err"]);
    eprintln!("open-top mixture: P_piston = {pp:.6} ± {err:.6}, weight / L = {weight:.6} ({:+.3} %)", 100.0 * (pp / weight - 1.0));
    assert!((pp - weight).abs() <= 3.0 * err && (pp - weight).abs() <= 0.02 * weight, "P_piston = {pp} ± {err}, weight {weight}");
}

#[test]
fn an_open_top_run_continues_from_the_last_state_of_another() {
    // initial.from on the open top: the last frame of a 20 Hz run, centres far above the grid
    // included, starts a 25 Hz run at t = 0 with exactly those states (bit for bit), every
    // invariant holding, and the new run keeps its weight on the piston (P_piston = N m g / L
    // within 3σ + 2 %, as above).
    let mut first = Engine::new(low_grid_bed()).unwrap();
    first.advance(2.0, u64::MAX).unwrap();
    let last = first.frame();
    assert!(last.z.iter().any(|&z| z > low_grid_bed().height), "some centre above the grid");
    let mut ramp = EngineConfig { frequency: 25.0, ..low_grid_bed() };
    (ramp.warmup_seconds, ramp.measure_seconds) = (0.5, 6.0);
    let mut next: Engine = Engine::from_frame(ramp.clone(), &last).unwrap();
    next.check().unwrap();
    let start = next.frame();
    for (a, b) in [(&start.x, &last.x), (&start.z, &last.z), (&start.vx, &last.vx), (&start.vz, &last.vz)] {
        assert!(a.iter().zip(b.iter()).all(|(p, q)| p.to_bits() == q.to_bits()), "the state is taken as it is");
    }
    next.run().unwrap();
    next.check().unwrap();
    let s = next.summary();
    let weight = ramp.particles as f64 * ramp.mass * ramp.gravity / ramp.width;
    let (p, e) = (s["piston_pressure"], s["piston_pressure_err"]);
    assert!((p - weight).abs() < 3.0 * e + 0.02 * weight, "P_piston {p} ± {e} vs {weight}");
    assert_eq!(next.counters().lid_collisions, 0);
}
