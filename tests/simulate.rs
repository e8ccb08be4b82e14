//! tsfc simulate / validate: integrator accuracy, the sampled-data loop against the exact
//! recursion, divergence detection, online MPC fallback, validate, and the CLI outputs.
use assert_cmd::Command;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::lmi::{Factorization, LmiProblem, SdpSolution, SdpSolver, SolverStatus};
use tsfc::sim::{self, validate};
use tsfc::spec;

fn load(src: &str) -> spec::Spec {
    spec::parse(Path::new("test.toml"), src).unwrap()
}

fn col(run: &sim::RunOutput, name: &str) -> Vec<f64> {
    let k = run
        .columns
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    run.rows.iter().map(|r| r[k]).collect()
}

/// Scalar integrator x' = b u (b = 2), Theorem 4 design at T = 0.1, plus an explicit plant
/// x' = −2 x + 1 for the integrator check.
const SCALAR: &str = r#"
[parameters]
b = 2.0
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
time = "discrete"
period = 0.1
discretization = "zoh"
states = ["x"]
inputs = ["u"]
A = [[0]]
B = [["b"]]
[designs.d]
subsystem = "s"
theorem = "klug-pdlf"
lambda = 0.5
common_q = true
[plants.decay]
states = ["x", "y"]
dynamics = { x = "b*u", y = "-2*y + 1" }
[scenarios.closed_form]
duration = 2
plant = "decay"
initial = { y = 3 }
output_step = 0.05
[[scenarios.closed_form.runs]]
label = "open"
designs = ["d"]
[scenarios.loop]
duration = 12
divergence = 100
plant = ["s"]
initial = { x = 1 }
output_step = 0.1
[[scenarios.loop.runs]]
label = "own-period"
designs = ["d"]
[[scenarios.loop.runs]]
label = "too-slow"
designs = ["d"]
periods = { d = 1.2 }
"#;

#[test]
fn every_integrator_matches_the_closed_form_solution_to_its_tolerance() {
    // y' = −2y + 1, y(0) = 3: y = 1/2 + (5/2) e^{−2t} (decoupled from the loop on x).
    use tsfc::spec::IntegratorChoice::*;
    let spec = load(SCALAR);
    let base = sim::find_scenario(&spec, Some("closed_form")).unwrap();
    for (method, rtol, bound) in [
        (Rk4, 1e-6, 1e-11),
        (Tsit45, 1e-6, 1e-5),
        (Tsit45, 1e-10, 1e-9),
        (Esdirk34, 1e-8, 1e-6),
        (Esdirk34, 1e-10, 1e-8),
    ] {
        let mut sc = base.clone();
        sc.integration.method = method;
        sc.integration.rtol = rtol;
        sc.integration.atol = rtol * 1e-3;
        let r = sim::simulate(&spec, &sc, &ClarabelSolver::default()).unwrap();
        let run = &r.runs[0];
        let (t, y) = (col(run, "t"), col(run, "y"));
        assert_eq!(t.len(), 41);
        let worst = t
            .iter()
            .zip(&y)
            .map(|(t, y)| (y - (0.5 + 2.5 * (-2.0 * t).exp())).abs())
            .fold(0.0, f64::max);
        assert!(worst < bound, "{method:?} rtol {rtol:e}: max error {worst:e}");
        assert_eq!(run.integration.method.name(), format!("{method:?}").to_lowercase());
        assert_eq!(run.integration.max_local_error.is_some(), method == Rk4);
        assert!(run.diverged_at.is_none());
    }
}

#[test]
fn sampled_loop_equals_the_exact_recursion_and_a_slow_period_diverges() {
    let spec = load(SCALAR);
    let sc = sim::find_scenario(&spec, Some("loop")).unwrap();
    let r = sim::simulate(&spec, sc, &ClarabelSolver::default()).unwrap();
    // The gain the loop applied: u(0) = −K x(0) with x(0) = 1.
    let own = &r.runs[0];
    let k = -col(own, "cmd.u")[0];
    assert!(k > 0.0);
    // ZOH of x' = 2u over T: x(k+1) = (1 − 2 T K) x(k), at every sample instant.
    let x: Vec<f64> = col(own, "x").into_iter().take(31).collect();
    for (i, xi) in x.iter().enumerate() {
        let exact = (1.0 - 2.0 * 0.1 * k).powi(i as i32);
        assert!((xi - exact).abs() < 1e-9, "sample {i}: {xi} vs {exact}");
    }
    assert!(own.diverged_at.is_none());
    assert!(x.last().unwrap().abs() < 1e-3, "the stable loop converges");
    // The same gain held for 1.2 s: pole 1 − 2.4 K, unstable when K > 2/2.4.
    let slow = &r.runs[1];
    assert_eq!(slow.controllers[0].period, Some(1.2));
    if (1.0 - 2.4 * k).abs() > 1.0 {
        let xs = col(slow, "x");
        assert!(xs.last().unwrap().abs() > 1.0, "grows: {:?}", xs.last());
        assert!(slow.diverged_at.is_some(), "flagged as diverged");
    } else {
        panic!("test setup: K = {k} does not destabilize at 1.2 s");
    }
}

