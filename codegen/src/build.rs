//! Support for build scripts that generate code from specs: a content-hash cache (an
//! unchanged spec is not compiled again) and a parallel map (independent specs are
//! compiled on every core).
//!
//! A cache key covers the spec, every file it `use`s, what the caller says shapes its
//! output (options, features) and the generator: the running executable
//! ([`Cache::new`]), or the codegen's source and the caller's ([`Cache::shared`]), so a
//! changed code generator never reuses what an older one wrote.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::diag::SourceMap;

/// Generated text by key, as files in a directory (a build script's `OUT_DIR`).
pub struct Cache {
    dir: PathBuf,
    salt: u64,
}

impl Cache {
    /// A cache in `dir` (created if missing), salted with the running executable.
    pub fn new(dir: &Path) -> io::Result<Cache> {
        std::fs::create_dir_all(dir)?;
        let exe = std::env::current_exe().and_then(std::fs::read)?;
        let mut h = DefaultHasher::new();
        exe.hash(&mut h);
        Ok(Cache {
            dir: dir.to_path_buf(),
            salt: h.finish(),
        })
    }

    /// A cache shared by every build in the target directory of `out_dir` (a build
    /// script's `OUT_DIR`): the dev and release profiles, `cargo clippy`, `cargo doc` and
    /// `cargo test` each build and run their own copy of a build script, and each then
    /// finds what the first one generated. Salted with this crate's source and
    /// `caller_source` (the build script's own text, `include_str!("build.rs")`, when it
    /// shapes the output beyond the options in the key) instead of the executable, which
    /// differs between those builds. Outside a target directory's `build/*/out`, the
    /// cache is `out_dir/symdyn-cache`.
    pub fn shared(out_dir: &Path, caller_source: &str) -> io::Result<Cache> {
        let in_target = out_dir.file_name().is_some_and(|n| n == "out")
            && out_dir
                .ancestors()
                .nth(2)
                .and_then(Path::file_name)
                .is_some_and(|n| n == "build");
        let dir = match out_dir.ancestors().nth(4) {
            Some(target) if in_target => target.join("symdyn-codegen-cache"),
            _ => out_dir.join("symdyn-cache"),
        };
        std::fs::create_dir_all(&dir)?;
        let mut h = DefaultHasher::new();
        env!("SYMDYN_CODEGEN_FINGERPRINT").hash(&mut h);
        caller_source.hash(&mut h);
        Ok(Cache {
            dir,
            salt: h.finish(),
        })
    }

    /// The key of spec `path` with `extra` (whatever else shapes the output): a hash of
    /// the text of the spec and of every file it `use`s. `None` when a file cannot be
    /// read (the compilation then reports it).
    pub fn key(&self, path: &Path, extra: &str) -> Option<String> {
        let mut map = SourceMap::default();
        let mut errors = Vec::new();
        crate::load::load(path, &mut map, &mut errors).ok()?;
        let mut h = DefaultHasher::new();
        self.salt.hash(&mut h);
        extra.hash(&mut h);
        for f in map.files() {
            f.display.hash(&mut h);
            f.text.hash(&mut h);
        }
        Some(format!("{:016x}", h.finish()))
    }

    fn path(&self, key: &str, what: &str) -> PathBuf {
        self.dir.join(format!("{key}.{what}"))
    }

    /// The text stored as `what` under `key`.
    pub fn get(&self, key: &str, what: &str) -> Option<String> {
        std::fs::read_to_string(self.path(key, what)).ok()
    }

    /// Every part `whats` stored under `key`, in that order; `None` unless all are there.
    pub fn get_all(&self, key: &str, whats: &[&str]) -> Option<Vec<String>> {
        whats.iter().map(|w| self.get(key, w)).collect()
    }

    /// Stores `parts` (`(what, text)`) under `key`, in order: a reader that checks the
    /// last part first (as [`Cache::get_all`] callers do by listing it last) sees an
    /// entry only once it is complete.
    pub fn put_all(&self, key: &str, parts: &[(&str, &str)]) -> io::Result<()> {
        parts
            .iter()
            .try_for_each(|(what, text)| self.put(key, what, text.as_bytes()))
    }

