//! Controllability of every vertex pair (A_i, B_i): rank of the controllability matrix from
//! its singular values, and the PBH test naming uncontrollable eigenvalues.
use crate::error::Result;
use crate::linalg::{eigenvalues, singular_values};
use crate::model::{Corner, TsModel};
use faer::Mat;
use faer::c64;
use serde::Serialize;

/// The rank and PBH tests of one vertex `(A_i, B_i)`.
#[derive(Debug, Clone, Serialize)]
pub struct VertexControllability {
    /// 1-based rule number.
    pub rule: usize,
    /// The rule's corner of the premise box.
    pub corner: Vec<Corner>,
    /// Number of states n.
    pub states: usize,
    /// Rank of the controllability matrix.
    pub rank: usize,
    /// Singular values below this count as zero: `max(n, n m) · eps · σ_max` (MATLAB's `rank`).
    pub rank_tolerance: f64,
    /// Its largest singular value.
    pub sigma_max: f64,
    /// Its smallest singular value.
    pub sigma_min: f64,
    /// Eigenvalues λ of A_i with rank [A_i − λI, B_i] < n, as `[re, im]`.
    pub uncontrollable_eigenvalues: Vec<[f64; 2]>,
    /// Smallest singular value of [A_i − λI, B_i] over the eigenvalues λ (PBH margin).
    pub pbh_min_sigma: f64,
    /// The PBH test's tolerance.
    pub pbh_tolerance: f64,
    /// Whether the rank is n and no eigenvalue fails PBH.
    pub controllable: bool,
}

/// `[B, AB, ..., A^{n-1} B]`.
pub fn controllability_matrix(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let m = b.ncols();
    let mut out = Mat::<f64>::zeros(n, n * m);
    let mut block = b.clone();
    for k in 0..n {
        out.as_mut().submatrix_mut(0, k * m, n, m).copy_from(&block);
        block = a * &block;
    }
    out
}

/// The rank and PBH tests of one vertex.
pub fn check_vertex(rule: usize, corner: &[Corner], a: &Mat<f64>, b: &Mat<f64>) -> Result<VertexControllability> {
    let n = a.nrows();
    let m = b.ncols();
    let co = controllability_matrix(a, b);
    let sv = singular_values(co.as_ref())?;
    let sigma_max = sv.first().copied().unwrap_or(0.0);
    let rank_tolerance = (n.max(n * m) as f64) * f64::EPSILON * sigma_max;
    let rank = sv.iter().filter(|s| **s > rank_tolerance).count();
    let sigma_min = sv.get(n.saturating_sub(1)).copied().unwrap_or(0.0);

    // PBH: rank [A − λI, B] = n for every eigenvalue λ of A (complex arithmetic).
    let scale = 1.0 + crate::linalg::max_abs(a.as_ref()).max(crate::linalg::max_abs(b.as_ref()));
    let pbh_tolerance = 1e-9 * scale;
    let mut uncontrollable = Vec::new();
    let mut pbh_min_sigma = f64::INFINITY;
    for (re, im) in eigenvalues(a.as_ref())? {
        let lam = c64::new(re, im);
        let pbh = Mat::<c64>::from_fn(n, n + m, |i, j| {
            if j < n {
                c64::new(a[(i, j)], 0.0) - if i == j { lam } else { c64::new(0.0, 0.0) }
            } else {
                c64::new(b[(i, j - n)], 0.0)
            }
        });
        let s = pbh
            .singular_values()
            .map_err(|e| crate::TsfcError::Internal(format!("SVD failed in the PBH test: {e:?}")))?;
        let smin = s.last().copied().unwrap_or(0.0);
        pbh_min_sigma = pbh_min_sigma.min(smin);
        if smin <= pbh_tolerance {
            uncontrollable.push([re, im]);
        }
    }
    if n == 0 {
        pbh_min_sigma = 0.0;
    }
    Ok(VertexControllability {
        rule,
        corner: corner.to_vec(),
        states: n,
        rank,
        rank_tolerance,
        sigma_max,
        sigma_min,
        controllable: rank == n && uncontrollable.is_empty(),
        uncontrollable_eigenvalues: uncontrollable,
        pbh_min_sigma,
        pbh_tolerance,
    })
}

/// Checks every vertex of the (design) model.
pub fn check_model(model: &TsModel) -> Result<Vec<VertexControllability>> {
    model
        .rules
        .iter()
        .map(|r| check_vertex(r.index, &r.corner, &r.a, &r.b))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::from_rows;

    #[test]
    fn double_integrator_is_controllable() {
        let a = from_rows(&[vec![0.0, 1.0], vec![0.0, 0.0]], 2);
        let b = from_rows(&[vec![0.0], vec![1.0]], 1);
        let r = check_vertex(1, &[], &a, &b).unwrap();
        assert!(r.controllable);
        assert_eq!(r.rank, 2);
        assert!(r.uncontrollable_eigenvalues.is_empty());
    }

    #[test]
    fn decoupled_mode_is_named_by_pbh() {
        // x2' = -3 x2 is not reached by the input: eigenvalue -3 is uncontrollable.
        let a = from_rows(&[vec![1.0, 0.0], vec![0.0, -3.0]], 2);
        let b = from_rows(&[vec![1.0], vec![0.0]], 1);
        let r = check_vertex(1, &[], &a, &b).unwrap();
        assert!(!r.controllable);
        assert_eq!(r.rank, 1);
        assert_eq!(r.uncontrollable_eigenvalues.len(), 1);
        assert!((r.uncontrollable_eigenvalues[0][0] + 3.0).abs() < 1e-12);
    }

    #[test]
    fn complex_uncontrollable_pair() {
        // an oscillator block that the input does not touch, plus a controlled integrator
        let a = from_rows(&[vec![0.0, 2.0, 0.0], vec![-2.0, 0.0, 0.0], vec![0.0, 0.0, 0.0]], 3);
        let b = from_rows(&[vec![0.0], vec![0.0], vec![1.0]], 1);
        let r = check_vertex(1, &[], &a, &b).unwrap();
        assert!(!r.controllable);
        let mut ims: Vec<f64> = r.uncontrollable_eigenvalues.iter().map(|e| e[1]).collect();
        ims.sort_by(f64::total_cmp);
        assert_eq!(ims.len(), 2);
        assert!((ims[0] + 2.0).abs() < 1e-12 && (ims[1] - 2.0).abs() < 1e-12);
    }
}
