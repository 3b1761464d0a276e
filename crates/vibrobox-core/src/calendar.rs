//! The event calendar: which particle (or the global clock) acts next.
//!
//! How it works:
//! - Each particle owns one *leaf* holding the time of its own earliest predicted event; one
//!   extra leaf holds the next global event (sample, snapshot). The calendar only answers
//!   "which leaf has the smallest time?" and accepts new times for leaves.
//! - `TournamentTree` is a winner tree: leaf times in blocks of 16, and a complete binary tree
//!   over the blocks in which every node keeps (time, leaf) of the earlier of its children.
//!   Changing a leaf rescans its block only if that leaf was the block's winner and moved
//!   later (otherwise the new winner follows from the old one), and walks up, stopping as
//!   soon as a node is unchanged:
//!   O(log N) worst case, with the tree small enough to live in L1/L2. Memory: 8 bytes per
//!   leaf for its time (padded to whole blocks) and 2 to 4 for the tree over the blocks.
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

/// A leaf's (time, leaf) packed into one integer whose order is the event order: for times
/// ≥ 0 (and +∞) the IEEE-754 bit pattern orders like the number, and the leaf index in the low
/// bits breaks ties. One integer comparison, no branches on ties.
#[inline]
fn key(time: f64, leaf: usize) -> u128 {
    debug_assert!(time >= 0.0 && !time.is_sign_negative(), "event times are never negative: {time}");
    ((time.to_bits() as u128) << 64) | leaf as u128
}

#[inline]
fn unkey(k: u128) -> (f64, usize) {
    (f64::from_bits((k >> 64) as u64), (k as u64) as usize)
}

/// Leaves per block: a block's times fill two cache lines and are scanned linearly.
const BLOCK: usize = 16;

/// Winner tree over blocks of leaves: O(log N) updates, O(1) queries.
///
/// Leaf times sit in a flat array cut into blocks of 16; a binary winner tree holds the
/// earliest (time, leaf) of each block. Setting a leaf rescans its block (contiguous memory)
/// and walks the block tree up, stopping where nothing changes. The block tree is 16 times
/// smaller than a tree over leaves, so it stays in the fastest cache.
#[derive(Clone, Debug)]
pub struct TournamentTree {
    /// Number of blocks rounded up to a power of two.
    width: usize,
    /// Number of blocks that hold leaves; the tree's slots past them hold +∞ and no times.
    blocks: usize,
    /// Time held by each leaf (padded to whole blocks with +∞).
    times: Vec<f64>,
    /// nodes[1] is the root; block b sits at nodes[width + b].
    nodes: Vec<u128>,
}

impl TournamentTree {
    /// A tree over `leaves` leaves, all at time +∞.
    pub fn new(leaves: usize) -> Self {
        let blocks = leaves.div_ceil(BLOCK).max(2);
        let width = blocks.next_power_of_two();
        let mut t = TournamentTree { width, blocks, times: vec![f64::INFINITY; blocks * BLOCK], nodes: vec![0u128; 2 * width] };
        for b in 0..width {
            t.nodes[width + b] = t.block_winner(b);
        }
        for p in (1..width).rev() {
            t.nodes[p] = t.nodes[2 * p].min(t.nodes[2 * p + 1]);
        }
        t
    }

    /// Earliest (time, leaf) of block b; the lowest leaf wins a tie.
    #[inline]
    fn block_winner(&self, b: usize) -> u128 {
        let base = b * BLOCK;
        if b >= self.blocks {
            // A slot of the tree past the last block: +∞ (its leaf index is never a real one).
            return key(f64::INFINITY, base);
        }
        let block = &self.times[base..base + BLOCK];
        // Four independent running minima, each with its leaf (no long dependency chain, and
        // selects rather than branches: which leaf wins is a coin toss). Within a lane the
        // strict < keeps the lower leaf of a tie; across lanes the keys compare leaves too.
        let mut m = [block[0], block[1], block[2], block[3]];
        let mut at = [0usize, 1, 2, 3];
        for (c, q) in block[4..].chunks_exact(4).enumerate() {
            for l in 0..4 {
                let take = q[l] < m[l];
                m[l] = if take { q[l] } else { m[l] };
                at[l] = if take { 4 * (c + 1) + l } else { at[l] };
            }
        }
        let [k0, k1, k2, k3] = [0, 1, 2, 3].map(|l| key(m[l], base + at[l]));
        k0.min(k1).min(k2.min(k3))
    }

    /// Checks that every block and internal node holds the earliest of what is below it.
    fn winners_consistent(&self) -> bool {
        (0..self.width).all(|b| self.nodes[self.width + b] == self.block_winner(b))
            && (1..self.width).all(|p| self.nodes[p] == self.nodes[2 * p].min(self.nodes[2 * p + 1]))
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
        debug_assert!(time >= 0.0 && !time.is_sign_negative(), "event times are never negative: {time}");
        self.times[leaf] = time;
        let b = leaf / BLOCK;
        let mut p = self.width + b;
        let old = self.nodes[p];
        let k = key(time, leaf);
        // The block's new winner without a rescan where it follows from the old one: a leaf
        // that now beats the winner is the winner; a leaf that was not the winner and does not
        // beat it changes nothing. Only the winner moving later needs the rescan.
        let w = if k <= old {
            k
        } else if unkey(old).1 != leaf {
            return;
        } else {
            self.block_winner(b)
        };
        if old == w {
            return;
        }
        self.nodes[p] = w;
        while p > 1 {
            let w = self.nodes[p].min(self.nodes[p ^ 1]);
            p >>= 1;
            if self.nodes[p] == w {
                break; // nothing above can change
            }
            self.nodes[p] = w;
        }
    }

    #[inline]
    fn earliest(&mut self) -> (f64, usize) {
        unkey(self.nodes[1])
    }

    #[inline]
    fn time_of(&self, leaf: usize) -> f64 {
        self.times[leaf]
    }

    fn memory_bytes(&self) -> usize {
        self.times.capacity() * 8 + self.nodes.capacity() * std::mem::size_of::<u128>()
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
        let mut h = ReferenceHeap { heap: BinaryHeap::new(), version: vec![0; leaves], time: vec![f64::INFINITY; leaves] };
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
            let time = rng.random_range(0..50) as f64;
            tree.set(leaf, time);
            heap.set(leaf, time);
            assert_eq!(tree.earliest(), heap.earliest(), "step {step}");
            assert!(step % 1000 != 0 || Calendar::is_consistent(&tree));
        }
    }
}
