//! Loading: a spec file and every file it `use`s (recursively, with cycles reported),
//! each lexed and parsed once; then which model a file compiles ([`target`]): its own,
//! or for a variant (`model NAME = "x.body";`) the model of the body file.

use std::path::{Path, PathBuf};

use proc_macro2::TokenStream;

use crate::ast::{parse_file, Item, ModelItem};
use crate::diag::{Diagnostic, FileId, Loc, SourceMap};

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

/// How deep `(`, `[` and `{` may nest in a spec: far beyond any written expression, and
/// well within what parsing and lowering take on their stack (see `compile_file`).
pub const MAX_NESTING: usize = 1000;

/// The byte offset of the first bracket that opens level `limit + 1`, outside comments
/// and string literals.
fn too_deep(text: &str, limit: usize) -> Option<usize> {
    let b = text.as_bytes();
    let (mut i, mut depth) = (0, 0usize);
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 1;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
            }
            b'(' | b'[' | b'{' => {
                depth += 1;
                if depth > limit {
                    return Some(i);
                }
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    None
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
    // Bounds may mix brackets (`in (0, 2]`), which Rust's lexer cannot balance: they are
    // lexed as `(0, 2)` (same bytes, same spans), and each end's kind is read back from
    // the text after parsing.
    let deep = too_deep(&text, MAX_NESTING);
    if let Some(start) = deep {
        errors.push(
            Diagnostic::new(
                Loc {
                    file: id,
                    start,
                    end: start + 1,
                },
                format!("brackets nest deeper than {MAX_NESTING} levels"),
                format!("this one opens level {}", MAX_NESTING + 1),
            )
            .with_help("split the expression with `let`s"),
        );
    }
    let (items, syntax) = match mask_bounds(&text).parse::<TokenStream>() {
        _ if deep.is_some() => (Vec::new(), Vec::new()),
        Ok(ts) => {
            let (mut items, syntax) = parse_file(ts);
            restore_bounds(&text, &mut items);
            (items, syntax)
        }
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

/// `text` with the delimiters of every `in (lo, hi]`-style bound made parentheses; byte
/// for byte the same length, so spans still point into `text`.
fn mask_bounds(text: &str) -> String {
    let mut out: Vec<u8> = text.as_bytes().to_vec();
    let b = text.as_bytes();
    let mut i = 0;
    while i + 2 < b.len() {
        // Skip `//` comments.
        if b[i] == b'/' && b[i + 1] == b'/' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        let word_start = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let word_end = b
            .get(i + 2)
            .is_some_and(|c| !(c.is_ascii_alphanumeric() || *c == b'_'));
        if word_start && word_end && &b[i..i + 2] == b"in" {
            let mut j = i + 2;
            while j < b.len() && (b[j] == b' ' || b[j] == b'\t') {
                j += 1;
            }
            if j < b.len() && (b[j] == b'(' || b[j] == b'[') {
                // The matching end: the first `)` or `]` before `;` or a newline.
                let end = (j + 1..b.len())
                    .take_while(|&k| b[k] != b';' && b[k] != b'\n' && b[k] != b'(' && b[k] != b'[')
                    .find(|&k| b[k] == b')' || b[k] == b']');
                if let Some(k) = end {
                    out[j] = b'(';
                    out[k] = b')';
                    i = k + 1;
                    continue;
                }
            }
        }
        i += 1;
    }
    String::from_utf8(out).expect("only ASCII bytes were replaced")
}

/// The character at a span's start (line 1-based, column in characters).
fn char_at(text: &str, pos: proc_macro2::LineColumn) -> Option<char> {
    text.lines()
        .nth(pos.line.checked_sub(1)?)?
        .chars()
        .nth(pos.column)
}

/// Reads back from `text` which ends of each parsed bound are closed (`[`, `]`).
fn restore_bounds(text: &str, items: &mut [Item]) {
    let fix = |d: &mut crate::ast::Decl| {
        if let Some(b) = d.bound.as_mut() {
            b.interval.lo_closed = char_at(text, b.delims.0.start()) == Some('[');
            b.interval.hi_closed = char_at(text, b.delims.1.start()) == Some(']');
        }
    };
    for item in items {
        match item {
            Item::Model(m) => m.decls.iter_mut().for_each(fix),
            Item::Const(d) => fix(d),
            Item::ParamSet(p) => p.fields.iter_mut().for_each(fix),
            _ => {}
        }
    }
}

/// The model a compilation lowers.
pub struct Target<'f> {
    /// The model item of the root file (its name and doc are the model's).
    pub item: &'f ModelItem,
    /// The file and model item whose declarations are lowered: the item itself, or the
    /// body of a variant.
    pub body: (FileId, &'f ModelItem),
    /// For a variant: the variant's file, whose fns and consts the body sees as well.
    pub extra_visible: Option<FileId>,
}

/// The model of the root file (file 0), resolving a variant to its body; `None` for a
/// library file, or after an error (reported into `errors`).
pub fn target<'f>(
    map: &SourceMap,
    files: &'f [ParsedFile],
    errors: &mut Vec<Diagnostic>,
) -> Option<Target<'f>> {
    // The root file was read first.
    let root = files.iter().find(|f| f.id == 0);
    let models: Vec<&ModelItem> = root
        .into_iter()
        .flat_map(|f| f.items.iter())
        .filter_map(|i| match i {
            Item::Model(m) => Some(&**m),
            _ => None,
        })
        .collect();
    for extra in models.iter().skip(1) {
        let loc = Loc::of(map, 0, extra.name.span());
        errors.push(
            Diagnostic::new(loc, "a file holds at most one `model`", "second model")
                .with_help("move this model into a file of its own"),
        );
    }
    let item = *models.first()?;
    let Some(path) = &item.template else {
        return Some(Target {
            item,
            body: (0, item),
            extra_visible: None,
        });
    };
    let body = Path::new(&map.file(0).path)
        .parent()
        .map(|d| d.join(path.value()))
        .and_then(|p| p.canonicalize().ok())
        .and_then(|p| map.find(&p));
    let found = body.and_then(|f| {
        files.iter().find(|pf| pf.id == f).and_then(|pf| {
            pf.items.iter().find_map(|i| match i {
                Item::Model(m) if m.template.is_none() => Some((f, &**m)),
                _ => None,
            })
        })
    });
    match found {
        Some(body) => Some(Target {
            item,
            body,
            extra_visible: Some(0),
        }),
        None => {
            // A missing file was reported by the loader.
            if body.is_some() {
                let loc = Loc::of(map, 0, path.span());
                errors.push(Diagnostic::new(
                    loc,
                    format!(
                        "`{}` holds no `model` to take the declarations from",
                        path.value()
                    ),
                    "no model there",
                ));
            }
            None
        }
    }
}
