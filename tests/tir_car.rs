//! The 14-DOF car on .tir tyres (`vehicle14_tir`, `vehicle14_tir52`): the forces in a run
//! are the tyre of the file evaluated on its own at the run's slips, loads, inclinations
//! and speeds (the wiring: ISO-W signs, mirroring by TYRESIDE, camber from the car); a
//! car with the mirrored tyre steered the other way is the mirror image; and the
//! scenario keys name what is wrong.

use std::path::{Path, PathBuf};

use symdyn::scenario;
use symdyn::sim::{self, Outcome};
use symdyn::tyre::{self, OperatingPoint};
use symdyn::vehicle::Variant;

fn tir(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/tyres")
        .join(name)
        .display()
        .to_string()
}

fn run(extra: &[(&str, String)]) -> Outcome {
    let mut set: Vec<(String, String)> = vec![
        ("duration".into(), "3.0".into()),
        ("params.camber_f".into(), "-0.02".into()),
        ("params.camber_r".into(), "-0.01".into()),
        ("params.camber_roll_f".into(), "0.6".into()),
        ("params.camber_roll_r".into(), "0.3".into()),
    ];
    set.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
    let sc = scenario::load("step_steer_30", &set).unwrap();
    sim::run(&sc).unwrap()
}

fn param(o: &Outcome, name: &str) -> f64 {
    let v = symdyn::vehicle::Vehicle::new(o.scenario.variant);
    let i = v.info.param_names.iter().position(|n| *n == name).unwrap();
    o.params[i]
}

