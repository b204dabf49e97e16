//! Replay and calibration against measurements: a model (of `symdyn-models`, or a spec
//! file compiled at run time) driven by measured inputs ([`crate::measured`]), its outputs compared with measured channels,
//! and a weighted least-squares fit of named parameters by Levenberg–Marquardt whose
//! residual Jacobian comes from the forward sensitivities of the discrete map
//! (`S⁺ = A_d S + P_d`, `∂y/∂p = C S + ∂y/∂p|ₓ`), all from the generated code.
//!
//! A long record is cut into segments of `restart` seconds, each started from the
//! measured state at its first sample (windowed restarts), so an open-loop model error
//! cannot accumulate over minutes.
//!
//! Invariants: a config is checked whole before anything runs (unknown model, input,
//! output, state, column or parameter, windows outside the data, a fitted parameter
//! nothing depends on); the fit never leaves the spec's parameter bounds.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use serde::Deserialize;
use symdyn_models::LaneSliceFn;
use symdyn_models::{ModelInfo, ModelVisitor, TypedModel};

use crate::any_model::sized::StatesVisitor;
use symdyn_runtime::discrete::{
    Discrete, DiscreteMethod, InputModel, LaneDiscrete, LaneInputModel, ParamModel,
};

use crate::measured::{Channel, Data, Window};

fn one() -> f64 {
    1.0
}

/// A column with a scale and an offset: the model quantity is `scale · column + offset`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChannelCfg {
    /// The data column.
    pub column: String,
    /// Factor into the model's unit.
    #[serde(default = "one")]
    pub scale: f64,
    /// Added after scaling.
    #[serde(default)]
    pub offset: f64,
}

/// A measured output: a channel and its noise.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputCfg {
    /// The data column.
    pub column: String,
    /// Factor into the model's unit.
    #[serde(default = "one")]
    pub scale: f64,
    /// Added after scaling.
    #[serde(default)]
    pub offset: f64,
    /// The measurement's standard deviation in the model's unit: residuals are divided
    /// by it (weighted least squares).
    pub sigma: f64,
}

/// `[inputs]`: the data file, its time column, and per model input its channel.
#[derive(Clone, Debug, Deserialize)]
pub struct InputsCfg {
    /// The CSV file (`.csv` or `.csv.gz`), relative to the config file.
    pub file: String,
    /// The time column.
    pub time: String,
    /// Model input name → channel; inputs not named are 0.
    #[serde(flatten)]
    pub map: BTreeMap<String, ChannelCfg>,
}

/// A Gaussian prior on a fitted parameter.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prior {
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub sigma: f64,
}

fn restart() -> f64 {
    10.0
}
fn one_lane() -> usize {
    1
}
fn max_iterations() -> usize {
    50
}

/// `[fit]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitCfg {
    /// The parameters to fit, by name.
    #[serde(default)]
    pub params: Vec<String>,
    /// Optional priors by parameter name.
    #[serde(default)]
    pub priors: BTreeMap<String, Prior>,
    /// Windows fitted on (`"A:B"`, seconds).
    #[serde(default)]
    pub windows: Vec<String>,
    /// Windows validated on.
    #[serde(default)]
    pub validate: Vec<String>,
    /// Segment length (s): each segment restarts from the measured state.
    #[serde(default = "restart")]
    pub restart: f64,
    /// Iteration limit of Levenberg–Marquardt.
    #[serde(default = "max_iterations")]
    pub max_iterations: usize,
    /// Restart segments per call in the runs without sensitivities: 4 in the lanes of
    /// the model's ensemble functions, 1 (the default) one at a time. On the shipped
    /// track car, whose scalar rhs already packs its four tyres' maths, four lanes are
    /// no faster (docs/fitting.md).
    #[serde(default = "one_lane")]
    pub lanes: usize,
}

impl Default for FitCfg {
    fn default() -> Self {
        FitCfg {
            params: Vec::new(),
            priors: BTreeMap::new(),
            windows: Vec::new(),
            validate: Vec::new(),
            restart: restart(),
            max_iterations: max_iterations(),
            lanes: 1,
        }
    }
}

fn rk4() -> String {
    "rk4".into()
}
fn dt() -> f64 {
    0.01
}

/// A replay and fit configuration (`fits/*.toml`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// A model of `symdyn-models` by name, or a spec file (`FILE.model`, relative to the
    /// config), compiled at run time with its parameter Jacobians.
    pub model: String,
    /// Discrete method: `rk4`, `euler` or `backward-euler`.
    #[serde(default = "rk4")]
    pub method: String,
    /// Largest integration step (s); each data interval takes whole steps of at most this.
    #[serde(default = "dt")]
    pub dt: f64,
    /// The measured inputs.
    pub inputs: InputsCfg,
    /// Model state name → channel, for the state at each segment's start (others: X0).
    #[serde(default)]
    pub initial: BTreeMap<String, ChannelCfg>,
    /// Model output name → measured channel.
    pub outputs: BTreeMap<String, OutputCfg>,
    /// Parameter values other than the spec's defaults.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// The fit.
    #[serde(default)]
    pub fit: FitCfg,
    /// Named windows that the report breaks errors down by (`s_bend_2 = "336:346"`).
    #[serde(default)]
    pub events: BTreeMap<String, String>,
}

/// One compared output.
#[derive(Clone, Debug)]
pub struct Output {
    /// The model output's index.
    pub index: usize,
    /// The model output's name.
    pub name: String,
    /// The data column's name (the channel's name everywhere in results).
    pub column: String,
    /// Scale into the model's unit.
    pub scale: f64,
    /// Offset into the model's unit.
    pub offset: f64,
    /// Noise (model unit).
    pub sigma: f64,
}

impl Output {
    /// The prediction and the measurement (model unit) of one sample in the column's
    /// unit, and its weighted residual.
    fn record(&self, pred: f64, meas: f64) -> (f64, f64, f64) {
        (
            (pred - self.offset) / self.scale,
            (meas - self.offset) / self.scale,
            (pred - meas) / self.sigma,
        )
    }
}

/// A config checked against its model and data, ready to run.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The model.
    pub info: &'static ModelInfo,
    /// The measurement.
    pub data: Data,
    /// Discrete method.
    pub method: DiscreteMethod,
    /// Largest step.
    pub dt: f64,
    /// (input index, column, scale, offset).
    inputs: Vec<(usize, String, f64, f64)>,
    /// (state index, column, scale, offset).
    initial: Vec<(usize, String, f64, f64)>,
    /// The compared outputs.
    pub outputs: Vec<Output>,
    /// Every parameter's value.
    pub params: Vec<f64>,
    /// Indices of the fitted parameters.
    pub fitted: Vec<usize>,
    /// Priors of the fitted parameters.
    pub priors: Vec<Option<Prior>>,
    /// Fit windows.
    pub fit_windows: Vec<Window>,
    /// Validation windows.
    pub validate_windows: Vec<Window>,
    /// Segment length (s).
    pub restart: f64,
    /// LM iteration limit.
    pub max_iterations: usize,
    /// Named windows of the report.
    pub events: Vec<(String, Window)>,
    /// Runs without sensitivities (the LM's trial points, finite-difference Jacobians)
    /// take four restart segments at once in the lanes of the model's ensemble
    /// functions, where it has them and the method is explicit (`[fit] lanes = 4`); the
    /// residuals have the one-lane run's bits. `false`: one segment at a time.
    pub lanes: bool,
}

