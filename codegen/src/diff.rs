//! Symbolic differentiation on the DAG.
//!
//! [`jacobian`] builds every Jacobian of a model, by vertex elimination. [`derivative`]
//! is forward mode, one column at a time: the reference the elimination is tested
//! against, and the rule it keeps at selects. Either way an entry is absent when it is
//! structurally zero (the root does not depend on the leaf, or the entry folds to the
//! constant 0), so the sparsity pattern of a Jacobian is known at codegen time.
//!
//! Choices at kinks and branches (the derivative of the branch that the value takes):
//! - `if c { a } else { b }`: `if c { a' } else { b' }`; only the taken branch is evaluated,
//!   so a NaN in the other branch never leaks.
//! - `abs(x)` is `if x >= 0 { x } else { -x }`: `abs'(0) = +1`.
//! - `max(a, b)` and `min(a, b)` take the derivative of the operand their value is
//!   (`if f == a { a' } else { b' }`): at a tie the first operand's, and with one NaN
//!   operand the other one's, as IEEE maxNum/minNum return it; `clamp(x, lo, hi) =
//!   min(max(x, lo), hi)` therefore has derivative 1 at both bounds.
//! - `signum(x)` has derivative 0 everywhere (the Dirac at 0 is dropped).
//! - a table's derivative is its interpolant's: the slope of the segment the value lies
//!   in (`x[i] <= x < x[i+1]`), 0 beyond the ends; the slope itself has derivative 0.
//!
//! The rule of each operation is its row in [`crate::builtins`]; this file walks the DAG.

use crate::ir::{Graph, Id, Node, Op2};
use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap};

/// Derivatives of `roots` with respect to the leaf `var` (a `Node::State`, `Node::Input` or `Node::Param`).
pub fn derivative(g: &mut Graph, roots: &[Id], var: Node) -> Vec<Option<Id>> {
    let order = g.reachable(roots);
    let mut d: Vec<Option<Id>> = vec![None; g.len()];
    for id in order {
        let n = g.node(id);
        let v = rule(g, id, n, var, &d);
        let v = v.filter(|&v| !g.is_zero(v));
        d[id.idx()] = v;
    }
    roots.iter().map(|r| d[r.idx()]).collect()
}

fn rule(g: &mut Graph, f: Id, n: Node, var: Node, d: &[Option<Id>]) -> Option<Id> {
    let dd = |id: Id| d[id.idx()];
    match n {
        Node::State(_) | Node::Input(_) | Node::Param(_) => (n == var).then(|| g.constant(1.0)),
        Node::Const(_) | Node::Bool(_) | Node::Time | Node::Arg(_) => None,
        Node::Un(op, a) => {
            let da = dd(a)?;
            let rule = op.row().deriv?;
            Some(rule(g, f, a, da))
        }
        Node::Table(k, a) => {
            let da = dd(a)?;
            let s = g.table_slope(k, a);
            Some(g.mul(s, da))
        }
        // Piecewise constant: the jumps at breakpoints are dropped, as signum's is.
        Node::TableSlope(..) => None,
        Node::Powi(a, k) => {
            let da = dd(a)?;
            if k == 0 {
                return None;
            }
            let p = g.powi(a, k - 1);
            let kc = g.constant(f64::from(k));
            let m = g.mul(kc, p);
            Some(g.mul(m, da))
        }
        Node::Select(c, a, b) => {
            let (da, db) = (dd(a), dd(b));
            if da.is_none() && db.is_none() {
                return None;
            }
            let zero = g.constant(0.0);
            Some(g.select(c, da.unwrap_or(zero), db.unwrap_or(zero)))
        }
        Node::Bin(op, a, b) => {
            if op.is_bool() {
                return None;
            }
            let (da, db) = (dd(a), dd(b));
            if da.is_none() && db.is_none() {
                return None;
            }
            Some(bin_rule(g, f, op, a, b, da, db))
        }
    }
}

fn bin_rule(g: &mut Graph, f: Id, op: Op2, a: Id, b: Id, da: Option<Id>, db: Option<Id>) -> Id {
    // Made before the rule, whether it needs it or not: node ids (hence the emitted
    // bytes) depend on creation order.
    let zero = g.constant(0.0);
    match op.row().deriv {
        Some(rule) => rule(g, f, a, b, da, db, zero),
        None => zero,
    }
}

