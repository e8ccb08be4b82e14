//! Certified lower bounds on an LMI problem's optimal objective from a dual point
//! (weak duality, docs/theory.md §13).
//!
//! A solver's objective value is an upper bound on the optimum once its point is verified
//! feasible; how far it is from the optimum is a separate claim. For `min c'x` subject to
//! `F_b(x) = F_b0 + Σ_k x_k F_bk ⪰ 0`, any `Z_b ⪰ 0` gives, for every feasible `x`,
//! `c'x ≥ −Σ_b ⟨F_b0, Z_b⟩ + r'x` with the dual residual `r_k = c_k − Σ_b ⟨F_bk, Z_b⟩`.
//! This module checks a proposed dual point from the problem's own expressions (no solver
//! code) and returns that bound with the residual it depends on. A block with an eigenvalue
//! below round-off is shifted to `Z_b + δ_b I ⪰ 0` first (any symmetric point then gives a
//! valid statement; a poor one only a weak bound or a large residual).
//!
//! Scope: the bound is for the problem as built. It is independent of the solver that
//! proposed `Z`, not of the theorem code that built the LMIs.
use super::{LmiProblem, SdpSolution};
use crate::linalg::{asymmetry, max_abs, sym_eigenvalues};
use faer::Mat;

/// A lower bound on `min c'x` certified by a dual point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualBound {
    /// `−Σ_b ⟨F_b0, Z_b⟩`.
    pub value: f64,
    /// `‖c − Σ_b ⟨F_b·, Z_b⟩‖₂`: the bound holds for feasible `x` with `‖x‖ ≤ R` after
    /// subtracting `residual · R` ([`DualBound::within`]).
    pub residual: f64,
    /// The smallest eigenvalue over the dual blocks as proposed.
    pub min_eigenvalue: f64,
    /// The largest shift `δ_b` applied to make a block safely positive semidefinite.
    pub shift: f64,
}

impl DualBound {
    /// The bound for every feasible `x` with `‖x‖₂ ≤ radius`.
    pub fn within(&self, radius: f64) -> f64 {
        self.value - self.residual * radius
    }
}

/// Checks `dual` (one symmetric matrix per constraint, in [`LmiProblem::constraints`] order)
/// and returns the bound it certifies. Errors name the constraint: a wrong count or size, or
/// a non-finite or asymmetric entry.
pub fn lower_bound(problem: &LmiProblem, dual: &[Mat<f64>]) -> Result<DualBound, String> {
    let pairing = pair(problem, dual)?;
    let c = problem.objective();
    Ok(DualBound {
        value: -pairing.constant,
        residual: c
            .iter()
            .zip(&pairing.adjoint)
            .map(|(ck, a)| (ck - a).powi(2))
            .sum::<f64>()
            .sqrt(),
        min_eigenvalue: pairing.min_eigenvalue,
        shift: pairing.shift,
    })
}

/// What a Farkas certificate `Z ⪰ 0` proves about an LMI problem's feasible set (theory.md
/// §13): every `x` with `F(x) ⪰ 0` has `Σ_b ⟨F_b0, Z_b⟩ + a'x ≥ 0` with `a = A* Z`, so
/// when `Σ_b ⟨F_b0, Z_b⟩ < 0` no feasible `x` is shorter than [`Infeasibility::radius`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Infeasibility {
    /// `Σ_b ⟨F_b0, Z_b⟩`: negative for a certificate.
    pub value: f64,
    /// `‖A* Z‖₂ = ‖(Σ_b ⟨F_bk, Z_b⟩)_k‖₂`: zero for an exact certificate.
    pub residual: f64,
    /// The smallest eigenvalue over the blocks as proposed.
    pub min_eigenvalue: f64,
    /// The largest shift `δ_b` applied to make a block safely positive semidefinite.
    pub shift: f64,
}

