//! Discrete-time synthesis (Theorems 4 and 5, compensation, relaxation) on cases with known
//! answers.
use faer::Mat;
use std::path::Path;
use tsfc::lmi::auto::AutoSolver;
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::lmi::{SdpSolver, SolverStatus};
use tsfc::model::TsModel;
use tsfc::results::{DesignResult, Verdict};
use tsfc::spec::{self, Relaxation, TheoremSpec};
use tsfc::synth::{self, attempt};
use tsfc::theorems::feng_mpc::OnlineMpc;
use tsfc::theorems::klug_pdlf::KlugPdlf;
use tsfc::theorems::tanaka_wang::TanakaWang;
use tsfc::verify::online::OnlineVerifier;

mod common;
use common::ClaimsInfeasible;

fn synth_src(src: &str) -> Vec<DesignResult> {
    let s = spec::parse(Path::new("inline.toml"), src).unwrap();
    synth::run(&s, &[], &ClarabelSolver::default()).unwrap().designs
}

/// Two scaled rotations `ρ R(θ)`, B = 0 (autonomous): a common P with A_i' P A_i < λ P exists
/// iff ρ² < λ (P = I works, and ρ² is the spectral radius squared).
fn rotations(rho: f64) -> TsModel {
    let rot = |th: f64| Mat::from_fn(2, 2, |i, j| rho * [[th.cos(), -th.sin()], [th.sin(), th.cos()]][i][j]);
    let b = Mat::<f64>::zeros(2, 1);
    let mut m = TsModel::from_vertices("rot", vec![(rot(0.3), b.clone()), (rot(1.1), b)]);
    m.time = tsfc::spec::TimeDomain::Discrete {
        period: 0.1,
        method: None,
    };
    m
}

#[test]
fn theorem4_common_q_is_the_quadratic_stability_test() {
    let solver = ClarabelSolver::default();
    for (rho, lambda, feasible) in [
        (0.9, 1.0, true),
        (0.9, 0.85, true),
        (0.9, 0.79, false),
        (1.05, 1.0, false),
        (0.5, 0.26, true),
        (0.5, 0.24, false),
    ] {
        for common_q in [true, false] {
            let a = attempt(
                &rotations(rho),
                &KlugPdlf {
                    lambda,
                    common_q,
                    relaxation: Relaxation::TanakaWang,
                    ellipsoid: None,
                },
                &solver,
            )
            .unwrap();
            assert_eq!(
                a.verified(),
                feasible,
                "rho {rho}, lambda {lambda}, common_q {common_q}: {:?}",
                a.status
            );
            if feasible {
                let v = a.verification.as_ref().unwrap();
                assert!(v.max_local_radius < lambda.sqrt());
                assert!(v.region.as_ref().unwrap().local_poles_inside);
            }
        }
    }
}

/// A rotating plant of radius ρ whose angle is the premise `th = x1`, B = 0, with a
/// Theorem 4 λ search.
fn rotating_plant(rho: f64) -> String {
    format!(
        r#"
[parameters]
rho = {rho}
[signals]
states = ["x1", "x2"]
inputs = ["u"]
[subsystems.s]
time = "discrete"
period = 0.1
states = ["x1", "x2"]
inputs = ["u"]
premises = [{{ name = "th", expr = "x1", bounds = [0.3, 1.1] }}]
A = [["rho*(1 - (th - 0.3)*0.5)", "-rho*th*0.8"], ["rho*th*0.8", "rho*(1 - (th - 0.3)*0.5)"]]
B = [[0], [0]]
[designs.fast]
subsystem = "s"
theorem = "klug-pdlf"
decay_search = true
"#
    )
}

