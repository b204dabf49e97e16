//! PNG plots (plotters, bitmap backend). The font is compiled in (`assets/DejaVuSans.ttf`,
//! drawn with ab_glyph), so plots need no system fonts and look the same everywhere.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::control::{Course, GateCheck};
use crate::sim::Outcome;
use crate::vehicle::CORNERS;

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Line colours, in series order.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    // Brown, not orange: orange is the cones' colour in the track plot.
    RGBColor(140, 86, 75),
    RGBColor(60, 60, 60),
];

/// Registers the compiled-in font as plotters' "sans-serif". Plotting with the
/// `ab_glyph` feature needs it; criterion's reports draw with the same plotters, so the
/// benches call this first.
pub fn register_fonts() {
    font();
}

fn font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType file checked in with the code.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
}

/// One chart of a grid.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label (with unit).
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
}

fn range(points: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = points
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-9 + 1e-6 * hi.abs().max(lo.abs()));
    (lo - pad, hi + pad)
}

/// A tick label as a reader writes it: `-500`, `0.25`, `1e-5`, never `-500.0` or
/// `0.30000000000000004` (plotters prints every tick of a float axis with a `.0` or its
/// full representation). On an axis `span` long, a tick that rounding moved off zero
/// (6.9e-18 on an axis from -0.04 to 0.06) reads as 0.
fn tick_on(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() {
            "0".into()
        } else {
            format!("{v}")
        };
    }
    let a = v.abs();
    if !(1e-4..1e6).contains(&a) {
        let s = format!("{v:.3e}");
        // 1.500e-5 -> 1.5e-5
        return match s.split_once('e') {
            Some((m, e)) => {
                let m = m.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{e}")
            }
            None => s,
        };
    }
    // Six significant digits, then trailing zeros dropped.
    let decimals = (5 - a.log10().floor() as i32).clamp(0, 10) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// `title` at the largest size from `size` down to 12 px that fits `width` pixels; a
/// title that does not fit even then loses its start (a long path keeps its file name)
/// behind an ellipsis.
fn fitted_title<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    size: u32,
    width: u32,
) -> (String, u32) {
    let fits = |t: &str, sz: u32| {
        area.estimate_text_size(t, &("sans-serif", sz).into_text_style(area))
            .map(|(w, _)| w + 16 <= width)
            .unwrap_or(true)
    };
    for sz in (12..=size).rev() {
        if fits(title, sz) {
            return (title.to_string(), sz);
        }
    }
    let chars: Vec<char> = title.chars().collect();
    for skip in 1..chars.len() {
        let t: String = std::iter::once('…')
            .chain(chars[skip..].iter().copied())
            .collect();
        if fits(&t, 12) {
            return (t, 12);
        }
    }
    (title.to_string(), 12)
}

/// The place for a legend of `n` entries that covers the fewest points of `series` (a
/// corner where one is free)
/// (in the chart's data range `x`, `y`): the legend is about a third of the width and
/// 7 % of the height per entry.
fn legend_corner(series: &[Series], x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let n = series.len().max(1) as f64;
    let (w, h) = (
        0.36 * (x.1 - x.0),
        ((0.085 * n) + 0.06).min(0.9) * (y.1 - y.0),
    );
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            (x.1 - w, x.1),
            (y.1 - h, y.1),
        ),
        (
            SeriesLabelPosition::UpperLeft,
            (x.0, x.0 + w),
            (y.1 - h, y.1),
        ),
        (
            SeriesLabelPosition::LowerRight,
            (x.1 - w, x.1),
            (y.0, y.0 + h),
        ),
        (
            SeriesLabelPosition::LowerLeft,
            (x.0, x.0 + w),
            (y.0, y.0 + h),
        ),
        (
            SeriesLabelPosition::MiddleRight,
            (x.1 - w, x.1),
            (0.5 * (y.0 + y.1) - 0.5 * h, 0.5 * (y.0 + y.1) + 0.5 * h),
        ),
        (
            SeriesLabelPosition::MiddleLeft,
            (x.0, x.0 + w),
            (0.5 * (y.0 + y.1) - 0.5 * h, 0.5 * (y.0 + y.1) + 0.5 * h),
        ),
        (
            SeriesLabelPosition::UpperMiddle,
            (0.5 * (x.0 + x.1 - w), 0.5 * (x.0 + x.1 + w)),
            (y.1 - h, y.1),
        ),
        (
            SeriesLabelPosition::LowerMiddle,
            (0.5 * (x.0 + x.1 - w), 0.5 * (x.0 + x.1 + w)),
            (y.0, y.0 + h),
        ),
        (
            SeriesLabelPosition::MiddleMiddle,
            (0.5 * (x.0 + x.1 - w), 0.5 * (x.0 + x.1 + w)),
            (0.5 * (y.0 + y.1) - 0.5 * h, 0.5 * (y.0 + y.1) + 0.5 * h),
        ),
    ];
    let covered = |(xa, xb): (f64, f64), (ya, yb): (f64, f64)| {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0 >= xa && p.0 <= xb && p.1 >= ya && p.1 <= yb)
            .count()
    };
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, xs, ys) in corners {
        let c = covered(xs, ys);
        if c < best.0 {
            best = (c, pos);
        }
    }
    best.1
}

