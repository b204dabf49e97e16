//! Simplification by equality saturation (`egg`), with sharing-aware extraction.
//!
//! One e-graph per artifact holds all of its outputs, so extraction sees the work they
//! share. The rule set is in [`rules`]; its contract, which every rule obeys over the
//! reals and which the proptest in `tests/simplify.rs` checks on floats:
//!
//! > Where the original expression is finite, the rewritten one is finite and agrees to
//! > rounding; where the original is NaN or infinite, the rewritten one is NaN or
//! > infinite too: an error never turns into a number.
//!
//! Rules that would change where a function is defined (`x/x -> 1`, `x*0 -> 0`,
//! `x-x -> 0`) fire only where the constant analysis proves the operand finite (and
//! non-zero). Rules whose float behaviour differs only at overflow (reassociation,
//! distribution) are admitted: the contract is stated for values whose intermediate
//! results stay below the overflow threshold.
//!
//! Extraction accounts for sharing: a bottom-up tree-cost choice per e-class, then a
//! local search whose objective is the cost of the distinct e-classes the whole artifact
//! uses, so a sub-term used twice is paid once. Costs are the measured weights of
//! [`crate::stats::weight`]. The result is kept only if it is
//! no more expensive than the input; saturation is bounded by node, iteration and time
//! limits, and the `deterministic` feature of egg makes the output reproducible.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::str::FromStr;
use std::time::Duration;

use egg::{rewrite as rw, Analysis, DidMerge, EGraph, Id as EId, Rewrite, Runner, Symbol};

use crate::ir::{eval1, eval2, Graph, Id, Node, Op1, Op2};
use crate::stats::{self, Counts};

/// A numeric constant of the e-graph language (an `f64`, compared by bits).
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub struct Num(pub u64);

impl Num {
    fn value(self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl FromStr for Num {
    type Err = std::num::ParseFloatError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.parse::<f64>().map(|v| Num(v.to_bits()))
    }
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.value())
    }
}

/// The IR's operations as an egg language: one variant per IR node kind, the operation
/// itself (a row of [`crate::builtins`]) as data, so a new builtin needs no new variant.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Math {
    /// A unary operation.
    Un(Op1, [EId; 1]),
    /// A binary operation.
    Bin(Op2, [EId; 2]),
    /// `powi`: the exponent child is always a `Num` holding an integer.
    Powi([EId; 2]),
    /// `select c a b`.
    Select([EId; 3]),
    /// A constant.
    Num(Num),
    /// `x3`, `u0`, `p2`, `t`, `true`, `false`.
    Leaf(Symbol),
    /// Table `k` at its child: opaque to the rules (no rewrite looks inside).
    Table(u32, [EId; 1]),
    /// The slope of table `k` at its child.
    TableSlope(u32, [EId; 1]),
}

/// The four arithmetic operators lead [`Op2`] and rank before the unary operations.
const N_ARITH: usize = 4;

impl Math {
    /// A total order of the operations: e-classes keep their nodes sorted by it (and
    /// egg finds the nodes of one operation by it), so it fixes tie-breaking in
    /// extraction. Arithmetic, then the unary operations, then the other binary ones,
    /// then `powi`, `select`, constants and leaves.
    fn rank(&self) -> usize {
        let (n1, n2) = (Op1::ALL.len(), Op2::ALL.len());
        let tail = N_ARITH + n1 + (n2 - N_ARITH);
        match self {
            Math::Bin(op, _) if (*op as usize) < N_ARITH => *op as usize,
            Math::Un(op, _) => N_ARITH + *op as usize,
            Math::Bin(op, _) => N_ARITH + n1 + (*op as usize - N_ARITH),
            Math::Powi(_) => tail,
            Math::Select(_) => tail + 1,
            Math::Num(_) => tail + 2,
            Math::Leaf(_) => tail + 3,
            // One rank per table and kind, so `matches` tells tables apart by rank.
            Math::Table(k, _) => tail + 4 + 2 * *k as usize,
            Math::TableSlope(k, _) => tail + 5 + 2 * *k as usize,
        }
    }
}

impl PartialOrd for Math {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Math {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        use egg::Language;
        self.rank()
            .cmp(&other.rank())
            .then_with(|| match (self, other) {
                (Math::Num(a), Math::Num(b)) => a.cmp(b),
                (Math::Leaf(a), Math::Leaf(b)) => a.cmp(b),
                _ => self.children().cmp(other.children()),
            })
    }
}

impl egg::Language for Math {
    type Discriminant = usize;

    fn discriminant(&self) -> usize {
        self.rank()
    }

