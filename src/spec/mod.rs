//! Plant spec: TOML → validated, typed [`Spec`].
//!
//! Every problem is a [`TsfcError::Spec`] naming the file, the key path (and line:column) and
//! what was expected; TOML syntax and shape errors come from toml with their own positions.
mod design;
mod raw;
mod scenario;

pub use design::{Decay, MpcSpec, Relaxation, Theorem, TheoremSpec};
pub use scenario::{OnlineSolver, PlantChoice, PlantModel, Reference, RotorChain, Run, Scenario};

use crate::error::{Result, TsfcError};
use crate::expr::{BoundExpr, Expr};
use indexmap::IndexMap;
use raw::{RawSpec, RawSubsystem, RawValue, SMatrix, SValue};
use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A validated plant spec.
#[derive(Debug, Clone)]
pub struct Spec {
    pub file: PathBuf,
    pub name: String,
    pub description: Option<String>,
    /// Parameter values, resolved (expressions evaluated), in file order.
    pub parameters: IndexMap<String, f64>,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub external: Vec<String>,
    pub subsystems: Vec<Subsystem>,
    pub designs: Vec<DesignSpec>,
    pub plants: Vec<PlantModel>,
    pub actuators: Vec<RotorChain>,
    pub scenarios: Vec<Scenario>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeDomain {
    Continuous,
    /// Sampled with period `period`; the spec's matrices are continuous and discretized by
    /// `method`, or (method `None`) already written in discrete form.
    Discrete {
        period: f64,
        method: Option<Discretization>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Discretization {
    Euler,
    Zoh,
}

impl Discretization {
    pub fn as_str(&self) -> &'static str {
        match self {
            Discretization::Euler => "euler",
            Discretization::Zoh => "zoh",
        }
    }
}

impl TimeDomain {
    pub fn as_str(&self) -> &'static str {
        match self {
            TimeDomain::Continuous => "continuous",
            TimeDomain::Discrete { .. } => "discrete",
        }
    }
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
    pub name: String,
    pub time: TimeDomain,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub external: Vec<String>,
    pub premises: Vec<Premise>,
    /// A(z), B(z) over the premises (empty when `vertices` is given).
    pub a: Vec<Vec<Entry>>,
    pub b: Vec<Vec<Entry>>,
    /// Explicit vertex models `(A_i, B_i)` without premises (memberships not modeled).
    pub vertices: Option<Vec<ExplicitVertex>>,
    pub g: Option<Vec<Vec<Entry>>>,
    pub c: Option<Vec<Entry>>,
    /// Indices (into `states`) of the outputs with integral action (theory.md §3).
    pub integral: Vec<usize>,
    /// Actuator dynamics used when judging a design (sweep-ts), not in the design model.
    pub actuator: Option<Actuator>,
}

/// First-order lag on each input, `u_act' = (gain u − u_act) / lag` (e.g. the quad's motor
/// `0.936 / (0.178 s + 1)`, linearized around hover so it acts on U).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    pub lag: f64,
    pub gain: f64,
}

/// One explicit vertex model `(A_i, B_i)` (entries in parameters only).
pub type ExplicitVertex = (Vec<Vec<Entry>>, Vec<Vec<Entry>>);

/// A premise variable `z_j = expr(signals)` with bounds `[lo, hi]`, `lo < hi`.
#[derive(Debug, Clone)]
pub struct Premise {
    pub name: String,
    pub expr: Expr,
    pub lo: f64,
    pub hi: f64,
}

/// One matrix entry: an expression over the subsystem's premises (`Slot::Var(j)` is premise
/// j), with its key for error messages.
#[derive(Debug, Clone)]
pub struct Entry {
    pub key: String,
    /// Line and column of the entry in the spec file.
    pub location: Option<(usize, usize)>,
    pub expr: BoundExpr,
}

#[derive(Debug, Clone)]
pub struct DesignSpec {
    pub name: String,
    /// Index into `Spec::subsystems`.
    pub subsystem: usize,
    pub theorem: TheoremSpec,
}

/// Names exmex reserves as constants; they cannot be parameters or signals.
const RESERVED: &[&str] = &["PI", "E", "e", "TAU", "π", "τ"];

