//! Answers that must not overstate (issue 14), as processes: numeric extremes refused with
//! their key, work beyond the caps refused up front, validate failing when it compared
//! nothing, and an integrator failure that is not called a divergence.
use assert_cmd::Command;
use predicates::prelude::*;
use std::path::{Path, PathBuf};

fn tsfc() -> Command {
    Command::cargo_bin("tsfc").unwrap()
}

fn minimal_with(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let src = std::fs::read_to_string("examples/minimal_continuous.toml").unwrap();
    assert!(src.contains(from), "test bug: '{from}' not in the example");
    let p = dir.join(name);
    std::fs::write(&p, src.replacen(from, to, 1)).unwrap();
    p
}

/// Exit 2, the key in the message, and no panic ("internal failure", "bug").
fn refused(cmd: &mut Command, key: &str) {
    cmd.assert()
        .code(2)
        .stderr(predicate::str::contains(key))
        .stderr(predicate::str::contains("internal").not())
        .stderr(predicate::str::contains("bug").not());
}

#[test]
fn numeric_extremes_in_a_spec_are_refused_naming_their_key() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, key) in [
        ("bounds = [0, 4]", "bounds = [-1e308, 1e308]", "premises[0].bounds[0]"),
        ("B = [[0], [1]]", "B = [[0], [1e308]]", "B (row 2, column 1)"),
        ("A = [[0, 1]", "A = [[1e300, 1]", "A (row 1, column 1)"),
        ("mu = 1.0", "mu = 1e308", "parameters.mu"),
        // Each number is within the cap, the entry at a corner is not.
        ("mu = 1.0", "mu = 1e15", "A (row 2, column 2)"),
    ] {
        let spec = minimal_with(dir.path(), "s.toml", from, to);
        refused(tsfc().args(["synth"]).arg(&spec).arg("--json"), key);
        refused(tsfc().args(["check-controllability"]).arg(&spec), key);
    }
}

#[test]
fn numeric_extremes_on_the_command_line_are_refused_naming_their_flag() {
    refused(
        tsfc().args([
            "sweep-ts",
            "specs/quad.toml",
            "--design",
            "attitude_pdlf",
            "--design-periods",
            "1e300",
        ]),
        "--design-periods: 1e300 is beyond the magnitude",
    );
    // Within the magnitude cap, but exp(A T) overflows.
    refused(
        tsfc().args([
            "sweep-ts",
            "specs/quad.toml",
            "--design",
            "attitude_pdlf",
            "--design-periods",
            "1000",
        ]),
        "--design-periods: T = 1e3 s gives |A| T",
    );
    refused(
        tsfc().args(["validate", "examples/pendulum.toml", "--signal-amp", "1e308"]),
        "--signal-amp",
    );
    refused(
        tsfc().args(["map", "examples/minimal_continuous.toml", "--param", "mu=1,1e308"]),
        "--param",
    );
}

#[test]
fn a_map_point_that_makes_the_spec_invalid_is_marked_and_the_map_completes() {
    tsfc()
        .args([
            "map",
            "examples/minimal_continuous.toml",
            "--param",
            "mu=1,1e15",
            "--json",
        ])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("beyond the magnitude"))
        .stdout(predicate::str::contains("\"feasible\""));
}

#[test]
fn work_beyond_the_caps_is_refused_up_front_and_a_flag_raises_the_cap() {
    let dir = tempfile::tempdir().unwrap();
    let pend = std::fs::read_to_string("examples/pendulum.toml").unwrap();
    let with = |from: &str, to: &str| {
        let p = dir.path().join("p.toml");
        std::fs::write(&p, pend.replacen(from, to, 1)).unwrap();
        p
    };
    let fine = with("output_step = 0.005", "output_step = 1e-9");
    refused(
        tsfc().args(["simulate", "--scenario", "from_60deg"]).arg(&fine),
        "scenarios.from_60deg.output_step",
    );
    let long = with("duration = 5\n", "duration = 1e9\n");
    refused(
        tsfc().args(["simulate", "--scenario", "from_60deg"]).arg(&long),
        "--max-rows",
    );
    refused(
        tsfc()
            .args([
                "simulate",
                "--scenario",
                "from_60deg",
                "--integrator",
                "rk4",
                "--max-rows",
                "1e12",
            ])
            .arg(&long),
        "--max-steps",
    );
    refused(
        tsfc().args(["validate", "examples/pendulum.toml", "--duration", "1e9"]),
        "--max-steps",
    );
    // Within a raised cap the same run goes ahead.
    let short = with("output_step = 0.005", "output_step = 2e-6");
    tsfc()
        .args([
            "simulate",
            "--scenario",
            "from_60deg",
            "--run",
            "d-region",
            "--max-rows",
            "3e6",
        ])
        .arg(&short)
        .assert()
        .code(0);
}

