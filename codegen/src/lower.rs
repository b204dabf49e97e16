//! Loading (`use`), checking (names, arity, `der`s, cycles, types) and lowering of a spec
//! into the expression DAG. `fn` calls are inlined here.
//!
//! Lowering never stops at the first error: an erroneous sub-expression becomes
//! [`Value::Error`], which propagates silently, so one mistake gives one message and
//! every independent mistake in the file is still reported.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use proc_macro2::{Span, TokenStream};
use syn::spanned::Spanned;
use syn::{BinOp, Expr, Ident, Lit, Pat, Stmt, UnOp};

use crate::ast::{parse_file, Decl, DeclKind, FnItem, Item, ModelItem};
use crate::builtins::{self, Call, UnitRule};
use crate::diag::{Diagnostic, FileId, Loc, SourceMap};
use crate::ir::{Graph, Id, Node, Op1, Op2};
use crate::units::{parse_unit, Dim, Ty, Unit};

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

/// A file after parsing.
pub struct ParsedFile {
    /// Its id in the source map.
    pub id: FileId,
    /// Its items.
    pub items: Vec<Item>,
    /// Files it `use`s (resolved).
    pub uses: Vec<FileId>,
}

/// Reads `root` and every file it `use`s (recursively).
pub fn load(
    root: &Path,
    map: &mut SourceMap,
    errors: &mut Vec<Diagnostic>,
) -> Result<Vec<ParsedFile>, String> {
    let canon = root
        .canonicalize()
        .map_err(|e| format!("cannot read `{}`: {e}", root.display()))?;
    let text = std::fs::read_to_string(&canon)
        .map_err(|e| format!("cannot read `{}`: {e}", root.display()))?;
    let mut files = Vec::new();
    let mut stack = Vec::new();
    load_text(canon, text, map, errors, &mut files, &mut stack);
    Ok(files)
}

/// Like [`load`], for text that is not (necessarily) on disk; `use` paths resolve
/// relative to `path`'s directory.
pub fn load_source(
    path: &Path,
    text: String,
    map: &mut SourceMap,
    errors: &mut Vec<Diagnostic>,
) -> Vec<ParsedFile> {
    let mut files = Vec::new();
    let mut stack = Vec::new();
    let p = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    load_text(p, text, map, errors, &mut files, &mut stack);
    files
}

fn load_text(
    path: PathBuf,
    text: String,
    map: &mut SourceMap,
    errors: &mut Vec<Diagnostic>,
    files: &mut Vec<ParsedFile>,
    stack: &mut Vec<(PathBuf, FileId)>,
) -> FileId {
    let id = map.add(path.clone(), text);
    stack.push((path.clone(), id));
    let text = map.file(id).text.clone();
    let (items, syntax) = match text.parse::<TokenStream>() {
        Ok(ts) => parse_file(ts),
        Err(e) => {
            let loc = Loc::of(map, id, e.span());
            errors.push(Diagnostic::new(
                loc,
                format!("cannot lex the file: {e}"),
                "here",
            ));
            (Vec::new(), Vec::new())
        }
    };
    for s in syntax {
        let loc = Loc::of(map, id, s.span);
        errors.push(Diagnostic::new(loc, s.message, "here"));
    }
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut uses = Vec::new();
    for item in &items {
        let lit = match item {
            Item::Use(lit) => lit,
            Item::Model(m) if m.template.is_some() => m.template.as_ref().expect("checked"),
            _ => continue,
        };
        let loc = Loc::of(map, id, lit.span());
        let target = dir.join(lit.value());
        let Ok(canon) = target.canonicalize() else {
            errors.push(
                Diagnostic::new(
                    loc,
                    format!("cannot find the file `{}` named by `use`", lit.value()),
                    "no such file",
                )
                .with_help(format!(
                    "paths are relative to the using file: looked for `{}`",
                    target.display()
                )),
            );
            continue;
        };
        if let Some(pos) = stack.iter().position(|(p, _)| *p == canon) {
            let chain: Vec<String> = stack[pos..]
                .iter()
                .map(|(_, f)| map.file(*f).display.clone())
                .chain(std::iter::once(map.file(stack[pos].1).display.clone()))
                .collect();
            errors.push(
                Diagnostic::new(
                    loc,
                    format!("`use` cycle: {}", chain.join(" -> ")),
                    "this `use` closes the cycle",
                )
                .with_help("move the shared items into a library file that both use"),
            );
            continue;
        }
        if let Some(f) = map.find(&canon) {
            uses.push(f);
            continue;
        }
        match std::fs::read_to_string(&canon) {
            Ok(t) => {
                let f = load_text(canon, t, map, errors, files, stack);
                uses.push(f);
            }
            Err(e) => errors.push(Diagnostic::new(
                loc,
                format!("cannot read `{}`: {e}", lit.value()),
                "here",
            )),
        }
    }
    stack.pop();
    files.push(ParsedFile { id, items, uses });
    id
}

