//! What a verified certificate proves on the nonlinear plant (theory.md §9): the largest
//! Lyapunov level set inside the set where the TS model is exact (and, where the design knows
//! them, where the inputs stay inside their limits), and from it the certified reference step
//! per output. Premises linear in one state give their level in closed form; premises that
//! are nonlinear functions of states are enclosed by interval arithmetic over the bounding box
//! of the level set (bisection on the level); premises on signals that are not states of the
//! design are stated assumptions.
mod metric;

use crate::certificate::Claim;
use crate::expr::interval::Interval;
use crate::expr::tree::Node;
use metric::Metric;
use serde::{Deserialize, Serialize};

/// A premise as the region needs it: its expression (parameters folded in) and box.
#[derive(Debug, Clone)]
pub struct PremiseInput {
    /// The premise's name.
    pub name: String,
    /// Its expression tree over signals.
    pub node: Node,
    /// Its expression as written.
    pub text: String,
    /// `[lo, hi]`.
    pub lo: f64,
    /// `[lo, hi]`.
    pub hi: f64,
    /// A declared box of the signals it reads, already proved to keep it in `[lo, hi]`.
    pub state_box: Option<Vec<(String, f64, f64)>>,
}

/// A limit on an input the design knows, with the feedforward the feedback acts around.
#[derive(Debug, Clone)]
pub struct InputLimit {
    /// Index into the design's inputs.
    pub input: usize,
    /// Lower limit of the total input.
    pub lo: f64,
    /// Upper limit of the total input.
    pub hi: f64,
    /// The feedforward (equilibrium input).
    pub feedforward: f64,
    /// Where the limit comes from (for messages).
    pub source: String,
}

/// Everything the certified region is computed from.
#[derive(Debug, Clone)]
pub struct RegionInput<'a> {
    /// The verified claim.
    pub claim: &'a Claim,
    /// Design-model states (integral states last).
    pub states: &'a [String],
    /// How many of the states are integral states.
    pub integral_states: usize,
    /// Input names.
    pub inputs: &'a [String],
    /// The premises.
    pub premises: Vec<PremiseInput>,
    /// Premises the vertex matrices do not depend on (they do not limit the level).
    pub redundant: Vec<String>,
    /// Input limits the design knows.
    pub limits: Vec<InputLimit>,
    /// Assumptions stated by the caller (limits it could not include, ...).
    pub assumptions: Vec<String>,
}

/// One constraint on the level and the level it allows.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LevelConstraint {
    /// What is constrained ("premise dtheta in [-0.5, 0.5]", "input U1 in [0, 10]").
    pub constraint: String,
    /// The largest level it allows (null: it does not limit the level).
    pub level: Option<f64>,
    /// How it was computed.
    pub method: LevelMethod,
}

/// How a constraint's level was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum LevelMethod {
    /// A premise equal to one state: `rho = d^2 / max_i X_i[k,k]`.
    LinearPremise,
    /// A premise that is a nonlinear function of states: interval enclosure over the level
    /// set's bounding box, bisection on the level.
    IntervalEnclosure,
    /// Input saturation: `rho = d^2 / max_i k_ij' X k_ij` (theory.md §9).
    InputLimit,
    /// A redundant premise (the vertex matrices do not depend on it): the TS model is exact
    /// whatever its value, so it does not limit the level.
    Redundant,
}

/// The certified reference step on one state (a step whose reference is an equilibrium).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CertifiedStep {
    /// The state stepped.
    pub state: String,
    /// The largest |s| certified in both directions (null: unbounded).
    pub max_step: Option<f64>,
    /// The largest positive step.
    pub positive: Option<f64>,
    /// The largest negative step (as a magnitude).
    pub negative: Option<f64>,
}

/// The largest feedback input on the certified set.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PeakInput {
    /// The input.
    pub input: String,
    /// `max |u_fb|` over the certified set (null when the set is unbounded).
    pub peak: Option<f64>,
}

