//! `tsfc sweep-ts`: which sampling times (and actuator lags) break a discrete design.
//!
//! At every grid point `(T_d, T_a)` the design is synthesized on the subsystem discretized at
//! `T_d` and verified; its gains are then evaluated on the plant sampled at `T_a` — the ZOH
//! (or Euler) discretization of the *continuous* vertices, optionally with the spec's
//! first-order actuator lag in the loop — by the spectral radii of the local and cross loops
//! and by two independently verified stability analyses (common quadratic and
//! parameter-dependent Lyapunov functions, [`crate::theorems::analysis`]).
use crate::error::{Result, TsfcError};
use crate::lmi::SdpSolver;
use crate::model::{TsModel, discretize, sector};
use crate::results::Verdict;
use crate::spec::{Actuator, DesignSpec, Discretization, Spec, Subsystem, TimeDomain};
use crate::synth;
use crate::theorems::analysis::{self, AnalysisOutcome, AnalysisVerdict};
use faer::Mat;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod output;
pub use output::{csv, svg, table};

/// Design/actual period grids: positive values (see [`crate::grid::parse_range`]).
pub fn parse_grid(text: &str) -> std::result::Result<Vec<f64>, String> {
    crate::grid::parse_range(text, true)
}

/// What a sweep runs: one discrete design over design and actual periods.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepConfig {
    /// The design.
    pub design: String,
    /// Design periods T_d (s).
    pub design_periods: Vec<f64>,
    /// Actual periods T_a the gains run at (s).
    pub actual_periods: Vec<f64>,
    /// How the true plant is sampled at T_a.
    pub evaluation: Discretization,
    /// The actuator lag put in the loop, if any.
    pub actuator: Option<ActuatorInfo>,
    /// Also simulate this scenario on the nonlinear plant at every point (the first of its
    /// runs that uses the design; the design's gains from T_d sampled at T_a).
    #[serde(default)]
    pub simulate: Option<String>,
}

/// The nonlinear closed loop at one sweep point (`--simulate`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SimCheck {
    /// The scenario simulated.
    pub scenario: String,
    /// The run of it that uses the design.
    pub run: String,
    /// First time a plant state exceeded the scenario's divergence limit.
    pub diverged_at: Option<f64>,
    /// Σ over the referenced outputs of ∫ |y − r| dt.
    pub iae: f64,
    /// Largest |y − r| over the referenced outputs in the last 10 % of the run.
    pub final_max_error: f64,
    /// Time with a saturated input (s).
    pub saturation_time: f64,
}

/// A first-order actuator `gain / (lag s + 1)` in the evaluated loop.
pub use crate::results::LagInfo as ActuatorInfo;

/// The stability verdict at one sweep point.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum PointVerdict {
    /// A stability certificate (CQLF or PDLF) verified.
    Stable,
    /// Some local (frozen-premise) loop has spectral radius ≥ 1: the TS loop is unstable at
    /// that corner of the premise box.
    Unstable,
    /// Every local loop is stable but no certificate was found.
    Inconclusive,
    /// No verified design at T_d.
    NoDesign,
}

impl PointVerdict {
    /// The JSON string.
    pub fn as_str(&self) -> &'static str {
        match self {
            PointVerdict::Stable => "stable",
            PointVerdict::Unstable => "unstable",
            PointVerdict::Inconclusive => "inconclusive",
            PointVerdict::NoDesign => "no-design",
        }
    }
}

