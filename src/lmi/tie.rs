//! An SDP with some variables set equal to others, and identical constraints kept once; its
//! answers carried back to the SDP as built. Why: a model whose rules come in identical
//! pairs (a redundant premise) gives design SDPs that are invariant under swapping the
//! pairs' variables, so tying them loses nothing and halves the problem (theory.md §1,
//! "Duplicate rules"). Nothing here knows about rules: the caller names the ties.
//!
//! Soundness does not rest on that argument. A tied solution, copied out, satisfies every
//! constraint of the SDP as built exactly as it satisfies the tied ones; a tied dual point,
//! each matrix split evenly over the copies of its constraint, is a dual point of the SDP as
//! built with the same `Σ ⟨F_0, Z⟩`. Checks of either (verification, optimality bounds,
//! Farkas certificates) then run on the SDP as built, as they would without ties.
use super::{AffineMat, LmiConstraint, LmiProblem, SdpSolution, VarBlock, VarId};
use faer::Mat;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};

/// A tied problem and the maps back to the problem it was made from.
#[derive(Debug, Clone)]
pub struct Tied {
    /// The smaller SDP to solve.
    pub problem: LmiProblem,
    /// Tied scalar of every scalar of the original.
    scalar_of: Vec<usize>,
    /// Tied constraint of every constraint of the original (in `constraints()` order).
    constraint_of: Vec<usize>,
    /// How many original constraints each tied constraint stands for.
    copies: Vec<usize>,
}

impl LmiProblem {
    /// The problem with every `(copy, original)` variable pair set equal (same shape
    /// required) and constraints that became identical kept once; `None` when no pair ties
    /// anything. Shared constraints become the tied problem's own.
    pub fn tied(&self, ties: &[(VarId, VarId)]) -> Option<Tied> {
        let (vars, n_scalars, scalar_of) = self.tied_scalars(ties)?;
        let mut constraints: Vec<LmiConstraint> = Vec::new();
        let mut copies = Vec::new();
        let mut seen: HashMap<u64, Vec<usize>> = HashMap::new();
        let constraint_of = self
            .constraints()
            .map(|c| {
                let expr = c.expr.remapped(&scalar_of);
                let key = fingerprint(&expr);
                let same = seen
                    .get(&key)
                    .and_then(|ks| ks.iter().copied().find(|&k| constraints[k].expr.same_as(&expr)));
                if let Some(k) = same {
                    copies[k] += 1;
                    return k;
                }
                seen.entry(key).or_default().push(constraints.len());
                copies.push(1);
                constraints.push(LmiConstraint {
                    name: c.name.clone(),
                    expr,
                });
                constraints.len() - 1
            })
            .collect();
        let objective = self.objective.iter().map(|&(k, w)| (scalar_of[k], w)).collect();
        let problem = LmiProblem {
            vars,
            n_scalars,
            shared: Default::default(),
            constraints,
            objective,
        };
        Some(Tied {
            problem,
            scalar_of,
            constraint_of,
            copies,
        })
    }

    /// The tied problem's variables (the copies left out) and the tied scalar of every
    /// scalar; `None` when no pair ties anything.
    fn tied_scalars(&self, ties: &[(VarId, VarId)]) -> Option<(Vec<VarBlock>, usize, Vec<usize>)> {
        let mut original_of: Vec<usize> = (0..self.vars.len()).collect();
        for &(copy, orig) in ties {
            assert_eq!(self.shape(copy), self.shape(orig), "tied variables differ in shape");
            if copy != orig {
                original_of[copy.0] = orig.0;
            }
        }
        // Follow chains (a copy of a copy) to a variable that is its own original.
        let root = |mut v: usize| {
            while original_of[v] != v {
                v = original_of[v];
            }
            v
        };
        let roots: Vec<usize> = (0..self.vars.len()).map(root).collect();
        if roots.iter().enumerate().all(|(v, &r)| v == r) {
            return None;
        }
        let mut vars = Vec::new();
        let mut offset_of = vec![usize::MAX; self.vars.len()];
        let mut n_scalars = 0;
        for (v, b) in self.vars.iter().enumerate().filter(|&(v, _)| roots[v] == v) {
            offset_of[v] = n_scalars;
            vars.push(VarBlock {
                name: b.name.clone(),
                shape: b.shape,
                offset: n_scalars,
            });
            n_scalars += b.shape.scalars();
        }
        let mut scalar_of = vec![0; self.n_scalars];
        for (v, b) in self.vars.iter().enumerate() {
            for s in 0..b.shape.scalars() {
                scalar_of[b.offset + s] = offset_of[roots[v]] + s;
            }
        }
        Some((vars, n_scalars, scalar_of))
    }
}

impl Tied {
    /// Constraints of the tied problem.
    pub fn n_constraints(&self) -> usize {
        self.copies.len()
    }

