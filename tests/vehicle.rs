//! Physics of the 14-DOF models against closed forms (shared/reference/vehicle14.md):
//! static equilibrium, left/right symmetry, steady yaw-rate gain of the linear and Dugoff
//! variants against the understeer-gradient formula, and the steady roll angle against
//! the roll-gradient formula.

use symdyn::models::{
    vehicle14_calspan as cal, vehicle14_dugoff as dug, vehicle14_linear as lin,
    vehicle14_magic_formula as mf,
};
use symdyn::runtime::{
    generated_system, simulate, JacobianSource, Output, Radau5, System, Tolerances,
};

const DEG: f64 = std::f64::consts::PI / 180.0;

#[test]
fn at_rest_the_car_stays_in_static_equilibrium() {
    let p = lin::Params::default();
    let mut dx = [1.0; lin::N_STATES];
    lin::rhs(0.0, &lin::X0, &[0.0; lin::N_INPUTS], &p, &mut dx);
    assert!(dx.iter().all(|v| v.abs() <= 1e-9), "{dx:?}");
    let mut y = [0.0; lin::N_OUTPUTS];
    lin::outputs(0.0, &lin::X0, &[0.0; lin::N_INPUTS], &p, &mut y);
    use lin::output::{F_z_fl, F_z_fr, F_z_rl, F_z_rr};
    let fz: f64 = [F_z_fl, F_z_fr, F_z_rl, F_z_rr].iter().map(|&k| y[k]).sum();
    let m_t = p.m_s + 4.0 * p.m_u;
    assert!((fz - m_t * p.g).abs() <= 1e-9 * m_t * p.g, "sum F_z = {fz}");
    // Static loads of the reference: 4569.8 N front, 3866.8 N rear.
    assert!((y[lin::output::F_z_fl] - 4569.8).abs() < 0.1);
    assert!((y[lin::output::F_z_rl] - 3866.8).abs() < 0.1);
}

/// Runs a variant at speed `v` with road-wheel steer `delta` for `t_end` seconds, with
/// aerodynamic drag and rolling resistance off (the closed-form checks assume them 0).
macro_rules! run {
    ($m:ident, $v:expr, $delta:expr, $t_end:expr) => {{
        let p = $m::Params {
            CdA: 0.0,
            f_r: 0.0,
            ..Default::default()
        };
        let delta_sw = $delta * p.i_s;
        let mut sys = generated_system!($m, p, move |_, _| {
            let mut u = [0.0; $m::N_INPUTS];
            u[0] = delta_sw;
            u
        });
        let mut x = $m::X0;
        x[$m::state::v_x] = $v;
        for w in [
            $m::state::omega_fl,
            $m::state::omega_fr,
            $m::state::omega_rl,
            $m::state::omega_rr,
        ] {
            x[w] = $v / p.R_e;
        }
        let mut integ = Radau5::new(Tolerances::uniform(1e-8, 1e-10), JacobianSource::Analytic);
        simulate(
            &mut integ,
            &mut sys,
            0.0,
            &mut x,
            $t_end,
            Output::EveryStep,
            &[],
            1_000_000,
            |_, _| {},
        )
        .unwrap();
        let mut dx = [0.0; $m::N_STATES];
        sys.rhs($t_end, &x, &mut dx);
        (x, dx, p)
    }};
}

