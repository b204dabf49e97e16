//! The CommonRoad vehicle models (`model-spec/commonroad/`, transcribed from
//! commonroad-vehicle-models 3.0.2): their `init_*` functions, which make a model's full
//! initial state from CommonRoad's short one `[x, y, δ, v, ψ, ψ̇, β]`, and the parameter
//! files of their vehicles. `symdyn commonroad-init` and Python's `commonroad_init` call
//! [`init`].

use symdyn_models::ModelInfo;

/// The models: (short name, registry name, length of the short state `init` takes).
pub const MODELS: [(&str, &str, usize); 5] = [
    ("ks", "commonroad_ks", 5),
    ("kst", "commonroad_kst", 5),
    ("st", "commonroad_st", 7),
    ("std", "commonroad_std", 7),
    ("mb", "commonroad_mb", 7),
];

/// The registry entry of `model` (`ks`, ..., or `commonroad_ks`, ...).
pub fn model(model: &str) -> Result<&'static ModelInfo, String> {
    let short = model.strip_prefix("commonroad_").unwrap_or(model);
    let (_, name, _) = MODELS.iter().find(|(s, _, _)| *s == short).ok_or_else(|| {
        format!("unknown CommonRoad model `{model}`; valid: ks, kst, st, std, mb")
    })?;
    symdyn_models::find(name).ok_or_else(|| format!("`{name}` is not in the registry"))
}

/// The parameter files of `model-spec/commonroad/params/`, compiled in (an installed
/// binary has them too): (stem, TOML text).
pub const PARAMS: [(&str, &str); 13] = [
    (
        "vehicle1_ks",
        include_str!("../../model-spec/commonroad/params/vehicle1_ks.toml"),
    ),
    (
        "vehicle1_st",
        include_str!("../../model-spec/commonroad/params/vehicle1_st.toml"),
    ),
    (
        "vehicle1_std",
        include_str!("../../model-spec/commonroad/params/vehicle1_std.toml"),
    ),
    (
        "vehicle1_mb",
        include_str!("../../model-spec/commonroad/params/vehicle1_mb.toml"),
    ),
    (
        "vehicle2_ks",
        include_str!("../../model-spec/commonroad/params/vehicle2_ks.toml"),
    ),
    (
        "vehicle2_st",
        include_str!("../../model-spec/commonroad/params/vehicle2_st.toml"),
    ),
    (
        "vehicle2_std",
        include_str!("../../model-spec/commonroad/params/vehicle2_std.toml"),
    ),
    (
        "vehicle2_mb",
        include_str!("../../model-spec/commonroad/params/vehicle2_mb.toml"),
    ),
    (
        "vehicle3_ks",
        include_str!("../../model-spec/commonroad/params/vehicle3_ks.toml"),
    ),
    (
        "vehicle3_st",
        include_str!("../../model-spec/commonroad/params/vehicle3_st.toml"),
    ),
    (
        "vehicle3_std",
        include_str!("../../model-spec/commonroad/params/vehicle3_std.toml"),
    ),
    (
        "vehicle3_mb",
        include_str!("../../model-spec/commonroad/params/vehicle3_mb.toml"),
    ),
    (
        "vehicle4_kst",
        include_str!("../../model-spec/commonroad/params/vehicle4_kst.toml"),
    ),
];

/// The parameters of CommonRoad vehicle `vehicle` (1–3; 4, the truck, for KST) for
/// `model`, in the model's order: its defaults with the vehicle's file applied.
pub fn vehicle_params(vehicle: u32, model: &str) -> Result<Vec<f64>, String> {
    let info = self::model(model)?;
    let short = info.name.strip_prefix("commonroad_").unwrap_or(info.name);
    let stem = format!("vehicle{vehicle}_{short}");
    let (_, text) = PARAMS.iter().find(|(s, _)| *s == stem).ok_or_else(|| {
        format!(
            "no CommonRoad vehicle {vehicle} for {}: vehicles 1-3 for ks, st, std, mb; 4 for kst",
            info.name
        )
    })?;
    let t: toml::Table = toml::from_str(text).map_err(|e| format!("{stem}.toml: {e}"))?;
    let mut p = info.param_defaults.to_vec();
    for (k, v) in t {
        let i = info
            .param_names
            .iter()
            .position(|n| *n == k)
            .ok_or_else(|| format!("{stem}.toml: `{k}` is no parameter of {}", info.name))?;
        p[i] = v
            .as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .ok_or_else(|| format!("{stem}.toml: `{k}` is not a number"))?;
    }
    Ok(p)
}

