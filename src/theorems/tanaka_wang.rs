//! Theorem 1, Tanaka–Wang quadratic stabilization (theory.md §4, thesis eq. 2.20).
//!
//! With `M_ij = He(A_i X − B_i M_j)`: `M_ii ≺ 0` and `M_ij + M_ji ≺ 0` for `i < j` (or the
//! Tuan et al. 2001 relaxation), `X ≻ 0`; `K_i = M_i X^{-1}`.
//!
//! Formulation (docs/design/lmi-formulation.md): the conditions are homogeneous in `(X, M_i)`, so
//! strict feasibility is equivalent to `X ⪰ I` with every condition `⪯ −I` (scale any strict
//! solution up). Among those we minimize `t` with `X ⪯ t I`: a bounded problem whose solution
//! has a condition number of X at most t, and whose verdict does not depend on the margin.
//! A constrained design (input bounds, premise box, required steps; theory.md §10) replaces
//! the normalization and objective by the ellipsoid's (see [`super::ellipsoid`]).
use super::ellipsoid::{self, EllipsoidDesign};
use super::{BuiltProblem, Certificate, Condition, Definiteness, Lyapunov, RequiredLmi, double_sum_conditions, fro};
use crate::linalg::right_solve_spd;
use crate::lmi::{AffineMat, LmiProblem};
use crate::model::TsModel;
use crate::spec::Relaxation;
use faer::Mat;

/// Theorem 1 (theory.md §4): quadratic stabilization by PDC.
pub struct TanakaWang {
    /// The double-sum relaxation.
    pub relaxation: Relaxation,
    /// Guaranteed decay rate α ≥ 0: every `M_ij` gets `+ 2α X`, so `V̇ ≤ −2α V` for the
    /// blended loop (Σ h_i h_j = 1; theory.md §10).
    pub alpha: f64,
    /// The invariant-ellipsoid constraints and objective (theory.md §10), if constrained.
    pub ellipsoid: Option<EllipsoidDesign>,
}

/// Variables, normalization and the Theorem 1 conditions; shared by Theorem 3, which adds
/// its disk conditions to the same problem.
pub(crate) fn build_base(
    model: &TsModel,
    relaxation: Relaxation,
    alpha: f64,
    ellipsoid: Option<&EllipsoidDesign>,
) -> BuiltProblem {
    let n = model.states.len();
    let m = model.inputs.len();
    let r = model.rules.len();
    let mut p = LmiProblem::new();
    let x = p.symmetric("X", n);
    let mv: Vec<_> = (0..r).map(|i| p.full(&format!("M{}", i + 1), m, n)).collect();
    let xe = p.var(x);
    let margin = ellipsoid::margin(model, ellipsoid);
    let eye = Mat::<f64>::identity(n, n) * faer::Scale(margin);
    let mut scale_bound = None;
    let (mut lmis, objective) = match ellipsoid {
        None => {
            let t = p.scalar("t");
            p.require_psd("X - I >= 0", xe.plus_const(&(&eye * faer::Scale(-1.0))));
            p.require_psd("t I - X >= 0", p.var(t).times_identity(n).minus(&xe));
            p.minimize_scalar(t, 1.0);
            (2, ("t", t))
        }
        Some(e) => {
            let blocks: Vec<ellipsoid::InputBlock> = mv
                .iter()
                .enumerate()
                .map(|(i, v)| ellipsoid::InputBlock {
                    label: format!("rule {}", i + 1),
                    top: xe.clone(),
                    gain: p.var(*v),
                })
                .collect();
            let (added, tau, bound) = ellipsoid::add(&mut p, std::slice::from_ref(&xe), &blocks, e);
            scale_bound = bound;
            (added, ("tau", tau))
        }
    };

    let m_exprs: Vec<AffineMat> = mv.iter().map(|v| p.var(*v)).collect();
    // M_ij = He(A_i X − B_i M_j) + 2α X
    let mij = |i: usize, j: usize| -> AffineMat {
        xe.lmul(&model.rules[i].a)
            .minus(&m_exprs[j].lmul(&model.rules[i].b))
            .he()
            .plus(&xe.scale_by(2.0 * alpha))
    };
    let (conds, pairs_dropped) = double_sum_conditions(r, relaxation, model.common_b());
    for (label, terms) in conds {
        let mut f = AffineMat::zeros(n, n);
        for (c, i, j) in terms {
            f = f.plus(&mij(i, j).scale_by(c));
        }
        p.require_nsd(format!("{label} <= -{margin:.1e} I"), f.plus_const(&eye));
        lmis += 1;
    }
    let mut vars = vec![("X".to_string(), x), (objective.0.to_string(), objective.1)];
    vars.extend(mv.iter().enumerate().map(|(i, v)| (format!("M{}", i + 1), *v)));
    BuiltProblem {
        problem: p,
        vars,
        lmis,
        pairs_dropped,
        scale_bound,
        rule_vars: mv.iter().map(|v| vec![*v]).collect(),
    }
}

