//! Observers: what is measured, accumulated in Rust as events happen (no per-event callbacks
//! into Python), and turned into time averages with standard errors.
//!
//! How it works:
//! - Wall and pair collisions are *counted* as they happen, into the block of the measurement
//!   window [t_w, t_w + τ) that contains them; the window is cut into B equal blocks of time.
//! - Energies and profiles are *sampled* at uniformly spaced times (the sample event), so every
//!   average is a time average, never an event average; samples tied to the piston period also
//!   give phase-resolved profiles.
//! - Collision handlers do not touch the sums: they emit an [`ImpactRecord`] (who collided,
//!   the impulse, the energy lost, TC-elastic or not, the wall's velocity), and
//!   [`Measurement::record_impact`] files it.
//! - Each summary value is a function of the block sums; its standard error is the jackknife
//!   over blocks (leave one block out), which handles ratios such as ΔI = impulse/collisions.

use crate::engine::WallId;
use crate::vector::Vector;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Who took part in a collision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Contact {
    /// Disks i < j, whose centres were `distance` apart at contact [m].
    Pair {
        /// The lower index.
        i: usize,
        /// The higher index.
        j: usize,
        /// Centre distance at contact [m].
        distance: f64,
    },
    /// Disk i and a wall.
    Wall {
        /// The disk.
        i: usize,
        /// The wall.
        wall: WallId,
    },
}

/// What one collision did, as the handlers report it to the observers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactRecord {
    /// When [s].
    pub time: f64,
    /// Who.
    pub between: Contact,
    /// Momentum given to disk i along the contact normal (≥ 0) [kg m/s]; for a wall, minus the
    /// momentum given to the wall.
    pub impulse: f64,
    /// Kinetic energy lost, translational and rotational [J].
    pub energy_lost: f64,
    /// Whether the TC model made the collision elastic.
    pub tc_elastic: bool,
    /// The wall's velocity along its normal at contact [m/s] (0 for a pair).
    pub wall_velocity: f64,
}

/// Sums over one block of the measurement window.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BlockSums {
    /// Lid (top wall) collisions.
    pub lid_collisions: f64,
    /// Momentum given to the lid [kg m/s].
    pub lid_momentum: f64,
    /// Piston (bottom wall) collisions.
    pub piston_collisions: f64,
    /// Momentum given to the piston [kg m/s].
    pub piston_momentum: f64,
    /// Work done by the walls on the disks (only the piston moves, so only it does work) [J].
    pub piston_work: f64,
    /// Energy dissipated in all collisions [J].
    pub dissipated: f64,
    /// Disk–disk collisions.
    pub pair_collisions: f64,
    /// Collisions made elastic by the TC model.
    pub tc_elastic: f64,
    /// Σ r_ij · Δp_i over pair collisions [J].
    pub virial: f64,
    /// Number of samples.
    pub samples: f64,
    /// Σ translational kinetic energy over samples [J].
    pub kinetic: f64,
    /// Σ rotational kinetic energy over samples [J].
    pub rotational: f64,
}

impl BlockSums {
    fn fields_mut(&mut self) -> [&mut f64; 12] {
        [
            &mut self.lid_collisions,
            &mut self.lid_momentum,
            &mut self.piston_collisions,
            &mut self.piston_momentum,
            &mut self.piston_work,
            &mut self.dissipated,
            &mut self.pair_collisions,
            &mut self.tc_elastic,
            &mut self.virial,
            &mut self.samples,
            &mut self.kinetic,
            &mut self.rotational,
        ]
    }

    fn subtract(&mut self, o: &BlockSums) {
        let mut o = *o;
        for (a, b) in self.fields_mut().into_iter().zip(o.fields_mut()) {
            *a -= *b;
        }
    }

    fn add(&mut self, o: &BlockSums) {
        let mut o = *o;
        for (a, b) in self.fields_mut().into_iter().zip(o.fields_mut()) {
            *a += *b;
        }
    }
}

/// Sums over the whole measurement, with the time they cover.
#[derive(Clone, Copy, Debug)]
pub struct Window<'a> {
    /// Sums.
    pub sums: &'a BlockSums,
    /// Duration covered [s].
    pub seconds: f64,
}

