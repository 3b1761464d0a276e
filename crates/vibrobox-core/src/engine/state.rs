//! The persistent per-disk state (stored in checkpoints) and the engine's state primitives:
//! bringing a disk's local clock up to date, minimum images, the TC-model clock.

use super::{Engine, WallId, NO_PARTNER, STALE_STAMP, STAMP_BITS, STAMP_LIMIT};
use crate::calendar::Calendar;
use crate::cells::CellGrid;
use crate::collision::PairBodies;
use crate::config::EngineConfig;
use crate::drive::Drive;
use crate::init::from_axes;
use crate::vec2::Vec2;
use crate::vector::Vector;
use serde::{Deserialize, Serialize};

/// Disks start this many diameters above the floor or piston, never exactly on it: a disk at
/// rest in contact with a floor it is pressed against is a contact no impulse can resolve, and
/// the engine would meet it again and again at t = 0.
const START_GAP: f64 = 1e-6;

/// One particle's stored state, valid at its local time `t`: a disk (`Disk<Vec2>`, the
/// default) or a sphere (`Disk<Vec3>`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
// `Vector` already requires serde for the vector and its spin.
#[serde(bound = "")]
#[repr(C)]
pub struct Disk<V: Vector = Vec2> {
    /// Centre position at time `t` [m].
    pub pos: V,
    /// Velocity at time `t` [m/s].
    pub vel: V,
    /// Local time [s].
    pub t: f64,
    /// Angular velocity (constant in flight) [rad/s].
    pub omega: V::Spin,
}

impl<V: Vector> Disk<V> {
    /// Position and velocity at time `t` on the free-flight parabola.
    #[inline(always)]
    pub fn at(&self, t: f64, gravity: f64) -> (V, V) {
        V::flight(self.pos, self.vel, t - self.t, gravity)
    }
}

/// Which wall event a disk will meet next (stored in checkpoints, in four bits of its slot).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[doc(hidden)]
pub enum WallEvent {
    None,
    Lid,
    Piston,
    /// The piston search stopped at its budget: it goes on from the event's time.
    PistonSearch,
    /// The sine's search passed the disk's pair event without a contact: it starts again from
    /// the flight's start, to the bits it would have found, once that event has left the flight
    /// as it is (a stale pair event; a collision predicts everything anew).
    PistonDeferred,
    Side(WallId),
}

impl WallEvent {
    /// Its four-bit code in a slot.
    fn code(self) -> u32 {
        match self {
            WallEvent::None => 0,
            WallEvent::Lid => 1,
            WallEvent::Piston => 2,
            WallEvent::PistonSearch => 3,
            WallEvent::PistonDeferred => 8,
            WallEvent::Side(WallId::Left) => 4,
            WallEvent::Side(WallId::Right) => 5,
            WallEvent::Side(WallId::Front) => 6,
            WallEvent::Side(WallId::Back) => 7,
            // Only side walls are side events (`predict_wall`); a slot read from a file is
            // decoded, never encoded, so this arm is not reached.
            WallEvent::Side(WallId::Piston | WallId::Lid) => 0,
        }
    }

    fn from_code(code: u32) -> WallEvent {
        match code & WALL_MASK {
            1 => WallEvent::Lid,
            2 => WallEvent::Piston,
            3 => WallEvent::PistonSearch,
            4 => WallEvent::Side(WallId::Left),
            5 => WallEvent::Side(WallId::Right),
            6 => WallEvent::Side(WallId::Front),
            7 => WallEvent::Side(WallId::Back),
            8 => WallEvent::PistonDeferred,
            _ => WallEvent::None,
        }
    }
}

/// A disk's predicted events: its best pair candidate, its next wall event and its next cell
/// crossing. Its calendar leaf holds the earliest of the three. 32 bytes: the partner's stamp
/// (25 bits), the wall event (4) and the crossing direction (3) share one word.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[doc(hidden)]
pub struct Slot {
    pub pair_time: f64,
    pub wall_time: f64,
    pub cell_time: f64,
    pub partner: u32,
    tags: u32,
}

