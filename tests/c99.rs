//! The C99 headers (`symdyn codegen --lang c`, compiled by gcc with `-std=c99 -Wall -Wextra
//! -Wpedantic -Werror` in the `c-check` crate) compute what the Rust code computes: every
//! function of every model at random points, to 1e-13 of each output's scale; the `float`
//! headers agree with the f64 Rust code to 1e-4 of each row's scale on the vehicles; and
//! `NAME_params_validate` names the first parameter out of its bounds.

mod common;

#[rustfmt::skip]
#[path = "generated/builtins.rs"]
#[allow(dead_code)]
mod builtins;

use c_check::{C_MODELS, C_MODELS_F32};
use rand::rngs::StdRng;
use rand::SeedableRng;
use symdyn::models::{ModelInfo, MODELS};

/// `a` equals `b` to `rel` of the larger of their magnitudes and `scale`.
fn close(a: f64, b: f64, rel: f64, scale: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan()) || (a - b).abs() <= rel * a.abs().max(b.abs()).max(scale)
}

fn assert_all_close(what: &str, model: &str, c: &[f64], r: &[f64]) {
    let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (k, (a, b)) in c.iter().zip(r).enumerate() {
        assert!(
            close(*a, *b, 1e-13, 1e-13 * scale),
            "{model}: {what}[{k}]: C {a} vs Rust {b}"
        );
    }
}

fn info(name: &str) -> &'static ModelInfo {
    MODELS.iter().find(|m| m.name == name).unwrap()
}

#[test]
fn every_c_function_of_every_model_equals_the_rust_one() {
    let mut rng = StdRng::seed_from_u64(99);
    let mut checked = 0;
    // The spec with every builtin is not in the registry: its committed std output is.
    let builtins_info = symdyn::models::model_info!(builtins, "builtins.model");
    for cm in C_MODELS {
        let info = match MODELS.iter().find(|m| m.name == cm.name) {
            Some(i) => i,
            None if cm.name == "builtins" || cm.name == "builtins_chunked" => &builtins_info,
            None => panic!("no Rust model `{}`", cm.name),
        };
        let (n, m, ny) = (info.n_states(), info.n_inputs(), info.n_outputs());
        for _ in 0..50 {
            let pt = common::point(&mut rng, info, 1.0);
            let run_c = |f: c_check::CFn, len: usize| {
                let mut o = vec![0.0; len.max(1)];
                // SAFETY: the wrappers read N_STATES, N_INPUTS and N_PARAMS values and
                // write `len` (the sizes of the model they were generated for).
                unsafe {
                    f(
                        pt.t,
                        pt.x.as_ptr(),
                        pt.u.as_ptr(),
                        pt.p.as_ptr(),
                        o.as_mut_ptr(),
                    )
                };
                o.truncate(len);
                o
            };
            let run_r = |f: symdyn::models::SliceFn, len: usize| {
                let mut o = vec![0.0; len];
                f(pt.t, &pt.x, &pt.u, &pt.p, &mut o).unwrap();
                o
            };
            for (what, cf, rf, len) in [
                ("rhs", cm.rhs, info.rhs, n),
                ("jacobian", cm.jacobian, info.jacobian, n * n),
                (
                    "jacobian_sparse",
                    cm.jacobian_sparse,
                    info.jacobian_sparse,
                    info.jac_pattern.len(),
                ),
                (
                    "input_jacobian",
                    cm.input_jacobian,
                    info.input_jacobian,
                    n * m,
                ),
                ("outputs", cm.outputs, info.outputs, ny),
                (
                    "output_jacobian",
                    cm.output_jacobian,
                    info.output_jacobian,
                    ny * n,
                ),
                (
                    "output_input_jacobian",
                    cm.output_input_jacobian,
                    info.output_input_jacobian,
                    ny * m,
                ),
            ] {
                assert_all_close(what, cm.name, &run_c(cf, len), &run_r(rf, len));
            }
            let (mut dx, mut jac) = (vec![0.0; n.max(1)], vec![0.0; (n * n).max(1)]);
            // SAFETY: as above, with dx of N_STATES and jac of N_STATES^2 values.
            unsafe {
                (cm.rhs_and_jacobian)(
                    pt.t,
                    pt.x.as_ptr(),
                    pt.u.as_ptr(),
                    pt.p.as_ptr(),
                    dx.as_mut_ptr(),
                    jac.as_mut_ptr(),
                )
            };
            let (mut rdx, mut rjac) = (vec![0.0; n], vec![0.0; n * n]);
            (info.rhs_and_jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut rdx, &mut rjac).unwrap();
            assert_all_close("rhs_and_jacobian dx", cm.name, &dx[..n], &rdx);
            assert_all_close("rhs_and_jacobian jac", cm.name, &jac[..n * n], &rjac);
            checked += 1;
        }
    }
    assert_eq!(checked, 50 * C_MODELS.len(), "every model checked");
}

