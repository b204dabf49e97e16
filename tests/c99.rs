//! The C99 headers (`symdyn codegen --lang c`, compiled by gcc with `-std=c99 -Wall -Wextra
//! -Wpedantic -Werror` in the `c-check` crate) compute what their artifacts mean: every
//! function of every model at random points equals the IR interpreter with the platform's
//! maths (the header calls `<math.h>`) to 1e-13 of each output's scale, and the Rust code
//! (symdyn's kernels, within 2 ulp per call) to 1e-10; the `float` headers agree with the
//! f64 Rust code to 1e-4 of each row's scale on the vehicles; and `NAME_params_validate`
//! names the first parameter out of its bounds.

use crate::common;

use std_check::builtins;

use c_check::{C_MODELS, C_MODELS_F32};
use rand::rngs::StdRng;
use rand::SeedableRng;
use symdyn::models::{ModelInfo, MODELS};

/// `a` equals `b` to `rel` of the larger of their magnitudes and `scale`.
fn close(a: f64, b: f64, rel: f64, scale: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan()) || (a - b).abs() <= rel * a.abs().max(b.abs()).max(scale)
}

fn assert_all_close(what: &str, model: &str, c: &[f64], r: &[f64], rel: f64, of: &str) {
    assert_eq!(c.len(), r.len(), "{model}: {what}: lengths");
    let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (k, (a, b)) in c.iter().zip(r).enumerate() {
        assert!(
            close(*a, *b, rel, rel * scale),
            "{model}: {what}[{k}]: C {a} vs {of} {b}"
        );
    }
}

/// A row-major `rows × cols` matrix from structural non-zeros and their values.
fn dense(
    pattern: &[(usize, usize, symdyn::codegen::ir::Id)],
    vals: &[f64],
    cols: usize,
    rows: usize,
) -> Vec<f64> {
    let mut out = vec![0.0; rows * cols];
    for (&(i, j, _), v) in pattern.iter().zip(vals) {
        out[i * cols + j] = *v;
    }
    out
}

/// Every C function's expected values at `pt` by the interpreter, with the platform's
/// maths: the artifact each is emitted from, scattered as the function stores it.
fn oracle(m: &symdyn::codegen::Model, pt: &common::Point) -> Vec<(&'static str, Vec<f64>)> {
    use symdyn::codegen::{Artifact, EmitOptions};
    let calls = EmitOptions {
        inline: false,
        ..Default::default()
    };
    let ev = |a| m.eval_artifact_as(a, &calls, pt.t, &pt.x, &pt.u, &pt.p);
    let (n, nu, ny) = (m.states.len(), m.inputs.len(), m.outputs.len());
    let fused = ev(Artifact::RhsAndJacobian);
    let jac = dense(&m.jac, &fused[n..], n, n);
    vec![
        ("rhs", ev(Artifact::Rhs)),
        ("jacobian", jac.clone()),
        ("jacobian_sparse", fused[n..].to_vec()),
        (
            "input_jacobian",
            dense(&m.input_jac, &ev(Artifact::InputJacobian), nu, n),
        ),
        ("outputs", ev(Artifact::Outputs)),
        (
            "output_jacobian",
            dense(&m.output_jac, &ev(Artifact::OutputJacobian), n, ny),
        ),
        (
            "output_input_jacobian",
            dense(
                &m.output_input_jac,
                &ev(Artifact::OutputInputJacobian),
                nu,
                ny,
            ),
        ),
        ("rhs_and_jacobian dx", fused[..n].to_vec()),
        ("rhs_and_jacobian jac", jac),
    ]
}

fn info(name: &str) -> &'static ModelInfo {
    MODELS.iter().find(|m| m.name == name).unwrap()
}

