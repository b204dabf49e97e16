//! Lowering of calls: builtin functions, spec `fn`s inlined at their call sites (with
//! their own frame and unit checks of arguments and results), and record fields. Part
//! of [`crate::lower`]'s `Lowerer`.

use syn::spanned::Spanned;
use syn::{Expr, Ident};

use crate::ast::FnItem;
use crate::builtins::{self, Call};
use crate::diag::{At, Diagnostic, FileId, Loc};
use crate::ir::Node;
use crate::ir::{Graph, Op2};
use crate::lower::Lowerer;
use crate::scope::{Frame, Global, Sym, Value};
use crate::units::Ty;

impl<'a> Lowerer<'a> {
    pub(crate) fn call(
        &mut self,
        g: &mut Graph,
        name: &Ident,
        args: Vec<(&'a Expr, Value)>,
        frame: &mut Frame,
    ) -> Value {
        let file = frame.file;
        let s = name.to_string();
        if let Some((builtin, arity)) = builtins::lookup(&s) {
            if args.len() != arity {
                self.arity_error(file, name, arity, args.len(), None);
                return Value::Error;
            }
            let mut ids = Vec::new();
            let mut units = Vec::new();
            let mut bad = false;
            for (k, (e, v)) in args.iter().enumerate() {
                if builtin == Call::Powi && k == 1 {
                    ids.push(None);
                    units.push((Ty::Lit, At::from(*e)));
                    continue;
                }
                match self.expect_num(g, file, *e, v.clone()) {
                    Some((id, u)) => {
                        ids.push(Some(id));
                        units.push((u, At::from(*e)));
                    }
                    None => bad = true,
                }
            }
            if bad {
                return Value::Error;
            }
            let a = |k: usize| ids[k].expect("numeric argument");
            let unit = self.builtin_unit(g, &s, builtin, &units, &ids, &args, name.span(), frame);
            let v = match builtin {
                Call::Un(op) => g.un(op, a(0)),
                Call::Bin(op) => g.bin(op, a(0), a(1)),
                Call::Clamp => {
                    // min(max(x, lo), hi): never panics, unlike f64::clamp with lo > hi.
                    let m = g.bin(Op2::Max, a(0), a(1));
                    g.bin(Op2::Min, m, a(2))
                }
                Call::Powi => {
                    let (e, v) = &args[1];
                    let n = match v {
                        Value::Num(id, _) => g.const_value(*id),
                        _ => return Value::Error,
                    };
                    match n {
                        Some(n) if n.fract() == 0.0 && n.abs() <= 1024.0 => g.powi(a(0), n as i32),
                        _ if frame.fn_check => return Value::Error,
                        _ => {
                            self.err(
                                file,
                                e.span(),
                                "`powi` needs an integer constant exponent",
                                "not an integer constant",
                            );
                            if let Some(d) = self.errors.last_mut() {
                                d.help = Some("use `pow(x, y)` for a real exponent".into());
                            }
                            return Value::Error;
                        }
                    }
                }
            };
            return Value::Num(v, unit);
        }
        match self.globals.get(&s).copied() {
            Some(Global::Fn(f, fi)) => {
                if !self.is_visible(file, f) {
                    self.not_visible(file, name, f);
                    return Value::Error;
                }
                if args.len() != fi.params.len() {
                    self.arity_error(file, name, fi.params.len(), args.len(), Some(fi));
                    return Value::Error;
                }
                let mut vals = Vec::new();
                for (e, v) in args {
                    // A record passes through whole: the fn reads its fields.
                    if let Value::Record(r) = v {
                        vals.push(Value::Record(r));
                        continue;
                    }
                    match self.expect_num(g, file, e, v) {
                        Some((id, u)) => vals.push(Value::Num(id, u)),
                        None => return Value::Error,
                    }
                }
                let call = Some((s.clone(), self.loc(file, name.span())));
                if self.fn_stack.contains(&s) {
                    self.err(
                        file,
                        name.span(),
                        format!("recursive call of `{s}`"),
                        "fns are inlined, so they cannot call themselves",
                    );
                    return Value::Error;
                }
                if self.bad_fns.contains(&s) {
                    // Its body's errors were reported when it was checked on its own.
                    return Value::Error;
                }
                self.inline_fn(g, f, fi, vals, frame.fn_check, call)
            }
            Some(Global::Table(f, ti)) => {
                if !self.is_visible(file, f) {
                    self.not_visible(file, name, f);
                    return Value::Error;
                }
                self.call_table(g, name, ti, args, frame)
            }
            Some(Global::Const(..)) => {
                self.err(
                    file,
                    name.span(),
                    format!("`{s}` is a const, not a fn"),
                    "not callable",
                );
                Value::Error
            }
            None => {
                let cands: Vec<String> = builtins::call_names()
                    .into_iter()
                    .map(str::to_string)
                    .chain(
                        self.globals
                            .iter()
                            .filter(|(_, g)| matches!(g, Global::Fn(..) | Global::Table(..)))
                            .map(|(n, _)| n.clone()),
                    )
                    .collect();
                let loc = self.loc(file, name.span());
                self.errors.push(
                    Diagnostic::new(
                        loc,
                        format!("unknown function `{s}`"),
                        "not a builtin or fn",
                    )
                    .suggest(&s, cands.iter().map(String::as_str)),
                );
                Value::Error
            }
        }
    }

    /// `record.FIELD`: the param `record_FIELD` of a parameter record.
    pub(crate) fn field(
        &mut self,
        g: &mut Graph,
        f: &'a syn::ExprField,
        frame: &mut Frame,
    ) -> Value {
        let file = frame.file;
        let base = self.expr(g, &f.base, frame);
        let syn::Member::Named(member) = &f.member else {
            self.err(
                file,
                f.member.span(),
                "a record's fields have names",
                "not a field name",
            );
            return Value::Error;
        };
        let k = member.to_string();
        match base {
            Value::Record(r) => {
                let found = self.model.as_ref().and_then(|ms| {
                    let fields = ms.records.get(&r)?;
                    if !fields.contains(&k) {
                        return None;
                    }
                    let name = format!("{r}_{k}");
                    let sym = ms.syms.get(&name).copied()?;
                    let u = ms.leaf_units.get(&name).copied().unwrap_or(Ty::Unknown);
                    Some((sym, u))
                });
                match found {
                    Some((Sym::Param(i), u)) => Value::Num(g.leaf(Node::Param(i)), u),
                    // A baked field: a constant now.
                    Some((Sym::Const(i), _)) => {
                        let v = self.model_const(i);
                        self.constant_into(g, v)
                    }
                    _ => {
                        let fields: Vec<String> = self
                            .model
                            .as_ref()
                            .and_then(|ms| ms.records.get(&r).cloned())
                            .unwrap_or_default();
                        let loc = self.loc(file, member.span());
                        let mut d = Diagnostic::new(
                            loc,
                            format!("the parameter record `{r}` has no field `{k}`"),
                            "no such field",
                        )
                        .suggest(&k, fields.iter().map(String::as_str));
                        if frame.call.is_some() {
                            d = d.with_help(
                                self.unit_help(frame, "the record is an argument of this fn"),
                            );
                        }
                        self.errors.push(d);
                        Value::Error
                    }
                }
            }
            // A fn checked on its own has placeholder arguments: any field reads.
            Value::Num(..) if frame.fn_check => {
                Value::Num(g.leaf(Node::Arg(u32::MAX)), Ty::Unknown)
            }
            Value::Error => Value::Error,
            _ => {
                self.err(
                    file,
                    f.span(),
                    format!("`.{k}` reads a field of a parameter record, and this is not one"),
                    "not a record",
                );
                Value::Error
            }
        }
    }

    pub(crate) fn inline_fn(
        &mut self,
        g: &mut Graph,
        file: FileId,
        fi: &'a FnItem,
        args: Vec<Value>,
        fn_check: bool,
        call: Option<(String, Loc)>,
    ) -> Value {
        let name = fi.name.to_string();
        self.check_params(file, fi);
        self.fn_stack.push(name.clone());
        let mut frame = Frame {
            file,
            locals: vec![fi.params.iter().map(|p| p.to_string()).zip(args).collect()],
            in_model: false,
            constant: false,
            fn_check,
            call,
        };
        let v = self.block(g, &fi.body, &mut frame);
        self.fn_stack.pop();
        self.check_results(file, fi, v)
    }
}
