//! The constraints and objective of a constrained continuous design (theory.md §10): input
//! bounds around a feedforward, the invariant ellipsoid inside the premise box, required
//! steps inside it, the direction whose certified step is maximized, and the decay search.
use super::raw::RawDesign;
use super::{Ctx, Subsystem};
use crate::error::Result;
use crate::expr::tree::Node;
use indexmap::IndexMap;

/// A face of the premise box the invariant ellipsoid must stay inside (`box = true`): the
/// premise is the state itself, or a declared box of states proved to keep it in its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxFace {
    /// The premise the face comes from.
    pub premise: String,
    /// Index into the design-model states.
    pub state: usize,
    /// Lower face (< 0: the regulation point lies inside).
    pub lo: f64,
    /// Upper face (> 0).
    pub hi: f64,
}

impl BoxFace {
    /// The half-width the ellipsoid may use around the origin: `min(hi, −lo)`.
    pub fn half_width(&self) -> f64 {
        self.hi.min(-self.lo)
    }
}

/// A limit on the total input (feedforward plus feedback).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputBound {
    /// Index into the subsystem's inputs.
    pub input: usize,
    /// Lower limit.
    pub lo: f64,
    /// Upper limit.
    pub hi: f64,
    /// The feedforward the feedback acts around (strictly inside `[lo, hi]`).
    pub feedforward: f64,
}

impl InputBound {
    /// The room for the feedback part: `min(hi − ff, ff − lo)`.
    pub fn room(&self) -> f64 {
        (self.hi - self.feedforward).min(self.feedforward - self.lo)
    }
}

/// What a constrained Theorem 1/3 design adds (theory.md §10). Empty: the unconstrained
/// design, normalized by `X ⪰ I`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Constraints {
    /// Input bounds, one per bounded input.
    pub input_bounds: Vec<InputBound>,
    /// The premise-box faces (`box = true`).
    pub faces: Vec<BoxFace>,
    /// Required steps (initial errors) `(state index, name, size)` inside the ellipsoid.
    pub steps: Vec<(usize, String, f64)>,
    /// The state whose certified step is maximized.
    pub maximize_step: Option<(usize, String)>,
    /// Search the largest verified decay rate (bisection steered by the probes' τ).
    pub decay_search: bool,
}

impl Constraints {
    /// No constraint and no objective: the unconstrained design.
    pub fn is_empty(&self) -> bool {
        self.input_bounds.is_empty() && self.faces.is_empty() && self.steps.is_empty() && self.maximize_step.is_none()
    }
}

