//! The UW-SBEL Lower Fidelity Dynamic Models as symdyn specs (`model-spec/lfdm/`),
//! driven the way their solver drives them: their driver input files (time, steering,
//! throttle, braking; interpolated linearly), their shift logic as a controller between
//! steps, the loads' lagged accelerations fed from the step before, and their
//! half-implicit Euler at 1 ms ([`SemiImplicitEuler`]) or any other method of the
//! runtime. The trace can be written in their output format (`*_hi.csv`: space
//! separated, six significant digits, their columns) so the two diff directly.
//!
//! Invariants: the cars are generated models (no equation here); a scenario is checked
//! before it runs (keys, the input file, parameter names and bounds), and errors name
//! the key or the file and line.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Deserialize;
/// The generated cars.
pub use symdyn_lfdm_models as models;
use symdyn_runtime::{
    AnyIntegrator, Integrator, JacobianSource, Method, MethodSpec, SemiImplicitEuler, Stats, System,
};

use crate::measured::Data;

/// The columns of their 18-DOF output file, in their order.
pub const COLUMNS_18: [&str; 18] = [
    "time",
    "x",
    "y",
    "vx",
    "vy",
    "ax",
    "ay",
    "roll",
    "yaw",
    "roll_rate",
    "yaw_rate",
    "wlf",
    "wrf",
    "wlr",
    "wrr",
    "sp_tor",
    "current_gear",
    "engine_omega",
];

/// The columns of their 24-DOF output file, in their order.
pub const COLUMNS_24: [&str; 20] = [
    "time",
    "x",
    "y",
    "vx",
    "vy",
    "ax",
    "ay",
    "roll",
    "yaw",
    "pitch",
    "roll_rate",
    "yaw_rate",
    "pitch_rate",
    "wlf",
    "wrf",
    "wlr",
    "wrr",
    "sp_tor",
    "current_gear",
    "engine_omega",
];

/// What a column of their output holds, for a car with states `names`.
enum Source {
    Time,
    State(usize),
    /// The derivative of a state at the start of the step (their stored accelerations).
    Der(usize),
    /// Their `sp_tor`: `_tor / 4`, a field their code never assigns.
    Zero,
    Gear,
    Engine,
}

/// The generated `rhs_and_outputs(t, x, u, p, dx, y)`.
pub type RhsAndOutputsFn<Pa, const N: usize, const M: usize, const O: usize> =
    fn(f64, &[f64; N], &[f64; M], &Pa, &mut [f64; N], &mut [f64; O]);

/// One generated car: its functions and constants (`Pa` its `Params`).
pub struct Car<Pa: 'static, const N: usize, const M: usize, const P: usize, const O: usize> {
    /// Model name.
    pub name: &'static str,
    /// State names, in the order of `x`.
    pub state_names: &'static [&'static str; N],
    /// Input names, in the order of `u`.
    pub input_names: &'static [&'static str; M],
    /// Parameter names.
    pub param_names: &'static [&'static str; P],
    /// Output names.
    pub output_names: &'static [&'static str; O],
    /// The spec's defaults.
    pub defaults: [f64; P],
    /// The `#[position]` states.
    pub positions: &'static [usize],
    /// Their stages.
    pub position_levels: &'static [u8],
    /// `rhs(t, x, u, p, dx)`.
    pub rhs: fn(f64, &[f64; N], &[f64; M], &Pa, &mut [f64; N]),
    /// The position rows of `rhs` only.
    pub position_rhs: fn(f64, &[f64; N], &[f64; M], &Pa, &mut [f64; N]),
    /// `outputs`.
    pub outputs: fn(f64, &[f64; N], &[f64; M], &Pa, &mut [f64; O]),
    /// `rhs_and_outputs`: both of one evaluation.
    pub rhs_and_outputs: RhsAndOutputsFn<Pa, N, M, O>,
    /// `Params::from_array`.
    pub params: fn(&[f64; P]) -> Pa,
    /// The spec's parameter bounds: `Err((index, message))` for the first one outside.
    pub validate: fn(&Pa) -> Result<(), (usize, String)>,
}

/// The [`Car`] of a generated module of `symdyn-lfdm-models`.
#[macro_export]
macro_rules! lfdm_car {
    ($m:ident) => {{
        use $crate::lfdm::models::$m as m;
        $crate::lfdm::Car::<
            m::Params,
            { m::N_STATES },
            { m::N_INPUTS },
            { m::N_PARAMS },
            { m::N_OUTPUTS },
        > {
            name: stringify!($m),
            state_names: &m::STATE_NAMES,
            input_names: &m::INPUT_NAMES,
            param_names: &m::PARAM_NAMES,
            output_names: &m::OUTPUT_NAMES,
            defaults: m::PARAM_DEFAULTS,
            positions: &m::POSITIONS,
            position_levels: &m::POSITION_LEVELS,
            rhs: m::rhs,
            position_rhs: m::position_rhs,
            outputs: m::outputs,
            rhs_and_outputs: m::rhs_and_outputs,
            params: |a| m::Params::from_array(a),
            validate: |p| p.validate().map_err(|e| (e.index, e.to_string())),
        }
    }};
}

