//! A model from a spec file, compiled at run time (`symdyn-jit`), or from the registry
//! by name: one [`ModelInfo`] either way, so every command has one code path.

use std::path::{Path, PathBuf};

use symdyn_jit::{JitModel, JitOptions};
use symdyn_models::ModelInfo;

/// Whether a command's model argument names a spec file rather than a registry model.
pub fn is_spec_file(arg: &str) -> bool {
    arg.ends_with(".model") || arg.ends_with(".body")
}

/// Compiles the spec at `path` (with the parameter Jacobians when `param_jacobians`) and
/// returns its registry entry; the error is the spec's located diagnostics, as
/// `symdyn check` prints them.
pub fn load(path: &Path, param_jacobians: bool) -> Result<&'static ModelInfo, String> {
    let m = JitModel::compile(
        path,
        &JitOptions {
            param_jacobians,
            ..Default::default()
        },
    )
    .map_err(|e| e.to_string())?;
    m.info()
}

/// The model `arg` names: a spec file (ending in `.model`) compiled now, or a registry
/// model; an unknown name lists the registry's.
pub fn find(arg: &str, param_jacobians: bool) -> Result<&'static ModelInfo, String> {
    if is_spec_file(arg) {
        return load(Path::new(arg), param_jacobians);
    }
    symdyn_models::find(arg).ok_or_else(|| {
        let names: Vec<&str> = symdyn_models::MODELS.iter().map(|m| m.name).collect();
        format!(
            "unknown model `{arg}`; valid: {}, or a spec file (FILE.model)",
            names.join(", ")
        )
    })
}

/// Whether `info` is the registry's own entry (not a run-time model that shares a
/// registry model's name: what is visited by name must be the registry's).
pub fn is_registry(info: &'static ModelInfo) -> bool {
    symdyn_models::find(info.name).is_some_and(|r| std::ptr::eq(r, info))
}

/// The files a spec reads: itself and every file it `use`s (what `--watch` watches);
/// just `path` when it cannot be read.
pub fn files(path: &Path) -> Vec<PathBuf> {
    let mut map = symdyn_codegen::diag::SourceMap::default();
    let mut errors = Vec::new();
    if symdyn_codegen::load::load(path, &mut map, &mut errors).is_err() {
        return vec![path.to_path_buf()];
    }
    let mut v: Vec<PathBuf> = map.files().iter().map(|f| f.path.clone()).collect();
    if v.is_empty() {
        v.push(path.to_path_buf());
    }
    v
}