    /// The path of the file stored as `what` under `key`, if there is one.
    pub fn get_file(&self, key: &str, what: &str) -> Option<PathBuf> {
        let p = self.path(key, what);
        p.is_file().then_some(p)
    }

    /// Stores `text` as `what` under `key` (a temporary renamed into place, so a build
    /// interrupted half-way never leaves a truncated entry that looks complete).
    pub fn put(&self, key: &str, what: &str, text: &[u8]) -> io::Result<()> {
        let dest = self.path(key, what);
        let tmp = self
            .dir
            .join(format!("{key}.{what}.tmp{}", std::process::id()));
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, &dest)
    }
}

/// `f` of every item, on as many threads as the machine has cores, results in order.
pub fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len().max(1));
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(k) else { break };
                let r = f(item);
                out.lock().unwrap_or_else(|e| e.into_inner())[k] = Some(r);
            });
        }
    });
    out.into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.expect("every item was mapped"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_the_used_files_and_entries_round_trip() {
        let dir = tempdir();
        let lib = dir.join("lib.model");
        let spec = dir.join("a.model");
        std::fs::write(&lib, "fn sq(x) -> y { x * x }\n").unwrap();
        std::fs::write(
            &spec,
            "use \"lib.model\";\nmodel a { state x = 1.0; der x = -sq(x); }\n",
        )
        .unwrap();
        let cache = Cache::new(&dir.join("cache")).unwrap();
        let k1 = cache.key(&spec, "std").unwrap();
        assert_eq!(cache.key(&spec, "std").unwrap(), k1, "deterministic");
        assert_ne!(
            cache.key(&spec, "libm").unwrap(),
            k1,
            "options are part of it"
        );
        std::fs::write(&lib, "fn sq(x) -> y { x * x * 1.0 }\n").unwrap();
        let k2 = cache.key(&spec, "std").unwrap();
        assert_ne!(k2, k1, "an edit of a used file changes the key");
        assert_eq!(cache.get(&k2, "rs"), None);
        cache.put(&k2, "rs", b"pub fn f() {}").unwrap();
        assert_eq!(cache.get(&k2, "rs").as_deref(), Some("pub fn f() {}"));
        assert!(cache.get_file(&k2, "rs").is_some());
        assert_eq!(cache.key(&dir.join("missing.model"), "std"), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn shared_caches_sit_in_the_target_folder_and_follow_the_callers_source() {
        // Not `tempdir()`: the test beside this one removes that folder when it ends.
        let dir = std::env::temp_dir().join(format!("symdyn-cache-shared-{}", std::process::id()));
        let spec = dir.join("a.model");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(&spec, "model a { state x = 1.0; der x = -x; }\n").unwrap();
        let out = |profile: &str, unit: &str| {
            dir.join("target")
                .join(profile)
                .join("build")
                .join(unit)
                .join("out")
        };
        let dev = Cache::shared(&out("debug", "m-1"), "fn main() {}").unwrap();
        let release = Cache::shared(&out("release", "m-2"), "fn main() {}").unwrap();
        let edited = Cache::shared(&out("debug", "m-3"), "fn main() { 1; }").unwrap();
        assert_eq!(dev.dir, dir.join("target").join("symdyn-codegen-cache"));
        assert_eq!(release.dir, dev.dir);
        let k = dev.key(&spec, "std").unwrap();
        assert_eq!(release.key(&spec, "std").unwrap(), k, "one entry for both");
        assert_ne!(
            edited.key(&spec, "std").unwrap(),
            k,
            "the caller's source counts"
        );
        dev.put(&k, "rs", b"x").unwrap();
        assert_eq!(release.get(&k, "rs").as_deref(), Some("x"));
        // Not a cargo OUT_DIR: the cache stays inside it.
        let elsewhere = dir.join("plain");
        let c = Cache::shared(&elsewhere, "").unwrap();
        assert_eq!(c.dir, elsewhere.join("symdyn-cache"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn par_map_keeps_the_order() {
        let v: Vec<u64> = (0..100).collect();
        assert_eq!(
            par_map(&v, |x| x * x),
            v.iter().map(|x| x * x).collect::<Vec<_>>()
        );
        assert!(par_map(&[] as &[u8], |x| *x).is_empty());
    }

    fn tempdir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("symdyn-cache-test-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
