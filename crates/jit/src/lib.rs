//! symdyn-jit: a spec file compiled in-process to native functions, so that the CLI,
//! the fit and Python run any model without rebuilding symdyn.
//!
//! The front end is the build-time one ([`symdyn_codegen::compile_file`]: parse, check,
//! lower, differentiate, simplify with egg); this crate translates the same simplified
//! graphs, artifact by artifact, to Cranelift IR (`lower.rs`) and compiles them with
//! `cranelift-jit`. The maths calls go to symdyn's own kernels, the functions the
//! build-time code inlines, so a [`JitModel`] gives the registry's values bit for bit
//! (`tests/bits.rs` checks every registry model).
//!
//! ```no_run
//! use symdyn_jit::{JitModel, JitOptions};
//! let m = JitModel::compile("model-spec/van_der_pol.model".as_ref(), &JitOptions::default())?;
//! let (x, u, p) = (m.x0().to_vec(), vec![0.0; m.n_inputs()], m.param_defaults().to_vec());
//! let mut dx = vec![0.0; m.n_states()];
//! m.rhs(0.0, &x, &u, &p, &mut dx).map_err(|e| e.to_string())?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Invariants: no panic on any spec (errors are [`JitError`]s); every function checks
//! the lengths of its slices before the compiled code touches them; a [`JitModel`] is
//! immutable once compiled, so it is `Send + Sync` and its functions run on any thread.

mod helpers;
mod lower;
mod slots;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cranelift_codegen::settings::{self, Configurable};
use cranelift_codegen::Context;
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, FuncId, Linkage, Module};

use symdyn_codegen::ast::Interval;
use symdyn_codegen::ir::Id;
use symdyn_codegen::{compile_file, compile_source, Artifact, CompileError, CompileOptions};
pub use symdyn_models_core::{ModelInfo, ParamBoundError, ShapeError};

use lower::{Imports, Lower, Store, TableData};

/// What to compile.
#[derive(Clone, Debug)]
pub struct JitOptions {
    /// Also compile `param_jacobian` and `output_param_jacobian` (what a fit needs). A
    /// model with hundreds of parameters (a .tir car) compiles in a fraction of the time
    /// without them.
    pub param_jacobians: bool,
    /// Parameters baked in as constants, as `symdyn codegen --bake`.
    pub bake: Vec<(String, f64)>,
    /// The model the file must hold (`None`: whichever it holds); another name is an
    /// error that names both.
    pub name: Option<String>,
}

impl Default for JitOptions {
    /// Every function, nothing baked, any model name.
    fn default() -> Self {
        JitOptions {
            param_jacobians: true,
            bake: Vec::new(),
            name: None,
        }
    }
}

/// Why a spec did not compile.
#[derive(Debug, Clone)]
pub enum JitError {
    /// The spec has errors: the diagnostics as `symdyn check` prints them
    /// (`file:line:col`, the source line, a caret).
    Spec(String),
    /// A file could not be read.
    Io(String),
    /// The file is a library (`fn`s and `const`s) with no model.
    NoModel(PathBuf),
    /// The file holds another model than the one asked for.
    WrongName {
        /// The file.
        file: PathBuf,
        /// The name asked for.
        wanted: String,
        /// The model the file holds.
        found: String,
    },
    /// Cranelift failed (a bug of this crate, reported rather than a panic).
    Backend(String),
}

impl std::fmt::Display for JitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JitError::Spec(d) => f.write_str(d.trim_end()),
            JitError::Io(m) => write!(f, "error: {m}"),
            JitError::NoModel(p) => write!(
                f,
                "error: {} holds no `model` (a library of `fn`s and `const`s)",
                p.display()
            ),
            JitError::WrongName {
                file,
                wanted,
                found,
            } => write!(
                f,
                "error: {} holds model `{found}`, not `{wanted}`",
                file.display()
            ),
            JitError::Backend(m) => write!(f, "error: the run-time compiler failed: {m}"),
        }
    }
}

impl std::error::Error for JitError {}

impl From<CompileError> for JitError {
    fn from(e: CompileError) -> Self {
        match e {
            CompileError::Io(m) => JitError::Io(m),
            CompileError::Spec(d) => JitError::Spec(d.to_string()),
        }
    }
}

/// A compiled function `(t, x, u, p, out)`.
type F1 = unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *mut f64);
/// A compiled function `(t, x, u, p, dx, out)`.
type F2 = unsafe extern "C" fn(f64, *const f64, *const f64, *const f64, *mut f64, *mut f64);

