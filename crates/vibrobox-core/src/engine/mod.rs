//! The event loop, split by phase: [`state`](self) (the stored per-disk state and its
//! primitives), `handlers` (one per event kind), `prediction` (what each disk meets next),
//! `outputs` (frames, summary), `memory` (what the allocations hold) and `checks` (the
//! invariants). This file holds the engine's fields, its construction and the loop itself.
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
//!    - `WallCollision`: one disk against one of the box's [`Wall`]s (the piston or floor, the
//!      lid), all handled alike in the wall's frame, then predicted again;
//!    - `PistonSearch`: the piston predictor searched its budget (half-periods of the two
//!      parabolas, steps or one period of the sine) without finding the contact; it resumes
//!      from there;
//!    - `CellCrossing`: the disk moves to the next cell and is predicted only against the three
//!      cells that just became adjacent (no change of trajectory, no new stamp);
//!    - `Sample`, `Snapshot`: the observers read every disk at that time.
//!
//!    Every collision handler emits an [`ImpactRecord`]; `observe` passes it to the counters
//!    and to the [`Measurement`], which sums it into its blocks.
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

mod checks;
mod handlers;
mod memory;
mod outputs;
mod prediction;
mod state;
mod wall;

pub use memory::HeapBytes;
use state::{cell_at, start_gap};
pub(crate) use state::{wrap, Bottom};
pub use state::{Disk, Slot, WallEvent};
pub use wall::{Motion, Wall, WallId};

use crate::calendar::{Calendar, TournamentTree};
use crate::cells::CellGrid;
use crate::collision::{PairBodies, Roughness};
use crate::config::{BoundarySide, BoundaryZ, EngineConfig, Neighbours};
use crate::drive::Drive;
use crate::error::{Error, Result};
use crate::fields::Fields;
use crate::init::{from_axes, initial_state, remove_drift, Region3};
use crate::observe::{Frame, Measurement};
use crate::restitution::Restitution;
use crate::vec2::Vec2;
use crate::vector::{Vec3, Vector};
use crate::velocities::VelocityHistograms;

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// How much taller than wide the cells of a dilute box are: a disk flies about a mean free
/// path λ ∝ 1/(ρ d) between collisions, crossing about λ / side cells, while each prediction
/// scans the ~9 ρ × cell area disks of its 3 × 3 block. Measured on the paper's bed (20 Hz,
/// r(v); `examples/bench_case.rs`, CPU time per collision against square cells): cells 3 d
/// tall are 1.2× faster at n = 1 (mean ρ d² = 0.048; 4.4 instead of 7.1 events per
/// collision), 1.5 d tall 1.07× at n = 2 (ρ d² = 0.091), while at n = 4 and 8 (ρ d² ≥ 0.17)
/// any larger cell is slower (taller by 1.5: 0.96× and 0.88×), as are cells wider than tall
/// at every n but 1. Hence a height of 0.14 / (ρ d²) diameters, between 1 and 3, with ρ the
/// mean number density over the whole box.
const CELL_STRETCH_DENSITY: f64 = 0.14;
const CELL_STRETCH_MAX: f64 = 3.0;

/// The cells' height in units of their minimum (a diameter) for this box. Measured in 2D only:
/// a 3D box keeps cubic cells until the same comparison has been made for spheres.
fn cell_stretch_z(cfg: &EngineConfig, span: f64) -> f64 {
    if cfg.dimensions == 3 {
        return 1.0;
    }
    let density = if !cfg.is_mixture() {
        let d = cfg.largest_diameter();
        cfg.particles as f64 * d * d / (cfg.width * span)
    } else {
        cfg.size_sum(2) / (cfg.width * span)
    };
    (CELL_STRETCH_DENSITY / density).clamp(1.0, CELL_STRETCH_MAX)
}

pub(crate) const NO_PARTNER: u32 = u32::MAX;

