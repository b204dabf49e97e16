//! `symdyn bump`: the quarter car over a half-cosine bump with RK4.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::bump::{Bump, BumpJob};

/// Arguments of `symdyn bump`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Step size (s).
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    /// Bump height (m).
    #[arg(long, default_value_t = 0.05)]
    pub height: f64,
    /// Speed [km/h].
    #[arg(long, default_value_t = 20.0)]
    pub speed: f64,
}

impl Args {
    /// Checks the flags, runs, writes `DIR/quarter_car.csv` and prints the report.
    pub fn run(self) -> ExitCode {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return super::fail(&format!(
                "--dt must be a positive number of seconds, got {}",
                self.dt
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return super::fail("--speed must be a positive number of km/h");
        }
        let d = BumpJob::default();
        let job = BumpJob {
            out: self.out.join("quarter_car.csv"),
            dt: self.dt,
            bump: Bump {
                height: self.height,
                speed: self.speed / 3.6,
                ..d.bump
            },
            ..d
        };
        match job.run() {
            Ok(s) => {
                println!("{}", s.report(&job));
                ExitCode::SUCCESS
            }
            Err(e) => super::fail(&e.to_string()),
        }
    }
}
