//! The check expressions of `pipeline.toml`: a small language over named measured
//! quantities.
//!
//! ```text
//! expr := or ;  or := and ("or" and)* ;  and := not ("and" not)* ;  not := "not" not | cmp
//! cmp  := sum (("<" | "<=" | ">" | ">=" | "==" | "!=") sum)*     chained: a > b > c
//! sum  := prod (("+" | "-") prod)* ;  prod := unary (("*" | "/") unary)*
//! unary := "-" unary | atom
//! atom := number | "string" | ref | name "(" expr ("," expr)* ")" | "(" expr ")"
//! ref  := case "." quantity | "tol"          functions: abs, min, max, sqrt, log10
//! ```
//!
//! A chained comparison `a > b > c` means `a > b and b > c` (the order checks of the
//! paper). Values are numbers, strings (a regime), booleans, or `unknown`: the truth value
//! of a comparison involving a NaN or an `unknown` operand (the check layer gives
//! `unknown` for a run without a verdict). The logic is Kleene's: `false and unknown` is
//! false, `true or unknown` true, `not unknown` and every other combination with
//! `unknown` unknown; arithmetic and functions of `unknown` are `unknown`. So a conjunct
//! that is false decides a conjunction whatever the others are. An expression whose value
//! is not a boolean is an error. Every reference
//! is collected ([`Expr::refs`]) so that the report lists the measured numbers a verdict
//! rests on, and so that a check naming an unknown case is rejected when the pipeline is
//! read.

use std::fmt;

/// A value of an expression.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Str(String),
    Bool(bool),
    /// An undetermined truth value or operand (module documentation).
    Unknown,
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Num(v) => write!(f, "{}", format_number(*v)),
            Value::Str(s) => write!(f, "\"{s}\""),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Unknown => write!(f, "unknown"),
        }
    }
}

/// Four significant digits, scientific outside 1e-3..1e5.
pub fn format_number(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s.is_empty() || s == "-" {
            "0".into()
        } else {
            s.to_string()
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

/// A parsed expression.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Num(f64),
    Str(String),
    /// `case.quantity`, or a bare name (`tol`).
    Ref(String),
    Neg(Box<Expr>),
    Not(Box<Expr>),
    And(Box<Expr>, Box<Expr>),
    Or(Box<Expr>, Box<Expr>),
    Arith(char, Box<Expr>, Box<Expr>),
    Chain(Box<Expr>, Vec<(Cmp, Expr)>),
    Call(String, Vec<Expr>),
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Str(String),
    Name(String),
    Op(&'static str),
}

fn tokenize(s: &str) -> Result<Vec<Tok>, String> {
    let c: Vec<char> = s.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        let ch = c[i];
        if ch.is_whitespace() {
            i += 1;
        } else if ch.is_ascii_digit()
            || (ch == '.' && c.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            let start = i;
            while i < c.len()
                && (c[i].is_ascii_digit()
                    || c[i] == '.'
                    || c[i] == 'e'
                    || c[i] == 'E'
                    || ((c[i] == '-' || c[i] == '+') && (c[i - 1] == 'e' || c[i - 1] == 'E')))
            {
                i += 1;
            }
            let t: String = c[start..i].iter().collect();
            out.push(Tok::Num(
                t.parse().map_err(|_| format!("bad number {t:?}"))?,
            ));
        } else if ch.is_ascii_alphabetic() || ch == '_' {
            let start = i;
            while i < c.len() && (c[i].is_ascii_alphanumeric() || c[i] == '_' || c[i] == '.') {
                i += 1;
            }
            out.push(Tok::Name(c[start..i].iter().collect()));
        } else if ch == '"' {
            let start = i + 1;
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += 1;
            }
            if i == c.len() {
                return Err("unterminated string".into());
            }
            out.push(Tok::Str(c[start..i].iter().collect()));
            i += 1;
        } else {
            let two: String = c[i..(i + 2).min(c.len())].iter().collect();
            let op = ["<=", ">=", "==", "!="]
                .into_iter()
                .find(|o| *o == two)
                .or_else(|| {
                    ["<", ">", "+", "-", "*", "/", "(", ")", ","]
                        .into_iter()
                        .find(|o| o.starts_with(ch))
                })
                .ok_or_else(|| format!("unexpected character {ch:?}"))?;
            i += op.len();
            out.push(Tok::Op(op));
        }
    }
    Ok(out)
}

struct Parser {
    toks: Vec<Tok>,
    pos: usize,
}

