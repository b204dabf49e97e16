//! `symdyn commonroad-init MODEL`: CommonRoad's `init_*` functions, the full initial state
//! of a CommonRoad model from its short one (`symdyn::commonroad::init`).

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `symdyn commonroad-init`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// ks, kst, st, std or mb (or commonroad_ks, ...).
    pub model: String,
    /// The short state, comma-separated: x,y,delta,v,psi (ks, kst) or
    /// x,y,delta,v,psi,psi_dot,beta (st, std, mb).
    #[arg(long, allow_hyphen_values = true)]
    pub state: String,
    /// KST: the trailer's hitch angle (rad).
    #[arg(long, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// CommonRoad vehicle 1-3 (4 for kst); without it the spec's defaults (vehicle 2,
    /// vehicle 4 for kst).
    #[arg(long)]
    pub vehicle: Option<u32>,
    /// A parameter file (TOML or JSON by name), applied after --vehicle.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// text (`name = value` lines) or json (`model`, `states`, `x0` in the model's order).
    #[arg(long, default_value = "text")]
    pub format: String,
}

impl Args {
    /// Prints the initial state.
    pub fn run(self) -> ExitCode {
        super::finish(self.job())
    }

    fn job(&self) -> Result<String, String> {
        let info = crate::commonroad::model(&self.model)?;
        let s: Vec<f64> = self
            .state
            .split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("--state: `{v}` is not a number"))
            })
            .collect::<Result<_, _>>()?;
        let mut p = match self.vehicle {
            Some(v) => crate::commonroad::vehicle_params(v, &self.model)?,
            None => info.param_defaults.to_vec(),
        };
        if let Some(f) = &self.params {
            for (k, v) in
                crate::params::load(f, info.param_names).map_err(|e| format!("--params {e}"))?
            {
                p[k] = v;
            }
        }
        let x = crate::commonroad::init(&self.model, &s, self.alpha, &p)?;
        match self.format.as_str() {
            "text" => Ok(info
                .state_names
                .iter()
                .zip(&x)
                .map(|(n, v)| format!("{n} = {v:?}\n"))
                .collect()),
            "json" => serde_json::to_string_pretty(&serde_json::json!({
                "model": info.name,
                "states": info.state_names,
                "x0": x,
            }))
            .map(|s| s + "\n")
            .map_err(|e| e.to_string()),
            f => Err(format!("--format {f}: text or json")),
        }
    }
}

/// Arguments of `symdyn commonroad-compare`.
#[derive(clap::Args, Debug)]
pub struct Compare {
    /// Scenarios of the 14-DOF car to drive commonroad_mb along.
    #[arg(long, value_delimiter = ',', default_value = "step_steer_30,dlc80")]
    pub scenarios: Vec<String>,
    /// CommonRoad vehicle (1-3) of commonroad_mb; the spec's defaults (vehicle 2)
    /// without it.
    #[arg(long)]
    pub vehicle: Option<u32>,
    /// Output directory.
    #[arg(short = 'o', long = "out", default_value = "out/commonroad")]
    pub out: PathBuf,
}

impl Compare {
    /// Runs each scenario on the 14-DOF car, drives commonroad_mb along it, writes the
    /// overlays, a CSV of the MB run per scenario and DIR/commonroad.html.
    pub fn run(self) -> ExitCode {
        super::finish(self.job())
    }