/// Smallest [`Infeasibility::radius`] called a proof of infeasibility. Why: every design SDP
/// normalizes its Lyapunov matrix (`X ⪰ I` or a fixed scale), so its solutions have norms of
/// 1 and above, and a certificate that excludes only points shorter than that excludes
/// nothing a design could use. 1e3 leaves three orders of magnitude above the normalization;
/// Clarabel's certificates on the shipped specs gave 6e6 to 7e10.
pub const MIN_RADIUS: f64 = 1e3;

impl Infeasibility {
    /// Whether it excludes every point shorter than [`MIN_RADIUS`].
    pub fn proves(&self) -> bool {
        self.radius() >= MIN_RADIUS
    }

    /// The norm below which no `x` satisfies the LMIs ([`radius`]).
    pub fn radius(&self) -> f64 {
        radius(self.value, self.residual)
    }
}

/// The norm below which a certificate of `Σ_b ⟨F_b0, Z_b⟩ = value` and `‖A* Z‖₂ = residual`
/// excludes every `x`: `−value / residual` (infinite for an exact certificate, 0 when
/// `value ≥ 0` and the certificate proves nothing).
pub fn radius(value: f64, residual: f64) -> f64 {
    if value >= 0.0 {
        0.0
    } else if residual == 0.0 {
        f64::INFINITY
    } else {
        -value / residual
    }
}

/// Checks a proposed Farkas certificate (one symmetric matrix per constraint, as for
/// [`lower_bound`]) and returns what it proves; the objective plays no part. Errors as for
/// [`lower_bound`].
pub fn infeasibility(problem: &LmiProblem, certificate: &[Mat<f64>]) -> Result<Infeasibility, String> {
    let pairing = pair(problem, certificate)?;
    Ok(Infeasibility {
        value: pairing.constant,
        residual: pairing.adjoint.iter().map(|a| a * a).sum::<f64>().sqrt(),
        min_eigenvalue: pairing.min_eigenvalue,
        shift: pairing.shift,
    })
}

/// Whether `s` claims infeasibility with a Farkas certificate that proves it against
/// `problem` ([`infeasibility`], [`Infeasibility::proves`]).
pub fn certified_infeasible(problem: &LmiProblem, s: &SdpSolution) -> bool {
    s.status.claims_infeasible()
        && s.dual
            .as_deref()
            .and_then(|z| infeasibility(problem, z).ok())
            .is_some_and(|proof| proof.proves())
}

/// `Σ_b ⟨F_b0, Z_b⟩` and `A* Z` for a dual point made safely PSD by per-block shifts.
struct Pairing {
    constant: f64,
    adjoint: Vec<f64>,
    min_eigenvalue: f64,
    shift: f64,
}

fn pair(problem: &LmiProblem, dual: &[Mat<f64>]) -> Result<Pairing, String> {
    if dual.len() != problem.n_constraints() {
        return Err(format!(
            "dual point: {} matrices for {} constraints",
            dual.len(),
            problem.n_constraints()
        ));
    }
    let mut adjoint = vec![0.0; problem.n_scalars()];
    let (mut constant, mut min_eigenvalue, mut largest_shift) = (0.0, f64::INFINITY, 0.0f64);
    for (c, z) in problem.constraints().zip(dual) {
        let n = c.expr.rows();
        if z.nrows() != n || z.ncols() != n {
            return Err(format!(
                "dual point: '{}' is {n}x{n}, its dual matrix {}x{}",
                c.name,
                z.nrows(),
                z.ncols()
            ));
        }
        let (least, shift) = checked_eigenvalue_and_shift(&c.name, z)?;
        min_eigenvalue = min_eigenvalue.min(least);
        largest_shift = largest_shift.max(shift);
        // ⟨F, Z + δI⟩ = ⟨F, Z⟩ + δ tr F
        constant += inner(c.expr.constant_part().as_ref(), z) + shift * trace(c.expr.constant_part().as_ref());
        for (k, f) in c.expr.terms() {
            adjoint[k] += inner(f, z) + shift * trace(f);
        }
    }
    Ok(Pairing {
        constant,
        adjoint,
        min_eigenvalue,
        shift: largest_shift,
    })
}

