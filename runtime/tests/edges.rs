//! The edges of the stepping contract: no time to cover, unordered output times and
//! events, tolerances that are not positive, and a minimum step that must grow with |t|.
//! Before these were handled, the first hung the implicit methods (h = 0, 1/h = inf, a
//! refused LU, h halved and still 0), so every check runs on a thread with a deadline.

use std::sync::mpsc;
use std::time::Duration;

use symdyn_runtime::{
    simulate, BackwardEuler, Dopri5, Euler, FnSystem, Integrator, JacobianSource, Output, Radau5,
    Rk4, Rosenbrock, Sdirk2, SimError, Tolerances,
};

/// Runs `f` on its own thread and fails the test if it takes longer than 20 s (a hang).
fn within_deadline<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(20))
        .unwrap_or_else(|_| panic!("{what}: no answer within 20 s (a hang)"))
}

/// `x' = -x`, `y' = -2 y`: smooth, so any failure is the integrator's.
fn decay(_t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
    dx[0] = -x[0];
    dx[1] = -2.0 * x[1];
}

fn tol() -> Tolerances<2> {
    Tolerances::uniform(1e-6, 1e-9)
}

/// One step of an integrator from `(t0, [1, 0.5])` towards `t_stop`.
type Stepper = Box<dyn FnMut(f64, f64) -> StepOutcome + Send>;

/// Every method, adaptive and fixed-step, by name.
fn every_integrator() -> Vec<(&'static str, Stepper)> {
    fn probe<I: Integrator<2> + Send + 'static>(mut integ: I) -> Stepper {
        Box::new(move |t0, t_stop| {
            let mut sys = FnSystem(decay);
            let mut t = t0;
            let mut x = [1.0, 0.5];
            let r = integ.step(&mut sys, &mut t, &mut x, t_stop);
            StepOutcome {
                result: r,
                t,
                x,
                steps: integ.stats().steps,
            }
        })
    }
    let fd = JacobianSource::FiniteDifference;
    vec![
        ("euler", probe(Euler::new(0.01))),
        ("rk4", probe(Rk4::with_step(0.01))),
        ("dopri5", probe(Dopri5::new(tol()))),
        ("backward-euler", probe(BackwardEuler::new(0.01, fd))),
        ("sdirk2", probe(Sdirk2::new(tol(), fd))),
        ("sdirk2 fixed", probe(Sdirk2::fixed(0.01, fd))),
        ("rosenbrock", probe(Rosenbrock::new(tol(), fd))),
        ("rosenbrock fixed", probe(Rosenbrock::fixed(0.01, fd))),
        ("radau5", probe(Radau5::new(tol(), fd))),
        ("radau5 fixed", probe(Radau5::fixed(0.01, fd))),
    ]
}

struct StepOutcome {
    result: Result<(), SimError>,
    t: f64,
    x: [f64; 2],
    steps: u64,
}

#[test]
fn a_step_with_no_time_to_cover_returns_at_once_and_changes_nothing() {
    for (name, mut step) in every_integrator() {
        let outcomes = within_deadline(name, move || {
            [(1.0, 1.0), (1.0, 0.5), (1.0, f64::NAN)].map(|(t0, t_stop)| step(t0, t_stop))
        });
        for (o, t_stop) in outcomes.iter().zip([1.0, 0.5, f64::NAN]) {
            assert_eq!(o.result, Ok(()), "{name}, t_stop {t_stop}");
            assert_eq!(
                (o.t, o.x, o.steps),
                (1.0, [1.0, 0.5], 0),
                "{name}, t_stop {t_stop}"
            );
        }
    }
}

#[test]
fn a_step_towards_a_later_stop_still_lands_on_it() {
    let adaptive = ["dopri5", "sdirk2", "rosenbrock", "radau5"];
    for (name, mut step) in every_integrator() {
        // One accepted step, never past the stop; a fixed step of 0.01 is cut to land on
        // it, an adaptive one may stop short.
        let o = within_deadline(name, move || step(0.0, 0.005));
        assert_eq!(o.result, Ok(()), "{name}");
        assert_eq!(o.steps, 1, "{name}");
        if adaptive.contains(&name) {
            assert!(o.t > 0.0 && o.t <= 0.005, "{name}: t = {}", o.t);
        } else {
            assert_eq!(o.t, 0.005, "{name}");
        }
        assert!(
            (o.x[0] - (-o.t).exp()).abs() < 2e-5,
            "{name}: {:?} at t = {}",
            o.x,
            o.t
        );
    }
}

#[test]
fn simulate_refuses_output_times_and_events_that_do_not_increase() {
    let cases: [(&[f64], &[f64], SimError); 4] = [
        (
            &[0.5, 0.5, 1.0],
            &[],
            SimError::Unordered {
                what: "output time",
                index: 1,
                t: 0.5,
            },
        ),
        (
            &[0.8, 0.3],
            &[],
            SimError::Unordered {
                what: "output time",
                index: 1,
                t: 0.3,
            },
        ),
        (
            &[0.5],
            &[0.7, 0.2],
            SimError::Unordered {
                what: "event",
                index: 1,
                t: 0.2,
            },
        ),
        (
            &[],
            &[f64::INFINITY],
            SimError::Unordered {
                what: "event",
                index: 0,
                t: f64::INFINITY,
            },
        ),
    ];
    for (times, events, want) in cases {
        let (times, events) = (times.to_vec(), events.to_vec());
        let got = within_deadline("simulate", move || {
            let mut integ = Radau5::new(tol(), JacobianSource::FiniteDifference);
            let mut x = [1.0, 0.5];
            simulate(
                &mut integ,
                &mut FnSystem(decay),
                0.0,
                &mut x,
                1.0,
                Output::Times(&times),
                &events,
                10_000,
                |_, _| {},
            )
        });
        assert_eq!(got, Err(want.clone()), "{want}");
        assert!(want.to_string().contains("strictly increasing"), "{want}");
    }
}

