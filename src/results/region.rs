//! The certified region (theory.md §9) of a results file's verified designs, from the file's
//! own claim, premises and the input limits the design knows; and the cascade check between
//! designs whose premises read each other's states.
use super::{DesignResult, ResultsFile, SpecInfo, Verdict, claim_of};
use crate::expr::Expr;
use crate::expr::interval::Interval;
use crate::region::{
    CascadeCheck, CertifiedRegion, InputLimit, PremiseInput, RegionInput, cascade_check, certified_region,
};

fn premises(d: &DesignResult, spec: &SpecInfo) -> Result<Vec<PremiseInput>, String> {
    d.premises
        .iter()
        .map(|p| {
            let e = Expr::parse(&p.expr).map_err(|m| format!("premise {}: {m}", p.name))?;
            let node = e.tree().clone().substitute(&|name| spec.parameters.get(name).copied());
            // A box read from a file is proved again, not trusted.
            if let Some(b) = &p.state_box {
                let r = node.enclose(&|n| b.get(n).map(|&[l, h]| Interval::new(l, h)))?;
                if !r.inside(p.bounds[0], p.bounds[1]) {
                    return Err(format!(
                        "premise {}: its box does not keep it in [{}, {}] (enclosure [{}, {}])",
                        p.name, p.bounds[0], p.bounds[1], r.lo, r.hi
                    ));
                }
            }
            Ok(PremiseInput {
                name: p.name.clone(),
                node,
                text: p.expr.clone(),
                lo: p.bounds[0],
                hi: p.bounds[1],
                state_box: p
                    .state_box
                    .as_ref()
                    .map(|b| b.iter().map(|(v, &[l, h])| (v.clone(), l, h)).collect()),
            })
        })
        .collect()
}

/// The limits the design knows (its MPC input bounds around its feedforward), and, as stated
/// assumptions, the rotor-chain limits it cannot include (no feedforward stated).
fn limits(d: &DesignResult, spec: &SpecInfo) -> (Vec<InputLimit>, Vec<String>) {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    for b in d.constraints.iter().flat_map(|c| &c.input_bounds) {
        if let Some(input) = d.inputs.iter().position(|i| *i == b.input) {
            out.push(InputLimit {
                input,
                lo: b.bounds[0],
                hi: b.bounds[1],
                feedforward: b.feedforward,
                source: "the design's input_bounds".into(),
            });
        }
    }
    if let Some(m) = &d.mpc
        && let Some(b) = &m.input_bounds
    {
        for (j, [lo, hi]) in b.iter().enumerate() {
            let feedforward = m.feedforward.get(j).copied().unwrap_or(0.0);
            out.push(InputLimit {
                input: j,
                lo: *lo,
                hi: *hi,
                feedforward,
                source: "the design's input_bounds".into(),
            });
        }
    }
    for a in &spec.actuators {
        for (name, [lo, hi]) in &a.limits {
            let Some(j) = d.inputs.iter().position(|i| i == name) else {
                continue;
            };
            if out.iter().any(|l| l.input == j) {
                continue;
            }
            match &d.mpc {
                Some(m) => out.push(InputLimit {
                    input: j,
                    lo: *lo,
                    hi: *hi,
                    feedforward: m.feedforward.get(j).copied().unwrap_or(0.0),
                    source: format!("actuators.{}", a.name),
                }),
                None => notes.push(format!(
                    "input {name} is limited to [{lo}, {hi}] by actuators.{}, which is not part of the level (the design states no feedforward): the computed input is assumed applied",
                    a.name
                )),
            }
        }
    }
    (out, notes)
}

/// The certified region of one design (`None` unless it is verified).
pub fn region_of(d: &DesignResult, spec: &SpecInfo) -> Result<Option<CertifiedRegion>, String> {
    if d.verdict != Verdict::Feasible {
        return Ok(None);
    }
    let claim = claim_of(d)?;
    let (limits, assumptions) = limits(d, spec);
    let input = RegionInput {
        claim: &claim,
        states: &d.states,
        integral_states: d.model.integral_outputs.len(),
        inputs: &d.inputs,
        premises: premises(d, spec)?,
        redundant: d.model.redundant_premises.clone(),
        limits,
        assumptions,
    };
    certified_region(&input).map(Some)
}