fn named<'a>(what: &str, key: &str, name: &str, all: &'a [&'a str]) -> Result<usize, String> {
    all.iter().position(|n| *n == name).ok_or_else(|| {
        let mut s = format!("{key}: the model has no {what} `{name}`");
        if let Some(c) = crate::scenario::did_you_mean(name, all.iter().copied()) {
            let _ = write!(s, " (did you mean `{c}`?)");
        }
        let _ = write!(s, "; valid: {}", all.join(", "));
        s
    })
}

fn windows(key: &str, list: &[String]) -> Result<Vec<Window>, String> {
    list.iter()
        .map(|w| w.parse().map_err(|e| format!("{key}: {e}")))
        .collect()
}

impl Problem {
    /// Reads and checks the config at `path`; `data` replaces `[inputs] file`, `set`
    /// parameter values.
    pub fn load(
        path: &Path,
        data: Option<&Path>,
        set: &[(String, f64)],
    ) -> Result<Problem, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let cfg: Config = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut cfg: Config = cfg;
        let base = path.parent().unwrap_or(Path::new("."));
        // A spec file is relative to the config, as the data file is.
        if crate::any_model::spec::is_spec_file(&cfg.model) {
            cfg.model = base.join(&cfg.model).to_string_lossy().into_owned();
        }
        let file: PathBuf = match data {
            Some(d) => d.to_path_buf(),
            None => base.join(&cfg.inputs.file),
        };
        Problem::new(&cfg, &file, set).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Checks `cfg` against its model and the data file `file`.
    pub fn new(cfg: &Config, file: &Path, set: &[(String, f64)]) -> Result<Problem, String> {
        let info = if crate::any_model::spec::is_spec_file(&cfg.model) {
            crate::any_model::spec::load(Path::new(&cfg.model), true)
                .map_err(|e| format!("model: {e}"))?
        } else {
            Problem::registry_model(&cfg.model)?
        };
        Problem::with_model(cfg, info, file, set)
    }

    /// A registry model by name, or the error naming the closest one.
    fn registry_model(name: &str) -> Result<&'static ModelInfo, String> {
        symdyn_models::find(name).ok_or_else(|| {
            let names: Vec<&str> = symdyn_models::MODELS.iter().map(|m| m.name).collect();
            let mut s = format!("model: unknown model `{name}`");
            if let Some(c) = crate::scenario::did_you_mean(name, names.iter().copied()) {
                let _ = write!(s, " (did you mean `{c}`?)");
            }
            s
        })
    }

    /// [`Problem::new`] with its model found.
    fn with_model(
        cfg: &Config,
        info: &'static ModelInfo,
        file: &Path,
        set: &[(String, f64)],
    ) -> Result<Problem, String> {
        let method = match cfg.method.as_str() {
            "rk4" => DiscreteMethod::Rk4,
            "euler" => DiscreteMethod::Euler,
            "backward-euler" => DiscreteMethod::BackwardEuler {
                newton_iters: DiscreteMethod::NEWTON_ITERS,
            },
            m => {
                return Err(format!(
                    "method: `{m}` has no discrete map with sensitivities; valid: rk4, euler, backward-euler"
                ))
            }
        };
        if !(cfg.dt.is_finite() && cfg.dt > 0.0) {
            return Err(format!(
                "dt: must be a positive number of seconds, got {}",
                cfg.dt
            ));
        }
        let data = Data::read(file, &cfg.inputs.time).map_err(|e| format!("inputs: {e}"))?;
        let col = |key: &str, c: &str| -> Result<String, String> {
            data.index(c).map_err(|e| format!("{key}: {e}"))?;
            Ok(c.to_string())
        };
        let mut inputs = Vec::new();
        for (name, ch) in &cfg.inputs.map {
            let key = format!("inputs.{name}");
            let i = named("input", &key, name, info.input_names)?;
            inputs.push((i, col(&key, &ch.column)?, ch.scale, ch.offset));
        }
        let mut initial = Vec::new();
        for (name, ch) in &cfg.initial {
            let key = format!("initial.{name}");
            let i = named("state", &key, name, info.state_names)?;
            initial.push((i, col(&key, &ch.column)?, ch.scale, ch.offset));
        }
        let mut outputs = Vec::new();
        for (name, o) in &cfg.outputs {
            let key = format!("outputs.{name}");
            let i = named("output", &key, name, info.output_names)?;
            if !(o.sigma.is_finite() && o.sigma > 0.0) {
                return Err(format!("{key}.sigma: must be positive, got {}", o.sigma));
            }
            outputs.push(Output {
                index: i,
                name: name.clone(),
                column: col(&key, &o.column)?,
                scale: o.scale,
                offset: o.offset,
                sigma: o.sigma,
            });
        }
        if outputs.is_empty() {
            return Err("outputs: name at least one model output and its column".into());
        }
        let mut params = info.param_defaults.to_vec();
        for (name, v) in cfg
            .params
            .iter()
            .map(|(k, v)| (k.as_str(), *v))
            .chain(set.iter().map(|(k, v)| (k.as_str(), *v)))
        {
            let i = named(
                "parameter",
                &format!("params.{name}"),
                name,
                info.param_names,
            )?;
            params[i] = v;
        }
        if let Ok(Some(e)) = (info.validate_params)(&params) {
            return Err(format!(
                "params.{}: {} is outside its bounds ({}, {})",
                e.name, e.value, e.lo, e.hi
            ));
        }
        let mut fitted = Vec::new();
        for name in &cfg.fit.params {
            let i = named("parameter", "fit.params", name, info.param_names)?;
            if fitted.contains(&i) {
                return Err(format!("fit.params: `{name}` is named twice"));
            }
            fitted.push(i);
        }
        if fitted.len() > FIT_COLUMNS {
            return Err(format!(
                "fit.params: {} parameters; a fit takes at most {FIT_COLUMNS}",
                fitted.len()
            ));
        }
        let mut priors = vec![None; fitted.len()];
        for (name, pr) in &cfg.fit.priors {
            let i = named(
                "parameter",
                &format!("fit.priors.{name}"),
                name,
                info.param_names,
            )?;
            let k = fitted
                .iter()
                .position(|&f| f == i)
                .ok_or_else(|| format!("fit.priors.{name}: `{name}` is not in fit.params"))?;
            if !(pr.sigma.is_finite() && pr.sigma > 0.0 && pr.mean.is_finite()) {
                return Err(format!(
                    "fit.priors.{name}: needs a finite mean and a positive sigma"
                ));
            }
            priors[k] = Some(*pr);
        }
        if !(cfg.fit.restart.is_finite() && cfg.fit.restart > 0.0) {
            return Err(format!(
                "fit.restart: must be a positive number of seconds, got {}",
                cfg.fit.restart
            ));
        }
        if cfg.fit.lanes != 1 && cfg.fit.lanes != LANES {
            return Err(format!("fit.lanes: 1 or {LANES}, got {}", cfg.fit.lanes));
        }
        let mut events = Vec::new();
        for (name, w) in &cfg.events {
            let w: Window = w.parse().map_err(|e| format!("events.{name}: {e}"))?;
            events.push((name.clone(), w));
        }
        let p = Problem {
            info,
            data,
            method,
            dt: cfg.dt,
            inputs,
            initial,
            outputs,
            params,
            fitted,
            priors,
            fit_windows: windows("fit.windows", &cfg.fit.windows)?,
            validate_windows: windows("fit.validate", &cfg.fit.validate)?,
            restart: cfg.fit.restart,
            max_iterations: cfg.fit.max_iterations,
            events,
            lanes: cfg.fit.lanes == LANES,
        };
        for (key, ws) in [
            ("fit.windows", &p.fit_windows),
            ("fit.validate", &p.validate_windows),
        ] {
            for w in ws.iter() {
                p.check_window(*w).map_err(|e| format!("{key}: {e}"))?;
            }
        }
        for (name, w) in &p.events {
            p.check_window(*w)
                .map_err(|e| format!("events.{name}: {e}"))?;
        }
        p.check_dependence()?;
        Ok(p)
    }

    /// The window's rows, with every channel a run reads checked finite over them.
    pub fn check_window(&self, w: Window) -> Result<(usize, usize), String> {
        let rows = self.data.rows(w).map_err(|e| e.to_string())?;
        self.channels(rows)?;
        Ok(rows)
    }

    /// The inputs', initial states' and outputs' channels over `rows`.
    #[allow(clippy::type_complexity)]
    fn channels(
        &self,
        rows: (usize, usize),
    ) -> Result<(Vec<(usize, Channel)>, Vec<(usize, Channel)>, Vec<Channel>), String> {
        let ch =
            |c: &str, s: f64, o: f64| self.data.channel(c, s, o, rows).map_err(|e| e.to_string());
        let inputs = self
            .inputs
            .iter()
            .map(|(i, c, s, o)| Ok((*i, ch(c, *s, *o)?)))
            .collect::<Result<_, String>>()?;
        let initial = self
            .initial
            .iter()
            .map(|(i, c, s, o)| Ok((*i, ch(c, *s, *o)?)))
            .collect::<Result<_, String>>()?;
        let outputs = self
            .outputs
            .iter()
            .map(|o| ch(&o.column, o.scale, o.offset))
            .collect::<Result<_, String>>()?;
        Ok((inputs, initial, outputs))
    }

    /// A fitted parameter that neither the rhs nor a compared output reads is an error
    /// (its column of the residual Jacobian would be zero).
    fn check_dependence(&self) -> Result<(), String> {
        if self.fitted.is_empty() {
            return Ok(());
        }
        let pj = self.info.param_jacobians.as_ref().ok_or_else(|| {
            format!(
                "fit.params: model `{}` was generated without parameter Jacobians, so it cannot be fitted",
                self.info.name
            )
        })?;
        for &j in &self.fitted {
            let in_rhs = pj.pattern.iter().any(|&(_, c)| c == j);
            let in_out = pj
                .output_pattern
                .iter()
                .any(|&(i, c)| c == j && self.outputs.iter().any(|o| o.index == i));
            if !in_rhs && !in_out {
                return Err(format!(
                    "fit.params: nothing depends on `{}`: neither the model's equations nor the compared outputs read it",
                    self.info.param_names[j]
                ));
            }
        }
        Ok(())
    }

    /// The bounds `[lo, hi]` of parameter `j` as the spec's `validate` reports them
    /// (open ends moved inside by a relative 1e-9), ±inf when unbounded.
    pub fn bounds(&self, j: usize) -> (f64, f64) {
        let mut p = self.params.clone();
        p[j] = f64::NAN;
        match (self.info.validate_params)(&p) {
            Ok(Some(e)) if e.index == j => {
                let nudge = |v: f64, closed: bool, up: bool| {
                    if closed || !v.is_finite() {
                        v
                    } else {
                        let d = 1e-9 * v.abs().max(1e-9);
                        if up {
                            v + d
                        } else {
                            v - d
                        }
                    }
                };
                (
                    nudge(e.lo, e.lo_closed, true),
                    nudge(e.hi, e.hi_closed, false),
                )
            }
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        }
    }
}

