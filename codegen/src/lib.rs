//! symdyn-codegen: spec -> IR -> simplify -> differentiate -> code.
//!
//! Start at [`compile_file`]; the pipeline reads in this order:
//! [`load`] (files, `use`, variants, cycles) -> [`ast`] (syn) -> `scope` (symbol tables,
//! visibility, one resolution enum) -> `check` (declarations: one `der` per state, cycles,
//! arity, fn bodies once) -> `consts` (codegen-time constants) -> [`lower`] (expressions
//! into the hash-consed DAG of [`ir`], units checked by the rules of [`units`]) -> [`diff`]
//! (Jacobians with their sparsity) -> [`simplify`] (egg) -> [`emit`] (one module per
//! target). Every operation is one row of [`builtins`], which all of those read.
//!
//! Invariants:
//! - Every error is collected, none stops the pipeline early; each names `file:line:col`
//!   ([`diag::Diagnostics`]); no input makes this crate panic.
//! - Same spec, same bytes: iteration is in id order or sorted order, egg is
//!   deterministic, and its time limit falls back to the folded form.
//! - Folding and simplification never change a finite value beyond rounding and never
//!   turn a NaN or infinity into a number (the contract in `codegen/README.md`).
//! - Generated code depends on `core` only (and `libm` for `no_std`).
//!
//! In a build script, [`Builder`] is the whole API (see its module for an example). As a
//! library: compile a spec, read its structure, emit code.
//!
//! ```
//! use std::path::Path;
//! use symdyn_codegen::{compile_source, emit, CompileError, CompileOptions, EmitOptions};
//!
//! let spec = "model spring { param k = 4.0; state x = 1.0; state v = 0.0;
//!                            der x = v; der v = -k * x; }";
//! let compiled = compile_source(Path::new("spring.model"), spec, &CompileOptions::default())
//!     .expect("a valid spec");
//! let model = compiled.model.expect("the file defines a model");
//! // The Jacobian's structural non-zeros: ∂ẋ/∂v and ∂v̇/∂x.
//! let pattern: Vec<(usize, usize)> = model.jac.iter().map(|&(r, c, _)| (r, c)).collect();
//! assert_eq!(pattern, [(0, 1), (1, 0)]);
//! let code = emit::standalone(&model, &EmitOptions::default());
//! assert!(code.contains("pub fn jacobian("));
//!
//! // A mistake is a located diagnostic, never a panic.
//! let bad = "model spring { state x = 1.0; der x = -kk * x; }";
//! match compile_source(Path::new("spring.model"), bad, &CompileOptions::default()) {
//!     Err(CompileError::Spec(d)) => assert!(d.render().contains("spring.model:1:")),
//!     _ => panic!("`kk` is undefined"),
//! }
//! ```

pub mod ast;
pub mod build;
pub mod builder;
pub mod builtins;
mod calls;
mod check;
mod consts;
pub mod diag;
pub mod diff;
pub mod emit;
pub mod ir;
pub mod load;
pub mod lower;
pub mod maths;
mod records;
mod scope;
pub mod simplify;
pub mod stats;
mod tables;
pub mod units;

use std::fmt;
use std::path::Path;
use std::sync::Arc;

use diag::{Diagnostic, Diagnostics, SourceMap};
use ir::{Env, Graph, Id, Node};
use load::ParsedFile;
use lower::{Lowerer, Var};
use stats::Counts;

pub use builder::{BuildError, Builder};
pub use emit::{EmitOptions, Float, Lang, Math};

