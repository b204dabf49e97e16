//! `symdyn simulate [SCENARIO]` (and `symdyn` alone): a scenario on the 14-DOF car.

use std::path::PathBuf;
use std::process::ExitCode;

use super::{parse_driver, parse_method, parse_set, parse_variant, OnOff};
use crate::jobs::Overrides;
use crate::runtime::Method;
use crate::vehicle::Variant;

/// Arguments of `symdyn simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Embedded scenario name (see `symdyn scenarios`) or a TOML file.
    #[arg(default_value = crate::scenario::DEFAULT)]
    pub scenario: String,
    /// Tyre model of the car.
    #[arg(long, value_parser = parse_variant)]
    pub variant: Option<Variant>,
    /// The driver through a lane-change course: pure-pursuit (`steer.kind = "driver"`)
    /// or nmpc (`steer.kind = "nmpc"`).
    #[arg(long, value_parser = parse_driver)]
    pub driver: Option<crate::scenario::DriverKind>,
    /// euler, rk4, dopri5, backward-euler, sdirk2, rosenbrock, radau5,
    /// semi-implicit-euler.
    #[arg(long, value_parser = parse_method)]
    pub integrator: Option<Method>,
    /// Fixed step (s).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Scenario override KEY=VALUE (dotted for tables: steer.angle_deg=90; a bare
    /// vehicle parameter name means params.NAME). Repeatable.
    #[arg(long = "set", value_parser = parse_set)]
    pub set: Vec<(String, String)>,
    /// Parameter file of the car (TOML or JSON, by parameter name; a table prefixes its
    /// keys: `[veh] m = 1700` is `veh_m`), applied before --set.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Active roll control.
    #[arg(long, value_enum)]
    pub arc: Option<OnOff>,
    /// Electronic stability control (`[esc]`): a yaw-rate reference from the linear
    /// single track, one wheel braked against the error.
    #[arg(long, value_enum)]
    pub esc: Option<OnOff>,
    /// The sideslip EKF on simulated sensors: beta_est/beta_true columns, a plot
    /// panel, beta_rms_error and beta_peak_error in the summary.
    #[arg(long, value_enum)]
    pub estimator: Option<OnOff>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// CSV only.
    #[arg(long)]
    pub no_plots: bool,
    /// Also write DIR/NAME.gif: top view following the car, rear view, course map.
    #[arg(long)]
    pub animate: bool,
    /// Frames per simulated second of --animate.
    #[arg(long, default_value_t = crate::cli::animate::DEFAULT_FPS)]
    pub fps: f64,
    /// A spec file (FILE.model) in the place of the scenario's car, compiled now: its
    /// states, inputs and outputs are the car's, its parameters found by name (an edited
    /// copy of a vehicle14 variant).
    #[arg(long, value_name = "FILE.model")]
    pub model: Option<PathBuf>,
    /// Run again on every save of the spec (and the files it `use`s), the scenario file
    /// and --params: the summary with each changed figure beside its last value. A spec
    /// error prints its diagnostics and waits for the next save.
    #[arg(long)]
    pub watch: bool,
}

/// What one run printed: the summary, its warnings, the files written.
struct Report {
    summary: String,
    warnings: Vec<String>,
    files: Vec<PathBuf>,
}

