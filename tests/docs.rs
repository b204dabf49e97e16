//! The language reference cannot drift: every `symdyn` code block of `docs/*.md` passes
//! `symdyn check` (compiled as if it were a file of `model-spec/`, so its `use` paths
//! resolve there), and every `symdyn-error` block fails with the message its last
//! `// error: ...` comment names.

use std::path::{Path, PathBuf};

use symdyn::codegen::{compile_source, CompileError, CompileOptions};

/// `(info string, first line number, text)` of every fenced code block of `md`.
fn blocks(md: &str) -> Vec<(String, usize, String)> {
    let mut out = Vec::new();
    let mut open: Option<(String, usize, String)> = None;
    for (n, line) in md.lines().enumerate() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => open = Some((info.trim().to_string(), n + 2, String::new())),
            (Some(_), Some(_)) => out.extend(open.take()),
            (Some((_, _, text)), None) => {
                text.push_str(line);
                text.push('\n');
            }
            (None, None) => {}
        }
    }
    out
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn check_doc(doc: &Path) -> usize {
    let md = std::fs::read_to_string(doc).unwrap();
    let mut checked = 0;
    for (info, line, text) in blocks(&md) {
        let place = format!("{}:{line}", doc.display());
        // As a file of model-spec/, so `use "tyres/x.model"` resolves as in the examples.
        let path = root().join("model-spec").join("docs_example.model");
        let opts = CompileOptions {
            no_egg: true,
            ..Default::default()
        };
        let result = compile_source(&path, &text, &opts);
        match info.as_str() {
            "symdyn" => {
                if let Err(e) = result {
                    panic!("{place}: the example does not check:\n{e}\n{text}");
                }
                checked += 1;
            }
            "symdyn-error" => {
                let want = text
                    .lines()
                    .rev()
                    .find_map(|l| l.trim().strip_prefix("// error:"))
                    .unwrap_or_else(|| panic!("{place}: no `// error: ...` line"))
                    .trim()
                    .to_string();
                match result {
                    Err(CompileError::Spec(d)) => assert!(
                        d.items.iter().any(|i| i.message.contains(&want)),
                        "{place}: expected an error containing `{want}`, got:\n{}",
                        d.render()
                    ),
                    Err(e) => panic!("{place}: {e}"),
                    Ok(_) => panic!("{place}: the example was meant to fail with `{want}`"),
                }
                checked += 1;
            }
            _ => {}
        }
    }
    checked
}

#[test]
fn every_example_of_the_language_reference_checks() {
    let n = check_doc(&root().join("docs/spec-language.md"));
    assert!(n >= 8, "only {n} examples found");
}

#[test]
fn the_readme_and_api_examples_check() {
    check_doc(&root().join("docs/generated-api.md"));
    check_doc(&root().join("README.md"));
}

/// The tour's pages (the README links one per step) keep their examples checked as the
/// README did, and every step is there.
#[test]
fn the_tour_pages_examples_check() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut pages = 0;
    for e in std::fs::read_dir(root().join("docs/tour")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                readme.contains(&format!("](docs/tour/{name})")),
                "the README does not link docs/tour/{name}"
            );
            check_doc(&p);
            pages += 1;
        }
    }
    assert_eq!(pages, 12, "one page per tour step");
}