/// The certified region of a verified design (theory.md §9).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CertifiedRegion {
    /// The Lyapunov function whose sublevel set is certified.
    pub lyapunov: String,
    /// The certified level ρ (null: no constraint limits it — only assumptions apply).
    pub level: Option<f64>,
    /// The constraint that sets the level.
    pub binding: Option<String>,
    /// Every constraint with its level.
    pub constraints: Vec<LevelConstraint>,
    /// What the certificate assumes about signals it cannot bound.
    pub assumptions: Vec<String>,
    /// The certified reference step per state whose step is an equilibrium.
    pub steps: Vec<CertifiedStep>,
    /// The largest feedback input on the set, per input.
    pub peak_inputs: Vec<PeakInput>,
    /// The largest `|e_k|` per state on the set (null when unbounded).
    pub extents: Vec<StateExtent>,
    /// The largest initial error along each state axis (the other errors 0) inside the set:
    /// `sqrt(level / P_kk)` (e.g. the largest certified release angle from rest).
    #[serde(default)]
    pub initial_errors: Vec<StateExtent>,
    /// For premises on states of other designs in the same results file: whether those
    /// designs' certified sets keep the premise inside its box (theory.md §9, cascades).
    #[serde(default)]
    pub cascade: Vec<CascadeCheck>,
    /// What is proved, in words.
    pub scope: String,
}

/// The extent of the certified set along one state.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StateExtent {
    /// The state.
    pub state: String,
    /// `max |e_k|` over the set.
    pub max_abs: Option<f64>,
}

impl CertifiedRegion {
    /// One line: the certified steps, the level and what binds it.
    pub fn summary(&self) -> String {
        let steps: Vec<String> = self
            .steps
            .iter()
            .map(|s| match s.max_step {
                Some(v) => format!("{} up to {v:.4}", s.state),
                None => format!("{} of any size", s.state),
            })
            .collect();
        let steps = if steps.is_empty() {
            let starts: Vec<String> = self
                .initial_errors
                .iter()
                .filter_map(|e| e.max_abs.map(|v| format!("{} {v:.4}", e.state)))
                .collect();
            if starts.is_empty() && self.level.is_none() {
                // nothing bounds the set (a vertex-only model): the level's words say why
                "every initial error".to_string()
            } else if starts.is_empty() {
                "no state whose step is an equilibrium".to_string()
            } else {
                format!(
                    "initial errors along one state (the others 0) up to {}",
                    starts.join(", ")
                )
            }
        } else {
            format!("steps of {}", steps.join(", "))
        };
        let level = match (&self.level, &self.binding) {
            (Some(l), Some(b)) => format!("level {l:.4e} set by {b}"),
            _ => "level unbounded by the premises and limits".into(),
        };
        format!("certified for {steps} ({}, {level})", self.lyapunov)
    }

    /// The assumptions and cascade checks, one line each.
    pub fn conditions(&self) -> Vec<String> {
        let mut out: Vec<String> = self.assumptions.iter().map(|a| format!("assumes: {a}")).collect();
        let kept: Vec<&str> = self
            .cascade
            .iter()
            .filter(|c| c.keeps_inside)
            .map(|c| c.design.as_str())
            .collect();
        let not: Vec<&str> = self
            .cascade
            .iter()
            .filter(|c| !c.keeps_inside)
            .map(|c| c.design.as_str())
            .collect();
        if !self.cascade.is_empty() {
            out.push(format!(
                "cascade: the certified sets of [{}] keep the premise in its box; those of [{}] do not",
                kept.join(", "),
                not.join(", ")
            ));
        }
        out
    }
}

/// The certified set `{e : V(e) ≤ level}` as a membership test (simulations check their
/// initial states and reference steps against it).
pub struct CertifiedSet {
    metric: Metric,
    /// The certified level (`None`: unbounded).
    pub level: Option<f64>,
}

impl CertifiedSet {
    /// The set of a verified claim at its region's level.
    pub fn new(claim: &Claim, region: &CertifiedRegion) -> Result<Self, String> {
        Ok(CertifiedSet {
            metric: Metric::of(claim)?,
            level: region.level,
        })
    }

    /// V at an error `e = [x − x_ref; ξ]` (PDLF: the bound `max_i e' Q_i⁻¹ e`).
    pub fn value(&self, e: &[f64]) -> f64 {
        self.metric.value(e)
    }

    /// Whether `e` lies in the certified set.
    pub fn contains(&self, e: &[f64]) -> bool {
        let v = self.value(e);
        v.is_finite() && self.level.is_none_or(|l| v <= l)
    }
}

