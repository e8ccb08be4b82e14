//! The `tsfc` binary as a process: exit codes, messages, output files.
use assert_cmd::Command;
use predicates::prelude::*;
use std::path::Path;

fn tsfc() -> Command {
    Command::cargo_bin("tsfc").unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `tsfc synth SPEC -o OUT`, which must exit 0.
fn synth_ok(spec: &str, out: &Path) {
    tsfc().args(["synth", spec, "-o"]).arg(out).assert().code(0);
}

/// `synth specs/quad.toml` for the named designs only, into `out`.
fn synth_quad_designs(designs: &[&str], out: &Path) {
    let mut cmd = tsfc();
    cmd.args(["synth", "specs/quad.toml"]);
    for d in designs {
        cmd.args(["--design", d]);
    }
    cmd.arg("-o").arg(out).assert().code(0);
}

fn quad_with(from: &str, to: &str) -> String {
    let src = std::fs::read_to_string("specs/quad.toml").unwrap();
    assert!(src.contains(from), "test bug: '{from}' not in quad.toml");
    src.replacen(from, to, 1)
}

#[test]
fn synth_quad_writes_results_and_exits_0() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results.json");
    tsfc()
        .args(["synth", "specs/quad.toml", "-o"])
        .arg(&out)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("24/24 designs feasible and verified"))
        .stdout(predicate::str::contains("verdict: FEASIBLE"))
        .stdout(predicate::str::contains("certified for steps of phi up to"))
        .stdout(predicate::str::contains(
            "assumes: holds while premise Omega_r = Omega_r stays in [-4, 4]",
        ))
        // a decay search's failing end excludes solutions only as far as a checked
        // certificate does (attitude_fastest's, bounded, next to the verified end's |x|),
        // and is otherwise only where no certificate was verified. Where
        // attitude_fastest's bracket lands depends on round-off (its SDP near the boundary
        // has solutions of norm 1e8-1e11 only; docs/benchmarks.md), so no number here.
        .stdout(predicate::str::is_match(
            r"lambda 0\.00\d\d verified, no solution of its SDP at lambda 0\.00\d\d with \|x\| < [0-9.]+e\d+ \(Farkas certificate checked\)(, but the verified solution at 0\.00\d\d has \|x\| = [0-9.]+e\d+: not a bound on the rate|; the verified solution at 0\.00\d\d has \|x\| = [0-9.]+e\d+)",
        ).unwrap())
        // attitude_fly's failing end: solved without tau <= 1, its tau > 1 and dual point prove
        // it (theory.md §10); with tau <= 1 in the SDP both solvers stalled there. The probes'
        // tau steers the search: 6 solves where bisection took 13.
        .stdout(predicate::str::is_match(
            r"largest verified decay rate 2\.42\d\d \([5-8] solves; no solution of its SDP at alpha 2\.42\d\d with \|x\| < [0-9.]+e\d+ \(Farkas certificate checked\); the verified solution at 2\.42\d\d has \|x\| = [0-9.]+e\d+\)",
        ).unwrap())
        .stdout(predicate::str::contains("smallest feasible").not())
        // every verified design says how close its objective is to the optimum of its SDP
        .stdout(predicate::str::contains(
            "  optimality: gamma = 5.8946",
        ))
        .stdout(predicate::str::contains("has tau below "));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    // Every verified design states what it proves on the nonlinear plant, at both levels of
    // verification.
    for d in json["designs"].as_array().unwrap() {
        let o = &d["optimality"];
        let gap = o["relative_gap"]
            .as_f64()
            .unwrap_or_else(|| panic!("{}: no optimality", d["name"]));
        assert!((-1e-3..1e-2).contains(&gap), "{}: {o}", d["name"]);
        let v = &d["verification"];
        assert_eq!(v["sampled"]["passed"], true, "{}", d["name"]);
        assert!(
            v["theorem_rebuild"]
                .as_array()
                .unwrap()
                .iter()
                .all(|c| c["passed"] == true)
        );
        let r = &d["certified_region"];
        assert!(
            r["scope"].as_str().unwrap().contains("stays in it and converges"),
            "{}",
            d["name"]
        );
    }
    // The altitude premise reads the attitude's phi, theta: a stated assumption, checked
    // against every attitude design's certified set (the TW attitude keeps it in its box).
    let alt = &json["designs"][1]["certified_region"];
    assert!(
        alt["assumptions"][0]
            .as_str()
            .unwrap()
            .contains("phi, theta are not states")
    );
    let tw = alt["cascade"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["design"] == "attitude_tw")
        .unwrap();
    assert_eq!(tw["keeps_inside"], true);
    assert_eq!(json["schema_version"], 1);
    assert_eq!(json["spec"]["name"], "quadrotor");
    let designs = json["designs"].as_array().unwrap();
    assert_eq!(designs.len(), 24);
    let att = &designs[0];
    for key in [
        "name",
        "subsystem",
        "theorem",
        "time",
        "period",
        "states",
        "inputs",
        "control_law",
        "premises",
        "rules",
        "lyapunov",
        "feasible",
        "verification",
        "solver",
    ] {
        assert!(att.get(key).is_some(), "missing field {key}");
    }
    assert_eq!(att["theorem"], "tanaka-wang");
    assert_eq!(att["time"], "continuous");
    assert!(att["period"].is_null());
    assert_eq!(att["control_law"], "u = -sum_i h_i K_i x");
    assert_eq!(att["feasible"], true);
    assert_eq!(att["premises"][0]["name"], "dtheta");
    assert_eq!(att["premises"][2]["bounds"], serde_json::json!([-4.0, 4.0]));
    let rule2 = &att["rules"][1];
    assert_eq!(rule2["index"], 2);
    assert_eq!(rule2["corner"]["Omega_r"], -4.0);
    assert_eq!(rule2["corner_side"]["dpsi"], "hi");
    assert_eq!(rule2["K"].as_array().unwrap().len(), 3, "K is inputs x states");
    assert_eq!(rule2["K"][0].as_array().unwrap().len(), 6);
    assert_eq!(att["lyapunov"]["X"].as_array().unwrap().len(), 6);
    let v = &att["verification"];
    assert!(v["worst_margin"].as_f64().unwrap() > 0.0);
    assert_eq!(v["lmis_checked"], 37);
    assert_eq!(v["local_poles"].as_array().unwrap().len(), 8);
    // the 56 cross loops are summarized unless --cross-loops full asks for them
    assert!(v["cross_poles"].is_null());
    let worst = &v["worst_cross_loop"];
    assert_ne!(worst["rule"], worst["gain"]);
    assert_eq!(worst["max_real"], v["max_cross_real"]);
    assert!(
        v["local_poles"][0]["poles"][0].as_array().unwrap().len() == 2,
        "poles are [re, im]"
    );
    // the default solver (auto) answers with tsfc's dense interior-point method
    assert_eq!(att["solver"]["name"], "tsfc-ipm");
    assert_eq!(att["solver"]["kkt"], "dense-schur");
    assert!(att["solver"]["status"].is_string() && att["solver"]["iterations"].as_u64().unwrap() > 0);
    assert_eq!(designs[2]["theorem"], "d-region");
    assert_eq!(designs[2]["settings"]["center"], -10.0);
    // discrete designs: period, compensation, decay, MPC quantities
    let pdlf = designs.iter().find(|d| d["name"] == "attitude_pdlf").unwrap();
    assert_eq!(pdlf["time"], "discrete");
    assert_eq!(pdlf["period"], 0.05);
    assert_eq!(pdlf["discretization"], "euler");
    assert_eq!(pdlf["rules"].as_array().unwrap().len(), 4);
    assert_eq!(pdlf["control_law"], "u = -sum_i h_i K_i x + sum_i h_i Gamma_i w");
    assert_eq!(pdlf["compensation"]["rules"][0]["Gamma"].as_array().unwrap().len(), 3);
    assert!((pdlf["decay"]["lambda"].as_f64().unwrap() - (-0.2f64).exp()).abs() < 1e-12);
    assert!(pdlf["lyapunov"]["U"].is_array() && pdlf["lyapunov"]["Q4"].is_array());
    assert_eq!(pdlf["relaxation"], "tanaka-wang");
    let fastest = designs.iter().find(|d| d["name"] == "attitude_fastest").unwrap();
    let bracket = fastest["decay"]["search_bracket"].as_array().unwrap();
    assert!(bracket[0].as_f64().unwrap() < bracket[1].as_f64().unwrap());
    assert_eq!(fastest["decay"]["search_failing_end"]["outcome"], "certified");
    assert!(fastest["decay"]["search_verified_norm"].as_f64().unwrap() > 1.0);
    let mpc = designs.iter().find(|d| d["name"] == "altitude_mpc").unwrap();
    assert!((mpc["mpc"]["input_bound_imposed"][0].as_f64().unwrap() - 0.486 * 9.81).abs() < 1e-12);
    // (a) x0' X^-1 x0 <= 1 is active and holds to the solver's accuracy: cost bound <= gamma
    assert!(mpc["mpc"]["cost_bound"].as_f64().unwrap() <= mpc["mpc"]["gamma"].as_f64().unwrap() * (1.0 + 1e-5));
    assert_eq!(mpc["mpc"]["Y"].as_array().unwrap().len(), 2);
    assert!(mpc["verification"]["bounds"][0]["passed"].as_bool().unwrap());
    // nothing but the results file in the folder (the temp file was renamed)
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn synth_selected_design_and_json_stdout() {
    let out = tsfc()
        .args(["synth", "specs/quad.toml", "--design", "altitude_tw", "--json"])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let json: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(json["designs"].as_array().unwrap().len(), 1);
    assert_eq!(json["designs"][0]["states"], serde_json::json!(["z", "dz", "int_z"]));
}

