//! Expressions in spec entries (`"a1*dpsi - a2*Omega_r"`, `"cos(phi)*cos(theta)"`), parsed by
//! exmex: floating point throughout (no integer division), the usual functions (`sin`, `cos`,
//! `sqrt`, `exp`, `^`, ...) and constants `PI`, `E`. Two exmex defaults are changed or guarded:
//! number literals accept scientific notation (`3.357e-5`), and `-x^2` is rejected because
//! exmex binds unary minus tighter than `^` (it would mean `(-x)^2`).
pub mod tree;

use exmex::prelude::*;
use exmex::{FloatOpsFactory, MatchLiteral, literal_matcher_from_pattern};

literal_matcher_from_pattern!(SciNumber, r"^([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?");

type Flat = FlatEx<f64, FloatOpsFactory<f64>, SciNumber>;

#[derive(Debug, Clone)]
enum Inner {
    Const(f64),
    Parsed(Box<Flat>),
}

/// A parsed expression and the names it uses.
#[derive(Debug, Clone)]
pub struct Expr {
    text: String,
    inner: Inner,
}

/// True when a unary minus applies to an operand that is then raised to a power (`-x^2`,
/// `2*-a^3`): exmex reads that as `(-x)^2`, unlike mathematics.
fn ambiguous_negative_power(text: &str) -> bool {
    let chars: Vec<char> = text.chars().filter(|c| !c.is_whitespace()).collect();
    for (i, &c) in chars.iter().enumerate() {
        if c != '-' {
            continue;
        }
        let unary = i == 0 || matches!(chars[i - 1], '(' | '+' | '-' | '*' | '/' | '^' | ',');
        if !unary {
            continue;
        }
        let mut j = i + 1;
        while j < chars.len() && (chars[j].is_ascii_alphanumeric() || chars[j] == '_' || chars[j] == '.') {
            j += 1;
        }
        if j > i + 1 && j < chars.len() && chars[j] == '^' {
            return true;
        }
    }
    false
}

impl Expr {
    /// Parses `text`; the error string explains what is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        if text.trim().is_empty() {
            return Err("empty expression".into());
        }
        if ambiguous_negative_power(text) {
            return Err("a unary minus before a power is ambiguous here (the parser reads -x^2 as (-x)^2): write -(x^2) or (-x)^2".into());
        }
        let flat = Flat::parse(text).map_err(|e| e.to_string())?;
        Ok(Expr {
            text: text.to_string(),
            inner: Inner::Parsed(Box::new(flat)),
        })
    }

    /// A constant (a number written directly in the spec).
    pub fn constant(v: f64) -> Self {
        Expr {
            text: format!("{v:?}"),
            inner: Inner::Const(v),
        }
    }

    /// The expression as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Variable names, in the order `eval_ordered` expects their values (alphabetical).
    pub fn names(&self) -> &[String] {
        match &self.inner {
            Inner::Const(_) => &[],
            Inner::Parsed(f) => f.var_names(),
        }
    }

    /// Evaluates with the variable values in the order of [`Expr::names`].
    pub fn eval_ordered(&self, values: &[f64]) -> Result<f64, String> {
        match &self.inner {
            Inner::Const(v) => Ok(*v),
            Inner::Parsed(f) => f.eval(values).map_err(|e| e.to_string()),
        }
    }

    /// Evaluates, looking each name up; an unknown name is an error naming it.
    pub fn eval_with(&self, lookup: impl Fn(&str) -> Option<f64>) -> Result<f64, String> {
        let vals = self
            .names()
            .iter()
            .map(|n| lookup(n).ok_or_else(|| format!("unknown name '{n}'")))
            .collect::<Result<Vec<_>, _>>()?;
        self.eval_ordered(&vals)
    }
}

/// An expression bound to fixed slots: each variable is either a known constant (parameter)
/// or an index into a runtime vector (premise values). Evaluation allocates nothing but one
/// small buffer, which matters in exactness checks and simulations.
#[derive(Debug, Clone)]
pub struct BoundExpr {
    expr: Expr,
    slots: Vec<Slot>,
}

/// What a name in a bound expression refers to.
#[derive(Debug, Clone, Copy)]
pub enum Slot {
    /// A parameter's value.
    Const(f64),
    /// Position in the runtime vector (a premise).
    Var(usize),
}

