//! The C99 target: one header of `static inline` functions that includes nothing but
//! `<math.h>`, every name prefixed with the model's (`quarter_car_rhs`), sizes as upper-case
//! macros (`QUARTER_CAR_N_STATES`). Matrices are row-major arrays. Same guarantees as the
//! Rust target: straight-line code, a select as `if`/`else` whose blocks compute only
//! what their branch needs, no allocation.

use std::collections::{HashMap, HashSet};
use std::fmt::Write;

use super::lanes::{self, Shapes};
use super::{unconditional, Chunks, EmitOptions, Float, Namer};
use crate::ir::{Graph, Id, Node};
use crate::lower::Var;
use crate::{Artifact, Function, Model};

/// How the numbers look: `double` or `float` (with the `f` maths functions).
#[derive(Clone, Copy)]
struct Style {
    float: Float,
    /// Lane groups scheduled together (`EmitOptions::lanes`; C has no lane kernels, so a
    /// group is its calls side by side).
    lanes: bool,
}

impl Style {
    fn ty(self) -> &'static str {
        match self.float {
            Float::F64 => "double",
            Float::F32 => "float",
        }
    }

    /// A `<math.h>` function of this type (`sin`, or `sinf`).
    fn f(self, name: &str) -> String {
        match self.float {
            Float::F64 => name.to_string(),
            Float::F32 => format!("{name}f"),
        }
    }

    /// A literal: the shortest round-trip form in the type; non-finite as macros.
    fn lit(self, v: f64) -> String {
        let v = match self.float {
            Float::F64 => v,
            Float::F32 => f64::from(v as f32),
        };
        if v.is_nan() {
            return "NAN".into();
        }
        if v.is_infinite() {
            return if v > 0.0 { "INFINITY" } else { "(-INFINITY)" }.into();
        }
        let mut s = match self.float {
            Float::F64 => format!("{:?}", v.abs()),
            Float::F32 => format!("{:?}", (v as f32).abs()),
        };
        if !s.contains(['.', 'e']) {
            s.push_str(".0");
        }
        if self.float == Float::F32 {
            s.push('f');
        }
        if v.is_sign_negative() {
            format!("(-{s})")
        } else {
            s
        }
    }
}

struct Fun<'a> {
    g: &'a Graph,
    m: &'a Model,
    style: Style,
    names: HashMap<Id, String>,
    namer: Namer,
    /// Set when this body schedules lane groups.
    lanes: Option<Shapes>,
}

/// Names a temporary may not take in a generated C function: the parameters, C
/// keywords, `<math.h>` functions and macros, and the header's own upper-case macros.
fn c_reserved(name: &str) -> bool {
    const TAKEN: &[&str] = &[
        "t",
        "x",
        "u",
        "p",
        "dx",
        "jac",
        "vals",
        "y",
        "b",
        "c",
        "d",
        "auto",
        "break",
        "case",
        "char",
        "const",
        "continue",
        "default",
        "do",
        "double",
        "else",
        "enum",
        "extern",
        "float",
        "for",
        "goto",
        "if",
        "inline",
        "int",
        "long",
        "register",
        "restrict",
        "return",
        "short",
        "signed",
        "sizeof",
        "static",
        "struct",
        "switch",
        "typedef",
        "union",
        "unsigned",
        "void",
        "volatile",
        "while",
        "pow",
        "powf",
        "copysign",
        "copysignf",
        "isnan",
        "isinf",
        "isfinite",
        "signbit",
        "math_errhandling",
    ];
    let math = crate::builtins::c_names().any(|f| name == f || name.strip_suffix('f') == Some(f));
    // Upper case: the header's macros and `<math.h>`'s (NAN, INFINITY, HUGE_VAL, ...);
    // a leading underscore is the implementation's.
    TAKEN.contains(&name)
        || math
        || name.starts_with('_')
        || !name.bytes().any(|b| b.is_ascii_lowercase())
}

