//! The expression IR: a hash-consed DAG of scalar operations, and its interpreter.
//!
//! Every model artifact (rhs, Jacobians, outputs) is a set of roots in one [`Graph`].
//! Nodes are interned, so an identical sub-expression is one node: common-subexpression
//! elimination is a property of construction, not a pass. Children always have smaller
//! ids than their parents, so id order is a topological order.
//!
//! The builder methods fold constants and apply only identities that are exact in
//! IEEE-754 (`x*1`, `x/1`, `--x`, `x-(+0)`, `x+(-0)`, `a+(-b) = a-b`, ...). `x*0` and `x-x`
//! are *not* folded: they are wrong for infinities and NaN.

use crate::builtins::RustForm;
use std::collections::{HashMap, HashSet};

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Id(pub u32);

impl Id {
    /// The index as `usize`.
    pub fn idx(self) -> usize {
        self.0 as usize
    }
}

pub use crate::builtins::{Op1, Op2};

/// One node of the DAG.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// A numeric constant, stored as its bit pattern so the node can be hashed.
    Const(u64),
    /// A boolean constant.
    Bool(bool),
    /// Time `t`.
    Time,
    /// State `x[i]`.
    State(u32),
    /// Input `u[i]`.
    Input(u32),
    /// Parameter `i` (a field of `Params`).
    Param(u32),
    /// Placeholder for a `fn` argument while a `fn` body is checked on its own.
    Arg(u32),
    /// Unary operation.
    Un(Op1, Id),
    /// Binary operation.
    Bin(Op2, Id, Id),
    /// `x.powi(n)`
    Powi(Id, i32),
    /// `if c { a } else { b }`: only the taken branch is evaluated.
    Select(Id, Id, Id),
    /// Table `k` of the graph ([`Graph::tables`]) at `x`: linear between breakpoints,
    /// held constant beyond the ends.
    Table(u32, Id),
    /// The slope of table `k` at `x`: the derivative of [`Node::Table`], piecewise
    /// constant (the segment's slope; 0 beyond the ends and at the last breakpoint).
    TableSlope(u32, Id),
}

/// A piecewise-linear lookup table with strictly increasing breakpoints.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The spec name (the emitted arrays are named after it).
    pub name: String,
    /// Breakpoints, strictly increasing, at least one.
    pub x: Vec<f64>,
    /// Values at the breakpoints.
    pub y: Vec<f64>,
}

impl Table {
    /// The slope of each segment (one fewer than the breakpoints): what the emitted code
    /// multiplies by, so it divides nowhere.
    pub fn slopes(&self) -> Vec<f64> {
        self.x
            .windows(2)
            .zip(self.y.windows(2))
            .map(|(x, y)| (y[1] - y[0]) / (x[1] - x[0]))
            .collect()
    }

    /// The segment `i` with `x[i] <= v < x[i + 1]`, or `None` beyond the ends (and for
    /// NaN): the emitted search finds the same one.
    fn segment(&self, v: f64) -> Option<usize> {
        let n = self.x.len();
        if !(v >= self.x[0] && v < self.x[n - 1]) {
            return None;
        }
        Some(self.x.partition_point(|&b| b <= v) - 1)
    }

    /// The interpolated value at `v`, as the generated code computes it.
    pub fn value(&self, v: f64) -> f64 {
        if v.is_nan() {
            return v;
        }
        match self.segment(v) {
            Some(i) => self.y[i] + (v - self.x[i]) * self.slopes()[i],
            None if v < self.x[0] => self.y[0],
            None => self.y[self.y.len() - 1],
        }
    }

    /// The slope at `v`, as the generated code computes it.
    pub fn slope(&self, v: f64) -> f64 {
        if v.is_nan() {
            return v;
        }
        self.segment(v).map_or(0.0, |i| self.slopes()[i])
    }
}

impl Node {
    /// The children of the node, in order.
    pub fn children(&self) -> impl Iterator<Item = Id> {
        let (a, b, c) = match *self {
            Node::Un(_, a) | Node::Powi(a, _) | Node::Table(_, a) | Node::TableSlope(_, a) => {
                (Some(a), None, None)
            }
            Node::Bin(_, a, b) => (Some(a), Some(b), None),
            Node::Select(c, a, b) => (Some(c), Some(a), Some(b)),
            _ => (None, None, None),
        };
        a.into_iter().chain(b).chain(c)
    }