impl BoundExpr {
    /// Binds every name with `bind`; returns the first unbound name as the error.
    pub fn bind(expr: Expr, bind: impl Fn(&str) -> Option<Slot>) -> Result<Self, String> {
        let slots = expr
            .names()
            .iter()
            .map(|n| bind(n).ok_or_else(|| n.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(BoundExpr { expr, slots })
    }

    /// Binds the spec's parameters as constants and every other name through `var` (its
    /// index in the runtime vector); returns the first unbound name as the error.
    pub fn bind_parameters(
        expr: Expr,
        parameters: &indexmap::IndexMap<String, f64>,
        var: impl Fn(&str) -> Option<usize>,
    ) -> Result<Self, String> {
        Self::bind(expr, |n| {
            parameters
                .get(n)
                .map(|v| Slot::Const(*v))
                .or_else(|| var(n).map(Slot::Var))
        })
    }

    /// The expression as written.
    pub fn text(&self) -> &str {
        self.expr.text()
    }

    /// Indices of the runtime variables this expression reads.
    pub fn vars(&self) -> impl Iterator<Item = usize> + '_ {
        self.slots.iter().filter_map(|s| match s {
            Slot::Var(i) => Some(*i),
            Slot::Const(_) => None,
        })
    }

    /// The value with `vars` as the runtime vector.
    pub fn eval(&self, vars: &[f64]) -> f64 {
        let value = |s: &Slot| match *s {
            Slot::Const(c) => c,
            Slot::Var(i) => vars[i],
        };
        // The arity matches by construction, so exmex cannot fail here. A stack buffer for
        // the usual few variables keeps simulations allocation-free.
        if let Inner::Const(c) = self.expr.inner {
            return c;
        }
        if self.slots.len() <= 16 {
            let mut buf = [0.0; 16];
            for (b, s) in buf.iter_mut().zip(&self.slots) {
                *b = value(s);
            }
            return self.expr.eval_ordered(&buf[..self.slots.len()]).unwrap_or(f64::NAN);
        }
        let vals: Vec<f64> = self.slots.iter().map(value).collect();
        self.expr.eval_ordered(&vals).unwrap_or(f64::NAN)
    }

    /// The value when the expression reads no runtime variable (parameters only).
    pub fn constant_value(&self) -> Option<f64> {
        self.slots
            .iter()
            .all(|s| matches!(s, Slot::Const(_)))
            .then(|| self.eval(&[]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_not_integers_and_names_sorted() {
        let e = Expr::parse("1/2 + b*a").unwrap();
        assert_eq!(e.names(), &["a".to_string(), "b".to_string()]);
        assert_eq!(e.eval_ordered(&[2.0, 3.0]).unwrap(), 6.5);
    }

    #[test]
    fn thesis_style_names_are_variables_not_constants() {
        // e1, e6 (drag coefficients) must not be confused with Euler's number E.
        let e = Expr::parse("-e1*x + e6").unwrap();
        assert_eq!(e.names(), &["e1".to_string(), "e6".to_string(), "x".to_string()]);
        let v = e.eval_with(|n| match n {
            "e1" => Some(2.0),
            "e6" => Some(1.0),
            "x" => Some(3.0),
            _ => None,
        });
        assert_eq!(v.unwrap(), -5.0);
    }

    #[test]
    fn functions_constants_and_scientific_notation() {
        let e = Expr::parse("cos(PI/3)^2 + 1e-3").unwrap();
        assert!((e.eval_ordered(&[]).unwrap() - 0.251).abs() < 1e-15);
        let e = Expr::parse("x*3.357e-5 + 2.5E+2 + .5").unwrap();
        assert!((e.eval_ordered(&[2.0]).unwrap() - (6.714e-5 + 250.5)).abs() < 1e-12);
        assert_eq!(Expr::constant(-0.5).eval_ordered(&[]).unwrap(), -0.5);
        assert!(Expr::parse("2*").is_err());
        assert!(Expr::parse("  ").is_err());
    }

    #[test]
    fn unary_minus_before_power_is_rejected_not_misread() {
        for bad in ["-x^2", "2*-a^3", "(-b^2)", "1 + -c^2"] {
            assert!(Expr::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(Expr::parse("-(x^2)").unwrap().eval_ordered(&[3.0]).unwrap(), -9.0);
        assert_eq!(Expr::parse("0-x^2").unwrap().eval_ordered(&[3.0]).unwrap(), -9.0);
        assert_eq!(Expr::parse("a-b^2").unwrap().eval_ordered(&[1.0, 3.0]).unwrap(), -8.0);
        assert_eq!(Expr::parse("-x*y").unwrap().eval_ordered(&[2.0, 3.0]).unwrap(), -6.0);
    }

    #[test]
    fn bound_expressions_read_slots() {
        let e = Expr::parse("k*z").unwrap();
        let b = BoundExpr::bind(e, |n| match n {
            "k" => Some(Slot::Const(3.0)),
            "z" => Some(Slot::Var(1)),
            _ => None,
        })
        .unwrap();
        assert_eq!(b.eval(&[10.0, 2.0]), 6.0);
        assert_eq!(b.vars().collect::<Vec<_>>(), vec![1]);
        let unbound = BoundExpr::bind(Expr::parse("q").unwrap(), |_| None);
        assert_eq!(unbound.unwrap_err(), "q");
    }
}
