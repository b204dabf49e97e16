//! Writes vehicle14_magic_formula as CasADi SX (`symdyn codegen --lang casadi`), runs
//! `casadi_peer.py` to generate CasADi's C of it, and compiles that with -O3. Without
//! Python or casadi the crate builds without the peer (`cfg(casadi)` off) and says so.
//!
//! The interpreter is `$SYMDYN_PYTHON` if set, else `python3`; with
//! `SYMDYN_REQUIRE_CASADI` set (CI), a missing peer fails the build.

use std::path::PathBuf;
use std::process::Command;

use symdyn_codegen::emit::{standalone_in, Lang};
use symdyn_codegen::{compile_file, CompileOptions, EmitOptions, Function, Math};

/// The maths tiers the bench times beside the default (`symdyn-models`' own build: the
/// inline kernels with lane groups and the wide copy, std for the rest): file stem, maths
/// library, inline kernels, lane groups, wide copy.
const VARIANTS: [(&str, Math, bool, bool, bool); 8] = [
    ("std", Math::Std, false, false, true),
    ("std_lanes", Math::Std, false, true, true),
    ("std_inline", Math::Std, true, false, true),
    ("libm", Math::Libm, false, false, true),
    ("libm_lanes", Math::Libm, false, true, true),
    ("libm_inline", Math::Libm, true, false, true),
    ("libm_inline_lanes", Math::Libm, true, true, true),
    ("narrow", Math::Std, true, true, false),
];

/// The variants of the model as modules of `OUT_DIR/variants.rs` (`rhs` and
/// `rhs_and_jacobian_sparse` only; a standalone file's inner attribute moves onto its
/// module).
fn variants(model: &symdyn_codegen::Model, out: &std::path::Path) {
    let mut all = String::new();
    for (stem, math, inline, lanes, wide) in VARIANTS {
        let opts = EmitOptions {
            math,
            inline,
            lanes,
            wide,
            only: Some(vec![Function::Rhs, Function::RhsAndJacobianSparse]),
            ..Default::default()
        };
        let code = standalone_in(Lang::Rust, model, &opts);
        let code: String = code
            .lines()
            .filter(|l| !l.starts_with("#![") && !l.starts_with("//!"))
            .map(|l| format!("{l}\n"))
            .collect();
        let file = out.join(format!("mf_{stem}.rs"));
        std::fs::write(&file, code).expect("OUT_DIR is writable");
        all.push_str(&format!(
            "/// vehicle14_magic_formula with {stem}.\n#[allow(non_snake_case, unused_parens, clippy::all, dead_code)]\npub mod {stem} {{ include!({:?}); }}\n",
            file.display().to_string()
        ));
    }
    std::fs::write(out.join("variants.rs"), all).expect("OUT_DIR is writable");
}

/// Their C++ (`SYMDYN_LFDM_SRC`: the `wheeled_vehicle_models` folder of a copy of
/// uwsbel/low-fidelity-dynamic-models) with our C shim (`lfdm/shim.cpp`), compiled -O3
/// as their CMake Release build does; without a copy, `cfg(lfdm)` is off and the bench
/// says how to get one.
fn lfdm(manifest: &std::path::Path, out: &std::path::Path) {
    println!("cargo:rerun-if-env-changed=SYMDYN_LFDM_SRC");
    println!(
        "cargo:rerun-if-changed={}",
        manifest.join("lfdm/shim.cpp").display()
    );
    let src = std::env::var_os("SYMDYN_LFDM_SRC").map(PathBuf::from);
    let Some(src) = src.filter(|s| s.join("18dof/dof18.cpp").exists()) else {
        std::fs::write(out.join("lfdm_skip.txt"), "set SYMDYN_LFDM_SRC")
            .expect("OUT_DIR is writable");
        return;
    };
    let files = [
        "18dof/dof18.cpp",
        "18dof/dof18_halfImplicit.cpp",
        "24dof/dof24.cpp",
        "24dof/dof24_halfImplicit.cpp",
        "utils/utils.cpp",
    ];
    for f in files {
        println!("cargo:rerun-if-changed={}", src.join(f).display());
    }
    cc::Build::new()
        .cpp(true)
        .std("c++17")
        .opt_level(3)
        .warnings(false)
        .include(src.join("18dof"))
        .include(src.join("24dof"))
        .include(src.join("utils"))
        .include(src.join("third_party"))
        .files(files.iter().map(|f| src.join(f)))
        .file(manifest.join("lfdm/shim.cpp"))
        .compile("lfdm_peer");
    std::fs::write(out.join("lfdm_skip.txt"), "").expect("OUT_DIR is writable");
    std::fs::write(out.join("lfdm_src.txt"), src.display().to_string())
        .expect("OUT_DIR is writable");
    println!("cargo:rustc-cfg=lfdm");
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    lfdm(
        &manifest,
        &PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")),
    );
    let root = manifest.join("../..");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it"));
    let spec = root.join("model-spec/vehicle/vehicle14_magic_formula.model");
    let script = manifest.join("casadi_peer.py");
    println!(
        "cargo:rerun-if-changed={}",
        root.join("model-spec").display()
    );
    println!("cargo:rerun-if-changed={}", script.display());
    println!("cargo:rerun-if-env-changed=SYMDYN_PYTHON");
    println!("cargo:rerun-if-env-changed=SYMDYN_REQUIRE_CASADI");
    let model = compile_file(&spec, &CompileOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .model
        .expect("a model");
    variants(&model, &out);
    let sx = out.join("model_sx.py");
    std::fs::write(
        &sx,
        standalone_in(Lang::Casadi, &model, &EmitOptions::default()),
    )
    .expect("OUT_DIR is writable");
    let python = std::env::var("SYMDYN_PYTHON").unwrap_or_else(|_| "python3".into());
    let run = Command::new(&python)
        .arg(&script)
        .arg(&sx)
        .arg(&out)
        .output();
    let why = match &run {
        Err(e) => Some(format!("`{python}` does not run ({e})")),
        Ok(o) if !o.status.success() => Some(format!(
            "`{python} casadi_peer.py` failed (is casadi installed? `pip install casadi`): {}",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or_default()
        )),
        Ok(_) => None,
    };
    if let Some(why) = why {
        if std::env::var_os("SYMDYN_REQUIRE_CASADI").is_some() {
            panic!("SYMDYN_REQUIRE_CASADI is set, but there is no CasADi peer: {why}");
        }
        println!("cargo:warning=symdyn-peers: no CasADi peer: {why}");
        std::fs::write(out.join("skip.txt"), why).expect("OUT_DIR is writable");
        return;
    }
    std::fs::write(out.join("skip.txt"), "").expect("OUT_DIR is writable");
    cc::Build::new()
        .file(out.join("casadi_model.c"))
        .opt_level(3)
        .flag_if_supported("-Wno-unused-parameter")
        .warnings(false)
        .compile("casadi_model");
    println!("cargo:rustc-cfg=casadi");
}
