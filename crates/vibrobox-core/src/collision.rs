//! Collision rules: instantaneous binary impacts of disks or spheres (any masses and radii), and of one with a
//! flat wall of infinite mass (SPEC §2, §6), written once for any [`Vector`].
//!
//! Conventions: n̂ is the unit normal from partner j (or the wall) to particle i, I = q m (d/2)².
//! In 2D t̂ = n̂.perp() and ω is counter-clockwise positive; in 3D ω is a vector and the contact
//! velocity is G = g_t − (d/2)(ω_i + ω_j) × n̂ (the tangential part rule lives in
//! [`Vector::rough_pair`] and [`Vector::rough_wall`]). The normal restitution r and the tangential
//! restitution β = r_t are numbers here; choosing them (the law r(v), the TC model) is the
//! engine's business. These functions see velocities only, never the engine.

use crate::vector::Vector;

/// What a collision did, for the observers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// Kinetic energy lost, divided by the mass of particle i [m²/s²].
    pub energy_lost_per_mass: f64,
    /// Momentum given to particle i along n̂, divided by its mass [m/s] (≥ 0).
    pub normal_impulse_per_mass: f64,
}

/// Rotational parameters of rough disks: tangential restitution β and inertia factor q.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Roughness {
    /// Tangential restitution r_t ∈ [−1, 1]; −1 is smooth.
    pub beta: f64,
    /// I = q m (d/2)²; ½ for a uniform disk, 2/5 for a uniform sphere.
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

/// The two bodies of a pair collision: how the relative velocity's change is shared, and
/// their radii.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairBodies {
    /// [m_j, m_i] / (m_i + m_j): the share of the change of relative velocity each of i and
    /// j takes (½ and ½ for equal masses; μ / m_i = m_j / (m_i + m_j), μ the reduced mass).
    pub share: [f64; 2],
    /// Radii [R_i, R_j] [m].
    pub radius: [f64; 2],
}

impl PairBodies {
    /// Two equal disks (or spheres) of radius `radius`.
    pub fn equal(radius: f64) -> Self {
        PairBodies { share: [0.5, 0.5], radius: [radius, radius] }
    }

    /// Bodies of masses m_i, m_j and radii R_i, R_j.
    pub fn new(mass: [f64; 2], radius: [f64; 2]) -> Self {
        let total = mass[0] + mass[1];
        PairBodies { share: [mass[1] / total, mass[0] / total], radius }
    }
}

/// Collides disks (or spheres) i and j at contact, with the reduced mass μ = m_i m_j /
/// (m_i + m_j): the impulse is μ (1 + r) |g_n| along n̂.
///
/// `normal` is the unit vector from j to i, `r` the normal restitution applied, `rough` the
/// tangential rule (one q for both), `bodies` their mass shares and radii. Velocities and
/// angular velocities are updated in place; nothing happens (and `None` is returned) when the
/// pair is not approaching. The returned impulse and energy are per m_i. For equal masses
/// every operation gives the bits of the equal-disk rule (the shares are ½, exactly).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn collide_disks<V: Vector>(
    vi: &mut V,
    vj: &mut V,
    omega_i: &mut V::Spin,
    omega_j: &mut V::Spin,
    normal: V,
    r: f64,
    rough: Roughness,
    bodies: &PairBodies,
) -> Option<Impact> {
    let g = *vi - *vj;
    let gn = g.dot(normal);
    if gn >= 0.0 {
        return None;
    }
    // Normal part: g_n' = −r g_n; i takes m_j / (m_i + m_j) of the change, j the rest.
    let [si, sj] = bodies.share;
    let dvi = si * (1.0 + r) * (-gn);
    let dvj = sj * (1.0 + r) * (-gn);
    *vi += normal.scale(dvi);
    *vj -= normal.scale(dvj);
    let mut lost = 0.5 * si * (1.0 - r * r) * gn * gn;
    if !rough.is_smooth() {
        // Tangential part: the contact-point velocity G becomes −β G.
        lost += V::rough_pair(vi, vj, omega_i, omega_j, g, normal, rough, bodies);
    }
    Some(Impact { energy_lost_per_mass: lost, normal_impulse_per_mass: dvi })
}

