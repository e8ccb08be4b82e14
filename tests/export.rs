//! `tsfc synth --export-sdp`: the SDPs the peer benchmark rebuilds are the ones tsfc solved.
use assert_cmd::Command;

fn tsfc() -> Command {
    Command::cargo_bin("tsfc").unwrap()
}

fn read(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_exported_sdp_is_the_solve_the_results_file_records() {
    let dir = tempfile::tempdir().unwrap();
    let (results, sdp) = (dir.path().join("r.json"), dir.path().join("sdp"));
    tsfc()
        .args(["synth", "examples/minimal_continuous.toml", "-o"])
        .arg(&results)
        .arg("--export-sdp")
        .arg(&sdp)
        .assert()
        .code(0);
    let design = &read(&results)["designs"][0];
    let exported = read(&sdp.join("tw.sdp.json"));
    assert_eq!(exported["design"], "tw");
    let solve = &exported["solves"].as_array().unwrap()[0];
    assert_eq!(solve["variables"], design["solver"]["variables"]);
    assert_eq!(
        solve["constraints"].as_array().unwrap().len() as u64,
        design["solver"]["lmis"].as_u64().unwrap()
    );
    assert_eq!(solve["tsfc"]["status"], design["solver"]["status"]);
    let (a, b) = (
        solve["tsfc"]["objective"].as_f64().unwrap(),
        design["solver"]["objective"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
    // every term names a variable of the problem and stays in the upper triangle
    let n = solve["variables"].as_u64().unwrap();
    for lmi in solve["constraints"].as_array().unwrap() {
        for term in lmi["terms"].as_array().unwrap() {
            assert!(term[0].as_u64().unwrap() < n);
            for t in term[1].as_array().unwrap() {
                assert!(t[0].as_u64().unwrap() <= t[1].as_u64().unwrap());
            }
        }
    }
}

#[test]
fn a_decay_search_exports_every_bisection_solve() {
    let dir = tempfile::tempdir().unwrap();
    let sdp = dir.path().join("sdp");
    tsfc()
        .args([
            "synth",
            "specs/quad.toml",
            "--design",
            "attitude_fastest",
            "--export-sdp",
        ])
        .arg(&sdp)
        .assert()
        .code(0);
    let exported = read(&sdp.join("attitude_fastest.sdp.json"));
    assert!(exported["solves"].as_array().unwrap().len() > 2);
}