fn err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("cannot draw {}: {e:?}", path.display())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The pieces of a line at the vertices where, in pixels, it turns back by more than
/// 135°: plotters joins thick segments with unlimited miters, so a one-sample spike (an
/// engine speed at a gear change) would draw a long needle out of its panel.
fn pieces(px: &[(i32, i32)]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..px.len().saturating_sub(1) {
        let a = (
            (px[i].0 - px[i - 1].0) as f64,
            (px[i].1 - px[i - 1].1) as f64,
        );
        let b = (
            (px[i + 1].0 - px[i].0) as f64,
            (px[i + 1].1 - px[i].1) as f64,
        );
        let (na, nb) = (a.0.hypot(a.1), b.0.hypot(b.1));
        if na > 0.0 && nb > 0.0 && a.0 * b.0 + a.1 * b.1 < -0.7 * na * nb {
            out.push(start..i + 1);
            start = i;
        }
    }
    out.push(start..px.len());
    out
}

/// Draws each series as a labelled line in the palette's colours.
fn lines<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, series: &[Series]) -> Result<(), String> {
    for (k, s) in series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let px: Vec<(i32, i32)> = s.points.iter().map(|p| chart.backend_coord(p)).collect();
        chart
            .draw_series(
                pieces(&px)
                    .into_iter()
                    .map(|r| PathElement::new(s.points[r].to_vec(), color.stroke_width(2))),
            )
            .map_err(|e| format!("{e:?}"))?
            .label(&s.name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    Ok(())
}

/// Draws `panels` in a grid of `cols` columns into the PNG `path` (atomically).
pub fn grid(path: &Path, title: &str, cols: usize, panels: &[Panel]) -> Result<(), String> {
    crate::output::draw_atomic(path, |p| {
        font();
        let root = BitMapBackend::new(p, grid_size(cols, panels.len())).into_drawing_area();
        draw_grid(root, title, cols, panels)
            .map_err(|e| format!("cannot draw {}: {e}", p.display()))
    })
}

/// The same grid as SVG text (for the HTML report).
pub fn grid_svg(title: &str, cols: usize, panels: &[Panel]) -> Result<String, String> {
    font();
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, grid_size(cols, panels.len())).into_drawing_area();
        draw_grid(root, title, cols, panels)?;
    }
    Ok(svg)
}

fn grid_size(cols: usize, n: usize) -> (u32, u32) {
    let rows = n.div_ceil(cols.max(1));
    (620 * cols as u32, 360 * rows as u32 + 50)
}

