//! Plant spec: TOML → validated, typed [`Spec`].
//!
//! Every problem is a [`TsfcError::Spec`] naming the file, the key path (and line:column) and
//! what was expected; TOML syntax and shape errors come from toml with their own positions.
mod constraints;
mod design;
mod raw;
mod requirements;
mod scenario;
mod subsystem;

pub use constraints::{BoxFace, Constraints, InputBound};
pub use design::{Decay, MpcSpec, Relaxation, Theorem, TheoremSpec};
pub use requirements::Requirements;
pub use scenario::{
    Integration, IntegratorChoice, MAX_TOLERANCE, MIN_TOLERANCE, OnlineSolver, PlantChoice, PlantModel, Reference,
    RotorChain, Run, Scenario,
};

use crate::error::{Result, TsfcError};
use crate::expr::{BoundExpr, Expr};
use indexmap::IndexMap;
use raw::{RawSpec, RawValue, SValue};
use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A validated plant spec.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The spec file.
    pub file: PathBuf,
    /// `[spec] name`, or the file stem.
    pub name: String,
    /// `[spec] description`.
    pub description: Option<String>,
    /// Parameter values, resolved (expressions evaluated), in file order.
    pub parameters: IndexMap<String, f64>,
    /// Global state names (`[signals] states`).
    pub states: Vec<String>,
    /// Global input names.
    pub inputs: Vec<String>,
    /// Measured external signal names.
    pub external: Vec<String>,
    /// `[subsystems.*]`, in file order.
    pub subsystems: Vec<Subsystem>,
    /// `[designs.*]`, in file order.
    pub designs: Vec<DesignSpec>,
    /// `[plants.*]`: explicit ODE plants for simulation.
    pub plants: Vec<PlantModel>,
    /// `[actuators.*]`: rotor chains.
    pub actuators: Vec<RotorChain>,
    /// `[scenarios.*]`: closed-loop simulations.
    pub scenarios: Vec<Scenario>,
}

/// Continuous or sampled time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeDomain {
    /// `ẋ = A(z) x + B(z) u`.
    Continuous,
    /// Sampled with period `period`; the spec's matrices are continuous and discretized by
    /// `method`, or (method `None`) already written in discrete form.
    Discrete {
        /// Sampling period (s).
        period: f64,
        /// How continuous matrices are sampled.
        method: Option<Discretization>,
    },
}

/// How a discrete subsystem's continuous matrices are sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Discretization {
    /// `I + T A`, `T B` per vertex.
    Euler,
    /// Exact zero-order hold per vertex.
    Zoh,
}

impl Discretization {
    /// The spec string.
    pub fn as_str(&self) -> &'static str {
        match self {
            Discretization::Euler => "euler",
            Discretization::Zoh => "zoh",
        }
    }
}

impl TimeDomain {
    /// The spec string.
    pub fn as_str(&self) -> &'static str {
        match self {
            TimeDomain::Continuous => "continuous",
            TimeDomain::Discrete { .. } => "discrete",
        }
    }
    /// The sampling period, in discrete time.
    pub fn period(&self) -> Option<f64> {
        match self {
            TimeDomain::Continuous => None,
            TimeDomain::Discrete { period, .. } => Some(*period),
        }
    }
}

