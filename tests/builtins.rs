//! A spec that uses every builtin and expression form (`tests/specs/builtins.model`),
//! generated for `std` and for `no_std` + libm, against the IR and finite differences.

use crate::common;

use std_check::{builtins, builtins_chunked, builtins_inline};

use symdyn::models::model_info;

#[test]
fn std_output_matches_ir_and_finite_differences() {
    let model = common::compile("tests/specs/builtins.model");
    let info = model_info!(builtins, "builtins.model");
    common::check_model(&info, &model, 300, 3.0, 7);
}

/// The same spec emitted in chunks of four statements (values across chunks go through
/// the work array, booleans as 1.0/0.0), under the same checks.
#[test]
fn chunked_output_matches_ir_and_finite_differences() {
    let model = common::compile("tests/specs/builtins.model");
    let info = model_info!(builtins_chunked, "builtins.model");
    common::check_model(&info, &model, 300, 3.0, 9);
}

/// With symdyn's own maths kernels (atan, atan2, sin, cos, exp, tanh, ln), under the
/// same checks; std for the rest, and libm for the rest in no_std.
#[test]
fn inline_maths_output_matches_ir_and_finite_differences() {
    let model = common::compile("tests/specs/builtins.model");
    let info = model_info!(builtins_inline, "builtins.model");
    common::check_model(&info, &model, 300, 3.0, 10);
    use nostd_check::builtins_inline as nostd_inline;
    let info = model_info!(nostd_inline, "builtins.model");
    common::check_model(&info, &model, 300, 3.0, 11);
}

#[test]
fn libm_output_matches_ir_and_finite_differences() {
    use nostd_check::builtins;
    let model = common::compile("tests/specs/builtins.model");
    let info = model_info!(builtins, "builtins.model");
    common::check_model(&info, &model, 300, 3.0, 8);
}

#[test]
fn nan_in_the_untaken_branch_does_not_leak() {
    // `guarded = if x2 > 0 { sqrt(x2) } else { 0 }` at x2 = -1: value 0, derivative 0.
    let p = builtins::Params::default();
    let x = [0.1, -0.2, -1.0, 0.4];
    let u = [0.3, 0.2];
    let mut y = [0.0; builtins::N_OUTPUTS];
    builtins::outputs(0.0, &x, &u, &p, &mut y);
    assert_eq!(y[0], 0.0);
    let mut jac = [[0.0; 4]; 4];
    builtins::jacobian(0.0, &x, &u, &p, &mut jac);
    assert!(jac.iter().flatten().all(|v| v.is_finite()));
    let mut dx = [0.0; 4];
    builtins::rhs(0.0, &x, &u, &p, &mut dx);
    assert!(dx.iter().all(|v| v.is_finite()));
}
