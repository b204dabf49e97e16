//! Proof that `symdyn codegen --no-std` output builds in a `#![no_std]` crate.
//!
//! The modules are generated at build time (`build.rs`, through `symdyn_codegen::Builder`
//! with `no_std()`): the small models of `model-spec/`, and `tests/specs/builtins.model`,
//! which uses every builtin; `*_f32` in `f32`, `builtins_inline` with symdyn's inline
//! maths kernels. The root crate's `tests/nostd.rs` checks that they compute what the
//! `std` build computes.
//!
//! [`rk4_step_with_sensitivities`] and [`rk4_simulate`] step a model with
//! `symdyn-runtime` built without its `std` feature, which is what a controller does.

#![no_std]

include!(concat!(env!("OUT_DIR"), "/builtins.rs"));
include!(concat!(env!("OUT_DIR"), "/builtins_inline.rs"));
include!(concat!(env!("OUT_DIR"), "/builtins_f32.rs"));
include!(concat!(env!("OUT_DIR"), "/damped_oscillator.rs"));
include!(concat!(env!("OUT_DIR"), "/quarter_car.rs"));
include!(concat!(env!("OUT_DIR"), "/quarter_car_f32.rs"));
include!(concat!(env!("OUT_DIR"), "/van_der_pol.rs"));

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
