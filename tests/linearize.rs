//! `symdyn linearize`: the modes of the linearised quarter car and ride model against
//! their closed forms (../shared/reference/vehicle14.md), the discrete A_d against its
//! Taylor polynomial, the JSON keys, and located errors.

use std::process::Command;

use symdyn::linearize::{linearize, LinearizeArgs, Mode};
use symdyn::runtime::Method;

fn args(model: &str, set: &[(&str, f64)]) -> LinearizeArgs {
    LinearizeArgs {
        model: model.into(),
        x0: Vec::new(),
        input: Vec::new(),
        set: set.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        dt: None,
        method: Method::Rk4,
    }
}

fn oscillatory(modes: &[Mode]) -> Vec<&Mode> {
    modes.iter().filter(|m| m.im > 0.0).collect()
}

/// Quarter car without damper: ω² are the roots of
/// m_s m_u ω⁴ − (k_s m_u + (k_s + k_t) m_s) ω² + k_s k_t = 0.
#[test]
fn quarter_car_undamped_frequencies_are_the_two_mass_closed_form() {
    let l = linearize(&args("quarter_car", &[("c_s", 0.0)])).unwrap();
    let (ms, mu, ks, kt): (f64, f64, f64, f64) = (385.8, 80.0, 35000.0, 200000.0);
    let (a, b, c) = (ms * mu, ks * mu + (ks + kt) * ms, ks * kt);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let hz = |w2: f64| w2.sqrt() / std::f64::consts::TAU;
    let expect = [hz((b - disc) / (2.0 * a)), hz((b + disc) / (2.0 * a))];
    let modes = oscillatory(&l.modes);
    assert_eq!(modes.len(), 2);
    for (m, e) in modes.iter().zip(expect) {
        assert!((m.freq_hz - e).abs() < 1e-9 * e, "{} vs {e}", m.freq_hz);
        assert!(m.zeta.unwrap().abs() < 1e-9);
    }
    // The reference's decoupled estimates (body on k_s k_t/(k_s + k_t): 1.398 Hz; wheel hop
    // on k_s + k_t: 8.63 Hz) are within 0.3% of the coupled modes.
    assert!((modes[0].freq_hz / 1.398 - 1.0).abs() < 3e-3);
    assert!((modes[1].freq_hz / 8.63 - 1.0).abs() < 3e-3);
    // The body mode lives in the body states, the wheel hop in the wheel's.
    assert!(modes[0].states[0].0.ends_with("_s"));
    assert!(modes[1].states[0].0.ends_with("_u"));
}

/// With the damper every eigenvalue is a root of det(λ²M + λC + K).
#[test]
fn quarter_car_damped_modes_are_roots_of_the_characteristic_polynomial() {
    let l = linearize(&args("quarter_car", &[])).unwrap();
    let (ms, mu, ks, kt, cs) = (385.8, 80.0, 35000.0, 200000.0, 2500.0);
    for m in oscillatory(&l.modes) {
        let z = nalgebra::Complex::new(m.re, m.im);
        let p1 = z * z * ms + z * cs + ks;
        let p2 = z * z * mu + z * cs + ks + kt;
        let q = z * cs + ks;
        let det = p1 * p2 - q * q;
        let size = p1.norm() * p2.norm() + q.norm_sqr();
        assert!(
            det.norm() < 1e-10 * size,
            "{m:?}: residual {}",
            det.norm() / size
        );
        let mag = (m.re * m.re + m.im * m.im).sqrt();
        assert!((m.zeta.unwrap() - (-m.re / mag)).abs() < 1e-15);
    }
    // The front damping ratio of the reference, c_s / (2 √(k_s m_s)) = 0.340, is the
    // uncoupled estimate; the coupled body mode is less damped but of that order.
    let body = oscillatory(&l.modes)[0];
    assert!(body.zeta.unwrap() > 0.2 && body.zeta.unwrap() < 0.34);
}

