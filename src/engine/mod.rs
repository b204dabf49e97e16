//! The scenario engine: a scenario (TOML and overrides) run on the 14-DOF car, with its
//! driver, controllers, road and measured inputs, into a trace, a summary and files.

pub mod bump;
pub mod control;
pub mod nmpc;
pub mod output;
pub mod road;
pub mod scenario;
pub mod sim;
pub mod steer;
pub mod sweep;
pub mod vehicle;
