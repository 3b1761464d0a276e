//! Prediction: what each disk meets next — its best pair partner among the neighbouring
//! cells, its next wall event, its next cell crossing — and the calendar entries that follow.

use super::{Bottom, Disk, Engine, WallEvent, WallId, NO_PARTNER};
use crate::calendar::Calendar;
use crate::toi::{
    toi_disk_cell_x, toi_disk_cell_z, toi_disk_disk_or_never, toi_disk_floor, toi_disk_lid, Flight, PistonContact, PistonQuery,
};
use crate::vector::Vector;

impl<C: Calendar, V: Vector> Engine<C, V> {
    /// Predicts everything for disk i after its trajectory changed (`skip`: a disk known not
    /// to be its next partner).
    pub(super) fn predict_all(&mut self, i: usize, skip: usize) {
        self.predict_pair(i, skip);
        let t = self.disks[i].t;
        self.predict_wall(i, t);
        self.predict_cell(i);
        self.schedule(i);
    }

    /// Best pair candidate of disk i among its neighbours, other than `skip`: the particles in
    /// the block of cells around its own (its reach's block, for a large one), and the large
    /// particles wherever they are.
    pub(super) fn predict_pair(&mut self, i: usize, skip: usize) {
        let mut best = Candidate::NONE;
        let a = self.disks[i];
        let ra = self.radius_of(i);
        let mut cells = std::mem::take(&mut self.block_cells);
        let g = &self.grid;
        let c = g.cell_of(i);
        let mut consider = |j: usize| {
            if j != i && j != skip {
                best.offer(self.pair_time_with(&a, ra, j), j);
            }
        };
        match self.kinds[self.species_of(i)].reach {
            None => {
                let (cells, nc) = g.near_cells(c);
                for &cell in &cells[..nc] {
                    g.members(cell as usize).for_each(&mut consider);
                }
                self.large.iter().for_each(|&j| consider(j as usize));
            }
            Some(reach) => {
                g.block(c, reach, &mut cells);
                for &cell in &cells {
                    g.members(cell as usize).for_each(&mut consider);
                }
            }
        }
        self.block_cells = cells;
        let s = &mut self.slots[i];
        s.pair_time = best.time.max(self.now);
        s.partner = best.partner;
        s.set_partner_stamp(if best.partner == NO_PARTNER { 0 } else { self.stamp[best.partner as usize] });
    }

    /// Contact time of disk `a` (a copy of a stored state, of radius `ra`) with disk j on
    /// their current trajectories, computed at the later of their local times, so that it does
    /// not depend on who asks, or when: the pair (i, j) gives the same bits as (j, i).
    /// `f64::INFINITY` when they never touch on these trajectories.
    #[inline(always)]
    pub(super) fn pair_time_with(&self, a: &Disk<V>, ra: f64, j: usize) -> f64 {
        let b = &self.disks[j];
        let sigma = ra + self.radius_of(j);
        let tr = if b.t > a.t { b.t } else { a.t };
        let (pa, va) = a.at(tr, self.gravity);
        let (pb, vb) = b.at(tr, self.gravity);
        let (dr, dv) = (pa - pb, va - vb);
        // The periodic image is the one nearest *now* (where the grid found the partner), not
        // at tr, which may lie long before now. Gravity cancels in the relative motion.
        let m = self.image_counts(dr + dv.scale(self.now - tr));
        let d0 = dr - self.periods(m);
        let mut t = toi_disk_disk_or_never(d0, dv, sigma);
        // Where the block of cells can hold more than one image of a partner — the twin's single
        // cell, or a box fewer than four cells across (more, for a large particle's block) —
        // the neighbouring images are predicted too. Each disk stays in its cell (within one
        // period) between its events, so the separation moves by less than two periods: images
        // up to two away suffice. Each image is taken out of the separation as one whole number
        // of periods, `L × (m + k)`, the expression a grid that finds the partner nearer to its
        // contact uses for the same image: the twin then predicts the same bits even when the
        // image nearest now is not the one that collides (long flights, as above an open top).
        if self.narrow_x || self.narrow_y || self.narrow_z {
            let kx_max = if self.narrow_x { 2 } else { 0 };
            let ky_max = if self.narrow_y { 2 } else { 0 };
            let kz_max = if self.narrow_z { 2 } else { 0 };
            for kx in -kx_max..=kx_max {
                for ky in -ky_max..=ky_max {
                    for kz in -kz_max..=kz_max {
                        if (kx, ky, kz) != (0, 0, 0) {
                            let shift = self.periods([m[0] + kx as f64, m[1] + ky as f64, m[2] + kz as f64]);
                            let u = toi_disk_disk_or_never(dr - shift, dv, sigma);
                            if u < t {
                                t = u;
                            }
                        }
                    }
                }
            }
        }
        tr + t
    }

