//! Ensemble functions (`EmitOptions::ensemble`): the module `lanes` of a generated
//! model, whose `rhs`, `outputs`, `rhs_and_jacobian` and `rhs_and_jacobian_sparse`
//! evaluate `LANES` independent points in one call.
//!
//! Layout: structure of arrays. `x[i]` is state `i` in every lane, `[f64; LANES]`; the
//! parameters are one `Params` per lane. Every temporary is an array over the lanes and
//! every operation is written out lane by lane (`[a[0] * b[0], a[1] * b[1], ..]`), which
//! LLVM's SLP vectorizer packs into one vector operation; a maths kernel is called once
//! on the whole array (`symdyn_sin_lanes`; in the wide copy the AVX2 kernels). Each lane
//! computes exactly the scalar function's operations in the scalar function's order
//! (no fused multiply-add, the same kernels), so its bits are the scalar function's.
//!
//! A select is a blend: both arms are computed in every lane and each lane keeps its own
//! arm. The `if` contract still holds: a value computed only for an arm feeds nothing
//! but that arm's select (the scalar blocks compute exactly these nodes inside the
//! branch, `unconditional`), so an untaken arm's NaN is dropped at the select and never
//! reaches a result.
//!
//! A body the scalar emission chunks (more than 4,000 statements) is not written out a
//! second time: its lane function calls the scalar function lane by lane.

use std::collections::{HashMap, HashSet};

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::{
    dispatch, idx, jac_stores, lit, output_stores, reads, rhs_stores, unconditional, Chunks, Fun,
    Store, Style, INLINE,
};
use crate::emit::lanes::{kernel_of, WIDE};
use crate::emit::{EmitOptions, Float};
use crate::ir::{Graph, Id, Node};
use crate::{Artifact, Function, Model};

/// Points per call: one AVX2 register of the float type.
pub(super) fn lanes_of(float: Float) -> usize {
    match float {
        Float::F64 => 4,
        Float::F32 => 8,
    }
}

