//! Initial state: non-overlapping random positions (a triangular lattice when dense) and speeds
//! of one magnitude in random directions, from the portable seeded generator.

use crate::error::{Error, Result};
use crate::vec2::Vec2;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Where disk centres may be put at t = 0.
#[derive(Clone, Copy, Debug)]
pub struct Region {
    /// Box width L (periodic in x) [m].
    pub width: f64,
    /// Lowest allowed centre height [m].
    pub z_lo: f64,
    /// Highest allowed centre height [m] (exclusive when periodic).
    pub z_hi: f64,
    /// Whether z is periodic (then the region is the whole period).
    pub periodic_z: bool,
    /// Whether gravity pulls the disks down: then the lattice is filled from the bottom.
    pub settle_down: bool,
}

/// Above this area fraction random insertion is slow; go straight to the lattice.
const RANDOM_INSERTION_LIMIT: f64 = 0.3;

/// `n` centres at least `diameter` apart (minimum image in periodic directions).
pub fn place_disks(n: usize, diameter: f64, region: Region, rng: &mut Xoshiro256PlusPlus) -> Result<Vec<Vec2>> {
    let area = region.width * (region.z_hi - region.z_lo + if region.periodic_z { 0.0 } else { diameter });
    let phi = n as f64 * std::f64::consts::PI * 0.25 * diameter * diameter / area;
    let random_first = phi <= RANDOM_INSERTION_LIMIT;
    let placed = if random_first { random_insertion(n, diameter, region, rng) } else { None };
    let mut p = match placed {
        Some(p) => p,
        // Dense, or random insertion got stuck: the lattice; and if no lattice holds them (a box
        // only a few diameters across), random insertion as a last try.
        None => match lattice(n, diameter, region, rng) {
            Ok(p) => p,
            Err(e) => (!random_first).then(|| random_insertion(n, diameter, region, rng)).flatten().ok_or(e)?,
        },
    };
    // Number the disks row by row: neighbours in space are then neighbours in memory, which
    // keeps the pair predictions in cache.
    let row = |q: &Vec2| ((q.z - region.z_lo) / diameter).floor() as i64;
    p.sort_by(|a, b| row(a).cmp(&row(b)).then(a.x.total_cmp(&b.x)));
    Ok(p)
}

fn random_insertion(n: usize, d: f64, reg: Region, rng: &mut Xoshiro256PlusPlus) -> Option<Vec<Vec2>> {
    // A coarse bucket grid keeps the overlap test local.
    let span = reg.z_hi - reg.z_lo;
    // Buckets of sides ≥ d, at most a few per disk however large the box.
    let max_buckets = (8 * n).max(1 << 16);
    let nx = ((reg.width / d).floor().min(max_buckets as f64) as usize).max(1);
    let nz = ((span.max(d) / d).floor().min((max_buckets / nx) as f64) as usize).max(1);
    let (bw, bh) = (reg.width / nx as f64, span.max(d) / nz as f64);
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nx * nz];
    let mut out = Vec::with_capacity(n);
    let mut attempts = 0usize;
    let max_attempts = 2000 * n + 10_000;
    while out.len() < n {
        attempts += 1;
        if attempts > max_attempts {
            return None;
        }
        let p = Vec2::new(rng.random::<f64>() * reg.width, reg.z_lo + rng.random::<f64>() * span);
        let bx = ((p.x / bw) as usize).min(nx - 1) as isize;
        let bz = (((p.z - reg.z_lo) / bh) as usize).min(nz - 1) as isize;
        let mut ok = true;
        'scan: for dz in -1..=1 {
            let mut z = bz + dz;
            if reg.periodic_z {
                z = z.rem_euclid(nz as isize);
            } else if z < 0 || z >= nz as isize {
                continue;
            }
            for dx in -1..=1 {
                let x = (bx + dx).rem_euclid(nx as isize);
                for &k in &buckets[z as usize * nx + x as usize] {
                    if distance2(p, out[k as usize], reg) < d * d * (1.0 + 1e-9) {
                        ok = false;
                        break 'scan;
                    }
                }
            }
        }
        if ok {
            buckets[bz as usize * nx + bx as usize].push(out.len() as u32);
            out.push(p);
        }
    }
    Some(out)
}

