//! Runs symdyn codegen over every `*.model` in `model-spec/` (recursively) into
//! `OUT_DIR/models.rs`, in parallel, taking unchanged specs from a content-hash cache
//! (`OUT_DIR/cache`). A spec error fails the build with the rendered diagnostics.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use symdyn_codegen::build::{par_map, Cache};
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
    // One job per spec, on every core; an unchanged spec (and the files it uses) comes
    // from the cache in OUT_DIR instead of being compiled again.
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it"));
    let cache = Cache::new(&out_dir.join("cache")).expect("OUT_DIR is writable");
    let extra = format!("{math:?} f32={single} unoptimised={unoptimised}");
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
    }
    let results = par_map(&files, |f| {
        generate(f, &cache, &extra, &opts, &opts32, single, unoptimised)
    });
    let mut twins = String::new();
    let mut out = String::new();
    let mut plain = String::new();
    let mut names: BTreeMap<String, String> = BTreeMap::new();
    // The models with a no-egg twin (not the `NO_TWINS`).
    let mut plain_names: BTreeMap<String, String> = BTreeMap::new();
    let mut failed = false;
    for (f, r) in files.iter().zip(results) {
        let rel = f
            .strip_prefix(&spec_dir)
            .unwrap_or(f)
            .to_string_lossy()
            .replace('\\', "/");
        match r {
            Ok(None) => {}
            Ok(Some(g)) => {
                if let Some(prev) = names.get(&g.name) {
                    eprintln!(
                        "error: model `{}` is defined in both model-spec/{prev} and model-spec/{rel}: model names must be unique",
                        g.name
                    );
                    failed = true;
                    continue;
                }
                out.push_str(&g.module);
                out.push('\n');
                twins.push_str(&g.twin);
                plain.push_str(&g.plain);
                if !g.plain.is_empty() {
                    plain_names.insert(g.name.clone(), rel.clone());
                }
                names.insert(g.name, rel);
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
        let pj = if NO_TWINS.contains(&name.as_str()) {
            ", no_param_jacobians"
        } else {
            ""
        };
        out.push_str(&format!("    model_info!({name}, {rel:?}{pj}),\n"));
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
        for (name, rel) in &plain_names {
            out.push_str(&format!("        model_info!({name}, {rel:?}),\n"));
        }
        out.push_str("    ];\n}\n");
    }
    let dest = out_dir.join("models.rs");
    std::fs::write(&dest, out).expect("OUT_DIR is writable");
}

/// What one spec contributes: its model's name and modules (empty when not asked for).
#[derive(Default)]
struct Generated {
    name: String,
    module: String,
    twin: String,
    plain: String,
}

/// Models generated without f32 and no-egg twins and without parameter Jacobians (see
/// `generate`): each has hundreds of parameters (two tyre records), and their parameter
/// Jacobians alone would be a third of the crate's code.
const NO_TWINS: &[&str] = &["vehicle14_tir", "vehicle14_tir52", "mf_tyre_eval"];

/// Compiles one spec, or takes its output from the cache; `Ok(None)` for a library.
fn generate(
    f: &Path,
    cache: &Cache,
    extra: &str,
    opts: &EmitOptions,
    opts32: &EmitOptions,
    single: bool,
    unoptimised: bool,
) -> Result<Option<Generated>, String> {
    let key = cache.key(f, extra);
    if let Some(k) = &key {
        if let Some([module, twin, plain, name]) = cache
            .get_all(k, &["rs", "f32.rs", "plain.rs", "name"])
            .and_then(|v| <[String; 4]>::try_from(v).ok())
        {
            return Ok((!name.is_empty()).then_some(Generated {
                name,
                module,
                twin,
                plain,
            }));
        }
    }
    let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
    let copts = CompileOptions {
        no_param_jacobians: NO_TWINS.contains(&stem),
        ..Default::default()
    };
    let c = compile_file(f, &copts).map_err(|e| e.to_string())?;
    let g = c.model.map(|m| {
        let mut module = emit::module(&m, opts);
        module.push('\n');
        let mut twin = String::new();
        // The twins serve the tests and benches of the f32 and no-egg builds, which read
        // the small models and the four classic cars; the .tir models are each as big as
        // all of those together, and a copy of them would double the test build for
        // rows nobody reads.
        let twins = !NO_TWINS.contains(&m.name.as_str());
        let (single, unoptimised) = (single && twins, unoptimised && twins);
        if single {
            twin = emit::module(&m, opts32);
            twin.push('\n');
        }
        let mut plain = String::new();
        if unoptimised {
            let no_egg = CompileOptions {
                no_egg: true,
                ..Default::default()
            };
            if let Ok(Compiled { model: Some(p), .. }) = compile_file(f, &no_egg) {
                plain = emit::module(&p, opts);
                plain.push('\n');
            }
        }
        Generated {
            name: m.name.clone(),
            module,
            twin,
            plain,
        }
    });
    if let Some(k) = &key {
        let empty = Generated::default();
        let e = g.as_ref().unwrap_or(&empty);
        // Best effort: a cache that cannot be written only costs the next build time.
        // The name goes last: an entry is complete once it exists.
        let _ = cache.put_all(
            k,
            &[
                ("rs", &e.module),
                ("f32.rs", &e.twin),
                ("plain.rs", &e.plain),
                ("name", &e.name),
            ],
        );
    }
    Ok(g)
}
