//! Fuzzing the checkpoint reader with real checkpoints of several systems (the paper bed, a
//! periodic gas, rough disks, a run with snapshots), taken mid-run.
//!
//! Two properties:
//! 1. Damage is refused: random bit flips, byte overwrites, truncations (in the header, the
//!    payload and the checksum, and at random places), appended bytes. Every mutated file is
//!    refused with `Error::Checkpoint`: never a panic, never accepted.
//! 2. Forgery is refused: a payload decoded, corrupted (cell links out of range, a cycle in a
//!    cell list, a disk in the wrong cell, a NaN position, a wrong length, ...), re-encoded
//!    with a valid checksum, is refused by the structural validation with a message naming the
//!    problem.

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use vibrobox_core::checkpoint::raw;
use vibrobox_core::{Engine, EngineConfig, Error};

fn systems() -> Vec<(&'static str, Vec<u8>)> {
    let mut out = Vec::new();
    let mut take = |name: &'static str, cfg: EngineConfig, until: f64| {
        let mut e = Engine::new(cfg).unwrap();
        e.advance(until, 200_000).unwrap();
        e.check().unwrap();
        out.push((name, e.save_checkpoint().unwrap()));
    };
    let mut bed = EngineConfig::paper_bed(1.0);
    bed.measure_seconds = 0.4;
    take("paper bed", bed.clone(), 0.15);
    take("periodic gas", EngineConfig::elastic_periodic(200, 0.3), 0.01);
    let mut rough = bed.clone();
    rough.pair_tangential_restitution = 0.4;
    rough.piston_tangential_restitution = 0.0;
    rough.lid_tangential_restitution = -0.5;
    take("rough disks", rough, 0.12);
    let mut snaps = bed;
    snaps.snapshot_times = vec![0.01, 0.05, 0.3];
    take("mid-run with snapshots", snaps, 0.08);
    out
}

fn refused(name: &str, what: &str, bytes: &[u8]) {
    match Engine::<vibrobox_core::TournamentTree>::load_checkpoint(bytes) {
        Err(Error::Checkpoint(_)) => {}
        Err(e) => panic!("{name}, {what}: refused with the wrong kind of error: {e}"),
        Ok(_) => panic!("{name}, {what}: a damaged checkpoint was accepted"),
    }
}

#[test]
fn every_real_checkpoint_loads_and_matches() {
    for (name, bytes) in systems() {
        let e: Engine = Engine::load_checkpoint(&bytes).unwrap_or_else(|err| panic!("{name}: {err}"));
        assert_eq!(e.save_checkpoint().unwrap(), bytes, "{name}: save(load(x)) != x");
    }
}

#[test]
fn damaged_checkpoints_are_refused() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for (name, good) in systems() {
        let len = good.len();
        // Bit flips: every bit of the header and of the checksum, and random ones elsewhere.
        let mut positions: Vec<usize> = (0..64).chain(len - 40..len).collect();
        positions.extend((0..300).map(|_| rng.random_range(0..len)));
        for &p in &positions {
            let mut b = good.clone();
            b[p] ^= 1 << rng.random_range(0..8);
            refused(name, &format!("bit flip at {p}"), &b);
        }
        for _ in 0..200 {
            let p = rng.random_range(0..len);
            let mut b = good.clone();
            let v = rng.random::<u8>();
            if b[p] == v {
                continue;
            }
            b[p] = v;
            refused(name, &format!("byte {p} overwritten"), &b);
        }
        // Truncations: inside the header, the payload and the checksum.
        let mut cuts: Vec<usize> = (0..64).chain(len - 64..len).collect();
        cuts.extend((0..200).map(|_| rng.random_range(0..len)));
        for &c in &cuts {
            refused(name, &format!("truncated to {c} bytes"), &good[..c]);
        }
        for extra in [1usize, 7, 32, 33, 1000] {
            let mut b = good.clone();
            b.extend((0..extra).map(|_| rng.random::<u8>()));
            refused(name, &format!("{extra} bytes appended"), &b);
        }
    }
}

/// Decodes a real checkpoint, lets `forge` corrupt its state, re-encodes it with a valid
/// checksum and asserts the refusal names the problem.
fn forged(name: &str, good: &[u8], what: &str, expect: &str, forge: impl FnOnce(&mut raw::State)) {
    let mut s = raw::decode::<vibrobox_core::vec2::Vec2>(good).unwrap();
    forge(&mut s);
    let bytes = raw::encode(&s).unwrap();
    match Engine::<vibrobox_core::TournamentTree>::load_checkpoint(&bytes) {
        Err(Error::Checkpoint(m)) => assert!(m.contains(expect), "{name}, {what}: the refusal does not say {expect:?}: {m}"),
        Err(e) => panic!("{name}, {what}: refused with the wrong kind of error: {e}"),
        Ok(_) => panic!("{name}, {what}: a forged checkpoint was accepted"),
    }
}

/// A non-empty cell and the first disk of its list.
fn occupied_cell(s: &raw::State) -> (usize, usize) {
    let c = &s.cells;
    (0..c.head.len()).find(|&k| c.head[k] != u32::MAX).map(|k| (k, c.head[k] as usize)).expect("a disk somewhere")
}

/// Moves disk i from its cell's list to the head of cell `to`'s, keeping every list consistent
/// (the lists are singly linked: the disk before i is found by walking its cell).
fn move_in_lists(c: &mut vibrobox_core::cells::CellLinks, i: usize, to: usize) {
    let from = c.cell_of[i] as usize;
    if c.head[from] == i as u32 {
        c.head[from] = c.next[i];
    } else {
        let mut k = c.head[from] as usize;
        while c.next[k] != i as u32 {
            k = c.next[k] as usize;
        }
        c.next[k] = c.next[i];
    }
    c.next[i] = c.head[to];
    c.head[to] = i as u32;
    c.cell_of[i] = to as u32;
}

