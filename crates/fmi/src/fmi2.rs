//! The FMI 2.0 C interface of one generated model, Model Exchange and Co-Simulation.
//!
//! This file is compiled into every FMU's shared library (`symdyn fmu` copies nothing: the
//! export crate includes it by path) beside `crate::model`, a module with the generated
//! API, and `crate::config` (`GUID`, `CS_METHOD`, `CS_STEP`). It knows nothing of
//! vehicles or of a particular model.
//!
//! Value references are one range of reals, in the order of the ScalarVariables that
//! `symdyn fmu` writes into modelDescription.xml: parameters, inputs, states, state
//! derivatives, outputs ([`Layout`]). The model has no integers, booleans or strings.
//!
//! Every entry point runs inside `catch_unwind`: a panic becomes `fmi2Fatal` through the
//! logger, never an unwind across the C boundary. Instances share nothing, so several
//! can run in one process, on several threads.

// Every FMU uses a different subset of the status codes and helpers.
#![allow(
    non_snake_case,
    dead_code,
    clippy::missing_safety_doc,
    clippy::too_many_arguments
)]

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use symdyn_runtime::any::{AnyIntegrator, MethodSpec};
use symdyn_runtime::{Integrator, JacobianSource, ModelSystem};

use crate::config;
use crate::model as m;

const NX: usize = m::N_STATES;
const NU: usize = m::N_INPUTS;
const NP: usize = m::N_PARAMS;
const NY: usize = m::N_OUTPUTS;

/// `fmi2Status`.
pub type Status = c_int;
/// `fmi2OK`.
pub const OK: Status = 0;
/// `fmi2Warning`.
pub const WARNING: Status = 1;
/// `fmi2Discard`.
pub const DISCARD: Status = 2;
/// `fmi2Error`.
pub const ERROR: Status = 3;
/// `fmi2Fatal`.
pub const FATAL: Status = 4;

/// `fmi2Type`: `fmi2ModelExchange`.
pub const MODEL_EXCHANGE: c_int = 0;
/// `fmi2Type`: `fmi2CoSimulation`.
pub const CO_SIMULATION: c_int = 1;

/// `fmi2Boolean` false.
const FALSE: c_int = 0;

/// Where each kind of variable starts in the value references.
pub struct Layout;

impl Layout {
    /// First parameter.
    pub const PARAM: usize = 0;
    /// First input.
    pub const INPUT: usize = NP;
    /// First state.
    pub const STATE: usize = NP + NU;
    /// First state derivative.
    pub const DERIVATIVE: usize = NP + NU + NX;
    /// First output.
    pub const OUTPUT: usize = NP + NU + 2 * NX;
    /// Number of reals.
    pub const REALS: usize = NP + NU + 2 * NX + NY;
}

/// The variable a value reference names.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Var {
    Param(usize),
    Input(usize),
    State(usize),
    Derivative(usize),
    Output(usize),
}

fn var(vr: u32) -> Option<Var> {
    let v = vr as usize;
    Some(if v < Layout::INPUT {
        Var::Param(v)
    } else if v < Layout::STATE {
        Var::Input(v - Layout::INPUT)
    } else if v < Layout::DERIVATIVE {
        Var::State(v - Layout::STATE)
    } else if v < Layout::OUTPUT {
        Var::Derivative(v - Layout::DERIVATIVE)
    } else if v < Layout::REALS {
        Var::Output(v - Layout::OUTPUT)
    } else {
        return None;
    })
}

fn var_name(v: Var) -> String {
    match v {
        Var::Param(i) => m::PARAM_NAMES[i].to_string(),
        Var::Input(i) => m::INPUT_NAMES[i].to_string(),
        Var::State(i) => m::STATE_NAMES[i].to_string(),
        Var::Derivative(i) => format!("der({})", m::STATE_NAMES[i]),
        Var::Output(i) => m::OUTPUT_NAMES[i].to_string(),
    }
}

/// The variadic `fmi2CallbackLogger`.
pub type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    /// Logger.
    pub logger: Option<Logger>,
    /// `calloc`-like allocator (unused: Rust allocates).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// Its `free`.
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Asynchronous `fmi2DoStep` completion (unused: steps are synchronous).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    /// Passed back to the logger.
    pub component_environment: *mut c_void,
}

/// `fmi2EventInfo`.
#[repr(C)]
pub struct EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: c_int,
    /// `terminateSimulation`.
    pub terminate_simulation: c_int,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_changed: c_int,
    /// `valuesOfContinuousStatesChanged`.
    pub values_changed: c_int,
    /// `nextEventTimeDefined`.
    pub next_event_time_defined: c_int,
    /// `nextEventTime`.
    pub next_event_time: f64,
}

/// Where an instance is in the FMI state machine.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Instantiated,
    Initialization,
    /// ME event mode.
    Event,
    /// ME continuous-time mode.
    Continuous,
    /// CS between steps.
    StepComplete,
    Terminated,
    /// After a panic: only `fmi2FreeInstance` and `fmi2Reset` still work.
    Failed,
}

