//! The event loop.
//!
//! How it works (one `step`):
//! 1. Ask the calendar for the earliest leaf. Leaf i < N is disk i's own earliest predicted
//!    event; leaf N is the global clock (next sample or snapshot).
//! 2. The watchdog checks that simulated time is advancing; then the clock is set to the event.
//! 3. One `match` over the typed [`EventKind`], one handler per arm:
//!    - `PairCollision`: both disks are brought to the collision time (their local clocks
//!      catch up), collide, get new stamps, and are predicted again;
//!    - `StalePair`: the partner collided since the prediction (its stamp moved on), so only
//!      this disk's pair candidates are predicted again — its own trajectory is unchanged;
//!    - `LidCollision`, `PistonCollision`: one disk against a wall, then predicted again;
//!    - `PistonSearch`: the piston predictor searched its budget of segments without finding
//!      the contact; it resumes from there;
//!    - `CellCrossing`: the disk moves to the next cell and is predicted only against the three
//!      cells that just became adjacent (no change of trajectory, no new stamp);
//!    - `Sample`, `Snapshot`: the observers read every disk at that time.
//! 4. Only the disks the event touched are re-predicted. No step does O(N) work except the
//!    global events, whose rate is set by the user, not by N.
//!
//! Delayed states: each disk stores (position, velocity) at its own local time `t` and flies on
//! an exact parabola from there. Predictions between two disks are computed at the later of
//! their two local times, from stored states only, so the predicted time does not depend on
//! when or by whom it was computed: the cell grid and its O(N²) twin, the tree calendar and its
//! heap twin, all give bit-identical event sequences.
//!
//! Loop order at the `until` boundary of [`Engine::advance`]: events at times ≤ `until` are
//! processed, then the clock is set to `until`; an event exactly at `until` has happened.

use crate::calendar::{Calendar, TournamentTree};
use crate::cells::CellGrid;
use crate::collision::{collide_disks, collide_wall, Roughness};
use crate::config::{BoundaryZ, EngineConfig, Neighbours};
use crate::error::{Error, Result};
use crate::init::{place_disks, random_velocities, remove_drift, Region};
use crate::observe::{kinetic, Frame, Measurement, Profiles, TimeSeries, Window};
use crate::piston::Piston;
use crate::restitution::Restitution;
use crate::schema::{self, Kind, Table};
use crate::toi::{toi_disk_cell_x, toi_disk_cell_z, toi_disk_disk, toi_disk_floor, toi_disk_lid, toi_disk_piston, PistonContact};
use crate::vec2::Vec2;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Half-periods the piston predictor searches before handing over to a `PistonSearch` event.
const PISTON_SEGMENTS_PER_SEARCH: u32 = 8;
/// Inertia factor of a uniform disk, I = q m (d/2)².
const UNIFORM_DISK_Q: f64 = 0.5;
pub(crate) const NO_PARTNER: u32 = u32::MAX;
/// Disks start this many diameters above the floor or piston, never exactly on it: a disk at
/// rest in contact with a floor it is pressed against is a contact no impulse can resolve, and
/// the engine would meet it again and again at t = 0.
const START_GAP: f64 = 1e-6;

/// One disk's stored state, valid at its local time `t`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct Disk {
    /// Centre position at time `t` [m].
    pub pos: Vec2,
    /// Velocity at time `t` [m/s].
    pub vel: Vec2,
    /// Local time [s].
    pub t: f64,
    /// Angular velocity (constant in flight) [rad/s].
    pub omega: f64,
}

impl Disk {
    /// Position and velocity at time `t` on the free-flight parabola.
    #[inline(always)]
    pub fn at(&self, t: f64, gravity: f64) -> (Vec2, Vec2) {
        let s = t - self.t;
        (
            Vec2::new(self.pos.x + self.vel.x * s, self.pos.z + self.vel.z * s - 0.5 * gravity * s * s),
            Vec2::new(self.vel.x, self.vel.z - gravity * s),
        )
    }
}

/// Which wall a disk will meet next.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[doc(hidden)]
pub enum Wall {
    None,
    Lid,
    Piston,
    PistonSearch,
}

/// A disk's predicted events: its best pair candidate, its next wall event and its next cell
/// crossing. Its calendar leaf holds the earliest of the three.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[doc(hidden)]
pub struct Slot {
    pub pair_time: f64,
    pub partner: u32,
    pub partner_stamp: u64,
    pub wall_time: f64,
    pub wall: Wall,
    pub cell_time: f64,
    pub cell_dir: i8,
}

impl Slot {
    pub(crate) const EMPTY: Slot = Slot {
        pair_time: f64::INFINITY,
        partner: NO_PARTNER,
        partner_stamp: 0,
        wall_time: f64::INFINITY,
        wall: Wall::None,
        cell_time: f64::INFINITY,
        cell_dir: 0,
    };

    #[inline]
    pub(crate) fn earliest(&self) -> f64 {
        self.pair_time.min(self.wall_time).min(self.cell_time)
    }
}

/// What the bottom of the box is.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Bottom {
    Piston(Piston),
    /// A fixed floor; the disk centre touches it at this height.
    Floor(f64),
    Open,
}