    /// A solution of the tied problem as one of the original: every scalar takes its tied
    /// scalar's value, every constraint's dual matrix is its tied constraint's divided by the
    /// number of copies (so `Σ ⟨F_0, Z⟩` and `A* Z` summed over each tie are unchanged).
    pub fn expand(&self, mut sol: SdpSolution) -> SdpSolution {
        if sol.x.len() == self.problem.n_scalars() {
            sol.x = self.scalar_of.iter().map(|&k| sol.x[k]).collect();
        } else {
            sol.x.clear();
        }
        sol.dual = sol.dual.filter(|z| z.len() == self.copies.len()).map(|z| {
            self.constraint_of
                .iter()
                .map(|&k| &z[k] * faer::Scale(1.0 / self.copies[k] as f64))
                .collect::<Vec<Mat<f64>>>()
        });
        sol
    }
}

/// A hash of an expression's exact data (`-0.0` as `0.0`), for finding identical ones.
fn fingerprint(e: &AffineMat) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (e.rows(), e.cols()).hash(&mut h);
    let c = e.constant_part();
    for j in 0..c.ncols() {
        for i in 0..c.nrows() {
            (c[(i, j)] + 0.0).to_bits().hash(&mut h);
        }
    }
    for (k, m) in e.terms() {
        k.hash(&mut h);
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                (m[(i, j)] + 0.0).to_bits().hash(&mut h);
            }
        }
    }
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::SolverStatus;

    /// `X − I ⪰ 0`, `M1 ⪰ X`, `M2 ⪰ X`, `t − M1 ⪰ 0`, `t − M2 ⪰ 0`, min t: symmetric in
    /// (M1, M2), optimum t = 1 at X = M1 = M2 = I.
    fn symmetric_pair() -> (LmiProblem, VarId, VarId, VarId) {
        let mut p = LmiProblem::new();
        let x = p.symmetric("X", 2);
        let m1 = p.symmetric("M1", 2);
        let m2 = p.symmetric("M2", 2);
        let t = p.scalar("t");
        let eye = Mat::<f64>::identity(2, 2);
        p.require_psd("X - I", p.var(x).plus_const(&(&eye * faer::Scale(-1.0))));
        for (k, m) in [m1, m2].into_iter().enumerate() {
            p.require_psd(format!("M{} - X", k + 1), p.var(m).minus(&p.var(x)));
            p.require_psd(format!("t - M{}", k + 1), p.var(t).times_identity(2).minus(&p.var(m)));
        }
        p.minimize_scalar(t, 1.0);
        (p, m1, m2, t)
    }

    #[test]
    fn ties_drop_the_copies_scalars_and_the_constraints_that_became_identical() {
        let (p, m1, m2, _) = symmetric_pair();
        assert!(p.tied(&[]).is_none());
        assert!(p.tied(&[(m1, m1)]).is_none());
        let tied = p.tied(&[(m2, m1)]).unwrap();
        assert_eq!((p.n_scalars(), tied.problem.n_scalars()), (10, 7));
        assert_eq!((p.n_constraints(), tied.n_constraints()), (5, 3));
        assert_eq!(tied.copies, [1, 2, 2]);
        assert_eq!(tied.problem.objective_label().as_deref(), Some("t"));
    }

    #[test]
    fn an_expanded_solution_satisfies_the_original_and_keeps_the_dual_sums() {
        let (p, m1, m2, _) = symmetric_pair();
        let tied = p.tied(&[(m2, m1)]).unwrap();
        // A tied point: X = 2I, M1 = 3I, t = 4 (tied scalars: X 0..3, M1 3..6, t 6).
        let x = vec![2.0, 0.0, 2.0, 3.0, 0.0, 3.0, 4.0];
        let z: Vec<Mat<f64>> = (0..3)
            .map(|k| Mat::<f64>::identity(2, 2) * faer::Scale(k as f64 + 1.0))
            .collect();
        let sol = SdpSolution {
            status: SolverStatus::Solved,
            x: x.clone(),
            objective: 4.0,
            iterations: 1,
            solve_time_s: 0.0,
            dual: Some(z.clone()),
        };
        let full = tied.expand(sol);
        assert_eq!(full.x.len(), p.n_scalars());
        for (c, t) in p.constraints().zip(tied.constraint_of.iter()) {
            let f = c.expr.eval(&full.x);
            let g = tied.problem.constraints().nth(*t).unwrap().expr.eval(&x);
            assert_eq!(f, g, "{}", c.name);
        }
        let zf = full.dual.unwrap();
        // Σ ⟨F_0, Z⟩ is the same on both problems (only X − I has a constant).
        let f0 = |prob: &LmiProblem, z: &[Mat<f64>]| -> f64 {
            prob.constraints()
                .zip(z)
                .map(|(c, z)| {
                    let c0 = c.expr.constant_part();
                    (0..2)
                        .flat_map(|i| (0..2).map(move |j| (i, j)))
                        .map(|(i, j)| c0[(i, j)] * z[(i, j)])
                        .sum::<f64>()
                })
                .sum()
        };
        assert_eq!(f0(&p, &zf), f0(&tied.problem, &z));
        // Constraints in order: X − I, M1 − X, t − M1, M2 − X, t − M2.
        assert_eq!((&zf[1], &zf[2]), (&zf[3], &zf[4]));
        assert_eq!(zf[1], &z[1] * faer::Scale(0.5));
        assert_eq!(zf[0], z[0]);
    }

    fn scalar_block(v: f64) -> Mat<f64> {
        Mat::from_fn(1, 1, |_, _| v)
    }

    /// Two scalars `m1`, `m2` and the requirement `m1 ≥ 1`.
    fn m1_at_least_one() -> (LmiProblem, VarId, VarId) {
        let mut p = LmiProblem::new();
        let (m1, m2) = (p.scalar("m1"), p.scalar("m2"));
        p.require_psd("m1 - 1", p.var(m1).plus_const(&scalar_block(-1.0)));
        (p, m1, m2)
    }

    fn farkas(
        p: &LmiProblem,
        tied: &Tied,
        z: Vec<Mat<f64>>,
    ) -> (crate::lmi::dual::Infeasibility, crate::lmi::dual::Infeasibility) {
        let sol = SdpSolution {
            status: SolverStatus::PrimalInfeasible,
            x: Vec::new(),
            objective: f64::NAN,
            iterations: 1,
            solve_time_s: 0.0,
            dual: Some(z.clone()),
        };
        let full = tied.expand(sol).dual.unwrap();
        (
            crate::lmi::dual::infeasibility(&tied.problem, &z).unwrap(),
            crate::lmi::dual::infeasibility(p, &full).unwrap(),
        )
    }

    /// `m1 ≥ 1`, `m2 ≥ 1`, `m1 + m2 ≤ 1` (infeasible, symmetric in m1, m2): the tied
    /// problem's exact Farkas certificate stays exact on the original.
    #[test]
    fn a_farkas_certificate_of_a_symmetric_tie_proves_the_original_infeasible() {
        let (mut p, m1, m2) = m1_at_least_one();
        p.require_psd("m2 - 1", p.var(m2).plus_const(&scalar_block(-1.0)));
        p.require_psd(
            "1 - m1 - m2",
            p.var(m1).plus(&p.var(m2)).scale_by(-1.0).plus_const(&scalar_block(1.0)),
        );
        let tied = p.tied(&[(m2, m1)]).unwrap();
        assert_eq!(tied.n_constraints(), 2);
        // Tied: m ≥ 1 and 1 − 2m ≥ 0; Z = (2, 1): ⟨F0, Z⟩ = −2 + 1 = −1, A* Z = 2 − 2 = 0.
        let (on_tied, on_full) = farkas(&p, &tied, vec![scalar_block(2.0), scalar_block(1.0)]);
        assert_eq!((on_tied.value, on_tied.residual), (-1.0, 0.0));
        assert_eq!((on_full.value, on_full.residual), (-1.0, 0.0));
        assert!(on_full.proves());
    }

    /// `m1 ≥ 1`, `m2 ≤ −1`: feasible, but not with m1 = m2. The tied problem's exact
    /// certificate, carried back, has a residual: it excludes only points shorter than the
    /// original's solution (1, −1), never the solution itself.
    #[test]
    fn a_tie_that_loses_solutions_cannot_prove_the_original_infeasible() {
        let (mut p, m1, m2) = m1_at_least_one();
        p.require_psd("-1 - m2", p.var(m2).scale_by(-1.0).plus_const(&scalar_block(-1.0)));
        let tied = p.tied(&[(m2, m1)]).unwrap();
        let (on_tied, on_full) = farkas(&p, &tied, vec![scalar_block(1.0), scalar_block(1.0)]);
        assert!(on_tied.proves() && on_tied.residual == 0.0);
        assert!(!on_full.proves());
        assert!(on_full.radius() <= 2f64.sqrt() * (1.0 + 1e-12), "{}", on_full.radius());
    }

    #[test]
    fn a_solution_of_another_size_is_no_solution() {
        let (p, m1, m2, _) = symmetric_pair();
        let tied = p.tied(&[(m2, m1)]).unwrap();
        let sol = SdpSolution {
            status: SolverStatus::NumericalError,
            x: vec![1.0; 3],
            objective: f64::NAN,
            iterations: 0,
            solve_time_s: 0.0,
            dual: Some(vec![Mat::<f64>::identity(1, 1)]),
        };
        let full = tied.expand(sol);
        assert!(full.x.is_empty() && full.dual.is_none());
    }
}