/// One grid point of a sweep.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepPoint {
    /// Position in the full grid.
    pub index: usize,
    /// Design period T_d (s).
    pub t_design: f64,
    /// Actual period T_a (s).
    pub t_actual: f64,
    /// Verdict of the design at T_d.
    pub design_verdict: Verdict,
    /// Largest spectral radius of the frozen-premise local loops at T_a.
    pub rho_local: Option<f64>,
    /// Largest spectral radius of the cross loops.
    pub rho_cross: Option<f64>,
    /// The common quadratic Lyapunov analysis (null: not run).
    pub cqlf: Option<AnalysisVerdict>,
    /// The parameter-dependent Lyapunov analysis (null: not run).
    pub pdlf: Option<AnalysisVerdict>,
    /// The point's verdict.
    pub verdict: PointVerdict,
    /// The nonlinear closed loop at this point (`--simulate`).
    #[serde(default)]
    pub simulation: Option<SimCheck>,
}

/// The result file (`--shard` gives a partial one; [`crate::grid::GridRun::merge`] combines them).
pub type SweepResult = crate::grid::GridRun<SweepConfig, SweepPoint>;

impl crate::grid::GridPoint for SweepPoint {
    fn index(&self) -> usize {
        self.index
    }
}

/// The grid in deterministic order: design periods outer, actual periods inner.
fn grid(cfg: &SweepConfig) -> Vec<(usize, f64, f64)> {
    let mut v = Vec::new();
    for &td in &cfg.design_periods {
        for &ta in &cfg.actual_periods {
            v.push((v.len(), td, ta));
        }
    }
    v
}

/// Vertices of the evaluation plant: continuous vertices, actuator lag (if any), sampled at
/// `t` by `method`, integral rows `xi+ = xi + t C x` last. States: plant, actuator, integral.
pub fn evaluation_vertices(
    sub: &Subsystem,
    file: &std::path::Path,
    t: f64,
    method: Discretization,
    actuator: Option<Actuator>,
) -> Result<Vec<(Mat<f64>, Mat<f64>)>> {
    let mut cont = sub.clone();
    cont.time = TimeDomain::Continuous;
    cont.integral = Vec::new();
    cont.actuator = None;
    let model = sector::build(&cont, file)?;
    let n = sub.states.len();
    let m = sub.inputs.len();
    let q = sub.integral.len();
    Ok(model
        .rules
        .iter()
        .map(|r| {
            let (a, b) = match actuator {
                None => (r.a.clone(), r.b.clone()),
                Some(act) => crate::model::actuator::augment(&r.a, &r.b, act),
            };
            let (ad, bd) = match method {
                Discretization::Zoh => discretize::zoh(&a, &b, t),
                Discretization::Euler => discretize::euler(&a, &b, t),
            };
            let ne = ad.nrows();
            let ad = Mat::from_fn(ne + q, ne + q, |i, j| {
                if i < ne && j < ne {
                    ad[(i, j)]
                } else if i >= ne && j < n && sub.integral[i - ne] == j {
                    t
                } else if i >= ne && i == j {
                    1.0
                } else {
                    0.0
                }
            });
            let bd = Mat::from_fn(ne + q, m, |i, j| if i < ne { bd[(i, j)] } else { 0.0 });
            (ad, bd)
        })
        .collect())
}

/// How the true plant is formed at T_a.
#[derive(Clone, Copy)]
struct Evaluation {
    method: Discretization,
    actuator: Option<Actuator>,
}

/// Design gains (plant states, then integral states) padded with zero columns for the
/// actuator states the controller does not measure.
fn pad_gain(k: &Mat<f64>, n: usize, extra: usize) -> Mat<f64> {
    let cols = k.ncols() + extra;
    Mat::from_fn(k.nrows(), cols, |i, j| {
        if j < n {
            k[(i, j)]
        } else if j < n + extra {
            0.0
        } else {
            k[(i, j - extra)]
        }
    })
}

fn spectral_radius(m: &Mat<f64>) -> Result<f64> {
    Ok(crate::linalg::eigenvalues(m.as_ref())?
        .iter()
        .map(|e| e.0.hypot(e.1))
        .fold(0.0, f64::max))
}

