//! Mixtures (`species`): particles of several diameters and masses, colliding with the reduced
//! mass, a large intruder among small grains without cells as wide as the intruder.
//!
//! Each test states its reference and tolerance. The fast structures are compared with their
//! twins bit for bit, as for one species (tests/differential.rs): the tree calendar with the
//! heap, the cell grid (with the large particles' wide neighbourhoods) with all pairs.

use vibrobox_core::collision::{collide_disks, PairBodies, Roughness};
use vibrobox_core::config::Species;
use vibrobox_core::vec2::Vec2;
use vibrobox_core::vector::{Vec3, Vector};
use vibrobox_core::{BoundaryZ, Engine, Engine3d, EngineConfig, EventKind, Neighbours, ReferenceHeap, Restitution};

fn species(name: &str, particles: usize, diameter: f64, mass: f64) -> Species {
    Species { name: name.into(), particles, diameter, mass }
}

/// `base` with its particles replaced by `list`.
fn mixture(base: EngineConfig, list: Vec<Species>) -> EngineConfig {
    EngineConfig { particles: list.iter().map(|s| s.particles).sum(), diameter: 0.0, mass: 0.0, species: list, ..base }
}

/// An elastic bidisperse gas (d = 2 and 3 mm, masses 1 : 2.25 : as discs of one density) in a
/// periodic box without gravity.
fn bidisperse_gas() -> EngineConfig {
    let base = EngineConfig::elastic_periodic(300, 0.35);
    mixture(base, vec![species("small", 200, 0.002, 3e-5), species("large", 100, 0.003, 6.75e-5)])
}

/// The paper's bed of small disks (n = `layers`, L = 10 cm) with one intruder of `ratio` small
/// diameters and `mass_ratio` small masses, listed first, so it starts at the bottom.
fn intruder_bed(layers: f64, ratio: f64, mass_ratio: f64) -> EngineConfig {
    let mut base = EngineConfig::paper_bed(layers);
    base.width = 0.1;
    base.height = layers * 0.002 + 0.015 + ratio * 0.002;
    let small = (layers * base.width / 0.002).round() as usize;
    mixture(base, vec![species("intruder", 1, ratio * 0.002, mass_ratio * 3e-5), species("bed", small, 0.002, 3e-5)])
}

/// The 3D bed (2.5 cm × 2.5 cm, 2 layers of 2 mm spheres) with one intruder of 4 diameters.
fn intruder_bed_3d() -> EngineConfig {
    let mut base = EngineConfig::paper_bed_3d(2.0, 0.025);
    base.height += 0.008;
    let bed = base.particles;
    mixture(base, vec![species("intruder", 1, 0.008, 64.0 * 3e-5), species("bed", bed, 0.002, 3e-5)])
}

fn physical(e: &[(f64, EventKind)]) -> Vec<(u64, EventKind)> {
    e.iter().map(|&(t, k)| (t.to_bits(), k)).collect()
}