/// The smallest eigenvalue of a dual block, which must be finite and symmetric (to
/// round-off), and the shift `δ` that keeps `Z + δI` positive semidefinite beyond the
/// eigenvalues' round-off (`16 n ε max |λ|`).
fn checked_eigenvalue_and_shift(name: &str, z: &Mat<f64>) -> Result<(f64, f64), String> {
    let n = z.nrows();
    if let Some((i, j)) = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .find(|&(i, j)| !z[(i, j)].is_finite())
    {
        return Err(format!("dual point: '{name}' has a non-finite entry at ({i}, {j})"));
    }
    let asym = asymmetry(z.as_ref());
    if asym > 1e-12 * max_abs(z.as_ref()) {
        return Err(format!("dual point: '{name}' is not symmetric (|Z - Z'| = {asym:.3e})"));
    }
    if n == 0 {
        return Ok((f64::INFINITY, 0.0));
    }
    let e = sym_eigenvalues(z.as_ref()).map_err(|e| format!("dual point: '{name}': {e}"))?;
    let least = e.iter().copied().fold(f64::INFINITY, f64::min);
    let margin = 16.0 * n as f64 * f64::EPSILON * e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    Ok((least, (margin - least).max(0.0)))
}

fn trace(a: faer::MatRef<'_, f64>) -> f64 {
    (0..a.nrows()).map(|i| a[(i, i)]).sum()
}