/// What `fmi2GetFMUstate` saves and `fmi2SetFMUstate` restores.
#[derive(Clone)]
struct Snapshot {
    t: f64,
    x: [f64; NX],
    u: [f64; NU],
    p: [f64; NP],
    mode: Mode,
    integrator: Option<AnyIntegrator<NX>>,
}

/// One FMU instance.
pub struct Instance {
    name: CString,
    kind: c_int,
    logger: Option<Logger>,
    env: *mut c_void,
    logging: bool,
    mode: Mode,
    t: f64,
    x: [f64; NX],
    u: [f64; NU],
    p: [f64; NP],
    /// Relative tolerance of the CS integrator (`fmi2SetupExperiment`).
    rtol: Option<f64>,
    integrator: Option<AnyIntegrator<NX>>,
    /// The inputs changed since the last step (the integrator's stages are stale).
    inputs_changed: bool,
}

impl Instance {
    fn log(&self, status: Status, category: &str, message: &str) {
        if status == OK && !self.logging {
            return;
        }
        let Some(logger) = self.logger else {
            return;
        };
        let (Ok(cat), Ok(msg)) = (CString::new(category), CString::new(message)) else {
            return;
        };
        // The message is an argument of "%s", so a `%` in it is never a directive.
        unsafe {
            logger(
                self.env,
                self.name.as_ptr(),
                status,
                cat.as_ptr(),
                c"%s".as_ptr(),
                msg.as_ptr(),
            )
        };
    }

    fn error(&self, message: &str) -> Status {
        self.log(ERROR, "logStatusError", message);
        ERROR
    }

    fn params(&self) -> m::Params {
        m::Params::from_array(&self.p)
    }

    fn derivatives(&self) -> [f64; NX] {
        let mut dx = [0.0; NX];
        m::rhs(self.t, &self.x, &self.u, &self.params(), &mut dx);
        dx
    }

    fn outputs(&self) -> [f64; NY] {
        let mut y = [0.0; NY];
        m::outputs(self.t, &self.x, &self.u, &self.params(), &mut y);
        y
    }

