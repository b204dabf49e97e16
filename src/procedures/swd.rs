//! The NHTSA procedures built on the slowly increasing steer: the SIS itself (A, the
//! steering-wheel angle at 0.3 g), the FMVSS 126 sine with dwell with NHTSA's data
//! processing, and the fishhook with its wheel lift.

use serde_json::{json, Map, Value};

use super::signal::{crossing, double_integral, interp, regression, Butterworth};
use super::{car, line, num, put, run_all, scenario, Chart, Figure, Line, Options, Report};
use crate::sim::Outcome;

const G: f64 = 9.81;
/// The SIS's steering rate [deg/s].
pub const SIS_RATE: f64 = 13.5;
/// The SIS's longest ramp \[s\] (to 162°; the wheel is held where a_y reaches 0.55 g).
const SIS_RAMP: f64 = 12.0;
/// The regression range of the SIS \[g\] (NHTSA's data processing).
pub const SIS_FIT: (f64, f64) = (0.1, 0.375);

/// The steering-wheel angle \[deg\], yaw rate [deg/s] and lateral acceleration [m/s²] of a
/// run, filtered as NHTSA processes them (12-pole zero-phase Butterworth: 10 Hz on the
/// angle, 6 Hz on yaw rate and a_y) and zeroed by their means over the 1.0 s before the
/// steering rate first exceeds 75 deg/s (before the start of steer when it never does).
pub struct Processed {
    /// Time \[s\].
    pub t: Vec<f64>,
    /// Steering-wheel angle \[deg\].
    pub steer: Vec<f64>,
    /// Yaw rate [deg/s].
    pub yaw_rate: Vec<f64>,
    /// Lateral acceleration at the CG [m/s²].
    pub a_y: Vec<f64>,
}

/// `o` processed; `t_start` is the start of steer of its input.
pub fn process(o: &Outcome, t_start: f64) -> Result<Processed, String> {
    let tr = &o.trace;
    let ix = o.ix;
    let t = tr.t.clone();
    let dt = t.get(1).map_or(0.0, |t1| t1 - t[0]);
    let fs = 1.0 / dt;
    let deg = 180.0 / std::f64::consts::PI;
    let f10 = Butterworth::low_pass(6, 10.0, fs)?;
    let f6 = Butterworth::low_pass(6, 6.0, fs)?;
    let steer = f10.filtfilt(
        &tr.u
            .iter()
            .map(|u| u[ix.delta_sw] * deg)
            .collect::<Vec<_>>(),
    );
    let yaw = f6.filtfilt(&tr.x.iter().map(|x| x[ix.r] * deg).collect::<Vec<_>>());
    let ay = f6.filtfilt(&tr.y.iter().map(|y| y[ix.a_y]).collect::<Vec<_>>());
    // The zeroing window ends where the steering rate first exceeds 75 deg/s.
    let end = (1..t.len())
        .find(|&i| ((steer[i] - steer[i - 1]) / dt).abs() > 75.0)
        .map_or(t_start, |i| t[i])
        .min(t_start);
    let window: Vec<usize> = (0..t.len())
        .filter(|&i| t[i] >= end - 1.0 && t[i] < end)
        .collect();
    let mean = |v: &[f64]| match window.len() {
        0 => 0.0,
        n => window.iter().map(|&i| v[i]).sum::<f64>() / n as f64,
    };
    let zero = |v: Vec<f64>| {
        let m = mean(&v);
        v.into_iter().map(|x| x - m).collect::<Vec<_>>()
    };
    Ok(Processed {
        t,
        steer: zero(steer),
        yaw_rate: zero(yaw),
        a_y: zero(ay),
    })
}

/// One SIS run's regression.
#[derive(Clone, Debug)]
pub struct SisRun {
    /// The angle at 0.3 g in the run's direction \[deg\] (signed).
    pub a_deg: f64,
    /// The regression's slope [deg/g].
    pub slope: f64,
    /// The largest |a_y| reached \[g\].
    pub peak_g: f64,
}

