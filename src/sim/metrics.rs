//! Step-response and effort metrics of a run, computed from its recorded time series.
use super::controller::Controller;
use crate::spec::Scenario;
use indexmap::IndexMap;
use serde::Serialize;

/// The response of one output to one reference step.
#[derive(Debug, Clone, Serialize)]
pub struct StepMetrics {
    /// The output.
    pub signal: String,
    /// When the step happened (s).
    pub t_step: f64,
    /// Reference before the step.
    pub from: f64,
    /// Reference after the step.
    pub to: f64,
    /// Whether the output was within 2 % of the step of its previous reference when the
    /// step came; rise time and overshoot are only defined for a step from a settled output.
    pub settled_before: bool,
    /// 10 % → 90 % of the step; `None` if 90 % is never reached before the next step, or
    /// the output had not settled before the step.
    pub rise_time: Option<f64>,
    /// Peak beyond the target in the step's direction, % of the step size (0 if none);
    /// `None` if the output had not settled before the step.
    pub overshoot_pct: Option<f64>,
    /// Time after the step from which |y − r| stays within 2 % of the step; `None` if not
    /// settled before the next step (or the end).
    pub settling_time: Option<f64>,
    /// y − r at the end of the segment.
    pub final_error: f64,
}

/// The metrics of one run.
#[derive(Debug, Clone, Serialize, Default)]
pub struct RunMetrics {
    /// One entry per reference step.
    pub steps: Vec<StepMetrics>,
    /// ∫ |y − r| dt per referenced output.
    pub iae: IndexMap<String, f64>,
    /// max |commanded input| per input.
    pub peak_input: IndexMap<String, f64>,
    /// max |applied input| per input (after limits and the rotor chain).
    pub peak_applied_input: IndexMap<String, f64>,
    /// Largest rotor speed.
    pub max_rotor_speed: Option<f64>,
    /// Time with any premise of the design outside its bounds (validity region, theory.md §1).
    pub time_outside: IndexMap<String, f64>,
    /// First time a premise of the design left its bounds.
    pub first_outside: IndexMap<String, Option<f64>>,
    /// Time with an input limit, a rotor clamp or an MPC input bound active.
    pub saturation_time: f64,
    /// Time with at least one unrealizable (negative squared speed) rotor command clamped to 0,
    /// and the largest number of rotors clamped at once.
    pub rotor_clamp_time: f64,
    /// Most rotors clamped at once.
    pub max_rotors_clamped: usize,
    /// Online MPC fallbacks.
    pub mpc_fallbacks: usize,
}