#[test]
fn lambda_bisection_brackets_rho_squared_and_is_monotone() {
    let src = rotating_plant;
    // vertices: rho (c - s; s c) with c, s affine in th — not exact rotations, so compare the
    // bracket with the spectral radius bound: lambda_min >= max_i rho(A_i)^2.
    let d = &synth_src(&src(0.7))[0];
    assert!(d.feasible);
    let decay = d.decay.as_ref().unwrap();
    let [lo, hi] = decay.search_bracket.unwrap();
    assert!(hi - lo <= 1e-3 + 1e-12 && lo < hi, "{lo} {hi}");
    let rad = d.verification.as_ref().unwrap().max_local_radius;
    assert!(
        hi >= rad * rad,
        "lambda {hi} below the spectral radius bound {}",
        rad * rad
    );
    // monotone: feasibility at a grid of lambda switches once, at the bracket
    let s = spec::parse(Path::new("inline.toml"), &src(0.7)).unwrap();
    let model = &synth::models(&s).unwrap()[0];
    let solver = ClarabelSolver::default();
    let verdicts: Vec<bool> = (1..=20)
        .map(|k| {
            let lambda = k as f64 / 20.0;
            attempt(
                model,
                &KlugPdlf {
                    lambda,
                    common_q: false,
                    relaxation: Relaxation::TanakaWang,
                    ellipsoid: None,
                },
                &solver,
            )
            .unwrap()
            .verified()
        })
        .collect();
    let first = verdicts.iter().position(|v| *v).unwrap();
    assert!(verdicts[first..].iter().all(|v| *v), "not monotone: {verdicts:?}");
    assert!(
        (first as f64 + 1.0) / 20.0 >= lo && (first as f64) / 20.0 <= hi + 1e-9,
        "grid switch at {first} vs bracket [{lo}, {hi}]"
    );
}

/// What [`StopsWithItsDual`] does with the reference solver's Farkas certificate.
#[derive(Clone, Copy, Debug)]
enum StopDual {
    Kept,
    Negated,
    Dropped,
}

/// A fast path that turns each infeasibility claim of Clarabel into a breakdown
/// (`numerical-error`), proposing Clarabel's certificate as its dual point (kept, negated or
/// dropped); Clarabel is its fallback.
struct StopsWithItsDual(StopDual, ClarabelSolver);

impl SdpSolver for StopsWithItsDual {
    fn name(&self) -> &str {
        "stops-with-its-dual"
    }
    fn factorization(&self) -> tsfc::lmi::Factorization {
        tsfc::lmi::Factorization::DenseSchur
    }
    fn solve(&self, p: &tsfc::lmi::LmiProblem) -> tsfc::Result<tsfc::lmi::SdpSolution> {
        let mut sol = self.1.solve(p)?;
        if sol.status.claims_infeasible() {
            sol.status = SolverStatus::NumericalError;
            sol.dual = match self.0 {
                StopDual::Kept => sol.dual,
                StopDual::Negated => sol.dual.map(|z| z.into_iter().map(|m| -m).collect()),
                StopDual::Dropped => None,
            };
        }
        Ok(sol)
    }
    fn fallback(&self) -> Option<&dyn SdpSolver> {
        Some(&self.1)
    }
}

/// A probe that stops without an answer but proposes a dual point that checks as a Farkas
/// certificate has a proved failing end: the search needs no confirmation solve. A dual point
/// that does not check (negated, or none) leaves the end to the confirmation, one solve more.
/// Every variant finds the reference solver's bracket, with a certified failing end.
#[test]
fn a_stopped_probe_whose_dual_point_checks_needs_no_confirmation() {
    let s = spec::parse(Path::new("inline.toml"), &rotating_plant(0.7)).unwrap();
    let search = |solver: &dyn SdpSolver| {
        let r = synth::run(&s, &[], solver).unwrap();
        let decay = r.designs[0].decay.clone().unwrap();
        let end = decay.search_failing_end.clone().expect("a checked failing end");
        assert!(end.certified(), "{}: {end:?}", solver.name());
        (decay.search_bracket.unwrap(), decay.search_solves.unwrap())
    };
    let (bracket, solves) = search(&ClarabelSolver::default());
    for (dual, extra) in [(StopDual::Kept, 0), (StopDual::Negated, 1), (StopDual::Dropped, 1)] {
        let (b, n) = search(&StopsWithItsDual(dual, ClarabelSolver::default()));
        assert_eq!(b, bracket, "{dual:?}");
        assert_eq!(n, solves + extra, "{dual:?}: solves");
    }
}

