//! The fast structures against their twins, bit for bit, for the tests of engine v2's boxes
//! (side walls, the open top): the tree calendar against the heap (every event, its time and
//! the counters), then the cell grid against all pairs (the physical events and the final
//! states). A test adds what its box must show (side-wall hits, no lid collision, ...).

use vibrobox_core::vector::Vector;
use vibrobox_core::{Calendar, Counters, Engine, EngineConfig, Neighbours, ReferenceHeap, TournamentTree};

/// What the comparison leaves for the test to inspect.
pub struct Twins<V: Vector> {
    /// The tree engine's counters after `events` events.
    pub tree_counters: Counters,
    /// The grid engine after `collisions` physical events, its trace on.
    pub cells: Engine<TournamentTree, V>,
}

/// Runs `cfg` on the tree and the heap for `events` events (checking the invariants every
/// 5000), then on the grid and on all pairs for `collisions` physical events, and panics, naming
/// `name`, at the first difference.
pub fn agree<V: Vector>(name: &str, cfg: &EngineConfig, events: u64, collisions: usize) -> Twins<V> {
    let mut tree = Engine::<TournamentTree, V>::with_calendar(cfg.clone()).unwrap();
    let mut heap = Engine::<ReferenceHeap, V>::with_calendar(cfg.clone()).unwrap();
    for k in 0..events {
        let a = tree.step().unwrap_or_else(|e| panic!("{name}: event {k}: {e}"));
        let b = heap.step().unwrap();
        assert!(a == b && tree.time().to_bits() == heap.time().to_bits(), "{name}: event {k}: {a:?} vs {b:?}");
        if k % 5000 == 0 {
            tree.check().unwrap_or_else(|e| panic!("{name}: after event {k}: {e}"));
        }
    }
    assert_eq!(tree.counters(), heap.counters(), "{name}");
    let mut cells = Engine::<TournamentTree, V>::with_calendar(cfg.clone()).unwrap();
    let mut all = Engine::<TournamentTree, V>::with_calendar(EngineConfig { neighbours: Neighbours::AllPairs, ..cfg.clone() }).unwrap();
    cells.enable_trace();
    all.enable_trace();
    run_to(&mut cells, collisions);
    run_to(&mut all, collisions);
    let (a, b) = (cells.trace(), all.trace());
    if let Some(k) = (0..a.len()).find(|&k| a[k].0.to_bits() != b[k].0.to_bits() || a[k].1 != b[k].1) {
        panic!("{name}: physical event {k}: {:?} (cells) vs {:?} (all pairs)", a[k], b[k]);
    }
    assert_eq!(cells.disks(), all.disks(), "{name}");
    Twins { tree_counters: tree.counters(), cells }
}

/// Steps `e` until its trace holds `n` physical events.
pub fn run_to<C: Calendar, V: Vector>(e: &mut Engine<C, V>, n: usize) {
    while e.trace().len() < n {
        e.step().unwrap();
    }
}
