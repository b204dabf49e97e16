//! Scenarios: TOML files (serde) describing a manoeuvre on the 14-DOF car. The reference
//! ones are embedded in the binary (`scenarios/*.toml`); any other file can be given by
//! path. Unknown keys are errors that name the key and list the accepted ones (serde's
//! `deny_unknown_fields`), and values are checked after parsing, each error naming its
//! key.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;
use symdyn_runtime::Method;

use crate::error::{KeyError, ScenarioError};
use crate::vehicle::{Variant, Vehicle};

/// The reference scenarios: (name, TOML text).
pub const EMBEDDED: &[(&str, &str)] = &[
    ("dlc80", include_str!("../../scenarios/dlc80.toml")),
    ("dlc50", include_str!("../../scenarios/dlc50.toml")),
    (
        "dlc80_nmpc",
        include_str!("../../scenarios/dlc80_nmpc.toml"),
    ),
    ("iso3888_2", include_str!("../../scenarios/iso3888_2.toml")),
    (
        "step_steer_30",
        include_str!("../../scenarios/step_steer_30.toml"),
    ),
    (
        "step_steer_180",
        include_str!("../../scenarios/step_steer_180.toml"),
    ),
    (
        "pitch_bump",
        include_str!("../../scenarios/pitch_bump.toml"),
    ),
    (
        "sine_steer",
        include_str!("../../scenarios/sine_steer.toml"),
    ),
    ("j_turn", include_str!("../../scenarios/j_turn.toml")),
    (
        "braking_in_turn",
        include_str!("../../scenarios/braking_in_turn.toml"),
    ),
    (
        "braking_to_standstill",
        include_str!("../../scenarios/braking_to_standstill.toml"),
    ),
];

/// The longest scenario \[s\].
pub const MAX_DURATION: f64 = 3600.0;
/// The most trace rows (control periods) of one run.
pub const MAX_ROWS: f64 = 2.0e6;

/// The default job of `cargo run --release`.
pub const DEFAULT: &str = "dlc80";

/// A manoeuvre on `vehicle14`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (the CSV and plots are named after it).
    pub name: String,
    /// One line on what it shows.
    #[serde(default)]
    pub description: String,
    /// The vehicle model family (only `vehicle14`: scenarios drive the 14-DOF car).
    #[serde(default)]
    pub model: ModelFamily,
    /// The tyre model.
    #[serde(default = "default_variant")]
    pub variant: Variant,
    /// A model compiled at run time in the place of the variant's car (not a key of the
    /// file: `--model FILE.model`).
    #[serde(skip)]
    pub car: Option<CarModel>,
    /// Simulated time \[s\].
    pub duration: f64,
    /// Initial (and cruise) speed [km/h].
    pub speed_kmh: f64,
    /// Controller sample period \[s\]: the driver, cruise control and ARC run at this
    /// rate and hold their outputs in between (as on an ECU). Raised to the integrator's
    /// fixed step when that is longer.
    #[serde(default = "default_control_dt")]
    pub control_dt: f64,
    /// The integrator.
    #[serde(default)]
    pub integrator: IntegratorCfg,
    /// Parameter overrides by name (`k_s_f = 40000.0`).
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// Initial-state overrides by name, applied after the speed.
    #[serde(default)]
    pub initial: BTreeMap<String, f64>,
    /// The steering input.
    #[serde(default)]
    pub steer: Steer,
    /// The path-following driver (used when `steer.kind = "driver"`).
    #[serde(default)]
    pub driver: Driver,
    /// ISO 3888-1 double lane change geometry (required by the driver).
    pub lane_change: Option<LaneChange>,
    /// PI speed control on drive torque.
    #[serde(default)]
    pub cruise: Cruise,
    /// Brake application.
    pub brake: Option<Brake>,
    /// Road profile.
    pub road: Option<Road>,
    /// Active roll control.
    #[serde(default)]
    pub arc: ArcCfg,
    /// Electronic stability control.
    #[serde(default)]
    pub esc: EscCfg,
    /// The sideslip estimator (EKF) riding along on simulated sensors.
    #[serde(default)]
    pub estimator: EstimatorCfg,
    /// Step limit of the whole run.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Tyre property files per axle (the .tir variants: `tir` for MF 6.1/6.2, `tir52` for
    /// MF 5.2 and PAC2002, chosen from the files when `variant` is not given).
    pub tyres: Option<TyresCfg>,
    /// Measured inputs: steer and speed profile from a CSV, the initial state from it.
    pub inputs: Option<MeasuredInputs>,
}

/// `[inputs]`: the car driven along a measurement. Run time 0 is data time `start`; the
/// steering-wheel angle (or the road-wheel angle, turned into one by the steering ratio
/// `i_s`) and the speed profile are interpolated linearly in the data; the speed profile
/// replaces the cruise control's constant target, its slope the feed-forward, and
/// braking below the profile goes through the brakes (60 % front).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MeasuredInputs {
    /// The CSV (`.csv` or `.csv.gz`), relative to the working directory.
    pub file: String,
    /// Its time column.
    pub time: String,
    /// Data time at run time 0 \[s\] (default: the first row).
    pub start: Option<f64>,
    /// Steering-wheel angle \[rad\] = scale · column + offset.
    pub steer: Option<crate::fit::ChannelCfg>,
    /// Mean road-wheel angle \[rad\] = scale · column + offset (× `i_s` on the wheel).
    pub road_wheel_steer: Option<crate::fit::ChannelCfg>,
    /// Speed profile \[m/s\] = scale · column + offset.
    pub speed: Option<crate::fit::ChannelCfg>,
    /// State name → channel: the state at `start` (after `[initial]`).
    #[serde(default)]
    pub initial: BTreeMap<String, crate::fit::ChannelCfg>,
}

/// `[tyres]`: a .tir file per axle, mirrored left to right by its `TYRESIDE`; an axle
/// without a file keeps the variant's default coefficients.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TyresCfg {
    /// The front tyre's property file (relative paths from the working directory).
    pub front: Option<String>,
    /// The rear tyre's property file.
    pub rear: Option<String>,
}

impl TyresCfg {
    /// The files given, with their keys and the parameter records they fill.
    fn axles(&self) -> impl Iterator<Item = (&'static str, &'static str, &str)> {
        [
            ("tyres.front", "tyre_f_", &self.front),
            ("tyres.rear", "tyre_r_", &self.rear),
        ]
        .into_iter()
        .filter_map(|(k, r, f)| f.as_deref().map(|f| (k, r, f)))
    }

    /// The reader's warnings of `t`, the file of `key`, each led by the key and file.
    fn labelled(key: &str, t: &crate::tyre::Tyre) -> Vec<String> {
        t.warnings
            .iter()
            .map(|w| format!("{key} ({}): {w}", t.path))
            .collect()
    }

