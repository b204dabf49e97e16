//! Sweeps of a scenario over a grid of keys: the deterministic case list, one case's
//! summary row, the CSV, and shards of the case list for many machines.
//!
//! The same code computes a case whether it runs in `symdyn sweep` on one machine (rayon),
//! in shard K of N of a job array (`symdyn sweep --shard K/N`, merged by
//! `symdyn sweep-merge`), or in a Dask task of the Python package: the case list is a
//! function of the grid alone (the cartesian product, the first key slowest), so every
//! machine agrees on what case `i` is, and the rows are the same to the bit (only the
//! measured `wall` and `real_time_factor` columns differ from run to run).

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::scenario::{self, Overrides};
use crate::sim;

/// The most cases of one sweep (all axes together).
pub const MAX_CASES: usize = 100_000;

/// One swept key: `NAME=A:B:N`, N values evenly from A to B.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Scenario key or vehicle parameter.
    pub key: String,
    /// Values.
    pub values: Vec<f64>,
}

impl std::str::FromStr for Axis {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("expected NAME=A:B:N (N values from A to B), got `{s}`");
        let (k, r) = s.split_once('=').ok_or_else(bad)?;
        let parts: Vec<&str> = r.split(':').collect();
        let [a, b, n] = parts.as_slice() else {
            return Err(bad());
        };
        let a: f64 = a.trim().parse().map_err(|_| bad())?;
        let b: f64 = b.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || !a.is_finite() || !b.is_finite() || k.trim().is_empty() {
            return Err(bad());
        }
        if n > MAX_CASES {
            return Err(format!("`{s}`: at most {MAX_CASES} cases per sweep"));
        }
        let values = (0..n)
            .map(|i| {
                if n == 1 {
                    a
                } else {
                    a + (b - a) * i as f64 / (n - 1) as f64
                }
            })
            .collect();
        Ok(Axis {
            key: k.trim().to_string(),
            values,
        })
    }
}

/// The keys of a sweep and their values; the cases are their cartesian product.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// In order: the first varies slowest.
    pub axes: Vec<Axis>,
}

impl Grid {
    /// A grid of `axes`: at least one, no key twice, at most [`MAX_CASES`] cases.
    pub fn new(axes: Vec<Axis>) -> Result<Grid, String> {
        if axes.is_empty() {
            return Err("a sweep needs at least one --param NAME=A:B:N".into());
        }
        for (i, a) in axes.iter().enumerate() {
            if a.values.is_empty() {
                return Err(format!("`{}` has no values", a.key));
            }
            if axes[..i].iter().any(|b| b.key == a.key) {
                return Err(format!("`{}` is swept twice", a.key));
            }
        }
        axes.iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .filter(|&n| n <= MAX_CASES)
            .ok_or_else(|| format!("at most {MAX_CASES} cases per sweep"))?;
        Ok(Grid { axes })
    }

    /// Number of cases.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Whether there are no cases (never, for a grid from [`Grid::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Case `i`: one `(key, value)` per axis.
    pub fn case(&self, mut i: usize) -> Vec<(String, f64)> {
        let mut out = vec![(String::new(), 0.0); self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len();
            out[k] = (a.key.clone(), a.values[i % n]);
            i /= n;
        }
        out
    }

    /// The name of the one-machine (and merged) CSV: `<scenario>_sweep_<key>[_<key>..].csv`.
    pub fn file_name(&self, scenario: &str) -> String {
        let keys: Vec<String> = self.axes.iter().map(|a| a.key.replace('.', "_")).collect();
        format!("{scenario}_sweep_{}.csv", keys.join("_"))
    }
}