impl Fun<'_> {
    fn operand(&self, id: Id) -> String {
        match self.g.node(id) {
            Node::Const(b) => self.style.lit(f64::from_bits(b)),
            Node::Bool(b) => if b { "1" } else { "0" }.into(),
            Node::Time => "t".into(),
            Node::State(i) => format!("x[{i}]"),
            Node::Input(i) => format!("u[{i}]"),
            Node::Param(i) => format!("p->{}", self.m.params[i as usize].name),
            Node::Arg(_) => "NAN".into(),
            _ => self.names[&id].clone(),
        }
    }

    fn expr(&self, id: Id) -> String {
        let o = |x: Id| self.operand(x);
        let s = self.style;
        match self.g.node(id) {
            Node::Un(op, a) => {
                let a = o(a);
                match (op.row().name, op.row().c) {
                    ("neg", _) => format!("-{a}"),
                    ("not", _) => format!("!{a}"),
                    // Rust's signum: NaN stays NaN, else ±1 by the sign bit.
                    ("signum", _) => format!(
                        "(isnan({a}) ? {a} : {}({}, {a}))",
                        s.f("copysign"),
                        s.lit(1.0)
                    ),
                    (_, Some(f)) => format!("{}({a})", s.f(f)),
                    (name, None) => unreachable!("`{name}` has no C spelling"),
                }
            }
            Node::Bin(op, a, b) => {
                let (a, b) = (o(a), o(b));
                let c = op.row().c;
                if c.chars().all(|ch| ch.is_ascii_alphanumeric()) {
                    format!("{}({a}, {b})", s.f(c))
                } else {
                    format!("{a} {c} {b}")
                }
            }
            Node::Powi(a, n) => {
                let a = o(a);
                match n {
                    0 => s.lit(1.0),
                    1 => a,
                    2 => format!("{a} * {a}"),
                    3 => format!("{a} * {a} * {a}"),
                    -1 => format!("{} / {a}", s.lit(1.0)),
                    -2 => format!("{} / ({a} * {a})", s.lit(1.0)),
                    _ => format!("{}({a}, {})", s.f("pow"), s.lit(f64::from(n))),
                }
            }
            Node::Select(..) => unreachable!("selects are emitted as blocks"),
            Node::Table(k, a) => {
                let (t, n) = self.table(k);
                format!(
                    "{0}_table({t}_x, {t}_y, {t}_s, {n}, {1})",
                    self.m.name,
                    o(a)
                )
            }
            Node::TableSlope(k, a) => {
                let (t, n) = self.table(k);
                format!("{0}_table_slope({t}_x, {t}_s, {n}, {1})", self.m.name, o(a))
            }
            _ => self.operand(id),
        }
    }

    /// The array prefix and length of table `k`.
    fn table(&self, k: u32) -> (String, usize) {
        let t = &self.g.tables()[k as usize];
        (format!("{}_table_{}", self.m.name, t.name), t.x.len())
    }

    fn fresh(&mut self, id: Id) -> String {
        let n = self.namer.fresh(self.g, id);
        self.names.insert(id, n.clone());
        n
    }

    /// Statements computing `roots` at indentation `ind`; `tail`, when given, is left
    /// unbound and returned as an expression.
    fn block(
        &mut self,
        roots: &[Id],
        avail: &HashSet<Id>,
        tail: Option<Id>,
        ind: usize,
        out: &mut String,
    ) -> Option<String> {
        let nodes = unconditional(self.g, roots, avail);
        let mut inner: HashSet<Id> = avail.clone();
        inner.extend(nodes.iter().copied());
        let mut tail_expr = None;
        let order: Vec<Id> = match &self.lanes {
            Some(shapes) => lanes::schedule(self.g, shapes, &nodes, avail, tail)
                .into_iter()
                .flat_map(|u| u.ids().to_vec())
                .collect(),
            None => nodes,
        };
        for id in order {
            if let Some(v) = self.stmt(id, &inner, tail, ind, out) {
                tail_expr = Some(v);
            }
        }
        tail_expr.or_else(|| tail.map(|t| self.operand(t)))
    }

    /// The statement binding node `id` (its branch blocks see `inner`); when `id` is
    /// `tail`, its expression instead.
    fn stmt(
        &mut self,
        id: Id,
        inner: &HashSet<Id>,
        tail: Option<Id>,
        ind: usize,
        out: &mut String,
    ) -> Option<String> {
        let pad = " ".repeat(ind);
        let ty = if self.g.is_bool(id) {
            "int"
        } else {
            self.style.ty()
        };
        if let Node::Select(c, a, b) = self.g.node(id) {
            let cond = self.operand(c);
            let n = self.fresh(id);
            let _ = writeln!(out, "{pad}{ty} {n};");
            let _ = writeln!(out, "{pad}if ({cond}) {{");
            let ta = self.block(&[a], inner, Some(a), ind + 4, out);
            let _ = writeln!(out, "{pad}    {n} = {};", ta.unwrap_or_default());
            let _ = writeln!(out, "{pad}}} else {{");
            let tb = self.block(&[b], inner, Some(b), ind + 4, out);
            let _ = writeln!(out, "{pad}    {n} = {};", tb.unwrap_or_default());
            let _ = writeln!(out, "{pad}}}");
            return None;
        }
        let value = self.expr(id);
        if Some(id) == tail {
            return Some(value);
        }
        let n = self.fresh(id);
        let _ = writeln!(out, "{pad}const {ty} {n} = {value};");
        None
    }
}

