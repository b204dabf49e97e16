//! FMI 2.0 export: a model spec as an FMU (Model Exchange and Co-Simulation in one zip).
//!
//! [`export`] compiles the spec, writes `modelDescription.xml` from the codegen
//! [`Model`] (units, bounds, docs, and the dependencies of ModelStructure from the
//! generated sparsity patterns), builds the shared library with cargo from a crate it
//! writes under the build directory (the generated model, `fmi/src/fmi2.rs` of this
//! source tree, and `symdyn-runtime`), and zips both.
//!
//! Value references follow `fmi2.rs`'s layout: parameters, inputs, states, derivatives,
//! outputs, one real each, numbered from 0 in that order; ScalarVariable index = value
//! reference + 1.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use symdyn_codegen::emit::{self, EmitOptions, Lang};
use symdyn_codegen::lower::Var;
use symdyn_codegen::{compile_file, CompileError, CompileOptions, Model};
use symdyn_runtime::any::Method;

/// Which interfaces the FMU offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Model Exchange only.
    ModelExchange,
    /// Co-Simulation only.
    CoSimulation,
    /// Both (the default).
    Both,
}

impl std::str::FromStr for Kind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "me" => Ok(Kind::ModelExchange),
            "cs" => Ok(Kind::CoSimulation),
            "both" => Ok(Kind::Both),
            _ => Err(format!("unknown FMU kind `{s}`: me, cs or both")),
        }
    }
}

/// What to export and how.
#[derive(Clone, Debug)]
pub struct Options {
    /// Interfaces.
    pub kind: Kind,
    /// The integrator of `fmi2DoStep`.
    pub cs_method: Method,
    /// Its fixed step (required by the fixed-step methods, optional for the others).
    pub cs_step: Option<f64>,
    /// Where the FMU goes (`DIR/NAME.fmu`).
    pub out_dir: PathBuf,
    /// Where the crate of the shared library is built; cargo's target directory is
    /// `build_dir/target`, shared by every export so the runtime compiles once.
    pub build_dir: PathBuf,
    /// The symdyn source tree (its `runtime/` and `fmi/` crates and `Cargo.lock`).
    pub source_dir: PathBuf,
    /// An optimised library (cargo's release profile, the default). `false` builds it
    /// unoptimised (the dev profile): the same code, in a third of the build time, for
    /// checks that run the FMU briefly.
    pub optimised: bool,
}

impl Options {
    /// Defaults: both kinds, Rosenbrock for CS, into `out_dir`; the source tree this
    /// binary was built from (or `$SYMDYN_SOURCE_DIR`), building in its `target/fmu`.
    pub fn new(out_dir: PathBuf) -> Self {
        let source_dir = std::env::var_os("SYMDYN_SOURCE_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| {
                // This crate is `crates/fmi/` of the source tree.
                let fmi = Path::new(env!("CARGO_MANIFEST_DIR"));
                let root = fmi.join("../..");
                root.canonicalize().unwrap_or(root)
            });
        let build_dir = std::env::var_os("SYMDYN_FMU_BUILD_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| source_dir.join("target").join("fmu"));
        Options {
            kind: Kind::Both,
            cs_method: Method::Rosenbrock,
            cs_step: None,
            out_dir,
            build_dir,
            source_dir,
            optimised: true,
        }
    }
}

/// Writes `contents` to `path` through a temporary file beside it, renamed into
/// place: a reader (or a second export of the same model) never sees half a file.
fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    let mut tmp = tempfile::NamedTempFile::new_in(dir.unwrap_or(Path::new(".")))?;
    tmp.write_all(contents)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// What an export produced.
#[derive(Clone, Debug)]
pub struct Exported {
    /// The `.fmu` file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: u64,
    /// Seconds spent in cargo building the shared library.
    pub build_seconds: f64,
    /// Seconds in all.
    pub total_seconds: f64,
}

/// The platform folder and library suffix of this machine, as FMI 2.0 names them.
pub fn platform() -> Result<(&'static str, &'static str), String> {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok(("linux64", "so")),
        ("linux", "x86") => Ok(("linux32", "so")),
        ("macos", "x86_64" | "aarch64") => Ok(("darwin64", "dylib")),
        ("windows", "x86_64") => Ok(("win64", "dll")),
        ("windows", "x86") => Ok(("win32", "dll")),
        (os, arch) => Err(format!(
            "FMI 2.0 names no platform folder for {os} on {arch}"
        )),
    }
}

