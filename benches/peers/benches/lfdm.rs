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

#[cfg(lfdm)]
mod theirs {
    use std::ffi::{c_char, c_void, CString};

    extern "C" {
        fn lfdm18_new(veh: *const c_char, tire: *const c_char, driver: *const c_char, nr: i32) -> *mut c_void;
        fn lfdm18_solve(p: *mut c_void) -> f64;
        fn lfdm18_free(p: *mut c_void);
        fn lfdm24_new(
            veh: *const c_char,
            tire: *const c_char,
            sus: *const c_char,
            driver: *const c_char,
            nr: i32,
        ) -> *mut c_void;
        fn lfdm24_solve(p: *mut c_void) -> f64;
        fn lfdm24_free(p: *mut c_void);
    }

    /// One of their solvers, constructed (JSON read) once.
    pub struct Peer {
        p: *mut c_void,
        dof24: bool,
    }

    fn c(s: &str) -> CString {
        CString::new(s).expect("no NUL in a path")
    }

    impl Peer {
        pub fn new(dof: u32, car: &str, driver: &str) -> Peer {
            let src = include_str!(concat!(env!("OUT_DIR"), "/lfdm_src.txt"));
            let j = format!("{src}/{dof}dof/data/json/{car}/");
            let nr = car == "Sedan";
            let tire = if nr { "tmeasyNr.json" } else { "tmeasy.json" };
            let (veh, tire, sus, drv) = (
                c(&format!("{j}vehicle.json")),
                c(&format!("{j}{tire}")),
                c(&format!("{j}suspension.json")),
                c(driver),
            );
            // SAFETY: NUL-terminated paths that outlive the call; the C++ copies them.
            let p = unsafe {
                if dof == 24 {
                    lfdm24_new(veh.as_ptr(), tire.as_ptr(), sus.as_ptr(), drv.as_ptr(), i32::from(nr))
                } else {
                    lfdm18_new(veh.as_ptr(), tire.as_ptr(), drv.as_ptr(), i32::from(nr))
                }
            };
            Peer { p, dof24: dof == 24 }
        }

        /// Their whole run from rest; the final speed.
        pub fn solve(&mut self) -> f64 {
            // SAFETY: `p` is a live solver of the right kind.
            unsafe {
                if self.dof24 {
                    lfdm24_solve(self.p)
                } else {
                    lfdm18_solve(self.p)
                }
            }
        }
    }

    impl Drop for Peer {
        fn drop(&mut self) {
            // SAFETY: made by the matching `_new`, freed once.
            unsafe {
                if self.dof24 {
                    lfdm24_free(self.p)
                } else {
                    lfdm18_free(self.p)
                }
            }
        }
    }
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
            let mut peer = theirs::Peer::new(dof, car, &sc.inputs);
            let ours = lfdm::run(&sc).expect("runs");
            let u = ours.column("vx").expect("vx").last().copied().unwrap_or(0.0);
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

criterion_group!(benches, bench);
criterion_main!(benches);