/// One subsystem: `xdot = A(z) x + B(z) u + G(z) w + c` with entries in parameters and premises.
#[derive(Debug, Clone)]
pub struct Subsystem {
    /// The subsystem's name.
    pub name: String,
    /// Its time domain.
    pub time: TimeDomain,
    /// Its states (a subset of the global ones).
    pub states: Vec<String>,
    /// Its inputs.
    pub inputs: Vec<String>,
    /// The external signals G multiplies.
    pub external: Vec<String>,
    /// Its premises.
    pub premises: Vec<Premise>,
    /// A(z), B(z) over the premises (empty when `vertices` is given).
    pub a: Vec<Vec<Entry>>,
    /// `B(z)`, states × inputs.
    pub b: Vec<Vec<Entry>>,
    /// Explicit vertex models `(A_i, B_i)` without premises (memberships not modeled).
    pub vertices: Option<Vec<ExplicitVertex>>,
    /// `G(z)`, states × external.
    pub g: Option<Vec<Vec<Entry>>>,
    /// The constant term `c(z)` (not used by the LMI designs).
    pub c: Option<Vec<Entry>>,
    /// Indices (into `states`) of the outputs with integral action (theory.md §3).
    pub integral: Vec<usize>,
    /// The first-order actuator: in the design model when `in_design` (theory.md §11),
    /// otherwise only used when judging a design (sweep-ts `--actuator`).
    pub actuator: Option<Actuator>,
}

impl Actuator {
    /// The design-model state of the actuator output of input `u` (theory.md §11).
    pub fn state_name(u: &str) -> String {
        format!("act_{u}")
    }
}

impl Subsystem {
    /// The actuator the design model contains (`in_design = true`), if any.
    pub fn design_actuator(&self) -> Option<Actuator> {
        self.actuator.filter(|a| a.in_design)
    }
}

/// First-order lag on each input, `u_act' = (gain u − u_act) / lag` (e.g. the quad's motor
/// `0.936 / (0.178 s + 1)`, linearized around hover so it acts on U).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// Time constant (s).
    pub lag: f64,
    /// Gain.
    pub gain: f64,
    /// Whether the design model is augmented with the actuator outputs (theory.md §11).
    pub in_design: bool,
}

/// One explicit vertex model `(A_i, B_i)` (entries in parameters only).
pub type ExplicitVertex = (Vec<Vec<Entry>>, Vec<Vec<Entry>>);

/// A premise variable `z_j = expr(signals)` with bounds `[lo, hi]`, `lo < hi`.
#[derive(Debug, Clone)]
pub struct Premise {
    /// The premise's name.
    pub name: String,
    /// Its expression over signals and parameters.
    pub expr: Expr,
    /// Lower bound of its box.
    pub lo: f64,
    /// Upper bound of its box.
    pub hi: f64,
    /// A declared box of the signals it reads whose image lies in `[lo, hi]`, proved by
    /// interval arithmetic when the spec is loaded (theory.md §9).
    pub state_box: Option<IndexMap<String, [f64; 2]>>,
}

/// One matrix entry: an expression over the subsystem's premises (`Slot::Var(j)` is premise
/// j), with its key for error messages.
#[derive(Debug, Clone)]
pub struct Entry {
    /// The entry's key path, for messages.
    pub key: String,
    /// Line and column of the entry in the spec file.
    pub location: Option<(usize, usize)>,
    /// The entry bound to the subsystem's premises.
    pub expr: BoundExpr,
}

/// A `[designs.NAME]` table: a theorem and its settings on one subsystem.
#[derive(Debug, Clone)]
pub struct DesignSpec {
    /// The design's name.
    pub name: String,
    /// Index into `Spec::subsystems`.
    pub subsystem: usize,
    /// The condition and its settings.
    pub theorem: TheoremSpec,
}

/// Names the expression language reserves as constants; they cannot be parameters or signals.
const RESERVED: &[&str] = &["PI", "E", "e", "TAU", "π", "τ"];

/// Reads, parses and validates a spec file.
pub fn load(path: &Path) -> Result<Spec> {
    parse(path, &crate::io::read_text(path, "spec")?)
}

/// Parses and validates spec text (`path` is used in messages only).
pub fn parse(path: &Path, src: &str) -> Result<Spec> {
    parse_with_overrides(path, src, &[])
}