#[test]
fn infeasible_design_exits_1() {
    tsfc()
        .args(["synth", "examples/input_flip_infeasible.toml"])
        .assert()
        .code(1)
        // the verdict says what it is about: the design's conditions, not the plant, and
        // (the certificate being bounded) their solutions shorter than its radius
        .stdout(predicate::str::is_match(
            r"verdict: INFEASIBLE \(this design's LMI conditions, with their margins, have no solution with \|x\| < [0-9.]+e\d+: not a proof that no controller exists\)",
        ).unwrap())
        .stdout(predicate::str::contains("primal-infeasible"))
        .stdout(predicate::str::contains(
            "infeasibility claim: certified: no solution of the SDP with |x| < ",
        ));
}

#[test]
fn infeasible_results_are_still_written_for_inspection() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    tsfc()
        .args(["synth", "examples/input_flip_infeasible.toml", "-o"])
        .arg(&out)
        .assert()
        .code(1);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(json["designs"][0]["feasible"], false);
    assert_eq!(json["designs"][0]["verdict"], "infeasible");
    assert_eq!(json["designs"][0]["infeasibility"]["outcome"], "certified");
    assert!(json["designs"][0]["infeasibility"]["value"].as_f64().unwrap() < 0.0);
    assert!(json["designs"][0]["rules"][0]["K"].is_null());
}