/// The cars, by model name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// 18-DOF Sedan, TMeasyNr, no torque converter.
    Lfdm18Sedan,
    /// 18-DOF HMMWV, TMeasy, torque converter.
    Lfdm18Hmmwv,
    /// 24-DOF Sedan, TMeasyNr, no torque converter.
    Lfdm24Sedan,
    /// 24-DOF HMMWV, TMeasy, torque converter.
    Lfdm24Hmmwv,
}

impl Model {
    /// Every car.
    pub const ALL: [Model; 4] = [
        Model::Lfdm18Sedan,
        Model::Lfdm18Hmmwv,
        Model::Lfdm24Sedan,
        Model::Lfdm24Hmmwv,
    ];

    /// The generated model's name.
    pub fn name(self) -> &'static str {
        match self {
            Model::Lfdm18Sedan => "lfdm18_sedan",
            Model::Lfdm18Hmmwv => "lfdm18_hmmwv",
            Model::Lfdm24Sedan => "lfdm24_sedan",
            Model::Lfdm24Hmmwv => "lfdm24_hmmwv",
        }
    }

    /// The columns of their output file for this car.
    pub fn columns(self) -> &'static [&'static str] {
        match self {
            Model::Lfdm18Sedan | Model::Lfdm18Hmmwv => &COLUMNS_18,
            Model::Lfdm24Sedan | Model::Lfdm24Hmmwv => &COLUMNS_24,
        }
    }

    /// The car by its model name.
    pub fn from_name(s: &str) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// Their shift logic: per gear a downshift and an upshift speed of the gearbox input.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gearbox {
    /// Upshift speed per gear \[rpm\] (their `shiftMap` second column, or `upshiftRPM`).
    pub upshift_rpm: Vec<f64>,
    /// Downshift speed per gear \[rpm\].
    pub downshift_rpm: Vec<f64>,
}

impl Gearbox {
    /// The gear after a step in gear `g` at gearbox input speed `w` \[rad/s\] (their
    /// `computePowertrainRHS`: one gear up above the upshift speed, one down below the
    /// downshift speed, within the gears there are).
    pub fn shift(&self, g: usize, w: f64) -> usize {
        let rpm2rad = std::f64::consts::PI / 30.0;
        let n = self.upshift_rpm.len();
        if w > self.upshift_rpm[g] * rpm2rad {
            if g + 1 < n {
                g + 1
            } else {
                g
            }
        } else if w < self.downshift_rpm[g] * rpm2rad {
            g.saturating_sub(1)
        } else {
            g
        }
    }
}

/// A scenario of an LFDM car.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (the output files are named after it).
    pub name: String,
    /// One line on what it shows.
    #[serde(default)]
    pub description: String,
    /// The car.
    pub model: Model,
    /// Their driver input file: `time steering throttle braking` per line, whitespace
    /// separated (relative to the working directory).
    pub inputs: String,
    /// Simulated time \[s\] (default: the input file's last time, as their solver).
    pub duration: Option<f64>,
    /// The integrator: `semi-implicit-euler` (theirs) by default, any runtime method.
    #[serde(default)]
    pub integrator: Stepping,
    /// Trace rows per second (theirs: 100).
    #[serde(default = "default_output_hz")]
    pub output_hz: f64,
    /// The shift map.
    pub gearbox: Gearbox,
    /// A parameter file (TOML or JSON, by name; see [`crate::params`]).
    pub params_file: Option<String>,
    /// Parameter overrides by name, after the file.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
}

fn default_output_hz() -> f64 {
    100.0
}

/// `[integrator]` of an LFDM scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stepping {
    /// The method (its name in the file).
    #[serde(
        default = "default_method",
        deserialize_with = "crate::scenario::method_by_name"
    )]
    pub method: Method,
    /// The sample period of the inputs, the shift logic and the lagged accelerations;
    /// the fixed step of a fixed-step method \[s\].
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Relative tolerance of an adaptive method.
    pub rtol: Option<f64>,
    /// Absolute tolerance of an adaptive method.
    pub atol: Option<f64>,
}

fn default_method() -> Method {
    Method::SemiImplicitEuler
}
fn default_dt() -> f64 {
    1e-3
}

impl Default for Stepping {
    fn default() -> Self {
        Stepping {
            method: default_method(),
            dt: default_dt(),
            rtol: None,
            atol: None,
        }
    }
}

/// Their driver inputs.
#[derive(Clone, Debug)]
pub struct Driver {
    data: Data,
    ch: [crate::measured::Channel; 3],
}

