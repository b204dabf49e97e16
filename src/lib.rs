//! symdyn: the CLI's library half — scenarios, CSV output, and re-exports of the crates.
//!
//! The pipeline lives in [`codegen`] (spec -> Rust), the generated models in [`models`],
//! the integrators in [`runtime`]. This crate wires them to jobs a user runs.

pub use symdyn_codegen as codegen;
pub use symdyn_models as models;
pub use symdyn_runtime as runtime;

pub mod bump;
pub mod control;
pub mod jobs;
pub mod output;
pub mod plot;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod vehicle;
