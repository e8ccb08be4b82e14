//! Theorem 4, parameter-dependent Lyapunov function with decay (theory.md §6, Klug 2015,
//! corrected thesis eq. 3.11). `V = x' Q(h)^{-1} x`, `Q(h) = Σ h_i Q_i`, slack `U`,
//! `K_j = Y_j U^{-1}` (law `u = −K x`). With
//!
//! `M^q_ij = [−Q_q, A_i U − B_i Y_j; *, λ((Q_i + Q_j)/2 − U − U')]`
//!
//! the conditions are `M^q_ii ≺ 0` and `M^q_ij + M^q_ji ≺ 0` (i < j) for every q — the pair
//! form is exactly theory.md §6's `[−2Q_q, (A_i + A_j)U − B_i Y_j − B_j Y_i; *, λ(Q_i + Q_j −
//! 2U − 2U')]` — or the Tuan relaxation of the same double sum. Every local loop then has its
//! poles in `|z| < √λ`. `common_q` uses one Q (a quadratic Lyapunov function).
//! Normalization as Theorem 1: `Q_i ⪰ I`, conditions `⪯ −I`, minimize `t` with `Q_i ⪯ t I`.
use super::ellipsoid::{self, EllipsoidDesign};
use super::{
    BuiltProblem, Certificate, Condition, Definiteness, Disk, Lyapunov, RequiredLmi, block2, double_sum_conditions, fro,
};
use crate::lmi::{AffineMat, LmiProblem};
use crate::model::TsModel;
use crate::spec::Relaxation;
use faer::Mat;
use faer::linalg::solvers::Solve;

/// Theorem 4 (theory.md §6): parameter-dependent Lyapunov function with decay.
pub struct KlugPdlf {
    /// The decay λ.
    pub lambda: f64,
    /// One common Q.
    pub common_q: bool,
    /// The double-sum relaxation.
    pub relaxation: Relaxation,
    /// The invariant-ellipsoid constraints (theory.md §10, Theorem 4 forms), if constrained.
    pub ellipsoid: Option<EllipsoidDesign>,
}

impl KlugPdlf {
    fn q_names(&self, r: usize) -> Vec<String> {
        if self.common_q {
            vec!["Q".to_string()]
        } else {
            (1..=r).map(|i| format!("Q{i}")).collect()
        }
    }
    /// Index of the Q used for rule i.
    fn qi(&self, i: usize) -> usize {
        if self.common_q { 0 } else { i }
    }
}

/// `K U = Y` for a general (non-symmetric) U; `None` if U is singular.
fn right_solve_general(y: &Mat<f64>, u: &Mat<f64>) -> Option<Mat<f64>> {
    let lu = u.transpose().to_owned().partial_piv_lu();
    let kt = lu.solve(y.transpose().to_owned());
    let k = kt.transpose().to_owned();
    // reject a singular U (the LU solve returns non-finite or inaccurate values)
    let resid = crate::linalg::max_abs((&k * u - y).as_ref());
    (k.as_ref().norm_max().is_finite() && resid <= 1e-8 * (1.0 + crate::linalg::max_abs(y.as_ref()))).then_some(k)
}

impl Condition for KlugPdlf {
    fn id(&self) -> crate::spec::Theorem {
        crate::spec::Theorem::KlugPdlf
    }

    fn build(&self, model: &TsModel) -> BuiltProblem {
        let n = model.states.len();
        let m = model.inputs.len();
        let r = model.rules.len();
        let mut p = LmiProblem::new();
        let qs: Vec<_> = self.q_names(r).iter().map(|nm| p.symmetric(nm, n)).collect();
        let u = p.full("U", n, n);
        let ys: Vec<_> = (0..r).map(|j| p.full(&format!("Y{}", j + 1), m, n)).collect();
        let margin = ellipsoid::margin(model, self.ellipsoid.as_ref());
        let eye2 = Mat::<f64>::identity(2 * n, 2 * n) * faer::Scale(margin);
        let mut scale_bound = None;
        let (mut lmis, objective) = match &self.ellipsoid {
            None => {
                let t = p.scalar("t");
                let eye = Mat::<f64>::identity(n, n);
                for (k, q) in qs.iter().enumerate() {
                    let qe = p.var(*q);
                    p.require_psd(
                        format!("Q{} - I >= 0", k + 1),
                        qe.plus_const(&(&eye * faer::Scale(-1.0))),
                    );
                    p.require_psd(format!("t I - Q{} >= 0", k + 1), p.var(t).times_identity(n).minus(&qe));
                }
                p.minimize_scalar(t, 1.0);
                (2 * qs.len(), ("t", t))
            }
            Some(e) => {
                // |k_jr x| <= d on every E_q: [U + U' − Q_q, Y_j' e_r; e_r' Y_j, d²] ⪰ 0
                // (U' Q_q⁻¹ U ⪰ U + U' − Q_q; theory.md §10).
                let shapes: Vec<AffineMat> = qs.iter().map(|q| p.var(*q)).collect();
                let usym = p.var(u).he();
                let mut blocks = Vec::new();
                for (qi, sq) in shapes.iter().enumerate() {
                    for (j, y) in ys.iter().enumerate() {
                        blocks.push(ellipsoid::InputBlock {
                            label: format!("Q{}, rule {}", qi + 1, j + 1),
                            top: usym.minus(sq),
                            gain: p.var(*y),
                        });
                    }
                }
                let (added, tau, bound) = ellipsoid::add(&mut p, &shapes, &blocks, e);
                scale_bound = bound;
                (added, ("tau", tau))
            }
        };
        let ue = p.var(u);
        let qx: Vec<AffineMat> = qs.iter().map(|q| p.var(*q)).collect();
        let yx: Vec<AffineMat> = ys.iter().map(|y| p.var(*y)).collect();
        let u_sym = ue.he();
        let mij = |q: usize, i: usize, j: usize| -> AffineMat {
            let off = ue.lmul(&model.rules[i].a).minus(&yx[j].lmul(&model.rules[i].b));
            let br = qx[self.qi(i)]
                .plus(&qx[self.qi(j)])
                .scale_by(0.5)
                .minus(&u_sym)
                .scale_by(self.lambda);
            AffineMat::block(&[vec![qx[q].scale_by(-1.0), off.clone()], vec![off.t(), br]])
        };
        let (conds, pairs_dropped_per_q) = double_sum_conditions(r, self.relaxation, model.common_b());
        let q_count = qs.len();
        for q in 0..q_count {
            for (label, terms) in &conds {
                let mut f = AffineMat::zeros(2 * n, 2 * n);
                for &(c, i, j) in terms {
                    f = f.plus(&mij(q, i, j).scale_by(c));
                }
                p.require_nsd(format!("q = {}, {label} <= -margin I", q + 1), f.plus_const(&eye2));
                lmis += 1;
            }
        }
        let rule_vars = (0..r)
            .map(|i| if self.common_q { vec![ys[i]] } else { vec![qs[i], ys[i]] })
            .collect();
        let mut vars: Vec<(String, _)> = self.q_names(r).into_iter().zip(qs).collect();
        vars.push(("U".into(), u));
        vars.push((objective.0.into(), objective.1));
        vars.extend(ys.iter().enumerate().map(|(j, y)| (format!("Y{}", j + 1), *y)));
        BuiltProblem {
            problem: p,
            vars,
            lmis,
            pairs_dropped: pairs_dropped_per_q * q_count,
            scale_bound,
            rule_vars,
        }
    }

