//! `[designs.*]`: which subsystem, which theorem, and the theorem's settings. Every setting
//! is a declared field (so typos are unknown-key errors); a setting that does not belong to
//! the chosen theorem is an error naming it.
use super::constraints::{Constraints, design_states};
use super::raw::{RawDesign, RawValue, SValue};
use super::{Ctx, Subsystem, TimeDomain};
use crate::error::Result;
use indexmap::IndexMap;
use toml::Spanned;

/// The double-sum relaxation of the pair conditions (theory.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Relaxation {
    /// `M_ii < 0`, `M_ij + M_ji < 0` (i < j).
    TanakaWang,
    /// Tuan et al. (2001): `M_ii < 0`, `(2/(r−1)) M_ii + M_ij + M_ji < 0` (i ≠ j).
    Tuan,
}

impl Relaxation {
    /// The spec string.
    pub fn as_str(&self) -> &'static str {
        match self {
            Relaxation::TanakaWang => "tanaka-wang",
            Relaxation::Tuan => "tuan",
        }
    }
}

/// The decay of Theorem 4 (theory.md §6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decay {
    /// `V(k+1) ≤ λ V(k)`, local poles in `|z| < √λ`.
    Lambda(f64),
    /// Local poles left of `Re s = −α`: `λ = exp(−2 α T)` (not the thesis's `exp(−α T)`).
    Alpha(f64),
    /// Smallest feasible λ by bisection.
    Search,
}

/// The settings of a Theorem 5 design.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcSpec {
    /// Design state (design-model coordinates, integral states included).
    pub x0: Vec<f64>,
    /// State weight Q.
    pub q: Vec<Vec<f64>>,
    /// Input weight R.
    pub r: Vec<Vec<f64>>,
    /// Per input `[lo, hi]` for the total input (feedforward + feedback), if bounded.
    pub input_bounds: Option<Vec<(f64, f64)>>,
    /// Per input feedforward value (0 when absent).
    pub feedforward: Vec<f64>,
    /// `|x_k| ≤ max` for design-model state index k (Kothare output form with `C` = selection).
    pub output_bounds: Vec<(usize, String, f64)>,
}

/// A design condition with its settings.
#[derive(Debug, Clone, PartialEq)]
pub enum TheoremSpec {
    /// Theorem 1 (theory.md §4).
    TanakaWang {
        /// The double-sum relaxation.
        relaxation: Relaxation,
        /// Guaranteed decay rate: `V̇ ≤ −2α V` (theory.md §10; 0: plain stability).
        alpha: f64,
        /// Input bounds, premise box, required steps, objective (theory.md §10).
        constraints: Constraints,
    },
    /// Theorem 3 (theory.md §5): disk with `center` (= −q < 0) and `radius` (> 0).
    DRegion {
        /// The disk's center on the real axis.
        center: f64,
        /// The disk's radius.
        radius: f64,
        /// Guaranteed decay rate of its Theorem 1 part (theory.md §10; 0: none).
        alpha: f64,
        /// Input bounds, premise box, required steps, objective (theory.md §10).
        constraints: Constraints,
    },
    /// Theorem 4 (theory.md §6).
    KlugPdlf {
        /// The decay.
        decay: Decay,
        /// One common Q (a quadratic Lyapunov function).
        common_q: bool,
        /// The double-sum relaxation.
        relaxation: Relaxation,
        /// Input bounds, premise box, required steps, objective (theory.md §10, Theorem 4
        /// forms); `decay_search` stays Theorem 4's search for the smallest λ.
        constraints: Constraints,
    },
    /// Theorem 5 offline (theory.md §7).
    FengMpc(Box<MpcSpec>),
}

impl TheoremSpec {
    /// The constrained-design settings (theory.md §10) of Theorems 1, 3 and 4.
    pub fn constraints(&self) -> Option<&Constraints> {
        match self {
            TheoremSpec::TanakaWang { constraints, .. }
            | TheoremSpec::DRegion { constraints, .. }
            | TheoremSpec::KlugPdlf { constraints, .. } => Some(constraints),
            TheoremSpec::FengMpc(_) => None,
        }
    }

    /// Which theorem.
    pub fn id(&self) -> Theorem {
        match self {
            TheoremSpec::TanakaWang { .. } => Theorem::TanakaWang,
            TheoremSpec::DRegion { .. } => Theorem::DRegion,
            TheoremSpec::KlugPdlf { .. } => Theorem::KlugPdlf,
            TheoremSpec::FengMpc(_) => Theorem::FengMpc,
        }
    }
}

/// The design conditions by their spec names (`theorem = "..."`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Theorem {
    /// Theorem 1 (theory.md §4).
    TanakaWang,
    /// Theorem 3 (theory.md §5).
    DRegion,
    /// Theorem 4 (theory.md §6).
    KlugPdlf,
    /// Theorem 5 (theory.md §7).
    FengMpc,
}

