//! Unit annotations `[m/s^2]`: parsed into SI base-dimension exponents and kept.
//!
//! Grammar: `unit := factor (('*' | '/') factor)*`, `factor := atom ('^' '-'? int)?`,
//! `atom := symbol | 1 | '(' unit ')'`. Inside unit brackets `^` is a power.

use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};
use syn::Expr;

use crate::ast::Decl;
use crate::builtins::{Call, UnitRule};
use crate::diag::{At, Diagnostic, FileId};
use crate::ir::{Graph, Id};
use crate::lower::Lowerer;
use crate::scope::{Frame, Value};

/// Exponents of the SI base dimensions kg, m, s, A, K (radians are dimensionless).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Dim(pub [i32; 5]);

impl Dim {
    const KG: Dim = Dim([1, 0, 0, 0, 0]);
    const M: Dim = Dim([0, 1, 0, 0, 0]);
    const S: Dim = Dim([0, 0, 1, 0, 0]);
    const A: Dim = Dim([0, 0, 0, 1, 0]);
    const K: Dim = Dim([0, 0, 0, 0, 1]);

    fn mul(self, o: Dim) -> Dim {
        let mut r = self.0;
        for (a, b) in r.iter_mut().zip(o.0) {
            *a += b;
        }
        Dim(r)
    }

    fn pow(self, k: i32) -> Dim {
        Dim(self.0.map(|e| e * k))
    }

    /// Whether the unit is dimensionless (`[1]`, `[rad]`).
    pub fn is_dimensionless(self) -> bool {
        self.0 == [0; 5]
    }
}

/// The unit symbols the spec language knows, with their dimensions.
pub const SYMBOLS: &[(&str, Dim)] = &[
    ("m", Dim::M),
    ("kg", Dim::KG),
    ("s", Dim::S),
    ("A", Dim::A),
    ("K", Dim::K),
    ("rad", Dim([0; 5])),
    ("N", Dim([1, 1, -2, 0, 0])),
    ("Pa", Dim([1, -1, -2, 0, 0])),
    ("J", Dim([1, 2, -2, 0, 0])),
    ("W", Dim([1, 2, -3, 0, 0])),
    ("Hz", Dim([0, 0, -1, 0, 0])),
];

/// A parsed unit annotation.
#[derive(Clone, Debug)]
pub struct Unit {
    /// As written, without spaces, e.g. `m/s^2`.
    pub text: String,
    /// Its dimension.
    pub dim: Dim,
    /// The bracket span.
    pub span: Span,
}

/// A unit syntax error: where and what.
#[derive(Debug)]
pub struct UnitError {
    /// Offending token.
    pub span: Span,
    /// Message.
    pub message: String,
}

/// Parses the contents of a `[...]` group.
pub fn parse_unit(tokens: TokenStream, span: Span) -> Result<Unit, UnitError> {
    let toks: Vec<TokenTree> = tokens.into_iter().collect();
    if toks.is_empty() {
        return Err(UnitError {
            span,
            message: "empty unit: write `[1]` for a dimensionless quantity".into(),
        });
    }
    let mut p = P {
        toks: &toks,
        pos: 0,
        end: span,
    };
    let dim = p.unit()?;
    if let Some(t) = toks.get(p.pos) {
        return Err(UnitError {
            span: t.span(),
            message: format!("unexpected `{t}` in unit"),
        });
    }
    let text: String = toks.iter().map(|t| t.to_string()).collect();
    Ok(Unit { text, dim, span })
}

struct P<'a> {
    toks: &'a [TokenTree],
    pos: usize,
    end: Span,
}

