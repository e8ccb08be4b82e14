//! Interval enclosures of expressions (theory.md §9): for every variable in an interval,
//! an interval that provably contains every value the expression takes — an enclosure of the
//! range, not sampling. Each operation rounds outward (one ulp for the IEEE operations, which
//! are correctly rounded; four ulps relative for the math library's functions, whose error is
//! below one ulp), and the trigonometric functions account for every extremum inside the
//! argument interval.
//!
//! Written here rather than taken from a crate, for a measured reason: `inari`, the maintained
//! IEEE 1788 crate, builds GMP and MPFR from C sources (`gmp-mpfr-sys`), and on the project's
//! CI machine that build fails ("configure: error: No usable m4 in $PATH"), while the brief
//! promises a Rust build that needs nothing but `cargo`. The enclosures tsfc needs are a few
//! dozen lines over `f64::next_up`.
use super::tree::Node;

/// A closed interval `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

const EPS: f64 = f64::EPSILON;

/// Bounds `(lo, hi)` on the exact `a + b`: the rounded sum, moved one ulp only in the
/// direction of its exact error (Knuth's TwoSum), so exact sums stay exact.
fn sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    bound(s, err)
}

/// Bounds on the exact `a · b`: the fused multiply-add gives the exact error of the product.
fn product(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    if p == 0.0 && a != 0.0 && b != 0.0 {
        // Underflowed to zero: the residual is not representable.
        return (-f64::MIN_POSITIVE, f64::MIN_POSITIVE);
    }
    bound(p, a.mul_add(b, -p))
}

/// Bounds on the exact `a / b` (b ≠ 0): the residual `a − q b` is exact by FMA.
fn quotient(a: f64, b: f64) -> (f64, f64) {
    let q = a / b;
    let r = (-q).mul_add(b, a);
    // a/b − q = r/b: its sign is the sign of r times the sign of b.
    bound(q, if b > 0.0 { r } else { -r })
}

