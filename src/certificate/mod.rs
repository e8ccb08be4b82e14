//! What a design claims and how one claim is checked: the certificate (gains and Lyapunov
//! matrices), the matrices a theorem requires definite, and the eigenvalue test of one such
//! matrix. A leaf beneath `theorems` (which produces certificates and required
//! matrices) and `verify` (which checks them), so neither depends on the other.
mod claim;
use crate::linalg::{sym_eigenvalues, symmetrize};
pub use claim::{Claim, Claimed, EllipsoidLimits, MpcClaim};
use faer::Mat;
use serde::{Deserialize, Serialize};

/// A candidate design: gains for the PDC law `u = −Σ h_i K_i x` (theory.md §3) and the
/// Lyapunov certificate that proves it.
#[derive(Debug, Clone)]
pub struct Certificate {
    /// `K_i` per rule, inputs × states.
    pub gains: Vec<Mat<f64>>,
    /// The Lyapunov matrices and scalars, by theorem.
    pub lyapunov: Lyapunov,
}

/// The Lyapunov part of a certificate, one variant per kind of condition.
#[derive(Debug, Clone)]
pub enum Lyapunov {
    /// `V = x' X⁻¹ x` (Theorems 1 and 3, theory.md §4–§5).
    Quadratic {
        /// `X ≻ 0`.
        x: Mat<f64>,
    },
    /// Theorem 4 (theory.md §6): one `Q_i` per rule (a single one with `common_q`), the slack
    /// `U` and the decay `λ`.
    Pdlf {
        /// `Q_1..Q_r`, or the common `Q`.
        q: Vec<Mat<f64>>,
        /// The slack matrix `U` (not symmetric).
        u: Mat<f64>,
        /// `V(k+1) ≤ λ V(k)`.
        lambda: f64,
    },
    /// Theorem 5 (theory.md §7): `X`, `P = γ X⁻¹`, `γ` and the cost bound `x0' P x0`.
    Mpc {
        /// `X ≻ 0`.
        x: Mat<f64>,
        /// `P = γ X⁻¹`.
        p: Mat<f64>,
        /// The cost bound variable γ.
        gamma: f64,
        /// `x0' P x0 ≤ γ`.
        cost_bound: f64,
    },
}

impl Certificate {
    /// `X` of a quadratic or MPC certificate.
    pub fn x(&self) -> Option<&Mat<f64>> {
        match &self.lyapunov {
            Lyapunov::Quadratic { x } | Lyapunov::Mpc { x, .. } => Some(x),
            Lyapunov::Pdlf { .. } => None,
        }
    }

    /// The matrices under the names the results file uses: `X`; `Q1..Qr` (or `Q`) and `U`;
    /// `X` and `P`.
    pub fn named_matrices(&self) -> Vec<(String, &Mat<f64>)> {
        match &self.lyapunov {
            Lyapunov::Quadratic { x } => vec![("X".into(), x)],
            Lyapunov::Pdlf { q, u, .. } => {
                let mut out: Vec<(String, &Mat<f64>)> = if q.len() == 1 {
                    vec![("Q".into(), &q[0])]
                } else {
                    q.iter().enumerate().map(|(i, m)| (format!("Q{}", i + 1), m)).collect()
                };
                out.push(("U".into(), u));
                out
            }
            Lyapunov::Mpc { x, p, .. } => vec![("X".into(), x), ("P".into(), p)],
        }
    }
}

/// Which definiteness a required matrix must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Definiteness {
    /// Strictly `≻ 0`.
    PositiveDefinite,
    /// Strictly `≺ 0`.
    NegativeDefinite,
    /// Non-strict `⪰ 0` (the MPC conditions): passes within a round-off tolerance.
    PositiveSemidefinite,
}

/// A matrix the theorem requires to be definite, rebuilt from numbers.
#[derive(Debug, Clone)]
pub struct RequiredLmi {
    /// What the matrix is (names the condition in every message).
    pub label: String,
    /// The matrix rebuilt from the model and the certificate.
    pub matrix: Mat<f64>,
    /// The definiteness it must have.
    pub kind: Definiteness,
    /// Size of the terms summed into `matrix` (sum of their Frobenius norms): round-off in
    /// forming it is relative to this, not to the (possibly cancelled) result.
    pub scale: f64,
}