/// Reads, parses and validates a spec file.
pub fn load(path: &Path) -> Result<Spec> {
    let src = std::fs::read_to_string(path).map_err(|source| TsfcError::Read {
        what: "spec",
        file: path.to_path_buf(),
        source,
    })?;
    parse(path, &src)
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
            subsystems.push(self.subsystem(name, rs, &parameters, &states, &inputs, &external, &all_signals)?);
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
            scenarios.push(self.scenario(
                name,
                rs,
                &parameters,
                &states,
                &inputs,
                &external,
                &subsystems,
                &designs,
                &plants,
                &actuators,
            )?);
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
            if !v.is_finite() {
                return Err(ctx.err(
                    &key,
                    Some(span),
                    format!("'{}' evaluates to {v}; expected a finite number", e.text()),
                ));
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
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(key, Some(span), format!("{x} is not a finite number")))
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

    #[allow(clippy::too_many_arguments)]
    fn subsystem(
        &self,
        name: &str,
        rs: &RawSubsystem,
        params: &IndexMap<String, f64>,
        states: &[String],
        inputs: &[String],
        external: &[String],
        all_signals: &HashSet<&str>,
    ) -> Result<Subsystem> {
        let key = format!("subsystems.{name}");
        let time = match rs.time.as_ref().map(|t| t.get_ref().as_str()) {
            None | Some("continuous") => {
                if let Some(p) = &rs.period {
                    return Err(self.err(
                        format!("{key}.period"),
                        Some(p.span()),
                        "a period only applies to time = \"discrete\"",
                    ));
                }
                if let Some(d) = &rs.discretization {
                    return Err(self.err(
                        format!("{key}.discretization"),
                        Some(d.span()),
                        "a discretization only applies to time = \"discrete\"",
                    ));
                }
                TimeDomain::Continuous
            }
            Some("discrete") => {
                let t = rs.time.as_ref().expect("matched Some");
                let p = rs.period.as_ref().ok_or_else(|| {
                    self.err(
                        format!("{key}.period"),
                        Some(t.span()),
                        "time = \"discrete\" needs period = T (seconds, > 0)",
                    )
                })?;
                let period = self.positive(&format!("{key}.period"), p, params, "the period")?;
                let method = match rs.discretization.as_ref().map(|d| d.get_ref().as_str()) {
                    None => None,
                    Some("euler") => Some(Discretization::Euler),
                    Some("zoh") => Some(Discretization::Zoh),
                    Some(other) => {
                        let d = rs.discretization.as_ref().expect("matched Some");
                        return Err(self.err(
                            format!("{key}.discretization"),
                            Some(d.span()),
                            format!("unknown discretization '{other}'; expected \"euler\" or \"zoh\" (omit it when A, B are already discrete)"),
                        ));
                    }
                };
                TimeDomain::Discrete { period, method }
            }
            Some(other) => {
                let t = rs.time.as_ref().expect("matched Some");
                return Err(self.err(
                    format!("{key}.time"),
                    Some(t.span()),
                    format!("unknown time domain '{other}'; expected \"continuous\" or \"discrete\""),
                ));
            }
        };
        let sub_states = self.subset(&format!("{key}.states"), &rs.states, states, "state")?;
        let sub_inputs = self.subset(&format!("{key}.inputs"), &rs.inputs, inputs, "input")?;
        let sub_external = self.subset(&format!("{key}.external"), &rs.external, external, "external")?;
        if sub_states.is_empty() {
            return Err(self.err(format!("{key}.states"), None, "at least one state is required"));
        }
        if sub_inputs.is_empty() {
            return Err(self.err(format!("{key}.inputs"), None, "at least one input is required"));
        }

        // Premises: a name (new, or a signal it stands for) and an expression over signals.
        let mut premises = Vec::new();
        for (j, rp) in rs.premises.iter().enumerate() {
            let pk = format!("{key}.premises[{j}]");
            let pname = rp.name.get_ref();
            self.check_identifier(&format!("{pk}.name"), rp.name.span(), pname)?;
            if params.contains_key(pname) {
                return Err(self.err(
                    format!("{pk}.name"),
                    Some(rp.name.span()),
                    format!("'{pname}' is already a parameter"),
                ));
            }
            if premises.iter().any(|p: &Premise| &p.name == pname) {
                return Err(self.err(
                    format!("{pk}.name"),
                    Some(rp.name.span()),
                    format!("premise '{pname}' is declared twice"),
                ));
            }
            let (text, span) = match &rp.expr {
                Some(e) => (e.get_ref().clone(), e.span()),
                None => {
                    if !all_signals.contains(pname.as_str()) {
                        return Err(self.err(format!("{pk}.expr"), Some(rp.name.span()), format!("premise '{pname}' is not a signal, so it needs expr = \"...\" (an expression of signals and parameters)")));
                    }
                    (pname.clone(), rp.name.span())
                }
            };
            if all_signals.contains(pname.as_str()) && text.trim() != pname {
                return Err(self.err(
                    format!("{pk}.expr"),
                    Some(span),
                    format!("premise '{pname}' has the name of a signal but a different expression; rename it"),
                ));
            }
            let expr = Expr::parse(&text).map_err(|m| {
                self.err(
                    format!("{pk}.expr"),
                    Some(span.clone()),
                    format!("cannot parse expression '{text}': {m}"),
                )
            })?;
            for n in expr.names() {
                if !params.contains_key(n) && !all_signals.contains(n.as_str()) {
                    return Err(self.err(
                        format!("{pk}.expr"),
                        Some(span),
                        format!(
                            "unknown name '{n}' in '{text}'; expected a signal (state, input, external) or a parameter"
                        ),
                    ));
                }
            }
            if rp.bounds.get_ref().len() != 2 {
                return Err(self.err(
                    format!("{pk}.bounds"),
                    Some(rp.bounds.span()),
                    format!(
                        "expected [lo, hi] (2 numbers), got {} values",
                        rp.bounds.get_ref().len()
                    ),
                ));
            }
            let lo = self.number(&format!("{pk}.bounds[0]"), &rp.bounds.get_ref()[0], params)?;
            let hi = self.number(&format!("{pk}.bounds[1]"), &rp.bounds.get_ref()[1], params)?;
            if lo >= hi {
                return Err(self.err(
                    format!("{pk}.bounds"),
                    Some(rp.bounds.span()),
                    format!("expected lo < hi, got [{lo}, {hi}]"),
                ));
            }
            premises.push(Premise {
                name: pname.clone(),
                expr,
                lo,
                hi,
            });
        }

        let n = sub_states.len();
        let m = sub_inputs.len();
        let premise_index = |n: &str| premises.iter().position(|p| p.name == n);
        let premise_names: Vec<&str> = premises.iter().map(|p| p.name.as_str()).collect();
        let entry = |mk: &str, label: String, v: &SValue| -> Result<Entry> {
            let expr = match v.get_ref() {
                RawValue::Num(x) => Expr::constant(self.finite(&label, v.span(), *x)?),
                RawValue::Text(t) => Expr::parse(t)
                    .map_err(|msg| self.err(&label, Some(v.span()), format!("cannot parse expression '{t}': {msg}")))?,
            };
            let text = expr.text().to_string();
            BoundExpr::bind_parameters(expr, params, premise_index).map(|expr| Entry { key: label.clone(), location: Some(self.line_col(&v.span())), expr }).map_err(|unknown| {
                let hint = if all_signals.contains(unknown.as_str()) {
                    format!("'{unknown}' is a signal but not a premise of this subsystem: declare it in {key}.premises to make the entry state-dependent")
                } else {
                    format!("expected a parameter or a premise of {key} ({})", if premise_names.is_empty() { "none declared".to_string() } else { premise_names.join(", ") })
                };
                self.err(&label, Some(v.span()), format!("unknown name '{unknown}' in {mk} entry '{text}'; {hint}"))
            })
        };
        let matrix = |mk: &str, raw: &SMatrix, rows: usize, cols: usize, what: &str| -> Result<Vec<Vec<Entry>>> {
            let mkey = format!("{key}.{mk}");
            let r = raw.get_ref();
            if r.len() != rows {
                return Err(self.err(
                    &mkey,
                    Some(raw.span()),
                    format!("expected {rows} rows ({what}), got {}", r.len()),
                ));
            }
            r.iter()
                .enumerate()
                .map(|(i, row)| {
                    if row.len() != cols {
                        return Err(self.err(
                            &mkey,
                            Some(raw.span()),
                            format!(
                                "row {} has {} entries; expected {cols} ({})",
                                i + 1,
                                row.len(),
                                column_meaning(mk)
                            ),
                        ));
                    }
                    row.iter()
                        .enumerate()
                        .map(|(j, v)| entry(mk, format!("{mkey} (row {}, column {})", i + 1, j + 1), v))
                        .collect()
                })
                .collect()
        };
        let (a, b, vertices) = match (&rs.a, &rs.b, &rs.vertices) {
            (Some(a), Some(b), None) => (
                matrix("A", a, n, n, "one per state: A must be square")?,
                matrix("B", b, n, m, "one per state")?,
                None,
            ),
            (None, None, Some(vs)) => {
                if !premises.is_empty() {
                    return Err(self.err(format!("{key}.vertices"), Some(vs.span()), "explicit vertices take no premises (their memberships are not modeled): remove premises or write A and B in the premises"));
                }
                if vs.get_ref().is_empty() {
                    return Err(self.err(
                        format!("{key}.vertices"),
                        Some(vs.span()),
                        "expected at least one vertex { A = ..., B = ... }",
                    ));
                }
                if let Some(g) = &rs.g {
                    return Err(self.err(
                        format!("{key}.G"),
                        Some(g.span()),
                        "G is not supported with explicit vertices",
                    ));
                }
                let v = vs
                    .get_ref()
                    .iter()
                    .enumerate()
                    .map(|(i, rv)| {
                        Ok((
                            matrix(
                                &format!("vertices[{i}].A"),
                                &rv.a,
                                n,
                                n,
                                "one per state: A must be square",
                            )?,
                            matrix(&format!("vertices[{i}].B"), &rv.b, n, m, "one per state")?,
                        ))
                    })
                    .collect::<Result<Vec<_>>>()?;
                (Vec::new(), Vec::new(), Some(v))
            }
            (_, _, Some(vs)) => {
                return Err(self.err(
                    format!("{key}.vertices"),
                    Some(vs.span()),
                    "give either A and B (with premises) or vertices, not both",
                ));
            }
            (None, _, None) => {
                return Err(self.err(format!("{key}.A"), None, "missing field `A` (or give vertices = [...])"));
            }
            (_, None, None) => {
                return Err(self.err(format!("{key}.B"), None, "missing field `B` (or give vertices = [...])"));
            }
        };
        let g = match &rs.g {
            Some(g) => {
                if sub_external.is_empty() {
                    return Err(self.err(
                        format!("{key}.G"),
                        Some(g.span()),
                        format!("G needs the external signals it multiplies: add {key}.external"),
                    ));
                }
                Some(matrix("G", g, n, sub_external.len(), "one per state")?)
            }
            None => None,
        };
        let c = match &rs.c {
            Some(c) => {
                if c.get_ref().len() != n {
                    return Err(self.err(
                        format!("{key}.c"),
                        Some(c.span()),
                        format!("expected {n} entries (one per state), got {}", c.get_ref().len()),
                    ));
                }
                Some(
                    c.get_ref()
                        .iter()
                        .enumerate()
                        .map(|(i, v)| entry("c", format!("{key}.c (row {})", i + 1), v))
                        .collect::<Result<Vec<_>>>()?,
                )
            }
            None => None,
        };
        let integral = match &rs.integral {
            Some(ri) => {
                let outs = self.subset(&format!("{key}.integral.outputs"), &ri.outputs, &sub_states, "state")?;
                if outs.is_empty() {
                    return Err(self.err(
                        format!("{key}.integral.outputs"),
                        None,
                        "list at least one state to integrate, or remove [integral]",
                    ));
                }
                outs.iter()
                    .map(|o| sub_states.iter().position(|s| s == o).expect("subset"))
                    .collect()
            }
            None => Vec::new(),
        };
        let actuator = match &rs.actuator {
            None => None,
            Some(ra) => {
                let lag = self.positive(
                    &format!("{key}.actuator.lag"),
                    &ra.lag,
                    params,
                    "the lag (time constant, s)",
                )?;
                let gain = match &ra.gain {
                    Some(g) => self.positive(&format!("{key}.actuator.gain"), g, params, "the gain")?,
                    None => 1.0,
                };
                Some(Actuator { lag, gain })
            }
        };
        Ok(Subsystem {
            name: name.to_string(),
            actuator,
            time,
            states: sub_states,
            inputs: sub_inputs,
            external: sub_external,
            premises,
            a,
            b,
            vertices,
            g,
            c,
            integral,
        })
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
