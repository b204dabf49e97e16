//! Emission: a compiled [`Model`] as source code of a target language.
//!
//! Each target is a module of its own behind the same entry points: the items of the
//! generated API at the top level of one standalone file ([`standalone`]) or wrapped in
//! `pub mod NAME` for the `symdyn-models` crate ([`module`]). [`rust`] is the Rust
//! target; every target reads the operations' spellings from their rows in
//! [`crate::builtins`], so a new builtin needs no change here.
//!
//! What every target guarantees: straight-line code (one temporary per DAG node in id
//! order, then the stores), a select emitted as a branch whose blocks compute only what
//! that branch needs (the untaken branch is never evaluated, in values and
//! derivatives), literal indices into fixed-size arrays, no allocation, no panic, and the
//! same bytes for the same spec.

pub mod c;
pub mod casadi;
pub(crate) mod lanes;
pub use lanes::Tally as LaneTally;
pub mod rust;

use std::collections::HashSet;

use crate::ir::{Graph, Id, Node};

use crate::{Function, Model};

/// Where transcendental functions come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Math {
    /// `f64` inherent methods (needs `std`).
    #[default]
    Std,
    /// The `libm` crate (`no_std`).
    Libm,
}

/// The float type of the generated code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Float {
    /// `f64` everywhere.
    #[default]
    F64,
    /// `f32` everywhere (`t`, arrays, `Params`, literals, maths): for single-precision
    /// FPUs. Constants are the `f64` values rounded once.
    F32,
}

impl Float {
    /// `f64` or `f32`.
    pub const fn name(self) -> &'static str {
        match self {
            Float::F64 => "f64",
            Float::F32 => "f32",
        }
    }
}

/// Emission options.
#[derive(Clone, Debug)]
pub struct EmitOptions {
    /// Math library.
    pub math: Math,
    /// Float type.
    pub float: Float,
    /// Emit only these functions (and the ones they call); `None`: all. The constants,
    /// name tables, index modules and `Params` are always there.
    pub only: Option<Vec<Function>>,
    /// Statements per chunk of a long function body (see `rust::body`): `None` splits
    /// bodies of more than 4,000 statements into chunks of 1,500 (what keeps rustc
    /// linear in the model); `Some(n)` splits every body longer than `n` into chunks of
    /// `n` (in C also the size above which zero fills and scatters become loops).
    pub chunk: Option<usize>,
    /// Inline maths (on by default): compute the functions symdyn has its own kernel for
    /// (atan, atan2, sin, cos, exp, tanh, ln; f64) in plain arithmetic inside the
    /// generated file, the others as `math` says. The kernels and their accuracy are in
    /// `emit/kernels.rs`; [`crate::Model::eval_artifact`] interprets with them. Rust
    /// only: the C header calls `<math.h>`.
    pub inline: bool,
    /// Lane groups: the independent calls of one maths function at one call depth (the
    /// four tyres' copies) as one call over `[f64; N]`, to the lane kernels of
    /// `emit/kernels.rs` with `inline` (which LLVM vectorizes), else as the calls side by
    /// side. Same bits as without; Rust only, bodies that are not chunked.
    pub lanes: bool,
    /// Packs (on by default, with `lanes`, `wide` and inline f64 maths): the arithmetic
    /// of isomorphic subgraphs (the corners' copies of a tyre formula: the nodes of one
    /// spec `let`, their operands position by position) as four-lane operations, beside
    /// the lane groups; comparisons as masks, a select whose arms are computed anyway as
    /// a blend. Each lane has the scalar operation's bits. Rust only.
    pub packs: bool,
    /// A wide copy (on by default): on x86-64 built without AVX2 (the default target),
    /// each function whose body is not chunked is compiled twice, as is and with AVX and
    /// AVX2 enabled (three-operand forms, 256-bit lanes; no FMA, so the same bits), and
    /// the first call picks one by CPUID for the process. Rust only; elsewhere, and with
    /// AVX2 on at build time, the functions are as without.
    pub wide: bool,
    /// Ensemble functions (off by default): also a module `lanes` with `rhs`, `outputs`,
    /// `rhs_and_jacobian` and `rhs_and_jacobian_sparse` over `LANES` independent points
    /// at once (4 in `f64`, 8 in `f32`; structure of arrays, every operation elementwise,
    /// a select a blend of both arms), each lane with the scalar function's bits. Rust
    /// only; a chunked body calls the scalar function lane by lane.
    pub ensemble: bool,
}