#[test]
fn tolerances_that_are_not_positive_are_an_error_in_every_adaptive_method() {
    let fd = JacobianSource::FiniteDifference;
    for (rtol, atol) in [(1e-6, 0.0), (0.0, 1e-9), (-1e-6, 1e-9), (1e-6, f64::NAN)] {
        let bad = Tolerances::uniform(rtol, atol);
        assert!(bad.validate().is_err());
        let want = Err(SimError::BadTolerance {
            state: 0,
            rtol,
            atol,
        });
        let mut probes = [
            ("dopri5", {
                let mut i = Dopri5::new(bad);
                run_once(move |s, t, x| i.step(s, t, x, 1.0))
            }),
            ("sdirk2", {
                let mut i = Sdirk2::new(bad, fd);
                run_once(move |s, t, x| i.step(s, t, x, 1.0))
            }),
            ("rosenbrock", {
                let mut i = Rosenbrock::new(bad, fd);
                run_once(move |s, t, x| i.step(s, t, x, 1.0))
            }),
            ("radau5", {
                let mut i = Radau5::new(bad, fd);
                run_once(move |s, t, x| i.step(s, t, x, 1.0))
            }),
            ("rk4 monitored", {
                let mut i = Rk4::with_step(0.1).monitored(bad);
                run_once(move |s, t, x| i.step(s, t, x, 1.0))
            }),
        ];
        for (name, probe) in probes.iter_mut() {
            let (r, x) = within_deadline(name, probe.take().expect("once"));
            // A NaN tolerance compares unequal to itself; the variant and state say enough.
            match (&r, &want) {
                (Err(SimError::BadTolerance { state: 0, .. }), _) if atol.is_nan() => {}
                _ => assert_eq!(r, want, "{name}"),
            }
            assert_eq!(x, [0.0, 0.0], "{name}: the state is untouched");
        }
    }
}

type Probe = Option<Box<dyn FnOnce() -> (Result<(), SimError>, [f64; 2]) + Send>>;

/// One step from a zero state (where a zero atol makes the error norm 0/0).
fn run_once(
    mut f: impl FnMut(
            &mut FnSystem<fn(f64, &[f64; 2], &mut [f64; 2])>,
            &mut f64,
            &mut [f64; 2],
        ) -> Result<(), SimError>
        + Send
        + 'static,
) -> Probe {
    Some(Box::new(move || {
        let mut sys = FnSystem(decay as fn(f64, &[f64; 2], &mut [f64; 2]));
        let (mut t, mut x) = (0.0, [0.0, 0.0]);
        let r = f(&mut sys, &mut t, &mut x);
        (r, x)
    }))
}

/// `x' = -1e13 x` from t = 1e6: explicit stability needs h < 3e-13, far below the spacing
/// of doubles near 1e6 (1.2e-10), so t cannot move. An absolute minimum step (1e-14) let
/// Dopri5 spin until the step limit; relative to |t| it stops at once and says why.
#[test]
fn dopri5_gives_up_with_step_too_small_when_t_cannot_move() {
    let got = within_deadline("dopri5", || {
        let mut integ = Dopri5::new(Tolerances::uniform(1e-6, 1e-9));
        let mut x = [1.0];
        let mut sys = FnSystem(|_t: f64, x: &[f64; 1], dx: &mut [f64; 1]| dx[0] = -1e13 * x[0]);
        simulate(
            &mut integ,
            &mut sys,
            1e6,
            &mut x,
            1e6 + 1.0,
            Output::EveryStep,
            &[],
            1_000_000,
            |_, _| {},
        )
    });
    assert!(
        matches!(got, Err(SimError::StepTooSmall { t, .. }) if t == 1e6),
        "{got:?}"
    );
}

/// `x' = a x` with `a` chosen so that a fixed step's iteration matrix `I/(hγ) - J` is
/// exactly singular at the first step: the step is an error, and the fixed step is not
/// quietly halved for the rest of the run (it was: every later step then took h/2).
#[test]
fn a_singular_fixed_step_is_an_error_not_a_halved_step() {
    const ROS_GAMMA: f64 = 4.358_665_215_084_59e-1;
    const RADAU_U1: f64 = 3.637_834_252_744_496;
    let h = 0.1;
    let cases: [(&str, f64); 2] = [
        ("rosenbrock fixed", 1.0 / (h * ROS_GAMMA)),
        ("radau5 fixed", RADAU_U1 / h),
    ];
    for (name, a) in cases {
        let got = within_deadline(name, move || {
            struct Linear(f64);
            impl symdyn_runtime::System<1> for Linear {
                fn rhs(&mut self, _t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
                    dx[0] = self.0 * x[0];
                }
                fn jacobian(&mut self, _t: f64, _x: &[f64; 1], jac: &mut [[f64; 1]; 1]) -> bool {
                    jac[0][0] = self.0;
                    true
                }
            }
            let (mut t, mut x) = (0.0, [1.0]);
            let js = JacobianSource::Analytic;
            let r = if name.starts_with("rosenbrock") {
                Rosenbrock::fixed(h, js).step(&mut Linear(a), &mut t, &mut x, 1.0)
            } else {
                Radau5::fixed(h, js).step(&mut Linear(a), &mut t, &mut x, 1.0)
            };
            (r, t, x)
        });
        assert_eq!(
            got,
            (Err(SimError::NewtonFailed { t: 0.0, h }), 0.0, [1.0]),
            "{name}"
        );
    }
}