impl Theorem {
    /// Every theorem, in spec-name order.
    pub const ALL: [Theorem; 4] = [
        Theorem::TanakaWang,
        Theorem::DRegion,
        Theorem::KlugPdlf,
        Theorem::FengMpc,
    ];

    /// The spec name.
    pub fn as_str(&self) -> &'static str {
        match self {
            Theorem::TanakaWang => "tanaka-wang",
            Theorem::DRegion => "d-region",
            Theorem::KlugPdlf => "klug-pdlf",
            Theorem::FengMpc => "feng-mpc",
        }
    }

    /// The theorem of a spec name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.as_str() == name)
    }

    /// The settings a design of this theorem accepts; anything else present is an error.
    fn settings(&self) -> Vec<&'static str> {
        // The constrained-design keys (theory.md §10) of Theorems 1, 3 and 4.
        const LIMITS: [&str; 5] = ["input_bounds", "feedforward", "box", "steps", "maximize_step"];
        let (own, limits): (&[&str], bool) = match self {
            Theorem::TanakaWang => (&["relaxation", "alpha", "decay_search"], true),
            Theorem::DRegion => (&["center", "radius", "alpha", "decay_search"], true),
            Theorem::KlugPdlf => (&["lambda", "alpha", "decay_search", "common_q", "relaxation"], true),
            Theorem::FengMpc => (
                &["x0", "Q", "R", "input_bounds", "feedforward", "output_bounds", "box"],
                false,
            ),
        };
        let mut out = own.to_vec();
        if limits {
            out.extend(LIMITS);
        }
        out
    }

    fn discrete_time(&self) -> bool {
        matches!(self, Theorem::KlugPdlf | Theorem::FengMpc)
    }
}

