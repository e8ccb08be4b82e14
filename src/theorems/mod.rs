//! LMI conditions, one file per theorem, each citing theory.md. A condition does two
//! independent things: `build` assembles the SDP (through the [`crate::lmi`] builder), and
//! `required` rebuilds every matrix the theorem needs definite straight from the model and a
//! certificate, for the verifier (`verify`, which this module never calls).
pub mod analysis;
pub mod d_region;
pub mod ellipsoid;
pub mod feng_mpc;
pub mod klug_pdlf;
pub mod tanaka_wang;

pub use crate::certificate::{Certificate, Claim, Claimed, Definiteness, Lyapunov, MpcClaim, RequiredLmi};
use crate::lmi::{LmiProblem, VarId};
use crate::model::TsModel;
use crate::spec::{Decay, Relaxation, TheoremSpec};
use faer::Mat;

/// A disk in the s-plane (continuous) or z-plane (discrete) that the local poles must lie in.
#[derive(Debug, Clone, Copy)]
pub struct Disk {
    /// Center on the real axis.
    pub center: f64,
    /// Radius.
    pub radius: f64,
}

/// The SDP for one design and the handles needed to read the certificate back.
#[derive(Debug, Clone)]
pub struct BuiltProblem {
    /// The SDP.
    pub problem: LmiProblem,
    /// Handles of its variables, by name.
    pub vars: Vec<(String, VarId)>,
    /// LMIs in the SDP (normalization included).
    pub lmis: usize,
    /// Pair conditions left out because every rule has the same B (theory.md §4).
    pub pairs_dropped: usize,
    /// The `τ ≤ 1` the problem is solved without, for a design whose required steps must fit.
    pub scale_bound: Option<ellipsoid::ScaleBound>,
    /// The variables of each rule (`M_i`; `Q_i`, `Y_i`; `Y_i`), in the same order for
    /// every rule: what twin rules may share ([`BuiltProblem::twin_ties`]).
    pub rule_vars: Vec<Vec<VarId>>,
}

impl BuiltProblem {
    /// A variable by name (the theorem's own names).
    pub fn var(&self, name: &str) -> VarId {
        self.vars
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("problem has no variable '{name}'"))
            .1
    }
    /// A variable's value in a solution vector.
    pub fn value(&self, name: &str, x: &[f64]) -> Mat<f64> {
        self.problem.value(self.var(name), x)
    }
    /// `(copy, original)` pairs that set each rule's variables equal to those of its first
    /// twin (`first_twin`, from [`TsModel::first_twin`]). Every condition of Theorems 1, 3, 4
    /// and 5 depends on a rule only through `(A_i, B_i)` and is posed for every rule, pair
    /// or triple alike, so the SDP is invariant under swapping twins' variables, and tying
    /// them keeps its optimum (theory.md §1, "Duplicate rules").
    pub fn twin_ties(&self, first_twin: &[usize]) -> Vec<(VarId, VarId)> {
        if first_twin.len() != self.rule_vars.len() {
            return Vec::new();
        }
        first_twin
            .iter()
            .enumerate()
            .filter(|&(i, &j)| i != j)
            .flat_map(|(i, &j)| self.rule_vars[i].iter().copied().zip(self.rule_vars[j].iter().copied()))
            .collect()
    }
}

/// A design condition: Theorem 1, 3, 4, 5.
pub trait Condition {
    /// Which theorem.
    fn id(&self) -> crate::spec::Theorem;
    /// Assembles the SDP.
    fn build(&self, model: &TsModel) -> BuiltProblem;
    /// Reads the certificate and gains from a solution vector; `None` if they do not exist
    /// (e.g. the returned X is not positive definite).
    fn certificate(&self, built: &BuiltProblem, x: &[f64]) -> Option<Certificate>;
    /// Every matrix the theorem requires definite, rebuilt from the model and the certificate.
    fn required(&self, model: &TsModel, cert: &Certificate) -> Vec<RequiredLmi>;
    /// What a certificate of this condition claims, for the independent verifier.
    fn claimed(&self) -> Claimed;
    /// The pole region each local loop `A_i − B_i K_i` must lie in, if the theorem places poles.
    fn disk(&self) -> Option<Disk> {
        None
    }
    /// The relaxation, for theorems with double sums.
    fn relaxation(&self) -> Option<Relaxation> {
        None
    }
}

