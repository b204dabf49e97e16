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

use crate::ir::{Graph, Id, Node, Op1, Op2};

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
            let v = match op {
                Op1::Neg => g.neg(da),
                Op1::Sin => {
                    let c = g.un(Op1::Cos, a);
                    g.mul(c, da)
                }
                Op1::Cos => {
                    let s = g.un(Op1::Sin, a);
                    let m = g.mul(s, da);
                    g.neg(m)
                }
                Op1::Tan => {
                    // 1 + tan^2 reuses the value node.
                    let f2 = g.powi(f, 2);
                    let one = g.constant(1.0);
                    let s = g.add(one, f2);
                    g.mul(s, da)
                }
                Op1::Asin | Op1::Acos => {
                    let a2 = g.powi(a, 2);
                    let one = g.constant(1.0);
                    let s = g.sub(one, a2);
                    let r = g.un(Op1::Sqrt, s);
                    let q = g.div(da, r);
                    if op == Op1::Acos {
                        g.neg(q)
                    } else {
                        q
                    }
                }
                Op1::Atan => {
                    let a2 = g.powi(a, 2);
                    let one = g.constant(1.0);
                    let s = g.add(one, a2);
                    g.div(da, s)
                }
                Op1::Sinh => {
                    let c = g.un(Op1::Cosh, a);
                    g.mul(c, da)
                }
                Op1::Cosh => {
                    let s = g.un(Op1::Sinh, a);
                    g.mul(s, da)
                }
                Op1::Tanh => {
                    let f2 = g.powi(f, 2);
                    let one = g.constant(1.0);
                    let s = g.sub(one, f2);
                    g.mul(s, da)
                }
                Op1::Exp => g.mul(f, da),
                Op1::Ln => g.div(da, a),
                Op1::Log10 => {
                    let k = g.constant(std::f64::consts::LN_10);
                    let m = g.mul(a, k);
                    g.div(da, m)
                }
                Op1::Sqrt => {
                    let two = g.constant(2.0);
                    let m = g.mul(two, f);
                    g.div(da, m)
                }
                Op1::Abs => {
                    let zero = g.constant(0.0);
                    let c = g.bin(Op2::Ge, a, zero);
                    let nd = g.neg(da);
                    g.select(c, da, nd)
                }
                Op1::Signum | Op1::Not => return None,
            };
            Some(v)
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

/// Sum of two optional terms; `None` is zero.
fn add_opt(g: &mut Graph, a: Option<Id>, b: Option<Id>) -> Id {
    match (a, b) {
        (Some(a), Some(b)) => g.add(a, b),
        (Some(a), None) => a,
        (None, Some(b)) => b,
        (None, None) => g.constant(0.0),
    }
}

fn bin_rule(g: &mut Graph, f: Id, op: Op2, a: Id, b: Id, da: Option<Id>, db: Option<Id>) -> Id {
    let zero = g.constant(0.0);
    match op {
        Op2::Add => add_opt(g, da, db),
        Op2::Sub => match (da, db) {
            (Some(x), Some(y)) => g.sub(x, y),
            (Some(x), None) => x,
            (None, Some(y)) => g.neg(y),
            (None, None) => zero,
        },
        Op2::Mul => {
            let t1 = da.map(|da| g.mul(da, b));
            let t2 = db.map(|db| g.mul(a, db));
            add_opt(g, t1, t2)
        }
        Op2::Div => {
            // d(a/b) = (da - f db) / b, reusing f = a/b.
            let num = match (da, db) {
                (Some(x), Some(y)) => {
                    let m = g.mul(f, y);
                    g.sub(x, m)
                }
                (Some(x), None) => x,
                (None, Some(y)) => {
                    let m = g.mul(f, y);
                    g.neg(m)
                }
                (None, None) => zero,
            };
            g.div(num, b)
        }
        Op2::Pow => {
            // d(a^b) = b a^(b-1) da + a^b ln(a) db; the ln term only where b varies.
            let t1 = da.map(|da| {
                let one = g.constant(1.0);
                let bm1 = g.sub(b, one);
                let p = g.bin(Op2::Pow, a, bm1);
                let m = g.mul(b, p);
                g.mul(m, da)
            });
            let t2 = db.map(|db| {
                let l = g.un(Op1::Ln, a);
                let m = g.mul(f, l);
                g.mul(m, db)
            });
            add_opt(g, t1, t2)
        }
        Op2::Atan2 => {
            // atan2(y, x)' = (x dy - y dx) / (x^2 + y^2)
            let t1 = da.map(|dy| g.mul(b, dy));
            let t2 = db.map(|dx| g.mul(a, dx));
            let num = match (t1, t2) {
                (Some(p), Some(q)) => g.sub(p, q),
                (Some(p), None) => p,
                (None, Some(q)) => g.neg(q),
                (None, None) => zero,
            };
            let x2 = g.powi(b, 2);
            let y2 = g.powi(a, 2);
            let den = g.add(x2, y2);
            g.div(num, den)
        }
        Op2::Hypot => {
            let t1 = da.map(|da| g.mul(a, da));
            let t2 = db.map(|db| g.mul(b, db));
            let num = add_opt(g, t1, t2);
            g.div(num, f)
        }
        Op2::Min | Op2::Max => {
            let cmp = if op == Op2::Min { Op2::Le } else { Op2::Ge };
            let c = g.bin(cmp, a, b);
            g.select(c, da.unwrap_or(zero), db.unwrap_or(zero))
        }
        _ => zero,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::Env;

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
