//! `--watch`: a summary printed with each changed figure beside its last value.

/// The figures of a summary: `name -> (value, unit)` for each line `  name  value unit`.
fn figures(summary: &str) -> Vec<(String, f64, String)> {
    summary
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            let name = it.next()?;
            let value: f64 = it.next()?.parse().ok()?;
            Some((name.to_string(), value, it.collect::<Vec<_>>().join(" ")))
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
        let mut it = line.split_whitespace();
        let name = it.next().unwrap_or_default();
        let value = it.next().and_then(|v| v.parse::<f64>().ok());
        let old = before.iter().find(|(n, _, _)| n == name);
        match (value, old) {
            (Some(v), Some((_, o, _))) if v != *o && !TIMING.contains(&name) => {
                let raw: Vec<&str> = line.split_whitespace().collect();
                let old_text = last
                    .lines()
                    .find(|l| l.split_whitespace().next() == Some(name))
                    .and_then(|l| l.split_whitespace().nth(1))
                    .unwrap_or_default();
                let indent = &line[..line.len() - line.trim_start().len()];
                out.push_str(&format!(
                    "{indent}{name:<18} {old_text} -> {}\n",
                    raw[1..].join(" ")
                ));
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
    }
}
