//! The Rust target: the generated-API items as Rust tokens (`quote`), formatted by
//! `prettyplease`.
//!
//! Every function body is straight-line code: one `let` per DAG node, in id order (a
//! topological order), then the stores. A select becomes `if c { .. } else { .. }` whose
//! blocks compute the nodes needed only by that branch, so the untaken branch costs
//! nothing and cannot leak a NaN. Array indices are literals into fixed-size arrays:
//! no bounds check at run time, no allocation, no panic.

use std::collections::{HashMap, HashSet};

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

mod ensemble;

use super::lanes::{self, Shapes, Unit};
use super::{unconditional, Chunks, EmitOptions, Float, Math, Namer};
use crate::builtins::RustForm;
use crate::ir::{Graph, Id, Node};
use crate::lower::Var;
use crate::Model;
use crate::{Artifact, Function};

/// The std names of the functions `--math inline` computes with the kernels of
/// `emit/kernels.rs` (`symdyn_{name}`); the rest stay calls.
const INLINE: [&str; 7] = super::lanes::KERNELS;

/// How the numbers of one emission look: the maths library and the float type.
#[derive(Clone, Copy, Debug)]
struct Style {
    math: Math,
    float: Float,
    /// Own kernels (see `EmitOptions::inline`).
    inline: bool,
    /// Lane groups (see `EmitOptions::lanes`).
    lanes: bool,
    /// Packs (see `EmitOptions::packs`).
    packs: bool,
    /// The wide copy (see `EmitOptions::wide`).
    wide: bool,
}

impl Style {
    /// Whether the f64 kernels of `emit/kernels.rs` are used.
    fn inline_f64(self) -> bool {
        self.inline && self.float == Float::F64
    }

    /// Whether groups of four lanes call the AVX2 kernels of `emit/kernels_avx2.rs` in
    /// the wide copy: the bodies of unchunked functions then take `const W: bool`.
    fn wide_lanes(self) -> bool {
        self.wide && self.lanes && self.inline_f64()
    }

    /// `f64` or `f32`.
    fn ty(self) -> Ident {
        format_ident!("{}", self.float.name())
    }

    /// A `libm` function for this float type (`sin`, or `sinf` for `f32`).
    fn libm(self, f: &str) -> Ident {
        match self.float {
            Float::F64 => format_ident!("{}", f),
            Float::F32 => format_ident!("{}f", f),
        }
    }
}

/// The names of the static arrays of table `k`: breakpoints, values, slopes.
fn table_idents(g: &Graph, k: u32) -> (Ident, Ident, Ident) {
    let base = g.tables()[k as usize].name.to_uppercase();
    (
        format_ident!("TABLE_{}_X", base),
        format_ident!("TABLE_{}_Y", base),
        format_ident!("TABLE_{}_S", base),
    )
}

