//! The vector abstraction the engine is generic over: [`Vec2`] (disks in the (x, z) plane) and
//! [`Vec3`] (spheres in (x, y, z)). The last axis is always z, the vertical one (gravity along
//! −z); the others are horizontal and periodic.
//!
//! Everything that differs between disks and spheres lives behind this trait: the components,
//! the angular velocity (a number about the axis normal to the plane in 2D, a vector in 3D),
//! the moment of inertia factor q (I = q m (d/2)²: ½ for a uniform disk, 2/5 for a uniform
//! sphere) and the tangential part of a rough impact. The event loop, the cell grid, the
//! calendar and the predictors are written once against it.
//!
//! The 2D implementations are the engine's original arithmetic, operation for operation, so a
//! 2D run is bit-identical to the engine before the generalisation (tests/trace_2d.rs).

use crate::collision::{PairBodies, Roughness};
use crate::vec2::Vec2;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Neg, Sub, SubAssign};

/// A position or velocity in 2D or 3D.
pub trait Vector:
    Copy
    + Default
    + PartialEq
    + Debug
    + Send
    + Sync
    + Serialize
    + DeserializeOwned
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    /// Number of axes (2 or 3); axis `DIM − 1` is z.
    const DIM: usize;
    /// The zero vector.
    const ZERO: Self;
    /// Inertia factor q of a uniform particle, I = q m (d/2)².
    const INERTIA_Q: f64;
    /// Angular velocity [rad/s].
    type Spin: Copy + Default + PartialEq + Debug + Send + Sync + Serialize + DeserializeOwned + 'static;

    /// Dot product.
    fn dot(self, o: Self) -> f64;
    /// Squared length.
    #[inline]
    fn norm2(self) -> f64 {
        self.dot(self)
    }
    /// Length.
    #[inline]
    fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    /// `k` times the vector.
    fn scale(self, k: f64) -> Self;
    /// Component `k` (0 = x, then y in 3D, `DIM − 1` = z).
    fn axis(self, k: usize) -> f64;
    /// Component `k`, mutably.
    fn axis_mut(&mut self, k: usize) -> &mut f64;
    /// The vertical component.
    #[inline]
    fn z(self) -> f64 {
        self.axis(Self::DIM - 1)
    }
    /// The vector (0, …, 0, z).
    fn vertical(z: f64) -> Self;
    /// The free flight from (position, velocity) for a time `s` under gravity `g` along −z.
    fn flight(pos: Self, vel: Self, s: f64, g: f64) -> (Self, Self);
    /// |ω|².
    fn spin_norm2(w: Self::Spin) -> f64;
    /// The components of ω (one in 2D, three in 3D), for checks and outputs.
    fn spin_components(w: Self::Spin) -> Vec<f64>;
    /// The angular velocity with these components (one in 2D, three in 3D).
    fn spin_from(c: &[f64]) -> Self::Spin;
    /// Rotational kinetic energy (I/2)|ω|² given I/2 (in 2D written as (I/2) ω ω, the
    /// engine's original order of operations).
    fn spin_energy(half_inertia: f64, w: Self::Spin) -> f64;

    /// The tangential part of a rough collision of two equal particles at contact (SPEC §2 and
    /// §6): the contact velocity G = g_t − (d/2)(ω_i + ω_j) × n̂ becomes −β G. Updates the
    /// velocities and angular velocities; returns the energy lost per mass.
    #[allow(clippy::too_many_arguments)]
    fn rough_pair(
        vi: &mut Self,
        vj: &mut Self,
        wi: &mut Self::Spin,
        wj: &mut Self::Spin,
        g: Self,
        normal: Self,
        rough: Roughness,
        bodies: &PairBodies,
    ) -> f64;

    /// The tangential part of a rough collision with a wall (normal `normal`, at rest in the
    /// frame of `v`'s tangential components): G = v_t − (d/2) ω × n̂ becomes −β G. Returns the
    /// energy lost per mass.
    fn rough_wall(v: &mut Self, w: &mut Self::Spin, normal: Self, rough: Roughness, radius: f64) -> f64;
}