    /// The readers' warnings of the files, each led by its key and file; a file that
    /// does not read gives none (the run's error says why).
    pub fn warnings(&self) -> Vec<String> {
        self.load()
            .map(|v| {
                v.iter()
                    .flat_map(|(k, _, t)| TyresCfg::labelled(k, t))
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Reads the files (checked: syntax, model, units, physics).
    pub fn load(&self) -> Result<Vec<(&'static str, &'static str, crate::tyre::Tyre)>, KeyError> {
        self.axles()
            .map(|(k, r, f)| {
                crate::tyre::load(std::path::Path::new(f))
                    .map(|t| (k, r, t))
                    .map_err(|e| KeyError::new(k, e.to_string()))
            })
            .collect()
    }
}

impl Scenario {
    /// Writes the coefficients of the `[tyres]` files into `p` (the variant's parameter
    /// vector, named by `names`); returns the readers' warnings, each led by its key and
    /// file, for the run's summary.
    pub fn apply_tyres(&self, names: &[&str], p: &mut [f64]) -> Result<Vec<String>, KeyError> {
        let Some(cfg) = &self.tyres else {
            return Ok(Vec::new());
        };
        let mut warnings = Vec::new();
        for (key, prefix, t) in cfg.load()? {
            warnings.extend(TyresCfg::labelled(key, &t));
            for (name, v) in names.iter().zip(p.iter_mut()) {
                if let Some(field) = name.strip_prefix(prefix) {
                    *v = t.get(field);
                }
            }
            if !names.iter().any(|n| n.starts_with(prefix)) {
                return Err(KeyError::new(
                    key,
                    format!(
                        "the variant `{}` has no tyre coefficients to fill",
                        self.variant
                    ),
                ));
            }
        }
        Ok(warnings)
    }

    /// The .tir variant that fits the `[tyres]` files (MF 5.2 and PAC2002 files need
    /// `tir52`, MF 6.x files `tir`); an error when they mix.
    fn tir_variant(&self) -> Result<Option<Variant>, KeyError> {
        let Some(cfg) = &self.tyres else {
            return Ok(None);
        };
        let mut found: Option<(Variant, &str)> = None;
        for (key, _, t) in cfg.load()? {
            let v = if t.model.star() {
                Variant::Tir52
            } else {
                Variant::Tir
            };
            if let Some((prev, pk)) = found {
                if prev != v {
                    return Err(KeyError::new(
                        key,
                        format!("this is {} and {pk} is not: both axles need the same Magic Formula family (6.x, or 5.2/PAC2002)", t.model.name()),
                    ));
                }
            }
            found = Some((v, key));
        }
        // The variant's defaults are MF 6.1 coefficients: run through the 5.2 equations on
        // the axle without a file they would be a different, unchecked tyre.
        if let Some((Variant::Tir52, key)) = found {
            let (missing, given) = if cfg.front.is_none() {
                ("tyres.front", key)
            } else {
                ("tyres.rear", key)
            };
            if cfg.front.is_none() || cfg.rear.is_none() {
                return Err(KeyError::new(
                    missing,
                    format!("absent, while {given} is an MF 5.2/PAC2002 file: the `tir52` variant's default coefficients are MF 6.1's and would run through the 5.2 equations; give a file for both axles"),
                ));
            }
        }
        Ok(found.map(|(v, _)| v))
    }
}

/// The model a scenario drives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelFamily {
    /// `vehicle14_<variant>`.
    #[default]
    Vehicle14,
}

fn default_variant() -> Variant {
    Variant::MagicFormula
}
fn default_control_dt() -> f64 {
    0.005
}
fn default_max_steps() -> u64 {
    5_000_000
}

/// Integrator settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorCfg {
    /// The method (its name in the file: `rk4`, `radau5`, ...).
    #[serde(default = "default_method", deserialize_with = "method_by_name")]
    pub method: Method,
    /// Fixed step \[s\] (euler, rk4, backward-euler; optional for sdirk2, rosenbrock,
    /// radau5).
    pub dt: Option<f64>,
    /// Relative tolerance: the error an adaptive method keeps to, or the threshold of a
    /// fixed-step explicit method's error monitor (default per method,
    /// [`Method::default_tolerances`]).
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, likewise.
    #[serde(default)]
    pub atol: Option<f64>,
}

impl IntegratorCfg {
    /// `(rtol, atol)`: as given, else the method's defaults.
    pub fn tolerances(&self) -> (f64, f64) {
        let (r, a) = self.method.default_tolerances();
        (self.rtol.unwrap_or(r), self.atol.unwrap_or(a))
    }
}

fn default_method() -> Method {
    Method::Rk4
}

/// The serde adapter of [`Method`]: its name, with the valid names on a mistake.
pub(crate) fn method_by_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Method, D::Error> {
    let s = String::deserialize(d)?;
    s.parse().map_err(serde::de::Error::custom)
}

impl Default for IntegratorCfg {
    fn default() -> Self {
        IntegratorCfg {
            method: default_method(),
            dt: Some(1e-3),
            rtol: None,
            atol: None,
        }
    }
}

/// The steering-wheel input.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Steer {
    /// Straight ahead.
    #[default]
    None,
    /// Ramp to `angle_deg` over `ramp` seconds from `t_start`, then hold (step steer,
    /// J-turn).
    Step {
        /// Steering-wheel angle \[deg\], positive left.
        angle_deg: f64,
        /// Start \[s\].
        #[serde(default = "one")]
        t_start: f64,
        /// Ramp duration \[s\].
        #[serde(default = "ramp_default")]
        ramp: f64,
    },
    /// `amplitude_deg sin(2 pi f (t - t_start))` for `cycles` periods.
    Sine {
        /// Amplitude \[deg\].
        amplitude_deg: f64,
        /// Frequency \[Hz\].
        frequency_hz: f64,
        /// Start \[s\].
        #[serde(default = "one")]
        t_start: f64,
        /// Number of periods.
        #[serde(default = "one")]
        cycles: f64,
    },
    /// FMVSS 126 sine with dwell ([`crate::steer::SineWithDwell`]).
    SineWithDwell(crate::steer::SineWithDwell),
    /// NHTSA fishhook, countersteer timed by the roll rate ([`crate::steer::Fishhook`]).
    Fishhook(crate::steer::Fishhook),
    /// Constant radius (ISO 4138), a PI on the yaw rate ([`crate::steer::Circle`]).
    Circle(crate::steer::Circle),
    /// Slowly increasing steer held at a lateral acceleration ([`crate::steer::Ramp`]).
    Ramp(crate::steer::Ramp),
    /// Seeded random steer (ISO 7401 frequency response, [`crate::steer::RandomSteer`]).
    Random(crate::steer::RandomSteer),
    /// The path-following driver on the lane-change path.
    Driver,
    /// The NMPC driver (symdyn-nmpc on `model-spec/controllers/path_single_track.model`)
    /// through the lane-change course, the cones as soft bounds; it also sets the drive
    /// force (the cruise control's limits), tracking the entry speed.
    Nmpc(NmpcCfg),
}