/// Where a design's stated certified region is not the one rebuilt from the file's own
/// claim, premises and limits ([`region_of`], with [`cascade_of`]): each number the file
/// states that differs (level, steps, initial errors, peak inputs, extents, the cascade's
/// ranges; relative 1e-6), and what it says in words: the assumptions, the scope, the binding
/// constraint and the cascade's verdicts. Why: the region is a claim like the certificate; a
/// hand-edited or stale one must not pass `verify` or reach generated code, and dropping an
/// assumption or a cascade that fails claims more than was proved. The words are compared
/// when `same_version` (another version may word them otherwise); then only the file's
/// assumptions must be at least as many as the rebuilt ones.
pub fn region_mismatches(stated: &CertifiedRegion, rebuilt: &CertifiedRegion, same_version: bool) -> Vec<String> {
    let mut out: Vec<String> = differs("the level", stated.level, rebuilt.level).into_iter().collect();
    let groups = [
        (
            "step",
            steps(&stated.steps, |s| s.max_step),
            steps(&rebuilt.steps, |s| s.max_step),
        ),
        (
            "positive step",
            steps(&stated.steps, |s| s.positive),
            steps(&rebuilt.steps, |s| s.positive),
        ),
        (
            "negative step",
            steps(&stated.steps, |s| s.negative),
            steps(&rebuilt.steps, |s| s.negative),
        ),
        (
            "initial error",
            extents(&stated.initial_errors),
            extents(&rebuilt.initial_errors),
        ),
        ("peak input", peaks(&stated.peak_inputs), peaks(&rebuilt.peak_inputs)),
        ("extent", extents(&stated.extents), extents(&rebuilt.extents)),
    ];
    // the constraints are named in words, which another version may choose otherwise
    let levels = (
        "constraint level",
        levels(&stated.constraints),
        levels(&rebuilt.constraints),
    );
    let groups = groups.into_iter().chain(same_version.then_some(levels));
    // Only the numbers the file states are compared: an entry it leaves out (an older file
    // without initial errors, say) claims nothing.
    for (what, a, b) in groups {
        for (n, v) in a {
            out.extend(match b.iter().find(|(m, _)| *m == n) {
                Some((_, w)) => differs(&format!("the {what} of {n}"), v, *w),
                None => Some(format!(
                    "certified region: the file states a {what} of {n}, which its claim does not give"
                )),
            });
        }
    }
    out.extend(cascade_mismatches(&stated.cascade, &rebuilt.cascade, same_version));
    if same_version {
        out.extend(wording_mismatches(stated, rebuilt));
    } else if stated.assumptions.len() < rebuilt.assumptions.len() {
        out.push(format!(
            "certified region: the file states {} assumptions, its claim needs {}",
            stated.assumptions.len(),
            rebuilt.assumptions.len()
        ));
    }
    out
}

/// What the region says in words, compared exactly: every assumption the rebuild needs is
/// stated (more is stating less), and the scope, the Lyapunov function and the binding
/// constraint are the rebuilt ones.
fn wording_mismatches(stated: &CertifiedRegion, rebuilt: &CertifiedRegion) -> Vec<String> {
    let mut out: Vec<String> = (rebuilt.assumptions.iter())
        .filter(|a| !stated.assumptions.contains(a))
        .map(|a| format!("certified region: the file leaves out the assumption \"{a}\""))
        .collect();
    let texts = [
        ("scope", Some(&stated.scope), Some(&rebuilt.scope)),
        ("Lyapunov function", Some(&stated.lyapunov), Some(&rebuilt.lyapunov)),
        ("binding constraint", stated.binding.as_ref(), rebuilt.binding.as_ref()),
    ];
    for (what, a, b) in texts {
        if a != b {
            let shown = |t: Option<&String>| t.map_or("none".to_string(), |t| format!("\"{t}\""));
            out.push(format!(
                "certified region: the {what} is {} in the file, {} from its own claim",
                shown(a),
                shown(b)
            ));
        }
    }
    out
}

