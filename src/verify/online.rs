//! Verification of one online MPC step (theory.md §7, online): the returned `u(k|k)`, `X`, `γ`
//! and gains at the normalized state `x/‖x‖` against the one-step cost block (a'), the cost
//! blocks and strict decrease of every rule pair, the ellipsoid input bounds and the bound on
//! `u` itself — formed by `verify::vertex`, not by the code that built the step's SDP.
use super::vertex::{self, Blocks, norm};
use crate::certificate::{Claim, Claimed, MpcClaim};
use crate::certificate::{Definiteness, Lyapunov, RequiredLmi, passes};
use crate::theorems::feng_mpc::{OnlineMpc, OnlineStep};
use faer::Mat;

/// What an online step returned, at the normalized state (the problem is homogeneous in
/// the state scale; theory.md §7, Numerics).
#[derive(Debug, Clone)]
pub struct StepAnswer<'a> {
    /// `x/‖x‖`.
    pub x_normalized: &'a [f64],
    /// `u(k|k)/‖x‖` (feedback part).
    pub u_normalized: &'a [f64],
    /// `X` of the normalized problem.
    pub lyapunov: &'a Mat<f64>,
    /// `γ` of the normalized problem.
    pub gamma: f64,
    /// The gains `K_j`.
    pub gains: &'a [Mat<f64>],
    /// `‖x‖`: the bounds are divided by it.
    pub scale: f64,
}

/// The fixed part of every step's check: the vertex models and the MPC weights and bounds.
#[derive(Debug, Clone)]
pub struct OnlineVerifier {
    a: Vec<Mat<f64>>,
    b: Vec<Mat<f64>>,
    weights: MpcClaim,
    /// `(Q½, R½)`, computed once (`None`: a weight is not positive semidefinite, and every
    /// step fails).
    roots: Option<(Mat<f64>, Mat<f64>)>,
}

/// The outcome of one step's check.
#[derive(Debug, Clone)]
pub struct StepCheck {
    /// Whether every condition held.
    pub passed: bool,
    /// The conditions that failed.
    pub failures: Vec<String>,
}

impl OnlineVerifier {
    /// For vertex models `(A_i, B_i)` and the MPC weights, input and output bounds
    /// (`x0` and the stated cost bound of `weights` are not used).
    pub fn new(a: Vec<Mat<f64>>, b: Vec<Mat<f64>>, weights: MpcClaim) -> Self {
        let roots = vertex::weight_roots(&weights);
        OnlineVerifier { a, b, weights, roots }
    }

    /// The check of an online problem's steps, from its vertex models and weights.
    pub fn of(problem: &OnlineMpc) -> Self {
        let (model, w) = (problem.model(), problem.weights());
        OnlineVerifier::new(
            model.rules.iter().map(|v| v.a.clone()).collect(),
            model.rules.iter().map(|v| v.b.clone()).collect(),
            MpcClaim {
                q: w.q.clone(),
                r: w.r.clone(),
                x0: w.x0.clone(),
                u_max: w.u_max.clone(),
                output_bounds: w.output_bounds.clone(),
            },
        )
    }

    /// Checks a step as [`OnlineMpc::step`] returned it at memberships `h`: at the origin
    /// `u = 0` needs no proof; a claimed infeasibility is a failure.
    pub fn check_step(&self, h: &[f64], s: &OnlineStep) -> StepCheck {
        if s.scale == 0.0 {
            return StepCheck {
                passed: true,
                failures: Vec::new(),
            };
        }
        if s.status.claims_infeasible() {
            return StepCheck {
                passed: false,
                failures: vec![format!("the solver reported {}", s.status.as_str())],
            };
        }
        let answer = StepAnswer {
            x_normalized: &s.x_normalized,
            u_normalized: &s.u_normalized,
            lyapunov: &s.lyapunov,
            gamma: s.gamma_normalized,
            gains: &s.gains,
            scale: s.scale,
        };
        self.check(h, &answer)
    }

