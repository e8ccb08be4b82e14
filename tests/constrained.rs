//! Constrained continuous designs (theory.md §10) on cases with hand-computed answers: the
//! largest decay rate under an input bound, the ellipsoid touching a premise face, an active
//! input bound verified at its bound — and the independent re-check rejecting a results file
//! whose gains, faces or required steps were edited.
use std::path::Path;
use tsfc::lmi::SdpSolver;
use tsfc::lmi::auto::AutoSolver;
use tsfc::lmi::clarabel::ClarabelSolver;

mod common;
use common::ClaimsInfeasible;
use tsfc::results::{DesignResult, ResultsFile, Verdict, reverify};
use tsfc::{spec, synth};

fn run(src: &str) -> ResultsFile {
    let s = spec::parse(Path::new("inline.toml"), src).unwrap();
    synth::run(&s, &[], &ClarabelSolver::default()).unwrap()
}

fn spec_error(src: &str) -> String {
    spec::parse(Path::new("inline.toml"), src).unwrap_err().to_string()
}

fn design<'a>(r: &'a ResultsFile, name: &str) -> &'a DesignResult {
    r.designs.iter().find(|d| d.name == name).unwrap()
}

fn gain(d: &DesignResult, rule: usize) -> Vec<f64> {
    d.rules[rule].k.as_ref().unwrap()[0].clone()
}

fn lyapunov_x(d: &DesignResult) -> Vec<Vec<f64>> {
    d.lyapunov.as_ref().unwrap()["X"].clone()
}

/// `x' = z x + u` with the premise `z = x` in [-1, 1] (two rules, a = ±1), |u| ≤ 2.
const SCALAR: &str = r#"
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
states = ["x"]
inputs = ["u"]
premises = [{ name = "z", expr = "x", bounds = [-1, 1] }]
A = [["z"]]
B = [[1]]
"#;

/// The scalar plant's design `fast`: the largest decay rate with |u| ≤ 2 on E and the step
/// x = 0.5 required in E (α* = 3, below).
fn fast_search() -> String {
    format!(
        "{SCALAR}\n[designs.fast]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\ndecay_search = true\ninput_bounds = [[-2, 2]]\nsteps = {{ x = 0.5 }}\n"
    )
}

/// On the scalar plant, with `|u| ≤ ū = 2` on E and the step s = 0.5 required in E
/// (X ≥ s²): the decay condition of the rule a = 1 is `2(1 + α)X − 2kX < 0`, so k > 1 + α,
/// and the input bound is `k² X ≤ ū²`, so k ≤ ū/s = 4 at the smallest X: α* = ū/s − 1 = 3.
#[test]
fn the_largest_decay_rate_under_an_input_bound_is_the_hand_computed_one() {
    let src = fast_search();
    let r = run(&src);
    let d = design(&r, "fast");
    assert_eq!(d.verdict, Verdict::Feasible);
    let search = d.constraints.as_ref().unwrap().decay_search.as_ref().unwrap();
    assert!(
        (2.99..3.0).contains(&search.alpha),
        "alpha* = {} (expected just below 3)",
        search.alpha
    );
    assert!(
        search.bracket[1] >= 3.0 - 1e-9,
        "the infeasible end {:?}",
        search.bracket
    );
    // τ(α) steers the search (ITP): bisection from [1, 4] to 0.1 % takes 13 solves
    assert!(search.solves <= 8, "{} solves", search.solves);
    // The failing end is past α* = 3, where the conditions have no solution: the solver's
    // Farkas certificate proves it, checked by tsfc (theory.md §13).
    let end = search
        .failing_end
        .as_ref()
        .expect("the failing end's solve claims infeasibility");
    assert!(end.certified(), "{end:?}");
    // and it excludes far more than the verified end needed: its solution is shorter than
    // the certificate's radius, so the bracket bounds α*, not only short solutions
    let x = search.verified_norm.expect("the verified end's |x| is recorded");
    if let tsfc::verify::infeasibility::InfeasibilityCheck::Certified { radius: Some(r), .. } = end {
        assert!(x < *r, "|x| = {x} against the radius {r}");
    }
    let k = gain(d, 0)[0];
    assert!((k - 4.0).abs() < 0.02, "K = {k}, expected 4 = u_max / s");
    // The verifier recomputed the peak input on the ellipsoid: at the bound.
    let v = d.verification.as_ref().unwrap();
    let peak = v.bounds.iter().find(|b| b.label.contains("max |u1|")).unwrap();
    assert!((peak.peak - 2.0).abs() < 1e-3 && peak.passed, "{peak:?}");
    // The certified region (computed apart from the design) agrees: level 1, set by u.
    let region = d.certified_region.as_ref().unwrap();
    assert!((region.level.unwrap() - 1.0).abs() < 1e-3, "{:?}", region.level);
    assert_eq!(d.settings["alpha"], search.alpha);
}

