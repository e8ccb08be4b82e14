//! The scenario's requirements checked on a run's time series and metrics: each names what
//! it checked and the value it found, so a failing CI gate says which output missed.
use super::metrics::RunMetrics;
use crate::spec::{Reference, Requirements, Scenario};
use serde::Serialize;

/// One requirement on one run.
#[derive(Debug, Clone, Serialize)]
pub struct RequirementCheck {
    /// What was required.
    pub requirement: String,
    /// Whether the run met it.
    pub passed: bool,
    /// What was found (the worst value, where and when).
    pub found: String,
}

/// The end times of an output's reference segments: just before each later step, and the end.
fn segment_ends(reference: Option<&Reference>, duration: f64) -> Vec<f64> {
    let mut ends: Vec<f64> = reference
        .map(|r| r.steps.iter().map(|s| s.0).filter(|&t| t > 0.0).collect())
        .unwrap_or_default();
    ends.push(duration + 1.0);
    ends
}

/// `|y − r|` on the last recorded sample before each segment end.
fn tolerance(
    y: &str,
    tol: f64,
    columns: &[String],
    rows: &[Vec<f64>],
    references: &[Reference],
    duration: f64,
) -> RequirementCheck {
    let requirement = format!("|{y} - ref| <= {tol} at the end of every reference segment");
    let (Some(yc), rc) = (
        columns.iter().position(|c| c == y),
        columns.iter().position(|c| *c == format!("ref.{y}")),
    ) else {
        return RequirementCheck {
            requirement,
            passed: false,
            found: format!("{y} is not recorded in this run"),
        };
    };
    let mut worst: Option<(f64, f64)> = None;
    for end in segment_ends(references.iter().find(|r| r.signal == y), duration) {
        let Some(row) = rows.iter().rev().find(|r| r[0] < end - 1e-9) else {
            continue;
        };
        let err = (row[yc] - rc.map_or(0.0, |k| row[k])).abs();
        if worst.is_none_or(|(e, _)| err.is_nan() || err > e) {
            worst = Some((err, row[0]));
        }
    }
    match worst {
        Some((err, t)) => RequirementCheck {
            requirement,
            passed: err <= tol,
            found: format!("worst |error| {err:.4e} at t = {t:.3} s"),
        },
        None => RequirementCheck {
            requirement,
            passed: false,
            found: "no sample before the segment ends".into(),
        },
    }
}

/// Every requirement of `req` on one run.
pub fn check(
    req: &Requirements,
    columns: &[String],
    rows: &[Vec<f64>],
    metrics: &RunMetrics,
    references: &[Reference],
    duration: f64,
) -> Vec<RequirementCheck> {
    let mut out: Vec<RequirementCheck> = req
        .tolerances
        .iter()
        .map(|(y, tol)| tolerance(y, *tol, columns, rows, references, duration))
        .collect();
    if req.settle {
        for s in &metrics.steps {
            out.push(RequirementCheck {
                requirement: format!(
                    "{} step at t = {} s settles to 2 % before the next step",
                    s.signal, s.t_step
                ),
                passed: s.settling_time.is_some(),
                found: match s.settling_time {
                    Some(t) => format!("settled after {t:.3} s"),
                    None => format!("not settled (final error {:.4e})", s.final_error),
                },
            });
        }
    }
    if let Some(max) = req.max_saturation {
        out.push(RequirementCheck {
            requirement: format!("saturated at most {max} s"),
            passed: metrics.saturation_time <= max,
            found: format!("saturated {:.3} s", metrics.saturation_time),
        });
    }
    out
}

/// The scenario's own requirements on one run.
pub fn of_scenario(
    scenario: &Scenario,
    columns: &[String],
    rows: &[Vec<f64>],
    metrics: &RunMetrics,
) -> Vec<RequirementCheck> {
    check(
        &scenario.requirements,
        columns,
        rows,
        metrics,
        &scenario.references,
        scenario.duration,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y follows a unit step at t = 1 with a first-order lag (τ = 0.5) until t = 4.
    fn series() -> (Vec<String>, Vec<Vec<f64>>, Vec<Reference>) {
        let cols = ["t", "y", "ref.y"].map(String::from).to_vec();
        let rows = (0..=400)
            .map(|i| {
                let t = i as f64 * 0.01;
                let (y, r) = if t < 1.0 {
                    (0.0, 0.0)
                } else {
                    (1.0 - (-(t - 1.0) / 0.5).exp(), 1.0)
                };
                vec![t, y, r]
            })
            .collect();
        let refs = vec![Reference {
            signal: "y".into(),
            steps: vec![(1.0, 1.0)],
        }];
        (cols, rows, refs)
    }

    #[test]
    fn tolerances_are_checked_at_the_segment_ends() {
        let (cols, rows, refs) = series();
        // At t = 4: |error| = exp(−6) = 2.48e-3.
        let req = |tol| Requirements {
            tolerances: vec![("y".into(), tol)],
            ..Default::default()
        };
        let m = RunMetrics::default();
        assert!(check(&req(3e-3), &cols, &rows, &m, &refs, 4.0)[0].passed);
        let miss = &check(&req(2e-3), &cols, &rows, &m, &refs, 4.0)[0];
        assert!(
            !miss.passed && miss.found.contains("2.4788e-3") && miss.found.contains("t = 4.000"),
            "{miss:?}"
        );
        // An output that is not recorded fails, naming it.
        let none = Requirements {
            tolerances: vec![("q".into(), 1.0)],
            ..Default::default()
        };
        assert!(!check(&none, &cols, &rows, &m, &refs, 4.0)[0].passed);
    }

    #[test]
    fn saturation_budget_and_merge() {
        let (cols, rows, refs) = series();
        let m = RunMetrics {
            saturation_time: 0.3,
            ..Default::default()
        };
        let mut req = Requirements {
            max_saturation: Some(0.5),
            tolerances: vec![("y".into(), 1.0)],
            ..Default::default()
        };
        assert!(check(&req, &cols, &rows, &m, &refs, 4.0).iter().all(|c| c.passed));
        req.merge(&Requirements {
            max_saturation: Some(0.1),
            tolerances: vec![("y".into(), 1e-6)],
            settle: true,
        });
        assert_eq!(req.tolerances, vec![("y".to_string(), 1e-6)]);
        let checks = check(&req, &cols, &rows, &m, &refs, 4.0);
        assert!(checks.iter().filter(|c| !c.passed).count() == 2, "{checks:?}");
    }
}
