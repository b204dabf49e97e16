//! `symdyn run MODEL`: any model, by registry name or as a spec file (`FILE.model`,
//! compiled at run time), from X0 with constant inputs, with any integrator of the
//! runtime. No glue per model: [`crate::any_model::sized`] hands over each model with its
//! number of states as a constant, the one path for both kinds.

use std::path::PathBuf;
use std::time::Instant;

use symdyn_models::ModelInfo;
use symdyn_runtime::{
    simulate, AnyIntegrator, Integrator, JacobianSource, LocalError, Method, MethodSpec, Output,
    Stats, System,
};

use crate::any_model::sized::{self, constant, InfoSystem, StatesVisitor};

use crate::error::RunError;
use crate::output::{columns, SeriesWriter};

/// What to run.
#[derive(Clone, Debug)]
pub struct RunArgs {
    /// Model name, or a spec file (`FILE.model`).
    pub model: String,
    /// Integrator.
    pub integrator: Method,
    /// End time \[s\].
    pub t_end: f64,
    /// Relative tolerance (adaptive methods; the error monitor of euler and rk4);
    /// `None`: the method's default.
    pub rtol: Option<f64>,
    /// Absolute tolerance, likewise.
    pub atol: Option<f64>,
    /// Fixed step (fixed-step methods; adaptive ones then run with this fixed step where
    /// they can, i.e. sdirk2, rosenbrock, radau5).
    pub dt: Option<f64>,
    /// Parameter overrides.
    pub set: Vec<(String, f64)>,
    /// Initial-state overrides.
    pub x0: Vec<(String, f64)>,
    /// Constant inputs.
    pub input: Vec<(String, f64)>,
    /// Jacobians by finite differences instead of the generated ones.
    pub fd_jacobian: bool,
    /// CSV of every step.
    pub out: Option<PathBuf>,
    /// Step limit.
    pub max_steps: u64,
}

impl RunArgs {
    /// The integrator the arguments ask for.
    pub fn method(&self, jacobian: JacobianSource) -> MethodSpec {
        MethodSpec {
            method: self.integrator,
            dt: self.dt,
            rtol: self.rtol.unwrap_or(self.integrator.default_tolerances().0),
            // Stiff test problems have components of 1e-5 and below (Robertson).
            atol: self.atol.unwrap_or(if self.integrator.is_monitored() {
                self.integrator.default_tolerances().1
            } else {
                1e-9
            }),
            jacobian,
        }
    }
}

/// The result of a run.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// `(name, value)` of every state at the end.
    pub final_state: Vec<(String, f64)>,
    /// Counts.
    pub stats: Stats,
    /// The largest estimated local error (euler, rk4).
    pub local_error: Option<LocalError>,
    /// Wall time \[s\].
    pub wall: f64,
}

impl RunReport {
    /// One `name = value` line per state (shortest round-trip form), then the counts.
    pub fn render(&self) -> String {
        let mut s = String::new();
        for (n, v) in &self.final_state {
            s.push_str(&format!("{n} = {v:?}\n"));
        }
        s.push_str(&format!(
            "{}\nwall time {:.3} ms\n",
            self.stats,
            self.wall * 1e3
        ));
        if let Some(e) = &self.local_error {
            s.push_str(&format!("largest {e}\n"));
        }
        s
    }

    /// When the fixed step was too large for the tolerance: the warning to print.
    pub fn accuracy_warning(&self) -> Option<String> {
        let e = self.local_error.filter(|e| e.ratio > 1.0)?;
        Some(format!(
            "{e}: the step is too large for the tolerance (--rtol/--atol); the result \
             may be wrong. Use a smaller --dt or an implicit method"
        ))
    }
}

/// Runs `args`; errors name what is wrong and list the valid choices.
pub fn run(args: &RunArgs) -> Result<RunReport, RunError> {
    run_model(args).map_err(RunError::Model)
}

fn run_model(args: &RunArgs) -> Result<RunReport, String> {
    if !(args.t_end.is_finite() && args.t_end > 0.0) {
        return Err(format!(
            "the end time must be a positive number of seconds, got {}",
            args.t_end
        ));
    }
    args.method(JacobianSource::Analytic)
        .validate()
        .map_err(|e| e.to_string())?;
    let info = crate::any_model::spec::find(&args.model, false)?;
    sized::visit(info, Visit { args })?
}