impl Parser {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos)
    }
    fn eat_op(&mut self, op: &str) -> bool {
        if matches!(self.peek(), Some(Tok::Op(o)) if *o == op) {
            self.pos += 1;
            true
        } else {
            false
        }
    }
    fn eat_word(&mut self, w: &str) -> bool {
        if matches!(self.peek(), Some(Tok::Name(n)) if n == w) {
            self.pos += 1;
            true
        } else {
            false
        }
    }
    fn or(&mut self) -> Result<Expr, String> {
        let mut e = self.and()?;
        while self.eat_word("or") {
            e = Expr::Or(Box::new(e), Box::new(self.and()?));
        }
        Ok(e)
    }
    fn and(&mut self) -> Result<Expr, String> {
        let mut e = self.not()?;
        while self.eat_word("and") {
            e = Expr::And(Box::new(e), Box::new(self.not()?));
        }
        Ok(e)
    }
    fn not(&mut self) -> Result<Expr, String> {
        if self.eat_word("not") {
            return Ok(Expr::Not(Box::new(self.not()?)));
        }
        self.cmp()
    }
    fn cmp(&mut self) -> Result<Expr, String> {
        let first = self.sum()?;
        let mut rest = Vec::new();
        loop {
            let op = match self.peek() {
                Some(Tok::Op("<")) => Cmp::Lt,
                Some(Tok::Op("<=")) => Cmp::Le,
                Some(Tok::Op(">")) => Cmp::Gt,
                Some(Tok::Op(">=")) => Cmp::Ge,
                Some(Tok::Op("==")) => Cmp::Eq,
                Some(Tok::Op("!=")) => Cmp::Ne,
                _ => break,
            };
            self.pos += 1;
            rest.push((op, self.sum()?));
        }
        Ok(if rest.is_empty() {
            first
        } else {
            Expr::Chain(Box::new(first), rest)
        })
    }
    fn sum(&mut self) -> Result<Expr, String> {
        let mut e = self.prod()?;
        loop {
            let op = if self.eat_op("+") {
                '+'
            } else if self.eat_op("-") {
                '-'
            } else {
                return Ok(e);
            };
            e = Expr::Arith(op, Box::new(e), Box::new(self.prod()?));
        }
    }
    fn prod(&mut self) -> Result<Expr, String> {
        let mut e = self.unary()?;
        loop {
            let op = if self.eat_op("*") {
                '*'
            } else if self.eat_op("/") {
                '/'
            } else {
                return Ok(e);
            };
            e = Expr::Arith(op, Box::new(e), Box::new(self.unary()?));
        }
    }
    fn unary(&mut self) -> Result<Expr, String> {
        if self.eat_op("-") {
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        self.atom()
    }
    fn atom(&mut self) -> Result<Expr, String> {
        match self.peek().cloned() {
            Some(Tok::Num(v)) => {
                self.pos += 1;
                Ok(Expr::Num(v))
            }
            Some(Tok::Str(s)) => {
                self.pos += 1;
                Ok(Expr::Str(s))
            }
            Some(Tok::Name(n)) if ["and", "or", "not"].contains(&n.as_str()) => {
                Err(format!("unexpected keyword {n:?}"))
            }
            Some(Tok::Name(n)) => {
                self.pos += 1;
                if self.eat_op("(") {
                    if !FUNCTIONS.contains(&n.as_str()) {
                        return Err(format!(
                            "unknown function {n:?} (allowed: {})",
                            FUNCTIONS.join(", ")
                        ));
                    }
                    let mut args = vec![self.or()?];
                    while self.eat_op(",") {
                        args.push(self.or()?);
                    }
                    if !self.eat_op(")") {
                        return Err(format!("missing ')' after the arguments of {n}"));
                    }
                    Ok(Expr::Call(n, args))
                } else {
                    let dots = n.matches('.').count();
                    if (dots == 1 && !n.starts_with('.') && !n.ends_with('.')) || n == "tol" {
                        Ok(Expr::Ref(n))
                    } else {
                        Err(format!(
                            "{n:?} is not a reference (write case.quantity, e.g. capsule.frequency)"
                        ))
                    }
                }
            }
            Some(Tok::Op("(")) => {
                self.pos += 1;
                let e = self.or()?;
                if !self.eat_op(")") {
                    return Err("missing ')'".into());
                }
                Ok(e)
            }
            Some(t) => Err(format!("unexpected {t:?}")),
            None => Err("unexpected end of the expression".into()),
        }
    }
}

const FUNCTIONS: [&str; 5] = ["abs", "min", "max", "sqrt", "log10"];

impl Expr {
    /// Parses `text`; the error says what was expected.
    pub fn parse(text: &str) -> Result<Expr, String> {
        let mut p = Parser {
            toks: tokenize(text)?,
            pos: 0,
        };
        let e = p.or()?;
        if p.pos != p.toks.len() {
            return Err(format!(
                "unexpected {:?} after a complete expression",
                p.toks[p.pos]
            ));
        }
        Ok(e)
    }

