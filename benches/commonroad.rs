//! The CommonRoad multi-body model (`commonroad_mb`, 29 states): the generated rhs (and
//! its Jacobian) per call at their unit test's state, beside their own Python function
//! on the same state. The Python side runs when `SYMDYN_COMMONROAD_PYTHON` names a Python
//! with commonroad-vehicle-models 3.0.2 (`sh tools/commonroad/reference.sh` makes one in
//! target/commonroad-venv): `timeit`, best of five, printed beside criterion's numbers.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};

fn state() -> (Vec<f64>, [f64; 2]) {
    let u: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/commonroad/unit_tests.json"
        ))
        .expect("tests/data/commonroad/unit_tests.json"),
    )
    .expect("unit_tests.json is JSON");
    let x = u["mb"]["x"]
        .as_array()
        .expect("x")
        .iter()
        .map(|v| v.as_f64().expect("a number"))
        .collect();
    (x, [0.15, 0.63 * 9.81])
}

fn commonroad(c: &mut Criterion) {
    let info = symdyn::commonroad::model("mb").expect("commonroad_mb");
    let (x, u) = state();
    let p = info.param_defaults.to_vec();
    let n = info.n_states();
    let (mut dx, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
    let mut g = c.benchmark_group("commonroad_mb");
    g.bench_function("rhs", |b| {
        b.iter(|| (info.rhs)(0.0, black_box(&x), &u, &p, &mut dx).expect("lengths"))
    });
    g.bench_function("rhs_and_jacobian", |b| {
        b.iter(|| {
            (info.rhs_and_jacobian)(0.0, black_box(&x), &u, &p, &mut dx, &mut jac).expect("lengths")
        })
    });
    g.finish();
    match std::env::var("SYMDYN_COMMONROAD_PYTHON") {
        Ok(py) => {
            let script = format!(
                "import timeit\nfrom vehiclemodels.vehicle_parameters import setup_vehicle_parameters\nfrom vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb\np = setup_vehicle_parameters(2)\nx = {x:?}\nu = [0.15, 0.63 * 9.81]\nn = 2000\nbest = min(timeit.repeat(lambda: vehicle_dynamics_mb(list(x), u, p), number=n, repeat=5)) / n\nprint(f'{{best * 1e6:.2f}}')\n"
            );
            match std::process::Command::new(&py).arg("-c").arg(&script).output() {
                Ok(o) if o.status.success() => println!(
                    "commonroad_mb: their Python vehicle_dynamics_mb (3.0.2, timeit best of 5) {} us per call",
                    String::from_utf8_lossy(&o.stdout).trim()
                ),
                Ok(o) => println!("commonroad_mb: their Python failed: {}", String::from_utf8_lossy(&o.stderr)),
                Err(e) => println!("commonroad_mb: cannot run {py}: {e}"),
            }
        }
        Err(_) => println!(
            "commonroad_mb: their Python not timed (set SYMDYN_COMMONROAD_PYTHON to a Python with commonroad-vehicle-models 3.0.2; tools/commonroad/reference.sh makes target/commonroad-venv)"
        ),
    }
}

// The font first: criterion's report plots use the same plotters (with ab_glyph).
criterion_group! {
    name = benches;
    config = {
        symdyn::plot::register_fonts();
        Criterion::default()
    };
    targets = commonroad
}
criterion_main!(benches);
