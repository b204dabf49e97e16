//! Every registry model compiled at run time from its spec file gives the build-time
//! functions' values bit for bit: every function of the generated API, at 1,000 random
//! points each, with parameters inside their bounds.

use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use symdyn_jit::{JitModel, JitOptions};
use symdyn_models::{ModelInfo, MODELS};

const POINTS: usize = 1000;

fn spec_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../model-spec")
}

/// A random point near the model's own: states and inputs spread around X0 and zero,
/// parameters uniform inside their bounds (±30 % of the default where unbounded).
fn point(m: &JitModel, rng: &mut impl Rng) -> (f64, Vec<f64>, Vec<f64>, Vec<f64>) {
    let meta = m.meta();
    let x = meta
        .x0
        .iter()
        .map(|&v| v + rng.gen_range(-1.0..1.0) * (0.3 * v.abs()).max(0.5))
        .collect();
    let u = (0..m.n_inputs())
        .map(|_| rng.gen_range(-1.0..1.0))
        .collect();
    let p = meta
        .param_defaults
        .iter()
        .zip(&meta.bounds)
        .map(|(&d, b)| {
            let spread = (0.3 * d.abs()).max(1e-3);
            let (mut lo, mut hi) = (d - spread, d + spread);
            if let Some(b) = b {
                lo = lo.max(b.lo);
                hi = hi.min(b.hi);
            }
            let v = if hi > lo { rng.gen_range(lo..=hi) } else { d };
            match b {
                Some(b) if !b.contains(v) => d,
                _ => v,
            }
        })
        .collect();
    (rng.gen_range(0.0..10.0), x, u, p)
}

/// Equal bits, or both NaN (a NaN's payload is the instruction's, not the model's).
fn same(a: &[f64], b: &[f64]) -> Option<usize> {
    a.iter()
        .zip(b)
        .position(|(x, y)| x.to_bits() != y.to_bits() && !(x.is_nan() && y.is_nan()))
}

type Eval<'a> = Box<dyn Fn(&[f64], &[f64], &[f64], f64, &mut [f64]) + 'a>;
type Both<'a> = (&'a str, usize, Eval<'a>, Eval<'a>);

fn check_model(info: &ModelInfo) -> usize {
    let path = spec_dir().join(info.spec);
    let opts = JitOptions {
        param_jacobians: info.param_jacobians.is_some(),
        ..Default::default()
    };
    let m = JitModel::compile(&path, &opts).unwrap_or_else(|e| panic!("{}: {e}", info.name));
    assert_eq!(m.name(), info.name);
    let meta = m.meta();
    let names = |v: &[symdyn_jit::Var]| v.iter().map(|v| v.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&meta.states), info.state_names, "{}", info.name);
    assert_eq!(names(&meta.inputs), info.input_names, "{}", info.name);
    assert_eq!(names(&meta.params), info.param_names, "{}", info.name);
    assert_eq!(names(&meta.outputs), info.output_names, "{}", info.name);
    assert_eq!(meta.x0, info.x0, "{}", info.name);
    assert_eq!(meta.param_defaults, info.param_defaults, "{}", info.name);
    assert_eq!(meta.jac_pattern, info.jac_pattern, "{}", info.name);
    assert_eq!(meta.input_jac_pattern, info.input_jac_pattern);
    assert_eq!(meta.output_jac_pattern, info.output_jac_pattern);
    assert_eq!(meta.output_input_jac_pattern, info.output_input_jac_pattern);
    if let Some(pj) = &info.param_jacobians {
        assert_eq!(meta.param_jac_pattern, pj.pattern);
        assert_eq!(meta.output_param_jac_pattern, pj.output_pattern);
    }
    let (n, nu, np, ny) = (m.n_states(), m.n_inputs(), m.n_params(), m.n_outputs());
    let nnz = info.jac_pattern.len();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x5eed ^ info.name.len() as u64);
    let jit = &m;
    macro_rules! pair {
        ($name:literal, $len:expr, $f:ident) => {
            (
                $name,
                $len,
                Box::new(|x: &[f64], u: &[f64], p: &[f64], t: f64, o: &mut [f64]| {
                    (info.$f)(t, x, u, p, o).unwrap()
                }) as Eval,
                Box::new(|x: &[f64], u: &[f64], p: &[f64], t: f64, o: &mut [f64]| {
                    jit.$f(t, x, u, p, o).unwrap()
                }) as Eval,
            )
        };
    }
    let mut fns: Vec<Both> = vec![
        pair!("rhs", n, rhs),
        pair!("jacobian", n * n, jacobian),
        pair!("jacobian_sparse", nnz, jacobian_sparse),
        pair!("input_jacobian", n * nu, input_jacobian),
        pair!("outputs", ny, outputs),
        pair!("output_jacobian", ny * n, output_jacobian),
        pair!("output_input_jacobian", ny * nu, output_input_jacobian),
    ];
    if let Some(pj) = info.param_jacobians {
        fns.push((
            "param_jacobian",
            n * np,
            Box::new(
                move |x: &[f64], u: &[f64], p: &[f64], t: f64, o: &mut [f64]| {
                    (pj.param_jacobian)(t, x, u, p, o).unwrap()
                },
            ),
            Box::new(|x: &[f64], u: &[f64], p: &[f64], t: f64, o: &mut [f64]| {
                jit.param_jacobian(t, x, u, p, o).unwrap().unwrap()
            }),
        ));
        fns.push((
            "output_param_jacobian",
            ny * np,
            Box::new(
                move |x: &[f64], u: &[f64], p: &[f64], t: f64, o: &mut [f64]| {
                    (pj.output_param_jacobian)(t, x, u, p, o).unwrap()
                },
            ),
            Box::new(|x: &[f64], u: &[f64], p: &[f64], t: f64, o: &mut [f64]| {
                jit.output_param_jacobian(t, x, u, p, o).unwrap().unwrap()
            }),
        ));
    } else {
        assert!(!m.has_param_jacobians());
    }
    let mut checked = 0;
    for _ in 0..POINTS {
        let (t, x, u, p) = point(&m, &mut rng);
        assert_eq!(
            (info.validate_params)(&p).unwrap().map(|e| e.index),
            m.validate_params(&p).unwrap().map(|e| e.index),
            "{}: validate_params",
            info.name
        );
        for (name, len, b, j) in &fns {
            let (mut ob, mut oj) = (vec![f64::NAN; *len], vec![-1.0; *len]);
            b(&x, &u, &p, t, &mut ob);
            j(&x, &u, &p, t, &mut oj);
            if let Some(k) = same(&ob, &oj) {
                panic!(
                    "{}::{name}[{k}] at t = {t}, x = {x:?}, u = {u:?}, p = {p:?}: build time {:e} ({:#x}), run time {:e} ({:#x})",
                    info.name, ob[k], ob[k].to_bits(), oj[k], oj[k].to_bits()
                );
            }
            checked += 1;
        }
        // The fused functions: dx and the Jacobian of one evaluation.
        let (mut db, mut dj) = (vec![0.0; n], vec![1.0; n]);
        let (mut jb, mut jj) = (vec![0.0; n * n], vec![1.0; n * n]);
        (info.rhs_and_jacobian)(t, &x, &u, &p, &mut db, &mut jb).unwrap();
        m.rhs_and_jacobian(t, &x, &u, &p, &mut dj, &mut jj).unwrap();
        assert_eq!(
            same(&db, &dj).or(same(&jb, &jj)),
            None,
            "{}: rhs_and_jacobian",
            info.name
        );
        let (mut vb, mut vj) = (vec![0.0; nnz], vec![1.0; nnz]);
        (info.rhs_and_jacobian_sparse)(t, &x, &u, &p, &mut db, &mut vb).unwrap();
        m.rhs_and_jacobian_sparse(t, &x, &u, &p, &mut dj, &mut vj)
            .unwrap();
        assert_eq!(
            same(&db, &dj).or(same(&vb, &vj)),
            None,
            "{}: rhs_and_jacobian_sparse",
            info.name
        );
        checked += 2;
    }
    checked
}