impl Driver {
    /// Reads their input file (`time steering throttle braking` per line).
    pub fn read(path: &Path) -> Result<Driver, String> {
        let data = Data::read_whitespace(path, &["time", "steering", "throttle", "braking"])
            .map_err(|e| e.to_string())?;
        let all = (0, data.len());
        let ch = |n: &str| data.channel(n, 1.0, 0.0, all).map_err(|e| e.to_string());
        let ch = [ch("steering")?, ch("throttle")?, ch("braking")?];
        Ok(Driver { data, ch })
    }

    /// The last time of the file.
    pub fn end(&self) -> f64 {
        self.data.span().1
    }

    /// `(steering, throttle, braking)` at `t`, linear between rows, held beyond.
    pub fn at(&self, t: f64, hint: &mut usize) -> [f64; 3] {
        self.ch.map(|c| self.data.at(&c, t, hint))
    }
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Trace {
    /// The scenario's name.
    pub name: String,
    /// The car.
    pub model: Model,
    /// Their column names ([`Model::columns`]).
    pub columns: &'static [&'static str],
    /// One row per output time, in the order of `columns`.
    pub rows: Vec<Vec<f64>>,
    /// Counts of the integrator.
    pub stats: Stats,
    /// Steps taken (samples of the inputs).
    pub steps: u64,
    /// Wall time of the integration \[s\].
    pub wall: f64,
}

/// One column of a trace against their output ([`Trace::agreement`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Agreement {
    /// Their column name.
    pub column: &'static str,
    /// The largest |ours − theirs| over the rows (the first excepted).
    pub max_error: f64,
    /// Their signal's range, max − min.
    pub range: f64,
    /// `max_error / range` (0 or ∞ for a constant signal: equal or not); ∞ when a
    /// compared cell of either trace is not finite.
    pub relative: f64,
    /// The first compared row (0-based, the first data row is 0) where either trace is
    /// not finite, and whose: `"symdyn"` or `"theirs"`. Such a row is a disagreement.
    pub non_finite: Option<(usize, &'static str)>,
}

/// Why a run could not be made.
#[derive(Clone, Debug, PartialEq)]
pub struct Error(pub String);

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

impl Scenario {
    /// Parses a scenario (`origin` names it in errors) and checks it.
    pub fn parse(origin: &str, text: &str) -> Result<Scenario, Error> {
        let sc: Scenario = toml::from_str(text).map_err(|e| Error(format!("{origin}: {e}")))?;
        sc.check().map_err(|e| Error(format!("{origin}: {e}")))?;
        Ok(sc)
    }

    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, Error> {
        Scenario::load_with(path, &[])
    }

    /// The `--set` pairs of an integrator and step given on the command line.
    pub fn integrator_sets(method: Option<Method>, dt: Option<f64>) -> Vec<(String, String)> {
        let mut set = Vec::new();
        if let Some(m) = method {
            set.push(("integrator.method".into(), format!("\"{m}\"")));
        }
        if let Some(dt) = dt {
            set.push(("integrator.dt".into(), format!("{dt:?}")));
        }
        set
    }

    /// Reads a scenario file with `--set KEY=VALUE` overrides (dotted keys for tables:
    /// `integrator.dt=0.0005`, `params.veh_m=1700`) and checks it.
    pub fn load_with(path: &Path, set: &[(String, String)]) -> Result<Scenario, Error> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error(format!("{origin}: {e}")))?;
        if set.is_empty() {
            return Scenario::parse(&origin, &text);
        }
        let mut table: toml::Table =
            toml::from_str(&text).map_err(|e| Error(format!("{origin}: {e}")))?;
        for (k, v) in set {
            let path: Vec<&str> = k.split('.').collect();
            // A `--set` integer for a float key is a float (no integer keys here).
            let value = match crate::scenario::parse_value(v) {
                toml::Value::Integer(i) => toml::Value::Float(i as f64),
                other => other,
            };
            crate::scenario::set_path(&mut table, &path, value)
                .map_err(|m| Error(format!("--set {k}={v}: {m}")))?;
        }
        let sc = Scenario::deserialize(toml::Value::Table(table))
            .map_err(|e| Error(format!("{origin} with --set: {}", e.message())))?;
        sc.check().map_err(|e| Error(format!("{origin}: {e}")))?;
        Ok(sc)
    }

    /// Whether `which` is a TOML file of an LFDM scenario.
    pub fn is_lfdm_file(which: &str) -> bool {
        which.ends_with(".toml")
            && std::fs::read_to_string(which).is_ok_and(|t| Scenario::is_lfdm(&t))
    }

    /// Whether a TOML text is an LFDM scenario (its `model` names an LFDM car).
    pub fn is_lfdm(text: &str) -> bool {
        toml::from_str::<toml::Table>(text)
            .ok()
            .and_then(|t| t.get("model").and_then(|m| m.as_str().map(str::to_string)))
            .is_some_and(|m| Model::from_name(&m).is_some())
    }

    fn check(&self) -> Result<(), String> {
        let g = &self.gearbox;
        if g.upshift_rpm.is_empty() || g.upshift_rpm.len() != g.downshift_rpm.len() {
            return Err(format!(
                "gearbox: upshift_rpm and downshift_rpm need one entry per gear (got {} and {})",
                g.upshift_rpm.len(),
                g.downshift_rpm.len()
            ));
        }
        if let Some(v) = g
            .upshift_rpm
            .iter()
            .chain(&g.downshift_rpm)
            .find(|v| !v.is_finite())
        {
            return Err(format!("gearbox: {v} is not a speed"));
        }
        let i = &self.integrator;
        if !(i.dt.is_finite() && i.dt > 0.0) {
            return Err(format!(
                "integrator.dt: must be a positive number of seconds, got {}",
                i.dt
            ));
        }
        if !(self.output_hz.is_finite() && self.output_hz > 0.0) {
            return Err(format!(
                "output_hz: must be positive, got {}",
                self.output_hz
            ));
        }
        let per = 1.0 / (self.output_hz * i.dt);
        if (per - per.round()).abs() > 1e-9 || per.round() < 1.0 {
            return Err(format!(
                "output_hz: {} Hz is not a whole number of {} s steps",
                self.output_hz, i.dt
            ));
        }
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0 && d <= crate::scenario::MAX_DURATION) {
                return Err(format!(
                    "duration: must be in (0, {}] s, got {d}",
                    crate::scenario::MAX_DURATION
                ));
            }
        }
        Ok(())
    }

    /// The number of gears: the shift map's rows.
    fn gears(&self) -> usize {
        self.gearbox.upshift_rpm.len()
    }
}

