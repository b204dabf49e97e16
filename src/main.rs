//! The `symdyn` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use symdyn::bump::{Bump, BumpJob};
use symdyn::codegen::{self, CompileError, CompileOptions, EmitOptions, Math};

/// symdyn: equations of motion in, fast allocation-free Rust out.
#[derive(Parser)]
#[command(name = "symdyn", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Generate the standalone Rust file of a model spec.
    Codegen {
        /// The spec (`*.model`).
        file: PathBuf,
        /// Output file (default: standard output).
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Call `libm` for transcendental functions, for `#![no_std]` crates.
        #[arg(long)]
        no_std: bool,
        /// Print operation counts per artifact: as parsed, after folding + CSE, after egg.
        #[arg(long)]
        stats: bool,
        /// Turn equality saturation off (folding and CSE only).
        #[arg(long)]
        no_egg: bool,
    },
    /// Check a spec and print its diagnostics; exit status 1 on error.
    Check {
        /// The spec (`*.model`).
        file: PathBuf,
    },
    /// Simulate the quarter car over a half-cosine bump with RK4 (the default job).
    Bump {
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Step size [s].
        #[arg(long, default_value_t = 1e-3)]
        dt: f64,
        /// Bump height [m].
        #[arg(long, default_value_t = 0.05)]
        height: f64,
        /// Speed [km/h].
        #[arg(long, default_value_t = 20.0)]
        speed: f64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.cmd {
        None => bump(BumpJob::default()),
        Some(Cmd::Bump {
            out,
            dt,
            height,
            speed,
        }) => {
            let d = BumpJob::default();
            bump(BumpJob {
                out: out.join("quarter_car.csv"),
                dt,
                bump: Bump {
                    height,
                    speed: speed / 3.6,
                    ..d.bump
                },
                ..d
            })
        }
        Some(Cmd::Check { file }) => check(&file),
        Some(Cmd::Codegen {
            file,
            out,
            no_std,
            stats,
            no_egg,
        }) => gen(&file, out, no_std, stats, no_egg),
    }
}

fn bump(job: BumpJob) -> ExitCode {
    if !(job.dt.is_finite() && job.dt > 0.0) {
        eprintln!(
            "error: --dt must be a positive number of seconds, got {}",
            job.dt
        );
        return ExitCode::FAILURE;
    }
    if !(job.bump.speed.is_finite() && job.bump.speed > 0.0) {
        eprintln!("error: --speed must be a positive number of km/h");
        return ExitCode::FAILURE;
    }
    match job.run() {
        Ok(s) => {
            println!("{}", s.report(&job));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn check(file: &std::path::Path) -> ExitCode {
    match codegen::compile_file(file, &CompileOptions::default()) {
        Ok(c) => {
            match c.model {
                Some(m) => println!(
                    "{}: ok: model `{}` with {} states, {} inputs, {} params, {} outputs, {} Jacobian non-zeros",
                    file.display(),
                    m.name,
                    m.states.len(),
                    m.inputs.len(),
                    m.params.len(),
                    m.outputs.len(),
                    m.jac.len()
                ),
                None => println!("{}: ok (library: no model)", file.display()),
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprint!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn gen(
    file: &std::path::Path,
    out: Option<PathBuf>,
    no_std: bool,
    stats: bool,
    no_egg: bool,
) -> ExitCode {
    let start = Instant::now();
    let compiled = match codegen::compile_file(
        file,
        &CompileOptions {
            parsed_counts: stats,
            no_egg,
            ..Default::default()
        },
    ) {
        Ok(c) => c,
        Err(e @ CompileError::Io(_)) | Err(e @ CompileError::Spec(_)) => {
            eprint!("{e}");
            if matches!(e, CompileError::Io(_)) {
                eprintln!();
            }
            return ExitCode::FAILURE;
        }
    };
    let Some(model) = compiled.model else {
        eprintln!(
            "error: {} holds no `model` (it is a library of fns and consts): nothing to generate",
            file.display()
        );
        return ExitCode::FAILURE;
    };
    let opts = EmitOptions {
        math: if no_std { Math::Libm } else { Math::Std },
    };
    let code = codegen::emit::standalone(&model, &opts);
    let elapsed = start.elapsed();
    match &out {
        Some(path) => {
            if let Err(e) = std::fs::write(path, &code) {
                eprintln!("error: cannot write {}: {e}", path.display());
                return ExitCode::FAILURE;
            }
        }
        None => print!("{code}"),
    }
    if stats {
        let egg = model.counts();
        let folded = model.folded_counts();
        let parsed = compiled
            .parsed
            .as_ref()
            .map_or_else(|| folded.clone(), |p| p.folded_counts());
        let rows: Vec<_> = egg
            .into_iter()
            .zip(folded)
            .zip(parsed)
            .map(|(((name, e), (_, f)), (_, p))| (name, p, f, e))
            .collect();
        let saturation: Vec<String> = model
            .simplified
            .iter()
            .map(|a| {
                format!(
                    "{}: {} iterations, {} e-nodes, stop {}{}",
                    a.name,
                    a.report.iters,
                    a.report.nodes,
                    a.report.stop,
                    if a.report.fell_back {
                        ", kept the input"
                    } else {
                        ""
                    }
                )
            })
            .collect();
        let text = format!(
            "model {}: {} states, {} inputs, {} params, {} outputs, {} Jacobian non-zeros; codegen {:.1} ms\n{}",
            model.name,
            model.states.len(),
            model.inputs.len(),
            model.params.len(),
            model.outputs.len(),
            model.jac.len(),
            elapsed.as_secs_f64() * 1e3,
            codegen::stats::table(&rows)
        ) + &if saturation.is_empty() {
            String::new()
        } else {
            format!("\nsaturation:\n  {}\n", saturation.join("\n  "))
        };
        // With the code on standard output, the statistics go to standard error.
        if out.is_some() {
            print!("{text}");
        } else {
            eprint!("{text}");
        }
    }
    ExitCode::SUCCESS
}
