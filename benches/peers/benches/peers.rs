//! symdyn beside CasADi on vehicle14_magic_formula: rhs, Jacobian and rhs + Jacobian of
//! both, over the same 256 random physical states, after both are checked to agree at
//! 1,000 others (1e-10 relative), and the three ratios once more from interleaved passes
//! (the fastest of 200 each). `cargo bench -p symdyn-peers`; without Python or casadi
//! (see build.rs) it says so and times only symdyn's maths tiers.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

#[cfg(casadi)]
fn peers(c: &mut Criterion) {
    use symdyn_peers::{disagreement, mf, params, points, Casadi};
    let mut cas = Casadi::new();
    let d = disagreement(&mut cas, &points(1000, 7));
    assert!(
        d.worst <= 1e-10,
        "symdyn and CasADi disagree by {:e} at {:?}: nothing to compare",
        d.worst,
        d.at
    );
    eprintln!(
        "symdyn and CasADi agree at 1,000 states: worst relative difference {:e}",
        d.worst
    );
    let pts = points(256, 1);
    let ps: Vec<mf::Params> = pts.iter().map(params).collect();
    let mut dx = [0.0; mf::N_STATES];
    let mut vals = [0.0; mf::JAC_NNZ];
    let mut cvals = vec![0.0; cas.pattern.len()];
    let mut g = c.benchmark_group("peers/vehicle14_magic_formula");
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("symdyn/rhs", |b| {
        b.iter(|| {
            for (pt, p) in pts.iter().zip(&ps) {
                mf::rhs(pt.t, black_box(&pt.x), &pt.u, p, &mut dx);
                black_box(&dx);
            }
        })
    });
    g.bench_function("casadi/rhs", |b| {
        b.iter(|| {
            for pt in &pts {
                cas.rhs(black_box(pt), &mut dx);
                black_box(&dx);
            }
        })
    });
    g.bench_function("symdyn/jacobian", |b| {
        b.iter(|| {
            for (pt, p) in pts.iter().zip(&ps) {
                mf::jacobian_sparse(pt.t, black_box(&pt.x), &pt.u, p, &mut vals);
                black_box(&vals);
            }
        })
    });
    g.bench_function("casadi/jacobian", |b| {
        b.iter(|| {
            for pt in &pts {
                cas.jacobian(black_box(pt), &mut cvals);
                black_box(&cvals);
            }
        })
    });
    g.bench_function("symdyn/rhs_and_jacobian", |b| {
        b.iter(|| {
            for (pt, p) in pts.iter().zip(&ps) {
                mf::rhs_and_jacobian_sparse(pt.t, black_box(&pt.x), &pt.u, p, &mut dx, &mut vals);
                black_box((&dx, &vals));
            }
        })
    });
    g.bench_function("casadi/rhs_and_jacobian", |b| {
        b.iter(|| {
            for pt in &pts {
                cas.rhs_and_jacobian(black_box(pt), &mut dx, &mut cvals);
                black_box((&dx, &cvals));
            }
        })
    });
    g.finish();
    interleaved(&mut cas, &pts, &ps);
    tiers(c, &pts);
}

