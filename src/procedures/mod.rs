//! The standard vehicle tests (`symdyn procedure NAME`): each builds ordinary scenarios,
//! runs them, processes the traces as its standard says and returns its metrics (with
//! units), a verdict where the standard has one, the runs and the figures to draw.
//! Definitions and which document each follows: `docs/procedures.md`.

pub mod iso4138;
pub mod iso7401;
pub mod ride;
pub mod signal;
pub mod swd;

use serde_json::{json, Map, Value};

use crate::scenario::{Overrides, Scenario};
use crate::sim::Outcome;
use crate::vehicle::Variant;

/// The procedures: name and one line.
pub const LIST: &[(&str, &str)] = &[
    (
        "sis",
        "slowly increasing steer at 80 km/h, 13.5 deg/s, 3 runs each way: A, the angle at 0.3 g",
    ),
    (
        "sine-with-dwell",
        "FMVSS 126 / UN R140 sine with dwell (0.7 Hz, 0.5 s dwell, coasting from 80 km/h), ESC off and on: yaw-rate ratios, lateral displacement, verdict",
    ),
    (
        "fishhook",
        "NHTSA fishhook, 6.5 A at 720 deg/s, countersteer at the roll-rate peak, 35-50 mph: wheel lift, two-wheel-lift verdict",
    ),
    (
        "iso4138",
        "ISO 4138 steady-state circular driving, constant radius: understeer, sideslip and roll gradients, max a_y",
    ),
    (
        "iso7401",
        "ISO 7401 step steer (response times, overshoot) and random-steer frequency response beside the linearisation",
    ),
    (
        "ride",
        "ISO 8608 random road, ISO 2631-1 weighted seat accelerations (Wk, Wd), VDV, comfort band; 14-DOF car and ride7",
    ),
];

/// What a procedure takes besides its name.
#[derive(Clone, Debug)]
pub struct Options {
    /// The car's tyre variant.
    pub variant: Option<Variant>,
    /// A model in the place of the car (`--model`).
    pub model: Option<&'static symdyn_models::ModelInfo>,
    /// Scenario overrides applied to every run (`--set`, `--params`).
    pub set: Vec<(String, String)>,
    /// ESC on or off (`None`: the procedure's own choice; sine with dwell runs both).
    pub esc: Option<bool>,
    /// ISO 4138's radius \[m\].
    pub radius: f64,
    /// ISO 4138's highest a_y level [m/s²].
    pub max_a_y: f64,
    /// The test speed [km/h] (ISO 7401, ride), when not the procedure's default.
    pub speed_kmh: Option<f64>,
    /// ISO 8608 class.
    pub class: String,
    /// The ride's road length \[m\].
    pub length_m: f64,
    /// The ride road's seed.
    pub seed: u64,
    /// ISO 7401's random steer RMS \[deg\].
    pub rms_deg: f64,
    /// The seat point (forward of, left of, above the CG) \[m\].
    pub seat: [f64; 3],
}

impl Default for Options {
    fn default() -> Self {
        Options {
            variant: None,
            model: None,
            set: Vec::new(),
            esc: None,
            radius: 100.0,
            max_a_y: 12.0,
            speed_kmh: None,
            class: "C".into(),
            length_m: 250.0,
            seed: 1,
            rms_deg: 10.0,
            seat: [0.3, 0.35, 0.2],
        }
    }
}

/// One line of a figure.
#[derive(Clone, Debug)]
pub struct Line {
    /// Legend.
    pub name: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
}

/// One chart.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x label.
    pub x_label: String,
    /// y label.
    pub y_label: String,
    /// Lines.
    pub lines: Vec<Line>,
}

/// A figure: a grid of charts, `DIR/<name>.png`.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem.
    pub name: String,
    /// Title.
    pub title: String,
    /// Charts.
    pub charts: Vec<Chart>,
}

/// What a procedure gives.
#[derive(Debug)]
pub struct Report {
    /// The procedure's name.
    pub procedure: String,
    /// `result.json`: metrics, units, verdict, runs.
    pub result: Value,
    /// The runs, each with its label (its CSV is `DIR/<label>.csv`).
    pub runs: Vec<(String, Outcome)>,
    /// The figures.
    pub figures: Vec<Figure>,
}

/// Runs procedure `name`.
pub fn run(name: &str, o: &Options) -> Result<Report, String> {
    match name {
        "sis" => swd::sis(o),
        "sine-with-dwell" => swd::sine_with_dwell(o),
        "fishhook" => swd::fishhook(o),
        "iso4138" => iso4138::run(o),
        "iso7401" => iso7401::run(o),
        "ride" => ride::run(o),
        _ => Err(
            match crate::scenario::did_you_mean(name, LIST.iter().map(|(n, _)| *n)) {
                Some(s) => format!(
                    "unknown procedure `{name}`; did you mean `{s}`? (`symdyn procedure --list`)"
                ),
                None => format!(
                    "unknown procedure `{name}`; the procedures: {}",
                    LIST.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                ),
            },
        ),
    }
}

