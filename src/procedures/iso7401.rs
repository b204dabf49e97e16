//! ISO 7401 lateral transient response: the step steer (to a steady 4 m/s²; response
//! times, peak response times, overshoots of yaw rate and a_y) and the random-steer
//! frequency response (Welch cross-spectra), beside the analytic response of the car's
//! linearisation at the straight run before the steer.

use nalgebra::{Complex, DMatrix, DVector};
use serde_json::{json, Map, Value};

use super::signal::{crossing, Spectra};
use super::{car, num, put, run_all, scenario, Chart, Figure, Line, Options, Report};
use crate::sim::Outcome;

/// The steady lateral acceleration of the step [m/s²].
pub const STEP_A_Y: f64 = 4.0;
/// The analysed band \[Hz\].
pub const BAND: (f64, f64) = (0.2, 4.0);
/// The step's ramp: 10 → 90 % of the change in 0.15 s.
const RAMP: f64 = 0.15 / 0.8;
const T0: f64 = 1.0;
const STEP_DURATION: f64 = 7.0;
/// The random steer's length \[s\] and Welch segment (samples at 200 Hz).
const RANDOM_LENGTH: f64 = 100.0;
const SEGMENT: usize = 2048;

/// The step's response figures of one signal.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResponse {
    /// The steady value (mean of the last second).
    pub steady: f64,
    /// Time from 50 % of the steering change to 90 % of the steady value \[s\].
    pub response_time: f64,
    /// Time from 50 % of the steering change to the first peak \[s\] (NaN without one).
    pub peak_time: f64,
    /// (peak − steady) / steady (0 without a peak).
    pub overshoot: f64,
}

/// The step figures of `v` sampled at `t`, the steer's 50 % point at `t50`.
pub fn step_response(t: &[f64], v: &[f64], t50: f64, end: f64) -> StepResponse {
    let rows: Vec<usize> = (0..t.len())
        .filter(|&i| t[i] >= end - 1.0 && t[i] <= end)
        .collect();
    let steady = rows.iter().map(|&i| v[i]).sum::<f64>() / rows.len().max(1) as f64;
    let s = steady.signum();
    let w: Vec<f64> = v.iter().map(|x| s * x).collect();
    let response_time =
        crossing(t, &w, 0.9 * steady.abs(), true, t50).map_or(f64::NAN, |x| x - t50);
    // The first local maximum above the steady value after the 50 % point.
    let mut peak = None;
    for i in 1..t.len().saturating_sub(1) {
        if t[i] > t50 && w[i] > steady.abs() && w[i] >= w[i - 1] && w[i] > w[i + 1] {
            peak = Some(i);
            break;
        }
    }
    let (peak_time, overshoot) = match peak {
        Some(i) => (t[i] - t50, (w[i] - steady.abs()) / steady.abs()),
        None => (f64::NAN, 0.0),
    };
    StepResponse {
        steady,
        response_time,
        peak_time,
        overshoot,
    }
}

/// The car's linearisation at row `row` of `o` (the generated Jacobians, as `symdyn
/// linearize` computes them): the response of yaw rate and a_y to the steering-wheel
/// angle at `f` \[Hz\], `C (jωI − A)⁻¹ B + D`, and the same with the simulation's
/// sample-and-hold of the steer over each control period `T` (`A_d = e^{AT}`,
/// `B_d = ∫₀ᵀ e^{Aτ} dτ B`: `C (e^{jωT} − A_d)⁻¹ B_d + D`, what the trace's samples obey).
pub struct Linear {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c_ay: DVector<f64>,
    d_ay: f64,
    r: usize,
    /// `(A_d, B_d, T)` of the hold.
    held: (DMatrix<f64>, DVector<f64>, f64),
}