impl Args {
    /// Runs the scenario, writes the CSV (and plots, animation), prints the summary.
    pub fn run(self) -> ExitCode {
        // Checked before the run, so a bad flag writes nothing.
        let fps = self.fps;
        if self.animate && !(fps.is_finite() && fps > 0.0 && fps <= 100.0) {
            return super::fail(&format!(
                "--fps {fps}: frames per second must be in (0, 100]"
            ));
        }
        if crate::lfdm::Scenario::is_lfdm_file(&self.scenario) {
            if self.model.is_some() || self.watch {
                return super::fail("--model and --watch take a scenario of the 14-DOF car");
            }
            return self.run_lfdm();
        }
        if self.watch {
            return self.watch();
        }
        match self.job() {
            Ok(r) => {
                print!("{}", r.summary);
                for w in &r.warnings {
                    eprintln!("warning: {w}");
                }
                for f in &r.files {
                    println!("  wrote {}", f.display());
                }
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(&e),
        }
    }

    /// The files whose saves `--watch` runs again on.
    fn watched(&self) -> Vec<PathBuf> {
        let mut v = Vec::new();
        if let Some(m) = &self.model {
            v.extend(crate::any_model::spec::files(m));
        }
        let sc = std::path::Path::new(&self.scenario);
        if sc.is_file() {
            v.push(sc.to_path_buf());
        }
        v.extend(self.params.clone());
        v
    }

    /// `--watch`: one run per save, until interrupted.
    fn watch(&self) -> ExitCode {
        crate::cli::watch::watch(
            || self.watched(),
            || {
                self.job().map(|r| crate::cli::watch::Printed {
                    text: r.summary,
                    warnings: r.warnings,
                    files: r.files,
                })
            },
        )
    }

    /// One run: the scenario (with the model of --model) simulated and written.
    fn job(&self) -> Result<Report, String> {
        let model = match &self.model {
            Some(m) => Some(crate::any_model::spec::load(m, false)?),
            None => None,
        };
        let mut set = Vec::new();
        if let Some(f) = &self.params {
            // The 14-DOF car's names: those of the variant the scenario (or --variant) runs.
            let variant = match crate::jobs::scenario(
                &self.scenario,
                &Overrides {
                    variant: self.variant,
                    integrator: None,
                    dt: None,
                    set: self.set.clone(),
                    arc: None,
                    estimator: None,
                    driver: self.driver,
                    model: None,
                },
            ) {
                Ok(sc) => sc.variant,
                Err(e) => return Err(e),
            };
            let names = match model {
                Some(info) => info.param_names,
                None => crate::vehicle::Vehicle::new(variant).info.param_names,
            };
            match crate::params::load(f, names) {
                Ok(v) => set.extend(
                    v.into_iter()
                        .map(|(k, x)| (format!("params.{}", names[k]), format!("{x:?}"))),
                ),
                Err(e) => return Err(format!("--params {e}")),
            }
        }
        if let Some(e) = self.esc {
            set.push(("esc.enabled".into(), (e == OnOff::On).to_string()));
        }
        set.extend(self.set.clone());
        let o = Overrides {
            variant: self.variant,
            integrator: self.integrator,
            dt: self.dt,
            set,
            arc: OnOff::flag(self.arc),
            estimator: OnOff::flag(self.estimator),
            driver: self.driver,
            model,
        };
        let sc = crate::jobs::scenario(&self.scenario, &o)?;
        let out = &self.out;
        let (outcome, mut written) = crate::jobs::simulate(&sc, out, !self.no_plots)?;
        if self.animate {
            written
                .files
                .push(crate::cli::animate::animate(&outcome, out, self.fps)?);
        }
        let mut warnings: Vec<String> = outcome.accuracy_warning().into_iter().collect();
        warnings.extend(outcome.warnings.iter().cloned());
        Ok(Report {
            summary: outcome.summary(),
            warnings,
            files: written.files,
        })
    }
}

impl Args {
    /// A scenario of the UW-SBEL cars (`scenarios/lfdm/*.toml`): their trace in their
    /// format beside ours, a plot, the summary.
    fn run_lfdm(self) -> ExitCode {
        let mut set = Vec::new();
        if let Some(f) = &self.params {
            set.push((
                "params_file".into(),
                format!("{:?}", f.display().to_string()),
            ));
        }
        set.extend(self.set.clone());
        set.extend(crate::lfdm::Scenario::integrator_sets(
            self.integrator,
            self.dt,
        ));
        let sc = match crate::lfdm::Scenario::load_with(std::path::Path::new(&self.scenario), &set)
        {
            Ok(sc) => sc,
            Err(e) => return super::fail(&e.to_string()),
        };
        let trace = match crate::lfdm::run(&sc) {
            Ok(t) => t,
            Err(e) => return super::fail(&e.to_string()),
        };
        let mut files = match trace.write(&self.out) {
            Ok(f) => f,
            Err(e) => return super::fail(&e.to_string()),
        };
        if !self.no_plots {
            match crate::cli::plot::lfdm(&trace, &self.out) {
                Ok(f) => files.push(f),
                Err(e) => return super::fail(&e.to_string()),
            }
        }
        print!("{}", trace.summary());
        for f in &files {
            println!("  wrote {}", f.display());
        }
        ExitCode::SUCCESS
    }
}
