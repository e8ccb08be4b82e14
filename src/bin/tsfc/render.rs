//! Text rendering of the library's reports for the terminal. Each function returns the
//! text; the commands print it.
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use tsfc::map::MapResult;
use tsfc::model::Corner;
use tsfc::model::CornerSide;
use tsfc::report::{ControllabilityReport, ModelReport, RulesReport};
use tsfc::results::{DesignResult, ResultsFile};
use tsfc::sim::SimReport;
use tsfc::sweep::{PointVerdict, SweepResult};
use tsfc::verify::Verification;
use tsfc::verify::infeasibility::InfeasibilityCheck;
use tsfc::verify::optimality::OptimalityBound;
use tsfc::{Generated, GeneratedFile};

/// `a, b, c`, or `none` for an empty list.
fn list_or_none(items: &[String]) -> String {
    if items.is_empty() {
        "none".into()
    } else {
        items.join(", ")
    }
}

pub fn synth_summary(r: &ResultsFile) -> String {
    let mut s = format!("spec {} ({})\n", r.spec.file, r.spec.name);
    for d in &r.designs {
        s += &design(d);
    }
    let ok = r.designs.iter().filter(|d| d.feasible).count();
    let _ = writeln!(s, "{ok}/{} designs feasible and verified", r.designs.len());
    s
}

/// One design of `synth`'s summary: what was asked, what the solver said, what was verified.
fn design(d: &DesignResult) -> String {
    let mut s = String::from("\n");
    s += &design_header(d);
    s += &model_line(d);
    if let Some(c) = &d.compensation {
        let _ = writeln!(
            s,
            "  compensation: {} matched by B (residual {:.1e}): {}",
            c.external.join(", "),
            c.max_residual,
            c.law
        );
    }
    s += &solver_line(d);
    s += &decay_and_mpc(d);
    match &d.verification {
        Some(v) => s += &verification(v, d.period.is_some()),
        None => s += "  verification: no candidate to verify\n",
    }
    if let Some(check) = &d.infeasibility {
        let _ = writeln!(s, "  infeasibility claim: {}", check.summary());
    }
    if let Some(o) = &d.optimality {
        let _ = writeln!(s, "  optimality: {}", o.summary());
    }
    if let Some(l) = &d.lyapunov {
        let _ = writeln!(s, "  certificate: {}", l.keys().cloned().collect::<Vec<_>>().join(", "));
    }
    if let Some(r) = &d.certified_region {
        let _ = writeln!(s, "  {}", r.summary());
        for c in r.conditions() {
            let _ = writeln!(s, "    {c}");
        }
    }
    for w in &d.warnings {
        let _ = writeln!(s, "  warning: {w}");
    }
    let _ = writeln!(
        s,
        "  verdict: {}{}",
        d.verdict.as_str().to_uppercase(),
        verdict_scope(d.verdict, d.infeasibility.as_ref())
    );
    s
}

/// What a negative verdict is about: this theorem's SDP, not the plant, and for a bounded
/// Farkas certificate only its solutions shorter than the radius (theory.md §13).
fn verdict_scope(v: tsfc::results::Verdict, check: Option<&InfeasibilityCheck>) -> String {
    use tsfc::results::Verdict;
    match v {
        Verdict::Infeasible => {
            let within = match check {
                Some(InfeasibilityCheck::Certified { radius: Some(r), .. }) => format!(" with |x| < {r:.1e}"),
                _ => String::new(),
            };
            format!(
                " (this design's LMI conditions, with their margins, have no solution{within}: not a proof that no controller exists)"
            )
        }
        Verdict::NotVerified | Verdict::Inconclusive => " (nothing proved either way)".into(),
        Verdict::Feasible => String::new(),
    }
}

fn design_header(d: &DesignResult) -> String {
    let mut settings: Vec<String> = d.settings.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    if let Some(r) = &d.relaxation {
        settings.push(format!("relaxation = {}", r.as_str()));
    }
    format!(
        "design {}: {}{} on {} ({} states, {} inputs, {} rules, {}{})\n",
        d.name,
        d.theorem.as_str(),
        if settings.is_empty() {
            String::new()
        } else {
            format!(" [{}]", settings.join(", "))
        },
        d.subsystem,
        d.states.len(),
        d.inputs.len(),
        d.model.rules,
        d.time.as_str(),
        match (d.period, &d.discretization) {
            (Some(t), Some(m)) => format!(", T = {t} s, {}", m.as_str()),
            _ => String::new(),
        }
    )
}