    /// Whether the node is a leaf (constant, time, state, input, parameter).
    pub fn is_leaf(&self) -> bool {
        matches!(
            self,
            Node::Const(_)
                | Node::Bool(_)
                | Node::Time
                | Node::State(_)
                | Node::Input(_)
                | Node::Param(_)
                | Node::Arg(_)
        )
    }
}

/// A hash-consed expression DAG.
#[derive(Clone, Debug)]
pub struct Graph {
    nodes: Vec<Node>,
    is_bool: Vec<bool>,
    memo: HashMap<Node, Id>,
    /// Spec `let` names of nodes, so emitted temporaries can carry them; the first name
    /// bound to a node wins.
    labels: HashMap<Id, String>,
    /// When false, no folding and no hash-consing: the graph keeps the expressions as
    /// written (used to count operations "as parsed").
    optimise: bool,
    /// The lookup tables that [`Node::Table`] nodes index.
    tables: Vec<Table>,
}

impl Default for Graph {
    fn default() -> Self {
        Self::new(true)
    }
}

/// The values the interpreter reads leaves from.
#[derive(Clone, Copy, Debug)]
pub struct Env<'a> {
    /// Time.
    pub t: f64,
    /// States.
    pub x: &'a [f64],
    /// Inputs.
    pub u: &'a [f64],
    /// Parameters, in declaration order.
    pub p: &'a [f64],
}

impl Graph {
    /// A new graph; `optimise` turns folding and hash-consing on.
    pub fn new(optimise: bool) -> Self {
        Graph {
            nodes: Vec::new(),
            is_bool: Vec::new(),
            memo: HashMap::new(),
            labels: HashMap::new(),
            optimise,
            tables: Vec::new(),
        }
    }

    /// The lookup tables of the graph, indexed by [`Node::Table`].
    pub fn tables(&self) -> &[Table] {
        &self.tables
    }

    /// A new graph that shares nothing but the tables of `self` (so table indices stay
    /// valid in a graph rebuilt from this one).
    pub fn with_tables_of(&self, optimise: bool) -> Graph {
        let mut g = Graph::new(optimise);
        g.tables = self.tables.clone();
        g
    }

    /// The index of `table` in this graph, added when not yet present (equal tables
    /// share one index).
    pub fn add_table(&mut self, table: Table) -> u32 {
        if let Some(k) = self.tables.iter().position(|t| *t == table) {
            return k as u32;
        }
        self.tables.push(table);
        (self.tables.len() - 1) as u32
    }

    /// Table `k` at `x` (folded for a constant `x`).
    pub fn table(&mut self, k: u32, x: Id) -> Id {
        if self.optimise {
            if let Some(v) = self.as_const(x) {
                let r = self.tables[k as usize].value(v);
                return self.constant(r);
            }
        }
        self.intern(Node::Table(k, x))
    }

    /// The slope of table `k` at `x` (folded for a constant `x`).
    pub fn table_slope(&mut self, k: u32, x: Id) -> Id {
        if self.optimise {
            if let Some(v) = self.as_const(x) {
                let r = self.tables[k as usize].slope(v);
                return self.constant(r);
            }
        }
        self.intern(Node::TableSlope(k, x))
    }

    /// Names `id` after a spec `let` unless it is a leaf or already named.
    pub fn label(&mut self, id: Id, name: &str) {
        if !self.nodes[id.idx()].is_leaf() {
            self.labels.entry(id).or_insert_with(|| name.to_string());
        }
    }

    /// Every named node with its name, in id order.
    pub fn labels(&self) -> Vec<(Id, &str)> {
        let mut v: Vec<(Id, &str)> = self.labels.iter().map(|(&i, n)| (i, n.as_str())).collect();
        v.sort();
        v
    }

    /// The spec `let` name of `id`, if it has one.
    pub fn label_of(&self, id: Id) -> Option<&str> {
        self.labels.get(&id).map(String::as_str)
    }

