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
        if let Some(problem) = crate::limits::magnitude_problem(v) {
            return Err(problem);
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

    /// A result read back is consistent: its schema version, `grid_points` equal to the
    /// configuration's grid size `size`, a valid shard, every point's index inside the grid,
    /// in its shard and listed once, a complete result holding every point, and each point
    /// accepted by `point_ok`. `Err` names what is wrong.
    pub fn check(
        &self,
        size: usize,
        point_ok: impl Fn(&P) -> std::result::Result<(), String>,
    ) -> std::result::Result<(), String> {
        if self.schema_version != SCHEMA_VERSION {
            return Err(format!(
                "schema version {} (this tsfc reads {SCHEMA_VERSION})",
                self.schema_version
            ));
        }
        if self.grid_points != size {
            return Err(format!(
                "grid_points is {}, but the configuration's grid has {size} points",
                self.grid_points
            ));
        }
        let shard = match self.shard {
            Some([k, n]) if k == 0 || k > n => return Err(format!("shard [{k}, {n}]: expected 1 <= k <= N")),
            Some([k, n]) => Some((k, n)),
            None => None,
        };
        let mut seen = vec![false; size];
        for p in &self.points {
            let i = p.index();
            if i >= size {
                return Err(format!("point {i} is outside the grid of {size} points"));
            }
            if !in_shard(i, shard) {
                return Err(format!(
                    "point {i} does not belong to shard {:?}",
                    self.shard.unwrap_or_default()
                ));
            }
            if std::mem::replace(&mut seen[i], true) {
                return Err(format!("point {i} appears twice"));
            }
            point_ok(p).map_err(|m| format!("point {i}: {m}"))?;
        }
        if shard.is_none() && self.points.len() != size {
            return Err(format!("a complete result with {} of {size} points", self.points.len()));
        }
        Ok(())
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

    #[derive(Clone)]
    struct Pt(usize);
    impl GridPoint for Pt {
        fn index(&self) -> usize {
            self.0
        }
    }

    #[test]
    fn a_read_back_grid_is_checked_against_its_configuration() {
        let run = |shard, grid_points, points: Vec<usize>| {
            GridRun::new("s".into(), (), shard, grid_points, points.into_iter().map(Pt).collect())
        };
        let ok = |_: &Pt| Ok(());
        assert!(run(None, 3, vec![0, 1, 2]).check(3, ok).is_ok());
        assert!(run(Some((2, 2)), 3, vec![1]).check(3, ok).is_ok());
        let err = |r: GridRun<(), Pt>, size| r.check(size, ok).unwrap_err();
        assert!(err(run(None, 4, vec![0, 1, 2]), 3).contains("grid_points is 4"));
        assert!(err(run(None, 3, vec![0, 1]), 3).contains("2 of 3 points"));
        assert!(err(run(None, 3, vec![0, 1, 1]), 3).contains("point 1 appears twice"));
        assert!(err(run(None, 3, vec![0, 1, 7]), 3).contains("outside the grid"));
        assert!(err(run(Some((1, 2)), 3, vec![1]), 3).contains("does not belong to shard"));
        let mut bad_shard = run(Some((1, 2)), 3, vec![0]);
        bad_shard.shard = Some([3, 2]);
        assert!(bad_shard.check(3, ok).unwrap_err().contains("1 <= k <= N"));
        let picky = |p: &Pt| {
            if p.0 == 2 {
                Err("two cells, expected one".to_string())
            } else {
                Ok(())
            }
        };
        assert_eq!(
            run(None, 3, vec![0, 1, 2]).check(3, picky).unwrap_err(),
            "point 2: two cells, expected one"
        );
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