    fn reset(&mut self) {
        self.mode = Mode::Instantiated;
        self.t = 0.0;
        self.x = m::X0;
        self.u = [0.0; NU];
        self.p = m::PARAM_DEFAULTS;
        self.rtol = None;
        self.integrator = None;
        self.inputs_changed = true;
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            t: self.t,
            x: self.x,
            u: self.u,
            p: self.p,
            mode: self.mode,
            integrator: self.integrator.clone(),
        }
    }

    fn restore(&mut self, s: &Snapshot) {
        self.t = s.t;
        self.x = s.x;
        self.u = s.u;
        self.p = s.p;
        self.mode = s.mode;
        self.integrator = s.integrator.clone();
        self.inputs_changed = true;
    }

    /// `Some(fmi2Error)` when the instance failed earlier: after a panic only
    /// `fmi2FreeInstance` and `fmi2Reset` work (no state may be saved from it, and no
    /// saved state may undo the failure).
    fn failed(&self, what: &str) -> Option<Status> {
        (self.mode == Mode::Failed)
            .then(|| self.error(&format!("{what}: the instance failed earlier")))
    }

    /// Checks that the call is legal in the current mode.
    fn allowed(&self, what: &str, modes: &[Mode]) -> Result<(), Status> {
        if let Some(s) = self.failed(what) {
            return Err(s);
        }
        if modes.contains(&self.mode) {
            Ok(())
        } else {
            Err(self.error(&format!("{what} is not allowed in {:?} mode", self.mode)))
        }
    }

    fn set_real(&mut self, vr: u32, v: f64) -> Result<(), String> {
        match var(vr) {
            Some(Var::Param(i)) => {
                if matches!(self.mode, Mode::Continuous) {
                    return Err(format!(
                        "parameter `{}` cannot change in continuous-time mode",
                        m::PARAM_NAMES[i]
                    ));
                }
                self.p[i] = v;
                self.integrator = None;
            }
            Some(Var::Input(i)) => {
                if self.u[i].to_bits() != v.to_bits() {
                    self.inputs_changed = true;
                }
                self.u[i] = v;
            }
            Some(Var::State(i)) => {
                if !matches!(self.mode, Mode::Instantiated | Mode::Initialization) {
                    return Err(format!(
                        "state `{}` is set with fmi2SetContinuousStates (ME) or not at all \
                         (CS) after initialization",
                        m::STATE_NAMES[i]
                    ));
                }
                self.x[i] = v;
            }
            Some(v @ (Var::Derivative(_) | Var::Output(_))) => {
                return Err(format!("`{}` is calculated and cannot be set", var_name(v)));
            }
            None => return Err(format!("unknown value reference {vr}")),
        }
        Ok(())
    }

    /// Dense ∂(derivatives, outputs)/∂(states, inputs) at the current point.
    fn directional(&self, unknown: &[u32], known: &[u32], dv: &[f64]) -> Result<Vec<f64>, String> {
        let p = self.params();
        let mut a: Box<[[f64; NX]; NX]> = boxed();
        let mut b: Box<[[f64; NU]; NX]> = boxed();
        let mut c: Box<[[f64; NX]; NY]> = boxed();
        let mut d: Box<[[f64; NU]; NY]> = boxed();
        m::jacobian(self.t, &self.x, &self.u, &p, &mut a);
        m::input_jacobian(self.t, &self.x, &self.u, &p, &mut b);
        m::output_jacobian(self.t, &self.x, &self.u, &p, &mut c);
        m::output_input_jacobian(self.t, &self.x, &self.u, &p, &mut d);
        let known: Vec<Var> = known
            .iter()
            .map(|&vr| match var(vr) {
                Some(v @ (Var::State(_) | Var::Input(_))) => Ok(v),
                Some(v) => Err(format!(
                    "`{}` is not a state or an input: directional derivatives are taken \
                     with respect to those",
                    var_name(v)
                )),
                None => Err(format!("unknown value reference {vr}")),
            })
            .collect::<Result<_, _>>()?;
        unknown
            .iter()
            .map(|&vr| {
                let row = var(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
                let mut s = 0.0;
                for (k, dk) in known.iter().zip(dv) {
                    let e = match (row, *k) {
                        (Var::Derivative(i), Var::State(j)) => a[i][j],
                        (Var::Derivative(i), Var::Input(j)) => b[i][j],
                        (Var::Output(i), Var::State(j)) => c[i][j],
                        (Var::Output(i), Var::Input(j)) => d[i][j],
                        // A known's own derivative is its seed.
                        (r, k) if r == k => 1.0,
                        (Var::State(_) | Var::Input(_), _) => 0.0,
                        (r, _) => {
                            return Err(format!(
                                "`{}` is not a derivative or an output: no directional \
                                 derivative",
                                var_name(r)
                            ))
                        }
                    };
                    s += e * dk;
                }
                Ok(s)
            })
            .collect()
    }

    fn do_step(&mut self, t0: f64, h: f64) -> Result<(), String> {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("communication step {h} is not a positive number"));
        }
        let tol = 1e-9 * self.t.abs().max(h).max(1.0);
        if (t0 - self.t).abs() > tol {
            return Err(format!(
                "fmi2DoStep from t = {t0} but the instance is at t = {}",
                self.t
            ));
        }
        let p = self.params();
        p.validate().map_err(|e| e.to_string())?;
        if self.integrator.is_none() {
            let (rtol, atol) = config::CS_METHOD.default_tolerances();
            let rtol = self.rtol.unwrap_or(rtol);
            let spec = MethodSpec {
                method: config::CS_METHOD,
                dt: config::CS_STEP,
                rtol,
                atol: atol.min(rtol),
                jacobian: JacobianSource::Analytic,
            };
            self.integrator = Some(AnyIntegrator::new(&spec).map_err(|e| e.to_string())?);
            self.inputs_changed = false;
        }
        let integrator = self.integrator.as_mut().expect("built above");
        if self.inputs_changed {
            integrator.input_changed();
            self.inputs_changed = false;
        }
        let u = self.u;
        let mut sys = ModelSystem::new(m::rhs, p, move |_t: f64, _x: &[f64; NX]| u)
            .with_jacobian(m::jacobian)
            .with_names(&m::STATE_NAMES);
        let t_end = t0 + h;
        let (mut t, mut x) = (self.t, self.x);
        // A step never passes t_end and lands on it exactly; the limit stops a method
        // whose step size collapsed without an error.
        let mut steps = 0u64;
        while t < t_end {
            integrator
                .step(&mut sys, &mut t, &mut x, t_end)
                .map_err(|e| format!("at t = {t}: {e}"))?;
            steps += 1;
            if steps > 10_000_000 {
                return Err(format!("more than 10^7 steps from t = {t0} to {t_end}"));
            }
        }
        self.t = t_end;
        self.x = x;
        Ok(())
    }
}

/// A zero matrix on the heap (a large model's Jacobian would not fit a thread's stack).
fn boxed<const R: usize, const C: usize>() -> Box<[[f64; C]; R]> {
    vec![[0.0; C]; R]
        .into_boxed_slice()
        .try_into()
        .unwrap_or_else(|_| unreachable!("the length is R"))
}

/// Puts the instance behind `c` in the Failed mode a panic leaves it in: the one state
/// no call from outside can reach on purpose, which tests need to check that every
/// entry point refuses it. Not part of the FMI interface.
///
/// # Safety
/// `c` is null or an instance from `fmi2Instantiate` not yet freed.
#[doc(hidden)]
pub unsafe fn fail_for_tests(c: *mut c_void) {
    if !c.is_null() {
        unsafe { (*(c as *mut Instance)).mode = Mode::Failed };
    }
}