/// `[steer] kind = "nmpc"`: the horizon, its stages, the sample rate, the weights and
/// the limits (road-wheel angles; the steering wheel turns `i_s` times as far).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NmpcCfg {
    /// Prediction horizon \[s\].
    pub horizon: f64,
    /// Shooting stages over the horizon.
    pub stages: usize,
    /// Sample rate \[Hz\]: one real-time iteration per sample (a multiple of
    /// `control_dt`'s period).
    pub sample_hz: f64,
    /// Weight on the lateral offset from the lane-change path [1/m²].
    pub w_path: f64,
    /// Weight on the heading error from the path's direction [1/rad²].
    pub w_heading: f64,
    /// Weight on the speed error from the entry speed [s²/m²].
    pub w_speed: f64,
    /// Weight on the yaw rate [s²/rad²].
    pub w_yaw_rate: f64,
    /// Weight on the road-wheel steer rate [s²/rad²].
    pub w_steer_rate: f64,
    /// Weight on the jerk of the drive force per unit mass [s⁶/m²].
    pub w_jerk: f64,
    /// L1 price of a cone-line violation per metre.
    pub cone_l1: f64,
    /// L2 price of a cone-line violation [1/m²].
    pub cone_l2: f64,
    /// Distance the axle centres keep from the cone lines beyond half the track \[m\].
    pub cone_margin: f64,
    /// Largest used share of the friction ellipse per axle (1: the limit).
    pub grip_max: f64,
    /// L1 price of exceeding `grip_max`.
    pub grip_l1: f64,
    /// L2 price of exceeding `grip_max`.
    pub grip_l2: f64,
    /// Largest road-wheel steer angle \[deg\].
    pub max_steer_deg: f64,
    /// Largest road-wheel steer rate [deg/s].
    pub max_steer_rate_deg_s: f64,
    /// Largest rate of the drive force per unit mass [m/s³].
    pub max_jerk: f64,
    /// Interior-point iterations per QP at most.
    pub max_qp_iter: usize,
    /// Keep the QPs of the first this many samples in the run's record (for offline
    /// checks of the QP solver; 0: none).
    pub record_qps: usize,
}

impl Default for NmpcCfg {
    fn default() -> Self {
        NmpcCfg {
            horizon: 1.6,
            stages: 40,
            sample_hz: 50.0,
            w_path: 0.5,
            w_heading: 1.0,
            w_speed: 0.5,
            w_yaw_rate: 0.1,
            w_steer_rate: 1.0,
            w_jerk: 0.1,
            cone_l1: 1e3,
            cone_l2: 1e4,
            cone_margin: 0.05,
            grip_max: 0.95,
            grip_l1: 1e2,
            grip_l2: 1e3,
            max_steer_deg: 30.0,
            max_steer_rate_deg_s: 60.0,
            max_jerk: 50.0,
            max_qp_iter: 40,
            record_qps: 0,
        }
    }
}

impl NmpcCfg {
    /// Its keys (`steer.*`), `control_dt` the controllers' period.
    pub fn validate(&self, control_dt: f64) -> Result<(), KeyError> {
        check(
            pos(self.horizon) && self.horizon <= 10.0,
            "steer.horizon",
            "must be a time in (0, 10] s",
            self.horizon,
        )?;
        check(
            (2..=400).contains(&self.stages),
            "steer.stages",
            "must be 2..=400",
            self.stages as f64,
        )?;
        check(
            pos(self.sample_hz) && self.sample_hz <= 1000.0,
            "steer.sample_hz",
            "must be in (0, 1000] Hz",
            self.sample_hz,
        )?;
        let ratio = 1.0 / (self.sample_hz * control_dt);
        check(
            ratio >= 1.0 - 1e-9 && (ratio - ratio.round()).abs() < 1e-6,
            "steer.sample_hz",
            &format!("must make a period that is a whole number of control_dt = {control_dt} s"),
            self.sample_hz,
        )?;
        for (key, v) in [
            ("steer.w_path", self.w_path),
            ("steer.w_heading", self.w_heading),
            ("steer.w_speed", self.w_speed),
            ("steer.w_yaw_rate", self.w_yaw_rate),
            ("steer.cone_l1", self.cone_l1),
            ("steer.cone_l2", self.cone_l2),
            ("steer.cone_margin", self.cone_margin),
            ("steer.grip_l1", self.grip_l1),
            ("steer.grip_l2", self.grip_l2),
        ] {
            check(nonneg(v), key, "must be >= 0", v)?;
        }
        for (key, v) in [
            ("steer.w_steer_rate", self.w_steer_rate),
            ("steer.w_jerk", self.w_jerk),
            ("steer.grip_max", self.grip_max),
            ("steer.max_steer_deg", self.max_steer_deg),
            ("steer.max_steer_rate_deg_s", self.max_steer_rate_deg_s),
            ("steer.max_jerk", self.max_jerk),
        ] {
            check(pos(v), key, "must be > 0", v)?;
        }
        check(
            self.max_steer_deg < 90.0,
            "steer.max_steer_deg",
            "must be below 90 deg",
            self.max_steer_deg,
        )?;
        check(
            (5..=500).contains(&self.max_qp_iter),
            "steer.max_qp_iter",
            "must be 5..=500",
            self.max_qp_iter as f64,
        )?;
        Ok(())
    }
}

impl Steer {
    /// The open-loop steering-wheel angle at `t` \[rad\]; `None` for the driver, whose
    /// angle depends on the state (closed loop).
    pub fn open_loop(&self, t: f64) -> Option<f64> {
        Some(match *self {
            Steer::None => 0.0,
            Steer::Step {
                angle_deg,
                t_start,
                ramp,
            } => angle_deg.to_radians() * ((t - t_start) / ramp).clamp(0.0, 1.0),
            Steer::Sine {
                amplitude_deg,
                frequency_hz,
                t_start,
                cycles,
            } => {
                let s = (t - t_start) * frequency_hz;
                if (0.0..=cycles).contains(&s) {
                    amplitude_deg.to_radians() * (2.0 * std::f64::consts::PI * s).sin()
                } else {
                    0.0
                }
            }
            Steer::SineWithDwell(ref s) => s.angle(t),
            // The random steer's sines are summed by its precomputed law
            // (`steer::RandomLaw`), the closed-loop steers read the car.
            Steer::Random(_) | Steer::Fishhook(_) | Steer::Circle(_) | Steer::Ramp(_) => {
                return None
            }
            Steer::Driver | Steer::Nmpc(_) => return None,
        })
    }
}

fn one() -> f64 {
    1.0
}
fn ramp_default() -> f64 {
    0.2
}

/// A pure-pursuit driver with preview.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Driver {
    /// Look-ahead time \[s\]: the look-ahead distance is this times the speed...
    #[serde(default = "preview_default")]
    pub preview_time: f64,
    /// ...clamped to at least this \[m\]...
    #[serde(default = "min_la_default")]
    pub min_look_ahead: f64,
    /// ...and at most this \[m\].
    #[serde(default = "max_la_default")]
    pub max_look_ahead: f64,
    /// Steering-wheel rate limit [deg/s].
    #[serde(default = "rate_default")]
    pub max_rate_deg_s: f64,
    /// Understeer gradient used to add steer in curves [rad/(m/s^2)].
    #[serde(default = "us_default")]
    pub understeer_gradient: f64,
    /// How far ahead of the lanes the driver's reference path makes its transitions
    /// \[m\]: a pure-pursuit driver cuts corners and arrives late, so it aims early.
    #[serde(default = "lead_default")]
    pub path_lead: f64,
}

