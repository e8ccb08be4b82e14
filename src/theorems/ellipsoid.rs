//! The invariant-ellipsoid constraints of a constrained Theorem 1/3 design (theory.md §10).
//! With `E = {e : e' X⁻¹ e ≤ 1}`:
//! - E inside the premise face `|e_k| ≤ d`: `X[k,k] ≤ d²`;
//! - input j within `±d_j` of its feedforward on E for rule i's gain:
//!   `[X, M_i' e_j; e_j' M_i, d_j²] ⪰ 0` (Schur: `k_ij X k_ij' ≤ d_j²` with `M_i = K_i X`);
//! - a required error e0 in E: `[1, e0'; e0, X] ⪰ 0`;
//! - the objective, the largest certified step along v: `min τ` with `[τ, v'; v, X] ⪰ 0`
//!   (`s_max = 1/√τ`), or, with required steps and no direction, the largest common scale
//!   of the steps (`[τ, e0'; e0, X] ⪰ 0`, `τ ≤ 1`, scale `1/√τ`).
//!
//! These fix the scale of X, so the `X ⪰ I` normalization of §4 is dropped; strictness is a
//! margin relative to the data ([`margin`]), and `X ⪯ cap I` keeps the optimum attained when
//! nothing else bounds the ellipsoid.
use crate::certificate::Lyapunov;
use crate::certificate::{Certificate, Definiteness, EllipsoidLimits, RequiredLmi};
use crate::lmi::{AffineMat, LmiProblem, SdpSolution, VarId};
use crate::model::TsModel;
use crate::spec::Constraints;
use faer::Mat;

/// The objective of a constrained design.
#[derive(Debug, Clone, PartialEq)]
pub enum StepObjective {
    /// Maximize the certified step along this error direction.
    Direction(Vec<f64>),
    /// Maximize the common scale of the required steps (at least 1).
    ScaleRequired,
}

/// A constrained design's ellipsoid: what it must satisfy and what it maximizes.
#[derive(Debug, Clone, PartialEq)]
pub struct EllipsoidDesign {
    /// Faces, input room and required errors (what the design claims).
    pub limits: EllipsoidLimits,
    /// The objective.
    pub objective: StepObjective,
}

/// The ellipsoid design of a spec's constraints on `model` (`None`: unconstrained). Faces
/// of redundant premises are left out: the model is exact for any value of them.
pub fn design_of(c: &Constraints, model: &TsModel) -> Option<EllipsoidDesign> {
    if c.is_empty() {
        return None;
    }
    let n = model.states.len();
    let unit = |k: usize, s: f64| (0..n).map(|i| if i == k { s } else { 0.0 }).collect::<Vec<f64>>();
    let limits = EllipsoidLimits {
        faces: c
            .faces
            .iter()
            .filter(|f| !model.redundant_premises.contains(&f.premise))
            .map(|f| (f.state, f.half_width()))
            .collect(),
        input_room: c.input_bounds.iter().map(|b| (b.input, b.room())).collect(),
        required: c.steps.iter().map(|(k, _, s)| unit(*k, *s)).collect(),
    };
    let objective = match &c.maximize_step {
        Some((k, _)) => StepObjective::Direction(unit(*k, 1.0)),
        None => StepObjective::ScaleRequired,
    };
    Some(EllipsoidDesign { limits, objective })
}

/// The squared length scale of the ellipsoid the data implies (faces, steps; 1 without).
fn length_scale_sq(e: &EllipsoidDesign) -> f64 {
    let faces = e.limits.faces.iter().map(|f| f.1 * f.1);
    let steps = e.limits.required.iter().map(|v| v.iter().map(|x| x * x).sum::<f64>());
    let l = faces.chain(steps).fold(0.0, f64::max);
    if l > 0.0 { l } else { 1.0 }
}

/// The bound `S ⪯ cap I` on every shape of the SDP, `1e6 L²`: it keeps the optimum attained
/// where the limits leave the ellipsoid unbounded, and is no limit of the design itself.
pub fn size_cap(e: &EllipsoidDesign) -> f64 {
    1e6 * length_scale_sq(e)
}

/// The strictness margin of the Lyapunov conditions: `⪯ −margin I`. Unconstrained designs
/// use 1 (the problem is homogeneous, §4); constrained ones a margin relative to the data,
/// `1e-6 (1 + max_i ‖A_i‖) L²`, far below the conditions' own size and far above round-off.
pub fn margin(model: &TsModel, e: Option<&EllipsoidDesign>) -> f64 {
    let Some(e) = e else { return 1.0 };
    let a = model.rules.iter().map(|v| v.a.norm_l2()).fold(0.0, f64::max);
    1e-6 * (1.0 + a) * length_scale_sq(e)
}

