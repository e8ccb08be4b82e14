//! A small LMI builder: matrix variables, affine matrix expressions, `⪰ 0` constraints, and
//! a linear objective. Theorem code builds an [`LmiProblem`]; a [`SdpSolver`] (the Clarabel
//! adapter in [`clarabel`]) solves it. Nothing here names solver types.
pub mod auto;
pub mod clarabel;
pub mod dual;
pub mod export;
mod expr;
pub mod ipm;
pub mod svec;
#[cfg(test)]
pub(crate) mod test_problems;
pub mod tie;

pub use expr::AffineMat;

use faer::Mat;
use std::sync::Arc;

/// Handle to a matrix variable of an [`LmiProblem`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VarId(usize);

/// The shape of a matrix variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarShape {
    /// `n x n` symmetric: `n(n+1)/2` scalars (upper triangle by columns).
    Symmetric(usize),
    /// `r x c` unstructured: `r c` scalars (column-major).
    Full(usize, usize),
}

impl VarShape {
    /// Number of scalars.
    pub fn scalars(&self) -> usize {
        match *self {
            VarShape::Symmetric(n) => n * (n + 1) / 2,
            VarShape::Full(r, c) => r * c,
        }
    }
    /// `(rows, cols)`.
    pub fn dims(&self) -> (usize, usize) {
        match *self {
            VarShape::Symmetric(n) => (n, n),
            VarShape::Full(r, c) => (r, c),
        }
    }
}

#[derive(Debug, Clone)]
struct VarBlock {
    name: String,
    shape: VarShape,
    offset: usize,
}

/// `expr ⪰ 0` for a symmetric affine expression.
#[derive(Debug, Clone)]
pub struct LmiConstraint {
    /// The constraint's label.
    pub name: String,
    /// The affine matrix expression required `⪰ 0`.
    pub expr: AffineMat,
}

/// Variables, constraints `F_k(x) ⪰ 0`, objective `min c' x`.
///
/// Constraints can be *shared* ([`LmiProblem::share_constraints`]): they are kept behind an
/// `Arc`, so that a clone of the problem does not copy them and a solver may keep what it
/// derives from them for the next problem with the same `Arc` (the state-independent part of
/// the online MPC problem, theory.md §7, is built once and solved with new constraints every
/// sample).
#[derive(Debug, Clone, Default)]
pub struct LmiProblem {
    vars: Vec<VarBlock>,
    n_scalars: usize,
    shared: Arc<[LmiConstraint]>,
    constraints: Vec<LmiConstraint>,
    objective: Vec<(usize, f64)>,
}

