//! The per-block work of an iteration over the threads of the current rayon pool, for
//! problems large enough to pay for it, with answers that do not depend on the thread count.
//!
//! Why: on a 64-rule Tanaka–Wang model (2,082 blocks of 6×6, 790 scalars) about four fifths
//! of an iteration is per-block work (factorizations, the Schur assembly, `Σ y_k F_k`,
//! `A* Z`), one thread's 0.1 s.
//!
//! How the answers stay the same: a per-block result is computed by the same code whatever
//! the thread. The Schur assembly, a sum over the blocks into M, is split by ranges of M's
//! columns, each range owned by one task, so that every entry still adds its blocks' terms
//! one after the other in block order. An adjoint `Σ_b A_b* G_b` takes each block's inner
//! products in parallel and adds them on the calling thread in block order. The results
//! are bit-identical to the serial loops' (a unit test compares them), so the pool's size
//! (`--threads`) changes the time only.
use super::Block;
use rayon::prelude::*;
use std::ops::Range;

/// Estimated work of the Schur assembly ([`work`], about one unit per multiply–add) from
/// which the iterations use the pool. Measured with two threads (solver time, three runs
/// each, serial against parallel): random Tanaka–Wang models of 8 rules (work 4.4e5) 16–20
/// against 17–21 ms, 16 rules (1.7e6) 78–95 against 68–75 ms, 32 rules (6.8e6) 330–342
/// against 267–346 ms; the online attitude MPC step (3.3e5, called from outside the pool
/// in its benchmark) 7.4 against 12.2 ms cold and 3.1 against 4.0 ms warm: a dozen
/// hand-offs per iteration cost more than they save below about 1e6. The largest shipped
/// design, attitude_pdlf, is 5.7e5 and stays serial.
const PARALLEL_FROM: f64 = 1e6;
/// Tasks per thread for the sums over scalar ranges (the ranges balance estimated work; a
/// few per thread even out the estimate's error).
const TASKS_PER_THREAD: usize = 4;

/// How one problem's per-block work is split.
pub struct Plan {
    /// Whether to use the pool at all.
    parallel: bool,
    /// Ranges of M's columns for the Schur assembly.
    schur: Ranges,
    /// Blocks per task of [`Plan::map`].
    min_blocks: usize,
}

/// Consecutive ranges of scalars, and for each the blocks that have scalars in it, with
/// the places of those scalars in the block's `vars`.
struct Ranges {
    ranges: Vec<Range<usize>>,
    touching: Vec<Vec<Touching>>,
}

/// A block (its index) and the places in its `vars` of its scalars in a range.
type Touching = (usize, Range<usize>);

impl Ranges {
    fn new(blocks: &[&Block], ranges: Vec<Range<usize>>) -> Ranges {
        let touching = ranges
            .iter()
            .map(|r| {
                let local = blocks.iter().map(|b| b.local(r));
                local.enumerate().filter(|(_, l)| !l.is_empty()).collect()
            })
            .collect();
        Ranges { ranges, touching }
    }
}

impl Plan {
    /// The split for `blocks` over `nvar` scalars in the current pool.
    pub fn new(blocks: &[&Block], nvar: usize) -> Plan {
        let schur_work = work(blocks, nvar);
        let threads = rayon::current_num_threads();
        let parallel = threads > 1 && schur_work.iter().sum::<f64>() >= PARALLEL_FROM;
        let tasks = if parallel { threads * TASKS_PER_THREAD } else { 1 };
        Plan {
            parallel,
            schur: Ranges::new(blocks, balanced(&schur_work, tasks)),
            min_blocks: blocks.len().div_ceil(tasks).max(1),
        }
    }

    /// Whether the per-block work goes to the pool.
    #[cfg(test)]
    pub fn is_parallel(&self) -> bool {
        self.parallel
    }

    /// `f(i)` for every block index `i < count`, in order.
    pub fn map<T: Send>(&self, count: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        if self.parallel {
            (0..count)
                .into_par_iter()
                .with_min_len(self.min_blocks)
                .map(f)
                .collect()
        } else {
            (0..count).map(f).collect()
        }
    }

    /// Like [`Plan::map`] for results that can fail: `None` if any does (after all are
    /// tried; a failure ends the solve, so it need not be quick).
    pub fn try_map<T: Send>(&self, count: usize, f: impl Fn(usize) -> Option<T> + Sync + Send) -> Option<Vec<T>> {
        self.map(count, f).into_iter().collect()
    }

