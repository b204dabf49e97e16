//! Lookup tables: values and slopes against the interpolant computed by hand, the
//! Jacobian against central differences inside segments, the sparsity pattern, every
//! target's text, and the located errors of bad tables.

use std::path::PathBuf;

use symdyn_codegen::diag::{Diagnostics, Place};
use symdyn_codegen::emit::{self, EmitOptions, Lang};
use symdyn_codegen::{compile_source, CompileError, CompileOptions, Model};

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/specs/inline.model")
}

fn model(text: &str) -> Model {
    match compile_source(&path(), text, &CompileOptions::default()) {
        Ok(c) => c.model.expect("a model"),
        Err(e) => panic!("{e}"),
    }
}

fn errors(text: &str) -> Diagnostics {
    match compile_source(&path(), text, &CompileOptions::default()) {
        Err(CompileError::Spec(d)) => d,
        Err(e) => panic!("expected spec errors, got {e}"),
        Ok(_) => panic!("expected errors, the spec compiled:\n{text}"),
    }
}

fn at(d: &Diagnostics, needle: &str) -> (usize, usize) {
    let hits: Vec<usize> = (0..d.len())
        .filter(|&i| d.items[i].message.contains(needle))
        .collect();
    assert_eq!(hits.len(), 1, "expected one `{needle}` in:\n{}", d.render());
    let Place { line, col, .. } = d.place(hits[0]);
    (line, col)
}

const RPM: f64 = std::f64::consts::PI / 30.0;

/// Engine-map-like table (breakpoints in rpm scaled to rad/s) and a unitless one.
const SPEC: &str = "
const RPM = PI / 30.0;
/// Full-load torque.
table torque {
    x = [-10.0, 1000.0, 1200.0, 4500.0, 6500.0] * RPM [rad/s];
    y = [125.0, 284.0, 355.0, 444.0, 293.0] [N*m];
}
table gain {
    x = [0.0, 1.0];
    y = [2.0, 4.0];
}
model engine {
    param j = 1.0 [kg*m^2];
    input throttle [1];
    state w = 100.0 [rad/s];
    state z = 0.5;
    der w = throttle * torque(w) / j;
    der z = gain(z) * z - gain(throttle);
    output t_max = torque(w) [N*m];
}
";

/// The interpolant, written independently of the generator: `y0 + (v - x0)/(x1 - x0) *
/// (y1 - y0)` in the bracketing segment `x0 <= v < x1`, held beyond the ends (slope 0
/// there and at the last breakpoint).
fn interp(xs: &[f64], ys: &[f64], v: f64) -> (f64, f64) {
    if v < xs[0] {
        return (ys[0], 0.0);
    }
    if v >= xs[xs.len() - 1] {
        return (ys[ys.len() - 1], 0.0);
    }
    let i = (0..xs.len() - 1)
        .find(|&i| xs[i] <= v && v < xs[i + 1])
        .expect("inside");
    let s = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
    (
        ys[i] + (v - xs[i]) / (xs[i + 1] - xs[i]) * (ys[i + 1] - ys[i]),
        s,
    )
}

fn torque_axes() -> (Vec<f64>, Vec<f64>) {
    (
        [-10.0, 1000.0, 1200.0, 4500.0, 6500.0]
            .iter()
            .map(|r| r * RPM)
            .collect(),
        vec![125.0, 284.0, 355.0, 444.0, 293.0],
    )
}