    /// Checks one step's answer at memberships `h`.
    pub fn check(&self, h: &[f64], step: &StepAnswer) -> StepCheck {
        let s = step.scale;
        let mut weights = self.weights.clone();
        weights.x0 = step.x_normalized.to_vec();
        let claim = Claim {
            a: self.a.clone(),
            b: self.b.clone(),
            gains: step.gains.to_vec(),
            lyapunov: Lyapunov::Mpc {
                x: step.lyapunov.clone(),
                p: Mat::zeros(0, 0),
                gamma: step.gamma,
                cost_bound: f64::NAN,
            },
            condition: Claimed::Mpc(weights.clone()),
        };
        let mut failures = Vec::new();
        if let Err(m) = claim.check_consistent() {
            failures.push(format!("online step: {m}"));
            return StepCheck {
                passed: false,
                failures,
            };
        }
        let mut reqs = vec![one_step_cost(&claim, self.roots.as_ref(), h, step)];
        reqs.push(RequiredLmi {
            label: "X > 0".into(),
            matrix: step.lyapunov.clone(),
            kind: Definiteness::PositiveDefinite,
            scale: norm(step.lyapunov),
        });
        reqs.extend(vertex::mpc_cost_with(
            &claim,
            self.roots.as_ref(),
            step.lyapunov,
            step.gamma,
        ));
        // the verdict only (no margins are reported per sample): a Cholesky test per block
        failures.extend(reqs.into_iter().filter(|r| !passes(r)).map(|r| r.label));
        // The normalized problem bounds the ellipsoid peaks by u_max/‖x‖.
        let bounds = vertex::ellipsoid_bounds(&claim, &weights, step.lyapunov, s);
        failures.extend(bounds.into_iter().filter(|b| !b.passed).map(|b| b.label));
        for (k, b) in self.weights.u_max.iter().flatten().enumerate() {
            let u = step.u_normalized.get(k).copied().unwrap_or(f64::NAN) * s;
            if u.is_nan() || u.abs() > b * (1.0 + 1e-6) {
                failures.push(format!("|u{}(k|k)| = {:.6e} exceeds its bound {b:.6e}", k + 1, u.abs()));
            }
        }
        StepCheck {
            passed: failures.is_empty(),
            failures,
        }
    }
}

/// (a'): `[1, *; A(h)x + B(h)u, X; Q½ x, 0, γI; R½ u, 0, 0, γI] ⪰ 0` at the normalized state.
fn one_step_cost(c: &Claim, roots: Option<&(Mat<f64>, Mat<f64>)>, h: &[f64], step: &StepAnswer) -> RequiredLmi {
    let (n, m, _) = c.dims();
    let col = |v: &[f64]| Mat::from_fn(v.len(), 1, |i, _| v[i]);
    let (x, u) = (col(step.x_normalized), col(step.u_normalized));
    let mut next = Mat::<f64>::zeros(n, 1);
    for (k, hk) in h.iter().enumerate() {
        next += (&c.a[k] * &x + &c.b[k] * &u) * faer::Scale(*hk);
    }
    // without roots (a weight is not positive semidefinite) the block is NaN and fails
    let nan = |r: usize| Mat::from_fn(r, r, |_, _| f64::NAN);
    let missing;
    let (qh, rh) = match roots {
        Some((q, r)) => (q, r),
        None => {
            missing = (nan(n), nan(m));
            (&missing.0, &missing.1)
        }
    };
    let mut blk = Blocks::new(&[1, n, n, m]);
    blk.set(0, 0, &Mat::identity(1, 1));
    blk.set(1, 0, &next);
    blk.set(1, 1, step.lyapunov);
    blk.set(2, 0, &(qh * &x));
    blk.set(2, 2, &(Mat::<f64>::identity(n, n) * faer::Scale(step.gamma)));
    blk.set(3, 0, &(rh * &u));
    blk.set(3, 3, &(Mat::<f64>::identity(m, m) * faer::Scale(step.gamma)));
    let scale = 1.0 + norm(&next) + norm(step.lyapunov) + step.gamma * ((n + m) as f64).sqrt();
    RequiredLmi {
        label: "(a') one-step cost block at the current state >= 0".into(),
        matrix: blk.finish(),
        kind: Definiteness::PositiveSemidefinite,
        scale,
    }
}