/// The regression of a SIS run (direction `dir` = ±1): the angle against a_y over
/// 0.1–0.375 g up to where the run first reaches 0.375 g; the angle at 0.3 g.
pub fn sis_run(p: &Processed, dir: f64, label: &str) -> Result<SisRun, String> {
    let ay_g: Vec<f64> = p.a_y.iter().map(|a| dir * a / G).collect();
    let peak_g = ay_g.iter().fold(0.0_f64, |m, v| m.max(*v));
    let Some(stop) = ay_g.iter().position(|&a| a >= SIS_FIT.1) else {
        return Err(format!(
            "run `{label}`: the lateral acceleration reached only {peak_g:.3} g; the SIS regression needs {} g (more grip, or a car that turns)",
            SIS_FIT.1
        ));
    };
    let (xs, ys): (Vec<f64>, Vec<f64>) = (0..=stop)
        .filter(|&i| ay_g[i] >= SIS_FIT.0 && ay_g[i] <= SIS_FIT.1)
        .map(|i| (ay_g[i], dir * p.steer[i]))
        .unzip();
    let (c, k) = regression(&xs, &ys)
        .ok_or_else(|| format!("run `{label}`: too few samples between 0.1 and 0.375 g"))?;
    Ok(SisRun {
        a_deg: dir * (c + k * 0.3),
        slope: k,
        peak_g,
    })
}

/// The SIS's A, its runs and their rows of result.json.
type Sis = (f64, Vec<(String, Outcome)>, Vec<Value>);

/// One car's and direction's curves against amplitude: yaw ratios at 1.00 s and 1.75 s
/// and the displacement.
struct Curves {
    name: String,
    r100: Vec<(f64, f64)>,
    r175: Vec<(f64, f64)>,
    y: Vec<(f64, f64)>,
}

/// The SIS scenarios and their analysis.
fn sis_runs(o: &Options) -> Result<Sis, String> {
    let mut scs = Vec::new();
    let mut labels = Vec::new();
    for (dir, name) in [(1.0, "ccw"), (-1.0, "cw")] {
        for k in 1..=3 {
            let label = format!("sis_{name}_{k}");
            let text = format!(
                "duration = {d}\nspeed_kmh = 80.0\n[integrator]\nmethod = \"rk4\"\ndt = 0.001\n[steer]\nkind = \"ramp\"\nrate_deg_s = {r}\nt_start = 1.0\nstop_g = 0.55\n",
                d = 1.0 + SIS_RAMP + 0.5,
                r = dir * SIS_RATE,
            );
            scs.push(scenario(o, &label, &text, None)?);
            labels.push((label, dir, name));
        }
    }
    let outs = run_all(&scs)?;
    let mut rows = Vec::new();
    let mut sum = 0.0;
    let mut runs = Vec::new();
    for ((label, dir, name), out) in labels.into_iter().zip(outs) {
        let p = process(&out, 1.0)?;
        let r = sis_run(&p, dir, &label)?;
        sum += r.a_deg.abs();
        rows.push(json!({
            "name": label,
            "direction": name,
            "A_deg": num(r.a_deg),
            "slope_deg_per_g": num(r.slope),
            "peak_a_y_g": num(r.peak_g),
        }));
        runs.push((label, out));
    }
    // The six |A| averaged, to 0.1 deg.
    let a = (sum / 6.0 * 10.0).round() / 10.0;
    Ok((a, runs, rows))
}