#[test]
fn values_and_slopes_match_the_interpolant() {
    let m = model(SPEC);
    let (xs, ys) = torque_axes();
    let p = [1.0];
    // Below, inside each segment, on the breakpoints, above the end.
    let mut ws = vec![-50.0, xs[0], 700.0 * RPM, 800.0, 1e4];
    ws.extend(xs.iter().copied());
    for w in ws {
        let (want, slope) = interp(&xs, &ys, w);
        let x = [w, 0.25];
        let u = [0.7];
        let dx = m.eval(&m.rhs, 0.0, &x, &u, &p);
        let y = m.eval(&m.output_ids, 0.0, &x, &u, &p);
        assert!((y[0] - want).abs() <= 1e-12 * want.abs(), "w = {w}");
        assert!((dx[0] - 0.7 * want).abs() <= 1e-12 * want.abs(), "w = {w}");
        // ∂(der w)/∂w = throttle * slope / j exactly, in the segment the value lies in.
        let jac = m.eval(
            &m.jac.iter().map(|e| e.2).collect::<Vec<_>>(),
            0.0,
            &x,
            &u,
            &p,
        );
        let k = m.jac.iter().position(|e| (e.0, e.1) == (0, 0)).unwrap();
        assert!(
            (jac[k] - 0.7 * slope).abs() <= 1e-12 * slope.abs().max(1e-300),
            "w = {w}: {} vs {}",
            jac[k],
            0.7 * slope
        );
    }
    let nan = m.eval(&m.output_ids, 0.0, &[f64::NAN, 0.0], &[1.0], &p);
    assert!(nan[0].is_nan(), "NaN stays NaN");
}

#[test]
fn jacobian_against_central_differences_inside_segments() {
    let m = model(SPEC);
    let p = [1.3];
    let jac_ids: Vec<_> = m.jac.iter().map(|e| e.2).collect();
    let ib_ids: Vec<_> = m.input_jac.iter().map(|e| e.2).collect();
    for (w, z, th) in [(50.0, 0.2, 0.3), (300.0, 0.7, 0.9), (600.0, 0.4, 0.5)] {
        let x = [w, z];
        let u = [th];
        let jac = m.eval(&jac_ids, 0.0, &x, &u, &p);
        for (k, &(i, j, _)) in m.jac.iter().enumerate() {
            let h = 1e-6 * x[j].abs().max(1.0);
            let (mut a, mut b) = (x, x);
            a[j] += h;
            b[j] -= h;
            let fa = m.eval(&m.rhs, 0.0, &a, &u, &p)[i];
            let fb = m.eval(&m.rhs, 0.0, &b, &u, &p)[i];
            let fd = (fa - fb) / (2.0 * h);
            assert!(
                (jac[k] - fd).abs() <= 1e-6 * fd.abs().max(1.0),
                "({i},{j}) at {x:?}: {} vs {fd}",
                jac[k]
            );
        }
        let ib = m.eval(&ib_ids, 0.0, &x, &u, &p);
        for (k, &(i, j, _)) in m.input_jac.iter().enumerate() {
            let h = 1e-6;
            let fa = m.eval(&m.rhs, 0.0, &x, &[u[j] + h], &p)[i];
            let fb = m.eval(&m.rhs, 0.0, &x, &[u[j] - h], &p)[i];
            let fd = (fa - fb) / (2.0 * h);
            assert!((ib[k] - fd).abs() <= 1e-6 * fd.abs().max(1.0));
        }
    }
}

#[test]
fn the_pattern_is_honest() {
    let m = model(SPEC);
    let pat: Vec<(usize, usize)> = m.jac.iter().map(|e| (e.0, e.1)).collect();
    // der w depends on w only through the table; der z on z only.
    assert_eq!(pat, vec![(0, 0), (1, 1)]);
    let ipat: Vec<(usize, usize)> = m.input_jac.iter().map(|e| (e.0, e.1)).collect();
    assert_eq!(ipat, vec![(0, 0), (1, 0)]);
}