/// A decay search's probes are solved without τ ≤ 1 (theory.md §10). Past α* = 3 the required
/// step does not fit: the input bound gives k ≤ ū/X^½ and the decay k > 1 + α, so
/// τ = (s(1 + α)/ū)² > 1, and the probe's dual point with the multiplier of τ ≤ 1 is the
/// Farkas certificate of the failing end, checked on the design's SDP, on both solvers.
#[test]
fn the_failing_end_of_a_decay_search_is_proved_by_the_relaxed_answer_on_both_solvers() {
    let src = fast_search();
    let s = spec::parse(Path::new("inline.toml"), &src).unwrap();
    for solver in [&ClarabelSolver::default() as &dyn SdpSolver, &AutoSolver::default()] {
        let r = synth::run(&s, &[], solver).unwrap();
        let d = design(&r, "fast");
        let search = d.constraints.as_ref().unwrap().decay_search.as_ref().unwrap();
        let end = search.failing_end.as_ref().expect("a checked failing end");
        assert!(end.certified(), "{}: {end:?}", solver.name());
        assert!(search.bracket[1] >= 3.0 - 1e-9, "{:?}", search.bracket);
        // τ at the verified end: the step fits, just
        let tau = d.constraints.as_ref().unwrap().tau.unwrap();
        assert!((0.99..=1.0).contains(&tau), "{}: tau = {tau}", solver.name());
    }
}

/// The decay search on the default solver (probes take tsfc-ipm's infeasibility claims)
/// finds the rate the reference solver finds, and a fast path whose claims are all wrong
/// cannot move it: the confirmation of the bracket's failing end catches the first wrong
/// claim it reports, and the search runs again on the full solver.
#[test]
fn fast_probes_of_the_decay_search_do_not_change_its_answer() {
    let src = fast_search();
    let s = spec::parse(Path::new("inline.toml"), &src).unwrap();
    let search = |solver: &dyn SdpSolver| {
        let r = synth::run(&s, &[], solver).unwrap();
        let d = design(&r, "fast");
        assert_eq!(d.verdict, Verdict::Feasible);
        d.constraints.as_ref().unwrap().decay_search.clone().unwrap()
    };
    let reference = search(&ClarabelSolver::default());
    for (name, found) in [
        ("auto", search(&AutoSolver::default())),
        (
            "claims-infeasible",
            search(&ClaimsInfeasible(ClarabelSolver::default())),
        ),
    ] {
        assert!(
            (found.alpha - reference.alpha).abs() <= 1e-3 * reference.alpha,
            "{name}: alpha {} against {}",
            found.alpha,
            reference.alpha
        );
        assert!(
            found.bracket[1] >= 3.0 - 1e-9,
            "{name}: the failing end {:?}",
            found.bracket
        );
    }
}

/// Maximizing the certified step with the ellipsoid inside the face |x| ≤ 1: the optimum is
/// X = 1 (the ellipsoid touches the face), the step is 1 = 1/√τ, and the input bound holds.
#[test]
fn the_largest_step_touches_the_premise_face() {
    let src = format!(
        "{SCALAR}\n[designs.widest]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\nbox = true\ninput_bounds = [[-2, 2]]\nmaximize_step = \"x\"\n"
    );
    let r = run(&src);
    let d = design(&r, "widest");
    assert_eq!(d.verdict, Verdict::Feasible);
    let x = lyapunov_x(d)[0][0];
    assert!((x - 1.0).abs() < 1e-5, "X = {x}, expected the face 1");
    let tau = d.constraints.as_ref().unwrap().tau.unwrap();
    assert!((1.0 / tau.sqrt() - 1.0).abs() < 1e-4, "tau = {tau}");
    let k = gain(d, 0)[0];
    assert!(
        k > 1.0 && k <= 2.0 + 1e-6,
        "K = {k}: stabilizes a = 1 and respects |u| <= 2"
    );
}