/// Chunks must stay functions of their own (C99 has no portable spelling).
const NOINLINE: &str = "#ifndef SYMDYN_NOINLINE
#if defined(__GNUC__) || defined(__clang__)
#define SYMDYN_NOINLINE __attribute__((noinline))
#elif defined(_MSC_VER)
#define SYMDYN_NOINLINE __declspec(noinline)
#else
#define SYMDYN_NOINLINE
#endif
#endif
";

/// How a long body is split: `size` as `EmitOptions::chunk`, the chunk functions named
/// `{part}_chunk_K` and taking `args` (`t, x, u, p`) and the work array.
struct Split<'a> {
    size: Option<usize>,
    part: String,
    args: &'a str,
}

/// The body of a function writing `stores` (`(lvalue, node)`), after `prologue`, and
/// the static chunk functions it calls when it is long (see [`Chunks`]): each
/// computes its share, passes the values later chunks read through the work array `w`
/// and writes the stores it computed into the output arrays.
fn body(
    m: &Model,
    g: &Graph,
    style: Style,
    prologue: &str,
    stores: &[(String, Id)],
    split: &Split,
) -> (String, String) {
    let roots: Vec<Id> = stores.iter().map(|s| s.1).collect();
    let mut f = Fun {
        g,
        m,
        style,
        names: HashMap::new(),
        namer: Namer::new(c_reserved),
        lanes: None,
    };
    let mut out = String::new();
    let mut used = [false; 4];
    for id in g.reachable(&roots) {
        match g.node(id) {
            Node::Time => used[0] = true,
            Node::State(_) => used[1] = true,
            Node::Input(_) => used[2] = true,
            Node::Param(_) => used[3] = true,
            _ => {}
        }
    }
    let nodes = unconditional(g, &roots, &HashSet::new());
    let Some(chunks) = Chunks::split(g, &nodes, &roots, split.size) else {
        if style.lanes {
            f.lanes = Some(Shapes::new(g));
        }
        for (name, u) in ["t", "x", "u", "p"].iter().zip(used) {
            if !u {
                let _ = writeln!(out, "    (void){name};");
            }
        }
        out.push_str(prologue);
        f.block(&roots, &HashSet::new(), None, 4, &mut out);
        for (target, v) in stores {
            let _ = writeln!(out, "    {target} = {};", f.operand(*v));
        }
        return (String::new(), out);
    };
    let inner: HashSet<Id> = nodes.iter().copied().collect();
    let slot = &chunks.slot;
    // The output arrays, by the names the stores write.
    let mut outs: Vec<&str> = Vec::new();
    for (target, _) in stores {
        let n = target.split('[').next().unwrap_or_default();
        if !outs.contains(&n) {
            outs.push(n);
        }
    }
    let ty = style.ty();
    let out_params: String = outs.iter().map(|n| format!(", {ty} *{n}")).collect();
    let out_args: String = outs.iter().map(|n| format!(", {n}")).collect();
    let voids: String = ["t", "x", "u", "p", "w"]
        .iter()
        .chain(&outs)
        .map(|n| format!("    (void){n};\n"))
        .collect();
    // gcc inlines a static function called once, which would undo the split.
    let mut helpers = String::from(NOINLINE);
    let _ = writeln!(out, "{prologue}    {ty} w[{}];", slot.len().max(1));
    for (c, ids) in chunks.nodes.iter().enumerate() {
        let name = format!("{}_chunk_{c}", split.part);
        let _ = writeln!(
            helpers,
            "static SYMDYN_NOINLINE void {name}({}, {ty} *w{out_params}) {{\n{voids}",
            split.args
        );
        for &id in &chunks.reads[c] {
            let n = &f.names[&id];
            let t = if g.is_bool(id) { "int" } else { ty };
            // A value read may vanish in the text (`powi(v, 0)` is written 1.0).
            let _ = writeln!(
                helpers,
                "    const {t} {n} = ({t})w[{}];\n    (void){n};",
                slot[&id]
            );
        }
        for &id in ids {
            f.stmt(id, &inner, None, 4, &mut helpers);
        }
        for &id in ids.iter().filter(|id| slot.contains_key(id)) {
            let _ = writeln!(helpers, "    w[{}] = {};", slot[&id], f.names[&id]);
        }
        for &k in &chunks.stores[c] {
            let (target, v) = &stores[k];
            let _ = writeln!(helpers, "    {target} = {};", f.operand(*v));
        }
        let _ = writeln!(helpers, "}}\n");
        let _ = writeln!(out, "    {name}(t, x, u, p, w{out_args});");
    }
    (helpers, out)
}

