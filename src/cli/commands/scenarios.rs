//! `symdyn scenarios`: the embedded scenarios, a line each.

use std::process::ExitCode;

use crate::scenario;

/// No arguments.
#[derive(clap::Args, Debug)]
pub struct Args {}

impl Args {
    /// Prints name, speed, duration, integrator and description of each.
    pub fn run(self) -> ExitCode {
        for (name, _) in scenario::EMBEDDED {
            match scenario::load(name, &[]) {
                Ok(sc) => println!(
                    "{:<22} {:>5.0} km/h {:>5.1} s  {:<14} {}",
                    name, sc.speed_kmh, sc.duration, sc.integrator.method, sc.description
                ),
                Err(e) => println!("{name:<22} error: {e}"),
            }
        }
        ExitCode::SUCCESS
    }
}
