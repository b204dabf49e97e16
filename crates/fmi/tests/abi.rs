//! The FMI 2.0 entry points of `fmi2.rs` called as a tool calls them, on the quarter car:
//! values against the generated functions, directional derivatives against the
//! generated Jacobians, Co-Simulation steps against the runtime, and every refusal
//! (wrong GUID, out-of-bounds parameter, wrong mode, null pointers) with its message
//! and with the instance unchanged.

use std::ffi::{c_char, c_int, c_void, CStr};
use std::ptr::null_mut;
use std::sync::Mutex;

use symdyn_fmi::config::GUID;
use symdyn_fmi::fmi2::*;
use symdyn_fmi::model as m;
use symdyn_runtime::any::{AnyIntegrator, Method, MethodSpec};
use symdyn_runtime::{Integrator, JacobianSource, ModelSystem};

/// The messages one instance logged: status, the format string it was called with, and
/// the formatted text.
type Log = Mutex<Vec<(Status, String)>>;

extern "C" {
    /// The C-variadic importer logger of `tests/logger.c` (linked by build.rs): it formats
    /// the message with `vsnprintf` and passes the text to [`symdyn_test_record`].
    fn symdyn_test_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: Status,
        category: *const c_char,
        format: *const c_char,
        ...
    );
}

/// Called from C with fixed arguments. It records and never panics (a panic cannot
/// cross `extern "C"`: it would abort the whole test binary instead of failing one
/// test); `fmi2.rs` must pass its message through a plain `%s`, which `messages` checks.
#[no_mangle]
extern "C" fn symdyn_test_record(
    env: *mut c_void,
    status: Status,
    _category: *const c_char,
    format: *const c_char,
    text: *const c_char,
) {
    let log = unsafe { &*(env as *const Log) };
    let format = unsafe { CStr::from_ptr(format) }.to_string_lossy();
    let text = unsafe { CStr::from_ptr(text) }.to_string_lossy();
    let entry = if format == "%s" {
        text.into_owned()
    } else {
        format!("<logged with format {format:?}, not \"%s\">: {text}")
    };
    if let Ok(mut log) = log.lock() {
        log.push((status, entry));
    }
}