fn lead_default() -> f64 {
    0.0
}

fn preview_default() -> f64 {
    0.65
}
fn min_la_default() -> f64 {
    4.0
}
fn max_la_default() -> f64 {
    25.0
}
fn rate_default() -> f64 {
    900.0
}
fn us_default() -> f64 {
    2.56e-3
}

impl Default for Driver {
    fn default() -> Self {
        Driver {
            preview_time: preview_default(),
            min_look_ahead: min_la_default(),
            max_look_ahead: max_la_default(),
            max_rate_deg_s: rate_default(),
            understeer_gradient: us_default(),
            path_lead: lead_default(),
        }
    }
}

/// ISO 3888-1 double lane change.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaneChange {
    /// Where the entry lane starts (the car starts at x = 0) \[m\].
    #[serde(default = "lc_start")]
    pub start: f64,
    /// Vehicle width w that sizes the lanes \[m\].
    #[serde(default = "lc_width")]
    pub vehicle_width: f64,
    /// Lateral position of the side lane's right cone line, left of the entry lane's
    /// centreline \[m\] (default: 3.5 for ISO 3888-1; for ISO 3888-2 the standard's 1 m
    /// beyond the entry lane's left cone line).
    pub offset: Option<f64>,
    /// The course: `"iso3888-1"` (double lane change, the default) or `"iso3888-2"`
    /// (obstacle avoidance).
    #[serde(default)]
    pub standard: Standard,
}

/// Which ISO 3888 course.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
pub enum Standard {
    /// ISO 3888-1, double lane change: 15 + 30 + 25 + 25 + 15 m (+ 15 m run-out).
    #[default]
    #[serde(rename = "iso3888-1")]
    Iso3888_1,
    /// ISO 3888-2, obstacle avoidance: 12 + 13.5 + 11 + 12.5 + 12 m (+ 15 m run-out).
    #[serde(rename = "iso3888-2")]
    Iso3888_2,
}

impl LaneChange {
    /// The side lane's right cone line \[m\]: `offset`, or the standard's.
    pub fn offset(&self) -> f64 {
        self.offset.unwrap_or(match self.standard {
            Standard::Iso3888_1 => 3.5,
            Standard::Iso3888_2 => 0.5 * (1.1 * self.vehicle_width + 0.25) + 1.0,
        })
    }
}

fn lc_start() -> f64 {
    20.0
}
fn lc_width() -> f64 {
    1.75
}

/// PI speed control on drive torque (split equally over the four wheels, so that it
/// does not bias the yaw response).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cruise {
    /// On or off.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Proportional gain [1/s]: requested acceleration per m/s of speed error.
    #[serde(default = "kp_default")]
    pub kp: f64,
    /// Integral gain [1/s^2].
    #[serde(default = "ki_default")]
    pub ki: f64,
    /// From this time on \[s\] the throttle is released and the car coasts (the sine
    /// with dwell and the fishhook).
    #[serde(default)]
    pub coast_from: Option<f64>,
}

fn yes() -> bool {
    true
}
fn kp_default() -> f64 {
    1.5
}
fn ki_default() -> f64 {
    0.5
}

impl Default for Cruise {
    fn default() -> Self {
        Cruise {
            enabled: true,
            kp: kp_default(),
            ki: ki_default(),
            coast_from: None,
        }
    }
}

/// Brake torque ramped in from `t_start`; the cruise control lets go at `t_start`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Brake {
    /// Start \[s\].
    pub t_start: f64,
    /// Ramp duration \[s\].
    #[serde(default = "ramp_default")]
    pub ramp: f64,
    /// Torque on each front wheel [N m].
    pub torque_front: f64,
    /// Torque on each rear wheel [N m].
    pub torque_rear: f64,
}

impl Brake {
    /// The brake torques (fl, fr, rl, rr) [N m] at `t`; `None` before the brake applies
    /// (the cruise control drives until then).
    pub fn torques(&self, t: f64) -> Option<[f64; 4]> {
        if t < self.t_start {
            return None;
        }
        let s = ((t - self.t_start) / self.ramp).clamp(0.0, 1.0);
        let (f, r) = (s * self.torque_front, s * self.torque_rear);
        Some([f, f, r, r])
    }
}

/// A road profile.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Road {
    /// Half-cosine bump across the road: each axle meets it at its own time.
    Bump {
        /// Height \[m\].
        #[serde(default = "bump_h")]
        height: f64,
        /// Length \[m\].
        #[serde(default = "bump_l")]
        length: f64,
        /// Distance from the front axle's start position to the bump \[m\].
        #[serde(default = "bump_s")]
        start: f64,
    },
    /// An ISO 8608 random road from the front axle's start position on: two independent
    /// tracks (left, right) of the class's PSD; the rear wheels run on the front
    /// wheels' tracks.
    Iso8608 {
        /// Class A..H (its geometric-mean Gd(n₀)).
        class: String,
        /// Seed of the phases (left track `2 seed`, right `2 seed + 1`).
        #[serde(default)]
        seed: u64,
        /// Length of the profile \[m\] (it repeats after that).
        #[serde(default = "road_len")]
        length: f64,
        /// Lowest spatial frequency [cycles/m].
        #[serde(default = "road_n_min")]
        n_min: f64,
        /// Highest spatial frequency [cycles/m].
        #[serde(default = "road_n_max")]
        n_max: f64,
        /// Grid step \[m\].
        #[serde(default = "road_dx")]
        dx: f64,
        /// Lead-in over which the height fades in \[m\].
        #[serde(default = "road_fade")]
        fade: f64,
    },
}

fn road_len() -> f64 {
    1000.0
}
fn road_n_min() -> f64 {
    0.011
}
fn road_n_max() -> f64 {
    2.83
}
fn road_dx() -> f64 {
    0.02
}
fn road_fade() -> f64 {
    5.0
}

impl Road {
    /// The surface the wheels meet, for a car whose front axle starts at
    /// `front_axle_x0` (an ISO 8608 road is synthesized here, from its seed).
    pub fn surface(&self, front_axle_x0: f64) -> crate::road::Surface {
        use crate::road::{Profile, Surface, Track};
        match self {
            Road::Bump {
                height,
                length,
                start,
            } => Surface::Bump {
                height: *height,
                length: *length,
                x0: front_axle_x0 + start,
            },
            Road::Iso8608 {
                class,
                seed,
                length,
                n_min,
                n_max,
                dx,
                fade,
            } => {
                // `validate` checked the class.
                let gd0 = crate::road::class_value(class).unwrap_or(0.0);
                let track = |s: u64| Track::synthesize(gd0, *n_min, *n_max, *length, *dx, s);
                Surface::Profile(
                    std::sync::Arc::new(Profile {
                        left: track(2 * seed),
                        right: track(2 * seed + 1),
                        fade: *fade,
                    }),
                    front_axle_x0,
                )
            }
        }
    }
}

