//! Diagnostics: every error names `file:line:col` and underlines the offending text.
//!
//! Rendering is miette's graphical handler; this module only maps `proc_macro2` spans
//! (line, char column within one lexed file) to byte ranges of that file.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use proc_macro2::{LineColumn, Span};

/// Index of a file in a [`SourceMap`].
pub type FileId = usize;

/// One source file, as read.
#[derive(Debug)]
pub struct SourceFile {
    /// Canonical path (identity of the file).
    pub path: PathBuf,
    /// Path as shown to the user.
    pub display: String,
    /// The text.
    pub text: String,
    line_starts: Vec<usize>,
}

impl SourceFile {
    fn new(path: PathBuf, display: String, text: String) -> Self {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        SourceFile {
            path,
            display,
            text,
            line_starts,
        }
    }

    /// Byte offset of a `proc_macro2` line/column (line 1-based, column in chars).
    pub fn offset(&self, lc: LineColumn) -> usize {
        let Some(&start) = self.line_starts.get(lc.line.saturating_sub(1)) else {
            return self.text.len();
        };
        let line = &self.text[start..];
        let col = line
            .char_indices()
            .nth(lc.column)
            .map_or(line.len(), |(i, _)| i);
        start + col
    }

    /// 1-based line and column (in chars) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let line = self.line_starts.partition_point(|&s| s <= offset);
        let start = self.line_starts[line - 1];
        let col = self.text[start..offset.min(self.text.len())]
            .chars()
            .count();
        (line, col + 1)
    }
}

/// All files read for one compilation.
#[derive(Debug, Default)]
pub struct SourceMap {
    files: Vec<SourceFile>,
}

impl SourceMap {
    /// Adds a file and returns its id.
    pub fn add(&mut self, path: PathBuf, text: String) -> FileId {
        let display = display_path(&path);
        self.files.push(SourceFile::new(path, display, text));
        self.files.len() - 1
    }

    /// The file with id `id`.
    pub fn file(&self, id: FileId) -> &SourceFile {
        &self.files[id]
    }

    /// Every file, in the order read.
    pub fn files(&self) -> &[SourceFile] {
        &self.files
    }

    /// The id of an already-read file, by canonical path.
    pub fn find(&self, path: &Path) -> Option<FileId> {
        self.files.iter().position(|f| f.path == path)
    }
}

/// Shows a path relative to the current directory when it lies below it.
fn display_path(path: &Path) -> String {
    if let Ok(cwd) = std::env::current_dir() {
        if let Ok(rel) = path.strip_prefix(&cwd) {
            return rel.display().to_string();
        }
        if let Ok(cwd) = cwd.canonicalize() {
            if let Ok(rel) = path.strip_prefix(&cwd) {
                return rel.display().to_string();
            }
        }
    }
    path.display().to_string()
}

/// A place in a source file: a byte range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Loc {
    /// The file.
    pub file: FileId,
    /// Byte offset of the first character.
    pub start: usize,
    /// Byte offset past the last character.
    pub end: usize,
}

/// Where a message points: a span, or a syntax node whose span is worked out only
/// when a message is made. syn finds a node's span by printing the node, so asking
/// every node of a long sum for its span up front is quadratic.
#[derive(Clone, Copy)]
pub(crate) enum At<'x> {
    /// A span already known.
    Span(Span),
    /// A node, spanned on demand.
    Node(&'x dyn quote::ToTokens),
}

impl At<'_> {
    /// The span (prints the node, once).
    pub(crate) fn span(self) -> Span {
        match self {
            At::Span(s) => s,
            At::Node(n) => syn::spanned::Spanned::span(n),
        }
    }
}

impl From<Span> for At<'_> {
    fn from(s: Span) -> Self {
        At::Span(s)
    }
}

impl<'x, T: quote::ToTokens> From<&'x T> for At<'x> {
    fn from(n: &'x T) -> Self {
        At::Node(n)
    }
}

impl Loc {
    /// The location of a span of file `file`.
    pub fn of(map: &SourceMap, file: FileId, span: Span) -> Loc {
        let f = map.file(file);
        let start = f.offset(span.start());
        let end = f.offset(span.end()).max(start);
        Loc { file, start, end }
    }
}

/// A labelled place.
#[derive(Clone, Debug)]
pub struct Label {
    /// Where.
    pub loc: Loc,
    /// What to say there.
    pub text: String,
}

