//! The scenarios of `symdyn simulate`: every embedded one runs, the default lane change
//! passes its gates, results round-trip through CSV, bad keys are named, and the
//! explicit/implicit contrast of braking to standstill holds.

use rayon::prelude::*;
use symdyn::error::{RunError, ScenarioError};
use symdyn::jobs::{self, Overrides};
use symdyn::scenario;
use symdyn::sim;

fn set(kv: &[(&str, &str)]) -> Overrides {
    Overrides {
        set: kv
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        ..Default::default()
    }
}

#[test]
fn every_embedded_scenario_runs_to_its_end_with_finite_states() {
    let names = scenario::names();
    assert!(names.len() >= 9);
    let outcomes: Vec<_> = names
        .par_iter()
        .map(|n| {
            let sc = scenario::load(n, &[]).unwrap_or_else(|e| panic!("{n}: {e}"));
            (n, sim::run(&sc).unwrap_or_else(|e| panic!("{n}: {e}")))
        })
        .collect();
    for (n, o) in outcomes {
        let last = *o.trace.t.last().unwrap();
        assert!(
            (last - o.scenario.duration).abs() < 1e-9,
            "{n} ended at {last}"
        );
        for (i, x) in o.trace.x.iter().enumerate() {
            assert!(x.iter().all(|v| v.is_finite()), "{n}: row {i}");
        }
        assert!(o.trace.y.iter().flatten().all(|v| v.is_finite()), "{n}");
        // The shipped steps resolve their manoeuvres: no accuracy warning.
        assert_eq!(o.accuracy_warning(), None, "{n}");
        assert_eq!(
            o.local_error.is_some(),
            o.scenario.integrator.method.is_monitored(),
            "{n}"
        );
    }
}

/// RK4 at 0.05 s through the stiff wheel spin at standstill: stable-looking, bounded by
/// tyre saturation, and wrong (it ends at 14.5 km/h). The error monitor says so, naming
/// a wheel speed and a time.
#[test]
fn the_rk4_limit_cycle_while_braking_is_flagged() {
    let rk4 = |dt: f64| Overrides {
        integrator: Some(symdyn::runtime::Method::Rk4),
        dt: Some(dt),
        ..Default::default()
    };
    let sc = jobs::scenario("braking_to_standstill", &rk4(0.05)).unwrap();
    let o = sim::run(&sc).unwrap();
    let v = o.metric("final_speed").unwrap();
    assert!(v > 5.0, "the limit cycle keeps it rolling: {v} km/h");
    let e = o.local_error.expect("rk4 is monitored");
    assert!(e.ratio > 100.0, "{e}");
    assert!(e.name.is_some_and(|n| n.starts_with("omega_")), "{e}");
    let w = o.accuracy_warning().expect("a warning");
    assert!(
        w.contains("omega_") && w.contains(" at t = ") && w.contains("integrator.dt"),
        "{w}"
    );
    assert!(o.summary().contains("WARNING"), "{}", o.summary());
    assert!(o.metric("local_error").unwrap() > 100.0);
}

#[test]
fn the_80_kmh_lane_change_passes_its_gates_with_the_default_vehicle() {
    let sc = scenario::load(scenario::DEFAULT, &[]).unwrap();
    assert_eq!(sc.name, "dlc80");
    assert_eq!(sc.variant, symdyn::vehicle::Variant::MagicFormula);
    let o = sim::run(&sc).unwrap();
    let g = o.gates.as_ref().expect("a lane change checks gates");
    for r in &g.results {
        assert!(r.reached && r.passed, "{:?}\n{}", r, o.summary());
    }
    // The car really went through: it ends beyond the course, back in the exit lane.
    let last = o.trace.x.len() - 1;
    let course = o.course.as_ref().unwrap();
    assert!(o.trace.x[last][o.ix.x] > course.end);
    // Cruise control held 80 km/h within 1 km/h.
    let v = o.metric("final_speed").unwrap();
    assert!((v - 80.0).abs() < 1.0, "{v}");
}

#[test]
fn csv_round_trips_columns_rows_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let sc = jobs::scenario("step_steer_30", &set(&[("duration", "1.5")])).unwrap();
    let (o, written) = jobs::simulate(&sc, dir.path(), true).unwrap();
    let csv_path = &written.files[0];
    assert_eq!(csv_path.file_name().unwrap(), "step_steer_30.csv");
    let mut r = csv::Reader::from_path(csv_path).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let info = symdyn::models::find("vehicle14_magic_formula").unwrap();
    assert_eq!(
        head.len(),
        1 + info.n_states() + info.n_inputs() + info.n_outputs()
    );
    assert_eq!(head[0], "t [s]");
    assert!(head.contains(&"v_x [m/s]".to_string()));
    assert!(head.contains(&"delta_sw [rad]".to_string()));
    assert!(head.contains(&"F_y_fl [N]".to_string()));
    let rows: Vec<Vec<f64>> = r
        .records()
        .map(|rec| rec.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), o.trace.t.len());
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], o.trace.t[i]);
        assert_eq!(
            &row[1..1 + info.n_states()],
            &o.trace.x[i][..],
            "exact round trip"
        );
    }
    // The plots are PNG files.
    for f in &written.files[1..] {
        let bytes = std::fs::read(f).unwrap();
        assert!(
            bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"),
            "{}",
            f.display()
        );
    }
}

