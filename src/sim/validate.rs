//! `tsfc validate` (thesis Annex B): the state-dependent model and its TS model driven by the
//! same bounded random inputs from the same state. Inside the premise box the two must agree
//! to round-off (the sector-nonlinearity model is exact, theory.md §1); the first time a
//! premise leaves its bounds is reported, and the error after that is shown for information.
use crate::error::Result;
use crate::expr::BoundExpr;
use crate::model::sector::{corner_point, memberships, premise_bounds};
use crate::spec::{Entry, Spec, Subsystem, TimeDomain};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// How `tsfc validate` drives the two models.
#[derive(Debug, Clone)]
pub struct ValidateOptions {
    /// Simulated time (s) (steps for discrete subsystems).
    pub duration: f64,
    /// RK4 step (s).
    pub step: f64,
    /// Inputs are uniform in ±input_amp, redrawn every `hold` seconds.
    pub input_amp: f64,
    /// How long each random input is held (s).
    pub hold: f64,
    /// Signals read by the premises but not states of the subsystem (other subsystems'
    /// states, external signals): uniform within the bounds of a premise that is exactly that
    /// signal, else in ±signal_amp.
    pub signal_amp: f64,
    /// Largest relative error accepted inside the box.
    pub tolerance: f64,
    /// Random seed (the same seed gives the same run).
    pub seed: u64,
    /// A comparison with less time than this inside the premise box (from t = 0) compared
    /// too little to pass (s; steps for discrete subsystems).
    pub min_time: f64,
    /// Also compare the TS model with this `[plants.*]` ODE (continuous subsystems whose
    /// states it has): the modeling error of an approximate TS model, reported.
    pub plant: Option<String>,
}

impl Default for ValidateOptions {
    fn default() -> Self {
        ValidateOptions {
            duration: 2.0,
            step: 1e-3,
            input_amp: 0.01,
            hold: 0.05,
            signal_amp: 0.5,
            tolerance: 1e-9,
            seed: 1,
            min_time: 0.2,
            plant: None,
        }
    }
}

/// The comparison of one subsystem's TS model with its state-dependent model.
#[derive(Debug, Clone, Serialize)]
pub struct SubsystemValidation {
    /// The subsystem.
    pub subsystem: String,
    /// "continuous" (RK4 on both models) or "discrete" (the recursions, spec already discrete).
    pub compared: String,
    /// Its rules.
    pub rules: usize,
    /// max |x_nl − x_ts|∞ / (1 + |x_nl|∞) while every premise is inside its bounds.
    pub max_error_inside: f64,
    /// Simulated time with every premise inside (from t = 0).
    pub time_inside: f64,
    /// First premise to leave its bounds, and when.
    pub left_bounds: Option<(String, f64)>,
    /// The same error measure after leaving (the TS model no longer interpolates).
    pub max_error_after: Option<f64>,
    /// The TS model against the `[plants.*]` ODE, when one was named.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant: Option<PlantComparison>,
    /// Whether the error inside the box stayed below the tolerance over at least the
    /// minimum compared time.
    pub passed: bool,
    /// Why it did not pass.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// The TS model against an explicit plant ODE from the same state under the same drive.
#[derive(Debug, Clone, Serialize)]
pub struct PlantComparison {
    /// The `[plants.*]` name.
    pub plant: String,
    /// max |x_plant − x_ts|∞ / (1 + |x_plant|∞) while every premise is inside its bounds
    /// (the TS model's modeling error there; not gated: an interpolated TS model is
    /// approximate by design).
    pub max_error_inside: f64,
    /// The same after a premise left its bounds.
    pub max_error_after: Option<f64>,
}

/// What `tsfc validate` found.
#[derive(Debug, Clone, Serialize)]
pub struct ValidationReport {
    /// The spec file.
    pub spec: String,
    /// The tolerance used.
    pub tolerance: f64,
    /// The seed used.
    pub seed: u64,
    /// One comparison per subsystem.
    pub subsystems: Vec<SubsystemValidation>,
    /// Subsystems not validated, with the reason.
    pub skipped: Vec<(String, String)>,
}

/// Environment: `[subsystem states | inputs | exogenous signals]`; premises bound to it.
struct Models {
    n: usize,
    m: usize,
    premises: Vec<BoundExpr>,
    bounds: Vec<crate::model::PremiseBounds>,
    sub: Subsystem,
    /// Vertex matrices (A, B, G, c) evaluated at the corners.
    vertices: Vec<[Vec<Vec<f64>>; 4]>,
    n_ext: usize,
}

fn eval_rows(rows: &[Vec<Entry>], z: &[f64]) -> Vec<Vec<f64>> {
    rows.iter()
        .map(|r| r.iter().map(|e| e.expr.eval(z)).collect())
        .collect()
}

impl Models {
    /// `[A | B | G | c]` at premise values `z`.
    fn matrices(&self, z: &[f64]) -> [Vec<Vec<f64>>; 4] {
        let s = &self.sub;
        [
            eval_rows(&s.a, z),
            eval_rows(&s.b, z),
            s.g.as_ref().map_or_else(Vec::new, |g| eval_rows(g, z)),
            s.c.as_ref()
                .map_or_else(Vec::new, |c| vec![c.iter().map(|e| e.expr.eval(z)).collect()]),
        ]
    }