    fn job(&self) -> Result<String, String> {
        use crate::plot::{Panel, Series};
        let info = crate::commonroad::model("mb")?;
        let p = match self.vehicle {
            Some(v) => crate::commonroad::vehicle_params(v, "mb")?,
            None => info.param_defaults.to_vec(),
        };
        let deg = 180.0 / std::f64::consts::PI;
        let mut summary = String::new();
        let mut svgs = Vec::new();
        let mut files = Vec::new();
        std::fs::create_dir_all(&self.out)
            .map_err(|e| format!("cannot create {}: {e}", self.out.display()))?;
        for name in &self.scenarios {
            let sc = crate::jobs::scenario(name, &crate::scenario::Overrides::default())?;
            let o = crate::sim::run(&sc).map_err(|e| e.to_string())?;
            let d = crate::commonroad::drive(&o, &p)?;
            let ix = o.ix;
            let tr = &o.trace;
            let ours = |f: &dyn Fn(usize) -> f64| Series {
                name: format!("{} (14-DOF)", o.model),
                points: (0..tr.t.len()).map(|i| (tr.t[i], f(i))).collect(),
            };
            let theirs = |k: usize, s: f64| Series {
                name: "commonroad_mb".into(),
                points: d
                    .t
                    .iter()
                    .zip(&d.rows)
                    .map(|(t, r)| (*t, r[k] * s))
                    .collect(),
            };
            let panel = |title: &str, y: &str, a: Series, b: Series| Panel {
                title: title.into(),
                x_label: "t [s]".into(),
                y_label: y.into(),
                series: vec![a, b],
            };
            let i_s = o.params[ix.p_i_s];
            let panels = vec![
                panel(
                    "road-wheel angle",
                    "deg",
                    ours(&|i| tr.u[i][ix.delta_sw] / i_s * deg),
                    theirs(7, deg),
                ),
                panel(
                    "yaw rate",
                    "deg/s",
                    ours(&|i| tr.x[i][ix.r] * deg),
                    theirs(2, deg),
                ),
                panel(
                    "lateral acceleration",
                    "m/s^2",
                    ours(&|i| tr.y[i][ix.a_y]),
                    theirs(3, 1.0),
                ),
                panel(
                    "sideslip",
                    "deg",
                    ours(&|i| tr.y[i][ix.beta] * deg),
                    theirs(4, deg),
                ),
                panel(
                    "roll",
                    "deg",
                    ours(&|i| tr.x[i][ix.phi] * deg),
                    theirs(5, deg),
                ),
                Panel {
                    title: "path".into(),
                    x_label: "x [m]".into(),
                    y_label: "y [m]".into(),
                    series: vec![
                        Series {
                            name: format!("{} (14-DOF)", o.model),
                            points: tr.x.iter().map(|x| (x[ix.x], x[ix.y])).collect(),
                        },
                        Series {
                            name: "commonroad_mb".into(),
                            points: d.rows.iter().map(|r| (r[0], r[1])).collect(),
                        },
                    ],
                },
            ];
            let title =
                format!("{name}: the 14-DOF car and commonroad_mb on the same steer and speed");
            let png = self.out.join(format!("commonroad_{name}.png"));
            crate::plot::grid(&png, &title, 2, &panels)?;
            files.push(png);
            svgs.push(crate::plot::grid_svg(&title, 2, &panels)?);
            let csv = self.out.join(format!("commonroad_mb_{name}.csv"));
            let mut cols = vec!["t".to_string()];
            cols.extend(
                crate::commonroad::DRIVE_COLUMNS
                    .iter()
                    .map(|c| c.to_string()),
            );
            let mut w =
                crate::output::SeriesWriter::create(&csv, &cols).map_err(|e| e.to_string())?;
            for (t, r) in d.t.iter().zip(&d.rows) {
                let mut row = vec![*t];
                row.extend_from_slice(r);
                w.row(&row).map_err(|e| e.to_string())?;
            }
            w.finish().map_err(|e| e.to_string())?;
            files.push(csv);
            let peak = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0_f64, |m, x| m.max(x.abs()));
            summary.push_str(&format!(
                "{name}: peak yaw rate {:.2} / {:.2} deg/s, peak a_y {:.2} / {:.2} m/s^2, peak roll {:.2} / {:.2} deg (14-DOF / commonroad_mb)\n",
                peak(&mut tr.x.iter().map(|x| x[ix.r] * deg)),
                peak(&mut d.rows.iter().map(|r| r[2] * deg)),
                peak(&mut tr.y.iter().map(|y| y[ix.a_y])),
                peak(&mut d.rows.iter().map(|r| r[3])),
                peak(&mut tr.x.iter().map(|x| x[ix.phi] * deg)),
                peak(&mut d.rows.iter().map(|r| r[5] * deg)),
            ));
        }
        let mut html = String::from("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>14-DOF and CommonRoad MB</title>\n<style>body{font-family:sans-serif;margin:16px;max-width:1300px}svg{max-width:100%;height:auto}</style>\n</head>\n<body>\n<h1>The 14-DOF car and CommonRoad's multi-body model</h1>\n<p>commonroad_mb (model-spec/commonroad/, CommonRoad vehicle ");
        html.push_str(
            &self
                .vehicle
                .map_or("2, the defaults".to_string(), |v| v.to_string()),
        );
        html.push_str(") follows each 14-DOF run's road-wheel angle and speed.</p>\n<pre>");
        html.push_str(&summary);
        html.push_str("</pre>\n");
        for s in svgs {
            html.push_str("<div>\n");
            html.push_str(&s);
            html.push_str("\n</div>\n");
        }
        html.push_str("</body>\n</html>\n");
        files.push(crate::cli::report::write_page(
            &self.out,
            "commonroad",
            &html,
        )?);
        for f in files {
            summary.push_str(&format!("  wrote {}\n", f.display()));
        }
        Ok(summary)
    }
}
