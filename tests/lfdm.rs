//! The UW-SBEL cars written as specs against their authors' numbers: every column of
//! their output file (made by building their C++, `assets/lfdm/README.md`) within 1e-4
//! of that signal's range over the run, on four of their manoeuvres, with their
//! half-implicit Euler at 1 ms.

use std::path::Path;

use symdyn::lfdm::{self, Scenario};

const MANOEUVRES: [&str; 4] = ["iso_dl_10", "acc3", "st3_right", "long_sine5"];

fn scenario(file: &str, manoeuvre: &str) -> Scenario {
    let mut sc = Scenario::load(Path::new(file)).unwrap();
    sc.inputs = format!("assets/lfdm/inputs/{manoeuvre}.txt");
    sc.name = format!("{}_{manoeuvre}", sc.name);
    sc
}

/// The worst column: `(name, max |ours - theirs| / range, range)`.
fn worst(trace: &lfdm::Trace, reference: &str) -> (String, f64, f64) {
    let theirs = lfdm::read_lfdm(Path::new(reference)).unwrap();
    let a = trace.agreement(&theirs).unwrap();
    let w = a
        .iter()
        .max_by(|x, y| x.relative.total_cmp(&y.relative))
        .expect("columns");
    (w.column.to_string(), w.relative, w.range)
}

fn agree(file: &str, suffix: &str) {
    let mut report = String::new();
    let mut bad = false;
    for m in MANOEUVRES {
        let sc = scenario(file, m);
        let trace = lfdm::run(&sc).unwrap();
        let (c, rel, range) = worst(&trace, &format!("assets/lfdm/reference/{m}_{suffix}.csv"));
        report.push_str(&format!(
            "{m}: worst column `{c}` at {rel:.2e} of its range {range:.4}\n"
        ));
        bad |= rel > 1e-4;
    }
    assert!(!bad, "{file}:\n{report}");
    println!("{file}:\n{report}");
}

#[test]
fn sedan18_tmeasy_nr_gives_their_numbers() {
    agree("scenarios/lfdm/sedan18.toml", "sedanNr18Hi");
}

#[test]
fn hmmwv18_tmeasy_gives_their_numbers() {
    agree("scenarios/lfdm/hmmwv18.toml", "hmmwv18Hi");
}

#[test]
fn sedan24_tmeasy_nr_gives_their_numbers() {
    agree("scenarios/lfdm/sedan24.toml", "sedanNr24Hi");
}

#[test]
fn hmmwv24_tmeasy_gives_their_numbers() {
    agree("scenarios/lfdm/hmmwv24.toml", "hmmwv24Hi");
}

#[test]
fn our_trace_in_their_format_reads_back() {
    let sc = scenario("scenarios/lfdm/sedan18.toml", "acc3");
    let trace = lfdm::run(&sc).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let files = trace.write(dir.path()).unwrap();
    let theirs = lfdm::read_lfdm(&files[1]).unwrap();
    let head = std::fs::read_to_string(&files[1]).unwrap();
    assert!(head.starts_with("time x y vx vy ax ay roll yaw roll_rate yaw_rate wlf wrf wlr wrr sp_tor current_gear engine_omega \n0 0 0"));
    let vx = trace.column("vx").unwrap();
    for (a, b) in theirs["vx"].iter().zip(&vx).skip(1) {
        assert!((a - b).abs() <= 5e-6 * b.abs().max(1e-3), "{a} vs {b}");
    }
}

#[test]
fn their_parameter_sets_load_by_name() {
    for car in ["sedan18", "hmmwv18", "sedan24", "hmmwv24"] {
        let base = scenario(&format!("scenarios/lfdm/{car}.toml"), "acc3");
        let mut with = base.clone();
        with.params_file = Some(format!("assets/lfdm/params/{car}.json"));
        // The spec's defaults are their files: the runs agree to the bit.
        let (a, b) = (lfdm::run(&base).unwrap(), lfdm::run(&with).unwrap());
        assert_eq!(a.rows, b.rows, "{car}");
    }
}

