//! What a design states about its objective and its search beside the certificate, compared
//! with the certificate: a constrained design's τ (theory.md §10) and decay-rate search, and
//! an MPC design's imposed input bound and `Y_j` (§7), `P = X⁻¹`, a Theorem 4 design's
//! settings and decay search (§6), and the control law's wording. Why:
//! `synth` prints the certified step and the decay rate from these numbers and `codegen`
//! adds the MPC feedforward the imposed bound was derived with, so an edited one would
//! otherwise claim more than the certificate proves.
use super::{DesignResult, Rows, stated::within};
use crate::certificate::{Claim, Lyapunov};
use crate::linalg::max_abs;
use faer::Mat;

/// Where the objective and search a design states go beyond its certificate.
pub fn objective_mismatches(d: &DesignResult, claim: &Claim) -> Vec<String> {
    let mut out = control_law_mismatch(d);
    out.extend(decay_search_mismatch(d));
    out.extend(tau_mismatch(d, claim));
    out.extend(mpc_mismatches(d, claim));
    out.extend(inverse_mismatch(d, claim));
    out.extend(pdlf_mismatches(d, claim));
    out.extend(optimality_mismatch(d));
    out.extend(failing_end_mismatch(d));
    out
}

/// A decay search's failing end stated "certified" must carry the numbers that make it a
/// proof (theory.md §13): `value < 0`, `radius = −value / residual` (null only for a zero
/// residual) and at least [`MIN_RADIUS`](crate::lmi::dual::MIN_RADIUS). The certificate is
/// not stored, so this is the most a file can be checked for.
fn failing_end_mismatch(d: &DesignResult) -> Option<String> {
    use crate::verify::infeasibility::InfeasibilityCheck;
    let ends = [
        (
            "decay.search_failing_end",
            d.decay.as_ref().and_then(|x| x.search_failing_end.as_ref()),
        ),
        (
            "constraints.decay_search.failing_end",
            d.constraints
                .as_ref()
                .and_then(|c| c.decay_search.as_ref())
                .and_then(|s| s.failing_end.as_ref()),
        ),
    ];
    let bad: Vec<&str> = ends
        .iter()
        .filter_map(|(key, end)| match end {
            Some(InfeasibilityCheck::Certified {
                radius,
                value,
                residual,
                ..
            }) => {
                // the radius as `lmi::dual` derives it from the numbers
                let derived = crate::lmi::dual::radius(*value, *residual);
                let stated = match radius {
                    None => derived == f64::INFINITY,
                    Some(r) => within(*r, derived, 1e-9, 0.0) && *r >= crate::lmi::dual::MIN_RADIUS,
                };
                (!(derived >= crate::lmi::dual::MIN_RADIUS && stated)).then_some(*key)
            }
            _ => None,
        })
        .collect();
    (!bad.is_empty()).then(|| {
        format!(
            "{}: stated certified, but its value, residual and radius do not make a proof (value < 0, radius = -value/residual >= {:.0e})",
            bad.join(", "),
            crate::lmi::dual::MIN_RADIUS
        )
    })
}

/// The optimality bound's own arithmetic and its objective against the solver's (the dual
/// point is not stored, so the bound itself cannot be re-derived here, theory.md §13): a gap
/// stated smaller than its numbers give would claim more. A bound may sit above the objective
/// of an answer that meets its SDP only to the solver's accuracy (measured: up to 5.5e-5
/// relative), never far above it: 1e-3 is allowed.
fn optimality_mismatch(d: &DesignResult) -> Option<String> {
    let o = d.optimality.as_ref()?;
    let gap = (o.objective - o.lower_bound) / o.objective.abs().max(1.0);
    let consistent = within(o.objective, d.solver.objective, 1e-6, 0.0)
        && o.lower_bound <= o.objective + 1e-3 * o.objective.abs().max(1.0)
        && within(o.relative_gap, gap, 1e-9, 1e-15)
        && o.radius > 0.0;
    (!consistent).then(|| {
        format!(
            "optimality: objective {}, lower_bound {}, relative_gap {}, radius {} do not agree with each other or with solver.objective {}",
            o.objective, o.lower_bound, o.relative_gap, o.radius, d.solver.objective
        )
    })
}