/// Stamps are 25 bits (a slot keeps its partner's in one word with its two tags: 4 bytes per
/// particle and 8 per slot less than 64-bit stamps, counting the padding): before any stamp would
/// pass `STAMP_LIMIT`, every stamp is renumbered from zero (`Engine::renumber_stamps`), and a slot
/// whose prediction was already out of date gets `STALE_STAMP`, which no stamp reaches. Whether
/// each prediction is current is unchanged by the renumbering, so the event sequence is the
/// one 64-bit stamps give (`tests/determinism.rs`).
pub(crate) const STAMP_BITS: u32 = 25;
/// The highest stamp a particle reaches.
pub(crate) const STAMP_LIMIT: u32 = STALE_STAMP - 1;
/// The partner stamp of a prediction that was out of date when the stamps were renumbered.
pub(crate) const STALE_STAMP: u32 = (1 << STAMP_BITS) - 1;

/// A species is *large* when its diameter exceeds this many times the smallest: the cells are
/// then sized for the others, and a large particle looks for its partners in the block of
/// cells its reach covers, while every other particle looks at the large ones directly. Below
/// it (a bidisperse mixture of ratio 2, say) every cell is as wide as the largest diameter.
const LARGE_RATIO: f64 = 2.0;
/// With more large particles than this, looking at every one of them from every prediction
/// costs more than cells as wide as the largest diameter: the cells are sized for those then.
const MAX_LARGE: usize = 64;

/// One species as the engine uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Kind {
    pub radius: f64,
    pub mass: f64,
    /// For a large species, how many cells (x, y, z) its neighbourhood reaches: its partners'
    /// centres are within R + r_max of its own. None: the 3 × 3 (× 3) block.
    pub reach: Option<[usize; 3]>,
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
    /// Disk i hits a wall.
    WallCollision {
        /// The disk.
        i: usize,
        /// The wall.
        wall: WallId,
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
    /// Disk–side wall collisions (boxes with side walls).
    pub side_collisions: u64,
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
        self.pair_collisions + self.piston_collisions + self.lid_collisions + self.side_collisions
    }
}