fn unit_row(len: usize, k: usize) -> Mat<f64> {
    Mat::from_fn(1, len, |_, j| if j == k { 1.0 } else { 0.0 })
}

fn column(v: &[f64]) -> Mat<f64> {
    Mat::from_fn(v.len(), 1, |i, _| v[i])
}

fn scalar(v: f64) -> AffineMat {
    AffineMat::constant(Mat::from_fn(1, 1, |_, _| v))
}

/// An input-bound block `[top, row'; row, d²] ⪰ 0`: `top` bounds the ellipsoid's shape from
/// below (X itself for Theorem 1; `U + U' − Q_i ⪯ U' Q_i⁻¹ U` for Theorem 4), `gain` is the
/// matrix whose rows give the feedback (`M_i = K_i X`, or `Y_j = K_j U`).
pub(crate) struct InputBlock {
    /// Label prefix ("rule 2", "Q1, rule 3").
    pub label: String,
    /// The lower bound of the shape in the Schur form.
    pub top: AffineMat,
    /// The gain term, inputs × states.
    pub gain: AffineMat,
}

/// The weight of `τ` in the objective (`min τ`).
const TAU_WEIGHT: f64 = 1.0;

/// The `τ ≤ 1` of a design whose required steps must fit ([`StepObjective::ScaleRequired`]).
/// A decay search's probes solve the design's SDP without it ([`ScaleBound::relaxed`]): near
/// the fastest decay the SDP with it is feasible or infeasible by a hair, where
/// interior-point solvers stall (`attitude_fly`'s decay search: tsfc-ipm and then Clarabel,
/// 191 iterations, both without an answer), while the SDP without it stays strictly
/// feasible. The answer then says whether the steps fit, and a dual point of the relaxed SDP
/// whose bound on τ exceeds 1 is, with the multiplier of `τ ≤ 1` added, a Farkas certificate
/// of the design's SDP ([`ScaleBound::lift`], theory.md §10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleBound {
    /// Its place in the design SDP's constraints.
    pub index: usize,
    /// τ.
    pub tau: VarId,
}

impl ScaleBound {
    /// The design SDP without `τ ≤ 1`.
    pub fn relaxed(&self, full: &LmiProblem) -> LmiProblem {
        full.without_constraint(self.index)
    }

    /// Makes a solution of [`ScaleBound::relaxed`] one of `full`: its dual point gets the
    /// multiplier of `τ ≤ 1`, 0 (a dual point of the relaxed SDP is one of the full SDP), or,
    /// when the answer has `τ > 1`, τ's objective weight. Then `Σ_k ⟨F_k, Z⟩` loses τ's
    /// objective coefficient and the constant gains it: `A* Z ≈ 0` and `Σ ⟨F_0, Z⟩ = 1 − d`
    /// for the relaxed dual objective `d`, a Farkas certificate when `d > 1`, for the checker
    /// to judge. Returns the answer's τ when it converged to a finite point (`τ > 1`: the
    /// steps do not fit).
    pub fn lift(&self, full: &LmiProblem, sol: &mut SdpSolution) -> Option<f64> {
        let converged = sol.status.is_converged();
        let finite = sol.x.len() == full.n_scalars() && sol.x.iter().all(|v| v.is_finite());
        let tau = (converged && finite).then(|| full.value(self.tau, &sol.x)[(0, 0)]);
        let exceeded = tau.is_some_and(|t| t > 1.0);
        let multiplier = if exceeded { TAU_WEIGHT } else { 0.0 };
        match &mut sol.dual {
            Some(z) if z.len() + 1 == full.n_constraints() => {
                z.insert(self.index, Mat::from_fn(1, 1, |_, _| multiplier));
            }
            _ => sol.dual = None,
        }
        tau
    }
}

