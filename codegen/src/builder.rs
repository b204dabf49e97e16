//! The build-script API: a crate that embeds a model lists `symdyn-codegen` under
//! `[build-dependencies]` and generates the model's code into `OUT_DIR` at build time,
//! the way prost or bindgen output is embedded. Nothing generated is committed.
//!
//! ```no_run
//! // build.rs
//! use symdyn_codegen::{Builder, Float, Function};
//!
//! fn main() -> Result<(), symdyn_codegen::BuildError> {
//!     Builder::new("model-spec/quarter_car.model")
//!         .no_std()
//!         .float(Float::F32)
//!         .only(&[Function::Rhs, Function::Jacobian])
//!         .module("car")
//!         .write_to_out_dir("car.rs")?;
//!     Ok(())
//! }
//! ```
//!
//! and in the crate, `include!(concat!(env!("OUT_DIR"), "/car.rs"));` places `pub mod
//! car` with the generated API (`car::rhs`, `car::Params`, `car::state::z_s`, ...).
//!
//! What a build script needs and gets: `cargo:rerun-if-changed` for the spec and every
//! file it `use`s (found by loading it, so a new `use` is followed on the next build);
//! the spec's diagnostics as the build error (`file:line:col`, the offending text
//! underlined; `?` in `main` prints them); and a content-hash cache in `OUT_DIR`, so an
//! unchanged spec is not compiled again when something else made the script rerun.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::build::Cache;
use crate::diag::SourceMap;
use crate::emit::{self, EmitOptions, Float, Lang, Math};
use crate::{compile_file, CompileOptions, Function};

/// What to generate from one spec, and how. Every option defaults to what
/// `symdyn codegen FILE` does: std maths in `f64`, every function.
#[derive(Clone, Debug)]
pub struct Builder {
    spec: PathBuf,
    opts: EmitOptions,
    lang: Lang,
    module: Option<String>,
    bake: Vec<(String, f64)>,
    no_param_jacobians: bool,
}

/// Why a build-script generation failed: the spec's rendered diagnostics, or the file
/// that could not be read or written.
pub struct BuildError {
    message: String,
}

impl BuildError {
    fn new(message: impl Into<String>) -> BuildError {
        BuildError {
            message: message.into(),
        }
    }
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

// `fn main() -> Result<(), BuildError>` prints an error with `Debug`: the rendered
// diagnostics are what a build log must show, not a struct dump.
impl fmt::Debug for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for BuildError {}

/// One generated file's text and the spec files it was made from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Generated {
    /// The model's name in the spec.
    pub model: String,
    /// The generated source.
    pub code: String,
    /// The spec and every file it `use`s (canonical paths), what a rebuild depends on.
    pub inputs: Vec<PathBuf>,
}

impl Builder {
    /// Generation from the spec at `spec` (relative to the build script's directory,
    /// the crate's root, when run by cargo).
    pub fn new(spec: impl AsRef<Path>) -> Builder {
        Builder {
            spec: spec.as_ref().to_path_buf(),
            opts: EmitOptions::default(),
            lang: Lang::Rust,
            module: None,
            bake: Vec::new(),
            no_param_jacobians: false,
        }
    }

    /// Bakes the parameter `name` in as the constant `value` (a record's field by its
    /// plain name, `tyre_f_PCX1`): folded into the code, gone from `Params`. For a
    /// controller that wants fixed coefficients (a tyre property file's, say).
    pub fn bake(mut self, name: &str, value: f64) -> Builder {
        self.bake.retain(|(n, _)| n != name);
        self.bake.push((name.to_string(), value));
        self
    }

    /// Leaves out `param_jacobian` and `output_param_jacobian` (and their patterns), for
    /// a model with hundreds of parameters that nobody fits.
    pub fn no_param_jacobians(mut self) -> Builder {
        self.no_param_jacobians = true;
        self
    }

    /// For a `#![no_std]` crate: maths from `libm` (the crate then depends on `libm`),
    /// nothing from `std`. Same as `math(Math::Libm)`.
    pub fn no_std(self) -> Builder {
        self.math(Math::Libm)
    }

    /// The maths library the functions the inline kernels do not cover call.
    pub fn math(mut self, math: Math) -> Builder {
        self.opts.math = math;
        self
    }

