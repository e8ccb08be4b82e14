//! The default offline solver: tsfc's dense interior-point method first, Clarabel when it
//! does not deliver. The dense method solves tsfc's design SDPs 5–20× faster (benchmarks.md,
//! issue 16) because it eliminates the PSD cones before factoring; Clarabel stays the
//! reference: it re-solves any answer of the fast path that stopped early or did not verify,
//! and every infeasibility claim whose Farkas certificate does not check (theory.md §13).
//! The results file records the solver that ran.
use super::clarabel::ClarabelSolver;
use super::dual::certified_infeasible;
use super::ipm::InteriorPointSolver;
use super::{Factorization, LmiProblem, SdpSolution, SdpSolver};

/// tsfc-ipm, falling back to Clarabel ([`solve_or_fall_back`]).
#[derive(Debug, Clone)]
pub struct AutoSolver {
    /// The fast path.
    pub fast: InteriorPointSolver,
    /// The reference solver it falls back to.
    pub reference: ClarabelSolver,
}

/// The fast path proposes a dual point on every converged solve, so that a design reports
/// how close its objective is to the optimum (theory.md §13). Why by default: `synth` of the
/// 24 designs of `specs/quad.toml` took 1.21 s with it against 1.16 s without (medians of 5
/// alternating runs, 2-core AMD EPYC), within the runs' spread of 1.0–1.45 s.
impl Default for AutoSolver {
    fn default() -> Self {
        AutoSolver {
            fast: InteriorPointSolver {
                propose_dual: true,
                ..Default::default()
            },
            reference: ClarabelSolver::default(),
        }
    }
}

impl AutoSolver {
    /// The default solver without the dual proposal: for sweeps, maps and simulations, which
    /// report verdicts and gains, not how close an objective is to the optimum. Why: the
    /// proposal's extra factorization made the 100-point `attitude_pdlf` sweep (2 threads)
    /// about 10 % slower (medians of 10 alternating runs: 2.02 s without, 2.26 s with).
    pub fn for_verdicts() -> Self {
        let mut solver = Self::default();
        solver.fast.propose_dual = false;
        solver
    }
}

impl SdpSolver for AutoSolver {
    fn name(&self) -> &str {
        self.fast.name()
    }
    fn factorization(&self) -> Factorization {
        self.fast.factorization()
    }
    fn solve(&self, problem: &LmiProblem) -> crate::Result<SdpSolution> {
        self.fast.solve(problem)
    }
    fn fallback(&self) -> Option<&dyn SdpSolver> {
        Some(&self.reference)
    }
}

/// One solve, and the solver that produced it.
pub struct Solved<'a> {
    /// The answer.
    pub solution: SdpSolution,
    /// Who answered (the solver, or its fallback).
    pub by: &'a dyn SdpSolver,
    /// Why the fallback ran; `Some` exactly when it did.
    pub note: Option<String>,
}

impl Solved<'_> {
    /// Whether the fallback produced this answer.
    pub fn by_fallback(&self) -> bool {
        self.note.is_some()
    }
}

/// Solves with `solver`; when it stopped without a converged answer or a checked
/// infeasibility certificate ([`certified_infeasible`]) and it has a fallback, solves again
/// with the fallback.
pub fn solve_or_fall_back<'a>(solver: &'a dyn SdpSolver, problem: &LmiProblem) -> crate::Result<Solved<'a>> {
    solve_taking_claims(solver, problem, false)
}

/// [`solve_or_fall_back`], except that with `take_claims` any infeasibility claim of
/// `solver`, and any stop without an answer, is kept instead of re-solved (a caller that
/// confirms it later: a decay search's probes, which count it as failing).
pub fn solve_taking_claims<'a>(
    solver: &'a dyn SdpSolver,
    problem: &LmiProblem,
    take_claims: bool,
) -> crate::Result<Solved<'a>> {
    let first = solver.solve(problem);
    let kept = |s: &SdpSolution| {
        s.status.is_converged()
            || (take_claims && s.status.is_unanswered())
            || (s.status.claims_infeasible() && (take_claims || certified_infeasible(problem, s)))
    };
    let converged = matches!(&first, Ok(s) if kept(s));
    match (converged, solver.fallback()) {
        (false, Some(reference)) => {
            let why = match &first {
                Ok(s) => format!("stopped with status '{}'", s.status.as_str()),
                Err(e) => format!("failed ({e})"),
            };
            Ok(Solved {
                solution: reference.solve(problem)?,
                by: reference,
                note: Some(format!("{} {why}; re-solved by {}", solver.name(), reference.name())),
            })
        }
        _ => Ok(Solved {
            solution: first?,
            by: solver,
            note: None,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::SolverStatus;

    #[test]
    fn a_fast_path_that_stops_early_falls_back_to_the_reference() {
        let p = crate::lmi::test_problems::tiny();
        let starved = AutoSolver {
            fast: InteriorPointSolver {
                max_iter: 1,
                ..Default::default()
            },
            ..Default::default()
        };
        let solved = solve_or_fall_back(&starved, &p).unwrap();
        assert_eq!(solved.by.name(), "clarabel");
        assert_eq!(solved.solution.status, SolverStatus::Solved);
        assert!(solved.note.unwrap().starts_with("tsfc-ipm stopped with status"));
        let auto = AutoSolver::default();
        let normal = solve_or_fall_back(&auto, &p).unwrap();
        assert_eq!(normal.by.name(), "tsfc-ipm");
        assert!(normal.note.is_none());
        assert!((normal.solution.x[0] - solved.solution.x[0]).abs() < 1e-6);
    }

    /// The mirrored (unstable) chain has no Lyapunov function: tsfc-ipm's claim stands when
    /// its certificate checks; without the certificate, Clarabel decides.
    #[test]
    fn an_infeasibility_claim_stands_only_with_a_checked_certificate() {
        let mirrored = crate::lmi::test_problems::stable_chain(3, 0.5) * faer::Scale(-1.0);
        let (unstable, _) = crate::lmi::test_problems::lyapunov(&mirrored, true);
        let auto = AutoSolver::default();
        let solved = solve_or_fall_back(&auto, &unstable).unwrap();
        assert!(solved.solution.status.claims_infeasible());
        assert_eq!(solved.by.name(), "tsfc-ipm");
        assert!(certified_infeasible(&unstable, &solved.solution));
        let uncertified = Uncertified(InteriorPointSolver::default(), ClarabelSolver::default());
        let solved = solve_or_fall_back(&uncertified, &unstable).unwrap();
        assert_eq!(solved.by.name(), "clarabel");
        assert!(certified_infeasible(&unstable, &solved.solution));
    }

    /// tsfc-ipm with its certificates dropped.
    struct Uncertified(InteriorPointSolver, ClarabelSolver);

    impl SdpSolver for Uncertified {
        fn name(&self) -> &str {
            "uncertified"
        }
        fn factorization(&self) -> Factorization {
            self.0.factorization()
        }
        fn solve(&self, problem: &LmiProblem) -> crate::Result<SdpSolution> {
            Ok(SdpSolution {
                dual: None,
                ..self.0.solve(problem)?
            })
        }
        fn fallback(&self) -> Option<&dyn SdpSolver> {
            Some(&self.1)
        }
    }
}