#[test]
fn the_cars_tyre_forces_are_the_files_tyre_at_the_runs_operating_points() {
    for (file, variant) in [
        (
            "mfeval-examples/MagicFormula61_Parameters.tir",
            Variant::Tir,
        ),
        ("chrono/pactest.tir", Variant::Tir52),
    ] {
        let o = run(&[("tyres.front", tir(file)), ("tyres.rear", tir(file))]);
        assert_eq!(
            o.scenario.variant, variant,
            "[tyres] picks the variant of the file"
        );
        let t = tyre::load(Path::new(&tir(file))).unwrap();
        let ix = o.ix;
        let side = [1.0, -1.0, 1.0, -1.0];
        let p = t.eval_params(param(&o, "mu"));
        let (a, tf, tr) = (param(&o, "a"), param(&o, "t_f"), param(&o, "t_r"));
        let (cam, roll) = (
            [param(&o, "camber_f"), param(&o, "camber_r")],
            [param(&o, "camber_roll_f"), param(&o, "camber_roll_r")],
        );
        let mut checked = 0;
        for k in (0..o.trace.t.len()).step_by(7) {
            let (x, u, y) = (&o.trace.x[k], &o.trace.u[k], &o.trace.y[k]);
            let delta = u[ix.delta_sw] / param(&o, "i_s");
            let (vx, vy, r) = (x[ix.v_x], x[ix.v_y], x[ix.r]);
            let speeds = [
                (vx - 0.5 * tf * r) * delta.cos() + (vy + a * r) * delta.sin(),
                (vx + 0.5 * tf * r) * delta.cos() + (vy + a * r) * delta.sin(),
                vx - 0.5 * tr * r,
                vx + 0.5 * tr * r,
            ];
            for c in 0..4 {
                let axle = c / 2;
                // The file's tyre is measured on its TYRESIDE; the other side mirrors it.
                let m = side[c] * t.get("TYRESIDE");
                let gamma_iso = -side[c] * cam[axle] + roll[axle] * x[ix.phi];
                let pt = OperatingPoint {
                    fz: y[ix.f_z[c]],
                    kappa: y[ix.kappa[c]],
                    alpha: -y[ix.alpha[c]] * m,
                    gamma: gamma_iso * m,
                    vx: speeds[c],
                    p: t.get("INFLPRES"),
                };
                let f = t.eval(&p, &pt);
                let close = |got: f64, want: f64, what: &str| {
                    assert!(
                        (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                        "{file} corner {c} at t = {}: {what} {got} against the tyre's {want}",
                        o.trace.t[k]
                    );
                };
                close(y[ix.f_x[c]], f[0], "F_x");
                close(y[ix.f_y[c]], f[1] * m, "F_y");
                close(y[ix.m_z[c]], f[2] * m, "M_z");
                checked += 1;
            }
        }
        assert!(checked > 100);
        // The car turns left and the tyres carry it: forces of the right sign and size.
        let last = o.trace.y.last().unwrap();
        assert!(last[ix.a_y] > 2.0, "a_y = {}", last[ix.a_y]);
    }
}

/// The tyre of the MF 6.1 file has asymmetric shifts (PHY1, PVY1, ...) and is measured on
/// the right, so the left wheels carry its mirror image and the car is symmetric: steered
/// right it is the exact mirror image of itself steered left. (Without the mirroring the
/// asymmetric tyre would pull to one side, and the two runs would differ.) The same
/// numbers declared as measured on the left are the mirror-image tyre: another car.
#[test]
fn a_tyre_mirrored_by_its_side_makes_a_symmetric_car() {
    let file = tir("mfeval-examples/MagicFormula61_Parameters.tir");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("TYRESIDE                 =    'RIGHT'"));
    // Removed when the test ends, passed or not.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let left: PathBuf = dir.join("left.tir");
    std::fs::write(
        &left,
        text.replace(
            "TYRESIDE                 =    'RIGHT'",
            "TYRESIDE                 =    'LEFT'",
        ),
    )
    .unwrap();
    let left = left.display().to_string();
    let a = run(&[("tyres.front", file.clone()), ("tyres.rear", file.clone())]);
    let b = run(&[
        ("tyres.front", file.clone()),
        ("tyres.rear", file),
        ("steer.angle_deg", "-30.0".into()),
    ]);
    let relabelled = run(&[("tyres.front", left.clone()), ("tyres.rear", left)]);
    let ix = a.ix;
    let peak = a.trace.x.iter().map(|x| x[ix.r].abs()).fold(0.0, f64::max);
    assert!(peak > 0.1, "the car turns: peak yaw rate {peak}");
    let mut differs = 0.0_f64;
    for (xa, (xb, xl)) in a
        .trace
        .x
        .iter()
        .zip(b.trace.x.iter().zip(&relabelled.trace.x))
    {
        for (i, sign) in [
            (ix.v_x, 1.0),
            (ix.v_y, -1.0),
            (ix.r, -1.0),
            (ix.phi, -1.0),
            (ix.y, -1.0),
            (ix.theta, 1.0),
        ] {
            let scale = a.trace.x.iter().map(|x| x[i].abs()).fold(1e-9, f64::max);
            assert!(
                (xa[i] - sign * xb[i]).abs() <= 1e-9 * scale,
                "state {i}: {} against the mirror's {}",
                xa[i],
                sign * xb[i]
            );
            differs = differs.max((xa[i] - xl[i]).abs() / scale);
        }
    }
    assert!(
        differs > 1e-4,
        "the side a tyre was measured on matters: {differs}"
    );
}

#[test]
fn tyre_keys_are_checked_with_the_key_in_the_message() {
    let f = tir("mfeval-examples/PacejkaBook_Defaults.tir");
    let bad = tir("mfeval-examples/Model_Unstable.tir");
    let cases: Vec<(Vec<(String, String)>, &str)> = vec![
        (vec![("tyres.front".into(), bad)], "tyres.front"),
        (
            vec![("tyres.rear".into(), "no/such.tir".into())],
            "tyres.rear",
        ),
        (
            vec![
                ("tyres.front".into(), f.clone()),
                ("variant".into(), "\"dugoff\"".into()),
            ],
            "takes no tyre files",
        ),
        (
            vec![
                ("tyres.front".into(), f.clone()),
                ("tyres.rear".into(), tir("chrono/pactest.tir")),
            ],
            "same Magic Formula family",
        ),
        (
            vec![
                ("tyres.front".into(), tir("chrono/pactest.tir")),
                ("variant".into(), "\"tir\"".into()),
            ],
            "tir52",
        ),
        (vec![("tyres.middle".into(), f)], "middle"),
    ];
    for (set, want) in cases {
        let e = scenario::load("step_steer_30", &set)
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{e} should contain {want}");
    }
}

