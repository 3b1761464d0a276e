//! Initial state: non-overlapping random positions (a triangular lattice of disks when dense;
//! square layers of spheres stacked in each other's hollows, fcc at one-diameter spacing, in 3D)
//! and speeds of one magnitude in random directions, from the portable seeded generator.

use crate::error::{Error, Result};
use crate::vec2::Vec2;
use crate::vector::{Vec3, Vector};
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

/// The vector of `V` with components (x, y, z) (y dropped in 2D).
#[inline]
pub fn from_axes<V: Vector>(c: [f64; 3]) -> V {
    let mut v = V::ZERO;
    *v.axis_mut(0) = c[0];
    if V::DIM == 3 {
        *v.axis_mut(1) = c[1];
    }
    *v.axis_mut(V::DIM - 1) = c[2];
    v
}

/// Initial positions (no overlaps, inside `region`) and velocities (magnitude `speed`, random
/// directions) of `n` disks (`V` = `Vec2`; `region.depth` is unused) or spheres (`Vec3`).
pub fn initial_state<V: Vector>(
    n: usize,
    diameter: f64,
    region: Region3,
    speed: f64,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<(Vec<V>, Vec<V>)> {
    if V::DIM == 3 {
        let p = place_spheres(n, diameter, region, rng)?;
        let v = random_velocities3(n, speed, rng);
        let conv = |a: &[Vec3]| a.iter().map(|q| from_axes([q.x, q.y, q.z])).collect();
        Ok((conv(&p), conv(&v)))
    } else {
        let Region3 { width, z_lo, z_hi, periodic_z, settle_down, .. } = region;
        let p = place_disks(n, diameter, Region { width, z_lo, z_hi, periodic_z, settle_down }, rng)?;
        let v = random_velocities(n, speed, rng);
        let conv = |a: &[Vec2]| a.iter().map(|q| from_axes([q.x, 0.0, q.z])).collect();
        Ok((conv(&p), conv(&v)))
    }
}

/// Removes the centre-of-mass velocity along the axes marked in `axes` (x, then y in 3D, then
/// z) and rescales so the mean square speed stays speed²: along a periodic axis, where momentum
/// is conserved, a box then has no drift to mistake for temperature, and a bed does not drift
/// sideways for ever. `masses`: each particle's, for a mixture; `None` for equal masses (the
/// plain mean velocity).
pub fn remove_drift<V: Vector>(v: &mut [V], axes: &[bool], speed: f64, masses: Option<&[f64]>) {
    if v.len() < 2 || !axes.iter().any(|&a| a) {
        return;
    }
    let n = v.len() as f64;
    let mut mean = match masses {
        None => v.iter().fold(V::ZERO, |s, &x| s + x).scale(1.0 / n),
        Some(m) => {
            let total: f64 = m.iter().sum();
            v.iter().zip(m).fold(V::ZERO, |s, (&x, &mi)| s + x.scale(mi)).scale(1.0 / total)
        }
    };
    for (k, &keep) in axes.iter().enumerate().take(V::DIM) {
        if !keep {
            *mean.axis_mut(k) = 0.0;
        }
    }
    for x in v.iter_mut() {
        *x -= mean;
    }
    let ms = v.iter().map(|x| x.norm2()).sum::<f64>() / n;
    if ms > 0.0 {
        let k = speed / ms.sqrt();
        for x in v.iter_mut() {
            *x = x.scale(k);
        }
    }
}

/// Where sphere centres may be put at t = 0 in a 3D box (periodic in x and y).
#[derive(Clone, Copy, Debug)]
pub struct Region3 {
    /// Box width L_x [m].
    pub width: f64,
    /// Box depth L_y [m].
    pub depth: f64,
    /// Lowest allowed centre height [m].
    pub z_lo: f64,
    /// Highest allowed centre height [m] (exclusive when periodic).
    pub z_hi: f64,
    /// Whether z is periodic (then the region is the whole period).
    pub periodic_z: bool,
    /// Whether gravity pulls the spheres down: then the lattice is filled from the bottom.
    pub settle_down: bool,
}

/// Above this volume fraction random insertion of spheres is slow; go straight to the lattice.
const RANDOM_INSERTION_LIMIT_3D: f64 = 0.2;

/// `n` sphere centres at least `diameter` apart (minimum image in periodic directions): random
/// insertion when dilute, else square layers stacked in the hollows of the layer below (an fcc
/// packing at one-diameter spacing), the widest spacing that holds them.
pub fn place_spheres(n: usize, diameter: f64, region: Region3, rng: &mut Xoshiro256PlusPlus) -> Result<Vec<Vec3>> {
    let height = region.z_hi - region.z_lo + if region.periodic_z { 0.0 } else { diameter };
    let eta = n as f64 * std::f64::consts::PI / 6.0 * diameter.powi(3) / (region.width * region.depth * height);
    let random_first = eta <= RANDOM_INSERTION_LIMIT_3D;
    let placed = if random_first { random_insertion3(n, diameter, region, rng) } else { None };
    let mut p = match placed {
        Some(p) => p,
        None => match lattice3(n, diameter, region, rng) {
            Ok(p) => p,
            Err(e) => (!random_first).then(|| random_insertion3(n, diameter, region, rng)).flatten().ok_or(e)?,
        },
    };
    // Numbered layer by layer, then along y and x: neighbours in space stay near in memory.
    let layer = |q: &Vec3| ((q.z - region.z_lo) / diameter).floor() as i64;
    let row = |q: &Vec3| (q.y / diameter).floor() as i64;
    p.sort_by(|a, b| layer(a).cmp(&layer(b)).then(row(a).cmp(&row(b))).then(a.x.total_cmp(&b.x)));
    Ok(p)
}

fn distance2_3(a: Vec3, b: Vec3, reg: Region3) -> f64 {
    let mut dx = a.x - b.x;
    dx -= reg.width * (dx / reg.width).round();
    let mut dy = a.y - b.y;
    dy -= reg.depth * (dy / reg.depth).round();
    let mut dz = a.z - b.z;
    if reg.periodic_z {
        let h = reg.z_hi - reg.z_lo;
        dz -= h * (dz / h).round();
    }
    dx * dx + dy * dy + dz * dz
}

fn random_insertion3(n: usize, d: f64, reg: Region3, rng: &mut Xoshiro256PlusPlus) -> Option<Vec<Vec3>> {
    let span = reg.z_hi - reg.z_lo;
    let max_buckets = (8 * n).max(1 << 16);
    let nx = ((reg.width / d).floor().min(max_buckets as f64) as usize).max(1);
    let ny = ((reg.depth / d).floor().min((max_buckets / nx) as f64) as usize).max(1);
    let nz = ((span.max(d) / d).floor().min((max_buckets / (nx * ny)) as f64) as usize).max(1);
    let (bw, bd, bh) = (reg.width / nx as f64, reg.depth / ny as f64, span.max(d) / nz as f64);
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nx * ny * nz];
    let mut out: Vec<Vec3> = Vec::with_capacity(n);
    let max_attempts = 2000 * n + 10_000;
    let mut attempts = 0usize;
    while out.len() < n {
        attempts += 1;
        if attempts > max_attempts {
            return None;
        }
        let p = Vec3::new(rng.random::<f64>() * reg.width, rng.random::<f64>() * reg.depth, reg.z_lo + rng.random::<f64>() * span);
        let bx = ((p.x / bw) as usize).min(nx - 1) as isize;
        let by = ((p.y / bd) as usize).min(ny - 1) as isize;
        let bz = (((p.z - reg.z_lo) / bh) as usize).min(nz - 1) as isize;
        let mut ok = true;
        'scan: for dz in -1..=1 {
            let mut z = bz + dz;
            if reg.periodic_z {
                z = z.rem_euclid(nz as isize);
            } else if z < 0 || z >= nz as isize {
                continue;
            }
            for dy in -1..=1 {
                let y = (by + dy).rem_euclid(ny as isize);
                for dx in -1..=1 {
                    let x = (bx + dx).rem_euclid(nx as isize);
                    for &k in &buckets[(z as usize * ny + y as usize) * nx + x as usize] {
                        if distance2_3(p, out[k as usize], reg) < d * d * (1.0 + 1e-9) {
                            ok = false;
                            break 'scan;
                        }
                    }
                }
            }
        }
        if ok {
            buckets[(bz as usize * ny + by as usize) * nx + bx as usize].push(out.len() as u32);
            out.push(p);
        }
    }
    Some(out)
}

