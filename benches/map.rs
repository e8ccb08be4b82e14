//! tsfc map benchmarks, each with 1 and 2 threads:
//! - the 3-rule relaxation benchmark on the 11 x 21 grid a = 0:10:1, b = 0:1000:50, both
//!   conditions (Tanaka–Wang and Tuan), on Clarabel;
//! - a Theorem 4 map (issue 16 item 3): the quad's `attitude_pdlf` over its attitude period
//!   `Ta = 0.01:0.2:0.01` and arm length `L = 0.15:0.35:0.05` (100 points, each a
//!   193-variable SDP), on the default solver (tsfc-ipm, Clarabel as fallback).
//!
//! Run: `cargo bench --bench map`.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use tsfc::lmi::SdpSolver;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::map::{self, MapConfig};

/// Benches `designs` of `file` over the two axes, as group `name`, with 1 and 2 threads.
fn bench_map(c: &mut Criterion, name: &str, file: &str, axes: [&str; 2], designs: &[&str], solver: &dyn SdpSolver) {
    let src = std::fs::read_to_string(file).unwrap();
    let cfg = MapConfig {
        axes: axes.iter().map(|a| map::parse_axis(a).unwrap()).collect(),
        designs: designs.iter().map(|d| d.to_string()).collect(),
    };
    let mut g = c.benchmark_group(name);
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("{threads}-threads"), |b| {
            b.iter(|| {
                black_box(
                    pool.install(|| map::run(Path::new(file), &src, &cfg, None, solver, &|| {}))
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

fn relaxation_map(c: &mut Criterion) {
    let axes = ["a=0:10:1", "b=0:1000:50"];
    let file = "examples/relaxation_benchmark.toml";
    let designs = ["tanaka_wang", "tuan"];
    bench_map(
        c,
        "map/relaxation-benchmark-11x21",
        file,
        axes,
        &designs,
        &ClarabelSolver::default(),
    );
}

fn theorem4_map(c: &mut Criterion) {
    let axes = ["Ta=0.01:0.2:0.01", "L=0.15:0.35:0.05"];
    let solver = tsfc::AutoSolver::for_verdicts();
    bench_map(
        c,
        "map/quad-attitude-pdlf-20x5",
        "specs/quad.toml",
        axes,
        &["attitude_pdlf"],
        &solver,
    );
}

criterion_group!(benches, relaxation_map, theorem4_map);
criterion_main!(benches);
