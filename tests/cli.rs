//! The command line: exit codes, messages, the `--stats` format, the default job.

mod common;

use std::process::Command;

fn symdyn() -> Command {
    Command::new(env!("CARGO_BIN_EXE_symdyn"))
}

#[test]
fn check_accepts_every_shipped_spec() {
    // Every `*.model` of model-spec/ (libraries too), and the test library.
    let mut specs = common::specs(&common::root().join("model-spec"));
    assert!(specs.len() >= 20, "{specs:?}");
    specs.push(common::root().join("tests/specs/lib/helpers.model"));
    // One `symdyn check` per spec, all started at once (the machine's cores share them).
    let children: Vec<(String, std::process::Child)> = specs
        .iter()
        .map(|spec| {
            let child = symdyn()
                .arg("check")
                .arg(spec)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap();
            (spec.display().to_string(), child)
        })
        .collect();
    for (spec, child) in children {
        let o = child.wait_with_output().unwrap();
        assert!(
            o.status.success(),
            "{spec}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(String::from_utf8_lossy(&o.stdout).contains("ok"), "{spec}");
    }
}

#[test]
fn check_reports_errors_with_place_and_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("bad.model");
    std::fs::write(&spec, "model m {\n    state x = 0.0;\n    der x = y;\n}\n").unwrap();
    let o = symdyn()
        .current_dir(dir.path())
        .arg("check")
        .arg("bad.model")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.model:3:13: unknown name `y`"), "{err}");
    let o = symdyn()
        .arg("check")
        .arg(dir.path().join("missing.model"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read"));
}

#[test]
fn codegen_writes_a_file_and_prints_stats_lines() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("qc.rs");
    let o = symdyn()
        .args(["codegen", "--stats", "-o"])
        .arg(&out)
        .arg(common::root().join("model-spec/quarter_car.model"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for art in [
        "rhs",
        "jacobian",
        "jacobian_sparse",
        "input_jacobian",
        "outputs",
        "rhs_and_jacobian",
    ] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&format!("{art} parsed=")))
            .unwrap_or_else(|| panic!("no line for {art} in\n{stdout}"));
        let nums: Vec<u64> = line
            .split_whitespace()
            .skip(1)
            .map(|kv| kv.split('=').nth(1).unwrap().parse().unwrap())
            .collect();
        assert_eq!(nums.len(), 3, "{line}");
        assert!(nums[1] <= nums[0], "folding never adds work: {line}");
        // Saturation's guarantee is per artifact: the Jacobian-only functions are the
        // Jacobian part of the fused artifact, whose sharing with the rhs may cost them
        // a little (quarter_car: 25 folded, 27 egg, while the fused 42 became 37).
        if !art.starts_with("jacobian") {
            assert!(nums[2] <= nums[1], "egg never adds work: {line}");
        }
    }
    let code = std::fs::read_to_string(&out).unwrap();
    assert!(code.contains("pub fn rhs_and_jacobian("));
    // The line count of every function, and in all.
    let lines = stdout
        .lines()
        .find(|l| l.starts_with("generated lines: "))
        .unwrap_or_else(|| panic!("no line count in\n{stdout}"));
    assert!(
        lines.contains(&format!("{} in all", code.lines().count())) && lines.contains("rhs "),
        "{lines}"
    );
    // A subset: the dense Jacobian brings the sparse one it scatters, nothing else.
    let o = symdyn()
        .args(["codegen", "--only", "jacobian,outputs"])
        .arg(common::root().join("model-spec/quarter_car.model"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sub = String::from_utf8_lossy(&o.stdout);
    let fns: Vec<&str> = sub
        .lines()
        .filter_map(|l| l.strip_prefix("pub fn "))
        .map(|l| l.split('(').next().unwrap())
        .collect();
    assert_eq!(fns, ["jacobian", "jacobian_sparse", "outputs"]);
    assert!(sub.contains("pub mod state") && sub.contains("pub struct Params"));
    let o = symdyn()
        .args(["codegen", "--only", "rhs,jacobain"])
        .arg(common::root().join("model-spec/quarter_car.model"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown function `jacobain`"));
    // The same spec gives the same bytes, with egg on and with it off.
    for extra in [&[][..], &["--no-egg"][..]] {
        let run = || {
            symdyn()
                .arg("codegen")
                .args(extra)
                .arg(common::root().join("model-spec/quarter_car.model"))
                .output()
                .unwrap()
                .stdout
        };
        assert_eq!(run(), run());
    }
    let o = symdyn()
        .arg("codegen")
        .arg(common::root().join("tests/specs/lib/helpers.model"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no `model`"));
}

#[test]
fn default_job_is_the_80_kmh_lane_change_with_csv_plots_and_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let o = symdyn().current_dir(dir.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.starts_with("dlc80:"), "{stdout}");
    assert!(stdout.contains("vehicle14_magic_formula"), "{stdout}");
    for key in [
        "peak_yaw_rate",
        "peak_a_y",
        "peak_roll",
        "final_speed",
        "gate side lane",
        "real_time_factor",
    ] {
        assert!(stdout.contains(key), "{key} in {stdout}");
    }
    for f in ["out/dlc80.csv", "out/dlc80.png", "out/dlc80_path.png"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    let mut r = csv::Reader::from_path(dir.path().join("out/dlc80.csv")).unwrap();
    let headers = r.headers().unwrap().clone();
    assert_eq!(&headers[0], "t [s]");
    assert_eq!(&headers[1], "v_x [m/s]");
    let rows: Vec<csv::StringRecord> = r.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 1601, "8 s at 5 ms");
    for row in &rows {
        assert_eq!(row.len(), headers.len());
        assert!(row.iter().all(|v| v.parse::<f64>().unwrap().is_finite()));
    }
}

#[test]
fn bump_job_writes_the_quarter_car_csv() {
    let dir = tempfile::tempdir().unwrap();
    let o = symdyn()
        .current_dir(dir.path())
        .arg("bump")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("peak body displacement"), "{stdout}");
    let mut r = csv::Reader::from_path(dir.path().join("out/quarter_car.csv")).unwrap();
    let headers = r.headers().unwrap().clone();
    assert_eq!(&headers[1], "z_s [m]");
    assert_eq!(r.records().count(), 3001);
}

#[test]
fn simulate_and_sweep_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let o = symdyn()
        .current_dir(dir.path())
        .args([
            "simulate",
            "step_steer_30",
            "--variant",
            "dugoff",
            "--set",
            "duration=2",
            "--no-plots",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("vehicle14_dugoff"));
    assert!(dir.path().join("out/step_steer_30.csv").exists());
    let o = symdyn()
        .current_dir(dir.path())
        .args(["simulate", "step_steer_30", "--set", "steer.angel_deg=3"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("angel_deg") && err.contains("angle_deg"),
        "{err}"
    );
    let o = symdyn()
        .current_dir(dir.path())
        .args([
            "sweep",
            "step_steer_30",
            "--param",
            "speed_kmh=40:60:2",
            "--set",
            "duration=1.5",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r =
        csv::Reader::from_path(dir.path().join("out/step_steer_30_sweep_speed_kmh.csv")).unwrap();
    assert_eq!(r.records().count(), 2);
    let o = symdyn().arg("scenarios").output().unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    for n in symdyn::scenario::names() {
        assert!(s.contains(n), "{n}");
    }
}

/// Van der Pol (mu = 1) has a smooth limit cycle: RK4 at 0.01 s resolves it (quiet), at
/// 0.5 s its estimated local error passes the monitor's threshold: a warning that names
/// the state and the time, and the run still succeeds.
#[test]
fn run_warns_when_a_fixed_step_is_too_large() {
    let run = |dt: &str| {
        symdyn()
            .args([
                "run",
                "van_der_pol",
                "--integrator",
                "rk4",
                "--dt",
                dt,
                "--t-end",
                "20",
            ])
            .output()
            .unwrap()
    };
    let fine = run("0.01");
    assert!(fine.status.success());
    let out = String::from_utf8_lossy(&fine.stdout);
    assert!(out.contains("largest estimated local error"), "{out}");
    assert!(
        fine.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&fine.stderr)
    );
    let coarse = run("0.5");
    assert!(coarse.status.success());
    let err = String::from_utf8_lossy(&coarse.stderr);
    assert!(
        err.starts_with("warning: estimated local error")
            && err.contains("in state `")
            && err.contains("at t = ")
            && err.contains("--dt"),
        "{err}"
    );
}

#[test]
fn run_prints_the_final_state_and_rejects_unknown_names() {
    let o = symdyn()
        .args([
            "run",
            "robertson",
            "--integrator",
            "radau5",
            "--t-end",
            "1e11",
            "--atol",
            "1e-14",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    let y3: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix("y3 = "))
        .expect("a y3 line")
        .parse()
        .unwrap();
    // Test Set for IVP Solvers (Bari): y3(1e11) = 0.9999999791665050.
    assert!((y3 - 0.999_999_979_166_505).abs() < 1e-10, "{out}");
    assert!(out.contains("steps "), "{out}");
    for (args, needle) in [
        (
            &["run", "robertson", "--t-end", "1", "--integrator", "rk5"][..],
            "valid: euler, rk4",
        ),
        (
            &["run", "nope", "--t-end", "1"][..],
            "unknown model `nope`; valid:",
        ),
        (
            &["run", "quarter_car", "--t-end", "1", "--set", "m_z=3"][..],
            "unknown parameter `m_z`; valid: m_s",
        ),
        (
            &["run", "quarter_car", "--t-end", "1", "--integrator", "rk4"][..],
            "give --dt",
        ),
        (
            &["run", "quarter_car", "--t-end", "1", "--x0", "z_s"][..],
            "expected NAME=VALUE",
        ),
        (
            &["run", "quarter_car", "--t-end", "1", "--set", "m_s=0"][..],
            "parameter `m_s` = 0 is outside its bounds (0, inf)",
        ),
        (
            &["simulate", "dlc80", "--set", "mu=2.5", "--no-plots"][..],
            "key `params.mu`: parameter `mu` = 2.5 is outside its bounds (0, 2]",
        ),
    ] {
        let o = symdyn().args(args).output().unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let o = symdyn().arg("models").output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("quarter_car") && out.contains("hires"),
        "{out}"
    );
}

#[test]
fn the_readme_c_example_compiles_strictly_and_matches_rust() {
    let dir = tempfile::tempdir().unwrap();
    let o = symdyn()
        .args(["codegen", "--lang", "c", "-o"])
        .arg(dir.path().join("quarter_car.h"))
        .arg(common::root().join("model-spec/quarter_car.model"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let header = std::fs::read_to_string(dir.path().join("quarter_car.h")).unwrap();
    let includes: Vec<&str> = header
        .lines()
        .filter(|l| l.starts_with("#include"))
        .collect();
    assert_eq!(includes, ["#include <math.h>"]);
    let readme = std::fs::read_to_string(common::root().join("README.md")).unwrap();
    let example = readme
        .split("```c\n")
        .nth(1)
        .and_then(|s| s.split("```").next())
        .expect("a C example in the README");
    std::fs::write(dir.path().join("main.c"), example).unwrap();
    let exe = dir.path().join("main");
    let cc = Command::new("gcc")
        .args([
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-o",
        ])
        .arg(&exe)
        .arg(dir.path().join("main.c"))
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    assert!(run.status.success());
    let c: f64 = String::from_utf8_lossy(&run.stdout).trim().parse().unwrap();
    use symdyn::models::quarter_car as qc;
    let mut dx = [0.0; qc::N_STATES];
    qc::rhs(
        0.0,
        &[0.0; qc::N_STATES],
        &[0.01],
        &qc::Params::default(),
        &mut dx,
    );
    let r = dx[qc::state::dz_u];
    assert!((c - r).abs() <= 1e-13 * r.abs(), "C {c} vs Rust {r}");
    assert!(r > 0.0, "a road step pushes the wheel up: {r}");
}

#[test]
fn tyre_prints_a_file_evaluates_a_grid_and_draws_its_curves() {
    let dir = std::env::temp_dir().join(format!("symdyn-cli-tyre-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/tyres/mfeval-examples/MagicFormula61_Parameters.tir"
    );
    let grid = dir.join("grid.csv");
    std::fs::write(
        &grid,
        "fz_rel,kappa,alpha,gamma,vx\n1.0,0.0,-0.05,0.0,20.0\n0.5,0.1,0.0,0.01,20.0\n",
    )
    .unwrap();
    let out = dir.join("out.csv");
    let o = symdyn()
        .args(["tyre", tir, "--grid"])
        .arg(&grid)
        .arg("-o")
        .arg(&out)
        .arg("--plot")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("MF 6.1 (FITTYP 61)") && text.contains("FNOMIN 6752 N"),
        "{text}"
    );
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("Fx,Fy,Mz,Mx,My,"));
    assert_eq!(lines.count(), 2, "one row per grid row");
    for f in ["fy_alpha.png", "mz_alpha.png", "fx_kappa.png", "fy_fx.png"] {
        assert!(dir.join(f).metadata().unwrap().len() > 1000, "{f}");
    }
    // A grid without a required column, and a bad cell, are errors naming them.
    std::fs::write(&grid, "fz_rel,kappa,alpha\n1,0,0\n").unwrap();
    let o = symdyn()
        .args(["tyre", tir, "--grid"])
        .arg(&grid)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no column `gamma`"));
    std::fs::write(&grid, "fz_rel,kappa,alpha,gamma\n1,0,x,0\n").unwrap();
    let o = symdyn()
        .args(["tyre", tir, "--grid"])
        .arg(&grid)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("row 1, column `alpha`"));
}

#[test]
fn replay_and_fit_write_their_files_and_name_bad_windows() {
    let dir = tempfile::tempdir().unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/fits/stanford-250lm.toml");
    let out = dir.path().join("r.csv");
    let o = symdyn()
        .args([
            "replay", config, "--window", "336:346", "--set", "I_z=1200", "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("| window1 | 336:346 |") && text.contains("| s_bend_2 |"),
        "{text}"
    );
    let csv = std::fs::read_to_string(&out).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(header, "t_s,window,ay_filt_mps2,beta_rad,yaw_rate_radps");
    assert_eq!(csv.lines().count(), 1 + 1001);
    assert!(dir.path().join("r_window1.png").exists() && dir.path().join("r.html").exists());

    let fit_dir = dir.path().join("fit");
    let o = symdyn()
        .args([
            "fit",
            config,
            "--fit-window",
            "336:346",
            "--validate-window",
            "438:448",
            "-o",
        ])
        .arg(&fit_dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fit_dir.join("fit.json")).unwrap()).unwrap();
    for key in [
        "params",
        "sigma",
        "correlation",
        "fit",
        "validation",
        "iterations",
    ] {
        assert!(json.get(key).is_some(), "fit.json lacks `{key}`");
    }
    assert_eq!(json["params"].as_object().unwrap().len(), 18);
    assert!(json["fit"]["yaw_rate_radps"].as_f64().unwrap() > 0.0);
    assert!(fit_dir.join("fit.html").exists());

    let o = symdyn()
        .args(["fit", config, "--fit-window", "100:120"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--fit-window: window `100:120`: outside the data"),
        "{err}"
    );
}
