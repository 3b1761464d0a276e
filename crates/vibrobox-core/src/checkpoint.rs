//! Checkpoints: the engine's persistent state, written so that a run continued from one is
//! bit-identical to a run that never stopped, and read so that nothing from outside is trusted
//! before it has been verified.
//!
//! Layout: a 16-byte magic, the format number (u32, little endian), the length (u32) and bytes
//! of the vibrobox-core version that wrote it, the length (u64) and bytes of the payload (the
//! [`raw::State`] encoded with postcard, every f64 as its exact 8 bytes), then the SHA-256 of
//! everything before it. Only the state is stored; the workspace (laws, geometry, calendar)
//! follows from the config and is rebuilt, which restores the calendar exactly.
//!
//! How loading works:
//! 1. magic and format number (so an old file gets a message naming its format);
//! 2. the checksum over header and payload, before anything else is decoded: a flipped bit,
//!    an overwritten byte, a truncation or appended bytes are refused here;
//! 3. the version, then the payload is decoded;
//! 4. structural validation against the config: every length against N and the config, every
//!    index in range, the cell lists (each disk exactly once, in the list of the cell it
//!    records, no cycle), finite values where the engine assumes them, stamps and times
//!    consistent with the clock;
//! 5. the calendar is rebuilt and [`Engine::check`] runs (overlaps, containment, each disk
//!    inside the cell its position says).
//!
//! Every refusal is [`Error::Checkpoint`] saying what is wrong. A checksum guards against
//! damage, not against a forger, which is why step 4 exists: no index read from a file reaches
//! the engine unchecked, and the engine has no `unsafe` that could depend on one.

use crate::calendar::Calendar;
use crate::config::EngineConfig;
use crate::engine::{Engine, Slot, WallEvent, NO_PARTNER};
use crate::error::{Error, Result};
use crate::vector::Vector;
use sha2::{Digest, Sha256};

/// First bytes of every checkpoint.
pub const MAGIC: &[u8; 16] = b"vibrobox-ckpt\0\0\0";
/// Format of the header and payload; bumped whenever either changes (2: checksum, state struct;
/// 3: the cell grid's wraps along y; 4: the velocity histograms and coarse-grained fields; 5:
/// dilute boxes get cells taller than a diameter, so the same config has another grid, whose
/// lists an older checkpoint does not hold; 6: 3D, snapshot frames with y, vy and the ω vector;
/// 7: mixtures, the profiles and mean heights of each species; 8: the profiles' top and the
/// warm-up's highest centre, for the open top; 9: 26-bit stamps in one word with the slot's
/// tags, singly linked cell lists, and the TC model's clocks only when it is on; 10: 25-bit
/// stamps and a four-bit wall event, for the sine's deferred search).
pub const FORMAT: u32 = 10;
/// The version of vibrobox-core, which must match to read a checkpoint.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");
/// Bytes of the SHA-256 digest at the end.
const DIGEST: usize = 32;

/// The persistent state and its encoding. Public only for the fuzz tests, which forge payloads
/// with a valid checksum; not part of the API.
#[doc(hidden)]
pub mod raw {
    use super::*;
    use crate::cells::CellLinks;
    use crate::engine::{Counters, Disk};
    use crate::fields::Fields;
    use crate::observe::{Frame, Measurement};
    use crate::vec2::Vec2;
    use crate::velocities::VelocityHistograms;
    use serde::{Deserialize, Serialize};

    /// What a checkpoint stores: everything that evolves, nothing that follows from the config.
    /// The config comes first, so that [`dimensions`] can read it before the rest.
    #[derive(Clone, Debug, Serialize, Deserialize)]
    #[serde(bound = "")]
    pub struct State<V: Vector = Vec2> {
        pub config_json: String,
        pub disks: Vec<Disk<V>>,
        pub stamp: Vec<u32>,
        pub last_collision: Vec<f64>,
        pub slots: Vec<Slot>,
        pub cells: CellLinks,
        pub now: f64,
        pub counters: Counters,
        pub watch_time: f64,
        pub watch_events: u64,
        pub next_sample: u64,
        pub next_snapshot: u64,
        pub frames: Vec<Frame>,
        pub measure: Measurement,
        pub lid_momentum: f64,
        pub piston_momentum: f64,
        pub velocities: Option<VelocityHistograms>,
        pub coarse_fields: Option<Fields>,
        pub profile_top: Option<f64>,
        pub highest: f64,
    }

