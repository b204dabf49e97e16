//! Ride comfort on an ISO 8608 road: the car at constant speed over a seeded profile of
//! the class (two independent tracks, the rear wheels on the front ones' tracks), the
//! seat point's accelerations (rigid body, small angles) weighted by ISO 2631-1 (Wk
//! vertical, Wd horizontal), their RMS, VDV, crest factor, running-RMS maximum and the
//! comfort band; on the 14-DOF car and on `ride7` driven by the same road.

use serde_json::{json, Map, Value};

use super::signal::{comfort, psd, WD, WK};
use super::{car, num, put, run_all, scenario, Chart, Figure, Line, Options, Report};
use crate::road::{class_value, rms, Surface, Track};
use crate::sim::Outcome;

/// The profile's band [cycles/m] (ISO 8608's 0.011–2.83).
pub const BAND: (f64, f64) = (0.011, 2.83);
/// The sample period of the ride's records \[s\].
const DT: f64 = 0.002;

/// The seat's weighted figures of one model.
#[derive(Clone, Debug)]
pub struct Comfort {
    /// Weighted RMS, vertical (Wk) [m/s²].
    pub a_w_z: f64,
    /// Weighted RMS, fore-aft (Wd) [m/s²].
    pub a_w_x: f64,
    /// Weighted RMS, lateral (Wd) [m/s²].
    pub a_w_y: f64,
    /// Vibration dose value, vertical [m/s^1.75].
    pub vdv_z: f64,
    /// Crest factor, vertical.
    pub crest_z: f64,
    /// Maximum transient vibration value (running RMS, 1 s), vertical [m/s²].
    pub mtvv_z: f64,
    /// The vibration total value `sqrt(Σ a_w²)` (k = 1, comfort) [m/s²].
    pub a_v: f64,
    /// Weighted vertical acceleration (time, value), for the plot.
    pub weighted_z: Vec<(f64, f64)>,
}

/// The ISO 2631-1 figures of seat accelerations `(a_x, a_y, a_z)` sampled every `dt`,
/// evaluated from `t0` on (the record before it is weighted too, then dropped).
pub fn comfort_of(t: &[f64], acc: &[[f64; 3]], dt: f64, t0: f64) -> Comfort {
    let fs = 1.0 / dt;
    let col = |k: usize| acc.iter().map(|a| a[k]).collect::<Vec<f64>>();
    let wx = WD.apply(&col(0), fs);
    let wy = WD.apply(&col(1), fs);
    let wz = WK.apply(&col(2), fs);
    let rows: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= t0).collect();
    let dur = rows.len() as f64 * dt;
    let rms = |w: &[f64]| (rows.iter().map(|&i| w[i] * w[i]).sum::<f64>() * dt / dur).sqrt();
    let (a_w_x, a_w_y, a_w_z) = (rms(&wx), rms(&wy), rms(&wz));
    let vdv_z = (rows.iter().map(|&i| wz[i].powi(4)).sum::<f64>() * dt).powf(0.25);
    let peak = rows.iter().fold(0.0_f64, |m, &i| m.max(wz[i].abs()));
    // Running RMS with τ = 1 s (linear integration), its maximum.
    let n_tau = (1.0 / dt).round() as usize;
    let mut acc2 = 0.0;
    let mut mtvv: f64 = 0.0;
    for (j, &i) in rows.iter().enumerate() {
        acc2 += wz[i] * wz[i];
        if j >= n_tau {
            acc2 -= wz[rows[j - n_tau]].powi(2);
            mtvv = mtvv.max((acc2 / n_tau as f64).max(0.0).sqrt());
        }
    }
    Comfort {
        a_w_z,
        a_w_x,
        a_w_y,
        vdv_z,
        crest_z: peak / a_w_z,
        mtvv_z: mtvv,
        a_v: (a_w_x * a_w_x + a_w_y * a_w_y + a_w_z * a_w_z).sqrt(),
        weighted_z: rows.iter().map(|&i| (t[i], wz[i])).collect(),
    }
}

fn figures(c: &Comfort) -> Value {
    json!({
        "a_w_z_mps2": num(c.a_w_z),
        "a_w_x_mps2": num(c.a_w_x),
        "a_w_y_mps2": num(c.a_w_y),
        "vdv_z": num(c.vdv_z),
        "crest_factor_z": num(c.crest_z),
        "mtvv_z_mps2": num(c.mtvv_z),
        "a_v_mps2": num(c.a_v),
        "comfort": comfort(c.a_v),
        "comfort_z": comfort(c.a_w_z),
    })
}

