//! The spec language's syntax tree and its `syn` parsers.
//!
//! A file is lexed once into a `proc_macro2::TokenStream`, then cut into items at
//! top-level `;` and at the brace body of `fn`/`model`, and each item is parsed on its
//! own: an error in one item does not hide errors in the next. Expressions are
//! `syn::Expr` (Rust precedence); the trailing `[unit]` of a declaration is split off
//! before the expression is parsed, since `syn` would read it as indexing.

use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};
use syn::parse::{Parse, ParseStream, Parser};
use syn::punctuated::Punctuated;
use syn::{Attribute, Expr, Ident, LitStr, Token};

use crate::units::{parse_unit, Unit};

mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(param);
    syn::custom_keyword!(input);
    syn::custom_keyword!(state);
    syn::custom_keyword!(der);
    syn::custom_keyword!(output);
    syn::custom_keyword!(params);
    syn::custom_keyword!(table);
}

/// A top-level item.
#[derive(Debug)]
pub enum Item {
    /// `use "path";`
    Use(LitStr),
    /// `fn name(args) [-> rets] { body }`
    Fn(Box<FnItem>),
    /// `model name { decls }`
    Model(Box<ModelItem>),
    /// `const name = expr [unit];` at file level (exported to importers).
    Const(Box<Decl>),
    /// `params name { param K = number [unit] in (lo, hi); ... }`: a parameter set that
    /// a model instantiates as a record (`param tyre_f: name;`); `params name = other;`
    /// names another set.
    ParamSet(Box<ParamSetItem>),
    /// `table name { x = [..] [unit]; y = [..] [unit]; }`: a piecewise-linear lookup
    /// table, called as `name(x)`.
    Table(Box<TableItem>),
}

/// A lookup table: breakpoints `x` (strictly increasing) and values `y`, interpolated
/// linearly and held constant beyond the ends.
#[derive(Debug)]
pub struct TableItem {
    /// Doc comment.
    pub doc: String,
    /// Name.
    pub name: Ident,
    /// The breakpoints.
    pub x: TableAxis,
    /// The values.
    pub y: TableAxis,
}

/// One axis of a table: `x = [e0, e1, ..] [* scale] [unit];`.
#[derive(Debug)]
pub struct TableAxis {
    /// The axis name as written (`x` or `y`), for error locations.
    pub name: Ident,
    /// The entries: codegen-time constant expressions.
    pub entries: Vec<Expr>,
    /// `* scale`: a constant expression every entry is multiplied by (e.g. `RPM`).
    pub scale: Option<Expr>,
    /// The unit annotation of the axis.
    pub unit: Option<Unit>,
    /// The whole `[..]` array, for errors about the axis as a whole.
    pub span: Span,
}

/// A parameter set: named fields, each a `param` with a literal default, that a model
/// declares together under one record name.
#[derive(Debug)]
pub struct ParamSetItem {
    /// Doc comment.
    pub doc: String,
    /// Name.
    pub name: Ident,
    /// The fields, in order: `param` declarations whose defaults are numbers.
    pub fields: Vec<Decl>,
    /// `params NAME = OTHER;`: another name for the set `OTHER` (its fields).
    pub alias: Option<Ident>,
}

/// A `fn` item: inlined at every call.
#[derive(Debug)]
pub struct FnItem {
    /// Doc comment.
    pub doc: String,
    /// Name.
    pub name: Ident,
    /// Parameter names.
    pub params: Vec<Ident>,
    /// Names of the tuple results, when the fn returns a tuple.
    pub rets: Option<Vec<Ident>>,
    /// The body.
    pub body: syn::Block,
}

/// A `model` item.
#[derive(Debug)]
pub struct ModelItem {
    /// Doc comment.
    pub doc: String,
    /// Name.
    pub name: Ident,
    /// Declarations, in source order (empty for a variant).
    pub decls: Vec<Decl>,
    /// `model NAME = "body";`: a variant whose declarations are those of the model in
    /// the body file, with the `fn`s of this file (e.g. its tyre) in scope.
    pub template: Option<LitStr>,
    /// The records it declares (`param NAME: SET;`): name and field names, filled in
    /// when the records are expanded into params.
    pub records: Vec<(String, Vec<String>)>,
}