#[test]
fn forged_states_with_valid_checksums_are_refused_by_name() {
    for (name, good) in systems() {
        let n = raw::decode::<vibrobox_core::vec2::Vec2>(&good).unwrap().disks.len();
        forged(name, &good, "next link out of range", "not a disk index", |s| s.cells.next[0] = 1_000_000);
        forged(name, &good, "head out of range", "not a disk index", |s| {
            let k = s.cells.head.iter().position(|&h| h != u32::MAX).unwrap();
            s.cells.head[k] = n as u32;
        });
        forged(name, &good, "cell index out of range", "the grid has", |s| s.cells.cell_of[0] = s.cells.head.len() as u32);
        forged(name, &good, "a cycle in a cell list", "reached twice", |s| {
            let (_, first) = occupied_cell(s);
            let mut last = first;
            while s.cells.next[last] != u32::MAX {
                last = s.cells.next[last] as usize;
            }
            s.cells.next[last] = first as u32;
        });
        forged(name, &good, "a disk in two lists", "reached twice", |s| {
            let (c, first) = occupied_cell(s);
            let other = (c + 1..s.cells.head.len()).find(|&k| s.cells.head[k] == u32::MAX).unwrap();
            s.cells.head[other] = first as u32;
        });
        forged(name, &good, "a disk in no list", "in no cell list", |s| {
            let (c, _) = occupied_cell(s);
            s.cells.head[c] = u32::MAX;
        });
        forged(name, &good, "a disk in the wrong cell", "outside its cell", |s| {
            // Consistent lists, but disk i is listed in a cell far from its position.
            let i = 0usize;
            let c = &mut s.cells;
            let new = (c.cell_of[i] as usize + c.head.len() / 2 + 1) % c.head.len();
            move_in_lists(c, i, new);
        });
        forged(name, &good, "NaN position", "non-finite", |s| s.disks[3].pos.x = f64::NAN);
        forged(name, &good, "infinite velocity", "non-finite", |s| s.disks[1].vel.z = f64::INFINITY);
        forged(name, &good, "one disk missing", "disks has", |s| {
            s.disks.pop();
        });
        forged(name, &good, "a stamp missing", "stamp has", |s| {
            s.stamp.pop();
        });
        forged(name, &good, "a short cell list table", "head has", |s| {
            s.cells.head.pop();
        });
        forged(name, &good, "a pair partner out of range", "partner", |s| {
            s.slots[2].partner = n as u32 + 10;
            s.slots[2].pair_time = s.now + 1.0;
        });
        forged(name, &good, "a partner stamp from the future", "partner stamp", |s| {
            let i = (0..n).find(|&i| s.slots[i].partner != u32::MAX).unwrap();
            let j = s.slots[i].partner as usize;
            s.slots[i].set_partner_stamp(s.stamp[j] + 1);
        });
        forged(name, &good, "a NaN event time", "event at NaN", |s| s.slots[0].wall_time = f64::NAN);
        forged(name, &good, "a disk's clock ahead of the engine's", "local time", |s| s.disks[0].t = s.now + 1.0);
        forged(name, &good, "a time series column too short", "time series", |s| {
            s.measure.series.kinetic_energy.pop();
        });
        forged(name, &good, "a wrong sample count", "samples", |s| s.counters.samples += 1);
        forged(name, &good, "a NaN clock", "clock", |s| s.now = f64::NAN);
        forged(name, &good, "a profile top the config does not give", "profile top", |s| s.profile_top = Some(1.0));
        forged(name, &good, "a warm-up maximum in a box that does not follow it", "highest centre", |s| s.highest = 0.5);
        forged(name, &good, "a config that fails validation", "config", |s| {
            s.config_json = s.config_json.replacen("\"diameter\":", "\"diameter\":-", 1)
        });
        forged(name, &good, "overlapping disks", "overlap", |s| {
            let a = s.disks[0];
            let b = &mut s.disks[1];
            // Disk 1 put onto disk 0, and moved into disk 0's cell list so that only the
            // overlap is wrong.
            *b = a;
            b.pos.x += 1e-5;
            let c0 = s.cells.cell_of[0];
            let c = &mut s.cells;
            if c.cell_of[1] != c0 {
                move_in_lists(c, 1, c0 as usize);
                c.image_x[1] = c.image_x[0];
                // Wrap counts along z exist only in a box periodic in z.
                if !c.image_z.is_empty() {
                    c.image_z[1] = c.image_z[0];
                }
            }
        });
    }
}

/// The open top's own state: a saved profile top that is no height above the piston's lowest
/// position, and a warm-up maximum that is not a number, are refused by name.
#[test]
fn forged_open_top_states_are_refused_by_name() {
    let cfg = EngineConfig { boundary: vibrobox_core::BoundaryZ::Piston, ..EngineConfig::paper_bed(1.0) };
    for stop in [0.2, 0.6] {
        let mut e = Engine::new(cfg.clone()).unwrap();
        e.advance(stop, u64::MAX).unwrap();
        let good = e.save_checkpoint().unwrap();
        let back: Engine = Engine::load_checkpoint(&good).unwrap();
        assert_eq!(back.summary()["profile_height"].to_bits(), e.summary()["profile_height"].to_bits());
        let name = if stop < cfg.warmup_seconds { "open top in its warm-up" } else { "open top measuring" };
        forged(name, &good, "a profile top below the piston", "not a finite height", |s| s.profile_top = Some(-1.0));
        forged(name, &good, "a NaN profile top", "not a finite height", |s| s.profile_top = Some(f64::NAN));
        forged(name, &good, "a NaN warm-up maximum", "highest centre", |s| s.highest = f64::NAN);
    }
}