/// Parses with parameter values replaced (`tsfc map --param a=...`): each named parameter
/// becomes the given number before dependent parameters are resolved. Naming a parameter the
/// spec does not define is an error.
pub fn parse_with_overrides(path: &Path, src: &str, overrides: &[(String, f64)]) -> Result<Spec> {
    let raw: RawSpec = toml::from_str(src).map_err(|e| TsfcError::Toml {
        file: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })?;
    for (name, v) in overrides {
        if !raw.parameters.contains_key(name) {
            let known: Vec<&str> = raw.parameters.keys().map(String::as_str).collect();
            return Err(TsfcError::Usage(format!(
                "{}: no parameter '{name}' to override (parameters: {})",
                path.display(),
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            )));
        }
        if !v.is_finite() {
            return Err(TsfcError::Usage(format!(
                "parameter override {name} = {v} is not finite"
            )));
        }
    }
    Ctx {
        file: path,
        src,
        overrides,
    }
    .validate(raw)
}

struct Ctx<'a> {
    file: &'a Path,
    src: &'a str,
    overrides: &'a [(String, f64)],
}

impl Ctx<'_> {
    /// 1-based line and column (in characters) of a byte offset.
    fn line_col(&self, span: &Range<usize>) -> (usize, usize) {
        let before = &self.src[..span.start.min(self.src.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rfind('\n').map_or(before, |p| &before[p + 1..]).chars().count() + 1;
        (line, col)
    }

    fn err(&self, key: impl Into<String>, span: Option<Range<usize>>, message: impl Into<String>) -> TsfcError {
        let location = span.map(|s| self.line_col(&s));
        TsfcError::Spec {
            file: self.file.to_path_buf(),
            key: key.into(),
            location,
            message: message.into(),
        }
    }

    fn validate(&self, raw: RawSpec) -> Result<Spec> {
        let parameters = self.resolve_parameters(&raw.parameters)?;
        let (states, inputs, external) = self.signals(&raw, &parameters)?;
        let all_signals: HashSet<&str> = states
            .iter()
            .chain(&inputs)
            .chain(&external)
            .map(String::as_str)
            .collect();
        if raw.subsystems.is_empty() {
            return Err(self.err("subsystems", None, "at least one subsystem is required"));
        }
        let mut subsystems = Vec::new();
        for (name, rs) in &raw.subsystems {
            let signals = subsystem::Signals {
                states: &states,
                inputs: &inputs,
                external: &external,
                all: &all_signals,
            };
            subsystems.push(self.subsystem(name, rs, &parameters, &signals)?);
        }
        let mut designs = Vec::new();
        for (name, rd) in &raw.designs {
            let key = format!("designs.{name}");
            let sub = subsystems
                .iter()
                .position(|s| &s.name == rd.subsystem.get_ref())
                .ok_or_else(|| {
                    let known: Vec<_> = subsystems.iter().map(|s| s.name.as_str()).collect();
                    self.err(
                        format!("{key}.subsystem"),
                        Some(rd.subsystem.span()),
                        format!(
                            "unknown subsystem '{}'; expected one of: {}",
                            rd.subsystem.get_ref(),
                            known.join(", ")
                        ),
                    )
                })?;
            let theorem = self.design(name, rd, &subsystems[sub], &parameters)?;
            designs.push(DesignSpec {
                name: name.clone(),
                subsystem: sub,
                theorem,
            });
        }
        let mut plants = Vec::new();
        for (name, rp) in &raw.plants {
            plants.push(self.plant(name, rp, &parameters, &inputs, &external)?);
        }
        let mut actuators = Vec::new();
        for (name, rr) in &raw.actuators {
            actuators.push(self.rotors(name, rr, &parameters, &inputs, &external)?);
        }
        let mut scenarios = Vec::new();
        for (name, rs) in &raw.scenarios {
            let env = scenario::ScenarioEnv {
                params: &parameters,
                inputs: &inputs,
                external: &external,
                subsystems: &subsystems,
                designs: &designs,
                plants: &plants,
                actuators: &actuators,
            };
            scenarios.push(self.scenario(name, rs, &env)?);
        }
        let meta = raw.spec.as_ref();
        let name = meta.and_then(|m| m.name.clone()).unwrap_or_else(|| {
            self.file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "spec".into())
        });
        Ok(Spec {
            file: self.file.to_path_buf(),
            name,
            description: meta.and_then(|m| m.description.clone()),
            parameters,
            states,
            inputs,
            external,
            subsystems,
            designs,
            plants,
            actuators,
            scenarios,
        })
    }

    fn check_identifier(&self, key: &str, span: Range<usize>, name: &str) -> Result<()> {
        let mut chars = name.chars();
        let ok = chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(self.err(
                key,
                Some(span),
                format!("'{name}' is not a valid name (letters, digits and _, not starting with a digit)"),
            ));
        }
        if RESERVED.contains(&name) {
            return Err(self.err(
                key,
                Some(span),
                format!("'{name}' is a reserved constant in expressions; choose another name"),
            ));
        }
        Ok(())
    }

    /// Resolves parameters in dependency order; cycles and unknown names are errors.
    fn resolve_parameters(&self, raw: &IndexMap<String, SValue>) -> Result<IndexMap<String, f64>> {
        let mut parsed: HashMap<&str, Expr> = HashMap::new();
        for (name, v) in raw {
            let key = format!("parameters.{name}");
            self.check_identifier(&key, v.span(), name)?;
            let overridden = self.overrides.iter().find(|(n, _)| n == name).map(|(_, x)| *x);
            let e = match v.get_ref() {
                _ if overridden.is_some() => Expr::constant(overridden.expect("checked")),
                RawValue::Num(x) => {
                    self.finite(&key, v.span(), *x)?;
                    Expr::constant(*x)
                }
                RawValue::Text(t) => Expr::parse(t)
                    .map_err(|m| self.err(&key, Some(v.span()), format!("cannot parse expression '{t}': {m}")))?,
            };
            for n in e.names() {
                if !raw.contains_key(n) {
                    return Err(self.err(
                        &key,
                        Some(v.span()),
                        format!(
                            "unknown name '{n}' in '{}'; a parameter can only use other parameters",
                            e.text()
                        ),
                    ));
                }
            }
            parsed.insert(name, e);
        }
        // Depth-first evaluation with an explicit path for cycle reports.
        fn visit<'a>(
            ctx: &Ctx,
            name: &'a str,
            raw: &'a IndexMap<String, SValue>,
            parsed: &'a HashMap<&'a str, Expr>,
            done: &mut HashMap<&'a str, f64>,
            path: &mut Vec<&'a str>,
        ) -> Result<f64> {
            if let Some(v) = done.get(name) {
                return Ok(*v);
            }
            let key = format!("parameters.{name}");
            let span = raw[name].span();
            if let Some(pos) = path.iter().position(|p| *p == name) {
                let mut cycle: Vec<&str> = path[pos..].to_vec();
                cycle.push(name);
                return Err(ctx.err(
                    &key,
                    Some(span),
                    format!("cyclic parameter definitions: {}", cycle.join(" -> ")),
                ));
            }
            path.push(name);
            let e = &parsed[name];
            let mut vals = Vec::new();
            for n in e.names() {
                let (k, _) = raw.get_key_value(n.as_str()).expect("checked above");
                vals.push(visit(ctx, k, raw, parsed, done, path)?);
            }
            path.pop();
            let v = e
                .eval_ordered(&vals)
                .map_err(|m| ctx.err(&key, Some(span.clone()), m))?;
            if let Some(problem) = crate::limits::magnitude_problem(v) {
                return Err(ctx.err(&key, Some(span), format!("'{}': {problem}", e.text())));
            }
            done.insert(name, v);
            Ok(v)
        }
        let mut done = HashMap::new();
        let mut out = IndexMap::new();
        for name in raw.keys() {
            let v = visit(self, name, raw, &parsed, &mut done, &mut Vec::new())?;
            out.insert(name.clone(), v);
        }
        Ok(out)
    }

    fn finite(&self, key: &str, span: Range<usize>, x: f64) -> Result<f64> {
        match crate::limits::magnitude_problem(x) {
            None => Ok(x),
            Some(m) => Err(self.err(key, Some(span), m)),
        }
    }

    /// A number or a parameter expression (no signals), evaluated and checked finite.
    fn number(&self, key: &str, v: &SValue, params: &IndexMap<String, f64>) -> Result<f64> {
        match v.get_ref() {
            RawValue::Num(x) => self.finite(key, v.span(), *x),
            RawValue::Text(t) => {
                let e = Expr::parse(t)
                    .map_err(|m| self.err(key, Some(v.span()), format!("cannot parse expression '{t}': {m}")))?;
                let x = e
                    .eval_with(|n| params.get(n).copied())
                    .map_err(|m| self.err(key, Some(v.span()), format!("{m} in '{t}'; expected parameters only")))?;
                self.finite(key, v.span(), x)
            }
        }
    }

    /// A number (or parameter expression) that must be > 0; the error names `what`.
    fn positive(&self, key: &str, v: &SValue, params: &IndexMap<String, f64>, what: &str) -> Result<f64> {
        let x = self.number(key, v, params)?;
        if x <= 0.0 {
            return Err(self.err(key, Some(v.span()), format!("{what} must be positive, got {x}")));
        }
        Ok(x)
    }

    fn name_list(
        &self,
        key: &str,
        list: &[Spanned<String>],
        taken: &mut HashMap<String, String>,
    ) -> Result<Vec<String>> {
        let mut out = Vec::new();
        for (i, s) in list.iter().enumerate() {
            let k = format!("{key}[{i}]");
            self.check_identifier(&k, s.span(), s.get_ref())?;
            if let Some(prev) = taken.get(s.get_ref()) {
                return Err(self.err(
                    &k,
                    Some(s.span()),
                    format!("'{}' is already defined as {prev}", s.get_ref()),
                ));
            }
            taken.insert(s.get_ref().clone(), k.clone());
            out.push(s.get_ref().clone());
        }
        Ok(out)
    }

    fn signals(
        &self,
        raw: &RawSpec,
        params: &IndexMap<String, f64>,
    ) -> Result<(Vec<String>, Vec<String>, Vec<String>)> {
        let mut taken: HashMap<String, String> =
            params.keys().map(|k| (k.clone(), format!("parameters.{k}"))).collect();
        let s = &raw.signals;
        if s.states.is_empty() {
            return Err(self.err("signals.states", None, "at least one state is required"));
        }
        Ok((
            self.name_list("signals.states", &s.states, &mut taken)?,
            self.name_list("signals.inputs", &s.inputs, &mut taken)?,
            self.name_list("signals.external", &s.external, &mut taken)?,
        ))
    }

    /// A subset of `universe`, without repeats.
    fn subset(&self, key: &str, list: &[Spanned<String>], universe: &[String], what: &str) -> Result<Vec<String>> {
        let mut seen = HashSet::new();
        let mut out = Vec::new();
        for (i, s) in list.iter().enumerate() {
            let k = format!("{key}[{i}]");
            if !universe.contains(s.get_ref()) {
                return Err(self.err(
                    &k,
                    Some(s.span()),
                    format!(
                        "unknown {what} '{}'; expected one of signals.{what}s: {}",
                        s.get_ref(),
                        universe.join(", ")
                    ),
                ));
            }
            if !seen.insert(s.get_ref().clone()) {
                return Err(self.err(&k, Some(s.span()), format!("'{}' is listed twice", s.get_ref())));
            }
            out.push(s.get_ref().clone());
        }
        Ok(out)
    }
}

fn column_meaning(mk: &str) -> &'static str {
    if mk.ends_with('A') {
        "one per state: A must be square"
    } else if mk.ends_with('B') {
        "one per input"
    } else {
        "one per external signal"
    }
}

#[cfg(test)]
mod tests;
