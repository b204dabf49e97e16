//! ISO 4138 steady-state circular driving, method 1 (constant radius): one run per
//! lateral-acceleration level (steps of 0.5 m/s²), the speed `sqrt(a_y R)` held by the
//! cruise control and the circle held by the steer's yaw-rate PI; each run's last two
//! seconds give one steady point. Both directions.

use serde_json::{json, Map, Value};

use super::signal::regression;
use super::{car, num, put, run_all, scenario, Chart, Figure, Line, Options, Report};

const G: f64 = 9.81;
/// The a_y step [m/s²] (ISO 4138: at most 0.5).
pub const STEP: f64 = 0.5;
/// The linear range of the gradients [m/s²].
pub const LINEAR_MAX: f64 = 4.0;
/// How long each level runs \[s\].
const DURATION: f64 = 14.0;

/// One steady point.
#[derive(Clone, Debug)]
pub struct Point {
    /// Lateral acceleration [m/s²] (its magnitude).
    pub a_y: f64,
    /// Road-wheel angle (steering wheel over `i_s`) \[deg\].
    pub delta_f: f64,
    /// Steering-wheel angle \[deg\].
    pub delta_sw: f64,
    /// Sideslip at the CG \[deg\].
    pub beta: f64,
    /// Roll angle \[deg\].
    pub roll: f64,
    /// Speed [m/s].
    pub speed: f64,
    /// The path's radius over the window \[m\].
    pub radius: f64,
    /// Whether the run settled on the circle (radius within 2 %, steady).
    pub steady: bool,
}