/// Whether another design's certified set keeps a premise of this one in its box.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CascadeCheck {
    /// This design's premise.
    pub premise: String,
    /// The design whose states the premise reads.
    pub design: String,
    /// An enclosure of the premise over that design's certified set (null: unbounded there).
    pub range: Option<[f64; 2]>,
    /// Whether the enclosure lies inside the premise's box.
    pub keeps_inside: bool,
}

/// Checks a premise over another design's certified set: the premise enclosed over the box
/// of that set's extents along the states it reads (around the reference 0).
pub fn cascade_check(premise: &PremiseInput, design: &str, other: &CertifiedRegion) -> Option<CascadeCheck> {
    let mut vars = Vec::new();
    premise.node.vars(&mut vars);
    let ext: Vec<Option<f64>> = vars
        .iter()
        .map(|v| other.extents.iter().find(|e| &e.state == v).map(|e| e.max_abs))
        .collect::<Option<Vec<_>>>()?;
    let range = if ext.iter().all(Option::is_some) {
        premise
            .node
            .enclose(&|name| {
                let i = vars.iter().position(|v| v == name)?;
                let e = ext[i]?;
                Some(Interval::new(-e, e))
            })
            .ok()
            .map(|r| [r.lo, r.hi])
    } else {
        None
    };
    Some(CascadeCheck {
        premise: premise.name.clone(),
        design: design.to_string(),
        range,
        keeps_inside: range.is_some_and(|[lo, hi]| lo >= premise.lo && hi <= premise.hi),
    })
}

/// A premise's contribution: a level at a reference point, or an assumption.
enum Premise<'a> {
    /// `z = x_k`.
    State(&'a PremiseInput, usize),
    /// `z = f(x)` over design states only.
    Function(&'a PremiseInput, Vec<(String, usize)>),
    /// A declared, proved box over design states: its faces act as linear premises.
    Box(&'a PremiseInput, Vec<(usize, f64, f64)>),
}

fn classify<'a>(p: &'a PremiseInput, states: &[String]) -> Result<Premise<'a>, String> {
    if let Some(b) = &p.state_box {
        let faces: Option<Vec<(usize, f64, f64)>> = b
            .iter()
            .map(|(v, lo, hi)| states.iter().position(|s| s == v).map(|k| (k, *lo, *hi)))
            .collect();
        return match faces {
            Some(f) => Ok(Premise::Box(p, f)),
            None => {
                let text: Vec<String> = b.iter().map(|(v, lo, hi)| format!("{v} in [{lo}, {hi}]")).collect();
                Err(format!(
                    "holds while {} (the declared box, proved to keep premise {} in [{}, {}])",
                    text.join(", "),
                    p.name,
                    p.lo,
                    p.hi
                ))
            }
        };
    }
    let mut vars = Vec::new();
    p.node.vars(&mut vars);
    let idx: Vec<Option<usize>> = vars.iter().map(|v| states.iter().position(|s| s == v)).collect();
    if let (Node::Var(_), [Some(k)]) = (&p.node, idx.as_slice()) {
        return Ok(Premise::State(p, *k));
    }
    if !vars.is_empty() && idx.iter().all(Option::is_some) {
        return Ok(Premise::Function(
            p,
            vars.into_iter().zip(idx.into_iter().flatten()).collect(),
        ));
    }
    let outside: Vec<&str> = vars
        .iter()
        .zip(&idx)
        .filter(|(_, i)| i.is_none())
        .map(|(v, _)| v.as_str())
        .collect();
    Err(format!(
        "holds while premise {} = {} stays in [{}, {}] ({} of this design)",
        p.name,
        p.text,
        p.lo,
        p.hi,
        if outside.len() == 1 {
            format!("{} is not a state", outside[0])
        } else {
            format!("{} are not states", outside.join(", "))
        }
    ))
}

