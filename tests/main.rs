//! symdyn's integration tests as one test crate: a module per file of this folder
//! (`autotests = false` in Cargo.toml says why). Each file's own doc comment says what
//! it checks; `common` holds the shared references (the IR interpreter, finite
//! differences, seeds). `cargo test --test integration NAME::` runs one file's tests.

mod common;

mod animate;
mod at_rest;
mod big_models;
mod builtins;
mod c99;
mod cli;
mod commonroad;
mod convergence;
mod discrete;
mod docs;
mod ensemble;
mod estimator;
mod fit;
mod fmu;
mod generated_models;
mod integrators;
mod lfdm;
mod linearize;
mod mcu;
mod nmpc;
mod nostd;
mod output;
mod procedures;
mod ride;
mod rk4;
mod run_time;
mod scenarios;
mod submodels;
mod sweep;
mod tir;
mod tir_car;
mod tyres;
mod units;
mod vehicle;
