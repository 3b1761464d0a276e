//! Velocity distributions: normalised histograms of every velocity component (vx, vz; vy in
//! 3D) and of the speed |v|, over the whole box and in equal height bands, time-averaged over
//! the measurement; and the moments behind each component's kurtosis and the Sonine
//! coefficient a₂, with block errors.
//!
//! How it works:
//! - It is fed at the sample events (uniform in time), so P(v) = ⟨Σ_i δ(v − v_i(t))⟩_t /
//!   ⟨N(t)⟩_t, summed over the particles of the box or of a band: a time average, never an
//!   average over collisions. A band's distribution weights each sample by the particles it
//!   then holds.
//! - The bins are fixed once, at the first sample of the measurement, from the spread the
//!   warm-up measured over the samples of its second half (its first half is the transient
//!   from the initial state; without warm-up samples, from that first sample): s_k = the rms
//!   of component k about its mean ū_k. Component k is binned over ū_k ± 8 s_k
//!   ([`RANGE_IN_SPREADS`]), the speed over [0, |ū| + 8 max_k s_k], each in `bins` equal bins,
//!   the bands sharing the box's bins. (A component without spread takes the widest one;
//!   with no spread at all, every particle moving alike, the rms speed is the scale; while
//!   nothing has moved, the measured samples join the spread until something does, and are
//!   counted outside.) A value outside is counted in `outside`, never dropped silently; a
//!   density is count / (all samples × bin width), so Σ density × width = 1 − outside /
//!   samples, which is 1 unless something fell outside (for a Maxwellian, 8 s is beyond any
//!   run's reach).
//! - The moments are summed about the reference velocity ū (fixed with the bins; it only
//!   avoids cancellation) per block of the measurement window, and the summary's values are
//!   computed about the time-averaged mean velocity u of the whole window, c = v − u:
//!   kurtosis_k = ⟨c_k⁴⟩ / ⟨c_k²⟩² (3 for a Maxwellian), and
//!   a₂ = d/(d + 2) ⟨|c|⁴⟩ / ⟨|c|²⟩² − 1 (0 for a Maxwellian: in d dimensions
//!   ⟨|c|²⟩ = d σ², ⟨|c|⁴⟩ = d(d + 2) σ⁴; so a₂ = ⟨|c|⁴⟩/(2⟨|c|²⟩²) − 1 in 2D and
//!   3⟨|c|⁴⟩/(5⟨|c|²⟩²) − 1 in 3D), the first Sonine correction of the distribution
//!   (van Noije & Ernst 1998). Their errors are the jackknife over blocks ([`BlockTable`]).

use crate::blocks::BlockTable;
use crate::vector::Vector;
use serde::{Deserialize, Serialize};

/// Half-width of a component's histogram range, in units of its measured spread s_k.
pub const RANGE_IN_SPREADS: f64 = 8.0;

/// The summary values this observer adds (2D: no `kurtosis_vy`).
pub const SUMMARY_NAMES: [&str; 4] = ["kurtosis_vx", "kurtosis_vy", "kurtosis_vz", "sonine_a2"];

/// The histogrammed variables of a box of `dims` dimensions, in order: the components (z last),
/// then the speed.
pub fn variables(dims: usize) -> &'static [&'static str] {
    if dims == 3 {
        &["vx", "vy", "vz", "speed"]
    } else {
        &["vx", "vz", "speed"]
    }
}

/// The velocity histograms and moments of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityHistograms {
    dims: usize,
    bins: usize,
    bands: usize,
    z_lo: f64,
    band_h: f64,
    period_z: Option<f64>,
    /// Samples from this time on (the second half of the warm-up) measure the spread.
    scale_from: f64,
    scale_n: f64,
    scale_sum: Vec<f64>,
    scale_sq: Vec<f64>,
    /// The reference velocity ū the moments are summed about; fixed at the first measured
    /// sample.
    reference: Option<Vec<f64>>,
    /// [lo, hi) of each variable's bins; fixed at the first measured sample with a spread.
    ranges: Option<Vec<(f64, f64)>>,
    /// Counts per [group][variable][bin]; group 0 is the whole box, 1..=bands the bands.
    counts: Vec<f64>,
    /// Values outside the range, per [group][variable].
    outside: Vec<f64>,
    /// Particle-samples per group.
    group_samples: Vec<f64>,
    /// Σ x, Σ x², Σ x³, Σ x⁴ per [group][variable], x about the reference (the speed as is).
    group_sums: Vec<f64>,
    /// Per block: n, Σc_k, Σc_k c_l (k ≤ l), Σc_k³, Σc_k⁴, Σ|c|² c_k, Σ|c|⁴, c = v − ū.
    moments: BlockTable,
}