#[test]
fn controllability_exit_codes_and_pbh_names_the_eigenvalue() {
    tsfc()
        .args(["check-controllability", "specs/quad.toml"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("all vertices controllable"));
    tsfc()
        .args(["check-controllability", "examples/uncontrollable.toml"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("3.0000+0.0000i"))
        .stdout(predicate::str::contains(" 1/2 "))
        .stdout(predicate::str::contains("SOME VERTICES UNCONTROLLABLE"));
    let out = tsfc()
        .args(["check-controllability", "examples/uncontrollable.toml", "--json"])
        .assert()
        .code(1)
        .get_output()
        .stdout
        .clone();
    let json: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let v = &json[0]["vertices"][0];
    assert_eq!(v["rank"], 1);
    assert_eq!(v["controllable"], false);
    assert!((v["uncontrollable_eigenvalues"][0][0].as_f64().unwrap() - 3.0).abs() < 1e-12);
    assert!(v["rank_tolerance"].as_f64().unwrap() > 0.0);
}

#[test]
fn model_command_reports_redundancy() {
    tsfc()
        .args(["model", "specs/quad.toml", "--subsystem", "attitude"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("redundant premises: dtheta"))
        .stdout(predicate::str::contains("rule 8 [dtheta=lo dpsi=lo Omega_r=lo]"));
    tsfc()
        .args(["model", "specs/quad.toml", "--subsystem", "nope"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown subsystem 'nope'"));
}

/// Each bad input: exit 2, a message naming the file and key, and no results file.
#[test]
fn bad_inputs_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("syntax.toml", "[signals\n".to_string(), vec!["syntax.toml", "line 1"]),
        (
            "unknown_key.toml",
            quad_with("[designs.attitude_tw]\n", "[designs.attitude_tw]\ngain = 3\n"),
            vec!["unknown field `gain`"],
        ),
        (
            "unknown_name.toml",
            quad_with("\"-cc/m\"", "\"-cc/mass\""),
            vec!["subsystems.altitude.B (row 2, column 1)", "unknown name 'mass'"],
        ),
        (
            "bounds.toml",
            quad_with(
                "bounds = [-0.5, 0.5] },\n  { name = \"dpsi\"",
                "bounds = [0.5, -0.5] },\n  { name = \"dpsi\"",
            ),
            vec!["subsystems.attitude.premises[0].bounds", "lo < hi"],
        ),
        (
            "nan.toml",
            quad_with("m = 0.486", "m = nan"),
            vec!["parameters.m", "finite"],
        ),
        (
            "dims.toml",
            quad_with("[0],\n  [\"-cc/m\"],", "[0],\n  [\"-cc/m\"],\n  [1],"),
            vec!["subsystems.altitude.B", "expected 2 rows"],
        ),
        (
            "cycle2.toml",
            quad_with("e6 = \"Krz/m\"", "e6 = \"Krz/m\"\nc1 = \"c2\"\nc2 = \"c1\""),
            vec!["cyclic parameter definitions", "c1 -> c2 -> c1"],
        ),
        (
            "tolerance.toml",
            quad_with(
                "settle = true\nmax_saturation = 0\n\n[[scenarios.continuous_fly.runs]]",
                "settle = true\nmax_saturation = 0\ntolerances = { nope = 1 }\n\n[[scenarios.continuous_fly.runs]]",
            ),
            vec![
                "scenarios.continuous_fly.tolerances.nope",
                "not a plant state or signal",
            ],
        ),
        (
            "input_bound.toml",
            quad_with(
                "input_bounds = [[0, 10]]\nfeedforward = [\"m*g\"]\nsteps = { z = 4 }\ndecay_search",
                "input_bounds = [[5, 10]]\nfeedforward = [\"m*g\"]\nsteps = { z = 4 }\ndecay_search",
            ),
            vec!["designs.altitude_fly.input_bounds", "must lie strictly inside [5, 10]"],
        ),
        (
            "theorem.toml",
            quad_with("theorem = \"tanaka-wang\"", "theorem = \"lqr\""),
            vec!["designs.attitude_tw.theorem", "unknown theorem 'lqr'"],
        ),
        (
            "affine.toml",
            quad_with("\"a5*dtheta\"", "\"a5*dtheta + dpsi^2\""),
            vec!["subsystems.attitude.A (row 6, column 2)", "not multi-affine"],
        ),
    ];
    for (name, text, needles) in cases {
        let spec = write(dir.path(), name, &text);
        let out = dir.path().join(format!("{name}.json"));
        let assert = tsfc().arg("synth").arg(&spec).arg("-o").arg(&out).assert();
        let output = assert.get_output();
        let stderr = String::from_utf8_lossy(&output.stderr).to_string();
        assert_eq!(output.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(name),
            "{name}: message does not name the file: {stderr}"
        );
        for n in needles {
            assert!(stderr.contains(n), "{name}: expected '{n}' in: {stderr}");
        }
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(!out.exists(), "{name}: a results file was written for bad input");
    }
}

#[test]
fn usage_errors_exit_2() {
    tsfc()
        .args(["synth", "does/not/exist.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("does/not/exist.toml: cannot read"));
    tsfc()
        .args(["synth", "specs/quad.toml", "--design", "nope"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown design 'nope'"));
    tsfc().args(["synth"]).assert().code(2);
    tsfc().args(["frobnicate"]).assert().code(2);
    for (cmd, n) in [("synth", "0"), ("sweep-ts", "2000"), ("map", "x"), ("simulate", "0")] {
        tsfc()
            .args([cmd, "specs/quad.toml", "--threads", n])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("expected a thread count from 1 to 1024"));
    }
}

#[test]
fn unwritable_output_exits_2_without_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("no/such/dir/r.json");
    tsfc()
        .args(["synth", "specs/quad.toml", "--design", "altitude_tw", "-o"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot write"));
}

#[test]
fn help_documents_exit_codes() {
    tsfc()
        .arg("--help")
        .assert()
        .code(0)
        .stdout(predicate::str::contains("Exit codes:"));
}

/// Every shipped spec with the exit codes of `synth` and `check-controllability` it is
/// documented to give; a new spec must be added here.
const SHIPPED_SPECS: &[(&str, i32, i32)] = &[
    ("examples/input_flip_infeasible.toml", 1, 0),
    ("examples/kothare_mpc.toml", 0, 0),
    ("examples/minimal_continuous.toml", 0, 0),
    ("examples/minimal_discrete.toml", 0, 0),
    ("examples/pendulum.toml", 0, 0),
    // The Tuan-vs-Tanaka–Wang benchmark point is feasible for one relaxation only.
    ("examples/relaxation_benchmark.toml", 1, 0),
    ("examples/uncontrollable.toml", 1, 1),
    ("specs/quad.toml", 0, 0),
];

#[test]
fn every_shipped_spec_gives_its_documented_exit_codes() {
    let mut found = Vec::new();
    for dir in ["examples", "specs"] {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                found.push(format!("{dir}/{}", p.file_name().unwrap().to_string_lossy()));
            }
        }
    }
    found.sort();
    let listed: Vec<String> = SHIPPED_SPECS.iter().map(|s| s.0.to_string()).collect();
    assert_eq!(found, listed, "tests/cli.rs SHIPPED_SPECS must list every shipped spec");
    for &(spec, synth, ctrb) in SHIPPED_SPECS {
        tsfc().args(["synth", spec]).assert().code(synth);
        tsfc().args(["check-controllability", spec]).assert().code(ctrb);
    }
}

#[test]
fn rules_reports_dependence_and_reduction() {
    let out = tsfc()
        .args(["rules", "specs/quad.toml", "--json"])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let json: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let att = json
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["subsystem"] == "attitude")
        .unwrap();
    assert_eq!(att["rules"], 8);
    assert_eq!(att["rules_after_reduction"], 4);
    assert_eq!(att["redundant_premises"], serde_json::json!(["dtheta"]));
    let entries = att["entries"].as_array().unwrap();
    // a5*dtheta is identically zero (a5 = 0): only the two gyroscopic/coupling entries remain
    assert_eq!(entries.len(), 2);
    assert_eq!(entries[0]["premises"], serde_json::json!(["dpsi", "Omega_r"]));
    let two = json
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["subsystem"] == "attitude2")
        .unwrap();
    assert_eq!(
        (two["rules"].as_u64(), two["rules_after_reduction"].as_u64()),
        (Some(2), Some(2))
    );
    tsfc()
        .args(["rules", "specs/quad.toml", "--subsystem", "altitude"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("-cc/m").and(predicate::str::contains("depends on cc")));
}

#[test]
fn two_rule_attitude_model_is_exact_and_its_designs_verify() {
    let out = tsfc()
        .args([
            "synth",
            "specs/quad.toml",
            "--json",
            "--design",
            "attitude2_tw",
            "--design",
            "attitude2_dr",
            "--design",
            "attitude2_pdlf",
            "--design",
            "attitude2_mpc",
        ])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let json: serde_json::Value = serde_json::from_slice(&out).unwrap();
    for d in json["designs"].as_array().unwrap() {
        assert_eq!(d["feasible"], true, "{}", d["name"]);
        assert_eq!(d["model"]["rules"], 2);
        assert!(d["model"]["exactness_max_rel_error"].as_f64().unwrap() < 1e-14);
        assert_eq!(d["premises"][0]["name"], "dpsi");
    }
}

#[test]
fn completions_and_man_page_are_generated() {
    for shell in ["bash", "zsh", "fish"] {
        tsfc()
            .args(["completions", shell])
            .assert()
            .code(0)
            .stdout(predicate::str::contains("sweep-ts"));
    }
    tsfc()
        .arg("man")
        .assert()
        .code(0)
        .stdout(predicate::str::contains(".TH tsfc"))
        .stdout(predicate::str::contains("controllability"));
}

#[test]
fn every_flag_has_help() {
    for cmd in [
        "synth",
        "check-controllability",
        "model",
        "sweep-ts",
        "merge",
        "map",
        "rules",
        "simulate",
        "validate",
        "codegen",
        "completions",
    ] {
        let out = tsfc().args([cmd, "--help"]).output().unwrap();
        let text = String::from_utf8(out.stdout).unwrap();
        // clap prints a flag line without help as just the flag (and its value name).
        for line in text.lines().filter(|l| l.trim_start().starts_with('-')) {
            let words = line.split_whitespace().count();
            let flag_words = line
                .split_whitespace()
                .filter(|w| w.starts_with('-') || w.starts_with('<'))
                .count();
            assert!(words > flag_words, "tsfc {cmd}: flag without help: {line}");
        }
    }
}

/// The input-bounded pendulum design flies the 60° release with the force clamped at its
/// bound: it exits 0, starts inside its certified set, and never reaches the clamp.
#[test]
fn the_bounded_pendulum_run_stays_within_its_force_bound() {
    // The scenario's own requirements (x1 tolerance, no saturation) are checked and met.
    let run = flown(&["examples/pendulum.toml", "--scenario", "from_60deg_bounded"], 2);
    assert!(run["diverged_at"].is_null());
    let peak = run["metrics"]["peak_input"]["u"].as_f64().unwrap();
    assert!(peak < 2000.0, "peak force {peak}");
    assert_eq!(run["metrics"]["saturation_time"].as_f64(), Some(0.0));
}

/// Runs `simulate ARGS --json`, expects exit 0, every requirement met (`n` of them) and every
/// reference step inside the certified sets; the run's JSON.
fn flown(args: &[&str], n: usize) -> serde_json::Value {
    let out = tsfc()
        .arg("simulate")
        .args(args)
        .arg("--json")
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let s: serde_json::Value = serde_json::from_slice(&out).unwrap();
    for run in s["runs"].as_array().unwrap() {
        let reqs = run["requirements"].as_array().unwrap();
        assert_eq!(reqs.len(), n, "{args:?}: {reqs:?}");
        assert!(reqs.iter().all(|r| r["passed"] == true), "{args:?}: {reqs:?}");
        for c in run["certificate"].as_array().unwrap() {
            assert!(
                c["entries"].as_array().unwrap().iter().all(|e| e["inside"] == true),
                "{args:?}: every reference step starts inside the certified set: {c}"
            );
        }
    }
    s["runs"][0].clone()
}

/// The constrained quad designs fly the 0.5 rad maneuver with the rotors and motor lag:
/// every step settles to 2 % before the next (7 steps), nothing saturates, the thrust command
/// stays below 10 N. The thesis maneuver (0.8 rad) with the same designs exits 1 on the
/// altitude step: hover at that tilt needs more thrust than the rotors give (theory.md §8
/// item 12).
#[test]
fn the_constrained_quad_designs_fly_their_maneuver_and_not_the_thesis_one() {
    let run = flown(
        &[
            "specs/quad.toml",
            "--scenario",
            "continuous_fly",
            "--run",
            "constrained",
        ],
        8,
    );
    assert!(run["metrics"]["peak_input"]["U1"].as_f64().unwrap() < 10.0);
    tsfc()
        .args(["simulate", "specs/quad.toml", "--scenario", "continuous_fly_thesis"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "requirement MISSED: z step at t = 0 s settles",
        ));
}

/// The constrained Theorem 4 designs fly the hybrid plant and the full rigid body (rotors,
/// motor lag, 10 N): settled, unsaturated, every reference step inside the certified sets.
#[test]
fn the_constrained_discrete_quad_designs_fly_hybrid_and_rigid() {
    for scenario in ["hybrid_fly", "hybrid_rigid_fly"] {
        flown(&["specs/quad.toml", "--scenario", scenario], 8);
    }
}

/// The altitude designed with the motor lag in its model (theory.md §11) flies both plants,
/// and the law's actuator estimate (the lag run on its own command) follows the thrust the
/// simulated rotor chain applies: within 0.15 N of about 5-6 N (the rotors are nonlinear in
/// the speed; the lag model is their small-signal form), at every sample of the discrete law
/// and at every output row of the continuous one.
#[test]
fn the_lag_designs_fly_and_their_estimate_follows_the_applied_thrust() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("continuous_fly", "constrained-lag", "altitude_lag_fly", 1),
        ("hybrid_fly", "pdlf-lag", "altitude_lag_pdlf_fly", 10),
    ];
    for (scenario, run, design, every) in cases {
        flown(&["specs/quad.toml", "--scenario", scenario, "--run", run], 8);
        let out = dir.path().join(scenario);
        tsfc()
            .args([
                "simulate",
                "specs/quad.toml",
                "--scenario",
                scenario,
                "--run",
                run,
                "-o",
            ])
            .arg(&out)
            .assert()
            .code(0);
        let text = std::fs::read_to_string(out.join(format!("timeseries_{run}.csv"))).unwrap();
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| {
            head.iter()
                .position(|h| *h == n)
                .unwrap_or_else(|| panic!("{n} in {head:?}"))
        };
        let (applied, estimate) = (col("U1"), col(&format!("{design}.act_U1")));
        let mut worst: f64 = 0.0;
        for (row, line) in lines.enumerate().filter(|(i, _)| i % every == 0) {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            assert!(v[applied] > 3.0, "{scenario} row {row}: thrust {}", v[applied]);
            worst = worst.max((v[applied] - v[estimate]).abs());
        }
        assert!(worst < 0.15, "{scenario}: estimate vs applied thrust {worst}");
    }
}

/// Requirements are CI gates: a tolerance the run misses exits 1 and names the output; a
/// saturation budget the run exceeds exits 1; an unknown output is a usage error (exit 2).
#[test]
fn simulate_exits_1_when_a_run_misses_a_requirement() {
    let base = ["simulate", "examples/pendulum.toml", "--scenario", "from_60deg_bounded"];
    tsfc()
        .args(base)
        .args(["--tolerance", "x1=1e-9"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "requirement MISSED: |x1 - ref| <= 0.000000001",
        ))
        // a release from rest has no reference step: no empty step table
        .stdout(predicate::str::contains("no reference steps: no step metrics"))
        .stdout(predicate::str::contains("t_step").not());
    tsfc()
        .args([
            "simulate",
            "examples/pendulum.toml",
            "--scenario",
            "from_60deg",
            "--run",
            "d-region",
        ])
        .args(["--max-saturation", "0", "--tolerance", "x2=10"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("requirement met: saturated at most 0 s"));
    tsfc()
        .args(base)
        .args(["--tolerance", "nope=1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("'nope' is not a recorded signal"));
    tsfc().args(base).args(["--tolerance", "x1=-1"]).assert().code(2);
}

#[test]
fn simulate_takes_output_and_the_old_out_spelling() {
    for flag in ["-o", "--output", "--out"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("sim");
        tsfc()
            .args([
                "simulate",
                "examples/pendulum.toml",
                "--scenario",
                "from_60deg",
                "--run",
                "d-region",
                flag,
            ])
            .arg(&out)
            .assert()
            .code(0);
        assert!(out.join("summary.json").exists(), "{flag}");
    }
}

#[test]
fn synth_json_with_solver_log_keeps_stdout_parseable() {
    let out = tsfc()
        .args([
            "synth",
            "examples/minimal_continuous.toml",
            "--json",
            "--solver-log",
            "--solver",
            "clarabel",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is the results JSON only");
    assert_eq!(json["designs"][0]["verdict"], "feasible");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("Clarabel"),
        "the log goes to stderr"
    );
}

#[test]
fn merge_and_codegen_name_the_kind_of_file_they_cannot_read() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("sweep-shard-*.json");
    tsfc()
        .args(["merge", "-o"])
        .arg(dir.path())
        .arg(&missing)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot read the partial result"))
        .stderr(predicate::str::contains("spec").not());
    tsfc()
        .args(["codegen", "--lang", "c", "-o"])
        .arg(dir.path())
        .arg(dir.path().join("nope.json"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot read the results file"));
    let not_results = write(dir.path(), "other.json", "{\"a\": 1}");
    tsfc()
        .args(["merge", "-o"])
        .arg(dir.path())
        .arg(&not_results)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not a tsfc sweep or map result"));
}

#[test]
fn a_results_file_with_an_infeasible_design_loads_and_codegen_refuses_it() {
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("r.json");
    tsfc()
        .args(["synth", "examples/input_flip_infeasible.toml", "-o"])
        .arg(&results)
        .assert()
        .code(1);
    let text = std::fs::read_to_string(&results).unwrap();
    assert!(
        text.contains("\"objective\": null"),
        "the infeasible design has no objective"
    );
    let out = dir.path().join("gen");
    tsfc()
        .args(["codegen", "--lang", "c", "-o"])
        .arg(&out)
        .arg(&results)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("design 'tw': verdict 'infeasible'"));
    assert!(!out.exists(), "no code for an unverified design");
}

#[test]
fn corrupted_results_files_exit_2_naming_the_matrix_and_write_no_code() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    synth_ok("examples/minimal_discrete.toml", &good);
    let results: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit, &str); 9] = [
        (
            "moved corner",
            |r| r["designs"][0]["rules"][0]["corner"]["x1sq"] = 1.0.into(),
            "design pdlf, rule 1: corner of premise x1sq: expected its upper bound 4",
        ),
        (
            "swapped corner side",
            |r| r["designs"][0]["rules"][1]["corner_side"]["x1sq"] = "hi".into(),
            "design pdlf, rule 2: corner of premise x1sq: expected its lower bound 0",
        ),
        (
            "short K",
            |r| {
                r["designs"][0]["rules"][0]["K"][0].as_array_mut().unwrap().pop();
            },
            "design pdlf, rule 1: K is 1×1, expected 1×2",
        ),
        (
            "missing rule",
            |r| {
                r["designs"][0]["rules"].as_array_mut().unwrap().pop();
            },
            "design pdlf, 1 rules listed, model.rules says 2",
        ),
        (
            "rules not 2^p",
            |r| {
                r["designs"][0]["rules"].as_array_mut().unwrap().pop();
                r["designs"][0]["model"]["rules"] = 1.into();
            },
            "design pdlf, 1 rules for 1 premises, expected 2^1",
        ),
        (
            "extra integral state",
            |r| {
                r["designs"][0]["states"].as_array_mut().unwrap().push("int_x1".into());
            },
            "design pdlf, rule 1: A is 2×2, expected 3×3",
        ),
        (
            "feasible without gains",
            |r| {
                r["designs"][0]["rules"][1]["K"] = serde_json::Value::Null;
            },
            "design pdlf, rule 2: K is missing from a feasible design",
        ),
        (
            "relabelled continuous",
            |r| r["designs"][0]["time"] = "continuous".into(),
            "design pdlf, time is continuous, but theorem klug-pdlf is a discrete-time condition",
        ),
        (
            "period removed",
            |r| r["designs"][0]["period"] = serde_json::Value::Null,
            "design pdlf, time is discrete with period None and discretization euler: expected a finite period > 0",
        ),
    ];
    for (what, edit, message) in cases {
        let mut bad = results.clone();
        edit(&mut bad);
        let file = write(dir.path(), "bad.json", &serde_json::to_string(&bad).unwrap());
        let out = dir.path().join(format!("gen-{}", what.replace(' ', "-")));
        tsfc()
            .args(["codegen", "--lang", "c", "-o"])
            .arg(&out)
            .arg(&file)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(message));
        assert!(!out.exists(), "{what}: no code from a corrupted file");
    }
}

#[test]
fn verify_rechecks_a_results_file_from_its_own_matrices() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    synth_ok("examples/minimal_continuous.toml", &good);
    tsfc()
        .arg("verify")
        .arg(&good)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("tw: verified"))
        .stdout(predicate::str::contains("1/1 claimed designs verify"))
        // the run's optimality bound and reports are not re-proved here, and verify says so
        .stdout(predicate::str::contains(
            "stated by the run, not re-derived here: the theorem's own rebuild",
        ))
        .stdout(predicate::str::contains("the solver's report (solved)"));
    // A hand-edited gain (rule 2's K negated): verify names the design and condition, and
    // codegen refuses to turn it into code.
    let mut r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    for k in r["designs"][0]["rules"][1]["K"][0].as_array_mut().unwrap() {
        *k = (-k.as_f64().unwrap()).into();
    }
    let bad = write(dir.path(), "bad.json", &serde_json::to_string(&r).unwrap());
    tsfc()
        .arg("verify")
        .arg(&bad)
        .assert()
        .code(1)
        .stdout(predicate::str::contains("tw: FAILED"))
        .stdout(predicate::str::contains("closed loop, rule 2"));
    let out = dir.path().join("gen");
    tsfc()
        .args(["codegen", "--lang", "c", "-o"])
        .arg(&out)
        .arg(&bad)
        .assert()
        .code(1)
        .stderr(predicate::str::contains(
            "design tw: the results file does not verify from its own matrices",
        ));
    assert!(!out.exists(), "no code from a design that does not verify");
    let json = tsfc().args(["verify", "--json"]).arg(&bad).output().unwrap();
    let checks: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(checks[0]["passed"], false);
    // A file that claims nothing verified compared nothing: a failure, said so.
    let none = dir.path().join("none.json");
    tsfc()
        .args(["synth", "examples/input_flip_infeasible.toml", "-o"])
        .arg(&none)
        .assert()
        .code(1);
    tsfc()
        .arg("verify")
        .arg(&none)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("nothing was checked"));
    // Truncated and NaN-carrying files are bad input.
    let text = std::fs::read_to_string(&good).unwrap();
    let cut = write(dir.path(), "cut.json", &text[..text.len() / 2]);
    tsfc()
        .arg("verify")
        .arg(&cut)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not a tsfc results file"));
    let mut r: serde_json::Value = serde_json::from_str(&text).unwrap();
    r["designs"][0]["rules"][0]["K"][0][0] = serde_json::Value::Null;
    let nan = write(dir.path(), "nan.json", &serde_json::to_string(&r).unwrap());
    tsfc()
        .arg("verify")
        .arg(&nan)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("results file: at designs[0].rules[0].K[0][0]"));
}

