//! PNG plots (plotters, bitmap backend). The font is compiled in (`assets/DejaVuSans.ttf`,
//! drawn with ab_glyph), so plots need no system fonts and look the same everywhere.

use std::path::Path;
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Line colours, in series order.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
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

fn err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("cannot draw {}: {e:?}", path.display())
}

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws each series as a labelled line in the palette's colours.
fn lines(
    chart: &mut Chart<'_, '_>,
    series: &[Series],
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    for (k, s) in series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(2),
            ))?
            .label(&s.name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    Ok(())
}

/// Draws `panels` in a grid of `cols` columns into the PNG `path`.
pub fn grid(path: &Path, title: &str, cols: usize, panels: &[Panel]) -> Result<(), String> {
    font();
    let rows = panels.len().div_ceil(cols.max(1));
    let size = (620 * cols as u32, 360 * rows as u32 + 50);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    let e = err(path);
    root.fill(&WHITE).map_err(&e)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(&e)?;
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
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(&e)?;
        lines(&mut chart, &panel.series).map_err(&e)?;
        if panel.series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(&e)?;
        }
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// The ground track of the wheels with the cones (lane change), into `path`.
pub fn track(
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
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (y0 - 0.5)..(y1 + 0.5))
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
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
    lines(&mut chart, tracks).map_err(&e)?;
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
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}
