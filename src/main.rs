//! The `symdyn` command line: parses the arguments and hands them to the command's
//! module under `src/cli/commands/`, where each subcommand's flags and work live.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use symdyn::cli::commands::{
    bump, check, codegen, commonroad, compare, fit, fmu, linearize, models, procedure, replay,
    report, run, scenarios, simulate, sweep, sweep_merge, tyre,
};

/// symdyn: equations of motion in, fast allocation-free Rust out.
#[derive(Parser)]
#[command(name = "symdyn", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Export a model as an FMI 2.0 FMU (Model Exchange and Co-Simulation): DIR/NAME.fmu
    /// with modelDescription.xml and the shared library for this platform, built with
    /// cargo from symdyn's source tree.
    Fmu(fmu::Args),
    /// Generate the standalone file of a model spec (Rust, C or CasADi); Rust crates
    /// embed through `symdyn_codegen::Builder` in a build script instead.
    Codegen(codegen::Args),
    /// CommonRoad's init functions: the full initial state of a CommonRoad model
    /// (model-spec/commonroad/) from its short one [x, y, delta, v, psi(, psi_dot, beta)].
    CommonroadInit(commonroad::Args),
    /// The 14-DOF car and CommonRoad's multi-body model on the same steer and speed (a
    /// step steer and the lane change): overlays, CSVs and DIR/commonroad.html.
    CommonroadCompare(commonroad::Compare),
    /// Check a spec and print its diagnostics; exit status 1 on error.
    Check(check::Args),
    /// Integrate any model (of model-spec/ by name, or a spec file FILE.model) from its X0
    /// with constant inputs; prints the final state (one `name = value` line per state)
    /// and the statistics.
    Run(run::Args),
    /// List the generated models with their sizes.
    Models(models::Args),
    /// The linearisation of a model at a point: A, B, C, D from the generated Jacobians,
    /// with --dt the discrete A_d, B_d of a step, and the modes of A.
    Linearize(linearize::Args),
    /// Run a scenario on the 14-DOF car: CSV, plots and a summary (no arguments: the
    /// 80 km/h double lane change with Magic Formula tyres, into out/).
    Simulate(simulate::Args),
    /// A standard vehicle test (FMVSS 126 sine with dwell, NHTSA fishhook, SIS, ISO 4138,
    /// ISO 7401, ISO 8608/2631 ride) on the 14-DOF car: DIR/result.json with its metrics
    /// and verdict, a CSV per run, plots and DIR/report.html. `--list` names them.
    Procedure(procedure::Args),
    /// One self-contained HTML page of a run (summary, gates, time histories as SVG, the
    /// animation on a canvas with play/pause and a time slider): DIR/<name>.html.
    Report(report::Args),
    /// List the embedded scenarios.
    Scenarios(scenarios::Args),
    /// Dugoff vs Magic Formula vs Calspan: tyre curves at a load, the 30 deg step steer
    /// and the 50 km/h lane change.
    CompareTires(compare::Tires),
    /// Roll axis at h_rc vs at the ground (h_phi = h - h_rc vs h) in the 180 deg step
    /// steer at 50 km/h.
    CompareRollCentre(compare::RollCentre),
    /// Active roll control off vs on in the 180 deg step steer and the 80 km/h lane
    /// change.
    CompareArc(compare::Arc),
    /// Run a scenario over a grid of keys in parallel; one summary row per case. With
    /// --shard K/N only the K-th of N blocks of the case list (a job array's task).
    Sweep(sweep::Args),
    /// Check that every shard of a sharded sweep is in DIR and complete, and merge them
    /// into the CSV a one-machine sweep writes.
    SweepMerge(sweep_merge::Args),
    /// Simulate the quarter car over a half-cosine bump with RK4.
    Bump(bump::Args),
    /// A tyre property file (.tir): its model, dimensions, ranges and warnings; with
    /// --grid its steady-state forces at each row of a CSV, with --plot its curves.
    Tyre(tyre::Args),
    /// Simulate a model along measured inputs (a fits/*.toml config): the predicted
    /// channels under the data's column names, RMS and peak error per channel and window,
    /// overlays (PNG) and an HTML page.
    Replay(replay::Args),
    /// Fit a config's parameters to measured data by weighted least squares
    /// (Levenberg–Marquardt on the exact forward sensitivities): DIR/fit.json, overlays,
    /// DIR/fit.html.
    Fit(fit::Args),
}

fn main() -> ExitCode {
    // No subcommand is `symdyn simulate` with its defaults: the main job.
    let cmd =
        Cli::parse()
            .cmd
            .unwrap_or_else(|| match Cli::parse_from(["symdyn", "simulate"]).cmd {
                Some(c) => c,
                None => unreachable!("`simulate` parses to a subcommand"),
            });
    match cmd {
        Cmd::Fmu(a) => a.run(),
        Cmd::Codegen(a) => a.run(),
        Cmd::CommonroadInit(a) => a.run(),
        Cmd::CommonroadCompare(a) => a.run(),
        Cmd::Check(a) => a.run(),
        Cmd::Run(a) => a.run(),
        Cmd::Models(a) => a.run(),
        Cmd::Linearize(a) => a.run(),
        Cmd::Simulate(a) => a.run(),
        Cmd::Procedure(a) => a.run(),
        Cmd::Report(a) => a.run(),
        Cmd::Scenarios(a) => a.run(),
        Cmd::CompareTires(a) => a.run(),
        Cmd::CompareRollCentre(a) => a.run(),
        Cmd::CompareArc(a) => a.run(),
        Cmd::Sweep(a) => a.run(),
        Cmd::SweepMerge(a) => a.run(),
        Cmd::Bump(a) => a.run(),
        Cmd::Tyre(a) => a.run(),
        Cmd::Replay(a) => a.run(),
        Cmd::Fit(a) => a.run(),
    }
}
