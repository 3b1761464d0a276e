//! Walls: flat, infinitely massive boundaries of the box, all instances of one type.
//!
//! The piston (or the fixed floor that replaces it at amplitude 0), the lid and the side walls
//! (x = 0 and x = L_x, and y = 0 and y = L_y in 3D, when the box has them) differ only in their
//! data: which way their normal points into the box, how they move, and which collision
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
    /// The side wall at x = 0 (normal +x).
    Left,
    /// The side wall at x = L_x (normal −x).
    Right,
    /// The side wall at y = 0 (normal +y; 3D).
    Front,
    /// The side wall at y = L_y (normal −y; 3D).
    Back,
}

impl WallId {
    /// The side walls at the low and high end of horizontal axis `k` (0 = x, 1 = y).
    pub fn sides(k: usize) -> (WallId, WallId) {
        if k == 0 {
            (WallId::Left, WallId::Right)
        } else {
            (WallId::Front, WallId::Back)
        }
    }

    /// Whether this is one of the side walls.
    pub fn is_side(self) -> bool {
        !matches!(self, WallId::Piston | WallId::Lid)
    }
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