/// The cascade checks the file states against the rebuilt ones, by premise and design: the
/// range (relative 1e-6) and the verdict; with `complete`, also every rebuilt check must be
/// stated (leaving out a design whose set does not keep the premise in its box hides it).
fn cascade_mismatches(stated: &[CascadeCheck], rebuilt: &[CascadeCheck], complete: bool) -> Vec<String> {
    let same = |a: &CascadeCheck, b: &CascadeCheck| a.premise == b.premise && a.design == b.design;
    let mut out = Vec::new();
    for c in stated {
        let name = format!("the cascade check of premise {} over {}", c.premise, c.design);
        let Some(r) = rebuilt.iter().find(|r| same(r, c)) else {
            out.push(format!(
                "certified region: the file states {name}, which its claim does not give"
            ));
            continue;
        };
        if c.keeps_inside != r.keeps_inside {
            out.push(format!(
                "certified region: {name} says keeps_inside = {} in the file, {} from the designs' own claims",
                c.keeps_inside, r.keeps_inside
            ));
        }
        for k in 0..2 {
            out.extend(differs(
                &format!("{name}'s range [{k}]"),
                c.range.map(|v| v[k]),
                r.range.map(|v| v[k]),
            ));
        }
    }
    if complete {
        out.extend(
            (rebuilt.iter())
                .filter(|r| !stated.iter().any(|c| same(c, r)))
                .map(|r| {
                    format!(
                        "certified region: the file leaves out the cascade check of premise {} over {} (keeps_inside = {})",
                        r.premise, r.design, r.keeps_inside
                    )
                }),
        );
    }
    out
}

/// The failure when a stated number is not the rebuilt one (relative 1e-6; `None` is
/// unbounded).
fn differs(what: &str, stated: Option<f64>, rebuilt: Option<f64>) -> Option<String> {
    let same = match (stated, rebuilt) {
        (Some(x), Some(y)) => super::stated::within(x, y, 1e-6, 1e-12),
        (None, None) => true,
        _ => false,
    };
    (!same).then(|| {
        format!(
            "certified region: {what} is {} in the file, {} from its own claim",
            shown(stated),
            shown(rebuilt)
        )
    })
}

fn shown(v: Option<f64>) -> String {
    v.map_or("unbounded".into(), |x| format!("{x:.6e}"))
}

fn steps(
    v: &[crate::region::CertifiedStep],
    size: fn(&crate::region::CertifiedStep) -> Option<f64>,
) -> Vec<(String, Option<f64>)> {
    v.iter().map(|s| (s.state.clone(), size(s))).collect()
}

fn extents(v: &[crate::region::StateExtent]) -> Vec<(String, Option<f64>)> {
    v.iter().map(|e| (e.state.clone(), e.max_abs)).collect()
}

fn levels(v: &[crate::region::LevelConstraint]) -> Vec<(String, Option<f64>)> {
    v.iter().map(|c| (c.constraint.clone(), c.level)).collect()
}

fn peaks(v: &[crate::region::PeakInput]) -> Vec<(String, Option<f64>)> {
    v.iter().map(|p| (p.input.clone(), p.peak)).collect()
}

/// Sets every verified design's certified region, then the cascade checks: a premise on
/// states of another design is checked against that design's certified set. A region that
/// cannot be computed is a warning on its design (the design stays verified; it states no
/// region).
pub fn add_regions(results: &mut ResultsFile) {
    let spec = &results.spec;
    let regions: Vec<Option<CertifiedRegion>> = (results.designs.iter_mut())
        .map(|d| {
            let r = region_of(d, spec).unwrap_or_else(|e| {
                d.warnings.push(format!("no certified region: {e}"));
                None
            });
            d.certified_region = r.clone();
            r
        })
        .collect();
    for i in 0..results.designs.len() {
        let checks = cascade_of(i, &results.designs, &regions, spec);
        if let Some(r) = results.designs[i].certified_region.as_mut() {
            r.cascade = checks;
        }
    }
}

/// The cascade checks of design `i`: each of its premises that reads signals other than its
/// own states, enclosed over every other design's certified set (`regions[j]`; `None`: no
/// region) along the states it reads.
pub fn cascade_of(
    i: usize,
    designs: &[DesignResult],
    regions: &[Option<CertifiedRegion>],
    spec: &SpecInfo,
) -> Vec<CascadeCheck> {
    let Ok(ps) = premises(&designs[i], spec) else {
        return Vec::new();
    };
    let mut checks = Vec::new();
    for p in &ps {
        if !reads_other_signals(p, &designs[i]) {
            continue;
        }
        for (j, other) in designs.iter().enumerate() {
            if j != i
                && let Some(r) = &regions[j]
            {
                checks.extend(cascade_check(p, &other.name, r));
            }
        }
    }
    checks
}

/// Whether design `d` has a premise that reads signals other than its own states.
pub fn has_cascade(d: &DesignResult, spec: &SpecInfo) -> bool {
    premises(d, spec).is_ok_and(|ps| ps.iter().any(|p| reads_other_signals(p, d)))
}

fn reads_other_signals(p: &PremiseInput, d: &DesignResult) -> bool {
    let mut vars = Vec::new();
    p.node.vars(&mut vars);
    !vars.iter().all(|v| d.states.contains(v))
}
