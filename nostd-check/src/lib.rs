//! Proof that `symdyn codegen --no-std` output builds in a `#![no_std]` crate.
//!
//! The modules are committed outputs of `symdyn codegen SPEC --no-std` (the models of
//! `model-spec/`, and `tests/specs/builtins.model`, which uses every builtin);
//! the test `tests/nostd.rs` of the root crate checks that they equal fresh output
//! (`SYMDYN_BLESS=1 cargo test --test nostd` rewrites them) and that they compute what
//! the `std` build computes. `*_f32.rs` are `--float f32 --no-std` outputs,
//! `builtins_inline.rs` is `--math inline --no-std`.
//!
//! [`rk4_step_with_sensitivities`] and [`rk4_simulate`] step a model with
//! `symdyn-runtime` built without its `std` feature, which is what a controller does.

#![no_std]

#[rustfmt::skip]
#[path = "builtins.rs"]
pub mod builtins;
#[rustfmt::skip]
#[path = "builtins_inline.rs"]
pub mod builtins_inline;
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

use symdyn_runtime::discrete::{Discrete, DiscreteError, DiscreteMethod};
use symdyn_runtime::{generated_model, generated_system, Integrator, Rk4, SimError};

/// One RK4 step of the quarter car with its exact sensitivities, as an estimator
/// calls it in a control frame: `x⁺`, `A_d`, `B_d`.
#[allow(clippy::type_complexity)]
pub fn rk4_step_with_sensitivities(
    x: &[f64; quarter_car::N_STATES],
    u: &[f64; quarter_car::N_INPUTS],
    h: f64,
) -> Result<
    (
        [f64; quarter_car::N_STATES],
        [[f64; quarter_car::N_STATES]; quarter_car::N_STATES],
        [[f64; quarter_car::N_INPUTS]; quarter_car::N_STATES],
    ),
    DiscreteError,
> {
    let model = generated_model!(quarter_car, quarter_car::Params::DEFAULT);
    let d = Discrete::new(model, DiscreteMethod::Rk4, h)?;
    let mut out = ([0.0; 4], [[0.0; 4]; 4], [[0.0; 1]; 4]);
    d.step_with_sensitivities(0.0, x, u, &mut out.0, &mut out.1, &mut out.2)?;
    Ok(out)
}

/// `steps` RK4 steps of the quarter car on a constant road height with the runtime's
/// integrator.
pub fn rk4_simulate(z_r: f64, h: f64, steps: u32) -> Result<[f64; 4], SimError> {
    let mut sys = generated_system!(quarter_car, quarter_car::Params::DEFAULT, |_, _| [z_r]);
    let mut rk = Rk4::with_step(h);
    let (mut t, mut x) = (0.0, quarter_car::X0);
    for _ in 0..steps {
        let stop = t + h;
        rk.step(&mut sys, &mut t, &mut x, stop)?;
    }
    Ok(x)
}