/// Adds the ellipsoid's constraints and objective for the ellipsoids `{e' S⁻¹ e ≤ 1}`, one
/// per shape S (X; or every Q_i), and the input blocks; returns the LMIs added, `τ` and, when
/// the required steps must fit, their `τ ≤ 1`.
pub(crate) fn add(
    p: &mut LmiProblem,
    shapes: &[AffineMat],
    blocks: &[InputBlock],
    e: &EllipsoidDesign,
) -> (usize, VarId, Option<ScaleBound>) {
    let n = shapes[0].rows();
    let mut lmis = 0;
    for (si, se) in shapes.iter().enumerate() {
        for &(k, d) in &e.limits.faces {
            let row = unit_row(n, k);
            let skk = se.lmul(&row).rmul(&row.transpose().to_owned());
            p.require_psd(
                format!("shape {}: face |e_{}| <= {d}", si + 1, k + 1),
                scalar(d * d).minus(&skk),
            );
            lmis += 1;
        }
    }
    for b in blocks {
        for &(j, d) in &e.limits.input_room {
            let row = b.gain.lmul(&unit_row(b.gain.rows(), j));
            let blk = AffineMat::block(&[vec![b.top.clone(), row.t()], vec![row, scalar(d * d)]]);
            p.require_psd(format!("{}: |u{}| <= {d} on E", b.label, j + 1), blk);
            lmis += 1;
        }
    }
    let tau = p.scalar("tau");
    let te = p.var(tau);
    let rhs = match e.objective {
        StepObjective::Direction(_) => scalar(1.0),
        StepObjective::ScaleRequired => te.clone(),
    };
    for se in shapes {
        for (s, e0) in e.limits.required.iter().enumerate() {
            let c = AffineMat::constant(column(e0));
            let blk = AffineMat::block(&[vec![rhs.clone(), c.t()], vec![c, se.clone()]]);
            p.require_psd(format!("step {}: [tau or 1, e0'; e0, S] >= 0", s + 1), blk);
            lmis += 1;
        }
        if let StepObjective::Direction(v) = &e.objective {
            let c = AffineMat::constant(column(v));
            let blk = AffineMat::block(&[vec![te.clone(), c.t()], vec![c, se.clone()]]);
            p.require_psd("objective: [tau, v'; v, S] >= 0", blk);
            lmis += 1;
        }
        let cap = size_cap(e);
        p.require_psd(
            format!("S <= {cap:.3e} I"),
            AffineMat::constant(Mat::<f64>::identity(n, n) * faer::Scale(cap)).minus(se),
        );
        lmis += 1;
    }
    let mut bound = None;
    if e.objective == StepObjective::ScaleRequired {
        bound = Some(ScaleBound {
            index: p.n_constraints(),
            tau,
        });
        p.require_psd("tau <= 1", scalar(1.0).minus(&te));
        lmis += 1;
    }
    p.minimize_scalar(tau, TAU_WEIGHT);
    (lmis, tau, bound)
}

