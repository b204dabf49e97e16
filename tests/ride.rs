//! Ride modes from the generated Jacobians' eigenvalues against the closed forms of
//! shared/reference/vehicle14.md: the quarter car's body-bounce and wheel-hop frequencies
//! and damping ratio; ride7's coupled modes.

use nalgebra::DMatrix;
use symdyn::models::{quarter_car as qc, ride7};

/// Natural frequency |λ|/2π [Hz], damping ratio and damped frequency Im λ/2π [Hz] of the
/// oscillatory modes of `jac`, sorted.
fn modes<const N: usize>(jac: &[[f64; N]; N]) -> Vec<(f64, f64, f64)> {
    let m = DMatrix::<f64>::from_fn(N, N, |i, j| jac[i][j]);
    let mut v: Vec<(f64, f64, f64)> = m
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.im > 1e-6)
        .map(|l| {
            let wn = l.norm();
            let tau = 2.0 * std::f64::consts::PI;
            (wn / tau, -l.re / wn, l.im / tau)
        })
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

#[test]
fn quarter_car_body_and_wheel_hop_frequencies() {
    let p = qc::Params::default();
    // The quarter-car formulas are undamped: compare with the undamped model (c_s = 0).
    let p0 = qc::Params { c_s: 0.0, ..p };
    let mut jac = [[0.0; 4]; 4];
    qc::jacobian(0.0, &qc::X0, &[0.0], &p0, &mut jac);
    let m = modes(&jac);
    assert_eq!(m.len(), 2, "{m:?}");
    let tau = 2.0 * std::f64::consts::PI;
    let k_r = p.k_s * p.k_t / (p.k_s + p.k_t);
    let body = (k_r / p.m_s).sqrt() / tau;
    let hop = ((p.k_s + p.k_t) / p.m_u).sqrt() / tau;
    let zeta = p.c_s / (2.0 * (p.k_s * p.m_s).sqrt());
    println!(
        "quarter car undamped {m:?}; formulas body {body:.3} Hz, hop {hop:.3} Hz, zeta {zeta:.3}"
    );
    // The reference's numbers for the front corner.
    assert!(
        (body - 1.398).abs() < 2e-3 && (hop - 8.63).abs() < 5e-3 && (zeta - 0.340).abs() < 1e-3
    );
    assert!(
        (m[0].0 - body).abs() / body < 0.02,
        "body {} Hz vs {body}",
        m[0].0
    );
    assert!(
        (m[1].0 - hop).abs() / hop < 0.02,
        "hop {} Hz vs {hop}",
        m[1].0
    );
    // With the damper, the body mode stays within 2% of the formula in damped frequency.
    qc::jacobian(0.0, &qc::X0, &[0.0], &p, &mut jac);
    let d = modes(&jac);
    println!("quarter car damped {d:?}");
    assert!(
        (d[0].2 - body).abs() / body < 0.02,
        "damped body {} Hz",
        d[0].2
    );
}

#[test]
fn ride7_coupled_modes() {
    let p = ride7::Params::default();
    let mut jac = [[0.0; ride7::N_STATES]; ride7::N_STATES];
    ride7::jacobian(0.0, &ride7::X0, &[0.0; ride7::N_INPUTS], &p, &mut jac);
    let damped = modes(&jac);
    // Undamped: zero the damper columns (c_s = 0).
    let p0 = ride7::Params {
        c_s_f: 0.0,
        c_s_r: 0.0,
        ..p
    };
    ride7::jacobian(0.0, &ride7::X0, &[0.0; ride7::N_INPUTS], &p0, &mut jac);
    let undamped = modes(&jac);
    println!("ride7 undamped {undamped:?}\nride7 damped {damped:?}");
    // Reference: undamped 1.233 (roll), 1.411, 1.512 (bounce/pitch), 8.54, 8.55, 8.64, 8.65 Hz;
    // damped 1.215, 1.398, 1.492, 7.97–8.24 Hz.
    let want_u = [1.233, 1.411, 1.512, 8.54, 8.55, 8.64, 8.65];
    let want_d = [1.215, 1.398, 1.492];
    assert_eq!(undamped.len(), 7);
    for (got, want) in undamped.iter().zip(want_u) {
        assert!(
            (got.0 - want).abs() / want < 0.02,
            "undamped {} vs {want}",
            got.0
        );
    }
    for (got, want) in damped.iter().zip(want_d) {
        assert!(
            (got.2 - want).abs() / want < 0.02,
            "damped {} vs {want}",
            got.2
        );
    }
    for got in &damped[3..] {
        assert!(
            got.2 > 7.97 * 0.98 && got.2 < 8.24 * 1.02,
            "wheel hop {}",
            got.2
        );
    }
}
