//! A results file read back is checked before anything uses it: every matrix has the shape
//! its design's states, inputs and rules say, every number is finite, a premise model has
//! `2^p` rules, and a design called feasible carries its gains. A hand-edited or truncated
//! file is refused with the design, rule and matrix named, never turned into code.
use super::{DesignResult, ResultsFile, Rows, Verdict};

/// The first problem found, as "design NAME, rule I: K is 3×5, expected 3×6".
pub fn check(results: &ResultsFile) -> Result<(), String> {
    if results.designs.is_empty() {
        return Err("the file lists no designs".into());
    }
    for d in &results.designs {
        check_design(d).map_err(|m| format!("design {}, {m}", d.name))?;
    }
    Ok(())
}

fn check_design(d: &DesignResult) -> Result<(), String> {
    let (n, m) = (d.states.len(), d.inputs.len());
    if n == 0 || m == 0 {
        return Err(format!("{n} states and {m} inputs: expected at least one of each"));
    }
    let p = d.premises.len();
    for pr in &d.premises {
        let [lo, hi] = pr.bounds;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "premise {}: bounds [{lo}, {hi}], expected finite lo < hi",
                pr.name
            ));
        }
    }
    time_axis(d)?;
    let r = d.rules.len();
    if r != d.model.rules {
        return Err(format!("{r} rules listed, model.rules says {}", d.model.rules));
    }
    if p > 0 && Some(r) != 1usize.checked_shl(p as u32) {
        return Err(format!("{r} rules for {p} premises, expected 2^{p}"));
    }
    if r == 0 {
        return Err("no rules".into());
    }
    let feasible = d.verdict == Verdict::Feasible;
    if feasible != d.feasible {
        return Err(format!("verdict {} but feasible = {}", d.verdict.as_str(), d.feasible));
    }
    for (i, rule) in d.rules.iter().enumerate() {
        let at = |what: &str| format!("rule {}: {what}", i + 1);
        if rule.index != i + 1 {
            return Err(at(&format!("index {}, expected {}", rule.index, i + 1)));
        }
        corners(rule, &d.premises, i).map_err(|e| at(&e))?;
        shape(&rule.a, n, n).map_err(|e| at(&format!("A {e}")))?;
        shape(&rule.b, n, m).map_err(|e| at(&format!("B {e}")))?;
        if let Some(c) = &rule.c {
            shape(&vec![c.clone()], 1, n).map_err(|e| at(&format!("c (one entry per state) {e}")))?;
        }
        if let Some(c) = &rule.continuous {
            let nc = n.saturating_sub(d.model.integral_outputs.len());
            shape(&c.a, nc, nc).map_err(|e| at(&format!("continuous A {e}")))?;
            shape(&c.b, nc, m).map_err(|e| at(&format!("continuous B {e}")))?;
        }
        match (&rule.k, feasible) {
            (Some(k), _) => shape(k, m, n).map_err(|e| at(&format!("K {e}")))?,
            (None, true) => return Err(at("K is missing from a feasible design")),
            (None, false) => {}
        }
    }
    if let Some(c) = &d.compensation {
        if c.rules.len() != r {
            return Err(format!("compensation has {} rules, expected {r}", c.rules.len()));
        }
        for g in &c.rules {
            shape(&g.gamma, m, c.external.len()).map_err(|e| format!("rule {}: Gamma {e}", g.index))?;
            if let Some(gm) = &g.g {
                shape(gm, n, c.external.len()).map_err(|e| format!("rule {}: G {e}", g.index))?;
            }
        }
    }
    if let Some(l) = &d.lyapunov {
        for (name, mat) in l {
            shape(mat, n, n).map_err(|e| format!("certificate {name} {e}"))?;
        }
    }
    Ok(())
}

