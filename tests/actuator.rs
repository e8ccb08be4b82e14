//! The actuator inside the design model (theory.md §11): the augmented model of a double
//! integrator against its closed form, continuous and sampled; a design on it verified and
//! its edited gains rejected; the lag making a fast lag-blind design unstable while the
//! lag-aware one is certified; and the combinations that are refused.
use faer::Mat;
use std::path::Path;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::results::{DesignResult, ResultsFile, Verdict, reverify};
use tsfc::{spec, synth};

/// `p'' = u_a` with `0.2 u_a' = 0.9 u − u_a` in the design model; a premise `z = p` whose
/// two rules are the same vertex (the entries do not depend on it).
fn double_integrator(time: &str, extra: &str) -> String {
    format!(
        r#"
[signals]
states = ["p", "v"]
inputs = ["u"]
[subsystems.s]
{time}
states = ["p", "v"]
inputs = ["u"]
premises = [{{ name = "z", expr = "p", bounds = [-1, 1] }}]
A = [[0, 1], [0, 0]]
B = [[0], [1]]
actuator = {{ lag = 0.2, gain = 0.9, in_design = true }}
{extra}
"#
    )
}

fn run(src: &str) -> ResultsFile {
    let s = spec::parse(Path::new("inline.toml"), src).unwrap();
    synth::run(&s, &[], &ClarabelSolver::default()).unwrap()
}

fn design<'a>(r: &'a ResultsFile, name: &str) -> &'a DesignResult {
    r.designs.iter().find(|d| d.name == name).unwrap()
}

#[test]
fn the_augmented_double_integrator_is_its_closed_form() {
    let s = spec::parse(
        Path::new("inline.toml"),
        &double_integrator("time = \"continuous\"", ""),
    )
    .unwrap();
    let m = &synth::models(&s).unwrap()[0];
    assert_eq!(m.states, ["p", "v", "act_u"]);
    let want_a = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -5.0]];
    let want_b = [0.0, 0.0, 4.5];
    for r in &m.rules {
        for i in 0..3 {
            for (j, w) in want_a[i].iter().enumerate() {
                assert_eq!(r.a[(i, j)], *w, "A[{i},{j}]");
            }
            assert_eq!(r.b[(i, 0)], want_b[i], "B[{i}]");
        }
    }
    // Sampled by ZOH at T: the response to a held unit command from rest is
    // p = g (T²/2 − τ T + τ² (1 − e^{−T/τ})), v = g (T − τ (1 − e^{−T/τ})), u_a = g (1 − e^{−T/τ}).
    let t: f64 = 0.1;
    let src = double_integrator(
        &format!("time = \"discrete\"\nperiod = {t}\ndiscretization = \"zoh\""),
        "",
    );
    let s = spec::parse(Path::new("inline.toml"), &src).unwrap();
    let m = &synth::models(&s).unwrap()[0];
    let (g, tau): (f64, f64) = (0.9, 0.2);
    let d = (-t / tau).exp();
    let want = [
        g * (t * t / 2.0 - tau * t + tau * tau * (1.0 - d)),
        g * (t - tau * (1.0 - d)),
        g * (1.0 - d),
    ];
    for (i, w) in want.iter().enumerate() {
        assert!(
            (m.rules[0].b[(i, 0)] - w).abs() < 1e-13,
            "B_d[{i}] = {} vs {w}",
            m.rules[0].b[(i, 0)]
        );
    }
    assert!((m.rules[0].a[(2, 2)] - d).abs() < 1e-13);
    assert!((m.rules[0].a[(0, 2)] - tau * (t - tau * (1.0 - d))).abs() < 1e-13);
}