/// Discrete LQR by Riccati iteration (reference for the MPC tests).
fn dlqr(a: &Mat<f64>, b: &Mat<f64>, q: &Mat<f64>, r: &Mat<f64>) -> (Mat<f64>, Mat<f64>) {
    let mut p = q.clone();
    for _ in 0..20000 {
        let s = r + b.transpose() * &p * b;
        let k = s.partial_piv_lu().solve(b.transpose() * &p * a);
        let next = q + a.transpose() * &p * a - a.transpose() * &p * b * &k;
        let diff = (&next - &p).norm_max();
        p = next;
        if diff < 1e-14 * p.norm_max() {
            break;
        }
    }
    let s = r + b.transpose() * &p * b;
    let k = s.partial_piv_lu().solve(b.transpose() * &p * a);
    (p, k)
}
use faer::linalg::solvers::Solve;

const ONE_RULE: &str = r#"
[signals]
states = ["x1", "x2"]
inputs = ["u"]
[subsystems.s]
time = "discrete"
period = 0.1
discretization = "zoh"
states = ["x1", "x2"]
inputs = ["u"]
A = [[0, 1], [2, -0.5]]
B = [[0], [1]]
[designs.mpc]
subsystem = "s"
theorem = "feng-mpc"
x0 = [1, -0.5]
Q = [3, 1]
R = [0.5]
"#;

#[test]
fn mpc_one_rule_recovers_the_lqr_cost_bound() {
    let d = &synth_src(ONE_RULE)[0];
    assert!(d.feasible, "{:?} {:?}", d.verdict, d.warnings);
    let a = Mat::from_fn(2, 2, |i, j| d.rules[0].a[i][j]);
    let b = Mat::from_fn(2, 1, |i, j| d.rules[0].b[i][j]);
    let q = Mat::from_fn(2, 2, |i, j| if i == j { [3.0, 1.0][i] } else { 0.0 });
    let r = Mat::from_fn(1, 1, |_, _| 0.5);
    let (p, k) = dlqr(&a, &b, &q, &r);
    let x0 = Mat::from_fn(2, 1, |i, _| [1.0, -0.5][i]);
    let lqr_cost = (x0.transpose() * &p * &x0)[(0, 0)];
    let mpc = d.mpc.as_ref().unwrap();
    assert!(
        mpc.gamma >= lqr_cost * (1.0 - 1e-6),
        "gamma {} below the LQR cost {lqr_cost}",
        mpc.gamma
    );
    assert!(
        (mpc.gamma - lqr_cost).abs() <= 1e-4 * lqr_cost,
        "gamma {} vs LQR {lqr_cost}",
        mpc.gamma
    );
    let kk = &d.rules[0].k.as_ref().unwrap()[0];
    assert!(
        (kk[0] - k[(0, 0)]).abs() < 1e-3 && (kk[1] - k[(0, 1)]).abs() < 1e-3,
        "K {kk:?} vs LQR {:?}",
        (k[(0, 0)], k[(0, 1)])
    );
}

#[test]
fn mpc_input_bound_holds_on_the_ellipsoid_and_binds() {
    let src = ONE_RULE.replacen("R = [0.5]", "R = [0.5]\ninput_bounds = [[-1.5, 1.5]]", 1);
    let d = &synth_src(&src)[0];
    assert!(d.feasible);
    let v = d.verification.as_ref().unwrap();
    // the input peak and the stated cost bound
    assert_eq!(v.bounds.len(), 2);
    assert!(v.bounds[1].label.contains("stated cost bound") && v.bounds[1].passed);
    let b = &v.bounds[0];
    assert!(b.passed && b.peak <= b.bound * (1.0 + 1e-6), "{b:?}");
    // the LQR gain needs more than 1.5 on this ellipsoid, so the bound is active
    assert!(b.peak > 0.999 * b.bound, "bound not active: {b:?}");
    let unb = &synth_src(ONE_RULE)[0];
    assert!(
        d.mpc.as_ref().unwrap().gamma > unb.mpc.as_ref().unwrap().gamma,
        "a binding bound must cost more"
    );
    // independently: max over {x' X^-1 x <= 1} of |K x| = sqrt(K X K')
    let x = &d.lyapunov.as_ref().unwrap()["X"];
    let k = &d.rules[0].k.as_ref().unwrap()[0];
    let kxk: f64 = (0..2).map(|i| (0..2).map(|j| k[i] * x[i][j] * k[j]).sum::<f64>()).sum();
    assert!(kxk.sqrt() <= 1.5 * (1.0 + 1e-6));
    // an infeasible bound: x0 outside any invariant ellipsoid with |u| <= 1e-3 on this unstable plant
    let tight = ONE_RULE.replacen("R = [0.5]", "R = [0.5]\ninput_bounds = [[-0.001, 0.001]]", 1);
    let d = &synth_src(&tight)[0];
    assert!(!d.feasible);
    assert!(matches!(
        d.verdict,
        Verdict::Infeasible | Verdict::Inconclusive | Verdict::NotVerified
    ));
}

