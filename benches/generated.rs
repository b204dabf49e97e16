//! Evaluation time of the generated functions of every model in `model-spec/`, with
//! equality saturation (`egg`) and without (`no_egg`: folding and CSE only).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn::models::{ModelInfo, MODELS};
use symdyn_models_twins::unoptimised;

fn bench_info(c: &mut Criterion, info: &ModelInfo, label: &str) {
    let n = info.n_states();
    let x: Vec<f64> = info.x0.iter().map(|v| v + 0.01).collect();
    let u = vec![0.001; info.n_inputs()];
    let p = info.param_defaults.to_vec();
    let mut dx = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    let mut g = c.benchmark_group(format!("{}/{label}", info.name));
    g.bench_function("rhs", |b| {
        b.iter(|| (info.rhs)(0.0, black_box(&x), &u, &p, &mut dx).unwrap())
    });
    g.bench_function("jacobian", |b| {
        b.iter(|| (info.jacobian)(0.0, black_box(&x), &u, &p, &mut jac).unwrap())
    });
    g.bench_function("rhs_and_jacobian", |b| {
        b.iter(|| (info.rhs_and_jacobian)(0.0, black_box(&x), &u, &p, &mut dx, &mut jac).unwrap())
    });
    g.finish();
}

fn generated(c: &mut Criterion) {
    for info in MODELS {
        bench_info(c, info, "egg");
        if let Some(p) = unoptimised::MODELS.iter().find(|m| m.name == info.name) {
            bench_info(c, p, "no_egg");
        }
    }
}

/// The typed functions of one module directly (no slice wrapper).
macro_rules! typed_one {
    ($c:expr, $label:expr, $name:ident, $($m:ident)::+) => {{
        use $($m)::+ as m;
        // A batch of 256 states per iteration: sub-nanosecond calls are measured as a
        // throughput, not as call overhead.
        let xs: Vec<[f64; m::N_STATES]> = (0..256)
            .map(|k| m::X0.map(|v| v + 0.001 * f64::from(k)))
            .collect();
        let u = [0.001; m::N_INPUTS];
        let p = m::Params::default();
        let mut dx = [0.0; m::N_STATES];
        let mut jac = [[0.0; m::N_STATES]; m::N_STATES];
        let mut g = $c.benchmark_group(concat!("typed/", stringify!($name)));
        g.throughput(criterion::Throughput::Elements(xs.len() as u64));
        g.bench_function(concat!($label, "/rhs"), |b| {
            b.iter(|| {
                for x in &xs {
                    m::rhs(0.0, black_box(x), &u, &p, &mut dx);
                    black_box(&dx);
                }
            })
        });
        g.bench_function(concat!($label, "/jacobian"), |b| {
            b.iter(|| {
                for x in &xs {
                    m::jacobian(0.0, black_box(x), &u, &p, &mut jac);
                    black_box(&jac);
                }
            })
        });
        g.bench_function(concat!($label, "/rhs_and_jacobian"), |b| {
            b.iter(|| {
                for x in &xs {
                    m::rhs_and_jacobian(0.0, black_box(x), &u, &p, &mut dx, &mut jac);
                    black_box((&dx, &jac));
                }
            })
        });
        g.finish();
    }};
}

/// Egg on and off, for each named model.
macro_rules! typed {
    ($c:expr, $($name:ident),*) => {$(
        typed_one!($c, "egg", $name, symdyn::models::$name);
        typed_one!($c, "no_egg", $name, symdyn_models_twins::unoptimised::$name);
    )*};
}

fn typed_fns(c: &mut Criterion) {
    typed!(c, damped_oscillator, quarter_car, van_der_pol);
}

fn rk4(c: &mut Criterion) {
    use symdyn::models::quarter_car as qc;
    use symdyn::runtime::{ModelSystem, Rk4};
    let mut sys = ModelSystem::new(qc::rhs, qc::Params::default(), |t, _: &[f64; 4]| {
        [0.01 * (t * 10.0).sin()]
    });
    let mut rk = Rk4::new();
    let mut x = qc::X0;
    let mut t = 0.0;
    c.bench_function("quarter_car/rk4_step", |b| {
        b.iter(|| {
            rk.advance(&mut sys, t, black_box(&mut x), 1e-3);
            t += 1e-3;
        })
    });
}

/// 256 rolling states of the 14-DOF car (15-28 m/s, a little sideslip and yaw).
fn rolling_states() -> Vec<[f64; symdyn::models::vehicle14_magic_formula::N_STATES]> {
    use symdyn::models::vehicle14_magic_formula as m;
    (0..256)
        .map(|k| {
            let mut x = m::X0;
            let v = 15.0 + 0.05 * f64::from(k);
            x[m::state::v_x] = v;
            x[m::state::v_y] = 0.002 * f64::from(k % 7);
            x[m::state::r] = 0.001 * f64::from(k % 11);
            for w in [
                m::state::omega_fl,
                m::state::omega_fr,
                m::state::omega_rl,
                m::state::omega_rr,
            ] {
                x[w] = v / 0.285;
            }
            x
        })
        .collect()
}

