//! `symdyn report`: one self-contained HTML page of one or more runs, which opens offline
//! in any browser. The animation is a `<canvas>` drawn by the page's own script from the
//! runs' scenes (embedded as JSON, the same [`Scene`] the GIF is drawn from), with
//! play/pause and a time slider; the time histories are inline SVG (plotters); the
//! summary and gate tables are HTML. Nothing is fetched: no fonts, no scripts, no images.
//!
//! `report.html#t=3.5` opens at t = 3.5 s (the browser test uses it to move the slider).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::animate::Scene;
use super::plot::{self, Panel, Series};
use crate::sim::Outcome;

/// At most this many points per SVG series (a 20 s run at 5 ms has 4,000): the page
/// stays small and the curves look the same.
const SVG_POINTS: usize = 800;

/// `s` escaped for HTML text and attributes.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `panels` with at most 800 points per series (the last one kept): what an
/// inline SVG needs.
pub fn thin(panels: Vec<Panel>) -> Vec<Panel> {
    panels
        .into_iter()
        .map(|p| Panel {
            series: p
                .series
                .into_iter()
                .map(|s| {
                    let step = s.points.len().div_ceil(SVG_POINTS).max(1);
                    let mut pts: Vec<(f64, f64)> = s.points.iter().copied().step_by(step).collect();
                    if let Some(last) = s.points.last() {
                        if pts.last() != Some(last) {
                            pts.push(*last);
                        }
                    }
                    Series { points: pts, ..s }
                })
                .collect(),
            ..p
        })
        .collect()
}

/// A number as the tables print it.
fn cell(v: f64) -> String {
    if v == 0.0 || (v.abs() >= 1e-3 && v.abs() < 1e6) {
        format!("{v:.4}")
    } else {
        format!("{v:.4e}")
    }
}

/// Writes `dir/<name>.html` of `runs` (label, outcome); returns its path.
pub fn write(
    dir: &Path,
    name: &str,
    title: &str,
    runs: &[(String, &Outcome)],
) -> Result<PathBuf, String> {
    if runs.is_empty() {
        return Err("a report needs at least one run".into());
    }
    write_page(dir, name, &page(title, runs)?)
}

