//! Regression tests, each named after what broke, with the bug and the expected physics.

use vibrobox_core::{Engine, EngineConfig};

/// Bug: a disk that rises into a cell under gravity and falls back out through the same face
/// was predicted to cross that face again at once (the crossing was predicted from the disk's
/// stored state at its local time, where the root before "now" was the crossing already made),
/// forever: the watchdog fired in the paper bed at t ≈ 0.0128 s.
/// Expected: cell crossings are bookkeeping only; the run of `EngineConfig::paper_bed(4.0)`
/// (400 disks, f = 20 Hz, r(v), 2.5 s) completes, with far fewer crossings than the watchdog's
/// 10⁶ events per nanosecond, and the invariants hold at the end.
#[test]
fn cell_crossing_under_gravity_does_not_loop() {
    let mut e = Engine::new(EngineConfig::paper_bed(4.0)).unwrap();
    e.run().unwrap_or_else(|err| panic!("paper bed n = 4: {err}"));
    assert_eq!(e.time(), e.end_time());
    e.check().unwrap();
    let c = e.counters();
    // A crossing per collision or so, not an endless stream of them.
    assert!(c.cell_crossings < 10 * c.collisions(), "{c:?}");
    assert!(c.collisions() > 100_000, "{c:?}");
}

/// Bug (fixed): at the end of a finished run the summary could leave out the last block of the
/// measurement window. The number of completed blocks is computed as
/// ⌊(t − t_w) / (τ / B)⌋, and in floating point τ / (τ / B) can come out as B − 1 ulp (for
/// B = 7 with t_w = 0.1 s, τ = 0.06 s it is 6.999999999999999), so the floor is B − 1:
/// `measured_seconds` is τ (1 − 1/B) and every average silently drops the last block.
/// Expected: once the clock has reached t_w + τ, the summary covers the whole window:
/// `measured_seconds` = τ, for any B (here B = 7 and 100, which hit the rounding (τ = 0.06 s
/// and 0.43 s), and the default 20, which does not).
#[test]
fn finished_run_summary_covers_every_block() {
    for (blocks, warmup, measure) in [(7, 0.1, 0.06), (7, 0.1, 0.009), (100, 0.1, 0.43), (20, 0.5, 2.0)] {
        let mut cfg = EngineConfig::paper_bed(1.0);
        cfg.blocks = blocks;
        cfg.warmup_seconds = warmup;
        cfg.measure_seconds = measure;
        let mut e = Engine::new(cfg).unwrap();
        e.run().unwrap();
        let measured = e.summary()["measured_seconds"];
        assert!((measured - measure).abs() <= 1e-12 * measure, "B = {blocks}, τ = {measure} s: measured_seconds = {measured}");
    }
}

/// Bug (fixed): `advance(f64::INFINITY, n)` with nothing left to happen (one disk at rest in a
/// periodic box without gravity, every sample taken) spent its n steps doing nothing and
/// returned false, so a caller looping "until done" never stopped. Expected: it returns true at
/// once and the clock stays where it was.
#[test]
fn advance_to_infinity_with_nothing_left_returns() {
    let cfg = EngineConfig { particles: 1, initial_speed: 0.0, ..EngineConfig::elastic_periodic(1, 0.05) };
    let mut e = Engine::new(cfg).unwrap();
    let end = e.end_time();
    assert_eq!(e.advance(end, u64::MAX), Ok(true));
    let t = e.time();
    assert_eq!(e.advance(f64::INFINITY, 10), Ok(true));
    assert_eq!(e.time(), t);
}

/// Bug: a checkpoint whose cell-list links pointed past the last disk was accepted by
/// `load_checkpoint` (nothing but the config was validated), and the first prediction then
/// followed the link through an unchecked index: a segmentation fault in the release build.
/// Expected: such a checkpoint, even with a valid checksum, is refused with
/// `Error::Checkpoint` naming the bad link; nothing runs on it.
#[test]
fn forged_cell_links_used_to_segfault() {
    use vibrobox_core::checkpoint::raw;
    let mut e = Engine::new(EngineConfig::paper_bed(1.0)).unwrap();
    e.advance(0.05, 100_000).unwrap();
    let mut s = raw::decode::<vibrobox_core::vec2::Vec2>(&e.save_checkpoint().unwrap()).unwrap();
    let n = s.disks.len() as u32;
    for k in 0..s.cells.next.len() {
        s.cells.next[k] = n + 1000 + k as u32;
    }
    let forged = raw::encode(&s).unwrap();
    match Engine::<vibrobox_core::TournamentTree>::load_checkpoint(&forged) {
        Err(vibrobox_core::Error::Checkpoint(m)) => assert!(m.contains("is not a disk index"), "{m}"),
        Err(other) => panic!("wrong error: {other}"),
        Ok(_) => panic!("a checkpoint with forged cell links was accepted"),
    }
}
