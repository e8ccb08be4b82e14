//! Synthesis benchmarks (criterion): the whole of specs/quad.toml on 1 and 2 threads; every
//! design of specs/quad.toml end to end (SDP build, solve, verification; on Clarabel, and the
//! decay searches also on the default solver); the constrained designs next to unconstrained
//! ones; the online MPC step; and the raw Clarabel solve of random Tanaka–Wang SDPs with 4 and
//! 8 vertices (6 states, 3 inputs, distinct B so all pair LMIs are present), with both KKT
//! factorizations; building a design's SDP alone. Run: `cargo bench --bench synth`.
use criterion::{Criterion, criterion_group, criterion_main};
use faer::Mat;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::path::Path;
use tsfc::lmi::SdpSolver;
use tsfc::lmi::clarabel::{ClarabelSolver, KktMethod};
use tsfc::model::TsModel;
use tsfc::model::sector::memberships;
use tsfc::spec::{Relaxation, TheoremSpec};
use tsfc::theorems::Condition;
use tsfc::theorems::feng_mpc::OnlineMpc;
use tsfc::theorems::tanaka_wang::TanakaWang;
use tsfc::{spec, synth};

fn quad_designs(c: &mut Criterion) {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&spec).unwrap();
    let solver = ClarabelSolver::default();
    let mut g = c.benchmark_group("synth/quad");
    g.sample_size(10);
    for d in &spec.designs {
        let m = &models[d.subsystem];
        g.bench_function(&d.name, |b| {
            b.iter(|| black_box(synth::synthesize(&spec, d, m, &solver).unwrap()))
        });
    }
    g.finish();
}

/// All 24 designs of specs/quad.toml on the default solver, as `tsfc synth specs/quad.toml`
/// runs them (one design per thread), with 1 and 2 threads.
fn whole_spec(c: &mut Criterion) {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let auto = tsfc::AutoSolver::default();
    let mut g = c.benchmark_group("synth/quad-spec");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("auto/{threads}-threads"), |b| {
            b.iter(|| black_box(pool.install(|| synth::run(&spec, &[], &auto)).unwrap()))
        });
    }
    g.finish();
}

/// The decay searches of specs/quad.toml on the default solver (tsfc-ipm, Clarabel as
/// fallback), end to end: where the bisection's failing probes cost most.
fn decay_searches(c: &mut Criterion) {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&spec).unwrap();
    let auto = tsfc::AutoSolver::default();
    let mut g = c.benchmark_group("synth/decay-search");
    g.sample_size(10);
    for name in ["attitude_fly", "altitude_fly", "attitude_fastest"] {
        let d = spec.designs.iter().find(|d| d.name == name).unwrap();
        let m = &models[d.subsystem];
        g.bench_function(format!("{name}/auto"), |b| {
            b.iter(|| black_box(synth::synthesize(&spec, d, m, &auto).unwrap()))
        });
    }
    g.finish();
}

