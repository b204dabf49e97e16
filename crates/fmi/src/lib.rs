//! The FMI 2.0 C interface of symdyn's FMUs (`fmi2.rs`), compiled here against the
//! quarter car so that the workspace builds, lints and tests it.
//!
//! `symdyn fmu` writes a crate per model whose `lib.rs` holds a `config` module and
//! includes a freshly generated `model.rs` and this crate's `src/fmi2.rs` by path, and
//! builds it as a `cdylib`: the shared library of the FMU. So `fmi2.rs` may use only
//! `crate::model` (the generated API), `crate::config` and `symdyn-runtime`.
//!
//! A co-simulation of this build's quarter car as an importer drives it, through the C
//! entry points: a 1 cm road step, and the body settles on it (springs in series):
//!
//! ```
//! use std::ptr::null_mut;
//! use symdyn_fmi::fmi2::*;
//! use symdyn_fmi::model::{input, state};
//!
//! let guid = std::ffi::CString::new(symdyn_fmi::config::GUID).unwrap();
//! let cb = CallbackFunctions { logger: None, allocate_memory: None, free_memory: None,
//!                              step_finished: None, component_environment: null_mut() };
//! unsafe {
//!     let c = fmi2Instantiate(c"qc".as_ptr(), CO_SIMULATION, guid.as_ptr(), c"".as_ptr(),
//!                             &cb, 0, 0);
//!     assert!(!c.is_null());
//!     assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
//!     assert_eq!(fmi2EnterInitializationMode(c), OK);
//!     assert_eq!(fmi2ExitInitializationMode(c), OK);
//!     let z_r = [(Layout::INPUT + input::z_r) as u32];
//!     assert_eq!(fmi2SetReal(c, z_r.as_ptr(), 1, [0.01].as_ptr()), OK);
//!     for k in 0..500 {
//!         assert_eq!(fmi2DoStep(c, k as f64 * 0.01, 0.01, 1), OK);
//!     }
//!     let z_s = [(Layout::STATE + state::z_s) as u32];
//!     let mut v = [0.0];
//!     assert_eq!(fmi2GetReal(c, z_s.as_ptr(), 1, v.as_mut_ptr()), OK);
//!     assert!((v[0] - 0.01).abs() < 1e-4, "{v:?}");
//!     fmi2FreeInstance(c);
//! }
//! ```

include!(concat!(env!("OUT_DIR"), "/quarter_car.rs"));

/// The model this test build wraps.
pub use quarter_car as model;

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
