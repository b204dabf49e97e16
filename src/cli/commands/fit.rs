//! `symdyn fit CONFIG.toml`: weighted least squares of the config's parameters on its
//! fit windows (Levenberg–Marquardt on the forward sensitivities), checked on its
//! validation windows; DIR/fit.json and a report.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::cli::calib;
use crate::fit::{JacobianKind, Problem};

/// How the residual Jacobian is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Jacobian {
    /// Forward sensitivities of the discrete map (exact).
    Sensitivities,
    /// Central finite differences, for comparison.
    Fd,
}

/// Arguments of `symdyn fit`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The replay/fit configuration (fits/*.toml).
    pub config: PathBuf,
    /// The data file, instead of the config's `[inputs] file`.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// A window to fit on, START:END in seconds (repeatable; replaces the config's).
    #[arg(long = "fit-window", value_name = "A:B")]
    pub fit_window: Vec<String>,
    /// A window to validate on (repeatable; replaces the config's).
    #[arg(long = "validate-window", value_name = "A:B")]
    pub validate_window: Vec<String>,
    /// A starting parameter value, NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "P=V", value_parser = super::parse_kv)]
    pub set: Vec<(String, f64)>,
    /// The residual Jacobian.
    #[arg(long, value_enum, default_value = "sensitivities")]
    pub jacobian: Jacobian,
    /// Where fit.json, the overlays and fit.html go.
    #[arg(short = 'o', long = "out", default_value = "out/fit")]
    pub out: PathBuf,
}

impl Args {
    /// Fits and writes.
    pub fn run(self) -> ExitCode {
        super::finish(self.go())
    }

    fn go(&self) -> Result<String, String> {
        let mut prob = Problem::load(&self.config, self.data.as_deref(), &self.set)?;
        prob.override_windows(
            &self.fit_window,
            &self.validate_window,
            ("--fit-window", "--validate-window"),
        )?;
        let kind = match self.jacobian {
            Jacobian::Sensitivities => JacobianKind::Sensitivities,
            Jacobian::Fd => JacobianKind::FiniteDifferences,
        };
        let before_fit = prob.run(&prob.params, &prob.fit_windows, false)?;
        let before_val = (!prob.validate_windows.is_empty())
            .then(|| prob.run(&prob.params, &prob.validate_windows, false))
            .transpose()?;
        let (f, fit_run, val_run, json) = prob.fit_and_validate(kind)?;
        std::fs::create_dir_all(&self.out)
            .map_err(|e| format!("cannot create {}: {e}", self.out.display()))?;
        let jpath = self.out.join("fit.json");
        let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
        crate::output::write_atomic(&jpath, text.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", jpath.display()))?;
        // The parameter table and the errors before and after.
        let mut ptable = String::from("| parameter | before | fitted | 1-σ |\n|---|---|---|---|\n");
        for c in 0..f.names.len() {
            ptable.push_str(&format!(
                "| {} | {:.6e} | {:.6e} | {:.3e} |\n",
                f.names[c], f.initial[c], f.values[c], f.sigma[c]
            ));
        }
        let fit_l = calib::labelled(&prob, &prob.fit_windows);
        let val_l = calib::labelled(&prob, &prob.validate_windows);
        let mut sections = vec![
            ("parameters".to_string(), ptable.clone()),
            (
                "fit windows, before".to_string(),
                calib::error_table(&prob, &before_fit, &fit_l),
            ),
            (
                "fit windows, after".to_string(),
                calib::error_table(&prob, &fit_run, &fit_l),
            ),
        ];
        if let (Some(b), Some(a)) = (&before_val, &val_run) {
            sections.push((
                "validation windows, before".into(),
                calib::error_table(&prob, b, &val_l),
            ));
            sections.push((
                "validation windows, after".into(),
                calib::error_table(&prob, a, &val_l),
            ));
        }
        let mut images = calib::overlays(
            &prob,
            &[("before", &before_fit), ("after", &fit_run)],
            &fit_l,
            &self.out,
            "fit",
        )?;
        if let (Some(b), Some(a)) = (&before_val, &val_run) {
            images.extend(calib::overlays(
                &prob,
                &[("before", b), ("after", a)],
                &val_l,
                &self.out,
                "validation",
            )?);
        }
        let html = self.out.join("fit.html");
        calib::page(
            &html,
            &format!("fit of {} to {}", prob.info.name, prob.data.path.display()),
            &sections,
            &images,
        )?;
        let mut s = format!(
            "fit: model {} on {} ({} parameters, {} samples)\n{} iterations, {} runs, {:.2} s ({:.3} s per iteration), stopped at {}\ncost {:.6e} -> {:.6e}\n{ptable}",
            prob.info.name,
            prob.data.path.display(),
            f.names.len(),
            fit_run.residuals.len() / prob.outputs.len().max(1),
            f.iterations,
            f.evaluations,
            f.seconds,
            f.seconds / f.iterations.max(1) as f64,
            f.stop,
            f.cost.0,
            f.cost.1,
        );
        for w in &f.warnings {
            s.push_str(&format!("warning: {w}\n"));
        }
        for (head, md) in &sections[1..] {
            s.push_str(&format!("{head}:\n{md}"));
        }
        s.push_str(&calib::diverged_lines(&prob, &fit_run));
        if let Some(v) = &val_run {
            s.push_str(&calib::diverged_lines(&prob, v));
        }
        s.push_str(&format!(
            "wrote {}\nwrote {}\n",
            jpath.display(),
            html.display()
        ));
        Ok(s)
    }
}