impl Ctx<'_> {
    /// `input_bounds = [[lo, hi], ...]`, one pair per input, each containing its feedforward.
    pub(super) fn input_bounds(
        &self,
        key: &str,
        rd: &RawDesign,
        sub: &Subsystem,
        feedforward: &[f64],
        params: &IndexMap<String, f64>,
    ) -> Result<Option<Vec<(f64, f64)>>> {
        let Some(b) = &rd.input_bounds else { return Ok(None) };
        let m = sub.inputs.len();
        let bk = format!("{key}.input_bounds");
        if b.get_ref().len() != m {
            return Err(self.err(
                &bk,
                Some(b.span()),
                format!("expected {m} pairs [lo, hi] (one per input: {})", sub.inputs.join(", ")),
            ));
        }
        let mut out = Vec::new();
        for (i, pair) in b.get_ref().iter().enumerate() {
            if pair.len() != 2 {
                return Err(self.err(&bk, Some(b.span()), format!("entry {} must be [lo, hi]", i + 1)));
            }
            let lo = self.number(&format!("{bk}[{i}][0]"), &pair[0], params)?;
            let hi = self.number(&format!("{bk}[{i}][1]"), &pair[1], params)?;
            if lo >= hi {
                return Err(self.err(
                    &bk,
                    Some(b.span()),
                    format!("input {}: expected lo < hi, got [{lo}, {hi}]", sub.inputs[i]),
                ));
            }
            if !(lo < feedforward[i] && feedforward[i] < hi) {
                return Err(self.err(
                    &bk,
                    Some(b.span()),
                    format!(
                        "input {}: the feedforward {} must lie strictly inside [{lo}, {hi}]",
                        sub.inputs[i], feedforward[i]
                    ),
                ));
            }
            out.push((lo, hi));
        }
        Ok(Some(out))
    }

    /// `feedforward = [...]`, one per input (zeros when absent).
    pub(super) fn feedforward(
        &self,
        key: &str,
        rd: &RawDesign,
        sub: &Subsystem,
        params: &IndexMap<String, f64>,
    ) -> Result<Vec<f64>> {
        match &rd.feedforward {
            Some(f) => self.vector(
                &format!("{key}.feedforward"),
                f,
                sub.inputs.len(),
                &format!("one per input: {}", sub.inputs.join(", ")),
                params,
            ),
            None => Ok(vec![0.0; sub.inputs.len()]),
        }
    }

    /// The constraints of a Theorem 1/3/4 design; `alpha_search` says whether
    /// `decay_search` is the search for the largest α (Theorems 1, 3) — for Theorem 4 it is
    /// the search for the smallest λ, checked with its decay.
    pub(super) fn constraints(
        &self,
        key: &str,
        rd: &RawDesign,
        sub: &Subsystem,
        params: &IndexMap<String, f64>,
        alpha_search: bool,
    ) -> Result<Constraints> {
        let states = design_states(sub);
        let feedforward = self.feedforward(key, rd, sub, params)?;
        let input_bounds = self
            .input_bounds(key, rd, sub, &feedforward, params)?
            .map(|b| {
                b.into_iter()
                    .enumerate()
                    .map(|(input, (lo, hi))| InputBound {
                        input,
                        lo,
                        hi,
                        feedforward: feedforward[input],
                    })
                    .collect()
            })
            .unwrap_or_default();
        if rd.feedforward.is_some() && rd.input_bounds.is_none() {
            return Err(self.err(
                format!("{key}.feedforward"),
                rd.feedforward.as_ref().map(|f| f.span()),
                "a feedforward only matters with input_bounds (the room the feedback has is measured from it)",
            ));
        }
        let faces = match &rd.in_box {
            Some(b) if *b.get_ref() => self.faces(key, b.span(), sub, &states)?,
            _ => Vec::new(),
        };
        let mut steps = Vec::new();
        if let Some(s) = &rd.steps {
            for (name, v) in s.get_ref() {
                let k = format!("{key}.steps.{name}");
                let idx = self.state_index(&k, v.span(), name, &states)?;
                let size = self.positive(&k, v, params, "a required step")?;
                // its square sets the ellipsoid's scale and the strictness margin (theory.md §10)
                if size < 1.0 / crate::limits::MAX_MAGNITUDE {
                    return Err(self.err(
                        &k,
                        Some(v.span()),
                        format!("a required step of {size:e} is below the magnitude tsfc can compute with (1e-15: its square, the ellipsoid's size, would lose the data's digits); rescale the units"),
                    ));
                }
                steps.push((idx, name.clone(), size));
            }
        }
        let maximize_step = match &rd.maximize_step {
            Some(s) => Some((
                self.state_index(&format!("{key}.maximize_step"), s.span(), s.get_ref(), &states)?,
                s.get_ref().clone(),
            )),
            None => None,
        };
        let decay_search = alpha_search && rd.decay_search.as_ref().is_some_and(|b| *b.get_ref());
        let c = Constraints {
            input_bounds,
            faces,
            steps,
            maximize_step,
            decay_search,
        };
        self.check_constraints(key, rd, &c)?;
        Ok(c)
    }

    /// What the constraints need to be a well-posed problem.
    fn check_constraints(&self, key: &str, rd: &RawDesign, c: &Constraints) -> Result<()> {
        if c.decay_search {
            let span = rd.decay_search.as_ref().map(|b| b.span());
            if rd.alpha.is_some() {
                return Err(self.err(
                    format!("{key}.decay_search"),
                    span,
                    "give alpha or decay_search = true, not both",
                ));
            }
            if c.input_bounds.is_empty() {
                return Err(self.err(
                    format!("{key}.decay_search"),
                    span,
                    "decay_search needs input_bounds: without an input bound every decay rate is feasible at growing gains (theory.md §10)",
                ));
            }
            if c.steps.is_empty() {
                return Err(self.err(
                    format!("{key}.decay_search"),
                    span,
                    "decay_search needs steps = { state = size, ... }: without a required error the ellipsoid shrinks as the rate grows, so the bounds hold at any rate and the search ends where the strictness margin stops it, with a step of almost nothing (theory.md §10)",
                ));
            }
        }
        let limited = !c.input_bounds.is_empty() || !c.faces.is_empty();
        if limited && c.steps.is_empty() && c.maximize_step.is_none() {
            return Err(self.err(
                key.to_string(),
                Some(rd.theorem.span()),
                "a design with input_bounds or box = true needs steps = { state = size, ... } (required inside the certified ellipsoid) or maximize_step = \"state\" (the objective): otherwise nothing keeps the ellipsoid from shrinking to nothing",
            ));
        }
        Ok(())
    }

    fn state_index(&self, key: &str, span: std::ops::Range<usize>, name: &str, states: &[String]) -> Result<usize> {
        states.iter().position(|s| s == name).ok_or_else(|| {
            self.err(
                key,
                Some(span),
                format!("unknown state '{name}'; expected one of: {}", states.join(", ")),
            )
        })
    }

    /// The faces of the premise box as state bounds: a premise equal to a state, or a premise
    /// with a declared (proved) box of states. Premises on signals that are not states cannot
    /// be kept by the design (the certified region states them as assumptions).
    pub(super) fn faces(
        &self,
        key: &str,
        span: std::ops::Range<usize>,
        sub: &Subsystem,
        states: &[String],
    ) -> Result<Vec<BoxFace>> {
        let bk = format!("{key}.box");
        let mut out = Vec::new();
        for p in &sub.premises {
            let mut bounds: Vec<(String, f64, f64)> = Vec::new();
            if let Some(b) = &p.state_box {
                bounds.extend(b.iter().map(|(v, [lo, hi])| (v.clone(), *lo, *hi)));
            } else if let Node::Var(v) = p.expr.tree() {
                bounds.push((v.clone(), p.lo, p.hi));
            } else {
                let mut vars = Vec::new();
                p.expr.tree().vars(&mut vars);
                if !vars.is_empty() && vars.iter().all(|v| states.contains(v)) {
                    return Err(self.err(
                        &bk,
                        Some(span),
                        format!(
                            "premise {} = {} is a nonlinear function of the states {}: declare a box of them on the premise (box = {{ {} = [lo, hi] }}) so the ellipsoid can be kept inside its faces",
                            p.name,
                            p.expr.text(),
                            vars.join(", "),
                            vars[0]
                        ),
                    ));
                }
                continue;
            }
            for (v, lo, hi) in bounds {
                let Some(state) = states.iter().position(|s| *s == v) else {
                    continue;
                };
                if !(lo < 0.0 && 0.0 < hi) {
                    return Err(self.err(
                        &bk,
                        Some(span),
                        format!(
                            "premise {}: its box [{lo}, {hi}] on {v} does not contain the regulation point 0, so no ellipsoid around it fits inside",
                            p.name
                        ),
                    ));
                }
                out.push(BoxFace {
                    premise: p.name.clone(),
                    state,
                    lo,
                    hi,
                });
            }
        }
        if out.is_empty() {
            return Err(self.err(
                &bk,
                Some(span),
                format!(
                    "box = true, but no premise of subsystem '{}' is a state or has a declared box of states: nothing to keep the ellipsoid inside",
                    sub.name
                ),
            ));
        }
        Ok(out)
    }
}

/// The design-model states: the subsystem's, the actuator outputs `act_<u>` when the actuator
/// is in the design model (theory.md §11), then its integral states `int_<y>`.
pub(super) fn design_states(sub: &Subsystem) -> Vec<String> {
    let mut states = sub.states.clone();
    if sub.design_actuator().is_some() {
        states.extend(sub.inputs.iter().map(|u| super::Actuator::state_name(u)));
    }
    states.extend(sub.integral.iter().map(|&k| format!("int_{}", sub.states[k])));
    states
}