/// Time series of whole-system quantities at every sample (warm-up included).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TimeSeries {
    /// Sample time [s].
    pub time: Vec<f64>,
    /// Piston phase in [0, 1) (0 when there is no piston).
    pub piston_phase: Vec<f64>,
    /// Piston height [m].
    pub piston_z: Vec<f64>,
    /// Translational kinetic energy [J].
    pub kinetic_energy: Vec<f64>,
    /// Rotational kinetic energy [J].
    pub rotational_energy: Vec<f64>,
    /// Gravitational potential energy m g z summed [J].
    pub potential_energy: Vec<f64>,
    /// Cumulative disk–disk collisions since t = 0.
    pub pair_collisions: Vec<u64>,
    /// Cumulative momentum given to the lid since t = 0 [kg m/s].
    pub lid_momentum: Vec<f64>,
    /// Cumulative momentum given to the piston since t = 0 [kg m/s].
    pub piston_momentum: Vec<f64>,
    /// Whether the sample lies in the measurement window.
    pub measuring: Vec<bool>,
}

/// One recorded state of every disk.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Frame {
    /// Time [s].
    pub time: f64,
    /// Piston height [m].
    pub piston_z: f64,
    /// Positions x [m] (wrapped into [0, L_x)).
    pub x: Vec<f64>,
    /// Positions y [m] (wrapped into [0, L_y); 3D only, empty in 2D).
    pub y: Vec<f64>,
    /// Positions z [m].
    pub z: Vec<f64>,
    /// Velocities x [m/s].
    pub vx: Vec<f64>,
    /// Velocities y [m/s] (3D only, empty in 2D).
    pub vy: Vec<f64>,
    /// Velocities z [m/s].
    pub vz: Vec<f64>,
    /// Angular velocities [rad/s]: one per disk in 2D (counter-clockwise in the (x, z)
    /// plane), the three components (ω_x, ω_y, ω_z) per sphere in 3D, particle after particle.
    pub omega: Vec<f64>,
}

/// Height profiles, time-averaged and phase-resolved.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Profiles {
    /// Bin centres [m].
    pub z: Vec<f64>,
    /// Number density [1/m²].
    pub density: Vec<f64>,
    /// Kinetic energy per disk (translational) [J]; NaN in empty bins.
    pub kinetic_energy: Vec<f64>,
    /// Mixtures: the density of each species, row-major [species][bin] (empty for one species).
    pub species_density: Vec<f64>,
    /// Mixtures: the kinetic energy per particle of each species, [species][bin].
    pub species_kinetic_energy: Vec<f64>,
    /// Phase-bin centres in [0, 1).
    pub phase: Vec<f64>,
    /// Density per phase bin, row-major [phase][bin].
    pub phase_density: Vec<f64>,
    /// Kinetic energy per disk per phase bin, row-major [phase][bin].
    pub phase_kinetic_energy: Vec<f64>,
}

/// The measurement: block sums, profiles and time series.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Measurement {
    /// Start of the window t_w [s].
    pub start: f64,
    /// End of the window t_w + τ [s].
    pub end: f64,
    blocks: Vec<BlockSums>,
    z_lo: f64,
    bin_h: f64,
    bins: usize,
    width: f64,
    profile_count: Vec<f64>,
    profile_energy: Vec<f64>,
    phase_bins: usize,
    phase_samples: Vec<f64>,
    phase_count: Vec<f64>,
    phase_energy: Vec<f64>,
    profile_samples: f64,
    /// Mixtures only (all empty for one species): the profiles of each species (species ×
    /// bins), and per block and species the sum over samples of the species' mean height.
    species_count: Vec<f64>,
    species_energy: Vec<f64>,
    species_height: Vec<f64>,
    /// Time series at every sample.
    pub series: TimeSeries,
}

impl Measurement {
    /// A measurement over [start, end) with `blocks` blocks, profiles of `bins` bins over
    /// [z_lo, z_hi] and `phase_bins` phase bins.
    // One call site (the engine's skeleton); a builder would add nothing but names.
    #[allow(clippy::too_many_arguments)]
    pub fn new(start: f64, end: f64, blocks: usize, z_lo: f64, z_hi: f64, bins: usize, phase_bins: usize, width: f64) -> Self {
        Measurement {
            start,
            end,
            blocks: vec![BlockSums::default(); blocks],
            z_lo,
            bin_h: (z_hi - z_lo) / bins as f64,
            bins,
            width,
            profile_count: vec![0.0; bins],
            profile_energy: vec![0.0; bins],
            phase_bins,
            phase_samples: vec![0.0; phase_bins],
            phase_count: vec![0.0; phase_bins * bins],
            phase_energy: vec![0.0; phase_bins * bins],
            profile_samples: 0.0,
            species_count: Vec::new(),
            species_energy: Vec::new(),
            species_height: Vec::new(),
            series: TimeSeries::default(),
        }
    }

