//! `symdyn replay CONFIG.toml`: a model along measured inputs, its predicted channels
//! under the data's column names, the error per channel and window, the overlays.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::cli::calib;
use crate::fit::Problem;
use crate::measured::Window;

/// Arguments of `symdyn replay`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The replay/fit configuration (fits/*.toml).
    pub config: PathBuf,
    /// The data file, instead of the config's `[inputs] file`.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// A parameter value, NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "P=V", value_parser = super::parse_kv)]
    pub set: Vec<(String, f64)>,
    /// A window START:END in seconds (repeatable; default: the config's fit and
    /// validation windows, or the whole record).
    #[arg(long = "window", value_name = "A:B")]
    pub window: Vec<String>,
    /// The predicted channels (CSV); the overlays and OUT's .html go beside it.
    #[arg(short = 'o', long = "out", default_value = "out/replay.csv")]
    pub out: PathBuf,
}

impl Args {
    /// Loads, runs and writes.
    pub fn run(self) -> ExitCode {
        super::finish(self.go())
    }

    fn go(&self) -> Result<String, String> {
        let prob = Problem::load(&self.config, self.data.as_deref(), &self.set)?;
        let mut windows: Vec<Window> = self
            .window
            .iter()
            .map(|w| w.parse().map_err(|e| format!("--window: {e}")))
            .collect::<Result<_, String>>()?;
        if windows.is_empty() {
            windows = prob
                .fit_windows
                .iter()
                .chain(&prob.validate_windows)
                .copied()
                .collect();
        }
        if windows.is_empty() {
            let (a, b) = prob.data.span();
            windows.push(Window { start: a, end: b });
        }
        for w in &windows {
            prob.check_window(*w)
                .map_err(|e| format!("--window: {e}"))?;
        }
        let run = prob.run(&prob.params, &windows, false)?;
        // The CSV: time, the window's number, and each predicted channel.
        let mut cols = vec![prob.data.time_name().to_string(), "window".to_string()];
        cols.extend(prob.outputs.iter().map(|o| o.column.clone()));
        let mut rows = Vec::new();
        for (k, w) in run.windows.iter().enumerate() {
            for (i, &t) in w.t.iter().enumerate() {
                let mut r = vec![t, (k + 1) as f64];
                r.extend(w.predicted.iter().map(|p| p[i]));
                rows.push(r);
            }
        }
        let col_refs: Vec<&str> = cols.iter().map(String::as_str).collect();
        crate::output::write_table(&self.out, &col_refs, &rows)
            .map_err(|e| format!("cannot write {}: {e}", self.out.display()))?;
        let labelled = calib::labelled(&prob, &windows);
        let table = calib::error_table(&prob, &run, &labelled);
        let dir = self.out.parent().map(PathBuf::from).unwrap_or_default();
        let stem = self
            .out
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "replay".into());
        let images = calib::overlays(&prob, &[("model", &run)], &labelled, &dir, &stem)?;
        let html = dir.join(format!("{stem}.html"));
        calib::page(
            &html,
            &format!(
                "replay of {} along {}",
                prob.info.name,
                prob.data.path.display()
            ),
            &[(
                "error per channel and window (prediction − measurement)".into(),
                table.clone(),
            )],
            &images,
        )?;
        let mut s = format!(
            "replay: model {} along {} ({} windows, restarts every {} s)\n{table}",
            prob.info.name,
            prob.data.path.display(),
            windows.len(),
            prob.restart
        );
        s.push_str(&crate::cli::calib::diverged_lines(&prob, &run));
        let seg_json = self.out.with_extension("segments.json");
        let text =
            serde_json::to_string_pretty(&prob.segments_json(&run)).map_err(|e| e.to_string())?;
        crate::output::write_atomic(&seg_json, text.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", seg_json.display()))?;
        s.push_str(&format!(
            "wrote {} ({} rows)\n",
            self.out.display(),
            rows.len()
        ));
        for (_, f) in &images {
            s.push_str(&format!("wrote {}\n", f.display()));
        }
        s.push_str(&format!("wrote {}\n", html.display()));
        s.push_str(&format!("wrote {}\n", seg_json.display()));
        Ok(s)
    }
}