/// The compiled functions.
#[derive(Clone, Copy)]
struct Fns {
    rhs: F1,
    jacobian: F1,
    jacobian_sparse: F1,
    input_jacobian: F1,
    outputs: F1,
    rhs_and_jacobian: F2,
    rhs_and_jacobian_sparse: F2,
    output_jacobian: F1,
    output_input_jacobian: F1,
    param_jacobian: Option<F1>,
    output_param_jacobian: Option<F1>,
}

/// A variable of the model: name, unit, doc.
#[derive(Clone, Debug, PartialEq)]
pub struct Var {
    /// Name as in the spec.
    pub name: String,
    /// Unit as written (empty when not annotated).
    pub unit: String,
    /// Doc comment.
    pub doc: String,
}

/// Names, units, values and patterns of a model: what the generated constants hold.
#[derive(Clone, Debug)]
pub struct Meta {
    /// Model name.
    pub name: String,
    /// The spec file as given.
    pub spec: String,
    /// Doc comment of the model.
    pub doc: String,
    /// States.
    pub states: Vec<Var>,
    /// Inputs.
    pub inputs: Vec<Var>,
    /// Parameters.
    pub params: Vec<Var>,
    /// Outputs.
    pub outputs: Vec<Var>,
    /// Initial state.
    pub x0: Vec<f64>,
    /// Default parameters.
    pub param_defaults: Vec<f64>,
    /// The bounds of each parameter, `None` where unbounded.
    pub bounds: Vec<Option<Interval>>,
    /// The `#[position]` states (semi-implicit Euler).
    pub positions: Vec<usize>,
    /// Structural non-zeros of ∂rhs/∂x, row-major.
    pub jac_pattern: Vec<(usize, usize)>,
    /// Of ∂rhs/∂u.
    pub input_jac_pattern: Vec<(usize, usize)>,
    /// Of ∂y/∂x.
    pub output_jac_pattern: Vec<(usize, usize)>,
    /// Of ∂y/∂u.
    pub output_input_jac_pattern: Vec<(usize, usize)>,
    /// Of ∂rhs/∂p (empty without parameter Jacobians).
    pub param_jac_pattern: Vec<(usize, usize)>,
    /// Of ∂y/∂p.
    pub output_param_jac_pattern: Vec<(usize, usize)>,
}

/// The compiled code and what it reads: it lives as long as the model.
struct Inner {
    meta: Meta,
    /// The parameter names as a `ParamBoundError` holds them.
    param_names: &'static [&'static str],
    fns: Fns,
    // Read by the compiled code through the addresses baked into it.
    _tables: Vec<TableData>,
    module: Option<JITModule>,
}

impl Drop for Inner {
    fn drop(&mut self) {
        if let Some(m) = self.module.take() {
            // SAFETY: the last handle to the model is going, so no function pointer of
            // this module survives (the `ModelInfo` of a slot holds a handle forever).
            unsafe { m.free_memory() };
        }
    }
}

// SAFETY: after `finalize_definitions` the module is only kept to free its memory; the
// compiled functions read their arguments and the immutable tables, nothing else.
unsafe impl Send for Inner {}
// SAFETY: as above: nothing is mutated after compilation.
unsafe impl Sync for Inner {}

/// A model compiled at run time: the generated API's functions on slices, and its
/// metadata. Cloning shares the compiled code.
#[derive(Clone)]
pub struct JitModel {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for JitModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JitModel")
            .field("name", &self.inner.meta.name)
            .field("spec", &self.inner.meta.spec)
            .finish()
    }
}

/// The stack the translation runs on: a select's blocks nest as deep as the spec's
/// chains of `if`s, and the translation recurses once per level.
const STACK: usize = 1 << 30;

impl JitModel {
    /// Compiles the spec at `path` (and the files it `use`s).
    pub fn compile(path: &Path, opts: &JitOptions) -> Result<JitModel, JitError> {
        let copts = compile_options(opts);
        let c = compile_file(path, &copts)?;
        let m = c
            .model
            .ok_or_else(|| JitError::NoModel(path.to_path_buf()))?;
        Self::check_name(path, &m.name, opts)?;
        Self::from_model(&m)
    }

    /// Compiles spec text as if it were the file `path` (`use` resolves next to it).
    pub fn compile_source(
        path: &Path,
        text: &str,
        opts: &JitOptions,
    ) -> Result<JitModel, JitError> {
        let c = compile_source(path, text, &compile_options(opts))?;
        let m = c
            .model
            .ok_or_else(|| JitError::NoModel(path.to_path_buf()))?;
        Self::check_name(path, &m.name, opts)?;
        Self::from_model(&m)
    }

