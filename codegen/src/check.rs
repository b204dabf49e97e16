//! The checks of a model's declarations that need no expression lowered: one name per
//! item, exactly one `der` per state (and none of anything else), `let` cycles, and
//! every `fn` body checked once on its own (so a fn that no model calls is checked
//! too, and a fn with errors is not lowered again at each call).

use std::collections::HashMap;

use proc_macro2::Span;
use syn::spanned::Spanned;

use crate::ast::{Bound, Decl, DeclKind, FnItem, Item, ModelItem};
use crate::diag::{Diagnostic, FileId};
use crate::ir::{Graph, Node};
use crate::load::ParsedFile;
use crate::lower::{Lowerer, Var};
use crate::scope::{Sym, Value};
use crate::units::Ty;

/// The symbol table of a model and its variables, in declaration order.
pub(crate) struct Declared {
    /// What each name means.
    pub(crate) syms: HashMap<String, Sym>,
    /// Units of the params, inputs and states (unknown when not annotated).
    pub(crate) leaf_units: HashMap<String, Ty>,
    /// States and the index of their declaration.
    pub(crate) states: Vec<(Var, usize)>,
    /// Inputs.
    pub(crate) inputs: Vec<Var>,
    /// Parameters and the index of their declaration.
    pub(crate) params: Vec<(Var, usize)>,
    /// The declaration index of each state.
    pub(crate) state_decl: Vec<usize>,
}

impl<'a> Lowerer<'a> {
    /// Checks every fn of `files` on its own, with placeholder arguments, so that errors
    /// in fns that no model calls are reported too; a fn with errors is remembered, and
    /// its calls are not lowered again.
    pub fn check_fns(&mut self, files: &'a [ParsedFile]) {
        for f in files {
            for item in &f.items {
                if let Item::Fn(fi) = item {
                    let mut g = Graph::new(true);
                    let args: Vec<Value> = (0..fi.params.len())
                        .map(|i| Value::Num(g.leaf(Node::Arg(i as u32)), Ty::Unknown))
                        .collect();
                    let saved = self.model.take();
                    let before = self.errors.len();
                    self.inline_fn(&mut g, f.id, fi, args, true, None);
                    if self.errors.len() > before {
                        self.bad_fns.insert(fi.name.to_string());
                    }
                    self.model = saved;
                }
            }
        }
    }

    /// The symbol table of model `m`: duplicate names (and outputs), `t` redeclared and
    /// malformed `let`s are reported.
    pub(crate) fn declare(&mut self, file: FileId, m: &'a ModelItem) -> Declared {
        let mut syms: HashMap<String, Sym> = HashMap::new();
        let mut leaf_units: HashMap<String, Ty> = HashMap::new();
        let mut first: HashMap<String, Span> = HashMap::new();
        let (mut states, mut inputs, mut params) = (Vec::new(), Vec::new(), Vec::new());
        let mut state_decl: Vec<usize> = Vec::new();
        let mut output_first: HashMap<String, Span> = HashMap::new();
        for (i, d) in m.decls.iter().enumerate() {
            if matches!(d.kind, DeclKind::Der) {
                continue;
            }
            for (k, name) in d.names.iter().enumerate() {
                let s = name.to_string();
                if d.kind == DeclKind::Output {
                    if let Some(prev) = output_first.get(&s) {
                        let ploc = self.loc(file, *prev);
                        let loc = self.loc(file, name.span());
                        self.errors.push(
                            Diagnostic::new(
                                loc,
                                format!("duplicate output `{s}`"),
                                "defined again here",
                            )
                            .with_label(ploc, "first defined here"),
                        );
                    } else {
                        output_first.insert(s.clone(), name.span());
                    }
                    continue;
                }
                if s == "t" {
                    self.err(
                        file,
                        name.span(),
                        "`t` is reserved for time",
                        "choose another name",
                    );
                    continue;
                }
                if let Some(prev) = first.get(&s) {
                    let ploc = self.loc(file, *prev);
                    let loc = self.loc(file, name.span());
                    self.errors.push(
                        Diagnostic::new(loc, format!("duplicate name `{s}`"), "defined again here")
                            .with_label(ploc, "first defined here"),
                    );
                    continue;
                }
                first.insert(s.clone(), name.span());
                let sym = match d.kind {
                    DeclKind::Const => Sym::Const(i),
                    DeclKind::Param => Sym::Param(params.len() as u32),
                    DeclKind::Input => Sym::Input(inputs.len() as u32),
                    DeclKind::State => Sym::State(states.len() as u32),
                    DeclKind::Let => Sym::Let(i, k),
                    DeclKind::Der | DeclKind::Output => unreachable!(),
                };
                let var = Var {
                    bound: None,
                    name: s.clone(),
                    unit: d.unit.as_ref().map(|u| u.text.clone()).unwrap_or_default(),
                    doc: d.doc.clone(),
                    value: 0.0,
                };
                match d.kind {
                    DeclKind::Param => params.push((var, i)),
                    DeclKind::Input => inputs.push(var),
                    DeclKind::State => {
                        states.push((var, i));
                        state_decl.push(i);
                    }
                    _ => {}
                }
                leaf_units.insert(
                    s.clone(),
                    d.unit.as_ref().map_or(Ty::Unknown, |u| Ty::Dim(u.dim)),
                );
                syms.insert(s, sym);
            }
            if d.kind == DeclKind::Let && !d.tuple && d.names.len() != 1 {
                self.err(file, d.kw_span, "a `let` names one value", "here");
            }
        }
        Declared {
            syms,
            leaf_units,
            states,
            inputs,
            params,
            state_decl,
        }
    }