#[test]
fn a_collision_of_unequal_bodies_uses_the_reduced_mass() {
    // Reference: momentum m_i v_i + m_j v_j is conserved, g_n' = −r g_n, the energy lost is
    // ½ μ (1 − r²) g_n² with μ = m_i m_j / (m_i + m_j); rough: the contact velocity
    // G = g_t − (R_i ω_i + R_j ω_j) becomes −β G and the angular momentum about the contact
    // point is conserved (I = q m R²). Tolerance 1e-12 relative (rounding).
    let (mi, mj, ri, rj, q) = (9.0, 1.0, 3e-3, 1e-3, 0.5);
    let n = Vec2::new(0.6, 0.8);
    for (r, beta) in [(1.0, -1.0), (0.7, -1.0), (0.8, 0.4), (1.0, 1.0)] {
        let (mut vi, mut vj) = (Vec2::new(-0.3, -1.2), Vec2::new(0.5, 0.9));
        let (mut wi, mut wj) = (40.0, -250.0);
        let g0 = vi - vj;
        let gn0 = g0.dot(n);
        let contact = |vi: Vec2, vj: Vec2, wi: f64, wj: f64| (vi - vj).dot(n.perp()) - (ri * wi + rj * wj);
        let big_g0 = contact(vi, vj, wi, wj);
        let p0 = mi * vi + mj * vj;
        let energy = |vi: Vec2, vj: Vec2, wi: f64, wj: f64| {
            0.5 * mi * vi.norm2() + 0.5 * mj * vj.norm2() + 0.5 * q * (mi * ri * ri * wi * wi + mj * rj * rj * wj * wj)
        };
        // Angular momentum about the contact point (centres at ±R along n̂ from it): r × m v + I ω.
        let cross = |a: Vec2, b: Vec2| a.x * b.z - a.z * b.x;
        let l = |vi: Vec2, vj: Vec2, wi: f64, wj: f64| {
            mi * cross(ri * n, vi) + mj * cross(-rj * n, vj) + q * (mi * ri * ri * wi + mj * rj * rj * wj)
        };
        let (e0, l0) = (energy(vi, vj, wi, wj), l(vi, vj, wi, wj));
        let bodies = PairBodies::new([mi, mj], [ri, rj]);
        let imp = collide_disks(&mut vi, &mut vj, &mut wi, &mut wj, n, r, Roughness { beta, q }, &bodies).unwrap();
        let mu = mi * mj / (mi + mj);
        assert!((mi * vi + mj * vj - p0).norm() < 1e-12 * p0.norm().max(1.0), "momentum, r {r} beta {beta}");
        assert!(((vi - vj).dot(n) + r * gn0).abs() < 1e-12, "restitution");
        let lost = e0 - energy(vi, vj, wi, wj);
        let rough_loss = if beta == -1.0 { 0.0 } else { 0.5 * mu * q / (1.0 + q) * (1.0 - beta * beta) * big_g0 * big_g0 };
        let expected = 0.5 * mu * (1.0 - r * r) * gn0 * gn0 + rough_loss;
        assert!((lost - expected).abs() < 1e-12 * e0, "energy lost {lost} vs {expected}, r {r} beta {beta}");
        assert!((imp.energy_lost_per_mass * mi - expected).abs() < 1e-12 * e0, "reported loss");
        assert!((imp.normal_impulse_per_mass * mi - mu * (1.0 + r) * (-gn0)).abs() < 1e-12, "impulse μ (1 + r) |g_n|");
        if beta != -1.0 {
            let big_g1 = contact(vi, vj, wi, wj);
            assert!((big_g1 + beta * big_g0).abs() < 1e-12 * big_g0.abs(), "G' = −β G: {big_g1} vs {big_g0}");
            assert!((l(vi, vj, wi, wj) - l0).abs() < 1e-12 * l0.abs().max(1e-3), "angular momentum about the contact point");
        }
    }
}