impl Premise<'_> {
    fn label(&self) -> String {
        let p = match self {
            Premise::State(p, _) | Premise::Function(p, _) => p,
            Premise::Box(p, b) => {
                let faces: Vec<String> = b.iter().map(|(_, lo, hi)| format!("[{lo}, {hi}]")).collect();
                return format!("premise {}: its declared box {}", p.name, faces.join(" x "));
            }
        };
        if p.text == p.name {
            format!("premise {} in [{}, {}]", p.name, p.lo, p.hi)
        } else {
            format!("premise {} = {} in [{}, {}]", p.name, p.text, p.lo, p.hi)
        }
    }

    /// The largest level whose set, around `x_ref`, keeps this premise in its box.
    fn level(&self, m: &Metric, x_ref: &[f64]) -> Option<f64> {
        match self {
            Premise::State(p, k) => {
                let d = (p.hi - x_ref[*k]).min(x_ref[*k] - p.lo).max(0.0);
                Some(d * d / m.support_sq(*k))
            }
            Premise::Box(_, faces) => faces
                .iter()
                .map(|&(k, lo, hi)| {
                    let d = (hi - x_ref[k]).min(x_ref[k] - lo).max(0.0);
                    d * d / m.support_sq(k)
                })
                .reduce(f64::min),
            Premise::Function(p, vars) => {
                let fits = |rho: f64| {
                    let range = p.node.enclose(&|name| {
                        let &(_, k) = vars.iter().find(|(v, _)| v == name)?;
                        let half = (rho * m.support_sq(k)).sqrt();
                        Some(Interval::new(x_ref[k] - half, x_ref[k] + half))
                    });
                    range.is_ok_and(|r| r.inside(p.lo, p.hi))
                };
                largest(fits)
            }
        }
    }
}