/// Shard `index` of `count` (0-based, as SLURM's `$SLURM_ARRAY_TASK_ID` with
/// `--array=0-(N-1)`): a contiguous block of the case list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which, from 0.
    pub index: usize,
    /// Of how many.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("expected K/N with 0 <= K < N (shard K of N, from 0), got `{s}`");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// The cases of this shard among `total`: sizes differ by at most one.
    pub fn range(&self, total: usize) -> Range<usize> {
        (self.index * total / self.count)..((self.index + 1) * total / self.count)
    }

    /// `shard-K-of-N`.
    pub fn stem(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

/// The summary of one case, or why it failed.
pub type CaseResult = Result<Vec<sim::Metric>, String>;

/// Runs case `i` of `grid` on `which` with `base` overrides (the case's keys after them).
pub fn run_case(which: &str, base: &Overrides, grid: &Grid, i: usize) -> CaseResult {
    if crate::lfdm::Scenario::is_lfdm_file(which) {
        return lfdm_scenario(which, base, grid, i)
            .and_then(|sc| crate::lfdm::run(&sc).map_err(|e| e.to_string()))
            .map(|t| t.metrics());
    }
    let mut o = base.clone();
    for (k, v) in grid.case(i) {
        o.set.push((k, format!("{v:?}")));
    }
    let sc = scenario::load_with(which, &o)?;
    sim::run(&sc)
        .map(|out| out.metrics())
        .map_err(|e| e.to_string())
}

/// Runs the cases `range` of `grid`, `lanes` at a time as the lanes of one ensemble
/// (`sim::run_lanes`; 1: each alone). The rows are the one-lane rows (fixed-step
/// methods bit for bit); the UW-SBEL cars and cases that cannot share an ensemble run
/// alone.
pub fn run_cases(
    which: &str,
    base: &Overrides,
    grid: &Grid,
    range: Range<usize>,
    lanes: usize,
) -> Vec<CaseResult> {
    if lanes <= 1 || crate::lfdm::Scenario::is_lfdm_file(which) {
        return range.map(|i| run_case(which, base, grid, i)).collect();
    }
    // A case that does not load is its own error row; the others share ensembles.
    let loaded: Vec<Result<scenario::Scenario, String>> = range
        .map(|i| {
            let mut o = base.clone();
            for (k, v) in grid.case(i) {
                o.set.push((k, format!("{v:?}")));
            }
            scenario::load_with(which, &o)
        })
        .collect();
    let ok: Vec<scenario::Scenario> = loaded.iter().filter_map(|r| r.clone().ok()).collect();
    let mut runs = sim::run_lanes(&ok).into_iter();
    loaded
        .into_iter()
        .map(|r| match r {
            Err(e) => Err(e),
            Ok(_) => match runs.next() {
                Some(Ok(out)) => Ok(out.metrics()),
                Some(Err(e)) => Err(e.to_string()),
                None => Err("internal: a lane result is missing".into()),
            },
        })
        .collect()
}

/// The lanes a sweep of `which` uses by default: [`crate::vehicle::LANES`] when its
/// cars can run as an ensemble (a variant with lane functions, a method with an
/// ensemble form), else 1.
pub fn default_lanes(which: &str, base: &Overrides, grid: &Grid) -> usize {
    if crate::lfdm::Scenario::is_lfdm_file(which) {
        return 1;
    }
    let mut o = base.clone();
    for (k, v) in grid.case(0) {
        o.set.push((k, format!("{v:?}")));
    }
    match scenario::load_with(which, &o) {
        Ok(sc) if sim::has_lanes(&sc) => crate::vehicle::LANES,
        _ => 1,
    }
}

/// Checks `which`, `base` and every key of `grid` by loading case 0 (so a typo fails
/// before any time is spent), and returns the scenario's name.
pub fn check(which: &str, base: &Overrides, grid: &Grid) -> Result<String, String> {
    if crate::lfdm::Scenario::is_lfdm_file(which) {
        return lfdm_scenario(which, base, grid, 0).map(|sc| sc.name);
    }
    let mut o = base.clone();
    for (k, v) in grid.case(0) {
        o.set.push((k, format!("{v:?}")));
    }
    Ok(scenario::load_with(which, &o)?.name)
}

/// Case `i` of a UW-SBEL car's scenario (`scenarios/lfdm/*.toml`): `base`'s `--set` and
/// integrator, then the grid's keys (a bare name is a parameter, `params.NAME`).
fn lfdm_scenario(
    which: &str,
    base: &Overrides,
    grid: &Grid,
    i: usize,
) -> Result<crate::lfdm::Scenario, String> {
    let mut set = base.set.clone();
    set.extend(crate::lfdm::Scenario::integrator_sets(
        base.integrator,
        base.dt,
    ));
    for (k, v) in grid.case(i) {
        let key = if k.contains('.') {
            k
        } else {
            format!("params.{k}")
        };
        set.push((key, format!("{v:?}")));
    }
    let sc = crate::lfdm::Scenario::load_with(Path::new(which), &set).map_err(|e| e.to_string())?;
    // Unknown parameter names fail here, before any case runs.
    crate::lfdm::check_params(&sc).map_err(|e| e.to_string())?;
    Ok(sc)
}

/// The CSV of cases `first..first + results.len()`: `case`, the grid's keys, the metrics
/// (`name [unit]`), `error`. Numbers are written shortest-round-trip, so a row read back
/// is the same `f64`s.
pub fn csv(grid: &Grid, first: usize, results: &[CaseResult]) -> Result<Vec<u8>, String> {
    let names: Vec<String> = results
        .iter()
        .find_map(|r| r.as_ref().ok())
        .map(|ms| {
            ms.iter()
                .map(|m| crate::output::header(m.name, m.unit))
                .collect()
        })
        .unwrap_or_default();
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["case".to_string()];
    head.extend(grid.axes.iter().map(|a| a.key.clone()));
    head.extend(names.iter().cloned());
    head.push("error".into());
    w.write_record(&head).map_err(|e| e.to_string())?;
    for (k, r) in results.iter().enumerate() {
        let i = first + k;
        let mut row = vec![i.to_string()];
        row.extend(grid.case(i).iter().map(|(_, v)| format!("{v:?}")));
        match r {
            Ok(ms) => {
                row.extend(ms.iter().map(|m| format!("{:?}", m.value)));
                row.push(String::new());
            }
            Err(e) => {
                row.extend(names.iter().map(|_| String::new()));
                row.push(e.clone());
            }
        }
        w.write_record(&row).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

/// What a shard writes beside its CSV (after it), so that a merge can check that every
/// shard is there, complete, and of the same sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario as given (name or file) and the overrides, for the record.
    pub source: String,
    /// `key=value` overrides besides the grid.
    pub set: Vec<(String, String)>,
    /// The grid.
    pub grid: Grid,
    /// This shard.
    pub shard: Shard,
    /// Cases in the whole sweep.
    pub cases: usize,
    /// This shard's cases.
    pub first: usize,
    /// One past its last case.
    pub end: usize,
    /// Cases that failed (rows with an error).
    pub failed: usize,
}

/// Writes `dir/shard-K-of-N.csv` (the rows of the shard's cases) and then its
/// `.json` manifest. `results` are the shard's cases in order.
pub fn write_shard(
    dir: &Path,
    manifest: &Manifest,
    results: &[CaseResult],
) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let stem = manifest.shard.stem();
    let csv_path = dir.join(format!("{stem}.csv"));
    let bytes = csv(&manifest.grid, manifest.first, results)?;
    crate::output::write_atomic(&csv_path, &bytes)
        .map_err(|e| format!("cannot write {}: {e}", csv_path.display()))?;
    let json = serde_json::to_vec_pretty(manifest).map_err(|e| e.to_string())?;
    let man = dir.join(format!("{stem}.json"));
    crate::output::write_atomic(&man, &json)
        .map_err(|e| format!("cannot write {}: {e}", man.display()))?;
    Ok(csv_path)
}

/// `symdyn sweep-merge DIR`: checks that the shards of one sweep are all in `dir` and
/// complete, and writes their rows, in case order, as the CSV a one-machine sweep
/// writes (`dir/<scenario>_sweep_<keys>.csv`). Returns its path and the case count.
pub fn merge(dir: &Path) -> Result<(PathBuf, usize), String> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    let mut manifests: Vec<(PathBuf, Manifest)> = Vec::new();
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("shard-") && name.ends_with(".json") {
            let text = std::fs::read_to_string(&p)
                .map_err(|e| format!("cannot read {}: {e}", p.display()))?;
            let m: Manifest = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a shard manifest: {e}", p.display()))?;
            manifests.push((p, m));
        }
    }
    let Some((_, first)) = manifests.first().cloned() else {
        return Err(format!(
            "{} holds no shard-K-of-N.json: run `symdyn sweep ... --shard K/N --out {}` first",
            dir.display(),
            dir.display()
        ));
    };
    let n = first.shard.count;
    for (p, m) in &manifests {
        if m.shard.count != n
            || m.grid != first.grid
            || m.cases != first.cases
            || m.scenario != first.scenario
            || m.set != first.set
        {
            return Err(format!(
                "{} is from another sweep than {} (scenario, overrides, grid or shard count differ)",
                p.display(),
                first.shard.stem()
            ));
        }
    }
    manifests.sort_by_key(|(_, m)| m.shard.index);
    let have: Vec<usize> = manifests.iter().map(|(_, m)| m.shard.index).collect();
    let missing: Vec<String> = (0..n)
        .filter(|k| !have.contains(k))
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "shards missing from {} (of {n}): {}",
            dir.display(),
            missing.join(", ")
        ));
    }
    if have.windows(2).any(|w| w[0] == w[1]) {
        return Err(format!("{} holds a shard twice", dir.display()));
    }
    let mut parts = Vec::with_capacity(manifests.len());
    for (_, m) in &manifests {
        let want = Shard::range(&m.shard, m.cases);
        if (m.first, m.end) != (want.start, want.end) {
            return Err(format!(
                "{}: cases {}..{}, expected {}..{}",
                m.shard.stem(),
                m.first,
                m.end,
                want.start,
                want.end
            ));
        }
        let path = dir.join(format!("{}.csv", m.shard.stem()));
        let text =
            std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        parts.push(Part {
            name: path.display().to_string(),
            first: m.first,
            end: m.end,
            csv: text,
        });
    }
    let bytes = join(first.grid.axes.len(), &parts)?;
    let out = dir.join(first.grid.file_name(&first.scenario));
    crate::output::write_atomic(&out, &bytes)
        .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    Ok((out, first.cases))
}

