//! One handler per event kind. The collision handlers change velocities and stamps and emit an
//! [`ImpactRecord`]; they never write into the measurement's sums themselves.

use super::prediction::Candidate;
use super::state::pair_mut;
use super::{Bottom, Engine, EventKind, WallEvent, NO_PARTNER};
use super::{Motion, WallId};
use crate::calendar::Calendar;
use crate::collision::{collide_disks, collide_wall, Roughness};
use crate::drive::Drive;
use crate::observe::{kinetic, Contact, ImpactRecord};
use crate::sine::SKIN;
use crate::vector::Vector;

impl<C: Calendar, V: Vector> Engine<C, V> {
    // ----- handlers -------------------------------------------------------------------------

    pub(super) fn on_pair_collision(&mut self, i: usize, j: usize) {
        let t = self.now;
        self.rebase(i, t);
        self.rebase(j, t);
        let dr = self.min_image(self.disks[i].pos - self.disks[j].pos);
        let dist = dr.norm();
        let normal = dr.scale(1.0 / dist);
        let elastic = self.within_contact_time(i, t) || self.within_contact_time(j, t);
        let gn = (self.disks[i].vel - self.disks[j].vel).dot(normal);
        let (r, rough) = if elastic { (1.0, Roughness::SMOOTH) } else { (self.pair_law.coefficient(-gn), self.pair_rough) };
        let bodies = self.bodies(i, j);
        let (a, b) = pair_mut(&mut self.disks, i, j);
        let impact = collide_disks(&mut a.vel, &mut b.vel, &mut a.omega, &mut b.omega, normal, r, rough, &bodies);
        if let Some(imp) = impact {
            self.bump_stamp(i);
            self.bump_stamp(j);
            self.clock_collision(i, t);
            self.clock_collision(j, t);
            let m = self.mass_of(i);
            self.observe(ImpactRecord {
                time: t,
                between: Contact::Pair { i: i.min(j), j: i.max(j), distance: dist },
                impulse: m * imp.normal_impulse_per_mass,
                energy_lost: m * imp.energy_lost_per_mass,
                tc_elastic: elastic,
                wall_velocity: 0.0,
            });
        }
        // The two just collided and are separating, so neither is the other's next partner —
        // unless the box is so narrow (or the neighbour search so global) that another
        // periodic image of the partner is near too.
        let (si, sj) = if self.skip_partner { (j, i) } else { (NO_PARTNER as usize, NO_PARTNER as usize) };
        self.predict_all(i, si);
        self.predict_all(j, sj);
    }

    pub(super) fn on_stale_pair(&mut self, i: usize) {
        self.counters.stale_events += 1;
        self.predict_pair(i, NO_PARTNER as usize);
        self.schedule(i);
    }

    /// Disk i against any wall, in the wall's frame: the law sees the approach speed relative
    /// to the wall, the impulse is along the wall's normal.
    ///
    /// The sine's predictor reports a disk resting on the surface once it has sunk half its
    /// skin, and stops that sinking one skin below the surface (`sine` module doc); the disk
    /// is bounced where it is, except that a disk found deeper than one skin (by rounding, in an
    /// inelastic collapse without the TC model, where successive contacts come ever closer) is
    /// raised to one skin, so that depth cannot creep. Moving it further up would press it into
    /// a disk resting on it. At contact and separating after the bounce, it is not a new
    /// collision (the predictor skips a gap within the skin that opens).
    pub(super) fn on_wall_collision(&mut self, i: usize, id: WallId) {
        let t = self.now;
        self.rebase(i, t);
        let wall = self.walls[id as usize].expect("a wall event names a wall of this box");
        let elastic = self.within_contact_time(i, t);
        let wall_speed = wall.normal_velocity(t);
        let approach = (self.disks[i].vel.dot(wall.normal) - wall_speed).abs();
        let (r, rough) = if elastic { (1.0, Roughness::SMOOTH) } else { (wall.law.coefficient(approach), wall.rough) };
        let (radius, m) = (self.radius_of(i), self.mass_of(i));
        let d = &mut self.disks[i];
        if let Some(imp) = collide_wall(&mut d.vel, &mut d.omega, wall.normal, wall_speed, r, rough, radius) {
            if let Motion::Piston(Drive::Sine(p)) = wall.motion {
                let deepest = p.height(t) + radius - SKIN;
                if d.pos.z() < deepest {
                    *d.pos.axis_mut(V::DIM - 1) = deepest;
                }
            }
            self.bump_stamp(i);
            self.clock_collision(i, t);
            self.observe(ImpactRecord {
                time: t,
                between: Contact::Wall { i, wall: id },
                impulse: m * imp.normal_impulse_per_mass,
                energy_lost: m * imp.energy_lost_per_mass,
                tc_elastic: elastic,
                wall_velocity: wall_speed,
            });
        }
        self.predict_all(i, NO_PARTNER as usize);
    }