/// The kind of a declaration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeclKind {
    /// `const`: folded at codegen time.
    Const,
    /// `param`: runtime parameter with a default.
    Param,
    /// `input`: exogenous input.
    Input,
    /// `state`: state with an initial value.
    State,
    /// `let`: named intermediate.
    Let,
    /// `der`: time derivative of a state.
    Der,
    /// `output`: named output.
    Output,
}

impl DeclKind {
    /// The keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            DeclKind::Const => "const",
            DeclKind::Param => "param",
            DeclKind::Input => "input",
            DeclKind::State => "state",
            DeclKind::Let => "let",
            DeclKind::Der => "der",
            DeclKind::Output => "output",
        }
    }
}

/// A declaration inside a model (or a file-level `const`).
#[derive(Clone, Debug)]
pub struct Decl {
    /// Doc comment.
    pub doc: String,
    /// Kind.
    pub kind: DeclKind,
    /// Declared names: one, or several for `let (a, b) = ...;`.
    pub names: Vec<Ident>,
    /// Whether the names were written as a tuple.
    pub tuple: bool,
    /// The expression (absent for `input`, optional for `state`).
    pub expr: Option<Expr>,
    /// The unit annotation.
    pub unit: Option<Unit>,
    /// `in (lo, hi)`: the bounds of a parameter.
    pub bound: Option<Bound>,
    /// Span of the keyword.
    pub kw_span: Span,
    /// `param NAME: SET;`: a record of the parameter set `SET` (expanded into one
    /// `param NAME_FIELD` per field before lowering).
    pub set: Option<Ident>,
    /// For a param expanded from a record: the record's name and the field's name.
    pub from_set: Option<(String, String)>,
    /// `#[position]` (level 1) or `#[position(K)]` on a `state`: a position of the
    /// semi-implicit Euler method, advanced after the other states (and after the
    /// positions of lower levels) from their new values.
    pub position: Option<u8>,
}

/// The bounds of a parameter, `in (lo, hi]`: `(`/`)` open, `[`/`]` closed, `inf`/`-inf`
/// allowed.
#[derive(Clone, Copy, Debug)]
pub struct Bound {
    /// The interval.
    pub interval: Interval,
    /// The whole `(lo, hi)`.
    pub span: Span,
    /// The opening and closing delimiters (the loader reads which they were).
    pub delims: (Span, Span),
}

/// The interval of a bound, without its place in the source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Whether `lo` itself is allowed.
    pub lo_closed: bool,
    /// Whether `hi` itself is allowed.
    pub hi_closed: bool,
}

impl Interval {
    /// Whether `v` lies inside (NaN never does).
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_closed {
            v >= self.lo
        } else {
            v > self.lo
        };
        let below = if self.hi_closed {
            v <= self.hi
        } else {
            v < self.hi
        };
        above && below
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let num = |v: f64| {
            if v.is_infinite() {
                if v > 0.0 {
                    "inf".to_string()
                } else {
                    "-inf".to_string()
                }
            } else {
                format!("{v}")
            }
        };
        write!(
            f,
            "{}{}, {}{}",
            if self.lo_closed { '[' } else { '(' },
            num(self.lo),
            num(self.hi),
            if self.hi_closed { ']' } else { ')' }
        )
    }
}

/// A bound's end: a number, `inf`, or either negated.
fn bound_value(e: &Expr) -> syn::Result<f64> {
    match e {
        Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Float(f),
            ..
        }) => f.base10_parse(),
        Expr::Lit(syn::ExprLit {
            lit: syn::Lit::Int(i),
            ..
        }) => i.base10_parse::<f64>(),
        Expr::Path(p) if p.path.is_ident("inf") => Ok(f64::INFINITY),
        Expr::Unary(syn::ExprUnary {
            op: syn::UnOp::Neg(_),
            expr,
            ..
        }) => Ok(-bound_value(expr)?),
        Expr::Paren(p) => bound_value(&p.expr),
        other => Err(syn::Error::new_spanned(
            other,
            "a bound is a number, `inf` or `-inf`",
        )),
    }
}

