//! The limits a constrained design claims of its invariant ellipsoid
//! `E = {e : e' X⁻¹ e ≤ 1}` (theory.md §10), re-computed from the claim's gains and X
//! alone: the extent of E along each bounded state (`√X[k,k]`), the peak feedback input of
//! every rule's gain on E (`√(k_ij X k_ij')`; the blend `Σ h_i k_ij` is a convex combination,
//! so the vertices bound it), and `V(e0) = e0' X⁻¹ e0` of every required error. Theorem 4
//! claims the same of every `E_i = {e' Q_i⁻¹ e ≤ 1}`; its certified set `{max_i e' Q_i⁻¹ e ≤ 1}`
//! lies in each, so the checks run once per shape. Non-strict: a peak may exceed its bound by
//! the solver's accuracy (relative 1e-6).
use crate::certificate::{BoundCheck, Claim, EllipsoidLimits};
use faer::Mat;

const SLACK: f64 = 1e-6;

fn bound(label: String, peak: f64, bound: f64) -> BoundCheck {
    BoundCheck {
        passed: peak.is_finite() && peak <= bound * (1.0 + SLACK),
        label,
        peak,
        bound,
    }
}

/// Every limit of `limits` checked on the ellipsoid of each shape with the claim's gains.
pub(crate) fn checks(c: &Claim, shapes: &[&Mat<f64>], limits: &EllipsoidLimits) -> Vec<BoundCheck> {
    let mut out = Vec::new();
    for (si, x) in shapes.iter().enumerate() {
        let tag = if shapes.len() > 1 {
            format!("Q{}: ", si + 1)
        } else {
            String::new()
        };
        out.extend(shape_checks(c, x, limits, &tag));
    }
    out
}

fn shape_checks(c: &Claim, x: &Mat<f64>, limits: &EllipsoidLimits, tag: &str) -> Vec<BoundCheck> {
    let n = x.nrows();
    let mut out = Vec::new();
    for &(k, d) in &limits.faces {
        out.push(bound(
            format!("{tag}max |e_{}| on the ellipsoid (premise face)", k + 1),
            x[(k, k)].max(0.0).sqrt(),
            d,
        ));
    }
    for (i, g) in c.gains.iter().enumerate() {
        for &(j, d) in &limits.input_room {
            let row = g.as_ref().submatrix(j, 0, 1, n).to_owned();
            let peak = (&row * x * row.transpose())[(0, 0)].max(0.0).sqrt();
            out.push(bound(
                format!("{tag}rule {}: max |u{}| (feedback part) on the ellipsoid", i + 1, j + 1),
                peak,
                d,
            ));
        }
    }
    let p = crate::linalg::inverse_spd(x.as_ref());
    for (s, e0) in limits.required.iter().enumerate() {
        let e = Mat::from_fn(n, 1, |i, _| e0[i]);
        let v = p.as_ref().map_or(f64::NAN, |p| (e.transpose() * p * &e)[(0, 0)]);
        out.push(bound(
            format!("{tag}required error {}: V(e0) = e0' S^-1 e0 <= 1", s + 1),
            v,
            1.0,
        ));
    }
    out
}