    fn matches(&self, other: &Self) -> bool {
        match (self, other) {
            (Math::Num(a), Math::Num(b)) => a == b,
            (Math::Leaf(a), Math::Leaf(b)) => a == b,
            _ => self.rank() == other.rank(),
        }
    }

    fn children(&self) -> &[EId] {
        match self {
            Math::Un(_, c) => c,
            Math::Bin(_, c) | Math::Powi(c) => c,
            Math::Select(c) => c,
            Math::Table(_, c) | Math::TableSlope(_, c) => c,
            Math::Num(_) | Math::Leaf(_) => &[],
        }
    }

    fn children_mut(&mut self) -> &mut [EId] {
        match self {
            Math::Un(_, c) => c,
            Math::Bin(_, c) | Math::Powi(c) => c,
            Math::Select(c) => c,
            Math::Table(_, c) | Math::TableSlope(_, c) => c,
            Math::Num(_) | Math::Leaf(_) => &mut [],
        }
    }
}

impl fmt::Display for Math {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Math::Un(op, _) => f.write_str(op.row().name),
            Math::Bin(op, _) => f.write_str(op.row().name),
            Math::Powi(_) => f.write_str("powi"),
            Math::Select(_) => f.write_str("select"),
            Math::Table(k, _) => write!(f, "table{k}"),
            Math::TableSlope(k, _) => write!(f, "table_slope{k}"),
            Math::Num(n) => fmt::Display::fmt(n, f),
            Math::Leaf(s) => fmt::Display::fmt(s, f),
        }
    }
}

impl egg::FromOp for Math {
    type Error = egg::FromOpError;

    fn from_op(op: &str, children: Vec<EId>) -> Result<Self, Self::Error> {
        let un = Op1::ALL.iter().find(|o| o.row().name == op);
        let bin = Op2::ALL.iter().find(|o| o.row().name == op);
        match (children.as_slice(), un, bin) {
            (&[a], Some(&o), _) => Ok(Math::Un(o, [a])),
            (&[a, b], _, Some(&o)) => Ok(Math::Bin(o, [a, b])),
            (&[a, b], _, _) if op == "powi" => Ok(Math::Powi([a, b])),
            (&[c, a, b], _, _) if op == "select" => Ok(Math::Select([c, a, b])),
            (&[a], _, _) if op.starts_with("table_slope") => op["table_slope".len()..]
                .parse()
                .map(|k| Math::TableSlope(k, [a]))
                .map_err(|_| egg::FromOpError::new(op, children.clone())),
            (&[a], _, _) if op.starts_with("table") => op["table".len()..]
                .parse()
                .map(|k| Math::Table(k, [a]))
                .map_err(|_| egg::FromOpError::new(op, children.clone())),
            ([], _, _) => match op.parse::<Num>() {
                Ok(n) => Ok(Math::Num(n)),
                Err(_) => Ok(Math::Leaf(Symbol::from(op))),
            },
            _ => Err(egg::FromOpError::new(op, children)),
        }
    }
}

/// Constant folding as an egg analysis: the data of an e-class is its value when every
/// term in it is a numeric constant expression. Folding computes in `f64` with std's
/// functions, as `Graph::eval` does; the generated code may differ by rounding (the
/// inline kernels are within 2 ulp of std; in f32 it rounds every operation), which the
/// contract allows.
#[derive(Default)]
pub struct ConstFold;

impl Analysis<Math> for ConstFold {
    type Data = Option<Num>;

    fn make(egraph: &mut EGraph<Math, Self>, enode: &Math, _id: EId) -> Self::Data {
        let c = |i: &EId| egraph[*i].data.map(Num::value);
        let v = match enode {
            Math::Num(n) => return Some(*n),
            Math::Powi([a, n]) => c(a)?.powi(c(n)? as i32),
            Math::Un(Op1::Not, _) => return None,
            Math::Un(op, [a]) => eval1(*op, c(a)?),
            Math::Bin(op, _) if op.is_bool() => return None,
            Math::Bin(op, [a, b]) => eval2(*op, c(a)?, c(b)?),
            // The tables are not at hand here; the graph folds a constant lookup.
            Math::Select(_) | Math::Leaf(_) | Math::Table(..) | Math::TableSlope(..) => {
                return None
            }
        };
        Some(Num(v.to_bits()))
    }

