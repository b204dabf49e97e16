//! Soundness of equality saturation, by property: random expressions over every builtin,
//! simplified by egg, against the original at random points and at special values.
//!
//! The contract (module docs of `simplify`): where the original is finite the rewritten
//! expression is finite and agrees to 1e-9 relative to the magnitude of the original's
//! terms; where the original is NaN or infinite, so is the rewritten one. It is stated
//! for points whose intermediate values stay within 1e-100..1e100 in magnitude (away
//! from overflow and underflow, where reassociation may legitimately differ).

use proptest::prelude::*;
use symdyn_codegen::ir::{Env, Graph, Id, Node, Op1, Op2};
use symdyn_codegen::simplify::{simplify, Limits};

#[derive(Clone, Debug)]
enum E {
    X(u32),
    C(f64),
    Un(Op1, Box<E>),
    Bin(Op2, Box<E>, Box<E>),
    Powi(Box<E>, i32),
    /// `if x_k > c { a } else { b }`: the condition compares a leaf with a constant, so
    /// rounding can never flip it.
    Select(u32, f64, Box<E>, Box<E>),
}

const UN: &[Op1] = &[
    Op1::Neg,
    Op1::Sin,
    Op1::Cos,
    Op1::Tan,
    Op1::Asin,
    Op1::Acos,
    Op1::Atan,
    Op1::Sinh,
    Op1::Cosh,
    Op1::Tanh,
    Op1::Exp,
    Op1::Ln,
    Op1::Log10,
    Op1::Sqrt,
    Op1::Abs,
    Op1::Signum,
];

const BIN: &[Op2] = &[
    Op2::Add,
    Op2::Sub,
    Op2::Mul,
    Op2::Div,
    Op2::Pow,
    Op2::Atan2,
    Op2::Hypot,
    Op2::Min,
    Op2::Max,
];

fn leaf() -> impl Strategy<Value = E> {
    prop_oneof![
        (0u32..3).prop_map(E::X),
        prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 2.0, 0.5, 3.0, -2.5, 10.0, 1e-3])
            .prop_map(E::C),
    ]
}

fn expr() -> impl Strategy<Value = E> {
    leaf().prop_recursive(5, 40, 3, |inner| {
        prop_oneof![
            (prop::sample::select(UN), inner.clone()).prop_map(|(op, a)| E::Un(op, Box::new(a))),
            (prop::sample::select(BIN), inner.clone(), inner.clone())
                .prop_map(|(op, a, b)| E::Bin(op, Box::new(a), Box::new(b))),
            // The same operand twice: where x-x, x/x and sqrt(x)*sqrt(x) live.
            (prop::sample::select(BIN), inner.clone()).prop_map(|(op, a)| E::Bin(
                op,
                Box::new(a.clone()),
                Box::new(a)
            )),
            (
                prop::sample::select(UN),
                prop::sample::select(BIN),
                inner.clone()
            )
                .prop_map(|(u, op, a)| {
                    let f = E::Un(u, Box::new(a));
                    E::Bin(op, Box::new(f.clone()), Box::new(f))
                }),
            (inner.clone(), -3i32..=4).prop_map(|(a, n)| E::Powi(Box::new(a), n)),
            (
                0u32..3,
                prop::sample::select(vec![-1.0, 0.0, 0.5]),
                inner.clone(),
                inner
            )
                .prop_map(|(k, c, a, b)| E::Select(k, c, Box::new(a), Box::new(b))),
        ]
    })
}

fn build(g: &mut Graph, e: &E) -> Id {
    match e {
        E::X(i) => g.leaf(Node::State(*i)),
        E::C(c) => g.constant(*c),
        E::Un(op, a) => {
            let a = build(g, a);
            g.un(*op, a)
        }
        E::Bin(op, a, b) => {
            let a = build(g, a);
            let b = build(g, b);
            g.bin(*op, a, b)
        }
        E::Powi(a, n) => {
            let a = build(g, a);
            g.powi(a, *n)
        }
        E::Select(k, c, a, b) => {
            let x = g.leaf(Node::State(*k));
            let c = g.constant(*c);
            let cond = g.bin(Op2::Gt, x, c);
            let a = build(g, a);
            let b = build(g, b);
            g.select(cond, a, b)
        }
    }
}

