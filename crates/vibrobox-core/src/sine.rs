//! The sine piston (SPEC §6, "Sine drive") and its contact predictor `toi_disk_sine`.
//!
//! The piston surface is z_p(t) = −(A/2)(1 + cos 2πft): lowest (−A) at t = 0, highest (0) at
//! t = 1/(2f), peak speed V = πAf, peak acceleration K = (A/2)(2πf)². A disk of radius R whose
//! centre flies on z(t) = z0 + vz (t − t0) − (g/2)(t − t0)² has the gap
//! h(t) = z(t) − R − z_p(t), with h''(t) = −g − K cos 2πft, so |h''| ≤ M = |g| + K everywhere.
//! The contact of a parabola with a sine has no closed form; the predictor finds the first
//! root of h from the bound M alone.
//!
//! How it works (`toi_disk_sine`):
//! - **Entry.** z_p ≤ 0, so h ≥ z − R: nothing can happen before the flight comes down to the
//!   top of the stroke, a closed-form quadratic root (`toi::first_contact`). A flight that never
//!   comes down is `Never`; so is one with g ≤ 0 rising at least as fast as V (then h' ≥ 0 for
//!   ever).
//! - **Start.** At the search start s, the gap h(s) > ε (ε = [`SKIN`]) is the ordinary case, and
//!   so is 0 < h(s) ≤ ε approaching (its crossing is found to machine precision). h(s) ≤ 0 (at
//!   contact, or overlapping by rounding) and approaching (h' < 0) is `Hit(s)`, a collision now.
//!   Within the skin (h(s) ≤ ε) and not approaching (just bounced, or resting on the piston) is
//!   not a contact: the search skips to s + h'(s)/M (the lower bound below is ≥ h(s) up to
//!   there) and goes on from there in the ordinary way if the gap has opened beyond the skin
//!   (h > ε), else in *resting mode* (below).
//! - **Conservative advancement.** From a point a with h(a) > 0 and slope h'(a), Taylor's
//!   theorem with |h''| ≤ M gives h(a + τ) ≥ L(τ) = h(a) + h'(a) τ − (M/2) τ². The step goes to
//!   the first root of L(τ) = −ε, so h > −ε on the whole step: **no dip of the gap deeper than ε
//!   can be stepped over.** At the new point b, h(b) ≤ 0 ends the stepping with a bracket;
//!   otherwise b becomes a.
//! - **The step bound.** The matching upper bound is U(τ) = L(τ) + M τ², so at the landing
//!   point h(b) ≤ −ε + M τ². A step that does not end the search (h(b) > 0) is therefore at
//!   least τ_min = √(ε/M) long (√(ε/2M) in resting mode, whose bracket level is ε/2 above its
//!   floor; the rounding of h, ≪ ε, changes nothing): the steps never stall, near a tangency as
//!   near a real root. A window of length H costs at most H/τ_min + 1 steps. That honest bound
//!   is large (≈ 2π √(A/2ε) per period when g ≪ K, ~7·10⁵ at the paper's A = 25 mm), being the
//!   cost of a gap that hovers within ε of the surface for a whole period; typical searches
//!   take a few steps (`tests/predictors_sine.rs`: mean 4.8, max 63 over 3000 random states).
//!   Work per call is therefore also capped: at most [`MAX_STEPS`] steps, and a window of
//!   [`SEARCH_PERIODS`] periods after the start; either limit returns `SearchFrom(t)`: no
//!   contact before t, predict again from t (as the engine's `PistonSearch`
//!   event does for the two-parabola piston). A capped call still advances by
//!   ≥ `MAX_STEPS` × τ_min. Per call: ≤ `MAX_STEPS` + 2 gap evaluations for the stepping and
//!   the start, ≤ 102 for the refinement.
//! - **Refinement.** A bracket [lo, hi] with h(lo) > 0 ≥ h(hi) is refined by Newton steps from
//!   the end with the smaller |h| (h' is exact), each aimed a quarter of the tolerance beyond
//!   the Newton estimate (so that once the estimate is that good the evaluation lands on the far
//!   side of the root and the bracket closes, instead of one end creeping up on the root), kept
//!   inside the bracket and at least half the tolerance away from its ends, and a bisection
//!   after any iteration that did not halve the bracket. The left end always keeps h > 0, so the bracket closes on a crossing *from
//!   above*; it stops at width 4 ε_mach (|hi| + w0) (w0 the initial width: machine precision
//!   in t), returning hi, the first time in contact. Every two iterations halve the bracket at
//!   least, so it takes at most 2 ⌈log2(1 / 4 ε_mach)⌉ + 2 = 102 evaluations ([`MAX_REFINE`]
//!   is a guard above that).
//! - **Why nothing is missed.** Between the start and the returned time, every point was
//!   covered by a step on which h > −ε (or by the start skip, on which h ≥ h(s) ≥ −rounding).
//!   The returned root is the start of a dip (h(lo) > 0 just before it); a dip whose depth never
//!   exceeds ε may be reported (it is a real touch, at an approach speed ≤ √(2Mε) ≈ 2e-5 m/s at
//!   the paper's parameters) or stepped over (the disk then overlaps the piston by < ε and comes
//!   out again): such grazes, tangencies included, are the tolerance of the method. A tangency
//!   with h ≥ 0 is never a contact (h(b) ≤ 0 is needed to bracket).
//! - **Resting mode.** A disk within the skin that does not separate measurably (h ≤ ε at
//!   s + h'/M: resting on the piston, or a bounce too small to open the gap beyond the skin)
//!   has no crossing from above to report: the gap either opens later or sinks. With
//!   h_b = max(min(h(s), 0), −ε/2), the same stepping then keeps h > h_b − ε and brackets
//!   h ≤ λ = h_b − ε/2; it returns to the ordinary search as soon as a step lands where the gap
//!   has opened (h > ε). A disk pushed by the piston (h'' < 0) is thus reported in contact when
//!   it has sunk ε/2 below its start, at least √(ε/M) later: successive predictions of a disk
//!   carried by the piston always advance, and a disk left behind (h'' > 0, the piston
//!   decelerating faster than g) lifts off and its next contact is found as usual.
//! - **The depth stays bounded.** The sinking stops at λ = −ε: a disk bounced there starts its
//!   next search at h(s) ≈ −ε, where h_b is −ε/2 again, not its start, so its next contact is
//!   at −ε too, not deeper, however many contacts follow. So a disk never lies deeper than the
//!   floor of the stepping, 1.5 ε, below the surface, without being moved: an engine need not
//!   put it back onto the surface (which would press it into a disk resting on it). Only
//!   rounding can take a disk bounced at −ε a hair deeper, at each of the ever closer contacts
//!   of an inelastic collapse (no TC model); an engine may raise such a disk back to −ε.
//!
//! ε = [`SKIN`] = 1e-12 m: far above the rounding of h (a few 1e-18 m for lengths of cm, still
//! < 1e-15 m for lengths of metres) and far below any length the model resolves.

