//! The discrete-time map of every vehicle variant (and the ride and handling models): its
//! sensitivities A_d = ∂Φ/∂x and B_d = ∂Φ/∂u, propagated from the generated Jacobians,
//! against central finite differences of the step map itself.

use symdyn::runtime::discrete::{Discrete, DiscreteMethod, InputModel, ParamModel};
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

/// A generated model whose parameters are an array, so the runtime can differentiate by
/// them: the runtime's [`ParamModel`] with every parameter.
#[derive(Clone, Copy)]
struct ByParams<const N: usize, const M: usize, const P: usize> {
    info: &'static symdyn::models::ModelInfo,
    p: [f64; P],
}

impl<const N: usize, const M: usize, const P: usize> InputModel<N, M> for ByParams<N, M, P> {
    fn rhs(&self, t: f64, x: &[f64; N], u: &[f64; M], dx: &mut [f64; N]) {
        (self.info.rhs)(t, x, u, &self.p, dx).unwrap();
    }
    fn jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], jac: &mut [[f64; N]; N]) {
        (self.info.jacobian)(t, x, u, &self.p, jac.as_flattened_mut()).unwrap();
    }
    fn input_jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], b: &mut [[f64; M]; N]) {
        (self.info.input_jacobian)(t, x, u, &self.p, b.as_flattened_mut()).unwrap();
    }
}

impl<const N: usize, const M: usize, const P: usize> ParamModel<N, M, P> for ByParams<N, M, P> {
    fn param_jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], s: &mut [[f64; P]; N]) {
        let pj = self.info.param_jacobians.as_ref().unwrap();
        (pj.param_jacobian)(t, x, u, &self.p, s.as_flattened_mut()).unwrap();
    }
}

/// P_d = ∂Φ/∂p of every discrete method against Richardson-extrapolated differences of
/// the step map in each parameter (steps 1e-3 of its value), and A_d unchanged.
fn check_param_map<const N: usize, const M: usize, const P: usize>(
    model: ByParams<N, M, P>,
    x: [f64; N],
    u: [f64; M],
    h: f64,
) {
    let name = model.info.name;
    for method in [
        DiscreteMethod::Euler,
        DiscreteMethod::Rk4,
        DiscreteMethod::BackwardEuler { newton_iters: 6 },
    ] {
        let d = Discrete::new(model, method, h).unwrap();
        let (mut x1, mut ad, mut pd) = ([0.0; N], [[0.0; N]; N], [[0.0; P]; N]);
        d.step_with_param_sensitivities(0.0, &x, &u, &mut x1, &mut ad, &mut pd)
            .unwrap();
        let (mut x2, mut ad2, mut bd2) = ([0.0; N], [[0.0; N]; N], [[0.0; M]; N]);
        d.step_with_sensitivities(0.0, &x, &u, &mut x2, &mut ad2, &mut bd2)
            .unwrap();
        assert_eq!(x1, x2, "{name} {method:?}: the same step");
        assert_eq!(ad, ad2, "{name} {method:?}: the same A_d");
        let step = |v: f64| 1e-3 * v.abs().max(1e-2);
        let mut fdp = [[0.0; P]; N];
        for j in 0..P {
            let col = derivative(
                |e| {
                    let mut m2 = model;
                    m2.p[j] += e;
                    let d2 = Discrete::new(m2, method, h).unwrap();
                    let mut out = [0.0; N];
                    d2.step(0.0, &x, &u, &mut out).unwrap();
                    out
                },
                step(model.p[j]),
            );
            for (row, v) in fdp.iter_mut().zip(col) {
                row[j] = v;
            }
        }
        let eps = f64::EPSILON;
        let e = assert_close(&format!("{name} {method:?} P_d"), &pd, &fdp, |i, j| {
            10.0 * eps * x1[i].abs().max(1.0) / step(model.p[j])
        });
        eprintln!("{name} {method:?}: largest share of the tolerance used: P_d {e:.2}");
        // Some parameter moves the step.
        assert!(
            pd.iter().flatten().any(|v| *v != 0.0),
            "{name}: P_d is zero"
        );
    }
}

#[test]
fn quarter_car_param_map() {
    use symdyn::models::quarter_car as m;
    let model = ByParams::<{ m::N_STATES }, { m::N_INPUTS }, { m::N_PARAMS }> {
        info: symdyn::models::find("quarter_car").unwrap(),
        p: m::PARAM_DEFAULTS,
    };
    check_param_map(model, [0.01, -0.05, 0.002, 0.1], [0.01], 1e-3);
}

#[test]
fn vehicle14_magic_formula_param_map() {
    use symdyn::models::vehicle14_magic_formula as m;
    let mut x = m::X0;
    let v = 22.2;
    x[m::state::v_x] = v;
    x[m::state::v_y] = 0.4;
    x[m::state::r] = 0.15;
    x[m::state::phi] = 0.02;
    x[m::state::dphi] = 0.01;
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
    u[m::input::T_b_fl] = 30.0;
    let model = ByParams::<{ m::N_STATES }, { m::N_INPUTS }, { m::N_PARAMS }> {
        info: symdyn::models::find("vehicle14_magic_formula").unwrap(),
        p: m::PARAM_DEFAULTS,
    };
    check_param_map(model, x, u, 1e-3);
}
