//! The ESC's reference model, generated at build time from its spec (nothing generated
//! is committed): the linear single track, `no_std` maths, the rhs the controller
//! integrates and the outputs it reads.

use symdyn_codegen::{Builder, Function};

fn main() -> Result<(), symdyn_codegen::BuildError> {
    Builder::new("../../model-spec/controllers/esc_reference.model")
        .no_std()
        .inline_maths(false)
        .only(&[Function::Rhs, Function::Outputs])
        .module("reference")
        .write_to_out_dir("reference.rs")?;
    Ok(())
}