/// A compiled model: variables, the DAG, and the roots of every artifact.
#[derive(Clone, Debug)]
pub struct Model {
    /// Model name (the module name of the generated code).
    pub name: String,
    /// Doc comment of the model.
    pub doc: String,
    /// The spec file as shown to users.
    pub spec_name: String,
    /// States, in declaration order.
    pub states: Vec<Var>,
    /// The states marked `#[position]` (the position level of the semi-implicit Euler
    /// method), in order.
    pub positions: Vec<usize>,
    /// The stage of each of `positions` (1 for `#[position]`, K for `#[position(K)]`).
    pub position_levels: Vec<u8>,
    /// Inputs.
    pub inputs: Vec<Var>,
    /// Parameters.
    pub params: Vec<Var>,
    /// Outputs.
    pub outputs: Vec<Var>,
    /// The DAG holding every artifact, so all of them share sub-expressions.
    pub graph: Graph,
    /// `der` of each state.
    pub rhs: Vec<Id>,
    /// Each output.
    pub output_ids: Vec<Id>,
    /// Structural non-zeros of ∂rhs/∂x: `(row, column, node)`, row-major.
    pub jac: Vec<(usize, usize, Id)>,
    /// Structural non-zeros of ∂rhs/∂u: `(row, column, node)`, row-major.
    pub input_jac: Vec<(usize, usize, Id)>,
    /// Structural non-zeros of ∂y/∂x: `(output, state, node)`, row-major.
    pub output_jac: Vec<(usize, usize, Id)>,
    /// Structural non-zeros of ∂y/∂u: `(output, input, node)`, row-major.
    pub output_input_jac: Vec<(usize, usize, Id)>,
    /// Whether the parameter Jacobians are part of the model (see
    /// [`CompileOptions::no_param_jacobians`]); when not, `param_jac` and
    /// `output_param_jac` are empty and nothing of them is emitted.
    pub param_jacobians: bool,
    /// Structural non-zeros of ∂rhs/∂p: `(row, parameter, node)`, row-major.
    pub param_jac: Vec<(usize, usize, Id)>,
    /// Structural non-zeros of ∂y/∂p: `(output, parameter, node)`, row-major.
    pub output_param_jac: Vec<(usize, usize, Id)>,
    /// The artifacts after equality saturation, each in a graph of its own; empty when
    /// simplification is off.
    pub simplified: Vec<Simplified>,
}

/// The distinct expression sets that code is generated from (the sparse functions share
/// their dense twin's expressions).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Artifact {
    /// `der` of every state.
    Rhs,
    /// The structural non-zeros of ∂rhs/∂u.
    InputJacobian,
    /// Every output.
    Outputs,
    /// The rhs, then the Jacobian's non-zeros, simplified together so they share work.
    /// All four state-Jacobian functions are emitted from it (the Jacobian-only ones from
    /// its Jacobian roots), so they agree to the last bit.
    RhsAndJacobian,
    /// The structural non-zeros of ∂y/∂x.
    OutputJacobian,
    /// The structural non-zeros of ∂y/∂u.
    OutputInputJacobian,
    /// The structural non-zeros of ∂rhs/∂p.
    ParamJacobian,
    /// The structural non-zeros of ∂y/∂p.
    OutputParamJacobian,
}

impl Artifact {
    /// Every artifact, in emission order.
    pub const ALL: [Artifact; 8] = [
        Artifact::Rhs,
        Artifact::InputJacobian,
        Artifact::Outputs,
        Artifact::RhsAndJacobian,
        Artifact::OutputJacobian,
        Artifact::OutputInputJacobian,
        Artifact::ParamJacobian,
        Artifact::OutputParamJacobian,
    ];

    /// Its name (`rhs_and_jacobian`), as `--stats` prints it.
    pub const fn name(self) -> &'static str {
        match self {
            Artifact::Rhs => "rhs",
            Artifact::InputJacobian => "input_jacobian",
            Artifact::Outputs => "outputs",
            Artifact::RhsAndJacobian => "rhs_and_jacobian",
            Artifact::OutputJacobian => "output_jacobian",
            Artifact::OutputInputJacobian => "output_input_jacobian",
            Artifact::ParamJacobian => "param_jacobian",
            Artifact::OutputParamJacobian => "output_param_jacobian",
        }
    }
}