    /// Moves the top of the profiles' range to `z_hi` [m], the bins the same in number (before
    /// anything was profiled: the open top's range is fixed at the first measured sample).
    pub fn set_height_range(&mut self, z_hi: f64) {
        self.bin_h = (z_hi - self.z_lo) / self.bins as f64;
    }

    /// The same measurement for a mixture of `species` species: profiles and mean heights of
    /// each (one species needs none: its profile is the total).
    pub fn with_species(mut self, species: usize) -> Self {
        if species > 1 {
            self.species_count = vec![0.0; species * self.bins];
            self.species_energy = vec![0.0; species * self.bins];
            self.species_height = vec![0.0; species * self.blocks.len()];
        }
        self
    }

    /// Number of species measured one by one (0 for one species).
    pub fn species(&self) -> usize {
        self.species_count.len() / self.bins
    }

    /// Adds each species' mean height at one sample at time `t` (mixtures only).
    pub fn record_species_heights(&mut self, t: f64, mean_heights: &[f64]) {
        let s = self.species();
        if s == 0 {
            return;
        }
        if let Some(b) = self.block_index(t) {
            for (sum, z) in self.species_height[b * s..(b + 1) * s].iter_mut().zip(mean_heights) {
                *sum += z;
            }
        }
    }

    /// Each species' time-averaged mean height and its standard error (the jackknife over
    /// the blocks completed by `now`, NaN until two are), in species order.
    pub fn species_heights(&self, now: f64) -> Vec<(f64, f64)> {
        let s = self.species();
        let (done, _) = self.covered(now);
        (0..s)
            .map(|k| {
                let sums: Vec<f64> = self.blocks.iter().enumerate().map(|(b, _)| self.species_height[b * s + k]).collect();
                let samples: Vec<f64> = self.blocks.iter().map(|b| b.samples).collect();
                let mean = sums.iter().sum::<f64>() / samples.iter().sum::<f64>();
                let err = if done >= 2 {
                    let (ts, tn) = (sums[..done].iter().sum::<f64>(), samples[..done].iter().sum::<f64>());
                    let leave: Vec<f64> = (0..done).map(|b| (ts - sums[b]) / (tn - samples[b])).collect();
                    let m = leave.iter().sum::<f64>() / done as f64;
                    ((done as f64 - 1.0) / done as f64 * leave.iter().map(|v| (v - m).powi(2)).sum::<f64>()).sqrt()
                } else {
                    f64::NAN
                };
                (mean, err)
            })
            .collect()
    }

    /// The index of the block that time `t` falls in, if it lies in the window (the observers
    /// with block sums of their own file their samples by it).
    #[inline]
    pub fn block_index(&self, t: f64) -> Option<usize> {
        if t < self.start || t >= self.end {
            return None;
        }
        let b = ((t - self.start) / (self.end - self.start) * self.blocks.len() as f64) as usize;
        Some(b.min(self.blocks.len() - 1))
    }

    /// The block that time `t` falls in, if it lies in the window.
    #[inline]
    pub fn block(&mut self, t: f64) -> Option<&mut BlockSums> {
        let b = self.block_index(t)?;
        Some(&mut self.blocks[b])
    }

    /// Files one collision into the block that contains it (nothing outside the window).
    #[inline]
    pub fn record_impact(&mut self, rec: &ImpactRecord) {
        let Some(b) = self.block(rec.time) else { return };
        b.dissipated += rec.energy_lost;
        b.tc_elastic += rec.tc_elastic as u64 as f64;
        match rec.between {
            Contact::Pair { distance, .. } => {
                b.pair_collisions += 1.0;
                // r_ij · Δp_i = |r_ij| × (momentum given to i along n̂).
                b.virial += rec.impulse * distance;
            }
            Contact::Wall { wall, .. } => {
                match wall {
                    WallId::Piston => {
                        b.piston_collisions += 1.0;
                        b.piston_momentum += rec.impulse;
                    }
                    WallId::Lid => {
                        b.lid_collisions += 1.0;
                        b.lid_momentum += rec.impulse;
                    }
                    // Side walls take horizontal momentum only and, at rest, do no work.
                    WallId::Left | WallId::Right | WallId::Front | WallId::Back => {}
                }
                // Work of the wall on the disk: impulse × wall velocity (SPEC §3, energy
                // balance); a wall at rest adds an exact zero.
                b.piston_work += rec.impulse * rec.wall_velocity;
            }
        }
    }

