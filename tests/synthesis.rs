//! Synthesis through the library on cases with analytic answers.
use std::path::Path;
use tsfc::lmi::SolverStatus;
use tsfc::lmi::clarabel::{ClarabelSolver, KktMethod};
use tsfc::results::{DesignResult, Verdict};
use tsfc::verify::infeasibility::InfeasibilityCheck;
use tsfc::{spec, synth};

fn synth_src(src: &str, kkt: KktMethod) -> Vec<DesignResult> {
    let s = spec::parse(Path::new("inline.toml"), src).unwrap();
    let solver = ClarabelSolver {
        kkt,
        ..Default::default()
    };
    synth::run(&s, &[], &solver).unwrap().designs
}

/// x' = a x + s u, s in [-1, 1]: Tanaka–Wang is feasible iff a < 0, and with the
/// normalization X >= 1, conditions <= -1 (He doubles scalars) the local conditions give
/// M1 - M2 >= 2aX + 1 and the pair gives M1 - M2 <= -2aX - 1/2, so X >= 3/(8|a|):
/// the optimal t (X <= t) is max(1, 3/(8|a|)).
fn flip(a: f64) -> String {
    format!(
        r#"
[parameters]
a = {a}
[signals]
states = ["x"]
inputs = ["u"]
external = ["sm"]
[subsystems.flip]
states = ["x"]
inputs = ["u"]
premises = [{{ name = "s", expr = "sm", bounds = [-1, 1] }}]
A = [["a"]]
B = [["s"]]
[designs.tw]
subsystem = "flip"
theorem = "tanaka-wang"
"#
    )
}

#[test]
fn input_flip_boundary_is_at_a_equal_zero() {
    for kkt in [KktMethod::Faer, KktMethod::Qdldl] {
        for a in [-2.0, -0.1, -0.01] {
            let d = &synth_src(&flip(a), kkt)[0];
            assert!(d.feasible, "a = {a}: {:?}", d.verdict);
            let t_star = f64::max(1.0, 3.0 / (8.0 * a.abs()));
            assert!(
                (d.solver.objective - t_star).abs() < 1e-5 * t_star,
                "a = {a}: t = {} vs {t_star}",
                d.solver.objective
            );
            let v = d.verification.as_ref().unwrap();
            assert!(v.passed && v.max_local_real < 0.0 && v.max_cross_real < 0.0);
            assert_eq!(v.lmis_checked, 4, "X, two local, one pair");
        }
        for a in [0.01, 0.5] {
            let d = &synth_src(&flip(a), kkt)[0];
            assert!(!d.feasible, "a = {a} must be infeasible");
            assert_eq!(d.verdict, Verdict::Infeasible);
            assert!(
                d.rules.iter().all(|r| r.k.is_none()),
                "no gains for an infeasible design"
            );
        }
    }
}

/// One rule, x' = a x + b u, D-region disk: the verified local pole a − bK lies in the disk.
#[test]
fn scalar_d_region_places_the_pole() {
    let src = r#"
[signals]
states = ["x"]
inputs = ["u"]
[subsystems.s]
states = ["x"]
inputs = ["u"]
A = [[2.0]]
B = [[0.5]]
[designs.dr]
subsystem = "s"
theorem = "d-region"
center = -6
radius = 1.5
"#;
    let d = &synth_src(src, KktMethod::Faer)[0];
    assert!(d.feasible);
    let k = d.rules[0].k.as_ref().unwrap()[0][0];
    let pole = 2.0 - 0.5 * k;
    assert!((pole + 6.0).abs() < 1.5, "pole {pole} outside the disk");
    let v = d.verification.as_ref().unwrap();
    assert!((v.local_poles[0].poles[0][0] - pole).abs() < 1e-9);
    assert!(v.region.as_ref().unwrap().local_poles_inside);
}

