//! `symdyn procedure NAME`: a standard vehicle test (`symdyn::procedures`) run and
//! written: DIR/result.json, one CSV per run, the figures (PNG) and DIR/report.html.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use serde_json::Value;

use super::{parse_set, parse_variant, OnOff};
use crate::cli::report::esc;
use crate::plot::{Panel, Series};
use crate::procedures::{self, Figure, Options, Report};
use crate::vehicle::Variant;

/// Arguments of `symdyn procedure`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The procedure (see --list): sis, sine-with-dwell, fishhook, iso4138, iso7401, ride.
    #[arg(required_unless_present = "list")]
    pub name: Option<String>,
    /// List the procedures.
    #[arg(long)]
    pub list: bool,
    /// Tyre model of the car.
    #[arg(long, value_parser = parse_variant, conflicts_with = "model")]
    pub variant: Option<Variant>,
    /// The car: a vehicle14 variant's registry name, or a spec file (FILE.model) compiled
    /// now, with the car's states, inputs and outputs.
    #[arg(long, value_name = "NAME|FILE.model")]
    pub model: Option<String>,
    /// Scenario override KEY=VALUE for every run (a bare parameter name means
    /// params.NAME: --set mu=0.5). Repeatable.
    #[arg(long = "set", value_parser = parse_set)]
    pub set: Vec<(String, String)>,
    /// Parameter file of the car (TOML or JSON by name), applied before --set.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// ESC on or off (sine-with-dwell runs both without it).
    #[arg(long, value_enum)]
    pub esc: Option<OnOff>,
    /// iso4138: the circle's radius (m).
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    pub radius: f64,
    /// iso4138: the highest lateral-acceleration level, m/s² (steps of 0.5).
    #[arg(long, default_value_t = 12.0, allow_hyphen_values = true)]
    pub max_a_y: f64,
    /// iso7401, ride: the speed, km/h (80 unless given).
    #[arg(long, allow_hyphen_values = true)]
    pub speed_kmh: Option<f64>,
    /// ride: the ISO 8608 road class, A..H.
    #[arg(long, default_value = "C")]
    pub class: String,
    /// ride: the road's length (m).
    #[arg(long, default_value_t = 250.0, allow_hyphen_values = true)]
    pub length_m: f64,
    /// ride: the road's seed; iso7401: the random steer's.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// iso7401: the random steer's RMS (deg).
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    pub rms_deg: f64,
    /// ride: the seat point X,Y,Z (m) forward of, left of and above the CG.
    #[arg(long, value_parser = parse_seat, default_value = "0.3,0.35,0.2")]
    pub seat: [f64; 3],
    /// Output directory.
    #[arg(short = 'o', long = "out", default_value = "out/procedure")]
    pub out: PathBuf,
    /// result.json and the CSVs only.
    #[arg(long)]
    pub no_plots: bool,
}

fn parse_seat(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("`{s}`: the seat is X,Y,Z in metres"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|a| a.is_finite()) => Ok([x, y, z]),
        _ => Err(format!("`{s}`: the seat is three numbers X,Y,Z in metres")),
    }
}

impl Args {
    /// Runs the procedure and writes its files.
    pub fn run(self) -> ExitCode {
        if self.list {
            for (n, what) in procedures::LIST {
                println!("{n:<16} {what}");
            }
            return ExitCode::SUCCESS;
        }
        super::finish(self.job())
    }

    /// The options of the procedure from the flags.
    fn options(&self) -> Result<Options, String> {
        let mut variant = self.variant;
        let mut model = None;
        if let Some(m) = &self.model {
            match Variant::ALL
                .iter()
                .find(|v| crate::vehicle::Vehicle::new(**v).info.name == m.as_str())
            {
                Some(v) => variant = Some(*v),
                None => model = Some(crate::any_model::spec::find(m, false)?),
            }
        }
        let mut set = Vec::new();
        if let Some(f) = &self.params {
            let names = match model {
                Some(info) => info.param_names,
                None => {
                    crate::vehicle::Vehicle::new(variant.unwrap_or(Variant::MagicFormula))
                        .info
                        .param_names
                }
            };
            let v = crate::params::load(f, names).map_err(|e| format!("--params {e}"))?;
            set.extend(
                v.into_iter()
                    .map(|(k, x)| (format!("params.{}", names[k]), format!("{x:?}"))),
            );
        }
        set.extend(self.set.clone());
        Ok(Options {
            variant,
            model,
            set,
            esc: OnOff::flag(self.esc),
            radius: self.radius,
            max_a_y: self.max_a_y,
            speed_kmh: self.speed_kmh,
            class: self.class.clone(),
            length_m: self.length_m,
            seed: self.seed,
            rms_deg: self.rms_deg,
            seat: self.seat,
        })
    }