/// `symdyn procedure sis`.
pub fn sis(o: &Options) -> Result<Report, String> {
    let (a, runs, rows) = sis_runs(o)?;
    let (mut m, mut u) = (Map::new(), Map::new());
    put(&mut m, &mut u, "A_deg", a, "deg");
    put(&mut m, &mut u, "rate_deg_s", SIS_RATE, "deg/s");
    put(&mut m, &mut u, "speed_kmh", 80.0, "km/h");
    let mut result = Value::Object(m);
    result["procedure"] = json!("sis");
    result["car"] = car(&runs[0].1.scenario, &runs[0].1);
    result["units"] = Value::Object(u);
    result["regression_g"] = json!([SIS_FIT.0, SIS_FIT.1]);
    result["runs"] = Value::Array(rows);
    let charts = vec![
        Chart {
            title: "steering-wheel angle against lateral acceleration".into(),
            x_label: "a_y [g]".into(),
            y_label: "steering-wheel angle [deg]".into(),
            lines: runs
                .iter()
                .step_by(3)
                .map(|(l, o)| {
                    let p = process(o, 1.0).ok();
                    Line {
                        name: l.clone(),
                        points: p
                            .map(|p| {
                                p.a_y
                                    .iter()
                                    .zip(&p.steer)
                                    .map(|(a, s)| (a / G, *s))
                                    .collect()
                            })
                            .unwrap_or_default(),
                    }
                })
                .collect(),
        },
        Chart {
            title: "lateral acceleration".into(),
            x_label: "t [s]".into(),
            y_label: "a_y [m/s^2]".into(),
            lines: runs
                .iter()
                .step_by(3)
                .map(|(l, o)| line(o, l, |i| o.trace.y[i][o.ix.a_y]))
                .collect(),
        },
    ];
    Ok(Report {
        procedure: "sis".into(),
        result,
        runs,
        figures: vec![Figure {
            name: "sis".into(),
            title: format!("SIS: A = {a:.1} deg"),
            charts,
        }],
    })
}

/// The FMVSS 126 amplitude series for `a` \[deg\]: 1.5A, then +0.5A per run; the last
/// the greater of 6.5A and 270°, or 300° when 6.5A is above 300°.
pub fn amplitudes(a: f64) -> Vec<f64> {
    let last = if 6.5 * a <= 300.0 {
        (6.5 * a).max(270.0)
    } else {
        300.0
    };
    let mut v = Vec::new();
    let mut k = 3.0;
    while 0.5 * k * a < last - 1e-9 && v.len() < 200 {
        v.push(0.5 * k * a);
        k += 1.0;
    }
    v.push(last);
    v
}

/// One sine-with-dwell run's metrics.
#[derive(Clone, Debug)]
pub struct SwdRun {
    /// Beginning of steer \[s\].
    pub bos: f64,
    /// Completion of steer \[s\].
    pub cos: f64,
    /// The first yaw-rate peak after the reversal, in its direction [deg/s].
    pub peak: f64,
    /// ψ̇(COS + 1.00 s) / ψ̇_peak.
    pub ratio_100: f64,
    /// ψ̇(COS + 1.75 s) / ψ̇_peak.
    pub ratio_175: f64,
    /// Y(BOS + 1.07 s) in the initial steer's direction \[m\].
    pub displacement: f64,
}

/// NHTSA's metrics of a processed sine-with-dwell run (`dir` = ±1, the first steer's
/// way; `dwell_end` the commanded end of the dwell \[s\]).
pub fn swd_metrics(p: &Processed, dir: f64, dwell_end: f64) -> Result<SwdRun, String> {
    let s: Vec<f64> = p.steer.iter().map(|v| dir * v).collect();
    let bos = crossing(&p.t, &s, 5.0, true, 0.0).ok_or("the steer never reached 5 deg")?;
    // The angle rises back through zero after the dwell: the completion of steer.
    let cos =
        crossing(&p.t, &s, 0.0, true, dwell_end).ok_or("the steer never came back to zero")?;
    // The reversal: the angle crossing zero after its first peak.
    let rev = crossing(&p.t, &s, 0.0, false, bos).ok_or("the steer never reversed")?;
    let r: Vec<f64> = p.yaw_rate.iter().map(|v| -dir * v).collect();
    // The first local peak of the yaw rate the reversal produces.
    let i0 = p.t.iter().position(|&t| t >= rev).unwrap_or(0);
    let mut peak_i = None;
    for i in i0.max(1)..p.t.len().saturating_sub(1) {
        if r[i] > 0.0 && r[i] >= r[i - 1] && r[i] > r[i + 1] {
            peak_i = Some(i);
            break;
        }
    }
    let peak = peak_i.map_or(f64::NAN, |i| r[i]);
    let at = |t: f64| -dir * interp(&p.t, &p.yaw_rate, t);
    let displacement = dir * double_integral(&p.t, &p.a_y, bos, bos + 1.07);
    Ok(SwdRun {
        bos,
        cos,
        peak,
        ratio_100: at(cos + 1.0) / peak,
        ratio_175: at(cos + 1.75) / peak,
        displacement,
    })
}