impl Linear {
    /// The matrices at row `row`.
    pub fn at(o: &Outcome, row: usize) -> Result<Linear, String> {
        let veh = crate::vehicle::Vehicle::of(&o.scenario);
        let info = veh.info;
        let (n, m, no) = (info.n_states(), info.n_inputs(), info.n_outputs());
        let (x, u) = (&o.trace.x[row][..], &o.trace.u[row][..]);
        let t = o.trace.t[row];
        let e = |e: symdyn_models::ShapeError| e.to_string();
        let (mut am, mut bm) = (vec![0.0; n * n], vec![0.0; n * m]);
        let (mut c, mut d) = (vec![0.0; no * n], vec![0.0; no * m]);
        (info.jacobian)(t, x, u, &o.params, &mut am).map_err(e)?;
        (info.input_jacobian)(t, x, u, &o.params, &mut bm).map_err(e)?;
        (info.output_jacobian)(t, x, u, &o.params, &mut c).map_err(e)?;
        (info.output_input_jacobian)(t, x, u, &o.params, &mut d).map_err(e)?;
        let ix = o.ix;
        let a = DMatrix::from_row_slice(n, n, &am);
        let b = DVector::from_fn(n, |i, _| bm[i * m + ix.delta_sw]);
        let period = o.trace.t.get(row + 1).map_or(0.005, |t1| t1 - t);
        // exp([[A, b], [0, 0]] T) = [[A_d, B_d], [0, 1]].
        let mut aug = DMatrix::zeros(n + 1, n + 1);
        aug.view_mut((0, 0), (n, n)).copy_from(&(&a * period));
        aug.view_mut((0, n), (n, 1)).copy_from(&(&b * period));
        let e = aug.exp();
        let held = (
            e.view((0, 0), (n, n)).into_owned(),
            DVector::from_fn(n, |i, _| e[(i, n)]),
            period,
        );
        Ok(Linear {
            a,
            b,
            c_ay: DVector::from_fn(n, |j, _| c[ix.a_y * n + j]),
            d_ay: d[ix.a_y * m + ix.delta_sw],
            r: ix.r,
            held,
        })
    }

    /// `(yaw rate, a_y)` per radian of steering-wheel angle at `f` \[Hz\], of the
    /// continuous linearisation.
    pub fn response(&self, f: f64) -> Option<(Complex<f64>, Complex<f64>)> {
        let jw = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
        self.solve(&self.a, &self.b, jw)
    }

    /// The same with the sample-and-hold of the steer.
    pub fn response_held(&self, f: f64) -> Option<(Complex<f64>, Complex<f64>)> {
        let (ad, bd, t) = &self.held;
        let z = Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * f * t);
        self.solve(ad, bd, z)
    }

    /// `C (s − A)⁻¹ B + D` (with `A_d`, `B_d` and `z` for the held response).
    fn solve(
        &self,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        s: Complex<f64>,
    ) -> Option<(Complex<f64>, Complex<f64>)> {
        let n = a.nrows();
        let m = DMatrix::from_fn(n, n, |i, j| {
            let v = Complex::new(-a[(i, j)], 0.0);
            if i == j {
                v + s
            } else {
                v
            }
        });
        let b = DVector::from_fn(n, |i, _| Complex::new(b[i], 0.0));
        let xs = m.lu().solve(&b)?;
        let ay = (0..n).fold(Complex::new(self.d_ay, 0.0), |s, j| {
            s + xs[j] * self.c_ay[j]
        });
        Some((xs[self.r], ay))
    }
}

/// Phases unwrapped from the first \[deg\].
fn unwrap(ph: &mut [f64]) {
    for i in 1..ph.len() {
        while ph[i] - ph[i - 1] > 180.0 {
            ph[i] -= 360.0;
        }
        while ph[i] - ph[i - 1] < -180.0 {
            ph[i] += 360.0;
        }
    }
}

fn step_text(kmh: f64, angle: f64) -> String {
    format!(
        "duration = {STEP_DURATION}\nspeed_kmh = {kmh}\n[integrator]\nmethod = \"rk4\"\ndt = 0.001\n[steer]\nkind = \"step\"\nangle_deg = {angle}\nt_start = {T0}\nramp = {RAMP}\n"
    )
}