fn evaluate_point(
    spec: &Spec,
    design: &DesignSpec,
    eval: Evaluation,
    (idx, td, ta): (usize, f64, f64),
    solver: &dyn SdpSolver,
    sim: Option<&SimContext>,
) -> Result<SweepPoint> {
    let sub = &spec.subsystems[design.subsystem];
    let TimeDomain::Discrete {
        method: Some(method), ..
    } = sub.time
    else {
        unreachable!("checked by run")
    };
    let mut at_td = sub.clone();
    at_td.time = TimeDomain::Discrete {
        period: td,
        method: Some(method),
    };
    let model: TsModel = sector::build(&at_td, &spec.file)?;
    let d = synth::synthesize(spec, design, &model, solver)?;
    let mut point = SweepPoint {
        index: idx,
        t_design: td,
        t_actual: ta,
        design_verdict: d.verdict,
        rho_local: None,
        rho_cross: None,
        cqlf: None,
        pdlf: None,
        verdict: PointVerdict::NoDesign,
        simulation: None,
    };
    if !d.feasible {
        return Ok(point);
    }
    if let Some(ctx) = sim {
        point.simulation = Some(simulate_point(spec, design, &model, &d, ta, ctx, solver)?);
    }
    let gains: Vec<Mat<f64>> = d
        .rules
        .iter()
        .map(|r| crate::linalg::from_rows(r.k.as_ref().expect("verified"), d.states.len()))
        .collect();
    // A design whose model contains the actuator measures (estimates) its outputs: it is
    // judged on that actuator, and its gains already cover the actuator states.
    let (actuator, extra) = match sub.design_actuator() {
        Some(act) => (Some(act), 0),
        None => (eval.actuator, eval.actuator.map_or(0, |_| sub.inputs.len())),
    };
    let verts = evaluation_vertices(sub, &spec.file, ta, eval.method, actuator)?;
    let padded: Vec<Mat<f64>> = gains.iter().map(|k| pad_gain(k, sub.states.len(), extra)).collect();
    let g = analysis::closed_loops(&verts, &padded);
    let r = g.len();
    let mut rho_local: f64 = 0.0;
    let mut rho_cross: f64 = 0.0;
    for (i, row) in g.iter().enumerate() {
        for (j, gij) in row.iter().enumerate() {
            let rho = spectral_radius(gij)?;
            if i == j {
                rho_local = rho_local.max(rho)
            } else {
                rho_cross = rho_cross.max(rho)
            }
        }
    }
    point.rho_local = Some(rho_local);
    point.rho_cross = Some(if r > 1 { rho_cross } else { rho_local });
    if rho_local >= 1.0 {
        // A vertex loop x+ = G_ii x is unstable: no common or parameter-dependent Lyapunov
        // function of the blend can exist, so the LMI analyses (the cost of a point) are
        // skipped and reported as not needed.
        point.cqlf = Some(AnalysisVerdict::NotNeeded);
        point.pdlf = Some(AnalysisVerdict::NotNeeded);
        point.verdict = PointVerdict::Unstable;
        return Ok(point);
    }
    let cq: AnalysisOutcome = analysis::cqlf(&g, solver)?;
    let common_b = verts.windows(2).all(|w| (&w[0].1 - &w[1].1).norm_max() == 0.0);
    let pd = if cq.verdict == AnalysisVerdict::Certified {
        None
    } else {
        Some(analysis::pdlf(&g, common_b, solver)?)
    };
    point.cqlf = Some(cq.verdict);
    point.pdlf = pd.as_ref().map(|p| p.verdict);
    let certified = cq.verdict == AnalysisVerdict::Certified
        || pd.as_ref().is_some_and(|p| p.verdict == AnalysisVerdict::Certified);
    point.verdict = if certified {
        PointVerdict::Stable
    } else if rho_local >= 1.0 {
        PointVerdict::Unstable
    } else {
        PointVerdict::Inconclusive
    };
    Ok(point)
}