fn bound(v: f64, err: f64) -> (f64, f64) {
    if !v.is_finite() || !err.is_finite() {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    // A product that underflows has an inexact residual: widen both ways then.
    if v != 0.0 && v.abs() < f64::MIN_POSITIVE * 4.0 {
        return (v.next_down(), v.next_up());
    }
    if err > 0.0 {
        (v, v.next_up())
    } else if err < 0.0 {
        (v.next_down(), v)
    } else {
        (v, v)
    }
}

impl Interval {
    /// `[lo, hi]` (lo ≤ hi).
    pub fn new(lo: f64, hi: f64) -> Self {
        Interval { lo, hi }
    }

    /// The one-point interval.
    pub fn point(v: f64) -> Self {
        Interval { lo: v, hi: v }
    }

    /// Whether `self ⊆ [lo, hi]`.
    pub fn inside(&self, lo: f64, hi: f64) -> bool {
        self.lo >= lo && self.hi <= hi
    }

    /// Four ulps relative outward (a math library function), clamped to `[floor, ceil]`.
    fn out_fn(lo: f64, hi: f64, floor: f64, ceil: f64) -> Self {
        let w = |v: f64| 4.0 * EPS * v.abs() + f64::MIN_POSITIVE;
        Interval {
            lo: (lo - w(lo)).max(floor),
            hi: (hi + w(hi)).min(ceil),
        }
    }

    fn add(self, o: Self) -> Self {
        Self::new(sum(self.lo, o.lo).0, sum(self.hi, o.hi).1)
    }

    fn sub(self, o: Self) -> Self {
        Self::new(sum(self.lo, -o.hi).0, sum(self.hi, -o.lo).1)
    }

    fn mul(self, o: Self) -> Self {
        let p = [
            product(self.lo, o.lo),
            product(self.lo, o.hi),
            product(self.hi, o.lo),
            product(self.hi, o.hi),
        ];
        Self::new(
            p.iter().map(|b| b.0).fold(f64::INFINITY, f64::min),
            p.iter().map(|b| b.1).fold(f64::NEG_INFINITY, f64::max),
        )
    }

    fn div(self, o: Self) -> Result<Self, String> {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Err("a divisor's range contains 0".into());
        }
        Ok(self.mul(Self::new(quotient(1.0, o.hi).0, quotient(1.0, o.lo).1)))
    }

    /// `self^e` for an exponent interval `e`: an integer power of any base, or any power of a
    /// positive base (monotone in each argument, so the corners bound it).
    fn pow(self, e: Self) -> Result<Self, String> {
        if e.lo == e.hi && e.lo.fract() == 0.0 && e.lo.abs() <= 64.0 {
            let n = e.lo as i32;
            if n == 0 {
                return Ok(Self::point(1.0));
            }
            let mut acc = Self::point(1.0);
            let base = if n < 0 { Self::point(1.0).div(self)? } else { self };
            for _ in 0..n.unsigned_abs() {
                acc = acc.mul(base);
            }
            // An even power of an interval around 0 is at least 0 (the product overestimates).
            if n % 2 == 0 {
                acc.lo = acc.lo.max(0.0);
            }
            return Ok(acc);
        }
        if self.lo <= 0.0 {
            return Err("a non-integer power of a base that can be <= 0".into());
        }
        let c = [
            self.lo.powf(e.lo),
            self.lo.powf(e.hi),
            self.hi.powf(e.lo),
            self.hi.powf(e.hi),
        ];
        let (lo, hi) = (
            c.iter().copied().fold(f64::INFINITY, f64::min),
            c.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        Ok(Self::out_fn(lo, hi, 0.0, f64::INFINITY))
    }

    /// `cos` over the interval: the ends, plus 1 if some `2kπ` and −1 if some `(2k+1)π` lies
    /// inside (tested with a margin, so a near miss counts as inside).
    fn cos(self) -> Self {
        if self.hi - self.lo >= 2.0 * std::f64::consts::PI || self.lo.is_nan() || self.hi.is_nan() {
            return Self::new(-1.0, 1.0);
        }
        let (a, b) = (self.lo.cos(), self.hi.cos());
        let (mut lo, mut hi) = (a.min(b), a.max(b));
        let pi = std::f64::consts::PI;
        let first = (self.lo / pi - 1e-9).ceil() as i64;
        let last = (self.hi / pi + 1e-9).floor() as i64;
        for k in first..=last {
            if k.rem_euclid(2) == 0 {
                hi = 1.0;
            } else {
                lo = -1.0;
            }
        }
        Self::out_fn(lo, hi, -1.0, 1.0)
    }

    /// `sin(x)/x`: even, decreasing in |x| on [0, π] from 1 to 0, and within
    /// [−0.2172336282112216, 1] everywhere (its minimum is at |x| ≈ 4.4934).
    fn sinc(self) -> Self {
        const MIN: f64 = -0.217_233_628_211_221_7;
        let far = self.lo.abs().max(self.hi.abs());
        let near = if self.lo <= 0.0 && self.hi >= 0.0 {
            0.0
        } else {
            self.lo.abs().min(self.hi.abs())
        };
        if far <= std::f64::consts::PI {
            let f = super::tree::sinc;
            Self::out_fn(f(far), f(near), MIN, 1.0)
        } else {
            Self::new(MIN - 1e-12, 1.0)
        }
    }

    /// An increasing function on its domain `[dmin, dmax]`, range `[rmin, rmax]`.
    fn increasing(self, f: fn(f64) -> f64, domain: (f64, f64), range: (f64, f64), name: &str) -> Result<Self, String> {
        if self.lo < domain.0 || self.hi > domain.1 {
            return Err(format!(
                "{name} of a range outside its domain [{}, {}]",
                domain.0, domain.1
            ));
        }
        Ok(Self::out_fn(f(self.lo), f(self.hi), range.0, range.1))
    }

    fn call(self, f: &str) -> Result<Self, String> {
        let inf = f64::INFINITY;
        let all = (-inf, inf);
        let pi = std::f64::consts::PI;
        match f {
            "cos" => Ok(self.cos()),
            // π/2 as a float is within half an ulp of the real one: widen it by one ulp.
            "sin" => Ok(self.sub(Self::new((pi / 2.0).next_down(), (pi / 2.0).next_up())).cos()),
            "tan" => {
                // No pole (π/2 + kπ) inside: then tan is increasing on the interval.
                let first = ((self.lo - pi / 2.0) / pi - 1e-9).ceil();
                let last = ((self.hi - pi / 2.0) / pi + 1e-9).floor();
                if first <= last || self.hi - self.lo >= pi {
                    return Err("tan of a range that contains a pole".into());
                }
                self.increasing(f64::tan, all, all, f)
            }
            "exp" => self.increasing(f64::exp, all, (0.0, inf), f),
            "log" => self.increasing(f64::ln, (f64::MIN_POSITIVE, inf), all, f),
            "log2" => self.increasing(f64::log2, (f64::MIN_POSITIVE, inf), all, f),
            "log10" => self.increasing(f64::log10, (f64::MIN_POSITIVE, inf), all, f),
            "sqrt" => self.increasing(f64::sqrt, (0.0, inf), (0.0, inf), f),
            "cbrt" => self.increasing(f64::cbrt, all, all, f),
            "atan" => self.increasing(f64::atan, all, (-pi / 2.0, pi / 2.0), f),
            "tanh" => self.increasing(f64::tanh, all, (-1.0, 1.0), f),
            "sinh" => self.increasing(f64::sinh, all, all, f),
            "asinh" => self.increasing(f64::asinh, all, all, f),
            "asin" => self.increasing(f64::asin, (-1.0, 1.0), (-pi / 2.0, pi / 2.0), f),
            "atanh" => self.increasing(f64::atanh, (-1.0, 1.0), all, f),
            "acosh" => self.increasing(f64::acosh, (1.0, inf), (0.0, inf), f),
            "acos" => {
                let r = Self::new(-self.hi, -self.lo).increasing(|v| (-v).acos(), (-1.0, 1.0), (0.0, pi), f)?;
                Ok(r)
            }
            "cosh" => {
                let m = self.lo.abs().max(self.hi.abs());
                let lo = if self.lo <= 0.0 && self.hi >= 0.0 {
                    1.0
                } else {
                    self.lo.abs().min(self.hi.abs()).cosh()
                };
                Ok(Self::out_fn(lo, m.cosh(), 1.0, inf))
            }
            "fabs" => {
                let lo = if self.lo <= 0.0 && self.hi >= 0.0 {
                    0.0
                } else {
                    self.lo.abs().min(self.hi.abs())
                };
                Ok(Self::new(lo, self.lo.abs().max(self.hi.abs())))
            }
            "sinc" => Ok(self.sinc()),
            "floor" => Ok(Self::new(self.lo.floor(), self.hi.floor())),
            "ceil" => Ok(Self::new(self.lo.ceil(), self.hi.ceil())),
            _ => Ok(Self::new(self.lo.trunc(), self.hi.trunc())),
        }
    }
}

impl Node {
    /// An enclosure of the expression's range with `var` giving each name's interval; `Err`
    /// when none can be formed (a divisor or logarithm whose range reaches 0, a pole).
    pub fn enclose(&self, var: &dyn Fn(&str) -> Option<Interval>) -> Result<Interval, String> {
        let r = match self {
            Node::Num(v) => Interval::point(*v),
            Node::Var(v) => var(v).ok_or_else(|| format!("no range for '{v}'"))?,
            Node::Neg(a) => {
                let i = a.enclose(var)?;
                Interval::new(-i.hi, -i.lo)
            }
            Node::Bin(op, a, b) => {
                let (x, y) = (a.enclose(var)?, b.enclose(var)?);
                match op {
                    '+' => x.add(y),
                    '-' => x.sub(y),
                    '*' => x.mul(y),
                    '/' => x.div(y)?,
                    _ => x.pow(y)?,
                }
            }
            Node::Call(f, a) => a.enclose(var)?.call(f)?,
        };
        if r.lo.is_nan() || r.hi.is_nan() {
            return Err("the enclosure is not finite".into());
        }
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::tree::parse;

    fn range(text: &str, vars: &[(&str, f64, f64)]) -> Result<Interval, String> {
        let n = parse(text).unwrap();
        n.enclose(&|name| vars.iter().find(|v| v.0 == name).map(|v| Interval::new(v.1, v.2)))
    }

    /// The enclosure contains every sampled value and is not much wider than the true range.
    fn encloses(text: &str, vars: &[(&str, f64, f64)], true_lo: f64, true_hi: f64) {
        let r = range(text, vars).unwrap();
        let n = parse(text).unwrap();
        for k in 0..=200 {
            let t = k as f64 / 200.0;
            let v = n.eval(&|name| {
                let (_, lo, hi) = vars.iter().find(|v| v.0 == name).copied().unwrap();
                lo + t * (hi - lo)
            });
            assert!(r.lo <= v && v <= r.hi, "{text}: {v} outside {r:?}");
        }
        assert!(
            r.lo <= true_lo && r.hi >= true_hi,
            "{text}: {r:?} misses [{true_lo}, {true_hi}]"
        );
        assert!(
            r.lo > true_lo - 1e-12 && r.hi < true_hi + 1e-12,
            "{text}: {r:?} too wide"
        );
    }

    #[test]
    fn enclosures_contain_the_range_and_are_tight_for_single_occurrences() {
        let m = 0.6f64;
        encloses("cos(x)", &[("x", -m, m)], m.cos(), 1.0);
        encloses("cos(x)", &[("x", 2.0, 4.0)], -1.0, 2f64.cos().max(4f64.cos()));
        encloses("sin(x)", &[("x", 0.1, 2.0)], 0.1f64.sin(), 1.0);
        encloses("2*x - 1", &[("x", 0.0, 1.0)], -1.0, 1.0);
        encloses("x^2", &[("x", -1.0, 2.0)], 0.0, 4.0);
        encloses("exp(-x)", &[("x", 0.0, 1.0)], (-1f64).exp(), 1.0);
        // sinc: 1 at 0 inside the range, decreasing in |x| up to π.
        let sinc = crate::expr::tree::sinc;
        encloses("sinc(x)", &[("x", -1.0, 2.0)], sinc(2.0), 1.0);
        encloses("sinc(x)", &[("x", 0.5, 3.0)], sinc(3.0), sinc(0.5));
        let wide = range("sinc(x)", &[("x", -10.0, 10.0)]).unwrap();
        assert!(wide.lo <= -0.2172336 && wide.hi >= 1.0);
        // cos(phi) cos(theta) on |phi|, |theta| <= m: exactly [cos² m, 1].
        let r = range("cos(phi)*cos(theta)", &[("phi", -m, m), ("theta", -m, m)]).unwrap();
        assert!(r.lo <= m.cos().powi(2) && r.lo > m.cos().powi(2) - 1e-12 && r.hi >= 1.0);
    }

    #[test]
    fn ranges_without_an_enclosure_are_errors() {
        assert!(range("1/x", &[("x", -1.0, 1.0)]).unwrap_err().contains("contains 0"));
        assert!(range("log(x)", &[("x", 0.0, 1.0)]).is_err());
        assert!(range("tan(x)", &[("x", 1.0, 2.0)]).unwrap_err().contains("pole"));
        assert!(range("x^0.5", &[("x", -1.0, 1.0)]).is_err());
        assert!(range("y", &[("x", 0.0, 1.0)]).unwrap_err().contains("no range for 'y'"));
    }
}
