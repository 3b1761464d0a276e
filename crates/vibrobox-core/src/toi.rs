//! Time-of-impact predictors: pure functions of relative state and parameters, named by their
//! participants (`toi_disk_disk`, `toi_disk_lid`, …). They never see the engine.
//!
//! How it works:
//! - Every contact condition between events is a *gap* that is a quadratic in the time τ ahead:
//!   g(τ) = c0 + c1 τ + c2 τ². Gravity cancels in the relative motion of two disks, so a pair's
//!   squared distance minus d² is quadratic; a disk's height under gravity against a fixed wall,
//!   or against the piston on one of its parabolic segments, is quadratic too.
//! - `first_contact` returns the first τ ≥ 0 at which the gap reaches zero *while closing*.
//!   A gap that is zero and opening (a pair just after its collision, a disk just bounced) is
//!   not a contact; a slightly negative gap left by rounding that is closing is a contact now.
//! - Roots are taken with the cancellation-free pair q = −½(c1 + sgn(c1)√Δ), τ = q/c2 or c0/q,
//!   and the root is chosen from the signs of the coefficients, never by testing the root
//!   numerically, so a contact at τ ≈ 0 is never mistaken for the next one.

use crate::piston::Piston;
use crate::vector::Vector;

/// First τ ≥ 0 at which g(τ) = c0 + c1 τ + c2 τ² reaches zero with g' < 0, or is already ≤ 0
/// and not opening. `None` when the gap never closes.
#[inline]
pub fn first_contact(c0: f64, c1: f64, c2: f64) -> Option<f64> {
    if c0 <= 0.0 {
        // Already touching (or overlapping by rounding).
        if c1 < 0.0 || (c1 == 0.0 && c2 < 0.0) {
            return Some(0.0);
        }
        if c2 >= 0.0 {
            return None; // opening and never turning back
        }
        // Opening now but decelerating: the gap closes again at the larger root, or at the
        // vertex if it never becomes positive (a rounding overlap that turns back).
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc < 0.0 {
            return Some(-c1 / (2.0 * c2));
        }
        let q = -0.5 * (c1 + disc.sqrt());
        let (ra, rb) = (q / c2, if q != 0.0 { c0 / q } else { 0.0 });
        return Some(ra.max(rb).max(0.0));
    }
    if c2 == 0.0 {
        return if c1 < 0.0 { Some(-c0 / c1) } else { None };
    }
    let disc = c1 * c1 - 4.0 * c2 * c0;
    if disc < 0.0 {
        return None;
    }
    if c2 > 0.0 {
        // Closing then opening: the smaller root, and only if the vertex lies ahead.
        if c1 >= 0.0 {
            return None;
        }
        let q = 0.5 * (-c1 + disc.sqrt());
        Some(c0 / q)
    } else {
        // Roots of opposite signs; the positive one is the closing crossing.
        if c1 >= 0.0 {
            let q = -0.5 * (c1 + disc.sqrt());
            Some(q / c2)
        } else {
            let q = 0.5 * (-c1 + disc.sqrt());
            Some(c0 / q)
        }
    }
}

/// Time until two disks (or spheres) whose centres are `dr` apart (i − j) with relative
/// velocity `dv` first touch at distance `sigma` [m]. Gravity cancels in the relative motion.
#[inline(always)]
pub fn toi_disk_disk<V: Vector>(dr: V, dv: V, sigma: f64) -> Option<f64> {
    let t = toi_disk_disk_or_never(dr, dv, sigma);
    (t < f64::INFINITY).then_some(t)
}

/// [`toi_disk_disk`] as a time, `f64::INFINITY` for never, computed without a branch on the
/// pair's geometry: whether a candidate approaches, and whether it then hits, is a coin toss
/// in a gas, and the predictor loops are faster computing every time (the square root of a
/// negative discriminant is a NaN that is not selected) than guessing which to compute.
#[inline(always)]
pub fn toi_disk_disk_or_never<V: Vector>(dr: V, dv: V, sigma: f64) -> f64 {
    // first_contact(c0, 2b, |dv|²) written out for the closing case (c1 < 0, c2 ≥ 0); the
    // factors of 2 are exact, so the bits are the same. b ≥ 0: separating or sliding past;
    // c0 ≤ 0 and closing: touching or overlapping by rounding, a contact now; otherwise the
    // smaller root, if the discriminant is not negative.
    let b = dr.dot(dv);
    let c0 = dr.norm2() - sigma * sigma;
    let disc = b * b - dv.norm2() * c0;
    let root = c0 / (-b + disc.sqrt());
    let touching = c0 <= 0.0;
    let hit = (b < 0.0) & (touching | (disc >= 0.0));
    let t = if touching { 0.0 } else { root };
    if hit {
        t
    } else {
        f64::INFINITY
    }
}

