//! Proof that `symdyn codegen --no-std` output builds in a `#![no_std]` crate.
//!
//! The modules are committed outputs of `symdyn codegen SPEC --no-std` (the models of
//! `model-spec/`, and `tests/specs/builtins.model`, which uses every builtin);
//! the test `tests/nostd.rs` of the root crate checks that they equal fresh output
//! (`SYMDYN_BLESS=1 cargo test --test nostd` rewrites them) and that they compute what
//! the `std` build computes. `*_f32.rs` are `--float f32 --no-std` outputs.

#![no_std]

#[rustfmt::skip]
#[path = "builtins.rs"]
pub mod builtins;
#[rustfmt::skip]
#[path = "builtins_f32.rs"]
pub mod builtins_f32;
#[rustfmt::skip]
#[path = "damped_oscillator.rs"]
pub mod damped_oscillator;
#[rustfmt::skip]
#[path = "quarter_car.rs"]
pub mod quarter_car;
#[rustfmt::skip]
#[path = "quarter_car_f32.rs"]
pub mod quarter_car_f32;
#[rustfmt::skip]
#[path = "van_der_pol.rs"]
pub mod van_der_pol;
