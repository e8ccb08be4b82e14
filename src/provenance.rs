//! Whether a results file's plant and design settings are the ones a spec states
//! (`tsfc verify --spec`).
//!
//! Why: `verify` re-checks a design's certificate against the vertex matrices and settings
//! the results file carries. A file whose matrices (or `alpha`, or input bounds) were edited
//! together with its gains verifies, but for another plant or a weaker requirement.
//! Rebuilding the TS model from the spec and comparing the file with it (parameters, design,
//! subsystem, theorem, time, states, inputs, premises, every rule's corner and matrices, the
//! compensation, and the settings the certificate is re-checked with) shows whether the
//! certificate is about the spec's plant and the spec's requirements.
use crate::Result;
use crate::model::TsModel;
use crate::results::{DesignResult, ResultsFile, Rows, RuleResult, SpecMatch, TimeKind};
use crate::spec::{Decay, DesignSpec, Spec, TheoremSpec};
use serde_json::Value;

/// Entries agree when they differ by at most this, relative to the largest entry of the
/// spec's matrix (or to the value, for scalars): a model rebuilt on another machine
/// (zero-order hold through a matrix exponential) differs in the last bits only.
const RELATIVE_TOL: f64 = 1e-9;
/// Differences listed per design; the rest are counted.
const LISTED: usize = 12;

/// The comparison of every design of `results` with the model `spec` builds, in the file's
/// design order (the parameters, shared by all, count in each).
pub fn compare(results: &ResultsFile, spec: &Spec) -> Result<Vec<SpecMatch>> {
    let models = crate::synth::models(spec)?;
    let mut shared = Acc::default();
    parameters(results, spec, &mut shared);
    let each = results.designs.iter().map(|d| {
        let Some(ds) = spec.designs.iter().find(|s| s.name == d.name) else {
            // the reason the rest differs, so it is listed first
            let mut acc = Acc::default();
            acc.differs(missing_design(d, spec));
            acc.merge(&shared);
            return acc.into_match(spec);
        };
        let mut acc = shared.clone();
        design(d, ds, spec, &models, &mut acc);
        acc.into_match(spec)
    });
    Ok(each.collect())
}

/// What a comparison found so far.
#[derive(Default, Clone)]
struct Acc {
    compared: usize,
    largest: f64,
    found: Vec<String>,
}

impl Acc {
    fn differs(&mut self, what: String) {
        self.found.push(what);
    }

    /// Adds what `other` compared and found after this one's findings.
    fn merge(&mut self, other: &Acc) {
        self.compared += other.compared;
        self.largest = self.largest.max(other.largest);
        self.found.extend(other.found.iter().cloned());
    }

    /// Compares one number; `scale` is what the difference is relative to.
    fn number(&mut self, label: &str, file: f64, spec: f64, scale: f64) {
        self.compared += 1;
        let d = (file - spec).abs();
        let rel = if scale > 0.0 { d / scale } else { d };
        if rel.is_finite() {
            self.largest = self.largest.max(rel);
        }
        if rel.is_nan() || rel > RELATIVE_TOL {
            self.differs(format!("{label} is {file:e} in the file, {spec:e} from the spec"));
        }
    }

    fn matrix(&mut self, label: &str, file: &Rows, spec: &Rows) {
        let shape = |m: &Rows| (m.len(), m.first().map_or(0, Vec::len));
        if shape(file) != shape(spec) || file.iter().any(|r| r.len() != shape(file).1) {
            let (r, c) = shape(spec);
            return self.differs(format!("{label} is not {r}×{c} as the spec's"));
        }
        let scale = spec.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
        for (i, (fr, sr)) in file.iter().zip(spec).enumerate() {
            for (j, (f, s)) in fr.iter().zip(sr).enumerate() {
                self.number(&format!("{label}[{}][{}]", i + 1, j + 1), *f, *s, scale);
            }
        }
    }

