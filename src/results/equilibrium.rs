//! The input a design says holds the plant at `x = 0` and the feedforward its law adds,
//! checked against the rules' stated `B_i` and constant term `c_i` (theory.md §3, §11).
//! Why: `codegen` warns from the first (a zero feedforward where the plant needs an input)
//! and adds the second to every command, and neither is part of the LMI certificate, which is
//! about `x → 0` of the model without its constant term: a feedforward that holds `x = 0` in no
//! blend of the rules leaves the law holding its reference off, and an edited one would pass.
//!
//! Own arithmetic on the file's rows: nothing here calls the model code that wrote them.
use super::{DesignResult, Rows};

/// The plant rows of one rule as the equilibrium sees them: `B_eff = B_p + g A_pa` (with the
/// actuator inside the design model its output sits at `g u` in steady state, §11) and `c_p`.
struct PlantRows {
    b: Rows,
    c: Vec<f64>,
    /// Whether the rule states its `c` (else it is 0 here).
    c_stated: bool,
}

/// Where the stated equilibrium input and feedforward disagree with the stated rules.
/// `same_version`: a file of this version states `c` in every rule wherever the model has a
/// constant term, so a rule without one has `c = 0`; an older file may not state it at all.
pub fn equilibrium_mismatches(d: &DesignResult, same_version: bool) -> Vec<String> {
    let rows = match plant_rows(d) {
        Ok(r) => r,
        Err(m) => return vec![m],
    };
    let stated = rows.iter().filter(|r| r.c_stated).count();
    let mut out = Vec::new();
    if stated > 0 && stated < rows.len() {
        out.push(format!(
            "{stated} of {} rules state a constant term c: the model has one in all or none",
            rows.len()
        ));
    }
    let known_c = stated == rows.len() || (stated == 0 && same_version);
    let nonzero_c = rows.iter().any(|r| r.c.iter().any(|&v| v != 0.0));
    match &d.model.equilibrium_input {
        Some(eq) if stated == rows.len() => out.extend(equilibrium_input_mismatch(eq, &rows)),
        Some(_) if known_c => out.push(
            "model.equilibrium_input is stated, but the rules state no constant term c it could hold the plant against"
                .into(),
        ),
        // synth leaves it out where a rule's B_eff has no full column rank (no unique input)
        None if nonzero_c && rows.iter().all(|r| full_column_rank(&r.b)) => out.push(
            "model.equilibrium_input is missing although the rules state a nonzero constant term c and every B_eff has full column rank"
                .into(),
        ),
        _ => {}
    }
    // With integral action the integral state makes up a constant offset; without it the
    // feedforward must hold x = 0 in some blend of the rules.
    if let Some((key, ff)) = stated_feedforward(d).filter(|_| d.model.integral_outputs.is_empty() && known_c) {
        out.extend(one_signed_row(d, &rows, &ff).map(|row| {
            format!(
                "{key} {ff:?} holds x = 0 in no blend of the rules: {row}, and without integral action the law holds its reference off, which the certificate (x -> 0 of the model without c) does not cover"
            )
        }));
    }
    out
}

/// Whether the feedforward `ff` holds `x = 0` in no blend of `d`'s stated rules: the row of
/// `B_i u_ff + c_i` that proves it, in words; `None` when some blend may hold it, or when
/// the file does not say what `c` is (another version's file without `c` but with a stated
/// equilibrium input, or with rules that state `c` only in part).
pub fn feedforward_offset(d: &DesignResult, ff: &[f64], same_version: bool) -> Option<String> {
    let rows = plant_rows(d).ok()?;
    let stated = rows.iter().filter(|r| r.c_stated).count();
    let known_c = stated == rows.len() || (stated == 0 && same_version && d.model.equilibrium_input.is_none());
    (known_c && ff.len() == d.inputs.len())
        .then(|| one_signed_row(d, &rows, ff))
        .flatten()
}

/// Each rule's plant rows; `c = 0` where the rule states none.
fn plant_rows(d: &DesignResult) -> Result<Vec<PlantRows>, String> {
    let m = d.inputs.len();
    let full = d.states.len();
    let extra = d.model.integral_outputs.len() + d.model.actuator.map_or(0, |_| m);
    let n = full
        .checked_sub(extra)
        .ok_or_else(|| format!("{full} states cannot hold {extra} actuator and integral states"))?;
    let gain = d.model.actuator.map(|a| a.gain);
    d.rules
        .iter()
        .map(|r| {
            let shape = |x: &Rows, cols: usize| x.len() == full && x.iter().all(|row| row.len() == cols);
            if !shape(&r.a, full) || !shape(&r.b, m) {
                return Err(format!(
                    "rule {}: A and B need {full} rows over the design's {full} states and {m} inputs",
                    r.index
                ));
            }
            if let Some(c) = r.c.as_ref().filter(|c| c.len() != full) {
                return Err(format!("rule {}: c has {} entries for {full} states", r.index, c.len()));
            }
            let b = (0..n)
                .map(|i| {
                    (0..m)
                        .map(|k| r.b[i][k] + gain.map_or(0.0, |g| g * r.a[i][n + k]))
                        .collect()
                })
                .collect();
            let c = r.c.as_ref().map_or_else(|| vec![0.0; n], |c| c[..n].to_vec());
            Ok(PlantRows {
                b,
                c,
                c_stated: r.c.is_some(),
            })
        })
        .collect()
}

