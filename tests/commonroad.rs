//! The CommonRoad vehicle models (`model-spec/commonroad/`) against commonroad-vehicle-models
//! 3.0.2's own numbers (`tests/data/commonroad/`, written by
//! `tools/commonroad/reference.sh`): their unit tests' derivatives, 100 random states and
//! inputs per model, the zero-initial-velocity runs, their init functions and parameter
//! files; and the Jacobians against central differences away from the switches.

use symdyn::commonroad;
use symdyn::models::ModelInfo;
use symdyn::runtime::{FnSystem, Integrator, Rk4};

use crate::common;

fn data(name: &str) -> std::path::PathBuf {
    common::root().join("tests/data/commonroad").join(name)
}

fn json(name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(data(name)).unwrap()).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn rhs(info: &ModelInfo, x: &[f64], u: &[f64], p: &[f64]) -> Vec<f64> {
    let mut dx = vec![0.0; info.n_states()];
    (info.rhs)(0.0, x, u, p, &mut dx).unwrap();
    dx
}

#[test]
fn their_unit_tests_derivatives() {
    let u = json("unit_tests.json");
    for short in ["ks", "kst", "st", "std", "mb"] {
        let info = commonroad::model(short).unwrap();
        let t = &u[short];
        let got = rhs(
            info,
            &floats(&t["x"]),
            &floats(&t["u"]),
            info.param_defaults,
        );
        let published = floats(&t["published"]);
        let computed = floats(&t["computed_3_0_2"]);
        for (i, g) in got.iter().enumerate() {
            let name = info.state_names[i];
            match short {
                // assertAlmostEqual(places=14), as their test.
                "ks" | "kst" | "st" => {
                    assert!(
                        (g - published[i]).abs() < 1e-14,
                        "{short} d{name}: {g} vs {}",
                        published[i]
                    )
                }
                // 3.0.2's STD does not give its own published numbers (their test fails on
                // it); the pinned function's are the reference.
                "std" => assert!(
                    (g - computed[i]).abs() < 1e-14 * computed[i].abs().max(1.0),
                    "{short} d{name}: {g} vs {}",
                    computed[i]
                ),
                // MB: their 3.x test compares to 7 decimals.
                _ => assert!(
                    (g - published[i]).abs() < 1e-7,
                    "{short} d{name}: {g} vs {}",
                    published[i]
                ),
            }
        }
    }
}

#[test]
fn random_states_match_their_package() {
    for short in ["ks", "kst", "st", "std", "mb"] {
        let info = commonroad::model(short).unwrap();
        let n = info.n_states();
        let mut r = csv::Reader::from_path(data(&format!("derivatives_{short}.csv"))).unwrap();
        let mut rows = 0;
        let mut worst: f64 = 0.0;
        for rec in r.records() {
            let v: Vec<f64> = rec.unwrap().iter().map(|s| s.parse().unwrap()).collect();
            let (x, rest) = v.split_at(n);
            let (u, want) = rest.split_at(2);
            let got = rhs(info, x, u, info.param_defaults);
            for i in 0..n {
                let err = (got[i] - want[i]).abs() / want[i].abs().max(1.0);
                worst = worst.max(err);
                assert!(
                    err < 1e-12,
                    "{short} row {rows}: d{} = {} vs {} (x = {x:?}, u = {u:?})",
                    info.state_names[i],
                    got[i],
                    want[i]
                );
            }
            rows += 1;
        }
        assert_eq!(rows, 100, "{short}");
        eprintln!("{short}: largest relative difference {worst:e}");
    }
}

/// `x0` integrated for 1 s with constant `u` by symdyn-runtime's RK4 at 1e-4 s (their
/// test's odeint samples at 1e-4 s): the final state, or the time a state became NaN.
fn from_rest(info: &ModelInfo, x0: &[f64], u: &[f64]) -> Result<Vec<f64>, f64> {
    macro_rules! run {
        ($n:literal) => {{
            let mut x: [f64; $n] = x0.try_into().unwrap();
            let mut sys = FnSystem(|_t: f64, x: &[f64; $n], dx: &mut [f64; $n]| {
                (info.rhs)(0.0, x, u, info.param_defaults, dx).unwrap();
            });
            let mut integ = Rk4::<$n>::with_step(1e-4);
            let mut t = 0.0;
            while t < 1.0 {
                if integ.step(&mut sys, &mut t, &mut x, 1.0).is_err() {
                    return Err(t);
                }
            }
            Ok(x.to_vec())
        }};
    }
    match x0.len() {
        5 => run!(5),
        7 => run!(7),
        29 => run!(29),
        n => panic!("{n} states"),
    }
}