#[test]
fn unequal_rough_spheres_reverse_their_contact_velocity() {
    // Reference as above, in 3D: G = g_t − (R_i ω_i + R_j ω_j) × n̂ becomes −β G; linear
    // momentum conserved; loss ½ μ (1 − r²) g_n² + ½ μ q/(1 + q) (1 − β²) G². Tolerance 1e-12.
    let (mi, mj, ri, rj, q, r, beta) = (8.0, 1.0, 2e-3, 1e-3, 0.4, 0.9, 0.3);
    let n = Vec3::new(0.0, 0.6, 0.8);
    let (mut vi, mut vj) = (Vec3::new(0.2, -0.7, -1.0), Vec3::new(-0.4, 0.3, 0.6));
    let (mut wi, mut wj) = (Vec3::new(100.0, -30.0, 20.0), Vec3::new(-60.0, 90.0, 10.0));
    let contact = |vi: Vec3, vj: Vec3, wi: Vec3, wj: Vec3| {
        let g = vi - vj;
        g - n.scale(g.dot(n)) - (wi.scale(ri) + wj.scale(rj)).cross(n)
    };
    let energy = |vi: Vec3, vj: Vec3, wi: Vec3, wj: Vec3| {
        0.5 * mi * vi.norm2() + 0.5 * mj * vj.norm2() + 0.5 * q * (mi * ri * ri * wi.norm2() + mj * rj * rj * wj.norm2())
    };
    let (g0, gn0, e0, p0) = (contact(vi, vj, wi, wj), (vi - vj).dot(n), energy(vi, vj, wi, wj), vi.scale(mi) + vj.scale(mj));
    collide_disks(&mut vi, &mut vj, &mut wi, &mut wj, n, r, Roughness { beta, q }, &PairBodies::new([mi, mj], [ri, rj])).unwrap();
    let mu = mi * mj / (mi + mj);
    assert!((contact(vi, vj, wi, wj) + g0.scale(beta)).norm() < 1e-12 * g0.norm());
    assert!((vi.scale(mi) + vj.scale(mj) - p0).norm() < 1e-12 * p0.norm());
    let expected = 0.5 * mu * (1.0 - r * r) * gn0 * gn0 + 0.5 * mu * q / (1.0 + q) * (1.0 - beta * beta) * g0.norm2();
    assert!((e0 - energy(vi, vj, wi, wj) - expected).abs() < 1e-12 * e0);
}

#[test]
fn equal_species_give_the_bits_of_one_species() {
    // A list of one species is the config that gives particles, diameter and mass: the same
    // events, bit for bit.
    let one = EngineConfig::elastic_periodic(200, 0.3);
    let two = mixture(one.clone(), vec![species("a", 200, one.diameter, one.mass)]);
    let (mut a, mut b) = (Engine::new(one).unwrap(), Engine::new(two).unwrap());
    a.enable_trace();
    b.enable_trace();
    a.advance(0.2, u64::MAX).unwrap();
    b.advance(0.2, u64::MAX).unwrap();
    assert!(a.trace().len() > 10_000, "{}", a.trace().len());
    assert_eq!(physical(a.trace()), physical(b.trace()));
}

/// The mixtures the twins are compared on.
fn systems() -> Vec<(&'static str, EngineConfig)> {
    let mut rough = bidisperse_gas();
    rough.pair_tangential_restitution = 0.4;
    rough.pair_law = Restitution::Constant { restitution: 0.9 };
    rough.contact_time = 1e-5;
    vec![
        ("bidisperse elastic gas", bidisperse_gas()),
        ("rough inelastic bidisperse gas", rough),
        ("intruder of 3 d in the bed", intruder_bed(3.0, 3.0, 9.0)),
        ("intruder of 10 d in the bed", intruder_bed(4.0, 10.0, 100.0)),
    ]
}

#[test]
fn mixtures_run_the_same_with_the_heap_and_with_all_pairs() {
    // Reference: the twins (heap calendar; O(N²) candidates, which has no large-particle
    // bookkeeping at all). Tolerance: none, bit for bit, for 3 × 10⁴ collisions each.
    const COLLISIONS: usize = 30_000;
    for (name, cfg) in systems() {
        let mut tree = Engine::new(cfg.clone()).unwrap();
        let mut heap = Engine::<ReferenceHeap>::with_calendar(cfg.clone()).unwrap();
        let mut all = Engine::new(EngineConfig { neighbours: Neighbours::AllPairs, ..cfg }).unwrap();
        for e in [&mut tree, &mut all] {
            e.enable_trace();
        }
        heap.enable_trace();
        let mut k = 0u64;
        while tree.trace().len() < COLLISIONS {
            tree.step().unwrap_or_else(|e| panic!("{name}: {e}"));
            heap.step().unwrap_or_else(|e| panic!("{name}: heap: {e}"));
            k += 1;
            if k % 5000 == 0 {
                tree.check().unwrap_or_else(|e| panic!("{name}: {e}"));
            }
        }
        while all.trace().len() < COLLISIONS {
            all.step().unwrap_or_else(|e| panic!("{name}: all pairs: {e}"));
        }
        assert_eq!(physical(tree.trace()), physical(heap.trace()), "{name}: tree vs heap");
        let (a, b) = (physical(tree.trace()), physical(&all.trace()[..COLLISIONS]));
        if let Some(i) = a.iter().zip(&b).position(|(x, y)| x != y) {
            panic!("{name}: grid and all pairs part at collision {i}: {:?} vs {:?}", a[i], b[i]);
        }
    }
}