/// One solve and verification of a constrained design (theory.md §10) next to the same
/// theorem at the same decay with the constraints removed, and the solve alone (`/solve`):
/// the cost of the limits per solve (a decay search multiplies it by its solve count,
/// reported by synth), on Clarabel and on the default solver (tsfc-ipm, Clarabel as
/// fallback).
fn constrained_designs(c: &mut Criterion) {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&spec).unwrap();
    let clarabel = ClarabelSolver::default();
    let auto = tsfc::AutoSolver::default();
    let solvers: [(&str, &dyn SdpSolver); 2] = [("clarabel", &clarabel), ("auto", &auto)];
    let mut g = c.benchmark_group("synth/constrained");
    g.sample_size(10);
    for (name, alpha) in [
        ("attitude_fly", Some(2.0)),
        ("altitude_fly", Some(0.3)),
        ("attitude_pdlf_fly", None),
        ("altitude_pdlf_fly", None),
    ] {
        let d = spec.designs.iter().find(|d| d.name == name).unwrap();
        let mut constrained = d.theorem.clone();
        if let (
            TheoremSpec::TanakaWang {
                alpha: a, constraints, ..
            },
            Some(v),
        ) = (&mut constrained, alpha)
        {
            *a = v;
            constraints.decay_search = false;
        }
        let mut free = constrained.clone();
        match &mut free {
            TheoremSpec::TanakaWang { constraints, .. } | TheoremSpec::KlugPdlf { constraints, .. } => {
                *constraints = Default::default()
            }
            _ => unreachable!("{name} is a Theorem 1 or 4 design"),
        }
        let m = &models[d.subsystem];
        for (kind, t) in [("constrained", &constrained), ("unconstrained", &free)] {
            let cond = tsfc::theorems::condition(t, m);
            for (sname, solver) in solvers {
                let a = synth::attempt(m, cond.as_ref(), solver).unwrap();
                assert!(a.verified(), "{name} {kind} {sname}");
                eprintln!(
                    "{name} {kind} {sname}: {:?} after {} iterations",
                    a.status, a.iterations
                );
                g.bench_function(format!("{name}/{kind}/{sname}"), |b| {
                    b.iter(|| black_box(synth::attempt(m, cond.as_ref(), solver).unwrap()))
                });
                // the solve alone: the SDP built (tied when rules have twins, as synth
                // solves it; theory.md §1) and solved, not verified
                g.bench_function(format!("{name}/{kind}/{sname}/solve"), |b| {
                    b.iter(|| {
                        let built = cond.build(m);
                        let tied = built.problem.tied(&built.twin_ties(&m.first_twin()));
                        black_box(
                            solver
                                .solve(tied.as_ref().map_or(&built.problem, |t| &t.problem))
                                .unwrap(),
                        )
                    })
                });
            }
        }
    }
    g.finish();
}

/// One online (receding-horizon) MPC step of the 4-rule discrete attitude model at the
/// design state, memberships of an off-center premise point.
fn online_mpc_step(c: &mut Criterion) {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&spec).unwrap();
    let d = spec.designs.iter().find(|d| d.name == "attitude_mpc").unwrap();
    let TheoremSpec::FengMpc(m) = &d.theorem else {
        unreachable!()
    };
    let model = &models[d.subsystem];
    let online = OnlineMpc::new(model, m).unwrap();
    let solver = ClarabelSolver::default();
    let h = memberships(&model.premises, &[1.5, -2.0]);
    let x = [0.8, 0.1, 0.8, -0.2, -0.3, 0.05];
    let st = online.step(&x, &h, &solver).unwrap();
    let checker = tsfc::verify::online::OnlineVerifier::of(&online);
    eprintln!(
        "online step: status {}, verified {}, {} iterations, u = {:?}",
        st.status.as_str(),
        checker.check_step(&h, &st).passed,
        st.iterations,
        st.u
    );
    c.bench_function("online-mpc-step/attitude-4-rules", |b| {
        b.iter(|| black_box(online.step(&x, &h, &solver).unwrap()))
    });
    // tsfc's interior-point solver: from the default point, and warm-started as in a
    // simulation, alternating between two nearby states (one 50 ms sample apart).
    let cold = tsfc::lmi::ipm::InteriorPointSolver::default();
    c.bench_function("online-mpc-step/attitude-4-rules/ipm-cold", |b| {
        b.iter(|| black_box(online.step(&x, &h, &cold).unwrap()))
    });
    let warm = tsfc::lmi::ipm::WarmStarted::default();
    let x2 = [0.78, 0.12, 0.79, -0.21, -0.29, 0.06];
    let mut flip = false;
    c.bench_function("online-mpc-step/attitude-4-rules/ipm-warm", |b| {
        b.iter(|| {
            flip = !flip;
            black_box(online.step(if flip { &x } else { &x2 }, &h, &warm).unwrap())
        })
    });
    for (name, st) in [
        ("cold", online.step(&x, &h, &cold).unwrap()),
        ("warm", online.step(&x2, &h, &warm).unwrap()),
    ] {
        eprintln!(
            "online step, ipm {name}: status {}, verified {}, {} iterations, gamma {}",
            st.status.as_str(),
            checker.check_step(&h, &st).passed,
            st.iterations,
            st.gamma
        );
    }
}

