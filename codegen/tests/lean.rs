//! The registry's emission is lean: a model module carries no kernels of its own (the
//! crate's one `symdyn_kernels` holds them), a body without lanes has no AVX2 copy, the
//! shared Jacobian body is instantiated by the two fused functions only, and every large
//! function sits in a submodule of its own (its own codegen unit).

use std::path::Path;

use symdyn_codegen::emit::{module, module_sharing_kernels, shared_kernels};
use symdyn_codegen::{compile_file, CompileOptions, EmitOptions};

fn compiled(spec: &str) -> symdyn_codegen::Model {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../model-spec")
        .join(spec);
    compile_file(&spec, &CompileOptions::default())
        .expect("the spec compiles")
        .model
        .expect("a model")
}

#[test]
fn modules_share_one_copy_of_the_kernels() {
    let opts = EmitOptions::default();
    let m = compiled("vehicle/vehicle14_magic_formula.model");
    let own = module(&m, &opts);
    let shared = module_sharing_kernels(&m, &opts);
    let kernels = shared_kernels(&opts);
    for k in [
        "fn symdyn_atan(",
        "fn symdyn_exp(",
        "fn symdyn_has_avx2(",
        "fn symdyn_atan_wide",
    ] {
        assert!(own.contains(k), "{k} in a module of its own");
        assert!(!shared.contains(k), "{k} still in the sharing module");
        assert_eq!(kernels.matches(k).count(), 1, "{k} once in symdyn_kernels");
    }
    assert!(shared.contains("use crate::symdyn_kernels::*;"));
    // The large bodies are each in a submodule, re-exported under their names.
    assert!(shared.contains("mod symdyn_f_rhs {") && shared.contains("pub use symdyn_f_rhs::rhs;"));
    // Fewer lines (the bodies, one level deeper, carry more indentation).
    assert!(shared.lines().count() + 1000 < own.lines().count());
}

#[test]
fn the_jacobian_only_functions_call_their_fused_twins() {
    let m = compiled("vehicle/vehicle14_magic_formula.model");
    let src = module(&m, &EmitOptions::default());
    let body_of = |f: &str| {
        let i = src.find(&format!("pub fn {f}(")).expect(f);
        let rest = &src[i..];
        rest[..rest.find("\n    }\n").expect("end of fn")].to_string()
    };
    assert!(
        body_of("jacobian_sparse").contains("rhs_and_jacobian_sparse(t, x, u, p, &mut dx, vals)")
    );
    assert!(body_of("jacobian").contains("rhs_and_jacobian(t, x, u, p, &mut dx, jac)"));
    // Only the fused ones inline the shared body.
    assert_eq!(src.matches("rhs_and_jacobian_with::<").count(), 2);
}

#[test]
fn a_body_without_lanes_has_no_avx2_copy() {
    // The damped oscillator is plain arithmetic: no lane groups, no packs.
    let m = compiled("damped_oscillator.model");
    let src = module(&m, &EmitOptions::default());
    for f in ["rhs", "outputs", "input_jacobian"] {
        let i = src.find(&format!("pub fn {f}(")).expect(f);
        let body = &src[i..];
        let body = &body[..body.find("\n    }\n").expect("end of fn")];
        assert!(
            !body.contains("symdyn_avx2"),
            "an AVX2 copy of the scalar {f}"
        );
    }
    // The car's tyre atans are lane groups: its rhs keeps the copy.
    let car = module(
        &compiled("vehicle/vehicle14_magic_formula.model"),
        &EmitOptions::default(),
    );
    let rhs = &car[car.find("pub fn rhs(").unwrap()..];
    assert!(rhs[..rhs.find("\n    }\n").unwrap()].contains("symdyn_avx2"));
}
