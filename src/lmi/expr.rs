//! Affine matrix expressions `F(x) = F0 + Σ_k x_k F_k` over the scalars of an LMI problem.
use crate::linalg::{asymmetry, max_abs};
use faer::{Mat, MatRef};

/// A matrix affine in the problem's scalars: `F0 + Σ_k x_k F_k`, with the nonzero `F_k` only.
///
/// The coefficients share one column-major buffer. Why: as one faer matrix each (padded to
/// a multiple of 8 rows, one allocation per matrix) the 92,832 coefficients of the 64-rule
/// Tanaka–Wang problem took 35.7 MB, a third of the whole run's peak memory; here they take
/// 26.7 MB (docs/benchmarks.md, "2026-12-23 (3)").
#[derive(Debug, Clone)]
pub struct AffineMat {
    constant: Mat<f64>,
    /// The scalar indices of the coefficients, increasing (so that problem assembly is
    /// deterministic).
    keys: Vec<usize>,
    /// `F_k` for `keys[i]` at `data[i·rc .. (i+1)·rc]`, column-major (`rc` = rows · cols).
    data: Vec<f64>,
}

impl AffineMat {
    /// The zero expression of a size.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        AffineMat::constant(Mat::zeros(rows, cols))
    }

    /// A constant matrix.
    pub fn constant(m: Mat<f64>) -> Self {
        AffineMat {
            constant: m,
            keys: Vec::new(),
            data: Vec::new(),
        }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.constant.nrows()
    }
    /// Columns.
    pub fn cols(&self) -> usize {
        self.constant.ncols()
    }

    fn size(&self) -> usize {
        self.rows() * self.cols()
    }

    /// Column-major entries of a matrix of this expression's size.
    fn entries(m: MatRef<'_, f64>) -> impl Iterator<Item = f64> + '_ {
        (0..m.ncols()).flat_map(move |j| (0..m.nrows()).map(move |i| m[(i, j)]))
    }

    /// Adds `coeff` to the coefficient of scalar `k` (appending is the common case: a
    /// variable's own terms come in increasing order).
    pub(super) fn add_term(&mut self, k: usize, coeff: MatRef<'_, f64>) {
        assert_eq!(
            (coeff.nrows(), coeff.ncols()),
            (self.rows(), self.cols()),
            "add_term: dimension mismatch"
        );
        let rc = self.size();
        match self.keys.binary_search(&k) {
            Ok(i) => self.data[i * rc..(i + 1) * rc]
                .iter_mut()
                .zip(Self::entries(coeff))
                .for_each(|(d, v)| *d += v),
            Err(i) if i == self.keys.len() => {
                self.keys.push(k);
                self.data.extend(Self::entries(coeff));
            }
            Err(i) => {
                self.keys.insert(i, k);
                self.data.splice(i * rc..i * rc, Self::entries(coeff));
            }
        }
    }

    /// `F0`.
    pub fn constant_part(&self) -> &Mat<f64> {
        &self.constant
    }

    /// The nonzero coefficient matrices `(k, F_k)`, by increasing `k`.
    pub fn terms(&self) -> impl Iterator<Item = (usize, MatRef<'_, f64>)> {
        let (r, c) = (self.rows(), self.cols());
        let rc = (r * c).max(1);
        self.keys
            .iter()
            .zip(self.data.chunks_exact(rc))
            .map(move |(k, d)| (*k, MatRef::from_column_major_slice(d, r, c)))
    }

    fn map(&self, f: impl Fn(MatRef<'_, f64>) -> Mat<f64>) -> Self {
        let constant = f(self.constant.as_ref());
        let mut data = Vec::with_capacity(self.keys.len() * constant.nrows() * constant.ncols());
        for (_, m) in self.terms() {
            data.extend(Self::entries(f(m).as_ref()));
        }
        AffineMat {
            constant,
            keys: self.keys.clone(),
            data,
        }
    }

    /// `l · self`.
    pub fn lmul(&self, l: &Mat<f64>) -> Self {
        assert_eq!(l.ncols(), self.rows(), "lmul: dimension mismatch");
        self.map(|m| l * m)
    }

    /// `self · r`.
    pub fn rmul(&self, r: &Mat<f64>) -> Self {
        assert_eq!(self.cols(), r.nrows(), "rmul: dimension mismatch");
        self.map(|m| m * r)
    }

    /// The transpose.
    pub fn t(&self) -> Self {
        self.map(|m| m.transpose().to_owned())
    }

    /// Scaled by `s`.
    pub fn scale_by(&self, s: f64) -> Self {
        let mut out = self.clone();
        out.constant = &out.constant * faer::Scale(s);
        out.data.iter_mut().for_each(|v| *v *= s);
        out
    }

    /// The sum (a merge of the two coefficient lists).
    pub fn plus(&self, other: &AffineMat) -> Self {
        assert_eq!(
            (self.rows(), self.cols()),
            (other.rows(), other.cols()),
            "plus: dimension mismatch"
        );
        let rc = self.size();
        let mut out = AffineMat::constant(&self.constant + &other.constant);
        out.keys.reserve(self.keys.len() + other.keys.len());
        out.data.reserve(self.data.len() + other.data.len());
        let (mut a, mut b) = (0, 0);
        while a < self.keys.len() || b < other.keys.len() {
            let (ka, kb) = (self.keys.get(a), other.keys.get(b));
            match (ka, kb) {
                (Some(x), Some(y)) if x == y => {
                    out.keys.push(*x);
                    let (u, v) = (&self.data[a * rc..(a + 1) * rc], &other.data[b * rc..(b + 1) * rc]);
                    out.data.extend(u.iter().zip(v).map(|(u, v)| u + v));
                    (a, b) = (a + 1, b + 1);
                }
                (Some(x), y) if y.is_none_or(|y| x < y) => {
                    out.keys.push(*x);
                    out.data.extend_from_slice(&self.data[a * rc..(a + 1) * rc]);
                    a += 1;
                }
                (_, Some(y)) => {
                    out.keys.push(*y);
                    out.data.extend_from_slice(&other.data[b * rc..(b + 1) * rc]);
                    b += 1;
                }
                (_, None) => unreachable!("the loop runs while a list has terms"),
            }
        }
        // shared scalars leave room unused: a problem keeps its expressions as built
        out.keys.shrink_to_fit();
        out.data.shrink_to_fit();
        out
    }

    /// The difference.
    pub fn minus(&self, other: &AffineMat) -> Self {
        self.plus(&other.scale_by(-1.0))
    }

    /// `s I_n` for a scalar (1 x 1) expression `s`.
    pub fn times_identity(&self, n: usize) -> Self {
        assert_eq!(
            (self.rows(), self.cols()),
            (1, 1),
            "times_identity needs a scalar expression"
        );
        self.map(|m| Mat::<f64>::identity(n, n) * faer::Scale(m[(0, 0)]))
    }

    /// `self + self'` (He in theory.md notation).
    pub fn he(&self) -> Self {
        self.plus(&self.t())
    }

    /// Adds a constant matrix.
    pub fn plus_const(&self, c: &Mat<f64>) -> Self {
        let mut out = self.clone();
        out.constant += c;
        out
    }

    /// Block matrix from rows of blocks (all blocks in a block-row share their height, in a
    /// block-column their width).
    pub fn block(rows: &[Vec<AffineMat>]) -> Self {
        let heights: Vec<usize> = rows.iter().map(|r| r[0].rows()).collect();
        let widths: Vec<usize> = rows[0].iter().map(|b| b.cols()).collect();
        let (h, w) = (heights.iter().sum(), widths.iter().sum());
        let mut keys: Vec<usize> = rows.iter().flatten().flat_map(|b| b.keys.iter().copied()).collect();
        keys.sort_unstable();
        keys.dedup();
        let mut out = AffineMat {
            constant: Mat::zeros(h, w),
            data: vec![0.0; keys.len() * h * w],
            keys,
        };
        // the sub-blocks are disjoint: a scalar's places are copied, never summed, straight
        // into the shared buffer (a full-size matrix per scalar, then appended, made the
        // builds of the PDLF probes a tenth of `attitude_fastest`'s run)
        let mut r0 = 0;
        for (bi, row) in rows.iter().enumerate() {
            assert_eq!(row.len(), widths.len(), "block: ragged block rows");
            let mut c0 = 0;
            for (bj, blk) in row.iter().enumerate() {
                assert_eq!(
                    (blk.rows(), blk.cols()),
                    (heights[bi], widths[bj]),
                    "block: size mismatch at ({bi},{bj})"
                );
                out.place(blk, r0, c0);
                c0 += widths[bj];
            }
            r0 += heights[bi];
        }
        out
    }

    /// Copies `blk`'s constant and coefficients into `self` at row `r0`, column `c0`; every
    /// scalar of `blk` must be one of `self`'s.
    fn place(&mut self, blk: &AffineMat, r0: usize, c0: usize) {
        let (r, c) = (blk.rows(), blk.cols());
        self.constant
            .as_mut()
            .submatrix_mut(r0, c0, r, c)
            .copy_from(&blk.constant);
        let (h, size, sub) = (self.rows(), self.size(), r * c);
        if sub == 0 {
            return;
        }
        for (i, k) in blk.keys.iter().enumerate() {
            let slot = self
                .keys
                .binary_search(k)
                .expect("block: a sub-block's scalar is listed");
            let to = &mut self.data[slot * size..(slot + 1) * size];
            let from = &blk.data[i * sub..(i + 1) * sub];
            for (j, col) in from.chunks_exact(r).enumerate() {
                let at = (c0 + j) * h + r0;
                to[at..at + r].copy_from_slice(col);
            }
        }
    }

    /// The expression over renumbered scalars: scalar `k` becomes `map[k]`, and
    /// coefficients that land on one scalar are summed (tied variables, [`super::tie`]).
    pub(super) fn remapped(&self, map: &[usize]) -> Self {
        let mut out = AffineMat::constant(self.constant.clone());
        for (k, m) in self.terms() {
            out.add_term(map[k], m);
        }
        out
    }

    /// The same data exactly (`-0.0` counts as `0.0`).
    pub(super) fn same_as(&self, other: &AffineMat) -> bool {
        self.constant == other.constant && self.keys == other.keys && self.data == other.data
    }

    /// Evaluates at a solution vector (used only by tests: verification rebuilds matrices
    /// from the theorem's formulas, not from this representation).
    pub fn eval(&self, x: &[f64]) -> Mat<f64> {
        let mut m = self.constant.clone();
        for (k, c) in self.terms() {
            m += c * faer::Scale(x[k]);
        }
        m
    }

    pub(super) fn asymmetry(&self) -> f64 {
        self.terms()
            .map(|(_, m)| asymmetry(m))
            .fold(asymmetry(self.constant.as_ref()), f64::max)
    }

    pub(super) fn scale(&self) -> f64 {
        self.terms()
            .map(|(_, m)| max_abs(m))
            .fold(max_abs(self.constant.as_ref()), f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::super::LmiProblem;
    use super::*;
    use crate::linalg::from_rows;

    #[test]
    fn lyapunov_expression_evaluates_like_the_formula() {
        let mut p = LmiProblem::new();
        let x = p.symmetric("X", 2);
        let m = p.full("M", 1, 2);
        let a = from_rows(&[vec![0.0, 1.0], vec![-2.0, -3.0]], 2);
        let b = from_rows(&[vec![0.0], vec![1.0]], 1);
        let f = p.var(x).lmul(&a).he().minus(&p.var(m).lmul(&b).he());
        // a concrete point: X = [[2, 0.5], [0.5, 1]], M = [1, -1]
        let mut vals = vec![0.0; p.n_scalars()];
        vals[0] = 2.0;
        vals[1] = 0.5;
        vals[2] = 1.0;
        vals[3] = 1.0;
        vals[4] = -1.0;
        let xv = p.value(x, &vals);
        let mv = p.value(m, &vals);
        assert_eq!(xv[(0, 1)], 0.5);
        assert_eq!(mv[(0, 1)], -1.0);
        let direct = &a * &xv + &xv * a.transpose() - &b * &mv - mv.transpose() * b.transpose();
        let got = f.eval(&vals);
        assert!((0..2).all(|i| (0..2).all(|j| (got[(i, j)] - direct[(i, j)]).abs() < 1e-14)));
    }

    #[test]
    fn block_places_terms() {
        let mut p = LmiProblem::new();
        let s = p.scalar("t");
        let one = AffineMat::constant(Mat::identity(1, 1));
        let blk = AffineMat::block(&[vec![p.var(s), one.clone()], vec![one, p.var(s).scale_by(2.0)]]);
        let v = blk.eval(&[3.0]);
        assert_eq!((v[(0, 0)], v[(0, 1)], v[(1, 0)], v[(1, 1)]), (3.0, 1.0, 1.0, 6.0));
    }

    /// A block matrix of sub-blocks of unequal sizes, with scalars shared between some of
    /// them and absent from others, evaluates to the sub-blocks' values in their places.
    #[test]
    fn block_of_unequal_blocks_with_shared_scalars_evaluates_in_place() {
        let mut p = LmiProblem::new();
        let a = p.symmetric("A", 2);
        let b = p.full("B", 2, 3);
        let t = p.scalar("t");
        let c3 = AffineMat::constant(Mat::from_fn(3, 3, |i, j| (i * 3 + j) as f64));
        let blocks = vec![
            vec![p.var(a), p.var(b).plus(&p.var(b).scale_by(0.5))],
            vec![p.var(b).t(), c3.plus(&p.var(t).times_identity(3))],
        ];
        let big = AffineMat::block(&blocks);
        let vals: Vec<f64> = (0..p.n_scalars()).map(|k| 0.3 + 1.7 * k as f64).collect();
        let got = big.eval(&vals);
        let (mut r0, mut want) = (0, Mat::<f64>::zeros(5, 5));
        for row in &blocks {
            let mut c0 = 0;
            for blk in row {
                want.as_mut()
                    .submatrix_mut(r0, c0, blk.rows(), blk.cols())
                    .copy_from(blk.eval(&vals));
                c0 += blk.cols();
            }
            r0 += row[0].rows();
        }
        assert!((&got - &want).norm_max() == 0.0, "{got:?} against {want:?}");
    }

    /// The shared buffer keeps each coefficient with its scalar: sums of expressions with
    /// interleaved and shared scalars, and a term added in the middle, evaluate like the
    /// matrices they stand for, and list their scalars in increasing order.
    #[test]
    fn sums_of_interleaved_terms_evaluate_like_their_matrices() {
        let mat = |v: f64| from_rows(&[vec![v, 1.0, 0.0], vec![2.0, -v, 3.0]], 3);
        let single = |k: usize, v: f64| {
            let mut e = AffineMat::zeros(2, 3);
            e.add_term(k, mat(v).as_ref());
            e
        };
        let a = single(0, 1.0).plus(&single(3, 2.0));
        let b = single(5, 4.0).plus(&single(1, 3.0)).plus(&single(3, -1.0));
        let mut sum = a.plus(&b).plus_const(&mat(0.5));
        sum.add_term(2, mat(7.0).as_ref());
        let keys: Vec<usize> = sum.terms().map(|(k, _)| k).collect();
        assert_eq!(keys, vec![0, 1, 2, 3, 5]);
        let merged = a.plus(&b);
        assert_eq!(
            merged.data.capacity(),
            4 * 6,
            "no spare room kept for the shared scalar 3"
        );
        let x = [1.5, -2.0, 0.25, 3.0, 0.0, -0.5];
        let mut want = mat(0.5);
        for (k, v) in [(0, 1.0), (3, 2.0), (5, 4.0), (1, 3.0), (3, -1.0), (2, 7.0)] {
            want += mat(v) * faer::Scale(x[k]);
        }
        let got = sum.eval(&x);
        assert!((0..2).all(|i| (0..3).all(|j| (got[(i, j)] - want[(i, j)]).abs() < 1e-12)));
        let scaled = sum.t().scale_by(-2.0).eval(&x);
        assert!((0..2).all(|i| (0..3).all(|j| (scaled[(j, i)] + 2.0 * want[(i, j)]).abs() < 1e-12)));
    }
}