fn draw_grid<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    cols: usize,
    panels: &[Panel],
) -> Result<(), String> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| format!("{err:?}");
    let rows = panels.len().div_ceil(cols.max(1));
    root.fill(&WHITE).map_err(e)?;
    let width = root.dim_in_pixel().0;
    let (title, size) = fitted_title(&root, title, 26, width);
    let root = root.titled(&title, ("sans-serif", size)).map_err(e)?;
    let areas = root.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(panels) {
        let (x0, x1) = range(
            panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0)),
        );
        let (y0, y1) = range(
            panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1)),
        );
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .x_label_formatter(&|v| tick_on(*v, x1 - x0))
            .y_label_formatter(&|v| tick_on(*v, y1 - y0))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        lines(&mut chart, &panel.series)?;
        if panel.series.len() > 1 {
            chart
                .configure_series_labels()
                .position(legend_corner(&panel.series, (x0, x1), (y0, y1)))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(e)?;
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

/// The ground track of the wheels with the cones (lane change), into `path`
/// (atomically).
pub fn track(
    path: &Path,
    title: &str,
    tracks: &[Series],
    cones: &[(f64, f64)],
    knocked: &[(f64, f64)],
) -> Result<(), String> {
    crate::output::draw_atomic(path, |p| track_at(p, title, tracks, cones, knocked))
}

fn track_at(
    path: &Path,
    title: &str,
    tracks: &[Series],
    cones: &[(f64, f64)],
    knocked: &[(f64, f64)],
) -> Result<(), String> {
    font();
    let e = err(path);
    let root = BitMapBackend::new(path, (1400, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (x0, x1) = range(
        cones
            .iter()
            .map(|c| c.0)
            .chain(tracks.iter().flat_map(|s| s.points.iter().map(|p| p.0))),
    );
    let (y0, y1) = range(
        cones
            .iter()
            .map(|c| c.1)
            .chain(tracks.iter().flat_map(|s| s.points.iter().map(|p| p.1))),
    );
    let (title, size) = fitted_title(&root, title, 22, 1400);
    let mut chart = ChartBuilder::on(&root)
        .caption(&title, ("sans-serif", size))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (y0 - 0.5)..(y1 + 0.5))
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .x_label_formatter(&|v| tick_on(*v, x1 - x0))
        .y_label_formatter(&|v| tick_on(*v, y1 - y0))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(&e)?;
    let orange = RGBColor(255, 127, 14);
    chart
        .draw_series(
            cones
                .iter()
                .map(|&(x, y)| TriangleMarker::new((x, y), 6, orange.filled())),
        )
        .map_err(&e)?
        .label("cones")
        .legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, orange.filled()));
    lines(&mut chart, tracks).map_err(|m| format!("cannot draw {}: {m}", path.display()))?;
    if !knocked.is_empty() {
        chart
            .draw_series(
                knocked
                    .iter()
                    .map(|&(x, y)| Cross::new((x, y), 6, RED.stroke_width(2))),
            )
            .map_err(&e)?
            .label("wheel outside the lane")
            .legend(|(x, y)| Cross::new((x + 9, y), 6, RED.stroke_width(2)));
    }
    let mut all = tracks.to_vec();
    all.push(Series {
        name: String::new(),
        points: cones.to_vec(),
    });
    chart
        .configure_series_labels()
        .position(legend_corner(&all, (x0, x1), (y0 - 0.5, y1 + 0.5)))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The layout of a run's figures: which panels, which series, in which units.

/// Degrees per radian.
pub const DEG: f64 = 180.0 / std::f64::consts::PI;

/// One time series of a run: `f(row)`.
pub fn series(o: &Outcome, name: &str, f: impl Fn(usize) -> f64) -> Series {
    Series {
        name: name.to_string(),
        points: (0..o.trace.t.len()).map(|i| (o.trace.t[i], f(i))).collect(),
    }
}

fn panel(title: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        series,
    }
}

/// The standard panels of a run (one series each, or one per corner).
pub fn panels(o: &Outcome, label: &str) -> Vec<Panel> {
    let ix = o.ix;
    let tr = &o.trace;
    let corners = |f: &dyn Fn(usize, usize) -> f64| -> Vec<Series> {
        (0..4)
            .map(|k| series(o, &format!("{label}{}", CORNERS[k]), |i| f(i, k)))
            .collect()
    };
    let mut v = vec![
        panel(
            "steering-wheel angle",
            "delta_sw [deg]",
            vec![series(o, label, |i| tr.u[i][ix.delta_sw] * DEG)],
        ),
        panel(
            "speed",
            "v_x [km/h]",
            vec![series(o, label, |i| tr.x[i][ix.v_x] * 3.6)],
        ),
        panel(
            "yaw rate",
            "r [deg/s]",
            vec![series(o, label, |i| tr.x[i][ix.r] * DEG)],
        ),
        panel(
            "lateral acceleration",
            "a_y [m/s^2]",
            vec![series(o, label, |i| tr.y[i][ix.a_y])],
        ),
        panel(
            "roll angle",
            "phi [deg]",
            vec![series(o, label, |i| tr.x[i][ix.phi] * DEG)],
        ),
        panel(
            "slip angles",
            "alpha [deg]",
            corners(&|i, k| tr.y[i][ix.alpha[k]] * DEG),
        ),
        panel(
            "lateral tyre forces",
            "F_y [N]",
            corners(&|i, k| tr.y[i][ix.f_y[k]]),
        ),
        panel(
            "normal tyre forces",
            "F_z [N]",
            corners(&|i, k| tr.y[i][ix.f_z[k]]),
        ),
    ];
    if !tr.beta_est.is_empty() {
        v.push(panel(
            "sideslip: estimate and truth",
            "beta [deg]",
            vec![
                series(o, &format!("{label}true"), |i| tr.y[i][ix.beta] * DEG),
                series(o, &format!("{label}estimated"), |i| tr.beta_est[i] * DEG),
            ],
        ));
    }
    v
}

