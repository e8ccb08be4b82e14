//! What a results file states beside its certificate, compared with what its own matrices
//! give: the verification block (recomputed by `verify`), a Theorem 4 decay (from λ), the
//! measured-input compensation (from G_i), the actuator lag (from the actuator rows), the
//! redundant premises (from the rule pairs) and the common-B flag (from the B_i). Why:
//! these are claims a reader or a CI script takes from the raw JSON, and some reach generated
//! code; a hand-edited or stale one must not pass `verify`, even though the verdict itself
//! comes from the recomputation.
use super::{CompensationInfo, DecayInfo, DesignResult, DiscretizationInfo, Rows, RuleResult};
use crate::verify::Verification;
use serde_json::{Map, Value};

/// Whether `x` and `y` agree to `rel` of the larger magnitude plus `abs` (every comparison
/// of a stated number with its recomputation here and in the region check).
pub(super) fn within(x: f64, y: f64, rel: f64, abs: f64) -> bool {
    (x - y).abs() <= rel * x.abs().max(y.abs()) + abs
}

/// At most this many differing numbers are named (a changed matrix changes them all).
const MAX_NAMED: usize = 6;

/// Where the stated verification differs from the recomputed one. Only what the file states
/// is compared (a null or an absent entry claims nothing), except the theorem's own rebuild,
/// which needs the theorem's builder and is recomputed by `synth` only.
pub fn verification_mismatches(stated: &Verification, rebuilt: &Verification) -> Vec<String> {
    let (Ok(mut a), Ok(b)) = (serde_json::to_value(stated), serde_json::to_value(rebuilt)) else {
        return vec!["verification: cannot be compared (not serializable)".into()];
    };
    if let Some(o) = a.as_object_mut() {
        o.remove("theorem_rebuild");
    }
    let mut out = Vec::new();
    walk("verification", "", &a, &b, &Scales::default(), &mut out);
    if out.len() > MAX_NAMED {
        let more = out.len() - MAX_NAMED;
        out.truncate(MAX_NAMED);
        out.push(format!("verification: {more} more stated values differ"));
    }
    out
}

/// Where a Theorem 4 design's stated decay is not what its λ (the number the certificate is
/// checked with) gives: the pole radius `√λ` and the rate `α = −ln λ / (2T)` (theory.md §6).
/// Why: a reader takes α from the file, and an edited α or radius would otherwise pass.
pub fn decay_mismatches(decay: &DecayInfo, period: Option<f64>) -> Vec<String> {
    let alpha = period.map_or(f64::NAN, |t| -decay.lambda.ln() / (2.0 * t));
    let same = |x: f64, y: f64| (x.is_nan() && y.is_nan()) || within(x, y, 1e-9, 0.0);
    let mut out = Vec::new();
    if !same(decay.radius, decay.lambda.sqrt()) {
        out.push(format!(
            "decay.radius is {:.6e} in the file, {:.6e} from its lambda (sqrt(lambda))",
            decay.radius,
            decay.lambda.sqrt()
        ));
    }
    if !same(decay.alpha, alpha) {
        out.push(format!(
            "decay.alpha is {:.6e} in the file, {:.6e} from its lambda and period (-ln(lambda) / (2 T))",
            decay.alpha, alpha
        ));
    }
    out
}

/// The largest residual a matched compensation may have, as the model accepts it.
const COMPENSATION_TOLERANCE: f64 = 1e-9;

/// Where the measured-input compensation a file states does not cancel its own G_i:
/// `max_i ‖B_i Γ_i + G_i‖ / (1 + ‖G_i‖)` (max-abs norms, theory.md §2) recomputed from the
/// file's B_i, Γ_i and G_i must be matched and equal the stated `max_residual`. Why: Γ_i is
/// part of the generated law, and an edited one would otherwise reach code. Returns the
/// failures and, for a file without G_i (written before it was stated), a note.
pub fn compensation_mismatches(c: &CompensationInfo, rules: &[RuleResult]) -> (Vec<String>, Option<String>) {
    let mut worst: f64 = 0.0;
    let mut out = Vec::new();
    for (gr, rule) in c.rules.iter().zip(rules) {
        let Some(g) = &gr.g else {
            return (
                Vec::new(),
                Some("the compensation Gamma_i is not re-checked: the file states no G_i".into()),
            );
        };
        let r = residual(&rule.b, &gr.gamma, g);
        if r > COMPENSATION_TOLERANCE {
            out.push(format!(
                "compensation, rule {}: B_i Gamma_i = -G_i fails (residual {r:.3e} > {COMPENSATION_TOLERANCE:e})",
                gr.index
            ));
        }
        worst = worst.max(r);
    }
    if !within(c.max_residual, worst, 1e-6, 1e-14) {
        out.push(format!(
            "compensation.max_residual is {:.6e} in the file, {worst:.6e} from its own B_i, Gamma_i and G_i",
            c.max_residual
        ));
    }
    (out, None)
}