#[test]
fn quad_designs_verify_and_drop_implied_pairs() {
    let src = std::fs::read_to_string("specs/quad.toml").unwrap();
    let designs = synth_src(&src, KktMethod::Faer);
    assert_eq!(
        designs.iter().take(4).map(|d| d.name.as_str()).collect::<Vec<_>>(),
        ["attitude_tw", "altitude_tw", "attitude_dr", "altitude_dr"]
    );
    for d in &designs {
        assert!(d.feasible, "{}: {:?} {:?}", d.name, d.verdict, d.warnings);
        let v = d.verification.as_ref().unwrap();
        if d.period.is_some() {
            assert!(v.max_local_radius < 1.0, "{}", d.name);
        } else {
            assert!(v.max_local_real < 0.0, "{}", d.name);
        }
        // every rule gets a gain, with the dimensions u = -K x needs
        for r in &d.rules {
            let k = r.k.as_ref().unwrap();
            assert_eq!((k.len(), k[0].len()), (d.inputs.len(), d.states.len()));
        }
    }
    let att = &designs[0];
    // 8 rules with a common B: 1 (X >= I) + 1 (X <= tI) + 8 local LMIs; 28 pairs dropped
    assert_eq!((att.solver.lmis, att.solver.pairs_dropped), (10, 28));
    // verification still re-checks all of them: X > 0, 8 local, 28 pairs
    assert_eq!(att.verification.as_ref().unwrap().lmis_checked, 37);
    let alt = &designs[1];
    assert_eq!(alt.states, ["z", "dz", "int_z"]);
    assert_eq!((alt.solver.lmis, alt.solver.pairs_dropped), (5, 0));
    // every design that places poles (D-region, Theorem 4) has its local poles in its disk
    for d in designs
        .iter()
        .filter(|d| d.verification.as_ref().unwrap().region.is_some())
    {
        assert!(
            d.verification
                .as_ref()
                .unwrap()
                .region
                .as_ref()
                .unwrap()
                .local_poles_inside,
            "{}",
            d.name
        );
    }
    // the attitude disk: real parts of the local poles in [-15, -5]
    for lp in &designs[2].verification.as_ref().unwrap().local_poles {
        for p in &lp.poles {
            assert!(p[0] < -5.0 && p[0] > -15.0, "{p:?}");
        }
    }
}

#[test]
fn unstable_uncontrollable_mode_is_infeasible() {
    let src = std::fs::read_to_string("examples/uncontrollable.toml").unwrap();
    let d = &synth_src(&src, KktMethod::Faer)[0];
    assert_eq!(d.verdict, Verdict::Infeasible);
    assert_eq!(d.model.uncontrollable_rules, vec![1]);
    // the same structure with a stable uncontrolled mode is stabilizable: feasible
    let stable = src.replace("[[1, 0], [0, 3]]", "[[1, 0], [0, -3]]");
    let d = &synth_src(&stable, KktMethod::Faer)[0];
    assert!(d.feasible);
}

#[test]
fn pendulum_example_is_feasible_with_distinct_b() {
    let src = std::fs::read_to_string("examples/pendulum.toml").unwrap();
    let designs = synth_src(&src, KktMethod::Faer);
    for d in &designs {
        assert!(d.feasible, "{}", d.name);
        assert!(!d.model.common_b);
        assert_eq!(d.solver.pairs_dropped, 0);
    }
    // the paper's vertex values
    let a = &designs[0].rules;
    assert!((a[0].a[1][0] - 17.294).abs() < 1e-3 && (a[1].a[1][0] - 9.360).abs() < 1e-3);
    assert!((a[0].b[1][0] + 0.17647).abs() < 1e-4 && (a[1].b[1][0] + 0.005235).abs() < 1e-5);
}

/// tsfc's own interior-point solver is a general `SdpSolver`: on every design of the quad
/// spec it reaches the same verdict as Clarabel, its answers pass the same independent
/// verification, and the optimal objectives agree.
#[test]
fn interior_point_solver_agrees_with_clarabel_on_the_quad_designs() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let clarabel = synth::run(&s, &[], &ClarabelSolver::default()).unwrap().designs;
    let ipm = synth::run(&s, &[], &tsfc::lmi::ipm::InteriorPointSolver::default())
        .unwrap()
        .designs;
    assert_eq!(clarabel.len(), ipm.len());
    let mut compared = 0;
    for (c, i) in clarabel.iter().zip(&ipm) {
        assert_eq!(c.verdict, i.verdict, "{}: {:?} vs {:?}", c.name, c.solver, i.solver);
        let converged = |st: SolverStatus| matches!(st, SolverStatus::Solved | SolverStatus::AlmostSolved);
        if converged(c.solver.status) && converged(i.solver.status) {
            let (a, b) = (c.solver.objective, i.solver.objective);
            assert!(
                (a - b).abs() <= 1e-4 * a.abs().max(1.0),
                "{}: objective {a} (Clarabel) vs {b} (tsfc-ipm)",
                c.name
            );
            compared += 1;
        }
    }
    assert!(compared >= 15, "only {compared} objectives compared");
}

