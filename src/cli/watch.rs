//! `--watch`: a command run again on every save of its files, its summary printed with
//! each changed figure beside its last value.

use std::path::PathBuf;
use std::process::ExitCode;

/// What one run printed.
pub struct Printed {
    /// The summary (standard output).
    pub text: String,
    /// Warnings (standard error).
    pub warnings: Vec<String>,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// Runs `job` now and again after every change of the files `files` names (asked anew
/// each time: an edit may `use` another file); an error is printed and the next save
/// awaited. Runs until interrupted.
pub fn watch(
    files: impl Fn() -> Vec<PathBuf>,
    mut job: impl FnMut() -> Result<Printed, String>,
) -> ExitCode {
    let stamp = |files: &[PathBuf]| -> Vec<Option<std::time::SystemTime>> {
        files
            .iter()
            .map(|f| std::fs::metadata(f).and_then(|m| m.modified()).ok())
            .collect()
    };
    let mut last: Option<String> = None;
    loop {
        let watched = files();
        let seen = stamp(&watched);
        match job() {
            Ok(r) => {
                print!("{}", changes(last.as_deref(), &r.text));
                for w in &r.warnings {
                    eprintln!("warning: {w}");
                }
                for f in &r.files {
                    println!("  wrote {}", f.display());
                }
                last = Some(r.text);
            }
            Err(e) => eprintln!("{e}"),
        }
        let names: Vec<String> = watched.iter().map(|f| f.display().to_string()).collect();
        println!("watching {} (Ctrl-C to stop)", names.join(", "));
        while stamp(&watched) == seen {
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
    }
}

/// A line's figure: `(name, value text)` of `  name  value unit` or `name = value`.
fn figure(line: &str) -> Option<(&str, &str)> {
    let mut it = line.split_whitespace();
    let name = it.next()?;
    let mut value = it.next()?;
    if value == "=" {
        value = it.next()?;
    }
    value.parse::<f64>().ok()?;
    Some((name, value))
}

/// The figures of a summary: `name -> (value, unit)` for each line `  name  value unit`
/// (or `name = value`).
fn figures(summary: &str) -> Vec<(String, f64, String)> {
    summary
        .lines()
        .filter_map(|l| {
            let (name, value) = figure(l)?;
            Some((name.to_string(), value.parse().ok()?, String::new()))
        })
        .collect()
}

/// Figures that change on every run whatever the model does.
const TIMING: &[&str] = &["wall", "real_time_factor"];

/// `summary` with each figure that differs from `last` as `name  old -> new unit`; the
/// summary as it is on the first run.
pub fn changes(last: Option<&str>, summary: &str) -> String {
    let Some(last) = last else {
        return summary.to_string();
    };
    let before = figures(last);
    let mut out = String::new();
    for line in summary.lines() {
        let fig = figure(line);
        let name = fig.map_or("", |f| f.0);
        let value = fig.and_then(|f| f.1.parse::<f64>().ok());
        let old = before.iter().find(|(n, _, _)| n == name);
        match (value, old) {
            (Some(v), Some((_, o, _))) if v != *o && !TIMING.contains(&name) => {
                let old_text = last
                    .lines()
                    .filter_map(figure)
                    .find(|f| f.0 == name)
                    .map_or("", |f| f.1);
                // The new value and what follows it (the unit), after the old value.
                let at = line.find(fig.map_or("", |f| f.1)).unwrap_or(line.len());
                out.push_str(&format!("{}{old_text} -> {}\n", &line[..at], &line[at..]));
            }
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_changed_figure_is_shown_beside_its_last_value() {
        let a = "dlc80: x\n  peak_yaw_rate      16.7351 deg/s\n  peak_roll          5.5296 deg\n  wall               18.4 ms\n";
        let b = "dlc80: x\n  peak_yaw_rate      17.0200 deg/s\n  peak_roll          5.5296 deg\n  wall               19.0 ms\n";
        let c = changes(Some(a), b);
        assert!(
            c.contains("peak_yaw_rate      16.7351 -> 17.0200 deg/s"),
            "{c}"
        );
        assert!(c.contains("  peak_roll          5.5296 deg\n"), "{c}");
        assert!(c.contains("  wall               19.0 ms\n"), "{c}");
        assert_eq!(changes(None, b), b);
        let r = changes(
            Some("theta = 0.25\nomega = -1.5\n"),
            "theta = 0.3\nomega = -1.5\n",
        );
        assert_eq!(r, "theta = 0.25 -> 0.3\nomega = -1.5\n");
    }
}
