//! A sweep as CSV, a text table and an SVG plot.
use super::{PointVerdict, SweepPoint, SweepResult};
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

/// SVG: spectral radius vs T_d (one actual period) or a heatmap of the verdicts over (T_d, T_a).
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
            heatmap(r, &root, &title, pad).map_err(err)?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(out)
}

/// Heatmap colours of the verdicts other than stable (stable points use [`rho_blue`]).
const UNSTABLE: plotters::style::RGBColor = plotters::style::RGBColor(220, 40, 40);
const INCONCLUSIVE: plotters::style::RGBColor = plotters::style::RGBColor(240, 170, 40);
const NO_DESIGN: plotters::style::RGBColor = plotters::style::RGBColor(200, 200, 200);

/// The colour of a heatmap cell: the verdict first (a stable point is never drawn like an
/// inconclusive one), then, for stable points, rho_local on a blue scale (darker = smaller).
fn cell_colour(p: &SweepPoint) -> plotters::style::RGBColor {
    match (p.verdict, p.rho_local) {
        (PointVerdict::Unstable, _) => UNSTABLE,
        (PointVerdict::Inconclusive, _) => INCONCLUSIVE,
        (PointVerdict::NoDesign, _) | (_, None) => NO_DESIGN,
        (PointVerdict::Stable, Some(v)) => rho_blue(v),
    }
}

/// rho in [0, 1] on the stable points' scale.
fn rho_blue(v: f64) -> plotters::style::RGBColor {
    let s = (v.clamp(0.0, 1.0) * 200.0) as u8;
    plotters::style::RGBColor(s, s, 255)
}

/// The (T_d, T_a) heatmap beside its colour bar (rho_local of stable points) and the verdict
/// legend.
fn heatmap<DB: plotters::prelude::DrawingBackend>(
    r: &SweepResult,
    root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    pad: f64,
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let c = &r.config;
    let (tmin, tmax) = (c.design_periods[0], *c.design_periods.last().expect("non-empty"));
    let (amin, amax) = (c.actual_periods[0], *c.actual_periods.last().expect("non-empty"));
    let step = |v: &[f64], fallback: f64| if v.len() > 1 { v[1] - v[0] } else { fallback };
    let (dx, dy) = (step(&c.design_periods, pad * 2.0), step(&c.actual_periods, 0.01 * amin));
    let (plot, side) = root.split_horizontally(740);
    let mut chart = ChartBuilder::on(&plot)
        .caption(format!("{title}: verdict per point"), ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(
            (tmin - dx / 2.0)..(tmax + dx / 2.0),
            (amin - dy / 2.0)..(amax + dy / 2.0),
        )
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("design period T_d [s]")
        .y_desc("actual period T_a [s]")
        .draw()
        .map_err(e)?;
    chart
        .draw_series(r.points.iter().map(|p| {
            let corners = [
                (p.t_design - dx / 2.0, p.t_actual - dy / 2.0),
                (p.t_design + dx / 2.0, p.t_actual + dy / 2.0),
            ];
            Rectangle::new(corners, cell_colour(p).filled())
        }))
        .map_err(e)?;
    colour_bar(&side).map_err(e)
}

/// rho_local from 0 (bottom) to 1 (top) for stable points, then one box per other verdict.
fn colour_bar<DB: plotters::prelude::DrawingBackend>(
    side: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
) -> std::result::Result<(), plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>> {
    use plotters::prelude::*;
    let font = ("sans-serif", 13);
    let (x0, top, height) = (10, 60, 260);
    side.draw(&Text::new("stable: rho_local", (x0, top - 20), font))?;
    for k in 0..height {
        let v = 1.0 - k as f64 / height as f64;
        side.draw(&Rectangle::new(
            [(x0, top + k), (x0 + 24, top + k + 1)],
            rho_blue(v).filled(),
        ))?;
    }
    side.draw(&Rectangle::new([(x0, top), (x0 + 24, top + height)], BLACK))?;
    for (v, label) in [(1.0, "1.0"), (0.5, "0.5"), (0.0, "0.0")] {
        let y = top + ((1.0 - v) * height as f64) as i32;
        side.draw(&Text::new(label, (x0 + 30, y - 6), font))?;
    }
    let others = [
        (UNSTABLE, "unstable (rho >= 1)"),
        (INCONCLUSIVE, "inconclusive"),
        (NO_DESIGN, "no design"),
    ];
    for (i, (colour, label)) in others.iter().enumerate() {
        let y = top + height + 30 + 24 * i as i32;
        side.draw(&Rectangle::new([(x0, y), (x0 + 24, y + 16)], colour.filled()))?;
        side.draw(&Text::new(*label, (x0 + 30, y + 2), font))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::Verdict;

    fn point(index: usize, t_design: f64, t_actual: f64, verdict: PointVerdict, rho: Option<f64>) -> SweepPoint {
        SweepPoint {
            index,
            t_design,
            t_actual,
            design_verdict: Verdict::Feasible,
            rho_local: rho,
            rho_cross: rho,
            cqlf: None,
            pdlf: None,
            verdict,
            simulation: None,
        }
    }

    /// Each verdict has its own colour (an inconclusive point is never drawn as stable), and
    /// the colour bar and verdict legend are drawn beside the map.
    #[test]
    fn the_heatmap_colours_each_verdict_and_has_a_colour_bar() {
        let config = crate::sweep::SweepConfig {
            design: "d".into(),
            design_periods: vec![0.01, 0.02],
            actual_periods: vec![0.01, 0.02],
            evaluation: crate::spec::Discretization::Zoh,
            actuator: None,
            simulate: None,
        };
        let points = vec![
            point(0, 0.01, 0.01, PointVerdict::Stable, Some(0.5)),
            point(1, 0.01, 0.02, PointVerdict::Unstable, Some(1.2)),
            point(2, 0.02, 0.01, PointVerdict::Inconclusive, Some(0.9)),
            point(3, 0.02, 0.02, PointVerdict::NoDesign, None),
        ];
        let svg = svg(&SweepResult::new("s.toml".into(), config, None, 4, points)).unwrap();
        let fill = |c: plotters::style::RGBColor| format!("fill=\"#{:02X}{:02X}{:02X}\"", c.0, c.1, c.2);
        let stable = fill(rho_blue(0.5));
        for colour in [&stable, "fill=\"#DC2828\"", "fill=\"#F0AA28\"", "fill=\"#C8C8C8\""] {
            assert!(svg.contains(colour), "no cell or legend filled {colour}");
        }
        for label in [
            "stable: rho_local",
            "unstable (rho &gt;= 1)",
            "inconclusive",
            "no design",
        ] {
            assert!(svg.contains(label), "legend lacks '{label}'");
        }
    }
}
