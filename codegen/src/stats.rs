//! Operation counts per artifact, by kind and weighted.
//!
//! Counts are static: every node reachable from the artifact's roots once (a select
//! counts both branches). The weights are provisional relative costs (add = 1) until the
//! simplification issue measures them on this machine.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::ir::{Graph, Id, Node, Op1, Op2};

/// The kind of an operation, for counting.
pub fn kind(n: &Node) -> Option<&'static str> {
    Some(match n {
        Node::Un(op, _) => match op {
            Op1::Neg => "neg",
            Op1::Not => "bool",
            Op1::Abs | Op1::Signum => "abs/signum",
            Op1::Sin => "sin",
            Op1::Cos => "cos",
            Op1::Tan => "tan",
            Op1::Asin => "asin",
            Op1::Acos => "acos",
            Op1::Atan => "atan",
            Op1::Sinh => "sinh",
            Op1::Cosh => "cosh",
            Op1::Tanh => "tanh",
            Op1::Exp => "exp",
            Op1::Ln => "ln",
            Op1::Log10 => "log10",
            Op1::Sqrt => "sqrt",
        },
        Node::Bin(op, _, _) => match op {
            Op2::Add | Op2::Sub => "add/sub",
            Op2::Mul => "mul",
            Op2::Div => "div",
            Op2::Pow => "pow",
            Op2::Atan2 => "atan2",
            Op2::Hypot => "hypot",
            Op2::Min | Op2::Max => "min/max",
            _ => "cmp/bool",
        },
        Node::Powi(..) => "powi",
        Node::Select(..) => "select",
        _ => return None,
    })
}

/// Provisional relative cost of one operation of a kind.
pub fn weight(kind: &str) -> f64 {
    match kind {
        "add/sub" | "mul" | "neg" | "abs/signum" | "min/max" | "cmp/bool" | "bool" | "select" => {
            1.0
        }
        "powi" => 2.0,
        "div" | "sqrt" => 4.0,
        "hypot" => 10.0,
        "exp" | "ln" | "log10" | "sin" | "cos" => 15.0,
        "tan" | "sinh" | "cosh" | "tanh" | "asin" | "acos" | "atan" => 20.0,
        "atan2" => 25.0,
        "pow" => 30.0,
        _ => 1.0,
    }
}

/// Counts of one artifact.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counts {
    /// Operations by kind.
    pub by_kind: BTreeMap<&'static str, usize>,
}

impl Counts {
    /// The counts of the nodes reachable from `roots`.
    pub fn of(g: &Graph, roots: &[Id]) -> Counts {
        let mut by_kind = BTreeMap::new();
        for id in g.reachable(roots) {
            if let Some(k) = kind(&g.node(id)) {
                *by_kind.entry(k).or_insert(0) += 1;
            }
        }
        Counts { by_kind }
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
            .fold(0.0, |acc, (k, &n)| acc + weight(k) * n as f64)
    }
}

/// A table of artifacts: one row per artifact, counts as parsed and after folding+CSE.
pub fn table(rows: &[(&str, Counts, Counts)]) -> String {
    let mut kinds: Vec<&str> = rows
        .iter()
        .flat_map(|(_, a, b)| a.by_kind.keys().chain(b.by_kind.keys()).copied())
        .collect();
    kinds.sort_by(|a, b| weight(a).total_cmp(&weight(b)).then(a.cmp(b)));
    kinds.dedup();
    let mut s = String::new();
    for (name, parsed, folded) in rows {
        let _ = writeln!(
            s,
            "{name} parsed={:.0} folded={:.0}",
            parsed.weighted(),
            folded.weighted()
        );
    }
    let _ = writeln!(s);
    let _ = write!(s, "{:<24}", "artifact (parsed/folded)");
    for k in &kinds {
        let _ = write!(s, " {k:>11}");
    }
    let _ = writeln!(s, " {:>13}", "weighted");
    for (name, parsed, folded) in rows {
        let _ = write!(s, "{name:<24}");
        for k in &kinds {
            let a = parsed.by_kind.get(k).copied().unwrap_or(0);
            let b = folded.by_kind.get(k).copied().unwrap_or(0);
            let _ = write!(s, " {:>11}", format!("{a}/{b}"));
        }
        let _ = writeln!(
            s,
            " {:>13}",
            format!("{:.0}/{:.0}", parsed.weighted(), folded.weighted())
        );
    }
    s
}