/// The simulation engine, generic over its calendar (the tree by default; the heap twin for
/// differential tests) and over the dimension: `Engine` (disks in the (x, z) plane, `V` =
/// [`Vec2`]) or [`Engine3d`] (spheres, `V` = [`Vec3`]). One event loop, one grid, one set of
/// predictors for both; what differs lives behind [`Vector`].
#[derive(Clone)]
pub struct Engine<C: Calendar = TournamentTree, V: Vector = Vec2> {
    pub(crate) cfg: EngineConfig,
    pub(crate) n: usize,
    /// The species (one unless the config lists a mixture): radius, mass, reach.
    pub(crate) kinds: Vec<Kind>,
    /// Each particle's species, an index into `kinds` (particles are numbered species by
    /// species, in the config's order).
    pub(crate) kind: Vec<u8>,
    /// How species a and b share a collision: `shares[a * S + b]` for i of a, j of b.
    pub(crate) shares: Vec<PairBodies>,
    /// The particles larger than a cell (their species has a `reach`): every other particle's
    /// prediction looks at them, wherever they are.
    pub(crate) large: Vec<u32>,
    /// Scratch list of cells for the neighbourhood of a large particle.
    pub(crate) block_cells: Vec<u32>,
    /// The radius of every particle when there is one species.
    pub(crate) one_radius: Option<f64>,
    pub(crate) gravity: f64,
    pub(crate) width: f64,
    pub(crate) half_width: f64,
    /// Box depth L_y (3D; 0 in 2D).
    pub(crate) depth: f64,
    pub(crate) half_depth: f64,
    /// The horizontal cross-section the pressures are per: L_x in 2D, L_x L_y in 3D.
    pub(crate) cross_section: f64,
    /// Fewer than 4 cells across in x (resp. y in 3D, z when periodic): the block of cells
    /// around a disk then holds two images of a partner, and both are predicted.
    pub(crate) narrow_x: bool,
    pub(crate) narrow_y: bool,
    pub(crate) narrow_z: bool,
    /// Whether a pair that just collided may skip each other in their next predictions.
    pub(crate) skip_partner: bool,
    /// Period in z when periodic.
    pub(crate) period_z: Option<f64>,
    /// Height of the lid (a particle's centre touches it one radius below).
    pub(crate) lid_height: Option<f64>,
    pub(crate) bottom: Bottom,
    // The laws and walls follow from the config (workspace: rebuilt from it after a checkpoint).
    pub(crate) pair_law: Restitution,
    pub(crate) pair_rough: Roughness,
    /// The walls, indexed by [`WallId`] (`None` where the box has no such wall).
    pub(crate) walls: [Option<Wall<V>>; 6],
    /// The horizontal axes closed by side walls, with their extent: (axis, L) for x (0, L_x)
    /// and, in 3D, y (1, L_y).
    pub(crate) side_axes: Vec<(usize, f64)>,
    pub(crate) contact_time: f64,
    pub(crate) disks: Vec<Disk<V>>,
    /// Per particle: its collisions so far, modulo renumbering (`bump_stamp`), so that a
    /// prediction can tell whether its partner's trajectory changed since.
    pub(crate) stamp: Vec<u32>,
    /// The highest stamp before all are renumbered (`STAMP_LIMIT`; lowered by tests only).
    pub(crate) stamp_limit: u32,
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
    /// The observers a config may ask for, fed at the samples.
    pub(crate) velocities: Option<VelocityHistograms>,
    pub(crate) coarse_fields: Option<Fields>,
    pub(crate) lid_momentum: f64,
    pub(crate) piston_momentum: f64,
    /// The top of the profiles' range [m]; `None` while the open top's default is still being
    /// measured (the highest centre of the warm-up, `highest`).
    pub(crate) profile_top: Option<f64>,
    /// The highest point any particle centre reached so far in the warm-up [m] (−∞ when
    /// `profile_top` is fixed from the start: then it is not followed).
    pub(crate) highest: f64,
    pub(crate) trace: Option<Vec<(f64, EventKind)>>,
}

impl Engine<TournamentTree> {
    /// A new simulation at t = 0 (piston at its lowest point) with the tree calendar.
    pub fn new(cfg: EngineConfig) -> Result<Self> {
        Self::with_calendar(cfg)
    }
}

/// The 3D engine: spheres in a box periodic in x and y.
pub type Engine3d<C = TournamentTree> = Engine<C, Vec3>;

impl Engine<TournamentTree, Vec3> {
    /// A new simulation of spheres (a config with `dimensions = 3`) at t = 0 with the tree
    /// calendar.
    pub fn new_3d(cfg: EngineConfig) -> Result<Self> {
        Self::with_calendar(cfg)
    }
}