/// The double integrator p' = v, v' = u as a discrete (ZOH, 0.1 s) subsystem; designs and
/// scenarios follow.
const DI: &str = r#"
[signals]
states = ["p", "v"]
inputs = ["u"]
[subsystems.di]
time = "discrete"
period = 0.1
discretization = "zoh"
states = ["p", "v"]
inputs = ["u"]
A = [[0, 1], [0, 0]]
B = [[0], [1]]
"#;

/// Theorem 4 design; the RK4 loop at the samples must equal x(k+1) = (A_d − B_d K) x(k) with
/// the exact A_d, B_d.
const DOUBLE: &str = r#"
[designs.d]
subsystem = "di"
theorem = "klug-pdlf"
lambda = 0.8
common_q = true
[scenarios.s]
duration = 2
plant = ["di"]
initial = { p = 1, v = -0.5 }
output_step = 0.1
[[scenarios.s.runs]]
label = "zoh"
designs = ["d"]
"#;

#[test]
fn double_integrator_hybrid_loop_matches_the_discrete_recursion() {
    let spec = load(&format!("{DI}{DOUBLE}"));
    let r = sim::simulate(&spec, &spec.scenarios[0], &ClarabelSolver::default()).unwrap();
    let run = &r.runs[0];
    let (p, v, u) = (col(run, "p"), col(run, "v"), col(run, "cmd.u"));
    // Recover K from the first two samples' commands (u = −K x is linear in x).
    let t = 0.1;
    let mut x = [1.0, -0.5];
    // K from u(0) and u(1) with the recursion's own state: solve the 2x2 system.
    let x1 = [p[1], v[1]];
    let det = x[0] * x1[1] - x[1] * x1[0];
    let k0 = -(u[0] * x1[1] - u[1] * x[1]) / det;
    let k1 = -(x[0] * u[1] - x1[0] * u[0]) / det;
    for i in 0..p.len() {
        assert!(
            (p[i] - x[0]).abs() < 1e-9 && (v[i] - x[1]).abs() < 1e-9,
            "sample {i}: ({}, {}) vs {x:?}",
            p[i],
            v[i]
        );
        let uk = -(k0 * x[0] + k1 * x[1]);
        assert!((u[i] - uk).abs() < 1e-9);
        x = [x[0] + t * x[1] + 0.5 * t * t * uk, x[1] + t * uk];
    }
}

/// Fails (claims infeasibility) on calls `from..from + count`, otherwise Clarabel.
struct FlakySolver {
    calls: AtomicUsize,
    from: usize,
    count: usize,
}

impl SdpSolver for FlakySolver {
    fn name(&self) -> &str {
        "flaky"
    }
    fn factorization(&self) -> Factorization {
        Factorization::Faer
    }
    fn solve(&self, p: &LmiProblem) -> tsfc::Result<SdpSolution> {
        let c = self.calls.fetch_add(1, Ordering::SeqCst);
        if c >= self.from && c < self.from + self.count {
            return Ok(SdpSolution {
                status: SolverStatus::PrimalInfeasible,
                x: vec![0.0; p.n_scalars()],
                objective: f64::NAN,
                iterations: 0,
                solve_time_s: 0.0,
                dual: None,
            });
        }
        ClarabelSolver::default().solve(p)
    }
}

const MPC: &str = r#"
[designs.m]
subsystem = "di"
theorem = "feng-mpc"
x0 = [1, 0]
Q = [1, 1]
R = [1]
input_bounds = [[-2, 2]]
[scenarios.s]
duration = 2
plant = ["di"]
initial = { p = 1 }
references = { p = [[1, 0.5]] }
[[scenarios.s.runs]]
label = "online"
designs = ["m"]
online = true
online_solver = "clarabel"
"#;