/// A scenario of the procedure from its TOML `text`, with the options' car, variant and
/// overrides (and `esc`, when given) applied; `label` names it.
pub fn scenario(
    o: &Options,
    label: &str,
    text: &str,
    esc: Option<bool>,
) -> Result<Scenario, String> {
    let mut set = o.set.clone();
    if let Some(e) = esc.or(o.esc) {
        set.push(("esc.enabled".into(), e.to_string()));
    }
    let ov = Overrides {
        variant: o.variant,
        set,
        model: o.model,
        ..Overrides::default()
    };
    let text = format!("name = \"{label}\"\n{text}");
    crate::scenario::parse_with(&format!("procedure run `{label}`"), &text, &ov)
}

/// Runs `scs` (as lanes of ensembles, on every core); the first failure is the error.
pub fn run_all(scs: &[Scenario]) -> Result<Vec<Outcome>, String> {
    run_each(scs)?.into_iter().collect()
}

/// Runs `scs` as [`run_all`] does; each run's own failure (a car that rolled over and
/// left the model's range) is its result.
pub fn run_each(scs: &[Scenario]) -> Result<Vec<Result<Outcome, String>>, String> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let per = scs
        .len()
        .div_ceil(threads)
        .next_multiple_of(crate::vehicle::LANES)
        .max(1);
    let results: Vec<Vec<_>> = std::thread::scope(|s| {
        let hs: Vec<_> = scs
            .chunks(per)
            .map(|c| s.spawn(move || crate::sim::run_lanes(c)))
            .collect();
        hs.into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let flat: Vec<_> = results.into_iter().flatten().collect();
    if flat.len() != scs.len() {
        return Err("a run's thread stopped".into());
    }
    Ok(flat
        .into_iter()
        .map(|r| r.map_err(|e| e.to_string()))
        .collect())
}

/// A metric with its unit, into `metrics` and `units`.
pub fn put(
    metrics: &mut Map<String, Value>,
    units: &mut Map<String, Value>,
    k: &str,
    v: f64,
    unit: &str,
) {
    metrics.insert(k.into(), num(v));
    units.insert(k.into(), json!(unit));
}

/// A number for JSON (NaN and infinities as null).
pub fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// The car's description for result.json.
pub fn car(sc: &Scenario, o: &Outcome) -> Value {
    json!({
        "model": o.model,
        "variant": sc.variant.name(),
        "spec": crate::vehicle::Vehicle::of(sc).info.spec,
    })
}

/// A time series of a run as a line.
pub fn line(o: &Outcome, name: &str, f: impl Fn(usize) -> f64) -> Line {
    Line {
        name: name.into(),
        points: (0..o.trace.t.len()).map(|i| (o.trace.t[i], f(i))).collect(),
    }
}

/// The car's parameters as `sc` runs them (its defaults with `params.*` applied), in the
/// car's order.
pub fn params(sc: &Scenario) -> Vec<f64> {
    let veh = crate::vehicle::Vehicle::of(sc);
    let mut p = veh.p0.to_vec();
    for (k, v) in &sc.params {
        if let Some(i) = veh.info.param_names.iter().position(|n| n == k) {
            p[i] = *v;
        }
    }
    p
}

/// The car's parameter `name` as `sc` runs it; `None` for a name the car does not have.
pub fn param(sc: &Scenario, name: &str) -> Option<f64> {
    let veh = crate::vehicle::Vehicle::of(sc);
    let i = veh.info.param_names.iter().position(|k| *k == name)?;
    Some(params(sc)[i])
}

/// The speed limit of the car (the cruise control's 0.5 g of drive against drag and
/// rolling resistance) [km/h], for the error of a speed it cannot reach.
pub fn check_speed(sc: &Scenario, kmh: f64, key: &str) -> Result<(), String> {
    let ix = crate::vehicle::Vehicle::of(sc).ix;
    let p = params(sc);
    let get = |n: &str| param(sc, n);
    let m = p[ix.p_m_s] + 4.0 * p[ix.p_m_u];
    let drag = 0.5 * get("rho").unwrap_or(1.2) * get("CdA").unwrap_or(0.7);
    let roll = get("f_r").unwrap_or(0.012) * m * 9.81;
    let drive = 0.5 * 9.81 * m;
    let v_max = ((drive - roll).max(0.0) / drag.max(1e-9)).sqrt() * 3.6;
    let v_max = v_max.min(300.0);
    if !(kmh.is_finite() && kmh > 0.0) {
        return Err(format!(
            "{key} {kmh}: the speed must be a positive number of km/h"
        ));
    }
    if kmh > v_max {
        return Err(format!(
            "{key} {kmh}: the car cannot reach {kmh} km/h (its drive of 0.5 g against drag and rolling resistance holds at most {v_max:.0} km/h)"
        ));
    }
    Ok(())
}