fn distance2(a: Vec2, b: Vec2, reg: Region) -> f64 {
    let mut dx = a.x - b.x;
    dx -= reg.width * (dx / reg.width).round();
    let mut dz = a.z - b.z;
    if reg.periodic_z {
        let h = reg.z_hi - reg.z_lo;
        dz -= h * (dz / h).round();
    }
    dx * dx + dz * dz
}

/// A triangular lattice with the widest spacing that holds `n` sites; rows tile the period in
/// x exactly so the lattice is also correct across the periodic face.
fn lattice(n: usize, d: f64, reg: Region, rng: &mut Xoshiro256PlusPlus) -> Result<Vec<Vec2>> {
    let span = reg.z_hi - reg.z_lo;
    let min_a = d * (1.0 + 1e-9);
    let max_cols = (reg.width / min_a).floor() as usize;
    // First the fewest rows for each column count; then, periodic in z, more rows than needed,
    // which can tile the period where the fewest cannot.
    let fewest = (1..=max_cols.max(1)).map(|c| (c, n.div_ceil(c)));
    let extra = (1..=max_cols.max(1)).filter(|_| reg.periodic_z).flat_map(|c| {
        let f = n.div_ceil(c);
        let most = (span / (0.5 * min_a)).floor().max(f as f64) as usize;
        (f + 1..=most.min(f + 64)).map(move |r| (c, r))
    });
    for (cols, rows) in fewest.chain(extra) {
        let a = reg.width / cols as f64;
        if a < min_a {
            continue;
        }
        // Rows shifted by a/2: neighbours in adjacent rows are √((a/2)² + b²) apart, rows two
        // apart 2b, so the closest rows allowed are b = max(√(d² − a²/4), d/2). With a = d this
        // is the triangular lattice; wider columns let the rows come closer (thin beds).
        let b = (min_a * min_a - 0.25 * a * a).max(0.0).sqrt().max(0.5 * min_a);
        let fits = if reg.periodic_z {
            // Rows must tile the period; an odd row count breaks the alternating shift, then
            // the rows at the seam need a full spacing d apart.
            let spacing = span / rows as f64;
            rows >= 1 && spacing >= b && (rows % 2 == 0 || spacing >= min_a || rows == 1 && span >= min_a)
        } else {
            (rows as f64 - 1.0) * b <= span
        };
        if !fits {
            continue;
        }
        let dz = if reg.periodic_z { span / rows as f64 } else { b };
        let mut sites = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            let shift = if r % 2 == 1 { 0.5 * a } else { 0.0 };
            for c in 0..cols {
                sites.push(Vec2::new((c as f64 + 0.25) * a + shift, reg.z_lo + r as f64 * dz));
            }
        }
        if reg.settle_down {
            // Full rows from the bottom; the top row's occupied sites drawn at random.
            let full = (n / cols) * cols;
            let (_, top) = sites.split_at_mut(full);
            top.shuffle(rng);
        } else {
            sites.shuffle(rng);
        }
        sites.truncate(n);
        for s in &mut sites {
            if s.x >= reg.width {
                s.x -= reg.width;
            }
        }
        return Ok(sites);
    }
    Err(Error::config("particles", n, "the disks do not fit in the box at rest (no lattice with spacing >= one diameter holds them)"))
}

/// Velocities of magnitude `speed` in uniformly random directions.
pub fn random_velocities(n: usize, speed: f64, rng: &mut Xoshiro256PlusPlus) -> Vec<Vec2> {
    (0..n)
        .map(|_| {
            let a = rng.random::<f64>() * std::f64::consts::TAU;
            Vec2::new(speed * a.cos(), speed * a.sin())
        })
        .collect()
}

/// Removes the mean velocity and rescales so the mean kinetic energy stays ½ m speed²: a box
/// periodic in both directions then has no drift to mistake for temperature.
pub fn remove_drift(v: &mut [Vec2], speed: f64) {
    if v.len() < 2 {
        return;
    }
    let n = v.len() as f64;
    let mean = (1.0 / n) * v.iter().fold(Vec2::ZERO, |s, &x| s + x);
    for x in v.iter_mut() {
        *x -= mean;
    }
    let ms = v.iter().map(|x| x.norm2()).sum::<f64>() / n;
    if ms > 0.0 {
        let k = speed / ms.sqrt();
        for x in v.iter_mut() {
            *x = k * *x;
        }
    }
}