/// A results file is self-consistent but may be about another plant or weaker settings: a
/// run of a spec whose parameter (or `alpha`) changed since. `verify --spec` rebuilds the TS
/// model and the design's settings from the spec and names what differs; without it the
/// file verifies from its own matrices.
#[test]
fn verify_with_a_spec_tells_whether_the_file_is_about_its_plant() {
    let dir = tempfile::tempdir().unwrap();
    let spec = "examples/minimal_continuous.toml";
    let good = dir.path().join("good.json");
    synth_ok(spec, &good);
    tsfc()
        .args(["verify", "--spec", spec])
        .arg(&good)
        .assert()
        .code(0)
        .stdout(predicate::str::contains(
            "plant and settings: those examples/minimal_continuous.toml states (",
        ))
        .stdout(predicate::str::contains(
            "1/1 claimed designs verify from the file's own matrices; 1/1 designs' plants and settings are examples/minimal_continuous.toml's",
        ));
    let text = std::fs::read_to_string(spec).unwrap().replace("mu = 1.0", "mu = 1.2");
    let changed = write(dir.path(), "changed.toml", &text);
    let stale = dir.path().join("stale.json");
    tsfc().arg("synth").arg(&changed).arg("-o").arg(&stale).assert().code(0);
    tsfc().arg("verify").arg(&stale).assert().code(0);
    tsfc()
        .args(["verify", "--spec", spec])
        .arg(&stale)
        .assert()
        .code(1)
        .stdout(predicate::str::contains("tw: verified"))
        .stdout(predicate::str::contains("plant and settings: DIFFER"))
        .stdout(predicate::str::contains(
            "parameter mu is 1.2e0 in the file, 1e0 from the spec",
        ))
        // x2' = ... + mu (1 - x1sq) x2: rule 1 is the corner x1sq = 4, -3 mu
        .stdout(predicate::str::contains("rule 1: A[2][2] is -3.59999"))
        .stdout(predicate::str::contains("0/1 designs' plants and settings are"));
    // a spec asking for more (a decay rate) than the file's certificate proves
    let text = std::fs::read_to_string(spec)
        .unwrap()
        .replace("theorem = \"tanaka-wang\"", "theorem = \"tanaka-wang\"\nalpha = 0.1");
    let faster = write(dir.path(), "faster.toml", &text);
    tsfc()
        .args(["verify", "--spec"])
        .arg(&faster)
        .arg(&good)
        .assert()
        .code(1)
        .stdout(predicate::str::contains("tw: verified"))
        .stdout(predicate::str::contains("settings.alpha is not in the file"));
    // codegen --spec refuses the stale file's design and writes nothing; the good one passes
    let out = dir.path().join("gen");
    tsfc()
        .args(["codegen", "--lang", "c", "--spec", spec, "-o"])
        .arg(&out)
        .arg(&stale)
        .assert()
        .code(1)
        .stderr(predicate::str::contains(
            "design tw: the results file's plant or settings are not those examples/minimal_continuous.toml states, refusing to generate code: parameter mu is 1.2e0",
        ));
    assert!(!out.exists(), "no code for another plant");
    tsfc()
        .args(["codegen", "--lang", "c", "--spec", spec, "-o"])
        .arg(&out)
        .arg(&good)
        .assert()
        .code(0);
    let json = tsfc()
        .args(["verify", "--json", "--spec", spec])
        .arg(&stale)
        .output()
        .unwrap();
    let checks: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(checks[0]["passed"], true, "the certificate holds for the file's plant");
    assert_eq!(checks[0]["spec_match"]["passed"], false);
    assert!(checks[0]["spec_match"]["differences"].as_array().unwrap().len() >= 3);
    // another spec's designs are named; a missing spec is bad input
    tsfc()
        .args(["verify", "--spec", "examples/minimal_discrete.toml"])
        .arg(&good)
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "design tw is not in the spec (its designs: pdlf)",
        ));
    tsfc()
        .args(["verify", "--spec", "no-such-spec.toml"])
        .arg(&good)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no-such-spec.toml: cannot read the spec"));
}

