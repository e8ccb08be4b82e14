//! tsfc map benchmark: the 3-rule relaxation benchmark on the 11 x 21 grid a = 0:10:1,
//! b = 0:1000:50, both conditions (Tanaka–Wang and Tuan), with 1 and 2 threads.
//! Also a Theorem 4 map of the quad's attitude design on the default solver.
//! Run: `cargo bench --bench map`.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::map::{self, MapConfig};

fn benchmark_map(c: &mut Criterion) {
    let file = "examples/relaxation_benchmark.toml";
    let src = std::fs::read_to_string(file).unwrap();
    let cfg = MapConfig {
        axes: vec![
            map::parse_axis("a=0:10:1").unwrap(),
            map::parse_axis("b=0:1000:50").unwrap(),
        ],
        designs: vec!["tanaka_wang".into(), "tuan".into()],
    };
    let mut g = c.benchmark_group("map/relaxation-benchmark-11x21");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("{threads}-threads"), |b| {
            b.iter(|| {
                black_box(
                    pool.install(|| map::run(Path::new(file), &src, &cfg, None, &ClarabelSolver::default(), &|| {}))
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

/// A Theorem 4 map (issue 16 item 3): the quad's `attitude_pdlf` over its attitude period
/// `Ta = 0.01:0.2:0.01` and arm length `L = 0.15:0.35:0.05` (100 points, each a 193-variable
/// SDP), on the default solver (tsfc-ipm, Clarabel as fallback), 1 and 2 threads.
fn theorem4_map(c: &mut Criterion) {
    let file = "specs/quad.toml";
    let src = std::fs::read_to_string(file).unwrap();
    let cfg = MapConfig {
        axes: vec![
            map::parse_axis("Ta=0.01:0.2:0.01").unwrap(),
            map::parse_axis("L=0.15:0.35:0.05").unwrap(),
        ],
        designs: vec!["attitude_pdlf".into()],
    };
    let mut g = c.benchmark_group("map/quad-attitude-pdlf-20x5");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("{threads}-threads"), |b| {
            b.iter(|| {
                black_box(
                    pool.install(|| map::run(Path::new(file), &src, &cfg, None, &tsfc::AutoSolver::default(), &|| {}))
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, benchmark_map, theorem4_map);
criterion_main!(benches);
