//! Lowering: a checked spec's expressions into the hash-consed DAG ([`crate::ir`]).
//! `fn` calls are inlined by `calls.rs`; names resolve through `scope`, constants
//! through `consts`, units through the rules in [`crate::units`], and the
//! declaration checks are in `check`.
//!
//! Lowering never stops at the first error: an erroneous sub-expression becomes
//! `Value::Error`, which propagates silently, so one mistake gives one message and
//! every independent mistake in the file is still reported.

use std::collections::{HashMap, HashSet};

use syn::spanned::Spanned;
use syn::{BinOp, Expr, Ident, Lit, Pat, Stmt, UnOp};

use crate::ast::{DeclKind, ModelItem};
use crate::check::Declared;
use crate::diag::{At, Diagnostic, FileId, Loc, SourceMap};
use crate::ir::{Graph, Id, Op1, Op2};
use crate::scope::{Frame, Global, ModelScope, Slot, Value};
use crate::units::{parse_unit, Agree, Ty};

/// A declared variable of a model (state, input, parameter or output).
#[derive(Clone, Debug, PartialEq)]
pub struct Var {
    /// Name as in the spec.
    pub name: String,
    /// Unit as written (empty when not annotated).
    pub unit: String,
    /// Doc comment.
    pub doc: String,
    /// Initial value (states) or default (parameters); 0 otherwise.
    pub value: f64,
    /// The bounds of a parameter.
    pub bound: Option<crate::ast::Interval>,
}

/// One model, lowered: its variables and the DAG of its right-hand side and outputs.
#[derive(Clone, Debug)]
pub struct Lowered {
    /// Model name.
    pub name: String,
    /// Doc comment.
    pub doc: String,
    /// States, in declaration order.
    pub states: Vec<Var>,
    /// The states marked `#[position]`, in order.
    pub positions: Vec<usize>,
    /// The level of each of `positions` (1 for `#[position]`).
    pub position_levels: Vec<u8>,
    /// Inputs.
    pub inputs: Vec<Var>,
    /// Parameters.
    pub params: Vec<Var>,
    /// Outputs.
    pub outputs: Vec<Var>,
    /// The DAG.
    pub graph: Graph,
    /// `der` of each state.
    pub rhs: Vec<Id>,
    /// Each output.
    pub output_ids: Vec<Id>,
}

/// The lowering state of one compilation.
pub struct Lowerer<'a> {
    pub(crate) map: &'a SourceMap,
    /// Errors found.
    pub errors: Vec<Diagnostic>,
    /// File-level consts and fns by name.
    pub(crate) globals: HashMap<String, Global<'a>>,
    /// Files visible from each file: itself and what it uses, transitively.
    pub(crate) visible: HashMap<FileId, HashSet<FileId>>,
    pub(crate) global_consts: HashMap<String, Slot>,
    /// File-level tables, evaluated once: `None` after an error (reported once).
    pub(crate) tables: HashMap<String, Option<crate::tables::Evaluated>>,
    pub(crate) fn_stack: Vec<String>,
    /// Fns whose body had errors when checked on its own: their calls are not lowered
    /// again (the errors are reported once, at the body).
    pub(crate) bad_fns: HashSet<String>,
    /// Scratch graph for codegen-time constants.
    pub(crate) cg: Graph,
    /// Per-model state.
    pub(crate) model: Option<ModelScope<'a>>,
    /// For a variant (`model NAME = "body";`): the variant's file, whose fns and consts
    /// the body sees as well.
    pub(crate) extra_visible: Option<FileId>,
}

