//! The independent verifier rejects: a verified design of every condition is corrupted (a gain
//! negated, two rules' gains swapped, the certificate scaled until a block is indefinite, λ
//! shrunk, the disk moved, an input bound broken) and each corruption must be refused with a
//! message naming the failed condition. The uncorrupted claims pass, so each rejection is
//! caused by its corruption.
use faer::Mat;
use std::path::Path;
use tsfc::certificate::{Claim, Claimed, Lyapunov};
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::model::TsModel;
use tsfc::spec::{self, Relaxation, TheoremSpec, TimeDomain};
use tsfc::synth::{self, attempt};
use tsfc::theorems::d_region::DRegion;
use tsfc::theorems::feng_mpc::{FengMpc, OnlineMpc};
use tsfc::theorems::klug_pdlf::KlugPdlf;
use tsfc::theorems::tanaka_wang::TanakaWang;
use tsfc::theorems::{Condition, claim};
use tsfc::verify::online::{OnlineVerifier, StepAnswer};
use tsfc::verify::verify;

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

/// Two unstable continuous vertices with different B (so every pair condition is present).
fn continuous() -> TsModel {
    TsModel::from_vertices(
        "c",
        vec![
            (mat(&[&[0.0, 1.0], &[1.0, 0.0]]), mat(&[&[0.0], &[1.0]])),
            (mat(&[&[0.0, 1.0], &[2.0, -1.0]]), mat(&[&[0.0], &[2.0]])),
        ],
    )
}

/// Four continuous vertices, distinct B, for the Tuan split (r > 2 so its coefficient is not 2).
fn four_rules() -> TsModel {
    let v = |a: f64, b: f64| (mat(&[&[0.0, 1.0], &[a, -0.5]]), mat(&[&[0.0], &[b]]));
    TsModel::from_vertices("c4", vec![v(1.0, 1.0), v(-1.0, 1.5), v(2.0, 0.8), v(0.5, 1.2)])
}

/// Two scaled rotations with different B, sampled.
fn discrete() -> TsModel {
    let rot = |th: f64| mat(&[&[th.cos(), -th.sin()], &[th.sin(), th.cos()]]) * faer::Scale(1.05);
    let mut m = TsModel::from_vertices(
        "d",
        vec![(rot(0.3), mat(&[&[0.0], &[1.0]])), (rot(0.6), mat(&[&[0.1], &[0.8]]))],
    );
    m.time = TimeDomain::Discrete {
        period: 0.1,
        method: None,
    };
    m
}

/// A verified design's claim.
fn verified(model: &TsModel, cond: &dyn Condition) -> Claim {
    let a = attempt(model, cond, &ClarabelSolver::default()).unwrap();
    assert!(a.verified(), "the uncorrupted design must verify: {:?}", a.status);
    let c = claim(model, cond, a.cert.as_ref().unwrap());
    let v = verify(&c, None).unwrap();
    assert!(v.passed, "{:?}", v.failures());
    assert!(v.sampled.as_ref().is_some_and(|s| s.passed && s.samples > 0));
    c
}

/// The corrupted claim fails, and a failure message contains `needle`.
fn rejected(c: &Claim, needle: &str) {
    let v = verify(c, None).unwrap();
    let failures = v.failures();
    assert!(!v.passed, "corruption ({needle}) was not caught");
    assert!(
        failures.iter().any(|f| f.contains(needle)),
        "no failure names '{needle}': {failures:#?}"
    );
}

fn scale_lyapunov(c: &Claim, s: f64) -> Claim {
    let mut c = c.clone();
    match &mut c.lyapunov {
        Lyapunov::Quadratic { x } | Lyapunov::Mpc { x, .. } => *x = &*x * faer::Scale(s),
        Lyapunov::Pdlf { q, .. } => q.iter_mut().for_each(|m| *m = &*m * faer::Scale(s)),
    }
    c
}