/// Runs a scenario.
pub fn run(sc: &Scenario) -> Result<Trace, Error> {
    match sc.model {
        Model::Lfdm18Sedan => run_car(&crate::lfdm_car!(lfdm18_sedan), sc),
        Model::Lfdm18Hmmwv => run_car(&crate::lfdm_car!(lfdm18_hmmwv), sc),
        Model::Lfdm24Sedan => run_car(&crate::lfdm_car!(lfdm24_sedan), sc),
        Model::Lfdm24Hmmwv => run_car(&crate::lfdm_car!(lfdm24_hmmwv), sc),
    }
}

/// Checks `sc`'s parameter file and overrides against its car (names, bounds) without
/// running it.
pub fn check_params(sc: &Scenario) -> Result<(), Error> {
    match sc.model {
        Model::Lfdm18Sedan => params_of(&crate::lfdm_car!(lfdm18_sedan), sc).map(drop),
        Model::Lfdm18Hmmwv => params_of(&crate::lfdm_car!(lfdm18_hmmwv), sc).map(drop),
        Model::Lfdm24Sedan => params_of(&crate::lfdm_car!(lfdm24_sedan), sc).map(drop),
        Model::Lfdm24Hmmwv => params_of(&crate::lfdm_car!(lfdm24_hmmwv), sc).map(drop),
    }
}

/// The parameter vector of `car` for `sc`: the defaults, the file, the overrides, then
/// the spec's bounds.
pub fn params_of<Pa, const N: usize, const M: usize, const P: usize, const O: usize>(
    car: &Car<Pa, N, M, P, O>,
    sc: &Scenario,
) -> Result<Pa, Error> {
    let mut p = car.defaults;
    if let Some(f) = &sc.params_file {
        for (k, v) in crate::params::load(Path::new(f), car.param_names)? {
            p[k] = v;
        }
    }
    for (name, &v) in &sc.params {
        let k = car
            .param_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| {
                Error(crate::params::unknown(
                    &format!("params.{name}"),
                    name,
                    car.param_names,
                ))
            })?;
        p[k] = v;
    }
    let p = (car.params)(&p);
    (car.validate)(&p).map_err(|(k, m)| Error(format!("{}: {m}", car.param_names[k])))?;
    Ok(p)
}

/// The car as a [`System`] at held inputs.
pub struct CarSystem<
    'c,
    Pa: 'static,
    const N: usize,
    const M: usize,
    const P: usize,
    const O: usize,
> {
    /// The car.
    pub car: &'c Car<Pa, N, M, P, O>,
    /// Its parameters.
    pub p: Pa,
    /// The inputs, held over a step.
    pub u: [f64; M],
    /// The outputs of the last `rhs` evaluation (their loop reads them at the state
    /// the step starts from).
    pub y: [f64; O],
    /// Whether `rhs` and the outputs come from one evaluation (`rhs_and_outputs`): where
    /// the outputs need the tyre forces (the 24-DOF cars' jacking forces). Else `rhs`
    /// (simplified, the wide copy) and `outputs` apart, which is faster when the
    /// outputs are cheap.
    pub fused: bool,
}