#[test]
fn online_step_equals_lqr_without_bounds_and_scales() {
    let s = spec::parse(Path::new("inline.toml"), ONE_RULE).unwrap();
    let model = &synth::models(&s).unwrap()[0];
    let TheoremSpec::FengMpc(m) = &s.designs[0].theorem else {
        panic!()
    };
    let online = OnlineMpc::new(model, m).unwrap();
    let solver = ClarabelSolver::default();
    let a = &model.rules[0].a;
    let b = &model.rules[0].b;
    let q = Mat::from_fn(2, 2, |i, j| if i == j { [3.0, 1.0][i] } else { 0.0 });
    let (p, k) = dlqr(a, b, &q, &Mat::from_fn(1, 1, |_, _| 0.5));
    for x in [[1.0, -0.5], [0.3, 0.2], [1e-6, 2e-6], [40.0, -10.0]] {
        let st = online.step(&x, &[1.0], &solver).unwrap();
        let check = OnlineVerifier::of(&online).check_step(&[1.0], &st);
        assert!(check.passed, "x = {x:?}: {:?} {:?}", st.status, check.failures);
        let u_lqr = -(k[(0, 0)] * x[0] + k[(0, 1)] * x[1]);
        let scale = (x[0] * x[0] + x[1] * x[1]).sqrt();
        assert!(
            (st.u[0] - u_lqr).abs() <= 1e-4 * scale,
            "x = {x:?}: u {} vs LQR {u_lqr}",
            st.u[0]
        );
        let xv = Mat::from_fn(2, 1, |i, _| x[i]);
        let cost = (xv.transpose() * &p * &xv)[(0, 0)];
        assert!(
            (st.gamma - cost).abs() <= 1e-4 * cost,
            "x = {x:?}: gamma {} vs {cost}",
            st.gamma
        );
    }
    // invalid weights are refused when the online problem is built
    let mut bad = (**m).clone();
    bad.r = vec![vec![0.0]];
    assert!(OnlineMpc::new(model, &bad).is_err());
    let zero = online.step(&[0.0, 0.0], &[1.0], &solver).unwrap();
    assert_eq!(zero.u, vec![0.0]);
    assert!(
        online.step(&[1.0], &[1.0], &solver).is_err(),
        "wrong state length is an error"
    );
}

#[test]
fn online_step_respects_the_input_bound() {
    // The offline design for x0 = [1, -0.5] with |u| <= 1.5 is feasible; its u = -K x0 is a
    // feasible point of the online problem at x0, so the online step must succeed.
    let src = ONE_RULE.replacen("R = [0.5]", "R = [0.5]\ninput_bounds = [[-1.5, 1.5]]", 1);
    let s = spec::parse(Path::new("inline.toml"), &src).unwrap();
    let model = &synth::models(&s).unwrap()[0];
    let TheoremSpec::FengMpc(m) = &s.designs[0].theorem else {
        panic!()
    };
    let online = OnlineMpc::new(model, m).unwrap();
    let solver = ClarabelSolver::default();
    let st = online.step(&[1.0, -0.5], &[1.0], &solver).unwrap();
    let check = OnlineVerifier::of(&online).check_step(&[1.0], &st);
    assert!(
        check.passed,
        "{:?} u = {:?} gamma = {}: {:?}",
        st.status, st.u, st.gamma, check.failures
    );
    assert!(st.u[0].abs() <= 1.5 * (1.0 + 1e-6), "u = {}", st.u[0]);
    // the offline cost bound is an upper bound of the online optimum
    let offline = &synth_src(&src)[0];
    assert!(st.gamma <= offline.mpc.as_ref().unwrap().gamma * (1.0 + 1e-6));
}