/// The three ratios again, robust to this VM's bursts: each pass times every function of
/// both once over the 256 states, symdyn's and CasADi's in turn, and the fastest of 200
/// passes counts (criterion's estimate of one function can land in a burst that the
/// other's missed). Printed, never asserted.
#[cfg(casadi)]
fn interleaved(
    cas: &mut symdyn_peers::Casadi,
    pts: &[symdyn_peers::Point],
    ps: &[symdyn_peers::mf::Params],
) {
    use std::time::Instant;
    use symdyn_peers::mf;
    let mut dx = [0.0; mf::N_STATES];
    let mut vals = [0.0; mf::JAC_NNZ];
    let mut cvals = vec![0.0; cas.pattern.len()];
    let mut best = [f64::INFINITY; 6];
    let mut time = |slot: usize, f: &mut dyn FnMut()| {
        let t0 = Instant::now();
        f();
        best[slot] = best[slot].min(t0.elapsed().as_secs_f64() * 1e6);
    };
    for _ in 0..200 {
        time(0, &mut || {
            for (pt, p) in pts.iter().zip(ps) {
                mf::rhs(pt.t, black_box(&pt.x), &pt.u, p, &mut dx);
                black_box(&dx);
            }
        });
        time(1, &mut || {
            for pt in pts {
                cas.rhs(black_box(pt), &mut dx);
                black_box(&dx);
            }
        });
        time(2, &mut || {
            for (pt, p) in pts.iter().zip(ps) {
                mf::jacobian_sparse(pt.t, black_box(&pt.x), &pt.u, p, &mut vals);
                black_box(&vals);
            }
        });
        time(3, &mut || {
            for pt in pts {
                cas.jacobian(black_box(pt), &mut cvals);
                black_box(&cvals);
            }
        });
        time(4, &mut || {
            for (pt, p) in pts.iter().zip(ps) {
                mf::rhs_and_jacobian_sparse(pt.t, black_box(&pt.x), &pt.u, p, &mut dx, &mut vals);
                black_box((&dx, &vals));
            }
        });
        time(5, &mut || {
            for pt in pts {
                cas.rhs_and_jacobian(black_box(pt), &mut dx, &mut cvals);
                black_box((&dx, &cvals));
            }
        });
    }
    println!("peers/vehicle14_magic_formula interleaved: fastest of 200 passes, µs per 256 states");
    for (k, name) in ["rhs", "jacobian", "rhs_and_jacobian"].iter().enumerate() {
        let (a, b) = (best[2 * k], best[2 * k + 1]);
        println!(
            "  {name:<17} symdyn {a:8.1}  casadi {b:8.1}  ratio {:.2}",
            a / b
        );
    }
}

/// rhs and rhs + Jacobian of each maths tier (call/inline kernels, with and without lane
/// groups, std and libm; the default without its wide copy), on the same states: what
/// each tier, the lanes and the wide copy buy.
fn tiers(c: &mut Criterion, pts: &[symdyn_peers::Point]) {
    use symdyn_peers::{mf, variants};
    let mut g = c.benchmark_group("peers/vehicle14_magic_formula/tiers");
    g.throughput(Throughput::Elements(pts.len() as u64));
    macro_rules! tier {
        ($m:ident) => {{
            use variants::$m as v;
            let ps: Vec<v::Params> = pts.iter().map(|pt| v::Params::from_array(&pt.p)).collect();
            let mut dx = [0.0; mf::N_STATES];
            let mut vals = [0.0; mf::JAC_NNZ];
            g.bench_function(concat!(stringify!($m), "/rhs"), |b| {
                b.iter(|| {
                    for (pt, p) in pts.iter().zip(&ps) {
                        v::rhs(pt.t, black_box(&pt.x), &pt.u, p, &mut dx);
                        black_box(&dx);
                    }
                })
            });
            g.bench_function(concat!(stringify!($m), "/rhs_and_jacobian"), |b| {
                b.iter(|| {
                    for (pt, p) in pts.iter().zip(&ps) {
                        v::rhs_and_jacobian_sparse(
                            pt.t,
                            black_box(&pt.x),
                            &pt.u,
                            p,
                            &mut dx,
                            &mut vals,
                        );
                        black_box((&dx, &vals));
                    }
                })
            });
        }};
    }
    tier!(std);
    tier!(std_lanes);
    tier!(std_inline);
    tier!(libm);
    tier!(libm_lanes);
    tier!(libm_inline);
    tier!(libm_inline_lanes);
    tier!(narrow);
    g.finish();
}

#[cfg(not(casadi))]
fn peers(c: &mut Criterion) {
    let why = symdyn_peers::missing().unwrap_or("not built");
    eprintln!("peers: no CasADi peer ({why}); timing symdyn's maths tiers only");
    tiers(c, &symdyn_peers::points(256, 1));
}

// No plots: they would need a font registered with plotters (the root crate's job).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = peers
}
criterion_main!(benches);
