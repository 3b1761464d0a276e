//! Block sums of many numbers at once, and the jackknife over blocks that turns them into
//! values with standard errors.
//!
//! The observers that measure more than a few numbers (the velocity moments, the coarse-grained
//! fields) keep one row of sums per block of the measurement window, the same B blocks as
//! [`Measurement`](crate::observe::Measurement), and estimate exactly as it does:
//! - a value is a function of the sums over every block (everything measured so far, the
//!   block in progress included);
//! - its standard error is the jackknife over the completed blocks: leave block b out,
//!   evaluate the function on the remaining sums, and take √((B − 1)/B Σ_b (θ_b − θ̄)²); NaN
//!   until two blocks are complete. It handles ratios and moment ratios (kurtosis) alike.
//!
//! The leave-one-out values are accumulated with Welford's update, so the error of a value
//! whose blocks barely differ keeps its digits, and no B × width table of them is stored.

use serde::{Deserialize, Serialize};

/// `blocks` rows of `width` sums each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlockTable {
    width: usize,
    sums: Vec<f64>,
}

impl BlockTable {
    /// `blocks` rows of `width` zeros.
    pub fn new(blocks: usize, width: usize) -> Self {
        BlockTable { width, sums: vec![0.0; blocks * width] }
    }

    /// Numbers per block.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of blocks.
    pub fn blocks(&self) -> usize {
        self.sums.len().checked_div(self.width).unwrap_or(0)
    }

    /// The sums of block `b`.
    #[inline]
    pub fn block_mut(&mut self, b: usize) -> &mut [f64] {
        &mut self.sums[b * self.width..(b + 1) * self.width]
    }

    /// The sums of block `b`.
    pub fn block(&self, b: usize) -> &[f64] {
        &self.sums[b * self.width..(b + 1) * self.width]
    }

    /// The sums over the first `n` blocks.
    fn total(&self, n: usize) -> Vec<f64> {
        let mut t = vec![0.0; self.width];
        for b in 0..n {
            for (a, s) in t.iter_mut().zip(self.block(b)) {
                *a += s;
            }
        }
        t
    }

    /// `f` of the sums over every block, and the jackknife error of each of its values over
    /// the first `done` blocks (the completed ones; NaN unless `done` ≥ 2).
    pub fn estimate(&self, done: usize, f: impl Fn(&[f64]) -> Vec<f64>) -> (Vec<f64>, Vec<f64>) {
        let values = f(&self.total(self.blocks()));
        let mut err = vec![f64::NAN; values.len()];
        let done = done.min(self.blocks());
        if done >= 2 {
            let complete = self.total(done);
            let mut mean = vec![0.0; values.len()];
            let mut m2 = vec![0.0; values.len()];
            let mut rest = vec![0.0; self.width];
            for b in 0..done {
                for ((r, c), s) in rest.iter_mut().zip(&complete).zip(self.block(b)) {
                    *r = c - s;
                }
                let theta = f(&rest);
                let k = (b + 1) as f64;
                for ((m, q), t) in mean.iter_mut().zip(m2.iter_mut()).zip(theta) {
                    let d = t - *m;
                    *m += d / k;
                    *q += d * (t - *m);
                }
            }
            let nb = done as f64;
            for (e, q) in err.iter_mut().zip(m2) {
                *e = ((nb - 1.0) / nb * q).sqrt();
            }
        }
        (values, err)
    }

    /// Bytes of memory held.
    pub fn memory_bytes(&self) -> usize {
        8 * self.sums.capacity()
    }

    /// Whether this table (read from a checkpoint) has the shape of `fresh`, the one the config
    /// builds, and only finite sums.
    pub fn check_shape(&self, fresh: &BlockTable, what: &str) -> Result<(), String> {
        if self.width != fresh.width || self.sums.len() != fresh.sums.len() {
            return Err(format!(
                "{what}: {} block sums of width {}, the config gives {} of width {}",
                self.sums.len(),
                self.width,
                fresh.sums.len(),
                fresh.width
            ));
        }
        if self.sums.iter().any(|s| !s.is_finite()) {
            return Err(format!("{what}: a block sum is not finite"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jackknife_of_a_mean_is_the_standard_error_of_the_mean() {
        // As in observe.rs: for the mean of block values the jackknife error is s/√B exactly.
        let x = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0];
        let mut t = BlockTable::new(x.len(), 2);
        for (b, v) in x.iter().enumerate() {
            t.block_mut(b).copy_from_slice(&[*v, 1.0]);
        }
        let (v, e) = t.estimate(x.len(), |s| vec![s[0] / s[1]]);
        let nb = x.len() as f64;
        let mean = x.iter().sum::<f64>() / nb;
        let s2 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (nb - 1.0);
        assert!((v[0] - mean).abs() < 1e-14);
        assert!((e[0] - (s2 / nb).sqrt()).abs() < 1e-13, "{} vs {}", e[0], (s2 / nb).sqrt());
    }

    #[test]
    fn jackknife_of_a_ratio_by_hand() {
        // a = (1, 2, 3), b = (1, 1, 2): the jackknife variance of Σa/Σb is 1/27 (observe.rs).
        let mut t = BlockTable::new(3, 2);
        for (k, (a, b)) in [(1.0, 1.0), (2.0, 1.0), (3.0, 2.0)].into_iter().enumerate() {
            t.block_mut(k).copy_from_slice(&[a, b]);
        }
        let (v, e) = t.estimate(3, |s| vec![s[0] / s[1]]);
        assert!((v[0] - 1.5).abs() < 1e-15);
        assert!((e[0] - (1.0f64 / 27.0).sqrt()).abs() < 1e-14, "{}", e[0]);
    }

    #[test]
    fn values_use_every_block_errors_the_completed_ones() {
        let mut t = BlockTable::new(4, 1);
        for b in 0..4 {
            t.block_mut(b)[0] = b as f64 + 1.0;
        }
        let (v, e) = t.estimate(1, |s| vec![s[0]]);
        assert_eq!(v[0], 10.0);
        assert!(e[0].is_nan());
        let (_, e) = t.estimate(2, |s| vec![s[0]]);
        assert!(e[0].is_finite());
    }

    #[test]
    fn welford_keeps_the_digits_of_nearly_equal_blocks() {
        // Blocks 1e8 + small noise: a naive Σθ² − (Σθ)²/B would lose the error entirely.
        let dev = [1e-3, -2e-3, 0.5e-3, 0.0, 1.5e-3, -1e-3];
        let mut t = BlockTable::new(dev.len(), 1);
        for (b, d) in dev.iter().enumerate() {
            t.block_mut(b)[0] = 1e8 + d;
        }
        let nb = dev.len() as f64;
        let (_, e) = t.estimate(dev.len(), |s| vec![s[0] / nb]);
        // The same jackknife from the deviations alone, where no digits are at stake.
        let theta: Vec<f64> = dev.iter().map(|d| (dev.iter().sum::<f64>() - d) / nb).collect();
        let tm = theta.iter().sum::<f64>() / nb;
        let want = ((nb - 1.0) / nb * theta.iter().map(|t| (t - tm).powi(2)).sum::<f64>()).sqrt();
        assert!((e[0] / want - 1.0).abs() < 1e-6, "{} vs {want}", e[0]);
    }
}