/// Runs `f` on the instance behind `c`, turning a null pointer into `fmi2Error` and a
/// panic into `fmi2Fatal` (the instance then refuses further calls).
unsafe fn with(c: *mut c_void, f: impl FnOnce(&mut Instance) -> Status) -> Status {
    if c.is_null() {
        return ERROR;
    }
    let inst = unsafe { &mut *(c as *mut Instance) };
    match catch_unwind(AssertUnwindSafe(|| f(&mut *inst))) {
        Ok(s) => s,
        Err(e) => {
            let what = e
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| e.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            inst.mode = Mode::Failed;
            inst.log(FATAL, "logStatusFatal", &format!("internal error: {what}"));
            FATAL
        }
    }
}

/// The arrays of a call as slices; `None` when a pointer is null but its length is not 0.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

unsafe fn text(s: *const c_char) -> String {
    if s.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
    }
}

// ---- Common functions ----

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    unsafe {
        with(c, |i| {
            i.logging = logging_on != FALSE;
            OK
        })
    }
}

/// `fmi2Instantiate`: null on a wrong GUID or kind, with the reason through the logger.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    _resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let made = catch_unwind(|| {
        let name = unsafe { text(instance_name) };
        let (logger, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            let f = unsafe { &*functions };
            (f.logger, f.component_environment)
        };
        let mut inst = Instance {
            name: CString::new(name).unwrap_or_default(),
            kind: fmu_type,
            logger,
            env,
            logging: logging_on != FALSE,
            mode: Mode::Instantiated,
            t: 0.0,
            x: m::X0,
            u: [0.0; NU],
            p: m::PARAM_DEFAULTS,
            rtol: None,
            integrator: None,
            inputs_changed: true,
        };
        inst.reset();
        let given = unsafe { text(guid) };
        if given != config::GUID {
            inst.error(&format!(
                "GUID {given} does not match this binary's {} (modelDescription.xml and \
                 binary from different exports?)",
                config::GUID
            ));
            return std::ptr::null_mut();
        }
        if fmu_type != MODEL_EXCHANGE && fmu_type != CO_SIMULATION {
            inst.error(&format!("unknown fmi2Type {fmu_type}"));
            return std::ptr::null_mut();
        }
        Box::into_raw(Box::new(inst)) as *mut c_void
    });
    made.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Instance) }));
    }
}

/// `fmi2SetupExperiment`: the tolerance becomes the CS integrator's relative tolerance.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    tolerance_defined: c_int,
    tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = i.allowed("fmi2SetupExperiment", &[Mode::Instantiated]) {
                return s;
            }
            if tolerance_defined != FALSE {
                if !(tolerance.is_finite() && tolerance > 0.0) {
                    return i.error(&format!("tolerance {tolerance} is not a positive number"));
                }
                i.rtol = Some(tolerance);
            }
            if !start_time.is_finite() {
                return i.error(&format!("start time {start_time} is not finite"));
            }
            i.t = start_time;
            OK
        })
    }
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = i.allowed("fmi2EnterInitializationMode", &[Mode::Instantiated]) {
                return s;
            }
            i.mode = Mode::Initialization;
            OK
        })
    }
}

/// `fmi2ExitInitializationMode`: checks the parameters against the spec's bounds.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = i.allowed("fmi2ExitInitializationMode", &[Mode::Initialization]) {
                return s;
            }
            if let Err(e) = i.params().validate() {
                return i.error(&e.to_string());
            }
            if let Some(k) = i.x.iter().position(|v| !v.is_finite()) {
                return i.error(&format!("state `{}` is not finite", m::STATE_NAMES[k]));
            }
            i.mode = if i.kind == MODEL_EXCHANGE {
                Mode::Event
            } else {
                Mode::StepComplete
            };
            OK
        })
    }
}

/// `fmi2Terminate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = i.allowed(
                "fmi2Terminate",
                &[Mode::Event, Mode::Continuous, Mode::StepComplete],
            ) {
                return s;
            }
            i.mode = Mode::Terminated;
            OK
        })
    }
}

/// `fmi2Reset`: back to the state after `fmi2Instantiate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            i.reset();
            OK
        })
    }
}

