//! `symdyn fmu MODEL`: an FMI 2.0 FMU of a model (the exporter is `symdyn_fmi::export`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::fmi::export::{export, Kind, Options};

/// Arguments of `symdyn fmu`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A model of model-spec/ by name (see `symdyn models`), or a spec file.
    pub model: String,
    /// Interfaces: me, cs or both.
    #[arg(long, default_value = "both")]
    pub kind: Kind,
    /// The integrator of fmi2DoStep (inputs held over the communication step).
    #[arg(long, default_value = "rosenbrock", value_parser = ["rk4", "rosenbrock", "radau5"])]
    pub cs_method: String,
    /// Fixed integration step of fmi2DoStep (s) (required by rk4; makes rosenbrock
    /// and radau5 fixed-step).
    #[arg(long, value_name = "H")]
    pub cs_step: Option<f64>,
    /// Output directory.
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
}

impl Args {
    /// Resolves the model name to its spec in model-spec/, exports, reports.
    pub fn run(self) -> ExitCode {
        let mut opts = Options::new(self.out);
        opts.kind = self.kind;
        opts.cs_step = self.cs_step;
        opts.cs_method = match self.cs_method.parse() {
            Ok(m) => m,
            Err(e) => return super::fail(&format!("--cs-method: {e}")),
        };
        let model = self.model.as_str();
        let file = Path::new(model);
        let spec = if file.is_file() {
            file.to_path_buf()
        } else if let Some(info) = crate::models::find(model) {
            opts.source_dir.join("model-spec").join(info.spec)
        } else {
            let names: Vec<&str> = crate::models::MODELS.iter().map(|m| m.name).collect();
            let hint = crate::scenario::did_you_mean(model, names.iter().copied())
                .map(|c| format!(" (did you mean `{c}`?)"))
                .unwrap_or_default();
            return super::fail(&format!(
                "`{model}` is neither a spec file nor a model of model-spec/{hint}; models: {}",
                names.join(", ")
            ));
        };
        match export(&spec, &opts) {
            Ok(e) => {
                println!(
                    "wrote {} ({:.0} kB; {:.1} s, of which cargo {:.1} s)",
                    e.path.display(),
                    e.bytes as f64 / 1e3,
                    e.total_seconds,
                    e.build_seconds
                );
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(&e),
        }
    }
}
