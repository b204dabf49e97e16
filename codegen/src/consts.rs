//! Codegen-time constants: file-level `const`s, a model's `const`s, parameter defaults
//! and initial states are evaluated once, lazily, into a scratch graph (a `const` that
//! depends on itself is reported at its name). They reach the model's DAG as plain
//! numbers.

use syn::spanned::Spanned;

use crate::ast::Decl;
use crate::diag::FileId;
use crate::ir::Graph;
use crate::lower::Lowerer;
use crate::scope::{Frame, Global, Slot, Value};
use crate::units::Ty;

impl<'a> Lowerer<'a> {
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

    pub(crate) fn global_const(&mut self, name: &str) -> Value {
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
    pub(crate) fn eval_const(
        &mut self,
        file: FileId,
        d: &'a Decl,
        in_model: bool,
    ) -> Option<(f64, Ty)> {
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
                Some(c) => Some((c, self.declared(file, d, u, expr.into()))),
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
            Value::Record(r) => {
                self.err(
                    file,
                    expr.span(),
                    format!("expected a constant, found the parameter record `{r}`"),
                    "known only at run time",
                );
                None
            }
            Value::Error => None,
        }
    }

    pub(crate) fn model_const(&mut self, i: usize) -> Value {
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

    /// Moves a constant of the scratch graph into `g`.
    pub(crate) fn constant_into(&self, g: &mut Graph, v: Value) -> Value {
        match v {
            Value::Num(id, u) => match self.cg.as_const(id) {
                Some(c) => Value::Num(g.constant(c), u),
                None => Value::Error,
            },
            other => other,
        }
    }
}
