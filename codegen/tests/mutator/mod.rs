//! The mutator of shipped specs and the deadline of one fuzz case: a module of
//! `codegen/tests/fuzz.rs`, and of the run-time backend's (`crates/jit/tests/fuzz.rs`),
//! so that both fuzz the same edits.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;

/// How long one case may take before it counts as a hang (debug builds, a full vehicle).
pub const DEADLINE: Duration = Duration::from_secs(120);

/// Edits of a spec's text: `(kind, where as a fraction of the length, what)`.
pub fn mutations() -> impl Strategy<Value = Vec<(u8, f64, usize)>> {
    prop::collection::vec((0u8..5, 0.0..1.0f64, 0usize..64), 1..5)
}

const TOKENS: &[&str] = &[
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ";",
    ",",
    "let ",
    "der ",
    "state ",
    "if ",
    "else ",
    "^",
    "x",
    "1e309",
    "-",
    "*",
    "/",
    "[m]",
    "[kg*m^-2]",
    "\"",
    "//",
    "/*",
    "é",
    "\u{0}",
    "0x1F",
    "..",
    "use \"x.model\";",
    "fn f(a) -> b { a }",
    "model ",
    "param ",
    "in (0, inf)",
    "powi(x, 1.5)",
    "=",
    "==",
    "&&",
    ".sin()",
    "output ",
    "const ",
    "PI",
    "t",
    "::",
    "'",
    "#",
    "@",
    "\n",
];

pub fn mutate(text: &str, edits: &[(u8, f64, usize)]) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for &(kind, at, what) in edits {
        let n = s.len();
        let i = ((at * n as f64) as usize).min(n);
        match kind {
            // Delete up to 16 characters.
            0 => {
                let j = (i + 1 + what % 16).min(n);
                s.drain(i..j);
            }
            // Insert a token.
            1 | 2 => {
                let tok: Vec<char> = TOKENS[what % TOKENS.len()].chars().collect();
                s.splice(i..i, tok);
            }
            // Duplicate a slice.
            3 => {
                let j = (i + 1 + what).min(n);
                let dup: Vec<char> = s[i..j].to_vec();
                s.splice(j..j, dup);
            }
            // Truncate.
            _ => s.truncate(i),
        }
    }
    s.into_iter().collect()
}

/// Runs `f` on a thread with [`DEADLINE`]: `Err` with what happened on a panic or a hang.
pub fn guarded<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> Result<T, String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(DEADLINE) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(p)) => Err(format!(
            "panicked: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        )),
        Err(_) => Err(format!("no answer within {DEADLINE:?}")),
    }
}

/// Every `*.model` below `dir` (sub-folders too) with its text, in path order: what the
/// mutator edits.
pub fn shipped_specs(dir: &Path) -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "model") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(dir, &mut files);
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap();
            (p, t)
        })
        .collect()
}