/// `symdyn procedure iso7401`.
pub fn run(o: &Options) -> Result<Report, String> {
    let kmh = o.speed_kmh.unwrap_or(80.0);
    let v = kmh / 3.6;
    if !(o.rms_deg.is_finite() && o.rms_deg > 0.0) {
        return Err(format!("--rms-deg {}: must be > 0", o.rms_deg));
    }
    // The first guess of the step angle: the linear single track with the car's axles.
    let probe = scenario(o, "iso7401_probe", &step_text(80.0, 1.0), None)?;
    super::check_speed(&probe, kmh, "--speed-kmh")?;
    let veh = crate::vehicle::Vehicle::of(&probe);
    let p0 = super::params(&probe);
    let ix = veh.ix;
    let (cf, cr) = crate::sim::axle_stiffness(&veh, &p0);
    let (a, b) = (p0[ix.p_a], p0[ix.p_b]);
    let m = p0[ix.p_m_s] + 4.0 * p0[ix.p_m_u];
    let l = a + b;
    let k = m / l * (b / cf - a / cr);
    let mut angle = (STEP_A_Y * (l / (v * v) + k) * p0[ix.p_i_s]).to_degrees();
    let mut step = None;
    let mut runs = Vec::new();
    for round in 0..3 {
        let label = format!("iso7401_step_{}", round + 1);
        let sc = scenario(o, &label, &step_text(kmh, angle), None)?;
        let out = run_all(std::slice::from_ref(&sc))?.remove(0);
        let tr = &out.trace;
        let ay: Vec<f64> = tr.y.iter().map(|y| y[ix.a_y]).collect();
        let resp = step_response(&tr.t, &ay, T0 + 0.5 * RAMP, STEP_DURATION);
        if !(resp.steady.is_finite() && resp.steady > 0.05) {
            return Err(format!(
                "iso7401: the {angle:.1} deg step gave a steady a_y of {:.3} m/s²; the car does not turn at {kmh} km/h",
                resp.steady
            ));
        }
        let done = (resp.steady / STEP_A_Y - 1.0).abs() < 0.005 || round == 2;
        if done {
            step = Some((angle, out));
            break;
        }
        angle *= STEP_A_Y / resp.steady;
        runs.push((label, out));
    }
    let Some((angle, step)) = step else {
        return Err("iso7401: no step run".into());
    };
    let tr = &step.trace;
    let t50 = T0 + 0.5 * RAMP;
    let deg = 180.0 / std::f64::consts::PI;
    let yaw: Vec<f64> = tr.x.iter().map(|x| x[ix.r] * deg).collect();
    let ay: Vec<f64> = tr.y.iter().map(|y| y[ix.a_y]).collect();
    let ry = step_response(&tr.t, &yaw, t50, STEP_DURATION);
    let ra = step_response(&tr.t, &ay, t50, STEP_DURATION);
    let beta_ss = {
        let rows: Vec<usize> = (0..tr.t.len())
            .filter(|&i| tr.t[i] >= STEP_DURATION - 1.0)
            .collect();
        rows.iter().map(|&i| tr.y[i][ix.beta]).sum::<f64>() / rows.len().max(1) as f64 * deg
    };
    let roll_ss = {
        let rows: Vec<usize> = (0..tr.t.len())
            .filter(|&i| tr.t[i] >= STEP_DURATION - 1.0)
            .collect();
        rows.iter().map(|&i| tr.x[i][ix.phi]).sum::<f64>() / rows.len().max(1) as f64 * deg
    };

    // The random steer.
    let text = format!(
        "duration = {d}\nspeed_kmh = {kmh}\n[integrator]\nmethod = \"rk4\"\ndt = 0.001\n[steer]\nkind = \"random\"\nrms_deg = {rms}\nf_min_hz = 0.1\nf_max_hz = 4.5\nt_start = {T0}\nlength = {RANDOM_LENGTH}\nseed = {seed}\n",
        d = T0 + RANDOM_LENGTH + 0.5,
        rms = o.rms_deg,
        seed = o.seed,
    );
    let rsc = scenario(o, "iso7401_random", &text, None)?;
    let random = run_all(std::slice::from_ref(&rsc))?.remove(0);
    let rt = &random.trace;
    let fs = 1.0 / (rt.t[1] - rt.t[0]);
    let rows: Vec<usize> = (0..rt.t.len())
        .filter(|&i| rt.t[i] >= T0 + 1.0 && rt.t[i] <= T0 + RANDOM_LENGTH - 1.0)
        .collect();
    let col = |f: &dyn Fn(usize) -> f64| rows.iter().map(|&i| f(i)).collect::<Vec<f64>>();
    let steer = col(&|i| rt.u[i][ix.delta_sw] * deg);
    let yaw_r = col(&|i| rt.x[i][ix.r] * deg);
    let ay_r = col(&|i| rt.y[i][ix.a_y]);
    let seg = SEGMENT.min(steer.len() / 2).max(64);
    let sy =
        Spectra::welch(&steer, &yaw_r, fs, seg).ok_or("iso7401: the random run is too short")?;
    let sa =
        Spectra::welch(&steer, &ay_r, fs, seg).ok_or("iso7401: the random run is too short")?;
    // The linearisation at the straight run just before the steer.
    let row0 = rt.t.iter().position(|&t| t >= T0).unwrap_or(0);
    let lin = Linear::at(&random, row0)?;
    let bins: Vec<usize> = (0..sy.f.len())
        .filter(|&k| sy.f[k] >= BAND.0 - 1e-9 && sy.f[k] <= BAND.1 + 1e-9)
        .collect();
    let mut fr = Vec::new();
    let (mut g_y, mut p_y, mut g_a, mut p_a) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut lg_y, mut lp_y, mut lg_a, mut lp_a) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut ct = Vec::new();
    for &k in &bins {
        let (hy, ha) = (sy.response(k), sa.response(k));
        g_y.push(hy.norm());
        p_y.push(hy.arg() * deg);
        g_a.push(ha.norm());
        p_a.push(ha.arg() * deg);
        let (ly, la) = lin
            .response_held(sy.f[k])
            .ok_or("iso7401: the linearisation is singular")?;
        let (cy, ca) = lin
            .response(sy.f[k])
            .ok_or("iso7401: the linearisation is singular")?;
        ct.push((cy.norm(), cy.arg() * deg, ca.norm() / deg, ca.arg() * deg));
        // Per radian of steering wheel: the yaw rate's (rad/s)/rad is (deg/s)/deg, a_y per
        // degree is per radian times π/180.
        lg_y.push(ly.norm());
        lp_y.push(ly.arg() * deg);
        lg_a.push(la.norm() / deg);
        lp_a.push(la.arg() * deg);
    }
    for ph in [&mut p_y, &mut p_a, &mut lp_y, &mut lp_a] {
        unwrap(ph);
    }
    let mut max_gain_err: f64 = 0.0;
    let mut max_phase_err: f64 = 0.0;
    for (j, &k) in bins.iter().enumerate() {
        max_gain_err = max_gain_err
            .max((g_y[j] / lg_y[j] - 1.0).abs())
            .max((g_a[j] / lg_a[j] - 1.0).abs());
        max_phase_err = max_phase_err
            .max((p_y[j] - lp_y[j]).abs())
            .max((p_a[j] - lp_a[j]).abs());
        fr.push(json!({
            "f_hz": sy.f[k],
            "yaw_rate_gain": num(g_y[j]), "yaw_rate_phase_deg": num(p_y[j]), "yaw_rate_coherence": num(sy.coherence(k)),
            "a_y_gain": num(g_a[j]), "a_y_phase_deg": num(p_a[j]), "a_y_coherence": num(sa.coherence(k)),
            "linear_yaw_rate_gain": num(lg_y[j]), "linear_yaw_rate_phase_deg": num(lp_y[j]),
            "linear_a_y_gain": num(lg_a[j]), "linear_a_y_phase_deg": num(lp_a[j]),
            "continuous_yaw_rate_gain": num(ct[j].0), "continuous_yaw_rate_phase_deg": num(ct[j].1),
            "continuous_a_y_gain": num(ct[j].2), "continuous_a_y_phase_deg": num(ct[j].3),
        }));
    }
    let f: Vec<f64> = bins.iter().map(|&k| sy.f[k]).collect();
    let at = |v: &[f64], x: f64| super::signal::interp(&f, v, x);
    let (ipk, gpk) = g_y
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (i, g)| if *g > b.1 { (i, *g) } else { b });
    let static_gain = ry.steady / angle;
    let (mut mm, mut u) = (Map::new(), Map::new());
    put(&mut mm, &mut u, "speed_kmh", kmh, "km/h");
    put(
        &mut mm,
        &mut u,
        "step_steering_wheel_angle_deg",
        angle,
        "deg",
    );
    put(
        &mut mm,
        &mut u,
        "yaw_rate_response_time_s",
        ry.response_time,
        "s",
    );
    put(
        &mut mm,
        &mut u,
        "yaw_rate_peak_response_time_s",
        ry.peak_time,
        "s",
    );
    put(&mut mm, &mut u, "yaw_rate_overshoot", ry.overshoot, "1");
    put(
        &mut mm,
        &mut u,
        "a_y_response_time_s",
        ra.response_time,
        "s",
    );
    put(
        &mut mm,
        &mut u,
        "a_y_peak_response_time_s",
        ra.peak_time,
        "s",
    );
    put(&mut mm, &mut u, "a_y_overshoot", ra.overshoot, "1");
    put(&mut mm, &mut u, "steady_yaw_rate_deg_s", ry.steady, "deg/s");
    put(&mut mm, &mut u, "steady_a_y_mps2", ra.steady, "m/s^2");
    put(&mut mm, &mut u, "steady_sideslip_deg", beta_ss, "deg");
    put(&mut mm, &mut u, "steady_roll_deg", roll_ss, "deg");
    put(
        &mut mm,
        &mut u,
        "yaw_rate_gain_static",
        static_gain,
        "(deg/s)/deg",
    );
    put(
        &mut mm,
        &mut u,
        "a_y_gain_static",
        ra.steady / angle,
        "(m/s^2)/deg",
    );
    put(
        &mut mm,
        &mut u,
        "yaw_rate_resonance_hz",
        f.get(ipk).copied().unwrap_or(f64::NAN),
        "Hz",
    );
    put(
        &mut mm,
        &mut u,
        "yaw_rate_peak_to_static",
        gpk / static_gain,
        "1",
    );
    put(
        &mut mm,
        &mut u,
        "yaw_rate_phase_1hz_deg",
        at(&p_y, 1.0),
        "deg",
    );
    put(&mut mm, &mut u, "a_y_phase_1hz_deg", at(&p_a, 1.0), "deg");
    put(
        &mut mm,
        &mut u,
        "linearisation_max_gain_error",
        max_gain_err,
        "1",
    );
    put(
        &mut mm,
        &mut u,
        "linearisation_max_phase_error_deg",
        max_phase_err,
        "deg",
    );
    put(&mut mm, &mut u, "random_rms_deg", o.rms_deg, "deg");
    let mut result = Value::Object(mm);
    result["procedure"] = json!("iso7401");
    result["car"] = car(&step.scenario, &step);
    result["units"] = Value::Object(u);
    result["linearisation"] = json!("A, B, C, D of the generated Jacobians at the straight run just before the random steer, with the steer's sample-and-hold over the control period (A_d = exp(A T), B_d); linear_* is that response, continuous_* the one without the hold");
    result["welch"] = json!({"segment_s": seg as f64 / fs, "window": "hann", "overlap": 0.5, "band_hz": [BAND.0, BAND.1]});
    result["frequency_response"] = Value::Array(fr);
    let series = |name: &str, v: &[f64]| Line {
        name: name.into(),
        points: f.iter().copied().zip(v.iter().copied()).collect(),
    };
    let coh: Vec<f64> = bins.iter().map(|&k| sy.coherence(k)).collect();
    let coh_a: Vec<f64> = bins.iter().map(|&k| sa.coherence(k)).collect();
    let chart = |title: &str, y: &str, lines: Vec<Line>| Chart {
        title: title.into(),
        x_label: "f [Hz]".into(),
        y_label: y.into(),
        lines,
    };
    let ts = |o: &Outcome, title: &str, y: &str, f: &dyn Fn(usize) -> f64| Chart {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        lines: vec![super::line(o, title, f)],
    };
    let figures = vec![
        Figure {
            name: "iso7401-frequency-response".into(),
            title: format!("ISO 7401 frequency response at {kmh} km/h (random steer {} deg RMS) and the linearisation", o.rms_deg),
            charts: vec![
                chart("yaw rate / steering-wheel angle: gain", "(deg/s)/deg", vec![series("simulated", &g_y), series("linearisation", &lg_y)]),
                chart("yaw rate / steering-wheel angle: phase", "deg", vec![series("simulated", &p_y), series("linearisation", &lp_y)]),
                chart("a_y / steering-wheel angle: gain", "(m/s^2)/deg", vec![series("simulated", &g_a), series("linearisation", &lg_a)]),
                chart("a_y / steering-wheel angle: phase", "deg", vec![series("simulated", &p_a), series("linearisation", &lp_a)]),
                chart("coherence", "1", vec![series("yaw rate", &coh), series("a_y", &coh_a)]),
            ],
        },
        Figure {
            name: "iso7401-step".into(),
            title: format!("ISO 7401 step steer to {STEP_A_Y} m/s^2 at {kmh} km/h ({angle:.1} deg)"),
            charts: vec![
                ts(&step, "steering-wheel angle", "deg", &|i| step.trace.u[i][ix.delta_sw] * deg),
                ts(&step, "yaw rate", "deg/s", &|i| step.trace.x[i][ix.r] * deg),
                ts(&step, "lateral acceleration", "m/s^2", &|i| step.trace.y[i][ix.a_y]),
                ts(&step, "sideslip", "deg", &|i| step.trace.y[i][ix.beta] * deg),
            ],
        },
    ];
    runs.push((step.scenario.name.clone(), step));
    runs.push((random.scenario.name.clone(), random));
    Ok(Report {
        procedure: "iso7401".into(),
        result,
        runs,
        figures,
    })
}