fn model_line(d: &DesignResult) -> String {
    let m = &d.model;
    format!(
        "  model: exact to {:.1e} (relative) at {} random points; redundant premises: {}{}{}\n",
        m.exactness_max_rel_error,
        m.exactness_points,
        list_or_none(&m.redundant_premises),
        if m.integral_outputs.is_empty() {
            String::new()
        } else {
            format!("; integral action on {}", m.integral_outputs.join(", "))
        },
        m.zoh_blend_error
            .map(|e| format!("; ZOH blend error {e:.1e}"))
            .unwrap_or_default()
    )
}

fn solver_line(d: &DesignResult) -> String {
    let s = &d.solver;
    let mut notes = String::new();
    if s.pairs_dropped > 0 {
        let _ = write!(
            notes,
            "; {} pair conditions implied by the common B and dropped",
            s.pairs_dropped
        );
    }
    if let Some(t) = &s.tied {
        let _ = write!(
            notes,
            "; solved as {} LMIs, {} variables with the twin rules' variables shared ({} distinct of {} rules; answer checked on the SDP as built)",
            t.lmis,
            t.variables,
            t.rules,
            d.rules.len()
        );
    }
    format!(
        "  solver: {} {} after {} iterations in {:.1} ms ({} LMIs, {} variables{notes})\n",
        s.name,
        s.status.as_str(),
        s.iterations,
        s.solve_time_s * 1e3,
        s.lmis,
        s.variables,
    )
}

fn decay_and_mpc(d: &DesignResult) -> String {
    let mut s = String::new();
    if let Some(dc) = &d.decay {
        let _ = writeln!(
            s,
            "  decay: lambda = {:.4} (local poles in |z| < {:.4}, i.e. Re s < -{:.3}){}",
            dc.lambda,
            dc.radius,
            dc.alpha,
            match (dc.search_bracket, dc.search_solves) {
                (Some(b), Some(n)) => format!(
                    "; bisection ({n} solves): lambda {:.4} verified, {}",
                    b[1],
                    failing_end(
                        dc.search_failing_end.as_ref(),
                        "lambda",
                        b[0],
                        dc.search_verified_norm.map(|x| (b[1], x))
                    )
                ),
                _ => String::new(),
            }
        );
    }
    if let Some(c) = &d.constraints {
        let _ = writeln!(
            s,
            "  constrained (theory.md §10): {}",
            constraints(c, d.optimality.as_ref())
        );
    }
    if let Some(mp) = &d.mpc {
        // γ and the cost bound are NaN (null in the file) without a certificate
        let bound = if mp.gamma.is_finite() && mp.cost_bound.is_finite() {
            format!(
                "gamma = {:.4e}, worst-case cost bound x0' P x0 = {:.4e}",
                mp.gamma, mp.cost_bound
            )
        } else {
            "no certificate, so no gamma and no cost bound".to_string()
        };
        let _ = writeln!(
            s,
            "  mpc: {bound}{}",
            mp.input_bound_imposed
                .as_ref()
                .map(|b| format!("; feedback bound |du| <= {b:?}"))
                .unwrap_or_default()
        );
    }
    s
}