/// A Theorem 4 design's settings and search against its certificate: `settings.alpha` is the
/// rate its λ gives (`−ln λ / (2T)`, theory.md §6), `settings.common_q` says whether the
/// certificate has one Q, and a decay search's bracket `[no verified certificate, verified]` ends at λ.
fn pdlf_mismatches(d: &DesignResult, claim: &Claim) -> Vec<String> {
    let Lyapunov::Pdlf { q, lambda, .. } = &claim.lyapunov else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let (Some(&alpha), Some(t)) = (d.settings.get("alpha"), d.period) {
        let from_lambda = -lambda.ln() / (2.0 * t);
        if !within(alpha, from_lambda, 1e-9, 0.0) {
            out.push(format!(
                "settings.alpha is {alpha} in the file, {from_lambda:.6e} from its lambda and period"
            ));
        }
    }
    if let Some(&c) = d.settings.get("common_q") {
        let common = q.len() == 1;
        if (c != 0.0) != common {
            out.push(format!(
                "settings.common_q is {c} in the file, but the certificate has {} Q",
                q.len()
            ));
        }
    }
    if let Some([lo, hi]) = d.decay.as_ref().and_then(|x| x.search_bracket)
        && !(hi == *lambda && lo < hi)
    {
        out.push(format!(
            "decay.search_bracket [{lo}, {hi}] does not end at the certificate's lambda {lambda} (expected [no verified certificate, verified])"
        ));
    }
    out
}

/// The stated `P` must be `X⁻¹` (`γ X⁻¹` for MPC), to relative 1e-9 plus the inverse's
/// round-off (`1e-14` of X's condition number): a reader takes `V = x' P x` from it.
fn inverse_mismatch(d: &DesignResult, claim: &Claim) -> Option<String> {
    let stated = d.lyapunov.as_ref()?.get("P")?;
    let (x, gamma) = match &claim.lyapunov {
        Lyapunov::Quadratic { x } => (x, 1.0),
        Lyapunov::Mpc { x, gamma, .. } => (x, *gamma),
        Lyapunov::Pdlf { .. } => return Some("lyapunov.P is stated for a Theorem 4 design, which has none".into()),
    };
    let Some(inv) = crate::linalg::inverse_spd(x.as_ref()) else {
        return Some("lyapunov.X is not positive definite, so P = X^-1 cannot be checked".into());
    };
    let want = inv * faer::Scale(gamma);
    let cond = max_abs(x.as_ref()) * max_abs(want.as_ref()) / gamma.abs().max(f64::MIN_POSITIVE) * x.nrows() as f64;
    let floor = 1e-14 * cond * max_abs(want.as_ref());
    let n = want.nrows();
    let bad = stated.len() != n
        || (0..n).any(|i| stated[i].len() != n || (0..n).any(|j| !within(stated[i][j], want[(i, j)], 1e-9, floor)));
    bad.then(|| {
        let what = if matches!(claim.lyapunov, Lyapunov::Mpc { .. }) {
            "gamma X^-1"
        } else {
            "X^-1"
        };
        format!("lyapunov.P is not {what} of the file's X")
    })
}

/// The law tsfc writes for a design: `u = −Σ h_i K_i x`, plus `Σ h_i Γ_i w` with a
/// measured-input compensation (and that compensation's own law). The signs are the ones
/// every gain and Γ_i are checked with.
fn control_law_mismatch(d: &DesignResult) -> Vec<String> {
    let mut law = super::CONTROL_LAW.to_string();
    if d.compensation.is_some() {
        law.push_str(" + sum_i h_i Gamma_i w");
    }
    let mut out = Vec::new();
    if d.control_law != law {
        out.push(format!(
            "control_law is '{}' in the file; the gains are checked for '{law}'",
            d.control_law
        ));
    }
    if let Some(c) = d.compensation.as_ref().filter(|c| c.law != super::COMPENSATION_LAW) {
        out.push(format!(
            "compensation.law is '{}' in the file; Gamma_i is checked for '{}'",
            c.law,
            super::COMPENSATION_LAW
        ));
    }
    out
}

/// The decay search's α must be the α the certificate is checked with (`settings.alpha`),
/// and the lower end of its bracket.
fn decay_search_mismatch(d: &DesignResult) -> Option<String> {
    let s = d.constraints.as_ref()?.decay_search.as_ref()?;
    let checked = d.settings.get("alpha").copied().unwrap_or(0.0);
    let consistent = within(s.alpha, checked, 1e-12, 0.0) && s.bracket[0] == s.alpha && s.bracket[0] < s.bracket[1];
    (!consistent).then(|| {
        format!(
            "constraints.decay_search: alpha {} (bracket [{}, {}]) is not the alpha the certificate is checked with, {checked}",
            s.alpha, s.bracket[0], s.bracket[1]
        )
    })
}