/// The Jacobian of `roots` with respect to the leaves `leaf(0) .. leaf(n)`, as
/// `(row, column, node)` for the entries that are not structurally zero, sorted.
///
/// Vertex elimination (Griewank & Walther, *Evaluating Derivatives*, ch. 9) on the
/// linearised DAG, in Markowitz order with ties to the latest vertex: a chain of `k`
/// operations that depends on `m` leaves costs `k + m` multiplications here, `k * m` in
/// forward mode.
///
/// A select (`if`, `min`, `max`) is a barrier. Elimination multiplies partials along
/// every path, and a path through the untaken arm would carry that arm's NaN or inf
/// into the sum (`max(sqrt(x), 1)` at `x = 0`: `0 * inf`). So the operands of a select
/// get their full rows, the select's row is `if c { da } else { db }` per column, as in
/// [`derivative`], and the select is a leaf of what lies above it.
///
/// Two paths whose partials cancel exactly (`t - t`) leave no edge. Forward mode keeps
/// such a `da - da` (NaN where `da` is), so elimination's pattern can be sparser: in
/// vehicle14's state Jacobian it drops the 8 couplings of roll with heave and pitch
/// that a symmetric suspension cancels (141 entries, forward mode 149), which are 0
/// at every state.
pub fn jacobian(
    g: &mut Graph,
    roots: &[Id],
    n: usize,
    leaf: fn(u32) -> Node,
) -> Vec<(usize, usize, Id)> {
    let order = g.reachable(roots);
    let len = g.len();
    let one = g.constant(1.0);
    let zero = g.constant(0.0);
    let mut col: Vec<Option<usize>> = vec![None; len];
    let mut active = vec![false; len];
    let mut e = Elim::new(len);
    // Barriers in id order, each with the sinks of its operands.
    let mut barriers: Vec<(Id, Option<usize>, Option<usize>)> = Vec::new();
    let act = |active: &[bool], id: Id| active[id.idx()];
    for &v in &order {
        let node = g.node(v);
        match node {
            Node::State(k) | Node::Input(k) | Node::Param(k)
                if leaf(k) == node && (k as usize) < n =>
            {
                col[v.idx()] = Some(k as usize);
                active[v.idx()] = true;
            }
            Node::Select(_, a, b) | Node::Bin(Op2::Min | Op2::Max, a, b)
                if act(&active, a) || act(&active, b) =>
            {
                active[v.idx()] = true;
                let sa = act(&active, a).then(|| e.sink(a.idx(), one));
                let sb = act(&active, b).then(|| e.sink(b.idx(), one));
                barriers.push((v, sa, sb));
            }
            Node::Un(op, a) if act(&active, a) => {
                if let Some(rule) = op.row().deriv {
                    active[v.idx()] = true;
                    let w = rule(g, v, a, one);
                    e.edge(g, a.idx(), v.idx(), w);
                }
            }
            Node::Table(k, a) if act(&active, a) => {
                active[v.idx()] = true;
                let w = g.table_slope(k, a);
                e.edge(g, a.idx(), v.idx(), w);
            }
            Node::Powi(a, k) if k != 0 && act(&active, a) => {
                active[v.idx()] = true;
                let p = g.powi(a, k - 1);
                let kc = g.constant(f64::from(k));
                let w = g.mul(kc, p);
                e.edge(g, a.idx(), v.idx(), w);
            }
            Node::Bin(op, a, b) if !op.is_bool() && (act(&active, a) || act(&active, b)) => {
                let Some(rule) = op.row().deriv else { continue };
                active[v.idx()] = true;
                if act(&active, a) {
                    let w = rule(g, v, a, b, Some(one), None, zero);
                    e.edge(g, a.idx(), v.idx(), w);
                    if op == Op2::Div && act(&active, b) {
                        // d(a/b)/db = -(a/b) * (1/b): one division for both partials.
                        let m = g.mul(v, w);
                        let w = g.neg(m);
                        e.edge(g, b.idx(), v.idx(), w);
                        continue;
                    }
                }
                if act(&active, b) {
                    let w = rule(g, v, a, b, None, Some(one), zero);
                    e.edge(g, b.idx(), v.idx(), w);
                }
            }
            _ => {}
        }
    }
    let root_sinks: Vec<Option<usize>> = roots
        .iter()
        .map(|r| act(&active, *r).then(|| e.sink(r.idx(), one)))
        .collect();
    for v in 0..e.preds.len() {
        e.frozen[v] = v >= len || col[v].is_some() || !active[v];
    }
    for &(v, _, _) in &barriers {
        e.frozen[v.idx()] = true;
    }
    // Each barrier once its operands are rows over the leaves, in id order: a barrier's
    // operands lie below it.
    for &(v, sa, sb) in &barriers {
        let sinks: Vec<usize> = sa.into_iter().chain(sb).collect();
        let cone = e.cone(&sinks);
        e.eliminate(g, &cone);
        let da = sa.map(|s| e.take_sink(s)).unwrap_or_default();
        let db = sb.map(|s| e.take_sink(s)).unwrap_or_default();
        // Keyed by the leaf's vertex (its node index), not by its column.
        let mut leaves: Vec<usize> = da.keys().chain(db.keys()).copied().collect();
        leaves.sort_unstable();
        leaves.dedup();
        for l in leaves {
            let (dj, ej) = (da.get(&l).copied(), db.get(&l).copied());
            let d = match g.node(v) {
                Node::Select(c, _, _) => g.select(c, dj.unwrap_or(zero), ej.unwrap_or(zero)),
                Node::Bin(op, a, b) => bin_rule(g, v, op, a, b, dj, ej),
                _ => unreachable!("barriers are selects, min and max"),
            };
            e.edge(g, l, v.idx(), d);
        }
        e.frozen[v.idx()] = false;
    }
    let all: Vec<usize> = (0..len).collect();
    e.eliminate(g, &all);
    let mut out = Vec::new();
    for (i, s) in root_sinks.iter().enumerate() {
        if let Some(s) = *s {
            for (&p, &d) in &e.preds[s] {
                let j = col[p].expect("after elimination a sink is fed by leaves only");
                out.push((i, j, d));
            }
        }
    }
    out.sort_by_key(|&(i, j, _)| (i, j));
    out
}