/// tsfc-ipm asked for a dual point on every solve, each checked by `lmi::dual` from the
/// problem itself: (objective, bound for points no larger than the answer) per solved run.
struct Certifying {
    ipm: tsfc::lmi::ipm::InteriorPointSolver,
    seen: std::sync::Mutex<Vec<(f64, Option<f64>)>>,
}

impl Certifying {
    fn new() -> Self {
        Certifying {
            ipm: tsfc::lmi::ipm::InteriorPointSolver {
                propose_dual: true,
                ..Default::default()
            },
            seen: Default::default(),
        }
    }
}

impl tsfc::lmi::SdpSolver for Certifying {
    fn name(&self) -> &str {
        "certifying tsfc-ipm"
    }
    fn factorization(&self) -> tsfc::lmi::Factorization {
        tsfc::lmi::Factorization::DenseSchur
    }
    fn solve(&self, p: &tsfc::lmi::LmiProblem) -> tsfc::Result<tsfc::lmi::SdpSolution> {
        let sol = self.ipm.solve(p)?;
        if sol.status == SolverStatus::Solved {
            let norm = sol.x.iter().map(|v| v * v).sum::<f64>().sqrt();
            let bound = sol.dual.as_ref().and_then(|z| tsfc::lmi::dual::lower_bound(p, z).ok());
            self.seen
                .lock()
                .unwrap()
                .push((sol.objective, bound.map(|b| b.within(norm))));
        }
        Ok(sol)
    }
}

/// Every solve of the quad designs that tsfc-ipm reports solved comes with a dual point
/// that certifies its objective optimal to 1e-5 (relative; measured: median 2e-8, at most
/// 4e-6), and the bound is never above the objective of a point that verified (weak
/// duality, which a wrongly scaled or mis-ordered dual would break).
#[test]
fn solved_interior_point_answers_carry_a_certified_optimality_bound() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let solver = Certifying::new();
    synth::run(&s, &[], &solver).unwrap();
    let seen = solver.seen.into_inner().unwrap();
    assert!(seen.len() >= 40, "only {} solved runs", seen.len());
    for (objective, bound) in seen {
        let lb = bound.unwrap_or_else(|| panic!("objective {objective}: no certified bound"));
        let scale = objective.abs().max(1.0);
        assert!(
            lb <= objective + 1e-9 * scale && objective - lb <= 1e-5 * scale,
            "objective {objective}, certified lower bound {lb}"
        );
    }
}

/// The rule-scaling series of the benchmarks (Tanaka–Wang on random 6-state, 3-input
/// models whose B differs per rule), 2 to 16 rules: each solved tsfc-ipm objective (the
/// condition-number bound t) is certified optimal to 1e-6 by its dual point (measured:
/// 1.1e-8 to 7.1e-8).
#[test]
fn the_random_rule_series_is_certified_optimal() {
    use rand::{Rng, SeedableRng};
    use tsfc::theorems::tanaka_wang::TanakaWang;
    let solver = Certifying::new();
    for r in [2, 4, 8, 16] {
        let mut rng = rand::rngs::StdRng::seed_from_u64(42);
        let verts = (0..r)
            .map(|_| {
                let a = faer::Mat::from_fn(6, 6, |i, j| {
                    f64::from(u8::from(j == i + 1 && i % 2 == 0)) + 0.3 * rng.random_range(-1.0..1.0)
                });
                let b = faer::Mat::from_fn(6, 3, |i, j| {
                    f64::from(u8::from(i == 2 * j + 1)) + 0.1 * rng.random_range(-1.0..1.0)
                });
                (a, b)
            })
            .collect();
        let model = tsfc::model::TsModel::from_vertices("random", verts);
        let theorem = TanakaWang {
            relaxation: tsfc::spec::Relaxation::TanakaWang,
            alpha: 0.0,
            ellipsoid: None,
        };
        let outcome = synth::attempt(&model, &theorem, &solver).unwrap();
        assert!(outcome.verified(), "{r} rules");
    }
    let seen = solver.seen.into_inner().unwrap();
    assert_eq!(seen.len(), 4, "every size solved");
    for (objective, bound) in seen {
        let lb = bound.expect("a certified bound");
        assert!(
            lb <= objective + 1e-9 * objective && objective - lb <= 1e-6 * objective,
            "t {objective}, certified lower bound {lb}"
        );
    }
}