/// One error.
#[derive(Clone, Debug)]
pub struct Diagnostic {
    /// The message, e.g. "unknown name `k_z`".
    pub message: String,
    /// The offending place.
    pub primary: Label,
    /// Related places in the same file ("first defined here").
    pub secondary: Vec<Label>,
    /// How to fix it.
    pub help: Option<String>,
}

impl Diagnostic {
    /// A new error at `loc`.
    pub fn new(loc: Loc, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic {
            message: message.into(),
            primary: Label {
                loc,
                text: label.into(),
            },
            secondary: Vec::new(),
            help: None,
        }
    }

    /// Adds a help line.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// Adds "did you mean `c`?" when one of `cands` is a likely typo of `name`.
    pub fn suggest<'c>(self, name: &str, cands: impl Iterator<Item = &'c str>) -> Self {
        match did_you_mean(name, cands) {
            Some(c) => self.with_help(format!("did you mean `{c}`?")),
            None => self,
        }
    }

    /// Adds a secondary label.
    pub fn with_label(mut self, loc: Loc, text: impl Into<String>) -> Self {
        self.secondary.push(Label {
            loc,
            text: text.into(),
        });
        self
    }
}

/// The errors of one compilation, with the sources needed to render them.
#[derive(Clone, Debug)]
pub struct Diagnostics {
    /// The errors, in source order.
    pub items: Vec<Diagnostic>,
    sources: Arc<SourceMap>,
}

/// Where an error is, for tests and one-line output.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Place {
    /// File as displayed.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub col: usize,
}

impl Diagnostics {
    /// Wraps errors with their sources; sorts by place and drops exact duplicates.
    pub fn new(mut items: Vec<Diagnostic>, sources: Arc<SourceMap>) -> Self {
        items.sort_by_key(|d| (d.primary.loc.file, d.primary.loc.start, d.message.clone()));
        items.dedup_by(|a, b| a.primary.loc == b.primary.loc && a.message == b.message);
        Diagnostics { items, sources }
    }

    /// Whether there are no errors.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Number of errors.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// `file:line:col` of diagnostic `i`.
    pub fn place(&self, i: usize) -> Place {
        let loc = self.items[i].primary.loc;
        let f = self.sources.file(loc.file);
        let (line, col) = f.line_col(loc.start);
        Place {
            file: f.display.clone(),
            line,
            col,
        }
    }

    /// Renders every error with miette's graphical handler (no colours, deterministic).
    pub fn render(&self) -> String {
        use miette::{
            GraphicalReportHandler, GraphicalTheme, LabeledSpan, MietteDiagnostic, NamedSource,
            Severity,
        };
        let handler =
            GraphicalReportHandler::new_themed(GraphicalTheme::unicode_nocolor()).with_width(100);
        let mut out = String::new();
        for (i, d) in self.items.iter().enumerate() {
            let place = self.place(i);
            let file = self.sources.file(d.primary.loc.file);
            let span = |l: &Loc| {
                (
                    l.start,
                    l.end
                        .saturating_sub(l.start)
                        .max(1)
                        .min(file.text.len().saturating_sub(l.start)),
                )
            };
            let mut labels = vec![LabeledSpan::new_primary_with_span(
                Some(d.primary.text.clone()),
                span(&d.primary.loc),
            )];
            for s in d
                .secondary
                .iter()
                .filter(|s| s.loc.file == d.primary.loc.file)
            {
                labels.push(LabeledSpan::new_with_span(
                    Some(s.text.clone()),
                    span(&s.loc),
                ));
            }
            let mut md = MietteDiagnostic::new(format!(
                "{}:{}:{}: {}",
                place.file, place.line, place.col, d.message
            ))
            .with_severity(Severity::Error)
            .with_labels(labels);
            if let Some(h) = &d.help {
                md = md.with_help(h.clone());
            }
            let report = miette::Report::new(md)
                .with_source_code(NamedSource::new(file.display.clone(), file.text.clone()));
            let _ = handler.render_report(&mut out, report.as_ref());
            out.push('\n');
        }
        let n = self.items.len();
        out.push_str(&format!(
            "{n} error{} found\n",
            if n == 1 { "" } else { "s" }
        ));
        out
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for Diagnostics {}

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
