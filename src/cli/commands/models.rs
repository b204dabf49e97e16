//! `symdyn models`: the generated models with their sizes.

use std::process::ExitCode;

/// No arguments.
#[derive(clap::Args, Debug)]
pub struct Args {}

impl Args {
    /// Prints a table: states, inputs, parameters, outputs, Jacobian non-zeros, spec.
    pub fn run(self) -> ExitCode {
        println!(
            "{:<24} {:>6} {:>6} {:>6} {:>7} {:>8}  spec",
            "model", "states", "inputs", "params", "outputs", "jac nnz"
        );
        for m in crate::models::MODELS {
            println!(
                "{:<24} {:>6} {:>6} {:>6} {:>7} {:>8}  model-spec/{}",
                m.name,
                m.n_states(),
                m.n_inputs(),
                m.n_params(),
                m.n_outputs(),
                m.jac_pattern.len(),
                m.spec
            );
        }
        ExitCode::SUCCESS
    }
}