fn vector_stores(name: &str, roots: &[Id]) -> Vec<(String, Id)> {
    roots
        .iter()
        .enumerate()
        .map(|(i, &v)| (format!("{name}[{i}]"), v))
        .collect()
}

fn matrix_stores(
    name: &str,
    cols: usize,
    entries: &[(usize, usize, Id)],
    roots: &[Id],
) -> Vec<(String, Id)> {
    entries
        .iter()
        .zip(roots)
        .map(|(&(i, j, _), &v)| (format!("{name}[{}]", i * cols + j), v))
        .collect()
}

/// Above this many zeros a matrix is cleared by a loop, and above this many entries a
/// scatter is a loop over a table (`EmitOptions::chunk`, when given, instead).
const LOOP_ABOVE: usize = 4096;

/// Zero stores for every entry of a `rows x cols` matrix outside `entries` (or a loop
/// clearing all of it).
fn zeros(
    loop_above: usize,
    name: &str,
    rows: usize,
    cols: usize,
    entries: &[(usize, usize, Id)],
    style: Style,
) -> String {
    let mut s = String::new();
    // A big matrix is cleared by a loop (then its non-zeros are stored): one statement
    // per zero would be 16 million lines for 4,000 states, more than a compiler takes.
    if rows * cols - entries.len() > loop_above {
        let _ = writeln!(
            s,
            "    for (long k = 0; k < {}L; ++k) {name}[k] = {};",
            rows * cols,
            style.lit(0.0)
        );
        return s;
    }
    let nz: HashSet<(usize, usize)> = entries.iter().map(|&(i, j, _)| (i, j)).collect();
    for i in 0..rows {
        for j in 0..cols {
            if !nz.contains(&(i, j)) {
                let _ = writeln!(s, "    {name}[{}] = {};", i * cols + j, style.lit(0.0));
            }
        }
    }
    s
}

fn list(vars: &[Var]) -> String {
    vars.iter()
        .enumerate()
        .map(|(i, v)| {
            let unit = if v.unit.is_empty() {
                String::new()
            } else {
                format!(" [{}]", v.unit)
            };
            format!(" *   {i}. {}{unit}\n", v.name)
        })
        .collect()
}