pub use crate::toi::Flight;
use crate::toi::{first_contact, PistonQuery};
use std::f64::consts::{PI, TAU};

/// Depth ε [m] of the skin: dips of the gap shallower than this are grazes, which the
/// predictor may step over (see the module doc).
pub const SKIN: f64 = 1e-12;
/// Length of the search window of one call, in periods after the search start.
pub const SEARCH_PERIODS: f64 = 1.0;
/// Conservative-advancement steps per call before handing over with `SearchFrom`.
pub const MAX_STEPS: u32 = 4096;
/// Guard on the refinement's evaluations; its proven bound is 102 (module doc).
pub const MAX_REFINE: u32 = 128;

/// A piston moving on z_p(t) = −(A/2)(1 + cos 2πft); amplitude 0 gives a static floor at z = 0.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SinePiston {
    /// Peak-to-peak amplitude A [m].
    pub amplitude: f64,
    /// Drive frequency f [Hz] (> 0).
    pub frequency: f64,
}

impl SinePiston {
    /// A piston of peak-to-peak `amplitude` [m] driven at `frequency` [Hz].
    pub fn new(amplitude: f64, frequency: f64) -> Self {
        SinePiston { amplitude, frequency }
    }

    /// Period T = 1/f [s].
    pub fn period(&self) -> f64 {
        1.0 / self.frequency
    }

    /// Maximum speed V = πAf [m/s].
    pub fn max_speed(&self) -> f64 {
        PI * self.amplitude * self.frequency
    }

    /// Maximum acceleration K = (A/2)(2πf)² [m/s²] (Γ g in the paper's notation).
    pub fn max_accel(&self) -> f64 {
        let w = TAU * self.frequency;
        0.5 * self.amplitude * w * w
    }

    /// Drive phase t·f mod 1 in [0, 1): 0 at the lowest point, ½ at the highest.
    #[inline]
    pub fn phase(&self, t: f64) -> f64 {
        let p = t * self.frequency;
        p - p.floor()
    }

    /// (sin, cos) of 2πft, taken from the reduced phase.
    #[inline]
    fn sin_cos(&self, t: f64) -> (f64, f64) {
        (TAU * self.phase(t)).sin_cos()
    }

    /// Piston height at time `t` [m], in [−A, 0].
    #[inline]
    pub fn height(&self, t: f64) -> f64 {
        -0.5 * self.amplitude * (1.0 + self.sin_cos(t).1)
    }

