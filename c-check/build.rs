//! Writes the C99 header of every model (double and float), a wrapper file per model and
//! precision, and the Rust bindings; compiles the wrappers with the strictest warnings
//! as errors. Specs are compiled in parallel and both headers and objects are cached by
//! content in OUT_DIR, so an edit of one spec recompiles only its own files.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use std::hash::{Hash, Hasher};

use symdyn_codegen::build::{par_map, Cache};
use symdyn_codegen::emit::{self, Lang};
use symdyn_codegen::{compile_file, CompileOptions, EmitOptions, Float, Model};

fn walk(dir: &Path, files: &mut Vec<PathBuf>) {
    // An unreadable folder is this build's error: skipping it would drop its models from
    // the C check without a word.
    let rd = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("c-check: cannot read {}: {e}", dir.display()));
    for e in rd {
        let p = e
            .unwrap_or_else(|e| panic!("c-check: cannot read an entry of {}: {e}", dir.display()))
            .path();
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

/// The parameter Jacobians, which the tyre-record models leave out (as in
/// symdyn-models: hundreds of parameters each).
const PARAM_FUNS: [&str; 2] = ["param_jacobian", "output_param_jacobian"];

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
    let mut funs: Vec<&str> = if suffix.is_empty() {
        FUNS.to_vec()
    } else {
        FUNS[..1].to_vec()
    };
    if suffix.is_empty() && m.param_jacobians {
        funs.extend(PARAM_FUNS);
    }
    for f in funs {
        let (extra_params, extra_args) = if f == "rhs_and_jacobian" {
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
    // Every spec on every core, unchanged ones from the cache in OUT_DIR.
    let cache = Cache::new(&out.join("cache")).expect("OUT_DIR is writable");
    // The builtins spec once more, emitted in chunks of four statements (the layout of
    // big models), as `builtins_chunked`.
    let mut jobs: Vec<(PathBuf, Option<usize>)> = files.iter().map(|f| (f.clone(), None)).collect();
    jobs.push((root.join("tests/specs/builtins.model"), Some(4)));
    let models = par_map(&jobs, |(f, chunk)| headers(f, *chunk, &cache));
    let (mut rs, mut externs) = (String::new(), String::new());
    let (mut table, mut table32) = (String::new(), String::new());
    let mut units = Vec::new();
    for m in models.into_iter().flatten() {
        let name = &m.name;
        for (dir, header, wrapper) in [("f64", &m.h64, &m.w64), ("f32", &m.h32, &m.w32)] {
            let d = out.join(dir);
            std::fs::create_dir_all(&d).expect("OUT_DIR is writable");
            write_if_changed(&d.join(format!("{name}.h")), header);
            let c = d.join(format!("{name}_wrappers.c"));
            write_if_changed(&c, &format!("#include \"{name}.h\"\n{wrapper}"));
            units.push((dir, c, format!("{header}{wrapper}")));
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
        let mut pj = String::new();
        for f in PARAM_FUNS {
            if m.pj {
                let _ = writeln!(
                    externs,
                    "    fn {name}_w_{f}(t: f64, x: *const f64, u: *const f64, p: *const f64, o: *mut f64);"
                );
                let _ = write!(pj, "{f}: Some({name}_w_{f}), ");
            } else {
                let _ = write!(pj, "{f}: None, ");
            }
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
            "    CModel {{ name: {name:?}, {fields}{pj}validate: {name}_w_validate }},"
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
    // One translation unit per model and precision, each object cached by its text: an
    // edit of one spec recompiles its two files, not every model's.
    let objects = par_map(&units, |(dir, c, text)| object(&cache, &out, dir, c, text));
    for dir in ["f64", "f32"] {
        let objs: Vec<&PathBuf> = units
            .iter()
            .zip(&objects)
            .filter(|((d, _, _), _)| *d == dir)
            .map(|(_, o)| o)
            .collect();
        let mut b = cc::Build::new();
        b.objects(objs);
        b.compile(&format!("symdyn_c_{dir}"));
    }
}

/// A model's C headers and wrappers, double and float.
#[derive(Default)]
struct Headers {
    name: String,
    /// Whether the model has parameter Jacobians.
    pj: bool,
    h64: String,
    h32: String,
    w64: String,
    w32: String,
}

/// Compiles one spec into its headers and wrappers (or takes them from the cache);
/// `None` for a library file.
fn headers(f: &Path, chunk: Option<usize>, cache: &Cache) -> Option<Headers> {
    let key = cache.key(f, &format!("c{chunk:?}"));
    if let Some(k) = &key {
        if let Some([h64, h32, w64, w32, pj, name]) = cache
            .get_all(k, &["f64.h", "f32.h", "f64.c", "f32.c", "pj", "name"])
            .and_then(|v| <[String; 6]>::try_from(v).ok())
        {
            return (!name.is_empty()).then_some(Headers {
                name,
                pj: pj == "1",
                h64,
                h32,
                w64,
                w32,
            });
        }
    }
    let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
    let copts = CompileOptions {
        no_param_jacobians: stem.starts_with("vehicle14_tir") || stem == "mf_tyre_eval",
        ..Default::default()
    };
    let m = match compile_file(f, &copts) {
        Ok(c) => c.model,
        Err(e) => panic!("{e}"),
    };
    let h = m.map(|mut m| {
        if chunk.is_some() {
            m.name.push_str("_chunked");
        }
        let emit = |float| {
            let opts = EmitOptions {
                float,
                chunk,
                ..Default::default()
            };
            emit::standalone_in(Lang::C, &m, &opts)
        };
        let (mut w64, mut w32) = (String::new(), String::new());
        wrappers(&m, "double", "", &mut w64);
        wrappers(&m, "float", "_f32", &mut w32);
        Headers {
            name: m.name.clone(),
            pj: m.param_jacobians,
            h64: emit(Float::F64),
            h32: emit(Float::F32),
            w64,
            w32,
        }
    });
    if let Some(k) = &key {
        let none = Headers::default();
        let e = h.as_ref().unwrap_or(&none);
        // Best effort; the name goes last, so an entry is complete once it exists.
        let _ = cache.put_all(
            k,
            &[
                ("f64.h", &e.h64),
                ("f32.h", &e.h32),
                ("f64.c", &e.w64),
                ("f32.c", &e.w32),
                ("pj", if e.pj { "1" } else { "0" }),
                ("name", &e.name),
            ],
        );
    }
    h
}

/// Rewrites `path` only when its text changes (its time stamp then tells the truth).
fn write_if_changed(path: &Path, text: &str) {
    if std::fs::read_to_string(path).ok().as_deref() != Some(text) {
        std::fs::write(path, text).expect("OUT_DIR is writable");
    }
}

/// The strict-warnings build of the C files.
fn strict() -> cc::Build {
    let mut b = cc::Build::new();
    b.flag("-std=c99")
        .flag("-Wall")
        .flag("-Wextra")
        .flag("-Wpedantic")
        .warnings_into_errors(true)
        .opt_level(3);
    b
}

/// The object of `c` (whose header and wrappers are `text`): from the cache, or compiled
/// and cached.
fn object(cache: &Cache, out: &Path, dir: &str, c: &Path, text: &str) -> PathBuf {
    let mut b = strict();
    b.file(c).include(out.join(dir)).cargo_metadata(false);
    let compiler = b.get_compiler();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    text.hash(&mut h);
    format!("{:?} {:?}", compiler.path(), compiler.args()).hash(&mut h);
    let key = format!("{:016x}", h.finish());
    if let Some(o) = cache.get_file(&key, "o") {
        return o;
    }
    let built = b.compile_intermediates();
    let o = built.first().expect("one object per file");
    let bytes = std::fs::read(o).expect("the object was written");
    cache.put(&key, "o", &bytes).expect("OUT_DIR is writable");
    cache.get_file(&key, "o").expect("just stored")
}