/// The static arrays of the model's tables and its two search functions (a binary
/// search, no allocation, no division), prefixed by the model's name.
fn tables(h: &mut String, m: &Model, style: Style) {
    let g = &m.graph;
    if g.tables().is_empty() {
        return;
    }
    let (ty, name) = (style.ty(), &m.name);
    let join = |v: &[f64]| {
        if v.is_empty() {
            // C has no empty initialiser: a one-point table has no segments.
            return style.lit(0.0);
        }
        v.iter()
            .map(|&x| style.lit(x))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for t in g.tables() {
        let p = format!("{name}_table_{}", t.name);
        let _ = writeln!(
            h,
            "\n/* Table `{}`: breakpoints, values, slopes per segment (unused when every lookup\n * folded). */\n#if defined(__GNUC__)\n__attribute__((unused))\n#endif\nstatic const {ty} {p}_x[] = {{{}}};\n#if defined(__GNUC__)\n__attribute__((unused))\n#endif\nstatic const {ty} {p}_y[] = {{{}}};\n#if defined(__GNUC__)\n__attribute__((unused))\n#endif\nstatic const {ty} {p}_s[] = {{{}}};",
            t.name,
            join(&t.x),
            join(&t.y),
            join(&t.slopes())
        );
    }
    let _ = writeln!(
        h,
        "
/* The segment i of xs[0..n) with xs[i] <= v < xs[i + 1], for xs[0] <= v < xs[n - 1]. */
static inline int {name}_table_segment(const {ty} *xs, int n, {ty} v) {{
    int lo = 0, len = n - 1;
    while (len > 1) {{
        int half = len / 2;
        lo = (xs[lo + half] <= v) ? lo + half : lo;
        len -= half;
    }}
    return lo;
}}

/* Linear interpolation in a table, held constant beyond its ends; NaN stays NaN. */
static inline {ty} {name}_table(const {ty} *xs, const {ty} *ys, const {ty} *ss, int n, {ty} v) {{
    int i;
    if (!(v >= xs[0])) return isnan(v) ? v : ys[0];
    if (v >= xs[n - 1]) return ys[n - 1];
    i = {name}_table_segment(xs, n, v);
    return ys[i] + (v - xs[i]) * ss[i];
}}

/* The slope of a table at v: its segment's, 0 beyond the ends; NaN stays NaN. */
static inline {ty} {name}_table_slope(const {ty} *xs, const {ty} *ss, int n, {ty} v) {{
    if (isnan(v)) return v;
    if (!(v >= xs[0] && v < xs[n - 1])) return {zero};
    return ss[{name}_table_segment(xs, n, v)];
}}",
        zero = style.lit(0.0)
    );
}

/// The header of `m`.
pub fn header(m: &Model, opts: &EmitOptions) -> String {
    let style = Style {
        float: opts.float,
        lanes: opts.lanes,
    };
    let ty = style.ty();
    let name = &m.name;
    let up = name.to_uppercase();
    let (ns, ni, np, no) = (
        m.states.len(),
        m.inputs.len(),
        m.params.len(),
        m.outputs.len(),
    );
    let mut h = String::new();
    let _ = write!(
        h,
        "/* {name}: generated by symdyn from `{}`: do not edit; edit the spec and rebuild.\n *\n * States (x):\n{} * Inputs (u):\n{} * Parameters ({name}_params):\n{} * Outputs (y):\n{} */\n",
        m.spec_name,
        list(&m.states),
        list(&m.inputs),
        list(&m.params),
        list(&m.outputs)
    );
    let _ = writeln!(h, "#ifndef {up}_H\n#define {up}_H\n\n#include <math.h>\n");
    for (k, v) in [
        ("N_STATES", ns),
        ("N_INPUTS", ni),
        ("N_PARAMS", np),
        ("N_OUTPUTS", no),
        ("JAC_NNZ", m.jac.len()),
        ("INPUT_JAC_NNZ", m.input_jac.len()),
        ("OUTPUT_JAC_NNZ", m.output_jac.len()),
    ] {
        let _ = writeln!(h, "#define {up}_{k} {v}");
    }
    if m.param_jacobians {
        let _ = writeln!(h, "#define {up}_PARAM_JAC_NNZ {}", m.param_jac.len());
        let _ = writeln!(
            h,
            "#define {up}_OUTPUT_PARAM_JAC_NNZ {}",
            m.output_param_jac.len()
        );
    }
    for (i, v) in m.states.iter().enumerate() {
        let _ = writeln!(h, "#define {up}_STATE_{} {i}", v.name.to_uppercase());
    }
    for (i, v) in m.inputs.iter().enumerate() {
        let _ = writeln!(h, "#define {up}_INPUT_{} {i}", v.name.to_uppercase());
    }
    for (i, v) in m.outputs.iter().enumerate() {
        let _ = writeln!(h, "#define {up}_OUTPUT_{} {i}", v.name.to_uppercase());
    }
    tables(&mut h, m, style);
    // The parameters.
    let _ = writeln!(
        h,
        "\n/* Runtime parameters, the spec's names as fields. */\ntypedef struct {{"
    );
    if m.params.is_empty() {
        let _ = writeln!(h, "    {ty} unused_;");
    }
    for v in &m.params {
        let _ = writeln!(h, "    {ty} {};", v.name);
    }
    let _ = writeln!(h, "}} {name}_params;\n");
    let _ = writeln!(
        h,
        "/* The spec's default values. */\nstatic inline void {name}_params_default({name}_params *p) {{"
    );
    if m.params.is_empty() {
        let _ = writeln!(h, "    p->unused_ = {};", style.lit(0.0));
    }
    for v in &m.params {
        let _ = writeln!(h, "    p->{} = {};", v.name, style.lit(v.value));
    }
    let _ = writeln!(h, "}}\n");
    let _ = writeln!(
        h,
        "/* -1 when every parameter lies inside the spec's bounds, else the index of the first\n * one outside (NaN is outside every bound). */\nstatic inline int {name}_params_validate(const {name}_params *p) {{\n    (void)p;"
    );
    for (k, v) in m.params.iter().enumerate() {
        let Some(b) = v.bound else { continue };
        let lo = if b.lo_closed { ">=" } else { ">" };
        let hi = if b.hi_closed { "<=" } else { "<" };
        let f = &v.name;
        let _ = writeln!(
            h,
            "    if (!(p->{f} {lo} {} && p->{f} {hi} {})) return {k};",
            style.lit(b.lo),
            style.lit(b.hi)
        );
    }
    let _ = writeln!(h, "    return -1;\n}}\n");
    let args = format!("{ty} t, const {ty} *x, const {ty} *u, const {name}_params *p");
    let loop_above = opts.chunk.unwrap_or(LOOP_ABOVE);
    let split = |part: &str| Split {
        size: opts.chunk,
        part: format!("{name}_{part}"),
        args: &args,
    };
    let mut func =
        |f: Function, doc: &str, out_args: &str, (helpers, mut text): (String, String)| {
            // An output with no entries (a model without inputs has an empty `b`).
            for arg in out_args.split(", ") {
                let n = arg.rsplit(['*', ' ']).next().unwrap_or_default();
                if !text.contains(&format!("{n}[")) && !text.contains(&format!(" {n})")) {
                    text = format!("    (void){n};\n{text}");
                }
            }
            if opts.emits(f) {
                h.push_str(&helpers);
                let _ = writeln!(
                    h,
                    "/* {doc} */\nstatic inline void {name}_{}({args}, {out_args}) {{\n{text}}}\n",
                    f.name()
                );
            }
        };
    let (g, roots) = m.artifact(Artifact::Rhs);
    func(
        Function::Rhs,
        "dx[i] = time derivative of state i.",
        &format!("{ty} *dx"),
        body(m, g, style, "", &vector_stores("dx", &roots), &split("rhs")),
    );
    // The Jacobian part of the fused graph, as in Rust: the same operations, so the
    // same values to the last bit; its rhs-only nodes are never reached.
    let (g, roots) = m.artifact(Artifact::RhsAndJacobian);
    func(
        Function::JacobianSparse,
        "vals[k] = d dx_i / d x_j at the k-th structural non-zero (row-major).",
        &format!("{ty} *vals"),
        body(
            m,
            g,
            style,
            "",
            &vector_stores("vals", &roots[m.rhs.len()..]),
            &split("jacobian_sparse"),
        ),
    );
    let nnz_decl = m.jac.len().max(1);
    let scatter = |target: &str| -> String {
        let mut s = zeros(loop_above, target, ns, ns, &m.jac, style);
        // A big scatter is a loop over a table: thousands of stores in one block are
        // what gcc's alias walking is quadratic in.
        if m.jac.len() > loop_above {
            let at: Vec<String> = m
                .jac
                .iter()
                .map(|&(i, j, _)| (i * ns + j).to_string())
                .collect();
            let _ = writeln!(
                s,
                "    static const long at[{}] = {{{}}};\n    for (long k = 0; k < {}L; ++k) {target}[at[k]] = vals[k];",
                at.len(),
                at.join(", "),
                at.len()
            );
            return s;
        }
        for (k, &(i, j, _)) in m.jac.iter().enumerate() {
            let _ = writeln!(s, "    {target}[{}] = vals[{k}];", i * ns + j);
        }
        s
    };
    func(
        Function::Jacobian,
        "jac[i*N_STATES + j] = d dx_i / d x_j (row-major; a scatter of the sparse values).",
        &format!("{ty} *jac"),
        (
            String::new(),
            format!(
                "    {ty} vals[{nnz_decl}];\n    {name}_jacobian_sparse(t, x, u, p, vals);\n{}",
                scatter("jac")
            ),
        ),
    );
    let (g, roots) = m.artifact(Artifact::InputJacobian);
    func(
        Function::InputJacobian,
        "b[i*N_INPUTS + j] = d dx_i / d u_j (row-major).",
        &format!("{ty} *b"),
        body(
            m,
            g,
            style,
            &zeros(loop_above, "b", ns, ni, &m.input_jac, style),
            &matrix_stores("b", ni, &m.input_jac, &roots),
            &split("input_jacobian"),
        ),
    );
    let (g, roots) = m.artifact(Artifact::Outputs);
    func(
        Function::Outputs,
        "y[i] = output i.",
        &format!("{ty} *y"),
        body(
            m,
            g,
            style,
            "",
            &vector_stores("y", &roots),
            &split("outputs"),
        ),
    );
    let (g, roots) = m.artifact(Artifact::RhsAndJacobian);
    let (r_dx, r_jac) = roots.split_at(m.rhs.len());
    let mut both = vector_stores("dx", r_dx);
    both.extend(vector_stores("vals", r_jac));
    func(
        Function::RhsAndJacobianSparse,
        "rhs and jacobian_sparse in one pass, sharing their common work.",
        &format!("{ty} *dx, {ty} *vals"),
        body(m, g, style, "", &both, &split("rhs_and_jacobian_sparse")),
    );
    func(
        Function::RhsAndJacobian,
        "rhs and jacobian (row-major) in one pass, sharing their common work.",
        &format!("{ty} *dx, {ty} *jac"),
        (
            String::new(),
            format!(
                "    {ty} vals[{nnz_decl}];\n    {name}_rhs_and_jacobian_sparse(t, x, u, p, dx, vals);\n{}",
                scatter("jac")
            ),
        ),
    );
    let (g, roots) = m.artifact(Artifact::OutputJacobian);
    func(
        Function::OutputJacobian,
        "c[i*N_STATES + j] = d y_i / d x_j (row-major).",
        &format!("{ty} *c"),
        body(
            m,
            g,
            style,
            &zeros(loop_above, "c", no, ns, &m.output_jac, style),
            &matrix_stores("c", ns, &m.output_jac, &roots),
            &split("output_jacobian"),
        ),
    );
    let (g, roots) = m.artifact(Artifact::OutputInputJacobian);
    func(
        Function::OutputInputJacobian,
        "d[i*N_INPUTS + j] = d y_i / d u_j (row-major).",
        &format!("{ty} *d"),
        body(
            m,
            g,
            style,
            &zeros(loop_above, "d", no, ni, &m.output_input_jac, style),
            &matrix_stores("d", ni, &m.output_input_jac, &roots),
            &split("output_input_jacobian"),
        ),
    );
    let (g, roots) = m.artifact(Artifact::ParamJacobian);
    if m.param_jacobians {
        func(
        Function::ParamJacobian,
        "dfdp[i*N_PARAMS + j] = d dx_i / d p_j (row-major; j in the order of the params struct).",
        &format!("{ty} *dfdp"),
        body(
            m,
            g,
            style,
            &zeros(loop_above, "dfdp", ns, np, &m.param_jac, style),
            &matrix_stores("dfdp", np, &m.param_jac, &roots),
            &split("param_jacobian"),
        ),
    );
        let (g, roots) = m.artifact(Artifact::OutputParamJacobian);
        func(
            Function::OutputParamJacobian,
            "dydp[i*N_PARAMS + j] = d y_i / d p_j (row-major).",
            &format!("{ty} *dydp"),
            body(
                m,
                g,
                style,
                &zeros(loop_above, "dydp", no, np, &m.output_param_jac, style),
                &matrix_stores("dydp", np, &m.output_param_jac, &roots),
                &split("output_param_jacobian"),
            ),
        );
    }
    let _ = writeln!(h, "#endif /* {up}_H */");
    h
}
