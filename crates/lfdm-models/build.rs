//! Generates the four UW-SBEL cars of `model-spec/lfdm/` through the build-script API,
//! with only what their scenarios call: the rhs (and with it `position_rhs`, the second
//! stage of semi-implicit Euler), the outputs, and both from one evaluation
//! (`rhs_and_outputs`: the loop reads the lagged quantities and the shift speed from the
//! step's own evaluation). A spec error fails the build with its
//! `file:line:col`.

use symdyn_codegen::{Builder, Function};

fn main() -> Result<(), symdyn_codegen::BuildError> {
    for car in ["sedan18", "hmmwv18", "sedan24", "hmmwv24"] {
        Builder::new(format!("../../model-spec/lfdm/{car}.model"))
            .no_param_jacobians()
            .only(&[Function::Rhs, Function::Outputs, Function::RhsAndOutputs])
            .write_to_out_dir(&format!("{car}.rs"))?;
    }
    Ok(())
}
