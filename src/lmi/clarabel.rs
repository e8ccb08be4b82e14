//! The Clarabel adapter: the only module that names solver types.
//!
//! Constraint form `s = b − A x ∈ K`: an LMI `F0 + Σ x_k F_k ⪰ 0` gives `b = svec(F0)` and
//! column k of A equal to `−svec(F_k)`, one PSD-triangle cone per LMI.
use super::svec::{svec, svec_len};
use super::{Factorization, LmiProblem, SdpSolution, SdpSolver, SolverStatus};
use crate::error::{Result, TsfcError};
use clarabel::algebra::CscMatrix;
use clarabel::io::ConfigurablePrintTarget;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};

/// Which sparse factorization Clarabel uses for its KKT systems.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KktMethod {
    /// faer's sparse LDL' (faster on tsfc's SDPs, see benches/).
    Faer,
    /// Clarabel's built-in QDLDL.
    Qdldl,
}

/// The Clarabel adapter, with its settings.
#[derive(Debug, Clone)]
pub struct ClarabelSolver {
    /// KKT factorization.
    pub kkt: KktMethod,
    /// Iteration limit.
    pub max_iter: u32,
    /// Print Clarabel's iteration log (to stderr).
    pub verbose: bool,
    /// Threads for the faer KKT factorization. 1 by default: on tsfc's small SDPs rayon
    /// overhead doubles the solve time (4-vertex Tanaka–Wang: 23.6 ms with 2 threads, 11.2 ms
    /// with 1), and sweeps parallelize across grid points instead.
    pub threads: u32,
}

impl Default for ClarabelSolver {
    fn default() -> Self {
        ClarabelSolver {
            kkt: KktMethod::Faer,
            max_iter: 200,
            verbose: false,
            threads: 1,
        }
    }
}

fn map_status(s: clarabel::solver::SolverStatus) -> SolverStatus {
    use clarabel::solver::SolverStatus as C;
    match s {
        C::Solved => SolverStatus::Solved,
        C::AlmostSolved => SolverStatus::AlmostSolved,
        C::PrimalInfeasible => SolverStatus::PrimalInfeasible,
        C::AlmostPrimalInfeasible => SolverStatus::AlmostPrimalInfeasible,
        C::DualInfeasible => SolverStatus::DualInfeasible,
        C::AlmostDualInfeasible => SolverStatus::AlmostDualInfeasible,
        C::MaxIterations => SolverStatus::MaxIterations,
        C::MaxTime => SolverStatus::MaxTime,
        C::NumericalError => SolverStatus::NumericalError,
        C::InsufficientProgress => SolverStatus::InsufficientProgress,
        C::CallbackTerminated => SolverStatus::CallbackTerminated,
        C::Unsolved => SolverStatus::Unsolved,
    }
}

/// Problem data in Clarabel's form.
pub struct ConicData {
    /// Constraint matrix.
    pub a: CscMatrix<f64>,
    /// Constraint offset.
    pub b: Vec<f64>,
    /// One PSD-triangle cone per LMI.
    pub cones: Vec<SupportedConeT<f64>>,
    /// Linear objective.
    pub q: Vec<f64>,
}