/// `a * b` with the signs of negated factors taken out: `(-x) * (-y) = x * y` and
/// `(-x) * y = -(x * y)` are exact, and a negated term folds into the sum it joins.
fn product(g: &mut Graph, a: Id, b: Id) -> Id {
    let strip = |g: &Graph, v: Id| match g.node(v) {
        Node::Un(crate::ir::Op1::Neg, x) => (x, true),
        _ => (v, false),
    };
    let (x, na) = strip(g, a);
    let (y, nb) = strip(g, b);
    let m = g.mul(x, y);
    if na != nb {
        g.neg(m)
    } else {
        m
    }
}

/// The linearised DAG under elimination: vertices are node indices, then sinks.
struct Elim {
    /// Incoming edges of each vertex: predecessor -> partial.
    preds: Vec<BTreeMap<usize, Id>>,
    /// Outgoing edges of each vertex (their partials live in `preds`).
    succs: Vec<BTreeSet<usize>>,
    /// Eliminated.
    done: Vec<bool>,
    /// Not to be eliminated (leaves, sinks, inactive nodes, barriers not yet reached).
    frozen: Vec<bool>,
}

impl Elim {
    fn new(len: usize) -> Elim {
        Elim {
            preds: vec![BTreeMap::new(); len],
            succs: vec![BTreeSet::new(); len],
            done: vec![false; len],
            frozen: vec![false; len],
        }
    }

    /// A new sink fed by `from` with partial `w`.
    fn sink(&mut self, from: usize, w: Id) -> usize {
        let s = self.preds.len();
        self.preds.push(BTreeMap::new());
        self.succs.push(BTreeSet::new());
        self.done.push(false);
        self.frozen.push(true);
        self.preds[s].insert(from, w);
        self.succs[from].insert(s);
        s
    }

    /// Removes sink `s`, returning its row (predecessor -> partial).
    fn take_sink(&mut self, s: usize) -> BTreeMap<usize, Id> {
        let row = std::mem::take(&mut self.preds[s]);
        for p in row.keys() {
            self.succs[*p].remove(&s);
        }
        self.done[s] = true;
        row
    }

