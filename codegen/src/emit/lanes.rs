//! Lane packing: independent calls of the same maths function, above all the four
//! corners' copies of a tyre formula, grouped so that a target emits each group as one
//! call of a lane kernel over `[f64; N]` (`emit/kernels.rs`), which LLVM vectorizes.
//!
//! Which calls go together: the same function at the same *call depth* (the most
//! transcendental calls on any path from the leaves to the node, its own included).
//! Two calls of one depth cannot depend on each other, and no two groups can wait on
//! each other (that would need a path from a deeper call to a shallower one), so the
//! groups always schedule. Within a depth, calls are ordered by the shape of their
//! subgraph (operations only, leaves alike), so that corresponding corners meet.
//!
//! [`schedule`] orders one block (the nodes a block computes unconditionally) as units,
//! a node or a group, topologically, each as early as its operands allow in id order.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap, HashMap, HashSet};

use crate::builtins::RustForm;
use crate::ir::{Graph, Id, Node};

/// The std names of the functions symdyn has kernels (scalar and lane) for.
pub(crate) const KERNELS: [&str; 7] = ["atan", "atan2", "sin", "cos", "exp", "tanh", "ln"];

/// The kernels with a four-lane AVX2 form (`emit/kernels_avx2.rs`: `symdyn_{k}_wide`).
pub(crate) const WIDE: [&str; 5] = ["atan", "exp", "sin", "cos", "sincos"];

/// Lanes per group: four corners; SSE2 packs them two by two.
const WIDTH: usize = 4;

/// The kernel function a node calls, if it is one of [`KERNELS`].
pub(crate) fn kernel_of(g: &Graph, id: Id) -> Option<&'static str> {
    let std = match g.node(id) {
        Node::Un(op, _) => match op.row().rust {
            RustForm::Math { std, .. } => std,
            _ => return None,
        },
        Node::Bin(op, _, _) => match op.row().rust {
            RustForm::Math { std, .. } => std,
            _ => return None,
        },
        _ => return None,
    };
    KERNELS.contains(&std).then_some(std)
}

/// Per-node facts of one graph that grouping reads: call depth, subgraph shape, height
/// and size.
pub(crate) struct Shapes {
    depth: Vec<u32>,
    shape: Vec<u64>,
    /// The longest path from a leaf (a leaf 0): a node is higher than all it reads, so
    /// nodes of one height are independent.
    height: Vec<u32>,
    /// Operations in the subgraph as a tree (saturating): how much a pack seeds.
    size: Vec<u32>,
    /// Whether a sin and a cos of one argument become one `sincos` unit (the inline
    /// kernels share the reduction and both polynomials; a call tier leaves the pair
    /// to the compiler, which calls the platform's `sincos`).
    pub(crate) sincos: bool,
    /// Whether the arithmetic of isomorphic subgraphs (the corners' copies of a tyre
    /// formula) is packed into lanes as well ([`Unit::Pack`]); only a target with the
    /// lane helpers of `emit/kernels_avx2.rs` sets it.
    pub(crate) packs: bool,
}

impl Shapes {
    /// Both facts for every node, in one pass in id (topological) order.
    pub(crate) fn new(g: &Graph) -> Self {
        let n = g.len();
        let mut depth = vec![0u32; n];
        let mut shape = vec![0u64; n];
        let mut height = vec![0u32; n];
        let mut size = vec![0u32; n];
        for i in 0..n {
            let id = Id(i as u32);
            let node = g.node(id);
            let mut d = 0;
            // FNV-1a over the node's kind and its children's shapes: leaves all look alike,
            // so the front-left tyre has the shape of the rear-right one.
            let mut h: u64 = 0xcbf2_9ce4_8422_2325;
            let mut mix = |v: u64| {
                h ^= v;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            };
            match node {
                Node::Un(op, _) => mix(1 + op as u64),
                Node::Bin(op, _, _) => mix(1_000 + op as u64),
                Node::Powi(_, k) => mix(2_000u64.wrapping_add(k as u64)),
                Node::Select(..) => mix(3_000),
                Node::Table(k, _) => mix(4_000 + u64::from(k)),
                Node::TableSlope(k, _) => mix(5_000 + u64::from(k)),
                _ => mix(0),
            }
            let (mut hi, mut sz) = (0u32, 0u32);
            for c in node.children() {
                d = d.max(depth[c.idx()]);
                mix(shape[c.idx()]);
                hi = hi.max(height[c.idx()]);
                sz = sz.saturating_add(size[c.idx()]);
            }
            depth[i] = d + u32::from(kernel_of(g, id).is_some());
            shape[i] = h;
            if !node.is_leaf() {
                height[i] = hi + 1;
                size[i] = sz.saturating_add(1);
            }
        }
        Shapes {
            depth,
            shape,
            height,
            size,
            sincos: false,
            packs: false,
        }
    }
}