/// What a run along the data produced for one window.
#[derive(Clone, Debug)]
pub struct WindowRun {
    /// The window.
    pub window: Window,
    /// Sample times.
    pub t: Vec<f64>,
    /// Per compared output, the prediction in the column's unit.
    pub predicted: Vec<Vec<f64>>,
    /// Per compared output, the measurement.
    pub measured: Vec<Vec<f64>>,
}

/// A run along the data of several windows; with sensitivities, the weighted residual
/// Jacobian with respect to the fitted parameters.
#[derive(Clone, Debug)]
pub struct Run {
    /// Per window.
    pub windows: Vec<WindowRun>,
    /// Weighted residuals `(y − y_meas)/σ`, sample-major then output.
    pub residuals: Vec<f64>,
    /// Row-major `residuals.len() × fitted.len()`, when asked for.
    pub jacobian: Option<Vec<f64>>,
}

impl Problem {
    /// The whole steps of at most `dt` from one sample to the next, `span` apart, and
    /// their length: one place, so the one-lane and the lane runs step alike.
    fn substeps(&self, span: f64) -> (usize, f64) {
        let n = (span / self.dt - 1e-9).ceil().max(1.0) as usize;
        (n, span / n as f64)
    }

    /// Runs the model with parameters `params` along the measured inputs over `windows`,
    /// restarting from the measured state every `restart` seconds; with `sens` the
    /// residual Jacobian by forward sensitivities.
    pub fn run(&self, params: &[f64], windows: &[Window], sens: bool) -> Result<Run, String> {
        let visit = Visit {
            prob: self,
            params,
            windows,
            sens,
        };
        // Four segments at a time through the ensemble functions, which only the
        // registry's models have (with their sizes as constants).
        let lanes = !sens && self.lanes && self.info.lanes.is_some();
        if lanes && crate::any_model::spec::is_registry(self.info) {
            if let Some(Some(run)) = symdyn_models::visit(self.info.name, InLanes(visit)) {
                return run;
            }
        }
        crate::any_model::sized::visit(self.info, visit)?
    }
}

/// The most fitted parameters: the sensitivities carry this many columns (the fitted
/// parameters', the rest zero), whatever the model's parameter count.
pub const FIT_COLUMNS: usize = 32;

/// A model with its parameters bound and its inputs held over a step (set before each):
/// the runtime's [`InputModel`] without inputs of its own, and its [`ParamModel`] over
/// the fitted parameters ([`FIT_COLUMNS`] columns, the unused ones zero).
struct Held<'a, const N: usize> {
    info: &'static ModelInfo,
    p: &'a [f64],
    fitted: &'a [usize],
    u: std::cell::RefCell<Vec<f64>>,
    /// ∂f/∂p over every parameter, row-major.
    full: std::cell::RefCell<Vec<f64>>,
}

impl<'a, const N: usize> Held<'a, N> {
    fn new(info: &'static ModelInfo, p: &'a [f64], fitted: &'a [usize]) -> Self {
        Held {
            info,
            p,
            fitted,
            u: std::cell::RefCell::new(vec![0.0; info.n_inputs()]),
            full: std::cell::RefCell::new(vec![0.0; N * info.n_params()]),
        }
    }
}