    /// Adds one sampled disk to the profiles (only call for samples inside the window).
    #[inline]
    pub fn profile_disk(&mut self, z: f64, kinetic: f64, phase_bin: Option<usize>, species: usize) {
        let b = ((z - self.z_lo) / self.bin_h).floor();
        if b < 0.0 || b >= self.bins as f64 {
            return;
        }
        let b = b as usize;
        self.profile_count[b] += 1.0;
        self.profile_energy[b] += kinetic;
        if !self.species_count.is_empty() {
            self.species_count[species * self.bins + b] += 1.0;
            self.species_energy[species * self.bins + b] += kinetic;
        }
        if let Some(p) = phase_bin {
            self.phase_count[p * self.bins + b] += 1.0;
            self.phase_energy[p * self.bins + b] += kinetic;
        }
    }

    /// Counts one profile sample (after its disks were added).
    pub fn profile_sample(&mut self, phase_bin: Option<usize>) {
        self.profile_samples += 1.0;
        if let Some(p) = phase_bin {
            self.phase_samples[p] += 1.0;
        }
    }

    /// Number of phase bins.
    pub fn phase_bins(&self) -> usize {
        self.phase_bins
    }

    /// Profiles so far.
    pub fn profiles(&self) -> Profiles {
        let area = self.width * self.bin_h;
        let per_bin = |count: &[f64], energy: &[f64], samples: f64| -> (Vec<f64>, Vec<f64>) {
            let dens = count.iter().map(|c| if samples > 0.0 { c / (samples * area) } else { f64::NAN }).collect();
            let ke = count.iter().zip(energy).map(|(c, e)| if *c > 0.0 { e / c } else { f64::NAN }).collect();
            (dens, ke)
        };
        let (density, kinetic_energy) = per_bin(&self.profile_count, &self.profile_energy, self.profile_samples);
        let mut phase_density = Vec::with_capacity(self.phase_count.len());
        let mut phase_kinetic_energy = Vec::with_capacity(self.phase_count.len());
        for p in 0..self.phase_bins {
            let r = p * self.bins..(p + 1) * self.bins;
            let (d, k) = per_bin(&self.phase_count[r.clone()], &self.phase_energy[r], self.phase_samples[p]);
            phase_density.extend(d);
            phase_kinetic_energy.extend(k);
        }
        let (species_density, species_kinetic_energy) = per_bin(&self.species_count, &self.species_energy, self.profile_samples);
        Profiles {
            z: (0..self.bins).map(|b| self.z_lo + (b as f64 + 0.5) * self.bin_h).collect(),
            density,
            kinetic_energy,
            species_density,
            species_kinetic_energy,
            phase: (0..self.phase_bins).map(|p| p as f64 / self.phase_bins as f64).collect(),
            phase_density,
            phase_kinetic_energy,
        }
    }

    /// The blocks completed by time `now`, and the time they cover.
    pub fn covered(&self, now: f64) -> (usize, f64) {
        if now <= self.start {
            return (0, 0.0);
        }
        // The same expression `block` uses to place an event, so a block counts as complete
        // exactly when the clock has passed its end (and all B are complete at t_w + τ).
        let nb = self.blocks.len();
        let span = self.end - self.start;
        let done = if now >= self.end { nb } else { (((now - self.start) / span * nb as f64) as usize).min(nb) };
        (done, span * done as f64 / nb as f64)
    }