/// Exports `spec` as `out_dir/NAME.fmu`.
pub fn export(spec: &Path, opts: &Options) -> Result<Exported, String> {
    let start = Instant::now();
    if opts.cs_method.needs_step() && opts.cs_step.is_none() {
        return Err(format!(
            "--cs-method {} takes a fixed step: give --cs-step H",
            opts.cs_method.name()
        ));
    }
    if let Some(h) = opts.cs_step {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("--cs-step {h} is not a positive number of seconds"));
        }
        if !opts.cs_method.accepts_step() {
            return Err(format!(
                "--cs-method {} is adaptive only: drop --cs-step",
                opts.cs_method.name()
            ));
        }
    }
    let (platform, suffix) = platform()?;
    let fmi2 = opts.source_dir.join("crates/fmi/src/fmi2.rs");
    let runtime = opts.source_dir.join("runtime");
    if !fmi2.is_file() || !runtime.join("Cargo.toml").is_file() {
        return Err(format!(
            "symdyn fmu builds the FMU's library from symdyn's source tree, and {} is not \
             one (no fmi/src/fmi2.rs or runtime/Cargo.toml): set SYMDYN_SOURCE_DIR to a \
             checkout",
            opts.source_dir.display()
        ));
    }
    let model = match compile_file(spec, &CompileOptions::default()) {
        Ok(c) => c.model.ok_or_else(|| {
            format!(
                "{} holds no `model` (it is a library of fns and consts): nothing to export",
                spec.display()
            )
        })?,
        Err(CompileError::Io(e)) => return Err(e),
        Err(CompileError::Spec(d)) => return Err(d.to_string()),
    };
    let name = model.name.clone();
    let code = emit::standalone_in(Lang::Rust, &model, &EmitOptions::default());
    let guid = guid_of(&model, &code, opts);
    let xml = model_description(&model, opts.kind, &guid);

    // The crate of the shared library.
    let dir = opts.build_dir.join("crates").join(&name);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let write = |file: &str, text: &str| {
        let p = dir.join(file);
        // Unchanged files keep their time stamps, so cargo does not rebuild them.
        if std::fs::read_to_string(&p).ok().as_deref() == Some(text) {
            return Ok(());
        }
        // Renamed into place: two exports of one model may build at the same time.
        write_atomic(&p, text.as_bytes()).map_err(|e| format!("cannot write {}: {e}", p.display()))
    };
    write("model.rs", &code)?;
    write("lib.rs", &lib_rs(&guid, opts, &fmi2))?;
    write("Cargo.toml", &cargo_toml(&name, &runtime))?;
    let lock = opts.source_dir.join("Cargo.lock");
    if let Ok(l) = std::fs::read_to_string(&lock) {
        write("Cargo.lock", &l)?;
    }
    let target = opts.build_dir.join("target");
    let built = Instant::now();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let run = |offline: bool| {
        let mut c = Command::new(&cargo);
        c.arg("build");
        if opts.optimised {
            c.arg("--release");
        }
        c.arg("--lib")
            .arg("--quiet")
            .arg("--manifest-path")
            .arg(dir.join("Cargo.toml"))
            .env("CARGO_TARGET_DIR", &target)
            // A parent cargo's settings (profile, target) are not this build's.
            .env_remove("CARGO_BUILD_TARGET")
            .env_remove("RUSTFLAGS");
        if offline {
            c.arg("--offline");
        }
        c.output()
    };
    // Offline first: the dependencies are those of symdyn itself, in the local cache.
    let out = match run(true) {
        Ok(o) if o.status.success() => o,
        _ => run(false).map_err(|e| {
            format!(
                "cannot run cargo ({}): {e}; symdyn fmu needs a Rust toolchain",
                cargo.to_string_lossy()
            )
        })?,
    };
    if !out.status.success() {
        return Err(format!(
            "cargo could not build the FMU's library in {}:\n{}",
            dir.display(),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let build_seconds = built.elapsed().as_secs_f64();
    let profile_dir = if opts.optimised { "release" } else { "debug" };
    let lib = target.join(profile_dir).join(match suffix {
        "dll" => format!("{name}.dll"),
        _ => format!("lib{name}.{suffix}"),
    });
    let binary = std::fs::read(&lib).map_err(|e| format!("cannot read {}: {e}", lib.display()))?;

    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| format!("cannot create {}: {e}", opts.out_dir.display()))?;
    let path = opts.out_dir.join(format!("{name}.fmu"));
    let zip = archive(&[
        ("modelDescription.xml".to_string(), xml.into_bytes()),
        (format!("binaries/{platform}/{name}.{suffix}"), binary),
    ])?;
    write_atomic(&path, &zip).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(Exported {
        bytes: zip.len() as u64,
        path,
        build_seconds,
        total_seconds: start.elapsed().as_secs_f64(),
    })
}

/// A deflate zip of `files` (paths with `/`, relative to the root).
fn archive(files: &[(String, Vec<u8>)]) -> Result<Vec<u8>, String> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut z = zip::ZipWriter::new(&mut buf);
        let o = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        for (name, data) in files {
            z.start_file(name.as_str(), o)
                .map_err(|e| format!("zip: {e}"))?;
            z.write_all(data).map_err(|e| format!("zip: {e}"))?;
        }
        z.finish().map_err(|e| format!("zip: {e}"))?;
    }
    Ok(buf.into_inner())
}