impl<Pa, const N: usize, const M: usize, const P: usize, const O: usize> System<N>
    for CarSystem<'_, Pa, N, M, P, O>
{
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        if self.fused {
            (self.car.rhs_and_outputs)(t, x, &self.u, &self.p, dx, &mut self.y)
        } else {
            (self.car.rhs)(t, x, &self.u, &self.p, dx);
            (self.car.outputs)(t, x, &self.u, &self.p, &mut self.y)
        }
    }

    fn state_name(&self, i: usize) -> Option<&'static str> {
        self.car.state_names.get(i).copied()
    }

    fn positions(&self) -> &[usize] {
        self.car.positions
    }

    fn position_levels(&self) -> &[u8] {
        self.car.position_levels
    }

    fn position_rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) -> bool {
        (self.car.position_rhs)(t, x, &self.u, &self.p, dx);
        true
    }
}

/// Where each `lag_*` input comes from: the derivative of a state, or an output.
#[derive(Clone, Copy)]
enum Lag {
    Der(usize),
    Output(usize),
}

/// The wiring of a car's inputs and outputs to the loop: checked names, so that a spec
/// that breaks the convention is an error, not a wrong run.
struct Wiring {
    /// steering, throttle, braking, gear.
    driver: [usize; 4],
    lags: Vec<(usize, Lag)>,
    shift_speed: usize,
    engine_omega: usize,
    /// `(state, output)` of the `init_S` outputs.
    init: Vec<(usize, usize)>,
    /// `(state, output)` of the `reset_S` outputs: the state is set to 0 before a step
    /// where its output is positive (their tyre function zeroes a lifted wheel's states).
    resets: Vec<(usize, usize)>,
    columns: Vec<Source>,
}

fn wiring<Pa, const N: usize, const M: usize, const P: usize, const O: usize>(
    car: &Car<Pa, N, M, P, O>,
    columns: &[&str],
) -> Result<Wiring, Error> {
    let state = |n: &str| {
        car.state_names
            .iter()
            .position(|s| *s == n)
            .ok_or_else(|| Error(format!("{}: no state `{n}`", car.name)))
    };
    let output = |n: &str| {
        car.output_names
            .iter()
            .position(|s| *s == n)
            .ok_or_else(|| Error(format!("{}: no output `{n}`", car.name)))
    };
    let input = |n: &str| {
        car.input_names
            .iter()
            .position(|s| *s == n)
            .ok_or_else(|| Error(format!("{}: no input `{n}`", car.name)))
    };
    let driver = [
        input("steering")?,
        input("throttle")?,
        input("braking")?,
        input("gear")?,
    ];
    let mut lags = Vec::new();
    for (i, n) in car.input_names.iter().enumerate() {
        if let Some(q) = n.strip_prefix("lag_") {
            let src = match q.strip_prefix("der_") {
                Some(s) => Lag::Der(state(s)?),
                None => Lag::Output(output(q)?),
            };
            lags.push((i, src));
        } else if !driver.contains(&i) {
            return Err(Error(format!(
                "{}: input `{n}` is neither a driver input nor a `lag_` input",
                car.name
            )));
        }
    }
    let mut init = Vec::new();
    let mut resets = Vec::new();
    for (k, n) in car.output_names.iter().enumerate() {
        if let Some(s) = n.strip_prefix("init_") {
            init.push((state(s)?, k));
        }
        if let Some(s) = n.strip_prefix("reset_") {
            resets.push((state(s)?, k));
        }
    }
    let crank = car.state_names.iter().position(|s| *s == "w_crank");
    let mut cols = Vec::new();
    for c in columns {
        cols.push(match *c {
            "time" => Source::Time,
            "x" | "y" => Source::State(state(c)?),
            "vx" => Source::State(state("u")?),
            "vy" => Source::State(state("v")?),
            "ax" => Source::Der(state("u")?),
            "ay" => Source::Der(state("v")?),
            "roll" => Source::State(state("phi")?),
            "yaw" => Source::State(state("psi")?),
            "pitch" => Source::State(state("theta")?),
            "roll_rate" => Source::State(state("wx")?),
            "yaw_rate" => Source::State(state("wz")?),
            "pitch_rate" => Source::State(state("wy")?),
            "wlf" => Source::State(state("w_lf")?),
            "wrf" => Source::State(state("w_rf")?),
            "wlr" => Source::State(state("w_lr")?),
            "wrr" => Source::State(state("w_rr")?),
            "sp_tor" => Source::Zero,
            "current_gear" => Source::Gear,
            // With a torque converter the crank is a state (theirs after the step);
            // without one their crank speed is the one before the step.
            "engine_omega" => match crank {
                Some(i) => Source::State(i),
                None => Source::Engine,
            },
            other => return Err(Error(format!("no source for column `{other}`"))),
        });
    }
    Ok(Wiring {
        driver,
        lags,
        shift_speed: output("shift_speed")?,
        engine_omega: output("engine_omega")?,
        init,
        resets,
        columns: cols,
    })
}