#[test]
fn quad_discrete_designs_compensate_omega_r() {
    let src = std::fs::read_to_string("specs/quad.toml").unwrap();
    let s = spec::parse(Path::new("specs/quad.toml"), &src).unwrap();
    let models = synth::models(&s).unwrap();
    let att = models.iter().find(|m| m.subsystem == "attitude_d").unwrap();
    assert_eq!(att.rules.len(), 4);
    let c = att.compensation.as_ref().unwrap();
    assert!(c.unmatched_rule.is_none() && c.max_residual < 1e-12);
    // Gamma(z) = [a2 dtheta / b1, -a4 dphi / b2, 0]' (theory.md §2) at each corner
    let (ixx, jr, l) = (3.82e-3, 3.357e-5, 0.255);
    let (a2, b1) = (jr / ixx, l / ixx);
    for (r, g) in att.rules.iter().zip(c.gammas.as_ref().unwrap()) {
        let dphi = r.corner[0].value;
        let dtheta = r.corner[1].value;
        assert!((g[(0, 0)] - a2 * dtheta / b1).abs() < 1e-12, "rule {}", r.index);
        assert!(
            (g[(1, 0)] + a2 * dphi / b1).abs() < 1e-12,
            "rule {} (a4/b2 = a2/b1 here)",
            r.index
        );
        assert!(g[(2, 0)].abs() < 1e-15);
    }
    // Euler: A_d = I + T A, B_d = T B
    let r1 = &att.rules[0];
    assert!((r1.a[(0, 1)] - 0.05).abs() < 1e-15 && (r1.a[(0, 0)] - 1.0).abs() < 1e-15);
    assert!((r1.b[(1, 0)] - 0.05 * l / ixx).abs() < 1e-12);
    let alt = models.iter().find(|m| m.subsystem == "altitude_d").unwrap();
    // discrete integrator row: xi(k+1) = xi(k) + Tb z(k)
    assert_eq!((alt.rules[0].a[(2, 0)], alt.rules[0].a[(2, 2)]), (0.1, 1.0));
}

#[test]
fn unmatched_external_input_refuses_the_design() {
    let src = std::fs::read_to_string("specs/quad.toml").unwrap().replacen(
        "G = [[0], [\"-a2*dtheta\"], [0], [\"a4*dphi\"], [0], [0]]",
        "G = [[\"a2*dtheta\"], [\"-a2*dtheta\"], [0], [\"a4*dphi\"], [0], [0]]",
        1,
    );
    let s = spec::parse(Path::new("specs/quad.toml"), &src).unwrap();
    let e = synth::run(&s, &["attitude_pdlf".to_string()], &ClarabelSolver::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("subsystems.attitude_d.G") && e.contains("not matched"),
        "{e}"
    );
    // designs on other subsystems are unaffected
    assert!(synth::run(&s, &["altitude_pdlf".to_string()], &ClarabelSolver::default()).is_ok());
}

/// Random continuous 3-rule models with distinct B: Tuan never rejects what Tanaka–Wang accepts.
#[test]
fn tuan_relaxation_contains_the_tanaka_wang_set() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let solver = ClarabelSolver::default();
    let (mut tw_count, mut tuan_count) = (0, 0);
    for _ in 0..12 {
        // around a controllable nominal, with input directions that vary a lot between rules
        let spread = rng.random_range(0.2..1.5);
        let verts: Vec<(Mat<f64>, Mat<f64>)> = (0..4)
            .map(|_| {
                let a = Mat::from_fn(2, 2, |i, j| {
                    [[0.0, 1.0], [1.0, -0.5]][i][j] + spread * rng.random_range(-1.0..1.0)
                });
                let b = Mat::from_fn(2, 1, |i, _| [0.3, 1.0][i] + spread * rng.random_range(-1.0..1.0));
                (a, b)
            })
            .collect();
        let model = TsModel::from_vertices("rand", verts);
        let tw = attempt(
            &model,
            &TanakaWang {
                relaxation: Relaxation::TanakaWang,
                alpha: 0.0,
                ellipsoid: None,
            },
            &solver,
        )
        .unwrap()
        .verified();
        let tuan = attempt(
            &model,
            &TanakaWang {
                relaxation: Relaxation::Tuan,
                alpha: 0.0,
                ellipsoid: None,
            },
            &solver,
        )
        .unwrap()
        .verified();
        assert!(!tw || tuan, "Tuan rejected a Tanaka-Wang-feasible model");
        tw_count += usize::from(tw);
        tuan_count += usize::from(tuan);
    }
    assert!(tw_count > 0, "the sample must contain feasible models to be meaningful");
    assert!(tuan_count >= tw_count);
    eprintln!("feasible: Tanaka-Wang {tw_count}/12, Tuan {tuan_count}/12");
}

