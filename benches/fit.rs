//! Calibration against the 250 LM's track data (`fits/stanford-250lm.toml`): one run
//! along laps 1–2 without sensitivities (a trial point of Levenberg–Marquardt), one with
//! the forward sensitivities (a Jacobian), and a Jacobian by central differences (two
//! runs per fitted parameter), the three costs behind an iteration of `symdyn fit`; the
//! runs without sensitivities both ways: one restart segment at a time (the default) and
//! four at once in the model's ensemble lanes (`/lanes`, `[fit] lanes = 4`).

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn::fit::Problem;

fn fit(c: &mut Criterion) {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("fits/stanford-250lm.toml");
    let prob = Problem::load(&config, None, &[]).expect("the shipped config loads");
    let mut four = prob.clone();
    four.lanes = true;
    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    let w = prob.fit_windows.clone();
    g.bench_function("laps1-2/run", |b| {
        b.iter(|| prob.run(&prob.params, &w, false).expect("runs"))
    });
    g.bench_function("laps1-2/run/lanes", |b| {
        b.iter(|| four.run(&four.params, &w, false).expect("runs"))
    });
    g.bench_function("laps1-2/run_with_sensitivities", |b| {
        b.iter(|| prob.run(&prob.params, &w, true).expect("runs"))
    });
    for (name, prob) in [("", &prob), ("/lanes", &four)] {
        g.bench_function(format!("laps1-2/finite_difference_jacobian{name}"), |b| {
            b.iter(|| {
                for &j in &prob.fitted {
                    for s in [1.0, -1.0] {
                        let mut p = prob.params.clone();
                        p[j] += s * 1e-6 * p[j].abs().max(1e-3);
                        prob.run(&p, &w, false).expect("runs");
                    }
                }
            })
        });
    }
    g.finish();
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = fit
}
criterion_main!(benches);