/// Bits 0–24 of a slot's tags: the partner's stamp; 25–28: the wall event; 29–31: the crossing
/// direction + 3.
const STAMP_MASK: u32 = STALE_STAMP;
const WALL_SHIFT: u32 = STAMP_BITS;
const WALL_MASK: u32 = 15;
const DIR_SHIFT: u32 = STAMP_BITS + WALL_MASK.count_ones();

impl Slot {
    pub(crate) const EMPTY: Slot = Slot {
        pair_time: f64::INFINITY,
        wall_time: f64::INFINITY,
        cell_time: f64::INFINITY,
        partner: NO_PARTNER,
        // Wall event None (0), crossing direction 0 (code 3).
        tags: 3 << DIR_SHIFT,
    };

    /// The partner's stamp when the pair was predicted (at most `STALE_STAMP`).
    #[inline]
    pub fn partner_stamp(&self) -> u32 {
        self.tags & STAMP_MASK
    }

    #[inline]
    pub fn set_partner_stamp(&mut self, stamp: u32) {
        self.tags = (self.tags & !STAMP_MASK) | (stamp & STAMP_MASK);
    }

    /// The wall event predicted.
    #[inline]
    pub fn wall(&self) -> WallEvent {
        WallEvent::from_code(self.tags >> WALL_SHIFT)
    }

    #[inline]
    pub fn set_wall(&mut self, wall: WallEvent) {
        self.tags = (self.tags & !(WALL_MASK << WALL_SHIFT)) | (wall.code() << WALL_SHIFT);
    }

    /// Whether the wall event's code is one of the nine (a slot read from a file may hold any):
    /// it decodes to an event that encodes back to it.
    #[inline]
    pub(crate) fn wall_code_is_known(&self) -> bool {
        let code = (self.tags >> WALL_SHIFT) & WALL_MASK;
        WallEvent::from_code(code).code() == code
    }

    /// The crossing direction predicted: ±1 along x, ±2 along z, ±3 along y, 0 for none.
    #[inline]
    pub fn cell_dir(&self) -> i8 {
        ((self.tags >> DIR_SHIFT) & 7) as i8 - 3
    }

    #[inline]
    pub fn set_cell_dir(&mut self, dir: i8) {
        let code = (dir.clamp(-3, 3) + 3) as u32;
        self.tags = (self.tags & !(7 << DIR_SHIFT)) | (code << DIR_SHIFT);
    }

    #[inline]
    pub(crate) fn earliest(&self) -> f64 {
        self.pair_time.min(self.wall_time).min(self.cell_time)
    }
}

/// What the bottom of the box is.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Bottom {
    /// The moving piston, on either waveform.
    Piston(Drive),
    /// A fixed floor at this height (a centre touches it one radius above).
    Floor(f64),
    Open,
}

impl<C: Calendar, V: Vector> Engine<C, V> {
    /// Brings disk i's stored state to time t (its local clock catches up) and wraps it into
    /// the box.
    pub(super) fn rebase(&mut self, i: usize, t: f64) {
        if self.profile_top.is_none() {
            self.follow_highest(i, t);
        }
        let d = &mut self.disks[i];
        let (mut p, v) = d.at(t, self.gravity);
        // The cell is kept right by the crossing events; only the periodic wraps they counted
        // are taken out of the coordinates (x − k L is exact here: Sterbenz).
        let [kx, ky, kz] = self.grid.take_images(i);
        *p.axis_mut(0) -= kx as f64 * self.width;
        if V::DIM == 3 {
            *p.axis_mut(1) -= ky as f64 * self.depth;
        }
        if let Some(h) = self.period_z {
            *p.axis_mut(V::DIM - 1) -= kz as f64 * h;
        }
        d.pos = p;
        d.vel = v;
        d.t = t;
    }