/// The kinds of event, as the loop dispatches them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum EventKind {
    /// Disks i and j collide.
    PairCollision {
        /// First disk (whose leaf held the event).
        i: usize,
        /// Its partner.
        j: usize,
    },
    /// Disk i's pair candidate is out of date.
    StalePair {
        /// The disk.
        i: usize,
    },
    /// Disk i hits the lid (top wall).
    LidCollision {
        /// The disk.
        i: usize,
    },
    /// Disk i hits the piston (bottom wall).
    PistonCollision {
        /// The disk.
        i: usize,
    },
    /// The piston search for disk i resumes.
    PistonSearch {
        /// The disk.
        i: usize,
    },
    /// Disk i enters the next cell.
    CellCrossing {
        /// The disk.
        i: usize,
    },
    /// Sample of energies and profiles.
    Sample,
    /// Snapshot of every disk.
    Snapshot,
    /// Nothing will ever happen again (every disk at rest, no sample or snapshot left); the
    /// clock does not move.
    Nothing,
}

/// Event counts since t = 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// Events processed, of every kind.
    pub events: u64,
    /// Disk–disk collisions.
    pub pair_collisions: u64,
    /// Disk–piston (bottom wall) collisions.
    pub piston_collisions: u64,
    /// Disk–lid (top wall) collisions.
    pub lid_collisions: u64,
    /// Collisions made elastic by the TC model.
    pub tc_elastic_collisions: u64,
    /// Cell crossings.
    pub cell_crossings: u64,
    /// Pair events found stale.
    pub stale_events: u64,
    /// Piston searches resumed.
    pub piston_searches: u64,
    /// Samples taken.
    pub samples: u64,
}

impl Counters {
    /// All collisions, of every kind.
    pub fn collisions(&self) -> u64 {
        self.pair_collisions + self.piston_collisions + self.lid_collisions
    }
}

/// The simulation engine, generic over its calendar (the tree by default; the heap twin for
/// differential tests).
#[derive(Clone)]
pub struct Engine<C: Calendar = TournamentTree> {
    pub(crate) cfg: EngineConfig,
    pub(crate) n: usize,
    pub(crate) radius: f64,
    pub(crate) sigma: f64,
    pub(crate) mass: f64,
    pub(crate) gravity: f64,
    pub(crate) width: f64,
    pub(crate) half_width: f64,
    /// Fewer than 4 cells across in x (resp. z, when periodic): the 3 × 3 block of cells then
    /// holds two images of a partner, and both are predicted.
    pub(crate) narrow_x: bool,
    pub(crate) narrow_z: bool,
    /// Whether a pair that just collided may skip each other in their next predictions.
    pub(crate) skip_partner: bool,
    /// Period in z when periodic.
    pub(crate) period_z: Option<f64>,
    /// Height at which a disk centre touches the lid.
    pub(crate) lid_contact: Option<f64>,
    pub(crate) bottom: Bottom,
    // The laws are copies of the config's (workspace: rebuilt from it after a checkpoint).
    pub(crate) pair_law: Restitution,
    pub(crate) piston_law: Restitution,
    pub(crate) lid_law: Restitution,
    pub(crate) pair_rough: Roughness,
    pub(crate) piston_rough: Roughness,
    pub(crate) lid_rough: Roughness,
    pub(crate) contact_time: f64,
    pub(crate) disks: Vec<Disk>,
    pub(crate) stamp: Vec<u64>,
    pub(crate) last_collision: Vec<f64>,
    pub(crate) slots: Vec<Slot>,
    pub(crate) grid: CellGrid,
    /// Not stored in checkpoints: rebuilt exactly from the slots (its order depends only on
    /// the leaf times).
    pub(crate) calendar: C,
    pub(crate) now: f64,
    pub(crate) counters: Counters,
    pub(crate) watch_time: f64,
    pub(crate) watch_events: u64,
    pub(crate) next_sample: u64,
    pub(crate) snapshot_times: Vec<f64>,
    pub(crate) next_snapshot: usize,
    pub(crate) frames: Vec<Frame>,
    pub(crate) measure: Measurement,
    pub(crate) lid_momentum: f64,
    pub(crate) piston_momentum: f64,
    pub(crate) trace: Option<Vec<(f64, EventKind)>>,
}

impl Engine<TournamentTree> {
    /// A new simulation at t = 0 (piston at its lowest point) with the tree calendar.
    pub fn new(cfg: EngineConfig) -> Result<Self> {
        Self::with_calendar(cfg)
    }
}