impl Vector for Vec2 {
    const DIM: usize = 2;
    const ZERO: Self = Vec2::ZERO;
    const INERTIA_Q: f64 = 0.5;
    type Spin = f64;

    #[inline(always)]
    fn dot(self, o: Self) -> f64 {
        Vec2::dot(self, o)
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        k * self
    }
    #[inline(always)]
    fn axis(self, k: usize) -> f64 {
        if k == 0 {
            self.x
        } else {
            self.z
        }
    }
    #[inline(always)]
    fn axis_mut(&mut self, k: usize) -> &mut f64 {
        if k == 0 {
            &mut self.x
        } else {
            &mut self.z
        }
    }
    #[inline(always)]
    fn vertical(z: f64) -> Self {
        Vec2::new(0.0, z)
    }
    #[inline(always)]
    fn flight(pos: Self, vel: Self, s: f64, g: f64) -> (Self, Self) {
        (Vec2::new(pos.x + vel.x * s, pos.z + vel.z * s - 0.5 * g * s * s), Vec2::new(vel.x, vel.z - g * s))
    }
    #[inline]
    fn spin_norm2(w: f64) -> f64 {
        w * w
    }
    fn spin_components(w: f64) -> Vec<f64> {
        vec![w]
    }
    fn spin_from(c: &[f64]) -> f64 {
        c[0]
    }
    #[inline]
    fn spin_energy(half_inertia: f64, w: f64) -> f64 {
        half_inertia * w * w
    }

    #[inline]
    fn rough_pair(
        vi: &mut Self,
        vj: &mut Self,
        wi: &mut f64,
        wj: &mut f64,
        g: Self,
        normal: Self,
        rough: Roughness,
        b: &PairBodies,
    ) -> f64 {
        let t = normal.perp();
        let ([si, sj], [ri, rj]) = (b.share, b.radius);
        // Equal radii: R (ω_i + ω_j), the bits of the equal-disk rule.
        let spin = if ri == rj { ri * (*wi + *wj) } else { ri * *wi + rj * *wj };
        let big_g = g.dot(t) - spin;
        let q = rough.q;
        // The tangential impulse is −(1 + β) q μ / (1 + q) G (one q for both bodies); i and j
        // take their mass shares of it, and turn by it over their own radius.
        let k = q * (1.0 + rough.beta) / (1.0 + q);
        *vi -= (k * si * big_g) * t;
        *vj += (k * sj * big_g) * t;
        // (1 + β) s / (R (1 + q)), written so that s = ½ gives (1 + β) / (2 R (1 + q)) exactly.
        *wi += (1.0 + rough.beta) / (ri / si * (1.0 + q)) * big_g;
        *wj += (1.0 + rough.beta) / (rj / sj * (1.0 + q)) * big_g;
        0.5 * si * (q / (1.0 + q)) * (1.0 - rough.beta * rough.beta) * big_g * big_g
    }

    #[inline]
    fn rough_wall(v: &mut Self, w: &mut f64, normal: Self, rough: Roughness, radius: f64) -> f64 {
        let t = normal.perp();
        let big_g = v.dot(t) - radius * *w;
        let q = rough.q;
        let dv = q * (1.0 + rough.beta) / (1.0 + q) * big_g;
        *v -= dv * t;
        *w += (1.0 + rough.beta) / (radius * (1.0 + q)) * big_g;
        0.5 * (q / (1.0 + q)) * (1.0 - rough.beta * rough.beta) * big_g * big_g
    }
}

/// A vector in space: x and y horizontal (periodic), z vertical (up is positive).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vec3 {
    /// First horizontal component.
    pub x: f64,
    /// Second horizontal component.
    pub y: f64,
    /// Vertical component.
    pub z: f64,
}