/// One statement of a scheduled block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Unit {
    /// A node on its own.
    One(Id),
    /// Calls of one kernel (`KERNELS`), 2 to 4 of them, computed as one lane call; for
    /// `"sincos"`, 1 to 4 sins, then the cos of each one's argument in the same order.
    Group(&'static str, Vec<Id>),
    /// 2 to 4 nodes of one operation ([`pack_op`]), in lane order, computed as one
    /// lane operation: lane `i` of an operand is the `i`-th member's.
    Pack(Pack),
}

impl Unit {
    /// The nodes the unit binds (a group's in id order, a pack's in lane order).
    pub(crate) fn ids(&self) -> &[Id] {
        match self {
            Unit::One(id) => std::slice::from_ref(id),
            Unit::Group(_, ids) => ids,
            Unit::Pack(p) => &p.ids,
        }
    }
}

/// The lane operations a pack can be: each gives every lane the bits of the scalar
/// operation (IEEE arithmetic, sign bits, `min`/`max` lane by lane; `powi` as the
/// products std's `powi` computes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum PackOp {
    /// `+`, `-`, `*`, `/`, `min`, `max` of two operands.
    Bin(crate::ir::Op2),
    /// `-x`, `abs`, `sqrt`.
    Un(crate::ir::Op1),
    /// `powi(x, k)` for k in -2, -1, 2, 3, 4.
    Powi(i32),
    /// `<`, `<=`, `>`, `>=`, `==`, `!=` of two numbers: a lane mask.
    Cmp(crate::ir::Op2),
    /// `if c { a } else { b }` of numbers whose arms the block computes anyway: a blend.
    Select,
}

impl PackOp {
    /// The lane helper of a `Bin` or `Un` (`symdyn_v{name}_wide`); `powi` is products.
    pub(crate) fn helper(self) -> &'static str {
        use crate::ir::{Op1, Op2};
        match self {
            PackOp::Bin(Op2::Add) => "add",
            PackOp::Bin(Op2::Sub) => "sub",
            PackOp::Bin(Op2::Mul) => "mul",
            PackOp::Bin(Op2::Div) => "div",
            PackOp::Bin(Op2::Min) => "min",
            PackOp::Bin(Op2::Max) => "max",
            PackOp::Un(Op1::Neg) => "neg",
            PackOp::Un(Op1::Abs) => "abs",
            PackOp::Un(Op1::Sqrt) => "sqrt",
            PackOp::Powi(_) => "mul",
            PackOp::Cmp(_) => "cmp",
            PackOp::Select => "sel",
            other => unreachable!("{other:?} is no pack operation"),
        }
    }
}

/// The lane operation of `id`, if it can be in a pack.
pub(crate) fn pack_op(g: &Graph, id: Id) -> Option<PackOp> {
    use crate::ir::{Op1, Op2};
    match g.node(id) {
        Node::Bin(op, _, _)
            if matches!(
                op,
                Op2::Add | Op2::Sub | Op2::Mul | Op2::Div | Op2::Min | Op2::Max
            ) && !g.is_bool(id) =>
        {
            Some(PackOp::Bin(op))
        }
        Node::Un(op, _) if matches!(op, Op1::Neg | Op1::Abs | Op1::Sqrt) => Some(PackOp::Un(op)),
        Node::Powi(_, k) if matches!(k, -2 | -1 | 2 | 3 | 4) => Some(PackOp::Powi(k)),
        Node::Bin(op, a, _)
            if matches!(
                op,
                Op2::Lt | Op2::Le | Op2::Gt | Op2::Ge | Op2::Eq | Op2::Ne
            ) && !g.is_bool(a) =>
        {
            Some(PackOp::Cmp(op))
        }
        Node::Select(..) if !g.is_bool(id) => Some(PackOp::Select),
        _ => None,
    }
}