// The slices have the model's lengths (the problem was checked against it): the calls
// cannot fail.
impl<const N: usize> InputModel<N, 0> for &Held<'_, N> {
    fn rhs(&self, t: f64, x: &[f64; N], _: &[f64; 0], dx: &mut [f64; N]) {
        let _ = (self.info.rhs)(t, x, &self.u.borrow(), self.p, dx);
    }
    fn jacobian(&self, t: f64, x: &[f64; N], _: &[f64; 0], jac: &mut [[f64; N]; N]) {
        let _ = (self.info.jacobian)(t, x, &self.u.borrow(), self.p, jac.as_flattened_mut());
    }
    fn input_jacobian(&self, _: f64, _: &[f64; N], _: &[f64; 0], _: &mut [[f64; 0]; N]) {}
}

impl<const N: usize> ParamModel<N, 0, FIT_COLUMNS> for &Held<'_, N> {
    fn param_jacobian(&self, t: f64, x: &[f64; N], _: &[f64; 0], s: &mut [[f64; FIT_COLUMNS]; N]) {
        *s = [[0.0; FIT_COLUMNS]; N];
        let Some(pj) = &self.info.param_jacobians else {
            return;
        };
        let mut full = self.full.borrow_mut();
        let _ = (pj.param_jacobian)(t, x, &self.u.borrow(), self.p, &mut full);
        let np = self.p.len();
        for (i, row) in s.iter_mut().enumerate() {
            for (c, &j) in self.fitted.iter().enumerate() {
                row[c] = full[i * np + j];
            }
        }
    }
}

/// [`Visit`] through the registry's ensemble functions: `None` where they do not apply.
struct InLanes<'a>(Visit<'a>);

impl ModelVisitor for InLanes<'_> {
    type Output = Option<Result<Run, String>>;

    fn visit<const N: usize, const M: usize, const P: usize>(
        self,
        m: TypedModel<N, M, P>,
    ) -> Self::Output {
        let p: [f64; P] = match self.0.params.try_into() {
            Ok(p) => p,
            Err(_) => return Some(Err("wrong number of parameters".to_string())),
        };
        let lf = m.info.lanes?;
        let stepper = LaneDiscrete::new(self.0.prob.method)?;
        (lf.lanes == LANES).then(|| self.0.in_lanes(m, &p, lf.rhs, lf.outputs, stepper))
    }
}

#[derive(Clone, Copy)]
struct Visit<'a> {
    prob: &'a Problem,
    params: &'a [f64],
    windows: &'a [Window],
    sens: bool,
}

impl StatesVisitor for Visit<'_> {
    type Output = Result<Run, String>;

    fn visit<const N: usize>(self, info: &'static ModelInfo) -> Self::Output {
        let prob = self.prob;
        let p = self.params;
        if p.len() != info.n_params() {
            return Err("wrong number of parameters".to_string());
        }
        let x0: [f64; N] = info
            .x0
            .try_into()
            .map_err(|_| "the model's X0 has N values".to_string())?;
        let held = Held::<N>::new(info, p, &prob.fitted);
        let model = &held;
        let np = p.len();
        let data = &prob.data;
        let time = data.time();
        let ny = info.n_outputs();
        let no = prob.outputs.len();
        let mut run = Run {
            windows: Vec::new(),
            residuals: Vec::new(),
            jacobian: self.sens.then(Vec::new),
        };
        let mut y = vec![0.0; ny];
        let mut c = vec![0.0; ny * N];
        let mut e = vec![0.0; ny * np];
        // ∂x/∂p of the fitted parameters, N × FIT_COLUMNS.
        let mut s = [[0.0; FIT_COLUMNS]; N];
        let mut ad = [[0.0; N]; N];
        let mut pd = [[0.0; FIT_COLUMNS]; N];
        for &w in self.windows {
            let rows = data.rows(w).map_err(|e| e.to_string())?;
            let (inputs, initial, outs) = prob.channels(rows)?;
            let mut wr = WindowRun {
                window: w,
                t: Vec::new(),
                predicted: vec![Vec::new(); no],
                measured: vec![Vec::new(); no],
            };
            let mut hint = rows.0;
            let mut u = vec![0.0; info.n_inputs()];
            let u_at = |t: f64, hint: &mut usize, u: &mut [f64]| {
                for (i, ch) in &inputs {
                    u[*i] = data.at(ch, t, hint);
                }
            };
            let mut seg_start = f64::NEG_INFINITY;
            let mut x = x0;
            for row in rows.0..rows.1 {
                let t = time[row];
                if t >= seg_start + prob.restart {
                    // A new segment: the measured state, no sensitivity to the parameters.
                    seg_start = t;
                    x = x0;
                    for (i, ch) in &initial {
                        x[*i] = data.value(ch, row);
                    }
                    s = [[0.0; FIT_COLUMNS]; N];
                }
                u.fill(0.0);
                u_at(t, &mut hint, &mut u);
                (info.outputs)(t, &x, &u, p, &mut y).map_err(|e| e.to_string())?;
                if self.sens {
                    (info.output_jacobian)(t, &x, &u, p, &mut c).map_err(|e| e.to_string())?;
                    if let Some(pj) = &info.param_jacobians {
                        (pj.output_param_jacobian)(t, &x, &u, p, &mut e)
                            .map_err(|e| e.to_string())?;
                    }
                }
                wr.t.push(t);
                for (o, (out, ch)) in prob.outputs.iter().zip(&outs).enumerate() {
                    let r = out.record(y[out.index], data.value(ch, row));
                    wr.predicted[o].push(r.0);
                    wr.measured[o].push(r.1);
                    run.residuals.push(r.2);
                    if let Some(jac) = &mut run.jacobian {
                        for (col, &j) in prob.fitted.iter().enumerate() {
                            let mut d = e[out.index * np + j];
                            for (q, srow) in s.iter().enumerate() {
                                d += c[out.index * N + q] * srow[col];
                            }
                            jac.push(d / out.sigma);
                        }
                    }
                }
                if row + 1 == rows.1 || time[row + 1] >= seg_start + prob.restart {
                    continue;
                }
                // To the next sample in whole steps of at most dt, the inputs held at
                // each step's midpoint.
                let (n, h) = prob.substeps(time[row + 1] - t);
                let d = Discrete::new(model, prob.method, h).map_err(|e| e.to_string())?;
                for i in 0..n {
                    let ts = t + i as f64 * h;
                    {
                        let mut held_u = held.u.borrow_mut();
                        held_u.fill(0.0);
                        u_at(ts + 0.5 * h, &mut hint, &mut held_u);
                    }
                    let mut x1 = [0.0; N];
                    let step = if self.sens {
                        d.step_with_param_sensitivities(ts, &x, &[], &mut x1, &mut ad, &mut pd)
                    } else {
                        d.step(ts, &x, &[], &mut x1)
                    };
                    step.map_err(|e| format!("window {w}: at t = {ts:.3} s: {e}"))?;
                    x = x1;
                    if self.sens {
                        // S⁺ = A_d S + P_d.
                        let mut next = pd;
                        for (r, nrow) in next.iter_mut().enumerate() {
                            for q in 0..N {
                                let a = ad[r][q];
                                if a != 0.0 {
                                    for (v, sv) in nrow.iter_mut().zip(&s[q]) {
                                        *v += a * sv;
                                    }
                                }
                            }
                        }
                        s = next;
                    }
                }
            }
            run.windows.push(wr);
        }
        Ok(run)
    }
}

/// The lanes of the generated f64 ensemble functions (AVX2's four).
const LANES: usize = 4;

/// A model's ensemble `rhs` bound to one parameter set in every lane.
struct LaneBound {
    rhs: LaneSliceFn,
    /// The parameters lane by lane (`LANES` copies).
    p: Vec<f64>,
}

