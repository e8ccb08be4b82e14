//! The embedded control step written once (theory.md §1, §3): [`control_step`] lists its
//! statements in a small target-neutral form, [`constants`] its data, and each target only
//! says how a statement or a constant is spelled in C99 or in `no_std` Rust.
use super::law::PdcLaw;
use super::{Lang, Target, premise_code, sides};
use std::fmt::Write as _;

/// A dimension of the law's arrays: a named constant in Rust, its value in C (at least 1:
/// C has no zero-length arrays).
#[derive(Debug, Clone, Copy)]
pub(super) enum Dim {
    States,
    /// The controller memory: actuator estimates (theory.md §11), then integral states.
    Memory,
    Rules,
    Inputs,
    /// States plus memory (the length of `e`).
    Augmented,
    External,
    /// Other signals the premises read (`s`).
    Signals,
    Premises,
}

impl Dim {
    /// The sizes the generated files declare, in order.
    pub(super) const DECLARED: [Dim; 7] = [
        Dim::States,
        Dim::Memory,
        Dim::Inputs,
        Dim::External,
        Dim::Signals,
        Dim::Rules,
        Dim::Premises,
    ];

    pub(super) fn name(self) -> &'static str {
        match self {
            Dim::States => "NX",
            Dim::Memory => "NI",
            Dim::Rules => "NR",
            Dim::Inputs => "NU",
            Dim::Augmented => "NA",
            Dim::External => "NW",
            Dim::Signals => "NS",
            Dim::Premises => "NP",
        }
    }

    pub(super) fn value(self, law: &PdcLaw) -> usize {
        match self {
            Dim::States => law.states.len(),
            Dim::Memory => law.n_memory(),
            Dim::Rules => law.n_rules(),
            Dim::Inputs => law.inputs.len(),
            Dim::Augmented => law.states.len() + law.n_memory(),
            Dim::External => law.external.len(),
            Dim::Signals => law.signals.len(),
            Dim::Premises => law.premises.len(),
        }
    }
}

