//! Operation counts per artifact, by kind and weighted.
//!
//! Counts are static: every node reachable from the artifact's roots once (a select
//! counts both branches). The weights are measured latencies relative to an add.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::ir::{Graph, Id, Node};

/// The kind of an operation, for counting (its row's kind in [`crate::builtins`]).
pub fn kind(n: &Node) -> Option<&'static str> {
    Some(match n {
        Node::Un(op, _) => op.row().kind,
        Node::Bin(op, _, _) => op.row().kind,
        Node::Powi(..) => "powi",
        Node::Select(..) => "select",
        Node::Table(..) => "table",
        Node::TableSlope(..) => "table_slope",
        _ => return None,
    })
}

/// Relative cost of one operation of a kind (add = 1): latencies measured on this
/// project's machine by `cargo bench --bench ops` (see `codegen/README.md`).
pub fn weight(kind: &str) -> f64 {
    crate::builtins::weight(kind)
}

/// Cost of `x.powi(n)`: the multiplications of repeated squaring, and a division when
/// `n < 0` (LLVM expands `powi` with a constant exponent this way).
pub fn powi_cost(n: i32) -> f64 {
    let k = n.unsigned_abs();
    let muls = if k <= 1 {
        0
    } else {
        31 - k.leading_zeros() + k.count_ones() - 1
    };
    weight("mul") * f64::from(muls) + if n < 0 { weight("div") } else { 0.0 }
}

/// Counts of one artifact.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counts {
    /// Operations by kind.
    pub by_kind: BTreeMap<&'static str, usize>,
    /// Summed cost of the `powi` nodes (which depends on their exponents).
    pub powi_weight: f64,
}

impl Counts {
    /// The counts of the nodes reachable from `roots`.
    pub fn of(g: &Graph, roots: &[Id]) -> Counts {
        let mut by_kind = BTreeMap::new();
        let mut powi_weight = 0.0;
        for id in g.reachable(roots) {
            let n = g.node(id);
            if let Node::Powi(_, k) = n {
                powi_weight += powi_cost(k);
            }
            if let Some(k) = kind(&n) {
                *by_kind.entry(k).or_insert(0) += 1;
            }
        }
        Counts {
            by_kind,
            powi_weight,
        }
    }

    /// Total number of operations.
    pub fn total(&self) -> usize {
        self.by_kind.values().sum()
    }

    /// Weighted total.
    pub fn weighted(&self) -> f64 {
        // Start from +0.0 (an empty f64 sum is -0.0, which prints as "-0").
        self.by_kind
            .iter()
            .filter(|(k, _)| **k != "powi")
            .fold(self.powi_weight, |acc, (k, &n)| acc + weight(k) * n as f64)
    }
}

/// The `--stats` report: one line `ARTIFACT parsed=N folded=N egg=N` per artifact
/// (weighted counts), then a table per operation kind (`parsed/folded/egg`).
pub fn table(rows: &[(&str, Counts, Counts, Counts)]) -> String {
    let mut kinds: Vec<&str> = rows
        .iter()
        .flat_map(|(_, a, b, c)| {
            a.by_kind
                .keys()
                .chain(b.by_kind.keys())
                .chain(c.by_kind.keys())
                .copied()
        })
        .collect();
    kinds.sort_by(|a, b| weight(a).total_cmp(&weight(b)).then(a.cmp(b)));
    kinds.dedup();
    let w = |c: &Counts| c.weighted().round() as u64;
    let mut s = String::new();
    for (name, parsed, folded, egg) in rows {
        let _ = writeln!(
            s,
            "{name} parsed={} folded={} egg={}",
            w(parsed),
            w(folded),
            w(egg)
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "operations per kind, parsed/folded/egg:");
    let _ = write!(s, "{:<18}", "kind");
    for (name, ..) in rows {
        let _ = write!(s, " {name:>17}");
    }
    let _ = writeln!(s);
    for k in kinds.iter().chain(std::iter::once(&"weighted")) {
        let _ = write!(s, "{k:<18}");
        for (_, a, b, c) in rows {
            let cell = if *k == "weighted" {
                format!("{}/{}/{}", w(a), w(b), w(c))
            } else {
                let n = |x: &Counts| x.by_kind.get(k).copied().unwrap_or(0);
                format!("{}/{}/{}", n(a), n(b), n(c))
            };
            let _ = write!(s, " {cell:>17}");
        }
        let _ = writeln!(s);
    }
    s
}