fn cargo_toml(name: &str, runtime: &Path) -> String {
    format!(
        r#"# Written by `symdyn fmu`: the shared library of the FMU {name}.
[package]
name = "{name}-fmu"
version = "0.1.0"
edition = "2021"
publish = false

[lib]
name = "{name}"
path = "lib.rs"
crate-type = ["cdylib"]

[dependencies]
symdyn-runtime = {{ path = {runtime:?} }}

# Its own workspace, not the one of the directory it sits in.
[workspace]

[profile.release]
opt-level = 3
# Entry points catch panics, which needs unwinding.
panic = "unwind"

# An unoptimised build (`Options::optimised = false`) is for checks: no debugger.
[profile.dev]
debug = false
panic = "unwind"
"#,
        runtime = runtime.display().to_string()
    )
}

fn lib_rs(guid: &str, opts: &Options, fmi2: &Path) -> String {
    let method = format!("{:?}", opts.cs_method);
    let step = match opts.cs_step {
        Some(h) => format!("Some({h:?})"),
        None => "None".into(),
    };
    format!(
        r#"//! Written by `symdyn fmu`: the generated model and symdyn's FMI 2.0 interface.

#[allow(clippy::all, dead_code, unused)]
#[rustfmt::skip]
#[path = "model.rs"]
mod model;

mod config {{
    use symdyn_runtime::any::Method;
    pub const GUID: &str = {guid:?};
    pub const CS_METHOD: Method = Method::{method};
    pub const CS_STEP: Option<f64> = {step};
}}

#[path = {fmi2:?}]
pub mod fmi2;
"#,
        fmi2 = fmi2.display().to_string()
    )
}

/// A GUID from the model's equations (its generated code), names and export options:
/// the same export gives the same GUID, any change another.
fn guid_of(model: &Model, code: &str, opts: &Options) -> String {
    // FNV-1a, 128 bits as two 64-bit lanes with different offsets.
    let mut h = [0xcbf2_9ce4_8422_2325u64, 0x6c62_272e_07bb_0142u64];
    let feed = |h: &mut [u64; 2], bytes: &[u8]| {
        for &b in bytes {
            for (k, v) in h.iter_mut().enumerate() {
                *v ^= u64::from(b) + k as u64;
                *v = v.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    };
    feed(&mut h, model.name.as_bytes());
    feed(&mut h, code.as_bytes());
    feed(
        &mut h,
        format!("{:?} {:?} {:?}", opts.kind, opts.cs_method, opts.cs_step).as_bytes(),
    );
    let (a, b) = (h[0], h[1]);
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' | '\r' | '\t' => o.push(' '),
            c if (c as u32) < 0x20 => {}
            c => o.push(c),
        }
    }
    o
}