#[test]
fn merge_refuses_parts_whose_grid_disagrees_with_their_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("parts");
    tsfc()
        .args([
            "map",
            "examples/input_flip_infeasible.toml",
            "--param",
            "a=-1:1:1",
            "--shard",
            "1/2",
            "-o",
        ])
        .arg(&out)
        .assert()
        .code(0);
    let part: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("map-shard-1-of-2.json")).unwrap()).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let cases: [(Edit, &str); 3] = [
        (
            |p| p["grid_points"] = 5.into(),
            "grid_points is 5, but the configuration's grid has 3 points",
        ),
        (
            |p| {
                p["points"][0]["cells"].as_array_mut().unwrap().push("feasible".into());
            },
            "point 0: 2 cells, expected one per design (1)",
        ),
        (
            |p| p["points"][1]["index"] = 1.into(),
            "point 1 does not belong to shard",
        ),
    ];
    for (edit, message) in cases {
        let mut bad = part.clone();
        edit(&mut bad);
        let file = write(dir.path(), "bad-part.json", &serde_json::to_string(&bad).unwrap());
        tsfc()
            .arg("merge")
            .arg(&file)
            .arg("-o")
            .arg(dir.path().join("merged"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(message));
        assert!(!dir.path().join("merged").exists());
    }
}

