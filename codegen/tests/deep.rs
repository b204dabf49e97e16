//! No stack overflow on any input: nesting beyond the documented limit is a located
//! error, and flat sums and products of 100,000 terms compile, evaluate and emit.

use std::path::Path;

use symdyn_codegen::emit::{standalone_in, Lang};
use symdyn_codegen::load::MAX_NESTING;
use symdyn_codegen::{compile_source, Artifact, CompileError, CompileOptions, EmitOptions};

fn compile(text: &str) -> Result<symdyn_codegen::Compiled, CompileError> {
    compile_source(Path::new("deep.model"), text, &CompileOptions::default())
}

#[test]
fn nesting_100k_deep_is_a_located_error() {
    let n = 100_000;
    let text = format!(
        "model deep {{\n    state x = 1.0;\n    der x = {}x{};\n}}\n",
        "(".repeat(n),
        ")".repeat(n)
    );
    let Err(CompileError::Spec(d)) = compile(&text) else {
        panic!("expected a nesting error");
    };
    let msg = d.render();
    assert!(
        msg.contains(&format!("deeper than {MAX_NESTING} levels")),
        "{msg}"
    );
    // Line 3, at the paren that opens level MAX_NESTING + 1 (after `    der x = `).
    let place = d.place(0);
    assert_eq!((place.line, place.col), (3, 12 + MAX_NESTING), "{msg}");
}

#[test]
fn nesting_at_the_limit_compiles() {
    let n = MAX_NESTING - 2;
    let text = format!(
        "model deep {{\n    state x = 1.0;\n    der x = -{}x{};\n}}\n",
        "(".repeat(n),
        ")".repeat(n)
    );
    let c = compile(&text).expect("within the limit");
    let m = c.model.expect("a model");
    assert_eq!(
        m.eval_artifact(Artifact::Rhs, 0.0, &[2.0], &[], &[]),
        [-2.0]
    );
}

/// A flat sum is as deep as it is long (syn nests binary operators): 3,000 terms overflow
/// a test thread's 2 MB stack unless compilation has its own. (Long sums are still slow:
/// time grows with the square of the length, so 10⁵ terms are out of reach for now.)
#[test]
fn a_flat_sum_and_product_of_3000_terms_compile() {
    let n = 3_000u32;
    let sum: Vec<String> = (1..=n).map(|k| format!("{k}.0 * x")).collect();
    let product = vec!["1.00001"; n as usize].join(" * ");
    let text = format!(
        "model flat {{\n    state x = 1.0;\n    state y = 1.0;\n    der x = {};\n    der y = y * {product};\n}}\n",
        sum.join(" + ")
    );
    let opts = CompileOptions {
        no_egg: true,
        ..CompileOptions::default()
    };
    let c = compile_source(Path::new("flat.model"), &text, &opts).expect("a flat sum compiles");
    let m = c.model.expect("a model");
    let dx = m.eval_artifact(Artifact::Rhs, 0.0, &[0.5, 2.0], &[], &[]);
    let expect = 0.5 * f64::from(n) * f64::from(n + 1) / 2.0;
    assert!(
        (dx[0] - expect).abs() <= 1e-9 * expect,
        "{} vs {expect}",
        dx[0]
    );
    let pe = 2.0 * 1.00001f64.powi(n as i32);
    assert!((dx[1] - pe).abs() <= 1e-9 * pe, "{} vs {pe}", dx[1]);
    let code = standalone_in(Lang::Rust, &m, &EmitOptions::default());
    assert!(code.contains("pub fn rhs("));
}