/// The first paragraph of a doc comment, on one line.
fn summary(doc: &str) -> String {
    doc.split("\n\n")
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// A number as XML wants it: shortest round trip, and no `inf`.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// SI base-unit exponents (kg, m, s, A, K) of a unit as the spec writes it; `None` for
/// a unit the spec grammar does not know (never, once the spec compiled).
fn base_units(unit: &str) -> Option<[i32; 5]> {
    symdyn_codegen::units::base_exponents(unit)
}

/// The text of modelDescription.xml.
pub fn model_description(model: &Model, kind: Kind, guid: &str) -> String {
    let name = &model.name;
    let (np, nu, nx) = (model.params.len(), model.inputs.len(), model.states.len());
    // ScalarVariable indices (1-based), in fmi2.rs's value-reference order.
    let input_ix = |i: usize| 1 + np + i;
    let state_ix = |i: usize| 1 + np + nu + i;
    let der_ix = |i: usize| 1 + np + nu + nx + i;
    let output_ix = |i: usize| 1 + np + nu + 2 * nx + i;

    let mut units: BTreeMap<String, [i32; 5]> = BTreeMap::new();
    for v in model
        .params
        .iter()
        .chain(&model.inputs)
        .chain(&model.states)
        .chain(&model.outputs)
    {
        if !v.unit.is_empty() {
            if let Some(d) = base_units(&v.unit) {
                units.insert(v.unit.clone(), d);
            }
        }
    }
    // A derivative's unit is its state's per second: its name and exponents.
    let der_unit = |u: &str| -> Option<(String, [i32; 5])> {
        if u.is_empty() {
            return None;
        }
        let mut d = base_units(u)?;
        let text = if d == [0; 5] && u == "1" {
            "1/s".to_string()
        } else if let Some(stem) = u.strip_suffix("/s") {
            format!("{stem}/s^2")
        } else {
            format!("{u}/s")
        };
        d[2] -= 1;
        Some((text, d))
    };
    let mut der_units = Vec::new();
    for s in &model.states {
        let u = der_unit(&s.unit);
        if let Some((text, d)) = &u {
            units.insert(text.clone(), *d);
        }
        der_units.push(u.map(|(text, _)| text));
    }

    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="symdyn {}" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        esc(name),
        guid,
        esc(&summary(&model.doc)),
        env!("CARGO_PKG_VERSION")
    );
    if kind != Kind::CoSimulation {
        let _ = writeln!(
            x,
            r#"  <ModelExchange modelIdentifier="{}" providesDirectionalDerivative="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>"#,
            esc(name)
        );
    }
    if kind != Kind::ModelExchange {
        let _ = writeln!(
            x,
            r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" providesDirectionalDerivative="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>"#,
            esc(name)
        );
    }
    if !units.is_empty() {
        let _ = writeln!(x, "  <UnitDefinitions>");
        for (u, d) in &units {
            let mut base = String::new();
            for (k, sym) in ["kg", "m", "s", "A", "K"].iter().enumerate() {
                if d[k] != 0 {
                    let _ = write!(base, r#" {sym}="{}""#, d[k]);
                }
            }
            let _ = writeln!(x, r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#, esc(u));
        }
        let _ = writeln!(x, "  </UnitDefinitions>");
        let _ = writeln!(x, "  <TypeDefinitions>");
        for u in units.keys() {
            let _ = writeln!(
                x,
                r#"    <SimpleType name="{}"><Real unit="{}"/></SimpleType>"#,
                esc(&type_name(u)),
                esc(u)
            );
        }
        let _ = writeln!(x, "  </TypeDefinitions>");
    }
    let _ = writeln!(
        x,
        r#"  <LogCategories><Category name="logStatusError" description="Errors: bad arguments, calls out of order, integration failures"/><Category name="logStatusFatal" description="Internal errors (a caught panic)"/></LogCategories>"#
    );
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0.0" stopTime="10.0" tolerance="1e-06"/>"#
    );
    let _ = writeln!(x, "  <ModelVariables>");
    let mut vr = 0usize;
    let mut var = |x: &mut String, v: &Var, name: &str, attrs: &str, real: String| {
        let doc = summary(&v.doc);
        let desc = if doc.is_empty() {
            String::new()
        } else {
            format!(r#" description="{}""#, esc(&doc))
        };
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{vr}"{desc} {attrs}><Real{real}/></ScalarVariable>"#,
            esc(name)
        );
        vr += 1;
    };
    let typed = |unit: &str| {
        if unit.is_empty() || base_units(unit).is_none() {
            String::new()
        } else {
            format!(r#" declaredType="{}""#, esc(&type_name(unit)))
        }
    };
    for p in &model.params {
        let mut real = typed(&p.unit);
        let _ = write!(real, r#" start="{}""#, num(p.value));
        if let Some(b) = &p.bound {
            if b.lo.is_finite() {
                let _ = write!(real, r#" min="{}""#, num(b.lo));
            }
            if b.hi.is_finite() {
                let _ = write!(real, r#" max="{}""#, num(b.hi));
            }
        }
        var(
            &mut x,
            p,
            &p.name,
            r#"causality="parameter" variability="tunable" initial="exact""#,
            real,
        );
    }
    for u in &model.inputs {
        let real = format!(r#"{} start="0.0""#, typed(&u.unit));
        var(
            &mut x,
            u,
            &u.name,
            r#"causality="input" variability="continuous""#,
            real,
        );
    }
    for s in &model.states {
        let real = format!(r#"{} start="{}""#, typed(&s.unit), num(s.value));
        var(
            &mut x,
            s,
            &s.name,
            r#"causality="local" variability="continuous" initial="exact""#,
            real,
        );
    }
    for (i, s) in model.states.iter().enumerate() {
        let ty = der_units[i].as_deref().map(typed).unwrap_or_default();
        let real = format!(r#"{ty} derivative="{}""#, state_ix(i));
        let d = Var {
            doc: format!("Time derivative of {}", s.name),
            ..s.clone()
        };
        var(
            &mut x,
            &d,
            &format!("der({})", s.name),
            r#"causality="local" variability="continuous""#,
            real,
        );
    }
    for y in &model.outputs {
        let real = typed(&y.unit);
        var(
            &mut x,
            y,
            &y.name,
            r#"causality="output" variability="continuous" initial="calculated""#,
            real,
        );
    }
    let _ = writeln!(x, "  </ModelVariables>");

    // Dependencies from the sparsity patterns: states and inputs, ascending indices.
    let deps = |states: &[(usize, usize, _)], inputs: &[(usize, usize, _)], row: usize| {
        let mut d: Vec<usize> = inputs
            .iter()
            .filter(|e| e.0 == row)
            .map(|e| input_ix(e.1))
            .chain(states.iter().filter(|e| e.0 == row).map(|e| state_ix(e.1)))
            .collect();
        d.sort_unstable();
        d.dedup();
        d.iter()
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let unknown = |x: &mut String, index: usize, d: &str| {
        let _ = writeln!(x, r#"      <Unknown index="{index}" dependencies="{d}"/>"#);
    };
    let _ = writeln!(x, "  <ModelStructure>");
    if !model.outputs.is_empty() {
        let _ = writeln!(x, "    <Outputs>");
        for i in 0..model.outputs.len() {
            unknown(
                &mut x,
                output_ix(i),
                &deps(&model.output_jac, &model.output_input_jac, i),
            );
        }
        let _ = writeln!(x, "    </Outputs>");
    }
    if nx > 0 {
        let _ = writeln!(x, "    <Derivatives>");
        for i in 0..nx {
            unknown(&mut x, der_ix(i), &deps(&model.jac, &model.input_jac, i));
        }
        let _ = writeln!(x, "    </Derivatives>");
    }
    // Initial unknowns: the derivatives and outputs, ascending; without `dependencies`
    // (they depend on the parameters too, and "all knowns" is what that means).
    if nx + model.outputs.len() > 0 {
        let _ = writeln!(x, "    <InitialUnknowns>");
        for i in 0..nx {
            let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, der_ix(i));
        }
        for i in 0..model.outputs.len() {
            let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, output_ix(i));
        }
        let _ = writeln!(x, "    </InitialUnknowns>");
    }
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

/// The SimpleType of a unit.
fn type_name(unit: &str) -> String {
    format!("Real[{unit}]")
}
