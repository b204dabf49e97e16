//! `symdyn report [SCENARIO]`: one self-contained HTML page of a run (a 14-DOF scenario,
//! or one of the UW-SBEL cars' with `--reference` for their output beside).

use std::path::PathBuf;
use std::process::ExitCode;

use super::{parse_set, parse_variant, OnOff};
use crate::jobs::Overrides;
use crate::vehicle::Variant;

/// Arguments of `symdyn report`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Embedded scenario name or TOML file.
    #[arg(default_value = crate::scenario::DEFAULT)]
    pub scenario: String,
    /// Tyre model of the car.
    #[arg(long, value_parser = parse_variant)]
    pub variant: Option<Variant>,
    /// Active roll control.
    #[arg(long, value_enum)]
    pub arc: Option<OnOff>,
    /// Scenario override KEY=VALUE (repeatable).
    #[arg(long = "set", value_parser = parse_set)]
    pub set: Vec<(String, String)>,
    /// Their output file (`assets/lfdm/reference/*.csv`) beside a UW-SBEL car's run
    /// (`scenarios/lfdm/*.toml` only): overlaid, and compared column by column.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Output directory.
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
}

impl Args {
    /// Runs the scenario and writes `DIR/<name>.html`.
    pub fn run(self) -> ExitCode {
        if crate::lfdm::Scenario::is_lfdm_file(&self.scenario) {
            return super::finish(self.run_lfdm());
        }
        if let Some(r) = &self.reference {
            return super::fail(&format!(
                "--reference {}: their output files are for the UW-SBEL cars' scenarios (scenarios/lfdm/*.toml), not {}",
                r.display(),
                self.scenario
            ));
        }
        let o = Overrides {
            variant: self.variant,
            set: self.set,
            arc: OnOff::flag(self.arc),
            ..Default::default()
        };
        let out = self.out;
        super::finish(
            crate::jobs::scenario(&self.scenario, &o)
                .and_then(|sc| crate::sim::run(&sc).map_err(|e| e.to_string()))
                .and_then(|o| {
                    let title = format!("{}: {}", o.scenario.name, o.scenario.description);
                    let name = o.scenario.name.clone();
                    crate::cli::report::write(&out, &name, &title, &[(name.clone(), &o)])
                })
                .map(|p| format!("wrote {}\n", p.display())),
        )
    }

    /// A UW-SBEL car's scenario: its page, with their output beside when given.
    fn run_lfdm(self) -> Result<String, String> {
        if self.variant.is_some() || self.arc.is_some() {
            return Err(format!(
                "{}: --variant and --arc are options of the 14-DOF car, not of the UW-SBEL cars",
                self.scenario
            ));
        }
        let sc = crate::lfdm::Scenario::load_with(std::path::Path::new(&self.scenario), &self.set)
            .map_err(|e| e.to_string())?;
        let theirs = match &self.reference {
            Some(p) => Some(crate::lfdm::read_lfdm(p).map_err(|e| e.to_string())?),
            None => None,
        };
        let trace = crate::lfdm::run(&sc).map_err(|e| e.to_string())?;
        let html = crate::cli::report::lfdm_page(
            &sc,
            &trace,
            self.reference.as_deref().zip(theirs.as_ref()),
        )?;
        let p = crate::cli::report::write_page(&self.out, &sc.name, &html)?;
        Ok(format!("wrote {}\n", p.display()))
    }
}