    /// Time-averaged observables with standard errors. The values use everything measured up
    /// to `now` (a run stopped early still averages over the time it measured); the errors are
    /// the jackknife over the completed blocks (NaN until two are complete). `derived` maps a
    /// window (sums and duration) to named values.
    pub fn estimate(&self, now: f64, derived: impl Fn(Window) -> Vec<(&'static str, f64)>) -> BTreeMap<String, f64> {
        let measured = (now.min(self.end) - self.start).max(0.0);
        let (done, done_seconds) = self.covered(now);
        let mut all = BlockSums::default();
        for b in &self.blocks {
            all.add(b);
        }
        let full = derived(Window { sums: &all, seconds: measured });
        let blocks = &self.blocks[..done];
        let mut complete = BlockSums::default();
        for b in blocks {
            complete.add(b);
        }
        let nb = blocks.len();
        let mut err = vec![f64::NAN; full.len()];
        if nb >= 2 {
            let dt = done_seconds / nb as f64;
            let leave: Vec<Vec<f64>> = blocks
                .iter()
                .map(|b| {
                    let mut s = complete;
                    s.subtract(b);
                    derived(Window { sums: &s, seconds: done_seconds - dt }).into_iter().map(|(_, v)| v).collect()
                })
                .collect();
            for (k, e) in err.iter_mut().enumerate() {
                let mean = leave.iter().map(|v| v[k]).sum::<f64>() / nb as f64;
                let ss = leave.iter().map(|v| (v[k] - mean).powi(2)).sum::<f64>();
                *e = ((nb as f64 - 1.0) / nb as f64 * ss).sqrt();
            }
        }
        let mut out = BTreeMap::new();
        for ((name, v), e) in full.into_iter().zip(err) {
            out.insert(name.to_string(), v);
            out.insert(format!("{name}_err"), e);
        }
        out.insert("measured_seconds".into(), measured);
        out
    }

    /// Verifies that a measurement from outside (a checkpoint) has the shape of `fresh`, the
    /// one the config builds: the same window, bins and blocks, and `samples` rows in every
    /// time-series column.
    pub fn check_shape(&self, fresh: &Measurement, samples: u64) -> Result<(), String> {
        for (name, a, b) in [
            ("start", self.start, fresh.start),
            ("end", self.end, fresh.end),
            ("z_lo", self.z_lo, fresh.z_lo),
            ("bin_h", self.bin_h, fresh.bin_h),
            ("width", self.width, fresh.width),
        ] {
            if a.to_bits() != b.to_bits() {
                return Err(format!("measurement: {name} = {a}, the config gives {b}"));
            }
        }
        for (name, a, b) in [
            ("bins", self.bins, fresh.bins),
            ("phase_bins", self.phase_bins, fresh.phase_bins),
            ("blocks", self.blocks.len(), fresh.blocks.len()),
            ("profile_count", self.profile_count.len(), fresh.profile_count.len()),
            ("profile_energy", self.profile_energy.len(), fresh.profile_energy.len()),
            ("phase_samples", self.phase_samples.len(), fresh.phase_samples.len()),
            ("phase_count", self.phase_count.len(), fresh.phase_count.len()),
            ("phase_energy", self.phase_energy.len(), fresh.phase_energy.len()),
            ("species_count", self.species_count.len(), fresh.species_count.len()),
            ("species_energy", self.species_energy.len(), fresh.species_energy.len()),
            ("species_height", self.species_height.len(), fresh.species_height.len()),
        ] {
            if a != b {
                return Err(format!("measurement: {name} has {a} entries, the config gives {b}"));
            }
        }
        let s = &self.series;
        for (name, len) in [
            ("time", s.time.len()),
            ("piston_phase", s.piston_phase.len()),
            ("piston_z", s.piston_z.len()),
            ("kinetic_energy", s.kinetic_energy.len()),
            ("rotational_energy", s.rotational_energy.len()),
            ("potential_energy", s.potential_energy.len()),
            ("pair_collisions", s.pair_collisions.len()),
            ("lid_momentum", s.lid_momentum.len()),
            ("piston_momentum", s.piston_momentum.len()),
            ("measuring", s.measuring.len()),
        ] {
            if len as u64 != samples {
                return Err(format!("time series: column {name} has {len} rows, {samples} samples were taken"));
            }
        }
        Ok(())
    }

    /// Bytes of memory held (the time series grows with the run).
    pub fn memory_bytes(&self) -> usize {
        let s = &self.series;
        8 * (self.blocks.capacity() * 12
            + self.profile_count.capacity() * 2
            + self.phase_count.capacity() * 2
            + self.species_count.capacity() * 2
            + self.species_height.capacity()
            + s.time.capacity() * 9)
            + s.measuring.capacity()
    }
}

/// Kinetic energy of one disk (or sphere) of mass `m` at velocity `v` [J].
#[inline]
pub fn kinetic<V: Vector>(m: f64, v: V) -> f64 {
    0.5 * m * v.norm2()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A window [0, B) of B one-second blocks, with block k holding `(a_k, b_k)` as lid
    /// momentum and lid collisions and one sample of kinetic energy a_k.
    fn filled(a: &[f64], b: &[f64]) -> Measurement {
        let nb = a.len();
        let mut m = Measurement::new(0.0, nb as f64, nb, 0.0, 1.0, 1, 0, 1.0);
        for k in 0..nb {
            let s = m.block(k as f64 + 0.5).unwrap();
            s.lid_momentum += a[k];
            s.lid_collisions += b[k];
            s.samples += 1.0;
            s.kinetic += a[k];
        }
        m
    }

    fn mean_of_blocks(w: Window) -> Vec<(&'static str, f64)> {
        vec![("mean", w.sums.kinetic / w.sums.samples)]
    }

    fn ratio_of_sums(w: Window) -> Vec<(&'static str, f64)> {
        vec![("ratio", w.sums.lid_momentum / w.sums.lid_collisions)]
    }

    #[test]
    fn jackknife_of_a_mean_is_the_standard_error_of_the_mean() {
        // For X = the mean of the block values, the leave-one-out values are
        // (B x̄ − x_k)/(B − 1), and the jackknife error reduces exactly to s/√B with s the
        // sample standard deviation (B − 1 in the denominator).
        let x = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0];
        let nb = x.len() as f64;
        let m = filled(&x, &[1.0; 8]);
        let out = m.estimate(nb, mean_of_blocks);
        let mean = x.iter().sum::<f64>() / nb;
        let s2 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (nb - 1.0);
        assert!((out["mean"] - mean).abs() < 1e-14);
        assert!((out["mean_err"] - (s2 / nb).sqrt()).abs() < 1e-13, "{} vs {}", out["mean_err"], (s2 / nb).sqrt());
        assert_eq!(out["measured_seconds"], nb);
    }