    /// Every reference, in order of first appearance.
    pub fn refs(&self) -> Vec<String> {
        let mut out = Vec::new();
        self.collect(&mut out);
        out
    }

    fn collect(&self, out: &mut Vec<String>) {
        match self {
            Expr::Ref(r) => {
                if !out.contains(r) {
                    out.push(r.clone())
                }
            }
            Expr::Neg(e) | Expr::Not(e) => e.collect(out),
            Expr::And(a, b) | Expr::Or(a, b) | Expr::Arith(_, a, b) => {
                a.collect(out);
                b.collect(out);
            }
            Expr::Chain(a, rest) => {
                a.collect(out);
                for (_, e) in rest {
                    e.collect(out);
                }
            }
            Expr::Call(_, args) => args.iter().for_each(|a| a.collect(out)),
            Expr::Num(_) | Expr::Str(_) => {}
        }
    }

    /// Evaluates with `lookup` resolving references.
    pub fn eval(&self, lookup: &dyn Fn(&str) -> Result<Value, String>) -> Result<Value, String> {
        // A number, or None for an unknown operand.
        let num = |e: &Expr| -> Result<Option<f64>, String> {
            match e.eval(lookup)? {
                Value::Num(v) => Ok(Some(v)),
                Value::Unknown => Ok(None),
                other => Err(format!("{other} is not a number")),
            }
        };
        // A truth value, None for unknown.
        let truth = |e: &Expr| -> Result<Option<bool>, String> {
            match e.eval(lookup)? {
                Value::Bool(b) => Ok(Some(b)),
                Value::Unknown => Ok(None),
                other => Err(format!("{other} is not true or false")),
            }
        };
        let of = |t: Option<bool>| t.map_or(Value::Unknown, Value::Bool);
        Ok(match self {
            Expr::Num(v) => Value::Num(*v),
            Expr::Str(s) => Value::Str(s.clone()),
            Expr::Ref(r) => lookup(r)?,
            Expr::Neg(e) => num(e)?.map_or(Value::Unknown, |v| Value::Num(-v)),
            Expr::Not(e) => of(truth(e)?.map(|b| !b)),
            Expr::And(a, b) => of(kleene_and(truth(a)?, truth(b)?)),
            Expr::Or(a, b) => {
                of(kleene_and(truth(a)?.map(|x| !x), truth(b)?.map(|x| !x)).map(|x| !x))
            }
            Expr::Arith(op, a, b) => match (num(a)?, num(b)?) {
                (Some(x), Some(y)) => Value::Num(match op {
                    '+' => x + y,
                    '-' => x - y,
                    '*' => x * y,
                    _ => x / y,
                }),
                _ => Value::Unknown,
            },
            Expr::Chain(first, rest) => {
                let mut left = first.eval(lookup)?;
                let mut all = Some(true);
                for (op, e) in rest {
                    let right = e.eval(lookup)?;
                    all = kleene_and(all, compare(*op, &left, &right)?);
                    left = right;
                }
                of(all)
            }
            Expr::Call(f, args) => {
                let v: Option<Vec<f64>> = args
                    .iter()
                    .map(num)
                    .collect::<Result<Vec<_>, _>>()?
                    .into_iter()
                    .collect();
                let Some(v) = v else {
                    return Ok(Value::Unknown);
                };
                let one = || -> Result<f64, String> {
                    match v.as_slice() {
                        [x] => Ok(*x),
                        _ => Err(format!("{f} takes one argument")),
                    }
                };
                Value::Num(match f.as_str() {
                    "abs" => one()?.abs(),
                    "sqrt" => one()?.sqrt(),
                    "log10" => one()?.log10(),
                    // A NaN argument makes the result NaN (f64::min would drop it).
                    "min" if v.iter().any(|x| x.is_nan()) => f64::NAN,
                    "max" if v.iter().any(|x| x.is_nan()) => f64::NAN,
                    "min" => v.iter().copied().fold(f64::INFINITY, f64::min),
                    _ => v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                })
            }
        })
    }
}

/// Kleene's conjunction: false if either is false, true if both are true, else unknown.
fn kleene_and(a: Option<bool>, b: Option<bool>) -> Option<bool> {
    match (a, b) {
        (Some(false), _) | (_, Some(false)) => Some(false),
        (Some(true), Some(true)) => Some(true),
        _ => None,
    }
}

