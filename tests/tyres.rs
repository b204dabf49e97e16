//! Tyre models (`model-spec/tyres/`): free rolling, small-slip stiffnesses, friction
//! limits and peaks against the published formulas, and no NaN or infinity anywhere in
//! value or derivative over the whole slip and load range.

use symdyn::models::{
    tyre_calspan as cal, tyre_dugoff as dug, tyre_linear as lin, tyre_magic_formula as mf,
};

/// Static load of a front tyre of the default sedan [N] (vehicle14.md).
const FZ0: f64 = 4569.8;

macro_rules! eval {
    ($m:ident, $p:expr, $alpha:expr, $kappa:expr, $fz:expr) => {{
        let u = [$alpha, $kappa, $fz];
        let mut y = [0.0; 3];
        $m::outputs(0.0, &[0.0; 3], &u, &$p, &mut y);
        let mut b = [[0.0; 3]; 3];
        $m::input_jacobian(0.0, &[0.0; 3], &u, &$p, &mut b);
        (y, b)
    }};
}

#[test]
fn free_rolling_gives_no_longitudinal_force() {
    for alpha in [-0.2, -0.01, 0.0, 0.03, 0.3] {
        for fz in [0.0, 1000.0, FZ0, 9000.0] {
            assert_eq!(eval!(lin, lin::Params::default(), alpha, 0.0, fz).0[0], 0.0);
            assert_eq!(eval!(dug, dug::Params::default(), alpha, 0.0, fz).0[0], 0.0);
            assert_eq!(eval!(mf, mf::Params::default(), alpha, 0.0, fz).0[0], 0.0);
            assert_eq!(eval!(cal, cal::Params::default(), alpha, 0.0, fz).0[0], 0.0);
        }
    }
}

#[test]
fn small_slip_slopes_are_the_stiffnesses() {
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    // Linear and Dugoff: C_alpha and C_kappa of the parameters.
    let (_, b) = eval!(lin, lin::Params::default(), 0.0, 0.0, FZ0);
    assert!(rel(b[1][0], 44000.0) < 1e-3 && rel(b[0][1], 80000.0) < 1e-3);
    let (_, b) = eval!(dug, dug::Params::default(), 0.0, 0.0, FZ0);
    assert!(rel(b[1][0], 44000.0) < 1e-3, "dugoff C_alpha {}", b[1][0]);
    assert!(rel(b[0][1], 80000.0) < 1e-3, "dugoff C_kappa {}", b[0][1]);
    // Magic Formula: BCD of the Bakker 1987 set, per degree and per percent.
    let z = FZ0 / 1000.0;
    let c_alpha = 1078.0 * (1.82 * (0.208 * z).atan()).sin() * 180.0 / std::f64::consts::PI;
    let c_kappa = (49.6 * z * z + 226.0 * z) * (-0.069 * z).exp() * 100.0;
    let (_, b) = eval!(mf, mf::Params::default(), 0.0, 0.0, FZ0);
    assert!(
        rel(b[1][0], c_alpha) < 1e-3,
        "MF C_alpha {} vs {c_alpha}",
        b[1][0]
    );
    assert!(
        rel(b[0][1], c_kappa) < 1e-3,
        "MF C_kappa {} vs {c_kappa}",
        b[0][1]
    );
    // Calspan: C_alpha = A0 + A1 F_z - (A1/A2) F_z^2 (F_z in lb, lb/rad), C_kappa = 17.91 F_z.
    let n_per_lb = 4.448_221_615_260_5;
    let z = FZ0 / n_per_lb;
    let c_alpha = (1068.0 + 11.3 * z - 11.3 / 2442.73 * z * z) * n_per_lb;
    let (_, b) = eval!(cal, cal::Params::default(), 0.0, 0.0, FZ0);
    assert!(
        rel(b[1][0], c_alpha) < 1e-3,
        "Calspan C_alpha {} vs {c_alpha}",
        b[1][0]
    );
    assert!(
        rel(b[0][1], 17.91 * FZ0) < 1e-3,
        "Calspan C_kappa {}",
        b[0][1]
    );
}