fn bump_h() -> f64 {
    0.05
}
fn bump_l() -> f64 {
    1.0
}
fn bump_s() -> f64 {
    5.0
}

/// Active roll control (see the `symdyn-arc` crate).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArcCfg {
    /// On or off.
    #[serde(default)]
    pub enabled: bool,
    /// Gains and split; the defaults are the crate's documented ones.
    #[serde(default = "symdyn_arc::Gains::default_kp")]
    pub kp: f64,
    /// Integral gain [N m/(rad s)].
    #[serde(default = "symdyn_arc::Gains::default_ki")]
    pub ki: f64,
    /// Derivative gain [N m s/rad].
    #[serde(default = "symdyn_arc::Gains::default_kd")]
    pub kd: f64,
    /// Front share of the roll moment.
    #[serde(default = "symdyn_arc::Gains::default_lambda_f")]
    pub lambda_f: f64,
    /// Feed-forward of the lateral-acceleration roll moment.
    #[serde(default = "yes")]
    pub feed_forward: bool,
}

impl Default for ArcCfg {
    fn default() -> Self {
        let g = symdyn_arc::Gains::default();
        ArcCfg {
            enabled: false,
            kp: g.kp,
            ki: g.ki,
            kd: g.kd,
            lambda_f: g.lambda_f,
            feed_forward: true,
        }
    }
}

impl ArcCfg {
    /// The controller gains.
    pub fn gains(&self) -> symdyn_arc::Gains {
        symdyn_arc::Gains {
            kp: self.kp,
            ki: self.ki,
            kd: self.kd,
            lambda_f: self.lambda_f,
            feed_forward: self.feed_forward,
            ..symdyn_arc::Gains::default()
        }
    }
}

/// Electronic stability control (see the `symdyn-esc` crate): a yaw-rate reference from
/// the linear single track, one wheel braked against the error.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EscCfg {
    /// On or off.
    pub enabled: bool,
    /// Yaw moment per yaw-rate error [N m s/rad].
    pub k_yaw: f64,
    /// Deadband of the yaw-rate error [deg/s].
    pub deadband_deg_s: f64,
    /// Yaw moment per radian of sideslip beyond `beta_max_deg` [N m/rad].
    pub k_beta: f64,
    /// Sideslip bound \[deg\].
    pub beta_max_deg: f64,
    /// Largest brake torque on a wheel [N m].
    pub torque_max: f64,
    /// Off below this speed [km/h].
    pub v_min_kmh: f64,
    /// The reference's front-axle cornering stiffness [N/rad]; unset: the car's own at
    /// its static load, read off the model at a 0.5° slip angle.
    pub c_f: Option<f64>,
    /// The rear axle's [N/rad], likewise.
    pub c_r: Option<f64>,
}

impl Default for EscCfg {
    fn default() -> Self {
        let t = symdyn_esc::Tuning::default();
        EscCfg {
            enabled: false,
            k_yaw: t.k_yaw,
            deadband_deg_s: t.deadband.to_degrees(),
            k_beta: t.k_beta,
            beta_max_deg: t.beta_max.to_degrees(),
            torque_max: t.torque_max,
            v_min_kmh: t.v_min * 3.6,
            c_f: None,
            c_r: None,
        }
    }
}

impl EscCfg {
    /// The controller's tuning.
    pub fn tuning(&self) -> symdyn_esc::Tuning {
        symdyn_esc::Tuning {
            k_yaw: self.k_yaw,
            deadband: self.deadband_deg_s.to_radians(),
            k_beta: self.k_beta,
            beta_max: self.beta_max_deg.to_radians(),
            torque_max: self.torque_max,
            v_min: self.v_min_kmh / 3.6,
            ..symdyn_esc::Tuning::default()
        }
    }

    /// Its keys (`esc.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        for (k, v) in [
            ("esc.k_yaw", self.k_yaw),
            ("esc.deadband_deg_s", self.deadband_deg_s),
            ("esc.k_beta", self.k_beta),
            ("esc.beta_max_deg", self.beta_max_deg),
            ("esc.torque_max", self.torque_max),
            ("esc.v_min_kmh", self.v_min_kmh),
        ] {
            check(nonneg(v), k, "must be >= 0", v)?;
        }
        for (k, v) in [("esc.c_f", self.c_f), ("esc.c_r", self.c_r)] {
            if let Some(v) = v {
                check(pos(v), k, "must be > 0 N/rad", v)?;
            }
        }
        Ok(())
    }
}

/// The sideslip EKF of the `symdyn-estimator` crate, fed by sensors simulated from the
/// car with seeded Gaussian noise (the defaults of estimation.md, scaled).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorCfg {
    /// On or off.
    #[serde(default)]
    pub enabled: bool,
    /// Multiplies every sensor's default noise σ.
    #[serde(default = "one")]
    pub noise_scale: f64,
    /// Seed of the sensor noise.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Relative error of the estimator's cornering stiffnesses (0.2: 20% above the car's).
    #[serde(default)]
    pub stiffness_error: f64,
    /// Measurement updates; `false` runs the estimator's model open loop.
    #[serde(default = "yes")]
    pub updates: bool,
}

fn default_seed() -> u64 {
    1
}

impl Default for EstimatorCfg {
    fn default() -> Self {
        EstimatorCfg {
            enabled: false,
            noise_scale: 1.0,
            seed: default_seed(),
            stiffness_error: 0.0,
            updates: true,
        }
    }
}

/// The names of the embedded scenarios.
pub fn names() -> Vec<&'static str> {
    EMBEDDED.iter().map(|(n, _)| *n).collect()
}

/// Loads an embedded scenario by name, or a TOML file by path, and applies `--set`
/// overrides (`key=value`, dotted keys for tables: `steer.angle_deg=90`; a bare
/// vehicle parameter name means `params.NAME`).
pub fn load(which: &str, set: &[(String, String)]) -> Result<Scenario, ScenarioError> {
    let (origin, text) = match EMBEDDED.iter().find(|(n, _)| *n == which) {
        Some((n, t)) => (format!("scenario `{n}`"), t.to_string()),
        None if which.ends_with(".toml") || Path::new(which).exists() => (
            which.to_string(),
            std::fs::read_to_string(which).map_err(|e| ScenarioError::Read {
                path: which.to_string(),
                message: e.to_string(),
            })?,
        ),
        None => {
            return Err(ScenarioError::Unknown {
                name: which.to_string(),
                suggestion: did_you_mean(which, EMBEDDED.iter().map(|(n, _)| *n))
                    .map(str::to_string),
            })
        }
    };
    parse(&origin, &text, set)
}