#[test]
fn params_validate_in_c_names_the_first_parameter_out_of_bounds() {
    let qc = C_MODELS.iter().find(|m| m.name == "quarter_car").unwrap();
    let mut p = info("quarter_car").param_defaults.to_vec();
    // SAFETY: the wrapper reads N_PARAMS values.
    let validate = |p: &[f64]| unsafe { (qc.validate)(p.as_ptr()) };
    assert_eq!(validate(&p), -1);
    p[symdyn::models::quarter_car::param::k_s] = 0.0;
    assert_eq!(validate(&p), symdyn::models::quarter_car::param::k_s as i32);
    p[symdyn::models::quarter_car::param::m_s] = f64::NAN;
    assert_eq!(validate(&p), symdyn::models::quarter_car::param::m_s as i32);
}

#[test]
fn the_float_headers_agree_with_f64_on_the_vehicles() {
    use rand::Rng;
    let mut rng = StdRng::seed_from_u64(3232);
    for cm in C_MODELS_F32
        .iter()
        .filter(|m| m.name.starts_with("vehicle14_"))
    {
        let info = info(cm.name);
        let n = info.n_states();
        let mut rows = Vec::new();
        for _ in 0..200 {
            let mut x = info.x0.to_vec();
            let v: f64 = rng.gen_range(5.0..40.0);
            for (i, name) in info.state_names.iter().enumerate() {
                x[i] = match *name {
                    "v_x" => v,
                    "v_y" => rng.gen_range(-1.0..1.0),
                    "r" => rng.gen_range(-0.5..0.5),
                    s if s.starts_with("omega") => v / 0.285 * rng.gen_range(0.97..1.03),
                    _ => rng.gen_range(-0.02..0.02),
                };
            }
            let u: Vec<f64> = (0..info.n_inputs())
                .map(|_| rng.gen_range(-0.1..0.1))
                .collect();
            let p = info.param_defaults.to_vec();
            let mut r = vec![0.0; n];
            (info.rhs)(0.0, &x, &u, &p, &mut r).unwrap();
            let (x32, u32, p32): (Vec<f32>, Vec<f32>, Vec<f32>) = (
                x.iter().map(|&v| v as f32).collect(),
                u.iter().map(|&v| v as f32).collect(),
                p.iter().map(|&v| v as f32).collect(),
            );
            let mut c = vec![0.0f32; n];
            // SAFETY: the wrapper reads and writes the sizes of this model.
            unsafe {
                (cm.rhs)(
                    0.0,
                    x32.as_ptr(),
                    u32.as_ptr(),
                    p32.as_ptr(),
                    c.as_mut_ptr(),
                )
            };
            rows.push((r, c));
        }
        for i in 0..n {
            let scale = rows.iter().map(|(r, _)| r[i].abs()).fold(0.0, f64::max);
            for (r, c) in &rows {
                assert!(
                    (r[i] - f64::from(c[i])).abs() <= 1e-4 * scale.max(1e-12),
                    "{}: rhs[{i}] float {} vs double {} (scale {scale})",
                    cm.name,
                    c[i],
                    r[i]
                );
            }
        }
    }
}
