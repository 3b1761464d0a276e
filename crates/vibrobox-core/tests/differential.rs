//! Differential tests: every fast structure against its slow, obviously correct twin (STYLE,
//! "Tests, in three tiers"; DynamO's `ReferenceFEL`).
//!
//! The engine computes every prediction from stored states only (engine.rs, "Delayed states"),
//! so neither the calendar nor the candidate search may change *what* happens or *when*: the
//! comparisons are exact, bit for bit, with no tolerance at all.
//! (a) The tournament tree against the binary heap (`ReferenceHeap`): the full event sequence
//!     (kind, participants, time), every event.
//! (b) The cell grid against O(N²) candidates (`Neighbours::AllPairs`): the two engines have
//!     different bookkeeping events (cell crossings exist only with the grid, stale pairs come
//!     at other times), so the comparison is on the physical events (`trace()`: pair, lid and
//!     piston collisions) and on the disk states after the same number of them. Measured on
//!     this engine, the traces agree bit for bit, with no end in sight: for 3 × 10⁶ collisions
//!     in the bed, the walls and the elastic gas, 10⁶ for rough disks and the weightless piston,
//!     3 × 10⁵ for the dense inelastic gas (which by then has cooled by many decades and runs
//!     slowly). The test checks 10⁵ (5 × 10³ in debug builds, where the O(N²) twin is slow).

use vibrobox_core::engine::WallId;
use vibrobox_core::{BoundaryZ, Disk, Engine, EngineConfig, EventKind, Neighbours, ReferenceHeap, Restitution};

/// The systems compared: the paper's bed (piston, gravity, r(v)); closed walls with gravity;
/// a periodic elastic gas; a dense inelastic periodic gas with the TC model; rough disks in the
/// bed (every tangential branch); a piston without gravity and constant r.
fn systems() -> Vec<(&'static str, EngineConfig)> {
    let bed = EngineConfig::paper_bed(2.0);

    let mut walls = EngineConfig::paper_bed(1.0);
    walls.boundary = BoundaryZ::Walls;
    walls.amplitude = 0.0;
    walls.height = 0.03;
    walls.initial_speed = 1.0;

    let gas = EngineConfig::elastic_periodic(200, 0.3);

    let mut dense = EngineConfig::elastic_periodic(300, 0.7);
    dense.pair_law = Restitution::Constant { restitution: 0.97 };
    dense.contact_time = 1e-5;

    let mut rough = EngineConfig::paper_bed(3.0);
    rough.pair_tangential_restitution = 0.5;
    rough.piston_tangential_restitution = 0.0;
    rough.lid_tangential_restitution = 0.9;

    let mut weightless = EngineConfig::paper_bed(1.0);
    weightless.gravity = 0.0;
    let r = Restitution::Constant { restitution: 0.95 };
    (weightless.pair_law, weightless.piston_law, weightless.lid_law) = (r, r, r);

    vec![
        ("paper bed", bed),
        ("walls with gravity", walls),
        ("periodic elastic gas", gas),
        ("dense inelastic gas", dense),
        ("rough disks", rough),
        ("piston without gravity", weightless),
    ]
}

fn same_disks(a: &[Disk], b: &[Disk]) -> Result<(), String> {
    let bits = |d: &Disk| [d.pos.x, d.pos.z, d.vel.x, d.vel.z, d.t, d.omega].map(f64::to_bits);
    match a.iter().zip(b).position(|(x, y)| bits(x) != bits(y)) {
        None if a.len() == b.len() => Ok(()),
        None => Err(format!("{} vs {} disks", a.len(), b.len())),
        Some(i) => Err(format!("disk {i}: {:?} vs {:?}", a[i], b[i])),
    }
}