/// The limits and objective of a constrained design, in one line; with the optimality bound
/// on τ, how much more any solution of the SDP could certify.
fn constraints(c: &tsfc::results::ConstraintsInfo, optimality: Option<&OptimalityBound>) -> String {
    let mut parts: Vec<String> = c
        .input_bounds
        .iter()
        .map(|b| {
            format!(
                "{} in [{}, {}] around {}",
                b.input,
                tsfc::region::spec_number(b.bounds[0]),
                tsfc::region::spec_number(b.bounds[1]),
                tsfc::region::six_decimals(b.feedforward)
            )
        })
        .collect();
    if !c.faces.is_empty() {
        let f: Vec<String> = c.faces.iter().map(|f| f.state.clone()).collect();
        parts.push(format!("ellipsoid inside the premise box on {}", f.join(", ")));
    }
    if !c.steps.is_empty() {
        let st: Vec<String> = c
            .steps
            .iter()
            .map(|s| format!("{} = {}", s.state, tsfc::region::spec_number(s.size)))
            .collect();
        parts.push(format!("required steps {}", st.join(", ")));
    }
    let scale = c.tau.filter(|t| *t > 0.0).map(|t| 1.0 / t.sqrt());
    // τ ≥ lower_bound on every solution within the radius: the scale is at most 1/√bound.
    let most = optimality
        .filter(|o| o.minimized == "tau" && o.lower_bound > 0.0)
        .map(|o| {
            format!(
                ", at most {:.4} on any solution with |x| <= {:.1e}",
                1.0 / o.lower_bound.sqrt(),
                o.radius
            )
        })
        .unwrap_or_default();
    match (&c.maximize_step, scale) {
        (Some(k), Some(s)) => parts.push(format!("largest step along {k}: {s:.4} on the ellipsoid{most}")),
        (None, Some(s)) if !c.steps.is_empty() => parts.push(format!("the required steps fit {s:.4} times over{most}")),
        _ => {}
    }
    if let Some(a) = &c.decay_search {
        parts.push(format!(
            "largest verified decay rate {:.4} ({} solves; {})",
            a.alpha,
            a.solves,
            failing_end(
                a.failing_end.as_ref(),
                "alpha",
                a.bracket[1],
                a.verified_norm.map(|x| (a.bracket[0], x))
            )
        ));
    }
    parts.join("; ")
}

/// What a decay bisection's failing end shows: an exact Farkas certificate proves the
/// conditions infeasible there; a bounded one proves only that no solution is shorter than
/// its radius. Next to the verified end's solution (`verified`: its rate and `|x|`) that
/// is evidence for the bracket only if that solution is shorter than the radius: where it
/// is longer, the certificate excludes nothing the verified end needed, and a faster rate
/// may be feasible with a larger certificate (attitude_fastest, docs/benchmarks.md).
/// Anything else is only the absence of a certificate.
fn failing_end(check: Option<&InfeasibilityCheck>, rate: &str, at: f64, verified: Option<(f64, f64)>) -> String {
    match check {
        Some(InfeasibilityCheck::Certified { radius: Some(r), .. }) => {
            let bounded =
                format!("no solution of its SDP at {rate} {at:.4} with |x| < {r:.1e} (Farkas certificate checked)");
            match verified {
                Some((ok, x)) if x >= *r => format!(
                    "{bounded}, but the verified solution at {ok:.4} has |x| = {x:.1e}: not a bound on the rate (a faster one may need a larger certificate)"
                ),
                Some((ok, x)) => format!("{bounded}; the verified solution at {ok:.4} has |x| = {x:.1e}"),
                None => bounded,
            }
        }
        Some(InfeasibilityCheck::Certified { radius: None, .. }) => {
            format!("proved infeasible at {rate} {at:.4} (exact Farkas certificate checked)")
        }
        _ => format!("no verified certificate at {rate} {at:.4} (not a proof of infeasibility)"),
    }
}

