//! `symdyn compare-tires`, `compare-roll-centre` and `compare-arc`: the comparison
//! jobs, each a few runs side by side with plots.

use std::path::PathBuf;
use std::process::ExitCode;

use super::parse_variant;
use crate::vehicle::Variant;

/// Arguments of `symdyn compare-tires`.
#[derive(clap::Args, Debug)]
pub struct Tires {
    /// Normal load of the tyre curves (N) (default: the static front load).
    #[arg(long, default_value_t = 4569.8)]
    pub load: f64,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

impl Tires {
    /// Runs the tyre comparison.
    pub fn run(self) -> ExitCode {
        super::finish(crate::jobs::compare_tires(&self.out, self.load))
    }
}

/// Arguments of `symdyn compare-roll-centre`.
#[derive(clap::Args, Debug)]
pub struct RollCentre {
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

impl RollCentre {
    /// Runs the roll-axis comparison.
    pub fn run(self) -> ExitCode {
        super::finish(crate::jobs::compare_roll_centre(&self.out))
    }
}

/// Arguments of `symdyn compare-arc`.
#[derive(clap::Args, Debug)]
pub struct Arc {
    /// Tyre model of the car.
    #[arg(long, value_parser = parse_variant)]
    pub variant: Option<Variant>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

impl Arc {
    /// Runs the ARC off/on comparison.
    pub fn run(self) -> ExitCode {
        super::finish(crate::jobs::compare_arc(&self.out, self.variant).map(|r| r.0))
    }
}
