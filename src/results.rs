//! The results JSON written by `tsfc synth` (docs/results.md; JSON Schema in docs/results.schema.json).
//! Later stages (codegen, sweeps) read it back, so it derives both directions.
use crate::linalg::to_rows;
use crate::lmi::SolverStatus;
use crate::model::{CornerSide, VertexModel};
use crate::spec::{Discretization, Relaxation, Theorem, TimeDomain};
use crate::verify::Verification;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

pub const SCHEMA_VERSION: u32 = 1;
pub const CONTROL_LAW: &str = "u = -sum_i h_i K_i x";

pub type Rows = Vec<Vec<f64>>;

/// The JSON Schema of the results file, generated from these types (the copy shipped in
/// `docs/results.schema.json` is checked against it by the tests).
pub fn json_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(ResultsFile)).expect("a schema is plain JSON")
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ResultsFile {
    pub schema_version: u32,
    pub tsfc_version: String,
    pub spec: SpecInfo,
    pub designs: Vec<DesignResult>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SpecInfo {
    pub file: String,
    pub name: String,
    /// Resolved parameter values (premise expressions may use them; codegen needs them).
    #[serde(default)]
    pub parameters: IndexMap<String, f64>,
    /// Rotor chains of the spec (`[actuators.*]`), for the generated rotor allocation.
    #[serde(default)]
    pub actuators: Vec<ActuatorInfo>,
}

/// A rotor chain: `U = mix · [Ω_1² .. Ω_n²]` over `inputs`, commanded-input limits.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ActuatorInfo {
    pub name: String,
    pub speeds: Vec<String>,
    pub inputs: Vec<String>,
    pub mix: Rows,
    pub lag: f64,
    pub gain: f64,
    pub precompensate: bool,
    /// input → [lo, hi]
    pub limits: IndexMap<String, [f64; 2]>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PremiseInfo {
    pub name: String,
    pub expr: String,
    pub bounds: [f64; 2],
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RuleResult {
    pub index: usize,
    /// premise → corner value
    pub corner: IndexMap<String, f64>,
    /// premise → "hi" | "lo"
    pub corner_side: IndexMap<String, CornerSide>,
    #[serde(rename = "A")]
    pub a: Rows,
    #[serde(rename = "B")]
    pub b: Rows,
    /// Gain for `u = −Σ h_i K_i x`; absent when no verified design exists.
    #[serde(rename = "K")]
    pub k: Option<Rows>,
}

impl RuleResult {
    /// One rule of a TS model, with its gain when a verified design exists.
    pub fn from_vertex(v: &VertexModel, k: Option<Rows>) -> Self {
        RuleResult {
            index: v.index,
            corner: v.corner.iter().map(|c| (c.premise.clone(), c.value)).collect(),
            corner_side: v.corner.iter().map(|c| (c.premise.clone(), c.side)).collect(),
            a: to_rows(v.a.as_ref()),
            b: to_rows(v.b.as_ref()),
            k,
        }
    }
}

/// How a discrete design model was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub enum DiscretizationInfo {
    #[serde(rename = "euler")]
    Euler,
    #[serde(rename = "zoh")]
    Zoh,
    /// The subsystem's matrices were written in discrete form.
    #[serde(rename = "none (written in discrete form)")]
    Given,
}

impl DiscretizationInfo {
    pub fn of(t: &TimeDomain) -> Option<Self> {
        match t {
            TimeDomain::Discrete {
                method: Some(Discretization::Euler),
                ..
            } => Some(Self::Euler),
            TimeDomain::Discrete {
                method: Some(Discretization::Zoh),
                ..
            } => Some(Self::Zoh),
            TimeDomain::Discrete { method: None, .. } => Some(Self::Given),
            TimeDomain::Continuous => None,
        }
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Euler => "euler",
            Self::Zoh => "zoh",
            Self::Given => "none (written in discrete form)",
        }
    }
}

/// Continuous or discrete time (the discrete period is stored beside it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum TimeKind {
    Continuous,
    Discrete,
}