/// Parses scenario text (`origin` names it in errors) with overrides.
pub fn parse(
    origin: &str,
    text: &str,
    set: &[(String, String)],
) -> Result<Scenario, ScenarioError> {
    let syntax = |message: String| ScenarioError::Syntax {
        origin: origin.to_string(),
        message,
    };
    // First as written, so that errors in the file carry its line and column.
    let sc: Scenario = toml::from_str(text).map_err(|e| syntax(e.to_string()))?;
    let sc = if set.is_empty() {
        sc
    } else {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| syntax(e.to_string()))?;
        let params = Vehicle::new(sc.variant).info.param_names;
        for (k, v) in set {
            let path: Vec<&str> = if k.contains('.') {
                k.split('.').collect()
            } else if params.contains(&k.as_str()) {
                vec!["params", k.as_str()]
            } else {
                vec![k.as_str()]
            };
            set_path(&mut table, &path, parse_value(v)).map_err(|message| ScenarioError::Set {
                key: k.clone(),
                value: v.clone(),
                message,
            })?;
        }
        Scenario::deserialize(toml::Value::Table(table)).map_err(|e| ScenarioError::Syntax {
            origin: format!("{origin} with --set"),
            message: e.message().to_string(),
        })?
    };
    let mut sc = sc;
    // `[tyres]` implies the .tir variant of the files, unless a variant is given with
    // them: in the same file, or by `--set variant=...` (a scenario file's variant
    // gives way to `--set tyres.front=...`).
    let written = toml::from_str::<toml::Table>(text).unwrap_or_default();
    let explicit = (written.contains_key("variant") && written.contains_key("tyres"))
        || set.iter().any(|(k, _)| k == "variant");
    let key_err = |error| ScenarioError::Key {
        origin: origin.to_string(),
        error,
    };
    if let Some(v) = sc.tir_variant().map_err(key_err)? {
        if !explicit {
            sc.variant = v;
        }
    }
    sc.validate().map_err(key_err)?;
    Ok(sc)
}

/// A `--set` value: a TOML value (`40000`, `true`, `"rk4"`) or else a bare string.
pub(crate) fn parse_value(v: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {v}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(v.to_string()))
}

pub(crate) fn set_path(
    table: &mut toml::Table,
    path: &[&str],
    v: toml::Value,
) -> Result<(), String> {
    let (last, head) = path.split_last().ok_or("empty key")?;
    let mut t = table;
    for k in head {
        let entry = t
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{k}` is a value, not a table"))?;
    }
    // Integers given for float keys are floats (the integer keys: max_steps, estimator.seed,
    // the NMPC's stages, max_qp_iter and record_qps).
    let v = match v {
        toml::Value::Integer(i)
            if !matches!(
                *last,
                "max_steps" | "seed" | "stages" | "max_qp_iter" | "record_qps"
            ) =>
        {
            toml::Value::Float(i as f64)
        }
        other => other,
    };
    t.insert(last.to_string(), v);
    Ok(())
}

fn check(ok: bool, key: &str, what: &str, got: f64) -> Result<(), KeyError> {
    if ok {
        Ok(())
    } else {
        Err(KeyError::new(key, format!("{what}, got {got}")))
    }
}

impl Scenario {
    /// Checks every value; the error names the key and what it accepts.
    pub fn validate(&self) -> Result<(), KeyError> {
        check(
            pos(self.duration) && self.duration <= MAX_DURATION,
            "duration",
            &format!("must be a positive time of at most {MAX_DURATION} s"),
            self.duration,
        )?;
        check(
            nonneg(self.speed_kmh) && self.speed_kmh <= 300.0,
            "speed_kmh",
            "must be in [0, 300] km/h",
            self.speed_kmh,
        )?;
        check(
            pos(self.control_dt),
            "control_dt",
            "must be a positive time [s]",
            self.control_dt,
        )?;
        // Every control period is a row of the trace, kept in memory.
        let rows = self.duration / self.control_dt.max(1e-300);
        check(
            self.control_dt >= 1e-5 && rows <= MAX_ROWS,
            "control_dt",
            &format!(
                "must be at least 1e-5 s and give at most {MAX_ROWS:.0} samples over the duration"
            ),
            self.control_dt,
        )?;
        if let Some(want) = self.tir_variant()? {
            if !self.variant.is_tir() {
                return Err(KeyError::new(
                    "tyres",
                    format!(
                        "the variant `{}` takes no tyre files: use variant = \"{want}\" (or leave `variant` out)",
                        self.variant
                    ),
                ));
            }
            if want != self.variant {
                return Err(KeyError::new(
                    "tyres",
                    format!(
                        "the files are for variant `{want}`, not `{}` (`tir`: MF 6.1/6.2, `tir52`: MF 5.2 and PAC2002)",
                        self.variant
                    ),
                ));
            }
        }
        let v = Vehicle::of(self);
        let mut p = v.p0.to_vec();
        self.apply_tyres(v.info.param_names, &mut p)?;
        for (k, val) in &self.params {
            let Some(i) = v.info.param_names.iter().position(|n| n == k) else {
                return Err(unknown("params", k, v.info.param_names));
            };
            check(
                val.is_finite(),
                &format!("params.{k}"),
                "must be finite",
                *val,
            )?;
            p[i] = *val;
        }
        // Overrides of tyre coefficients pass the checks a .tir file passes.
        for (record, axle) in [("tyre_f_", "front"), ("tyre_r_", "rear")] {
            if !v.info.param_names.iter().any(|n| n.starts_with(record)) {
                continue;
            }
            let get = |k: &str| {
                v.info
                    .param_names
                    .iter()
                    .position(|n| n.strip_prefix(record) == Some(k))
                    .map_or(f64::NAN, |i| p[i])
            };
            if let Err((k, why)) = crate::tyre::check_coefficients(get) {
                let name = format!("{record}{k}");
                // The override that broke the set (a range is named by its minimum, the
                // override may be its maximum), else the file.
                let key = if self.params.contains_key(&name) {
                    format!("params.{name}")
                } else if let Some(o) = self.params.keys().find(|o| o.starts_with(record)) {
                    format!("params.{o}")
                } else {
                    format!("tyres.{axle}")
                };
                return Err(KeyError::new(key, format!("{name}: {why}")));
            }
        }
        // The bounds the spec declares (`param m_s = ... in (0, inf)`).
        if let Ok(Some(e)) = (v.info.validate_params)(&p) {
            return Err(KeyError::new(format!("params.{}", e.name), e.to_string()));
        }
        for (k, val) in &self.initial {
            if !v.info.state_names.contains(&k.as_str()) {
                return Err(unknown("initial", k, v.info.state_names));
            }
            check(
                val.is_finite(),
                &format!("initial.{k}"),
                "must be finite",
                *val,
            )?;
        }
        if let Some(m) = &self.inputs {
            if m.steer.is_some() && m.road_wheel_steer.is_some() {
                return Err(KeyError::new(
                    "inputs.road_wheel_steer",
                    "give either inputs.steer (steering wheel) or inputs.road_wheel_steer, not both",
                ));
            }
            if (m.steer.is_some() || m.road_wheel_steer.is_some())
                && !matches!(self.steer, Steer::None)
            {
                return Err(KeyError::new(
                    "inputs.steer",
                    "the measured steer replaces [steer]: leave steer.kind out",
                ));
            }
            if m.speed.is_some() && (!self.cruise.enabled || self.brake.is_some()) {
                return Err(KeyError::new(
                    "inputs.speed",
                    "the speed profile is followed by the cruise control: keep cruise.enabled and give no [brake]",
                ));
            }
            for k in m.initial.keys() {
                if !v.info.state_names.contains(&k.as_str()) {
                    return Err(unknown("inputs.initial", k, v.info.state_names));
                }
            }
            if let Some(t) = m.start {
                check(t.is_finite(), "inputs.start", "must be finite", t)?;
            }
        }
        self.integrator.validate()?;
        self.steer.validate(self.lane_change.is_some())?;
        if let Steer::Nmpc(cfg) = &self.steer {
            cfg.validate(self.control_dt)?;
        }
        if self.lane_change.is_some() && !matches!(self.steer, Steer::Driver | Steer::Nmpc(_)) {
            return Err(KeyError::new(
                "lane_change",
                "the lane change is driven by a driver: set steer.kind = \"driver\" (pure pursuit) or \"nmpc\"",
            ));
        }
        self.driver.validate()?;
        if let Some(lc) = &self.lane_change {
            lc.validate()?;
        }
        self.cruise.validate()?;
        if let Some(b) = &self.brake {
            b.validate()?;
        }
        if let Some(r) = &self.road {
            r.validate()?;
        }
        self.arc.validate()?;
        self.esc.validate()?;
        self.estimator.validate()
    }
}

/// `v` is a positive finite number.
fn pos(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// `v` is a finite number >= 0.
fn nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl IntegratorCfg {
    /// The method and its step or tolerances (key `integrator`).
    pub fn validate(&self) -> Result<(), KeyError> {
        let (rtol, atol) = self.tolerances();
        symdyn_runtime::MethodSpec {
            method: self.method,
            dt: self.dt,
            rtol,
            atol,
            jacobian: symdyn_runtime::JacobianSource::Analytic,
        }
        .validate()
        .map_err(|e| KeyError::new("integrator", e.to_string()))
    }
}

impl Steer {
    /// Its keys (`steer.*`); the driver needs a course (`has_course`).
    pub fn validate(&self, has_course: bool) -> Result<(), KeyError> {
        match self {
            Steer::None => {}
            Steer::Step {
                angle_deg,
                t_start,
                ramp,
            } => {
                check(
                    angle_deg.is_finite(),
                    "steer.angle_deg",
                    "must be finite",
                    *angle_deg,
                )?;
                check(
                    nonneg(*t_start),
                    "steer.t_start",
                    "must be >= 0 s",
                    *t_start,
                )?;
                check(
                    pos(*ramp),
                    "steer.ramp",
                    "must be a positive time [s]",
                    *ramp,
                )?;
            }
            Steer::Sine {
                amplitude_deg,
                frequency_hz,
                t_start,
                cycles,
            } => {
                check(
                    amplitude_deg.is_finite(),
                    "steer.amplitude_deg",
                    "must be finite",
                    *amplitude_deg,
                )?;
                check(
                    pos(*frequency_hz),
                    "steer.frequency_hz",
                    "must be > 0 Hz",
                    *frequency_hz,
                )?;
                check(
                    nonneg(*t_start),
                    "steer.t_start",
                    "must be >= 0 s",
                    *t_start,
                )?;
                check(pos(*cycles), "steer.cycles", "must be > 0", *cycles)?;
            }
            Steer::SineWithDwell(s) => s.validate()?,
            Steer::Fishhook(s) => s.validate()?,
            Steer::Circle(s) => s.validate()?,
            Steer::Random(s) => s.validate()?,
            Steer::Ramp(s) => s.validate()?,
            Steer::Driver | Steer::Nmpc(_) => {
                if !has_course {
                    return Err(KeyError::new(
                        "steer.kind",
                        "the drivers (\"driver\", \"nmpc\") drive through the lane-change course: add a [lane_change] table",
                    ));
                }
            }
        }
        Ok(())
    }
}

impl Driver {
    /// Its keys (`driver.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        check(
            pos(self.preview_time),
            "driver.preview_time",
            "must be > 0 s",
            self.preview_time,
        )?;
        check(
            pos(self.min_look_ahead),
            "driver.min_look_ahead",
            "must be > 0 m",
            self.min_look_ahead,
        )?;
        check(
            self.max_look_ahead >= self.min_look_ahead,
            "driver.max_look_ahead",
            "must be >= driver.min_look_ahead",
            self.max_look_ahead,
        )?;
        check(
            pos(self.max_rate_deg_s),
            "driver.max_rate_deg_s",
            "must be > 0",
            self.max_rate_deg_s,
        )?;
        Ok(())
    }
}

