//! Small dense helpers on faer used across tsfc (conversions, spectra, solves).
use crate::error::{Result, TsfcError};
use faer::{Mat, MatRef, Side};

/// A matrix from row-major nested rows (all rows must have `cols` entries).
pub fn from_rows(rows: &[Vec<f64>], cols: usize) -> Mat<f64> {
    Mat::from_fn(rows.len(), cols, |i, j| rows[i][j])
}

/// Row-major nested rows, the JSON layout.
pub fn to_rows(m: MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// The n × n identity.
pub fn identity(n: usize) -> Mat<f64> {
    Mat::identity(n, n)
}

/// Largest absolute entry (0 for an empty matrix).
pub fn max_abs(m: MatRef<'_, f64>) -> f64 {
    let mut s: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s = s.max(m[(i, j)].abs());
        }
    }
    s
}

/// Largest absolute asymmetry `|m_ij - m_ji|`.
pub fn asymmetry(m: MatRef<'_, f64>) -> f64 {
    let mut s: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..j {
            s = s.max((m[(i, j)] - m[(j, i)]).abs());
        }
    }
    s
}

/// `(m + m') / 2`.
pub fn symmetrize(m: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

/// Eigenvalues of a symmetric matrix (read as `(m + m')/2`), ascending.
pub fn sym_eigenvalues(m: MatRef<'_, f64>) -> Result<Vec<f64>> {
    symmetrize(m)
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|e| TsfcError::Internal(format!("symmetric eigenvalue solver failed: {e:?}")))
}

/// Eigenvalues of a general real matrix as `(re, im)`, sorted by real part then imaginary part.
pub fn eigenvalues(m: MatRef<'_, f64>) -> Result<Vec<(f64, f64)>> {
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    let ev = m
        .eigenvalues_from_real()
        .map_err(|e| TsfcError::Internal(format!("eigenvalue solver failed: {e:?}")))?;
    let mut v: Vec<(f64, f64)> = ev.iter().map(|c| (c.re, c.im)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    Ok(v)
}

/// Singular values, descending.
pub fn singular_values(m: MatRef<'_, f64>) -> Result<Vec<f64>> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Ok(Vec::new());
    }
    m.singular_values()
        .map_err(|e| TsfcError::Internal(format!("SVD failed: {e:?}")))
}

/// `m x^{-1}` for symmetric positive definite `x` (via Cholesky); `None` if `x` is not SPD.
pub fn right_solve_spd(m: MatRef<'_, f64>, x: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let llt = symmetrize(x).llt(Side::Lower).ok()?;
    // K X = M  <=>  X K' = M'  (X symmetric)
    let kt = faer::linalg::solvers::Solve::solve(&llt, m.transpose().to_owned());
    Some(kt.transpose().to_owned())
}

/// Runs faer's kernels sequentially (once per process). tsfc's matrices are small (at most a
/// few dozen rows), where faer's default rayon dispatch costs more than the arithmetic:
/// measured on the 2-core machine, building the `altitude_mpc` SDP took 1.6 ms with the
/// default and 0.17 ms sequential, and its verification 14 ms and 2.0 ms. The parallelism
/// tsfc has is across designs and grid points (rayon in sweep-ts and map), where nested
/// kernel parallelism only competes with it.
pub fn sequential_kernels() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| faer::set_global_parallelism(faer::Par::Seq));
}

/// Inverse of a symmetric positive definite matrix; `None` if not SPD.
pub fn inverse_spd(x: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let n = x.nrows();
    right_solve_spd(identity(n).as_ref(), x).map(|m| symmetrize(m.as_ref()))
}

/// Symmetric square root of a symmetric positive semidefinite matrix; `None` if it has an
/// eigenvalue below `−1e-12 · max(1, |λ|max)`.
pub fn sym_sqrt(m: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let n = m.nrows();
    let evd = symmetrize(m).self_adjoint_eigen(Side::Lower).ok()?;
    let s = evd.S();
    let u = evd.U();
    let top = (0..n).map(|i| s[i].abs()).fold(1.0, f64::max);
    if (0..n).any(|i| s[i] < -1e-12 * top) {
        return None;
    }
    let d = Mat::from_fn(n, n, |i, j| if i == j { s[i].max(0.0).sqrt() } else { 0.0 });
    Some(symmetrize((u * d * u.transpose()).as_ref()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_rotation_are_complex_pair() {
        let m = from_rows(&[vec![0.0, -2.0], vec![2.0, 0.0]], 2);
        let ev = eigenvalues(m.as_ref()).unwrap();
        assert!((ev[0].0).abs() < 1e-14 && (ev[0].1 + 2.0).abs() < 1e-14);
        assert!((ev[1].1 - 2.0).abs() < 1e-14);
    }

    #[test]
    fn right_solve_inverts_spd() {
        let x = from_rows(&[vec![4.0, 1.0], vec![1.0, 3.0]], 2);
        let m = from_rows(&[vec![1.0, 2.0]], 2);
        let k = right_solve_spd(m.as_ref(), x.as_ref()).unwrap();
        let back = &k * &x;
        assert!((back[(0, 0)] - 1.0).abs() < 1e-14 && (back[(0, 1)] - 2.0).abs() < 1e-14);
        let not_spd = from_rows(&[vec![1.0, 2.0], vec![2.0, 1.0]], 2);
        assert!(right_solve_spd(m.as_ref(), not_spd.as_ref()).is_none());
    }
}