impl Vec3 {
    /// A vector from its components.
    #[inline]
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }

    /// Cross product (right-handed x, y, z).
    #[inline]
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(self.y * o.z - self.z * o.y, self.z * o.x - self.x * o.z, self.x * o.y - self.y * o.x)
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    #[inline]
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for Vec3 {
    type Output = Vec3;
    #[inline]
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Neg for Vec3 {
    type Output = Vec3;
    #[inline]
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

impl AddAssign for Vec3 {
    #[inline]
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}

impl SubAssign for Vec3 {
    #[inline]
    fn sub_assign(&mut self, o: Vec3) {
        *self = *self - o;
    }
}

impl Vector for Vec3 {
    const DIM: usize = 3;
    const ZERO: Self = Vec3::new(0.0, 0.0, 0.0);
    const INERTIA_Q: f64 = 0.4;
    type Spin = Vec3;

    #[inline(always)]
    fn dot(self, o: Self) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        Vec3::new(k * self.x, k * self.y, k * self.z)
    }
    #[inline(always)]
    fn axis(self, k: usize) -> f64 {
        match k {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }
    #[inline(always)]
    fn axis_mut(&mut self, k: usize) -> &mut f64 {
        match k {
            0 => &mut self.x,
            1 => &mut self.y,
            _ => &mut self.z,
        }
    }
    #[inline(always)]
    fn vertical(z: f64) -> Self {
        Vec3::new(0.0, 0.0, z)
    }
    #[inline(always)]
    fn flight(pos: Self, vel: Self, s: f64, g: f64) -> (Self, Self) {
        (Vec3::new(pos.x + vel.x * s, pos.y + vel.y * s, pos.z + vel.z * s - 0.5 * g * s * s), Vec3::new(vel.x, vel.y, vel.z - g * s))
    }
    #[inline]
    fn spin_norm2(w: Vec3) -> f64 {
        w.dot(w)
    }
    fn spin_components(w: Vec3) -> Vec<f64> {
        vec![w.x, w.y, w.z]
    }
    fn spin_from(c: &[f64]) -> Vec3 {
        Vec3::new(c[0], c[1], c[2])
    }
    #[inline]
    fn spin_energy(half_inertia: f64, w: Vec3) -> f64 {
        half_inertia * w.dot(w)
    }

    #[inline]
    fn rough_pair(
        vi: &mut Self,
        vj: &mut Self,
        wi: &mut Vec3,
        wj: &mut Vec3,
        g: Self,
        normal: Self,
        rough: Roughness,
        b: &PairBodies,
    ) -> f64 {
        let ([si, sj], [ri, rj]) = (b.share, b.radius);
        // Contact velocity of i relative to j at the contact point, tangential part.
        let gt = g - normal.scale(g.dot(normal));
        let spin = if ri == rj { (*wi + *wj).cross(normal).scale(ri) } else { (wi.scale(ri) + wj.scale(rj)).cross(normal) };
        let big_g = gt - spin;
        let q = rough.q;
        let k = q * (1.0 + rough.beta) / (1.0 + q);
        *vi -= big_g.scale(k * si);
        *vj += big_g.scale(k * sj);
        // Angular impulse (−R_i n̂) × J on i and (R_j n̂) × (−J) on j, over I = q m R².
        let nxg = normal.cross(big_g);
        *wi += nxg.scale((1.0 + rough.beta) / (ri / si * (1.0 + q)));
        *wj += nxg.scale((1.0 + rough.beta) / (rj / sj * (1.0 + q)));
        0.5 * si * (q / (1.0 + q)) * (1.0 - rough.beta * rough.beta) * big_g.norm2()
    }

    #[inline]
    fn rough_wall(v: &mut Self, w: &mut Vec3, normal: Self, rough: Roughness, radius: f64) -> f64 {
        let vt = *v - normal.scale(v.dot(normal));
        let big_g = vt - w.cross(normal).scale(radius);
        let q = rough.q;
        *v -= big_g.scale(q * (1.0 + rough.beta) / (1.0 + q));
        *w += normal.cross(big_g).scale((1.0 + rough.beta) / (radius * (1.0 + q)));
        0.5 * (q / (1.0 + q)) * (1.0 - rough.beta * rough.beta) * big_g.norm2()
    }
}