    /// The float type of the whole API (`t`, arrays, `Params`, literals, maths).
    pub fn float(mut self, float: Float) -> Builder {
        self.opts.float = float;
        self
    }

    /// Only these functions (and what they call); the constants, name tables, index
    /// modules and `Params` are always there.
    pub fn only(mut self, functions: &[Function]) -> Builder {
        self.opts.only = Some(functions.to_vec());
        self
    }

    /// symdyn's own maths kernels inline (on by default; see [`EmitOptions::inline`]).
    pub fn inline_maths(mut self, on: bool) -> Builder {
        self.opts.inline = on;
        self
    }

    /// Also the ensemble functions, module `lanes` (see [`EmitOptions::ensemble`]): many
    /// cars per call for sweeps and Monte Carlo.
    pub fn ensemble(mut self) -> Builder {
        self.opts.ensemble = true;
        self
    }

    /// Long bodies split into chunks of `statements` (see [`EmitOptions::chunk`]).
    pub fn chunk(mut self, statements: usize) -> Builder {
        self.opts.chunk = Some(statements);
        self
    }

    /// Every emission option at once, for what the shorthands above do not cover.
    pub fn options(mut self, opts: EmitOptions) -> Builder {
        self.opts = opts;
        self
    }

    /// The target language: Rust (the default) or a C99 header.
    pub fn lang(mut self, lang: Lang) -> Builder {
        self.lang = lang;
        self
    }

    /// The name of the module the Rust file defines (default: the model's name in the
    /// spec). Must be a Rust identifier.
    pub fn module(mut self, name: &str) -> Builder {
        self.module = Some(name.to_string());
        self
    }

    /// The options this builder emits with.
    pub fn emit_options(&self) -> &EmitOptions {
        &self.opts
    }

    fn check_module(&self) -> Result<(), BuildError> {
        match &self.module {
            Some(name) if syn::parse_str::<syn::Ident>(name).is_err() => {
                Err(BuildError::new(format!(
                    "error: module name `{name}` is not a Rust identifier (for `{}`)",
                    self.spec.display()
                )))
            }
            _ => Ok(()),
        }
    }

    /// Compiles the spec and returns the code: for Rust, `pub mod NAME { ... }` (ready
    /// for `include!`), for C the header. A spec with errors gives its diagnostics.
    pub fn generate(&self) -> Result<Generated, BuildError> {
        self.check_module()?;
        let inputs = used_files(&self.spec);
        let copts = CompileOptions {
            bake: self.bake.clone(),
            no_param_jacobians: self.no_param_jacobians,
            ..CompileOptions::default()
        };
        let compiled =
            compile_file(&self.spec, &copts).map_err(|e| BuildError::new(e.to_string()))?;
        let Some(m) = compiled.model else {
            return Err(BuildError::new(format!(
                "error: `{}` defines no model (a file of `fn`s and `const`s is a library: \
                 generate from a file that `use`s it)",
                self.spec.display()
            )));
        };
        let code = match self.lang {
            Lang::Rust => {
                let name = self.module.as_deref().unwrap_or(&m.name);
                emit::module_named(&m, &self.opts, name)
            }
            lang => emit::standalone_in(lang, &m, &self.opts),
        };
        Ok(Generated {
            model: m.name.clone(),
            code,
            inputs,
        })
    }

    /// Generates and writes `path`; an unchanged file is left untouched (its time
    /// stamp too, so nothing that depends on it rebuilds).
    pub fn write_to(&self, path: impl AsRef<Path>) -> Result<Generated, BuildError> {
        let g = self.generate()?;
        write_if_changed(path.as_ref(), &g.code)?;
        Ok(g)
    }