/// A 2-state plant with a drag premise on the velocity, `x2' = −0.1 v x2 + u`, v = x2 in
/// [-1, 1]: the largest certified position step is set by the velocity face, which the
/// ellipsoid touches (max |e2| on E = 1), and the region says the premise binds.
#[test]
fn a_two_state_ellipsoid_touches_the_velocity_face() {
    let src = r#"
[signals]
states = ["x1", "x2"]
inputs = ["u"]
[subsystems.s]
states = ["x1", "x2"]
inputs = ["u"]
premises = [{ name = "v", expr = "x2", bounds = [-1, 1] }]
A = [[0, 1], [0, "-0.1*v"]]
B = [[0], [1]]
[designs.wide]
subsystem = "s"
theorem = "tanaka-wang"
box = true
input_bounds = [[-1, 1]]
maximize_step = "x1"
"#;
    let r = run(src);
    let d = design(&r, "wide");
    assert_eq!(d.verdict, Verdict::Feasible);
    let x = lyapunov_x(d);
    assert!(
        (x[1][1].sqrt() - 1.0).abs() < 1e-3,
        "max |e2| on E = {}",
        x[1][1].sqrt()
    );
    let region = d.certified_region.as_ref().unwrap();
    assert!(
        region.binding.as_ref().unwrap().contains("premise v"),
        "{:?}",
        region.binding
    );
    let step = region.steps.iter().find(|s| s.state == "x1").unwrap();
    let tau = d.constraints.as_ref().unwrap().tau.unwrap();
    // The region's certified step (computed from the premises, not the design) covers the
    // design's 1/sqrt(tau) to the level's tolerance.
    assert!(
        step.max_step.unwrap() >= 0.999 / tau.sqrt(),
        "{step:?} vs {}",
        1.0 / tau.sqrt()
    );
}

fn corrupted(d: &DesignResult, file: &ResultsFile, edit: impl Fn(&mut DesignResult)) -> Vec<String> {
    let mut d = d.clone();
    edit(&mut d);
    let check = reverify(&d, file).unwrap();
    assert!(!check.passed, "the edit was not caught");
    check.failures
}

/// A verified results entry passes `reverify`; raising a gain, shrinking a face or enlarging
/// a required step in the file is rejected with the limit named.
#[test]
fn the_verifier_rejects_edited_limits() {
    let src = format!(
        "{SCALAR}\n[designs.b]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\nbox = true\ninput_bounds = [[-2, 2]]\nsteps = {{ x = 0.5 }}\n"
    );
    let r = run(&src);
    let d = design(&r, "b");
    assert!(reverify(d, &r).unwrap().passed);
    let f = corrupted(d, &r, |d| {
        let k = d.rules[0].k.as_mut().unwrap();
        k[0][0] *= 1.6;
    });
    assert!(f.iter().any(|m| m.contains("max |u1|")), "{f:#?}");
    let f = corrupted(d, &r, |d| {
        d.constraints.as_mut().unwrap().faces[0].bounds = [-0.1, 0.1];
    });
    assert!(f.iter().any(|m| m.contains("premise face")), "{f:#?}");
    let f = corrupted(d, &r, |d| d.constraints.as_mut().unwrap().steps[0].size = 5.0);
    assert!(f.iter().any(|m| m.contains("required error")), "{f:#?}");
    let f = corrupted(d, &r, |d| {
        d.constraints.as_mut().unwrap().input_bounds[0].bounds = [-0.01, 0.01]
    });
    assert!(f.iter().any(|m| m.contains("max |u1|")), "{f:#?}");
}