    /// Whether folding and hash-consing are on.
    pub fn optimising(&self) -> bool {
        self.optimise
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node with id `id`.
    pub fn node(&self, id: Id) -> Node {
        self.nodes[id.idx()]
    }

    /// Whether `id` yields a boolean.
    pub fn is_bool(&self, id: Id) -> bool {
        self.is_bool[id.idx()]
    }

    /// The numeric constant at `id`, if it is one.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.nodes[id.idx()] {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    /// The value of `id` when it depends on constants only (also in a graph that does
    /// not fold).
    pub fn const_value(&self, id: Id) -> Option<f64> {
        if let Some(c) = self.as_const(id) {
            return Some(c);
        }
        let nodes = self.reachable(&[id]);
        let leafy = nodes.iter().any(|&n| {
            matches!(
                self.node(n),
                Node::Time | Node::State(_) | Node::Input(_) | Node::Param(_) | Node::Arg(_)
            )
        });
        if leafy {
            return None;
        }
        // Only the nodes under `id`, not an arena-sized value array: lowering asks this
        // of every `powi` exponent, and a 10⁵-term spec asked it 10⁵ times.
        let mut val: HashMap<Id, f64> = HashMap::with_capacity(nodes.len());
        for n in nodes {
            let v = |k: Id| val[&k];
            let value = self.value(
                n,
                v,
                &Env {
                    t: 0.0,
                    x: &[],
                    u: &[],
                    p: &[],
                },
                false,
            );
            val.insert(n, value);
        }
        Some(val[&id])
    }

    /// Whether `id` is the constant zero (either sign): an identically zero expression.
    pub fn is_zero(&self, id: Id) -> bool {
        self.as_const(id) == Some(0.0)
    }

    fn intern(&mut self, n: Node) -> Id {
        if self.optimise {
            if let Some(&id) = self.memo.get(&n) {
                return id;
            }
        }
        let b = match n {
            Node::Bool(_) => true,
            Node::Un(Op1::Not, _) => true,
            Node::Bin(op, _, _) => op.is_bool(),
            Node::Select(_, a, _) => self.is_bool[a.idx()],
            _ => false,
        };
        let id = Id(self.nodes.len() as u32);
        self.nodes.push(n);
        self.is_bool.push(b);
        if self.optimise {
            self.memo.insert(n, id);
        }
        id
    }

    /// A numeric constant.
    pub fn constant(&mut self, v: f64) -> Id {
        self.intern(Node::Const(v.to_bits()))
    }

    /// A boolean constant.
    pub fn boolean(&mut self, v: bool) -> Id {
        self.intern(Node::Bool(v))
    }

    /// A leaf node (time, state, input, parameter or fn argument).
    pub fn leaf(&mut self, n: Node) -> Id {
        debug_assert!(n.is_leaf());
        self.intern(n)
    }

    fn cbool(&self, id: Id) -> Option<bool> {
        match self.nodes[id.idx()] {
            Node::Bool(b) => Some(b),
            _ => None,
        }
    }

    /// A unary operation, folded where exact.
    pub fn un(&mut self, op: Op1, a: Id) -> Id {
        if self.optimise {
            if op == Op1::Not {
                if let Some(b) = self.cbool(a) {
                    return self.boolean(!b);
                }
                if let Node::Un(Op1::Not, inner) = self.node(a) {
                    return inner;
                }
            } else if let Some(v) = self.as_const(a) {
                return self.constant(eval1(op, v));
            }
            if op == Op1::Neg {
                if let Node::Un(Op1::Neg, inner) = self.node(a) {
                    return inner;
                }
            }
            if op == Op1::Abs {
                match self.node(a) {
                    Node::Un(Op1::Abs, _) => return a,
                    // |-x| = |x| exactly.
                    Node::Un(Op1::Neg, inner) => return self.un(Op1::Abs, inner),
                    _ => {}
                }
            }
        }
        self.intern(Node::Un(op, a))
    }

    /// A binary operation, folded where exact.
    pub fn bin(&mut self, op: Op2, a: Id, b: Id) -> Id {
        if !self.optimise {
            return self.intern(Node::Bin(op, a, b));
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            let v = eval2(op, x, y);
            return if op.is_bool() {
                self.boolean(v != 0.0)
            } else {
                self.constant(v)
            };
        }
        let ca = self.as_const(a);
        let cb = self.as_const(b);
        match op {
            Op2::Add => {
                if cb.is_some_and(|v| v == 0.0 && v.is_sign_negative()) {
                    return a;
                }
                if ca.is_some_and(|v| v == 0.0 && v.is_sign_negative()) {
                    return b;
                }
                if let Node::Un(Op1::Neg, nb) = self.node(b) {
                    return self.bin(Op2::Sub, a, nb);
                }
                if let Node::Un(Op1::Neg, na) = self.node(a) {
                    return self.bin(Op2::Sub, b, na);
                }
            }
            Op2::Sub => {
                if cb.is_some_and(|v| v == 0.0 && v.is_sign_positive()) {
                    return a;
                }
                if let Node::Un(Op1::Neg, nb) = self.node(b) {
                    return self.bin(Op2::Add, a, nb);
                }
                if let Some(v) = cb {
                    // a - c = a + (-c) exactly; keeps constants on one side for sharing.
                    if v != 0.0 {
                        let nc = self.constant(-v);
                        return self.bin(Op2::Add, a, nc);
                    }
                }
            }
            Op2::Mul => {
                if cb == Some(1.0) {
                    return a;
                }
                if ca == Some(1.0) {
                    return b;
                }
                if cb == Some(-1.0) {
                    return self.un(Op1::Neg, a);
                }
                if ca == Some(-1.0) {
                    return self.un(Op1::Neg, b);
                }
            }
            Op2::Div => {
                if cb == Some(1.0) {
                    return a;
                }
                if cb == Some(-1.0) {
                    return self.un(Op1::Neg, a);
                }
            }
            Op2::Pow if cb == Some(1.0) => return a,
            Op2::And | Op2::Or => {
                let is_and = op == Op2::And;
                for (x, y) in [(a, b), (b, a)] {
                    if let Some(v) = self.cbool(x) {
                        return if v == is_and { y } else { self.boolean(v) };
                    }
                }
            }
            _ => {}
        }
        let (a, b) = if op.is_commutative() && b < a {
            (b, a)
        } else {
            (a, b)
        };
        self.intern(Node::Bin(op, a, b))
    }

    /// `a.powi(n)`, folded where exact.
    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        if self.optimise {
            if n == 1 {
                return a;
            }
            if let Some(v) = self.as_const(a) {
                return self.constant(v.powi(n));
            }
        }
        self.intern(Node::Powi(a, n))
    }

