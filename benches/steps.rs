//! Steps per second of the 14-DOF car: every vehicle14 variant × every integrator at
//! real-time settings (euler, rk4 and backward-euler at a fixed 1 ms; dopri5, sdirk2,
//! rosenbrock and radau5 adaptive at rtol 1e-6), one simulated second of an 80 km/h sine
//! steer per run. Prints a table at the end: ns per step, steps per second, and the
//! real-time factor (simulated over wall-clock time; at 1 kHz for the fixed-step ones).
//! Then the ensemble rows: the same car four lanes per call (rhs per point, RK4
//! car-seconds per second, the dlc80 lane change with its controllers).
//! `cargo bench --bench steps` (about a minute; `-- ensemble` for those rows alone).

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

/// Mean wall time of one call of `f` over criterion's timed iterations of `name`.
fn timed(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    mut f: impl FnMut(),
) -> Duration {
    let total = RefCell::new((Duration::ZERO, 0u64));
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                f();
            }
            let e = start.elapsed();
            let mut tot = total.borrow_mut();
            tot.0 += e;
            tot.1 += iters;
            e
        })
    });
    let (time, runs) = total.into_inner();
    time / runs.max(1) as u32
}

/// The ensemble rows (issue 35): the Magic Formula car's rhs per point, one lane against
/// four (`lanes::rhs`); RK4 at 1 ms on the sine steer, one car against four in lock-step
/// (`symdyn_runtime::ensemble`); and the dlc80 lane change through the simulator with
/// its controllers (`sim::run` against `sim::run_lanes` of four speeds). Throughput is
/// car-seconds simulated per second on this one core.
fn ensembles(c: &mut Criterion) {
    use symdyn::runtime::ensemble::{Ensemble, LaneSystem, Lanes};
    use symdyn::runtime::Rk4;
    use vehicle14_magic_formula as m;
    const W: usize = m::lanes::LANES;
    let v = 80.0 / 3.6;
    let p = m::Params::default();
    let mut x0 = m::X0;
    x0[m::state::v_x] = v;
    for w in [
        m::state::omega_fl,
        m::state::omega_fr,
        m::state::omega_rl,
        m::state::omega_rr,
    ] {
        x0[w] = v / p.R_e;
    }
    let steer = |t: f64| std::f64::consts::FRAC_PI_2 * (std::f64::consts::PI * t).sin();
    let mut g = c.benchmark_group("ensemble");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_millis(800));
    let mut u = [0.0; m::N_INPUTS];
    u[m::input::delta_sw] = 0.3;
    let xl: Lanes<{ m::N_STATES }, W> = std::array::from_fn(|i| [x0[i]; W]);
    let ul: Lanes<{ m::N_INPUTS }, W> = std::array::from_fn(|i| [u[i]; W]);
    let pl = [p; W];
    let scalar = timed(&mut g, "rhs/1 lane", || {
        let mut dx = [0.0; m::N_STATES];
        for _ in 0..W {
            m::rhs(0.0, black_box(&x0), black_box(&u), black_box(&p), &mut dx);
            black_box(&dx);
        }
    }) / W as u32;
    let lanes = timed(&mut g, "rhs/4 lanes", || {
        let mut dx = [[0.0; W]; m::N_STATES];
        m::lanes::rhs(
            &[0.0; W],
            black_box(&xl),
            black_box(&ul),
            black_box(&pl),
            &mut dx,
        );
        black_box(&dx);
    }) / W as u32;

    let one = timed(&mut g, "rk4/1 lane", || {
        let mut sys =
            generated_system!(m, m::Params::default(), |t: f64, _: &[f64; m::N_STATES]| {
                let mut u = [0.0; m::N_INPUTS];
                u[m::input::delta_sw] = steer(t);
                u
            });
        let mut integ = Rk4::<{ m::N_STATES }>::with_step(DT);
        let (mut t, mut x) = (0.0, x0);
        while t < T_END {
            integ
                .step(&mut sys, &mut t, &mut x, T_END)
                .expect("the sine steer runs");
        }
        black_box(x);
    });
    struct Car<F: Fn(f64) -> f64> {
        p: [m::Params; W],
        steer: F,
    }
    impl<F: Fn(f64) -> f64> LaneSystem<{ m::N_STATES }, W> for Car<F> {
        fn rhs(
            &mut self,
            t: f64,
            x: &Lanes<{ m::N_STATES }, W>,
            dx: &mut Lanes<{ m::N_STATES }, W>,
        ) {
            let mut u = [[0.0; W]; m::N_INPUTS];
            u[m::input::delta_sw] = [(self.steer)(t); W];
            m::lanes::rhs(&[t; W], x, &u, &self.p, dx);
        }
    }
    let spec = MethodSpec {
        method: Method::Rk4,
        dt: Some(DT),
        rtol: 1e-3,
        atol: 1e-6,
        jacobian: JacobianSource::Analytic,
    };
    let four = timed(&mut g, "rk4/4 lanes", || {
        let mut ens = Ensemble::<{ m::N_STATES }, W>::new(&spec).expect("a valid spec");
        let mut sys = Car { p: [p; W], steer };
        let (mut t, mut x) = (0.0, xl);
        while t < T_END {
            ens.step(&mut sys, &mut t, &mut x, T_END)
                .expect("valid tolerances");
        }
        black_box(x);
    });

    let scs: Vec<_> = [74.0, 78.0, 82.0, 86.0]
        .iter()
        .map(|v| {
            let o = symdyn::scenario::Overrides {
                set: vec![("speed_kmh".into(), format!("{v}"))],
                ..Default::default()
            };
            symdyn::scenario::load_with("dlc80", &o).expect("dlc80 loads")
        })
        .collect();
    let duration = scs[0].duration;
    let dlc_one = timed(&mut g, "dlc80/1 lane", || {
        for sc in &scs {
            black_box(symdyn::sim::run(sc).expect("dlc80 runs"));
        }
    }) / W as u32;
    let dlc_four = timed(&mut g, "dlc80/4 lanes", || {
        black_box(symdyn::sim::run_lanes(&scs));
    }) / W as u32;
    g.finish();
    println!("\nensembles, Magic Formula car, one core (car-seconds simulated per second)\n");
    println!(
        "{:<34} {:>14} {:>14} {:>8}",
        "", "1 lane", "4 lanes", "ratio"
    );
    let ns = |d: Duration| d.as_secs_f64() * 1e9;
    println!(
        "{:<34} {:>11.1} ns {:>11.1} ns {:>7.2}×",
        "rhs per point",
        ns(scalar),
        ns(lanes),
        ns(lanes) / ns(scalar)
    );
    let cs = |d: Duration, cars: f64, secs: f64| cars * secs / d.as_secs_f64();
    println!(
        "{:<34} {:>14.0} {:>14.0} {:>7.2}×",
        "rk4 1 ms, sine steer: car-s/s",
        cs(one, 1.0, T_END),
        cs(four, W as f64, T_END),
        cs(four, W as f64, T_END) / cs(one, 1.0, T_END)
    );
    println!(
        "{:<34} {:>14.0} {:>14.0} {:>7.2}×",
        "dlc80 with controllers: car-s/s",
        cs(dlc_one, 1.0, duration),
        cs(dlc_four, 1.0, duration),
        dlc_one.as_secs_f64() / dlc_four.as_secs_f64()
    );
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = steps, ensembles
}
criterion_main!(benches);
