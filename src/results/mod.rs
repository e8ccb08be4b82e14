//! The results JSON written by `tsfc synth` (docs/results.md; JSON Schema in docs/results.schema.json).
//! Later stages (codegen, sweeps) read it back, so it derives both directions.
mod check;
mod claim;
mod constraints;
mod equilibrium;
mod objective;
mod region;
mod stated;
pub use check::check;
pub use claim::{DesignCheck, SpecMatch, claim_of, reverify, reverify_all};
pub use constraints::{AlphaSearch, ConstraintsInfo, FaceInfo, InputBoundInfo, StepInfo};
pub use equilibrium::{equilibrium_mismatches, feedforward_offset};
pub use objective::objective_mismatches;
pub use region::{add_regions, cascade_of, has_cascade, region_mismatches, region_of};
pub use stated::{
    actuator_mismatches, common_b_mismatches, compensation_mismatches, controllability_mismatches, decay_mismatches,
    redundancy_mismatches, sampling_mismatches, verification_mismatches,
};

use crate::linalg::to_rows;
use crate::lmi::SolverStatus;
use crate::model::{CornerSide, VertexModel};
use crate::spec::{Discretization, Relaxation, Theorem, TimeDomain};
use crate::verify::Verification;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// The results file format this tsfc writes and reads.
pub const SCHEMA_VERSION: u32 = 1;
/// The control law every design's gains are for (compensation adds `+ sum_i h_i Gamma_i w`).
pub const CONTROL_LAW: &str = "u = -sum_i h_i K_i x";
/// The measured-input compensation's law (theory.md §2).
pub const COMPENSATION_LAW: &str = "u_comp = sum_i h_i Gamma_i w (B_i Gamma_i = -G_i)";

/// A matrix as row-major nested arrays (the JSON form of every matrix).
pub type Rows = Vec<Vec<f64>>;

/// The JSON Schema of the results file, generated from these types (the copy shipped in
/// `docs/results.schema.json` is checked against it by the tests).
pub fn json_schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(ResultsFile)).expect("a schema is plain JSON")
}

/// The file `tsfc synth -o` writes: every selected design with its model, gains, certificate,
/// verification and solver record.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ResultsFile {
    /// [`SCHEMA_VERSION`] of the writer.
    pub schema_version: u32,
    /// The tsfc version that wrote the file.
    pub tsfc_version: String,
    /// Which spec the designs come from.
    pub spec: SpecInfo,
    /// One entry per selected design, in the spec's order.
    pub designs: Vec<DesignResult>,
}

/// The spec a results file was written from.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SpecInfo {
    /// The spec file's path as given to `tsfc synth`.
    pub file: String,
    /// The spec's `[spec] name` (or the file stem).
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
    /// The chain's name (`[actuators.NAME]`).
    pub name: String,
    /// Rotor speed signals, one per mix column.
    pub speeds: Vec<String>,
    /// The inputs the mix produces, one per mix row.
    pub inputs: Vec<String>,
    /// `U = mix · [Ω_1² .. Ω_n²]`, inputs × speeds.
    pub mix: Rows,
    /// Motor time constant (s).
    pub lag: f64,
    /// Motor gain (actual over commanded speed).
    pub gain: f64,
    /// Whether commands are divided by the gain before the motors.
    pub precompensate: bool,
    /// input → [lo, hi]
    pub limits: IndexMap<String, [f64; 2]>,
}

/// A premise and its box, as the design used them.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PremiseInfo {
    /// The premise's name.
    pub name: String,
    /// Its expression over signals and parameters.
    pub expr: String,
    /// `[lo, hi]`: the TS model is exact for premise values in this interval.
    pub bounds: [f64; 2],
    /// A box of the signals it reads, proved (interval arithmetic) to keep it in `bounds`.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub state_box: Option<IndexMap<String, [f64; 2]>>,
}

