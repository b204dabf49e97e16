//! Symbolic forward differentiation on the DAG.
//!
//! `derivative(g, roots, var)` returns, for each root, `None` when the derivative is
//! structurally zero (the root does not depend on `var`, or its derivative folds to the
//! constant 0), else the node of the derivative. The sparsity pattern of a Jacobian is
//! therefore known at codegen time.
//!
//! Choices at kinks and branches (the derivative of the branch that the value takes):
//! - `if c { a } else { b }`: `if c { a' } else { b' }`; only the taken branch is evaluated,
//!   so a NaN in the other branch never leaks.
//! - `abs(x)` is `if x >= 0 { x } else { -x }`: `abs'(0) = +1`.
//! - `max(a, b)` is `if a >= b { a } else { b }`, `min(a, b)` is `if a <= b { a } else { b }`:
//!   at a tie the derivative of the first operand; `clamp(x, lo, hi) = min(max(x, lo), hi)`
//!   therefore has derivative 1 at both bounds.
//! - `signum(x)` has derivative 0 everywhere (the Dirac at 0 is dropped).
//!
//! The rule of each operation is its row in [`crate::builtins`]; this file walks the DAG.

use crate::ir::{Graph, Id, Node, Op2};

/// Derivatives of `roots` with respect to the leaf `var` (a `Node::State` or `Node::Input`).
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
        Node::State(_) | Node::Input(_) => (n == var).then(|| g.constant(1.0)),
        Node::Const(_) | Node::Bool(_) | Node::Time | Node::Param(_) | Node::Arg(_) => None,
        Node::Un(op, a) => {
            let da = dd(a)?;
            let rule = op.row().deriv?;
            Some(rule(g, f, a, da))
        }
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