impl<const N: usize, const M: usize> LaneInputModel<N, M, LANES> for LaneBound {
    fn rhs(
        &self,
        t: &[f64; LANES],
        x: &[[f64; LANES]; N],
        u: &[[f64; LANES]; M],
        dx: &mut [[f64; LANES]; N],
    ) {
        // The shapes are the model's own: the call cannot fail.
        let _ = (self.rhs)(
            t,
            x.as_flattened(),
            u.as_flattened(),
            &self.p,
            dx.as_flattened_mut(),
        );
    }
}

/// One restart segment of a window: its rows, and what the run gave on them.
struct Segment {
    window: usize,
    rows: (usize, usize),
    t: Vec<f64>,
    predicted: Vec<Vec<f64>>,
    measured: Vec<Vec<f64>>,
    residuals: Vec<f64>,
    error: Option<String>,
}

impl Visit<'_> {
    /// [`ModelVisitor::visit`] without sensitivities, four segments at a time in lanes:
    /// each lane does what the one-lane loop does to its segment, in the same order.
    fn in_lanes<const N: usize, const M: usize, const P: usize>(
        self,
        m: TypedModel<N, M, P>,
        p: &[f64; P],
        rhs: LaneSliceFn,
        outputs: LaneSliceFn,
        stepper: LaneDiscrete,
    ) -> Result<Run, String> {
        let prob = self.prob;
        let data = &prob.data;
        let time = data.time();
        let ny = m.info.n_outputs();
        let no = prob.outputs.len();
        let model = LaneBound {
            rhs,
            p: p.repeat(LANES),
        };
        let mut channels = Vec::new();
        let mut segments = Vec::new();
        for (wi, &w) in self.windows.iter().enumerate() {
            let rows = data.rows(w).map_err(|e| e.to_string())?;
            channels.push(prob.channels(rows)?);
            let mut start = rows.0;
            for row in rows.0..=rows.1 {
                if row > start && (row == rows.1 || time[row] >= time[start] + prob.restart) {
                    segments.push(Segment {
                        window: wi,
                        rows: (start, row),
                        t: Vec::new(),
                        predicted: vec![Vec::new(); no],
                        measured: vec![Vec::new(); no],
                        residuals: Vec::new(),
                        error: None,
                    });
                    start = row;
                }
            }
        }
        let mut y = vec![0.0; ny * LANES];
        for group in segments.chunks_mut(LANES) {
            // Lanes past the group's end repeat its first segment and record nothing.
            let last = group.len() - 1;
            let seg = move |l: usize| l.min(last);
            let mut x = [[0.0; LANES]; N];
            let mut hint = [0; LANES];
            for l in 0..LANES {
                let s = &group[seg(l)];
                let mut x0 = m.x0;
                for (i, ch) in &channels[s.window].1 {
                    x0[*i] = data.value(ch, s.rows.0);
                }
                for (i, v) in x0.iter().enumerate() {
                    x[i][l] = *v;
                }
                hint[l] = s.rows.0;
            }
            let mut alive: [bool; LANES] = core::array::from_fn(|l| l < group.len());
            let (mut t, mut u) = ([0.0; LANES], [[0.0; LANES]; M]);
            let mut h = [prob.dt; LANES];
            let mut n = [0usize; LANES];
            let len = group.iter().map(|s| s.rows.1 - s.rows.0).max().unwrap_or(0);
            for k in 0..len {
                for l in 0..LANES {
                    if !alive[l] {
                        continue;
                    }
                    let s = &group[seg(l)];
                    t[l] = time[s.rows.0 + k];
                    for (i, ch) in &channels[s.window].0 {
                        u[*i][l] = data.at(ch, t[l], &mut hint[l]);
                    }
                }
                if !alive.iter().any(|&a| a) {
                    break;
                }
                outputs(&t, x.as_flattened(), u.as_flattened(), &model.p, &mut y)
                    .map_err(|e| e.to_string())?;
                for (l, s) in group.iter_mut().enumerate() {
                    if !alive[l] {
                        continue;
                    }
                    let row = s.rows.0 + k;
                    s.t.push(t[l]);
                    let outs = &channels[s.window].2;
                    for (o, (out, ch)) in prob.outputs.iter().zip(outs).enumerate() {
                        let r = out.record(y[out.index * LANES + l], data.value(ch, row));
                        s.predicted[o].push(r.0);
                        s.measured[o].push(r.1);
                        s.residuals.push(r.2);
                    }
                    if row + 1 == s.rows.1 {
                        // The segment's last sample: no step after it.
                        n[l] = 0;
                    } else {
                        (n[l], h[l]) = prob.substeps(time[row + 1] - t[l]);
                    }
                }
                let t0 = t;
                let steps = (0..LANES)
                    .filter(|&l| alive[l])
                    .map(|l| n[l])
                    .max()
                    .unwrap_or(0);
                for i in 0..steps {
                    for l in 0..LANES {
                        if alive[l] && i < n[l] {
                            t[l] = t0[l] + i as f64 * h[l];
                            let s = &group[seg(l)];
                            for (j, ch) in &channels[s.window].0 {
                                u[*j][l] = data.at(ch, t[l] + 0.5 * h[l], &mut hint[l]);
                            }
                        }
                    }
                    let mut x1 = [[0.0; LANES]; N];
                    let res = stepper.step(&model, &t, &h, &x, &u, &mut x1);
                    for (l, r) in res.iter().enumerate() {
                        if !(alive[l] && i < n[l]) {
                            continue;
                        }
                        match r {
                            Ok(()) => (0..N).for_each(|q| x[q][l] = x1[q][l]),
                            Err(e) => {
                                let s = &mut group[l];
                                let w = self.windows[s.window];
                                s.error = Some(format!("window {w}: at t = {:.3} s: {e}", t[l]));
                                alive[l] = false;
                            }
                        }
                    }
                }
                for l in 0..LANES {
                    if alive[l] && n[l] == 0 {
                        alive[l] = false;
                    }
                }
            }
        }
        // In window and segment order: the first failure is the one-lane run's error.
        let mut run = Run {
            windows: self
                .windows
                .iter()
                .map(|&window| WindowRun {
                    window,
                    t: Vec::new(),
                    predicted: vec![Vec::new(); no],
                    measured: vec![Vec::new(); no],
                })
                .collect(),
            residuals: Vec::new(),
            jacobian: None,
        };
        for s in segments {
            if let Some(e) = s.error {
                return Err(e);
            }
            let wr = &mut run.windows[s.window];
            wr.t.extend(s.t);
            for o in 0..no {
                wr.predicted[o].extend(&s.predicted[o]);
                wr.measured[o].extend(&s.measured[o]);
            }
            run.residuals.extend(s.residuals);
        }
        Ok(run)
    }
}

/// RMS and peak error of one channel over one window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStat {
    /// Root mean square of prediction − measurement.
    pub rms: f64,
    /// Largest |prediction − measurement|.
    pub peak: f64,
}

impl Run {
    /// Per compared output, the error over all windows together.
    pub fn errors(&self, n_outputs: usize) -> Vec<ErrorStat> {
        (0..n_outputs)
            .map(|o| {
                stat(
                    self.windows
                        .iter()
                        .flat_map(|w| w.predicted[o].iter().zip(&w.measured[o])),
                )
            })
            .collect()
    }