/// The problem in Clarabel's form.
pub fn assemble(problem: &LmiProblem) -> ConicData {
    let n = problem.n_scalars();
    let (mut ri, mut ci, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    let mut cones = Vec::new();
    let mut row0 = 0;
    for c in problem.constraints() {
        let k = c.expr.rows();
        b.extend(svec(c.expr.constant_part().as_ref()));
        for (var, coeff) in c.expr.terms() {
            for (r, v) in svec(coeff).into_iter().enumerate() {
                if v != 0.0 {
                    ri.push(row0 + r);
                    ci.push(var);
                    vals.push(-v);
                }
            }
        }
        cones.push(SupportedConeT::PSDTriangleConeT(k));
        row0 += svec_len(k);
    }
    ConicData {
        a: CscMatrix::new_from_triplets(row0, n, ri, ci, vals),
        b,
        cones,
        q: problem.objective(),
    }
}

impl SdpSolver for ClarabelSolver {
    fn name(&self) -> &str {
        "clarabel"
    }
    fn factorization(&self) -> Factorization {
        match self.kkt {
            KktMethod::Faer => Factorization::Faer,
            KktMethod::Qdldl => Factorization::Qdldl,
        }
    }

    fn solve(&self, problem: &LmiProblem) -> Result<SdpSolution> {
        let data = assemble(problem);
        let n = problem.n_scalars();
        let p = CscMatrix::<f64>::zeros((n, n));
        let mut settings = DefaultSettings::<f64> {
            verbose: self.verbose,
            max_iter: self.max_iter,
            max_threads: self.threads,
            ..Default::default()
        };
        settings.direct_solve_method = match self.kkt {
            KktMethod::Faer => "faer".into(),
            KktMethod::Qdldl => "qdldl".into(),
        };
        let mut solver = DefaultSolver::new(&p, &data.q, &data.a, &data.b, &data.cones, settings)
            .map_err(|e| TsfcError::Internal(format!("Clarabel rejected the problem: {e}")))?;
        // The iteration log is a diagnostic: stderr, so stdout stays parseable (`--json`).
        solver.print_to_stream(Box::new(std::io::stderr()));
        solver.solve();
        let s = &solver.solution;
        Ok(SdpSolution {
            status: map_status(s.status),
            x: s.x.clone(),
            objective: s.obj_val,
            iterations: s.iterations,
            solve_time_s: s.solve_time,
            dual: dual_matrices(problem, &s.z),
        })
    }
}

/// Clarabel's `z`, one matrix per LMI: the dual point of a solved problem, and the Farkas
/// certificate of an infeasible one (`A'z = 0`, `b'z < 0`, `z` in the cone), for
/// [`super::dual`] to check. Why it needs no sign change: `b'z = Σ ⟨F_0, Z⟩` and
/// `(A'z)_k = −Σ ⟨F_k, Z⟩` with `b` and `A` as [`assemble`] builds them.
/// `None` when `z` does not have the problem's length.
fn dual_matrices(problem: &LmiProblem, z: &[f64]) -> Option<Vec<faer::Mat<f64>>> {
    let mut row0 = 0;
    problem
        .constraints()
        .map(|c| {
            let k = c.expr.rows();
            let m = super::svec::smat(z.get(row0..row0 + svec_len(k))?, k);
            row0 += svec_len(k);
            Some(m)
        })
        .collect::<Option<Vec<_>>>()
        .filter(|_| row0 == z.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::test_problems::{lyapunov, stable_chain, tiny};

    #[test]
    fn solves_a_tiny_sdp_through_the_shim() {
        let p = tiny();
        for kkt in [KktMethod::Faer, KktMethod::Qdldl] {
            let sol = ClarabelSolver {
                kkt,
                ..Default::default()
            }
            .solve(&p)
            .unwrap();
            assert_eq!(sol.status, SolverStatus::Solved);
            assert!((sol.x[0] - 1.0).abs() < 1e-6, "t = {}", sol.x[0]);
            // its z is a dual point: the certified bound meets the objective
            let bound = crate::lmi::dual::lower_bound(&p, sol.dual.as_ref().unwrap()).unwrap();
            let lb = bound.within(sol.x.iter().map(|v| v * v).sum::<f64>().sqrt());
            assert!(lb <= sol.objective && sol.objective - lb < 1e-6, "{bound:?}");
        }
    }

    /// A 5x5 block exercises the Cholesky path that needs the preserved triangle; the
    /// mirrored (unstable) system must come back infeasible.
    #[test]
    fn five_by_five_lyapunov_and_infeasibility() {
        let a = stable_chain(5, 1.0);
        let (p, x) = lyapunov(&a, false);
        let sol = ClarabelSolver::default().solve(&p).unwrap();
        assert_eq!(sol.status, SolverStatus::Solved);
        let xv = p.value(x, &sol.x);
        let f = &a * &xv + &xv * a.transpose();
        let worst = crate::linalg::sym_eigenvalues(f.as_ref()).unwrap()[4];
        assert!(worst < -0.99, "solution does not satisfy the LMI: {worst}");
        let (q, _) = lyapunov(&(&a * faer::Scale(-1.0)), false);
        let sol = ClarabelSolver::default().solve(&q).unwrap();
        assert!(sol.status.claims_infeasible(), "{:?}", sol.status);
        // its z is a Farkas certificate: no Lyapunov matrix of any practical size
        let farkas = crate::lmi::dual::infeasibility(&q, sol.dual.as_ref().unwrap()).unwrap();
        assert!(farkas.radius() > 1e6, "{farkas:?}");
    }
}
