//! The command line's half of the crate (feature `cli`, on by default): jobs that run
//! many simulations (rayon, with indicatif progress), and the plots (plotters, with the
//! font compiled in). The binary `symdyn` (`src/main.rs`) parses arguments (clap) and
//! calls these; the simulation library above knows none of them.

pub mod animate;
pub mod calib;
pub mod commands;
pub mod jobs;
pub mod plot;
pub mod report;
pub mod watch;