    /// Header + payload + checksum around an encoded state.
    pub fn encode<V: Vector>(state: &State<V>) -> Result<Vec<u8>> {
        let payload = postcard::to_stdvec(state).map_err(|e| Error::Checkpoint(format!("cannot encode the state: {e}")))?;
        let mut out = Vec::with_capacity(payload.len() + 96);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT.to_le_bytes());
        out.extend_from_slice(&(ENGINE_VERSION.len() as u32).to_le_bytes());
        out.extend_from_slice(ENGINE_VERSION.as_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        let digest = Sha256::digest(&out);
        out.extend_from_slice(&digest);
        Ok(out)
    }

    /// The payload of checkpoint bytes, after the header and checksum checks.
    fn payload(bytes: &[u8]) -> Result<&[u8]> {
        let refuse = |why: String| Err(Error::Checkpoint(why));
        if bytes.len() < 24 || &bytes[..16] != MAGIC {
            return refuse("not a vibrobox checkpoint (wrong magic bytes)".into());
        }
        let format = u32::from_le_bytes(bytes[16..20].try_into().expect("4 bytes"));
        if format != FORMAT {
            return refuse(format!("checkpoint format {format}, this vibrobox reads format {FORMAT} only"));
        }
        if bytes.len() < 24 + DIGEST {
            return refuse(format!("truncated: {} bytes is shorter than any checkpoint", bytes.len()));
        }
        let (body, digest) = bytes.split_at(bytes.len() - DIGEST);
        if Sha256::digest(body).as_slice() != digest {
            return refuse("checksum mismatch: the file is damaged (truncated, appended to, or changed)".into());
        }
        let len = u32::from_le_bytes(body[20..24].try_into().expect("4 bytes")) as usize;
        let Some(version) = body.get(24..24usize.saturating_add(len)).and_then(|v| std::str::from_utf8(v).ok()) else {
            return refuse("damaged header (version)".into());
        };
        if version != ENGINE_VERSION {
            return refuse(format!(
                "written by vibrobox-core {version}, this is {ENGINE_VERSION}; continue it with the version that wrote it"
            ));
        }
        let rest = &body[24 + len..];
        let Some(size) = rest.get(..8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes"))) else {
            return refuse("damaged header (payload length)".into());
        };
        let payload = &rest[8..];
        if size != payload.len() as u64 {
            return refuse(format!("payload of {} bytes, the header says {size}", payload.len()));
        }
        Ok(payload)
    }

    /// The dimension (2 or 3) of the run a checkpoint holds, read from its config after the
    /// header and checksum checks: which engine can continue it.
    pub fn dimensions(bytes: &[u8]) -> Result<u8> {
        let (config_json, _): (String, &[u8]) =
            postcard::take_from_bytes(payload(bytes)?).map_err(|e| Error::Checkpoint(format!("damaged state: {e}")))?;
        let cfg: EngineConfig = serde_json::from_str(&config_json).map_err(|e| Error::Checkpoint(format!("config: {e}")))?;
        Ok(cfg.dimensions)
    }

    /// The state inside checkpoint bytes, after the header and checksum checks and before any
    /// structural validation.
    pub fn decode<V: Vector>(bytes: &[u8]) -> Result<State<V>> {
        let refuse = |why: String| Err(Error::Checkpoint(why));
        let payload = payload(bytes)?;
        let (state, tail): (State<V>, &[u8]) =
            postcard::take_from_bytes(payload).map_err(|e| Error::Checkpoint(format!("damaged state: {e}")))?;
        if !tail.is_empty() {
            return refuse(format!("damaged state: {} unexpected trailing bytes", tail.len()));
        }
        Ok(state)
    }
}

impl<C: Calendar, V: Vector> Engine<C, V> {
    /// The persistent state as checkpoint bytes.
    pub fn save_checkpoint(&self) -> Result<Vec<u8>> {
        raw::encode(&self.state())
    }