fn callbacks(log: &Log) -> CallbackFunctions {
    CallbackFunctions {
        logger: Some(symdyn_test_logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    }
}

struct Fmu {
    c: *mut c_void,
    log: Box<Log>,
    _cb: Box<CallbackFunctions>,
}

impl Fmu {
    fn new(kind: c_int) -> Fmu {
        let log = Box::new(Mutex::new(Vec::new()));
        let cb = Box::new(callbacks(&log));
        let guid = std::ffi::CString::new(GUID).expect("no NUL");
        let c = unsafe {
            fmi2Instantiate(
                c"qc".as_ptr(),
                kind,
                guid.as_ptr(),
                c"".as_ptr(),
                &*cb,
                0,
                0,
            )
        };
        assert!(!c.is_null());
        Fmu { c, log, _cb: cb }
    }

    /// Instantiated, initialised with `set`, ready to run.
    fn ready(kind: c_int, set: &[(usize, f64)]) -> Fmu {
        let f = Fmu::new(kind);
        unsafe {
            assert_eq!(fmi2SetupExperiment(f.c, 1, 1e-9, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(f.c), OK);
            for &(vr, v) in set {
                assert_eq!(f.set(&[vr], &[v]), OK);
            }
            assert_eq!(fmi2ExitInitializationMode(f.c), OK);
        }
        f
    }

    fn set(&self, vr: &[usize], v: &[f64]) -> Status {
        let vr: Vec<u32> = vr.iter().map(|&k| k as u32).collect();
        unsafe { fmi2SetReal(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }

    fn get(&self, vr: &[usize]) -> Vec<f64> {
        let vr: Vec<u32> = vr.iter().map(|&k| k as u32).collect();
        let mut v = vec![f64::NAN; vr.len()];
        let s = unsafe { fmi2GetReal(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        assert_eq!(s, OK, "{:?}", self.messages());
        v
    }

    fn messages(&self) -> Vec<String> {
        let messages: Vec<String> = self
            .log
            .lock()
            .expect("log")
            .iter()
            .map(|m| m.1.clone())
            .collect();
        for m in &messages {
            assert!(!m.starts_with("<logged with format"), "{m}");
        }
        messages
    }

    fn last_error(&self) -> String {
        let (s, m) = self
            .log
            .lock()
            .expect("log")
            .last()
            .cloned()
            .expect("a message");
        assert_eq!(s, ERROR, "{m}");
        assert!(!m.starts_with("<logged with format"), "{m}");
        m
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

const X: usize = Layout::STATE;
const U: usize = Layout::INPUT;
const DX: usize = Layout::DERIVATIVE;
const Y: usize = Layout::OUTPUT;

fn all(start: usize, n: usize) -> Vec<usize> {
    (start..start + n).collect()
}

#[test]
fn values_are_the_generated_functions() {
    let x = [0.01, -0.2, 0.003, 0.4];
    let set: Vec<(usize, f64)> = x.iter().enumerate().map(|(i, v)| (X + i, *v)).collect();
    let f = Fmu::ready(MODEL_EXCHANGE, &set);
    assert_eq!(f.set(&[U], &[0.02]), OK);
    unsafe {
        assert_eq!(fmi2SetTime(f.c, 0.5), OK);
    }
    let p = m::Params::DEFAULT;
    let (mut dx, mut y) = ([0.0; m::N_STATES], [0.0; m::N_OUTPUTS]);
    m::rhs(0.5, &x, &[0.02], &p, &mut dx);
    m::outputs(0.5, &x, &[0.02], &p, &mut y);
    assert_eq!(f.get(&all(DX, m::N_STATES)), dx);
    assert_eq!(f.get(&all(Y, m::N_OUTPUTS)), y);
    let mut got = [0.0; m::N_STATES];
    unsafe {
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), OK);
        assert_eq!(fmi2GetDerivatives(f.c, got.as_mut_ptr(), m::N_STATES), OK);
    }
    assert_eq!(got, dx);
    // Parameters read back in PARAM_NAMES order.
    assert_eq!(f.get(&all(Layout::PARAM, m::N_PARAMS)), m::PARAM_DEFAULTS);
}

#[test]
fn directional_derivatives_are_the_generated_jacobians() {
    let f = Fmu::ready(MODEL_EXCHANGE, &[(X, 0.01), (X + 1, 0.3), (U, 0.05)]);
    let (x, u, p) = ([0.01, 0.3, 0.0, 0.0], [0.05], m::Params::DEFAULT);
    let mut a = [[0.0; m::N_STATES]; m::N_STATES];
    let mut b = [[0.0; m::N_INPUTS]; m::N_STATES];
    let mut c = [[0.0; m::N_STATES]; m::N_OUTPUTS];
    let mut d = [[0.0; m::N_INPUTS]; m::N_OUTPUTS];
    m::jacobian(0.0, &x, &u, &p, &mut a);
    m::input_jacobian(0.0, &x, &u, &p, &mut b);
    m::output_jacobian(0.0, &x, &u, &p, &mut c);
    m::output_input_jacobian(0.0, &x, &u, &p, &mut d);
    let unknown: Vec<u32> = all(DX, m::N_STATES)
        .into_iter()
        .chain(all(Y, m::N_OUTPUTS))
        .map(|k| k as u32)
        .collect();
    let knowns: Vec<usize> = all(X, m::N_STATES)
        .into_iter()
        .chain(all(U, m::N_INPUTS))
        .collect();
    for (col, &k) in knowns.iter().enumerate() {
        let mut out = vec![0.0; unknown.len()];
        let s = unsafe {
            fmi2GetDirectionalDerivative(
                f.c,
                unknown.as_ptr(),
                unknown.len(),
                [k as u32].as_ptr(),
                1,
                [1.0].as_ptr(),
                out.as_mut_ptr(),
            )
        };
        assert_eq!(s, OK);
        for (row, v) in out.iter().enumerate() {
            let want = match (row < m::N_STATES, col < m::N_STATES) {
                (true, true) => a[row][col],
                (true, false) => b[row][col - m::N_STATES],
                (false, true) => c[row - m::N_STATES][col],
                (false, false) => d[row - m::N_STATES][col - m::N_STATES],
            };
            assert_eq!(*v, want, "row {row}, column {col}");
        }
    }
    // A seed combines columns: J·(1, 2) over (x0, u0).
    let mut out = [0.0; 1];
    unsafe {
        fmi2GetDirectionalDerivative(
            f.c,
            [DX as u32 + 1].as_ptr(),
            1,
            [X as u32, U as u32].as_ptr(),
            2,
            [1.0, 2.0].as_ptr(),
            out.as_mut_ptr(),
        );
    }
    assert_eq!(out[0], a[1][0] + 2.0 * b[1][0]);
}

#[test]
fn a_co_simulation_step_is_the_runtime_integration() {
    let f = Fmu::ready(CO_SIMULATION, &[]);
    assert_eq!(f.set(&[U], &[0.05]), OK);
    let h = 0.01;
    for k in 0..100 {
        let s = unsafe { fmi2DoStep(f.c, k as f64 * h, h, 1) };
        assert_eq!(s, OK, "{:?}", f.messages());
    }
    // The same method over the same stops, driven directly.
    let spec = MethodSpec {
        method: Method::Rosenbrock,
        dt: None,
        rtol: 1e-9,
        atol: 1e-9_f64.min(Method::Rosenbrock.default_tolerances().1),
        jacobian: JacobianSource::Analytic,
    };
    let mut integ = AnyIntegrator::<4>::new(&spec).expect("valid");
    let mut sys = ModelSystem::new(m::rhs, m::Params::DEFAULT, |_t: f64, _x: &[f64; 4]| [0.05])
        .with_jacobian(m::jacobian);
    let (mut t, mut x) = (0.0, m::X0);
    for k in 0..100 {
        // fmi2DoStep's end, t + h, rounded as it is there.
        let stop = k as f64 * h + h;
        while t < stop {
            integ.step(&mut sys, &mut t, &mut x, stop).expect("steps");
        }
    }
    assert_eq!(f.get(&all(X, 4)), x);
    let mut last = 0.0;
    unsafe { fmi2GetRealStatus(f.c, 2, &mut last) };
    assert!((last - 1.0).abs() < 1e-12);
    // Settling on the road: z_s tends to z_r, and is well on its way after 1 s.
    assert!((x[0] - 0.05).abs() < 0.02, "{x:?}");
}

#[test]
fn refusals_name_the_reason_and_change_nothing() {
    // A GUID from another export.
    let log: Log = Mutex::new(Vec::new());
    let cb = callbacks(&log);
    let c = unsafe {
        fmi2Instantiate(
            c"x".as_ptr(),
            MODEL_EXCHANGE,
            c"{other}".as_ptr(),
            c"".as_ptr(),
            &cb,
            0,
            0,
        )
    };
    assert!(c.is_null());
    assert!(log.lock().expect("log")[0]
        .1
        .contains("GUID {other} does not match"));

    let f = Fmu::ready(CO_SIMULATION, &[]);
    let before = f.get(&all(0, Layout::REALS - m::N_STATES - m::N_OUTPUTS));
    // m_s in (0, inf): 0 is refused, with the parameter's name and bounds, and a batch
    // with one bad value changes none of the values.
    assert_eq!(f.set(&[U, Layout::PARAM], &[0.3, 0.0]), ERROR);
    assert!(f
        .last_error()
        .contains("parameter `m_s` = 0 is outside its bounds (0, inf)"));
    assert_eq!(f.get(&all(0, before.len())), before);
    // Calculated variables, unknown references, wrong kind and mode, bad steps.
    assert_eq!(f.set(&[Y], &[1.0]), ERROR);
    assert!(f.last_error().contains("`a_s` is calculated"));
    assert_eq!(f.set(&[Layout::REALS + 3], &[1.0]), ERROR);
    assert!(f.last_error().contains("unknown value reference"));
    let mut dx = [0.0; 4];
    assert_eq!(
        unsafe { fmi2GetDerivatives(f.c, dx.as_mut_ptr(), 4) },
        ERROR
    );
    assert!(f.last_error().contains("Model Exchange function"));
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.5, 0.1, 1) }, ERROR);
    assert!(f
        .last_error()
        .contains("from t = 0.5 but the instance is at t = 0"));
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.0, -0.1, 1) }, ERROR);
    assert_eq!(unsafe { fmi2EnterInitializationMode(f.c) }, ERROR);
    assert!(f.last_error().contains("not allowed in StepComplete mode"));
    assert_eq!(
        unsafe { fmi2GetReal(f.c, null_mut(), 2, null_mut()) },
        ERROR
    );
    assert_eq!(
        unsafe { fmi2GetReal(null_mut(), null_mut(), 0, null_mut()) },
        ERROR
    );
    assert_eq!(
        unsafe { fmi2GetInteger(f.c, [0u32].as_ptr(), 1, [0].as_mut_ptr()) },
        ERROR
    );
    // Still usable afterwards.
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.0, 0.1, 1) }, OK);

    // An integration that fails (a stiff tyre with a huge mass ratio and an explicit
    // method would; here a non-finite input) leaves the instance where it was.
    let at = f.get(&all(X, 4));
    assert_eq!(f.set(&[U], &[f64::INFINITY]), OK);
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.1, 0.1, 1) }, ERROR);
    assert!(
        f.last_error().contains("fmi2DoStep: at t = "),
        "{:?}",
        f.messages()
    );
    assert_eq!(f.get(&all(X, 4)), at);
    let mut t = 0.0;
    unsafe { fmi2GetRealStatus(f.c, 2, &mut t) };
    assert_eq!(t, 0.1);
}