/// Square layers of cx × cy sites (spacings a_x = L_x/cx, a_y = L_y/cy ≥ d, tiling the periods
/// exactly), each shifted by (a_x/2, a_y/2) from the one below and b above it, with b the
/// smallest spacing keeping neighbours in adjacent layers, √(a_x²/4 + a_y²/4 + b²), and layers
/// two apart, 2b, at least d apart. The widest layers that hold the spheres are tried first.
fn lattice3(n: usize, d: f64, reg: Region3, rng: &mut Xoshiro256PlusPlus) -> Result<Vec<Vec3>> {
    let span = reg.z_hi - reg.z_lo;
    let min_a = d * (1.0 + 1e-9);
    let (max_cx, max_cy) = ((reg.width / min_a).floor() as usize, (reg.depth / min_a).floor() as usize);
    let mut shapes: Vec<(usize, usize)> = (1..=max_cx.max(1)).flat_map(|cx| (1..=max_cy.max(1)).map(move |cy| (cx, cy))).collect();
    // Fewest layers first (most sites per layer), then the squarest layer.
    shapes.sort_by_key(|&(cx, cy)| (n.div_ceil(cx * cy), cx.abs_diff(cy)));
    for (cx, cy) in shapes {
        let (ax, ay) = (reg.width / cx as f64, reg.depth / cy as f64);
        if ax < min_a || ay < min_a {
            continue;
        }
        let layers = n.div_ceil(cx * cy);
        let b = (min_a * min_a - 0.25 * (ax * ax + ay * ay)).max(0.0).sqrt().max(0.5 * min_a);
        let (fits, dz) = if reg.periodic_z {
            // Layers must tile the period; an odd count breaks the alternating shift, then the
            // layers at the seam need a full spacing d apart.
            let spacing = span / layers as f64;
            (spacing >= b && (layers % 2 == 0 || spacing >= min_a), spacing)
        } else {
            ((layers as f64 - 1.0) * b <= span, b)
        };
        if !fits {
            continue;
        }
        let mut sites = Vec::with_capacity(layers * cx * cy);
        for l in 0..layers {
            let (sx, sy) = if l % 2 == 1 { (0.5 * ax, 0.5 * ay) } else { (0.0, 0.0) };
            for j in 0..cy {
                for i in 0..cx {
                    let x = (i as f64 + 0.25) * ax + sx;
                    let y = (j as f64 + 0.25) * ay + sy;
                    sites.push(Vec3::new(
                        if x >= reg.width { x - reg.width } else { x },
                        if y >= reg.depth { y - reg.depth } else { y },
                        reg.z_lo + l as f64 * dz,
                    ));
                }
            }
        }
        if reg.settle_down {
            let full = (n / (cx * cy)) * cx * cy;
            sites[full..].shuffle(rng);
        } else {
            sites.shuffle(rng);
        }
        sites.truncate(n);
        return Ok(sites);
    }
    Err(Error::config("particles", n, "the spheres do not fit in the box at rest (no lattice with spacing >= one diameter holds them)"))
}