    fn state(&self) -> raw::State<V> {
        raw::State {
            config_json: serde_json::to_string(&self.cfg).map_err(|e| e.to_string()).expect("the config serialises"),
            disks: self.disks.clone(),
            stamp: self.stamp.clone(),
            last_collision: self.last_collision.clone(),
            slots: self.slots.clone(),
            cells: self.grid.links(),
            now: self.now,
            counters: self.counters,
            watch_time: self.watch_time,
            watch_events: self.watch_events,
            next_sample: self.next_sample,
            next_snapshot: self.next_snapshot as u64,
            frames: self.frames.clone(),
            measure: self.measure.clone(),
            lid_momentum: self.lid_momentum,
            piston_momentum: self.piston_momentum,
            velocities: self.velocities.clone(),
            coarse_fields: self.coarse_fields.clone(),
            profile_top: self.profile_top,
            highest: self.highest,
        }
    }

    /// An engine continuing exactly from checkpoint bytes written by `save_checkpoint`, after
    /// the checksum, a structural validation of the whole state and [`Engine::check`].
    pub fn load_checkpoint(bytes: &[u8]) -> Result<Self> {
        // The dimension first: a 3D state does not even decode as a 2D one.
        let dims = raw::dimensions(bytes)?;
        if dims as usize != V::DIM {
            return Err(Error::Checkpoint(format!("a {dims}D run, this engine is {}D", V::DIM)));
        }
        let state = raw::decode(bytes)?;
        Self::from_state(state)
    }

