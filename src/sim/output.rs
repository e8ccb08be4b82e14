//! Simulation outputs: CSV time series, the metrics table (text and CSV), summary JSON and
//! SVG plots (tracking with references, inputs, rotor speeds, memberships; runs overlaid).
use super::{RunOutput, SimReport};
use crate::error::{Result, TsfcError};
use crate::io::write_files_atomic;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.prec$}"))
}

/// The time series as CSV (NaN as an empty field).
pub fn csv(run: &RunOutput) -> String {
    let mut s = run.columns.join(",");
    s.push('\n');
    for row in &run.rows {
        let line: Vec<String> = row
            .iter()
            .map(|v| if v.is_nan() { String::new() } else { format!("{v}") })
            .collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// One line per run × output step, plus per-run effort and validity lines.
pub fn metrics_table(r: &SimReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scenario '{}' on plant '{}' ({} s){}",
        r.scenario,
        r.plant,
        r.duration,
        r.description.as_ref().map(|d| format!(": {d}")).unwrap_or_default()
    );
    if r.runs.iter().all(|run| run.metrics.steps.is_empty()) {
        s += "no reference steps: no step metrics (rise, overshoot, settling, IAE)\n";
    } else {
        let _ = writeln!(
            s,
            "{:<14} {:<8} {:>6} {:>8} {:>8} {:>9} {:>9} {:>10} {:>10}",
            "run", "output", "t_step", "step_to", "rise_s", "overshoot", "settle_s", "final_err", "IAE"
        );
    }
    let mut unsettled = false;
    for run in &r.runs {
        for st in &run.metrics.steps {
            unsettled |= !st.settled_before;
            let (rise, overshoot) = if st.settled_before {
                (
                    fmt_opt(st.rise_time, 3),
                    st.overshoot_pct.map_or("-".into(), |o| format!("{o:.1}%")),
                )
            } else {
                ("*".to_string(), "*".to_string())
            };
            let _ = writeln!(
                s,
                "{:<14} {:<8} {:>6.2} {:>8.3} {:>8} {:>9} {:>9} {:>10.2e} {:>10.4}",
                run.label,
                st.signal,
                st.t_step,
                st.to,
                rise,
                overshoot,
                fmt_opt(st.settling_time, 3),
                st.final_error,
                run.metrics.iae.get(&st.signal).copied().unwrap_or(f64::NAN)
            );
        }
    }
    if unsettled {
        s += "* not settled before the step (output not within 2 % of the step of its previous reference): no rise time or overshoot\n";
    }
    for run in &r.runs {
        s += &run_lines(r, run);
    }
    s
}

/// A run's outcome, peaks, per-controller lines and requirement checks.
fn run_lines(r: &SimReport, run: &super::RunOutput) -> String {
    let mut s = String::new();
    let peaks: Vec<String> = run
        .metrics
        .peak_input
        .iter()
        .map(|(k, v)| match run.metrics.peak_applied_input.get(k) {
            Some(a) => format!("{k} {v:.3} commanded, {a:.3} applied"),
            None => format!("{k} {v:.3} commanded"),
        })
        .collect();
    let _ = writeln!(
        s,
        "{}: {}; peak |input| {}{}; saturated {:.2} s{}",
        run.label,
        match run.diverged_at {
            Some(t) => format!("DIVERGED at t = {t:.3} s"),
            None => "bounded".to_string(),
        },
        peaks.join(", "),
        run.metrics
            .max_rotor_speed
            .map(|w| format!("; max rotor speed {w:.1} rad/s"))
            .unwrap_or_default(),
        run.metrics.saturation_time,
        if run.metrics.max_rotor_speed.is_some() {
            format!(
                " (unrealizable rotor commands clamped at 0 for {:.2} s, up to {} rotors at once)",
                run.metrics.rotor_clamp_time, run.metrics.max_rotors_clamped
            )
        } else {
            String::new()
        }
    );
    for c in &run.controllers {
        let out = run.metrics.time_outside.get(&c.design).copied().unwrap_or(0.0);
        let first = run.metrics.first_outside.get(&c.design).copied().flatten();
        let mut line = format!(
            "  {} ({}, {} rules{}): outside the premise bounds {:.2} s of {} s{}",
            c.design,
            c.theorem.as_str(),
            c.rules,
            c.period
                .map(|p| format!(", T = {p} s"))
                .unwrap_or_else(|| ", continuous".into()),
            out,
            r.duration,
            first.map(|t| format!(" (first at {t:.2} s)")).unwrap_or_default()
        );
        if c.online {
            let _ = write!(
                line,
                "; online MPC {} solves, median {} ms, max {} ms, median {} iterations ({} in all), {} re-solved by Clarabel, {} fallbacks",
                c.mpc_solves,
                fmt_opt(c.mpc_solve_time_median_s.map(|v| v * 1e3), 2),
                fmt_opt(c.mpc_solve_time_max_s.map(|v| v * 1e3), 2),
                c.mpc_iterations_median.map_or("-".into(), |v| v.to_string()),
                c.mpc_iterations_total,
                c.mpc_retries,
                c.mpc_fallbacks
            );
        }
        let _ = writeln!(s, "{line}");
    }
    for c in &run.requirements {
        let _ = writeln!(
            s,
            "  requirement {}: {} ({})",
            if c.passed { "met" } else { "MISSED" },
            c.requirement,
            c.found
        );
    }
    s
}

/// The metrics of every run as CSV.
pub fn metrics_csv(r: &SimReport) -> String {
    let mut s = String::from(
        "run,output,t_step,from,to,settled_before,rise_time,overshoot_pct,settling_time,final_error,iae\n",
    );
    for run in &r.runs {
        for st in &run.metrics.steps {
            let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{}",
                run.label,
                st.signal,
                st.t_step,
                st.from,
                st.to,
                st.settled_before,
                o(st.rise_time),
                o(st.overshoot_pct),
                o(st.settling_time),
                st.final_error,
                run.metrics.iae.get(&st.signal).copied().unwrap_or(f64::NAN)
            );
        }
    }
    s
}