impl<C: Calendar, V: Vector> Engine<C, V> {
    /// A new simulation at t = 0 with calendar type `C`.
    pub fn with_calendar(cfg: EngineConfig) -> Result<Self> {
        cfg.validate()?;
        let mut e = Self::skeleton(cfg);
        let cfg = &e.cfg;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed);
        let closed = [cfg.boundary_x == BoundarySide::Walls, V::DIM == 3 && cfg.boundary_y == BoundarySide::Walls];
        let (mut positions, mut velocities) = (Vec::with_capacity(e.n), Vec::with_capacity(e.n));
        for (s, region) in placement_regions(cfg).into_iter().enumerate() {
            let (d, k) = (2.0 * e.kinds[s].radius, e.kinds[s].radius);
            // Side walls: the centres are placed in a periodic box one diameter narrower along
            // each closed axis, then moved by a radius, so they keep their distances and stay a
            // radius from the walls.
            let mut region = region;
            if closed[0] {
                region.width -= d;
            }
            if closed[1] {
                region.depth -= d;
            }
            let count = if cfg.is_mixture() { cfg.species[s].particles } else { e.n };
            let (mut p, v) = initial_state::<V>(count, d, region, cfg.initial_speed, &mut rng)?;
            for p in p.iter_mut() {
                for (axis, &c) in closed.iter().enumerate() {
                    if c {
                        *p.axis_mut(axis) += k;
                    }
                }
            }
            positions.append(&mut p);
            velocities.extend(v);
        }
        // Zero total momentum along every axis where it is conserved: x and y unless closed by
        // side walls, z only in a periodic box without gravity.
        let mut conserved = [!closed[0], !closed[1], false];
        conserved[V::DIM - 1] = cfg.boundary == BoundaryZ::Periodic && cfg.gravity == 0.0;
        let masses: Option<Vec<f64>> = cfg.is_mixture().then(|| (0..e.n).map(|i| e.mass_of(i)).collect());
        remove_drift(&mut velocities, &conserved[..V::DIM], cfg.initial_speed, masses.as_deref());
        e.disks = positions.iter().zip(&velocities).map(|(&pos, &vel)| Disk { pos, vel, t: 0.0, omega: V::Spin::default() }).collect();
        e.start();
        Ok(e)
    }

    /// Files the placed particles into the grid and predicts everything at t = 0.
    fn start(&mut self) {
        for (i, d) in self.disks.iter().enumerate() {
            self.grid.insert(i, cell_at(&self.grid, d.pos));
        }
        for i in 0..self.n {
            self.predict_all(i, NO_PARTNER as usize);
        }
        self.schedule_global();
    }

    /// A new simulation at t = 0 (the piston at its lowest point) whose particles start in the
    /// states of `start` — positions, velocities and spins, such as the last frame of an
    /// earlier run — under `cfg` (for frequency ramps and hysteresis: the same particles, a new
    /// drive). Nothing in `start` is trusted: the number of values of every column, that every
    /// value is finite, that every particle is inside the box at t = 0 (periodic coordinates
    /// are wrapped into it), and, once they are placed, that no two overlap are all verified; a
    /// refusal is a config error on `initial_state` saying what is wrong. The zero-momentum
    /// start does not apply: the state is taken as it is.
    pub fn from_frame(cfg: EngineConfig, start: &Frame) -> Result<Self> {
        cfg.validate()?;
        let mut e = Self::skeleton(cfg);
        let refuse = |what: String| Err(Error::config("initial_state", "(the given state)", &what));
        let (n, three_d) = (e.n, V::DIM == 3);
        let spin = if three_d { 3 } else { 1 };
        let columns = [
            ("x", start.x.len(), n),
            ("z", start.z.len(), n),
            ("vx", start.vx.len(), n),
            ("vz", start.vz.len(), n),
            ("y", start.y.len(), if three_d { n } else { 0 }),
            ("vy", start.vy.len(), if three_d { n } else { 0 }),
            ("omega", start.omega.len(), spin * n),
        ];
        for (name, got, want) in columns {
            if got != want {
                return refuse(format!("{name} has {got} values; this {}D config of {n} particles needs {want}", V::DIM));
            }
        }
        let all = [&start.x, &start.y, &start.z, &start.vx, &start.vy, &start.vz, &start.omega];
        if let Some((k, _)) = all.iter().enumerate().find(|(_, c)| c.iter().any(|v| !v.is_finite())) {
            return refuse(format!("{} holds a value that is not a finite number", ["x", "y", "z", "vx", "vy", "vz", "omega"][k]));
        }
        let cfg = &e.cfg;
        let tol = 1e-9 * cfg.smallest_diameter();
        let sides = [(cfg.boundary_x, cfg.width), (cfg.boundary_y, cfg.depth)];
        let mut disks = Vec::with_capacity(n);
        for i in 0..n {
            let r = e.radius_of(i);
            // Where its centre may be at t = 0, the piston at its lowest point.
            let (z_lo, z_hi) = match cfg.boundary {
                BoundaryZ::PistonLid => (-cfg.amplitude + r, cfg.height - r),
                // No lid: a particle may start anywhere above the piston.
                BoundaryZ::Piston => (-cfg.amplitude + r, f64::INFINITY),
                BoundaryZ::Walls => (r, cfg.height - r),
                BoundaryZ::Periodic => (f64::NEG_INFINITY, f64::INFINITY),
            };
            let y = if three_d { start.y[i] } else { 0.0 };
            let mut p: V = from_axes([start.x[i], y, start.z[i]]);
            for (k, &(side, extent)) in sides.iter().enumerate().take(V::DIM - 1) {
                let c = p.axis(k);
                if side == BoundarySide::Walls {
                    if c < r - tol || c > extent - r + tol {
                        return refuse(format!("particle {i} at {} = {c} m is not inside the side walls", ["x", "y"][k]));
                    }
                } else {
                    *p.axis_mut(k) = wrap(c, extent);
                }
            }
            let z = p.z();
            match e.period_z {
                Some(h) => *p.axis_mut(V::DIM - 1) = wrap(z, h),
                None if z < z_lo - tol || z > z_hi + tol => {
                    return refuse(format!(
                        "particle {i} at z = {z} m is outside the box at t = 0 (its centre must be in [{z_lo}, {z_hi}] m, the piston at its lowest point)"
                    ));
                }
                None => {}
            }
            let vel = from_axes([start.vx[i], if three_d { start.vy[i] } else { 0.0 }, start.vz[i]]);
            disks.push(Disk { pos: p, vel, t: 0.0, omega: V::spin_from(&start.omega[spin * i..spin * (i + 1)]) });
        }
        e.disks = disks;
        e.start();
        if let Err(err) = e.check() {
            return refuse(format!("the state breaks an invariant of this box: {err}"));
        }
        Ok(e)
    }

    /// Everything that follows from a (validated) config: the geometry, the laws, an empty grid
    /// and measurement, a calendar; disks at rest at the origin, t = 0, nothing predicted. A new
    /// engine places its disks into it; a checkpoint fills in its saved state.
    pub(crate) fn skeleton(cfg: EngineConfig) -> Self {
        let n = cfg.particles;
        let species = cfg.species_list();
        // The floor's contact height is a particle's radius above it (one species: the bits of
        // before mixtures). The open top's grid is the piston-lid box's without the lid: its
        // top row is open upwards (`CellGrid` faces), so a particle thrown above `height` stays
        // in that row and never crosses out of it; it comes back down through the row's lower
        // face.
        let (z_min, span) = match cfg.boundary {
            BoundaryZ::PistonLid | BoundaryZ::Piston => (-cfg.amplitude, cfg.height + cfg.amplitude),
            BoundaryZ::Walls | BoundaryZ::Periodic => (0.0, cfg.height),
        };
        let bottom = match cfg.boundary {
            BoundaryZ::PistonLid | BoundaryZ::Piston if cfg.amplitude > 0.0 => {
                Bottom::Piston(Drive::new(cfg.waveform, cfg.amplitude, cfg.frequency))
            }
            BoundaryZ::PistonLid | BoundaryZ::Piston | BoundaryZ::Walls => Bottom::Floor(0.0),
            BoundaryZ::Periodic => Bottom::Open,
        };
        let periodic = cfg.boundary == BoundaryZ::Periodic;
        let open_top = cfg.boundary == BoundaryZ::Piston;
        let three_d = V::DIM == 3;
        let rough = |beta: f64| Roughness { beta, q: V::INERTIA_Q };
        let piston_wall = Wall {
            id: WallId::Piston,
            normal: V::vertical(1.0),
            motion: match bottom {
                Bottom::Piston(p) => Motion::Piston(p),
                _ => Motion::Fixed,
            },
            law: cfg.piston_law,
            rough: rough(cfg.piston_tangential_restitution),
        };
        let lid_wall = Wall {
            id: WallId::Lid,
            normal: V::vertical(-1.0),
            motion: Motion::Fixed,
            law: cfg.lid_law,
            rough: rough(cfg.lid_tangential_restitution),
        };
        let mut walls = [None; 6];
        if !periodic {
            walls[WallId::Piston as usize] = Some(piston_wall);
        }
        if !periodic && !open_top {
            walls[WallId::Lid as usize] = Some(lid_wall);
        }
        let mut side_axes = Vec::new();
        let side_law = cfg.side_law.unwrap_or(cfg.pair_law);
        for (k, side, extent) in [(0, cfg.boundary_x, cfg.width), (1, cfg.boundary_y, cfg.depth)] {
            if side == BoundarySide::Walls && k < V::DIM - 1 {
                side_axes.push((k, extent));
                let (lo, hi) = WallId::sides(k);
                for (id, sign) in [(lo, 1.0), (hi, -1.0)] {
                    let mut normal = V::ZERO;
                    *normal.axis_mut(k) = sign;
                    let rough = rough(cfg.side_tangential_restitution);
                    walls[id as usize] = Some(Wall { id, normal, motion: Motion::Fixed, law: side_law, rough });
                }
            }
        }
        let (closed_x, closed_y) = (cfg.boundary_x == BoundarySide::Walls, cfg.boundary_y == BoundarySide::Walls);
        let all_pairs = cfg.neighbours == Neighbours::AllPairs;
        // The twin is a grid of one cell: every disk is every disk's candidate, and the only
        // "cell crossings" are through the periodic faces, where the disk is predicted again.
        // Cells are sized for the largest particle that is not large; the large ones, if there
        // are few enough, reach across several cells.
        let d_min = cfg.smallest_diameter();
        let is_large = |d: f64| d > LARGE_RATIO * d_min;
        let large_count: usize = species.iter().filter(|s| is_large(s.diameter)).map(|s| s.particles).sum();
        let with_large = !all_pairs && large_count > 0 && large_count <= MAX_LARGE;
        let sized_for = species.iter().map(|s| s.diameter).filter(|&d| !with_large || !is_large(d)).fold(0.0, f64::max);
        let cell = if all_pairs { cfg.width.max(span) * 2.0 } else { sized_for };
        let depth = three_d.then_some(cfg.depth);
        let grid = CellGrid::with_sides(cfg.width, depth, z_min, span, [cell, cell, cell * cell_stretch_z(&cfg, span)], periodic, n)
            .with_closed_sides(closed_x, closed_y);
        let r_max = 0.5 * cfg.largest_diameter();
        let kinds: Vec<Kind> = species
            .iter()
            .map(|s| {
                let radius = 0.5 * s.diameter;
                // Partners' centres are within R + r_max; a centre k cells away along an axis
                // is more than (k − 1) cells away.
                let cells = |side: f64| (((radius + r_max) * (1.0 + 1e-9)) / side).ceil().max(1.0) as usize;
                let reach = (with_large && is_large(s.diameter)).then(|| [cells(grid.cell_w), cells(grid.cell_d), cells(grid.cell_h)]);
                Kind { radius, mass: s.mass, reach }
            })
            .collect();
        let kind: Vec<u8> = species.iter().enumerate().flat_map(|(k, s)| std::iter::repeat(k as u8).take(s.particles)).collect();
        let shares = kinds.iter().flat_map(|a| kinds.iter().map(|b| PairBodies::new([a.mass, b.mass], [a.radius, b.radius]))).collect();
        let large = (0..n).filter(|&i| kinds[kind[i] as usize].reach.is_some()).map(|i| i as u32).collect();
        // How many cells the widest neighbourhood spans along each axis: a periodic axis with
        // fewer than 2k + 2 cells holds two images of a partner in it (k = 1: fewer than 4).
        let widest = |a: usize| kinds.iter().filter_map(|k| k.reach).map(|r| r[a]).max().unwrap_or(1);
        let narrow = |cells: usize, a: usize| cells < 2 * widest(a) + 2;
        let cross_section = if three_d { cfg.width * cfg.depth } else { cfg.width };
        let end = cfg.warmup_seconds + cfg.measure_seconds;
        let phase_bins = if matches!(bottom, Bottom::Piston(_)) { cfg.phase_bins } else { 0 };
        // The profiles' range: up to `profile_height` when given, else the box's top; the open
        // top's default is fixed at the first measured sample (`fix_profile_top`), until then
        // the grid's top stands in (nothing is profiled during the warm-up).
        let profile_top = if open_top { cfg.profile_height } else { Some(cfg.profile_height.unwrap_or(z_min + span)) };
        let z_hi = profile_top.unwrap_or(z_min + span);
        let measure = Measurement::new(cfg.warmup_seconds, end, cfg.blocks, z_min, z_hi, cfg.profile_bins, phase_bins, cross_section)
            .with_species(cfg.species.len());
        let period_z = periodic.then_some(cfg.height);
        let dims = cfg.dimensions as usize;
        let velocities = cfg.velocity_histograms.then(|| {
            let (bins, bands, blocks) = (cfg.velocity_bins, cfg.velocity_bands, cfg.blocks);
            VelocityHistograms::new(dims, bins, bands, z_min, z_hi, period_z, blocks, 0.5 * cfg.warmup_seconds)
        });
        let coarse_fields = (cfg.fields.len() == 2).then(|| {
            let (w, depth, m) = (cfg.width, cfg.depth, kinds[0].mass);
            let f = Fields::new(dims, cfg.fields[0], cfg.fields[1], w, depth, z_min, z_hi, period_z, m, cfg.blocks, phase_bins);
            if cfg.is_mixture() {
                f.weighted()
            } else {
                f
            }
        });
        // + 0.0 turns −0.0 into +0.0: the calendar orders times by their bits.
        let mut snapshot_times: Vec<f64> = cfg.snapshot_times.iter().map(|t| t + 0.0).collect();
        snapshot_times.sort_by(f64::total_cmp);
        let (narrow_x, narrow_y, narrow_z) =
            (!closed_x && narrow(grid.nx, 0), three_d && !closed_y && narrow(grid.ny, 1), periodic && narrow(grid.nz, 2));
        let one_radius = (kinds.len() == 1).then(|| kinds[0].radius);
        Engine {
            n,
            kinds,
            kind,
            shares,
            large,
            block_cells: Vec::new(),
            one_radius,
            gravity: cfg.gravity,
            width: cfg.width,
            // A closed axis has no periodic images: its minimum image is the separation itself.
            half_width: if closed_x { f64::INFINITY } else { 0.5 * cfg.width },
            depth: if three_d { cfg.depth } else { 0.0 },
            half_depth: if !three_d || closed_y { f64::INFINITY } else { 0.5 * cfg.depth },
            cross_section,
            narrow_x,
            narrow_y,
            narrow_z,
            skip_partner: !all_pairs && !narrow_x && !narrow_y && !narrow_z,
            period_z,
            lid_height: (!periodic && !open_top).then_some(cfg.height),
            bottom,
            pair_law: cfg.pair_law,
            pair_rough: rough(cfg.pair_tangential_restitution),
            walls,
            side_axes,
            contact_time: cfg.contact_time,
            disks: vec![Disk::default(); n],
            stamp: vec![0; n],
            stamp_limit: STAMP_LIMIT,
            // Without the TC model nothing reads them: 8 bytes per particle not held.
            last_collision: if cfg.contact_time > 0.0 { vec![f64::NEG_INFINITY; n] } else { Vec::new() },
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
            velocities,
            coarse_fields,
            lid_momentum: 0.0,
            piston_momentum: 0.0,
            profile_top,
            highest: f64::NEG_INFINITY,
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
    pub fn disks(&self) -> &[Disk<V>] {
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
            EventKind::WallCollision { i, wall } => self.on_wall_collision(i, wall),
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
            let (events, window, contact_time) = (self.counters.events - self.watch_events, self.cfg.watchdog_seconds, self.contact_time);
            return Err(Error::Stall { time: t, events, window, contact_time });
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
            if self.stamp[j] == s.partner_stamp() {
                EventKind::PairCollision { i, j }
            } else {
                EventKind::StalePair { i }
            }
        } else if s.wall_time <= s.cell_time {
            match s.wall() {
                WallEvent::Lid => EventKind::WallCollision { i, wall: WallId::Lid },
                WallEvent::Piston => EventKind::WallCollision { i, wall: WallId::Piston },
                WallEvent::Side(wall) => EventKind::WallCollision { i, wall },
                WallEvent::PistonSearch | WallEvent::PistonDeferred | WallEvent::None => EventKind::PistonSearch { i },
            }
        } else {
            EventKind::CellCrossing { i }
        }
    }
}