#[test]
fn saved_states_restore_and_survive_serialization() {
    let f = Fmu::ready(CO_SIMULATION, &[]);
    assert_eq!(f.set(&[U], &[0.05]), OK);
    unsafe { assert_eq!(fmi2DoStep(f.c, 0.0, 0.2, 1), OK) };
    let mut saved: *mut c_void = null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(f.c, &mut saved), OK) };
    let at = f.get(&all(X, 4));
    unsafe { assert_eq!(fmi2DoStep(f.c, 0.2, 0.3, 1), OK) };
    let later = f.get(&all(X, 4));
    assert_ne!(later, at);
    unsafe { assert_eq!(fmi2SetFMUstate(f.c, saved), OK) };
    assert_eq!(f.get(&all(X, 4)), at);
    // Serialized and back, into a second instance.
    let mut size = 0;
    unsafe { assert_eq!(fmi2SerializedFMUstateSize(f.c, saved, &mut size), OK) };
    let mut bytes = vec![0u8; size];
    unsafe {
        assert_eq!(
            fmi2SerializeFMUstate(f.c, saved, bytes.as_mut_ptr(), size),
            OK
        )
    };
    let g = Fmu::ready(CO_SIMULATION, &[]);
    let mut state: *mut c_void = null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bytes.as_ptr(), size, &mut state),
            OK
        );
        assert_eq!(fmi2SetFMUstate(g.c, state), OK);
    }
    assert_eq!(g.get(&all(X, 4)), at);
    assert_eq!(g.get(&[U]), [0.05]);
    // Truncated bytes are refused.
    let mut other: *mut c_void = null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bytes.as_ptr(), size - 1, &mut other),
            ERROR
        );
        assert_eq!(fmi2FreeFMUstate(g.c, &mut state), OK);
        assert_eq!(fmi2FreeFMUstate(f.c, &mut saved), OK);
    }
    assert!(saved.is_null() && other.is_null());
}

