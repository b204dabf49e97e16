//! Runs symdyn codegen over every `*.model` in `model-spec/` (recursively) into
//! `OUT_DIR/models.rs`. A spec error fails the build with the rendered diagnostics.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use symdyn_codegen::{compile_file, emit, CompileOptions, Compiled, EmitOptions, Float, Math};

fn walk(dir: &Path, files: &mut Vec<PathBuf>, dirs: &mut Vec<PathBuf>) {
    dirs.push(dir.to_path_buf());
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, files, dirs);
        } else if p.extension().is_some_and(|x| x == "model") {
            files.push(p);
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let root = manifest
        .join("..")
        .canonicalize()
        .expect("workspace root exists");
    // Diagnostics show paths relative to the workspace root.
    std::env::set_current_dir(&root).expect("workspace root is a directory");
    let spec_dir = root.join("model-spec");
    let (mut files, mut dirs) = (Vec::new(), Vec::new());
    walk(&spec_dir, &mut files, &mut dirs);
    files.sort();
    for d in &dirs {
        println!("cargo:rerun-if-changed={}", d.display());
    }
    let math = if std::env::var_os("CARGO_FEATURE_STD").is_some() {
        Math::Std
    } else {
        Math::Libm
    };
    let opts = EmitOptions {
        math,
        ..Default::default()
    };
    let unoptimised = std::env::var_os("CARGO_FEATURE_UNOPTIMISED").is_some();
    let single = std::env::var_os("CARGO_FEATURE_F32").is_some();
    let opts32 = EmitOptions {
        math,
        float: Float::F32,
        ..Default::default()
    };
    let mut twins = String::new();
    let mut out = String::new();
    let mut plain = String::new();
    let mut names: BTreeMap<String, String> = BTreeMap::new();
    let mut failed = false;
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
        let rel = f
            .strip_prefix(&spec_dir)
            .unwrap_or(f)
            .to_string_lossy()
            .replace('\\', "/");
        match compile_file(f, &CompileOptions::default()) {
            Ok(c) => {
                let Some(m) = c.model else { continue };
                if let Some(prev) = names.get(&m.name) {
                    eprintln!(
                        "error: model `{}` is defined in both model-spec/{prev} and model-spec/{rel}: model names must be unique",
                        m.name
                    );
                    failed = true;
                    continue;
                }
                out.push_str(&emit::module(&m, &opts));
                out.push('\n');
                if single {
                    twins.push_str(&emit::module(&m, &opts32));
                    twins.push('\n');
                }
                if unoptimised {
                    let no_egg = CompileOptions {
                        no_egg: true,
                        ..Default::default()
                    };
                    if let Ok(Compiled { model: Some(p), .. }) = compile_file(f, &no_egg) {
                        plain.push_str(&emit::module(&p, &opts));
                        plain.push('\n');
                    }
                }
                names.insert(m.name.clone(), rel);
            }
            Err(e) => {
                eprintln!("{e}");
                failed = true;
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
    out.push_str(
        "/// Every generated model, in name order.\npub static MODELS: &[ModelInfo] = &[\n",
    );
    for (name, rel) in &names {
        out.push_str(&format!("    model_info!({name}, {rel:?}),\n"));
    }
    out.push_str("];\n");
    out.push_str("/// Runs `v` on the model named `name`; `None` when there is none.\npub fn visit<V: ModelVisitor>(name: &str, v: V) -> Option<V::Output> {\n    match name {\n");
    for (k, name) in names.keys().enumerate() {
        out.push_str(&format!(
            "        {name:?} => Some(v.visit(typed_model!({name}, &MODELS[{k}]))),\n"
        ));
    }
    out.push_str("        _ => None,\n    }\n}\n");
    if single {
        out.push_str(
            "/// Every model again in single precision (`--float f32`): the same API in `f32`.\npub mod f32 {\n",
        );
        out.push_str(&twins);
        out.push_str("}\n");
    }
    if unoptimised {
        out.push_str(
            "/// The models generated without equality saturation (folding and CSE only).\npub mod unoptimised {\n    use super::*;\n",
        );
        out.push_str(&plain);
        out.push_str("    /// Every unoptimised model, in name order.\n    pub static MODELS: &[ModelInfo] = &[\n");
        for (name, rel) in &names {
            out.push_str(&format!("        model_info!({name}, {rel:?}),\n"));
        }
        out.push_str("    ];\n}\n");
    }
    let dest = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("models.rs");
    std::fs::write(&dest, out).expect("OUT_DIR is writable");
}
