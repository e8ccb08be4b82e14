//! Helpers shared by the integration tests.
use tsfc::lmi::clarabel::ClarabelSolver;
use tsfc::lmi::{Factorization, LmiProblem, SdpSolution, SdpSolver, SolverStatus};

/// A fast path that claims every problem infeasible, with Clarabel behind it: the decay
/// search's probes take such claims, so the bracket's failing end must be confirmed.
pub struct ClaimsInfeasible(pub ClarabelSolver);

impl SdpSolver for ClaimsInfeasible {
    fn name(&self) -> &str {
        "claims-infeasible"
    }
    fn factorization(&self) -> Factorization {
        Factorization::DenseSchur
    }
    fn solve(&self, _: &LmiProblem) -> tsfc::Result<SdpSolution> {
        Ok(SdpSolution {
            status: SolverStatus::PrimalInfeasible,
            x: Vec::new(),
            objective: f64::NAN,
            iterations: 1,
            solve_time_s: 0.0,
            dual: None,
        })
    }
    fn fallback(&self) -> Option<&dyn SdpSolver> {
        Some(&self.0)
    }
}
