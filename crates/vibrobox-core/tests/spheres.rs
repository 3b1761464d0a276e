//! The 3D engine (spheres, `Engine3d`): its fast structures against their slow twins, its
//! invariants, and its physics against independent references.
//!
//! - Differential (exact, no tolerance): the tournament tree against the binary heap (every
//!   event) and the cell grid against all pairs (the physical events and the final states), in
//!   a periodic gas, a dense inelastic gas with the TC model, the 3D bed and a bed of rough
//!   spheres — the same comparisons `differential.rs` makes in 2D.
//! - Invariants: `check()` every few thousand events (no overlap beyond 1e-9 d, every sphere in
//!   the box and in its cell, the calendar consistent).
//! - Equation of state: elastic hard spheres against Carnahan–Starling.
//! - Homogeneous cooling: d ln T / d(collisions per particle) = −(1 − r²)/d, in 3D and in 2D.
//! - Rough elastic spheres conserve energy including rotation and equipartition it.
//! - The bed's momentum and energy balances, statistical and exact.
//! - Checkpoints continue bit for bit.

use std::collections::BTreeMap;
use vibrobox_core::engine::WallId;
use vibrobox_core::{
    BoundaryZ, Calendar, Disk, Engine, Engine3d, EngineConfig, EventKind, Frame, Neighbours, ReferenceHeap, Restitution, Vec3,
};

/// Whether this is a debug build (the O(N²) twin and the long runs are then cut short).
fn scaled(n: u64) -> u64 {
    if cfg!(debug_assertions) {
        (n / 20).max(1000)
    } else {
        n
    }
}

/// The 3D systems the differential tests compare.
fn systems() -> Vec<(&'static str, EngineConfig)> {
    let gas = EngineConfig::elastic_periodic_3d(250, 0.2);
    let mut dense = EngineConfig::elastic_periodic_3d(250, 0.4);
    dense.pair_law = Restitution::Constant { restitution: 0.9 };
    dense.contact_time = 1e-5;
    let bed = EngineConfig::paper_bed_3d(2.0, 0.02);
    let mut rough = EngineConfig::paper_bed_3d(3.0, 0.016);
    rough.pair_tangential_restitution = 0.5;
    rough.piston_tangential_restitution = 0.0;
    rough.lid_tangential_restitution = 0.9;
    vec![("periodic elastic gas", gas), ("dense inelastic gas", dense), ("3D bed", bed), ("rough spheres", rough)]
}

fn same_spheres(a: &[Disk<Vec3>], b: &[Disk<Vec3>]) -> Result<(), String> {
    let bits =
        |d: &Disk<Vec3>| [d.pos.x, d.pos.y, d.pos.z, d.vel.x, d.vel.y, d.vel.z, d.t, d.omega.x, d.omega.y, d.omega.z].map(f64::to_bits);
    match a.iter().zip(b).position(|(x, y)| bits(x) != bits(y)) {
        None if a.len() == b.len() => Ok(()),
        None => Err(format!("{} vs {} spheres", a.len(), b.len())),
        Some(i) => Err(format!("sphere {i}: {:?} vs {:?}", a[i], b[i])),
    }
}

