//! What the engine's allocations hold, part by part: the per-particle state, the cell grid, the
//! calendar, the measurement, the optional observers and the snapshots. `vibrobox bench`
//! divides the per-particle parts by N (bytes per particle); the measurement, the observers and
//! the snapshots are sized by the config and the run instead.

use super::{Disk, Engine, Slot};
use crate::calendar::Calendar;
use crate::vector::Vector;
use std::mem::size_of;

/// Bytes of heap memory the engine holds, by part (capacities, not lengths: what is allocated).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HeapBytes {
    /// Stored particle states (position, velocity, local time, spin).
    pub particles: usize,
    /// Collision stamps and the times of the last collisions (the TC model's clocks).
    pub stamps: usize,
    /// Predicted events (pair, wall and cell candidates) per particle.
    pub slots: usize,
    /// The cell grid: cell heads and tables, the linked lists and the periodic wraps.
    pub grid: usize,
    /// The event calendar.
    pub calendar: usize,
    /// Block sums, profiles and the time series (grows with the number of samples).
    pub measurement: usize,
    /// The velocity histograms and coarse-grained fields, when the config asks for them.
    pub observers: usize,
    /// Recorded snapshots.
    pub frames: usize,
}

impl HeapBytes {
    /// The parts that scale with the number of particles (what bytes per particle measures).
    pub fn per_particle_parts(&self) -> usize {
        self.particles + self.stamps + self.slots + self.grid + self.calendar
    }

    /// Everything.
    pub fn total(&self) -> usize {
        self.per_particle_parts() + self.measurement + self.observers + self.frames
    }

    /// The parts by name, in a fixed order (for the binding and reports).
    pub fn parts(&self) -> [(&'static str, usize); 8] {
        [
            ("particles", self.particles),
            ("stamps", self.stamps),
            ("slots", self.slots),
            ("grid", self.grid),
            ("calendar", self.calendar),
            ("measurement", self.measurement),
            ("observers", self.observers),
            ("frames", self.frames),
        ]
    }
}

impl<C: Calendar, V: Vector> Engine<C, V> {
    /// Heap memory held by the engine, by part.
    pub fn heap_bytes(&self) -> HeapBytes {
        HeapBytes {
            particles: self.disks.capacity() * size_of::<Disk<V>>() + self.kind.capacity(),
            stamps: self.stamp.capacity() * size_of::<u32>() + self.last_collision.capacity() * size_of::<f64>(),
            slots: self.slots.capacity() * size_of::<Slot>(),
            grid: self.grid.memory_bytes(),
            calendar: self.calendar.memory_bytes(),
            measurement: self.measure.memory_bytes(),
            observers: self.velocities.as_ref().map_or(0, |h| h.memory_bytes())
                + self.coarse_fields.as_ref().map_or(0, |f| f.memory_bytes()),
            // The columns of f64 per particle: x, z, vx, vz and ω in 2D (5), with y, vy and
            // three components of ω in 3D (9).
            frames: self
                .frames
                .iter()
                .map(|f| {
                    (f.x.capacity()
                        + f.y.capacity()
                        + f.z.capacity()
                        + f.vx.capacity()
                        + f.vy.capacity()
                        + f.vz.capacity()
                        + f.omega.capacity())
                        * size_of::<f64>()
                })
                .sum(),
        }
    }

    /// Bytes of memory held by the engine, all parts together.
    pub fn memory_bytes(&self) -> usize {
        self.heap_bytes().total()
    }
}