/// The HTML text.
pub fn page(title: &str, runs: &[(String, &Outcome)]) -> Result<String, String> {
    let Some((_, first)) = runs.first() else {
        return Err("a report needs at least one run".into());
    };
    let scenes: Vec<Scene> = runs
        .iter()
        .map(|(label, o)| {
            let mut s = Scene::of(o, super::animate::DEFAULT_FPS)?;
            s.name = label.clone();
            Ok(s)
        })
        .collect::<Result<_, String>>()?;
    let panels = if runs.len() == 1 {
        plot::panels(first, "")
    } else {
        plot::overlay_panels(runs)
    };
    let svg = plot::grid_svg("time histories", 2, &thin(panels))?;
    let data = serde_json::to_string(&scenes).map_err(|e| e.to_string())?;
    // A `</script>` inside the JSON would end the element early.
    let data = data.replace("</", "<\\/");

    let mut h = head(title);
    let _ = writeln!(
        h,
        "<p class=\"meta\">{} · {} · {} · {:.0} km/h, {} s · symdyn {}</p>",
        esc(&first.scenario.description),
        first.model,
        first.method,
        first.scenario.speed_kmh,
        first.scenario.duration,
        env!("CARGO_PKG_VERSION")
    );
    h.push_str(
        "<section id=\"animation\">\n<canvas id=\"scene\" width=\"960\" height=\"440\"></canvas>\n\
         <div class=\"controls\"><button id=\"play\" type=\"button\">Play</button>\
         <input id=\"slider\" type=\"range\" min=\"0\" max=\"0\" value=\"0\" step=\"1\">\
         <span id=\"clock\"></span></div>\n</section>\n",
    );
    // Summary: one column per run.
    h.push_str("<h2>Summary</h2>\n<table id=\"summary\"><tr><th>metric</th><th>unit</th>");
    for (label, _) in runs {
        let _ = write!(h, "<th>{}</th>", esc(label));
    }
    h.push_str("</tr>\n");
    let metrics: Vec<Vec<crate::sim::Metric>> = runs.iter().map(|(_, o)| o.metrics()).collect();
    for m in &metrics[0] {
        let _ = write!(h, "<tr><td>{}</td><td>{}</td>", m.name, esc(m.unit));
        for ms in &metrics {
            let v = ms.iter().find(|x| x.name == m.name).map(|x| x.value);
            let _ = write!(
                h,
                "<td class=\"num\">{}</td>",
                v.map(cell).unwrap_or_default()
            );
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    // The readers' warnings (a .tir key absent or unknown) where the reader sees them.
    if runs.iter().any(|(_, o)| !o.warnings.is_empty()) {
        h.push_str("<h2>Warnings</h2>\n<ul id=\"warnings\">\n");
        for (label, o) in runs {
            for w in &o.warnings {
                let _ = writeln!(h, "<li>{}: {}</li>", esc(label), esc(w));
            }
        }
        h.push_str("</ul>\n");
    }
    if runs.iter().any(|(_, o)| o.gates.is_some()) {
        h.push_str("<h2>Gates</h2>\n<table id=\"gates\"><tr><th>run</th><th>lane</th><th>result</th><th>closest wheel margin [m]</th><th>worst violation [m]</th></tr>\n");
        for (label, o) in runs {
            if let Some(g) = &o.gates {
                for r in &g.results {
                    let _ = writeln!(
                        h,
                        "<tr><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td class=\"num\">{:+.3}</td><td class=\"num\">{:.3}</td></tr>",
                        esc(label),
                        r.gate.name,
                        if r.passed { "pass" } else { "fail" },
                        if !r.reached { "not reached" } else if r.passed { "passed" } else { "cone hit" },
                        r.min_margin,
                        r.worst_violation
                    );
                }
            }
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Time histories</h2>\n<div class=\"svg\">\n");
    // plotters writes an XML prolog-free <svg> element.
    h.push_str(&svg);
    h.push_str("\n</div>\n");
    // The curves of every .tir tyre the runs drove on, once per file.
    let mut seen = std::collections::BTreeSet::new();
    for (_, o) in runs {
        let Some(cfg) = &o.scenario.tyres else {
            continue;
        };
        for (axle, f) in [("front", &cfg.front), ("rear", &cfg.rear)] {
            let Some(f) = f else { continue };
            if !seen.insert(f.clone()) {
                continue;
            }
            let t = crate::tyre::load(std::path::Path::new(f)).map_err(|e| e.to_string())?;
            let panels: Vec<plot::Panel> =
                plot::tyre_panels(&t).into_iter().map(|(_, p)| p).collect();
            let svg = plot::grid_svg(&format!("{} ({})", t.path, t.model.name()), 2, &panels)?;
            let _ = write!(
                h,
                "<h2>Tyre ({axle}): {}</h2>\n<div class=\"svg\">\n",
                esc(f)
            );
            h.push_str(&svg);
            h.push_str("\n</div>\n");
        }
    }
    let _ = write!(
        h,
        "<script id=\"scenes\" type=\"application/json\">{data}</script>\n<script>\n{JS}\n</script>\n</body>\n</html>\n"
    );
    Ok(h)
}

/// The page of a run of the UW-SBEL cars (`scenarios/lfdm/*.toml`): the summary, the
/// agreement with their output file when one is given (`theirs`: its path and
/// columns, by [`crate::lfdm::read_lfdm`]), the time histories with theirs overlaid.
/// No animation: their traces carry no tyre forces or steer angle to draw (the path
/// panel shows the motion), so the page has no script at all.
pub fn lfdm_page(
    sc: &crate::lfdm::Scenario,
    trace: &crate::lfdm::Trace,
    theirs: Option<(&Path, &std::collections::BTreeMap<String, Vec<f64>>)>,
) -> Result<String, String> {
    let title = format!("{}: {}", sc.name, sc.description);
    let mut h = head(&title);
    let sim = trace
        .column("time")
        .and_then(|t| t.last().copied())
        .unwrap_or(0.0);
    let _ = writeln!(
        h,
        "<p class=\"meta\">{} · {} at {} s · driver inputs {} · {sim:.2} s · symdyn {}</p>",
        trace.model.name(),
        sc.integrator.method,
        sc.integrator.dt,
        esc(&sc.inputs),
        env!("CARGO_PKG_VERSION")
    );
    h.push_str("<h2>Summary</h2>\n<table id=\"summary\"><tr><th>metric</th><th>unit</th><th>value</th></tr>\n");
    for m in trace.metrics() {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td class=\"num\">{}</td></tr>",
            m.name,
            esc(m.unit),
            cell(m.value)
        );
    }
    h.push_str("</table>\n");
    if let Some((path, cols)) = theirs {
        let rows = trace
            .agreement(cols)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let _ = writeln!(
            h,
            "<h2>Against UW-SBEL</h2>\n<p class=\"meta\">{}: the largest difference per column over the run (their first row, zeros, excepted), as a share of their signal's range; pass at most 1e-4.</p>",
            esc(&path.display().to_string())
        );
        h.push_str("<table id=\"agreement\"><tr><th>column</th><th>max |symdyn − UW-SBEL|</th><th>their range</th><th>share of range</th></tr>\n");
        for a in &rows {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num {}\">{}</td></tr>",
                a.column,
                cell(a.max_error),
                cell(a.range),
                if a.relative <= 1e-4 { "pass" } else { "fail" },
                match a.non_finite {
                    // The row as the reader counts lines of their file: a header, then 1.
                    Some((row, whose)) => format!("{whose} not finite at row {}", row + 1),
                    None => cell(a.relative),
                }
            );
        }
        h.push_str("</table>\n");
    }
    let panels = plot::lfdm_panels(trace, theirs.map(|(_, c)| c));
    let svg = plot::grid_svg("time histories", 2, &thin(panels))?;
    h.push_str("<h2>Time histories</h2>\n<div class=\"svg\">\n");
    h.push_str(&svg);
    h.push_str("\n</div>\n</body>\n</html>\n");
    Ok(h)
}

/// The page's start: the document head (title, style) and the heading.
fn head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{t}</h1>\n",
        t = esc(title)
    )
}