#[test]
fn mpc_output_bound_is_imposed_and_reported() {
    let free = &synth_src(ONE_RULE)[0];
    // the unconstrained design's peak of x2(k+1) over its ellipsoid, then ask for less
    let src = ONE_RULE.replacen("R = [0.5]", "R = [0.5]\noutput_bounds = { x2 = 0.9 }", 1);
    let d = &synth_src(&src)[0];
    assert!(d.feasible, "{:?}", d.verdict);
    let b = &d.verification.as_ref().unwrap().bounds;
    assert_eq!(b.len(), 2);
    assert!(b[0].label.contains("max |x2(k+1)|"), "{:?}", b[0]);
    assert!(b[0].passed && b[0].peak <= 0.9 * (1.0 + 1e-6), "{:?}", b[0]);
    assert_eq!(d.mpc.as_ref().unwrap().output_bounds["x2"], 0.9);
    assert!(d.mpc.as_ref().unwrap().gamma >= free.mpc.as_ref().unwrap().gamma * (1.0 - 1e-6));
}

/// Random discrete 4-rule models with distinct B: for Theorem 4 too, the Tuan relaxation
/// accepts everything the Tanaka–Wang split accepts.
#[test]
fn tuan_relaxation_contains_tanaka_wang_for_theorem4() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let solver = ClarabelSolver::default();
    let mut tw_count = 0;
    for _ in 0..8 {
        let spread = rng.random_range(0.1..0.8);
        let verts: Vec<(Mat<f64>, Mat<f64>)> = (0..4)
            .map(|_| {
                let a = Mat::from_fn(2, 2, |i, j| {
                    [[1.0, 0.1], [0.05, 0.98]][i][j] + spread * rng.random_range(-0.3..0.3)
                });
                let b = Mat::from_fn(2, 1, |i, _| [0.0, 0.1][i] + spread * rng.random_range(-0.1..0.1));
                (a, b)
            })
            .collect();
        let mut model = TsModel::from_vertices("rand", verts);
        model.time = tsfc::spec::TimeDomain::Discrete {
            period: 0.1,
            method: None,
        };
        let run = |relaxation| {
            attempt(
                &model,
                &KlugPdlf {
                    lambda: 1.0,
                    common_q: false,
                    relaxation,
                    ellipsoid: None,
                },
                &solver,
            )
            .unwrap()
            .verified()
        };
        let (tw, tuan) = (run(Relaxation::TanakaWang), run(Relaxation::Tuan));
        assert!(!tw || tuan, "Tuan rejected a Tanaka-Wang-feasible model");
        tw_count += usize::from(tw);
    }
    assert!(tw_count > 0, "the sample must contain feasible models");
}

