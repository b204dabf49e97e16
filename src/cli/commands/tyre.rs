//! `symdyn tyre FILE.tir`: what a tyre property file holds, its steady-state forces on a
//! grid (`--grid GRID.csv -o OUT.csv`) and its curves (`--plot DIR`).

use std::path::PathBuf;
use std::process::ExitCode;

use crate::tyre;

/// Arguments of `symdyn tyre`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The tyre property file (.tir: MF 5.2, 6.1, 6.2 or PAC2002).
    pub file: PathBuf,
    /// Evaluate the tyre at each row of this CSV (columns fz_rel, kappa, alpha, gamma;
    /// optional vx in m/s and p in Pa).
    #[arg(long, requires = "out")]
    pub grid: Option<PathBuf>,
    /// Where the grid's values go (Fx, Fy, Mz, Mx, My first, ISO-W).
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
    /// Draw Fy-alpha and Mz-alpha at three loads, Fx-kappa and Fy against Fx into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

impl Args {
    /// Reads the file, prints its summary and does what the flags ask.
    pub fn run(self) -> ExitCode {
        let t = match tyre::load(&self.file) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        };
        print!("{}", tyre::summary(&t));
        if let (Some(grid), Some(out)) = (&self.grid, &self.out) {
            let points = match tyre::read_grid(grid, &t) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let rows = tyre::eval_grid(&t, &points);
            let cols = tyre::grid_columns();
            if let Err(e) = crate::output::write_table(out, &cols, &rows) {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
            println!("wrote {} ({} rows)", out.display(), rows.len());
        }
        if let Some(dir) = &self.plot {
            match crate::plot::tyre_curves(&t, dir) {
                Ok(files) => {
                    for f in files {
                        println!("wrote {}", f.display());
                    }
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        ExitCode::SUCCESS
    }
}