/// Ill-posed constrained designs are refused at load, naming the key.
#[test]
fn ill_posed_constraints_are_spec_errors() {
    let with = |extra: &str| format!("{SCALAR}\n[designs.d]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\n{extra}\n");
    let e = spec_error(&with("decay_search = true"));
    assert!(
        e.contains("designs.d.decay_search") && e.contains("needs input_bounds"),
        "{e}"
    );
    // without a required step the rate is unbounded but for the strictness margin
    let e = spec_error(&with(
        "decay_search = true\nbox = true\ninput_bounds = [[-2, 2]]\nmaximize_step = \"x\"",
    ));
    assert!(e.contains("designs.d.decay_search") && e.contains("needs steps"), "{e}");
    let e = spec_error(&with("input_bounds = [[-2, 2]]"));
    assert!(e.contains("needs steps") && e.contains("maximize_step"), "{e}");
    let e = spec_error(&with("feedforward = [1]"));
    assert!(e.contains("designs.d.feedforward"), "{e}");
    let e = spec_error(&with("input_bounds = [[1, 2]]\nsteps = { x = 0.1 }"));
    assert!(e.contains("feedforward 0 must lie strictly inside"), "{e}");
    let e = spec_error(&with("maximize_step = \"y\""));
    assert!(
        e.contains("designs.d.maximize_step") && e.contains("unknown state 'y'"),
        "{e}"
    );
    let e = spec_error(&with("steps = { x = -1 }"));
    assert!(e.contains("designs.d.steps.x"), "{e}");
    let e = spec_error(&with("input_bounds = [[-2, 2]]\nsteps = { x = 1e-200 }"));
    assert!(
        e.contains("designs.d.steps.x") && e.contains("below the magnitude"),
        "{e}"
    );
    let e = spec_error(&with(
        "alpha = 1\ndecay_search = true\ninput_bounds = [[-2, 2]]\nsteps = { x = 0.1 }",
    ));
    assert!(e.contains("not both"), "{e}");
    // A premise that is a nonlinear function of the state needs a declared box.
    let nonlinear = SCALAR.replace("expr = \"x\", bounds = [-1, 1]", "expr = \"x^2\", bounds = [0, 1]");
    let e = spec_error(&format!(
        "{nonlinear}\n[designs.d]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\nbox = true\nmaximize_step = \"x\"\n"
    ));
    assert!(e.contains("designs.d.box") && e.contains("declare a box"), "{e}");
    // A face that does not contain the regulation point.
    let off = SCALAR.replace("bounds = [-1, 1]", "bounds = [0.5, 1]");
    let e = spec_error(&format!(
        "{off}\n[designs.d]\nsubsystem = \"s\"\ntheorem = \"tanaka-wang\"\nbox = true\nmaximize_step = \"x\"\n"
    ));
    assert!(e.contains("does not contain the regulation point"), "{e}");
}

/// Theorem 3 takes the same constraints; its disk blocks use the relative margin.
#[test]
fn a_constrained_d_region_design_verifies_within_its_bound() {
    let src = format!(
        "{SCALAR}\n[designs.dr]\nsubsystem = \"s\"\ntheorem = \"d-region\"\ncenter = -3\nradius = 2\ninput_bounds = [[-3, 3]]\nsteps = {{ x = 0.5 }}\n"
    );
    let r = run(&src);
    let d = design(&r, "dr");
    assert_eq!(d.verdict, Verdict::Feasible, "{:?}", d.warnings);
    let v = d.verification.as_ref().unwrap();
    assert!(v.bounds.iter().all(|b| b.passed) && !v.bounds.is_empty());
    assert!(v.region.as_ref().unwrap().local_poles_inside);
    // s = 0.5 with the poles in [-5, -1] needs k ≥ 2 (rule a = 1): peak k·√X ≤ 3 holds.
    let k = gain(d, 0)[0];
    assert!((2.0..=6.0).contains(&k), "K = {k}");
}

fn max_abs_gain(d: &DesignResult) -> f64 {
    d.rules
        .iter()
        .flat_map(|r| r.k.as_ref().unwrap().iter().flatten())
        .fold(0.0, |m: f64, v| m.max(v.abs()))
}

