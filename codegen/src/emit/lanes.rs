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

/// Per-node facts of one graph that grouping reads: call depth and subgraph shape.
pub(crate) struct Shapes {
    depth: Vec<u32>,
    shape: Vec<u64>,
    /// Whether a sin and a cos of one argument become one `sincos` unit (the inline
    /// kernels share the reduction and both polynomials; a call tier leaves the pair
    /// to the compiler, which calls the platform's `sincos`).
    pub(crate) sincos: bool,
}

impl Shapes {
    /// Both facts for every node, in one pass in id (topological) order.
    pub(crate) fn new(g: &Graph) -> Self {
        let n = g.len();
        let mut depth = vec![0u32; n];
        let mut shape = vec![0u64; n];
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
            for c in node.children() {
                d = d.max(depth[c.idx()]);
                mix(shape[c.idx()]);
            }
            depth[i] = d + u32::from(kernel_of(g, id).is_some());
            shape[i] = h;
        }
        Shapes {
            depth,
            shape,
            sincos: false,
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
}

impl Unit {
    /// The nodes the unit binds, in id order.
    pub(crate) fn ids(&self) -> &[Id] {
        match self {
            Unit::One(id) => std::slice::from_ref(id),
            Unit::Group(_, ids) => ids,
        }
    }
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
    let mut buckets: BTreeMap<(&'static str, u32), Vec<Id>> = BTreeMap::new();
    // The cos partner of each sin that has one in this block (same operand).
    let mut partner: HashMap<Id, Id> = HashMap::new();
    if shapes.sincos {
        let mut cos_of: HashMap<Id, Id> = HashMap::new();
        for &id in nodes {
            if let (Some("cos"), Node::Un(_, a)) = (kernel_of(g, id), g.node(id)) {
                if Some(id) != tail {
                    cos_of.entry(a).or_insert(id);
                }
            }
        }
        for &id in nodes {
            if let (Some("sin"), Node::Un(_, a)) = (kernel_of(g, id), g.node(id)) {
                if Some(id) != tail {
                    if let Some(c) = cos_of.remove(&a) {
                        partner.insert(id, c);
                    }
                }
            }
        }
    }
    let paired: HashSet<Id> = partner.values().copied().collect();
    for &id in nodes {
        if Some(id) == tail || paired.contains(&id) {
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
    let mut units: Vec<Unit> = Vec::new();
    let mut unit_of: HashMap<Id, usize> = HashMap::new();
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
    let set: HashSet<Id> = nodes.iter().copied().collect();
    let mut needs = vec![0usize; units.len()];
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); units.len()];
    for (u, unit) in units.iter().enumerate() {
        let mut from: Vec<usize> = unit
            .ids()
            .iter()
            .flat_map(|&id| deps(g, id, &set, avail))
            .map(|d| unit_of[&d])
            .filter(|&d| d != u)
            .collect();
        from.sort();
        from.dedup();
        needs[u] = from.len();
        for d in from {
            users[d].push(u);
        }
    }
    // Kahn's algorithm, the ready unit with the smallest first id first: the order of
    // the scalar code wherever no group intervenes.
    let key = |u: usize| units[u].ids()[0];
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
    assert_eq!(
        order.len(),
        units.len(),
        "lane groups of one call depth cannot wait on each other"
    );
    order.into_iter().map(|u| units[u].clone()).collect()
}

/// The lane groups of the code computing `roots` and the calls in them, over every
/// block (branch blocks too), as the emitters form them (`sincos`: as the inline kernels
/// pair sin and cos): what `--stats` reports.
pub(crate) fn count(g: &Graph, roots: &[Id], sincos: bool) -> (usize, usize) {
    fn walk(
        g: &Graph,
        shapes: &Shapes,
        roots: &[Id],
        avail: &HashSet<Id>,
        tail: Option<Id>,
        acc: &mut (usize, usize),
    ) {
        let nodes = super::unconditional(g, roots, avail);
        for unit in schedule(g, shapes, &nodes, avail, tail) {
            if let Unit::Group(_, ids) = unit {
                acc.0 += 1;
                acc.1 += ids.len();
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
    let mut acc = (0, 0);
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
}
