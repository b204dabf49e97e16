//! symdyn-models: the code generated from `model-spec/` at build time.
//!
//! Each model `NAME` is a module `NAME` with the generated API of DESIGN.md (`rhs`,
//! `jacobian`, `jacobian_sparse`, `input_jacobian`, `outputs`, `rhs_and_jacobian`, ...).
//! [`MODELS`] lists them all behind slice-based function pointers, for tools that pick a
//! model by name at run time.
//!
//! The crate is `no_std`. With the default `std` feature, transcendental functions are
//! `f64`'s own (the platform's libm); without it, they come from the `libm` crate.
//!
//! Invariants: nothing here is written by hand but [`find`] (the registry's types and
//! macros are symdyn-models-core's, re-exported); a spec error fails
//! the build with its `file:line:col`; the generated functions allocate nothing, never
//! panic and have no loops but the bounded binary search of a lookup table.
//! `model-spec/lfdm/` is not here: the `lfdm-models` crate generates it.

#![no_std]
// Emitted code: its modules already allow what generated code trips, and a crate-level
// allow lets rustc skip clippy's lint passes altogether (`cargo clippy` of this crate
// 77 s -> 26 s). The hand-written registry types are in symdyn-models-core, linted.
#![allow(clippy::all)]

#[cfg(feature = "std")]
extern crate std;

pub use symdyn_models_core::*;

/// The model named `name`.
pub fn find(name: &str) -> Option<&'static ModelInfo> {
    MODELS.iter().find(|m| m.name == name)
}

include!(concat!(env!("OUT_DIR"), "/models.rs"));