#[test]
fn a_3d_intruder_runs_the_same_with_all_pairs() {
    // As above, for spheres: a 4 d intruder (reach of several cells) among 200 spheres.
    const COLLISIONS: usize = 20_000;
    let cfg = intruder_bed_3d();
    let mut grid = Engine3d::new_3d(cfg.clone()).unwrap();
    let mut all: Engine3d = Engine3d::with_calendar(EngineConfig { neighbours: Neighbours::AllPairs, ..cfg }).unwrap();
    grid.enable_trace();
    all.enable_trace();
    let mut k = 0u64;
    while grid.trace().len() < COLLISIONS {
        grid.step().unwrap();
        k += 1;
        if k % 5000 == 0 {
            grid.check().unwrap();
        }
    }
    while all.trace().len() < COLLISIONS {
        all.step().unwrap();
    }
    assert_eq!(physical(grid.trace()), physical(&all.trace()[..COLLISIONS]));
}

#[test]
fn an_elastic_mixture_conserves_energy_and_momentum_and_equipartitions() {
    // Reference: elastic collisions conserve the kinetic energy and Σ m v exactly (rounding:
    // 1e-9 relative over the run); an ergodic elastic mixture shares its energy equally among
    // its particles, ⟨½ m v²⟩ the same for both species (equipartition), here to 2 % + 3σ over
    // 400 frames (the start gives every particle the same speed, so the heavy ones start with
    // 2.25 times the energy of the light ones).
    let cfg = bidisperse_gas();
    let masses: Vec<f64> = cfg.species.iter().flat_map(|s| std::iter::repeat(s.mass).take(s.particles)).collect();
    let split = cfg.species[0].particles;
    let mut e = Engine::new(cfg).unwrap();
    let momentum = |e: &Engine| {
        let f = e.frame();
        let px: f64 = f.vx.iter().zip(&masses).map(|(v, m)| v * m).sum();
        let pz: f64 = f.vz.iter().zip(&masses).map(|(v, m)| v * m).sum();
        let scale: f64 = f.vx.iter().zip(&masses).map(|(v, m)| (v * m).abs()).sum();
        (px, pz, scale)
    };
    let energy = |e: &Engine| {
        let f = e.frame();
        let k: Vec<f64> = f.vx.iter().zip(&f.vz).zip(&masses).map(|((x, z), m)| 0.5 * m * (x * x + z * z)).collect();
        (k[..split].iter().sum::<f64>() / split as f64, k[split..].iter().sum::<f64>() / (k.len() - split) as f64, k.iter().sum::<f64>())
    };
    let (px0, pz0, scale) = momentum(&e);
    assert!(px0.abs() < 1e-12 * scale && pz0.abs() < 1e-12 * scale, "the start has zero momentum: {px0} {pz0}");
    let e0 = energy(&e).2;
    e.advance(0.05, u64::MAX).unwrap();
    let (mut light, mut heavy) = (Vec::new(), Vec::new());
    for k in 1..=400 {
        e.advance(0.05 + k as f64 * 0.002, u64::MAX).unwrap();
        let (a, b, total) = energy(&e);
        assert!((total - e0).abs() < 1e-9 * e0, "energy {total} vs {e0}");
        light.push(a);
        heavy.push(b);
    }
    let (px, pz, _) = momentum(&e);
    assert!(px.abs() < 1e-9 * scale && pz.abs() < 1e-9 * scale, "momentum {px} {pz}");
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // Frames 2 ms apart (about 5 collision times) are nearly independent; 20 blocks of 20.
    let err = |v: &[f64]| {
        let blocks: Vec<f64> = v.chunks(20).map(mean).collect();
        let m = mean(&blocks);
        (blocks.iter().map(|b| (b - m).powi(2)).sum::<f64>() / ((blocks.len() * (blocks.len() - 1)) as f64)).sqrt()
    };
    let (a, b) = (mean(&light), mean(&heavy));
    let sigma = (err(&light).powi(2) + err(&heavy).powi(2)).sqrt();
    assert!(
        (a - b).abs() < 0.02 * a + 3.0 * sigma,
        "kinetic energy per particle: light {a:.4e} ± {:.1e}, heavy {b:.4e} ± {:.1e}",
        err(&light),
        err(&heavy)
    );
}

