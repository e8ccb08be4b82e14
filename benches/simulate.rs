//! Closed-loop simulation benchmarks (`cargo bench --bench simulate`): the continuous 20 s
//! scenario (one run, synthesis included), the hybrid 10 s scenario with offline gains, and the
//! hybrid scenario with online MPC on both loops (200 + 100 SDPs, plus the offline syntheses),
//! on the warm-started interior-point solver and, for comparison, on Clarabel.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::sim;
use tsfc::spec;

fn one_run(spec: &spec::Spec, scenario: &str, run: &str) -> spec::Scenario {
    let mut sc = sim::find_scenario(spec, Some(scenario)).unwrap().clone();
    sc.runs.retain(|r| r.label == run);
    assert_eq!(sc.runs.len(), 1, "{scenario}/{run}");
    sc
}

fn scenarios(c: &mut Criterion) {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let solver = ClarabelSolver::default();
    let mut g = c.benchmark_group("simulate/quad");
    g.sample_size(10);
    for (scenario, run) in [
        ("continuous", "d-region"),
        ("continuous_ideal", "tanaka-wang"),
        ("hybrid", "pdlf"),
        ("hybrid", "mpc-offline"),
        ("hybrid_rigid", "mpc-offline"),
    ] {
        let sc = one_run(&s, scenario, run);
        g.bench_function(format!("{scenario}/{run}"), |b| {
            b.iter(|| black_box(sim::simulate(&s, &sc, &solver).unwrap()))
        });
    }
    // Online MPC on tsfc's warm-started interior-point solver (the default), and the same
    // run with every step on Clarabel for comparison.
    let online = one_run(&s, "hybrid", "mpc-online");
    let mut on_clarabel = online.clone();
    on_clarabel.runs[0].online_solver = spec::OnlineSolver::Clarabel;
    g.measurement_time(std::time::Duration::from_secs(1));
    for (name, sc) in [
        ("hybrid/mpc-online", &online),
        ("hybrid/mpc-online-clarabel", &on_clarabel),
    ] {
        let r = sim::simulate(&s, sc, &solver).unwrap();
        for c in &r.runs[0].controllers {
            eprintln!(
                "{name} {}: {} solves, median {:.2} ms, max {:.2} ms, median {} iterations, {} re-solved by Clarabel, {} fallbacks",
                c.design,
                c.mpc_solves,
                c.mpc_solve_time_median_s.unwrap_or(0.0) * 1e3,
                c.mpc_solve_time_max_s.unwrap_or(0.0) * 1e3,
                c.mpc_iterations_median.unwrap_or(0),
                c.mpc_retries,
                c.mpc_fallbacks
            );
        }
        g.bench_function(name, |b| b.iter(|| black_box(sim::simulate(&s, sc, &solver).unwrap())));
    }
    g.finish();
}

criterion_group!(benches, scenarios);
criterion_main!(benches);