    /// Adds `w` to the edge `from -> to`; a partial that is (or sums to) the constant 0
    /// is no edge.
    fn edge(&mut self, g: &mut Graph, from: usize, to: usize, w: Id) {
        if g.is_zero(w) {
            return;
        }
        let w = match self.preds[to].get(&from) {
            Some(&old) => g.add(old, w),
            None => w,
        };
        // Two paths that cancel (`t - t`) leave no dependence: the structural zero that
        // forward mode finds when it folds `1 - 1` before multiplying.
        let cancels = matches!(g.node(w), Node::Bin(Op2::Sub, a, b) if a == b);
        if g.is_zero(w) || cancels {
            self.preds[to].remove(&from);
            self.succs[from].remove(&to);
        } else {
            self.preds[to].insert(from, w);
            self.succs[from].insert(to);
        }
    }

    /// The Markowitz cost: the products eliminating `v` forms.
    fn cost(&self, v: usize) -> usize {
        let (p, s) = (self.preds[v].len(), self.succs[v].len());
        p * s
    }

    /// The vertices that can be eliminated below `tops`, through the edges.
    fn cone(&self, tops: &[usize]) -> Vec<usize> {
        let mut seen = BTreeSet::new();
        let mut stack: Vec<usize> = tops.to_vec();
        while let Some(v) = stack.pop() {
            for &p in self.preds[v].keys() {
                if !self.frozen[p] && !self.done[p] && seen.insert(p) {
                    stack.push(p);
                }
            }
        }
        seen.into_iter().collect()
    }

    /// Eliminates the vertices of `set` that are neither frozen nor done, cheapest
    /// (Markowitz) first, ties to the latest.
    fn eliminate(&mut self, g: &mut Graph, set: &[usize]) {
        let mut member = vec![false; self.preds.len()];
        for &v in set {
            member[v] = !self.frozen[v] && !self.done[v];
        }
        let mut heap: BinaryHeap<(Reverse<usize>, usize)> = set
            .iter()
            .filter(|&&v| member[v])
            .map(|&v| (Reverse(self.cost(v)), v))
            .collect();
        while let Some((Reverse(c), v)) = heap.pop() {
            if self.done[v] || c != self.cost(v) {
                continue;
            }
            self.done[v] = true;
            let ps: Vec<(usize, Id)> = self.preds[v].iter().map(|(&p, &w)| (p, w)).collect();
            let ss: Vec<usize> = self.succs[v].iter().copied().collect();
            let ws: Vec<Id> = ss.iter().map(|s| self.preds[*s][&v]).collect();
            self.preds[v].clear();
            self.succs[v].clear();
            for &(p, _) in &ps {
                self.succs[p].remove(&v);
            }
            for &s in &ss {
                self.preds[s].remove(&v);
            }
            for &(p, wp) in &ps {
                for (&s, &wv) in ss.iter().zip(&ws) {
                    let w = product(g, wv, wp);
                    self.edge(g, p, s, w);
                }
            }
            for u in ps.iter().map(|t| t.0).chain(ss) {
                if member[u] && !self.done[u] {
                    heap.push((Reverse(self.cost(u)), u));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Env, Op1};

    #[test]
    fn product_rule_and_zero_pattern() {
        let mut g = Graph::new(true);
        let x = g.leaf(Node::State(0));
        let y = g.leaf(Node::State(1));
        let p = g.leaf(Node::Param(0));
        let f = g.mul(x, y);
        let h = g.mul(p, y);
        let d = derivative(&mut g, &[f, h], Node::State(0));
        assert!(d[1].is_none());
        let v = g.eval(
            &[d[0].unwrap()],
            &Env {
                t: 0.0,
                x: &[2.0, 3.0],
                u: &[],
                p: &[1.0],
            },
        );
        assert_eq!(v[0], 3.0);
    }

    fn env<'a>(x: &'a [f64]) -> Env<'a> {
        Env {
            t: 0.0,
            x,
            u: &[],
            p: &[],
        }
    }

    /// Column `j` of `jacobian`'s result, dense over `rows` rows (absent entries `None`).
    fn column(jac: &[(usize, usize, Id)], rows: usize, j: usize) -> Vec<Option<Id>> {
        let mut c = vec![None; rows];
        for &(i, jj, id) in jac {
            if jj == j {
                c[i] = Some(id);
            }
        }
        c
    }

    #[test]
    fn elimination_gates_the_untaken_arm() {
        // max(sqrt(x), 1) at x = 0 takes the constant arm: derivative 0, where a product
        // through the gate would give 0 * inf = NaN. At x = 4: 1 / (2 sqrt 4).
        let mut g = Graph::new(true);
        let x = g.leaf(Node::State(0));
        let one = g.constant(1.0);
        let s = g.un(Op1::Sqrt, x);
        let m = g.bin(Op2::Max, s, one);
        let zero = g.constant(0.0);
        let c = g.bin(Op2::Gt, x, zero);
        let sel = g.select(c, s, zero);
        let k = g.constant(3.0);
        let top = g.mul(m, k);
        let jac = jacobian(&mut g, &[top, sel], 1, Node::State);
        let d: Vec<Id> = jac.iter().map(|e| e.2).collect();
        assert_eq!(jac.len(), 2);
        assert_eq!(g.eval(&d, &env(&[0.0])), vec![0.0, 0.0]);
        assert_eq!(g.eval(&d, &env(&[-1.0])), vec![0.0, 0.0]);
        assert_eq!(g.eval(&d, &env(&[4.0])), vec![0.75, 0.25]);
    }

    /// A random DAG over `n` states with every kind of node the rules handle.
    fn random_dag(g: &mut Graph, seed: u64, n: usize, size: usize) -> Vec<Id> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut pool: Vec<Id> = (0..n).map(|i| g.leaf(Node::State(i as u32))).collect();
        pool.push(g.leaf(Node::Param(0)));
        pool.push(g.constant(0.5));
        for _ in 0..size {
            let pick = |r: u64, pool: &[Id]| pool[(r % pool.len() as u64) as usize];
            // Prefer recent nodes so the DAG gets deep.
            let recent = |r: u64, pool: &[Id]| {
                pool[pool.len() - 1 - (r % pool.len().min(6) as u64) as usize]
            };
            let a = recent(next(), &pool);
            let b = pick(next(), &pool);
            let v = match next() % 16 {
                0 => g.add(a, b),
                1 => g.sub(a, b),
                2 | 3 => g.mul(a, b),
                4 => g.div(a, b),
                5 => g.un(Op1::Sin, a),
                6 => g.un(Op1::Atan, a),
                7 => g.un(Op1::Sqrt, a),
                8 => g.un(Op1::Abs, a),
                9 => g.un(Op1::Neg, a),
                10 => g.bin(Op2::Max, a, b),
                11 => g.bin(Op2::Min, a, b),
                12 => {
                    let c = g.bin(Op2::Lt, a, b);
                    let z = g.un(Op1::Ln, a);
                    g.select(c, z, b)
                }
                13 => g.powi(a, 3),
                14 => g.un(Op1::Exp, a),
                _ => g.bin(Op2::Atan2, a, b),
            };
            pool.push(v);
        }
        pool[pool.len() - 4..].to_vec()
    }

