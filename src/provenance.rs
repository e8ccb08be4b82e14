//! Whether a results file's plant is the one a spec builds (`tsfc verify --spec`).
//!
//! Why: `verify` re-checks a design's certificate against the vertex matrices the results
//! file carries. A file whose matrices were edited together with its gains verifies, but
//! for another plant. Rebuilding the TS model from the spec and comparing the file's plant
//! with it (parameters, design, subsystem, theorem, time, states, inputs, premises, every
//! rule's corner and matrices) shows whether the certificate is about the spec's plant.
use crate::Result;
use crate::model::TsModel;
use crate::results::{DesignResult, ResultsFile, Rows, RuleResult, SpecMatch, TimeKind};
use crate::spec::Spec;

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
        let mut acc = shared.clone();
        design(d, spec, &models, &mut acc);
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

/// One design: the spec's design of the same name, its subsystem's model, and the plant.
fn design(d: &DesignResult, spec: &Spec, models: &[TsModel], acc: &mut Acc) {
    let Some(ds) = spec.designs.iter().find(|s| s.name == d.name) else {
        let names: Vec<&str> = spec.designs.iter().map(|s| s.name.as_str()).collect();
        return acc.differs(format!(
            "design {} is not in the spec (its designs: {})",
            d.name,
            names.join(", ")
        ));
    };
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
        type Edit<'a> = &'a dyn Fn(&mut DesignResult);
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
}
