//! vibrobox-core: an exact event-driven engine for inelastic hard disks in a box shaken by a
//! piston, with gravity, a lid, and an impact-velocity-dependent restitution coefficient
//! (McNamara & Falcon, Phys. Rev. E 71, 031302 (2005)).
//!
//! Pure Rust, no Python. The modules, from the leaves up:
//! - [`vec2`], [`vector`] (the `Vector` trait over `Vec2` and `Vec3`), [`restitution`],
//!   [`collision`], [`piston`], [`sine`], [`toi`]: pure physics and geometry; [`drive`]: the
//!   piston on either waveform;
//! - [`calendar`], [`cells`]: the event calendar and the cell grid, each with a slow twin;
//! - [`init`], [`observe`]: initial state and the time-averaged observables; [`velocities`],
//!   [`fields`]: the velocity distributions and the coarse-grained fields a config may ask
//!   for, with [`blocks`], their block sums and jackknife errors;
//! - [`engine`]: the event loop that joins them; [`checkpoint`]: its exact save and restore;
//!   [`config`], [`error`]: its input and failures; [`schema`]: the table of what it reports.
#![warn(missing_docs)]

pub mod blocks;
pub mod calendar;
pub mod cells;
pub mod checkpoint;
pub mod collision;
pub mod config;
pub mod drive;
pub mod engine;
pub mod error;
pub mod fields;
pub mod init;
pub mod observe;
pub mod piston;
pub mod restitution;
pub mod schema;
pub mod sine;
pub mod toi;
pub mod vec2;
pub mod vector;
pub mod velocities;

pub use calendar::{Calendar, ReferenceHeap, TournamentTree};
pub use config::{BoundarySide, BoundaryZ, EngineConfig, Limit, Neighbours, Waveform, LIMITS, MAX_AREA_FRACTION, MAX_VOLUME_FRACTION};
pub use drive::Drive;
pub use engine::{Counters, Disk, Engine, Engine3d, EventKind, HeapBytes};
pub use error::{Error, Result};
pub use fields::{FieldTable, Fields};
pub use observe::{Frame, Profiles, TimeSeries};
pub use restitution::Restitution;
pub use sine::{toi_disk_sine, SineContact, SinePiston};
pub use toi::{Flight, PistonQuery};
pub use vector::{Vec3, Vector};
pub use velocities::{VelocityHistograms, VelocityTable};
