//! sweep-ts: analytic stability boundary, sharding, determinism, exit codes.
use assert_cmd::Command;
use std::path::Path;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::spec;
use tsfc::sweep::{self, PointVerdict, SweepConfig};

/// Integrator x' = b u, designed at T_d = 0.1 by Theorem 4. With the fixed design gain K,
/// the loop sampled at T (ZOH = Euler here) has the pole 1 − T b K: stable iff T < 2/(b K).
const INTEGRATOR: &str = r#"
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
lambda = 0.9
"#;

fn cfg(design_periods: Vec<f64>, actual_periods: Vec<f64>) -> SweepConfig {
    SweepConfig {
        design: "d".into(),
        design_periods,
        actual_periods,
        evaluation: tsfc::spec::Discretization::Zoh,
        actuator: None,
        simulate: None,
    }
}

#[test]
fn sweep_finds_the_analytic_boundary_to_grid_resolution() {
    let s = spec::parse(Path::new("integrator.toml"), INTEGRATOR).unwrap();
    let d = &tsfc::synth::run(&s, &[], &tsfc::lmi::clarabel::ClarabelSolver::default())
        .unwrap()
        .designs[0];
    let k = d.rules[0].k.as_ref().unwrap()[0][0];
    let t_star = 2.0 / (2.0 * k);
    let step = 0.01;
    let grid: Vec<f64> = (1..=150).map(|i| (i as f64 * step * 1e12).round() / 1e12).collect();
    assert!(
        t_star < *grid.last().unwrap(),
        "boundary {t_star} must be inside the grid"
    );
    let r = sweep::run(
        &s,
        &cfg(vec![0.1], grid.clone()),
        None,
        &ClarabelSolver::default(),
        &|| {},
    )
    .unwrap();
    for p in &r.points {
        let pole = 1.0 - p.t_actual * 2.0 * k;
        assert!(
            (p.rho_local.unwrap() - pole.abs()).abs() < 1e-9,
            "T {}: rho {:?} vs |1 - T b K| {}",
            p.t_actual,
            p.rho_local,
            pole.abs()
        );
        // a margin of one grid step around the boundary, where either verdict is honest
        if p.t_actual < t_star - step {
            assert_eq!(p.verdict, PointVerdict::Stable, "T = {} < T* = {t_star}", p.t_actual);
        } else if p.t_actual > t_star + step {
            assert_eq!(p.verdict, PointVerdict::Unstable, "T = {} > T* = {t_star}", p.t_actual);
        }
    }
    let last_stable = r
        .points
        .iter()
        .filter(|p| p.verdict == PointVerdict::Stable)
        .map(|p| p.t_actual)
        .fold(0.0, f64::max);
    let first_unstable = r
        .points
        .iter()
        .filter(|p| p.verdict == PointVerdict::Unstable)
        .map(|p| p.t_actual)
        .fold(f64::INFINITY, f64::min);
    assert!(
        last_stable <= t_star && first_unstable >= t_star && first_unstable - last_stable <= 2.0 * step + 1e-12,
        "switch [{last_stable}, {first_unstable}] vs T* = {t_star}"
    );
}

#[test]
fn shards_merge_to_the_unsharded_run_and_threads_do_not_change_it() {
    let s = spec::parse(Path::new("integrator.toml"), INTEGRATOR).unwrap();
    let c = cfg(vec![0.05, 0.1, 0.2], vec![0.1, 0.4, 0.6, 0.9]);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let full1 = one
        .install(|| sweep::run(&s, &c, None, &ClarabelSolver::default(), &|| {}))
        .unwrap();
    let full2 = two
        .install(|| sweep::run(&s, &c, None, &ClarabelSolver::default(), &|| {}))
        .unwrap();
    assert_eq!(full1.points, full2.points, "thread count changed the result");
    assert_eq!(
        full1.points.iter().map(|p| p.index).collect::<Vec<_>>(),
        (0..12).collect::<Vec<_>>()
    );
    let parts: Vec<_> = (1..=3)
        .map(|k| sweep::run(&s, &c, Some((k, 3)), &ClarabelSolver::default(), &|| {}).unwrap())
        .collect();
    assert!(parts.iter().all(|p| p.shard.is_some() && p.points.len() == 4));
    let merged = sweep::SweepResult::merge(parts.clone()).unwrap();
    assert_eq!(merged.points, full1.points);
    assert!(merged.shard.is_none());
    // an incomplete or duplicated set is refused
    assert!(
        sweep::SweepResult::merge(parts[..2].to_vec())
            .unwrap_err()
            .to_string()
            .contains("missing")
    );
    let dup = vec![parts[0].clone(), parts[0].clone(), parts[1].clone(), parts[2].clone()];
    assert!(
        sweep::SweepResult::merge(dup)
            .unwrap_err()
            .to_string()
            .contains("twice")
    );
}

fn tsfc() -> Command {
    Command::cargo_bin("tsfc").unwrap()
}