/// One rule of the TS model: its corner of the premise box, its vertex matrices and gain.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RuleResult {
    /// 1-based rule number (thesis order: first premise varies slowest, upper corner first).
    pub index: usize,
    /// premise → corner value
    pub corner: IndexMap<String, f64>,
    /// premise → "hi" | "lo"
    pub corner_side: IndexMap<String, CornerSide>,
    /// `A_i`, states × states.
    #[serde(rename = "A")]
    pub a: Rows,
    /// `B_i`, states × inputs.
    #[serde(rename = "B")]
    pub b: Rows,
    /// The constant term `c_i` of the design model (states; 0 on the actuator and integral
    /// states), absent when the model has none: `verify` checks `model.equilibrium_input`
    /// and a stated feedforward against it (theory.md §3). Absent in files written before it
    /// was stated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<Vec<f64>>,
    /// Gain for `u = −Σ h_i K_i x`; absent when no verified design exists.
    #[serde(rename = "K")]
    pub k: Option<Rows>,
    /// The continuous vertex that `A`, `B` were sampled from (Euler or ZOH): plant and
    /// actuator states, no integral states. `verify` re-derives the sampled matrices from it
    /// and the period. Null when nothing was sampled (and in files written before it was
    /// stated).
    #[serde(default)]
    pub continuous: Option<ContinuousVertex>,
}

/// A rule's continuous vertex, before sampling.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ContinuousVertex {
    /// Continuous `A_i`.
    #[serde(rename = "A")]
    pub a: Rows,
    /// Continuous `B_i`.
    #[serde(rename = "B")]
    pub b: Rows,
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
            c: v.c.clone(),
            continuous: v.continuous.as_ref().map(|(a, b)| ContinuousVertex {
                a: to_rows(a.as_ref()),
                b: to_rows(b.as_ref()),
            }),
        }
    }
}

impl ResultsFile {
    /// Whether this tsfc version wrote the file: another version may form its conditions,
    /// word its claims or state its fields otherwise.
    pub fn written_by_this_version(&self) -> bool {
        self.tsfc_version == env!("CARGO_PKG_VERSION")
    }
}

impl DesignResult {
    /// The feedforward the design's law adds to each input: the MPC design's, and a
    /// constrained design's input-bound feedforward (its bounds are around it); 0 elsewhere.
    pub fn feedforward(&self) -> Vec<f64> {
        let m = self.inputs.len();
        let mut ff = match &self.mpc {
            Some(mpc) if mpc.feedforward.len() == m => mpc.feedforward.clone(),
            _ => vec![0.0; m],
        };
        for b in self.constraints.iter().flat_map(|c| &c.input_bounds) {
            if let Some(k) = self.inputs.iter().position(|u| *u == b.input) {
                ff[k] = b.feedforward;
            }
        }
        ff
    }
}

/// How a discrete design model was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub enum DiscretizationInfo {
    /// `x(k+1) = (I + T A) x(k) + T B u(k)` per vertex (keeps the TS structure exactly).
    #[serde(rename = "euler")]
    Euler,
    /// Exact zero-order hold per vertex.
    #[serde(rename = "zoh")]
    Zoh,
    /// The subsystem's matrices were written in discrete form.
    #[serde(rename = "none (written in discrete form)")]
    Given,
}

impl DiscretizationInfo {
    /// How a subsystem's time domain was sampled (`None` in continuous time).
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

    /// The JSON string.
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
    /// `ẋ = Σ h_i (A_i x + B_i u)`.
    Continuous,
    /// `x(k+1) = Σ h_i (A_i x(k) + B_i u(k))`, with the period beside it.
    Discrete,
}

impl TimeKind {
    /// The JSON string.
    pub fn as_str(&self) -> &'static str {
        match self {
            TimeKind::Continuous => "continuous",
            TimeKind::Discrete => "discrete",
        }
    }

    /// The kind of a subsystem's time domain.
    pub fn of(t: &TimeDomain) -> Self {
        match t {
            TimeDomain::Continuous => TimeKind::Continuous,
            TimeDomain::Discrete { .. } => TimeKind::Discrete,
        }
    }
}

/// What the model stage found (theory.md §1).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ModelInfo {
    /// Number of rules (`2^p` for p premises).
    pub rules: usize,
    /// Largest relative error of the TS model against the state-dependent model at random points in the box.
    pub exactness_max_rel_error: f64,
    /// How many random points the exactness check used.
    pub exactness_points: usize,
    /// Premises the vertex matrices do not depend on (duplicate rules).
    pub redundant_premises: Vec<String>,
    /// States whose integral the design model adds (`int_<y>`, theory.md §3).
    pub integral_outputs: Vec<String>,
    /// Whether every rule has the same B (then the pair conditions are implied and dropped).
    pub common_b: bool,
    /// Rules whose vertex `(A_i, B_i)` is not controllable.
    pub uncontrollable_rules: Vec<usize>,
    /// ZOH only: the blend of ZOH vertices vs the ZOH of the blended model.
    pub zoh_blend_error: Option<f64>,
    /// The actuator inside the design model (theory.md §11): its outputs `act_<u>` follow the
    /// plant states, and the law runs the lag model on its command to estimate them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<LagInfo>,
    /// Per rule, the input that holds the plant at `x = 0` against its constant term `c`
    /// (e.g. the hover thrust); absent without a constant term. A law whose feedforward is 0
    /// where this is not can hold its reference only through integral action.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equilibrium_input: Option<Vec<Vec<f64>>>,
}

