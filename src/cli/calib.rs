//! The pictures and pages of `symdyn replay` and `symdyn fit`: overlays of measured and
//! predicted channels per window and per named event (PNG), and one HTML page with the
//! error tables, the parameter table and the overlays.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::fit::{ErrorStat, Problem, Run};
use crate::measured::Window;
use crate::plot::{Panel, Series};

/// The panels of window `w`: per channel, the measurement and each run's prediction.
fn panels(prob: &Problem, runs: &[(&str, &Run)], w: Window) -> Vec<Panel> {
    let inside = |t: f64| t >= w.start && t <= w.end;
    prob.outputs
        .iter()
        .enumerate()
        .map(|(o, out)| {
            let mut series = Vec::new();
            let mut measured = Vec::new();
            for (k, (name, run)) in runs.iter().enumerate() {
                let mut pts = Vec::new();
                for wr in &run.windows {
                    for (i, &t) in wr.t.iter().enumerate().filter(|(_, t)| inside(**t)) {
                        pts.push((t, wr.predicted[o][i]));
                        if k == 0 {
                            measured.push((t, wr.measured[o][i]));
                        }
                    }
                }
                series.push(Series {
                    name: (*name).to_string(),
                    points: pts,
                });
            }
            series.insert(
                0,
                Series {
                    name: "measured".into(),
                    points: measured,
                },
            );
            Panel {
                title: format!("{} (model output {})", out.column, out.name),
                x_label: "t [s]".into(),
                y_label: out.column.clone(),
                series,
            }
        })
        .collect()
}

/// Draws one PNG per window and per event into `dir` as `{stem}_{label}.png`; returns
/// (label, file name) of each.
pub fn overlays(
    prob: &Problem,
    runs: &[(&str, &Run)],
    windows: &[(String, Window)],
    dir: &Path,
    stem: &str,
) -> Result<Vec<(String, PathBuf)>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut out = Vec::new();
    for (label, w) in windows {
        let p = panels(prob, runs, *w);
        if p.iter()
            .all(|p| p.series.iter().all(|s| s.points.is_empty()))
        {
            continue;
        }
        let file = dir.join(format!("{stem}_{label}.png"));
        crate::plot::grid(&file, &format!("{label}: {w} s"), 1, &p)?;
        out.push((label.clone(), file));
    }
    Ok(out)
}

/// The windows a run covers and the events inside them, labelled.
pub fn labelled(prob: &Problem, windows: &[Window]) -> Vec<(String, Window)> {
    let mut v: Vec<(String, Window)> = windows
        .iter()
        .enumerate()
        .map(|(k, w)| (format!("window{}", k + 1), *w))
        .collect();
    for (name, e) in &prob.events {
        if windows.iter().any(|w| e.start >= w.start && e.end <= w.end) {
            v.push((name.clone(), *e));
        }
    }
    v
}

/// A table of RMS and peak errors: one row per (label, window), one column pair per
/// channel.
pub fn error_table(prob: &Problem, run: &Run, windows: &[(String, Window)]) -> String {
    let mut s = String::from("| window | s |");
    for o in &prob.outputs {
        let _ = write!(s, " {} RMS | peak |", o.column);
    }
    s.push('\n');
    s.push_str("|---|---|");
    for _ in &prob.outputs {
        s.push_str("---|---|");
    }
    s.push('\n');
    for (label, w) in windows {
        let e = run.errors_in(prob.outputs.len(), *w);
        let _ = write!(s, "| {label} | {w} |");
        for ErrorStat { rms, peak } in e {
            let _ = write!(s, " {rms:.4} | {peak:.4} |");
        }
        s.push('\n');
    }
    s
}

/// One line per segment of `run` whose prediction diverged (its window, time span,
/// channel, RMS against the channel's median segment RMS); nothing when none did.
pub fn diverged_lines(prob: &Problem, run: &Run) -> String {
    let mut s = String::new();
    for d in prob.diverged(run) {
        let _ = writeln!(
            s,
            "diverged: window {} segment {:.1}-{:.1} s: {} RMS {:.4} ({:.0}x its median segment {:.4})",
            d.segment.window + 1,
            d.segment.start,
            d.segment.end,
            d.channel,
            d.rms,
            d.rms / d.median.max(1e-300),
            d.median
        );
    }
    s
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A Markdown-ish table as HTML.
fn table_html(md: &str) -> String {
    let mut h = String::from("<table>\n");
    for (i, line) in md.lines().enumerate() {
        if i == 1 {
            continue;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let tag = if i == 0 { "th" } else { "td" };
        h.push_str("<tr>");
        for c in cells {
            let _ = write!(h, "<{tag}>{}</{tag}>", html_escape(c));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}

/// One self-contained HTML page (images by relative path) with `sections` of
/// (heading, Markdown table) and the overlays.
pub fn page(
    path: &Path,
    title: &str,
    sections: &[(String, String)],
    images: &[(String, PathBuf)],
) -> Result<(), String> {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>{t}</title>\n<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse;margin-bottom:1.5em}}td,th{{border:1px solid #ccc;padding:2px 8px;text-align:right}}img{{max-width:100%}}</style></head><body>\n<h1>{t}</h1>\n",
        t = html_escape(title)
    );
    for (head, md) in sections {
        let _ = writeln!(h, "<h2>{}</h2>", html_escape(head));
        h.push_str(&table_html(md));
    }
    for (label, img) in images {
        let name = img
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let _ = writeln!(
            h,
            "<h3>{}</h3>\n<img src=\"{}\" alt=\"{}\">",
            html_escape(label),
            html_escape(&name),
            html_escape(label)
        );
    }
    h.push_str("</body></html>\n");
    crate::output::write_atomic(path, h.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
