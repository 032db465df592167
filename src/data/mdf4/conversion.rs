//! CC blocks: the conversion from a channel's raw value to its physical value.
//!
//! Supported (cc_type): 0 identity, 1 linear, 2 rational, 3 algebraic (a formula in X), 4 table
//! with interpolation, 5 table without interpolation (nearest key, the lower one on a tie), 6 value
//! range to value. The text-valued ones (7 value to text, 8 range to text, 9 text to value,
//! 10 text to text, 11 bit-field text) give [`Unsupported`], and the reader skips the channel with a
//! warning naming it.

use super::blocks::{f64_at, u16_at, u8_at, Block, Mdf};
use crate::data::DataError;

/// A numeric conversion, applied sample by sample without allocating.
#[derive(Clone, Debug)]
pub(super) enum Conversion {
    Identity,
    /// phys = offset + factor · raw
    Linear {
        offset: f64,
        factor: f64,
    },
    /// phys = (p0 x² + p1 x + p2) / (p3 x² + p4 x + p5)
    Rational([f64; 6]),
    Algebraic(Expr),
    /// Keys ascending; clamped to the first/last value outside them.
    TableInterp {
        keys: Vec<f64>,
        values: Vec<f64>,
    },
    TableNearest {
        keys: Vec<f64>,
        values: Vec<f64>,
    },
    /// (lower, upper, value) in file order; `lower ≤ raw ≤ upper` for integer raw values,
    /// `lower ≤ raw < upper` for floats; `default` when none matches.
    Ranges {
        ranges: Vec<(f64, f64, f64)>,
        default: f64,
    },
}

/// Why a conversion cannot give numbers (one phrase for the warning).
pub(super) struct Unsupported(pub String);

impl Conversion {
    pub fn apply(&self, x: f64, integer_raw: bool) -> f64 {
        match self {
            Self::Identity => x,
            Self::Linear { offset, factor } => offset + factor * x,
            Self::Rational(p) => (p[0] * x * x + p[1] * x + p[2]) / (p[3] * x * x + p[4] * x + p[5]),
            Self::Algebraic(e) => e.eval(x),
            Self::TableInterp { keys, values } => {
                let i = keys.partition_point(|k| *k <= x);
                if i == 0 {
                    values[0]
                } else if i == keys.len() {
                    values[keys.len() - 1]
                } else {
                    let (k0, k1) = (keys[i - 1], keys[i]);
                    values[i - 1] + (values[i] - values[i - 1]) * (x - k0) / (k1 - k0)
                }
            }
            Self::TableNearest { keys, values } => {
                let i = keys.partition_point(|k| *k < x).min(keys.len() - 1);
                let lower = i.saturating_sub(1);
                if (x - keys[i]).abs() >= (x - keys[lower]).abs() {
                    values[lower]
                } else {
                    values[i]
                }
            }
            Self::Ranges { ranges, default } => {
                ranges.iter().find(|(lo, hi, _)| *lo <= x && if integer_raw { x <= *hi } else { x < *hi }).map_or(*default, |r| r.2)
            }
        }
    }

    /// Converts every value in place; identity and linear (most channels) without the per-sample
    /// dispatch.
    pub fn apply_all(&self, values: &mut [f64], integer_raw: bool) {
        match *self {
            Self::Identity => {}
            Self::Linear { offset, factor } => values.iter_mut().for_each(|v| *v = offset + factor * *v),
            _ => values.iter_mut().for_each(|v| *v = self.apply(*v, integer_raw)),
        }
    }

    /// |d phys / d raw| where it is one number (linear, and rational reduced to linear).
    pub fn slope(&self) -> Option<f64> {
        match self {
            Self::Identity => Some(1.0),
            Self::Linear { factor, .. } => Some(factor.abs()),
            // (b x + c) / f: linear written as rational.
            Self::Rational([a, b, _, d, e, f]) if *a == 0.0 && *d == 0.0 && *e == 0.0 && *f != 0.0 => Some((b / f).abs()),
            _ => None,
        }
    }
}

