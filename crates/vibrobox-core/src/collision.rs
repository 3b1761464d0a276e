//! Collision rules: instantaneous binary impacts of equal disks, and of a disk with a flat wall
//! of infinite mass (SPEC §2).
//!
//! Conventions: n̂ is the unit normal from partner j (or the wall) to disk i, t̂ = n̂.perp(),
//! ω is counter-clockwise positive, I = q m (d/2)². The normal restitution r and the tangential
//! restitution β = r_t are numbers here; choosing them (the law r(v), the TC model) is the
//! engine's business. These functions see velocities only, never the engine.

use crate::vec2::Vec2;

/// What a collision did, for the observers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// Kinetic energy lost, divided by the disk mass [m²/s²].
    pub energy_lost_per_mass: f64,
    /// Momentum given to disk i along n̂, divided by the disk mass [m/s] (≥ 0).
    pub normal_impulse_per_mass: f64,
}

/// Rotational parameters of rough disks: tangential restitution β and inertia factor q.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Roughness {
    /// Tangential restitution r_t ∈ [−1, 1]; −1 is smooth.
    pub beta: f64,
    /// I = q m (d/2)²; ½ for a uniform disk.
    pub q: f64,
}

impl Roughness {
    /// Smooth disks: the tangential velocity is untouched and ω never changes.
    pub const SMOOTH: Roughness = Roughness { beta: -1.0, q: 0.5 };

    /// True when the tangential part of a collision does nothing.
    #[inline]
    pub fn is_smooth(&self) -> bool {
        self.beta == -1.0
    }
}

/// Collides two equal disks i and j at contact.
///
/// `normal` is the unit vector from j to i, `r` the normal restitution applied, `rough` the
/// tangential rule, `radius` = d/2 [m]. Velocities and angular velocities are updated in place;
/// nothing happens (and `None` is returned) when the pair is not approaching.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn collide_disks(
    vi: &mut Vec2,
    vj: &mut Vec2,
    omega_i: &mut f64,
    omega_j: &mut f64,
    normal: Vec2,
    r: f64,
    rough: Roughness,
    radius: f64,
) -> Option<Impact> {
    let g = *vi - *vj;
    let gn = g.dot(normal);
    if gn >= 0.0 {
        return None;
    }
    // Normal part: g_n' = −r g_n, momentum shared equally (equal masses).
    let jn = 0.5 * (1.0 + r) * (-gn);
    *vi += jn * normal;
    *vj -= jn * normal;
    let mut lost = 0.25 * (1.0 - r * r) * gn * gn;
    if !rough.is_smooth() {
        // Tangential part: the contact-point velocity G becomes −β G.
        let t = normal.perp();
        let big_g = g.dot(t) - radius * (*omega_i + *omega_j);
        let q = rough.q;
        let dv = q * (1.0 + rough.beta) / (2.0 * (1.0 + q)) * big_g;
        *vi -= dv * t;
        *vj += dv * t;
        let dw = (1.0 + rough.beta) / (2.0 * radius * (1.0 + q)) * big_g;
        *omega_i += dw;
        *omega_j += dw;
        lost += 0.25 * (q / (1.0 + q)) * (1.0 - rough.beta * rough.beta) * big_g * big_g;
    }
    Some(Impact { energy_lost_per_mass: lost, normal_impulse_per_mass: jn })
}

/// Collides disk i with a flat wall of infinite mass whose normal `normal` points into the box
/// and whose velocity along that normal is `wall_speed` [m/s].
///
/// In the wall's frame u = v − wall_speed n̂: u_n' = −r u_n, and for rough disks the contact
/// velocity G = u·t̂ − (d/2) ω becomes −β G. Returns `None` when the disk is not approaching.
#[inline]
pub fn collide_wall(v: &mut Vec2, omega: &mut f64, normal: Vec2, wall_speed: f64, r: f64, rough: Roughness, radius: f64) -> Option<Impact> {
    let un = v.dot(normal) - wall_speed;
    if un >= 0.0 {
        return None;
    }
    let jn = (1.0 + r) * (-un);
    *v += jn * normal;
    let mut lost = 0.5 * (1.0 - r * r) * un * un;
    if !rough.is_smooth() {
        let t = normal.perp();
        let big_g = v.dot(t) - radius * *omega;
        let q = rough.q;
        let dv = q * (1.0 + rough.beta) / (1.0 + q) * big_g;
        *v -= dv * t;
        *omega += (1.0 + rough.beta) / (radius * (1.0 + q)) * big_g;
        lost += 0.5 * (q / (1.0 + q)) * (1.0 - rough.beta * rough.beta) * big_g * big_g;
    }
    Some(Impact { energy_lost_per_mass: lost, normal_impulse_per_mass: jn })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_elastic_pair_swaps_velocities() {
        let (mut vi, mut vj) = (Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0));
        let (mut wi, mut wj) = (0.0, 0.0);
        let imp = collide_disks(&mut vi, &mut vj, &mut wi, &mut wj, Vec2::new(1.0, 0.0), 1.0, Roughness::SMOOTH, 1e-3).unwrap();
        assert_eq!(vi, Vec2::new(1.0, 0.0));
        assert_eq!(vj, Vec2::new(-1.0, 0.0));
        assert_eq!(imp.energy_lost_per_mass, 0.0);
    }

    #[test]
    fn separating_pair_is_not_a_collision() {
        let (mut vi, mut vj) = (Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0));
        let (mut wi, mut wj) = (0.0, 0.0);
        assert!(collide_disks(&mut vi, &mut vj, &mut wi, &mut wj, Vec2::new(1.0, 0.0), 0.5, Roughness::SMOOTH, 1e-3).is_none());
    }

    #[test]
    fn moving_floor_reflects_in_its_own_frame() {
        // Floor rising at 2 m/s meets a disk falling at 1 m/s: u_n = -3, r = 0.5 → u_n' = 1.5,
        // so v' = 2 + 1.5 = 3.5 m/s and the impulse per mass is 4.5 m/s.
        let mut v = Vec2::new(0.3, -1.0);
        let mut w = 0.0;
        let imp = collide_wall(&mut v, &mut w, Vec2::new(0.0, 1.0), 2.0, 0.5, Roughness::SMOOTH, 1e-3).unwrap();
        assert!((v.z - 3.5).abs() < 1e-15 && v.x == 0.3);
        assert!((imp.normal_impulse_per_mass - 4.5).abs() < 1e-15);
    }
}
