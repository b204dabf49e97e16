//! A fingerprint of this crate's source (`SYMDYN_CODEGEN_FINGERPRINT`): build scripts'
//! caches are salted with it, so output survives a rebuild of the generator that
//! changes nothing it does (another profile, `cargo clippy`'s wrapper), and no output of
//! an older generator is ever reused.

use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

fn walk(dir: &Path, files: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, files);
        } else {
            files.push(p);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let src = root.join("src");
    println!("cargo:rerun-if-changed={}", src.display());
    let mut files = Vec::new();
    walk(&src, &mut files);
    files.sort();
    // SipHash with fixed keys: the same source gives the same fingerprint in every build.
    let mut h = std::collections::hash_map::DefaultHasher::new();
    env!("CARGO_PKG_VERSION").hash(&mut h);
    for f in &files {
        f.strip_prefix(&root).unwrap_or(f).hash(&mut h);
        std::fs::read(f)
            .unwrap_or_else(|e| panic!("symdyn-codegen: cannot read {}: {e}", f.display()))
            .hash(&mut h);
    }
    println!(
        "cargo:rustc-env=SYMDYN_CODEGEN_FINGERPRINT={:016x}",
        h.finish()
    );
}
