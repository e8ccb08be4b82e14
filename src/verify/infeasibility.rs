//! The check of an infeasibility claim: the solver's Farkas certificate against the SDP as
//! built (docs/theory.md §13). A solver's "primal infeasible" is not a proof; a dual matrix
//! `Z ⪰ 0` with `Σ_b ⟨F_b0, Z_b⟩ < 0` is, for every point shorter than the radius it gives.
//! The arithmetic is [`crate::lmi::dual::infeasibility`]'s: independent of the solver, not of
//! the theorem code that built the LMIs.
use crate::lmi::dual::{self, MIN_RADIUS};
use crate::lmi::{LmiProblem, SdpSolution};
use serde::{Deserialize, Serialize};

/// What the solver's certificate proves about an infeasibility claim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "outcome", rename_all = "kebab-case")]
pub enum InfeasibilityCheck {
    /// No point of the design's SDP with `‖x‖₂ < radius` satisfies its LMIs (`x`: all its
    /// scalar variables).
    Certified {
        /// `−value / residual`; null for an exact certificate (no solution at all).
        radius: Option<f64>,
        /// `Σ_b ⟨F_b0, Z_b⟩` (negative).
        value: f64,
        /// `‖A* Z‖₂`.
        residual: f64,
        /// The largest shift that made a block of `Z` positive semidefinite.
        shift: f64,
    },
    /// The claim stands unproved: the reason (no certificate, a malformed one, or one that
    /// excludes only points shorter than [`MIN_RADIUS`]).
    NotCertified {
        /// Why.
        reason: String,
    },
}

impl InfeasibilityCheck {
    /// Whether the claim is proved (to [`MIN_RADIUS`] or beyond).
    pub fn certified(&self) -> bool {
        matches!(self, InfeasibilityCheck::Certified { .. })
    }

    /// One line for the user: what was proved, or why nothing was.
    pub fn summary(&self) -> String {
        match self {
            InfeasibilityCheck::Certified { radius: None, .. } => {
                "certified: the solver's Farkas certificate excludes every point".into()
            }
            InfeasibilityCheck::Certified { radius: Some(r), .. } => {
                format!("certified: no solution of the SDP with |x| < {r:.1e} (Farkas certificate checked)")
            }
            InfeasibilityCheck::NotCertified { reason } => format!("not certified: {reason}"),
        }
    }
}

/// Checks the certificate of a solve that claims infeasibility against `problem`.
pub fn check(problem: &LmiProblem, sol: &SdpSolution) -> InfeasibilityCheck {
    let not = |reason: String| InfeasibilityCheck::NotCertified { reason };
    let Some(z) = sol.dual.as_deref() else {
        return not("the solver gave no certificate".into());
    };
    let proof = match dual::infeasibility(problem, z) {
        Ok(p) => p,
        Err(e) => return not(format!("the certificate is malformed ({e})")),
    };
    let radius = proof.radius();
    if !proof.proves() {
        return not(format!(
            "the certificate excludes only points with |x| < {radius:.1e} (value {:.3e}, residual {:.3e}), below {MIN_RADIUS:.0e}",
            proof.value, proof.residual
        ));
    }
    InfeasibilityCheck::Certified {
        radius: radius.is_finite().then_some(radius),
        value: proof.value,
        residual: proof.residual,
        shift: proof.shift,
    }
}