/// The generated functions that `--stats` reports on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Function {
    /// `rhs`
    Rhs,
    /// `jacobian` (dense)
    Jacobian,
    /// `jacobian_sparse`
    JacobianSparse,
    /// `input_jacobian`
    InputJacobian,
    /// `outputs`
    Outputs,
    /// `rhs_and_jacobian`
    RhsAndJacobian,
    /// `rhs_and_jacobian_sparse`
    RhsAndJacobianSparse,
    /// `output_jacobian`
    OutputJacobian,
    /// `output_input_jacobian`
    OutputInputJacobian,
    /// `param_jacobian`
    ParamJacobian,
    /// `output_param_jacobian`
    OutputParamJacobian,
    /// `rhs_and_outputs`: the rhs and the outputs of one evaluation (Rust only; emitted
    /// only when asked for by name, so it is not in [`Function::ALL`]).
    RhsAndOutputs,
}

impl Function {
    /// Every reported function.
    pub const ALL: [Function; 11] = [
        Function::Rhs,
        Function::Jacobian,
        Function::JacobianSparse,
        Function::InputJacobian,
        Function::Outputs,
        Function::RhsAndJacobian,
        Function::RhsAndJacobianSparse,
        Function::OutputJacobian,
        Function::OutputInputJacobian,
        Function::ParamJacobian,
        Function::OutputParamJacobian,
    ];

    /// Its name in the generated code.
    pub const fn name(self) -> &'static str {
        match self {
            Function::Rhs => "rhs",
            Function::Jacobian => "jacobian",
            Function::JacobianSparse => "jacobian_sparse",
            Function::InputJacobian => "input_jacobian",
            Function::Outputs => "outputs",
            Function::RhsAndJacobian => "rhs_and_jacobian",
            Function::RhsAndJacobianSparse => "rhs_and_jacobian_sparse",
            Function::OutputJacobian => "output_jacobian",
            Function::OutputInputJacobian => "output_input_jacobian",
            Function::ParamJacobian => "param_jacobian",
            Function::OutputParamJacobian => "output_param_jacobian",
            Function::RhsAndOutputs => "rhs_and_outputs",
        }
    }

    /// The artifact whose expressions it evaluates.
    pub const fn artifact(self) -> Artifact {
        match self {
            Function::Rhs => Artifact::Rhs,
            Function::InputJacobian => Artifact::InputJacobian,
            Function::Outputs => Artifact::Outputs,
            Function::Jacobian
            | Function::JacobianSparse
            | Function::RhsAndJacobian
            | Function::RhsAndJacobianSparse => Artifact::RhsAndJacobian,
            Function::OutputJacobian => Artifact::OutputJacobian,
            Function::OutputInputJacobian => Artifact::OutputInputJacobian,
            Function::ParamJacobian => Artifact::ParamJacobian,
            Function::OutputParamJacobian => Artifact::OutputParamJacobian,
            // Emitted from the unsimplified graph (see `emit::rust`), so it has no
            // artifact of its own; its rhs part is the rhs's.
            Function::RhsAndOutputs => Artifact::Rhs,
        }
    }
}

impl Function {
    /// The function whose values this one scatters (in C the dense Jacobians call their
    /// sparse twins), which must be emitted with it.
    pub const fn needs(self) -> Option<Function> {
        match self {
            Function::Jacobian => Some(Function::JacobianSparse),
            Function::RhsAndJacobian => Some(Function::RhsAndJacobianSparse),
            _ => None,
        }
    }
}

impl std::str::FromStr for Function {
    type Err = String;

    /// By its name in the generated code; the error lists the valid names.
    fn from_str(s: &str) -> Result<Self, String> {
        Function::ALL
            .into_iter()
            .chain([Function::RhsAndOutputs])
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Function::ALL
                    .iter()
                    .chain(&[Function::RhsAndOutputs])
                    .map(|f| f.name())
                    .collect();
                format!("unknown function `{s}`; valid: {}", names.join(", "))
            })
    }
}

/// One artifact after simplification: its own graph and roots, in the order of the
/// unsimplified roots.
#[derive(Clone, Debug)]
pub struct Simplified {
    /// Which artifact.
    pub artifact: Artifact,
    /// The graph.
    pub graph: Graph,
    /// The roots.
    pub roots: Vec<Id>,
    /// What saturation did.
    pub report: simplify::Report,
}

