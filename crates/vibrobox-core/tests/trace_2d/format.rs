//! Event traces of the engine: how they are taken, stored and compared. Shared, through
//! `#[path]`, by the test `tests/trace_2d.rs` and the recorder `examples/record_trace.rs`, so
//! that the recording and the replay are the same code.
//!
//! A trace uses only the engine's public API (`EngineConfig::from_json`, `Engine::new`,
//! `advance`, `counters`, `time`, `end_time`, `disks`, `frame`, `summary`), so it survives
//! refactors of the engine's inside. The engine is driven one event at a time with
//! `advance(end_time, 1)` until an `advance` processes no event, and for each event the
//! trace stores:
//! - its kind: a bit mask of the counters that moved (bit 0 pair collisions, 1 piston, 2 lid,
//!   3 TC-elastic, 4 cell crossings, 5 stale pairs, 6 piston searches, 7 samples; a mask of 0 is
//!   an event no counter names, i.e. a snapshot);
//! - a 16-bit fingerprint of the exact bits of the clock after it;
//!
//! and at event 0, every 1000 events and at the end a checkpoint: the clock's exact bits and
//! FNV-1a hashes of the exact bits of every disk's stored state (position, velocity, local
//! time, angular velocity, from `disks()`) and of `frame()` (time, piston height, every disk's
//! x, z, vx, vz, omega). At the end, the bits of every value of `summary()`.
//!
//! File layout (little-endian): the 8 bytes `VBTRACE1`; u32 checkpoint interval; u32 number
//! of events n; n × (u8 mask, u16 fingerprint); u32 number of checkpoints; each (u64 events so
//! far, u64 clock bits, u64 disks hash, u64 frame hash); u32 number of summary entries; each
//! (u16 key length, key bytes in UTF-8, u64 value bits). Three bytes per event.

#![allow(dead_code)]

use std::cell::{Cell, RefCell};
use vibrobox_core::{Counters, Disk, Engine, EngineConfig};

const MAGIC: &[u8; 8] = b"VBTRACE1";
/// Events between two checkpoints.
pub const INTERVAL: u32 = 1000;

/// The counters whose moves name an event's kind, in mask-bit order.
const KINDS: [&str; 8] = ["pair", "piston", "lid", "tc-elastic", "cell", "stale", "piston-search", "sample"];

fn counter_values(c: &Counters) -> [u64; 8] {
    [
        c.pair_collisions,
        c.piston_collisions,
        c.lid_collisions,
        c.tc_elastic_collisions,
        c.cell_crossings,
        c.stale_events,
        c.piston_searches,
        c.samples,
    ]
}

/// The kind of an event, as a readable name ("pair+tc-elastic", "snapshot").
pub fn kind_name(mask: u8) -> String {
    if mask == 0 {
        return "snapshot (no counter moved)".into();
    }
    let names: Vec<&str> = (0..8).filter(|b| mask & (1 << b) != 0).map(|b| KINDS[b]).collect();
    names.join("+")
}

/// The state at one point of the trace.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Checkpoint {
    /// Events processed so far.
    pub events: u64,
    /// The clock's bits.
    pub time: u64,
    /// Hash of every disk's stored state.
    pub disks: u64,
    /// Hash of `frame()`.
    pub frame: u64,
}

/// One system's trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// (kind mask, clock fingerprint) of every event.
    pub events: Vec<(u8, u16)>,
    /// At event 0, every `INTERVAL` events, and at the end.
    pub checkpoints: Vec<Checkpoint>,
    /// The summary's keys and value bits at the end.
    pub summary: Vec<(String, u64)>,
}

struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn f64(&mut self, v: f64) {
        for b in v.to_bits().to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// The stored state of one disk, as exact values. The one place that knows the disk's fields.
fn disk_values(d: &Disk) -> [f64; 6] {
    [d.pos.x, d.pos.z, d.vel.x, d.vel.z, d.t, d.omega]
}

/// 16-bit fingerprint of a clock value's bits.
pub fn fingerprint(t: f64) -> u16 {
    let mut h = Fnv::new();
    h.f64(t);
    let h = h.0;
    (h ^ (h >> 16) ^ (h >> 32) ^ (h >> 48)) as u16
}

fn checkpoint(e: &Engine) -> Checkpoint {
    let mut d = Fnv::new();
    for disk in e.disks() {
        for v in disk_values(disk) {
            d.f64(v);
        }
    }
    let f = e.frame();
    let mut h = Fnv::new();
    h.f64(f.time);
    h.f64(f.piston_z);
    for i in 0..f.x.len() {
        for v in [f.x[i], f.z[i], f.vx[i], f.vz[i], f.omega[i]] {
            h.f64(v);
        }
    }
    Checkpoint { events: e.counters().events, time: e.time().to_bits(), disks: d.0, frame: h.0 }
}

/// Drives an engine through its trace. `on_event(index, mask, time)` sees every event as it
/// happens and `on_checkpoint` every checkpoint; either stops the run by returning false.
pub fn drive(
    cfg: &EngineConfig,
    mut on_event: impl FnMut(usize, u8, f64) -> bool,
    mut on_checkpoint: impl FnMut(&Checkpoint) -> bool,
) -> Result<Engine, String> {
    let mut e = Engine::new(cfg.clone()).map_err(|err| format!("engine: {err}"))?;
    let end = e.end_time();
    if !on_checkpoint(&checkpoint(&e)) {
        return Ok(e);
    }
    let mut k = 0usize;
    loop {
        let before = e.counters();
        e.advance(end, 1).map_err(|err| format!("event {k}: {err}"))?;
        let after = e.counters();
        if after.events == before.events {
            break;
        }
        if after.events != before.events + 1 {
            return Err(format!("event {k}: advance(end, 1) processed {} events", after.events - before.events));
        }
        let mut mask = 0u8;
        for (b, (x, y)) in counter_values(&before).iter().zip(counter_values(&after)).enumerate() {
            match y - x {
                0 => {}
                1 => mask |= 1 << b,
                m => return Err(format!("event {k}: counter {} moved by {m}", KINDS[b])),
            }
        }
        if !on_event(k, mask, e.time()) {
            return Ok(e);
        }
        k += 1;
        if k % INTERVAL as usize == 0 && !on_checkpoint(&checkpoint(&e)) {
            return Ok(e);
        }
    }
    on_checkpoint(&checkpoint(&e));
    Ok(e)
}

/// Records the trace of `cfg` on the engine this is compiled against.
pub fn record(cfg: &EngineConfig) -> Result<Trace, String> {
    let (mut events, mut checkpoints) = (Vec::new(), Vec::new());
    let e = drive(
        cfg,
        |_, mask, t| {
            events.push((mask, fingerprint(t)));
            true
        },
        |c| {
            checkpoints.push(*c);
            true
        },
    )?;
    let summary = e.summary().into_iter().map(|(k, v)| (k, v.to_bits())).collect();
    Ok(Trace { events, checkpoints, summary })
}

/// Replays `trace` against the engine this is compiled against; the first difference, or None.
pub fn first_difference(cfg: &EngineConfig, trace: &Trace) -> Result<Option<String>, String> {
    let diff: RefCell<Option<String>> = RefCell::new(None);
    let last_good = Cell::new((0u64, 0.0f64));
    let mut ci = 0usize;
    let e = drive(
        cfg,
        |k, mask, t| {
            let Some(&(m, fp)) = trace.events.get(k) else {
                *diff.borrow_mut() = Some(format!(
                    "event {k} (t = {t:e}, {}) happens today; the trace ended after {} events",
                    kind_name(mask),
                    trace.events.len()
                ));
                return false;
            };
            if m != mask || fp != fingerprint(t) {
                let what = if m != mask {
                    format!("kind {} today, {} in the trace", kind_name(mask), kind_name(m))
                } else {
                    format!("same kind ({}), other clock bits", kind_name(mask))
                };
                *diff.borrow_mut() = Some(format!(
                    "first differing event: index {k} at t = {t:e} ({:#018x}): {what}; last agreeing \
                     checkpoint: event {} at t = {:e}",
                    t.to_bits(),
                    last_good.get().0,
                    last_good.get().1
                ));
                return false;
            }
            true
        },
        |c| match trace.checkpoints.get(ci) {
            Some(r) if r == c => {
                last_good.set((c.events, f64::from_bits(c.time)));
                ci += 1;
                true
            }
            Some(r) => {
                let mut what = Vec::new();
                if r.events != c.events {
                    what.push(format!("{} events today, {} in the trace", c.events, r.events));
                }
                if r.time != c.time {
                    what.push(format!("clock {:e} today, {:e} in the trace", f64::from_bits(c.time), f64::from_bits(r.time)));
                }
                if r.disks != c.disks {
                    what.push("the disks' stored states differ".into());
                }
                if r.frame != c.frame {
                    what.push("frame() differs".into());
                }
                *diff.borrow_mut() = Some(format!(
                    "every event agrees up to event {} but the checkpoint there differs: {}; the first \
                         differing step lies after event {}",
                    c.events,
                    what.join(", "),
                    last_good.get().0
                ));
                false
            }
            None => {
                *diff.borrow_mut() = Some(format!("checkpoint at event {} happens today, not in the trace", c.events));
                false
            }
        },
    )?;
    if let Some(d) = diff.into_inner() {
        return Ok(Some(d));
    }
    if ci != trace.checkpoints.len() || e.counters().events as usize != trace.events.len() {
        return Ok(Some(format!("the run ends after {} events today, after {} in the trace", e.counters().events, trace.events.len())));
    }
    let today = e.summary();
    for (key, bits) in &trace.summary {
        match today.get(key) {
            None => return Ok(Some(format!("summary key {key} is gone"))),
            Some(v) if v.to_bits() == *bits || (v.is_nan() && f64::from_bits(*bits).is_nan()) => {}
            Some(v) => {
                return Ok(Some(format!("summary {key}: {v:e} today, {:e} in the trace", f64::from_bits(*bits))));
            }
        }
    }
    Ok(None)
}

/// The mask bits of events that are bookkeeping, not physics: cell crossings, stale pair
/// events, piston searches. Which of them happen, and when, depends on the neighbour structure
/// (the cell grid) and the prediction budget, not on the dynamics.
pub const BOOKKEEPING: u8 = (1 << 4) | (1 << 5) | (1 << 6);

/// The summary's counts of bookkeeping events (and of all events), which a different cell grid
/// changes by design.
pub const BOOKKEEPING_COUNTS: [&str; 4] = ["events", "cell_crossings", "stale_events", "piston_searches"];

/// Whether an event of this kind mask is physical: a collision (pair, piston, lid), a sample,
/// or a snapshot (mask 0).
pub fn is_physical(mask: u8) -> bool {
    mask == 0 || mask & !BOOKKEEPING != 0
}

/// Replays the physical events of `trace` against the engine this is compiled against; the
/// first difference, or None.
///
/// Compared, bit for bit: the sequence of physical events (collisions, samples, snapshots;
/// kind mask and clock fingerprint of each); at every recorded checkpoint, the stored state of
/// every disk (which only collisions change), and where the checkpoint's event was physical,
/// its clock and `frame()` too; at the end the clock, the disks, the frame and every summary
/// value except the counts of bookkeeping events. Not compared: the bookkeeping events (cell
/// crossings, stale pairs, piston searches), which a different neighbour structure changes
/// without changing any trajectory.
pub fn first_physical_difference(cfg: &EngineConfig, trace: &Trace) -> Result<Option<String>, String> {
    // The recorded physical events, with their index in the full trace.
    let physical: Vec<(usize, u8, u16)> =
        trace.events.iter().enumerate().filter(|(_, (m, _))| is_physical(*m)).map(|(k, &(m, fp))| (k, m, fp)).collect();
    // Each recorded checkpoint: how many physical events came before it, and whether the event
    // just before it was physical (then its clock and frame are those right after that event).
    let (last, inner) = trace.checkpoints.split_last().ok_or("a trace without checkpoints")?;
    let marks: Vec<(usize, bool, &Checkpoint)> = inner
        .iter()
        .map(|c| {
            let upto = &trace.events[..c.events as usize];
            let before = upto.iter().filter(|(m, _)| is_physical(*m)).count();
            (before, upto.last().map_or(true, |(m, _)| is_physical(*m)), c)
        })
        .collect();
    let compare = |today: &Checkpoint, recorded: &Checkpoint, full: bool, p: usize| -> Option<String> {
        let mut what = Vec::new();
        if full && recorded.time != today.time {
            what.push(format!("clock {:e} today, {:e} in the trace", f64::from_bits(today.time), f64::from_bits(recorded.time)));
        }
        if recorded.disks != today.disks {
            what.push("the disks' stored states differ".into());
        }
        if full && recorded.frame != today.frame {
            what.push("frame() differs".into());
        }
        (!what.is_empty()).then(|| {
            format!(
                "every physical event agrees up to physical event {p}, but the recorded checkpoint at event {} differs: {}",
                recorded.events,
                what.join(", ")
            )
        })
    };
    let mut e = Engine::new(cfg.clone()).map_err(|err| format!("engine: {err}"))?;
    let end = e.end_time();
    let (mut p, mut next_mark) = (0usize, 0usize);
    let check_marks = |e: &Engine, p: usize, next_mark: &mut usize| -> Option<String> {
        while let Some(&(before, full, c)) = marks.get(*next_mark) {
            if before != p {
                break;
            }
            *next_mark += 1;
            if let Some(d) = compare(&checkpoint(e), c, full, p) {
                return Some(d);
            }
        }
        None
    };
    if let Some(d) = check_marks(&e, 0, &mut next_mark) {
        return Ok(Some(d));
    }
    let mut k = 0usize;
    loop {
        let before = e.counters();
        e.advance(end, 1).map_err(|err| format!("event {k}: {err}"))?;
        let after = e.counters();
        if after.events == before.events {
            break;
        }
        let mut mask = 0u8;
        for (b, (x, y)) in counter_values(&before).iter().zip(counter_values(&after)).enumerate() {
            match y - x {
                0 => {}
                1 => mask |= 1 << b,
                m => return Err(format!("event {k}: counter {} moved by {m}", KINDS[b])),
            }
        }
        k += 1;
        if !is_physical(mask) {
            continue;
        }
        let t = e.time();
        let Some(&(index, m, fp)) = physical.get(p) else {
            return Ok(Some(format!(
                "physical event {p} (t = {t:e}, {}) happens today; the trace has only {} physical events",
                kind_name(mask),
                physical.len()
            )));
        };
        if m != mask || fp != fingerprint(t) {
            let what = if m != mask {
                format!("kind {} today, {} in the trace", kind_name(mask), kind_name(m))
            } else {
                format!("same kind ({}), other clock bits", kind_name(mask))
            };
            return Ok(Some(format!(
                "first differing physical event: number {p}, index {index} of the trace, at t = {t:e} ({:#018x}): {what}",
                t.to_bits()
            )));
        }
        p += 1;
        if let Some(d) = check_marks(&e, p, &mut next_mark) {
            return Ok(Some(d));
        }
    }
    if p != physical.len() {
        return Ok(Some(format!("the run ends after {p} physical events today, after {} in the trace", physical.len())));
    }
    if let Some(d) = compare(&checkpoint(&e), last, true, p) {
        return Ok(Some(format!("at the end: {d}")));
    }
    let today = e.summary();
    for (key, bits) in &trace.summary {
        if BOOKKEEPING_COUNTS.contains(&key.as_str()) {
            continue;
        }
        match today.get(key) {
            None => return Ok(Some(format!("summary key {key} is gone"))),
            Some(v) if v.to_bits() == *bits || (v.is_nan() && f64::from_bits(*bits).is_nan()) => {}
            Some(v) => {
                return Ok(Some(format!("summary {key}: {v:e} today, {:e} in the trace", f64::from_bits(*bits))));
            }
        }
    }
    Ok(None)
}

impl Trace {
    /// The file's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend(INTERVAL.to_le_bytes());
        out.extend((self.events.len() as u32).to_le_bytes());
        for &(m, fp) in &self.events {
            out.push(m);
            out.extend(fp.to_le_bytes());
        }
        out.extend((self.checkpoints.len() as u32).to_le_bytes());
        for c in &self.checkpoints {
            for v in [c.events, c.time, c.disks, c.frame] {
                out.extend(v.to_le_bytes());
            }
        }
        out.extend((self.summary.len() as u32).to_le_bytes());
        for (k, v) in &self.summary {
            out.extend((k.len() as u16).to_le_bytes());
            out.extend(k.as_bytes());
            out.extend(v.to_le_bytes());
        }
        out
    }

    /// Parses a file's bytes.
    pub fn decode(bytes: &[u8]) -> Result<Trace, String> {
        let mut r = Reader { b: bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return Err("not a vibrobox trace (magic)".into());
        }
        let interval = r.u32()?;
        if interval != INTERVAL {
            return Err(format!("checkpoint interval {interval}, expected {INTERVAL}"));
        }
        let n = r.u32()? as usize;
        let mut events = Vec::with_capacity(n);
        for _ in 0..n {
            let m = r.take(1)?[0];
            events.push((m, r.u16()?));
        }
        let nc = r.u32()? as usize;
        let mut checkpoints = Vec::with_capacity(nc);
        for _ in 0..nc {
            checkpoints.push(Checkpoint { events: r.u64()?, time: r.u64()?, disks: r.u64()?, frame: r.u64()? });
        }
        let ns = r.u32()? as usize;
        let mut summary = Vec::with_capacity(ns);
        for _ in 0..ns {
            let len = r.u16()? as usize;
            let key = String::from_utf8(r.take(len)?.to_vec()).map_err(|e| e.to_string())?;
            summary.push((key, r.u64()?));
        }
        if r.at != bytes.len() {
            return Err(format!("{} trailing bytes", bytes.len() - r.at));
        }
        Ok(Trace { events, checkpoints, summary })
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let s = self.b.get(self.at..self.at + n).ok_or("truncated trace file")?;
        self.at += n;
        Ok(s)
    }
    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().unwrap()))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
}