/// Where each species' centres are placed at t = 0, from the bottom up in the order the config
/// lists them. One species: the whole box. A mixture: one horizontal band per species, as tall
/// as its share of the particles' volume (Σ N d² in 2D, N d³ in 3D) makes it, and at least one
/// of its diameters; the bands stack with a small gap, so no two species touch.
fn placement_regions(cfg: &EngineConfig) -> Vec<Region3> {
    let (width, depth) = (cfg.width, cfg.depth);
    let settle_down = cfg.gravity > 0.0;
    // The free range of the particles' surfaces: from the piston's lowest point (or the floor)
    // to the lid, or one period.
    let (bottom, top, periodic) = match cfg.boundary {
        BoundaryZ::PistonLid | BoundaryZ::Piston => (-cfg.amplitude, cfg.height, false),
        BoundaryZ::Walls => (0.0, cfg.height, false),
        BoundaryZ::Periodic => (0.0, cfg.height, true),
    };
    let gap = start_gap(cfg);
    if !cfg.is_mixture() {
        let radius = 0.5 * cfg.largest_diameter();
        let region = if periodic {
            Region3 { width, depth, z_lo: 0.0, z_hi: cfg.height, periodic_z: true, settle_down: false }
        } else {
            Region3 { width, depth, z_lo: bottom + radius + gap, z_hi: top - radius, periodic_z: false, settle_down }
        };
        return vec![region];
    }
    let dim = cfg.dimensions as i32;
    let span = top - bottom;
    let size: Vec<f64> = cfg.species.iter().map(|s| s.particles as f64 * s.diameter.powi(dim)).collect();
    let total: f64 = size.iter().sum();
    // Each band's least height: one diameter and the gap below it.
    let least: Vec<f64> = cfg.species.iter().map(|s| s.diameter * (1.0 + 1e-6) + gap).collect();
    let mut height: Vec<f64> = size.iter().zip(&least).map(|(w, m)| (span * w / total).max(*m)).collect();
    let over: f64 = height.iter().sum::<f64>() - span;
    if over > 0.0 {
        // Take the excess from the bands above their least height, in proportion.
        let spare: f64 = height.iter().zip(&least).map(|(h, m)| h - m).sum();
        for (h, m) in height.iter_mut().zip(&least) {
            *h -= (*h - m) / spare * over;
        }
    }
    let mut cursor = bottom;
    cfg.species
        .iter()
        .zip(height)
        .map(|(s, h)| {
            let r = 0.5 * s.diameter;
            let z_lo = cursor + r + gap;
            let z_hi = (cursor + h - r).max(z_lo);
            cursor += h;
            Region3 { width, depth, z_lo, z_hi, periodic_z: false, settle_down }
        })
        .collect()
}