    /// Per compared output, the error over the samples of `self` inside `w`.
    pub fn errors_in(&self, n_outputs: usize, w: Window) -> Vec<ErrorStat> {
        (0..n_outputs)
            .map(|o| {
                stat(self.windows.iter().flat_map(|wr| {
                    wr.t.iter()
                        .zip(wr.predicted[o].iter().zip(&wr.measured[o]))
                        .filter(move |(t, _)| **t >= w.start && **t <= w.end)
                        .map(|(_, pm)| pm)
                }))
            })
            .collect()
    }
}

/// One restart segment's error: where it is and, per compared output, its RMS and peak.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentStat {
    /// Index of its window.
    pub window: usize,
    /// First and last sample time \[s\].
    pub start: f64,
    /// Last sample time \[s\].
    pub end: f64,
    /// Per compared output.
    pub errors: Vec<ErrorStat>,
}

/// A segment whose prediction left the data: a channel's RMS error more than
/// [`DIVERGED_FACTOR`] times that channel's median segment RMS and more than five σ.
#[derive(Clone, Debug, PartialEq)]
pub struct Diverged {
    /// The segment.
    pub segment: SegmentStat,
    /// The channel (data column) and its RMS and the median of its segments.
    pub channel: String,
    /// Its RMS error there.
    pub rms: f64,
    /// The median segment RMS of the channel.
    pub median: f64,
}

/// How many times its channel's median segment RMS a segment's error is to diverge.
pub const DIVERGED_FACTOR: f64 = 10.0;

impl Run {
    /// The error of every restart segment (the run's own restarts: a new segment at the
    /// first sample `restart` seconds or more after the segment's first).
    pub fn segments(&self, n_outputs: usize, restart: f64) -> Vec<SegmentStat> {
        let mut out = Vec::new();
        for (wi, w) in self.windows.iter().enumerate() {
            let mut first = 0;
            // The window's last sample closes the last segment (as the run's restarts).
            for i in 1..=w.t.len() {
                if i == w.t.len() || (w.t[i] >= w.t[first] + restart && i + 1 < w.t.len()) {
                    let errors = (0..n_outputs)
                        .map(|o| {
                            stat(
                                w.predicted[o][first..i]
                                    .iter()
                                    .zip(&w.measured[o][first..i]),
                            )
                        })
                        .collect();
                    out.push(SegmentStat {
                        window: wi,
                        start: w.t[first],
                        end: w.t[i - 1],
                        errors,
                    });
                    first = i;
                }
            }
        }
        out
    }
}

impl Problem {
    /// The segments of `run` whose prediction diverged (see [`Diverged`]), in time order.
    pub fn diverged(&self, run: &Run) -> Vec<Diverged> {
        let segs = run.segments(self.outputs.len(), self.restart);
        let mut out = Vec::new();
        for (o, out_cfg) in self.outputs.iter().enumerate() {
            let mut r: Vec<f64> = segs
                .iter()
                .map(|s| s.errors[o].rms)
                .filter(|v| v.is_finite())
                .collect();
            if r.len() < 3 {
                continue;
            }
            r.sort_by(f64::total_cmp);
            let median = r[r.len() / 2];
            let sigma = out_cfg.sigma / out_cfg.scale.abs().max(1e-300);
            for sg in &segs {
                let e = sg.errors[o].rms;
                if !(e <= DIVERGED_FACTOR * median || e <= 5.0 * sigma) {
                    out.push(Diverged {
                        segment: sg.clone(),
                        channel: out_cfg.column.clone(),
                        rms: e,
                        median,
                    });
                }
            }
        }
        out.sort_by(|a, b| a.segment.start.total_cmp(&b.segment.start));
        out
    }

    /// `segments` and `diverged` of `run` for fit.json and the replay: per segment its
    /// window, time span and each channel's RMS and peak.
    pub fn segments_json(&self, run: &Run) -> serde_json::Value {
        use serde_json::json;
        let num = |v: f64| {
            if v.is_finite() {
                json!(v)
            } else {
                serde_json::Value::Null
            }
        };
        let segs: Vec<serde_json::Value> = run
            .segments(self.outputs.len(), self.restart)
            .iter()
            .map(|s| {
                let mut rms = serde_json::Map::new();
                let mut peak = serde_json::Map::new();
                for (o, e) in self.outputs.iter().zip(&s.errors) {
                    rms.insert(o.column.clone(), num(e.rms));
                    peak.insert(o.column.clone(), num(e.peak));
                }
                json!({"window": s.window + 1, "start_s": s.start, "end_s": s.end, "rms": rms, "peak": peak})
            })
            .collect();
        let div: Vec<serde_json::Value> = self
            .diverged(run)
            .iter()
            .map(|d| {
                json!({"window": d.segment.window + 1, "start_s": d.segment.start, "end_s": d.segment.end,
                       "channel": d.channel, "rms": num(d.rms), "median_rms": num(d.median)})
            })
            .collect();
        json!({"segments": segs, "diverged": div})
    }
}

fn stat<'a>(pairs: impl Iterator<Item = (&'a f64, &'a f64)>) -> ErrorStat {
    let (mut ss, mut n, mut peak) = (0.0, 0usize, 0.0f64);
    for (p, m) in pairs {
        let d = p - m;
        ss += d * d;
        n += 1;
        peak = peak.max(d.abs());
    }
    ErrorStat {
        rms: if n == 0 {
            f64::NAN
        } else {
            (ss / n as f64).sqrt()
        },
        peak,
    }
}

/// How the fit's residual Jacobian is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianKind {
    /// Forward sensitivities of the discrete map (exact for the discretisation).
    Sensitivities,
    /// Central finite differences (two runs per fitted parameter), for comparison.
    FiniteDifferences,
}

/// The result of a fit.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Fitted parameter names.
    pub names: Vec<String>,
    /// Their values before.
    pub initial: Vec<f64>,
    /// Their fitted values.
    pub values: Vec<f64>,
    /// Their 1-σ, from the residual variance and (JᵀJ)⁻¹ (NaN when not identifiable).
    pub sigma: Vec<f64>,
    /// Their correlation matrix, row-major.
    pub correlation: Vec<f64>,
    /// Every parameter after the fit.
    pub params: Vec<f64>,
    /// LM iterations taken.
    pub iterations: usize,
    /// Residual evaluations (runs) taken.
    pub evaluations: usize,
    /// Wall time of the fit (s).
    pub seconds: f64,
    /// Half the weighted sum of squares, before and after.
    pub cost: (f64, f64),
    /// Why it stopped.
    pub stop: String,
    /// Parameters the data cannot tell apart (a near-singular JᵀJ), as warnings.
    pub warnings: Vec<String>,
    /// How the Jacobian was computed.
    pub jacobian: JacobianKind,
}

