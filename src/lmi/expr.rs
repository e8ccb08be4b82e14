//! Affine matrix expressions `F(x) = F0 + Σ_k x_k F_k` over the scalars of an LMI problem.
use crate::linalg::{asymmetry, max_abs};
use faer::Mat;
use std::collections::BTreeMap;

/// A matrix affine in the problem's scalars: `F0 + Σ_k x_k F_k`, with the nonzero `F_k` only.
#[derive(Debug, Clone)]
pub struct AffineMat {
    constant: Mat<f64>,
    /// Scalar index → coefficient matrix (ordered, so problem assembly is deterministic).
    terms: BTreeMap<usize, Mat<f64>>,
}

impl AffineMat {
    /// The zero expression of a size.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        AffineMat {
            constant: Mat::zeros(rows, cols),
            terms: BTreeMap::new(),
        }
    }

    /// A constant matrix.
    pub fn constant(m: Mat<f64>) -> Self {
        AffineMat {
            constant: m,
            terms: BTreeMap::new(),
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

    pub(super) fn add_term(&mut self, k: usize, coeff: Mat<f64>) {
        match self.terms.get_mut(&k) {
            Some(c) => *c += &coeff,
            None => {
                self.terms.insert(k, coeff);
            }
        }
    }

    /// `F0`.
    pub fn constant_part(&self) -> &Mat<f64> {
        &self.constant
    }

    /// The nonzero coefficient matrices `(k, F_k)`.
    pub fn terms(&self) -> impl Iterator<Item = (usize, &Mat<f64>)> {
        self.terms.iter().map(|(k, m)| (*k, m))
    }

    fn map(&self, f: impl Fn(&Mat<f64>) -> Mat<f64>) -> Self {
        AffineMat {
            constant: f(&self.constant),
            terms: self.terms.iter().map(|(k, m)| (*k, f(m))).collect(),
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
        self.map(|m| m * faer::Scale(s))
    }

    /// The sum.
    pub fn plus(&self, other: &AffineMat) -> Self {
        assert_eq!(
            (self.rows(), self.cols()),
            (other.rows(), other.cols()),
            "plus: dimension mismatch"
        );
        let mut out = self.clone();
        out.constant += &other.constant;
        for (k, m) in &other.terms {
            out.add_term(*k, m.clone());
        }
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
        let mut out = AffineMat::zeros(h, w);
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
                let place = |m: &Mat<f64>| {
                    let mut big = Mat::zeros(h, w);
                    big.as_mut().submatrix_mut(r0, c0, m.nrows(), m.ncols()).copy_from(m);
                    big
                };
                out.constant
                    .as_mut()
                    .submatrix_mut(r0, c0, blk.rows(), blk.cols())
                    .copy_from(&blk.constant);
                for (k, m) in &blk.terms {
                    out.add_term(*k, place(m));
                }
                c0 += widths[bj];
            }
            r0 += heights[bi];
        }
        out
    }

    /// Evaluates at a solution vector (used only by tests: verification rebuilds matrices
    /// from the theorem's formulas, not from this representation).
    pub fn eval(&self, x: &[f64]) -> Mat<f64> {
        let mut m = self.constant.clone();
        for (k, c) in &self.terms {
            m += c * faer::Scale(x[*k]);
        }
        m
    }

    pub(super) fn asymmetry(&self) -> f64 {
        self.terms
            .values()
            .map(|m| asymmetry(m.as_ref()))
            .fold(asymmetry(self.constant.as_ref()), f64::max)
    }

    pub(super) fn scale(&self) -> f64 {
        self.terms
            .values()
            .map(|m| max_abs(m.as_ref()))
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
}