    /// Passes what a collision did to the counters, the cumulative wall momenta, the
    /// measurement and the trace.
    fn observe(&mut self, rec: ImpactRecord) {
        let c = &mut self.counters;
        c.tc_elastic_collisions += rec.tc_elastic as u64;
        let kind = match rec.between {
            Contact::Pair { i, j, .. } => {
                c.pair_collisions += 1;
                EventKind::PairCollision { i, j }
            }
            Contact::Wall { i, wall } => {
                match wall {
                    WallId::Piston => {
                        c.piston_collisions += 1;
                        self.piston_momentum += rec.impulse;
                    }
                    WallId::Lid => {
                        c.lid_collisions += 1;
                        self.lid_momentum += rec.impulse;
                    }
                    WallId::Left | WallId::Right | WallId::Front | WallId::Back => c.side_collisions += 1,
                }
                EventKind::WallCollision { i, wall }
            }
        };
        self.measure.record_impact(&rec);
        if let Some(tr) = self.trace.as_mut() {
            tr.push((rec.time, kind));
        }
    }

    pub(super) fn on_piston_search(&mut self, i: usize) {
        self.counters.piston_searches += 1;
        // A search that stopped at its budget goes on from now; one deferred past the pair
        // event (which was stale: the flight is the same) starts again from the flight's start.
        let t = if self.slots[i].wall() == WallEvent::PistonDeferred { self.disks[i].t } else { self.now };
        self.predict_wall(i, t);
        self.schedule(i);
    }

    pub(super) fn on_cell_crossing(&mut self, i: usize) {
        self.counters.cell_crossings += 1;
        let dir = self.slots[i].cell_dir();
        self.grid.cross(i, dir);
        // Keep the current candidate (even if stale: its stamp will tell), add the new cells
        // (and the large particles, which the new cells may not hold).
        let mut best = Candidate { time: self.slots[i].pair_time, partner: self.slots[i].partner };
        let mut improved = false;
        let a = self.disks[i];
        let ra = self.radius_of(i);
        let mut cells = std::mem::take(&mut self.block_cells);
        let grid = &self.grid;
        let c = grid.cell_of(i);
        let mut consider = |j: usize| {
            if j != i {
                improved |= best.offer(self.pair_time_with(&a, ra, j), j);
            }
        };
        match self.kinds[self.species_of(i)].reach {
            None => {
                let (fresh, nc) = grid.new_near_cells(c, dir);
                for &cell in &fresh[..nc] {
                    grid.members(cell as usize).for_each(&mut consider);
                }
                self.large.iter().for_each(|&j| consider(j as usize));
            }
            Some(reach) => {
                grid.new_block_cells(c, dir, reach, &mut cells);
                for &cell in &cells {
                    grid.members(cell as usize).for_each(&mut consider);
                }
            }
        }
        self.block_cells = cells;
        if improved {
            let s = &mut self.slots[i];
            s.pair_time = best.time.max(self.now);
            s.partner = best.partner;
            s.set_partner_stamp(self.stamp[best.partner as usize]);
        }
        self.predict_cell(i);
        self.schedule(i);
    }