#[test]
fn tanaka_wang_rejects_a_negated_gain_swapped_gains_and_an_indefinite_x() {
    let good = verified(
        &continuous(),
        &TanakaWang {
            relaxation: Relaxation::TanakaWang,
            alpha: 0.0,
            ellipsoid: None,
        },
    );
    let mut neg = good.clone();
    neg.gains[0] = &neg.gains[0] * faer::Scale(-1.0);
    rejected(&neg, "closed loop, rule 1");
    rejected(&neg, "blended closed loop failed");
    let mut swapped = good.clone();
    swapped.gains.swap(0, 1);
    rejected(&swapped, "closed loop");
    rejected(&scale_lyapunov(&good, -1.0), "X > 0");
}

#[test]
fn tuan_rejects_swapped_gains() {
    let good = verified(
        &four_rules(),
        &TanakaWang {
            relaxation: Relaxation::Tuan,
            alpha: 0.0,
            ellipsoid: None,
        },
    );
    assert!(matches!(
        good.condition,
        Claimed::Quadratic {
            relaxation: Relaxation::Tuan,
            ..
        }
    ));
    let mut swapped = good.clone();
    swapped.gains.swap(0, 2);
    rejected(&swapped, "closed loop");
    let mut neg = good.clone();
    neg.gains[3] = &neg.gains[3] * faer::Scale(-1.0);
    rejected(&neg, "closed loop, rule 4");
}

#[test]
fn d_region_rejects_a_moved_disk() {
    let good = verified(
        &continuous(),
        &DRegion {
            q: 3.0,
            rho: 2.0,
            alpha: 0.0,
            ellipsoid: None,
        },
    );
    let mut moved = good.clone();
    moved.condition = Claimed::DRegion {
        center: -30.0,
        radius: 2.0,
        alpha: 0.0,
        ellipsoid: None,
    };
    rejected(&moved, "poles in the disk");
    let mut shrunk = good;
    shrunk.condition = Claimed::DRegion {
        center: -3.0,
        radius: 0.01,
        alpha: 0.0,
        ellipsoid: None,
    };
    rejected(&shrunk, "poles in the disk");
}

#[test]
fn klug_pdlf_rejects_a_shrunk_decay_and_a_negated_gain() {
    let cond = KlugPdlf {
        lambda: 0.9,
        common_q: false,
        relaxation: Relaxation::TanakaWang,
        ellipsoid: None,
    };
    let good = verified(&discrete(), &cond);
    let mut faster = good.clone();
    if let Lyapunov::Pdlf { lambda, .. } = &mut faster.lyapunov {
        *lambda = 0.2;
    }
    rejected(&faster, "closed loop, next Q");
    rejected(&faster, "V(k+1)/V(k) < lambda");
    let mut neg = good;
    neg.gains[1] = &neg.gains[1] * faer::Scale(-1.0);
    rejected(&neg, "rule 2");
}

#[test]
fn common_q_rejects_a_certificate_scaled_until_a_block_is_indefinite() {
    let cond = KlugPdlf {
        lambda: 0.9,
        common_q: true,
        relaxation: Relaxation::TanakaWang,
        ellipsoid: None,
    };
    let good = verified(&discrete(), &cond);
    // Q is homogeneous with U and the gains' Y = K U, but not alone: scaled up, the
    // λ(Q − U − U') corner turns positive.
    rejected(&scale_lyapunov(&good, 1e3), "closed loop, next Q1");
    rejected(&scale_lyapunov(&good, -1.0), "Q1 > 0");
}

fn kothare() -> (TsModel, tsfc::spec::MpcSpec) {
    let s = spec::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/kothare_mpc.toml"
    )))
    .unwrap();
    let model = synth::models(&s).unwrap().remove(0);
    let TheoremSpec::FengMpc(m) = &s.designs[0].theorem else {
        panic!("the example is an MPC design")
    };
    (model, (**m).clone())
}