impl Problem {
    fn residuals_jacobian(
        &self,
        params: &[f64],
        kind: JacobianKind,
    ) -> Result<(Vec<f64>, Vec<f64>, usize), String> {
        let (base, jac, evals) = match kind {
            JacobianKind::Sensitivities => {
                let r = self.run(params, &self.fit_windows, true)?;
                let jac = r.jacobian.clone().unwrap_or_default();
                (r, jac, 1)
            }
            JacobianKind::FiniteDifferences => {
                let run = self.run(params, &self.fit_windows, false)?;
                let base = &run.residuals;
                let k = self.fitted.len();
                let mut jac = vec![0.0; base.len() * k];
                for (c, &j) in self.fitted.iter().enumerate() {
                    let h = 1e-6 * params[j].abs().max(1e-3);
                    let (mut pp, mut pm) = (params.to_vec(), params.to_vec());
                    pp[j] += h;
                    pm[j] -= h;
                    let rp = self.run(&pp, &self.fit_windows, false)?.residuals;
                    let rm = self.run(&pm, &self.fit_windows, false)?.residuals;
                    for i in 0..base.len() {
                        jac[i * k + c] = (rp[i] - rm[i]) / (2.0 * h);
                    }
                }
                (run, jac, 1 + 2 * k)
            }
        };
        self.check_finite(&base, &jac, kind)?;
        Ok((base.residuals, jac, evals))
    }

    /// Refuses a run whose residuals or residual Jacobian `jac` (row-major, a column per
    /// fitted parameter) hold a non-finite value, naming the window, time, channel and
    /// parameter. A NaN there would reach JᵀJ: on the first iteration it read as a
    /// parameter the data do not depend on, later as a step that never lowers the cost.
    pub fn check_finite(&self, run: &Run, jac: &[f64], kind: JacobianKind) -> Result<(), String> {
        let k = self.fitted.len().max(1);
        if let Some(i) = run.residuals.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "the residual is {} at {}",
                run.residuals[i],
                self.locate(&run.windows, i)
            ));
        }
        if let Some(i) = jac.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "the residual's derivative with respect to `{}` is {} at {} ({} Jacobian)",
                self.info.param_names[self.fitted[i % k]],
                jac[i],
                self.locate(&run.windows, i / k),
                match kind {
                    JacobianKind::Sensitivities => "sensitivity",
                    JacobianKind::FiniteDifferences => "finite-difference",
                }
            ));
        }
        Ok(())
    }

    /// Where residual row `i` of a run over `windows` is: the window, the time, the channel.
    fn locate(&self, windows: &[WindowRun], mut i: usize) -> String {
        let no = self.outputs.len().max(1);
        for w in windows {
            let n = w.t.len() * no;
            if i < n {
                let out = &self.outputs[i % no];
                return format!(
                    "fit window {}, t = {} s, channel `{}` (output `{}`)",
                    w.window,
                    w.t[i / no],
                    out.column,
                    out.name
                );
            }
            i -= n;
        }
        format!("residual row {i}")
    }

    fn prior_terms(&self, theta: &[f64]) -> Vec<(usize, f64, f64)> {
        self.priors
            .iter()
            .enumerate()
            .filter_map(|(c, p)| p.map(|p| (c, (theta[c] - p.mean) / p.sigma, 1.0 / p.sigma)))
            .collect()
    }

    /// Fits the parameters of `[fit] params` on the fit windows by Levenberg–Marquardt
    /// within their bounds.
    pub fn fit(&self, kind: JacobianKind) -> Result<FitResult, String> {
        if self.fitted.is_empty() {
            return Err("fit.params: name the parameters to fit".into());
        }
        if self.fit_windows.is_empty() {
            return Err(
                "fit.windows: give at least one window to fit on (--fit-window A:B)".into(),
            );
        }
        let start = Instant::now();
        let k = self.fitted.len();
        let bounds: Vec<(f64, f64)> = self.fitted.iter().map(|&j| self.bounds(j)).collect();
        let mut params = self.params.clone();
        let theta0: Vec<f64> = self.fitted.iter().map(|&j| params[j]).collect();
        let mut theta = theta0.clone();
        let set = |params: &mut Vec<f64>, th: &[f64]| {
            for (c, &j) in self.fitted.iter().enumerate() {
                params[j] = th[c];
            }
        };
        let cost_of = |r: &[f64], th: &[f64]| -> f64 {
            let data: f64 = r.iter().map(|v| v * v).sum();
            let prior: f64 = self.prior_terms(th).iter().map(|(_, v, _)| v * v).sum();
            0.5 * (data + prior)
        };
        let (mut r, mut jac, mut evals) = self.residuals_jacobian(&params, kind)?;
        let cost0 = cost_of(&r, &theta);
        if !cost0.is_finite() {
            return Err("the model's prediction is not finite at the starting parameters".into());
        }
        let mut cost = cost0;
        let mut lambda = 1e-3;
        let mut diag = vec![0.0f64; k];
        let mut iterations = 0;
        let mut stop = format!("the iteration limit ({})", self.max_iterations);
        // The damping beyond which no step is worth trying (trials and factorisations).
        const LAMBDA_MAX: f64 = 1e12;
        let normal = |r: &[f64], jac: &[f64], th: &[f64]| {
            let n = r.len();
            let jm = DMatrix::from_row_slice(n, k, jac);
            let mut h = jm.transpose() * &jm;
            let mut g = jm.transpose() * DVector::from_column_slice(r);
            for (c, v, w) in self.prior_terms(th) {
                h[(c, c)] += w * w;
                g[c] += w * v;
            }
            (h, g)
        };
        'outer: while iterations < self.max_iterations {
            iterations += 1;
            let (h, g) = normal(&r, &jac, &theta);
            if h.iter().chain(g.iter()).any(|v| !v.is_finite()) {
                return Err(format!(
                    "JᵀJ or Jᵀr is not finite at iteration {iterations} (the residuals and their Jacobian are finite: an overflow of their products)"
                ));
            }
            for c in 0..k {
                diag[c] = diag[c].max(h[(c, c)]);
                if diag[c] == 0.0 {
                    return Err(format!(
                        "fit.params: the data do not depend on `{}` over the fit windows",
                        self.info.param_names[self.fitted[c]]
                    ));
                }
            }
            loop {
                let mut a = h.clone();
                for c in 0..k {
                    a[(c, c)] += lambda * diag[c];
                }
                let step = a.cholesky().map(|ch| ch.solve(&(-&g)));
                let Some(step) = step else {
                    lambda *= 10.0;
                    if lambda > LAMBDA_MAX {
                        stop = format!(
                            "JᵀJ + λ diag(JᵀJ) does not factorise up to λ = {LAMBDA_MAX:e}"
                        );
                        break 'outer;
                    }
                    continue;
                };
                if step.iter().any(|v| !v.is_finite()) {
                    return Err(format!(
                        "the Levenberg-Marquardt step is not finite at iteration {iterations} (λ = {lambda:e})"
                    ));
                }
                let trial: Vec<f64> = (0..k)
                    .map(|c| (theta[c] + step[c]).clamp(bounds[c].0, bounds[c].1))
                    .collect();
                // NaN-safe: `f64::max` would drop a NaN and call a NaN step no move.
                let moved = (0..k)
                    .map(|c| ((trial[c] - theta[c]) / theta[c].abs().max(1e-6)).abs())
                    .fold(0.0, |a: f64, b| if b.is_nan() || b > a { b } else { a });
                if moved.is_nan() {
                    return Err(format!(
                        "the trial parameters are not finite at iteration {iterations}"
                    ));
                }
                let mut tp = params.clone();
                set(&mut tp, &trial);
                evals += 1;
                let tc = match self.run(&tp, &self.fit_windows, false) {
                    Ok(run) => cost_of(&run.residuals, &trial),
                    Err(_) => f64::INFINITY,
                };
                if tc.is_finite() && tc < cost {
                    let rel = (cost - tc) / cost;
                    theta = trial;
                    params = tp;
                    cost = tc;
                    lambda = (lambda / 3.0).max(1e-12);
                    let (r2, j2, e2) = self.residuals_jacobian(&params, kind)?;
                    (r, jac) = (r2, j2);
                    evals += e2;
                    if rel < 1e-9 || moved < 1e-9 {
                        stop = "the cost stopped falling (relative change below 1e-9)".into();
                        break 'outer;
                    }
                    break;
                }
                lambda *= 4.0;
                if lambda > LAMBDA_MAX || moved < 1e-12 {
                    stop =
                        "no step lowers the cost (a minimum, to the resolution of the step)".into();
                    break 'outer;
                }
            }
        }
        // The covariance: s² (JᵀJ)⁻¹ with s² the data residuals' variance.
        let n = r.len();
        let (h, _) = normal(&r, &jac, &theta);
        let ssr: f64 = r.iter().map(|v| v * v).sum();
        let s2 = ssr / (n.saturating_sub(k)).max(1) as f64;
        let mut warnings = Vec::new();
        let scale: Vec<f64> = (0..k).map(|c| h[(c, c)].sqrt().max(1e-300)).collect();
        // Equilibrated, so the condition speaks of the parameters, not their units.
        let hs = DMatrix::from_fn(k, k, |i, j| h[(i, j)] / (scale[i] * scale[j]));
        let eig = hs.clone().symmetric_eigen();
        let (emin, emax) = eig
            .eigenvalues
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let (mut sigma, mut corr) = (vec![f64::NAN; k], vec![f64::NAN; k * k]);
        if emin > 1e-12 * emax {
            if let Some(inv) = hs.try_inverse() {
                for i in 0..k {
                    sigma[i] = (s2 * inv[(i, i)]).sqrt() / scale[i];
                    for j in 0..k {
                        corr[i * k + j] = inv[(i, j)] / (inv[(i, i)] * inv[(j, j)]).sqrt();
                    }
                }
            }
        }
        if sigma.iter().any(|v| !v.is_finite()) || emin <= 1e-12 * emax {
            let imin = eig.eigenvalues.iter().enumerate().fold(0, |b, (i, &v)| {
                if v < eig.eigenvalues[b] {
                    i
                } else {
                    b
                }
            });
            let v = eig.eigenvectors.column(imin);
            let names: Vec<String> = (0..k)
                .filter(|&c| v[c].abs() > 0.2)
                .map(|c| format!("`{}`", self.info.param_names[self.fitted[c]]))
                .collect();
            warnings.push(format!(
                "JᵀJ is singular (condition {:.1e}): the data cannot tell apart {}; fix some of them or give priors",
                emax / emin.max(1e-300),
                names.join(", ")
            ));
        }
        for i in 0..k {
            for j in i + 1..k {
                let r = corr[i * k + j];
                if r.abs() > 0.999 {
                    warnings.push(format!(
                        "`{}` and `{}` are correlated by {r:.5}: the data hardly tell them apart; fix one or give a prior",
                        self.info.param_names[self.fitted[i]],
                        self.info.param_names[self.fitted[j]]
                    ));
                }
            }
        }
        Ok(FitResult {
            names: self
                .fitted
                .iter()
                .map(|&j| self.info.param_names[j].to_string())
                .collect(),
            initial: theta0,
            values: theta,
            sigma,
            correlation: corr,
            params,
            iterations,
            evaluations: evals,
            seconds: start.elapsed().as_secs_f64(),
            cost: (cost0, cost),
            stop,
            warnings,
            jacobian: kind,
        })
    }
}