    /// Raises `highest` to the highest point of disk i's flight from its local time to `t`,
    /// cut at the end of the warm-up: the apex of the parabola when it lies inside, else the
    /// higher end. Called whenever a trajectory is about to change, and for every disk when
    /// the warm-up's default profile top is fixed, so every flight of the warm-up is counted
    /// exactly once (only the open top, `BoundaryZ::Piston`, which has gravity > 0).
    pub(super) fn follow_highest(&mut self, i: usize, t: f64) {
        let d = self.disks[i];
        let end = t.min(self.measure.start);
        if d.t > end {
            return;
        }
        let (z0, vz0, g) = (d.pos.z(), d.vel.z(), self.gravity);
        let top = if vz0 <= 0.0 {
            z0
        } else if d.t + vz0 / g < end {
            z0 + 0.5 * vz0 * vz0 / g
        } else {
            d.at(end, g).0.z()
        };
        self.highest = self.highest.max(top);
    }

    /// Radius of particle i [m].
    #[inline(always)]
    pub(super) fn radius_of(&self, i: usize) -> f64 {
        // One species (the common case, and the hot path of every prediction): no lookup.
        match self.one_radius {
            Some(r) => r,
            None => self.kinds[self.kind[i] as usize].radius,
        }
    }

    /// Mass of particle i [kg].
    #[inline(always)]
    pub(super) fn mass_of(&self, i: usize) -> f64 {
        self.kinds[self.species_of(i)].mass
    }

    /// The species index of particle i (0 for one species, without reading the table).
    #[inline(always)]
    pub(super) fn species_of(&self, i: usize) -> usize {
        if self.kinds.len() == 1 {
            0
        } else {
            self.kind[i] as usize
        }
    }

    /// The mass shares and radii of particles i and j, for their collision.
    #[inline]
    pub(super) fn bodies(&self, i: usize, j: usize) -> PairBodies {
        self.shares[self.species_of(i) * self.kinds.len() + self.species_of(j)]
    }

    /// Counts a change of particle i's trajectory (a collision): predictions made with its old
    /// stamp are out of date.
    #[inline]
    pub(super) fn bump_stamp(&mut self, i: usize) {
        if self.stamp[i] >= self.stamp_limit {
            self.renumber_stamps();
        }
        self.stamp[i] += 1;
    }

    /// Every stamp back to zero, each slot's partner stamp to zero where its prediction is
    /// current and to `STALE_STAMP` where it is not (no stamp ever equals it).
    #[cold]
    fn renumber_stamps(&mut self) {
        for s in &mut self.slots {
            if s.partner != NO_PARTNER {
                let current = self.stamp[s.partner as usize] == s.partner_stamp();
                s.set_partner_stamp(if current { 0 } else { STALE_STAMP });
            }
        }
        self.stamp.fill(0);
    }

    /// The particles' stamps (tests: they stay at or below the limit).
    #[doc(hidden)]
    pub fn stamps(&self) -> &[u32] {
        &self.stamp
    }

    /// Lowers the stamp limit (tests: renumbering happens every few collisions instead of
    /// every 3.4 × 10⁷ of one particle).
    #[doc(hidden)]
    pub fn set_stamp_limit(&mut self, limit: u32) {
        self.stamp_limit = limit.clamp(1, STAMP_LIMIT);
    }

    #[inline]
    pub(super) fn within_contact_time(&self, i: usize, t: f64) -> bool {
        self.contact_time > 0.0 && t - self.last_collision[i] < self.contact_time
    }

    /// Records a collision of particle i at time t for the TC model (no clock without it).
    #[inline]
    pub(super) fn clock_collision(&mut self, i: usize, t: f64) {
        if let Some(c) = self.last_collision.get_mut(i) {
            *c = t;
        }
    }

    /// The whole periods to take out of separation `d` to make it the minimum image (exact and
    /// antisymmetric: the shift for −d is minus the shift for d, bit for bit).
    #[inline]
    pub(super) fn image_shift(&self, d: V) -> V {
        self.periods(self.image_counts(d))
    }

    /// The separation of `m` whole periods along each axis (m = 0 along an axis without
    /// images gives +0, as no shift at all).
    #[inline]
    pub(super) fn periods(&self, m: [f64; 3]) -> V {
        from_axes([self.width * m[0], self.depth * m[1], self.period_z.unwrap_or(0.0) * m[2]])
    }

