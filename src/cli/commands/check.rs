//! `symdyn check FILE`: a spec's diagnostics, exit status 1 on error.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::codegen::{compile_file, CompileOptions};

/// Arguments of `symdyn check`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The spec (`*.model`).
    pub file: PathBuf,
}

impl Args {
    /// Compiles the spec and prints its sizes or its rendered diagnostics.
    pub fn run(self) -> ExitCode {
        let file = &self.file;
        match compile_file(file, &CompileOptions::default()) {
            Ok(c) => {
                match c.model {
                    Some(m) => println!(
                        "{}: ok: model `{}` with {} states, {} inputs, {} params, {} outputs, {} Jacobian non-zeros",
                        file.display(),
                        m.name,
                        m.states.len(),
                        m.inputs.len(),
                        m.params.len(),
                        m.outputs.len(),
                        m.jac.len()
                    ),
                    None => println!("{}: ok (library: no model)", file.display()),
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprint!("{e}");
                ExitCode::FAILURE
            }
        }
    }
}
