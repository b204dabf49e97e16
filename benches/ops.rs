//! Latency of one f64 operation in a dependent chain, on this machine: the measurements
//! behind the cost model of codegen's extraction (`codegen/README.md` records them).
//!
//! Each benchmark runs a chain of `CHAIN` dependent steps `x = op(x)` whose fixed point
//! keeps `x` in a normal range; the time per step is the operation's latency (plus one
//! add or multiply where the chain needs it to stay bounded, noted in the name).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const CHAIN: u64 = 1000;

macro_rules! chain {
    ($g:expr, $name:expr, $x0:expr, |$x:ident, $c:ident| $step:expr) => {
        $g.bench_function($name, |b| {
            b.iter(|| {
                let mut $x: f64 = black_box($x0);
                let $c: f64 = black_box(0.2);
                for _ in 0..CHAIN {
                    $x = $step;
                }
                $x
            })
        });
    };
}

fn ops(c: &mut Criterion) {
    let mut g = c.benchmark_group("op_latency");
    g.throughput(Throughput::Elements(CHAIN));
    // Every step is `op(x) + c`: subtract the "add" chain to get the op alone.
    chain!(g, "add", 1.0, |x, c| x + c);
    chain!(g, "mul", 1.0, |x, c| x * 0.5 + c);
    // Not 2.0: the compiler turns a division by a power of two into a multiply.
    chain!(g, "div", 1.0, |x, c| x / 3.0 + c);
    chain!(g, "neg", 1.0, |x, c| -x + c);
    chain!(g, "sqrt", 2.0, |x, c| f64::sqrt(x) + c);
    chain!(g, "cbrt", 2.0, |x, c| f64::cbrt(x) + c);
    chain!(g, "powi2", 0.3, |x, c| f64::powi(x, 2) + c);
    chain!(g, "powi3", 0.3, |x, c| f64::powi(x, 3) + c);
    chain!(g, "sin", 1.0, |x, c| f64::sin(x) + c);
    chain!(g, "cos", 1.0, |x, c| f64::cos(x) + c);
    // tan(x/2): one extra multiply to stay at a stable fixed point.
    chain!(g, "tan_half", 0.5, |x, c| f64::tan(x * 0.5) + c);
    chain!(g, "atan", 1.0, |x, c| f64::atan(x) + c);
    chain!(g, "atan2", 1.0, |x, c| f64::atan2(x, 1.5) + c);
    // exp(-x): one extra negation.
    chain!(g, "exp_neg", 1.0, |x, c| f64::exp(-x) + c);
    chain!(g, "ln", 3.0, |x, c| f64::ln(x) + 10.0 * c);
    chain!(g, "tanh", 1.0, |x, c| f64::tanh(x) + c);
    // asin(x/2), sinh(x/2), cosh(x/2): one extra multiply.
    chain!(g, "asin_half", 0.5, |x, c| f64::asin(x * 0.5) + c);
    chain!(g, "sinh_half", 0.5, |x, c| f64::sinh(x * 0.5) + c);
    chain!(g, "cosh_half", 0.5, |x, c| f64::cosh(x * 0.5) - 1.0 + c);
    chain!(g, "log10", 3.0, |x, c| f64::log10(x) + 10.0 * c);
    // hypot(x, 1)/2: one extra multiply.
    chain!(g, "hypot_half", 1.0, |x, c| f64::hypot(x, 1.0) * 0.5 + c);
    // Not 0.5, which the compiler turns into a square root.
    chain!(g, "powf", 1.0, |x, c| f64::powf(x, 0.7) + c);
    chain!(g, "max", 1.0, |x, c| f64::max(x, 0.1) + c);
    chain!(g, "abs", 1.0, |x, c| f64::abs(x) + c);
    chain!(g, "select", 1.0, |x, c| (if x > 0.5 { x * 0.5 } else { x })
        + c);
    g.finish();
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = ops
}
criterion_main!(benches);