    fn job(&self) -> Result<String, String> {
        let name = self.name.as_deref().unwrap_or_default();
        if !procedures::LIST.iter().any(|(n, _)| *n == name) {
            // The same message as the library's, before any flag is read.
            return procedures::run(name, &Options::default()).map(|_| String::new());
        }
        let o = self.options()?;
        let report = procedures::run(name, &o)?;
        let files = write(&report, &self.out, !self.no_plots)?;
        let mut s = summary(&report);
        for f in files {
            s.push_str(&format!("  wrote {}\n", f.display()));
        }
        Ok(s)
    }
}

/// The printed summary: the verdict and the top-level metrics with their units.
pub fn summary(r: &Report) -> String {
    let mut s = format!("procedure {}", r.procedure);
    if let Some(m) = r.result["car"]["model"].as_str() {
        s.push_str(&format!(" ({m})"));
    }
    s.push('\n');
    if let Some(v) = r.result["verdict"].as_str() {
        s.push_str(&format!("  verdict            {v}\n"));
    }
    if let Some(cars) = r.result["cars"].as_object() {
        for (k, c) in cars {
            s.push_str(&format!(
                "  {k:<18} {} ({} failing)\n",
                c["verdict"].as_str().unwrap_or("?"),
                c["failed"].as_array().map_or(0, |a| a.len())
            ));
        }
    }
    for (k, u) in r.result["units"].as_object().into_iter().flatten() {
        if let Some(v) = r.result[k].as_f64() {
            s.push_str(&format!("  {k:<34} {v:.4} {}\n", u.as_str().unwrap_or("")));
        }
    }
    if let Some(c) = r.result["comfort"].as_str() {
        s.push_str(&format!("  comfort            {c}\n"));
    }
    s
}

fn panels(f: &Figure) -> Vec<Panel> {
    f.charts
        .iter()
        .map(|c| Panel {
            title: c.title.clone(),
            x_label: c.x_label.clone(),
            y_label: c.y_label.clone(),
            series: c
                .lines
                .iter()
                .map(|l| Series {
                    name: l.name.clone(),
                    points: l.points.clone(),
                })
                .collect(),
        })
        .collect()
}

/// Writes `r` into `dir`: result.json, the CSVs, the PNGs and report.html (each
/// written beside its place and renamed, so nothing is left half written).
pub fn write(r: &Report, dir: &Path, plots: bool) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut files = Vec::new();
    let json = dir.join("result.json");
    let text = serde_json::to_string_pretty(&r.result).map_err(|e| e.to_string())?;
    crate::output::write_atomic(&json, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", json.display()))?;
    files.push(json);
    for (_, o) in &r.runs {
        files.push(o.write_csv(dir).map_err(|e| e.to_string())?);
    }
    let mut svgs = Vec::new();
    if plots {
        for f in &r.figures {
            let path = dir.join(format!("{}.png", f.name));
            let p = panels(f);
            crate::plot::grid(&path, &f.title, 2, &p)?;
            files.push(path);
            svgs.push(crate::plot::grid_svg(
                &f.title,
                2,
                &crate::cli::report::thin(p),
            )?);
        }
    }
    let html = page(r, &svgs);
    files.push(crate::cli::report::write_page(dir, "report", &html)?);
    Ok(files)
}

fn cell(v: &Value) -> String {
    match v {
        Value::Number(n) => n
            .as_f64()
            .map(|x| {
                if x == x.trunc() && x.abs() < 1e6 {
                    format!("{x}")
                } else {
                    format!("{x:.4}")
                }
            })
            .unwrap_or_default(),
        Value::String(s) => esc(s),
        Value::Bool(b) => b.to_string(),
        Value::Null => "–".into(),
        other => esc(&other.to_string()),
    }
}