/// Tree calendar vs heap calendar: 5 × 10⁴ events, each the same kind, participants and time
/// to the bit; the same sphere states at the end.
#[test]
fn tree_calendar_matches_reference_heap_in_3d() {
    let events = scaled(50_000);
    for (name, cfg) in systems() {
        let mut tree = Engine3d::new_3d(cfg.clone()).unwrap();
        let mut heap = Engine3d::<ReferenceHeap>::with_calendar(cfg).unwrap();
        let (mut pairs, mut crossings_y) = (0, 0);
        for k in 0..events {
            let a = tree.step().unwrap_or_else(|e| panic!("{name}: tree engine failed at event {k}: {e}"));
            let b = heap.step().unwrap_or_else(|e| panic!("{name}: heap engine failed at event {k}: {e}"));
            assert!(a == b && tree.time().to_bits() == heap.time().to_bits(), "{name}: event {k} differs: {a:?} vs {b:?}");
            pairs += matches!(a, EventKind::PairCollision { .. }) as u64;
            crossings_y += matches!(a, EventKind::CellCrossing { .. }) as u64;
        }
        same_spheres(tree.disks(), heap.disks()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(tree.counters(), heap.counters(), "{name}");
        assert!(pairs > events / 20, "{name}: only {pairs} pair collisions");
        assert!(crossings_y > 100, "{name}: no cell crossings");
    }
}

fn run_to_collisions<C: Calendar>(e: &mut Engine<C, Vec3>, n: usize, name: &str) {
    while e.trace().len() < n {
        e.step().unwrap_or_else(|err| panic!("{name}: {err}"));
    }
}

/// Cell grid vs all pairs: the first 2 × 10⁴ physical events are the same events at the same
/// times to the bit, and afterwards every sphere's stored state is the same to the bit. (The
/// twin's single cell makes every pair a candidate with 5 images per periodic axis: slow, hence
/// fewer events than in 2D.)
#[test]
fn cell_grid_matches_all_pairs_in_3d() {
    let collisions = scaled(20_000) as usize;
    for (name, cfg) in systems() {
        let mut cells = Engine3d::new_3d(cfg.clone()).unwrap();
        let mut all = Engine3d::new_3d(EngineConfig { neighbours: Neighbours::AllPairs, ..cfg }).unwrap();
        cells.enable_trace();
        all.enable_trace();
        run_to_collisions(&mut cells, collisions, name);
        run_to_collisions(&mut all, collisions, name);
        let (a, b) = (cells.trace(), all.trace());
        if let Some(k) = (0..a.len()).find(|&k| a[k].0.to_bits() != b[k].0.to_bits() || a[k].1 != b[k].1) {
            panic!("{name}: physical event {k} differs: {:?} (cells) vs {:?} (all pairs)", a[k], b[k]);
        }
        same_spheres(cells.disks(), all.disks()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(cells.counters().cell_crossings > all.counters().cell_crossings, "{name}: the grid was not exercised");
        let walls = a.iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { .. })).count();
        let periodic = cells.config().boundary == BoundaryZ::Periodic;
        assert!(periodic || walls > 0, "{name}: no wall collisions");
    }
}

/// `check()` every 2000 events over 4 × 10⁵ events of each system: no overlap beyond 1e-9 d,
/// every sphere inside the box and its cell, the calendar consistent.
#[test]
fn spheres_never_overlap_and_stay_in_their_cells() {
    for (name, cfg) in systems() {
        let mut e = Engine3d::new_3d(cfg).unwrap();
        let events = scaled(400_000);
        for k in 0..events {
            e.step().unwrap_or_else(|err| panic!("{name}: event {k}: {err}"));
            if k % 2000 == 0 {
                e.check().unwrap_or_else(|err| panic!("{name}: after event {k}: {err}"));
            }
        }
        e.check().unwrap_or_else(|err| panic!("{name}: at the end: {err}"));
    }
}