/// One statement of the control step. Index expressions (`x[k]`, `K[i][r][k]`) read the same
/// in both targets; what differs (declarations, loops, conditionals, the state) is spelled by
/// [`Target::statement`].
#[derive(Debug, Clone)]
pub(super) enum Stmt {
    /// A local array of reals of length `len`, every entry `init`.
    Array { name: &'static str, len: Dim, init: String },
    /// A local array of reals with one expression per entry.
    ArrayOf { name: &'static str, items: Vec<String> },
    /// `for var in 0..bound { body }`.
    For {
        var: &'static str,
        bound: String,
        body: Vec<Stmt>,
    },
    /// A local real accumulator `name = init`.
    Real { name: &'static str, init: String },
    /// `lhs op rhs`.
    Set { lhs: String, op: &'static str, rhs: String },
    /// `dst = src` clamped to `[lo, hi]`; a NaN `src` (which comparisons would pass through)
    /// becomes the box midpoint and is counted in the state's `nonfinite_premises`.
    Clamp {
        dst: String,
        src: String,
        lo: String,
        hi: String,
    },
    /// `dst *= (rule i sits at premise j's upper bound) ? hi : lo`.
    SideWeight {
        dst: String,
        i: &'static str,
        j: &'static str,
        hi: String,
        lo: String,
    },
    /// The output starts at the feedforward.
    OutputFromFeedforward,
    /// `u[r]` clipped to `[U_LO[r], U_HI[r]]`, raising the clipped flag.
    ClipOutput,
    /// `xi[q] += T (x[k] − x_ref[k])`, skipped while a bound clipped u.
    Integrate { q: usize, k: usize },
    /// `xi[r] = d xi[r] + g (1 − d) u[r]`: the exact sampled lag on the command sent.
    Estimate { decay: f64, gain: f64 },
}

/// A constant of the law: name, dimensions (outermost first), value as a literal.
pub(super) struct Const {
    pub doc: &'static str,
    pub name: &'static str,
    pub dims: Vec<Dim>,
    pub value: String,
    /// Rust stores `SIDE` as booleans (`SIDE_HI`), C as 0/1 reals.
    pub boolean: bool,
}

/// The law's data, in the order both targets declare it.
pub(super) fn constants(law: &PdcLaw, t: &Target) -> Vec<Const> {
    let real = |doc, name, dims: Vec<Dim>, value| Const {
        doc,
        name,
        dims,
        value,
        boolean: false,
    };
    let mut out = vec![real(
        "K_i: rules x inputs x (states + integral states), for u = -sum_i h_i K_i [x - x_ref; xi].",
        "K",
        vec![Dim::Rules, Dim::Inputs, Dim::Augmented],
        t.array3(&law.gains),
    )];
    if let Some(g) = &law.gammas {
        out.push(real(
            "Gamma_i: rules x inputs x external, for + sum_i h_i Gamma_i w.",
            "GAMMA",
            vec![Dim::Rules, Dim::Inputs, Dim::External],
            t.array3(g),
        ));
    }
    if !law.premises.is_empty() || t.lang == Lang::Rust {
        let lo: Vec<f64> = law.premises.iter().map(|p| p.lo).collect();
        let hi: Vec<f64> = law.premises.iter().map(|p| p.hi).collect();
        out.push(real("", "Z_LO", vec![Dim::Premises], t.array(&lo)));
        out.push(real("", "Z_HI", vec![Dim::Premises], t.array(&hi)));
        out.push(Const {
            doc: "1 (true): the rule sits at the premise's upper bound, 0 (false): at its lower bound.",
            name: if t.lang == Lang::Rust { "SIDE_HI" } else { "SIDE" },
            dims: vec![Dim::Rules, Dim::Premises],
            value: side_literal(law, t),
            boolean: t.lang == Lang::Rust,
        });
    }
    out.push(real("", "U_FF", vec![Dim::Inputs], t.array(&law.feedforward)));
    if law.actuator.is_some() {
        out.push(real(
            "Memory at the equilibrium: actuator outputs g u_ff (theory.md §11), integral states 0; also the start.",
            "XI_REF",
            vec![Dim::Memory],
            t.array(&law.initial_memory()),
        ));
    }
    if let Some(b) = &law.input_bounds {
        let lo: Vec<f64> = b.iter().map(|x| x[0]).collect();
        let hi: Vec<f64> = b.iter().map(|x| x[1]).collect();
        out.push(real("", "U_LO", vec![Dim::Inputs], t.array(&lo)));
        out.push(real("", "U_HI", vec![Dim::Inputs], t.array(&hi)));
    }
    out
}

fn side_literal(law: &PdcLaw, t: &Target) -> String {
    match t.lang {
        Lang::C => t.array2(&sides(law)),
        Lang::Rust => {
            let rows: Vec<String> = sides(law)
                .iter()
                .map(|r| {
                    let v: Vec<String> = r.iter().map(|v| (*v > 0.5).to_string()).collect();
                    format!("[{}]", v.join(", "))
                })
                .collect();
            format!("[{}]", rows.join(", "))
        }
    }
}

/// The control step (thesis Algorithm 1): premises clamped to their box, memberships, rule
/// weights, the error, the blended feedback and compensation, the input bounds, then the
/// integral update.
pub(super) fn control_step(law: &PdcLaw, t: &Target) -> Vec<Stmt> {
    let (zero, one) = (t.num(0.0), t.num(1.0));
    let (ni, np) = (law.n_memory(), law.premises.len());
    let set = |lhs: &str, op, rhs: String| Stmt::Set {
        lhs: lhs.to_string(),
        op,
        rhs,
    };
    let dim = |d: Dim| t.dim(d, law);
    let mut out = Vec::new();
    out.push(Stmt::Array {
        name: "h",
        len: Dim::Rules,
        init: one.clone(),
    });
    if np > 0 {
        out.push(Stmt::ArrayOf {
            name: "z",
            items: (0..np).map(|j| premise_code(law, t, j)).collect(),
        });
        out.push(Stmt::Array {
            name: "wh",
            len: Dim::Premises,
            init: zero.clone(),
        });
        out.push(Stmt::For {
            var: "j",
            bound: dim(Dim::Premises),
            body: vec![
                Stmt::Clamp {
                    dst: "wh[j]".into(),
                    src: "z[j]".into(),
                    lo: "Z_LO[j]".into(),
                    hi: "Z_HI[j]".into(),
                },
                set("wh[j]", "=", "(wh[j] - Z_LO[j]) / (Z_HI[j] - Z_LO[j])".into()),
            ],
        });
        out.push(Stmt::For {
            var: "i",
            bound: dim(Dim::Rules),
            body: vec![Stmt::For {
                var: "j",
                bound: dim(Dim::Premises),
                body: vec![Stmt::SideWeight {
                    dst: "h[i]".into(),
                    i: "i",
                    j: "j",
                    hi: "wh[j]".into(),
                    lo: format!("{one} - wh[j]"),
                }],
            }],
        });
    }
    out.push(Stmt::Array {
        name: "e",
        len: Dim::Augmented,
        init: zero.clone(),
    });
    out.push(Stmt::For {
        var: "k",
        bound: dim(Dim::States),
        body: vec![set("e[k]", "=", "x[k] - x_ref[k]".into())],
    });
    if ni > 0 {
        out.push(Stmt::For {
            var: "k",
            bound: dim(Dim::Memory),
            body: vec![set(
                &format!("e[{} + k]", dim(Dim::States)),
                "=",
                match law.actuator {
                    Some(_) => format!("{} - XI_REF[k]", t.state("xi[k]")),
                    None => t.state("xi[k]"),
                },
            )],
        });
    }
    out.push(Stmt::OutputFromFeedforward);
    out.push(blend("K", "e", Dim::Augmented, "-=", law, t));
    if law.gammas.is_some() {
        out.push(blend("GAMMA", "w", Dim::External, "+=", law, t));
    }
    if law.input_bounds.is_some() {
        out.push(Stmt::ClipOutput);
    }
    if law.period.is_some() {
        let na = law.n_actuator();
        out.extend(
            law.integral
                .iter()
                .enumerate()
                .map(|(q, &k)| Stmt::Integrate { q: na + q, k }),
        );
    }
    if let (Some(a), Some(decay)) = (law.actuator, law.actuator_decay()) {
        out.push(Stmt::Estimate { decay, gain: a.gain });
    }
    out
}

/// `u[r] op= Σ_i h_i Σ_k M[i][r][k] v[k]`, accumulated per rule and input in the order
/// `control_law::blend` uses.
fn blend(m: &str, v: &str, len: Dim, op: &'static str, law: &PdcLaw, t: &Target) -> Stmt {
    Stmt::For {
        var: "i",
        bound: t.dim(Dim::Rules, law),
        body: vec![Stmt::For {
            var: "r",
            bound: t.dim(Dim::Inputs, law),
            body: vec![
                Stmt::Real {
                    name: "acc",
                    init: t.num(0.0),
                },
                Stmt::For {
                    var: "k",
                    bound: t.dim(len, law),
                    body: vec![Stmt::Set {
                        lhs: "acc".into(),
                        op: "+=",
                        rhs: format!("{m}[i][r][k] * {v}[k]"),
                    }],
                },
                Stmt::Set {
                    lhs: "u[r]".into(),
                    op,
                    rhs: "h[i] * acc".into(),
                },
            ],
        }],
    }
}

impl Target {
    /// A dimension as the target writes it.
    pub(super) fn dim(&self, d: Dim, law: &PdcLaw) -> String {
        match self.lang {
            Lang::Rust => d.name().to_string(),
            Lang::C => d.value(law).max(1).to_string(),
        }
    }

    /// A field of the controller state.
    fn state(&self, field: &str) -> String {
        match self.lang {
            Lang::Rust => format!("st.{field}"),
            Lang::C => format!("st->{field}"),
        }
    }

    /// A constant declaration (C: file-static, Rust: public).
    pub(super) fn constant(&self, c: &Const, law: &PdcLaw, real: &str) -> String {
        let mut s = String::new();
        if !c.doc.is_empty() {
            match self.lang {
                Lang::Rust => writeln!(s, "/// {}", c.doc),
                Lang::C => writeln!(s, "/* {} */", c.doc),
            }
            .expect("writing to a String");
        }
        let line = match self.lang {
            Lang::Rust => {
                let elem = if c.boolean { "bool" } else { "Real" };
                let ty = c
                    .dims
                    .iter()
                    .rev()
                    .fold(elem.to_string(), |acc, d| format!("[{acc}; {}]", d.name()));
                format!("pub const {}: {ty} = {};", c.name, c.value)
            }
            Lang::C => {
                let dims: String = c.dims.iter().map(|d| format!("[{}]", self.dim(*d, law))).collect();
                format!("static const {real} {}{dims} = {};", c.name, c.value)
            }
        };
        s + &line + "\n"
    }

    /// The statements as the target's source, indented by `depth` levels.
    pub(super) fn statements(&self, body: &[Stmt], law: &PdcLaw, real: &str, depth: usize) -> String {
        body.iter().map(|st| self.statement(st, law, real, depth)).collect()
    }

    fn statement(&self, st: &Stmt, law: &PdcLaw, real: &str, depth: usize) -> String {
        let pad = "    ".repeat(depth);
        let rust = self.lang == Lang::Rust;
        match st {
            Stmt::Array { name, len, init } => match rust {
                true => format!("{pad}let mut {name} = [{init}; {}];\n", len.name()),
                false => format!(
                    "{pad}{real} {name}[{n}];\n{pad}for (k = 0; k < {n}; ++k) {name}[k] = {init};\n",
                    n = self.dim(*len, law)
                ),
            },
            Stmt::ArrayOf { name, items } => match rust {
                true => format!("{pad}let {name} = [{}];\n", items.join(", ")),
                false => format!("{pad}{real} {name}[{}] = {{{}}};\n", items.len(), items.join(", ")),
            },
            Stmt::For { var, bound, body } => {
                let inner = self.statements(body, law, real, depth + 1);
                match rust {
                    true => format!("{pad}for {var} in 0..{bound} {{\n{inner}{pad}}}\n"),
                    false => format!("{pad}for ({var} = 0; {var} < {bound}; ++{var}) {{\n{inner}{pad}}}\n"),
                }
            }
            Stmt::Real { name, init } => match rust {
                true => format!("{pad}let mut {name} = {init};\n"),
                false => format!("{pad}{real} {name} = {init};\n"),
            },
            Stmt::Set { lhs, op, rhs } => format!("{pad}{lhs} {op} {rhs};\n"),
            Stmt::Clamp { dst, src, lo, hi } => {
                let count = self.state("nonfinite_premises");
                let mid = format!("{} * ({lo} + {hi})", self.num(0.5));
                match rust {
                    true => format!(
                        "{pad}if {src}.is_nan() {{\n{pad}    {dst} = {mid};\n{pad}    {count} += 1;\n{pad}}} else {{\n{pad}    {dst} = if {src} < {lo} {{ {lo} }} else if {src} > {hi} {{ {hi} }} else {{ {src} }};\n{pad}}}\n"
                    ),
                    false => format!(
                        "{pad}if ({src} != {src}) {{\n{pad}    {dst} = {mid};\n{pad}    {count} += 1;\n{pad}}} else {{\n{pad}    {dst} = {src} < {lo} ? {lo} : ({src} > {hi} ? {hi} : {src});\n{pad}}}\n"
                    ),
                }
            }
            Stmt::SideWeight { dst, i, j, hi, lo } => match rust {
                true => format!("{pad}{dst} *= if SIDE_HI[{i}][{j}] {{ {hi} }} else {{ {lo} }};\n"),
                false => format!("{pad}{dst} *= SIDE[{i}][{j}] > {} ? {hi} : {lo};\n", self.num(0.5)),
            },
            Stmt::OutputFromFeedforward => match rust {
                true => format!("{pad}let mut u = U_FF;\n"),
                false => format!(
                    "{pad}for (r = 0; r < {}; ++r) u[r] = U_FF[r];\n",
                    self.dim(Dim::Inputs, law)
                ),
            },
            Stmt::ClipOutput => {
                let set = if rust { "clipped = true" } else { "clipped = 1" };
                // C wraps an `if` condition in parentheses.
                let test = |c: &str| if rust { c.to_string() } else { format!("({c})") };
                let (below, above) = (test("u[r] < U_LO[r]"), test("u[r] > U_HI[r]"));
                let clip = [
                    format!("{pad}    if {below} {{\n{pad}        u[r] = U_LO[r];\n{pad}        {set};\n"),
                    format!("{pad}    }} else if {above} {{\n{pad}        u[r] = U_HI[r];\n{pad}        {set};\n{pad}    }}\n"),
                ]
                .concat();
                let head = match rust {
                    true => "for r in 0..NU".to_string(),
                    false => format!("for (r = 0; r < {}; ++r)", self.dim(Dim::Inputs, law)),
                };
                format!("{pad}{head} {{\n{clip}{pad}}}\n")
            }
            Stmt::Integrate { q, k } => {
                let period = match (rust, law.period) {
                    (true, _) => "PERIOD".to_string(),
                    (false, Some(tp)) => self.num(tp),
                    (false, None) => unreachable!("Integrate is emitted only with a period"),
                };
                let update = format!(
                    "{} += {period} * (x[{k}] - x_ref[{k}]);",
                    self.state(&format!("xi[{q}]"))
                );
                // Conditional integration: ξ holds while a bound clipped u.
                match (law.input_bounds.is_some(), rust) {
                    (false, _) => format!("{pad}{update}\n"),
                    (true, true) => format!("{pad}if !clipped {{\n{pad}    {update}\n{pad}}}\n"),
                    (true, false) => format!("{pad}if (!clipped) {{\n{pad}    {update}\n{pad}}}\n"),
                }
            }
            Stmt::Estimate { decay, gain } => {
                let xi = self.state("xi[r]");
                let update = format!(
                    "{xi} = {} * {xi} + {} * u[r];",
                    self.num(*decay),
                    self.num(gain * (1.0 - decay))
                );
                match rust {
                    true => format!("{pad}for r in 0..NU {{\n{pad}    {update}\n{pad}}}\n"),
                    false => format!(
                        "{pad}for (r = 0; r < {}; ++r) {{\n{pad}    {update}\n{pad}}}\n",
                        self.dim(Dim::Inputs, law)
                    ),
                }
            }
        }
    }
}