/// The largest ρ with `fits(ρ)` (monotone: true below, false above), the feasible end of a
/// bisection in log scale; `None` when every ρ up to 1e12 fits.
fn largest(fits: impl Fn(f64) -> bool) -> Option<f64> {
    if !fits(0.0) {
        return Some(0.0);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while fits(hi) {
        lo = hi;
        hi *= 4.0;
        if hi > 1e12 {
            return None;
        }
    }
    for _ in 0..80 {
        let mid = if lo == 0.0 { hi / 4.0 } else { 0.5 * (lo + hi) };
        if mid <= lo || hi - lo <= 1e-12 * hi {
            break;
        }
        if fits(mid) {
            lo = mid
        } else {
            hi = mid
        }
        if lo == 0.0 && hi < 1e-300 {
            break;
        }
    }
    Some(lo)
}

/// The constraints at a reference point: `(label, level, method)`.
fn levels(
    inp: &RegionInput,
    premises: &[Premise],
    m: &Metric,
    x_ref: &[f64],
) -> Vec<(String, Option<f64>, LevelMethod)> {
    let mut out: Vec<(String, Option<f64>, LevelMethod)> = premises
        .iter()
        .map(|p| {
            let method = match p {
                Premise::State(..) | Premise::Box(..) => LevelMethod::LinearPremise,
                Premise::Function(..) => LevelMethod::IntervalEnclosure,
            };
            (p.label(), p.level(m, x_ref), method)
        })
        .collect();
    for l in &inp.limits {
        let room = (l.hi - l.feedforward).min(l.feedforward - l.lo).max(0.0);
        let spread = m.gain_support_sq(&inp.claim.gains, l.input);
        let level = if spread > 0.0 { Some(room * room / spread) } else { None };
        let label = format!(
            "input {} in [{}, {}] around {} ({})",
            inp.inputs[l.input],
            spec_number(l.lo),
            spec_number(l.hi),
            six_decimals(l.feedforward),
            l.source
        );
        out.push((label, level, LevelMethod::InputLimit));
    }
    out
}

/// A number the spec gave (a bound, a step), as written when it reads well that way, and in
/// exponent form when it is tiny: `{}` of 1e-200 prints 200 digits.
pub fn spec_number(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-4 {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A label's number to six decimals without trailing zeros (a feedforward such as m g is
/// computed, and its full precision only clutters the label); `synth`'s output uses it too.
pub fn six_decimals(v: f64) -> String {
    let s = format!("{v:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn min_level(ls: &[(String, Option<f64>, LevelMethod)]) -> (Option<f64>, Option<String>) {
    ls.iter()
        .filter_map(|(l, v, _)| v.map(|v| (v, l)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or((None, None), |(v, l)| (Some(v), Some(l.clone())))
}

/// States whose unit step is an equilibrium of every vertex's plant rows (`A_i e_k = 0`, in
/// discrete time `A_i e_k = e_k`; the integral rows integrate the error by construction),
/// integral states excluded: the references a step can be certified for.
fn step_states(inp: &RegionInput) -> Vec<usize> {
    let n = inp.states.len() - inp.integral_states;
    let shift = if inp.claim.discrete() { 1.0 } else { 0.0 };
    (0..n)
        .filter(|&k| {
            inp.claim
                .a
                .iter()
                .all(|a| (0..n).all(|i| a[(i, k)] == if i == k { shift } else { 0.0 }))
        })
        .collect()
}

/// The largest step `s` (in direction `sign`) on state k with `s² v'Pv ≤ level(s e_k)`.
fn step(inp: &RegionInput, premises: &[Premise], m: &Metric, k: usize, sign: f64) -> Option<f64> {
    let n = inp.states.len();
    let ok = |s: f64| {
        let mut x_ref = vec![0.0; n];
        x_ref[k] = sign * s;
        let (level, _) = min_level(&levels(inp, premises, m, &x_ref));
        level.is_none_or(|l| s * s * m.start(k) <= l)
    };
    largest(|s2: f64| ok(s2.sqrt())).map(f64::sqrt)
}

/// The certified region of a verified claim.
pub fn certified_region(inp: &RegionInput) -> Result<CertifiedRegion, String> {
    let m = Metric::of(inp.claim)?;
    let mut assumptions = Vec::new();
    let mut premises = Vec::new();
    let mut free = Vec::new();
    for p in &inp.premises {
        if inp.redundant.contains(&p.name) {
            free.push(LevelConstraint {
                constraint: format!("premise {} (redundant: the model is exact for any value)", p.name),
                level: None,
                method: LevelMethod::Redundant,
            });
            continue;
        }
        match classify(p, inp.states) {
            Ok(c) => premises.push(c),
            Err(a) => assumptions.push(a),
        }
    }
    assumptions.extend(inp.assumptions.iter().cloned());
    let n = inp.states.len();
    let at_origin = levels(inp, &premises, &m, &vec![0.0; n]);
    let (level, binding) = min_level(&at_origin);
    let steps = step_states(inp)
        .into_iter()
        .map(|k| {
            let (pos, neg) = (step(inp, &premises, &m, k, 1.0), step(inp, &premises, &m, k, -1.0));
            let max_step = match (pos, neg) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            CertifiedStep {
                state: inp.states[k].clone(),
                max_step,
                positive: pos,
                negative: neg,
            }
        })
        .collect();
    let peak_inputs = (0..inp.inputs.len())
        .map(|j| PeakInput {
            input: inp.inputs[j].clone(),
            peak: level.map(|l| (l * m.gain_support_sq(&inp.claim.gains, j)).sqrt()),
        })
        .collect();
    let extents = (0..n)
        .map(|k| StateExtent {
            state: inp.states[k].clone(),
            max_abs: level.map(|l| (l * m.support_sq(k)).sqrt()),
        })
        .collect();
    let initial_errors = (0..n)
        .map(|k| StateExtent {
            state: inp.states[k].clone(),
            max_abs: level.map(|l| (l / m.start(k)).sqrt()),
        })
        .collect();
    Ok(CertifiedRegion {
        extents,
        initial_errors,
        cascade: Vec::new(),
        lyapunov: m.describe(),
        level,
        binding,
        constraints: at_origin
            .into_iter()
            .map(|(constraint, level, method)| LevelConstraint {
                constraint,
                level,
                method,
            })
            .chain(free)
            .collect(),
        scope: scope(inp.claim.discrete(), &assumptions),
        assumptions,
        steps,
        peak_inputs,
    })
}

fn scope(discrete: bool, assumptions: &[String]) -> String {
    let mut s = String::from(
        "every trajectory of the nonlinear closed loop that starts in {V <= level} (error from the reference) stays in it and converges: the TS model is exact there",
    );
    if discrete {
        s.push_str("; proved for the discrete design model at the samples (the sampled-data plant between samples is checked by simulation)");
    }
    if !assumptions.is_empty() {
        s.push_str("; conditional on: ");
        s.push_str(&assumptions.join("; "));
    }
    s
}

#[cfg(test)]
mod tests;