/// A first-order actuator `gain / (lag s + 1)` on every input of a subsystem.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
pub struct LagInfo {
    /// Time constant (s).
    pub lag: f64,
    /// Gain.
    pub gain: f64,
}

/// Γ_i of one rule.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct GammaRule {
    /// 1-based rule number.
    pub index: usize,
    /// Γ_i (inputs × external), `u = ... + Σ h_i Γ_i w`.
    #[serde(rename = "Gamma")]
    pub gamma: Rows,
    /// G_i (states × external) of the design model, the term Γ_i cancels: `verify` checks
    /// `B_i Γ_i = −G_i` with it (null in files written before it was stated).
    #[serde(rename = "G", default)]
    pub g: Option<Rows>,
}

/// Measured-input compensation (theory.md §2): `B_i Γ_i = −G_i` per rule.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CompensationInfo {
    /// The external signals w that G multiplies.
    pub external: Vec<String>,
    /// The compensation term as a formula.
    pub law: String,
    /// Largest relative residual of `B_i Γ_i = −G_i` over the rules.
    pub max_residual: f64,
    /// Γ_i per rule.
    pub rules: Vec<GammaRule>,
    /// B differs across rules: the blended Γ cancels G exactly only at the vertices.
    pub exact_for_blend: bool,
}

/// Theorem 4 decay (theory.md §6).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DecayInfo {
    /// `V(k+1) ≤ λ V(k)`.
    pub lambda: f64,
    /// Local poles are certified inside |z| < sqrt(lambda).
    pub radius: f64,
    /// Equivalent continuous decay rate: poles left of Re s = -alpha, alpha = -ln(lambda)/(2T).
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub alpha: f64,
    /// Bisection bracket `[no verified certificate, verified]` when decay_search = true:
    /// the smaller λ failed (no certificate, or one that failed verification), which proves
    /// the conditions infeasible there only when `search_failing_end` is certified.
    pub search_bracket: Option<[f64; 2]>,
    /// Solves the bisection took (decay_search only).
    pub search_solves: Option<usize>,
    /// The check of the failing end's infeasibility claim (decay_search only; null when its
    /// solve claimed none), as the design run found it: the Farkas certificate is not
    /// stored, so `tsfc verify` checks only that a certified one's numbers make a proof.
    #[serde(default)]
    pub search_failing_end: Option<crate::verify::infeasibility::InfeasibilityCheck>,
    /// `‖x‖₂` of the SDP solution at the bracket's verified end (decay_search only), as the
    /// design run found it: a failing end's certificate with a radius below it excludes
    /// only solutions smaller than the verified one, so it does not bound the rate.
    #[serde(default)]
    pub search_verified_norm: Option<f64>,
}

/// Theorem 5 (theory.md §7) quantities.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MpcInfo {
    /// The cost bound variable γ (null without a certificate).
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub gamma: f64,
    /// The design state x0 the cost bound is for.
    pub x0: Vec<f64>,
    /// x0' P x0 with P = gamma X^{-1} (≤ gamma): the worst-case cost bound.
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub cost_bound: f64,
    /// State weight Q.
    #[serde(rename = "Q")]
    pub q: Rows,
    /// Input weight R.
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
    /// Feedforward per input (the equilibrium input the feedback acts around).
    pub feedforward: Vec<f64>,
    /// `|x_k(k+1)| ≤ max` per bounded state (Kothare's output form).
    pub output_bounds: IndexMap<String, f64>,
}

/// What the solver did: its own report, never taken as proof.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SolverInfo {
    /// The solver's name (`clarabel`, `tsfc-ipm`).
    pub name: String,
    /// The solver's status.
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of the solve (s).
    pub solve_time_s: f64,
    /// The objective value (null when the solver gave none).
    #[serde(with = "crate::json::nan_as_null")]
    #[schemars(with = "Option<f64>")]
    pub objective: f64,
    /// Scalar variables of the SDP.
    pub variables: usize,
    /// LMIs in the SDP (normalization included).
    pub lmis: usize,
    /// Pair conditions left out because every rule has the same B (theory.md §4).
    pub pairs_dropped: usize,
    /// The smaller SDP the solver ran when rules with the same `(A_i, B_i)` shared their
    /// variables (theory.md §1, "Duplicate rules"); `variables` and `lmis` above are the SDP
    /// as built, on which the answer was carried back and checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tied: Option<TiedSdp>,
    /// How the solver factored its Newton systems.
    pub kkt: crate::lmi::Factorization,
}

