//! `symdyn sweep SCENARIO --param NAME=A:B:N ...`: a grid of runs in parallel.

use std::path::PathBuf;
use std::process::ExitCode;

use super::{parse_driver, parse_set, parse_variant};
use crate::jobs::Overrides;
use crate::sweep::{Axis, Grid, Shard};
use crate::vehicle::Variant;

/// Arguments of `symdyn sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Embedded scenario name or TOML file.
    pub scenario: String,
    /// NAME=A:B:N: N values from A to B of a scenario key or vehicle parameter;
    /// repeat for a grid (the cartesian product, the first key slowest).
    #[arg(long, required = true)]
    pub param: Vec<Axis>,
    /// Run shard K of N (0 <= K < N) into DIR/shard-K-of-N.csv (+ .json manifest);
    /// `symdyn sweep-merge DIR` joins them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Tyre model of the car.
    #[arg(long, value_parser = parse_variant)]
    pub variant: Option<Variant>,
    /// The driver through a lane-change course: pure-pursuit (`steer.kind = "driver"`)
    /// or nmpc (`steer.kind = "nmpc"`).
    #[arg(long, value_parser = parse_driver)]
    pub driver: Option<crate::scenario::DriverKind>,
    /// Other overrides KEY=VALUE.
    #[arg(long = "set", value_parser = parse_set)]
    pub set: Vec<(String, String)>,
    /// Cases per ensemble: 4 runs four cars in the lanes of one call of the generated
    /// lane functions (SIMD; same rows, fixed-step methods bit for bit), 1 each alone.
    /// Default: 4 where the car and method allow it (not the .tir cars, not radau5,
    /// sdirk2, backward-euler or semi-implicit-euler), else 1.
    #[arg(long, value_name = "W")]
    pub lanes: Option<usize>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// A spec file (FILE.model) in the place of the scenario's car, compiled now, as
    /// `simulate --model` takes it.
    #[arg(long, value_name = "FILE.model")]
    pub model: Option<PathBuf>,
}

impl Args {
    /// Runs the grid (or its shard) and prints the report.
    pub fn run(self) -> ExitCode {
        let model = match &self.model {
            Some(m) => match crate::any_model::spec::load(m, false) {
                Ok(info) => Some(info),
                Err(e) => return super::fail(&e),
            },
            None => None,
        };
        let o = Overrides {
            variant: self.variant,
            set: self.set,
            driver: self.driver,
            model,
            ..Default::default()
        };
        // The .tir readers' warnings once for the sweep (a grid varies numbers, never
        // the files); a scenario that does not load fails below with its error.
        if let Ok(sc) = crate::scenario::load_with(&self.scenario, &o) {
            for w in sc.tyres.as_ref().map(|t| t.warnings()).unwrap_or_default() {
                eprintln!("warning: {w}");
            }
        }
        super::finish(Grid::new(self.param).and_then(|grid| {
            crate::jobs::sweep(
                &self.scenario,
                &grid,
                self.shard,
                &o,
                &self.out,
                true,
                self.lanes,
            )
            .map(|(path, rows)| crate::sweep::report(&path, &rows))
        }))
    }
}