/// The static arrays of every table of the model and the two search functions: a
/// binary search (`partition_point`), no allocation, no division.
fn table_items(m: &Model, math: Style) -> TokenStream {
    let g = &m.graph;
    if g.tables().is_empty() {
        return quote!();
    }
    let fty = math.ty();
    let arrays = g.tables().iter().enumerate().map(|(k, t)| {
        let (xi, yi, si) = table_idents(g, k as u32);
        let (n, ns) = (idx(t.x.len()), idx(t.x.len() - 1));
        let xs = t.x.iter().map(|&v| lit(v, math));
        let ys = t.y.iter().map(|&v| lit(v, math));
        let ss = t.slopes().into_iter().map(|v| lit(v, math));
        let doc = format!(" Table `{}`: breakpoints.", t.name);
        // A table whose every lookup folded (a constant argument) is not read.
        quote! {
            #[doc = #doc]
            #[allow(dead_code)]
            static #xi: [#fty; #n] = [#(#xs),*];
            /// Its values.
            #[allow(dead_code)]
            static #yi: [#fty; #n] = [#(#ys),*];
            /// Its slopes, one per segment.
            #[allow(dead_code)]
            static #si: [#fty; #ns] = [#(#ss),*];
        }
    });
    quote! {
        #(#arrays)*

        /// Linear interpolation in a table, held constant beyond its ends; NaN stays NaN.
        #[allow(dead_code)]
        #[inline]
        fn symdyn_table(xs: &[#fty], ys: &[#fty], ss: &[#fty], v: #fty) -> #fty {
            let n = xs.len();
            if !(v >= xs[0]) {
                return if v.is_nan() { v } else { ys[0] };
            }
            if v >= xs[n - 1] {
                return ys[n - 1];
            }
            // xs[0] <= v < xs[n - 1]: the segment i has xs[i] <= v < xs[i + 1].
            let i = xs.partition_point(|&b| b <= v) - 1;
            ys[i] + (v - xs[i]) * ss[i]
        }

        /// The slope of a table at `v`: its segment's, 0 beyond the ends; NaN stays NaN.
        #[allow(dead_code)]
        #[inline]
        fn symdyn_table_slope(xs: &[#fty], ss: &[#fty], v: #fty) -> #fty {
            let n = xs.len();
            if v.is_nan() {
                return v;
            }
            if !(v >= xs[0] && v < xs[n - 1]) {
                return 0.0;
            }
            ss[xs.partition_point(|&b| b <= v) - 1]
        }
    }
}

/// A float literal token (shortest round-trip form in the target type, so an `f32`
/// constant is the `f64` value rounded once); non-finite values as `f64::NAN` etc.
fn lit(v: f64, style: Style) -> TokenStream {
    let ty = style.ty();
    let v = match style.float {
        Float::F64 => v,
        Float::F32 => f64::from(v as f32),
    };
    if v.is_nan() {
        return quote!(#ty::NAN);
    }
    if v.is_infinite() {
        return if v > 0.0 {
            quote!(#ty::INFINITY)
        } else {
            quote!((-#ty::INFINITY))
        };
    }
    let s = match style.float {
        Float::F64 => format!("{:?}", v.abs()),
        Float::F32 => format!("{:?}", (v as f32).abs()),
    };
    let l: Literal = s.parse().expect("a finite f64 prints as a float literal");
    if v.is_sign_negative() {
        quote!((-#l))
    } else {
        quote!(#l)
    }
}

struct Fun<'a> {
    g: &'a Graph,
    m: &'a Model,
    math: Style,
    names: HashMap<Id, Ident>,
    namer: Namer,
    /// Set when this body groups kernel calls into lanes.
    lanes: Option<Shapes>,
    /// The nodes each top-level statement binds, in statement order (for placing the
    /// stores).
    bound: Vec<Vec<Id>>,
    /// In an ensemble body (`ensemble.rs`), the lane an operand reads: every value is then
    /// an array over the lanes.
    lane: Option<usize>,
    /// Each packed node's pack value (`[f64; 4]`) and lane, so that a pack whose operands
    /// are another pack's lanes in order reads that value whole.
    packed: HashMap<Id, (Ident, usize)>,
}

/// Names a temporary may not take in a generated Rust function: the parameters, the
/// items of the generated file, and prelude values a `let` pattern would match.
fn rust_reserved(name: &str) -> bool {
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
        "core",
        "libm",
        "f32",
        "f64",
        "None",
        "Some",
        "Ok",
        "Err",
        "state",
        "input",
        "param",
        "output",
        "Params",
        "ParamError",
    ];
    // Every generated constant is upper case: keep clear of all of them.
    TAKEN.contains(&name) || !name.bytes().any(|b| b.is_ascii_lowercase())
}

impl<'a> Fun<'a> {
    fn new(m: &'a Model, g: &'a Graph, math: Style) -> Self {
        Fun {
            g,
            m,
            math,
            names: HashMap::new(),
            namer: Namer::new(rust_reserved),
            lanes: None,
            bound: Vec::new(),
            lane: None,
            packed: HashMap::new(),
        }
    }

    /// The tokens of an operand: a leaf inline, else the temporary's name.
    fn operand(&self, id: Id) -> TokenStream {
        if let Some(l) = self.lane {
            return self.lane_operand(id, idx(l));
        }
        match self.g.node(id) {
            Node::Const(b) => lit(f64::from_bits(b), self.math),
            Node::Bool(b) => quote!(#b),
            Node::Time => quote!(t),
            // By the index modules, so the body reads like its spec; same code.
            Node::State(i) => {
                let n = Ident::new(&self.m.states[i as usize].name, Span::call_site());
                quote!(x[state::#n])
            }
            Node::Input(i) => {
                let n = Ident::new(&self.m.inputs[i as usize].name, Span::call_site());
                quote!(u[input::#n])
            }
            Node::Param(i) => {
                let f = Ident::new(&self.m.params[i as usize].name, Span::call_site());
                quote!(p.#f)
            }
            Node::Arg(_) => lit(f64::NAN, self.math),
            _ => {
                let n = &self.names[&id];
                quote!(#n)
            }
        }
    }

    /// A call of a maths function or `core` method, by the row's [`RustForm`].
    fn call(&self, form: RustForm, args: TokenStream) -> TokenStream {
        let ty = self.math.ty();
        match form {
            RustForm::Core(f) => {
                let f = format_ident!("{}", f);
                quote!(#ty::#f(#args))
            }
            RustForm::Math { std, .. } if self.math.inline_f64() && INLINE.contains(&std) => {
                let f = format_ident!("symdyn_{}", std);
                quote!(#f(#args))
            }
            RustForm::Math { std, libm } => match self.math.math {
                Math::Std => {
                    let f = format_ident!("{}", std);
                    quote!(#ty::#f(#args))
                }
                Math::Libm => {
                    let f = self.math.libm(libm);
                    quote!(libm::#f(#args))
                }
            },
            RustForm::Prefix(op) | RustForm::Infix(op) => {
                unreachable!("operator `{op}` is not a call")
            }
        }
    }

    fn expr(&self, id: Id) -> TokenStream {
        let o = |x: Id| self.operand(x);
        match self.g.node(id) {
            Node::Un(op, a) => {
                let a = o(a);
                match op.row().rust {
                    RustForm::Prefix(p) | RustForm::Infix(p) => {
                        let p: TokenStream = p.parse().expect("an operator token");
                        quote!(#p #a)
                    }
                    form => self.call(form, a),
                }
            }
            Node::Bin(op, a, b) => {
                let (a, b) = (o(a), o(b));
                match op.row().rust {
                    RustForm::Prefix(p) | RustForm::Infix(p) => {
                        let p: TokenStream = p.parse().expect("an operator token");
                        quote!(#a #p #b)
                    }
                    form => self.call(form, quote!(#a, #b)),
                }
            }
            Node::Powi(a, n) => {
                let a = o(a);
                let ty = self.math.ty();
                match self.math.math {
                    Math::Std => {
                        let n = Literal::i32_unsuffixed(n);
                        quote!(#ty::powi(#a, #n))
                    }
                    Math::Libm => match n {
                        0 => quote!(1.0),
                        2 => quote!(#a * #a),
                        3 => quote!(#a * #a * #a),
                        -1 => quote!(1.0 / #a),
                        -2 => quote!(1.0 / (#a * #a)),
                        _ => {
                            let n = lit(f64::from(n), self.math);
                            let pow = self.math.libm("pow");
                            quote!(libm::#pow(#a, #n))
                        }
                    },
                }
            }
            Node::Select(..) => unreachable!("selects are emitted as blocks"),
            Node::Table(k, a) => {
                let (x, y, s) = table_idents(self.g, k);
                let a = o(a);
                quote!(symdyn_table(&#x, &#y, &#s, #a))
            }
            Node::TableSlope(k, a) => {
                let (x, _, s) = table_idents(self.g, k);
                let a = o(a);
                quote!(symdyn_table_slope(&#x, &#s, #a))
            }
            _ => self.operand(id),
        }
    }

    /// `let [..] = ..;` binding the calls `ids` of kernel `k` at once: one lane kernel
    /// call with inline maths (a group of 3 padded to 4 with a copy of its first lane,
    /// which SSE2 packs as two pairs), else the calls side by side.
    fn group(&mut self, k: &str, ids: &[Id]) -> TokenStream {
        if !self.math.inline_f64() {
            let calls: Vec<TokenStream> = ids.iter().map(|&id| self.expr(id)).collect();
            let names = self.bind(ids);
            return quote!(let [#(#names),*] = [#(#calls),*];);
        }
        let (ids, coses) = if k == "sincos" {
            ids.split_at(ids.len() / 2)
        } else {
            (ids, &[][..])
        };
        let width = if ids.len() == 3 { 4 } else { ids.len() };
        let lane = |pos: usize| -> TokenStream {
            let cs: Vec<Id> = ids
                .iter()
                .map(|&id| {
                    self.g
                        .node(id)
                        .children()
                        .nth(pos)
                        .expect("a kernel's operand")
                })
                .collect();
            self.gather(&cs, width).0
        };
        let (a, b) = (lane(0), (k == "atan2").then(|| lane(1)));
        let mut names = self.bind(ids);
        names.resize(width, quote!(_));
        let f = format_ident!("symdyn_{}_lanes", k);
        // Four lanes in the wide copy: the AVX2 kernels when `W` (see `Style::wide_lanes`).
        // The wide kernels are `unsafe fn`s (AVX2 when `W`): the enclosing body is an
        // `unsafe fn` with the same contract, so each call is an `unsafe` block.
        let wide = self.math.wide_lanes() && width == 4 && super::lanes::WIDE.contains(&k);
        let (f, w) = if wide {
            (format_ident!("symdyn_{}_wide", k), quote!(::<W>))
        } else {
            (f, quote!())
        };
        let call = |args: TokenStream| {
            if wide {
                quote!(unsafe { #f #w (#args) })
            } else {
                quote!(#f #w (#args))
            }
        };
        // Four lanes are also a value a pack can read whole (`self.packed`).
        let keep = |s: &mut Self, ids: &[Id], names: &[TokenStream]| -> Option<Ident> {
            (width == 4 && s.lanes.as_ref().is_some_and(|sh| sh.packs)).then(|| {
                let v = format_ident!("{}", s.namer.fresh_named(&format!("{}_v", names[0])));
                for (l, &id) in ids.iter().enumerate() {
                    s.packed.insert(id, (v.clone(), l));
                }
                v
            })
        };
        if k == "sincos" {
            let mut cnames = self.bind(coses);
            cnames.resize(width, quote!(_));
            let c = call(quote!(#a));
            let (sv, cv) = (keep(self, ids, &names), keep(self, coses, &cnames));
            if let (Some(sv), Some(cv)) = (sv, cv) {
                return quote! {
                    let (#sv, #cv) = #c;
                    #[allow(unused_variables)]
                    let [#(#names),*] = #sv;
                    #[allow(unused_variables)]
                    let [#(#cnames),*] = #cv;
                };
            }
            return quote!(let ([#(#names),*], [#(#cnames),*]) = #c;);
        }
        let c = match b {
            Some(b) => call(quote!(#a, #b)),
            None => call(quote!(#a)),
        };
        if let Some(v) = keep(self, ids, &names) {
            return quote! {
                let #v = #c;
                #[allow(unused_variables)]
                let [#(#names),*] = #v;
            };
        }
        quote!(let [#(#names),*] = #c;)
    }

    /// The operands `cs`, lane by lane, as one `[f64; width]` value: a bound four-lane
    /// value read whole where its first lanes are `cs`, else the operands gathered
    /// (padded with copies of the first); and whether it was read whole.
    fn gather(&self, cs: &[Id], width: usize) -> (TokenStream, bool) {
        if width == 4 {
            if let Some(v) = self.whole(cs) {
                return (quote!(#v), true);
            }
        }
        let mut v: Vec<TokenStream> = cs.iter().map(|&c| self.operand(c)).collect();
        let first = v[0].clone();
        v.resize(width, first);
        (quote!([#(#v),*]), false)
    }

    /// The four-lane value whose first lanes are `cs`, in order, if one is bound (the
    /// lanes past `cs` are padding, where any value does).
    fn whole(&self, cs: &[Id]) -> Option<Ident> {
        let (v, l) = self.packed.get(&cs[0])?;
        let all = cs
            .iter()
            .enumerate()
            .all(|(i, c)| self.packed.get(c).is_some_and(|(w, k)| w == v && *k == i));
        (*l == 0 && all).then(|| v.clone())
    }

    /// `let [..] = ..;` binding the pack `ids` (lane order) at once: one call of a lane
    /// helper of `emit/kernels_avx2.rs` (AVX2 when `W`) on the members' operands, lane by
    /// lane, padded to four lanes with copies of the first.
    fn pack(&mut self, pack: &lanes::Pack) -> TokenStream {
        let ids = &pack.ids[..];
        let op = lanes::pack_op(self.g, ids[0]).expect("a pack's operation");
        let gathered = |pos: usize| -> (TokenStream, bool) {
            let cs: Vec<Id> = ids
                .iter()
                .zip(&pack.swap)
                .map(|(&id, &sw)| {
                    let p = if sw { 1 - pos } else { pos };
                    self.g.node(id).children().nth(p).expect("an operand")
                })
                .collect();
            self.gather(&cs, 4)
        };
        let lane = |pos: usize| gathered(pos).0;
        let call = |f: &str, args: TokenStream| {
            let f = format_ident!("symdyn_v{}_wide", f);
            quote!(unsafe { #f::<W>(#args) })
        };
        let (a, a_whole) = gathered(0);
        let value = match op {
            lanes::PackOp::Cmp(o) => {
                use crate::ir::Op2;
                // The AVX compare predicates, ordered (false on NaN) but for `!=`.
                let pred: i32 = match o {
                    Op2::Lt => 0x11,
                    Op2::Le => 0x12,
                    Op2::Gt => 0x1e,
                    Op2::Ge => 0x1d,
                    Op2::Eq => 0x00,
                    Op2::Ne => 0x04,
                    _ => unreachable!("pack_op admits comparisons only"),
                };
                let pred = Literal::i32_unsuffixed(pred);
                let b = lane(1);
                quote!(unsafe { symdyn_vcmp_wide::<W, #pred>(#a, #b) })
            }
            lanes::PackOp::Select => {
                // Conditions that are not a comparison pack's mask: their truth as one.
                let c = if a_whole { a } else { quote!(symdyn_vmask(#a)) };
                let (x, y) = (lane(1), lane(2));
                call("sel", quote!(#c, #x, #y))
            }
            lanes::PackOp::Bin(_) => {
                let b = lane(1);
                call(op.helper(), quote!(#a, #b))
            }
            lanes::PackOp::Un(crate::ir::Op1::Sqrt) => {
                let f = match self.math.math {
                    Math::Std => quote!(f64::sqrt),
                    Math::Libm => quote!(libm::sqrt),
                };
                call("sqrt", quote!(#a, #f))
            }
            lanes::PackOp::Un(_) => call(op.helper(), a),
            lanes::PackOp::Powi(k) => {
                // As std's `powi` multiplies (a negative power is 1 over the positive one).
                let one = quote!([1.0; 4]);
                match k {
                    2 => call("mul", quote!(#a, #a)),
                    3 => {
                        let sq = call("mul", quote!(a, a));
                        let cube = call("mul", quote!(a, s));
                        quote!({ let a = #a; let s = #sq; #cube })
                    }
                    4 => {
                        let sq = call("mul", quote!(a, a));
                        let four = call("mul", quote!(s, s));
                        quote!({ let a = #a; let s = #sq; #four })
                    }
                    -1 => call("div", quote!(#one, #a)),
                    -2 => {
                        let sq = call("mul", quote!(#a, #a));
                        call("div", quote!(#one, #sq))
                    }
                    _ => unreachable!("pack_op admits these powers only"),
                }
            }
        };
        let mut names = self.bind(ids);
        names.resize(4, quote!(_));
        let v = format_ident!("{}", self.namer.fresh_named(&format!("{}_v", names[0])));
        for (l, &id) in ids.iter().enumerate() {
            self.packed.insert(id, (v.clone(), l));
        }
        // A lane only a later pack reads is never named again.
        let lanes_of = if matches!(op, lanes::PackOp::Cmp(_)) {
            quote!(symdyn_vbools(#v))
        } else {
            quote!(#v)
        };
        quote! {
            let #v = #value;
            #[allow(unused_variables)]
            let [#(#names),*] = #lanes_of;
        }
    }

    /// Fresh names for `ids`, as the pattern tokens of a `let [..]`.
    fn bind(&mut self, ids: &[Id]) -> Vec<TokenStream> {
        ids.iter()
            .map(|&id| {
                let n = self.fresh(id);
                quote!(#n)
            })
            .collect()
    }

    fn fresh(&mut self, id: Id) -> Ident {
        let n = format_ident!("{}", self.namer.fresh(self.g, id));
        self.names.insert(id, n.clone());
        n
    }

    /// Statements computing `roots`; `tail` is left unbound and returned as an
    /// expression (the value of a branch block).
    fn block(
        &mut self,
        roots: &[Id],
        avail: &HashSet<Id>,
        tail: Option<Id>,
    ) -> (Vec<TokenStream>, Option<TokenStream>) {
        let nodes = unconditional(self.g, roots, avail);
        let mut inner: HashSet<Id> = avail.clone();
        inner.extend(nodes.iter().copied());
        let mut stmts = Vec::new();
        let mut tail_expr = None;
        let units = match &self.lanes {
            Some(shapes) => lanes::schedule(self.g, shapes, &nodes, avail, tail),
            None => nodes.iter().map(|&id| Unit::One(id)).collect(),
        };
        for unit in units {
            let id = match unit {
                Unit::One(id) => id,
                Unit::Group(k, ids) => {
                    stmts.push(self.group(k, &ids));
                    self.bound.push(ids);
                    continue;
                }
                Unit::Pack(p) => {
                    stmts.push(self.pack(&p));
                    self.bound.push(p.ids);
                    continue;
                }
            };
            let value = if let Node::Select(c, a, b) = self.g.node(id) {
                let cond = self.operand(c);
                let outer = std::mem::take(&mut self.bound);
                let (sa, ta) = self.block(&[a], &inner, Some(a));
                let (sb, tb) = self.block(&[b], &inner, Some(b));
                self.bound = outer;
                quote!(if #cond { #(#sa)* #ta } else { #(#sb)* #tb })
            } else {
                self.expr(id)
            };
            if Some(id) == tail {
                tail_expr = Some(value);
            } else {
                let n = self.fresh(id);
                stmts.push(quote!(let #n = #value;));
                self.bound.push(vec![id]);
            }
        }
        let tail_expr = tail_expr.or_else(|| tail.map(|t| self.operand(t)));
        (stmts, tail_expr)
    }
}

/// Which of `t`, `x`, `u`, `p` the nodes reachable from `roots` read.
fn reads(g: &Graph, roots: &[Id]) -> [bool; 4] {
    let mut r = [false; 4];
    for id in g.reachable(roots) {
        match g.node(id) {
            Node::Time => r[0] = true,
            Node::State(_) => r[1] = true,
            Node::Input(_) => r[2] = true,
            Node::Param(_) => r[3] = true,
            _ => {}
        }
    }
    r
}

/// A store: an lvalue and the node whose value goes there.
struct Store {
    /// An lvalue, or (`None`) `put(k, value)` for the `k`-th store of a Jacobian body.
    target: Option<TokenStream>,
    value: Id,
}

/// A function body from [`body`].
struct Body {
    /// The statements of the public function.
    body: TokenStream,
    /// The chunk functions it calls (empty unless chunked).
    helpers: TokenStream,
    /// Whether the body was split into chunks.
    chunked: bool,
}

/// The body of a function that evaluates `stores` (plus a prologue, e.g. zero-fill),
/// and the private helpers it calls. A body of more than [`super::CHUNK_ABOVE`] statements is
/// emitted as `#[inline(never)]` functions `{part}_chunk_K` of [`super::CHUNK`] statements each,
/// which pass the values later chunks need through a work array `w` on the caller's
/// stack (still no allocation) and write their stores themselves into the output
/// arrays `outs` (declared as `out_params`; a `put` store becomes `vals[k] = v`), so the
/// public function is a list of calls; smaller bodies are one block, as always.
#[allow(clippy::too_many_arguments)]
fn body(
    m: &Model,
    g: &Graph,
    math: Style,
    chunk: Option<usize>,
    part: &str,
    prologue: TokenStream,
    stores: &[Store],
    (out_params, outs): (TokenStream, TokenStream),
) -> Body {
    let roots: Vec<Id> = stores.iter().map(|s| s.value).collect();
    // The top-level nodes, one per statement of an unpacked block, in its order.
    let nodes = unconditional(g, &roots, &HashSet::new());
    let split = Chunks::split(g, &nodes, &roots, chunk);
    let mut f = Fun::new(m, g, math);
    // A chunk is cut by statements, one per node: lanes only in one-block bodies (every
    // model but the big generated chains).
    if math.lanes && split.is_none() {
        let mut shapes = Shapes::new(g);
        shapes.sincos = math.inline_f64();
        shapes.packs = math.packs && math.wide_lanes();
        f.lanes = Some(shapes);
    }
    let (stmts, _) = f.block(&roots, &HashSet::new(), None);
    // `put(k, v)` stores are numbered in order.
    let mut k = 0;
    let targets: Vec<Result<TokenStream, Literal>> = stores
        .iter()
        .map(|s| match &s.target {
            Some(t) => Ok(t.clone()),
            None => {
                k += 1;
                Err(idx(k - 1))
            }
        })
        .collect();
    let used = reads(g, &roots);
    let unused: Vec<TokenStream> = ["t", "x", "u", "p"]
        .iter()
        .zip(used)
        .filter(|(_, u)| !u)
        .map(|(n, _)| {
            let n = format_ident!("{}", n);
            quote!(let _ = #n;)
        })
        .collect();
    let Some(split) = split else {
        // Each store right after the statement that binds its value (the outputs cannot
        // alias the inputs in Rust): a value dies at its store instead of living, or
        // being spilled, to the end of the body.
        let mut writes: HashMap<Id, Vec<TokenStream>> = HashMap::new();
        for (s, t) in stores.iter().zip(&targets) {
            let v = f.operand(s.value);
            let w = match t {
                Ok(t) => quote!(#t = #v;),
                Err(i) => quote!(put(#i, #v);),
            };
            writes.entry(s.value).or_default().push(w);
        }
        let mut body_stmts = Vec::with_capacity(stmts.len() + stores.len());
        let bound = std::mem::take(&mut f.bound);
        debug_assert_eq!(bound.len(), stmts.len());
        let bound_ids: HashSet<Id> = bound.iter().flatten().copied().collect();
        let early: Vec<TokenStream> = stores
            .iter()
            .filter(|s| !bound_ids.contains(&s.value))
            .flat_map(|s| writes.remove(&s.value).unwrap_or_default())
            .collect();
        for (stmt, ids) in stmts.into_iter().zip(bound) {
            body_stmts.push(stmt);
            for id in ids {
                body_stmts.extend(writes.remove(&id).unwrap_or_default());
            }
        }
        let body = quote! {
            #(#unused)*
            #prologue
            #(#early)*
            #(#body_stmts)*
        };
        return Body {
            body,
            helpers: quote!(),
            chunked: false,
        };
    };
    debug_assert_eq!(nodes.len(), stmts.len());
    let slot = &split.slot;
    let ty = math.ty();
    let width = idx(slot.len().max(1));
    let mut helpers = Vec::new();
    let mut calls = Vec::new();
    let mut stmts = stmts.into_iter();
    for (c, ids) in split.nodes.iter().enumerate() {
        let name = format_ident!("{part}_chunk_{c}");
        let imports = split.reads[c].iter().map(|&id| {
            let n = &f.names[&id];
            let s = idx(slot[&id]);
            if g.is_bool(id) {
                quote!(let #n = w[#s] != 0.0;)
            } else {
                quote!(let #n = w[#s];)
            }
        });
        let body: Vec<TokenStream> = stmts.by_ref().take(ids.len()).collect();
        let exports = ids.iter().filter(|id| slot.contains_key(id)).map(|&id| {
            let n = &f.names[&id];
            let s = idx(slot[&id]);
            if g.is_bool(id) {
                quote!(w[#s] = if #n { 1.0 } else { 0.0 };)
            } else {
                quote!(w[#s] = #n;)
            }
        });
        let writes = split.stores[c].iter().map(|&k| {
            let v = f.operand(stores[k].value);
            match &targets[k] {
                Ok(t) => quote!(#t = #v;),
                Err(i) => quote!(vals[#i] = #v;),
            }
        });
        helpers.push(quote! {
            #[inline(never)]
            #[allow(unused_variables)]
            fn #name(t: #ty, x: &[#ty; N_STATES], u: &[#ty; N_INPUTS], p: &Params, w: &mut [#ty; #width], #out_params) {
                #(#imports)*
                #(#body)*
                #(#exports)*
                #(#writes)*
            }
        });
        calls.push(quote!(#name(t, x, u, p, &mut w, #outs);));
    }
    let body = quote! {
        #prologue
        let mut w: [#ty; #width] = [0.0; #width];
        #(#calls)*
    };
    Body {
        body,
        helpers: quote!(#(#helpers)*),
        chunked: true,
    }
}

fn idx(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

fn rhs_stores(m: &Model, roots: &[Id]) -> Vec<Store> {
    roots
        .iter()
        .zip(&m.states)
        .map(|(&v, s)| {
            let n = Ident::new(&s.name, Span::call_site());
            Store {
                target: Some(quote!(dx[state::#n])),
                value: v,
            }
        })
        .collect()
}

/// `y[i] = ..` of each output.
fn output_stores(roots: &[Id]) -> Vec<Store> {
    roots
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let i = idx(i);
            Store {
                target: Some(quote!(y[#i])),
                value: v,
            }
        })
        .collect()
}

/// `put(k, v)` of the `k`-th structural non-zero (see `rhs_and_jacobian_with`).
fn jac_stores(roots: &[Id]) -> Vec<Store> {
    roots
        .iter()
        .map(|&v| Store {
            target: None,
            value: v,
        })
        .collect()
}

/// Stores of a matrix's structural non-zeros into `name[i][j]`.
fn matrix_stores(name: &str, entries: &[(usize, usize, Id)], roots: &[Id]) -> Vec<Store> {
    let name = format_ident!("{}", name);
    entries
        .iter()
        .zip(roots)
        .map(|(&(i, j, _), &v)| {
            let (i, j) = (idx(i), idx(j));
            Store {
                target: Some(quote!(#name[#i][#j])),
                value: v,
            }
        })
        .collect()
}

/// `(row, column)` literals of a pattern.
fn pattern_of(entries: &[(usize, usize, Id)]) -> Vec<TokenStream> {
    entries
        .iter()
        .map(|&(i, j, _)| {
            let (i, j) = (idx(i), idx(j));
            quote!((#i, #j))
        })
        .collect()
}

/// `pub mod NAME { pub const var: usize = i; ... }`: indices by the spec's names.
fn index_module(module: &str, what: &str, array: &str, vars: &[Var]) -> TokenStream {
    let module = format_ident!("{}", module);
    let doc = format!(" The index of each {what} in `{array}`, by the spec's name.");
    let consts = vars.iter().enumerate().map(|(i, v)| {
        let name = Ident::new(&v.name, Span::call_site());
        let i = idx(i);
        let unit = unit_doc(&v.unit);
        let d = if v.doc.is_empty() {
            format!(" `{}`{unit}", v.name)
        } else {
            format!(" {}{unit}", doc_text(&v.doc))
        };
        quote!(#[doc = #d] pub const #name: usize = #i;)
    });
    quote! {
        #[doc = #doc]
        #[allow(non_upper_case_globals)]
        pub mod #module {
            #(#consts)*
        }
    }
}

/// A unit as the docs show it: ` \[N/m\]`, bracketed as the spec writes it but escaped,
/// since rustdoc would read `[m]` as a link to an item `m` (a broken link under
/// `-D warnings` in every crate that documents a generated module).
fn unit_doc(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" \\[{unit}\\]")
    }
}

/// A spec doc comment on one line, its brackets escaped for the same reason.
fn doc_text(doc: &str) -> String {
    doc.replace('\n', " ")
        .replace('[', "\\[")
        .replace(']', "\\]")
}

fn doc_list(title: &str, vars: &[Var], with_value: bool) -> String {
    if vars.is_empty() {
        return format!("{title}: none.\n");
    }
    let mut s = format!("{title}:\n\n");
    for (i, v) in vars.iter().enumerate() {
        let unit = unit_doc(&v.unit);
        let value = if with_value {
            format!(" = {:?}", v.value)
        } else {
            String::new()
        };
        let doc = if v.doc.is_empty() {
            String::new()
        } else {
            format!(": {}", doc_text(&v.doc))
        };
        s.push_str(&format!("{i}. `{}`{unit}{value}{doc}\n", v.name));
    }
    s
}

fn str_array(items: impl Iterator<Item = String>) -> TokenStream {
    let items: Vec<String> = items.collect();
    quote!([#(#items),*])
}

/// The items of the generated API for `m`, as tokens.
pub fn items(m: &Model, opts: &EmitOptions) -> TokenStream {
    items_with(m, opts, false)
}

/// The items of `m`; with `shared` the kernels and the CPU test are `use`d from
/// `crate::symdyn_kernels` instead of emitted.
fn items_with(m: &Model, opts: &EmitOptions, shared: bool) -> TokenStream {
    let math = Style {
        math: opts.math,
        float: opts.float,
        inline: opts.inline,
        lanes: opts.lanes,
        packs: opts.packs,
        wide: opts.wide,
    };
    let fty = math.ty();
    let (ns, ni, np, no) = (
        m.states.len(),
        m.inputs.len(),
        m.params.len(),
        m.outputs.len(),
    );
    let state_names = str_array(m.states.iter().map(|v| v.name.clone()));
    let state_units = str_array(m.states.iter().map(|v| v.unit.clone()));
    let input_names = str_array(m.inputs.iter().map(|v| v.name.clone()));
    let input_units = str_array(m.inputs.iter().map(|v| v.unit.clone()));
    let param_names = str_array(m.params.iter().map(|v| v.name.clone()));
    let param_units = str_array(m.params.iter().map(|v| v.unit.clone()));
    let output_names = str_array(m.outputs.iter().map(|v| v.name.clone()));
    let output_units = str_array(m.outputs.iter().map(|v| v.unit.clone()));
    let x0 = m.states.iter().map(|v| lit(v.value, math));
    let p0: Vec<TokenStream> = m.params.iter().map(|v| lit(v.value, math)).collect();
    let fields: Vec<Ident> = m
        .params
        .iter()
        .map(|v| Ident::new(&v.name, Span::call_site()))
        .collect();
    let field_docs = m.params.iter().map(|v| {
        let unit = unit_doc(&v.unit);
        let doc = if v.doc.is_empty() {
            v.name.clone()
        } else {
            doc_text(&v.doc)
        };
        format!(" {doc}{unit}; default {:?}.", v.value)
    });
    let idxs: Vec<Literal> = (0..np).map(idx).collect();
    let nnz = idx(m.jac.len());
    let (ns, ni, np_lit, no) = (idx(ns), idx(ni), idx(np), idx(no));
    let pattern = m.jac.iter().map(|&(i, j, _)| {
        let (i, j) = (idx(i), idx(j));
        quote!((#i, #j))
    });

    let zero_jac = quote!(*jac = [[0.0; N_STATES]; N_STATES];);
    let zero_b = quote!(*b = [[0.0; N_INPUTS]; N_STATES];);
    let (g, roots) = m.artifact(Artifact::Rhs);
    let rhs = body(
        m,
        g,
        math,
        opts.chunk,
        "rhs",
        quote!(),
        &rhs_stores(m, &roots),
        (quote!(dx: &mut [#fty; N_STATES]), quote!(dx)),
    );
    // The position rows of the rhs alone (the second stage of semi-implicit Euler): dead
    // code elimination leaves the kinematics. Without the wide copy, whose lane kernels
    // need its `W`.
    let args = quote!(t: #fty, x: &[#fty; N_STATES], u: &[#fty; N_INPUTS], p: &Params);
    let positions = (!m.positions.is_empty() && opts.emits(Function::Rhs)).then(|| {
        let pos_stores: Vec<Store> = rhs_stores(m, &roots)
            .into_iter()
            .enumerate()
            .filter(|(i, _)| m.positions.contains(i))
            .map(|(_, s)| s)
            .collect();
        let narrow = Style {
            wide: false,
            ..math
        };
        let b = body(
            m,
            g,
            narrow,
            opts.chunk,
            "position_rhs",
            quote!(),
            &pos_stores,
            (quote!(dx: &mut [#fty; N_STATES]), quote!(dx)),
        );
        let (helpers, code) = (b.helpers, b.body);
        let n = idx(m.positions.len());
        let list = m.positions.iter().map(|&i| idx(i));
        let levels = m.position_levels.iter().map(|&l| Literal::u8_unsuffixed(l));
        quote! {
            /// Number of states marked `#[position]`.
            pub const N_POSITIONS: usize = #n;
            /// The states marked `#[position]`: semi-implicit Euler advances them with the
            /// step's new velocities (`position_rhs`), every other state first.
            pub const POSITIONS: [usize; N_POSITIONS] = [#(#list),*];
            /// The stage of each of `POSITIONS` (1 for `#[position]`, K for
            /// `#[position(K)]`): a stage is advanced from the new values of the ones below.
            pub const POSITION_LEVELS: [u8; N_POSITIONS] = [#(#levels),*];
            #helpers
            /// The rows of `rhs` of the states in `POSITIONS` (the others untouched): the
            /// second stage of semi-implicit Euler, without the forces.
            pub fn position_rhs(#args, dx: &mut [#fty; N_STATES]) {
                #code
            }
        }
    });
    let (g, roots) = m.artifact(Artifact::InputJacobian);
    let ib_stores: Vec<Store> = m
        .input_jac
        .iter()
        .zip(&roots)
        .map(|(&(i, j, _), &v)| {
            let (i, j) = (idx(i), idx(j));
            Store {
                target: Some(quote!(b[#i][#j])),
                value: v,
            }
        })
        .collect();
    let ib = body(
        m,
        g,
        math,
        opts.chunk,
        "input_jacobian",
        zero_b,
        &ib_stores,
        (quote!(b: &mut [[#fty; N_INPUTS]; N_STATES]), quote!(b)),
    );
    let (g, roots) = m.artifact(Artifact::Outputs);
    let out_stores = output_stores(&roots);
    let out_prologue = if out_stores.is_empty() {
        quote!(let _ = y;)
    } else {
        quote!()
    };
    let out = body(
        m,
        g,
        math,
        opts.chunk,
        "outputs",
        out_prologue,
        &out_stores,
        (quote!(y: &mut [#fty; N_OUTPUTS]), quote!(y)),
    );
    // The four state-Jacobian functions share one body, generic over where a value goes
    // (`put(k, v)`: into `vals[k]`, or straight into the dense matrix): one computation,
    // emitted once, and inlined into each so the dense ones write in place and the
    // rhs-only work of the Jacobian-only ones is dead code.
    let (g, roots) = m.artifact(Artifact::RhsAndJacobian);
    let (r_dx, r_jac) = roots.split_at(m.rhs.len());
    let mut both = rhs_stores(m, r_dx);
    both.extend(jac_stores(r_jac));
    let put_prologue = if m.jac.is_empty() {
        quote!(let _ = &mut put;)
    } else {
        quote!()
    };
    let with = body(
        m,
        g,
        math,
        opts.chunk,
        "rhs_and_jacobian",
        quote!(),
        &both,
        (
            quote!(dx: &mut [#fty; N_STATES], vals: &mut [#fty; JAC_NNZ]),
            quote!(dx, vals),
        ),
    );
    // The fused body passes the wide copy's `W` on (see `wide` below).
    // With `W` the fused body is an `unsafe fn` (its contract: `W` only where AVX2 is
    // on), called from the bodies below, which carry the same contract.
    let (with_generic, with_w, with_unsafe) = if math.wide_lanes() {
        (quote!(<const W: bool>), quote!(::<W>), quote!(unsafe))
    } else {
        (quote!(), quote!(), quote!())
    };
    let to_vals = quote!(|k, v| vals[k] = v);
    let to_jac = quote! {
        |k, v| {
            let (i, j) = JAC_PATTERN[k];
            jac[i][j] = v;
        }
    };
    let scratch = quote!(let mut dx = [0.0; N_STATES];);
    let (jac_sparse_body, jac_body, both_sparse_body, both_body) = if with.chunked {
        // A chunked body is not generic: the chunks write `vals`, which the dense
        // functions scatter (row by row zero fill: no matrix-sized temporary).
        let zero_jac = quote! {
            for row in jac.iter_mut() {
                row.fill(0.0);
            }
        };
        let scatter = quote! {
            for (k, &(i, j)) in JAC_PATTERN.iter().enumerate() {
                jac[i][j] = vals[k];
            }
        };
        let vals = quote!(let mut vals = [0.0; JAC_NNZ];);
        (
            quote! {
                #scratch
                rhs_and_jacobian_chunks(t, x, u, p, &mut dx, vals);
            },
            quote! {
                #zero_jac
                #scratch
                #vals
                rhs_and_jacobian_chunks(t, x, u, p, &mut dx, &mut vals);
                #scatter
            },
            quote!(rhs_and_jacobian_chunks(t, x, u, p, dx, vals);),
            quote! {
                #zero_jac
                #vals
                rhs_and_jacobian_chunks(t, x, u, p, dx, &mut vals);
                #scatter
            },
        )
    } else {
        (
            quote! {
                #scratch
                #with_unsafe { rhs_and_jacobian_with #with_w (t, x, u, p, &mut dx, #to_vals) };
            },
            quote! {
                #zero_jac
                #scratch
                #with_unsafe { rhs_and_jacobian_with #with_w (t, x, u, p, &mut dx, #to_jac) };
            },
            quote!(#with_unsafe { rhs_and_jacobian_with #with_w (t, x, u, p, dx, #to_vals) };),
            quote! {
                #zero_jac
                #with_unsafe { rhs_and_jacobian_with #with_w (t, x, u, p, dx, #to_jac) };
            },
        )
    };

    let checks = m.params.iter().enumerate().filter_map(|(k, v)| {
        let b = v.bound?;
        let f = Ident::new(&v.name, Span::call_site());
        let (lo, hi) = (lit(b.lo, math), lit(b.hi, math));
        let above = if b.lo_closed {
            quote!(self.#f >= #lo)
        } else {
            quote!(self.#f > #lo)
        };
        let below = if b.hi_closed {
            quote!(self.#f <= #hi)
        } else {
            quote!(self.#f < #hi)
        };
        let (name, index) = (v.name.clone(), idx(k));
        let (lo_closed, hi_closed) = (b.lo_closed, b.hi_closed);
        Some(quote! {
            if !(#above && #below) {
                return Err(ParamError {
                    index: #index,
                    name: #name,
                    value: self.#f,
                    lo: #lo,
                    hi: #hi,
                    lo_closed: #lo_closed,
                    hi_closed: #hi_closed,
                });
            }
        })
    });
    let state_mod = index_module("state", "state", "x", &m.states);
    let input_mod = index_module("input", "input", "u", &m.inputs);
    let param_mod = index_module("param", "parameter", "Params::to_array", &m.params);
    let output_mod = index_module("output", "output", "y", &m.outputs);
    let input_nnz = idx(m.input_jac.len());
    let input_pattern = pattern_of(&m.input_jac);
    let output_nnz = idx(m.output_jac.len());
    let output_pattern = pattern_of(&m.output_jac);
    let output_input_nnz = idx(m.output_input_jac.len());
    let output_input_pattern = pattern_of(&m.output_input_jac);
    let (g, roots) = m.artifact(Artifact::OutputJacobian);
    let zero_c = quote!(*c = [[0.0; N_STATES]; N_OUTPUTS];);
    let c = body(
        m,
        g,
        math,
        opts.chunk,
        "output_jacobian",
        zero_c,
        &matrix_stores("c", &m.output_jac, &roots),
        (quote!(c: &mut [[#fty; N_STATES]; N_OUTPUTS]), quote!(c)),
    );
    let (g, roots) = m.artifact(Artifact::OutputInputJacobian);
    let zero_d = quote!(*d = [[0.0; N_INPUTS]; N_OUTPUTS];);
    let d = body(
        m,
        g,
        math,
        opts.chunk,
        "output_input_jacobian",
        zero_d,
        &matrix_stores("d", &m.output_input_jac, &roots),
        (quote!(d: &mut [[#fty; N_INPUTS]; N_OUTPUTS]), quote!(d)),
    );

    let param_nnz = idx(m.param_jac.len());
    let param_pattern = pattern_of(&m.param_jac);
    let output_param_nnz = idx(m.output_param_jac.len());
    let output_param_pattern = pattern_of(&m.output_param_jac);
    let (g, roots) = m.artifact(Artifact::ParamJacobian);
    let zero_s = quote!(*dfdp = [[0.0; N_PARAMS]; N_STATES];);
    let s = body(
        m,
        g,
        math,
        opts.chunk,
        "param_jacobian",
        zero_s,
        &matrix_stores("dfdp", &m.param_jac, &roots),
        (
            quote!(dfdp: &mut [[#fty; N_PARAMS]; N_STATES]),
            quote!(dfdp),
        ),
    );
    let (g, roots) = m.artifact(Artifact::OutputParamJacobian);
    let zero_e = quote!(*dydp = [[0.0; N_PARAMS]; N_OUTPUTS];);
    let e = body(
        m,
        g,
        math,
        opts.chunk,
        "output_param_jacobian",
        zero_e,
        &matrix_stores("dydp", &m.output_param_jac, &roots),
        (
            quote!(dydp: &mut [[#fty; N_PARAMS]; N_OUTPUTS]),
            quote!(dydp),
        ),
    );
    let param_consts = m.param_jacobians.then(|| {
        quote! {
        /// Number of structural non-zeros of the parameter Jacobian ∂dx/∂p.
        pub const PARAM_JAC_NNZ: usize = #param_nnz;
        /// `(state, parameter)` of each structural non-zero of ∂dx/∂p, row-major.
        pub const PARAM_JAC_PATTERN: [(usize, usize); PARAM_JAC_NNZ] = [#(#param_pattern),*];
        /// Number of structural non-zeros of ∂y/∂p.
        pub const OUTPUT_PARAM_JAC_NNZ: usize = #output_param_nnz;
        /// `(output, parameter)` of each structural non-zero of ∂y/∂p, row-major.
        pub const OUTPUT_PARAM_JAC_PATTERN: [(usize, usize); OUTPUT_PARAM_JAC_NNZ] =
            [#(#output_param_pattern),*];
            }
    });
    let (s_helpers, s_code) = (&s.helpers, &s.body);
    let (e_helpers, e_code) = (&e.helpers, &e.body);
    let (rhs_helpers, rhs_code) = (&rhs.helpers, &rhs.body);
    let (ib_helpers, ib_code) = (&ib.helpers, &ib.body);
    let (out_helpers, out_code) = (&out.helpers, &out.body);
    let (c_helpers, c_code) = (&c.helpers, &c.body);
    let (d_helpers, d_code) = (&d.helpers, &d.body);
    let args = quote!(t: #fty, x: &[#fty; N_STATES], u: &[#fty; N_INPUTS], p: &Params);
    // The body of a function with the wide copy (`EmitOptions::wide`): the body as an
    // inlined inner function, called from an AVX2 copy when the CPU has it.
    // With lane groups the body takes `const W: bool`, whether AVX2 is on where it runs
    // (its four-lane groups then use the AVX2 kernels): true in the AVX2 copy and in a
    // build with AVX2 on, false elsewhere.
    let wide = |chunked: bool, outs: TokenStream, pass: TokenStream, code: &TokenStream| {
        if !opts.wide || chunked || !dispatches(code) {
            return code.clone();
        }
        dispatch(math, &args, outs, pass, code)
    };
    // The Jacobian-only functions call their fused twins (`jacobian_sparse` ->
    // `rhs_and_jacobian_sparse`, `jacobian` -> `rhs_and_jacobian`) with a scratch `dx`:
    // the shared body is then instantiated twice (sparse and dense `put`), each plain and
    // AVX2, not four times; what it costs them is the rhs-only work (small beside the
    // Jacobian). A dense function that scattered the sparse one's values instead was
    // measured 20-35 % slower (the MF car's `rhs_and_jacobian`), so the dense body stays.
    let one_body = !with.chunked
        && opts.emits(Function::RhsAndJacobianSparse)
        && opts.emits(Function::RhsAndJacobian);
    let (jac_sparse_body, jac_body) = if one_body {
        (
            quote! {
                let mut dx = [0.0; N_STATES];
                rhs_and_jacobian_sparse(t, x, u, p, &mut dx, vals);
            },
            quote! {
                let mut dx = [0.0; N_STATES];
                rhs_and_jacobian(t, x, u, p, &mut dx, jac);
            },
        )
    } else {
        (jac_sparse_body, jac_body)
    };
    let with_chunked = with.chunked || one_body;
    let s_code = &wide(
        s.chunked,
        quote!(dfdp: &mut [[#fty; N_PARAMS]; N_STATES]),
        quote!(dfdp),
        s_code,
    );
    let e_code = &wide(
        e.chunked,
        quote!(dydp: &mut [[#fty; N_PARAMS]; N_OUTPUTS]),
        quote!(dydp),
        e_code,
    );
    let rhs_code = &wide(
        rhs.chunked,
        quote!(dx: &mut [#fty; N_STATES]),
        quote!(dx),
        rhs_code,
    );
    let ib_code = &wide(
        ib.chunked,
        quote!(b: &mut [[#fty; N_INPUTS]; N_STATES]),
        quote!(b),
        ib_code,
    );
    let out_code = &wide(
        out.chunked,
        quote!(y: &mut [#fty; N_OUTPUTS]),
        quote!(y),
        out_code,
    );
    let c_code = &wide(
        c.chunked,
        quote!(c: &mut [[#fty; N_STATES]; N_OUTPUTS]),
        quote!(c),
        c_code,
    );
    let d_code = &wide(
        d.chunked,
        quote!(d: &mut [[#fty; N_INPUTS]; N_OUTPUTS]),
        quote!(d),
        d_code,
    );
    let jac_dense = quote!(jac: &mut [[#fty; N_STATES]; N_STATES]);
    let jac_body = &wide(with_chunked, jac_dense.clone(), quote!(jac), &jac_body);
    let jac_sparse_body = &wide(
        with_chunked,
        quote!(vals: &mut [#fty; JAC_NNZ]),
        quote!(vals),
        &jac_sparse_body,
    );
    let both_body = &wide(
        with.chunked,
        quote!(dx: &mut [#fty; N_STATES], #jac_dense),
        quote!(dx, jac),
        &both_body,
    );
    let both_sparse_body = &wide(
        with.chunked,
        quote!(dx: &mut [#fty; N_STATES], vals: &mut [#fty; JAC_NNZ]),
        quote!(dx, vals),
        &both_sparse_body,
    );
    let (ensemble, ensemble_wide) = ensemble::items(m, opts, math);
    let any_wide =
        opts.wide && [&rhs, &ib, &out, &c, &d, &with].iter().any(|b| !b.chunked) || ensemble_wide;
    let detect = (any_wide && !shared).then(detect_items);
    let f_rhs = opts.emits(Function::Rhs).then(|| {
        quote! {
        #rhs_helpers
        /// Right-hand side: `dx[i]` = time derivative of state `i`.
        pub fn rhs(#args, dx: &mut [#fty; N_STATES]) {
            #rhs_code
        }
            }
    });
    let f_jacobian = opts.emits(Function::Jacobian).then(|| {
        quote! {
        /// State Jacobian, dense: `jac[i][j]` = ∂dx_i/∂x_j (structural zeros written as 0).
        pub fn jacobian(#args, jac: &mut [[#fty; N_STATES]; N_STATES]) {
            #jac_body
        }
            }
    });
    let f_jacobian_sparse = opts.emits(Function::JacobianSparse).then(|| {
        quote! {
        /// State Jacobian, sparse: `vals[k]` = ∂dx_i/∂x_j at `(i, j) = JAC_PATTERN[k]`.
        pub fn jacobian_sparse(#args, vals: &mut [#fty; JAC_NNZ]) {
            #jac_sparse_body
        }
            }
    });
    let f_input_jacobian = opts.emits(Function::InputJacobian).then(|| {
        quote! {
        #ib_helpers
        /// Input Jacobian: `b[i][j]` = ∂dx_i/∂u_j.
        pub fn input_jacobian(#args, b: &mut [[#fty; N_INPUTS]; N_STATES]) {
            #ib_code
        }
            }
    });
    // One evaluation for both, from the unsimplified graph (so the outputs share the
    // rhs's work): for loops that read outputs at every step.
    let f_rhs_and_outputs = opts.emits(Function::RhsAndOutputs).then(|| {
        let mut stores = rhs_stores(m, &m.rhs);
        stores.extend(output_stores(&m.output_ids));
        let narrow = Style {
            wide: false,
            ..math
        };
        let b = body(
            m,
            &m.graph,
            narrow,
            opts.chunk,
            "rhs_and_outputs",
            quote!(),
            &stores,
            (
                quote!(dx: &mut [#fty; N_STATES], y: &mut [#fty; N_OUTPUTS]),
                quote!(dx, y),
            ),
        );
        let (helpers, code) = (b.helpers, b.body);
        let unused = m.output_ids.is_empty().then(|| quote!(let _ = y;));
        quote! {
            #helpers
            /// `rhs` and `outputs` of one evaluation: `dx` and `y` as those two write them
            /// (from the unsimplified expressions, so they may differ in the last bits).
            pub fn rhs_and_outputs(#args, dx: &mut [#fty; N_STATES], y: &mut [#fty; N_OUTPUTS]) {
                #unused
                #code
            }
        }
    });
    let f_outputs = opts.emits(Function::Outputs).then(|| {
        quote! {
        #out_helpers
        /// Outputs: `y[i]` = output `i`.
        pub fn outputs(#args, y: &mut [#fty; N_OUTPUTS]) {
            #out_code
        }
            }
    });
    let jac_fns = [
        Function::Jacobian,
        Function::JacobianSparse,
        Function::RhsAndJacobian,
        Function::RhsAndJacobianSparse,
    ];
    let f_with = jac_fns.iter().any(|&f| opts.emits(f)).then(|| {
        let (helpers, code) = (&with.helpers, &with.body);
        let with_doc = math.wide_lanes().then(|| {
            quote! {
                ///
                /// # Safety
                ///
                /// `W` only where AVX and AVX2 are available (its lane groups then run
                /// the AVX2 kernels).
            }
        });
        if with.chunked {
            quote! {
            #helpers
            /// The body of the four state-Jacobian functions: `dx` and `vals`.
            fn rhs_and_jacobian_chunks(#args, dx: &mut [#fty; N_STATES], vals: &mut [#fty; JAC_NNZ]) {
                #code
            }
                }
        } else {
            quote! {
            /// The body of the four state-Jacobian functions: `dx` and `put(k, v)` of the
            /// `k`-th structural non-zero.
            #with_doc
            #[inline(always)]
            #with_unsafe fn rhs_and_jacobian_with #with_generic (#args, dx: &mut [#fty; N_STATES], mut put: impl FnMut(usize, #fty)) {
                #put_prologue
                #code
            }
                }
        }
    });
    let f_rhs_and_jacobian = opts.emits(Function::RhsAndJacobian).then(|| {
        quote! {
    /// `rhs` and `jacobian` in one pass, sharing their common work.
    pub fn rhs_and_jacobian(#args, dx: &mut [#fty; N_STATES], jac: &mut [[#fty; N_STATES]; N_STATES]) {
        #both_body
    }
        }
    });
    let f_rhs_and_jacobian_sparse = opts.emits(Function::RhsAndJacobianSparse).then(|| {
        quote! {
        /// `rhs` and `jacobian_sparse` in one pass, sharing their common work.
        pub fn rhs_and_jacobian_sparse(#args, dx: &mut [#fty; N_STATES], vals: &mut [#fty; JAC_NNZ]) {
            #both_sparse_body
        }
            }
    });
    let f_output_jacobian = opts.emits(Function::OutputJacobian).then(|| {
        quote! {
        #c_helpers
        /// Output Jacobian: `c[i][j]` = ∂y_i/∂x_j (the `C` of a linearisation).
        pub fn output_jacobian(#args, c: &mut [[#fty; N_STATES]; N_OUTPUTS]) {
            #c_code
        }
            }
    });
    let f_output_input_jacobian = opts.emits(Function::OutputInputJacobian).then(|| {
        quote! {
        #d_helpers
        /// Output input Jacobian: `d[i][j]` = ∂y_i/∂u_j (the `D` of a linearisation).
        pub fn output_input_jacobian(#args, d: &mut [[#fty; N_INPUTS]; N_OUTPUTS]) {
            #d_code
        }
            }
    });
    let f_param_jacobian = (m.param_jacobians && opts.emits(Function::ParamJacobian)).then(|| {
        quote! {
        #s_helpers
        /// Parameter Jacobian: `dfdp[i][j]` = ∂dx_i/∂p_j, `j` indexing `Params::to_array`
        /// (the forcing of the forward sensitivities).
        pub fn param_jacobian(#args, dfdp: &mut [[#fty; N_PARAMS]; N_STATES]) {
            #s_code
        }
            }
    });
    let f_output_param_jacobian = (m.param_jacobians && opts.emits(Function::OutputParamJacobian))
        .then(|| {
            quote! {
            #e_helpers
            /// Output parameter Jacobian: `dydp[i][j]` = ∂y_i/∂p_j, `j` indexing `Params::to_array`.
            pub fn output_param_jacobian(#args, dydp: &mut [[#fty; N_PARAMS]; N_OUTPUTS]) {
                #e_code
            }
                }
        });
    let kernels = if shared {
        (math.inline_f64() || any_wide).then(|| {
            quote! {
                #[allow(unused_imports)]
                use crate::symdyn_kernels::*;
            }
        })
    } else {
        math.inline_f64()
            .then(|| kernel_items(math.math, math.wide_lanes(), false))
    };
    let tables = table_items(m, math);
    quote! {
        #kernels
        #detect
        #tables
        #positions

        /// Number of states.
        pub const N_STATES: usize = #ns;
        /// Number of inputs.
        pub const N_INPUTS: usize = #ni;
        /// Number of parameters.
        pub const N_PARAMS: usize = #np_lit;
        /// Number of outputs.
        pub const N_OUTPUTS: usize = #no;
        /// State names, in the order of `x`.
        pub const STATE_NAMES: [&str; N_STATES] = #state_names;
        /// State units (empty when not annotated).
        pub const STATE_UNITS: [&str; N_STATES] = #state_units;
        /// Input names, in the order of `u`.
        pub const INPUT_NAMES: [&str; N_INPUTS] = #input_names;
        /// Input units.
        pub const INPUT_UNITS: [&str; N_INPUTS] = #input_units;
        /// Parameter names, in the order of `Params::to_array`.
        pub const PARAM_NAMES: [&str; N_PARAMS] = #param_names;
        /// Parameter units.
        pub const PARAM_UNITS: [&str; N_PARAMS] = #param_units;
        /// Output names, in the order of `y`.
        pub const OUTPUT_NAMES: [&str; N_OUTPUTS] = #output_names;
        /// Output units.
        pub const OUTPUT_UNITS: [&str; N_OUTPUTS] = #output_units;
        /// Initial state from the spec.
        pub const X0: [#fty; N_STATES] = [#(#x0),*];
        /// Default parameter values from the spec, in the order of `PARAM_NAMES`.
        pub const PARAM_DEFAULTS: [#fty; N_PARAMS] = [#(#p0),*];
        /// Number of structural non-zeros of the state Jacobian.
        pub const JAC_NNZ: usize = #nnz;
        /// `(row, column)` of each structural non-zero, row-major; the order of `vals`.
        pub const JAC_PATTERN: [(usize, usize); JAC_NNZ] = [#(#pattern),*];

        /// Runtime parameters.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params {
            #(#[doc = #field_docs] pub #fields: #fty,)*
        }

        impl Params {
            /// The spec's default values.
            pub const DEFAULT: Params = Params { #(#fields: #p0,)* };

            /// The values in the order of `PARAM_NAMES`.
            pub const fn to_array(&self) -> [#fty; N_PARAMS] {
                [#(self.#fields),*]
            }

            /// Parameters from values in the order of `PARAM_NAMES`.
            pub const fn from_array(a: &[#fty; N_PARAMS]) -> Self {
                let _ = a;
                Params { #(#fields: a[#idxs],)* }
            }
        }

        impl Default for Params {
            fn default() -> Self {
                Self::DEFAULT
            }
        }

        /// A parameter outside the bounds its spec declares (`param k = 1.0 in (0, inf);`).
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct ParamError {
            /// Its index in `PARAM_NAMES`.
            pub index: usize,
            /// Its name.
            pub name: &'static str,
            /// The value given.
            pub value: #fty,
            /// The lower bound.
            pub lo: #fty,
            /// The upper bound.
            pub hi: #fty,
            /// Whether the lower bound itself is allowed.
            pub lo_closed: bool,
            /// Whether the upper bound itself is allowed.
            pub hi_closed: bool,
        }

        impl core::fmt::Display for ParamError {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                write!(
                    f,
                    "parameter `{}` = {} is outside its bounds {}{}, {}{}",
                    self.name,
                    self.value,
                    if self.lo_closed { "[" } else { "(" },
                    self.lo,
                    self.hi,
                    if self.hi_closed { "]" } else { ")" }
                )
            }
        }

        impl Params {
            /// Checks every bounded parameter; the first one outside is the error (NaN is
            /// outside every bound).
            pub fn validate(&self) -> Result<(), ParamError> {
                #(#checks)*
                Ok(())
            }
        }

        #f_rhs

        #f_with
        #f_jacobian

        #f_jacobian_sparse

        #f_input_jacobian

        #f_outputs
        #f_rhs_and_outputs

        #f_rhs_and_jacobian

        #f_rhs_and_jacobian_sparse

        #state_mod
        #input_mod
        #param_mod
        #output_mod

        /// Number of structural non-zeros of the input Jacobian.
        pub const INPUT_JAC_NNZ: usize = #input_nnz;
        /// `(row, column)` of each structural non-zero of ∂dx/∂u, row-major.
        pub const INPUT_JAC_PATTERN: [(usize, usize); INPUT_JAC_NNZ] = [#(#input_pattern),*];
        /// Number of structural non-zeros of the output Jacobian ∂y/∂x.
        pub const OUTPUT_JAC_NNZ: usize = #output_nnz;
        /// `(output, state)` of each structural non-zero of ∂y/∂x, row-major.
        pub const OUTPUT_JAC_PATTERN: [(usize, usize); OUTPUT_JAC_NNZ] = [#(#output_pattern),*];
        /// Number of structural non-zeros of ∂y/∂u.
        pub const OUTPUT_INPUT_JAC_NNZ: usize = #output_input_nnz;
        /// `(output, input)` of each structural non-zero of ∂y/∂u, row-major.
        pub const OUTPUT_INPUT_JAC_PATTERN: [(usize, usize); OUTPUT_INPUT_JAC_NNZ] =
            [#(#output_input_pattern),*];

        #f_output_jacobian

        #f_output_input_jacobian

        #param_consts

        #f_param_jacobian

        #f_output_param_jacobian

        #ensemble
    }
}

/// Whether a body gains from the AVX2 copy: it has lane groups or packs (calls of the
/// lane kernels, or the wide copy's `W`). A body of plain scalar arithmetic would only
/// change its instruction encoding, so it gets no copy and no dispatch.
fn dispatches(code: &TokenStream) -> bool {
    code.clone().into_iter().any(|t| match t {
        proc_macro2::TokenTree::Ident(i) => {
            let s = i.to_string();
            s == "W"
                || (s.starts_with("symdyn_") && (s.ends_with("_wide") || s.ends_with("_lanes")))
        }
        proc_macro2::TokenTree::Group(g) => dispatches(&g.stream()),
        _ => false,
    })
}

/// The body of a function with the wide copy (`EmitOptions::wide`): the body as an
/// inlined inner function, called from an AVX2 copy when the CPU has it. `args` declares
/// `t, x, u, p`; `outs` the outputs, passed on as `pass`.
/// With lane groups the body takes `const W: bool`, whether AVX2 is on where it runs
/// (its four-lane groups then use the AVX2 kernels): true in the AVX2 copy and in a
/// build with AVX2 on, false elsewhere.
fn dispatch(
    math: Style,
    args: &TokenStream,
    outs: TokenStream,
    pass: TokenStream,
    code: &TokenStream,
) -> TokenStream {
    let (generic, on, off, unsafe_fn) = if math.wide_lanes() {
        (
            quote!(<const W: bool>),
            quote!(::<true>),
            quote!(::<{ cfg!(all(target_arch = "x86_64", target_feature = "avx2")) }>),
            quote!(unsafe),
        )
    } else {
        (quote!(), quote!(), quote!(), quote!())
    };
    // With `W` the body is an `unsafe fn` whose contract is "`W` only where AVX2 is
    // on": the AVX2 copy calls it with true, and the plain path with whether this
    // build enables AVX2 (`cfg!`), so neither call can break it. (Comments do not
    // survive `quote`; this is the SAFETY argument of both `unsafe` blocks.)
    let (body_on, body_off) = if math.wide_lanes() {
        (
            quote!(unsafe { symdyn_body #on (t, x, u, p, #pass) }),
            quote!(unsafe { symdyn_body #off (t, x, u, p, #pass) }),
        )
    } else {
        (
            quote!(symdyn_body #on (t, x, u, p, #pass)),
            quote!(symdyn_body #off (t, x, u, p, #pass)),
        )
    };
    quote! {
        #[inline(always)]
        #unsafe_fn fn symdyn_body #generic (#args, #outs) {
            #code
        }
        #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
        {
            #[target_feature(enable = "avx,avx2")]
            unsafe fn symdyn_avx2(#args, #outs) {
                #body_on
            }
            if symdyn_has_avx2() {
                // SAFETY: the CPU has AVX and AVX2 and the OS saves their registers
                // (`symdyn_has_avx2`).
                return unsafe { symdyn_avx2(t, x, u, p, #pass) };
            }
        }
        #body_off
    }
}

fn module_doc(m: &Model) -> String {
    let mut s = String::new();
    if !m.doc.is_empty() {
        s.push_str(&m.doc.replace('[', "\\[").replace(']', "\\]"));
        s.push_str("\n\n");
    }
    s.push_str(&format!(
        "Generated by symdyn from `{}`: do not edit; edit the spec and rebuild.\n\n",
        m.spec_name
    ));
    s.push_str(&doc_list("States (`x`)", &m.states, true));
    s.push('\n');
    s.push_str(&doc_list("Inputs (`u`)", &m.inputs, false));
    s.push('\n');
    s.push_str(&doc_list("Parameters (`Params`)", &m.params, true));
    s.push('\n');
    s.push_str(&doc_list("Outputs (`y`)", &m.outputs, false));
    s
}

fn inner_attrs(m: &Model) -> TokenStream {
    let doc = module_doc(m);
    let lines = doc.lines().map(|l| format!(" {l}"));
    quote! {
        #(#![doc = #lines])*
        // Generated straight-line code: names follow the spec, and lints about style of
        // machine-written arithmetic do not apply.
        #![allow(non_snake_case, unused_parens, clippy::all)]
    }
}

fn format(ts: TokenStream) -> String {
    let file: syn::File = syn::parse2(ts).expect("emitted tokens form a valid Rust file");
    prettyplease::unparse(&file)
}

/// A standalone file: the items at top level, ready for `#[path = "OUT.rs"] mod NAME;`.
pub fn standalone(m: &Model, opts: &EmitOptions) -> String {
    let attrs = inner_attrs(m);
    let items = items(m, opts);
    format(quote! { #attrs #items })
}

/// The items wrapped in `pub mod NAME { ... }`, for the `symdyn-models` crate.
pub fn module(m: &Model, opts: &EmitOptions) -> String {
    module_named(m, opts, &m.name)
}

/// The items wrapped in `pub mod <name> { ... }` (`name` a Rust identifier), for a
/// build script's `include!`: an included file may not carry inner attributes of its
/// own, a module may.
pub fn module_named(m: &Model, opts: &EmitOptions, name: &str) -> String {
    let attrs = inner_attrs(m);
    let items = items(m, opts);
    let name = Ident::new(name, Span::call_site());
    format(quote! { pub mod #name { #attrs #items } })
}

/// The f64 kernels (`emit/kernels.rs`, with `wide` also `emit/kernels_avx2.rs`) and the
/// far range of sin and cos; `public` makes them `pub(crate)`, for a shared module.
fn kernel_items(math: Math, wide: bool, public: bool) -> TokenStream {
    let file: syn::File =
        syn::parse_str(include_str!("kernels.rs")).expect("the kernels are valid Rust");
    let mut items = file.items;
    if wide {
        let w: syn::File = syn::parse_str(include_str!("kernels_avx2.rs"))
            .expect("the AVX2 kernels are valid Rust");
        items.extend(w.items);
    }
    if public {
        let vis: syn::Visibility = syn::parse_quote!(pub(crate));
        for it in &mut items {
            match it {
                syn::Item::Fn(f) => f.vis = vis.clone(),
                syn::Item::Const(c) => c.vis = vis.clone(),
                syn::Item::Static(c) => c.vis = vis.clone(),
                _ => {}
            }
        }
    }
    // The far range of sin and cos: the platform's functions, as in call maths.
    let (sin, cos) = match math {
        Math::Std => (quote!(f64::sin(x)), quote!(f64::cos(x))),
        Math::Libm => (quote!(libm::sin(x)), quote!(libm::cos(x))),
    };
    let vis = if public { quote!(pub(crate)) } else { quote!() };
    quote! {
        #(#[allow(dead_code)] #items)*
        #[allow(dead_code)]
        #[cold]
        #vis fn symdyn_sin_far(x: f64) -> f64 { #sin }
        #[allow(dead_code)]
        #[cold]
        #vis fn symdyn_cos_far(x: f64) -> f64 { #cos }
    }
}

/// The CPU test of the wide copies: `symdyn_has_avx2`.
fn detect_items() -> TokenStream {
    quote! {
        #[allow(dead_code)]
        /// Whether this CPU has AVX and AVX2 and the OS saves their registers: CPUID
        /// once, then one relaxed load per call.
        #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
        #[inline]
        fn symdyn_has_avx2() -> bool {
            use core::sync::atomic::{AtomicU8, Ordering};
            // 0: not asked yet, 1: no, 2: yes.
            static HAS: AtomicU8 = AtomicU8::new(0);
            match HAS.load(Ordering::Relaxed) {
                0 => {
                    let has = symdyn_cpuid_avx2();
                    HAS.store(if has { 2 } else { 1 }, Ordering::Relaxed);
                    has
                }
                v => v == 2,
            }
        }
        /// CPUID leaf 1 (AVX, OSXSAVE), XCR0 (XMM and YMM state saved), leaf 7 (AVX2).
        #[allow(dead_code)]
        #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
        #[cold]
        #[allow(unused_unsafe)]
        fn symdyn_cpuid_avx2() -> bool {
            use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
            // SAFETY: CPUID exists on every x86-64 CPU.
            let leaf1 = unsafe { __cpuid(1) };
            let (osxsave, avx) = (leaf1.ecx & (1 << 27) != 0, leaf1.ecx & (1 << 28) != 0);
            if !(osxsave && avx) {
                return false;
            }
            // SAFETY: OSXSAVE set means XGETBV exists and is enabled.
            let xcr0 = unsafe { _xgetbv(0) };
            // SAFETY: CPUID exists on every x86-64 CPU.
            let max = unsafe { __cpuid(0) }.eax;
            // SAFETY: leaf 7 exists when the largest leaf is at least 7.
            xcr0 & 6 == 6 && max >= 7 && unsafe { __cpuid_count(7, 0) }.ebx & (1 << 5) != 0
        }
    }
}

/// The kernels and the CPU test as one `pub mod symdyn_kernels`, for a crate whose model
/// modules come from [`module_sharing_kernels`].
pub fn shared_kernels(opts: &EmitOptions) -> String {
    let kernels = kernel_items(opts.math, opts.wide && opts.lanes, true);
    let detect = detect_items();
    // `pub(crate)` for the CPU test too.
    let detect = syn::parse2::<syn::File>(detect).expect("the CPU test is valid Rust");
    let vis: syn::Visibility = syn::parse_quote!(pub(crate));
    let items = detect.items.into_iter().map(|mut it| {
        if let syn::Item::Fn(f) = &mut it {
            f.vis = vis.clone();
        }
        it
    });
    format(quote! {
        /// symdyn's maths kernels and CPU test, once for every model module of the crate.
        #[allow(clippy::all, unused_unsafe)]
        pub mod symdyn_kernels {
            #kernels
            #(#[allow(dead_code)] #items)*
        }
    })
}

/// [`module`] with the kernels and the CPU test taken from `crate::symdyn_kernels`, and
/// every large function in a private submodule of its own (re-exported under its name):
/// rustc's incremental build keeps a module's items in one codegen unit, so a changed
/// default (`impl Default for Params`) then re-optimises the few small items beside it,
/// not the bodies.
pub fn module_sharing_kernels(m: &Model, opts: &EmitOptions) -> String {
    let attrs = inner_attrs(m);
    let items = items_with(m, opts, true);
    let file: syn::File = syn::parse2(items).expect("emitted items form a valid Rust file");
    let mut kept = Vec::new();
    for it in file.items {
        match it {
            syn::Item::Fn(mut f) if f.block.stmts.len() > 1 && token_len(&f) > 4000 => {
                let fname = f.sig.ident.clone();
                let sub = format_ident!("symdyn_f_{}", fname);
                let public = matches!(f.vis, syn::Visibility::Public(_));
                if !public {
                    f.vis = syn::parse_quote!(pub(super));
                }
                let reexport = if public {
                    quote!(pub use #sub::#fname;)
                } else {
                    quote!(use #sub::#fname;)
                };
                kept.push(quote! {
                    mod #sub {
                        #[allow(unused_imports)]
                        use super::*;
                        #f
                    }
                    #reexport
                });
            }
            other => kept.push(quote!(#other)),
        }
    }
    let name = Ident::new(&m.name, Span::call_site());
    format(quote! { pub mod #name { #attrs #(#kept)* } })
}

/// The number of tokens of a function: its size in the emitted code.
fn token_len(f: &syn::ItemFn) -> usize {
    fn count(ts: TokenStream) -> usize {
        ts.into_iter()
            .map(|t| match t {
                proc_macro2::TokenTree::Group(g) => 1 + count(g.stream()),
                _ => 1,
            })
            .sum()
    }
    count(quote!(#f))
}