/// ride7 against the reference's linearisation (vehicle14.md, from M and K of its
/// equations, not from this code): undamped 1.233 (roll), 1.411, 1.512 (bounce/pitch),
/// 8.54, 8.55, 8.64, 8.65 Hz; damped (imaginary part / 2π) 1.215, 1.398, 1.492 Hz and
/// wheel hop within 7.97–8.24 Hz.
#[test]
fn ride7_modes_are_the_reference_ones() {
    let undamped = linearize(&args("ride7", &[("c_s_f", 0.0), ("c_s_r", 0.0)])).unwrap();
    let f: Vec<f64> = oscillatory(&undamped.modes)
        .iter()
        .map(|m| m.freq_hz)
        .collect();
    let expect = [
        (1.233, 5e-4),
        (1.411, 5e-4),
        (1.512, 5e-4),
        (8.54, 5e-3),
        (8.55, 5e-3),
        (8.64, 5e-3),
        (8.65, 5e-3),
    ];
    assert_eq!(f.len(), expect.len(), "{f:?}");
    for (v, (e, tol)) in f.iter().zip(expect) {
        assert!((v - e).abs() <= tol, "{v} Hz vs {e} Hz");
    }
    assert!(oscillatory(&undamped.modes)[0]
        .states
        .iter()
        .any(|(n, _)| n == "dphi" || n == "phi"));
    let damped = linearize(&args("ride7", &[])).unwrap();
    let fd: Vec<f64> = oscillatory(&damped.modes)
        .iter()
        .map(|m| m.im / std::f64::consts::TAU)
        .collect();
    for (v, e) in fd.iter().zip([1.215, 1.398, 1.492]) {
        assert!((v - e).abs() <= 5e-4, "damped {v} Hz vs {e} Hz");
    }
    for v in &fd[3..] {
        assert!((7.97 - 5e-3..=8.24 + 5e-3).contains(v), "wheel hop {v} Hz");
    }
}

/// The CLI's JSON: the documented keys, row-major matrices, and an RK4 A_d that equals
/// I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24 (the quarter car is linear near rest).
#[test]
fn json_has_the_documented_keys_and_the_rk4_map() {
    let out = Command::new(env!("CARGO_BIN_EXE_symdyn"))
        .args([
            "linearize",
            "quarter_car",
            "--dt",
            "0.002",
            "--method",
            "rk4",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "states", "inputs", "outputs", "A", "B", "C", "D", "Ad", "Bd", "modes",
    ] {
        assert!(v.get(key).is_some(), "no `{key}`");
    }
    for key in ["re", "im", "freq_hz", "zeta"] {
        assert!(v["modes"][0].get(key).is_some(), "no modes[0].{key}");
    }
    let mat = |k: &str| -> Vec<Vec<f64>> { serde_json::from_value(v[k].clone()).unwrap() };
    let (a, ad) = (mat("A"), mat("Ad"));
    let n = a.len();
    assert_eq!(v["states"].as_array().unwrap().len(), n);
    let h = 0.002;
    let mul = |x: &Vec<Vec<f64>>, y: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| (0..n).map(|k| x[i][k] * y[k][j]).sum())
                    .collect()
            })
            .collect()
    };
    let ha: Vec<Vec<f64>> = a
        .iter()
        .map(|r| r.iter().map(|v| v * h).collect())
        .collect();
    let mut term: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    let mut sum = term.clone();
    for k in 1..=4 {
        term = mul(&term, &ha);
        for i in 0..n {
            for j in 0..n {
                term[i][j] /= f64::from(k);
                sum[i][j] += term[i][j];
            }
        }
    }
    for i in 0..n {
        for j in 0..n {
            assert!((ad[i][j] - sum[i][j]).abs() < 1e-13, "Ad[{i}][{j}]");
        }
    }
}

#[test]
fn bad_input_names_the_place() {
    let mut a = args("quarter_car", &[]);
    a.x0 = vec![("z_ss".into(), 0.0)];
    let e = linearize(&a).unwrap_err().to_string();
    assert!(
        e.contains("unknown state `z_ss`") && e.contains("z_s"),
        "{e}"
    );
    let e = linearize(&args("quarter_car", &[("m_s", 0.0)]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("m_s"), "{e}");
    let mut a = args("quarter_car", &[]);
    a.dt = Some(0.01);
    a.method = Method::Dopri5;
    let e = linearize(&a).unwrap_err().to_string();
    assert!(e.contains("dopri5") && e.contains("rk4"), "{e}");
    let e = linearize(&args("quarter_cat", &[]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown model `quarter_cat`"), "{e}");
}

/// Standstill: the .tir cars linearise at v_x = 0 as the other vehicle14 variants do (the
/// review found "∂f/∂x is not finite" on vehicle14_tir), and an implicit map is formed.
#[test]
fn every_vehicle14_variant_linearises_at_standstill() {
    for model in [
        "vehicle14_tir",
        "vehicle14_tir52",
        "vehicle14_magic_formula",
        "vehicle14_dugoff",
        "vehicle14_calspan",
    ] {
        let mut a = args(model, &[]);
        a.x0 = vec![("v_x".into(), 0.0)];
        a.dt = Some(0.01);
        a.method = Method::BackwardEuler;
        let l = linearize(&a).unwrap_or_else(|e| panic!("{model}: {e}"));
        assert!(!l.modes.is_empty(), "{model}");
    }
}