/// The value of an expression during lowering.
#[derive(Clone, Debug)]
enum Value {
    /// A number (or condition) and its unit.
    Num(Id, Ty),
    Tuple(Vec<(Id, Ty)>),
    /// An error was already reported for this expression.
    Error,
}

#[derive(Clone, Copy)]
enum Global<'a> {
    Const(FileId, &'a Decl),
    Fn(FileId, &'a FnItem),
}

#[derive(Clone)]
enum Slot {
    Todo,
    Busy,
    Done(Value),
}

/// What a name means inside a model.
#[derive(Clone, Copy, Debug)]
enum Sym {
    Const(usize),
    Param(u32),
    Input(u32),
    State(u32),
    /// A `let` declaration (index into decls) and the element of a destructuring.
    Let(usize, usize),
}

impl Sym {
    fn what(&self) -> &'static str {
        match self {
            Sym::Const(_) => "a const",
            Sym::Param(_) => "a param",
            Sym::Input(_) => "an input",
            Sym::State(_) => "a state",
            Sym::Let(..) => "a let",
        }
    }
}

/// One lexical frame: where names resolve.
struct Frame {
    file: FileId,
    /// Block-local names (fn parameters, `let`s in blocks), innermost last.
    locals: Vec<Vec<(String, Value)>>,
    /// Whether model names are visible.
    in_model: bool,
    /// Whether the value must be a codegen-time constant (const, defaults).
    constant: bool,
    /// Whether this is a fn checked on its own (arguments are placeholders).
    fn_check: bool,
    /// For an inlined fn: its name and the call, named in unit errors found inside.
    call: Option<(String, Loc)>,
}

impl Frame {
    fn local(&self, name: &str) -> Option<Value> {
        self.locals
            .iter()
            .rev()
            .flat_map(|s| s.iter().rev())
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
    }
}

/// The lowering state of one compilation.
pub struct Lowerer<'a> {
    map: &'a SourceMap,
    /// Errors found.
    pub errors: Vec<Diagnostic>,
    globals: HashMap<String, Global<'a>>,
    /// Files visible from each file: itself and what it uses, transitively.
    visible: HashMap<FileId, HashSet<FileId>>,
    global_consts: HashMap<String, Slot>,
    fn_stack: Vec<String>,
    /// Scratch graph for codegen-time constants.
    cg: Graph,
    // Per-model state.
    model: Option<ModelScope<'a>>,
    /// For a variant (`model NAME = "body";`): the variant's file, whose fns and consts
    /// the body sees as well.
    pub extra_visible: Option<FileId>,
}

struct ModelScope<'a> {
    file: FileId,
    decls: &'a [Decl],
    syms: HashMap<String, Sym>,
    /// Units of the params, inputs and states (unknown when not annotated).
    leaf_units: HashMap<String, Ty>,
    slots: Vec<Slot>,
    let_stack: Vec<usize>,
}