impl TimeKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            TimeKind::Continuous => "continuous",
            TimeKind::Discrete => "discrete",
        }
    }

    pub fn of(t: &TimeDomain) -> Self {
        match t {
            TimeDomain::Continuous => TimeKind::Continuous,
            TimeDomain::Discrete { .. } => TimeKind::Discrete,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ModelInfo {
    pub rules: usize,
    pub exactness_max_rel_error: f64,
    pub exactness_points: usize,
    pub redundant_premises: Vec<String>,
    pub integral_outputs: Vec<String>,
    pub common_b: bool,
    pub uncontrollable_rules: Vec<usize>,
    /// ZOH only: the blend of ZOH vertices vs the ZOH of the blended model.
    pub zoh_blend_error: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct GammaRule {
    pub index: usize,
    /// Γ_i (inputs × external), `u = ... + Σ h_i Γ_i w`.
    #[serde(rename = "Gamma")]
    pub gamma: Rows,
}

/// Measured-input compensation (theory.md §2): `B_i Γ_i = −G_i` per rule.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CompensationInfo {
    pub external: Vec<String>,
    pub law: String,
    pub max_residual: f64,
    pub rules: Vec<GammaRule>,
    /// B differs across rules: the blended Γ cancels G exactly only at the vertices.
    pub exact_for_blend: bool,
}

/// Theorem 4 decay (theory.md §6).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DecayInfo {
    pub lambda: f64,
    /// Local poles are certified inside |z| < sqrt(lambda).
    pub radius: f64,
    /// Equivalent continuous decay rate: poles left of Re s = -alpha, alpha = -ln(lambda)/(2T).
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub alpha: f64,
    /// Bisection bracket [infeasible, feasible] when decay_search = true.
    pub search_bracket: Option<[f64; 2]>,
    pub search_solves: Option<usize>,
}

/// Theorem 5 (theory.md §7) quantities.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MpcInfo {
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub gamma: f64,
    pub x0: Vec<f64>,
    /// x0' P x0 with P = gamma X^{-1} (≤ gamma): the worst-case cost bound.
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub cost_bound: f64,
    #[serde(rename = "Q")]
    pub q: Rows,
    #[serde(rename = "R")]
    pub r: Rows,
    /// `Y_j = -K_j X` per rule.
    #[serde(rename = "Y")]
    pub y: Vec<Rows>,
    /// Symmetric bound imposed on the feedback part of each input (null: unbounded).
    pub input_bound_imposed: Option<Vec<f64>>,
    /// The spec's bounds `[lo, hi]` on the total input (feedforward + feedback), if any.
    #[serde(default)]
    pub input_bounds: Option<Vec<[f64; 2]>>,
    pub feedforward: Vec<f64>,
    pub output_bounds: IndexMap<String, f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SolverInfo {
    pub name: String,
    pub status: SolverStatus,
    pub iterations: u32,
    pub solve_time_s: f64,
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub objective: f64,
    pub variables: usize,
    pub lmis: usize,
    pub pairs_dropped: usize,
    pub kkt: crate::lmi::Factorization,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Verified independently.
    Feasible,
    /// The solver returned an infeasibility certificate (not a proof near poor conditioning).
    Infeasible,
    /// The solver returned a candidate that failed independent verification.
    NotVerified,
    /// The solver stopped without a verified candidate or a certificate.
    Inconclusive,
}

impl Verdict {
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Feasible => "feasible",
            Verdict::Infeasible => "infeasible",
            Verdict::NotVerified => "not-verified",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DesignResult {
    pub name: String,
    pub subsystem: String,
    pub theorem: Theorem,
    pub settings: IndexMap<String, f64>,
    pub time: TimeKind,
    pub period: Option<f64>,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub control_law: String,
    pub premises: Vec<PremiseInfo>,
    pub rules: Vec<RuleResult>,
    pub model: ModelInfo,
    /// Certificate matrices by name (`X` and `P = X^{-1}`; `Q1..Qr`/`Q` and `U` for
    /// Theorem 4; `X`, `P = gamma X^{-1}` for MPC); null unless verified.
    pub lyapunov: Option<IndexMap<String, Rows>>,
    pub relaxation: Option<Relaxation>,
    pub discretization: Option<DiscretizationInfo>,
    pub compensation: Option<CompensationInfo>,
    pub decay: Option<DecayInfo>,
    pub mpc: Option<MpcInfo>,
    pub feasible: bool,
    pub verdict: Verdict,
    pub verification: Option<Verification>,
    pub solver: SolverInfo,
    pub warnings: Vec<String>,
}