    /// Piston velocity at time `t` [m/s].
    #[inline]
    pub fn velocity(&self, t: f64) -> f64 {
        0.5 * self.amplitude * TAU * self.frequency * self.sin_cos(t).0
    }

    /// Piston acceleration at time `t` [m/s²].
    #[inline]
    pub fn acceleration(&self, t: f64) -> f64 {
        self.max_accel() * self.sin_cos(t).1
    }
}

/// What the sine-piston predictor found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SineContact {
    /// The disk touches the piston at this absolute time [s].
    Hit(f64),
    /// No contact before this absolute time [s]: predict again from there.
    SearchFrom(f64),
    /// No contact before this absolute time [s], past `PistonQuery::until`: predict again from
    /// the flight's start, if the flight is still the same then.
    PastUntil(f64),
    /// The disk provably never touches the piston.
    Never,
}

/// The work one prediction did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SineWork {
    /// Conservative-advancement steps (≤ `MAX_STEPS`).
    pub steps: u32,
    /// Refinement evaluations (≤ 102, module doc).
    pub refinements: u32,
}

/// The gap between the disk's lowest point and the piston surface, and its slope.
struct Gap<'a> {
    piston: &'a SinePiston,
    flight: Flight,
    gravity: f64,
    radius: f64,
}

impl Gap<'_> {
    #[inline]
    fn eval(&self, t: f64) -> (f64, f64) {
        let p = self.piston;
        let (s, c) = p.sin_cos(t);
        let half = 0.5 * p.amplitude;
        let h = self.flight.height(self.gravity, t) - self.radius + half * (1.0 + c);
        let dh = self.flight.velocity(self.gravity, t) - half * TAU * p.frequency * s;
        (h, dh)
    }
}

/// First τ > 0 at which c0 + c1 τ − (m/2) τ² = 0, for c0 > 0 and m ≥ 0 (cancellation-free);
/// infinite when it never reaches zero (m = 0 and c1 ≥ 0).
#[inline]
fn lower_bound_root(c0: f64, c1: f64, m: f64) -> f64 {
    if m == 0.0 {
        return if c1 < 0.0 { c0 / -c1 } else { f64::INFINITY };
    }
    let root = (c1 * c1 + 2.0 * m * c0).sqrt();
    if c1 >= 0.0 {
        (c1 + root) / m
    } else {
        2.0 * c0 / (root - c1)
    }
}

/// First contact of a disk flying on `q.flight` under `q.gravity` (along −z) with the sine
/// `piston`, searched from `q.not_before` (or the flight's time, if later): its centre is
/// `q.radius` above the surface and the gap reaches zero from above (see the module doc for the
/// rules at contact, the skin and the work bound).
pub fn toi_disk_sine(piston: &SinePiston, q: &PistonQuery) -> SineContact {
    toi_disk_sine_counted(piston, q).0
}