#[test]
fn validate_fails_when_it_starts_outside_the_box_or_compares_too_little() {
    let dir = tempfile::tempdir().unwrap();
    let outside = minimal_with(dir.path(), "out.toml", "bounds = [0, 4]", "bounds = [1, 4]");
    tsfc()
        .args(["validate"])
        .arg(&outside)
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "outside its bounds at the start: nothing was compared",
        ))
        .stdout(predicate::str::contains("all agree").not());
    tsfc()
        .args(["validate", "examples/minimal_continuous.toml", "--duration", "0.1"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("only 0.100 s compared"));
    tsfc()
        .args(["validate", "examples/minimal_continuous.toml"])
        .assert()
        .code(0);
}

#[test]
fn validate_reports_the_modeling_error_against_a_plant_ode() {
    let out = tsfc()
        .args([
            "validate",
            "examples/pendulum.toml",
            "--plant",
            "nonlinear",
            "--input-amp",
            "50",
            "--json",
        ])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let pc = &v["subsystems"][0]["plant"];
    assert_eq!(pc["plant"], "nonlinear");
    // The pendulum's TS model interpolates the paper's two vertices: approximate, not exact.
    let e = pc["max_error_inside"].as_f64().unwrap();
    assert!(e > 1e-6 && e < 1.0, "modeling error {e}");
    refused(
        tsfc().args(["validate", "examples/pendulum.toml", "--plant", "nope"]),
        "--plant nope: the spec has no such plant",
    );
}

/// `x1' = −sqrt(x1)` reaches 0 at t = 2 and is NaN below it: every method's error test fails
/// there with the state still small. That is the integrator's failure (exit 3), not a
/// divergence of the loop.
#[test]
fn an_integrator_failure_is_its_own_error_not_a_divergence() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string("examples/minimal_continuous.toml").unwrap()
        + r#"
[plants.cliff]
states = ["x1", "x2"]
dynamics = { x1 = "-sqrt(x1)", x2 = "-x2 + 0*u" }

[scenarios.fall]
duration = 4
plant = "cliff"
initial = { x1 = 1 }
[[scenarios.fall.runs]]
label = "tw"
designs = ["tw"]
"#;
    let p = dir.path().join("cliff.toml");
    std::fs::write(&p, src).unwrap();
    tsfc()
        .args(["simulate"])
        .arg(&p)
        .assert()
        .code(3)
        .stderr(predicate::str::contains("tsit45 integrator failed at t = 2.0"))
        .stdout(predicate::str::contains("DIVERGED").not());
}

#[test]
fn an_output_folder_is_written_as_a_set_and_never_over_someone_elses_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let run = |out: &Path| {
        let mut c = tsfc();
        c.args([
            "simulate",
            "examples/pendulum.toml",
            "--scenario",
            "from_60deg_bounded",
            "-o",
        ])
        .arg(out);
        c
    };
    run(&out).assert().code(0);
    assert!(out.join(".tsfc-output").exists() && out.join("summary.json").exists());
    // A second run replaces the set (the folder is a previous tsfc output).
    run(&out).assert().code(0);
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["sim".to_string()], "no temporary folder is left");
    // A folder with files tsfc did not write is refused and left alone.
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep").unwrap();
    run(&mine)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("did not write"));
    assert_eq!(std::fs::read_to_string(mine.join("notes.txt")).unwrap(), "keep");
}

#[test]
fn designs_and_maps_beyond_their_size_caps_are_refused_before_any_solve() {
    let dir = tempfile::tempdir().unwrap();
    // Ten premises: 1024 rules, 524,800 rule-pair LMIs.
    let premises: Vec<String> = (0..9)
        .map(|i| format!("{{ name = \"q{i}\", expr = \"x1^2\", bounds = [0, {}] }}", 4 + i))
        .collect();
    let many = minimal_with(
        dir.path(),
        "many.toml",
        "bounds = [0, 4] }]",
        &format!("bounds = [0, 4] }}, {}]", premises.join(", ")),
    );
    let src = std::fs::read_to_string(&many).unwrap().replace(
        "\"mu*(1 - x1sq)\"",
        "\"mu*(1 - x1sq) + 0*(q0 + q1 + q2 + q3 + q4 + q5 + q6 + q7 + q8)\"",
    );
    std::fs::write(&many, src).unwrap();
    refused(
        tsfc().args(["synth"]).arg(&many),
        "designs.tw: subsystems.oscillator has 1024 rules",
    );
    // Two 2000-point axes: 4e6 points in one run.
    let two = minimal_with(dir.path(), "two.toml", "mu = 1.0", "mu = 1.0\nk = 1.0");
    refused(
        tsfc()
            .args(["map", "--param", "mu=0.001:2:0.001", "--param", "k=0.001:2:0.001"])
            .arg(&two),
        "split it with --shard k/N (N >= 4)",
    );
}