/// Random vertices around a stabilizable nominal (chain of integrators with inputs on the
/// rate rows), perturbed enough that the SDP is not trivial.
fn random_model(r: usize, seed: u64) -> TsModel {
    let mut rng = StdRng::seed_from_u64(seed);
    let (n, m) = (6, 3);
    let verts = (0..r)
        .map(|_| {
            let a = Mat::from_fn(n, n, |i, j| {
                let nominal = if j == i + 1 && i % 2 == 0 { 1.0 } else { 0.0 };
                nominal + 0.3 * rng.random_range(-1.0..1.0)
            });
            let b = Mat::from_fn(n, m, |i, j| {
                let nominal = if i == 2 * j + 1 { 1.0 } else { 0.0 };
                nominal + 0.1 * rng.random_range(-1.0..1.0)
            });
            (a, b)
        })
        .collect();
    TsModel::from_vertices("random", verts)
}

fn raw_solves(c: &mut Criterion) {
    for r in [4, 8] {
        let model = random_model(r, 42);
        let built = TanakaWang {
            relaxation: Relaxation::TanakaWang,
            alpha: 0.0,
            ellipsoid: None,
        }
        .build(&model);
        for (kkt, name) in [(KktMethod::Faer, "faer"), (KktMethod::Qdldl, "qdldl")] {
            let solver = ClarabelSolver {
                kkt,
                ..Default::default()
            };
            let sol = solver.solve(&built.problem).unwrap();
            eprintln!(
                "tw random {r} vertices ({} LMIs, {} variables), kkt {name}: status {}, {} iterations",
                built.lmis,
                built.problem.n_scalars(),
                sol.status.as_str(),
                sol.iterations
            );
            c.bench_function(&format!("solve/tanaka-wang/{r}-vertices-6x3/{name}"), |b| {
                b.iter(|| black_box(solver.solve(&built.problem).unwrap()))
            });
        }
    }
}

/// The SDP alone (built once) of the quad's heavier designs, on Clarabel and on tsfc's dense
/// interior-point method (the default solver's fast path; issue 16 item 2).
fn offline_solvers(c: &mut Criterion) {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&spec).unwrap();
    let mut g = c.benchmark_group("solve/quad");
    g.sample_size(20);
    for name in [
        "attitude_tw",
        "attitude_dr",
        "attitude_pdlf",
        "attitude_fly",
        "attitude_mpc",
    ] {
        let d = spec.designs.iter().find(|d| d.name == name).unwrap();
        let model = &models[d.subsystem];
        let built = tsfc::theorems::condition(&d.theorem, model).build(model);
        let ipm = tsfc::lmi::ipm::InteriorPointSolver::default();
        let clarabel = ClarabelSolver::default();
        for (label, solver) in [("clarabel", &clarabel as &dyn SdpSolver), ("tsfc-ipm", &ipm)] {
            let sol = solver.solve(&built.problem).unwrap();
            eprintln!(
                "{name} on {label}: {} variables, {} LMIs, status {}, {} iterations, objective {:.9}",
                built.problem.n_scalars(),
                built.lmis,
                sol.status.as_str(),
                sol.iterations,
                sol.objective
            );
            g.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| black_box(solver.solve(&built.problem).unwrap()))
            });
        }
    }
    g.finish();
}

/// Building the SDP of a design (no solve): every probe of a decay search builds its own.
fn sdp_builds(c: &mut Criterion) {
    let spec = spec::load(Path::new("specs/quad.toml")).unwrap();
    let models = synth::models(&spec).unwrap();
    let mut g = c.benchmark_group("synth/build");
    for name in ["attitude_pdlf", "attitude_fly", "attitude_pdlf_fly", "attitude_mpc"] {
        let d = spec.designs.iter().find(|d| d.name == name).unwrap();
        let m = &models[d.subsystem];
        let cond = tsfc::theorems::condition(&d.theorem, m);
        g.bench_function(name, |b| b.iter(|| black_box(cond.build(m))));
    }
    g.finish();
}

criterion_group!(
    benches,
    sdp_builds,
    whole_spec,
    quad_designs,
    decay_searches,
    constrained_designs,
    online_mpc_step,
    raw_solves,
    offline_solvers
);
criterion_main!(benches);