fn verification(v: &Verification, discrete: bool) -> String {
    let mut s = format!(
        "  verification: {} — {} closed-loop vertex conditions formed by the verifier; worst margin {:.3e} (relative {:.2e}) at \"{}\"\n",
        if v.passed { "passed" } else { "FAILED" },
        v.lmis_checked,
        v.worst_margin,
        v.worst_relative_margin,
        v.worst_label
    );
    if let Some(sm) = &v.sampled {
        let _ = writeln!(
            s,
            "  blended loop: {} at {} sampled memberships (worst relative margin {:.2e}: {})",
            if sm.passed { "decreases" } else { "FAILED" },
            sm.samples,
            sm.worst_relative_margin,
            sm.worst_label
        );
    }
    if let Some(t) = &v.theorem_rebuild {
        let failed = t.iter().filter(|c| !c.passed).count();
        let _ = writeln!(
            s,
            "  theorem's own rebuild (cross-check): {} of {} conditions pass",
            t.len() - failed,
            t.len()
        );
    }
    for f in v.failures() {
        let _ = writeln!(s, "  FAILED: {f}");
    }
    if discrete {
        let _ = writeln!(
            s,
            "  poles: local loops spectral radius {:.4}; cross loops {:.4}",
            v.max_local_radius, v.max_cross_radius
        );
    } else {
        let _ = writeln!(
            s,
            "  poles: local loops max Re = {:.4}; cross loops max Re = {:.4}",
            v.max_local_real, v.max_cross_real
        );
    }
    if let Some(rg) = &v.region {
        let _ = writeln!(
            s,
            "  region ({}-plane disk, center {}, radius {:.4}): local poles {} (max |p - c|/r = {:.3}); cross poles {}",
            rg.plane,
            rg.center,
            rg.radius,
            if rg.local_poles_inside { "inside" } else { "OUTSIDE" },
            rg.max_distance_ratio,
            if rg.cross_poles_inside {
                "inside"
            } else {
                "not all inside (not required)"
            }
        );
    }
    // The tightest input or output peak (the stated-cost check is an equality by design).
    if let Some(worst) = v
        .bounds
        .iter()
        .filter(|b| b.label.contains("max |"))
        .max_by(|a, b| (a.peak / a.bound).total_cmp(&(b.peak / b.bound)))
    {
        let _ = writeln!(
            s,
            "  bounds: {} checked; tightest {} = {:.4} of {:.4}",
            v.bounds.len(),
            worst.label,
            worst.peak,
            worst.bound
        );
    }
    s
}

/// `phi=hi theta=lo`, or `(no premises)`.
fn corner_text<'a>(corner: impl IntoIterator<Item = (&'a str, CornerSide)>) -> String {
    let parts: Vec<String> = corner
        .into_iter()
        .map(|(p, side)| format!("{p}={}", if side == CornerSide::Hi { "hi" } else { "lo" }))
        .collect();
    if parts.is_empty() {
        "(no premises)".into()
    } else {
        parts.join(" ")
    }
}

fn corners(c: &[Corner]) -> String {
    corner_text(c.iter().map(|c| (c.premise.as_str(), c.side)))
}

pub fn model_reports(reports: &[ModelReport]) -> String {
    let mut s = String::new();
    for r in reports {
        let _ = writeln!(
            s,
            "subsystem {}: {} states, {} inputs, {} rules",
            r.subsystem,
            r.states.len(),
            r.inputs.len(),
            r.rules.len()
        );
        for p in &r.premises {
            let _ = writeln!(s, "  premise {} = {} in [{}, {}]", p.name, p.expr, p.lo, p.hi);
        }
        let _ = writeln!(
            s,
            "  exactness: max relative error {:.1e} at {} random points (tolerance {:.0e})",
            r.exactness.max_rel_error, r.exactness.points, r.exactness.tolerance
        );
        let _ = writeln!(s, "  redundant premises: {}", list_or_none(&r.redundant_premises));
        let common = if r.common_b {
            "yes (pair conditions are implied)"
        } else {
            "no"
        };
        let _ = writeln!(s, "  common B: {common}");
        match r.period {
            Some(t) => {
                let zoh = r.zoh_blend_error.map(|e| format!(", ZOH blend error {e:.1e}"));
                let _ = writeln!(s, "  time: discrete, T = {t} s{}", zoh.unwrap_or_default());
            }
            None => s += "  time: continuous\n",
        }
        s += &compensation_line(r);
        for rule in &r.rules {
            let corner = rule.corner_side.iter().map(|(p, side)| (p.as_str(), *side));
            let _ = writeln!(s, "  rule {} [{}]", rule.index, corner_text(corner));
            for (name, mat) in [("A", &rule.a), ("B", &rule.b)] {
                for (i, row) in mat.iter().enumerate() {
                    let row: Vec<String> = row.iter().map(|v| format!("{v:>10.4}")).collect();
                    let lead = if i == 0 { format!("{name} = ") } else { "    ".into() };
                    let _ = writeln!(s, "    {lead}{}", row.join(" "));
                }
            }
        }
    }
    s
}