    /// Compares two JSON trees by the results file's key names: numbers as [`Acc::number`]
    /// (matrices relative to their largest entry), everything else exactly.
    fn json(&mut self, label: &str, file: &Value, spec: &Value) {
        match (file, spec) {
            (Value::Number(f), Value::Number(s)) => {
                let (f, s) = (f.as_f64().unwrap_or(f64::NAN), s.as_f64().unwrap_or(f64::NAN));
                self.number(label, f, s, s.abs());
            }
            (Value::Array(f), Value::Array(s)) if f.len() == s.len() => match (rows(file), rows(spec)) {
                (Some(fm), Some(sm)) => self.matrix(label, &fm, &sm),
                _ => {
                    for (i, (f, s)) in f.iter().zip(s).enumerate() {
                        self.json(&format!("{label}[{}]", i + 1), f, s);
                    }
                }
            },
            (Value::Object(f), Value::Object(s)) => {
                for (k, sv) in s {
                    match f.get(k) {
                        Some(fv) => self.json(&format!("{label}.{k}"), fv, sv),
                        None => self.differs(format!("{label}.{k} is not in the file")),
                    }
                }
                for k in f.keys().filter(|k| !s.contains_key(*k)) {
                    self.differs(format!("{label}.{k} of the file is not from the spec"));
                }
            }
            _ if file == spec => {}
            _ => self.differs(format!("{label} is {file} in the file, {spec} from the spec")),
        }
    }

    /// [`Acc::json`] of two serializable records.
    fn record<T: serde::Serialize>(&mut self, label: &str, file: &T, spec: &T) {
        let value = |r: &T| serde_json::to_value(r).unwrap_or(Value::Null);
        self.json(label, &value(file), &value(spec));
    }

    fn names(&mut self, label: &str, file: &[String], spec: &[String]) {
        if file != spec {
            self.differs(format!(
                "{label} are [{}] in the file, [{}] from the spec",
                file.join(", "),
                spec.join(", ")
            ));
        }
    }

    fn into_match(mut self, spec: &Spec) -> SpecMatch {
        let differences = self.found.len();
        if differences > LISTED {
            self.found.truncate(LISTED);
            self.found
                .push(format!("and {} more differences", differences - LISTED));
        }
        SpecMatch {
            spec: spec.file.display().to_string(),
            passed: differences == 0,
            compared: self.compared,
            largest_relative_difference: self.largest,
            differences: self.found,
        }
    }
}

/// The resolved parameters (premise expressions, feedforward and codegen use them).
fn parameters(results: &ResultsFile, spec: &Spec, acc: &mut Acc) {
    let file = &results.spec.parameters;
    for (name, v) in &spec.parameters {
        match file.get(name) {
            Some(f) => acc.number(&format!("parameter {name}"), *f, *v, v.abs()),
            None => acc.differs(format!("parameter {name} is not in the file")),
        }
    }
    for name in file.keys().filter(|n| !spec.parameters.contains_key(*n)) {
        acc.differs(format!("parameter {name} of the file is not in the spec"));
    }
}

fn missing_design(d: &DesignResult, spec: &Spec) -> String {
    let names: Vec<&str> = spec.designs.iter().map(|s| s.name.as_str()).collect();
    format!(
        "design {} is not in the spec (its designs: {})",
        d.name,
        names.join(", ")
    )
}

/// One design against the spec's design of the same name: its subsystem, its model (the
/// plant) and its settings.
fn design(d: &DesignResult, ds: &DesignSpec, spec: &Spec, models: &[TsModel], acc: &mut Acc) {
    let sub = &spec.subsystems[ds.subsystem].name;
    if *sub != d.subsystem {
        return acc.differs(format!("subsystem is {} in the file, {sub} in the spec", d.subsystem));
    }
    let model = &models[ds.subsystem];
    let theorem = crate::theorems::condition(&ds.theorem, model).id();
    if theorem != d.theorem {
        acc.differs(format!(
            "theorem is {:?} in the file, {theorem:?} in the spec",
            d.theorem
        ));
    }
    plant(d, model, acc);
    settings(d, ds, model, acc);
}

/// A JSON array of equal-length number arrays, as a matrix.
fn rows(v: &Value) -> Option<Rows> {
    let rows: Option<Rows> = v
        .as_array()?
        .iter()
        .map(|r| r.as_array()?.iter().map(Value::as_f64).collect())
        .collect();
    rows.filter(|m| !m.is_empty() && m.iter().all(|r| !r.is_empty() && r.len() == m[0].len()))
}