#[test]
fn feng_mpc_offline_rejects_a_broken_input_bound_and_scaled_gains() {
    let (model, m) = kothare();
    let good = verified(&model, &FengMpc::new(&m));
    let mut tight = good.clone();
    if let Claimed::Mpc(mc) = &mut tight.condition {
        mc.u_max = Some(vec![0.01]);
    }
    rejected(&tight, "max |u1|");
    let mut loud = good.clone();
    loud.gains = loud.gains.iter().map(|k| k * faer::Scale(10.0)).collect();
    rejected(&loud, "max |u1|");
    rejected(&loud, "cost block");
    let mut cheap = good;
    if let Lyapunov::Mpc { cost_bound, .. } = &mut cheap.lyapunov {
        *cost_bound *= 0.5;
    }
    rejected(&cheap, "stated cost bound");
}

#[test]
fn the_online_step_check_rejects_an_input_beyond_its_bound_and_wrong_gains() {
    let (model, m) = kothare();
    let online = OnlineMpc::new(&model, &m).unwrap();
    let checker = OnlineVerifier::of(&online);
    let h = [0.3, 0.7];
    let step = online.step(&[0.05, 0.0], &h, &ClarabelSolver::default()).unwrap();
    let answer = |u: &[f64], gains: &[Mat<f64>]| {
        checker.check(
            &h,
            &StepAnswer {
                x_normalized: &step.x_normalized,
                u_normalized: u,
                lyapunov: &step.lyapunov,
                gamma: step.gamma_normalized,
                gains,
                scale: step.scale,
            },
        )
    };
    let ok = answer(&step.u_normalized, &step.gains);
    assert!(ok.passed, "{:?}", ok.failures);
    assert!(checker.check_step(&h, &step).passed);
    let too_big = [3.0 / step.scale];
    let bad = answer(&too_big, &step.gains);
    assert!(
        bad.failures.iter().any(|f| f.contains("|u1(k|k)|")),
        "{:?}",
        bad.failures
    );
    let flipped: Vec<Mat<f64>> = step.gains.iter().map(|k| k * faer::Scale(-1.0)).collect();
    let bad = answer(&step.u_normalized, &flipped);
    assert!(
        bad.failures.iter().any(|f| f.contains("cost block")),
        "{:?}",
        bad.failures
    );
}

#[test]
fn a_claim_with_wrong_shapes_is_an_error_naming_the_matrix() {
    let mut c = verified(
        &continuous(),
        &TanakaWang {
            relaxation: Relaxation::TanakaWang,
            alpha: 0.0,
            ellipsoid: None,
        },
    );
    c.gains[1] = Mat::zeros(1, 3);
    let e = verify(&c, None).unwrap_err().to_string();
    assert!(e.contains("rule 2: K is 1×3, expected 1×2"), "{e}");
    c.gains.pop();
    assert!(verify(&c, None).unwrap_err().to_string().contains("gains"));
}

/// `ẋ = −x` with no usable input (B = 0): `He(AX) + 2αX = (2α − 2)X < 0` iff α < 1, so the
/// guaranteed decay rate of Theorem 1 is feasible exactly below 1.
fn stable_scalar() -> TsModel {
    TsModel::from_vertices(
        "s",
        vec![(mat(&[&[-1.0]]), mat(&[&[0.0]])), (mat(&[&[-1.0]]), mat(&[&[0.0]]))],
    )
}