#[test]
fn online_mpc_falls_back_to_the_last_verified_gains_and_keeps_going() {
    let spec = load(&format!("{DI}{MPC}"));
    let sc = &spec.scenarios[0];
    // Call 0 is the offline synthesis; online steps 3, 4, 5 fail.
    let flaky = FlakySolver {
        calls: AtomicUsize::new(0),
        from: 4,
        count: 3,
    };
    let r = sim::simulate(&spec, sc, &flaky).unwrap();
    let run = &r.runs[0];
    let c = &run.controllers[0];
    assert!(c.online);
    assert_eq!(c.samples, 21);
    assert_eq!(c.mpc_solves, 21);
    assert_eq!(c.mpc_fallbacks, 3);
    assert_eq!(run.metrics.mpc_fallbacks, 3);
    assert!(run.diverged_at.is_none());
    let fb = col(run, "mpc_fallback");
    assert_eq!(fb.iter().filter(|&&f| f > 0.5).count(), 3);
    // The bound |u| ≤ 2 holds for every applied input.
    assert!(col(run, "cmd.u").iter().all(|u| u.abs() <= 2.0 + 1e-9));
    // It tracks the step to p = 0.5 anyway.
    assert!((col(run, "p").last().unwrap() - 0.5).abs() < 0.05);
}

#[test]
fn validate_agrees_to_round_off_inside_the_bounds_and_flags_leaving_them() {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let o = validate::ValidateOptions {
        input_amp: 0.05,
        ..Default::default()
    };
    let r = validate::validate(&spec, &[], &o).unwrap();
    assert!(!r.subsystems.is_empty());
    for v in &r.subsystems {
        assert!(v.max_error_inside < 1e-12, "{}: {:e}", v.subsystem, v.max_error_inside);
    }
    // The thesis's small continuous box is left quickly; after that the TS model differs.
    let att = r.subsystems.iter().find(|v| v.subsystem == "attitude").unwrap();
    let (_, t) = att.left_bounds.as_ref().expect("leaves the box");
    assert!(*t < 2.0 && att.time_inside > 0.0);
    assert!(att.max_error_after.unwrap() > 1e-9);
    // It left before the minimum compared time (0.2 s): round-off agreement over 0.197 s is
    // not enough to pass; every other subsystem stayed inside.
    assert!(!att.passed && att.reason.as_deref().unwrap().contains("compared inside the bounds"));
    assert!(
        r.subsystems
            .iter()
            .filter(|v| v.subsystem != "attitude")
            .all(|v| v.passed)
    );
    let shorter = validate::ValidateOptions { min_time: 0.1, ..o };
    let r = validate::validate(&spec, &["attitude".to_string()], &shorter).unwrap();
    assert!(r.subsystems[0].passed, "{:?}", r.subsystems[0].reason);
}

const NOT_AFFINE: &str = r#"
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
states = ["x"]
inputs = ["u"]
premises = [{ name = "x", bounds = [-1, 1] }]
A = [["x*x"]]
B = [[1]]
"#;

#[test]
fn validate_exits_1_on_a_model_that_is_not_multi_affine() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, NOT_AFFINE).unwrap();
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["validate", p.to_str().unwrap(), "--input-amp", "0.5"])
        .assert()
        .code(1)
        .stdout(predicates::str::contains("MISMATCH"));
}