/// What `--simulate` needs once per sweep: the scenario, its plant and the other designs of
/// the run (built and synthesized once; only the swept design changes per point).
struct SimContext {
    scenario: crate::spec::Scenario,
    plant: crate::sim::plant::Plant,
    run: crate::spec::Run,
    position: usize,
    others: Vec<(usize, TsModel, crate::results::DesignResult)>,
}

impl SimContext {
    fn new(spec: &Spec, design: &DesignSpec, name: &str, solver: &dyn SdpSolver) -> Result<Self> {
        let scenario = crate::sim::find_scenario(spec, Some(name))?.clone();
        let d = spec
            .designs
            .iter()
            .position(|x| x.name == design.name)
            .expect("selected");
        let run = scenario
            .runs
            .iter()
            .find(|r| r.designs.contains(&d))
            .cloned()
            .ok_or_else(|| {
                TsfcError::Usage(format!(
                    "--simulate {name}: no run of the scenario uses design '{}'",
                    design.name
                ))
            })?;
        let position = run.designs.iter().position(|&x| x == d).expect("found");
        let models = synth::models(spec)?;
        let mut others = Vec::new();
        for (k, &o) in run.designs.iter().enumerate() {
            if k != position {
                let od = &spec.designs[o];
                let m = models[od.subsystem].clone();
                let r = synth::synthesize(spec, od, &m, solver)?;
                others.push((k, m, r));
            }
        }
        Ok(SimContext {
            plant: crate::sim::plant::Plant::new(spec, &scenario.plant)?,
            scenario,
            run,
            position,
            others,
        })
    }
}

fn simulate_point(
    spec: &Spec,
    design: &DesignSpec,
    model: &TsModel,
    result: &crate::results::DesignResult,
    ta: f64,
    ctx: &SimContext,
    solver: &dyn SdpSolver,
) -> Result<SimCheck> {
    use crate::sim::controller::Controller;
    let refs: Vec<String> = ctx.scenario.references.iter().map(|r| r.signal.clone()).collect();
    let mut ctrls = Vec::new();
    for (k, &d) in ctx.run.designs.iter().enumerate() {
        let swept = k == ctx.position;
        let (dspec, m, r) = if swept {
            (design, model, result)
        } else {
            let (_, m, r) = ctx.others.iter().find(|o| o.0 == k).expect("synthesized");
            (&spec.designs[d], m, r)
        };
        let mut c = Controller::new(
            spec,
            dspec,
            m,
            r,
            &ctx.plant.layout,
            &refs,
            &ctx.scenario.feedforward,
            ctx.run.online.then_some(ctx.run.online_solver),
        )?;
        if swept {
            c.period = Some(ta);
        }
        ctrls.push(c);
    }
    let out = crate::sim::run_loop(spec, &ctx.scenario, &ctx.plant, &ctx.run, ctrls, solver)?;
    let t_end = out.rows.last().map_or(0.0, |r| r[0]);
    let mut final_max_error: f64 = 0.0;
    for r in &ctx.scenario.references {
        let (Some(y), Some(rc)) = (
            out.columns.iter().position(|c| *c == r.signal),
            out.columns.iter().position(|c| *c == format!("ref.{}", r.signal)),
        ) else {
            continue;
        };
        for row in out.rows.iter().filter(|row| row[0] >= 0.9 * t_end) {
            final_max_error = final_max_error.max((row[y] - row[rc]).abs());
        }
    }
    Ok(SimCheck {
        scenario: ctx.scenario.name.clone(),
        run: ctx.run.label.clone(),
        diverged_at: out.diverged_at,
        iae: out.metrics.iae.values().sum(),
        final_max_error,
        saturation_time: out.metrics.saturation_time,
    })
}