/// Metrics of a run from its time series.
// Length: one pass per metric over the same columns; the step metrics need the whole segment.
pub fn compute(
    columns: &[String],
    rows: &[Vec<f64>],
    scenario: &Scenario,
    ctrls: &[Controller],
    rotors: Option<&[String]>,
) -> RunMetrics {
    let col = |name: &str| columns.iter().position(|c| c == name);
    let n = rows.len();
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    // Each sample stands for the interval up to the next one.
    let dt: Vec<f64> = (0..n).map(|i| if i + 1 < n { t[i + 1] - t[i] } else { 0.0 }).collect();
    // Time during which a 0/1 flag column is set.
    let time_flagged = |k: usize| -> f64 {
        (0..n)
            .filter(|&i| rows[i][k] > 0.5)
            .map(|i| dt[i])
            .fold(0.0, |a, b| a + b)
    };
    let mut m = RunMetrics::default();
    for r in &scenario.references {
        let (Some(yc), Some(rc)) = (col(&r.signal), col(&format!("ref.{}", r.signal))) else {
            continue;
        };
        let y: Vec<f64> = rows.iter().map(|row| row[yc]).collect();
        let rv: Vec<f64> = rows.iter().map(|row| row[rc]).collect();
        m.iae
            .insert(r.signal.clone(), (0..n).map(|i| (y[i] - rv[i]).abs() * dt[i]).sum());
        let mut prev = 0.0;
        for (k, &(ts, to)) in r.steps.iter().enumerate() {
            let from = prev;
            prev = to;
            let delta = to - from;
            if delta == 0.0 {
                continue;
            }
            let t_end = r.steps.get(k + 1).map_or(f64::INFINITY, |s| s.0);
            let idx: Vec<usize> = (0..n).filter(|&i| t[i] >= ts - 1e-12 && t[i] < t_end - 1e-12).collect();
            if idx.is_empty() {
                continue;
            }
            let progress = |i: usize| (y[i] - from) / delta;
            let band = 0.02 * delta.abs();
            // A step taken while the output still moves has no rise time or overshoot: the
            // 10 % crossing may have happened before the step.
            let before = (0..n).rev().find(|&i| t[i] < ts - 1e-12).unwrap_or(idx[0]);
            let settled_before = (y[before] - from).abs() <= band;
            let t10 = idx.iter().find(|&&i| progress(i) >= 0.1).map(|&i| t[i]);
            let t90 = idx.iter().find(|&&i| progress(i) >= 0.9).map(|&i| t[i]);
            let rise_time = match (t10, t90) {
                (Some(a), Some(b)) if settled_before => Some(b - a),
                _ => None,
            };
            let overshoot_pct =
                settled_before.then(|| idx.iter().map(|&i| (progress(i) - 1.0) * 100.0).fold(0.0, f64::max));
            let last_out = idx.iter().rposition(|&i| (y[i] - to).abs() > band);
            let settling_time = match last_out {
                None => Some(0.0),
                Some(p) if p + 1 < idx.len() => Some(t[idx[p + 1]] - ts),
                Some(_) => None,
            };
            let last = *idx.last().expect("non-empty");
            m.steps.push(StepMetrics {
                signal: r.signal.clone(),
                t_step: ts,
                from,
                to,
                settled_before,
                rise_time,
                overshoot_pct,
                settling_time,
                final_error: y[last] - to,
            });
        }
    }
    for c in columns.iter().filter(|c| c.starts_with("cmd.")) {
        let k = col(c).expect("listed");
        let peak = rows.iter().map(|r| r[k].abs()).fold(0.0, f64::max);
        let name = &c["cmd.".len()..];
        m.peak_input.insert(name.to_string(), peak);
        if let Some(a) = col(name) {
            let applied = rows.iter().map(|r| r[a].abs()).fold(0.0, f64::max);
            m.peak_applied_input.insert(name.to_string(), applied);
        }
    }
    if let Some(names) = rotors {
        let ks: Vec<usize> = names.iter().filter_map(|n| col(n)).collect();
        m.max_rotor_speed = Some(rows.iter().flat_map(|r| ks.iter().map(|&k| r[k])).fold(0.0, f64::max));
    }
    for c in ctrls {
        if let Some(k) = col(&format!("{}.outside", c.design)) {
            m.time_outside.insert(c.design.clone(), time_flagged(k));
            m.first_outside
                .insert(c.design.clone(), (0..n).find(|&i| rows[i][k] > 0.5).map(|i| t[i]));
        }
        m.mpc_fallbacks += c.stats.fallbacks;
    }
    if let Some(k) = col("rotors_clamped") {
        m.rotor_clamp_time = time_flagged(k);
        m.max_rotors_clamped = rows.iter().map(|r| r[k] as usize).max().unwrap_or(0);
    }
    if let Some(k) = col("saturated") {
        m.saturation_time = time_flagged(k);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{PlantChoice, Reference, Scenario};

    fn scenario(steps: Vec<(f64, f64)>) -> Scenario {
        Scenario {
            name: "s".into(),
            description: None,
            duration: 10.0,
            plant: PlantChoice::Subsystems(vec![0]),
            initial: vec![],
            references: vec![Reference {
                signal: "y".into(),
                steps,
            }],
            actuator: None,
            external: vec![],
            input_limits: vec![],
            feedforward: vec![],
            step: 1e-3,
            integration: Default::default(),
            output_step: 0.01,
            divergence: 1e3,
            anti_windup: false,
            measured_actuator: false,
            requirements: Default::default(),
            runs: vec![],
        }
    }

    #[test]
    fn first_order_step_metrics_match_closed_form() {
        // y = 1 − exp(−t/τ) after a unit step at 0: rise 10→90 % = τ ln 9, no overshoot,
        // 2 % settling τ ln 50, IAE = τ.
        let tau = 0.5;
        let cols: Vec<String> = ["t", "y", "ref.y"].iter().map(|s| s.to_string()).collect();
        let rows: Vec<Vec<f64>> = (0..=10000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                vec![t, 1.0 - (-t / tau).exp(), 1.0]
            })
            .collect();
        let m = compute(&cols, &rows, &scenario(vec![(0.0, 1.0)]), &[], None);
        let s = &m.steps[0];
        assert!((s.rise_time.unwrap() - tau * 9f64.ln()).abs() < 2e-3);
        assert_eq!(s.overshoot_pct, Some(0.0));
        assert!(s.settled_before);
        assert!((s.settling_time.unwrap() - tau * 50f64.ln()).abs() < 2e-3);
        assert!((m.iae["y"] - tau).abs() < 2e-3);
        assert!(s.final_error.abs() < 1e-8);
    }

    #[test]
    fn overshoot_and_unsettled_steps() {
        // A negative step with 30 % overshoot that never settles within 2 %.
        let cols: Vec<String> = ["t", "y", "ref.y"].iter().map(|s| s.to_string()).collect();
        let rows: Vec<Vec<f64>> = (0..=1000)
            .map(|i| {
                let t = i as f64 * 1e-2;
                let y = if t < 1.0 {
                    0.0
                } else {
                    -2.0 - 0.6 * ((t - 1.0) * 3.0).sin().abs()
                };
                vec![t, y, if t < 1.0 { 0.0 } else { -2.0 }]
            })
            .collect();
        let m = compute(&cols, &rows, &scenario(vec![(1.0, -2.0)]), &[], None);
        let s = &m.steps[0];
        let os = s.overshoot_pct.unwrap();
        assert!((os - 30.0).abs() < 0.1, "{os}");
        assert!(s.settling_time.is_none());
        assert_eq!(s.rise_time, Some(0.0));
    }

    #[test]
    fn a_step_from_an_output_that_has_not_settled_has_no_rise_time_or_overshoot() {
        // Unit step at 0, second step to 2 at t = 0.3 while y = 1 − e^{−t/0.5} is at 0.45.
        let cols: Vec<String> = ["t", "y", "ref.y"].iter().map(|s| s.to_string()).collect();
        let rows: Vec<Vec<f64>> = (0..=3000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let y = if t < 0.3 {
                    1.0 - (-t / 0.5).exp()
                } else {
                    2.0 - (2.0 - (1.0 - (-0.6f64).exp())) * (-(t - 0.3) / 0.5).exp()
                };
                vec![t, y, if t < 0.3 { 1.0 } else { 2.0 }]
            })
            .collect();
        let m = compute(&cols, &rows, &scenario(vec![(0.0, 1.0), (0.3, 2.0)]), &[], None);
        let second = &m.steps[1];
        assert!(!second.settled_before);
        assert_eq!((second.rise_time, second.overshoot_pct), (None, None));
        // Settling to the new target is still defined.
        assert!(second.settling_time.is_some());
        assert!(m.steps[0].settled_before);
    }
}
