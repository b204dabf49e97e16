//! `symdyn run MODEL --t-end T`: any generated model from its X0 with constant inputs.

use std::path::PathBuf;
use std::process::ExitCode;

use super::{parse_kv, parse_method};
use crate::run::{run, RunArgs};
use crate::runtime::Method;

/// Arguments of `symdyn run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model name (see `symdyn models`), or a spec file (`FILE.model`, compiled now).
    pub model: String,
    /// euler, rk4, dopri5, backward-euler, sdirk2, rosenbrock, radau5,
    /// semi-implicit-euler.
    #[arg(long, default_value = "radau5", value_parser = parse_method)]
    pub integrator: Method,
    /// End time (s).
    #[arg(long)]
    pub t_end: f64,
    /// Relative tolerance of the adaptive methods [default: 1e-6]; for euler and rk4,
    /// the threshold of the local-error warning [default: 1e-2].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, likewise [default: 1e-9; euler and rk4: 1e-3].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Fixed step (s) (required by euler, rk4, backward-euler; makes sdirk2,
    /// rosenbrock and radau5 fixed-step).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Parameter file (TOML or JSON, by parameter name; a table prefixes its keys:
    /// `[tyre] jw = 4.5` is `tyre_jw`), applied before --set.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Parameter override, PARAM=VALUE (repeatable).
    #[arg(long = "set", value_parser = parse_kv)]
    pub set: Vec<(String, f64)>,
    /// Initial state override, STATE=VALUE (repeatable).
    #[arg(long = "x0", value_parser = parse_kv)]
    pub x0: Vec<(String, f64)>,
    /// Constant input, INPUT=VALUE (repeatable).
    #[arg(long = "input", value_parser = parse_kv)]
    pub input: Vec<(String, f64)>,
    /// Jacobians by finite differences instead of the generated ones.
    #[arg(long)]
    pub fd_jacobian: bool,
    /// CSV of every step.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Step limit.
    #[arg(long, default_value_t = 10_000_000)]
    pub max_steps: u64,
}

impl Args {
    /// Integrates and prints the final state and the statistics.
    pub fn run(self) -> ExitCode {
        let mut set = Vec::new();
        if let Some(f) = &self.params {
            let info = match crate::any_model::spec::find(&self.model, false) {
                Ok(info) => info,
                Err(e) => return super::fail(&e),
            };
            match crate::params::load(f, info.param_names) {
                Ok(v) => set.extend(
                    v.into_iter()
                        .map(|(k, x)| (info.param_names[k].to_string(), x)),
                ),
                Err(e) => return super::fail(&format!("--params {e}")),
            }
        }
        set.extend(self.set);
        let args = RunArgs {
            model: self.model,
            integrator: self.integrator,
            t_end: self.t_end,
            rtol: self.rtol,
            atol: self.atol,
            dt: self.dt,
            set,
            x0: self.x0,
            input: self.input,
            fd_jacobian: self.fd_jacobian,
            out: self.out,
            max_steps: self.max_steps,
        };
        // The library says what is wrong; the command line adds which flag fixes it.
        let hint = if args.integrator.needs_step() && args.dt.is_none() {
            " (give --dt)"
        } else if !(args.t_end.is_finite() && args.t_end > 0.0) {
            " (--t-end)"
        } else {
            ""
        };
        match run(&args) {
            Ok(r) => {
                print!("{}", r.render());
                if let Some(w) = r.accuracy_warning() {
                    eprintln!("warning: {w}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(&format!("{e}{hint}")),
        }
    }
}