/// A table of the rows' scalar fields (nested objects flattened one level).
fn table(rows: &[Value]) -> String {
    let mut cols: Vec<String> = Vec::new();
    let flat: Vec<Vec<(String, Value)>> = rows
        .iter()
        .map(|r| {
            let mut v = Vec::new();
            for (k, x) in r.as_object().into_iter().flatten() {
                match x {
                    Value::Object(o) if k != "criteria" => {
                        for (k2, x2) in o {
                            if !x2.is_object() {
                                v.push((format!("{k}.{k2}"), x2.clone()));
                            }
                        }
                    }
                    Value::Object(_) | Value::Array(_) => {}
                    _ => v.push((k.clone(), x.clone())),
                }
            }
            v
        })
        .collect();
    for r in &flat {
        for (k, _) in r {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    let mut h = String::from("<table>\n<tr>");
    for c in &cols {
        h.push_str(&format!("<th>{}</th>", esc(c)));
    }
    h.push_str("</tr>\n");
    for r in &flat {
        h.push_str("<tr>");
        for c in &cols {
            let v = r
                .iter()
                .find(|(k, _)| k == c)
                .map(|(_, v)| v.clone())
                .unwrap_or(Value::Null);
            let class = match &v {
                Value::Bool(false) if c.ends_with("pass") => " class=\"fail\"",
                Value::Bool(true) if c == "two_wheel_lift" => " class=\"fail\"",
                _ => " class=\"num\"",
            };
            h.push_str(&format!("<td{class}>{}</td>", cell(&v)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}

/// The report page: verdict, metrics with units, failures, the runs' tables, the
/// figures as inline SVG, and the full result.
fn page(r: &Report, svgs: &[String]) -> String {
    let res = &r.result;
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{p}</title>\n<style>body{{font-family:sans-serif;margin:16px;color:#222;max-width:1300px}}table{{border-collapse:collapse;margin:6px 0}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:12px}}td.num{{text-align:right}}.pass{{color:#080}}.fail{{color:#c00}}svg{{max-width:100%;height:auto}}pre{{font-size:11px;background:#f6f6f6;padding:6px;overflow:auto;max-height:400px}}</style>\n</head>\n<body>\n<h1>procedure {p}</h1>\n",
        p = esc(&r.procedure)
    );
    h.push_str(&format!(
        "<p>car: {} ({})</p>\n",
        cell(&res["car"]["model"]),
        cell(&res["car"]["spec"])
    ));
    if let Some(v) = res["verdict"].as_str() {
        h.push_str(&format!(
            "<h2>Verdict: <span class=\"{v}\">{v}</span></h2>\n"
        ));
    }
    h.push_str("<h2>Metrics</h2>\n<table>\n");
    for (k, u) in res["units"].as_object().into_iter().flatten() {
        if !res[k].is_null() || res.get(k).is_some() {
            h.push_str(&format!(
                "<tr><td>{}</td><td class=\"num\">{}</td><td>{}</td></tr>\n",
                esc(k),
                cell(&res[k]),
                esc(u.as_str().unwrap_or(""))
            ));
        }
    }
    h.push_str("</table>\n");
    if let Some(f) = res["failed"].as_array().filter(|f| !f.is_empty()) {
        h.push_str("<h2>Failed</h2>\n");
        h.push_str(&table(f));
    }
    if let Some(cars) = res["cars"].as_object() {
        for (k, c) in cars {
            let v = c["verdict"].as_str().unwrap_or("?");
            h.push_str(&format!(
                "<h2>{} — <span class=\"{v}\">{v}</span></h2>\n",
                esc(k)
            ));
            if let Some(rows) = c["runs"].as_array() {
                h.push_str(&table(rows));
            }
        }
    }
    for key in ["runs", "frequency_response"] {
        if let Some(rows) = res[key].as_array() {
            h.push_str(&format!("<h2>{key}</h2>\n"));
            h.push_str(&table(rows));
        }
    }
    if let Some(d) = res["directions"].as_object() {
        for (k, v) in d {
            if let Some(rows) = v["points"].as_array() {
                h.push_str(&format!("<h2>{} points</h2>\n", esc(k)));
                h.push_str(&table(rows));
            }
        }
    }
    for s in svgs {
        h.push_str("<div>\n");
        h.push_str(s);
        h.push_str("\n</div>\n");
    }
    h.push_str("<h2>result.json</h2>\n<pre>");
    h.push_str(&esc(&serde_json::to_string_pretty(res).unwrap_or_default()));
    h.push_str("</pre>\n</body>\n</html>\n");
    h
}
