//! Stability analysis of a discrete closed loop `x+ = Σ_i Σ_j h_i h_j G_ij x` with fixed
//! gains (`G_ij = A_i − B_i K_j`), used to judge a design on a plant it was not designed for
//! (sweep-ts).
//!
//! * Common quadratic Lyapunov function: `P ≻ 0` with `G' P G − P ≺ 0` for every `G_ii` and
//!   every pair average `(G_ij + G_ji)/2`: the closed-loop matrix is a convex combination of
//!   these (weights `h_i²`, `2 h_i h_j`), and `G ↦ G' P G` is matrix-convex.
//! * Parameter-dependent (theory.md §6 with the gains fixed, λ = 1): `Q_i ≻ 0`, slack U,
//!   `[−Q_q, G_ij U; *, (Q_i + Q_j)/2 − U − U']` with the Tanaka–Wang double-sum split.
//!
//! Both are normalized like the synthesis conditions (`⪰ I`, `⪯ −I`, min t) and verified by
//! rebuilding every matrix and computing its eigenvalues; only a verified certificate counts.
use super::{RequiredLmi, block2, fro};
use crate::certificate::check;
use crate::lmi::{AffineMat, LmiProblem, SdpSolution, SdpSolver};
use faer::Mat;
use serde::{Deserialize, Serialize};

/// The outcome of a stability analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AnalysisVerdict {
    /// A certificate was found and verified.
    Certified,
    /// The solver's Farkas certificate proves the LMIs infeasible (checked, theory.md §13;
    /// the loop may still be stable).
    Infeasible,
    /// No verified certificate and no infeasibility certificate.
    Inconclusive,
    /// Not run: a vertex loop is unstable (local spectral radius ≥ 1), so no Lyapunov
    /// function of the blended loop exists and the point's verdict is already decided.
    NotNeeded,
}

impl AnalysisVerdict {
    /// The JSON string.
    pub fn as_str(&self) -> &'static str {
        match self {
            AnalysisVerdict::Certified => "certified",
            AnalysisVerdict::Infeasible => "infeasible",
            AnalysisVerdict::Inconclusive => "inconclusive",
            AnalysisVerdict::NotNeeded => "not-needed",
        }
    }
}

/// A stability analysis of a closed loop.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AnalysisOutcome {
    /// Its verdict.
    pub verdict: AnalysisVerdict,
    /// The solver's status.
    pub solver_status: String,
    /// Worst relative margin of the rebuilt conditions (when a candidate existed).
    pub worst_relative_margin: Option<f64>,
}

/// `G_ij = A_i − B_i K_j` for all i, j.
pub fn closed_loops(vertices: &[(Mat<f64>, Mat<f64>)], gains: &[Mat<f64>]) -> Vec<Vec<Mat<f64>>> {
    vertices
        .iter()
        .map(|(a, b)| gains.iter().map(|k| a - b * k).collect())
        .collect()
}

/// The matrices G whose decrease the CQLF test needs: `G_ii` and `(G_ij + G_ji)/2`, i < j.
fn cqlf_matrices(g: &[Vec<Mat<f64>>]) -> Vec<(String, Mat<f64>)> {
    let r = g.len();
    let mut out: Vec<(String, Mat<f64>)> = (0..r).map(|i| (format!("G{0}{0}", i + 1), g[i][i].clone())).collect();
    for (i, j) in (0..r).flat_map(|i| (i + 1..r).map(move |j| (i, j))) {
        {
            out.push((
                format!("(G{0}{1} + G{1}{0})/2", i + 1, j + 1),
                (&g[i][j] + &g[j][i]) * faer::Scale(0.5),
            ));
        }
    }
    out
}

/// The verdict of a solve: certified when its candidate's rebuilt conditions pass,
/// infeasible only when the solver's Farkas certificate checks against `problem`
/// (theory.md §13).
fn outcome(problem: &LmiProblem, sol: &SdpSolution, checks: Option<Vec<RequiredLmi>>) -> AnalysisOutcome {
    // one eigen-check per rebuilt matrix
    let results: Option<Vec<_>> = checks.as_ref().map(|c| c.iter().map(check).collect());
    let worst = results
        .as_ref()
        .map(|r| r.iter().map(|c| c.relative_margin).fold(f64::INFINITY, f64::min));
    let passed = results.is_some_and(|r| r.iter().all(|c| c.passed));
    let verdict = if passed {
        AnalysisVerdict::Certified
    } else if crate::lmi::dual::certified_infeasible(problem, sol) {
        AnalysisVerdict::Infeasible
    } else {
        AnalysisVerdict::Inconclusive
    };
    AnalysisOutcome {
        verdict,
        solver_status: sol.status.as_str().to_string(),
        worst_relative_margin: worst,
    }
}

