//! A map as text, CSV and an SVG plot.
use super::{Cell, MapResult};
use crate::error::{Result, TsfcError};

/// A text map per design: rows = first axis, columns = second axis (`#` feasible, `.` not,
/// `?` inconclusive, `!` spec error, blank: not in this shard).
pub fn text(r: &MapResult) -> String {
    let cfg = &r.config;
    let rows = &cfg.axes[0].values;
    let cols: Vec<f64> = cfg.axes.get(1).map_or(vec![f64::NAN], |a| a.values.clone());
    let ncols = cols.len();
    let mut s = String::new();
    for (d, name) in cfg.designs.iter().enumerate() {
        let count = r.points.iter().filter(|p| p.cells[d] == Cell::Feasible).count();
        s += &format!("design {name}: {count} of {} points feasible\n", r.points.len());
        if let Some(b) = cfg.axes.get(1) {
            s += &format!(
                "  rows: {} from {} to {}; columns: {} from {} to {}\n",
                cfg.axes[0].param,
                rows[0],
                rows[rows.len() - 1],
                b.param,
                cols[0],
                cols[ncols - 1]
            );
        } else {
            s += &format!(
                "  {} from {} to {} (left to right)\n",
                cfg.axes[0].param,
                rows[0],
                rows[rows.len() - 1]
            );
        }
        let mut line = vec![' '; rows.len() * ncols];
        for p in &r.points {
            line[p.index] = p.cells[d].symbol();
        }
        if cfg.axes.len() == 1 {
            s += &format!("  {}\n", line.iter().collect::<String>());
        } else {
            for (ri, x) in rows.iter().enumerate() {
                s += &format!(
                    "  {x:>10} {}\n",
                    line[ri * ncols..(ri + 1) * ncols].iter().collect::<String>()
                );
            }
        }
    }
    s
}

/// The map as CSV (one line per point).
pub fn csv(r: &MapResult) -> String {
    let names: Vec<&str> = r.config.axes.iter().map(|a| a.param.as_str()).collect();
    let mut s = format!("index,{},{}\n", names.join(","), r.config.designs.join(","));
    for p in &r.points {
        let vals: Vec<String> = p.values.iter().map(|v| v.to_string()).collect();
        let cells: Vec<&str> = p.cells.iter().map(|c| c.as_str()).collect();
        s += &format!("{},{},{}\n", p.index, vals.join(","), cells.join(","));
    }
    s
}

/// SVG map overlaying the designs: each design's feasible cells as translucent squares.
pub fn svg(r: &MapResult) -> Result<String> {
    use plotters::prelude::*;
    let err = |e: String| TsfcError::Internal(format!("plotting failed: {e}"));
    let cfg = &r.config;
    let xs = &cfg.axes[0].values;
    let ys: Vec<f64> = cfg.axes.get(1).map_or(vec![0.0], |a| a.values.clone());
    let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
    let (dx, dy) = (step(xs), step(&ys));
    let palette = [
        RGBColor(30, 90, 200),
        RGBColor(220, 80, 30),
        RGBColor(40, 160, 60),
        RGBColor(150, 60, 170),
    ];
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (800, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("feasible sets: {}", cfg.designs.join(", ")), ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(
                (xs[0] - dx / 2.0)..(xs[xs.len() - 1] + dx / 2.0),
                (ys[0] - dy / 2.0)..(ys[ys.len() - 1] + dy / 2.0),
            )
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(cfg.axes[0].param.as_str())
            .y_desc(cfg.axes.get(1).map_or("", |a| a.param.as_str()))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        for (d, name) in cfg.designs.iter().enumerate() {
            let color = palette[d % palette.len()];
            // nested squares so overlapping sets stay visible: later designs drawn smaller
            let shrink = 1.0 - 0.25 * (d as f64).min(3.0);
            chart
                .draw_series(r.points.iter().filter(|p| p.cells[d] == Cell::Feasible).map(|p| {
                    let (x, y) = (p.values[0], p.values.get(1).copied().unwrap_or(0.0));
                    let (hx, hy) = (dx / 2.0 * shrink, dy / 2.0 * shrink);
                    Rectangle::new([(x - hx, y - hy), (x + hx, y + hy)], color.mix(0.55).filled())
                }))
                .map_err(|e| err(e.to_string()))?
                .label(name.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(out)
}