/// `K_i = M_i X^{-1}`; `None` unless X is positive definite.
pub(crate) fn certificate_base(built: &BuiltProblem, sol: &[f64], rules: usize) -> Option<Certificate> {
    let x = built.value("X", sol);
    let gains = (0..rules)
        .map(|i| right_solve_spd(built.value(&format!("M{}", i + 1), sol).as_ref(), x.as_ref()))
        .collect::<Option<Vec<_>>>()?;
    Some(Certificate {
        gains,
        lyapunov: Lyapunov::Quadratic { x },
    })
}

/// Every condition of Theorem 1, all pairs included (even when the SDP dropped them), with
/// `M_i = K_i X` recomputed from the gains.
pub(crate) fn required_base(
    model: &TsModel,
    cert: &Certificate,
    relaxation: Relaxation,
    alpha: f64,
    ellipsoid: Option<&EllipsoidDesign>,
) -> Vec<RequiredLmi> {
    let Lyapunov::Quadratic { x } = &cert.lyapunov else {
        return vec![RequiredLmi::unusable("Theorem 1", cert)];
    };
    let ms: Vec<Mat<f64>> = cert.gains.iter().map(|k| k * x).collect();
    let mut out = vec![RequiredLmi {
        label: "X > 0".into(),
        matrix: x.clone(),
        kind: Definiteness::PositiveDefinite,
        scale: fro(x),
    }];
    let mij = |i: usize, j: usize| -> (Mat<f64>, f64) {
        let v = &model.rules[i];
        let ax = &v.a * x;
        let bm = &v.b * &ms[j];
        let decay = x * faer::Scale(2.0 * alpha);
        (
            &ax + ax.transpose() - &bm - bm.transpose() + &decay,
            2.0 * (fro(&ax) + fro(&bm)) + fro(&decay),
        )
    };
    let (conds, _) = double_sum_conditions(model.rules.len(), relaxation, false);
    for (label, terms) in conds {
        let n = x.nrows();
        let (mut f, mut scale) = (Mat::<f64>::zeros(n, n), 0.0);
        let mut parts = Vec::new();
        for (c, i, j) in terms {
            let (m, s) = mij(i, j);
            f += &m * faer::Scale(c);
            scale += c * s;
            parts.push(if c == 1.0 {
                format!("M{}{}", i + 1, j + 1)
            } else {
                format!("{c:.3} M{}{}", i + 1, j + 1)
            });
        }
        out.push(RequiredLmi {
            label: format!(
                "{label}: {} < 0 (M_ij = He(A_i X - B_i K_j X) + 2 alpha X)",
                parts.join(" + ")
            ),
            matrix: f,
            kind: Definiteness::NegativeDefinite,
            scale,
        });
    }
    if let Some(e) = ellipsoid {
        out.extend(ellipsoid::required(&e.limits, cert));
    }
    out
}

impl Condition for TanakaWang {
    fn id(&self) -> crate::spec::Theorem {
        crate::spec::Theorem::TanakaWang
    }
    fn build(&self, model: &TsModel) -> BuiltProblem {
        build_base(model, self.relaxation, self.alpha, self.ellipsoid.as_ref())
    }
    fn certificate(&self, built: &BuiltProblem, x: &[f64]) -> Option<Certificate> {
        certificate_base(built, x, built.vars.iter().filter(|(n, _)| n.starts_with('M')).count())
    }
    fn required(&self, model: &TsModel, cert: &Certificate) -> Vec<RequiredLmi> {
        required_base(model, cert, self.relaxation, self.alpha, self.ellipsoid.as_ref())
    }
    fn relaxation(&self) -> Option<Relaxation> {
        Some(self.relaxation)
    }
    fn claimed(&self) -> super::Claimed {
        super::Claimed::Quadratic {
            relaxation: self.relaxation,
            alpha: self.alpha,
            ellipsoid: self.ellipsoid.as_ref().map(|e| e.limits.clone()),
        }
    }
}