    fn merge(&mut self, a: &mut Self::Data, b: Self::Data) -> DidMerge {
        // Two constant spellings of one class can differ by rounding (reassociated
        // constants): keep the first, deterministically.
        match (a.as_ref(), b) {
            (None, Some(v)) => {
                *a = Some(v);
                DidMerge(true, false)
            }
            (Some(x), Some(y)) if *x != y => DidMerge(false, true),
            (Some(_), None) => DidMerge(false, true),
            _ => DidMerge(false, false),
        }
    }

    fn modify(egraph: &mut EGraph<Math, Self>, id: EId) {
        if let Some(n) = egraph[id].data {
            let c = egraph.add(Math::Num(n));
            egraph.union(id, c);
        }
    }
}

type EG = EGraph<Math, ConstFold>;

fn is_finite_const(var: &str) -> impl Fn(&mut EG, EId, &egg::Subst) -> bool {
    let var: egg::Var = var.parse().expect("valid pattern variable");
    move |eg, _, subst| eg[subst[var]].data.is_some_and(|n| n.value().is_finite())
}

fn is_finite_nonzero_const(var: &str) -> impl Fn(&mut EG, EId, &egg::Subst) -> bool {
    let var: egg::Var = var.parse().expect("valid pattern variable");
    move |eg, _, subst| {
        eg[subst[var]]
            .data
            .is_some_and(|n| n.value().is_finite() && n.value() != 0.0)
    }
}

/// Whether the class of `var` is proven positive (> 0, not NaN) in floating point: a
/// positive constant, a `max` with a positive operand (Rust's `max` also returns it when
/// the other is NaN), or a sum of positive classes (never below its larger term). Not a
/// product: positive factors can underflow to 0, and then `atan2(0, 0) = 0` would become
/// `atan(0/0) = NaN`. A few levels deep, which is where the specs' guards
/// (`u.max(v_eps)`) are.
fn is_positive(var: &str) -> impl Fn(&mut EG, EId, &egg::Subst) -> bool {
    fn positive(eg: &EG, id: EId, depth: u32) -> bool {
        let class = &eg[id];
        if let Some(n) = class.data {
            return n.value() > 0.0;
        }
        depth > 0
            && class.nodes.iter().any(|node| match node {
                Math::Bin(Op2::Max, [a, b]) => {
                    positive(eg, *a, depth - 1) || positive(eg, *b, depth - 1)
                }
                Math::Bin(Op2::Add, [a, b]) => {
                    positive(eg, *a, depth - 1) && positive(eg, *b, depth - 1)
                }
                _ => false,
            })
    }
    let var: egg::Var = var.parse().expect("valid pattern variable");
    move |eg, _, subst| positive(eg, subst[var], 3)
}