/// The CSV of a block of consecutive cases, as [`csv()`] writes it.
#[derive(Clone, Debug)]
pub struct Part {
    /// Where it comes from, for messages (a file, a task).
    pub name: String,
    /// Its first case.
    pub first: usize,
    /// One past its last case.
    pub end: usize,
    /// The CSV.
    pub csv: Vec<u8>,
}

/// Joins blocks of consecutive cases (in order, from case 0, without gaps) into one
/// CSV: the rows a single [`csv()`] of all the cases has. A block whose cases all failed
/// has no metric columns; its rows are padded to the header of the others. `keys` is
/// the number of grid axes.
pub fn join(keys: usize, parts: &[Part]) -> Result<Vec<u8>, String> {
    let mut header: Option<csv::StringRecord> = None;
    let mut rows: Vec<csv::StringRecord> = Vec::new();
    let mut next = 0;
    for p in parts {
        if p.first != next {
            return Err(format!(
                "{}: starts at case {}, expected {next}",
                p.name, p.first
            ));
        }
        let mut r = csv::Reader::from_reader(p.csv.as_slice());
        let h = r.headers().map_err(|e| format!("{}: {e}", p.name))?.clone();
        if header.as_ref().is_none_or(|old| h.len() > old.len()) {
            header = Some(h);
        }
        let mut count = 0;
        for (k, rec) in r.records().enumerate() {
            let rec = rec.map_err(|e| format!("{}: {e}", p.name))?;
            if rec.get(0) != Some((p.first + k).to_string().as_str()) {
                return Err(format!(
                    "{}: row {} is case {:?}, expected {}",
                    p.name,
                    k + 1,
                    rec.get(0).unwrap_or(""),
                    p.first + k
                ));
            }
            rows.push(rec);
            count += 1;
        }
        if count != p.end - p.first {
            return Err(format!(
                "{}: {count} rows, expected {} (cases {}..{}): the shard did not finish",
                p.name,
                p.end - p.first,
                p.first,
                p.end
            ));
        }
        next = p.end;
    }
    let header = header.unwrap_or_default();
    let width = header.len();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header).map_err(|e| e.to_string())?;
    for rec in rows {
        if rec.len() == width {
            w.write_record(&rec).map_err(|e| e.to_string())?;
        } else {
            // case, keys, (no metrics), error -> padded to the full header.
            let mut padded: Vec<&str> = rec.iter().take(1 + keys).collect();
            padded.resize(width.saturating_sub(1), "");
            padded.push(rec.get(rec.len() - 1).unwrap_or(""));
            w.write_record(&padded).map_err(|e| e.to_string())?;
        }
    }
    w.into_inner().map_err(|e| e.to_string())
}

/// A one-line account of a sweep's outcome.
pub fn report(path: &Path, results: &[CaseResult]) -> String {
    let failed = results.iter().filter(|r| r.is_err()).count();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} cases ({failed} failed) -> {}",
        results.len(),
        path.display()
    );
    s
}