#[test]
fn a_typo_in_a_key_is_named_with_the_accepted_keys() {
    let text = scenario::EMBEDDED[0].1.replace("duration", "duraton");
    let e = scenario::parse("typo.toml", &text, &[]).unwrap_err();
    assert!(matches!(e, ScenarioError::Syntax { .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("unknown field `duraton`"), "{e}");
    assert!(
        e.contains("expected one of") && e.contains("`duration`"),
        "{e}"
    );
    assert!(e.contains("line"), "the file position is given: {e}");
    // In a table, and through --set.
    let e = jobs::scenario("step_steer_30", &set(&[("steer.angel_deg", "90")])).unwrap_err();
    assert!(e.contains("angel_deg") && e.contains("angle_deg"), "{e}");
    // Bad values name the key and what is accepted.
    let e = jobs::scenario("dlc80", &set(&[("variant", "\"dugof\"")])).unwrap_err();
    assert!(e.contains("dugof") && e.contains("magic_formula"), "{e}");
    let e = jobs::scenario("dlc80", &set(&[("duration", "-1")])).unwrap_err();
    assert!(e.contains("key `duration`"), "{e}");
    let e = jobs::scenario("dlc80", &set(&[("params.k_z", "1")])).unwrap_err();
    assert!(
        e.contains("params.k_z") && e.contains("did you mean"),
        "{e}"
    );
    let e = jobs::scenario("dlc80", &set(&[("integrator.method", "\"rk5\"")])).unwrap_err();
    assert!(e.contains("rk5") && e.contains("radau5"), "{e}");
    let e = jobs::scenario("dlc80", &set(&[("duration", "1e9")])).unwrap_err();
    assert!(e.contains("key `duration`"), "{e}");
    let e = jobs::scenario("dlc80", &set(&[("control_dt", "1e-9")])).unwrap_err();
    assert!(e.contains("key `control_dt`"), "{e}");
    assert!("speed_kmh=1:2:100000000".parse::<jobs::Sweep>().is_err());
    let e = scenario::load("dlc08", &[]).unwrap_err();
    assert_eq!(
        e,
        ScenarioError::Unknown {
            name: "dlc08".into(),
            suggestion: Some("dlc80".into())
        }
    );
    let e = e.to_string();
    assert!(e.contains("dlc80"), "{e}");
}

#[test]
fn an_unstable_explicit_step_fails_naming_the_state_and_an_implicit_method_succeeds() {
    let rk4 = Overrides {
        integrator: Some(symdyn::runtime::Method::Rk4),
        dt: Some(0.1),
        ..Default::default()
    };
    let sc = jobs::scenario("braking_to_standstill", &rk4).unwrap();
    let e = sim::run(&sc).unwrap_err();
    assert!(
        matches!(
            e,
            RunError::Integration {
                source: symdyn::runtime::SimError::OutOfRange { .. },
                ..
            }
        ),
        "{e:?}"
    );
    let e = e.to_string();
    assert!(
        e.contains("braking_to_standstill") && e.contains("rk4"),
        "{e}"
    );
    assert!(
        e.contains("state `") && e.contains("plausible range"),
        "{e}"
    );
    let ros = Overrides {
        integrator: Some(symdyn::runtime::Method::Rosenbrock),
        dt: Some(0.1),
        ..Default::default()
    };
    let sc = jobs::scenario("braking_to_standstill", &ros).unwrap();
    let o = sim::run(&sc).unwrap();
    let v = o.metric("final_speed").unwrap();
    assert!(v.abs() < 0.1, "the car stops: {v} km/h");
}

#[test]
fn the_rear_axle_meets_the_bump_a_plus_b_over_v_later() {
    let sc = scenario::load("pitch_bump", &[]).unwrap();
    let o = sim::run(&sc).unwrap();
    let ix = o.ix;
    let first_rise = |k: usize| {
        let i = o.trace.u.iter().position(|u| u[ix.z_r[k]] > 0.0).unwrap();
        o.trace.t[i]
    };
    let p = &o.params;
    let v = sc.speed_kmh / 3.6;
    let lag = first_rise(2) - first_rise(0);
    let want = (p[ix.p_a] + p[ix.p_b]) / v;
    // Sampled every control period; the speed drops slightly over the bump.
    assert!((lag - want).abs() < 0.01, "{lag} vs {want}");
    assert_eq!(first_rise(0), first_rise(1), "both front wheels at once");
    let peak_z = o.trace.u.iter().map(|u| u[ix.z_r[0]]).fold(0.0, f64::max);
    assert!((peak_z - 0.05).abs() < 1e-3, "{peak_z}");
    assert!(o.metric("peak_pitch").unwrap() > 0.1);
}

#[test]
fn mirrored_steer_mirrors_the_lateral_response() {
    let a = jobs::scenario("step_steer_30", &set(&[("duration", "3")])).unwrap();
    let b = jobs::scenario(
        "step_steer_30",
        &set(&[("duration", "3"), ("steer.angle_deg", "-30")]),
    )
    .unwrap();
    let (oa, ob) = (sim::run(&a).unwrap(), sim::run(&b).unwrap());
    let ix = oa.ix;
    let last = oa.trace.x.len() - 1;
    for s in [ix.r, ix.v_y, ix.phi, ix.y] {
        let (p, q) = (oa.trace.x[last][s], ob.trace.x[last][s]);
        // The sides differ by rounding (sums in another order), amplified over 3 s of a
        // sampled closed loop to ~1e-5; a sign error would be of order 1.
        assert!((p + q).abs() <= 1e-4 * p.abs().max(1e-9), "{p} vs {q}");
    }
    assert!(oa.trace.x[last][ix.r] > 0.0, "left steer turns left");
}

#[test]
fn active_roll_control_cuts_the_roll_in_the_step_steer_and_the_lane_change() {
    let dir = tempfile::tempdir().unwrap();
    let (_, cmp) = jobs::compare_arc(dir.path(), None).unwrap();
    assert_eq!(cmp.len(), 2);
    for c in &cmp {
        assert!(c.roll_reduction() > 50.0, "{c:?}");
        assert!(c.rate_reduction() > 30.0, "{c:?}");
    }
    assert!(dir.path().join("compare_arc_dlc80.png").exists());
    assert!(dir.path().join("compare_arc_step_steer_180.csv").exists());
}

#[test]
fn the_controller_senses_what_the_simulated_model_outputs() {
    // The ARC crate embeds its own copy of the generated Magic Formula model; at a
    // state of a real run its virtual sensor agrees with the simulation's outputs.
    let sc = jobs::scenario("step_steer_30", &set(&[("duration", "2.5")])).unwrap();
    let o = sim::run(&sc).unwrap();
    let i = o.trace.t.len() - 1;
    let p = symdyn_arc::vehicle::Params::from_array(o.params[..].try_into().unwrap());
    let s = symdyn_arc::ArcController::sense(o.trace.t[i], &o.trace.x[i], &o.trace.u[i], &p);
    assert_eq!(s.a_y, o.trace.y[i][o.ix.a_y]);
    assert_eq!(s.phi, o.trace.x[i][o.ix.phi]);
    assert!(s.a_y > 1.0);
}

#[test]
fn a_sweep_writes_one_row_per_case() {
    let dir = tempfile::tempdir().unwrap();
    let sw: jobs::Sweep = "speed_kmh=30:60:3".parse().unwrap();
    assert_eq!(sw.values, vec![30.0, 45.0, 60.0]);
    let grid = symdyn::sweep::Grid::new(vec![sw.clone()]).unwrap();
    let (path, rows) = jobs::sweep(
        "step_steer_30",
        &grid,
        None,
        &set(&[("duration", "2")]),
        dir.path(),
        false,
        None,
    )
    .unwrap();
    assert_eq!(rows.len(), 3);
    // One case alone or four in one ensemble: the same rows but for the measured time.
    let alone = jobs::sweep(
        "step_steer_30",
        &grid,
        None,
        &set(&[("duration", "2")]),
        dir.path(),
        false,
        Some(1),
    )
    .unwrap()
    .1;
    let timed = |n: &str| matches!(n, "wall" | "real_time_factor");
    for (a, b) in alone.iter().zip(&rows) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        for (x, y) in a.iter().zip(b).filter(|(x, _)| !timed(x.name)) {
            assert_eq!(x.value.to_bits(), y.value.to_bits(), "{}", x.name);
        }
    }
    let e = jobs::sweep(
        "step_steer_30",
        &grid,
        None,
        &set(&[("duration", "2")]),
        dir.path(),
        false,
        Some(3),
    )
    .unwrap_err();
    assert!(e.contains("--lanes 3"), "{e}");
    let mut r = csv::Reader::from_path(&path).unwrap();
    let recs: Vec<_> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(recs.len(), 3);
    let speeds: Vec<f64> = recs.iter().map(|r| r[1].parse().unwrap()).collect();
    assert_eq!(speeds, sw.values);
    // Yaw-rate gain grows with speed below the characteristic speed.
    let yaw: Vec<f64> = rows
        .iter()
        .map(|r| {
            r.as_ref()
                .unwrap()
                .iter()
                .find(|m| m.name == "final_yaw_rate")
                .unwrap()
                .value
        })
        .collect();
    assert!(yaw[0] < yaw[1] && yaw[1] < yaw[2], "{yaw:?}");
    assert!("speed_kmh=1:2".parse::<jobs::Sweep>().is_err());
}