/// The claim of a certificate of `cond` on `model`: the vertex matrices, gains and
/// certificate the verifier will check, as plain numbers.
pub fn claim(model: &TsModel, cond: &dyn Condition, cert: &Certificate) -> Claim {
    Claim {
        a: model.rules.iter().map(|v| v.a.clone()).collect(),
        b: model.rules.iter().map(|v| v.b.clone()).collect(),
        gains: cert.gains.clone(),
        lyapunov: cert.lyapunov.clone(),
        condition: cond.claimed(),
    }
}

/// The condition for a theorem spec on its model (the model's sampling period, for
/// discrete designs, and its redundant premises, which a premise box leaves out).
pub fn condition(t: &TheoremSpec, model: &TsModel) -> Box<dyn Condition> {
    let period = model.time.period();
    match t {
        TheoremSpec::TanakaWang {
            relaxation,
            alpha,
            constraints,
        } => Box::new(tanaka_wang::TanakaWang {
            relaxation: *relaxation,
            alpha: *alpha,
            ellipsoid: ellipsoid::design_of(constraints, model),
        }),
        TheoremSpec::DRegion {
            center,
            radius,
            alpha,
            constraints,
        } => Box::new(d_region::DRegion {
            q: -center,
            rho: *radius,
            alpha: *alpha,
            ellipsoid: ellipsoid::design_of(constraints, model),
        }),
        TheoremSpec::KlugPdlf {
            decay,
            common_q,
            relaxation,
            constraints,
        } => {
            let lambda = match *decay {
                Decay::Lambda(l) => l,
                Decay::Alpha(a) => (-2.0 * a * period.expect("discrete design has a period")).exp(),
                Decay::Search => 1.0,
            };
            Box::new(klug_pdlf::KlugPdlf {
                lambda,
                common_q: *common_q,
                relaxation: *relaxation,
                ellipsoid: ellipsoid::design_of(constraints, model),
            })
        }
        TheoremSpec::FengMpc(m) => Box::new(feng_mpc::FengMpc::new(m)),
    }
}

pub(crate) fn fro(m: &Mat<f64>) -> f64 {
    m.norm_l2()
}

/// `[a b; b' c]` from blocks.
pub(crate) fn block2(a: &Mat<f64>, b: &Mat<f64>, c: &Mat<f64>) -> Mat<f64> {
    let (n1, n2) = (a.nrows(), c.nrows());
    let mut m = Mat::<f64>::zeros(n1 + n2, n1 + n2);
    m.as_mut().submatrix_mut(0, 0, n1, n1).copy_from(a);
    m.as_mut().submatrix_mut(n1, n1, n2, n2).copy_from(c);
    m.as_mut().submatrix_mut(0, n1, n1, n2).copy_from(b);
    m.as_mut().submatrix_mut(n1, 0, n2, n1).copy_from(b.transpose());
    m
}

/// A labelled condition `Σ coefficient · M_ij < 0`, terms as `(coefficient, i, j)`.
pub(crate) type DoubleSumCondition = (String, Vec<(f64, usize, usize)>);

/// The ordered list of (i, j) double-sum conditions for a relaxation (theory.md §4; Tuan
/// et al. 2001). Each entry says which "M" terms it sums: `(coefficient, i, j)` meaning
/// `coefficient · M_ij`. With a common B the off-diagonal conditions are implied and dropped.
pub(crate) fn double_sum_conditions(
    r: usize,
    relaxation: Relaxation,
    common_b: bool,
) -> (Vec<DoubleSumCondition>, usize) {
    let mut out: Vec<DoubleSumCondition> = (0..r).map(|i| (format!("rule {}", i + 1), vec![(1.0, i, i)])).collect();
    let pairs = match relaxation {
        Relaxation::TanakaWang => r * (r - 1) / 2,
        Relaxation::Tuan => r * r.saturating_sub(1),
    };
    if common_b {
        return (out, pairs);
    }
    match relaxation {
        Relaxation::TanakaWang => {
            for i in 0..r {
                for j in i + 1..r {
                    out.push((format!("pair ({}, {})", i + 1, j + 1), vec![(1.0, i, j), (1.0, j, i)]));
                }
            }
        }
        Relaxation::Tuan => {
            let c = 2.0 / (r as f64 - 1.0);
            for i in 0..r {
                for j in 0..r {
                    if i != j {
                        out.push((
                            format!("tuan ({}, {})", i + 1, j + 1),
                            vec![(c, i, i), (1.0, i, j), (1.0, j, i)],
                        ));
                    }
                }
            }
        }
    }
    (out, 0)
}