    fn from_state(s: raw::State<V>) -> Result<Self> {
        let refuse = |why: String| Err(Error::Checkpoint(why));
        let cfg: EngineConfig = serde_json::from_str(&s.config_json).map_err(|e| Error::Checkpoint(format!("config: {e}")))?;
        cfg.validate().map_err(|e| Error::Checkpoint(format!("config: {e}")))?;
        if cfg.dimensions as usize != V::DIM {
            return refuse(format!("a {}D run, this engine is {}D", cfg.dimensions, V::DIM));
        }
        let mut e = Self::skeleton(cfg);
        let n = e.n;
        // The TC model's clocks exist only when it is on (t_c > 0).
        let clocks = if e.contact_time > 0.0 { n } else { 0 };
        for (name, len, want) in [
            ("disks", s.disks.len(), n),
            ("stamp", s.stamp.len(), n),
            ("last_collision", s.last_collision.len(), clocks),
            ("slots", s.slots.len(), n),
        ] {
            if len != want {
                return refuse(format!("{name} has {len} entries, expected {want} (the config has {n} particles)"));
            }
        }
        if let Some(i) = s.stamp.iter().position(|&k| k > crate::engine::STAMP_LIMIT) {
            return refuse(format!("disk {i}: stamp {} is above the limit {}", s.stamp[i], crate::engine::STAMP_LIMIT));
        }
        let now = s.now;
        if !(now.is_finite() && now >= 0.0) {
            return refuse(format!("clock t = {now} s is not a finite time ≥ 0"));
        }
        for (i, d) in s.disks.iter().enumerate() {
            let axes = (0..V::DIM).flat_map(|k| [d.pos.axis(k), d.vel.axis(k)]);
            if !axes.chain(V::spin_components(d.omega)).chain([d.t]).all(|v| v.is_finite()) {
                return refuse(format!("disk {i}: non-finite state {d:?}"));
            }
            if d.t < 0.0 || d.t > now {
                return refuse(format!("disk {i}: local time {} s outside [0, t = {now} s]", d.t));
            }
        }
        if let Some(i) = s.last_collision.iter().position(|&t| t.is_nan() || t > now || t == f64::INFINITY) {
            return refuse(format!("disk {i}: last collision at {} s, the clock is at {now} s", s.last_collision[i]));
        }
        for (i, sl) in s.slots.iter().enumerate() {
            check_slot(&e, i, sl, &s.stamp, now).map_err(|w| Error::Checkpoint(format!("slot of disk {i}: {w}")))?;
        }
        e.grid.restore(s.cells).map_err(Error::Checkpoint)?;
        let c = s.counters;
        let collisions = c
            .pair_collisions
            .checked_add(c.piston_collisions)
            .and_then(|x| x.checked_add(c.lid_collisions))
            .and_then(|x| x.checked_add(c.side_collisions));
        if !collisions.is_some_and(|k| k <= c.events)
            || c.samples > c.events
            || c.cell_crossings > c.events
            || c.stale_events > c.events
            || c.piston_searches > c.events
            || c.tc_elastic_collisions > c.events
        {
            return refuse(format!("counters are inconsistent: {c:?}"));
        }
        if !(s.watch_time.is_finite() && s.watch_time <= now) || s.watch_events > c.events {
            return refuse(format!(
                "watchdog state ({} s, {} events) is inconsistent with the clock and counters",
                s.watch_time, s.watch_events
            ));
        }
        if s.next_sample != c.samples {
            return refuse(format!("next sample {} but {} samples were taken", s.next_sample, c.samples));
        }
        if s.next_snapshot > e.snapshot_times.len() as u64 || s.frames.len() as u64 != s.next_snapshot {
            return refuse(format!(
                "{} snapshot frames, next snapshot {}, the config asks for {}",
                s.frames.len(),
                s.next_snapshot,
                e.snapshot_times.len()
            ));
        }
        // y and vy exist in 3D only; ω has one component per disk in 2D, three in 3D.
        let (n_y, n_omega) = if V::DIM == 3 { (n, 3 * n) } else { (0, n) };
        for (k, f) in s.frames.iter().enumerate() {
            let lengths = [
                (f.x.len(), n),
                (f.z.len(), n),
                (f.vx.len(), n),
                (f.vz.len(), n),
                (f.y.len(), n_y),
                (f.vy.len(), n_y),
                (f.omega.len(), n_omega),
            ];
            if lengths.iter().any(|&(got, want)| got != want) {
                return refuse(format!("snapshot frame {k} does not hold {n} disks"));
            }
        }
        // The open top's default profile range is the run's own (fixed at its first measured
        // sample, or not yet): the fresh observers take the saved top before their shapes are
        // compared. Any other config fixes the top itself.
        let bottom = e.cfg.profile_bottom();
        match (e.profile_top, s.profile_top) {
            (Some(fresh), Some(saved)) if fresh.to_bits() == saved.to_bits() => {}
            (Some(fresh), saved) => return refuse(format!("profile top {saved:?}, the config gives {fresh} m")),
            (None, Some(saved)) if saved.is_finite() && saved > bottom => e.set_profile_top(saved),
            (None, Some(saved)) => return refuse(format!("profile top {saved} m is not a finite height above {bottom} m")),
            (None, None) => {}
        }
        let followed = e.profile_top.is_none() || e.cfg.profile_height.is_none() && e.cfg.boundary == crate::BoundaryZ::Piston;
        if !(s.highest.is_finite() && followed || s.highest == f64::NEG_INFINITY) {
            return refuse(format!("highest centre of the warm-up {} m in a box that does not follow it", s.highest));
        }
        e.highest = s.highest;
        s.measure.check_shape(&e.measure, c.samples).map_err(Error::Checkpoint)?;
        if !(s.lid_momentum.is_finite() && s.piston_momentum.is_finite()) {
            return refuse("wall momenta are not finite".into());
        }
        match (&s.velocities, &e.velocities) {
            (Some(got), Some(fresh)) => got.check_shape(fresh).map_err(Error::Checkpoint)?,
            (None, None) => {}
            _ => return refuse("velocity histograms: present or absent against the config".into()),
        }
        match (&s.coarse_fields, &e.coarse_fields) {
            (Some(got), Some(fresh)) => got.check_shape(fresh).map_err(Error::Checkpoint)?,
            (None, None) => {}
            _ => return refuse("fields: present or absent against the config".into()),
        }
        (e.disks, e.stamp, e.last_collision, e.slots) = (s.disks, s.stamp, s.last_collision, s.slots);
        (e.now, e.counters, e.watch_time, e.watch_events) = (now, c, s.watch_time, s.watch_events);
        (e.next_sample, e.next_snapshot, e.frames, e.measure) = (s.next_sample, s.next_snapshot as usize, s.frames, s.measure);
        (e.lid_momentum, e.piston_momentum) = (s.lid_momentum, s.piston_momentum);
        (e.velocities, e.coarse_fields) = (s.velocities, s.coarse_fields);
        e.rebuild_calendar();
        e.check().map_err(|err| Error::Checkpoint(format!("the restored state breaks an invariant: {err}")))?;
        Ok(e)
    }
}