#[test]
fn the_momentum_balance_of_a_mixture_bed_weighs_every_species() {
    // Reference: P_piston − P_lid = Σ_s N_s m_s g / L exactly on average (SPEC §3); the
    // intruder bed of 3 d (mass 9 m) over τ = 10 s: within 3σ + 0.5 %. Energy: P_in = P_diss
    // within 3σ + 2 % (the bed's energy is bounded).
    let mut cfg = intruder_bed(3.0, 3.0, 9.0);
    cfg.warmup_seconds = 1.0;
    cfg.measure_seconds = 10.0;
    let weight: f64 = cfg.species.iter().map(|s| s.particles as f64 * s.mass).sum::<f64>() * cfg.gravity / cfg.width;
    let mut e = Engine::new(cfg).unwrap();
    e.run().unwrap();
    e.check().unwrap();
    let s = e.summary();
    let dp = s["piston_pressure"] - s["lid_pressure"];
    let err = (s["piston_pressure_err"].powi(2) + s["lid_pressure_err"].powi(2)).sqrt();
    assert!((dp - weight).abs() < 3.0 * err + 0.005 * weight, "P_piston − P_lid = {dp} ± {err}, Σ N m g / L = {weight}");
    let (pin, pout) = (s["power_injected"], s["power_dissipated"]);
    let perr = (s["power_injected_err"].powi(2) + s["power_dissipated_err"].powi(2)).sqrt();
    assert!((pin - pout).abs() < 3.0 * perr + 0.02 * pin, "power in {pin} ± out {pout}, err {perr}");
    for name in ["intruder", "bed"] {
        let (z, ez) = (s[&format!("mean_height.{name}")], s[&format!("mean_height.{name}_err")]);
        assert!(z.is_finite() && ez.is_finite() && ez > 0.0, "{name}: {z} ± {ez}");
    }
}

#[test]
fn a_mixture_starts_in_layers_from_the_bottom_up_with_zero_momentum() {
    // The species are placed in the order listed, each in a band of its own: the intruder,
    // listed first, lies below every bed particle at t = 0; Σ m v_x = 0 (1e-12).
    let cfg = intruder_bed(4.0, 10.0, 100.0);
    let masses: Vec<f64> = cfg.species.iter().flat_map(|s| std::iter::repeat(s.mass).take(s.particles)).collect();
    let e = Engine::new(cfg).unwrap();
    e.check().unwrap();
    let f = e.frame();
    let lowest_bed = f.z[1..].iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(f.z[0] < lowest_bed, "intruder at {} m, lowest bed particle at {lowest_bed} m", f.z[0]);
    let p: f64 = f.vx.iter().zip(&masses).map(|(v, m)| v * m).sum();
    let scale: f64 = f.vx.iter().zip(&masses).map(|(v, m)| (v * m).abs()).sum();
    assert!(p.abs() < 1e-12 * scale, "{p}");
    assert_eq!(e.config().boundary, BoundaryZ::PistonLid);
}

