//! Known-answer certified regions, computed by hand.
use super::*;
use crate::certificate::{Claimed, Lyapunov};
use crate::expr::tree::parse;
use crate::spec::Relaxation;
use faer::Mat;

fn claim(x: Mat<f64>, k: Mat<f64>, a: Mat<f64>) -> Claim {
    let n = x.nrows();
    Claim {
        a: vec![a],
        b: vec![Mat::from_fn(n, k.nrows(), |i, j| {
            f64::from(u8::from(i == n - 1 && j == 0))
        })],
        gains: vec![k],
        lyapunov: Lyapunov::Quadratic { x },
        condition: Claimed::Quadratic {
            relaxation: Relaxation::TanakaWang,
            alpha: 0.0,
            ellipsoid: None,
        },
    }
}

fn premise(name: &str, expr: &str, lo: f64, hi: f64) -> PremiseInput {
    PremiseInput {
        name: name.into(),
        node: parse(expr).unwrap(),
        text: expr.into(),
        lo,
        hi,
        state_box: None,
    }
}

fn input<'a>(c: &'a Claim, states: &'a [String], inputs: &'a [String], premises: Vec<PremiseInput>) -> RegionInput<'a> {
    RegionInput {
        claim: c,
        states,
        integral_states: 0,
        inputs,
        premises,
        redundant: Vec::new(),
        limits: Vec::new(),
        assumptions: Vec::new(),
    }
}

#[test]
fn scalar_premise_and_input_limit_give_the_hand_computed_level() {
    // x' = u, X = 4 (V = x²/4), K = 2, premise x in [-1, 3], |u| <= 1.
    let c = claim(
        Mat::from_fn(1, 1, |_, _| 4.0),
        Mat::from_fn(1, 1, |_, _| 2.0),
        Mat::zeros(1, 1),
    );
    let (s, u) = (vec!["x".to_string()], vec!["u".to_string()]);
    let mut inp = input(&c, &s, &u, vec![premise("x", "x", -1.0, 3.0)]);
    let r = certified_region(&inp).unwrap();
    // rho = min(3, 1)^2 / 4 = 0.25
    assert!((r.level.unwrap() - 0.25).abs() < 1e-15, "{r:?}");
    // a step s to reference s: x_ref + sqrt(rho X) = s + 2|s| sqrt(1/4)... s + |s| <= 3 and
    // s - |s| >= -1: positive steps up to 1.5; negative: -s - s >= -1 -> 0.5.
    let st = &r.steps[0];
    assert!(
        (st.positive.unwrap() - 1.5).abs() < 1e-9 && (st.negative.unwrap() - 0.5).abs() < 1e-9,
        "{st:?}"
    );
    assert!((st.max_step.unwrap() - 0.5).abs() < 1e-9);
    // peak |u| on the set: sqrt(rho K X K) = sqrt(0.25 * 16) = 2
    assert!((r.peak_inputs[0].peak.unwrap() - 2.0).abs() < 1e-12);
    // |u| <= 1 around 0: rho_sat = 1 / 16 binds.
    inp.limits.push(InputLimit {
        input: 0,
        lo: -1.0,
        hi: 1.0,
        feedforward: 0.0,
        source: "test".into(),
    });
    let r = certified_region(&inp).unwrap();
    assert!((r.level.unwrap() - 1.0 / 16.0).abs() < 1e-15);
    assert!(r.binding.as_deref().unwrap().starts_with("input u"), "{:?}", r.binding);
}

#[test]
fn two_states_with_a_diagonal_box() {
    // X = diag(4, 1): premise x1 in [-2, 2] gives 4/4 = 1, premise x2 in [-0.5, 0.5] gives
    // 0.25 / 1: the level is 0.25, bound by x2. A step on x1 (an equilibrium: column 1 of A
    // is 0) needs s^2 / 4 <= 0.25 and |s| + sqrt(0.25 * 4) <= 2... the x2 box binds first:
    // s^2 X^-1_11 = s^2 / 4 <= 0.25 -> |s| <= 1.
    let x = Mat::from_fn(2, 2, |i, j| if i == j { [4.0, 1.0][i] } else { 0.0 });
    let a = Mat::from_fn(2, 2, |i, j| if i == 0 && j == 1 { 1.0 } else { 0.0 });
    let c = claim(x, Mat::from_fn(1, 2, |_, _| 1.0), a);
    let (s, u) = (vec!["x1".to_string(), "x2".to_string()], vec!["u".to_string()]);
    let inp = input(
        &c,
        &s,
        &u,
        vec![premise("x1", "x1", -2.0, 2.0), premise("x2", "x2", -0.5, 0.5)],
    );
    let r = certified_region(&inp).unwrap();
    assert!((r.level.unwrap() - 0.25).abs() < 1e-15);
    assert_eq!(r.binding.as_deref(), Some("premise x2 in [-0.5, 0.5]"));
    assert_eq!(r.steps.len(), 1, "x2 is a rate: its step is not an equilibrium");
    // x1 box: s + |s| sqrt(X^-1_11 X_11) = 2|s| <= 2 -> 1; x2 box: |s| sqrt(X^-1_11 X_22) =
    // |s| / 2 <= 0.5 -> 1. Both give 1.
    assert!((r.steps[0].max_step.unwrap() - 1.0).abs() < 1e-9, "{:?}", r.steps[0]);
}