/// An unlabelled pack seeds only from subgraphs of at least this many operations: below
/// it, gathering the operands into lanes costs what the lanes save.
const SEED_SIZE: u32 = 4;

/// Lanes a pack fills at least. Measured (rhs, packs on against off, in one binary):
/// with pairs too the 18-DOF sedan ran at 0.87-0.90x and the Magic Formula car at
/// 0.92-0.93x; with three or four lanes at 0.85-0.87x and 0.93-0.95x (a pair pays its
/// gathers and extracts for two lanes' worth).
const MIN_LANES: usize = 3;

/// Forms the packs of one block.
struct Packer<'a> {
    g: &'a Graph,
    shapes: &'a Shapes,
    cand: &'a HashSet<Id>,
    packed: HashSet<Id>,
    out: Vec<Pack>,
}

/// A pack: its members in lane order, and for each lane whether its (commutative)
/// operands are read swapped, so that lane by lane the operands line up.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Pack {
    pub(crate) ids: Vec<Id>,
    pub(crate) swap: Vec<bool>,
}

impl Packer<'_> {
    fn free(&self, id: Id) -> bool {
        self.cand.contains(&id) && !self.packed.contains(&id)
    }

    /// Whether no member of `ids` is reachable from another (they can run side by side).
    fn independent(&self, ids: &[Id]) -> bool {
        let lo = *ids.iter().min().expect("members");
        let mut seen = HashSet::new();
        for &m in ids {
            let mut stack: Vec<Id> = self.g.node(m).children().collect();
            while let Some(c) = stack.pop() {
                if c < lo || !seen.insert((m, c)) {
                    continue;
                }
                if ids.contains(&c) {
                    return false;
                }
                stack.extend(self.g.node(c).children());
            }
        }
        true
    }

    /// Packs `ids` (distinct, free, one operation) if they are independent, then their
    /// operands, position by position, as far as those line up.
    fn pack(&mut self, ids: Vec<Id>, swap: Vec<bool>) {
        if ids.len() < MIN_LANES || !self.independent(&ids) {
            return;
        }
        self.packed.extend(ids.iter().copied());
        let node0 = self.g.node(ids[0]);
        let arity = node0.children().count();
        let operand = |g: &Graph, id: Id, pos: usize, sw: bool| {
            let p = if sw { 1 - pos } else { pos };
            g.node(id).children().nth(p).expect("same arity")
        };
        let mut subs = Vec::new();
        for pos in 0..arity {
            let cs: Vec<Id> = ids
                .iter()
                .zip(&swap)
                .map(|(&id, &sw)| operand(self.g, id, pos, sw))
                .collect();
            subs.push(cs);
        }
        self.out.push(Pack { ids, swap });
        for cs in subs {
            let mut uniq: Vec<Id> = Vec::with_capacity(cs.len());
            for c in cs {
                if !uniq.contains(&c) {
                    uniq.push(c);
                }
            }
            let Some(op) = pack_op(self.g, uniq[0]) else {
                continue;
            };
            // Operands correspond when they hold one spec `let`, or when their subgraphs
            // have one shape: one operation alone pairs unrelated nodes (a product of
            // one corner with a product of another corner's other term), and such packs
            // wait on each other.
            let like = |c: Id| match (self.g.label_of(c), self.g.label_of(uniq[0])) {
                (Some(a), Some(b)) => a == b,
                _ => self.shapes.shape[c.idx()] == self.shapes.shape[uniq[0].idx()],
            };
            if !uniq
                .iter()
                .all(|&c| self.free(c) && pack_op(self.g, c) == Some(op) && like(c))
            {
                continue;
            }
            let swap = self.line_up(&uniq);
            self.pack(uniq, swap);
        }
    }

    /// For commutative members, which lanes to read swapped so that each lane's first
    /// operand is most like the first lane's (same operation and shape, else operation).
    fn line_up(&self, ids: &[Id]) -> Vec<bool> {
        use crate::ir::Op2;
        let Node::Bin(Op2::Add | Op2::Mul, a0, _) = self.g.node(ids[0]) else {
            return vec![false; ids.len()];
        };
        let shape = |x: Id| self.shapes.shape[x.idx()];
        let score = |x: Id| match (
            pack_op(self.g, x) == pack_op(self.g, a0),
            shape(x) == shape(a0),
        ) {
            (true, true) => 2,
            (true, false) => 1,
            _ => 0,
        };
        ids.iter()
            .map(|&id| match self.g.node(id) {
                Node::Bin(_, a, b) => score(b) > score(a),
                _ => false,
            })
            .collect()
    }
}