impl Fun<'_> {
    /// An operand in lane `l` (what `Fun::operand` gives in an ensemble body).
    pub(super) fn lane_operand(&self, id: Id, l: Literal) -> TokenStream {
        match self.g.node(id) {
            Node::Const(b) => lit(f64::from_bits(b), self.math),
            Node::Bool(b) => quote!(#b),
            Node::Arg(_) => lit(f64::NAN, self.math),
            Node::Time => quote!(t[#l]),
            Node::State(i) => {
                let n = format_ident!("{}", self.m.states[i as usize].name);
                quote!(x[state::#n][#l])
            }
            Node::Input(i) => {
                let n = format_ident!("{}", self.m.inputs[i as usize].name);
                quote!(u[input::#n][#l])
            }
            Node::Param(i) => {
                let f = format_ident!("{}", self.m.params[i as usize].name);
                quote!(p[#l].#f)
            }
            _ => {
                let n = &self.names[&id];
                quote!(#n[#l])
            }
        }
    }

    /// The value of `id` in every lane, as an array expression.
    fn lane_array(&self, id: Id, width: usize) -> TokenStream {
        match self.g.node(id) {
            Node::Time => quote!(*t),
            Node::State(i) => {
                let n = format_ident!("{}", self.m.states[i as usize].name);
                quote!(x[state::#n])
            }
            Node::Input(i) => {
                let n = format_ident!("{}", self.m.inputs[i as usize].name);
                quote!(u[input::#n])
            }
            Node::Const(_) | Node::Bool(_) | Node::Arg(_) | Node::Param(_) => {
                let each = (0..width).map(|l| self.lane_operand(id, idx(l)));
                quote!([#(#each),*])
            }
            _ => {
                let n = &self.names[&id];
                quote!(#n)
            }
        }
    }

    /// The statement binding node `id` (not a leaf) in every lane.
    fn lane_stmt(&mut self, id: Id, width: usize) -> TokenStream {
        let value = match (self.g.node(id), kernel_of(self.g, id)) {
            (Node::Select(c, a, b), _) => {
                let each = (0..width).map(|l| {
                    let l = idx(l);
                    let (c, a, b) = (
                        self.lane_operand(c, l.clone()),
                        self.lane_operand(a, l.clone()),
                        self.lane_operand(b, l),
                    );
                    quote!(if #c { #a } else { #b })
                });
                quote!([#(#each),*])
            }
            // The kernels with an AVX2 form run on the whole array; the others
            // (atan2, tanh, ln) lane by lane through their scalar kernels, which inline,
            // where their lane forms' closures stay out of line (an SSE call per lane
            // from AVX2 code).
            (node, Some(k))
                if self.math.inline_f64() && INLINE.contains(&k) && WIDE.contains(&k) =>
            {
                let args: Vec<TokenStream> =
                    node.children().map(|c| self.lane_array(c, width)).collect();
                if self.math.wide_lanes() && width == 4 {
                    let f = format_ident!("symdyn_{}_wide", k);
                    quote!(unsafe { #f::<W>(#(#args),*) })
                } else {
                    let f = format_ident!("symdyn_{}_lanes", k);
                    quote!(#f(#(#args),*))
                }
            }
            _ => {
                let each: Vec<TokenStream> = (0..width)
                    .map(|l| {
                        self.lane = Some(l);
                        let e = self.expr(id);
                        self.lane = None;
                        e
                    })
                    .collect();
                quote!([#(#each),*])
            }
        };
        let n = self.fresh(id);
        quote!(let #n = #value;)
    }
}

/// Whether a node is read in place (no statement of its own).
fn is_leaf(g: &Graph, id: Id) -> bool {
    matches!(
        g.node(id),
        Node::Const(_)
            | Node::Bool(_)
            | Node::Arg(_)
            | Node::Time
            | Node::State(_)
            | Node::Input(_)
            | Node::Param(_)
    )
}

/// The statements of an ensemble body evaluating `stores` in every lane, each store
/// right after its value; `None` when the scalar emission chunks this body.
fn lane_body(
    m: &Model,
    g: &Graph,
    math: Style,
    chunk: Option<usize>,
    stores: &[Store],
) -> Option<TokenStream> {
    let roots: Vec<Id> = stores.iter().map(|s| s.value).collect();
    let top = unconditional(g, &roots, &HashSet::new());
    if Chunks::split(g, &top, &roots, chunk).is_some() {
        return None;
    }
    let width = lanes_of(math.float);
    let mut f = Fun::new(m, g, math);
    // Where each value goes: an lvalue, or the index of a `put`.
    let mut writes: HashMap<Id, Vec<Result<TokenStream, Literal>>> = HashMap::new();
    let mut early = Vec::new();
    let mut k = 0;
    for s in stores {
        let w = match &s.target {
            Some(t) => Ok(t.clone()),
            None => {
                k += 1;
                Err(idx(k - 1))
            }
        };
        writes.entry(s.value).or_default().push(w);
    }
    let fill = |f: &Fun, id: Id, ws: Vec<Result<TokenStream, Literal>>| {
        let v = f.lane_array(id, width);
        ws.into_iter()
            .map(|w| match w {
                Ok(t) => quote!(#t = #v;),
                Err(i) => quote!(put(#i, #v);),
            })
            .collect::<Vec<_>>()
    };
    for s in stores {
        if is_leaf(g, s.value) {
            if let Some(ws) = writes.remove(&s.value) {
                early.extend(fill(&f, s.value, ws));
            }
        }
    }
    let mut stmts = Vec::new();
    for id in g.reachable(&roots) {
        if is_leaf(g, id) {
            continue;
        }
        stmts.push(f.lane_stmt(id, width));
        if let Some(ws) = writes.remove(&id) {
            stmts.extend(fill(&f, id, ws));
        }
    }
    let unused = ["t", "x", "u", "p"]
        .iter()
        .zip(reads(g, &roots))
        .filter(|(_, r)| !r)
        .map(|(n, _)| {
            let n = format_ident!("{}", n);
            quote!(let _ = #n;)
        });
    Some(quote! {
        #(#unused)*
        #(#early)*
        #(#stmts)*
    })
}

/// The module `lanes` of `m` (empty unless `opts.ensemble`), and whether any of its
/// functions has the wide copy (which calls the parent's `symdyn_has_avx2`).
pub(super) fn items(m: &Model, opts: &EmitOptions, math: Style) -> (TokenStream, bool) {
    if !opts.ensemble {
        return (quote!(), false);
    }
    let fty = math.ty();
    let width = lanes_of(math.float);
    let w = idx(width);
    let args = quote! {
        t: &[#fty; LANES],
        x: &[[#fty; LANES]; N_STATES],
        u: &[[#fty; LANES]; N_INPUTS],
        p: &[Params; LANES]
    };
    let mut any_wide = false;
    let mut wrap = |outs: TokenStream, pass: TokenStream, code: TokenStream| {
        if opts.wide {
            any_wide = true;
            dispatch(math, &args, outs, pass, &code)
        } else {
            code
        }
    };
    // One lane at a time through the scalar function: `$call` with `xl`, `ul`, `p[l]`.
    let per_lane = |outs: TokenStream, call: TokenStream, back: TokenStream| {
        quote! {
            for l in 0..LANES {
                let xl: [#fty; N_STATES] = core::array::from_fn(|i| x[i][l]);
                let ul: [#fty; N_INPUTS] = core::array::from_fn(|i| u[i][l]);
                #outs
                #call;
                #back
            }
        }
    };

    let f_rhs = opts.emits(Function::Rhs).then(|| {
        let (g, roots) = m.artifact(Artifact::Rhs);
        let outs = quote!(dx: &mut [[#fty; LANES]; N_STATES]);
        let code = match lane_body(m, g, math, opts.chunk, &rhs_stores(m, &roots)) {
            Some(b) => wrap(outs.clone(), quote!(dx), b),
            None => per_lane(
                quote!(let mut d = [0.0; N_STATES];),
                quote!(super::rhs(t[l], &xl, &ul, &p[l], &mut d)),
                quote!(for i in 0..N_STATES {
                    dx[i][l] = d[i];
                }),
            ),
        };
        quote! {
            /// Right-hand side in every lane: `dx[i][l]` = time derivative of state `i` at
            /// lane `l`'s point; each lane has `super::rhs`'s bits.
            pub fn rhs(#args, #outs) {
                #code
            }
        }
    });

    let f_outputs = opts.emits(Function::Outputs).then(|| {
        let (g, roots) = m.artifact(Artifact::Outputs);
        let stores = output_stores(&roots);
        let outs = quote!(y: &mut [[#fty; LANES]; N_OUTPUTS]);
        let code = if stores.is_empty() {
            quote!(let _ = (t, x, u, p, y);)
        } else {
            match lane_body(m, g, math, opts.chunk, &stores) {
                Some(b) => wrap(outs.clone(), quote!(y), b),
                None => per_lane(
                    quote!(let mut o = [0.0; N_OUTPUTS];),
                    quote!(super::outputs(t[l], &xl, &ul, &p[l], &mut o)),
                    quote!(for i in 0..N_OUTPUTS {
                        y[i][l] = o[i];
                    }),
                ),
            }
        };
        quote! {
            /// Outputs in every lane: `y[i][l]` = output `i` at lane `l`'s point.
            pub fn outputs(#args, #outs) {
                #code
            }
        }
    });

    let sparse = opts.emits(Function::RhsAndJacobianSparse);
    let dense = opts.emits(Function::RhsAndJacobian);
    let mut f_jac = quote!();
    if sparse || dense {
        let (g, roots) = m.artifact(Artifact::RhsAndJacobian);
        let (r_dx, r_jac) = roots.split_at(m.rhs.len());
        let mut both = rhs_stores(m, r_dx);
        both.extend(jac_stores(r_jac));
        let dx_out = quote!(dx: &mut [[#fty; LANES]; N_STATES]);
        let vals_out = quote!(vals: &mut [[#fty; LANES]; JAC_NNZ]);
        let jac_out = quote!(jac: &mut [[[#fty; LANES]; N_STATES]; N_STATES]);
        let zero_jac = quote!(*jac = [[[0.0; LANES]; N_STATES]; N_STATES];);
        let (sparse_code, dense_code, with) = match lane_body(m, g, math, opts.chunk, &both) {
            Some(b) => {
                let wl = math.wide_lanes();
                let (generic, w_arg, unsafe_kw) = if wl {
                    (quote!(<const W: bool>), quote!(::<W>), quote!(unsafe))
                } else {
                    (quote!(), quote!(), quote!())
                };
                let put_prologue = m.jac.is_empty().then(|| quote!(let _ = &mut put;));
                let doc = wl.then(|| {
                    quote! {
                        ///
                        /// # Safety
                        ///
                        /// `W` only where AVX and AVX2 are available.
                    }
                });
                let with = quote! {
                    /// The body of both Jacobian functions: `dx` and `put(k, v)` of the
                    /// `k`-th structural non-zero in every lane.
                    #doc
                    #[inline(always)]
                    #unsafe_kw fn rhs_and_jacobian_with #generic (#args, #dx_out, mut put: impl FnMut(usize, [#fty; LANES])) {
                        #put_prologue
                        #b
                    }
                };
                let s = wrap(
                    quote!(#dx_out, #vals_out),
                    quote!(dx, vals),
                    quote!(#unsafe_kw { rhs_and_jacobian_with #w_arg (t, x, u, p, dx, |k, v| vals[k] = v) };),
                );
                let d = wrap(
                    quote!(#dx_out, #jac_out),
                    quote!(dx, jac),
                    quote! {
                        #zero_jac
                        #unsafe_kw {
                            rhs_and_jacobian_with #w_arg (t, x, u, p, dx, |k, v| {
                                let (i, j) = JAC_PATTERN[k];
                                jac[i][j] = v;
                            })
                        };
                    },
                );
                (s, d, with)
            }
            None => (
                per_lane(
                    quote!(let (mut d, mut v) = ([0.0; N_STATES], [0.0; JAC_NNZ]);),
                    quote!(super::rhs_and_jacobian_sparse(
                        t[l], &xl, &ul, &p[l], &mut d, &mut v
                    )),
                    quote! {
                        for i in 0..N_STATES { dx[i][l] = d[i]; }
                        for k in 0..JAC_NNZ { vals[k][l] = v[k]; }
                    },
                ),
                per_lane(
                    quote!(let (mut d, mut jl) = ([0.0; N_STATES], [[0.0; N_STATES]; N_STATES]);),
                    quote!(super::rhs_and_jacobian(
                        t[l], &xl, &ul, &p[l], &mut d, &mut jl
                    )),
                    quote! {
                        for i in 0..N_STATES {
                            dx[i][l] = d[i];
                            for j in 0..N_STATES { jac[i][j][l] = jl[i][j]; }
                        }
                    },
                ),
                quote!(),
            ),
        };
        let s = sparse.then(|| {
            quote! {
                /// `rhs` and the sparse state Jacobian in every lane: `vals[k][l]` =
                /// ∂dx_i/∂x_j at lane `l`, `(i, j) = JAC_PATTERN[k]`.
                pub fn rhs_and_jacobian_sparse(#args, #dx_out, #vals_out) {
                    #sparse_code
                }
            }
        });
        let d = dense.then(|| {
            quote! {
                /// `rhs` and the dense state Jacobian in every lane: `jac[i][j][l]` =
                /// ∂dx_i/∂x_j at lane `l` (structural zeros written as 0).
                pub fn rhs_and_jacobian(#args, #dx_out, #jac_out) {
                    #dense_code
                }
            }
        });
        f_jac = quote!(#with #s #d);
    }
    let doc = format!(
        " The ensemble functions: {width} independent points per call, structure of \
         arrays (`x[i][l]` is state `i` of lane `l`), one `Params` per lane; each lane \
         has the bits of the scalar function of the same name."
    );
    let items = quote! {
        #[doc = #doc]
        pub mod lanes {
            #[allow(unused_imports)]
            use super::*;
            /// Points per call.
            pub const LANES: usize = #w;
            #f_rhs
            #f_outputs
            #f_jac
        }
    };
    (items, any_wide)
}