/// The ellipsoid's conditions rebuilt from a certificate (the theorem's own cross-check):
/// `d² − S[k,k] ≥ 0`, `[S, S k'; k S, d²] ⪰ 0` per shape, rule and input (Theorem 4 with
/// the shape Q_i: implied by its `U + U' − Q_i` block), `[1, e0'; e0, S] ⪰ 0`.
pub(crate) fn required(limits: &EllipsoidLimits, cert: &Certificate) -> Vec<RequiredLmi> {
    let shapes: Vec<&Mat<f64>> = match &cert.lyapunov {
        Lyapunov::Quadratic { x } | Lyapunov::Mpc { x, .. } => vec![x],
        Lyapunov::Pdlf { q, .. } => q.iter().collect(),
    };
    let psd = |label: String, matrix: Mat<f64>| {
        let scale = matrix.norm_l2();
        RequiredLmi {
            label,
            matrix,
            kind: Definiteness::PositiveSemidefinite,
            scale,
        }
    };
    let mut out = Vec::new();
    for (si, x) in shapes.iter().enumerate() {
        let n = x.nrows();
        for &(k, d) in &limits.faces {
            out.push(psd(
                format!("shape {}: face |e_{}| <= {d}: d^2 - S[k,k] >= 0", si + 1, k + 1),
                Mat::from_fn(1, 1, |_, _| d * d - x[(k, k)]),
            ));
        }
        for (i, k) in cert.gains.iter().enumerate() {
            for &(j, d) in &limits.input_room {
                let row = k.as_ref().submatrix(j, 0, 1, n).to_owned() * *x;
                let blk = super::block2(x, &row.transpose().to_owned(), &Mat::from_fn(1, 1, |_, _| d * d));
                out.push(psd(
                    format!(
                        "shape {}, rule {}: [S, S k'; k S, d^2] >= 0 (input {})",
                        si + 1,
                        i + 1,
                        j + 1
                    ),
                    blk,
                ));
            }
        }
        for (s, e0) in limits.required.iter().enumerate() {
            let blk = super::block2(&Mat::from_fn(1, 1, |_, _| 1.0), &column(e0).transpose().to_owned(), x);
            out.push(psd(
                format!("shape {}, step {}: [1, e0'; e0, S] >= 0", si + 1, s + 1),
                blk,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::SdpSolver;
    use crate::lmi::SolverStatus;
    use crate::lmi::clarabel::ClarabelSolver;
    use crate::lmi::dual;

    /// `min τ` with `[τ, 1; 1, x] ⪰ 0` (τ ≥ 1/x), `x ≤ x_max` and `τ ≤ 1`: the relaxed
    /// optimum is τ = 1/x_max. Returns the full problem and its scale bound.
    fn steps_within(x_max: f64) -> (LmiProblem, ScaleBound) {
        let mut p = LmiProblem::new();
        let x = p.scalar("x");
        let tau = p.scalar("tau");
        let (xe, te) = (p.var(x), p.var(tau));
        let one = scalar(1.0);
        p.require_psd(
            "step",
            AffineMat::block(&[vec![te.clone(), one.clone()], vec![one, xe.clone()]]),
        );
        p.require_psd("x <= x_max", scalar(x_max).minus(&xe));
        let bound = ScaleBound {
            index: p.n_constraints(),
            tau,
        };
        p.require_psd("tau <= 1", scalar(1.0).minus(&te));
        p.minimize_scalar(tau, TAU_WEIGHT);
        (p, bound)
    }

    #[test]
    fn an_answer_with_tau_above_one_lifts_to_a_farkas_certificate_and_a_corrupted_one_does_not() {
        let (full, bound) = steps_within(0.5);
        let relaxed = bound.relaxed(&full);
        assert_eq!(relaxed.n_constraints() + 1, full.n_constraints());
        let mut sol = ClarabelSolver::default().solve(&relaxed).unwrap();
        assert_eq!(sol.status, SolverStatus::Solved);
        assert!((sol.objective - 2.0).abs() < 1e-6, "tau* = {}", sol.objective);
        let relaxed_dual = sol.dual.clone().unwrap();
        assert!(
            bound.lift(&full, &mut sol).is_some_and(|t| t > 1.0),
            "tau = 2 > 1: the steps do not fit"
        );
        let z = sol.dual.clone().unwrap();
        assert_eq!(z[bound.index][(0, 0)], TAU_WEIGHT);
        // Σ ⟨F_0, Z'⟩ = 1 − d = −1 with A* Z' ≈ 0: infeasible far beyond MIN_RADIUS
        let proof = dual::infeasibility(&full, &z).unwrap();
        assert!((proof.value + 1.0).abs() < 1e-6, "value {}", proof.value);
        assert!(proof.proves(), "radius {}", proof.radius());
        // Corrupted: no multiplier on τ ≤ 1 (A* Z' = c ≠ 0), or the dual point scaled so that
        // its bound on τ is below 1 (Σ ⟨F_0, Z'⟩ > 0): neither proves anything.
        let mut no_multiplier = z.clone();
        no_multiplier[bound.index][(0, 0)] = 0.0;
        assert!(!dual::infeasibility(&full, &no_multiplier).unwrap().proves());
        let mut weak: Vec<Mat<f64>> = relaxed_dual.iter().map(|m| m * faer::Scale(0.4)).collect();
        weak.insert(bound.index, Mat::from_fn(1, 1, |_, _| TAU_WEIGHT));
        assert!(!dual::infeasibility(&full, &weak).unwrap().proves());
    }

    #[test]
    fn an_answer_with_tau_at_most_one_is_one_of_the_full_sdp() {
        let (full, bound) = steps_within(2.0);
        let mut sol = ClarabelSolver::default().solve(&bound.relaxed(&full)).unwrap();
        assert!((sol.objective - 0.5).abs() < 1e-6, "tau* = {}", sol.objective);
        assert!(
            bound.lift(&full, &mut sol).is_some_and(|t| t <= 1.0),
            "tau = 1/2: the steps fit"
        );
        let z = sol.dual.unwrap();
        assert_eq!((z.len(), z[bound.index][(0, 0)]), (full.n_constraints(), 0.0));
        // the relaxed dual point, with a zero multiplier, bounds τ on the full SDP
        let lb = dual::lower_bound(&full, &z).unwrap().within(10.0);
        assert!((lb - 0.5).abs() < 1e-6, "bound {lb}");
    }
}