#[test]
fn cli_simulate_writes_parseable_outputs_and_tracks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let a = Command::cargo_bin("tsfc")
        .unwrap()
        .args([
            "simulate",
            "specs/quad.toml",
            "--scenario",
            "continuous_ideal",
            "--run",
            "d-region",
            "--out",
            out.to_str().unwrap(),
        ])
        .assert()
        .code(0);
    let stdout = String::from_utf8(a.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("outside the premise bounds"), "{stdout}");
    // CSV: a header and rows of numbers with the same width.
    let csv = std::fs::read_to_string(out.join("timeseries_d-region.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(header.contains(&"phi") && header.contains(&"ref.phi") && header.contains(&"attitude_dr.h1"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap_or(f64::NAN)).collect())
        .collect();
    assert_eq!(rows.len(), 2001);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    // Tracking at the end: roll and yaw at their references (0 and -0.3), hover at z = -4.
    let last = rows.last().unwrap();
    let at = |n: &str| last[header.iter().position(|h| *h == n).unwrap()];
    assert!(at("phi").abs() < 1e-3 && (at("psi") + 0.3).abs() < 1e-3 && (at("z") + 4.0).abs() < 1e-2);
    // Memberships sum to one.
    let hs: Vec<usize> = (1..=8)
        .map(|i| header.iter().position(|h| *h == format!("attitude_dr.h{i}")).unwrap())
        .collect();
    assert!(
        rows.iter()
            .all(|r| (hs.iter().map(|&k| r[k]).sum::<f64>() - 1.0).abs() < 1e-12)
    );
    for svg in ["tracking.svg", "inputs.svg", "memberships_d-region.svg"] {
        let s = std::fs::read_to_string(out.join(svg)).unwrap();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"), "{svg}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["runs"][0]["label"], "d-region");
    assert!(summary["runs"][0]["diverged_at"].is_null());
    assert!(
        std::fs::read_to_string(out.join("metrics.csv"))
            .unwrap()
            .lines()
            .count()
            > 1
    );
}

#[test]
fn cli_simulate_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.toml");
    std::fs::write(&p, SCALAR).unwrap();
    // A diverging run → 1.
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["simulate", p.to_str().unwrap(), "--scenario", "loop"])
        .assert()
        .code(1)
        .stdout(predicates::str::contains("DIVERGED").or(predicates::str::contains("bounded")));
    // Unknown scenario / run → 2.
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["simulate", p.to_str().unwrap(), "--scenario", "nope"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("no scenario 'nope'"));
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["simulate", p.to_str().unwrap(), "--scenario", "loop", "--run", "x"])
        .assert()
        .code(2);
    // Spec errors in a scenario name the key.
    let bad = SCALAR.replace("periods = { d = 1.2 }", "periods = { d = -1 }");
    std::fs::write(&p, bad).unwrap();
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["simulate", p.to_str().unwrap(), "--scenario", "loop"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("scenarios.loop.runs[1].periods.d"));
}

use predicates::prelude::PredicateBooleanExt;

/// Integrator x' = u with integral action and |u| ≤ 0.3: without anti-windup the integral
/// winds up during the saturated rise and overshoots far more than with it.
const WINDUP: &str = r#"
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
states = ["x"]
inputs = ["u"]
A = [[0]]
B = [[1]]
integral = { outputs = ["x"] }
[designs.d]
subsystem = "s"
theorem = "d-region"
center = -2.0
radius = 1.0
[scenarios.plain]
duration = 30
plant = ["s"]
input_limits = { u = [-0.3, 0.3] }
references = { x = [[0, 2]] }
[[scenarios.plain.runs]]
label = "r"
designs = ["d"]
[scenarios.aw]
duration = 30
plant = ["s"]
input_limits = { u = [-0.3, 0.3] }
anti_windup = true
references = { x = [[0, 2]] }
[[scenarios.aw.runs]]
label = "r"
designs = ["d"]
"#;

#[test]
fn anti_windup_holds_the_integrator_while_saturated() {
    let spec = load(WINDUP);
    let run = |name: &str| {
        let sc = sim::find_scenario(&spec, Some(name)).unwrap();
        sim::simulate(&spec, sc, &ClarabelSolver::default())
            .unwrap()
            .runs
            .remove(0)
    };
    let (plain, aw) = (run("plain"), run("aw"));
    let os = |r: &sim::RunOutput| r.metrics.steps[0].overshoot_pct.expect("a step from rest");
    assert!(plain.metrics.saturation_time > 5.0, "the rise is saturated");
    assert!(
        os(&plain) > 2.0 * os(&aw) + 5.0,
        "overshoot {} vs {}",
        os(&plain),
        os(&aw)
    );
    // Both settle at the reference (integral action), the anti-windup one sooner.
    assert!(aw.metrics.steps[0].final_error.abs() < 1e-3);
    assert!(aw.metrics.steps[0].settling_time.unwrap() < plain.metrics.steps[0].settling_time.unwrap_or(f64::INFINITY));
}