impl P<'_> {
    fn peek_punct(&self, c: char) -> bool {
        matches!(self.toks.get(self.pos), Some(TokenTree::Punct(p)) if p.as_char() == c)
    }

    fn err<T>(&self, message: String) -> Result<T, UnitError> {
        let span = self.toks.get(self.pos).map_or(self.end, |t| t.span());
        Err(UnitError { span, message })
    }

    fn unit(&mut self) -> Result<Dim, UnitError> {
        let mut d = self.factor()?;
        loop {
            if self.peek_punct('*') {
                self.pos += 1;
                d = d.mul(self.factor()?);
            } else if self.peek_punct('/') {
                self.pos += 1;
                d = d.mul(self.factor()?.pow(-1));
            } else {
                return Ok(d);
            }
        }
    }

    fn factor(&mut self) -> Result<Dim, UnitError> {
        let base = self.atom()?;
        if self.peek_punct('^') {
            self.pos += 1;
            let neg = self.peek_punct('-');
            if neg {
                self.pos += 1;
            }
            let Some(TokenTree::Literal(l)) = self.toks.get(self.pos) else {
                return self.err("expected an integer exponent after `^`".into());
            };
            let Ok(k) = l.to_string().parse::<i32>() else {
                return self.err(format!("`{l}` is not an integer exponent"));
            };
            self.pos += 1;
            return Ok(base.pow(if neg { -k } else { k }));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Dim, UnitError> {
        match self.toks.get(self.pos) {
            Some(TokenTree::Ident(i)) => {
                let s = i.to_string();
                let Some((_, d)) = SYMBOLS.iter().find(|(n, _)| *n == s) else {
                    let known: Vec<&str> = SYMBOLS.iter().map(|(n, _)| *n).collect();
                    return self.err(format!(
                        "unknown unit `{s}` (known: {}, and `1`)",
                        known.join(" ")
                    ));
                };
                self.pos += 1;
                Ok(*d)
            }
            Some(TokenTree::Literal(l)) if l.to_string() == "1" => {
                self.pos += 1;
                Ok(Dim::default())
            }
            Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Parenthesis => {
                let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                let mut p = P {
                    toks: &inner,
                    pos: 0,
                    end: g.span_close(),
                };
                let d = p.unit()?;
                if let Some(t) = inner.get(p.pos) {
                    return Err(UnitError {
                        span: t.span(),
                        message: format!("unexpected `{t}` in unit"),
                    });
                }
                self.pos += 1;
                Ok(d)
            }
            Some(t) => self.err(format!("unexpected `{t}` in unit")),
            None => self.err("unit ends too early".into()),
        }
    }
}

impl Dim {
    /// The dimensionless unit.
    pub const ONE: Dim = Dim([0; 5]);
    /// Seconds, the unit of time `t`.
    pub const SECOND: Dim = Dim::S;

    /// `self · o`.
    pub fn times(self, o: Dim) -> Dim {
        self.mul(o)
    }

    /// `self^k`.
    pub fn powi(self, k: i32) -> Dim {
        self.pow(k)
    }

    /// `self^(num/den)` when every exponent stays an integer.
    pub fn root(self, num: i32, den: i32) -> Option<Dim> {
        let mut r = [0; 5];
        for (o, e) in r.iter_mut().zip(self.0) {
            let p = e.checked_mul(num)?;
            if p % den != 0 {
                return None;
            }
            *o = p / den;
        }
        Some(Dim(r))
    }

    fn weight(self) -> i32 {
        self.0.iter().map(|e| e.abs()).sum()
    }
}

impl std::fmt::Display for Dim {
    /// SI symbols, with newtons factored out where that shortens the unit
    /// (`kg·m^2/s^2` shows as `N·m`), so that messages read like the annotations.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_dimensionless() {
            return f.write_str("1");
        }
        let newton = Dim([1, 1, -2, 0, 0]);
        let k = self.0[0];
        let (n_pow, rest) = if k != 0 && self.mul(newton.pow(-k)).weight() + k.abs() < self.weight()
        {
            (k, self.mul(newton.pow(-k)))
        } else {
            (0, *self)
        };
        let mut num = Vec::new();
        let mut den = Vec::new();
        let mut put = |sym: &str, e: i32| {
            let (list, e) = if e > 0 { (&mut num, e) } else { (&mut den, -e) };
            if e == 1 {
                list.push(sym.to_string());
            } else {
                list.push(format!("{sym}^{e}"));
            }
        };
        if n_pow != 0 {
            put("N", n_pow);
        }
        for (sym, e) in ["kg", "m", "s", "A", "K"].iter().zip(rest.0) {
            if e != 0 {
                put(sym, e);
            }
        }
        let num = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("·")
        };
        match den.len() {
            0 => f.write_str(&num),
            1 => write!(f, "{num}/{}", den[0]),
            _ => write!(f, "{num}/({})", den.join("·")),
        }
    }
}

