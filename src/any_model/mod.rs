//! Any model, by registry name or as a spec file compiled at run time: a run with any
//! integrator, and its linearisation.

pub mod linearize;
pub mod run;
pub mod sized;
pub mod spec;