/// Two PDLF designs whose last iterations used to leave the dual residual at 1e-7 (the
/// Schur matrix numerically indefinite, its shifted factor refined too little): tsfc-ipm
/// now meets its full tolerances on them (solved, not almost-solved) and agrees with
/// Clarabel's objective.
#[test]
fn interior_point_solver_meets_full_tolerance_where_the_schur_matrix_is_ill_conditioned() {
    for (file, name) in [
        ("examples/minimal_discrete.toml", "pdlf"),
        ("specs/quad.toml", "attitude2_pdlf"),
    ] {
        let s = spec::load(Path::new(file)).unwrap();
        let names = [name.to_string()];
        let ipm = &synth::run(&s, &names, &tsfc::lmi::ipm::InteriorPointSolver::default())
            .unwrap()
            .designs[0];
        let clarabel = &synth::run(&s, &names, &ClarabelSolver::default()).unwrap().designs[0];
        assert_eq!(ipm.solver.status, SolverStatus::Solved, "{name}: {:?}", ipm.solver);
        assert!(ipm.feasible, "{name}");
        let (a, b) = (clarabel.solver.objective, ipm.solver.objective);
        assert!((a - b).abs() <= 1e-6 * a.abs().max(1.0), "{name}: {a} vs {b}");
    }
}

/// A fast path whose "solved" answer is garbage (zero gains and Lyapunov matrix): the
/// independent verification rejects it, Clarabel re-solves, and the result names Clarabel
/// and says why.
struct GarbageFirst {
    reference: ClarabelSolver,
}

impl tsfc::lmi::SdpSolver for GarbageFirst {
    fn name(&self) -> &str {
        "garbage"
    }
    fn factorization(&self) -> tsfc::lmi::Factorization {
        tsfc::lmi::Factorization::DenseSchur
    }
    fn solve(&self, p: &tsfc::lmi::LmiProblem) -> tsfc::Result<tsfc::lmi::SdpSolution> {
        Ok(tsfc::lmi::SdpSolution {
            status: SolverStatus::Solved,
            x: vec![0.0; p.n_scalars()],
            objective: 0.0,
            iterations: 1,
            solve_time_s: 0.0,
            dual: None,
        })
    }
    fn fallback(&self) -> Option<&dyn tsfc::lmi::SdpSolver> {
        Some(&self.reference)
    }
}

#[test]
fn an_unverified_fast_answer_falls_back_to_clarabel_and_is_reported() {
    let s = spec::load(Path::new("examples/minimal_continuous.toml")).unwrap();
    let solver = GarbageFirst {
        reference: ClarabelSolver::default(),
    };
    let d = &synth::run(&s, &[], &solver).unwrap().designs[0];
    assert_eq!(d.verdict, tsfc::results::Verdict::Feasible);
    assert_eq!(d.solver.name, "clarabel");
    assert!(
        d.warnings
            .iter()
            .any(|w| w.contains("garbage's answer") && w.contains("re-solved by clarabel")),
        "{:?}",
        d.warnings
    );
    // the default solver answers these itself, verified, without falling back
    let auto = &synth::run(&s, &[], &tsfc::AutoSolver::default()).unwrap().designs[0];
    assert_eq!(auto.verdict, tsfc::results::Verdict::Feasible);
    assert_eq!(auto.solver.name, "tsfc-ipm");
    assert!(!auto.warnings.iter().any(|w| w.contains("re-solved")));
}