/// The rule set. Each rule is exact over the reals; see the module docs for the float
/// contract and `codegen/README.md` for the table with the reasoning per rule.
pub fn rules() -> Vec<Rewrite<Math, ConstFold>> {
    vec![
        // Commutativity and associativity (bounded by the runner's limits).
        rw!("comm-add"; "(+ ?a ?b)" => "(+ ?b ?a)"),
        rw!("comm-mul"; "(* ?a ?b)" => "(* ?b ?a)"),
        rw!("assoc-add"; "(+ ?a (+ ?b ?c))" => "(+ (+ ?a ?b) ?c)"),
        rw!("assoc-mul"; "(* ?a (* ?b ?c))" => "(* (* ?a ?b) ?c)"),
        // Sub/neg normal forms.
        rw!("sub-canon"; "(- ?a ?b)" => "(+ ?a (neg ?b))"),
        rw!("add-neg"; "(+ ?a (neg ?b))" => "(- ?a ?b)"),
        rw!("neg-neg"; "(neg (neg ?a))" => "?a"),
        rw!("neg-mul"; "(neg (* ?a ?b))" => "(* (neg ?a) ?b)"),
        rw!("mul-neg"; "(* (neg ?a) ?b)" => "(neg (* ?a ?b))"),
        rw!("neg-div"; "(neg (/ ?a ?b))" => "(/ (neg ?a) ?b)"),
        rw!("div-neg"; "(/ (neg ?a) ?b)" => "(neg (/ ?a ?b))"),
        rw!("div-neg-den"; "(/ ?a (neg ?b))" => "(neg (/ ?a ?b))"),
        rw!("neg-sub"; "(neg (- ?a ?b))" => "(- ?b ?a)"),
        rw!("neg-add"; "(neg (+ ?a ?b))" => "(- (neg ?a) ?b)"),
        rw!("mul-minus-one"; "(* ?a -1.0)" => "(neg ?a)"),
        // Distribution and factoring.
        rw!("distribute"; "(* ?a (+ ?b ?c))" => "(+ (* ?a ?b) (* ?a ?c))"),
        rw!("factor"; "(+ (* ?a ?b) (* ?a ?c))" => "(* ?a (+ ?b ?c))"),
        rw!("factor-sub"; "(- (* ?a ?b) (* ?a ?c))" => "(* ?a (- ?b ?c))"),
        // Reciprocal hoisting: many divisions by one denominator become one division.
        rw!("div-recip"; "(/ ?a ?b)" => "(* ?a (/ 1.0 ?b))"),
        rw!("recip-div"; "(* ?a (/ 1.0 ?b))" => "(/ ?a ?b)"),
        rw!("recip-recip"; "(/ 1.0 (/ 1.0 ?a))" => "?a"),
        rw!("div-div"; "(/ (/ ?a ?b) ?c)" => "(/ ?a (* ?b ?c))"),
        rw!("mul-div"; "(* ?a (/ ?b ?c))" => "(/ (* ?a ?b) ?c)"),
        rw!("div-mul"; "(/ (* ?a ?b) ?c)" => "(* ?a (/ ?b ?c))"),
        // Powers.
        rw!("square"; "(* ?a ?a)" => "(powi ?a 2.0)"),
        rw!("unsquare"; "(powi ?a 2.0)" => "(* ?a ?a)"),
        rw!("cube"; "(* ?a (powi ?a 2.0))" => "(powi ?a 3.0)"),
        rw!("uncube"; "(powi ?a 3.0)" => "(* ?a (powi ?a 2.0))"),
        rw!("fourth"; "(* (powi ?a 2.0) (powi ?a 2.0))" => "(powi ?a 4.0)"),
        rw!("unfourth"; "(powi ?a 4.0)" => "(powi (powi ?a 2.0) 2.0)"),
        rw!("pow-half"; "(pow ?a 0.5)" => "(sqrt ?a)"),
        rw!("pow-three-halves"; "(pow ?a 1.5)" => "(* ?a (sqrt ?a))"),
        rw!("pow-two"; "(pow ?a 2.0)" => "(powi ?a 2.0)"),
        rw!("pow-three"; "(pow ?a 3.0)" => "(powi ?a 3.0)"),
        rw!("pow-minus-one"; "(pow ?a -1.0)" => "(/ 1.0 ?a)"),
        // Trigonometry, parity, abs/min/max.
        rw!("tan-sin-cos"; "(tan ?a)" => "(/ (sin ?a) (cos ?a))"),
        rw!("sin-cos-tan"; "(/ (sin ?a) (cos ?a))" => "(tan ?a)"),
        rw!("sin-odd"; "(sin (neg ?a))" => "(neg (sin ?a))"),
        rw!("cos-even"; "(cos (neg ?a))" => "(cos ?a)"),
        rw!("tan-odd"; "(tan (neg ?a))" => "(neg (tan ?a))"),
        rw!("atan-odd"; "(atan (neg ?a))" => "(neg (atan ?a))"),
        rw!("sinh-odd"; "(sinh (neg ?a))" => "(neg (sinh ?a))"),
        rw!("cosh-even"; "(cosh (neg ?a))" => "(cosh ?a)"),
        rw!("tanh-odd"; "(tanh (neg ?a))" => "(neg (tanh ?a))"),
        rw!("abs-neg"; "(abs (neg ?a))" => "(abs ?a)"),
        rw!("abs-abs"; "(abs (abs ?a))" => "(abs ?a)"),
        rw!("abs-square"; "(abs (powi ?a 2.0))" => "(powi ?a 2.0)"),
        rw!("abs-mul"; "(* (abs ?a) (abs ?b))" => "(abs (* ?a ?b))"),
        rw!("min-self"; "(min ?a ?a)" => "?a"),
        rw!("max-self"; "(max ?a ?a)" => "?a"),
        // Guarded: only where the operand is a finite (non-zero) constant.
        rw!("div-self"; "(/ ?a ?a)" => "1.0" if is_finite_nonzero_const("?a")),
        rw!("mul-zero"; "(* ?a 0.0)" => "0.0" if is_finite_const("?a")),
        rw!("sub-self"; "(- ?a ?a)" => "0.0" if is_finite_const("?a")),
        // Calls removed where the operands allow (atan2 costs ~3 atans here).
        rw!("atan2-positive-x"; "(atan2 ?y ?x)" => "(atan (/ ?y ?x))" if is_positive("?x")),
    ]
}