/// The FMVSS 126 criteria.
pub const RATIO_100_MAX: f64 = 0.35;
/// ψ̇(COS + 1.75) / ψ̇_peak bound.
pub const RATIO_175_MAX: f64 = 0.20;
/// The lateral displacement a car of GVWR ≤ 3,500 kg must reach at 5A and above \[m\].
pub const DISPLACEMENT_MIN: f64 = 1.83;

/// `symdyn procedure sine-with-dwell`.
pub fn sine_with_dwell(o: &Options) -> Result<Report, String> {
    let (a, mut runs, sis_rows) = sis_runs(o)?;
    let amps = amplitudes(a);
    let cars: Vec<bool> = match o.esc {
        Some(e) => vec![e],
        None => vec![false, true],
    };
    let swd = crate::steer::SineWithDwell {
        amplitude_deg: 0.0,
        t_start: 1.0,
        frequency_hz: 0.7,
        dwell: 0.5,
    };
    let mut scs = Vec::new();
    let mut meta = Vec::new();
    for &esc in &cars {
        for (dir, dname) in [(1.0, "ccw"), (-1.0, "cw")] {
            for (k, amp) in amps.iter().enumerate() {
                let label = format!(
                    "swd_esc-{}_{dname}_{:02}",
                    if esc { "on" } else { "off" },
                    k + 1
                );
                let text = format!(
                    "duration = {d}\nspeed_kmh = 80.0\n[integrator]\nmethod = \"rk4\"\ndt = 0.0005\n[cruise]\ncoast_from = {t0}\n[steer]\nkind = \"sine_with_dwell\"\namplitude_deg = {amp}\nt_start = {t0}\nfrequency_hz = 0.7\ndwell = 0.5\n",
                    d = swd.completion() + 2.25,
                    amp = dir * amp,
                    t0 = swd.t_start,
                );
                scs.push(scenario(o, &label, &text, Some(esc))?);
                meta.push((label, esc, dir, dname, *amp));
            }
        }
    }
    let outs = super::run_each(&scs)?;
    let dwell_end = swd.t_start + 0.75 / swd.frequency_hz + swd.dwell;
    let mut per_car: Vec<(bool, Vec<Value>, Vec<Value>)> =
        cars.iter().map(|&e| (e, Vec::new(), Vec::new())).collect();
    let mut curves: Vec<Curves> = Vec::new();
    for ((label, esc, dir, dname, amp), out) in meta.into_iter().zip(outs) {
        let out = match out {
            Ok(o) => o,
            Err(e) => {
                // A car that left the model's range (a spin into a rollover) fails the run.
                let c = per_car.iter_mut().find(|c| c.0 == esc).ok_or("no car")?;
                c.2.push(json!({"run": label, "amplitude_deg": amp, "criterion": "the run failed (left the model's range)", "error": e}));
                c.1.push(json!({"name": label, "esc": if esc { "on" } else { "off" }, "direction": dname, "amplitude_deg": amp, "error": e}));
                continue;
            }
        };
        let p = process(&out, swd.t_start)?;
        let m = swd_metrics(&p, dir, dwell_end).map_err(|e| format!("run `{label}`: {e}"))?;
        let c = per_car.iter_mut().find(|c| c.0 == esc).ok_or("no car")?;
        let needs_y = amp >= 5.0 * a - 1e-9;
        let mut fail = |crit: &str, v: f64| {
            c.2.push(
                json!({"run": label, "amplitude_deg": amp, "criterion": crit, "value": num(v)}),
            );
        };
        // NaN (no peak) fails too.
        let (ok100, ok175) = (m.ratio_100 <= RATIO_100_MAX, m.ratio_175 <= RATIO_175_MAX);
        let ok_y = m.displacement >= DISPLACEMENT_MIN;
        if !ok100 {
            fail("yaw_ratio_1_00s <= 0.35", m.ratio_100);
        }
        if !ok175 {
            fail("yaw_ratio_1_75s <= 0.20", m.ratio_175);
        }
        if needs_y && !ok_y {
            fail(
                "lateral_displacement_m >= 1.83 (amplitude >= 5A)",
                m.displacement,
            );
        }
        c.1.push(json!({
            "name": label,
            "esc": if esc { "on" } else { "off" },
            "direction": dname,
            "amplitude_deg": amp,
            "amplitude_A": amp / a,
            "bos_s": num(m.bos),
            "cos_s": num(m.cos),
            "yaw_rate_peak_deg_s": num(m.peak),
            "yaw_ratio_1_00s": num(m.ratio_100),
            "yaw_ratio_1_75s": num(m.ratio_175),
            "lateral_displacement_m": num(m.displacement),
            "criteria": {
                "yaw_ratio_1_00s": {"max": RATIO_100_MAX, "pass": m.ratio_100 <= RATIO_100_MAX},
                "yaw_ratio_1_75s": {"max": RATIO_175_MAX, "pass": m.ratio_175 <= RATIO_175_MAX},
                "lateral_displacement_m": {"min": DISPLACEMENT_MIN, "applies": needs_y,
                    "pass": !needs_y || m.displacement >= DISPLACEMENT_MIN},
            },
        }));
        let key = format!("ESC {} {dname}", if esc { "on" } else { "off" });
        if !curves.iter().any(|c| c.name == key) {
            curves.push(Curves {
                name: key.clone(),
                r100: Vec::new(),
                r175: Vec::new(),
                y: Vec::new(),
            });
        }
        if let Some(cv) = curves.iter_mut().find(|c| c.name == key) {
            cv.r100.push((amp, m.ratio_100));
            cv.r175.push((amp, m.ratio_175));
            cv.y.push((amp, m.displacement));
        }
        runs.push((label, out));
    }
    let mut cars_json = Map::new();
    for (esc, rows, failed) in &per_car {
        cars_json.insert(
            format!("esc_{}", if *esc { "on" } else { "off" }),
            json!({
                "verdict": if failed.is_empty() { "pass" } else { "fail" },
                "failed": failed,
                "runs": rows,
            }),
        );
    }
    // The regulation tests the car with its ESC: the overall verdict is the ESC-on car's
    // when both ran.
    let main = per_car
        .iter()
        .find(|c| c.0)
        .or(per_car.first())
        .ok_or("no car")?;
    let (mut m, mut u) = (Map::new(), Map::new());
    put(&mut m, &mut u, "A_deg", a, "deg");
    let mut result = Value::Object(m);
    result["procedure"] = json!("sine-with-dwell");
    result["car"] = car(&runs[0].1.scenario, &runs[0].1);
    result["verdict"] = json!(if main.2.is_empty() { "pass" } else { "fail" });
    result["verdict_esc"] = json!(if main.0 { "on" } else { "off" });
    result["failed"] = Value::Array(main.2.clone());
    result["amplitudes_deg"] = json!(amps);
    for (k, v) in [
        ("yaw_ratio_1_00s", "1"),
        ("yaw_ratio_1_75s", "1"),
        ("lateral_displacement_m", "m"),
        ("amplitude_deg", "deg"),
        ("yaw_rate_peak_deg_s", "deg/s"),
    ] {
        u.insert(k.into(), json!(v));
    }
    result["units"] = Value::Object(u);
    result["criteria"] = json!({
        "yaw_ratio_1_00s": format!("<= {RATIO_100_MAX} in every run"),
        "yaw_ratio_1_75s": format!("<= {RATIO_175_MAX} in every run"),
        "lateral_displacement_m": format!(">= {DISPLACEMENT_MIN} m at BOS + 1.07 s in runs of amplitude >= 5A (GVWR <= 3500 kg)"),
    });
    result["cars"] = Value::Object(cars_json);
    result["sis"] = Value::Array(sis_rows);
    let mk = |title: &str, y: &str, which: usize, limit: Option<f64>| {
        let mut lines: Vec<Line> = curves
            .iter()
            .map(|c| Line {
                name: c.name.clone(),
                points: match which {
                    1 => c.r100.clone(),
                    2 => c.r175.clone(),
                    _ => c.y.clone(),
                },
            })
            .collect();
        if let Some(l) = limit {
            lines.push(Line {
                name: format!("limit {l}"),
                points: vec![(amps[0], l), (*amps.last().unwrap_or(&300.0), l)],
            });
        }
        Chart {
            title: title.into(),
            x_label: "amplitude [deg]".into(),
            y_label: y.into(),
            lines,
        }
    };
    let mut figures = vec![Figure {
        name: "sine-with-dwell".into(),
        title: format!("sine with dwell, A = {a:.1} deg"),
        charts: vec![
            mk(
                "yaw rate 1.00 s after COS / peak",
                "ratio [1]",
                1,
                Some(RATIO_100_MAX),
            ),
            mk(
                "yaw rate 1.75 s after COS / peak",
                "ratio [1]",
                2,
                Some(RATIO_175_MAX),
            ),
            mk(
                "lateral displacement at BOS + 1.07 s",
                "Y [m]",
                3,
                Some(DISPLACEMENT_MIN),
            ),
        ],
    }];
    // The largest runs, ESC off against on.
    let last = amps.len();
    let big: Vec<&(String, Outcome)> = runs
        .iter()
        .filter(|(l, _)| l.ends_with(&format!("ccw_{last:02}")))
        .collect();
    if !big.is_empty() {
        let ts = |f: &dyn Fn(&Outcome, usize) -> f64, title: &str, y: &str| Chart {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: y.into(),
            lines: big.iter().map(|(l, o)| line(o, l, |i| f(o, i))).collect(),
        };
        let deg = 180.0 / std::f64::consts::PI;
        figures.push(Figure {
            name: "sine-with-dwell-largest".into(),
            title: format!(
                "the largest runs ({:.0} deg, counter-clockwise)",
                amps[last - 1]
            ),
            charts: vec![
                ts(
                    &|o, i| o.trace.u[i][o.ix.delta_sw] * deg,
                    "steering-wheel angle",
                    "deg",
                ),
                ts(&|o, i| o.trace.x[i][o.ix.r] * deg, "yaw rate", "deg/s"),
                ts(
                    &|o, i| o.trace.y[i][o.ix.a_y],
                    "lateral acceleration",
                    "m/s^2",
                ),
                ts(&|o, i| o.trace.y[i][o.ix.beta] * deg, "sideslip", "deg"),
            ],
        });
    }
    Ok(Report {
        procedure: "sine-with-dwell".into(),
        result,
        runs,
        figures,
    })
}