/// The default solver keeps tsfc-ipm's infeasibility claim when its Farkas certificate
/// checks (no Clarabel re-solve); the verdict says to which radius it is proved.
#[test]
fn the_default_solvers_infeasibility_verdicts_are_certified() {
    let s = spec::load(Path::new("examples/input_flip_infeasible.toml")).unwrap();
    for d in synth::run(&s, &[], &tsfc::AutoSolver::default()).unwrap().designs {
        assert_eq!(d.verdict, tsfc::results::Verdict::Infeasible, "{}", d.name);
        assert_eq!(d.solver.name, "tsfc-ipm", "{}", d.name);
        assert!(!d.warnings.iter().any(|w| w.contains("re-solved")), "{:?}", d.warnings);
        // no solution shorter than 1e6 (1.4e13 measured)
        match &d.infeasibility {
            Some(InfeasibilityCheck::Certified { radius, value, .. }) => {
                assert!(*value < 0.0 && radius.is_none_or(|r| r > 1e6), "{:?}", d.infeasibility)
            }
            other => panic!("{}: {other:?}", d.name),
        }
    }
    // Clarabel's certificate checks too
    for d in synth::run(&s, &[], &ClarabelSolver::default()).unwrap().designs {
        assert_eq!(d.verdict, tsfc::results::Verdict::Infeasible, "{}", d.name);
        assert!(d.infeasibility.as_ref().is_some_and(InfeasibilityCheck::certified));
    }
}

/// A solver that claims infeasibility with a forged certificate: the identity (which pairs
/// positively with the feasible problem's data) or none. The claim is not taken: the
/// verdict is inconclusive and says why.
struct ClaimsInfeasible {
    certificate: bool,
}

impl tsfc::lmi::SdpSolver for ClaimsInfeasible {
    fn name(&self) -> &str {
        "claims-infeasible"
    }
    fn factorization(&self) -> tsfc::lmi::Factorization {
        tsfc::lmi::Factorization::DenseSchur
    }
    fn solve(&self, p: &tsfc::lmi::LmiProblem) -> tsfc::Result<tsfc::lmi::SdpSolution> {
        let forged = p
            .constraints()
            .map(|c| faer::Mat::<f64>::identity(c.expr.rows(), c.expr.rows()))
            .collect();
        Ok(tsfc::lmi::SdpSolution {
            status: SolverStatus::PrimalInfeasible,
            x: Vec::new(),
            objective: f64::NAN,
            iterations: 1,
            solve_time_s: 0.0,
            dual: self.certificate.then_some(forged),
        })
    }
}

#[test]
fn an_infeasibility_claim_whose_certificate_does_not_check_is_inconclusive() {
    let s = spec::load(Path::new("examples/minimal_continuous.toml")).unwrap();
    for certificate in [true, false] {
        let d = &synth::run(&s, &[], &ClaimsInfeasible { certificate }).unwrap().designs[0];
        assert_eq!(d.verdict, tsfc::results::Verdict::Inconclusive, "{:?}", d.infeasibility);
        let Some(InfeasibilityCheck::NotCertified { reason }) = &d.infeasibility else {
            panic!("{:?}", d.infeasibility)
        };
        let expected = if certificate {
            "excludes only points"
        } else {
            "no certificate"
        };
        assert!(reason.contains(expected), "{reason}");
    }
}

/// The designs of a spec are synthesized in parallel: the results, and the first error in
/// the spec's order, do not depend on the thread count (only the measured times do).
#[test]
fn the_thread_count_does_not_change_the_results() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let names: Vec<String> = [
        "attitude_tw",
        "altitude_fly",
        "attitude_pdlf",
        "altitude_dr",
        "altitude_mpc",
    ]
    .map(String::from)
    .to_vec();
    let on = |threads: usize, options: &synth::SynthOptions| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| synth::run_with(&s, &names, &tsfc::AutoSolver::default(), options))
    };
    let untimed = |r: tsfc::results::ResultsFile| {
        let mut v = serde_json::to_value(&r.designs).unwrap();
        strip_times(&mut v);
        v
    };
    let options = synth::SynthOptions::default();
    let one = untimed(on(1, &options).unwrap());
    assert_eq!(one.as_array().unwrap().len(), names.len());
    assert_eq!(
        one,
        untimed(on(2, &options).unwrap()),
        "the thread count changed the designs"
    );
    let capped = synth::SynthOptions {
        max_rules: 1,
        ..Default::default()
    };
    for threads in [1, 2] {
        let e = on(threads, &capped).unwrap_err().to_string();
        assert!(e.contains("designs.attitude_tw:"), "{threads} threads: {e}");
    }
}