    /// The `der` of each state (declaration index and name span); a state without one,
    /// a second `der`, and a `der` of a non-state are reported.
    pub(crate) fn check_ders(
        &mut self,
        file: FileId,
        m: &'a ModelItem,
        states: &[Var],
        state_decl: &[usize],
    ) -> Vec<Option<(usize, Span)>> {
        let mut ders: Vec<Option<(usize, Span)>> = vec![None; states.len()];
        for (i, d) in m.decls.iter().enumerate() {
            if d.kind != DeclKind::Der {
                continue;
            }
            let name = &d.names[0];
            let s = name.to_string();
            let sym = self.model.as_ref().and_then(|ms| ms.syms.get(&s).copied());
            match sym {
                Some(Sym::State(k)) => {
                    let k = k as usize;
                    if let Some((_, prev)) = ders[k] {
                        let ploc = self.loc(file, prev);
                        let loc = self.loc(file, name.span());
                        self.errors.push(
                            Diagnostic::new(
                                loc,
                                format!("second `der` for state `{s}`"),
                                "second `der`",
                            )
                            .with_label(ploc, "first `der` here")
                            .with_help("each state has exactly one `der`: remove one"),
                        );
                    } else {
                        ders[k] = Some((i, name.span()));
                    }
                }
                Some(other) => {
                    let loc = self.loc(file, name.span());
                    self.errors.push(
                        Diagnostic::new(
                            loc,
                            format!("`der` of `{s}`, which is {}, not a state", other.what()),
                            "not a state",
                        )
                        .with_help(format!("declare it with `state {s} = ...;`")),
                    );
                }
                None => {
                    let cands = states.iter().map(|v| v.name.clone()).collect::<Vec<_>>();
                    let loc = self.loc(file, name.span());
                    self.errors.push(
                        Diagnostic::new(
                            loc,
                            format!("`der` of unknown state `{s}`"),
                            "not declared",
                        )
                        .suggest(&s, cands.iter().map(String::as_str)),
                    );
                }
            }
        }
        for (k, v) in states.iter().enumerate() {
            if ders[k].is_none() {
                let d = &m.decls[state_decl[k]];
                self.err(
                    file,
                    d.names[0].span(),
                    format!("state `{}` has no `der`", v.name),
                    "declared here",
                );
                if let Some(last) = self.errors.last_mut() {
                    last.help = Some(format!("add `der {} = ...;`", v.name));
                }
            }
        }
        ders
    }

