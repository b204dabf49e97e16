//! The run-time backend against the build-time code, in one run:
//! - `compile/NAME`: spec file to callable functions (front end, egg, Cranelift);
//! - `rhs/NAME/{build,run}` and `rhs_and_jacobian/NAME/{build,run}`: one evaluation of
//!   the registry's function and of the compiled one, through the same `ModelInfo`
//!   slice interface the tools call.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn_jit::{JitModel, JitOptions};

fn spec(name: &str) -> PathBuf {
    let info = symdyn_models::find(name).expect("registry model");
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../model-spec")
        .join(info.spec)
}

/// What the CLI compiles for a simulation: no parameter Jacobians.
fn sim_opts() -> JitOptions {
    JitOptions {
        param_jacobians: false,
        ..Default::default()
    }
}

fn compile(c: &mut Criterion) {
    let mut g = c.benchmark_group("compile");
    g.sample_size(10);
    for name in ["vehicle14_magic_formula", "vehicle14_tir"] {
        let path = spec(name);
        g.bench_function(name, |b| {
            b.iter(|| JitModel::compile(black_box(&path), &sim_opts()).expect("compiles"))
        });
    }
    g.finish();
}

fn evaluate(c: &mut Criterion) {
    for name in ["vehicle14_magic_formula", "vehicle14_tir"] {
        let build = symdyn_models::find(name).expect("registry model");
        let jit = JitModel::compile(&spec(name), &sim_opts()).expect("compiles");
        let run = jit.info().expect("a slot");
        let (n, x, p) = (build.n_states(), build.x0.to_vec(), build.param_defaults);
        let mut u = vec![0.0; build.n_inputs()];
        u[0] = 0.5;
        let (mut dx, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
        let mut g = c.benchmark_group(format!("rhs/{name}"));
        for (label, info) in [("build", build), ("run", run)] {
            g.bench_function(label, |b| {
                b.iter(|| (info.rhs)(0.0, black_box(&x), &u, p, &mut dx).expect("shapes"))
            });
        }
        g.finish();
        let mut g = c.benchmark_group(format!("rhs_and_jacobian/{name}"));
        for (label, info) in [("build", build), ("run", run)] {
            g.bench_function(label, |b| {
                b.iter(|| {
                    (info.rhs_and_jacobian)(0.0, black_box(&x), &u, p, &mut dx, &mut jac)
                        .expect("shapes")
                })
            });
        }
        g.finish();
    }
}

criterion_group!(benches, compile, evaluate);
criterion_main!(benches);