/// The unit of a value during checking.
///
/// A bare literal adapts to its context: next to a quantity in `+ - min max` and
/// comparisons it takes that quantity's unit, and as a factor it is a pure number. A value
/// whose unit is not known (an unannotated declaration, a placeholder fn argument) is
/// never an error and makes the units of products unknown too.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ty {
    /// A bare number (or a value computed from bare numbers only).
    Lit,
    /// Not known.
    Unknown,
    /// Known.
    Dim(Dim),
}

impl Ty {
    /// `a · b^sign` (sign is 1 for a product, -1 for a quotient).
    pub fn product(a: Ty, b: Ty, sign: i32) -> Ty {
        match (a, b) {
            (Ty::Unknown, _) | (_, Ty::Unknown) => Ty::Unknown,
            (Ty::Lit, Ty::Lit) => Ty::Lit,
            (Ty::Dim(x), Ty::Lit) => Ty::Dim(x),
            (Ty::Lit, Ty::Dim(y)) => Ty::Dim(y.pow(sign)),
            (Ty::Dim(x), Ty::Dim(y)) => Ty::Dim(x.mul(y.pow(sign))),
        }
    }

    /// The common unit of two values that must agree, or `Err` with both dimensions.
    pub fn unify(a: Ty, b: Ty) -> Result<Ty, (Dim, Dim)> {
        match (a, b) {
            (Ty::Dim(x), Ty::Dim(y)) if x != y => Err((x, y)),
            (Ty::Dim(x), _) | (_, Ty::Dim(x)) => Ok(Ty::Dim(x)),
            (Ty::Unknown, _) | (_, Ty::Unknown) => Ok(Ty::Unknown),
            (Ty::Lit, Ty::Lit) => Ok(Ty::Lit),
        }
    }

    /// The dimension, when known and not dimensionless.
    pub fn dimensional(self) -> Option<Dim> {
        match self {
            Ty::Dim(d) if !d.is_dimensionless() => Some(d),
            _ => None,
        }
    }

    /// The unit of a function result that is a pure number (sin, exp, atan2...).
    pub fn pure(self) -> Ty {
        match self {
            Ty::Lit => Ty::Lit,
            _ => Ty::Dim(Dim::ONE),
        }
    }
}

// ---------------------------------------------------------------------------------------
// The unit rules of expressions: which operands must agree, which arguments must be
// dimensionless, what a builtin's result is (its row's [`UnitRule`]), and the messages
// that show both operands with their units.

/// What kind of agreement a unit mismatch broke, for the message.
#[derive(Clone, Copy)]
pub(crate) enum Agree<'s> {
    Add,
    Sub,
    Compare,
    Call(&'s str),
    Branches,
}

