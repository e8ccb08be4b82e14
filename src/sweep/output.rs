//! A sweep as CSV, a text table and an SVG plot.
use super::{SweepPoint, SweepResult};
use crate::error::{Result, TsfcError};
use crate::theorems::analysis::AnalysisVerdict;

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.6}"))
}

/// The sweep as CSV (one line per point).
pub fn csv(r: &SweepResult) -> String {
    let mut s = String::from(
        "index,t_design,t_actual,design,rho_local,rho_cross,cqlf,pdlf,verdict,sim_diverged_at,sim_iae,sim_final_max_error\n",
    );
    for p in &r.points {
        let sim = p.simulation.as_ref();
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            p.index,
            p.t_design,
            p.t_actual,
            p.design_verdict.as_str(),
            opt(p.rho_local),
            opt(p.rho_cross),
            p.cqlf.map_or("-", |v| v.as_str()),
            p.pdlf.map_or("-", |v| v.as_str()),
            p.verdict.as_str(),
            sim.and_then(|x| x.diverged_at).map_or(String::new(), |t| t.to_string()),
            sim.map_or(String::new(), |x| x.iae.to_string()),
            sim.map_or(String::new(), |x| x.final_max_error.to_string())
        );
    }
    s
}

/// The sweep as a text table.
pub fn table(r: &SweepResult) -> String {
    let mut s = format!(
        "{:>9} {:>9} {:>13} {:>10} {:>10} {:>13} {:>13}  {}\n",
        "T_d", "T_a", "design", "rho_local", "rho_cross", "CQLF", "PDLF", "verdict"
    );
    for p in &r.points {
        s += &format!(
            "{:>9.4} {:>9.4} {:>13} {:>10} {:>10} {:>13} {:>13}  {}\n",
            p.t_design,
            p.t_actual,
            p.design_verdict.as_str(),
            opt(p.rho_local),
            opt(p.rho_cross),
            p.cqlf.map_or("-", |v| v.as_str()),
            p.pdlf.map_or("-", |v| if v == AnalysisVerdict::Certified {
                "certified"
            } else {
                v.as_str()
            }),
            p.verdict.as_str()
        );
        if let Some(x) = &p.simulation {
            s += &format!(
                "{:>20}simulated '{}' run '{}': {}; IAE {:.4}, max |y - r| in the last 10 % {:.3e}, saturated {:.2} s\n",
                "",
                x.scenario,
                x.run,
                x.diverged_at
                    .map_or("bounded".to_string(), |t| format!("DIVERGED at {t:.3} s")),
                x.iae,
                x.final_max_error,
                x.saturation_time
            );
        }
    }
    s
}

/// SVG: spectral radius vs T_d (one actual period) or a heatmap of rho_local over (T_d, T_a).
// Length: two plotters chart builders (line plot or heatmap), each a straight sequence of calls.
pub fn svg(r: &SweepResult) -> Result<String> {
    use plotters::prelude::*;
    let mut out = String::new();
    let err = |e: String| TsfcError::Internal(format!("plotting failed: {e}"));
    {
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let c = &r.config;
        let (tmin, tmax) = (c.design_periods[0], *c.design_periods.last().expect("non-empty"));
        let pad = if tmax > tmin {
            0.02 * (tmax - tmin)
        } else {
            0.01 * tmin.max(1e-3)
        };
        let title = format!(
            "{}: gains from T_d evaluated at T_a ({}{})",
            c.design,
            c.evaluation.as_str(),
            c.actuator
                .map(|a| format!(", actuator lag {} s", a.lag))
                .unwrap_or_default()
        );
        if c.actual_periods.len() == 1 {
            let rho_max = r
                .points
                .iter()
                .flat_map(|p| [p.rho_cross, p.rho_local])
                .flatten()
                .fold(1.2f64, f64::max)
                * 1.05;
            let mut chart = ChartBuilder::on(&root)
                .caption(&title, ("sans-serif", 18))
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d((tmin - pad)..(tmax + pad), 0.0..rho_max)
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc("design period T_d [s]")
                .y_desc("spectral radius")
                .draw()
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series(LineSeries::new(
                    vec![(tmin - pad, 1.0), (tmax + pad, 1.0)],
                    RED.stroke_width(2),
                ))
                .map_err(|e| err(e.to_string()))?
                .label("rho = 1")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
            let series = |f: fn(&SweepPoint) -> Option<f64>| -> Vec<(f64, f64)> {
                r.points.iter().filter_map(|p| f(p).map(|v| (p.t_design, v))).collect()
            };
            chart
                .draw_series(LineSeries::new(series(|p| p.rho_local), BLUE.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?
                .label("rho local (A_i - B_i K_i)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
            chart
                .draw_series(LineSeries::new(series(|p| p.rho_cross), GREEN.stroke_width(1)))
                .map_err(|e| err(e.to_string()))?
                .label("rho cross (A_i - B_i K_j)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(e.to_string()))?;
        } else {
            let (amin, amax) = (c.actual_periods[0], *c.actual_periods.last().expect("non-empty"));
            let dx = if c.design_periods.len() > 1 {
                c.design_periods[1] - c.design_periods[0]
            } else {
                pad * 2.0
            };
            let dy = if c.actual_periods.len() > 1 {
                c.actual_periods[1] - c.actual_periods[0]
            } else {
                0.01 * amin
            };
            let mut chart = ChartBuilder::on(&root)
                .caption(format!("{title}: rho_local (red: >= 1)"), ("sans-serif", 18))
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(
                    (tmin - dx / 2.0)..(tmax + dx / 2.0),
                    (amin - dy / 2.0)..(amax + dy / 2.0),
                )
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc("design period T_d [s]")
                .y_desc("actual period T_a [s]")
                .draw()
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series(r.points.iter().map(|p| {
                    let color = match p.rho_local {
                        None => RGBColor(200, 200, 200),
                        Some(v) if v >= 1.0 => RGBColor(220, 40, 40),
                        Some(v) => {
                            let s = (v.clamp(0.0, 1.0) * 200.0) as u8;
                            RGBColor(s, s, 255)
                        }
                    };
                    Rectangle::new(
                        [
                            (p.t_design - dx / 2.0, p.t_actual - dy / 2.0),
                            (p.t_design + dx / 2.0, p.t_actual + dy / 2.0),
                        ],
                        color.filled(),
                    )
                }))
                .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(out)
}