/// The warm-started interior-point solver on the quad's online attitude MPC along a
/// sequence of nearby states (as in a simulation): every step verified, the optimal cost γ
/// within 1e-6 of a certified lower bound on the optimum (theory.md §13) and close to
/// Clarabel's (γ is the unique part of the answer, theory.md §7), and after the first step
/// the warm starts take fewer iterations than the cold one.
#[test]
fn warm_started_ipm_matches_clarabel_on_the_online_quad_mpc() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let d = s.designs.iter().find(|d| d.name == "attitude_mpc").unwrap();
    let model = &synth::models(&s).unwrap()[d.subsystem];
    let TheoremSpec::FengMpc(m) = &d.theorem else { panic!() };
    let online = OnlineMpc::new(model, m).unwrap();
    let clarabel = ClarabelSolver::default();
    let mut warm = tsfc::lmi::ipm::WarmStarted::default();
    warm.solver.propose_dual = true;
    let r = model.rules.len();
    let mut iterations = Vec::new();
    let mut unsolved_reference = 0;
    for k in 0..12 {
        let t = k as f64 * 0.05;
        // a decaying roll/pitch/yaw transient, memberships drifting between the rules
        let x: Vec<f64> = (0..6)
            .map(|i| (0.8 - 0.05 * i as f64) * (-t).exp() * (1.0 + 0.3 * (t + i as f64).sin()))
            .collect();
        let h: Vec<f64> = {
            let raw: Vec<f64> = (0..r).map(|j| 1.0 + 0.5 * (t * (j + 1) as f64).cos()).collect();
            let sum: f64 = raw.iter().sum();
            raw.iter().map(|v| v / sum).collect()
        };
        let a = online.step(&x, &h, &clarabel).unwrap();
        let b = online.step(&x, &h, &warm).unwrap();
        let checker = OnlineVerifier::of(&online);
        let (ca, cb) = (checker.check_step(&h, &a), checker.check_step(&h, &b));
        assert!(cb.passed, "step {k}: {:?}", cb.failures);
        // The interior-point γ is that of a verified point, so above the optimum, and the
        // certified bound below it: measured 0.9e-7 to 3.6e-7 apart.
        let lb = b.gamma_lower_bound.expect("a certified lower bound");
        assert!(
            lb <= b.gamma && b.gamma - lb <= 1e-6 * b.gamma,
            "step {k}: gamma {} (ipm), certified lower bound {lb}",
            b.gamma
        );
        iterations.push(b.iterations);
        // Clarabel is the reference where it says it solved the step: on the problem with
        // the Y_j eliminated (theory.md §7) it ends `almost-solved` at step 2, with an answer
        // the check rejects (γ 2.3e-3 low); on 300 random states none of its answers failed.
        if a.status != SolverStatus::Solved {
            unsolved_reference += 1;
            continue;
        }
        assert!(ca.passed, "step {k}: {:?}", ca.failures);
        // Clarabel's γ is *below* the certified bound: 0.6e-5 to 5.5e-5 on the full problem,
        // where its point violates the cost LMI of rule 2 by 3e-10 to 2.4e-9 relative; 4e-6 to
        // 1.8e-5 on the eliminated one. So the two agree to 1e-4 only, with the
        // interior-point γ the higher.
        assert!(
            b.gamma >= a.gamma * (1.0 - 1e-6) && b.gamma <= a.gamma * (1.0 + 1e-4),
            "step {k}: gamma {} (Clarabel) vs {} (ipm)",
            a.gamma,
            b.gamma
        );
    }
    assert!(
        unsolved_reference <= 1,
        "Clarabel solved only {} of 12 steps",
        12 - unsolved_reference
    );
    let warm_mean = iterations[1..].iter().sum::<u32>() as f64 / (iterations.len() - 1) as f64;
    assert!(
        warm_mean < iterations[0] as f64,
        "warm starts took {warm_mean} iterations on average, the cold start {}",
        iterations[0]
    );
}

/// Theorem 4's λ search on the default solver (its probes take tsfc-ipm's infeasibility
/// claims; the failing end is the lower one) finds the reference solver's bracket, and so
/// does a fast path whose claims are all wrong: the confirmation of the failing end catches
/// it and the search runs again on the full solver.
#[test]
fn fast_probes_of_the_lambda_search_do_not_change_its_answer() {
    let s = spec::parse(Path::new("inline.toml"), &rotating_plant(0.7)).unwrap();
    let bracket = |solver: &dyn SdpSolver| {
        let r = synth::run(&s, &[], solver).unwrap();
        let d = &r.designs[0];
        assert_eq!(d.verdict, Verdict::Feasible);
        d.decay.as_ref().unwrap().search_bracket.unwrap()
    };
    let reference = bracket(&ClarabelSolver::default());
    assert!(reference[0] > 0.1, "{reference:?}");
    for (name, found) in [
        ("auto", bracket(&AutoSolver::default())),
        (
            "claims-infeasible",
            bracket(&ClaimsInfeasible(ClarabelSolver::default())),
        ),
    ] {
        let off = (found[0] - reference[0]).abs().max((found[1] - reference[1]).abs());
        assert!(off <= 2e-3, "{name}: bracket {found:?} against {reference:?}");
    }
}
