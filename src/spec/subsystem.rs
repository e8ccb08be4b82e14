//! One `[subsystems.NAME]` table: time domain, signals, premises, the matrices A, B (or
//! explicit vertices), G and c, integral action and the actuator lag.
use super::raw::{RawSubsystem, RawValue, SMatrix, SValue};
use super::{Actuator, Ctx, Discretization, Entry, ExplicitVertex, Premise, Subsystem, TimeDomain, column_meaning};
use crate::error::Result;
use crate::expr::{BoundExpr, Expr};
use indexmap::IndexMap;
use std::collections::HashSet;

/// `A` and `B` (empty with explicit vertices) and the explicit vertices.
type SystemMatrices = (Vec<Vec<Entry>>, Vec<Vec<Entry>>, Option<Vec<ExplicitVertex>>);

/// The signals a subsystem's spec may name.
pub(super) struct Signals<'a> {
    pub states: &'a [String],
    pub inputs: &'a [String],
    pub external: &'a [String],
    pub all: &'a HashSet<&'a str>,
}

impl Ctx<'_> {
    pub(super) fn subsystem(
        &self,
        name: &str,
        rs: &RawSubsystem,
        params: &IndexMap<String, f64>,
        signals: &Signals<'_>,
    ) -> Result<Subsystem> {
        let key = format!("subsystems.{name}");
        let time = self.time_domain(&key, rs, params)?;
        let sub_states = self.subset(&format!("{key}.states"), &rs.states, signals.states, "state")?;
        let sub_inputs = self.subset(&format!("{key}.inputs"), &rs.inputs, signals.inputs, "input")?;
        let sub_external = self.subset(&format!("{key}.external"), &rs.external, signals.external, "external")?;
        if sub_states.is_empty() {
            return Err(self.err(format!("{key}.states"), None, "at least one state is required"));
        }
        if sub_inputs.is_empty() {
            return Err(self.err(format!("{key}.inputs"), None, "at least one input is required"));
        }
        let premises = self.premises(&key, rs, params, signals.all)?;
        let entries = EntryParser {
            ctx: self,
            key: &key,
            params,
            premises: &premises,
            all_signals: signals.all,
        };
        let n = sub_states.len();
        let (a, b, vertices) = entries.system_matrices(rs, n, sub_inputs.len())?;
        let g = entries.external_matrix(rs, n, sub_external.len())?;
        let c = entries.constant_term(rs, n)?;
        let integral = self.integral(&key, rs, &sub_states)?;
        let actuator = self.actuator(&key, rs, params)?;
        Ok(Subsystem {
            name: name.to_string(),
            actuator,
            time,
            states: sub_states,
            inputs: sub_inputs,
            external: sub_external,
            premises,
            a,
            b,
            vertices,
            g,
            c,
            integral,
        })
    }

    /// `time`, `period` and `discretization`.
    fn time_domain(&self, key: &str, rs: &RawSubsystem, params: &IndexMap<String, f64>) -> Result<TimeDomain> {
        Ok(match rs.time.as_ref().map(|t| t.get_ref().as_str()) {
            None | Some("continuous") => {
                if let Some(p) = &rs.period {
                    return Err(self.err(
                        format!("{key}.period"),
                        Some(p.span()),
                        "a period only applies to time = \"discrete\"",
                    ));
                }
                if let Some(d) = &rs.discretization {
                    return Err(self.err(
                        format!("{key}.discretization"),
                        Some(d.span()),
                        "a discretization only applies to time = \"discrete\"",
                    ));
                }
                TimeDomain::Continuous
            }
            Some("discrete") => {
                let t = rs.time.as_ref().expect("matched Some");
                let p = rs.period.as_ref().ok_or_else(|| {
                    self.err(
                        format!("{key}.period"),
                        Some(t.span()),
                        "time = \"discrete\" needs period = T (seconds, > 0)",
                    )
                })?;
                let period = self.positive(&format!("{key}.period"), p, params, "the period")?;
                let method = match rs.discretization.as_ref().map(|d| d.get_ref().as_str()) {
                    None => None,
                    Some("euler") => Some(Discretization::Euler),
                    Some("zoh") => Some(Discretization::Zoh),
                    Some(other) => {
                        let d = rs.discretization.as_ref().expect("matched Some");
                        return Err(self.err(
                            format!("{key}.discretization"),
                            Some(d.span()),
                            format!("unknown discretization '{other}'; expected \"euler\" or \"zoh\" (omit it when A, B are already discrete)"),
                        ));
                    }
                };
                TimeDomain::Discrete { period, method }
            }
            Some(other) => {
                let t = rs.time.as_ref().expect("matched Some");
                return Err(self.err(
                    format!("{key}.time"),
                    Some(t.span()),
                    format!("unknown time domain '{other}'; expected \"continuous\" or \"discrete\""),
                ));
            }
        })
    }

    /// Premises: a name (new, or a signal it stands for) and an expression over signals, with
    /// bounds `lo < hi`.
    fn premises(
        &self,
        key: &str,
        rs: &RawSubsystem,
        params: &IndexMap<String, f64>,
        all_signals: &HashSet<&str>,
    ) -> Result<Vec<Premise>> {
        let mut premises = Vec::new();
        for (j, rp) in rs.premises.iter().enumerate() {
            let pk = format!("{key}.premises[{j}]");
            let pname = rp.name.get_ref();
            self.check_identifier(&format!("{pk}.name"), rp.name.span(), pname)?;
            if params.contains_key(pname) {
                return Err(self.err(
                    format!("{pk}.name"),
                    Some(rp.name.span()),
                    format!("'{pname}' is already a parameter"),
                ));
            }
            if premises.iter().any(|p: &Premise| &p.name == pname) {
                return Err(self.err(
                    format!("{pk}.name"),
                    Some(rp.name.span()),
                    format!("premise '{pname}' is declared twice"),
                ));
            }
            let (text, span) = match &rp.expr {
                Some(e) => (e.get_ref().clone(), e.span()),
                None => {
                    if !all_signals.contains(pname.as_str()) {
                        return Err(self.err(format!("{pk}.expr"), Some(rp.name.span()), format!("premise '{pname}' is not a signal, so it needs expr = \"...\" (an expression of signals and parameters)")));
                    }
                    (pname.clone(), rp.name.span())
                }
            };
            if all_signals.contains(pname.as_str()) && text.trim() != pname {
                return Err(self.err(
                    format!("{pk}.expr"),
                    Some(span),
                    format!("premise '{pname}' has the name of a signal but a different expression; rename it"),
                ));
            }
            let expr = Expr::parse(&text).map_err(|m| {
                self.err(
                    format!("{pk}.expr"),
                    Some(span.clone()),
                    format!("cannot parse expression '{text}': {m}"),
                )
            })?;
            for n in expr.names() {
                if !params.contains_key(n) && !all_signals.contains(n.as_str()) {
                    return Err(self.err(
                        format!("{pk}.expr"),
                        Some(span),
                        format!(
                            "unknown name '{n}' in '{text}'; expected a signal (state, input, external) or a parameter"
                        ),
                    ));
                }
            }
            if rp.bounds.get_ref().len() != 2 {
                return Err(self.err(
                    format!("{pk}.bounds"),
                    Some(rp.bounds.span()),
                    format!(
                        "expected [lo, hi] (2 numbers), got {} values",
                        rp.bounds.get_ref().len()
                    ),
                ));
            }
            let lo = self.number(&format!("{pk}.bounds[0]"), &rp.bounds.get_ref()[0], params)?;
            let hi = self.number(&format!("{pk}.bounds[1]"), &rp.bounds.get_ref()[1], params)?;
            if lo >= hi {
                return Err(self.err(
                    format!("{pk}.bounds"),
                    Some(rp.bounds.span()),
                    format!("expected lo < hi, got [{lo}, {hi}]"),
                ));
            }
            let state_box = self.state_box(&pk, rp, &expr, (lo, hi), params)?;
            self.check_defined(&pk, span, pname, &expr, params, state_box.as_ref())?;
            premises.push(Premise {
                name: pname.clone(),
                expr,
                lo,
                hi,
                state_box,
            });
        }
        Ok(premises)
    }

    /// A premise must be a number where the design works (theory.md §12): at the corners and
    /// the center of its declared box, else at the operating point (every signal 0). A NaN
    /// there (`sin(x)/x` at 0) would pass through the membership clamps.
    fn check_defined(
        &self,
        pk: &str,
        span: std::ops::Range<usize>,
        pname: &str,
        expr: &Expr,
        params: &IndexMap<String, f64>,
        state_box: Option<&IndexMap<String, [f64; 2]>>,
    ) -> Result<()> {
        let mut points: Vec<Vec<(String, f64)>> = Vec::new();
        match state_box {
            Some(b) if b.len() <= 10 => {
                let names: Vec<&String> = b.keys().collect();
                for corner in 0..1usize << names.len() {
                    points.push(
                        names
                            .iter()
                            .enumerate()
                            .map(|(i, n)| ((*n).clone(), b[*n][(corner >> i) & 1]))
                            .collect(),
                    );
                }
                points.push(
                    names
                        .iter()
                        .map(|n| ((*n).clone(), 0.5 * (b[*n][0] + b[*n][1])))
                        .collect(),
                );
            }
            Some(_) => {}
            None => points.push(Vec::new()),
        }
        for pt in points {
            let at = |n: &str| {
                params
                    .get(n)
                    .copied()
                    .or_else(|| Some(pt.iter().find(|(m, _)| m == n).map_or(0.0, |x| x.1)))
            };
            let v = expr.eval_with(at).unwrap_or(f64::NAN);
            if !v.is_finite() {
                let where_ = if pt.is_empty() {
                    "the operating point (every signal 0)".to_string()
                } else {
                    pt.iter()
                        .map(|(n, x)| format!("{n} = {x}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                return Err(self.err(
                    format!("{pk}.expr"),
                    Some(span),
                    format!(
                        "premise '{pname}' = {} is {v} at {where_}: a premise must be a number wherever the design works (a removable singularity such as sin(x)/x is written sinc(x))",
                        expr.text()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A premise's declared box (`box = { phi = [-0.6, 0.6], ... }`), proved: every signal
    /// the expression reads has an interval, and the interval enclosure of the expression
    /// over the box lies inside the premise's bounds. A box that does not is refused.
    fn state_box(
        &self,
        pk: &str,
        rp: &super::raw::RawPremise,
        expr: &Expr,
        (lo, hi): (f64, f64),
        params: &IndexMap<String, f64>,
    ) -> Result<Option<IndexMap<String, [f64; 2]>>> {
        let Some(raw) = &rp.state_box else { return Ok(None) };
        let key = format!("{pk}.box");
        let mut b = IndexMap::new();
        for (name, v) in raw.get_ref() {
            if v.len() != 2 {
                return Err(self.err(format!("{key}.{name}"), Some(raw.span()), "expected [lo, hi]"));
            }
            let l = self.number(&format!("{key}.{name}[0]"), &v[0], params)?;
            let h = self.number(&format!("{key}.{name}[1]"), &v[1], params)?;
            if l >= h {
                return Err(self.err(
                    format!("{key}.{name}"),
                    Some(raw.span()),
                    format!("expected lo < hi, got [{l}, {h}]"),
                ));
            }
            b.insert(name.clone(), [l, h]);
        }
        let node = expr.tree().clone().substitute(&|n| params.get(n).copied());
        let range = node.enclose(&|n| b.get(n).map(|&[l, h]| crate::expr::interval::Interval::new(l, h)));
        match range {
            Ok(r) if r.inside(lo, hi) => Ok(Some(b)),
            Ok(r) => Err(self.err(
                key,
                Some(raw.span()),
                format!(
                    "the declared box does not keep the premise in [{lo}, {hi}]: over the box, {} ranges over [{}, {}] (interval enclosure)",
                    expr.text(),
                    r.lo,
                    r.hi
                ),
            )),
            Err(m) => Err(self.err(key, Some(raw.span()), format!("cannot enclose {} over the declared box: {m}", expr.text()))),
        }
    }

    /// The integral outputs, as positions in the subsystem's states.
    fn integral(&self, key: &str, rs: &RawSubsystem, states: &[String]) -> Result<Vec<usize>> {
        Ok(match &rs.integral {
            Some(ri) => {
                let outs = self.subset(&format!("{key}.integral.outputs"), &ri.outputs, states, "state")?;
                if outs.is_empty() {
                    return Err(self.err(
                        format!("{key}.integral.outputs"),
                        None,
                        "list at least one state to integrate, or remove [integral]",
                    ));
                }
                outs.iter()
                    .map(|o| states.iter().position(|s| s == o).expect("subset"))
                    .collect()
            }
            None => Vec::new(),
        })
    }

    /// The first-order actuator lag `gain / (lag s + 1)`, if declared.
    fn actuator(&self, key: &str, rs: &RawSubsystem, params: &IndexMap<String, f64>) -> Result<Option<Actuator>> {
        Ok(match &rs.actuator {
            None => None,
            Some(ra) => {
                let lag = self.positive(
                    &format!("{key}.actuator.lag"),
                    &ra.lag,
                    params,
                    "the lag (time constant, s)",
                )?;
                let gain = match &ra.gain {
                    Some(g) => self.positive(&format!("{key}.actuator.gain"), g, params, "the gain")?,
                    None => 1.0,
                };
                let in_design = ra.in_design.unwrap_or(false);
                if in_design && rs.g.is_some() {
                    // Γ w would reach the plant through the lag and cancel G w only in steady
                    // state, so the certificate of the augmented model would not hold.
                    return Err(self.err(
                        format!("{key}.actuator.in_design"),
                        None,
                        "an actuator in the design model together with a measured external term G is not supported: the compensation Γ w would pass through the lag and cancel G w only when w is constant",
                    ));
                }
                Some(Actuator { lag, gain, in_design })
            }
        })
    }
}

/// Matrix entries of one subsystem: numbers, or expressions over its parameters and premises.
struct EntryParser<'a> {
    ctx: &'a Ctx<'a>,
    key: &'a str,
    params: &'a IndexMap<String, f64>,
    premises: &'a [Premise],
    all_signals: &'a HashSet<&'a str>,
}

impl EntryParser<'_> {
    fn entry(&self, mk: &str, label: String, v: &SValue) -> Result<Entry> {
        let premise_index = |n: &str| self.premises.iter().position(|p| p.name == n);
        let premise_names: Vec<&str> = self.premises.iter().map(|p| p.name.as_str()).collect();
        let expr = match v.get_ref() {
            RawValue::Num(x) => Expr::constant(self.ctx.finite(&label, v.span(), *x)?),
            RawValue::Text(t) => Expr::parse(t).map_err(|msg| {
                self.ctx
                    .err(&label, Some(v.span()), format!("cannot parse expression '{t}': {msg}"))
            })?,
        };
        let text = expr.text().to_string();
        BoundExpr::bind_parameters(expr, self.params, premise_index).map(|expr| Entry { key: label.clone(), location: Some(self.ctx.line_col(&v.span())), expr }).map_err(|unknown| {
            let hint = if self.all_signals.contains(unknown.as_str()) {
                format!("'{unknown}' is a signal but not a premise of this subsystem: declare it in {}.premises to make the entry state-dependent", self.key)
            } else {
                format!("expected a parameter or a premise of {} ({})", self.key, if premise_names.is_empty() { "none declared".to_string() } else { premise_names.join(", ") })
            };
            self.ctx.err(&label, Some(v.span()), format!("unknown name '{unknown}' in {mk} entry '{text}'; {hint}"))
        })
    }

    fn matrix(&self, mk: &str, raw: &SMatrix, rows: usize, cols: usize, what: &str) -> Result<Vec<Vec<Entry>>> {
        let mkey = format!("{}.{mk}", self.key);
        let r = raw.get_ref();
        if r.len() != rows {
            return Err(self.ctx.err(
                &mkey,
                Some(raw.span()),
                format!("expected {rows} rows ({what}), got {}", r.len()),
            ));
        }
        r.iter()
            .enumerate()
            .map(|(i, row)| {
                if row.len() != cols {
                    return Err(self.ctx.err(
                        &mkey,
                        Some(raw.span()),
                        format!(
                            "row {} has {} entries; expected {cols} ({})",
                            i + 1,
                            row.len(),
                            column_meaning(mk)
                        ),
                    ));
                }
                row.iter()
                    .enumerate()
                    .map(|(j, v)| self.entry(mk, format!("{mkey} (row {}, column {})", i + 1, j + 1), v))
                    .collect()
            })
            .collect()
    }

    /// `A` and `B` with premises, or explicit vertices (then no premises and no G).
    fn system_matrices(&self, rs: &RawSubsystem, n: usize, m: usize) -> Result<SystemMatrices> {
        Ok(match (&rs.a, &rs.b, &rs.vertices) {
            (Some(a), Some(b), None) => (
                self.matrix("A", a, n, n, "one per state: A must be square")?,
                self.matrix("B", b, n, m, "one per state")?,
                None,
            ),
            (None, None, Some(vs)) => {
                if !self.premises.is_empty() {
                    return Err(self.ctx.err(format!("{}.vertices", self.key), Some(vs.span()), "explicit vertices take no premises (their memberships are not modeled): remove premises or write A and B in the premises"));
                }
                if vs.get_ref().is_empty() {
                    return Err(self.ctx.err(
                        format!("{}.vertices", self.key),
                        Some(vs.span()),
                        "expected at least one vertex { A = ..., B = ... }",
                    ));
                }
                if let Some(g) = &rs.g {
                    return Err(self.ctx.err(
                        format!("{}.G", self.key),
                        Some(g.span()),
                        "G is not supported with explicit vertices",
                    ));
                }
                let v = vs
                    .get_ref()
                    .iter()
                    .enumerate()
                    .map(|(i, rv)| {
                        Ok((
                            self.matrix(
                                &format!("vertices[{i}].A"),
                                &rv.a,
                                n,
                                n,
                                "one per state: A must be square",
                            )?,
                            self.matrix(&format!("vertices[{i}].B"), &rv.b, n, m, "one per state")?,
                        ))
                    })
                    .collect::<Result<Vec<_>>>()?;
                (Vec::new(), Vec::new(), Some(v))
            }
            (_, _, Some(vs)) => {
                return Err(self.ctx.err(
                    format!("{}.vertices", self.key),
                    Some(vs.span()),
                    "give either A and B (with premises) or vertices, not both",
                ));
            }
            (None, _, None) => {
                return Err(self.ctx.err(
                    format!("{}.A", self.key),
                    None,
                    "missing field `A` (or give vertices = [...])",
                ));
            }
            (_, None, None) => {
                return Err(self.ctx.err(
                    format!("{}.B", self.key),
                    None,
                    "missing field `B` (or give vertices = [...])",
                ));
            }
        })
    }

    /// `G` (states × external), which needs the external signals it multiplies.
    fn external_matrix(&self, rs: &RawSubsystem, n: usize, n_external: usize) -> Result<Option<Vec<Vec<Entry>>>> {
        Ok(match &rs.g {
            Some(g) => {
                if n_external == 0 {
                    return Err(self.ctx.err(
                        format!("{}.G", self.key),
                        Some(g.span()),
                        format!("G needs the external signals it multiplies: add {}.external", self.key),
                    ));
                }
                Some(self.matrix("G", g, n, n_external, "one per state")?)
            }
            None => None,
        })
    }

    /// The constant term `c` (one entry per state).
    fn constant_term(&self, rs: &RawSubsystem, n: usize) -> Result<Option<Vec<Entry>>> {
        Ok(match &rs.c {
            Some(c) => {
                if c.get_ref().len() != n {
                    return Err(self.ctx.err(
                        format!("{}.c", self.key),
                        Some(c.span()),
                        format!("expected {n} entries (one per state), got {}", c.get_ref().len()),
                    ));
                }
                Some(
                    c.get_ref()
                        .iter()
                        .enumerate()
                        .map(|(i, v)| self.entry("c", format!("{}.c (row {})", self.key, i + 1), v))
                        .collect::<Result<Vec<_>>>()?,
                )
            }
            None => None,
        })
    }
}
