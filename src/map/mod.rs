//! `tsfc map`: feasibility of designs over a grid of spec parameters (one or two axes), the
//! way relaxed LMI conditions are compared in the literature. Each grid point re-parses the
//! spec with the parameters overridden, rebuilds the models and synthesizes every listed
//! design; only independently verified designs count as feasible, and solver outcomes that
//! are neither a verified design nor an infeasibility certificate are reported as
//! inconclusive.
use crate::error::{Result, TsfcError};
use crate::grid;
use crate::lmi::SdpSolver;
use crate::results::Verdict;
use crate::{spec, synth};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod output;
pub use output::{csv, svg, text};

/// One axis of a map: a spec parameter and its grid.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Axis {
    /// The parameter.
    pub param: String,
    /// Its values.
    pub values: Vec<f64>,
}

/// `name=START:END:STEP` (or a value / comma list).
pub fn parse_axis(text: &str) -> std::result::Result<Axis, String> {
    let (name, range) = text
        .split_once('=')
        .ok_or_else(|| format!("'{text}': expected NAME=START:END:STEP"))?;
    Ok(Axis {
        param: name.trim().to_string(),
        values: grid::parse_range(range, false)?,
    })
}

/// What a map runs: designs over one or two parameter axes.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MapConfig {
    /// One or two axes: rows (first) and columns (second).
    pub axes: Vec<Axis>,
    /// The designs mapped.
    pub designs: Vec<String>,
}

/// The outcome of one design at one grid point.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Cell {
    /// Verified independently.
    Feasible,
    /// The solver certified infeasibility.
    Infeasible,
    /// Not verified, or the solver stopped without a certificate either way.
    Inconclusive,
    /// The spec is invalid at this point (e.g. the overrides break a bound).
    Error,
}

impl Cell {
    /// The character the text map uses.
    pub fn symbol(&self) -> char {
        match self {
            Cell::Feasible => '#',
            Cell::Infeasible => '.',
            Cell::Inconclusive => '?',
            Cell::Error => '!',
        }
    }
    /// The JSON string.
    pub fn as_str(&self) -> &'static str {
        match self {
            Cell::Feasible => "feasible",
            Cell::Infeasible => "infeasible",
            Cell::Inconclusive => "inconclusive",
            Cell::Error => "error",
        }
    }
}

/// One grid point of a map.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MapPoint {
    /// Position in the full grid.
    pub index: usize,
    /// Parameter values, one per axis.
    pub values: Vec<f64>,
    /// One per design, in `config.designs` order.
    pub cells: Vec<Cell>,
    /// The spec error at this point, if any.
    pub error: Option<String>,
}

/// The result file (`--shard` gives a partial one; [`crate::grid::GridRun::merge`] combines them).
pub type MapResult = crate::grid::GridRun<MapConfig, MapPoint>;

impl crate::grid::GridPoint for MapPoint {
    fn index(&self) -> usize {
        self.index
    }
}

impl MapResult {
    /// Feasible count per design.
    pub fn feasible_counts(&self) -> Vec<usize> {
        (0..self.config.designs.len())
            .map(|d| self.points.iter().filter(|p| p.cells[d] == Cell::Feasible).count())
            .collect()
    }
}

/// The axis values of point `i` of the grid (first axis outer).
fn grid_values(cfg: &MapConfig, i: usize) -> Vec<f64> {
    match cfg.axes.as_slice() {
        [a] => vec![a.values[i]],
        [a, b] => vec![a.values[i / b.values.len()], b.values[i % b.values.len()]],
        _ => unreachable!("validated: one or two axes"),
    }
}

fn cell_of(v: Verdict) -> Cell {
    match v {
        Verdict::Feasible => Cell::Feasible,
        Verdict::Infeasible => Cell::Infeasible,
        Verdict::NotVerified | Verdict::Inconclusive => Cell::Inconclusive,
    }
}