const COLORS: [plotters::style::RGBColor; 6] = [
    plotters::style::RGBColor(31, 119, 180),
    plotters::style::RGBColor(214, 39, 40),
    plotters::style::RGBColor(44, 160, 44),
    plotters::style::RGBColor(148, 103, 189),
    plotters::style::RGBColor(255, 127, 14),
    plotters::style::RGBColor(23, 190, 207),
];

/// One panel of a stacked plot: labelled lines, an optional reference drawn dashed in black.
struct Panel {
    caption: String,
    /// The y axis's label (the signal, or what the values are).
    y_label: String,
    series: Vec<(String, Vec<(f64, f64)>)>,
    reference: Option<Vec<(f64, f64)>>,
    /// Fixed y range; `None`: fitted to the data with 5 % padding.
    y_range: Option<(f64, f64)>,
    line_width: u32,
    /// Width of the y tick labels (fixed-range panels have short ones).
    y_label_area: u32,
    /// Series drawn thin and dashed in the colour of the solid series of the same index
    /// (applied next to commanded inputs).
    dashed: Vec<(String, Vec<(f64, f64)>)>,
    /// Horizontal limit lines (input clamps), drawn dotted in grey.
    limits: Vec<f64>,
}

/// `(t, value)` of a time-series column, non-finite samples left out.
fn column_points(run: &RunOutput, column: &str) -> Option<Vec<(f64, f64)>> {
    let k = run.columns.iter().position(|c| c == column)?;
    Some(
        run.rows
            .iter()
            .filter(|row| row[k].is_finite())
            .map(|row| (row[0], row[k]))
            .collect(),
    )
}

/// Pixels right of each panel's plot for its legend.
const LEGEND_WIDTH: u32 = 190;

