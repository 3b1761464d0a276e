//! Time-of-impact predictors against brute force (SPEC §5: exact event times, stable roots,
//! "a pair or wall that is at contact and separating is not a new collision; a tiny overlap
//! left by rounding that is approaching collides at once; piston roots are searched segment by
//! segment").
//!
//! The brute force knows nothing about quadratics: it samples the gap (squared distance minus
//! d², height above the piston surface, distance to a cell face, …) on a dense uniform grid of
//! the horizon, takes the first sample at which the gap is ≤ 0 after being > 0, and bisects
//! that interval to the last bit. Between two samples a gap with curvature |g''| ≤ c can dip
//! below the chord by at most c h²/8 (h the sample step), so a case whose smallest positive
//! sample is within that of zero is a grazing contact the grid cannot decide; such cases are
//! discarded (they are rare: a band of relative width ~1e-8).
//!
//! Tolerance on times: 1e-9 of the horizon plus the root's condition number times the rounding
//! of the gap, 1e-11 × (gap scale) / |gap slope at the root|. A wrong root (the other root of
//! the quadratic, a root of the wrong segment, a contact missed) is off by a finite fraction of
//! the horizon, i.e. by 10⁶ times or more this tolerance.

use proptest::prelude::*;
use vibrobox_core::piston::Piston;
use vibrobox_core::toi::{
    first_contact, toi_disk_cell_x, toi_disk_cell_z, toi_disk_disk, toi_disk_floor, toi_disk_lid, toi_disk_piston, Flight, PistonContact,
    PistonQuery,
};
use vibrobox_core::vec2::Vec2;
use vibrobox_core::{Vec3, Vector};

const RADIUS: f64 = 1e-3;
const SIGMA: f64 = 2e-3;
const G: f64 = 9.8;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Brute {
    /// First closing contact at this τ.
    Contact(f64),
    /// No contact within the horizon.
    NoneWithin,
    /// A grazing contact the grid cannot resolve.
    Ambiguous,
}