impl LaneChange {
    /// Its keys (`lane_change.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        check(
            nonneg(self.start),
            "lane_change.start",
            "must be >= 0 m",
            self.start,
        )?;
        check(
            pos(self.vehicle_width),
            "lane_change.vehicle_width",
            "must be > 0 m",
            self.vehicle_width,
        )?;
        check(
            self.offset().is_finite(),
            "lane_change.offset",
            "must be finite",
            self.offset(),
        )?;
        Ok(())
    }
}

impl Cruise {
    /// Its keys (`cruise.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        check(nonneg(self.kp), "cruise.kp", "must be >= 0", self.kp)?;
        check(nonneg(self.ki), "cruise.ki", "must be >= 0", self.ki)?;
        if let Some(t) = self.coast_from {
            check(nonneg(t), "cruise.coast_from", "must be >= 0 s", t)?;
        }
        Ok(())
    }
}

impl Brake {
    /// Its keys (`brake.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        check(
            nonneg(self.t_start),
            "brake.t_start",
            "must be >= 0 s",
            self.t_start,
        )?;
        check(
            pos(self.ramp),
            "brake.ramp",
            "must be a positive time [s]",
            self.ramp,
        )?;
        check(
            nonneg(self.torque_front),
            "brake.torque_front",
            "must be >= 0 N m",
            self.torque_front,
        )?;
        check(
            nonneg(self.torque_rear),
            "brake.torque_rear",
            "must be >= 0 N m",
            self.torque_rear,
        )?;
        Ok(())
    }
}