#[test]
fn parameter_files_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let mut sc = scenario("scenarios/lfdm/sedan18.toml", "acc3");
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    // A heavier car accelerates less.
    sc.params_file = Some(write("heavy.toml", "[veh]\nm = 2500.0\n"));
    let heavy = lfdm::run(&sc).unwrap();
    let base = lfdm::run(&scenario("scenarios/lfdm/sedan18.toml", "acc3")).unwrap();
    let vx = |t: &lfdm::Trace| *t.column("vx").unwrap().last().unwrap();
    assert!(
        vx(&heavy) < vx(&base) - 0.1,
        "{} vs {}",
        vx(&heavy),
        vx(&base)
    );
    sc.params_file = Some(write("typo.toml", "[veh]\nmm = 2500.0\n"));
    let e = lfdm::run(&sc).unwrap_err().0;
    assert!(
        e.contains("no parameter `veh_mm`") && e.contains("did you mean `veh_m`?"),
        "{e}"
    );
    sc.params_file = Some(write("neg.json", r#"{"veh": {"m": -1.0}}"#));
    let e = lfdm::run(&sc).unwrap_err().0;
    assert!(e.contains("veh_m"), "{e}");
    sc.params_file = None;
    sc.params.insert("tyre_rdyn_pn".into(), 2.0);
    let e = lfdm::run(&sc).unwrap_err().0;
    assert!(e.contains("tyre_rdyn_pn"), "{e}");
}

#[test]
fn bad_scenarios_name_the_key_or_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let mut sc = scenario("scenarios/lfdm/sedan18.toml", "acc3");
    let inputs = dir.path().join("bad.txt");
    std::fs::write(&inputs, "0 0 0 0\n0.5 0 x 0\n").unwrap();
    sc.inputs = inputs.display().to_string();
    let e = lfdm::run(&sc).unwrap_err().0;
    assert!(e.contains("bad.txt:2") && e.contains("throttle"), "{e}");
    std::fs::write(&inputs, "0 0 0 0\n0 0 1 0\n").unwrap();
    let e = lfdm::run(&sc).unwrap_err().0;
    assert!(
        e.contains("bad.txt:2") && e.contains("does not increase"),
        "{e}"
    );
    let toml = dir.path().join("s.toml");
    let text = std::fs::read_to_string("scenarios/lfdm/sedan18.toml").unwrap();
    std::fs::write(&toml, text.replace("dt = 0.001", "dt = -1.0")).unwrap();
    let e = Scenario::load(&toml).unwrap_err().0;
    assert!(e.contains("integrator.dt"), "{e}");
    std::fs::write(&toml, text.replace("[gearbox]", "[gearbox]\nspeed = 1")).unwrap();
    let e = Scenario::load(&toml).unwrap_err().0;
    assert!(e.contains("speed"), "{e}");
    std::fs::write(&toml, text.replace("semi-implicit-euler", "semi-euler")).unwrap();
    let e = Scenario::load(&toml).unwrap_err().0;
    assert!(e.contains("unknown integrator `semi-euler`"), "{e}");
}

/// What the 1 ms scheme costs in accuracy: the same sampled system (inputs, gear and the
/// lagged quantities held over each 1 ms sample) integrated by Radau IIA at rtol 1e-10.
#[test]
fn half_implicit_euler_against_radau5() {
    let mut sc = scenario("scenarios/lfdm/sedan18.toml", "iso_dl_10");
    sc.duration = Some(5.0);
    let sie = lfdm::run(&sc).unwrap();
    sc.integrator.method = symdyn::runtime::Method::Radau5;
    sc.integrator.rtol = Some(1e-10);
    sc.integrator.atol = Some(1e-10);
    let radau = lfdm::run(&sc).unwrap();
    let (a, b) = (sie.column("vy").unwrap(), radau.column("vy").unwrap());
    let range = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let err = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    // First order at 1 ms: visible, and small against the signal.
    assert!(err > 1e-6 * range && err < 0.05 * range, "{err} of {range}");
}

