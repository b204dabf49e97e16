//! Whole scenarios on the 14-DOF car: wall time of one run per integrator (the summary's
//! real-time factor is duration / this time), driver, cruise and ARC included.

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn::jobs::{self, Overrides};
use symdyn::sim;

fn scenarios(c: &mut Criterion) {
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10);
    let cases: [(&str, &str, Option<f64>, bool); 8] = [
        ("dlc80", "rk4", Some(1e-3), false),
        ("dlc80", "rk4", Some(1e-3), true),
        ("dlc80", "rosenbrock", Some(5e-3), false),
        ("dlc80", "dopri5", None, false),
        ("dlc80", "rosenbrock", None, false),
        ("dlc80", "radau5", None, false),
        ("step_steer_180", "rk4", Some(1e-3), false),
        ("braking_to_standstill", "rosenbrock", Some(1e-2), false),
    ];
    for (name, method, dt, arc) in cases {
        let sc = jobs::scenario(
            name,
            &Overrides {
                integrator: Some(method.parse().expect("a method name")),
                dt,
                arc: Some(arc),
                ..Default::default()
            },
        )
        .expect("embedded scenario");
        let id = format!(
            "{name}/{method}{}{}",
            dt.map(|d| format!("@{d}")).unwrap_or_default(),
            if arc { "/arc" } else { "" }
        );
        g.bench_function(id, |b| b.iter(|| sim::run(&sc).expect("runs")));
    }
    // The car on MF 6.1 tyres from a .tir file (issue 31's target: >= 500x real time),
    // beside the rows above in the same run.
    let tir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/tyres/mfeval-examples/MagicFormula61_Parameters.tir"
    );
    let sc = jobs::scenario(
        "dlc80",
        &Overrides {
            integrator: Some("rk4".parse().expect("a method name")),
            dt: Some(1e-3),
            arc: Some(false),
            set: vec![
                ("tyres.front".into(), tir.into()),
                ("tyres.rear".into(), tir.into()),
            ],
            ..Default::default()
        },
    )
    .expect("embedded scenario with .tir tyres");
    g.bench_function("dlc80/rk4@0.001/tir_mf61", |b| {
        b.iter(|| sim::run(&sc).expect("runs"))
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
    targets = scenarios
}
criterion_main!(benches);