fn compensation_line(r: &ModelReport) -> String {
    let Some(residual) = r.compensation_residual else {
        return String::new();
    };
    match r.compensation_unmatched_rule {
        None => format!("  external input: matched by B (Gamma per rule in --json; residual {residual:.1e})\n"),
        Some(rule) => format!(
            "  external input: NOT matched by B at rule {rule} (residual {residual:.1e}): designs will be refused\n"
        ),
    }
}

pub fn rules_reports(reports: &[RulesReport]) -> String {
    let mut s = String::new();
    for r in reports {
        let _ = writeln!(
            s,
            "subsystem {}: premises [{}], {} rules",
            r.subsystem,
            r.premises.join(", "),
            r.rules
        );
        for e in &r.entries {
            let _ = writeln!(s, "  {:<48} {:<28} depends on {}", e.key, e.expr, e.premises.join(", "));
        }
        if r.entries.is_empty() {
            s += "  no state-dependent entries\n";
        }
        let _ = writeln!(
            s,
            "  redundant premises: {}; rules after dropping them: {}",
            list_or_none(&r.redundant_premises),
            r.rules_after_reduction
        );
    }
    s
}

pub fn controllability_reports(reports: &[ControllabilityReport]) -> String {
    let mut s = String::new();
    for r in reports {
        let _ = writeln!(
            s,
            "subsystem {} (design model: {} states [{}], {} inputs, {} rules)",
            r.subsystem,
            r.states.len(),
            r.states.join(", "),
            r.inputs.len(),
            r.vertices.len()
        );
        let _ = writeln!(
            s,
            "  {:<5} {:<34} {:>6} {:>11} {:>11} {:>11}  uncontrollable eigenvalues (PBH)",
            "rule", "corner", "rank", "sigma_min", "sigma_max", "rank tol"
        );
        for v in &r.vertices {
            let eig: Vec<String> = v
                .uncontrollable_eigenvalues
                .iter()
                .map(|e| format!("{:.4}{:+.4}i", e[0], e[1]))
                .collect();
            let _ = writeln!(
                s,
                "  {:<5} {:<34} {:>6} {:>11.3e} {:>11.3e} {:>11.3e}  {}",
                v.rule,
                corners(&v.corner),
                format!("{}/{}", v.rank, v.states),
                v.sigma_min,
                v.sigma_max,
                v.rank_tolerance,
                if eig.is_empty() {
                    "-".to_string()
                } else {
                    eig.join(", ")
                }
            );
        }
        let verdict = if r.all_controllable {
            "all vertices controllable"
        } else {
            "SOME VERTICES UNCONTROLLABLE"
        };
        let _ = writeln!(s, "  {verdict}");
        s += "  (PBH: an eigenvalue is uncontrollable when the smallest singular value of [A - lambda I, B] is at most 1e-9 (1 + max|A|, |B|))\n";
    }
    s
}

pub fn simulation(report: &SimReport) -> String {
    let mut s = tsfc::sim::output::metrics_table(report);
    for run in &report.runs {
        let i = &run.integration;
        let _ = writeln!(
            s,
            "{}: {} ({}), {} steps ({} rejected, {} f evaluations), smallest {:.1e} s, wall {:.3} s",
            run.label,
            i.method.name(),
            i.chosen,
            i.steps,
            i.rejected,
            i.rhs_evaluations,
            i.min_step,
            run.wall_time_s
        );
        if i.max_local_error.is_some_and(|e| e > 1e-6) {
            s += "  warning: the RK4 error estimate is large even at the smallest step: the closed loop is too stiff or not smooth for this step; results are unreliable (use integrator = \"esdirk34\" or \"auto\")\n";
        }
        for c in &run.certificate {
            s += &certificate_line(c);
        }
    }
    s
}