#[test]
fn theorem1_decay_rate_has_the_known_boundary_and_a_raised_claim_is_rejected() {
    let solver = ClarabelSolver::default();
    for (alpha, feasible) in [(0.0, true), (0.9, true), (0.99, true), (1.01, false), (1.5, false)] {
        let cond = TanakaWang {
            relaxation: Relaxation::TanakaWang,
            alpha,
            ellipsoid: None,
        };
        let a = attempt(&stable_scalar(), &cond, &solver).unwrap();
        assert_eq!(a.verified(), feasible, "alpha {alpha}: {:?}", a.status);
    }
    // A design verified at alpha = 0.9 on the unstable 2-rule plant has every local pole left
    // of -0.9; claiming a faster decay than its certificate proves is rejected.
    let cond = TanakaWang {
        relaxation: Relaxation::TanakaWang,
        alpha: 0.9,
        ellipsoid: None,
    };
    let good = verified(&continuous(), &cond);
    let v = verify(&good, None).unwrap();
    assert!(v.max_local_real < -0.9, "{}", v.max_local_real);
    let mut faster = good;
    faster.condition = Claimed::Quadratic {
        relaxation: Relaxation::TanakaWang,
        alpha: 50.0,
        ellipsoid: None,
    };
    rejected(&faster, "alpha = 50");
    rejected(&faster, "He(G(h) X) + 2 alpha X < 0");
}

#[test]
fn d_region_with_a_decay_rate_is_verified_and_a_raised_claim_rejected() {
    let good = verified(
        &continuous(),
        &DRegion {
            q: 3.0,
            rho: 2.0,
            alpha: 0.5,
            ellipsoid: None,
        },
    );
    assert!(
        verify(&good, None).unwrap().max_local_real < -1.0,
        "inside the disk (center -3, radius 2)"
    );
    let mut faster = good;
    faster.condition = Claimed::DRegion {
        center: -3.0,
        radius: 2.0,
        alpha: 40.0,
        ellipsoid: None,
    };
    rejected(&faster, "alpha = 40");
}

/// A corruption that only a pair condition catches (theory.md §4): on the scalar vertices
/// (a, b) = (1, 1) and (0.01, 0.1), the gains k = (1.1, 0.11) make each rule's own loop stable
/// (a_i − b_i k_i = −0.1, −0.001) while the pair sum a_1 + a_2 − b_1 k_2 − b_2 k_1 = 0.79 is
/// positive. The verifier must reject it at the pair (and at the blend), not at a rule.
#[test]
fn a_corruption_caught_only_by_the_pair_condition() {
    let model = TsModel::from_vertices(
        "pair",
        vec![(mat(&[&[1.0]]), mat(&[&[1.0]])), (mat(&[&[0.01]]), mat(&[&[0.1]]))],
    );
    let good = verified(
        &model,
        &TanakaWang {
            relaxation: Relaxation::TanakaWang,
            alpha: 0.0,
            ellipsoid: None,
        },
    );
    let mut bad = good.clone();
    bad.gains = vec![mat(&[&[1.1]]), mat(&[&[0.11]])];
    let v = verify(&bad, None).unwrap();
    assert!(!v.passed);
    let failed: Vec<&str> = v.lmis.iter().filter(|c| !c.passed).map(|c| c.label.as_str()).collect();
    assert!(
        !failed.is_empty() && failed.iter().all(|l| l.contains("pair (1, 2)")),
        "{failed:#?}"
    );
    let rules: Vec<_> = v
        .lmis
        .iter()
        .filter(|c| c.label.contains("closed loop, rule"))
        .collect();
    assert!(
        rules.len() == 2 && rules.iter().all(|c| c.passed),
        "each rule's own loop is stable: {:#?}",
        v.lmis
    );
    rejected(&bad, "pair (1, 2)");
    rejected(&bad, "blended closed loop failed");
}

/// A certified region that cannot be computed (here: a premise box, as a hand-edited file
/// might state it, that does not keep the premise in bounds) leaves the design without a
/// region and says why in its warnings; the other designs keep theirs.
#[test]
fn a_region_that_cannot_be_computed_is_a_warning_not_silence() {
    let s = spec::load(Path::new("examples/pendulum.toml")).unwrap();
    let mut r = synth::run(&s, &[], &ClarabelSolver::default()).unwrap();
    assert!(
        r.designs
            .iter()
            .all(|d| d.certified_region.is_some() && d.warnings.iter().all(|w| !w.contains("no certified region")))
    );
    let wide = [("x1".to_string(), [-3.0, 3.0])].into_iter().collect();
    r.designs[0].premises[0].state_box = Some(wide);
    tsfc::results::add_regions(&mut r);
    let d = &r.designs[0];
    assert!(d.certified_region.is_none());
    let w = d
        .warnings
        .iter()
        .find(|w| w.starts_with("no certified region:"))
        .expect("a warning");
    assert!(w.contains("premise p: its box does not keep it"), "{w}");
    assert!(r.designs[1..].iter().all(|d| d.certified_region.is_some()));
}

