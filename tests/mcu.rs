//! The generated C on a microcontroller: the float (`--lang c --float f32`) headers of the
//! estimator's model and of the Magic Formula car, cross-compiled for a Cortex-M4F
//! (`arm-none-eabi-gcc -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2`) into a
//! bare-metal program (`tests/mcu/`: vector table, linker script, newlib with semihosting)
//! that QEMU's `mps2-an386` board runs. Every value of rhs, jacobian, input_jacobian,
//! outputs and output_jacobian at a cornering point equals the host's float build of the
//! same driver within 1e-5 of max(1, |value|) (the two differ only in the C library's
//! single-precision maths, newlib against glibc: measured, 6 of 1,833 values differ, by at
//! most 2.1e-6 of max(1, |v|)), and the host's rhs equals the f64 Rust model to 1e-4 of its scale.
//!
//! The cross tools come from Debian's `gcc-arm-none-eabi`, `libnewlib-arm-none-eabi` and
//! `qemu-system-arm`, which `.ci/run` installs. Without them the test says so and passes,
//! unless `SYMDYN_REQUIRE_MCU=1` (set by `.ci/run`) makes their absence a failure.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use symdyn::codegen::emit::{self, Lang};
use symdyn::codegen::{compile_file, CompileOptions, EmitOptions, Float};
use symdyn::models::ModelInfo;