/// The settings the file's certificate is re-checked with (`settings`, `relaxation`, the
/// constraints' limits, MPC's weights and bounds, Theorem 4's λ) and the compensation, as
/// `synth` records them from the spec; the run's answers (γ, τ, searched rates, residuals)
/// are left out, and a search is compared as searched or not.
fn settings(d: &DesignResult, ds: &DesignSpec, model: &TsModel, acc: &mut Acc) {
    let t = &ds.theorem;
    let (mut stated, relaxation, mpc) = crate::synth::theorem_info(t, None);
    let searched = t.constraints().is_some_and(|c| c.decay_search);
    let mut file_settings = d.settings.clone();
    if searched {
        // the searched rate is the run's answer, not the spec's
        file_settings.shift_remove("alpha");
        stated.shift_remove("alpha");
    }
    acc.record("settings", &file_settings, &stated);
    acc.record("relaxation", &d.relaxation, &relaxation);
    let limits = crate::synth::constraint_limits(t, model);
    let file_limits = d.constraints.clone().map(|mut c| {
        (c.tau, c.decay_search) = (None, None);
        c
    });
    acc.record("constraints", &file_limits, &limits);
    let file_searched = d.constraints.as_ref().is_some_and(|c| c.decay_search.is_some());
    if searched != file_searched && !matches!(t, TheoremSpec::KlugPdlf { .. }) {
        acc.differs(format!(
            "decay_search is {searched} in the spec, {file_searched} in the file"
        ));
    }
    let file_mpc = d.mpc.clone().map(|mut m| {
        (m.gamma, m.cost_bound, m.y) = (f64::NAN, f64::NAN, Vec::new());
        m
    });
    acc.record("mpc", &file_mpc, &mpc);
    decay(d, t, model, acc);
    let residual_free = |c: &Option<crate::results::CompensationInfo>| {
        c.clone().map(|mut c| {
            c.max_residual = 0.0;
            c
        })
    };
    acc.record(
        "compensation",
        &residual_free(&d.compensation),
        &residual_free(&crate::synth::compensation_info(model)),
    );
}

/// Theorem 4's decay: searched in both, or the same λ.
fn decay(d: &DesignResult, t: &TheoremSpec, model: &TsModel, acc: &mut Acc) {
    let TheoremSpec::KlugPdlf { decay, .. } = t else {
        return;
    };
    let Some(found) = &d.decay else {
        return acc.differs("decay is not in the file".into());
    };
    let (searched, file_searched) = (matches!(decay, Decay::Search), found.search_bracket.is_some());
    if searched != file_searched {
        return acc.differs(format!(
            "decay_search is {searched} in the spec, {file_searched} in the file"
        ));
    }
    if !searched {
        let lambda = crate::synth::lambda_of(t, model.time.period());
        acc.number("decay.lambda", found.lambda, lambda, lambda);
    }
}

/// Time, signals, premises and rules.
fn plant(d: &DesignResult, model: &TsModel, acc: &mut Acc) {
    let time = TimeKind::of(&model.time);
    if time != d.time {
        acc.differs(format!(
            "time is {} in the file, {} from the spec",
            d.time.as_str(),
            time.as_str()
        ));
    }
    match (d.period, model.time.period()) {
        (Some(f), Some(s)) => acc.number("period", f, s, s),
        (None, None) => {}
        (f, s) => acc.differs(format!("period is {f:?} in the file, {s:?} from the spec")),
    }
    acc.names("states", &d.states, &model.states);
    acc.names("inputs", &d.inputs, &model.inputs);
    acc.names("integral outputs", &d.model.integral_outputs, &model.integral_outputs);
    let (fp, sp) = (&d.premises, &model.premises);
    let file_names: Vec<String> = fp.iter().map(|p| p.name.clone()).collect();
    let spec_names: Vec<String> = sp.iter().map(|p| p.name.clone()).collect();
    acc.names("premises", &file_names, &spec_names);
    for (f, s) in fp.iter().zip(sp).filter(|(f, s)| f.name == s.name) {
        if f.expr != s.expr {
            acc.differs(format!(
                "premise {}'s expression is {} in the file, {} in the spec",
                f.name, f.expr, s.expr
            ));
        }
        let scale = s.lo.abs().max(s.hi.abs());
        acc.number(&format!("premise {}'s lower bound", f.name), f.bounds[0], s.lo, scale);
        acc.number(&format!("premise {}'s upper bound", f.name), f.bounds[1], s.hi, scale);
    }
    if d.rules.len() != model.rules.len() {
        return acc.differs(format!(
            "{} rules in the file, {} from the spec",
            d.rules.len(),
            model.rules.len()
        ));
    }
    for (f, v) in d.rules.iter().zip(&model.rules) {
        rule(f, &RuleResult::from_vertex(v, None), acc);
    }
}