/// CommonRoad's `init_<model>`: the full initial state of `model` from the short state
/// `s` (`[x, y, δ, v, ψ]` for KS and KST, `[x, y, δ, v, ψ, ψ̇, β]` for ST, STD and MB),
/// the trailer's hitch angle `alpha` for KST, the parameters `p` of the model's order.
///
/// - KS: `s` itself; KST: `s` and `alpha`; ST: `s`;
/// - STD: `s` and the wheel speeds `v cos β cos δ / R_w` (front), `v cos β / R_w` (rear);
/// - MB: the sprung mass level and at rest in roll and pitch, `v_x = v cos β`,
///   `v_y = v sin β`, the unsprung masses' lateral speeds `v_y ± (a, −b) ψ̇`, their
///   heights the static tyre deflections `F_z0 / (2 K_zt)`, the wheel speeds `v_x / R_w`.
pub fn init(model: &str, s: &[f64], alpha: Option<f64>, p: &[f64]) -> Result<Vec<f64>, String> {
    let info = self::model(model)?;
    let short = info.name.strip_prefix("commonroad_").unwrap_or(info.name);
    let want = MODELS.iter().find(|m| m.0 == short).map_or(0, |m| m.2);
    if s.len() != want {
        return Err(format!(
            "{}: the short state has {want} entries ([x, y, delta, v, psi{}]), got {}",
            info.name,
            if want == 7 { ", psi_dot, beta" } else { "" },
            s.len()
        ));
    }
    if let Some(i) = s.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "{}: entry {i} of the short state is not finite",
            info.name
        ));
    }
    if p.len() != info.n_params() {
        return Err(format!(
            "{}: {} parameters, not {}",
            info.name,
            info.n_params(),
            p.len()
        ));
    }
    let get = |n: &str| {
        info.param_names
            .iter()
            .position(|k| *k == n)
            .map(|i| p[i])
            .ok_or_else(|| format!("{} has no parameter `{n}`", info.name))
    };
    if short != "kst" && alpha.is_some() {
        return Err(format!("{}: the hitch angle is KST's alone", info.name));
    }
    Ok(match short {
        "ks" | "st" => s.to_vec(),
        "kst" => {
            let mut x = s.to_vec();
            x.push(alpha.ok_or("commonroad_kst: give the hitch angle alpha")?);
            x
        }
        "std" => {
            let r_w = get("R_w")?;
            let mut x = s.to_vec();
            x.push(s[3] * s[6].cos() * s[2].cos() / r_w);
            x.push(s[3] * s[6].cos() / r_w);
            x
        }
        _ => {
            let g = 9.81;
            let (m_s, a, b) = (get("m_s")?, get("a")?, get("b")?);
            let (m_uf, m_ur, k_zt, r_w) = (get("m_uf")?, get("m_ur")?, get("K_zt")?, get("R_w")?);
            let f0_z_f = m_s * g * b / (a + b) + m_uf * g;
            let f0_z_r = m_s * g * a / (a + b) + m_ur * g;
            let (v, psi_dot, beta) = (s[3], s[5], s[6]);
            let v_x = beta.cos() * v;
            let v_y = beta.sin() * v;
            vec![
                s[0],
                s[1],
                s[2],
                v_x,
                s[4],
                psi_dot,
                0.0,
                0.0,
                0.0,
                0.0,
                v_y,
                0.0,
                0.0,
                0.0,
                0.0,
                v_y + a * psi_dot,
                f0_z_f / (2.0 * k_zt),
                0.0,
                0.0,
                0.0,
                v_y - b * psi_dot,
                f0_z_r / (2.0 * k_zt),
                0.0,
                v_x / r_w,
                v_x / r_w,
                v_x / r_w,
                v_x / r_w,
                0.0,
                0.0,
            ]
        }
    })
}

