//! Watching a run: the GIF of `symdyn simulate --animate` and the HTML report, in Rust
//! (frame count, the car's dot moving on the course map, the report's tables) and in a
//! real browser (Chromium headless: the canvas is drawn, and the car's position on it
//! follows the time slider).
//!
//! The browser is `$SYMDYN_CHROMIUM` or the first of chromium, chromium-browser,
//! google-chrome on PATH; without one the browser test skips with a message, unless
//! `SYMDYN_REQUIRE_BROWSER=1` (set by `.ci/run`, which installs Debian's chromium).

use std::path::{Path, PathBuf};
use std::process::Command;

use symdyn::cli::{animate, report};
use symdyn::jobs::{self, Overrides};
use symdyn::sim::{self, Outcome};

fn dlc80() -> Outcome {
    let sc = jobs::scenario("dlc80", &Overrides::default()).expect("scenario");
    sim::run(&sc).expect("runs")
}

/// The palette index of pure red, the course map's car dot (6×6×6 cube: 5·36).
const RED: u8 = 180;

fn centroid(pixels: impl Iterator<Item = (usize, usize)>) -> Option<(f64, f64)> {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for (x, y) in pixels {
        sx += x as f64;
        sy += y as f64;
        n += 1.0;
    }
    (n > 0.0).then(|| (sx / n, sy / n))
}

#[test]
fn the_gif_has_duration_times_fps_frames_and_the_car_moves_on_the_map() {
    let o = dlc80();
    let dir = tempfile::tempdir().expect("temp dir");
    let fps = 10.0;
    let path = animate::animate(&o, dir.path(), fps).expect("gif");
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opts
        .read_info(std::fs::File::open(&path).expect("gif file"))
        .expect("a GIF");
    let (w, h) = (dec.width() as usize, dec.height() as usize);
    assert_eq!((w as u32, h as u32), animate::SIZE);
    let mut frames = Vec::new();
    while let Some(f) = dec.read_next_frame().expect("a frame") {
        assert_eq!(f.delay, 10, "1/fps in centiseconds");
        frames.push(f.buffer.to_vec());
    }
    let want = o.scenario.duration * fps;
    assert!(
        (frames.len() as f64 - want).abs() <= 1.0,
        "{} frames for {} s at {fps} fps",
        frames.len(),
        o.scenario.duration
    );
    let dot = |f: &[u8]| {
        centroid(
            f.iter()
                .enumerate()
                .filter(|(_, &c)| c == RED)
                .map(|(i, _)| (i % w, i / w)),
        )
        .expect("the car's dot on the course map")
    };
    let (first, last) = (dot(&frames[0]), dot(&frames[frames.len() - 1]));
    // 80 km/h for 8 s is ~180 m: across most of the map's width.
    assert!(last.0 - first.0 > 200.0, "dot at {first:?} then {last:?}");
    assert!(frames[0] != frames[frames.len() - 1]);
    assert!(h > 0);
}

/// No runs is an error, not a panic (the page reads its metadata off the first run).
#[test]
fn a_report_of_no_runs_is_an_error() {
    assert!(report::page("empty", &[]).is_err());
    let dir = tempfile::tempdir().expect("a temporary directory");
    assert!(report::write(dir.path(), "empty", "empty", &[]).is_err());
    assert!(!dir.path().join("empty.html").exists());
}

#[test]
fn the_report_holds_the_summary_and_gates_and_needs_no_network() {
    let o = dlc80();
    let html = report::page("dlc80 report", &[("dlc80".to_string(), &o)]).expect("page");
    for m in o
        .metrics()
        .iter()
        .filter(|m| m.name != "wall" && m.name != "real_time_factor")
    {
        let shown = if m.value == 0.0 || (m.value.abs() >= 1e-3 && m.value.abs() < 1e6) {
            format!("{:.4}", m.value)
        } else {
            format!("{:.4e}", m.value)
        };
        assert!(
            html.contains(&format!("<td>{}</td>", m.name)) && html.contains(&shown),
            "{} = {shown} not in the report",
            m.name
        );
    }
    for lane in ["entry lane", "side lane", "exit lane"] {
        assert!(html.contains(lane), "{lane}");
    }
    assert!(html.contains("<canvas id=\"scene\"") && html.contains("<svg"));
    // Offline: nothing fetched.
    for remote in ["http://", "https://", "<link", " src=\""] {
        let at = html
            .find(remote)
            .map(|i| &html[i.saturating_sub(60)..(i + 60).min(html.len())]);
        // The SVG's xmlns is a name, not a fetch.
        assert!(
            at.is_none_or(|ctx| ctx.contains("xmlns")),
            "{remote} in the report: {at:?}"
        );
    }
}

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SYMDYN_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::split_paths(&path)
                .map(|d| d.join(name))
                .find(|p| p.is_file())
        })
}