impl Problem {
    /// Replaces the fit windows (when `fit` is not empty) and the validation windows
    /// (when `validate` is not empty), `A:B` each, checked against the data; `keys` name
    /// them in errors (`--fit-window`, `fit_windows`).
    pub fn override_windows(
        &mut self,
        fit: &[String],
        validate: &[String],
        keys: (&str, &str),
    ) -> Result<(), String> {
        if !fit.is_empty() {
            self.fit_windows = windows(keys.0, fit)?;
        }
        if !validate.is_empty() {
            self.validate_windows = windows(keys.1, validate)?;
        }
        for (key, ws) in [
            (keys.0, &self.fit_windows),
            (keys.1, &self.validate_windows),
        ] {
            for w in ws.iter() {
                self.check_window(*w).map_err(|e| format!("{key}: {e}"))?;
            }
        }
        Ok(())
    }

    /// Fits, then runs the fitted model on the fit and validation windows: the result,
    /// both runs and `fit.json`'s value.
    pub fn fit_and_validate(
        &self,
        kind: JacobianKind,
    ) -> Result<(FitResult, Run, Option<Run>, serde_json::Value), String> {
        let f = self.fit(kind)?;
        let fit_run = self.run(&f.params, &self.fit_windows, false)?;
        let val_run = (!self.validate_windows.is_empty())
            .then(|| self.run(&f.params, &self.validate_windows, false))
            .transpose()?;
        let json = fit_json(self, &f, &fit_run, val_run.as_ref());
        Ok((f, fit_run, val_run, json))
    }
}

/// `fit.json`: the fitted values, their σ and correlation, the RMS per channel on the
/// fit and validation windows, and how the fit went.
pub fn fit_json(
    prob: &Problem,
    f: &FitResult,
    fit_run: &Run,
    val_run: Option<&Run>,
) -> serde_json::Value {
    use serde_json::{json, Map, Value};
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    let mut params = Map::new();
    let mut sigma = Map::new();
    let mut corr = Map::new();
    let k = f.names.len();
    for (c, name) in f.names.iter().enumerate() {
        params.insert(name.clone(), num(f.values[c]));
        sigma.insert(name.clone(), num(f.sigma[c]));
        let mut row = Map::new();
        for (d, other) in f.names.iter().enumerate() {
            row.insert(other.clone(), num(f.correlation[c * k + d]));
        }
        corr.insert(name.clone(), Value::Object(row));
    }
    let rms = |run: &Run| {
        let mut m = Map::new();
        for (o, e) in prob.outputs.iter().zip(run.errors(prob.outputs.len())) {
            m.insert(o.column.clone(), num(e.rms));
        }
        Value::Object(m)
    };
    let initial: Map<String, Value> = f
        .names
        .iter()
        .zip(&f.initial)
        .map(|(n, v)| (n.clone(), num(*v)))
        .collect();
    json!({
        "model": prob.info.name,
        "params": params,
        "sigma": sigma,
        "correlation": corr,
        "fit": rms(fit_run),
        "validation": val_run.map(rms).unwrap_or(Value::Null),
        "fit_segments": prob.segments_json(fit_run),
        "validation_segments": val_run.map(|r| prob.segments_json(r)).unwrap_or(Value::Null),
        "iterations": f.iterations,
        "evaluations": f.evaluations,
        "seconds": f.seconds,
        "seconds_per_iteration": f.seconds / f.iterations.max(1) as f64,
        "jacobian": match f.jacobian {
            JacobianKind::Sensitivities => "sensitivities",
            JacobianKind::FiniteDifferences => "finite-differences",
        },
        "initial": initial,
        "cost": { "initial": num(f.cost.0), "final": num(f.cost.1) },
        "stop": f.stop,
        "warnings": f.warnings,
        "fit_windows": prob.fit_windows.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
        "validate_windows": prob.validate_windows.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
    })
}