impl<'a> Lowerer<'a> {
    /// The common unit of values that must agree (operands of `+`, `-`, comparisons,
    /// `min`, `max`, branches); on a mismatch, an error showing each operand and unit.
    pub(crate) fn agree(&mut self, frame: &Frame, what: Agree, at: Span, ops: &[(Ty, At)]) -> Ty {
        let mut acc = Ty::Lit;
        let mut first: Option<(Dim, At)> = None;
        for &(u, span) in ops {
            match Ty::unify(acc, u) {
                Ok(t) => {
                    acc = t;
                    if let (None, Ty::Dim(d)) = (first, u) {
                        first = Some((d, span));
                    }
                }
                Err((had, got)) => {
                    let (_, fspan) = first.unwrap_or((had, At::Span(at)));
                    let message = match what {
                        Agree::Add => format!("adding {got} to {had}"),
                        Agree::Sub => format!("subtracting {got} from {had}"),
                        Agree::Compare => format!("comparing {had} with {got}"),
                        Agree::Call(name) => {
                            format!(
                                "the arguments of `{name}` have different units: {had} and {got}"
                            )
                        }
                        Agree::Branches => {
                            format!(
                                "the branches of this `if` have different units: {had} and {got}"
                            )
                        }
                    };
                    let loc = self.loc(frame.file, span);
                    let floc = self.loc(frame.file, fspan);
                    let mut d = Diagnostic::new(loc, message, format!("this is {got}"))
                        .with_label(floc, format!("this is {had}"));
                    d.help = Some(self.unit_help(frame, "units must agree here"));
                    self.errors.push(d);
                    return Ty::Unknown;
                }
            }
        }
        acc
    }

    /// Help for a unit error: inside an inlined fn it names the call whose arguments
    /// gave the units.
    pub(crate) fn unit_help(&self, frame: &Frame, base: &str) -> String {
        match &frame.call {
            Some((name, loc)) => {
                let f = self.map.file(loc.file);
                let (line, col) = f.line_col(loc.start);
                format!(
                    "{base}; the units come from the call of `{name}` at {}:{line}:{col}",
                    f.display
                )
            }
            None => format!(
                "{base}; a bare number takes the unit of its context, or write one: `2.0[m]`"
            ),
        }
    }

    /// Checks that an argument of a builtin is dimensionless.
    pub(crate) fn pure_arg(&mut self, frame: &Frame, name: &str, u: Ty, span: At) {
        if let Some(d) = u.dimensional() {
            let loc = self.loc(frame.file, span);
            let mut dg = Diagnostic::new(
                loc,
                format!("the argument of `{name}` must be dimensionless, but it is {d}"),
                format!("this is {d}"),
            );
            dg.help = Some(self.unit_help(
                frame,
                "divide by a reference quantity to make it a pure number",
            ));
            self.errors.push(dg);
        }
    }

    /// The unit a declaration's expression must have: its annotation. Returns the unit
    /// the declared name carries (the annotation when there is one).
    pub(crate) fn declared(&mut self, file: FileId, d: &Decl, got: Ty, span: At) -> Ty {
        let Some(unit) = &d.unit else { return got };
        if let Ty::Dim(g) = got {
            if g != unit.dim {
                let loc = self.loc(file, span);
                let uloc = self.loc(file, unit.span);
                let name = &d.names[0];
                self.errors.push(
                    Diagnostic::new(
                        loc,
                        format!(
                            "`{name}` is declared [{}], but its expression is {g}",
                            unit.text
                        ),
                        format!("this is {g}"),
                    )
                    .with_label(uloc, format!("declared {}", unit.dim)),
                );
            }
        }
        Ty::Dim(unit.dim)
    }

