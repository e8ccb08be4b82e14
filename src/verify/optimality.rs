//! What the solver's dual point proves about a verified design's objective (weak duality,
//! docs/theory.md §13): no solution of the design's SDP within a stated radius has a smaller
//! objective than the checked bound. The arithmetic is [`crate::lmi::dual::lower_bound`]'s,
//! from the problem's own expressions: independent of the solver, not of the theorem code
//! that built the LMIs.
use crate::lmi::dual;
use crate::lmi::{LmiProblem, SdpSolution};
use serde::{Deserialize, Serialize};

/// The radius of the statement, in units of the answer's own norm. Why 10: the bound then
/// covers every solution up to an order of magnitude larger than the one found, at the cost
/// of `10 ‖x*‖ · residual` (measured on the shipped designs: relative gaps of 1e-10 to 1e-6).
pub const RADIUS_FACTOR: f64 = 10.0;

/// How far a verified design's objective can be from the optimum of its SDP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct OptimalityBound {
    /// What the SDP minimizes (`t`: `X ⪯ t I`; `tau`: the step scale of theory.md §10;
    /// `gamma`: the MPC cost bound of §7).
    pub minimized: String,
    /// The verified answer's objective `c'x*` (as `solver.objective`).
    pub objective: f64,
    /// No solution of the SDP with `‖x‖₂ ≤ radius` has an objective below this.
    pub lower_bound: f64,
    /// `10 ‖x*‖₂` (`x`: all the SDP's scalar variables).
    pub radius: f64,
    /// `(objective − lower_bound) / max(|objective|, 1)`.
    pub relative_gap: f64,
}

impl OptimalityBound {
    /// One line for the user. A negative gap is possible: the answer meets its SDP only to
    /// the solver's accuracy (theory.md §13: Clarabel's γ on the online steps is up to 5.5e-5
    /// below the bound), and is said so.
    pub fn summary(&self) -> String {
        if self.relative_gap < 0.0 {
            return format!(
                "{} = {:.6e} is {:.1e} (relative) below the certified lower bound {:.6e} of its SDP (|x| <= {:.1e}): the answer meets the SDP only to the solver's accuracy, and is optimal to it (dual bound checked)",
                self.minimized, self.objective, -self.relative_gap, self.lower_bound, self.radius
            );
        }
        format!(
            "{} = {:.6e} is within {:.1e} (relative) of the optimum of its SDP: no solution with |x| <= {:.1e} has {} below {:.6e} (dual bound checked)",
            self.minimized, self.objective, self.relative_gap, self.radius, self.minimized, self.lower_bound
        )
    }
}

/// The bound the solver's dual point certifies for its answer, or `None` for a feasibility
/// problem, when it proposed no dual point, the point does not pair with `problem`, or the
/// bound is not finite.
pub fn bound(problem: &LmiProblem, sol: &SdpSolution) -> Option<OptimalityBound> {
    let minimized = problem.objective_label()?;
    let z = sol.dual.as_deref()?;
    let d = dual::lower_bound(problem, z).ok()?;
    let norm = sol.x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let radius = RADIUS_FACTOR * norm;
    let objective: f64 = problem.objective().iter().zip(&sol.x).map(|(c, x)| c * x).sum();
    let lower_bound = d.within(radius);
    let relative_gap = (objective - lower_bound) / objective.abs().max(1.0);
    [objective, lower_bound, radius, relative_gap]
        .iter()
        .all(|v| v.is_finite())
        .then_some(OptimalityBound {
            minimized,
            objective,
            lower_bound,
            radius,
            relative_gap,
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::SdpSolver;
    use crate::lmi::clarabel::ClarabelSolver;
    use crate::lmi::ipm::InteriorPointSolver;
    use crate::lmi::test_problems::tiny;

    /// `min t, [[t, 1], [1, t]] ⪰ 0` has the optimum 1: both solvers' dual points bound it
    /// from below to their tolerance, and the bound never exceeds the optimum.
    #[test]
    fn the_dual_bound_of_the_tiny_problem_meets_its_known_optimum() {
        let p = tiny();
        let ipm = InteriorPointSolver {
            propose_dual: true,
            ..Default::default()
        };
        for sol in [ClarabelSolver::default().solve(&p).unwrap(), ipm.solve(&p).unwrap()] {
            let b = bound(&p, &sol).expect("a dual point");
            assert_eq!(b.minimized, "t");
            assert!(b.lower_bound <= 1.0 + 1e-12 && b.lower_bound > 1.0 - 1e-6, "{b:?}");
            assert!(b.relative_gap >= 0.0 && b.relative_gap < 1e-6, "{b:?}");
        }
    }

    /// No dual point, a malformed one, or a feasibility problem: no statement.
    #[test]
    fn without_a_usable_dual_point_or_an_objective_nothing_is_stated() {
        let p = tiny();
        let mut sol = ClarabelSolver::default().solve(&p).unwrap();
        let mut wrong_size = sol.clone();
        wrong_size.dual = Some(vec![faer::Mat::identity(3, 3)]);
        assert!(bound(&p, &wrong_size).is_none());
        let feasibility = crate::lmi::LmiProblem::new();
        assert!(bound(&feasibility, &sol).is_none());
        sol.dual = None;
        assert!(bound(&p, &sol).is_none());
    }

    /// A dual point that is far from optimal gives a weak bound, never a wrong one: halving
    /// the optimal Z leaves a residual that the radius term charges for.
    #[test]
    fn a_poor_dual_point_gives_a_weaker_bound_not_a_wrong_one() {
        let p = tiny();
        let mut sol = ClarabelSolver::default().solve(&p).unwrap();
        let good = bound(&p, &sol).unwrap();
        for z in sol.dual.as_mut().unwrap() {
            *z = &*z * faer::Scale(0.5);
        }
        let poor = bound(&p, &sol).unwrap();
        assert!(
            poor.lower_bound < good.lower_bound - 0.1 && poor.lower_bound <= 1.0,
            "{poor:?}"
        );
    }
}
