//! Collision laws (SPEC §2) as properties: `collide_disks`, `collide_wall` and the
//! McNamara–Falcon restitution law r(v) (PRE 71, 031302 (2005), Eq. (1)).
//!
//! Every check is a conservation law or a closed-form identity of SPEC §2, evaluated on random
//! pre-collision states. The tolerance is rounding only: each identity is a handful of f64
//! operations on numbers of the size of the velocity scale `s` (the largest of |v| and
//! (d/2)|ω| involved), so its error is a few ulps of `s` (or of `s²` for energies); 1e-12 of
//! that scale leaves three to four orders of magnitude of head-room above rounding while any
//! wrong coefficient (a factor ½, a sign, q instead of q/(1+q)) shows up at order one.

use proptest::prelude::*;
use vibrobox_core::collision::{collide_disks, collide_wall, PairBodies, Roughness};
use vibrobox_core::vec2::Vec2;
use vibrobox_core::Restitution;

/// d/2 of the paper's disks [m].
const RADIUS: f64 = 1e-3;
/// Inertia factor of a uniform disk: I = q m (d/2)².
const Q: f64 = 0.5;
/// Relative rounding tolerance, see the module doc.
const TOL: f64 = 1e-12;

fn unit(angle: f64) -> Vec2 {
    Vec2::new(angle.cos(), angle.sin())
}

/// Kinetic energy per unit mass, translation plus rotation (I/m = q (d/2)²).
fn energy(v: Vec2, omega: f64) -> f64 {
    0.5 * v.norm2() + 0.5 * Q * RADIUS * RADIUS * omega * omega
}

/// Angular momentum per unit mass about the origin of a disk at `pos`, spin included.
fn angular_momentum(pos: Vec2, v: Vec2, omega: f64) -> f64 {
    pos.x * v.z - pos.z * v.x + Q * RADIUS * RADIUS * omega
}

/// Contact tangential velocity G = g·t̂ − (d/2)(ω_i + ω_j) (SPEC §2).
fn contact_tangential(vi: Vec2, vj: Vec2, wi: f64, wj: f64, n: Vec2) -> f64 {
    (vi - vj).dot(n.perp()) - RADIUS * (wi + wj)
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= TOL * scale
}

/// A pair state: velocities up to 5 m/s, spins up to 5 m/s at the rim, any normal direction.
/// `approaching` orients the normal so that g_n < 0 (or ≥ 0), which keeps every case useful.
fn pair_state(approaching: bool) -> impl Strategy<Value = (Vec2, Vec2, f64, f64, Vec2)> {
    ((-5.0..5.0f64, -5.0..5.0f64), (-5.0..5.0f64, -5.0..5.0f64), -5.0e3..5.0e3f64, -5.0e3..5.0e3f64, 0.0..std::f64::consts::TAU).prop_map(
        move |((a, b), (c, d), wi, wj, ang)| {
            let (vi, vj) = (Vec2::new(a, b), Vec2::new(c, d));
            let n = unit(ang);
            let n = if ((vi - vj).dot(n) < 0.0) == approaching { n } else { -n };
            (vi, vj, wi, wj, n)
        },
    )
}

/// Applies `collide_disks` to a copy of the state; None when the pair was not approaching.
#[allow(clippy::type_complexity)]
fn collide_pair(
    (vi, vj, wi, wj, n): (Vec2, Vec2, f64, f64, Vec2),
    r: f64,
    beta: f64,
) -> Option<(Vec2, Vec2, f64, f64, vibrobox_core::collision::Impact)> {
    let (mut a, mut b, mut x, mut y) = (vi, vj, wi, wj);
    let imp = collide_disks(&mut a, &mut b, &mut x, &mut y, n, r, Roughness { beta, q: Q }, &PairBodies::equal(RADIUS))?;
    Some((a, b, x, y, imp))
}

