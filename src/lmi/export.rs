//! The SDPs a synthesis solved, as data another solver can read (`tsfc synth --export-sdp`):
//! the peer benchmark (`benches/peer/`) rebuilds exactly these problems in cvxpy, so both
//! solvers see the same variables, normalization, objective and margins.
use super::{LmiProblem, SdpSolution, SdpSolver};
use crate::lmi::Factorization;
use serde::Serialize;
use std::sync::{Arc, Mutex};

/// `min c'x` subject to `F0_k + Σ_j x_j F_jk ⪰ 0` for every constraint `k`.
#[derive(Debug, Clone, Serialize)]
pub struct SdpExport {
    /// Scalar variables.
    pub variables: usize,
    /// The objective `c` as `[index, weight]` pairs.
    pub objective: Vec<(usize, f64)>,
    /// The LMIs.
    pub constraints: Vec<LmiExport>,
    /// What tsfc's solver did with it.
    pub tsfc: SolveRecord,
}

/// A symmetric matrix as its upper-triangle nonzeros `[row, col, value]` (`row <= col`).
pub type Triplets = Vec<(usize, usize, f64)>;

/// One LMI, its matrices as upper-triangle triplets `[row, col, value]` (the matrices are
/// symmetric; `row <= col`).
#[derive(Debug, Clone, Serialize)]
pub struct LmiExport {
    /// The constraint's label.
    pub name: String,
    /// Its size.
    pub size: usize,
    /// `F0`.
    pub constant: Triplets,
    /// `(j, F_j)` for every variable it involves.
    pub terms: Vec<(usize, Triplets)>,
}

/// tsfc's solve of one exported problem.
#[derive(Debug, Clone, Serialize)]
pub struct SolveRecord {
    /// The solver.
    pub solver: String,
    /// Its KKT factorization.
    pub kkt: Factorization,
    /// Its status.
    pub status: String,
    /// Objective at the returned point.
    pub objective: f64,
    /// Iterations.
    pub iterations: u32,
    /// The solver's own time (s).
    pub solve_time_s: f64,
}

fn triplets(m: faer::MatRef<'_, f64>) -> Triplets {
    let mut v = Vec::new();
    for j in 0..m.ncols() {
        for i in 0..=j.min(m.nrows().saturating_sub(1)) {
            let x = m[(i, j)];
            if x != 0.0 {
                v.push((i, j, x));
            }
        }
    }
    v
}

impl SdpExport {
    /// The problem and tsfc's solve of it.
    pub fn new(problem: &LmiProblem, solution: &SdpSolution, solver: &dyn SdpSolver) -> Self {
        SdpExport {
            variables: problem.n_scalars(),
            objective: problem.objective.clone(),
            constraints: problem
                .constraints()
                .map(|c| LmiExport {
                    name: c.name.clone(),
                    size: c.expr.rows(),
                    constant: triplets(c.expr.constant_part().as_ref()),
                    terms: c.expr.terms().map(|(j, m)| (j, triplets(m))).collect(),
                })
                .collect(),
            tsfc: SolveRecord {
                solver: solver.name().to_string(),
                kkt: solver.factorization(),
                status: solution.status.as_str().to_string(),
                objective: solution.objective,
                iterations: solution.iterations,
                solve_time_s: solution.solve_time_s,
            },
        }
    }
}

/// A solver that solves with `inner` and keeps every problem it was given, in order. Its
/// fallback is `inner`'s, recorded into the same list, so a recorded synthesis takes the same
/// path as an unrecorded one.
pub struct Recording<'a> {
    inner: &'a dyn SdpSolver,
    solved: Arc<Mutex<Vec<SdpExport>>>,
    fallback: Option<Box<Recording<'a>>>,
}

impl<'a> Recording<'a> {
    /// Records the solves of `inner` (and of its fallback).
    pub fn new(inner: &'a dyn SdpSolver) -> Self {
        Self::into_list(inner, Arc::default())
    }

    fn into_list(inner: &'a dyn SdpSolver, solved: Arc<Mutex<Vec<SdpExport>>>) -> Self {
        Recording {
            inner,
            fallback: inner.fallback().map(|f| Box::new(Self::into_list(f, solved.clone()))),
            solved,
        }
    }

    /// The problems solved since the last call, in order.
    pub fn take(&self) -> Vec<SdpExport> {
        std::mem::take(&mut *self.solved.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

impl SdpSolver for Recording<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn factorization(&self) -> Factorization {
        self.inner.factorization()
    }
    fn solve(&self, problem: &LmiProblem) -> crate::Result<SdpSolution> {
        let solution = self.inner.solve(problem)?;
        let record = SdpExport::new(problem, &solution, self.inner);
        self.solved.lock().unwrap_or_else(|e| e.into_inner()).push(record);
        Ok(solution)
    }
    fn fallback(&self) -> Option<&dyn SdpSolver> {
        self.fallback.as_deref().map(|r| r as &dyn SdpSolver)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::clarabel::ClarabelSolver;

    #[test]
    fn the_export_evaluates_to_the_problem_at_the_solution() {
        let p = crate::lmi::test_problems::tiny();
        let solver = ClarabelSolver::default();
        let rec = Recording::new(&solver);
        let sol = rec.solve(&p).unwrap();
        let exported = rec.take();
        assert_eq!(exported.len(), 1);
        assert!(rec.take().is_empty());
        let e = &exported[0];
        assert_eq!(e.variables, p.n_scalars());
        for (c, lmi) in p.constraints().zip(&e.constraints) {
            let want = c.expr.eval(&sol.x);
            let mut got = faer::Mat::<f64>::zeros(lmi.size, lmi.size);
            for &(i, j, v) in &lmi.constant {
                got[(i, j)] += v;
            }
            for (k, m) in &lmi.terms {
                for &(i, j, v) in m {
                    got[(i, j)] += sol.x[*k] * v;
                }
            }
            for j in 0..lmi.size {
                for i in 0..=j {
                    assert!((got[(i, j)] - want[(i, j)]).abs() <= 1e-12 * (1.0 + want[(i, j)].abs()));
                }
            }
        }
        assert_eq!(e.tsfc.status, sol.status.as_str());
    }

    /// A recorded solver keeps its fallback, and the fallback's solves are recorded too.
    #[test]
    fn the_fallback_is_kept_and_recorded() {
        let starved = crate::lmi::auto::AutoSolver {
            fast: crate::lmi::ipm::InteriorPointSolver {
                max_iter: 1,
                ..Default::default()
            },
            ..Default::default()
        };
        let rec = Recording::new(&starved);
        let solved = crate::lmi::auto::solve_or_fall_back(&rec, &crate::lmi::test_problems::tiny()).unwrap();
        assert_eq!(solved.by.name(), "clarabel");
        let solvers: Vec<String> = rec.take().into_iter().map(|e| e.tsfc.solver).collect();
        assert_eq!(solvers, ["tsfc-ipm", "clarabel"]);
    }
}