fn max_real_eig(a: &Mat<f64>) -> f64 {
    tsfc::linalg::eigenvalues(a.as_ref())
        .unwrap()
        .iter()
        .map(|e| e.0)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The closed loop of the augmented plant `[A B; 0 −1/τ]`, `[0; g/τ]` with gain `k` (three
/// entries: p, v, act_u).
fn closed_loop(k: [f64; 3]) -> Mat<f64> {
    let a = Mat::from_fn(3, 3, |i, j| match (i, j) {
        (0, 1) | (1, 2) => 1.0,
        (2, 2) => -5.0,
        _ => 0.0,
    });
    Mat::from_fn(3, 3, |i, j| a[(i, j)] - if i == 2 { 4.5 * k[j] } else { 0.0 })
}

#[test]
fn a_lag_aware_design_is_certified_where_a_lag_blind_one_fails() {
    // Lag-blind: the same plant without the actuator in the model, decay 6 (faster than the
    // lag's pole at −5). Its gain on [p, v], run with the lag (act_u unmeasured: 0 gain,
    // the command is what it asked for), is unstable.
    let blind = double_integrator("time = \"continuous\"", "")
        .replace("actuator = { lag = 0.2, gain = 0.9, in_design = true }", "")
        + "[designs.d]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\nalpha = 6\n";
    let r = run(&blind);
    let k = design(&r, "d").rules[0].k.clone().unwrap()[0].clone();
    // The plant sees g u_a; the lag-blind law commands u = −k x for the plant input.
    let lam = max_real_eig(&closed_loop([k[0] / 0.9, k[1] / 0.9, 0.0]));
    assert!(lam > 0.0, "the lag-blind loop with the lag: max Re = {lam}");
    // Lag-aware, decay 2: verified, and its gains on [p, v, act_u] stabilize the same plant
    // with the certified rate.
    let aware = double_integrator("time = \"continuous\"", "")
        + "[designs.d]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\nalpha = 2\n";
    let r = run(&aware);
    let d = design(&r, "d");
    assert_eq!(d.verdict, Verdict::Feasible);
    assert_eq!(d.states, ["p", "v", "act_u"]);
    let k: Vec<f64> = d.rules[0].k.clone().unwrap()[0].clone();
    let lam = max_real_eig(&closed_loop([k[0], k[1], k[2]]));
    assert!(lam < -2.0, "lag-aware closed loop: max Re = {lam}");
    assert!(reverify(d, &r).unwrap().passed);
    // Its certificate does not hold for the gain without the actuator column.
    let mut edited = d.clone();
    for rule in &mut edited.rules {
        rule.k.as_mut().unwrap()[0][2] = 0.0;
    }
    let check = reverify(&edited, &r).unwrap();
    assert!(!check.passed, "the edited gain was not caught");
}

#[test]
fn an_actuator_in_the_design_with_a_measured_external_term_is_refused() {
    let src = double_integrator("time = \"continuous\"", "G = [[0], [1]]\nexternal = [\"w\"]").replace(
        "inputs = [\"u\"]\n[subsystems",
        "inputs = [\"u\"]\nexternal = [\"w\"]\n[subsystems",
    );
    let e = spec::parse(Path::new("inline.toml"), &src).unwrap_err().to_string();
    assert!(e.contains("subsystems.s.actuator.in_design"), "{e}");
    assert!(e.contains("compensation"), "{e}");
}

#[test]
fn design_keys_name_the_augmented_states_in_model_order() {
    // States p, v, act_u (the actuator), int_p (the integral, last): a required step on
    // int_p is the fourth state, act_u the third.
    let src = double_integrator("time = \"continuous\"", "integral = { outputs = [\"p\"] }")
        + "[designs.d]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\ninput_bounds = [[-5, 5]]\nsteps = { int_p = 0.1, act_u = 0.2 }\n";
    let s = spec::parse(Path::new("inline.toml"), &src).unwrap();
    let m = &synth::models(&s).unwrap()[0];
    assert_eq!(m.states, ["p", "v", "act_u", "int_p"]);
    let c = s.designs[0].theorem.constraints().unwrap();
    let steps: Vec<(usize, &str)> = c.steps.iter().map(|(k, n, _)| (*k, n.as_str())).collect();
    assert_eq!(steps, [(3, "int_p"), (2, "act_u")]);
}

/// The lag a results file states (`model.actuator`) is what the generated law's actuator
/// estimate runs; `reverify` checks it against the actuator rows of the file's own A_i, B_i
/// in continuous time, after Euler and after ZOH, so an edited lag or gain is caught with
/// the row named.
#[test]
fn a_stated_lag_that_the_matrices_do_not_have_fails_reverify() {
    let tw = "[designs.d]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\n";
    let pdlf = "[designs.d]\nsubsystem = \"s\"\ntheorem = \"klug-pdlf\"\n";
    for (time, theorem) in [
        ("time = \"continuous\"", tw),
        ("time = \"discrete\"\nperiod = 0.05\ndiscretization = \"euler\"", pdlf),
        ("time = \"discrete\"\nperiod = 0.05\ndiscretization = \"zoh\"", pdlf),
    ] {
        let r = run(&(double_integrator(time, "") + theorem));
        let d = design(&r, "d");
        assert_eq!(d.verdict, Verdict::Feasible, "{time}");
        assert!(reverify(d, &r).unwrap().passed, "{time}");
        let edits: [fn(&mut tsfc::results::LagInfo); 2] = [|l| l.lag = 0.1, |l| l.gain = 1.8];
        for edit in edits {
            let mut e = d.clone();
            edit(e.model.actuator.as_mut().unwrap());
            let check = reverify(&e, &r).unwrap();
            assert!(!check.passed, "{time}");
            assert!(
                check.failures.iter().any(|f| f.contains("is not rule 1's act_u row")),
                "{time}: {:?}",
                check.failures
            );
        }
    }
}
