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

/// A spec of the user's own, of a size no registry model has: three decoupled decays.
const DECAY: &str = "model decay3 {\n    param k1 = 0.5 in (0, inf);\n    param k2 = 1.5 in (0, inf);\n    input g;\n    state a = 1.0;\n    state b = 2.0;\n    state c = 0.0;\n    der a = -k1 * a;\n    der b = -k2 * b;\n    der c = g;\n    output s = a + b + c;\n}\n";

#[test]
fn run_and_linearize_take_a_spec_file_of_the_users_own() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = tmp.path().join("decay3.model");
    std::fs::write(&spec, DECAY).unwrap();
    let o = symdyn()
        .arg("run")
        .arg(&spec)
        .args([
            "--integrator",
            "dopri5",
            "--rtol",
            "1e-10",
            "--atol",
            "1e-12",
        ])
        .args(["--t-end", "2", "--input", "g=0.25", "--set", "k2=1.0"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let value = |name: &str| -> f64 {
        out.lines()
            .find_map(|l| l.strip_prefix(&format!("{name} = ")))
            .unwrap_or_else(|| panic!("{out}"))
            .parse()
            .unwrap()
    };
    // Closed form: a e^{-k1 t}, b e^{-k2 t}, g t.
    assert!((value("a") - (-1.0f64).exp()).abs() < 1e-9, "{out}");
    assert!((value("b") - 2.0 * (-2.0f64).exp()).abs() < 1e-9, "{out}");
    assert!((value("c") - 0.5).abs() < 1e-12, "{out}");
    let o = symdyn()
        .arg("linearize")
        .arg(&spec)
        .args(["--format", "json"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        j["A"],
        serde_json::json!([[-0.5, 0.0, 0.0], [0.0, -1.5, 0.0], [0.0, 0.0, 0.0]])
    );
    assert_eq!(j["B"], serde_json::json!([[0.0], [0.0], [1.0]]));
    assert_eq!(j["C"], serde_json::json!([[1.0, 1.0, 1.0]]));
    // The discrete map of one Euler step: A_d = I + hA, B_d = hB.
    let o = symdyn()
        .arg("linearize")
        .arg(&spec)
        .args(["--format", "json", "--dt", "0.5", "--method", "euler"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        j["Ad"],
        serde_json::json!([[0.75, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 1.0]])
    );
    assert_eq!(j["Bd"], serde_json::json!([[0.0], [0.0], [0.5]]));
}

#[test]
fn run_of_a_registry_spec_file_prints_what_run_of_its_name_does() {
    let spec = common::root().join("model-spec/testset/robertson.model");
    let run = |m: &std::ffi::OsStr| {
        let o = symdyn()
            .arg("run")
            .arg(m)
            .args(["--integrator", "radau5", "--t-end", "40"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // Everything but the wall time.
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| !l.starts_with("wall time"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(run(spec.as_os_str()), run("robertson".as_ref()));
}

#[path = "../codegen/tests/mutator/mod.rs"]
mod mutator;

/// The reliability fuzzer's mutated specs through `symdyn run FILE.model`: a run or a
/// located error (exit status 0 or 1), never a panic (101) or a signal.
#[test]
fn run_of_mutated_specs_is_a_result_or_an_error_never_a_crash() {
    use proptest::strategy::{Strategy, ValueTree};
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let texts: Vec<(String, String)> = [
        "damped_oscillator.model",
        "quarter_car.model",
        "vehicle/ride7.model",
        "testset/robertson.model",
    ]
    .iter()
    .map(|f| {
        let p = common::root().join("model-spec").join(f);
        (f.replace('/', "_"), std::fs::read_to_string(p).unwrap())
    })
    .collect();
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&0x0000_f00d_5eed_u64.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let strategy = (0..texts.len(), mutator::mutations());
    let tmp = tempfile::tempdir().unwrap();
    let mut errors = 0;
    for k in 0..12 {
        let (i, edits) = strategy.new_tree(&mut runner).expect("a case").current();
        let spec = tmp.path().join(format!("m{k}_{}", texts[i].0));
        std::fs::write(&spec, mutator::mutate(&texts[i].1, &edits)).unwrap();
        let o = symdyn()
            .arg("run")
            .arg(&spec)
            .args(["--integrator", "rk4", "--dt", "1e-3", "--t-end", "0.01"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        match o.status.code() {
            Some(0) => {}
            Some(1) => {
                errors += 1;
                assert!(!err.trim().is_empty() && !err.contains("panicked"), "{err}");
            }
            c => panic!("case {k}: exit {c:?}: {err}"),
        }
    }
    assert!(errors > 0, "the mutations broke no spec");
}

#[test]
fn sweep_with_the_spec_of_the_default_car_writes_the_same_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = common::root().join("model-spec/vehicle/vehicle14_magic_formula.model");
    let sweep = |out: &Path, extra: &[&std::ffi::OsStr]| {
        let o = symdyn()
            .args([
                "sweep",
                "dlc80",
                "--param",
                "speed_kmh=60:70:2",
                "--set",
                "duration=2",
                "--out",
            ])
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_dir(out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == "csv"))
            .unwrap();
        // Every column but the wall time.
        let text = std::fs::read_to_string(csv).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&i| !header[i].contains("wall") && !header[i].contains("real_time"))
            .collect();
        text.lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",")
            })
            .collect::<Vec<_>>()
    };
    let built = sweep(
        &tmp.path().join("built"),
        &["--lanes".as_ref(), "1".as_ref()],
    );
    let run = sweep(
        &tmp.path().join("run"),
        &["--model".as_ref(), spec.as_os_str()],
    );
    assert_eq!(built.len(), 3);
    assert_eq!(built, run);
}

/// `run FILE.model --watch`: a save runs it again and prints the changed final values
/// beside their last ones; a spec error prints its diagnostics and keeps watching.
#[test]
fn run_watch_reruns_on_every_save() {
    use std::io::{BufRead, BufReader};
    let tmp = tempfile::tempdir().unwrap();
    let spec = tmp.path().join("w.model");
    std::fs::write(&spec, DECAY).unwrap();
    let mut child = symdyn()
        .arg("run")
        .arg(&spec)
        .args(["--integrator", "dopri5", "--t-end", "1", "--watch"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let out = BufReader::new(child.stdout.take().unwrap());
    std::thread::spawn(move || {
        for l in out.lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    let until = |pred: &dyn Fn(&str) -> bool| -> Vec<String> {
        let mut seen = Vec::new();
        loop {
            let l = rx
                .recv_timeout(std::time::Duration::from_secs(60))
                .unwrap_or_else(|_| panic!("no line after {seen:?}"));
            let done = pred(&l);
            seen.push(l);
            if done {
                return seen;
            }
        }
    };
    until(&|l| l.starts_with("watching "));
    // The file's time stamp must move on: wait past a coarse clock.
    std::thread::sleep(std::time::Duration::from_millis(1100));
    std::fs::write(&spec, DECAY.replace("k1 = 0.5", "k1 = 0.25")).unwrap();
    let second = until(&|l| l.starts_with("watching "));
    let _ = child.kill();
    let _ = child.wait();
    let a = second.iter().find(|l| l.starts_with("a = ")).unwrap();
    assert!(a.contains(" -> "), "{second:?}");
    assert!(
        second.iter().any(|l| l == "c = 0.0"),
        "an unchanged value as it is: {second:?}"
    );
}
