//! Measured order of accuracy of every method on a smooth problem (the damped
//! oscillator, closed-form solution), within ±0.3 of the nominal order.

use symdyn::models::damped_oscillator as osc;
use symdyn::runtime::{
    generated_system, simulate, BackwardEuler, Dopri5, Euler, Integrator, JacobianSource, Output,
    Radau5, Rk4, Rosenbrock, Sdirk2, Tolerances,
};

fn exact(t: f64) -> [f64; 2] {
    let p = osc::Params::default();
    let (w, z) = (p.omega, p.zeta);
    let wd = w * (1.0 - z * z).sqrt();
    let e = (-z * w * t).exp();
    let (s, c) = (wd * t).sin_cos();
    [e * (c + z * w / wd * s), -e * w * w / wd * s]
}

const T_END: f64 = 5.0;

fn error<I: Integrator<2>>(mut integ: I) -> (f64, u64) {
    let mut sys = generated_system!(osc, osc::Params::default(), |_, _| [0.0]);
    let mut x = osc::X0;
    let st = simulate(
        &mut integ,
        &mut sys,
        0.0,
        &mut x,
        T_END,
        Output::EveryStep,
        &[],
        10_000_000,
        |_, _| {},
    )
    .unwrap();
    let ex = exact(T_END);
    ((x[0] - ex[0]).abs().max((x[1] - ex[1]).abs()), st.steps)
}

/// Order from errors at two step sizes (fixed-step methods).
fn fixed_order(make: impl Fn(f64) -> (f64, u64), h: f64) -> f64 {
    let (e1, _) = make(h);
    let (e2, _) = make(h / 2.0);
    (e1 / e2).log2()
}

/// Order of an adaptive method from errors at two tolerances: error ∝ steps^(-p).
fn adaptive_order(make: impl Fn(f64) -> (f64, u64), tol: f64, ratio: f64) -> f64 {
    let (e1, n1) = make(tol);
    let (e2, n2) = make(tol / ratio);
    (e1 / e2).ln() / (n2 as f64 / n1 as f64).ln()
}

fn check(name: &str, order: f64, nominal: f64) {
    println!("{name}: measured order {order:.3} (nominal {nominal})");
    assert!(
        (order - nominal).abs() <= 0.3,
        "{name}: measured order {order:.3}, nominal {nominal}"
    );
}

#[test]
fn fixed_step_methods() {
    let js = JacobianSource::Analytic;
    check("euler", fixed_order(|h| error(Euler::new(h)), 1e-3), 1.0);
    check("rk4", fixed_order(|h| error(Rk4::with_step(h)), 2e-2), 4.0);
    check(
        "backward-euler",
        fixed_order(|h| error(BackwardEuler::new(h, js)), 1e-3),
        1.0,
    );
    check(
        "sdirk2 (fixed)",
        fixed_order(|h| error(Sdirk2::fixed(h, js)), 1e-2),
        2.0,
    );
    check(
        "rosenbrock (fixed)",
        fixed_order(|h| error(Rosenbrock::fixed(h, js)), 2e-2),
        3.0,
    );
    check(
        "radau5 (fixed)",
        fixed_order(|h| error(Radau5::fixed(h, js)), 0.2),
        5.0,
    );
}

#[test]
fn adaptive_methods() {
    let js = JacobianSource::Analytic;
    let tol = |t: f64| Tolerances::uniform(t, t);
    check(
        "dopri5",
        adaptive_order(|t| error(Dopri5::new(tol(t))), 1e-6, 1e3),
        5.0,
    );
    check(
        "sdirk2",
        adaptive_order(|t| error(Sdirk2::new(tol(t), js)), 1e-5, 1e2),
        2.0,
    );
    check(
        "rosenbrock",
        adaptive_order(|t| error(Rosenbrock::new(tol(t), js)), 1e-5, 1e3),
        3.0,
    );
    // Radau5's controller (tolerance transformation, predictive control) steepens the
    // steps-vs-error slope at loose tolerances (measured 6.0 at 1e-4, 5.6 at 1e-6, 5.2 at
    // 1e-8 → 1e-10): the order is measured where the asymptotic regime is reached.
    check(
        "radau5",
        adaptive_order(|t| error(Radau5::new(tol(t), js)), 1e-8, 1e2),
        5.0,
    );
    let (e, _) = error(Radau5::new(tol(1e-8), js));
    assert!(e < 1e-7, "radau5 at tol 1e-8: error {e:e}");
}