/// A premise that is not a number where the design works (theory.md §12) is refused at load
/// naming it; written with `sinc`, the same model designs and simulates from rest.
#[test]
fn a_nan_premise_is_a_spec_error_and_sinc_removes_it() {
    let dir = tempfile::tempdir().unwrap();
    let spec = |premise: &str| {
        format!(
            "[signals]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\n[subsystems.p]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\npremises = [{{ name = \"s\", expr = \"{premise}\", bounds = [0.6, 1] }}]\nA = [[0, 1], [\"9.8*s\", 0]]\nB = [[0], [1]]\n[designs.tw]\nsubsystem = \"p\"\ntheorem = \"tanaka-wang\"\n[plants.nl]\nstates = [\"x1\", \"x2\"]\ndynamics = {{ x1 = \"x2\", x2 = \"9.8*sin(x1) + u\" }}\n[scenarios.rest]\nduration = 1\nplant = \"nl\"\n[[scenarios.rest.runs]]\nlabel = \"tw\"\ndesigns = [\"tw\"]\n"
        )
    };
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, spec("sin(x1)/x1")).unwrap();
    tsfc()
        .args(["simulate", bad.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("subsystems.p.premises[0].expr"))
        .stderr(predicate::str::contains("is NaN at the operating point"));
    let good = dir.path().join("good.toml");
    std::fs::write(&good, spec("sinc(x1)")).unwrap();
    tsfc().args(["simulate", good.to_str().unwrap()]).assert().code(0);
}

/// An A entry that is finite at every corner of the premise box but not inside it is refused
/// naming the entry and the sample point (theory.md §12), not blamed on multi-affinity.
#[test]
fn an_entry_undefined_inside_the_box_is_refused_naming_the_point() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    // (s - 0.8)^2 - 0.01 is 0.03 at both corners and negative on (0.7, 0.9)
    std::fs::write(
        &bad,
        "[signals]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\n[subsystems.p]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\npremises = [{ name = \"s\", expr = \"cos(x1)\", bounds = [0.6, 1] }]\nA = [[0, 1], [\"sqrt((s - 0.8)^2 - 0.01)\", 0]]\nB = [[0], [1]]\n[designs.tw]\nsubsystem = \"p\"\ntheorem = \"tanaka-wang\"\n",
    )
    .unwrap();
    tsfc()
        .args(["synth", bad.to_str().unwrap()])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("subsystems.p.A (row 2, column 1)"))
        .stderr(predicate::str::contains("at the sample point s="))
        .stderr(predicate::str::contains("NaN is not a finite number"));
}

