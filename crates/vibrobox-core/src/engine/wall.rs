//! Walls: flat, infinitely massive boundaries of the box, all instances of one type.
//!
//! The piston (or the fixed floor that replaces it at amplitude 0) and the lid differ only in
//! their data: which way their normal points into the box, how they move, and which collision
//! law they use. One handler collides a disk with any of them (`collide_wall` in the wall's
//! frame) and emits one [`ImpactRecord`](crate::observe::ImpactRecord); predicting when a disk
//! reaches a wall is the business of the `toi` predictors, chosen by the wall's motion.

use crate::collision::Roughness;
use crate::drive::Drive;
use crate::restitution::Restitution;
use crate::vec2::Vec2;
use crate::vector::Vector;
use serde::{Deserialize, Serialize};

/// Which wall of the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum WallId {
    /// The bottom wall: the piston, or a fixed floor (normal +z).
    Piston,
    /// The top wall (normal −z), at rest.
    Lid,
}

/// How a wall moves along its normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// At rest.
    Fixed,
    /// Driven by the piston's waveform (heights and velocities along +z).
    Piston(Drive),
}

/// One wall: where it faces, how it moves, how disks bounce off it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall<V: Vector = Vec2> {
    /// Which wall this is.
    pub id: WallId,
    /// Unit normal pointing into the box.
    pub normal: V,
    /// Its motion along the normal.
    pub motion: Motion,
    /// Normal restitution law r(v), v the approach speed in the wall's frame.
    pub law: Restitution,
    /// Tangential rule.
    pub rough: Roughness,
}

impl<V: Vector> Wall<V> {
    /// Velocity of the wall along its own normal at time `t` [m/s].
    #[inline]
    pub fn normal_velocity(&self, t: f64) -> f64 {
        match self.motion {
            Motion::Fixed => 0.0,
            // The piston moves along +z; its normal is +z.
            Motion::Piston(p) => p.velocity(t),
        }
    }
}