/// Which entries (start, reference steps) a controller made inside its certified set.
fn certificate_line(c: &tsfc::sim::certificate::CertificateTrace) -> String {
    let entries: Vec<String> = c
        .entries
        .iter()
        .map(|e| {
            let ratio = c
                .level
                .map_or("level unbounded".to_string(), |l| format!("V/level {:.3}", e.v / l));
            format!(
                "t = {} s {} ({ratio})",
                e.t,
                if e.inside { "inside" } else { "outside" }
            )
        })
        .collect();
    let mut s = format!(
        "  certificate {}{}: {}\n",
        c.design,
        if c.conditional { " (conditional)" } else { "" },
        entries.join(", ")
    );
    if let Some(f) = &c.flag {
        let _ = writeln!(
            s,
            "  {}",
            if c.flag_kind == Some(tsfc::sim::certificate::FlagKind::Bug) {
                f.clone()
            } else {
                format!("warning: {f}")
            }
        );
    }
    s
}

/// What `codegen --json` prints: the files of each design and its per-step cost.
#[derive(Debug, Serialize)]
pub struct CodegenSummary<'a> {
    pub output: &'a Path,
    pub designs: Vec<CodegenDesign<'a>>,
    pub rotor_files: Vec<&'a str>,
}

#[derive(Debug, Serialize)]
pub struct CodegenDesign<'a> {
    pub design: &'a str,
    pub files: Vec<&'a str>,
    pub flops: usize,
    pub const_bytes: usize,
    pub math_functions: &'a [&'static str],
    pub warnings: &'a [String],
}

impl<'a> CodegenSummary<'a> {
    pub fn new(designs: &'a [Generated], rotors: &'a [GeneratedFile], output: &'a Path) -> Self {
        CodegenSummary {
            output,
            designs: designs
                .iter()
                .map(|g| CodegenDesign {
                    design: &g.design,
                    files: g.files.iter().map(|f| f.name.as_str()).collect(),
                    flops: g.flops,
                    const_bytes: g.const_bytes,
                    math_functions: &g.math_functions,
                    warnings: &g.warnings,
                })
                .collect(),
            rotor_files: rotors.iter().map(|f| f.name.as_str()).collect(),
        }
    }
}

pub fn codegen(designs: &[Generated], rotors: &[GeneratedFile], output: &Path) -> String {
    let summary = CodegenSummary::new(designs, rotors, output);
    let mut s = String::new();
    for g in &summary.designs {
        let math = if g.math_functions.is_empty() {
            String::new()
        } else {
            format!("; math functions: {}", g.math_functions.join(", "))
        };
        let _ = writeln!(
            s,
            "{}: {} — {} flops per control step, {} bytes of constant data{math}",
            g.design,
            g.files.join(", "),
            g.flops,
            g.const_bytes
        );
        for w in g.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
    }
    if !summary.rotor_files.is_empty() {
        let _ = writeln!(s, "rotor allocation: {}", summary.rotor_files.join(", "));
    }
    let _ = writeln!(s, "written to {}", output.display());
    s
}

pub fn sweep(r: &SweepResult) -> String {
    let mut s = tsfc::sweep::table(r);
    let count = |v: PointVerdict| r.points.iter().filter(|p| p.verdict == v).count();
    let _ = writeln!(
        s,
        "{} points: {} stable (certified), {} unstable, {} inconclusive, {} without a verified design{}",
        r.points.len(),
        count(PointVerdict::Stable),
        count(PointVerdict::Unstable),
        count(PointVerdict::Inconclusive),
        count(PointVerdict::NoDesign),
        r.shard
            .map(|[k, n]| format!(" (shard {k}/{n} of {} grid points)", r.grid_points))
            .unwrap_or_default()
    );
    s
}

pub fn map(r: &MapResult) -> String {
    let mut s = tsfc::map::text(r);
    let errors = r.points.iter().filter(|p| p.error.is_some()).count();
    if errors > 0 {
        let _ = writeln!(
            s,
            "{errors} points where the spec is invalid ('!'), e.g.: {}",
            r.points.iter().find_map(|p| p.error.as_deref()).unwrap_or("")
        );
    }
    s
}