/// `--cross-loops full` keeps every cross loop's poles (r(r−1) of them); `--max-rules` lowers
/// (or raises) the rule cap, and a design beyond it is refused naming the flag.
#[test]
fn cross_loops_are_summarized_unless_asked_and_the_rule_cap_is_a_flag() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("p.toml");
    std::fs::write(
        &spec,
        "[signals]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\n[subsystems.p]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\npremises = [{ name = \"s\", expr = \"cos(x1)\", bounds = [0.6, 1] }, { name = \"c\", expr = \"cos(x2)\", bounds = [0.5, 1] }]\nA = [[0, \"c\"], [\"9.8*s\", 0]]\nB = [[0], [\"1 + s\"]]\n[designs.tw]\nsubsystem = \"p\"\ntheorem = \"tanaka-wang\"\n",
    )
    .unwrap();
    let synth = |extra: &[&str]| {
        let out = tsfc()
            .args(["synth", spec.to_str().unwrap(), "--json"])
            .args(extra)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["designs"][0]["verification"].clone()
    };
    let summary = synth(&[]);
    assert!(summary["cross_poles"].is_null());
    let full = synth(&["--cross-loops", "full"]);
    let loops = full["cross_poles"].as_array().unwrap();
    assert_eq!(loops.len(), 4 * 3);
    let worst = loops
        .iter()
        .map(|l| l["max_real"].as_f64().unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(summary["worst_cross_loop"]["max_real"].as_f64().unwrap(), worst);
    tsfc()
        .args(["synth", spec.to_str().unwrap(), "--max-rules", "2"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("4 rules"))
        .stderr(predicate::str::contains("--max-rules"));
}

/// `simulate --signals` plots the chosen recorded columns in `signals.svg`, one panel each;
/// a signal that was not recorded, or `--signals` without `-o`, is a usage error naming it.
#[test]
fn simulate_signals_plots_the_chosen_columns() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("p.toml");
    std::fs::write(
        &spec,
        "[signals]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\n[subsystems.p]\nstates = [\"x1\", \"x2\"]\ninputs = [\"u\"]\npremises = [{ name = \"s\", expr = \"sinc(x1)\", bounds = [0.6, 1] }]\nA = [[0, 1], [\"9.8*s\", 0]]\nB = [[0], [1]]\n[designs.tw]\nsubsystem = \"p\"\ntheorem = \"tanaka-wang\"\n[plants.nl]\nstates = [\"x1\", \"x2\"]\ndynamics = { x1 = \"x2\", x2 = \"9.8*sin(x1) + u\" }\n[scenarios.rest]\nduration = 1\nplant = \"nl\"\ninitial = { x1 = 0.3 }\n[[scenarios.rest.runs]]\nlabel = \"tw\"\ndesigns = [\"tw\"]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let s = spec.to_str().unwrap();
    tsfc()
        .args(["simulate", s, "-o", out.to_str().unwrap(), "--signals", "x2,cmd.u"])
        .assert()
        .code(0);
    let svg = std::fs::read_to_string(out.join("signals.svg")).unwrap();
    let captions = svg.matches("\nx2\n</text>").count() + svg.matches("\ncmd.u\n</text>").count();
    assert!(captions >= 2, "one panel per chosen signal");
    tsfc()
        .args([
            "simulate",
            s,
            "-o",
            dir.path().join("o2").to_str().unwrap(),
            "--signals",
            "x9",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--signals: 'x9' is not a recorded signal"))
        .stderr(predicate::str::contains("x1, x2"));
    assert!(!dir.path().join("o2").exists());
    tsfc()
        .args(["simulate", s, "--signals", "x1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("needs -o DIR"));
}

/// `measured_actuator = true` (theory.md §11): the law reads the thrust the rotor chain
/// applies instead of its lag-model estimate, so the recorded actuator value is the applied
/// U1 at every output row (the continuous law evaluates at each), while the estimating run
/// differs from it; the measured run flies with every requirement met. Without an actuator
/// chain there is nothing to measure: a spec error naming the key.
#[test]
fn a_measured_actuator_replaces_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let quad = std::fs::read_to_string("specs/quad.toml").unwrap();
    let scenario = |name: &str, extra: &str| {
        format!(
            "\n[scenarios.{name}]\nduration = 20\nplant = [\"attitude\", \"altitude\"]\n{extra}references = {{ z = [[0, -4]], phi = [[1, 0.5], [6, -0.5], [11, 0]], theta = [[3, 0.5], [8, 0]], psi = [[2, -0.3]] }}\nsettle = true\nmax_saturation = 0\nmeasured_actuator = true\n[[scenarios.{name}.runs]]\nlabel = \"measured\"\ndesigns = [\"attitude_fly\", \"altitude_lag_fly\"]\n"
        )
    };
    let spec = dir.path().join("quad.toml");
    std::fs::write(
        &spec,
        format!("{quad}{}", scenario("measured", "actuator = \"rotors\"\n")),
    )
    .unwrap();
    let s = spec.to_str().unwrap();
    flown(&[s, "--scenario", "measured"], 8);
    let out = dir.path().join("out");
    tsfc()
        .args(["simulate", s, "--scenario", "measured", "-o"])
        .arg(&out)
        .assert()
        .code(0);
    let text = std::fs::read_to_string(out.join("timeseries_measured.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (applied, used) = (col("U1"), col("altitude_lag_fly.act_U1"));
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert!((v[applied] - v[used]).abs() <= 1e-9 * v[applied].abs(), "{line}");
    }

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, format!("{quad}{}", scenario("unmeasurable", ""))).unwrap();
    tsfc()
        .args(["simulate", bad.to_str().unwrap(), "--scenario", "unmeasurable"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("scenarios.unmeasurable.measured_actuator"));
}

/// `simulate --threads`: the runs of a scenario go one per thread, and what they write does
/// not depend on the count.
#[test]
fn simulate_writes_the_same_runs_on_one_thread_and_on_two() {
    let dir = tempfile::tempdir().unwrap();
    let out = |n: &str| {
        let d = dir.path().join(format!("t{n}"));
        tsfc()
            .args([
                "simulate",
                "examples/pendulum.toml",
                "--scenario",
                "from_60deg",
                "--threads",
                n,
                "-o",
            ])
            .arg(&d)
            .assert()
            .success();
        d
    };
    let (one, two) = (out("1"), out("2"));
    for f in ["timeseries_tanaka-wang.csv", "timeseries_d-region.csv", "metrics.csv"] {
        let a = std::fs::read(one.join(f)).unwrap();
        assert!(!a.is_empty(), "{f} is empty");
        assert_eq!(
            a,
            std::fs::read(two.join(f)).unwrap(),
            "{f} differs between 1 and 2 threads"
        );
    }
}

/// The certified region is a claim of the results file like the certificate: `verify` and
/// `codegen` rebuild it from the file's own claim, premises and limits, and a stated region
/// that is larger than that, or a premise box that does not keep its premise in bounds, fails
/// (the box is the one the region's level rests on).
#[test]
fn verify_and_codegen_recheck_the_stated_region_and_verification() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    synth_ok("examples/pendulum.toml", &good);
    let read = || -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap() };
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, &str, &str, Edit); 4] = [
        (
            "level.json",
            "tw_bounded: FAILED",
            "certified region: the level is",
            |r| {
                let l = &mut r["designs"][1]["certified_region"]["level"];
                *l = (1.5 * l.as_f64().unwrap()).into();
            },
        ),
        (
            "box.json",
            "tw: FAILED",
            "certified region: premise p: its box does not keep it",
            |r| r["designs"][0]["premises"][0]["box"] = serde_json::json!({ "x1": [-3.0, 3.0] }),
        ),
        ("margin.json", "tw: FAILED", "verification.worst_margin is", |r| {
            let m = &mut r["designs"][0]["verification"]["worst_margin"];
            *m = (2.0 * m.as_f64().unwrap()).into();
        }),
        (
            "pole.json",
            "tw: FAILED",
            "verification.local_poles[0].max_real is 5.000000e-1 in the file",
            |r| r["designs"][0]["verification"]["local_poles"][0]["max_real"] = 0.5.into(),
        ),
    ];
    for (file, failed, why, edit) in cases {
        let mut r = read();
        edit(&mut r);
        let bad = write(dir.path(), file, &serde_json::to_string(&r).unwrap());
        verify_and_codegen_refuse(&bad, failed, why);
    }
    // the file as written passes, and so does one that states less (an older file's region
    // without initial errors, a verification without the sampled check)
    tsfc().arg("verify").arg(&good).assert().code(0);
    let mut older = read();
    for d in older["designs"].as_array_mut().unwrap() {
        d["certified_region"].as_object_mut().unwrap().remove("initial_errors");
        d["verification"]["sampled"] = serde_json::Value::Null;
    }
    let older = write(dir.path(), "older.json", &serde_json::to_string(&older).unwrap());
    tsfc().arg("verify").arg(&older).assert().code(0);
    // another version's verification block is not compared (it may form other conditions),
    // and the output says so; its matrices and region are still re-checked
    let mut other = read();
    other["tsfc_version"] = "0.0.9".into();
    other["designs"][0]["verification"]["worst_margin"] = 1.0.into();
    let other = write(dir.path(), "other.json", &serde_json::to_string(&other).unwrap());
    tsfc()
        .arg("verify")
        .arg(&other)
        .assert()
        .code(0)
        .stdout(predicate::str::contains(
            "note: the stated verification block is not compared: the file was written by tsfc 0.0.9",
        ));
}

/// The region's words are claims too: `verify` and `codegen` refuse a file whose region
/// states a larger step in one direction, leaves out an assumption, rewrites its scope, or hides or flips a cascade check (a premise
/// on another design's states, checked over that design's certified set), and the generated
/// header states the rebuilt cascade. Another version's wording is not compared, but it may
/// not state fewer assumptions than the claim needs.
#[test]
fn verify_and_codegen_refuse_a_region_that_drops_its_assumptions_or_cascade() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    synth_quad_designs(&["attitude_tw", "attitude_wide_tw", "altitude_tw"], &good);
    let read = || -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap() };
    let r = read();
    let region = |r: &serde_json::Value, i: usize| r["designs"][i]["certified_region"].clone();
    assert_eq!(r["designs"][2]["name"], "altitude_tw");
    assert_eq!(region(&r, 0)["assumptions"].as_array().unwrap().len(), 1);
    let cascade = region(&r, 2)["cascade"].as_array().unwrap().clone();
    let verdicts: Vec<(&str, bool)> = (cascade.iter())
        .map(|c| (c["design"].as_str().unwrap(), c["keeps_inside"].as_bool().unwrap()))
        .collect();
    assert_eq!(verdicts, [("attitude_tw", true), ("attitude_wide_tw", false)]);
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, &str, &str, Edit); 6] = [
        (
            "positive.json",
            "attitude_tw: FAILED",
            "certified region: the positive step of phi is",
            |r| {
                let s = &mut r["designs"][0]["certified_region"]["steps"][0]["positive"];
                *s = (1.5 * s.as_f64().unwrap()).into();
            },
        ),
        (
            "assumption.json",
            "attitude_tw: FAILED",
            "certified region: the file leaves out the assumption \"holds while premise Omega_r",
            |r| r["designs"][0]["certified_region"]["assumptions"] = serde_json::json!([]),
        ),
        (
            "scope.json",
            "attitude_tw: FAILED",
            "certified region: the scope is \"every trajectory\" in the file",
            |r| r["designs"][0]["certified_region"]["scope"] = "every trajectory".into(),
        ),
        (
            "flipped.json",
            "altitude_tw: FAILED",
            "over attitude_wide_tw says keeps_inside = true in the file, false from the designs' own claims",
            |r| r["designs"][2]["certified_region"]["cascade"][1]["keeps_inside"] = true.into(),
        ),
        (
            "hidden.json",
            "altitude_tw: FAILED",
            "the file leaves out the cascade check of premise cc over attitude_wide_tw (keeps_inside = false)",
            |r| {
                r["designs"][2]["certified_region"]["cascade"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            },
        ),
        (
            "older.json",
            "attitude_tw: FAILED",
            "certified region: the file states 0 assumptions, its claim needs 1",
            |r| {
                r["tsfc_version"] = "0.0.9".into();
                r["designs"][0]["certified_region"]["assumptions"] = serde_json::json!([]);
            },
        ),
    ];
    for (file, failed, why, edit) in cases {
        let mut r = read();
        edit(&mut r);
        let bad = write(dir.path(), file, &serde_json::to_string(&r).unwrap());
        verify_and_codegen_refuse(&bad, failed, why);
    }
    let out = dir.path().join("gen");
    tsfc()
        .args([
            "codegen",
            "--lang",
            "c",
            "--design",
            "altitude_tw",
            "--period",
            "0.01",
            "-o",
        ])
        .arg(&out)
        .arg(&good)
        .assert()
        .code(0);
    let header = std::fs::read_to_string(out.join("altitude_tw.h")).unwrap();
    let line =
        "cascade: the certified sets of [attitude_tw] keep the premise in its box; those of [attitude_wide_tw] do not";
    assert!(header.contains(line), "{header}");
}