    fn apply(mats: &[Vec<Vec<f64>>; 4], x: &[f64], u: &[f64], w: &[f64], out: &mut [f64], weight: f64) {
        let [a, b, g, c] = mats;
        for (i, o) in out.iter_mut().enumerate() {
            let mut v: f64 = a[i].iter().zip(x).map(|(p, q)| p * q).sum::<f64>();
            v += b[i].iter().zip(u).map(|(p, q)| p * q).sum::<f64>();
            if !g.is_empty() {
                v += g[i].iter().zip(w).map(|(p, q)| p * q).sum::<f64>();
            }
            if !c.is_empty() {
                v += c[0][i];
            }
            *o += weight * v;
        }
    }

    /// Right-hand side (or next state in discrete form) of the nonlinear (`ts = false`) or
    /// TS model; `env` = [x | u | exogenous].
    fn f(&self, env: &[f64], ts: bool, out: &mut [f64]) {
        let z: Vec<f64> = self.premises.iter().map(|p| p.eval(env)).collect();
        let (x, rest) = env.split_at(self.n);
        let (u, exo) = rest.split_at(self.m);
        let w = &exo[..self.n_ext];
        out.iter_mut().for_each(|o| *o = 0.0);
        if ts {
            let h = memberships(&self.bounds, &z);
            for (hi, v) in h.iter().zip(&self.vertices) {
                Self::apply(v, x, u, w, out, *hi);
            }
        } else {
            Self::apply(&self.matrices(&z), x, u, w, out, 1.0);
        }
    }
}

// Length: one stepping loop over shared state (the random drive, both models and the plant, the
// inside/outside bookkeeping).
fn validate_one(spec: &Spec, sub: &Subsystem, o: &ValidateOptions) -> Result<SubsystemValidation> {
    let n = sub.states.len();
    let m = sub.inputs.len();
    // Exogenous signals: the subsystem's external inputs first, then every other signal its
    // premises read.
    let mut exo: Vec<String> = sub.external.clone();
    for p in &sub.premises {
        for name in p.expr.names() {
            if !spec.parameters.contains_key(name)
                && !sub.states.contains(name)
                && !sub.inputs.contains(name)
                && !exo.contains(name)
            {
                exo.push(name.clone());
            }
        }
    }
    let mut names: Vec<String> = sub.states.clone();
    names.extend(sub.inputs.iter().cloned());
    names.extend(exo.iter().cloned());
    let premises = sub
        .premises
        .iter()
        .map(|p| {
            BoundExpr::bind_parameters(p.expr.clone(), &spec.parameters, |nm| {
                names.iter().position(|x| x == nm)
            })
            .map_err(|nm| crate::TsfcError::Internal(format!("premise reads unknown '{nm}'")))
        })
        .collect::<Result<Vec<_>>>()?;
    let bounds = premise_bounds(sub);
    let p = sub.premises.len();
    let mut models = Models {
        n,
        m,
        premises,
        bounds,
        sub: sub.clone(),
        vertices: Vec::new(),
        n_ext: sub.external.len(),
    };
    models.vertices = (0..1usize << p)
        .map(|i| models.matrices(&corner_point(i, &models.bounds)))
        .collect();
    let exo_range: Vec<(f64, f64)> = exo
        .iter()
        .map(|e| {
            sub.premises
                .iter()
                .find(|p| p.expr.text().trim() == e)
                .map_or((-o.signal_amp, o.signal_amp), |p| (p.lo, p.hi))
        })
        .collect();
    let discrete = matches!(sub.time, TimeDomain::Discrete { method: None, .. });
    let mut rng = StdRng::seed_from_u64(o.seed);
    let mut x_nl = vec![0.0; n];
    let mut x_ts = vec![0.0; n];
    let mut drive = vec![0.0; m + exo.len()];
    let draw = |rng: &mut StdRng, d: &mut Vec<f64>| {
        for (k, v) in d.iter_mut().enumerate() {
            *v = if k < m {
                rng.random_range(-o.input_amp..=o.input_amp)
            } else {
                let (lo, hi) = exo_range[k - m];
                rng.random_range(lo..=hi)
            };
        }
    };
    let step = if discrete { 1.0 } else { o.step };
    let steps = if discrete {
        (o.duration.round() as usize).max(1)
    } else {
        (o.duration / o.step).ceil() as usize
    };
    let hold_steps = if discrete {
        1
    } else {
        ((o.hold / o.step).round() as usize).max(1)
    };
    let inside = |env: &[f64]| -> Option<usize> {
        models.premises.iter().zip(&models.bounds).position(|(pe, b)| {
            let v = pe.eval(env);
            !(b.lo..=b.hi).contains(&v)
        })
    };
    let mut plant = match &o.plant {
        Some(name) if !discrete => Some(PlantTrajectory::new(spec, name, sub, &names)?),
        Some(name) => {
            return Err(crate::TsfcError::Usage(format!(
                "--plant {name}: subsystems.{} is written in discrete form; a plant ODE compares with continuous subsystems only",
                sub.name
            )));
        }
        None => None,
    };
    let mut max_in: f64 = 0.0;
    let mut max_after: Option<f64> = None;
    let mut plant_in: f64 = 0.0;
    let mut plant_after: Option<f64> = None;
    let mut left: Option<(String, f64)> = None;
    let mut env = vec![0.0; n + m + exo.len()];
    let advance = |x: &mut Vec<f64>, drive: &[f64], ts: bool| {
        let mut envl = vec![0.0; n + m + exo.len()];
        let mut f = |xx: &[f64], out: &mut [f64]| {
            envl[..n].copy_from_slice(xx);
            envl[n..].copy_from_slice(drive);
            models.f(&envl, ts, out);
        };
        if discrete {
            let mut nx = vec![0.0; n];
            f(x, &mut nx);
            *x = nx;
        } else {
            let mut k: [Vec<f64>; 5] = std::array::from_fn(|_| vec![0.0; n]);
            super::rk4_step(&mut f, x, step, &mut k);
        }
    };
    let relative = |a: &[f64], b: &[f64]| {
        let scale = 1.0 + a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        (
            a.iter().zip(b).fold(0.0f64, |m, (p, q)| m.max((p - q).abs())) / scale,
            scale,
        )
    };
    let mut time_inside = 0.0;
    for s in 0..steps {
        if s % hold_steps == 0 {
            draw(&mut rng, &mut drive);
        }
        env[..n].copy_from_slice(&x_nl);
        env[n..].copy_from_slice(&drive);
        if left.is_none()
            && let Some(j) = inside(&env)
        {
            left = Some((sub.premises[j].name.clone(), s as f64 * step));
        }
        advance(&mut x_nl, &drive, false);
        advance(&mut x_ts, &drive, true);
        let (err, scale) = relative(&x_nl, &x_ts);
        let plant_err = plant.as_mut().map(|p| {
            p.advance(&drive, step);
            relative(&p.states(), &x_ts).0
        });
        // The step is inside when its start and end both are.
        env[..n].copy_from_slice(&x_nl);
        env[n..].copy_from_slice(&drive);
        let end_outside = inside(&env);
        if left.is_none() && end_outside.is_none() {
            max_in = max_in.max(err);
            plant_in = plant_in.max(plant_err.unwrap_or(0.0));
            time_inside = (s + 1) as f64 * step;
        } else {
            if left.is_none() {
                let j = end_outside.expect("outside");
                left = Some((sub.premises[j].name.clone(), (s + 1) as f64 * step));
            }
            max_after = Some(max_after.unwrap_or(0.0).max(err));
            plant_after = plant_err.map(|e| plant_after.unwrap_or(0.0).max(e));
        }
        if !err.is_finite() || scale > 1e12 {
            break;
        }
    }
    let reason = verdict_reason(max_in, time_inside, left.as_ref(), o, discrete);
    Ok(SubsystemValidation {
        subsystem: sub.name.clone(),
        compared: if discrete {
            "discrete".into()
        } else {
            "continuous".into()
        },
        rules: 1 << p,
        max_error_inside: max_in,
        time_inside,
        left_bounds: left,
        max_error_after: max_after,
        plant: plant.map(|pt| PlantComparison {
            plant: pt.name,
            max_error_inside: plant_in,
            max_error_after: plant_after,
        }),
        passed: reason.is_none(),
        reason,
    })
}

/// Why a comparison does not pass: a mismatch inside the box, a start outside it, or too
/// little time compared inside it.
fn verdict_reason(
    max_in: f64,
    time_inside: f64,
    left: Option<&(String, f64)>,
    o: &ValidateOptions,
    discrete: bool,
) -> Option<String> {
    let unit = if discrete { " steps" } else { " s" };
    match left {
        Some((premise, t)) if *t == 0.0 => {
            return Some(format!(
                "premise '{premise}' is outside its bounds at the start: nothing was compared"
            ));
        }
        _ => {}
    }
    if max_in > o.tolerance {
        Some(format!(
            "MISMATCH: error {max_in:.2e} inside the bounds exceeds the tolerance {:.0e}",
            o.tolerance
        ))
    } else if time_inside < o.min_time {
        Some(format!(
            "only {time_inside:.3}{unit} compared inside the bounds (at least {}{unit} required, --min-time)",
            o.min_time
        ))
    } else {
        None
    }
}

/// A `[plants.*]` ODE driven like the two models, from the same (zero) state.
struct PlantTrajectory {
    name: String,
    plant: super::plant::Plant,
    env: Vec<f64>,
    /// Environment index of each subsystem state.
    states: Vec<usize>,
    /// Environment index of each drive entry (inputs, exogenous signals) the plant reads.
    drive: Vec<Option<usize>>,
}

impl PlantTrajectory {
    /// `names` is the validation environment: subsystem states, then the drive.
    fn new(spec: &Spec, name: &str, sub: &Subsystem, names: &[String]) -> Result<Self> {
        let idx = spec.plants.iter().position(|p| p.name == name).ok_or_else(|| {
            let known: Vec<&str> = spec.plants.iter().map(|p| p.name.as_str()).collect();
            crate::TsfcError::Usage(format!(
                "--plant {name}: the spec has no such plant (plants: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ))
        })?;
        let plant = super::plant::Plant::new(spec, &crate::spec::PlantChoice::Model(idx))?;
        let states = sub
            .states
            .iter()
            .map(|s| {
                plant.layout.index(s).filter(|&i| i < plant.n_states()).ok_or_else(|| {
                    crate::TsfcError::Usage(format!(
                        "--plant {name}: it has no state '{s}' of subsystems.{}",
                        sub.name
                    ))
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let drive = names[sub.states.len()..]
            .iter()
            .map(|n| plant.layout.index(n))
            .collect();
        Ok(PlantTrajectory {
            name: name.to_string(),
            env: vec![0.0; plant.layout.len()],
            plant,
            states,
            drive,
        })
    }

    fn advance(&mut self, drive: &[f64], step: f64) {
        for (v, i) in drive.iter().zip(&self.drive) {
            if let Some(i) = *i {
                self.env[i] = *v;
            }
        }
        let ns = self.plant.n_states();
        let mut x = self.env[..ns].to_vec();
        let (plant, env) = (&self.plant, &mut self.env);
        let mut f = |xx: &[f64], out: &mut [f64]| {
            env[..ns].copy_from_slice(xx);
            plant.derive(env);
            plant.deriv(env, out);
        };
        let mut k: [Vec<f64>; 5] = std::array::from_fn(|_| vec![0.0; ns]);
        super::rk4_step(&mut f, &mut x, step, &mut k);
        self.env[..ns].copy_from_slice(&x);
        self.plant.derive(&mut self.env);
    }

    fn states(&self) -> Vec<f64> {
        self.states.iter().map(|&i| self.env[i]).collect()
    }
}

/// Validates every named subsystem (all with a state-dependent model when `names` is empty).
pub fn validate(spec: &Spec, names: &[String], o: &ValidateOptions) -> Result<ValidationReport> {
    for n in names {
        if !spec.subsystems.iter().any(|s| &s.name == n) {
            let known: Vec<&str> = spec.subsystems.iter().map(|s| s.name.as_str()).collect();
            return Err(crate::TsfcError::Usage(format!(
                "{}: no subsystem '{n}' (subsystems: {})",
                spec.file.display(),
                known.join(", ")
            )));
        }
    }
    let mut subsystems = Vec::new();
    let mut skipped = Vec::new();
    for sub in spec
        .subsystems
        .iter()
        .filter(|s| names.is_empty() || names.contains(&s.name))
    {
        if sub.vertices.is_some() {
            skipped.push((
                sub.name.clone(),
                "explicit vertices: no state-dependent model to compare".into(),
            ));
            continue;
        }
        subsystems.push(validate_one(spec, sub, o)?);
    }
    Ok(ValidationReport {
        spec: spec.file.display().to_string(),
        tolerance: o.tolerance,
        seed: o.seed,
        subsystems,
        skipped,
    })
}

/// The report as a text table.
pub fn table(r: &ValidationReport) -> String {
    let mut s = format!(
        "{:<14} {:>5} {:>10} {:>14} {:>11}  {}\n",
        "subsystem", "rules", "compared", "err_inside", "t_inside", "left the premise box"
    );
    for v in &r.subsystems {
        s.push_str(&format!(
            "{:<14} {:>5} {:>10} {:>14.2e} {:>10.3}s  {}{}\n",
            v.subsystem,
            v.rules,
            v.compared,
            v.max_error_inside,
            v.time_inside,
            v.left_bounds
                .as_ref()
                .map_or("no".to_string(), |(p, t)| format!("{p} at t = {t:.3}")),
            v.max_error_after
                .map_or(String::new(), |e| format!(" (error after: {e:.2e})"))
        ));
    }
    for (n, why) in &r.skipped {
        s.push_str(&format!("{n}: skipped ({why})\n"));
    }
    for v in &r.subsystems {
        if let Some(pc) = &v.plant {
            s.push_str(&format!(
                "{}: TS model vs plant '{}': modeling error {:.2e} inside the bounds{}\n",
                v.subsystem,
                pc.plant,
                pc.max_error_inside,
                pc.max_error_after.map_or(String::new(), |e| format!(", {e:.2e} after"))
            ));
        }
    }
    let failed: Vec<&SubsystemValidation> = r.subsystems.iter().filter(|v| !v.passed).collect();
    if r.subsystems.is_empty() {
        s.push_str("FAILED: no subsystem was compared\n");
    } else if failed.is_empty() {
        s.push_str(&format!(
            "all agree to {:.0e} inside the premise bounds (compared {} subsystem(s))\n",
            r.tolerance,
            r.subsystems.len()
        ));
    } else {
        for v in failed {
            s.push_str(&format!(
                "FAILED {}: {}\n",
                v.subsystem,
                v.reason.as_deref().unwrap_or("")
            ));
        }
    }
    s
}