/// The pendulum (Wang, Tanaka & Griffin 1996): the unbounded Tanaka–Wang gains are ~5e5, the
/// ±2000 N design's stay below 2e3, its peak force on its certified set is the bound, and the
/// certified release angle from rest covers the example's 60°.
#[test]
fn the_input_bounded_pendulum_design_has_modest_gains_and_certifies_sixty_degrees() {
    let src = std::fs::read_to_string("examples/pendulum.toml").unwrap();
    let r = run(&src);
    let (free, bounded) = (design(&r, "tw"), design(&r, "tw_bounded"));
    assert_eq!(bounded.verdict, Verdict::Feasible);
    let (kf, kb) = (max_abs_gain(free), max_abs_gain(bounded));
    assert!(kf > 1e5 && kb < 2e3, "max |K|: unbounded {kf:.3e}, bounded {kb:.3e}");
    let region = bounded.certified_region.as_ref().unwrap();
    let peak = region.peak_inputs[0].peak.unwrap();
    assert!(peak <= 2000.0 * (1.0 + 1e-6), "peak force {peak}");
    let release = region.initial_errors.iter().find(|e| e.state == "x1").unwrap();
    assert!(
        release.max_abs.unwrap() >= std::f64::consts::FRAC_PI_3,
        "certified release angle {:?}",
        release.max_abs
    );
}

/// `x(k+1) = (1.5 + 0.1 z) x + u` (Euler, T = 1), Theorem 4 with λ = 1, |u| ≤ ū on the
/// ellipsoid and the step s = 0.5 required in it: for a scalar the slack bound
/// `U + U' − Q ⪯ U² / Q` is tight, so the conditions are exactly |a_i − k| < 1 at both
/// vertices with k ≤ ū / s.
fn discrete_scalar(u_max: f64) -> String {
    format!(
        r#"
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
time = "discrete"
period = 1
discretization = "euler"
states = ["x"]
inputs = ["u"]
premises = [{{ name = "z", expr = "x", bounds = [-1, 1] }}]
A = [["0.5 + 0.1*z"]]
B = [[1]]
[designs.d]
subsystem = "s"
theorem = "klug-pdlf"
input_bounds = [[-{u_max}, {u_max}]]
steps = {{ x = 0.5 }}
"#
    )
}

#[test]
fn theorem4_with_an_input_bound_has_the_hand_computed_boundary() {
    // With z in [-1, 1] the vertices are a = 1.4 and 1.6: k in (0.6, 2.4) and k <= 2 u_max
    // (s = 0.5): feasible iff 2 u_max > 0.6, i.e. u_max > 0.3.
    let ok = run(&discrete_scalar(0.31));
    assert_eq!(design(&ok, "d").verdict, Verdict::Feasible);
    let no = run(&discrete_scalar(0.27));
    assert_ne!(design(&no, "d").verdict, Verdict::Feasible);
    let d = design(&ok, "d");
    let v = d.verification.as_ref().unwrap();
    assert!(v.bounds.iter().any(|b| b.label.contains("max |u1|")) && v.bounds.iter().all(|b| b.passed));
    // Edited limits are rejected from the file.
    assert!(reverify(d, &ok).unwrap().passed);
    let f = corrupted(d, &ok, |d| {
        let k = d.rules[0].k.as_mut().unwrap();
        k[0][0] *= 1.3;
    });
    assert!(f.iter().any(|m| m.contains("max |u1|")), "{f:#?}");
    let f = corrupted(d, &ok, |d| d.constraints.as_mut().unwrap().steps[0].size = 2.0);
    assert!(f.iter().any(|m| m.contains("required error")), "{f:#?}");
}