/// A failed instance (what a panic leaves) refuses everything but freeing and reset: no
/// state saved from it, no saved state restored over the failure, no serialization,
/// no directional derivative; a state saved before the failure cannot undo it.
#[test]
fn a_failed_instance_refuses_state_calls_and_cannot_be_restored() {
    let f = Fmu::ready(CO_SIMULATION, &[]);
    unsafe { assert_eq!(fmi2DoStep(f.c, 0.0, 0.1, 1), OK) };
    let mut before: *mut c_void = null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(f.c, &mut before), OK) };
    let mut size = 0;
    unsafe { assert_eq!(fmi2SerializedFMUstateSize(f.c, before, &mut size), OK) };
    let mut bytes = vec![0u8; size];
    unsafe {
        assert_eq!(
            fmi2SerializeFMUstate(f.c, before, bytes.as_mut_ptr(), size),
            OK
        );
        fail_for_tests(f.c);
    }
    let status = |s: Status, what: &str| {
        assert_eq!(s, ERROR, "{what} on a failed instance");
        assert!(
            f.last_error().contains("failed earlier"),
            "{what}: {:?}",
            f.messages()
        );
    };
    let mut saved: *mut c_void = null_mut();
    let mut other: *mut c_void = null_mut();
    let (mut n, mut dv) = (0usize, [0.0]);
    unsafe {
        status(fmi2GetFMUstate(f.c, &mut saved), "fmi2GetFMUstate");
        status(fmi2SetFMUstate(f.c, before), "fmi2SetFMUstate");
        status(
            fmi2SerializedFMUstateSize(f.c, before, &mut n),
            "fmi2SerializedFMUstateSize",
        );
        status(
            fmi2SerializeFMUstate(f.c, before, bytes.as_mut_ptr(), size),
            "fmi2SerializeFMUstate",
        );
        status(
            fmi2DeSerializeFMUstate(f.c, bytes.as_ptr(), size, &mut other),
            "fmi2DeSerializeFMUstate",
        );
        let (dx, x) = ([DX as u32], [X as u32]);
        status(
            fmi2GetDirectionalDerivative(
                f.c,
                dx.as_ptr(),
                1,
                x.as_ptr(),
                1,
                [1.0].as_ptr(),
                dv.as_mut_ptr(),
            ),
            "fmi2GetDirectionalDerivative",
        );
        status(fmi2DoStep(f.c, 0.1, 0.1, 1), "fmi2DoStep");
        // Still failed: the restore above did not take.
        let mut s = OK;
        assert_eq!(fmi2GetStatus(f.c, 0, &mut s), OK);
        assert_eq!(s, FATAL);
        assert!(saved.is_null() && other.is_null() && n == 0);
        // Reset is the way back.
        assert_eq!(fmi2Reset(f.c), OK);
        assert_eq!(fmi2FreeFMUstate(f.c, &mut before), OK);
    }
}