/// A slot read from outside: times not NaN and not before the clock, a partner that is another
/// disk with a stamp it has had, a wall that exists in this box, a crossing direction.
fn check_slot<C: Calendar, V: Vector>(e: &Engine<C, V>, i: usize, s: &Slot, stamp: &[u32], now: f64) -> std::result::Result<(), String> {
    for (name, t) in [("pair", s.pair_time), ("wall", s.wall_time), ("cell", s.cell_time)] {
        if t.is_nan() || t < now {
            return Err(format!("{name} event at {t} s, the clock is at {now} s"));
        }
    }
    if s.partner != NO_PARTNER {
        let j = s.partner as usize;
        if j >= e.n || j == i {
            return Err(format!("partner {j} is not another disk (N = {})", e.n));
        }
        // Out of date when the stamps were renumbered: STALE_STAMP, ahead of every stamp.
        if s.partner_stamp() > stamp[j] && s.partner_stamp() != crate::engine::STALE_STAMP {
            return Err(format!("partner stamp {} is ahead of disk {j}'s stamp {}", s.partner_stamp(), stamp[j]));
        }
    } else if s.pair_time.is_finite() {
        return Err(format!("pair event at {} s without a partner", s.pair_time));
    }
    if !s.wall_code_is_known() {
        return Err("wall event code not one of the nine".to_string());
    }
    let wall_ok = match s.wall() {
        WallEvent::None => s.wall_time == f64::INFINITY,
        WallEvent::Lid => e.lid_height.is_some(),
        WallEvent::Piston => !matches!(e.bottom, crate::engine::Bottom::Open),
        WallEvent::PistonSearch => matches!(e.bottom, crate::engine::Bottom::Piston(_)),
        WallEvent::PistonDeferred => matches!(e.bottom, crate::engine::Bottom::Piston(crate::drive::Drive::Sine(_))),
        WallEvent::Side(id) => id.is_side() && e.walls[id as usize].is_some(),
    };
    if !wall_ok {
        return Err(format!("wall event {:?} at {} s does not exist in this box", s.wall(), s.wall_time));
    }
    // ±1 along x, ±2 along z, ±3 along y (3D only).
    // Three bits hold 7 codes of −3 … 3 and one (4) that is no direction at all.
    if s.cell_dir() > 3 {
        return Err(format!("cell crossing direction {}", s.cell_dir()));
    }
    let y_ok = V::DIM == 3 && s.cell_dir().abs() == 3;
    if s.cell_time.is_finite() && ![-2, -1, 1, 2].contains(&s.cell_dir()) && !y_ok {
        return Err(format!("cell crossing in direction {}", s.cell_dir()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::{Engine, EngineConfig};

    fn refusal(bytes: &[u8]) -> String {
        match Engine::<crate::TournamentTree>::load_checkpoint(bytes) {
            Ok(_) => panic!("a bad checkpoint was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn continuing_from_a_checkpoint_is_bit_identical() {
        let mut a = Engine::new(EngineConfig::paper_bed(2.0)).unwrap();
        a.advance(0.3, 200_000).unwrap();
        let bytes = a.save_checkpoint().unwrap();
        let mut b: Engine = Engine::load_checkpoint(&bytes).unwrap();
        b.check().unwrap();
        let end = a.end_time();
        a.advance(end, u64::MAX).unwrap();
        b.advance(end, u64::MAX).unwrap();
        assert_eq!(a.disks(), b.disks());
        assert_eq!(a.counters(), b.counters());
        let (sa, sb) = (a.summary(), b.summary());
        assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
    }

    #[test]
    fn foreign_bytes_other_formats_and_damage_are_refused() {
        let e = Engine::new(EngineConfig::paper_bed(1.0)).unwrap();
        let good = e.save_checkpoint().unwrap();
        assert!(refusal(b"hello, world, this is not it").contains("magic"));
        let mut bytes = good.clone();
        bytes[16] = 99;
        assert!(refusal(&bytes).contains("format 99"));
        let mut bytes = good.clone();
        bytes[24] = b'9';
        assert!(refusal(&bytes).contains("checksum"));
        let mut bytes = good.clone();
        bytes.push(0);
        assert!(refusal(&bytes).contains("checksum"));
    }

    #[test]
    fn another_version_is_refused_by_name() {
        let e = Engine::new(EngineConfig::paper_bed(1.0)).unwrap();
        let mut body = e.save_checkpoint().unwrap();
        body.truncate(body.len() - super::DIGEST);
        body[24] = b'9';
        let digest = <sha2::Sha256 as sha2::Digest>::digest(&body);
        body.extend_from_slice(&digest);
        assert!(refusal(&body).contains("written by vibrobox-core 9"));
    }
}
