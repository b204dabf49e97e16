//! FMI 2.0 export (`symdyn fmu`): every model of model-spec/ exported and validated by
//! fmpy, ME (fmpy's CVODE) and CS (symdyn's integrator in fmi2DoStep) runs against
//! `symdyn run`, directional derivatives against finite differences
//! (`crates/fmi/tests/check_fmus.py`).
//!
//! fmpy comes from `$SYMDYN_PYTHON` (default `python3`). Without it the fmpy test skips
//! with a message, unless `SYMDYN_REQUIRE_FMPY=1` (set by `.ci/run`), which makes a
//! missing fmpy a failure.

use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use symdyn::fmi::export::{export, Kind, Options};
use symdyn::models::MODELS;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn symdyn() -> Command {
    Command::new(env!("CARGO_BIN_EXE_symdyn"))
}

/// The Python with fmpy, or why there is none.
fn python() -> Result<String, String> {
    let py = std::env::var("SYMDYN_PYTHON").unwrap_or_else(|_| "python3".into());
    match Command::new(&py)
        .args(["-c", "import fmpy, numpy"])
        .output()
    {
        Ok(o) if o.status.success() => Ok(py),
        Ok(o) => Err(format!(
            "{py} has no fmpy ({})",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        )),
        Err(e) => Err(format!("cannot run {py}: {e}")),
    }
}

/// The final state that `symdyn run` prints (`name = value` lines).
fn symdyn_run(args: &[&str]) -> BTreeMap<String, f64> {
    let out = symdyn()
        .arg("run")
        .args(args)
        .output()
        .expect("symdyn runs");
    assert!(
        out.status.success(),
        "symdyn run {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| {
            let (k, v) = l.split_once(" = ")?;
            Some((k.trim().to_string(), v.trim().parse().ok()?))
        })
        .collect()
}

fn entries(fmu: &Path) -> Vec<String> {
    let f = std::fs::File::open(fmu).expect("the FMU exists");
    let z = zip::ZipArchive::new(f).expect("an FMU is a zip");
    z.file_names()
        .map(|n| n.expect("a UTF-8 name").to_string())
        .collect()
}

fn description(fmu: &Path) -> String {
    let f = std::fs::File::open(fmu).expect("the FMU exists");
    let mut z = zip::ZipArchive::new(f).expect("an FMU is a zip");
    let mut s = String::new();
    z.by_name("modelDescription.xml")
        .expect("modelDescription.xml at the root")
        .read_to_string(&mut s)
        .expect("UTF-8");
    s
}

#[test]
fn the_archive_has_the_description_at_its_root_and_the_library_under_binaries() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = symdyn()
        .args(["fmu", "quarter_car", "-o"])
        .arg(dir.path())
        .output()
        .expect("symdyn runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fmu = dir.path().join("quarter_car.fmu");
    let mut names = entries(&fmu);
    names.sort();
    let (platform, suffix) = symdyn::fmi::export::platform().expect("a platform FMI names");
    assert_eq!(
        names,
        [
            format!("binaries/{platform}/quarter_car.{suffix}"),
            "modelDescription.xml".to_string()
        ]
    );
    assert!(names
        .iter()
        .all(|n| !n.starts_with("./") && !n.contains('\\')));
    let xml = description(&fmu);
    for needle in [
        r#"fmiVersion="2.0""#,
        r#"<ModelExchange modelIdentifier="quarter_car""#,
        r#"<CoSimulation modelIdentifier="quarter_car""#,
        r#"providesDirectionalDerivative="true""#,
        // k_s: a parameter with its unit's type, start and the spec's bounds.
        r#"<Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>"#,
        r#"name="der(z_s)""#,
    ] {
        assert!(xml.contains(needle), "{needle} not in\n{xml}");
    }
    // The same export twice is the same GUID; another CS method is another one.
    let guid = |xml: &str| {
        let at = xml.find("guid=\"").expect("a guid") + 6;
        xml[at..at + 38].to_string()
    };
    let again = symdyn()
        .args([
            "fmu",
            "quarter_car",
            "--kind",
            "cs",
            "--cs-method",
            "rk4",
            "--cs-step",
            "1e-3",
            "-o",
        ])
        .arg(dir.path().join("rk4"))
        .output()
        .expect("symdyn runs");
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let rk4 = description(&dir.path().join("rk4").join("quarter_car.fmu"));
    assert_ne!(guid(&xml), guid(&rk4));
    assert!(!rk4.contains("<ModelExchange"));
}