impl Default for EmitOptions {
    /// std in f64 with symdyn's own kernels inline, every function, default chunks, lane
    /// groups and the wide copy on.
    fn default() -> Self {
        EmitOptions {
            math: Math::Std,
            float: Float::F64,
            only: None,
            chunk: None,
            inline: true,
            lanes: true,
            packs: true,
            wide: true,
            ensemble: false,
        }
    }
}

impl EmitOptions {
    /// Whether `f` is emitted.
    pub fn emits(&self, f: Function) -> bool {
        match &self.only {
            // The opt-in function only by name: every model would grow by a second rhs.
            None => f != Function::RhsAndOutputs,
            Some(list) => list.iter().any(|&g| g == f || g.needs() == Some(f)),
        }
    }
}

/// The target languages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Lang {
    /// Rust (`core` only; `libm` with [`Math::Libm`]).
    #[default]
    Rust,
    /// One C99 header of `static inline` functions (only `<math.h>`).
    C,
    /// A Python module building the equations as CasADi `SX` (for peer benchmarks).
    Casadi,
}

/// The standalone file of `m` in `lang`: the generated API at the top level.
pub fn standalone_in(lang: Lang, m: &Model, opts: &EmitOptions) -> String {
    // Branch blocks nest as deep as the spec's chains of `if`s: on the compile stack.
    crate::on_big_stack(|| match lang {
        Lang::Rust => rust::standalone(m, opts),
        Lang::C => c::header(m, opts),
        Lang::Casadi => casadi::module(m),
    })
}

/// The nodes computed unconditionally for `roots`, given those already `avail`:
/// reachable without entering a select's branch, in id (topological) order. Every target
/// schedules its blocks with it, so the untaken branch of an `if` is never evaluated.
pub fn unconditional(g: &Graph, roots: &[Id], avail: &HashSet<Id>) -> Vec<Id> {
    let mut seen = HashSet::new();
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(id) = stack.pop() {
        let n = g.node(id);
        if n.is_leaf() || avail.contains(&id) || !seen.insert(id) {
            continue;
        }
        match n {
            Node::Select(c, _, _) => stack.push(c),
            _ => stack.extend(n.children()),
        }
    }
    let mut v: Vec<Id> = seen.into_iter().collect();
    v.sort();
    v
}

/// Names of temporaries within one function: a node that holds a spec `let` is named
/// after it (`f_s`, then `f_s_2`, ...), every other one `wN`. A name a target cannot use
/// (a parameter, a generated item, a keyword, a maths function) falls back to `wN`.
pub(crate) struct Namer {
    used: HashSet<String>,
    next: usize,
    reserved: fn(&str) -> bool,
}

impl Namer {
    pub(crate) fn new(reserved: fn(&str) -> bool) -> Self {
        Namer {
            used: HashSet::new(),
            next: 0,
            reserved,
        }
    }

    /// A fresh name for a value no node holds (a pack's lanes): `base`, then `base_2`, ...
    pub(crate) fn fresh_named(&mut self, base: &str) -> String {
        let mut name = base.to_string();
        let mut k = 2;
        while self.used.contains(&name) {
            name = format!("{base}_{k}");
            k += 1;
        }
        self.used.insert(name.clone());
        name
    }

    /// A fresh name for the temporary of `id`.
    pub(crate) fn fresh(&mut self, g: &Graph, id: Id) -> String {
        if let Some(label) = g.label_of(id) {
            // `wN` belongs to the unnamed temporaries.
            let generic = label.len() > 1
                && label.starts_with('w')
                && label[1..].bytes().all(|b| b.is_ascii_digit());
            if !generic && !(self.reserved)(label) {
                return self.fresh_named(label);
            }
        }
        loop {
            let name = format!("w{}", self.next);
            self.next += 1;
            if self.used.insert(name.clone()) {
                return name;
            }
        }
    }
}

/// The standalone Rust file: the items at the top level, no wrapping module, no `use`
/// outside `core`/`libm`, so `#[path = "OUT.rs"] mod NAME;` places them.
pub fn standalone(m: &Model, opts: &EmitOptions) -> String {
    crate::on_big_stack(|| rust::standalone(m, opts))
}

/// The items wrapped in `pub mod NAME { ... }`, for the `symdyn-models` crate.
pub fn module(m: &Model, opts: &EmitOptions) -> String {
    crate::on_big_stack(|| rust::module(m, opts))
}

/// The items wrapped in `pub mod <name> { ... }` (`name` a Rust identifier).
pub fn module_named(m: &Model, opts: &EmitOptions, name: &str) -> String {
    crate::on_big_stack(|| rust::module_named(m, opts, name))
}