/// Limits of one saturation.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Maximum e-nodes.
    pub nodes: usize,
    /// Maximum iterations.
    pub iters: usize,
    /// Optional wall-time stop, off by default: the node and iteration limits alone
    /// bound the work, so the same spec gives the same bytes on any machine under any
    /// load. When a time is set and hit, the input is kept and the report says
    /// `timed_out`: a result that depends on the machine, which no cache may keep.
    pub time: Option<Duration>,
    /// Price every trial move of the local search after extraction by a walk of the
    /// whole solution, as the search once did, instead of by what the move changes: the
    /// reference that the incremental pricing is tested against (the same choices), and
    /// several times slower on the large models.
    pub full_walks: bool,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            nodes: 10_000,
            iters: 8,
            time: None,
            full_walks: false,
        }
    }
}

/// What one simplification did.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// Weighted cost before and after.
    pub cost_in: u64,
    /// Weighted cost of the result.
    pub cost_out: u64,
    /// E-nodes at the end.
    pub nodes: usize,
    /// Iterations run.
    pub iters: usize,
    /// Why saturation stopped.
    pub stop: String,
    /// Whether the input was kept (time limit hit, or no improvement).
    pub fell_back: bool,
    /// Whether the optional time stop was hit (then `fell_back` too).
    pub timed_out: bool,
}

/// Integer cost of an e-node (weights in hundredths), so sums are exact and ties are
/// deterministic.
fn node_cost(m: &Math, eg: &EG) -> u64 {
    let w = match m {
        Math::Num(_) | Math::Leaf(_) => return 0,
        Math::Powi([_, n]) => stats::powi_cost(eg[*n].data.map_or(2.0, Num::value) as i32),
        Math::Select(_) => crate::builtins::SELECT_WEIGHT,
        Math::Un(op, _) => op.row().weight,
        Math::Bin(op, _) => op.row().weight,
        Math::Table(..) => crate::builtins::weight("table"),
        Math::TableSlope(..) => crate::builtins::weight("table_slope"),
    };
    (w * 100.0).round() as u64
}

/// Tree-cost extraction (egg's `Extractor`): fast, bottom-up, blind to sharing; the
/// local search of [`improve`] then optimises the shared cost.
struct TreeCost<'a> {
    eg: &'a EG,
}

impl egg::CostFunction<Math> for TreeCost<'_> {
    type Cost = u64;
    fn cost<C>(&mut self, enode: &Math, mut costs: C) -> u64
    where
        C: FnMut(EId) -> u64,
    {
        let own = node_cost(enode, self.eg);
        egg::Language::fold(enode, own, |sum, id| sum.saturating_add(costs(id)))
    }
}

/// The chosen e-node of every e-class.
fn extract(eg: &EG) -> HashMap<EId, Math> {
    let ex = egg::Extractor::new(eg, TreeCost { eg });
    eg.classes()
        .map(|c| (c.id, ex.find_best_node(c.id).clone()))
        .collect()
}

/// The summed cost of the e-classes reachable from `roots` under `choice` (indexed by
/// e-class id), and those classes; `None` when the choice is cyclic. `state` is scratch
/// space of the same length (0 = unvisited, 1 = on the stack, 2 = done).
fn global_cost(
    eg: &EG,
    roots: &[EId],
    choice: &[Option<Math>],
    state: &mut [u8],
    order: &mut Vec<EId>,
) -> Option<u64> {
    state.fill(0);
    order.clear();
    let mut cost = 0u64;
    let mut stack: Vec<(EId, bool)> = roots.iter().rev().map(|r| (eg.find(*r), false)).collect();
    while let Some((c, expanded)) = stack.pop() {
        let ci = usize::from(c);
        if expanded {
            state[ci] = 2;
            order.push(c);
            continue;
        }
        match state[ci] {
            2 => continue,
            1 => return None,
            _ => {}
        }
        state[ci] = 1;
        let node = choice[ci].as_ref()?;
        cost += node_cost(node, eg);
        stack.push((c, true));
        for k in egg::Language::children(node) {
            let k = eg.find(*k);
            match state[usize::from(k)] {
                2 => {}
                1 => return None,
                _ => stack.push((k, false)),
            }
        }
    }
    Some(cost)
}

/// Reference counts of the solution's classes (edges from live classes, plus one per
/// root), so that a trial move costs what it changes rather than a walk of the whole
/// solution: a class is live while its count is positive, and the live classes' summed
/// node cost is kept as they come and go.
struct Live {
    rc: Vec<u32>,
    cost: u64,
    /// `(class, count before)` of every change of the trial under way.
    undo: Vec<(usize, u32)>,
    cost_before: u64,
    stack: Vec<EId>,
}

