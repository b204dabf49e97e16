//! The estimator's planar model, generated at build time from its spec (nothing
//! generated is committed): `no_std` maths, and only the functions the EKF calls (the
//! discrete map's rhs and Jacobians, the measurement model and its Jacobian).

use symdyn_codegen::{Builder, Function};

fn main() -> Result<(), symdyn_codegen::BuildError> {
    // The spec sits in the package (`spec/`, links to `model-spec/` in the repository) so
    // that the published crate builds on its own.
    Builder::new("spec/estimator/planar3.model")
        .no_std()
        .inline_maths(false)
        .only(&[
            Function::Rhs,
            Function::Jacobian,
            Function::InputJacobian,
            Function::Outputs,
            Function::OutputJacobian,
        ])
        .write_to_out_dir("planar3.rs")?;
    Ok(())
}