/// A comparison; `None` (unknown) when an operand is NaN or unknown.
fn compare(op: Cmp, a: &Value, b: &Value) -> Result<Option<bool>, String> {
    match (a, b) {
        (Value::Unknown, _) | (_, Value::Unknown) => Ok(None),
        (Value::Num(x), Value::Num(y)) if x.is_nan() || y.is_nan() => Ok(None),
        (Value::Num(x), Value::Num(y)) => Ok(Some(match op {
            Cmp::Lt => x < y,
            Cmp::Le => x <= y,
            Cmp::Gt => x > y,
            Cmp::Ge => x >= y,
            Cmp::Eq => x == y,
            Cmp::Ne => x != y,
        })),
        (Value::Str(x), Value::Str(y)) => match op {
            Cmp::Eq => Ok(Some(x == y)),
            Cmp::Ne => Ok(Some(x != y)),
            _ => Err(format!(
                "strings {a} and {b} can only be compared with == or !="
            )),
        },
        (Value::Bool(x), Value::Bool(y)) if matches!(op, Cmp::Eq | Cmp::Ne) => {
            Ok(Some((x == y) == (op == Cmp::Eq)))
        }
        _ => Err(format!("cannot compare {a} with {b}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(name: &str) -> Result<Value, String> {
        match name {
            "c.f" => Ok(Value::Num(3.0)),
            "vc.f" => Ok(Value::Num(2.0)),
            "v.f" => Ok(Value::Num(1.0)),
            "c.regime" => Ok(Value::Str("tumbling".into())),
            "x.nan" => Ok(Value::Num(f64::NAN)),
            "tol" => Ok(Value::Num(0.5)),
            _ => Err(format!("unknown {name}")),
        }
    }

    fn eval(s: &str) -> Result<Value, String> {
        Expr::parse(s)?.eval(&env)
    }

    #[test]
    fn arithmetic_precedence_and_functions() {
        assert_eq!(eval("1 + 2 * 3 == 7").unwrap(), Value::Bool(true));
        assert_eq!(eval("-(1 - 3) / 2 == 1").unwrap(), Value::Bool(true));
        assert_eq!(eval("abs(c.f - 3.2) <= tol").unwrap(), Value::Bool(true));
        assert_eq!(
            eval("max(v.f, vc.f, c.f) == 3 and min(1e-3, 2) == 0.001").unwrap(),
            Value::Bool(true)
        );
    }

    #[test]
    fn chained_order_and_strings() {
        assert_eq!(eval("c.f > vc.f > v.f").unwrap(), Value::Bool(true));
        assert_eq!(eval("c.f > v.f > vc.f").unwrap(), Value::Bool(false));
        assert_eq!(
            eval("c.regime == \"tumbling\" and not c.regime != \"tumbling\"").unwrap(),
            Value::Bool(true)
        );
        assert!(eval("c.regime < \"x\"").is_err());
    }

    /// Kleene's logic: a NaN makes a comparison unknown, a false conjunct (a true
    /// disjunct) decides, everything else with an unknown stays unknown.
    #[test]
    fn nan_makes_comparisons_unknown_and_a_false_conjunct_decides() {
        let u = Value::Unknown;
        assert_eq!(eval("x.nan < 1 or x.nan >= 1").unwrap(), u);
        assert_eq!(eval("min(x.nan, 1) < 2").unwrap(), u);
        assert_eq!(eval("x.nan < 1 and c.f < 0").unwrap(), Value::Bool(false));
        assert_eq!(eval("c.f < 0 and x.nan < 1").unwrap(), Value::Bool(false));
        assert_eq!(eval("x.nan < 1 and c.f > 0").unwrap(), u);
        assert_eq!(eval("x.nan < 1 or c.f > 0").unwrap(), Value::Bool(true));
        assert_eq!(eval("x.nan < 1 or c.f < 0").unwrap(), u);
        assert_eq!(eval("not x.nan < 1").unwrap(), u);
        assert_eq!(eval("c.f > x.nan > 0").unwrap(), u);
        assert_eq!(
            eval("c.f > v.f > vc.f > x.nan").unwrap(),
            Value::Bool(false)
        );
        assert_eq!(eval("-(x.nan) < 1").unwrap(), u);
    }

    #[test]
    fn refs_and_errors() {
        let e = Expr::parse("abs(c.f / vc.f - 0.5) < tol and c.f > 0").unwrap();
        assert_eq!(e.refs(), vec!["c.f", "vc.f", "tol"]);
        assert!(Expr::parse("c.f >").is_err());
        assert!(Expr::parse("foo(c.f)")
            .unwrap_err()
            .contains("unknown function"));
        assert!(Expr::parse("capsule")
            .unwrap_err()
            .contains("not a reference"));
        assert!(Expr::parse("(c.f").is_err());
        assert!(eval("u.f > 1").unwrap_err().contains("unknown"));
        assert!(eval("c.f + 1").is_ok()); // a number: the check layer rejects non-booleans
    }
}