/// `max_abs(B Γ + G) / (1 + max_abs(G))`; the shapes were checked when the file was read.
fn residual(b: &Rows, gamma: &Rows, g: &Rows) -> f64 {
    let big_g = g.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst: f64 = 0.0;
    for (b_row, g_row) in b.iter().zip(g) {
        for (c, gv) in g_row.iter().enumerate() {
            let bg: f64 = b_row.iter().zip(gamma).map(|(bk, gk)| bk * gk[c]).sum();
            worst = worst.max((bg + gv).abs());
        }
    }
    worst / (1.0 + big_g)
}

/// Where the actuator lag a file states (`model.actuator`: time constant τ and gain g, which
/// the generated law's actuator estimate runs) is not the one in its own matrices. Each
/// input's actuator state `act_u` has the row `u̇_a = (−u_a + g u)/τ` (theory.md §11), so
/// per rule: `A[a,a] = −1/τ`, `B[a,u] = g/τ` in continuous time; `1 − T/τ`, `T g/τ` after
/// Euler; `e^{−T/τ}`, `g (1 − e^{−T/τ})` after ZOH. Why: an edited lag changes the generated
/// estimator, not the certificate, and would otherwise reach code.
pub fn actuator_mismatches(d: &DesignResult) -> Vec<String> {
    let Some(lag) = &d.model.actuator else {
        return Vec::new();
    };
    let (tau, gain) = (lag.lag, lag.gain);
    use crate::spec::Discretization;
    let expected = match (&d.discretization, sampled(d)) {
        (None, _) => Some((-1.0 / tau, gain / tau)),
        (_, Some((Discretization::Euler, t))) => Some((1.0 - t / tau, t * gain / tau)),
        (_, Some((Discretization::Zoh, t))) => Some(((-t / tau).exp(), gain * (1.0 - (-t / tau).exp()))),
        _ => None,
    };
    let Some((a_aa, b_au)) = expected else {
        return vec!["model.actuator: a lag on a model without a continuous form cannot be re-checked".into()];
    };
    let same = |x: f64, y: f64| within(x, y, 1e-9, 0.0);
    let mut out = Vec::new();
    for (j, u) in d.inputs.iter().enumerate() {
        let name = crate::spec::Actuator::state_name(u);
        let Some(a) = d.states.iter().position(|s| *s == name) else {
            out.push(format!("model.actuator: no state {name} for input {u}"));
            continue;
        };
        for r in &d.rules {
            let (x, y) = (r.a[a][a], r.b[a][j]);
            if !(same(x, a_aa) && same(y, b_au)) {
                out.push(format!(
                    "model.actuator (lag {tau}, gain {gain}) is not rule {}'s {name} row: A = {x:.6e}, B = {y:.6e}, expected {a_aa:.6e}, {b_au:.6e}",
                    r.index
                ));
                return out;
            }
        }
    }
    out
}

/// Where a premise the file calls redundant is not: its rules must come in pairs, the premise
/// at its upper and its lower bound with every other premise fixed, whose A_i, B_i (and G_i
/// and equilibrium inputs where stated) are the same (relative 1e-12, as the model decides
/// it). Why: a redundant premise's face is left out of the certified region (the TS model is
/// exact for any value of it), so a premise wrongly called redundant would enlarge the
/// region beyond where the model is exact.
pub fn redundancy_mismatches(d: &DesignResult) -> Vec<String> {
    let p = d.premises.len();
    let mut out = Vec::new();
    for name in &d.model.redundant_premises {
        let Some(j) = d.premises.iter().position(|pr| pr.name == *name) else {
            out.push(format!(
                "model.redundant_premises names {name}, which is not a premise of the design"
            ));
            continue;
        };
        let bit = 1usize << (p - 1 - j);
        let differs = (0..d.rules.len())
            .filter(|i| i & bit == 0)
            .find(|&i| !same_vertex(d, i, i | bit));
        if let Some(i) = differs {
            out.push(format!(
                "model.redundant_premises: {name} is not redundant (rules {} and {} differ)",
                i + 1,
                (i | bit) + 1
            ));
        }
    }
    out
}

