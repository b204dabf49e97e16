//! Integrators: steps per second on quarter_car and van_der_pol; work-precision (time
//! for a whole solve against the achieved error) on HIRES and Robertson, with the peer
//! `diffsol` (BDF, TR-BDF2) side by side; and Dopri5 against `ode_solvers`' Dopri5, all on
//! the same generated rhs and Jacobian.
//!
//! The achieved errors are printed to stderr when the benches start.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use symdyn::models::{arenstorf, hires, quarter_car as qc, robertson, van_der_pol as vdp};
use symdyn::runtime::{
    generated_system, simulate, BackwardEuler, Dopri5, Euler, Integrator, JacobianSource, Output,
    Radau5, Rk4, Rosenbrock, Sdirk2, System, Tolerances,
};

const JS: JacobianSource = JacobianSource::Analytic;

fn steps<const N: usize, I: Integrator<N>, S: System<N>>(
    c: &mut Criterion,
    group: &str,
    name: &str,
    mut make: impl FnMut() -> I,
    sys: &mut S,
    x0: [f64; N],
) {
    let mut g = c.benchmark_group(group);
    g.measurement_time(Duration::from_secs(2)).sample_size(20);
    g.throughput(Throughput::Elements(1000));
    g.bench_function(name, |b| {
        b.iter(|| {
            let mut integ = make();
            let mut x = x0;
            let mut t = 0.0;
            for _ in 0..1000 {
                integ.step(sys, &mut t, &mut x, 1e9).unwrap();
            }
            black_box(x)
        })
    });
    g.finish();
}

fn step_rates(c: &mut Criterion) {
    let h = 1e-3;
    macro_rules! all {
        ($group:expr, $sys:expr, $x0:expr) => {
            let tol = Tolerances::uniform(1e-6, 1e-9);
            steps(c, $group, "euler", || Euler::new(h), &mut $sys, $x0);
            steps(c, $group, "rk4", || Rk4::with_step(h), &mut $sys, $x0);
            steps(c, $group, "dopri5", || Dopri5::new(tol), &mut $sys, $x0);
            steps(
                c,
                $group,
                "backward-euler",
                || BackwardEuler::new(h, JS),
                &mut $sys,
                $x0,
            );
            steps(c, $group, "sdirk2", || Sdirk2::new(tol, JS), &mut $sys, $x0);
            steps(
                c,
                $group,
                "rosenbrock",
                || Rosenbrock::new(tol, JS),
                &mut $sys,
                $x0,
            );
            steps(c, $group, "radau5", || Radau5::new(tol, JS), &mut $sys, $x0);
        };
    }
    let mut q = generated_system!(qc, qc::Params::default(), |t, _| [0.01 * (t * 3.0).sin()]);
    all!("steps/quarter_car", q, qc::X0);
    let mut v = generated_system!(vdp, vdp::Params::default(), |_, _| []);
    all!("steps/van_der_pol", v, vdp::X0);
}

fn solve<const N: usize, I: Integrator<N>, S: System<N>>(
    mut integ: I,
    sys: &mut S,
    x0: [f64; N],
    t_end: f64,
) -> [f64; N] {
    let mut x = x0;
    simulate(
        &mut integ,
        sys,
        0.0,
        &mut x,
        t_end,
        Output::EveryStep,
        &[],
        10_000_000,
        |_, _| {},
    )
    .unwrap();
    x
}

fn max_rel<const N: usize>(x: &[f64; N], r: &[f64; N], floor: f64) -> f64 {
    x.iter()
        .zip(r)
        .map(|(a, b)| (a - b).abs() / b.abs().max(floor))
        .fold(0.0, f64::max)
}