#[test]
fn cli_exit_codes_outputs_and_merge() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("integrator.toml");
    std::fs::write(&spec, INTEGRATOR).unwrap();
    // stable everywhere: exit 0 even with --fail-on-unstable
    tsfc()
        .arg("sweep-ts")
        .arg(&spec)
        .args([
            "--design",
            "d",
            "--design-periods",
            "0.1",
            "--actual-periods",
            "0.05:0.15:0.05",
            "--fail-on-unstable",
        ])
        .assert()
        .code(0);
    // an unstable point: exit 0 without the flag, 1 with it
    let args = [
        "--design",
        "d",
        "--design-periods",
        "0.05,0.1",
        "--actual-periods",
        "0.1,2.0",
    ];
    tsfc().arg("sweep-ts").arg(&spec).args(args).assert().code(0);
    let out = dir.path().join("out");
    tsfc()
        .arg("sweep-ts")
        .arg(&spec)
        .args(args)
        .arg("--fail-on-unstable")
        .arg("-o")
        .arg(&out)
        .assert()
        .code(1);
    for f in ["sweep.json", "sweep.csv", "sweep.svg"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.starts_with("index,t_design,t_actual,design,rho_local,rho_cross,cqlf,pdlf,verdict"));
    assert!(
        std::fs::read_to_string(out.join("sweep.svg"))
            .unwrap()
            .starts_with("<svg")
    );
    // shards through the CLI, then merge
    let parts = dir.path().join("parts");
    for k in ["1/2", "2/2"] {
        tsfc()
            .arg("sweep-ts")
            .arg(&spec)
            .args(args)
            .args(["--shard", k, "-o"])
            .arg(&parts)
            .assert()
            .code(0);
    }
    let merged = dir.path().join("merged");
    tsfc()
        .arg("merge")
        .arg(parts.join("sweep-shard-1-of-2.json"))
        .arg(parts.join("sweep-shard-2-of-2.json"))
        .arg("-o")
        .arg(&merged)
        .arg("--fail-on-unstable")
        .assert()
        .code(1);
    let a: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(a["points"], b["points"]);
    // --json: the same result on stdout, nothing else there
    let out = tsfc()
        .arg("sweep-ts")
        .arg(&spec)
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let c: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is the sweep JSON only");
    assert_eq!(a["points"], c["points"]);
    // bad input: exit 2 with a message
    tsfc()
        .arg("sweep-ts")
        .arg(&spec)
        .args(["--design", "d", "--design-periods", "0.2:0.1:0.01"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--design-periods"));
    tsfc()
        .arg("sweep-ts")
        .arg(&spec)
        .args(["--design", "d", "--design-periods", "0.1", "--actuator"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("declares no actuator"));
    tsfc()
        .arg("sweep-ts")
        .arg(&spec)
        .args(["--design", "nope", "--design-periods", "0.1"])
        .assert()
        .code(2);
    tsfc()
        .arg("sweep-ts")
        .arg(&spec)
        .args(["--design", "d", "--design-periods", "0.1", "--shard", "3/2"])
        .assert()
        .code(2);
    tsfc()
        .arg("sweep-ts")
        .arg("specs/quad.toml")
        .args(["--design", "attitude_tw", "--design-periods", "0.1"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("continuous-time"));
}

/// The motor lag in the loop breaks the quad's Theorem 4 attitude design at the IMU period
/// (documented in the README), while the bare plant is stable.
#[test]
fn quad_actuator_lag_changes_the_verdict() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let mut c = SweepConfig {
        design: "attitude_cqlf".into(),
        design_periods: vec![0.035],
        actual_periods: vec![0.05],
        evaluation: tsfc::spec::Discretization::Zoh,
        actuator: None,
        simulate: None,
    };
    let bare = sweep::run(&s, &c, None, &ClarabelSolver::default(), &|| {}).unwrap();
    assert_eq!(bare.points[0].verdict, PointVerdict::Stable);
    c.actuator = Some(sweep::ActuatorInfo {
        lag: 0.178,
        gain: 0.936,
    });
    let lag = sweep::run(&s, &c, None, &ClarabelSolver::default(), &|| {}).unwrap();
    assert_eq!(lag.points[0].verdict, PointVerdict::Unstable);
    assert!(lag.points[0].rho_local.unwrap() > 1.0);
}

/// `--simulate`: the integrator's nonlinear (here: exact) closed loop, gains from T_d = 0.1
/// sampled at T_a, diverges exactly where the spectral radius |1 − T_a b K| exceeds 1.
#[test]
fn simulate_flag_agrees_with_the_analytic_boundary() {
    let src = format!(
        "{INTEGRATOR}\n[scenarios.s]\nduration = 30\ndivergence = 100\nplant = [\"s\"]\ninitial = {{ x = 1 }}\n[[scenarios.s.runs]]\nlabel = \"r\"\ndesigns = [\"d\"]\n"
    );
    let s = spec::parse(Path::new("integrator.toml"), &src).unwrap();
    let mut c = cfg(vec![0.1], vec![0.05, 0.2, 0.4, 0.8, 1.6]);
    c.simulate = Some("s".into());
    let r = sweep::run(&s, &c, None, &ClarabelSolver::default(), &|| {}).unwrap();
    for p in &r.points {
        let rho = p.rho_local.unwrap();
        let sim = p.simulation.as_ref().expect("simulated");
        assert_eq!(sim.run, "r");
        if rho > 1.05 {
            assert!(sim.diverged_at.is_some(), "T_a {}: rho {rho} but bounded", p.t_actual);
        } else if rho < 0.95 {
            assert!(
                sim.diverged_at.is_none() && sim.final_max_error < 1e-3,
                "T_a {}: rho {rho}",
                p.t_actual
            );
        }
    }
    assert!(
        r.points
            .iter()
            .any(|p| p.simulation.as_ref().unwrap().diverged_at.is_some())
    );
    assert!(
        r.points
            .iter()
            .any(|p| p.simulation.as_ref().unwrap().diverged_at.is_none())
    );
    // Unknown scenario → usage error.
    c.simulate = Some("nope".into());
    assert!(sweep::run(&s, &c, None, &ClarabelSolver::default(), &|| {}).is_err());
}
