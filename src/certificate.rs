//! What a design claims and how one claim is checked: the certificate (gains and Lyapunov
//! matrices), the matrices a theorem requires definite, and the eigenvalue test of one such
//! matrix. A leaf beneath `theorems` (which produces certificates and required
//! matrices) and `verify` (which checks them), so neither depends on the other.
use crate::linalg::sym_eigenvalues;
use faer::Mat;
use serde::{Deserialize, Serialize};

/// A candidate design: gains for the PDC law `u = −Σ h_i K_i x` (theory.md §3) and the
/// certificate matrices that prove it (`X`, or `Q1..Qr` and `U`, ...), by name.
#[derive(Debug, Clone)]
pub struct Certificate {
    pub gains: Vec<Mat<f64>>,
    pub matrices: Vec<(String, Mat<f64>)>,
    pub scalars: Vec<(String, f64)>,
}

impl Certificate {
    pub fn matrix(&self, name: &str) -> &Mat<f64> {
        &self
            .matrices
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("certificate has no '{name}'"))
            .1
    }
    pub fn scalar(&self, name: &str) -> f64 {
        self.scalars
            .iter()
            .find(|(n, _)| n == name)
            .map(|s| s.1)
            .unwrap_or_else(|| panic!("certificate has no '{name}'"))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Definiteness {
    PositiveDefinite,
    NegativeDefinite,
    /// Non-strict `⪰ 0` (the MPC conditions): passes within a round-off tolerance.
    PositiveSemidefinite,
}

/// A matrix the theorem requires to be definite, rebuilt from numbers.
#[derive(Debug, Clone)]
pub struct RequiredLmi {
    pub label: String,
    pub matrix: Mat<f64>,
    pub kind: Definiteness,
    /// Size of the terms summed into `matrix` (sum of their Frobenius norms): round-off in
    /// forming it is relative to this, not to the (possibly cancelled) result.
    pub scale: f64,
}

/// A scalar bound a design must respect (e.g. the peak input over the invariant ellipsoid).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BoundCheck {
    pub label: String,
    pub peak: f64,
    pub bound: f64,
    pub passed: bool,
}

/// A strict condition passes when its margin (−λ_max for "< 0", λ_min for "> 0") exceeds
/// `RELATIVE_TOLERANCE · scale`, where `scale` is the size of the terms that formed it. Forming
/// the matrix and computing its eigenvalues err by about `n · 1e-16 · scale`, so this leaves
/// a safety factor of 10^5 or more for the sizes tsfc handles.
pub const RELATIVE_TOLERANCE: f64 = 1e-9;
/// A non-strict condition (`⪰ 0`, the MPC blocks, active at the optimum) passes when its
/// smallest eigenvalue is at least `−PSD_TOLERANCE · scale` (the solver's relative accuracy).
pub const PSD_TOLERANCE: f64 = 1e-7;

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LmiCheck {
    pub label: String,
    pub kind: Definiteness,
    /// λ_max for "< 0", λ_min for "> 0" and "⪰ 0".
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub extreme_eigenvalue: f64,
    /// Distance from the boundary, positive when strictly satisfied.
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub margin: f64,
    pub scale: f64,
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub relative_margin: f64,
    pub passed: bool,
}

/// Checks one rebuilt matrix (eigenvalues by faer).
pub fn check(req: &RequiredLmi) -> LmiCheck {
    let ev = sym_eigenvalues(req.matrix.as_ref()).unwrap_or_default();
    let all_finite = !ev.is_empty() && ev.iter().all(|e| e.is_finite());
    let (extreme, margin) = match req.kind {
        Definiteness::NegativeDefinite => {
            let e = ev.last().copied().unwrap_or(f64::NAN);
            (e, -e)
        }
        Definiteness::PositiveDefinite | Definiteness::PositiveSemidefinite => {
            let e = ev.first().copied().unwrap_or(f64::NAN);
            (e, e)
        }
    };
    let scale = req.scale.max(f64::MIN_POSITIVE);
    let relative_margin = margin / scale;
    let passed = all_finite
        && match req.kind {
            Definiteness::PositiveSemidefinite => relative_margin >= -PSD_TOLERANCE,
            _ => relative_margin > RELATIVE_TOLERANCE,
        };
    LmiCheck {
        label: req.label.clone(),
        kind: req.kind,
        extreme_eigenvalue: extreme,
        margin,
        scale: req.scale,
        relative_margin,
        passed,
    }
}