/// A Theorem 4 design's decay rate and pole radius are stated next to λ; `reverify` checks
/// them against λ and the period, so an edited rate, radius or period fails with the number
/// named (the certificate itself is checked with λ and still passes).
#[test]
fn a_stated_decay_that_its_lambda_does_not_give_fails_reverify() {
    let s = spec::load(Path::new("examples/minimal_discrete.toml")).unwrap();
    let r = synth::run(&s, &[], &ClarabelSolver::default()).unwrap();
    let i = r
        .designs
        .iter()
        .position(|d| d.decay.is_some())
        .expect("a Theorem 4 design");
    assert!(tsfc::results::reverify(&r.designs[i], &r).unwrap().passed);
    let failures = |edit: fn(&mut tsfc::results::DesignResult)| {
        let mut d = r.designs[i].clone();
        edit(&mut d);
        let check = tsfc::results::reverify(&d, &r).unwrap();
        assert!(!check.passed, "{:?}", check.failures);
        check.failures
    };
    let f = failures(|d| d.decay.as_mut().unwrap().alpha *= 2.0);
    assert!(f.iter().any(|m| m.starts_with("decay.alpha is")), "{f:?}");
    let f = failures(|d| d.decay.as_mut().unwrap().radius = 0.5);
    assert!(f.iter().any(|m| m.starts_with("decay.radius is 5.000000e-1")), "{f:?}");
    let f = failures(|d| d.period = d.period.map(|t| t / 2.0));
    assert!(f.iter().any(|m| m.contains("from its lambda and period")), "{f:?}");
}

/// The measured-input compensation Γ_i is part of the generated law; the file states the G_i
/// it cancels, and `reverify` checks `B_i Γ_i = −G_i` from the file's own matrices, so an
/// edited Γ_i fails (and a file without G_i passes with a note saying it was not checked),
/// and so do flipped `common_b` and `exact_for_blend` flags.
#[test]
fn an_edited_compensation_fails_reverify() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let r = synth::run(&s, &["attitude_pdlf".to_string()], &ClarabelSolver::default()).unwrap();
    let d = &r.designs[0];
    assert!(
        d.compensation
            .as_ref()
            .is_some_and(|c| c.rules.iter().all(|g| g.g.is_some()))
    );
    let check = tsfc::results::reverify(d, &r).unwrap();
    assert!(check.passed && check.notes.is_empty(), "{check:?}");
    let mut edited = d.clone();
    edited.compensation.as_mut().unwrap().rules[0].gamma[0][0] *= 1.01;
    let check = tsfc::results::reverify(&edited, &r).unwrap();
    assert!(!check.passed);
    assert!(
        check.failures[0].starts_with("compensation, rule 1: B_i Gamma_i = -G_i fails"),
        "{:?}",
        check.failures
    );
    // the flags that follow from the B_i are checked too
    let mut flags = d.clone();
    flags.model.common_b = !d.model.common_b;
    let c = flags.compensation.as_mut().unwrap();
    c.exact_for_blend = !c.exact_for_blend;
    let f = tsfc::results::reverify(&flags, &r).unwrap().failures;
    assert!(f.iter().any(|m| m.starts_with("model.common_b is")), "{f:?}");
    assert!(
        f.iter().any(|m| m.starts_with("compensation.exact_for_blend is")),
        "{f:?}"
    );
    for g in &mut edited.compensation.as_mut().unwrap().rules {
        g.g = None;
    }
    let check = tsfc::results::reverify(&edited, &r).unwrap();
    assert!(check.passed, "{:?}", check.failures);
    assert!(
        check.notes.iter().any(|n| n.contains("not re-checked")),
        "{:?}",
        check.notes
    );
}

