//! A constrained design's limits and objective as the results file records them
//! (theory.md §10), and the ellipsoid claim read back from them for the verifier.
use super::DesignResult;
use crate::certificate::EllipsoidLimits;
use serde::{Deserialize, Serialize};

/// A limit on one input's total value and the feedforward the feedback acts around.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct InputBoundInfo {
    /// The input.
    pub input: String,
    /// `[lo, hi]` of the total input.
    pub bounds: [f64; 2],
    /// The feedforward.
    pub feedforward: f64,
}

/// A premise-box face the invariant ellipsoid is kept inside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FaceInfo {
    /// The premise it comes from.
    pub premise: String,
    /// The state it bounds.
    pub state: String,
    /// `[lo, hi]` of the state; the ellipsoid uses `min(hi, −lo)` around 0.
    pub bounds: [f64; 2],
}

/// A step (initial error) required inside the ellipsoid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StepInfo {
    /// The state.
    pub state: String,
    /// The step's size.
    pub size: f64,
}

/// The decay-rate bisection of a constrained continuous design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct AlphaSearch {
    /// The largest verified decay rate found.
    pub alpha: f64,
    /// `[verified, no verified certificate]` at the end of the bisection: the larger rate
    /// failed (the solver found no certificate or it failed verification), which proves the
    /// conditions infeasible there only when `failing_end` is certified.
    pub bracket: [f64; 2],
    /// Solves the bisection took.
    pub solves: usize,
    /// The check of the failing end's infeasibility claim (null when its solve claimed
    /// none), as the design run found it: `tsfc verify` checks only that a certified one's
    /// numbers make a proof (the certificate is not stored).
    #[serde(default)]
    pub failing_end: Option<crate::verify::infeasibility::InfeasibilityCheck>,
    /// `‖x‖₂` of the SDP solution at the verified end, as the design run found it (see
    /// `DecayInfo::search_verified_norm`).
    #[serde(default)]
    pub verified_norm: Option<f64>,
}

/// The constraints and objective of a constrained Theorem 1/3/4 design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ConstraintsInfo {
    /// Input bounds on the ellipsoid `{e' X^-1 e <= 1}` (Theorem 4: on every `{e' Q_i^-1 e <= 1}`).
    pub input_bounds: Vec<InputBoundInfo>,
    /// Premise-box faces the ellipsoid lies inside (`box = true`).
    pub faces: Vec<FaceInfo>,
    /// Steps required inside the ellipsoid.
    pub steps: Vec<StepInfo>,
    /// The state whose certified step was maximized (the objective), if any.
    pub maximize_step: Option<String>,
    /// The objective's value τ: the step along `maximize_step` (or the common scale of the
    /// required steps) certified on the ellipsoid is `1/sqrt(tau)`. Null unless verified.
    pub tau: Option<f64>,
    /// The decay-rate search, when `decay_search = true`.
    pub decay_search: Option<AlphaSearch>,
}

impl ConstraintsInfo {
    /// The ellipsoid claim, by the file's own state and input names.
    pub fn limits(&self, d: &DesignResult) -> Result<EllipsoidLimits, String> {
        let state = |name: &str, what: &str| {
            d.states
                .iter()
                .position(|s| s == name)
                .ok_or_else(|| format!("constraints.{what} names '{name}', which is not a state"))
        };
        let n = d.states.len();
        let mut faces = Vec::new();
        for f in &self.faces {
            faces.push((state(&f.state, "faces")?, f.bounds[1].min(-f.bounds[0])));
        }
        let mut input_room = Vec::new();
        for b in &self.input_bounds {
            let j = d
                .inputs
                .iter()
                .position(|i| *i == b.input)
                .ok_or_else(|| format!("constraints.input_bounds names '{}', which is not an input", b.input))?;
            input_room.push((j, (b.bounds[1] - b.feedforward).min(b.feedforward - b.bounds[0])));
        }
        let mut required = Vec::new();
        for s in &self.steps {
            let k = state(&s.state, "steps")?;
            required.push((0..n).map(|i| if i == k { s.size } else { 0.0 }).collect());
        }
        Ok(EllipsoidLimits {
            faces,
            input_room,
            required,
        })
    }
}