const ARM_FLAGS: &[&str] = &[
    "-mcpu=cortex-m4",
    "-mthumb",
    "-mfpu=fpv4-sp-d16",
    "-mfloat-abi=hard",
    "-O2",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The cross tools, or which one is missing.
fn tools() -> Result<(), String> {
    for tool in ["arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm"] {
        let ok = Command::new(tool)
            .arg("--version")
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if !ok {
            return Err(format!(
                "no `{tool}` (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)"
            ));
        }
    }
    Ok(())
}

/// Runs `cmd` and returns its standard output, or panics with its standard error.
fn run(cmd: &mut Command, what: &str) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

/// `TAG INDEX HEX` lines into {tag: values}, checking the program reached its end.
fn parse(text: &str, what: &str) -> BTreeMap<String, Vec<f32>> {
    assert!(
        text.lines().any(|l| l.trim() == "end"),
        "{what}: the program did not finish:\n{text}"
    );
    let mut out: BTreeMap<String, Vec<f32>> = BTreeMap::new();
    for line in text.lines() {
        let parts: Vec<&str> = line.split_whitespace().collect();
        if let [tag, index, bits] = parts[..] {
            let v = out.entry(tag.to_string()).or_default();
            assert_eq!(index.parse::<usize>().ok(), Some(v.len()), "{what}: {line}");
            let bits = u32::from_str_radix(bits, 16).unwrap_or_else(|_| panic!("{what}: {line}"));
            v.push(f32::from_bits(bits));
        }
    }
    out
}

/// A C initialiser of floats (Rust prints the shortest text that reads back as the same f32).
fn c_floats(v: &[f64]) -> String {
    if v.is_empty() {
        return "0.0f".into();
    }
    v.iter()
        .map(|&x| format!("{:e}f", x as f32))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A cornering point of `info`: its X0 with the named states and inputs set.
fn point(info: &ModelInfo, x: &[(&str, f64)], u: &[(&str, f64)]) -> (Vec<f64>, Vec<f64>) {
    let mut xs = info.x0.to_vec();
    for (name, v) in x {
        let i = info.state_names.iter().position(|s| s == name);
        xs[i.unwrap_or_else(|| panic!("{}: no state {name}", info.name))] = *v;
    }
    let mut us = vec![0.0; info.input_names.len()];
    for (name, v) in u {
        let i = info.input_names.iter().position(|s| s == name);
        us[i.unwrap_or_else(|| panic!("{}: no input {name}", info.name))] = *v;
    }
    (xs, us)
}

/// Text, data and bss of an object or ELF file (`arm-none-eabi-size`, Berkeley format).
fn size(file: &Path) -> (u64, u64, u64) {
    let text = run(Command::new("arm-none-eabi-size").arg(file), "size");
    let row: Vec<u64> = text
        .lines()
        .nth(1)
        .expect("a size row")
        .split_whitespace()
        .take(3)
        .map(|s| s.parse().expect("a number"))
        .collect();
    (row[0], row[1], row[2])
}

/// The largest stack frame of the driver's eval functions (`-fstack-usage`), each of
/// which holds one generated function inlined.
fn stack(dir: &Path) -> u64 {
    let mut max = 0;
    for entry in std::fs::read_dir(dir).expect("the build directory") {
        let path = entry.expect("an entry").path();
        if path.extension().is_some_and(|e| e == "su") {
            for line in std::fs::read_to_string(&path).expect("a .su file").lines() {
                let cols: Vec<&str> = line.split('\t').collect();
                if cols.len() >= 2 && cols[0].contains("eval_") {
                    max = max.max(cols[1].parse().unwrap_or(0));
                }
            }
        }
    }
    max
}

/// Builds and runs one model on the host and on the emulated M4F; compares.
fn check(spec: &str, info: &ModelInfo, x: &[f64], u: &[f64]) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let dir = dir.path();
    let mcu = root().join("tests/mcu");
    let model = compile_file(&root().join(spec), &CompileOptions::default())
        .unwrap_or_else(|e| panic!("{spec}: {e}"))
        .model
        .expect("a model");
    let opts = EmitOptions {
        float: Float::F32,
        ..Default::default()
    };
    std::fs::write(
        dir.join("model.h"),
        emit::standalone_in(Lang::C, &model, &opts),
    )
    .expect("model.h");
    let (n, nu, ny) = (model.states.len(), model.inputs.len(), model.outputs.len());
    let point_h = format!(
        "#define MODEL {}\n#define N_X {n}\n#define N_U {nu}\n#define N_Y {ny}\n\
         static const float X[{}] = {{{}}};\nstatic const float U[{}] = {{{}}};\n",
        model.name,
        n.max(1),
        c_floats(x),
        nu.max(1),
        c_floats(u)
    );
    std::fs::write(dir.join("point.h"), point_h).expect("point.h");
    let driver = mcu.join("driver.c");

    let host = dir.join("host");
    run(
        Command::new("gcc")
            .args(["-std=c99", "-O2", "-I"])
            .arg(dir)
            .arg(&driver)
            .arg("-o")
            .arg(&host)
            .arg("-lm"),
        "gcc (host)",
    );
    let on_host = parse(&run(&mut Command::new(&host), "host program"), "host");

    let elf = dir.join("prog.elf");
    run(
        Command::new("arm-none-eabi-gcc")
            .current_dir(dir)
            .arg("-std=c99")
            .args(ARM_FLAGS)
            .args(["-fstack-usage", "-I"])
            .arg(dir)
            .args(["--specs=rdimon.specs", "-T"])
            .arg(mcu.join("cortex-m4f.ld"))
            .arg(mcu.join("startup.c"))
            .arg(&driver)
            .args(["-lm", "-o"])
            .arg(&elf),
        "arm-none-eabi-gcc",
    );
    // The model's own footprint: the driver's object alone (the generated functions are
    // `static inline`, so they are compiled into it), without newlib's printf.
    let obj = dir.join("driver.o");
    run(
        Command::new("arm-none-eabi-gcc")
            .arg("-std=c99")
            .args(ARM_FLAGS)
            .arg("-I")
            .arg(dir)
            .arg("-c")
            .arg(&driver)
            .arg("-o")
            .arg(&obj),
        "arm-none-eabi-gcc -c",
    );
    let on_mcu = parse(
        &run(
            Command::new("timeout")
                .args(["120", "qemu-system-arm", "-M", "mps2-an386", "-nographic"])
                .args(["-semihosting-config", "enable=on,target=native", "-kernel"])
                .arg(&elf),
            "qemu-system-arm -M mps2-an386",
        ),
        "Cortex-M4F",
    );

    let mut differ = 0;
    let mut total = 0;
    let mut worst = 0.0f64;
    for (tag, want) in &on_host {
        let got = &on_mcu[tag];
        assert_eq!(got.len(), want.len(), "{}: {tag}: lengths", model.name);
        for (k, (&a, &b)) in got.iter().zip(want).enumerate() {
            let (a, b) = (f64::from(a), f64::from(b));
            total += 1;
            if a.to_bits() != b.to_bits() {
                differ += 1;
                worst = worst.max((a - b).abs() / b.abs().max(1.0));
            }
            assert!(
                b.is_finite() && (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                "{}: {tag}[{k}]: Cortex-M4F {a} vs host {b}",
                model.name
            );
        }
    }
    // The float build against the f64 Rust model: the C is the model it claims to be.
    let p = info.param_defaults;
    let mut dx = vec![0.0; n];
    (info.rhs)(0.0, x, u, p, &mut dx).expect("shapes");
    let scale = dx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (k, (&c, &r)) in on_host["rhs"].iter().zip(&dx).enumerate() {
        assert!(
            (f64::from(c) - r).abs() <= 1e-4 * scale.max(1.0),
            "{}: rhs[{k}]: float C {c} vs f64 Rust {r}",
            model.name
        );
    }
    let (text, data, bss) = size(&elf);
    let (mtext, mdata, mbss) = size(&obj);
    eprintln!(
        "{}: Cortex-M4F = host float build for {} of {total} values (worst other: {worst:.1e} \
         of max(1, |v|)); model code {mtext} B flash, {} B static RAM, {} B stack at most; \
         whole program (with newlib's printf) {} B flash, {} B RAM",
        model.name,
        total - differ,
        mdata + mbss,
        stack(dir),
        text + data,
        data + bss,
    );
}

#[test]
fn generated_c_runs_on_an_emulated_cortex_m4f() {
    if let Err(why) = tools() {
        assert!(
            std::env::var_os("SYMDYN_REQUIRE_MCU").is_none(),
            "SYMDYN_REQUIRE_MCU is set and {why}"
        );
        eprintln!("skipped: {why}");
        return;
    }
    let planar = symdyn::models::find("planar3").expect("planar3");
    let (x, u) = point(
        planar,
        &[("v_x", 20.0), ("v_y", -0.3), ("r", 0.25)],
        &[("delta_sw", 0.8), ("a_x_m", 0.5)],
    );
    check("model-spec/estimator/planar3.model", planar, &x, &u);

    let car = symdyn::models::find("vehicle14_magic_formula").expect("the MF car");
    let v = 22.0;
    // Wheel speeds a little apart (slip on each corner) from the rolling speed v / R_e.
    let r_e = car
        .param_names
        .iter()
        .position(|n| *n == "R_e")
        .expect("R_e");
    let rolling = v / car.param_defaults[r_e];
    let (x, u) = point(
        car,
        &[
            ("v_x", v),
            ("v_y", -0.5),
            ("r", 0.35),
            ("theta", -0.01),
            ("phi", 0.02),
            ("dphi", 0.05),
            ("omega_fl", rolling),
            ("omega_fr", rolling * 1.01),
            ("omega_rl", rolling * 1.02),
            ("omega_rr", rolling * 1.03),
        ],
        &[("delta_sw", 1.2), ("T_d_rl", 150.0), ("T_d_rr", 150.0)],
    );
    check(
        "model-spec/vehicle/vehicle14_magic_formula.model",
        car,
        &x,
        &u,
    );
}