/// A redundant premise's face is left out of the certified region, so the file's list of
/// redundant premises is checked against its own rules: a premise whose rule pairs differ,
/// or a name that is no premise, fails `reverify`.
#[test]
fn a_premise_wrongly_called_redundant_fails_reverify() {
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let r = synth::run(&s, &["attitude_tw".to_string()], &ClarabelSolver::default()).unwrap();
    let d = &r.designs[0];
    assert_eq!(d.model.redundant_premises, ["dtheta"]);
    assert!(tsfc::results::reverify(d, &r).unwrap().passed);
    let mut edited = d.clone();
    edited.model.redundant_premises = vec!["dtheta".into(), "dpsi".into(), "nope".into()];
    let check = tsfc::results::reverify(&edited, &r).unwrap();
    assert!(!check.passed);
    let f = &check.failures;
    assert!(
        f.iter()
            .any(|m| m.starts_with("model.redundant_premises: dpsi is not redundant")),
        "{f:?}"
    );
    assert!(
        f.iter().any(|m| m.contains("names nope, which is not a premise")),
        "{f:?}"
    );
    assert!(
        !f.iter().any(|m| m.starts_with("model.redundant_premises: dtheta")),
        "{f:?}"
    );
}

/// A sampled design states the continuous vertices it was sampled from. The file carries
/// the closed form of a sampled double integrator with integral action on p, and `reverify`
/// re-derives the sampled matrices from the continuous vertex and the period, so an edited
/// period (which `I + T A` alone would fit), continuous vertex or integral row fails, and a
/// file without continuous vertices passes with a note saying the period was not checked.
#[test]
fn an_edited_period_or_sampled_matrix_fails_reverify() {
    for method in ["euler", "zoh"] {
        let src = format!(
            r#"
[signals]
states = ["p", "v"]
inputs = ["u"]
[subsystems.s]
time = "discrete"
period = 0.1
discretization = "{method}"
states = ["p", "v"]
inputs = ["u"]
premises = [{{ name = "z", expr = "p", bounds = [-1, 1] }}]
A = [[0, 1], [0, 0]]
B = [[0], [1]]
integral = {{ outputs = ["p"] }}
[designs.d]
subsystem = "s"
theorem = "klug-pdlf"
"#
        );
        let s = spec::parse(Path::new("inline.toml"), &src).unwrap();
        let r = synth::run(&s, &[], &ClarabelSolver::default()).unwrap();
        let d = &r.designs[0];
        let rule = &d.rules[0];
        let c = rule
            .continuous
            .as_ref()
            .expect("a sampled rule states its continuous vertex");
        assert_eq!(c.a, [[0.0, 1.0], [0.0, 0.0]]);
        assert_eq!(c.b, [[0.0], [1.0]]);
        // Closed forms at T = 0.1: ZOH B = [T²/2; T], Euler B = [0; T]; integral row [T 0 1].
        let b0 = if method == "zoh" { 0.005 } else { 0.0 };
        let want_a = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.1, 0.0, 1.0]];
        let want_b = [b0, 0.1, 0.0];
        let close = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(a, b)| (a - b).abs() < 1e-14);
        for (i, (row, want)) in rule.a.iter().zip(&want_a).enumerate() {
            assert!(close(row, want), "{method} A row {i}: {row:?}");
            assert!(close(&rule.b[i], &want_b[i..=i]), "{method} B row {i}: {:?}", rule.b[i]);
        }
        assert_eq!(rule.a.len(), 3);
        let check = tsfc::results::reverify(d, &r).unwrap();
        assert!(check.passed && check.notes.is_empty(), "{method}: {check:?}");
        let failures = |edit: &dyn Fn(&mut tsfc::results::DesignResult)| {
            let mut e = d.clone();
            edit(&mut e);
            let check = tsfc::results::reverify(&e, &r).unwrap();
            assert!(!check.passed, "{method}");
            check.failures
        };
        let f = failures(&|e| e.period = Some(0.11));
        let sampled = format!("from its continuous vertex sampled ({method}) at period 0.11");
        assert!(f.iter().any(|m| m.contains(&sampled)), "{f:?}");
        assert!(f.iter().any(|m| m.contains("the integral state int_p")), "{f:?}");
        let f = failures(&|e| e.rules[1].continuous.as_mut().unwrap().b[1][0] = 1.1);
        assert!(f.iter().any(|m| m.starts_with("rule 2: B (")), "{f:?}");
        let f = failures(&|e| e.rules[0].a[2][0] = 0.2);
        assert!(
            f.iter().any(|m| m.starts_with("rule 1: the integral state int_p")),
            "{f:?}"
        );
        let mut old = d.clone();
        old.rules.iter_mut().for_each(|r| r.continuous = None);
        let check = tsfc::results::reverify(&old, &r).unwrap();
        assert!(check.passed, "{method}: {check:?}");
        assert!(
            check.notes.iter().any(|n| n.contains("period is not re-checked")),
            "{check:?}"
        );
    }
}

