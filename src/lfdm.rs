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
use symdyn_models as models;
use symdyn_runtime::{
    AnyIntegrator, Integrator, JacobianSource, Method, MethodSpec, SemiImplicitEuler, Stats,
    System,
};

use crate::measured::Data;

/// The columns of their output file, in their order.
pub const COLUMNS: [&str; 18] = [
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

/// The inputs every car has, in this order.
pub const INPUTS: [&str; 6] = [
    "steering", "throttle", "braking", "gear", "udot_lag", "vdot_lag",
];

/// One generated car: its functions with the parameters as an array.
pub struct Car<const N: usize, const P: usize> {
    /// Model name.
    pub name: &'static str,
    /// State names, in the order of `x`.
    pub state_names: &'static [&'static str; N],
    /// Parameter names.
    pub param_names: &'static [&'static str; P],
    /// The spec's defaults.
    pub defaults: [f64; P],
    /// The `#[position]` states.
    pub positions: &'static [usize],
    /// Their stages.
    pub position_levels: &'static [u8],
    /// `rhs(t, x, u, p, dx)`.
    pub rhs: fn(f64, &[f64; N], &[f64; 6], &[f64; P], &mut [f64; N]),
    /// The position rows of `rhs` only.
    pub position_rhs: fn(f64, &[f64; N], &[f64; 6], &[f64; P], &mut [f64; N]),
    /// The state Jacobian, dense.
    pub jacobian: fn(f64, &[f64; N], &[f64; 6], &[f64; P], &mut [[f64; N]; N]),
    /// `outputs`: `engine_omega`, `shift_speed`.
    pub outputs: fn(f64, &[f64; N], &[f64; 6], &[f64; P], &mut [f64; 2]),
    /// The spec's parameter bounds: `Err((index, message))` for the first one outside.
    pub validate: fn(&[f64; P]) -> Result<(), (usize, String)>,
}

macro_rules! car {
    ($m:ident) => {{
        use models::$m as m;
        Car::<{ m::N_STATES }, { m::N_PARAMS }> {
            name: stringify!($m),
            state_names: &m::STATE_NAMES,
            param_names: &m::PARAM_NAMES,
            defaults: m::PARAM_DEFAULTS,
            positions: &m::POSITIONS,
            position_levels: &m::POSITION_LEVELS,
            rhs: |t, x, u, p, dx| m::rhs(t, x, u, &m::Params::from_array(p), dx),
            position_rhs: |t, x, u, p, dx| {
                m::position_rhs(t, x, u, &m::Params::from_array(p), dx)
            },
            jacobian: |t, x, u, p, j| m::jacobian(t, x, u, &m::Params::from_array(p), j),
            outputs: |t, x, u, p, y| m::outputs(t, x, u, &m::Params::from_array(p), y),
            validate: |p| {
                m::Params::from_array(p)
                    .validate()
                    .map_err(|e| (e.index, e.to_string()))
            },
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
}

impl Model {
    /// Every car.
    pub const ALL: [Model; 2] = [Model::Lfdm18Sedan, Model::Lfdm18Hmmwv];

    /// The generated model's name.
    pub fn name(self) -> &'static str {
        match self {
            Model::Lfdm18Sedan => "lfdm18_sedan",
            Model::Lfdm18Hmmwv => "lfdm18_hmmwv",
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
    /// Upshift speed per gear [rpm] (their `shiftMap` second column, or `upshiftRPM`).
    pub upshift_rpm: Vec<f64>,
    /// Downshift speed per gear [rpm].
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
    /// The method's name.
    #[serde(default = "default_method")]
    pub method: String,
    /// The sample period of the inputs, the shift logic and the lagged accelerations;
    /// the fixed step of a fixed-step method \[s\].
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Relative tolerance of an adaptive method.
    pub rtol: Option<f64>,
    /// Absolute tolerance of an adaptive method.
    pub atol: Option<f64>,
}

fn default_method() -> String {
    "semi-implicit-euler".into()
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
    /// One row per output time, in [`COLUMNS`] order.
    pub rows: Vec<[f64; 18]>,
    /// Counts of the integrator.
    pub stats: Stats,
    /// Steps taken (samples of the inputs).
    pub steps: u64,
    /// Wall time of the integration \[s\].
    pub wall: f64,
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
        let sc: Scenario =
            toml::from_str(text).map_err(|e| Error(format!("{origin}: {e}")))?;
        sc.check().map_err(|e| Error(format!("{origin}: {e}")))?;
        Ok(sc)
    }

    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error(format!("{}: {e}", path.display())))?;
        Scenario::parse(&path.display().to_string(), &text)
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
        let m: Method = i
            .method
            .parse()
            .map_err(|e| format!("integrator.method: {e}"))?;
        let _ = m;
        if !(self.output_hz.is_finite() && self.output_hz > 0.0) {
            return Err(format!("output_hz: must be positive, got {}", self.output_hz));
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

    /// The gear count of the car, from the model's gear table as the gearbox sees it.
    fn gears(&self) -> usize {
        self.gearbox.upshift_rpm.len()
    }
}

/// Runs a scenario.
pub fn run(sc: &Scenario) -> Result<Trace, Error> {
    match sc.model {
        Model::Lfdm18Sedan => run_car(&car!(lfdm18_sedan), sc),
        Model::Lfdm18Hmmwv => run_car(&car!(lfdm18_hmmwv), sc),
    }
}

/// The parameter vector of `car` for `sc`: the defaults, the file, the overrides, then
/// the spec's bounds.
pub fn params_of<const N: usize, const P: usize>(
    car: &Car<N, P>,
    sc: &Scenario,
) -> Result<[f64; P], Error> {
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
                Error(crate::params::unknown(&format!("params.{name}"), name, car.param_names))
            })?;
        p[k] = v;
    }
    (car.validate)(&p).map_err(|(k, m)| Error(format!("{}: {m}", car.param_names[k])))?;
    Ok(p)
}