/// Parses the group of `in (lo, hi)` (delimiters fixed up by the loader).
fn parse_bound(g: &proc_macro2::Group) -> syn::Result<Bound> {
    let ends = Punctuated::<Expr, Token![,]>::parse_terminated.parse2(g.stream())?;
    if ends.len() != 2 {
        return Err(syn::Error::new(
            g.span(),
            "a bound is `(lo, hi)`, with `[`/`]` for a closed end: `in (0, inf)`, `in (0, 2]`",
        ));
    }
    let (lo, hi) = (bound_value(&ends[0])?, bound_value(&ends[1])?);
    if lo.is_nan() || hi.is_nan() || lo > hi {
        return Err(syn::Error::new(
            g.span(),
            "the lower bound must not exceed the upper bound",
        ));
    }
    Ok(Bound {
        interval: Interval {
            lo,
            hi,
            lo_closed: false,
            hi_closed: false,
        },
        span: g.span(),
        delims: (g.span_open(), g.span_close()),
    })
}

/// A syntax error at a span.
#[derive(Debug)]
pub struct SyntaxError {
    /// Where.
    pub span: Span,
    /// What.
    pub message: String,
}

impl From<syn::Error> for SyntaxError {
    fn from(e: syn::Error) -> Self {
        SyntaxError {
            span: e.span(),
            message: e.to_string(),
        }
    }
}

/// Concatenates `#[doc = "..."]` attributes (from `///` comments).
fn doc_of(attrs: &[Attribute]) -> syn::Result<String> {
    let mut lines = Vec::new();
    for a in attrs {
        if a.path().is_ident("doc") {
            if let syn::Meta::NameValue(nv) = &a.meta {
                if let Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Str(s),
                    ..
                }) = &nv.value
                {
                    let v = s.value();
                    lines.push(v.strip_prefix(' ').unwrap_or(&v).to_string());
                    continue;
                }
            }
        }
        return Err(syn::Error::new_spanned(
            a,
            "attributes are not part of the spec language (only `///` doc comments)",
        ));
    }
    Ok(lines.join("\n"))
}

