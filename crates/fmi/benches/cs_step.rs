//! What the FMI layer costs: one simulated second of the quarter car (road step, 100
//! communication steps of 10 ms, Rosenbrock at rtol 1e-6) through `fmi2DoStep`, against
//! the same integration driven directly with the runtime, as `symdyn run` does.

use std::ffi::{c_void, CString};

use criterion::{criterion_group, criterion_main, Criterion};
use symdyn_fmi::config::GUID;
use symdyn_fmi::fmi2::*;
use symdyn_fmi::model as m;
use symdyn_runtime::any::{AnyIntegrator, Method, MethodSpec};
use symdyn_runtime::{Integrator, JacobianSource, ModelSystem};

fn fmu_second() -> [f64; 4] {
    let guid = CString::new(GUID).expect("no NUL");
    unsafe {
        let c: *mut c_void = fmi2Instantiate(
            c"bench".as_ptr(),
            CO_SIMULATION,
            guid.as_ptr(),
            c"".as_ptr(),
            std::ptr::null(),
            0,
            0,
        );
        fmi2SetupExperiment(c, 1, 1e-6, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        let vr = [Layout::INPUT as u32];
        fmi2SetReal(c, vr.as_ptr(), 1, [0.05].as_ptr());
        for k in 0..100 {
            fmi2DoStep(c, k as f64 * 0.01, 0.01, 1);
        }
        let mut x = [0.0; 4];
        let vr: Vec<u32> = (0..4).map(|k| (Layout::STATE + k) as u32).collect();
        fmi2GetReal(c, vr.as_ptr(), 4, x.as_mut_ptr());
        fmi2FreeInstance(c);
        x
    }
}

fn direct_second() -> [f64; 4] {
    let spec = MethodSpec {
        method: Method::Rosenbrock,
        dt: None,
        rtol: 1e-6,
        atol: Method::Rosenbrock.default_tolerances().1.min(1e-6),
        jacobian: JacobianSource::Analytic,
    };
    let mut integ = AnyIntegrator::<4>::new(&spec).expect("valid");
    let mut sys = ModelSystem::new(m::rhs, m::Params::DEFAULT, |_t: f64, _x: &[f64; 4]| [0.05])
        .with_jacobian(m::jacobian);
    let (mut t, mut x) = (0.0, m::X0);
    for k in 0..100 {
        let stop = k as f64 * 0.01 + 0.01;
        while t < stop {
            integ.step(&mut sys, &mut t, &mut x, stop).expect("steps");
        }
    }
    x
}

fn bench(c: &mut Criterion) {
    assert_eq!(fmu_second(), direct_second());
    let mut g = c.benchmark_group("quarter_car 1 s, 100 communication steps");
    g.bench_function("fmi2DoStep", |b| b.iter(fmu_second));
    g.bench_function("runtime directly", |b| b.iter(direct_second));
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