/// Reads the CC block at `at` (linked from `from`): the conversion, or why it is unsupported, and
/// the conversion's unit.
pub(super) fn read(mdf: &Mdf, from: &Block, at: u64, what: &str) -> Result<(Result<Conversion, Unsupported>, String), DataError> {
    if at == 0 {
        return Ok((Ok(Conversion::Identity), String::new()));
    }
    let b = mdf.follow(from, what, at, &[b"CC"])?;
    let unit = mdf.plain_text(&b, "the conversion unit", b.link(1))?;
    let d = b.data;
    if d.len() < 24 {
        return Err(mdf.block_error("##CC", b.at, format!("its data section has {} bytes, fewer than the 24 the format needs", d.len())));
    }
    let cc_type = u8_at(d, 0);
    let val_count = u16_at(d, 6) as usize;
    if 24 + 8 * val_count > d.len() {
        return Err(mdf.block_error("##CC", b.at, format!("{val_count} parameters do not fit in the block")));
    }
    let val: Vec<f64> = (0..val_count).map(|i| f64_at(d, 24 + 8 * i)).collect();
    let bad = |m: &str| Err(mdf.block_error("##CC", b.at, m));
    let conv = match cc_type {
        0 => Ok(Conversion::Identity),
        1 if val.len() >= 2 => Ok(Conversion::Linear { offset: val[0], factor: val[1] }),
        2 if val.len() >= 6 => Ok(Conversion::Rational([val[0], val[1], val[2], val[3], val[4], val[5]])),
        1 | 2 => {
            return bad(&format!(
                "a conversion of type {cc_type} needs {} parameters, it has {}",
                if cc_type == 1 { 2 } else { 6 },
                val.len()
            ))
        }
        3 => {
            let formula = mdf.plain_text(&b, "the formula", b.link(4))?;
            match Expr::parse(&formula) {
                Ok(e) => Ok(Conversion::Algebraic(e)),
                Err(why) => {
                    let shown: String = formula.chars().take(60).collect();
                    let more = if shown.len() < formula.len() { "..." } else { "" };
                    Err(Unsupported(format!("its formula \"{shown}{more}\" cannot be read ({why})")))
                }
            }
        }
        4 | 5 => {
            let n = val.len() / 2;
            if n == 0 {
                return bad("a table conversion with no entries");
            }
            let keys: Vec<f64> = (0..n).map(|i| val[2 * i]).collect();
            let values = (0..n).map(|i| val[2 * i + 1]).collect();
            if keys.windows(2).any(|w| w[0].partial_cmp(&w[1]).is_none_or(|o| o.is_gt())) {
                return bad("the keys of a table conversion must be ascending");
            }
            Ok(if cc_type == 4 { Conversion::TableInterp { keys, values } } else { Conversion::TableNearest { keys, values } })
        }
        6 => {
            if val.is_empty() || val.len() % 3 != 1 {
                return bad(&format!("a range table needs 3 parameters per range plus a default, it has {}", val.len()));
            }
            let ranges = val[..val.len() - 1].chunks_exact(3).map(|c| (c[0], c[1], c[2])).collect();
            Ok(Conversion::Ranges { ranges, default: val[val.len() - 1] })
        }
        7 | 8 => Err(Unsupported("its conversion gives text (value to text table)".to_string())),
        9..=11 => Err(Unsupported(format!("its conversion (type {cc_type}) works on text"))),
        t => Err(Unsupported(format!("its conversion type {t} is not one MDF 4.2 defines"))),
    };
    Ok((conv, unit))
}

/// Longest formula read, characters (MDF formulas are one short line).
pub(super) const MAX_FORMULA_LEN: usize = 4096;
/// Deepest nesting of parentheses, signs and powers in a formula.
const MAX_DEPTH: usize = 64;