impl LmiProblem {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }

    /// A symmetric `n × n` matrix variable.
    pub fn symmetric(&mut self, name: &str, n: usize) -> VarId {
        self.add_var(name, VarShape::Symmetric(n))
    }

    /// An unstructured `rows × cols` matrix variable.
    pub fn full(&mut self, name: &str, rows: usize, cols: usize) -> VarId {
        self.add_var(name, VarShape::Full(rows, cols))
    }

    /// A scalar variable (a 1 x 1 symmetric matrix).
    pub fn scalar(&mut self, name: &str) -> VarId {
        self.add_var(name, VarShape::Symmetric(1))
    }

    fn add_var(&mut self, name: &str, shape: VarShape) -> VarId {
        self.vars.push(VarBlock {
            name: name.to_string(),
            shape,
            offset: self.n_scalars,
        });
        self.n_scalars += shape.scalars();
        VarId(self.vars.len() - 1)
    }

    /// Number of scalar unknowns.
    pub fn n_scalars(&self) -> usize {
        self.n_scalars
    }

    /// The name a variable was declared with.
    pub fn var_name(&self, v: VarId) -> &str {
        &self.vars[v.0].name
    }

    /// The shape of a variable.
    pub fn shape(&self, v: VarId) -> VarShape {
        self.vars[v.0].shape
    }

    /// The variable as an affine expression (one unit coefficient per scalar).
    pub fn var(&self, v: VarId) -> AffineMat {
        let b = &self.vars[v.0];
        let (r, c) = b.shape.dims();
        let mut e = AffineMat::zeros(r, c);
        match b.shape {
            VarShape::Symmetric(n) => {
                let mut k = b.offset;
                for j in 0..n {
                    for i in 0..=j {
                        let coeff = Mat::from_fn(n, n, |p, q| {
                            if (p == i && q == j) || (p == j && q == i) {
                                1.0
                            } else {
                                0.0
                            }
                        });
                        e.add_term(k, coeff.as_ref());
                        k += 1;
                    }
                }
            }
            VarShape::Full(r, c) => {
                for j in 0..c {
                    for i in 0..r {
                        let coeff = Mat::from_fn(r, c, |p, q| if p == i && q == j { 1.0 } else { 0.0 });
                        e.add_term(b.offset + i + j * r, coeff.as_ref());
                    }
                }
            }
        }
        e
    }

    /// Requires `expr ⪰ 0`. The expression must be square and symmetric.
    pub fn require_psd(&mut self, name: impl Into<String>, expr: AffineMat) {
        let name = name.into();
        assert_eq!(expr.rows(), expr.cols(), "LMI '{name}' is not square");
        debug_assert!(
            expr.asymmetry() <= 1e-9 * (1.0 + expr.scale()),
            "LMI '{name}' is not symmetric"
        );
        self.constraints.push(LmiConstraint { name, expr });
    }

    /// Requires `expr ⪯ 0`.
    pub fn require_nsd(&mut self, name: impl Into<String>, expr: AffineMat) {
        self.require_psd(name, expr.scale_by(-1.0));
    }

    /// Adds `weight · trace-coefficient` of a scalar variable to the objective (`min`).
    pub fn minimize_scalar(&mut self, v: VarId, weight: f64) {
        assert_eq!(self.vars[v.0].shape, VarShape::Symmetric(1), "objective needs a scalar");
        self.objective.push((self.vars[v.0].offset, weight));
    }

    /// The constraints: the shared ones, then the others, each in the order they were added.
    pub fn constraints(&self) -> impl Iterator<Item = &LmiConstraint> + '_ {
        self.shared.iter().chain(&self.constraints)
    }

    /// The number of constraints.
    pub fn n_constraints(&self) -> usize {
        self.shared.len() + self.constraints.len()
    }

    /// The problem with constraint `index` (in [`LmiProblem::constraints`] order) left out;
    /// the variables, the objective and the order of the other constraints are unchanged.
    pub fn without_constraint(&self, index: usize) -> LmiProblem {
        let mut out = self.clone();
        if index < self.shared.len() {
            let mut shared = self.shared.to_vec();
            shared.remove(index);
            out.shared = shared.into();
        } else {
            out.constraints.remove(index - self.shared.len());
        }
        out
    }

    /// Moves every constraint added so far into the shared part (see [`LmiProblem`]).
    pub fn share_constraints(&mut self) {
        let mut all: Vec<LmiConstraint> = self.shared.to_vec();
        all.append(&mut self.constraints);
        self.shared = all.into();
    }

    /// The shared constraints (the first of [`LmiProblem::constraints`]).
    pub fn shared_constraints(&self) -> &Arc<[LmiConstraint]> {
        &self.shared
    }

    /// The constraints after the shared ones.
    pub fn own_constraints(&self) -> &[LmiConstraint] {
        &self.constraints
    }

    /// Dense objective vector `c`.
    pub fn objective(&self) -> Vec<f64> {
        let mut c = vec![0.0; self.n_scalars];
        for &(k, w) in &self.objective {
            c[k] += w;
        }
        c
    }

    /// What is minimized, in words: the scalars' names, weighted (`"t"`, `"tau"`,
    /// `"2 t + s"`); `None` for a feasibility problem.
    pub fn objective_label(&self) -> Option<String> {
        let terms: Vec<String> = self
            .objective
            .iter()
            .filter_map(|&(k, w)| {
                let name = &self.vars.iter().find(|v| v.offset == k)?.name;
                Some(if w == 1.0 { name.clone() } else { format!("{w} {name}") })
            })
            .collect();
        (!terms.is_empty()).then(|| terms.join(" + "))
    }

    /// Reads a variable's value from a solution vector.
    pub fn value(&self, v: VarId, x: &[f64]) -> Mat<f64> {
        let b = &self.vars[v.0];
        match b.shape {
            VarShape::Symmetric(n) => {
                let mut m = Mat::zeros(n, n);
                let mut k = b.offset;
                for j in 0..n {
                    for i in 0..=j {
                        m[(i, j)] = x[k];
                        m[(j, i)] = x[k];
                        k += 1;
                    }
                }
                m
            }
            VarShape::Full(r, c) => Mat::from_fn(r, c, |i, j| x[b.offset + i + j * r]),
        }
    }
}

