//! The parser of spec expressions and its tree: evaluated by [`super::BoundExpr`] and
//! emitted as C or Rust source (explicit precedence, `pow` for `^`, the target's math
//! functions) by code generation, so both read an expression the same way.
use std::fmt::Write as _;

/// A parsed expression (the tree code emission walks).
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// A number.
    Num(f64),
    /// A name.
    Var(String),
    /// `-a`.
    Neg(Box<Node>),
    /// `a op b` for `+ - * / ^`.
    Bin(char, Box<Node>, Box<Node>),
    /// `f(a)` for a supported function.
    Call(&'static str, Box<Node>),
}

/// The functions of the expression language: (spec name, C / libm name).
const FUNCTIONS: &[(&str, &str)] = &[
    ("sin", "sin"),
    ("cos", "cos"),
    ("tan", "tan"),
    ("asin", "asin"),
    ("acos", "acos"),
    ("atan", "atan"),
    ("sinh", "sinh"),
    ("cosh", "cosh"),
    ("tanh", "tanh"),
    ("asinh", "asinh"),
    ("acosh", "acosh"),
    ("atanh", "atanh"),
    ("exp", "exp"),
    ("sqrt", "sqrt"),
    ("cbrt", "cbrt"),
    ("ln", "log"),
    ("log", "log"),
    ("log2", "log2"),
    ("log10", "log10"),
    ("abs", "fabs"),
    ("floor", "floor"),
    ("ceil", "ceil"),
    ("trunc", "trunc"),
    // sin(x)/x with its removable singularity removed (1 at 0; theory.md §12).
    ("sinc", "sinc"),
];

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }
    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    fn expr(&mut self) -> Result<Node, String> {
        let mut l = self.term()?;
        loop {
            if self.eat(b'+') {
                l = Node::Bin('+', Box::new(l), Box::new(self.term()?));
            } else if self.eat(b'-') {
                l = Node::Bin('-', Box::new(l), Box::new(self.term()?));
            } else {
                return Ok(l);
            }
        }
    }
    fn term(&mut self) -> Result<Node, String> {
        let mut l = self.unary()?;
        loop {
            if self.eat(b'*') {
                l = Node::Bin('*', Box::new(l), Box::new(self.unary()?));
            } else if self.eat(b'/') {
                l = Node::Bin('/', Box::new(l), Box::new(self.unary()?));
            } else {
                return Ok(l);
            }
        }
    }
    fn unary(&mut self) -> Result<Node, String> {
        if self.eat(b'-') {
            return Ok(Node::Neg(Box::new(self.unary()?)));
        }
        if self.eat(b'+') {
            return self.unary();
        }
        let mut base = self.atom()?;
        // Left-associative (2^3^2 = (2^3)^2), as specs were written for earlier versions (exmex);
        // the exponent may carry a sign (x^-2).
        while self.eat(b'^') {
            let exp = if self.eat(b'-') {
                Node::Neg(Box::new(self.atom()?))
            } else {
                self.eat(b'+');
                self.atom()?
            };
            base = Node::Bin('^', Box::new(base), Box::new(exp));
        }
        Ok(base)
    }
    fn atom(&mut self) -> Result<Node, String> {
        match self.peek() {
            Some(b'(') => {
                self.i += 1;
                let e = self.expr()?;
                if !self.eat(b')') {
                    return Err("missing ')'".into());
                }
                Ok(e)
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => {
                let start = self.i;
                while self.i < self.s.len() && (self.s[self.i].is_ascii_digit() || self.s[self.i] == b'.') {
                    self.i += 1;
                }
                if self.i < self.s.len() && (self.s[self.i] == b'e' || self.s[self.i] == b'E') {
                    let save = self.i;
                    self.i += 1;
                    if self.i < self.s.len() && (self.s[self.i] == b'+' || self.s[self.i] == b'-') {
                        self.i += 1;
                    }
                    if self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                        while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                            self.i += 1;
                        }
                    } else {
                        self.i = save;
                    }
                }
                let t = std::str::from_utf8(&self.s[start..self.i]).map_err(|e| e.to_string())?;
                t.parse::<f64>().map(Node::Num).map_err(|_| format!("bad number '{t}'"))
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let start = self.i;
                while self.i < self.s.len() && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_') {
                    self.i += 1;
                }
                let name = std::str::from_utf8(&self.s[start..self.i]).map_err(|e| e.to_string())?;
                if self.peek() == Some(b'(') {
                    let (_, c_name) = FUNCTIONS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
                        let known: Vec<&str> = FUNCTIONS.iter().map(|f| f.0).collect();
                        format!("unknown function '{name}' (functions: {})", known.join(", "))
                    })?;
                    self.i += 1;
                    let arg = self.expr()?;
                    if !self.eat(b')') {
                        return Err(format!("missing ')' after the argument of {name}"));
                    }
                    return Ok(Node::Call(c_name, Box::new(arg)));
                }
                Ok(match name {
                    "PI" => Node::Num(std::f64::consts::PI),
                    "E" => Node::Num(std::f64::consts::E),
                    "TAU" => Node::Num(std::f64::consts::TAU),
                    "e" => Node::Num(std::f64::consts::E),
                    _ => Node::Var(name.to_string()),
                })
            }
            Some(c) => Err(format!("unexpected '{}'", c as char)),
            None => Err("unexpected end of expression".into()),
        }
    }
}