/// Writes `dir/<name>.html`, the text `html`; returns its path.
pub fn write_page(dir: &Path, name: &str, html: &str) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let path = dir.join(format!("{name}.html"));
    crate::output::write_atomic(&path, html.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

const CSS: &str = "body{font-family:sans-serif;margin:16px;color:#222;max-width:1300px}\
h1{font-size:22px;margin:4px 0}h2{font-size:18px;margin:18px 0 6px}.meta{color:#555;margin:2px 0 10px}\
canvas{border:1px solid #ccc;display:block}.controls{margin:6px 0;display:flex;gap:10px;align-items:center}\
#slider{width:760px}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px;font-size:13px}\
td.num{text-align:right;font-variant-numeric:tabular-nums}.pass{color:#080}.fail{color:#c00}.svg svg{max-width:100%;height:auto}";

/// The canvas: the same three views as the GIF (`animate.rs`), for every run at once
/// (each in its colour; the first run is followed by the top view and drawn last).
const JS: &str = r##"(function () {
  "use strict";
  var scenes = JSON.parse(document.getElementById("scenes").textContent);
  var cv = document.getElementById("scene"), g = cv.getContext("2d");
  var slider = document.getElementById("slider"), play = document.getElementById("play");
  var clock = document.getElementById("clock");
  var colors = ["#0066cc", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"];
  var n = 0;
  scenes.forEach(function (s) { n = Math.max(n, s.frames.length); });
  slider.max = String(n - 1);
  var W = cv.width, H = cv.height, topW = Math.round(W * 5 / 8);
  function frame(s, k) { return s.frames[Math.min(k, s.frames.length - 1)]; }
  function world(p, bx, by) {
    var c = Math.cos(p.psi), sn = Math.sin(p.psi);
    return [p.x + c * bx - sn * by, p.y + sn * bx + c * by];
  }
  function poly(pts, fill, stroke, width) {
    g.beginPath();
    pts.forEach(function (q, i) { if (i) g.lineTo(q[0], q[1]); else g.moveTo(q[0], q[1]); });
    g.closePath();
    if (fill) { g.fillStyle = fill; g.fill(); }
    if (stroke) { g.strokeStyle = stroke; g.lineWidth = width || 1; g.stroke(); }
  }
  function line(a, b, color, width) {
    g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]);
    g.strokeStyle = color; g.lineWidth = width; g.stroke();
  }
  function draw(k) {
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, W, H);
    var lead = frame(scenes[0], k), b0 = scenes[0].body;
    var s = 12, ox = topW / 3, oy = H / 2;
    function px(x, y) { return [ox + (x - lead.x) * s, oy - (y - lead.y) * s]; }
    g.save(); g.beginPath(); g.rect(0, 0, topW, H); g.clip();
    scenes[0].cones.forEach(function (c) {
      line(px(c.x0, c.y), px(c.x1, c.y), "#ff6600", 1);
      var steps = Math.max(1, Math.ceil((c.x1 - c.x0) / 3));
      for (var i = 0; i <= steps; i++) {
        var q = px(c.x0 + (c.x1 - c.x0) * i / steps, c.y);
        g.beginPath(); g.arc(q[0], q[1], 3, 0, 2 * Math.PI); g.fillStyle = "#ff6600"; g.fill();
      }
    });
    for (var r = scenes.length - 1; r >= 0; r--) {
      var sc = scenes[r], p = frame(sc, k), b = sc.body, col = colors[r % colors.length];
      g.beginPath();
      var started = false;
      for (var i = 0; i < sc.path.length && sc.path[i][0] <= p.x; i++) {
        var q = px(sc.path[i][0], sc.path[i][1]);
        if (started) g.lineTo(q[0], q[1]); else { g.moveTo(q[0], q[1]); started = true; }
      }
      g.strokeStyle = col; g.lineWidth = 1; g.stroke();
      var front = b.a + 0.9, rear = -(b.b + 1.0), half = 0.5 * Math.max(b.t_f, b.t_r) + 0.1;
      var outline = [[front, half], [front, -half], [rear, -half], [rear, half]].map(function (q) {
        var w = world(p, q[0], q[1]); return px(w[0], w[1]);
      });
      poly(outline, col + "40", col, 2);
      [[b.a, 0.5 * b.t_f, p.delta], [b.a, -0.5 * b.t_f, p.delta], [-b.b, 0.5 * b.t_r, 0], [-b.b, -0.5 * b.t_r, 0]]
        .forEach(function (c, j) {
          var sd = Math.sin(c[2]), cd = Math.cos(c[2]), l = b.r_e, wd = 0.11;
          var tyre = [[l, wd], [l, -wd], [-l, -wd], [-l, wd]].map(function (t) {
            var w = world(p, c[0] + cd * t[0] - sd * t[1], c[1] + sd * t[0] + cd * t[1]);
            return px(w[0], w[1]);
          });
          poly(tyre, "#000000");
          var len = p.f_y[j] / 2000, a = world(p, c[0], c[1]), z = world(p, c[0] - sd * len, c[1] + cd * len);
          line(px(a[0], a[1]), px(z[0], z[1]), "#009933", 3);
        });
    }
    g.restore();
    // Overview with every run's path; the first run's car is the red dot.
    var xs = [], ys = [];
    scenes.forEach(function (sc) {
      sc.path.forEach(function (q) { xs.push(q[0]); ys.push(q[1]); });
      sc.cones.forEach(function (c) { xs.push(c.x0, c.x1); ys.push(c.y); });
    });
    var x0 = Math.min.apply(null, xs), x1 = Math.max.apply(null, xs);
    var y0 = Math.min.apply(null, ys), y1 = Math.max.apply(null, ys);
    var ow = topW - 20, oh = 70, os = Math.min(ow / Math.max(x1 - x0, 1), oh / Math.max(y1 - y0, 1));
    var ocx = 10 + ow / 2, ocy = H - 10 - oh / 2;
    function opx(x, y) { return [ocx + (x - (x0 + x1) / 2) * os, ocy - (y - (y0 + y1) / 2) * os]; }
    g.strokeStyle = "#cccccc"; g.lineWidth = 1; g.strokeRect(8, H - 12 - oh, ow + 4, oh + 4);
    scenes.forEach(function (sc, r) {
      g.beginPath();
      sc.path.forEach(function (q, i) { var o = opx(q[0], q[1]); if (i) g.lineTo(o[0], o[1]); else g.moveTo(o[0], o[1]); });
      g.strokeStyle = "#999999"; g.stroke();
      sc.cones.forEach(function (c) { line(opx(c.x0, c.y), opx(c.x1, c.y), "#ff6600", 2); });
    });
    for (var r2 = scenes.length - 1; r2 >= 0; r2--) {
      var pr = frame(scenes[r2], k), d = opx(pr.x, pr.y);
      g.beginPath(); g.arc(d[0], d[1], 5, 0, 2 * Math.PI);
      g.fillStyle = r2 === 0 ? "#ff0000" : colors[r2 % colors.length]; g.fill();
    }
    // Rear view: bodies rolled about the roll centre, wheels, normal-force bars.
    var rx = topW + (W - topW) / 2, ground = H * 4 / 5, rs = 60;
    function at(lat, up) { return [rx - lat * rs, ground - up * rs]; }
    line([topW + 10, ground], [W - 10, ground], "#000000", 2);
    var tw = 0.5 * b0.t_f;
    [1, -1].forEach(function (side) {
      var c = side * tw, a = at(c + 0.11, 2 * b0.r_e), z = at(c - 0.11, 0);
      g.fillStyle = "#000000"; g.fillRect(Math.min(a[0], z[0]), a[1], Math.abs(z[0] - a[0]), z[1] - a[1]);
    });
    for (var r3 = scenes.length - 1; r3 >= 0; r3--) {
      var pp = frame(scenes[r3], k), bb = scenes[r3].body, sp = Math.sin(pp.phi), cp = Math.cos(pp.phi);
      var hw = 0.5 * bb.t_f + 0.15, rc = bb.h_rc;
      var box = [[hw, 0.25], [-hw, 0.25], [-hw * 0.85, 1.35], [hw * 0.85, 1.35]].map(function (q) {
        var dl = q[0], du = q[1] - rc; return at(cp * dl - sp * du, rc + sp * dl + cp * du);
      });
      var cc = colors[r3 % colors.length];
      poly(box, cc + "40", cc, 2);
    }
    var barX = topW + 30, barW = (W - topW - 60) / 4 / scenes.length;
    g.font = "13px sans-serif"; g.fillStyle = "#000000"; g.fillText("F_z", barX, 26);
    ["fl", "fr", "rl", "rr"].forEach(function (name, j) {
      scenes.forEach(function (sc, r) {
        var pz = frame(sc, k), frac = Math.max(0, Math.min(1, pz.f_z[j] / (2 * sc.body.f_z0)));
        var x = barX + (j * scenes.length + r) * barW;
        g.fillStyle = scenes.length > 1 ? colors[r % colors.length] : "#009933";
        g.fillRect(x + 3, 40 + (1 - frac) * 80, barW - 6, frac * 80);
        g.strokeStyle = "#999999"; g.strokeRect(x + 3, 40, barW - 6, 80);
      });
      g.fillStyle = "#000000"; g.fillText(name, barX + j * scenes.length * barW + 4, 136);
    });
    g.font = "16px sans-serif"; g.fillStyle = "#000000";
    g.fillText("t = " + lead.t.toFixed(2) + " s   v = " + lead.speed.toFixed(1) + " km/h   steering wheel " +
      lead.steer_deg.toFixed(1) + " deg   yaw rate " + lead.yaw_rate_deg.toFixed(1) + " deg/s", 10, 22);
    g.font = "14px sans-serif";
    scenes.forEach(function (sc, r) {
      g.fillStyle = colors[r % colors.length];
      g.fillText(sc.name + "   roll " + (frame(sc, k).phi * 180 / Math.PI).toFixed(2) + " deg", topW + 10, H - 16 - 18 * (scenes.length - 1 - r));
    });
    clock.textContent = lead.t.toFixed(2) + " s";
  }
  function show(k) { slider.value = String(k); draw(k); }
  slider.addEventListener("input", function () { draw(parseInt(slider.value, 10)); });
  var running = false, last = 0, acc = 0;
  function tick(now) {
    if (!running) return;
    acc += (now - last) / 1000; last = now;
    var step = Math.floor(acc * scenes[0].fps);
    if (step > 0) {
      acc -= step / scenes[0].fps;
      var k = parseInt(slider.value, 10) + step;
      if (k >= n) { k = n - 1; running = false; play.textContent = "Play"; }
      show(k);
    }
    if (running) requestAnimationFrame(tick);
  }
  play.addEventListener("click", function () {
    running = !running; play.textContent = running ? "Pause" : "Play";
    if (running) {
      if (parseInt(slider.value, 10) >= n - 1) show(0);
      last = performance.now(); acc = 0; requestAnimationFrame(tick);
    }
  });
  function fromHash() {
    var m = /t=([0-9.]+)/.exec(location.hash);
    if (!m) return 0;
    return Math.max(0, Math.min(n - 1, Math.round(parseFloat(m[1]) * scenes[0].fps)));
  }
  window.addEventListener("hashchange", function () { show(fromHash()); });
  show(fromHash());
})();"##;