/// `symdyn procedure iso4138`.
pub fn run(o: &Options) -> Result<Report, String> {
    let r = o.radius;
    if !(r.is_finite() && r > 0.0) {
        return Err(format!(
            "--radius {r}: the radius must be a positive number of metres"
        ));
    }
    if r > 10_000.0 {
        return Err(format!("--radius {r}: at most 10000 m"));
    }
    if !(o.max_a_y.is_finite() && o.max_a_y >= 2.0 * STEP && o.max_a_y <= 30.0) {
        return Err(format!("--max-a-y {}: must be 1..=30 m/s²", o.max_a_y));
    }
    let n = (o.max_a_y / STEP + 1e-9).floor() as usize;
    let levels: Vec<f64> = (1..=n).map(|k| k as f64 * STEP).collect();
    let mut scs = Vec::new();
    let mut meta = Vec::new();
    for (left, dname) in [(true, "left"), (false, "right")] {
        for &a in &levels {
            let v = (a * r).sqrt();
            if v * 3.6 > 250.0 {
                continue;
            }
            let label = format!("iso4138_{dname}_{:04.1}", a).replace('.', "_");
            let text = format!(
                "duration = {DURATION}\nspeed_kmh = {kmh}\n[integrator]\nmethod = \"rk4\"\ndt = 0.001\n[steer]\nkind = \"circle\"\nradius_m = {r}\nleft = {left}\nt_start = 0.5\n",
                kmh = v * 3.6,
            );
            let sc = scenario(o, &label, &text, None)?;
            if a == levels[0] {
                super::check_speed(&sc, v * 3.6, "--radius")?;
            }
            scs.push(sc);
            meta.push((label, dname, a));
        }
    }
    let outs = run_all(&scs)?;
    let deg = 180.0 / std::f64::consts::PI;
    let mut by_dir: Vec<(&str, Vec<Point>)> = vec![("left", Vec::new()), ("right", Vec::new())];
    let mut runs = Vec::new();
    let mut i_s = 17.0;
    for ((label, dname, _), out) in meta.into_iter().zip(outs) {
        let ix = out.ix;
        i_s = out.params[ix.p_i_s];
        let tr = &out.trace;
        let rows: Vec<usize> = (0..tr.t.len())
            .filter(|&i| tr.t[i] >= DURATION - 2.0)
            .collect();
        let n = rows.len().max(1) as f64;
        let mean = |f: &dyn Fn(usize) -> f64| rows.iter().map(|&i| f(i)).sum::<f64>() / n;
        let speed = mean(&|i| tr.x[i][ix.v_x].hypot(tr.x[i][ix.v_y]));
        let yaw = mean(&|i| tr.x[i][ix.r]);
        let yaw_sd = (mean(&|i| (tr.x[i][ix.r] - yaw).powi(2))).sqrt();
        let radius = speed / yaw.abs().max(1e-12);
        let sign = if dname == "left" { 1.0 } else { -1.0 };
        let steer = mean(&|i| tr.u[i][ix.delta_sw]) * sign;
        let max_sw = 720f64.to_radians();
        let steady = (radius / r - 1.0).abs() < 0.02
            && yaw_sd < 0.01 * yaw.abs().max(1e-6)
            && steer.abs() < 0.99 * max_sw
            && yaw * sign > 0.0;
        let p = Point {
            a_y: mean(&|i| tr.y[i][ix.a_y]) * sign,
            delta_sw: steer * deg,
            delta_f: steer / out.params[ix.p_i_s] * deg,
            beta: mean(&|i| tr.y[i][ix.beta]) * sign * deg,
            roll: mean(&|i| tr.x[i][ix.phi]) * sign * deg,
            speed,
            radius,
            steady,
        };
        if let Some(d) = by_dir.iter_mut().find(|d| d.0 == dname) {
            d.1.push(p);
        }
        runs.push((label, out));
    }
    // Each direction's points up to its first unsteady level.
    for d in by_dir.iter_mut() {
        if let Some(k) = d.1.iter().position(|p| !p.steady) {
            d.1.truncate(k);
        }
    }
    let grad = |pts: &[Point], f: &dyn Fn(&Point) -> f64| {
        let (x, y): (Vec<f64>, Vec<f64>) = pts
            .iter()
            .filter(|p| p.a_y <= LINEAR_MAX + 1e-9)
            .map(|p| (p.a_y / G, f(p)))
            .unzip();
        regression(&x, &y).map_or(f64::NAN, |(_, k)| k)
    };
    let mut per_dir = Map::new();
    let mut sums = [0.0; 5];
    let mut count = 0.0;
    for (dname, pts) in &by_dir {
        if pts.len() < 2 {
            return Err(format!(
                "iso4138: the car did not hold the {r} m circle ({dname}) at {} m/s² and above; too few steady points",
                STEP * (pts.len() + 1) as f64
            ));
        }
        let u = grad(pts, &|p| p.delta_f);
        let b = grad(pts, &|p| p.beta);
        let ro = grad(pts, &|p| p.roll);
        let sw = grad(pts, &|p| p.delta_sw);
        let max = pts.iter().fold(0.0_f64, |m, p| m.max(p.a_y));
        for (s, v) in sums.iter_mut().zip([u, b, ro, sw, max]) {
            *s += v;
        }
        count += 1.0;
        per_dir.insert(
            dname.to_string(),
            json!({
                "understeer_gradient_deg_per_g": num(u),
                "sideslip_gradient_deg_per_g": num(b),
                "roll_gradient_deg_per_g": num(ro),
                "steering_wheel_gradient_deg_per_g": num(sw),
                "max_lateral_acceleration_mps2": num(max),
                "points": pts.iter().map(|p| json!({
                    "a_y_mps2": num(p.a_y), "road_wheel_angle_deg": num(p.delta_f),
                    "steering_wheel_angle_deg": num(p.delta_sw), "sideslip_deg": num(p.beta),
                    "roll_deg": num(p.roll), "speed_mps": num(p.speed), "radius_m": num(p.radius),
                })).collect::<Vec<_>>(),
            }),
        );
    }
    let (mut m, mut u) = (Map::new(), Map::new());
    let ug = sums[0] / count;
    put(&mut m, &mut u, "understeer_gradient_deg_per_g", ug, "deg/g");
    put(
        &mut m,
        &mut u,
        "sideslip_gradient_deg_per_g",
        sums[1] / count,
        "deg/g",
    );
    put(
        &mut m,
        &mut u,
        "roll_gradient_deg_per_g",
        sums[2] / count,
        "deg/g",
    );
    put(
        &mut m,
        &mut u,
        "steering_wheel_gradient_deg_per_g",
        sums[3] / count,
        "deg/g",
    );
    put(
        &mut m,
        &mut u,
        "max_lateral_acceleration_mps2",
        sums[4] / count,
        "m/s^2",
    );
    put(&mut m, &mut u, "radius_m", r, "m");
    let l = runs[0].1.params[runs[0].1.ix.p_a] + runs[0].1.params[runs[0].1.ix.p_b];
    // K in rad/(m/s²): the characteristic speed sqrt(l/K) of an understeering car.
    let k = ug.to_radians() / G;
    put(
        &mut m,
        &mut u,
        "characteristic_speed_kmh",
        if k > 0.0 {
            (l / k).sqrt() * 3.6
        } else {
            f64::NAN
        },
        "km/h",
    );
    let mut result = Value::Object(m);
    result["procedure"] = json!("iso4138");
    result["car"] = car(&runs[0].1.scenario, &runs[0].1);
    result["method"] = json!("constant radius (method 1)");
    result["linear_range_mps2"] = json!([0.0, LINEAR_MAX]);
    result["steering_ratio"] = json!(i_s);
    result["units"] = Value::Object(u);
    result["directions"] = Value::Object(per_dir);
    let curve = |f: &dyn Fn(&Point) -> f64| -> Vec<Line> {
        by_dir
            .iter()
            .map(|(d, pts)| Line {
                name: d.to_string(),
                points: pts.iter().map(|p| (p.a_y, f(p))).collect(),
            })
            .collect()
    };
    let chart = |title: &str, y: &str, f: &dyn Fn(&Point) -> f64| Chart {
        title: title.into(),
        x_label: "a_y [m/s^2]".into(),
        y_label: y.into(),
        lines: curve(f),
    };
    let figures = vec![Figure {
        name: "iso4138".into(),
        title: format!("ISO 4138, R = {r} m: understeer gradient {ug:.2} deg/g"),
        charts: vec![
            chart("road-wheel angle", "deg", &|p| p.delta_f),
            chart("steering-wheel angle", "deg", &|p| p.delta_sw),
            chart("sideslip at the CG", "deg", &|p| p.beta),
            chart("roll angle", "deg", &|p| p.roll),
        ],
    }];
    Ok(Report {
        procedure: "iso4138".into(),
        result,
        runs,
        figures,
    })
}