/// One instruction of a formula in postfix order.
#[derive(Clone, Copy, Debug)]
enum Op {
    X,
    Num(f64),
    Neg,
    Bin(char),
    Call(fn(f64) -> f64),
}

/// A parsed algebraic formula in `X` (also `X1`): numbers, `+ - * /`, `^` or `**` for powers,
/// parentheses and the usual functions (sqrt, exp, ln/log, log10, abs, trigonometric).
///
/// Kept as a flat postfix program, not a tree: evaluating and dropping it recurse into nothing, so
/// a formula of a million terms cannot overflow the stack; the parser's own recursion is bounded
/// by [`MAX_DEPTH`] (every parenthesis, sign and power counts) and the text by
/// [`MAX_FORMULA_LEN`].
#[derive(Clone, Debug)]
pub(super) struct Expr {
    ops: Vec<Op>,
    /// Largest evaluation stack the program needs.
    stack: usize,
}

impl Expr {
    pub fn eval(&self, x: f64) -> f64 {
        // Small formulas (all real ones) evaluate on a fixed array; longer ones on a vector.
        let mut small = [0.0f64; 32];
        let mut big = Vec::new();
        let st: &mut [f64] = if self.stack <= small.len() {
            &mut small
        } else {
            big.resize(self.stack, 0.0);
            &mut big
        };
        let mut n = 0usize;
        for op in &self.ops {
            match *op {
                Op::X => {
                    st[n] = x;
                    n += 1;
                }
                Op::Num(v) => {
                    st[n] = v;
                    n += 1;
                }
                Op::Neg => st[n - 1] = -st[n - 1],
                Op::Call(f) => st[n - 1] = f(st[n - 1]),
                Op::Bin(op) => {
                    let (a, b) = (st[n - 2], st[n - 1]);
                    n -= 1;
                    st[n - 1] = match op {
                        '+' => a + b,
                        '-' => a - b,
                        '*' => a * b,
                        '/' => a / b,
                        _ => a.powf(b),
                    };
                }
            }
        }
        if n == 1 {
            st[0]
        } else {
            f64::NAN
        }
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        if text.len() > MAX_FORMULA_LEN {
            return Err(format!("it is {} characters long, more than the {MAX_FORMULA_LEN} SteerTune reads", text.len()));
        }
        let mut p = Parser { s: text.as_bytes(), i: 0, depth: 0, ops: Vec::new() };
        p.sum()?;
        p.space();
        if p.i < p.s.len() {
            return Err(format!("unexpected '{}' at character {}", p.s[p.i] as char, p.i + 1));
        }
        // The stack depth the program reaches.
        let (mut n, mut most) = (0usize, 0usize);
        for op in &p.ops {
            match op {
                Op::X | Op::Num(_) => n += 1,
                Op::Bin(_) => n -= 1,
                Op::Neg | Op::Call(_) => {}
            }
            most = most.max(n);
        }
        Ok(Expr { ops: p.ops, stack: most })
    }
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    depth: usize,
    ops: Vec<Op>,
}