impl RequiredLmi {
    /// A condition that cannot be formed because the certificate is of another kind than
    /// the theorem's: a non-finite matrix, which the check always rejects.
    pub fn unusable(theorem: &str, cert: &Certificate) -> Self {
        let kind = match cert.lyapunov {
            Lyapunov::Quadratic { .. } => "a quadratic",
            Lyapunov::Pdlf { .. } => "a PDLF",
            Lyapunov::Mpc { .. } => "an MPC",
        };
        RequiredLmi {
            label: format!("{theorem} needs its own certificate, got {kind} one"),
            matrix: Mat::from_fn(1, 1, |_, _| f64::NAN),
            kind: Definiteness::PositiveDefinite,
            scale: 1.0,
        }
    }
}

/// A scalar bound a design must respect (e.g. the peak input over the invariant ellipsoid).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BoundCheck {
    /// What is bounded (names the input or output).
    pub label: String,
    /// The largest value over the certified set.
    pub peak: f64,
    /// The bound it must respect.
    pub bound: f64,
    /// `peak ≤ bound`.
    pub passed: bool,
}

/// A strict condition passes when its margin (−λ_max for "< 0", λ_min for "> 0") exceeds
/// `RELATIVE_TOLERANCE · scale`, where `scale` bounds the entries of the terms that formed it
/// (the verifier uses `‖(|A| + |B||K|)|X|‖`, which includes the cancellation inside `K X`).
/// Forming the matrix errs by at most `(k + 2) u · scale` for inner dimension k and unit
/// round-off `u = 1.1e-16` (Higham, ch. 3), and the symmetric eigensolver by `O(n u)` of the
/// result; for the sizes tsfc handles (k, n ≤ 50) that is below `1e-13 · scale`, so this
/// leaves a safety factor of 100 or more.
pub const RELATIVE_TOLERANCE: f64 = 1e-11;
/// A non-strict condition (`⪰ 0`, the MPC blocks, active at the optimum) passes when its
/// smallest eigenvalue is at least `−PSD_TOLERANCE · scale` (the solver's relative accuracy).
pub const PSD_TOLERANCE: f64 = 1e-7;

