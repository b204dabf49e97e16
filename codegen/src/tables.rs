//! Lookup tables: a file-level `table NAME { x = [..]; y = [..]; }` is evaluated once
//! into numbers (its entries are codegen-time constants), checked (non-empty, equal
//! lengths, strictly increasing breakpoints, finite values) and called as `NAME(v)`,
//! which lowers to a [`Node::Table`](crate::ir::Node::Table) of the model's graph.

use syn::spanned::Spanned;
use syn::{Expr, Ident};

use crate::ast::{TableAxis, TableItem};
use crate::diag::{Diagnostic, FileId};
use crate::ir::{Graph, Table};
use crate::lower::Lowerer;
use crate::scope::{Frame, Global, Value};
use crate::units::Ty;

/// A table's numbers and the units of its axes.
#[derive(Clone, Debug)]
pub(crate) struct Evaluated {
    pub(crate) table: Table,
    pub(crate) x_unit: Ty,
    pub(crate) y_unit: Ty,
}

impl<'a> Lowerer<'a> {
    /// Evaluates every table, so errors in unused ones are reported.
    pub fn check_tables(&mut self) {
        let mut names: Vec<String> = self
            .globals
            .iter()
            .filter(|(_, g)| matches!(g, Global::Table(..)))
            .map(|(n, _)| n.clone())
            .collect();
        names.sort();
        for n in names {
            self.global_table(&n);
        }
    }

    /// The numbers of table `name` (evaluated on first use).
    fn global_table(&mut self, name: &str) -> Option<Evaluated> {
        if let Some(v) = self.tables.get(name) {
            return v.clone();
        }
        let Some(Global::Table(f, t)) = self.globals.get(name).copied() else {
            return None;
        };
        // Marked first: an entry that names its own table is then an error, not a loop.
        self.tables.insert(name.to_string(), None);
        let v = self.eval_table(f, t);
        self.tables.insert(name.to_string(), v.clone());
        v
    }

    fn eval_table(&mut self, file: FileId, t: &'a TableItem) -> Option<Evaluated> {
        let x = self.eval_axis(file, &t.x);
        let y = self.eval_axis(file, &t.y);
        let ((xs, x_unit), (ys, y_unit)) = (x?, y?);
        if xs.is_empty() {
            self.err(
                file,
                t.x.span,
                format!("table `{}` is empty", t.name),
                "no breakpoints",
            );
            return None;
        }
        if xs.len() != ys.len() {
            let loc = self.loc(file, t.y.span);
            let xloc = self.loc(file, t.x.span);
            self.errors.push(
                Diagnostic::new(
                    loc,
                    format!(
                        "table `{}` has {} breakpoints but {} values",
                        t.name,
                        xs.len(),
                        ys.len()
                    ),
                    format!("{} values", ys.len()),
                )
                .with_label(xloc, format!("{} breakpoints", xs.len())),
            );
            return None;
        }
        for k in 1..xs.len() {
            if xs[k].partial_cmp(&xs[k - 1]) != Some(std::cmp::Ordering::Greater) {
                let loc = self.loc(file, t.x.entries[k].span());
                let prev = self.loc(file, t.x.entries[k - 1].span());
                self.errors.push(
                    Diagnostic::new(
                        loc,
                        format!(
                            "the breakpoints of table `{}` must increase strictly: {} follows {}",
                            t.name,
                            xs[k],
                            xs[k - 1]
                        ),
                        "not greater than the one before",
                    )
                    .with_label(prev, "the one before"),
                );
                return None;
            }
        }
        Some(Evaluated {
            table: Table {
                name: t.name.to_string(),
                x: xs,
                y: ys,
            },
            x_unit,
            y_unit,
        })
    }

    /// The entries of one axis as numbers (times its scale) and the axis's unit.
    fn eval_axis(&mut self, file: FileId, a: &'a TableAxis) -> Option<(Vec<f64>, Ty)> {
        let scale = match &a.scale {
            Some(e) => self.const_number(file, e)?,
            None => 1.0,
        };
        let mut out = Vec::with_capacity(a.entries.len());
        let mut bad = false;
        for e in &a.entries {
            match self.const_number(file, e) {
                Some(v) if (v * scale).is_finite() => out.push(v * scale),
                Some(v) => {
                    self.err(
                        file,
                        e.span(),
                        format!("a table entry must be finite, this is {}", v * scale),
                        "not finite",
                    );
                    bad = true;
                }
                None => bad = true,
            }
        }
        let unit = a.unit.as_ref().map_or(Ty::Lit, |u| Ty::Dim(u.dim));
        (!bad).then_some((out, unit))
    }

    /// A codegen-time constant expression of a table, as a number.
    fn const_number(&mut self, file: FileId, e: &'a Expr) -> Option<f64> {
        let mut frame = Frame {
            file,
            locals: vec![Vec::new()],
            in_model: false,
            constant: true,
            fn_check: false,
            call: None,
        };
        // A scratch graph of its own: the consts it names are moved in from `cg`.
        let mut scratch = Graph::new(true);
        let v = self.expr(&mut scratch, e, &mut frame);
        match v {
            Value::Num(id, _) => match scratch.as_const(id) {
                Some(c) => Some(c),
                None => {
                    self.err(
                        file,
                        e.span(),
                        "a table entry must be a constant expression",
                        "depends on something known only at run time",
                    );
                    None
                }
            },
            Value::Error => None,
            _ => {
                self.err(file, e.span(), "a table entry is a number", "not a number");
                None
            }
        }
    }

    /// `NAME(v)` for table `NAME`: one numeric argument in the unit of the breakpoints.
    pub(crate) fn call_table(
        &mut self,
        g: &mut Graph,
        name: &Ident,
        t: &'a TableItem,
        args: Vec<(&'a Expr, Value)>,
        frame: &mut Frame,
    ) -> Value {
        let file = frame.file;
        if args.len() != 1 {
            self.err(
                file,
                name.span(),
                format!(
                    "table `{name}` takes 1 argument (the breakpoint axis), but {} were given",
                    args.len()
                ),
                "wrong number of arguments",
            );
            return Value::Error;
        }
        let Some(ev) = self.global_table(&t.name.to_string()) else {
            return Value::Error;
        };
        let (e, v) = args.into_iter().next().expect("one argument");
        let Some((x, u)) = self.expect_num(g, file, e, v) else {
            return Value::Error;
        };
        if let (Ty::Dim(got), Some(want)) = (u, ev.x_unit.dimensional()) {
            if got != want {
                let loc = self.loc(file, e.span());
                self.errors.push(
                    Diagnostic::new(
                        loc,
                        format!("table `{name}` is indexed by {want}, but this is {got}"),
                        format!("this is {got}"),
                    )
                    .with_help(format!(
                        "the breakpoints of `{name}` are declared [{}]",
                        t.x.unit.as_ref().map_or(String::new(), |u| u.text.clone())
                    )),
                );
                return Value::Error;
            }
        }
        let k = g.add_table(ev.table);
        Value::Num(g.table(k, x), ev.y_unit)
    }
}