/// What a design states about its objective beside the certificate is checked against the
/// certificate: a constrained design's τ (the certified step is read as 1/√τ; a larger τ
/// claims less and passes) and its decay search's α (the α the certificate is checked
/// with), an MPC design's imposed input bound (from its bounds and feedforward, which
/// codegen adds) and its Y_j = −K_j X, the stated P = X⁻¹ (γ X⁻¹ for MPC), a Theorem 4
/// design's settings (α from λ, common Q) and decay-search bracket, the optimality bound's
/// arithmetic, and the control law's wording.
#[test]
fn an_objective_or_mpc_bound_beyond_the_certificate_fails_reverify() {
    type Edit<'a> = &'a dyn Fn(&mut tsfc::results::DesignResult);
    let s = spec::load(Path::new("specs/quad.toml")).unwrap();
    let names = ["attitude_fly", "altitude_mpc", "attitude_pdlf", "attitude_fastest"].map(String::from);
    let r = synth::run(&s, &names, &ClarabelSolver::default()).unwrap();
    let fails = |name: &str, edit: Edit, needle: &str| {
        let mut d = r.designs.iter().find(|d| d.name == name).unwrap().clone();
        assert!(tsfc::results::reverify(&d, &r).unwrap().passed, "{name}");
        edit(&mut d);
        let check = tsfc::results::reverify(&d, &r).unwrap();
        let found = check.failures.iter().any(|f| f.contains(needle));
        (check.passed, found, check.failures)
    };
    let scale_p = |d: &mut tsfc::results::DesignResult| {
        let p = d.lyapunov.as_mut().unwrap().get_mut("P").unwrap();
        p[0][0] *= 1.001;
    };
    let cases: [(&str, Edit, &str); 14] = [
        (
            "attitude_fly",
            &|d| d.constraints.as_mut().unwrap().tau = Some(0.5),
            "constraints.tau is 5.000000e-1 in the file, but its certificate gives at least",
        ),
        (
            "attitude_fly",
            &|d| d.constraints.as_mut().unwrap().decay_search.as_mut().unwrap().alpha = 5.0,
            "constraints.decay_search: alpha 5",
        ),
        (
            "attitude_fly",
            &|d| d.control_law = "u = +K x".into(),
            "control_law is 'u = +K x'",
        ),
        (
            "attitude_pdlf",
            &|d| d.compensation.as_mut().unwrap().law = "u_comp = -Gamma w".into(),
            "compensation.law is 'u_comp = -Gamma w'",
        ),
        (
            "altitude_mpc",
            &|d| d.mpc.as_mut().unwrap().feedforward[0] = 6.0,
            "mpc.input_bound_imposed is [4.76766] in the file, [4.0]",
        ),
        (
            "altitude_mpc",
            &|d| d.mpc.as_mut().unwrap().y[0][0][0] *= 1.01,
            "mpc.Y: Y1 is not -K1 X",
        ),
        ("attitude_fly", &scale_p, "lyapunov.P is not X^-1 of the file's X"),
        (
            "attitude_pdlf",
            &|d| {
                d.settings.insert("alpha".into(), 5.0);
            },
            "settings.alpha is 5 in the file, 2.000000e0 from its lambda and period",
        ),
        (
            "attitude_pdlf",
            &|d| {
                d.settings.insert("common_q".into(), 1.0);
            },
            "settings.common_q is 1 in the file, but the certificate has 4 Q",
        ),
        (
            "attitude_fastest",
            &|d| d.decay.as_mut().unwrap().search_bracket.as_mut().unwrap()[1] = 0.5,
            "decay.search_bracket [",
        ),
        ("altitude_mpc", &scale_p, "lyapunov.P is not gamma X^-1 of the file's X"),
        // a failing end stated proved with a radius its numbers do not give
        (
            "attitude_fastest",
            &|d| {
                let end = d.decay.as_mut().unwrap().search_failing_end.as_mut().unwrap();
                if let tsfc::verify::infeasibility::InfeasibilityCheck::Certified { radius, .. } = end {
                    *radius = Some(1e30);
                }
            },
            "decay.search_failing_end: stated certified",
        ),
        // an optimality gap stated smaller than its own numbers, or a bound above γ
        (
            "altitude_mpc",
            &|d| d.optimality.as_mut().unwrap().relative_gap = 0.0,
            "optimality: objective",
        ),
        (
            "attitude_pdlf",
            &|d| {
                let o = d.optimality.as_mut().unwrap();
                o.lower_bound = 2.0 * o.objective;
                o.relative_gap = (o.objective - o.lower_bound) / o.objective.abs().max(1.0);
            },
            "optimality: objective",
        ),
    ];
    for (name, edit, needle) in cases {
        let (passed, found, failures) = fails(name, edit, needle);
        assert!(!passed && found, "{name} {needle}: {failures:?}");
    }
    // a larger τ claims a smaller certified step: honest, and it passes
    let (passed, _, failures) = fails(
        "attitude_fly",
        &|d| {
            let c = d.constraints.as_mut().unwrap();
            c.tau = c.tau.map(|t| 2.0 * t);
        },
        "",
    );
    assert!(passed, "{failures:?}");
}