    pub(super) fn on_sample(&mut self) {
        let t = self.now;
        let g = self.gravity;
        // Per species: ½ q m R², the factor of ω² in the rotational energy.
        let half_inertia: Vec<f64> = self.kinds.iter().map(|k| 0.5 * V::INERTIA_Q * k.mass * k.radius * k.radius).collect();
        let mut heights = vec![0.0; self.measure.species()];
        let measuring = t >= self.measure.start && t < self.measure.end;
        if measuring && self.profile_top.is_none() {
            self.fix_profile_top();
        }
        let phase = match self.bottom {
            Bottom::Piston(p) => p.phase(t),
            _ => 0.0,
        };
        let pb = self.measure.phase_bins();
        let phase_bin = (measuring && pb > 0).then(|| ((phase * pb as f64 + 0.5).floor() as usize) % pb);
        let (mut ke, mut rot, mut pe) = (0.0, 0.0, 0.0);
        for k in 0..self.n {
            let d = self.disks[k];
            let s = self.species_of(k);
            let m = self.kinds[s].mass;
            let (p, v) = d.at(t, g);
            let e = kinetic(m, v);
            ke += e;
            rot += V::spin_energy(half_inertia[s], d.omega);
            pe += m * g * p.z();
            if measuring {
                let z = match self.period_z {
                    Some(h) => p.z() - h * (p.z() / h).floor(),
                    None => p.z(),
                };
                self.measure.profile_disk(z, e, phase_bin, s);
                if let Some(h) = heights.get_mut(s) {
                    *h += z;
                }
            }
        }
        if measuring {
            self.measure.profile_sample(phase_bin);
            if !heights.is_empty() {
                let cfg_species = &self.cfg.species;
                for (h, sp) in heights.iter_mut().zip(cfg_species) {
                    *h /= sp.particles as f64;
                }
                self.measure.record_species_heights(t, &heights);
            }
        }
        // The observers a config asked for read every particle's state at this time.
        let (block, states) = (self.measure.block_index(t), self.disks.iter().map(|d| d.at(t, g)));
        if let Some(h) = self.velocities.as_mut() {
            h.sample(t, block, states.clone());
        }
        if let (Some(f), Some(b)) = (self.coarse_fields.as_mut(), block) {
            // Each particle's weight is its mass over the first species' (1 for one species).
            let m0 = self.kinds[0].mass;
            let weights: Vec<f64> = self.kinds.iter().map(|k| k.mass / m0).collect();
            f.sample_weighted(b, phase_bin, states.zip(&self.kind).map(|((p, v), &k)| (p, v, weights[k as usize])));
        }
        if let Some(b) = self.measure.block(t) {
            b.samples += 1.0;
            b.kinetic += ke;
            b.rotational += rot;
        }
        let piston_z = self.piston_height(t);
        let s = &mut self.measure.series;
        s.time.push(t);
        s.piston_phase.push(phase);
        s.piston_z.push(piston_z);
        s.kinetic_energy.push(ke);
        s.rotational_energy.push(rot);
        s.potential_energy.push(pe);
        s.pair_collisions.push(self.counters.pair_collisions);
        s.lid_momentum.push(self.lid_momentum);
        s.piston_momentum.push(self.piston_momentum);
        s.measuring.push(measuring);
        self.counters.samples += 1;
        self.next_sample += 1;
        self.schedule_global();
    }

    /// The open top's default profile range, fixed at the first measured sample: up to the
    /// highest point any particle centre reached in the warm-up (each disk's flight still under
    /// way is counted up to the warm-up's end). The profiles, the velocity histograms' bands and
    /// the coarse-grained fields take it; none of them has counted anything yet.
    pub(crate) fn fix_profile_top(&mut self) {
        for i in 0..self.n {
            self.follow_highest(i, self.measure.start);
        }
        self.set_profile_top(self.highest);
    }

    /// Sets the top of the profiles' range, shared by the observers that bin by height.
    pub(crate) fn set_profile_top(&mut self, top: f64) {
        self.profile_top = Some(top);
        self.measure.set_height_range(top);
        if let Some(h) = self.velocities.as_mut() {
            h.set_height_range(top);
        }
        if let Some(f) = self.coarse_fields.as_mut() {
            f.set_height_range(top);
        }
    }

    pub(super) fn on_snapshot(&mut self) {
        let f = self.frame();
        self.frames.push(f);
        self.next_snapshot += 1;
        self.schedule_global();
    }
}