/// The packs of one block (`cand`: the nodes that may be packed). Seeds are the nodes of
/// one spec `let` and one operation (the corners' `Fx`, `mu_y`, ...), the tallest first,
/// then unnamed isomorphic subgraphs (same operations and shape, leaves aside); each
/// pack's operands are packed in the same lane order, position by position, wherever
/// they have one operation (a commutative lane's operands swapped to line up), so that
/// a pack reads its operands' pack whole. Lanes are in id order, which follows the
/// corners' order in the sums that read them.
fn packs(g: &Graph, shapes: &Shapes, nodes: &[Id], cand: &HashSet<Id>) -> Vec<Pack> {
    let mut named: HashMap<(&str, PackOp), Vec<Id>> = HashMap::new();
    let mut shaped: HashMap<(u64, Option<PackOp>), Vec<Id>> = HashMap::new();
    for &id in nodes {
        if !cand.contains(&id) {
            continue;
        }
        let op = pack_op(g, id).expect("candidates are packable");
        match g.label_of(id) {
            Some(l) => named.entry((l, op)).or_default().push(id),
            None if shapes.size[id.idx()] >= SEED_SIZE => shaped
                .entry((shapes.shape[id.idx()], Some(op)))
                .or_default()
                .push(id),
            None => {}
        }
    }
    let tallest = |b: &Vec<Id>| b.iter().map(|i| shapes.height[i.idx()]).max().unwrap_or(0);
    let mut first: Vec<Vec<Id>> = named.into_values().filter(|b| b.len() >= 2).collect();
    first.sort_by_key(|b| (Reverse(tallest(b)), b[0]));
    let mut then: Vec<Vec<Id>> = shaped.into_values().filter(|b| b.len() >= 2).collect();
    then.sort_by_key(|b| (Reverse(b.len().min(WIDTH)), Reverse(tallest(b)), b[0]));
    let mut p = Packer {
        g,
        shapes,
        cand,
        packed: HashSet::new(),
        out: Vec::new(),
    };
    for bucket in first.into_iter().chain(then) {
        let free: Vec<Id> = bucket.into_iter().filter(|&id| p.free(id)).collect();
        for chunk in free.chunks(WIDTH) {
            let swap = p.line_up(chunk);
            p.pack(chunk.to_vec(), swap);
        }
    }
    p.out
}

/// The nodes of `set` that `id` needs first: its children in `set`, and for a select
/// also the ones its branch blocks read (through the nodes only a branch computes).
fn deps(g: &Graph, id: Id, set: &HashSet<Id>, avail: &HashSet<Id>) -> Vec<Id> {
    let node = g.node(id);
    if !matches!(node, Node::Select(..)) {
        return node.children().filter(|c| set.contains(c)).collect();
    }
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    let mut stack: Vec<Id> = node.children().collect();
    while let Some(c) = stack.pop() {
        if !seen.insert(c) {
            continue;
        }
        if set.contains(&c) {
            out.push(c);
        } else if !avail.contains(&c) && !g.node(c).is_leaf() {
            stack.extend(g.node(c).children());
        }
    }
    out.sort();
    out
}