/// Solver outcome, every status named (mapped explicitly by each adapter).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum SolverStatus {
    /// Converged to the solver's tolerances.
    Solved,
    /// Converged to reduced tolerances.
    AlmostSolved,
    /// A certificate that the LMIs have no solution.
    PrimalInfeasible,
    /// An infeasibility certificate to reduced tolerances.
    AlmostPrimalInfeasible,
    /// The objective is unbounded below.
    DualInfeasible,
    /// Unboundedness to reduced tolerances.
    AlmostDualInfeasible,
    /// Stopped at the iteration limit.
    MaxIterations,
    /// Stopped at the time limit.
    MaxTime,
    /// A numerical breakdown.
    NumericalError,
    /// Stopped making progress.
    InsufficientProgress,
    /// Stopped by a callback.
    CallbackTerminated,
    /// Not solved (no run).
    Unsolved,
}

impl SolverStatus {
    /// The solver claims a certificate that the LMIs have no solution.
    pub fn claims_infeasible(&self) -> bool {
        matches!(
            self,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
        )
    }
    /// The solver converged to an answer (solved, or to reduced accuracy): a candidate to
    /// verify, not a proof.
    pub fn is_converged(&self) -> bool {
        matches!(self, SolverStatus::Solved | SolverStatus::AlmostSolved)
    }
    /// The solver stopped without an answer or a claim (out of iterations or time, a
    /// numerical breakdown, no progress).
    pub fn is_unanswered(&self) -> bool {
        matches!(
            self,
            SolverStatus::MaxIterations
                | SolverStatus::MaxTime
                | SolverStatus::NumericalError
                | SolverStatus::InsufficientProgress
        )
    }
    /// The JSON string.
    pub fn as_str(&self) -> &'static str {
        match self {
            SolverStatus::Solved => "solved",
            SolverStatus::AlmostSolved => "almost-solved",
            SolverStatus::PrimalInfeasible => "primal-infeasible",
            SolverStatus::AlmostPrimalInfeasible => "almost-primal-infeasible",
            SolverStatus::DualInfeasible => "dual-infeasible",
            SolverStatus::AlmostDualInfeasible => "almost-dual-infeasible",
            SolverStatus::MaxIterations => "max-iterations",
            SolverStatus::MaxTime => "max-time",
            SolverStatus::NumericalError => "numerical-error",
            SolverStatus::InsufficientProgress => "insufficient-progress",
            SolverStatus::CallbackTerminated => "callback-terminated",
            SolverStatus::Unsolved => "unsolved",
        }
    }
}

/// What a solver returned: the raw primal vector is only a candidate until verified.
#[derive(Debug, Clone)]
pub struct SdpSolution {
    /// The solver's status.
    pub status: SolverStatus,
    /// The primal vector: a candidate until verified.
    pub x: Vec<f64>,
    /// The objective value.
    pub objective: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time (s).
    pub solve_time_s: f64,
    /// A dual point the solver proposes (one matrix per constraint, in
    /// [`LmiProblem::constraints`] order), to be checked by [`dual::lower_bound`]; `None`
    /// when the solver was not asked for one or found none.
    pub dual: Option<Vec<Mat<f64>>>,
}

/// How a solver factors its Newton (KKT) systems, recorded in the results file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Factorization {
    /// faer's sparse LDL' of the full KKT matrix (Clarabel).
    Faer,
    /// Clarabel's built-in QDLDL.
    Qdldl,
    /// Dense Cholesky of the Schur complement in the LMI scalars (tsfc-ipm).
    DenseSchur,
}

/// A semidefinite-programming backend. It describes itself: what the results file records
/// comes from the solver that ran, never from the caller. `Sync`: one solver answers the
/// designs of a spec, the points of a sweep or map and the runs of a scenario in parallel.
pub trait SdpSolver: Sync {
    /// The solver's name, as the results file records it.
    fn name(&self) -> &str;
    /// How it factors its Newton systems.
    fn factorization(&self) -> Factorization;
    /// Solves the problem; an infeasible or failed solve is a status, not an error.
    fn solve(&self, problem: &LmiProblem) -> crate::Result<SdpSolution>;
    /// The solver to re-solve with when this one's answer is not usable (did not converge,
    /// claims infeasibility, or did not verify); see [`auto::solve_or_fall_back`].
    fn fallback(&self) -> Option<&dyn SdpSolver> {
        None
    }
}