#[test]
fn zero_steer_keeps_the_lateral_states_at_zero_and_mirrored_steer_mirrors() {
    let (x, _, _) = run!(dug, 20.0, 0.0, 2.0);
    use dug::state as s;
    for (n, k) in [
        ("v_y", s::v_y),
        ("r", s::r),
        ("phi", s::phi),
        ("dphi", s::dphi),
        ("psi", s::psi),
        ("y", s::y),
    ] {
        assert_eq!(x[k], 0.0, "{n}");
    }
    let (a, _, _) = run!(dug, 20.0, DEG, 2.0);
    let (b, _, _) = run!(dug, 20.0, -DEG, 2.0);
    // The name table is the generated one; the index modules must agree with it.
    let i = |n: &str| dug::STATE_NAMES.iter().position(|s| *s == n).unwrap();
    assert_eq!(i("phi"), s::phi);
    for n in ["v_y", "r", "phi", "dphi", "psi", "y"] {
        let (p, q) = (a[i(n)], b[i(n)]);
        assert!((p + q).abs() <= 1e-7 * p.abs().max(1e-6), "{n}: {p} vs {q}");
    }
    for n in ["v_x", "z_s", "theta"] {
        let (p, q) = (a[i(n)], b[i(n)]);
        assert!((p - q).abs() <= 1e-7 * p.abs().max(1e-6), "{n}: {p} vs {q}");
    }
    // Left and right wheels swap.
    let (p, q) = (a[i("z_u_fl")], b[i("z_u_fr")]);
    assert!((p - q).abs() <= 1e-7 * p.abs().max(1e-9), "z_u: {p} vs {q}");
}

/// r/δ = V / (L + K' V²), K' = (m_t / L)(b'/C_f − a'/C_r) with a' = a − t_p, b' = b + t_p.
fn yaw_gain(v: f64, tp: f64) -> f64 {
    let (a, b, m_t) = (1.14, 1.40, 1720.0);
    let l = a + b;
    let k = m_t / l * ((b + tp) / 88000.0 - (a - tp) / 94000.0);
    v / (l + k * v * v)
}

#[test]
fn steady_yaw_rate_gain_matches_the_understeer_gradient() {
    let delta = 0.5 * DEG;
    for v in [50.0 / 3.6, 20.0, 80.0 / 3.6] {
        let (x, dx, _) = run!(lin, v, delta, 8.0);
        let r = x[lin::state::r];
        let vx = x[lin::state::v_x];
        assert!(dx[lin::state::r].abs() < 1e-4, "not steady");
        let want = yaw_gain(vx, 0.0);
        let got = r / delta;
        println!("linear at {v:.2} m/s: r/δ = {got:.4}, formula {want:.4}");
        assert!(
            (got - want).abs() / want < 0.02,
            "linear at {v}: r/δ = {got}, formula {want}"
        );
        let (x, _, _) = run!(dug, v, delta, 8.0);
        let r = x[dug::state::r];
        let vx = x[dug::state::v_x];
        let want = yaw_gain(vx, 0.04);
        let got = r / delta;
        println!("dugoff at {v:.2} m/s: r/δ = {got:.4}, formula {want:.4}");
        assert!(
            (got - want).abs() / want < 0.02,
            "dugoff at {v}: r/δ = {got}, formula {want}"
        );
    }
    // The reference's numbers at exactly the nominal speeds.
    assert!((yaw_gain(50.0 / 3.6, 0.0) - 4.578).abs() < 5e-3);
    assert!((yaw_gain(20.0, 0.04) - 5.259).abs() < 5e-3);
}

/// Steady roll angle of a variant at 20 m/s, 0.5° steer, against the roll-gradient
/// formula at the lateral acceleration it reaches.
macro_rules! roll_check {
    ($m:ident) => {{
        let (x, _, p) = run!($m, 20.0, 0.5 * DEG, 8.0);
        let phi = x[$m::state::phi];
        let r = x[$m::state::r];
        let vx = x[$m::state::v_x];
        let a_y = r * vx;
        // Springs and tyres in series; K_phi = (k_R,f + k_R,r) t^2 / 2.
        let k_r = |k_s: f64| k_s * p.k_t / (k_s + p.k_t);
        let k_phi = (k_r(p.k_s_f) + k_r(p.k_s_r)) * p.t_f.powi(2) / 2.0;
        let h_phi = p.h - p.h_rc;
        let gradient = p.m_s * h_phi / (k_phi - p.m_s * p.g * h_phi);
        let want = gradient * a_y;
        println!(
            "{}: phi = {phi:.6} rad, formula {want:.6} rad",
            stringify!($m)
        );
        assert!(
            (phi - want).abs() / want.abs() < 0.05,
            "{}: phi = {phi}, formula {want}",
            stringify!($m)
        );
        gradient * p.g / DEG
    }};
}