/// The legend in the strip right of a panel's plot: a line sample (dashed or solid) and the
/// label of each series.
fn draw_legend<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(String, plotters::style::RGBColor, bool)],
) -> std::result::Result<(), plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>> {
    use plotters::prelude::*;
    let x0 = area.dim_in_pixel().0 as i32 - LEGEND_WIDTH as i32 + 12;
    for (i, (label, color, dashed)) in entries.iter().enumerate() {
        let y = 40 + 18 * i as i32;
        let sample = if *dashed {
            vec![((x0, y), (x0 + 8, y)), ((x0 + 14, y), (x0 + 22, y))]
        } else {
            vec![((x0, y), (x0 + 22, y))]
        };
        for (a, b) in sample {
            area.draw(&PathElement::new(vec![a, b], color.stroke_width(2)))?;
        }
        area.draw(&Text::new(label.as_str(), (x0 + 28, y - 6), ("sans-serif", 12)))?;
    }
    Ok(())
}

/// The panels stacked under one title, sharing the time axis `0..duration`.
fn stacked_svg(title: &str, duration: f64, panels: &[Panel]) -> Result<String> {
    use plotters::prelude::*;
    let err = |e: String| TsfcError::Internal(format!("plotting failed: {e}"));
    let mut out = String::new();
    {
        let n = panels.len().max(1);
        let root = SVGBackend::with_string(&mut out, (1000, 60 + 220 * n as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(|e| err(e.to_string()))?;
        for (area, panel) in root.split_evenly((n, 1)).iter().zip(panels) {
            let (lo, hi) = panel.y_range.unwrap_or_else(|| {
                let values = panel
                    .series
                    .iter()
                    .flat_map(|(_, pts)| pts)
                    .chain(panel.reference.iter().flatten())
                    .map(|p| p.1);
                let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
                let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (-1.0, 1.0) };
                let pad = if hi > lo {
                    0.05 * (hi - lo)
                } else {
                    0.5 * lo.abs().max(1.0)
                };
                (lo - pad, hi + pad)
            });
            // The legend goes in a strip right of the plot, where it cannot hide data.
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.caption, ("sans-serif", 15))
                .margin(8)
                .margin_right(LEGEND_WIDTH)
                .x_label_area_size(30)
                .y_label_area_size(panel.y_label_area + 18)
                .build_cartesian_2d(0.0..duration, lo..hi)
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc("t [s]")
                .y_desc(panel.y_label.as_str())
                .draw()
                .map_err(|e| err(e.to_string()))?;
            // (label, colour, dashed) of every series, for the legend beside the plot
            let mut legend: Vec<(String, RGBColor, bool)> = Vec::new();
            if let Some(rp) = &panel.reference {
                chart
                    .draw_series(DashedLineSeries::new(rp.iter().copied(), 6, 4, BLACK.stroke_width(1)))
                    .map_err(|e| err(e.to_string()))?;
                legend.push(("reference".into(), BLACK, true));
            }
            let grey = RGBColor(120, 120, 120);
            for &l in &panel.limits {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(0.0, l), (duration, l)],
                        2,
                        3,
                        grey.stroke_width(1),
                    ))
                    .map_err(|e| err(e.to_string()))?;
            }
            if !panel.limits.is_empty() {
                legend.push(("limit".into(), grey, true));
            }
            for (i, (label, pts)) in panel.dashed.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                chart
                    .draw_series(DashedLineSeries::new(pts.iter().copied(), 5, 3, color.stroke_width(1)))
                    .map_err(|e| err(e.to_string()))?;
                legend.push((label.clone(), color, true));
            }
            for (i, (label, pts)) in panel.series.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().copied(),
                        color.stroke_width(panel.line_width),
                    ))
                    .map_err(|e| err(e.to_string()))?;
                legend.push((label.clone(), color, false));
            }
            draw_legend(area, &legend).map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(out)
}