/// The seat accelerations of the 14-DOF run `o` at the seat `s` (forward, left, up from
/// the CG): `a_z = z̈ − x θ̈ + y φ̈`, `a_x = a_x,CG + z θ̈`, `a_y = a_y,CG − z φ̈` (θ nose
/// down, φ right side down), the angular accelerations from the generated rhs.
pub fn seat_of_car(o: &Outcome, s: [f64; 3]) -> Result<Vec<[f64; 3]>, String> {
    let veh = crate::vehicle::Vehicle::of(&o.scenario);
    let st = |n: &str| {
        veh.info
            .state_names
            .iter()
            .position(|k| *k == n)
            .ok_or_else(|| format!("the car has no state `{n}` (the seat needs it)"))
    };
    let (dz, dth, dph) = (st("dz_s")?, st("dtheta")?, st("dphi")?);
    let fns = veh.bound(&o.params);
    let ix = o.ix;
    let tr = &o.trace;
    Ok((0..tr.t.len())
        .map(|i| {
            let mut dx = [0.0; crate::vehicle::N_STATES];
            (fns.rhs)(tr.t[i], &tr.x[i], &tr.u[i], &mut dx);
            [
                tr.y[i][ix.a_x] + s[2] * dx[dth],
                tr.y[i][ix.a_y] - s[2] * dx[dph],
                dx[dz] - s[0] * dx[dth] + s[1] * dx[dph],
            ]
        })
        .collect())
}

/// `ride7` at `v` over `road` (the front axle at `a` at t = 0, as the car's), its
/// parameters those of `params` by name where it has them: RK4 at DT/4, sampled every
/// DT; the seat accelerations.
pub fn ride7_seat(
    road: &Surface,
    v: f64,
    duration: f64,
    params: &[(&str, f64)],
    s: [f64; 3],
) -> (Vec<f64>, Vec<[f64; 3]>) {
    use symdyn_models::ride7 as r7;
    let mut pa = r7::PARAM_DEFAULTS;
    for (k, name) in r7::PARAM_NAMES.iter().enumerate() {
        if let Some((_, val)) = params.iter().find(|(n, _)| n == name) {
            pa[k] = *val;
        }
    }
    let p = r7::Params::from_array(&pa);
    let (a, b) = (p.a, p.b);
    let inputs = |t: f64| {
        let x = v * t;
        let h = road.heights([x + a, x + a, x - b, x - b]);
        let mut u = [0.0; r7::N_INPUTS];
        u[r7::input::z_r_fl] = h[0];
        u[r7::input::z_r_fr] = h[1];
        u[r7::input::z_r_rl] = h[2];
        u[r7::input::z_r_rr] = h[3];
        u
    };
    let f = |t: f64, x: &[f64; r7::N_STATES]| {
        let mut d = [0.0; r7::N_STATES];
        r7::rhs(t, x, &inputs(t), &p, &mut d);
        d
    };
    let n = (duration / DT).floor() as usize;
    let sub = 4;
    let h = DT / sub as f64;
    let mut x = r7::X0;
    let (mut ts, mut acc) = (Vec::with_capacity(n + 1), Vec::with_capacity(n + 1));
    for k in 0..=n {
        let t = k as f64 * DT;
        let d = f(t, &x);
        ts.push(t);
        acc.push([
            s[2] * d[r7::state::dtheta],
            -s[2] * d[r7::state::dphi],
            d[r7::state::dz_s] - s[0] * d[r7::state::dtheta] + s[1] * d[r7::state::dphi],
        ]);
        for j in 0..sub {
            let tj = t + j as f64 * h;
            let k1 = f(tj, &x);
            let y2: [f64; r7::N_STATES] = std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]);
            let k2 = f(tj + 0.5 * h, &y2);
            let y3: [f64; r7::N_STATES] = std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]);
            let k3 = f(tj + 0.5 * h, &y3);
            let y4: [f64; r7::N_STATES] = std::array::from_fn(|i| x[i] + h * k3[i]);
            let k4 = f(tj + h, &y4);
            for i in 0..r7::N_STATES {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
    (ts, acc)
}