/// `nodes` (one block, in id order) as units: the kernel calls grouped, `tail` (the
/// value of a branch block) left alone, the order topological.
pub(crate) fn schedule(
    g: &Graph,
    shapes: &Shapes,
    nodes: &[Id],
    avail: &HashSet<Id>,
    tail: Option<Id>,
) -> Vec<Unit> {
    let set: HashSet<Id> = nodes.iter().copied().collect();
    let mut units: Vec<Unit> = Vec::new();
    let mut unit_of: HashMap<Id, usize> = HashMap::new();
    // Packs first; then the kernel calls group by call depth.
    if shapes.packs {
        let cand: HashSet<Id> = nodes
            .iter()
            .copied()
            .filter(|&id| {
                Some(id) != tail
                    && match g.node(id) {
                        // A blend computes both arms: only arms that are there anyway.
                        Node::Select(_, a, b) => {
                            let here = |x: Id| {
                                g.node(x).is_leaf() || avail.contains(&x) || set.contains(&x)
                            };
                            here(a) && here(b) && pack_op(g, id).is_some()
                        }
                        _ => pack_op(g, id).is_some(),
                    }
            })
            .collect();
        for p in packs(g, shapes, nodes, &cand) {
            for &id in &p.ids {
                unit_of.insert(id, units.len());
            }
            units.push(Unit::Pack(p));
        }
    }
    let mut buckets: BTreeMap<(&'static str, u32), Vec<Id>> = BTreeMap::new();
    // The cos partner of each sin that has one in this block (same operand).
    let mut partner: HashMap<Id, Id> = HashMap::new();
    if shapes.sincos {
        let mut cos_of: HashMap<Id, Id> = HashMap::new();
        for &id in nodes {
            if let (Some("cos"), Node::Un(_, a)) = (kernel_of(g, id), g.node(id)) {
                if Some(id) != tail && !unit_of.contains_key(&id) {
                    cos_of.entry(a).or_insert(id);
                }
            }
        }
        for &id in nodes {
            if let (Some("sin"), Node::Un(_, a)) = (kernel_of(g, id), g.node(id)) {
                if Some(id) != tail && !unit_of.contains_key(&id) {
                    if let Some(c) = cos_of.remove(&a) {
                        partner.insert(id, c);
                    }
                }
            }
        }
    }
    let paired: HashSet<Id> = partner.values().copied().collect();
    for &id in nodes {
        if Some(id) == tail || paired.contains(&id) || unit_of.contains_key(&id) {
            continue;
        }
        if partner.contains_key(&id) {
            buckets
                .entry(("sincos", shapes.depth[id.idx()]))
                .or_default()
                .push(id);
        } else if let Some(k) = kernel_of(g, id) {
            buckets
                .entry((k, shapes.depth[id.idx()]))
                .or_default()
                .push(id);
        }
    }
    for ((k, _), mut ids) in buckets {
        ids.sort_by_key(|id| (shapes.shape[id.idx()], *id));
        for chunk in ids.chunks(WIDTH) {
            // A lone pair still shares its reduction; a lone call gains nothing.
            if chunk.len() < 2 && k != "sincos" {
                continue;
            }
            let mut members = chunk.to_vec();
            members.sort();
            if k == "sincos" {
                let coses: Vec<Id> = members.iter().map(|s| partner[s]).collect();
                members.extend(coses);
            }
            for &id in &members {
                unit_of.insert(id, units.len());
            }
            units.push(Unit::Group(k, members));
        }
    }
    if units.is_empty() {
        return nodes.iter().map(|&id| Unit::One(id)).collect();
    }
    for &id in nodes {
        if let std::collections::hash_map::Entry::Vacant(e) = unit_of.entry(id) {
            e.insert(units.len());
            units.push(Unit::One(id));
        }
    }
    loop {
        match order(g, &units, &unit_of, &set, avail) {
            Ok(order) => return order.into_iter().map(|u| units[u].clone()).collect(),
            // Packs seeded apart can wait on each other (lane 0 of one on lane 1 of the
            // other and back): the last such pack goes back to single nodes.
            Err((left, from)) => {
                // Walk back along unscheduled dependencies until a unit repeats: a cycle.
                let mut seen: HashMap<usize, usize> = HashMap::new();
                let mut path = Vec::new();
                let mut u = left[0];
                while !seen.contains_key(&u) {
                    seen.insert(u, path.len());
                    path.push(u);
                    u = *from[u]
                        .iter()
                        .find(|&&d| left.binary_search(&d).is_ok())
                        .expect("a waiting unit waits on a waiting unit");
                }
                let u = path[seen[&u]..]
                    .iter()
                    .copied()
                    .filter(|&u| matches!(units[u], Unit::Pack(_)))
                    .max_by_key(|&u| units[u].ids().iter().min().copied())
                    .expect("lane groups of one call depth cannot wait on each other");
                let Unit::Pack(p) = std::mem::replace(&mut units[u], Unit::One(Id(0))) else {
                    unreachable!("a pack")
                };
                units[u] = Unit::One(p.ids[0]);
                for &id in &p.ids[1..] {
                    unit_of.insert(id, units.len());
                    units.push(Unit::One(id));
                }
            }
        }
    }
}

/// Units that wait on each other (sorted), and what every unit reads (by unit).
type Waiting = (Vec<usize>, Vec<Vec<usize>>);

/// The units in a topological order (Kahn's algorithm, the ready unit with the smallest
/// id first: the order of the scalar code wherever no group intervenes), or the units
/// left over when some wait on each other.
fn order(
    g: &Graph,
    units: &[Unit],
    unit_of: &HashMap<Id, usize>,
    set: &HashSet<Id>,
    avail: &HashSet<Id>,
) -> Result<Vec<usize>, Waiting> {
    let mut needs = vec![0usize; units.len()];
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); units.len()];
    let mut deps_of: Vec<Vec<usize>> = Vec::with_capacity(units.len());
    for (u, unit) in units.iter().enumerate() {
        let mut from: Vec<usize> = unit
            .ids()
            .iter()
            .flat_map(|&id| deps(g, id, set, avail))
            .map(|d| unit_of[&d])
            .filter(|&d| d != u)
            .collect();
        from.sort();
        from.dedup();
        needs[u] = from.len();
        for &d in &from {
            users[d].push(u);
        }
        deps_of.push(from);
    }
    let key = |u: usize| *units[u].ids().iter().min().expect("a unit binds a node");
    let mut ready: BinaryHeap<Reverse<(Id, usize)>> = (0..units.len())
        .filter(|&u| needs[u] == 0)
        .map(|u| Reverse((key(u), u)))
        .collect();
    let mut order = Vec::with_capacity(units.len());
    while let Some(Reverse((_, u))) = ready.pop() {
        order.push(u);
        for &v in &users[u] {
            needs[v] -= 1;
            if needs[v] == 0 {
                ready.push(Reverse((key(v), v)));
            }
        }
    }
    if order.len() == units.len() {
        Ok(order)
    } else {
        Err((
            (0..units.len()).filter(|&u| needs[u] > 0).collect(),
            deps_of,
        ))
    }
}