    /// `if c { a } else { b }`.
    pub fn select(&mut self, c: Id, a: Id, b: Id) -> Id {
        if self.optimise {
            if let Some(v) = self.cbool(c) {
                return if v { a } else { b };
            }
            if a == b {
                return a;
            }
        }
        self.intern(Node::Select(c, a, b))
    }

    /// Shorthands used by differentiation.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        self.bin(Op2::Add, a, b)
    }
    /// `a - b`
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        self.bin(Op2::Sub, a, b)
    }
    /// `a * b`
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        self.bin(Op2::Mul, a, b)
    }
    /// `a / b`
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        self.bin(Op2::Div, a, b)
    }
    /// `-a`
    pub fn neg(&mut self, a: Id) -> Id {
        self.un(Op1::Neg, a)
    }

    /// Evaluates `roots` at `env`. Booleans evaluate to 1.0 / 0.0. A select's value is
    /// its taken branch (the other one is computed too, but never leaks: no operation
    /// traps). One pass in id order, no recursion: a 10⁵-term sum is 10⁵ nodes deep.
    pub fn eval(&self, roots: &[Id], env: &Env) -> Vec<f64> {
        self.eval_in(roots, env, false)
    }

    /// [`Graph::eval`], with symdyn's own kernels (`emit/kernels.rs`) for the functions
    /// that have one when `inline`: what code emitted with `EmitOptions::inline` computes.
    pub fn eval_in(&self, roots: &[Id], env: &Env, inline: bool) -> Vec<f64> {
        let mut val = vec![0.0; self.nodes.len()];
        // Children precede their parents in the arena (a node is pushed after its
        // operands exist), so every operand is ready when its user is reached.
        for id in self.reachable(roots) {
            val[id.idx()] = self.value(id, |k: Id| val[k.idx()], env, inline);
        }
        roots.iter().map(|r| val[r.idx()]).collect()
    }

    /// The value of node `id` from its operands' values `v`: the one place that says
    /// what each node computes, for [`Graph::eval_in`] and [`Graph::const_value`].
    fn value(&self, id: Id, v: impl Fn(Id) -> f64, env: &Env, inline: bool) -> f64 {
        let kernel = |form: RustForm, x: f64, y: f64| match form {
            RustForm::Math { std, .. } if inline => crate::maths::kernel(std, x, y),
            _ => None,
        };
        match self.nodes[id.idx()] {
            Node::Const(b) => f64::from_bits(b),
            Node::Bool(b) => f64::from(u8::from(b)),
            Node::Time => env.t,
            Node::State(i) => env.x[i as usize],
            Node::Input(i) => env.u[i as usize],
            Node::Param(i) => env.p[i as usize],
            Node::Arg(_) => f64::NAN,
            Node::Un(op, a) => kernel(op.row().rust, v(a), 0.0).unwrap_or_else(|| eval1(op, v(a))),
            Node::Bin(op, a, b) => {
                kernel(op.row().rust, v(a), v(b)).unwrap_or_else(|| eval2(op, v(a), v(b)))
            }
            Node::Powi(a, n) => v(a).powi(n),
            Node::Table(k, a) => self.tables[k as usize].value(v(a)),
            Node::TableSlope(k, a) => self.tables[k as usize].slope(v(a)),
            Node::Select(c, a, b) => {
                if v(c) != 0.0 {
                    v(a)
                } else {
                    v(b)
                }
            }
        }
    }

    /// All nodes reachable from `roots` (through both branches of selects), in id order.
    pub fn reachable(&self, roots: &[Id]) -> Vec<Id> {
        // A small cone (a constant exponent, one let) is found without touching an
        // arena-sized array: asked once per call of a 10⁵-term spec, that was quadratic.
        const SMALL: usize = 1024;
        let mut few: HashSet<Id> = HashSet::new();
        let mut stack: Vec<Id> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if few.len() >= SMALL {
                stack.push(id);
                break;
            }
            if few.insert(id) {
                stack.extend(self.nodes[id.idx()].children());
            }
        }
        if stack.is_empty() {
            let mut out: Vec<Id> = few.into_iter().collect();
            out.sort_unstable();
            return out;
        }
        let mut seen = vec![false; self.nodes.len()];
        for id in few {
            seen[id.idx()] = true;
        }
        // The small set's children that were not yet pushed are on the stack or are
        // children of nodes in the set: push those again so nothing is missed.
        for (i, _) in seen.iter().enumerate().filter(|(_, s)| **s) {
            stack.extend(self.nodes[i].children());
        }
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.idx()], true) {
                continue;
            }
            stack.extend(self.nodes[id.idx()].children());
        }
        (0..self.nodes.len())
            .filter(|&i| seen[i])
            .map(|i| Id(i as u32))
            .collect()
    }
}

