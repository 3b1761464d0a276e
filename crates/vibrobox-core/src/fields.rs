//! Coarse-grained fields on an x–z grid: number density, mean velocity (each component) and
//! temperature (each diagonal component), time-averaged over the measurement with block
//! errors, and by piston phase.
//!
//! How it works:
//! - The box's width [0, L) and its height range (the profiles' range: [−A, h] with a piston,
//!   [0, h] between walls or periodic) are cut into nx × nz equal cells. In 3D the cells run
//!   through the whole depth L_y: the fields are averages over y (a cell is a slab of volume
//!   Δx L_y Δz).
//! - At every sample of the measurement (uniform in time) each particle adds 1, v_k and v_k²
//!   to the cell holding its centre, x wrapped into [0, L) (the periodic images are one and the
//!   same particle) and z into the period when the box is periodic in z. The sums are kept per
//!   block of the window (errors: the jackknife over blocks, [`BlockTable`]) and per piston
//!   phase bin (no errors).
//! - From the sums over S samples of a cell holding Σn particle-samples:
//!   density = Σn / (S × cell volume) [1/m² in 2D, 1/m³ in 3D], so Σ_cells density × volume =
//!   N; mean velocity u_k = Σv_k / Σn (momentum density over number density: a time average
//!   of each, not of their ratio); temperature_kk = m (Σv_k² / Σn − u_k²) [J], the diagonal of
//!   the kinetic pressure tensor per particle (k_B T for each component of a gas in
//!   equilibrium); and temperature = ½ Σ_k temperature_kk, the kinetic energy per particle of
//!   the motion about the local mean, in the summary's convention (all of the translational
//!   energy per particle when u = 0). Velocities and temperatures of a cell nothing visited
//!   are NaN, its density 0.

use crate::blocks::BlockTable;
use crate::vector::Vector;
use serde::{Deserialize, Serialize};

/// The coarse-grained fields of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fields {
    dims: usize,
    nx: usize,
    nz: usize,
    width: f64,
    /// L_y in 3D, 1 in 2D (so a cell's volume is its area).
    depth: f64,
    z_lo: f64,
    cell_z: f64,
    period_z: Option<f64>,
    mass: f64,
    /// A mixture's fields weigh each particle by its mass (in units of `mass`): per cell also
    /// Σw, and Σw v_k, Σw v_k² in place of Σv_k, Σv_k².
    #[serde(default)]
    weighted: bool,
    /// Per block: the samples, then per cell n, Σv_k, Σv_k² (and Σw, weighted).
    sums: BlockTable,
    phase_bins: usize,
    phase_samples: Vec<f64>,
    /// Per [phase][cell]: n, Σv_k, Σv_k².
    phase_sums: Vec<f64>,
}

/// Named columns of equal length, one row per cell (and phase).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FieldTable {
    /// (name, values) in order.
    pub columns: Vec<(String, Vec<f64>)>,
}

impl FieldTable {
    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }
}

/// The names of the velocity components of a box of `dims` dimensions.
fn components(dims: usize) -> &'static [&'static str] {
    if dims == 3 {
        &["x", "y", "z"]
    } else {
        &["x", "z"]
    }
}

