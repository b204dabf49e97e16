//! The jobs behind `symdyn simulate`, `compare-*` and `sweep`: load a scenario, apply the
//! command line's overrides, run it, and write CSV, plots and a summary.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::plot::{self, overlay, Panel, Series, DEG};
use crate::scenario::{self, Scenario};
use crate::sim::{self, Outcome};
use crate::vehicle::{Variant, CORNERS};

pub use crate::scenario::Overrides;

/// Loads `which` (embedded name or file) with `o` applied.
pub fn scenario(which: &str, o: &Overrides) -> Result<Scenario, String> {
    scenario::load_with(which, o)
}

/// Files written by a job.
#[derive(Clone, Debug, Default)]
pub struct Written {
    /// Paths.
    pub files: Vec<PathBuf>,
}

/// Runs `sc`, writes `DIR/<name>.csv` and its plots.
pub fn simulate(sc: &Scenario, dir: &Path, plots: bool) -> Result<(Outcome, Written), String> {
    let out = sim::run(sc).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut w = Written::default();
    w.files.push(out.write_csv(dir).map_err(|e| e.to_string())?);
    if plots {
        w.files.extend(plot::outcome(&out, dir)?);
    }
    Ok((out, w))
}

/// The label of the .tir row of `compare-tires`.
const TIR_LABEL: &str = "tir:PacejkaBook";
/// The .tir file of that row (MF 6.1 example of MFeval, BSD-3; its licence below).
const PACEJKA_BOOK_TIR: &str =
    include_str!("../../assets/tyres/mfeval-examples/PacejkaBook_Defaults.tir");
/// The licence that travels with the file.
const PACEJKA_BOOK_LICENSE: &str = include_str!("../../assets/tyres/mfeval-examples/LICENSE");

/// The curves of one tyre: F_y and M_z over alpha, F_x over kappa (CSV rows, report
/// line, plot series). `eval(alpha, kappa)` gives the outputs indexed by `outs`
/// (F_x, F_y, M_z).
#[allow(clippy::type_complexity)]
fn curves(
    label: &str,
    load: f64,
    eval: &dyn Fn(f64, f64) -> Result<Vec<f64>, String>,
    (ox, oy, om): (usize, usize, usize),
    csv: &mut String,
    report: &mut String,
    (fy, mz, fx): (&mut Vec<Series>, &mut Vec<Series>, &mut Vec<Series>),
) -> Result<(), String> {
    let (mut sy, mut sm, mut sx) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=120 {
        let a_deg = -15.0 + 30.0 * k as f64 / 120.0;
        let y = eval(a_deg.to_radians(), 0.0)?;
        sy.push((a_deg, y[oy]));
        sm.push((a_deg, y[om]));
        csv.push_str(&format!(
            "{label},{a_deg},0,{load},{},{},{}\n",
            y[ox], y[oy], y[om]
        ));
    }
    for k in 0..=120 {
        let kap = -1.0 + 2.0 * k as f64 / 120.0;
        let y = eval(0.0, kap)?;
        sx.push((kap, y[ox]));
        csv.push_str(&format!(
            "{label},0,{kap},{load},{},{},{}\n",
            y[ox], y[oy], y[om]
        ));
    }
    let peak = |v: &[(f64, f64)]| v.iter().fold(0.0_f64, |m, p| m.max(p.1.abs()));
    report.push_str(&format!(
        "{label:<16} at F_z = {load:.0} N: peak F_y {:.0} N, peak F_x {:.0} N, peak |M_z| {:.1} N m\n",
        peak(&sy),
        peak(&sx),
        peak(&sm)
    ));
    fy.push(Series {
        name: label.into(),
        points: sy,
    });
    mz.push(Series {
        name: label.into(),
        points: sm,
    });
    fx.push(Series {
        name: label.into(),
        points: sx,
    });
    Ok(())
}

