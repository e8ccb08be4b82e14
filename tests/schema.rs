//! The results file's JSON Schema: generated from the serde types, shipped in
//! `docs/results.schema.json`, and satisfied by what `tsfc synth` writes.
use std::path::Path;

fn shipped() -> serde_json::Value {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results.schema.json"))
        .expect("docs/results.schema.json is shipped");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn the_shipped_schema_is_the_generated_one() {
    let generated = tsfc::results::json_schema();
    if std::env::var_os("TSFC_WRITE_SCHEMA").is_some() {
        let text = serde_json::to_string_pretty(&generated).unwrap() + "\n";
        std::fs::write(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results.schema.json"),
            text,
        )
        .unwrap();
    }
    assert_eq!(
        shipped(),
        generated,
        "docs/results.schema.json is stale: regenerate it with TSFC_WRITE_SCHEMA=1 cargo test --test schema"
    );
}

fn results_of(spec: &str) -> serde_json::Value {
    let spec = tsfc::load_spec(Path::new(spec)).unwrap();
    let results = tsfc::synthesize(&spec, &[], &tsfc::ClarabelSolver::default()).unwrap();
    serde_json::from_str(&tsfc::to_json(&results).unwrap()).unwrap()
}

#[test]
fn shipped_results_satisfy_the_schema() {
    let schema = shipped();
    let validator = jsonschema::validator_for(&schema).expect("a valid JSON Schema");
    for spec in [
        "specs/quad.toml",
        "examples/pendulum.toml",
        "examples/kothare_mpc.toml",
        "examples/minimal_discrete.toml",
        "examples/input_flip_infeasible.toml",
        "examples/relaxation_benchmark.toml",
    ] {
        let results = results_of(spec);
        let errors: Vec<String> = validator
            .iter_errors(&results)
            .map(|e| format!("{} at {}", e, e.instance_path))
            .collect();
        assert!(errors.is_empty(), "{spec}: {errors:?}");
    }
}

#[test]
fn the_schema_rejects_a_corrupted_file() {
    let validator = jsonschema::validator_for(&shipped()).unwrap();
    let good = results_of("examples/minimal_continuous.toml");
    assert!(validator.is_valid(&good));
    let mut bad_verdict = good.clone();
    bad_verdict["designs"][0]["verdict"] = "probably".into();
    assert!(!validator.is_valid(&bad_verdict), "an unknown verdict");
    let mut bad_theorem = good.clone();
    bad_theorem["designs"][0]["theorem"] = "tanaka_wang".into();
    assert!(!validator.is_valid(&bad_theorem), "an unknown theorem name");
    let mut no_rules = good;
    no_rules["designs"][0].as_object_mut().unwrap().remove("rules");
    assert!(!validator.is_valid(&no_rules), "a missing field");
}