/// Common quadratic Lyapunov function for the closed-loop vertex set.
pub fn cqlf(g: &[Vec<Mat<f64>>], solver: &dyn SdpSolver) -> crate::Result<AnalysisOutcome> {
    let n = g[0][0].nrows();
    let mats = cqlf_matrices(g);
    let mut p = LmiProblem::new();
    let pv = p.symmetric("P", n);
    let t = p.scalar("t");
    let eye = Mat::<f64>::identity(n, n);
    let pe = p.var(pv);
    p.require_psd("P - I", pe.plus_const(&(&eye * faer::Scale(-1.0))));
    p.require_psd("t I - P", p.var(t).times_identity(n).minus(&pe));
    for (label, gm) in &mats {
        p.require_nsd(
            format!("{label}' P {label} - P + I"),
            pe.rmul(gm).lmul(&gm.transpose().to_owned()).minus(&pe).plus_const(&eye),
        );
    }
    p.minimize_scalar(t, 1.0);
    let sol = crate::lmi::auto::solve_or_fall_back(solver, &p)?.solution;
    let checks = (!sol.status.claims_infeasible() && sol.x.iter().all(|v| v.is_finite())).then(|| {
        let pm = p.value(pv, &sol.x);
        let mut reqs = vec![RequiredLmi {
            label: "P > 0".into(),
            matrix: pm.clone(),
            kind: super::Definiteness::PositiveDefinite,
            scale: fro(&pm),
        }];
        for (label, gm) in &mats {
            let gpg = gm.transpose() * &pm * gm;
            reqs.push(RequiredLmi {
                label: format!("{label}' P {label} - P < 0"),
                matrix: &gpg - &pm,
                kind: super::Definiteness::NegativeDefinite,
                scale: fro(&gpg) + fro(&pm),
            });
        }
        reqs
    });
    Ok(outcome(&p, &sol, checks))
}

/// Parameter-dependent Lyapunov function (Theorem 4's conditions with the gains fixed, λ = 1).
pub fn pdlf(g: &[Vec<Mat<f64>>], common_b: bool, solver: &dyn SdpSolver) -> crate::Result<AnalysisOutcome> {
    let r = g.len();
    let n = g[0][0].nrows();
    let mut p = LmiProblem::new();
    let qs: Vec<_> = (0..r).map(|i| p.symmetric(&format!("Q{}", i + 1), n)).collect();
    let u = p.full("U", n, n);
    let t = p.scalar("t");
    let eye = Mat::<f64>::identity(n, n);
    for q in &qs {
        let qe = p.var(*q);
        p.require_psd("Q - I", qe.plus_const(&(&eye * faer::Scale(-1.0))));
        p.require_psd("t I - Q", p.var(t).times_identity(n).minus(&qe));
    }
    p.minimize_scalar(t, 1.0);
    let ue = p.var(u);
    let qx: Vec<AffineMat> = qs.iter().map(|q| p.var(*q)).collect();
    let usym = ue.he();
    // M^q_ij as an affine expression
    let m_expr = |q: usize, i: usize, j: usize| -> AffineMat {
        let off = ue.lmul(&g[i][j]);
        let br = qx[i].plus(&qx[j]).scale_by(0.5).minus(&usym);
        AffineMat::block(&[vec![qx[q].scale_by(-1.0), off.clone()], vec![off.t(), br]])
    };
    let pairs: Vec<(usize, usize)> = (0..r)
        .flat_map(|i| (i..r).map(move |j| (i, j)))
        .filter(|(i, j)| i == j || !common_b)
        .collect();
    let eye2 = Mat::<f64>::identity(2 * n, 2 * n);
    for q in 0..r {
        for &(i, j) in &pairs {
            let f = if i == j {
                m_expr(q, i, i)
            } else {
                m_expr(q, i, j).plus(&m_expr(q, j, i))
            };
            p.require_nsd(format!("q {q} ({i}, {j})"), f.plus_const(&eye2));
        }
    }
    let sol = crate::lmi::auto::solve_or_fall_back(solver, &p)?.solution;
    let checks = (!sol.status.claims_infeasible() && sol.x.iter().all(|v| v.is_finite())).then(|| {
        let qm: Vec<Mat<f64>> = qs.iter().map(|q| p.value(*q, &sol.x)).collect();
        let um = p.value(u, &sol.x);
        let us = &um + um.transpose();
        let mut reqs: Vec<RequiredLmi> = qm
            .iter()
            .map(|q| RequiredLmi {
                label: "Q > 0".into(),
                matrix: q.clone(),
                kind: super::Definiteness::PositiveDefinite,
                scale: fro(q),
            })
            .collect();
        let mij = |q: usize, i: usize, j: usize| -> (Mat<f64>, f64) {
            let off = &g[i][j] * &um;
            let br = (&qm[i] + &qm[j]) * faer::Scale(0.5) - &us;
            (
                block2(&(&qm[q] * faer::Scale(-1.0)), &off, &br),
                2.0 * fro(&off) + fro(&qm[q]) + fro(&br) + fro(&us),
            )
        };
        // verification checks every pair, also those implied by a common B
        for q in 0..r {
            for i in 0..r {
                for j in i..r {
                    let ((m, s), label) = if i == j {
                        (mij(q, i, i), format!("q {} rule {}", q + 1, i + 1))
                    } else {
                        let (a, sa) = mij(q, i, j);
                        let (b, sb) = mij(q, j, i);
                        ((a + b, sa + sb), format!("q {} pair ({}, {})", q + 1, i + 1, j + 1))
                    };
                    reqs.push(RequiredLmi {
                        label,
                        matrix: m,
                        kind: super::Definiteness::NegativeDefinite,
                        scale: s,
                    });
                }
            }
        }
        reqs
    });
    Ok(outcome(&p, &sol, checks))
}
