//! Readable output: temporaries that hold a surviving spec `let` carry its name, a second
//! one gets `_2`, and a name a target cannot use falls back to `wN`. That the files
//! compile is checked where they are built (tests/builtins.rs, c-check, nostd-check).

use std::path::Path;

use symdyn_codegen::emit::{standalone_in, Lang};
use symdyn_codegen::{compile_file, CompileOptions, EmitOptions, Function};

fn rhs_of(lang: Lang) -> String {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/specs/builtins.model");
    let c = compile_file(&spec, &CompileOptions::default()).expect("the builtins spec compiles");
    let opts = EmitOptions {
        only: Some(vec![Function::Rhs]),
        ..EmitOptions::default()
    };
    standalone_in(lang, c.model.as_ref().expect("a model"), &opts)
}

#[test]
fn rust_temporaries_are_named_after_lets() {
    let src = rhs_of(Lang::Rust);
    for named in [
        "let double = ",
        "let exp = ",
        "let q = ",
        "let q_2 = ",
        "let blk3 = ",
    ] {
        assert!(src.contains(named), "no `{named}` in\n{src}");
    }
    // A parameter of the generated functions and the shape of unnamed temporaries.
    assert!(!src.contains("let jac = "));
    assert_eq!(src.matches("let w1 = ").count(), 1, "one unnamed w1 only");
    assert!(src.contains("dx[state::x3] = "));
    assert!(src.contains("x[state::x0]"));
    assert!(src.contains("u[input::u0]"));
}

#[test]
fn c_temporaries_avoid_keywords_and_maths_functions() {
    let src = rhs_of(Lang::C);
    assert!(src.contains("const double q_2 = "), "{src}");
    assert!(src.contains("const double blk3 = "));
    for bad in ["double double", "double exp ", "double jac "] {
        assert!(!src.contains(bad), "`{bad}` in\n{src}");
    }
}