/// One panel per `(title, column, reference column)`; every run's column overlaid.
fn panels_svg(r: &SimReport, title: &str, panels: &[(String, String, Option<String>)]) -> Result<String> {
    let panels: Vec<Panel> = panels
        .iter()
        .map(|(caption, column, reference)| Panel {
            caption: caption.clone(),
            y_label: column.clone(),
            series: r
                .runs
                .iter()
                .filter_map(|run| Some((run.label.clone(), column_points(run, column)?)))
                .collect(),
            reference: reference.as_ref().and_then(|rc| column_points(r.runs.first()?, rc)),
            y_range: None,
            line_width: 2,
            y_label_area: 60,
            dashed: Vec::new(),
            limits: Vec::new(),
        })
        .collect();
    stacked_svg(title, r.duration, &panels)
}

/// One panel per input: every run's commanded input (solid), its applied input after the
/// limits and the rotor chain (dashed, same colour), and the scenario's limits (dotted).
fn inputs_svg(r: &SimReport, inputs: &[&str]) -> Result<String> {
    let panels: Vec<Panel> = inputs
        .iter()
        .map(|u| Panel {
            caption: format!("{u}: commanded (solid), applied (dashed)"),
            y_label: u.to_string(),
            series: r
                .runs
                .iter()
                .filter_map(|run| {
                    Some((
                        format!("{} commanded", run.label),
                        column_points(run, &format!("cmd.{u}"))?,
                    ))
                })
                .collect(),
            reference: None,
            y_range: None,
            line_width: 2,
            y_label_area: 60,
            dashed: r
                .runs
                .iter()
                .filter_map(|run| Some((format!("{} applied", run.label), column_points(run, u)?)))
                .collect(),
            limits: r.input_limits.get(*u).map_or(Vec::new(), |l| l.to_vec()),
        })
        .collect();
    stacked_svg(&format!("{}: inputs", r.scenario), r.duration, &panels)
}

/// Memberships of every controller of one run (one panel per controller, one line per rule).
fn memberships_svg(r: &SimReport, run: &RunOutput) -> Result<String> {
    let panels: Vec<Panel> = run
        .controllers
        .iter()
        .map(|c| Panel {
            caption: c.design.clone(),
            y_label: "h_i".into(),
            series: (1..=c.rules)
                .filter_map(|i| Some((format!("h{i}"), column_points(run, &format!("{}.h{i}", c.design))?)))
                .collect(),
            reference: None,
            y_range: Some((-0.05, 1.05)),
            line_width: 1,
            y_label_area: 50,
            dashed: Vec::new(),
            limits: Vec::new(),
        })
        .collect();
    stacked_svg(
        &format!("{}: memberships h_i (clamped premises)", run.label),
        r.duration,
        &panels,
    )
}

fn safe(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The chosen signals (any recorded column), one panel each, every run overlaid, with the
/// signal's reference dashed where it has one.
fn signals_svg(r: &SimReport, signals: &[String]) -> Result<String> {
    let panels: Vec<(String, String, Option<String>)> = signals
        .iter()
        .map(|s| {
            let reference = format!("ref.{s}");
            let has_ref = r.runs.iter().any(|run| run.columns.contains(&reference));
            let caption = if has_ref {
                format!("{s} (dashed: reference)")
            } else {
                s.clone()
            };
            (caption, s.clone(), has_ref.then_some(reference))
        })
        .collect();
    panels_svg(r, &format!("{}: chosen signals", r.scenario), &panels)
}

/// The first of `signals` that no run recorded, with the columns that were recorded.
pub fn unrecorded_signal<'a>(r: &SimReport, signals: &'a [String]) -> Option<(&'a str, Vec<String>)> {
    let missing = signals
        .iter()
        .find(|s| !r.runs.iter().any(|run| run.columns.contains(s)))?;
    let recorded = r.runs.first().map_or(Vec::new(), |run| run.columns[1..].to_vec());
    Some((missing.as_str(), recorded))
}