#[test]
fn every_registry_model_equals_its_build_time_functions_bit_for_bit() {
    let mut total = 0;
    for info in MODELS {
        total += check_model(info);
    }
    assert!(MODELS.len() >= 20, "{} models", MODELS.len());
    eprintln!(
        "{} models, {total} function evaluations compared",
        MODELS.len()
    );
}

/// The `ModelInfo` of a run-time model calls it: the tools take it as a registry entry.
#[test]
fn the_model_info_of_a_run_time_model_calls_it() {
    let m = JitModel::compile(
        &spec_dir().join("van_der_pol.model"),
        &JitOptions::default(),
    )
    .unwrap();
    let info = m.info().unwrap();
    assert!(std::ptr::eq(info, m.info().unwrap()), "one slot per model");
    let reg = symdyn_models::find("van_der_pol").unwrap();
    assert_eq!(info.state_names, reg.state_names);
    let (x, p) = (reg.x0, reg.param_defaults);
    let u = vec![0.3; reg.n_inputs()];
    let (mut a, mut b) = (vec![0.0; 2], vec![0.0; 2]);
    (info.rhs)(0.0, x, &u, p, &mut a).unwrap();
    (reg.rhs)(0.0, x, &u, p, &mut b).unwrap();
    assert_eq!(a, b);
    let e = (info.rhs)(0.0, &x[..1], &u, p, &mut a).unwrap_err();
    assert_eq!((e.what, e.expected, e.found), ("x", 2, 1));
}

/// A spec with errors is the `symdyn check` diagnostics, located.
#[test]
fn a_spec_with_errors_is_its_diagnostics() {
    let e = JitModel::compile_source(
        "bad.model".as_ref(),
        "model bad {\n    state x: f64 = 1.0;\n    der x = -k * x;\n}\n",
        &JitOptions::default(),
    )
    .unwrap_err();
    let text = e.to_string();
    assert!(text.contains("bad.model:3:"), "{text}");
    let wrong = JitModel::compile(
        &spec_dir().join("van_der_pol.model"),
        &JitOptions {
            name: Some("quarter_car".into()),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(
        wrong
            .to_string()
            .contains("holds model `van_der_pol`, not `quarter_car`"),
        "{wrong}"
    );
}

/// `min`, `max` and `signum` are compiled inline: the values of `f64::min`, `f64::max`
/// and `f64::signum` (what the build-time code calls) at the special values too, where
/// random points never fall (signed zeros, infinities, NaN).
#[test]
fn min_max_and_signum_are_rusts_at_the_special_values() {
    let spec = "model mm {\n    input a;\n    input b;\n    state x = 0.0;\n    der x = 0.0;\n    output lo = a.min(b);\n    output hi = a.max(b);\n    output s = a.signum();\n}\n";
    let m = JitModel::compile_source("mm.model".as_ref(), spec, &JitOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let special = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        1e-310,
    ];
    for a in special {
        for b in special {
            let mut y = [0.0; 3];
            m.outputs(0.0, &[0.0], &[a, b], &[], &mut y).unwrap();
            let want = [a.min(b), a.max(b), a.signum()];
            assert_eq!(same(&want, &y), None, "a = {a}, b = {b}: {want:?} vs {y:?}");
        }
    }
}