impl<'a> Lowerer<'a> {
    pub(crate) fn loc<'x>(&self, file: FileId, at: impl Into<At<'x>>) -> Loc {
        Loc::of(self.map, file, at.into().span())
    }

    pub(crate) fn err<'x>(
        &mut self,
        file: FileId,
        span: impl Into<At<'x>>,
        msg: impl Into<String>,
        label: impl Into<String>,
    ) {
        let loc = self.loc(file, span);
        self.errors.push(Diagnostic::new(loc, msg, label));
    }

    /// Checks and lowers one model into `g` (`g.optimising()` selects folding).
    pub fn model(&mut self, file: FileId, m: &'a ModelItem, g: &mut Graph) -> Option<Lowered> {
        let n_err = self.errors.len();
        let Declared {
            syms,
            leaf_units,
            states,
            inputs,
            params,
            state_decl,
        } = self.declare(file, m);
        let mut outputs = Vec::new();
        self.model = Some(ModelScope {
            file,
            decls: &m.decls,
            syms,
            leaf_units,
            slots: vec![Slot::Todo; m.decls.len()],
            let_stack: Vec::new(),
            units: self.annotates(m),
            records: m.records.iter().cloned().collect(),
        });
        // Constant values: param defaults, state initial values.
        let params: Vec<Var> = params
            .into_iter()
            .map(|(mut v, i)| {
                let d = &m.decls[i];
                let value = self.eval_const(file, d, true);
                v.value = value.map_or(0.0, |c| c.0);
                // A record's defaults were checked where its set is defined.
                if let (Some(b), Some(_), None) = (&d.bound, value, &d.from_set) {
                    self.check_default(file, d, b, v.value);
                }
                v.bound = d.bound.as_ref().map(|b| b.interval);
                v
            })
            .collect();
        let states: Vec<Var> = states
            .into_iter()
            .map(|(mut v, i)| {
                let d = &m.decls[i];
                if d.expr.is_some() {
                    v.value = self.eval_const(file, d, true).map_or(0.0, |c| c.0);
                }
                v
            })
            .collect();
        let ders = self.check_ders(file, m, &states, &state_decl);
        let mut rhs = Vec::new();
        for (k, der) in ders.iter().enumerate() {
            let id = match der {
                Some((i, _)) => {
                    let d = &m.decls[*i];
                    let e = d.expr.as_ref().expect("der has expr");
                    let v = self.numeric(g, file, e);
                    if let Some((_, u)) = v {
                        self.declared(file, d, u, e.into());
                    }
                    if let (Some((_, u)), Some(su)) = (v, &m.decls[state_decl[k]].unit) {
                        self.der_unit(file, d, su, u, e.into());
                    }
                    v.map(|(id, _)| id)
                }
                None => None,
            };
            rhs.push(id.unwrap_or_else(|| g.constant(f64::NAN)));
        }
        let mut output_ids = Vec::new();
        for d in m.decls.iter().filter(|d| d.kind == DeclKind::Output) {
            let e = d.expr.as_ref().expect("output has expr");
            let id = self.numeric(g, file, e).map(|(id, u)| {
                self.declared(file, d, u, e.into());
                id
            });
            output_ids.push(id.unwrap_or_else(|| g.constant(f64::NAN)));
            outputs.push(Var {
                bound: None,
                name: d.names[0].to_string(),
                unit: d.unit.as_ref().map(|u| u.text.clone()).unwrap_or_default(),
                doc: d.doc.clone(),
                value: 0.0,
            });
        }
        // Unused lets and consts are checked too.
        for (i, d) in m.decls.iter().enumerate() {
            match d.kind {
                DeclKind::Let => {
                    self.let_value(g, i);
                }
                DeclKind::Const => {
                    self.model_const(i);
                }
                _ => {}
            }
        }
        self.model = None;
        if self.errors.len() > n_err {
            return None;
        }
        let (positions, position_levels) = (0..states.len())
            .filter_map(|k| m.decls[state_decl[k]].position.map(|l| (k, l)))
            .unzip();
        Some(Lowered {
            name: m.name.to_string(),
            doc: m.doc.clone(),
            positions,
            position_levels,
            states,
            inputs,
            params,
            outputs,
            graph: std::mem::take(g),
            rhs,
            output_ids,
        })
    }

    /// Lowers a top-level model expression, which must be a number.
    pub(crate) fn numeric(&mut self, g: &mut Graph, file: FileId, e: &'a Expr) -> Option<(Id, Ty)> {
        let mut frame = Frame {
            file,
            locals: vec![Vec::new()],
            in_model: true,
            constant: false,
            fn_check: false,
            call: None,
        };
        let v = self.expr(g, e, &mut frame);
        self.expect_num(g, file, e, v)
    }

    pub(crate) fn expect_num<'x>(
        &mut self,
        g: &Graph,
        file: FileId,
        span: impl Into<At<'x>>,
        v: Value,
    ) -> Option<(Id, Ty)> {
        let span = span.into();
        match v {
            Value::Num(id, _) if g.is_bool(id) => {
                self.err(
                    file,
                    span,
                    "expected a number, found a condition",
                    "this is true or false",
                );
                None
            }
            Value::Num(id, u) => Some((id, u)),
            Value::Tuple(_) => {
                self.err(
                    file,
                    span,
                    "expected a number, found a tuple",
                    "destructure it with `let (a, b) = ...;`",
                );
                None
            }
            Value::Record(r) => {
                self.err(
                    file,
                    span,
                    format!("expected a number, found the parameter record `{r}`"),
                    "read one of its fields: `record.FIELD`",
                );
                None
            }
            Value::Error => None,
        }
    }

    pub(crate) fn expect_bool<'x>(
        &mut self,
        g: &Graph,
        file: FileId,
        span: impl Into<At<'x>>,
        v: Value,
    ) -> Option<Id> {
        let span = span.into();
        match v {
            Value::Num(id, _) if g.is_bool(id) => Some(id),
            Value::Num(..) => {
                self.err(
                    file,
                    span,
                    "expected a condition, found a number",
                    "compare it, e.g. `x > 0.0`",
                );
                None
            }
            Value::Tuple(_) => {
                self.err(file, span, "expected a condition, found a tuple", "tuple");
                None
            }
            Value::Record(r) => {
                self.err(
                    file,
                    span,
                    format!("expected a condition, found the parameter record `{r}`"),
                    "a record",
                );
                None
            }
            Value::Error => None,
        }
    }

    pub(crate) fn let_value(&mut self, g: &mut Graph, i: usize) -> Value {
        let Some(ms) = self.model.as_mut() else {
            return Value::Error;
        };
        let (file, decls) = (ms.file, ms.decls);
        match &ms.slots[i] {
            Slot::Done(v) => return v.clone(),
            Slot::Busy => {
                let stack = ms.let_stack.clone();
                self.cyclic_lets(file, decls, &stack, i);
                return Value::Error;
            }
            Slot::Todo => {}
        }
        ms.slots[i] = Slot::Busy;
        ms.let_stack.push(i);
        let d = &decls[i];
        let mut frame = Frame {
            file,
            locals: vec![Vec::new()],
            in_model: true,
            constant: false,
            fn_check: false,
            call: None,
        };
        let e = d.expr.as_ref().expect("let has expr");
        let v = self.expr(g, e, &mut frame);
        let v = match (&v, d.tuple) {
            (Value::Tuple(items), true) if items.len() == d.names.len() => v,
            (Value::Tuple(items), true) => {
                self.err(
                    file,
                    e.span(),
                    format!(
                        "this gives {} values, but {} names are bound",
                        items.len(),
                        d.names.len()
                    ),
                    "wrong number of values",
                );
                Value::Error
            }
            (Value::Num(..), true) => {
                self.err(
                    file,
                    e.span(),
                    "expected a tuple to destructure",
                    "one value",
                );
                Value::Error
            }
            (Value::Tuple(_), false) => {
                self.err(
                    file,
                    e.span(),
                    "this gives a tuple: bind it with `let (a, b) = ...;`",
                    "tuple",
                );
                Value::Error
            }
            (Value::Num(id, u), false) => Value::Num(*id, self.declared(file, d, *u, e.into())),
            _ => v,
        };
        match &v {
            Value::Num(id, _) => g.label(*id, &d.names[0].to_string()),
            Value::Tuple(items) => {
                for ((id, _), n) in items.iter().zip(&d.names) {
                    g.label(*id, &n.to_string());
                }
            }
            Value::Record(_) | Value::Error => {}
        }
        if let Some(ms) = self.model.as_mut() {
            ms.let_stack.pop();
            ms.slots[i] = Slot::Done(v.clone());
        }
        v
    }

    pub(crate) fn expr(&mut self, g: &mut Graph, e: &'a Expr, frame: &mut Frame) -> Value {
        let file = frame.file;
        match e {
            Expr::Lit(l) => match &l.lit {
                Lit::Float(f) => match f.base10_parse::<f64>() {
                    Ok(v) => Value::Num(g.constant(v), Ty::Lit),
                    Err(err) => {
                        self.err(file, f.span(), format!("bad number: {err}"), "here");
                        Value::Error
                    }
                },
                Lit::Int(i) => match i.base10_parse::<f64>() {
                    Ok(v) => Value::Num(g.constant(v), Ty::Lit),
                    Err(err) => {
                        self.err(file, i.span(), format!("bad number: {err}"), "here");
                        Value::Error
                    }
                },
                Lit::Bool(b) => Value::Num(g.boolean(b.value), Ty::Lit),
                other => {
                    self.err(file, other.span(), "expected a number", "not a number");
                    Value::Error
                }
            },
            Expr::Path(p) => {
                if let Some(id) = p.path.get_ident().filter(|_| p.qself.is_none()) {
                    self.name(g, id, frame)
                } else {
                    self.err(
                        file,
                        p.span(),
                        "paths are not part of the spec language",
                        "write a plain name",
                    );
                    Value::Error
                }
            }
            Expr::Paren(p) => self.expr(g, &p.expr, frame),
            Expr::Group(p) => self.expr(g, &p.expr, frame),
            Expr::Unary(u) => {
                let v = self.expr(g, &u.expr, frame);
                match u.op {
                    UnOp::Neg(_) => match self.expect_num(g, file, &u.expr, v) {
                        Some((id, t)) => Value::Num(g.neg(id), t),
                        None => Value::Error,
                    },
                    UnOp::Not(_) => match self.expect_bool(g, file, &u.expr, v) {
                        Some(id) => Value::Num(g.un(Op1::Not, id), Ty::Lit),
                        None => Value::Error,
                    },
                    _ => {
                        self.err(file, u.span(), "unsupported unary operator", "here");
                        Value::Error
                    }
                }
            }
            Expr::Binary(b) => self.binary(g, b, frame),
            Expr::If(i) => self.if_expr(g, i, frame),
            Expr::Block(b) => {
                if b.label.is_some() {
                    self.err(
                        file,
                        b.span(),
                        "labels are not part of the spec language",
                        "here",
                    );
                }
                self.block(g, &b.block, frame)
            }
            Expr::Tuple(t) => {
                let mut ids = Vec::new();
                let mut bad = false;
                for el in &t.elems {
                    let v = self.expr(g, el, frame);
                    match self.expect_num(g, file, el, v) {
                        Some(q) => ids.push(q),
                        None => bad = true,
                    }
                }
                if bad {
                    Value::Error
                } else {
                    Value::Tuple(ids)
                }
            }
            Expr::Call(c) => {
                let Expr::Path(p) = &*c.func else {
                    self.err(file, c.func.span(), "expected a function name", "here");
                    return Value::Error;
                };
                let Some(name) = p.path.get_ident() else {
                    self.err(file, p.span(), "expected a function name", "a path");
                    return Value::Error;
                };
                let args: Vec<(&'a Expr, Value)> =
                    c.args.iter().map(|a| (a, self.expr(g, a, frame))).collect();
                self.call(g, name, args, frame)
            }
            Expr::MethodCall(mc) => {
                if let Some(tf) = &mc.turbofish {
                    self.err(
                        file,
                        tf.span(),
                        "type arguments are not part of the spec language",
                        "here",
                    );
                    return Value::Error;
                }
                let mut args: Vec<(&'a Expr, Value)> =
                    vec![(&*mc.receiver, self.expr(g, &mc.receiver, frame))];
                args.extend(mc.args.iter().map(|a| (a, self.expr(g, a, frame))));
                self.call(g, &mc.method, args, frame)
            }
            Expr::Field(f) => self.field(g, f, frame),
            Expr::Index(ix) if literal_number(&ix.expr) => {
                let v = self.expr(g, &ix.expr, frame);
                let span = ix.index.span();
                match parse_unit(quote::ToTokens::to_token_stream(&*ix.index), span) {
                    Ok(unit) => match v {
                        Value::Num(id, _) => Value::Num(id, Ty::Dim(unit.dim)),
                        other => other,
                    },
                    Err(e) => {
                        self.err(file, e.span, e.message, "in this unit");
                        Value::Error
                    }
                }
            }
            Expr::Index(ix) => {
                self.err(
                    file,
                    ix.span(),
                    "indexing is not part of the spec language",
                    "a `[unit]` goes at the end of a declaration, or right after a number: `1000.0[N]`",
                );
                Value::Error
            }
            other => {
                self.err(
                    file,
                    other.span(),
                    "this expression is not part of the spec language",
                    "unsupported",
                );
                Value::Error
            }
        }
    }

    pub(crate) fn binary(
        &mut self,
        g: &mut Graph,
        b: &'a syn::ExprBinary,
        frame: &mut Frame,
    ) -> Value {
        let file = frame.file;
        if let BinOp::BitXor(op) = b.op {
            // Still lower both sides so their own errors are reported.
            self.expr(g, &b.left, frame);
            self.expr(g, &b.right, frame);
            let loc = self.loc(file, op.span);
            self.errors.push(
                Diagnostic::new(
                    loc,
                    "`^` is not a power: in Rust it is xor, and binds looser than `*`",
                    "not a power",
                )
                .with_help("write `pow(x, 2)` or `x.powi(2)`"),
            );
            return Value::Error;
        }
        let op = match b.op {
            BinOp::Add(_) => Op2::Add,
            BinOp::Sub(_) => Op2::Sub,
            BinOp::Mul(_) => Op2::Mul,
            BinOp::Div(_) => Op2::Div,
            BinOp::Lt(_) => Op2::Lt,
            BinOp::Le(_) => Op2::Le,
            BinOp::Gt(_) => Op2::Gt,
            BinOp::Ge(_) => Op2::Ge,
            BinOp::Eq(_) => Op2::Eq,
            BinOp::Ne(_) => Op2::Ne,
            BinOp::And(_) => Op2::And,
            BinOp::Or(_) => Op2::Or,
            _ => {
                self.expr(g, &b.left, frame);
                self.expr(g, &b.right, frame);
                let hint = if matches!(b.op, BinOp::Rem(_)) {
                    "`%` is not supported"
                } else {
                    "only + - * / < <= > >= == != && || are supported"
                };
                self.err(file, b.op.span(), "unsupported operator", hint);
                return Value::Error;
            }
        };
        let l = self.expr(g, &b.left, frame);
        let r = self.expr(g, &b.right, frame);
        if matches!(op, Op2::And | Op2::Or) {
            let l = self.expect_bool(g, file, &b.left, l);
            let r = self.expect_bool(g, file, &b.right, r);
            return match (l, r) {
                (Some(l), Some(r)) => Value::Num(g.bin(op, l, r), Ty::Lit),
                _ => Value::Error,
            };
        }
        let l = self.expect_num(g, file, &b.left, l);
        let r = self.expect_num(g, file, &b.right, r);
        let (Some((l, lu)), Some((r, ru))) = (l, r) else {
            return Value::Error;
        };
        let u = match op {
            Op2::Mul => Ty::product(lu, ru, 1),
            Op2::Div => Ty::product(lu, ru, -1),
            _ => {
                let what = match op {
                    Op2::Add => Agree::Add,
                    Op2::Sub => Agree::Sub,
                    _ => Agree::Compare,
                };
                let u = self.agree(
                    frame,
                    what,
                    b.op.span(),
                    &[(lu, (&b.left).into()), (ru, (&b.right).into())],
                );
                if matches!(op, Op2::Add | Op2::Sub) {
                    u
                } else {
                    Ty::Lit
                }
            }
        };
        Value::Num(g.bin(op, l, r), u)
    }

    pub(crate) fn if_expr(
        &mut self,
        g: &mut Graph,
        i: &'a syn::ExprIf,
        frame: &mut Frame,
    ) -> Value {
        let file = frame.file;
        let c = self.expr(g, &i.cond, frame);
        let c = self.expect_bool(g, file, &i.cond, c);
        let a = self.block(g, &i.then_branch, frame);
        let Some((_, else_e)) = &i.else_branch else {
            self.err(
                file,
                i.span(),
                "`if` without `else`",
                "an `if` is an expression: both branches need a value",
            );
            return Value::Error;
        };
        let b = self.expr(g, else_e, frame);
        let Some(c) = c else { return Value::Error };
        let then_span = At::from(&i.then_branch);
        let else_span = At::from(else_e);
        match (a, b) {
            (Value::Num(x, xu), Value::Num(y, yu)) if g.is_bool(x) == g.is_bool(y) => {
                let u = self.agree(
                    frame,
                    Agree::Branches,
                    i.span(),
                    &[(xu, then_span), (yu, else_span)],
                );
                Value::Num(g.select(c, x, y), u)
            }
            (Value::Tuple(x), Value::Tuple(y)) if x.len() == y.len() => {
                let mut items = Vec::new();
                for (&(p, pu), &(q, qu)) in x.iter().zip(&y) {
                    let u = self.agree(
                        frame,
                        Agree::Branches,
                        i.span(),
                        &[(pu, then_span), (qu, else_span)],
                    );
                    items.push((g.select(c, p, q), u));
                }
                Value::Tuple(items)
            }
            (Value::Error, _) | (_, Value::Error) => Value::Error,
            _ => {
                self.err(
                    file,
                    i.span(),
                    "the branches of this `if` give different kinds of values",
                    "both branches must give a number, or tuples of one length",
                );
                Value::Error
            }
        }
    }

    pub(crate) fn block(&mut self, g: &mut Graph, b: &'a syn::Block, frame: &mut Frame) -> Value {
        let file = frame.file;
        frame.locals.push(Vec::new());
        let mut result = None;
        let n = b.stmts.len();
        for (k, st) in b.stmts.iter().enumerate() {
            match st {
                Stmt::Local(l) => {
                    let Some(init) = &l.init else {
                        self.err(file, l.span(), "a `let` needs `= expression`", "here");
                        continue;
                    };
                    if let Some((_, d)) = &init.diverge {
                        self.err(
                            file,
                            d.span(),
                            "`let ... else` is not part of the spec language",
                            "here",
                        );
                    }
                    let v = self.expr(g, &init.expr, frame);
                    self.bind(g, &l.pat, v, At::from(&init.expr), frame);
                }
                Stmt::Expr(e, None) if k + 1 == n => result = Some(self.expr(g, e, frame)),
                Stmt::Expr(e, semi) => {
                    self.expr(g, e, frame);
                    let span = semi.map_or(e.span(), |s| s.span);
                    self.err(
                        file,
                        span,
                        "a statement has no effect in the spec language",
                        "only the last expression of a block gives its value; remove the `;`",
                    );
                }
                other => {
                    self.err(
                        file,
                        other.span(),
                        "only `let` and a final expression may appear in a block",
                        "here",
                    );
                }
            }
        }
        frame.locals.pop();
        match result {
            Some(v) => v,
            None => {
                self.err(
                    file,
                    b.span(),
                    "this block has no final expression",
                    "add the value as the last line, without `;`",
                );
                Value::Error
            }
        }
    }

    pub(crate) fn bind(
        &mut self,
        g: &mut Graph,
        pat: &'a Pat,
        v: Value,
        span: At<'a>,
        frame: &mut Frame,
    ) {
        let file = frame.file;
        let scope = frame.locals.len() - 1;
        match pat {
            Pat::Ident(pi) if pi.by_ref.is_none() && pi.subpat.is_none() => {
                let v = match v {
                    Value::Tuple(_) => {
                        self.err(
                            file,
                            span,
                            "this gives a tuple: bind it with `let (a, b) = ...;`",
                            "tuple",
                        );
                        Value::Error
                    }
                    v => v,
                };
                if let Value::Num(id, _) = v {
                    g.label(id, &pi.ident.to_string());
                }
                frame.locals[scope].push((pi.ident.to_string(), v));
            }
            Pat::Tuple(pt) => {
                let names: Vec<&Ident> = pt
                    .elems
                    .iter()
                    .filter_map(|p| match p {
                        Pat::Ident(pi) => Some(&pi.ident),
                        _ => None,
                    })
                    .collect();
                if names.len() != pt.elems.len() {
                    self.err(file, pt.span(), "only names can be destructured", "here");
                    return;
                }
                let vals: Vec<Value> = match v {
                    Value::Tuple(items) if items.len() == names.len() => {
                        items.into_iter().map(|(id, u)| Value::Num(id, u)).collect()
                    }
                    Value::Tuple(items) => {
                        self.err(
                            file,
                            span,
                            format!(
                                "this gives {} values, but {} names are bound",
                                items.len(),
                                names.len()
                            ),
                            "wrong number of values",
                        );
                        vec![Value::Error; names.len()]
                    }
                    Value::Num(..) | Value::Record(_) => {
                        self.err(file, span, "expected a tuple to destructure", "one value");
                        vec![Value::Error; names.len()]
                    }
                    Value::Error => vec![Value::Error; names.len()],
                };
                for (n, v) in names.into_iter().zip(vals) {
                    if let Value::Num(id, _) = v {
                        g.label(id, &n.to_string());
                    }
                    frame.locals[scope].push((n.to_string(), v));
                }
            }
            other => {
                self.err(
                    file,
                    other.span(),
                    "expected a name or a tuple of names",
                    "here",
                );
            }
        }
    }
}

/// Whether `e` is a number literal, which may carry a unit: `1000.0[N]`.
/// The unit literals (`2.0[kg]`) and the names an expression reads.
#[derive(Default)]
struct Reach {
    unit_literal: bool,
    names: Vec<String>,
}

impl<'ast> syn::visit::Visit<'ast> for Reach {
    fn visit_expr(&mut self, e: &'ast Expr) {
        match e {
            Expr::Index(ix) if literal_number(&ix.expr) => self.unit_literal = true,
            Expr::Path(p) => {
                if let Some(id) = p.path.get_ident() {
                    self.names.push(id.to_string());
                }
            }
            _ => {}
        }
        syn::visit::visit_expr(self, e);
    }
}

impl<'a> Lowerer<'a> {
    /// Whether `m`, or a file-level const or fn it reaches, annotates a unit.
    fn annotates(&self, m: &'a ModelItem) -> bool {
        use syn::visit::Visit;
        if m.decls.iter().any(|d| d.unit.is_some()) {
            return true;
        }
        let mut seen: HashSet<String> = HashSet::new();
        let mut reach = Reach::default();
        for d in &m.decls {
            if let Some(e) = &d.expr {
                reach.visit_expr(e);
            }
        }
        while let Some(name) = reach.names.pop() {
            if reach.unit_literal {
                return true;
            }
            if !seen.insert(name.clone()) {
                continue;
            }
            match self.globals.get(&name) {
                Some(Global::Const(_, d)) => {
                    if d.unit.is_some() {
                        return true;
                    }
                    if let Some(e) = &d.expr {
                        reach.visit_expr(e);
                    }
                }
                Some(Global::Fn(_, f)) => reach.visit_block(&f.body),
                Some(Global::Table(_, t)) if t.x.unit.is_some() || t.y.unit.is_some() => {
                    return true;
                }
                Some(Global::Table(..)) => {}
                None => {}
            }
        }
        reach.unit_literal
    }
}

fn literal_number(e: &Expr) -> bool {
    match e {
        Expr::Lit(l) => matches!(l.lit, Lit::Float(_) | Lit::Int(_)),
        Expr::Paren(p) => literal_number(&p.expr),
        _ => false,
    }
}