#[test]
fn forces_respect_friction_and_the_magic_formula_peaks_at_d() {
    let p = dug::Params::default();
    for i in 0..=60 {
        let alpha = -0.6 + 0.02 * f64::from(i);
        for kappa in [-0.9, -0.2, 0.0, 0.1, 1.0] {
            let (y, _) = eval!(dug, p, alpha, kappa, FZ0);
            let f = y[0].hypot(y[1]);
            assert!(
                f <= p.mu * FZ0 * (1.0 + 1e-12),
                "dugoff |F| = {f} at {alpha}, {kappa}"
            );
            let pc = cal::Params::default();
            let (y, _) = eval!(cal, pc, alpha, kappa, FZ0);
            let f = y[0].hypot(y[1]);
            assert!(
                f <= pc.mu * FZ0 * (1.0 + 1e-12),
                "calspan |F| = {f} at {alpha}, {kappa}"
            );
        }
    }
    // Peak lateral force of the Magic Formula at 4 kN: D = a1 Fz^2 + a2 Fz (kN).
    let d = -22.1 * 16.0 + 1011.0 * 4.0;
    let peak = (0..=400)
        .map(|i| eval!(mf, mf::Params::default(), 0.001 * f64::from(i), 0.0, 4000.0).0[1])
        .fold(0.0, f64::max);
    assert!((peak - d).abs() / d < 1e-3, "MF peak {peak} vs D {d}");
    assert!((d / 4000.0 - 0.92).abs() < 0.01);
}

#[test]
fn lift_off_gives_no_force() {
    for alpha in [-0.3, 0.0, 0.2] {
        for kappa in [-1.0, 0.0, 0.5] {
            for y in [
                eval!(lin, lin::Params::default(), alpha, kappa, 0.0).0,
                eval!(dug, dug::Params::default(), alpha, kappa, 0.0).0,
                eval!(mf, mf::Params::default(), alpha, kappa, 0.0).0,
                eval!(cal, cal::Params::default(), alpha, kappa, 0.0).0,
            ] {
                assert!(y.iter().all(|v| *v == 0.0), "{y:?} at {alpha}, {kappa}");
            }
        }
    }
}

#[test]
fn no_nan_or_infinity_over_the_slip_and_load_range() {
    let half_pi = std::f64::consts::FRAC_PI_2;
    for i in 0..=40 {
        let alpha = -half_pi + half_pi * f64::from(i) / 20.0;
        for j in 0..=40 {
            let kappa = -1.0 + 4.0 * f64::from(j) / 40.0;
            for k in 0..=6 {
                let fz = 3.0 * FZ0 * f64::from(k) / 6.0;
                for (name, (y, b)) in [
                    (
                        "linear",
                        eval!(lin, lin::Params::default(), alpha, kappa, fz),
                    ),
                    (
                        "dugoff",
                        eval!(dug, dug::Params::default(), alpha, kappa, fz),
                    ),
                    (
                        "magic_formula",
                        eval!(mf, mf::Params::default(), alpha, kappa, fz),
                    ),
                    (
                        "calspan",
                        eval!(cal, cal::Params::default(), alpha, kappa, fz),
                    ),
                ] {
                    assert!(
                        y.iter().chain(b.iter().flatten()).all(|v| v.is_finite()),
                        "{name}: {y:?} {b:?} at alpha {alpha}, kappa {kappa}, F_z {fz}"
                    );
                }
            }
        }
    }
}

#[test]
fn magic_formula_aligning_moment_has_the_published_slope_and_is_odd() {
    // M_z's D and BCD are negative in the Bakker set; the slope at zero slip is BCD_z
    // (N m per degree) and M_z is odd in alpha, as in the published formula.
    let z = FZ0 / 1000.0;
    let bcd_z = (-1.86 * z * z - 2.73 * z) * (-0.110 * z).exp() * 180.0 / std::f64::consts::PI;
    let (_, b) = eval!(mf, mf::Params::default(), 0.0, 0.0, FZ0);
    assert!(
        ((b[2][0] - bcd_z) / bcd_z).abs() < 1e-3,
        "dM_z/dalpha {} vs {bcd_z}",
        b[2][0]
    );
    for alpha in [0.001, 0.02, 0.1, 0.3] {
        let p = eval!(mf, mf::Params::default(), alpha, 0.0, FZ0).0[2];
        let q = eval!(mf, mf::Params::default(), -alpha, 0.0, FZ0).0[2];
        assert_eq!(p, -q, "odd at {alpha}");
        // Restoring in the linear range (MF's M_z reverses at large slip, by design).
        if alpha <= 0.1 {
            assert!(p < 0.0, "restoring at {alpha}: {p}");
        }
        // Published peak magnitude |D_z| is never exceeded.
        let d_z = (2.72 * z * z + 2.28 * z) * 0.9 / 0.9;
        assert!(p.abs() <= d_z + 1e-9, "{p} vs {d_z}");
    }
}