/// Finds `name` among `names` (`what` for the message).
fn index(names: &[&str], name: &str, what: &str) -> Result<usize, String> {
    names.iter().position(|n| *n == name).ok_or_else(|| {
        format!(
            "unknown {what} `{name}`; valid: {}",
            if names.is_empty() {
                "(none)".to_string()
            } else {
                names.join(", ")
            }
        )
    })
}

/// The parameters (checked against the spec's bounds), state and inputs of `m` with the
/// `name=value` overrides applied; an unknown name lists the valid ones.
#[allow(clippy::type_complexity)]
pub(crate) fn point(
    info: &ModelInfo,
    set: &[(String, f64)],
    x0: &[(String, f64)],
    input: &[(String, f64)],
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>), String> {
    let mut p = info.param_defaults.to_vec();
    for (k, v) in set {
        p[index(info.param_names, k, "parameter")?] = *v;
    }
    // Bounds from the spec: a nonsense value is an error here, not a NaN later.
    if let Some(e) = (info.validate_params)(&p).map_err(|e| e.to_string())? {
        return Err(e.to_string());
    }
    let mut x = info.x0.to_vec();
    for (k, v) in x0 {
        x[index(info.state_names, k, "state")?] = *v;
    }
    let mut u = vec![0.0; info.n_inputs()];
    for (k, v) in input {
        u[index(info.input_names, k, "input")?] = *v;
    }
    Ok((p, x, u))
}

struct Visit<'a> {
    args: &'a RunArgs,
}

impl StatesVisitor for Visit<'_> {
    type Output = Result<RunReport, String>;

    fn visit<const N: usize>(self, info: &'static ModelInfo) -> Self::Output {
        let a = self.args;
        let (p, x, u) = point(info, &a.set, &a.x0, &a.input)?;
        let mut x: [f64; N] = x
            .try_into()
            .map_err(|_| format!("model `{}` has no {N} states", info.name))?;
        let mut sys = InfoSystem::new(info, p.clone(), constant::<N>(u.clone()))?;
        let js = if a.fd_jacobian {
            JacobianSource::FiniteDifference
        } else {
            JacobianSource::Analytic
        };
        let mut writer = match &a.out {
            Some(path) => {
                let cols = columns(info);
                Some(
                    SeriesWriter::create(path, &cols)
                        .map_err(|e| format!("cannot write {}: {e}", path.display()))?,
                )
            }
            None => None,
        };
        let mut row = Vec::new();
        let mut y = vec![0.0; info.n_outputs()];
        let mut io_err = None;
        let mut observe = |t: f64, x: &[f64; N]| {
            if let Some(w) = writer.as_mut() {
                let _ = (info.outputs)(t, x, &u, &p, &mut y);
                row.clear();
                row.push(t);
                row.extend_from_slice(x);
                row.extend_from_slice(&u);
                row.extend_from_slice(&y);
                if io_err.is_none() {
                    io_err = w.row(&row).err();
                }
            }
        };
        let mut integ = AnyIntegrator::<N>::new(&a.method(js)).map_err(|e| e.to_string())?;
        let start = Instant::now();
        let stats = drive(
            &mut integ,
            &mut sys,
            &mut x,
            a.t_end,
            a.max_steps,
            &mut observe,
        )?;
        let wall = start.elapsed().as_secs_f64();
        if let Some(e) = io_err {
            return Err(format!("cannot write the CSV: {e}"));
        }
        if let Some(w) = writer {
            w.finish()
                .map_err(|e| format!("cannot write the CSV: {e}"))?;
        }
        Ok(RunReport {
            final_state: info
                .state_names
                .iter()
                .map(|n| n.to_string())
                .zip(x)
                .collect(),
            stats,
            local_error: integ.worst_local_error(),
            wall,
        })
    }
}

fn drive<const N: usize, I: Integrator<N>, S: System<N>>(
    integ: &mut I,
    sys: &mut S,
    x: &mut [f64; N],
    t_end: f64,
    max_steps: u64,
    observe: &mut dyn FnMut(f64, &[f64; N]),
) -> Result<Stats, String> {
    simulate(
        integ,
        sys,
        0.0,
        x,
        t_end,
        Output::EveryStep,
        &[],
        max_steps,
        |t, x| observe(t, x),
    )
    .map_err(|e| format!("{}: {e}", integ.name()))
}