/// The car as a [`System`] at held inputs.
struct CarSystem<'c, const N: usize, const P: usize> {
    car: &'c Car<N, P>,
    p: [f64; P],
    u: [f64; 6],
}

impl<const N: usize, const P: usize> System<N> for CarSystem<'_, N, P> {
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        (self.car.rhs)(t, x, &self.u, &self.p, dx)
    }

    fn jacobian(&mut self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) -> bool {
        (self.car.jacobian)(t, x, &self.u, &self.p, jac);
        true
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

/// Runs `sc` on `car`.
pub fn run_car<const N: usize, const P: usize>(
    car: &Car<N, P>,
    sc: &Scenario,
) -> Result<Trace, Error> {
    let p = params_of(car, sc)?;
    let driver = Driver::read(Path::new(&sc.inputs)).map_err(|e| Error(format!("inputs: {e}")))?;
    let t_end = sc.duration.unwrap_or_else(|| driver.end());
    let h = sc.integrator.dt;
    let method: Method = sc.integrator.method.parse().map_err(|e| Error(format!("{e}")))?;
    let idx = |n: &str| {
        car.state_names
            .iter()
            .position(|s| *s == n)
            .ok_or_else(|| Error(format!("{}: no state `{n}`", car.name)))
    };
    let cols = [
        "x", "y", "u", "v", "phi", "psi", "wx", "wz", "w_lf", "w_rf", "w_lr", "w_rr",
    ]
    .map(idx);
    let mut ix = [0usize; 12];
    for (k, c) in cols.into_iter().enumerate() {
        ix[k] = c?;
    }
    let (iu, iv) = (ix[2], ix[3]);
    let crank = car.state_names.iter().position(|s| *s == "w_crank");
    let every = (1.0 / (sc.output_hz * h)).round() as u64;
    let mut sys = CarSystem { car, p, u: [0.0; 6] };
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
            jacobian: JacobianSource::Analytic,
        };
        Some(AnyIntegrator::<N>::new(&spec).map_err(|e| Error(format!("integrator: {e}")))?)
    };
    let mut x = [0.0; N];
    let mut t = 0.0;
    let mut gear = 0usize;
    let mut lag = [0.0; 2];
    let mut hint = 0;
    let mut y = [0.0; 2];
    let mut k = [0.0; N];
    let mut rows = vec![[0.0; 18]];
    let mut steps = 0u64;
    let gears = sc.gears();
    let t0 = std::time::Instant::now();
    // Their loop: `while t < t_end - step / 10`, time accumulated step by step.
    while t < t_end - h / 10.0 {
        let [st, th, br] = driver.at(t, &mut hint);
        sys.u = [st, th, br, gear as f64, lag[0], lag[1]];
        // The shift for the next step, from the state before this one (as their rhs).
        (car.outputs)(t, &x, &sys.u, &sys.p, &mut y);
        let next = sc.gearbox.shift(gear.min(gears - 1), y[1]);
        let engine = y[0];
        match other.as_mut() {
            None => {
                sie.advance(&mut sys, t, &mut x, h);
                k = *sie.derivative();
            }
            Some(int) => {
                sys.rhs(t, &x, &mut k);
                int.input_changed();
                let (mut tt, stop) = (t, t + h);
                while tt < stop {
                    int.step(&mut sys, &mut tt, &mut x, stop).map_err(|e| {
                        Error(format!("{} at t = {tt:.4} s: {e}", sc.name))
                    })?;
                }
            }
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error(format!(
                "{}: state `{}` is not finite at t = {:.4} s",
                sc.name,
                car.state_names[i],
                t + h
            )));
        }
        lag = [k[iu], k[iv]];
        gear = next;
        t += h;
        steps += 1;
        if steps % every == 0 {
            let s = |i: usize| x[ix[i]];
            rows.push([
                t,
                s(0),
                s(1),
                s(2),
                s(3),
                lag[0],
                lag[1],
                s(4),
                s(5),
                s(6),
                s(7),
                s(8),
                s(9),
                s(10),
                s(11),
                0.0,
                (gear + 1) as f64,
                crank.map_or(engine, |i| x[i]),
            ]);
        }
    }
    let stats = match &other {
        None => sie_stats(&sie),
        Some(i) => i.stats(),
    };
    Ok(Trace {
        name: sc.name.clone(),
        model: sc.model,
        rows,
        stats,
        steps,
        wall: t0.elapsed().as_secs_f64(),
    })
}