/// `symdyn compare-tires`: the tyre curves at a load, and the 30 deg step steer and the
/// 50 km/h lane change with each tyre (Dugoff, Magic Formula, Calspan, and a .tir file).
pub fn compare_tires(dir: &Path, load: f64) -> Result<String, String> {
    if !(load.is_finite() && load >= 0.0) {
        return Err(format!(
            "--load must be a normal load of at least 0 N, got {load}"
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let tyres = [
        ("dugoff", "tyre_dugoff", Variant::Dugoff),
        ("magic_formula", "tyre_magic_formula", Variant::MagicFormula),
        ("calspan", "tyre_calspan", Variant::Calspan),
        (TIR_LABEL, "mf_tyre_eval", Variant::Tir),
    ];
    // The .tir row: a passenger-car tyre (MF 6.1, FNOMIN 4000 N, R0 0.3135 m) written
    // beside the results with its licence, so the runs read a real file.
    let tir_path = dir.join("PacejkaBook_Defaults.tir");
    crate::output::write_atomic(&tir_path, PACEJKA_BOOK_TIR.as_bytes())
        .and_then(|()| {
            crate::output::write_atomic(
                &dir.join("PacejkaBook_Defaults.LICENSE"),
                PACEJKA_BOOK_LICENSE.as_bytes(),
            )
        })
        .map_err(|e| format!("cannot write {}: {e}", tir_path.display()))?;
    let tir = crate::tyre::load(&tir_path).map_err(|e| e.to_string())?;
    let tir_p = tir.eval_params(1.0);
    let mut report = String::new();
    // Curves from the standalone tyre models.
    let mut csv = String::from("tyre,alpha [deg],kappa [1],F_z [N],F_x [N],F_y [N],M_z [N*m]\n");
    let mut fy = Vec::new();
    let mut mz = Vec::new();
    let mut fx = Vec::new();
    for (label, model, variant) in tyres {
        let info = symdyn_models::find(model).ok_or_else(|| format!("no model `{model}`"))?;
        if variant == Variant::Tir {
            // The file's tyre in the car's convention (alpha > 0 pushes left: ISO-W's -alpha).
            let eval = |alpha: f64, kappa: f64| {
                let n = tir.nominal();
                let y = tir.eval(
                    &tir_p,
                    &crate::tyre::OperatingPoint {
                        fz: load,
                        kappa,
                        alpha: -alpha,
                        ..n
                    },
                );
                Ok::<Vec<f64>, String>(vec![y[0], y[1], y[2]])
            };
            curves(
                label,
                load,
                &eval,
                (0, 1, 2),
                &mut csv,
                &mut report,
                (&mut fy, &mut mz, &mut fx),
            )?;
            continue;
        }
        let idx = |names: &[&str], n: &str| {
            names
                .iter()
                .position(|x| *x == n)
                .ok_or_else(|| format!("`{model}` has no `{n}`"))
        };
        let (ia, ik, iz) = (
            idx(info.input_names, "alpha")?,
            idx(info.input_names, "kappa")?,
            idx(info.input_names, "F_z")?,
        );
        let outs = (
            idx(info.output_names, "F_x")?,
            idx(info.output_names, "F_y")?,
            idx(info.output_names, "M_z")?,
        );
        let eval = |alpha: f64, kappa: f64| {
            let mut u = vec![0.0; info.n_inputs()];
            u[ia] = alpha;
            u[ik] = kappa;
            u[iz] = load;
            let mut y = vec![0.0; info.n_outputs()];
            (info.outputs)(0.0, info.x0, &u, info.param_defaults, &mut y)
                .map(|_| y)
                .map_err(|e| format!("{e:?}"))
        };
        curves(
            label,
            load,
            &eval,
            outs,
            &mut csv,
            &mut report,
            (&mut fy, &mut mz, &mut fx),
        )?;
    }
    let curves_csv = dir.join("compare_tires_curves.csv");
    crate::output::write_atomic(&curves_csv, csv.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", curves_csv.display()))?;
    let curves_png = dir.join("compare_tires_curves.png");
    let ax = |t: &str, x: &str, y: &str, s: Vec<Series>| Panel {
        title: t.into(),
        x_label: x.into(),
        y_label: y.into(),
        series: s,
    };
    plot::grid(
        &curves_png,
        &format!("tyre curves at F_z = {load:.0} N"),
        3,
        &[
            ax("lateral force (kappa = 0)", "alpha [deg]", "F_y [N]", fy),
            ax("longitudinal force (alpha = 0)", "kappa [1]", "F_x [N]", fx),
            ax(
                "aligning moment (kappa = 0)",
                "alpha [deg]",
                "M_z [N m]",
                mz,
            ),
        ],
    )?;
    // Manoeuvres.
    let mut rows = String::from("scenario,tyre");
    let mut header_done = false;
    for which in ["step_steer_30", "dlc50"] {
        let runs: Vec<(String, Outcome)> = tyres
            .par_iter()
            .map(|(label, _, v)| {
                let set = if *v == Variant::Tir {
                    let f = tir_path.display().to_string();
                    vec![("tyres.front".into(), f.clone()), ("tyres.rear".into(), f)]
                } else {
                    Vec::new()
                };
                let sc = scenario(
                    which,
                    &Overrides {
                        variant: Some(*v),
                        set,
                        ..Default::default()
                    },
                )?;
                Ok((label.to_string(), sim::run(&sc).map_err(|e| e.to_string())?))
            })
            .collect::<Result<_, String>>()?;
        for (label, o) in &runs {
            let ms = o.metrics();
            if !header_done {
                for m in &ms {
                    rows.push_str(&format!(",{} [{}]", m.name, m.unit));
                }
                rows.push('\n');
                header_done = true;
            }
            rows.push_str(&format!("{which},{label}"));
            for m in &ms {
                rows.push_str(&format!(",{}", m.value));
            }
            rows.push('\n');
            report.push_str(&format!(
                "{which:<14} {label:<16} peak r {:.2} deg/s, peak a_y {:.3} m/s^2, peak roll {:.3} deg, peak slip angle {:.2} deg{}\n",
                o.metric("peak_yaw_rate").unwrap_or(f64::NAN),
                o.metric("peak_a_y").unwrap_or(f64::NAN),
                o.metric("peak_roll").unwrap_or(f64::NAN),
                o.metric("peak_slip_angle").unwrap_or(f64::NAN),
                o.metric("gates_passed")
                    .map(|g| if g == 1.0 { ", gates passed" } else { ", gate FAILED" })
                    .unwrap_or("")
            ));
        }
        let refs: Vec<(String, &Outcome)> = runs.iter().map(|(l, o)| (l.clone(), o)).collect();
        let title = format!("{which}: Dugoff vs Magic Formula vs Calspan vs a .tir tyre");
        overlay(
            &refs,
            &dir.join(format!("compare_tires_{which}.png")),
            &title,
        )?;
        super::report::write(dir, &format!("compare_tires_{which}"), &title, &refs)?;
    }
    let summary = dir.join("compare_tires.csv");
    crate::output::write_atomic(&summary, rows.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", summary.display()))?;
    report.push_str(&format!(
        "wrote {}, {}, {}, {}/compare_tires_{{step_steer_30,dlc50}}.{{png,html}}\n",
        curves_csv.display(),
        curves_png.display(),
        summary.display(),
        dir.display()
    ));
    Ok(report)
}

/// Runs two cases of a scenario and writes an overlay plot, an HTML report of both and a
/// summary CSV; returns the outcomes.
fn pair(
    dir: &Path,
    stem: &str,
    title: &str,
    cases: [(&str, Scenario); 2],
) -> Result<Vec<(String, Outcome)>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let runs: Vec<(String, Outcome)> = cases
        .into_par_iter()
        .map(|(l, sc)| Ok((l.to_string(), sim::run(&sc).map_err(|e| e.to_string())?)))
        .collect::<Result<_, String>>()?;
    let refs: Vec<(String, &Outcome)> = runs.iter().map(|(l, o)| (l.clone(), o)).collect();
    overlay(&refs, &dir.join(format!("{stem}.png")), title)?;
    super::report::write(dir, stem, title, &refs)?;
    let mut csv = String::from("case");
    for m in runs[0].1.metrics() {
        csv.push_str(&format!(",{} [{}]", m.name, m.unit));
    }
    csv.push('\n');
    for (l, o) in &runs {
        csv.push_str(l);
        for m in o.metrics() {
            csv.push_str(&format!(",{}", m.value));
        }
        csv.push('\n');
    }
    let path = dir.join(format!("{stem}.csv"));
    crate::output::write_atomic(&path, csv.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(runs)
}

/// `symdyn compare-roll-centre`: h_phi = h - h_rc (the model) against h_phi = h
/// (h_rc = 0) in the 180 deg step steer at 50 km/h.
pub fn compare_roll_centre(dir: &Path) -> Result<String, String> {
    let base = Overrides {
        set: vec![("speed_kmh".into(), "50".into())],
        ..Default::default()
    };
    let with = scenario("step_steer_180", &base)?;
    let mut without = with.clone();
    without.params.insert("h_rc".into(), 0.0);
    let runs = pair(
        dir,
        "compare_roll_centre",
        "180 deg step steer at 50 km/h: roll axis at h_rc = 0.125 m vs at the ground",
        [("h_phi = h - h_rc", with), ("h_phi = h", without)],
    )?;
    let mut s = String::new();
    for (l, o) in &runs {
        let ix = o.ix;
        let last = o.trace.t.len() - 1;
        let fz: Vec<String> = (0..4)
            .map(|k| format!("{} {:.0}", CORNERS[k], o.trace.y[last][ix.f_z[k]]))
            .collect();
        s.push_str(&format!(
            "{l:<18} peak roll {:.3} deg, steady roll {:.3} deg, final F_z [N]: {}\n",
            o.metric("peak_roll").unwrap_or(f64::NAN),
            o.trace.x[last][ix.phi] * DEG,
            fz.join(", ")
        ));
    }
    s.push_str(&format!(
        "wrote {0}/compare_roll_centre.{{png,csv,html}}\n",
        dir.display()
    ));
    Ok(s)
}

/// The peak roll angle and rate with ARC off and on, and their reductions, for one
/// scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct ArcComparison {
    /// Scenario name.
    pub scenario: String,
    /// Peak |phi| off, on \[deg\].
    pub roll: (f64, f64),
    /// Peak |dphi| off, on [deg/s].
    pub roll_rate: (f64, f64),
}

impl ArcComparison {
    /// Reduction of the peak roll angle [%].
    pub fn roll_reduction(&self) -> f64 {
        100.0 * (1.0 - self.roll.1 / self.roll.0)
    }
    /// Reduction of the peak roll rate [%].
    pub fn rate_reduction(&self) -> f64 {
        100.0 * (1.0 - self.roll_rate.1 / self.roll_rate.0)
    }
}

/// `symdyn compare-arc`: the 180 deg step steer and the 80 km/h lane change, ARC off
/// and on.
pub fn compare_arc(
    dir: &Path,
    variant: Option<Variant>,
) -> Result<(String, Vec<ArcComparison>), String> {
    let mut s = String::new();
    let mut all = Vec::new();
    for which in ["step_steer_180", "dlc80"] {
        let mk = |on: bool| {
            scenario(
                which,
                &Overrides {
                    variant,
                    arc: Some(on),
                    ..Default::default()
                },
            )
        };
        let runs = pair(
            dir,
            &format!("compare_arc_{which}"),
            &format!("{which}: active roll control off vs on"),
            [("ARC off", mk(false)?), ("ARC on", mk(true)?)],
        )?;
        let m = |k: usize, n: &str| runs[k].1.metric(n).unwrap_or(f64::NAN);
        let c = ArcComparison {
            scenario: which.to_string(),
            roll: (m(0, "peak_roll"), m(1, "peak_roll")),
            roll_rate: (m(0, "peak_roll_rate"), m(1, "peak_roll_rate")),
        };
        s.push_str(&format!(
            "{which:<15} peak roll {:.3} -> {:.3} deg ({:.1}% less), peak roll rate {:.2} -> {:.2} deg/s ({:.1}% less){}\n",
            c.roll.0,
            c.roll.1,
            c.roll_reduction(),
            c.roll_rate.0,
            c.roll_rate.1,
            c.rate_reduction(),
            runs[1]
                .1
                .metric("gates_passed")
                .map(|g| if g == 1.0 { "; gates passed with ARC" } else { "; gate FAILED with ARC" })
                .unwrap_or("")
        ));
        all.push(c);
    }
    s.push_str(&format!(
        "wrote {0}/compare_arc_step_steer_180.{{png,csv,html}}, {0}/compare_arc_dlc80.{{png,csv,html}}\n",
        dir.display()
    ));
    Ok((s, all))
}

pub use crate::sweep::{Axis as Sweep, CaseResult, MAX_CASES};

/// `symdyn sweep`: every case of `grid` in parallel (or those of `shard`), one summary
/// row per case into `DIR/<scenario>_sweep_<keys>.csv` (a shard: `DIR/shard-K-of-N.csv`
/// and its manifest). Returns the path and the cases' outcomes (errors become rows with
/// the message).
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    which: &str,
    grid: &crate::sweep::Grid,
    shard: Option<crate::sweep::Shard>,
    o: &Overrides,
    dir: &Path,
    progress: bool,
    lanes: Option<usize>,
) -> Result<(PathBuf, Vec<CaseResult>), String> {
    use crate::sweep;
    // Check the keys once, before spending time on the cases.
    let name = sweep::check(which, o, grid)?;
    let lanes = match lanes {
        None => sweep::default_lanes(which, o, grid),
        Some(w) if w == 1 || w == crate::vehicle::LANES => w,
        Some(w) => {
            return Err(format!(
                "--lanes {w}: 1 (each case alone) or {} (cases as the lanes of one ensemble)",
                crate::vehicle::LANES
            ))
        }
    };
    let range = shard.map_or(0..grid.len(), |s| s.range(grid.len()));
    let bar = if progress {
        indicatif::ProgressBar::new(range.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} cases, {elapsed} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let first = range.start;
    // Blocks of `lanes` cases, one ensemble each, in parallel; the order is the grid's.
    let blocks: Vec<std::ops::Range<usize>> = range
        .clone()
        .step_by(lanes)
        .map(|i| i..(i + lanes).min(range.end))
        .collect();
    let results: Vec<CaseResult> = blocks
        .into_par_iter()
        .map(|b| {
            let n = b.len() as u64;
            let r = sweep::run_cases(which, o, grid, b, lanes);
            bar.inc(n);
            r
        })
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect();
    bar.finish_and_clear();
    let path = match shard {
        Some(s) => {
            let manifest = sweep::Manifest {
                scenario: name,
                source: which.to_string(),
                set: o.set.clone(),
                grid: grid.clone(),
                shard: s,
                cases: grid.len(),
                first,
                end: range.end,
                failed: results.iter().filter(|r| r.is_err()).count(),
            };
            sweep::write_shard(dir, &manifest, &results)?
        }
        None => {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
            let path = dir.join(grid.file_name(&name));
            let bytes = sweep::csv(grid, first, &results)?;
            crate::output::write_atomic(&path, &bytes)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            path
        }
    };
    Ok((path, results))
}