#[test]
fn zero_initial_velocity_runs() {
    let z = json("zero_velocity.json");
    for (case, v) in z["cases"].as_object().unwrap() {
        let u = floats(&v["u"]);
        for short in ["ks", "st", "mb"] {
            let info = commonroad::model(short).unwrap();
            let x0 = floats(&z["x0"][short]);
            // Their init functions give these initial states.
            let n = if short == "ks" { 5 } else { 7 };
            let mine = commonroad::init(short, &[0.0; 7][..n], None, info.param_defaults).unwrap();
            assert_eq!(mine, x0, "{short}: init");
            let run = from_rest(info, &x0, &u);
            if short == "mb" {
                // 3.0.2's MB by the same RK4 (their function, tools/commonroad): braking from
                // rest, v_x passes -0.1 m/s and the wheel-plane speeds it zeroes are
                // divided by (NaN at 0.0146 s, in theirs as in ours).
                match (&run, v["mb_rk4_3_0_2"].get("non_finite_at")) {
                    (Err(t), Some(at)) => {
                        assert!(
                            (t - at.as_f64().unwrap()).abs() < 2e-4,
                            "{case}: NaN at {t} vs {at}"
                        );
                        continue;
                    }
                    (Ok(x), None) => {
                        let r = floats(&v["mb_rk4_3_0_2"]["final"]);
                        for i in 0..x.len() {
                            assert!(
                                (x[i] - r[i]).abs() < 1e-7 * r[i].abs().max(1.0),
                                "{case} mb {}: {} vs 3.0.2 {}",
                                info.state_names[i],
                                x[i],
                                r[i]
                            );
                        }
                    }
                    (r, _) => panic!("{case} mb: {r:?} where 3.0.2 gave {}", v["mb_rk4_3_0_2"]),
                }
            }
            let x = run.unwrap_or_else(|t| panic!("{case} {short}: NaN at {t}"));
            // Their published finals within their 1e-2.
            if let Some(gt) = v["published_2020a"].get(short) {
                let gt = floats(gt);
                for i in 0..x.len() {
                    // The rear wheel speeds' derivatives differ between 2020a and 3.x
                    // (reference/commonroad.md): 308.32 against 2020a's 308.31 rad/s when
                    // accelerating, within 1e-4 of it relatively.
                    let rear_wheel = short == "mb" && (i == 25 || i == 26);
                    let tol = if rear_wheel {
                        1e-4 * gt[i].abs().max(100.0)
                    } else {
                        1e-2
                    };
                    assert!(
                        (x[i] - gt[i]).abs() < tol,
                        "{case} {short} {}: {} vs published {}",
                        info.state_names[i],
                        x[i],
                        gt[i]
                    );
                }
            }
            // KS and ST: 3.0.2 by odeint (rtol 1e-12), closely.
            if let Some(r) = v["odeint_3_0_2"].get(short) {
                let r = floats(r);
                for i in 0..x.len() {
                    assert!(
                        (x[i] - r[i]).abs() < 1e-6 * r[i].abs().max(1.0),
                        "{case} {short} {}: {} vs odeint {}",
                        info.state_names[i],
                        x[i],
                        r[i]
                    );
                }
            }
        }
    }
}

#[test]
fn init_functions_and_parameter_files() {
    for row in json("init.json").as_array().unwrap() {
        let vehicle = row["vehicle"].as_u64().unwrap() as u32;
        let s = floats(&row["state"]);
        for short in ["ks", "st", "std", "mb"] {
            let p = commonroad::vehicle_params(vehicle, short).unwrap();
            let n = if short == "ks" { 5 } else { 7 };
            let got = commonroad::init(short, &s[..n], None, &p).unwrap();
            let want = floats(&row[short]);
            assert_eq!(got.len(), want.len(), "{short}");
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1e-15 * w.abs().max(1.0),
                    "vehicle {vehicle} {short}: {got:?} vs {want:?}"
                );
            }
        }
    }
    // Vehicle 2 is the specs' defaults, vehicle 4 KST's.
    for short in ["ks", "st", "std", "mb"] {
        let info = commonroad::model(short).unwrap();
        assert_eq!(
            commonroad::vehicle_params(2, short).unwrap(),
            info.param_defaults,
            "{short}"
        );
    }
    let kst = commonroad::model("kst").unwrap();
    assert_eq!(
        commonroad::vehicle_params(4, "kst").unwrap(),
        kst.param_defaults
    );
    // Errors name what is wrong.
    let p = commonroad::model("ks").unwrap().param_defaults;
    assert!(commonroad::init("ks", &[0.0; 4], None, p)
        .unwrap_err()
        .contains("5 entries"));
    assert!(commonroad::init("kst", &[0.0; 5], None, kst.param_defaults)
        .unwrap_err()
        .contains("hitch angle"));
    assert!(commonroad::model("mbx")
        .unwrap_err()
        .contains("ks, kst, st, std, mb"));
    assert!(commonroad::vehicle_params(4, "mb")
        .unwrap_err()
        .contains("vehicles 1-3"));
}

