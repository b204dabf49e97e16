//! Symbol tables and name resolution: what a name means at a place in a spec.
//!
//! Names resolve innermost first: block locals and fn parameters, then the model's own
//! items (states, inputs, params, consts, lets), then the file-level consts and fns of
//! this file and of the files it `use`s (transitively; a variant's body also sees its
//! variant file), then the builtin constants (`PI`), then time `t`. [`Resolution`] is the
//! one answer every lookup gives.

use std::collections::{HashMap, HashSet};

use syn::Ident;

use crate::ast::{Decl, FnItem, Item};
use crate::builtins;
use crate::diag::{Diagnostic, FileId, Loc, SourceMap};
use crate::ir::{Graph, Id, Node};
use crate::load::ParsedFile;
use crate::lower::Lowerer;
use crate::units::{Dim, Ty};

/// The value of an expression during lowering.
#[derive(Clone, Debug)]
pub(crate) enum Value {
    /// A number (or condition) and its unit.
    Num(Id, Ty),
    Tuple(Vec<(Id, Ty)>),
    /// A parameter record of the model (`param NAME: SET;`), by name: its fields are the
    /// params `NAME_FIELD`, read as `NAME.FIELD`.
    Record(String),
    /// An error was already reported for this expression.
    Error,
}

/// A file-level item.
#[derive(Clone, Copy)]
pub(crate) enum Global<'a> {
    Const(FileId, &'a Decl),
    Fn(FileId, &'a FnItem),
    Table(FileId, &'a crate::ast::TableItem),
}

/// The state of a lazily evaluated declaration (cycle detection).
#[derive(Clone)]
pub(crate) enum Slot {
    Todo,
    Busy,
    Done(Value),
}

/// What a name means inside a model.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Sym {
    Const(usize),
    Param(u32),
    Input(u32),
    State(u32),
    /// A `let` declaration (index into decls) and the element of a destructuring.
    Let(usize, usize),
}

impl Sym {
    pub(crate) fn what(&self) -> &'static str {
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
pub(crate) struct Frame {
    pub(crate) file: FileId,
    /// Block-local names (fn parameters, `let`s in blocks), innermost last.
    pub(crate) locals: Vec<Vec<(String, Value)>>,
    /// Whether model names are visible.
    pub(crate) in_model: bool,
    /// Whether the value must be a codegen-time constant (const, defaults).
    pub(crate) constant: bool,
    /// Whether this is a fn checked on its own (arguments are placeholders).
    pub(crate) fn_check: bool,
    /// For an inlined fn: its name and the call, named in unit errors found inside.
    pub(crate) call: Option<(String, Loc)>,
}

impl Frame {
    pub(crate) fn local(&self, name: &str) -> Option<Value> {
        self.locals
            .iter()
            .rev()
            .flat_map(|s| s.iter().rev())
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
    }
}

/// The names and lazily lowered declarations of the model being lowered.
pub(crate) struct ModelScope<'a> {
    pub(crate) file: FileId,
    pub(crate) decls: &'a [Decl],
    pub(crate) syms: HashMap<String, Sym>,
    /// Units of the params, inputs and states (unknown when not annotated).
    pub(crate) leaf_units: HashMap<String, Ty>,
    pub(crate) slots: Vec<Slot>,
    pub(crate) let_stack: Vec<usize>,
    /// Whether the model (its items and the consts and fns it reaches) annotates any
    /// unit: units are opt-in, and without one `t` is unitless too.
    pub(crate) units: bool,
    /// The model's parameter records and their field names.
    pub(crate) records: HashMap<String, Vec<String>>,
}

/// What a name means where it is used.
#[derive(Clone, Debug)]
pub(crate) enum Resolution {
    /// A block local or fn parameter.
    Local(Value),
    /// An item of the model.
    Model(Sym),
    /// A file-level const, and the file that defines it.
    Const(FileId),
    /// A file-level fn (not a value).
    Fn,
    /// A builtin constant.
    Builtin(f64),
    /// Time.
    Time,
    /// Nothing of that name is in scope.
    Unknown,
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
            tables: HashMap::new(),
            fn_stack: Vec::new(),
            cg: Graph::new(true),
            bad_fns: HashSet::new(),
            model: None,
            extra_visible: None,
        };
        let mut first: HashMap<String, Loc> = HashMap::new();
        for f in files {
            for item in &f.items {
                let (name, g) = match item {
                    Item::Fn(fi) => (&fi.name, Global::Fn(f.id, fi)),
                    Item::Const(d) => (&d.names[0], Global::Const(f.id, d)),
                    Item::Table(t) => (&t.name, Global::Table(f.id, t)),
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

    pub(crate) fn names_in_scope(&self, frame: &Frame) -> Vec<String> {
        let mut v: Vec<String> = frame
            .locals
            .iter()
            .flatten()
            .map(|(n, _)| n.clone())
            .collect();
        if frame.in_model {
            if let Some(ms) = &self.model {
                v.extend(ms.syms.keys().cloned());
                v.extend(ms.records.keys().cloned());
            }
        }
        v.extend(self.globals.keys().cloned());
        v.extend(builtins::CONSTS.iter().map(|(n, _)| n.to_string()));
        v.sort();
        v
    }

    /// What `name` means in `frame`.
    pub(crate) fn resolve(&self, name: &str, frame: &Frame) -> Resolution {
        if let Some(v) = frame.local(name) {
            return Resolution::Local(v);
        }
        if frame.in_model {
            if let Some(sym) = self
                .model
                .as_ref()
                .and_then(|ms| ms.syms.get(name).copied())
            {
                return Resolution::Model(sym);
            }
        }
        match self.globals.get(name).copied() {
            Some(Global::Const(f, _)) => return Resolution::Const(f),
            Some(Global::Fn(..) | Global::Table(..)) => return Resolution::Fn,
            None => {}
        }
        if let Some((_, c)) = builtins::CONSTS.iter().find(|(n, _)| *n == name) {
            return Resolution::Builtin(*c);
        }
        if name == "t" {
            return Resolution::Time;
        }
        Resolution::Unknown
    }

    /// The value of the name `ident` in `frame` (lowered into `g`); errors name the
    /// place.
    pub(crate) fn name(&mut self, g: &mut Graph, ident: &Ident, frame: &mut Frame) -> Value {
        let s = ident.to_string();
        if frame.in_model
            && frame.local(&s).is_none()
            && self
                .model
                .as_ref()
                .is_some_and(|ms| ms.records.contains_key(&s))
        {
            return Value::Record(s);
        }
        match self.resolve(&s, frame) {
            Resolution::Local(v) => v,
            Resolution::Model(sym) => {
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
                Value::Num(g.leaf(leaf), u.unwrap_or(Ty::Unknown))
            }
            Resolution::Const(f) => {
                if !self.is_visible(frame.file, f) {
                    self.not_visible(frame.file, ident, f);
                    return Value::Error;
                }
                let v = self.global_const(&s);
                self.constant_into(g, v)
            }
            Resolution::Fn => {
                self.err(
                    frame.file,
                    ident.span(),
                    format!("`{s}` is a fn, not a value"),
                    "call it: `name(args)`",
                );
                Value::Error
            }
            Resolution::Builtin(c) => Value::Num(g.constant(c), Ty::Dim(Dim::ONE)),
            Resolution::Time if frame.constant => {
                self.err(
                    frame.file,
                    ident.span(),
                    "expected a constant expression, found time `t`",
                    "known only at run time",
                );
                Value::Error
            }
            Resolution::Time if !frame.in_model => {
                self.err(
                    frame.file,
                    ident.span(),
                    "a fn cannot read time `t`",
                    "pass it as an argument",
                );
                Value::Error
            }
            Resolution::Time => {
                let units = self.model.as_ref().is_some_and(|m| m.units);
                let ty = if units {
                    Ty::Dim(Dim::SECOND)
                } else {
                    Ty::Unknown
                };
                Value::Num(g.leaf(Node::Time), ty)
            }
            Resolution::Unknown => self.unknown_name(ident, frame),
        }
    }

    fn unknown_name(&mut self, ident: &Ident, frame: &Frame) -> Value {
        let s = ident.to_string();
        let cands = self.names_in_scope(frame);
        let loc = self.loc(frame.file, ident.span());
        self.errors.push(
            Diagnostic::new(
                loc,
                format!("unknown name `{s}`"),
                "not found in this scope",
            )
            .suggest(&s, cands.iter().map(String::as_str)),
        );
        Value::Error
    }

    pub(crate) fn not_constant(&mut self, frame: &Frame, ident: &Ident, sym: Sym) {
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

    pub(crate) fn is_visible(&self, from: FileId, to: FileId) -> bool {
        let sees = |f: FileId| self.visible.get(&f).is_some_and(|s| s.contains(&to));
        sees(from) || self.extra_visible.is_some_and(sees)
    }

    pub(crate) fn not_visible(&mut self, from: FileId, ident: &Ident, to: FileId) {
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
}
