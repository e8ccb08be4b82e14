//! tsfc map: analytic boundary, determinism across threads and shards, the relaxation
//! containing the Tanaka–Wang set, per-point spec errors, CLI outputs.
use assert_cmd::Command;
use std::path::Path;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::map::{self, Axis, Cell, MapConfig};

fn run_map(
    file: &str,
    axes: Vec<Axis>,
    designs: &[&str],
    shard: Option<(usize, usize)>,
    threads: usize,
) -> map::MapResult {
    let src = std::fs::read_to_string(file).unwrap();
    let cfg = MapConfig {
        axes,
        designs: designs.iter().map(|s| s.to_string()).collect(),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| map::run(Path::new(file), &src, &cfg, shard, &ClarabelSolver::default(), &|| {}))
        .unwrap()
}

fn axis(param: &str, text: &str) -> Axis {
    map::parse_axis(&format!("{param}={text}")).unwrap()
}

/// x' = a x + s u, s in [-1, 1]: Tanaka–Wang is feasible iff a < 0 (tests/synthesis.rs).
#[test]
fn one_parameter_map_matches_the_analytic_boundary() {
    let r = run_map(
        "examples/input_flip_infeasible.toml",
        vec![axis("a", "-1:1:0.125")],
        &["tw"],
        None,
        2,
    );
    assert_eq!(r.points.len(), 17);
    for p in &r.points {
        let want = if p.values[0] < 0.0 {
            Cell::Feasible
        } else {
            Cell::Infeasible
        };
        assert_eq!(p.cells[0], want, "a = {}", p.values[0]);
    }
    assert_eq!(r.feasible_counts(), vec![8]);
    assert_eq!(map::text(&r).lines().nth(2).unwrap().trim(), "########.........");
}

const WIDE_A: &str = "-10:10:2";
const WIDE_B: &str = "-1000:1000:100";

#[test]
fn tuan_contains_tanaka_wang_on_the_three_rule_benchmark() {
    let r = run_map(
        "examples/relaxation_benchmark.toml",
        vec![axis("a", WIDE_A), axis("b", WIDE_B)],
        &["tanaka_wang", "tuan"],
        None,
        2,
    );
    assert!(r.points.iter().all(|p| p.cells.iter().all(|c| *c != Cell::Error)));
    for p in &r.points {
        if p.cells[0] == Cell::Feasible {
            assert_eq!(
                p.cells[1],
                Cell::Feasible,
                "Tuan rejects a Tanaka-Wang point {:?}",
                p.values
            );
        }
    }
    let counts = r.feasible_counts();
    assert!(counts[0] > 0 && counts[1] > counts[0], "{counts:?}");
}

#[test]
fn threads_and_shards_give_identical_maps() {
    let axes = || vec![axis("a", "-6:2:2"), axis("b", "-400:200:200")];
    let one = run_map(
        "examples/relaxation_benchmark.toml",
        axes(),
        &["tanaka_wang", "tuan"],
        None,
        1,
    );
    let two = run_map(
        "examples/relaxation_benchmark.toml",
        axes(),
        &["tanaka_wang", "tuan"],
        None,
        2,
    );
    assert_eq!(one.points, two.points);
    let parts: Vec<_> = (1..=3)
        .map(|k| {
            run_map(
                "examples/relaxation_benchmark.toml",
                axes(),
                &["tanaka_wang", "tuan"],
                Some((k, 3)),
                2,
            )
        })
        .collect();
    let merged = map::MapResult::merge(parts).unwrap();
    assert_eq!(merged.points, one.points);
    assert_eq!(map::text(&merged), map::text(&one));
}

#[test]
fn invalid_spec_points_are_marked_not_fatal() {
    // a bound that becomes lo >= hi for some values: those points are errors, the rest run
    let src = std::fs::read_to_string("examples/input_flip_infeasible.toml")
        .unwrap()
        .replace("\na = 0.5\n", "\na = 0.5\nlo = -1\n")
        .replace("bounds = [-1, 1]", "bounds = [\"lo\", 1]");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("flip.toml");
    std::fs::write(&file, &src).unwrap();
    let cfg = MapConfig {
        axes: vec![axis("lo", "-1:2:1")],
        designs: vec!["tw".into()],
    };
    let r = map::run(&file, &src, &cfg, None, &ClarabelSolver::default(), &|| {}).unwrap();
    let cells: Vec<Cell> = r.points.iter().map(|p| p.cells[0]).collect();
    assert_eq!(cells[2..], [Cell::Error, Cell::Error]);
    assert!(r.points[2].error.as_ref().unwrap().contains("lo < hi"));
    assert_ne!(cells[0], Cell::Error);
}

#[test]
fn cli_map_outputs_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m");
    Command::cargo_bin("tsfc")
        .unwrap()
        .args([
            "map",
            "examples/relaxation_benchmark.toml",
            "--param",
            "a=-4:0:2",
            "--param",
            "b=-200:0:100",
            "-o",
        ])
        .arg(&out)
        .assert()
        .code(0)
        .stdout(predicates::str::contains("design tuan:"));
    for f in ["map.json", "map.csv", "map.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("map.csv")).unwrap();
    assert!(csv.starts_with("index,a,b,tanaka_wang,tuan\n") && csv.lines().count() == 10);
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["map", "examples/relaxation_benchmark.toml", "--param", "c=0:1:1"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("no such parameter"));
    Command::cargo_bin("tsfc")
        .unwrap()
        .args([
            "map",
            "examples/relaxation_benchmark.toml",
            "--param",
            "a=0:1:1",
            "--design",
            "nope",
        ])
        .assert()
        .code(2);
    Command::cargo_bin("tsfc")
        .unwrap()
        .args(["map", "examples/relaxation_benchmark.toml", "--param", "a0:1:1"])
        .assert()
        .code(2);
    // shard + merge through the CLI
    let parts = dir.path().join("parts");
    for k in ["1/2", "2/2"] {
        Command::cargo_bin("tsfc")
            .unwrap()
            .args([
                "map",
                "examples/relaxation_benchmark.toml",
                "--param",
                "a=-4:0:2",
                "--param",
                "b=-200:0:100",
                "--shard",
                k,
                "-o",
            ])
            .arg(&parts)
            .assert()
            .code(0);
    }
    let merged = dir.path().join("merged");
    Command::cargo_bin("tsfc")
        .unwrap()
        .arg("merge")
        .arg(parts.join("map-shard-1-of-2.json"))
        .arg(parts.join("map-shard-2-of-2.json"))
        .arg("-o")
        .arg(&merged)
        .assert()
        .code(0);
    let a: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("map.json")).unwrap()).unwrap();
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("map.json")).unwrap()).unwrap();
    assert_eq!(a["points"], b["points"]);
}