/// The SDP a solver ran with twin rules' variables shared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TiedSdp {
    /// Distinct vertex models `(A_i, B_i)` among the rules.
    pub rules: usize,
    /// Scalar variables of the tied SDP.
    pub variables: usize,
    /// Its LMIs (constraints that became identical kept once).
    pub lmis: usize,
}

/// The outcome of a design, decided by the independent verification, not by the solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Verified independently.
    Feasible,
    /// The solver claimed infeasibility and its Farkas certificate checked (`infeasibility`
    /// says to which radius, theory.md §13). A claim whose certificate did not check is
    /// `inconclusive`.
    Infeasible,
    /// The solver returned a candidate that failed independent verification.
    NotVerified,
    /// The solver stopped without a verified candidate or a certificate.
    Inconclusive,
}

impl Verdict {
    /// The JSON string.
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Feasible => "feasible",
            Verdict::Infeasible => "infeasible",
            Verdict::NotVerified => "not-verified",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// One design of a results file.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DesignResult {
    /// The design's name (`[designs.NAME]`).
    pub name: String,
    /// The subsystem it is designed on.
    pub subsystem: String,
    /// The design condition.
    pub theorem: Theorem,
    /// Numeric settings of the condition (`center`, `radius`, `alpha`, `common_q` as 0/1).
    pub settings: IndexMap<String, f64>,
    /// Continuous or discrete time.
    pub time: TimeKind,
    /// The sampling period (s) in discrete time.
    pub period: Option<f64>,
    /// Design-model state names (integral states `int_<y>` last).
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// The control law the gains are for.
    pub control_law: String,
    /// The premises and their boxes.
    pub premises: Vec<PremiseInfo>,
    /// The rules with their corners, vertex matrices and (verified designs only) gains.
    pub rules: Vec<RuleResult>,
    /// What the model stage found.
    pub model: ModelInfo,
    /// Certificate matrices by name (`X` and `P = X^{-1}`; `Q1..Qr`/`Q` and `U` for
    /// Theorem 4; `X`, `P = gamma X^{-1}` for MPC); null unless verified.
    pub lyapunov: Option<IndexMap<String, Rows>>,
    /// The double-sum relaxation (Theorems 1 and 4).
    pub relaxation: Option<Relaxation>,
    /// How a discrete model was obtained.
    pub discretization: Option<DiscretizationInfo>,
    /// Measured-input compensation, when the subsystem has G.
    pub compensation: Option<CompensationInfo>,
    /// Theorem 4's decay.
    pub decay: Option<DecayInfo>,
    /// Theorem 5's quantities.
    pub mpc: Option<MpcInfo>,
    /// A constrained Theorem 1/3/4 design's limits and objective (theory.md §10).
    #[serde(default)]
    pub constraints: Option<ConstraintsInfo>,
    /// `verdict == feasible` (kept for readers of schema version 1).
    pub feasible: bool,
    /// The outcome.
    pub verdict: Verdict,
    /// The independent re-check (null when there was no candidate to check).
    pub verification: Option<Verification>,
    /// The check of the solver's certificate when it claimed infeasibility (theory.md §13);
    /// null otherwise.
    #[serde(default)]
    pub infeasibility: Option<crate::verify::infeasibility::InfeasibilityCheck>,
    /// How far the verified objective can be from the optimum of the design's SDP: the
    /// solver's dual point checked by tsfc (theory.md §13); null when it gave none or the
    /// design did not verify. Recorded by the run: `tsfc verify` checks only that it agrees
    /// with `solver.objective`.
    #[serde(default)]
    pub optimality: Option<crate::verify::optimality::OptimalityBound>,
    /// What the certificate proves on the nonlinear plant (theory.md §9); null unless verified.
    #[serde(default)]
    pub certified_region: Option<crate::region::CertifiedRegion>,
    /// The solver's own report.
    pub solver: SolverInfo,
    /// Everything the user should know about this design that is not a failure.
    pub warnings: Vec<String>,
}