#[test]
fn bad_requests_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (args, says) in [
        (vec!["fmu", "quarter_cra"], "did you mean `quarter_car`?"),
        (
            vec!["fmu", "quarter_car", "--cs-method", "rk4"],
            "--cs-method rk4 takes a fixed step: give --cs-step H",
        ),
        (
            vec!["fmu", "quarter_car", "--cs-step=-1"],
            "--cs-step -1 is not a positive number",
        ),
        (
            vec!["fmu", "model-spec/tyres/dugoff.model"],
            "holds no `model`",
        ),
    ] {
        let out = symdyn()
            .args(&args)
            .arg("-o")
            .arg(dir.path())
            .current_dir(root())
            .output()
            .expect("symdyn runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    // Nothing was written.
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
}

#[test]
fn every_model_passes_fmpy_and_agrees_with_symdyn_run() {
    let py = match python() {
        Ok(p) => p,
        Err(why) => {
            assert!(
                std::env::var_os("SYMDYN_REQUIRE_FMPY").is_none(),
                "SYMDYN_REQUIRE_FMPY is set but {why}"
            );
            eprintln!("skipped: {why} (pip install fmpy, or set SYMDYN_PYTHON)");
            return;
        }
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let opts = Options {
        kind: Kind::Both,
        // Unoptimised: the release builds of the runtime and the six libraries took
        // 100 s of CI; the runs below take a few seconds either way.
        optimised: false,
        ..Options::new(dir.path().to_path_buf())
    };
    // fmpy validates every model's description (it reads no binary). The shared
    // library is built for the models that fmpy runs below and for one of each shape the
    // interface code handles otherwise: no parameters (hires), a table (engine_map), a
    // few hundred parameters (mf_tyre_eval). The interface is one generic file over the
    // model's sizes, and symdyn-models compiles every model's generated code, so the
    // other 19 builds (about 110 s of CI in release, the .tir cars 40 s each) would
    // check nothing new.
    const BUILT: &[&str] = &[
        "quarter_car",
        "robertson",
        "vehicle14_magic_formula",
        "hires",
        "engine_map",
        "mf_tyre_eval",
    ];
    let (built, described): (Vec<_>, Vec<_>) = MODELS.iter().partition(|m| BUILT.contains(&m.name));
    assert_eq!(
        built.len(),
        BUILT.len(),
        "a model of BUILT is not in MODELS"
    );
    // Two exports at a time: one compiles its spec while the other's cargo runs (cargo's
    // lock on the shared target folder keeps the builds themselves one at a time).
    let exported = symdyn::codegen::build::par_map(&built, |m: &&symdyn::models::ModelInfo| {
        let e = export(&root().join("model-spec").join(m.spec), &opts)
            .unwrap_or_else(|e| panic!("{}: {e}", m.name));
        eprintln!(
            "{}: {:.0} kB, {:.1} s ({:.1} s cargo)",
            m.name,
            e.bytes as f64 / 1e3,
            e.total_seconds,
            e.build_seconds
        );
        (m.name, e.path)
    });
    let mut fmus: BTreeMap<&str, PathBuf> = exported.into_iter().collect();
    for m in described {
        let model = symdyn::codegen::compile_file(
            &root().join("model-spec").join(m.spec),
            &symdyn::codegen::CompileOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{}: {e}", m.name))
        .model
        .expect("a model");
        let xml = symdyn::fmi::export::model_description(&model, Kind::Both, "{described-only}");
        let path = dir.path().join(format!("{}.fmu", m.name));
        let mut z = zip::ZipWriter::new(std::fs::File::create(&path).expect("fmu file"));
        z.start_file(
            "modelDescription.xml",
            zip::write::SimpleFileOptions::default(),
        )
        .expect("zip entry");
        std::io::Write::write_all(&mut z, xml.as_bytes()).expect("zip written");
        z.finish().expect("zip finished");
        fmus.insert(m.name, path);
    }
    let path = |name: &str| fmus[name].display().to_string();

    // Reference runs: radau5 at tight tolerances. Final states compared relative to the
    // larger of the value and `floor`, the scale a state moves on in the run (a velocity
    // that has settled to 2e-4 m/s after a transient of 0.3 m/s is not measured
    // relative to 2e-4: fmpy's CVODE takes no absolute tolerance).
    let v = 20.0;
    let omega = v / 0.285;
    let car_start: BTreeMap<String, f64> = [("v_x", v)]
        .into_iter()
        .map(|(k, x)| (k.to_string(), x))
        .chain(["fl", "fr", "rl", "rr"].map(|w| (format!("omega_{w}"), omega)))
        .collect();
    let car_x0: Vec<String> = car_start.iter().map(|(k, x)| format!("{k}={x}")).collect();
    let mut car_args = vec![
        "vehicle14_magic_formula",
        "--t-end",
        "2",
        "--rtol",
        "1e-10",
        "--atol",
        "1e-12",
        "--input",
        "delta_sw=0.6",
    ];
    for a in &car_x0 {
        car_args.extend(["--x0", a]);
    }
    let runs = serde_json::json!([
        {
            "name": "quarter_car (road step 5 cm)",
            "fmu": path("quarter_car"), "t_end": 2.0, "rtol": 1e-10, "tolerance": 1e-5,
            "inputs": {"z_r": 0.05}, "start": {}, "floor": 1e-2,
            "reference": symdyn_run(&["quarter_car", "--t-end", "2", "--rtol", "1e-11", "--atol", "1e-13", "--input", "z_r=0.05"]),
        },
        {
            "name": "robertson (stiff, 40 s)",
            "fmu": path("robertson"), "t_end": 40.0, "rtol": 1e-10, "tolerance": 1e-5,
            "inputs": {}, "start": {}, "floor": 1e-12,
            "reference": symdyn_run(&["robertson", "--t-end", "40", "--rtol", "1e-11", "--atol", "1e-16"]),
        },
        {
            "name": "vehicle14_magic_formula (20 m/s, steering 0.6 rad, 2 s)",
            "fmu": path("vehicle14_magic_formula"), "t_end": 2.0, "rtol": 1e-10, "tolerance": 1e-5,
            "inputs": {"delta_sw": 0.6}, "start": car_start, "floor": 1e-2,
            "reference": symdyn_run(&car_args),
        },
    ]);
    let jacobians = serde_json::json!([
        {"fmu": path("quarter_car"), "start": {"z_s": 0.01, "dz_s": 0.2}, "inputs": {"z_r": 0.03}, "tolerance": 1e-6},
        {"fmu": path("robertson"), "start": {"y1": 0.7, "y2": 1e-5, "y3": 0.3}, "inputs": {}, "tolerance": 1e-6},
        {"fmu": path("vehicle14_magic_formula"), "start": car_start, "inputs": {"delta_sw": 0.6, "T_d_rl": 300.0}, "tolerance": 1e-5},
    ]);
    let plan = serde_json::json!({
        "validate": fmus.values().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "runs": runs,
        "jacobians": jacobians,
    });
    let plan_file = dir.path().join("plan.json");
    std::fs::write(&plan_file, plan.to_string()).expect("plan written");
    let out = Command::new(&py)
        .arg(root().join("crates/fmi/tests/check_fmus.py"))
        .arg(&plan_file)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}");
    assert!(
        out.status.success(),
        "check_fmus.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains(&format!("\"validated\": {}", MODELS.len())));
}