/// Where `model.common_b` (every rule has the same B, so the pair conditions are implied) or
/// the compensation's `exact_for_blend` (which follows from it) is not what the file's B_i
/// give (relative 1e-12). Why: both are claims a reader takes about the model.
pub fn common_b_mismatches(d: &DesignResult) -> Vec<String> {
    let common = d.rules.windows(2).all(|w| same_rows(&w[0].b, &w[1].b));
    let mut out = Vec::new();
    if d.model.common_b != common {
        out.push(format!(
            "model.common_b is {} in the file, {common} from its own B_i",
            d.model.common_b
        ));
    }
    if let Some(c) = d.compensation.as_ref().filter(|c| c.exact_for_blend != common) {
        out.push(format!(
            "compensation.exact_for_blend is {} in the file, {common} from its own B_i",
            c.exact_for_blend
        ));
    }
    out
}

/// Where a design's sampled matrices are not what its continuous vertices and period give
/// (`A_d = I + T A`, `B_d = T B` after Euler; the exact hold after ZOH), or its integral rows
/// are not `[T C I]` in discrete time and `[C 0]` in continuous time (theory.md §3), with
/// zero input rows. Why: the period is what generated code samples at, and `I + T A` fits
/// any T, so an edited period would otherwise reach code with the rest of the file intact.
/// Returns the failures and, for a sampled design whose file states no continuous vertices
/// (written before they were stated), a note.
pub fn sampling_mismatches(d: &DesignResult) -> (Vec<String>, Option<String>) {
    let mut out = integral_mismatches(d);
    let Some((method, t)) = sampled(d) else {
        if let Some(r) = d.rules.iter().find(|r| r.continuous.is_some()) {
            out.push(format!(
                "rule {} states a continuous vertex, but the design was not sampled from one",
                r.index
            ));
        }
        return (out, None);
    };
    if d.rules.iter().any(|r| r.continuous.is_none()) {
        let note = "the sampling period is not re-checked: the file states no continuous vertices";
        return (out, Some(note.into()));
    }
    for r in &d.rules {
        if let Some(m) = sampled_mismatch(r, method, t) {
            out.push(m);
        }
        if out.len() > MAX_NAMED {
            break;
        }
    }
    (out, None)
}

/// How and at which period a design's matrices were sampled from continuous ones (`None`:
/// continuous, or written in discrete form).
fn sampled(d: &DesignResult) -> Option<(crate::spec::Discretization, f64)> {
    use crate::spec::Discretization;
    match (&d.discretization, d.period) {
        (Some(DiscretizationInfo::Euler), Some(t)) => Some((Discretization::Euler, t)),
        (Some(DiscretizationInfo::Zoh), Some(t)) => Some((Discretization::Zoh, t)),
        _ => None,
    }
}

/// A file's matrix (the shapes were checked when the file was read).
fn matrix(m: &Rows) -> faer::Mat<f64> {
    crate::linalg::from_rows(m, m.first().map_or(0, Vec::len))
}