    fn certificate(&self, built: &BuiltProblem, x: &[f64]) -> Option<Certificate> {
        let r = built.vars.iter().filter(|(n, _)| n.starts_with('Y')).count();
        let u = built.value("U", x);
        let gains = (0..r)
            .map(|j| right_solve_general(&built.value(&format!("Y{}", j + 1), x), &u))
            .collect::<Option<Vec<_>>>()?;
        let q = self.q_names(r).iter().map(|nm| built.value(nm, x)).collect();
        Some(Certificate {
            gains,
            lyapunov: Lyapunov::Pdlf {
                q,
                u,
                lambda: self.lambda,
            },
        })
    }

    fn required(&self, model: &TsModel, cert: &Certificate) -> Vec<RequiredLmi> {
        let r = model.rules.len();
        let names = self.q_names(r);
        let Lyapunov::Pdlf { q, u, .. } = &cert.lyapunov else {
            return vec![RequiredLmi::unusable("Theorem 4", cert)];
        };
        if q.len() != names.len() {
            return vec![RequiredLmi::unusable("Theorem 4", cert)];
        }
        let qs: Vec<&Mat<f64>> = q.iter().collect();
        let ys: Vec<Mat<f64>> = cert.gains.iter().map(|k| k * u).collect();
        let mut out: Vec<RequiredLmi> = names
            .iter()
            .zip(&qs)
            .map(|(n, q)| RequiredLmi {
                label: format!("{n} > 0"),
                matrix: (*q).clone(),
                kind: Definiteness::PositiveDefinite,
                scale: fro(q),
            })
            .collect();
        let usym = u + u.transpose();
        let mij = |q: usize, i: usize, j: usize| -> (Mat<f64>, f64) {
            let v = &model.rules[i];
            let au = &v.a * u;
            let by = &v.b * &ys[j];
            let off = &au - &by;
            let qi = qs[self.qi(i)];
            let qj = qs[self.qi(j)];
            let br = ((qi + qj) * faer::Scale(0.5) - &usym) * faer::Scale(self.lambda);
            let blk = block2(&(qs[q] * faer::Scale(-1.0)), &off, &br);
            let scale =
                2.0 * (fro(&au) + fro(&by)) + fro(qs[q]) + self.lambda * (0.5 * (fro(qi) + fro(qj)) + fro(&usym));
            (blk, scale)
        };
        let (conds, _) = double_sum_conditions(r, self.relaxation, false);
        for q in 0..qs.len() {
            for (label, terms) in &conds {
                let (mut f, mut scale) = (Mat::<f64>::zeros(2 * u.nrows(), 2 * u.nrows()), 0.0);
                for &(c, i, j) in terms {
                    let (m, s) = mij(q, i, j);
                    f += &m * faer::Scale(c);
                    scale += c * s;
                }
                out.push(RequiredLmi {
                    label: format!(
                        "q = {}, {label}: [-Q_q, A_i U - B_i K_j U; *, lambda((Q_i + Q_j)/2 - U - U')] sums < 0",
                        q + 1
                    ),
                    matrix: f,
                    kind: Definiteness::NegativeDefinite,
                    scale,
                });
            }
        }
        if let Some(e) = &self.ellipsoid {
            out.extend(ellipsoid::required(&e.limits, cert));
        }
        out
    }

    fn disk(&self) -> Option<Disk> {
        Some(Disk {
            center: 0.0,
            radius: self.lambda.sqrt(),
        })
    }

    fn relaxation(&self) -> Option<Relaxation> {
        Some(self.relaxation)
    }

    fn claimed(&self) -> super::Claimed {
        super::Claimed::Pdlf {
            relaxation: self.relaxation,
            ellipsoid: self.ellipsoid.as_ref().map(|e| e.limits.clone()),
        }
    }
}
