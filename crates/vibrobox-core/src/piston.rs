//! The piston: two parabolas joined into a nearly sinusoidal drive (paper Sec. II B, SPEC §1).
//!
//! How it works:
//! - t = 0 is the piston's lowest point; z is measured from its highest position, so the
//!   surface lies in [−A, 0] (A = peak-to-peak amplitude).
//! - Time is cut into half-period *segments* of length 2 t0, t0 = T/4. Segment k spans
//!   [(2k − 1) t0, (2k + 1) t0] and is centred on t_k = 2 k t0. On even k the piston sits on the
//!   bottom parabola z = (a/2)(t − t_k)² − A (acceleration +a), on odd k on the top parabola
//!   z = −(a/2)(t − t_k)² (acceleration −a), with a = A/t0² = 16 A f².
//! - Position and velocity are continuous at the joins; |velocity| peaks at V = A/t0 = 4 A f.
//! - Inside one segment the piston is a quadratic in time, so a disk's gap to it is a quadratic
//!   too: `toi_disk_piston` solves segment by segment.

/// A piston moving on the two-parabola waveform; amplitude 0 gives a static floor at z = 0.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Piston {
    /// Peak-to-peak amplitude A [m].
    pub amplitude: f64,
    /// Drive frequency f [Hz].
    pub frequency: f64,
    /// Quarter period t0 = 1/(4f) [s].
    t0: f64,
    /// Acceleration magnitude a = A / t0² [m/s²].
    accel: f64,
}

/// One half-period of the piston's motion, on which it is a single parabola.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Segment index k: even for the bottom parabola, odd for the top one.
    pub index: i64,
    /// Start time (2k − 1) t0 [s].
    pub start: f64,
    /// End time (2k + 1) t0 [s].
    pub end: f64,
    /// Centre time 2 k t0 [s].
    pub centre: f64,
    /// Piston height at the centre [m]: −A (bottom) or 0 (top).
    pub centre_height: f64,
    /// Signed acceleration on this segment [m/s²].
    pub accel: f64,
}

impl Segment {
    /// Piston height at time `t` inside this segment [m].
    #[inline]
    pub fn height(&self, t: f64) -> f64 {
        let s = t - self.centre;
        self.centre_height + 0.5 * self.accel * s * s
    }

    /// Piston velocity at time `t` inside this segment [m/s].
    #[inline]
    pub fn velocity(&self, t: f64) -> f64 {
        self.accel * (t - self.centre)
    }
}

impl Piston {
    /// A piston of peak-to-peak `amplitude` [m] driven at `frequency` [Hz] (> 0 when amplitude > 0).
    pub fn new(amplitude: f64, frequency: f64) -> Self {
        let t0 = 0.25 / frequency;
        Piston { amplitude, frequency, t0, accel: amplitude / (t0 * t0) }
    }

    /// Period T = 1/f [s].
    pub fn period(&self) -> f64 {
        4.0 * self.t0
    }

    /// Maximum speed V = 4 A f [m/s].
    pub fn max_speed(&self) -> f64 {
        self.amplitude / self.t0
    }

    /// Maximum acceleration Γ g = 16 A f² [m/s²].
    pub fn max_accel(&self) -> f64 {
        self.accel
    }

    /// The segment with index k.
    #[inline]
    pub fn segment(&self, k: i64) -> Segment {
        let t0 = self.t0;
        let bottom = k.rem_euclid(2) == 0;
        Segment {
            index: k,
            start: (2 * k - 1) as f64 * t0,
            end: (2 * k + 1) as f64 * t0,
            centre: (2 * k) as f64 * t0,
            centre_height: if bottom { -self.amplitude } else { 0.0 },
            accel: if bottom { self.accel } else { -self.accel },
        }
    }

    /// The segment containing time `t` (the later one at a join).
    #[inline]
    pub fn segment_at(&self, t: f64) -> Segment {
        let k = ((t + self.t0) / (2.0 * self.t0)).floor() as i64;
        let s = self.segment(k);
        // Rounding in the division can land one segment off at a join: correct it.
        if t < s.start {
            self.segment(k - 1)
        } else if t >= s.end {
            self.segment(k + 1)
        } else {
            s
        }
    }

    /// Piston height at time `t` [m].
    #[inline]
    pub fn height(&self, t: f64) -> f64 {
        self.segment_at(t).height(t)
    }

    /// Piston velocity at time `t` [m/s].
    #[inline]
    pub fn velocity(&self, t: f64) -> f64 {
        self.segment_at(t).velocity(t)
    }

    /// Drive phase in [0, 1): 0 at the lowest point, ½ at the highest.
    #[inline]
    pub fn phase(&self, t: f64) -> f64 {
        let p = t * self.frequency;
        p - p.floor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waveform_matches_spec_landmarks() {
        let p = Piston::new(0.025, 20.0);
        let t = p.period();
        assert!((p.height(0.0) + 0.025).abs() < 1e-15);
        assert!(p.height(0.5 * t).abs() < 1e-15);
        assert!((p.velocity(0.25 * t) - 4.0 * 0.025 * 20.0).abs() < 1e-12);
        assert!((p.velocity(0.75 * t) + 4.0 * 0.025 * 20.0).abs() < 1e-12);
        assert!((p.max_accel() - 16.0 * 0.025 * 400.0).abs() < 1e-9);
        // Continuity at a join, from both sides.
        let j = 0.25 * t;
        let (a, b) = (p.segment(0), p.segment(1));
        assert!((a.height(j) - b.height(j)).abs() < 1e-15);
        assert!((a.velocity(j) - b.velocity(j)).abs() < 1e-12);
        assert!((p.height(7.0 * t + 0.3 * t) - p.height(0.3 * t)).abs() < 1e-12);
    }
}
