//! Generates the controller's model from its spec into `OUT_DIR` on every build where
//! the spec (or a file it `use`s) changed; a spec error is this build's error, with
//! its `file:line:col`.

use symdyn_codegen::{Builder, Function};

fn main() -> Result<(), symdyn_codegen::BuildError> {
    Builder::new("../../model-spec/quarter_car.model")
        .no_std()
        .only(&[Function::Rhs, Function::Jacobian, Function::InputJacobian])
        .module("car")
        .write_to_out_dir("car.rs")?;
    Ok(())
}