impl Fields {
    /// Fields of a `dims`-dimensional box `width` (× `depth` in 3D) across, on `nx` × `nz`
    /// cells over [0, width) × [z_lo, z_hi] (heights wrapped with period `period_z` when the
    /// box is periodic in z), of particles of mass `mass`, in `blocks` blocks and `phase_bins`
    /// phase bins.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dims: usize,
        nx: usize,
        nz: usize,
        width: f64,
        depth: f64,
        z_lo: f64,
        z_hi: f64,
        period_z: Option<f64>,
        mass: f64,
        blocks: usize,
        phase_bins: usize,
    ) -> Self {
        let per_cell = 1 + 2 * dims;
        let cells = nx * nz;
        Fields {
            dims,
            nx,
            nz,
            width,
            depth: if dims == 3 { depth } else { 1.0 },
            z_lo,
            cell_z: (z_hi - z_lo) / nz as f64,
            period_z,
            mass,
            weighted: false,
            sums: BlockTable::new(blocks, 1 + cells * per_cell),
            phase_bins,
            phase_samples: vec![0.0; phase_bins],
            phase_sums: vec![0.0; phase_bins * cells * per_cell],
        }
    }

    /// The same fields for a mixture: each particle weighs w = m_i / `mass`, the mean
    /// velocity of a cell is the barycentric one, u_k = Σ w v_k / Σ w, and its temperature
    /// temperature_kk = (1/n) Σ m_i (v_ik − u_k)², the kinetic energy about it per particle.
    pub fn weighted(mut self) -> Self {
        self.weighted = true;
        let (blocks, cells) = (self.sums.blocks(), self.nx * self.nz);
        self.sums = BlockTable::new(blocks, 1 + cells * self.per_cell());
        self.phase_sums = vec![0.0; self.phase_bins * cells * self.per_cell()];
        self
    }

    fn per_cell(&self) -> usize {
        1 + 2 * self.dims + self.weighted as usize
    }

    /// The cell holding a particle centred at `p`, if it lies in the grid's height range.
    #[inline]
    fn cell_of<V: Vector>(&self, p: V) -> Option<usize> {
        let x = crate::engine::wrap(p.axis(0), self.width);
        let z = match self.period_z {
            Some(h) => crate::engine::wrap(p.z(), h),
            None => p.z(),
        };
        let iz = ((z - self.z_lo) / self.cell_z).floor();
        if !(iz >= 0.0 && iz < self.nz as f64) {
            return None;
        }
        let ix = ((x / self.width * self.nx as f64) as usize).min(self.nx - 1);
        Some(iz as usize * self.nx + ix)
    }

    /// Moves the top of the grid to `z_hi` [m], the cells the same in number (before any
    /// measured sample: the open top's range is fixed at the first one).
    pub fn set_height_range(&mut self, z_hi: f64) {
        self.cell_z = (z_hi - self.z_lo) / self.nz as f64;
    }

    /// Feeds one sample of the measurement: every particle's (position, velocity), the block
    /// of the window it falls in and its piston phase bin (None without phase bins).
    pub fn sample<V: Vector>(&mut self, block: usize, phase_bin: Option<usize>, states: impl Iterator<Item = (V, V)>) {
        self.sample_weighted(block, phase_bin, states.map(|(p, v)| (p, v, 1.0)));
    }

    /// [`Self::sample`] with each particle's weight w = m_i / `mass` (1 for one species: w v
    /// is then v, bit for bit).
    pub fn sample_weighted<V: Vector>(&mut self, block: usize, phase_bin: Option<usize>, states: impl Iterator<Item = (V, V, f64)>) {
        debug_assert_eq!(V::DIM, self.dims);
        let weighted = self.weighted;
        let (d, per) = (self.dims, self.per_cell());
        if let Some(p) = phase_bin {
            self.phase_samples[p] += 1.0;
        }
        self.sums.block_mut(block)[0] += 1.0;
        for (pos, v, w) in states {
            let Some(c) = self.cell_of(pos) else { continue };
            let add = |s: &mut [f64]| {
                s[0] += 1.0;
                for k in 0..d {
                    let wv = w * v.axis(k);
                    s[1 + k] += wv;
                    s[1 + d + k] += wv * v.axis(k);
                }
                if weighted {
                    s[1 + 2 * d] += w;
                }
            };
            add(&mut self.sums.block_mut(block)[1 + c * per..1 + (c + 1) * per]);
            if let Some(p) = phase_bin {
                let cells = self.nx * self.nz;
                add(&mut self.phase_sums[(p * cells + c) * per..(p * cells + c + 1) * per]);
            }
        }
    }

    /// The names of the quantities per cell, in order (each time-averaged one also has an
    /// `_err` column).
    pub fn quantities(&self) -> Vec<String> {
        let comps = components(self.dims);
        let mut q = vec!["density".to_string()];
        q.extend(comps.iter().map(|c| format!("v{c}")));
        q.push("temperature".into());
        q.extend(comps.iter().map(|c| format!("temperature_{c}{c}")));
        q
    }

    /// The quantities of every cell from `samples` and the cell sums `cells` (n, Σv_k, Σv_k²
    /// per cell), cell after cell.
    fn values(&self, samples: f64, cells: &[f64]) -> Vec<f64> {
        let (d, per) = (self.dims, self.per_cell());
        let volume = self.width / self.nx as f64 * self.depth * self.cell_z;
        let mut out = Vec::with_capacity(cells.len() / per * (2 * d + 2));
        for s in cells.chunks_exact(per) {
            let n = s[0];
            out.push(n / (samples * volume));
            let (u, t): (Vec<f64>, Vec<f64>) = (0..d)
                .map(|k| {
                    let (u, t) = if n > 0.0 && self.weighted {
                        // (1/n) Σ m (v − u)² = (m/n) (Σ w v² − u Σ w v), u = Σ w v / Σ w.
                        let u = s[1 + k] / s[1 + 2 * d];
                        (u, self.mass * (s[1 + d + k] / n - u * (s[1 + k] / n)))
                    } else if n > 0.0 {
                        (s[1 + k] / n, self.mass * (s[1 + d + k] / n - (s[1 + k] / n).powi(2)))
                    } else {
                        (f64::NAN, f64::NAN)
                    };
                    (u, t)
                })
                .unzip();
            out.extend(&u);
            out.push(0.5 * t.iter().sum::<f64>());
            out.extend(&t);
        }
        out
    }

    /// The cell centres, cell after cell (x fastest).
    fn centres(&self) -> (Vec<f64>, Vec<f64>) {
        let dx = self.width / self.nx as f64;
        let cells = self.nx * self.nz;
        let x = (0..cells).map(|c| ((c % self.nx) as f64 + 0.5) * dx).collect();
        let z = (0..cells).map(|c| self.z_lo + ((c / self.nx) as f64 + 0.5) * self.cell_z).collect();
        (x, z)
    }

    /// The time-averaged fields with their jackknife errors over the first `done` (completed)
    /// blocks: columns `x`, `z` (cell centres [m]), then each of [`Self::quantities`] and its
    /// `_err`; one row per cell, x fastest.
    pub fn table(&self, done: usize) -> FieldTable {
        let q = self.quantities();
        let (values, errs) = self.sums.estimate(done, |s| self.values(s[0], &s[1..]));
        let (x, z) = self.centres();
        let mut columns = vec![("x".to_string(), x), ("z".to_string(), z)];
        let nq = q.len();
        for (j, name) in q.iter().enumerate() {
            columns.push((name.clone(), values.iter().skip(j).step_by(nq).copied().collect()));
            columns.push((format!("{name}_err"), errs.iter().skip(j).step_by(nq).copied().collect()));
        }
        FieldTable { columns }
    }

    /// The fields by piston phase: columns `phase` (bin centre in [0, 1)), `x`, `z`, then each
    /// of [`Self::quantities`]; one row per phase and cell (no rows without phase bins).
    pub fn phase_table(&self) -> FieldTable {
        let q = self.quantities();
        let cells = self.nx * self.nz;
        let per = self.per_cell();
        let (x, z) = self.centres();
        let mut columns: Vec<(String, Vec<f64>)> = ["phase", "x", "z"].iter().map(|n| (n.to_string(), Vec::new())).collect();
        columns.extend(q.iter().map(|n| (n.clone(), Vec::new())));
        for p in 0..self.phase_bins {
            let values = self.values(self.phase_samples[p], &self.phase_sums[p * cells * per..(p + 1) * cells * per]);
            columns[0].1.extend(std::iter::repeat(p as f64 / self.phase_bins as f64).take(cells));
            columns[1].1.extend(&x);
            columns[2].1.extend(&z);
            for (j, col) in columns[3..].iter_mut().enumerate() {
                col.1.extend(values.iter().skip(j).step_by(q.len()));
            }
        }
        FieldTable { columns }
    }

    /// Whether these fields (read from a checkpoint) have the shape of `fresh`, the ones the
    /// config builds.
    pub fn check_shape(&self, fresh: &Fields) -> Result<(), String> {
        let what = "fields";
        if (self.dims, self.nx, self.nz, self.phase_bins, self.weighted)
            != (fresh.dims, fresh.nx, fresh.nz, fresh.phase_bins, fresh.weighted)
        {
            return Err(format!("{what}: the grid or phase bins differ from the config's"));
        }
        for (name, a, b) in [
            ("width", self.width, fresh.width),
            ("depth", self.depth, fresh.depth),
            ("z_lo", self.z_lo, fresh.z_lo),
            ("cell_z", self.cell_z, fresh.cell_z),
            ("mass", self.mass, fresh.mass),
            ("period_z", self.period_z.unwrap_or(f64::NAN), fresh.period_z.unwrap_or(f64::NAN)),
        ] {
            if a.to_bits() != b.to_bits() {
                return Err(format!("{what}: {name} = {a}, the config gives {b}"));
            }
        }
        if self.phase_samples.len() != fresh.phase_samples.len() || self.phase_sums.len() != fresh.phase_sums.len() {
            return Err(format!("{what}: the phase-resolved sums have another length than the config gives"));
        }
        if self.phase_sums.iter().chain(&self.phase_samples).any(|s| !s.is_finite()) {
            return Err(format!("{what}: a phase-resolved sum is not finite"));
        }
        self.sums.check_shape(&fresh.sums, what)
    }

    /// Bytes of memory held.
    pub fn memory_bytes(&self) -> usize {
        self.sums.memory_bytes() + 8 * (self.phase_samples.capacity() + self.phase_sums.capacity())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vec2::Vec2;
    use crate::vector::Vec3;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn sum_of(t: &FieldTable, name: &str) -> f64 {
        t.column(name).unwrap().iter().sum()
    }

    #[test]
    fn density_times_cell_area_sums_to_n_and_images_are_one_particle() {
        // 37 disks anywhere in x (periodic images several periods away included) and in z in
        // [−0.02, 0.03): reference N = 37 disks in every sample; tolerance 1e-12 (rounding).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut f = Fields::new(2, 7, 5, 0.1, 0.0, -0.02, 0.03, None, 3e-5, 4, 3);
        for s in 0..40 {
            let states: Vec<(Vec2, Vec2)> = (0..37)
                .map(|_| (Vec2::new(rng.random_range(-0.35..0.45), rng.random_range(-0.02..0.03)), Vec2::new(rng.random(), rng.random())))
                .collect();
            f.sample(s / 10, Some(s % 3), states.into_iter());
        }
        let t = f.table(4);
        let volume = 0.1 / 7.0 * 0.01;
        assert!((sum_of(&t, "density") * volume - 37.0).abs() < 1e-12 * 37.0, "{}", sum_of(&t, "density") * volume);
        assert_eq!(t.column("x").unwrap().len(), 35);
        let p = f.phase_table();
        for phase in 0..3 {
            let rows: f64 =
                (0..105).filter(|&r| p.column("phase").unwrap()[r] == phase as f64 / 3.0).map(|r| p.column("density").unwrap()[r]).sum();
            assert!((rows * volume - 37.0).abs() < 1e-12 * 37.0, "phase {phase}: {}", rows * volume);
        }
    }

    #[test]
    fn mean_velocity_and_temperature_of_a_cell_by_hand() {
        // Cell (0, 0) of a 2 × 1 grid holds two disks at vx = 1 and 3, vz = 0 and 2, for two
        // samples: u = (2, 1), temperature_xx = m (5 − 4) = m, temperature_zz = m (2 − 1) = m,
        // temperature = m; density = 2 / (0.5 × 1). The other cell is empty: NaN, density 0.
        let m = 2.0;
        let mut f = Fields::new(2, 2, 1, 1.0, 0.0, 0.0, 1.0, None, m, 2, 0);
        for b in 0..2 {
            let s = [(Vec2::new(0.25, 0.5), Vec2::new(1.0, 0.0)), (Vec2::new(1.1, 0.5), Vec2::new(3.0, 2.0))];
            f.sample(b, None, s.into_iter());
        }
        let t = f.table(2);
        let col = |n: &str| t.column(n).unwrap().to_vec();
        assert_eq!(col("x"), vec![0.25, 0.75]);
        assert_eq!(col("density")[0], 4.0);
        assert_eq!(col("density")[1], 0.0);
        assert_eq!((col("vx")[0], col("vz")[0]), (2.0, 1.0));
        assert_eq!((col("temperature_xx")[0], col("temperature_zz")[0], col("temperature")[0]), (m, m, m));
        assert!(col("vx")[1].is_nan() && col("temperature")[1].is_nan());
        // Both blocks are identical: the errors are 0.
        assert_eq!(col("density_err")[0], 0.0);
        assert!(f.phase_table().columns.iter().all(|(_, v)| v.is_empty()));
    }

    #[test]
    fn a_mixture_cell_has_the_barycentric_velocity_and_the_temperature_about_it() {
        // One cell, two disks: m0 = 1 at vx = 0 and m1 = 3 (w = 3) at vx = 4, vz = 0 both.
        // u_x = (0 + 12) / 4 = 3; temperature_xx = (1/2) (1 × 9 + 3 × 1) = 6; by hand.
        let mut f = Fields::new(2, 1, 1, 1.0, 0.0, 0.0, 1.0, None, 1.0, 2, 0).weighted();
        for b in 0..2 {
            let s = [(Vec2::new(0.2, 0.5), Vec2::new(0.0, 0.0), 1.0), (Vec2::new(0.7, 0.5), Vec2::new(4.0, 0.0), 3.0)];
            f.sample_weighted(b, None, s.into_iter());
        }
        let t = f.table(2);
        let col = |n: &str| t.column(n).unwrap()[0];
        assert_eq!((col("vx"), col("vz")), (3.0, 0.0));
        assert_eq!((col("temperature_xx"), col("temperature_zz"), col("temperature")), (6.0, 0.0, 3.0));
        assert_eq!(col("density"), 2.0);
    }

    #[test]
    fn spheres_are_averaged_over_y_per_volume() {
        // 3D: 50 spheres at random y; the cells are slabs Δx L_y Δz, so Σ density × volume = N;
        // vy is a field and temperature = (T_xx + T_yy + T_zz) / 2.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let (w, depth) = (0.04, 0.03);
        let mut f = Fields::new(3, 4, 3, w, depth, 0.0, 0.06, Some(0.06), 1.0, 2, 0);
        for b in 0..2 {
            let states: Vec<(Vec3, Vec3)> = (0..50)
                .map(|_| {
                    let p = Vec3::new(rng.random_range(0.0..w), rng.random_range(-1.0..1.0), rng.random_range(-0.06..0.12));
                    (p, Vec3::new(rng.random(), rng.random(), rng.random()))
                })
                .collect();
            f.sample(b, None, states.into_iter());
        }
        let t = f.table(2);
        assert_eq!(f.quantities(), ["density", "vx", "vy", "vz", "temperature", "temperature_xx", "temperature_yy", "temperature_zz"]);
        let volume = w / 4.0 * depth * 0.02;
        assert!((sum_of(&t, "density") * volume - 50.0).abs() < 1e-12 * 50.0);
        for r in 0..12 {
            let c = |n: &str| t.column(n).unwrap()[r];
            if c("density") > 0.0 {
                let half = 0.5 * (c("temperature_xx") + c("temperature_yy") + c("temperature_zz"));
                assert!((c("temperature") - half).abs() < 1e-15, "{r}");
            }
        }
    }

    #[test]
    fn mean_velocity_of_noise_is_zero_within_its_error() {
        // Velocities drawn independently, uniform in [−1, 1) m/s: u = 0 in every cell, with the
        // standard error σ/√n of a mean of n values, σ² = 1/3. References: the jackknife
        // errors over 20 blocks average σ/√n within 10 %, and (u / err)² averages 1 over the
        // 2 × 96 cell components (19/17 for t-distributed ratios with 19 degrees of freedom;
        // its scatter over seeds is about 0.15): tolerance [0.7, 1.6].
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let (nx, nz, samples, n) = (12, 8, 400, 100);
        let mut f = Fields::new(2, nx, nz, 1.0, 0.0, 0.0, 1.0, None, 1.0, 20, 0);
        for s in 0..samples {
            let states: Vec<(Vec2, Vec2)> = (0..n)
                .map(|_| (Vec2::new(rng.random(), rng.random()), Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))))
                .collect();
            f.sample(s / 20, None, states.into_iter());
        }
        let t = f.table(20);
        let volume = 1.0 / (nx * nz) as f64;
        let counts: Vec<f64> = t.column("density").unwrap().iter().map(|d| d * samples as f64 * volume).collect();
        let (mut chi2, mut ratio) = (Vec::new(), Vec::new());
        for k in ["vx", "vz"] {
            let (u, e) = (t.column(k).unwrap(), t.column(&format!("{k}_err")).unwrap());
            for ((u, e), c) in u.iter().zip(e).zip(&counts) {
                chi2.push((u / e).powi(2));
                ratio.push(e / (1.0 / 3.0 / c).sqrt());
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!((0.9..1.1).contains(&mean(&ratio)), "errors / (σ/√n) = {}", mean(&ratio));
        assert!((0.7..1.6).contains(&mean(&chi2)), "mean (u / err)² = {}", mean(&chi2));
    }
}