/// Elastic hard spheres in a periodic cube against the Carnahan–Starling equation of state
/// (N. F. Carnahan and K. E. Starling, J. Chem. Phys. 51, 635 (1969)),
/// Z = P V/(N k T) = (1 + η + η² − η³)/(1 − η)³, which agrees with simulation data to better
/// than 0.1 % at η = 0.1 and 0.2 % at η = 0.3 (its error grows to about 1 % only near
/// freezing, η ≈ 0.49). The virial theorem in 3D gives P V = N k T + (1/(3τ)) Σ σ Δp with
/// k T = (2/3) × the kinetic energy per sphere. Tolerance: 0.3 % plus three standard errors of
/// the run; a missing factor 1/3 or a 2D temperature would be off by tens of percent.
#[test]
fn virial_pressure_of_hard_spheres_follows_carnahan_starling() {
    if cfg!(debug_assertions) {
        return; // 10⁶ collisions: release builds only (`cargo test --release`, as CI runs)
    }
    for eta in [0.1, 0.3] {
        let mut cfg = EngineConfig::elastic_periodic_3d(1000, eta);
        cfg.warmup_seconds = 0.02;
        cfg.measure_seconds = if eta < 0.2 { 0.6 } else { 0.25 };
        let mut e = Engine3d::new_3d(cfg.clone()).unwrap();
        e.run().unwrap();
        let s = e.summary();
        let volume = cfg.width * cfg.depth * cfg.height;
        let kt = 2.0 / 3.0 * s["temperature"];
        let norm = volume / (cfg.particles as f64 * kt);
        let (z, err) = (s["virial_pressure"] * norm, s["virial_pressure_err"] * norm);
        let cs = (1.0 + eta + eta * eta - eta * eta * eta) / (1.0 - eta).powi(3);
        eprintln!("η = {eta}: Z = {z:.5} ± {err:.5}, Carnahan–Starling {cs:.5}, {} collisions", e.counters().pair_collisions);
        assert!(err > 0.0 && err < 0.002 * z, "η = {eta}: error {err} too large to test");
        assert!((z - cs).abs() <= 3.0 * err + 0.003 * cs, "η = {eta}: Z = {z} ± {err}, Carnahan–Starling {cs}");
        // Energy is conserved: the temperature is the initial ½ m v0².
        let t0 = 0.5 * cfg.mass * cfg.initial_speed.powi(2);
        assert!((s["temperature"] - t0).abs() < 1e-9 * t0, "T = {}", s["temperature"]);
    }
}

/// The cooling rate per collision of a freely cooling gas with constant r, fitted over its
/// samples: the slope of ln(kinetic energy) against collisions per particle (2 × pair
/// collisions / N) between 4 and 24 collisions per particle (after the initial equal speeds
/// have relaxed to a near-Maxwellian, before the gas could cluster).
fn cooling_slope(kinetic: &[f64], pair_collisions: &[u64], n: usize) -> f64 {
    let pts: Vec<(f64, f64)> = kinetic
        .iter()
        .zip(pair_collisions)
        .map(|(&k, &c)| (2.0 * c as f64 / n as f64, k.ln()))
        .filter(|&(c, _)| (4.0..=24.0).contains(&c))
        .collect();
    assert!(pts.len() > 50, "only {} samples in the fit window", pts.len());
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |(a, b), &(x, y)| (a + (x - mx) * (y - my), b + (x - mx) * (x - mx)));
    sxy / sxx
}

/// Homogeneous cooling: for a Maxwellian, each collision loses (1 − r²) k T on average (the
/// normal relative velocity of colliding pairs has ⟨g_n²⟩ = 4 k T/m), so with E = N (d/2) k T,
/// d ln T / d(collisions per particle) = −(1 − r²)/d: −(1 − r²)/3 for spheres, −(1 − r²)/2 for
/// disks (the Enskog–Boltzmann result at the Maxwellian level). r = 0.9, dilute gases (η = 0.05,
/// φ = 0.1), no TC model. Tolerance 3 %: the homogeneous cooling state's Sonine coefficient
/// (|a₂| ≈ 0.01 at r = 0.9, van Noije & Ernst 1998) changes the rate by about 0.2 %, and the
/// density correlations of a finite dilute gas by about 1 %; a 2D rate in 3D would be 50 % off.
#[test]
fn homogeneous_cooling_follows_the_maxwellian_rate() {
    let r: f64 = 0.9;
    let n = 2000;
    for dims in [3, 2] {
        let mut cfg = if dims == 3 { EngineConfig::elastic_periodic_3d(n, 0.05) } else { EngineConfig::elastic_periodic(n, 0.1) };
        cfg.pair_law = Restitution::Constant { restitution: r };
        cfg.warmup_seconds = 0.0;
        // Long enough for > 24 collisions per particle while the gas cools (about 0.4 s).
        cfg.measure_seconds = 2.0;
        cfg.sample_interval = 0.002;
        let (series, collisions) = if dims == 3 {
            let mut e = Engine3d::new_3d(cfg).unwrap();
            e.run().unwrap();
            (e.timeseries().clone(), e.counters().pair_collisions)
        } else {
            let mut e = Engine::new(cfg).unwrap();
            e.run().unwrap();
            (e.timeseries().clone(), e.counters().pair_collisions)
        };
        assert!(2.0 * collisions as f64 / n as f64 > 24.0, "{dims}D: only {collisions} collisions");
        let slope = cooling_slope(&series.kinetic_energy, &series.pair_collisions, n);
        let expected = -(1.0 - r * r) / dims as f64;
        eprintln!("{dims}D: d ln T / d(collisions per particle) = {slope:.5}, Maxwellian {expected:.5}");
        assert!((slope - expected).abs() <= 0.03 * expected.abs(), "{dims}D: slope {slope}, expected {expected}");
    }
}

