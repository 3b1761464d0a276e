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