impl<'a> Lowerer<'a> {
    /// Builds the global tables (file-level consts and fns) of the loaded files.
    pub fn new(map: &'a SourceMap, files: &'a [ParsedFile], errors: Vec<Diagnostic>) -> Self {
        let mut lw = Lowerer {
            map,
            errors,
            globals: HashMap::new(),
            visible: HashMap::new(),
            global_consts: HashMap::new(),
            fn_stack: Vec::new(),
            cg: Graph::new(true),
            model: None,
            extra_visible: None,
        };
        let mut first: HashMap<String, Loc> = HashMap::new();
        for f in files {
            for item in &f.items {
                let (name, g) = match item {
                    Item::Fn(fi) => (&fi.name, Global::Fn(f.id, fi)),
                    Item::Const(d) => (&d.names[0], Global::Const(f.id, d)),
                    _ => continue,
                };
                let loc = lw.loc(f.id, name.span());
                let s = name.to_string();
                if s == "t" {
                    lw.errors.push(Diagnostic::new(
                        loc,
                        "`t` is reserved for time",
                        "choose another name",
                    ));
                    continue;
                }
                if let Some(prev) = first.get(&s) {
                    let mut d =
                        Diagnostic::new(loc, format!("duplicate name `{s}`"), "defined again here");
                    if prev.file == loc.file {
                        d = d.with_label(*prev, "first defined here");
                    } else {
                        d = d
                            .with_help(format!("first defined in {}", map.file(prev.file).display));
                    }
                    lw.errors.push(d);
                    continue;
                }
                first.insert(s.clone(), loc);
                lw.globals.insert(s, g);
            }
        }
        let direct: HashMap<FileId, Vec<FileId>> =
            files.iter().map(|f| (f.id, f.uses.clone())).collect();
        for f in files {
            let mut seen = HashSet::new();
            let mut stack = vec![f.id];
            while let Some(x) = stack.pop() {
                if seen.insert(x) {
                    stack.extend(direct.get(&x).into_iter().flatten().copied());
                }
            }
            lw.visible.insert(f.id, seen);
        }
        lw
    }

    fn loc(&self, file: FileId, span: Span) -> Loc {
        Loc::of(self.map, file, span)
    }

    fn err(&mut self, file: FileId, span: Span, msg: impl Into<String>, label: impl Into<String>) {
        let loc = self.loc(file, span);
        self.errors.push(Diagnostic::new(loc, msg, label));
    }

    /// Checks every fn of `files` on its own, with placeholder arguments, so that errors
    /// in fns that no model calls are reported too.
    pub fn check_fns(&mut self, files: &'a [ParsedFile]) {
        for f in files {
            for item in &f.items {
                if let Item::Fn(fi) = item {
                    let mut g = Graph::new(true);
                    let args: Vec<Value> = (0..fi.params.len())
                        .map(|i| Value::Num(g.leaf(Node::Arg(i as u32)), Ty::Unknown))
                        .collect();
                    let saved = self.model.take();
                    self.inline_fn(&mut g, f.id, fi, args, true, None);
                    self.model = saved;
                }
            }
        }
    }

    /// Evaluates every file-level const, so errors in unused ones are reported.
    pub fn check_consts(&mut self) {
        let mut names: Vec<String> = self
            .globals
            .iter()
            .filter(|(_, g)| matches!(g, Global::Const(..)))
            .map(|(n, _)| n.clone())
            .collect();
        names.sort();
        for n in names {
            self.global_const(&n);
        }
    }

    fn global_const(&mut self, name: &str) -> Value {
        match self.global_consts.get(name) {
            Some(Slot::Done(v)) => return v.clone(),
            Some(Slot::Busy) => {
                if let Some(Global::Const(f, d)) = self.globals.get(name).copied() {
                    self.err(
                        f,
                        d.names[0].span(),
                        format!("const `{name}` depends on itself"),
                        "cyclic definition",
                    );
                }
                return Value::Error;
            }
            _ => {}
        }
        let Some(Global::Const(f, d)) = self.globals.get(name).copied() else {
            return Value::Error;
        };
        self.global_consts.insert(name.to_string(), Slot::Busy);
        let v = self.eval_const(f, d, false);
        let v = v.map_or(Value::Error, |(c, u)| Value::Num(self.cg.constant(c), u));
        self.global_consts
            .insert(name.to_string(), Slot::Done(v.clone()));
        v
    }

    /// Evaluates the codegen-time constant expression of `d` and checks it against the
    /// declared unit; `None` (after an error) otherwise.
    fn eval_const(&mut self, file: FileId, d: &'a Decl, in_model: bool) -> Option<(f64, Ty)> {
        let at = d.names[0].span();
        let expr = d.expr.as_ref()?;
        let mut frame = Frame {
            file,
            locals: vec![Vec::new()],
            in_model,
            constant: true,
            fn_check: false,
            call: None,
        };
        let mut cg = std::mem::take(&mut self.cg);
        let v = self.expr(&mut cg, expr, &mut frame);
        self.cg = cg;
        match v {
            Value::Num(id, u) => match self.cg.as_const(id) {
                Some(c) => Some((c, self.declared(file, d, u, expr.span()))),
                None => {
                    let span = if expr.span().source_text().is_none() {
                        at
                    } else {
                        expr.span()
                    };
                    self.err(
                        file,
                        span,
                        "expected a constant expression",
                        "depends on something known only at run time",
                    );
                    None
                }
            },
            Value::Tuple(_) => {
                self.err(
                    file,
                    expr.span(),
                    "expected a number, found a tuple",
                    "tuple",
                );
                None
            }
            Value::Error => None,
        }
    }

