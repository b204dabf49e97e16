//! symdyn's run-time compiler beside DiffSL's Cranelift back end (diffsol's ODE language,
//! `diffsl` 0.12 with `cranelift`), on the same ODEs, each written in both languages from
//! one description: the Robertson problem (3 states) and a chain of 100 masses between
//! two walls (200 states). One run gives both numbers:
//! - `diffsl/compile/MODEL/{symdyn,diffsl}`: source text to callable functions (symdyn:
//!   parse, check, differentiate, egg, and every function of the generated API;
//!   DiffSL: parse and compile its functions);
//! - `diffsl/rhs/MODEL/{symdyn,diffsl}`: one right-hand side at the same state.
//!
//! Before anything is timed, the two right-hand sides agree (1e-12 relative).
//!
//! `cargo bench -p symdyn-peers --features diffsl --bench diffsl`

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use diffsl::execution::compiler::CompilerOptions;
use diffsl::{Compiler, CraneliftJitModule};
use symdyn_jit::{JitModel, JitOptions};

/// One ODE in both languages, and a state to evaluate it at.
struct Ode {
    name: &'static str,
    symdyn: String,
    diffsl: String,
    x: Vec<f64>,
}

fn robertson() -> Ode {
    let symdyn = "model robertson_peer {
    param k1 = 0.04;
    param k2 = 1.0e4;
    param k3 = 3.0e7;
    state y1 = 1.0;
    state y2 = 0.0;
    state y3 = 0.0;
    der y1 = -k1 * y1 + k2 * y2 * y3;
    der y2 = k1 * y1 - k2 * y2 * y3 - k3 * y2 * y2;
    der y3 = k3 * y2 * y2;
}
"
    .to_string();
    let diffsl = "k1 { 0.04 }
k2 { 10000.0 }
k3 { 30000000.0 }
u_i { y1 = 1.0, y2 = 0.0, y3 = 0.0 }
F_i {
  -k1 * y1 + k2 * y2 * y3,
  k1 * y1 - k2 * y2 * y3 - k3 * y2 * y2,
  k3 * y2 * y2,
}
"
    .to_string();
    Ode {
        name: "robertson",
        symdyn,
        diffsl,
        x: vec![0.9, 3e-5, 0.1],
    }
}

/// `n` masses between two walls, neighbours joined by a spring and a damper.
fn chain(n: usize) -> Ode {
    let q = |i: isize| -> Option<String> { (i >= 0 && (i as usize) < n).then(|| format!("q{i}")) };
    let v = |i: isize| -> Option<String> { (i >= 0 && (i as usize) < n).then(|| format!("v{i}")) };
    // k (q_{i-1} - 2 q_i + q_{i+1}) + c (v_{i-1} - 2 v_i + v_{i+1}), walls at rest.
    let force = |i: isize| -> String {
        let side = |f: &dyn Fn(isize) -> Option<String>| {
            let mut s = format!("-2.0 * {}", f(i).unwrap_or_default());
            for j in [i - 1, i + 1] {
                if let Some(name) = f(j) {
                    s.push_str(&format!(" + {name}"));
                }
            }
            s
        };
        format!("(k * ({}) + c * ({})) / m", side(&q), side(&v))
    };
    let mut symdyn = String::from(
        "model chain_peer {\n    param k = 100.0;\n    param c = 0.1;\n    param m = 1.0;\n",
    );
    let mut u = Vec::new();
    let mut f_q = Vec::new();
    let mut f_v = Vec::new();
    let mut x = Vec::new();
    for i in 0..n as isize {
        let q0 = 0.01 * (i as f64).sin();
        symdyn.push_str(&format!(
            "    state q{i} = {q0:?};\n    state v{i} = 0.0;\n"
        ));
        symdyn.push_str(&format!(
            "    der q{i} = v{i};\n    der v{i} = {};\n",
            force(i)
        ));
        u.push(format!("q{i} = {q0:?}"));
        f_q.push(format!("v{i}"));
        f_v.push(force(i));
        x.push(q0);
    }
    symdyn.push_str("}\n");
    // symdyn's states interleave (q0, v0, q1, ...); DiffSL's in the order of `u_i`.
    let mut order = Vec::new();
    let mut f = Vec::new();
    for i in 0..n {
        order.push(u[i].clone());
        order.push(format!("v{i} = 0.0"));
        f.push(f_q[i].clone());
        f.push(f_v[i].clone());
    }
    let diffsl = format!(
        "k {{ 100.0 }}\nc {{ 0.1 }}\nm {{ 1.0 }}\nu_i {{\n  {}\n}}\nF_i {{\n  {}\n}}\n",
        order.join(",\n  "),
        f.join(",\n  ")
    );
    let x = x
        .iter()
        .enumerate()
        .flat_map(|(i, &q)| [q, 0.002 * i as f64])
        .collect();
    Ode {
        name: "chain100",
        symdyn,
        diffsl,
        x,
    }
}

fn symdyn_model(ode: &Ode) -> JitModel {
    JitModel::compile_source(
        Path::new(&format!("{}.model", ode.name)),
        &ode.symdyn,
        &JitOptions {
            param_jacobians: false,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", ode.name))
}

fn diffsl_model(ode: &Ode) -> Compiler<CraneliftJitModule, f64> {
    Compiler::from_discrete_str(&ode.diffsl, CompilerOptions::default())
        .unwrap_or_else(|e| panic!("{} in DiffSL: {e}", ode.name))
}

fn bench(c: &mut Criterion) {
    for ode in [robertson(), chain(100)] {
        let s = symdyn_model(&ode);
        let d = diffsl_model(&ode);
        let (p, u) = (s.param_defaults().to_vec(), vec![0.0; s.n_inputs()]);
        let mut data = d.get_new_data();
        let mut x0 = vec![0.0; s.n_states()];
        d.set_u0(&mut x0, &mut data);
        assert_eq!(x0, s.x0(), "{}: the same initial state", ode.name);
        let (mut fs, mut fd) = (vec![0.0; s.n_states()], vec![0.0; s.n_states()]);
        s.rhs(0.0, &ode.x, &u, &p, &mut fs).expect("shapes");
        d.rhs(0.0, &ode.x, &mut data, &mut fd);
        for (i, (a, b)) in fs.iter().zip(&fd).enumerate() {
            assert!(
                (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300),
                "{}: component {i}: symdyn {a}, DiffSL {b}",
                ode.name
            );
        }
        let mut g = c.benchmark_group(format!("diffsl/compile/{}", ode.name));
        g.sample_size(10);
        g.bench_function("symdyn", |b| b.iter(|| symdyn_model(black_box(&ode))));
        g.bench_function("diffsl", |b| b.iter(|| diffsl_model(black_box(&ode))));
        g.finish();
        let mut g = c.benchmark_group(format!("diffsl/rhs/{}", ode.name));
        g.bench_function("symdyn", |b| {
            b.iter(|| {
                s.rhs(0.0, black_box(&ode.x), &u, &p, &mut fs)
                    .expect("shapes")
            })
        });
        g.bench_function("diffsl", |b| {
            b.iter(|| d.rhs(0.0, black_box(&ode.x), &mut data, &mut fd))
        });
        g.finish();
    }
}

criterion_group! {
    name = benches;
    // No plots: criterion's plotting needs fonts a fresh machine may not have.
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
