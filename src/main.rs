//! The `symdyn` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use symdyn::bump::{Bump, BumpJob};
use symdyn::codegen::{self, CompileError, CompileOptions, EmitOptions, Math};
use symdyn::jobs::Overrides;
use symdyn::runtime::Method;
use symdyn::vehicle::Variant;

/// `on` or `off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum OnOff {
    On,
    Off,
}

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
    Fmu {
        /// A model of model-spec/ by name (see `symdyn models`), or a spec file.
        model: String,
        /// Interfaces: me, cs or both.
        #[arg(long, default_value = "both")]
        kind: symdyn::fmu::Kind,
        /// The integrator of fmi2DoStep (inputs held over the communication step).
        #[arg(long, default_value = "rosenbrock", value_parser = ["rk4", "rosenbrock", "radau5"])]
        cs_method: String,
        /// Fixed integration step of fmi2DoStep [s] (required by rk4; makes rosenbrock
        /// and radau5 fixed-step).
        #[arg(long, value_name = "H")]
        cs_step: Option<f64>,
        /// Output directory.
        #[arg(short, long, default_value = "out")]
        out: PathBuf,
    },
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
        /// Emit only these functions, comma-separated (`rhs,jacobian_sparse,outputs`);
        /// the constants, name tables, index modules and `Params` are always there.
        #[arg(long, value_delimiter = ',', value_parser = parse_function)]
        only: Option<Vec<codegen::Function>>,
        /// The float type: f64 or f32 (`t`, arrays, `Params`, literals and maths).
        #[arg(long, default_value = "f64", value_parser = parse_float)]
        float: codegen::Float,
        /// The target language: rust, c (one C99 header, only `<math.h>`), or casadi (a
        /// Python module building the equations as CasADi SX, for peer benchmarks).
        #[arg(long, default_value = "rust", value_parser = parse_lang)]
        lang: codegen::emit::Lang,
        /// Split every Rust function body of more than N statements into `#[inline(never)]`
        /// chunks of N (default: bodies of more than 4000 into chunks of 1500; in C, N also
        /// bounds the zero fills and scatters written out statement by statement).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        chunk: Option<u64>,
        /// Maths: `inline` (symdyn's own f64 kernels for atan, atan2, sin, cos, exp, tanh,
        /// ln, within 2 ulp, the same bits on every platform; the rest as `call`) or
        /// `call` (std, or libm with --no-std); see docs/generated-api.md.
        #[arg(long, default_value = "inline", value_parser = ["call", "inline"])]
        math: String,
        /// Lane groups: `on` emits the independent calls of one maths function (the four
        /// tyres' copies) as one call over `[f64; N]`, vectorized with `--math inline`;
        /// same results either way (see docs/generated-api.md).
        #[arg(long, default_value = "on", value_parser = ["on", "off"])]
        lanes: String,
        /// The wide copy: `on` compiles each Rust function (unless chunked) also with
        /// AVX2, chosen at run time by CPUID on x86-64; same results either way (see
        /// docs/generated-api.md).
        #[arg(long, default_value = "on", value_parser = ["on", "off"])]
        wide: String,
    },
    /// Check a spec and print its diagnostics; exit status 1 on error.
    Check {
        /// The spec (`*.model`).
        file: PathBuf,
    },
    /// Integrate any model of model-spec/ from its X0 with constant inputs; prints the
    /// final state (one `name = value` line per state) and the statistics.
    Run {
        /// Model name (see `symdyn models`).
        model: String,
        /// euler, rk4, dopri5, backward-euler, sdirk2, rosenbrock, radau5.
        #[arg(long, default_value = "radau5", value_parser = parse_method)]
        integrator: Method,
        /// End time [s].
        #[arg(long)]
        t_end: f64,
        /// Relative tolerance of the adaptive methods [default: 1e-6]; for euler and rk4,
        /// the threshold of the local-error warning [default: 1e-2].
        #[arg(long)]
        rtol: Option<f64>,
        /// Absolute tolerance, likewise [default: 1e-9; euler and rk4: 1e-3].
        #[arg(long)]
        atol: Option<f64>,
        /// Fixed step [s] (required by euler, rk4, backward-euler; makes sdirk2,
        /// rosenbrock and radau5 fixed-step).
        #[arg(long)]
        dt: Option<f64>,
        /// Parameter override, PARAM=VALUE (repeatable).
        #[arg(long = "set", value_parser = parse_kv)]
        set: Vec<(String, f64)>,
        /// Initial state override, STATE=VALUE (repeatable).
        #[arg(long = "x0", value_parser = parse_kv)]
        x0: Vec<(String, f64)>,
        /// Constant input, INPUT=VALUE (repeatable).
        #[arg(long = "input", value_parser = parse_kv)]
        input: Vec<(String, f64)>,
        /// Jacobians by finite differences instead of the generated ones.
        #[arg(long)]
        fd_jacobian: bool,
        /// CSV of every step.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Step limit.
        #[arg(long, default_value_t = 10_000_000)]
        max_steps: u64,
    },
    /// List the generated models with their sizes.
    Models,
    /// The linearisation of a model at a point: A, B, C, D from the generated Jacobians,
    /// with --dt the discrete A_d, B_d of a step, and the modes of A.
    Linearize {
        /// Model name (see `symdyn models`).
        model: String,
        /// State of the point, STATE=VALUE (repeatable; others from X0).
        #[arg(long = "x0", value_parser = parse_kv)]
        x0: Vec<(String, f64)>,
        /// Input at the point, INPUT=VALUE (repeatable; others zero).
        #[arg(long = "input", value_parser = parse_kv)]
        input: Vec<(String, f64)>,
        /// Parameter override, PARAM=VALUE (repeatable).
        #[arg(long = "set", value_parser = parse_kv)]
        set: Vec<(String, f64)>,
        /// Step of the discrete map [s]: adds A_d and B_d.
        #[arg(long)]
        dt: Option<f64>,
        /// Method of the discrete map: euler, rk4, backward-euler.
        #[arg(long, default_value = "rk4", value_parser = parse_method)]
        method: Method,
        /// text (tables) or json (matrices as row-major nested arrays).
        #[arg(long, default_value = "text", value_parser = ["text", "json"])]
        format: String,
    },
    /// Run a scenario on the 14-DOF car: CSV, plots and a summary (no arguments: the
    /// 80 km/h double lane change with Magic Formula tyres, into out/).
    Simulate {
        /// Embedded scenario name (see `symdyn scenarios`) or a TOML file.
        #[arg(default_value = symdyn::scenario::DEFAULT)]
        scenario: String,
        /// Tyre model of the car.
        #[arg(long, value_parser = parse_variant)]
        variant: Option<Variant>,
        /// euler, rk4, dopri5, backward-euler, sdirk2, rosenbrock, radau5.
        #[arg(long, value_parser = parse_method)]
        integrator: Option<Method>,
        /// Fixed step [s].
        #[arg(long)]
        dt: Option<f64>,
        /// Scenario override KEY=VALUE (dotted for tables: steer.angle_deg=90; a bare
        /// vehicle parameter name means params.NAME). Repeatable.
        #[arg(long = "set", value_parser = parse_set)]
        set: Vec<(String, String)>,
        /// Active roll control.
        #[arg(long, value_enum)]
        arc: Option<OnOff>,
        /// The sideslip EKF on simulated sensors: beta_est/beta_true columns, a plot
        /// panel, beta_rms_error and beta_peak_error in the summary.
        #[arg(long, value_enum)]
        estimator: Option<OnOff>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// CSV only.
        #[arg(long)]
        no_plots: bool,
        /// Also write DIR/<name>.gif: top view following the car, rear view, course map.
        #[arg(long)]
        animate: bool,
        /// Frames per simulated second of --animate.
        #[arg(long, default_value_t = symdyn::cli::animate::DEFAULT_FPS)]
        fps: f64,
    },
    /// One self-contained HTML page of a run (summary, gates, time histories as SVG, the
    /// animation on a canvas with play/pause and a time slider): DIR/<name>.html.
    Report {
        /// Embedded scenario name or TOML file.
        #[arg(default_value = symdyn::scenario::DEFAULT)]
        scenario: String,
        /// Tyre model of the car.
        #[arg(long, value_parser = parse_variant)]
        variant: Option<Variant>,
        /// Active roll control.
        #[arg(long, value_enum)]
        arc: Option<OnOff>,
        /// Scenario override KEY=VALUE (repeatable).
        #[arg(long = "set", value_parser = parse_set)]
        set: Vec<(String, String)>,
        /// Output directory.
        #[arg(short, long, default_value = "out")]
        out: PathBuf,
    },
    /// List the embedded scenarios.
    Scenarios,
    /// Dugoff vs Magic Formula vs Calspan: tyre curves at a load, the 30 deg step steer
    /// and the 50 km/h lane change.
    CompareTires {
        /// Normal load of the tyre curves [N] (default: the static front load).
        #[arg(long, default_value_t = 4569.8)]
        load: f64,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Roll axis at h_rc vs at the ground (h_phi = h - h_rc vs h) in the 180 deg step
    /// steer at 50 km/h.
    CompareRollCentre {
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Active roll control off vs on in the 180 deg step steer and the 80 km/h lane
    /// change.
    CompareArc {
        /// Tyre model of the car.
        #[arg(long, value_parser = parse_variant)]
        variant: Option<Variant>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Run a scenario over a grid of keys in parallel; one summary row per case. With
    /// --shard K/N only the K-th of N blocks of the case list (a job array's task).
    Sweep {
        /// Embedded scenario name or TOML file.
        scenario: String,
        /// NAME=A:B:N: N values from A to B of a scenario key or vehicle parameter;
        /// repeat for a grid (the cartesian product, the first key slowest).
        #[arg(long, required = true)]
        param: Vec<symdyn::sweep::Axis>,
        /// Run shard K of N (0 <= K < N) into DIR/shard-K-of-N.csv (+ .json manifest);
        /// `symdyn sweep-merge DIR` joins them.
        #[arg(long, value_name = "K/N")]
        shard: Option<symdyn::sweep::Shard>,
        /// Tyre model of the car.
        #[arg(long, value_parser = parse_variant)]
        variant: Option<Variant>,
        /// Other overrides KEY=VALUE.
        #[arg(long = "set", value_parser = parse_set)]
        set: Vec<(String, String)>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Check that every shard of a sharded sweep is in DIR and complete, and merge them
    /// into the CSV a one-machine sweep writes.
    SweepMerge {
        /// The directory the shards wrote to.
        dir: PathBuf,
    },
    /// Simulate the quarter car over a half-cosine bump with RK4.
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
        None => simulate(
            symdyn::scenario::DEFAULT,
            Overrides::default(),
            &PathBuf::from("out"),
            true,
            None,
        ),
        Some(Cmd::Simulate {
            scenario,
            variant,
            integrator,
            dt,
            set,
            arc,
            estimator,
            out,
            no_plots,
            animate,
            fps,
        }) => simulate(
            &scenario,
            Overrides {
                variant,
                integrator,
                dt,
                set,
                arc: arc.map(|a| a == OnOff::On),
                estimator: estimator.map(|a| a == OnOff::On),
            },
            &out,
            !no_plots,
            animate.then_some(fps),
        ),
        Some(Cmd::Report {
            scenario,
            variant,
            arc,
            set,
            out,
        }) => report(
            symdyn::jobs::scenario(
                &scenario,
                &Overrides {
                    variant,
                    set,
                    arc: arc.map(|a| a == OnOff::On),
                    ..Default::default()
                },
            )
            .and_then(|sc| symdyn::sim::run(&sc).map_err(|e| e.to_string()))
            .and_then(|o| {
                let title = format!("{}: {}", o.scenario.name, o.scenario.description);
                let name = o.scenario.name.clone();
                symdyn::cli::report::write(&out, &name, &title, &[(o.scenario.name.clone(), &o)])
            })
            .map(|p| format!("wrote {}\n", p.display())),
        ),
        Some(Cmd::Scenarios) => {
            for (name, _) in symdyn::scenario::EMBEDDED {
                match symdyn::scenario::load(name, &[]) {
                    Ok(sc) => println!(
                        "{:<22} {:>5.0} km/h {:>5.1} s  {:<14} {}",
                        name, sc.speed_kmh, sc.duration, sc.integrator.method, sc.description
                    ),
                    Err(e) => println!("{name:<22} error: {e}"),
                }
            }
            ExitCode::SUCCESS
        }
        Some(Cmd::CompareTires { load, out }) => report(symdyn::jobs::compare_tires(&out, load)),
        Some(Cmd::CompareRollCentre { out }) => report(symdyn::jobs::compare_roll_centre(&out)),
        Some(Cmd::CompareArc { variant, out }) => {
            report(symdyn::jobs::compare_arc(&out, variant).map(|r| r.0))
        }
        Some(Cmd::Sweep {
            scenario,
            param,
            shard,
            variant,
            set,
            out,
        }) => {
            let o = Overrides {
                variant,
                set,
                ..Default::default()
            };
            report(symdyn::sweep::Grid::new(param).and_then(|grid| {
                symdyn::jobs::sweep(&scenario, &grid, shard, &o, &out, true)
                    .map(|(path, rows)| symdyn::sweep::report(&path, &rows))
            }))
        }
        Some(Cmd::SweepMerge { dir }) => report(
            symdyn::sweep::merge(&dir)
                .map(|(path, n)| format!("{n} cases -> {}\n", path.display())),
        ),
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
        Some(Cmd::Linearize {
            model,
            x0,
            input,
            set,
            dt,
            method,
            format,
        }) => {
            let args = symdyn::linearize::LinearizeArgs {
                model,
                x0,
                input,
                set,
                dt,
                method,
            };
            match symdyn::linearize::linearize(&args) {
                Ok(l) if format == "json" => {
                    println!("{}", l.to_json());
                    ExitCode::SUCCESS
                }
                Ok(l) => {
                    print!("{}", l.render_text());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Some(Cmd::Fmu {
            model,
            kind,
            cs_method,
            cs_step,
            out,
        }) => fmu(&model, kind, &cs_method, cs_step, out),
        Some(Cmd::Models) => {
            println!(
                "{:<24} {:>6} {:>6} {:>6} {:>7} {:>8}  spec",
                "model", "states", "inputs", "params", "outputs", "jac nnz"
            );
            for m in symdyn::models::MODELS {
                println!(
                    "{:<24} {:>6} {:>6} {:>6} {:>7} {:>8}  model-spec/{}",
                    m.name,
                    m.n_states(),
                    m.n_inputs(),
                    m.n_params(),
                    m.n_outputs(),
                    m.jac_pattern.len(),
                    m.spec
                );
            }
            ExitCode::SUCCESS
        }
        Some(Cmd::Run {
            model,
            integrator,
            t_end,
            rtol,
            atol,
            dt,
            set,
            x0,
            input,
            fd_jacobian,
            out,
            max_steps,
        }) => {
            let args = symdyn::run::RunArgs {
                model,
                integrator,
                t_end,
                rtol,
                atol,
                dt,
                set,
                x0,
                input,
                fd_jacobian,
                out,
                max_steps,
            };
            // The library says what is wrong; the command line adds which flag fixes it.
            let hint = if args.integrator.needs_step() && args.dt.is_none() {
                " (give --dt)"
            } else if !(args.t_end.is_finite() && args.t_end > 0.0) {
                " (--t-end)"
            } else {
                ""
            };
            match symdyn::run::run(&args) {
                Ok(r) => {
                    print!("{}", r.render());
                    if let Some(w) = r.accuracy_warning() {
                        eprintln!("warning: {w}");
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}{hint}");
                    ExitCode::FAILURE
                }
            }
        }
        Some(Cmd::Codegen {
            file,
            out,
            no_std,
            stats,
            no_egg,
            only,
            float,
            lang,
            chunk,
            math: maths,
            lanes,
            wide,
        }) => gen(
            &file,
            out,
            stats,
            no_egg,
            lang,
            EmitOptions {
                math: if no_std { Math::Libm } else { Math::Std },
                only,
                float,
                chunk: chunk.map(|n| n as usize),
                inline: maths == "inline",
                lanes: lanes == "on",
                wide: wide == "on",
            },
        ),
    }
}

/// Parses `KEY=VALUE` (the value stays text: scenario keys take strings too).
/// Lines of each generated `pub fn` (from its signature to its closing brace).
fn function_lines(code: &str) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    let mut current: Option<(String, usize)> = None;
    for line in code.lines() {
        // The shared body of the state-Jacobian functions is private.
        if let Some(rest) = line.strip_prefix("pub fn ").or_else(|| {
            line.strip_prefix("fn rhs_and_jacobian_with")
                .map(|_| "rhs_and_jacobian_with")
        }) {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            current = Some((name, 0));
        }
        if let Some((_, n)) = current.as_mut() {
            *n += 1;
        }
        if line == "}" {
            out.extend(current.take());
        }
    }
    out
}

/// The clap adapter of [`codegen::emit::Lang`].
fn parse_lang(s: &str) -> Result<codegen::emit::Lang, String> {
    match s {
        "rust" => Ok(codegen::emit::Lang::Rust),
        "c" => Ok(codegen::emit::Lang::C),
        "casadi" => Ok(codegen::emit::Lang::Casadi),
        _ => Err(format!("unknown language `{s}`; valid: rust, c, casadi")),
    }
}

/// The clap adapter of [`codegen::Float`].
fn parse_float(s: &str) -> Result<codegen::Float, String> {
    match s {
        "f64" => Ok(codegen::Float::F64),
        "f32" => Ok(codegen::Float::F32),
        _ => Err(format!("unknown float type `{s}`; valid: f64, f32")),
    }
}

/// The clap adapter of [`codegen::Function`].
fn parse_function(s: &str) -> Result<codegen::Function, String> {
    s.parse()
}

/// The clap adapter of [`Variant`].
fn parse_variant(s: &str) -> Result<Variant, String> {
    s.parse()
}

/// The clap adapter of [`Method`].
fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
        .map_err(|e: symdyn::runtime::UnknownMethod| e.to_string())
}

fn parse_set(s: &str) -> Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected KEY=VALUE, got `{s}`"))?;
    Ok((k.trim().to_string(), v.trim().to_string()))
}

fn report(r: Result<String, String>) -> ExitCode {
    match r {
        Ok(s) => {
            print!("{s}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn simulate(
    which: &str,
    o: Overrides,
    out: &std::path::Path,
    plots: bool,
    animate: Option<f64>,
) -> ExitCode {
    // Checked before the run, so a bad flag writes nothing.
    if let Some(fps) = animate {
        if !(fps.is_finite() && fps > 0.0 && fps <= 100.0) {
            eprintln!("error: --fps {fps}: frames per second must be in (0, 100]");
            return ExitCode::FAILURE;
        }
    }
    let sc = match symdyn::jobs::scenario(which, &o) {
        Ok(sc) => sc,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let done = symdyn::jobs::simulate(&sc, out, plots).and_then(|(outcome, mut written)| {
        if let Some(fps) = animate {
            written
                .files
                .push(symdyn::cli::animate::animate(&outcome, out, fps)?);
        }
        Ok((outcome, written))
    });
    match done {
        Ok((outcome, written)) => {
            print!("{}", outcome.summary());
            if let Some(w) = outcome.accuracy_warning() {
                eprintln!("warning: {w}");
            }
            for f in &written.files {
                println!("  wrote {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Parses `NAME=VALUE`.
fn parse_kv(s: &str) -> Result<(String, f64), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got `{s}`"))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("`{v}` in `{s}` is not a number"))?;
    Ok((k.trim().to_string(), v))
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

/// `symdyn fmu`: resolves a model name to its spec in model-spec/, exports, reports.
fn fmu(
    model: &str,
    kind: symdyn::fmu::Kind,
    cs_method: &str,
    cs_step: Option<f64>,
    out: PathBuf,
) -> ExitCode {
    let mut opts = symdyn::fmu::Options::new(out);
    opts.kind = kind;
    opts.cs_step = cs_step;
    opts.cs_method = match cs_method.parse() {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: --cs-method: {e}");
            return ExitCode::FAILURE;
        }
    };
    let file = std::path::Path::new(model);
    let spec = if file.is_file() {
        file.to_path_buf()
    } else if let Some(info) = symdyn::models::find(model) {
        opts.source_dir.join("model-spec").join(info.spec)
    } else {
        let names: Vec<&str> = symdyn::models::MODELS.iter().map(|m| m.name).collect();
        let hint = symdyn::scenario::did_you_mean(model, names.iter().copied())
            .map(|c| format!(" (did you mean `{c}`?)"))
            .unwrap_or_default();
        eprintln!(
            "error: `{model}` is neither a spec file nor a model of model-spec/{hint}; models: {}",
            names.join(", ")
        );
        return ExitCode::FAILURE;
    };
    match symdyn::fmu::export(&spec, &opts) {
        Ok(e) => {
            println!(
                "wrote {} ({:.0} kB; {:.1} s, of which cargo {:.1} s)",
                e.path.display(),
                e.bytes as f64 / 1e3,
                e.total_seconds,
                e.build_seconds
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn gen(
    file: &std::path::Path,
    out: Option<PathBuf>,
    stats: bool,
    no_egg: bool,
    lang: codegen::emit::Lang,
    opts: EmitOptions,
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
    let code = codegen::emit::standalone_in(lang, &model, &opts);
    let elapsed = start.elapsed();
    match &out {
        Some(path) => {
            if let Err(e) = symdyn::output::write_atomic(path, code.as_bytes()) {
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
            .map(|(((func, e), (_, f)), (_, p))| (func.name(), p, f, e))
            .collect();
        let saturation: Vec<String> = model
            .simplified
            .iter()
            .map(|a| {
                format!(
                    "{}: {} iterations, {} e-nodes, stop {}{}",
                    a.artifact.name(),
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
        let lanes: Vec<String> = model
            .lane_groups()
            .into_iter()
            .filter(|&(_, groups, _)| groups > 0)
            .map(|(f, groups, calls)| format!("{} {groups} ({calls} calls)", f.name()))
            .collect();
        let lines = function_lines(&code);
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
        } + &if lanes.is_empty() || !opts.lanes || lang == codegen::emit::Lang::Casadi {
            String::new()
        } else {
            format!("\nlane groups (--lanes): {}\n", lanes.join(", "))
        } + &format!(
            "\ngenerated lines: {} in all; {}\n",
            code.lines().count(),
            lines
                .iter()
                .map(|(f, n)| format!("{f} {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        // With the code on standard output, the statistics go to standard error.
        if out.is_some() {
            print!("{text}");
        } else {
            eprint!("{text}");
        }
    }
    ExitCode::SUCCESS
}
