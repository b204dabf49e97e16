//! `symdyn linearize MODEL`: A, B, C, D at a point, A_d and B_d with `--dt`, the modes.

use std::process::ExitCode;

use super::{parse_kv, parse_method};
use crate::linearize::{linearize, LinearizeArgs};
use crate::runtime::Method;

/// Arguments of `symdyn linearize`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model name (see `symdyn models`), or a spec file (`FILE.model`, compiled now).
    pub model: String,
    /// State of the point, STATE=VALUE (repeatable; others from X0).
    #[arg(long = "x0", value_parser = parse_kv)]
    pub x0: Vec<(String, f64)>,
    /// Input at the point, INPUT=VALUE (repeatable; others zero).
    #[arg(long = "input", value_parser = parse_kv)]
    pub input: Vec<(String, f64)>,
    /// Parameter override, PARAM=VALUE (repeatable).
    #[arg(long = "set", value_parser = parse_kv)]
    pub set: Vec<(String, f64)>,
    /// Step of the discrete map (s): adds A_d and B_d.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Method of the discrete map: euler, rk4, backward-euler.
    #[arg(long, default_value = "rk4", value_parser = parse_method)]
    pub method: Method,
    /// text (tables) or json (matrices as row-major nested arrays).
    #[arg(long, default_value = "text", value_parser = ["text", "json"])]
    pub format: String,
}

impl Args {
    /// Linearises and prints in the chosen format.
    pub fn run(self) -> ExitCode {
        let json = self.format == "json";
        let args = LinearizeArgs {
            model: self.model,
            x0: self.x0,
            input: self.input,
            set: self.set,
            dt: self.dt,
            method: self.method,
        };
        match linearize(&args) {
            Ok(l) if json => {
                println!("{}", l.to_json());
                ExitCode::SUCCESS
            }
            Ok(l) => {
                print!("{}", l.render_text());
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(&e.to_string()),
        }
    }
}