/// The stated `u_i` must solve rule i's least-squares problem `min |B_eff u + c|`, i.e. its
/// normal equations `B_eff' (B_eff u + c) = 0` (checked as residuals, not by re-solving).
fn equilibrium_input_mismatch(eq: &[Vec<f64>], rows: &[PlantRows]) -> Option<String> {
    if eq.len() != rows.len() {
        return Some(format!(
            "model.equilibrium_input lists {} rules, the file has {}",
            eq.len(),
            rows.len()
        ));
    }
    rows.iter().zip(eq).enumerate().find_map(|(i, (r, u))| {
        if u.len() != r.b.first().map_or(0, Vec::len) || u.iter().any(|v| !v.is_finite()) {
            return Some(format!("model.equilibrium_input for rule {}: not one finite value per input", i + 1));
        }
        let res = residual(r, u);
        let scale = norm(&r.c) + norm_b(&r.b) * norm(u);
        let normal: Vec<f64> = (0..u.len()).map(|k| (0..r.c.len()).map(|s| r.b[s][k] * res[s]).sum()).collect();
        (norm(&normal) > 1e-9 * norm_b(&r.b) * scale.max(f64::MIN_POSITIVE)).then(|| {
            format!(
                "model.equilibrium_input for rule {}: {u:?} does not hold the plant at x = 0 against the stated c (normal-equation residual {:.3e})",
                i + 1,
                norm(&normal)
            )
        })
    })
}

/// A state row where `B_i u_ff + c_i` has the same strict sign in every rule proves that no
/// blend of the rules holds `x = 0` with this feedforward (a separating hyperplane).
fn one_signed_row(d: &DesignResult, rows: &[PlantRows], ff: &[f64]) -> Option<String> {
    let res: Vec<(Vec<f64>, f64)> = (rows.iter())
        .map(|r| (residual(r, ff), norm(&r.c) + norm_b(&r.b) * norm(ff)))
        .collect();
    let n = rows.first()?.c.len();
    (0..n).find_map(|s| {
        let sign = |(r, scale): &(Vec<f64>, f64)| if r[s].abs() > 1e-9 * scale { r[s].signum() } else { 0.0 };
        let first = sign(&res[0]);
        let one_sign = first != 0.0 && res.iter().all(|x| sign(x) == first);
        let least = res.iter().map(|(r, _)| r[s].abs()).fold(f64::INFINITY, f64::min);
        one_sign.then(|| {
            format!(
                "row {} of B_i u_ff + c_i is {} in every rule (at least {least:.3e} in size)",
                d.states[s],
                if first > 0.0 { "positive" } else { "negative" }
            )
        })
    })
}

/// The feedforward the law adds ([`DesignResult::feedforward`]) and the key it is stated
/// under; none when it is 0 on every input.
fn stated_feedforward(d: &DesignResult) -> Option<(&'static str, Vec<f64>)> {
    let key = if d.mpc.is_some() {
        "mpc.feedforward"
    } else {
        "constraints.input_bounds feedforward"
    };
    let ff = d.feedforward();
    ff.iter().any(|&v| v != 0.0).then_some((key, ff))
}

fn residual(r: &PlantRows, u: &[f64]) -> Vec<f64> {
    (r.b.iter().zip(&r.c))
        .map(|(row, c)| row.iter().zip(u).map(|(b, u)| b * u).sum::<f64>() + c)
        .collect()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Whether `B'B` is positive definite by a Cholesky factorization, pivots above 1e-10 of
/// its trace (rounding of a rank-deficient B stays far below).
fn full_column_rank(b: &Rows) -> bool {
    let m = b.first().map_or(0, Vec::len);
    let gram = |j: usize, k: usize| b.iter().map(|row| row[j] * row[k]).sum::<f64>();
    let tol = 1e-10 * (0..m).map(|j| gram(j, j)).sum::<f64>();
    let mut l = vec![vec![0.0; m]; m];
    for j in 0..m {
        for k in 0..=j {
            let v = gram(j, k) - (0..k).map(|i| l[j][i] * l[k][i]).sum::<f64>();
            if k < j {
                l[j][k] = v / l[k][k];
            } else if v <= tol {
                return false;
            } else {
                l[j][j] = v.sqrt();
            }
        }
    }
    m > 0
}

/// Frobenius norm (bounds the spectral norm from above).
fn norm_b(b: &Rows) -> f64 {
    b.iter().flatten().map(|x| x * x).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::full_column_rank;

    #[test]
    fn column_rank_by_cholesky() {
        assert!(full_column_rank(&vec![vec![0.0, 1.0], vec![2.0, 0.0]]));
        assert!(!full_column_rank(&vec![vec![1.0, 2.0], vec![2.0, 4.0]]));
        assert!(!full_column_rank(&vec![vec![0.0], vec![0.0]]));
        assert!(full_column_rank(&vec![vec![0.0], vec![-0.5]]));
    }
}