/// As [`module`], for a crate of many models: the maths kernels and the CPU test are not
/// in the module but taken from the crate's one [`shared_kernels`] module
/// (`crate::symdyn_kernels`), so that 25 models carry one copy, not 25.
pub fn module_sharing_kernels(m: &Model, opts: &EmitOptions) -> String {
    crate::on_big_stack(|| rust::module_sharing_kernels(m, opts))
}

/// The `pub mod symdyn_kernels { ... }` that [`module_sharing_kernels`] modules use, for
/// the crate root: every kernel of the f64 maths and the AVX2 lanes, and the CPU test.
pub fn shared_kernels(opts: &EmitOptions) -> String {
    rust::shared_kernels(opts)
}

/// Above this many statements (top-level bindings and stores) a body is split into
/// chunks: neither rustc nor gcc is linear in the size of one function.
pub(crate) const CHUNK_ABOVE: usize = 4000;
/// Statements per chunk.
pub(crate) const CHUNK: usize = 1500;

/// A long body split into chunks of about `size` statements, in order: the top-level
/// nodes (consecutive runs of the body's order), the stores each writes (a store right
/// after its value; stores of leaves, e.g. a constant Jacobian entry, in chunks of their
/// own at the end), and what crosses chunks.
pub(crate) struct Chunks {
    /// Each chunk's top-level nodes.
    pub nodes: Vec<Vec<Id>>,
    /// Each chunk's stores, by index into the body's stores.
    pub stores: Vec<Vec<usize>>,
    /// Each chunk's reads of values made by earlier chunks, sorted.
    pub reads: Vec<Vec<Id>>,
    /// The work-array slot of every value that crosses chunks.
    pub slot: std::collections::HashMap<Id, usize>,
}

impl Chunks {
    /// Splits `nodes` (the top-level nodes in emission order) and the stores of
    /// `values`, or `None` when the body is short enough to stay whole (`chunk` as
    /// [`EmitOptions::chunk`]).
    pub(crate) fn split(
        g: &Graph,
        nodes: &[Id],
        values: &[Id],
        chunk: Option<usize>,
    ) -> Option<Chunks> {
        use std::collections::HashMap;
        let (above, size) = chunk.map_or((CHUNK_ABOVE, CHUNK), |n| (n.max(1), n.max(1)));
        if nodes.len() + values.len() <= above {
            return None;
        }
        let mut by_value: HashMap<Id, Vec<usize>> = HashMap::new();
        let mut leaves = Vec::new();
        let top: HashSet<Id> = nodes.iter().copied().collect();
        for (k, v) in values.iter().enumerate() {
            if top.contains(v) {
                by_value.entry(*v).or_default().push(k);
            } else {
                leaves.push(k);
            }
        }
        let mut c = Chunks {
            nodes: vec![Vec::new()],
            stores: vec![Vec::new()],
            reads: Vec::new(),
            slot: HashMap::new(),
        };
        let mut count = 0;
        let mut chunk_of: HashMap<Id, usize> = HashMap::new();
        for &id in nodes {
            if count >= size {
                c.nodes.push(Vec::new());
                c.stores.push(Vec::new());
                count = 0;
            }
            let last = c.nodes.len() - 1;
            c.nodes[last].push(id);
            chunk_of.insert(id, last);
            let stores = by_value.remove(&id).unwrap_or_default();
            count += 1 + stores.len();
            c.stores[last].extend(stores);
        }
        for k in leaves {
            if count >= size {
                c.nodes.push(Vec::new());
                c.stores.push(Vec::new());
                count = 0;
            }
            let last = c.stores.len() - 1;
            c.stores[last].push(k);
            count += 1;
        }
        // Which top-level values each chunk reads (through branch blocks too).
        for (n, ids) in c.nodes.iter().enumerate() {
            let mut seen = HashSet::new();
            let mut reads = Vec::new();
            let mut stack: Vec<Id> = ids.iter().flat_map(|&id| g.node(id).children()).collect();
            while let Some(id) = stack.pop() {
                if g.node(id).is_leaf() || !seen.insert(id) {
                    continue;
                }
                match chunk_of.get(&id) {
                    Some(&d) if d < n => reads.push(id),
                    Some(_) => {}
                    None => stack.extend(g.node(id).children()),
                }
            }
            reads.sort();
            c.reads.push(reads);
        }
        for &id in c.reads.iter().flatten() {
            let n = c.slot.len();
            c.slot.entry(id).or_insert(n);
        }
        Some(c)
    }
}