/// Time until a disk at height `z` with vertical velocity `vz` under `gravity` (along −z)
/// reaches a fixed ceiling, i.e. its centre reaches `contact_height` = lid height − radius.
#[inline]
pub fn toi_disk_lid(z: f64, vz: f64, gravity: f64, contact_height: f64) -> Option<f64> {
    first_contact(contact_height - z, -vz, 0.5 * gravity)
}

/// Time until a disk's centre comes down to `contact_height` = floor height + radius on a
/// fixed floor.
#[inline]
pub fn toi_disk_floor(z: f64, vz: f64, gravity: f64, contact_height: f64) -> Option<f64> {
    first_contact(z - contact_height, vz, -0.5 * gravity)
}

/// A disk's vertical flight: centre height `z` [m] and velocity `vz` [m/s] at time `t` [s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flight {
    /// Reference time [s].
    pub t: f64,
    /// Centre height at `t` [m].
    pub z: f64,
    /// Vertical velocity at `t` [m/s].
    pub vz: f64,
}

impl Flight {
    /// Centre height at time `t` under `gravity` (along −z) [m].
    #[inline]
    pub fn height(&self, gravity: f64, t: f64) -> f64 {
        let s = t - self.t;
        self.z + self.vz * s - 0.5 * gravity * s * s
    }

    /// Vertical velocity at time `t` under `gravity` [m/s].
    #[inline]
    pub fn velocity(&self, gravity: f64, t: f64) -> f64 {
        self.vz - gravity * (t - self.t)
    }
}

/// What a piston time-of-impact query asks, for either waveform (`toi_disk_piston`,
/// [`toi_disk_sine`](crate::sine::toi_disk_sine)): named fields instead of six positional
/// numbers that could be swapped unnoticed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PistonQuery {
    /// The disk's vertical flight.
    pub flight: Flight,
    /// Gravity g along −z [m/s²].
    pub gravity: f64,
    /// Disk radius [m]: contact is when the centre is this far above the surface.
    pub radius: f64,
    /// The search starts at the later of this [s] and the flight's time.
    pub not_before: f64,
    /// The disk's own next pair event [s] (+∞ if it has none). The pair event comes first, and
    /// either it is a collision, which changes the flight and predicts again, or it is stale
    /// and leaves the flight as it is. So the two-parabola search may stop at the first
    /// half-period that begins after it (`SearchAgainAt` its start), and resumes there as it
    /// would have gone on, to the same bits; the sine's search, started at the flight's start,
    /// may stop at its first step past it (`PastPairEvent`), and starts again from there.
    pub until: f64,
}

/// What the piston predictor found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PistonContact {
    /// The disk touches the piston at this absolute time [s].
    At(f64),
    /// No contact within the searched segments: predict again at this absolute time [s].
    SearchAgainAt(f64),
    /// No contact before this absolute time [s], which is past the disk's pair event
    /// (`PistonQuery::until`): predict again from the flight's start if that event leaves the
    /// flight as it is (the sine, whose search cannot be resumed midway to the same bits).
    PastPairEvent(f64),
    /// The disk never comes down to the piston's highest position.
    Never,
}