    /// Next wall event of disk i, the piston search starting no earlier than `not_before`; after
    /// its pair prediction, whose time bounds the piston's search (`PistonQuery::until`).
    pub(super) fn predict_wall(&mut self, i: usize, not_before: f64) {
        let d = self.disks[i];
        let (z, vz, g) = (d.pos.z(), d.vel.z(), self.gravity);
        let radius = self.radius_of(i);
        let lid = self.lid_height.and_then(|h| toi_disk_lid(z, vz, g, h - radius)).map(|tau| (d.t + tau, WallEvent::Lid));
        let bottom = match self.bottom {
            Bottom::Floor(h) => toi_disk_floor(z, vz, g, h + radius).map(|tau| (d.t + tau, WallEvent::Piston)),
            Bottom::Piston(p) => match p.contact(&PistonQuery {
                flight: Flight { t: d.t, z, vz },
                gravity: g,
                radius,
                not_before,
                until: self.slots[i].pair_time,
            }) {
                PistonContact::At(t) => Some((t, WallEvent::Piston)),
                PistonContact::SearchAgainAt(t) => Some((t, WallEvent::PistonSearch)),
                PistonContact::PastPairEvent(t) => Some((t, WallEvent::PistonDeferred)),
                PistonContact::Never => None,
            },
            Bottom::Open => None,
        };
        let (mut t, mut wall) = match (lid, bottom) {
            (Some(a), Some(b)) => {
                if a.0 <= b.0 {
                    a
                } else {
                    b
                }
            }
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => (f64::INFINITY, WallEvent::None),
        };
        if let Some((ts, side)) = self.side_contact(&d, radius) {
            if ts < t {
                (t, wall) = (ts, WallEvent::Side(side));
            }
        }
        let s = &mut self.slots[i];
        s.wall_time = t.max(self.now);
        s.set_wall(wall);
    }

    /// The next side-wall contact of a disk on its stored trajectory: its centre reaches a
    /// radius from the wall it moves towards (horizontal motion is uniform, so the time is
    /// exact). A disk moving away from a wall — one that just bounced off it, at contact and
    /// separating — does not meet it.
    fn side_contact(&self, d: &Disk<V>, radius: f64) -> Option<(f64, WallId)> {
        let mut best: Option<(f64, WallId)> = None;
        for &(k, extent) in &self.side_axes {
            let (x, v) = (d.pos.axis(k), d.vel.axis(k));
            let (lo, hi) = WallId::sides(k);
            let hit = if v < 0.0 {
                Some(((radius - x) / v, lo))
            } else if v > 0.0 {
                Some(((extent - radius - x) / v, hi))
            } else {
                None
            };
            // A centre already past the contact plane by rounding, still approaching: now.
            if let Some((tau, id)) = hit.map(|(tau, id)| (d.t + tau.max(0.0), id)) {
                if best.map_or(true, |(t, _)| tau < t) {
                    best = Some((tau, id));
                }
            }
        }
        best
    }

    /// Next cell crossing of disk i.
    pub(super) fn predict_cell(&mut self, i: usize) {
        let grid = &self.grid;
        // From the state now, not at the local time: under gravity a disk can leave a cell
        // through the face it came in by, and a root before now would be a crossing already made.
        let now = self.now;
        let (p, v) = self.disks[i].at(now, self.gravity);
        let f = grid.faces3(i);
        // Ties go to x, then y, then z.
        let mut best = toi_disk_cell_x(p.axis(0), v.axis(0), f.lo[0], f.hi[0]);
        if V::DIM == 3 {
            let ey = toi_disk_cell_x(p.axis(1), v.axis(1), f.lo[1], f.hi[1]).map(|(tau, s)| (tau, 3 * s));
            best = first_crossing(best, ey);
        }
        let ez = toi_disk_cell_z(p.z(), v.z(), self.gravity, f.lo[2], f.hi[2]).map(|(tau, s)| (tau, 2 * s));
        let best = first_crossing(best, ez);
        let s = &mut self.slots[i];
        match best {
            Some((tau, dir)) => {
                s.cell_time = now + tau;
                s.set_cell_dir(dir);
            }
            None => s.cell_time = f64::INFINITY,
        }
    }

    #[inline]
    pub(super) fn schedule(&mut self, i: usize) {
        self.calendar.set(i, self.slots[i].earliest());
    }

    pub(super) fn sample_time(&self, k: u64) -> f64 {
        let t = k as f64 * self.cfg.sample_interval;
        if t <= self.measure.end {
            t
        } else {
            f64::INFINITY
        }
    }

    pub(super) fn schedule_global(&mut self) {
        let snap = self.snapshot_times.get(self.next_snapshot).copied().unwrap_or(f64::INFINITY);
        let t = snap.min(self.sample_time(self.next_sample)).max(self.now);
        self.calendar.set(self.n, t);
    }
}

/// The earlier of two optional crossings (time, direction); a tie goes to the first.
#[inline]
fn first_crossing(a: Option<(f64, i8)>, b: Option<(f64, i8)>) -> Option<(f64, i8)> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
        (a, None) => a,
        (None, b) => b,
    }
}

/// The best pair candidate found so far: the earliest time, ties to the lower index, so that
/// the result does not depend on the order the candidates come in.
#[derive(Clone, Copy, Debug)]
pub(super) struct Candidate {
    pub time: f64,
    pub partner: u32,
}

impl Candidate {
    pub const NONE: Candidate = Candidate { time: f64::INFINITY, partner: NO_PARTNER };

    /// Takes (t, j) if it is better; says whether it did. Never (`f64::INFINITY`) is not a
    /// candidate. One branch, rarely taken once a good candidate is in: the conditions are
    /// combined without short-circuits.
    #[inline(always)]
    pub fn offer(&mut self, t: f64, j: usize) -> bool {
        let better = (t < self.time) | ((t == self.time) & ((j as u32) < self.partner) & (t < f64::INFINITY));
        if better {
            self.time = t;
            self.partner = j as u32;
            true
        } else {
            false
        }
    }
}