/// The histograms as long-form columns, one row per (group, variable, bin).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VelocityTable {
    /// −1 for the whole box, else the height band (0 = lowest).
    pub band: Vec<i64>,
    /// Bottom of the group's height range [m].
    pub z_min: Vec<f64>,
    /// Top of the group's height range [m].
    pub z_max: Vec<f64>,
    /// "vx", "vy" (3D), "vz" or "speed".
    pub component: Vec<&'static str>,
    /// Lower edge of the bin [m/s].
    pub v_lo: Vec<f64>,
    /// Upper edge of the bin [m/s].
    pub v_hi: Vec<f64>,
    /// Bin centre [m/s].
    pub v: Vec<f64>,
    /// Probability density: count / (samples × bin width) [s/m].
    pub density: Vec<f64>,
    /// Particle-samples in the bin.
    pub count: Vec<u64>,
    /// Particle-samples of the group (every bin of the group has the same).
    pub samples: Vec<u64>,
    /// Particle-samples of the group outside the range of its bins.
    pub outside: Vec<u64>,
    /// The group's mean of the variable [m/s].
    pub mean: Vec<f64>,
    /// The group's variance of the variable about its mean [m²/s²].
    pub variance: Vec<f64>,
    /// The group's kurtosis ⟨(x − x̄)⁴⟩ / ⟨(x − x̄)²⟩².
    pub kurtosis: Vec<f64>,
}