/// Writes everything into `dir` as one set (`io::write_files_atomic`); returns the files.
/// `signals` (may be empty) adds `signals.svg`, one panel per chosen recorded column.
pub fn write_all(r: &SimReport, dir: &Path, signals: &[String]) -> Result<Vec<PathBuf>> {
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    let mut put = |name: String, bytes: &[u8]| -> Result<()> {
        files.push((name, bytes.to_vec()));
        Ok(())
    };
    for run in &r.runs {
        put(format!("timeseries_{}.csv", safe(&run.label)), csv(run).as_bytes())?;
    }
    put("metrics.txt".into(), metrics_table(r).as_bytes())?;
    put("metrics.csv".into(), metrics_csv(r).as_bytes())?;
    let json = serde_json::to_string_pretty(r).map_err(|e| TsfcError::Internal(e.to_string()))?;
    put("summary.json".into(), json.as_bytes())?;
    let first = r.runs.first().expect("a scenario has runs");
    let tracking: Vec<(String, String, Option<String>)> = r
        .references
        .iter()
        .map(|s| (format!("{s} (dashed: reference)"), s.clone(), Some(format!("ref.{s}"))))
        .collect();
    if !tracking.is_empty() {
        put(
            "tracking.svg".into(),
            panels_svg(r, &format!("{}: tracking", r.scenario), &tracking)?.as_bytes(),
        )?;
    }
    if tracking.is_empty() {
        // A regulation scenario (no references): the plant states instead.
        let states: Vec<(String, String, Option<String>)> =
            r.states.iter().map(|x| (x.clone(), x.clone(), None)).collect();
        put(
            "states.svg".into(),
            panels_svg(r, &format!("{}: states", r.scenario), &states)?.as_bytes(),
        )?;
    }
    let inputs: Vec<&str> = first.columns.iter().filter_map(|c| c.strip_prefix("cmd.")).collect();
    put("inputs.svg".into(), inputs_svg(r, &inputs)?.as_bytes())?;
    let rotors: Vec<(String, String, Option<String>)> = first
        .columns
        .iter()
        .filter_map(|c| c.strip_suffix("_cmd"))
        .map(|n| (format!("{n} actual speed [rad/s]"), n.to_string(), None))
        .collect();
    if !rotors.is_empty() {
        put(
            "rotors.svg".into(),
            panels_svg(r, &format!("{}: rotor speeds", r.scenario), &rotors)?.as_bytes(),
        )?;
    }
    if !signals.is_empty() {
        put("signals.svg".into(), signals_svg(r, signals)?.as_bytes())?;
    }
    for run in &r.runs {
        put(
            format!("memberships_{}.svg", safe(&run.label)),
            memberships_svg(r, run)?.as_bytes(),
        )?;
    }
    let set: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (n.as_str(), b.as_slice())).collect();
    write_files_atomic(dir, &set)?;
    Ok(files.iter().map(|(n, _)| dir.join(n)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The y axis names its signal, and the legend sits in the strip right of the plot
    /// (x beyond the plotting area), where it cannot hide data.
    #[test]
    fn panels_have_a_y_label_and_the_legend_beside_the_plot() {
        let panel = Panel {
            caption: "x1: angle".into(),
            y_label: "x1 [rad]".into(),
            series: vec![("run-a".into(), vec![(0.0, 0.0), (1.0, 1.0)])],
            reference: None,
            y_range: None,
            line_width: 2,
            y_label_area: 60,
            dashed: Vec::new(),
            limits: vec![0.5],
        };
        let svg = stacked_svg("title", 1.0, &[panel]).unwrap();
        // the text element holding `label` (plotters writes the text on its own line)
        let text_tag = |label: &str| -> &str {
            let at = svg
                .find(&format!(">\n{label}\n<"))
                .unwrap_or_else(|| panic!("no text '{label}'"));
            &svg[svg[..at].rfind("<text").unwrap()..at]
        };
        assert!(text_tag("x1 [rad]").contains("rotate(270"), "no vertical y label");
        let legend_x = |label: &str| -> f64 {
            let tag = text_tag(label);
            let x = tag.split("x=\"").nth(1).unwrap().split('"').next().unwrap();
            x.parse().unwrap()
        };
        for label in ["run-a", "limit"] {
            assert!(
                legend_x(label) > f64::from(1000 - LEGEND_WIDTH),
                "{label} inside the plot"
            );
        }
    }
}