/// Runs `sc` on `car`.
pub fn run_car<Pa, const N: usize, const M: usize, const P: usize, const O: usize>(
    car: &Car<Pa, N, M, P, O>,
    sc: &Scenario,
) -> Result<Trace, Error> {
    let p = params_of(car, sc)?;
    let driver = Driver::read(Path::new(&sc.inputs)).map_err(|e| Error(format!("inputs: {e}")))?;
    let t_end = sc.duration.unwrap_or_else(|| driver.end());
    let h = sc.integrator.dt;
    let method = sc.integrator.method;
    let columns = sc.model.columns();
    let wire = wiring(car, columns)?;
    let every = (1.0 / (sc.output_hz * h)).round() as u64;
    let mut sys = CarSystem {
        car,
        p,
        u: [0.0; M],
        y: [0.0; O],
        fused: matches!(sc.model, Model::Lfdm24Sedan | Model::Lfdm24Hmmwv),
    };
    let mut sie = SemiImplicitEuler::<N>::new(h);
    let mut other = if method == Method::SemiImplicitEuler {
        None
    } else {
        let (r, a) = method.default_tolerances();
        let spec = MethodSpec {
            method,
            dt: method.needs_step().then_some(h),
            rtol: sc.integrator.rtol.unwrap_or(r),
            atol: sc.integrator.atol.unwrap_or(a),
            // The crate generates no Jacobians of these cars (see model-spec/lfdm/SEPARATE).
            jacobian: JacobianSource::FiniteDifference,
        };
        Some(AnyIntegrator::<N>::new(&spec).map_err(|e| Error(format!("integrator: {e}")))?)
    };
    let mut x = [0.0; N];
    let mut y = [0.0; O];
    // The static states (their initialisation) from the `init_S` outputs.
    (car.outputs)(0.0, &x, &sys.u, &sys.p, &mut y);
    for &(s, k) in &wire.init {
        x[s] = y[k];
    }
    let mut t = 0.0;
    let mut gear = 0usize;
    let mut hint = 0;
    let mut k = [0.0; N];
    let mut rows = vec![vec![0.0; columns.len()]];
    let mut steps = 0u64;
    let gears = sc.gears();
    let t0 = std::time::Instant::now();
    // Their loop: `while t < t_end - step / 10`, time accumulated step by step.
    while t < t_end - h / 10.0 {
        let [st, th, br] = driver.at(t, &mut hint);
        let d = &wire.driver;
        sys.u[d[0]] = st;
        sys.u[d[1]] = th;
        sys.u[d[2]] = br;
        sys.u[d[3]] = gear as f64;
        // The step, the outputs of its first evaluation (at the state it starts from:
        // what their rhs leaves for the shift logic and the next step), and the resets
        // their tyre function makes: a state to zero is zeroed and the step made again.
        let x0 = x;
        step_once(&mut sys, &mut sie, other.as_mut(), t, h, &mut x, &mut k)
            .map_err(|e| Error(format!("{} at t = {t:.4} s: {e}", sc.name)))?;
        let reset = |s: usize, o: usize| sys.y[o] > 0.0 && x0[s] != 0.0;
        if wire.resets.iter().any(|&(s, o)| reset(s, o)) {
            x = x0;
            for &(s, o) in &wire.resets {
                if sys.y[o] > 0.0 {
                    x[s] = 0.0;
                }
            }
            step_once(&mut sys, &mut sie, other.as_mut(), t, h, &mut x, &mut k)
                .map_err(|e| Error(format!("{} at t = {t:.4} s: {e}", sc.name)))?;
        }
        let y = sys.y;
        let next = sc.gearbox.shift(gear.min(gears - 1), y[wire.shift_speed]);
        let engine = y[wire.engine_omega];
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error(format!(
                "{}: state `{}` is not finite at t = {:.4} s",
                sc.name,
                car.state_names[i],
                t + h
            )));
        }
        for &(i, src) in &wire.lags {
            sys.u[i] = match src {
                Lag::Der(s) => k[s],
                Lag::Output(o) => y[o],
            };
        }
        gear = next;
        t += h;
        steps += 1;
        if steps.is_multiple_of(every) {
            rows.push(
                wire.columns
                    .iter()
                    .map(|c| match *c {
                        Source::Time => t,
                        Source::State(i) => x[i],
                        Source::Der(i) => k[i],
                        Source::Zero => 0.0,
                        Source::Gear => (gear + 1) as f64,
                        Source::Engine => engine,
                    })
                    .collect(),
            );
        }
    }
    let stats = match &other {
        None => sie.stats(),
        Some(i) => i.stats(),
    };
    Ok(Trace {
        name: sc.name.clone(),
        model: sc.model,
        columns,
        rows,
        stats,
        steps,
        wall: t0.elapsed().as_secs_f64(),
    })
}