/// Writes `<name>.png` (time histories) and, for a lane change, `<name>_path.png`.
pub fn outcome(o: &Outcome, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let name = &o.scenario.name;
    let mut files = Vec::new();
    let png = dir.join(format!("{name}.png"));
    let title = format!("{name}: {} ({})", o.scenario.description, o.model);
    grid(&png, &title, 2, &panels(o, ""))?;
    files.push(png);
    if let (Some(course), Some(gates)) = (&o.course, &o.gates) {
        let png = dir.join(format!("{name}_path.png"));
        files.push(png.clone());
        track_plot(o, course, gates, &png)?;
    }
    Ok(files)
}

fn track_plot(o: &Outcome, course: &Course, gates: &GateCheck, png: &Path) -> Result<(), String> {
    let ix = o.ix;
    let p = &o.params;
    let (a, b) = (p[ix.p_a], p[ix.p_b]);
    let (tf, tr) = (0.5 * p[ix.p_t_f], 0.5 * p[ix.p_t_r]);
    let offsets = [(a, tf), (a, -tf), (-b, tr), (-b, -tr)];
    let mut tracks = Vec::new();
    let mut outside = Vec::new();
    let path_pts: Vec<(f64, f64)> = (0..=500)
        .map(|k| {
            let x = course.end * k as f64 / 500.0;
            (x, course.path_y(x))
        })
        .collect();
    tracks.push(Series {
        name: "reference path".into(),
        points: path_pts,
    });
    for (k, &(lx, ly)) in offsets.iter().enumerate() {
        let pts: Vec<(f64, f64)> = o
            .trace
            .x
            .iter()
            .map(|x| {
                let (s, c) = x[ix.psi].sin_cos();
                (x[ix.x] + lx * c - ly * s, x[ix.y] + lx * s + ly * c)
            })
            .collect();
        for &(px, py) in &pts {
            for r in &gates.results {
                let g = &r.gate;
                if px >= g.x0 && px <= g.x1 && (py < g.y_right || py > g.y_left) {
                    outside.push((px, py));
                }
            }
        }
        tracks.push(Series {
            name: format!("wheel {}", CORNERS[k]),
            points: pts,
        });
    }
    let verdict = if gates.passed() {
        "all gates passed"
    } else {
        "gate FAILED"
    };
    track(
        png,
        &format!(
            "{}: wheel tracks through the ISO 3888-1 course ({verdict})",
            o.scenario.name
        ),
        &tracks,
        &course.cones(),
        &outside,
    )
}

/// The panels of several runs overlaid (one series per run).
pub fn overlay_panels(runs: &[(String, &Outcome)]) -> Vec<Panel> {
    let mut merged: Vec<Panel> = Vec::new();
    for (label, o) in runs {
        let ps = panels(o, "");
        if merged.is_empty() {
            merged = ps
                .iter()
                .map(|p| Panel {
                    series: Vec::new(),
                    ..p.clone()
                })
                .collect();
        }
        for (m, p) in merged.iter_mut().zip(ps) {
            // Per-corner panels keep the front-left corner only, to stay readable.
            let Some(s) = p.series.into_iter().next() else {
                continue;
            };
            m.series.push(Series {
                name: if m.title.contains("tyre") || m.title.contains("slip") {
                    format!("{label} (fl)")
                } else {
                    label.clone()
                },
                ..s
            });
        }
    }
    merged
}

/// Overlays of several runs (one series per run) into `<stem>.png`.
pub fn overlay(runs: &[(String, &Outcome)], path: &Path, title: &str) -> Result<(), String> {
    grid(path, title, 2, &overlay_panels(runs))
}