/// An edited sampling period reaches neither `verify` nor generated code: the file states the
/// continuous vertices it was sampled from, and the sampled matrices are re-derived from them.
#[test]
fn verify_and_codegen_refuse_an_edited_sampling_period() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    synth_ok("examples/minimal_discrete.toml", &good);
    let mut r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    r["designs"][0]["period"] = 0.1.into();
    let bad = write(dir.path(), "period.json", &serde_json::to_string(&r).unwrap());
    let why = "from its continuous vertex sampled (euler) at period 0.1";
    verify_and_codegen_refuse(&bad, "pdlf: FAILED", why);
}

/// Without a decay rate the quad's attitude limits (rate faces, input room) leave the
/// ellipsoid unbounded along the angles, so the largest common scale of the steps is set by
/// the SDP's size cap `X ⪯ 1e6 L² I`; `synth` says so rather than report the cap's answer as
/// the limits' (the shipped design, with its decay search, does not reach the cap).
#[test]
fn synth_says_when_the_size_cap_sets_the_certified_scale() {
    let dir = tempfile::tempdir().unwrap();
    let from = "steps = { phi = 1.0, theta = 0.5, psi = 0.35 }\ndecay_search = true\n\n[designs.altitude_fly]";
    let to = "steps = { phi = 1.0, theta = 0.5, psi = 0.35 }\n\n[designs.altitude_fly]";
    let spec = write(dir.path(), "nodecay.toml", &quad_with(from, to));
    let cap = "the ellipsoid reaches the SDP's size cap";
    tsfc()
        .args(["synth", "--design", "attitude_fly"])
        .arg(&spec)
        .assert()
        .code(0)
        .stdout(predicate::str::contains(cap).and(predicate::str::contains("set by tsfc's cap, not by the limits")));
    tsfc()
        .args(["synth", "specs/quad.toml", "--design", "attitude_fly"])
        .assert()
        .code(0)
        .stdout(predicate::str::contains(cap).not());
}

/// An MPC design without input bounds states a feedforward that nothing else depends on;
/// an edited one would be added to every command of the generated law. It is checked against
/// the rules' stated constant term (none for the attitude): `B_i u_ff + c_i` must vanish in
/// some blend. The hover thrust stated as the altitude's equilibrium input is checked too.
#[test]
fn verify_and_codegen_refuse_an_edited_feedforward_or_equilibrium_input() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    synth_quad_designs(&["attitude_mpc", "altitude_tw"], &good);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    assert_eq!(
        r["designs"][0]["mpc"]["feedforward"],
        serde_json::json!([0.0, 0.0, 0.0])
    );
    let mut ff = r.clone();
    ff["designs"][0]["mpc"]["feedforward"] = serde_json::json!([0.5, 0.0, 0.0]);
    let bad = write(dir.path(), "ff.json", &serde_json::to_string(&ff).unwrap());
    let why = "mpc.feedforward [0.5, 0.0, 0.0] holds x = 0 in no blend of the rules: row dphi";
    verify_and_codegen_refuse(&bad, "attitude_mpc: FAILED", why);
    let mut eq = r.clone();
    let hover = &mut eq["designs"][1]["model"]["equilibrium_input"][0][0];
    *hover = (0.5 * hover.as_f64().unwrap()).into();
    let bad = write(dir.path(), "eq.json", &serde_json::to_string(&eq).unwrap());
    let why = "model.equilibrium_input for rule 1";
    verify_and_codegen_refuse(&bad, "altitude_tw: FAILED", why);
    // the same feedforward given to codegen: the user's choice, generated with a warning
    let out = dir.path().join("gen");
    let warn = "the law's feedforward [0.5, 0.0, 0.0] holds x = 0 in no blend of the rules: row dphi";
    tsfc()
        .args([
            "codegen",
            "--lang",
            "c",
            "--design",
            "attitude_mpc",
            "--feedforward",
            "U2=0.5",
            "-o",
        ])
        .arg(&out)
        .arg(&good)
        .assert()
        .code(0)
        .stdout(predicates::str::contains(warn));
    let header = std::fs::read_to_string(out.join("attitude_mpc.h")).unwrap();
    assert!(header.contains(warn), "{header}");
}

/// `verify` exits 1 on `bad` saying `failed` and `why`, and `codegen` exits 1 saying `why`
/// and writes nothing.
fn verify_and_codegen_refuse(bad: &Path, failed: &str, why: &str) {
    tsfc()
        .arg("verify")
        .arg(bad)
        .assert()
        .code(1)
        .stdout(predicate::str::contains(failed))
        .stdout(predicate::str::contains(why));
    let out = bad.with_extension("gen");
    tsfc()
        .args(["codegen", "--lang", "c", "-o"])
        .arg(&out)
        .arg(bad)
        .assert()
        .code(1)
        .stderr(predicate::str::contains(why));
    assert!(
        !out.exists(),
        "{}: code from a file whose claims do not rebuild",
        bad.display()
    );
}

#[test]
fn an_mpc_design_without_a_certificate_prints_no_nan() {
    // kappa = 0 removes the input: no certificate, so γ and the cost bound do not exist
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("examples/kothare_mpc.toml").unwrap();
    assert!(text.contains("kappa = 0.787"));
    let spec = write(dir.path(), "no_input.toml", &text.replace("kappa = 0.787", "kappa = 0"));
    let out = tsfc()
        .args(["synth", "-o"])
        .arg(dir.path().join("r.json"))
        .arg(&spec)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.contains("mpc: no certificate, so no gamma and no cost bound"),
        "{stdout}"
    );
    assert!(!stdout.contains("NaN"), "{stdout}");
}