/// The first entry of rule `r`'s `A`, `B` (plant and actuator rows) that its continuous
/// vertex, sampled at period `t`, does not give (relative 1e-9, with a round-off floor of
/// 1e-12 of the recomputed matrices' largest entry).
fn sampled_mismatch(r: &RuleResult, method: crate::spec::Discretization, t: f64) -> Option<String> {
    use crate::model::discretize::{euler, zoh};
    let c = r.continuous.as_ref()?;
    let (a, b) = (matrix(&c.a), matrix(&c.b));
    let (ad, bd) = match method {
        crate::spec::Discretization::Euler => euler(&a, &b, t),
        crate::spec::Discretization::Zoh => zoh(&a, &b, t),
    };
    let (n, m) = (ad.nrows(), bd.ncols());
    let largest = crate::linalg::max_abs(ad.as_ref()).max(crate::linalg::max_abs(bd.as_ref()));
    let same = |x: f64, y: f64| within(x, y, 1e-9, 1e-12 * largest);
    let method = if method == crate::spec::Discretization::Euler {
        "euler"
    } else {
        "zoh"
    };
    let differ = |what: &str, i: usize, j: usize, x: f64, y: f64| {
        Some(format!(
            "rule {}: {what} ({}, {}) is {x:.6e} in the file, {y:.6e} from its continuous vertex sampled ({method}) at period {t}",
            r.index,
            i + 1,
            j + 1
        ))
    };
    for i in 0..n {
        for j in 0..n {
            if !same(r.a[i][j], ad[(i, j)]) {
                return differ("A", i, j, r.a[i][j], ad[(i, j)]);
            }
        }
        for j in 0..m {
            if !same(r.b[i][j], bd[(i, j)]) {
                return differ("B", i, j, r.b[i][j], bd[(i, j)]);
            }
        }
    }
    None
}

/// Where an integral state's row is not `xi(k+1) = xi(k) + T y(k)` (discrete, any period
/// source) or `xi' = y` (continuous), with no input, or a plant row depends on it.
fn integral_mismatches(d: &DesignResult) -> Vec<String> {
    let q = d.model.integral_outputs.len();
    let n = d.states.len();
    let Some(nc) = n.checked_sub(q) else {
        return vec![format!("model.integral_outputs lists {q} outputs for {n} states")];
    };
    let (coupling, self_loop) = d.period.map_or((1.0, 0.0), |t| (t, 1.0));
    let mut out = Vec::new();
    for (k, y) in d.model.integral_outputs.iter().enumerate() {
        let row = nc + k;
        let Some(col) = d.states[..nc].iter().position(|s| s == y) else {
            out.push(format!("model.integral_outputs names {y}, which is not a plant state"));
            continue;
        };
        let expected = |j: usize| match j {
            _ if j == col => coupling,
            _ if j == row => self_loop,
            _ => 0.0,
        };
        let bad = d.rules.iter().find(|r| {
            (0..n).any(|j| !within(r.a[row][j], expected(j), 1e-12, 0.0))
                || r.b[row].iter().any(|&v| v != 0.0)
                || (0..nc).any(|i| r.a[i][row] != 0.0)
        });
        if let Some(r) = bad {
            out.push(format!(
                "rule {}: the integral state {} is not {} ({}, with no input and no plant row using it)",
                r.index,
                d.states[row],
                if d.period.is_some() {
                    "xi(k+1) = xi(k) + T y(k)"
                } else {
                    "xi' = y"
                },
                d.period.map_or("continuous".into(), |t| format!("T = {t}"))
            ));
        }
    }
    out
}

/// Where `model.uncontrollable_rules` is not what the rank and PBH tests give on the file's
/// own `A_i`, `B_i` (the tests `synth` ran, [`crate::model::controllability`]). Why: the list
/// is where `synth` warns that a rule is not controllable, and an emptied list hides that.
/// A rank decision whose deciding singular value lies within 100× of its tolerance can fall
/// either way on another machine: a disagreement there is a note, not a failure.
pub fn controllability_mismatches(d: &DesignResult) -> (Vec<String>, Vec<String>) {
    let (mut out, mut notes) = (Vec::new(), Vec::new());
    for r in &d.rules {
        let v = match crate::model::controllability::check_vertex(r.index, &[], &matrix(&r.a), &matrix(&r.b)) {
            Ok(v) => v,
            Err(e) => {
                out.push(format!("rule {}: the controllability test failed: {e}", r.index));
                continue;
            }
        };
        let stated = d.model.uncontrollable_rules.contains(&r.index);
        if stated != v.controllable {
            continue;
        }
        let near = |x: f64, tol: f64| x <= 100.0 * tol && x >= tol / 100.0;
        let what = format!(
            "model.uncontrollable_rules {} rule {}, but the rank and PBH tests on its A_i, B_i find it {}",
            if stated { "lists" } else { "omits" },
            r.index,
            if v.controllable {
                "controllable"
            } else {
                "not controllable"
            }
        );
        if near(v.sigma_min, v.rank_tolerance) || near(v.pbh_min_sigma, v.pbh_tolerance) {
            notes.push(format!(
                "{what} (a borderline decision: its singular value is within 100x of the tolerance)"
            ));
        } else {
            out.push(what);
        }
    }
    (out, notes)
}

