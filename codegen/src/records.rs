//! Parameter records: `params SET { param K = 1.0; ... }` at file level, instantiated in
//! a model as `param NAME: SET;`.
//!
//! A record is expanded here, before anything is lowered, into one ordinary `param
//! NAME_K` per field (so every target, the Jacobians and the generated `Params` see
//! plain parameters); lowering keeps only the record's name and field names, to
//! resolve `NAME.K` and to pass `NAME` to a `fn` whose body reads `c.K`. A tyre property
//! file is the motivating case: some 200 coefficients a tyre `fn` reads by their keys.

use std::collections::{HashMap, HashSet};

use proc_macro2::Ident;

use crate::ast::{Item, ParamSetItem};
use crate::diag::{Diagnostic, FileId, Loc, SourceMap};
use crate::load::ParsedFile;

/// Expands every record of every model in `files`; unknown or invisible sets, duplicate
/// set names and duplicate fields are reported into `errors`.
pub(crate) fn expand(map: &SourceMap, files: &mut [ParsedFile], errors: &mut Vec<Diagnostic>) {
    let mut sets: HashMap<String, (FileId, ParamSetItem)> = HashMap::new();
    for f in files.iter() {
        for item in &f.items {
            let Item::ParamSet(p) = item else { continue };
            let name = p.name.to_string();
            let loc = Loc::of(map, f.id, p.name.span());
            if let Some((pf, prev)) = sets.get(&name) {
                let ploc = Loc::of(map, *pf, prev.name.span());
                errors.push(
                    Diagnostic::new(
                        loc,
                        format!("duplicate parameter set `{name}`"),
                        "defined again here",
                    )
                    .with_label(ploc, "first defined here"),
                );
                continue;
            }
            let mut seen: HashMap<String, Ident> = HashMap::new();
            for d in &p.fields {
                let k = d.names[0].to_string();
                if let Some(prev) = seen.get(&k) {
                    let ploc = Loc::of(map, f.id, prev.span());
                    errors.push(
                        Diagnostic::new(
                            Loc::of(map, f.id, d.names[0].span()),
                            format!("duplicate field `{k}` in parameter set `{name}`"),
                            "defined again here",
                        )
                        .with_label(ploc, "first defined here"),
                    );
                }
                seen.insert(k, d.names[0].clone());
                if let Some(b) = &d.bound {
                    let v = crate::ast::field_default(d);
                    if !b.interval.contains(v) {
                        errors.push(Diagnostic::new(
                            Loc::of(map, f.id, b.span),
                            format!(
                                "the default {v} of `{name}.{}` is outside its bounds {}",
                                d.names[0], b.interval
                            ),
                            "is outside its bounds",
                        ));
                    }
                }
            }
            let copy = ParamSetItem {
                doc: p.doc.clone(),
                name: p.name.clone(),
                fields: p.fields.clone(),
                alias: p.alias.clone(),
            };
            sets.insert(name, (f.id, copy));
        }
    }
    // Aliases take the fields of the set they name (after following its own alias).
    let names: Vec<String> = sets.keys().cloned().collect();
    for name in names {
        let mut seen = vec![name.clone()];
        let mut cur = name.clone();
        let target = loop {
            let Some(other) = sets.get(&cur).and_then(|(_, p)| p.alias.clone()) else {
                break Some(cur);
            };
            let o = other.to_string();
            let (af, _) = sets[&cur];
            let loc = Loc::of(map, af, other.span());
            if seen.contains(&o) {
                errors.push(Diagnostic::new(
                    loc,
                    format!(
                        "parameter set `{name}` names itself through {}",
                        seen.join(" -> ")
                    ),
                    "cyclic alias",
                ));
                break None;
            }
            if !sets.contains_key(&o) {
                errors.push(
                    Diagnostic::new(
                        loc,
                        format!("unknown parameter set `{o}`"),
                        "no `params` of this name",
                    )
                    .suggest(&o, sets.keys().map(String::as_str)),
                );
                break None;
            }
            seen.push(o.clone());
            cur = o;
        };
        if let Some(t) = target.filter(|t| *t != name) {
            let fields = sets[&t].1.fields.clone();
            if let Some((_, p)) = sets.get_mut(&name) {
                p.fields = fields;
                p.alias = None;
            }
        }
    }
    let direct: HashMap<FileId, Vec<FileId>> =
        files.iter().map(|f| (f.id, f.uses.clone())).collect();
    let reach = |from: FileId| {
        let mut seen = HashSet::new();
        let mut stack = vec![from];
        while let Some(x) = stack.pop() {
            if seen.insert(x) {
                stack.extend(direct.get(&x).into_iter().flatten().copied());
            }
        }
        seen
    };
    // A variant's body sees the variant's file (file 0, the root) as well.
    let root_sees = reach(0);
    for f in files.iter_mut() {
        let sees = reach(f.id);
        for item in &mut f.items {
            let Item::Model(m) = item else { continue };
            if !m.decls.iter().any(|d| d.set.is_some()) {
                continue;
            }
            let mut decls = Vec::with_capacity(m.decls.len());
            for d in std::mem::take(&mut m.decls) {
                let Some(set) = d.set.clone() else {
                    decls.push(d);
                    continue;
                };
                let rec = d.names[0].clone();
                let s = set.to_string();
                let loc = Loc::of(map, f.id, set.span());
                let Some((sf, p)) = sets.get(&s) else {
                    errors.push(
                        Diagnostic::new(
                            loc,
                            format!("unknown parameter set `{s}`"),
                            "no `params` of this name",
                        )
                        .suggest(&s, sets.keys().map(String::as_str)),
                    );
                    // An empty record, so that its uses are not reported again.
                    m.records.push((rec.to_string(), Vec::new()));
                    continue;
                };
                if !sees.contains(sf) && !root_sees.contains(sf) {
                    let path = map.file(*sf).display.clone();
                    errors.push(
                        Diagnostic::new(
                            loc,
                            format!("`{s}` is defined in {path}, which this file does not `use`"),
                            "not imported",
                        )
                        .with_help(format!("add `use \"{path}\";` (relative to this file)")),
                    );
                    m.records.push((rec.to_string(), Vec::new()));
                    continue;
                }
                let mut fields = Vec::new();
                for fd in &p.fields {
                    let k = fd.names[0].to_string();
                    let mut e = fd.clone();
                    e.names = vec![Ident::new(&format!("{rec}_{k}"), rec.span())];
                    e.kw_span = d.kw_span;
                    let what = format!("`{rec}.{k}` (parameter set `{s}`)");
                    e.doc = match (d.doc.is_empty(), fd.doc.is_empty()) {
                        (_, false) => format!("{}\n\n{what}.", fd.doc),
                        (false, true) => format!("{}\n\n{what}.", d.doc),
                        (true, true) => format!("{what}."),
                    };
                    e.from_set = Some((rec.to_string(), k.clone()));
                    fields.push(k);
                    decls.push(e);
                }
                m.records.push((rec.to_string(), fields));
            }
            m.decls = decls;
        }
    }
}