#[test]
fn every_target_emits_static_arrays_and_a_search() {
    let m = model(SPEC);
    let rust = emit::standalone_in(Lang::Rust, &m, &EmitOptions::default());
    assert!(rust.contains("static TABLE_TORQUE_X"), "{rust}");
    assert!(rust.contains("partition_point"));
    assert!(rust.contains("symdyn_table_slope"));
    assert!(!rust.contains("Vec"), "no allocation");
    let c = emit::standalone_in(Lang::C, &m, &EmitOptions::default());
    assert!(
        c.contains("static const double engine_table_torque_x[]"),
        "{c}"
    );
    assert!(c.contains("engine_table_segment"));
    let f32 = EmitOptions {
        float: emit::Float::F32,
        ..EmitOptions::default()
    };
    let c32 = emit::standalone_in(Lang::C, &m, &f32);
    assert!(c32.contains("static const float engine_table_torque_x[]"));
    let r32 = emit::standalone_in(Lang::Rust, &m, &f32);
    assert!(r32.contains("static TABLE_TORQUE_X: [f32; 5usize]") || r32.contains("[f32; 5]"));
}

#[test]
fn a_constant_argument_folds() {
    let m = model(
        "table g { x = [0.0, 2.0]; y = [1.0, 5.0]; }
         model k { state q = 0.0; der q = g(0.5) * q; }",
    );
    let rust = emit::standalone_in(Lang::Rust, &m, &EmitOptions::default());
    assert!(
        !rust.contains("symdyn_table(&"),
        "g(0.5) = 2 is folded:\n{rust}"
    );
    let dx = m.eval(&m.rhs, 0.0, &[3.0], &[], &[]);
    assert_eq!(dx[0], 6.0);
}

#[test]
fn bad_tables_are_located_errors() {
    let model_using =
        |table: &str| format!("{table}\nmodel k {{ state q = 0.0; der q = g(q); }}\n");
    let d = errors(&model_using(
        "table g {\n    x = [0.0, 2.0, 1.0];\n    y = [1.0, 2.0, 3.0];\n}",
    ));
    assert_eq!(at(&d, "must increase strictly: 1 follows 2"), (2, 20));
    let d = errors(&model_using(
        "table g {\n    x = [0.0, 0.0];\n    y = [1.0, 2.0];\n}",
    ));
    assert_eq!(at(&d, "must increase strictly"), (2, 15));
    let d = errors(&model_using(
        "table g {\n    x = [0.0, 1.0];\n    y = [1.0, 2.0, 3.0];\n}",
    ));
    assert_eq!(at(&d, "has 2 breakpoints but 3 values"), (3, 9));
    let d = errors(&model_using("table g {\n    x = [];\n    y = [];\n}"));
    assert_eq!(at(&d, "table `g` is empty"), (2, 9));
    let d = errors(&model_using("table g {\n    x = [0.0, 1.0];\n}"));
    assert_eq!(at(&d, "has no `y = [..];`"), (1, 7));
    let d = errors(&model_using(
        "table g {\n    x = [0.0, t];\n    y = [1.0, 2.0];\n}",
    ));
    assert!(d.render().contains("inline.model:2:15"), "{}", d.render());
    let d = errors(&model_using(
        "table g {\n    x = [0.0, 1.0 / 0.0];\n    y = [1.0, 2.0];\n}",
    ));
    assert_eq!(at(&d, "must be finite"), (2, 15));
    let d = errors(&model_using("table g {\n    z = [0.0];\n    y = [1.0];\n}"));
    assert_eq!(at(&d, "has the axes `x` and `y`"), (2, 5));
    // Arity and units at the call.
    let d = errors(
        "table g { x = [0.0, 1.0] [m]; y = [1.0, 2.0]; }\nmodel k {\n    state q = 0.0 [s];\n    der q = g(q, q);\n}\n",
    );
    assert_eq!(at(&d, "takes 1 argument"), (4, 13));
    let d = errors(
        "table g { x = [0.0, 1.0] [m]; y = [1.0, 2.0] [1]; }\nmodel k {\n    state q = 0.0 [s];\n    der q = g(q) * 1.0 [1/s];\n}\n",
    );
    assert_eq!(at(&d, "is indexed by"), (4, 15));
}

#[test]
fn an_unused_bad_table_is_still_reported() {
    let d = errors(
        "table g { x = [1.0, 0.0]; y = [1.0, 2.0]; }\nmodel k { state q = 0.0; der q = -q; }\n",
    );
    assert!(d.render().contains("must increase strictly"));
}