/// Collides disk i with a flat wall of infinite mass whose normal `normal` points into the box
/// and whose velocity along that normal is `wall_speed` [m/s].
///
/// In the wall's frame u = v − wall_speed n̂: u_n' = −r u_n, and for rough disks the contact
/// velocity G = u·t̂ − (d/2) ω becomes −β G. Returns `None` when the disk is not approaching.
#[inline]
pub fn collide_wall<V: Vector>(
    v: &mut V,
    omega: &mut V::Spin,
    normal: V,
    wall_speed: f64,
    r: f64,
    rough: Roughness,
    radius: f64,
) -> Option<Impact> {
    let un = v.dot(normal) - wall_speed;
    if un >= 0.0 {
        return None;
    }
    let jn = (1.0 + r) * (-un);
    *v += normal.scale(jn);
    let mut lost = 0.5 * (1.0 - r * r) * un * un;
    if !rough.is_smooth() {
        lost += V::rough_wall(v, omega, normal, rough, radius);
    }
    Some(Impact { energy_lost_per_mass: lost, normal_impulse_per_mass: jn })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vec2::Vec2;
    use crate::vector::Vec3;

    /// Total kinetic energy per mass of two equal spheres, rotation included (I = q m R²).
    fn energy3(v: [Vec3; 2], w: [Vec3; 2], q: f64, radius: f64) -> f64 {
        (0..2).map(|k| 0.5 * v[k].norm2() + 0.5 * q * radius * radius * w[k].norm2()).sum()
    }

    #[test]
    fn rough_spheres_reverse_the_contact_velocity_and_keep_momenta() {
        // SPEC §6: G' = −β G with G = g_t − R (ω_i + ω_j) × n̂; linear momentum and the angular
        // momentum about the contact point are conserved; at r = 1, β = 1 the energy (with
        // rotation) is conserved, otherwise the loss is (1 − r²) g_n²/4 + (q/(1+q))(1 − β²) G²/4.
        let (radius, q) = (1e-3, 0.4);
        let n = Vec3::new(0.6, 0.0, 0.8);
        for (r, beta) in [(1.0, 1.0), (0.8, 0.3), (1.0, -0.5), (0.5, 0.9)] {
            let rough = Roughness { beta, q };
            let (mut vi, mut vj) = (Vec3::new(-0.7, 0.3, -1.1), Vec3::new(0.4, -0.2, 0.5));
            let (mut wi, mut wj) = (Vec3::new(100.0, -40.0, 250.0), Vec3::new(-30.0, 80.0, 10.0));
            let contact = |vi: Vec3, vj: Vec3, wi: Vec3, wj: Vec3| {
                let g = vi - vj;
                let gt = g - n.scale(g.dot(n));
                gt - (wi + wj).cross(n).scale(radius)
            };
            let g0 = contact(vi, vj, wi, wj);
            let gn0 = (vi - vj).dot(n);
            let (p0, e0) = (vi + vj, energy3([vi, vj], [wi, wj], q, radius));
            // Angular momentum per mass about the contact point, with centres at ±R n̂.
            let l = |vi: Vec3, vj: Vec3, wi: Vec3, wj: Vec3| {
                n.scale(radius).cross(vi) + n.scale(-radius).cross(vj) + (wi + wj).scale(q * radius * radius)
            };
            let l0 = l(vi, vj, wi, wj);
            let imp = collide_disks(&mut vi, &mut vj, &mut wi, &mut wj, n, r, rough, &PairBodies::equal(radius)).unwrap();
            let g1 = contact(vi, vj, wi, wj);
            assert!((g1 + g0.scale(beta)).norm() < 1e-12 * g0.norm().max(1.0), "r {r} beta {beta}: G' = {g1:?}, G = {g0:?}");
            assert!(((vi - vj).dot(n) + r * gn0).abs() < 1e-12);
            assert!((vi + vj - p0).norm() < 1e-14);
            assert!((l(vi, vj, wi, wj) - l0).norm() < 1e-15, "angular momentum about the contact point");
            let lost = e0 - energy3([vi, vj], [wi, wj], q, radius);
            let expect = 0.25 * (1.0 - r * r) * gn0 * gn0 + 0.25 * (q / (1.0 + q)) * (1.0 - beta * beta) * g0.norm2();
            assert!((lost - expect).abs() < 1e-12 * e0, "lost {lost}, expected {expect}");
            assert!((imp.energy_lost_per_mass - expect).abs() < 1e-12 * e0);
        }
    }

    #[test]
    fn rough_sphere_on_a_moving_wall_reverses_its_contact_velocity() {
        let (radius, q, beta) = (1e-3, 0.4, 0.6);
        let n = Vec3::new(0.0, 0.0, 1.0);
        let (mut v, mut w) = (Vec3::new(0.5, -0.3, -1.0), Vec3::new(200.0, 50.0, -70.0));
        let contact = |v: Vec3, w: Vec3| (v - n.scale(v.dot(n))) - w.cross(n).scale(radius);
        let g0 = contact(v, w);
        collide_wall(&mut v, &mut w, n, 2.0, 0.7, Roughness { beta, q }, radius).unwrap();
        assert!((contact(v, w) + g0.scale(beta)).norm() < 1e-12);
        assert!((v.z - (2.0 + 0.7 * 3.0)).abs() < 1e-12);
        assert_eq!(w.z, -70.0, "spin about the normal is untouched");
    }

    #[test]
    fn head_on_elastic_pair_swaps_velocities() {
        let (mut vi, mut vj) = (Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0));
        let (mut wi, mut wj) = (0.0, 0.0);
        let imp = collide_disks(&mut vi, &mut vj, &mut wi, &mut wj, Vec2::new(1.0, 0.0), 1.0, Roughness::SMOOTH, &PairBodies::equal(1e-3))
            .unwrap();
        assert_eq!(vi, Vec2::new(1.0, 0.0));
        assert_eq!(vj, Vec2::new(-1.0, 0.0));
        assert_eq!(imp.energy_lost_per_mass, 0.0);
    }

    #[test]
    fn separating_pair_is_not_a_collision() {
        let (mut vi, mut vj) = (Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0));
        let (mut wi, mut wj) = (0.0, 0.0);
        assert!(collide_disks(&mut vi, &mut vj, &mut wi, &mut wj, Vec2::new(1.0, 0.0), 0.5, Roughness::SMOOTH, &PairBodies::equal(1e-3))
            .is_none());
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