impl VelocityHistograms {
    /// Histograms of a `dims`-dimensional box with `bins` bins per variable and `bands` equal
    /// height bands over [z_lo, z_hi] (heights wrapped into it when the box is periodic in z,
    /// with period `period_z`), moments in `blocks` blocks; the spread is measured from
    /// `scale_from` on.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dims: usize,
        bins: usize,
        bands: usize,
        z_lo: f64,
        z_hi: f64,
        period_z: Option<f64>,
        blocks: usize,
        scale_from: f64,
    ) -> Self {
        let vars = dims + 1;
        let groups = bands + 1;
        VelocityHistograms {
            dims,
            bins,
            bands,
            z_lo,
            band_h: (z_hi - z_lo) / bands as f64,
            period_z,
            scale_from,
            scale_n: 0.0,
            scale_sum: vec![0.0; dims],
            scale_sq: vec![0.0; dims],
            reference: None,
            ranges: None,
            counts: vec![0.0; groups * vars * bins],
            outside: vec![0.0; groups * vars],
            group_samples: vec![0.0; groups],
            group_sums: vec![0.0; groups * vars * 4],
            moments: BlockTable::new(blocks, moments_width(dims)),
        }
    }

    /// Moves the top of the height bands to `z_hi` [m], the bands the same in number (before
    /// any measured sample: the open top's range is fixed at the first one).
    pub fn set_height_range(&mut self, z_hi: f64) {
        self.band_h = (z_hi - self.z_lo) / self.bands as f64;
    }

    /// Number of dimensions.
    pub fn dimensions(&self) -> usize {
        self.dims
    }

    /// Feeds one sample at time `t`: every particle's (position, velocity). `block` is the
    /// block of the measurement window the sample falls in (None during the warm-up, when
    /// only the spread is measured).
    pub fn sample<V: Vector, I>(&mut self, t: f64, block: Option<usize>, states: I)
    where
        I: Iterator<Item = (V, V)> + Clone,
    {
        debug_assert_eq!(V::DIM, self.dims);
        let Some(block) = block else {
            if self.ranges.is_none() && t >= self.scale_from {
                self.measure_spread(states.clone());
            }
            return;
        };
        if self.ranges.is_none() {
            // Without warm-up samples the first measured one sets the scale; while nothing
            // has moved, every measured sample joins the spread until something does.
            let first = self.scale_n == 0.0;
            if first {
                self.measure_spread(states.clone());
            }
            if self.reference.is_none() {
                let n = self.scale_n;
                self.reference = Some(self.scale_sum.iter().map(|s| s / n).collect());
            }
            self.ranges = self.fix_ranges();
            if self.ranges.is_none() && !first {
                self.measure_spread(states.clone());
                self.ranges = self.fix_ranges();
            }
        }
        let d = self.dims;
        let vars = d + 1;
        let reference = self.reference.clone().expect("set above");
        let mut c = [0.0f64; 3];
        for (p, v) in states {
            let mut c2 = 0.0;
            for k in 0..d {
                c[k] = v.axis(k) - reference[k];
                c2 += c[k] * c[k];
            }
            let m = self.moments.block_mut(block);
            m[0] += 1.0;
            let mut at = 1;
            for k in 0..d {
                m[at + k] += c[k];
            }
            at += d;
            for k in 0..d {
                for l in k..d {
                    m[at] += c[k] * c[l];
                    at += 1;
                }
            }
            for k in 0..d {
                m[at + k] += c[k] * c[k] * c[k];
                m[at + d + k] += c[k] * c[k] * c[k] * c[k];
                m[at + 2 * d + k] += c2 * c[k];
            }
            m[at + 3 * d] += c2 * c2;
            // The variables as histogrammed: components about the reference, the speed as is.
            let speed = v.norm();
            let mut x = [0.0f64; 4];
            x[..d].copy_from_slice(&c[..d]);
            x[d] = speed;
            let z = match self.period_z {
                Some(h) => crate::engine::wrap(p.z(), h),
                None => p.z(),
            };
            let band = ((z - self.z_lo) / self.band_h).floor();
            let groups: [Option<usize>; 2] = [Some(0), (band >= 0.0 && band < self.bands as f64).then(|| band as usize + 1)];
            for g in groups.into_iter().flatten() {
                self.group_samples[g] += 1.0;
                for (var, &xv) in x[..vars].iter().enumerate() {
                    let s = &mut self.group_sums[(g * vars + var) * 4..(g * vars + var + 1) * 4];
                    let x2 = xv * xv;
                    s[0] += xv;
                    s[1] += x2;
                    s[2] += x2 * xv;
                    s[3] += x2 * x2;
                    let value = if var < d { xv + reference[var] } else { xv };
                    match self.bin_of(var, value) {
                        Some(b) => self.counts[(g * vars + var) * self.bins + b] += 1.0,
                        None => self.outside[g * vars + var] += 1.0,
                    }
                }
            }
        }
    }

    /// Adds one sample's velocities to the spread the bins are scaled by.
    fn measure_spread<V: Vector>(&mut self, states: impl Iterator<Item = (V, V)>) {
        for (_, v) in states {
            self.scale_n += 1.0;
            for k in 0..self.dims {
                self.scale_sum[k] += v.axis(k);
                self.scale_sq[k] += v.axis(k) * v.axis(k);
            }
        }
    }

    /// The bins from the spread measured so far, or None while nothing has moved.
    fn fix_ranges(&self) -> Option<Vec<(f64, f64)>> {
        let n = self.scale_n;
        if n <= 0.0 {
            return None;
        }
        let mean: Vec<f64> = self.scale_sum.iter().map(|s| s / n).collect();
        let rms = (self.scale_sq.iter().sum::<f64>() / n).sqrt();
        // A variance below 1e-12 of the mean square is rounding, not spread: every particle
        // moved alike (one disk, or a bed thrown as a whole). Then the rms speed sets the scale.
        let spread: Vec<f64> = self
            .scale_sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| if q / n - m * m > 1e-12 * q / n { (q / n - m * m).sqrt() } else { 0.0 })
            .collect();
        let widest = spread.iter().cloned().fold(0.0, f64::max);
        let widest = if widest > 0.0 { widest } else { rms };
        if !(widest > 0.0 && widest.is_finite()) {
            return None;
        }
        let mut ranges: Vec<(f64, f64)> = mean
            .iter()
            .zip(&spread)
            .map(|(m, s)| {
                // A component that did not move yet (all of it along the others) takes the
                // widest spread.
                let h = RANGE_IN_SPREADS * if *s > 0.0 { *s } else { widest };
                (m - h, m + h)
            })
            .collect();
        let drift = mean.iter().map(|m| m * m).sum::<f64>().sqrt();
        ranges.push((0.0, drift + RANGE_IN_SPREADS * widest));
        Some(ranges)
    }

    #[inline]
    fn bin_of(&self, var: usize, x: f64) -> Option<usize> {
        let (lo, hi) = self.ranges.as_ref()?[var];
        if !(x >= lo && x < hi) {
            return None;
        }
        let b = ((x - lo) / (hi - lo) * self.bins as f64) as usize;
        Some(b.min(self.bins - 1))
    }

    /// The summary values ([`SUMMARY_NAMES`], without `kurtosis_vy` in 2D) with the jackknife
    /// errors over the first `done` (completed) blocks, as (name, value, error).
    pub fn summary(&self, done: usize) -> Vec<(&'static str, f64, f64)> {
        let d = self.dims;
        let (values, errs) = self.moments.estimate(done, |s| moment_ratios(d, s));
        let names: Vec<&'static str> = if d == 3 { SUMMARY_NAMES.to_vec() } else { vec!["kurtosis_vx", "kurtosis_vz", "sonine_a2"] };
        names.into_iter().zip(values).zip(errs).map(|((n, v), e)| (n, v, e)).collect()
    }

    /// The histograms as a long-form table (bands from the bottom; group −1 the whole box).
    pub fn table(&self) -> VelocityTable {
        let d = self.dims;
        let vars = d + 1;
        let names = variables(d);
        let mut t = VelocityTable::default();
        let z_hi = self.z_lo + self.band_h * self.bands as f64;
        for g in 0..=self.bands {
            let (band, z0, z1) = if g == 0 {
                (-1, self.z_lo, z_hi)
            } else {
                ((g - 1) as i64, self.z_lo + (g - 1) as f64 * self.band_h, self.z_lo + g as f64 * self.band_h)
            };
            let samples = self.group_samples[g];
            for (var, &name) in names.iter().enumerate() {
                let s = &self.group_sums[(g * vars + var) * 4..(g * vars + var + 1) * 4];
                let shift = if var < d { self.reference.as_ref().map_or(0.0, |r| r[var]) } else { 0.0 };
                let (mean, variance, kurtosis) = central_moments(samples, s);
                let (lo, hi) = self.ranges.as_ref().map_or((f64::NAN, f64::NAN), |r| r[var]);
                let w = (hi - lo) / self.bins as f64;
                for b in 0..self.bins {
                    let count = self.counts[(g * vars + var) * self.bins + b];
                    let v_lo = lo + b as f64 * w;
                    t.band.push(band);
                    t.z_min.push(z0);
                    t.z_max.push(z1);
                    t.component.push(name);
                    t.v_lo.push(v_lo);
                    t.v_hi.push(if b + 1 == self.bins { hi } else { lo + (b + 1) as f64 * w });
                    t.v.push(v_lo + 0.5 * w);
                    t.density.push(count / (samples * w));
                    t.count.push(count as u64);
                    t.samples.push(samples as u64);
                    t.outside.push(self.outside[g * vars + var] as u64);
                    t.mean.push(mean + shift);
                    t.variance.push(variance);
                    t.kurtosis.push(kurtosis);
                }
            }
        }
        t
    }

    /// Whether this observer (read from a checkpoint) has the shape of `fresh`, the one the
    /// config builds.
    pub fn check_shape(&self, fresh: &VelocityHistograms) -> Result<(), String> {
        let what = "velocity histograms";
        for (name, a, b) in
            [("z_lo", self.z_lo, fresh.z_lo), ("band_h", self.band_h, fresh.band_h), ("scale_from", self.scale_from, fresh.scale_from)]
        {
            if a.to_bits() != b.to_bits() {
                return Err(format!("{what}: {name} = {a}, the config gives {b}"));
            }
        }
        if (self.dims, self.bins, self.bands, self.period_z.map(f64::to_bits))
            != (fresh.dims, fresh.bins, fresh.bands, fresh.period_z.map(f64::to_bits))
        {
            return Err(format!("{what}: dimensions, bins or bands differ from the config's"));
        }
        for (name, a, b) in [
            ("scale_sum", self.scale_sum.len(), fresh.scale_sum.len()),
            ("scale_sq", self.scale_sq.len(), fresh.scale_sq.len()),
            ("counts", self.counts.len(), fresh.counts.len()),
            ("outside", self.outside.len(), fresh.outside.len()),
            ("group_samples", self.group_samples.len(), fresh.group_samples.len()),
            ("group_sums", self.group_sums.len(), fresh.group_sums.len()),
        ] {
            if a != b {
                return Err(format!("{what}: {name} has {a} entries, the config gives {b}"));
            }
        }
        if let Some(r) = &self.reference {
            if r.len() != self.dims || r.iter().any(|x| !x.is_finite()) {
                return Err(format!("{what}: the reference velocity is not {} finite components", self.dims));
            }
        }
        if let Some(r) = &self.ranges {
            if r.len() != self.dims + 1 || r.iter().any(|(lo, hi)| !(lo.is_finite() && hi.is_finite() && lo < hi)) {
                return Err(format!("{what}: the bin ranges are not {} finite intervals", self.dims + 1));
            }
        }
        self.moments.check_shape(&fresh.moments, what)
    }

    /// Bytes of memory held.
    pub fn memory_bytes(&self) -> usize {
        8 * (self.counts.capacity() + self.outside.capacity() + self.group_samples.capacity() + self.group_sums.capacity())
            + self.moments.memory_bytes()
    }
}

