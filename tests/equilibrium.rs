//! The input that holds the plant at `x = 0` against its constant term (theory.md §3) on a
//! hover-like plant whose answer is computed by hand, with the actuator inside the design
//! model (§11) too; a feedforward that holds `x = 0` in no blend refused by `synth`; and the
//! independent re-check rejecting a results file whose constant term, equilibrium input or
//! feedforward was edited.
use std::path::Path;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::results::{DesignResult, ResultsFile, reverify};
use tsfc::{spec, synth};

/// `z'' = -(1.5 + 0.5 w) U + 2` with the premise `w = z` in [-1, 1]: B is -2 at rule 1
/// (w = 1) and -1 at rule 2 (w = -1), so the input that holds `x = 0` is 2 / 2 = 1 and
/// 2 / 1 = 2. No integral action: the feedforward alone must hold the reference.
fn hover(feedforward: f64, actuator: &str) -> String {
    format!(
        r#"
[signals]
states = ["z", "dz"]
inputs = ["U"]
[subsystems.s]
time = "continuous"
states = ["z", "dz"]
inputs = ["U"]
premises = [{{ name = "w", expr = "z", bounds = [-1, 1] }}]
A = [[0, 1], [0, -1]]
B = [[0], ["-(1.5 + 0.5*w)"]]
c = [0, 2]
{actuator}
[designs.d]
subsystem = "s"
theorem = "tanaka-wang"
input_bounds = [[0, 4]]
feedforward = [{feedforward}]
steps = {{ z = 0.1 }}
"#
    )
}

fn run(src: &str) -> ResultsFile {
    let s = spec::parse(Path::new("inline.toml"), src).unwrap();
    synth::run(&s, &[], &ClarabelSolver::default()).unwrap()
}

fn only(r: &ResultsFile) -> &DesignResult {
    &r.designs[0]
}

fn failures(r: &ResultsFile) -> Vec<String> {
    let c = reverify(only(r), r).unwrap();
    assert_eq!(c.passed, c.failures.is_empty(), "{:?}", c.failures);
    c.failures
}

fn equilibrium(d: &DesignResult) -> Vec<f64> {
    d.model
        .equilibrium_input
        .as_ref()
        .unwrap()
        .iter()
        .map(|u| u[0])
        .collect()
}

#[test]
fn the_equilibrium_input_is_the_closed_form_and_is_rechecked() {
    let r = run(&hover(1.5, ""));
    let d = only(&r);
    assert!(d.feasible);
    let eq = equilibrium(d);
    assert!((eq[0] - 1.0).abs() < 1e-12 && (eq[1] - 2.0).abs() < 1e-12, "{eq:?}");
    for rule in &d.rules {
        assert_eq!(rule.c.as_deref(), Some(&[0.0, 2.0][..]));
    }
    assert!(failures(&r).is_empty());

    let mut edited = r.clone();
    edited.designs[0].model.equilibrium_input = Some(vec![vec![1.0], vec![2.5]]);
    let f = failures(&edited);
    assert!(f.iter().any(|m| m.contains("equilibrium_input for rule 2")), "{f:?}");

    let mut edited = r.clone();
    edited.designs[0].rules[0].c = Some(vec![0.0, 3.0]);
    let f = failures(&edited);
    assert!(f.iter().any(|m| m.contains("equilibrium_input for rule 1")), "{f:?}");

    let mut edited = r.clone();
    edited.designs[0].rules[1].c = None;
    let f = failures(&edited);
    assert!(
        f.iter().any(|m| m.contains("1 of 2 rules state a constant term")),
        "{f:?}"
    );

    let mut edited = r.clone();
    edited.designs[0].model.equilibrium_input = None;
    let f = failures(&edited);
    assert!(f.iter().any(|m| m.contains("equilibrium_input is missing")), "{f:?}");
}

#[test]
fn with_the_actuator_in_the_design_model_the_command_divides_by_its_gain() {
    let r = run(&hover(1.5, "actuator = { lag = 0.1, gain = 0.8, in_design = true }"));
    let d = only(&r);
    assert_eq!(d.states, ["z", "dz", "act_U"]);
    let eq = equilibrium(d);
    assert!((eq[0] - 1.25).abs() < 1e-12 && (eq[1] - 2.5).abs() < 1e-12, "{eq:?}");
    assert!(failures(&r).is_empty());
}

#[test]
fn a_feedforward_that_holds_the_origin_in_no_blend_is_refused_and_an_edited_one_rejected() {
    // 1 holds x = 0 at rule 1 exactly (an edge of the blends): accepted.
    assert_eq!(run(&hover(1.0, "")).designs.len(), 1);
    // 3 leaves dz'' = -(1.5 + 0.5 w) 3 + 2 < 0 at every w: refused before any solve.
    let s = spec::parse(Path::new("inline.toml"), &hover(3.0, "")).unwrap();
    let e = synth::run(&s, &[], &ClarabelSolver::default()).unwrap_err().to_string();
    assert!(e.contains("designs.d.feedforward") && e.contains("row dz"), "{e}");

    let mut edited = run(&hover(1.5, ""));
    let b = &mut edited.designs[0].constraints.as_mut().unwrap().input_bounds[0];
    // the same room (min(hi - ff, ff - lo) = 1.5) around a feedforward of 0.5 (below 1)
    b.feedforward = 0.5;
    b.bounds = [-1.0, 2.0];
    let f = failures(&edited);
    assert!(
        f.iter()
            .any(|m| m.contains("holds x = 0 in no blend of the rules: row dz")),
        "{f:?}"
    );
}