/// `model.uncontrollable_rules` is re-derived from the file's own A_i, B_i: a stable but
/// uncontrollable mode (x1) makes both rules uncontrollable, the design still verifies, and
/// a file that omits them (hiding synth's warning) fails.
#[test]
fn an_edited_list_of_uncontrollable_rules_fails_reverify() {
    let src = r#"
[signals]
states = ["x1", "x2"]
inputs = ["u"]
[subsystems.s]
states = ["x1", "x2"]
inputs = ["u"]
premises = [{ name = "p", expr = "x2", bounds = [-1, 1] }]
A = [[-1, 0], [0, "p"]]
B = [[0], [1]]
[designs.d]
subsystem = "s"
theorem = "tanaka-wang"
"#;
    let s = spec::parse(Path::new("inline.toml"), src).unwrap();
    let r = synth::run(&s, &[], &ClarabelSolver::default()).unwrap();
    let d = &r.designs[0];
    assert_eq!(d.model.uncontrollable_rules, [1, 2]);
    let check = tsfc::results::reverify(d, &r).unwrap();
    assert!(check.passed && check.notes.is_empty(), "{check:?}");
    let mut hidden = d.clone();
    hidden.model.uncontrollable_rules.clear();
    let check = tsfc::results::reverify(&hidden, &r).unwrap();
    assert!(!check.passed);
    assert!(
        check
            .failures
            .iter()
            .any(|f| f.starts_with("model.uncontrollable_rules omits rule 1")),
        "{:?}",
        check.failures
    );
}