/// Turns the parameters named in `bake` into constants of the given values in the model
/// bodies of `files` (only the target's is lowered); a name that is no parameter there,
/// or a value that is not finite, is reported at the root file's model.
pub(crate) fn bake(
    map: &SourceMap,
    files: &mut [ParsedFile],
    bake: &[(String, f64)],
    errors: &mut Vec<Diagnostic>,
) {
    if bake.is_empty() {
        return;
    }
    let mut found = vec![false; bake.len()];
    let mut root: Option<Ident> = None;
    for f in files.iter_mut() {
        for item in &mut f.items {
            let Item::Model(m) = item else { continue };
            if f.id == 0 {
                root = Some(m.name.clone());
            }
            for d in &mut m.decls {
                if d.kind != crate::ast::DeclKind::Param || d.set.is_some() {
                    continue;
                }
                let name = d.names[0].to_string();
                let Some(k) = bake.iter().position(|(n, _)| *n == name) else {
                    continue;
                };
                let v = bake[k].1;
                if !v.is_finite() {
                    continue;
                }
                let lit = format!("{v:?}");
                let Ok(num) = syn::parse_str::<syn::Expr>(&lit) else {
                    continue;
                };
                // Unit and doc stay: the model's unit checks see the same constant.
                d.kind = crate::ast::DeclKind::Const;
                d.expr = Some(num);
                d.bound = None;
                d.from_set = None;
                found[k] = true;
            }
        }
    }
    let Some(root) = root else { return };
    let loc = Loc::of(map, 0, root.span());
    for (k, (name, v)) in bake.iter().enumerate() {
        if !v.is_finite() {
            errors.push(Diagnostic::new(
                loc,
                format!("the baked value of `{name}` is {v}, not a finite number"),
                "in this model",
            ));
        } else if !found[k] {
            errors.push(Diagnostic::new(
                loc,
                format!("`{name}` is not a parameter of this model, so it cannot be baked"),
                "in this model",
            ));
        }
    }
}