    /// The whole numbers of periods (x, y, z; 0 along an axis without images) that
    /// [`Self::image_shift`] takes out of `d`.
    #[inline]
    pub(super) fn image_counts(&self, d: V) -> [f64; 3] {
        let mut m = [0.0; 3];
        let dx = d.axis(0);
        if dx.abs() > self.half_width {
            m[0] = (dx / self.width).round();
        }
        if V::DIM == 3 {
            let dy = d.axis(1);
            if dy.abs() > self.half_depth {
                m[1] = (dy / self.depth).round();
            }
        }
        if let Some(h) = self.period_z {
            let dz = d.z();
            if dz.abs() > 0.5 * h {
                m[2] = (dz / h).round();
            }
        }
        m
    }

    /// Minimum-image separation.
    #[inline]
    pub(super) fn min_image(&self, d: V) -> V {
        d - self.image_shift(d)
    }
}

/// How far above the floor or piston the lowest disks start: START_GAP diameters, or less in a
/// box with less room than that.
pub(super) fn start_gap(cfg: &EngineConfig) -> f64 {
    let (small, large) = (cfg.smallest_diameter(), cfg.largest_diameter());
    (START_GAP * small).min(0.25 * (cfg.height - large)).max(0.0)
}

/// The cell of grid `g` holding position `p` (y ignored in 2D).
#[inline]
pub(super) fn cell_at<V: Vector>(g: &CellGrid, p: V) -> usize {
    let y = if V::DIM == 3 { p.axis(1) } else { 0.0 };
    g.locate3(p.axis(0), y, p.z())
}

/// Wraps x into [0, l).
#[inline]
pub(crate) fn wrap(x: f64, l: f64) -> f64 {
    if (0.0..l).contains(&x) {
        return x;
    }
    let w = x - l * (x / l).floor();
    if w >= l {
        w - l
    } else {
        w
    }
}

/// Two distinct elements of a slice, mutably.
#[inline]
pub(super) fn pair_mut<T>(v: &mut [T], i: usize, j: usize) -> (&mut T, &mut T) {
    assert!(i != j, "a disk cannot collide with itself");
    if i < j {
        let (a, b) = v.split_at_mut(j);
        (&mut a[i], &mut b[0])
    } else {
        let (a, b) = v.split_at_mut(i);
        (&mut b[0], &mut a[j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three fields sharing a slot's word do not disturb one another: every wall event, every
    /// crossing direction and stamps up to the stale mark come back as they were set.
    #[test]
    fn a_slots_packed_fields_round_trip() {
        use WallId::{Back, Front, Left, Right};
        let walls = [WallEvent::None, WallEvent::Lid, WallEvent::Piston, WallEvent::PistonSearch, WallEvent::PistonDeferred]
            .into_iter()
            .chain([Left, Right, Front, Back].map(WallEvent::Side));
        assert_eq!(std::mem::size_of::<Slot>(), 32);
        for wall in walls {
            for dir in -3..=3i8 {
                for stamp in [0, 1, 12345, STAMP_LIMIT, STALE_STAMP] {
                    let mut s = Slot::EMPTY;
                    assert_eq!((s.wall(), s.cell_dir(), s.partner_stamp()), (WallEvent::None, 0, 0));
                    s.set_cell_dir(dir);
                    s.set_partner_stamp(stamp);
                    s.set_wall(wall);
                    assert_eq!((s.wall(), s.cell_dir(), s.partner_stamp()), (wall, dir, stamp));
                    s.set_partner_stamp(7);
                    assert_eq!((s.wall(), s.cell_dir(), s.partner_stamp()), (wall, dir, 7));
                }
            }
        }
        // Of the sixteen codes a file may hold, the nine events' are known and no other.
        let known: Vec<u32> = (0..16).filter(|&c| Slot { tags: c << WALL_SHIFT, ..Slot::EMPTY }.wall_code_is_known()).collect();
        assert_eq!(known, (0..=8).collect::<Vec<u32>>());
    }
}