/// With the default `online_solver = "ipm"` the online steps go to tsfc's warm-started
/// interior-point solver: a simulation solver that fails every online call is never needed
/// (no re-solves, no fallbacks), and the closed loop matches the all-Clarabel run.
#[test]
fn online_mpc_runs_on_the_interior_point_solver_and_matches_clarabel() {
    let spec_clarabel = load(&format!("{DI}{MPC}"));
    let spec_ipm = load(&format!("{DI}{}", MPC.replace("online_solver = \"clarabel\"\n", "")));
    let reference = sim::simulate(&spec_clarabel, &spec_clarabel.scenarios[0], &ClarabelSolver::default()).unwrap();
    // Call 0 is the offline synthesis; every later call fails.
    let flaky = FlakySolver {
        calls: AtomicUsize::new(0),
        from: 1,
        count: usize::MAX / 2,
    };
    let r = sim::simulate(&spec_ipm, &spec_ipm.scenarios[0], &flaky).unwrap();
    let (run, c) = (&r.runs[0], &r.runs[0].controllers[0]);
    assert_eq!(c.mpc_solves, 21);
    assert_eq!((c.mpc_retries, c.mpc_fallbacks), (0, 0));
    assert_eq!(
        flaky.calls.load(Ordering::SeqCst),
        1,
        "only the offline synthesis used the simulation's solver"
    );
    let (p_ipm, p_ref) = (col(run, "p"), col(&reference.runs[0], "p"));
    let worst = p_ipm.iter().zip(&p_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-4, "trajectories differ by {worst}");
    assert!(col(run, "cmd.u").iter().all(|u| u.abs() <= 2.0 + 1e-9));
}