/// `tsfc verify`: one line per design, the failures of those that no longer verify.
pub fn verify(file: &std::path::Path, checks: &[tsfc::results::DesignCheck]) -> String {
    let mut s = format!("results file {}\n", file.display());
    for c in checks {
        if !c.claims_verified {
            let _ = writeln!(
                s,
                "  {}: not claimed verified (verdict {}), not checked",
                c.design,
                c.stated_verdict.as_str()
            );
            s.push_str(&spec_match(c.spec_match.as_ref()));
            continue;
        }
        let v = c.verification.as_ref();
        let _ = writeln!(
            s,
            "  {}: {}{}",
            c.design,
            if c.passed { "verified" } else { "FAILED" },
            v.map(|v| format!(
                " ({} vertex conditions, {} sampled memberships; worst relative margin {:.2e})",
                v.lmis_checked,
                v.sampled.as_ref().map_or(0, |s| s.samples),
                v.worst_relative_margin
            ))
            .unwrap_or_default()
        );
        for f in &c.failures {
            let _ = writeln!(s, "    {f}");
        }
        for n in &c.notes {
            let _ = writeln!(s, "    note: {n}");
        }
        s.push_str(&spec_match(c.spec_match.as_ref()));
        if !c.stated_only.is_empty() {
            let _ = writeln!(
                s,
                "    stated by the run, not re-derived here: {}",
                c.stated_only.join("; ")
            );
        }
    }
    let claimed = checks.iter().filter(|c| c.claims_verified).count();
    let passed = checks.iter().filter(|c| c.claims_verified && c.passed).count();
    let _ = write!(
        s,
        "{passed}/{claimed} claimed designs verify from the file's own matrices"
    );
    let matches: Vec<&tsfc::results::SpecMatch> = checks.iter().filter_map(|c| c.spec_match.as_ref()).collect();
    if let Some(m) = matches.first() {
        let same = matches.iter().filter(|m| m.passed).count();
        let _ = write!(
            s,
            "; {same}/{} designs' plants and settings are {}'s",
            matches.len(),
            m.spec
        );
    }
    s.push('\n');
    s
}

/// A design's plant and settings against the spec's (`verify --spec`), or nothing.
fn spec_match(m: Option<&tsfc::results::SpecMatch>) -> String {
    let Some(m) = m else { return String::new() };
    if m.passed {
        return format!(
            "    plant and settings: those {} states ({} numbers compared; largest relative difference {:.1e})\n",
            m.spec, m.compared, m.largest_relative_difference
        );
    }
    let mut s = format!("    plant and settings: DIFFER from those {} states:\n", m.spec);
    for d in &m.differences {
        let _ = writeln!(s, "      {d}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounded(radius: f64) -> InfeasibilityCheck {
        InfeasibilityCheck::Certified {
            radius: Some(radius),
            value: -radius,
            residual: 1.0,
            shift: 0.0,
        }
    }

    /// A bounded certificate is a bound on the rate only next to a shorter verified
    /// solution; an exact one always is; no certificate never is.
    #[test]
    fn a_failing_end_says_what_its_certificate_excludes() {
        let longer = failing_end(Some(&bounded(6.1e6)), "lambda", 0.0049, Some((0.0059, 5.6e8)));
        assert!(longer.contains("with |x| < 6.1e6"), "{longer}");
        assert!(longer.contains("has |x| = 5.6e8: not a bound on the rate"), "{longer}");
        assert!(!longer.contains("proved infeasible"), "{longer}");
        let shorter = failing_end(Some(&bounded(1.6e8)), "alpha", 0.3083, Some((0.3081, 2.3e3)));
        assert!(
            shorter.ends_with("the verified solution at 0.3081 has |x| = 2.3e3"),
            "{shorter}"
        );
        assert!(!shorter.contains("not a bound"), "{shorter}");
        let exact = InfeasibilityCheck::Certified {
            radius: None,
            value: -1.0,
            residual: 0.0,
            shift: 0.0,
        };
        let exact = failing_end(Some(&exact), "alpha", 3.0, Some((2.99, 1e9)));
        assert!(exact.starts_with("proved infeasible at alpha 3.0000"), "{exact}");
        let none = failing_end(None, "alpha", 3.0, None);
        assert!(none.contains("not a proof of infeasibility"), "{none}");
    }
}
