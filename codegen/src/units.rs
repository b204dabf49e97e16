//! Unit annotations `[m/s^2]`: parsed into SI base-dimension exponents and kept.
//!
//! Grammar: `unit := factor (('*' | '/') factor)*`, `factor := atom ('^' '-'? int)?`,
//! `atom := symbol | 1 | '(' unit ')'`. Inside unit brackets `^` is a power.

use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};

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