    /// Checks and lowers one model into `g` (`g.optimising()` selects folding).
    pub fn model(&mut self, file: FileId, m: &'a ModelItem, g: &mut Graph) -> Option<Lowered> {
        let n_err = self.errors.len();
        let mut syms: HashMap<String, Sym> = HashMap::new();
        let mut leaf_units: HashMap<String, Ty> = HashMap::new();
        let mut first: HashMap<String, Span> = HashMap::new();
        let (mut states, mut inputs, mut params, mut outputs) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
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
        self.model = Some(ModelScope {
            file,
            decls: &m.decls,
            syms,
            leaf_units,
            slots: vec![Slot::Todo; m.decls.len()],
            let_stack: Vec::new(),
        });
        // Constant values: param defaults, state initial values.
        let params: Vec<Var> = params
            .into_iter()
            .map(|(mut v, i)| {
                let d = &m.decls[i];
                v.value = self.eval_const(file, d, true).map_or(0.0, |c| c.0);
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
        // ders: exactly one per state.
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
                    let mut dg = Diagnostic::new(
                        loc,
                        format!("`der` of unknown state `{s}`"),
                        "not declared",
                    );
                    if let Some(c) = did_you_mean(&s, cands.iter().map(String::as_str)) {
                        dg = dg.with_help(format!("did you mean `{c}`?"));
                    }
                    self.errors.push(dg);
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
        let mut rhs = Vec::new();
        for (k, der) in ders.iter().enumerate() {
            let id = match der {
                Some((i, _)) => {
                    let d = &m.decls[*i];
                    let e = d.expr.as_ref().expect("der has expr");
                    let v = self.numeric(g, file, e);
                    if let Some((_, u)) = v {
                        self.declared(file, d, u, e.span());
                    }
                    if let (Some((_, u)), Some(su)) = (v, &m.decls[state_decl[k]].unit) {
                        self.der_unit(file, d, su, u, e.span());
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
                self.declared(file, d, u, e.span());
                id
            });
            output_ids.push(id.unwrap_or_else(|| g.constant(f64::NAN)));
            outputs.push(Var {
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
        Some(Lowered {
            name: m.name.to_string(),
            doc: m.doc.clone(),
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
    fn numeric(&mut self, g: &mut Graph, file: FileId, e: &'a Expr) -> Option<(Id, Ty)> {
        let mut frame = Frame {
            file,
            locals: vec![Vec::new()],
            in_model: true,
            constant: false,
            fn_check: false,
            call: None,
        };
        let v = self.expr(g, e, &mut frame);
        self.expect_num(g, file, e.span(), v)
    }

    fn expect_num(&mut self, g: &Graph, file: FileId, span: Span, v: Value) -> Option<(Id, Ty)> {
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
            Value::Error => None,
        }
    }

    fn expect_bool(&mut self, g: &Graph, file: FileId, span: Span, v: Value) -> Option<Id> {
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
            Value::Error => None,
        }
    }

    fn model_const(&mut self, i: usize) -> Value {
        let Some(ms) = self.model.as_mut() else {
            return Value::Error;
        };
        let (file, decls) = (ms.file, ms.decls);
        match std::mem::replace(&mut ms.slots[i], Slot::Busy) {
            Slot::Done(v) => {
                ms.slots[i] = Slot::Done(v.clone());
                return v;
            }
            Slot::Busy => {
                let name = &decls[i].names[0];
                self.err(
                    file,
                    name.span(),
                    format!("const `{name}` depends on itself"),
                    "cyclic definition",
                );
                return Value::Error;
            }
            Slot::Todo => {}
        }
        let d = &decls[i];
        let v = self.eval_const(file, d, true);
        let v = v.map_or(Value::Error, |(c, u)| Value::Num(self.cg.constant(c), u));
        if let Some(ms) = self.model.as_mut() {
            ms.slots[i] = Slot::Done(v.clone());
        }
        v
    }

    fn let_value(&mut self, g: &mut Graph, i: usize) -> Value {
        let Some(ms) = self.model.as_mut() else {
            return Value::Error;
        };
        let (file, decls) = (ms.file, ms.decls);
        match &ms.slots[i] {
            Slot::Done(v) => return v.clone(),
            Slot::Busy => {
                // A cycle: report it once, starting at the let declared first.
                let pos = ms.let_stack.iter().position(|&k| k == i).unwrap_or(0);
                let mut cyc: Vec<usize> = ms.let_stack[pos..].to_vec();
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
            (Value::Num(id, u), false) => Value::Num(*id, self.declared(file, d, *u, e.span())),
            _ => v,
        };
        if let Some(ms) = self.model.as_mut() {
            ms.let_stack.pop();
            ms.slots[i] = Slot::Done(v.clone());
        }
        v
    }

    fn names_in_scope(&self, frame: &Frame) -> Vec<String> {
        let mut v: Vec<String> = frame
            .locals
            .iter()
            .flatten()
            .map(|(n, _)| n.clone())
            .collect();
        if frame.in_model {
            if let Some(ms) = &self.model {
                v.extend(ms.syms.keys().cloned());
            }
        }
        v.extend(self.globals.keys().cloned());
        v.extend(builtins::CONSTS.iter().map(|(n, _)| n.to_string()));
        v.sort();
        v
    }

    fn name(&mut self, g: &mut Graph, ident: &Ident, frame: &mut Frame) -> Value {
        let s = ident.to_string();
        if let Some(v) = frame.local(&s) {
            return v;
        }
        if frame.in_model {
            if let Some(sym) = self.model.as_ref().and_then(|ms| ms.syms.get(&s).copied()) {
                let leaf = match sym {
                    Sym::Const(i) => {
                        let v = self.model_const(i);
                        return self.constant_into(g, v);
                    }
                    Sym::Let(i, k) => {
                        if frame.constant {
                            self.not_constant(frame, ident, sym);
                            return Value::Error;
                        }
                        return match self.let_value(g, i) {
                            Value::Tuple(items) => Value::Num(items[k].0, items[k].1),
                            v => v,
                        };
                    }
                    Sym::Param(i) => Node::Param(i),
                    Sym::Input(i) => Node::Input(i),
                    Sym::State(i) => Node::State(i),
                };
                if frame.constant {
                    self.not_constant(frame, ident, sym);
                    return Value::Error;
                }
                let u = self
                    .model
                    .as_ref()
                    .and_then(|ms| ms.leaf_units.get(&s).copied());
                return Value::Num(g.leaf(leaf), u.unwrap_or(Ty::Unknown));
            }
        }
        if let Some(gl) = self.globals.get(&s).copied() {
            if let Global::Const(f, _) = gl {
                if !self.is_visible(frame.file, f) {
                    self.not_visible(frame.file, ident, f);
                    return Value::Error;
                }
                let v = self.global_const(&s);
                return self.constant_into(g, v);
            }
            self.err(
                frame.file,
                ident.span(),
                format!("`{s}` is a fn, not a value"),
                "call it: `name(args)`",
            );
            return Value::Error;
        }
        if let Some((_, c)) = builtins::CONSTS.iter().find(|(n, _)| *n == s) {
            return Value::Num(g.constant(*c), Ty::Dim(Dim::ONE));
        }
        if s == "t" {
            if frame.constant {
                self.err(
                    frame.file,
                    ident.span(),
                    "expected a constant expression, found time `t`",
                    "known only at run time",
                );
                return Value::Error;
            }
            if !frame.in_model {
                self.err(
                    frame.file,
                    ident.span(),
                    "a fn cannot read time `t`",
                    "pass it as an argument",
                );
                return Value::Error;
            }
            return Value::Num(g.leaf(Node::Time), Ty::Dim(Dim::SECOND));
        }
        let cands = self.names_in_scope(frame);
        let loc = self.loc(frame.file, ident.span());
        let mut d = Diagnostic::new(
            loc,
            format!("unknown name `{s}`"),
            "not found in this scope",
        );
        if let Some(c) = did_you_mean(&s, cands.iter().map(String::as_str)) {
            d = d.with_help(format!("did you mean `{c}`?"));
        }
        self.errors.push(d);
        Value::Error
    }

    /// Moves a constant of the scratch graph into `g`.
    fn constant_into(&self, g: &mut Graph, v: Value) -> Value {
        match v {
            Value::Num(id, u) => match self.cg.as_const(id) {
                Some(c) => Value::Num(g.constant(c), u),
                None => Value::Error,
            },
            other => other,
        }
    }

    fn not_constant(&mut self, frame: &Frame, ident: &Ident, sym: Sym) {
        self.err(
            frame.file,
            ident.span(),
            format!(
                "expected a constant expression, but `{ident}` is {}",
                sym.what()
            ),
            "known only at run time",
        );
    }

    fn is_visible(&self, from: FileId, to: FileId) -> bool {
        let sees = |f: FileId| self.visible.get(&f).is_some_and(|s| s.contains(&to));
        sees(from) || self.extra_visible.is_some_and(sees)
    }

    fn not_visible(&mut self, from: FileId, ident: &Ident, to: FileId) {
        let path = self.map.file(to).display.clone();
        let loc = self.loc(from, ident.span());
        self.errors.push(
            Diagnostic::new(
                loc,
                format!("`{ident}` is defined in {path}, which this file does not `use`"),
                "not imported",
            )
            .with_help(format!("add `use \"{path}\";` (relative to this file)")),
        );
    }

    fn expr(&mut self, g: &mut Graph, e: &'a Expr, frame: &mut Frame) -> Value {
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
                    UnOp::Neg(_) => match self.expect_num(g, file, u.expr.span(), v) {
                        Some((id, t)) => Value::Num(g.neg(id), t),
                        None => Value::Error,
                    },
                    UnOp::Not(_) => match self.expect_bool(g, file, u.expr.span(), v) {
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
                    match self.expect_num(g, file, el.span(), v) {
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

    fn binary(&mut self, g: &mut Graph, b: &'a syn::ExprBinary, frame: &mut Frame) -> Value {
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
            let l = self.expect_bool(g, file, b.left.span(), l);
            let r = self.expect_bool(g, file, b.right.span(), r);
            return match (l, r) {
                (Some(l), Some(r)) => Value::Num(g.bin(op, l, r), Ty::Lit),
                _ => Value::Error,
            };
        }
        let l = self.expect_num(g, file, b.left.span(), l);
        let r = self.expect_num(g, file, b.right.span(), r);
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
                    &[(lu, b.left.span()), (ru, b.right.span())],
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

    /// The common unit of values that must agree (operands of `+`, `-`, comparisons,
    /// `min`, `max`, branches); on a mismatch, an error showing each operand and unit.
    fn agree(&mut self, frame: &Frame, what: Agree, at: Span, ops: &[(Ty, Span)]) -> Ty {
        let mut acc = Ty::Lit;
        let mut first: Option<(Dim, Span)> = None;
        for &(u, span) in ops {
            match Ty::unify(acc, u) {
                Ok(t) => {
                    acc = t;
                    if let (None, Ty::Dim(d)) = (first, u) {
                        first = Some((d, span));
                    }
                }
                Err((had, got)) => {
                    let (_, fspan) = first.unwrap_or((had, at));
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
    fn unit_help(&self, frame: &Frame, base: &str) -> String {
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
    fn pure_arg(&mut self, frame: &Frame, name: &str, u: Ty, span: Span) {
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
    fn declared(&mut self, file: FileId, d: &Decl, got: Ty, span: Span) -> Ty {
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
    fn builtin_unit(
        &mut self,
        g: &Graph,
        name: &str,
        call: Call,
        units: &[(Ty, Span)],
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
                        dg.help =
                            Some(self.unit_help(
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
    fn powi_unit(&self, g: &Graph, u0: Ty, args: &[(&'a Expr, Value)]) -> Ty {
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
    fn der_unit(&mut self, file: FileId, d: &Decl, state: &Unit, got: Ty, span: Span) {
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

    fn if_expr(&mut self, g: &mut Graph, i: &'a syn::ExprIf, frame: &mut Frame) -> Value {
        let file = frame.file;
        let c = self.expr(g, &i.cond, frame);
        let c = self.expect_bool(g, file, i.cond.span(), c);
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
        let then_span = i.then_branch.span();
        let else_span = else_e.span();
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

    fn block(&mut self, g: &mut Graph, b: &'a syn::Block, frame: &mut Frame) -> Value {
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
                    self.bind(&l.pat, v, init.expr.span(), frame);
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

    fn bind(&mut self, pat: &'a Pat, v: Value, span: Span, frame: &mut Frame) {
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
                    Value::Num(..) => {
                        self.err(file, span, "expected a tuple to destructure", "one value");
                        vec![Value::Error; names.len()]
                    }
                    Value::Error => vec![Value::Error; names.len()],
                };
                for (n, v) in names.into_iter().zip(vals) {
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

    fn call(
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
                self.err(
                    file,
                    name.span(),
                    format!(
                        "`{s}` takes {arity} argument{}, but {} {} given",
                        if arity == 1 { "" } else { "s" },
                        args.len(),
                        if args.len() == 1 { "was" } else { "were" }
                    ),
                    "wrong number of arguments",
                );
                return Value::Error;
            }
            let mut ids = Vec::new();
            let mut units = Vec::new();
            let mut bad = false;
            for (k, (e, v)) in args.iter().enumerate() {
                if builtin == Call::Powi && k == 1 {
                    ids.push(None);
                    units.push((Ty::Lit, e.span()));
                    continue;
                }
                match self.expect_num(g, file, e.span(), v.clone()) {
                    Some((id, u)) => {
                        ids.push(Some(id));
                        units.push((u, e.span()));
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
                    let loc = self.loc(file, name.span());
                    self.errors.push(
                        Diagnostic::new(
                            loc,
                            format!(
                                "`{s}` takes {} argument{}, but {} {} given",
                                fi.params.len(),
                                if fi.params.len() == 1 { "" } else { "s" },
                                args.len(),
                                if args.len() == 1 { "was" } else { "were" }
                            ),
                            "wrong number of arguments",
                        )
                        .with_help(format!(
                            "`{s}({})`",
                            fi.params
                                .iter()
                                .map(|p| p.to_string())
                                .collect::<Vec<_>>()
                                .join(", ")
                        )),
                    );
                    return Value::Error;
                }
                let mut vals = Vec::new();
                for (e, v) in args {
                    match self.expect_num(g, file, e.span(), v) {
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
                self.inline_fn(g, f, fi, vals, frame.fn_check, call)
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
                            .filter(|(_, g)| matches!(g, Global::Fn(..)))
                            .map(|(n, _)| n.clone()),
                    )
                    .collect();
                let loc = self.loc(file, name.span());
                let mut d = Diagnostic::new(
                    loc,
                    format!("unknown function `{s}`"),
                    "not a builtin or fn",
                );
                if let Some(c) = did_you_mean(&s, cands.iter().map(String::as_str)) {
                    d = d.with_help(format!("did you mean `{c}`?"));
                }
                self.errors.push(d);
                Value::Error
            }
        }
    }

    fn inline_fn(
        &mut self,
        g: &mut Graph,
        file: FileId,
        fi: &'a FnItem,
        args: Vec<Value>,
        fn_check: bool,
        call: Option<(String, Loc)>,
    ) -> Value {
        let name = fi.name.to_string();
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
}

/// What kind of agreement a unit mismatch broke, for the message.
#[derive(Clone, Copy)]
enum Agree<'s> {
    Add,
    Sub,
    Compare,
    Call(&'s str),
    Branches,
}

/// Whether `e` is a number literal, which may carry a unit: `1000.0[N]`.
fn literal_number(e: &Expr) -> bool {
    match e {
        Expr::Lit(l) => matches!(l.lit, Lit::Float(_) | Lit::Int(_)),
        Expr::Paren(p) => literal_number(&p.expr),
        _ => false,
    }
}

/// The closest candidate to `name`, when one is close enough to be a likely typo.
pub fn did_you_mean<'c>(name: &str, cands: impl Iterator<Item = &'c str>) -> Option<&'c str> {
    // Edit distance first; among equals, the one sharing the longest prefix (Jaro-Winkler),
    // then alphabetical for determinism.
    let mut best: Option<(usize, f64, &str)> = None;
    for c in cands {
        if c == name {
            continue;
        }
        let d = strsim::damerau_levenshtein(name, c);
        let limit = (name.chars().count().max(c.chars().count()) / 3).max(1);
        if d > limit {
            continue;
        }
        let jw = strsim::jaro_winkler(name, c);
        let better = match best {
            None => true,
            Some((bd, bj, bc)) => d < bd || (d == bd && (jw > bj || (jw == bj && c < bc))),
        };
        if better {
            best = Some((d, jw, c));
        }
    }
    best.map(|(_, _, c)| c)
}
