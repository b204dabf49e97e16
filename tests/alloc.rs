//! After an integrator is built, stepping allocates nothing: a counting global allocator
//! over 10 000 steps of every method.

use std::alloc::{GlobalAlloc, Layout, System as Sys};
use std::cell::Cell;

use symdyn::models::{quarter_car as qc, van_der_pol as vdp};
use symdyn::runtime::{
    generated_system, BackwardEuler, Dopri5, Euler, Integrator, JacobianSource, Radau5, Rk4,
    Rosenbrock, Sdirk2, System, Tolerances,
};

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { Sys.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { Sys.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { Sys.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_over_steps<const N: usize, I: Integrator<N>, S: System<N>>(
    mut integ: I,
    sys: &mut S,
    x0: [f64; N],
) -> u64 {
    let mut x = x0;
    let mut t = 0.0;
    integ.step(sys, &mut t, &mut x, 1e9).unwrap();
    let before = ALLOCS.with(Cell::get);
    for _ in 0..10_000 {
        integ.step(sys, &mut t, &mut x, 1e9).unwrap();
    }
    ALLOCS.with(Cell::get) - before
}

macro_rules! check_all {
    ($sys:expr, $x0:expr, $h:expr) => {{
        let js = JacobianSource::Analytic;
        let tol = Tolerances::uniform(1e-6, 1e-9);
        let counts = [
            (
                "euler",
                allocations_over_steps(Euler::new($h), &mut $sys, $x0),
            ),
            (
                "rk4",
                allocations_over_steps(Rk4::with_step($h), &mut $sys, $x0),
            ),
            (
                "dopri5",
                allocations_over_steps(Dopri5::new(tol), &mut $sys, $x0),
            ),
            (
                "backward-euler",
                allocations_over_steps(BackwardEuler::new($h, js), &mut $sys, $x0),
            ),
            (
                "backward-euler fd",
                allocations_over_steps(
                    BackwardEuler::new($h, JacobianSource::FiniteDifference),
                    &mut $sys,
                    $x0,
                ),
            ),
            (
                "sdirk2",
                allocations_over_steps(Sdirk2::new(tol, js), &mut $sys, $x0),
            ),
            (
                "rosenbrock",
                allocations_over_steps(Rosenbrock::new(tol, js), &mut $sys, $x0),
            ),
            (
                "radau5",
                allocations_over_steps(Radau5::new(tol, js), &mut $sys, $x0),
            ),
        ];
        for (name, n) in counts {
            assert_eq!(n, 0, "{name} allocated {n} times in 10 000 steps");
        }
    }};
}

#[test]
fn no_method_allocates_while_stepping() {
    // The counter sees allocations of this thread.
    let before = ALLOCS.with(Cell::get);
    std::hint::black_box(vec![1u8; 16]);
    assert!(ALLOCS.with(Cell::get) > before);
    let mut q = generated_system!(qc, qc::Params::default(), |t, _| [0.01 * (t * 3.0).sin()]);
    check_all!(q, qc::X0, 1e-3);
    let mut v = generated_system!(vdp, vdp::Params::default(), |_, _| []);
    check_all!(v, vdp::X0, 1e-3);
}

/// The NMPC's real-time iteration (stage bounds, preparation, feedback, shift) allocates
/// nothing after the controller is made.
#[test]
fn the_nmpc_iteration_allocates_nothing() {
    use symdyn::nmpc::{controller, set_stages, CarFigures, NU, NX};
    let cfg = symdyn::scenario::NmpcCfg::default();
    let course = symdyn::control::Course::new(&symdyn::scenario::LaneChange {
        start: 20.0,
        vehicle_width: 1.75,
        offset: None,
        standard: symdyn::scenario::Standard::Iso3888_1,
    });
    let car = CarFigures {
        mu: 1.0,
        ..CarFigures::default()
    };
    let mut mpc = controller(&cfg, car, 25.0);
    let mut x0 = [0.0; NX];
    x0[symdyn::models::path_single_track::state::v_x] = 25.0;
    mpc.initialize(&x0, &[0.0; NU]).unwrap();
    let before = ALLOCS.with(Cell::get);
    for k in 0..50 {
        set_stages(&mut mpc, &cfg, &course, &car);
        mpc.prepare().unwrap();
        mpc.feedback(&x0).unwrap();
        // The plant a little off the plan, as a real one is.
        x0 = mpc.states()[1];
        x0[symdyn::models::path_single_track::state::e_y] += 0.01 * (k % 3) as f64;
        mpc.shift();
    }
    assert_eq!(ALLOCS.with(Cell::get) - before, 0);
}