/// One rule's corner and vertex matrices (sampled, and continuous where sampled).
fn rule(f: &RuleResult, s: &RuleResult, acc: &mut Acc) {
    let r = s.index;
    if f.index != r {
        acc.differs(format!("rule {r} is numbered {} in the file", f.index));
    }
    for (name, v) in &s.corner {
        match f.corner.get(name) {
            Some(fv) => acc.number(&format!("rule {r}'s corner {name}"), *fv, *v, v.abs()),
            None => acc.differs(format!("rule {r}'s corner has no {name} in the file")),
        }
    }
    acc.matrix(&format!("rule {r}: A"), &f.a, &s.a);
    acc.matrix(&format!("rule {r}: B"), &f.b, &s.b);
    match (&f.continuous, &s.continuous) {
        (Some(fc), Some(sc)) => {
            acc.matrix(&format!("rule {r}: continuous A"), &fc.a, &sc.a);
            acc.matrix(&format!("rule {r}: continuous B"), &fc.b, &sc.b);
        }
        (None, None) => {}
        (fc, _) => acc.differs(format!(
            "rule {r}: the file {} a continuous vertex, the spec's model {}",
            if fc.is_some() { "has" } else { "has no" },
            if fc.is_some() { "has none" } else { "has one" }
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    type Edit<'a> = &'a dyn Fn(&mut DesignResult);

    fn discrete() -> (Spec, ResultsFile) {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/minimal_discrete.toml");
        let spec = crate::spec::load(&file).unwrap();
        let results = crate::synth::run(&spec, &[], &crate::lmi::clarabel::ClarabelSolver::default()).unwrap();
        (spec, results)
    }

    /// The file `synth` writes is the spec's plant to the bit; each kind of edit is named.
    #[test]
    fn a_plant_edit_is_named_and_the_unedited_file_matches() {
        let (spec, results) = discrete();
        let m = &compare(&results, &spec).unwrap()[0];
        assert!(m.passed && m.differences.is_empty(), "{:?}", m.differences);
        assert_eq!(m.largest_relative_difference, 0.0);
        assert!(m.compared > 20, "{} numbers", m.compared);
        let edited = |edit: &dyn Fn(&mut DesignResult)| {
            let mut r = results.clone();
            edit(&mut r.designs[0]);
            compare(&r, &spec).unwrap().remove(0)
        };
        let within = edited(&|d| d.rules[0].a[1][1] *= 1.0 + 1e-12);
        assert!(within.passed, "round-off is not a difference: {:?}", within.differences);
        assert!(within.largest_relative_difference > 0.0);
        let cases: [(Edit, &str); 5] = [
            (
                &|d| d.rules[1].continuous.as_mut().unwrap().a[1][0] += 1e-6,
                "rule 2: continuous A[2][1] is",
            ),
            (&|d| d.rules[0].b.push(vec![0.0]), "rule 1: B is not 2×1 as the spec's"),
            (
                &|d| d.period = Some(0.1),
                "period is 1e-1 in the file, 5e-2 from the spec",
            ),
            (&|d| d.premises[0].bounds[1] = 9.0, "premise x1sq's upper bound is 9e0"),
            (&|d| d.rules.truncate(1), "1 rules in the file, 2 from the spec"),
        ];
        for (edit, expected) in cases {
            let m = edited(edit);
            assert!(!m.passed, "{expected}");
            assert!(
                m.differences.iter().any(|d| d.starts_with(expected)),
                "{expected}: {:?}",
                m.differences
            );
        }
    }

    fn synth(file: &Path, src: &str) -> (Spec, ResultsFile) {
        let spec = crate::spec::parse(file, src).unwrap();
        let results = crate::synth::run(&spec, &[], &crate::lmi::clarabel::ClarabelSolver::default()).unwrap();
        (spec, results)
    }

    /// The differences of `results` with design `k` edited, against `spec`.
    fn edited(spec: &Spec, results: &ResultsFile, k: usize, edit: &dyn Fn(&mut DesignResult)) -> SpecMatch {
        let mut r = results.clone();
        edit(&mut r.designs[k]);
        compare(&r, spec).unwrap().remove(k)
    }

    fn names(m: &SpecMatch, expected: &str) {
        assert!(!m.passed, "{expected}");
        assert!(
            m.differences.iter().any(|d| d.starts_with(expected)),
            "{expected}: {:?}",
            m.differences
        );
    }

    /// A weaker requirement in the file (a slower α, a wider input bound, a dropped step, a
    /// design that did not search) is a difference even though its certificate verifies for
    /// it; the searched rate is the run's answer and is not compared.
    #[test]
    fn a_settings_edit_is_named_and_a_searched_rate_is_not() {
        let src = r#"
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
states = ["x"]
inputs = ["u"]
premises = [{ name = "z", expr = "x", bounds = [-1, 1] }]
A = [["z"]]
B = [[1]]
[designs.fixed]
subsystem = "s"
theorem = "tanaka-wang"
alpha = 1.0
input_bounds = [[-2, 2]]
steps = { x = 0.5 }
[designs.fast]
subsystem = "s"
theorem = "tanaka-wang"
decay_search = true
input_bounds = [[-2, 2]]
steps = { x = 0.5 }
"#;
        let (spec, results) = synth(Path::new("scalar.toml"), src);
        for m in compare(&results, &spec).unwrap() {
            assert!(m.passed, "{:?}", m.differences);
        }
        let fixed: [(Edit, &str); 4] = [
            (
                &|d| d.settings["alpha"] = 0.5,
                "settings.alpha is 5e-1 in the file, 1e0 from the spec",
            ),
            (
                &|d| d.constraints.as_mut().unwrap().input_bounds[0].bounds[1] = 3.0,
                "constraints.input_bounds[1].bounds[2] is 3e0 in the file, 2e0 from the spec",
            ),
            (
                &|d| d.constraints.as_mut().unwrap().steps.clear(),
                "constraints.steps is []",
            ),
            (&|d| d.constraints = None, "constraints is null in the file"),
        ];
        for (edit, expected) in fixed {
            names(&edited(&spec, &results, 0, edit), expected);
        }
        let faster = edited(&spec, &results, 1, &|d| d.settings["alpha"] *= 0.5);
        assert!(faster.passed, "a searched rate is the run's: {:?}", faster.differences);
        let unsearched = edited(&spec, &results, 1, &|d| {
            d.constraints.as_mut().unwrap().decay_search = None
        });
        names(&unsearched, "decay_search is true in the spec, false in the file");
    }

    /// Another spec's file: the missing design is the first difference named, before the
    /// parameters that follow from it, and nothing of its plant is compared.
    #[test]
    fn a_design_not_in_the_spec_is_named_first() {
        let (_, results) = discrete();
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/kothare_mpc.toml");
        let other = crate::spec::load(&file).unwrap();
        let m = compare(&results, &other).unwrap().remove(0);
        assert!(!m.passed);
        assert_eq!(m.differences[0], "design pdlf is not in the spec (its designs: mpc)");
        assert!(
            m.differences[1..].iter().all(|d| d.starts_with("parameter ")),
            "{:?}",
            m.differences
        );
    }

    /// Theorem 4's λ and MPC's weights and bounds are the spec's; γ is the run's.
    #[test]
    fn a_decay_or_mpc_weight_edit_is_named() {
        let (spec, results) = discrete();
        names(
            &edited(&spec, &results, 0, &|d| d.decay.as_mut().unwrap().lambda = 0.99),
            "decay.lambda is 9.9e-1 in the file",
        );
        names(
            &edited(&spec, &results, 0, &|d| d.settings["alpha"] = 0.5),
            "settings.alpha is 5e-1 in the file, 1e0 from the spec",
        );
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/kothare_mpc.toml");
        let (spec, results) = synth(&file, &std::fs::read_to_string(&file).unwrap());
        assert!(compare(&results, &spec).unwrap()[0].passed);
        let gamma = edited(&spec, &results, 0, &|d| d.mpc.as_mut().unwrap().gamma *= 2.0);
        assert!(gamma.passed, "γ is the run's answer: {:?}", gamma.differences);
        let cases: [(Edit, &str); 2] = [
            (
                &|d| d.mpc.as_mut().unwrap().q[0][0] = 2.0,
                "mpc.Q[1][1] is 2e0 in the file, 1e0 from the spec",
            ),
            (
                &|d| d.mpc.as_mut().unwrap().input_bounds = None,
                "mpc.input_bounds is null in the file",
            ),
        ];
        for (edit, expected) in cases {
            names(&edited(&spec, &results, 0, edit), expected);
        }
    }
}
