//! The FMI 2.0 C interface of symdyn's FMUs (`fmi2.rs`), compiled here against the
//! quarter car so that the workspace builds, lints and tests it.
//!
//! `symdyn fmu` writes a crate per model whose `lib.rs` holds a `config` module and
//! includes a freshly generated `model.rs` and this crate's `src/fmi2.rs` by path, and
//! builds it as a `cdylib`: the shared library of the FMU. So `fmi2.rs` may use only
//! `crate::model` (the generated API), `crate::config` and `symdyn-runtime`.

/// The model this test build wraps.
pub use symdyn_models::quarter_car as model;

/// What `symdyn fmu` writes per export.
pub mod config {
    use symdyn_runtime::any::Method;

    /// Must equal the `guid` of modelDescription.xml.
    pub const GUID: &str = "{symdyn-test-quarter-car}";
    /// The integrator of `fmi2DoStep` (`--cs-method`).
    pub const CS_METHOD: Method = Method::Rosenbrock;
    /// Its fixed step, if any (`--cs-step`).
    pub const CS_STEP: Option<f64> = None;
}

pub mod fmi2;

#[cfg(feature = "export")]
pub mod export;
