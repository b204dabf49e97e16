//! The subcommands of `symdyn`, one module each: its arguments (`Args`, a clap
//! derive) and `run`, which prints, writes and returns the exit status. The binary
//! (`src/main.rs`) only parses and dispatches; the work is in the library's modules.

use std::process::ExitCode;

use crate::runtime::Method;
use crate::vehicle::Variant;

pub mod bump;
pub mod check;
pub mod codegen;
pub mod commonroad;
pub mod compare;
pub mod fit;
pub mod fmu;
pub mod linearize;
pub mod models;
pub mod procedure;
pub mod replay;
pub mod report;
pub mod run;
pub mod scenarios;
pub mod simulate;
pub mod sweep;
pub mod sweep_merge;
pub mod tyre;

/// `on` or `off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    /// Switched on.
    On,
    /// Switched off.
    Off,
}

impl OnOff {
    /// `Some(true)` for on: what the scenario overrides take.
    pub fn flag(o: Option<OnOff>) -> Option<bool> {
        o.map(|a| a == OnOff::On)
    }
}

/// `--driver pure-pursuit|nmpc`.
pub fn parse_driver(s: &str) -> Result<crate::scenario::DriverKind, String> {
    crate::scenario::DriverKind::parse(s)
}

/// Prints a job's report, or its error on standard error.
pub fn finish(r: Result<String, String>) -> ExitCode {
    match r {
        Ok(s) => {
            print!("{s}");
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    }
}

/// Prints `error: MSG` and returns the failure status.
pub fn fail(msg: &str) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::FAILURE
}

/// Parses `NAME=VALUE` with a number for VALUE.
pub fn parse_kv(s: &str) -> Result<(String, f64), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got `{s}`"))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("`{v}` in `{s}` is not a number"))?;
    Ok((k.trim().to_string(), v))
}

/// Parses `KEY=VALUE` (the value stays text: scenario keys take strings too).
pub fn parse_set(s: &str) -> Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected KEY=VALUE, got `{s}`"))?;
    Ok((k.trim().to_string(), v.trim().to_string()))
}

/// The clap adapter of [`Variant`].
pub fn parse_variant(s: &str) -> Result<Variant, String> {
    s.parse()
}

/// The clap adapter of [`Method`].
pub fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
        .map_err(|e: crate::runtime::UnknownMethod| e.to_string())
}