/// Two-wheel lift: both tyres of one side at least this far off the road at once \[mm\].
pub const TWO_WHEEL_LIFT_MM: f64 = 50.8;
/// The fishhook's entry speeds \[mph\].
pub const FISHHOOK_MPH: [f64; 5] = [35.0, 40.0, 45.0, 47.5, 50.0];

/// Each wheel's height above the road \[mm\] at each row of `o`: the tyre's free
/// clearance `z_u − z_r − F_z0/k_t` where positive (the point-contact tyre leaves the
/// road at zero deflection), zero on the road.
pub fn wheel_lift(o: &Outcome) -> Result<Vec<[f64; 4]>, String> {
    let veh = crate::vehicle::Vehicle::of(&o.scenario);
    let info = veh.info;
    let p = |n: &str| {
        info.param_names
            .iter()
            .position(|k| *k == n)
            .map(|i| o.params[i])
            .ok_or_else(|| format!("the car has no parameter `{n}` (wheel lift needs it)"))
    };
    let (m_s, m_u, g, a, b, k_t) = (p("m_s")?, p("m_u")?, p("g")?, p("a")?, p("b")?, p("k_t")?);
    let l = a + b;
    let fz0 = [
        m_s * g * b / (2.0 * l) + m_u * g,
        m_s * g * b / (2.0 * l) + m_u * g,
        m_s * g * a / (2.0 * l) + m_u * g,
        m_s * g * a / (2.0 * l) + m_u * g,
    ];
    let zu: Vec<usize> = ["z_u_fl", "z_u_fr", "z_u_rl", "z_u_rr"]
        .iter()
        .map(|n| {
            info.state_names
                .iter()
                .position(|k| k == n)
                .ok_or_else(|| format!("the car has no state `{n}`"))
        })
        .collect::<Result<_, _>>()?;
    let ix = o.ix;
    Ok((0..o.trace.t.len())
        .map(|i| {
            std::array::from_fn(|k| {
                let clear = o.trace.x[i][zu[k]] - o.trace.u[i][ix.z_r[k]] - fz0[k] / k_t;
                (clear * 1000.0).max(0.0)
            })
        })
        .collect())
}