impl Live {
    /// The counts of the solution whose reachable classes are `reach` (from
    /// [`global_cost`]), of summed cost `cost`.
    fn new(eg: &EG, roots: &[EId], choice: &[Option<Math>], reach: &[EId], cost: u64) -> Live {
        let mut rc = vec![0u32; choice.len()];
        for r in roots {
            rc[usize::from(eg.find(*r))] += 1;
        }
        for &c in reach {
            if let Some(n) = &choice[usize::from(c)] {
                for k in egg::Language::children(n) {
                    rc[usize::from(eg.find(*k))] += 1;
                }
            }
        }
        Live {
            rc,
            cost,
            undo: Vec::new(),
            cost_before: cost,
            stack: Vec::new(),
        }
    }

    /// Adds (`add`) or removes an edge to each child of `node`: a class that comes
    /// alive brings its own choice's edges and cost with it, one that dies takes them.
    fn shift_edges(&mut self, eg: &EG, choice: &[Option<Math>], node: &Math, add: bool) {
        self.stack
            .extend(egg::Language::children(node).iter().map(|k| eg.find(*k)));
        while let Some(c) = self.stack.pop() {
            let ci = usize::from(c);
            let before = self.rc[ci];
            // Every removed edge was counted (the counts follow each live class's
            // current choice), so a count is never below one here; the guard only keeps
            // a broken count from walking a cycle forever.
            if !add && before == 0 {
                continue;
            }
            self.undo.push((ci, before));
            self.rc[ci] = if add { before + 1 } else { before - 1 };
            let flipped = if add { before == 0 } else { before == 1 };
            if flipped {
                if let Some(n) = &choice[ci] {
                    let w = node_cost(n, eg);
                    self.cost = if add {
                        self.cost + w
                    } else {
                        self.cost.saturating_sub(w)
                    };
                    self.stack
                        .extend(egg::Language::children(n).iter().map(|k| eg.find(*k)));
                }
            }
        }
    }

    fn is_live(&self, c: usize) -> bool {
        self.rc[c] > 0
    }

    fn rollback(&mut self) {
        while let Some((ci, v)) = self.undo.pop() {
            self.rc[ci] = v;
        }
        self.cost = self.cost_before;
    }
}

/// Local search on top of the per-class choice, judged by the global (shared) cost: for
/// each e-class `r`, switch every class of the solution that has an alternative using `r`
/// to that alternative at once, and keep the move if the whole solution got cheaper. This
/// finds what a per-class choice cannot, e.g. one reciprocal shared by many divisions.
///
/// A trial is priced by reference counts ([`Live`]), in what it changes; only one that
/// looks cheaper is walked in full ([`global_cost`], which also refuses a cyclic choice),
/// so the search decides as a full walk of every trial would, at a twelfth of the cost
/// (vehicle14_tir compiles in 0.46 s instead of 5.6 s, every model of `model-spec/` in
/// 5.2 s instead of 33 s, release build; the same artifacts for each). A trial that
/// closes a cycle which a later switch of the same move cuts off could be overpriced and
/// refused where a full walk would keep it; that move is then missed, the result is
/// still a valid, acyclic choice.
fn improve(eg: &EG, roots: &[EId], choice: &mut HashMap<EId, Math>, full_walks: bool) {
    let len = eg
        .classes()
        .map(|c| usize::from(c.id))
        .max()
        .map_or(0, |m| m + 1);
    let mut dense: Vec<Option<Math>> = vec![None; len];
    for (k, v) in choice.iter() {
        dense[usize::from(*k)] = Some(v.clone());
    }
    let mut state = vec![0u8; len];
    let mut reach = Vec::new();
    let Some(mut best) = global_cost(eg, roots, &dense, &mut state, &mut reach) else {
        return;
    };
    let mut live = Live::new(eg, roots, &dense, &reach, best);
    let mut trial_order = Vec::new();
    let mut was_live = Vec::new();
    for _pass in 0..3 {
        let mut improved = false;
        let mut users: BTreeMap<EId, BTreeMap<EId, Math>> = BTreeMap::new();
        for &u in &reach {
            let current = dense[usize::from(u)]
                .as_ref()
                .expect("reachable classes are chosen");
            for n in &eg[u].nodes {
                if n == current {
                    continue;
                }
                for k in egg::Language::children(n) {
                    let k = eg.find(*k);
                    let slot = users.entry(k).or_default();
                    let better = slot
                        .get(&u)
                        .is_none_or(|old| node_cost(n, eg) < node_cost(old, eg));
                    if better {
                        slot.insert(u, n.clone());
                    }
                }
            }
        }
        for switches in users.values() {
            let saved: Vec<(usize, Option<Math>)> = switches
                .iter()
                .map(|(u, n)| {
                    let ui = usize::from(*u);
                    (ui, dense[ui].replace(n.clone()))
                })
                .collect();
            // Every new edge first, then every old one goes: a class that the move keeps
            // (reached by old and new choices) never dies and comes back on the way.
            was_live.clear();
            was_live.extend(saved.iter().filter(|(ui, _)| live.is_live(*ui)).cloned());
            for (ui, _) in &was_live {
                let n = dense[*ui].as_ref().expect("switched to a node");
                live.cost += node_cost(n, eg);
                live.shift_edges(eg, &dense, n, true);
            }
            for (_, old) in &was_live {
                if let Some(old) = old {
                    live.cost = live.cost.saturating_sub(node_cost(old, eg));
                    live.shift_edges(eg, &dense, old, false);
                }
            }
            let verdict = if full_walks || live.cost < best {
                let g = global_cost(eg, roots, &dense, &mut state, &mut trial_order);
                g.filter(|&c| c < best)
            } else {
                None
            };
            match verdict {
                Some(c) => {
                    best = c;
                    std::mem::swap(&mut reach, &mut trial_order);
                    // Recounted from the walk: a cycle the move closed and cut off
                    // again would otherwise stay counted.
                    live = Live::new(eg, roots, &dense, &reach, best);
                    improved = true;
                }
                None => {
                    live.rollback();
                    for (ui, n) in saved {
                        dense[ui] = n;
                    }
                }
            }
        }
        if !improved {
            break;
        }
    }
    for (i, n) in dense.into_iter().enumerate() {
        if let Some(n) = n {
            choice.insert(EId::from(i), n);
        }
    }
}

