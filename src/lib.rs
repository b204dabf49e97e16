//! symdyn: the simulation library of the 14-DOF car, and the facade of the workspace.
//!
//! What a user calls: load a scenario ([`scenario::load`], with `key=value` overrides),
//! run it ([`sim::run`]), get the trace and its summary ([`sim::Outcome`]), write the
//! CSV; or run any generated model by name ([`run::run`]). The pipeline lives in
//! [`codegen`] (spec -> Rust), the generated models in [`models`], the integrators in
//! [`runtime`].
//!
//! Invariants:
//! - The library has no command-line, plotting or thread-pool dependency: those are the
//!   [`cli`] half (feature `cli`), which the binary and the jobs use.
//! - Errors are values ([`error`]) that name the place to fix (the scenario key, the
//!   file, the state and time), never a command-line flag; nothing panics on user input.
//! - Vehicle knowledge (names of states, the car's controllers, scenarios) lives here,
//!   never in the runtime, which sees only a `System`.

pub use symdyn_codegen as codegen;
pub use symdyn_models as models;
pub use symdyn_runtime as runtime;

pub mod bump;
#[cfg(feature = "cli")]
pub mod cli;
pub mod control;
pub mod error;
pub mod fit;
pub mod lfdm;
pub mod linearize;
pub mod measured;
pub mod nmpc;
pub mod output;
pub mod params;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod tyre;
pub mod vehicle;

#[cfg(feature = "cli")]
pub use cli::{jobs, plot};
/// The FMI 2.0 layer and its exporter (`symdyn fmu`).
#[cfg(feature = "cli")]
pub use symdyn_fmi as fmi;
