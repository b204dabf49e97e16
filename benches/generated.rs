//! Evaluation time of the generated functions of every model in `model-spec/`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn::models::MODELS;

fn generated(c: &mut Criterion) {
    for info in MODELS {
        let n = info.n_states();
        let x: Vec<f64> = info.x0.iter().map(|v| v + 0.01).collect();
        let u = vec![0.001; info.n_inputs()];
        let p = info.param_defaults.to_vec();
        let mut dx = vec![0.0; n];
        let mut jac = vec![0.0; n * n];
        let mut g = c.benchmark_group(info.name);
        g.bench_function("rhs", |b| {
            b.iter(|| (info.rhs)(0.0, black_box(&x), &u, &p, &mut dx).unwrap())
        });
        g.bench_function("jacobian", |b| {
            b.iter(|| (info.jacobian)(0.0, black_box(&x), &u, &p, &mut jac).unwrap())
        });
        g.bench_function("rhs_and_jacobian", |b| {
            b.iter(|| {
                (info.rhs_and_jacobian)(0.0, black_box(&x), &u, &p, &mut dx, &mut jac).unwrap()
            })
        });
        g.finish();
    }
}

fn rk4(c: &mut Criterion) {
    use symdyn::models::quarter_car as qc;
    use symdyn::runtime::{FixedStep, ModelSystem, Rk4};
    let mut sys = ModelSystem::new(qc::rhs, qc::Params::default(), |t, _: &[f64; 4]| {
        [0.01 * (t * 10.0).sin()]
    });
    let mut rk = Rk4::new();
    let mut x = qc::X0;
    let mut t = 0.0;
    c.bench_function("quarter_car/rk4_step", |b| {
        b.iter(|| {
            rk.step(&mut sys, t, black_box(&mut x), 1e-3);
            t += 1e-3;
        })
    });
}

criterion_group!(benches, generated, rk4);
criterion_main!(benches);