    /// [`Plan::map`], and `out[k] += ⟨F_bk, g(&f(b))⟩` summed over the blocks, each entry in
    /// block order, in one pass: each block's coefficients are read for its inner products while they are
    /// still in cache from `f(i)`. Why: the 64-rule model's coefficients (21 MB) do not
    /// stay in cache from one pass to the next, and an adjoint cost 0.75 µs a block there
    /// against 0.35 µs on the 16-rule model, whose coefficients do. Fusing the residuals'
    /// and the corrected direction's passes took the 64-rule solve (two threads, five
    /// alternating runs) from 1.71 to 1.68 s at the median; the sums are added in the order
    /// of the separate passes, so the answers were bit-identical. In parallel the inner
    /// products are formed per block and added on the calling thread (split by scalar
    /// ranges, the blocks' arrays were set up once per range and block, a cost that doubled
    /// the adjoint's time on the 64-rule model).
    pub fn map_with_adjoint<T: Send>(
        &self,
        blocks: &[&Block],
        f: impl Fn(usize) -> T + Sync + Send,
        g: impl for<'t> Fn(&'t T) -> &'t [f64] + Sync + Send,
        out: &mut [f64],
    ) -> Vec<T> {
        if !self.parallel {
            let mut g_sym = Vec::new();
            return (0..blocks.len())
                .map(|i| {
                    let t = f(i);
                    blocks[i].adjoint_into(g(&t), out, &mut g_sym);
                    t
                })
                .collect();
        }
        let each = self.map(blocks.len(), |i| {
            let t = f(i);
            let dots = blocks[i].inner_products(g(&t), &mut Vec::new());
            (t, dots)
        });
        let mut ts = Vec::with_capacity(each.len());
        for (b, (t, d)) in blocks.iter().zip(each) {
            for (&k, v) in b.vars.iter().zip(&d) {
                out[k] += v;
            }
            ts.push(t);
        }
        ts
    }

    /// `out[k] += ⟨F_bk, g_b⟩` summed over the blocks, each entry in block order
    /// ([`Plan::map_with_adjoint`] of the given `g_b`).
    pub fn adjoint_into(&self, blocks: &[&Block], g: &[Vec<f64>], out: &mut [f64]) {
        self.map_with_adjoint(blocks, |i| &g[i], |t| t.as_slice(), out);
    }

    /// `M_kj += Σ_b ⟨F_bk, S_b⁻¹ F_bj Z_b⟩` into the upper triangle of the column-major
    /// `nvar × nvar` matrix `m`, each column summed in block order: one task per range of
    /// columns, over the blocks that touch it.
    pub fn schur_into(&self, blocks: &[&Block], s_inv: &[&[f64]], z: &[Vec<f64>], m: &mut [f64], nvar: usize) {
        let columns = |(start, touching, part): (usize, &[Touching], &mut [f64])| {
            let mut scratch = super::SchurScratch::default();
            for (i, local) in touching {
                let one = super::Columns {
                    local: local.clone(),
                    start,
                    nvar,
                };
                super::schur_columns(blocks[*i], s_inv[*i], &z[*i], one, part, &mut scratch);
            }
        };
        let mut parts = Vec::with_capacity(self.schur.ranges.len());
        let mut rest = m;
        for (r, touching) in self.schur.ranges.iter().zip(&self.schur.touching) {
            let (part, tail) = rest.split_at_mut(r.len() * nvar);
            parts.push((r.start, touching.as_slice(), part));
            rest = tail;
        }
        if self.parallel {
            parts.into_par_iter().for_each(columns);
        } else {
            parts.into_iter().for_each(columns);
        }
    }
}

/// Estimated work per column of the Schur assembly: forming `S⁻¹ F_j Z` (two rank-one
/// `n × n` terms per arrow) and one sparse inner product with each earlier coefficient of
/// the block.
fn work(blocks: &[&Block], nvar: usize) -> Vec<f64> {
    let mut schur = vec![0.0; nvar];
    for b in blocks {
        let n2 = (b.n * b.n) as f64;
        let mut earlier = 0.0;
        for (k, e) in b.coefs() {
            earlier += e.entries() as f64;
            schur[k] += 2.0 * n2 * e.arrow_count() as f64 + earlier;
        }
    }
    schur
}

/// Up to `parts` consecutive ranges covering `0..weights.len()` with about equal sums.
fn balanced(weights: &[f64], parts: usize) -> Vec<Range<usize>> {
    let n = weights.len();
    if parts <= 1 || n == 0 {
        return std::iter::once(0..n).collect();
    }
    let total: f64 = weights.iter().sum();
    let mut ranges = Vec::with_capacity(parts);
    let (mut start, mut acc) = (0, 0.0);
    for (i, w) in weights.iter().enumerate() {
        acc += w;
        let target = total * (ranges.len() + 1) as f64 / parts as f64;
        if acc >= target && ranges.len() + 1 < parts {
            ranges.push(start..i + 1);
            start = i + 1;
        }
    }
    ranges.push(start..n);
    ranges
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_ranges_cover_everything_once() {
        let w = [1.0, 1.0, 8.0, 1.0, 1.0, 1.0, 1.0, 2.0];
        for parts in 1..=10 {
            let r = balanced(&w, parts);
            assert!(r.len() <= parts.max(1));
            assert_eq!(r[0].start, 0);
            assert_eq!(r.last().unwrap().end, w.len());
            assert!(r.windows(2).all(|p| p[0].end == p[1].start));
        }
        // the first of two ranges ends with the heavy scalar: 10 of the 16 in it, 6 after
        assert_eq!(balanced(&w, 2), vec![0..3, 3..8]);
        assert_eq!(balanced(&[], 4), std::iter::once(0..0).collect::<Vec<_>>());
    }
}