#[test]
fn every_c_function_of_every_model_equals_the_rust_one() {
    // The spec with every builtin is not in the registry: its std build (std-check) is.
    let builtins_info = symdyn::models::model_info!(builtins, "builtins.model");
    // The models on every core, each with points of its own.
    let checked: usize = symdyn::codegen::build::par_map(C_MODELS, |cm| {
        let mut rng = StdRng::seed_from_u64(common::seed_of(cm.name));
        let mut checked = 0;
        let (info, spec) = match MODELS.iter().find(|m| m.name == cm.name) {
            Some(i) => (i, format!("model-spec/{}", i.spec)),
            None if cm.name == "builtins" || cm.name == "builtins_chunked" => {
                (&builtins_info, "tests/specs/builtins.model".to_string())
            }
            None => panic!("no Rust model `{}`", cm.name),
        };
        let model = common::compile(&spec);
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
            let mut c_values: Vec<(&str, Vec<f64>)> = Vec::new();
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
                let c = run_c(cf, len);
                assert_all_close(what, cm.name, &c, &run_r(rf, len), 1e-10, "Rust");
                c_values.push((what, c));
            }
            let np = info.n_params();
            let pj = info.param_jacobians.as_ref();
            assert_eq!(cm.param_jacobian.is_some(), pj.is_some(), "{}", cm.name);
            if let (Some(pj), Some(cs), Some(ce)) =
                (pj, cm.param_jacobian, cm.output_param_jacobian)
            {
                let o = &model;
                let ev = |a| o.eval_artifact(a, pt.t, &pt.x, &pt.u, &pt.p);
                for (what, cf, rf, pattern, art, rows) in [
                    (
                        "param_jacobian",
                        cs,
                        pj.param_jacobian,
                        &model.param_jac,
                        symdyn::codegen::Artifact::ParamJacobian,
                        n,
                    ),
                    (
                        "output_param_jacobian",
                        ce,
                        pj.output_param_jacobian,
                        &model.output_param_jac,
                        symdyn::codegen::Artifact::OutputParamJacobian,
                        ny,
                    ),
                ] {
                    // Compared as ∂/∂ln p (the parameters span orders of magnitude),
                    // each entry to 1e-9 of its row's largest: terms that cancel leave
                    // rounding of their own size, which call and inline maths round
                    // differently.
                    let per_ln_p = |v: Vec<f64>| -> Vec<f64> {
                        v.iter()
                            .enumerate()
                            .map(|(k, x)| x * pt.p[k % np].abs())
                            .collect()
                    };
                    let c = per_ln_p(run_c(cf, rows * np));
                    let r = per_ln_p(run_r(rf, rows * np));
                    let oracle = per_ln_p(dense(pattern, &ev(art), np, rows));
                    for (of, other) in [("Rust", &r), ("the interpreter", &oracle)] {
                        for i in 0..rows {
                            let row = &other[i * np..(i + 1) * np];
                            let scale = row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                            for j in 0..np {
                                let (a, b) = (c[i * np + j], row[j]);
                                assert!(
                                    (a - b).abs() <= 1e-9 * scale || a == b,
                                    "{}: {what}[{i}][{j}]: C {a} vs {of} {b}",
                                    cm.name
                                );
                            }
                        }
                    }
                }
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
            assert_all_close(
                "rhs_and_jacobian dx",
                cm.name,
                &dx[..n],
                &rdx,
                1e-10,
                "Rust",
            );
            assert_all_close(
                "rhs_and_jacobian jac",
                cm.name,
                &jac[..n * n],
                &rjac,
                1e-10,
                "Rust",
            );
            c_values.push(("rhs_and_jacobian dx", dx[..n].to_vec()));
            c_values.push(("rhs_and_jacobian jac", jac[..n * n].to_vec()));
            for ((what, c), (w, o)) in c_values.iter().zip(oracle(&model, &pt)) {
                assert_eq!(*what, w);
                assert_all_close(what, cm.name, c, &o, 1e-13, "the interpreter");
            }
            checked += 1;
        }
        checked
    })
    .into_iter()
    .sum();
    assert_eq!(
        checked,
        50 * C_MODELS.len(),
        "every C model checked at 50 points"
    );
    // And the C models are all the models: a model the C build left out (an unreadable
    // folder, a filter) would otherwise pass by not being there.
    for info in MODELS {
        assert!(
            C_MODELS.iter().any(|c| c.name == info.name),
            "model `{}` has no double C header in c-check",
            info.name
        );
        assert!(
            C_MODELS_F32.iter().any(|c| c.name == info.name),
            "model `{}` has no float C header in c-check",
            info.name
        );
    }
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