    /// Reports the cycle of `let`s that `stack` closes at `i`, once, starting at the
    /// `let` declared first.
    pub(crate) fn cyclic_lets(&mut self, file: FileId, decls: &[Decl], stack: &[usize], i: usize) {
        let pos = stack.iter().position(|&k| k == i).unwrap_or(0);
        let mut cyc: Vec<usize> = stack[pos..].to_vec();
        let start = (0..cyc.len()).min_by_key(|&k| cyc[k]).unwrap_or(0);
        cyc.rotate_left(start);
        let names: Vec<String> = cyc
            .iter()
            .chain(std::iter::once(&cyc[0]))
            .map(|&k| decls[k].names[0].to_string())
            .collect();
        let span = decls[cyc[0]].names[0].span();
        let loc = self.loc(file, span);
        self.errors.push(
            Diagnostic::new(
                loc,
                format!("cyclic `let`s: {}", names.join(" -> ")),
                "this `let` depends on itself",
            )
            .with_help("a `let` may not use itself, directly or through other `let`s"),
        );
    }

    /// "`f` takes 2 arguments, but 3 were given", with the fn's signature as help.
    pub(crate) fn arity_error(
        &mut self,
        file: FileId,
        name: &syn::Ident,
        arity: usize,
        given: usize,
        fi: Option<&FnItem>,
    ) {
        let loc = self.loc(file, name.span());
        let mut d = Diagnostic::new(
            loc,
            format!(
                "`{name}` takes {arity} argument{}, but {given} {} given",
                if arity == 1 { "" } else { "s" },
                if given == 1 { "was" } else { "were" }
            ),
            "wrong number of arguments",
        );
        if let Some(fi) = fi {
            let params: Vec<String> = fi.params.iter().map(|p| p.to_string()).collect();
            d = d.with_help(format!("`{name}({})`", params.join(", ")));
        }
        self.errors.push(d);
    }

    /// Reports a fn parameter named twice.
    pub(crate) fn check_params(&mut self, file: FileId, fi: &FnItem) {
        let mut seen: HashMap<String, Span> = HashMap::new();
        for p in &fi.params {
            if let Some(prev) = seen.insert(p.to_string(), p.span()) {
                let ploc = self.loc(file, prev);
                let loc = self.loc(file, p.span());
                self.errors.push(
                    Diagnostic::new(
                        loc,
                        format!("duplicate parameter `{p}`"),
                        "defined again here",
                    )
                    .with_label(ploc, "first defined here"),
                );
            }
        }
    }

    /// The value a fn gives, checked against its declared results (one value, or a
    /// tuple of `-> (a, b)`'s length).
    pub(crate) fn check_results(&mut self, file: FileId, fi: &FnItem, v: Value) -> Value {
        let name = fi.name.to_string();
        match (&v, &fi.rets) {
            (Value::Tuple(items), Some(rets)) if items.len() != rets.len() => {
                self.err(
                    file,
                    fi.body.span(),
                    format!(
                        "`{name}` declares {} results but gives {}",
                        rets.len(),
                        items.len()
                    ),
                    "wrong number of results",
                );
                Value::Error
            }
            (Value::Num(..), Some(_)) => {
                self.err(
                    file,
                    fi.name.span(),
                    format!("`{name}` declares a tuple result but gives one value"),
                    "here",
                );
                Value::Error
            }
            (Value::Tuple(_), None) => {
                self.err(
                    file,
                    fi.name.span(),
                    format!("`{name}` gives a tuple: declare its results with `-> (a, b)`"),
                    "here",
                );
                Value::Error
            }
            _ => v,
        }
    }

    /// A parameter's default must lie inside its bounds.
    pub(crate) fn check_default(&mut self, file: FileId, d: &Decl, b: &Bound, value: f64) {
        let interval = b.interval;
        if interval.contains(value) {
            return;
        }
        let at = d.expr.as_ref().map_or(d.names[0].span(), |e| e.span());
        let loc = self.loc(file, at);
        let bloc = self.loc(file, b.span);
        self.errors.push(
            Diagnostic::new(
                loc,
                format!(
                    "the default {value} of `{}` is outside its bounds {interval}",
                    d.names[0]
                ),
                "outside the bounds",
            )
            .with_label(bloc, "the bounds")
            .with_help("move the default inside, or widen the bounds"),
        );
    }
}
