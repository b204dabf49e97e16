//! One real-time iteration of the NMPC driver (shift, stage bounds from the course,
//! preparation: 8-state RK4 maps with their exact sensitivities and the output
//! Jacobians; feedback: the Riccati interior-point QP), at N = 20, 40 and 80 stages over
//! a 1.6 s horizon, 8 states and 2 inputs: the budget is 1.0 ms at N = 40. The
//! samples come from a closed loop through the ISO 3888-1 course at 90 km/h in which the
//! controller's own model is the plant, so the QPs are those of a lane change (cones and
//! grip active), not of a converged plan repeated.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use symdyn::control::Course;
use symdyn::nmpc::{CarFigures, Measured, NmpcDriver, NX};
use symdyn::scenario::{LaneChange, NmpcCfg, Standard};
use symdyn_models::path_single_track as ctl;
use symdyn_runtime::discrete::{Discrete, DiscreteMethod};

/// The body's car at mu = 1.
fn car() -> CarFigures {
    CarFigures {
        mu: 1.0,
        ..CarFigures::default()
    }
}

/// The closed loop: the driver and its plant (the controller's model, 20 ms steps).
struct Loop {
    driver: NmpcDriver,
    plant: Discrete<symdyn_runtime::discrete::GeneratedModel<ctl::Params, NX, 2>, NX, 2>,
    x: [f64; NX],
    course: Course,
    cfg: NmpcCfg,
}

const V: f64 = 25.0;

impl Loop {
    fn new(stages: usize) -> Loop {
        let cfg = NmpcCfg {
            stages,
            ..NmpcCfg::default()
        };
        let course = Course::new(&LaneChange {
            start: 20.0,
            vehicle_width: 1.75,
            offset: None,
            standard: Standard::Iso3888_1,
        });
        let params = ctl::Params {
            mu: car().mu,
            ..ctl::Params::default()
        };
        let plant = Discrete::new(
            symdyn_runtime::generated_model!(ctl, params),
            DiscreteMethod::Rk4,
            1.0 / cfg.sample_hz,
        )
        .expect("a positive step");
        let mut l = Loop {
            driver: NmpcDriver::new(&cfg, &course, car(), V),
            plant,
            x: [0.0; NX],
            course,
            cfg,
        };
        l.restart();
        l
    }

    fn restart(&mut self) {
        self.driver = NmpcDriver::new(&self.cfg, &self.course, car(), V);
        self.x = [0.0; NX];
        self.x[ctl::state::v_x] = V;
    }

    /// One sample: the driver's real-time iteration, then the plant over the period.
    fn sample(&mut self) {
        let x = &self.x;
        let (delta, f_x) = self.driver.sample(&Measured {
            x: x[ctl::state::s],
            y: x[ctl::state::e_y],
            psi: x[ctl::state::e_psi],
            v_x: x[ctl::state::v_x],
            v_y: x[ctl::state::v_y],
            r: x[ctl::state::r],
        });
        let mut xp = self.x;
        xp[ctl::state::delta] = delta;
        xp[ctl::state::a_d] = f_x / car().m;
        self.driver.hold(self.driver.period());
        let mut next = [0.0; NX];
        if self.plant.step(0.0, &xp, &[0.0, 0.0], &mut next).is_err()
            || next[ctl::state::s] > self.course.end
        {
            self.restart();
        } else {
            self.x = next;
        }
    }
}

fn rti(c: &mut Criterion) {
    let mut group = c.benchmark_group("nmpc/rti");
    for stages in [20, 40, 80] {
        let mut l = Loop::new(stages);
        group.bench_function(BenchmarkId::from_parameter(stages), |b| {
            b.iter(|| {
                l.sample();
                black_box(&l.x);
            })
        });
        let it = &l.driver.qp_iterations;
        let mean = it.iter().sum::<usize>() as f64 / it.len().max(1) as f64;
        let max = it.iter().max().copied().unwrap_or(0);
        eprintln!(
            "nmpc/rti/{stages}: {} samples, interior-point iterations per QP mean {mean:.1}, max {max}, {} failed",
            it.len(),
            l.driver.failures
        );
    }
    group.finish();
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = rti
}
criterion_main!(benches);