/// The weighted cost (hundredths) of the nodes of `g` reachable from `roots`.
pub fn cost_of(g: &Graph, roots: &[Id]) -> u64 {
    (Counts::of(g, roots).weighted() * 100.0).round() as u64
}

/// Simplifies the expressions `roots` of `g` together; returns a new graph and roots.
pub fn simplify(g: &Graph, roots: &[Id], limits: &Limits) -> (Graph, Vec<Id>, Report) {
    let mut eg: EG = EGraph::new(ConstFold);
    let mut map: HashMap<Id, EId> = HashMap::new();
    for id in g.reachable(roots) {
        let m = match g.node(id) {
            Node::Const(b) => Math::Num(Num(b)),
            Node::Bool(b) => Math::Leaf(Symbol::from(if b { "true" } else { "false" })),
            Node::Time => Math::Leaf(Symbol::from("t")),
            Node::State(i) => Math::Leaf(Symbol::from(format!("x{i}"))),
            Node::Input(i) => Math::Leaf(Symbol::from(format!("u{i}"))),
            Node::Param(i) => Math::Leaf(Symbol::from(format!("p{i}"))),
            Node::Arg(i) => Math::Leaf(Symbol::from(format!("a{i}"))),
            Node::Un(op, a) => Math::Un(op, [map[&a]]),
            Node::Bin(op, a, b) => Math::Bin(op, [map[&a], map[&b]]),
            Node::Powi(a, n) => {
                let n = eg.add(Math::Num(Num(f64::from(n).to_bits())));
                Math::Powi([map[&a], n])
            }
            Node::Select(c, a, b) => Math::Select([map[&c], map[&a], map[&b]]),
            Node::Table(k, a) => Math::Table(k, [map[&a]]),
            Node::TableSlope(k, a) => Math::TableSlope(k, [map[&a]]),
        };
        let e = eg.add(m);
        map.insert(id, e);
    }
    let eroots: Vec<EId> = roots.iter().map(|r| map[r]).collect();
    let cost_in = cost_of(g, roots);
    let trace = std::env::var_os("SYMDYN_TRACE").is_some();
    let t0 = std::time::Instant::now();
    let runner = Runner::default()
        .with_egraph(eg)
        .with_node_limit(limits.nodes)
        .with_iter_limit(limits.iters)
        // egg always has a clock; without a stop of ours it is set beyond any run.
        .with_time_limit(limits.time.unwrap_or(Duration::MAX))
        .run(&rules());
    let mut report = Report {
        cost_in,
        cost_out: cost_in,
        nodes: runner.egraph.total_number_of_nodes(),
        iters: runner.iterations.len(),
        stop: format!("{:?}", runner.stop_reason),
        fell_back: true,
        timed_out: false,
    };
    if matches!(runner.stop_reason, Some(egg::StopReason::TimeLimit(_))) {
        report.timed_out = true;
        return (g.clone(), roots.to_vec(), report);
    }
    let eg = &runner.egraph;
    let t1 = std::time::Instant::now();
    let mut choice = extract(eg);
    let t2 = std::time::Instant::now();
    improve(eg, &eroots, &mut choice, limits.full_walks);
    if trace {
        eprintln!(
            "egg: saturate {:?}, extract {:?}, improve {:?}, {} e-nodes",
            t1 - t0,
            t2 - t1,
            t2.elapsed(),
            eg.total_number_of_nodes()
        );
    }
    let mut out = g.with_tables_of(true);
    let mut memo: HashMap<EId, Id> = HashMap::new();
    let mut new_roots = Vec::new();
    for r in &eroots {
        match rebuild(eg, &choice, eg.find(*r), &mut out, &mut memo) {
            Some(id) => new_roots.push(id),
            None => return (g.clone(), roots.to_vec(), report),
        }
    }
    // A let that survived keeps its name on whatever node now computes its class.
    for (id, name) in g.labels() {
        if let Some(new) = map.get(&id).and_then(|e| memo.get(&eg.find(*e))) {
            out.label(*new, name);
        }
    }
    let cost_out = cost_of(&out, &new_roots);
    if cost_out > cost_in {
        return (g.clone(), roots.to_vec(), report);
    }
    report.cost_out = cost_out;
    report.fell_back = false;
    (out, new_roots, report)
}

