//! `symdyn codegen FILE [-o OUT]`: the standalone file of a spec (Rust, C or CasADi),
//! for C and for a file to copy; Rust crates use `symdyn_codegen::Builder` instead.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use crate::codegen::emit::Lang;
use crate::codegen::{self, CompileError, CompileOptions, EmitOptions, Float, Function, Math};

/// Arguments of `symdyn codegen`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The spec (`*.model`).
    pub file: PathBuf,
    /// Output file (default: standard output).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Call `libm` for transcendental functions, for `#![no_std]` crates.
    #[arg(long)]
    pub no_std: bool,
    /// Print operation counts per artifact: as parsed, after folding + CSE, after egg.
    #[arg(long)]
    pub stats: bool,
    /// Turn equality saturation off (folding and CSE only).
    #[arg(long)]
    pub no_egg: bool,
    /// Emit only these functions, comma-separated (`rhs,jacobian_sparse,outputs`);
    /// the constants, name tables, index modules and `Params` are always there.
    #[arg(long, value_delimiter = ',', value_parser = parse_function)]
    pub only: Option<Vec<Function>>,
    /// The float type: f64 or f32 (`t`, arrays, `Params`, literals and maths).
    #[arg(long, default_value = "f64", value_parser = parse_float)]
    pub float: Float,
    /// The target language: rust, c (one C99 header, only `<math.h>`), or casadi (a
    /// Python module building the equations as CasADi SX, for peer benchmarks).
    #[arg(long, default_value = "rust", value_parser = parse_lang)]
    pub lang: Lang,
    /// Split every Rust function body of more than N statements into `#[inline(never)]`
    /// chunks of N (default: bodies of more than 4000 into chunks of 1500; in C, N also
    /// bounds the zero fills and scatters written out statement by statement).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub chunk: Option<u64>,
    /// Maths: `inline` (symdyn's own f64 kernels for atan, atan2, sin, cos, exp, tanh,
    /// ln, within 2 ulp, the same bits on every platform; the rest as `call`) or
    /// `call` (std, or libm with --no-std); see docs/generated-api.md.
    #[arg(long, default_value = "inline", value_parser = ["call", "inline"])]
    pub math: String,
    /// Lane groups: `on` emits the independent calls of one maths function (the four
    /// tyres' copies) as one call over `[f64; N]`, vectorized with `--math inline`;
    /// same results either way (see docs/generated-api.md).
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub lanes: String,
    /// Packs: `on` also computes the arithmetic of isomorphic subgraphs (the corners'
    /// copies of a tyre formula) four lanes at once, with lane groups, the wide copy and
    /// `--math inline`; same results either way (see docs/generated-api.md).
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub packs: String,
    /// The wide copy: `on` compiles each Rust function (unless chunked) also with
    /// AVX2, chosen at run time by CPUID on x86-64; same results either way (see
    /// docs/generated-api.md).
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    pub wide: String,
    /// Also emit the ensemble functions, module `lanes`: `rhs`, `outputs`,
    /// `rhs_and_jacobian(_sparse)` over 4 points at once in f64, 8 in f32 (structure of
    /// arrays), each lane with the scalar function's bits (see docs/generated-api.md).
    #[arg(long)]
    pub ensemble: bool,
    /// Bake parameters in as constants (folded, gone from `Params`): `NAME=VALUE`, or
    /// `RECORD=FILE.tir` for every field of a tyre record (`tyre_f=front.tir`).
    /// Repeatable.
    #[arg(long, value_name = "NAME=VALUE")]
    pub bake: Vec<String>,
}

/// The parameters `--bake` names, with their values (a .tir file gives a record's).
fn baked(items: &[String]) -> Result<Vec<(String, f64)>, String> {
    let mut out = Vec::new();
    for item in items {
        let Some((name, value)) = item.split_once('=') else {
            return Err(format!(
                "--bake `{item}`: expected NAME=VALUE or RECORD=FILE.tir"
            ));
        };
        if let Ok(v) = value.parse::<f64>() {
            out.push((name.to_string(), v));
            continue;
        }
        let t = crate::tyre::load(std::path::Path::new(value))
            .map_err(|e| format!("--bake {name}: {e}"))?;
        // On stderr: stdout may be the generated code.
        for w in &t.warnings {
            eprintln!("warning: --bake {name} ({value}): {w}");
        }
        for (k, v) in &t.coefficients {
            out.push((format!("{name}_{k}"), *v));
        }
    }
    Ok(out)
}

/// The clap adapter of [`Lang`].
fn parse_lang(s: &str) -> Result<Lang, String> {
    match s {
        "rust" => Ok(Lang::Rust),
        "c" => Ok(Lang::C),
        "casadi" => Ok(Lang::Casadi),
        _ => Err(format!("unknown language `{s}`; valid: rust, c, casadi")),
    }
}