    /// For a build script: writes `OUT_DIR/<file>` and prints `cargo:rerun-if-changed`
    /// for the spec and every file it uses (also when the spec has errors, so that the
    /// fix triggers the rebuild). An unchanged spec with the same options and the same
    /// symdyn-codegen comes from the cache that the target folder's builds share
    /// ([`Cache::shared`](crate::build::Cache::shared)). Returns the path written.
    pub fn write_to_out_dir(&self, file: &str) -> Result<PathBuf, BuildError> {
        let out = std::env::var_os("OUT_DIR").ok_or_else(|| {
            BuildError::new("error: OUT_DIR is not set: `write_to_out_dir` is for build scripts (use `write_to` elsewhere)")
        })?;
        let out = PathBuf::from(out);
        let dest = out.join(file);
        let inputs = used_files(&self.spec);
        if inputs.is_empty() {
            // A spec that cannot be read: rerun once it exists.
            println!("cargo:rerun-if-changed={}", self.spec.display());
        }
        for f in &inputs {
            println!("cargo:rerun-if-changed={}", f.display());
        }
        self.check_module()?;
        let cache = Cache::shared(&out, "").ok();
        let extra = format!(
            "{:?} {:?} {:?} {:?} {}",
            self.opts, self.lang, self.module, self.bake, self.no_param_jacobians
        );
        let key = cache.as_ref().and_then(|c| c.key(&self.spec, &extra));
        if let (Some(c), Some(k)) = (&cache, &key) {
            if let Some(code) = c.get(k, "gen") {
                write_if_changed(&dest, &code)?;
                return Ok(dest);
            }
        }
        let g = self.generate()?;
        write_if_changed(&dest, &g.code)?;
        if let (Some(c), Some(k)) = (&cache, &key) {
            // Best effort: a cache that cannot be written only costs the next build.
            let _ = c.put(k, "gen", g.code.as_bytes());
        }
        Ok(dest)
    }
}

/// The spec and every file it `use`s, as loaded (canonical paths); empty when the spec
/// cannot be read.
pub fn used_files(spec: &Path) -> Vec<PathBuf> {
    let mut map = SourceMap::default();
    let mut errors = Vec::new();
    if crate::load::load(spec, &mut map, &mut errors).is_err() {
        return Vec::new();
    }
    map.files().iter().map(|f| f.path.clone()).collect()
}

fn write_if_changed(path: &Path, text: &str) -> Result<(), BuildError> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return Ok(());
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            BuildError::new(format!("error: cannot create `{}`: {e}", dir.display()))
        })?;
    }
    std::fs::write(path, text)
        .map_err(|e| BuildError::new(format!("error: cannot write `{}`: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tempdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("symdyn-builder-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn generates_a_named_module_and_lists_used_files() {
        let dir = tempdir("ok");
        std::fs::write(dir.join("lib.model"), "fn sq(x) -> y { x * x }\n").unwrap();
        let spec = dir.join("a.model");
        std::fs::write(
            &spec,
            "use \"lib.model\";\nmodel a { state x = 1.0; der x = -sq(x); }\n",
        )
        .unwrap();
        let g = Builder::new(&spec)
            .no_std()
            .float(Float::F32)
            .only(&[Function::Rhs])
            .module("car")
            .generate()
            .unwrap();
        assert_eq!(g.model, "a");
        assert!(g.code.starts_with("pub mod car {"), "{}", &g.code[..40]);
        assert!(g.code.contains("pub fn rhs("));
        assert!(!g.code.contains("pub fn jacobian("), "--only is honoured");
        assert!(g.code.contains("f32"));
        assert_eq!(g.inputs.len(), 2, "{:?}", g.inputs);
        let out = dir.join("sub/out.rs");
        Builder::new(&spec).write_to(&out).unwrap();
        assert!(std::fs::read_to_string(&out)
            .unwrap()
            .starts_with("pub mod a {"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors_are_rendered_with_their_place() {
        let dir = tempdir("err");
        let spec = dir.join("bad.model");
        std::fs::write(&spec, "model b {\n    state x = 1.0;\n    der x = y;\n}\n").unwrap();
        let e = Builder::new(&spec).generate().unwrap_err();
        let text = format!("{e:?}");
        assert!(text.contains("bad.model:3:"), "{text}");
        assert!(text.contains('y'), "{text}");
        let e = Builder::new(&spec).module("fn").generate().unwrap_err();
        assert!(e.to_string().contains("not a Rust identifier"), "{e}");
        let e = Builder::new(dir.join("missing.model"))
            .generate()
            .unwrap_err();
        assert!(e.to_string().contains("missing.model"), "{e}");
        std::fs::write(&spec, "fn f(x) -> y { x }\n").unwrap();
        let e = Builder::new(&spec).generate().unwrap_err();
        assert!(e.to_string().contains("defines no model"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