fn sie_stats<const N: usize>(s: &SemiImplicitEuler<N>) -> Stats {
    Integrator::stats(s)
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
    if exp < -4 || exp >= 6 {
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
        for c in COLUMNS {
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

    /// The column `name` of [`COLUMNS`].
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = COLUMNS.iter().position(|c| *c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Writes `DIR/NAME_lfdm.csv` (their format) and `DIR/NAME.csv` (comma separated,
    /// full precision); returns the paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, Error> {
        std::fs::create_dir_all(dir).map_err(|e| Error(format!("{}: {e}", dir.display())))?;
        let theirs = dir.join(format!("{}_lfdm.csv", self.name));
        crate::output::write_atomic(&theirs, self.to_lfdm().as_bytes())
            .map_err(|e| Error(e.to_string()))?;
        let mut csv = COLUMNS.join(",");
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

    /// A short summary: the end state, the largest lateral acceleration, the speed.
    pub fn summary(&self) -> String {
        let last = self.rows.last().copied().unwrap_or([0.0; 18]);
        let ay_max = self.rows.iter().map(|r| r[6].abs()).fold(0.0, f64::max);
        let sim = last[0];
        format!(
            "{} ({}): {sim:.2} s simulated in {:.1} ms ({:.0}x real time), {} steps\n  end: x {:.2} m, y {:.2} m, vx {:.2} m/s, yaw {:.3} rad, gear {}\n  max |ay| {:.2} m/s^2\n",
            self.name,
            self.model.name(),
            self.wall * 1e3,
            sim / self.wall.max(1e-12),
            self.steps,
            last[1],
            last[2],
            last[3],
            last[8],
            last[16],
            ay_max
        )
    }
}

/// Their output file (`*_hi.csv`, or ours in their format) as columns by name.
pub fn read_lfdm(path: &Path) -> Result<BTreeMap<String, Vec<f64>>, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error(format!("{}: {e}", path.display())))?;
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
                Error(format!("{}:{}: `{v}` is not a number", path.display(), n + 2))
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
            (3.14159265, "3.14159"),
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