/// `fmi2GetReal`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *mut f64,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Some(s) = i.failed("fmi2GetReal") {
                return s;
            }
            let (Some(vr), Some(value)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                return i.error("fmi2GetReal: null array");
            };
            // Computed once per call, only when asked for.
            let dx = vr
                .iter()
                .any(|&r| matches!(var(r), Some(Var::Derivative(_))))
                .then(|| i.derivatives());
            let y = vr
                .iter()
                .any(|&r| matches!(var(r), Some(Var::Output(_))))
                .then(|| i.outputs());
            for (r, out) in vr.iter().zip(value.iter_mut()) {
                *out = match var(*r) {
                    Some(Var::Param(k)) => i.p[k],
                    Some(Var::Input(k)) => i.u[k],
                    Some(Var::State(k)) => i.x[k],
                    Some(Var::Derivative(k)) => dx.as_ref().map_or(0.0, |d| d[k]),
                    Some(Var::Output(k)) => y.as_ref().map_or(0.0, |y| y[k]),
                    None => return i.error(&format!("unknown value reference {r}")),
                };
            }
            OK
        })
    }
}

/// `fmi2SetReal`: all or nothing (a rejected value leaves every value as it was).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const u32,
    nvr: usize,
    value: *const f64,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = i.allowed(
                "fmi2SetReal",
                &[
                    Mode::Instantiated,
                    Mode::Initialization,
                    Mode::Event,
                    Mode::Continuous,
                    Mode::StepComplete,
                ],
            ) {
                return s;
            }
            let (Some(vr), Some(value)) = (slice(vr, nvr), slice(value, nvr)) else {
                return i.error("fmi2SetReal: null array");
            };
            let before = i.snapshot();
            let changed_inputs = i.inputs_changed;
            for (r, v) in vr.iter().zip(value) {
                if let Err(e) = i.set_real(*r, *v) {
                    i.restore(&before);
                    i.inputs_changed = changed_inputs;
                    return i.error(&e);
                }
            }
            // Bounds are checked as soon as the model runs on them (after
            // initialization); during it a tool may pass through values out of bounds.
            if !matches!(i.mode, Mode::Instantiated | Mode::Initialization) {
                if let Err(e) = i.params().validate() {
                    i.restore(&before);
                    i.inputs_changed = changed_inputs;
                    return i.error(&e.to_string());
                }
            }
            OK
        })
    }
}

/// No integer variables: any value reference is an error.
unsafe fn none_of<T>(c: *mut c_void, what: &str, nvr: usize, _v: *const T) -> Status {
    unsafe {
        with(c, |i| {
            if nvr == 0 {
                OK
            } else {
                i.error(&format!("{what}: the model has no variables of this type"))
            }
        })
    }
}

/// `fmi2GetInteger`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    v: *mut c_int,
) -> Status {
    unsafe { none_of(c, "fmi2GetInteger", nvr, v) }
}

/// `fmi2SetInteger`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    v: *const c_int,
) -> Status {
    unsafe { none_of(c, "fmi2SetInteger", nvr, v) }
}

/// `fmi2GetBoolean`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    v: *mut c_int,
) -> Status {
    unsafe { none_of(c, "fmi2GetBoolean", nvr, v) }
}

/// `fmi2SetBoolean`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    v: *const c_int,
) -> Status {
    unsafe { none_of(c, "fmi2SetBoolean", nvr, v) }
}

/// `fmi2GetString`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    v: *mut *const c_char,
) -> Status {
    unsafe { none_of(c, "fmi2GetString", nvr, v) }
}

/// `fmi2SetString`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    v: *const *const c_char,
) -> Status {
    unsafe { none_of(c, "fmi2SetString", nvr, v) }
}

/// `fmi2GetFMUstate`: a new snapshot, or the given one overwritten.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            if let Some(s) = i.failed("fmi2GetFMUstate") {
                return s;
            }
            if state.is_null() {
                return i.error("fmi2GetFMUstate: null pointer");
            }
            let s = i.snapshot();
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(s)) as *mut c_void;
            } else {
                *((*state) as *mut Snapshot) = s;
            }
            OK
        })
    }
}

/// `fmi2SetFMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            if let Some(s) = i.failed("fmi2SetFMUstate") {
                return s;
            }
            if state.is_null() {
                return i.error("fmi2SetFMUstate: null state");
            }
            let s = &*(state as *const Snapshot);
            i.restore(s);
            OK
        })
    }
}

/// `fmi2FreeFMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Status {
    unsafe {
        with(c, |_| {
            if !state.is_null() && !(*state).is_null() {
                drop(Box::from_raw((*state) as *mut Snapshot));
                *state = std::ptr::null_mut();
            }
            OK
        })
    }
}

/// The serialized form: a tag, the sizes, then t, x, u, p as little-endian f64. The
/// integrator's history is not part of it: a deserialized state starts its next step
/// afresh.
const TAG: &[u8; 8] = b"symdyn\x02\x00";
const SERIAL_LEN: usize = 8 + 4 * 8 + 8 * (1 + NX + NU + NP);