impl Road {
    /// Its keys (`road.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        match self {
            Road::Bump {
                height,
                length,
                start,
            } => {
                check(height.is_finite(), "road.height", "must be finite", *height)?;
                check(pos(*length), "road.length", "must be > 0 m", *length)?;
                check(start.is_finite(), "road.start", "must be finite", *start)?;
            }
            Road::Iso8608 {
                class,
                length,
                n_min,
                n_max,
                dx,
                fade,
                ..
            } => {
                crate::road::class_value(class).map_err(|e| KeyError::new("road.class", e))?;
                check(pos(*dx), "road.dx", "must be > 0 m", *dx)?;
                check(
                    pos(*length) && *length / dx <= 1.0e7,
                    "road.length",
                    "must be > 0 m and at most 1e7 grid steps",
                    *length,
                )?;
                check(pos(*n_min), "road.n_min", "must be > 0 cycles/m", *n_min)?;
                check(
                    *n_max > *n_min && *n_max <= 0.5 / dx,
                    "road.n_max",
                    "must be above road.n_min and at most the grid's Nyquist 1/(2 dx)",
                    *n_max,
                )?;
                check(
                    *n_min * length >= 1.0,
                    "road.n_min",
                    "must be at least 1/length (one period on the profile)",
                    *n_min,
                )?;
                check(nonneg(*fade), "road.fade", "must be >= 0 m", *fade)?;
            }
        }
        Ok(())
    }
}

impl ArcCfg {
    /// Its keys (`arc.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        for (k, v) in [
            ("arc.kp", self.kp),
            ("arc.ki", self.ki),
            ("arc.kd", self.kd),
        ] {
            check(nonneg(v), k, "must be >= 0", v)?;
        }
        check(
            (0.0..=1.0).contains(&self.lambda_f),
            "arc.lambda_f",
            "must be in [0, 1]",
            self.lambda_f,
        )?;
        Ok(())
    }
}

impl EstimatorCfg {
    /// Its keys (`estimator.*`).
    pub fn validate(&self) -> Result<(), KeyError> {
        check(
            nonneg(self.noise_scale),
            "estimator.noise_scale",
            "must be >= 0",
            self.noise_scale,
        )?;
        check(
            self.stiffness_error.is_finite() && self.stiffness_error > -0.9,
            "estimator.stiffness_error",
            "must be a fraction above -0.9",
            self.stiffness_error,
        )?;
        Ok(())
    }
}

fn unknown(table: &str, key: &str, valid: &[&str]) -> KeyError {
    let mut s = format!("vehicle14 has no such name; valid: {}", valid.join(", "));
    if let Some(c) = did_you_mean(key, valid.iter().copied()) {
        s.push_str(&format!(" (did you mean `{c}`?)"));
    }
    KeyError::new(format!("{table}.{key}"), s)
}

/// The closest of `cands` to `name` when one is close enough to be a likely typo (edit
/// distance at most a third of the length; ties go to the longer shared prefix).
pub fn did_you_mean<'c>(name: &str, cands: impl Iterator<Item = &'c str>) -> Option<&'c str> {
    let mut best: Option<(usize, f64, &str)> = None;
    for c in cands {
        if c == name {
            continue;
        }
        let d = strsim::damerau_levenshtein(name, c);
        if d > (name.chars().count().max(c.chars().count()) / 3).max(1) {
            continue;
        }
        let jw = strsim::jaro_winkler(name, c);
        let better = best
            .is_none_or(|(bd, bj, bc)| d < bd || (d == bd && (jw > bj || (jw == bj && c < bc))));
        if better {
            best = Some((d, jw, c));
        }
    }
    best.map(|(_, _, c)| c)
}

/// What `symdyn simulate` takes besides the scenario.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Tyre model.
    pub variant: Option<Variant>,
    /// Integrator name.
    pub integrator: Option<Method>,
    /// Fixed step \[s\].
    pub dt: Option<f64>,
    /// `key=value` scenario overrides.
    pub set: Vec<(String, String)>,
    /// ARC on or off.
    pub arc: Option<bool>,
    /// The sideslip estimator on or off.
    pub estimator: Option<bool>,
    /// The driver through a lane-change course (`--driver`).
    pub driver: Option<DriverKind>,
    /// A model in the place of the car (`--model FILE.model`, compiled at run time).
    pub model: Option<&'static symdyn_models::ModelInfo>,
}

/// A model in the place of a scenario's car (`simulate --model FILE.model`), checked
/// against the car's names.
#[derive(Clone, Copy)]
pub struct CarModel(pub Vehicle);

impl std::fmt::Debug for CarModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "CarModel({} from {})",
            self.0.info.name, self.0.info.spec
        )
    }
}

/// The drivers through a lane-change course.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriverKind {
    /// Pure pursuit with preview (`steer.kind = "driver"`).
    PurePursuit,
    /// The NMPC driver (`steer.kind = "nmpc"`).
    Nmpc,
}

impl DriverKind {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DriverKind::PurePursuit => "pure-pursuit",
            DriverKind::Nmpc => "nmpc",
        }
    }

    /// By name: `pure-pursuit` (or `driver`) or `nmpc`.
    pub fn parse(s: &str) -> Result<DriverKind, String> {
        match s {
            "pure-pursuit" | "driver" => Ok(DriverKind::PurePursuit),
            "nmpc" => Ok(DriverKind::Nmpc),
            _ => Err(format!("unknown driver `{s}`: pure-pursuit or nmpc")),
        }
    }
}

/// Loads `which` (embedded name or file) with `o` applied and validates it; the error is
/// the message the CLI prints.
pub fn load_with(which: &str, o: &Overrides) -> Result<Scenario, String> {
    with_overrides(o, |set| load(which, set))
}

/// Parses scenario text (`origin` names it in errors) with `o` applied and validates it.
pub fn parse_with(origin: &str, text: &str, o: &Overrides) -> Result<Scenario, String> {
    with_overrides(o, |set| parse(origin, text, set))
}

fn with_overrides(
    o: &Overrides,
    read: impl FnOnce(&[(String, String)]) -> Result<Scenario, ScenarioError>,
) -> Result<Scenario, String> {
    let mut set = o.set.clone();
    match o.driver {
        // The pure-pursuit driver has its own table, `[driver]`: `[steer]` is only its kind.
        Some(DriverKind::PurePursuit) => {
            set.insert(0, ("steer".into(), "{ kind = \"driver\" }".into()))
        }
        // The NMPC's keys (`steer.horizon`, ...) of the scenario, if any, stay.
        Some(DriverKind::Nmpc) => set.insert(0, ("steer.kind".into(), "\"nmpc\"".into())),
        None => {}
    }
    if let Some(v) = o.variant {
        set.insert(0, ("variant".into(), format!("\"{}\"", v.name())));
    }
    if let Some(a) = o.arc {
        set.push(("arc.enabled".into(), a.to_string()));
    }
    if let Some(e) = o.estimator {
        set.push(("estimator.enabled".into(), e.to_string()));
    }
    let mut sc = read(&set).map_err(|e| e.to_string())?;
    if let Some(info) = o.model {
        sc.car = Some(CarModel(Vehicle::from_info(sc.variant, info)?));
    }
    if let Some(m) = &o.integrator {
        sc.integrator.method = *m;
        // A method named without a step runs adaptively when it can.
        if o.dt.is_none() && !m.needs_step() {
            sc.integrator.dt = None;
        }
    }
    if let Some(dt) = o.dt {
        sc.integrator.dt = Some(dt);
    }
    sc.validate()
        .map_err(|e| format!("scenario `{}`: {e}", sc.name))?;
    Ok(sc)
}