/// Splits a token stream into item chunks. `brace_ends` says whether a brace group
/// ends the chunk (for `fn` and `model` items).
fn chunks(ts: TokenStream, top_level: bool) -> Vec<Vec<TokenTree>> {
    let mut out = Vec::new();
    let mut cur: Vec<TokenTree> = Vec::new();
    for tt in ts {
        let ends = match &tt {
            TokenTree::Punct(p) => p.as_char() == ';',
            TokenTree::Group(g) => {
                top_level && g.delimiter() == Delimiter::Brace && {
                    // The first keyword after attributes decides.
                    let kw = cur.iter().find_map(|t| match t {
                        TokenTree::Ident(i) => Some(i.to_string()),
                        _ => None,
                    });
                    matches!(kw.as_deref(), Some("fn" | "model" | "params" | "table"))
                }
            }
            _ => false,
        };
        cur.push(tt);
        if ends {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn last_span(chunk: &[TokenTree]) -> Span {
    chunk.last().map_or_else(Span::call_site, |t| t.span())
}

/// Whether a span points nowhere (errors at the end of a parsed stream get one).
fn is_call_site(span: Span) -> bool {
    span.source_text().is_none()
}

/// Fixes an error located at the end of input (call-site span, line 0) to the chunk's
/// last token.
fn locate(mut e: SyntaxError, chunk: &[TokenTree]) -> SyntaxError {
    if is_call_site(e.span) {
        e.span = last_span(chunk);
    }
    e
}

/// Parses a file's tokens into items, collecting every syntax error.
pub fn parse_file(ts: TokenStream) -> (Vec<Item>, Vec<SyntaxError>) {
    let mut items = Vec::new();
    let mut errors = Vec::new();
    // A doc comment above a `use` belongs to the item after the `use`s (specs open with
    // their doc, then their imports).
    let mut pending = String::new();
    for chunk in chunks(ts, true) {
        let stream: TokenStream = chunk.iter().cloned().collect();
        // A model body is split again so each declaration recovers on its own.
        match (|input: ParseStream| parse_item(input, &mut errors, &mut pending)).parse2(stream) {
            Ok(item) => items.push(item),
            Err(e) => errors.push(locate(e.into(), &chunk)),
        }
    }
    (items, errors)
}

fn parse_item(
    input: ParseStream,
    errors: &mut Vec<SyntaxError>,
    pending: &mut String,
) -> syn::Result<Item> {
    let attrs = input.call(Attribute::parse_outer)?;
    let own = doc_of(&attrs)?;
    if input.peek(Token![use]) {
        input.parse::<Token![use]>()?;
        let path: LitStr = input.parse()?;
        input.parse::<Token![;]>()?;
        if !own.is_empty() {
            if !pending.is_empty() {
                pending.push_str("\n\n");
            }
            pending.push_str(&own);
        }
        return Ok(Item::Use(path));
    }
    let doc = match (std::mem::take(pending), own) {
        (p, o) if p.is_empty() => o,
        (p, o) if o.is_empty() => p,
        (p, o) => format!("{p}\n\n{o}"),
    };
    if input.peek(Token![fn]) {
        input.parse::<Token![fn]>()?;
        let name: Ident = input.parse()?;
        let args;
        syn::parenthesized!(args in input);
        let params: Punctuated<Ident, Token![,]> =
            args.parse_terminated(Ident::parse, Token![,])?;
        let rets = if input.peek(Token![->]) {
            input.parse::<Token![->]>()?;
            if input.peek(syn::token::Paren) {
                let r;
                syn::parenthesized!(r in input);
                let names: Punctuated<Ident, Token![,]> =
                    r.parse_terminated(Ident::parse, Token![,])?;
                Some(names.into_iter().collect())
            } else {
                input.parse::<Ident>()?;
                None
            }
        } else {
            None
        };
        let body: syn::Block = input.parse()?;
        Ok(Item::Fn(Box::new(FnItem {
            doc,
            name,
            params: params.into_iter().collect(),
            rets,
            body,
        })))
    } else if input.peek(kw::model) {
        input.parse::<kw::model>()?;
        let name: Ident = input.parse()?;
        if input.peek(Token![=]) {
            input.parse::<Token![=]>()?;
            let path: LitStr = input.parse()?;
            input.parse::<Token![;]>()?;
            return Ok(Item::Model(Box::new(ModelItem {
                doc,
                name,
                decls: Vec::new(),
                template: Some(path),
                records: Vec::new(),
            })));
        }
        let body;
        syn::braced!(body in input);
        let inner: TokenStream = body.parse()?;
        let mut decls = Vec::new();
        for chunk in chunks(inner, false) {
            let stream: TokenStream = chunk.iter().cloned().collect();
            match (|i: ParseStream| parse_decl(i, Vec::new())).parse2(stream) {
                Ok(d) => decls.push(d),
                Err(e) => errors.push(locate(e.into(), &chunk)),
            }
        }
        Ok(Item::Model(Box::new(ModelItem {
            doc,
            name,
            decls,
            template: None,
            records: Vec::new(),
        })))
    } else if input.peek(Token![const]) {
        Ok(Item::Const(Box::new(parse_decl(input, attrs)?)))
    } else if input.peek(kw::params) {
        input.parse::<kw::params>()?;
        let name: Ident = input.parse()?;
        if input.peek(Token![=]) {
            input.parse::<Token![=]>()?;
            let other: Ident = input.parse()?;
            input.parse::<Token![;]>()?;
            return Ok(Item::ParamSet(Box::new(ParamSetItem {
                doc,
                name,
                fields: Vec::new(),
                alias: Some(other),
            })));
        }
        let body;
        syn::braced!(body in input);
        let inner: TokenStream = body.parse()?;
        let mut fields = Vec::new();
        for chunk in chunks(inner, false) {
            let stream: TokenStream = chunk.iter().cloned().collect();
            match (|i: ParseStream| parse_field(i)).parse2(stream) {
                Ok(d) => fields.push(d),
                Err(e) => errors.push(locate(e.into(), &chunk)),
            }
        }
        Ok(Item::ParamSet(Box::new(ParamSetItem {
            doc,
            name,
            fields,
            alias: None,
        })))
    } else if input.peek(kw::table) {
        input.parse::<kw::table>()?;
        let name: Ident = input.parse()?;
        let body;
        syn::braced!(body in input);
        let inner: TokenStream = body.parse()?;
        let mut axes: Vec<TableAxis> = Vec::new();
        for chunk in chunks(inner, false) {
            let stream: TokenStream = chunk.iter().cloned().collect();
            let axis = (|i: ParseStream| parse_axis(i))
                .parse2(stream)
                .map_err(|e| {
                    let e = locate(e.into(), &chunk);
                    syn::Error::new(e.span, e.message)
                })?;
            if axes.iter().any(|a| a.name == axis.name) {
                return Err(syn::Error::new(
                    axis.name.span(),
                    format!("axis `{}` is given twice", axis.name),
                ));
            }
            axes.push(axis);
        }
        let mut take = |n: &str| -> syn::Result<TableAxis> {
            match axes.iter().position(|a| a.name == n) {
                Some(k) => Ok(axes.remove(k)),
                None => Err(syn::Error::new(
                    name.span(),
                    format!(
                        "table `{name}` has no `{n} = [..];`: a table is `x = [..]; y = [..];`"
                    ),
                )),
            }
        };
        let (x, y) = (take("x")?, take("y")?);
        Ok(Item::Table(Box::new(TableItem { doc, name, x, y })))
    } else {
        Err(input.error("expected `use`, `fn`, `model`, `params`, `table` or `const`"))
    }
}

/// The tokens up to the next `;` (consumed); an error at the last token (or at `start`)
/// when there is none, naming `what` it ends.
fn tokens_to_semicolon(input: ParseStream, start: Span, what: &str) -> syn::Result<Vec<TokenTree>> {
    let mut toks: Vec<TokenTree> = Vec::new();
    while !input.is_empty() && !input.peek(Token![;]) {
        toks.push(input.parse()?);
    }
    if input.is_empty() {
        let span = toks.last().map_or(start, |t| t.span());
        return Err(syn::Error::new(
            span,
            format!("expected `;` after this {what}"),
        ));
    }
    input.parse::<Token![;]>()?;
    Ok(toks)
}

/// One axis of a table: `x = [..] [* scale] [unit];` (the axis is `x` or `y`).
fn parse_axis(input: ParseStream) -> syn::Result<TableAxis> {
    let name: Ident = input.parse()?;
    if name != "x" && name != "y" {
        return Err(syn::Error::new(
            name.span(),
            format!("a table has the axes `x` and `y`, not `{name}`"),
        ));
    }
    let eq_span = input.span();
    input.parse::<Token![=]>()?;
    let mut toks = tokens_to_semicolon(input, eq_span, "axis")?;
    // The array is a bracket group too: a trailing `[..]` is the unit only after it.
    let mut unit = None;
    if toks.len() >= 2 {
        if let Some(TokenTree::Group(g)) = toks.last() {
            if g.delimiter() == Delimiter::Bracket {
                let g = g.clone();
                toks.pop();
                unit = Some(
                    parse_unit(g.stream(), g.span())
                        .map_err(|e| syn::Error::new(e.span, e.message))?,
                );
            }
        }
    }
    if toks.is_empty() {
        return Err(syn::Error::new(eq_span, "expected `[..]` after `=`"));
    }
    let ts: TokenStream = toks.into_iter().collect();
    let expr: Expr = syn::parse2(ts)?;
    let (array, scale) = match expr {
        Expr::Binary(syn::ExprBinary {
            left,
            op: syn::BinOp::Mul(_),
            right,
            ..
        }) => (*left, Some(*right)),
        e => (e, None),
    };
    let Expr::Array(a) = array else {
        return Err(syn::Error::new_spanned(
            array,
            "a table axis is an array of numbers: `x = [0.0, 1.0, 2.0];` (optionally `* SCALE`)",
        ));
    };
    let span = a.bracket_token.span.join();
    Ok(TableAxis {
        name,
        entries: a.elems.into_iter().collect(),
        scale,
        unit,
        span,
    })
}

/// A field of a parameter set: a `param` whose default is a number (the set's values
/// are data, read before any model is lowered).
fn parse_field(input: ParseStream) -> syn::Result<Decl> {
    let d = parse_decl(input, Vec::new())?;
    if d.kind != DeclKind::Param || d.set.is_some() {
        return Err(syn::Error::new(
            d.kw_span,
            "a `params` set holds only `param NAME = number [unit];` fields",
        ));
    }
    if let Some(e) = &d.expr {
        if bound_value(e).is_err() {
            return Err(syn::Error::new_spanned(
                e,
                "a field's default is a number (a parameter set is data)",
            ));
        }
    }
    Ok(d)
}

/// The default of a parameter-set field (checked to be a number when parsed).
pub fn field_default(d: &Decl) -> f64 {
    d.expr
        .as_ref()
        .and_then(|e| bound_value(e).ok())
        .unwrap_or(0.0)
}

fn parse_decl(input: ParseStream, outer: Vec<Attribute>) -> syn::Result<Decl> {
    let mut attrs = outer;
    attrs.extend(input.call(Attribute::parse_outer)?);
    // `#[position]` is the one attribute of the language (on a `state`, checked below).
    let mut position_level = None;
    let mut position_span = None;
    if let Some(k) = attrs.iter().position(|a| a.path().is_ident("position")) {
        let a = attrs.remove(k);
        position_span = Some(a.pound_token.span);
        position_level = Some(match &a.meta {
            syn::Meta::Path(_) => 1,
            syn::Meta::List(l) => {
                let lit: syn::LitInt = syn::parse2(l.tokens.clone()).map_err(|_| {
                    syn::Error::new_spanned(&l.tokens, "expected a level 1 to 9: `#[position(2)]`")
                })?;
                match lit.base10_parse::<u8>() {
                    Ok(v @ 1..=9) => v,
                    _ => return Err(syn::Error::new_spanned(lit, "a position level is 1 to 9")),
                }
            }
            syn::Meta::NameValue(nv) => {
                return Err(syn::Error::new_spanned(
                    nv,
                    "write `#[position]` or `#[position(2)]`",
                ))
            }
        });
    }
    let doc = doc_of(&attrs)?;
    let kw_span = input.span();
    let kind = if input.peek(Token![const]) {
        input.parse::<Token![const]>()?;
        DeclKind::Const
    } else if input.peek(kw::param) {
        input.parse::<kw::param>()?;
        DeclKind::Param
    } else if input.peek(kw::input) {
        input.parse::<kw::input>()?;
        DeclKind::Input
    } else if input.peek(kw::state) {
        input.parse::<kw::state>()?;
        DeclKind::State
    } else if input.peek(Token![let]) {
        input.parse::<Token![let]>()?;
        DeclKind::Let
    } else if input.peek(kw::der) {
        input.parse::<kw::der>()?;
        DeclKind::Der
    } else if input.peek(kw::output) {
        input.parse::<kw::output>()?;
        DeclKind::Output
    } else {
        return Err(input.error(
            "expected a declaration: `const`, `param`, `input`, `state`, `let`, `der` or `output`",
        ));
    };
    if let (Some(span), false) = (position_span, kind == DeclKind::State) {
        return Err(syn::Error::new(
            span,
            "`#[position]` marks a `state` (a position of the semi-implicit Euler method)",
        ));
    }
    let position = position_level;
    let (names, tuple) = if kind == DeclKind::Let && input.peek(syn::token::Paren) {
        let r;
        syn::parenthesized!(r in input);
        let names: Punctuated<Ident, Token![,]> = r.parse_terminated(Ident::parse, Token![,])?;
        (names.into_iter().collect(), true)
    } else {
        (vec![input.parse::<Ident>()?], false)
    };
    if kind == DeclKind::Param && input.peek(Token![:]) {
        input.parse::<Token![:]>()?;
        let set: Ident = input.parse()?;
        if !input.peek(Token![;]) {
            return Err(input.error("expected `;`: a record is declared as `param NAME: SET;`"));
        }
        input.parse::<Token![;]>()?;
        return Ok(Decl {
            doc,
            kind,
            names,
            tuple,
            expr: None,
            unit: None,
            bound: None,
            kw_span,
            set: Some(set),
            from_set: None,
            position,
        });
    }
    let eq_span = input.span();
    let has_eq = input.peek(Token![=]);
    if has_eq {
        input.parse::<Token![=]>()?;
    }
    // Everything up to `;`: the expression and an optional trailing `[unit]`.
    let mut toks = tokens_to_semicolon(input, eq_span, "declaration")?;
    // `... in (lo, hi)`: `in` never occurs in an expression of the language.
    let mut bound = None;
    if let Some(k) = toks
        .iter()
        .position(|t| matches!(t, TokenTree::Ident(i) if i == "in"))
    {
        let rest: Vec<TokenTree> = toks.split_off(k);
        let kw = rest[0].span();
        match (&rest[1..], kind) {
            ([TokenTree::Group(g)], DeclKind::Param) if g.delimiter() == Delimiter::Parenthesis => {
                bound = Some(parse_bound(g)?);
            }
            (_, DeclKind::Param) => {
                return Err(syn::Error::new(
                    kw,
                    "expected bounds after `in`: `in (lo, hi)`, `[`/`]` for a closed end",
                ))
            }
            _ => {
                return Err(syn::Error::new(
                    kw,
                    "only a `param` has bounds (`param k = 1.0 [N/m] in (0, inf);`)",
                ))
            }
        }
    }
    let mut unit = None;
    // In `a * 2.0[kg]` (no space) the unit belongs to the number, not to the declaration;
    // a declaration of just `2.0[kg]` means the same either way.
    let attached = toks.len() > 2
        && match toks.len().checked_sub(2).map(|i| (&toks[i], &toks[i + 1])) {
            Some((TokenTree::Literal(l), TokenTree::Group(g))) => {
                l.span().end() == g.span().start()
            }
            _ => false,
        };
    if let (Some(TokenTree::Group(g)), false) = (toks.last(), attached) {
        if g.delimiter() == Delimiter::Bracket {
            let g = g.clone();
            toks.pop();
            unit = Some(
                parse_unit(g.stream(), g.span()).map_err(|e| syn::Error::new(e.span, e.message))?,
            );
        }
    }
    let expr = if has_eq {
        if toks.is_empty() {
            return Err(syn::Error::new(eq_span, "expected an expression after `=`"));
        }
        let last = last_span(&toks);
        let ts: TokenStream = toks.into_iter().collect();
        Some(syn::parse2::<Expr>(ts).map_err(|e| {
            if is_call_site(e.span()) {
                syn::Error::new(last, e.to_string())
            } else {
                e
            }
        })?)
    } else {
        if let Some(t) = toks.first() {
            return Err(syn::Error::new(
                t.span(),
                format!("expected `=` or `;`, found `{t}`"),
            ));
        }
        None
    };
    let needs_expr = !matches!(kind, DeclKind::Input | DeclKind::State);
    if needs_expr && expr.is_none() {
        return Err(syn::Error::new(
            eq_span,
            format!("`{}` needs `= expression`", kind.keyword()),
        ));
    }
    if kind == DeclKind::Input && expr.is_some() {
        return Err(syn::Error::new(
            eq_span,
            "an `input` has no value in the spec: it is given at run time",
        ));
    }
    Ok(Decl {
        doc,
        kind,
        names,
        tuple,
        expr,
        unit,
        bound,
        kw_span,
        set: None,
        from_set: None,
        position,
    })
}