/// The check of one required matrix.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LmiCheck {
    /// The condition's label.
    pub label: String,
    /// The definiteness required.
    pub kind: Definiteness,
    /// λ_max for "< 0", λ_min for "> 0" and "⪰ 0".
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub extreme_eigenvalue: f64,
    /// Distance from the boundary, positive when strictly satisfied.
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub margin: f64,
    /// Size of the terms that formed the matrix; the tolerance is relative to it.
    pub scale: f64,
    /// `margin / scale`.
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub relative_margin: f64,
    /// Whether the condition holds with the tolerance.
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
    let least = least_relative_margin(req.kind);
    let passed = all_finite
        && match req.kind {
            Definiteness::PositiveSemidefinite => relative_margin >= least,
            _ => relative_margin > least,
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

/// Whether a required matrix passes [`check`]'s test, decided by one Cholesky factorization
/// of the matrix shifted by the tolerance instead of by its eigenvalues: `λmin ≥ −t` exactly
/// when `M + t I ⪰ 0` (and `λmax < −t` when `−M − t I ≻ 0`). Why: the online verifier checks a
/// dozen blocks at every sample and needs only the verdict; at 21×21 faer's eigenvalues take
/// about 40 µs, a Cholesky factorization about 1 µs. The factorization is backward stable (the
/// computed factor is exact for `M + E` with `|E| ≤ (n + 1) u |L||L'|`, Higham Thm 10.3), an
/// error of the eigensolver's order and far below the tolerances.
pub fn passes(req: &RequiredLmi) -> bool {
    let m = &req.matrix;
    let n = m.nrows();
    if n == 0 || m.ncols() != n || !(0..n).all(|j| (0..n).all(|i| m[(i, j)].is_finite())) {
        return false;
    }
    // the margin is λmin (λmax negated for "< 0"); it must exceed least · scale
    let sign = if req.kind == Definiteness::NegativeDefinite {
        -1.0
    } else {
        1.0
    };
    let mut shifted = symmetrize(m.as_ref()) * faer::Scale(sign);
    let shift = least_relative_margin(req.kind) * req.scale.max(f64::MIN_POSITIVE);
    for i in 0..n {
        shifted[(i, i)] -= shift;
    }
    shifted.llt(faer::Side::Lower).is_ok()
}

/// The relative margin a condition must reach ([`check`] and [`passes`] share it): at least
/// `−PSD_TOLERANCE` for "⪰ 0", above `RELATIVE_TOLERANCE` for the strict kinds.
fn least_relative_margin(kind: Definiteness) -> f64 {
    match kind {
        Definiteness::PositiveSemidefinite => -PSD_TOLERANCE,
        Definiteness::PositiveDefinite | Definiteness::NegativeDefinite => RELATIVE_TOLERANCE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quadratic() -> Certificate {
        Certificate {
            gains: vec![Mat::identity(1, 2)],
            lyapunov: Lyapunov::Quadratic { x: Mat::identity(2, 2) },
        }
    }

    #[test]
    fn named_matrices_use_the_results_file_names() {
        let pdlf = |n: usize| Certificate {
            gains: vec![],
            lyapunov: Lyapunov::Pdlf {
                q: vec![Mat::identity(2, 2); n],
                u: Mat::identity(2, 2),
                lambda: 0.9,
            },
        };
        let names = |c: &Certificate| c.named_matrices().into_iter().map(|(n, _)| n).collect::<Vec<_>>();
        assert_eq!(names(&quadratic()), ["X"]);
        assert_eq!(names(&pdlf(1)), ["Q", "U"]);
        assert_eq!(names(&pdlf(3)), ["Q1", "Q2", "Q3", "U"]);
        assert!(pdlf(2).x().is_none());
        assert_eq!(quadratic().x().map(|x| x.nrows()), Some(2));
    }

    /// The Cholesky verdict agrees with the eigenvalue check on either side of each
    /// tolerance, for every kind, and rejects non-finite and empty matrices.
    #[test]
    fn the_cholesky_verdict_agrees_with_the_eigenvalues() {
        let n = 7;
        // an orthogonal Q from the eigenvectors of a fixed symmetric matrix
        let g = Mat::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 9.0 } else { 0.0 }
        });
        let q = symmetrize(g.as_ref())
            .self_adjoint_eigen(faer::Side::Lower)
            .unwrap()
            .U()
            .to_owned();
        let scale = 40.0;
        let with_extreme = |lmin: f64, negate: bool| {
            let d = Mat::from_fn(n, n, |i, j| if i == j { lmin + 3.0 * i as f64 } else { 0.0 });
            let m = &q * &d * q.transpose();
            if negate { -m } else { m }
        };
        for (kind, threshold, negate) in [
            (Definiteness::PositiveSemidefinite, -PSD_TOLERANCE * scale, false),
            (Definiteness::PositiveDefinite, RELATIVE_TOLERANCE * scale, false),
            (Definiteness::NegativeDefinite, RELATIVE_TOLERANCE * scale, true),
        ] {
            for delta in [-0.5, -0.1, 0.1, 0.5, 1e6] {
                let lmin = threshold + delta * threshold.abs();
                let req = RequiredLmi {
                    label: "m".into(),
                    matrix: with_extreme(lmin, negate),
                    kind,
                    scale,
                };
                assert_eq!(passes(&req), check(&req).passed, "{kind:?} with extreme {lmin:e}");
            }
        }
        for matrix in [
            Mat::from_fn(2, 2, |_, _| f64::NAN),
            Mat::zeros(0, 0),
            Mat::identity(2, 3),
        ] {
            let req = RequiredLmi {
                label: "m".into(),
                matrix,
                kind: Definiteness::PositiveSemidefinite,
                scale: 1.0,
            };
            assert!(!passes(&req));
        }
    }

    #[test]
    fn a_certificate_of_the_wrong_kind_is_rejected_not_a_panic() {
        let req = RequiredLmi::unusable("Theorem 4", &quadratic());
        let c = check(&req);
        assert!(!c.passed);
        assert!(c.label.contains("quadratic"), "{}", c.label);
    }
}