    #[test]
    fn elimination_agrees_with_forward_mode() {
        // Same sparsity, and the same values up to rounding at points that hit every
        // branch: the products are associated differently, so where one mode overflows
        // (inf) the other may meet inf - inf (NaN); both are then not finite.
        let n = 3;
        let mut compared = 0;
        let mut first = None;
        let mut extreme = 0;
        let mut nonfinite = 0;
        let mut tight = 0;
        for seed in 0..1000 {
            let mut g = Graph::new(true);
            let roots = random_dag(&mut g, seed, n, 40);
            let jac = jacobian(&mut g, &roots, n, Node::State);
            for j in 0..n {
                let fwd = derivative(&mut g, &roots, Node::State(j as u32));
                let elim = column(&jac, roots.len(), j);
                for (i, (f, e)) in fwd.iter().zip(&elim).enumerate() {
                    assert!(
                        f.is_some() || e.is_none(),
                        "seed {seed} entry ({i}, {j}): sparsity"
                    );
                }
                let zero = g.constant(0.0);
                let fa: Vec<Id> = fwd.iter().map(|f| f.unwrap_or(zero)).collect();
                let fb: Vec<Id> = elim.iter().map(|e| e.unwrap_or(zero)).collect();
                for k in 0..20u32 {
                    let x: Vec<f64> = (0..n)
                        .map(|i| {
                            ((seed as f64 + 1.3) * (k as f64 + 0.7) * (i as f64 + 2.1)).sin() * 3.0
                        })
                        .collect();
                    let e = Env {
                        t: 0.0,
                        x: &x,
                        u: &[],
                        p: &[1.7],
                    };
                    let all: Vec<Id> = (0..g.len() as u32).map(Id).collect();
                    let v = g.eval(&all, &e);
                    for (i, (&ia, &ib)) in fa.iter().zip(&fb).enumerate() {
                        let (a, b) = (v[ia.idx()], v[ib.idx()]);
                        // Rounding scales with the largest term either sum meets; where
                        // a term nears overflow or underflow, the two associations may
                        // overflow differently (1/b of a subnormal b is inf, da/b is not).
                        let terms: Vec<f64> = g
                            .reachable(&[ia, ib])
                            .iter()
                            .map(|n| v[n.idx()].abs())
                            .filter(|m| !m.is_nan())
                            .collect();
                        if terms.iter().any(|&m| m > 1e100 || (m > 0.0 && m < 1e-100)) {
                            extreme += 1;
                            continue;
                        }
                        let scale = terms.iter().copied().fold(1.0, f64::max);
                        // Where forward mode meets NaN or inf, elimination may not: it
                        // drops paths that cancel (`(y - x) + x` in x). Such entries
                        // are counted apart, not as compared.
                        if !a.is_finite() {
                            nonfinite += 1;
                            continue;
                        }
                        let close = a == b
                            || (elim[i].is_none() && a == 0.0)
                            || (a - b).abs() <= 1e-12 * scale;
                        // Agreement relative to the entry itself, not to the largest
                        // intermediate: what most entries must meet, so the loose scale
                        // above is the exception (cancellation), not the rule.
                        if a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0) {
                            tight += 1;
                        }
                        if !close && first.is_none() {
                            first = Some(format!(
                                "seed {seed} entry ({i}, {j}) at {x:?}: forward {a}, elimination {b}"
                            ));
                        }
                        compared += 1;
                    }
                }
            }
        }
        assert_eq!(first, None);
        assert!(compared > 150_000, "only {compared} entries compared");
        assert!(
            extreme * 20 < compared,
            "{extreme} of {compared} points near overflow"
        );
        // The random DAGs divide and take logs freely: about 18 % of their entries are
        // not finite in forward mode (measured: 43,171 beside 190,002 compared).
        assert!(
            nonfinite * 4 < compared,
            "{nonfinite} non-finite forward values beside {compared} compared"
        );
        // Measured: 189,997 of 190,002.
        assert!(
            tight * 1000 >= compared * 999,
            "only {tight} of {compared} entries agree to 1e-12 of their own size"
        );
        eprintln!("{compared} compared ({tight} tight), {nonfinite} non-finite, {extreme} extreme");
    }

    /// `max(x, NaN) = x` (maxNum), so its derivative is x's, in forward mode and in
    /// elimination alike; `max(NaN, x)` too, and `min` the same way.
    #[test]
    fn min_and_max_with_a_nan_operand_take_the_side_they_return() {
        for op in [Op2::Max, Op2::Min] {
            for nan_first in [false, true] {
                let mut g = Graph::new(true);
                let x = g.leaf(Node::State(0));
                let nan = g.leaf(Node::Param(0));
                let three = g.constant(3.0);
                let x3 = g.mul(three, x);
                let f = if nan_first {
                    g.bin(op, nan, x3)
                } else {
                    g.bin(op, x3, nan)
                };
                let fwd = derivative(&mut g, &[f], Node::State(0))[0].expect("depends on x");
                let jac = jacobian(&mut g, &[f], 1, Node::State);
                let elim = jac[0].2;
                let env = Env {
                    t: 0.0,
                    x: &[0.5],
                    u: &[],
                    p: &[f64::NAN],
                };
                let v = g.eval(&[f, fwd, elim], &env);
                assert_eq!(v, vec![1.5, 3.0, 3.0], "{op:?}, NaN first: {nan_first}");
            }
        }
    }

    #[test]
    fn nan_in_other_branch_does_not_leak() {
        let mut g = Graph::new(true);
        let x = g.leaf(Node::State(0));
        let zero = g.constant(0.0);
        let c = g.bin(Op2::Gt, x, zero);
        let s = g.un(Op1::Sqrt, x);
        let r = g.select(c, s, zero);
        let d = derivative(&mut g, &[r], Node::State(0))[0].unwrap();
        let v = g.eval(
            &[r, d],
            &Env {
                t: 0.0,
                x: &[-1.0],
                u: &[],
                p: &[],
            },
        );
        assert_eq!(v, vec![0.0, 0.0]);
    }
}