/// First contact of a disk with the two-parabola piston, searched segment by segment.
///
/// The disk flies on `q.flight`; contact is when its centre is `q.radius` above the piston
/// surface. The search starts at the later of the flight's time and `q.not_before` and covers
/// at most `max_segments` half-periods; the disk first has to come down to the top of the
/// piston's stroke, which bounds the work whatever the state.
pub fn toi_disk_piston(piston: &Piston, q: &PistonQuery, max_segments: u32) -> PistonContact {
    let Flight { t, z, vz } = q.flight;
    let (gravity, radius) = (q.gravity, q.radius);
    // When does the disk enter the piston's reach (centre at radius above z = 0)?
    let enter = if z - radius <= 0.0 {
        0.0
    } else {
        match first_contact(z - radius, vz, -0.5 * gravity) {
            Some(tau) => tau,
            None => return PistonContact::Never,
        }
    };
    let mut start = (t + enter).max(q.not_before);
    let mut seg = piston.segment_at(start);
    for _ in 0..max_segments {
        // Most disks meet a partner or change cell many times per fall; a half-period after
        // the pair event is searched only if that event leaves the flight as it is.
        if start > q.until {
            return PistonContact::SearchAgainAt(start);
        }
        // Disk and piston at the segment's local start, then their gap as a quadratic.
        let s = start - t;
        let zd = z + vz * s - 0.5 * gravity * s * s;
        let vd = vz - gravity * s;
        let c0 = zd - radius - seg.height(start);
        let c1 = vd - seg.velocity(start);
        let c2 = -0.5 * (gravity + seg.accel);
        if let Some(tau) = first_contact(c0, c1, c2) {
            let hit = start + tau;
            if hit <= seg.end {
                return PistonContact::At(hit);
            }
        }
        seg = piston.segment(seg.index + 1);
        start = seg.start;
    }
    PistonContact::SearchAgainAt(start)
}

/// Time until a disk moving at `vx` leaves the horizontal interval [lo, hi) in which its centre
/// `x` lies, and the side: +1 through `hi`, −1 through `lo`.
#[inline]
pub fn toi_disk_cell_x(x: f64, vx: f64, lo: f64, hi: f64) -> Option<(f64, i8)> {
    if vx > 0.0 {
        first_contact(hi - x, -vx, 0.0).map(|tau| (tau, 1))
    } else if vx < 0.0 {
        first_contact(x - lo, vx, 0.0).map(|tau| (tau, -1))
    } else {
        None
    }
}

/// Time until a disk at height `z`, velocity `vz`, under `gravity` leaves the vertical interval
/// [lo, hi), and the side: +1 through `hi`, −1 through `lo`. Infinite bounds are never crossed.
#[inline]
pub fn toi_disk_cell_z(z: f64, vz: f64, gravity: f64, lo: f64, hi: f64) -> Option<(f64, i8)> {
    // Under gravity (g ≥ 0) a disk that rises reaches `hi`, if it does, before its apex and `lo`
    // only after it, and one that does not rise never reaches `hi`: one root of the two is
    // enough, except against a lift (g < 0), where both are taken and compared.
    let lifted = gravity < 0.0;
    let up = if hi.is_finite() && (vz > 0.0 || lifted) { first_contact(hi - z, -vz, 0.5 * gravity) } else { None };
    if let (Some(a), false) = (up, lifted) {
        return Some((a, 1));
    }
    let down = if lo.is_finite() { first_contact(z - lo, vz, -0.5 * gravity) } else { None };
    match (up, down) {
        (Some(a), Some(b)) => Some(if a <= b { (a, 1) } else { (b, -1) }),
        (Some(a), None) => Some((a, 1)),
        (None, Some(b)) => Some((b, -1)),
        (None, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vec2::Vec2;

    #[test]
    fn pair_head_on() {
        // Centres 1 apart closing at 2: touch at distance 0.2 after 0.4.
        let t = toi_disk_disk(Vec2::new(1.0, 0.0), Vec2::new(-2.0, 0.0), 0.2).unwrap();
        assert!((t - 0.4).abs() < 1e-15);
    }

    #[test]
    fn pair_at_contact_and_separating_is_not_a_new_collision() {
        assert_eq!(toi_disk_disk(Vec2::new(0.2, 0.0), Vec2::new(1.0, 0.3), 0.2), None);
    }

    #[test]
    fn rounding_overlap_that_closes_collides_now() {
        let t = toi_disk_disk(Vec2::new(0.2 - 1e-17, 0.0), Vec2::new(-1.0, 0.0), 0.2);
        assert_eq!(t, Some(0.0));
    }

    #[test]
    fn bounce_on_floor_returns_after_flight_time() {
        // Just bounced: at contact, moving up at 1 m/s under g = 9.8 → back after 2/9.8 s.
        let t = toi_disk_floor(0.001, 1.0, 9.8, 0.001).unwrap();
        assert!((t - 2.0 / 9.8).abs() < 1e-15);
    }

    #[test]
    fn lid_is_reached_only_if_the_flight_is_high_enough() {
        assert_eq!(toi_disk_lid(0.0, 1.0, 9.8, 1.0), None);
        let t = toi_disk_lid(0.0, 1.0, 0.0, 1.0).unwrap();
        assert!((t - 1.0).abs() < 1e-15);
    }
}