/// The curves people look at for a tyre: Fy-alpha and Mz-alpha at three loads, Fx-kappa
/// at three loads, Fy against Fx at several slip angles (ISO-W). One PNG each in `dir`.
pub fn tyre_curves(t: &crate::tyre::Tyre, dir: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    // The file's name, not its path: a path runs off the image (the report keeps it).
    let name = Path::new(&t.path)
        .file_name()
        .map_or(t.path.clone(), |n| n.to_string_lossy().into_owned());
    let title = format!("{name} ({})", t.model.name());
    let mut files = Vec::new();
    for (name, pnl) in tyre_panels(t) {
        let path = dir.join(name);
        grid(&path, &title, 1, std::slice::from_ref(&pnl))?;
        files.push(path);
    }
    Ok(files)
}

/// The panels of [`tyre_curves`], each with the file name it is drawn to.
pub fn tyre_panels(t: &crate::tyre::Tyre) -> Vec<(&'static str, Panel)> {
    let p = t.eval_params(1.0);
    let n = t.nominal();
    let ys = |pt: crate::tyre::OperatingPoint| t.eval(&p, &pt);
    let loads = [0.5, 1.0, 1.5];
    let alphas: Vec<f64> = (0..=120)
        .map(|i| (i as f64 - 60.0) * 0.25_f64.to_radians())
        .collect();
    let kappas: Vec<f64> = (0..=120).map(|i| (i as f64 - 60.0) / 100.0).collect();
    let series_over = |xs: &[f64],
                       out: usize,
                       scale: f64,
                       f: &dyn Fn(f64, f64) -> crate::tyre::OperatingPoint| {
        loads
            .iter()
            .map(|&l| Series {
                name: format!("Fz = {:.0} N", l * n.fz),
                points: xs.iter().map(|&x| (x * scale, ys(f(l, x))[out])).collect(),
            })
            .collect::<Vec<_>>()
    };
    let lateral = |l: f64, a: f64| crate::tyre::OperatingPoint {
        fz: l * n.fz,
        alpha: a,
        ..n
    };
    let longitudinal = |l: f64, k: f64| crate::tyre::OperatingPoint {
        fz: l * n.fz,
        kappa: k,
        ..n
    };
    let deg = 180.0 / std::f64::consts::PI;
    let panel = |title: &str, x: &str, y: &str, series: Vec<Series>| Panel {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
    };
    let combined: Vec<Series> = [1.0_f64, 2.0, 4.0, 8.0]
        .iter()
        .map(|&a| Series {
            name: format!("alpha = {a} deg"),
            points: kappas
                .iter()
                .map(|&k| {
                    let y = ys(crate::tyre::OperatingPoint {
                        kappa: k,
                        alpha: a.to_radians(),
                        ..n
                    });
                    (y[0], y[1])
                })
                .collect(),
        })
        .collect();
    let plots = [
        (
            "fy_alpha.png",
            panel(
                "Fy - alpha",
                "alpha [deg]",
                "Fy [N]",
                series_over(&alphas, 1, deg, &lateral),
            ),
        ),
        (
            "mz_alpha.png",
            panel(
                "Mz - alpha",
                "alpha [deg]",
                "Mz [N m]",
                series_over(&alphas, 2, deg, &lateral),
            ),
        ),
        (
            "fx_kappa.png",
            panel(
                "Fx - kappa",
                "kappa [-]",
                "Fx [N]",
                series_over(&kappas, 0, 1.0, &longitudinal),
            ),
        ),
        (
            "fy_fx.png",
            panel(
                "Fy against Fx (kappa swept, FNOMIN)",
                "Fx [N]",
                "Fy [N]",
                combined,
            ),
        ),
    ];
    plots.into()
}

