//! symdyn's generated UW-SBEL cars beside their hand-written C++ (the peer of issue 33):
//! the same manoeuvre from rest to the end of their driver file, their half-implicit
//! Euler at 1 ms on both sides; criterion's time per run over the steps is the time per
//! step. Both sides read their driver inputs by interpolation in the file each step, and
//! apply the shift logic; ours also records the trace at 100 Hz.
//!
//! Their code is not in this repository. With a copy (`fetch` or `git clone` of
//! uwsbel/low-fidelity-dynamic-models), `SYMDYN_LFDM_SRC=PATH/wheeled_vehicle_models
//! cargo bench -p symdyn-peers --bench lfdm` builds theirs (build.rs) and times both;
//! without one, only symdyn's side.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use symdyn::lfdm::{self, Scenario};

const MANOEUVRE: &str = "st3_right";

fn scenario(file: &str) -> Scenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut sc = Scenario::load(&root.join(file)).expect("the scenario loads");
    sc.inputs = root
        .join(format!("assets/lfdm/inputs/{MANOEUVRE}.txt"))
        .display()
        .to_string();
    sc
}

fn bench(c: &mut Criterion) {
    for (file, dof, car) in [
        ("scenarios/lfdm/sedan18.toml", 18, "Sedan"),
        ("scenarios/lfdm/hmmwv18.toml", 18, "HMMWV"),
        ("scenarios/lfdm/sedan24.toml", 24, "Sedan"),
        ("scenarios/lfdm/hmmwv24.toml", 24, "HMMWV"),
    ] {
        let sc = scenario(file);
        let steps = lfdm::run(&sc).expect("the scenario runs").steps;
        let mut g = c.benchmark_group(format!("lfdm/{}", sc.model.name()));
        // Elements are steps: criterion's throughput reads as steps per second.
        g.throughput(Throughput::Elements(steps));
        g.sample_size(20);
        g.bench_function("symdyn", |b| {
            b.iter(|| black_box(lfdm::run(black_box(&sc)).expect("runs").rows.len()))
        });
        #[cfg(lfdm)]
        {
            let mut peer = symdyn_peers::lfdm_peer::Peer::new(dof, car, &sc.inputs);
            let ours = lfdm::run(&sc).expect("runs");
            let u = ours
                .column("vx")
                .expect("vx")
                .last()
                .copied()
                .unwrap_or(0.0);
            let theirs_u = peer.solve();
            assert!(
                (u - theirs_u).abs() <= 1e-3 * theirs_u.abs().max(1.0),
                "{}: the two end at vx {u} and {theirs_u}: not the same run",
                sc.model.name()
            );
            g.bench_function("uw-sbel", |b| b.iter(|| black_box(peer.solve())));
        }
        #[cfg(not(lfdm))]
        {
            let _ = (dof, car);
        }
        g.finish();
    }
    #[cfg(not(lfdm))]
    eprintln!(
        "lfdm: no copy of their C++, so only symdyn's side was timed: set SYMDYN_LFDM_SRC to the \
         wheeled_vehicle_models folder of uwsbel/low-fidelity-dynamic-models (MIT) to build and time theirs"
    );
}

// No plots: criterion's plotters would need a font registered (the root crate's job; a
// fresh machine has none and the report panicked with FontUnavailable after the first
// benchmark), as in peers.rs.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