/// `symdyn procedure fishhook`.
pub fn fishhook(o: &Options) -> Result<Report, String> {
    let (a, mut runs, sis_rows) = sis_runs(o)?;
    let amp = 6.5 * a;
    let mut scs = Vec::new();
    let mut meta = Vec::new();
    for (dir, dname) in [(1.0, "left-right"), (-1.0, "right-left")] {
        for mph in FISHHOOK_MPH {
            let label = format!("fishhook_{dname}_{}mph", mph.to_string().replace('.', "_"));
            let text = format!(
                "duration = 9.0\nspeed_kmh = {kmh}\n[integrator]\nmethod = \"rk4\"\ndt = 0.0005\n[cruise]\ncoast_from = 1.0\n[steer]\nkind = \"fishhook\"\namplitude_deg = {a}\nt_start = 1.0\nrate_deg_s = 720.0\nroll_rate_deg_s = 1.5\nhold = 3.0\n",
                kmh = mph * 1.609344,
                a = dir * amp,
            );
            scs.push(scenario(o, &label, &text, None)?);
            meta.push((label, dname, mph));
        }
    }
    let outs = super::run_each(&scs)?;
    let mut rows = Vec::new();
    let mut failed = Vec::new();
    let mut lift_lines = Vec::new();
    for ((label, dname, mph), out) in meta.into_iter().zip(outs) {
        let out = match out {
            Ok(o) => o,
            Err(e) => {
                // The car left the model's range: a wheel a metre off the road (it rolled
                // over), or another state beyond its plausible magnitude.
                let rolled = ["z_u_fl", "z_u_fr", "z_u_rl", "z_u_rr", "phi"]
                    .iter()
                    .any(|n| e.contains(&format!("state `{n}`")));
                failed.push(json!({"run": label, "criterion": if rolled { "rolled over (the run left the model's range)" } else { "the run failed" }, "speed_mph": mph, "error": e}));
                rows.push(json!({"name": label, "order": dname, "speed_mph": mph, "amplitude_deg": amp, "two_wheel_lift": rolled, "error": e}));
                continue;
            }
        };
        let lift = wheel_lift(&out)?;
        let max: [f64; 4] = std::array::from_fn(|k| lift.iter().fold(0.0_f64, |m, l| m.max(l[k])));
        let two = lift.iter().any(|l| {
            (l[0] >= TWO_WHEEL_LIFT_MM && l[2] >= TWO_WHEEL_LIFT_MM)
                || (l[1] >= TWO_WHEEL_LIFT_MM && l[3] >= TWO_WHEEL_LIFT_MM)
        });
        let deg = 180.0 / std::f64::consts::PI;
        let roll = out
            .trace
            .x
            .iter()
            .fold(0.0_f64, |m, x| m.max(x[out.ix.phi].abs()))
            * deg;
        if two {
            failed.push(json!({"run": label, "criterion": "no two-wheel lift (both tyres of one side >= 50.8 mm)", "speed_mph": mph}));
        }
        rows.push(json!({
            "name": label,
            "order": dname,
            "speed_mph": mph,
            "amplitude_deg": amp,
            "wheel_lift_mm": {"fl": num(max[0]), "fr": num(max[1]), "rl": num(max[2]), "rr": num(max[3])},
            "two_wheel_lift": two,
            "peak_roll_deg": num(roll),
        }));
        if dname == "left-right" && mph == 50.0 {
            let names = ["fl", "fr", "rl", "rr"];
            for k in 0..4 {
                lift_lines.push(Line {
                    name: format!("{} (50 mph)", names[k]),
                    points: out
                        .trace
                        .t
                        .iter()
                        .zip(&lift)
                        .map(|(t, l)| (*t, l[k]))
                        .collect(),
                });
            }
        }
        runs.push((label, out));
    }
    let (mut m, mut u) = (Map::new(), Map::new());
    put(&mut m, &mut u, "A_deg", a, "deg");
    put(&mut m, &mut u, "amplitude_deg", amp, "deg");
    u.insert("wheel_lift_mm".into(), json!("mm"));
    u.insert("speed_mph".into(), json!("mph"));
    let mut result = Value::Object(m);
    result["procedure"] = json!("fishhook");
    result["car"] = car(&runs[0].1.scenario, &runs[0].1);
    result["verdict"] = json!(if failed.is_empty() { "pass" } else { "fail" });
    result["failed"] = Value::Array(failed);
    result["definition"] = json!("wheel lift: the tyre's clearance z_u - z_r - F_z0/k_t above the road (point contact); two-wheel lift: both tyres of one side at least 50.8 mm (2 in) off the road at once");
    result["units"] = Value::Object(u);
    result["runs"] = Value::Array(rows);
    result["sis"] = Value::Array(sis_rows);
    let deg = 180.0 / std::f64::consts::PI;
    let pick: Vec<&(String, Outcome)> = runs
        .iter()
        .filter(|(l, _)| l.starts_with("fishhook_left-right"))
        .collect();
    let ts = |f: &dyn Fn(&Outcome, usize) -> f64, title: &str, y: &str| Chart {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        lines: pick.iter().map(|(l, o)| line(o, l, |i| f(o, i))).collect(),
    };
    let charts = vec![
        ts(
            &|o, i| o.trace.u[i][o.ix.delta_sw] * deg,
            "steering-wheel angle",
            "deg",
        ),
        ts(&|o, i| o.trace.x[i][o.ix.phi] * deg, "roll angle", "deg"),
        ts(&|o, i| o.trace.x[i][o.ix.dphi] * deg, "roll rate", "deg/s"),
        Chart {
            title: "wheel lift at 50 mph".into(),
            x_label: "t [s]".into(),
            y_label: "mm".into(),
            lines: lift_lines,
        },
    ];
    Ok(Report {
        procedure: "fishhook".into(),
        result,
        runs,
        figures: vec![Figure {
            name: "fishhook".into(),
            title: format!("fishhook, 6.5 A = {amp:.1} deg, left first"),
            charts,
        }],
    })
}
