//! The controller's model, generated at build time from the spec (nothing generated is
//! committed): the 14-DOF car with Magic Formula tyres, `no_std` maths, and only the
//! `outputs` function the controller calls.

use symdyn_codegen::{Builder, Function};

fn main() -> Result<(), symdyn_codegen::BuildError> {
    Builder::new("../../model-spec/vehicle/vehicle14_magic_formula.model")
        .no_std()
        .inline_maths(false)
        .only(&[Function::Outputs])
        .module("vehicle")
        .write_to_out_dir("vehicle.rs")?;
    Ok(())
}