/// Whether two matrices (rows) are equal to relative 1e-12, as the model compares vertices.
fn same_rows(x: &[Vec<f64>], y: &[Vec<f64>]) -> bool {
    let close = |a: f64, b: f64| within(a, b, 1e-12, 1e-12);
    x.len() == y.len()
        && x.iter()
            .zip(y)
            .all(|(r, s)| r.len() == s.len() && r.iter().zip(s).all(|(a, b)| close(*a, *b)))
}

/// Whether rules `i` and `k` of the file have the same vertex matrices.
fn same_vertex(d: &DesignResult, i: usize, k: usize) -> bool {
    let same = same_rows;
    let (Some(x), Some(y)) = (d.rules.get(i), d.rules.get(k)) else {
        return false;
    };
    let g = |r: usize| {
        d.compensation
            .as_ref()
            .and_then(|c| c.rules.get(r))
            .and_then(|g| g.g.as_ref())
    };
    let eq = |r: usize| d.model.equilibrium_input.as_ref().and_then(|e| e.get(r));
    same(&x.a, &y.a)
        && same(&x.b, &y.b)
        && match (&x.c, &y.c) {
            (Some(p), Some(q)) => same(std::slice::from_ref(p), std::slice::from_ref(q)),
            (p, q) => p.is_none() && q.is_none(),
        }
        && match (g(i), g(k)) {
            (Some(p), Some(q)) => same(p, q),
            _ => true,
        }
        && match (eq(i), eq(k)) {
            (Some(p), Some(q)) => same(std::slice::from_ref(p), std::slice::from_ref(q)),
            _ => true,
        }
}

fn walk(path: &str, key: &str, a: &Value, b: &Value, rec: &Scales, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Null, _) => {}
        (Value::Object(x), Value::Object(y)) => {
            let rec = Scales::of(y);
            for (k, v) in x {
                match y.get(k) {
                    Some(w) => walk(&format!("{path}.{k}"), k, v, w, &rec, out),
                    None => out.push(format!(
                        "{path}.{k} is stated in the file but not computed by the verifier"
                    )),
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (v, w)) in x.iter().zip(y).enumerate() {
                walk(&format!("{path}[{i}]"), key, v, w, rec, out);
            }
        }
        (Value::Array(x), Value::Array(y)) => out.push(format!(
            "{path} has {} entries in the file, {} from its own matrices",
            x.len(),
            y.len()
        )),
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap_or(f64::NAN), y.as_f64().unwrap_or(f64::NAN));
            if !agree(key, x, y, rec) {
                out.push(format!("{path} is {x:.6e} in the file, {y:.6e} from its own matrices"));
            }
        }
        _ if a == b => {}
        _ => out.push(format!(
            "{path} is {} in the file, {} from its own matrices",
            brief(a),
            brief(b)
        )),
    }
}

/// A value as a message shows it (a list or an object by its kind, not its contents).
fn brief(v: &Value) -> String {
    match v {
        Value::Array(a) => format!("a list of {}", a.len()),
        Value::Object(_) => "an object".into(),
        _ => v.to_string(),
    }
}

/// Keys whose numbers are eigenvalues of a closed loop (or derived from them).
const POLE_KEYS: [&str; 8] = [
    "poles",
    "max_real",
    "max_modulus",
    "max_local_real",
    "max_cross_real",
    "max_local_radius",
    "max_cross_radius",
    "max_distance_ratio",
];

/// Keys whose numbers are differences of the data (an eigenvalue of a condition, a margin).
const MARGIN_KEYS: [&str; 5] = ["margin", "extreme_eigenvalue", "worst_margin", "peak", "bound"];

/// The magnitudes of one JSON object, to which a number's round-off is relative.
#[derive(Default)]
struct Scales {
    /// The object's `scale` (an LMI's), else its LMIs' largest (the verification's), else
    /// its largest margin-like number (a bound's peak and bound).
    data: f64,
    /// The largest pole-like number in the object (nested pole lists included).
    poles: f64,
}