fn evaluate(
    path: &Path,
    src: &str,
    cfg: &MapConfig,
    index: usize,
    values: Vec<f64>,
    solver: &dyn SdpSolver,
) -> Result<MapPoint> {
    let overrides: Vec<(String, f64)> = cfg
        .axes
        .iter()
        .map(|a| a.param.clone())
        .zip(values.iter().copied())
        .collect();
    // A spec made invalid by these values is recorded at the point, not fatal.
    let invalid = |e: TsfcError| -> Result<MapPoint> {
        match e {
            TsfcError::Spec { .. } => Ok(MapPoint {
                index,
                values: values.clone(),
                cells: vec![Cell::Error; cfg.designs.len()],
                error: Some(e.to_string()),
            }),
            other => Err(other),
        }
    };
    let spec = match spec::parse_with_overrides(path, src, &overrides) {
        Ok(s) => s,
        Err(e) => return invalid(e),
    };
    let designs = synth::select(&spec, &cfg.designs)?;
    let models = match synth::models(&spec) {
        Ok(m) => m,
        Err(e) => return invalid(e),
    };
    let mut cells = Vec::new();
    for d in designs {
        let r = synth::synthesize(&spec, d, &models[d.subsystem], solver)?;
        cells.push(cell_of(r.verdict));
    }
    Ok(MapPoint {
        index,
        values,
        cells,
        error: None,
    })
}

/// Runs the (sharded) map in parallel on the current rayon pool; points in grid order.
pub fn run(
    path: &Path,
    src: &str,
    cfg: &MapConfig,
    shard: Option<(usize, usize)>,
    solver: &dyn SdpSolver,
    tick: &(dyn Fn() + Sync),
) -> Result<MapResult> {
    crate::linalg::sequential_kernels();
    if cfg.axes.is_empty() || cfg.axes.len() > 2 {
        return Err(TsfcError::Usage(format!(
            "map takes one or two --param axes, got {}",
            cfg.axes.len()
        )));
    }
    if cfg.axes.len() == 2 && cfg.axes[0].param == cfg.axes[1].param {
        return Err(TsfcError::Usage("the two --param axes name the same parameter".into()));
    }
    // Parameter and design names are checked once, at the spec's own values: a bad name is
    // a usage error, while a spec made invalid by some grid values is a per-point error.
    let base = spec::parse(path, src)?;
    for a in &cfg.axes {
        if !base.parameters.contains_key(&a.param) {
            let known: Vec<&str> = base.parameters.keys().map(String::as_str).collect();
            return Err(TsfcError::Usage(format!(
                "--param {}: the spec has no such parameter (parameters: {})",
                a.param,
                known.join(", ")
            )));
        }
    }
    synth::select(&base, &cfg.designs)?;
    let total: usize = cfg.axes.iter().map(|a| a.values.len()).product();
    let (first, stride) = shard.map_or((0, 1), |(k, n)| (k - 1, n));
    let count = total.saturating_sub(first).div_ceil(stride);
    if count > crate::limits::MAX_MAP_POINTS {
        return Err(TsfcError::Usage(format!(
            "--param: the grid has {total} points ({}), {count} of them in this run, beyond the cap of {} points per run; split it with --shard k/N (N >= {})",
            cfg.axes
                .iter()
                .map(|a| a.values.len().to_string())
                .collect::<Vec<_>>()
                .join(" x "),
            crate::limits::MAX_MAP_POINTS,
            total.div_ceil(crate::limits::MAX_MAP_POINTS)
        )));
    }
    // Points are built for this shard only: the full grid may be far larger than one run.
    let mine: Vec<(usize, Vec<f64>)> = (first..total)
        .step_by(stride)
        .map(|i| (i, grid_values(cfg, i)))
        .collect();
    let points = mine
        .into_par_iter()
        .map(|(i, v)| {
            let p = evaluate(path, src, cfg, i, v, solver);
            tick();
            p
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(MapResult::new(
        path.display().to_string(),
        cfg.clone(),
        shard,
        total,
        points,
    ))
}