/// The stated τ may not be below what the certificate gives: `v' S⁻¹ v` along the maximized
/// direction, or `e0' S⁻¹ e0` of every required step, on every shape S (the certified step
/// or scale is read as `1/√τ`, so a smaller τ would claim a larger step). The SDP's τ
/// bounds these from above, to the solver's accuracy (relative 1e-6 is allowed for it).
fn tau_mismatch(d: &DesignResult, claim: &Claim) -> Option<String> {
    let c = d.constraints.as_ref()?;
    let tau = c.tau?;
    let n = d.states.len();
    let unit = |k: usize| (0..n).map(|i| if i == k { 1.0 } else { 0.0 }).collect::<Vec<f64>>();
    let directions: Vec<Vec<f64>> = match &c.maximize_step {
        Some(name) => match d.states.iter().position(|s| s == name) {
            Some(k) => vec![unit(k)],
            None => {
                return Some(format!(
                    "constraints.maximize_step names '{name}', which is not a state"
                ));
            }
        },
        None => c.limits(d).ok()?.required,
    };
    let shapes: Vec<&Mat<f64>> = match &claim.lyapunov {
        Lyapunov::Quadratic { x } | Lyapunov::Mpc { x, .. } => vec![x],
        Lyapunov::Pdlf { q, .. } => q.iter().collect(),
    };
    let mut needed: f64 = 0.0;
    for s in shapes {
        let Some(p) = crate::linalg::inverse_spd(s.as_ref()) else {
            return Some("constraints.tau: the certificate's shape is not positive definite".into());
        };
        for v in &directions {
            let v = Mat::from_fn(n, 1, |i, _| v[i]);
            needed = needed.max((v.transpose() * &p * &v)[(0, 0)]);
        }
    }
    (!directions.is_empty() && tau < needed * (1.0 - 1e-6)).then(|| {
        format!("constraints.tau is {tau:.6e} in the file, but its certificate gives at least {needed:.6e} (v' S^-1 v)")
    })
}

/// An MPC design's imposed bound on the feedback part must be `min(hi − u_ff, u_ff − lo)` of
/// its stated input bounds and feedforward (what `codegen` adds and clamps to), and the
/// stated `Y_j` must be `−K_j X`.
fn mpc_mismatches(d: &DesignResult, claim: &Claim) -> Vec<String> {
    let Some(m) = &d.mpc else { return Vec::new() };
    let mut out = Vec::new();
    if let Some(bounds) = &m.input_bounds {
        let room: Vec<f64> = bounds
            .iter()
            .zip(&m.feedforward)
            .map(|(&[lo, hi], &ff)| f64::min(hi - ff, ff - lo))
            .collect();
        let agree = m
            .input_bound_imposed
            .as_ref()
            .is_some_and(|b| b.len() == room.len() && b.iter().zip(&room).all(|(x, y)| within(*x, *y, 1e-12, 0.0)));
        if !agree || room.len() != d.inputs.len() {
            let stated = m
                .input_bound_imposed
                .as_ref()
                .map_or("null".into(), |b| format!("{b:?}"));
            out.push(format!(
                "mpc.input_bound_imposed is {stated} in the file, {room:?} from its input_bounds and feedforward (min(hi - u_ff, u_ff - lo))"
            ));
        }
    }
    if let (Lyapunov::Mpc { x, .. }, false) = (&claim.lyapunov, m.y.is_empty()) {
        if m.y.len() != claim.gains.len() {
            out.push(format!(
                "mpc.Y lists {} matrices for {} rules",
                m.y.len(),
                claim.gains.len()
            ));
        } else if let Some(j) = (0..m.y.len()).find(|&j| !same_y(&m.y[j], &claim.gains[j], x)) {
            out.push(format!(
                "mpc.Y: Y{} is not -K{} X from the file's gain and X",
                j + 1,
                j + 1
            ));
        }
    }
    out
}

/// Whether `y = −K X` to relative 1e-6 of its largest entry.
fn same_y(y: &Rows, k: &Mat<f64>, x: &Mat<f64>) -> bool {
    let want = k * x * faer::Scale(-1.0);
    let top = max_abs(want.as_ref());
    y.len() == want.nrows()
        && y.iter().enumerate().all(|(i, row)| {
            row.len() == want.ncols()
                && row
                    .iter()
                    .enumerate()
                    .all(|(j, v)| within(*v, want[(i, j)], 1e-6, 1e-12 * top))
        })
}