fn serialize(s: &Snapshot) -> Vec<u8> {
    let mut out = Vec::with_capacity(SERIAL_LEN);
    out.extend_from_slice(TAG);
    for n in [NX, NU, NP, s.mode as usize] {
        out.extend_from_slice(&(n as u64).to_le_bytes());
    }
    for v in std::iter::once(&s.t).chain(&s.x).chain(&s.u).chain(&s.p) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

fn deserialize(b: &[u8]) -> Result<Snapshot, String> {
    if b.len() != SERIAL_LEN || &b[..8] != TAG {
        return Err(format!(
            "not a serialized state of this model ({} bytes, expected {SERIAL_LEN})",
            b.len()
        ));
    }
    let word = |k: usize| u64::from_le_bytes(b[8 + 8 * k..16 + 8 * k].try_into().unwrap_or([0; 8]));
    if (word(0), word(1), word(2)) != (NX as u64, NU as u64, NP as u64) {
        return Err("serialized state of a model with other sizes".into());
    }
    let mode = match word(3) {
        0 => Mode::Instantiated,
        1 => Mode::Initialization,
        2 => Mode::Event,
        3 => Mode::Continuous,
        4 => Mode::StepComplete,
        5 => Mode::Terminated,
        _ => return Err("serialized state with an unknown mode".into()),
    };
    let f = |k: usize| {
        let at = 40 + 8 * k;
        f64::from_le_bytes(b[at..at + 8].try_into().unwrap_or([0; 8]))
    };
    let mut s = Snapshot {
        t: f(0),
        x: [0.0; NX],
        u: [0.0; NU],
        p: [0.0; NP],
        mode,
        integrator: None,
    };
    for k in 0..NX {
        s.x[k] = f(1 + k);
    }
    for k in 0..NU {
        s.u[k] = f(1 + NX + k);
    }
    for k in 0..NP {
        s.p[k] = f(1 + NX + NU + k);
    }
    Ok(s)
}

/// `fmi2SerializedFMUstateSize`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: *mut c_void,
    _state: *mut c_void,
    size: *mut usize,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Some(s) = i.failed("fmi2SerializedFMUstateSize") {
                return s;
            }
            if size.is_null() {
                return i.error("fmi2SerializedFMUstateSize: null pointer");
            }
            *size = SERIAL_LEN;
            OK
        })
    }
}

/// `fmi2SerializeFMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: *mut c_void,
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Some(s) = i.failed("fmi2SerializeFMUstate") {
                return s;
            }
            if state.is_null() {
                return i.error("fmi2SerializeFMUstate: null state");
            }
            let data = serialize(&*(state as *const Snapshot));
            let Some(out) = slice_mut(bytes, size) else {
                return i.error("fmi2SerializeFMUstate: null buffer");
            };
            if size < data.len() {
                return i.error(&format!(
                    "fmi2SerializeFMUstate: buffer of {size} bytes, {} needed",
                    data.len()
                ));
            }
            out[..data.len()].copy_from_slice(&data);
            OK
        })
    }
}

/// `fmi2DeSerializeFMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: *mut c_void,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Some(s) = i.failed("fmi2DeSerializeFMUstate") {
                return s;
            }
            let (Some(b), false) = (slice(bytes, size), state.is_null()) else {
                return i.error("fmi2DeSerializeFMUstate: null pointer");
            };
            match deserialize(b) {
                Ok(s) => {
                    if (*state).is_null() {
                        *state = Box::into_raw(Box::new(s)) as *mut c_void;
                    } else {
                        *((*state) as *mut Snapshot) = s;
                    }
                    OK
                }
                Err(e) => i.error(&e),
            }
        })
    }
}

/// `fmi2GetDirectionalDerivative`: `dvUnknown = J dvKnown`, J from the generated
/// Jacobians (∂f/∂x, ∂f/∂u, ∂y/∂x, ∂y/∂u) at the current point.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    unknown: *const u32,
    n_unknown: usize,
    known: *const u32,
    n_known: usize,
    dv_known: *const f64,
    dv_unknown: *mut f64,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Some(s) = i.failed("fmi2GetDirectionalDerivative") {
                return s;
            }
            // An importer may pass one array as dvKnown and dvUnknown: the known vector is
            // copied out, and its borrow ended, before the output slice is formed, so no
            // `&[f64]` and `&mut [f64]` over the same memory live at once.
            let (Some(un), Some(kn), Some(dk)) = (
                slice(unknown, n_unknown),
                slice(known, n_known),
                slice(dv_known, n_known).map(<[f64]>::to_vec),
            ) else {
                return i.error("fmi2GetDirectionalDerivative: null array");
            };
            let v = match i.directional(un, kn, &dk) {
                Ok(v) => v,
                Err(e) => return i.error(&e),
            };
            let Some(out) = slice_mut(dv_unknown, n_unknown) else {
                return i.error("fmi2GetDirectionalDerivative: null array");
            };
            out.copy_from_slice(&v);
            OK
        })
    }
}

// ---- Model Exchange ----

/// Where FMI 2.0 (section 3.2.3, the Model Exchange state machine) lets an importer read
/// the states, derivatives and event indicators.
const ME_GET: &[Mode] = &[
    Mode::Initialization,
    Mode::Event,
    Mode::Continuous,
    Mode::Terminated,
];