#[test]
fn a_large_light_intruder_rises_to_the_top_of_a_vibrated_bed() {
    // The Brazil-nut effect (Rosato et al., PRL 58, 1038 (1987); for light intruders Möbius et
    // al., Nature 414, 270 (2001)): an intruder of 3 diameters and a third of the grains'
    // density (mass 3 m), starting at the bottom of a bed of 300 small disks (n = 6, L = 10 cm,
    // r(v)) on the two-parabola piston (A = 5 mm, f = 20 Hz, Γ = 16 A f² / g = 3.3), rises and
    // stays on top: over 10 s after a 2 s warm-up its mean height lies above the height below
    // which 80 % of the bed is. (At this drive an intruder of the grains' own density, mass 9 m,
    // does not rise: a hot, fluidised bed lets a heavy intruder sink, as Hong, Quinn & Luding,
    // PRL 86, 3423 (2001) predict; docs/model.md.)
    let mut cfg = intruder_bed(6.0, 3.0, 3.0);
    cfg.amplitude = 0.005;
    cfg.height = 6.0 * 0.002 + 0.03 + 3.0 * 0.002;
    cfg.warmup_seconds = 2.0;
    cfg.measure_seconds = 10.0;
    cfg.sample_interval = 1.0 / 160.0;
    cfg.profile_bins = 100;
    let mut e = Engine::new(cfg).unwrap();
    let start = e.frame();
    assert!(start.z[0] < start.z[1..].iter().cloned().fold(f64::INFINITY, f64::min), "the intruder starts at the bottom");
    e.run().unwrap();
    let s = e.summary();
    let (zi, ei) = (s["mean_height.intruder"], s["mean_height.intruder_err"]);
    let p = e.profiles();
    let bins = p.z.len();
    let bed = &p.species_density[bins..2 * bins];
    let total: f64 = bed.iter().sum();
    let mut acc = 0.0;
    let q80 = p.z.iter().zip(bed).find(|(_, d)| {
        acc += **d;
        acc >= 0.8 * total
    });
    let q80 = q80.map(|(z, _)| *z).unwrap();
    assert!(
        zi - 3.0 * ei > q80,
        "intruder at {zi:.4} ± {ei:.4} m, 80 % of the bed below {q80:.4} m (bed mean {:.4} m)",
        s["mean_height.bed"]
    );
}

