//! Models compiled at run time in the commands: `simulate --model FILE.model` gives the
//! registry's run byte for byte, an edited default equals the same value set on the
//! registry model, and a bad spec or a model that is not the car is a located error that
//! writes nothing.

use crate::common;

use std::path::Path;
use std::process::Command;

fn symdyn() -> Command {
    Command::new(env!("CARGO_BIN_EXE_symdyn"))
}

/// `simulate dlc80` with `args`, into `out`; the CSV it wrote.
fn dlc80(out: &Path, args: &[&str]) -> Vec<u8> {
    let o = symdyn()
        .args(["simulate", "dlc80", "--no-plots", "--out"])
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(out.join("dlc80.csv")).unwrap()
}

#[test]
fn simulate_with_the_spec_of_the_default_car_writes_the_same_csv() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = common::root().join("model-spec/vehicle/vehicle14_magic_formula.model");
    let built = dlc80(&tmp.path().join("built"), &[]);
    let run = dlc80(
        &tmp.path().join("run"),
        &["--model", spec.to_str().unwrap()],
    );
    assert!(built.len() > 100_000, "{} bytes", built.len());
    assert!(built == run, "the CSVs differ");
}

/// Copies model-spec/ into `dir` (the variants find their body and tyres beside them).
fn copy_specs(dir: &Path) {
    fn copy(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let p = e.unwrap().path();
            let dest = to.join(p.file_name().unwrap());
            if p.is_dir() {
                copy(&p, &dest);
            } else {
                std::fs::copy(&p, &dest).unwrap();
            }
        }
    }
    copy(&common::root().join("model-spec"), dir);
}

#[test]
fn an_edited_default_in_a_copy_of_the_body_equals_the_value_set_on_the_built_car() {
    let tmp = tempfile::tempdir().unwrap();
    let specs = tmp.path().join("specs");
    copy_specs(&specs);
    let body = specs.join("vehicle/vehicle14.body");
    let text = std::fs::read_to_string(&body).unwrap();
    let edited = text.replace("param m_s = 1400.0 [kg]", "param m_s = 1550.0 [kg]");
    assert_ne!(edited, text, "the body declares m_s = 1400");
    std::fs::write(&body, edited).unwrap();
    let spec = specs.join("vehicle/vehicle14_magic_formula.model");
    let edited_run = dlc80(
        &tmp.path().join("edited"),
        &["--model", spec.to_str().unwrap()],
    );
    let set_run = dlc80(&tmp.path().join("set"), &["--set", "m_s=1550"]);
    let default_run = dlc80(&tmp.path().join("default"), &[]);
    assert!(edited_run == set_run, "the edited default and --set differ");
    assert!(edited_run != default_run, "the edit changed nothing");
}

#[test]
fn a_spec_error_is_located_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let specs = tmp.path().join("specs");
    copy_specs(&specs);
    let body = specs.join("vehicle/vehicle14.body");
    let text = std::fs::read_to_string(&body).unwrap();
    std::fs::write(
        &body,
        text.replace("let F_aero = 0.5 * rho", "let F_aero = 0.5 * rhoo"),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = symdyn()
        .args(["simulate", "dlc80", "--no-plots", "--out"])
        .arg(&out)
        .arg("--model")
        .arg(specs.join("vehicle/vehicle14_magic_formula.model"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("vehicle14.body:") && err.contains("rhoo"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn a_model_that_is_not_the_car_names_what_it_lacks() {
    let tmp = tempfile::tempdir().unwrap();
    let o = symdyn()
        .args(["simulate", "dlc80", "--no-plots", "--out"])
        .arg(tmp.path().join("out"))
        .arg("--model")
        .arg(common::root().join("model-spec/quarter_car.model"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("model `quarter_car`") && err.contains("vehicle14_magic_formula"),
        "{err}"
    );
}