/// First τ in [0, horizon] at which `gap` reaches zero while closing (see the module doc).
/// A gap that starts at ≤ 0 and is still ≤ 0 at the next sample is a contact at τ = 0; one that
/// starts at ≤ 0 and is positive at the next sample is opening, and the search goes on.
/// `curvature` bounds |gap''|.
fn brute(gap: impl Fn(f64) -> f64, horizon: f64, samples: usize, curvature: f64) -> Brute {
    let h = horizon / samples as f64;
    let dip = curvature * h * h / 8.0;
    let g0 = gap(0.0);
    let mut prev = g0;
    let mut start = 1;
    if g0 <= 0.0 {
        if gap(h) <= 0.0 {
            return Brute::Contact(0.0);
        }
        prev = gap(h);
        start = 2;
    }
    let scale = g0.abs().max(gap(horizon).abs()).max(1e-300);
    let mut smallest = f64::INFINITY;
    for k in start..=samples {
        let tau = k as f64 * h;
        let g = gap(tau);
        if g <= 0.0 && prev > 0.0 {
            let (mut lo, mut hi) = ((k - 1) as f64 * h, tau);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if gap(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return Brute::Contact(hi);
        }
        if g > 0.0 {
            smallest = smallest.min(g);
        }
        prev = g;
    }
    if smallest <= dip + 1e-14 * scale {
        Brute::Ambiguous
    } else {
        Brute::NoneWithin
    }
}

/// Allowed difference between a predicted and a brute-force contact time (module doc).
fn time_tolerance(gap: impl Fn(f64) -> f64, tau: f64, horizon: f64, samples: usize) -> f64 {
    let h = horizon / samples as f64;
    let scale = gap(0.0).abs().max(gap(tau + h).abs()).max(gap(horizon).abs());
    let slope = ((gap(tau + 1e-3 * h) - gap((tau - 1e-3 * h).max(0.0))) / (2e-3 * h)).abs();
    1e-9 * horizon + 1e-11 * scale / slope.max(1e-300)
}

/// Checks a predicted τ (None = no contact) against the brute force. Returns false when the
/// case was ambiguous (grazing) and was not checked.
fn agree(predicted: Option<f64>, gap: impl Fn(f64) -> f64 + Copy, horizon: f64, samples: usize, curvature: f64) -> Result<bool, String> {
    match brute(gap, horizon, samples, curvature) {
        Brute::Ambiguous => Ok(false),
        Brute::NoneWithin => match predicted {
            Some(p) if p <= horizon * (1.0 - 1e-9) => Err(format!("predicted contact at {p:e}, brute force finds none before {horizon:e}")),
            _ => Ok(true),
        },
        Brute::Contact(b) => match predicted {
            None => Err(format!("brute force contact at {b:e}, predictor says never")),
            Some(p) => {
                let tol = time_tolerance(gap, b, horizon, samples);
                if (p - b).abs() <= tol {
                    Ok(true)
                } else {
                    Err(format!("predicted {p:e}, brute force {b:e} (tolerance {tol:e})"))
                }
            }
        },
    }
}

// ----- first_contact -----------------------------------------------------------------------

/// Every sign combination of (c0, c1, c2), with roots chosen exactly representable so the
/// expected answer is exact (tolerance 1e-15, a couple of roundings in the root formula):
/// the first τ ≥ 0 at which c0 + c1 τ + c2 τ² reaches zero while closing, 0 for an overlap that
/// is closing, None when the gap never closes.
#[test]
fn first_contact_sign_cases() {
    let cases: &[(f64, f64, f64, Option<f64>)] = &[
        // c0 > 0: apart.
        (1.0, -3.0, 2.0, Some(0.5)),   // roots 0.5 and 1: the first
        (1.0, 3.0, 2.0, None),         // both roots negative
        (1.0, -1.0, 2.0, None),        // no real root: passes by
        (1.0, 0.0, 2.0, None),         // opening, vertex at 0
        (1.0, -2.0, 0.0, Some(0.5)),   // linear closing
        (1.0, 2.0, 0.0, None),         // linear opening
        (1.0, 0.0, 0.0, None),         // at rest
        (1.0, 0.0, -4.0, Some(0.5)),   // accelerating towards contact from rest
        (3.0, 1.0, -4.0, Some(1.0)),   // opening now, turns back: roots −0.75 and 1
        (3.0, -1.0, -4.0, Some(0.75)), // closing and accelerating: roots −1 and 0.75
        // c0 = 0: at contact.
        (0.0, -1.0, 1.0, Some(0.0)), // closing: collide now
        (0.0, -1.0, 0.0, Some(0.0)),
        (0.0, -1.0, -1.0, Some(0.0)),
        (0.0, 1.0, 1.0, None), // separating for good
        (0.0, 1.0, 0.0, None),
        (0.0, 1.0, -2.0, Some(0.5)), // separating, falls back (a bounce): τ = −c1/c2
        (0.0, 0.0, -1.0, Some(0.0)), // resting and pushed in
        (0.0, 0.0, 1.0, None),       // resting and pulled away
        (0.0, 0.0, 0.0, None),       // resting, no force: not a collision
        // c0 < 0: a rounding overlap.
        (-1e-18, -1.0, 1.0, Some(0.0)), // closing: collide now
        (-1e-18, -1.0, 0.0, Some(0.0)),
        (-1e-18, -1.0, -1.0, Some(0.0)),
        (-1e-18, 0.0, -1.0, Some(0.0)),
        (-1e-18, 1.0, 1.0, None), // opening for good
        (-1e-18, 1.0, 0.0, None),
        (-1e-18, 0.0, 1.0, None),
        (-1e-18, 0.0, 0.0, None),
        (-2.0, 3.0, -1.0, Some(2.0)), // opens, turns back: closing crossing is the larger root
        (-1.0, 2.0, -2.0, Some(0.5)), // opens but never reaches 0: contact at the vertex
    ];
    for &(c0, c1, c2, want) in cases {
        let got = first_contact(c0, c1, c2);
        match (got, want) {
            (None, None) => {}
            (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-15 * b.max(1.0), "({c0}, {c1}, {c2}): {a} ≠ {b}"),
            _ => panic!("({c0}, {c1}, {c2}): got {got:?}, want {want:?}"),
        }
    }
}

/// The small root of a quadratic with a large linear term is computed without cancellation:
/// g = 1e-12 − τ + τ² has its first root at 1e-12 (1 + 1e-12 + …); the textbook formula
/// (1 − √(1 − 4e-12))/2 loses ~4 digits. Tolerance 1e-14 relative.
#[test]
fn first_contact_small_root_is_accurate() {
    for c0 in [1e-12, 1e-15, 1e-9] {
        let t = first_contact(c0, -1.0, 1.0).unwrap();
        let exact = c0 * (1.0 + c0 + 2.0 * c0 * c0);
        assert!(((t - exact) / exact).abs() < 1e-14, "c0 = {c0}: {t:e} vs {exact:e}");
        // Same with deceleration (c2 < 0): root c0 (1 − c0 + …).
        let t = first_contact(c0, -1.0, -1.0).unwrap();
        let exact = c0 * (1.0 - c0 + 2.0 * c0 * c0);
        assert!(((t - exact) / exact).abs() < 1e-14, "c0 = {c0}: {t:e} vs {exact:e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Random coefficients with c0 > 0 (apart), against the brute force on [0, 10].
    #[test]
    fn first_contact_matches_brute_force(c0 in 1e-3..1.0f64, c1 in -2.0..2.0f64, c2 in -1.0..1.0f64) {
        let gap = move |t: f64| c0 + c1 * t + c2 * t * t;
        let ok = agree(first_contact(c0, c1, c2), gap, 10.0, 20_000, 2.0 * c2.abs()).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
    }

    /// Random coefficients with c0 < 0 (an overlap) and c1 > 0, c2 < 0 (opening, turning back):
    /// the contact is the closing crossing, or the vertex when the gap never becomes positive.
    #[test]
    fn first_contact_overlap_that_turns_back(c0 in -1.0..-1e-3f64, c1 in 1e-3..2.0f64, c2 in -1.0..-1e-3f64) {
        let t = first_contact(c0, c1, c2).expect("turns back");
        let vertex = -c1 / (2.0 * c2);
        let disc = c1 * c1 - 4.0 * c0 * c2;
        if disc < 0.0 {
            prop_assert!((t - vertex).abs() <= 1e-12 * vertex.max(1.0));
        } else {
            let larger = (-c1 - disc.sqrt()) / (2.0 * c2);
            prop_assert!((t - larger).abs() <= 1e-10 * larger.max(1.0), "{t} vs {larger}");
            prop_assert!(t >= vertex * (1.0 - 1e-12));
        }
    }
}

// ----- disk–disk ----------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Two disks apart (centre distance in (d, 6d)) on straight relative lines (gravity cancels):
    /// the brute force samples |Δr + Δv τ|² − d² over twice the time to cross the distance.
    #[test]
    fn disk_disk_matches_brute_force(dist in 1.0001..6.0f64, ang in 0.0..std::f64::consts::TAU,
                                     vx in -1.0..1.0f64, vz in -1.0..1.0f64) {
        let dr = dist * SIGMA * Vec2::new(ang.cos(), ang.sin());
        let dv = Vec2::new(vx, vz);
        prop_assume!(dv.norm() > 1e-3);
        let horizon = 2.0 * dr.norm() / dv.norm();
        // Positions of both disks under gravity, each on its own parabola.
        let (pi, vi, pj, vj) = (dr, dv, Vec2::ZERO, Vec2::ZERO);
        let gap = move |t: f64| {
            let a = Vec2::new(pi.x + vi.x * t, pi.z + vi.z * t - 0.5 * G * t * t);
            let b = Vec2::new(pj.x + vj.x * t, pj.z + vj.z * t - 0.5 * G * t * t);
            (a - b).norm2() - SIGMA * SIGMA
        };
        let ok = agree(toi_disk_disk(dr, dv, SIGMA), gap, horizon, 20_000, 2.0 * dv.norm2()).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
    }

    /// The predictor computes every candidate's time without branching on its geometry; it must
    /// give the bits of the textbook branches (b ≥ 0: never; c0 ≤ 0: now; Δ < 0: never; else
    /// the smaller root by the cancellation-free quotient), here written out as the reference,
    /// over separations from overlapping by rounding to six diameters, in 2D and 3D.
    #[test]
    fn disk_disk_without_branches_gives_the_bits_of_the_branches(
        dist in prop_oneof![0.999..1.001f64, 1.0..6.0f64], ang in 0.0..std::f64::consts::TAU, tilt in -1.5..1.5f64,
        vx in -1.0..1.0f64, vy in -1.0..1.0f64, vz in -1.0..1.0f64) {
        fn branches(b: f64, norm2: f64, dv2: f64) -> Option<f64> {
            if b >= 0.0 {
                return None;
            }
            let c0 = norm2 - SIGMA * SIGMA;
            if c0 <= 0.0 {
                return Some(0.0);
            }
            let disc = b * b - dv2 * c0;
            if disc < 0.0 {
                return None;
            }
            Some(c0 / (-b + disc.sqrt()))
        }
        let bits = |t: Option<f64>| t.map(f64::to_bits);
        let (dr, dv) = (dist * SIGMA * Vec2::new(ang.cos(), ang.sin()), Vec2::new(vx, vz));
        prop_assert_eq!(bits(toi_disk_disk(dr, dv, SIGMA)), bits(branches(dr.dot(dv), dr.norm2(), dv.norm2())));
        let dr3 = Vec3::new(ang.cos() * tilt.cos(), ang.sin() * tilt.cos(), tilt.sin()).scale(dist * SIGMA);
        let dv3 = Vec3::new(vx, vy, vz);
        prop_assert_eq!(bits(toi_disk_disk(dr3, dv3, SIGMA)), bits(branches(dr3.dot(dv3), dr3.norm2(), dv3.norm2())));
    }

    /// Just after a collision (at contact, separating) there is no new contact: they move apart
    /// on straight lines for ever.
    #[test]
    fn disk_disk_at_contact_separating_is_none(ang in 0.0..std::f64::consts::TAU, vx in -1.0..1.0f64, vz in -1.0..1.0f64,
                                               rel in -1e-15..1e-15f64) {
        let n = Vec2::new(ang.cos(), ang.sin());
        let dr = (SIGMA * (1.0 + rel)) * n;
        let dv = Vec2::new(vx, vz);
        prop_assume!(dv.dot(n) > 1e-9);
        prop_assert_eq!(toi_disk_disk(dr, dv, SIGMA), None);
    }

    /// At contact (or overlapping by rounding) and approaching: collide now.
    #[test]
    fn disk_disk_at_contact_approaching_is_now(ang in 0.0..std::f64::consts::TAU, vx in -1.0..1.0f64, vz in -1.0..1.0f64,
                                               rel in -1e-15..0.0f64) {
        let n = Vec2::new(ang.cos(), ang.sin());
        let dr = (SIGMA * (1.0 + rel)) * n;
        let dv = Vec2::new(vx, vz);
        prop_assume!(dv.dot(n) < -1e-9);
        prop_assume!(dr.norm2() <= SIGMA * SIGMA);
        prop_assert_eq!(toi_disk_disk(dr, dv, SIGMA), Some(0.0));
    }
}

// ----- disk–lid, disk–floor -------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// A disk below the lid's contact height on a parabola (g = 9.8) or a line (g = 0); the
    /// brute force samples (contact height − z(τ)) over 2 s.
    #[test]
    fn disk_lid_matches_brute_force(below in 1e-6..0.05f64, vz in -3.0..3.0f64, zero_g in any::<bool>()) {
        let g = if zero_g { 0.0 } else { G };
        let top = 0.017 - RADIUS;
        let z = top - below;
        let gap = move |t: f64| top - (z + vz * t - 0.5 * g * t * t);
        let ok = agree(toi_disk_lid(z, vz, g, top), gap, 2.0, 40_000, g).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
    }

    /// A disk above a fixed floor; the brute force samples (z(τ) − contact height) over 2 s.
    #[test]
    fn disk_floor_matches_brute_force(above in 1e-6..0.05f64, vz in -3.0..3.0f64, zero_g in any::<bool>()) {
        let g = if zero_g { 0.0 } else { G };
        let z = RADIUS + above;
        let gap = move |t: f64| (z + vz * t - 0.5 * g * t * t) - RADIUS;
        let ok = agree(toi_disk_floor(z, vz, g, RADIUS), gap, 2.0, 40_000, g).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
    }

    /// Just bounced off the floor (at contact, moving up at u): back after exactly 2u/g, never
    /// at τ ≈ 0. Just bounced off the lid (moving down): never back under gravity.
    #[test]
    fn wall_just_bounced_is_not_a_contact_now(u in 1e-4..3.0f64) {
        let t = toi_disk_floor(RADIUS, u, G, RADIUS).unwrap();
        prop_assert!((t - 2.0 * u / G).abs() <= 1e-14 * t);
        prop_assert_eq!(toi_disk_lid(0.016, -u, G, 0.016), None);
        prop_assert_eq!(toi_disk_lid(0.016, -u, 0.0, 0.016), None);
        prop_assert_eq!(toi_disk_floor(RADIUS, u, 0.0, RADIUS), None);
    }
}

// ----- disk–piston --------------------------------------------------------------------------

/// SPEC §1's waveform written out independently: t = 0 at the lowest point, z measured from the
/// highest position, two parabolas of acceleration ±A/t0², period 4 t0.
fn spec_piston_height(amplitude: f64, frequency: f64, t: f64) -> f64 {
    let t0 = 0.25 / frequency;
    let period = 4.0 * t0;
    // Reduce to [−t0, 3 t0).
    let s = t + t0 - period * ((t + t0) / period).floor() - t0;
    if s <= t0 {
        0.5 * amplitude * (s / t0).powi(2) - amplitude
    } else {
        -0.5 * amplitude * ((s - 2.0 * t0) / t0).powi(2)
    }
}

/// The piston follows SPEC §1 to rounding (1e-12 m, i.e. 4e-11 of A, allowing for the reduction
/// of t modulo the period at t up to 10 s), and its velocity is the derivative of that height
/// (central difference with step 1e-7 s: truncation error ~ a h² ≈ 1e-11 m/s, rounding
/// ~ 1e-12 m / 1e-7 s = 1e-5 m/s; tolerance 1e-4 m/s against V ≈ 2 m/s).
#[test]
fn piston_waveform_matches_spec() {
    for &(a, f) in &[(0.025, 20.0), (0.025, 10.0), (0.0025, 200.0), (0.025, 30.0)] {
        let p = Piston::new(a, f);
        assert!((p.max_speed() - 4.0 * a * f).abs() < 1e-12);
        assert!((p.max_accel() - 16.0 * a * f * f).abs() < 1e-9 * p.max_accel());
        for k in 0..20_000 {
            let t = k as f64 * 0.000_511 % 10.0;
            let z = p.height(t);
            assert!((z - spec_piston_height(a, f, t)).abs() < 1e-12, "A = {a}, f = {f}, t = {t}: {z}");
            assert!((-a - 1e-15..=1e-15).contains(&z));
            let h = 1e-7;
            let num = (spec_piston_height(a, f, t + h) - spec_piston_height(a, f, t - h)) / (2.0 * h);
            assert!((p.velocity(t) - num).abs() < 1e-4, "t = {t}: v = {}, numerical {num}", p.velocity(t));
        }
    }
}

/// The query of a disk of radius `RADIUS` at height `z` with vertical velocity `vz` at time `t`
/// under gravity `g`, searched from `not_before`.
fn query(t: f64, z: f64, vz: f64, g: f64, not_before: f64) -> PistonQuery {
    PistonQuery { flight: Flight { t, z, vz }, gravity: g, radius: RADIUS, not_before, until: f64::INFINITY }
}

/// Runs the piston predictor the way the engine does: a search with a small budget of segments,
/// resumed from where it stopped (the `PistonSearch` event), until it finds a contact, gives up,
/// or has searched past `horizon` after `t` (in the engine the lid comes first then). Returns
/// the contact time (absolute) or None.
fn piston_contact(p: &Piston, t: f64, z: f64, vz: f64, g: f64, budget: u32, horizon: f64) -> Option<f64> {
    let mut not_before = t;
    loop {
        match toi_disk_piston(p, &query(t, z, vz, g, not_before), budget) {
            PistonContact::At(hit) => return Some(hit),
            PistonContact::Never => return None,
            PistonContact::PastPairEvent(_) => panic!("the parabolas' search resumes at a half-period"),
            PistonContact::SearchAgainAt(next) => {
                assert!(next > not_before, "the search does not advance: {next} after {not_before}");
                if next > t + horizon {
                    return None;
                }
                not_before = next;
            }
        }
    }
}

/// Gap between the disk's lowest point and the piston surface, τ after `t`.
fn piston_gap(p: Piston, t: f64, z: f64, vz: f64, g: f64) -> impl Fn(f64) -> f64 + Copy {
    move |tau: f64| (z + vz * tau - 0.5 * g * tau * tau) - RADIUS - spec_piston_height(p.amplitude, p.frequency, t + tau)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// A disk anywhere above the piston at any phase of the first five periods, moving up or
    /// down, at f = 10..50 Hz: the first contact over 1 s (20..50 periods, several segments of
    /// flight) agrees with the brute force on the SPEC waveform, whatever the search budget.
    #[test]
    fn disk_piston_matches_brute_force(f in 10.0..50.0f64, phase in 0.0..5.0f64, above in 1e-6..0.02f64,
                                       vz in -3.0..3.0f64, budget in 1u32..10, zero_g in any::<bool>()) {
        let g = if zero_g { 0.0 } else { G };
        let p = Piston::new(0.025, f);
        let t = phase * p.period();
        let z = spec_piston_height(p.amplitude, f, t) + RADIUS + above;
        let gap = piston_gap(p, t, z, vz, g);
        let predicted = piston_contact(&p, t, z, vz, g, budget, 1.0).map(|hit| hit - t);
        let ok = agree(predicted, gap, 1.0, 200_000, g + p.max_accel()).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
    }

    /// A disk resting on the piston (at contact, moving with it). On the bottom parabola the
    /// piston accelerates upward (+a) into the disk, which falls at g: contact now (within
    /// rounding: a residual gap ~1e-19 m closes in √(2e-19 / (a + g)) < 1e-9 s). On the top
    /// parabola the piston decelerates at a = 16 A f² > g and leaves the disk behind: the next
    /// contact is the brute force's, strictly later.
    #[test]
    fn disk_resting_on_piston(f in 10.0..50.0f64, phase in 0.0..5.0f64) {
        let p = Piston::new(0.025, f);
        let t = phase * p.period();
        let seg = p.segment_at(t);
        let z = p.height(t) + RADIUS;
        let vz = p.velocity(t);
        let hit = piston_contact(&p, t, z, vz, G, 8, 10.0).expect("comes back down");
        if seg.accel > 0.0 {
            prop_assert!(hit - t < 1e-9, "pushed by the piston but contact after {:e} s", hit - t);
        } else {
            prop_assert!(hit - t > 1e-6, "left behind by the piston but contact after {:e} s", hit - t);
            let gap = piston_gap(p, t, z, vz, G);
            let ok = agree(Some(hit - t), gap, 1.0, 200_000, G + p.max_accel()).map_err(TestCaseError::fail)?;
            prop_assume!(ok);
        }
    }

    /// A disk that has just bounced off the piston (at contact, separating at u in the piston's
    /// frame, as after `collide_wall`) is not in contact at τ ≈ 0. Where the gap's acceleration
    /// −(g + a_seg) is negative it comes back within the segment after exactly 2u/(g + a_seg)
    /// if that is before the segment ends; in all cases the brute force agrees.
    #[test]
    fn disk_just_bounced_off_piston(f in 10.0..50.0f64, phase in 0.0..5.0f64, u in 1e-3..3.0f64) {
        let p = Piston::new(0.025, f);
        let t = phase * p.period();
        let seg = p.segment_at(t);
        let z = p.height(t) + RADIUS;
        let vz = p.velocity(t) + u;
        let hit = piston_contact(&p, t, z, vz, G, 8, 10.0).expect("comes back down");
        let tau = hit - t;
        let within = 2.0 * u / (G + seg.accel);
        if G + seg.accel > 0.0 && t + within < seg.end {
            prop_assert!((tau - within).abs() <= 1e-9 * within + 1e-12, "τ = {tau:e}, 2u/(g + a) = {within:e}");
        } else {
            prop_assert!(tau > 1e-6, "contact right after the bounce: τ = {tau:e}");
        }
        let gap = piston_gap(p, t, z, vz, G);
        let ok = agree(Some(tau), gap, 1.0, 200_000, G + p.max_accel()).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// A disk between the piston's surface and 2 cm above the stroke: a search told the disk's
    /// pair event (`until`), stopped at the first half-period after it and resumed there, as
    /// the engine does after a stale pair event (the flight unchanged, the next pair event
    /// later, or none), gives the bits of the search that was never stopped, whatever the
    /// budget; and it never stops before `until`.
    #[test]
    fn a_search_stopped_at_the_pair_event_resumes_to_the_same_bits(
            f in 10.0..50.0f64, phase in 0.0..5.0f64, above in -0.02..0.02f64, vz in -3.0..3.0f64,
            pair_events in proptest::collection::vec(0.0..0.2f64, 1..6), budget in 1u32..10) {
        let p = Piston::new(0.025, f);
        let t = phase * p.period();
        let z = (spec_piston_height(p.amplitude, f, t) + RADIUS).max(RADIUS + above);
        let unbounded = piston_contact(&p, t, z, vz, G, budget, 10.0);
        // Successive pair events, each after the last (a stale one, then the next prediction's).
        let mut untils: Vec<f64> = pair_events.iter().scan(t, |u, dt| { *u += dt; Some(*u) }).collect();
        untils.push(f64::INFINITY);
        let (mut not_before, mut k, mut stops) = (t, 0, 0);
        let resumed = loop {
            let q = PistonQuery { until: untils[k], ..query(t, z, vz, G, not_before) };
            match toi_disk_piston(&p, &q, budget) {
                PistonContact::At(hit) => break Some(hit),
                PistonContact::Never => break None,
                PistonContact::PastPairEvent(_) => panic!("the parabolas' search resumes at a half-period"),
                PistonContact::SearchAgainAt(next) => {
                    prop_assert!(next > not_before);
                    if next > untils[k] {
                        stops += 1;
                        // The pair events before `next` came and were stale; the first one
                        // after it bounds the resumed search.
                        while next > untils[k] {
                            k += 1;
                        }
                    }
                    if next > t + 10.0 {
                        break None;
                    }
                    not_before = next;
                }
            }
        };
        prop_assert_eq!(resumed.map(f64::to_bits), unbounded.map(f64::to_bits), "stopped {} times", stops);
    }
}

/// A disk that never comes down to the top of the stroke (g = 0, moving up from above it) is
/// `Never`. A disk hanging inside the stroke (g = 0, at rest, its lowest point 0.1 mm below the
/// piston's highest position, at the piston's lowest point t = 0) is reached on the way up of
/// the next top parabola, at t = T/2 − √(2 × 1e-4 m / a) (SPEC §1, a = 16 A f²): a search with a
/// budget of one segment covers only segment 0 and must hand over (`SearchAgainAt` the start of
/// segment 1, T/4), and the resumed search finds that time (tolerance 1e-12 s: one square root).
#[test]
fn piston_search_budget_and_never() {
    let p = Piston::new(0.025, 20.0);
    assert_eq!(toi_disk_piston(&p, &query(0.0, 0.01, 1.0, 0.0, 0.0), 8), PistonContact::Never);
    let z = RADIUS - 1e-4;
    let period = p.period();
    match toi_disk_piston(&p, &query(0.0, z, 0.0, 0.0, 0.0), 1) {
        PistonContact::SearchAgainAt(t) => assert!((t - 0.25 * period).abs() < 1e-15, "resumes at {t}"),
        other => panic!("expected the search to hand over, got {other:?}"),
    }
    let want = 0.5 * period - (2.0 * 1e-4 / p.max_accel()).sqrt();
    for budget in [1, 2, 8] {
        let hit = piston_contact(&p, 0.0, z, 0.0, 0.0, budget, 1.0).unwrap();
        assert!((hit - want).abs() < 1e-12, "budget {budget}: {hit} vs {want}");
    }
}

// ----- cells ----------------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Leaving a cell [lo, hi) in x on a straight line: the first face reached, and which.
    #[test]
    fn cell_x_matches_brute_force(frac in 0.0..1.0f64, vx in -2.0..2.0f64) {
        let (lo, hi) = (0.004, 0.006002);
        let x = lo + frac * (hi - lo);
        let predicted = toi_disk_cell_x(x, vx, lo, hi);
        let gap = move |t: f64| (hi - (x + vx * t)).min((x + vx * t) - lo);
        let ok = agree(predicted.map(|p| p.0), gap, 1.0, 20_000, 0.0).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
        if let Some((tau, side)) = predicted {
            let xe = x + vx * tau;
            prop_assert_eq!(side, if (xe - hi).abs() < (xe - lo).abs() { 1 } else { -1 });
        }
    }

    /// Leaving a cell [lo, hi) in z under gravity (or without), including cells open above or
    /// below (infinite faces are never crossed), and a disk sitting exactly on a face moving
    /// into the cell (it just entered): it must not be reported leaving at τ = 0 through the face
    /// it came in by, but under gravity it may fall back out through it later — the regression
    /// behind `cell_crossing_under_gravity_does_not_loop`. The one root it takes gives the bits
    /// of both roots taken and compared.
    #[test]
    fn cell_z_matches_brute_force(frac in 0.0..1.0f64, vz in -2.0..2.0f64, zero_g in any::<bool>(),
                                  open in 0u8..3, on_face in 0u8..3) {
        let g = if zero_g { 0.0 } else { G };
        let (mut lo, mut hi) = (0.010, 0.012002);
        let mut z = lo + frac * (hi - lo);
        if on_face == 1 { z = lo; }
        if on_face == 2 { z = hi; }
        let vz = match on_face { 1 => vz.abs() + 1e-3, 2 => -vz.abs() - 1e-3, _ => vz };
        if open == 1 { lo = f64::NEG_INFINITY; }
        if open == 2 { hi = f64::INFINITY; }
        let predicted = toi_disk_cell_z(z, vz, g, lo, hi);
        // The bits of both roots taken and compared, the earlier winning (up on a tie).
        let up = if hi.is_finite() { first_contact(hi - z, -vz, 0.5 * g) } else { None };
        let down = if lo.is_finite() { first_contact(z - lo, vz, -0.5 * g) } else { None };
        let both = match (up, down) {
            (Some(a), Some(b)) => Some(if a <= b { (a, 1) } else { (b, -1) }),
            (Some(a), None) => Some((a, 1)),
            (None, Some(b)) => Some((b, -1)),
            (None, None) => None,
        };
        prop_assert_eq!(predicted.map(|(t, s)| (t.to_bits(), s)), both.map(|(t, s)| (t.to_bits(), s)));
        let gap = move |t: f64| {
            let zt = z + vz * t - 0.5 * g * t * t;
            (hi - zt).min(zt - lo)
        };
        let ok = agree(predicted.map(|p| p.0), gap, 1.0, 40_000, g).map_err(TestCaseError::fail)?;
        prop_assume!(ok);
        if let Some((tau, side)) = predicted {
            prop_assert!(on_face == 0 || tau > 0.0, "leaves at once through the face it entered");
            let ze = z + vz * tau - 0.5 * g * tau * tau;
            let want = if (ze - hi).abs() < (ze - lo).abs() { 1 } else { -1 };
            prop_assert_eq!(side, want);
        }
    }
}

/// Exact cases of the cell predictors: a disk entering from below at 1 m/s under g that cannot
/// reach the top face falls back out through the bottom after exactly 2 v/g; the same disk
/// without gravity leaves through the top after (hi − lo)/v.
#[test]
fn cell_z_fall_back_through_entry_face() {
    let (lo, hi) = (0.0, 1.0);
    let (tau, side) = toi_disk_cell_z(lo, 1.0, G, lo, hi).unwrap();
    assert_eq!(side, -1);
    assert!((tau - 2.0 / G).abs() < 1e-15);
    let (tau, side) = toi_disk_cell_z(lo, 1.0, 0.0, lo, hi).unwrap();
    assert_eq!(side, 1);
    assert!((tau - 1.0).abs() < 1e-15);
    assert_eq!(toi_disk_cell_z(0.5, 0.0, 0.0, lo, hi), None);
    assert_eq!(toi_disk_cell_x(0.5, 0.0, lo, hi), None);
    assert_eq!(toi_disk_cell_z(0.5, 1.0, G, f64::NEG_INFINITY, f64::INFINITY), None);
}
