//! Writes the C99 header of every model (double and float), a wrapper file per precision,
//! and the Rust bindings; compiles the wrappers with the strictest warnings as errors.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use symdyn_codegen::emit::{self, Lang};
use symdyn_codegen::{compile_file, CompileOptions, EmitOptions, Float, Model};

fn walk(dir: &Path, files: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, files);
        } else if p.extension().is_some_and(|x| x == "model") {
            files.push(p);
        }
    }
}

const FUNS: [&str; 8] = [
    "rhs",
    "jacobian",
    "jacobian_sparse",
    "input_jacobian",
    "outputs",
    "output_jacobian",
    "output_input_jacobian",
    "rhs_and_jacobian",
];

fn wrappers(m: &Model, ty: &str, suffix: &str, c: &mut String) {
    let name = &m.name;
    let fill: String = m
        .params
        .iter()
        .enumerate()
        .map(|(i, v)| format!("    p.{} = pa[{i}];\n", v.name))
        .collect();
    let fill = if m.params.is_empty() {
        "    p.unused_ = 0;\n    (void)pa;\n".to_string()
    } else {
        fill
    };
    let funs: &[&str] = if suffix.is_empty() { &FUNS } else { &FUNS[..1] };
    for f in funs {
        let (extra_params, extra_args) = if *f == "rhs_and_jacobian" {
            (format!("{ty} *o, {ty} *o2"), "o, o2")
        } else {
            (format!("{ty} *o"), "o")
        };
        let _ = writeln!(
            c,
            "void {name}{suffix}_w_{f}({ty} t, const {ty} *x, const {ty} *u, const {ty} *pa, {extra_params}) {{\n    {name}_params p;\n{fill}    {name}_{f}(t, x, u, &p, {extra_args});\n}}"
        );
    }
    if suffix.is_empty() {
        let _ = writeln!(
            c,
            "int {name}_w_validate(const {ty} *pa) {{\n    {name}_params p;\n{fill}    return {name}_params_validate(&p);\n}}"
        );
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let root = manifest.join("..").canonicalize().expect("workspace root");
    std::env::set_current_dir(&root).expect("workspace root is a directory");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it"));
    let mut files = Vec::new();
    walk(&root.join("model-spec"), &mut files);
    files.push(root.join("tests/specs/builtins.model"));
    files.sort();
    println!("cargo:rerun-if-changed=model-spec");
    println!("cargo:rerun-if-changed=tests/specs");
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
    }
    let (mut c64, mut c32, mut rs) = (String::new(), String::new(), String::new());
    let (mut table, mut table32, mut externs) = (String::new(), String::new(), String::new());
    for f in &files {
        let model = match compile_file(f, &CompileOptions::default()) {
            Ok(c) => c.model,
            Err(e) => panic!("{e}"),
        };
        let Some(m) = model else { continue };
        let name = m.name.clone();
        for (float, dir, c, ty, suffix) in [
            (Float::F64, "f64", &mut c64, "double", ""),
            (Float::F32, "f32", &mut c32, "float", "_f32"),
        ] {
            let opts = EmitOptions {
                float,
                ..Default::default()
            };
            let d = out.join(dir);
            std::fs::create_dir_all(&d).expect("OUT_DIR is writable");
            std::fs::write(
                d.join(format!("{name}.h")),
                emit::standalone_in(Lang::C, &m, &opts),
            )
            .expect("OUT_DIR is writable");
            let _ = writeln!(c, "#include \"{name}.h\"");
            wrappers(&m, ty, suffix, c);
        }
        for f in FUNS {
            let extra = if f == "rhs_and_jacobian" {
                ", o2: *mut f64"
            } else {
                ""
            };
            let _ = writeln!(
                externs,
                "    fn {name}_w_{f}(t: f64, x: *const f64, u: *const f64, p: *const f64, o: *mut f64{extra});"
            );
        }
        let _ = writeln!(externs, "    fn {name}_w_validate(p: *const f64) -> i32;");
        let _ = writeln!(
            externs,
            "    fn {name}_f32_w_rhs(t: f32, x: *const f32, u: *const f32, p: *const f32, o: *mut f32);"
        );
        let fields: String = FUNS
            .iter()
            .map(|f| format!("{f}: {name}_w_{f}, "))
            .collect();
        let _ = writeln!(
            table,
            "    CModel {{ name: {name:?}, {fields}validate: {name}_w_validate }},"
        );
        let _ = writeln!(
            table32,
            "    CModelF32 {{ name: {name:?}, rhs: {name}_f32_w_rhs }},"
        );
    }
    let _ = write!(
        rs,
        "extern \"C\" {{\n{externs}}}\n\n/// Every model's `double` header.\npub static C_MODELS: &[CModel] = &[\n{table}];\n\n/// Every model's `float` header.\npub static C_MODELS_F32: &[CModelF32] = &[\n{table32}];\n"
    );
    std::fs::write(out.join("bindings.rs"), rs).expect("OUT_DIR is writable");
    for (dir, text) in [("f64", &c64), ("f32", &c32)] {
        let file = out.join(format!("wrappers_{dir}.c"));
        std::fs::write(&file, text).expect("OUT_DIR is writable");
        cc::Build::new()
            .file(&file)
            .include(out.join(dir))
            .flag("-std=c99")
            .flag("-Wall")
            .flag("-Wextra")
            .flag("-Wpedantic")
            .warnings_into_errors(true)
            .opt_level(3)
            .compile(&format!("symdyn_c_{dir}"));
    }
}
