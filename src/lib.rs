//! symdyn: the simulation library of the 14-DOF car, and the facade of the workspace.
//!
//! What a user calls: load a scenario ([`scenario::load`], with `key=value` overrides),
//! run it ([`sim::run`]), get the trace and its summary ([`sim::Outcome`]), write the
//! CSV; or run any generated model by name ([`run::run`]). The pipeline lives in
//! [`codegen`] (spec -> Rust), the generated models in [`models`], the integrators in
//! [`runtime`].
//!
//! Layout: [`engine`] (the scenario engine), [`data`] (measured data and the fit),
//! [`tyres`] (tyre property files), [`published`] (published models reproduced),
//! [`any_model`] (any generated model by name), [`cli`] (the command line).
//!
//! Invariants:
//! - The library has no command-line, plotting or thread-pool dependency: those are the
//!   [`cli`] half (feature `cli`), which the binary and the jobs use.
//! - Errors are values ([`error`]) that name the place to fix (the scenario key, the
//!   file, the state and time), never a command-line flag; nothing panics on user input.
//! - Vehicle knowledge (names of states, the car's controllers, scenarios) lives here,
//!   never in the runtime, which sees only a `System`.

pub use symdyn_codegen as codegen;
pub use symdyn_jit as jit;
pub use symdyn_models as models;
pub use symdyn_runtime as runtime;

pub mod any_model;
#[cfg(feature = "cli")]
pub mod cli;
pub mod data;
pub mod engine;
pub mod error;
pub mod procedures;
pub mod published;
pub mod tyres;

// The modules by their own names too (`symdyn::scenario`, `symdyn::fit`, ...): the paths
// tests, the Python package and users call.
pub use any_model::{linearize, run};
pub use data::{fit, measured, params};
pub use engine::{bump, control, nmpc, output, road, scenario, sim, steer, sweep, vehicle};
pub use published::{commonroad, lfdm};
pub use tyres::tyre;

#[cfg(feature = "cli")]
pub use cli::{jobs, plot};
/// The FMI 2.0 layer and its exporter (`symdyn fmu`).
#[cfg(feature = "cli")]
pub use symdyn_fmi as fmi;