/// `symdyn procedure ride`.
pub fn run(o: &Options) -> Result<Report, String> {
    let gd0 = class_value(&o.class).map_err(|e| format!("--class: {e}"))?;
    let class = o.class.trim().to_ascii_uppercase();
    let kmh = o.speed_kmh.unwrap_or(80.0);
    let len = o.length_m;
    if !(len.is_finite() && (50.0..=20_000.0).contains(&len)) {
        return Err(format!(
            "--length-m {len}: the road must be 50..=20000 m long"
        ));
    }
    let v = kmh / 3.6;
    let fade = 5.0;
    let text = |d: f64, kmh: f64| {
        format!(
            "duration = {d}\nspeed_kmh = {kmh}\ncontrol_dt = {DT}\n[integrator]\nmethod = \"rk4\"\ndt = 0.0005\n[road]\nkind = \"iso8608\"\nclass = \"{class}\"\nseed = {seed}\nlength = {len}\nn_min = {n1}\nn_max = {n2}\nfade = {fade}\n",
            seed = o.seed,
            n1 = BAND.0.max(1.0 / len),
            n2 = BAND.1,
        )
    };
    let probe = scenario(o, "ride_probe", &text(1.0, 80.0), None)?;
    super::check_speed(&probe, kmh, "--speed-kmh")?;
    let veh = crate::vehicle::Vehicle::of(&probe);
    let ix = veh.ix;
    let pa = |n: &str| super::param(&probe, n);
    let (a, b) = (pa("a").unwrap_or(1.14), pa("b").unwrap_or(1.4));
    let wheelbase = a + b;
    // The rear wheels stay on the profile's first period.
    let duration = (len - wheelbase - 1.0) / v;
    if duration < 5.0 {
        return Err(format!(
            "--length-m {len}: at {kmh} km/h the road lasts {duration:.1} s; it needs at least 5 s (a longer road)"
        ));
    }
    let sc = scenario(o, "ride_vehicle14", &text(duration, kmh), None)?;
    let out = run_all(std::slice::from_ref(&sc))?.remove(0);
    let t0 = (fade + wheelbase) / v + 1.0;
    let seat = seat_of_car(&out, o.seat)?;
    let c14 = comfort_of(&out.trace.t, &seat, DT, t0);
    let road = sc.road.as_ref().ok_or("no road")?.surface(a);
    let named: Vec<(&str, f64)> = veh
        .info
        .param_names
        .iter()
        .zip(&out.params)
        .map(|(n, v)| (*n, *v))
        .collect();
    let (t7, acc7) = ride7_seat(&road, v, duration, &named, o.seat);
    let c7 = comfort_of(&t7, &acc7, DT, t0);
    // The profile against its class.
    let n1 = BAND.0.max(1.0 / len);
    let tracks = match &road {
        Surface::Profile(p, _) => Some((p.left.clone(), p.right.clone())),
        Surface::Bump { .. } => None,
    };
    let (left, right): (Track, Track) = tracks.ok_or("the road is not an ISO 8608 profile")?;
    let ms = |t: &Track| (t.z.iter().map(|z| z * z).sum::<f64>() / t.z.len() as f64).sqrt();
    let nseg = (left.z.len() / 8).next_power_of_two().clamp(256, 1 << 16);
    let (nf, gl) = psd(&left.z, left.dx, nseg).ok_or("the road is too short for its PSD")?;
    let mut metrics = Map::new();
    let mut units = Map::new();
    for (k, val, unit) in [
        ("a_w_z_mps2", c14.a_w_z, "m/s^2"),
        ("a_w_x_mps2", c14.a_w_x, "m/s^2"),
        ("a_w_y_mps2", c14.a_w_y, "m/s^2"),
        ("vdv_z", c14.vdv_z, "m/s^1.75"),
        ("crest_factor_z", c14.crest_z, "1"),
        ("mtvv_z_mps2", c14.mtvv_z, "m/s^2"),
        ("a_v_mps2", c14.a_v, "m/s^2"),
        ("speed_kmh", kmh, "km/h"),
        ("length_m", len, "m"),
    ] {
        put(&mut metrics, &mut units, k, val, unit);
    }
    let mut result = Value::Object(metrics);
    result["procedure"] = json!("ride");
    result["car"] = car(&out.scenario, &out);
    result["comfort"] = json!(comfort(c14.a_v));
    result["comfort_z"] = json!(comfort(c14.a_w_z));
    result["units"] = Value::Object(units);
    result["seat_m"] =
        json!({"forward": o.seat[0], "left": o.seat[1], "up": o.seat[2], "from": "the CG"});
    result["evaluated_from_s"] = json!(t0);
    result["weightings"] = json!({"z": "Wk", "x": "Wd", "y": "Wd", "applied": "in the frequency domain (ISO 2631-1 Annex A magnitude and phase)"});
    let rms_band = {
        let (lo, hi) = crate::road::covered(n1, BAND.1, left.length());
        rms(gd0, lo, hi)
    };
    result["road"] = json!({
        "class": class,
        "gd_n0_m3": gd0,
        "class_value": "the geometric mean of the class (ISO 8608 Table)",
        "n0_cycles_per_m": crate::road::N0,
        "band_cycles_per_m": [n1, BAND.1],
        "seed": o.seed,
        "tracks": "left and right independent (seeds 2 seed and 2 seed + 1); the rear wheels run on the front wheels' tracks, wheelbase / speed later",
        "rms_m_analytic": rms_band,
        "rms_m_left": ms(&left),
        "rms_m_right": ms(&right),
    });
    result["ride7"] = figures(&c7);
    result["vehicle14"] = figures(&c14);
    let class_line: Vec<(f64, f64)> = nf
        .iter()
        .filter(|n| **n >= n1 && **n <= BAND.1)
        .map(|n| (n.log10(), crate::road::psd(gd0, *n).log10()))
        .collect();
    let measured: Vec<(f64, f64)> = nf
        .iter()
        .zip(&gl)
        .filter(|(n, g)| **n >= n1 && **n <= BAND.1 && **g > 0.0)
        .map(|(n, g)| (n.log10(), g.log10()))
        .collect();
    let figures = vec![
        Figure {
            name: "ride-road".into(),
            title: format!(
                "ISO 8608 class {class} road (Gd(n0) = {:.0}e-6 m^3, geometric mean)",
                gd0 * 1e6
            ),
            charts: vec![
                Chart {
                    title: "left track PSD (Welch) against the class line".into(),
                    x_label: "log10 n [cycles/m]".into(),
                    y_label: "log10 Gd [m^3]".into(),
                    lines: vec![
                        Line {
                            name: "synthesized".into(),
                            points: measured,
                        },
                        Line {
                            name: format!("class {class}"),
                            points: class_line,
                        },
                    ],
                },
                Chart {
                    title: "the tracks".into(),
                    x_label: "s [m]".into(),
                    y_label: "z [mm]".into(),
                    lines: vec![
                        Line {
                            name: "left".into(),
                            points: left
                                .z
                                .iter()
                                .enumerate()
                                .step_by(5)
                                .map(|(i, z)| (i as f64 * left.dx, z * 1000.0))
                                .collect(),
                        },
                        Line {
                            name: "right".into(),
                            points: right
                                .z
                                .iter()
                                .enumerate()
                                .step_by(5)
                                .map(|(i, z)| (i as f64 * right.dx, z * 1000.0))
                                .collect(),
                        },
                    ],
                },
            ],
        },
        Figure {
            name: "ride-seat".into(),
            title: format!(
                "seat accelerations at {kmh} km/h: a_w,z {:.3} m/s^2 (14-DOF), {:.3} (ride7)",
                c14.a_w_z, c7.a_w_z
            ),
            charts: vec![
                Chart {
                    title: "Wk-weighted vertical acceleration".into(),
                    x_label: "t [s]".into(),
                    y_label: "m/s^2".into(),
                    lines: vec![
                        Line {
                            name: "vehicle14".into(),
                            points: c14.weighted_z.clone(),
                        },
                        Line {
                            name: "ride7".into(),
                            points: c7.weighted_z.clone(),
                        },
                    ],
                },
                Chart {
                    title: "unweighted vertical acceleration at the seat".into(),
                    x_label: "t [s]".into(),
                    y_label: "m/s^2".into(),
                    lines: vec![Line {
                        name: "vehicle14".into(),
                        points: out
                            .trace
                            .t
                            .iter()
                            .zip(&seat)
                            .map(|(t, a)| (*t, a[2]))
                            .collect(),
                    }],
                },
                Chart {
                    title: "heave and roll".into(),
                    x_label: "t [s]".into(),
                    y_label: "mm, mrad".into(),
                    lines: vec![
                        super::line(&out, "heave [mm]", |i| {
                            out.trace.x[i][veh
                                .info
                                .state_names
                                .iter()
                                .position(|n| *n == "z_s")
                                .unwrap_or(0)]
                                * 1000.0
                        }),
                        super::line(&out, "roll [mrad]", |i| out.trace.x[i][ix.phi] * 1000.0),
                    ],
                },
            ],
        },
    ];
    Ok(Report {
        procedure: "ride".into(),
        result,
        runs: vec![(out.scenario.name.clone(), out)],
        figures,
    })
}