/// Perfectly rough elastic spheres (r = 1, tangential restitution 1, I = m d²/10) conserve
/// their total kinetic energy, translational plus rotational, to rounding, and share it
/// equally between the three translational and three rotational degrees of freedom: the
/// rotational "temperature" per sphere equals the translational one (starting from no spin at
/// all). Tolerance 2 % plus three standard errors.
#[test]
fn rough_elastic_spheres_conserve_and_equipartition_energy() {
    let mut cfg = EngineConfig::elastic_periodic_3d(500, 0.2);
    cfg.pair_tangential_restitution = 1.0;
    cfg.warmup_seconds = 0.05;
    cfg.measure_seconds = 0.2;
    let mut e = Engine3d::new_3d(cfg.clone()).unwrap();
    e.run().unwrap();
    let s = e.summary();
    let series = e.timeseries();
    let total0 = series.kinetic_energy[0] + series.rotational_energy[0];
    assert_eq!(series.rotational_energy[0], 0.0, "no spin at t = 0");
    for (k, (&tr, &rot)) in series.kinetic_energy.iter().zip(&series.rotational_energy).enumerate() {
        assert!((tr + rot - total0).abs() <= 1e-9 * total0, "sample {k}: energy {} vs {total0}", tr + rot);
    }
    let (t, w) = (s["temperature"], s["rotational_temperature"]);
    let err = s["temperature_err"].hypot(s["rotational_temperature_err"]);
    eprintln!("translational {t:e} J, rotational {w:e} J per sphere, σ = {err:e}");
    assert!((w - t).abs() <= 0.02 * t + 3.0 * err, "rotational {w} vs translational {t} per sphere");
}

/// One 3D bed run (n = 2, spheres in a 2 cm × 2 cm box, 200 spheres, 20 Hz, r(v)) for the
/// balances: 10 s measured after 10 periods.
fn bed_run(cfg: EngineConfig) -> (BTreeMap<String, f64>, Frame, Frame) {
    let mut e = Engine3d::new_3d(cfg.clone()).unwrap();
    assert!(e.advance(cfg.warmup_seconds, u64::MAX).unwrap());
    let start = e.frame();
    assert!(e.advance(e.end_time(), u64::MAX).unwrap());
    (e.summary(), start, e.frame())
}