#[test]
fn online_solver_key_is_checked() {
    let bad = MPC.replace("online_solver = \"clarabel\"", "online_solver = \"gurobi\"");
    let err = spec::parse(Path::new("t.toml"), &format!("{DI}{bad}"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("scenarios.s.runs") && err.contains("online_solver") && err.contains("gurobi"),
        "{err}"
    );
    let offline = MPC.replace("online = true\n", "");
    let err = spec::parse(Path::new("t.toml"), &format!("{DI}{offline}"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("online_solver") && err.contains("online = true"), "{err}");
}

/// Van der Pol (examples/minimal_continuous.toml) with the subsystem as the plant: the TS
/// model is exact while x1² ≤ 4.
const VDP: &str = r#"
[parameters]
mu = 1.0
[signals]
states = ["x1", "x2"]
inputs = ["u"]
[subsystems.oscillator]
states = ["x1", "x2"]
inputs = ["u"]
premises = [{ name = "x1sq", expr = "x1^2", bounds = [0, 4] }]
A = [[0, 1], [-1, "mu*(1 - x1sq)"]]
B = [[0], [1]]
[designs.tw]
subsystem = "oscillator"
theorem = "tanaka-wang"
[scenarios.start]
duration = 6
plant = ["oscillator"]
initial = { x1 = X1, x2 = 0 }
output_step = 0.01
[[scenarios.start.runs]]
label = "tw"
designs = ["tw"]
"#;

#[test]
fn a_run_started_inside_the_certified_set_stays_in_the_box_and_one_far_outside_is_not_a_bug() {
    let solver = ClarabelSolver::default();
    let results = tsfc::synthesize(&load(&VDP.replace("X1", "0")), &[], &solver).unwrap();
    let region = results.designs[0].certified_region.as_ref().unwrap();
    let (level, x_extent) = (region.level.unwrap(), region.extents[0].max_abs.unwrap());
    assert!(x_extent <= 2.0 && x_extent > 1.0, "the box |x1| <= 2 binds: {region:?}");
    let claim = tsfc::results::claim_of(&results.designs[0]).unwrap();
    let set = tsfc::region::CertifiedSet::new(&claim, region).unwrap();
    // Just inside, along x1: V = x1² P11 = 0.99 level.
    let p11 = set.value(&[1.0, 0.0]);
    let inside = (0.99 * level / p11).sqrt();
    let spec = load(&VDP.replace("X1", &format!("{inside}")));
    let report = sim::simulate(&spec, &spec.scenarios[0], &solver).unwrap();
    let run = &report.runs[0];
    let trace = &run.certificate[0];
    assert!(trace.entries[0].inside && !trace.conditional, "{trace:?}");
    assert!(
        col(run, "tw.outside").iter().all(|&o| o == 0.0),
        "left the box from inside"
    );
    assert!(trace.flag.is_none());
    // Far outside (x1 = 3: the premise starts outside its box): not certified, no flag.
    let spec = load(&VDP.replace("X1", "3"));
    let report = sim::simulate(&spec, &spec.scenarios[0], &solver).unwrap();
    let trace = &report.runs[0].certificate[0];
    assert!(!trace.entries[0].inside, "{trace:?}");
    assert!(trace.left_box_after_certified_entry.is_none() && trace.flag.is_none());
}

/// The pendulum's Tanaka–Wang gains (~5e5) make a stiff loop: `auto` integrates it with the
/// implicit method, the run is bounded, and it matches a tight-tolerance reference (the fixed
/// step RK4 of tsfc < 0.4 blew up at 10 ms and called that a divergence).
#[test]
fn the_stiff_pendulum_loop_is_bounded_and_matches_a_tight_reference() {
    let spec = tsfc::spec::load(std::path::Path::new("examples/pendulum.toml")).unwrap();
    let mut sc = sim::find_scenario(&spec, Some("from_60deg")).unwrap().clone();
    sc.runs.retain(|r| r.label == "tanaka-wang");
    let run = |rtol: f64| {
        let mut s = sc.clone();
        s.integration.rtol = rtol;
        s.integration.atol = rtol * 1e-2;
        sim::simulate(&spec, &s, &ClarabelSolver::default())
            .unwrap()
            .runs
            .remove(0)
    };
    let (normal, tight) = (run(1e-6), run(1e-11));
    assert_eq!(
        normal.integration.method,
        sim::integrator::Method::Esdirk34,
        "{}",
        normal.integration.chosen
    );
    assert!(normal.diverged_at.is_none());
    let (a, b) = (col(&normal, "x1"), col(&tight, "x1"));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-6, "differs from the reference by {worst:e}");
    // It comes up on the slow closed-loop pole: 1.047 rad to about 0.195 rad in 5 s.
    let end = *a.last().unwrap();
    assert!((0.18..0.21).contains(&end), "x1(5 s) = {end}");
}

/// Two online MPC loops sampled at the same instants solve their steps in parallel when the
/// pool has two threads; the run must be the same as on one thread, bit for bit.
#[test]
fn online_steps_due_together_give_the_same_run_on_one_thread_or_two() {
    // DI's double integrator with MPC's design m, next to a second, decoupled loop
    let design_m = &MPC[..MPC.find("[scenarios.s]").unwrap()];
    let signals = "states = [\"p\", \"v\"]\ninputs = [\"u\"]";
    assert!(DI.contains(signals));
    let widened = "states = [\"p\", \"v\", \"q\", \"w\"]\ninputs = [\"u\", \"f\"]";
    let two_loops = DI.replacen(signals, widened, 1)
        + design_m
        + r#"
[subsystems.b]
time = "discrete"
period = 0.1
discretization = "zoh"
states = ["q", "w"]
inputs = ["f"]
A = [[0, 1], [0, -0.5]]
B = [[0], [2]]
[designs.mb]
subsystem = "b"
theorem = "feng-mpc"
x0 = [1, 0]
Q = [2, 1]
R = [1]
[scenarios.s]
duration = 2
plant = ["di", "b"]
initial = { p = 1, q = -0.5 }
references = { p = [[1, 0.5]] }
[[scenarios.s.runs]]
label = "online"
designs = ["m", "mb"]
online = true
[[scenarios.s.runs]]
label = "m alone"
designs = ["m"]
online = true
"#;
    let spec = load(&two_loops);
    let run_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| sim::simulate(&spec, &spec.scenarios[0], &ClarabelSolver::default()).unwrap())
    };
    let (one, two) = (run_on(1), run_on(2));
    let (a, b) = (&one.runs[0], &two.runs[0]);
    for (c, c1) in b.controllers.iter().zip(&a.controllers) {
        assert_eq!(
            (c.mpc_solves, c.mpc_retries, c.mpc_fallbacks),
            (21, 0, 0),
            "{}",
            c.design
        );
        // every solve took at least one iteration, and the same ones on either pool
        assert!(c.mpc_iterations_total >= 21, "{}: {}", c.design, c.mpc_iterations_total);
        assert_eq!(c.mpc_iterations_total, c1.mpc_iterations_total, "{}", c.design);
    }
    assert_eq!(a.columns, b.columns);
    assert_eq!(a.rows, b.rows, "the time series differ between one thread and two");
    // Each loop's commands reach its own plant: loop m runs as it does alone (one online
    // controller, evaluated without the parallel path), and loop b brings q from -0.5 to
    // within 0.1 of 0.
    let (p_both, p_alone) = (col(b, "p"), col(&two.runs[1], "p"));
    let worst = p_both
        .iter()
        .zip(&p_alone)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "loop m differs from its run alone by {worst}");
    assert!((p_both.last().unwrap() - 0.5).abs() < 0.05);
    let q = col(b, "q");
    assert!(q.last().unwrap().abs() < 0.1, "q ends at {:?}", q.last());
}