#[test]
fn instances_are_independent_across_threads() {
    // Two roads, two instances, two threads: each ends where it would alone.
    let run = |z_r: f64| {
        let f = Fmu::ready(CO_SIMULATION, &[]);
        assert_eq!(f.set(&[U], &[z_r]), OK);
        for k in 0..50 {
            assert_eq!(unsafe { fmi2DoStep(f.c, k as f64 * 0.02, 0.02, 1) }, OK);
        }
        f.get(&all(X, 4))
    };
    let alone = (run(0.01), run(0.04));
    let together = std::thread::scope(|s| {
        let a = s.spawn(|| run(0.01));
        let b = s.spawn(|| run(0.04));
        (a.join().expect("thread"), b.join().expect("thread"))
    });
    assert_eq!(alone, together);
    assert_ne!(alone.0, alone.1);
}

/// The Model Exchange calls refuse a failed instance as the Co-Simulation ones do, and a
/// call in a mode FMI 2.0's state machine forbids; each refusal leaves the state as it was.
#[test]
fn model_exchange_calls_refuse_a_failed_instance_and_a_forbidden_mode() {
    let mut x = [0.0; m::N_STATES];
    let mut dx = [0.0; m::N_STATES];
    let mut z = [0.0; 0];
    // Before initialization: no time, no states to set, no derivatives yet.
    let f = Fmu::new(MODEL_EXCHANGE);
    unsafe {
        assert_eq!(fmi2SetTime(f.c, 1.0), ERROR);
        assert!(f
            .last_error()
            .contains("fmi2SetTime is not allowed in Instantiated"));
        assert_eq!(fmi2GetDerivatives(f.c, dx.as_mut_ptr(), dx.len()), ERROR);
        assert_eq!(fmi2GetContinuousStates(f.c, x.as_mut_ptr(), x.len()), ERROR);
        assert_eq!(fmi2GetEventIndicators(f.c, z.as_mut_ptr(), 0), ERROR);
        // The nominals may be read at once.
        assert_eq!(
            fmi2GetNominalsOfContinuousStates(f.c, x.as_mut_ptr(), x.len()),
            OK
        );
    }
    drop(f);
    // In event mode the states are read, not set.
    let f = Fmu::ready(MODEL_EXCHANGE, &[(X, 0.01)]);
    unsafe {
        assert_eq!(fmi2GetContinuousStates(f.c, x.as_mut_ptr(), x.len()), OK);
        assert_eq!(x[0], 0.01);
        let moved = [0.5; m::N_STATES];
        assert_eq!(
            fmi2SetContinuousStates(f.c, moved.as_ptr(), moved.len()),
            ERROR
        );
        assert!(f.last_error().contains("not allowed in Event mode"));
        assert_eq!(fmi2GetContinuousStates(f.c, x.as_mut_ptr(), x.len()), OK);
        assert_eq!(x[0], 0.01, "a refused call changes nothing");
        assert_eq!(fmi2SetTime(f.c, 0.0), OK);
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), OK);
        assert_eq!(
            fmi2SetContinuousStates(f.c, moved.as_ptr(), moved.len()),
            OK
        );
        assert_eq!(fmi2GetDerivatives(f.c, dx.as_mut_ptr(), dx.len()), OK);
        fail_for_tests(f.c);
    }
    let refused = |s: Status, what: &str| {
        assert_eq!(s, ERROR, "{what} on a failed instance");
        assert!(
            f.last_error().contains("failed earlier"),
            "{what}: {:?}",
            f.messages()
        );
    };
    unsafe {
        refused(fmi2SetTime(f.c, 0.1), "fmi2SetTime");
        let xs = [0.25; m::N_STATES];
        refused(
            fmi2SetContinuousStates(f.c, xs.as_ptr(), xs.len()),
            "fmi2SetContinuousStates",
        );
        refused(
            fmi2GetDerivatives(f.c, dx.as_mut_ptr(), dx.len()),
            "fmi2GetDerivatives",
        );
        refused(
            fmi2GetContinuousStates(f.c, x.as_mut_ptr(), x.len()),
            "fmi2GetContinuousStates",
        );
        refused(
            fmi2GetNominalsOfContinuousStates(f.c, x.as_mut_ptr(), x.len()),
            "fmi2GetNominalsOfContinuousStates",
        );
        refused(
            fmi2GetEventIndicators(f.c, z.as_mut_ptr(), 0),
            "fmi2GetEventIndicators",
        );
        assert_eq!(fmi2Reset(f.c), OK);
    }
}