fn me_only(i: &Instance, what: &str) -> Result<(), Status> {
    if i.kind == MODEL_EXCHANGE {
        Ok(())
    } else {
        Err(i.error(&format!(
            "{what} is a Model Exchange function; this is a Co-Simulation instance"
        )))
    }
}

/// `fmi2EnterEventMode`.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2EnterEventMode")
                .and_then(|_| i.allowed("fmi2EnterEventMode", &[Mode::Event, Mode::Continuous]))
            {
                return s;
            }
            i.mode = Mode::Event;
            OK
        })
    }
}

/// `fmi2NewDiscreteStates`: the models have no discrete states and no time events.
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: *mut c_void, info: *mut EventInfo) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2NewDiscreteStates")
                .and_then(|_| i.allowed("fmi2NewDiscreteStates", &[Mode::Event]))
            {
                return s;
            }
            if info.is_null() {
                return i.error("fmi2NewDiscreteStates: null eventInfo");
            }
            *info = EventInfo {
                new_discrete_states_needed: FALSE,
                terminate_simulation: FALSE,
                nominals_changed: FALSE,
                values_changed: FALSE,
                next_event_time_defined: FALSE,
                next_event_time: 0.0,
            };
            OK
        })
    }
}

/// `fmi2EnterContinuousTimeMode`.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2EnterContinuousTimeMode")
                .and_then(|_| i.allowed("fmi2EnterContinuousTimeMode", &[Mode::Event]))
            {
                return s;
            }
            i.mode = Mode::Continuous;
            OK
        })
    }
}

/// `fmi2CompletedIntegratorStep`: never asks for an event.
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: *mut c_void,
    _no_set_prior: c_int,
    enter_event_mode: *mut c_int,
    terminate: *mut c_int,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2CompletedIntegratorStep")
                .and_then(|_| i.allowed("fmi2CompletedIntegratorStep", &[Mode::Continuous]))
            {
                return s;
            }
            if enter_event_mode.is_null() || terminate.is_null() {
                return i.error("fmi2CompletedIntegratorStep: null pointer");
            }
            *enter_event_mode = FALSE;
            *terminate = FALSE;
            OK
        })
    }
}

/// `fmi2SetTime`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: *mut c_void, t: f64) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2SetTime")
                .and_then(|_| i.allowed("fmi2SetTime", &[Mode::Event, Mode::Continuous]))
            {
                return s;
            }
            if !t.is_finite() {
                return i.error(&format!("fmi2SetTime: time {t} is not finite"));
            }
            i.t = t;
            OK
        })
    }
}

/// `fmi2SetContinuousStates`: a non-finite value is refused with its state's name.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: *mut c_void,
    x: *const f64,
    nx: usize,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2SetContinuousStates")
                .and_then(|_| i.allowed("fmi2SetContinuousStates", &[Mode::Continuous]))
            {
                return s;
            }
            if nx != NX {
                return i.error(&format!(
                    "fmi2SetContinuousStates: {nx} states given, the model has {NX}"
                ));
            }
            let Some(x) = slice(x, nx) else {
                return i.error("fmi2SetContinuousStates: null array");
            };
            if let Some(k) = x.iter().position(|v| !v.is_finite()) {
                return i.error(&format!(
                    "state `{}` = {} is not finite",
                    m::STATE_NAMES[k],
                    x[k]
                ));
            }
            i.x.copy_from_slice(x);
            OK
        })
    }
}

/// `fmi2GetDerivatives`: the generated `rhs`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(c: *mut c_void, dx: *mut f64, nx: usize) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2GetDerivatives")
                .and_then(|_| i.allowed("fmi2GetDerivatives", ME_GET))
            {
                return s;
            }
            if nx != NX {
                return i.error(&format!(
                    "fmi2GetDerivatives: room for {nx} derivatives, the model has {NX}"
                ));
            }
            let Some(out) = slice_mut(dx, nx) else {
                return i.error("fmi2GetDerivatives: null array");
            };
            if let Err(e) = i.params().validate() {
                return i.error(&e.to_string());
            }
            out.copy_from_slice(&i.derivatives());
            OK
        })
    }
}

/// `fmi2GetEventIndicators`: there are none.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(c: *mut c_void, _z: *mut f64, ni: usize) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2GetEventIndicators")
                .and_then(|_| i.allowed("fmi2GetEventIndicators", ME_GET))
            {
                return s;
            }
            if ni == 0 {
                OK
            } else {
                i.error(&format!(
                    "fmi2GetEventIndicators: {ni} asked for, the model has none"
                ))
            }
        })
    }
}