/// Momentum and energy balances of the 3D bed (as `balances.rs` in 2D): P_piston − P_lid =
/// N m g/(L_x L_y) within 3 standard errors and 2 % (over τ = 10 s the change of the total
/// momentum contributes at most N m 2V/(τ L_x L_y), 2 % of the weight per area), power
/// injected = power dissipated within 3 standard errors and 2 %, and the exact identities
/// behind both, with the changes of momentum and energy measured from frames, to 1e-9.
#[test]
fn bed_of_spheres_balances_momentum_and_energy() {
    let mut cfg = EngineConfig::paper_bed_3d(2.0, 0.02);
    cfg.measure_seconds = if cfg!(debug_assertions) { 1.0 } else { 10.0 };
    let (s, start, end) = bed_run(cfg.clone());
    let area = cfg.width * cfg.depth;
    let (n, m, g, tau) = (cfg.particles as f64, cfg.mass, cfg.gravity, cfg.measure_seconds);
    let weight = n * m * g / area;
    let diff = s["piston_pressure"] - s["lid_pressure"];
    let err = s["piston_pressure_err"].hypot(s["lid_pressure_err"]);
    eprintln!("P_piston − P_lid = {diff:.5} ± {err:.5} N/m², N m g / A = {weight:.5}");
    let momentum = |f: &Frame| m * f.vz.iter().sum::<f64>();
    let lhs = diff * tau * area - n * m * g * tau;
    let dp = momentum(&end) - momentum(&start);
    assert!((lhs - dp).abs() <= 1e-9 * s["piston_pressure"] * tau * area, "impulses − weight τ = {lhs:e}, ΔP_z = {dp:e}");
    let energy = |f: &Frame| -> f64 {
        (0..f.x.len()).map(|k| 0.5 * m * (f.vx[k] * f.vx[k] + f.vy[k] * f.vy[k] + f.vz[k] * f.vz[k]) + m * g * f.z[k]).sum()
    };
    let (pin, pout) = (s["power_injected"], s["power_dissipated"]);
    let de = energy(&end) - energy(&start);
    assert!(((pin - pout) * tau - de).abs() <= 1e-9 * pin * tau, "work − dissipation ≠ ΔE = {de:e}");
    if cfg!(debug_assertions) {
        return;
    }
    assert!((diff - weight).abs() <= 3.0 * err && (diff - weight).abs() <= 0.02 * weight, "{diff} ± {err} vs {weight}");
    assert!(s["lid_pressure"] > 0.1 * weight, "the lid is pushed: {}", s["lid_pressure"]);
    let perr = s["power_injected_err"].hypot(s["power_dissipated_err"]);
    eprintln!("power injected {pin:.5e} W, dissipated {pout:.5e} W ± {perr:.2e}");
    assert!((pin - pout).abs() <= 3.0 * perr && (pin - pout).abs() <= 0.02 * pout, "{pin} vs {pout}");
}

/// A 3D run continued from a checkpoint is bit-identical to one that never stopped; a 2D
/// checkpoint is refused by the 3D engine and a 3D one by the 2D engine, by name.
#[test]
fn checkpoints_of_spheres_continue_bit_for_bit() {
    let mut cfg = EngineConfig::paper_bed_3d(2.0, 0.02);
    cfg.pair_tangential_restitution = 0.5;
    cfg.snapshot_times = vec![0.1, 0.3, 0.6];
    let mut a = Engine3d::new_3d(cfg).unwrap();
    a.advance(0.2, u64::MAX).unwrap();
    let bytes = a.save_checkpoint().unwrap();
    assert_eq!(vibrobox_core::checkpoint::raw::dimensions(&bytes).unwrap(), 3);
    let mut b: Engine3d = Engine3d::load_checkpoint(&bytes).unwrap();
    let end = a.end_time();
    a.advance(end, u64::MAX).unwrap();
    b.advance(end, u64::MAX).unwrap();
    same_spheres(a.disks(), b.disks()).unwrap();
    assert_eq!(a.counters(), b.counters());
    assert_eq!(format!("{:?}", a.summary()), format!("{:?}", b.summary()));
    assert_eq!(a.frames().len(), 3);
    assert_eq!(a.frames()[2].omega.len(), 3 * a.disks().len());
    let refused = |r: vibrobox_core::Result<Engine>| match r {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a 3D checkpoint was accepted by the 2D engine"),
    };
    assert!(refused(Engine::load_checkpoint(&bytes)).contains("3D run"));
    let two_d = Engine::new(EngineConfig::paper_bed(1.0)).unwrap().save_checkpoint().unwrap();
    match Engine3d::<vibrobox_core::TournamentTree>::load_checkpoint(&two_d) {
        Err(e) => assert!(e.to_string().contains("2D run"), "{e}"),
        Ok(_) => panic!("a 2D checkpoint was accepted by the 3D engine"),
    }
}

/// The piston and lid are walls along z in 3D too: a sphere's wall collisions name them.
#[test]
fn walls_of_the_3d_bed_are_hit() {
    let mut e = Engine3d::new_3d(EngineConfig::paper_bed_3d(1.0, 0.02)).unwrap();
    e.enable_trace();
    e.advance(0.5, u64::MAX).unwrap();
    let hits = |w: WallId| e.trace().iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { wall, .. } if *wall == w)).count();
    assert!(hits(WallId::Piston) > 100 && hits(WallId::Lid) > 0, "piston {}, lid {}", hits(WallId::Piston), hits(WallId::Lid));
}