    fn check_name(path: &Path, found: &str, opts: &JitOptions) -> Result<(), JitError> {
        match &opts.name {
            Some(w) if w != found => Err(JitError::WrongName {
                file: path.to_path_buf(),
                wanted: w.clone(),
                found: found.to_string(),
            }),
            _ => Ok(()),
        }
    }

    /// Compiles a model the front end has already built (simplified when it was).
    pub fn from_model(m: &symdyn_codegen::Model) -> Result<JitModel, JitError> {
        std::thread::scope(|s| {
            std::thread::Builder::new()
                .name("symdyn-jit".into())
                .stack_size(STACK)
                .spawn_scoped(s, || build(m))
                .map_err(|e| JitError::Backend(format!("cannot start the compiler thread: {e}")))?
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p))
        })
    }

    /// Names, units, values, bounds and patterns.
    pub fn meta(&self) -> &Meta {
        &self.inner.meta
    }
    /// Model name.
    pub fn name(&self) -> &str {
        &self.inner.meta.name
    }
    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.inner.meta.states.len()
    }
    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.inner.meta.inputs.len()
    }
    /// Number of parameters.
    pub fn n_params(&self) -> usize {
        self.inner.meta.params.len()
    }
    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.inner.meta.outputs.len()
    }
    /// Initial state.
    pub fn x0(&self) -> &[f64] {
        &self.inner.meta.x0
    }
    /// Default parameters.
    pub fn param_defaults(&self) -> &[f64] {
        &self.inner.meta.param_defaults
    }
    /// Whether `param_jacobian` and `output_param_jacobian` were compiled.
    pub fn has_param_jacobians(&self) -> bool {
        self.inner.fns.param_jacobian.is_some()
    }

    fn check(&self, x: &[f64], u: &[f64], p: &[f64]) -> Result<(), ShapeError> {
        len("x", x.len(), self.n_states())?;
        len("u", u.len(), self.n_inputs())?;
        len("p", p.len(), self.n_params())
    }

    #[allow(clippy::too_many_arguments)]
    fn call1(
        &self,
        f: F1,
        (what, n): (&'static str, usize),
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), ShapeError> {
        self.check(x, u, p)?;
        len(what, out.len(), n)?;
        // SAFETY: every slice has the length the compiled function reads or writes.
        unsafe { f(t, x.as_ptr(), u.as_ptr(), p.as_ptr(), out.as_mut_ptr()) };
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn call2(
        &self,
        f: F2,
        (what, n): (&'static str, usize),
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dx: &mut [f64],
        out: &mut [f64],
    ) -> Result<(), ShapeError> {
        self.check(x, u, p)?;
        len("dx", dx.len(), self.n_states())?;
        len(what, out.len(), n)?;
        // SAFETY: every slice has the length the compiled function reads or writes.
        unsafe {
            f(
                t,
                x.as_ptr(),
                u.as_ptr(),
                p.as_ptr(),
                dx.as_mut_ptr(),
                out.as_mut_ptr(),
            )
        };
        Ok(())
    }

    /// `rhs`: `dx` = ẋ.
    pub fn rhs(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dx: &mut [f64],
    ) -> Result<(), ShapeError> {
        self.call1(self.inner.fns.rhs, ("dx", self.n_states()), t, x, u, p, dx)
    }
    /// `jacobian`: ∂ẋ/∂x, row-major `n × n`.
    pub fn jacobian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        jac: &mut [f64],
    ) -> Result<(), ShapeError> {
        let n = self.n_states();
        self.call1(self.inner.fns.jacobian, ("jac", n * n), t, x, u, p, jac)
    }
    /// `jacobian_sparse`: the values in `jac_pattern` order.
    pub fn jacobian_sparse(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        vals: &mut [f64],
    ) -> Result<(), ShapeError> {
        let nnz = self.inner.meta.jac_pattern.len();
        self.call1(
            self.inner.fns.jacobian_sparse,
            ("vals", nnz),
            t,
            x,
            u,
            p,
            vals,
        )
    }
    /// `input_jacobian`: ∂ẋ/∂u, row-major `n × m`.
    pub fn input_jacobian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        b: &mut [f64],
    ) -> Result<(), ShapeError> {
        let nm = self.n_states() * self.n_inputs();
        self.call1(self.inner.fns.input_jacobian, ("b", nm), t, x, u, p, b)
    }
    /// `outputs`: `y`.
    pub fn outputs(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        y: &mut [f64],
    ) -> Result<(), ShapeError> {
        self.call1(
            self.inner.fns.outputs,
            ("y", self.n_outputs()),
            t,
            x,
            u,
            p,
            y,
        )
    }
    /// `rhs_and_jacobian`: ẋ and the dense Jacobian of one evaluation.
    pub fn rhs_and_jacobian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dx: &mut [f64],
        jac: &mut [f64],
    ) -> Result<(), ShapeError> {
        let n = self.n_states();
        self.call2(
            self.inner.fns.rhs_and_jacobian,
            ("jac", n * n),
            t,
            x,
            u,
            p,
            dx,
            jac,
        )
    }
    /// `rhs_and_jacobian_sparse`: ẋ and the Jacobian's values in `jac_pattern` order.
    pub fn rhs_and_jacobian_sparse(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dx: &mut [f64],
        vals: &mut [f64],
    ) -> Result<(), ShapeError> {
        let nnz = self.inner.meta.jac_pattern.len();
        self.call2(
            self.inner.fns.rhs_and_jacobian_sparse,
            ("vals", nnz),
            t,
            x,
            u,
            p,
            dx,
            vals,
        )
    }
    /// `output_jacobian`: ∂y/∂x, row-major `ny × n`.
    pub fn output_jacobian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        c: &mut [f64],
    ) -> Result<(), ShapeError> {
        let k = self.n_outputs() * self.n_states();
        self.call1(self.inner.fns.output_jacobian, ("c", k), t, x, u, p, c)
    }
    /// `output_input_jacobian`: ∂y/∂u, row-major `ny × m`.
    pub fn output_input_jacobian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        d: &mut [f64],
    ) -> Result<(), ShapeError> {
        let k = self.n_outputs() * self.n_inputs();
        self.call1(
            self.inner.fns.output_input_jacobian,
            ("d", k),
            t,
            x,
            u,
            p,
            d,
        )
    }
    /// `param_jacobian`: ∂ẋ/∂p, row-major `n × np`; `None` when not compiled
    /// ([`JitOptions::param_jacobians`]).
    pub fn param_jacobian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        s: &mut [f64],
    ) -> Option<Result<(), ShapeError>> {
        let k = self.n_states() * self.n_params();
        let f = self.inner.fns.param_jacobian?;
        Some(self.call1(f, ("s", k), t, x, u, p, s))
    }
    /// `output_param_jacobian`: ∂y/∂p, row-major `ny × np`; `None` when not compiled.
    pub fn output_param_jacobian(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        e: &mut [f64],
    ) -> Option<Result<(), ShapeError>> {
        let k = self.n_outputs() * self.n_params();
        let f = self.inner.fns.output_param_jacobian?;
        Some(self.call1(f, ("e", k), t, x, u, p, e))
    }

    /// `Params::validate`: the first parameter outside its bounds (NaN is outside every
    /// bound), as the generated code reports it.
    pub fn validate_params(&self, p: &[f64]) -> Result<Option<ParamBoundError>, ShapeError> {
        len("p", p.len(), self.n_params())?;
        let meta = &self.inner.meta;
        for (k, (b, v)) in meta.bounds.iter().zip(p).enumerate() {
            let Some(b) = b else { continue };
            if !b.contains(*v) {
                return Ok(Some(ParamBoundError {
                    index: k,
                    name: self.inner.param_names[k],
                    value: *v,
                    lo: b.lo,
                    hi: b.hi,
                    lo_closed: b.lo_closed,
                    hi_closed: b.hi_closed,
                }));
            }
        }
        Ok(None)
    }

    /// The model as a registry entry: a [`ModelInfo`] whose functions call this model,
    /// so every tool that takes a generated model takes this one. The model then lives
    /// as long as the process (a `ModelInfo` is `'static`); an error when the
    /// 256 slots of a process are all taken.
    pub fn info(&self) -> Result<&'static ModelInfo, String> {
        slots::register(self)
    }
}