impl Model {
    fn new(l: lower::Lowered, spec_name: String, param_jacobians: bool) -> Model {
        let mut g = l.graph;
        let jac = diff::jacobian(&mut g, &l.rhs, l.states.len(), Node::State);
        let input_jac = diff::jacobian(&mut g, &l.rhs, l.inputs.len(), Node::Input);
        let output_jac = diff::jacobian(&mut g, &l.output_ids, l.states.len(), Node::State);
        let output_input_jac = diff::jacobian(&mut g, &l.output_ids, l.inputs.len(), Node::Input);
        let (param_jac, output_param_jac) = if param_jacobians {
            (
                diff::jacobian(&mut g, &l.rhs, l.params.len(), Node::Param),
                diff::jacobian(&mut g, &l.output_ids, l.params.len(), Node::Param),
            )
        } else {
            (Vec::new(), Vec::new())
        };
        Model {
            name: l.name,
            doc: l.doc,
            spec_name,
            positions: l.positions,
            position_levels: l.position_levels,
            states: l.states,
            inputs: l.inputs,
            params: l.params,
            outputs: l.outputs,
            graph: g,
            rhs: l.rhs,
            output_ids: l.output_ids,
            jac,
            input_jac,
            output_jac,
            output_input_jac,
            param_jacobians,
            param_jac,
            output_param_jac,
            simplified: Vec::new(),
        }
    }

    /// The unsimplified roots of an artifact.
    pub fn base_roots(&self, artifact: Artifact) -> Vec<Id> {
        let jac = || self.jac.iter().map(|e| e.2);
        match artifact {
            Artifact::Rhs => self.rhs.clone(),
            Artifact::InputJacobian => self.input_jac.iter().map(|e| e.2).collect(),
            Artifact::Outputs => self.output_ids.clone(),
            Artifact::RhsAndJacobian => self.rhs.iter().copied().chain(jac()).collect(),
            Artifact::OutputJacobian => self.output_jac.iter().map(|e| e.2).collect(),
            Artifact::OutputInputJacobian => self.output_input_jac.iter().map(|e| e.2).collect(),
            Artifact::ParamJacobian => self.param_jac.iter().map(|e| e.2).collect(),
            Artifact::OutputParamJacobian => self.output_param_jac.iter().map(|e| e.2).collect(),
        }
    }

    /// The graph and roots that the code of `artifact` is emitted from: the simplified
    /// ones when present.
    pub fn artifact(&self, artifact: Artifact) -> (&Graph, Vec<Id>) {
        match self.simplified.iter().find(|a| a.artifact == artifact) {
            Some(a) => (&a.graph, a.roots.clone()),
            None => (&self.graph, self.base_roots(artifact)),
        }
    }

    /// Runs equality saturation on every artifact.
    pub fn simplify(&mut self, limits: &simplify::Limits) {
        self.simplified = Artifact::ALL
            .iter()
            .map(|&artifact| {
                let roots = self.base_roots(artifact);
                let (graph, roots, report) = simplify::simplify(&self.graph, &roots, limits);
                Simplified {
                    artifact,
                    graph,
                    roots,
                    report,
                }
            })
            .collect();
    }