/// `⟨A, B⟩ = Σ_ij A_ij B_ij`.
fn inner(a: faer::MatRef<'_, f64>, b: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .flat_map(|j| (0..a.nrows()).map(move |i| (i, j)))
        .map(|(i, j)| a[(i, j)] * b[(i, j)])
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::AffineMat;

    /// `min x` subject to `[x 1; 1 1] ⪰ 0` (x ≥ 1): the optimum 1 has the dual
    /// `Z = [1 −1; −1 1]`.
    fn hand_problem() -> LmiProblem {
        let mut p = LmiProblem::new();
        let x = p.scalar("x");
        let one = AffineMat::constant(Mat::from_fn(1, 1, |_, _| 1.0));
        let e = AffineMat::block(&[vec![p.var(x), one.clone()], vec![one.clone(), one]]);
        p.require_psd("[x 1; 1 1]", e);
        p.minimize_scalar(x, 1.0);
        p
    }

    fn mat2(a: f64, b: f64, d: f64) -> Mat<f64> {
        Mat::from_fn(2, 2, |i, j| [[a, b], [b, d]][i][j])
    }

    #[test]
    fn the_optimal_dual_certifies_the_optimum() {
        // Z is singular: shifted by round-off only
        let b = lower_bound(&hand_problem(), &[mat2(1.0, -1.0, 1.0)]).unwrap();
        assert!((b.value - 1.0).abs() < 1e-13 && b.residual < 1e-13, "{b:?}");
        assert!(b.min_eigenvalue.abs() < 1e-14 && b.shift < 1e-13, "{b:?}");
        // a feasible but poorer dual point certifies less: Z = [1 −0.5; −0.5 0.5]
        let weak = lower_bound(&hand_problem(), &[mat2(1.0, -0.5, 0.5)]).unwrap();
        assert!((weak.value - 0.5).abs() < 1e-15 && weak.residual < 1e-15, "{weak:?}");
        assert_eq!(weak.shift, 0.0);
    }

    /// Corrupted dual points: one that would "certify" 2 > 1 is not PSD, and the shift that
    /// makes it PSD brings a residual that keeps the bound at most the optimum at the
    /// optimum's norm; one off the dual equality carries its residual; shapes are checked.
    #[test]
    fn corrupted_dual_points_are_rejected_or_carry_their_residual() {
        let p = hand_problem();
        let bad = lower_bound(&p, &[mat2(1.0, -2.0, 1.0)]).unwrap();
        assert!(
            (bad.min_eigenvalue + 1.0).abs() < 1e-14 && (bad.shift - 1.0).abs() < 1e-13,
            "{bad:?}"
        );
        assert!(
            (bad.value - 2.0).abs() < 1e-12 && (bad.residual - 1.0).abs() < 1e-12,
            "{bad:?}"
        );
        assert!(bad.within(1.0) <= 1.0 + 1e-12, "{bad:?}");
        let off = lower_bound(&p, &[mat2(2.0, -1.0, 1.0)]).unwrap();
        assert!((off.residual - 1.0).abs() < 1e-15, "{off:?}");
        // value 1 with residual 1: for ‖x‖ ≤ 3 the bound is 1 − 3, below the optimum
        assert_eq!(off.within(3.0), -2.0);
        assert!(lower_bound(&p, &[]).unwrap_err().contains("0 matrices for 1"));
        let wrong = Mat::<f64>::identity(3, 3);
        assert!(lower_bound(&p, &[wrong]).unwrap_err().contains("is 2x2"));
        let asym = Mat::from_fn(2, 2, |i, j| [[1.0, 0.0], [0.5, 1.0]][i][j]);
        assert!(lower_bound(&p, &[asym]).unwrap_err().contains("not symmetric"));
        assert!(
            lower_bound(&p, &[mat2(f64::NAN, 0.0, 1.0)])
                .unwrap_err()
                .contains("non-finite")
        );
    }

    /// `x ≥ 1` and `x ≤ top` as 1×1 LMIs (infeasible for `top < 1`).
    fn interval(top: f64) -> LmiProblem {
        let mut p = LmiProblem::new();
        let x = p.scalar("x");
        let one = AffineMat::constant(Mat::from_fn(1, 1, |_, _| 1.0));
        p.require_psd(
            "x >= 1",
            p.var(x).plus_const(&(one.constant_part() * faer::Scale(-1.0))),
        );
        let top = Mat::from_fn(1, 1, |_, _| top);
        p.require_psd("x <= top", p.var(x).scale_by(-1.0).plus_const(&top));
        p
    }

    fn scalar(v: f64) -> Mat<f64> {
        Mat::from_fn(1, 1, |_, _| v)
    }

    #[test]
    fn a_farkas_certificate_proves_infeasibility_everywhere_or_within_its_radius() {
        // x ≥ 1 and x ≤ 0: Z = (1, 1) gives −1 + 0 < 0 with A* Z = 0
        let exact = infeasibility(&interval(0.0), &[scalar(1.0), scalar(1.0)]).unwrap();
        assert_eq!(
            (exact.value, exact.residual, exact.radius()),
            (-1.0, 0.0, f64::INFINITY)
        );
        // an inexact one proves less: Z = (1, 0.5) leaves A* Z = 0.5, radius 2
        let inexact = infeasibility(&interval(0.0), &[scalar(1.0), scalar(0.5)]).unwrap();
        assert_eq!(inexact.radius(), 2.0);
    }

    /// On a feasible problem (1 ≤ x ≤ 3, shortest solution of norm 1) no proposed point,
    /// corrupted or not, can prove more than "no solution shorter than 1".
    #[test]
    fn no_certificate_excludes_a_feasible_point() {
        let p = interval(3.0);
        let honest = infeasibility(&p, &[scalar(1.0), scalar(1.0)]).unwrap();
        assert!(honest.value > 0.0 && honest.radius() == 0.0, "{honest:?}");
        // a negative entry would "prove" x ≥ 1 and x ≤ 3 contradict: shifted onto the cone
        let negative = infeasibility(&p, &[scalar(1.0), scalar(-5.0)]).unwrap();
        assert!(negative.shift >= 5.0 && negative.radius() <= 1.0, "{negative:?}");
        for (i, j) in (1..=20).flat_map(|i| (1..=20).map(move |j| (i, j))) {
            let (a, b) = (i as f64 / 10.0, j as f64 / 10.0);
            let r = infeasibility(&p, &[scalar(a), scalar(b)]).unwrap().radius();
            assert!(r <= 1.0 + 1e-12, "Z = ({a}, {b}) gave radius {r}");
        }
        assert!(
            infeasibility(&p, &[scalar(1.0)])
                .unwrap_err()
                .contains("1 matrices for 2")
        );
    }
}
