//! The models this crate proves `no_std`, generated at build time through the build
//! API (nothing generated is committed): the small models of `model-spec/` and the
//! builtins spec (every maths function), in `f64` and `f32`, with libm and with
//! symdyn's inline kernels.

use symdyn_codegen::{Builder, Float};

fn main() -> Result<(), symdyn_codegen::BuildError> {
    let plain = |spec: &str| Builder::new(spec).no_std().inline_maths(false);
    plain("../../model-spec/damped_oscillator.model").write_to_out_dir("damped_oscillator.rs")?;
    plain("../../model-spec/quarter_car.model").write_to_out_dir("quarter_car.rs")?;
    plain("../../model-spec/van_der_pol.model").write_to_out_dir("van_der_pol.rs")?;
    plain("../../tests/specs/builtins.model").write_to_out_dir("builtins.rs")?;
    plain("../../model-spec/quarter_car.model")
        .float(Float::F32)
        .module("quarter_car_f32")
        .write_to_out_dir("quarter_car_f32.rs")?;
    plain("../../tests/specs/builtins.model")
        .float(Float::F32)
        .module("builtins_f32")
        .write_to_out_dir("builtins_f32.rs")?;
    plain("../../tests/specs/builtins.model")
        .inline_maths(true)
        .module("builtins_inline")
        .write_to_out_dir("builtins_inline.rs")?;
    Ok(())
}