    /// The roots of its artifact that `f` computes: the Jacobian-only functions use the
    /// Jacobian part of the fused artifact.
    fn function_roots<'r>(&self, f: Function, roots: &'r [Id]) -> &'r [Id] {
        match f {
            Function::Jacobian | Function::JacobianSparse => &roots[self.rhs.len()..],
            _ => roots,
        }
    }

    /// Operation counts of every generated function, as emitted (simplified when on).
    pub fn counts(&self) -> Vec<(Function, Counts)> {
        Function::ALL
            .iter()
            .map(|&f| {
                let (g, roots) = self.artifact(f.artifact());
                (f, Counts::of(g, self.function_roots(f, &roots)))
            })
            .collect()
    }

    /// Lane groups (`EmitOptions::lanes`) of every generated function, and the maths
    /// calls they hold, as the default emission forms them for an unchunked body (a
    /// sincos group holds its sins and its cosines).
    pub fn lane_groups(&self) -> Vec<(Function, usize, usize)> {
        self.lane_tallies()
            .into_iter()
            .map(|(f, t)| (f, t.groups, t.calls))
            .collect()
    }

    /// Lane groups and packs (`EmitOptions::packs`) of every generated function, as the
    /// default emission forms them for an unchunked body.
    pub fn lane_tallies(&self) -> Vec<(Function, emit::LaneTally)> {
        let d = emit::EmitOptions::default();
        Function::ALL
            .iter()
            .map(|&f| {
                let (g, roots) = self.artifact(f.artifact());
                let roots = self.function_roots(f, &roots);
                (
                    f,
                    emit::lanes::count(g, roots, d.inline, d.packs && d.lanes && d.wide),
                )
            })
            .collect()
    }

    /// Operation counts of every generated function before simplification.
    pub fn folded_counts(&self) -> Vec<(Function, Counts)> {
        Function::ALL
            .iter()
            .map(|&f| {
                let roots = self.base_roots(f.artifact());
                (f, Counts::of(&self.graph, self.function_roots(f, &roots)))
            })
            .collect()
    }

    /// Interprets the emitted form of `artifact` (simplified when on) with the maths of
    /// the default emission (symdyn's kernels): the oracle that the generated code of
    /// that artifact must equal.
    pub fn eval_artifact(
        &self,
        artifact: Artifact,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
    ) -> Vec<f64> {
        self.eval_artifact_as(artifact, &emit::EmitOptions::default(), t, x, u, p)
    }

    /// [`Model::eval_artifact`] with the maths of the emission `opts` (the kernels when
    /// it inlines them in f64, else the platform's).
    pub fn eval_artifact_as(
        &self,
        artifact: Artifact,
        opts: &emit::EmitOptions,
        t: f64,
        x: &[f64],
        u: &[f64],
        p: &[f64],
    ) -> Vec<f64> {
        let (g, roots) = self.artifact(artifact);
        let inline = opts.inline && opts.float == emit::Float::F64;
        g.eval_in(&roots, &Env { t, x, u, p }, inline)
    }

    /// Interprets `roots` (oracle for tests): `p` in declaration order.
    pub fn eval(&self, roots: &[Id], t: f64, x: &[f64], u: &[f64], p: &[f64]) -> Vec<f64> {
        self.graph.eval(roots, &Env { t, x, u, p })
    }
}

/// The result of compiling one spec file.
#[derive(Debug)]
pub struct Compiled {
    /// The model of the file; `None` for a library (fn/const-only) file.
    pub model: Option<Model>,
    /// The same model lowered without folding or hash-consing (for "as parsed" counts),
    /// when asked for.
    pub parsed: Option<Model>,
}

/// Why a compilation failed.
#[derive(Debug)]
pub enum CompileError {
    /// The root file could not be read.
    Io(String),
    /// The spec has errors.
    Spec(Diagnostics),
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CompileError::Io(m) => write!(f, "error: {m}"),
            CompileError::Spec(d) => write!(f, "{d}"),
        }
    }
}

impl std::error::Error for CompileError {}

/// Options of a compilation.
#[derive(Clone, Debug, Default)]
pub struct CompileOptions {
    /// Also lower without folding/CSE, for the "parsed" column of `--stats`.
    pub parsed_counts: bool,
    /// Skip equality saturation (folding and CSE only).
    pub no_egg: bool,
    /// Limits of equality saturation.
    pub limits: simplify::Limits,
    /// Parameters baked in: each named parameter (a record's field by its plain name,
    /// `tyre_f_PCX1`) becomes a constant of this value, folded into the code and gone
    /// from `Params`. A name that is not a parameter of the model is an error.
    pub bake: Vec<(String, f64)>,
    /// Leave out `param_jacobian` and `output_param_jacobian` (and their patterns): a
    /// model with hundreds of parameters (a tyre record per axle) doubles in code size
    /// with them, for users who do not fit it.
    pub no_param_jacobians: bool,
}