/// The value of a unary operation, with the same semantics as the generated code.
pub fn eval1(op: Op1, v: f64) -> f64 {
    (op.row().eval)(v)
}

/// The value of a binary operation, with the same semantics as the generated code.
pub fn eval2(op: Op2, x: f64, y: f64) -> f64 {
    (op.row().eval)(x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_identical_nodes() {
        let mut g = Graph::new(true);
        let x = g.leaf(Node::State(0));
        let y = g.leaf(Node::State(1));
        let a = g.add(x, y);
        let b = g.add(y, x);
        assert_eq!(a, b);
        let s1 = g.un(Op1::Sin, a);
        let s2 = g.un(Op1::Sin, b);
        assert_eq!(s1, s2);
    }

    #[test]
    fn folding_is_exact_only() {
        let mut g = Graph::new(true);
        let x = g.leaf(Node::State(0));
        let one = g.constant(1.0);
        let zero = g.constant(0.0);
        assert_eq!(g.mul(x, one), x);
        assert_eq!(g.div(x, one), x);
        let n = g.neg(x);
        assert_eq!(g.neg(n), x);
        // x*0 and x-x must stay: they are NaN for x = inf.
        let m = g.mul(x, zero);
        assert!(!g.is_zero(m));
        let d = g.sub(x, x);
        assert!(!g.is_zero(d));
        let v = g.eval(
            &[m, d],
            &Env {
                t: 0.0,
                x: &[f64::INFINITY],
                u: &[],
                p: &[],
            },
        );
        assert!(v[0].is_nan() && v[1].is_nan());
        // x + 0.0 is not x for x = -0.0
        let p = g.add(x, zero);
        assert_ne!(p, x);
    }

    #[test]
    fn select_evaluates_only_taken_branch() {
        let mut g = Graph::new(true);
        let x = g.leaf(Node::State(0));
        let zero = g.constant(0.0);
        let c = g.bin(Op2::Gt, x, zero);
        let s = g.un(Op1::Sqrt, x);
        let r = g.select(c, s, zero);
        let v = g.eval(
            &[r],
            &Env {
                t: 0.0,
                x: &[-1.0],
                u: &[],
                p: &[],
            },
        );
        assert_eq!(v[0], 0.0);
    }
}