fn scale_of(vi: Vec2, vj: Vec2, wi: f64, wj: f64) -> f64 {
    vi.norm().max(vj.norm()).max(RADIUS * wi.abs()).max(RADIUS * wj.abs()).max(1e-300)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Linear momentum of the pair is conserved (equal masses: v_i + v_j unchanged), for any r
    /// and r_t; the normal impulse is ½(1 + r)|g_n| per unit mass (SPEC §2).
    #[test]
    fn pair_conserves_momentum(state in pair_state(true), r in 0.01..=1.0f64, beta in -1.0..=1.0f64) {
        let (vi, vj, wi, wj, n) = state;
        prop_assume!((vi - vj).dot(n) < 0.0);
        let (a, b, _, _, imp) = collide_pair(state, r, beta).expect("approaching pair collides");
        let s = scale_of(vi, vj, wi, wj);
        let before = vi + vj;
        let after = a + b;
        prop_assert!(close(before.x, after.x, s) && close(before.z, after.z, s), "{before:?} → {after:?}");
        let gn = (vi - vj).dot(n);
        prop_assert!(close(imp.normal_impulse_per_mass, 0.5 * (1.0 + r) * -gn, s));
        // The impulse on i is along +n̂ (it pushes i away from j).
        prop_assert!((a - vi).dot(n) > 0.0);
    }

    /// Angular momentum about any fixed point (orbital of the two centres at contact plus the
    /// spins) is conserved: the contact impulse acts at the contact point, on both disks.
    #[test]
    fn pair_conserves_angular_momentum(state in pair_state(true), r in 0.01..=1.0f64, beta in -1.0..=1.0f64,
                                       cx in -0.1..0.1f64, cz in -0.1..0.1f64) {
        let (vi, vj, wi, wj, n) = state;
        prop_assume!((vi - vj).dot(n) < 0.0);
        let (a, b, x, y, _) = collide_pair(state, r, beta).unwrap();
        let c = Vec2::new(cx, cz);
        let (pi, pj) = (c + RADIUS * n, c - RADIUS * n);
        let l0 = angular_momentum(pi, vi, wi) + angular_momentum(pj, vj, wj);
        let l1 = angular_momentum(pi, a, x) + angular_momentum(pj, b, y);
        // Terms are |pos| × |v| ≈ 0.1 m × s: scale the tolerance by that.
        let s = scale_of(vi, vj, wi, wj) * 0.2;
        prop_assert!(close(l0, l1, s), "{l0} → {l1}");
    }

    /// Elastic collisions (r = 1) with β = −1 (smooth) or β = +1 (perfectly rough) conserve the
    /// kinetic energy, rotation included (E = ½ m v² + ½ I ω², I = q m (d/2)², q = ½).
    #[test]
    fn pair_elastic_conserves_energy(state in pair_state(true), rough in any::<bool>()) {
        let (vi, vj, wi, wj, n) = state;
        prop_assume!((vi - vj).dot(n) < 0.0);
        let beta = if rough { 1.0 } else { -1.0 };
        let (a, b, x, y, imp) = collide_pair(state, 1.0, beta).unwrap();
        let s = scale_of(vi, vj, wi, wj);
        let e0 = energy(vi, wi) + energy(vj, wj);
        let e1 = energy(a, x) + energy(b, y);
        prop_assert!(close(e0, e1, s * s), "{e0} → {e1}");
        prop_assert!(imp.energy_lost_per_mass.abs() <= TOL * s * s);
        if !rough {
            prop_assert_eq!((x, y), (wi, wj));
        }
    }

    /// Energy lost per unit mass = ¼(1 − r²) g_n² + ¼ (q/(1+q))(1 − β²) G² (SPEC §2), and the
    /// `Impact` reports exactly the kinetic energy that went missing.
    #[test]
    fn pair_energy_loss_matches_formula(state in pair_state(true), r in 0.01..=1.0f64, beta in -1.0..=1.0f64) {
        let (vi, vj, wi, wj, n) = state;
        prop_assume!((vi - vj).dot(n) < 0.0);
        let (a, b, x, y, imp) = collide_pair(state, r, beta).unwrap();
        let s = scale_of(vi, vj, wi, wj);
        let gn = (vi - vj).dot(n);
        let big_g = contact_tangential(vi, vj, wi, wj, n);
        let formula = 0.25 * (1.0 - r * r) * gn * gn + 0.25 * (Q / (1.0 + Q)) * (1.0 - beta * beta) * big_g * big_g;
        let actual = energy(vi, wi) + energy(vj, wj) - energy(a, x) - energy(b, y);
        prop_assert!(close(actual, formula, s * s), "actual {actual}, formula {formula}");
        prop_assert!(close(imp.energy_lost_per_mass, actual, s * s), "reported {}, actual {actual}", imp.energy_lost_per_mass);
        prop_assert!(actual >= -TOL * s * s, "a collision created energy");
    }

    /// After the collision the normal relative velocity is −r g_n and the contact tangential
    /// velocity is −β G (the defining property of r and r_t, SPEC §2).
    #[test]
    fn pair_restitution_of_normal_and_contact_velocity(state in pair_state(true), r in 0.01..=1.0f64, beta in -1.0..=1.0f64) {
        let (vi, vj, wi, wj, n) = state;
        prop_assume!((vi - vj).dot(n) < 0.0);
        let (a, b, x, y, _) = collide_pair(state, r, beta).unwrap();
        let s = scale_of(vi, vj, wi, wj);
        let gn0 = (vi - vj).dot(n);
        let gn1 = (a - b).dot(n);
        prop_assert!(close(gn1, -r * gn0, s), "g_n {gn0} → {gn1}");
        let g0 = contact_tangential(vi, vj, wi, wj, n);
        let g1 = contact_tangential(a, b, x, y, n);
        prop_assert!(close(g1, -beta * g0, s), "G {g0} → {g1} (β = {beta})");
        // Spins change equally (the tangential impulse has the same torque arm on both).
        prop_assert!(close(x - wi, y - wj, s / RADIUS));
    }

    /// A pair at contact that is not approaching (g_n ≥ 0) is not a collision: None, nothing
    /// changes.
    #[test]
    fn pair_separating_is_untouched(state in pair_state(false), r in 0.01..=1.0f64, beta in -1.0..=1.0f64) {
        let (vi, vj, wi, wj, n) = state;
        prop_assume!((vi - vj).dot(n) >= 0.0);
        let (mut a, mut b, mut x, mut y) = (vi, vj, wi, wj);
        let imp = collide_disks(&mut a, &mut b, &mut x, &mut y, n, r, Roughness { beta, q: Q }, &PairBodies::equal(RADIUS));
        prop_assert!(imp.is_none());
        prop_assert_eq!((a, b, x, y), (vi, vj, wi, wj));
    }
}

