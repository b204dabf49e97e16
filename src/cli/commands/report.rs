//! `symdyn report [SCENARIO]`: one self-contained HTML page of a run.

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
    /// Output directory.
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
}

impl Args {
    /// Runs the scenario and writes `DIR/<name>.html`.
    pub fn run(self) -> ExitCode {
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
}