macro_rules! work_precision {
    ($c:expr, $m:ident, $t_end:expr, $atol_factor:expr, $floor:expr, $reference:expr) => {{
        let reference = $reference;
        let mut g = $c.benchmark_group(concat!("work_precision/", stringify!($m)));
        g.measurement_time(Duration::from_secs(2)).sample_size(10);
        for rtol in [1e-4, 1e-6, 1e-8] {
            let tol = Tolerances::uniform(rtol, rtol * $atol_factor);
            let mut sys = generated_system!($m, $m::Params::default(), |_, _| []);
            for method in ["radau5", "sdirk2", "rosenbrock"] {
                let run = |sys: &mut _| match method {
                    "radau5" => solve(Radau5::new(tol, JS), sys, $m::X0, $t_end),
                    "sdirk2" => solve(Sdirk2::new(tol, JS), sys, $m::X0, $t_end),
                    _ => solve(Rosenbrock::new(tol, JS), sys, $m::X0, $t_end),
                };
                let x = run(&mut sys);
                eprintln!(
                    "{} {method} rtol {rtol:e}: error {:.2e}",
                    stringify!($m),
                    max_rel(&x, &reference, $floor)
                );
                g.bench_function(format!("{method}/rtol={rtol:e}"), |b| {
                    b.iter(|| run(&mut sys))
                });
            }
            // The peer, diffsol (BDF and TR-BDF2, nalgebra backend), on the same generated
            // rhs and Jacobian.
            let problem = diffsol::OdeBuilder::<diffsol::NalgebraMat<f64>>::new()
                .rtol(rtol)
                .atol([rtol * $atol_factor; $m::N_STATES])
                .rhs_implicit(
                    |x, _p, t, y| {
                        let a: [f64; $m::N_STATES] = std::array::from_fn(|i| x[i]);
                        let mut d = [0.0; $m::N_STATES];
                        $m::rhs(t, &a, &[], &$m::Params::default(), &mut d);
                        for i in 0..$m::N_STATES {
                            y[i] = d[i];
                        }
                    },
                    |x, _p, t, v, y| {
                        let a: [f64; $m::N_STATES] = std::array::from_fn(|i| x[i]);
                        let mut j = [[0.0; $m::N_STATES]; $m::N_STATES];
                        $m::jacobian(t, &a, &[], &$m::Params::default(), &mut j);
                        for i in 0..$m::N_STATES {
                            y[i] = (0..$m::N_STATES).map(|k| j[i][k] * v[k]).sum();
                        }
                    },
                )
                .init(
                    |_p, _t, y| {
                        for i in 0..$m::N_STATES {
                            y[i] = $m::X0[i];
                        }
                    },
                    $m::N_STATES,
                )
                .build()
                .unwrap();
            for peer in ["diffsol_bdf", "diffsol_tr_bdf2"] {
                let run = || -> [f64; $m::N_STATES] {
                    use diffsol::OdeSolverMethod;
                    type Ls = diffsol::NalgebraLU<f64>;
                    let (ys, ts, _) = if peer == "diffsol_bdf" {
                        problem.bdf::<Ls>().unwrap().solve($t_end).unwrap()
                    } else {
                        problem.tr_bdf2::<Ls>().unwrap().solve($t_end).unwrap()
                    };
                    let n = ts.len() - 1;
                    std::array::from_fn(|i| ys[(i, n)])
                };
                let x = run();
                eprintln!(
                    "{} {peer} rtol {rtol:e}: error {:.2e}",
                    stringify!($m),
                    max_rel(&x, &reference, $floor)
                );
                g.bench_function(format!("{peer}/rtol={rtol:e}"), |b| b.iter(run));
            }
        }
        g.finish();
    }};
}

#[allow(clippy::excessive_precision)]
fn work(c: &mut Criterion) {
    // Test Set for IVP Solvers (Mazzia & Magherini, Bari), release 2.4.
    work_precision!(
        c,
        hires,
        321.8122,
        1e-4,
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
    work_precision!(
        c,
        robertson,
        1e11,
        1e-8,
        1e-10,
        [
            0.2083340149701255e-7,
            0.8333360770334713e-13,
            0.9999999791665050
        ]
    );
}

/// The generated Arenstorf rhs as an `ode_solvers` system.
struct Peer;
impl ode_solvers::System<f64, ode_solvers::SVector<f64, 4>> for Peer {
    fn system(
        &self,
        _t: f64,
        y: &ode_solvers::SVector<f64, 4>,
        dy: &mut ode_solvers::SVector<f64, 4>,
    ) {
        let x: [f64; 4] = [y[0], y[1], y[2], y[3]];
        let mut d = [0.0; 4];
        arenstorf::rhs(0.0, &x, &[], &arenstorf::Params::default(), &mut d);
        for i in 0..4 {
            dy[i] = d[i];
        }
    }
}

fn peers(c: &mut Criterion) {
    const PERIOD: f64 = 17.065_216_560_157_96;
    let tol = 1e-8;
    let mut g = c.benchmark_group("peer/arenstorf_dopri5");
    g.measurement_time(Duration::from_secs(2)).sample_size(20);
    let mut sys = generated_system!(arenstorf, arenstorf::Params::default(), |_, _| []);
    let ours = solve(
        Dopri5::new(Tolerances::uniform(tol, tol)),
        &mut sys,
        arenstorf::X0,
        PERIOD,
    );
    let theirs = {
        let y0 = ode_solvers::SVector::<f64, 4>::from_column_slice(&arenstorf::X0);
        let mut s = ode_solvers::Dopri5::new(Peer, 0.0, PERIOD, PERIOD, y0, tol, tol);
        s.integrate().unwrap();
        let y = s.y_out().last().unwrap();
        [y[0], y[1], y[2], y[3]]
    };
    eprintln!(
        "arenstorf dopri5 at tol {tol:e}: symdyn error {:.2e}, ode_solvers error {:.2e}",
        max_rel(&ours, &arenstorf::X0, 1.0),
        max_rel(&theirs, &arenstorf::X0, 1.0)
    );
    g.bench_function("symdyn", |b| {
        b.iter(|| {
            solve(
                Dopri5::new(Tolerances::uniform(tol, tol)),
                &mut sys,
                arenstorf::X0,
                PERIOD,
            )
        })
    });
    g.bench_function("ode_solvers", |b| {
        b.iter(|| {
            let y0 = ode_solvers::SVector::<f64, 4>::from_column_slice(&arenstorf::X0);
            let mut s = ode_solvers::Dopri5::new(Peer, 0.0, PERIOD, PERIOD, y0, tol, tol);
            s.integrate().unwrap();
            black_box(s.y_out().len())
        })
    });
    g.finish();
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = step_rates, work, peers
}
criterion_main!(benches);