/// What `Model::lane_tallies` finds in one function: lane groups and the calls in
/// them, packs and their nodes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    /// Lane groups (`EmitOptions::lanes`).
    pub groups: usize,
    /// Maths calls in them (a sincos group holds its sins and its cosines).
    pub calls: usize,
    /// Packs (`EmitOptions::packs`).
    pub packs: usize,
    /// Nodes the packs compute four lanes at once.
    pub packed: usize,
}

/// The lane groups and packs of the code computing `roots`, over every block (branch
/// blocks too), as the emitters form them (`sincos`: as the inline kernels pair sin and
/// cos; `packs` as [`Shapes::packs`]): what `--stats` reports.
pub(crate) fn count(g: &Graph, roots: &[Id], sincos: bool, packs: bool) -> Tally {
    fn walk(
        g: &Graph,
        shapes: &Shapes,
        roots: &[Id],
        avail: &HashSet<Id>,
        tail: Option<Id>,
        acc: &mut Tally,
    ) {
        let nodes = super::unconditional(g, roots, avail);
        for unit in schedule(g, shapes, &nodes, avail, tail) {
            match unit {
                Unit::Group(_, ids) => {
                    acc.groups += 1;
                    acc.calls += ids.len();
                }
                Unit::Pack(p) => {
                    acc.packs += 1;
                    acc.packed += p.ids.len();
                }
                Unit::One(_) => {}
            }
        }
        let mut inner = avail.clone();
        inner.extend(nodes.iter().copied());
        for &id in &nodes {
            if let Node::Select(_, a, b) = g.node(id) {
                walk(g, shapes, &[a], &inner, Some(a), acc);
                walk(g, shapes, &[b], &inner, Some(b), acc);
            }
        }
    }
    let mut shapes = Shapes::new(g);
    shapes.sincos = sincos;
    shapes.packs = packs;
    let mut acc = Tally::default();
    walk(g, &shapes, roots, &HashSet::new(), None, &mut acc);
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtins::Op1;

    /// Four atans of independent arguments form one group; an atan of an atan sits
    /// deeper and stays alone; every unit comes after what it reads.
    #[test]
    fn corners_group_and_the_order_stays_topological() {
        let mut g = Graph::new(true);
        let xs: Vec<Id> = (0..4).map(|i| g.leaf(Node::State(i))).collect();
        let two = g.constant(2.0);
        let args: Vec<Id> = xs.iter().map(|&x| g.mul(x, two)).collect();
        let atans: Vec<Id> = args.iter().map(|&a| g.un(Op1::Atan, a)).collect();
        let outer = g.un(Op1::Atan, atans[0]);
        let s1 = g.add(atans[1], atans[2]);
        let sum = g.add(s1, atans[3]);
        let roots = [outer, sum];
        let nodes = super::super::unconditional(&g, &roots, &HashSet::new());
        let shapes = Shapes::new(&g);
        let units = schedule(&g, &shapes, &nodes, &HashSet::new(), None);
        let groups: Vec<&Unit> = units
            .iter()
            .filter(|u| matches!(u, Unit::Group(..)))
            .collect();
        assert_eq!(groups, [&Unit::Group("atan", atans.clone())]);
        let mut done: HashSet<Id> = HashSet::new();
        let mut count = 0;
        for u in &units {
            let ids = u.ids();
            for &id in ids {
                for c in g.node(id).children() {
                    assert!(
                        g.node(c).is_leaf() || done.contains(&c),
                        "{id:?} before {c:?}"
                    );
                }
            }
            count += ids.len();
            done.extend(ids.iter().copied());
        }
        assert_eq!(count, nodes.len());
    }

    /// With `sincos`, a sin and a cos of one argument are one unit (the sins, then their
    /// cosines in the same order), a lone pair included; without it, a group per function.
    #[test]
    fn sin_and_cos_of_one_argument_pair() {
        let mut g = Graph::new(true);
        let xs: Vec<Id> = (0..3).map(|i| g.leaf(Node::State(i))).collect();
        let sins: Vec<Id> = xs.iter().map(|&x| g.un(Op1::Sin, x)).collect();
        let coses: Vec<Id> = xs.iter().map(|&x| g.un(Op1::Cos, x)).collect();
        // A cos without its sin stays a call of its own.
        let y = g.leaf(Node::State(3));
        let lone = g.un(Op1::Cos, y);
        let roots: Vec<Id> = sins.iter().chain(&coses).copied().chain([lone]).collect();
        let nodes = super::super::unconditional(&g, &roots, &HashSet::new());
        let groups = |sincos: bool| -> Vec<Unit> {
            let mut shapes = Shapes::new(&g);
            shapes.sincos = sincos;
            schedule(&g, &shapes, &nodes, &HashSet::new(), None)
                .into_iter()
                .filter(|u| matches!(u, Unit::Group(..)))
                .collect()
        };
        let paired: Vec<Id> = sins.iter().chain(&coses).copied().collect();
        assert_eq!(groups(true), [Unit::Group("sincos", paired)]);
        let mut cos4 = coses.clone();
        cos4.push(lone);
        assert_eq!(
            groups(false),
            [Unit::Group("sin", sins.clone()), Unit::Group("cos", cos4)]
        );
        let one = [sins[0], coses[0]];
        let nodes1 = super::super::unconditional(&g, &one, &HashSet::new());
        let mut shapes = Shapes::new(&g);
        shapes.sincos = true;
        let units = schedule(&g, &shapes, &nodes1, &HashSet::new(), None);
        assert!(units.contains(&Unit::Group("sincos", one.to_vec())));
    }

    /// The units of one block with packs on, and a check that each comes after what it
    /// reads.
    fn packed_units(g: &Graph, roots: &[Id]) -> Vec<Unit> {
        let nodes = super::super::unconditional(g, roots, &HashSet::new());
        let mut shapes = Shapes::new(g);
        shapes.packs = true;
        let units = schedule(g, &shapes, &nodes, &HashSet::new(), None);
        let mut done: HashSet<Id> = HashSet::new();
        for u in &units {
            for &id in u.ids() {
                for c in g.node(id).children() {
                    assert!(
                        g.node(c).is_leaf() || done.contains(&c),
                        "{id:?} before {c:?}"
                    );
                }
            }
            done.extend(u.ids().iter().copied());
        }
        assert_eq!(done.len(), nodes.len());
        units
    }

    /// Four corners' copies of one `let` chain pack lane by lane (the operands in the
    /// members' order, a commuted sum read swapped), the sum across the corners does not,
    /// and a chain of one name (each link reading the last) is no pack.
    #[test]
    fn corners_pack_lane_by_lane() {
        let mut g = Graph::new(true);
        let k = g.leaf(Node::Param(0));
        let one = g.constant(1.0);
        let mut bs = Vec::new();
        let mut as_ = Vec::new();
        for i in 0..4 {
            let x = g.leaf(Node::State(i));
            let a = g.mul(x, k);
            g.label(a, "a");
            let two = g.constant(2.0 + f64::from(i));
            let d = g.div(a, two);
            // Corner 2 writes the sum the other way round.
            let b = if i == 2 { g.add(one, d) } else { g.add(d, one) };
            g.label(b, "b");
            let c = g.un(crate::builtins::Op1::Sqrt, b);
            g.label(c, "c");
            as_.push(a);
            bs.push(c);
        }
        let s1 = g.add(bs[0], bs[1]);
        let s2 = g.add(bs[2], bs[3]);
        let sum = g.add(s1, s2);
        let units = packed_units(&g, &[sum]);
        let packs: Vec<&Pack> = units
            .iter()
            .filter_map(|u| match u {
                Unit::Pack(p) => Some(p),
                _ => None,
            })
            .collect();
        assert!(
            packs.iter().any(|p| p.ids == bs),
            "the sqrt pack: {packs:?}"
        );
        assert!(
            packs.iter().any(|p| p.ids == as_),
            "the product pack: {packs:?}"
        );
        let b_pack = packs
            .iter()
            .find(|p| g.label_of(p.ids[0]) == Some("b"))
            .expect("the sum pack");
        // Read with its swaps, each lane's first operand is the constant where lane 0's is.
        let first = |i: usize| match g.node(b_pack.ids[i]) {
            Node::Bin(_, x, y) => {
                if b_pack.swap[i] {
                    y
                } else {
                    x
                }
            }
            _ => unreachable!("a sum"),
        };
        for i in 0..4 {
            assert_eq!(first(i) == one, first(0) == one, "lane {i}");
        }
        // Every packed node is one of the corners' chain; the sums stay single.
        for p in &packs {
            assert!(p.ids.iter().all(|id| ![s1, s2, sum].contains(id)));
            assert_eq!(p.ids.len(), 4);
        }

        let mut g = Graph::new(true);
        let mut v = g.leaf(Node::State(0));
        let x1 = g.leaf(Node::State(1));
        for _ in 0..4 {
            v = g.mul(v, x1);
            g.label(v, "v");
            v = g.add(v, x1);
        }
        let units = packed_units(&g, &[v]);
        assert!(units.iter().all(|u| !matches!(u, Unit::Pack(_))));
    }
}