/// The rhs of the car on MF 6.1 tyres from a .tir file (`vehicle14_tir`) against the
/// built-in Magic Formula car, over the same 256 rolling states in one run.
fn vehicle_tir(c: &mut Criterion) {
    use symdyn::models::vehicle14_magic_formula as m;
    use symdyn::models::vehicle14_tir as t;
    let xs = rolling_states();
    let mut u = [0.0; m::N_INPUTS];
    u[m::input::delta_sw] = 0.5;
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/tyres/mfeval-examples/MagicFormula61_Parameters.tir"
    );
    let tyre = symdyn::tyre::load(std::path::Path::new(file)).expect("the example file reads");
    let mut pa = t::PARAM_DEFAULTS;
    for (k, name) in t::PARAM_NAMES.iter().enumerate() {
        if let Some(f) = name
            .strip_prefix("tyre_f_")
            .or_else(|| name.strip_prefix("tyre_r_"))
        {
            pa[k] = tyre.get(f);
        }
    }
    let (pm, pt) = (m::Params::default(), t::Params::from_array(&pa));
    let mut g = c.benchmark_group("typed/vehicle14_tir");
    g.throughput(criterion::Throughput::Elements(xs.len() as u64));
    g.bench_function("rhs_magic_formula", |b| {
        let mut dx = [0.0; m::N_STATES];
        b.iter(|| {
            for x in &xs {
                m::rhs(0.0, black_box(x), &u, &pm, &mut dx);
                black_box(&dx);
            }
        })
    });
    g.bench_function("rhs_tir_mf61", |b| {
        let mut dx = [0.0; t::N_STATES];
        b.iter(|| {
            for x in &xs {
                t::rhs(0.0, black_box(x), &u, &pt, &mut dx);
                black_box(&dx);
            }
        })
    });
    g.finish();
}

/// The 14-DOF Magic Formula car in f64 and f32, and its dense fused function beside the
/// sparse one and the Jacobian-only one (all three inline one shared body), over 256
/// rolling states.
fn vehicle_precision(c: &mut Criterion) {
    use symdyn::models::vehicle14_magic_formula as m;
    use symdyn_models_twins::f32::vehicle14_magic_formula as s;
    let xs = rolling_states();
    let xs32: Vec<[f32; m::N_STATES]> = xs.iter().map(|x| x.map(|v| v as f32)).collect();
    let mut u = [0.0; m::N_INPUTS];
    u[m::input::delta_sw] = 0.5;
    let u32 = u.map(|v| v as f32);
    let (p, p32) = (m::Params::default(), s::Params::default());
    let mut g = c.benchmark_group("typed/vehicle14_magic_formula");
    g.throughput(criterion::Throughput::Elements(xs.len() as u64));
    g.bench_function("rhs_f64", |b| {
        let mut dx = [0.0; m::N_STATES];
        b.iter(|| {
            for x in &xs {
                m::rhs(0.0, black_box(x), &u, &p, &mut dx);
                black_box(&dx);
            }
        })
    });
    g.bench_function("rhs_f32", |b| {
        let mut dx = [0.0f32; m::N_STATES];
        b.iter(|| {
            for x in &xs32 {
                s::rhs(0.0, black_box(x), &u32, &p32, &mut dx);
                black_box(&dx);
            }
        })
    });
    // The C99 header of the same model, compiled by gcc -O3 (the c-check crate).
    let c = c_check::C_MODELS
        .iter()
        .find(|c| c.name == "vehicle14_magic_formula")
        .expect("every model has a C header");
    let pa = p.to_array();
    g.bench_function("rhs_c_f64", |b| {
        let mut dx = [0.0; m::N_STATES];
        b.iter(|| {
            for x in &xs {
                // SAFETY: the wrapper reads and writes this model's sizes.
                unsafe {
                    (c.rhs)(
                        0.0,
                        black_box(x).as_ptr(),
                        u.as_ptr(),
                        pa.as_ptr(),
                        dx.as_mut_ptr(),
                    )
                };
                black_box(&dx);
            }
        })
    });
    g.bench_function("rhs_and_jacobian", |b| {
        let (mut dx, mut jac) = ([0.0; m::N_STATES], [[0.0; m::N_STATES]; m::N_STATES]);
        b.iter(|| {
            for x in &xs {
                m::rhs_and_jacobian(0.0, black_box(x), &u, &p, &mut dx, &mut jac);
                black_box(&jac);
            }
        })
    });
    g.bench_function("jacobian_sparse", |b| {
        let mut vals = [0.0; m::JAC_NNZ];
        b.iter(|| {
            for x in &xs {
                m::jacobian_sparse(0.0, black_box(x), &u, &p, &mut vals);
                black_box(&vals);
            }
        })
    });
    g.bench_function("rhs_and_jacobian_sparse", |b| {
        let (mut dx, mut vals) = ([0.0; m::N_STATES], [0.0; m::JAC_NNZ]);
        b.iter(|| {
            for x in &xs {
                m::rhs_and_jacobian_sparse(0.0, black_box(x), &u, &p, &mut dx, &mut vals);
                black_box(&vals);
            }
        })
    });
    g.finish();
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = generated, typed_fns, rk4, vehicle_precision, vehicle_tir
}
criterion_main!(benches);