/// One step of `h` from `(t, x)`: semi-implicit Euler, or `other` over the step with the
/// inputs held; `k` gets `f` at the start (and `sys.y` the outputs there).
fn step_once<Pa, const N: usize, const M: usize, const P: usize, const O: usize>(
    sys: &mut CarSystem<'_, Pa, N, M, P, O>,
    sie: &mut SemiImplicitEuler<N>,
    other: Option<&mut AnyIntegrator<N>>,
    t: f64,
    h: f64,
    x: &mut [f64; N],
    k: &mut [f64; N],
) -> Result<(), symdyn_runtime::SimError> {
    match other {
        None => {
            sie.advance(sys, t, x, h);
            *k = *sie.derivative();
        }
        Some(int) => {
            sys.rhs(t, x, k);
            let y = sys.y;
            int.input_changed();
            let (mut tt, stop) = (t, t + h);
            while tt < stop {
                int.step(sys, &mut tt, x, stop)?;
            }
            sys.y = y;
        }
    }
    Ok(())
}

/// `v` as C++'s `std::ostream << double` prints it by default (`%g`, six significant
/// digits): their output format.
pub fn format_g(v: f64) -> String {
    if v == 0.0 {
        return if v.is_sign_negative() { "-0" } else { "0" }.into();
    }
    if !v.is_finite() {
        return if v.is_nan() {
            "nan".into()
        } else if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    // The exponent of v rounded to six significant digits decides the style.
    let sci = format!("{v:.5e}");
    let (mant, exp) = sci.split_once('e').expect("an exponent");
    let exp: i32 = exp.parse().expect("an integer exponent");
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if !(-4..6).contains(&exp) {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip(mant), exp.abs())
    } else {
        let decimals = (5 - exp).max(0) as usize;
        strip(&format!("{v:.decimals$}"))
    }
}

impl Trace {
    /// The trace in their output format: a header line, then one line per row, every
    /// value followed by a space.
    pub fn to_lfdm(&self) -> String {
        let mut s = String::new();
        for c in self.columns {
            let _ = write!(s, "{c} ");
        }
        s.push('\n');
        for (i, r) in self.rows.iter().enumerate() {
            // Their first row is all zeros, whatever the initial state.
            for v in r {
                let v = if i == 0 { 0.0 } else { *v };
                let _ = write!(s, "{} ", format_g(v));
            }
            s.push('\n');
        }
        s
    }

    /// Every column against their output file's (`theirs`, by [`read_lfdm`]), row by
    /// row: the largest difference and its share of their signal's range. Their first
    /// row is zeros whatever the state, so it is not compared. A column they lack, or
    /// a different row count, is an error naming it.
    pub fn agreement(&self, theirs: &BTreeMap<String, Vec<f64>>) -> Result<Vec<Agreement>, Error> {
        let mut out = Vec::with_capacity(self.columns.len());
        for &c in self.columns {
            let want = theirs
                .get(c)
                .ok_or_else(|| Error(format!("their file has no column `{c}`")))?;
            let got = self.column(c).unwrap_or_default();
            if got.len() != want.len() {
                return Err(Error(format!(
                    "column `{c}`: {} rows here, {} in their file (same output rate and duration?)",
                    got.len(),
                    want.len()
                )));
            }
            // `f64::min`/`max` drop NaN: the non-finite cells are found first, so that an
            // all-NaN column cannot read as a constant one that agrees.
            let non_finite = got
                .iter()
                .zip(want)
                .enumerate()
                .skip(1)
                .find_map(|(i, (g, w))| {
                    if !g.is_finite() {
                        Some((i, "symdyn"))
                    } else if !w.is_finite() {
                        Some((i, "theirs"))
                    } else {
                        None
                    }
                });
            let (lo, hi) = want
                .iter()
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let range = (hi - lo).max(0.0);
            let max_error = got
                .iter()
                .zip(want)
                .skip(1)
                .filter(|(g, w)| g.is_finite() && w.is_finite())
                .map(|(g, w)| (g - w).abs())
                .fold(0.0, f64::max);
            // A signal their six digits print as constant (yaw rate on a straight
            // acceleration) has no range: rounding of the order of 1e-15 is agreement.
            let relative = if non_finite.is_some() {
                f64::INFINITY
            } else if range > 0.0 {
                max_error / range
            } else if max_error > 1e-12 {
                f64::INFINITY
            } else {
                0.0
            };
            out.push(Agreement {
                column: c,
                max_error,
                range,
                relative,
                non_finite,
            });
        }
        Ok(out)
    }