fn len(what: &'static str, found: usize, expected: usize) -> Result<(), ShapeError> {
    if found == expected {
        Ok(())
    } else {
        Err(ShapeError {
            what,
            expected,
            found,
        })
    }
}

fn compile_options(opts: &JitOptions) -> CompileOptions {
    CompileOptions {
        bake: opts.bake.clone(),
        no_param_jacobians: !opts.param_jacobians,
        ..Default::default()
    }
}

fn pattern(e: &[(usize, usize, Id)]) -> Vec<(usize, usize)> {
    e.iter().map(|&(r, c, _)| (r, c)).collect()
}

fn vars(v: &[symdyn_codegen::lower::Var]) -> Vec<Var> {
    v.iter()
        .map(|v| Var {
            name: v.name.clone(),
            unit: v.unit.clone(),
            doc: v.doc.clone(),
        })
        .collect()
}

fn backend(e: impl std::fmt::Display) -> JitError {
    JitError::Backend(e.to_string())
}

/// Which function, from which artifact, stored how.
struct FnSpec {
    name: &'static str,
    artifact: Artifact,
    outs: usize,
    stores: Vec<Store>,
}

fn build(m: &symdyn_codegen::Model) -> Result<JitModel, JitError> {
    let (n, nu, np, ny) = (
        m.states.len(),
        m.inputs.len(),
        m.params.len(),
        m.outputs.len(),
    );
    let scatter = |ptr: usize, e: &[(usize, usize, Id)], roots: &[Id], cols: usize, rows: usize| {
        Store::Scatter {
            ptr,
            roots: roots.to_vec(),
            slots: e.iter().map(|&(r, c, _)| r * cols + c).collect(),
            len: rows * cols,
        }
    };
    let roots = |a: Artifact| m.artifact(a).1;
    let rj = roots(Artifact::RhsAndJacobian);
    let (rj_dx, rj_jac) = rj.split_at(n);
    let mut specs = vec![
        FnSpec {
            name: "rhs",
            artifact: Artifact::Rhs,
            outs: 1,
            stores: vec![Store::Dense {
                ptr: 0,
                roots: roots(Artifact::Rhs),
            }],
        },
        FnSpec {
            name: "jacobian",
            artifact: Artifact::RhsAndJacobian,
            outs: 1,
            stores: vec![scatter(0, &m.jac, rj_jac, n, n)],
        },
        FnSpec {
            name: "jacobian_sparse",
            artifact: Artifact::RhsAndJacobian,
            outs: 1,
            stores: vec![Store::Dense {
                ptr: 0,
                roots: rj_jac.to_vec(),
            }],
        },
        FnSpec {
            name: "input_jacobian",
            artifact: Artifact::InputJacobian,
            outs: 1,
            stores: vec![scatter(
                0,
                &m.input_jac,
                &roots(Artifact::InputJacobian),
                nu,
                n,
            )],
        },
        FnSpec {
            name: "outputs",
            artifact: Artifact::Outputs,
            outs: 1,
            stores: vec![Store::Dense {
                ptr: 0,
                roots: roots(Artifact::Outputs),
            }],
        },
        FnSpec {
            name: "rhs_and_jacobian",
            artifact: Artifact::RhsAndJacobian,
            outs: 2,
            stores: vec![
                Store::Dense {
                    ptr: 0,
                    roots: rj_dx.to_vec(),
                },
                scatter(1, &m.jac, rj_jac, n, n),
            ],
        },
        FnSpec {
            name: "rhs_and_jacobian_sparse",
            artifact: Artifact::RhsAndJacobian,
            outs: 2,
            stores: vec![
                Store::Dense {
                    ptr: 0,
                    roots: rj_dx.to_vec(),
                },
                Store::Dense {
                    ptr: 1,
                    roots: rj_jac.to_vec(),
                },
            ],
        },
        FnSpec {
            name: "output_jacobian",
            artifact: Artifact::OutputJacobian,
            outs: 1,
            stores: vec![scatter(
                0,
                &m.output_jac,
                &roots(Artifact::OutputJacobian),
                n,
                ny,
            )],
        },
        FnSpec {
            name: "output_input_jacobian",
            artifact: Artifact::OutputInputJacobian,
            outs: 1,
            stores: vec![scatter(
                0,
                &m.output_input_jac,
                &roots(Artifact::OutputInputJacobian),
                nu,
                ny,
            )],
        },
    ];
    if m.param_jacobians {
        specs.push(FnSpec {
            name: "param_jacobian",
            artifact: Artifact::ParamJacobian,
            outs: 1,
            stores: vec![scatter(
                0,
                &m.param_jac,
                &roots(Artifact::ParamJacobian),
                np,
                n,
            )],
        });
        specs.push(FnSpec {
            name: "output_param_jacobian",
            artifact: Artifact::OutputParamJacobian,
            outs: 1,
            stores: vec![scatter(
                0,
                &m.output_param_jac,
                &roots(Artifact::OutputParamJacobian),
                np,
                ny,
            )],
        });
    }

    let mut flags = settings::builder();
    for (k, v) in [
        ("opt_level", "speed"),
        ("use_colocated_libcalls", "false"),
        ("is_pic", "false"),
        // The translation is checked by the tests; verifying every function again at
        // run time would double the compile time of a large model.
        ("enable_verifier", "false"),
    ] {
        flags.set(k, v).map_err(backend)?;
    }
    let isa = cranelift_native::builder()
        .map_err(backend)?
        .finish(settings::Flags::new(flags))
        .map_err(backend)?;
    let mut jb = JITBuilder::with_isa(isa, default_libcall_names());
    for (name, addr) in helpers::symbols() {
        jb.symbol(name, addr);
    }
    let mut module = JITModule::new(jb);
    let imports = Imports::declare(&mut module).map_err(JitError::Backend)?;

    // Each function reads the tables of its own artifact's graph; they are the same
    // tables (a graph rebuilt from another keeps its tables' indices), kept per artifact.
    let mut tables: Vec<Vec<TableData>> = Vec::new();
    let mut ids: Vec<FuncId> = Vec::new();
    let mut ctx = Context::new();
    let mut fctx = FunctionBuilderContext::new();
    for s in &specs {
        let (g, _) = m.artifact(s.artifact);
        let data: Vec<TableData> = g
            .tables()
            .iter()
            .map(|t| TableData {
                x: t.x.clone().into_boxed_slice(),
                y: t.y.clone().into_boxed_slice(),
                s: t.slopes().into_boxed_slice(),
            })
            .collect();
        let sig = lower::signature(&module, s.outs);
        let id = module
            .declare_function(s.name, Linkage::Local, &sig)
            .map_err(backend)?;
        ctx.func.signature = sig;
        let b = FunctionBuilder::new(&mut ctx.func, &mut fctx);
        Lower::function(g, b, &mut module, &imports, &data, &s.stores)
            .map_err(JitError::Backend)?;
        module.define_function(id, &mut ctx).map_err(backend)?;
        module.clear_context(&mut ctx);
        tables.push(data);
        ids.push(id);
    }
    module.finalize_definitions().map_err(backend)?;
    let addr = |k: usize| module.get_finalized_function(ids[k]);
    // SAFETY: each function was compiled with the signature of its type (`signature`
    // with one or two output pointers), in the platform's C calling convention.
    let (f1, f2) = unsafe {
        (
            |k: usize| std::mem::transmute::<*const u8, F1>(addr(k)),
            |k: usize| std::mem::transmute::<*const u8, F2>(addr(k)),
        )
    };
    let fns = Fns {
        rhs: f1(0),
        jacobian: f1(1),
        jacobian_sparse: f1(2),
        input_jacobian: f1(3),
        outputs: f1(4),
        rhs_and_jacobian: f2(5),
        rhs_and_jacobian_sparse: f2(6),
        output_jacobian: f1(7),
        output_input_jacobian: f1(8),
        param_jacobian: m.param_jacobians.then(|| f1(9)),
        output_param_jacobian: m.param_jacobians.then(|| f1(10)),
    };
    let meta = Meta {
        name: m.name.clone(),
        spec: m.spec_name.clone(),
        doc: m.doc.clone(),
        states: vars(&m.states),
        inputs: vars(&m.inputs),
        params: vars(&m.params),
        outputs: vars(&m.outputs),
        x0: m.states.iter().map(|v| v.value).collect(),
        param_defaults: m.params.iter().map(|v| v.value).collect(),
        bounds: m.params.iter().map(|v| v.bound).collect(),
        positions: m.positions.clone(),
        jac_pattern: pattern(&m.jac),
        input_jac_pattern: pattern(&m.input_jac),
        output_jac_pattern: pattern(&m.output_jac),
        output_input_jac_pattern: pattern(&m.output_input_jac),
        param_jac_pattern: pattern(&m.param_jac),
        output_param_jac_pattern: pattern(&m.output_param_jac),
    };
    Ok(JitModel {
        inner: Arc::new(Inner {
            param_names: slots::leak_strs(meta.params.iter().map(|v| v.name.clone())),
            meta,
            fns,
            _tables: tables.into_iter().flatten().collect(),
            module: Some(module),
        }),
    })
}