/// The clap adapter of [`Float`].
fn parse_float(s: &str) -> Result<Float, String> {
    match s {
        "f64" => Ok(Float::F64),
        "f32" => Ok(Float::F32),
        _ => Err(format!("unknown float type `{s}`; valid: f64, f32")),
    }
}

/// The clap adapter of [`Function`].
fn parse_function(s: &str) -> Result<Function, String> {
    s.parse()
}

impl Args {
    /// The emit options the flags select.
    pub fn emit_options(&self) -> EmitOptions {
        EmitOptions {
            math: if self.no_std { Math::Libm } else { Math::Std },
            only: self.only.clone(),
            float: self.float,
            chunk: self.chunk.map(|n| n as usize),
            inline: self.math == "inline",
            lanes: self.lanes == "on",
            packs: self.packs == "on",
            wide: self.wide == "on",
            ensemble: self.ensemble,
        }
    }

    /// Compiles, emits, writes (atomically) or prints, and with `--stats` reports.
    pub fn run(self) -> ExitCode {
        let opts = self.emit_options();
        let file = &self.file;
        let bake = match baked(&self.bake) {
            Ok(b) => b,
            Err(e) => return super::fail(&e),
        };
        let start = Instant::now();
        let compiled = match codegen::compile_file(
            file,
            &CompileOptions {
                parsed_counts: self.stats,
                no_egg: self.no_egg,
                bake,
                ..Default::default()
            },
        ) {
            Ok(c) => c,
            Err(e) => {
                eprint!("{e}");
                if matches!(e, CompileError::Io(_)) {
                    eprintln!();
                }
                return ExitCode::FAILURE;
            }
        };
        let Some(model) = compiled.model.as_ref() else {
            return super::fail(&format!(
                "{} holds no `model` (it is a library of fns and consts): nothing to generate",
                file.display()
            ));
        };
        let code = codegen::emit::standalone_in(self.lang, model, &opts);
        let elapsed = start.elapsed();
        match &self.out {
            Some(path) => {
                if let Err(e) = crate::output::write_atomic(path, code.as_bytes()) {
                    return super::fail(&format!("cannot write {}: {e}", path.display()));
                }
            }
            None => print!("{code}"),
        }
        if self.stats {
            let text = stats(&compiled, model, &code, elapsed.as_secs_f64(), &self, &opts);
            // With the code on standard output, the statistics go to standard error.
            if self.out.is_some() {
                print!("{text}");
            } else {
                eprint!("{text}");
            }
        }
        ExitCode::SUCCESS
    }
}

/// The `--stats` report: operation counts per stage, saturation, lane groups, lines.
fn stats(
    compiled: &codegen::Compiled,
    model: &codegen::Model,
    code: &str,
    seconds: f64,
    args: &Args,
    opts: &EmitOptions,
) -> String {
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
    let tallies = model.lane_tallies();
    // `f count (n what)` of each function with some.
    let per_function = |of: fn(&codegen::emit::LaneTally) -> (usize, usize), what: &str| {
        tallies
            .iter()
            .map(|(f, t)| (f, of(t)))
            .filter(|(_, (k, _))| *k > 0)
            .map(|(f, (k, n))| format!("{} {k} ({n} {what})", f.name()))
            .collect::<Vec<String>>()
    };
    let lanes = per_function(|t| (t.groups, t.calls), "calls");
    let packs = per_function(|t| (t.packs, t.packed), "nodes");
    let lines = function_lines(code);
    let mut text = format!(
        "model {}: {} states, {} inputs, {} params, {} outputs, {} Jacobian non-zeros; codegen {:.1} ms\n{}",
        model.name,
        model.states.len(),
        model.inputs.len(),
        model.params.len(),
        model.outputs.len(),
        model.jac.len(),
        seconds * 1e3,
        codegen::stats::table(&rows)
    );
    if !saturation.is_empty() {
        text += &format!("\nsaturation:\n  {}\n", saturation.join("\n  "));
    }
    if !(lanes.is_empty() || !opts.lanes || args.lang == Lang::Casadi) {
        text += &format!("\nlane groups (--lanes): {}\n", lanes.join(", "));
        if !packs.is_empty() && opts.packs && opts.inline && opts.wide {
            text += &format!("packs (--packs): {}\n", packs.join(", "));
        }
    }
    text += &format!(
        "\ngenerated lines: {} in all; {}\n",
        code.lines().count(),
        lines
            .iter()
            .map(|(f, n)| format!("{f} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    text
}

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
