//! symdyn-models-twins: every model of `symdyn-models` again, generated at build time by
//! the same script (`generated/build.rs`) for the tests and benches:
//!
//! - `f32::NAME`: in single precision, what `symdyn codegen --float f32` writes, for
//!   firmware on single-precision FPUs (the tests check it against f64);
//! - `unoptimised::NAME` and `unoptimised::MODELS`: without equality saturation (folding
//!   and CSE only), so that the benches measure what egg gains.
//!
//! A crate of its own, a dev-dependency of the root: as features of `symdyn-models` the
//! twins made its test build differ from the one `cargo run`, the Python package and the
//! peers use, and each of those compiled the models again.

#![no_std]
// Emitted code (see symdyn-models): a crate-level allow skips clippy's lint passes.
#![allow(clippy::all)]

#[cfg(feature = "std")]
extern crate std;

pub use symdyn_models_core::*;

include!(concat!(env!("OUT_DIR"), "/models.rs"));