/// The time axis agrees with itself and with the theorem: Theorems 4 and 5 are discrete,
/// Theorems 1 and 3 continuous (as the spec enforces); a discrete design has a finite
/// period > 0 and a discretization, a continuous one neither. Why: the period is what
/// generated code samples at, and a design relabelled continuous would be turned into a
/// continuous-time law.
fn time_axis(d: &DesignResult) -> Result<(), String> {
    use super::TimeKind;
    use crate::spec::Theorem;
    let discrete = d.time == TimeKind::Discrete;
    let needs_discrete = matches!(d.theorem, Theorem::KlugPdlf | Theorem::FengMpc);
    if discrete != needs_discrete {
        return Err(format!(
            "time is {}, but theorem {} is a {} condition",
            d.time.as_str(),
            d.theorem.as_str(),
            if needs_discrete {
                "discrete-time"
            } else {
                "continuous-time"
            }
        ));
    }
    match (discrete, d.period, d.discretization.is_some()) {
        (true, Some(t), true) if t.is_finite() && t > 0.0 => Ok(()),
        (false, None, false) => Ok(()),
        (true, _, _) => Err(format!(
            "time is discrete with period {:?} and discretization {}: expected a finite period > 0 and a discretization",
            d.period,
            d.discretization.map_or("null", |m| m.as_str())
        )),
        (false, _, _) => Err("time is continuous, but a period or discretization is stated".into()),
    }
}

/// `rows × cols` with finite entries, or what is wrong with it.
fn shape(mat: &Rows, rows: usize, cols: usize) -> Result<(), String> {
    let bad_row = mat.iter().position(|r| r.len() != cols);
    if mat.len() != rows || bad_row.is_some() {
        let got_cols = bad_row.map_or(mat.first().map_or(0, Vec::len), |i| mat[i].len());
        return Err(format!("is {}×{got_cols}, expected {rows}×{cols}", mat.len()));
    }
    if let Some((i, j)) = (0..rows)
        .flat_map(|i| (0..cols).map(move |j| (i, j)))
        .find(|&(i, j)| !mat[i][j].is_finite())
    {
        return Err(format!("entry ({}, {}) is not finite", i + 1, j + 1));
    }
    Ok(())
}

/// Rule `i`'s corner: each premise at the bound the rule order gives (the first premise
/// varies slowest, upper corner first; theory.md §1). Why: the corner is how a reader maps
/// a rule to its vertex, and a file whose corners disagree with its own order is corrupt.
fn corners(rule: &super::RuleResult, premises: &[super::PremiseInfo], i: usize) -> Result<(), String> {
    use crate::model::CornerSide;
    use crate::model::sector::corner_side;
    let p = premises.len();
    if rule.corner.len() != p || rule.corner_side.len() != p {
        return Err(format!(
            "corner names {} premises, expected the design's {p}",
            rule.corner.len().max(rule.corner_side.len())
        ));
    }
    for (j, pr) in premises.iter().enumerate() {
        let side = corner_side(i, j, p);
        let (bound, which) = match side {
            CornerSide::Hi => (pr.bounds[1], "upper"),
            CornerSide::Lo => (pr.bounds[0], "lower"),
        };
        if rule.corner_side.get(&pr.name) != Some(&side) || rule.corner.get(&pr.name) != Some(&bound) {
            return Err(format!(
                "corner of premise {}: expected its {which} bound {bound} (the first premise varies slowest, upper corner first)",
                pr.name
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_and_finite_entries() {
        assert!(shape(&vec![vec![1.0, 2.0]], 1, 2).is_ok());
        assert_eq!(shape(&vec![vec![1.0, 2.0]], 1, 3).unwrap_err(), "is 1×2, expected 1×3");
        assert_eq!(
            shape(&vec![vec![1.0], vec![1.0, 2.0]], 2, 1).unwrap_err(),
            "is 2×2, expected 2×1"
        );
        assert_eq!(
            shape(&vec![vec![f64::INFINITY]], 1, 1).unwrap_err(),
            "entry (1, 1) is not finite"
        );
        assert_eq!(shape(&vec![], 2, 2).unwrap_err(), "is 0×0, expected 2×2");
    }
}