#[test]
fn a_mixture_continued_from_a_checkpoint_is_the_run_that_never_stopped() {
    // Reference: the uninterrupted run. Tolerance: none; the summary (each species' mean height
    // included) and the final states bit for bit.
    let mut cfg = intruder_bed(3.0, 10.0, 100.0);
    cfg.warmup_seconds = 0.5;
    cfg.measure_seconds = 2.0;
    let mut whole = Engine::new(cfg.clone()).unwrap();
    whole.run().unwrap();
    let mut first = Engine::new(cfg).unwrap();
    first.advance(1.3, u64::MAX).unwrap();
    let bytes = first.save_checkpoint().unwrap();
    let mut rest = Engine::load_checkpoint(&bytes).unwrap();
    rest.run().unwrap();
    let bits = |e: &Engine| e.summary().into_iter().map(|(k, v)| (k, v.to_bits())).collect::<Vec<_>>();
    assert_eq!(bits(&whole), bits(&rest));
    assert!(whole.summary().contains_key("mean_height.intruder"));
    assert_eq!(whole.disks(), rest.disks());
    assert_eq!(whole.profiles().species_density, rest.profiles().species_density);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, ..proptest::prelude::ProptestConfig::default() })]

    /// Random mixtures of two species (size ratio 1 to 8, mass ratio 0.1 to 100, smooth or
    /// rough, in the bed, between walls or in a periodic box): 2 × 10⁴ events, every invariant
    /// (no overlap, containment, calendar, cells) checked every 2000 events, and the same
    /// physical events as the all-pairs twin.
    #[test]
    fn random_mixtures_keep_every_invariant(
        seed in 0u64..1000,
        ratio in 1.0f64..8.0,
        mass_ratio in 0.1f64..100.0,
        large in 1usize..4,
        small in 20usize..120,
        kind in 0usize..3,
        rough in proptest::bool::ANY,
    ) {
        let base = match kind {
            0 => EngineConfig::paper_bed(2.0),
            1 => EngineConfig { boundary: BoundaryZ::Walls, amplitude: 0.0, initial_speed: 1.0, ..EngineConfig::paper_bed(2.0) },
            _ => EngineConfig::elastic_periodic(100, 0.2),
        };
        let d = 0.002;
        let mut cfg = mixture(
            EngineConfig { seed, width: 0.06_f64.max(3.5 * ratio * d), height: base.height.max(4.0 * ratio * d), ..base },
            vec![species("large", large, ratio * d, mass_ratio * 3e-5), species("small", small, d, 3e-5)],
        );
        if rough {
            cfg.pair_tangential_restitution = 0.3;
            cfg.pair_law = Restitution::Constant { restitution: 0.9 };
        }
        let mut e = Engine::new(cfg.clone()).unwrap();
        let mut all = Engine::new(EngineConfig { neighbours: Neighbours::AllPairs, ..cfg }).unwrap();
        e.enable_trace();
        all.enable_trace();
        for k in 0..20_000u64 {
            e.step().unwrap();
            if k % 2000 == 0 {
                e.check().unwrap();
            }
        }
        e.check().unwrap();
        let n = e.trace().len();
        while all.trace().len() < n {
            all.step().unwrap();
        }
        proptest::prop_assert_eq!(physical(e.trace()), physical(&all.trace()[..n]));
    }
}

#[test]
fn the_fields_of_an_elastic_mixture_weigh_each_particle_by_its_mass() {
    // Reference: in an elastic mixture at rest on average (zero total momentum), each cell's
    // barycentric velocity averages to 0, so its temperature, (1/n) Σ m (v − u)² / 2 summed over
    // the components, averaged over the cells by their particle counts is the summary's
    // temperature (the kinetic energy per particle); tolerance 1 % (the time-averaged u² of a
    // cell of about 20 particle-samples per sample is far smaller). Densities sum to N (1e-12).
    let mut cfg = bidisperse_gas();
    cfg.fields = vec![4, 4];
    // The measurement is long against the box's slowest shear modes, which carry each cell's
    // mean velocity: they live about L²/(4π² ν) ≈ 0.1 s (L = 6 cm, ν ≈ λ v ≈ 10⁻³ m²/s) with
    // amplitude about v_th √(2/N) ≈ 0.06 m/s, so over 2 s a cell's mean is about 0.02 m/s
    // (seeds 1 to 6: the largest of the 32 components 0.015 to 0.031), below the bound of 0.05.
    // Over 0.2 s it is 0.06 to 0.09, and the bound held by chance.
    cfg.measure_seconds = 2.0;
    let mut e = Engine::new(cfg.clone()).unwrap();
    e.run().unwrap();
    let t = e.field_table().unwrap();
    let (density, temperature) = (t.column("density").unwrap(), t.column("temperature").unwrap());
    let volume = cfg.width / 4.0 * cfg.height / 4.0;
    let n: f64 = density.iter().map(|d| d * volume).sum();
    assert!((n - 300.0).abs() < 1e-12 * 300.0, "{n}");
    let mean_t: f64 = density.iter().zip(temperature).map(|(d, t)| d * volume * t).sum::<f64>() / n;
    let summary_t = e.summary()["temperature"];
    assert!((mean_t - summary_t).abs() < 0.01 * summary_t, "fields {mean_t:.5e} vs summary {summary_t:.5e}");
    for axis in ["vx", "vz"] {
        let u = t.column(axis).unwrap();
        assert!(u.iter().all(|v| v.abs() < 0.05), "barycentric velocities {axis} {u:?}");
    }
}
