//! The piston's drive: the waveform a config chose ([`Waveform`]), as one value the engine asks
//! for heights, velocities, phases and contact times without branching on which it is.
//!
//! How it works:
//! - [`Drive::TwoParabola`] is the paper's piston ([`Piston`], SPEC §1): a quadratic in time on
//!   each half period, so a contact is a root of a quadratic, searched segment by segment,
//!   [`SEGMENTS_PER_SEARCH`] half-periods per prediction (`toi::toi_disk_piston`).
//! - [`Drive::Sine`] is z_p(t) = −(A/2)(1 + cos 2πft) ([`SinePiston`], SPEC §6): a contact is
//!   the first root of a smooth gap, bracketed from the bound on its second derivative and
//!   refined to machine precision (`sine::toi_disk_sine`), with its own cap on the work per
//!   prediction.
//! - Both are 0 at their highest point and −A at t = 0, so the lid height, the phase (t f mod 1)
//!   and the box's extent are the same for either.
//! - [`Drive::contact`] answers one [`PistonQuery`] for either with a [`PistonContact`]: a
//!   contact, a time to search again from (the engine's `PistonSearch` event), or never.
//! - [`Drive::max_depth`] is how far below the surface a disk may lie: 0 for the parabolas,
//!   whose roots are closed-form, 1.5 [`SKIN`] for the sine, whose predictor may step over dips
//!   shallower than the skin, reports a disk resting on the surface once it has sunk half of
//!   it, and never lets one sink deeper than 1.5 skins (`sine` module doc, "The depth stays
//!   bounded"). `check()` allows that depth, and nothing else, on the sine.

use crate::config::Waveform;
use crate::piston::Piston;
use crate::sine::{toi_disk_sine, SineContact, SinePiston, SKIN};
use crate::toi::{toi_disk_piston, PistonContact, PistonQuery};

/// Half-periods the two-parabola predictor searches before handing over to a `PistonSearch`
/// event.
pub const SEGMENTS_PER_SEARCH: u32 = 8;

/// A moving piston on either waveform; heights along +z, in [−A, 0].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// The two joined parabolas.
    TwoParabola(Piston),
    /// The sinusoid.
    Sine(SinePiston),
}

impl Drive {
    /// The drive of `waveform` with peak-to-peak `amplitude` [m] at `frequency` [Hz] (> 0).
    pub fn new(waveform: Waveform, amplitude: f64, frequency: f64) -> Self {
        match waveform {
            Waveform::TwoParabola => Drive::TwoParabola(Piston::new(amplitude, frequency)),
            Waveform::Sine => Drive::Sine(SinePiston::new(amplitude, frequency)),
        }
    }

    /// Its waveform.
    pub fn waveform(&self) -> Waveform {
        match self {
            Drive::TwoParabola(_) => Waveform::TwoParabola,
            Drive::Sine(_) => Waveform::Sine,
        }
    }

    /// Piston height at time `t` [m].
    #[inline]
    pub fn height(&self, t: f64) -> f64 {
        match self {
            Drive::TwoParabola(p) => p.height(t),
            Drive::Sine(p) => p.height(t),
        }
    }

    /// Piston velocity at time `t` [m/s].
    #[inline]
    pub fn velocity(&self, t: f64) -> f64 {
        match self {
            Drive::TwoParabola(p) => p.velocity(t),
            Drive::Sine(p) => p.velocity(t),
        }
    }

    /// Drive phase t f mod 1 in [0, 1): 0 at the lowest point, ½ at the highest.
    #[inline]
    pub fn phase(&self, t: f64) -> f64 {
        match self {
            Drive::TwoParabola(p) => p.phase(t),
            Drive::Sine(p) => p.phase(t),
        }
    }

    /// Period T = 1/f [s].
    pub fn period(&self) -> f64 {
        match self {
            Drive::TwoParabola(p) => p.period(),
            Drive::Sine(p) => p.period(),
        }
    }

    /// Peak speed V [m/s]: 4 A f (parabolas), π A f (sine).
    pub fn max_speed(&self) -> f64 {
        match self {
            Drive::TwoParabola(p) => p.max_speed(),
            Drive::Sine(p) => p.max_speed(),
        }
    }

    /// Peak acceleration Γ g [m/s²]: 16 A f² (parabolas), (A/2)(2πf)² (sine).
    pub fn max_accel(&self) -> f64 {
        match self {
            Drive::TwoParabola(p) => p.max_accel(),
            Drive::Sine(p) => p.max_accel(),
        }
    }

    /// How far below the surface [m] a disk may lie (module doc).
    #[inline]
    pub fn max_depth(&self) -> f64 {
        match self {
            Drive::TwoParabola(_) => 0.0,
            Drive::Sine(_) => 1.5 * SKIN,
        }
    }

    /// The first contact of the disk `q` describes with this piston.
    #[inline]
    pub fn contact(&self, q: &PistonQuery) -> PistonContact {
        match self {
            Drive::TwoParabola(p) => toi_disk_piston(p, q, SEGMENTS_PER_SEARCH),
            Drive::Sine(p) => match toi_disk_sine(p, q) {
                SineContact::Hit(t) => PistonContact::At(t),
                SineContact::SearchFrom(t) => PistonContact::SearchAgainAt(t),
                SineContact::PastUntil(t) => PistonContact::PastPairEvent(t),
                SineContact::Never => PistonContact::Never,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::toi::Flight;

    #[test]
    fn both_waveforms_share_their_landmarks_and_differ_in_their_peaks() {
        let (a, f) = (0.025, 20.0);
        let (two, sine) = (Drive::new(Waveform::TwoParabola, a, f), Drive::new(Waveform::Sine, a, f));
        for d in [two, sine] {
            assert!((d.height(0.0) + a).abs() < 1e-15, "{:?}", d.waveform());
            assert!(d.height(0.5 / f).abs() < 1e-15, "{:?}", d.waveform());
            assert!((d.phase(3.25 / f) - 0.25).abs() < 1e-12);
            assert!((d.velocity(0.25 / f) - d.max_speed()).abs() < 1e-12);
            assert_eq!(d.period(), 1.0 / f);
        }
        assert!((two.max_speed() - 4.0 * a * f).abs() < 1e-15);
        assert!((sine.max_speed() - std::f64::consts::PI * a * f).abs() < 1e-15);
        assert_eq!((two.max_depth(), sine.max_depth()), (0.0, 1.5 * SKIN));
    }

    #[test]
    fn a_falling_disk_meets_either_piston_where_its_own_predictor_says() {
        let q =
            PistonQuery { flight: Flight { t: 0.0, z: 0.01, vz: 0.0 }, gravity: 9.8, radius: 0.001, not_before: 0.0, until: f64::INFINITY };
        let (two, sine) = (Piston::new(0.025, 20.0), SinePiston::new(0.025, 20.0));
        assert_eq!(Drive::TwoParabola(two).contact(&q), toi_disk_piston(&two, &q, SEGMENTS_PER_SEARCH));
        let PistonContact::At(t) = Drive::Sine(sine).contact(&q) else { panic!("no contact with the sine") };
        assert_eq!(toi_disk_sine(&sine, &q), SineContact::Hit(t));
        // At contact: the centre one radius above the surface.
        assert!((q.flight.height(9.8, t) - q.radius - sine.height(t)).abs() < 1e-15);
    }
}