/// `commonroad_mb` driven as a run of the 14-DOF car was: the same road-wheel angle
/// (the steering wheel over `i_s`), followed by a steering-velocity law (20/s, inside
/// CommonRoad's own rate limit), and the same speed, followed by a PI on `a_long`; RK4 at
/// 0.25 ms from `init_mb` at the run's initial speed. One row per row of the run.
#[derive(Clone, Debug)]
pub struct Drive {
    /// Time \[s\].
    pub t: Vec<f64>,
    /// Position x, y \[m\], yaw rate [rad/s], lateral acceleration [m/s²] (`v_x ψ̇ + v̇_y`),
    /// sideslip \[rad\], roll \[rad\] in symdyn's sense (right side down positive; MB's own
    /// roll is positive left side down), speed [m/s], road-wheel angle \[rad\]: one row each.
    pub rows: Vec<[f64; 8]>,
}

/// Column names of [`Drive::rows`].
pub const DRIVE_COLUMNS: [&str; 8] = [
    "x", "y", "yaw_rate", "a_y", "beta", "roll", "speed", "delta",
];

/// `commonroad_mb` with parameters `p` driven along the 14-DOF run `o` (see [`Drive`]).
pub fn drive(o: &crate::sim::Outcome, p: &[f64]) -> Result<Drive, String> {
    let info = model("mb")?;
    let ix = o.ix;
    let tr = &o.trace;
    let i_s = o.params[ix.p_i_s];
    let delta_ref: Vec<f64> = tr.u.iter().map(|u| u[ix.delta_sw] / i_s).collect();
    let v_ref: Vec<f64> = tr.x.iter().map(|x| x[ix.v_x]).collect();
    let at = |v: &[f64], t: f64| crate::procedures::signal::interp(&tr.t, v, t);
    let s0 = [0.0, 0.0, delta_ref[0], v_ref[0], 0.0, 0.0, 0.0];
    let mut x: [f64; 29] = init("mb", &s0, None, p)?
        .try_into()
        .map_err(|_| "init_mb gives 29 states")?;
    let st = |n: &str| info.state_names.iter().position(|k| *k == n).unwrap_or(0);
    let (id, ivx, ivy, ipsi_dot, iphi) =
        (st("delta"), st("v_x"), st("v_y"), st("psi_dot"), st("phi"));
    let h = 2.5e-4;
    let mut integral = 0.0;
    let mut t = 0.0;
    let mut out = Drive {
        t: Vec::with_capacity(tr.t.len()),
        rows: Vec::with_capacity(tr.t.len()),
    };
    let f = |x: &[f64; 29], u: &[f64; 2], dx: &mut [f64; 29]| {
        (info.rhs)(0.0, x, u, p, dx).map_err(|e| e.to_string())
    };
    for &t_row in &tr.t {
        // The inputs of this step, held (a 0.25 ms controller).
        while t < t_row - 1e-12 {
            let e_v = at(&v_ref, t) - x[ivx];
            integral = (integral + e_v * h).clamp(-5.0, 5.0);
            let u = [
                20.0 * (at(&delta_ref, t) - x[id]),
                2.0 * e_v + 0.5 * integral,
            ];
            let mut k = [[0.0; 29]; 4];
            f(&x, &u, &mut k[0])?;
            let y: [f64; 29] = std::array::from_fn(|i| x[i] + 0.5 * h * k[0][i]);
            f(&y, &u, &mut k[1])?;
            let y: [f64; 29] = std::array::from_fn(|i| x[i] + 0.5 * h * k[1][i]);
            f(&y, &u, &mut k[2])?;
            let y: [f64; 29] = std::array::from_fn(|i| x[i] + h * k[2][i]);
            f(&y, &u, &mut k[3])?;
            for i in 0..29 {
                x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
            }
            t += h;
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(format!(
                    "commonroad_mb: state `{}` is not finite at t = {t:.4} s",
                    info.state_names[i]
                ));
            }
        }
        let mut dx = [0.0; 29];
        let u = [0.0, 0.0];
        f(&x, &u, &mut dx)?;
        let beta = x[ivy].atan2(x[ivx].max(0.1));
        out.t.push(t_row);
        out.rows.push([
            x[0],
            x[1],
            x[ipsi_dot],
            x[ivx] * x[ipsi_dot] + dx[ivy],
            beta,
            -x[iphi],
            x[ivx].hypot(x[ivy]),
            x[id],
        ]);
    }
    Ok(out)
}
