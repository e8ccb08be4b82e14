//! sweep-ts benchmark: 100 design periods (0.002..0.2 s) of the quad's discrete attitude
//! design (common-Q Theorem 4), each evaluated at the IMU period 0.05 s (ZOH), with 1 and 2
//! worker threads. Run: `cargo bench --bench sweep`.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::spec;
use tsfc::sweep::{self, SweepConfig};

fn sweep_100(c: &mut Criterion) {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let cfg = SweepConfig {
        design: "attitude_cqlf".into(),
        design_periods: sweep::parse_grid("0.002:0.2:0.002").unwrap(),
        actual_periods: vec![0.05],
        evaluation: tsfc::spec::Discretization::Zoh,
        actuator: None,
        simulate: None,
    };
    assert_eq!(cfg.design_periods.len(), 100);
    let mut g = c.benchmark_group("sweep-ts/quad-attitude-100-points");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("{threads}-threads"), |b| {
            b.iter(|| {
                black_box(
                    pool.install(|| sweep::run(&s, &cfg, None, &ClarabelSolver::default(), &|| {}))
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, sweep_100);
criterion_main!(benches);