/// The stack the compilation runs on. Parsing, lowering and the syn tree's drop recurse
/// once per level of an expression, and a flat sum of n terms is n levels deep: 100,000
/// terms take a few hundred MB. Only what is touched is committed, so a small spec costs
/// what it always did.
const COMPILE_STACK: usize = 4 << 30;

/// Runs `f` on a thread with [`COMPILE_STACK`] of stack (on the caller's, if no thread
/// can be made).
pub(crate) fn on_big_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    let cell = std::sync::Mutex::new(Some(f));
    let take = || cell.lock().ok().and_then(|mut g| g.take());
    std::thread::scope(|s| {
        let spawned = std::thread::Builder::new()
            .name("symdyn-compile".into())
            .stack_size(COMPILE_STACK)
            .spawn_scoped(s, || take().map(|f| f()));
        let done = match spawned {
            Ok(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
            Err(_) => None,
        };
        done.unwrap_or_else(|| (take().expect("run once"))())
    })
}

/// Compiles the spec at `path` (and the files it `use`s).
pub fn compile_file(path: &Path, opts: &CompileOptions) -> Result<Compiled, CompileError> {
    on_big_stack(|| {
        let mut map = SourceMap::default();
        let mut errors = Vec::new();
        let files = load::load(path, &mut map, &mut errors).map_err(CompileError::Io)?;
        finish(map, files, errors, opts)
    })
}

/// Compiles spec text as if it were the file `path` (`use` resolves next to `path`).
pub fn compile_source(
    path: &Path,
    text: &str,
    opts: &CompileOptions,
) -> Result<Compiled, CompileError> {
    on_big_stack(|| {
        let mut map = SourceMap::default();
        let mut errors = Vec::new();
        let files = load::load_source(path, text.to_string(), &mut map, &mut errors);
        finish(map, files, errors, opts)
    })
}

fn finish(
    map: SourceMap,
    mut files: Vec<ParsedFile>,
    mut errors: Vec<Diagnostic>,
    opts: &CompileOptions,
) -> Result<Compiled, CompileError> {
    records::expand(&map, &mut files, &mut errors);
    records::bake(&map, &mut files, &opts.bake, &mut errors);
    let (model, parsed, errors) = {
        let mut lw = Lowerer::new(&map, &files, errors);
        lw.check_consts();
        lw.check_tables();
        lw.check_fns(&files);
        let spec_name = map.file(0).display.clone();
        let mut model = None;
        let mut parsed = None;
        let target = load::target(&map, &files, &mut lw.errors);
        if let Some(t) = &target {
            lw.extra_visible = t.extra_visible;
        }
        if let Some(load::Target {
            item,
            body: (tfile, tm),
            ..
        }) = target
        {
            let mut g = Graph::new(true);
            if let Some(mut l) = lw.model(tfile, tm, &mut g) {
                l.name = item.name.to_string();
                // A variant's own doc comes first; a model that is its own body has
                // one doc, not two.
                if !std::ptr::eq(item, tm) && !item.doc.is_empty() {
                    l.doc = if l.doc.is_empty() {
                        item.doc.clone()
                    } else {
                        format!("{}\n\n{}", item.doc, l.doc)
                    };
                }
                let mut m = Model::new(l, spec_name.clone(), !opts.no_param_jacobians);
                if !opts.no_egg {
                    m.simplify(&opts.limits);
                }
                model = Some(m);
                if opts.parsed_counts {
                    let mut raw = Graph::new(false);
                    if let Some(mut l) = lw.model(tfile, tm, &mut raw) {
                        l.name = item.name.to_string();
                        parsed = Some(Model::new(l, spec_name, !opts.no_param_jacobians));
                    }
                }
            }
        }
        (model, parsed, lw.errors)
    };
    if !errors.is_empty() {
        return Err(CompileError::Spec(Diagnostics::new(errors, Arc::new(map))));
    }
    Ok(Compiled { model, parsed })
}