/// Runs the (sharded) sweep in parallel on the current rayon pool; output order is the grid
/// order whatever the thread count. `tick` is called once per finished point.
pub fn run(
    spec: &Spec,
    cfg: &SweepConfig,
    shard: Option<(usize, usize)>,
    solver: &dyn SdpSolver,
    tick: &(dyn Fn() + Sync),
) -> Result<SweepResult> {
    crate::linalg::sequential_kernels();
    let design = synth::select(spec, std::slice::from_ref(&cfg.design))?[0];
    let sub = &spec.subsystems[design.subsystem];
    match sub.time {
        TimeDomain::Discrete { method: Some(_), .. } => {}
        TimeDomain::Discrete { method: None, .. } => {
            return Err(TsfcError::Usage(format!(
                "design '{}': sweep-ts re-discretizes the subsystem, so subsystems.{} needs continuous matrices with discretization = \"euler\" or \"zoh\"",
                cfg.design, sub.name
            )));
        }
        TimeDomain::Continuous => {
            return Err(TsfcError::Usage(format!(
                "design '{}' is continuous-time; sweep-ts judges discrete designs",
                cfg.design
            )));
        }
    }
    check_periods(sub, &spec.file, cfg)?;
    let method = cfg.evaluation;
    let actuator = cfg.actuator.map(|a| Actuator {
        lag: a.lag,
        gain: a.gain,
        in_design: false,
    });
    let all = grid(cfg);
    let grid_points = all.len();
    let mine: Vec<(usize, f64, f64)> = all
        .into_iter()
        .filter(|(i, _, _)| crate::grid::in_shard(*i, shard))
        .collect();
    let sim = cfg
        .simulate
        .as_ref()
        .map(|name| SimContext::new(spec, design, name, solver))
        .transpose()?;
    let points = mine
        .par_iter()
        .map(|&(i, td, ta)| {
            let p = evaluate_point(
                spec,
                design,
                Evaluation { method, actuator },
                (i, td, ta),
                solver,
                sim.as_ref(),
            );
            tick();
            p
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(SweepResult::new(
        spec.file.display().to_string(),
        cfg.clone(),
        shard,
        grid_points,
        points,
    ))
}

/// Refuses periods at which `exp(A T)` overflows: `‖A‖∞ T` beyond [`MAX_EXPONENT`] at some
/// vertex (with the actuator lag's `1/τ` counted), naming the flag.
///
/// [`MAX_EXPONENT`]: crate::limits::MAX_EXPONENT
fn check_periods(sub: &Subsystem, file: &std::path::Path, cfg: &SweepConfig) -> Result<()> {
    let mut cont = sub.clone();
    cont.time = TimeDomain::Continuous;
    cont.integral = Vec::new();
    cont.actuator = None;
    let model = sector::build(&cont, file)?;
    let row_sum = |a: &Mat<f64>| {
        (0..a.nrows())
            .map(|i| (0..a.ncols()).map(|j| a[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let lag_rate = cfg.actuator.map_or(0.0, |a| 1.0 / a.lag);
    let norm = model.rules.iter().map(|r| row_sum(&r.a)).fold(lag_rate, f64::max);
    let limit = crate::limits::MAX_EXPONENT;
    for (flag, periods) in [
        ("--design-periods", &cfg.design_periods),
        ("--actual-periods", &cfg.actual_periods),
    ] {
        if let Some(&t) = periods.iter().find(|&&t| norm * t > limit) {
            return Err(TsfcError::Usage(format!(
                "{flag}: T = {t:e} s gives |A| T = {:.3e} > {limit} for subsystems.{}: exp(A T) overflows a double; use periods below {:.3e} s",
                norm * t,
                sub.name,
                limit / norm
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_padding_skips_actuator_states() {
        let k = Mat::from_fn(1, 3, |_, j| (j + 1) as f64); // 2 plant states + 1 integral
        let p = pad_gain(&k, 2, 1);
        assert_eq!((p[(0, 0)], p[(0, 1)], p[(0, 2)], p[(0, 3)]), (1.0, 2.0, 0.0, 3.0));
    }
}