/// The panels of a UW-SBEL car's run: path, speeds, accelerations, yaw and roll rates,
/// wheel speeds, gear and engine speed; with `theirs` (their output file's columns) as
/// a second line in each.
pub fn lfdm_panels(
    trace: &crate::lfdm::Trace,
    theirs: Option<&std::collections::BTreeMap<String, Vec<f64>>>,
) -> Vec<Panel> {
    let t = trace.column("time").unwrap_or_default();
    let line = |name: &str, col: &str, scale: f64| -> Vec<Series> {
        let mut v = Vec::new();
        if let Some(c) = trace.column(col) {
            v.push(Series {
                name: format!("{name} (symdyn)"),
                points: t.iter().zip(&c).map(|(&a, &b)| (a, b * scale)).collect(),
            });
        }
        if let Some(th) = theirs {
            if let (Some(tt), Some(c)) = (th.get("time"), th.get(col)) {
                v.push(Series {
                    name: format!("{name} (UW-SBEL)"),
                    points: tt.iter().zip(c).map(|(&a, &b)| (a, b * scale)).collect(),
                });
            }
        }
        v
    };
    let panel = |title: &str, y: &str, series: Vec<Series>| Panel {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        series,
    };
    let x = trace.column("x").unwrap_or_default();
    let y = trace.column("y").unwrap_or_default();
    let mut path = vec![Series {
        name: "symdyn".into(),
        points: x.iter().zip(&y).map(|(&a, &b)| (a, b)).collect(),
    }];
    if let Some(th) = theirs {
        if let (Some(a), Some(b)) = (th.get("x"), th.get("y")) {
            path.push(Series {
                name: "UW-SBEL".into(),
                points: a.iter().zip(b).map(|(&a, &b)| (a, b)).collect(),
            });
        }
    }
    let deg = 180.0 / std::f64::consts::PI;
    vec![
        Panel {
            title: "Path".into(),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: path,
        },
        panel("Longitudinal speed", "vx [m/s]", line("vx", "vx", 1.0)),
        panel("Lateral speed", "vy [m/s]", line("vy", "vy", 1.0)),
        panel(
            "Lateral acceleration (their vdot)",
            "ay [m/s^2]",
            line("ay", "ay", 1.0),
        ),
        panel("Yaw rate", "r [deg/s]", line("yaw rate", "yaw_rate", deg)),
        panel("Roll angle", "roll [deg]", line("roll", "roll", deg)),
        panel(
            "Wheel speeds",
            "omega [rad/s]",
            [("lf", "wlf"), ("rf", "wrf"), ("lr", "wlr"), ("rr", "wrr")]
                .iter()
                .flat_map(|(n, c)| line(n, c, 1.0))
                .collect(),
        ),
        panel(
            "Engine speed",
            "omega [rad/s]",
            line("engine", "engine_omega", 1.0),
        ),
        panel("Gear", "gear", line("gear", "current_gear", 1.0)),
    ]
}

/// Draws `DIR/NAME.png`: the panels of [`lfdm_panels`].
pub fn lfdm(trace: &crate::lfdm::Trace, dir: &Path) -> Result<PathBuf, String> {
    let path = dir.join(format!("{}.png", trace.name));
    let title = format!("{} ({})", trace.name, trace.model.name());
    grid(&path, &title, 3, &lfdm_panels(trace, None))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_cut_where_they_turn_back() {
        // A one-sample spike: cut at its top and at its foot, where the line turns back.
        let px = [(0, 100), (10, 90), (11, 0), (12, 90), (20, 80)];
        assert_eq!(pieces(&px), vec![0..3, 2..4, 3..5]);
        assert_eq!(pieces(&[(0, 0), (5, 5), (10, 10)]), vec![0..3]);
        assert_eq!(pieces(&[]), vec![0..0]);
    }

    #[test]
    fn ticks_read_as_written() {
        for (v, s) in [
            (-500.0, "-500"),
            (0.0, "0"),
            (-0.0, "0"),
            (0.30000000000000004, "0.3"),
            (2.5, "2.5"),
            (-0.05, "-0.05"),
            (15.0, "15"),
            (123456.0, "123456"),
            (1.5e-5, "1.5e-5"),
            (2.0e7, "2e7"),
            (0.0001, "0.0001"),
            (-1e-12, "-1e-12"),
        ] {
            assert_eq!(tick_on(v, 0.0), s, "{v}");
        }
        assert_eq!(tick_on(6.938893903907228e-18, 0.1), "0");
        assert_eq!(tick_on(0.02, 0.1), "0.02");
    }

    #[test]
    fn a_long_title_fits_the_image() {
        font();
        let mut svg = String::new();
        let root = SVGBackend::with_string(&mut svg, (620, 410)).into_drawing_area();
        let long =
            "assets/tyres/mfeval-examples/some/deep/folder/PacejkaBook_Defaults.tir (MF 6.1)";
        let (t, size) = fitted_title(&root, long, 26, 620);
        let (w, _) = root
            .estimate_text_size(&t, &("sans-serif", size).into_text_style(&root))
            .unwrap();
        assert!(w <= 620, "{t} at {size} px is {w} px wide");
        assert!(t.ends_with("PacejkaBook_Defaults.tir (MF 6.1)"), "{t}");
        let (short, size) = fitted_title(&root, "dlc80", 26, 620);
        assert_eq!((short.as_str(), size), ("dlc80", 26));
    }
}