/// One array passed as both dvKnown and dvUnknown (importers do this to save a buffer)
/// gives the product J·dv, read before it is overwritten.
#[test]
fn a_directional_derivative_in_place_is_the_product() {
    let f = Fmu::ready(MODEL_EXCHANGE, &[(X, 0.01), (X + 1, 0.3), (U, 0.05)]);
    let (x, u, p) = ([0.01, 0.3, 0.0, 0.0], [0.05], m::Params::DEFAULT);
    let mut a = [[0.0; m::N_STATES]; m::N_STATES];
    m::jacobian(0.0, &x, &u, &p, &mut a);
    let unknown: Vec<u32> = all(DX, 2).into_iter().map(|k| k as u32).collect();
    let known: Vec<u32> = all(X, 2).into_iter().map(|k| k as u32).collect();
    let mut v = [1.0, 2.0];
    let s = unsafe {
        fmi2GetDirectionalDerivative(
            f.c,
            unknown.as_ptr(),
            2,
            known.as_ptr(),
            2,
            v.as_ptr(),
            v.as_mut_ptr(),
        )
    };
    assert_eq!(s, OK);
    assert_eq!(v[0], a[0][0] + 2.0 * a[0][1]);
    assert_eq!(v[1], a[1][0] + 2.0 * a[1][1]);
}