#[test]
fn a_cos_premise_is_enclosed_by_interval_arithmetic() {
    // z = cos(x) in [cos(0.5), 1]: the box |x| <= 0.5 is exactly the largest, so with X = 1
    // the level is 0.25 (up to the enclosure's outward rounding).
    let c = claim(Mat::identity(1, 1), Mat::identity(1, 1), Mat::zeros(1, 1));
    let (s, u) = (vec!["x".to_string()], vec!["u".to_string()]);
    let inp = input(&c, &s, &u, vec![premise("z", "cos(x)", 0.5f64.cos(), 1.0)]);
    let r = certified_region(&inp).unwrap();
    let level = r.level.unwrap();
    assert!(level <= 0.25 && level > 0.25 * (1.0 - 1e-6), "{level}");
    assert_eq!(r.constraints[0].method, LevelMethod::IntervalEnclosure);
}

#[test]
fn premises_on_other_signals_become_assumptions() {
    let c = claim(Mat::identity(1, 1), Mat::identity(1, 1), Mat::zeros(1, 1));
    let (s, u) = (vec!["z".to_string()], vec!["u".to_string()]);
    let inp = input(&c, &s, &u, vec![premise("cc", "cos(phi)*cos(theta)", 0.7, 1.0)]);
    let r = certified_region(&inp).unwrap();
    assert!(r.level.is_none() && r.steps[0].max_step.is_none(), "{r:?}");
    assert_eq!(
        r.assumptions,
        ["holds while premise cc = cos(phi)*cos(theta) stays in [0.7, 1] (phi, theta are not states of this design)"]
    );
    assert!(r.scope.contains("conditional on"));
}

/// A set nothing bounds (a vertex-only model: no premise box, no limits) is stated as
/// covering every initial error, not as covering "no state".
#[test]
fn an_unbounded_set_is_summarized_as_every_initial_error() {
    let r = CertifiedRegion {
        lyapunov: "V = e' X^-1 e".into(),
        level: None,
        binding: None,
        constraints: vec![],
        assumptions: vec![],
        steps: vec![],
        peak_inputs: vec![],
        extents: vec![],
        initial_errors: vec![StateExtent {
            state: "x1".into(),
            max_abs: None,
        }],
        cascade: vec![],
        scope: String::new(),
    };
    assert_eq!(
        r.summary(),
        "certified for every initial error (V = e' X^-1 e, level unbounded by the premises and limits)"
    );
    let bounded = CertifiedRegion {
        level: Some(2.0),
        binding: Some("premise z".into()),
        ..r
    };
    assert!(
        bounded
            .summary()
            .starts_with("certified for no state whose step is an equilibrium")
    );
}

/// A computed feedforward (m g) is labelled to six decimals, without trailing zeros.
#[test]
fn label_numbers_have_six_decimals_at_most() {
    assert_eq!(six_decimals(5.4419378698224845), "5.441938");
    assert_eq!(six_decimals(4.76766), "4.76766");
    assert_eq!(six_decimals(10.0), "10");
    assert_eq!(six_decimals(0.0), "0");
    assert_eq!(six_decimals(-2.5), "-2.5");
}

#[test]
fn spec_numbers_read_as_written_and_tiny_ones_in_exponent_form() {
    assert_eq!(spec_number(0.35), "0.35");
    assert_eq!(spec_number(-0.04), "-0.04");
    assert_eq!(spec_number(10.0), "10");
    assert_eq!(spec_number(0.0), "0");
    assert_eq!(spec_number(1e-200), "1e-200");
    assert_eq!(spec_number(-2.5e-5), "-2.5e-5");
}