/// `fmi2GetContinuousStates`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(c: *mut c_void, x: *mut f64, nx: usize) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2GetContinuousStates")
                .and_then(|_| i.allowed("fmi2GetContinuousStates", ME_GET))
            {
                return s;
            }
            if nx != NX {
                return i.error(&format!(
                    "fmi2GetContinuousStates: room for {nx} states, the model has {NX}"
                ));
            }
            let Some(out) = slice_mut(x, nx) else {
                return i.error("fmi2GetContinuousStates: null array");
            };
            out.copy_from_slice(&i.x);
            OK
        })
    }
}

/// `fmi2GetNominalsOfContinuousStates`: 1 for every state.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: *mut c_void,
    x: *mut f64,
    nx: usize,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = me_only(i, "fmi2GetNominalsOfContinuousStates").and_then(|_| {
                i.allowed(
                    "fmi2GetNominalsOfContinuousStates",
                    &[
                        Mode::Instantiated,
                        Mode::Event,
                        Mode::Continuous,
                        Mode::Terminated,
                    ],
                )
            }) {
                return s;
            }
            if nx != NX {
                return i.error(&format!(
                    "fmi2GetNominalsOfContinuousStates: room for {nx}, the model has {NX}"
                ));
            }
            let Some(out) = slice_mut(x, nx) else {
                return i.error("fmi2GetNominalsOfContinuousStates: null array");
            };
            out.fill(1.0);
            OK
        })
    }
}

// ---- Co-Simulation ----

fn cs_only(i: &Instance, what: &str) -> Result<(), Status> {
    if i.kind == CO_SIMULATION {
        Ok(())
    } else {
        Err(i.error(&format!(
            "{what} is a Co-Simulation function; this is a Model Exchange instance"
        )))
    }
}

/// `fmi2SetRealInputDerivatives`: not offered (`canInterpolateInputs` is false).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Status {
    unsafe {
        with(c, |i| {
            if nvr == 0 {
                OK
            } else {
                i.error("fmi2SetRealInputDerivatives: inputs are held constant over a step (canInterpolateInputs=false)")
            }
        })
    }
}

/// `fmi2GetRealOutputDerivatives`: not offered (`maxOutputDerivativeOrder` is 0).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: *mut c_void,
    _vr: *const u32,
    nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Status {
    unsafe {
        with(c, |i| {
            if nvr == 0 {
                OK
            } else {
                i.error("fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)")
            }
        })
    }
}

/// `fmi2DoStep`: the configured runtime integrator from `t` to `t + h`, inputs held. On
/// an error the instance stays at `t` with the state it had.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior: c_int,
) -> Status {
    unsafe {
        with(c, |i| {
            if let Err(s) = cs_only(i, "fmi2DoStep")
                .and_then(|_| i.allowed("fmi2DoStep", &[Mode::StepComplete]))
            {
                return s;
            }
            // `do_step` commits t and x only on success; what a failed step can leave
            // behind is the integrator's own state (step size, Jacobian), so that is
            // dropped and rebuilt on the next step: no clone of its N×N buffers per call.
            match i.do_step(t, h) {
                Ok(()) => OK,
                Err(e) => {
                    i.integrator = None;
                    i.error(&format!("fmi2DoStep: {e}"))
                }
            }
        })
    }
}

/// `fmi2CancelStep`: steps are synchronous, so there is never one to cancel.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Status {
    unsafe {
        with(c, |i| {
            i.error("fmi2CancelStep: no asynchronous step is running")
        })
    }
}

/// `fmi2StatusKind` values.
const DO_STEP_STATUS: c_int = 0;
const LAST_SUCCESSFUL_TIME: c_int = 2;
const TERMINATED: c_int = 3;

/// `fmi2GetStatus`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: *mut c_void, kind: c_int, value: *mut Status) -> Status {
    unsafe {
        with(c, |i| {
            if value.is_null() || kind != DO_STEP_STATUS {
                return DISCARD;
            }
            // Steps are synchronous: the last one is done, with the status it returned.
            *value = if i.mode == Mode::Failed { FATAL } else { OK };
            OK
        })
    }
}

/// `fmi2GetRealStatus`: the last successful time.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: *mut c_void, kind: c_int, value: *mut f64) -> Status {
    unsafe {
        with(c, |i| {
            if value.is_null() || kind != LAST_SUCCESSFUL_TIME {
                return DISCARD;
            }
            *value = i.t;
            OK
        })
    }
}

/// `fmi2GetIntegerStatus`: no integer status.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: *mut c_void,
    _kind: c_int,
    _value: *mut c_int,
) -> Status {
    unsafe { with(c, |_| DISCARD) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` is false (the FMU never ends a simulation).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> Status {
    unsafe {
        with(c, |_| {
            if value.is_null() || kind != TERMINATED {
                return DISCARD;
            }
            *value = FALSE;
            OK
        })
    }
}

/// `fmi2GetStringStatus`: no string status.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: *mut c_void,
    _kind: c_int,
    _value: *mut *const c_char,
) -> Status {
    unsafe { with(c, |_| DISCARD) }
}