/// Dense symmetric block matrix from its lower blocks (verification side).
pub(crate) struct BlockRows {
    offsets: Vec<usize>,
    m: Mat<f64>,
}

impl BlockRows {
    pub(crate) fn new(sizes: &[usize]) -> Self {
        let mut offsets = vec![0];
        for s in sizes {
            offsets.push(offsets.last().unwrap() + s);
        }
        let n = *offsets.last().unwrap();
        BlockRows {
            offsets,
            m: Mat::zeros(n, n),
        }
    }
    /// Sets block (i, j), i ≥ j, and its mirror (j, i).
    pub(crate) fn set(&mut self, i: usize, j: usize, blk: &Mat<f64>) {
        let (r0, c0) = (self.offsets[i], self.offsets[j]);
        self.m
            .as_mut()
            .submatrix_mut(r0, c0, blk.nrows(), blk.ncols())
            .copy_from(blk);
        if i != j {
            self.m
                .as_mut()
                .submatrix_mut(c0, r0, blk.ncols(), blk.nrows())
                .copy_from(blk.transpose());
        }
    }
    pub(crate) fn finish(self) -> Mat<f64> {
        self.m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terms(r: usize, relaxation: Relaxation, common_b: bool) -> Vec<DoubleSumCondition> {
        double_sum_conditions(r, relaxation, common_b).0
    }

    #[test]
    fn double_sum_conditions_are_pinned_against_hand_written_lists() {
        let s = |x: &str| x.to_string();
        assert_eq!(
            terms(2, Relaxation::TanakaWang, false),
            [
                (s("rule 1"), vec![(1.0, 0, 0)]),
                (s("rule 2"), vec![(1.0, 1, 1)]),
                (s("pair (1, 2)"), vec![(1.0, 0, 1), (1.0, 1, 0)]),
            ]
        );
        assert_eq!(
            terms(3, Relaxation::TanakaWang, false),
            [
                (s("rule 1"), vec![(1.0, 0, 0)]),
                (s("rule 2"), vec![(1.0, 1, 1)]),
                (s("rule 3"), vec![(1.0, 2, 2)]),
                (s("pair (1, 2)"), vec![(1.0, 0, 1), (1.0, 1, 0)]),
                (s("pair (1, 3)"), vec![(1.0, 0, 2), (1.0, 2, 0)]),
                (s("pair (2, 3)"), vec![(1.0, 1, 2), (1.0, 2, 1)]),
            ]
        );
        // Tuan et al. 2001: 2/(r−1) M_ii + M_ij + M_ji for every ordered pair i ≠ j.
        assert_eq!(
            terms(2, Relaxation::Tuan, false),
            [
                (s("rule 1"), vec![(1.0, 0, 0)]),
                (s("rule 2"), vec![(1.0, 1, 1)]),
                (s("tuan (1, 2)"), vec![(2.0, 0, 0), (1.0, 0, 1), (1.0, 1, 0)]),
                (s("tuan (2, 1)"), vec![(2.0, 1, 1), (1.0, 1, 0), (1.0, 0, 1)]),
            ]
        );
        let t3 = terms(3, Relaxation::Tuan, false);
        assert_eq!(t3.len(), 3 + 6);
        assert_eq!(t3[3], (s("tuan (1, 2)"), vec![(1.0, 0, 0), (1.0, 0, 1), (1.0, 1, 0)]));
        assert_eq!(t3[8], (s("tuan (3, 2)"), vec![(1.0, 2, 2), (1.0, 2, 1), (1.0, 1, 2)]));
        // A common B: the off-diagonal conditions are implied and dropped (and counted).
        assert_eq!(double_sum_conditions(3, Relaxation::TanakaWang, true).1, 3);
        assert_eq!(double_sum_conditions(3, Relaxation::Tuan, true).1, 6);
        assert_eq!(terms(3, Relaxation::Tuan, true).len(), 3);
    }
}