/// Rebuilds the chosen term of e-class `root` into `out`; `None` when a class has no
/// choice, a leaf is malformed or the choice is cyclic. Post-order on an explicit stack:
/// an extracted term can be as deep as the spec's longest sum.
fn rebuild(
    eg: &EG,
    choice: &HashMap<EId, Math>,
    root: EId,
    out: &mut Graph,
    memo: &mut HashMap<EId, Id>,
) -> Option<Id> {
    let mut open: HashSet<EId> = HashSet::new();
    let mut stack = vec![(root, false)];
    while let Some((c, ready)) = stack.pop() {
        if memo.contains_key(&c) {
            continue;
        }
        let node = choice.get(&c)?;
        if !ready {
            if !open.insert(c) {
                return None;
            }
            stack.push((c, true));
            // A `powi` exponent is read from its class's constant, not rebuilt.
            let kids = match node {
                Math::Powi([a, _]) => std::slice::from_ref(a),
                n => egg::Language::children(n),
            };
            // Reversed, so the first operand is built first, as it always was (ids,
            // hence temporaries' names, stay as they were).
            for k in kids.iter().rev() {
                let k = eg.find(*k);
                if !memo.contains_key(&k) {
                    stack.push((k, false));
                }
            }
            continue;
        }
        open.remove(&c);
        let kid = |k: &EId| memo.get(&eg.find(*k)).copied();
        let id = match node {
            Math::Num(n) => out.constant(n.value()),
            Math::Leaf(s) => {
                let s = s.as_str();
                let idx = |p: &str| s[p.len()..].parse::<u32>().ok();
                match s {
                    "t" => out.leaf(Node::Time),
                    "true" => out.boolean(true),
                    "false" => out.boolean(false),
                    _ if s.starts_with('x') => out.leaf(Node::State(idx("x")?)),
                    _ if s.starts_with('u') => out.leaf(Node::Input(idx("u")?)),
                    _ if s.starts_with('p') => out.leaf(Node::Param(idx("p")?)),
                    _ if s.starts_with('a') => out.leaf(Node::Arg(idx("a")?)),
                    _ => return None,
                }
            }
            Math::Powi([a, n]) => {
                let a = kid(a)?;
                let n = eg[eg.find(*n)].data?.value();
                out.powi(a, n as i32)
            }
            Math::Select([c, a, b]) => {
                let (c, a, b) = (kid(c)?, kid(a)?, kid(b)?);
                out.select(c, a, b)
            }
            Math::Un(op, [a]) => {
                let a = kid(a)?;
                out.un(*op, a)
            }
            Math::Bin(op, [a, b]) => {
                let (a, b) = (kid(a)?, kid(b)?);
                out.bin(*op, a, b)
            }
            Math::Table(k, [a]) => {
                let a = kid(a)?;
                out.table(*k, a)
            }
            Math::TableSlope(k, [a]) => {
                let a = kid(a)?;
                out.table_slope(*k, a)
            }
        };
        memo.insert(c, id);
    }
    memo.get(&root).copied()
}