impl Scales {
    /// The scales of an object of the recomputed verification (never the file's own, which
    /// could widen its tolerance).
    fn of(o: &Map<String, Value>) -> Scales {
        let of_lmis = o.get("lmis").and_then(Value::as_array).map(|l| {
            l.iter()
                .filter_map(|c| c.get("scale").and_then(Value::as_f64))
                .fold(0.0, f64::max)
        });
        let margins = || {
            MARGIN_KEYS
                .iter()
                .filter_map(|k| o.get(*k))
                .map(largest)
                .fold(0.0, f64::max)
        };
        let data = o
            .get("scale")
            .and_then(Value::as_f64)
            .map(f64::abs)
            .or(of_lmis)
            .unwrap_or_else(margins);
        let poles = POLE_KEYS
            .iter()
            .filter_map(|k| o.get(*k))
            .map(largest)
            .fold(0.0, f64::max);
        Scales { data, poles }
    }
}

fn largest(v: &Value) -> f64 {
    match v {
        Value::Array(a) => a.iter().map(largest).fold(0.0, f64::max),
        _ => v.as_f64().map_or(0.0, f64::abs),
    }
}

/// Whether a stated number is the recomputed one: relative 1e-6, with an absolute floor for
/// the numbers round-off can move by more than that relative amount on another machine (an
/// eigenvalue of a nearly defective loop moves by about ε^{1/3} of the loop's scale; a margin
/// near zero by ε times the condition's scale).
fn agree(key: &str, x: f64, y: f64, rec: &Scales) -> bool {
    let floor = if POLE_KEYS.contains(&key) {
        1e-5 * rec.poles
    } else if MARGIN_KEYS.contains(&key) {
        1e-9 * rec.data
    } else if key.contains("relative_margin") {
        1e-9
    } else {
        0.0
    };
    within(x, y, 1e-6, floor)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verify::LoopPoles;

    fn poles(p: &[[f64; 2]]) -> LoopPoles {
        LoopPoles {
            rule: 1,
            gain: 1,
            poles: p.to_vec(),
            max_real: p.iter().map(|z| z[0]).fold(f64::NEG_INFINITY, f64::max),
            max_modulus: p.iter().map(|z| z[0].hypot(z[1])).fold(0.0, f64::max),
        }
    }

    fn verification() -> Verification {
        let v = serde_json::json!({
            "passed": true, "relative_tolerance": 1e-11, "psd_tolerance": 1e-7,
            "worst_margin": 2.5e-3, "worst_relative_margin": 1e-6, "worst_label": "pair (1, 2)",
            "lmis_checked": 1,
            "lmis": [{"label": "pair (1, 2)", "kind": "negative-definite", "extreme_eigenvalue": -2.5e-3,
                      "margin": 2.5e-3, "scale": 2.5e3, "relative_margin": 1e-6, "passed": true}],
            "sampled": null, "bounds": [], "local_poles": [], "cross_poles": null,
            "worst_cross_loop": null, "max_local_real": -1.0, "max_cross_real": -1.0,
            "max_local_radius": 1.0, "max_cross_radius": 1.0, "region": null
        });
        let mut v: Verification = serde_json::from_value(v).unwrap();
        v.local_poles = vec![poles(&[[-100.0, 0.0], [-1.0, 0.0], [-1.0, 0.0]])];
        v
    }

    #[test]
    fn a_recomputed_verification_agrees_with_itself_and_with_round_off() {
        let v = verification();
        assert!(verification_mismatches(&v, &v).is_empty());
        // A double pole splits by about √ε of the loop's scale on another machine.
        let mut moved = v.clone();
        moved.local_poles[0].poles[1] = [-1.0 + 1e-6, 1e-6];
        moved.lmis[0].margin += 1e-7; // ε-sized next to the condition's scale 2.5e3
        moved.lmis[0].relative_margin += 1e-12;
        assert!(
            verification_mismatches(&moved, &v).is_empty(),
            "{:?}",
            verification_mismatches(&moved, &v)
        );
    }

    #[test]
    fn an_edited_margin_pole_or_label_is_named() {
        let v = verification();
        let mut e = v.clone();
        e.worst_margin *= 2.0;
        e.local_poles[0].max_real = 0.5;
        e.worst_label = "elsewhere".into();
        let m = verification_mismatches(&e, &v);
        assert_eq!(m.len(), 3, "{m:?}");
        let margin = "verification.worst_margin is 5.000000e-3 in the file, 2.500000e-3 from its own matrices";
        assert!(m.iter().any(|s| s == margin), "{m:?}");
        assert!(m.iter().any(|s| s.contains("local_poles[0].max_real")), "{m:?}");
        assert!(m.iter().any(|s| s.contains("worst_label")), "{m:?}");
        let mut fewer = v.clone();
        fewer.lmis.clear();
        assert!(verification_mismatches(&v, &fewer)[0].contains("has 1 entries in the file, 0"));
    }

    #[test]
    fn a_decay_rate_or_radius_that_its_lambda_does_not_give_is_named() {
        let lambda = (-0.1f64).exp(); // α = 1 at T = 0.05 s
        let decay = |radius: f64, alpha: f64| DecayInfo {
            lambda,
            radius,
            alpha,
            search_bracket: None,
            search_failing_end: None,
            search_verified_norm: None,
            search_solves: None,
        };
        assert!(decay_mismatches(&decay(lambda.sqrt(), 1.0), Some(0.05)).is_empty());
        assert!(decay_mismatches(&decay(lambda.sqrt(), f64::NAN), None).is_empty());
        let m = decay_mismatches(&decay(0.5, 5.0), Some(0.05));
        assert_eq!(m.len(), 2, "{m:?}");
        assert!(m[0].starts_with("decay.radius is 5.000000e-1 in the file"), "{m:?}");
        assert!(
            m[1].starts_with("decay.alpha is 5.000000e0 in the file, 1.000000e0"),
            "{m:?}"
        );
        // the period is part of the rate: a file whose period was edited alone is caught here
        assert_eq!(decay_mismatches(&decay(lambda.sqrt(), 1.0), Some(0.01)).len(), 1);
    }

    #[test]
    fn a_compensation_that_does_not_cancel_its_g_is_named() {
        use crate::results::{CompensationInfo, GammaRule};
        // B = [0; 2], G = [0; -1]: Γ = 0.5 cancels exactly
        let rule = |b: f64| RuleResult {
            index: 1,
            corner: Default::default(),
            corner_side: Default::default(),
            a: vec![vec![0.0, 1.0], vec![0.0, 0.0]],
            b: vec![vec![0.0], vec![b]],
            c: None,
            k: None,
            continuous: None,
        };
        let comp = |gamma: f64, g: Option<Rows>, max_residual: f64| CompensationInfo {
            external: vec!["w".into()],
            law: String::new(),
            max_residual,
            rules: vec![GammaRule {
                index: 1,
                gamma: vec![vec![gamma]],
                g,
            }],
            exact_for_blend: true,
        };
        let g = || Some(vec![vec![0.0], vec![-1.0]]);
        assert_eq!(
            compensation_mismatches(&comp(0.5, g(), 0.0), &[rule(2.0)]),
            (vec![], None)
        );
        // an edited Γ: residual |2·0.6 − 1| / (1 + 1) = 0.1, and the stated 0 understates it
        let (f, _) = compensation_mismatches(&comp(0.6, g(), 0.0), &[rule(2.0)]);
        assert_eq!(f.len(), 2, "{f:?}");
        assert!(
            f[0].starts_with("compensation, rule 1: B_i Gamma_i = -G_i fails (residual 1.000e-1"),
            "{f:?}"
        );
        assert!(
            f[1].starts_with("compensation.max_residual is 0.000000e0 in the file, 1.000000e-1"),
            "{f:?}"
        );
        // an older file without G: not checked, and said so
        let (f, note) = compensation_mismatches(&comp(0.6, None, 0.0), &[rule(2.0)]);
        assert!(f.is_empty() && note.unwrap().contains("states no G_i"));
    }

    #[test]
    fn what_the_file_leaves_null_claims_nothing() {
        let v = verification();
        let mut rebuilt = v.clone();
        rebuilt.cross_poles = Some(vec![poles(&[[-2.0, 0.0]])]);
        assert!(verification_mismatches(&v, &rebuilt).is_empty());
        // ... but a stated list must be the recomputed one
        let m = verification_mismatches(&rebuilt, &v);
        assert_eq!(
            m,
            ["verification.cross_poles is a list of 1 in the file, null from its own matrices"]
        );
    }
}
