//! `symdyn commonroad-init MODEL`: CommonRoad's `init_*` functions, the full initial state
//! of a CommonRoad model from its short one (`symdyn::commonroad::init`).

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `symdyn commonroad-init`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// ks, kst, st, std or mb (or commonroad_ks, ...).
    pub model: String,
    /// The short state, comma-separated: x,y,delta,v,psi (ks, kst) or
    /// x,y,delta,v,psi,psi_dot,beta (st, std, mb).
    #[arg(long, allow_hyphen_values = true)]
    pub state: String,
    /// KST: the trailer's hitch angle [rad].
    #[arg(long, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// CommonRoad vehicle 1-3 (4 for kst); without it the spec's defaults (vehicle 2,
    /// vehicle 4 for kst).
    #[arg(long)]
    pub vehicle: Option<u32>,
    /// A parameter file (TOML or JSON by name), applied after --vehicle.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// text (`name = value` lines) or json (`model`, `states`, `x0` in the model's order).
    #[arg(long, default_value = "text")]
    pub format: String,
}

impl Args {
    /// Prints the initial state.
    pub fn run(self) -> ExitCode {
        match self.job() {
            Ok(s) => {
                print!("{s}");
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(&e),
        }
    }

    fn job(&self) -> Result<String, String> {
        let info = crate::commonroad::model(&self.model)?;
        let s: Vec<f64> = self
            .state
            .split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("--state: `{v}` is not a number"))
            })
            .collect::<Result<_, _>>()?;
        let mut p = match self.vehicle {
            Some(v) => crate::commonroad::vehicle_params(v, &self.model)?,
            None => info.param_defaults.to_vec(),
        };
        if let Some(f) = &self.params {
            for (k, v) in
                crate::params::load(f, info.param_names).map_err(|e| format!("--params {e}"))?
            {
                p[k] = v;
            }
        }
        let x = crate::commonroad::init(&self.model, &s, self.alpha, &p)?;
        match self.format.as_str() {
            "text" => Ok(info
                .state_names
                .iter()
                .zip(&x)
                .map(|(n, v)| format!("{n} = {v:?}\n"))
                .collect()),
            "json" => serde_json::to_string_pretty(&serde_json::json!({
                "model": info.name,
                "states": info.state_names,
                "x0": x,
            }))
            .map(|s| s + "\n")
            .map_err(|e| e.to_string()),
            f => Err(format!("--format {f}: text or json")),
        }
    }
}
