//! Every integrator on the stiff test problems of the IVP test set, against the
//! published reference solutions: F. Mazzia and C. Magherini, "Test Set for IVP Solvers",
//! release 2.4, University of Bari (reference values by RADAU5 at rtol ~ 1e-18).

// Reference values are quoted digit for digit as the test set publishes them.
#![allow(clippy::excessive_precision)]

use symdyn::models as testset;
use symdyn::runtime::{
    generated_system, simulate, Dopri5, Integrator, JacobianSource, Output, Radau5, Rosenbrock,
    Sdirk2, Stats, System, Tolerances,
};

fn run<const N: usize, I: Integrator<N>, S: System<N>>(
    integ: &mut I,
    sys: &mut S,
    x0: [f64; N],
    t_end: f64,
) -> ([f64; N], Stats) {
    let mut x = x0;
    let stats = simulate(
        integ,
        sys,
        0.0,
        &mut x,
        t_end,
        Output::EveryStep,
        &[],
        5_000_000,
        |_, _| {},
    )
    .unwrap_or_else(|e| panic!("{}: {e}", integ.name()));
    (x, stats)
}

/// Largest relative error of the components whose reference is above `floor` in
/// magnitude, and absolute error (relative to `floor`) for the others.
fn rel_err<const N: usize>(x: &[f64; N], reference: &[f64; N], floor: f64) -> f64 {
    x.iter()
        .zip(reference)
        .map(|(a, r)| (a - r).abs() / r.abs().max(floor))
        .fold(0.0, f64::max)
}

macro_rules! stiff_case {
    ($name:ident, $m:ident, $t_end:expr, $atol:expr, $floor:expr, $reference:expr) => {
        #[test]
        fn $name() {
            use testset::$m as m;
            let reference: [f64; m::N_STATES] = $reference;
            let tol = Tolerances::uniform(1e-6, $atol);
            let mut report = Vec::new();
            for method in ["sdirk2", "rosenbrock", "radau5"] {
                let mut sys = generated_system!(testset::$m, m::Params::default(), |_, _| []);
                let (x, st) = match method {
                    "sdirk2" => run(
                        &mut Sdirk2::new(tol, JacobianSource::Analytic),
                        &mut sys,
                        m::X0,
                        $t_end,
                    ),
                    "rosenbrock" => run(
                        &mut Rosenbrock::new(tol, JacobianSource::Analytic),
                        &mut sys,
                        m::X0,
                        $t_end,
                    ),
                    _ => run(
                        &mut Radau5::new(tol, JacobianSource::Analytic),
                        &mut sys,
                        m::X0,
                        $t_end,
                    ),
                };
                let e = rel_err(&x, &reference, $floor);
                report.push(format!("{method}: error {e:.2e}, {st}"));
                // The global error at rtol 1e-6, per method (measured worst over the four
                // problems: radau5 1.5e-6, rosenbrock 2.1e-5, sdirk2 7.2e-5: an order-2
                // method's error builds up over a long stiff run).
                let bound = match method {
                    "radau5" => 1e-5,
                    "rosenbrock" => 5e-5,
                    _ => 1e-4,
                };
                assert!(
                    e <= bound,
                    "{}: {method} error {e:e} above {bound:e} (x = {x:?})\n{}",
                    stringify!($m),
                    report.join("\n")
                );
            }
            println!("{}:\n  {}", stringify!($m), report.join("\n  "));
        }
    };
}

stiff_case!(
    robertson,
    robertson,
    1e11,
    1e-14,
    1e-10,
    [
        0.2083340149701255e-7,
        0.8333360770334713e-13,
        0.9999999791665050
    ]
);
stiff_case!(
    van_der_pol_mu_1000,
    van_der_pol_stiff,
    2000.0,
    1e-6,
    1e-3,
    [0.1706167732170469e1, -0.8928097010248125e-3]
);
stiff_case!(
    hires,
    hires,
    321.8122,
    1e-10,
    1e-6,
    [
        0.7371312573325668e-3,
        0.1442485726316185e-3,
        0.5888729740967575e-4,
        0.1175651343283149e-2,
        0.2386356198831331e-2,
        0.6238968252742796e-2,
        0.2849998395185769e-2,
        0.2850001604814231e-2
    ]
);
stiff_case!(
    orego,
    orego,
    360.0,
    1e-6,
    1e-3,
    [
        0.1000814870318523e1,
        0.1228178521549917e4,
        0.1320554942846706e3
    ]
);

#[test]
fn dopri5_closes_the_arenstorf_orbit() {
    use testset::arenstorf as m;
    const PERIOD: f64 = 17.065_216_560_157_962_558_891_720_624_9;
    let mut sys = generated_system!(testset::arenstorf, m::Params::default(), |_, _| []);
    let (x, st) = run(
        &mut Dopri5::new(Tolerances::uniform(1e-10, 1e-10)),
        &mut sys,
        m::X0,
        PERIOD,
    );
    // Positions and velocities are of order 1: errors relative to that scale.
    let e = rel_err(&x, &m::X0, 1.0);
    println!("arenstorf dopri5: error {e:.2e}, {st}");
    // Measured 2.4e-6 at tolerance 1e-10: the orbit is sensitive (its Lyapunov growth
    // multiplies local errors along the period).
    assert!(e <= 1e-5, "{e:e} {x:?}");
}

/// f is NaN beyond x = 0.5: no step can cross it.
fn nan_beyond_half(_t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
    dx[0] = if x[0] < 0.5 { 1.0 } else { f64::NAN };
}

/// Steps toward t = 2 until an error (or, wrongly, the end), on a thread that must
/// return within a minute: a method that loops fails the test instead of hanging it.
fn until_error<I: Integrator<1> + Send + 'static>(
    mut integ: I,
) -> Result<(), symdyn::runtime::SimError> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut sys = symdyn::runtime::FnSystem(nan_beyond_half);
        let (mut t, mut x) = (0.0, [0.0]);
        let r = (|| {
            while t < 2.0 {
                integ.step(&mut sys, &mut t, &mut x, 2.0)?;
            }
            Ok(())
        })();
        let _ = tx.send(r);
    });
    rx.recv_timeout(std::time::Duration::from_secs(60))
        .expect("the integrator neither failed nor finished within 60 s: it loops")
}

#[test]
fn implicit_methods_report_a_newton_failure_instead_of_looping() {
    use symdyn::runtime::{BackwardEuler, SimError};
    // Newton must fail at the NaN wall, and every method must say so (a fixed step), or
    // shrink to its minimum step and say so (adaptive). SDIRK2 used to loop forever.
    let js = JacobianSource::FiniteDifference;
    let tol = Tolerances::uniform(1e-6, 1e-9);
    assert!(matches!(
        until_error(Sdirk2::fixed(1.0, js)),
        Err(SimError::NewtonFailed { .. })
    ));
    assert!(until_error(Sdirk2::new(tol, js)).is_err());
    assert!(until_error(Radau5::fixed(1.0, js)).is_err());
    assert!(until_error(Radau5::new(tol, js)).is_err());
    assert!(until_error(BackwardEuler::new(1.0, js)).is_err());
}
