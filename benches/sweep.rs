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

/// One sweep point of `attitude_pdlf` at T_d = T_a = 0.035 s: stable without the actuator,
/// unstable with the quad's motor lag (rho_local 1.015), where the Lyapunov analyses are not
/// needed and are skipped (issue 14 item 5: the unstable point used to cost ~15 s and
/// ~360 MB). Both include the design's synthesis at T_d.
fn one_point(c: &mut Criterion) {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let cfg = |actuator| SweepConfig {
        design: "attitude_pdlf".into(),
        design_periods: vec![0.035],
        actual_periods: vec![0.035],
        evaluation: tsfc::spec::Discretization::Zoh,
        actuator,
        simulate: None,
    };
    let lag = sweep::ActuatorInfo {
        lag: 0.178,
        gain: 0.936,
    };
    let mut g = c.benchmark_group("sweep-ts/quad-attitude-pdlf-one-point");
    g.sample_size(10);
    for (name, cfg) in [("stable", cfg(None)), ("unstable-with-lag", cfg(Some(lag)))] {
        g.bench_function(name, |b| {
            b.iter(|| black_box(sweep::run(&s, &cfg, None, &ClarabelSolver::default(), &|| {}).unwrap()))
        });
    }
    g.finish();
}

/// Issue 16's sweep: 100 design periods 0.005..0.2 s of `attitude_pdlf` (Theorem 4, PDLF)
/// at T_a = 0.05 s, on the default solver (tsfc-ipm, Clarabel as fallback), 1 and 2 threads.
/// The same sweep on Clarabel alone took 15 s with 2 threads (issue 16).
fn pdlf_sweep_100(c: &mut Criterion) {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let cfg = SweepConfig {
        design: "attitude_pdlf".into(),
        design_periods: (0..100).map(|i| 0.005 + i as f64 * (0.195 / 99.0)).collect(),
        actual_periods: vec![0.05],
        evaluation: tsfc::spec::Discretization::Zoh,
        actuator: None,
        simulate: None,
    };
    let mut g = c.benchmark_group("sweep-ts/quad-attitude-pdlf-100-points");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("auto/{threads}-threads"), |b| {
            b.iter(|| {
                black_box(
                    pool.install(|| sweep::run(&s, &cfg, None, &tsfc::AutoSolver::for_verdicts(), &|| {}))
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, sweep_100, one_point, pdlf_sweep_100);
criterion_main!(benches);