/// Largest magnitude of the original's intermediate values at `x`, over the nodes the
/// evaluation actually meets (a select's untaken branch does not count: a 1e90 in it
/// would loosen the tolerance of a point that never computes it), and whether all of
/// them are within the contract's range. An infinite intermediate at a point with a huge
/// coordinate is an overflow (out of range); at moderate points it is a genuine error (a
/// division by zero), which the contract covers.
fn magnitude(g: &Graph, root: Id, x: &[f64]) -> (f64, bool) {
    let nodes = g.reachable(&[root]);
    let env = Env {
        t: 0.0,
        x,
        u: &[],
        p: &[],
    };
    let vals = g.eval(&nodes, &env);
    let value: std::collections::HashMap<Id, f64> = nodes.iter().copied().zip(vals).collect();
    let huge_input = x.iter().any(|v| v.abs() >= 1e50);
    let mut m: f64 = 0.0;
    let mut in_range = true;
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![root];
    while let Some(id) = stack.pop() {
        if !seen.insert(id) {
            continue;
        }
        match g.node(id) {
            Node::Select(c, a, b) => {
                stack.push(c);
                stack.push(if value[&c] != 0.0 { a } else { b });
            }
            n => stack.extend(n.children()),
        }
        let v = value[&id];
        if v.is_finite() {
            m = m.max(v.abs());
            if v != 0.0 && !(1e-100..=1e100).contains(&v.abs()) {
                in_range = false;
            }
        } else if v.is_infinite() && huge_input {
            in_range = false;
        }
    }
    (m, in_range)
}

/// Points compared and points skipped (outside the contract's range), over a run: a
/// harness that skips most of its points would pass while checking little.
static COMPARED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
static SKIPPED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// Compared points whose tolerance, 1e-9 of the largest intermediate, exceeds 1e-6: the
/// loose comparisons, which must stay the exception.
static LOOSE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// The nodes reachable from `r`, in order, as text: two graphs with the same list hold
/// the same expressions built the same way.
fn nodes(s: &Graph, r: &[Id]) -> Vec<String> {
    s.reachable(r)
        .into_iter()
        .map(|id| format!("{:?}", s.node(id)))
        .collect()
}

fn check(e: &E, points: &[[f64; 3]]) -> Result<(), TestCaseError> {
    let mut g = Graph::new(true);
    let root = build(&mut g, e);
    let limits = Limits {
        nodes: 3000,
        iters: 6,
        ..Limits::default()
    };
    let (s, roots, report) = simplify(&g, &[root], &limits);
    prop_assert!(report.cost_out <= report.cost_in);
    // The local search priced by what each move changes decides as full walks do.
    let walked = Limits {
        full_walks: true,
        ..limits
    };
    let (w, w_roots, w_report) = simplify(&g, &[root], &walked);
    prop_assert_eq!(nodes(&s, &roots), nodes(&w, &w_roots));
    prop_assert_eq!(report.cost_out, w_report.cost_out);
    for x in points {
        let env = Env {
            t: 0.0,
            x,
            u: &[],
            p: &[],
        };
        let a = g.eval(&[root], &env)[0];
        let b = s.eval(&roots, &env)[0];
        let (mag, in_range) = magnitude(&g, root, x);
        if !in_range {
            SKIPPED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            continue;
        }
        COMPARED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if 1e-9 * mag > 1e-6 {
            LOOSE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        if a.is_finite() {
            prop_assert!(
                b.is_finite(),
                "original {a} is finite, simplified {b} at {x:?}"
            );
            prop_assert!(
                (a - b).abs() <= 1e-9 * mag.max(1e-300),
                "original {a}, simplified {b} at {x:?} (terms up to {mag:e})"
            );
        } else {
            prop_assert!(
                !b.is_finite(),
                "original {a} is not finite, simplified {b} at {x:?}"
            );
        }
    }
    Ok(())
}

fn points() -> impl Strategy<Value = Vec<[f64; 3]>> {
    let special = prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 1e-90, -1e-90, 1e90, -1e90, 0.5]);
    let any = prop_oneof![special, -3.0..3.0f64];
    prop::collection::vec([any.clone(), any.clone(), any], 12)
}

