//! Grids, shards and merges shared by `sweep-ts` and `map`: deterministic point order, the
//! `k/N` slicing, and the completeness check when partial results are merged.
use crate::error::{Result, TsfcError};
use serde::{Deserialize, Serialize};

/// `START:END:STEP` (inclusive), a single value, or a comma list of finite numbers;
/// with `positive`, every value must be > 0.
pub fn parse_range(text: &str, positive: bool) -> std::result::Result<Vec<f64>, String> {
    let num = |s: &str| -> std::result::Result<f64, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("'{}' is not a number", s.trim()))?;
        if !v.is_finite() || (positive && v <= 0.0) {
            return Err(format!(
                "values must be {}finite, got {v}",
                if positive { "positive and " } else { "" }
            ));
        }
        Ok(v)
    };
    let parts: Vec<&str> = text.split(':').collect();
    match parts.len() {
        1 => text.split(',').map(num).collect(),
        3 => {
            let (a, b, step) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            if step <= 0.0 {
                return Err(format!("the step must be positive, got {step}"));
            }
            if b < a {
                return Err(format!("the end {b} is below the start {a}"));
            }
            let count = ((b - a) / step + 1e-9).floor() as usize + 1;
            if count > 100_000 {
                return Err(format!("{count} grid points is too many (at most 100000)"));
            }
            // from the index (no accumulated round-off), rounded to 1e-12
            Ok((0..count)
                .map(|k| ((a + k as f64 * step) * 1e12).round() / 1e12)
                .collect())
        }
        _ => Err(format!("'{text}': expected START:END:STEP, a value, or a comma list")),
    }
}

/// `k/N` with 1 ≤ k ≤ N.
pub fn parse_shard(text: &str) -> std::result::Result<(usize, usize), String> {
    let (k, n) = text.split_once('/').ok_or_else(|| format!("'{text}': expected k/N"))?;
    let k: usize = k.trim().parse().map_err(|_| format!("'{k}' is not a count"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("'{n}' is not a count"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("'{text}': need 1 <= k <= N"));
    }
    Ok((k, n))
}

/// Whether grid point `index` belongs to shard `k/N` (all points without a shard).
pub fn in_shard(index: usize, shard: Option<(usize, usize)>) -> bool {
    shard.is_none_or(|(k, n)| index % n == k - 1)
}

/// The format of sweep and map result files.
pub const SCHEMA_VERSION: u32 = 1;

/// A point of a grid run, identified by its position in the full grid.
pub trait GridPoint {
    /// Position in the full grid.
    fn index(&self) -> usize;
}

/// The result file of a grid run (`sweep-ts`, `map`): what was run and its points, possibly
/// only one shard of them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GridRun<C, P> {
    /// [`SCHEMA_VERSION`] of the writer.
    pub schema_version: u32,
    /// The tsfc version that wrote the file.
    pub tsfc_version: String,
    /// The spec file.
    pub spec: String,
    /// What was run.
    pub config: C,
    /// `[k, N]` for a partial result of `--shard k/N`, null when complete.
    pub shard: Option<[usize; 2]>,
    /// Points in the full grid (all shards).
    pub grid_points: usize,
    /// The points computed (one shard's, or all).
    pub points: Vec<P>,
}

impl<C: Clone + PartialEq, P: GridPoint> GridRun<C, P> {
    /// A result of `grid_points` points, of which `points` were computed (one shard, or all).
    pub fn new(spec: String, config: C, shard: Option<(usize, usize)>, grid_points: usize, points: Vec<P>) -> Self {
        GridRun {
            schema_version: SCHEMA_VERSION,
            tsfc_version: env!("CARGO_PKG_VERSION").to_string(),
            spec,
            config,
            shard: shard.map(|(k, n)| [k, n]),
            grid_points,
            points,
        }
    }

    /// Combines partial results of one run (same spec, configuration and grid) into the full
    /// result; every grid point must appear exactly once.
    pub fn merge(parts: Vec<Self>) -> Result<Self> {
        let first = parts
            .first()
            .ok_or_else(|| TsfcError::Usage("merge needs at least one partial result".into()))?;
        if parts
            .iter()
            .any(|p| p.config != first.config || p.spec != first.spec || p.grid_points != first.grid_points)
        {
            return Err(TsfcError::Usage(
                "the partial results come from different runs (spec, configuration or grid differ)".into(),
            ));
        }
        let (spec, config, total) = (first.spec.clone(), first.config.clone(), first.grid_points);
        let points = merge_points(parts.into_iter().flat_map(|p| p.points).collect(), total, |p| p.index())?;
        Ok(GridRun::new(spec, config, None, total, points))
    }
}

/// Sorts merged points by grid index and checks that each of `total` appears exactly once.
pub fn merge_points<T>(mut points: Vec<T>, total: usize, index: impl Fn(&T) -> usize) -> Result<Vec<T>> {
    points.sort_by_key(|p| index(p));
    for (k, p) in points.iter().enumerate() {
        let i = index(p);
        if i != k {
            let what = if i < k {
                format!("grid point {i} appears twice")
            } else {
                format!("grid point {k} is missing")
            };
            return Err(TsfcError::Usage(format!("cannot merge: {what}")));
        }
    }
    if points.len() != total {
        return Err(TsfcError::Usage(format!(
            "cannot merge: {} of {total} grid points present",
            points.len()
        )));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_shards_parse() {
        assert_eq!(parse_range("0.01:0.03:0.01", true).unwrap(), vec![0.01, 0.02, 0.03]);
        assert_eq!(parse_range("0.05", true).unwrap(), vec![0.05]);
        assert_eq!(parse_range("0.05,0.1", true).unwrap(), vec![0.05, 0.1]);
        assert_eq!(parse_range("0.01:0.2:0.005", true).unwrap().len(), 39);
        assert_eq!(parse_range("-1:1:1", false).unwrap(), vec![-1.0, 0.0, 1.0]);
        assert!(parse_range("-1:1:1", true).is_err());
        assert!(parse_range("0.2:0.1:0.01", true).is_err());
        assert!(parse_range("0:1:0", false).is_err());
        assert!(parse_range("a", false).is_err());
        assert_eq!(parse_shard("2/3").unwrap(), (2, 3));
        assert!(parse_shard("0/3").is_err() && parse_shard("4/3").is_err() && parse_shard("3").is_err());
        assert!(in_shard(4, Some((2, 3))) && !in_shard(4, Some((1, 3))) && in_shard(4, None));
    }

    #[test]
    fn merge_checks_completeness() {
        assert_eq!(merge_points(vec![2, 0, 1], 3, |p| *p).unwrap(), vec![0, 1, 2]);
        assert!(
            merge_points(vec![0, 2], 3, |p| *p)
                .unwrap_err()
                .to_string()
                .contains("missing")
        );
        assert!(
            merge_points(vec![0, 0, 1], 3, |p| *p)
                .unwrap_err()
                .to_string()
                .contains("twice")
        );
        assert!(
            merge_points(vec![0, 1], 3, |p| *p)
                .unwrap_err()
                .to_string()
                .contains("2 of 3")
        );
    }
}