#[test]
fn steady_roll_angle_matches_the_roll_gradient() {
    let deg_per_g = roll_check!(lin);
    // The reference's value (vehicle14.md: 9.06 deg/g with the tyres in series), so the
    // formula above is checked against it, not against this code's own output.
    assert!(
        (deg_per_g - 9.06).abs() < 0.05,
        "roll gradient {deg_per_g} deg/g"
    );
    let _ = roll_check!(dug);
    let _ = roll_check!(mf);
    let _ = roll_check!(cal);
}

/// Every vehicle variant's generated Jacobian against central finite differences at
/// 1000 random physical states (driving forward at 5–40 m/s, small ride motions, wheels
/// near free rolling, moderate inputs). Points where a difference straddles a kink of
/// the model (friction saturation, lift-off, the tyre trail's end) may be skipped, at
/// most 5% of them.
/// A random state of a car in motion (5–40 m/s, small ride motions, wheels near free
/// rolling) and random inputs of plausible size.
fn physical_point(
    info: &symdyn::models::ModelInfo,
    rng: &mut rand::rngs::StdRng,
) -> (Vec<f64>, Vec<f64>) {
    use rand::Rng;
    let n = info.n_states();
    let mut x = vec![0.0; n];
    let v_x: f64 = rng.gen_range(5.0..40.0);
    for (i, name) in info.state_names.iter().enumerate() {
        x[i] = match *name {
            "v_x" => v_x,
            "v_y" => rng.gen_range(-1.5..1.5),
            "r" => rng.gen_range(-0.6..0.6),
            "psi" => rng.gen_range(-3.0..3.0),
            "x" | "y" => rng.gen_range(-100.0..100.0),
            n if n.starts_with("omega") => v_x / 0.285 * rng.gen_range(0.95..1.05),
            n if n.starts_with('d') => rng.gen_range(-0.3..0.3),
            _ => rng.gen_range(-0.03..0.03),
        };
    }
    let u: Vec<f64> = info
        .input_names
        .iter()
        .map(|n| match n.as_bytes()[0] {
            b'd' => rng.gen_range(-1.0..1.0),
            b'T' => rng.gen_range(0.0..200.0),
            b'z' => rng.gen_range(-0.02..0.02),
            _ => rng.gen_range(-500.0..500.0),
        })
        .collect();
    (x, u)
}

#[test]
fn the_f32_twins_agree_with_f64_to_1e_4_of_each_rows_scale() {
    use rand::SeedableRng;
    macro_rules! check {
        ($($m:ident),*) => {$({
            use symdyn_models_twins::f32::$m as single;
            use symdyn::models::$m as double;
            let info = symdyn::models::find(stringify!($m)).unwrap();
            let mut rng = rand::rngs::StdRng::seed_from_u64(32);
            let n = double::N_STATES;
            let (p64, p32) = (double::Params::default(), single::Params::default());
            let mut rows: Vec<([f64; double::N_STATES], [f32; double::N_STATES])> = Vec::new();
            for _ in 0..1000 {
                let (x, u) = physical_point(info, &mut rng);
                let x64: [f64; double::N_STATES] = x.clone().try_into().unwrap();
                let u64: [f64; double::N_INPUTS] = u.clone().try_into().unwrap();
                let x32 = x64.map(|v| v as f32);
                let u32 = u64.map(|v| v as f32);
                let (mut d64, mut d32) = ([0.0; double::N_STATES], [0.0f32; double::N_STATES]);
                double::rhs(0.0, &x64, &u64, &p64, &mut d64);
                single::rhs(0.0, &x32, &u32, &p32, &mut d32);
                rows.push((d64, d32));
            }
            // The scale of a row: its largest magnitude over the points.
            let scale: Vec<f64> = (0..n)
                .map(|i| rows.iter().map(|r| r.0[i].abs()).fold(0.0, f64::max))
                .collect();
            for (d64, d32) in &rows {
                for i in 0..n {
                    let err = (d64[i] - f64::from(d32[i])).abs();
                    assert!(
                        err <= 1e-4 * scale[i].max(1e-12),
                        "{}: rhs[{}] f32 {} vs f64 {} (row scale {})",
                        stringify!($m), double::STATE_NAMES[i], d32[i], d64[i], scale[i]
                    );
                }
            }
        })*};
    }
    check!(
        vehicle14_linear,
        vehicle14_dugoff,
        vehicle14_magic_formula,
        vehicle14_calspan
    );
}