/// Numbers per block of the moments in `dims` dimensions.
fn moments_width(dims: usize) -> usize {
    1 + dims + dims * (dims + 1) / 2 + 3 * dims + 1
}

/// Mean, variance and kurtosis from n and the power sums Σx, Σx², Σx³, Σx⁴ (NaN without
/// samples or spread).
fn central_moments(n: f64, s: &[f64]) -> (f64, f64, f64) {
    let m = s[0] / n;
    let var = s[1] / n - m * m;
    let mu4 = s[3] / n - 4.0 * m * s[2] / n + 6.0 * m * m * s[1] / n - 3.0 * m * m * m * m;
    (m, var, mu4 / (var * var))
}

/// The kurtosis of each component and a₂ from one row of moment sums about ū (see the module
/// doc), about the mean velocity u those sums give.
fn moment_ratios(d: usize, s: &[f64]) -> Vec<f64> {
    let n = s[0];
    let sum1 = &s[1..1 + d];
    let second = &s[1 + d..1 + d + d * (d + 1) / 2];
    let at = 1 + d + d * (d + 1) / 2;
    let (cube, fourth, energy_flux, c4) = (&s[at..at + d], &s[at + d..at + 2 * d], &s[at + 2 * d..at + 3 * d], s[at + 3 * d]);
    let pair = |k: usize, l: usize| {
        let (k, l) = (k.min(l), k.max(l));
        // Row-major upper triangle: row k starts after Σ_{j<k} (d − j) = k(2d − k + 1)/2.
        second[k * (2 * d - k + 1) / 2 + l - k]
    };
    let mut out = Vec::with_capacity(d + 1);
    let m: Vec<f64> = sum1.iter().map(|x| x / n).collect();
    for k in 0..d {
        let (mk, s2) = (m[k], pair(k, k));
        let var = s2 / n - mk * mk;
        let mu4 = fourth[k] / n - 4.0 * mk * cube[k] / n + 6.0 * mk * mk * s2 / n - 3.0 * mk.powi(4);
        out.push(mu4 / (var * var));
    }
    // Σ|c'|² and Σ|c'|⁴ about u, from the sums about ū (c' = c − m).
    let a: f64 = (0..d).map(|k| pair(k, k)).sum();
    let msq: f64 = m.iter().map(|x| x * x).sum();
    let mcc: f64 = (0..d).flat_map(|k| (0..d).map(move |l| (k, l))).map(|(k, l)| m[k] * m[l] * pair(k, l)).sum();
    let flux: f64 = (0..d).map(|k| m[k] * energy_flux[k]).sum();
    let sq = a - n * msq;
    let quart = c4 + 4.0 * mcc - 3.0 * n * msq * msq - 4.0 * flux + 2.0 * msq * a;
    let ratio = (quart / n) / ((sq / n) * (sq / n));
    let df = d as f64;
    out.push(df / (df + 2.0) * ratio - 1.0);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vec2::Vec2;
    use crate::vector::Vec3;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// A standard normal number (Box–Muller).
    fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
        let u: f64 = 1.0 - rng.random::<f64>();
        let v: f64 = rng.random::<f64>();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    fn vector<V: Vector>(c: &[f64]) -> V {
        let mut v = V::ZERO;
        for (k, x) in c.iter().enumerate() {
            *v.axis_mut(k) = *x;
        }
        v
    }

    /// Feeds `warmup` samples (block None) and then `samples` samples spread over `blocks`
    /// blocks, of `n` particles each with velocity `draw(rng)` at heights uniform in [0, 1);
    /// returns the observer and every measured velocity.
    fn feed<V: Vector>(
        blocks: usize,
        warmup: usize,
        samples: usize,
        n: usize,
        mut draw: impl FnMut(&mut Xoshiro256PlusPlus, bool) -> Vec<f64>,
    ) -> (VelocityHistograms, Vec<Vec<f64>>) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut h = VelocityHistograms::new(V::DIM, 160, 4, 0.0, 1.0, None, blocks, 0.0);
        let mut seen = Vec::new();
        for s in 0..warmup + samples {
            let measuring = s >= warmup;
            let states: Vec<(V, V)> = (0..n)
                .map(|_| {
                    let z = rng.random::<f64>();
                    let mut p = vec![0.5; V::DIM];
                    p[V::DIM - 1] = z;
                    (vector::<V>(&p), vector::<V>(&draw(&mut rng, measuring)))
                })
                .collect();
            if measuring {
                seen.extend(states.iter().map(|(_, v)| (0..V::DIM).map(|k| v.axis(k)).collect::<Vec<f64>>()));
            }
            let block = measuring.then(|| (s - warmup) * blocks / samples);
            h.sample(s as f64, block, states.iter().copied());
        }
        (h, seen)
    }

    fn value(h: &VelocityHistograms, name: &str, blocks: usize) -> (f64, f64) {
        let (_, v, e) = h.summary(blocks).into_iter().find(|(n, _, _)| *n == name).unwrap_or_else(|| panic!("no {name}"));
        (v, e)
    }

    /// Kurtosis and a₂ computed directly, in two passes over the stored velocities.
    fn direct(seen: &[Vec<f64>]) -> (Vec<f64>, f64) {
        let d = seen[0].len();
        let n = seen.len() as f64;
        let u: Vec<f64> = (0..d).map(|k| seen.iter().map(|v| v[k]).sum::<f64>() / n).collect();
        let kurt = (0..d)
            .map(|k| {
                let m2 = seen.iter().map(|v| (v[k] - u[k]).powi(2)).sum::<f64>() / n;
                let m4 = seen.iter().map(|v| (v[k] - u[k]).powi(4)).sum::<f64>() / n;
                m4 / (m2 * m2)
            })
            .collect();
        let c2: Vec<f64> = seen.iter().map(|v| (0..d).map(|k| (v[k] - u[k]).powi(2)).sum::<f64>()).collect();
        let m2 = c2.iter().sum::<f64>() / n;
        let m4 = c2.iter().map(|x| x * x).sum::<f64>() / n;
        (kurt, d as f64 / (d as f64 + 2.0) * m4 / (m2 * m2) - 1.0)
    }

    /// A Maxwellian of σ = 0.3 m/s drifting at (0.5, …, −0.2) m/s.
    fn maxwellian(d: usize) -> impl FnMut(&mut Xoshiro256PlusPlus, bool) -> Vec<f64> {
        move |rng, _| (0..d).map(|k| 0.3 * gauss(rng) + if k == 0 { 0.5 } else { -0.2 }).collect()
    }

    fn check_maxwellian<V: Vector>() {
        // Reference: a Maxwellian has kurtosis 3 in every component and a₂ = 0. Tolerance:
        // 3 jackknife errors, and the errors themselves near the Gaussian sample-kurtosis
        // error √(24/n) (within a factor 1.5: 20 blocks estimate it to about 16 %).
        let (blocks, n, samples) = (20, 200, 400);
        let (h, seen) = feed::<V>(blocks, 10, samples, n, maxwellian(V::DIM));
        let count = (n * samples) as f64;
        let names: Vec<&str> =
            if V::DIM == 3 { vec!["kurtosis_vx", "kurtosis_vy", "kurtosis_vz"] } else { vec!["kurtosis_vx", "kurtosis_vz"] };
        let (kurt, a2) = direct(&seen);
        for (k, name) in names.iter().enumerate() {
            let (v, e) = value(&h, name, blocks);
            assert!((v - 3.0).abs() < 3.0 * e, "{name} = {v} ± {e}");
            let gaussian_err = (24.0 / count).sqrt();
            assert!(e > gaussian_err / 1.5 && e < gaussian_err * 1.5, "{name} error {e}, Gaussian {gaussian_err}");
            assert!((v - kurt[k]).abs() < 1e-9 * v, "{name} = {v}, two-pass {}", kurt[k]);
        }
        let (v, e) = value(&h, "sonine_a2", blocks);
        assert!(v.abs() < 3.0 * e && e.is_finite(), "a2 = {v} ± {e}");
        assert!((v - a2).abs() < 1e-9, "a2 = {v}, two-pass {a2}");
        // Every histogram integrates to one (nothing lies beyond 8 σ here).
        let t = h.table();
        for band in -1..4 {
            for &var in variables(V::DIM) {
                let rows: Vec<usize> = (0..t.band.len()).filter(|&r| t.band[r] == band && t.component[r] == var).collect();
                assert_eq!(rows.len(), 160);
                assert_eq!(t.outside[rows[0]], 0, "{band} {var}");
                let integral: f64 = rows.iter().map(|&r| t.density[r] * (t.v_hi[r] - t.v_lo[r])).sum();
                assert!((integral - 1.0).abs() < 1e-12, "{band} {var}: {integral}");
                let counted: u64 = rows.iter().map(|&r| t.count[r]).sum();
                assert_eq!(counted, t.samples[rows[0]]);
            }
        }
        // The bands share the box's samples.
        let all = t.samples[0];
        let banded: u64 = (0..4).map(|b| t.samples[t.band.iter().position(|&x| x == b).unwrap()]).sum();
        assert_eq!((all, banded), (count as u64, count as u64));
    }

    #[test]
    fn a_maxwellian_in_2d_has_kurtosis_3_and_a2_0() {
        check_maxwellian::<Vec2>();
    }

    #[test]
    fn a_maxwellian_in_3d_has_kurtosis_3_and_a2_0() {
        check_maxwellian::<Vec3>();
    }

    #[test]
    fn moments_are_about_the_measured_mean_whatever_the_reference() {
        // The warm-up drifts at 0 and the measurement at (2, −1, 3) m/s, far from the reference
        // the bins and sums are fixed about: the cross terms must remove it exactly (to
        // rounding), for a distribution far from Gaussian (Laplace, kurtosis 6).
        fn laplace(rng: &mut Xoshiro256PlusPlus) -> f64 {
            let u: f64 = rng.random::<f64>() - 0.5;
            -0.2 * u.signum() * (1.0 - 2.0 * u.abs()).max(1e-300).ln()
        }
        for d in [2usize, 3] {
            let draw = move |rng: &mut Xoshiro256PlusPlus, measuring: bool| -> Vec<f64> {
                (0..d).map(|k| laplace(rng) + if measuring { [2.0, -1.0, 3.0][k] } else { 0.0 }).collect()
            };
            let (h, seen) = if d == 2 { feed::<Vec2>(10, 5, 100, 100, draw) } else { feed::<Vec3>(10, 5, 100, 100, draw) };
            let (kurt, a2) = direct(&seen);
            let s = h.summary(10);
            for (k, (name, v, _)) in s.iter().take(d).enumerate() {
                assert!((v - kurt[k]).abs() < 1e-9 * kurt[k], "{d}D {name} = {v}, two-pass {}", kurt[k]);
                assert!((kurt[k] - 6.0).abs() < 1.0, "{d}D {name}: {}", kurt[k]);
            }
            assert!((s[d].2.is_finite()) && (s[d].1 - a2).abs() < 1e-9, "{d}D a2 = {}, two-pass {a2}", s[d].1);
        }
    }

    #[test]
    fn values_beyond_the_range_are_counted_outside() {
        // Warm-up spread 1 m/s about 0: bins over ±8 m/s (speed [0, 8)). A measured sample with
        // two disks, one at vx = 3 and one at vx = 9 (outside), both at vz = 0.
        let mut h = VelocityHistograms::new(2, 16, 1, 0.0, 1.0, None, 2, 0.0);
        let warm = [(Vec2::new(0.5, 0.5), Vec2::new(1.0, 1.0)), (Vec2::new(0.5, 0.5), Vec2::new(-1.0, -1.0))];
        h.sample(0.0, None, warm.iter().copied());
        let measured = [(Vec2::new(0.5, 0.5), Vec2::new(3.0, 0.0)), (Vec2::new(0.5, 0.5), Vec2::new(9.0, 0.0))];
        h.sample(1.0, Some(0), measured.iter().copied());
        let t = h.table();
        let rows = |var: &str| -> Vec<usize> { (0..t.band.len()).filter(|&r| t.band[r] == -1 && t.component[r] == var).collect() };
        let vx = rows("vx");
        assert_eq!((t.v_lo[vx[0]], t.v_hi[vx[15]]), (-8.0, 8.0));
        assert_eq!((t.samples[vx[0]], t.outside[vx[0]]), (2, 1));
        let integral: f64 = vx.iter().map(|&r| t.density[r] * (t.v_hi[r] - t.v_lo[r])).sum();
        assert!((integral - 0.5).abs() < 1e-15, "{integral}");
        // vx = 3 falls in the bin [3, 4).
        let hit: Vec<usize> = vx.iter().copied().filter(|&r| t.count[r] > 0).collect();
        assert_eq!(hit.len(), 1);
        assert_eq!((t.v_lo[hit[0]], t.count[hit[0]]), (3.0, 1));
        let speed = rows("speed");
        assert_eq!((t.v_lo[speed[0]], t.v_hi[speed[15]]), (0.0, 8.0));
        assert_eq!(t.outside[speed[0]], 1);
    }

    #[test]
    fn nothing_is_binned_before_anything_moved() {
        // A bed at rest: no spread, no bins; its samples are outside, and the first sample
        // with a spread fixes the bins.
        let mut h = VelocityHistograms::new(2, 8, 2, 0.0, 1.0, None, 2, 0.0);
        let rest = [(Vec2::new(0.1, 0.2), Vec2::ZERO); 3];
        h.sample(0.0, Some(0), rest.iter().copied());
        assert!(h.table().v_lo.iter().all(|x| x.is_nan()));
        let moving = [(Vec2::new(0.1, 0.2), Vec2::new(0.1, 0.0)), (Vec2::new(0.1, 0.7), Vec2::new(-0.1, 0.0))];
        h.sample(1.0, Some(1), moving.iter().copied());
        let t = h.table();
        let r = t.band.iter().position(|&b| b == -1).unwrap();
        assert!(t.v_lo[r].is_finite());
        assert_eq!((t.samples[r], t.outside[r]), (5, 3));
    }

    #[test]
    fn bands_follow_height_and_wrap_in_a_periodic_box() {
        // Two bands over [0, 1) of a box periodic in z with period 1: z = 1.25 is band 0,
        // z = −0.25 band 1.
        let mut h = VelocityHistograms::new(2, 4, 2, 0.0, 1.0, Some(1.0), 2, 0.0);
        let s = [(Vec2::new(0.0, 1.25), Vec2::new(1.0, 0.0)), (Vec2::new(0.0, -0.25), Vec2::new(-1.0, 0.0))];
        h.sample(0.0, Some(0), s.iter().copied());
        let t = h.table();
        let samples = |band: i64| t.samples[t.band.iter().position(|&b| b == band).unwrap()];
        assert_eq!((samples(-1), samples(0), samples(1)), (2, 1, 1));
        let vx_mean = |band: i64| t.mean[(0..t.band.len()).find(|&r| t.band[r] == band && t.component[r] == "vx").unwrap()];
        assert_eq!((vx_mean(0), vx_mean(1)), (1.0, -1.0));
    }
}