/// The largest relative difference between the Jacobian and central differences at `x`,
/// or `None` where a switch lies within the differences' reach.
fn jacobian_error(info: &ModelInfo, x: &[f64], u: &[f64]) -> f64 {
    let n = info.n_states();
    let p = info.param_defaults;
    let mut jac = vec![0.0; n * n];
    (info.jacobian)(0.0, x, u, p, &mut jac).unwrap();
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1.0);
        let (mut a, mut b) = (x.to_vec(), x.to_vec());
        a[j] += h;
        b[j] -= h;
        let (fa, fb) = (rhs(info, &a, u, p), rhs(info, &b, u, p));
        for i in 0..n {
            let fd = (fa[i] - fb[i]) / (2.0 * h);
            let scale = jac[i * n + j].abs().max(fd.abs()).max(1.0);
            worst = worst.max((jac[i * n + j] - fd).abs() / scale);
        }
    }
    worst
}

#[test]
fn jacobians_match_central_differences_away_from_the_switches() {
    // Inside every limit and speed switch: moderate speed, steer and rates, inputs
    // inside their bounds (the constraints are flat there).
    let cases: [(&str, Vec<f64>); 5] = [
        ("ks", vec![1.0, 2.0, 0.1, 15.0, 0.3]),
        ("kst", vec![1.0, 2.0, 0.1, 12.0, 0.3, 0.2]),
        ("st", vec![1.0, 2.0, 0.05, 15.0, 0.3, 0.2, 0.02]),
        (
            "std",
            vec![1.0, 2.0, 0.05, 15.0, 0.3, 0.2, 0.02, 44.0, 43.0],
        ),
        ("mb", Vec::new()),
    ];
    for (short, x) in cases {
        let info = commonroad::model(short).unwrap();
        let x = if short == "mb" {
            let mut x = commonroad::init(
                "mb",
                &[1.0, 2.0, 0.05, 15.0, 0.3, 0.2, 0.02],
                None,
                info.param_defaults,
            )
            .unwrap();
            // Some slip on every wheel, a little roll and pitch.
            for (k, w) in (23..27).zip([0.98, 1.01, 1.02, 0.99]) {
                x[k] *= w;
            }
            x[6] = 0.01;
            x[8] = -0.005;
            x
        } else {
            x
        };
        let u = [0.1, 1.5];
        let e = jacobian_error(info, &x, &u);
        assert!(e < 1e-6, "{short}: Jacobian vs central differences {e:e}");
    }
}

#[test]
fn mb_drives_along_a_14dof_run() {
    let sc = symdyn::scenario::load("step_steer_30", &[]).unwrap();
    let o = symdyn::sim::run(&sc).unwrap();
    let mb = commonroad::model("mb").unwrap();
    let d = commonroad::drive(&o, mb.param_defaults).unwrap();
    assert_eq!(d.t.len(), o.trace.t.len());
    let (ix, last) = (o.ix, o.trace.t.len() - 1);
    let delta_ref = o.trace.u[last][ix.delta_sw] / o.params[ix.p_i_s];
    let r = d.rows[last];
    // It follows the steer and the speed.
    assert!((r[7] - delta_ref).abs() < 1e-3, "{} vs {delta_ref}", r[7]);
    assert!(
        (r[6] - o.trace.x[last][ix.v_x]).abs() < 0.2,
        "speed {}",
        r[6]
    );
    // Turning the same way, at a yaw rate of the same size (a lighter car, its own tyres).
    let r14 = o.trace.x[last][ix.r];
    assert!(
        r[2] > 0.0 && (r[2] / r14 - 1.0).abs() < 0.5,
        "yaw rate {} vs {r14}",
        r[2]
    );
}