#[test]
fn jacobians_match_finite_differences_at_physical_states() {
    use rand::rngs::StdRng;
    use rand::SeedableRng;
    for info in symdyn::models::MODELS
        .iter()
        .filter(|m| m.name.starts_with("vehicle14_"))
    {
        let n = info.n_states();
        let mut rng = StdRng::seed_from_u64(14);
        let mut skipped = 0;
        for _ in 0..1000 {
            let (x, u) = physical_point(info, &mut rng);
            let p = info.param_defaults;
            let mut jac = vec![0.0; n * n];
            (info.jacobian)(0.0, &x, &u, p, &mut jac).unwrap();
            let mut ok = true;
            for j in 0..n {
                let h = 1e-6 * x[j].abs().max(1.0);
                let f = |v: f64| {
                    let mut xx = x.clone();
                    xx[j] = v;
                    let mut dx = vec![0.0; n];
                    (info.rhs)(0.0, &xx, &u, p, &mut dx).unwrap();
                    dx
                };
                let (fp, fm) = (f(x[j] + h), f(x[j] - h));
                let step = (x[j] + h) - (x[j] - h);
                for i in 0..n {
                    let d = (fp[i] - fm[i]) / step;
                    let noise = 8.0 * f64::EPSILON * fp[i].abs().max(fm[i].abs()) / step;
                    let scale = (0..n).map(|k| jac[i * n + k].abs()).fold(0.0, f64::max);
                    let a = jac[i * n + j];
                    let tol = noise + 1e-6 * a.abs().max(d.abs()).max(1e-3 * scale) + 1e-9;
                    if (a - d).abs() > tol {
                        if std::env::var_os("SYMDYN_DEBUG_FD").is_some() {
                            println!(
                                "{} d{}/d{}: {a} vs {d}",
                                info.name, info.state_names[i], info.state_names[j]
                            );
                        }
                        ok = false;
                    }
                }
            }
            if !ok {
                skipped += 1;
            }
        }
        println!("{}: {skipped} of 1000 points near a kink", info.name);
        assert!(
            skipped <= 50,
            "{}: {skipped} of 1000 points disagree with finite differences",
            info.name
        );
    }
}

#[test]
fn the_car_indices_name_the_same_variables_in_every_variant() {
    use symdyn::vehicle::{Variant, Vehicle, CORNERS, IX};
    for v in Variant::ALL {
        let info = Vehicle::new(v).info;
        let s = |k: usize| info.state_names[k];
        let o = |k: usize| info.output_names[k];
        let p = |k: usize| info.param_names[k];
        assert_eq!(
            [s(IX.v_x), s(IX.v_y), s(IX.r), s(IX.psi), s(IX.x), s(IX.y)],
            ["v_x", "v_y", "r", "psi", "x", "y"]
        );
        assert_eq!(
            [s(IX.phi), s(IX.dphi), s(IX.theta)],
            ["phi", "dphi", "theta"]
        );
        assert_eq!(info.input_names[IX.delta_sw], "delta_sw");
        assert_eq!([o(IX.a_x), o(IX.a_y), o(IX.beta)], ["a_x", "a_y", "beta"]);
        assert_eq!([p(IX.p_a), p(IX.p_b), p(IX.p_r_e)], ["a", "b", "R_e"]);
        for (k, c) in CORNERS.iter().enumerate() {
            assert_eq!(s(IX.omega[k]), format!("omega_{c}"));
            assert_eq!(info.input_names[IX.t_d[k]], format!("T_d_{c}"));
            assert_eq!(info.input_names[IX.z_r[k]], format!("z_r_{c}"));
            assert_eq!(o(IX.f_z[k]), format!("F_z_{c}"));
            assert_eq!(o(IX.alpha[k]), format!("alpha_{c}"));
        }
    }
}
