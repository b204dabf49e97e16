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

/// A flat sum is as deep as it is long (syn nests binary operators): 10⁵ terms overflow
/// a test thread's 2 MB stack unless compilation has its own, and took minutes while
/// every node's span was computed up front (syn prints a node to find its span).
#[test]
fn a_flat_sum_and_product_of_100000_terms_compile() {
    let n = 100_000u32;
    let sum: Vec<String> = (1..=n).map(|k| format!("{k}.0 * x")).collect();
    let product = vec!["(1.0 + 1.0e-5 * y)"; n as usize].join(" * ");
    let text = format!(
        "model flat {{\n    state x = 1.0;\n    state y = 1.0;\n    der x = {};\n    der y = {product};\n}}\n",
        sum.join(" + ")
    );
    let opts = CompileOptions {
        no_egg: true,
        ..CompileOptions::default()
    };
    let c = compile_source(Path::new("flat.model"), &text, &opts).expect("a flat sum compiles");
    let m = c.model.expect("a model");
    let (x, y) = (0.5, 2.0);
    let dx = m.eval_artifact(Artifact::Rhs, 0.0, &[x, y], &[], &[]);
    let nf = f64::from(n);
    let expect = x * nf * (nf + 1.0) / 2.0;
    assert!(
        (dx[0] - expect).abs() <= 1e-9 * expect,
        "{} vs {expect}",
        dx[0]
    );
    // d/dy (1 + a y)^n = n a (1 + a y)^(n-1), in closed form.
    let a = 1.0e-5;
    let pe = (1.0 + a * y).powf(nf);
    assert!((dx[1] - pe).abs() <= 1e-9 * pe, "{} vs {pe}", dx[1]);
    let rj = m.eval_artifact(Artifact::RhsAndJacobian, 0.0, &[x, y], &[], &[]);
    let dj = nf * a * (1.0 + a * y).powf(nf - 1.0);
    assert_eq!(rj.len(), 4, "rhs, then the non-zeros d/dx and d/dy");
    let sx = nf * (nf + 1.0) / 2.0;
    assert!((rj[2] - sx).abs() <= 1e-9 * sx, "{} vs {sx}", rj[2]);
    assert!((rj[3] - dj).abs() <= 1e-9 * dj, "{} vs {dj}", rj[3]);
    let code = standalone_in(Lang::Rust, &m, &EmitOptions::default());
    assert!(code.contains("pub fn rhs("));
}

/// Each `if` takes the previous one in its branch, so the emitted branch blocks nest
/// 3,000 deep: emission (and its formatting) has the compile stack too.
#[test]
fn a_chain_of_3000_ifs_emits() {
    let n = 3_000;
    let mut text = String::from("model chain {\n    state x = 1.0;\n    let a0 = x;\n");
    for k in 1..=n {
        text.push_str(&format!(
            "    let a{k} = if x > -{k}.0 {{ a{} * 1.0001 }} else {{ 0.0 }};\n",
            k - 1
        ));
    }
    text.push_str(&format!("    der x = -a{n};\n}}\n"));
    let c = compile_source(Path::new("chain.model"), &text, &CompileOptions::default())
        .expect("a chain of ifs compiles");
    let m = c.model.expect("a model");
    let dx = m.eval_artifact(Artifact::Rhs, 0.0, &[0.5], &[], &[]);
    let expect = -0.5 * 1.0001f64.powi(n);
    assert!(
        (dx[0] - expect).abs() <= 1e-9 * expect.abs(),
        "{} vs {expect}",
        dx[0]
    );
    for lang in [Lang::Rust, Lang::C] {
        let code = standalone_in(lang, &m, &EmitOptions::default());
        assert!(
            code.matches("if ").count() >= n as usize,
            "{lang:?}: every if is emitted"
        );
    }
}

/// A flat sum of 10⁵ distinct terms (sines, powers, products of the states) through the
/// whole pipeline, egg included: lowering asked for the value of every `powi` exponent
/// by a pass over the whole graph, which made it quadratic (33 s for `symdyn check`; 4 s
/// now). The rhs and its Jacobian equal the sums computed term by term here.
#[test]
fn a_sum_of_100000_distinct_terms_compiles_with_egg() {
    let n = 100_000u32;
    let terms: Vec<String> = (1..=n)
        .map(|k| match k % 3 {
            0 => format!("(x * {k}.0e-5).sin()"),
            1 => format!("(y + {k}.0e-5).powi(2)"),
            _ => format!("x * y * (z + {k}.0e-5)"),
        })
        .collect();
    let text = format!(
        "model flat {{\n    state x = 1.0;\n    state y = 0.5;\n    state z = 0.25;\n    \
         der x = {};\n    der y = -y;\n    der z = -z;\n}}\n",
        terms.join(" + ")
    );
    let c = compile(&text).expect("a flat sum compiles");
    let m = c.model.expect("a model");
    let (x, y, z) = (0.3, 0.7, -0.2);
    let (mut f, mut fx, mut fy, mut fz) = (0.0, 0.0, 0.0, 0.0);
    for k in 1..=n {
        let c = f64::from(k) * 1e-5;
        match k % 3 {
            0 => {
                f += (x * c).sin();
                fx += c * (x * c).cos();
            }
            1 => {
                f += (y + c).powi(2);
                fy += 2.0 * (y + c);
            }
            _ => {
                f += x * y * (z + c);
                fx += y * (z + c);
                fy += x * (z + c);
                fz += x * y;
            }
        }
    }
    let rj = m.eval_artifact(Artifact::RhsAndJacobian, 0.0, &[x, y, z], &[], &[]);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
    assert!(close(rj[0], f), "rhs {} vs {f}", rj[0]);
    let row0: Vec<(usize, f64)> = m
        .jac
        .iter()
        .zip(&rj[3..])
        .filter(|((i, _, _), _)| *i == 0)
        .map(|((_, j, _), v)| (*j, *v))
        .collect();
    let want = [fx, fy, fz];
    assert_eq!(row0.len(), 3, "d/dx, d/dy, d/dz of the sum: {row0:?}");
    for (j, v) in row0 {
        assert!(close(v, want[j]), "d rhs0 / d x{j}: {v} vs {}", want[j]);
    }
}