#[test]
fn without_files_the_tir_car_runs_on_its_default_tyre() {
    // The set's defaults are PacejkaBook_Defaults.tir: the file gives the same run.
    let f = tir("mfeval-examples/PacejkaBook_Defaults.tir");
    let a = run(&[("variant", "\"tir\"".into())]);
    let b = run(&[("tyres.front", f.clone()), ("tyres.rear", f)]);
    assert_eq!(a.trace.x, b.trace.x);
}

/// One MF 5.2/PAC2002 file on one axle would run the other axle's MF 6.1 defaults
/// through the 5.2 equations: refused, naming the axle without a file.
#[test]
fn one_mf52_file_on_one_axle_is_refused_naming_the_other() {
    let f = tir("chrono/pactest.tir");
    for (given, missing) in [("tyres.front", "tyres.rear"), ("tyres.rear", "tyres.front")] {
        let set = vec![
            (given.to_string(), f.clone()),
            ("variant".to_string(), "\"tir52\"".to_string()),
        ];
        let e = scenario::load("step_steer_30", &set)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("key `{missing}`")) && e.contains("MF 5.2/PAC2002"),
            "{e}"
        );
    }
    // One MF 6.1 file on one axle is fine: the other keeps the variant's MF 6.1 tyre.
    let set = vec![(
        "tyres.front".to_string(),
        tir("mfeval-examples/MagicFormula61_Parameters.tir"),
    )];
    scenario::load("step_steer_30", &set).unwrap();
}

/// An override of a tyre coefficient passes the checks a file's value passes: PKY1 > 0
/// (the car left the course by 62 m) or FZMAX = 0 is refused at the key.
#[test]
fn tyre_coefficient_overrides_pass_the_files_checks() {
    let f = tir("mfeval-examples/PacejkaBook_Defaults.tir");
    for (key, value, want) in [
        ("params.tyre_f_PKY1", "15", "must be negative"),
        ("params.tyre_r_FZMAX", "0", "FZMAX"),
        ("params.tyre_f_LMUY", "0", "no lateral friction"),
        ("params.tyre_r_ALPMAX", "-0.1", "contain zero slip"),
    ] {
        let set = vec![
            ("tyres.front".to_string(), f.clone()),
            ("tyres.rear".to_string(), f.clone()),
            (key.to_string(), value.to_string()),
        ];
        let e = scenario::load("dlc80", &set).unwrap_err().to_string();
        assert!(
            e.contains(&format!("key `{key}`")) && e.contains(want),
            "{key}: {e}"
        );
        // Without files, on the variant's default tyre, too.
        let set = vec![
            ("variant".to_string(), "\"tir\"".to_string()),
            (key.to_string(), value.to_string()),
        ];
        let e = scenario::load("dlc80", &set).unwrap_err().to_string();
        assert!(e.contains(&format!("key `{key}`")), "{key}: {e}");
    }
}

/// The reader's warnings reach the run: in the outcome, its summary, and (the CLI) stderr.
#[test]
fn tir_warnings_reach_the_runs_summary() {
    let text = std::fs::read_to_string(tir("mfeval-examples/MagicFormula61_Parameters.tir"))
        .unwrap()
        .replace("\nQSY1 ", "\nQSY01 ");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("misspelt.tir");
    std::fs::write(&p, text).unwrap();
    let p = p.display().to_string();
    let o = run(&[("tyres.front", p.clone()), ("tyres.rear", p.clone())]);
    let want = format!("tyres.front ({p}): QSY01: unknown key, did you mean QSY1?");
    assert!(
        o.warnings.iter().any(|w| w.starts_with(&want)),
        "{:?}",
        o.warnings
    );
    assert!(o.summary().contains(&format!("warning: {want}")));
    let clean = run(&[(
        "tyres.front",
        tir("mfeval-examples/MagicFormula61_Parameters.tir"),
    )]);
    assert!(clean.warnings.is_empty(), "{:?}", clean.warnings);
}
