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
    /// Run again on every save of the spec file (and the files it `use`s) or --params:
    /// each changed final value beside its last one. A spec error prints its
    /// diagnostics and waits for the next save.
    #[arg(long)]
    pub watch: bool,
}

impl Args {
    /// Integrates and prints the final state and the statistics.
    pub fn run(self) -> ExitCode {
        if self.watch {
            let files = || {
                let mut v = Vec::new();
                if crate::any_model::spec::is_spec_file(&self.model) {
                    v.extend(crate::any_model::spec::files(std::path::Path::new(
                        &self.model,
                    )));
                }
                v.extend(self.params.clone());
                v
            };
            return crate::cli::watch::watch(files, || {
                self.job()
                    .map(|(text, warnings)| crate::cli::watch::Printed {
                        text,
                        warnings,
                        files: self.out.clone().into_iter().collect(),
                    })
            });
        }
        match self.job() {
            Ok((text, warnings)) => {
                print!("{text}");
                for w in warnings {
                    eprintln!("warning: {w}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(&e),
        }
    }

    /// One run: the rendered result and its warnings, or the error.
    fn job(&self) -> Result<(String, Vec<String>), String> {
        let mut set = Vec::new();
        if let Some(f) = &self.params {
            let info = crate::any_model::spec::find(&self.model, false)?;
            match crate::params::load(f, info.param_names) {
                Ok(v) => set.extend(
                    v.into_iter()
                        .map(|(k, x)| (info.param_names[k].to_string(), x)),
                ),
                Err(e) => return Err(format!("--params {e}")),
            }
        }
        set.extend(self.set.clone());
        let args = RunArgs {
            model: self.model.clone(),
            integrator: self.integrator,
            t_end: self.t_end,
            rtol: self.rtol,
            atol: self.atol,
            dt: self.dt,
            set,
            x0: self.x0.clone(),
            input: self.input.clone(),
            fd_jacobian: self.fd_jacobian,
            out: self.out.clone(),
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
        let r = run(&args).map_err(|e| format!("{e}{hint}"))?;
        Ok((r.render(), r.accuracy_warning().into_iter().collect()))
    }
}