/// `toi_disk_sine`, also returning the work it did.
pub fn toi_disk_sine_counted(piston: &SinePiston, q: &PistonQuery) -> (SineContact, SineWork) {
    let mut work = SineWork::default();
    let PistonQuery { flight, gravity, radius, not_before, until } = *q;
    // Only a search from the flight's start stops at `until`: it is started again from there,
    // and takes the same steps as far as it went (a search resumed after `SearchFrom` starts
    // midway, and its steps would not be those of the search it continues).
    let until = if not_before <= flight.t { until } else { f64::INFINITY };
    let gap = Gap { piston, flight, gravity, radius };
    let t_from = not_before.max(flight.t);
    let m = gravity.abs() + piston.max_accel();

    // Entry into the stroke: h ≥ z − R > 0 until then.
    let above = flight.height(gravity, t_from) - radius;
    let start = if above > 0.0 {
        match first_contact(above, flight.velocity(gravity, t_from), -0.5 * gravity) {
            Some(tau) => t_from + tau,
            None => return (SineContact::Never, work),
        }
    } else {
        t_from
    };
    // Rising at least as fast as the piston ever moves, and never slowed: h' ≥ 0 for ever.
    if gravity <= 0.0 && flight.velocity(gravity, start) >= piston.max_speed() * (1.0 + 4.0 * f64::EPSILON) {
        return (SineContact::Never, work);
    }

    let end = start + SEARCH_PERIODS * piston.period();
    let (h0, d0) = gap.eval(start);
    // `level`: a bracket needs h ≤ level; `floor`: the steps keep h > floor.
    let (mut a, mut ha, mut da, mut level, mut floor);
    let mut resting = false;
    if h0 > SKIN || h0 > 0.0 && d0 < 0.0 {
        (a, ha, da, level, floor) = (start, h0, d0, 0.0, -SKIN);
    } else if d0 < 0.0 {
        return (SineContact::Hit(start), work); // at contact or overlapping by rounding, approaching
    } else if m == 0.0 {
        return (SineContact::Never, work); // h linear and not decreasing
    } else {
        // At contact (within the skin), not approaching: h ≥ h0 up to the vertex of the lower
        // bound. Opened by more than the skin there: the ordinary search; else resting mode.
        a = start + d0 / m;
        (ha, da) = gap.eval(a);
        resting = ha <= SKIN;
        // The sinking stops at −ε (module doc, "The depth stays bounded").
        let base = h0.clamp(-0.5 * SKIN, 0.0);
        (level, floor) = if resting { (base - 0.5 * SKIN, base - SKIN) } else { (0.0, -SKIN) };
    }

    loop {
        if work.steps >= MAX_STEPS {
            return (SineContact::SearchFrom(a), work);
        }
        // Past the disk's pair event, which comes first: most flights end there.
        if a > until {
            return (SineContact::PastUntil(a), work);
        }
        work.steps += 1;
        let tau = lower_bound_root(ha - floor, da, m);
        if !tau.is_finite() {
            return (SineContact::Never, work); // m = 0 and h' ≥ 0: h never decreases
        }
        let mut b = a + tau;
        if b <= a {
            b = a + (a.abs() * f64::EPSILON).max(f64::MIN_POSITIVE); // the next representable time
        }
        let clamped = b >= end;
        if clamped {
            b = end;
        }
        let (hb, db) = gap.eval(b);
        if hb <= level {
            let hit = refine(&gap, level, (a, ha, da), (b, hb, db), &mut work);
            return (SineContact::Hit(hit), work);
        }
        if clamped {
            return (SineContact::SearchFrom(b), work);
        }
        (a, ha, da) = (b, hb, db);
        if resting && ha > SKIN {
            (level, floor, resting) = (0.0, -SKIN, false); // the gap has opened: resting mode ends
        }
    }
}

/// Refines a bracket of h − level: h(lo) > level ≥ h(hi). Returns hi at machine precision.
fn refine(gap: &Gap, level: f64, lo: (f64, f64, f64), hi: (f64, f64, f64), work: &mut SineWork) -> f64 {
    let (mut lo, mut flo, mut dlo) = (lo.0, lo.1 - level, lo.2);
    let (mut hi, mut fhi, mut dhi) = (hi.0, hi.1 - level, hi.2);
    let tol = 4.0 * f64::EPSILON * (hi.abs() + (hi - lo));
    let mut w1 = f64::INFINITY; // the width one iteration ago
    while work.refinements < MAX_REFINE {
        let w = hi - lo;
        if w <= tol {
            break;
        }
        let (x0, f0, d0) = if flo.abs() < fhi.abs() { (lo, flo, dlo) } else { (hi, fhi, dhi) };
        let newton = if d0 != 0.0 { x0 - f0 / d0 } else { f64::NAN };
        // Newton inside the bracket, unless the last iteration did not halve it: then bisect.
        // Newton from one end converges on the root from that side only and would leave the
        // other end where it is; aimed a quarter of the tolerance beyond its estimate, the
        // evaluation lands on the far side once the estimate is that good, and the bracket
        // closes on the next iteration.
        let mut x = if newton > lo && newton < hi && w <= 0.5 * w1 {
            newton + if newton > x0 { 0.25 * tol } else { -0.25 * tol }
        } else {
            0.5 * (lo + hi)
        };
        x = x.clamp(lo + 0.5 * tol, hi - 0.5 * tol);
        let (hx, dx) = gap.eval(x);
        work.refinements += 1;
        if hx - level > 0.0 {
            (lo, flo, dlo) = (x, hx - level, dx);
        } else {
            (hi, fhi, dhi) = (x, hx - level, dx);
        }
        w1 = w;
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waveform_landmarks() {
        let p = SinePiston::new(0.025, 20.0);
        let t = p.period();
        assert!((p.height(0.0) + 0.025).abs() < 1e-15);
        assert!(p.height(0.5 * t).abs() < 1e-15);
        assert!((p.velocity(0.25 * t) - p.max_speed()).abs() < 1e-12);
        assert!((p.max_speed() - PI * 0.025 * 20.0).abs() < 1e-15);
        assert!((p.acceleration(0.0) - p.max_accel()).abs() < 1e-9);
        assert!((p.acceleration(0.5 * t) + p.max_accel()).abs() < 1e-9);
        assert!((p.phase(3.25 * t) - 0.25).abs() < 1e-12);
    }
}
