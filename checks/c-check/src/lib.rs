//! The C99 headers of every model of `model-spec/` (and `tests/specs/builtins.model`),
//! in `double` and in `float`, written by `build.rs` with `symdyn codegen --lang c`, compiled
//! by the system C compiler with `-std=c99 -Wall -Wextra -Wpedantic -Werror`, and exposed
//! here through uniform wrappers (parameters as an array in `PARAM_NAMES` order) so the
//! tests can compare every function with the Rust output.

#![allow(clippy::missing_safety_doc)]

/// A wrapper `(t, x, u, p, out)`, parameters as an array in `PARAM_NAMES` order.
pub type CFn = unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *mut f64);

/// The wrappers of one model in `double`.
#[derive(Clone, Copy)]
pub struct CModel {
    /// The model's name.
    pub name: &'static str,
    /// `(t, x, u, p, dx)`
    pub rhs: CFn,
    /// `(t, x, u, p, jac)` row-major
    pub jacobian: CFn,
    /// `(t, x, u, p, vals)`
    pub jacobian_sparse: CFn,
    /// `(t, x, u, p, b)` row-major
    pub input_jacobian: CFn,
    /// `(t, x, u, p, y)`
    pub outputs: CFn,
    /// `(t, x, u, p, c)` row-major
    pub output_jacobian: CFn,
    /// `(t, x, u, p, d)` row-major
    pub output_input_jacobian: CFn,
    /// `(t, x, u, p, dfdp)` row-major; `None` for a model without parameter Jacobians.
    pub param_jacobian: Option<CFn>,
    /// `(t, x, u, p, dydp)` row-major; `None` likewise.
    pub output_param_jacobian: Option<CFn>,
    /// `(t, x, u, p, dx, jac)`
    pub rhs_and_jacobian:
        unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *mut f64, *mut f64),
    /// `NAME_params_validate`: -1, or the index of the first parameter out of bounds.
    pub validate: unsafe extern "C" fn(*const f64) -> i32,
}

/// The `float` header's `rhs` of one model.
#[derive(Clone, Copy)]
pub struct CModelF32 {
    /// The model's name.
    pub name: &'static str,
    /// `(t, x, u, p, dx)`
    pub rhs: unsafe extern "C" fn(f32, *const f32, *const f32, *const f32, *mut f32),
}

include!(concat!(env!("OUT_DIR"), "/bindings.rs"));