/// The property, run by hand (not `proptest!`) so that the counts can be checked after
/// the 2048 cases.
#[test]
fn simplification_keeps_values_and_errors() {
    use proptest::test_runner::{Config, FileFailurePersistence, RngSeed, TestRunner};
    use std::sync::atomic::Ordering::Relaxed;
    // A fixed seed keeps CI reproducible; failures shrink into
    // `tests/simplify.proptest-regressions` and are replayed first on every run.
    let config = Config {
        cases: 2048,
        rng_seed: RngSeed::Fixed(0x05ee_d5d1),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        source_file: Some(file!()),
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let before = (
        COMPARED.load(Relaxed),
        SKIPPED.load(Relaxed),
        LOOSE.load(Relaxed),
    );
    if let Err(e) = runner.run(&(expr(), points()), |(e, pts)| check(&e, &pts)) {
        panic!("{e}");
    }
    let compared = COMPARED.load(Relaxed) - before.0;
    let skipped = SKIPPED.load(Relaxed) - before.1;
    let loose = LOOSE.load(Relaxed) - before.2;
    eprintln!("{compared} points compared, {skipped} skipped, {loose} with a tolerance above 1e-6");
    assert!(
        compared >= 2048 * 12 / 2,
        "only {compared} points compared ({skipped} skipped)"
    );
    // Measured: 2,419 of 23,630 (10 %), the points where a ±1e90 coordinate is a term
    // the expression really computes; with untaken branches counted it was about 30 %.
    assert!(
        loose * 100 <= compared * 12,
        "{loose} of {compared} points compared loosely"
    );
}

/// Shrunk failure kept as a regression case: `x2⁴ / (if x0 > -1 { x0 } else { x2 })` at
/// x = (-1, 0, 1e90) overflows in the original (1e360) and not after `x⁴/x -> x³`: an
/// overflow, outside the contract, which the magnitude check must exempt.
#[test]
fn regression_overflow_is_exempt() {
    let e = E::Bin(
        Op2::Div,
        Box::new(E::Powi(Box::new(E::X(2)), 4)),
        Box::new(E::Select(0, -1.0, Box::new(E::X(0)), Box::new(E::X(2)))),
    );
    check(&e, &[[-1.0, 0.0, 1e90], [0.5, 0.0, 2.0], [-1.0, 0.0, 0.0]]).unwrap();
}

#[test]
fn reciprocal_is_hoisted_and_shared() {
    // a/m + b/m + c/m: one division, not three.
    let mut g = Graph::new(true);
    let m = g.leaf(Node::Param(0));
    let xs: Vec<Id> = (0..3).map(|i| g.leaf(Node::State(i))).collect();
    let q: Vec<Id> = xs.iter().map(|&x| g.div(x, m)).collect();
    let (s, roots, _) = simplify(&g, &q, &Limits::default());
    let divs = s
        .reachable(&roots)
        .into_iter()
        .filter(|&id| matches!(s.node(id), Node::Bin(Op2::Div, ..)))
        .count();
    assert_eq!(divs, 1);
    let env = Env {
        t: 0.0,
        x: &[1.0, 2.0, 3.0],
        u: &[],
        p: &[4.0],
    };
    let v = s.eval(&roots, &env);
    assert_eq!(v, vec![0.25, 0.5, 0.75]);
}

#[test]
fn guarded_rules_do_not_fire_on_variables() {
    // x/x, x*0 and x-x stay: they are NaN at x = inf or NaN.
    let mut g = Graph::new(true);
    let x = g.leaf(Node::State(0));
    let zero = g.constant(0.0);
    let r = [g.div(x, x), g.mul(x, zero), g.sub(x, x)];
    let (s, roots, _) = simplify(&g, &r, &Limits::default());
    for x in [f64::INFINITY, f64::NAN] {
        let v = s.eval(
            &roots,
            &Env {
                t: 0.0,
                x: &[x],
                u: &[],
                p: &[],
            },
        );
        assert!(v.iter().all(|v| v.is_nan()), "{v:?}");
    }
}

#[test]
fn atan2_becomes_atan_only_where_x_is_proven_positive() {
    // atan2(y, max(u, 0.5)) (the vehicles' slip angles) loses its atan2; atan2(y, u)
    // and atan2(y, max(u, -0.5)) keep theirs, since u may be negative.
    let mut g = Graph::new(true);
    let y = g.leaf(Node::State(0));
    let u = g.leaf(Node::State(1));
    let (half, neg_half) = (g.constant(0.5), g.constant(-0.5));
    let guarded = g.bin(Op2::Max, u, half);
    let unguarded = g.bin(Op2::Max, u, neg_half);
    let r = [
        g.bin(Op2::Atan2, y, guarded),
        g.bin(Op2::Atan2, y, u),
        g.bin(Op2::Atan2, y, unguarded),
    ];
    let (s, roots, _) = simplify(&g, &r, &Limits::default());
    let atan2_under = |root: Id| {
        s.reachable(&[root])
            .into_iter()
            .filter(|&id| matches!(s.node(id), Node::Bin(Op2::Atan2, ..)))
            .count()
    };
    assert_eq!(atan2_under(roots[0]), 0);
    assert_eq!(atan2_under(roots[1]), 1);
    assert_eq!(atan2_under(roots[2]), 1);
    // Same values, in every quadrant of (y, u), at 0, ±inf and NaN in u. Not at
    // y = u = inf: inf/inf is NaN where atan2 gives π/4, the overflow exception the
    // contract admits (as for reassociation).
    for yv in [-3.0, -1e-5, 0.0, 2.0, 1e300, f64::INFINITY] {
        for uv in [-4.0, 0.0, 0.25, 3.0, 1e300, f64::INFINITY, f64::NAN] {
            if yv == f64::INFINITY && uv == f64::INFINITY {
                continue;
            }
            let env = Env {
                t: 0.0,
                x: &[yv, uv],
                u: &[],
                p: &[],
            };
            let (a, b) = (g.eval(&r, &env), s.eval(&roots, &env));
            for (a, b) in a.iter().zip(&b) {
                assert!(
                    (a - b).abs() <= 1e-15 * a.abs() || (a.is_nan() && b.is_nan()),
                    "atan2({yv}, {uv}): {a} vs {b}"
                );
            }
        }
    }
}

/// Same input, same output, whatever the machine's load: the default limits have no
/// clock (a wall-clock stop once kept the unsimplified graph on a busy machine, and the
/// build cache kept that). An explicit time stop that is hit says so in the report.
#[test]
fn saturation_is_deterministic_and_a_time_stop_is_reported() {
    assert_eq!(Limits::default().time, None);
    let mut g = Graph::new(true);
    let m = g.leaf(Node::Param(0));
    let xs: Vec<Id> = (0..3).map(|i| g.leaf(Node::State(i))).collect();
    let q: Vec<Id> = xs.iter().map(|&x| g.div(x, m)).collect();
    let (a, ra, rep_a) = simplify(&g, &q, &Limits::default());
    // The same again while two other threads saturate: the same nodes, in the same order.
    let busy: Vec<_> = (0..2)
        .map(|_| {
            let g = g.clone();
            let q = q.clone();
            std::thread::spawn(move || simplify(&g, &q, &Limits::default()).2.cost_out)
        })
        .collect();
    let (b, rb, rep_b) = simplify(&g, &q, &Limits::default());
    for h in busy {
        assert_eq!(h.join().expect("no panic"), rep_a.cost_out);
    }
    assert_eq!(ra, rb);
    assert_eq!(nodes(&a, &ra), nodes(&b, &rb));
    assert!(!rep_a.timed_out && !rep_a.fell_back && !rep_b.timed_out);

    let stopped = Limits {
        time: Some(std::time::Duration::ZERO),
        ..Limits::default()
    };
    let (c, rc, rep_c) = simplify(&g, &q, &stopped);
    assert!(rep_c.timed_out && rep_c.fell_back, "{rep_c:?}");
    assert_eq!((nodes(&c, &rc), rc.clone()), (nodes(&g, &q), q.clone()));
}

/// Guarded rules at the edges of floating point, where a proof over the reals is not a
/// proof over doubles: `atan2(y, a·b)` with `a, b > 0` proved (both `max(x, 1e-300)`)
/// must not become `atan(y / (a·b))`, since the product underflows to 0 at tiny `x` and
/// atan2(0, 0) = 0 where atan(0/0) is NaN; and `tan(atan a)` must keep the spec's value
/// at huge `a` (1.63e16 at 1e17, not the real-number 1e17).
#[test]
fn guarded_rules_hold_at_underflow_and_huge_arguments() {
    let mut g = Graph::new(true);
    let (x0, x1, x2) = (
        g.leaf(Node::State(0)),
        g.leaf(Node::State(1)),
        g.leaf(Node::State(2)),
    );
    let tiny = g.constant(1e-300);
    let a = g.bin(Op2::Max, x1, tiny);
    let b = g.bin(Op2::Max, x2, tiny);
    let ab = g.mul(a, b);
    let slip = g.bin(Op2::Atan2, x0, ab);
    let at = g.un(Op1::Atan, x0);
    let tan_atan = g.un(Op1::Tan, at);
    let roots = [slip, tan_atan];
    let (s, new_roots, _) = simplify(&g, &roots, &Limits::default());
    for x in [
        [0.0, 1e-200, 1e-200],
        [1e17, 1.0, 1.0],
        [-3e20, 2.0, 0.5],
        [0.3, 0.2, 0.1],
    ] {
        let env = Env {
            t: 0.0,
            x: &x,
            u: &[],
            p: &[],
        };
        let want = g.eval(&roots, &env);
        let got = s.eval(&new_roots, &env);
        for (w, v) in want.iter().zip(&got) {
            assert!(
                (w - v).abs() <= 1e-12 * w.abs().max(1e-300),
                "at {x:?}: the spec gives {want:?}, the simplified graph {got:?}"
            );
        }
    }
}