    #[test]
    fn jackknife_of_a_ratio_by_hand_and_against_the_delta_method() {
        // By hand, a = (1, 2, 3), b = (1, 1, 2): R = 6/4; leaving out one block gives 5/3, 4/3,
        // 3/2, whose mean is 3/2 and deviations 1/6, −1/6, 0; the jackknife variance is
        // (B − 1)/B Σ dev² = (2/3)(1/18) = 1/27.
        let out = filled(&[1.0, 2.0, 3.0], &[1.0, 1.0, 2.0]).estimate(3.0, ratio_of_sums);
        assert!((out["ratio"] - 1.5).abs() < 1e-15);
        assert!((out["ratio_err"] - (1.0f64 / 27.0).sqrt()).abs() < 1e-14, "{}", out["ratio_err"]);
        // The delta method, var R ≈ B/(B − 1) Σ (a_k − R b_k)² / (Σ b)², gives 3/64 here: the
        // two agree to O(1/B) (within 15 % at B = 3) ...
        let delta = (3.0f64 / 64.0).sqrt();
        assert!((out["ratio_err"] / delta - 1.0).abs() < 0.15);
        // ... and closely for many blocks of smoothly varying data.
        let nb = 400;
        let a: Vec<f64> = (0..nb).map(|k| 10.0 + (k as f64 * 0.7).sin() * 3.0).collect();
        let b: Vec<f64> = (0..nb).map(|k| 5.0 + (k as f64 * 1.3).cos()).collect();
        let out = filled(&a, &b).estimate(nb as f64, ratio_of_sums);
        let (sa, sb) = (a.iter().sum::<f64>(), b.iter().sum::<f64>());
        let r = sa / sb;
        let ss: f64 = a.iter().zip(&b).map(|(x, y)| (x - r * y).powi(2)).sum();
        let delta = (nb as f64 / (nb as f64 - 1.0) * ss / (sb * sb)).sqrt();
        assert!((out["ratio"] - r).abs() < 1e-12);
        assert!((out["ratio_err"] / delta - 1.0).abs() < 0.01, "{} vs {delta}", out["ratio_err"]);
    }

    #[test]
    fn errors_wait_for_two_complete_blocks() {
        let m = filled(&[1.0, 2.0, 3.0, 4.0], &[1.0; 4]);
        assert!(m.estimate(1.5, mean_of_blocks)["mean_err"].is_nan());
        assert!(m.estimate(2.0, mean_of_blocks)["mean_err"].is_finite());
    }
}
