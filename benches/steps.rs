//! Steps per second of the 14-DOF car: every vehicle14 variant × every integrator at
//! real-time settings (euler, rk4 and backward-euler at a fixed 1 ms; dopri5, sdirk2,
//! rosenbrock and radau5 adaptive at rtol 1e-6), one simulated second of an 80 km/h sine
//! steer per run. Prints a table at the end: ns per step, steps per second, and the
//! real-time factor (simulated over wall-clock time; at 1 kHz for the fixed-step ones).
//! `cargo bench --bench steps` (about a minute).

use std::cell::RefCell;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn::models::{
    vehicle14_calspan, vehicle14_dugoff, vehicle14_linear, vehicle14_magic_formula,
};
use symdyn::runtime::{
    generated_system, AnyIntegrator, Integrator, JacobianSource, Method, MethodSpec,
};

/// Simulated time per run [s].
const T_END: f64 = 1.0;
/// Fixed step of the fixed-step methods: a 1 kHz controller frame.
const DT: f64 = 1e-3;

/// One row of the table.
struct Row {
    variant: &'static str,
    method: Method,
    steps: u64,
    /// Mean wall-clock time of one run, over every run criterion timed.
    run: Duration,
}

fn spec(method: Method) -> MethodSpec {
    // The methods that can adapt do, at real-time settings; the others take 1 ms.
    let adaptive = !method.needs_step();
    let (rtol, atol) = method.default_tolerances();
    MethodSpec {
        method,
        dt: (!adaptive).then_some(DT),
        rtol: if adaptive { 1e-6 } else { rtol },
        atol,
        jacobian: JacobianSource::Analytic,
    }
}

macro_rules! variant {
    ($c:expr, $rows:expr, $name:expr, $m:ident) => {{
        use $m as m;
        // Rolling straight at 80 km/h, then a 0.5 Hz sine of 90° at the steering wheel.
        let v = 80.0 / 3.6;
        let mut x0 = m::X0;
        x0[m::state::v_x] = v;
        for w in [
            m::state::omega_fl,
            m::state::omega_fr,
            m::state::omega_rl,
            m::state::omega_rr,
        ] {
            x0[w] = v / m::Params::default().R_e;
        }
        let input = |t: f64, _: &[f64; m::N_STATES]| {
            let mut u = [0.0; m::N_INPUTS];
            u[m::input::delta_sw] = std::f64::consts::FRAC_PI_2 * (std::f64::consts::PI * t).sin();
            u
        };
        let mut g = $c.benchmark_group(concat!("steps/", $name));
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(200))
            .measurement_time(Duration::from_millis(800));
        for method in Method::ALL {
            let spec = spec(method);
            let mut sys = generated_system!(m, m::Params::default(), input);
            let run = |sys: &mut _| {
                let mut integ = AnyIntegrator::<{ m::N_STATES }>::new(&spec).expect("a valid spec");
                let (mut t, mut x) = (0.0, x0);
                while t < T_END {
                    integ
                        .step(sys, &mut t, &mut x, T_END)
                        .expect("the sine steer runs");
                }
                black_box(x);
                integ.stats().steps
            };
            let steps = run(&mut sys);
            let total = RefCell::new((Duration::ZERO, 0u64));
            g.bench_function(method.to_string(), |b| {
                b.iter_custom(|iters| {
                    let start = Instant::now();
                    for _ in 0..iters {
                        run(&mut sys);
                    }
                    let e = start.elapsed();
                    let mut tot = total.borrow_mut();
                    tot.0 += e;
                    tot.1 += iters;
                    e
                })
            });
            let (time, runs) = total.into_inner();
            $rows.push(Row {
                variant: $name,
                method,
                steps: steps as u64,
                run: time / runs.max(1) as u32,
            });
        }
        g.finish();
    }};
}

fn steps(c: &mut Criterion) {
    let mut rows = Vec::new();
    variant!(c, rows, "linear", vehicle14_linear);
    variant!(c, rows, "dugoff", vehicle14_dugoff);
    variant!(c, rows, "magic_formula", vehicle14_magic_formula);
    variant!(c, rows, "calspan", vehicle14_calspan);
    println!(
        "\nvehicle14, 1 s of an 80 km/h sine steer per run (fixed-step methods at 1 ms, adaptive at rtol 1e-6)\n"
    );
    println!(
        "{:<14} {:<15} {:>7} {:>11} {:>13} {:>11}",
        "variant", "integrator", "steps", "ns/step", "steps/s", "real-time"
    );
    for r in &rows {
        let ns = r.run.as_secs_f64() * 1e9 / r.steps.max(1) as f64;
        println!(
            "{:<14} {:<15} {:>7} {:>11.0} {:>13.0} {:>10.0}×",
            r.variant,
            r.method.to_string(),
            r.steps,
            ns,
            1e9 / ns,
            T_END / r.run.as_secs_f64()
        );
    }
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = steps
}
criterion_main!(benches);
