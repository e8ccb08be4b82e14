//! Premise expressions as C and Rust source. The spec's expressions are evaluated by exmex;
//! generated code needs them as source text with explicit precedence, `pow` for `^` and the
//! target's math functions, so they are parsed here into a small tree (the grammar exmex
//! accepts for premises; tests compare both evaluations at random points).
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

/// Functions code generation supports: (spec name, C / libm name).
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
        // Left-associative like exmex (2^3^2 = (2^3)^2), which defines what the spec means;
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
                    let (_, c_name) = FUNCTIONS
                        .iter()
                        .find(|(n, _)| *n == name)
                        .ok_or_else(|| format!("function '{name}' is not supported by code generation"))?;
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
                    _ => Node::Var(name.to_string()),
                })
            }
            Some(c) => Err(format!("unexpected '{}'", c as char)),
            None => Err("unexpected end of expression".into()),
        }
    }
}

/// Parses a premise expression; the error names what is not supported.
pub fn parse(text: &str) -> Result<Node, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    let n = p.expr()?;
    if p.peek().is_some() {
        return Err(format!(
            "unexpected '{}' (operators other than + - * / ^ are not supported by code generation)",
            &text[p.i..]
        ));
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
            Node::Bin(o, a, b) => {
                let (x, y) = (a.eval(var), b.eval(var));
                match o {
                    '+' => x + y,
                    '-' => x - y,
                    '*' => x * y,
                    '/' => x / y,
                    _ => x.powf(y),
                }
            }
            Node::Call(f, a) => {
                let x = a.eval(var);
                match *f {
                    "sin" => x.sin(),
                    "cos" => x.cos(),
                    "tan" => x.tan(),
                    "asin" => x.asin(),
                    "acos" => x.acos(),
                    "atan" => x.atan(),
                    "sinh" => x.sinh(),
                    "cosh" => x.cosh(),
                    "tanh" => x.tanh(),
                    "asinh" => x.asinh(),
                    "acosh" => x.acosh(),
                    "atanh" => x.atanh(),
                    "exp" => x.exp(),
                    "sqrt" => x.sqrt(),
                    "cbrt" => x.cbrt(),
                    "log" => x.ln(),
                    "log2" => x.log2(),
                    "log10" => x.log10(),
                    "fabs" => x.abs(),
                    "floor" => x.floor(),
                    "ceil" => x.ceil(),
                    _ => x.trunc(),
                }
            }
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
    fn agrees_with_exmex_on_premise_like_expressions() {
        let cases = [
            "cos(phi)*cos(theta)",
            "a1*dpsi - a2*Omega_r",
            "2^3^0.5 + x^-2",
            "x^2*y^0.5 - 2^-x",
            "-x*y + 3.5e-2/(1 + abs(y))",
            "sqrt(x^2 + y^2) - ln(2 + x*x)",
            "1 - (x - y) - x/y/2",
        ];
        for text in cases {
            let node = parse(text).unwrap();
            let e = Expr::parse(text).unwrap();
            for k in 0..20 {
                let vals = |n: &str| -> f64 {
                    let h = n.bytes().map(|b| b as f64).sum::<f64>();
                    0.3 + ((h * 0.37 + k as f64 * 0.71).sin()).abs()
                };
                let want = e.eval_with(|n| Some(vals(n))).unwrap();
                let got = node.eval(&vals);
                assert!(
                    (want - got).abs() <= 1e-14 * (1.0 + want.abs()),
                    "{text}: {want} vs {got}"
                );
            }
        }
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
        assert!(parse("signum(x)").unwrap_err().contains("not supported"));
    }
}