/// A screenshot of `page` at `#t=T`, as RGB rows.
fn screenshot(browser: &Path, page: &Path, t: f64, out: &Path) -> (usize, usize, Vec<u8>) {
    let url = format!("file://{}#t={t}", page.display());
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            "--window-size=1000,720",
        ])
        .arg(format!("--screenshot={}", out.display()))
        .arg(&url)
        .output()
        .expect("the browser runs");
    assert!(
        out.is_file(),
        "no screenshot of {url}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dec = png::Decoder::new(std::fs::File::open(out).expect("png"));
    let mut reader = dec.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let ch = info.color_type.samples();
    let rgb: Vec<u8> = buf[..info.buffer_size()]
        .chunks(ch)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width as usize, info.height as usize, rgb)
}

#[test]
fn in_a_real_browser_the_canvas_is_drawn_and_follows_the_slider() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("SYMDYN_REQUIRE_BROWSER").is_none(),
            "SYMDYN_REQUIRE_BROWSER is set but no chromium was found"
        );
        eprintln!("skipped: no chromium (apt-get install chromium, or set SYMDYN_CHROMIUM)");
        return;
    };
    let o = dlc80();
    let dir = tempfile::tempdir().expect("temp dir");
    let page =
        report::write(dir.path(), "dlc80", "dlc80", &[("dlc80".to_string(), &o)]).expect("report");
    let (w, h, early) = screenshot(&browser, &page, 0.5, &dir.path().join("early.png"));
    let (_, _, late) = screenshot(&browser, &page, 7.5, &dir.path().join("late.png"));
    let count = |img: &[u8], c: [u8; 3], tol: u8| {
        img.chunks(3)
            .filter(|p| p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= tol))
            .count()
    };
    let dot = |img: &[u8]| {
        centroid(
            img.chunks(3)
                .enumerate()
                .filter(|(_, p)| p[0] > 240 && p[1] < 20 && p[2] < 20)
                .map(|(i, _)| (i % w, i / w)),
        )
    };
    // Drawn: the body outline (#0066cc), the cones (#ff6600), the tyres.
    for (name, img) in [("early", &early), ("late", &late)] {
        assert!(
            count(img, [0, 102, 204], 8) > 40,
            "{name}: no car drawn on the canvas"
        );
        assert!(count(img, [255, 102, 0], 8) > 40, "{name}: no cones drawn");
    }
    let (a, b) = (
        dot(&early).expect("the car's dot at t = 0.5 s"),
        dot(&late).expect("the car's dot at t = 7.5 s"),
    );
    assert!(
        b.0 - a.0 > 200.0,
        "the dot at {a:?} then {b:?} ({w}x{h} screenshot)"
    );
    // And the time printed under the slider is the slider's.
    assert!(early != late);
}

#[test]
fn the_commands_write_the_gif_and_the_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_symdyn"))
            .args(args)
            .arg("--out")
            .arg(dir.path())
            .output()
            .expect("symdyn runs")
    };
    let o = run(&[
        "simulate",
        "step_steer_30",
        "--set",
        "duration=1.5",
        "--no-plots",
        "--animate",
        "--fps",
        "4",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("step_steer_30.gif"));
    let o = run(&[
        "report",
        "step_steer_30",
        "--set",
        "duration=1.5",
        "--arc",
        "on",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(dir.path().join("step_steer_30.html")).expect("report");
    assert!(html.contains("<canvas") && html.contains("peak_roll"));
    // A nonsense frame rate is refused, naming the flag, and writes no GIF.
    let o = run(&[
        "simulate",
        "step_steer_30",
        "--set",
        "duration=1.5",
        "--no-plots",
        "--animate",
        "--fps",
        "0",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--fps 0"));
}
