//! The level sets `{e : V(e) ≤ ρ}` of a certificate: `V = e' X⁻¹ e` (Theorems 1, 3, 5) or
//! `V = e' Q(h)⁻¹ e` (Theorem 4), bounded through the `Q_i` (theory.md §9): the support of the
//! set in direction c is at most `sqrt(ρ max_i c' Q_i c)`, and an initial error is inside when
//! `max_i e' Q_i⁻¹ e ≤ ρ` (convexity of the matrix inverse).
use crate::certificate::{Claim, Lyapunov};
use crate::linalg::inverse_spd;
use faer::Mat;

pub(super) struct Metric {
    shapes: Vec<Mat<f64>>,
    inverses: Vec<Mat<f64>>,
    pdlf: bool,
}

impl Metric {
    pub(super) fn of(c: &Claim) -> Result<Self, String> {
        let (shapes, pdlf) = match &c.lyapunov {
            Lyapunov::Quadratic { x } | Lyapunov::Mpc { x, .. } => (vec![x.clone()], false),
            Lyapunov::Pdlf { q, .. } => (q.clone(), q.len() > 1),
        };
        let inverses = shapes
            .iter()
            .map(|s| inverse_spd(s.as_ref()).ok_or("the certificate matrix is not positive definite"))
            .collect::<Result<_, _>>()?;
        Ok(Metric { shapes, inverses, pdlf })
    }

    /// `max_i X_i[k, k]`: the squared extent of the unit level set along state k.
    pub(super) fn support_sq(&self, k: usize) -> f64 {
        self.shapes.iter().map(|s| s[(k, k)]).fold(0.0, f64::max)
    }

    /// `max_i (X_i⁻¹)[k, k]`: V at the unit error along state k.
    pub(super) fn start(&self, k: usize) -> f64 {
        self.inverses.iter().map(|s| s[(k, k)]).fold(0.0, f64::max)
    }

    /// `max_{l, i} k_lj X_i k_lj'` (row j of every gain): the squared peak of input j on the
    /// unit level set (`u = −Σ h_l K_l e`).
    pub(super) fn gain_support_sq(&self, gains: &[Mat<f64>], j: usize) -> f64 {
        let mut out = 0.0f64;
        for k in gains {
            let row = k.as_ref().submatrix(j, 0, 1, k.ncols()).to_owned();
            for s in &self.shapes {
                out = out.max((&row * s * row.transpose())[(0, 0)]);
            }
        }
        out
    }

    /// `max_i e' X_i⁻¹ e`: V at an error (an upper bound of `e' Q(h)⁻¹ e` for every h).
    pub(super) fn value(&self, e: &[f64]) -> f64 {
        let col = Mat::from_fn(e.len(), 1, |i, _| e[i]);
        self.inverses
            .iter()
            .map(|p| (col.transpose() * p * &col)[(0, 0)])
            .fold(0.0, f64::max)
    }

    pub(super) fn describe(&self) -> String {
        if self.pdlf {
            "V = e' Q(h)^-1 e (bounded through max over the Q_i)".into()
        } else {
            "V = e' X^-1 e".into()
        }
    }
}
