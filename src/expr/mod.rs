//! The expression language of spec entries (`"a1*dpsi - a2*Omega_r"`, `"cos(phi)*cos(theta)"`):
//! one parser ([`tree`]) whose tree serves evaluation here and code emission in `codegen`.
//! Floating point throughout (no integer division); `+ - * / ^` (`^` left-associative, as
//! the specs were written for); the functions of [`tree`]; constants `PI`, `E`, `TAU`;
//! scientific notation (`3.357e-5`). A unary minus before a power (`-x^2`, `-cos(x)^2`) is
//! refused as ambiguous: earlier tsfc versions read it as `(-x)^2`.
//!
//! Why a parser of our own and not a crate: code emission (and the interval enclosure of
//! premises) needs the expression tree with explicit precedence, which exmex, used before,
//! does not expose; with two parsers the evaluation and the generated code could disagree
//! (they did on `-cos(x)^2`).
pub mod interval;
pub mod tree;

use tree::Node;

/// A parsed expression and the names it uses.
#[derive(Debug, Clone)]
pub struct Expr {
    text: String,
    node: Node,
    /// Names it reads, sorted (the order [`Expr::eval_ordered`] expects).
    names: Vec<String>,
}

/// True when a unary minus applies to an operand that is then raised to a power (`-x^2`,
/// `2*-a^3`, `-cos(x)^2`, `-(a+b)^2`): mathematics reads `-(x^2)`, while specs written for
/// earlier tsfc versions meant `(-x)^2`, so it is refused rather than guessed.
fn ambiguous_negative_power(text: &str) -> bool {
    let chars: Vec<char> = text.chars().filter(|c| !c.is_whitespace()).collect();
    for (i, &c) in chars.iter().enumerate() {
        let unary = c == '-' && (i == 0 || matches!(chars[i - 1], '(' | '+' | '-' | '*' | '/' | '^' | ','));
        if !unary {
            continue;
        }
        let mut j = i + 1;
        while j < chars.len() && (chars[j].is_ascii_alphanumeric() || chars[j] == '_' || chars[j] == '.') {
            j += 1;
        }
        // A function call or a parenthesized base: skip to the matching parenthesis.
        if j < chars.len() && chars[j] == '(' {
            let mut depth = 0;
            while j < chars.len() {
                match chars[j] {
                    '(' => depth += 1,
                    ')' => depth -= 1,
                    _ => {}
                }
                j += 1;
                if depth == 0 {
                    break;
                }
            }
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
            return Err("a unary minus before a power is ambiguous here (earlier versions read -x^2 as (-x)^2): write -(x^2) or (-x)^2".into());
        }
        let node = tree::parse(text)?;
        let mut names = Vec::new();
        node.vars(&mut names);
        names.sort();
        Ok(Expr {
            text: text.to_string(),
            node,
            names,
        })
    }

    /// A constant (a number written directly in the spec).
    pub fn constant(v: f64) -> Self {
        Expr {
            text: format!("{v:?}"),
            node: Node::Num(v),
            names: Vec::new(),
        }
    }

    /// The expression as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The parsed tree (code emission walks it).
    pub fn tree(&self) -> &Node {
        &self.node
    }

    /// Variable names, in the order `eval_ordered` expects their values (alphabetical).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Evaluates with the variable values in the order of [`Expr::names`].
    pub fn eval_ordered(&self, values: &[f64]) -> Result<f64, String> {
        if values.len() != self.names.len() {
            return Err(format!("expected {} values, got {}", self.names.len(), values.len()));
        }
        Ok(self.node.eval(&|n| {
            let k = self
                .names
                .binary_search_by(|x| x.as_str().cmp(n))
                .expect("a name of the tree");
            values[k]
        }))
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
/// or an index into a runtime vector (premise values). Binding compiles the tree with the
/// constants folded in, so evaluation allocates nothing, which matters in exactness checks
/// and simulations.
#[derive(Debug, Clone)]
pub struct BoundExpr {
    text: String,
    code: Compiled,
    slots: Vec<Slot>,
}

/// A tree whose names are runtime-vector positions.
#[derive(Debug, Clone)]
enum Compiled {
    Num(f64),
    Var(usize),
    Neg(Box<Compiled>),
    Bin(char, Box<Compiled>, Box<Compiled>),
    Call(fn(f64) -> f64, Box<Compiled>),
}

impl Compiled {
    fn new(node: &Node, slot: &dyn Fn(&str) -> Slot) -> Self {
        match node {
            Node::Num(v) => Compiled::Num(*v),
            Node::Var(n) => match slot(n) {
                Slot::Const(c) => Compiled::Num(c),
                Slot::Var(i) => Compiled::Var(i),
            },
            Node::Neg(a) => Compiled::Neg(Box::new(Compiled::new(a, slot))),
            Node::Bin(o, a, b) => Compiled::Bin(*o, Box::new(Compiled::new(a, slot)), Box::new(Compiled::new(b, slot))),
            Node::Call(f, a) => Compiled::Call(tree::function(f), Box::new(Compiled::new(a, slot))),
        }
    }

    fn eval(&self, vars: &[f64]) -> f64 {
        match self {
            Compiled::Num(v) => *v,
            Compiled::Var(i) => vars[*i],
            Compiled::Neg(a) => -a.eval(vars),
            Compiled::Bin(o, a, b) => tree::binary(*o, a.eval(vars), b.eval(vars)),
            Compiled::Call(f, a) => f(a.eval(vars)),
        }
    }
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
        let slot = |n: &str| {
            slots[expr
                .names
                .binary_search_by(|x| x.as_str().cmp(n))
                .expect("a name of the tree")]
        };
        let code = Compiled::new(&expr.node, &slot);
        Ok(BoundExpr {
            text: expr.text,
            code,
            slots,
        })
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
        &self.text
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
        self.code.eval(vars)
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
        for bad in [
            "-x^2",
            "2*-a^3",
            "(-b^2)",
            "1 + -c^2",
            "-cos(x)^2",
            "-(a+b)^2",
            "2*-sqrt(y)^3",
        ] {
            assert!(Expr::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(Expr::parse("-(x^2)").unwrap().eval_ordered(&[3.0]).unwrap(), -9.0);
        assert_eq!(Expr::parse("0-x^2").unwrap().eval_ordered(&[3.0]).unwrap(), -9.0);
        assert_eq!(Expr::parse("a-b^2").unwrap().eval_ordered(&[1.0, 3.0]).unwrap(), -8.0);
        assert_eq!(Expr::parse("-x*y").unwrap().eval_ordered(&[2.0, 3.0]).unwrap(), -6.0);
        assert_eq!(Expr::parse("-cos(x)*2").unwrap().eval_ordered(&[0.0]).unwrap(), -2.0);
        assert_eq!(Expr::parse("(-x)^2").unwrap().eval_ordered(&[3.0]).unwrap(), 9.0);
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