/// A wall state: disk velocity, spin, wall normal (any direction) and wall speed along it,
/// the normal oriented so that the disk approaches the wall in its frame (or does not).
fn wall_state(approaching: bool) -> impl Strategy<Value = (Vec2, f64, Vec2, f64)> {
    ((-5.0..5.0f64, -5.0..5.0f64), -5.0e3..5.0e3f64, 0.0..std::f64::consts::TAU, -5.0..5.0f64).prop_map(move |((a, b), w, ang, uw)| {
        let v = Vec2::new(a, b);
        let n = unit(ang);
        // Flipping n̂ flips the wall's velocity with it; keep the wall velocity uw n̂ fixed.
        if (v.dot(n) - uw < 0.0) == approaching {
            (v, w, n, uw)
        } else {
            (v, w, -n, -uw)
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Disk against an infinitely massive wall moving at `u_w` along its normal n̂, in the
    /// wall's frame u = v − u_w n̂ (SPEC §2): u_n' = −r u_n, G' = −β G with G = u·t̂ − (d/2) ω;
    /// the momentum given to the disk is (1 + r)|u_n| per unit mass; the energy lost in the
    /// wall frame is ½(1 − r²) u_n² + ½ (q/(1+q))(1 − β²) G² (the pair formula with the reduced
    /// mass m instead of m/2), and equals the reported loss. In the lab frame the energy changes
    /// by the wall's work u_w × impulse minus that loss (the engine's energy balance, SPEC §3).
    #[test]
    fn wall_laws_in_the_wall_frame(state in wall_state(true), r in 0.01..=1.0f64, beta in -1.0..=1.0f64) {
        let (v, w, n, uw) = state;
        let un = v.dot(n) - uw;
        prop_assume!(un < 0.0);
        let (mut v1, mut w1) = (v, w);
        let imp = collide_wall(&mut v1, &mut w1, n, uw, r, Roughness { beta, q: Q }, RADIUS).expect("approaching disk collides");
        let s = v.norm().max(uw.abs()).max(RADIUS * w.abs());
        let t = n.perp();
        let (u0, u1) = (v - uw * n, v1 - uw * n);
        prop_assert!(close(u1.dot(n), -r * un, s), "u_n {un} → {}", u1.dot(n));
        let g0 = u0.dot(t) - RADIUS * w;
        let g1 = u1.dot(t) - RADIUS * w1;
        prop_assert!(close(g1, -beta * g0, s), "G {g0} → {g1}");
        prop_assert!(close(imp.normal_impulse_per_mass, (1.0 + r) * -un, s));
        let formula = 0.5 * (1.0 - r * r) * un * un + 0.5 * (Q / (1.0 + Q)) * (1.0 - beta * beta) * g0 * g0;
        let lost_wall_frame = energy(u0, w) - energy(u1, w1);
        prop_assert!(close(lost_wall_frame, formula, s * s), "lost {lost_wall_frame}, formula {formula}");
        prop_assert!(close(imp.energy_lost_per_mass, lost_wall_frame, s * s));
        let lab_change = energy(v1, w1) - energy(v, w);
        prop_assert!(close(lab_change, uw * imp.normal_impulse_per_mass - imp.energy_lost_per_mass, s * s),
                     "lab ΔE {lab_change}");
        // The tangential impulse on the disk is balanced by the wall's torque arm: the angular
        // momentum about the contact point is conserved.
        let l0 = angular_momentum(RADIUS * n, v, w);
        let l1 = angular_momentum(RADIUS * n, v1, w1);
        prop_assert!(close(l0, l1, s * RADIUS));
    }

    /// Elastic wall collisions conserve the energy in the wall frame for smooth and perfectly
    /// rough disks; for smooth ones the tangential velocity and the spin are untouched.
    #[test]
    fn wall_elastic_conserves_energy_in_wall_frame(state in wall_state(true), rough in any::<bool>()) {
        let (v, w, n, uw) = state;
        prop_assume!(v.dot(n) - uw < 0.0);
        let beta = if rough { 1.0 } else { -1.0 };
        let (mut v1, mut w1) = (v, w);
        collide_wall(&mut v1, &mut w1, n, uw, 1.0, Roughness { beta, q: Q }, RADIUS).unwrap();
        let s = v.norm().max(uw.abs()).max(RADIUS * w.abs());
        prop_assert!(close(energy(v - uw * n, w), energy(v1 - uw * n, w1), s * s));
        if !rough {
            prop_assert_eq!(w1, w);
            prop_assert!(close(v1.dot(n.perp()), v.dot(n.perp()), s));
        }
    }

    /// A disk not approaching the wall in the wall's frame (u_n ≥ 0) is untouched, even if it
    /// moves towards the wall in the lab frame (a piston receding faster than the disk falls).
    #[test]
    fn wall_not_approaching_is_untouched(state in wall_state(false), r in 0.01..=1.0f64, beta in -1.0..=1.0f64) {
        let (v, w, n, uw) = state;
        prop_assume!(v.dot(n) - uw >= 0.0);
        let (mut v1, mut w1) = (v, w);
        let imp = collide_wall(&mut v1, &mut w1, n, uw, r, Roughness { beta, q: Q }, RADIUS);
        prop_assert!(imp.is_none());
        prop_assert_eq!((v1, w1), (v, w));
    }
}

/// A textbook case (rapier's `issue_974_restitution` in spirit): a disk dropped on a fixed
/// floor with r = 0.7 rebounds at 0.7 of its impact speed, i.e. to r² = 0.49 of its height.
#[test]
fn floor_rebound_height_is_r_squared() {
    let (h, g, r): (f64, f64, f64) = (0.1, 9.8, 0.7);
    let mut v = Vec2::new(0.0, -(2.0 * g * h).sqrt());
    let mut w = 0.0;
    collide_wall(&mut v, &mut w, Vec2::new(0.0, 1.0), 0.0, r, Roughness::SMOOTH, RADIUS).unwrap();
    let rebound = v.z * v.z / (2.0 * g);
    assert!((rebound / h - r * r).abs() < 1e-14, "{rebound}");
}

// ----- restitution law r(v), paper Eq. (1) --------------------------------------------------

const R0: f64 = 0.95;
const V0: f64 = 0.3;

/// r(1 m/s) = r0 (1/v0)^(−1/4) = 0.70302… (SPEC §2 quotes ≈ 0.703). Tolerance: 5e-4 for the
/// quoted three digits; 1e-15 for the closed form (one `powf`).
#[test]
fn paper_law_at_one_metre_per_second() {
    let r = Restitution::PAPER.coefficient(1.0);
    assert!((r - 0.703).abs() < 5e-4, "r(1 m/s) = {r}");
    assert!((r - R0 * (1.0 / V0).powf(-0.25)).abs() < 1e-15);
    assert_eq!(Restitution::PAPER, Restitution::McNamaraFalcon { r0: R0, v0: V0 });
}

/// Continuity at v0: both branches give r0 there. A relative step ε away from v0 moves r by
/// |r'(v0)| v0 ε: 0.2 (1 − r0) ε below, r0 ε / 4 ≈ 0.24 ε above; 0.3 ε (+ rounding) bounds both,
/// while a jump between the branches would be of order 1 − r0 = 0.05.
#[test]
fn paper_law_is_continuous_at_v0() {
    let law = Restitution::PAPER;
    assert_eq!(law.coefficient(V0), R0);
    for eps in [1e-6, 1e-9, 1e-12, 1e-15] {
        let below = law.coefficient(V0 * (1.0 - eps));
        let above = law.coefficient(V0 * (1.0 + eps));
        let tol = 0.3 * eps + 1e-15;
        assert!((below - R0).abs() < tol && (above - R0).abs() < tol, "ε = {eps}: {below} {above}");
        assert!(below >= R0 && above <= R0, "not decreasing across v0: {below} {above}");
    }
}

/// The two branches have the paper's exponents: (1 − r) ∝ v^(1/5) below v0 and r ∝ v^(−1/4)
/// above, so halving v below v0 divides 1 − r by 2^(1/5), and 16-folding v above v0 halves r.
/// Tolerance 1e-13: a few `powf` roundings.
#[test]
fn paper_law_branch_exponents() {
    let law = Restitution::PAPER;
    for v in [1e-4, 1e-3, 0.01, 0.1, 0.25] {
        let ratio = (1.0 - law.coefficient(v)) / (1.0 - law.coefficient(0.5 * v));
        assert!((ratio - 2f64.powf(0.2)).abs() < 1e-13, "v = {v}: {ratio}");
    }
    for v in [0.31, 1.0, 3.0, 10.0] {
        let ratio = law.coefficient(16.0 * v) / law.coefficient(v);
        assert!((ratio - 0.5).abs() < 1e-13, "v = {v}: {ratio}");
    }
    assert_eq!(law.coefficient(0.0), 1.0, "a contact at zero speed is elastic");
}

proptest! {
    /// r(v) is non-increasing in v over the paper's range 1e-3..10 m/s and beyond, and stays in
    /// (0, 1]: faster impacts lose a larger fraction of their energy (exact comparison: both
    /// branches are compositions of monotone correctly-rounded operations).
    #[test]
    fn paper_law_is_monotone_decreasing(a in 0.0..20.0f64, b in 0.0..20.0f64, r0 in 0.5..=1.0f64, v0 in 0.01..1.0f64) {
        let law = Restitution::McNamaraFalcon { r0, v0 };
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let (rl, rh) = (law.coefficient(lo), law.coefficient(hi));
        prop_assert!(rl >= rh, "r({lo}) = {rl} < r({hi}) = {rh}");
        prop_assert!(rh > 0.0 && rl <= 1.0);
    }

    /// A constant law ignores the impact speed.
    #[test]
    fn constant_law_is_constant(r in 0.01..=1.0f64, v in 0.0..100.0f64) {
        prop_assert_eq!(Restitution::Constant { restitution: r }.coefficient(v), r);
    }
}