impl Parser<'_> {
    fn space(&mut self) {
        while self.s.get(self.i).is_some_and(u8::is_ascii_whitespace) {
            self.i += 1;
        }
    }

    fn eat(&mut self, tok: &str) -> bool {
        self.space();
        if self.s[self.i..].starts_with(tok.as_bytes()) {
            self.i += tok.len();
            true
        } else {
            false
        }
    }

    /// Enter one level of nesting; every recursive rule calls this, so the recursion is bounded.
    fn enter(&mut self) -> Result<(), String> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(format!("it is nested more than {MAX_DEPTH} levels deep"));
        }
        Ok(())
    }

    fn sum(&mut self) -> Result<(), String> {
        self.enter()?;
        self.product()?;
        loop {
            let op = if self.eat("+") {
                '+'
            } else if self.eat("-") {
                '-'
            } else {
                self.depth -= 1;
                return Ok(());
            };
            self.product()?;
            self.ops.push(Op::Bin(op));
        }
    }

    fn product(&mut self) -> Result<(), String> {
        self.unary()?;
        loop {
            let op = if self.eat("**") {
                // `**` binds tighter than `*`; handled in `power`, so put it back.
                self.i -= 2;
                return Ok(());
            } else if self.eat("*") {
                '*'
            } else if self.eat("/") {
                '/'
            } else {
                return Ok(());
            };
            self.unary()?;
            self.ops.push(Op::Bin(op));
        }
    }

    fn unary(&mut self) -> Result<(), String> {
        // Signs in a row are counted, not recursed into.
        let mut negate = false;
        let mut signs = 0usize;
        loop {
            if self.eat("-") {
                negate = !negate;
            } else if self.eat("+") {
            } else {
                break;
            }
            signs += 1;
            if signs > MAX_DEPTH {
                return Err(format!("it has more than {MAX_DEPTH} signs in a row"));
            }
        }
        self.power()?;
        if negate {
            self.ops.push(Op::Neg);
        }
        Ok(())
    }

    fn power(&mut self) -> Result<(), String> {
        self.atom()?;
        if self.eat("^") || self.eat("**") {
            // Right-associative, and the exponent may carry a sign.
            self.enter()?;
            self.unary()?;
            self.depth -= 1;
            self.ops.push(Op::Bin('^'));
        }
        Ok(())
    }

    fn atom(&mut self) -> Result<(), String> {
        self.space();
        let start = self.i;
        match self.s.get(self.i) {
            None => return Err("it ends early".to_string()),
            Some(b'(') => {
                self.i += 1;
                self.sum()?;
                if !self.eat(")") {
                    return Err(format!("missing ')' for the '(' at character {}", start + 1));
                }
            }
            Some(c) if c.is_ascii_digit() || *c == b'.' => {
                while self.s.get(self.i).is_some_and(|c| c.is_ascii_digit() || *c == b'.') {
                    self.i += 1;
                }
                if self.s.get(self.i).is_some_and(|c| *c == b'e' || *c == b'E') {
                    self.i += 1;
                    if self.s.get(self.i).is_some_and(|c| *c == b'+' || *c == b'-') {
                        self.i += 1;
                    }
                    while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
                        self.i += 1;
                    }
                }
                let t = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
                self.ops.push(Op::Num(t.parse().map_err(|_| format!("'{t}' is not a number"))?));
            }
            Some(c) if c.is_ascii_alphabetic() || *c == b'_' => {
                while self.s.get(self.i).is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_') {
                    self.i += 1;
                }
                let name = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("").to_ascii_lowercase();
                match name.as_str() {
                    "x" | "x1" => self.ops.push(Op::X),
                    "pi" => self.ops.push(Op::Num(std::f64::consts::PI)),
                    _ => {
                        let f: fn(f64) -> f64 = match name.as_str() {
                            "sqrt" => f64::sqrt,
                            "exp" => f64::exp,
                            "ln" | "log" => f64::ln,
                            "log10" => f64::log10,
                            "abs" => f64::abs,
                            "sin" => f64::sin,
                            "cos" => f64::cos,
                            "tan" => f64::tan,
                            "asin" | "arcsin" => f64::asin,
                            "acos" | "arccos" => f64::acos,
                            "atan" | "arctan" => f64::atan,
                            "sinh" => f64::sinh,
                            "cosh" => f64::cosh,
                            "tanh" => f64::tanh,
                            _ => return Err(format!("unknown name '{name}'")),
                        };
                        if !self.eat("(") {
                            return Err(format!("'{name}' must be followed by '('"));
                        }
                        self.sum()?;
                        if !self.eat(")") {
                            return Err(format!("missing ')' after the argument of '{name}'"));
                        }
                        self.ops.push(Op::Call(f));
                    }
                }
            }
            Some(c) => return Err(format!("unexpected '{}' at character {}", *c as char, start + 1)),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formulas_evaluate_like_arithmetic() {
        let f = |s: &str, x: f64| Expr::parse(s).unwrap().eval(x);
        assert_eq!(f("X * 0.5 + sqrt(X) - 2", 4.0), 2.0);
        assert_eq!(f("-X^2", 3.0), -9.0);
        assert_eq!(f("2 ** 3 ** 2", 0.0), 512.0);
        assert_eq!(f("(X1 + 1) / 4e-1", 1.0), 5.0);
        assert_eq!(f("2*-X", 1.5), -3.0);
        assert!((f("sin(pi/2) + ln(exp(2))", 0.0) - 3.0).abs() < 1e-15);
        for bad in ["X +", "foo(X)", "(X", "X $ 2", "sqrt X", ""] {
            assert!(Expr::parse(bad).is_err(), "{bad}");
        }
        assert!(Expr::parse(&"(".repeat(1000)).is_err());
    }

    #[test]
    fn hostile_formulas_are_refused_or_evaluated_without_deep_recursion() {
        // Signs, powers and parentheses in a row: refused with a sentence, on a small stack.
        let deep =
            [format!("{}X", "-".repeat(30_000)), format!("X{}", "^X".repeat(30_000)), format!("{}X{}", "(".repeat(3000), ")".repeat(3000))];
        let long_sum = format!("X{}", "+X".repeat(1_000_000));
        std::thread::Builder::new()
            .stack_size(256 * 1024)
            .spawn(move || {
                for f in &deep {
                    assert!(Expr::parse(f).is_err(), "{} characters", f.len());
                }
                assert!(Expr::parse(&long_sum).unwrap_err().contains("4096"));
                // A long but legal sum evaluates iteratively.
                let sum = format!("X{}", "+X".repeat(2000));
                assert_eq!(Expr::parse(&sum).unwrap().eval(1.0), 2001.0);
                // Sixty signs are still fine: an even count is +X.
                assert_eq!(Expr::parse(&format!("{}X", "-".repeat(60))).unwrap().eval(2.0), 2.0);
                assert_eq!(Expr::parse("2^-X^2").unwrap().eval(1.0), 0.5);
            })
            .unwrap()
            .join()
            .unwrap();
    }

    #[test]
    fn tables_follow_the_format() {
        let keys = vec![0.0, 4.0, 8.0];
        let values = vec![0.0, 10.0, 12.0];
        let interp = Conversion::TableInterp { keys: keys.clone(), values: values.clone() };
        assert_eq!([-1.0, 2.0, 6.0, 9.0].map(|x| interp.apply(x, false)), [0.0, 5.0, 11.0, 12.0]);
        let nearest = Conversion::TableNearest { keys, values };
        assert_eq!([-1.0, 2.0, 2.1, 4.0, 6.0, 7.0, 99.0].map(|x| nearest.apply(x, false)), [0.0, 0.0, 10.0, 10.0, 10.0, 12.0, 12.0]);
        // Integer raw values include the upper bound, float ones exclude it.
        let ranges = Conversion::Ranges { ranges: vec![(0.0, 2.0, 1.5), (3.0, 4.0, 3.5)], default: -1.0 };
        assert_eq!([0.0, 1.0, 2.0, 2.5, 3.0, 4.0, 5.0].map(|x| ranges.apply(x, true)), [1.5, 1.5, 1.5, -1.0, 3.5, 3.5, -1.0]);
        assert_eq!([0.0, 1.9, 2.0, 4.0].map(|x| ranges.apply(x, false)), [1.5, 1.5, -1.0, -1.0]);
        assert_eq!(Conversion::Rational([0.0, 0.5, 1.0, 0.0, 0.0, 2.0]).apply(-100.0, true), -24.5);
        assert_eq!(Conversion::Linear { offset: -0.05, factor: 0.01 }.slope(), Some(0.01));
    }
}