/// (a) Tree calendar vs heap calendar: 10⁵ events, each with the same kind, participants and
/// time to the bit, and the same disk states at the end.
#[test]
fn tree_calendar_matches_reference_heap() {
    const EVENTS: u64 = 100_000;
    for (name, cfg) in systems() {
        let mut tree = Engine::new(cfg.clone()).unwrap();
        let mut heap = Engine::<ReferenceHeap>::with_calendar(cfg).unwrap();
        let mut kinds = [0u64; 10];
        for k in 0..EVENTS {
            let a = tree.step().unwrap_or_else(|e| panic!("{name}: tree engine failed at event {k}: {e}"));
            let b = heap.step().unwrap_or_else(|e| panic!("{name}: heap engine failed at event {k}: {e}"));
            assert!(
                a == b && tree.time().to_bits() == heap.time().to_bits(),
                "{name}: event {k} differs: {a:?} at {:e} vs {b:?} at {:e}",
                tree.time(),
                heap.time()
            );
            kinds[kind_index(a)] += 1;
        }
        same_disks(tree.disks(), heap.disks()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(tree.counters(), heap.counters(), "{name}");
        // The comparison exercised the loop: collisions and bookkeeping events both happened.
        assert!(kinds[0] > 1000, "{name}: only {} pair collisions", kinds[0]);
        assert!(tree.counters().cell_crossings > 1000, "{name}: no cell crossings");
    }
}

fn kind_index(k: EventKind) -> usize {
    match k {
        EventKind::PairCollision { .. } => 0,
        EventKind::StalePair { .. } => 1,
        EventKind::WallCollision { wall: WallId::Lid, .. } => 2,
        EventKind::WallCollision { wall: WallId::Piston, .. } => 3,
        EventKind::PistonSearch { .. } => 4,
        EventKind::CellCrossing { .. } => 5,
        EventKind::Sample => 6,
        EventKind::Snapshot => 7,
        EventKind::Nothing => 8,
        EventKind::WallCollision { .. } => 9, // side walls: none in these boxes
    }
}

/// Runs `e` until its trace holds `n` physical events.
fn run_to_collisions<C: vibrobox_core::Calendar>(e: &mut Engine<C>, n: usize, name: &str) {
    while e.trace().len() < n {
        e.step().unwrap_or_else(|err| panic!("{name}: {err}"));
    }
}

/// (b) Cell grid vs all pairs: the first 10⁵ physical events (5 × 10³ in debug builds) are the
/// same events at the same times to the bit, and afterwards every disk's stored state is the
/// same to the bit.
#[test]
fn cell_grid_matches_all_pairs() {
    let collisions = if cfg!(debug_assertions) { 5_000 } else { 100_000 };
    for (name, cfg) in systems() {
        let mut cells = Engine::new(cfg.clone()).unwrap();
        let mut all = Engine::new(EngineConfig { neighbours: Neighbours::AllPairs, ..cfg }).unwrap();
        cells.enable_trace();
        all.enable_trace();
        run_to_collisions(&mut cells, collisions, name);
        run_to_collisions(&mut all, collisions, name);
        let (a, b) = (cells.trace(), all.trace());
        assert_eq!(a.len(), b.len(), "{name}: one step adds at most one physical event");
        if let Some(k) = (0..a.len()).find(|&k| a[k].0.to_bits() != b[k].0.to_bits() || a[k].1 != b[k].1) {
            panic!("{name}: physical event {k} differs: {:?} (cells) vs {:?} (all pairs)", a[k], b[k]);
        }
        same_disks(cells.disks(), all.disks()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (ca, cb) = (cells.counters(), all.counters());
        assert_eq!(ca.collisions(), cb.collisions(), "{name}");
        // The twin's single cell is crossed only at the periodic faces.
        assert!(ca.cell_crossings > cb.cell_crossings, "{name}: the grid was not exercised");
        // Every kind of physical event the system has appears in the compared stretch.
        let lids = a.iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { wall: WallId::Lid, .. })).count();
        let pistons = a.iter().filter(|(_, k)| matches!(k, EventKind::WallCollision { wall: WallId::Piston, .. })).count();
        let periodic = cells.config().boundary == BoundaryZ::Periodic;
        assert!(periodic || (lids > 0 && pistons > 0), "{name}: {lids} lid and {pistons} piston collisions");
    }
}