impl Ctx<'_> {
    pub(super) fn design(
        &self,
        name: &str,
        rd: &RawDesign,
        sub: &Subsystem,
        params: &IndexMap<String, f64>,
    ) -> Result<TheoremSpec> {
        let key = format!("designs.{name}");
        let name_given = rd.theorem.get_ref().as_str();
        let Some(theorem) = Theorem::from_name(name_given) else {
            let known: Vec<&str> = Theorem::ALL.iter().map(Theorem::as_str).collect();
            return Err(self.err(
                format!("{key}.theorem"),
                Some(rd.theorem.span()),
                format!("unknown theorem '{name_given}'; expected one of: {}", known.join(", ")),
            ));
        };
        let allowed = theorem.settings();
        for (field, span) in rd.present() {
            if !allowed.contains(&field) {
                let hint = if allowed.is_empty() {
                    "none".to_string()
                } else {
                    allowed.join(", ")
                };
                return Err(self.err(
                    format!("{key}.{field}"),
                    Some(span),
                    format!("not a setting of theorem '{}' (its settings: {hint})", theorem.as_str()),
                ));
            }
        }
        let continuous = sub.time == TimeDomain::Continuous;
        let needs_discrete = theorem.discrete_time();
        if needs_discrete == continuous {
            let (want, have) = if needs_discrete {
                ("discrete", "continuous")
            } else {
                ("continuous", "discrete")
            };
            return Err(self.err(
                format!("{key}.theorem"),
                Some(rd.theorem.span()),
                format!(
                    "'{}' is a {want}-time condition but subsystem '{}' is {have}-time",
                    theorem.as_str(),
                    sub.name
                ),
            ));
        }
        let relaxation = || -> Result<Relaxation> {
            match rd.relaxation.as_ref().map(|s| s.get_ref().as_str()) {
                None | Some("tanaka-wang") => Ok(Relaxation::TanakaWang),
                Some("tuan") => Ok(Relaxation::Tuan),
                Some(other) => Err(self.err(
                    format!("{key}.relaxation"),
                    rd.relaxation.as_ref().map(|s| s.span()),
                    format!("unknown relaxation '{other}'; expected \"tanaka-wang\" or \"tuan\""),
                )),
            }
        };
        Ok(match theorem {
            Theorem::TanakaWang => TheoremSpec::TanakaWang {
                relaxation: relaxation()?,
                alpha: self.decay_rate(&key, rd, params)?,
                constraints: self.constraints(&key, rd, sub, params, true)?,
            },
            Theorem::DRegion => self.d_region(&key, rd, sub, params)?,
            Theorem::KlugPdlf => {
                let decay = self.decay(&key, rd, params)?;
                let mut constraints = self.constraints(&key, rd, sub, params, false)?;
                constraints.decay_search = false;
                TheoremSpec::KlugPdlf {
                    decay,
                    common_q: rd.common_q.as_ref().is_some_and(|b| *b.get_ref()),
                    relaxation: relaxation()?,
                    constraints,
                }
            }
            Theorem::FengMpc => TheoremSpec::FengMpc(Box::new(self.mpc(&key, rd, sub, params)?)),
        })
    }

    /// Theorem 3's disk: `center < 0`, `radius > 0`.
    fn d_region(
        &self,
        key: &str,
        rd: &RawDesign,
        sub: &Subsystem,
        params: &IndexMap<String, f64>,
    ) -> Result<TheoremSpec> {
        let num = |field: &str, v: &SValue| self.number(&format!("{key}.{field}"), v, params);
        let need = |field: &str, v: &Option<SValue>| -> Result<f64> {
            let v = v.as_ref().ok_or_else(|| {
                self.err(
                    format!("{key}.{field}"),
                    Some(rd.theorem.span()),
                    format!("theorem 'd-region' needs '{field}' (a number)"),
                )
            })?;
            num(field, v)
        };
        let center = need("center", &rd.center)?;
        let radius = need("radius", &rd.radius)?;
        if center >= 0.0 {
            return Err(self.err(
                format!("{key}.center"),
                rd.center.as_ref().map(|v| v.span()),
                format!("the disk center must be negative (a point −q of the left half-plane), got {center}"),
            ));
        }
        if radius <= 0.0 {
            return Err(self.err(
                format!("{key}.radius"),
                rd.radius.as_ref().map(|v| v.span()),
                format!("the disk radius must be positive, got {radius}"),
            ));
        }
        let alpha = self.decay_rate(key, rd, params)?;
        let constraints = self.constraints(key, rd, sub, params, true)?;
        Ok(TheoremSpec::DRegion {
            center,
            radius,
            alpha,
            constraints,
        })
    }

    /// Theorem 1's decay rate `alpha ≥ 0` (0 when absent).
    fn decay_rate(&self, key: &str, rd: &RawDesign, params: &IndexMap<String, f64>) -> Result<f64> {
        let Some(a) = &rd.alpha else { return Ok(0.0) };
        let v = self.number(&format!("{key}.alpha"), a, params)?;
        if v < 0.0 {
            return Err(self.err(
                format!("{key}.alpha"),
                Some(a.span()),
                format!("alpha must be ≥ 0, got {v}"),
            ));
        }
        Ok(v)
    }

    /// Theorem 4's decay: one of `lambda` in (0, 1], `alpha ≥ 0` or `decay_search = true`
    /// (none: λ = 1).
    fn decay(&self, key: &str, rd: &RawDesign, params: &IndexMap<String, f64>) -> Result<Decay> {
        let num = |field: &str, v: &SValue| self.number(&format!("{key}.{field}"), v, params);
        let search = rd.decay_search.as_ref().is_some_and(|b| *b.get_ref());
        Ok(match (&rd.lambda, &rd.alpha, search) {
            (Some(_), Some(a), _) | (None, Some(a), true) => {
                return Err(self.err(
                    format!("{key}.alpha"),
                    Some(a.span()),
                    "give one of lambda, alpha or decay_search = true",
                ));
            }
            (Some(l), None, true) => {
                return Err(self.err(
                    format!("{key}.lambda"),
                    Some(l.span()),
                    "give one of lambda, alpha or decay_search = true",
                ));
            }
            (Some(l), None, false) => {
                let v = num("lambda", l)?;
                if !(v > 0.0 && v <= 1.0) {
                    return Err(self.err(
                        format!("{key}.lambda"),
                        Some(l.span()),
                        format!("lambda must be in (0, 1], got {v}"),
                    ));
                }
                Decay::Lambda(v)
            }
            (None, Some(a), false) => {
                let v = num("alpha", a)?;
                if v < 0.0 {
                    return Err(self.err(
                        format!("{key}.alpha"),
                        Some(a.span()),
                        format!("alpha must be ≥ 0, got {v}"),
                    ));
                }
                Decay::Alpha(v)
            }
            (None, None, true) => Decay::Search,
            (None, None, false) => Decay::Lambda(1.0),
        })
    }

    pub(super) fn vector(
        &self,
        key: &str,
        v: &Spanned<Vec<SValue>>,
        len: usize,
        what: &str,
        params: &IndexMap<String, f64>,
    ) -> Result<Vec<f64>> {
        if v.get_ref().len() != len {
            return Err(self.err(
                key,
                Some(v.span()),
                format!("expected {len} values ({what}), got {}", v.get_ref().len()),
            ));
        }
        v.get_ref()
            .iter()
            .enumerate()
            .map(|(i, x)| self.number(&format!("{key}[{i}]"), x, params))
            .collect()
    }

    /// A weight: a list (diagonal) or a square matrix, symmetric.
    fn weight(
        &self,
        key: &str,
        v: &Spanned<toml::Value>,
        n: usize,
        params: &IndexMap<String, f64>,
    ) -> Result<Vec<Vec<f64>>> {
        let bad = || {
            self.err(
                key,
                Some(v.span()),
                format!("expected a list of {n} numbers (diagonal) or a {n}x{n} matrix"),
            )
        };
        let as_val = |x: &toml::Value, k: &str| -> Result<f64> {
            let rv = match x {
                toml::Value::Integer(i) => RawValue::Num(*i as f64),
                toml::Value::Float(f) => RawValue::Num(*f),
                toml::Value::String(s) => RawValue::Text(s.clone()),
                _ => return Err(bad()),
            };
            self.number(k, &Spanned::new(v.span(), rv), params)
        };
        let toml::Value::Array(rows) = v.get_ref() else {
            return Err(bad());
        };
        if rows.len() != n {
            return Err(bad());
        }
        let m = if rows.iter().all(|r| r.is_array()) {
            rows.iter()
                .enumerate()
                .map(|(i, r)| {
                    let r = r.as_array().expect("checked");
                    if r.len() != n {
                        return Err(bad());
                    }
                    r.iter()
                        .enumerate()
                        .map(|(j, x)| as_val(x, &format!("{key}[{i}][{j}]")))
                        .collect()
                })
                .collect::<Result<Vec<Vec<f64>>>>()?
        } else {
            let d = rows
                .iter()
                .enumerate()
                .map(|(i, x)| as_val(x, &format!("{key}[{i}]")))
                .collect::<Result<Vec<f64>>>()?;
            (0..n)
                .map(|i| (0..n).map(|j| if i == j { d[i] } else { 0.0 }).collect())
                .collect()
        };
        for (i, j) in (0..n).flat_map(|i| (0..i).map(move |j| (i, j))) {
            {
                if (m[i][j] - m[j][i]).abs() > 1e-12 * (1.0 + m[i][j].abs()) {
                    return Err(self.err(
                        key,
                        Some(v.span()),
                        format!(
                            "must be symmetric: entry ({}, {}) differs from ({}, {})",
                            i + 1,
                            j + 1,
                            j + 1,
                            i + 1
                        ),
                    ));
                }
            }
        }
        Ok(m)
    }

    fn mpc(&self, key: &str, rd: &RawDesign, sub: &Subsystem, params: &IndexMap<String, f64>) -> Result<MpcSpec> {
        let states = design_states(sub);
        let n = states.len();
        let m = sub.inputs.len();
        let missing = |f: &str, what: &str| {
            self.err(
                format!("{key}.{f}"),
                Some(rd.theorem.span()),
                format!("theorem 'feng-mpc' needs '{f}' ({what})"),
            )
        };
        let x0 = rd
            .x0
            .as_ref()
            .ok_or_else(|| missing("x0", "the design state, one value per design-model state"))?;
        let x0 = self.vector(
            &format!("{key}.x0"),
            x0,
            n,
            &format!("design-model states: {}", states.join(", ")),
            params,
        )?;
        let q = self.weight(
            &format!("{key}.Q"),
            rd.q.as_ref().ok_or_else(|| missing("Q", "state weight"))?,
            n,
            params,
        )?;
        let r = self.weight(
            &format!("{key}.R"),
            rd.r.as_ref().ok_or_else(|| missing("R", "input weight"))?,
            m,
            params,
        )?;
        let feedforward = self.feedforward(key, rd, sub, params)?;
        let input_bounds = self.input_bounds(key, rd, sub, &feedforward, params)?;
        let mut output_bounds = Vec::new();
        if let Some(ob) = &rd.output_bounds {
            for (name, v) in ob.get_ref() {
                let k = format!("{key}.output_bounds.{name}");
                let idx = states.iter().position(|s| s == name).ok_or_else(|| {
                    self.err(
                        &k,
                        Some(v.span()),
                        format!("unknown state '{name}'; expected one of: {}", states.join(", ")),
                    )
                })?;
                let max = self.positive(&k, v, params, "the bound")?;
                output_bounds.push((idx, name.clone(), max));
            }
        }
        // box = true (theory.md §10): the premise faces as symmetric state bounds on the
        // invariant ellipsoid, the tighter side of each face; a bound given explicitly for
        // the same state keeps the smaller value.
        if let Some(b) = rd.in_box.as_ref().filter(|b| *b.get_ref()) {
            for f in self.faces(key, b.span(), sub, &states)? {
                let d = f64::min(-f.lo, f.hi);
                match output_bounds.iter_mut().find(|o| o.0 == f.state) {
                    Some(o) => o.2 = o.2.min(d),
                    None => output_bounds.push((f.state, states[f.state].clone(), d)),
                }
            }
        }
        Ok(MpcSpec {
            x0,
            q,
            r,
            input_bounds,
            feedforward,
            output_bounds,
        })
    }
}