    /// The unit of a builtin's result; reports arguments whose units do not fit.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn builtin_unit(
        &mut self,
        g: &Graph,
        name: &str,
        call: Call,
        units: &[(Ty, At)],
        ids: &[Option<Id>],
        args: &[(&'a Expr, Value)],
        at: Span,
        frame: &Frame,
    ) -> Ty {
        let (u0, s0) = units[0];
        let rule = match call {
            Call::Un(op) => op.row().unit,
            Call::Bin(op) => op.row().unit,
            Call::Clamp => UnitRule::Agree,
            Call::Powi => return self.powi_unit(g, u0, args),
        };
        match rule {
            UnitRule::Pure => {
                self.pure_arg(frame, name, u0, s0);
                u0.pure()
            }
            UnitRule::Same | UnitRule::Operator => u0,
            UnitRule::PureResult => u0.pure(),
            UnitRule::Root(n) => match u0 {
                Ty::Dim(d) => match d.root(1, n) {
                    Some(r) => Ty::Dim(r),
                    None => {
                        let loc = self.loc(frame.file, s0);
                        let mut dg = Diagnostic::new(
                            loc,
                            format!("`{name}` of {d}: the result would have a fractional unit"),
                            format!("this is {d}"),
                        );
                        dg.help = Some(self.unit_help(
                            frame,
                            &format!("every exponent under this root must be a multiple of {n}"),
                        ));
                        self.errors.push(dg);
                        Ty::Unknown
                    }
                },
                other => other,
            },
            UnitRule::AgreePure => {
                self.agree(frame, Agree::Call(name), at, units);
                Ty::Dim(Dim::ONE)
            }
            UnitRule::Agree => self.agree(frame, Agree::Call(name), at, units),
            UnitRule::Pow => {
                let (u1, s1) = units[1];
                if let Some(d) = u1.dimensional() {
                    let loc = self.loc(frame.file, s1);
                    let mut dg = Diagnostic::new(
                        loc,
                        format!("the exponent of `{name}` must be dimensionless, but it is {d}"),
                        format!("this is {d}"),
                    );
                    dg.help = Some(self.unit_help(frame, "an exponent is a pure number"));
                    self.errors.push(dg);
                    return Ty::Unknown;
                }
                let Some(d) = u0.dimensional() else {
                    return u0;
                };
                // A quantity to a constant rational power p/q with small q (x^1.5).
                let e = ids[1].and_then(|id| g.const_value(id));
                let r = e.and_then(|e| {
                    (1..=4).find_map(|q| {
                        let p = e * q as f64;
                        (p.fract() == 0.0 && p.abs() <= 1024.0)
                            .then(|| d.root(p as i32, q))
                            .flatten()
                    })
                });
                match r {
                    Some(r) => Ty::Dim(r),
                    None => {
                        let loc = self.loc(frame.file, s0);
                        let mut dg = Diagnostic::new(
                            loc,
                            format!(
                                "`pow` of {d} needs a constant exponent that keeps its unit whole"
                            ),
                            format!("this is {d}"),
                        );
                        dg.help = Some(
                            self.unit_help(frame, "raise a pure number instead: pow(x / x_ref, y)"),
                        );
                        self.errors.push(dg);
                        Ty::Unknown
                    }
                }
            }
        }
    }

    /// The unit of `x.powi(n)`: the unit of `x` to the `n`.
    pub(crate) fn powi_unit(&self, g: &Graph, u0: Ty, args: &[(&'a Expr, Value)]) -> Ty {
        let n = match &args[1].1 {
            Value::Num(id, _) => g.const_value(*id),
            _ => None,
        };
        match (u0, n) {
            (Ty::Dim(d), Some(n)) if n.fract() == 0.0 && n.abs() <= 1024.0 => {
                Ty::Dim(d.powi(n as i32))
            }
            (Ty::Dim(_), _) => Ty::Unknown,
            (other, _) => other,
        }
    }

    /// `der x` must have the unit of `x` per second.
    pub(crate) fn der_unit(&mut self, file: FileId, d: &Decl, state: &Unit, got: Ty, span: At) {
        let want = state.dim.times(Dim::SECOND.powi(-1));
        if let Ty::Dim(g) = got {
            if g != want {
                let name = &d.names[0];
                let loc = self.loc(file, span);
                let uloc = self.loc(file, state.span);
                self.errors.push(
                    Diagnostic::new(
                        loc,
                        format!("`der {name}` must be {want} (the unit of `{name}` per second), but it is {g}"),
                        format!("this is {g}"),
                    )
                    .with_label(uloc, format!("`{name}` is {}", state.dim)),
                );
            }
        }
    }
}

/// The SI base-unit exponents (kg, m, s, A, K) of a unit written as in a spec (`m/s^2`,
/// `N*m`); `None` when it does not parse.
pub fn base_exponents(text: &str) -> Option<[i32; 5]> {
    let tokens: TokenStream = text.parse().ok()?;
    parse_unit(tokens, Span::call_site()).ok().map(|u| u.dim.0)
}