/// Removes every measured duration (`*_time_s`) from a results value.
fn strip_times(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| !k.ends_with("time_s"));
            m.values_mut().for_each(strip_times);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_times),
        _ => {}
    }
}

/// The discrete oscillator with a premise nothing depends on (`0*x2sq`): 4 rules that are 2
/// distinct models, a B that varies (so pairs are posed), and one design of each discrete
/// kind.
const TWIN_DISCRETE: &str = r#"
[parameters]
mu = 1.0
[signals]
states = ["x1", "x2"]
inputs = ["u"]
[subsystems.osc]
time = "discrete"
period = 0.05
discretization = "euler"
states = ["x1", "x2"]
inputs = ["u"]
premises = [
  { name = "x1sq", expr = "x1^2", bounds = [0, 4] },
  { name = "x2sq", expr = "x2^2", bounds = [0, 1] },
]
A = [[0, 1], [-1, "mu*(1 - x1sq) + 0*x2sq"]]
B = [[0], ["1 + 0.2*x1sq"]]
[designs.pdlf]
subsystem = "osc"
theorem = "klug-pdlf"
alpha = 1.0
[designs.pdlf_tuan]
subsystem = "osc"
theorem = "klug-pdlf"
alpha = 1.0
relaxation = "tuan"
[designs.cqlf]
subsystem = "osc"
theorem = "klug-pdlf"
alpha = 1.0
common_q = true
[designs.mpc]
subsystem = "osc"
theorem = "feng-mpc"
x0 = [1, 0]
Q = [1, 1]
R = [1]
"#;

/// Rules with the same `(A_i, B_i)` share their variables in the SDP the solver runs
/// (theory.md §1, "Duplicate rules"): on every design of a model with twins, that SDP is
/// smaller, its optimum is the optimum of the SDP as built (solved here without ties), the
/// answer verifies on every rule, and twins get the same gains.
#[test]
fn twin_rules_share_their_variables_and_lose_nothing() {
    use tsfc::lmi::SdpSolver;
    let quad = spec::load(Path::new("specs/quad.toml")).unwrap();
    let twins = spec::parse(Path::new("twins.toml"), TWIN_DISCRETE).unwrap();
    let solver = tsfc::lmi::ipm::InteriorPointSolver::default();
    let mut compared = Vec::new();
    for s in [&quad, &twins] {
        let models = synth::models(s).unwrap();
        for d in &s.designs {
            let model = &models[d.subsystem];
            let first_twin = model.first_twin();
            // (A decay search's designs are compared at the spec's own rate.)
            if first_twin.iter().enumerate().all(|(i, &j)| i == j) {
                continue;
            }
            let cond = tsfc::theorems::condition(&d.theorem, model);
            let built = cond.build(model);
            let untied = solver.solve(&built.problem).unwrap();
            let tied = synth::attempt(model, cond.as_ref(), &solver).unwrap();
            assert!(tied.verified(), "{}: {:?}", d.name, tied.notes);
            let size = tied.tied.unwrap_or_else(|| panic!("{}: nothing tied", d.name));
            assert!(
                size.lmis < built.lmis && size.variables < built.problem.n_scalars(),
                "{}: {size:?}",
                d.name
            );
            assert_eq!(
                size.rules,
                first_twin.iter().enumerate().filter(|&(i, &j)| i == j).count()
            );
            let (a, b) = (untied.objective, tied.objective);
            assert!(untied.status == SolverStatus::Solved, "{}: {:?}", d.name, untied.status);
            assert!(
                (a - b).abs() <= 1e-6 * a.abs().max(1.0),
                "{}: objective {a} as built, {b} tied",
                d.name
            );
            let gains = &tied.cert.as_ref().unwrap().gains;
            for (i, &j) in first_twin.iter().enumerate() {
                assert_eq!(gains[i], gains[j], "{}: rules {} and {}", d.name, i + 1, j + 1);
            }
            compared.push(d.name.clone());
        }
    }
    assert_eq!(
        compared,
        [
            "attitude_tw",
            "attitude_dr",
            "attitude_wide_tw",
            "attitude_fly",
            "attitude_wide_dr",
            "pdlf",
            "pdlf_tuan",
            "cqlf",
            "mpc"
        ]
    );
}
