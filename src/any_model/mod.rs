//! Any generated model by name: a run with any integrator, and its linearisation.

pub mod linearize;
pub mod run;
pub mod spec;
