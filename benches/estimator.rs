//! One sideslip-EKF update (predict with the RK4 map and its exact A_d, B_d, then correct
//! with six measurements): what an ECU frame must hold (the budget: 5 µs at 1 kHz).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn_estimator::{planar3, Measurement, Noise, SideslipEkf, Tuning};

fn ekf(c: &mut Criterion) {
    let p = planar3::Params::default();
    let ekf0 = SideslipEkf::new(p, 1e-3, 22.2, Noise::default(), Tuning::default(), true)
        .expect("a valid setup");
    // A cornering sample: 0.4 g, 15 deg/s, wheel speeds of the turn.
    let z = Measurement {
        a_y: 4.0,
        a_x: 0.0,
        r: 0.26,
        omega: [77.2, 78.6, 77.2, 78.6],
        delta_sw: 0.7,
    };
    c.bench_function("estimator/ekf_step", |b| {
        let mut ekf = ekf0;
        ekf.step(&z).expect("finite");
        b.iter(|| {
            ekf.step(black_box(&z)).expect("finite");
            black_box(ekf.beta())
        })
    });
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = ekf
}
criterion_main!(benches);
