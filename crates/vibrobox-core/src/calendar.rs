//! The event calendar: which particle (or the global clock) acts next.
//!
//! How it works:
//! - Each particle owns one *leaf* holding the time of its own earliest predicted event; one
//!   extra leaf holds the next global event (sample, snapshot). The calendar only answers
//!   "which leaf has the smallest time?" and accepts new times for leaves.
//! - `TournamentTree` is a complete binary winner tree over the leaves: every internal node keeps
//!   (time, leaf) of the earlier of its two children. Changing a leaf walks up to the root,
//!   stopping as soon as a node is unchanged: O(log N) worst case, and the nodes it touches are
//!   contiguous near the leaves. Memory: two (time, leaf) pairs per leaf.
//! - Ties in time go to the lower leaf index, so the event order is fully deterministic.
//! - Stale events are not removed here: a particle's leaf is simply overwritten when it is
//!   re-predicted, and a pair event whose partner changed since is recognised by the partner's
//!   collision stamp when it comes up (see `engine`).
//! - `ReferenceHeap` is the slow, obviously correct twin (a binary heap with lazy deletion),
//!   kept for differential tests.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A priority structure over a fixed set of leaves, each holding one time.
pub trait Calendar {
    /// A calendar over `leaves` leaves, all at time +∞.
    fn with_leaves(leaves: usize) -> Self
    where
        Self: Sized;
    /// Whether the internal order is intact (for the invariant checker).
    fn is_consistent(&self) -> bool {
        true
    }
    /// Sets the time of `leaf` (replacing its previous time).
    fn set(&mut self, leaf: usize, time: f64);
    /// The earliest (time, leaf); ties go to the lower leaf.
    fn earliest(&mut self) -> (f64, usize);
    /// The time currently held by `leaf`.
    fn time_of(&self, leaf: usize) -> f64;
    /// Bytes of memory held.
    fn memory_bytes(&self) -> usize;
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    time: f64,
    leaf: u32,
}

impl Entry {
    #[inline]
    fn before(self, o: Entry) -> bool {
        self.time < o.time || (self.time == o.time && self.leaf < o.leaf)
    }
}

/// Complete binary winner tree: O(log N) updates, O(1) queries.
#[derive(Clone, Debug)]
pub struct TournamentTree {
    /// Number of leaves rounded up to a power of two.
    width: usize,
    /// nodes[1] is the root; leaf i sits at nodes[width + i].
    nodes: Vec<Entry>,
}

impl TournamentTree {
    /// A tree over `leaves` leaves, all at time +∞.
    pub fn new(leaves: usize) -> Self {
        let width = leaves.max(2).next_power_of_two();
        let mut nodes = vec![Entry { time: f64::INFINITY, leaf: u32::MAX }; 2 * width];
        for i in 0..width {
            nodes[width + i].leaf = i as u32;
        }
        let mut t = TournamentTree { width, nodes };
        for p in (1..width).rev() {
            t.nodes[p] = t.winner(p);
        }
        t
    }

    #[inline]
    fn winner(&self, p: usize) -> Entry {
        let (a, b) = (self.nodes[2 * p], self.nodes[2 * p + 1]);
        if b.before(a) {
            b
        } else {
            a
        }
    }

    /// Checks that every internal node holds the earlier of its children.
    fn winners_consistent(&self) -> bool {
        (1..self.width).all(|p| self.nodes[p] == self.winner(p))
    }
}

impl Calendar for TournamentTree {
    fn with_leaves(leaves: usize) -> Self {
        TournamentTree::new(leaves)
    }

    fn is_consistent(&self) -> bool {
        self.winners_consistent()
    }

    #[inline]
    fn set(&mut self, leaf: usize, time: f64) {
        let mut p = self.width + leaf;
        self.nodes[p].time = time;
        p >>= 1;
        while p >= 1 {
            let w = self.winner(p);
            if self.nodes[p] == w {
                break; // nothing above can change
            }
            self.nodes[p] = w;
            p >>= 1;
        }
    }

    #[inline]
    fn earliest(&mut self) -> (f64, usize) {
        let e = self.nodes[1];
        (e.time, e.leaf as usize)
    }

    #[inline]
    fn time_of(&self, leaf: usize) -> f64 {
        self.nodes[self.width + leaf].time
    }

    fn memory_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Entry>()
    }
}

/// The reference twin: a binary heap of (time, leaf, version) with lazy deletion.
#[derive(Clone, Debug)]
pub struct ReferenceHeap {
    heap: BinaryHeap<Reverse<(TotalTime, usize, u64)>>,
    version: Vec<u64>,
    time: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct TotalTime(f64);
impl Eq for TotalTime {}
impl PartialOrd for TotalTime {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for TotalTime {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

impl ReferenceHeap {
    /// A heap over `leaves` leaves, all at time +∞.
    pub fn new(leaves: usize) -> Self {
        let mut h = ReferenceHeap {
            heap: BinaryHeap::new(),
            version: vec![0; leaves],
            time: vec![f64::INFINITY; leaves],
        };
        for leaf in 0..leaves {
            h.heap.push(Reverse((TotalTime(f64::INFINITY), leaf, 0)));
        }
        h
    }
}

impl Calendar for ReferenceHeap {
    fn with_leaves(leaves: usize) -> Self {
        ReferenceHeap::new(leaves)
    }

    fn set(&mut self, leaf: usize, time: f64) {
        self.version[leaf] += 1;
        self.time[leaf] = time;
        self.heap.push(Reverse((TotalTime(time), leaf, self.version[leaf])));
    }

    fn earliest(&mut self) -> (f64, usize) {
        loop {
            let Reverse((t, leaf, v)) = *self.heap.peek().expect("heap holds every leaf");
            if v == self.version[leaf] {
                return (t.0, leaf);
            }
            self.heap.pop();
        }
    }

    fn time_of(&self, leaf: usize) -> f64 {
        self.time[leaf]
    }

    fn memory_bytes(&self) -> usize {
        self.heap.capacity() * 32 + self.version.capacity() * 16
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn tree_and_heap_agree_on_random_updates() {
        let n = 37;
        let mut tree = TournamentTree::new(n);
        let mut heap = ReferenceHeap::new(n);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        for step in 0..20_000 {
            let leaf = rng.random_range(0..n);
            // Coarse times make ties common, which exercises the tie rule.
            let time = (rng.random_range(0..50) as f64) + step as f64 * 0.0;
            tree.set(leaf, time);
            heap.set(leaf, time);
            assert_eq!(tree.earliest(), heap.earliest(), "step {step}");
            assert!(step % 1000 != 0 || Calendar::is_consistent(&tree));
        }
    }
}
