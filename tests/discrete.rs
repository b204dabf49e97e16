//! The discrete-time map of every vehicle variant (and the ride and handling models): its
//! sensitivities A_d = ∂Φ/∂x and B_d = ∂Φ/∂u, propagated from the generated Jacobians,
//! against central finite differences of the step map itself.

use symdyn::runtime::discrete::{Discrete, DiscreteMethod, InputModel};
use symdyn::runtime::generated_model;

/// `|a − b| ≤ 1e-6 · max(|a|, |b|)` plus what a difference quotient cannot resolve:
/// the rounding of the map, `10 ε |Φ_i| / δ_j`.
fn assert_close<const R: usize, const C: usize>(
    what: &str,
    an: &[[f64; C]; R],
    fd: &[[f64; C]; R],
    noise: impl Fn(usize, usize) -> f64,
) -> f64 {
    // The largest |a − b| / tolerance.
    let mut worst = 0.0f64;
    for i in 0..R {
        for j in 0..C {
            let scale = an[i][j].abs().max(fd[i][j].abs());
            let err = (an[i][j] - fd[i][j]).abs();
            let tol = 1e-6 * scale + noise(i, j);
            worst = worst.max(err / tol);
            assert!(
                err <= tol,
                "{what}[{i}][{j}]: sensitivity {} vs finite difference {}",
                an[i][j],
                fd[i][j]
            );
        }
    }
    worst
}

/// The derivative of `g` at 0 by central differences at `δ` and `δ/2`, extrapolated
/// (Richardson): error O(δ⁴), so `δ` can be large enough that rounding stays small.
fn derivative<const N: usize>(mut g: impl FnMut(f64) -> [f64; N], d: f64) -> [f64; N] {
    let (p1, m1, p2, m2) = (g(d), g(-d), g(d / 2.0), g(-d / 2.0));
    let mut out = [0.0; N];
    for i in 0..N {
        let d1 = (p1[i] - m1[i]) / (2.0 * d);
        let d2 = (p2[i] - m2[i]) / d;
        out[i] = (4.0 * d2 - d1) / 3.0;
    }
    out
}

/// A_d, B_d of every discrete method at `(x, u)` against differences of the step map,
/// with steps `1e-3 · max(|v|, 1e-2)` per coordinate.
fn check_map<Mo: InputModel<N, M> + Copy, const N: usize, const M: usize>(
    name: &str,
    model: Mo,
    x: [f64; N],
    u: [f64; M],
    h: f64,
) {
    for method in [
        DiscreteMethod::Euler,
        DiscreteMethod::Rk4,
        DiscreteMethod::BackwardEuler { newton_iters: 6 },
    ] {
        let d = Discrete::new(model, method, h).unwrap();
        let (mut x1, mut ad, mut bd) = ([0.0; N], [[0.0; N]; N], [[0.0; M]; N]);
        d.step_with_sensitivities(0.0, &x, &u, &mut x1, &mut ad, &mut bd)
            .unwrap();
        let mut plain = [0.0; N];
        d.step(0.0, &x, &u, &mut plain).unwrap();
        assert_eq!(
            plain, x1,
            "{name} {method:?}: step and step_with_sensitivities agree"
        );
        let step = |v: f64| 1e-3 * v.abs().max(1e-2);
        let (mut fdx, mut fdu) = ([[0.0; N]; N], [[0.0; M]; N]);
        for j in 0..N {
            let col = derivative(
                |e| {
                    let mut a = x;
                    a[j] += e;
                    let mut out = [0.0; N];
                    d.step(0.0, &a, &u, &mut out).unwrap();
                    out
                },
                step(x[j]),
            );
            for i in 0..N {
                fdx[i][j] = col[i];
            }
        }
        for j in 0..M {
            let col = derivative(
                |e| {
                    let mut a = u;
                    a[j] += e;
                    let mut out = [0.0; N];
                    d.step(0.0, &x, &a, &mut out).unwrap();
                    out
                },
                step(u[j]),
            );
            for i in 0..N {
                fdu[i][j] = col[i];
            }
        }
        let eps = f64::EPSILON;
        let ex = assert_close(&format!("{name} {method:?} A_d"), &ad, &fdx, |i, j| {
            10.0 * eps * x1[i].abs().max(1.0) / step(x[j])
        });
        let eu = assert_close(&format!("{name} {method:?} B_d"), &bd, &fdu, |i, j| {
            10.0 * eps * x1[i].abs().max(1.0) / step(u[j])
        });
        eprintln!(
            "{name} {method:?}: largest share of the tolerance used: A_d {ex:.2}, B_d {eu:.2}"
        );
    }
}

macro_rules! vehicle {
    ($test:ident, $m:ident) => {
        #[test]
        fn $test() {
            use symdyn::models::$m as m;
            // Cornering at 80 km/h with some slip on every wheel, the body rolled and
            // pitched, drive and brake torques: every tyre away from its kinks.
            let mut x = m::X0;
            let v = 22.2;
            x[m::state::v_x] = v;
            x[m::state::v_y] = 0.4;
            x[m::state::r] = 0.15;
            x[m::state::phi] = 0.02;
            x[m::state::dphi] = 0.01;
            x[m::state::theta] = -0.005;
            let re = m::Params::default().R_e;
            for (k, w) in [
                m::state::omega_fl,
                m::state::omega_fr,
                m::state::omega_rl,
                m::state::omega_rr,
            ]
            .into_iter()
            .enumerate()
            {
                x[w] = v / re * (1.0 + 0.01 * (k as f64 + 1.0));
            }
            let mut u = [0.0; m::N_INPUTS];
            u[m::input::delta_sw] = 0.6;
            u[m::input::T_d_rl] = 150.0;
            u[m::input::T_d_rr] = 140.0;
            u[m::input::T_b_fl] = 30.0;
            u[m::input::z_r_fl] = 0.004;
            u[m::input::F_a_fr] = 200.0;
            let model = generated_model!(m, m::Params::default());
            check_map(stringify!($m), model, x, u, 1e-3);
        }
    };
}

vehicle!(vehicle14_linear_map, vehicle14_linear);
vehicle!(vehicle14_dugoff_map, vehicle14_dugoff);
vehicle!(vehicle14_magic_formula_map, vehicle14_magic_formula);
vehicle!(vehicle14_calspan_map, vehicle14_calspan);

#[test]
fn quarter_car_map() {
    use symdyn::models::quarter_car as m;
    let x = [0.01, -0.05, 0.002, 0.1];
    check_map(
        "quarter_car",
        generated_model!(m, m::Params::default()),
        x,
        [0.01],
        1e-3,
    );
}