/// The Rust function for a C / libm function name of the expression language.
pub fn function(c_name: &str) -> fn(f64) -> f64 {
    match c_name {
        "sin" => f64::sin,
        "cos" => f64::cos,
        "tan" => f64::tan,
        "asin" => f64::asin,
        "acos" => f64::acos,
        "atan" => f64::atan,
        "sinh" => f64::sinh,
        "cosh" => f64::cosh,
        "tanh" => f64::tanh,
        "asinh" => f64::asinh,
        "acosh" => f64::acosh,
        "atanh" => f64::atanh,
        "exp" => f64::exp,
        "sqrt" => f64::sqrt,
        "cbrt" => f64::cbrt,
        "log" => f64::ln,
        "log2" => f64::log2,
        "log10" => f64::log10,
        "fabs" => f64::abs,
        "floor" => f64::floor,
        "ceil" => f64::ceil,
        "sinc" => sinc,
        _ => f64::trunc,
    }
}

/// Below this |x|, `sinc` uses its series `1 − x²/6` (error below x⁴/120 < 1e-18).
pub const SINC_SERIES_BELOW: f64 = 1e-4;

/// `sin(x)/x`, 1 at 0 (the removable singularity of sector premises; theory.md §12). The
/// generated C and Rust use the same formula.
pub fn sinc(x: f64) -> f64 {
    if x.abs() < SINC_SERIES_BELOW {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// `x op y` for `+ - * / ^`.
pub fn binary(op: char, x: f64, y: f64) -> f64 {
    match op {
        '+' => x + y,
        '-' => x - y,
        '*' => x * y,
        '/' => x / y,
        _ => x.powf(y),
    }
}

/// Parses an expression; the error says what is wrong.
pub fn parse(text: &str) -> Result<Node, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    let n = p.expr()?;
    if p.peek().is_some() {
        return Err(format!("unexpected '{}' (the operators are + - * / ^)", &text[p.i..]));
    }
    Ok(n)
}

impl Node {
    /// Replaces variables found in `consts` (parameters) by their values.
    pub fn substitute(self, consts: &dyn Fn(&str) -> Option<f64>) -> Node {
        match self {
            Node::Num(v) => Node::Num(v),
            Node::Var(v) => consts(&v).map_or(Node::Var(v), Node::Num),
            Node::Neg(a) => Node::Neg(Box::new(a.substitute(consts))),
            Node::Bin(o, a, b) => Node::Bin(o, Box::new(a.substitute(consts)), Box::new(b.substitute(consts))),
            Node::Call(f, a) => Node::Call(f, Box::new(a.substitute(consts))),
        }
    }

    /// Appends the names it uses (each once).
    pub fn vars(&self, out: &mut Vec<String>) {
        match self {
            Node::Num(_) => {}
            Node::Var(v) => {
                if !out.contains(v) {
                    out.push(v.clone());
                }
            }
            Node::Neg(a) | Node::Call(_, a) => a.vars(out),
            Node::Bin(_, a, b) => {
                a.vars(out);
                b.vars(out);
            }
        }
    }

    /// Math functions used (their C / libm names).
    pub fn functions(&self, out: &mut Vec<&'static str>) {
        match self {
            Node::Num(_) | Node::Var(_) => {}
            Node::Neg(a) => a.functions(out),
            Node::Call(f, a) => {
                if !out.contains(f) {
                    out.push(f);
                }
                a.functions(out);
            }
            Node::Bin(o, a, b) => {
                if *o == '^' && !out.contains(&"pow") {
                    out.push("pow");
                }
                a.functions(out);
                b.functions(out);
            }
        }
    }

    /// Floating-point operations (a call counts as one).
    pub fn flops(&self) -> usize {
        match self {
            Node::Num(_) | Node::Var(_) => 0,
            Node::Neg(a) | Node::Call(_, a) => 1 + a.flops(),
            Node::Bin(_, a, b) => 1 + a.flops() + b.flops(),
        }
    }

    /// Its value, with `var` giving each name's value.
    pub fn eval(&self, var: &dyn Fn(&str) -> f64) -> f64 {
        match self {
            Node::Num(v) => *v,
            Node::Var(v) => var(v),
            Node::Neg(a) => -a.eval(var),
            Node::Bin(o, a, b) => binary(*o, a.eval(var), b.eval(var)),
            Node::Call(f, a) => function(f)(a.eval(var)),
        }
    }

    /// Source text; `var` maps a variable to its target expression, `call` a function name to
    /// its target spelling (`cos` in C, `libm::cos` in Rust), `num` formats a literal.
    pub fn emit(
        &self,
        var: &dyn Fn(&str) -> String,
        call: &dyn Fn(&str) -> String,
        num: &dyn Fn(f64) -> String,
    ) -> String {
        let mut s = String::new();
        self.emit_into(&mut s, var, call, num);
        s
    }

    fn emit_into(
        &self,
        s: &mut String,
        var: &dyn Fn(&str) -> String,
        call: &dyn Fn(&str) -> String,
        num: &dyn Fn(f64) -> String,
    ) {
        match self {
            Node::Num(v) => s.push_str(&num(*v)),
            Node::Var(v) => s.push_str(&var(v)),
            Node::Neg(a) => {
                s.push_str("(-");
                a.emit_into(s, var, call, num);
                s.push(')');
            }
            Node::Bin('^', a, b) => {
                let _ = write!(s, "{}(", call("pow"));
                a.emit_into(s, var, call, num);
                s.push_str(", ");
                b.emit_into(s, var, call, num);
                s.push(')');
            }
            Node::Bin(o, a, b) => {
                s.push('(');
                a.emit_into(s, var, call, num);
                let _ = write!(s, " {o} ");
                b.emit_into(s, var, call, num);
                s.push(')');
            }
            Node::Call(f, a) => {
                let _ = write!(s, "{}(", call(f));
                a.emit_into(s, var, call, num);
                s.push(')');
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Expr;

    #[test]
    fn known_values_with_the_usual_precedence() {
        let at = |text: &str, x: f64, y: f64| {
            parse(text).unwrap().eval(&|n| match n {
                "x" => x,
                "y" => y,
                other => panic!("unexpected name {other}"),
            })
        };
        assert_eq!(at("1 - (x - y) - x/y/2", 4.0, 2.0), 1.0 - 2.0 - 1.0);
        assert_eq!(at("2^3^0.5", 0.0, 0.0), 8f64.powf(0.5)); // left-associative
        assert_eq!(at("x^-2 + 2^-x", 2.0, 0.0), 0.25 + 0.25);
        assert_eq!(at("-x*y + 3.5e-2/(1 + abs(y))", 2.0, -3.0), 6.0 + 0.035 / 4.0);
        assert!((at("sqrt(x^2 + y^2) - ln(E)", 3.0, 4.0) - 4.0).abs() < 1e-15);
        assert!((at("cos(x)*cos(y)", 0.0, PI_OVER_3) - 0.5).abs() < 1e-15);
        assert_eq!(at("-(x^2)", 3.0, 0.0), -9.0);
        assert_eq!(at("(-x)^2", 3.0, 0.0), 9.0);
    }

    const PI_OVER_3: f64 = std::f64::consts::FRAC_PI_3;

    #[test]
    fn the_evaluated_expression_is_the_emitted_one() {
        // Expr (evaluation) and code emission walk the same tree.
        let e = Expr::parse("a1*dpsi - a2*Omega_r + cos(phi)^2").unwrap();
        assert_eq!(e.tree(), &parse("a1*dpsi - a2*Omega_r + cos(phi)^2").unwrap());
        let v = e.eval_with(|n| Some(if n == "phi" { 0.0 } else { 2.0 })).unwrap();
        assert_eq!(v, 2.0 * 2.0 - 2.0 * 2.0 + 1.0);
    }

    #[test]
    fn sinc_is_one_at_zero_and_sin_x_over_x_elsewhere() {
        assert_eq!(sinc(0.0), 1.0);
        for x in [1e-9, -3e-5, 9.9e-5, 1e-4, 0.5, -2.0, 7.0] {
            let want = if x == 0.0 { 1.0 } else { f64::sin(x) / x };
            assert!((sinc(x) - want).abs() < 1e-15, "sinc({x})");
        }
        assert_eq!(function("sinc")(0.0), 1.0);
        assert!(parse("sinc(x)").is_ok());
    }

    #[test]
    fn emits_explicit_precedence_and_pow() {
        let n = parse("-a + b*c^2").unwrap();
        let c = n.emit(&|v| format!("x_{v}"), &|f| f.to_string(), &|v| format!("{v:?}"));
        assert_eq!(c, "((-x_a) + (x_b * pow(x_c, 2.0)))");
        let mut f = Vec::new();
        parse("cos(x)*sqrt(y)^2").unwrap().functions(&mut f);
        assert_eq!(f, vec!["cos", "pow", "sqrt"]);
        assert!(parse("x atan2 y").is_err());
        assert!(parse("signum(x)").unwrap_err().contains("unknown function 'signum'"));
    }
}