/// Velocities of magnitude `speed` in directions uniform on the sphere.
pub fn random_velocities3(n: usize, speed: f64, rng: &mut Xoshiro256PlusPlus) -> Vec<Vec3> {
    (0..n)
        .map(|_| {
            let cos_t = 2.0 * rng.random::<f64>() - 1.0;
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let a = rng.random::<f64>() * std::f64::consts::TAU;
            Vec3::new(speed * sin_t * a.cos(), speed * sin_t * a.sin(), speed * cos_t)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vector::Vector;
    use rand::SeedableRng;

    fn no_overlap(p: &[Vec3], d: f64, reg: Region3) {
        for i in 0..p.len() {
            assert!((0.0..reg.width).contains(&p[i].x) && (0.0..reg.depth).contains(&p[i].y), "{:?}", p[i]);
            assert!(p[i].z >= reg.z_lo && p[i].z <= reg.z_hi, "{:?}", p[i]);
            for j in 0..i {
                let r2 = distance2_3(p[i], p[j], reg);
                assert!(r2 >= d * d * (1.0 - 1e-12), "spheres {i} and {j} overlap: {}", r2.sqrt() / d);
            }
        }
    }

    #[test]
    fn spheres_are_placed_without_overlap_dilute_and_dense() {
        let d = 0.002;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        // A dilute periodic gas (random insertion), a dense periodic box (eta = 0.45: the
        // lattice) and a bed of 4 layers resting under gravity (the lattice from the bottom).
        let gas = Region3 { width: 0.02, depth: 0.02, z_lo: 0.0, z_hi: 0.02, periodic_z: true, settle_down: false };
        let side = (500.0 * std::f64::consts::PI / 6.0 * d * d * d / 0.45f64).cbrt();
        let dense = Region3 { width: side, depth: side, z_lo: 0.0, z_hi: side, periodic_z: true, settle_down: false };
        let bed = Region3 { width: 0.0201, depth: 0.0161, z_lo: 0.001, z_hi: 0.009, periodic_z: false, settle_down: true };
        for (reg, n) in [(gas, 200), (dense, 500), (bed, 320)] {
            let p = place_spheres(n, d, reg, &mut rng).unwrap();
            assert_eq!(p.len(), n);
            no_overlap(&p, d, reg);
        }
        // The bed (volume fraction 0.46 in its region: the lattice) starts low: 4 layers of 10 x 8,
        // the top one at most 3 d / sqrt 2 above the lowest.
        let p = place_spheres(320, d, bed, &mut rng).unwrap();
        let top = p.iter().map(|q| q.z).fold(f64::MIN, f64::max);
        assert!(top - bed.z_lo <= 3.0 * d / 2f64.sqrt() * (1.0 + 1e-6), "{}", (top - bed.z_lo) / d);
        // Too many spheres for the box is a config error.
        let tiny = Region3 { width: 0.0061, depth: 0.0061, z_lo: 0.0, z_hi: 0.004, periodic_z: false, settle_down: true };
        assert!(place_spheres(100, d, tiny, &mut rng).is_err());
    }

    #[test]
    fn sphere_velocities_have_the_speed_and_no_preferred_direction() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let v = random_velocities3(20_000, 2.0, &mut rng);
        assert!(v.iter().all(|u| (u.norm() - 2.0).abs() < 1e-12));
        // Each component of a uniform direction has mean 0 and mean square 1/3 of speed².
        for k in 0..3 {
            let m = v.iter().map(|u| u.axis(k)).sum::<f64>() / v.len() as f64;
            let ms = v.iter().map(|u| u.axis(k).powi(2)).sum::<f64>() / v.len() as f64;
            assert!(m.abs() < 0.05, "axis {k}: mean {m}");
            assert!((ms / 4.0 - 1.0 / 3.0).abs() < 0.01, "axis {k}: mean square {ms}");
        }
    }
}