/// Feng MPC with `box = true` (theory.md §10): the premise face |x| ≤ 1 becomes the state
/// bound |x(k+1)| ≤ 1 on the invariant ellipsoid, checked by the verifier for every rule and
/// every pair of the blended closed loop (B depends on the premise here, so the pairs differ
/// from the rules); an edited bound in the results file is rejected.
#[test]
fn an_mpc_with_the_box_bounds_the_next_state_on_every_blend() {
    let src = r#"
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
time = "discrete"
period = 1
discretization = "euler"
states = ["x"]
inputs = ["u"]
premises = [{ name = "z", expr = "x", bounds = [-1, 1] }]
A = [["0.5 + 0.1*z"]]
B = [["1 + 0.5*z"]]
[designs.m]
subsystem = "s"
theorem = "feng-mpc"
x0 = [0.9]
Q = [[1]]
R = [[1]]
box = true
"#;
    let r = run(src);
    let d = design(&r, "m");
    assert_eq!(d.verdict, Verdict::Feasible);
    assert_eq!(d.mpc.as_ref().unwrap().output_bounds["x"], 1.0);
    let v = d.verification.as_ref().unwrap();
    let labels: Vec<&str> = v.bounds.iter().map(|b| b.label.as_str()).collect();
    for want in [
        "rule 1: max |x(k+1)|",
        "rule 2: max |x(k+1)|",
        "pair (1, 2): max |x(k+1)|",
    ] {
        assert!(labels.iter().any(|l| l.starts_with(want)), "{want} in {labels:?}");
    }
    let next: Vec<_> = v.bounds.iter().filter(|b| b.label.contains("max |x(k+1)|")).collect();
    assert!(next.iter().all(|b| b.passed && b.peak <= 1.0 + 1e-6), "{next:?}");
    assert!(reverify(d, &r).unwrap().passed);
    let f = corrupted(d, &r, |d| {
        d.mpc.as_mut().unwrap().output_bounds.insert("x".into(), 0.05);
    });
    assert!(f.iter().any(|m| m.contains("max |x(k+1)|")), "{f:#?}");
}

/// Feng MPC whose box bound is active at its optimum (theory.md §10): a two-state model whose
/// premise x1 ∈ [−1, 1] bounds |x1(k+1)| ≤ 1 on the invariant ellipsoid. From x0 = (0.37,
/// 0.37) the unconstrained optimum would leave the box, so the bound costs: γ rises (57.9 →
/// 74.1 measured) and the peak equals the bound up to the SDP's tightening (1e-5 relative).
/// The design verifies; a bound edited just below the peak is rejected.
#[test]
fn an_mpc_box_bound_active_at_its_optimum_is_met_and_verified() {
    let src = |boxed: bool| {
        format!(
            r#"
[signals]
states = ["x1", "x2"]
inputs = ["u"]
[subsystems.s]
time = "discrete"
period = 1
discretization = "euler"
states = ["x1", "x2"]
inputs = ["u"]
premises = [{{ name = "z", expr = "x1", bounds = [-1, 1] }}]
A = [[1, 0.5], ["0.1*z", 1]]
B = [[0], ["1 + 0.2*z"]]
[designs.m]
subsystem = "s"
theorem = "feng-mpc"
x0 = [0.37, 0.37]
Q = [[1, 0], [0, 1]]
R = [[1]]
box = {boxed}
"#
        )
    };
    let gamma = |d: &DesignResult| d.mpc.as_ref().unwrap().gamma;
    let free = run(&src(false));
    let boxed = run(&src(true));
    let (f, b) = (design(&free, "m"), design(&boxed, "m"));
    assert_eq!(b.verdict, Verdict::Feasible);
    assert!(
        gamma(b) > 1.2 * gamma(f),
        "the bound is active: {} vs {}",
        gamma(b),
        gamma(f)
    );
    let v = b.verification.as_ref().unwrap();
    let peaks: Vec<f64> = v
        .bounds
        .iter()
        .filter(|c| c.label.contains("max |x1(k+1)|"))
        .map(|c| c.peak)
        .collect();
    let peak = peaks.iter().copied().fold(0.0, f64::max);
    assert!(peaks.len() == 3 && (1.0 - 2e-5..=1.0).contains(&peak), "{peaks:?}");
    assert!(reverify(b, &boxed).unwrap().passed);
    let f = corrupted(b, &boxed, |d| {
        d.mpc.as_mut().unwrap().output_bounds.insert("x1".into(), 0.9999);
    });
    assert!(f.iter().any(|m| m.contains("max |x1(k+1)|")), "{f:#?}");
}