    /// The column `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| *c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Writes `DIR/NAME_lfdm.csv` (their format) and `DIR/NAME.csv` (comma separated,
    /// full precision); returns the paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, Error> {
        std::fs::create_dir_all(dir).map_err(|e| Error(format!("{}: {e}", dir.display())))?;
        let theirs = dir.join(format!("{}_lfdm.csv", self.name));
        crate::output::write_atomic(&theirs, self.to_lfdm().as_bytes())
            .map_err(|e| Error(e.to_string()))?;
        let mut csv = self.columns.join(",");
        csv.push('\n');
        for r in &self.rows {
            let line: Vec<String> = r.iter().map(|v| format!("{v:?}")).collect();
            csv.push_str(&line.join(","));
            csv.push('\n');
        }
        let ours = dir.join(format!("{}.csv", self.name));
        crate::output::write_atomic(&ours, csv.as_bytes()).map_err(|e| Error(e.to_string()))?;
        Ok(vec![ours, theirs])
    }

    /// The summary as sweep metrics: end position, speed and yaw, peaks of the lateral
    /// acceleration, yaw rate and roll, the last gear, steps and timing.
    pub fn metrics(&self) -> Vec<crate::sim::Metric> {
        let col = |n: &str| self.column(n).unwrap_or_default();
        let last = |n: &str| col(n).last().copied().unwrap_or(f64::NAN);
        let peak = |n: &str| col(n).iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let deg = 180.0 / std::f64::consts::PI;
        let m = |name, value, unit| crate::sim::Metric { name, value, unit };
        let sim = last("time");
        vec![
            m("x_end", last("x"), "m"),
            m("y_end", last("y"), "m"),
            m("vx_end", last("vx"), "m/s"),
            m("yaw_end", last("yaw") * deg, "deg"),
            m("ay_max", peak("ay"), "m/s^2"),
            m("yaw_rate_max", peak("yaw_rate") * deg, "deg/s"),
            m("roll_max", peak("roll") * deg, "deg"),
            m("gear_end", last("current_gear"), ""),
            m("steps", self.steps as f64, ""),
            m("wall", self.wall, "s"),
            m("real_time_factor", sim / self.wall.max(1e-12), ""),
        ]
    }

    /// A short summary: the end state, the largest lateral acceleration, the speed.
    pub fn summary(&self) -> String {
        let col = |n: &str| self.columns.iter().position(|c| *c == n).unwrap_or(0);
        let last = |n: &str| self.rows.last().map_or(0.0, |r| r[col(n)]);
        let ay_max = self
            .rows
            .iter()
            .map(|r| r[col("ay")].abs())
            .fold(0.0, f64::max);
        let sim = last("time");
        format!(
            "{} ({}): {sim:.2} s simulated in {:.1} ms ({:.0}x real time), {} steps\n  end: x {:.2} m, y {:.2} m, vx {:.2} m/s, yaw {:.3} rad, gear {}\n  max |ay| {:.2} m/s^2\n",
            self.name,
            self.model.name(),
            self.wall * 1e3,
            sim / self.wall.max(1e-12),
            self.steps,
            last("x"),
            last("y"),
            last("vx"),
            last("yaw"),
            last("current_gear"),
            ay_max
        )
    }
}

/// Their output file (`*_hi.csv`, or ours in their format) as columns by name.
pub fn read_lfdm(path: &Path) -> Result<BTreeMap<String, Vec<f64>>, Error> {
    let text =
        std::fs::read_to_string(path).map_err(|e| Error(format!("{}: {e}", path.display())))?;
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .ok_or_else(|| Error(format!("{}: empty", path.display())))?
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); head.len()];
    for (n, l) in lines.enumerate() {
        let vals: Vec<&str> = l.split_whitespace().collect();
        if vals.is_empty() {
            continue;
        }
        if vals.len() != head.len() {
            return Err(Error(format!(
                "{}:{}: {} values for {} columns",
                path.display(),
                n + 2,
                vals.len(),
                head.len()
            )));
        }
        for (c, v) in cols.iter_mut().zip(vals) {
            c.push(v.parse().map_err(|_| {
                Error(format!(
                    "{}:{}: `{v}` is not a number",
                    path.display(),
                    n + 2
                ))
            })?);
        }
    }
    Ok(head.into_iter().zip(cols).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_as_cpp_streams_print_them() {
        for (v, s) in [
            (0.01, "0.01"),
            (1.0, "1"),
            (-0.0, "-0"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (0.0001, "0.0001"),
            (0.00001234, "1.234e-05"),
            (1.23456789, "1.23457"),
            (-2.5e-7, "-2.5e-07"),
            (999999.5, "1e+06"),
            (9.999995, "10"),
            (100.0, "100"),
        ] {
            assert_eq!(format_g(v), s, "{v}");
        }
    }

    #[test]
    fn shifting_follows_their_map() {
        let g = Gearbox {
            upshift_rpm: vec![4500.0, 4500.0, 4500.0],
            downshift_rpm: vec![1200.0, 1200.0, 1400.0],
        };
        let rpm = std::f64::consts::PI / 30.0;
        assert_eq!(g.shift(0, 4600.0 * rpm), 1);
        assert_eq!(g.shift(2, 4600.0 * rpm), 2, "no gear above the last");
        assert_eq!(g.shift(1, 1000.0 * rpm), 0);
        assert_eq!(g.shift(0, 1000.0 * rpm), 0, "no gear below the first");
        assert_eq!(g.shift(2, 1300.0 * rpm), 1);
        assert_eq!(g.shift(1, 3000.0 * rpm), 1);
    }
}
