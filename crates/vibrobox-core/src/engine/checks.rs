//! The invariants, verified in O(N) for tests and `--check-every`.

use super::state::cell_at;
use super::{Bottom, Engine};
use crate::calendar::Calendar;
use crate::cells::CellGrid;
use crate::error::{Error, Result};
use crate::init::from_axes;
use crate::vector::Vector;

impl<C: Calendar, V: Vector> Engine<C, V> {
    /// Verifies the invariants: no overlap beyond 1e-9 d, every disk inside the box, the
    /// calendar consistent with the disks' predictions, every disk in the cell its position
    /// says. O(N); for tests and `--check-every`.
    ///
    /// On the sine piston a disk may lie up to 1.5 times the predictor's skin (`sine::SKIN`,
    /// 1e-12 m) further below the surface (`Drive::max_depth`): the sine's predictor reports a
    /// disk resting on the surface once it has sunk half the skin, and keeps every disk within
    /// 1.5 skins of it (`sine` module doc, "The depth stays bounded").
    pub fn check(&self) -> Result<()> {
        let t = self.now;
        let fail = |what: String| Err(Error::Invariant { time: t, what });
        let d_min = 2.0 * self.kinds.iter().map(|k| k.radius).fold(f64::INFINITY, f64::min);
        let d_max = 2.0 * self.kinds.iter().map(|k| k.radius).fold(0.0, f64::max);
        let tol = 1e-9 * d_min;
        if !self.calendar.is_consistent() {
            return fail("calendar order is corrupt".into());
        }
        for i in 0..self.n {
            let s = &self.slots[i];
            if self.calendar.time_of(i) != s.earliest() {
                return fail(format!(
                    "disk {i}: calendar holds {} but its earliest prediction is {}",
                    self.calendar.time_of(i),
                    s.earliest()
                ));
            }
            if s.earliest() < t {
                return fail(format!("disk {i}: event at {} lies in the past", s.earliest()));
            }
        }
        let f = self.frame();
        // Containment.
        let piston = self.piston_height(t);
        let depth = match self.bottom {
            Bottom::Piston(drive) => drive.max_depth(),
            _ => 0.0,
        };
        for i in 0..self.n {
            let z = f.z[i];
            let radius = self.radius_of(i);
            if let Some(lid) = self.lid_height {
                let top = lid - radius;
                if z > top + tol {
                    return fail(format!("disk {i} above the lid by {:.3e} m", z - top));
                }
            }
            // The piston (or floor) closes every box not periodic in z, the open top's too.
            if self.period_z.is_none() {
                let floor = piston + radius;
                if z < floor - tol - depth {
                    return fail(format!("disk {i} below the piston by {:.3e} m", floor - z));
                }
            }
        }
        // Side walls: every centre at least a radius inside.
        for &(k, extent) in &self.side_axes {
            for (i, d) in self.disks.iter().enumerate() {
                let x = d.at(t, self.gravity).0.axis(k);
                let radius = self.radius_of(i);
                if x < radius - tol || x > extent - radius + tol {
                    return fail(format!("disk {i} outside the side walls along axis {k}: {x} not in [{radius}, {}]", extent - radius));
                }
            }
        }
        // Overlaps, on a fresh grid independent of the engine's own.
        let (z_min, span) = match (self.period_z, self.cfg.boundary) {
            (Some(h), _) => (0.0, h),
            (None, _) => (-self.cfg.amplitude, self.cfg.height + self.cfg.amplitude),
        };
        let three_d = V::DIM == 3;
        let depth = three_d.then_some(self.depth);
        let closed_y = self.side_axes.iter().any(|&(k, _)| k == 1);
        let closed_x = self.side_axes.iter().any(|&(k, _)| k == 0);
        // Cells as wide as the largest diameter: every touching pair is in one 3 × 3 (× 3) block.
        let mut g =
            CellGrid::new(self.width, depth, z_min, span, d_max, self.period_z.is_some(), self.n).with_closed_sides(closed_x, closed_y);
        let at = |i: usize| -> V { from_axes([f.x[i], if three_d { f.y[i] } else { 0.0 }, f.z[i]]) };
        for i in 0..self.n {
            g.insert(i, cell_at(&g, at(i)));
        }
        for i in 0..self.n {
            let mut bad = None;
            let (cells, nc) = g.near_cells(g.cell_of(i));
            for j in cells[..nc].iter().flat_map(|&c| g.members(c as usize)) {
                if j > i && bad.is_none() {
                    let sigma = self.radius_of(i) + self.radius_of(j);
                    let d = self.min_image(at(i) - at(j));
                    if d.norm2() < (sigma * (1.0 - 1e-9)).powi(2) {
                        bad = Some((j, sigma - d.norm()));
                    }
                }
            }
            if let Some((j, o)) = bad {
                return fail(format!("disks {i} and {j} overlap by {o:.3e} m ({:.3e} d)", o / d_min));
            }
        }
        // Cell membership.
        {
            let grid = &self.grid;
            let ctol = tol + 1e-12 * self.width;
            for (i, d) in self.disks.iter().enumerate() {
                let (p, _) = d.at(t, self.gravity);
                let faces = grid.faces3(i);
                for k in 0..V::DIM {
                    // Axis k of the vector, axis `a` of the grid (x, y, z; no y in 2D).
                    let a = if k == V::DIM - 1 { 2 } else { k };
                    let (lo, hi, x) = (faces.lo[a], faces.hi[a], p.axis(k));
                    if x < lo - ctol || x > hi + ctol {
                        let axis = ["x", "y", "z"][a];
                        return fail(format!("disk {i} at {axis} = {x} is outside its cell [{lo}, {hi}] along {axis}"));
                    }
                }
            }
        }
        Ok(())
    }
}