#[test]
fn the_cars_sweep_like_the_14_dof_scenarios() {
    use symdyn::scenario::Overrides;
    use symdyn::sweep::{run_case, Grid};
    let grid = Grid::new(vec!["veh_m=1400:2000:3".parse().unwrap()]).unwrap();
    let base = Overrides {
        variant: None,
        integrator: None,
        dt: None,
        set: vec![("inputs".into(), "\"assets/lfdm/inputs/acc3.txt\"".into())],
        arc: None,
        estimator: None,
        driver: None,
        model: None,
    };
    let vx: Vec<f64> = (0..grid.len())
        .map(|i| {
            let ms = run_case("scenarios/lfdm/sedan18.toml", &base, &grid, i).unwrap();
            ms.iter().find(|m| m.name == "vx_end").unwrap().value
        })
        .collect();
    // The same throttle moves a heavier car less.
    assert!(vx[0] > vx[1] && vx[1] > vx[2], "{vx:?}");
    // The one-case run of the sweep is the scenario's run.
    let mut sc = scenario("scenarios/lfdm/sedan18.toml", "acc3");
    sc.params.insert("veh_m".into(), 1700.0);
    let t = lfdm::run(&sc).unwrap();
    assert_eq!(*t.column("vx").unwrap().last().unwrap(), vx[1]);
    let bad = Grid::new(vec!["veh_mm=1:2:2".parse().unwrap()]).unwrap();
    let e = symdyn::sweep::check("scenarios/lfdm/sedan18.toml", &base, &bad).unwrap_err();
    assert!(e.contains("did you mean `veh_m`?"), "{e}");
}

#[test]
fn the_report_puts_their_numbers_beside_ours() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_symdyn"))
            .arg("report")
            .args(args)
            .arg("-o")
            .arg(dir.path())
            .output()
            .unwrap()
    };
    let out = run(&[
        "scenarios/lfdm/sedan18.toml",
        "--reference",
        "assets/lfdm/reference/iso_dl_10_sedanNr18Hi.csv",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(dir.path().join("sedan18.html")).unwrap();
    // A row per column of theirs, each within the bound; theirs overlaid on the plots.
    let rows = html.matches("<td class=\"num pass\">").count();
    assert_eq!(rows, lfdm::COLUMNS_18.len(), "every column passes");
    assert!(!html.contains("num fail"));
    assert!(html.contains("(UW-SBEL)") && html.contains("<svg"));
    assert!(!html.contains("<script"), "the page has no script");

    // Another manoeuvre's file: a different length, named; nothing written.
    let out = run(&[
        "scenarios/lfdm/sedan18.toml",
        "--set",
        "name=other",
        "--reference",
        "assets/lfdm/reference/acc3_sedanNr18Hi.csv",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("acc3_sedanNr18Hi.csv") && err.contains("rows"),
        "{err}"
    );
    assert!(!dir.path().join("other.html").exists());
    // Their files are for their cars only.
    let out = run(&[
        "dlc80",
        "--reference",
        "assets/lfdm/reference/acc3_sedanNr18Hi.csv",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("UW-SBEL"), "{err}");
}

/// A non-finite cell in either trace is a disagreement naming the row: a NaN row is not
/// dropped from the largest difference, and an all-NaN column does not "agree".
#[test]
fn non_finite_cells_are_disagreements_naming_the_row() {
    let sc = scenario("scenarios/lfdm/sedan18.toml", "acc3");
    let trace = lfdm::run(&sc).unwrap();
    let reference = "assets/lfdm/reference/acc3_sedanNr18Hi.csv";
    let clean = lfdm::read_lfdm(Path::new(reference)).unwrap();
    let base = trace.agreement(&clean).unwrap();
    assert!(base
        .iter()
        .all(|a| a.non_finite.is_none() && a.relative <= 1e-4));
    let find = |a: &[lfdm::Agreement], c: &str| a.iter().find(|x| x.column == c).cloned().unwrap();
    // One NaN row of theirs.
    let mut theirs = clean.clone();
    theirs.get_mut("vx").unwrap()[40] = f64::NAN;
    let a = find(&trace.agreement(&theirs).unwrap(), "vx");
    assert_eq!(a.non_finite, Some((40, "theirs")));
    assert_eq!(a.relative, f64::INFINITY);
    // A whole column of NaN.
    let mut theirs = clean.clone();
    theirs.get_mut("yaw_rate").unwrap().fill(f64::NAN);
    let a = find(&trace.agreement(&theirs).unwrap(), "yaw_rate");
    assert_eq!(a.non_finite, Some((1, "theirs")));
    assert!(a.relative > 1e-4);
    // Ours.
    let mut ours = trace.clone();
    let k = ours.columns.iter().position(|c| *c == "vy").unwrap();
    ours.rows[7][k] = f64::INFINITY;
    let a = find(&ours.agreement(&clean).unwrap(), "vy");
    assert_eq!(a.non_finite, Some((7, "symdyn")));
}