impl<C: Calendar> Engine<C> {
    /// A new simulation at t = 0 with calendar type `C`.
    pub fn with_calendar(cfg: EngineConfig) -> Result<Self> {
        cfg.validate()?;
        let mut e = Self::skeleton(cfg);
        let cfg = &e.cfg;
        let radius = e.radius;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed);
        let region = match cfg.boundary {
            BoundaryZ::PistonLid => Region {
                width: cfg.width,
                z_lo: -cfg.amplitude + radius + start_gap(cfg),
                z_hi: cfg.height - radius,
                periodic_z: false,
                settle_down: cfg.gravity > 0.0,
            },
            BoundaryZ::Walls => Region {
                width: cfg.width,
                z_lo: radius + start_gap(cfg),
                z_hi: cfg.height - radius,
                periodic_z: false,
                settle_down: cfg.gravity > 0.0,
            },
            BoundaryZ::Periodic => Region { width: cfg.width, z_lo: 0.0, z_hi: cfg.height, periodic_z: true, settle_down: false },
        };
        let positions = place_disks(e.n, cfg.diameter, region, &mut rng)?;
        let mut velocities = random_velocities(e.n, cfg.initial_speed, &mut rng);
        if cfg.boundary == BoundaryZ::Periodic && cfg.gravity == 0.0 {
            remove_drift(&mut velocities, cfg.initial_speed);
        }
        e.disks = positions.iter().zip(&velocities).map(|(&pos, &vel)| Disk { pos, vel, t: 0.0, omega: 0.0 }).collect();
        for (i, d) in e.disks.iter().enumerate() {
            e.grid.insert(i, e.grid.locate(d.pos.x, d.pos.z));
        }
        for i in 0..e.n {
            e.predict_all(i, NO_PARTNER as usize);
        }
        e.schedule_global();
        Ok(e)
    }

    /// Everything that follows from a (validated) config: the geometry, the laws, an empty grid
    /// and measurement, a calendar; disks at rest at the origin, t = 0, nothing predicted. A new
    /// engine places its disks into it; a checkpoint fills in its saved state.
    pub(crate) fn skeleton(cfg: EngineConfig) -> Self {
        let n = cfg.particles;
        let radius = 0.5 * cfg.diameter;
        let (z_min, span) = match cfg.boundary {
            BoundaryZ::PistonLid => (-cfg.amplitude, cfg.height + cfg.amplitude),
            BoundaryZ::Walls | BoundaryZ::Periodic => (0.0, cfg.height),
        };
        let bottom = match cfg.boundary {
            BoundaryZ::PistonLid if cfg.amplitude > 0.0 => Bottom::Piston(Piston::new(cfg.amplitude, cfg.frequency)),
            BoundaryZ::PistonLid | BoundaryZ::Walls => Bottom::Floor(radius),
            BoundaryZ::Periodic => Bottom::Open,
        };
        let periodic = cfg.boundary == BoundaryZ::Periodic;
        let all_pairs = cfg.neighbours == Neighbours::AllPairs;
        // The twin is a grid of one cell: every disk is every disk's candidate, and the only
        // "cell crossings" are through the periodic faces, where the disk is predicted again.
        let cell = if all_pairs { cfg.width.max(span) * 2.0 } else { cfg.diameter };
        let grid = CellGrid::new(cfg.width, z_min, span, cell, periodic, n);
        let rough = |beta: f64| Roughness { beta, q: UNIFORM_DISK_Q };
        let end = cfg.warmup_seconds + cfg.measure_seconds;
        let phase_bins = if matches!(bottom, Bottom::Piston(_)) { cfg.phase_bins } else { 0 };
        let measure = Measurement::new(cfg.warmup_seconds, end, cfg.blocks, z_min, z_min + span, cfg.profile_bins, phase_bins, cfg.width);
        // + 0.0 turns −0.0 into +0.0: the calendar orders times by their bits.
        let mut snapshot_times: Vec<f64> = cfg.snapshot_times.iter().map(|t| t + 0.0).collect();
        snapshot_times.sort_by(f64::total_cmp);
        Engine {
            n,
            radius,
            sigma: cfg.diameter,
            mass: cfg.mass,
            gravity: cfg.gravity,
            width: cfg.width,
            half_width: 0.5 * cfg.width,
            narrow_x: grid.nx < 4,
            narrow_z: periodic && grid.nz < 4,
            skip_partner: !all_pairs && grid.nx >= 4 && (!periodic || grid.nz >= 4),
            period_z: periodic.then_some(cfg.height),
            lid_contact: (!periodic).then_some(cfg.height - radius),
            bottom,
            pair_law: cfg.pair_law,
            piston_law: cfg.piston_law,
            lid_law: cfg.lid_law,
            pair_rough: rough(cfg.pair_tangential_restitution),
            piston_rough: rough(cfg.piston_tangential_restitution),
            lid_rough: rough(cfg.lid_tangential_restitution),
            contact_time: cfg.contact_time,
            disks: vec![Disk::default(); n],
            stamp: vec![0; n],
            last_collision: vec![f64::NEG_INFINITY; n],
            slots: vec![Slot::EMPTY; n],
            grid,
            calendar: C::with_leaves(n + 1),
            now: 0.0,
            counters: Counters::default(),
            watch_time: 0.0,
            watch_events: 0,
            next_sample: 0,
            snapshot_times,
            next_snapshot: 0,
            frames: Vec::new(),
            measure,
            lid_momentum: 0.0,
            piston_momentum: 0.0,
            trace: None,
            cfg,
        }
    }

    /// Restores what a checkpoint does not carry: the calendar, rebuilt from the slots and the
    /// global schedule. The calendar's order depends only on the
    /// leaf times, so this restores it exactly.
    pub(crate) fn rebuild_calendar(&mut self) {
        self.calendar = C::with_leaves(self.n + 1);
        for i in 0..self.n {
            self.schedule(i);
        }
        self.schedule_global();
    }

    /// Records every physical event (collisions) from now on, for differential tests.
    pub fn enable_trace(&mut self) {
        self.trace = Some(Vec::new());
    }

    /// The recorded physical events (time, kind).
    pub fn trace(&self) -> &[(f64, EventKind)] {
        self.trace.as_deref().unwrap_or(&[])
    }

    /// The configuration.
    pub fn config(&self) -> &EngineConfig {
        &self.cfg
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.now
    }

    /// End of the measurement window, warm-up + measurement [s].
    pub fn end_time(&self) -> f64 {
        self.measure.end
    }

    /// Event counts.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Stored disk states (each at its own local time).
    pub fn disks(&self) -> &[Disk] {
        &self.disks
    }

    /// Piston (or floor) height at time `t` [m].
    pub fn piston_height(&self, t: f64) -> f64 {
        match self.bottom {
            Bottom::Piston(p) => p.height(t),
            Bottom::Floor(_) => 0.0,
            Bottom::Open => f64::NAN,
        }
    }

    /// Runs until `until` [s] or until `max_events` events were processed, whichever comes
    /// first. Returns true when the clock reached `until`.
    pub fn advance(&mut self, until: f64, max_events: u64) -> Result<bool> {
        for _ in 0..max_events {
            if self.reached(until) {
                return Ok(true);
            }
            self.step()?;
        }
        Ok(self.reached(until))
    }

    /// Whether nothing is left to do before `until`; if so the clock moves there (it stays put
    /// when `until` is +∞ and nothing will ever happen again).
    fn reached(&mut self, until: f64) -> bool {
        let next = self.calendar.earliest().0;
        if next > until || next == f64::INFINITY {
            if until.is_finite() {
                self.now = self.now.max(until);
            }
            return true;
        }
        false
    }

    /// Runs warm-up and measurement to the end.
    pub fn run(&mut self) -> Result<()> {
        let end = self.end_time();
        self.advance(end, u64::MAX).map(|_| ())
    }

    /// Processes the earliest event and returns what it was.
    pub fn step(&mut self) -> Result<EventKind> {
        let (t, leaf) = self.calendar.earliest();
        if t == f64::INFINITY {
            return Ok(EventKind::Nothing);
        }
        self.watchdog(t)?;
        self.now = t;
        self.counters.events += 1;
        let kind = self.event_of(leaf);
        match kind {
            EventKind::PairCollision { i, j } => self.on_pair_collision(i, j),
            EventKind::StalePair { i } => self.on_stale_pair(i),
            EventKind::LidCollision { i } => self.on_lid_collision(i),
            EventKind::PistonCollision { i } => self.on_piston_collision(i),
            EventKind::PistonSearch { i } => self.on_piston_search(i),
            EventKind::CellCrossing { i } => self.on_cell_crossing(i),
            EventKind::Sample => self.on_sample(),
            EventKind::Snapshot => self.on_snapshot(),
            EventKind::Nothing => {}
        }
        Ok(kind)
    }

    fn watchdog(&mut self, t: f64) -> Result<()> {
        if t - self.watch_time > self.cfg.watchdog_seconds {
            self.watch_time = t;
            self.watch_events = self.counters.events;
        } else if self.counters.events - self.watch_events > self.cfg.watchdog_events {
            return Err(Error::Stall { time: t, events: self.counters.events - self.watch_events, window: self.cfg.watchdog_seconds });
        }
        Ok(())
    }

    fn event_of(&self, leaf: usize) -> EventKind {
        if leaf == self.n {
            let snap = self.snapshot_times.get(self.next_snapshot).copied().unwrap_or(f64::INFINITY);
            return if snap < self.sample_time(self.next_sample) { EventKind::Snapshot } else { EventKind::Sample };
        }
        let s = &self.slots[leaf];
        let i = leaf;
        if s.pair_time <= s.wall_time && s.pair_time <= s.cell_time {
            let j = s.partner as usize;
            if self.stamp[j] == s.partner_stamp {
                EventKind::PairCollision { i, j }
            } else {
                EventKind::StalePair { i }
            }
        } else if s.wall_time <= s.cell_time {
            match s.wall {
                Wall::Lid => EventKind::LidCollision { i },
                Wall::Piston => EventKind::PistonCollision { i },
                Wall::PistonSearch | Wall::None => EventKind::PistonSearch { i },
            }
        } else {
            EventKind::CellCrossing { i }
        }
    }

    // ----- handlers -------------------------------------------------------------------------

    fn on_pair_collision(&mut self, i: usize, j: usize) {
        let t = self.now;
        self.rebase(i, t);
        self.rebase(j, t);
        let dr = self.min_image(self.disks[i].pos - self.disks[j].pos);
        let dist = dr.norm();
        let normal = (1.0 / dist) * dr;
        let elastic = self.within_contact_time(i, t) || self.within_contact_time(j, t);
        let gn = (self.disks[i].vel - self.disks[j].vel).dot(normal);
        let (r, rough) = if elastic { (1.0, Roughness::SMOOTH) } else { (self.pair_law.coefficient(-gn), self.pair_rough) };
        let (a, b) = pair_mut(&mut self.disks, i, j);
        let impact = collide_disks(&mut a.vel, &mut b.vel, &mut a.omega, &mut b.omega, normal, r, rough, self.radius);
        if let Some(imp) = impact {
            self.stamp[i] += 1;
            self.stamp[j] += 1;
            self.last_collision[i] = t;
            self.last_collision[j] = t;
            self.counters.pair_collisions += 1;
            self.counters.tc_elastic_collisions += elastic as u64;
            let m = self.mass;
            if let Some(b) = self.measure.block(t) {
                b.pair_collisions += 1.0;
                b.tc_elastic += elastic as u64 as f64;
                b.dissipated += m * imp.energy_lost_per_mass;
                // r_ij · Δp_i = |r_ij| × (momentum given to i along n̂).
                b.virial += m * imp.normal_impulse_per_mass * dist;
            }
            self.record(t, EventKind::PairCollision { i: i.min(j), j: i.max(j) });
        }
        // The two just collided and are separating, so neither is the other's next partner —
        // unless the box is so narrow (or the neighbour search so global) that another
        // periodic image of the partner is near too.
        let (si, sj) = if self.skip_partner { (j, i) } else { (NO_PARTNER as usize, NO_PARTNER as usize) };
        self.predict_all(i, si);
        self.predict_all(j, sj);
    }

    fn on_stale_pair(&mut self, i: usize) {
        self.counters.stale_events += 1;
        self.predict_pair(i, NO_PARTNER as usize);
        self.schedule(i);
    }

    fn on_lid_collision(&mut self, i: usize) {
        let t = self.now;
        self.rebase(i, t);
        let elastic = self.within_contact_time(i, t);
        let speed = self.disks[i].vel.z;
        let (r, rough) = if elastic { (1.0, Roughness::SMOOTH) } else { (self.lid_law.coefficient(speed.abs()), self.lid_rough) };
        let d = &mut self.disks[i];
        if let Some(imp) = collide_wall(&mut d.vel, &mut d.omega, Vec2::new(0.0, -1.0), 0.0, r, rough, self.radius) {
            self.wall_collided(i, t, elastic);
            self.counters.lid_collisions += 1;
            let dp = self.mass * imp.normal_impulse_per_mass;
            self.lid_momentum += dp;
            let m = self.mass;
            if let Some(b) = self.measure.block(t) {
                b.lid_collisions += 1.0;
                b.lid_momentum += dp;
                b.dissipated += m * imp.energy_lost_per_mass;
                b.tc_elastic += elastic as u64 as f64;
            }
            self.record(t, EventKind::LidCollision { i });
        }
        self.predict_all(i, NO_PARTNER as usize);
    }

    fn on_piston_collision(&mut self, i: usize) {
        let t = self.now;
        self.rebase(i, t);
        let elastic = self.within_contact_time(i, t);
        let wall_speed = match self.bottom {
            Bottom::Piston(p) => p.velocity(t),
            _ => 0.0,
        };
        let approach = (self.disks[i].vel.z - wall_speed).abs();
        let (r, rough) = if elastic { (1.0, Roughness::SMOOTH) } else { (self.piston_law.coefficient(approach), self.piston_rough) };
        let d = &mut self.disks[i];
        if let Some(imp) = collide_wall(&mut d.vel, &mut d.omega, Vec2::new(0.0, 1.0), wall_speed, r, rough, self.radius) {
            self.wall_collided(i, t, elastic);
            self.counters.piston_collisions += 1;
            let dp = self.mass * imp.normal_impulse_per_mass;
            self.piston_momentum += dp;
            let m = self.mass;
            if let Some(b) = self.measure.block(t) {
                b.piston_collisions += 1.0;
                b.piston_momentum += dp;
                // Work of the wall on the disk: impulse × wall velocity (SPEC §3, energy balance).
                b.piston_work += dp * wall_speed;
                b.dissipated += m * imp.energy_lost_per_mass;
                b.tc_elastic += elastic as u64 as f64;
            }
            self.record(t, EventKind::PistonCollision { i });
        }
        self.predict_all(i, NO_PARTNER as usize);
    }

    fn on_piston_search(&mut self, i: usize) {
        self.counters.piston_searches += 1;
        let t = self.now;
        self.predict_wall(i, t);
        self.schedule(i);
    }

    fn on_cell_crossing(&mut self, i: usize) {
        self.counters.cell_crossings += 1;
        let dir = self.slots[i].cell_dir;
        let grid = &mut self.grid;
        grid.cross(i, dir);
        let c = grid.cell_of(i);
        // Keep the current candidate (even if stale: its stamp will tell), add the new cells.
        let (mut best_t, mut best_j) = (self.slots[i].pair_time, self.slots[i].partner);
        let mut improved = false;
        let a = self.disks[i];
        let grid = &self.grid;
        let (cells, nc) = grid.new_near_cells(c, dir);
        for &cell in &cells[..nc] {
            for j in grid.members(cell as usize) {
                if j != i {
                    if let Some(t) = self.pair_time_with(&a, j) {
                        if t < best_t || (t == best_t && (j as u32) < best_j) {
                            best_t = t;
                            best_j = j as u32;
                            improved = true;
                        }
                    }
                }
            }
        }
        if improved {
            let s = &mut self.slots[i];
            s.pair_time = best_t.max(self.now);
            s.partner = best_j;
            s.partner_stamp = self.stamp[best_j as usize];
        }
        self.predict_cell(i);
        self.schedule(i);
    }

    fn on_sample(&mut self) {
        let t = self.now;
        let (m, g) = (self.mass, self.gravity);
        let inertia = UNIFORM_DISK_Q * m * self.radius * self.radius;
        let measuring = t >= self.measure.start && t < self.measure.end;
        let phase = match self.bottom {
            Bottom::Piston(p) => p.phase(t),
            _ => 0.0,
        };
        let pb = self.measure.phase_bins();
        let phase_bin = (measuring && pb > 0).then(|| ((phase * pb as f64 + 0.5).floor() as usize) % pb);
        let (mut ke, mut rot, mut pe) = (0.0, 0.0, 0.0);
        for k in 0..self.n {
            let d = self.disks[k];
            let (p, v) = d.at(t, g);
            let e = kinetic(m, v);
            ke += e;
            rot += 0.5 * inertia * d.omega * d.omega;
            pe += m * g * p.z;
            if measuring {
                let z = match self.period_z {
                    Some(h) => p.z - h * (p.z / h).floor(),
                    None => p.z,
                };
                self.measure.profile_disk(z, e, phase_bin);
            }
        }
        if measuring {
            self.measure.profile_sample(phase_bin);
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

    fn on_snapshot(&mut self) {
        let f = self.frame();
        self.frames.push(f);
        self.next_snapshot += 1;
        self.schedule_global();
    }

    // ----- predictions ----------------------------------------------------------------------

    /// Predicts everything for disk i after its trajectory changed (`skip`: a disk known not
    /// to be its next partner).
    fn predict_all(&mut self, i: usize, skip: usize) {
        self.predict_pair(i, skip);
        let t = self.disks[i].t;
        self.predict_wall(i, t);
        self.predict_cell(i);
        self.schedule(i);
    }

    /// Best pair candidate of disk i among its neighbours, other than `skip`.
    fn predict_pair(&mut self, i: usize, skip: usize) {
        let (mut best_t, mut best_j) = (f64::INFINITY, NO_PARTNER);
        let a = self.disks[i];
        let g = &self.grid;
        let (cells, nc) = g.near_cells(g.cell_of(i));
        for &c in &cells[..nc] {
            for j in g.members(c as usize) {
                if j != i && j != skip {
                    if let Some(t) = self.pair_time_with(&a, j) {
                        if t < best_t || (t == best_t && (j as u32) < best_j) {
                            best_t = t;
                            best_j = j as u32;
                        }
                    }
                }
            }
        }
        let s = &mut self.slots[i];
        s.pair_time = best_t.max(self.now);
        s.partner = best_j;
        s.partner_stamp = if best_j == NO_PARTNER { 0 } else { self.stamp[best_j as usize] };
    }

    /// Contact time of disk `a` (a copy of a stored state) with disk j on their current
    /// trajectories, computed at the later of their local times, so that it does not depend on
    /// who asks, or when: the pair (i, j) gives the same bits as (j, i).
    #[inline(always)]
    fn pair_time_with(&self, a: &Disk, j: usize) -> Option<f64> {
        let b = &self.disks[j];
        let tr = if b.t > a.t { b.t } else { a.t };
        let (pa, va) = a.at(tr, self.gravity);
        let (pb, vb) = b.at(tr, self.gravity);
        let (dr, dv) = (pa - pb, va - vb);
        // The periodic image is the one nearest *now* (where the grid found the partner), not
        // at tr, which may lie long before now. Gravity cancels in the relative motion.
        let shift = self.image_shift(dr + (self.now - tr) * dv);
        let d0 = dr - shift;
        let mut t = toi_disk_disk(d0, dv, self.sigma);
        // Where the 3 × 3 block of cells can hold more than one image of a partner — the twin's
        // single cell, or a box fewer than four cells across — the neighbouring images are
        // predicted too. Each disk stays in its cell (within one period) between its events,
        // so the separation moves by less than two periods: images up to two away suffice.
        if self.narrow_x || self.narrow_z {
            let kx_max = if self.narrow_x { 2 } else { 0 };
            let kz_max = if self.narrow_z { 2 } else { 0 };
            let hz = self.period_z.unwrap_or(0.0);
            for kx in -kx_max..=kx_max {
                for kz in -kz_max..=kz_max {
                    if (kx, kz) != (0, 0) {
                        let image = Vec2::new(kx as f64 * self.width, kz as f64 * hz);
                        t = earlier(t, toi_disk_disk(d0 + image, dv, self.sigma));
                    }
                }
            }
        }
        t.map(|tau| tr + tau)
    }

    /// Next wall event of disk i, the piston search starting no earlier than `not_before`.
    fn predict_wall(&mut self, i: usize, not_before: f64) {
        let d = self.disks[i];
        let (z, vz, g) = (d.pos.z, d.vel.z, self.gravity);
        let lid = self.lid_contact.and_then(|h| toi_disk_lid(z, vz, g, h)).map(|tau| (d.t + tau, Wall::Lid));
        let bottom = match self.bottom {
            Bottom::Floor(c) => toi_disk_floor(z, vz, g, c).map(|tau| (d.t + tau, Wall::Piston)),
            Bottom::Piston(p) => match toi_disk_piston(&p, d.t, z, vz, g, self.radius, not_before, PISTON_SEGMENTS_PER_SEARCH) {
                PistonContact::At(t) => Some((t, Wall::Piston)),
                PistonContact::SearchAgainAt(t) => Some((t, Wall::PistonSearch)),
                PistonContact::Never => None,
            },
            Bottom::Open => None,
        };
        let (t, wall) = match (lid, bottom) {
            (Some(a), Some(b)) => {
                if a.0 <= b.0 {
                    a
                } else {
                    b
                }
            }
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => (f64::INFINITY, Wall::None),
        };
        let s = &mut self.slots[i];
        s.wall_time = t.max(self.now);
        s.wall = wall;
    }

    /// Next cell crossing of disk i.
    fn predict_cell(&mut self, i: usize) {
        let grid = &self.grid;
        // From the state now, not at the local time: under gravity a disk can leave a cell
        // through the face it came in by, and a root before now would be a crossing already made.
        let now = self.now;
        let (p, v) = self.disks[i].at(now, self.gravity);
        let (xlo, xhi, zlo, zhi) = grid.faces(i);
        let ex = toi_disk_cell_x(p.x, v.x, xlo, xhi);
        let ez = toi_disk_cell_z(p.z, v.z, self.gravity, zlo, zhi).map(|(tau, s)| (tau, 2 * s));
        let best = match (ex, ez) {
            (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
            (a, None) => a,
            (None, b) => b,
        };
        let s = &mut self.slots[i];
        match best {
            Some((tau, dir)) => {
                s.cell_time = now + tau;
                s.cell_dir = dir;
            }
            None => s.cell_time = f64::INFINITY,
        }
    }

    #[inline]
    fn schedule(&mut self, i: usize) {
        self.calendar.set(i, self.slots[i].earliest());
    }

    fn sample_time(&self, k: u64) -> f64 {
        let t = k as f64 * self.cfg.sample_interval;
        if t <= self.measure.end {
            t
        } else {
            f64::INFINITY
        }
    }

    fn schedule_global(&mut self) {
        let snap = self.snapshot_times.get(self.next_snapshot).copied().unwrap_or(f64::INFINITY);
        let t = snap.min(self.sample_time(self.next_sample)).max(self.now);
        self.calendar.set(self.n, t);
    }

    // ----- state ------------------------------------------------------------------------------

    /// Brings disk i's stored state to time t (its local clock catches up) and wraps it into
    /// the box.
    fn rebase(&mut self, i: usize, t: f64) {
        let d = &mut self.disks[i];
        let (mut p, v) = d.at(t, self.gravity);
        // The cell is kept right by the crossing events; only the periodic wraps they counted
        // are taken out of the coordinates (x − k L is exact here: Sterbenz).
        let (kx, kz) = self.grid.take_images(i);
        p.x -= kx as f64 * self.width;
        if let Some(h) = self.period_z {
            p.z -= kz as f64 * h;
        }
        d.pos = p;
        d.vel = v;
        d.t = t;
    }

    #[inline]
    fn within_contact_time(&self, i: usize, t: f64) -> bool {
        t - self.last_collision[i] < self.contact_time
    }

    fn wall_collided(&mut self, i: usize, t: f64, elastic: bool) {
        self.stamp[i] += 1;
        self.last_collision[i] = t;
        self.counters.tc_elastic_collisions += elastic as u64;
    }

    fn record(&mut self, t: f64, kind: EventKind) {
        if let Some(tr) = self.trace.as_mut() {
            tr.push((t, kind));
        }
    }

    /// The whole periods to take out of separation `d` to make it the minimum image (exact and
    /// antisymmetric: the shift for −d is minus the shift for d, bit for bit).
    #[inline]
    fn image_shift(&self, d: Vec2) -> Vec2 {
        let mut s = Vec2::ZERO;
        if d.x.abs() > self.half_width {
            s.x = self.width * (d.x / self.width).round();
        }
        if let Some(h) = self.period_z {
            if d.z.abs() > 0.5 * h {
                s.z = h * (d.z / h).round();
            }
        }
        s
    }

    /// Minimum-image separation.
    #[inline]
    fn min_image(&self, d: Vec2) -> Vec2 {
        d - self.image_shift(d)
    }

    // ----- outputs ----------------------------------------------------------------------------

    /// Every disk at the current time.
    pub fn frame(&self) -> Frame {
        let t = self.now;
        let mut f = Frame { time: t, piston_z: self.piston_height(t), ..Frame::default() };
        for d in &self.disks {
            let (p, v) = d.at(t, self.gravity);
            f.x.push(wrap(p.x, self.width));
            f.z.push(match self.period_z {
                Some(h) => wrap(p.z, h),
                None => p.z,
            });
            f.vx.push(v.x);
            f.vz.push(v.z);
            f.omega.push(d.omega);
        }
        f
    }

    /// Snapshots recorded at the requested times.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Time series of every sample so far.
    pub fn timeseries(&self) -> &TimeSeries {
        &self.measure.series
    }

    /// Height profiles so far.
    pub fn profiles(&self) -> Profiles {
        self.measure.profiles()
    }

    /// Time-averaged observables with standard errors, over the blocks completed so far, plus
    /// the run's counters (SPEC §3). The names, kinds and units are those of
    /// [`schema::OBSERVABLES`](crate::schema::OBSERVABLES), table `Summary`.
    pub fn summary(&self) -> BTreeMap<String, f64> {
        let means: Vec<&'static str> = schema::in_table(Table::Summary).filter(|o| o.kind == Kind::Mean).map(|o| o.name).collect();
        let mut out = self.measure.estimate(self.now, |w| means.iter().filter_map(|&name| self.mean(name, w).map(|v| (name, v))).collect());
        for o in schema::in_table(Table::Summary) {
            match o.kind {
                Kind::Mean => {}
                Kind::Count => {
                    out.insert(o.name.to_string(), self.count(o.name).unwrap_or_else(|| panic!("no count named {}", o.name)) as f64);
                }
                // measured_seconds comes with the estimate.
                Kind::Value if o.name == "simulated_seconds" => {
                    out.insert(o.name.to_string(), self.now);
                }
                Kind::Value => debug_assert!(out.contains_key(o.name), "{}", o.name),
            }
        }
        out
    }

    /// The event counts of [`schema::OBSERVABLES`](crate::schema::OBSERVABLES), table
    /// `Counters`, in table order.
    pub fn counter_values(&self) -> Vec<(&'static str, u64)> {
        schema::in_table(Table::Counters)
            .map(|o| (o.name, self.count(o.name).unwrap_or_else(|| panic!("no count named {}", o.name))))
            .collect()
    }

    /// The count called `name`, if there is one.
    fn count(&self, name: &str) -> Option<u64> {
        let c = &self.counters;
        Some(match name {
            "particles" => self.n as u64,
            "events" => c.events,
            "collisions" => c.collisions(),
            "pair_collisions" => c.pair_collisions,
            "piston_collisions" => c.piston_collisions,
            "lid_collisions" => c.lid_collisions,
            "wall_collisions" if self.cfg.boundary == BoundaryZ::Walls => c.piston_collisions + c.lid_collisions,
            "wall_collisions" => 0,
            "tc_elastic_collisions" => c.tc_elastic_collisions,
            "cell_crossings" => c.cell_crossings,
            "stale_events" => c.stale_events,
            "piston_searches" => c.piston_searches,
            "samples" => c.samples,
            _ => return None,
        })
    }

    /// The mean called `name` over a window of block sums, if this box has it.
    fn mean(&self, name: &str, w: Window) -> Option<f64> {
        let (n, width) = (self.n as f64, self.width);
        let (s, tau) = (w.sums, w.seconds);
        let temperature = s.kinetic / s.samples / n;
        // A box periodic in z has neither a bottom wall (the piston, or the floor) nor a top
        // one (the lid): their values are undefined, NaN (null in summary.json), not 0.
        let walls = self.cfg.boundary != BoundaryZ::Periodic;
        Some(match name {
            "lid_collision_rate" | "lid_impulse" | "lid_pressure" | "piston_collision_rate" | "piston_impulse" | "piston_pressure"
                if !walls =>
            {
                f64::NAN
            }
            "lid_collision_rate" => s.lid_collisions / tau,
            "lid_impulse" => s.lid_momentum / s.lid_collisions,
            "lid_pressure" => s.lid_momentum / (tau * width),
            "piston_collision_rate" => s.piston_collisions / tau,
            "piston_impulse" => s.piston_momentum / s.piston_collisions,
            "piston_pressure" => s.piston_momentum / (tau * width),
            "temperature" => temperature,
            "rotational_temperature" => s.rotational / s.samples / n,
            "power_injected" => s.piston_work / tau,
            "power_dissipated" => s.dissipated / tau,
            "pair_collision_rate" => s.pair_collisions / tau,
            "virial_pressure" => (n * temperature + 0.5 * s.virial / tau) / (self.period_z? * width),
            _ => panic!("no mean named {name}"),
        })
    }

    /// Bytes of memory held by the engine.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.disks.capacity() * size_of::<Disk>()
            + self.stamp.capacity() * 8
            + self.last_collision.capacity() * 8
            + self.slots.capacity() * size_of::<Slot>()
            + self.grid.memory_bytes()
            + self.calendar.memory_bytes()
            + self.measure.memory_bytes()
            + self.frames.iter().map(|f| f.x.capacity() * 40).sum::<usize>()
    }

    // ----- invariants -------------------------------------------------------------------------

    /// Verifies the invariants: no overlap beyond 1e-9 d, every disk inside the box, the
    /// calendar consistent with the disks' predictions, every disk in the cell its position
    /// says. O(N); for tests and `--check-every`.
    pub fn check(&self) -> Result<()> {
        let t = self.now;
        let fail = |what: String| Err(Error::Invariant { time: t, what });
        let tol = 1e-9 * self.sigma;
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
        for i in 0..self.n {
            let z = f.z[i];
            if let Some(top) = self.lid_contact {
                if z > top + tol {
                    return fail(format!("disk {i} above the lid by {:.3e} m", z - top));
                }
                let floor = piston + self.radius;
                if z < floor - tol {
                    return fail(format!("disk {i} below the piston by {:.3e} m", floor - z));
                }
            }
        }
        // Overlaps, on a fresh grid independent of the engine's own.
        let (z_min, span) = match (self.period_z, self.cfg.boundary) {
            (Some(h), _) => (0.0, h),
            (None, _) => (-self.cfg.amplitude, self.cfg.height + self.cfg.amplitude),
        };
        let mut g = CellGrid::new(self.width, z_min, span, self.sigma, self.period_z.is_some(), self.n);
        for i in 0..self.n {
            g.insert(i, g.locate(f.x[i], f.z[i]));
        }
        let min2 = (self.sigma * (1.0 - 1e-9)).powi(2);
        for i in 0..self.n {
            let mut bad = None;
            let (cells, nc) = g.near_cells(g.cell_of(i));
            for j in cells[..nc].iter().flat_map(|&c| g.members(c as usize)) {
                if j > i && bad.is_none() {
                    let d = self.min_image(Vec2::new(f.x[i] - f.x[j], f.z[i] - f.z[j]));
                    if d.norm2() < min2 {
                        bad = Some((j, self.sigma - d.norm()));
                    }
                }
            }
            if let Some((j, o)) = bad {
                return fail(format!("disks {i} and {j} overlap by {o:.3e} m ({:.3e} d)", o / self.sigma));
            }
        }
        // Cell membership.
        {
            let grid = &self.grid;
            let ctol = tol + 1e-12 * self.width;
            for (i, d) in self.disks.iter().enumerate() {
                let (p, _) = d.at(t, self.gravity);
                let (xlo, xhi, zlo, zhi) = grid.faces(i);
                if p.x < xlo - ctol || p.x > xhi + ctol || p.z < zlo - ctol || p.z > zhi + ctol {
                    return fail(format!("disk {i} at ({}, {}) is outside its cell [{xlo}, {xhi}] × [{zlo}, {zhi}]", p.x, p.z));
                }
            }
        }
        Ok(())
    }
}

/// How far above the floor or piston the lowest disks start: START_GAP diameters, or less in a
/// box with less room than that.
fn start_gap(cfg: &EngineConfig) -> f64 {
    (START_GAP * cfg.diameter).min(0.25 * (cfg.height - cfg.diameter)).max(0.0)
}

/// The earlier of two optional times.
#[inline]
fn earlier(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(if y < x { y } else { x }),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Wraps x into [0, l).
#[inline]
fn wrap(x: f64, l: f64) -> f64 {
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
fn pair_mut<T>(v: &mut [T], i: usize, j: usize) -> (&mut T, &mut T) {
    assert!(i != j, "a disk cannot collide with itself");
    if i < j {
        let (a, b) = v.split_at_mut(j);
        (&mut a[i], &mut b[0])
    } else {
        let (a, b) = v.split_at_mut(i);
        (&mut b[0], &mut a[j])
    }
}
